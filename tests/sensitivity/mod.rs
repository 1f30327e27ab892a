//! Issue 15: the sensitivities of `ghv solve` (each derivative of the final weight, read off the
//! solution's multipliers, against central differences of re-solves), the `[model]` factors and
//! the bank limit `[constraints] max_bank_deg`.
//!
//! The finite differences are warm re-solves from the base solution at q +- h and q +- 2h; their
//! uncertainty is estimated as |D(h) - D(2h)| (the truncation error of D(h) is a quarter of
//! that difference, the solves' own noise is ~1e-9 lb). A derivative passes when it is within
//! 1 % of D(h) or within that uncertainty.

use crate::common::{scenario, solve_logged};
use ghv_core::dynamics::{state_derivative, Control, Environment};
use ghv_core::units::Scales;
use ghv_guidance::models::{ModelFactors, ModelSet};
use ghv_guidance::{Planner, Scenario, Solution};

/// One input of the sensitivities: its JSON key, how to move it, the step h.
struct Input {
    key: &'static str,
    bump: fn(&mut Scenario, f64),
    h: f64,
}

/// The inputs and their steps: large enough that the solves' noise (~1e-9 lb) is negligible
/// over 2h, small enough that the curvature is (checked by the 2h difference).
const INPUTS: [Input; 11] = [
    Input {
        key: "initial_altitude_lb_per_ft",
        bump: |s, e| s.initial.altitude_ft += e,
        h: 100.0,
    },
    Input {
        key: "initial_speed_lb_per_ft_s",
        bump: |s, e| s.initial.speed_ft_s += e,
        h: 5.0,
    },
    Input {
        key: "initial_flight_path_lb_per_deg",
        bump: |s, e| s.initial.flight_path_deg += e,
        h: 0.05,
    },
    Input {
        key: "initial_weight_lb_per_lb",
        bump: |s, e| s.initial.weight_lb += e,
        h: 500.0,
    },
    Input {
        key: "target_altitude_lb_per_ft",
        bump: |s, e| s.target.altitude_ft += e,
        h: 100.0,
    },
    Input {
        key: "target_speed_lb_per_ft_s",
        bump: |s, e| s.target.speed_ft_s += e,
        h: 5.0,
    },
    Input {
        key: "target_inclination_lb_per_deg",
        bump: |s, e| s.target.inclination_deg += e,
        h: 0.05,
    },
    Input {
        key: "target_flight_path_lb_per_deg",
        bump: |s, e| s.target.flight_path_deg += e,
        h: 0.05,
    },
    Input {
        key: "density_factor_lb",
        bump: |s, e| s.model.density_factor += e,
        h: 0.005,
    },
    Input {
        key: "thrust_factor_lb",
        bump: |s, e| s.model.thrust_factor += e,
        h: 0.005,
    },
    Input {
        key: "cl0_factor_lb",
        bump: |s, e| s.model.cl0_factor += e,
        h: 0.005,
    },
];

fn value(s: &Solution, key: &str) -> f64 {
    s.sensitivities
        .items()
        .iter()
        .find(|(k, _)| *k == key)
        .map_or(f64::NAN, |(_, v)| *v)
}

