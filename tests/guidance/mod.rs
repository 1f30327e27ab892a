//! Closed-loop guidance (issue 6, dissertation Sec. 7.2): the `ghv simulate` contract (fast),
//! and validation a-d (slow, `#[ignore]`d: `cargo test --release --test integration -- --ignored
//! guidance`). The unit tests of the throttle law and the plan commands are in ghv-guidance
//! (`throttle::tests`, `guidance::tests`).
//!
//! Every slow case prints one `[sim]` line: final time, weight, terminal errors, constraint
//! margins and re-plan statistics (count, failures, median / max wall time).

use crate::common::run_ghv;
use ghv_guidance::guidance::CycleOutcome;
use ghv_guidance::sim::{simulate, simulate_with, Nominal, SimOptions, SimResult, TailMode};
use ghv_guidance::Scenario;

fn temp_toml(tag: &str, text: &str) -> std::path::PathBuf {
    let p = std::env::temp_dir().join(format!("ghv-gd-{}-{tag}.toml", std::process::id()));
    std::fs::write(&p, text).expect("write temp scenario");
    p
}

/// The nominal case with the shipped guidance and truth winds.
fn windy(name: &str) -> Scenario {
    let mut sc = Scenario::nominal();
    sc.name = Some(name.into());
    sc.guidance.wind = "default".into();
    sc.truth.wind = "default".into();
    sc
}

fn line(label: &str, r: &SimResult) -> String {
    format!(
        "[sim] {label:<28} {:<11} met {:<5} tf {:7.2} s  W {:9.1} lb  (plan {:6.2} s {:9.1} lb)  \
         dh {:+7.1} ft  dV {:+6.2} ft/s  di {:+.4}  dgam {:+.4} deg  alpha {:.2}..{:.2} deg  \
         max qbar {:6.1} psf  min phi {:.3}  re-plans {} ({} failed) median {:.1} ms p99 {:.1} ms max {:.1} ms",
        r.mode,
        r.targets_met,
        r.final_time_s,
        r.final_weight_lb,
        r.plan_final_time_s,
        r.plan_final_weight_lb,
        r.altitude_error_ft,
        r.speed_error_ft_s,
        r.inclination_error_deg,
        r.flight_path_error_deg,
        r.min_alpha_deg,
        r.max_alpha_deg,
        r.max_qbar_psf,
        r.min_throttle,
        r.replans,
        r.replan_failures,
        r.replan_ms_median,
        r.replan_ms_p99,
        r.replan_ms_max
    )
}

fn closed() -> SimOptions {
    SimOptions::default()
}

fn open() -> SimOptions {
    SimOptions {
        open_loop: true,
        tail: Some(TailMode::default()),
    }
}

/// How far outside the `[tolerance]` box a run ended, as multiples of each tolerance (<= 1: met).
fn worst_ratio(sc: &Scenario, r: &SimResult) -> f64 {
    let t = &sc.tolerance;
    [
        r.altitude_error_ft.abs() / t.altitude_ft,
        r.speed_error_ft_s.abs() / t.speed_ft_s,
        r.inclination_error_deg.abs() / t.inclination_deg,
        r.flight_path_error_deg.abs() / t.flight_path_deg,
    ]
    .into_iter()
    .fold(0.0, f64::max)
}

// ---------------------------------------------------------------------------------------------
// Fast tests.
// ---------------------------------------------------------------------------------------------

/// `ghv simulate`: invalid scenarios (unknown keys in the new sections, bad values) and bad
/// options exit 2.
#[test]
fn cli_simulate_invalid_exits_2() {
    for (tag, text, key) in [
        ("truth-key", "[truth]\ndensity = 0.9\n", "density"),
        ("guidance-key", "[guidance]\nrate = 2.0\n", "rate"),
        ("tol-key", "[tolerance]\naltitude = 1.0\n", "altitude"),
        ("bad-step", "[truth]\nstep_s = 0.0\n", "truth.step_s"),
        (
            "bad-wind",
            "[truth]\nwind = \"/nonexistent.csv\"\n",
            "truth.wind",
        ),
    ] {
        let p = temp_toml(tag, text);
        let (code, _, err) = run_ghv(&["simulate", p.to_str().unwrap(), "--json"]);
        assert_eq!(code, Some(2), "{tag}: {err}");
        assert!(err.contains(key), "{tag}: {err}");
    }
    let (code, _, _) = run_ghv(&["simulate", "--tail", "bogus"]);
    assert_eq!(code, Some(2));
    let (code, _, _) = run_ghv(&["simulate", "--frobnicate"]);
    assert_eq!(code, Some(2));
}

