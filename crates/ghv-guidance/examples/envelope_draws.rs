//! Diagnostics of cold solves over the issue-11 envelope (the envelope test's seed unless
//! given):
//! - by default each draw is cold-solved by the planner (the atlas first), printing the three
//!   nearest stored solutions with their scaled distances, the entry used, Newton iterations,
//!   continuation steps, wall time and final weight;
//! - `--survey` continues each draw from each of its 8 nearest stored solutions separately
//!   (200 Newton iterations each, as one atlas try): which entries reach it, at what cost, and
//!   whether they reach the same extremal;
//! - `--gap HF` solves 75,000 ft to HF at 16,000 ft/s unconstrained and lowers the alpha bound
//!   onto it in warm steps towards 8.5 deg (the alpha-bound gap of issue 11).
//!
//! `cargo run --release -p ghv-guidance --example envelope_draws -- [--seed S] [--n N]
//! [--survey | --gap HF] [--smooth] [--corrected] [--retry N] [--budget N] [--verbose] [K ...]` (no K: every
//! draw of the N; `--smooth` plans on `ModelSet::smoothed`; `--corrected` asks each draw's
//! deferred correction, as the envelope test does; `--retry N` sets
//! `Planner::exact_retry_iterations`; `--budget N` sets `Planner::max_newton_iterations`;
//! `--verbose` prints each continuation step).

use ghv_core::ocp::atlas::{nearest_entries, ATLAS};
use ghv_guidance::atlas::{atlas_params, envelope_scenarios};
use ghv_guidance::Planner;

fn main() {
    let mut seed = 0x11_2026u64;
    let mut n = 40usize;
    let mut pick = Vec::new();
    let mut survey = false;
    let mut gap: Option<f64> = None;
    let mut gap_down: Option<f64> = None;
    let mut smooth = false;
    let mut verbose = false;
    let mut corrected = false;
    let mut retry: Option<usize> = None;
    let mut budget: Option<usize> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--seed" => seed = args.next().and_then(|v| v.parse().ok()).unwrap_or(seed),
            "--survey" => survey = true,
            "--smooth" => smooth = true,
            "--verbose" => verbose = true,
            "--corrected" => corrected = true,
            "--retry" => retry = args.next().and_then(|v| v.parse().ok()),
            "--budget" => budget = args.next().and_then(|v| v.parse().ok()),
            "--gap" => gap = args.next().and_then(|v| v.parse().ok()),
            "--gap-down" => {
                gap_down = args.next().and_then(|v| v.parse().ok());
            }
            "--n" => n = args.next().and_then(|v| v.parse().ok()).unwrap_or(n),
            k => pick.extend(k.parse::<usize>().ok()),
        }
    }
    if let Some(hf) = gap {
        run_gap(hf);
        return;
    }
    if let Some(hf) = gap_down {
        run_gap_down(hf);
        return;
    }
    let mut draws = envelope_scenarios(seed, n);
    if corrected {
        for sc in &mut draws {
            sc.solver.deferred_correction = Some(true);
        }
    }
    if survey {
        run_survey(&draws, &pick);
        return;
    }
    let ks: Vec<usize> = if pick.is_empty() {
        (0..n).collect()
    } else {
        pick
    };
    let mut planner = Planner::new();
    planner.verbose = verbose;
    if let Some(r) = retry {
        planner.exact_retry_iterations = r;
    }
    if let Some(b) = budget {
        planner.max_newton_iterations = b;
    }
    if smooth {
        planner.models = planner.models.clone().smoothed();
    }
    let mut times = Vec::new();
    for k in ks.into_iter().filter(|&k| k < n) {
        if verbose {
            let sc = &draws[k];
            eprintln!(
                "draw {k}: {:?}\n  {:?}\n  {:?}",
                sc.initial, sc.target, sc.constraints
            );
        }
        let near = match atlas_params(&draws[k]) {
            Ok(Some(p)) => {
                let (c, n) = nearest_entries::<3>(ATLAS, &p);
                c[..n]
                    .iter()
                    .map(|(e, d)| format!("{}:{d:.2}", e.map_or("seed".into(), |e| e.to_string())))
                    .collect::<Vec<_>>()
                    .join(" ")
            }
            _ => String::new(),
        };
        let t0 = std::time::Instant::now();
        let r = planner.solve(&draws[k], None);
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        times.push(ms);
        match r {
            Ok(s) => println!(
                "{k:>3} yes {:>5} its {:>4} steps {ms:>8.1} ms {:>10.2} lb  [{near}]  {} (solve {:.1} ms, M = {})",
                s.newton_iterations,
                s.continuation_steps,
                s.final_weight_lb,
                s.start,
                s.solve_time_ms,
                s.intervals
            ),
            Err(e) => println!("{k:>3} no  {ms:>8.1} ms  [{near}]  {e}"),
        }
    }
    times.sort_by(f64::total_cmp);
    if !times.is_empty() {
        println!(
            "median {:.1} ms, max {:.1} ms over {}",
            times[times.len() / 2],
            times[times.len() - 1],
            times.len()
        );
    }
}

