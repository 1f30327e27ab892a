//! The cold-start envelope (issue 11): seeded random scenarios over the ranges, each
//! cold-solved from the scenario alone and checked as an optimum, and the shipped atlas
//! re-derived from its parents. Both are `#[ignore]`d and run by `.ci/run`. The envelope test
//! was `gap_envelope_cold_start` (not run by CI) until session 20, when its optimality checks
//! passed on all 40 draws: a relaxed solution re-flown with each interval's blend weight held
//! (as solved), the bumps re-targeted on the control law by a six-unknown family. Run it with
//! `cargo test --release --test integration envelope_draws_cold_start -- --ignored --nocapture`
//! (`GHV_ENVELOPE_DRAWS=6,16` for those draws only, `GHV_ENVELOPE_SEED=7` for another seed's).

use crate::ascent::{retarget, retarget_bump, terminal_errors, z_start, Replay};
use crate::common::assert_targets_met;
use ghv_guidance::atlas::{envelope_scenarios, rederive_atlas, ATLAS_BUILD_SEED};
use ghv_guidance::{Planner, Scenario, Solution};

/// Seed of the test's draws: not the atlas build's ([`ATLAS_BUILD_SEED`]).
const ENVELOPE_SEED: u64 = 0x11_2026;
/// Draws of the test.
const ENVELOPE_DRAWS: usize = 40;

/// Quantile `q` of sorted `v` (nearest rank).
fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let i = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    v[i]
}

/// The terminal conditions' tolerances (ft, ft/s, deg, deg) of the RK4 re-flight.
const REFLIGHT_TOL: [f64; 4] = [100.0, 5.0, 0.05, 0.01];

/// The terminal errors of the RK4 re-flight (10 ms) of the solution's control law as solved
/// (`ControlLaw::as_solved_at`: on each interval the maximizer of H at the cubic-Hermite states
/// and costates on the branch, and with the blend, that the solve chose there).
fn reflight_miss(sc: &Scenario, s: &Solution) -> Result<[f64; 4], String> {
    let rp = Replay::new(s, 0.01);
    let law = Planner::new()
        .control_law(sc, s)
        .map_err(|e| format!("no control law: {e}"))?;
    let t_f = law.final_time_s();
    rp.fly_relaxed(rp.tf_s, &|tau| {
        law.as_solved_at(tau * t_f).expect("control law")
    })
    .map(|t| terminal_errors(sc, &t))
    .map_err(|e| format!("RK4 re-flight failed: {e}"))
}

/// Envelope draw 6 (its roll reverses by 89 deg between two intervals of the uniform grid,
/// and by 73 deg at another time): deferred-corrected on the grid clustered at its reversals
/// (the default, `[solver] reversal_grid`) its control law's RK4 re-flight meets the terminal
/// conditions; on the uniform grid (`reversal_grid = false`) it misses by more than 100 ft.
/// The two weights agree within 1 lb (the grids' discretization errors).
#[test]
#[ignore = "two cold solves and RK4 re-flights (~5 s in release)"]
fn reversal_grid_resolves_the_roll_reversals_of_draw_6() {
    let mut sc = envelope_scenarios(ENVELOPE_SEED, 7).remove(6);
    sc.solver.deferred_correction = Some(true);
    let clustered = Planner::new().solve(&sc, None).expect("draw 6");
    let mut uniform_sc = sc.clone();
    uniform_sc.solver.reversal_grid = Some(false);
    let uniform = Planner::new()
        .solve(&uniform_sc, None)
        .expect("draw 6, uniform");
    assert!(
        clustered.start.contains("re-solved on a grid clustered") && clustered.corrected,
        "{}",
        clustered.start
    );
    assert!(!clustered.grid.is_uniform() && uniform.grid.is_uniform());
    assert!(uniform.corrected, "{}", uniform.start);
    let (ec, eu) = (
        reflight_miss(&sc, &clustered).unwrap(),
        reflight_miss(&uniform_sc, &uniform).unwrap(),
    );
    eprintln!(
        "draw 6: clustered {:.2} lb, re-flight miss {ec:?}; uniform {:.2} lb, miss {eu:?}",
        clustered.final_weight_lb, uniform.final_weight_lb
    );
    assert!((0..4).all(|i| ec[i].abs() <= REFLIGHT_TOL[i]), "{ec:?}");
    assert!(eu[0].abs() > REFLIGHT_TOL[0], "{eu:?}");
    assert!((clustered.final_weight_lb - uniform.final_weight_lb).abs() < 1.0);
}

