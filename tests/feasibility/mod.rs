//! Fast failures (issue 11): the necessary conditions of reachability checked before a solve
//! (`ghv_core::ocp::check_reachable`). They must refuse what no solution can reach and pass
//! every scenario that converges: the tabled cases of the dissertation (Sec. 7.1.1, Tables
//! 7.1-7.5, the alpha bound across the range; `tests/ascent`) and the seeded envelope draws
//! of `tests/envelope`.

use crate::common::scenario;
use ghv_core::ocp::{check_reachable, FeasibilitySettings, Infeasibility, OcpSettings};
use ghv_guidance::atlas::envelope_scenarios;
use ghv_guidance::plan::{scenario_params, ModelSet, COLD_BUDGET_ITERATIONS};
use ghv_guidance::{PlanError, Planner, Scenario};

/// The verdict of the conditions on a scenario (the planner's models and throttle).
fn verdict(sc: &Scenario) -> Option<Infeasibility> {
    let set = ModelSet::default();
    let models = set.models();
    let (goal, _) = scenario_params(sc).expect("valid scenario");
    let throttle = OcpSettings::for_models(&models).throttle;
    check_reachable(&models, throttle, &goal, &FeasibilitySettings::default())
        .expect("check")
        .verdict
}

/// The tabled cases: Sec. 7.1.1 (planar), Table 7.1 (nine initial altitudes), Tables 7.2-7.4
/// (three series of eight final altitudes), Table 7.5 and the alpha bound across the range
/// (8.5 deg).
pub fn tabled() -> Vec<Scenario> {
    let mut v = Vec::new();
    let mut planar = scenario(76_000.0, 130_000.0, 14_000.0, None);
    planar.earth.rotating = false;
    v.push(planar);
    for k in 0..9 {
        v.push(scenario(
            55_000.0 + 5_000.0 * k as f64,
            130_000.0,
            14_000.0,
            None,
        ));
    }
    for (h0, vf) in [
        (90_000.0, 14_000.0),
        (90_000.0, 16_000.0),
        (75_000.0, 16_000.0),
    ] {
        for k in 0..8 {
            v.push(scenario(h0, 130_000.0 + 10_000.0 * k as f64, vf, None));
        }
    }
    for (h0, hf, vf) in [
        (85_000.0, 130_000.0, 14_000.0),
        (85_000.0, 130_000.0, 16_000.0),
        (85_000.0, 150_000.0, 16_000.0),
        (85_000.0, 170_000.0, 16_000.0),
        (90_000.0, 170_000.0, 14_000.0),
        (90_000.0, 170_000.0, 16_000.0),
        (75_000.0, 130_000.0, 16_000.0),
        (75_000.0, 170_000.0, 16_000.0),
        (75_000.0, 180_000.0, 16_000.0),
        (90_000.0, 200_000.0, 16_000.0),
    ] {
        v.push(scenario(h0, hf, vf, Some(8.5)));
    }
    v
}

/// Every tabled case and 200 envelope draws (seeds of `tests/envelope`, the ranges,
/// a quarter alpha-bounded) pass; so do the same draws with initial and final flight paths of
/// -5..5 deg.
#[test]
fn converging_scenarios_pass_the_conditions() {
    let mut cases = tabled();
    assert_eq!(cases.len(), 44);
    cases.extend(envelope_scenarios(2011, 200));
    let mut tilted = envelope_scenarios(7, 100);
    for (k, sc) in tilted.iter_mut().enumerate() {
        sc.initial.flight_path_deg = -5.0 + (k % 11) as f64;
        sc.target.flight_path_deg = 5.0 - (k % 7) as f64 * 10.0 / 6.0;
    }
    cases.extend(tilted);
    for sc in &cases {
        assert_eq!(verdict(sc), None, "{:?} refused", sc.name);
    }
}

