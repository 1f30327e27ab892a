//! Monte Carlo campaigns (issue 14): `ghv campaign` and `ghv_guidance::campaign` on a coarse
//! spec (M = 50, 0.2 s steps, re-plans at 0.2 Hz, 4 runs), fast enough for CI. The parsing,
//! distribution and Clopper-Pearson unit tests are in ghv-guidance (`campaign::tests`).

use crate::common::run_ghv;
use ghv_guidance::campaign::{run_campaign, run_one, CampaignSpec, RunRecord};
use ghv_guidance::config::{GuidanceConfig, TruthConfig};
use ghv_guidance::sim::Nominal;
use ghv_guidance::truth::TruthSim;

const SPEC: &str = r#"
name = "coarse campaign"
[campaign]
runs = 4
seed = 9
[solver]
nodes = 50
[guidance]
rate_hz = 0.2
[truth]
step_s = 0.2
[dispersions]
density_factor = { uniform = [0.95, 1.05] }
thrust_factor = { normal = [1.05, 0.03] }
initial_altitude_error_ft = { uniform = [-200, 200] }
initial_speed_error_ft_s = { uniform = [-50, 50] }
wind_scale = { choice = [0.5, 1.0] }
attitude_lag_s = 0.3
"#;

/// A record without its wall time (`max_cycle_ms`, the one field that differs between flights).
fn timeless(r: &RunRecord) -> RunRecord {
    RunRecord {
        max_cycle_ms: 0.0,
        ..r.clone()
    }
}

#[test]
fn campaign_records_do_not_depend_on_threads_and_rerun_matches() {
    let spec = CampaignSpec::from_toml(SPEC).unwrap();
    let nominal = Nominal::plan(&spec.scenario).unwrap();
    let mut s = spec.settings;
    s.threads = 1;
    let one = run_campaign(&spec, &nominal, &s, &|| {}).unwrap();
    s.threads = 2;
    let two = run_campaign(&spec, &nominal, &s, &|| {}).unwrap();
    assert_eq!(one.len(), 4);
    for (a, b) in one.iter().zip(&two) {
        assert_eq!(timeless(a), timeless(b), "run {}", a.id);
        assert!(a.reason.is_none(), "run {}: {:?}", a.id, a.reason);
        assert!(a.replans > 0 && a.final_weight_lb.is_some());
    }
    // Ids in order, distinct seeds and draws, each draw in its range.
    for (i, r) in one.iter().enumerate() {
        assert_eq!(r.id, i as u64);
        let d = &r.draws;
        assert!((0.95..1.05).contains(&d["density_factor"]), "{d:?}");
        assert!([0.5, 1.0].contains(&d["wind_scale"]), "{d:?}");
        assert_eq!(d["attitude_lag_s"], 0.3);
    }
    assert_ne!(one[0].draws, one[1].draws);
    let again = run_one(&spec, &nominal, s.seed, 2);
    assert_eq!(timeless(&again), timeless(&one[2]));
}

/// The new `[truth]` keys put the truth's initial state off the plan's by what they say.
#[test]
fn truth_initial_errors_offset_the_initial_state() {
    let cfg = GuidanceConfig::default();
    let wind = ghv_core::wind::WindTable::default();
    let plain = TruthSim::new(&cfg, &TruthConfig::default(), wind.clone()).unwrap();
    let off = TruthConfig {
        initial_altitude_error_ft: 300.0,
        initial_speed_error_ft_s: -150.0,
        initial_weight_error_lb: 1000.0,
        ..TruthConfig::default()
    };
    let dispersed = TruthSim::new(&cfg, &off, wind).unwrap();
    let norm = |v: &[f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let (a, b) = (plain.nav(), dispersed.nav());
    assert_close!(
        norm(&b.r_eci_ft) - norm(&a.r_eci_ft),
        300.0,
        1e-6,
        "altitude offset"
    );
    assert_close!(
        norm(&b.v_eci_ft_s) - norm(&a.v_eci_ft_s),
        -150.0,
        1e-9,
        "speed offset"
    );
    assert_close!(b.weight_lb - a.weight_lb, 1000.0, 1e-9, "weight offset");
}

fn drop_ms(line: &str) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(line).unwrap();
    v.as_object_mut().unwrap().remove("max_cycle_ms");
    v
}