/// Envelope draw 11 keeps relaxed switches (a push-over of about one interval at 4 s, alpha at
/// its lower end with the roll flipped, blended at 4 midpoints): its relaxed control law,
/// each interval's blend weight held over it as the midpoint scheme solves it
/// (`ControlLaw::as_solved_at`), re-flies by RK4 within the terminal tolerances. Weighted at
/// each time by its own H gap instead, the re-flight missed by 5,000 ft (session 19).
#[test]
#[ignore = "a cold solve that spends the budget and an RK4 re-flight (~2 s in release)"]
fn relaxed_switches_of_draw_11_refly_as_solved() {
    let mut sc = envelope_scenarios(ENVELOPE_SEED, 12).remove(11);
    sc.solver.deferred_correction = Some(true);
    let s = Planner::new().solve(&sc, None).expect("draw 11");
    assert!(
        s.mix_eps > 0.0 && s.start.contains("switches relaxed"),
        "{}",
        s.start
    );
    let e = reflight_miss(&sc, &s).unwrap();
    eprintln!(
        "draw 11: {:.2} lb, re-flight miss {e:?}; {}",
        s.final_weight_lb, s.start
    );
    assert!((0..4).all(|i| e[i].abs() <= REFLIGHT_TOL[i]), "{e:?}");
}

/// Seed 23's draw 31 (latitude 43.6 deg to an 86.2 deg inclination, alpha <= 7.9 deg), at the
/// edge of the atlas's cover (its nearest entries at scaled distances 1.00-1.47): every straight
/// path from an entry folds short of it, entry 55's at s = 0.994, and it failed within the cold
/// budget until a try that stalls near the goal finished one parameter group at a time
/// (`ColdStartSettings::atlas_staged_reached`). It converges within the budget, meets its
/// target, and is within 0.05 % of the best weight CasADi + IPOPT finds
/// (`benches/peers/envelope_peer.py`, trapezoidal collocation on M = 100: 228,559.6 lb from
/// ghv's solution; its straight-line starts end lighter, 227,479-228,428 lb).
#[test]
#[ignore = "a cold solve that spends most of the budget (~1 s in release)"]
fn atlas_edge_draw_converges_by_the_staged_finish() {
    let sc = envelope_scenarios(23, 32).remove(31);
    let s = Planner::new().solve(&sc, None).expect("seed 23 draw 31");
    assert_targets_met(&sc, &s);
    assert!(s.max_alpha_deg <= sc.constraints.alpha_max_deg.unwrap() + 1e-6);
    let peer = 228_559.6;
    assert!(
        s.final_weight_lb >= peer * (1.0 - 5e-4),
        "{} lb against the peer's {peer}",
        s.final_weight_lb
    );
    eprintln!(
        "seed 23 draw 31: {:.2} lb, {} iterations; {}",
        s.final_weight_lb, s.newton_iterations, s.start
    );
}

