//! Checks of the necessary conditions against central differences and brute force.

use super::control::{hamiltonian, optimal_control, HamiltonianAt};
use super::*;
use crate::atmosphere::Us76;
use crate::dynamics::{Control, Environment, Models};
use crate::frames;
use crate::units::{Scales, R0_FT};
use crate::vehicle::{GhameAero, GhameEngine};
use crate::wind::{WindTable, GUIDANCE_CSV};

const D: f64 = core::f64::consts::PI / 180.0;

struct Fixture {
    atm: Us76,
    aero: GhameAero,
    eng: GhameEngine,
    wind: WindTable,
}

impl Fixture {
    /// The fixture without wind.
    fn calm() -> Self {
        Self {
            wind: WindTable::default(),
            ..Self::new()
        }
    }
    fn new() -> Self {
        Self {
            atm: Us76::default(),
            aero: GhameAero::default(),
            eng: GhameEngine::default(),
            wind: WindTable::from_csv_str(GUIDANCE_CSV).unwrap(),
        }
    }
    fn models(&self) -> Models<'_> {
        Models {
            atmosphere: &self.atm,
            aero: &self.aero,
            engine: &self.eng,
            wind: &self.wind,
        }
    }
}

/// A mid-ascent state (96,300 ft, between wind knots, 8,000 ft/s, climbing 2 deg) with costates of the size the
/// solver sees, Pv off the velocity by about 8 deg and out of the vertical plane.
fn point(env: &Environment) -> ([f64; 7], [f64; 7]) {
    let lat = 30.0 * D;
    let r = frames::position(1.0 + 96_300.0 / R0_FT, lat, -78.0 * D);
    let v = frames::velocity(&r, env.scales.speed(8_000.0), 2.0 * D, 44.0 * D).unwrap();
    let (up, east, north) = frames::local_axes(&r).unwrap();
    let vh: [f64; 3] = core::array::from_fn(|i| v[i] / crate::ad::v3::norm(&v));
    let pv: [f64; 3] =
        core::array::from_fn(|i| 0.35 * vh[i] + 0.05 * up[i] + 0.02 * (east[i] - north[i]));
    let x = [r[0], r[1], r[2], v[0], v[1], v[2], 0.9];
    let p = [0.6, -3.9, 2.1, pv[0], pv[1], pv[2], 1.02];
    (x, p)
}

fn ascent<'a>(models: Models<'a>, env: Environment, x0: [f64; 7]) -> Ascent<'a> {
    Ascent {
        models,
        env,
        x0,
        target: Target {
            radius: 1.0 + 130_000.0 / R0_FT,
            speed: env.scales.speed(14_000.0),
            inclination: 51.6 * D,
            flight_path: 0.0,
        },
        settings: OcpSettings::default(),
        fixed_tf: 0.0,
    }
}

#[test]
fn costate_equations_are_minus_dh_dx_by_central_differences() {
    let fx = Fixture::new();
    let env = Environment::new(280_000.0, true);
    let (x, p) = point(&env);
    let a = ascent(fx.models(), env, x);
    let u = Control {
        alpha: 5.0 * D,
        roll: 20.0 * D,
    };
    let d = point_derivs(&a, &x, &p, &u).unwrap();
    let h_of = |x: &[f64; 7], u: &Control<f64>| {
        hamiltonian(&a.models, &env, &a.settings, x, &p, u)
            .unwrap()
            .0
    };
    for i in 0..7 {
        let e = 1e-7 * x[i].abs().max(1e-3);
        let (mut xp, mut xm) = (x, x);
        xp[i] += e;
        xm[i] -= e;
        let fd = (h_of(&xp, &u) - h_of(&xm, &u)) / (2.0 * e);
        let err = (d.hx[i] - fd).abs() / fd.abs().max(1.0);
        assert!(err < 1e-6, "dH/dx_{i}: jet {} fd {fd}", d.hx[i]);
    }
    // dH/du and the Hessian in u.
    for l in 0..2 {
        let e = 1e-6;
        let (mut up, mut um) = (u, u);
        if l == 0 {
            up.alpha += e;
            um.alpha -= e;
        } else {
            up.roll += e;
            um.roll -= e;
        }
        let fd = (h_of(&x, &up) - h_of(&x, &um)) / (2.0 * e);
        assert!((d.hu[l] - fd).abs() < 1e-6 * fd.abs().max(1.0), "dH/du_{l}");
    }
    // H = P . f (Eq. (4.4)) and f = dH/dP.
    let mut h = 0.0;
    for i in 0..7 {
        h += p[i] * d.f[i];
    }
    assert!((h - d.h).abs() < 1e-14 * h.abs().max(1.0));
}

#[test]
fn rhs_and_terminal_jacobians_match_central_differences() {
    let fx = Fixture::new();
    let env = Environment::new(280_000.0, true);
    let (x, p) = point(&env);
    let mut a = ascent(fx.models(), env, x);
    a.settings.eps_roll = 0.3; // exercise the 2x2 control sensitivity
    let mut y = [0.0; NY];
    y[..7].copy_from_slice(&x);
    y[7..14].copy_from_slice(&p);
    y[I_TF] = 0.21;
    y[I_NU..].copy_from_slice(&[0.4, -0.2, 0.05, 0.3]);
    let sol_at = |y: &[f64; NY]| {
        let (x, p) = split(y);
        optimal_control(&a.models, &env, &a.settings, &x, &p, 0.0).unwrap()
    };
    let sol = sol_at(&y);
    assert_eq!(sol.bound, 0);
    let mut f = [0.0; NY];
    let mut j = [[0.0; NY]; NY];
    rhs_at(&a, &y, &sol, &mut f, Some(&mut j)).unwrap();
    let mut f2 = [0.0; NY];
    rhs_at(&a, &y, &sol, &mut f2, None).unwrap();
    for i in 0..NY {
        assert!(
            (f[i] - f2[i]).abs() <= 1e-13 * f[i].abs().max(1e-12),
            "rhs paths differ at {i}"
        );
    }
    let mut worst: f64 = 0.0;
    for c in 0..NY {
        let e = 1e-6 * y[c].abs().max(1e-2);
        let (mut yp, mut ym) = (y, y);
        yp[c] += e;
        ym[c] -= e;
        let (mut fp, mut fm) = ([0.0; NY], [0.0; NY]);
        rhs_at(&a, &yp, &sol_at(&yp), &mut fp, None).unwrap();
        rhs_at(&a, &ym, &sol_at(&ym), &mut fm, None).unwrap();
        for r in 0..NY {
            let fd = (fp[r] - fm[r]) / (2.0 * e);
            worst = worst.max((j[r][c] - fd).abs() / fd.abs().max(1.0));
        }
    }
    assert!(
        worst < 1e-5,
        "rhs Jacobian vs central differences: {worst:e}"
    );
    // Terminal conditions.
    let mut res = [0.0; 12];
    let mut jac = [[0.0; NY]; 12];
    right_bc(&a, &y, &sol, &mut res, &mut jac).unwrap();
    let mut worst: f64 = 0.0;
    for c in 0..NY {
        let e = 1e-6 * y[c].abs().max(1e-2);
        let (mut yp, mut ym) = (y, y);
        yp[c] += e;
        ym[c] -= e;
        let (mut rp, mut rm) = ([0.0; 12], [0.0; 12]);
        let mut jj = [[0.0; NY]; 12];
        right_bc(&a, &yp, &sol_at(&yp), &mut rp, &mut jj).unwrap();
        right_bc(&a, &ym, &sol_at(&ym), &mut rm, &mut jj).unwrap();
        for r in 0..12 {
            let fd = (rp[r] - rm[r]) / (2.0 * e);
            worst = worst.max((jac[r][c] - fd).abs() / fd.abs().max(1.0));
        }
    }
    assert!(
        worst < 1e-5,
        "terminal Jacobian vs central differences: {worst:e}"
    );
}