/// Continues each draw from each of its 8 nearest stored solutions separately (200 Newton
/// iterations each, M = 100 then 200): the extremals reachable from the atlas, best first.
fn run_survey(draws: &[ghv_guidance::Scenario], pick: &[usize]) {
    use ghv_core::ocp::atlas::{continue_from_entry, ATLAS_WEIGHT_LB};
    use ghv_core::ocp::{AscentWorkspace, ColdProblem, ColdStage};
    use ghv_core::units::Scales;
    let set = ghv_guidance::models::ModelSet::default();
    let models = set.models();
    let mut ws = AscentWorkspace::<{ ghv_guidance::CAP }>::new_boxed();
    let ks: Vec<usize> = if pick.is_empty() {
        (0..draws.len()).collect()
    } else {
        pick.to_vec()
    };
    for k in ks {
        let Ok(Some(p)) = atlas_params(&draws[k]) else {
            continue;
        };
        let (c, n) = nearest_entries::<8>(ATLAS, &p);
        let w0 = draws[k].initial.weight_lb;
        let mut line = Vec::new();
        for &(e, d) in &c[..n] {
            let mut pb = ColdProblem::new(models, Scales::new(ATLAS_WEIGHT_LB), p, 100);
            let entry = e.map(|i| &ATLAS[i]);
            let from = entry.map_or_else(ghv_core::ocp::seed::seed_params, |x| x.params);
            let t0 = std::time::Instant::now();
            let r =
                continue_from_entry(&mut ws, &mut pb, entry, &from, ColdStage::FromAtlas(0), 200);
            let ms = t0.elapsed().as_secs_f64() * 1e3;
            let name = e.map_or("seed".into(), |i| i.to_string());
            match r {
                Ok(a) if a.converged => {
                    let m = ws.m;
                    let wf = ws.nodes[m][6] / ws.nodes[0][6] * w0;
                    line.push(format!(
                        "{name}:{d:.2}={wf:.1}/{}it/{ms:.0}ms",
                        a.newton_iterations
                    ));
                }
                _ => line.push(format!("{name}:{d:.2}=fail/{ms:.0}ms")),
            }
        }
        println!("{k:>3} {}", line.join(" "));
    }
}

/// The alpha-bound gap from 75,000 ft at 16,000 ft/s: the unconstrained optimum to `hf`, then
/// the bound lowered onto it in warm steps to 8.5 deg.
fn run_gap(hf: f64) {
    let mut sc = ghv_guidance::Scenario::nominal();
    sc.initial.altitude_ft = 75_000.0;
    sc.target.altitude_ft = hf;
    sc.target.speed_ft_s = 16_000.0;
    let mut planner = Planner::new();
    let t0 = std::time::Instant::now();
    let mut s = match planner.solve(&sc, None) {
        Ok(s) => s,
        Err(e) => {
            println!("unconstrained: {e}");
            return;
        }
    };
    println!(
        "unconstrained: {:.1} lb, alpha max {:.3} deg, {} its, {:.0} ms",
        s.final_weight_lb, s.max_alpha_deg, s.newton_iterations, s.solve_time_ms
    );
    let mut a = s.max_alpha_deg;
    let mut da = 0.25;
    while a > 8.5 + 1e-9 {
        let next = (a - da).max(8.5);
        sc.constraints.alpha_max_deg = Some(next);
        match planner.solve(&sc, Some(&s)) {
            Ok(n) => {
                println!(
                    "alpha <= {next:.3}: {:.1} lb, {} its, {:.2} s tf",
                    n.final_weight_lb, n.newton_iterations, n.final_time_s
                );
                s = n;
                a = next;
                da = (da * 1.5).min(1.0);
            }
            Err(e) => {
                println!("alpha <= {next:.3}: {e}");
                da *= 0.5;
                if da < 0.01 {
                    break;
                }
            }
        }
    }
    println!("total {:.1} s", t0.elapsed().as_secs_f64());
}

/// The alpha-bound gap from above: 75,000 ft to 200,000 ft at 16,000 ft/s with alpha <= 8.5 deg
/// cold, then the target altitude lowered in warm steps to `hf`.
fn run_gap_down(hf: f64) {
    let mut sc = ghv_guidance::Scenario::nominal();
    sc.initial.altitude_ft = 75_000.0;
    sc.target.altitude_ft = 200_000.0;
    sc.target.speed_ft_s = 16_000.0;
    sc.constraints.alpha_max_deg = Some(8.5);
    let mut planner = Planner::new();
    let t0 = std::time::Instant::now();
    let mut s = match planner.solve(&sc, None) {
        Ok(s) => s,
        Err(e) => {
            println!("200,000 ft: {e}");
            return;
        }
    };
    println!(
        "200,000 ft: {:.1} lb, alpha max {:.3} deg, {} its, {:.0} ms, M = {}",
        s.final_weight_lb, s.max_alpha_deg, s.newton_iterations, s.solve_time_ms, s.intervals
    );
    let mut h = 200_000.0;
    let mut dh = 2_000.0;
    while h > hf + 1e-9 {
        let next = (h - dh).max(hf);
        sc.target.altitude_ft = next;
        match planner.solve(&sc, Some(&s)) {
            Ok(n) => {
                println!(
                    "{next:.0} ft: {:.1} lb, {} its, {:.2} s tf, M = {}",
                    n.final_weight_lb, n.newton_iterations, n.final_time_s, n.intervals
                );
                s = n;
                h = next;
                dh = (dh * 1.5).min(5_000.0);
            }
            Err(e) => {
                println!("{next:.0} ft: {e}");
                dh *= 0.5;
                if dh < 50.0 {
                    break;
                }
            }
        }
    }
    println!("total {:.1} s", t0.elapsed().as_secs_f64());
}
