//! The ascent optimizer at M = 100 on the nominal case (85,000 ft, 5,500 ft/s, 280,000 lb to
//! 130,000 ft, 14,000 ft/s, 51.6 deg, 0 deg; rotating Earth, no wind):
//!
//! - `ascent/cold_solve`: from nothing but the scenario (the whole cold-start chain);
//! - `ascent/cold_solve_stored_seed_75kft`: what `ghv solve` does for a scenario it has never
//!   seen: continuation from the stored nominal solution, here to a 75,000 ft start;
//! - `ascent/warm_resolve`: the guidance re-plan: from the state 1 s along the solution (flown
//!   with the plan's first command), the plan resampled onto the remaining time and re-solved,
//!   local control search, free final time inside Newton, chord iterations after the first
//!   Jacobian (`warm_resolve_full_newton`: a fresh Jacobian every iteration);
//! - `ascent/warm_resolve_secant`: the same with the dissertation's secant iteration on H(tf);
//! - `ascent/cold_envelope`: four cold solves (`Planner::solve`, the atlas first) of the first
//!   draws of the envelope test (issue 11), one after another.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use ghv_core::atmosphere::Us76;
use ghv_core::dynamics::{rk4_step, state_derivative, Control, Models};
use ghv_core::ocp::{
    cold_start, default_bvp_settings, solve_cold, warm_bvp_settings, AscentWorkspace, ColdProblem,
    ColdStartSettings, ControlSearch, OcpSettings, Params,
};
use ghv_core::units::Scales;
use ghv_core::vehicle::{GhameAero, GhameEngine};
use ghv_core::wind::NoWind;

const M: usize = 100;

fn bench(c: &mut Criterion) {
    let (atm, aero, eng, wind) = (
        Us76::default(),
        GhameAero::default(),
        GhameEngine::default(),
        NoWind,
    );
    let models = Models {
        atmosphere: &atm,
        aero: &aero,
        engine: &eng,
        wind: &wind,
    };
    let scales = Scales::new(280_000.0);
    // The nominal case: the stored seed's parameters.
    let goal: Params = ghv_core::ocp::seed::seed_params();
    let cs = ColdStartSettings::default();
    let mut ws = AscentWorkspace::<{ M + 1 }>::new_boxed();
    let mut g = c.benchmark_group("ascent");
    g.sample_size(10).measurement_time(Duration::from_secs(30));
    let chain = |ws: &mut AscentWorkspace<{ M + 1 }>| {
        let pb = ColdProblem {
            base: OcpSettings::default(),
            settings: cs,
            ..ColdProblem::new(models, scales, goal, M)
        };
        let r = cold_start(ws, pb).expect("cold start");
        assert!(r.converged());
    };
    g.bench_function("cold_solve", |b| {
        b.iter(|| {
            chain(&mut ws);
            black_box(ws.nodes[M][6])
        })
    });
    let mut to75 = goal;
    to75.altitude = 75_000.0 / ghv_core::units::R0_FT;
    g.bench_function("cold_solve_stored_seed_75kft", |b| {
        b.iter(|| {
            let pb = ColdProblem {
                base: OcpSettings::default(),
                m_max: M,
                settings: cs,
                ..ColdProblem::new(models, scales, to75, M)
            };
            let (r, _, _) = solve_cold(&mut ws, pb).expect("cold solve");
            assert!(r.converged());
            black_box(ws.nodes[M][6])
        })
    });
    // Back to the nominal solution for the warm benches.
    chain(&mut ws);
    // The state 1 s along, flown with the plan's first command.
    let base = OcpSettings {
        control_search: ControlSearch::Local,
        ..OcpSettings::default()
    };
    let a0 = goal.ascent(models, scales, &base).expect("ascent");
    let c0 = ws.controls[0];
    let u = Control {
        alpha: c0.alpha,
        roll: c0.roll,
    };
    let mut x: [f64; 7] = core::array::from_fn(|i| ws.nodes[0][i]);
    let dt = scales.time(1.0);
    let mut f = |_t: f64, x: &[f64; 7]| {
        Ok(state_derivative(&models, &a0.env, x, &u, a0.settings.throttle)?.0)
    };
    for _ in 0..50 {
        x = rk4_step(&mut f, 0.0, &x, dt / 50.0).expect("rk4");
    }
    let mut a1 = a0;
    a1.x0 = x;
    let mut work = AscentWorkspace::<{ M + 1 }>::new_boxed();
    // Each iteration starts from the nominal plan moved 1 s along.
    let reload = |work: &mut AscentWorkspace<{ M + 1 }>| {
        work.load(ws.solution(), Some(&ws.controls[..=M]), M)
            .expect("load");
        work.resample(M, dt).expect("resample");
    };
    let settings = default_bvp_settings();
    let chord = warm_bvp_settings();
    g.sample_size(30).measurement_time(Duration::from_secs(10));
    g.bench_function("warm_resolve", |b| {
        b.iter(|| {
            reload(&mut work);
            let r = work.solve(&a1, &chord).expect("solve");
            assert!(r.converged());
            black_box(work.nodes[M][6])
        })
    });
    g.bench_function("warm_resolve_full_newton", |b| {
        b.iter(|| {
            reload(&mut work);
            let r = work.solve(&a1, &settings).expect("solve");
            assert!(r.converged());
            black_box(work.nodes[M][6])
        })
    });
    g.bench_function("warm_resolve_secant", |b| {
        b.iter(|| {
            reload(&mut work);
            let r = work
                .solve_secant(&a1, &settings, 1e-3, 1e-9, 20)
                .expect("solve");
            assert!(r.converged());
            black_box(work.nodes[M][6])
        })
    });
    // A fixed handful of the envelope test's draws (issue 11; seed 0x11_2026, the first four),
    // each cold-solved by the planner from the scenario alone (atlas first), M = 100.
    let envelope: Vec<_> = ghv_guidance::atlas::envelope_scenarios(0x11_2026, 4);
    let mut planner = ghv_guidance::Planner::new();
    g.sample_size(10).measurement_time(Duration::from_secs(30));
    g.bench_function("cold_envelope", |b| {
        b.iter(|| {
            let mut w = 0.0;
            for sc in &envelope {
                let s = planner.solve(sc, None).expect("envelope cold solve");
                w += s.final_weight_lb;
            }
            black_box(w)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