#[test]
fn transversality_matches_the_printed_form_with_the_corrected_sign() {
    // Eq. (4.61) with its sign corrected (the text's minus before (V.r) is a sign slip that
    // shows only when gamma_f != 0): with P(tf) = sum nu_i dPsi_i/dx,
    // V^2 (r.Pv) - r^2 (V.Pr) + (r.V)[r.Pr - V.Pv] = 0 whatever nu (gamma_f != 0 here).
    let env = Environment::new(280_000.0, true);
    let (x, _) = point(&env);
    let t = Target::of_state(&[x[0], x[1], x[2]], &[x[3], x[4], x[5]]);
    let r: [Jet<6>; 3] = core::array::from_fn(|i| Jet::variable(x[i], i));
    let v: [Jet<6>; 3] = core::array::from_fn(|i| Jet::variable(x[3 + i], 3 + i));
    let psi = t.psi(&r, &v);
    let nu = [0.3, -1.1, 0.7, 0.45];
    let mut pr = [0.0; 3];
    let mut pv = [0.0; 3];
    for i in 0..4 {
        for k in 0..3 {
            pr[k] += nu[i] * psi[i].g[k];
            pv[k] += nu[i] * psi[i].g[3 + k];
        }
    }
    let (rr, vv) = ([x[0], x[1], x[2]], [x[3], x[4], x[5]]);
    use crate::ad::v3::dot;
    let e461 = dot(&vv, &vv) * dot(&rr, &pv) - dot(&rr, &rr) * dot(&vv, &pr)
        + dot(&rr, &vv) * (dot(&rr, &pr) - dot(&vv, &pv));
    assert!(e461.abs() < 1e-12, "{e461}");
}

#[test]
fn optimal_control_is_the_global_maximizer_of_h() {
    let fx = Fixture::new();
    let env = Environment::new(280_000.0, true);
    let (x, p0) = point(&env);
    let s = OcpSettings::default();
    // Several costate directions, including Pv along Vr (roll immaterial) and Pv pointing
    // below the velocity (best alpha near or on the lower bound, possibly inverted).
    let mut cases = [p0; 4];
    cases[1][3..6].copy_from_slice(&[x[3] * 1.7, x[4] * 1.7, x[5] * 1.7]);
    let (up, _, _) = frames::local_axes(&[x[0], x[1], x[2]]).unwrap();
    for i in 0..3 {
        cases[2][3 + i] = p0[3 + i] - 0.12 * up[i];
        cases[3][3 + i] = p0[3 + i] + 0.3 * up[i];
    }
    for (n, p) in cases.iter().enumerate() {
        let sol = optimal_control(&fx.models(), &env, &s, &x, p, 0.0).unwrap();
        // Brute force over a fine (alpha, roll) grid.
        let mut best = f64::NEG_INFINITY;
        for ia in 0..=240 {
            let alpha = s.alpha_min + (s.alpha_max - s.alpha_min) * ia as f64 / 240.0;
            for ir in 0..360 {
                let roll = -core::f64::consts::PI + ir as f64 * D;
                let u = Control { alpha, roll };
                let (h, _) = hamiltonian(&fx.models(), &env, &s, &x, p, &u).unwrap();
                best = best.max(h);
            }
        }
        assert!(
            sol.h >= best - 1e-12,
            "case {n}: search {} < brute force {best}",
            sol.h
        );
        assert!(sol.alpha >= s.alpha_min - 1e-15 && sol.alpha <= s.alpha_max + 1e-15);
        if sol.bound == 0 {
            assert!(
                sol.h_aa < 0.0,
                "case {n}: interior maximum must have d2H/dalpha2 < 0"
            );
        }
    }
    // Pv exactly along Vr: the roll is immaterial; the hint is kept, no NaN.
    let mut p = p0;
    let r = [x[0], x[1], x[2]];
    let h_ft = (crate::ad::v3::norm(&r) - 1.0) * R0_FT;
    let vr = crate::dynamics::air_velocity(&fx.wind, &env, &r, &[x[3], x[4], x[5]], h_ft).unwrap();
    p[3..6].copy_from_slice(&vr);
    let models = fx.models();
    let roll = HamiltonianAt::new(&models, &env, &s, &x, &p)
        .unwrap()
        .pv_roll(0.25);
    assert_eq!(roll, 0.25);
    let sol = optimal_control(&fx.models(), &env, &s, &x, &p, 0.25).unwrap();
    assert!(sol.alpha.is_finite() && sol.roll.is_finite() && sol.h.is_finite());
}