/// Checks every sensitivity of `sc` against the re-solves; returns the failures.
fn check_case(label: &str, sc: &Scenario) -> Vec<String> {
    let mut failures = Vec::new();
    let base = match solve_logged(sc, None) {
        Ok(s) => s,
        Err(e) => return vec![format!("{label}: base solve failed: {e}")],
    };
    let mut planner = Planner::new();
    eprintln!("[sens] {label}: W_f {:.3} lb", base.final_weight_lb);
    eprintln!("[sens] key | adjoint | FD(h) | FD(2h) | h | rel. diff | FD uncertainty");
    for inp in &INPUTS {
        // A model factor is no parameter of the warm start's continuation (its path is the
        // new model all along: one Newton solve from the base), and near a control switch that
        // solve can land on a neighbouring discrete solution: the factors re-solve cold (the
        // stored solution's path), warm only if that fails.
        let model = inp.key.ends_with("factor_lb");
        let mut w = |e: f64| -> Result<f64, String> {
            let mut s = sc.clone();
            (inp.bump)(&mut s, e);
            let first = planner.solve(&s, if model { None } else { Some(&base) });
            let r = match first {
                Err(_) if model => planner.solve(&s, Some(&base)),
                r => r,
            };
            r.map(|r| r.final_weight_lb)
                .map_err(|err| format!("{label}: {} {e:+}: {err}", inp.key))
        };
        let h = inp.h;
        let fd = |w: &mut dyn FnMut(f64) -> Result<f64, String>, h: f64| {
            Ok::<f64, String>((w(h)? - w(-h)?) / (2.0 * h))
        };
        let (d1, d2) = match (fd(&mut w, h), fd(&mut w, 2.0 * h)) {
            (Ok(a), Ok(b)) => (a, b),
            (Err(e), _) | (_, Err(e)) => {
                failures.push(e);
                continue;
            }
        };
        let adj = value(&base, inp.key);
        let unc = (d1 - d2).abs();
        let diff = (adj - d1).abs();
        eprintln!(
            "[sens] {} | {adj:.6e} | {d1:.6e} | {d2:.6e} | {h} | {:.4} % | {:.4} %",
            inp.key,
            100.0 * diff / d1.abs(),
            100.0 * unc / d1.abs()
        );
        if !(diff <= 0.01 * d1.abs() || diff <= unc) {
            failures.push(format!(
                "{label}: {}: adjoint {adj} vs FD {d1} (2h: {d2}), {:.3} %",
                inp.key,
                100.0 * diff / d1.abs()
            ));
        }
    }
    failures
}

