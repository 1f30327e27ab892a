//! Property tests (issue 14): scenario and campaign-spec parsing, the models (US76, GHAME aero
//! and engine, winds) over and beyond their envelopes, the BVP settings' validate(), and the
//! onboard guidance step with arbitrary navigation inputs. Never a panic, never a NaN out: a
//! typed error or status. Seeded (a fixed proptest seed, no failure files) and bounded so CI
//! stays fast. `soak_a_million_random_inputs` (ignored) pushes 10^6 random inputs through the
//! same calls in bounded time and prints the counts.

use ghv_core::atmosphere::{Atmosphere, Us76};
use ghv_core::bvp::BvpSettings;
use ghv_core::vehicle::{Aerodynamics, Engine, GhameAero, GhameEngine};
use ghv_core::wind::{Wind, WindTable};
use ghv_guidance::campaign::{CampaignSpec, SplitMix64};
use ghv_guidance::guidance::{Command, CycleOutcome, Guidance, NavFault, NavState};
use ghv_guidance::models::ModelSet;
use ghv_guidance::truth::TruthSim;
use ghv_guidance::{GuidanceConfig, Scenario, TruthConfig};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};
use std::cell::RefCell;

fn config(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(14),
        failure_persistence: None,
        ..Config::default()
    }
}

/// Any f64: ordinary magnitudes, huge ones, zeros, NaN and the infinities.
fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -1e6..1e6f64,
        1 => proptest::num::f64::ANY,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(0.0),
    ]
}

const SECTIONS: [&str; 9] = [
    "initial",
    "target",
    "earth",
    "constraints",
    "solver",
    "guidance",
    "truth",
    "tolerance",
    "dispersions",
];
const KEYS: [&str; 16] = [
    "altitude_ft",
    "speed_ft_s",
    "weight_lb",
    "inclination_deg",
    "nodes",
    "rate_hz",
    "density_factor",
    "attitude_lag_s",
    "step_s",
    "tail",
    "wind",
    "thrust_factor",
    "open_loop_last_s",
    "initial_weight_error_lb",
    "bogus",
    "alpha_max_deg",
];

/// A TOML value of any kind, sometimes of the wrong kind for its key.
fn toml_value() -> impl Strategy<Value = String> {
    prop_oneof![
        // TOML spells the specials nan, inf and -inf (Rust's Display: NaN, inf, -inf).
        any_f64().prop_map(|x| if x.is_finite() {
            format!("{x:?}")
        } else {
            format!("{x}").to_lowercase()
        }),
        (-1_000_000i64..1_000_000).prop_map(|i| i.to_string()),
        "[a-z]{0,6}".prop_map(|s| format!("{s:?}")),
        Just("true".to_string()),
        Just("{ uniform = [2, 1] }".to_string()),
        Just("{ normal = [1.0, 0.1] }".to_string()),
        Just("{ choice = [] }".to_string()),
        Just("[1, 2]".to_string()),
    ]
}

/// A scenario text: sections with keys and values, or plain garbage.
fn scenario_text() -> impl Strategy<Value = String> {
    let entry = (0..SECTIONS.len(), 0..KEYS.len(), toml_value());
    prop_oneof![
        4 => proptest::collection::vec(entry, 0..8).prop_map(|es| {
            let mut s = String::new();
            for (sec, key, val) in es {
                s.push_str(&format!("[{}]\n{} = {}\n", SECTIONS[sec], KEYS[key], val));
            }
            s
        }),
        1 => ".{0,80}",
    ]
}

#[test]
fn scenario_and_campaign_parsing_never_panic() {
    let mut runner = TestRunner::new(config(400));
    runner
        .run(&scenario_text(), |text| {
            match Scenario::from_toml(&text) {
                // A parsed scenario validates to Ok or a typed error naming a key.
                Ok(sc) => {
                    if let Err(e) = sc.validate() {
                        prop_assert!(!e.key.is_empty(), "{e}");
                    }
                }
                Err(e) => prop_assert!(!e.message.is_empty()),
            }
            match CampaignSpec::from_toml(&text) {
                Ok(spec) => {
                    for id in 0..3 {
                        for (k, v) in spec.draws(1, id) {
                            prop_assert!(v.is_finite(), "{k} = {v}");
                        }
                    }
                }
                Err(e) => prop_assert!(!e.message.is_empty()),
            }
            Ok(())
        })
        .unwrap();
}

