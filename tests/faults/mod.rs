//! Fault injection (issue 14): `[faults]` of `ghv simulate` on the default scenario with the
//! shipped winds, each fault against the same run without it. The vehicle keeps flying the last
//! good plan, the telemetry (`fault_events`) says what the guidance did, and the run reports what
//! the fault cost. Slow (`#[ignore]`d, run by `.ci/run` in release); the README's fault table is
//! these lines.

use ghv_guidance::sim::{simulate_with, FaultEvent, Nominal, SimOptions, SimResult};
use ghv_guidance::Scenario;

fn windy() -> Scenario {
    let mut sc = Scenario::nominal();
    sc.guidance.wind = "default".into();
    sc.truth.wind = "default".into();
    sc
}

fn fly(label: &str, sc: &Scenario, nominal: &Nominal, base: Option<&SimResult>) -> SimResult {
    let r = simulate_with(sc, nominal, &SimOptions::default()).expect("closed loop");
    let dw = base.map_or(0.0, |b| r.final_weight_lb - b.final_weight_lb);
    eprintln!(
        "[fault] {label:<44} met {:<5} W {:9.1} lb ({dw:+.1} lb)  command faults {:>3}  \
         re-plans {} ({} failed)  max qbar {:.1} psf  tf {:.2} s  events {:?}",
        r.targets_met,
        r.final_weight_lb,
        r.command_faults,
        r.replans,
        r.replan_failures,
        r.max_qbar_psf,
        r.final_time_s,
        r.fault_events
            .iter()
            .map(|e| format!("{} at {:.2} s: {}", e.fault, e.time_s, e.guidance))
            .collect::<Vec<_>>()
    );
    r
}

fn event<'a>(r: &'a SimResult, fault: &str) -> &'a FaultEvent {
    r.fault_events
        .iter()
        .find(|e| e.fault == fault)
        .unwrap_or_else(|| panic!("no {fault} event in {:?}", r.fault_events))
}

/// Steps of one guidance cycle (the navigation faults last one cycle, every step refused).
fn steps_per_cycle(sc: &Scenario) -> usize {
    (1.0 / (sc.guidance.rate_hz * sc.truth.step_s)).round() as usize
}