/// Each sensitivity against central differences of re-solves, on the nominal case (Table 7.1,
/// 85,000 ft) and three others of Tables 7.1-7.4: 70,000 ft of Table 7.1, 90,000 ft to
/// 160,000 ft of Table 7.2, 75,000 ft to 150,000 ft at 16,000 ft/s of Table 7.4.
#[test]
#[ignore = "4 cold solves, 132 warm and 48 cold re-solves (~3 min in release)"]
fn sensitivities_match_central_differences_of_resolves() {
    let cases = [
        (
            "Table 7.1, 85,000 ft (nominal)",
            scenario(85_000.0, 130_000.0, 14_000.0, None),
        ),
        (
            "Table 7.1, 70,000 ft",
            scenario(70_000.0, 130_000.0, 14_000.0, None),
        ),
        (
            "Table 7.2, 90,000 -> 160,000 ft",
            scenario(90_000.0, 160_000.0, 14_000.0, None),
        ),
        (
            "Table 7.4, 75,000 -> 150,000 ft, 16,000 ft/s",
            scenario(75_000.0, 150_000.0, 16_000.0, None),
        ),
    ];
    let mut failures = Vec::new();
    for (label, sc) in &cases {
        failures.extend(check_case(label, sc));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The factor partials df/dtheta are exact secants because the equations of motion are affine
/// in each factor: the second difference over the factor vanishes to rounding at a state and
/// control of the nominal solution.
#[test]
fn equations_of_motion_are_affine_in_the_model_factors() {
    let sol = crate::common::nominal_solution();
    let scales = Scales::new(280_000.0);
    let env = Environment {
        scales,
        omega: scales.omega_e(),
    };
    let keys = ghv_guidance::models::MODEL_KEYS;
    for k in [10, 50, 90] {
        let y = &sol.nodes[k];
        let x: [f64; 7] = core::array::from_fn(|i| y[i]);
        let u = Control {
            alpha: sol.histories["alpha_deg"][k] / ghv_core::units::DEG,
            roll: sol.histories["bank_deg"][k] / ghv_core::units::DEG,
        };
        for j in 0..3 {
            let f_at = |t: f64| {
                let mut f = ModelFactors::default();
                match j {
                    0 => f.density_factor = t,
                    1 => f.thrust_factor = t,
                    _ => f.cl0_factor = t,
                }
                let set = ModelSet::default().with_factors(&f, &keys).unwrap();
                state_derivative(&set.models(), &env, &x, &u, 1.0)
                    .unwrap()
                    .0
            };
            let (a, b, c) = (f_at(0.5), f_at(1.0), f_at(1.5));
            for i in 3..7 {
                let second = a[i] - 2.0 * b[i] + c[i];
                let slope = (c[i] - a[i]).abs();
                assert!(
                    second.abs() <= 1e-12 * (slope + b[i].abs()),
                    "node {k}, factor {j}, component {i}: second difference {second:e}, slope {slope:e}"
                );
            }
        }
    }
}

/// `[model]` factors: the planner uses them (a 1 % thrust shortfall costs fuel, by the thrust
/// sensitivity times 0.01 to first order), bad values name the key.
#[test]
fn model_factors_reach_the_plan_and_are_checked() {
    let e = Scenario::from_toml("[model]\nthrust_factor = 0.0\n").unwrap_err();
    assert_eq!(e.key, "model.thrust_factor");
    let e = Scenario::from_toml("[model]\ndensity_factor = nan\n").unwrap_err();
    assert_eq!(e.key, "model.density_factor");
    let e = Scenario::from_toml("[model]\ncl0 = 1.0\n").unwrap_err();
    assert!(e.to_string().contains("cl0"), "{e}");
    let nominal = crate::common::nominal_solution();
    let mut sc = Scenario::nominal();
    sc.model.thrust_factor = 0.99;
    let s = Planner::new().solve(&sc, None).unwrap();
    let want = nominal.final_weight_lb - 0.01 * nominal.sensitivities.thrust_factor_lb;
    // The linear prediction over a 1 % step: within 2 % of the change (its curvature: a 2 %
    // step leaves 2.7 % of the change, so 1 % leaves about 1.3 %).
    let change = nominal.final_weight_lb - s.final_weight_lb;
    assert!(change > 0.0, "a thrust shortfall must cost fuel: {change}");
    assert_within!(
        s.final_weight_lb,
        want,
        0.02 * change,
        "final weight at 0.99 thrust vs the linear prediction"
    );
}

/// The bank limit's clamp: the allowed roll nearest the branch's, flagged on a bound.
#[test]
fn clamp_roll_picks_the_nearest_allowed_roll() {
    use ghv_core::ocp::control::clamp_roll;
    use std::f64::consts::PI;
    let d = PI / 180.0;
    assert_eq!(clamp_roll(30.0 * d, PI), (30.0 * d, 0));
    assert_eq!(clamp_roll(30.0 * d, 90.0 * d), (30.0 * d, 0));
    assert_eq!(clamp_roll(173.0 * d, 90.0 * d), (90.0 * d, 1));
    assert_eq!(clamp_roll(-100.0 * d, 90.0 * d), (-90.0 * d, -1));
    // Past 180 deg (wrapped to -170) the nearer end is -90.
    assert_eq!(clamp_roll(190.0 * d, 90.0 * d), (-90.0 * d, -1));
}

/// `[constraints] max_bank_deg = 30` on the nominal case (whose optimum banks to 54 deg): the
/// limit holds at every node, the targets are met, alpha is optimal on the constrained arcs,
/// and the constrained optimum is no better than the unconstrained one.
#[test]
#[ignore = "cold solve and a bank-limit continuation (~5 s in release)"]
fn bank_limit_holds_on_the_nominal_case() {
    let free = crate::common::nominal_solution();
    assert!(free.max_bank_deg > 50.0, "{}", free.max_bank_deg);
    let mut sc = scenario(85_000.0, 130_000.0, 14_000.0, None);
    sc.constraints.max_bank_deg = Some(30.0);
    let s = solve_logged(&sc, None).expect("bank-limited solve");
    crate::common::assert_targets_met(&sc, &s);
    let worst = s.histories["bank_deg"]
        .iter()
        .fold(0.0f64, |a, b| a.max(b.abs()));
    assert!(worst <= 30.0 + 1e-9, "max |bank| {worst}");
    assert!(
        worst > 30.0 - 1e-9,
        "the limit binds somewhere: max |bank| {worst}"
    );
    assert!(s.max_abs_dh_dalpha < 1e-6, "{}", s.max_abs_dh_dalpha);
    assert!(
        s.final_weight_lb <= free.final_weight_lb + 1e-6,
        "{} vs {}",
        s.final_weight_lb,
        free.final_weight_lb
    );
    eprintln!(
        "[bank] nominal, |bank| <= 30 deg: W_f {:.1} lb (free {:.1} lb, max bank {:.1} deg), tf {:.2} s",
        s.final_weight_lb, free.final_weight_lb, free.max_bank_deg, s.final_time_s
    );
}

/// The 55,000 ft case of Table 7.1 upright (`max_bank_deg = 90`; the rolled optimum banks to
/// 173 deg). The limit's continuation from the rolled solution stalls at 155 deg (the clamped
/// roll jumps between the ends of the limit where the part of Pv normal to Vr points nearly
/// straight down), so the planner solves cold with the limit on all along and those switches
/// relaxed (`OcpSettings::mix_eps`), then drops the relaxation where Newton converges without
/// it (M = 200 here; on M = 100 five midpoints stay relaxed). Checked on M = 100 and 200:
/// targets met, |bank| <= 90 deg at every node, alpha optimal where interior, lighter than the
/// unconstrained (rolled) optimum solved here independently by 0.3 % (the method notes' figure
/// for the best solution with |roll| <= 90 deg), the two grids' weights within 5 lb, and the
/// RK4 re-flight of the solution's own interval controls converging with the grid (its miss at
/// least halved from M = 100 to 200, and on M = 200 no larger than the accepted rolled
/// optimum's in altitude). Node controls interpolated linearly are no test here: they blur the
/// bang-bang roll's jumps and the alpha-bound arcs over whole intervals (the rolled optimum's
/// linear re-flight misses by 4,600 ft on M = 200).
#[test]
#[ignore = "a rolled and two upright cold solves (~60 s in release)"]
fn upright_55kft_table_7_1() {
    let mut free_sc = scenario(55_000.0, 130_000.0, 14_000.0, None);
    free_sc.solver.nodes = Some(200);
    let free = solve_logged(&free_sc, None).expect("rolled 55,000 ft");
    assert!(free.max_bank_deg > 170.0, "{}", free.max_bank_deg);
    let (free_miss, _) = midpoint_reflight(&free_sc, &free, 180.0);
    let tol = [100.0, 5.0, 0.05, 0.01];
    // The re-flight miss as one number: the largest component over the envelope test's
    // tolerances.
    let size = |e: &[f64; 4]| (0..4).fold(0.0f64, |a, i| a.max(e[i].abs() / tol[i]));
    let mut out = Vec::new();
    for m in [100, 200] {
        let mut sc = free_sc.clone();
        sc.solver.nodes = Some(m);
        sc.constraints.max_bank_deg = Some(90.0);
        let s = solve_logged(&sc, None).expect("upright 55,000 ft");
        crate::common::assert_targets_met(&sc, &s);
        assert!(
            s.max_bank_deg <= 90.0 + 1e-9,
            "max |bank| {}",
            s.max_bank_deg
        );
        assert!(s.max_abs_dh_dalpha < 1e-6, "{}", s.max_abs_dh_dalpha);
        let loss = 1.0 - s.final_weight_lb / free.final_weight_lb;
        assert!(
            (0.002..0.004).contains(&loss),
            "M = {m}: upright {} lb vs rolled {} lb: {:.3} %",
            s.final_weight_lb,
            free.final_weight_lb,
            100.0 * loss
        );
        let (e, w_re) = midpoint_reflight(&sc, &s, 90.0);
        eprintln!(
            "[bank] 55,000 ft upright, M = {m}: W_f {:.1} lb, tf {:.2} s, {:.3} % lighter than \
             the rolled {:.1} lb ({:.2} s, max bank {:.1} deg, M = 200); re-flight miss {e:?} \
             (rolled {free_miss:?}), weight {w_re:.1} lb; {} Newton iterations; mix_eps {:e}; {}",
            s.final_weight_lb,
            s.final_time_s,
            100.0 * loss,
            free.final_weight_lb,
            free.final_time_s,
            free.max_bank_deg,
            s.newton_iterations,
            s.mix_eps,
            s.start
        );
        // The relaxation the solution keeps is reported: on M = 100 five midpoints stay
        // relaxed, on M = 200 none.
        let kept = if m == 100 {
            ghv_core::ocp::BANK_LIMIT_MIX_EPS
        } else {
            0.0
        };
        assert_eq!(
            (s.mix_eps, s.corner_smoothing_m),
            (kept, 0.0),
            "{}",
            s.start
        );
        out.push((s.final_weight_lb, e));
    }
    let ((w1, e1), (w2, e2)) = (out[0], out[1]);
    assert!((w1 - w2).abs() < 5.0, "M = 100: {w1} lb, M = 200: {w2} lb");
    assert!(
        size(&e2) <= 0.5 * size(&e1),
        "re-flight miss M = 100: {e1:?}, M = 200: {e2:?}"
    );
    assert!(
        e2[0].abs() <= free_miss[0].abs(),
        "upright altitude miss {e2:?} vs the rolled optimum's {free_miss:?}"
    );
}

/// RK4 re-flight (100 steps per interval) of a solution's midpoint controls, each constant on
/// its interval and recomputed from the solution's nodes as the solve did (the bank limit
/// `max_bank_deg`, the relaxed switches of `BANK_LIMIT_MIX_EPS`: a relaxed interval is flown as
/// its two controls in turn, for (1 - w) and w of the interval). Terminal errors (ft, ft/s,
/// deg, deg) and the final weight (lb).
fn midpoint_reflight(sc: &Scenario, s: &Solution, max_bank_deg: f64) -> ([f64; 4], f64) {
    use ghv_core::dynamics::rk4_step;
    use ghv_core::ocp::{goal_eps_roll, optimal_control, split, OcpSettings, BANK_LIMIT_MIX_EPS};
    let p = s.params.expect("parameters");
    let env = Environment {
        scales: Scales::new(s.histories["weight_lb"][0]),
        omega: p.omega,
    };
    let set = ModelSet::default();
    let models = set.models();
    let settings = OcpSettings {
        alpha_min: p.alpha_min,
        alpha_max: p.alpha_max,
        eps_roll: goal_eps_roll(&p),
        max_roll: max_bank_deg / ghv_core::units::DEG,
        mix_eps: BANK_LIMIT_MIX_EPS,
        ..OcpSettings::for_models(&models)
    };
    let m = s.nodes.len() - 1;
    let tf = s.nodes[m][ghv_core::ocp::I_TF];
    let mut x = p.initial_state().expect("initial state");
    let mut hint = 0.0;
    let mut t = 0.0;
    for k in 0..m {
        // The interval's step on the solution's grid (uniform or not).
        let h = tf * (s.grid.node_time(k + 1, m) - s.grid.node_time(k, m));
        let mid: Vec<f64> = (0..19)
            .map(|i| 0.5 * (s.nodes[k][i] + s.nodes[k + 1][i]))
            .collect();
        let (xm, pm) = split(&mid);
        let c = optimal_control(&models, &env, &settings, &xm, &pm, hint).expect("control");
        hint = c.roll;
        for (u, frac) in [(c.pure(), 1.0 - c.mix), (c.alt(), c.mix)] {
            if frac <= 0.0 {
                continue;
            }
            let ctl = Control {
                alpha: u.alpha,
                roll: u.roll,
            };
            let mut f = |_t: f64, y: &[f64; 7]| {
                state_derivative(&models, &env, y, &ctl, 2.0).map(|(d, _)| d)
            };
            let n = 100;
            let dt = frac * h / n as f64;
            for _ in 0..n {
                x = rk4_step(&mut f, t, &x, dt).expect("RK4");
                t += dt;
            }
        }
    }
    let r = [x[0], x[1], x[2]];
    let v = [x[3], x[4], x[5]];
    let n = |a: &[f64; 3]| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    let e = [
        (n(&r) - 1.0) * ghv_core::units::R0_FT - sc.target.altitude_ft,
        env.scales.speed_ft_s(n(&v)) - sc.target.speed_ft_s,
        ghv_core::frames::flight_path_angle(&r, &v) * ghv_core::units::DEG
            - sc.target.flight_path_deg,
        ghv_core::frames::inclination(&r, &v) * ghv_core::units::DEG - sc.target.inclination_deg,
    ];
    (e, env.scales.weight_lb(x[6]))
}

/// `ghv solve --all-extremals` on the nominal case, whose optimum banks to 54 deg: one family
/// ("default"), marked best, and every figure of the JSON but the start, the iteration count
/// and the time as the plain solve's.
#[test]
fn all_extremals_on_the_nominal_case_is_the_plain_solve() {
    let (code, plain, _) = crate::common::run_ghv(&["solve", "--json"]);
    assert_eq!(code, Some(0));
    let (code, all, err) = crate::common::run_ghv(&["solve", "--json", "--all-extremals"]);
    assert_eq!(code, Some(0), "{err}");
    let plain: serde_json::Value = serde_json::from_str(&plain).unwrap();
    let mut all: serde_json::Value = serde_json::from_str(&all).unwrap();
    assert!(plain.get("extremals").is_none());
    let list = all["extremals"].as_array().unwrap().clone();
    assert_eq!(list.len(), 1, "{list:?}");
    assert_eq!(list[0]["family"], "default");
    assert_eq!(list[0]["best"], true);
    assert_eq!(list[0]["final_weight_lb"], plain["final_weight_lb"]);
    let obj = all.as_object_mut().unwrap();
    obj.remove("extremals");
    for k in ["start", "newton_iterations", "solve_time_ms"] {
        obj.remove(k);
    }
    let mut plain = plain;
    let p = plain.as_object_mut().unwrap();
    for k in ["start", "newton_iterations", "solve_time_ms"] {
        p.remove(k);
    }
    assert_eq!(all, plain);
}

/// `ghv solve --all-extremals` on the 55,000 ft case of Table 7.1: the default (rolled) and the
/// upright families converge with different weights, each equal to an independent solve of
/// its problem (the scenario alone; with `max_bank_deg = 90`), and the best (the rolled one,
/// heavier) is the solution returned.
#[test]
#[ignore = "three cold solves by the CLI and two by the planner (~50 s in release)"]
fn all_extremals_55kft_reports_rolled_and_upright_and_returns_the_best() {
    let dir = std::env::temp_dir().join(format!("ghv-ext-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("k55.toml");
    std::fs::write(&path, "[initial]\naltitude_ft = 55000\n").unwrap();
    let (code, out, err) =
        crate::common::run_ghv(&["solve", path.to_str().unwrap(), "--json", "--all-extremals"]);
    assert_eq!(code, Some(0), "{err}");
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    let list = j["extremals"].as_array().unwrap();
    let fam = |name: &str| {
        list.iter()
            .find(|e| e["family"] == name)
            .unwrap_or_else(|| panic!("no family {name}: {list:?}"))
    };
    let (d, u) = (fam("default"), fam("upright"));
    assert_eq!(
        (d["converged"].as_bool(), u["converged"].as_bool()),
        (Some(true), Some(true))
    );
    let sc = scenario(55_000.0, 130_000.0, 14_000.0, None);
    let rolled = Planner::new().solve(&sc, None).unwrap();
    let mut up_sc = sc.clone();
    up_sc.constraints.max_bank_deg = Some(90.0);
    let upright = Planner::new().solve(&up_sc, None).unwrap();
    let w = |e: &serde_json::Value| e["final_weight_lb"].as_f64().unwrap();
    assert_within!(
        w(d),
        rolled.final_weight_lb,
        1e-6,
        "default family vs the plain solve"
    );
    assert_within!(
        w(u),
        upright.final_weight_lb,
        1e-6,
        "upright family vs its own solve"
    );
    assert!(u["max_bank_deg"].as_f64().unwrap() <= 90.0 + 1e-9);
    assert!(
        w(d) - w(u) > 500.0,
        "distinct extremals: {} vs {}",
        w(d),
        w(u)
    );
    // Exactly one family is marked best, the heaviest converged one (a tie within 1e-6 lb
    // goes to the earlier family), and it is the solution returned.
    let marked: Vec<_> = list.iter().filter(|e| e["best"] == true).collect();
    assert_eq!(marked.len(), 1, "{list:?}");
    let best = marked[0];
    let top = list
        .iter()
        .filter(|e| e["converged"] == true && e["feasible"] == true)
        .map(w)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(w(best) >= top - 1e-6, "{} vs {top}", w(best));
    assert_within!(
        j["final_weight_lb"].as_f64().unwrap(),
        w(best),
        0.0,
        "returned solution"
    );
    assert_within!(
        w(best),
        rolled.final_weight_lb,
        1e-6,
        "the best is the rolled optimum"
    );
    for e in list {
        eprintln!(
            "[extremals] 55,000 ft: {} converged {} W {:?} lb, tf {:?} s, max bank {:?} deg, {} its, best {}: {}",
            e["family"], e["converged"], e["final_weight_lb"].as_f64(), e["final_time_s"].as_f64(),
            e["max_bank_deg"].as_f64(), e["newton_iterations"], e["best"], e["start"]
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `ghv solve --all-extremals` on a scenario file; the JSON and its extremal list.
fn all_extremals(tag: &str, toml: &str) -> (serde_json::Value, Vec<serde_json::Value>) {
    let dir = std::env::temp_dir().join(format!("ghv-ext-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("s.toml");
    std::fs::write(&path, toml).unwrap();
    let (code, out, err) =
        crate::common::run_ghv(&["solve", path.to_str().unwrap(), "--json", "--all-extremals"]);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(code, Some(0), "{err}");
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    let list = j["extremals"].as_array().unwrap().clone();
    for e in &list {
        eprintln!(
            "[extremals] {tag}: {} converged {} W {:?} lb, tf {:?} s, max bank {:?} deg, dive {:?} ft, {} its, best {}: {}",
            e["family"], e["converged"], e["final_weight_lb"].as_f64(), e["final_time_s"].as_f64(),
            e["max_bank_deg"].as_f64(), e["dive_ft"].as_f64(), e["newton_iterations"], e["best"], e["start"]
        );
    }
    (j, list)
}

fn family<'a>(list: &'a [serde_json::Value], name: &str) -> &'a serde_json::Value {
    list.iter()
        .find(|e| e["family"] == name)
        .unwrap_or_else(|| panic!("no family {name}: {list:?}"))
}

/// The dive-first and climb-first families of the highest targets (seeded from the initial
/// flight path 3 deg lower / higher, then continued back). 90,000 -> 180,000 ft at 14,000
/// ft/s: both seeds end on the default's extremal (weights within 1e-6 lb of the plain solve's,
/// an independent solve), which dives first (more than 500 ft below the start). 62,000 ->
/// 195,000 ft at 15,000 ft/s and 31 deg of inclination (the method notes' low start to a high
/// target): the upright solution is a feasible point of the scenario's problem, so its optimum
/// weighs at least as much; the returned best does, and both seeds reach it.
#[test]
#[ignore = "two scenarios, eight cold solves by the CLI (~2 min in release)"]
fn all_extremals_high_targets_dive_and_climb_first() {
    let w = |e: &serde_json::Value| e["final_weight_lb"].as_f64().unwrap();
    let (_, list) = all_extremals(
        "180k",
        "[initial]\naltitude_ft = 90000\n[target]\naltitude_ft = 180000\nspeed_ft_s = 14000\n",
    );
    let plain = Planner::new()
        .solve(&scenario(90_000.0, 180_000.0, 14_000.0, None), None)
        .unwrap();
    for name in ["default", "dive-first", "climb-first"] {
        let e = family(&list, name);
        assert_eq!(e["converged"], true, "{name}: {e:?}");
        assert_within!(
            w(e),
            plain.final_weight_lb,
            1e-6,
            format!("{name} vs the plain solve")
        );
        assert!(
            e["dive_ft"].as_f64().unwrap() > 500.0,
            "{name} dives first: {e:?}"
        );
    }
    assert!(plain.dive_ft() > 500.0, "{}", plain.dive_ft());

    let (j, list) = all_extremals(
        "195k",
        "[initial]\naltitude_ft = 62000\n[target]\naltitude_ft = 195000\nspeed_ft_s = 15000\n\
         inclination_deg = 31\n",
    );
    let (dive, climb, up) = (
        family(&list, "dive-first"),
        family(&list, "climb-first"),
        family(&list, "upright"),
    );
    for e in [dive, climb, up] {
        assert_eq!(e["converged"], true, "{e:?}");
    }
    assert!(up["max_bank_deg"].as_f64().unwrap() <= 90.0 + 1e-9);
    let best = w(&j);
    assert!(best >= w(up) - 1e-6, "best {best} vs upright {}", w(up));
    assert_within!(w(dive), w(climb), 1e-6, "the two seeds reach one extremal");
    assert!(
        best >= w(dive) - 1e-6,
        "best {best} vs dive-first {}",
        w(dive)
    );
}

/// The guidance honours `max_bank_deg`: the nominal case with a 30 deg limit flown closed loop
/// (re-plans every second with the limit, the tail's plane correction clamped), with and
/// without a 0.5 s attitude lag: the flown bank stays within the limit at every step (the lag
/// moves the flown roll toward commands that are all within it, so no slack is needed), the
/// targets are met, and the free run banks past 30 deg (the limit is active).
#[test]
#[ignore = "three closed-loop flights (~10 s in release)"]
fn guidance_keeps_the_bank_limit_closed_loop() {
    use ghv_guidance::sim::{simulate, SimOptions};
    let max_roll = |r: &ghv_guidance::sim::SimResult| {
        r.histories["roll_deg"]
            .iter()
            .fold(0.0f64, |a, b| a.max(b.abs()))
    };
    let free = simulate(&Scenario::nominal(), &SimOptions::default()).expect("free run");
    assert!(free.targets_met);
    assert!(max_roll(&free) > 50.0, "{}", max_roll(&free));
    for lag in [0.0, 0.5] {
        let mut sc = Scenario::nominal();
        sc.constraints.max_bank_deg = Some(30.0);
        sc.truth.attitude_lag_s = lag;
        let r = simulate(&sc, &SimOptions::default()).expect("bank-limited run");
        let worst = max_roll(&r);
        eprintln!(
            "[bank] closed loop, |bank| <= 30 deg, attitude lag {lag} s: max |roll| {worst:.6} deg, \
             targets met {}, W_f {:.1} lb (plan {:.1} lb), errors {:.3} ft, {:.3} ft/s, {:.5} deg, \
             {:.5} deg; {} re-plans, {} failed (free run: max |roll| {:.1} deg, W_f {:.1} lb)",
            r.targets_met,
            r.final_weight_lb,
            r.plan_final_weight_lb,
            r.altitude_error_ft,
            r.speed_error_ft_s,
            r.inclination_error_deg,
            r.flight_path_error_deg,
            r.replans,
            r.replan_failures,
            max_roll(&free),
            free.final_weight_lb
        );
        assert!(r.targets_met, "lag {lag}: targets missed");
        assert!(worst <= 30.0 + 1e-9, "lag {lag}: max |roll| {worst}");
        assert!(worst > 29.0, "lag {lag}: the limit binds: {worst}");
    }
}
