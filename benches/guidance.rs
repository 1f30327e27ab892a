//! One guidance cycle at M = 100 on the nominal case (Table 7.6: guidance winds "default"):
//! [`Guidance::replan`] at the vehicle's state 1 s into the flight (flown on the truth models
//! with the plan's first command, full throttle and the truth winds), warm from the nominal plan
//! moved 1 s along (`resample`), free final time, local control search, plus building the
//! plan's commands (node 0's optimal control and the interpolation table). This is the
//! cycle-time budget of the 1 Hz guidance (Sec. 7.2: a converged re-plan within the cycle).
//! The guidance is rebuilt from the nominal nodes before every timed call (not timed); the
//! timed call is the whole slow-loop call: the navigation checks, the cycle decisions (due,
//! open-loop tail, free or held final time), the warm start, the attempts and the plan swap.
//!
//! Its real-time step runs on the factorization the nominal plan's last Newton iteration left
//! (`reuse_factorization`, the default; as every cycle after a good one does):
//! `guidance/cycle_m100_fresh` is the same cycle with a fresh Jacobian (`reuse_factorization`
//! off), the cost of a refresh cycle.
//!
//! `guidance/cycle_m100_baseline_simd`: the default cycle with the hot loops' baseline (SSE2)
//! copies (`ghv_core::cpu`), for the AVX2 copies' gain in one run.
//!
//! `guidance/command`: the fast loop, [`Guidance::command`] at that state after the re-plan
//! (the held first attitude plus the q-bar throttle law on the planning models).

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use ghv_guidance::guidance::{Command, Guidance};
use ghv_guidance::sim::Nominal;
use ghv_guidance::truth::TruthSim;
use ghv_guidance::Scenario;

fn bench(c: &mut Criterion) {
    let mut sc = Scenario::nominal();
    sc.guidance.wind = "default".into();
    sc.truth.wind = "default".into();
    let nominal = Nominal::plan(&sc).expect("nominal plan");
    let cfg = sc.guidance_config().expect("config");
    let mut cfg_fresh = cfg;
    cfg_fresh.reuse_factorization = false;
    let build = |cfg: &ghv_guidance::config::GuidanceConfig| {
        Guidance::new_boxed(cfg, nominal.planning.clone(), Some(&nominal.solution.nodes))
            .expect("guidance")
    };
    let fresh = || build(&cfg);
    // Fly 1 s on the truth winds with the first command.
    let g = fresh();
    let first = g.plan().first;
    let cmd = Command {
        alpha_deg: first.alpha * ghv_core::units::DEG,
        bank_deg: first.roll * ghv_core::units::DEG,
        throttle: 2.0,
        eta: 1.0,
    };
    let wind = ghv_core::wind::WindTable::truth().expect("truth winds");
    let mut truth = TruthSim::new(&cfg, &sc.truth_config().expect("truth"), wind).expect("truth");
    for _ in 0..50 {
        truth.step(&cmd, f64::INFINITY).expect("rk4");
    }
    let nav = truth.nav();
    let mut grp = c.benchmark_group("guidance");
    grp.sample_size(30)
        .measurement_time(Duration::from_secs(10));
    let cycle = |b: &mut criterion::Bencher<'_>, cfg: &ghv_guidance::config::GuidanceConfig| {
        b.iter_batched_ref(
            || build(cfg),
            |g| {
                let info = g.replan(&nav);
                assert!(info.outcome.converged(), "{info:?}");
                assert_eq!(info.stale_step, cfg.reuse_factorization, "{info:?}");
                black_box(g.plan().final_mass)
            },
            BatchSize::PerIteration,
        )
    };
    grp.bench_function("cycle_m100", |b| cycle(b, &cfg));
    grp.bench_function("cycle_m100_fresh", |b| cycle(b, &cfg_fresh));
    // The same cycle on the baseline (SSE2) copies of the hot loops (`ghv_core::cpu`): the
    // AVX2 copies' gain in one run; the numbers are the same.
    ghv_core::cpu::set_baseline_only(true);
    grp.bench_function("cycle_m100_baseline_simd", |b| cycle(b, &cfg));
    ghv_core::cpu::set_baseline_only(false);
    let mut g = fresh();
    let info = g.replan(&nav);
    assert!(info.outcome.converged(), "{info:?}");
    grp.bench_function("command", |b| {
        b.iter(|| {
            let (c, fault) = g.command(black_box(&nav));
            assert!(fault.is_none());
            black_box(c)
        })
    });
    grp.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