/// The checks of one converged envelope solution (issue 11, Validation): the solver's terminal
/// conditions ([`assert_targets_met`]) and alpha bound; the RK4 re-flight (10 ms) of its
/// controls within 100 ft, 5 ft/s, 0.05 deg, 0.01 deg, the controls at any time the maximizer
/// of H at the cubic-Hermite states and costates (`Planner::control_law`: the deferred-corrected
/// nodes are fourth-order accurate, and an interpolation of the node controls would add its
/// own error, ~1,000 ft on the steep pull-ups when linear); the control law with a bump of
/// +/-0.1 deg on tau in [0.15, 0.45], re-targeted ([`retarget_bump`]), ends lighter than the
/// re-targeted unperturbed law (as `f_optimality_against_retargeted_perturbations`, on 50 ms
/// RK4 steps). The failures.
fn check_optimum(sc: &Scenario, s: &Solution) -> Vec<String> {
    let name = sc.name.clone().unwrap_or_default();
    let mut bad = Vec::new();
    if let Err(e) = std::panic::catch_unwind(|| assert_targets_met(sc, s)) {
        let msg = e
            .downcast_ref::<String>()
            .cloned()
            .unwrap_or_else(|| "targets not met".into());
        bad.push(format!("{name}: {msg}"));
    }
    if let Some(amax) = sc.constraints.alpha_max_deg {
        if s.max_alpha_deg > amax + 1e-6 {
            bad.push(format!(
                "{name}: alpha {:.4} deg above the bound {amax:.4}",
                s.max_alpha_deg
            ));
        }
    }
    if !s.corrected {
        bad.push(format!("{name}: not deferred-corrected: {}", s.start));
    }
    let mut reflight = None;
    match reflight_miss(sc, s) {
        Ok(e) if (0..4).any(|i| e[i].abs() > REFLIGHT_TOL[i]) => {
            bad.push(format!("{name}: RK4 re-flight misses the target by {e:?}"))
        }
        Ok(e) => reflight = Some(e),
        Err(e) => {
            bad.push(format!("{name}: {e}"));
            return bad;
        }
    }
    // Re-targeted as it is re-flown: the control law.
    let rp = match Planner::new().control_law(sc, s) {
        Ok(law) => Replay::new(s, 0.05).with_law(&law),
        Err(e) => {
            bad.push(format!("{name}: no control law: {e}"));
            return bad;
        }
    };
    let none = |_: f64| 0.0;
    let (base, zb) = match retarget(&rp, sc, &none, z_start(rp.tf_s)) {
        Ok((t, z, _)) => (t, z),
        Err(e) => {
            bad.push(format!("{name}: the optimum does not re-target: {e}"));
            return bad;
        }
    };
    let (t0, t1, amp) = (0.15, 0.45, 0.1f64.to_radians());
    let mut dw = Vec::new();
    for sign in [1.0, -1.0] {
        let bump = move |tau: f64| {
            if tau <= t0 || tau >= t1 {
                0.0
            } else {
                let x = std::f64::consts::PI * (tau - t0) / (t1 - t0);
                sign * amp * x.sin().powi(2)
            }
        };
        match retarget_bump(&rp, sc, &bump, zb, &format!("{name}: bump {sign:+}")) {
            Ok((t, _, _)) if t.weight_lb >= base.weight_lb => bad.push(format!(
                "{name}: bump {sign:+} ends at {:.4} lb >= optimum {:.4} lb",
                t.weight_lb, base.weight_lb
            )),
            Ok((t, _, _)) => dw.push(format!("{:+.3}", t.weight_lb - base.weight_lb)),
            Err(e) => bad.push(format!("{name}: bump {sign:+} does not re-target: {e}")),
        }
    }
    let e = reflight.map_or(String::new(), |e| {
        format!(
            "{:+.0} ft {:+.2} ft/s {:+.4} deg {:+.4} deg",
            e[0], e[1], e[2], e[3]
        )
    });
    eprintln!(
        "{name}: re-flight {e}; re-targeted {:.3} lb (solver {:.3}), bumps +/- end {} lb",
        base.weight_lb,
        s.final_weight_lb,
        dw.join(" / ")
    );
    bad
}

