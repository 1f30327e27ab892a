//! The non-uniform grid study (issue 11): a graded grid (`ghv_core::ocp::Grid::Graded`, dense
//! at the initial pull-up and the last seconds' roll) against the uniform one at M = 100, on
//! the RK4 re-flight miss of the steep planar pull-up (Sec. 7.1.1) and on whether the 180,000-
//! 200,000 ft targets converge at M = 100 without refining to M = 200. Measurements, run with
//! `cargo test --release --test integration grid_ -- --ignored --nocapture`.

use crate::ascent::PLANAR_TOML;
use crate::common::scenario;
use ghv_core::dynamics::{rk4_step, state_derivative, Control, Environment};
use ghv_core::frames;
use ghv_core::ocp::{GradedGrid, Grid};
use ghv_core::units::{Scales, DEG, R0_FT};
use ghv_guidance::plan::ModelSet;
use ghv_guidance::{PlanError, Planner, Scenario, Solution};

/// Terminal errors (ft, ft/s, deg, deg) of an RK4 re-flight (10 ms steps, throttle 2) of the
/// node controls, interpolated linearly in time between the nodes (wherever they lie), from
/// the solution's initial state.
fn reflight_miss(sc: &Scenario, sol: &Solution) -> [f64; 4] {
    let p = sol.params.expect("parameters");
    let env = Environment {
        scales: Scales::new(sol.histories["weight_lb"][0]),
        omega: p.omega,
    };
    let set = ModelSet::default();
    let models = set.models();
    let t_s = &sol.histories["time_s"];
    let alpha: Vec<f64> = sol.histories["alpha_deg"].iter().map(|a| a / DEG).collect();
    let mut roll: Vec<f64> = sol.histories["bank_deg"].iter().map(|a| a / DEG).collect();
    for k in 1..roll.len() {
        let tau = std::f64::consts::TAU;
        while roll[k] - roll[k - 1] > 0.5 * tau {
            roll[k] -= tau;
        }
        while roll[k] - roll[k - 1] < -0.5 * tau {
            roll[k] += tau;
        }
    }
    let at = |v: &[f64], ts: f64| -> f64 {
        let k = t_s.partition_point(|&x| x <= ts).clamp(1, t_s.len() - 1) - 1;
        let u = ((ts - t_s[k]) / (t_s[k + 1] - t_s[k])).clamp(0.0, 1.0);
        v[k] + u * (v[k + 1] - v[k])
    };
    let tf = env.scales.time(sol.final_time_s);
    let steps = (sol.final_time_s / 0.01).ceil() as usize;
    let h = tf / steps as f64;
    let mut f = |t: f64, x: &[f64; 7]| {
        let ts = env.scales.time_s(t);
        let u = Control {
            alpha: at(&alpha, ts),
            roll: at(&roll, ts),
        };
        state_derivative(&models, &env, x, &u, 2.0).map(|(d, _)| d)
    };
    let mut x = p.initial_state().expect("initial state");
    for k in 0..steps {
        x = rk4_step(&mut f, k as f64 * h, &x, h).expect("RK4");
    }
    let r = [x[0], x[1], x[2]];
    let v = [x[3], x[4], x[5]];
    let n = |a: &[f64; 3]| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    [
        (n(&r) - 1.0) * R0_FT - sc.target.altitude_ft,
        env.scales.speed_ft_s(n(&v)) - sc.target.speed_ft_s,
        frames::flight_path_angle(&r, &v) * DEG - sc.target.flight_path_deg,
        frames::inclination(&r, &v) * DEG - sc.target.inclination_deg,
    ]
}

fn graded(start: f64, end: f64, width: f64) -> Grid {
    Grid::Graded(GradedGrid { start, end, width })
}

/// The grids compared: uniform, the default graded grid and two variants.
fn grids() -> Vec<(&'static str, Grid)> {
    vec![
        ("uniform", Grid::Uniform),
        ("graded 0.75/0.50/0.06", graded(0.75, 0.5, 0.06)),
        (
            "graded 0.85/0.10/0.04 (default)",
            Grid::Graded(GradedGrid::default()),
        ),
        ("graded 0.60/0.35/0.10", graded(0.6, 0.35, 0.1)),
    ]
}

fn solve(sc: &Scenario, grid: Grid) -> (Result<Solution, PlanError>, f64) {
    let mut p = Planner::new();
    p.grid = grid;
    let t0 = std::time::Instant::now();
    let r = p.solve(sc, None);
    (r, t0.elapsed().as_secs_f64())
}