#[test]
fn cli_campaign_out_rerun_and_unknown_keys() {
    let dir = std::env::temp_dir().join(format!("ghv-campaign-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("spec.toml");
    std::fs::write(&spec, SPEC).unwrap();
    let (spec, out) = (spec.to_str().unwrap(), dir.join("out"));
    let out_s = out.to_str().unwrap();

    let (code, stdout, stderr) =
        run_ghv(&["campaign", spec, "--runs", "3", "--out", out_s, "--json"]);
    assert_eq!(code, Some(0), "{stderr}");
    let summary: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary, file);
    assert_eq!(summary["runs"], 3);
    let lines: Vec<String> = std::fs::read_to_string(out.join("runs.jsonl"))
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    assert_eq!(lines.len(), 3);
    let keys = [
        "id",
        "seed",
        "draws",
        "targets_met",
        "final_weight_lb",
        "altitude_error_ft",
        "speed_error_ft_s",
        "flight_path_error_deg",
        "inclination_error_deg",
        "replans",
        "replan_failures",
        "max_cycle_iterations",
        "command_faults",
        "max_cycle_ms",
        "reason",
    ];
    let first: serde_json::Value = serde_json::from_str(&lines[0]).unwrap();
    for k in keys {
        assert!(first.get(k).is_some(), "runs.jsonl lacks {k}: {}", lines[0]);
    }
    let successes = lines
        .iter()
        .filter(|l| l.contains("\"targets_met\":true"))
        .count();
    assert_eq!(summary["successes"], successes);

    let (code, stdout, stderr) = run_ghv(&["campaign", spec, "--rerun", "1"]);
    assert_eq!(code, Some(0), "{stderr}");
    assert_eq!(drop_ms(stdout.trim()), drop_ms(&lines[1]));

    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[dispersions]\ndensity = { uniform = [0.9, 1.1] }\n").unwrap();
    let (code, _, stderr) = run_ghv(&["campaign", bad.to_str().unwrap()]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("dispersions.density"), "{stderr}");
    std::fs::write(
        &bad,
        "[dispersions]\nthrust_factor = { uniform = [1.2, 0.9] }\n",
    )
    .unwrap();
    let (code, _, stderr) = run_ghv(&["campaign", bad.to_str().unwrap()]);
    assert_eq!(code, Some(2));
    assert!(
        stderr.contains("dispersions.thrust_factor") && stderr.contains("above"),
        "{stderr}"
    );
    let (code, _, _) = run_ghv(&["campaign", spec, "--runs", "x"]);
    assert_eq!(code, Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The attitude lag is solved exactly through a step (the command is held): after one step of h
/// the flown alpha is a_c + (a_0 - a_c) exp(-h / tau), for a lag far below the step as well as
/// above it; the closed loop then flies with a 0.0005 s lag (it left the alpha envelope in the
/// first second before).
#[test]
fn attitude_lag_is_exact_for_any_time_constant() {
    use ghv_guidance::guidance::Command;
    let cfg = GuidanceConfig::default();
    for lag in [0.0005, 0.006, 0.3] {
        let truth = TruthConfig {
            attitude_lag_s: lag,
            ..TruthConfig::default()
        };
        let mut sim = TruthSim::new(&cfg, &truth, ghv_core::wind::WindTable::default()).unwrap();
        let c0 = Command {
            alpha_deg: 8.0,
            bank_deg: 0.0,
            throttle: 2.0,
            eta: 1.0,
        };
        sim.step(&c0, 100.0).unwrap();
        let c1 = Command {
            alpha_deg: 10.0,
            bank_deg: 5.0,
            ..c0
        };
        let h = truth.step_s;
        sim.step(&c1, 100.0).unwrap();
        let att = sim.flown_attitude(&c1);
        let decay = (-h / lag).exp();
        assert_close!(
            att.alpha.to_degrees(),
            10.0 + (8.0 - 10.0) * decay,
            1e-12,
            "alpha, lag {lag}"
        );
        assert_close!(
            att.roll.to_degrees(),
            5.0 * (1.0 - decay),
            1e-12,
            "roll, lag {lag}"
        );
    }
    let sc = ghv_guidance::Scenario::from_toml(
        "[solver]\nnodes = 50\n[guidance]\nrate_hz = 0.2\n[truth]\nattitude_lag_s = 0.0005\n",
    )
    .unwrap();
    let r = ghv_guidance::sim::simulate(&sc, &Default::default()).unwrap();
    assert!(
        r.targets_met,
        "{:?}",
        (r.altitude_error_ft, r.inclination_error_deg)
    );
}

/// A start heavier than the plan (the truth's initial weight 1,000 lb above it) is flown: the
/// guidance's weight check is a band around the last good weight, not the plan's m0. A weight
/// rising by more than NAV_WEIGHT_RISE_LB between two states is still refused.
#[test]
fn heavier_start_is_flown_and_rising_weight_refused() {
    use ghv_guidance::guidance::{Guidance, NavFault, NAV_WEIGHT_RISE_LB};
    let sc = ghv_guidance::Scenario::from_toml(
        "[solver]\nnodes = 50\n[guidance]\nrate_hz = 0.2\n[truth]\nstep_s = 0.2\ninitial_weight_error_lb = 1000\n",
    )
    .unwrap();
    let nominal = Nominal::plan(&sc).unwrap();
    let r = ghv_guidance::sim::simulate_with(&sc, &nominal, &Default::default()).unwrap();
    assert!(
        r.targets_met,
        "{:?}",
        (r.altitude_error_ft, r.inclination_error_deg)
    );
    assert_eq!(r.command_faults, 0);
    // About 1,000 lb of the extra weight is still aboard at the end (less what the
    // heavier vehicle burns flying longer), against the undispersed run.
    let plain = ghv_guidance::Scenario::from_toml(
        "[solver]\nnodes = 50\n[guidance]\nrate_hz = 0.2\n[truth]\nstep_s = 0.2\n",
    )
    .unwrap();
    let p = ghv_guidance::sim::simulate_with(&plain, &nominal, &Default::default()).unwrap();
    let gain = r.final_weight_lb - p.final_weight_lb;
    assert!(gain > 0.0 && gain < 1000.0, "{gain}");

    let cfg = sc.guidance_config().unwrap();
    let mut g = Guidance::new_boxed(
        &cfg,
        nominal.planning.clone(),
        Some(&nominal.solution.nodes),
    )
    .unwrap();
    let truth = TruthSim::new(&cfg, &TruthConfig::default(), Default::default()).unwrap();
    let mut nav = truth.nav();
    assert!(g.command(&nav).1.is_none());
    nav.weight_lb += NAV_WEIGHT_RISE_LB + 1.0;
    assert_eq!(g.command(&nav).1, Some(NavFault::Mass));
    nav.weight_lb = 2.0 * cfg.initial_weight_lb;
    assert_eq!(g.command(&nav).1, Some(NavFault::Mass));
}