/// Issue 11, Validation: 40 seeded draws over exactly the ranges (a quarter with
/// alpha_max 7.5-10 deg; the atlas was built from other draws) each converge from a cold
/// start and are an optimum ([`check_optimum`]). Prints each solve (entry used, Newton
/// iterations, wall time) and the distributions.
#[test]
#[ignore = "40 cold solves and their optimality checks (~20 s in release)"]
fn envelope_draws_cold_start_to_optima() {
    assert_ne!(ENVELOPE_SEED, ATLAS_BUILD_SEED);
    // GHV_ENVELOPE_SEED=7: another seed's draws (to study them; the test's is its own).
    let seed = std::env::var("GHV_ENVELOPE_SEED")
        .ok()
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(ENVELOPE_SEED);
    let mut scenarios = envelope_scenarios(seed, ENVELOPE_DRAWS);
    // The solutions checked are the fourth-order ones (`solver.deferred_correction`).
    for sc in &mut scenarios {
        sc.solver.deferred_correction = Some(true);
    }
    assert_eq!(
        scenarios
            .iter()
            .filter(|s| s.constraints.alpha_max_deg.is_some())
            .count(),
        ENVELOPE_DRAWS / 4
    );
    let mut planner = Planner::new();
    let (mut t_all, mut its_all) = (Vec::new(), Vec::new());
    let mut failures = Vec::new();
    let mut solved = Vec::new();
    eprintln!(
        "{:>3} {:>6} {:>7} {:>5} {:>7} {:>6} {:>7} {:>7} {:>6} {:>5} | {:>4} {:>6} {:>8} {:>9}  start / reason",
        "#", "lat", "lon", "inc", "h0", "v0", "w0", "hf", "vf", "amax", "conv", "its", "time ms", "W lb"
    );
    // GHV_ENVELOPE_DRAWS=6,16: only those draws (to study them; the test asks for all).
    let only: Option<Vec<usize>> = std::env::var("GHV_ENVELOPE_DRAWS")
        .ok()
        .map(|v| v.split(',').filter_map(|k| k.trim().parse().ok()).collect());
    for (k, sc) in scenarios.iter().enumerate() {
        if only.as_ref().is_some_and(|o| !o.contains(&k)) {
            continue;
        }
        let t0 = std::time::Instant::now();
        let r = planner.solve(sc, None);
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        t_all.push(ms);
        let (i, t) = (&sc.initial, &sc.target);
        let head = format!(
            "{k:>3} {:>6.1} {:>7.1} {:>5.1} {:>7.0} {:>6.0} {:>7.0} {:>7.0} {:>6.0} {:>5}",
            i.latitude_deg,
            i.longitude_deg,
            t.inclination_deg,
            i.altitude_ft,
            i.speed_ft_s,
            i.weight_lb,
            t.altitude_ft,
            t.speed_ft_s,
            sc.constraints
                .alpha_max_deg
                .map_or("-".to_string(), |a| format!("{a:.1}"))
        );
        match r {
            Ok(s) => {
                its_all.push(s.newton_iterations as f64);
                eprintln!(
                    "{head} | {:>4} {:>6} {ms:>8.0} {:>9.1}  {}",
                    "yes", s.newton_iterations, s.final_weight_lb, s.start
                );
                solved.push((sc, s));
            }
            Err(e) => {
                eprintln!("{head} | {:>4} {:>6} {ms:>8.0} {:>9}  {e}", "no", "-", "-");
                failures.push(format!("{}: not converged: {e}", k));
            }
        }
    }
    let ok = solved.len();
    for v in [&mut t_all, &mut its_all] {
        v.sort_by(f64::total_cmp);
    }
    eprintln!("converged {ok} of {}", scenarios.len());
    for (name, v) in [
        ("cold solve wall time, all (ms)", &t_all),
        ("Newton iterations, converged", &its_all),
    ] {
        eprintln!(
            "{name}: median {:.0}, p90 {:.0}, max {:.0}",
            quantile(v, 0.5),
            quantile(v, 0.9),
            quantile(v, 1.0)
        );
    }
    for (sc, s) in &solved {
        failures.extend(check_optimum(sc, s));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The shipped atlas is what `ghv atlas build` produces: every entry, continued from its
/// parent's stored data the way the build reached it, converges to the stored nodes within
/// 1e-6 (each component relative to max(1, |value|); the data are f32, ~6e-8 relative).
#[test]
#[ignore = "re-derives every atlas entry (a few minutes in release)"]
fn atlas_entries_rederive_from_their_parents() {
    let atlas = ghv_core::ocp::atlas::ATLAS;
    let r = rederive_atlas(atlas).expect("re-derivation");
    let mut bad = Vec::new();
    for (k, (ok, worst)) in r.iter().enumerate() {
        if !ok || *worst > 1e-6 {
            bad.push(format!(
                "atlas:{k} (parent {:?}): converged {ok}, worst difference {worst:e}",
                atlas[k].parent
            ));
        }
    }
    let worst = r.iter().map(|x| x.1).fold(0.0, f64::max);
    eprintln!(
        "{} entries re-derived, worst difference {worst:e}, {} bytes",
        r.len(),
        ghv_core::ocp::atlas::atlas_bytes()
    );
    assert!(
        bad.is_empty(),
        "{}\nrun ghv atlas build --out crates/ghv-core/src/ocp/atlas_data.rs",
        bad.join("\n")
    );
}

/// The nominal case at another longitude is the same problem rotated about the polar axis
/// (`ghv_core::ocp::solve_cold`): the same optimum and the same Newton work as at the stored
/// seed's longitude; the hemisphere mirror (latitude -28.5 deg, heading 180 deg - psi) gives
/// the same optimum too.
#[test]
fn longitude_and_mirror_symmetries_are_exact() {
    let mut planner = Planner::new();
    let nominal = planner.solve(&Scenario::nominal(), None).expect("nominal");
    assert_eq!(
        nominal.start,
        "cold (from the stored nominal solution) on the smoothed models, then the exact ones"
    );
    let w0 = nominal.final_weight_lb;
    for lon in [0.0, 100.0, -170.0, 179.9] {
        let mut sc = Scenario::nominal();
        sc.initial.longitude_deg = lon;
        let s = planner.solve(&sc, None).expect("rotated nominal");
        assert_close!(s.final_weight_lb, w0, 1e-9, format!("weight at {lon} deg"));
        assert_eq!(
            s.newton_iterations, nominal.newton_iterations,
            "at {lon} deg"
        );
        assert!(s.start.contains("rotated"), "{}", s.start);
        // The histories are the goal's, not the image's: the start at the goal's longitude.
        assert_within!(
            s.histories["longitude_deg"][0],
            lon,
            1e-9,
            "initial longitude"
        );
        assert_within!(
            s.histories["latitude_deg"][0],
            28.5,
            1e-9,
            "initial latitude"
        );
    }
    let psi = nominal.histories["heading_deg"][0];
    let mut sc = Scenario::nominal();
    sc.initial.latitude_deg = -28.5;
    sc.initial.longitude_deg = 30.0;
    sc.initial.heading_deg = Some(180.0 - psi);
    let s = planner.solve(&sc, None).expect("mirrored nominal");
    assert!(s.start.contains("mirrored"), "{}", s.start);
    assert_close!(s.final_weight_lb, w0, 1e-9, "mirrored weight");
    assert_within!(
        s.histories["latitude_deg"][0],
        -28.5,
        1e-9,
        "initial latitude"
    );
    assert_within!(
        s.histories["heading_deg"][0],
        180.0 - psi,
        1e-9,
        "initial heading"
    );
    assert_within!(s.final_inclination_deg, 51.6, 1e-6, "mirrored inclination");
    // The bank history mirrors: the same magnitude, the opposite sign.
    let (b0, b1) = (&nominal.histories["bank_deg"], &s.histories["bank_deg"]);
    for (a, b) in b0.iter().zip(b1) {
        assert_within!(*b, -*a, 1e-6, "mirrored bank (deg)");
    }
}

/// Which start the tabled cases of tests/ascent (Tables 7.1-7.5 and the alpha bound across the
/// range) take: the atlas is tried only for entries nearer than the stored seed, so a tabled
/// case whose nearest stored solution is the seed solves exactly as before the atlas.
#[test]
fn tabled_cases_nearest_stored_solution() {
    use crate::ascent::{HF_TABLE, TABLE_7_1};
    use crate::common::scenario;
    use ghv_core::ocp::atlas::{nearest_entries, ATLAS};
    let mut cases = Vec::new();
    for &(h0, _, _) in TABLE_7_1.iter() {
        cases.push(scenario(h0, 130_000.0, 14_000.0, None));
    }
    for (h0, vf) in [
        (90_000.0, 14_000.0),
        (90_000.0, 16_000.0),
        (75_000.0, 16_000.0),
    ] {
        for &hf in HF_TABLE.iter() {
            cases.push(scenario(h0, hf, vf, None));
        }
    }
    for (hf, vf) in [
        (130_000.0, 14_000.0),
        (130_000.0, 16_000.0),
        (150_000.0, 16_000.0),
        (170_000.0, 16_000.0),
    ] {
        cases.push(scenario(85_000.0, hf, vf, Some(8.5)));
    }
    for (h0, vf, hf) in [
        (90_000.0, 14_000.0, 170_000.0),
        (90_000.0, 16_000.0, 170_000.0),
        (75_000.0, 16_000.0, 130_000.0),
        (75_000.0, 16_000.0, 170_000.0),
        (75_000.0, 16_000.0, 180_000.0),
        (90_000.0, 16_000.0, 200_000.0),
    ] {
        cases.push(scenario(h0, hf, vf, Some(8.5)));
    }
    let mut from_atlas = Vec::new();
    for sc in &cases {
        let p = ghv_guidance::atlas::atlas_params(sc)
            .expect("scenario")
            .expect("the atlas applies");
        let (c, _) = nearest_entries::<2>(ATLAS, &p);
        if c[0].0.is_some() {
            from_atlas.push(format!("{}: {:?}", sc.name.clone().unwrap_or_default(), c));
        }
    }
    eprintln!(
        "{} tabled cases, {} nearer an atlas entry than the seed:\n{}",
        cases.len(),
        from_atlas.len(),
        from_atlas.join("\n")
    );
}

/// [`Planner::exact_retry_iterations`] hit on purpose: envelope draw 11 ends on a relaxed
/// candidate (its exact-switch polish stalls), which the exact-switch path is checked against.
/// With a budget the path's first try spends entirely, the candidate is returned (before,
/// the second try was asked for zero iterations and the solve failed as invalid settings),
/// within the first stage, the budget and the polishes; without the check (0) it is the same
/// candidate, and a budget only adds iterations.
#[test]
#[ignore = "three cold solves of one draw (~5 s in release)"]
fn relaxed_candidate_returned_when_the_exact_check_budget_is_spent() {
    let sc = &envelope_scenarios(ENVELOPE_SEED, 12)[11];
    let mut runs = Vec::new();
    for budget in [0, 60, 400] {
        let mut planner = Planner::new();
        planner.exact_retry_iterations = budget;
        let s = planner
            .solve(sc, None)
            .unwrap_or_else(|e| panic!("budget {budget}: {e}"));
        assert!(
            s.start.contains("switches relaxed"),
            "{budget}: {}",
            s.start
        );
        assert_targets_met(sc, &s);
        runs.push((s.newton_iterations, s.final_weight_lb));
    }
    eprintln!("[retry] (iterations, weight) with budgets 0, 60, 400: {runs:?}");
    let (its0, w0) = runs[0];
    for &(its, w) in &runs[1..] {
        assert!((w - w0).abs() <= 1e-9 * w0, "{w} vs {w0}");
        assert!(its > its0, "{its} vs {its0}");
    }
    // The budget bounds the check: at most it plus the polishes (30 each) over no check.
    for (&(its, _), budget) in runs[1..].iter().zip([60, 400]) {
        assert!(its <= its0 + budget + 3 * 30, "{its} vs {its0} + {budget}");
    }
}