/// The models over and beyond their envelopes: an error, or finite outputs.
#[test]
fn models_never_return_nan() {
    let atm = Us76::default();
    let aero = GhameAero::default();
    let engine = GhameEngine::default();
    let wind = WindTable::truth().unwrap();
    let mut runner = TestRunner::new(config(2_000));
    let inputs = (
        prop_oneof![3 => -50_000.0..2_000_000.0f64, 1 => any_f64()],
        prop_oneof![3 => -5.0..40.0f64, 1 => any_f64()],
        prop_oneof![3 => -0.5..1.0f64, 1 => any_f64()],
        prop_oneof![3 => -1.0..3.0f64, 1 => any_f64()],
        prop_oneof![3 => 0.0..0.01f64, 1 => any_f64()],
        prop_oneof![3 => 0.0..30_000.0f64, 1 => any_f64()],
    );
    runner
        .run(&inputs, |(h, mach, alpha, phi, rho, vr)| {
            if let Ok(s) = atm.sample(h) {
                for v in [s.density, s.pressure, s.temperature, s.speed_of_sound] {
                    prop_assert!(v.is_finite(), "US76 at {h}: {s:?}");
                }
            }
            if let Ok(w) = wind.sample(h) {
                prop_assert!(w.east_ft_s.is_finite() && w.north_ft_s.is_finite(), "{h}");
            }
            if let Ok(c) = aero.coefficient_values(mach, alpha) {
                for v in [c.cl, c.cd, c.ca, c.cn] {
                    prop_assert!(v.is_finite(), "aero at M {mach} alpha {alpha}: {c:?}");
                }
            }
            if let Ok(e) = engine.values(rho, vr, mach, alpha, phi) {
                for v in [e.thrust_lbf, e.isp_s, e.fuel_flow_slug_s] {
                    prop_assert!(
                        v.is_finite(),
                        "engine at {rho} {vr} {mach} {alpha} {phi}: {e:?}"
                    );
                }
            }
            // Perturbed models: a bad setting is refused by validate/new, never used.
            let _ = Us76::new(rho * 1e3, phi > 1.0)
                .and_then(|a| a.with_sinusoid(alpha, mach, h))
                .map(|a| {
                    if let Ok(s) = a.sample(h) {
                        assert!(s.density.is_finite());
                    }
                });
            let mut w2 = wind.clone();
            if w2.scale_and_turn(phi, mach * 10.0).is_ok() {
                if let Ok(s) = w2.sample(h) {
                    prop_assert!(s.east_ft_s.is_finite() && s.north_ft_s.is_finite());
                }
            }
            Ok(())
        })
        .unwrap();
}

#[test]
fn bvp_settings_validate_is_typed() {
    let mut runner = TestRunner::new(config(1_000));
    let inputs = (
        0usize..200_000,
        0usize..100,
        any_f64(),
        any_f64(),
        any_f64(),
        any_f64(),
    );
    runner
        .run(&inputs, |(it, halv, tr, ts, scale, step)| {
            let mut s = BvpSettings::<4> {
                max_iterations: it,
                max_halvings: halv,
                tol_residual: tr,
                tol_step: ts,
                ..Default::default()
            };
            s.scale[1] = scale;
            s.max_step[2] = step;
            let ok = (1..=100_000).contains(&it)
                && halv <= 60
                && (f64::MIN_POSITIVE..=1e300).contains(&tr)
                && (0.0..=1e300).contains(&ts)
                && (f64::MIN_POSITIVE..=1e300).contains(&scale)
                && step > 0.0;
            prop_assert_eq!(s.validate().is_ok(), ok, "{:?}", s.validate());
            Ok(())
        })
        .unwrap();
}

fn finite(c: &Command) -> bool {
    [c.alpha_deg, c.bank_deg, c.throttle, c.eta]
        .iter()
        .all(|v| v.is_finite())
}

/// A coarse guidance (M = 30) and its initial navigation state.
fn guidance() -> (Box<Guidance>, NavState) {
    let f = Flight::new();
    let nav = f.truth.nav();
    (f.g, nav)
}

/// A closed-loop flight (the soak's): a coarse guidance (M = 30) and the truth it flies.
struct Flight {
    g: Box<Guidance>,
    truth: TruthSim,
}