/// The steep planar pull-up (alpha 16.9 deg falling to ~5 deg in the first 11 s) at M = 100:
/// RK4 re-flight miss and final weight per grid (uniform: ~720 ft, `tests/ascent` d).
#[test]
#[ignore = "cold solves + RK4 re-flights (~1 min in release); a measurement"]
fn grid_planar_pullup_reflight_at_m100() {
    let mut sc = Scenario::from_toml(PLANAR_TOML).unwrap();
    sc.solver.nodes = Some(100);
    sc.solver.max_nodes = Some(100);
    let mut misses = Vec::new();
    for (name, grid) in grids() {
        let (r, wall) = solve(&sc, grid);
        match r {
            Ok(s) => {
                let e = reflight_miss(&sc, &s);
                eprintln!(
                    "[grid] planar M = 100, {name}: {wall:.2} s, {} its, tf {:.2} s, W {:.1} lb; \
                     RK4 miss {:+.1} ft, {:+.3} ft/s, {:+.4} deg fpa, {:+.5} deg incl; first \
                     step {:.3} s, last {:.3} s",
                    s.newton_iterations,
                    s.final_time_s,
                    s.final_weight_lb,
                    e[0],
                    e[1],
                    e[2],
                    e[3],
                    s.histories["time_s"][1],
                    s.final_time_s - s.histories["time_s"][99],
                );
                misses.push((name, e[0]));
            }
            Err(e) => eprintln!("[grid] planar M = 100, {name}: FAILED after {wall:.2} s: {e}"),
        }
    }
    assert!(!misses.is_empty());
}

/// The targets that need M = 200 on the uniform grid (90,000 ft to 200,000 ft at 14,000 and
/// 16,000 ft/s, to 180,000 ft at 16,000 ft/s), solved with M = 100 and no refinement, and
/// with the default refinement (timings).
#[test]
#[ignore = "cold solves of the highest targets (minutes in release); a measurement"]
fn grid_high_targets_at_m100() {
    for (hf, vf) in [
        (200_000.0, 14_000.0),
        (200_000.0, 16_000.0),
        (180_000.0, 16_000.0),
    ] {
        for refine in [false, true] {
            let mut sc = scenario(90_000.0, hf, vf, None);
            sc.solver.nodes = Some(100);
            if !refine {
                sc.solver.max_nodes = Some(100);
            }
            for (name, grid) in grids() {
                let (r, wall) = solve(&sc, grid);
                match r {
                    Ok(s) => {
                        let e = reflight_miss(&sc, &s);
                        eprintln!(
                            "[grid] 90k -> {hf:.0} ft, {vf:.0} ft/s, refine {refine}, {name}: \
                             M = {}, {wall:.2} s, {} its, tf {:.2} s, W {:.1} lb, RK4 miss \
                             {:+.1} ft",
                            s.intervals,
                            s.newton_iterations,
                            s.final_time_s,
                            s.final_weight_lb,
                            e[0]
                        );
                    }
                    Err(e) => eprintln!(
                        "[grid] 90k -> {hf:.0} ft, {vf:.0} ft/s, refine {refine}, {name}: FAILED \
                         after {wall:.2} s: {e}"
                    ),
                }
            }
        }
    }
}

/// The tabled cases (`tests/feasibility::tabled`: Sec. 7.1.1, Tables 7.1-7.5, the alpha bound
/// across the range) on the default graded grid against the uniform one, both cold with the
/// default refinement: grid solved, final weight, iterations, wall time.
#[test]
#[ignore = "88 cold solves (many minutes in release); a measurement"]
fn grid_tabled_cases_graded_against_uniform() {
    let (mut worse, mut failed) = (Vec::new(), Vec::new());
    for sc in crate::feasibility::tabled() {
        let name = sc.name.clone().unwrap_or_default();
        let (u, tu) = solve(&sc, Grid::Uniform);
        let (g, tg) = solve(&sc, Grid::Graded(GradedGrid::default()));
        let fmt = |r: &Result<Solution, PlanError>, t: f64| match r {
            Ok(s) => format!(
                "M = {} {:.1} lb {} its {t:.2} s",
                s.intervals, s.final_weight_lb, s.newton_iterations
            ),
            Err(e) => format!("FAILED after {t:.2} s ({e})"),
        };
        eprintln!(
            "[grid] {name}: uniform {} | graded {}",
            fmt(&u, tu),
            fmt(&g, tg)
        );
        match (&u, &g) {
            (Ok(a), Ok(b)) if b.final_weight_lb < a.final_weight_lb - 1.0 => worse.push(name),
            (Ok(_), Err(_)) => failed.push(name),
            _ => {}
        }
    }
    eprintln!("[grid] graded lighter by > 1 lb: {worse:?}; graded failed: {failed:?}");
}