/// A seeded uniform draw on `[lo, hi)` (LCG: reproducible, no dependency).
fn lcg(seed: u64) -> impl FnMut(f64, f64) -> f64 {
    let mut seed = seed;
    move |lo: f64, hi: f64| {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// A random point over and beyond the flight envelope for case number `case`: the model
/// source (fits, every fourth the tables), Earth rotation (off every fifth), the state,
/// costates and throttle, regularized every third.
fn random_point(
    fx: &mut Fixture,
    uniform: &mut impl FnMut(f64, f64) -> f64,
    case: usize,
) -> (Environment, [f64; 7], [f64; 7], OcpSettings) {
    use crate::vehicle::ModelSource;
    let source = if case % 4 == 3 {
        ModelSource::Table
    } else {
        ModelSource::Fit
    };
    fx.aero.source = source;
    fx.eng.source = source;
    let env = Environment::new(uniform(240_000.0, 300_000.0), case % 5 != 4);
    let r = frames::position(
        1.0 + uniform(60_000.0, 200_000.0) / R0_FT,
        uniform(-60.0, 60.0) * D,
        uniform(-180.0, 180.0) * D,
    );
    let speed = env.scales.speed(uniform(4_000.0, 17_000.0));
    let v = frames::velocity(
        &r,
        speed,
        uniform(-5.0, 15.0) * D,
        uniform(-90.0, 180.0) * D,
    )
    .unwrap();
    let x = [r[0], r[1], r[2], v[0], v[1], v[2], uniform(0.6, 1.0)];
    let p: [f64; 7] = core::array::from_fn(|_| uniform(-4.0, 4.0));
    let mut settings = OcpSettings {
        throttle: uniform(0.0, 2.0),
        ..OcpSettings::default()
    };
    if case % 3 == 1 {
        settings.eps_alpha = uniform(0.0, 1.0);
        settings.alpha_ref = uniform(0.0, 0.15);
        settings.eps_roll = uniform(0.0, 1.0);
        settings.roll_ref = uniform(-3.0, 3.0);
    }
    (env, x, p, settings)
}

#[test]
fn point_derivs_equal_the_full_jets() {
    // f and its first partials come from the same operations on the same partials as the full
    // Jet<9> evaluation (the (r, V) condition computed in six variables and padded): f equal to
    // the last bit, its partials to rounding. The Hessian of H comes from a jet of H alone (`costate_rate`), a different
    // order of the same sums: equal to rounding, i.e. within a few ulps of the sum of the
    // magnitudes of the terms p_i d2f_i.
    use crate::ad::Jet;
    let mut fx = Fixture::new();
    let mut uniform = lcg(0xD1FF);
    let mut worst = 0.0_f64;
    for case in 0..300 {
        let (env, x, p, settings) = random_point(&mut fx, &mut uniform, case);
        let mut a = ascent(fx.models(), env, x);
        a.settings = settings;
        let u = Control {
            alpha: uniform(-3.0, 21.0) * D,
            roll: uniform(-4.0, 4.0),
        };
        let d = point_derivs(&a, &x, &p, &u).unwrap();
        let xs: [Jet<9>; 7] = core::array::from_fn(|i| Jet::variable(x[i], i));
        let us = Control {
            alpha: Jet::<9>::variable(u.alpha, 7),
            roll: Jet::<9>::variable(u.roll, 8),
        };
        let (f, _) = state_derivative(&a.models, &env, &xs, &us, settings.throttle).unwrap();
        for i in 0..7 {
            assert_eq!(d.f[i], f[i].v, "f_{i} at case {case}");
            // The gradient's scale: the weight's reciprocal divides differently over first-order
            // duals than over jets (a rounding apart).
            let g_scale = f[i].g.iter().fold(0.0_f64, |m, g| m.max(libm::fabs(*g)));
            for k in 0..9 {
                let got = if k < 7 { d.fx[i][k] } else { d.fu[i][k - 7] };
                assert!(
                    libm::fabs(got - f[i].g[k]) <= 1e-14 * g_scale,
                    "df_{i}/dy_{k} at case {case}: {got} against {}",
                    f[i].g[k]
                );
            }
        }
        // The regularization's own second derivatives, as `point_derivs` subtracts them.
        let reg = [settings.eps_alpha, settings.eps_roll];
        for k in 0..9 {
            for l in 0..9 {
                let (mut h, mut mag) = (0.0, 0.0);
                for i in 0..7 {
                    h += p[i] * f[i].h[k][l];
                    mag += libm::fabs(p[i] * f[i].h[k][l]);
                }
                let got = match (k < 7, l < 7) {
                    (true, true) => d.hxx[k][l],
                    (true, false) => d.hxu[k][l - 7],
                    (false, true) => continue,
                    (false, false) => {
                        if k == l {
                            h -= reg[k - 7];
                            mag += reg[k - 7];
                        }
                        d.huu[k - 7][l - 7]
                    }
                };
                let err = libm::fabs(got - h) / mag.max(f64::MIN_POSITIVE);
                worst = worst.max(err);
                assert!(
                    err <= 1e-13,
                    "d2H/dy_{k}dy_{l} at case {case}: {got} against {h} (terms {mag:.3e})"
                );
            }
        }
    }
    std::println!("Hessian of H alone vs the full jets: worst error {worst:.2e} of the terms' sum");
    // A non-finite control is refused, as the full evaluation refuses it.
    let (env, x, p, _) = random_point(&mut fx, &mut uniform, 0);
    let a = ascent(fx.models(), env, x);
    let bad = Control {
        alpha: 0.05,
        roll: f64::NAN,
    };
    assert!(point_derivs(&a, &x, &p, &bad).is_err());
}

/// The control search's cached H (the state-only part once per point, partials in alpha only)
/// equals the full evaluation bit for bit: plain values against `hamiltonian::<f64>`, jets in
/// alpha and in (alpha, roll) against `hamiltonian` over jets with the state held constant, the
/// roll against the relative-velocity frame computed afresh; over random points of the ascent
/// (winds, rotating Earth, both model sources, regularized or not).
#[test]
fn cached_hamiltonian_equals_the_full_one() {
    use crate::ad::Jet;
    let mut fx = Fixture::new();
    let mut uniform = lcg(0x5EED);
    let mut n = 0;
    for case in 0..400 {
        let (env, x, p, settings) = random_point(&mut fx, &mut uniform, case);
        let r = [x[0], x[1], x[2]];
        let v = [x[3], x[4], x[5]];
        let models = fx.models();
        let hz = HamiltonianAt::new(&models, &env, &settings, &x, &p).unwrap();
        // The roll: the frame afresh, as `pv_roll` computed it before the cache.
        let h_ft = (crate::ad::v3::norm(&r) - 1.0) * R0_FT;
        let vr = crate::dynamics::air_velocity(&fx.wind, &env, &r, &v, h_ft).unwrap();
        let (_, e1, e2, _) = crate::dynamics::wind_frame(&r, &vr).unwrap();
        let pv = [p[3], p[4], p[5]];
        let (c1, c2) = (crate::ad::v3::dot(&pv, &e1), crate::ad::v3::dot(&pv, &e2));
        assert_eq!(hz.pv_roll(0.0), libm::atan2(c2, c1));
        let xj1: [Jet<1>; 7] = core::array::from_fn(|i| Jet::constant(x[i]));
        let xj2: [Jet<2>; 7] = core::array::from_fn(|i| Jet::constant(x[i]));
        for _ in 0..8 {
            let (alpha, roll) = (uniform(-3.0, 21.0) * D, uniform(-4.0, 4.0));
            let u = Control { alpha, roll };
            let full = hamiltonian(&models, &env, &settings, &x, &p, &u).unwrap().0;
            assert_eq!(hz.value(alpha, roll).unwrap(), full, "H at case {case}");
            let u1 = Control {
                alpha: Jet::<1>::variable(alpha, 0),
                roll: Jet::<1>::constant(roll),
            };
            let full1 = hamiltonian(&models, &env, &settings, &xj1, &p, &u1)
                .unwrap()
                .0;
            assert_eq!(
                hz.jet::<1>(alpha, roll).unwrap(),
                full1,
                "H(alpha) at case {case}"
            );
            // The search's per-branch path: the roll's side once, the models once per alpha.
            let br = hz.branch(roll).unwrap();
            let forces = hz.plain_forces(alpha).unwrap();
            assert_eq!(
                hz.value_on(&br, alpha, &forces).unwrap(),
                full,
                "case {case}"
            );
            assert_eq!(hz.jet_on(&br, alpha).unwrap(), full1, "case {case}");
            let u2 = Control {
                alpha: Jet::<2>::variable(alpha, 0),
                roll: Jet::<2>::variable(roll, 1),
            };
            let full2 = hamiltonian(&models, &env, &settings, &xj2, &p, &u2)
                .unwrap()
                .0;
            assert_eq!(
                hz.jet::<2>(alpha, roll).unwrap(),
                full2,
                "H(alpha, roll) at case {case}"
            );
            n += 1;
        }
        // Bad controls are refused as the full evaluation refuses them.
        assert!(hz.value(30.0 * D, 0.0).is_err());
        assert!(hz.jet::<1>(0.1, f64::NAN).is_err());
        assert!(hz.branch(f64::NAN).is_err());
        assert!(hz.plain_forces(30.0 * D).is_err());
    }
    assert_eq!(n, 3_200);
}

#[test]
fn alpha_bounds_are_a_clamp_and_bad_settings_are_errors() {
    let fx = Fixture::new();
    let env = Environment::new(280_000.0, true);
    let (x, mut p) = point(&env);
    let (up, _, _) = frames::local_axes(&[x[0], x[1], x[2]]).unwrap();
    for i in 0..3 {
        p[3 + i] += 0.3 * up[i]; // wants a large alpha
    }
    let free = optimal_control(&fx.models(), &env, &OcpSettings::default(), &x, &p, 0.0).unwrap();
    let s = OcpSettings {
        alpha_max: 0.5 * free.alpha,
        ..OcpSettings::default()
    };
    let bounded = optimal_control(&fx.models(), &env, &s, &x, &p, 0.0).unwrap();
    assert_eq!(bounded.bound, 1);
    assert_eq!(bounded.alpha, s.alpha_max);
    assert!(bounded.h <= free.h);
    let bad = OcpSettings {
        alpha_max: 30.0 * D,
        ..OcpSettings::default()
    };
    assert!(bad.validate().is_err());
    let bad = OcpSettings {
        throttle: f64::NAN,
        ..OcpSettings::default()
    };
    assert!(bad.validate().is_err());
    let _ = Scales::new(1.0);
}

#[test]
#[ignore = "runs the whole cold-start chain: about 6 s in release"]
fn stored_seed_is_what_the_chain_produces() {
    use super::seed::{seed_params, SEED_CONTROLS, SEED_INTERVALS, SEED_NODES};
    use super::{cold_start, AscentWorkspace, ColdProblem};
    let fx = Fixture::new();
    let (atm, aero, eng) = (&fx.atm, &fx.aero, &fx.eng);
    let calm = WindTable::default();
    let models = Models {
        atmosphere: atm,
        aero,
        engine: eng,
        wind: &calm,
    };
    let mut ws = AscentWorkspace::<101>::new_boxed();
    let pb = ColdProblem {
        base: OcpSettings::default(),
        ..ColdProblem::new(
            models,
            Scales::new(280_000.0),
            seed_params(),
            SEED_INTERVALS,
        )
    };
    let r = cold_start(&mut ws, pb).unwrap();
    assert!(r.converged(), "{r:?}");
    let mut worst: f64 = 0.0;
    for k in 0..=SEED_INTERVALS {
        for i in 0..NY {
            worst = worst.max((ws.nodes[k][i] - SEED_NODES[k][i]).abs());
        }
        worst = worst.max((ws.controls[k].alpha - SEED_CONTROLS[k][0]).abs());
    }
    assert!(
        worst < 1e-6,
        "stored seed differs from the chain by {worst:e}: run ghv regenerate-seed"
    );
}

/// Largest difference of two solutions' node values (the same grid).
fn node_difference(a: &[super::Node], b: &[super::Node]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).amax())
        .fold(0.0, f64::max)
}

/// A continuation with settings `cs` from the stored seed (M = 50) is refused (an `Err`).
fn refused<'m>(
    ws: &mut super::AscentWorkspace<101>,
    path: impl FnMut(f64) -> Result<super::Ascent<'m>, Error>,
    cs: &super::ContinuationSettings,
) -> bool {
    super::load_seed(ws, 50).unwrap();
    ws.continuation(path, cs, |_, _, _| {}).is_err()
}

/// The stored seed's parameters, and the same from 80,000 ft (a short continuation path).
fn seed_from_80kft() -> (super::Params, super::Params) {
    let from = super::seed::seed_params();
    let mut goal = from;
    goal.altitude = 80_000.0 / crate::units::R0_FT;
    (from, goal)
}