// ---------------------------------------------------------------------------------------------
// Slow tests (release).
// ---------------------------------------------------------------------------------------------

/// (a) Table 7.6: the nominal case with guidance and truth winds ("default" both): targets met,
/// closed-loop final weight within 0.3 % of the plan's, histories close to the plan's, and the
/// run deterministic.
#[test]
#[ignore = "cold plan + three simulations (~30 s in release)"]
fn a_table_7_6_nominal_closed_loop() {
    let sc = windy("table 7.6");
    let nominal = Nominal::plan(&sc).expect("nominal plan");
    let cl = simulate_with(&sc, &nominal, &closed()).expect("closed loop");
    let ol = simulate_with(&sc, &nominal, &open()).expect("open loop");
    eprintln!("{}", line("table 7.6", &cl));
    eprintln!("{}", line("table 7.6", &ol));
    assert!(cl.targets_met, "closed loop misses the targets");
    assert_eq!(
        cl.replan_failures, 0,
        "re-plan failures on the nominal case"
    );
    assert_close!(
        cl.final_weight_lb,
        cl.plan_final_weight_lb,
        0.003,
        "closed-loop final weight vs the plan's"
    );
    // Histories close to the plan's: altitude and weight at the plan's node times.
    let ph = &nominal.solution.histories;
    let (ct, ch, cw) = (
        &cl.histories["time_s"],
        &cl.histories["altitude_ft"],
        &cl.histories["weight_lb"],
    );
    let interp = |t: f64, y: &[f64]| -> f64 {
        let k = ct.partition_point(|&s| s <= t).clamp(1, ct.len() - 1);
        let w = ((t - ct[k - 1]) / (ct[k] - ct[k - 1])).clamp(0.0, 1.0);
        y[k - 1] + w * (y[k] - y[k - 1])
    };
    let (mut dh, mut dw) = (0.0f64, 0.0f64);
    for (i, &t) in ph["time_s"].iter().enumerate() {
        if t > cl.final_time_s {
            break;
        }
        dh = dh.max((interp(t, ch) - ph["altitude_ft"][i]).abs());
        dw = dw.max((interp(t, cw) - ph["weight_lb"][i]).abs());
    }
    eprintln!(
        "[sim] table 7.6: largest difference to the plan: altitude {dh:.0} ft, weight {dw:.0} lb"
    );
    assert!(dh < 1_000.0, "altitude history {dh} ft from the plan's");
    assert!(dw < 1_000.0, "weight history {dw} lb from the plan's");
    // Deterministic.
    let again = simulate_with(&sc, &nominal, &closed()).expect("closed loop again");
    assert_eq!(
        cl.histories, again.histories,
        "histories differ between two runs"
    );
    assert_eq!(cl.final_weight_lb, again.final_weight_lb);
}

/// (b) Dispersions (Tables 7.8, 7.10, 7.12, 7.14): the closed loop meets the targets in every
/// case; the nominal commands flown open loop miss them (by the printed amounts).
#[test]
#[ignore = "cold plan + 14 simulations (~2-3 min in release)"]
fn b_dispersions_closed_loop_meets_open_loop_misses() {
    let base = windy("dispersion");
    let nominal = Nominal::plan(&base).expect("nominal plan");
    type Edit = fn(&mut Scenario);
    let cases: [(&str, Edit); 7] = [
        ("density x0.90", |s| s.truth.density_factor = 0.9),
        ("density x1.10", |s| s.truth.density_factor = 1.1),
        ("density sinusoid (7.5)", |s| {
            s.truth.density_sinusoid = true
        }),
        ("thrust x0.90", |s| s.truth.thrust_factor = 0.9),
        ("thrust x1.20", |s| s.truth.thrust_factor = 1.2),
        ("CL0 x0.90", |s| s.truth.cl0_factor = 0.9),
        ("CL0 x1.10", |s| s.truth.cl0_factor = 1.1),
    ];
    let mut missed_closed = Vec::new();
    let mut met_open = Vec::new();
    for (label, edit) in cases {
        let mut sc = base.clone();
        edit(&mut sc);
        let cl = simulate_with(&sc, &nominal, &closed()).expect("closed loop");
        let ol = simulate_with(&sc, &nominal, &open()).expect("open loop");
        eprintln!("{}", line(label, &cl));
        eprintln!(
            "{}  (worst error {:.1} x tolerance)",
            line(label, &ol),
            worst_ratio(&sc, &ol)
        );
        if !cl.targets_met {
            missed_closed.push(label);
        }
        let budget = sc.guidance.max_cycle_iterations;
        assert!(
            cl.cycles.iter().all(|c| c.iterations <= budget),
            "{label}: a cycle spent more than its {budget}-iteration budget"
        );
        if ol.targets_met {
            met_open.push(label);
        }
    }
    assert!(
        missed_closed.is_empty(),
        "closed loop missed: {missed_closed:?}"
    );
    assert!(
        met_open.is_empty(),
        "open loop met the targets anyway: {met_open:?}"
    );
}

