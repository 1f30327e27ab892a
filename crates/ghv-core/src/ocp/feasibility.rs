//! Cheap necessary conditions of reachability, checked before a solve: a goal that fails one
//! cannot have a solution in the models, so the planner refuses it in milliseconds with the
//! condition and its margin instead of spending the continuation's budget on it.
//!
//! Each condition is a consequence of the equations of motion and the models' own limits
//! (asked of the models), never a tuned threshold:
//!
//! 1. **Target Mach** ([`Infeasibility::TargetMach`]): the final node is evaluated by the
//!    models, so its Mach number must lie in their range (`Aerodynamics::mach_range`,
//!    `Engine::mach_range`). With h = r x V, the Earth-relative speed at the target obeys
//!    `|V - w x r|^2 = V^2 - 2 w.h + |w x r|^2 >= V^2 - 2 w r V cos(gamma) cos(i)` (w.h =
//!    w |h| cos i by the definition of the inclination, Eq. (4.56)), a bound in the target alone;
//!    divided by the speed of sound at the target altitude it bounds the final Mach from below.
//! 2. **Thrust against drag** ([`Infeasibility::ThrustDrag`]): in the Earth-fixed frame the
//!    energy `E = Vr^2/2 - mu/r - |w x r|^2/2` changes only by the work of thrust and air
//!    forces (Coriolis does none): `dE/dt = (T cos(alpha) - q S (CA cos(alpha) + CN sin(alpha)))
//!    Vr / m` (the forces of Eq. (3.25) dotted with Vr), whatever the mass. So E rises only
//!    where some alpha within the bounds gives thrust above drag (scanned on the models at the
//!    OCP's throttle), and `E(t) <= max(E_0, max_h (V_T(h)^2/2 - mu/r(h)))`, V_T(h) the largest
//!    relative speed at which thrust beats drag at altitude h. At the target `E_f = V_f^2/2 -
//!    w r V_f cos(gamma_f) cos(i) - mu/r_f` exactly (the identity of 1). This is the
//!    air-breather's rocket-free energy bound: fuel buys energy only where the engine beats
//!    drag. It is weak for GHAME: its thrust/drag ratio is free of density and grows at low
//!    speed, so thrust beats drag at low speed up to the atmosphere's ceiling and the bound
//!    is at least that ceiling's potential; at full throttle thrust beats drag up to Mach 24,
//!    so the Mach condition is the stronger one. It bites for much weaker engines.
//!
//! The inclination geometry (an orbit through latitude phi has inclination >= |phi|) is checked
//! where the launch azimuth is computed, in the scenario's validation (`ghv-guidance`'s
//! `GuidanceConfig::validate`), before any model is built.
//!
//! No lift condition is among them: with a free roll, lift of either sign can be turned
//! upward, and the vehicle can trade speed for dynamic pressure by descending (the models are
//! defined down to the atmosphere's floor) and has no lower mass bound, so no alpha window of
//! nonzero lift is provably unable to lift it.
//!
//! The scans are on grids (speed, altitude, alpha); [`FeasibilitySettings::speed_margin`] keeps
//! the thrust-drag bound clear of the grid's resolution and of the finite-difference solution's
//! discretization error.

use crate::atmosphere::US76_MAX_ALTITUDE_FT;
use crate::dynamics::Models;
use crate::units::{speed_unit_ft_s, R0_FT};
use crate::Error;

use super::params::Params;

/// Which necessary condition a goal fails, with the numbers (interface units).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(tag = "condition", rename_all = "snake_case"))]
pub enum Infeasibility {
    /// The target's Mach number is beyond the models' range at the target altitude.
    TargetMach {
        /// Target inertial speed (ft/s).
        target_speed_ft_s: f64,
        /// Fastest target inertial speed whose Mach the models accept there (ft/s).
        max_speed_ft_s: f64,
        /// Smallest Mach number the target can have.
        mach: f64,
        /// Largest Mach number of the models.
        max_mach: f64,
    },
    /// The target needs more energy than the vehicle can gain: energy rises only where thrust
    /// beats drag, and there it is bounded.
    ThrustDrag {
        /// Target inertial speed (ft/s).
        target_speed_ft_s: f64,
        /// Fastest target inertial speed the energy bound allows (ft/s).
        max_speed_ft_s: f64,
        /// Largest relative speed at which thrust beats drag at some altitude and alpha within
        /// the bounds, margin included (ft/s; -inf: nowhere).
        limit_ft_s: f64,
    },
}