/// The continuation's work budget is a hard cap: with `max_newton_iterations = 3` a path that
/// needs more stops within 3 iterations (not converged, the last converged solution kept);
/// without the cap the same path converges.
#[test]
fn continuation_iteration_budget_is_hit_on_purpose() {
    use super::{load_seed, AscentWorkspace, ContinuationSettings, Params};
    let fx = Fixture::calm();
    let models = fx.models();
    let scales = Scales::new(280_000.0);
    let (from, goal) = seed_from_80kft();
    let path =
        |s: f64| Params::blend(&from, &goal, s).ascent(models, scales, &OcpSettings::default());
    let mut ws = AscentWorkspace::<101>::new_boxed();
    load_seed(&mut ws, 50).unwrap();
    let capped = ContinuationSettings {
        max_newton_iterations: 3,
        ..Default::default()
    };
    let c = ws.continuation(path, &capped, |_, _, _| {}).unwrap();
    assert!(!c.converged() && c.newton_iterations <= 3, "{c:?}");
    assert!(ws.nodes[..=50]
        .iter()
        .all(|n| n.iter().all(|v| v.is_finite())));
    load_seed(&mut ws, 50).unwrap();
    let c = ws
        .continuation(path, &ContinuationSettings::default(), |_, _, _| {})
        .unwrap();
    assert!(c.converged() && c.newton_iterations > 3, "{c:?}");
}

/// [`ContinuationSettings::path_tol_residual`]: the intermediate steps stop at the loose
/// tolerance (each logged step short of the end at most it, some above the exact steps'), the
/// end keeps Newton's, and the path reaches the same solution as with exact steps (to the
/// Newton tolerance) in fewer iterations; with [`ContinuationSettings::end_tol_residual`] the
/// end stops loose too, one Newton solve short of the same solution.
#[test]
fn continuation_path_tolerance_loosens_only_the_intermediate_steps() {
    use super::{load_seed, AscentWorkspace, ContinuationSettings, Params};
    let fx = Fixture::calm();
    let models = fx.models();
    let scales = Scales::new(280_000.0);
    let (from, mut goal) = seed_from_80kft();
    goal.target.speed = scales.speed(15_500.0);
    let path =
        |s: f64| Params::blend(&from, &goal, s).ascent(models, scales, &OcpSettings::default());
    let mut ws = AscentWorkspace::<101>::new_boxed();
    let exact = ContinuationSettings::default();
    let loose = ContinuationSettings {
        path_tol_residual: 1e-4,
        ..exact
    };
    let mut runs = Vec::new();
    for cs in [exact, loose] {
        load_seed(&mut ws, 50).unwrap();
        let mut steps = Vec::new();
        let c = ws
            .continuation(path, &cs, |s, r, _| {
                if r.converged() {
                    steps.push((s, r.residual));
                }
            })
            .unwrap();
        assert!(c.converged(), "{c:?}");
        assert!(c.last.residual <= cs.newton.tol_residual, "{c:?}");
        runs.push((c.newton_iterations, steps, ws.nodes[..=50].to_vec()));
    }
    let (its_exact, steps_exact, nodes_exact) = &runs[0];
    let (its_loose, steps_loose, nodes_loose) = &runs[1];
    let tight = exact.newton.tol_residual;
    assert!(
        steps_exact.iter().all(|&(_, r)| r <= tight),
        "{steps_exact:?}"
    );
    let inner: Vec<_> = steps_loose.iter().filter(|&&(s, _)| s < 1.0).collect();
    assert!(inner.iter().all(|&&(_, r)| r <= 1e-4), "{steps_loose:?}");
    assert!(inner.iter().any(|&&(_, r)| r > tight), "{steps_loose:?}");
    assert!(its_loose < its_exact, "{its_loose} vs {its_exact}");
    let worst = node_difference(nodes_exact, nodes_loose);
    assert!(worst < 1e-7, "end solutions differ by {worst:e}");
    // The end loose too (`end_tol_residual`): it stops at 1e-4, no later than the exact end,
    // and one Newton solve from there lands on the exact end's solution.
    let open_end = ContinuationSettings {
        end_tol_residual: 1e-4,
        ..loose
    };
    load_seed(&mut ws, 50).unwrap();
    let c = ws.continuation(path, &open_end, |_, _, _| {}).unwrap();
    assert!(c.converged() && c.last.residual <= 1e-4, "{c:?}");
    assert!(c.last.residual > tight, "{c:?}");
    assert!(
        c.newton_iterations < *its_loose,
        "{} vs {its_loose}",
        c.newton_iterations
    );
    let r = ws.solve(&path(1.0).unwrap(), &exact.newton).unwrap();
    assert!(r.converged() && r.residual <= tight, "{r:?}");
    let worst = node_difference(nodes_exact, &ws.nodes[..=50]);
    assert!(worst < 1e-7, "polished end differs by {worst:e}");
    // Out of range: refused.
    for bad in [
        ContinuationSettings {
            path_tol_residual: -1.0,
            ..exact
        },
        ContinuationSettings {
            end_tol_residual: 2.0,
            ..exact
        },
    ] {
        assert!(refused(&mut ws, path, &bad), "{bad:?}");
    }
}

/// [`ContinuationSettings::predictor_fraction`]: on a path whose first long steps fail, the
/// predictor-residual step control takes other steps (more here: a heuristic, measured on the
/// envelope draws) to the same solution as the plain doubling (to the Newton tolerance); out
/// of range it is refused.
#[test]
fn continuation_predictor_step_control_reaches_the_same_solution() {
    use super::{load_seed, AscentWorkspace, ContinuationSettings, Params};
    let fx = Fixture::calm();
    let models = fx.models();
    let scales = Scales::new(280_000.0);
    let (from, mut goal) = seed_from_80kft();
    goal.target.speed = scales.speed(15_500.0);
    goal.target.radius = 1.0 + 160_000.0 / R0_FT;
    let path =
        |s: f64| Params::blend(&from, &goal, s).ascent(models, scales, &OcpSettings::default());
    let mut ws = AscentWorkspace::<101>::new_boxed();
    let plain = ContinuationSettings {
        first_step: 0.5,
        ..Default::default()
    };
    let mut ends = Vec::new();
    for fraction in [0.0, 0.6] {
        let cs = ContinuationSettings {
            predictor_fraction: fraction,
            ..plain
        };
        load_seed(&mut ws, 50).unwrap();
        let c = ws.continuation(path, &cs, |_, _, _| {}).unwrap();
        assert!(c.converged() && c.failures > 0, "{c:?}");
        ends.push((c.steps, ws.nodes[..=50].to_vec()));
    }
    // The control engaged: another sequence of steps (4 plain, 12 with it on this path).
    assert_ne!(ends[0].0, ends[1].0);
    let worst = node_difference(&ends[0].1, &ends[1].1);
    assert!(worst < 1e-7, "end solutions differ by {worst:e}");
    let bad = ContinuationSettings {
        predictor_fraction: 1.5,
        ..plain
    };
    assert!(refused(&mut ws, path, &bad), "{bad:?}");
}