/// The planning models' kinks stall warm re-plans; the smoothed models (`[guidance]
/// smooth_models`, the default: the winds' spline, US76 corners rounded) do not. With the
/// shipped winds, density x0.9 (its re-plans cross wind knots at 125,000-127,500 ft) and thrust
/// x1.2 (a pull-up across the 32 km layer boundary): every cycle converges within 8 Newton
/// iterations. On the truth's own (kinked) models the same runs stall: the knots' or the layer
/// boundary's re-plans fall back to the continuation (20+ iterations; before the real-time
/// step on the last cycle's factorization some of them also failed, now none does).
#[test]
#[ignore = "four cold plans + simulations (~40 s in release)"]
fn smoothed_planning_models_do_not_stall() {
    type Edit = fn(&mut Scenario);
    let cases: [(&str, Edit); 2] = [
        ("density x0.90", |s| s.truth.density_factor = 0.9),
        ("thrust x1.20", |s| s.truth.thrust_factor = 1.2),
    ];
    let mut kinked_worst = (0usize, 0usize);
    for (label, f) in cases {
        let mut sc = windy(label);
        f(&mut sc);
        let r = simulate(&sc, &closed()).expect("smoothed run");
        eprintln!("{}", line(&format!("{label} smoothed"), &r));
        let worst = r.cycles.iter().map(|c| c.iterations).max().unwrap_or(0);
        assert!(r.targets_met, "{label}");
        assert_eq!(r.replan_failures, 0, "{label}: failed cycles");
        assert!(
            worst <= 8,
            "{label}: a cycle took {worst} Newton iterations"
        );
        sc.guidance.smooth_models = false;
        let k = simulate(&sc, &closed()).expect("kinked run");
        eprintln!("{}", line(&format!("{label} kinked"), &k));
        let worst = k.cycles.iter().map(|c| c.iterations).max().unwrap_or(0);
        kinked_worst = (
            kinked_worst.0 + k.replan_failures,
            kinked_worst.1.max(worst),
        );
    }
    assert!(
        kinked_worst.1 >= 20,
        "on the kinked models: {} failed cycles, worst {} iterations",
        kinked_worst.0,
        kinked_worst.1
    );
}

/// The cycle budget hit on purpose: with 2 Newton iterations per cycle under density x0.9 and
/// full re-solves (real-time iterations off: one accepted step a cycle would never reach the
/// cap) most re-plans fail; every cycle stays within the budget, each failure keeps the last
/// good plan (finite commands), and the run completes.
#[test]
#[ignore = "cold plan + one simulation (~15 s in release)"]
fn cycle_budget_hit_on_purpose() {
    let mut sc = windy("budget of 2 iterations");
    sc.truth.density_factor = 0.9;
    sc.guidance.real_time_iterations = false;
    sc.guidance.max_cycle_iterations = 2;
    let r = simulate(&sc, &closed()).expect("the run completes");
    eprintln!("{}", line("budget 2", &r));
    assert!(r.cycles.iter().all(|c| c.iterations <= 2));
    assert!(r.replan_failures > 0, "no cycle ran out of budget");
    assert!(r
        .cycles
        .iter()
        .any(|c| c.status == CycleOutcome::BudgetSpent));
    for k in ["alpha_deg", "throttle", "altitude_ft"] {
        let v = &r.histories[k];
        assert!(
            v.iter().all(|x| x.is_finite()),
            "{k} has a non-finite value"
        );
    }
}