impl Infeasibility {
    /// Short name of the condition (the JSON's `condition`).
    pub const fn name(&self) -> &'static str {
        match self {
            Infeasibility::TargetMach { .. } => "target_mach",
            Infeasibility::ThrustDrag { .. } => "thrust_drag",
        }
    }

    /// How far the target is beyond the condition's bound (ft/s of target speed).
    pub fn excess_ft_s(&self) -> f64 {
        match *self {
            Infeasibility::TargetMach {
                target_speed_ft_s,
                max_speed_ft_s,
                ..
            }
            | Infeasibility::ThrustDrag {
                target_speed_ft_s,
                max_speed_ft_s,
                ..
            } => target_speed_ft_s - max_speed_ft_s,
        }
    }
}

impl core::fmt::Display for Infeasibility {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            Infeasibility::TargetMach {
                target_speed_ft_s,
                max_speed_ft_s,
                mach,
                max_mach,
            } => write!(
                f,
                "target speed {target_speed_ft_s:.0} ft/s is {:.0} ft/s beyond what the models allow at the target: Mach at least {mach:.3} there, above the models' Mach {max_mach} (fastest allowed {max_speed_ft_s:.0} ft/s)",
                target_speed_ft_s - max_speed_ft_s
            ),
            Infeasibility::ThrustDrag {
                target_speed_ft_s,
                max_speed_ft_s,
                limit_ft_s,
            } => write!(
                f,
                "target speed {target_speed_ft_s:.0} ft/s is {:.0} ft/s beyond the energy bound: thrust beats drag only below {limit_ft_s:.0} ft/s relative speed (alpha within the bounds, any altitude), so the fastest reachable is {max_speed_ft_s:.0} ft/s",
                target_speed_ft_s - max_speed_ft_s
            ),
        }
    }
}

/// Resolution and margin of the scans of [`check_reachable`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeasibilitySettings {
    /// Step of the relative-speed scan of the thrust-drag condition (ft/s).
    pub speed_step_ft_s: f64,
    /// Points of the alpha scan over the OCP's bounds.
    pub alpha_points: usize,
    /// Points of the altitude scan (from the atmosphere's floor to above its ceiling).
    pub altitude_points: usize,
    /// Relative margin on the thrust-drag limit speed (covers the grids and the
    /// finite-difference solution's O(h^2) departure from the continuous energy balance).
    pub speed_margin: f64,
}

impl Default for FeasibilitySettings {
    fn default() -> Self {
        Self {
            speed_step_ft_s: 100.0,
            alpha_points: 25,
            altitude_points: 60,
            speed_margin: 0.02,
        }
    }
}

impl FeasibilitySettings {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), Error> {
        Error::in_range(
            "feasibility speed_step_ft_s",
            self.speed_step_ft_s,
            1.0,
            5_000.0,
        )?;
        Error::in_range("feasibility speed_margin", self.speed_margin, 0.0, 1.0)?;
        for (what, n) in [
            ("feasibility alpha_points", self.alpha_points),
            ("feasibility altitude_points", self.altitude_points),
        ] {
            if !(2..=1000).contains(&n) {
                return Err(Error::OutOfRange {
                    what,
                    value: n as f64,
                    min: 2.0,
                    max: 1000.0,
                });
            }
        }
        Ok(())
    }
}