/// 26,000 ft/s at 130,000 ft (the nominal otherwise): Mach at least 24.10 at the target for
/// any final latitude, beyond GHAME's Mach 24, so the planner refuses it before any
/// continuation (it used to fail after ~20 s of continuation). The fastest speed allowed
/// there is ~25,896 ft/s (the closed form is checked in ghv-core's unit tests).
#[test]
fn target_beyond_mach_24_is_refused_before_the_solve() {
    let mut sc = Scenario::nominal();
    sc.target.speed_ft_s = 26_000.0;
    let t0 = std::time::Instant::now();
    let e = Planner::new().solve(&sc, None).expect_err("refused");
    eprintln!(
        "[feasibility] 26,000 ft/s refused in {:.2} ms: {e}",
        t0.elapsed().as_secs_f64() * 1e3
    );
    let PlanError::Infeasible(why @ Infeasibility::TargetMach { mach, max_mach, .. }) = e else {
        panic!("not refused as infeasible: {e}");
    };
    assert_eq!(max_mach, 24.0);
    assert!(mach > 24.09 && mach < 24.11, "{mach}");
    assert_within!(
        why.excess_ft_s(),
        104.4,
        1.0,
        "excess over the fastest allowed speed"
    );
    let text = e.to_string();
    assert!(
        text.starts_with("solve failed: infeasible target (target_mach)"),
        "{text}"
    );
    let f = e.failure().expect("a failure record");
    let j = serde_json::to_value(&f).unwrap();
    assert_eq!(j["converged"], false);
    assert_eq!(j["status"], "Infeasible");
    assert_eq!(j["infeasible"]["condition"], "target_mach");
    assert!(j["excess_ft_s"].as_f64().unwrap() > 100.0);
    // A hair below the bound it is not refused by the conditions (whether it converges is the
    // solver's business).
    sc.target.speed_ft_s = 25_890.0;
    assert_eq!(verdict(&sc), None);
}

/// Targets no path reaches fail after the cold solve's whole budget
/// ([`COLD_BUDGET_ITERATIONS`], `[solver] max_newton_iterations`), saying so and how far the
/// furthest path got: 25,000 ft/s at 130,000 ft (below Mach 24, within the energy bound) and
/// alpha at most 1 deg (the nominal otherwise). Both used to fail after 4,400-4,600 iterations
/// (5.5-6.3 s); the conditions of `check_reachable` pass both.
#[test]
#[ignore = "two failing cold solves (~1.3 s in release)"]
fn unreachable_targets_fail_within_the_cold_budget() {
    let mut fast = Scenario::nominal();
    fast.target.speed_ft_s = 25_000.0;
    let mut flat = Scenario::nominal();
    flat.constraints.alpha_max_deg = Some(1.0);
    for (name, sc) in [("25,000 ft/s", fast), ("alpha <= 1 deg", flat)] {
        assert_eq!(verdict(&sc), None, "{name}: passes the conditions");
        let t0 = std::time::Instant::now();
        let e = Planner::new().solve(&sc, None).expect_err(name);
        eprintln!(
            "[feasibility] {name}: failed in {:.0} ms: {e}",
            t0.elapsed().as_secs_f64() * 1e3
        );
        let PlanError::NotConverged {
            iterations,
            link,
            reached,
            reason,
            ..
        } = &e
        else {
            panic!("{name}: not a failed continuation: {e}");
        };
        assert_eq!(*iterations, COLD_BUDGET_ITERATIONS, "{name}");
        assert!(
            reason.contains("budget of 600 Newton iterations spent"),
            "{e}"
        );
        assert!(!link.is_empty() && *reached > 0.0 && *reached < 1.0, "{e}");
    }
}

/// `[solver] max_newton_iterations` bounds a cold solve: the nominal case (6 iterations from
/// the stored seed) with a budget of 2 fails after 2, saying so; 0 is refused naming the key.
#[test]
fn scenario_budget_bounds_the_cold_solve() {
    let mut sc = Scenario::nominal();
    sc.solver.max_newton_iterations = Some(2);
    let e = Planner::new()
        .solve(&sc, None)
        .expect_err("2 iterations are too few");
    let PlanError::NotConverged {
        iterations, reason, ..
    } = &e
    else {
        panic!("not a failed continuation: {e}");
    };
    assert_eq!(*iterations, 2, "{e}");
    assert!(
        reason.contains("budget of 2 Newton iterations spent"),
        "{e}"
    );
    sc.solver.max_newton_iterations = Some(0);
    let e = sc.validate().expect_err("0 refused");
    assert_eq!(e.key, "solver.max_newton_iterations");
}