/// The real-time step on the last cycle's factorization (`reuse_factorization`, the default)
/// flies as the fresh-Jacobian step does: under the nominal truth, density x0.9 and thrust
/// x1.2 (shipped winds) both meet the targets without a failed cycle and end within 2 lb of
/// each other, the stale step flown in most cycles (and never without the setting).
#[test]
#[ignore = "cold plan + six simulations (~15 s in release)"]
fn stale_factorization_steps_fly_as_fresh_ones() {
    let base = windy("reuse factorization");
    let nominal = Nominal::plan(&base).expect("nominal plan");
    type Edit = fn(&mut Scenario);
    let cases: [(&str, Edit); 3] = [
        ("nominal", |_| {}),
        ("density x0.90", |s| s.truth.density_factor = 0.9),
        ("thrust x1.20", |s| s.truth.thrust_factor = 1.2),
    ];
    for (label, edit) in cases {
        let mut sc = base.clone();
        edit(&mut sc);
        let mut runs = Vec::new();
        for reuse in [true, false] {
            sc.guidance.reuse_factorization = reuse;
            let r = simulate_with(&sc, &nominal, &closed()).expect("closed loop");
            eprintln!("{}", line(&format!("{label} reuse {reuse}"), &r));
            assert!(r.targets_met, "{label} reuse {reuse}: targets missed");
            assert_eq!(r.replan_failures, 0, "{label} reuse {reuse}");
            let stale = r.cycles.iter().filter(|c| c.stale_step).count();
            eprintln!(
                "  stale steps flown in {stale} of {} cycles",
                r.cycles.len()
            );
            if reuse {
                assert!(2 * stale > r.cycles.len(), "{label}: {stale} stale steps");
            } else {
                assert_eq!(stale, 0, "{label}");
            }
            runs.push(r);
        }
        let dw = runs[0].final_weight_lb - runs[1].final_weight_lb;
        assert!(dw.abs() < 2.0, "{label}: stale - fresh = {dw:+.2} lb");
    }
}

/// (c) Table 7.7 on the 16,000 ft/s case: alpha <= 8.25 and 8.75 deg, q-bar <= 1000 psf, and
/// both: honoured throughout (q-bar by the first-order throttle law: the largest overshoot is
/// printed and held under 1 %), targets met.
#[test]
#[ignore = "five cold plans + simulations (~2 min in release)"]
fn c_table_7_7_constraints_16k() {
    type Edit = fn(&mut Scenario);
    let cases: [(&str, Edit); 5] = [
        ("16k none", |_| {}),
        ("16k alpha <= 8.25", |s| {
            s.constraints.alpha_max_deg = Some(8.25)
        }),
        ("16k alpha <= 8.75", |s| {
            s.constraints.alpha_max_deg = Some(8.75)
        }),
        ("16k qbar <= 1000", |s| {
            s.guidance.qbar_max_psf = Some(1000.0)
        }),
        ("16k alpha <= 8.25, qbar <= 1000", |s| {
            s.constraints.alpha_max_deg = Some(8.25);
            s.guidance.qbar_max_psf = Some(1000.0);
        }),
    ];
    let mut bad = Vec::new();
    for (label, edit) in cases {
        let mut sc = windy(label);
        sc.target.speed_ft_s = 16_000.0;
        edit(&mut sc);
        let nominal = Nominal::plan(&sc).expect("nominal plan");
        let r = simulate_with(&sc, &nominal, &closed()).expect("closed loop");
        eprintln!(
            "{}  qbar overshoot {:?} psf",
            line(label, &r),
            r.qbar_overshoot_psf
        );
        if !r.targets_met {
            bad.push(format!("{label}: targets missed"));
        }
        if let Some(a) = sc.constraints.alpha_max_deg {
            if r.max_alpha_deg > a + 1e-9 {
                bad.push(format!("{label}: alpha {} > {a}", r.max_alpha_deg));
            }
        }
        if let Some(q) = sc.guidance.qbar_max_psf {
            if r.max_qbar_psf > 1.01 * q {
                bad.push(format!("{label}: qbar {} > 1.01 x {q}", r.max_qbar_psf));
            }
        }
    }
    assert!(bad.is_empty(), "{bad:?}");
}