#[test]
#[ignore = "one cold plan + eight simulations (~30 s in release)"]
fn faults_keep_the_last_good_plan_and_report_their_cost() {
    let sc = windy();
    let nominal = Nominal::plan(&sc).expect("nominal plan");
    let base = fly("none", &sc, &nominal, None);
    assert!(base.targets_met && base.fault_events.is_empty());
    assert_eq!(base.command_faults, 0);
    let mut bad = Vec::new();

    // Navigation NaN/Inf or a 10,000 ft position jump for one cycle, mid-flight and in the tail:
    // both calls refuse every state of that cycle, the last command is held, nothing else moves.
    type Edit = fn(&mut Scenario);
    let nav: [(&str, &str, &str, Edit); 3] = [
        (
            "NaN navigation, cycle at 60 s",
            "nav_nan",
            "navigation state not finite",
            |s| s.faults.nav_nan_at_s = 60.0,
        ),
        (
            "NaN navigation, cycle at 165 s (tail)",
            "nav_nan",
            "navigation state not finite",
            |s| s.faults.nav_nan_at_s = 165.0,
        ),
        (
            "position jump 10,000 ft, cycle at 60 s",
            "nav_jump",
            "navigation state jumped",
            |s| s.faults.nav_jump_at_s = 60.0,
        ),
    ];
    for (label, fault, said, edit) in nav {
        let mut f = sc.clone();
        edit(&mut f);
        let r = fly(label, &f, &nominal, Some(&base));
        let e = event(&r, fault);
        if e.guidance != said {
            bad.push(format!(
                "{label}: guidance said {:?}, not {said:?}",
                e.guidance
            ));
        }
        if r.command_faults != steps_per_cycle(&sc) {
            bad.push(format!("{label}: {} command faults", r.command_faults));
        }
        if !r.targets_met || r.replan_failures != base.replan_failures {
            bad.push(format!(
                "{label}: met {} failures {}",
                r.targets_met, r.replan_failures
            ));
        }
        // One cycle on the held command costs next to nothing on the nominal flight.
        if (r.final_weight_lb - base.final_weight_lb).abs() > 5.0 {
            bad.push(format!("{label}: weight {:.1}", r.final_weight_lb));
        }
    }

    // The re-plan budget cut to zero: every cut cycle fails (budget spent) and the vehicle flies
    // the last good plan through them.
    for (at, cycles) in [(60.0, 10u32), (120.0, 30)] {
        let mut f = sc.clone();
        f.faults.budget_zero_at_s = at;
        f.faults.budget_zero_cycles = cycles;
        let label = format!("re-plan budget zero, {cycles} cycles from {at} s");
        let r = fly(&label, &f, &nominal, Some(&base));
        let e = event(&r, "budget_zero");
        if e.guidance != "cycle iteration budget spent" {
            bad.push(format!("{label}: guidance said {:?}", e.guidance));
        }
        // The cut cycles before the open-loop tail re-plan (and fail); the tail's do not.
        let cut: Vec<_> = r
            .cycles
            .iter()
            .filter(|c| c.time_s >= at - 1e-9 && c.time_s < at + f64::from(cycles) - 1e-9)
            .collect();
        let due = cut.len();
        let spent = cut
            .iter()
            .filter(|c| c.iterations == 0 && !c.status.converged())
            .count();
        if spent != due || due == 0 || r.replan_failures < spent {
            bad.push(format!("{label}: {spent} of {due} cut cycles failed"));
        }
        if !r.targets_met || r.command_faults != 0 {
            bad.push(format!(
                "{label}: met {} command faults {}",
                r.targets_met, r.command_faults
            ));
        }
    }

    // A late re-plan: the calls before it are skipped, then it runs.
    for (at, late) in [(60.0, 0.5), (150.0, 3.0)] {
        let mut f = sc.clone();
        f.faults.late_cycle_at_s = at;
        f.faults.late_cycle_s = late;
        let label = format!("re-plan at {at} s {late} s late");
        let r = fly(&label, &f, &nominal, Some(&base));
        let e = event(&r, "late_cycle");
        if e.guidance != format!("re-plan delayed {late} s") || (e.time_s - at).abs() > 1e-6 {
            bad.push(format!("{label}: event {e:?}"));
        }
        if !r.targets_met || r.replan_failures != base.replan_failures {
            bad.push(format!(
                "{label}: met {} failures {}",
                r.targets_met, r.replan_failures
            ));
        }
    }

    // A stuck throttle where the q-bar law throttles (16,000 ft/s under q-bar <= 1000 psf throttles
    // between about 6 and 29 s): held below full from 10 s on, the vehicle flies on under-powered
    // and the guidance, re-planning on its own models, still reaches the targets at a cost in fuel.
    let mut q = sc.clone();
    q.target.speed_ft_s = 16_000.0;
    q.guidance.qbar_max_psf = Some(1000.0);
    let q_nominal = Nominal::plan(&q).expect("16k q-bar plan");
    let q_base = fly("16k q-bar <= 1000 psf, none", &q, &q_nominal, None);
    let mut qs = q.clone();
    qs.faults.throttle_stuck_at_s = 10.0;
    let r = fly(
        "16k q-bar <= 1000 psf, throttle stuck from 10 s",
        &qs,
        &q_nominal,
        Some(&q_base),
    );
    let e = event(&r, "throttle_stuck");
    let held: f64 = e
        .guidance
        .strip_prefix("throttle held at ")
        .and_then(|v| v.parse().ok())
        .unwrap_or(f64::NAN);
    if !(held > q.guidance.throttle_min && held < 1.99) {
        bad.push(format!(
            "stuck throttle: held at {held} (not where the law throttles)"
        ));
    }
    if !r.targets_met || !q_base.targets_met {
        bad.push(format!(
            "stuck throttle: met {} (none {})",
            r.targets_met, q_base.targets_met
        ));
    }
    if r.final_weight_lb > q_base.final_weight_lb - 1_000.0 {
        bad.push(format!(
            "stuck throttle: weight {:.1} against {:.1} without it",
            r.final_weight_lb, q_base.final_weight_lb
        ));
    }
    if r.max_qbar_psf > 1.01 * 1000.0 {
        bad.push(format!("stuck throttle: max qbar {:.1}", r.max_qbar_psf));
    }
    assert!(bad.is_empty(), "{bad:?}");
}