/// [`Predictor::weights`]: Lagrange extrapolation, exact on the polynomials of its order
/// (closed form): the parabola's weights reproduce p(s) = 3 - 2 s + 5 s^2 at an unequally
/// spaced next point, the secant's reproduce a line and miss the parabola by exactly
/// c (x - s)(x - s_prev); with fewer solutions both fall back (line, then the current one).
#[test]
fn predictor_weights_are_exact_on_their_polynomials() {
    use super::Predictor;
    let p = |x: f64| 3.0 - 2.0 * x + 5.0 * x * x;
    let line = |x: f64| 3.0 - 2.0 * x;
    let at = [0.55, 0.3, 0.2];
    let x = 0.8;
    let apply = |w: [f64; 3], f: &dyn Fn(f64) -> f64| -> f64 {
        (0..3)
            .map(|j| if w[j] == 0.0 { 0.0 } else { w[j] * f(at[j]) })
            .sum()
    };
    let wq = Predictor::Quadratic.weights(x, at);
    assert!((apply(wq, &p) - p(x)).abs() < 1e-12, "{wq:?}");
    assert!((wq.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    let ws = Predictor::Secant.weights(x, at);
    assert_eq!(ws[2], 0.0);
    assert!((apply(ws, &line) - line(x)).abs() < 1e-12, "{ws:?}");
    let miss = p(x) - apply(ws, &p);
    assert!(
        (miss - 5.0 * (x - at[0]) * (x - at[1])).abs() < 1e-12,
        "{miss}"
    );
    // Without a third solution the parabola is the secant; without a second, the current one.
    let two = [0.55, 0.3, f64::NAN];
    assert_eq!(
        Predictor::Quadratic.weights(x, two),
        Predictor::Secant.weights(x, two)
    );
    let one = [0.55, f64::NAN, f64::NAN];
    assert_eq!(Predictor::Quadratic.weights(x, one), [1.0, 0.0, 0.0]);
}

/// [`Predictor`] on a continuation path that turns the ground track (15 deg of inclination; the
/// planner's first-stage models, corners rounded):
/// the parabola reaches the same solution as the secant (to the Newton tolerance) in fewer
/// Newton iterations.
#[test]
fn continuation_quadratic_predictor_reaches_the_same_solution_in_fewer_iterations() {
    use super::{load_seed, AscentWorkspace, ContinuationSettings, Params, Predictor};
    let mut fx = Fixture::calm();
    fx.atm.corner_smoothing_m = crate::atmosphere::US76_PLANNING_CORNER_M;
    let models = fx.models();
    let scales = Scales::new(280_000.0);
    let (from, mut goal) = seed_from_80kft();
    goal.target.speed = scales.speed(15_500.0);
    goal.target.radius = 1.0 + 150_000.0 / R0_FT;
    goal.target.inclination += 15.0 * D;
    let path =
        |s: f64| Params::blend(&from, &goal, s).ascent(models, scales, &OcpSettings::default());
    let mut ws = AscentWorkspace::<101>::new_boxed();
    let mut runs = Vec::new();
    for predictor in [Predictor::Secant, Predictor::Quadratic] {
        let cs = ContinuationSettings {
            predictor,
            ..Default::default()
        };
        load_seed(&mut ws, 50).unwrap();
        let c = ws.continuation(path, &cs, |_, _, _| {}).unwrap();
        assert!(c.converged(), "{predictor:?}: {c:?}");
        eprintln!(
            "{predictor:?}: {} iterations, {} steps, {} failures",
            c.newton_iterations, c.steps, c.failures
        );
        runs.push((c.newton_iterations, ws.nodes[..=50].to_vec()));
    }
    assert!(runs[1].0 < runs[0].0, "{} vs {}", runs[1].0, runs[0].0);
    let worst = node_difference(&runs[0].1, &runs[1].1);
    assert!(worst < 1e-7, "end solutions differ by {worst:e}");
}

/// The cold solve's total budget ([`ColdStartSettings::max_newton_iterations`]) bounds every
/// path together (stored-seed paths, grid rungs, the chain): a goal that needs far more work
/// stops within it, saying so.
#[test]
fn cold_solve_total_budget_is_a_hard_cap() {
    use super::seed::seed_params;
    use super::{AscentWorkspace, ColdStartSettings, ColdStartStatus, ContinuationStatus};
    let fx = Fixture::new();
    let calm = WindTable::default();
    let models = Models {
        wind: &calm,
        ..fx.models()
    };
    let scales = Scales::new(280_000.0);
    let mut goal = seed_params();
    goal.target.radius = 1.0 + 190_000.0 / R0_FT;
    goal.target.speed = scales.speed(16_500.0);
    let settings = ColdStartSettings {
        max_newton_iterations: 25,
        ..Default::default()
    };
    let mut ws = AscentWorkspace::<201>::new_boxed();
    let pb = super::ColdProblem {
        base: OcpSettings::default(),
        m_max: 100,
        settings,
        ..super::ColdProblem::new(models, scales, goal, 50)
    };
    let (r, _, _) = solve_cold(&mut ws, pb).unwrap();
    assert!(!r.converged(), "{r:?}");
    assert!(r.newton_iterations <= 25, "{r:?}");
    assert!(
        matches!(
            r.status,
            ColdStartStatus::Failed(_, Some(ContinuationStatus::IterationBudget))
        ),
        "{r:?}"
    );
}

/// The `# Memory` formula of [`AscentWorkspace`]: the BVP workspace, four node arrays
/// (`nodes`, the three of `prev`), two control arrays (`controls`, `reference`) and `m`.
#[test]
fn ascent_workspace_memory_bytes_is_its_size_and_formula() {
    use crate::bvp::BvpWorkspace;
    const CAP: usize = 401;
    let bytes = AscentWorkspace::<CAP>::MEMORY_BYTES;
    assert_eq!(bytes, core::mem::size_of::<AscentWorkspace<CAP>>());
    let bvp = 8 * CAP * (4 * NY * NY + 5 * NY) + 8 * (NY * NY + 5 * NY) + 40;
    assert_eq!(bvp, BvpWorkspace::<NY, CAP>::MEMORY_BYTES);
    assert_eq!(core::mem::size_of::<Node>(), 8 * NY);
    assert_eq!(core::mem::size_of::<ControlSolution>(), 72);
    // m, and the grid: its tag and the clustered grid's five numbers.
    assert_eq!(core::mem::size_of::<Grid>(), 48);
    assert_eq!(bytes, bvp + 4 * 8 * NY * CAP + 2 * 72 * CAP + 8 + 48);
    assert_eq!(bytes, 13_064 * CAP + 3_744); // 5.24 MB
}

static mut STATIC_WS: core::mem::MaybeUninit<AscentWorkspace<101>> =
    core::mem::MaybeUninit::uninit();

/// `init_in` zero-fills caller memory (here a `static`, first filled with garbage) into an empty
/// workspace that solves exactly as a `new_boxed` one.
#[test]
fn workspace_built_in_a_static_solves_like_a_boxed_one() {
    // SAFETY: no other test touches STATIC_WS; the pointer is valid for the whole static.
    let mem = unsafe { &mut *core::ptr::addr_of_mut!(STATIC_WS) };
    // SAFETY: writes bytes over the MaybeUninit's own storage (any bytes are valid there).
    unsafe { core::ptr::write_bytes(mem.as_mut_ptr(), 0xAB, 1) };
    let ws = AscentWorkspace::init_in(mem);
    assert_eq!(ws.m, 0);
    assert_eq!(ws.bvp.intervals(), 0);
    assert!(ws.nodes.iter().all(|n| n.iter().all(|v| *v == 0.0)));
    assert!(ws.controls.iter().all(|c| *c == ControlSolution::default()));
    let mut boxed = AscentWorkspace::<101>::new_boxed();
    let fx = Fixture::new();
    let calm = WindTable::default();
    let models = Models {
        wind: &calm,
        ..fx.models()
    };
    let a = super::seed::seed_params()
        .ascent(models, Scales::new(280_000.0), &OcpSettings::default())
        .unwrap();
    let mut reports = [None, None];
    for (i, w) in [&mut *ws, &mut *boxed].into_iter().enumerate() {
        load_seed(w, 50).unwrap();
        reports[i] = Some(w.solve(&a, &default_bvp_settings()).unwrap());
    }
    let r = reports[0].unwrap();
    assert!(r.converged(), "{r:?}");
    assert_eq!(reports[0], reports[1]);
    assert_eq!(ws.solution(), boxed.solution());
    assert_eq!(ws.controls[..=50], boxed.controls[..=50]);
}

/// The one node loader: bad input is an error, and loading onto another grid is loading then
/// resampling.
#[test]
fn load_checks_its_input_and_resamples_to_the_grid_asked() {
    use super::seed::{SEED_CONTROLS, SEED_INTERVALS, SEED_NODES};
    let mut ws = AscentWorkspace::<101>::new_boxed();
    assert!(matches!(
        ws.load(&SEED_NODES[..1], None, 1),
        Err(Error::Invalid { .. })
    ));
    assert!(matches!(
        ws.load(&SEED_NODES[..], None, 101),
        Err(Error::Capacity { needed: 101, .. })
    ));
    let few = [ControlSolution::default(); 3];
    assert!(matches!(
        ws.load(&SEED_NODES[..], Some(&few), 50),
        Err(Error::Invalid { .. })
    ));
    let mut small = AscentWorkspace::<51>::new_boxed();
    assert!(matches!(
        small.load(&SEED_NODES[..], None, 50),
        Err(Error::Capacity { needed: 100, .. })
    ));
    // With controls: they become the controls and the reference.
    let controls: [ControlSolution; SEED_INTERVALS + 1] =
        core::array::from_fn(|k| ControlSolution {
            alpha: SEED_CONTROLS[k][0],
            roll: SEED_CONTROLS[k][1],
            ..ControlSolution::default()
        });
    ws.load(&SEED_NODES[..], Some(&controls), SEED_INTERVALS)
        .unwrap();
    assert_eq!(ws.m, SEED_INTERVALS);
    assert_eq!(ws.controls[..=SEED_INTERVALS], controls[..]);
    assert_eq!(ws.reference[..=SEED_INTERVALS], controls[..]);
    for k in 0..=SEED_INTERVALS {
        assert_eq!(ws.nodes[k].as_slice(), &SEED_NODES[k][..]);
    }
    let mut direct = AscentWorkspace::<101>::new_boxed();
    direct.load(&SEED_NODES[..], Some(&controls), 50).unwrap();
    ws.resample(50, 0.0).unwrap();
    assert_eq!(direct.solution(), ws.solution());
    assert_eq!(direct.controls[..=50], ws.controls[..=50]);
    // Node vectors load as well as arrays.
    let nodes: Vec<Node> = direct.solution().to_vec();
    ws.load(&nodes, None, 50).unwrap();
    assert_eq!(ws.solution(), &nodes[..]);
}

/// The envelope comes from the models: GHAME's -3..21 deg and throttle 2; settings for another
/// envelope are rejected by the problem's own check.
#[test]
fn ocp_envelope_is_the_models() {
    struct Narrow(GhameAero);
    impl crate::vehicle::Aerodynamics for Narrow {
        fn reference_area_ft2(&self) -> f64 {
            self.0.reference_area_ft2()
        }
        fn alpha_range(&self) -> (f64, f64) {
            (-D, 10.0 * D)
        }
        fn coefficients(
            &self,
            mach: f64,
            alpha_rad: f64,
        ) -> Result<crate::vehicle::AeroSample, Error> {
            self.0.coefficients(mach, alpha_rad)
        }
    }
    let e = Envelope::ghame();
    assert_eq!((e.alpha_min, e.alpha_max), (-3.0 * D, 21.0 * D));
    assert_eq!(e.max_throttle, 2.0);
    let fx = Fixture::new();
    assert_eq!(
        OcpSettings::for_models(&fx.models()),
        OcpSettings::default()
    );
    let d = OcpSettings::default();
    assert_eq!(
        (d.alpha_min, d.alpha_max, d.throttle),
        (-3.0 * D, 21.0 * D, 2.0)
    );
    let narrow = Narrow(GhameAero::default());
    let models = Models {
        aero: &narrow,
        ..fx.models()
    };
    let env = Environment::new(280_000.0, true);
    let (x, _) = point(&env);
    let mut a = ascent(models, env, x);
    assert!(a.settings.validate().is_ok());
    assert!(matches!(
        a.validate(),
        Err(Error::OutOfRange {
            what: "alpha_min",
            ..
        })
    ));
    a.settings = OcpSettings::for_models(&models);
    assert_eq!((a.settings.alpha_min, a.settings.alpha_max), (-D, 10.0 * D));
    assert!(a.validate().is_ok());
    a.settings.throttle = 2.5;
    assert!(matches!(
        a.validate(),
        Err(Error::OutOfRange {
            what: "throttle",
            ..
        })
    ));
}

/// Every settings struct of the solve checks itself; a continuation with bad settings is an
/// error, not a run.
#[test]
fn solver_settings_validate() {
    assert!(ControlSearchSettings::default().validate().is_ok());
    assert!(ContinuationSettings::default().validate().is_ok());
    assert!(ColdStartSettings::default().validate().is_ok());
    let cs = ControlSearchSettings::default();
    for bad in [
        ControlSearchSettings {
            scan_points: 1,
            ..cs
        },
        ControlSearchSettings {
            alpha_tol: 0.0,
            ..cs
        },
        ControlSearchSettings {
            line_search_halvings: 0,
            ..cs
        },
        ControlSearchSettings {
            max_alpha_step: f64::NAN,
            ..cs
        },
        ControlSearchSettings {
            tie_tol: -1e-13,
            ..cs
        },
    ] {
        assert!(bad.validate().is_err(), "{bad:?}");
        let s = OcpSettings {
            search: bad,
            ..OcpSettings::default()
        };
        assert!(s.validate().is_err());
    }
    let c = ContinuationSettings::default();
    let bad_c = [
        ContinuationSettings { min_step: 0.0, ..c },
        ContinuationSettings {
            first_step: 2.0,
            ..c
        },
        ContinuationSettings {
            max_step: 1e-5,
            ..c
        },
        ContinuationSettings { max_steps: 0, ..c },
        ContinuationSettings {
            max_newton_iterations: 0,
            ..c
        },
    ];
    for bad in bad_c {
        assert!(bad.validate().is_err(), "{bad:?}");
    }
    let k = ColdStartSettings::default();
    for bad in [
        ColdStartSettings {
            seed_duration_s: -1.0,
            ..k
        },
        ColdStartSettings {
            refine_reached: 1.5,
            ..k
        },
        ColdStartSettings {
            seed_alpha: f64::INFINITY,
            ..k
        },
        ColdStartSettings {
            continuation: bad_c[0],
            ..k
        },
    ] {
        assert!(bad.validate().is_err(), "{bad:?}");
    }
    let mut ws = AscentWorkspace::<101>::new_boxed();
    load_seed(&mut ws, 50).unwrap();
    let r = ws.continuation(
        |_| Err(Error::Invalid { what: "not called" }),
        &bad_c[1],
        |_, _, _| {},
    );
    assert!(matches!(r, Err(Error::OutOfRange { .. })), "{r:?}");
}

/// The chain's stages keep their readable names (logs, JSON, error messages).
#[test]
fn cold_start_stages_have_their_names() {
    let names: Vec<&str> = ColdStartLink::ALL.iter().map(|l| l.name()).collect();
    assert_eq!(
        names,
        [
            "seed",
            "target",
            "regularization",
            "earth rotation",
            "initial state",
            "roll regularization",
            "alpha bounds"
        ]
    );
    assert_eq!(
        format!("{:>16}", ColdStartLink::EarthRotation),
        "  earth rotation"
    );
    assert_eq!(ColdStage::FromStoredSeed.name(), "from stored seed");
    assert_eq!(
        format!("{}", ColdStage::StagedFromStoredSeed),
        "staged from stored seed"
    );
    assert_eq!(ColdStage::Chain(ColdStartLink::Target).name(), "target");
    assert_eq!(ColdStage::FromAtlas(3).name(), "from atlas entry");
    assert_eq!(ContinuationStatus::StepTooSmall.name(), "step too small");
    let r = ColdStartReport {
        status: ColdStartStatus::Failed(
            ColdStartLink::Regularization,
            Some(ContinuationStatus::StepTooSmall),
        ),
        links_done: 2,
        reached: 0.5,
        steps: 3,
        newton_iterations: 40,
        last: crate::bvp::BvpReport::new(crate::bvp::BvpStatus::LineSearchStalled),
    };
    assert!(!r.converged());
    assert_eq!(r.failed_link(), Some(ColdStartLink::Regularization));
}

/// The change of mass unit of the atlas frame is exact (`atlas` module, `# Frame`): the stored
/// seed (280,000 lb units) rescaled to 250,000 lb units (m, Pr, Pv, nu times 280/250) solves
/// the same problem posed in those units (initial mass 280/250): its residual there is the
/// stored data's own in 280,000 lb units (within a factor 2, both ~3e-11).
#[test]
fn atlas_mass_unit_change_is_exact() {
    use super::atlas::{scale_mass_unit, AtlasMap, ATLAS_WEIGHT_LB};
    use super::seed::seed_params;
    let fx = Fixture::new();
    let calm = WindTable::default();
    let models = Models {
        wind: &calm,
        ..fx.models()
    };
    let scales = Scales::new(250_000.0);
    let mut goal = seed_params();
    let c = ATLAS_WEIGHT_LB / 250_000.0;
    goal.mass = c;
    let mut ws = AscentWorkspace::<101>::new_boxed();
    load_seed(&mut ws, 100).unwrap();
    scale_mass_unit(&mut ws, c);
    let a = goal
        .ascent(models, scales, &OcpSettings::for_models(&models))
        .unwrap();
    let r = ws.solve(&a, &default_bvp_settings()).unwrap();
    // The same seed in its own units: the stored data's own residual (~3e-11).
    load_seed(&mut ws, 100).unwrap();
    let a0 = seed_params()
        .ascent(
            models,
            Scales::new(ATLAS_WEIGHT_LB),
            &OcpSettings::for_models(&models),
        )
        .unwrap();
    let r0 = ws.solve(&a0, &default_bvp_settings()).unwrap();
    let (e, e0) = (r.residual_history[0], r0.residual_history[0]);
    assert!(
        r.converged() && e < 2.0 * e0 && e < 1e-10,
        "{e:e} vs {e0:e}: {r:?}"
    );
    // The map of a goal posed in 250,000 lb units: its mass in atlas units, no rotation at the
    // seed's longitude, no mirror heading north-east; a regularized goal is not mapped.
    let mut g = seed_params();
    let map = AtlasMap::of(&g, scales).unwrap();
    assert_eq!(map.apply(&g).mass, 250_000.0 / ATLAS_WEIGHT_LB);
    assert!(map.symmetry.is_identity());
    g.heading = core::f64::consts::PI - g.heading;
    assert!(AtlasMap::of(&g, scales).unwrap().symmetry.mirrored);
    g.eps_alpha = 1.0;
    assert!(AtlasMap::of(&g, scales).is_none());
}

/// The atlas's candidates come nearest first, the stored seed among them (`None`), and the
/// scaled distance is a metric on the coordinates (zero to itself, symmetric).
#[test]
fn atlas_candidates_are_sorted_by_distance() {
    use super::atlas::{atlas_distance, nearest_entries, ATLAS};
    use super::seed::seed_params;
    let s = seed_params();
    assert_eq!(atlas_distance(&s, &s), 0.0);
    let mut far = s;
    far.target.radius += 40_000.0 / R0_FT;
    assert!((atlas_distance(&s, &far) - 0.5).abs() < 1e-12);
    assert_eq!(atlas_distance(&s, &far), atlas_distance(&far, &s));
    let (c, n) = nearest_entries::<4>(ATLAS, &s);
    assert_eq!(c[0], (None, 0.0), "the seed itself is nearest");
    assert_eq!(n, (ATLAS.len() + 1).min(4));
    for w in c[..n].windows(2) {
        assert!(w[0].1 <= w[1].1, "{c:?}");
    }
}

/// The relaxed switch (`OcpSettings::mix_eps`): at a point where the part of Pv normal to Vr
/// points down and the bank limit is 90 deg, two local maxima of H nearly tie; the control is
/// then a mixture, and the mixing term of the right-hand side's Jacobian, (F2 - F1) dw/dy,
/// matches central differences of the map y -> control -> rhs less those of the two
/// candidates' own right-hand sides (which the pure path's test checks).
#[test]
fn relaxed_switch_jacobian_matches_central_differences() {
    use crate::dynamics::{air_velocity, wind_frame};
    let fx = Fixture::new();
    let env = Environment::new(280_000.0, true);
    let (x, p0) = point(&env);
    let mut a = ascent(fx.models(), env, x);
    a.settings.max_roll = 90.0 * D;
    a.settings.mix_eps = 1e-4;
    // Alpha on its upper bound for both candidates: no inner search whose tolerance the
    // differences below would see, so they isolate the weight's derivative.
    a.settings.alpha_max = 3.0 * D;
    let r = [x[0], x[1], x[2]];
    let v = [x[3], x[4], x[5]];
    let h_ft = (crate::ad::v3::norm(&r) - 1.0) * R0_FT;
    let vr = air_velocity(a.models.wind, &env, &r, &v, h_ft).unwrap();
    let (one_vr, e1, e2, _) = wind_frame(&r, &vr).unwrap();
    let mut found = None;
    // Pv's downward part sets the gap between the candidates (alpha on its lower bound
    // upright, pushing down, and alpha on its upper bound with the roll on an end of the limit):
    // the first that leaves a mixture well inside (0, 1/2].
    for c1 in (0..2000).map(|i| -0.05 + 1e-5 * f64::from(i)) {
        let mut p = p0;
        for i in 0..3 {
            p[3 + i] = 0.35 * one_vr[i] + c1 * e1[i] + 1e-4 * e2[i];
        }
        let sol = optimal_control(&a.models, &env, &a.settings, &x, &p, 0.0).unwrap();
        if sol.mix > 0.05 && sol.mix < 0.45 {
            found = Some((p, sol));
            break;
        }
    }
    let (p, sol) = found.expect("a point with a mixed control");
    assert!(sol.roll_bound != 0 || sol.alt_roll_bound != 0, "{sol:?}");
    assert!(sol.bound != 0 && sol.alt_bound != 0, "{sol:?}");
    let mut y = [0.0; NY];
    y[..7].copy_from_slice(&x);
    y[7..14].copy_from_slice(&p);
    y[I_TF] = 0.21;
    let sol_at = |y: &[f64; NY]| {
        let (x, p) = split(y);
        optimal_control(&a.models, &env, &a.settings, &x, &p, 0.0).unwrap()
    };
    let rhs = |y: &[f64; NY], u: &ControlSolution, jac: Option<&mut [[f64; NY]; NY]>| {
        let mut f = [0.0; NY];
        rhs_at(&a, y, u, &mut f, jac).unwrap();
        f
    };
    let (mut j, mut j1, mut j2) = ([[0.0; NY]; NY], [[0.0; NY]; NY], [[0.0; NY]; NY]);
    rhs(&y, &sol, Some(&mut j));
    rhs(&y, &sol.pure(), Some(&mut j1));
    rhs(&y, &sol.alt(), Some(&mut j2));
    let w = sol.mix;
    let mut worst: f64 = 0.0;
    let mut size: f64 = 0.0;
    for c in 0..=I_TF {
        // Small steps: the weight's logistic turns on the scale of mix_eps in H, and H moves
        // by ~1e3 per unit of position.
        let e = 1e-9 * y[c].abs().max(1e-2);
        let (mut yp, mut ym) = (y, y);
        yp[c] += e;
        ym[c] -= e;
        let (sp, sm) = (sol_at(&yp), sol_at(&ym));
        assert!(sp.mix > 0.0 && sm.mix > 0.0);
        let d = |f: fn(&ControlSolution) -> ControlSolution| {
            let (fp, fm) = (rhs(&yp, &f(&sp), None), rhs(&ym, &f(&sm), None));
            let out: [f64; NY] = core::array::from_fn(|r| (fp[r] - fm[r]) / (2.0 * e));
            out
        };
        let (dfull, d1, d2) = (d(|u| *u), d(|u| u.pure()), d(|u| u.alt()));
        for r in 0..14 {
            let term = j[r][c] - (1.0 - w) * j1[r][c] - w * j2[r][c];
            let fd = dfull[r] - (1.0 - w) * d1[r] - w * d2[r];
            worst = worst.max((term - fd).abs());
            size = size.max(term.abs());
        }
    }
    assert!(size > 1.0, "no mixing term to check: {size}");
    assert!(
        worst < 1e-5 * size,
        "mixing term vs central differences: {worst:e} of {size:e} (mix {w})"
    );
    // Without the smoothing the same point has the maximizer alone.
    a.settings.mix_eps = 0.0;
    let pure = optimal_control(&a.models, &env, &a.settings, &x, &p, 0.0).unwrap();
    assert_eq!(
        (pure.alpha, pure.roll, pure.mix),
        (sol.alpha, sol.roll, 0.0)
    );
}

/// The hot loops' AVX2 copies (`crate::cpu`) give the numbers of their baseline copies bit for
/// bit: Newton solves from the stored seed to a moved target with winds (block factorization and
/// substitution, the Jacobian's jets, the residual's duals, step halvings; global then local
/// control search)
/// and `point_derivs` at random points, run both ways. Where the CPU has no AVX2 both runs take
/// the baseline copies (printed).
#[test]
fn avx2_copies_are_bit_identical() {
    use super::seed::seed_params;
    std::println!("AVX2 copies in use: {}", crate::cpu::use_avx2());
    let mut fx = Fixture::new();
    let scales = Scales::new(280_000.0);
    let mut goal = seed_params();
    goal.speed += scales.speed(150.0);
    let run = |baseline: bool, fx: &Fixture| {
        crate::cpu::set_baseline_only(baseline);
        let models = fx.models();
        let mut ws = AscentWorkspace::<101>::new_boxed();
        let mut out = std::vec::Vec::new();
        for search in [ControlSearch::Global, ControlSearch::Local] {
            load_seed(&mut ws, 100).unwrap();
            let settings = OcpSettings {
                control_search: search,
                ..OcpSettings::for_models(&models)
            };
            let a = goal.ascent(models, scales, &settings).unwrap();
            // Converged or not (the winds' plan from the calm seed stalls under the global
            // search): every iterate, trial and report field must agree.
            let r = ws.solve(&a, &default_bvp_settings()).unwrap();
            out.push((r, ws.solution().to_vec(), ws.controls[..=100].to_vec()));
        }
        crate::cpu::set_baseline_only(false);
        out
    };
    let (base, avx) = (run(true, &fx), run(false, &fx));
    let its: std::vec::Vec<_> = base
        .iter()
        .map(|(r, _, _)| (r.iterations, r.halvings))
        .collect();
    std::println!("(iterations, halvings) of the two solves: {its:?}");
    assert!(its.iter().all(|&(i, _)| i > 1) && its.iter().any(|&(_, h)| h > 0));
    assert_eq!(base, avx);
    let mut uniform = lcg(0xA5A2);
    for case in 0..100 {
        let (env, x, p, settings) = random_point(&mut fx, &mut uniform, case);
        let mut a = ascent(fx.models(), env, x);
        a.settings = settings;
        let u = Control {
            alpha: uniform(-3.0, 21.0) * D,
            roll: uniform(-4.0, 4.0),
        };
        crate::cpu::set_baseline_only(true);
        let d0 = point_derivs(&a, &x, &p, &u).unwrap();
        crate::cpu::set_baseline_only(false);
        let d1 = point_derivs(&a, &x, &p, &u).unwrap();
        assert_eq!(format!("{d0:?}"), format!("{d1:?}"), "case {case}");
    }
}

/// A concave Newton step in alpha shorter than `newton_take` is the search's last, taken on
/// its quadratic model without a line search. Its error is of the order of the step squared:
/// from starts 1e-7 to 1e-5 rad off the optimum (the re-plans' regime; the guidance takes
/// `newton_take` = 1e-5 there), the search with `newton_take` = 1e-5 ends within 2e-9 rad of
/// the exact search's alpha (which line-searches every step above 1e-7), over random points
/// of the ascent with interior, concave maxima.
#[test]
fn short_newton_steps_on_the_model_land_on_the_optimum() {
    use super::control::local_control;
    let mut fx = Fixture::new();
    let mut uniform = lcg(0x7A1E);
    let (mut worst, mut worst_ratio, mut n) = (0.0_f64, 0.0_f64, 0);
    for case in 0..4000 {
        let (env, x, p, exact) = random_point(&mut fx, &mut uniform, case);
        let models = fx.models();
        let Ok(opt) = optimal_control(&models, &env, &exact, &x, &p, 0.0) else {
            continue;
        };
        if opt.bound != 0 || opt.roll_bound != 0 || !(opt.h_aa < 0.0) || opt.mix > 0.0 {
            continue;
        }
        let mut fast = exact;
        fast.search.newton_take = 1e-5;
        for d in [-1e-5, -3e-6, -1e-6, -1e-7, 1e-7, 1e-6, 3e-6, 1e-5] {
            let start = ControlSolution {
                alpha: opt.alpha + d,
                ..opt
            };
            let a = local_control(&models, &env, &exact, &x, &p, &start).unwrap();
            let b = local_control(&models, &env, &fast, &x, &p, &start).unwrap();
            if a.bound != 0 || b.bound != 0 {
                continue;
            }
            // Alpha and (where the roll is regularized, searched jointly) the roll.
            let e = (a.alpha - b.alpha).abs().max((a.roll - b.roll).abs());
            worst = worst.max(e);
            worst_ratio = worst_ratio.max(e / (d * d));
            n += 1;
        }
    }
    std::println!(
        "{n} searches: worst |alpha - exact| {worst:e} rad (roll too where searched), \
         at most {worst_ratio:e} x the start's offset squared"
    );
    assert!(n > 500, "only {n} interior searches");
    // 20 (1e-5)^2: the error model's constant (|H'''| / (2 |H''|), up to 18 here) with room.
    assert!(worst <= 2e-9, "{worst:e}");
}

/// Deferred correction (`correction.rs`) on the nominal problem (calm air): the corrected final
/// mass on M intervals is within a tenth of the midpoint solution's error of the Richardson
/// extrapolation `(4 m_4M - m_2M) / 3` of the midpoint solutions on 2M and 4M intervals; a
/// correction whose solve cannot converge (one Newton iteration allowed, the scaled retries
/// included) leaves the midpoint solution and its controls bit for bit.
#[test]
fn deferred_correction_reaches_the_extrapolated_mass_or_restores_the_midpoint_solution() {
    use super::seed::seed_params;
    use super::{load_seed, AscentWorkspace};
    let fx = Fixture::new();
    let calm = WindTable::default();
    let models = Models {
        wind: &calm,
        ..fx.models()
    };
    let scales = Scales::new(280_000.0);
    let a = seed_params()
        .ascent(models, scales, &OcpSettings::default())
        .unwrap();
    let m = 50;
    let mut ws = AscentWorkspace::<201>::new_boxed();
    let mass = |ws: &mut AscentWorkspace<201>, n: usize| {
        load_seed(ws, n).unwrap();
        let r = ws.solve(&a, &default_bvp_settings()).unwrap();
        assert!(r.converged(), "M = {n}: {r:?}");
        ws.nodes[n][6]
    };
    let (m2, m4) = (mass(&mut ws, 2 * m), mass(&mut ws, 4 * m));
    let reference = (4.0 * m4 - m2) / 3.0;
    let m1 = mass(&mut ws, m);
    let (y0, c0) = (ws.nodes, ws.controls);
    let stingy = crate::bvp::BvpSettings {
        max_iterations: 1,
        ..default_bvp_settings()
    };
    let r = ws.deferred_correction(&a, &stingy).unwrap();
    assert!(!r.converged() && r.iterations <= 2, "{r:?}");
    assert!(ws.nodes[..=m] == y0[..=m] && ws.controls[..=m] == c0[..=m]);
    let r = ws.deferred_correction(&a, &default_bvp_settings()).unwrap();
    assert!(r.converged() && r.iterations <= 5, "{r:?}");
    let corrected = ws.nodes[m][6];
    std::eprintln!(
        "M = {m}: midpoint {m1:.9}, corrected {corrected:.9}, reference {reference:.9} (M = {} and {})",
        2 * m,
        4 * m
    );
    assert!(
        (corrected - reference).abs() < 0.1 * (m1 - reference).abs(),
        "corrected {:e} vs midpoint {:e} off the reference",
        corrected - reference,
        m1 - reference
    );
}

/// The chord step's change under a boundary-only move (`linear_tf_change`: no residual sweep)
/// is the difference of the two chord steps (`linear_tf_step` of each, each a full sweep) on
/// the solved seed, for moves of the initial state and of the target; a move of a model (a
/// different engine object) takes the sweep and equals that difference exactly.
#[test]
fn boundary_only_chord_change_equals_the_difference_of_chord_steps() {
    use super::seed::seed_params;
    use super::{load_seed, AscentWorkspace};
    let fx = Fixture::new();
    let calm = WindTable::default();
    let models = Models {
        wind: &calm,
        ..fx.models()
    };
    let settings = OcpSettings::for_models(&models);
    let solved = seed_params()
        .ascent(models, Scales::new(280_000.0), &settings)
        .unwrap();
    let mut ws = AscentWorkspace::<101>::new_boxed();
    load_seed(&mut ws, 100).unwrap();
    assert!(ws
        .solve(&solved, &default_bvp_settings())
        .unwrap()
        .converged());
    ws.factor_linear_response(&solved).unwrap();
    let dtf0 = ws.linear_tf_step(&solved).unwrap();
    let e = 1e-6;
    let mut moves = std::vec::Vec::new();
    for i in [0, 3, 4, 6] {
        let mut a = solved;
        a.x0[i] += e;
        moves.push(a);
    }
    for c in 0..4 {
        let mut a = solved;
        match c {
            0 => a.target.radius += e,
            1 => a.target.speed += e,
            2 => a.target.inclination += e,
            _ => a.target.flight_path += e,
        }
        moves.push(a);
    }
    let mut worst = 0.0_f64;
    for a in &moves {
        let fast = ws.linear_tf_change(&solved, a, dtf0).unwrap();
        let swept = ws.linear_tf_step(a).unwrap() - dtf0;
        // The swept difference carries the cancellation of the solution's own residual
        // (~3e-11, against changes of ~1e-6): seen 3e-13 relative, asserted 1e-8.
        let rel = (fast - swept).abs() / swept.abs();
        assert!(swept.abs() > 1e-9 && rel < 1e-8, "{fast:e} vs {swept:e}");
        worst = worst.max(rel);
    }
    std::println!("boundary-only chord change vs swept difference: worst relative {worst:e}");
    let other = GhameEngine::default();
    let moved = Ascent {
        models: Models {
            engine: &other,
            ..models
        },
        ..solved
    };
    let fallback = ws.linear_tf_change(&solved, &moved, dtf0).unwrap();
    let swept = ws.linear_tf_step(&moved).unwrap() - dtf0;
    assert_eq!(fallback, swept);
}