impl Flight {
    fn new() -> Self {
        let cfg = GuidanceConfig {
            nodes: 30,
            max_nodes: 60,
            ..GuidanceConfig::default()
        };
        let g = Guidance::new_boxed(&cfg, ModelSet::default(), None).expect("nominal plan");
        let truth = TruthSim::new(&cfg, &TruthConfig::default(), WindTable::default()).unwrap();
        Self { g, truth }
    }
}

/// A navigation state: the initial one moved a little (a re-plan runs), a lot (a jump), or
/// any numbers at all.
fn nav_state(base: NavState) -> impl Strategy<Value = NavState> {
    let small = (
        0.0..5.0f64,
        proptest::array::uniform3(-500.0..500.0f64),
        proptest::array::uniform3(-100.0..100.0f64),
        -2_000.0..500.0f64,
    )
        .prop_map(move |(dt, dr, dv, dw)| NavState {
            t_s: base.t_s + dt,
            r_eci_ft: core::array::from_fn(|i| base.r_eci_ft[i] + dr[i]),
            v_eci_ft_s: core::array::from_fn(|i| base.v_eci_ft_s[i] + dv[i]),
            weight_lb: base.weight_lb + dw,
        });
    let wild = (
        any_f64(),
        proptest::array::uniform3(any_f64()),
        proptest::array::uniform3(any_f64()),
        any_f64(),
    )
        .prop_map(|(t_s, r, v, w)| NavState {
            t_s,
            r_eci_ft: r,
            v_eci_ft_s: v,
            weight_lb: w,
        });
    prop_oneof![1 => small, 2 => wild]
}

/// The guidance step with arbitrary navigation: both calls return (no panic), the cycle's
/// outcome is a typed status within the budget, and the command is always finite (from the
/// last good plan when the state is refused, with the fault).
#[test]
fn guidance_step_with_arbitrary_navigation() {
    let (g, base) = guidance();
    let g = RefCell::new(g);
    let mut runner = TestRunner::new(config(48));
    runner
        .run(&nav_state(base), |nav| {
            let mut g = g.borrow_mut();
            let info = g.replan(&nav);
            prop_assert!(info.iterations <= 60, "{info:?}");
            if let CycleOutcome::Nav(_) = info.outcome {
                prop_assert_eq!(info.iterations, 0);
            }
            let (cmd, _fault) = g.command(&nav);
            prop_assert!(finite(&cmd), "{nav:?} -> {cmd:?}");
            prop_assert!((0.0..=2.0).contains(&cmd.throttle), "{cmd:?}");
            Ok(())
        })
        .unwrap();
}