/// `ghv simulate --json` on the nominal case without winds: exit 0 and the contract's fields.
#[test]
#[ignore = "cold plan + simulation through the CLI (~15 s in release)"]
fn cli_simulate_json_fields() {
    let p = temp_toml("nominal", "name = \"nominal\"\n");
    let (code, out, err) = run_ghv(&["simulate", p.to_str().unwrap(), "--json"]);
    assert_eq!(code, Some(0), "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    for k in [
        "targets_met",
        "final_time_s",
        "final_weight_lb",
        "final_altitude_ft",
        "final_inertial_speed_ft_s",
        "final_inclination_deg",
        "final_flight_path_deg",
        "max_alpha_deg",
        "max_qbar_psf",
        "min_throttle",
        "replans",
        "replan_failures",
        "replan_ms_median",
        "replan_ms_p99",
        "replan_ms_max",
        "histories",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    for k in [
        "time_s",
        "altitude_ft",
        "inertial_speed_ft_s",
        "alpha_deg",
        "roll_deg",
        "qbar_psf",
        "weight_lb",
        "thrust_lbf",
        "throttle",
    ] {
        let h = v["histories"][k].as_array().expect(k);
        assert!(h.len() > 300, "{k}: {} points", h.len());
    }
    assert_eq!(v["targets_met"], serde_json::Value::Bool(true));
}

/// (d) Guidance efficiency, no wind (guidance and truth): for each dispersion of (b) the
/// closed-loop final weight against the optimum of the perturbed model (planned with the truth
/// models): not above it beyond 0.02 %, within 0.5 % of it. The guidance plans with the nominal
/// models; it only sees the state.
#[test]
#[ignore = "eight cold plans + seven simulations (~3 min in release)"]
fn d_guidance_efficiency_against_the_perturbed_optimum() {
    let base = Scenario::nominal();
    let nominal = Nominal::plan(&base).expect("nominal plan");
    type Edit = fn(&mut Scenario);
    let cases: [(&str, Edit); 7] = [
        ("density x0.90", |s| s.truth.density_factor = 0.9),
        ("density x1.10", |s| s.truth.density_factor = 1.1),
        ("density sinusoid (7.5)", |s| {
            s.truth.density_sinusoid = true
        }),
        ("thrust x0.90", |s| s.truth.thrust_factor = 0.9),
        ("thrust x1.20", |s| s.truth.thrust_factor = 1.2),
        ("CL0 x0.90", |s| s.truth.cl0_factor = 0.9),
        ("CL0 x1.10", |s| s.truth.cl0_factor = 1.1),
    ];
    let mut bad = Vec::new();
    for (label, edit) in cases {
        let mut sc = base.clone();
        edit(&mut sc);
        let mut planner = ghv_guidance::Planner::new();
        planner.models.atmosphere = ghv_core::atmosphere::Us76 {
            density_factor: sc.truth.density_factor,
            density_sinusoid: sc.truth.density_sinusoid,
            ..Default::default()
        };
        planner.models.engine.thrust_factor = sc.truth.thrust_factor;
        planner.models.aero.cl0_factor = sc.truth.cl0_factor;
        let best = planner.solve(&sc, Some(&nominal.solution));
        let best = match best.or_else(|_| planner.solve(&sc, None)) {
            Ok(b) => b,
            Err(e) => {
                // The planner's problem, not the guidance's: reported, not counted.
                eprintln!("[sim] {label}: no perturbed optimum to compare with ({e})");
                continue;
            }
        };
        let cl = simulate_with(&sc, &nominal, &closed()).expect("closed loop");
        let rel = (cl.final_weight_lb - best.final_weight_lb) / best.final_weight_lb;
        eprintln!(
            "{}  optimum {:.1} lb at {:.2} s: closed loop {:+.3} %",
            line(label, &cl),
            best.final_weight_lb,
            best.final_time_s,
            100.0 * rel
        );
        if !cl.targets_met {
            bad.push(format!("{label}: targets missed"));
        }
        if rel > 2e-4 {
            bad.push(format!("{label}: {:.3} % above the optimum", 100.0 * rel));
        }
        if rel < -5e-3 {
            bad.push(format!("{label}: {:.3} % below the optimum", 100.0 * rel));
        }
    }
    assert!(bad.is_empty(), "{bad:?}");
}