/// What [`check_reachable`] computed (interface units), whatever the verdict.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reachability {
    /// The first condition the goal fails (`None`: every condition holds).
    pub verdict: Option<Infeasibility>,
    /// Lower bound of the target's Mach number.
    pub target_mach_min: f64,
    /// Lower bound of the target's Earth-relative speed (ft/s).
    pub target_relative_speed_min_ft_s: f64,
    /// Largest relative speed at which thrust beats drag at some altitude and alpha within the
    /// bounds, margin included (ft/s; -inf: nowhere); NaN when not checked (a wind in the
    /// models: its work is not bounded by this argument).
    pub thrust_drag_limit_ft_s: f64,
}

/// The intersection of the aerodynamic and engine Mach ranges.
fn mach_range(models: &Models<'_>) -> (f64, f64) {
    let (a0, a1) = models.aero.mach_range();
    let (e0, e1) = models.engine.mach_range();
    (a0.max(e0), a1.min(e1))
}

/// Altitude `i` of `n` of the scan (ft): quadratic spacing from the US76 floor to 10 % above
/// its ceiling (dense where the vehicle flies, coarse where only the ceiling matters).
fn scan_altitude(i: usize, n: usize) -> f64 {
    let lo = -16_000.0;
    let hi = 1.1 * US76_MAX_ALTITUDE_FT;
    let u = i as f64 / (n - 1) as f64;
    lo + (hi - lo) * u * u
}