/// 10^6 random inputs (SplitMix64, seed 14) through scenario parsing, the models and the guidance
/// step: counts of accepted and refused inputs printed; a panic or a NaN out fails it.
#[test]
#[ignore = "10^6 inputs (about a minute in release)"]
fn soak_a_million_random_inputs() {
    let start = std::time::Instant::now();
    let mut rng = SplitMix64::new(14);
    let wild = |rng: &mut SplitMix64| -> f64 {
        match rng.next_u64() % 8 {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => -1e300,
            3 => f64::from_bits(rng.next_u64()),
            _ => (rng.uniform() - 0.5) * 2e6,
        }
    };
    let (atm, aero, engine) = (
        Us76::default(),
        GhameAero::default(),
        GhameEngine::default(),
    );
    let wind = WindTable::truth().unwrap();
    let mut fl = Flight::new();
    let (mut parsed, mut refused, mut model_ok, mut model_err) = (0u64, 0u64, 0u64, 0u64);
    let (mut nav_ok, mut nav_refused, mut replans) = (0u64, 0u64, 0u64);
    let (mut converged, mut flights) = (0u64, 0u64);
    const N: u64 = 1_000_000;
    for i in 0..N {
        match i % 4 {
            0 => {
                let sec = SECTIONS[(rng.next_u64() % 9) as usize];
                let key = KEYS[(rng.next_u64() % 16) as usize];
                let text = format!("[{sec}]\n{key} = {:?}\n", wild(&mut rng));
                match Scenario::from_toml(&text).and_then(|s| s.validate().map(|()| s)) {
                    Ok(_) => parsed += 1,
                    Err(_) => refused += 1,
                }
            }
            1 | 2 => {
                let (h, m, a) = (wild(&mut rng), wild(&mut rng) * 1e-4, wild(&mut rng) * 1e-6);
                let outs = [
                    atm.sample(h).map(|s| s.density),
                    wind.sample(h).map(|s| s.east_ft_s + s.north_ft_s),
                    aero.coefficient_values(m, a).map(|c| c.cl + c.cd),
                    engine
                        .values(rng.uniform() * 0.01, h * 0.01, m, a, rng.uniform() * 2.0)
                        .map(|e| e.thrust_lbf + e.fuel_flow_slug_s),
                ];
                for o in outs {
                    match o {
                        Ok(v) => {
                            assert!(v.is_finite(), "NaN out at input {i}");
                            model_ok += 1;
                        }
                        Err(_) => model_err += 1,
                    }
                }
            }
            _ => {
                // A closed loop on the truth with corrupted navigation mixed in: 3 in 4 inputs
                // the true state (a re-plan every cycle), 1 in 8 the true state with noise of
                // a navigation filter (+-200 ft, +-2 ft/s: accepted), 1 in 8 wild numbers
                // (refused). A flight that ends (or leaves the models) starts a new one.
                let truth_nav = fl.truth.nav();
                let nav = match rng.next_u64() % 8 {
                    0 => NavState {
                        t_s: wild(&mut rng),
                        r_eci_ft: [wild(&mut rng), wild(&mut rng), wild(&mut rng)],
                        v_eci_ft_s: [wild(&mut rng), wild(&mut rng), wild(&mut rng)],
                        weight_lb: wild(&mut rng),
                    },
                    1 => NavState {
                        r_eci_ft: truth_nav
                            .r_eci_ft
                            .map(|x| x + 400.0 * (rng.uniform() - 0.5)),
                        v_eci_ft_s: truth_nav
                            .v_eci_ft_s
                            .map(|v| v + 4.0 * (rng.uniform() - 0.5)),
                        ..truth_nav
                    },
                    _ => truth_nav,
                };
                let info = fl.g.replan(&nav);
                if info.outcome.replanned() {
                    replans += 1;
                    if info.outcome.converged() {
                        converged += 1;
                    }
                }
                let (cmd, fault) = fl.g.command(&nav);
                assert!(finite(&cmd), "non-finite command at input {i}: {nav:?}");
                if fault.is_some() {
                    nav_refused += 1;
                } else {
                    nav_ok += 1;
                }
                let limit = fl.g.plan_end_s() + 30.0;
                let flying = !fl.truth.done()
                    && fl.truth.time_s() < limit
                    && matches!(fl.truth.step(&cmd, limit), Ok(false));
                if !flying {
                    flights += 1;
                    fl = Flight::new();
                }
            }
        }
    }
    eprintln!(
        "[soak] {N} inputs in {:.1} s: scenarios {parsed} parsed / {refused} refused; model calls \
         {model_ok} finite / {model_err} refused; guidance steps {nav_ok} accepted / {nav_refused} \
         refused, {replans} re-plans ({converged} converged), {flights} flights ended; no panic, \
         no NaN",
        start.elapsed().as_secs_f64()
    );
}

/// Jumps are between navigation states: the first state is compared with nothing, so a vehicle
/// starting 5,000 ft and 400 ft/s off the plan is accepted (beyond the jump test's 3,000 ft and
/// 300 ft/s), and the next state jumping back as far is refused.
#[test]
fn first_navigation_state_may_start_off_the_plan() {
    let (mut g, base) = guidance();
    let (r, v) = (
        base.r_eci_ft.iter().map(|x| x * x).sum::<f64>().sqrt(),
        base.v_eci_ft_s.iter().map(|x| x * x).sum::<f64>().sqrt(),
    );
    let off = NavState {
        r_eci_ft: base.r_eci_ft.map(|x| x * (1.0 + 5_000.0 / r)),
        v_eci_ft_s: base.v_eci_ft_s.map(|x| x * (1.0 + 400.0 / v)),
        ..base
    };
    let info = g.replan(&off);
    assert!(
        !matches!(info.outcome, CycleOutcome::Nav(_)),
        "{:?}",
        info.outcome
    );
    assert_eq!(g.command(&off).1, None);
    let back = NavState {
        t_s: base.t_s + 0.02,
        ..base
    };
    let (cmd, fault) = g.command(&back);
    assert_eq!(fault, Some(NavFault::Jump));
    assert!(finite(&cmd));
}
