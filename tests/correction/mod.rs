//! Deferred correction (`solver.deferred_correction`, `ghv_core::ocp` `correction.rs`): the
//! corrected solution on M = 100 has the accuracy of much finer grids, checked against a
//! Richardson extrapolation of uncorrected (midpoint-rule) solutions, and its controls re-fly
//! (RK4) onto the target.

use crate::ascent::{terminal_errors, Interp, Replay, PLANAR_TOML};
use ghv_guidance::{Planner, Scenario, Solution};

fn solve(planner: &mut Planner, m: usize, corrected: bool) -> Solution {
    let mut sc = Scenario::from_toml(PLANAR_TOML).expect("scenario");
    sc.solver.nodes = Some(m);
    sc.solver.max_nodes = Some(m);
    sc.solver.deferred_correction = Some(corrected);
    let s = planner.solve(&sc, None).expect("planar solve");
    assert_eq!(s.intervals, m);
    assert_eq!(s.corrected, corrected, "M = {m}: {}", s.start);
    s
}

/// The steep planar pull-up of Sec. 7.1.1 (alpha 16.9 deg falling to ~5 deg in the first 11 s).
/// Reference: the midpoint rule's error is `c h^2 + O(h^4)` (Eq. (6.16)), so `(4 W_400 -
/// W_200) / 3` of uncorrected solutions (Richardson) is accurate to O(h^4) of M = 200. The
/// corrected M = 100 final weight must be within a tenth of the uncorrected one's error of it
/// (measured: -0.019 lb against +0.356 lb), corrected M = 100 and M = 200 must agree within a
/// tenth of the uncorrected pair's difference (0.004 lb against 0.285 lb), and the corrected
/// M = 100 controls (cubic in time) must re-fly within the envelope test's tolerances (100 ft,
/// 5 ft/s, 0.05 deg, 0.01 deg) and its weight lie within 0.1 lb of the method notes' direct
/// optimum (227,889.9 lb; the midpoint M = 100 one is 0.36 lb above it). The final time is not compared: the weight is stationary in
/// it at the optimum, so its discretization error is large and irregular (176.22-176.83 s
/// over these grids, corrected or not).
#[test]
#[ignore = "planar solves on 100-400 intervals (~1 min in release)"]
fn deferred_correction_reaches_the_fine_grid_weight_on_the_planar_pullup() {
    let mut planner = Planner::new();
    let weight = |m, c| solve(&mut Planner::new(), m, c).final_weight_lb;
    let w_ref = (4.0 * weight(400, false) - weight(200, false)) / 3.0;
    let (mid100, mid200) = (weight(100, false), weight(200, false));
    let dc100 = solve(&mut planner, 100, true);
    let dc200 = weight(200, true);
    let w = dc100.final_weight_lb;
    eprintln!(
        "planar: Richardson reference {w_ref:.4} lb; M = 100 midpoint {mid100:.4}, corrected \
         {w:.4}; M = 200 midpoint {mid200:.4}, corrected {dc200:.4}"
    );
    assert!(
        (w - w_ref).abs() < 0.1 * (mid100 - w_ref).abs(),
        "corrected error {:e} lb vs midpoint {:e} lb",
        w - w_ref,
        mid100 - w_ref
    );
    assert!(
        (w - dc200).abs() < 0.1 * (mid100 - mid200).abs(),
        "corrected M = 100 - 200: {:e} lb vs midpoint {:e} lb",
        w - dc200,
        mid100 - mid200
    );
    // The method notes' direct collocation optimum of the same model (227,889.9 lb).
    assert!(
        (w - 227_889.9).abs() <= 0.1,
        "corrected {w:.4} lb vs direct 227,889.9"
    );
    let rp = Replay::new(&dc100, 0.01);
    let t = rp
        .fly(rp.tf_s, &|tau| rp.control(tau, Interp::Cubic))
        .expect("re-flight");
    let sc = Scenario::from_toml(PLANAR_TOML).expect("scenario");
    let e = terminal_errors(&sc, &t);
    eprintln!("M = 100 corrected, RK4 re-flight of the cubic controls: {e:?}");
    let tol = [100.0, 5.0, 0.05, 0.01];
    assert!((0..4).all(|i| e[i].abs() <= tol[i]), "re-flight miss {e:?}");
}

/// `Planner::control_law` (the maximizer of H at the cubic-Hermite states and costates): at
/// the nodes it is the solution's node controls (its histories) to the control search's precision
/// (1e-6 deg; the searches start from other hints), and the RK4
/// re-flight (10 ms steps) of the deferred-corrected nominal solution flown with it meets the
/// target within the envelope test's tolerances, closer than the node controls interpolated
/// linearly or cubically.
#[test]
fn control_law_is_the_node_controls_at_the_nodes_and_re_flies_the_nominal() {
    let mut sc = Scenario::nominal();
    sc.solver.deferred_correction = Some(true);
    let planner = &mut Planner::new();
    let s = planner.solve(&sc, None).expect("nominal");
    assert!(s.corrected);
    let law = planner.control_law(&sc, &s).expect("control law");
    let (t, a, b) = (
        &s.histories["time_s"],
        &s.histories["alpha_deg"],
        &s.histories["bank_deg"],
    );
    for k in 0..t.len() {
        let (alpha, roll) = law.at(t[k]).expect("node control");
        assert_within!(alpha.to_degrees(), a[k], 1e-6, format!("alpha at node {k}"));
        assert_within!(roll.to_degrees(), b[k], 1e-6, format!("bank at node {k}"));
    }
    assert!(law.at(f64::NAN).is_err());
    let rp = Replay::new(&s, 0.01);
    let miss = |ctl: &dyn Fn(f64) -> (f64, f64)| {
        terminal_errors(&sc, &rp.fly(rp.tf_s, ctl).expect("re-flight"))
    };
    let e = miss(&|tau| law.at(tau * s.final_time_s).expect("control law"));
    let lin = miss(&|tau| rp.control(tau, Interp::Linear));
    let cub = miss(&|tau| rp.control(tau, Interp::Cubic));
    eprintln!("nominal, corrected: RK4 re-flight miss, control law {e:?}; node controls linear {lin:?}, cubic {cub:?}");
    let tol = [100.0, 5.0, 0.05, 0.01];
    assert!((0..4).all(|i| e[i].abs() <= tol[i]), "re-flight miss {e:?}");
    assert!(
        e[0].abs() < lin[0].abs().min(cub[0].abs()),
        "{e:?} {lin:?} {cub:?}"
    );
}