/// Checks the necessary conditions of the module doc for the goal `goal` with the models and
/// the OCP's throttle `throttle` (its alpha bounds are the goal's). A model error on the goal
/// itself (e.g. the target altitude outside the atmosphere) is an `Err`.
///
/// # Cost
/// At most `altitude_points * (speed range / speed_step) * alpha_points` model evaluations
/// (each altitude's speed scan stops at the first speed with thrust above drag): for GHAME at
/// full throttle about 1,500 (well under a millisecond); for an engine that beats drag nowhere
/// about 400,000 (tens of milliseconds).
pub fn check_reachable(
    models: &Models<'_>,
    throttle: f64,
    goal: &Params,
    settings: &FeasibilitySettings,
) -> Result<Reachability, Error> {
    settings.validate()?;
    let vu = speed_unit_ft_s();
    let t = &goal.target;
    let w = goal.omega; // nondimensional: time unit sqrt(R0/G0)
    let (m_lo, m_hi) = mach_range(models);

    // 1. The target's Mach number (see the module doc for the bound).
    let (cg, ci) = (libm::cos(t.flight_path), libm::cos(t.inclination));
    let wrv = w * t.radius * t.speed * cg * ci; // w . h at the target
    let vr2_min = (t.speed * t.speed - 2.0 * wrv).max(0.0);
    let vr_min_ft = libm::sqrt(vr2_min) * vu;
    let hf_ft = (t.radius - 1.0) * R0_FT;
    let atm_f = models.atmosphere.sample(hf_ft)?;
    let wind_f = models.wind.sample(hf_ft)?;
    let wind_speed = |s: &crate::wind::WindSample| libm::hypot(s.east_ft_s, s.north_ft_s);
    // The air-relative speed is at least the Earth-relative one less the wind speed.
    let va_min_ft = (vr_min_ft - wind_speed(&wind_f)).max(0.0);
    let target_mach_min = va_min_ft / atm_f.speed_of_sound;
    // The target inertial speed at which the relative speed bound equals `vr_ft` (ft/s): the
    // root of V^2 - 2 (w r cg ci) V = vr^2.
    let k = w * t.radius * cg * ci * vu;
    let inertial_for = |vr_ft: f64| k + libm::sqrt(k * k + vr_ft * vr_ft);
    let target_speed_ft_s = t.speed * vu;
    let mut out = Reachability {
        verdict: None,
        target_mach_min,
        target_relative_speed_min_ft_s: vr_min_ft,
        thrust_drag_limit_ft_s: f64::NAN,
    };
    if target_mach_min > m_hi {
        let max_va = m_hi * atm_f.speed_of_sound;
        out.verdict = Some(Infeasibility::TargetMach {
            target_speed_ft_s,
            max_speed_ft_s: inertial_for(max_va + wind_speed(&wind_f)),
            mach: target_mach_min,
            max_mach: m_hi,
        });
        return Ok(out);
    }

    // 2. Thrust against drag. The energy argument holds without wind only.
    let n_h = settings.altitude_points;
    let mut windy = false;
    let mut ceiling = f64::INFINITY;
    for i in 0..n_h {
        let h = scan_altitude(i, n_h);
        match models.atmosphere.sample(h) {
            Ok(_) => {}
            Err(_) if h > 0.0 => {
                ceiling = ceiling.min(h);
                continue;
            }
            Err(_) => continue,
        }
        if let Ok(ws) = models.wind.sample(h) {
            windy |= wind_speed(&ws) > 0.0;
        }
    }
    if windy || !m_hi.is_finite() {
        return Ok(out);
    }
    let (al0, al1) = (goal.alpha_min, goal.alpha_max);
    let sref = models.aero.reference_area_ft2();
    // Largest (thrust cos(alpha) - drag) / (q S) over the alphas at relative speed `vr`
    // (ft/s) and altitude `h` (ft); -inf where the models do not accept the point.
    let excess = |vr: f64, h: f64| -> f64 {
        let mut best = f64::NEG_INFINITY;
        let Ok(s) = models.atmosphere.sample(h) else {
            return best;
        };
        let mach = vr / s.speed_of_sound;
        if !(mach >= m_lo && mach <= m_hi && s.density > 0.0) {
            return best;
        }
        let q = 0.5 * s.density * vr * vr;
        for j in 0..settings.alpha_points {
            let a = al0 + (al1 - al0) * j as f64 / (settings.alpha_points - 1) as f64;
            let (Ok(c), Ok(e)) = (
                models.aero.coefficient_values(mach, a),
                models.engine.values(s.density, vr, mach, a, throttle),
            ) else {
                continue;
            };
            let (sa, ca) = (libm::sin(a), libm::cos(a));
            best = best.max(e.thrust_lbf * ca / (q * sref) - (c.ca * ca + c.cn * sa));
        }
        best
    };
    // Per altitude, down from the largest speed the models accept there to the first with
    // thrust above drag: V_T(h). E rises only at such states, so E <= max(E_0, max_h E_T(h))
    // with E_T(h) = V_T(h)^2/2 - 1/r(h) (the grid point above, the margin, the next altitude
    // up: an upper bound between grid points).
    let step = settings.speed_step_ft_s;
    let grow = 1.0 + settings.speed_margin;
    let mut limit = f64::NEG_INFINITY;
    let mut e_thrust = f64::NEG_INFINITY;
    for i in 0..n_h {
        let h = scan_altitude(i, n_h);
        if h >= ceiling {
            break;
        }
        let Ok(s) = models.atmosphere.sample(h) else {
            continue;
        };
        let top = m_hi * s.speed_of_sound;
        let n_v = libm::ceil(top / step) as usize;
        for k in 0..n_v {
            let vr = top - k as f64 * step;
            if excess(vr, h) > 0.0 {
                let v = ((vr + step) * grow).min(top * grow);
                limit = limit.max(v);
                let h_up = scan_altitude((i + 1).min(n_h - 1), n_h).min(ceiling);
                let vn = v / vu;
                e_thrust = e_thrust.max(0.5 * vn * vn - 1.0 / (1.0 + h_up / R0_FT));
                break;
            }
        }
    }
    out.thrust_drag_limit_ft_s = limit;
    // Energies per unit mass, nondimensional (mu = 1, speeds in sqrt(R0 G0)).
    let x0 = goal.initial_state()?;
    let r0 = libm::sqrt(x0[0] * x0[0] + x0[1] * x0[1] + x0[2] * x0[2]);
    let h0z = x0[0] * x0[4] - x0[1] * x0[3]; // (r x V)_z, the polar axis
    let v0sq = x0[3] * x0[3] + x0[4] * x0[4] + x0[5] * x0[5];
    let e0 = 0.5 * v0sq - w * h0z - 1.0 / r0;
    let e_max = e0.max(e_thrust);
    let ef = 0.5 * t.speed * t.speed - wrv - 1.0 / t.radius;
    if ef > e_max {
        // The fastest target speed with E_f = e_max: V^2/2 - k' V = e_max + 1/r_f.
        let kn = w * t.radius * cg * ci;
        let vmax = kn + libm::sqrt((kn * kn + 2.0 * (e_max + 1.0 / t.radius)).max(0.0));
        out.verdict = Some(Infeasibility::ThrustDrag {
            target_speed_ft_s,
            max_speed_ft_s: vmax * vu,
            limit_ft_s: limit,
        });
    }
    Ok(out)
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;
    use crate::atmosphere::Us76;
    use crate::units::{Scales, FT_PER_M, OMEGA_E_RAD_S};
    use crate::vehicle::{GhameAero, GhameEngine};
    use crate::wind::{NoWind, Wind, WindSample};

    fn check_with(p: &Params, engine: &GhameEngine, wind: &dyn Wind) -> Reachability {
        let (atm, aero) = (Us76::default(), GhameAero::default());
        let models = Models {
            atmosphere: &atm,
            aero: &aero,
            engine,
            wind,
        };
        check_reachable(&models, 2.0, p, &FeasibilitySettings::default()).unwrap()
    }

    fn check(p: &Params) -> Reachability {
        check_with(p, &GhameEngine::default(), &NoWind)
    }

    /// The nominal goal (Table 7.1) with another target speed and altitude.
    fn goal(altitude_ft: f64, speed_ft_s: f64) -> Params {
        let mut p = super::super::seed::seed_params();
        p.target.radius = 1.0 + altitude_ft / R0_FT;
        p.target.speed = Scales::new(280_000.0).speed(speed_ft_s);
        p
    }

    /// US76 speed of sound (ft/s) at a geometric altitude in the 32-47 km layer, in closed form
    /// (the 1976 standard's layer: T = 228.65 K + 2.8 K/km above 32 km geopotential).
    fn us76_sound_32_47km(altitude_ft: f64) -> f64 {
        let z = altitude_ft / FT_PER_M;
        let h = 6_356_766.0 * z / (6_356_766.0 + z);
        let t = 228.65 + 2.8e-3 * (h - 32_000.0);
        let r = 8.31432 / 0.028_964_4;
        (1.4 * r * t).sqrt() * FT_PER_M
    }

    /// 26,000 ft/s at 130,000 ft: the final node's Mach number is beyond GHAME's Mach 24 for
    /// any final latitude, so the goal is refused; the bound is the closed form of the module
    /// doc with the standard's speed of sound.
    #[test]
    fn target_beyond_the_mach_range_is_refused() {
        let r = check(&goal(130_000.0, 26_000.0));
        let rf = R0_FT + 130_000.0;
        let w = OMEGA_E_RAD_S;
        let ci = (51.6f64).to_radians().cos();
        let vr = (26_000.0f64.powi(2) - 2.0 * w * rf * 26_000.0 * ci).sqrt();
        let mach = vr / us76_sound_32_47km(130_000.0);
        assert!(
            (r.target_relative_speed_min_ft_s - vr).abs() < 1e-6 * vr,
            "{r:?} vs {vr}"
        );
        assert!(
            (r.target_mach_min - mach).abs() < 1e-4,
            "{r:?} vs Mach {mach}"
        );
        let Some(Infeasibility::TargetMach {
            target_speed_ft_s,
            max_speed_ft_s,
            mach: m,
            max_mach,
        }) = r.verdict
        else {
            panic!("not refused: {r:?}");
        };
        assert_eq!(max_mach, 24.0);
        assert!(m > 24.09 && m < 24.11, "{m}");
        assert!((target_speed_ft_s - 26_000.0).abs() < 1e-6);
        // The fastest allowed target speed has Mach 24 exactly at the bound.
        let k = w * rf * ci;
        let vr_max = ((max_speed_ft_s - k).powi(2) - k * k).sqrt();
        assert!((vr_max / us76_sound_32_47km(130_000.0) - 24.0).abs() < 1e-4);
        assert!(max_speed_ft_s > 25_850.0 && max_speed_ft_s < 25_950.0);
        let text = r.verdict.unwrap().to_string();
        assert!(text.contains("Mach at least 24.10"), "{text}");
    }

    /// The conditions are necessary, not sufficient: goals the solver reaches pass, and so do
    /// fast targets the models can still evaluate (the engine beats drag up to Mach 24 at full
    /// throttle: the thrust-drag limit is the top of the models' speed range).
    #[test]
    fn reachable_goals_pass() {
        for (h, v) in [
            (130_000.0, 14_000.0),
            (200_000.0, 16_000.0),
            (120_000.0, 17_000.0),
            (150_000.0, 25_000.0),
            (130_000.0, 25_000.0),
        ] {
            let r = check(&goal(h, v));
            assert_eq!(r.verdict, None, "{h} ft, {v} ft/s: {r:?}");
            assert!(r.thrust_drag_limit_ft_s > 26_000.0, "{r:?}");
        }
    }

    /// A weak engine (a fifth of GHAME's thrust and fuel flow) beats drag only below ~8,200
    /// ft/s: a target needing more energy than any state where it beats drag (the highest of
    /// them: low speed near the atmosphere's ceiling, where GHAME's density-free thrust/drag
    /// ratio still exceeds 1) is refused; the nominal target is not provably out of reach and
    /// passes; at full thrust the engine beats drag up to the models' top speed.
    #[test]
    fn weak_engine_limits_the_energy() {
        let weak = GhameEngine {
            thrust_factor: 0.2,
            ..GhameEngine::default()
        };
        let r = check_with(&goal(130_000.0, 20_000.0), &weak, &NoWind);
        let lim = r.thrust_drag_limit_ft_s;
        assert!(lim > 7_000.0 && lim < 10_000.0, "{r:?}");
        let Some(why @ Infeasibility::ThrustDrag { max_speed_ft_s, .. }) = r.verdict else {
            panic!("not refused: {r:?}");
        };
        assert!(
            why.excess_ft_s() > 0.0 && max_speed_ft_s < 20_000.0,
            "{why:?}"
        );
        assert!(why.to_string().contains("energy bound"), "{why}");
        // Just below the energy bound the goal passes.
        let ok = check_with(&goal(130_000.0, max_speed_ft_s - 50.0), &weak, &NoWind);
        assert_eq!(ok.verdict, None, "{ok:?}");
        assert_eq!(
            check_with(&goal(130_000.0, 14_000.0), &weak, &NoWind).verdict,
            None
        );
        // Full thrust beats drag up to Mach 24 (and to the models' top speed).
        assert!(check(&goal(130_000.0, 14_000.0)).thrust_drag_limit_ft_s > 24.0 * 1_000.0);
    }

    /// A wind does work the energy argument does not bound: the thrust-drag condition is not
    /// applied (NaN limit); the Mach condition still is, with the wind speed allowed for.
    #[test]
    fn wind_turns_the_energy_condition_off() {
        struct Steady;
        impl Wind for Steady {
            fn sample(&self, _h: f64) -> Result<WindSample, Error> {
                Ok(WindSample {
                    east_ft_s: 100.0,
                    north_ft_s: 0.0,
                    ..WindSample::default()
                })
            }
        }
        let weak = GhameEngine {
            thrust_factor: 0.2,
            ..GhameEngine::default()
        };
        let r = check_with(&goal(130_000.0, 20_000.0), &weak, &Steady);
        assert!(
            r.thrust_drag_limit_ft_s.is_nan() && r.verdict.is_none(),
            "{r:?}"
        );
        let calm = check(&goal(130_000.0, 26_000.0)).target_mach_min;
        let r = check_with(&goal(130_000.0, 26_000.0), &GhameEngine::default(), &Steady);
        assert!(r.target_mach_min < calm, "{r:?}");
    }
}
