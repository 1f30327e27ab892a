//! The ascent solve path does not touch the heap, and its caps end it with a status: a counting
//! global allocator (its own test binary) sees zero allocations during the seed, a continuation
//! step and the whole cold start; `max_iterations = 1` returns `MaxIterations`.

use ghv_core::atmosphere::Us76;
use ghv_core::bvp::BvpStatus;
use ghv_core::dynamics::Models;
use ghv_core::ocp::{
    cold_start, default_bvp_settings, seed_flight, AscentWorkspace, ColdProblem, ColdStartSettings,
    ContinuationSettings, OcpSettings, Params,
};
use ghv_core::units::{Scales, R0_FT};
use ghv_core::vehicle::{GhameAero, GhameEngine};
use ghv_core::wind::NoWind;

#[global_allocator]
static GLOBAL: ghv_testkit::CountingAlloc = ghv_testkit::CountingAlloc;

use ghv_testkit::counted;

/// The nominal case: the stored seed's parameters.
fn nominal(_scales: &Scales) -> Params {
    ghv_core::ocp::seed::seed_params()
}

#[test]
fn seed_and_continuation_step_allocate_nothing_and_caps_end_with_a_status() {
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
    let d = std::f64::consts::PI / 180.0;
    let mut p = nominal(&scales);
    p.altitude = 76_000.0 / R0_FT;
    p.omega = 0.0;
    p.eps_alpha = 30.0;
    let base = OcpSettings {
        eps_roll: 30.0,
        ..OcpSettings::default()
    };
    let mut ws = AscentWorkspace::<101>::new_boxed();
    let a = p.ascent(models, scales, &base).unwrap();
    let (seed, n_seed) = counted(|| seed_flight(&mut ws, &a, 50, 4.0 * d, scales.time(20.0)));
    let (flown, rep) = seed.unwrap();
    assert_eq!(n_seed, 0, "allocations during the seed solve");
    assert!(rep.converged(), "{:?}", rep.status);
    // One continuation step toward the real target.
    let mut from = p;
    from.target = flown;
    let cs = ContinuationSettings {
        max_steps: 1,
        first_step: 1.0,
        max_step: 1.0,
        ..Default::default()
    };
    let (c, n_cont) = counted(|| {
        ws.continuation(
            |s| Params::blend(&from, &p, s * 0.01).ascent(models, scales, &base),
            &cs,
            |_, _, _| {},
        )
    });
    let c = c.unwrap();
    assert_eq!(n_cont, 0, "allocations during a continuation step");
    assert!(c.converged(), "{:?}", c.last.status);
    // Cap hit on purpose: one Newton iteration toward a far target.
    let far = Params::blend(&from, &p, 0.05)
        .ascent(models, scales, &base)
        .unwrap();
    let one = ghv_core::bvp::BvpSettings {
        max_iterations: 1,
        ..default_bvp_settings()
    };
    let r = ws.solve(&far, &one).unwrap();
    assert_eq!(r.status, BvpStatus::MaxIterations, "{:?}", r.history());
    assert_eq!(r.iterations, 1);
    assert!(ws
        .solution()
        .iter()
        .all(|n| n.iter().all(|v| v.is_finite())));
}

#[test]
#[ignore = "a whole cold start: about 6 s in release"]
fn whole_cold_start_allocates_nothing() {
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
    let goal = nominal(&scales);
    let mut ws = AscentWorkspace::<101>::new_boxed();
    let cs = ColdStartSettings::default();
    let (r, n) = counted(|| {
        let pb = ColdProblem {
            base: OcpSettings::default(),
            settings: cs,
            ..ColdProblem::new(models, scales, goal, 100)
        };
        cold_start(&mut ws, pb)
    });
    let r = r.unwrap();
    assert_eq!(n, 0, "allocations during the cold start");
    assert!(r.converged(), "{r:?}");
    // Reference solves of the same model by an independent prototype: indirect M = 100 gives
    // 234,921.4 lb; direct collocation 234,920.6 lb.
    let wf = scales.weight_lb(ws.nodes[100][6]);
    assert!((wf - 234_920.6).abs() < 3.0, "final weight {wf}");
}
