//! Vehicle models: the [`Aerodynamics`] and [`Engine`] traits and the GHAME vehicle (Chapter 5,
//! Appendix A).
//!
//! A model returns its outputs as second-order jets ([`Jet`]) in its own few inputs: the
//! aerodynamic coefficients in (Mach, alpha), the engine outputs in (density, relative speed,
//! Mach, alpha) at a given throttle. The optimal-control code composes them with
//! [`Jet::chain`] into partials in the state and control. Angles are in RADIANS at the traits
//! (the GHAME fits and tables use degrees inside; the partials are converted).
//!
//! Every model also has a plain-`f64` path ([`Aerodynamics::coefficient_values`],
//! [`Engine::values`]) for the truth propagator; for GHAME it runs the same code with `f64` in
//! place of the jets, so its numbers equal the jets' values bit for bit.

use crate::ad::{Jet, Scalar};
use crate::Error;

pub mod ghame;
pub mod ghame_data;

pub use ghame::{GhameAero, GhameEngine, ModelSource};

/// Aerodynamic coefficients with first and second partials in (Mach, alpha [rad]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AeroSample {
    /// Lift coefficient C_L, Eq. (5.3).
    pub cl: Jet<2>,
    /// Drag coefficient C_D, Eq. (5.4).
    pub cd: Jet<2>,
    /// Axial-force coefficient C_A (along -x_body), Eq. (5.5).
    pub ca: Jet<2>,
    /// Normal-force coefficient C_N, Eq. (5.6) as corrected (C_L cos + C_D sin).
    pub cn: Jet<2>,
}

/// Aerodynamic coefficients, values only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AeroValues {
    /// Lift coefficient C_L.
    pub cl: f64,
    /// Drag coefficient C_D.
    pub cd: f64,
    /// Axial-force coefficient C_A.
    pub ca: f64,
    /// Normal-force coefficient C_N.
    pub cn: f64,
}

impl AeroSample {
    /// The values without the partials.
    pub fn values(&self) -> AeroValues {
        AeroValues {
            cl: self.cl.v,
            cd: self.cd.v,
            ca: self.ca.v,
            cn: self.cn.v,
        }
    }
}

/// An aerodynamic model: force coefficients as functions of Mach and angle of attack.
pub trait Aerodynamics {
    /// Reference area S_ref (ft^2) of the coefficients.
    fn reference_area_ft2(&self) -> f64;

    /// The angle-of-attack envelope `(min, max)` in radians: the range the coefficients are
    /// defined on, and the widest bounds an optimal control problem may use.
    fn alpha_range(&self) -> (f64, f64);

    /// The Mach range `(min, max)` the coefficients are defined on (evaluations outside it are
    /// errors); unbounded by default.
    fn mach_range(&self) -> (f64, f64) {
        (0.0, f64::INFINITY)
    }

    /// Coefficients with first and second partials in (Mach, alpha [rad]), in that order.
    fn coefficients(&self, mach: f64, alpha_rad: f64) -> Result<AeroSample, Error>;

    /// [`Self::coefficients`] for callers that use first partials only: the same values and
    /// first partials, the second partials may be left zero (defaults to the full sample).
    fn coefficients_first_order(&self, mach: f64, alpha_rad: f64) -> Result<AeroSample, Error> {
        self.coefficients(mach, alpha_rad)
    }

    /// Coefficient values only (the fast path; defaults to the values of [`Self::coefficients`]).
    fn coefficient_values(&self, mach: f64, alpha_rad: f64) -> Result<AeroValues, Error> {
        self.coefficients(mach, alpha_rad).map(|s| s.values())
    }

    /// (C_A, C_N) with partials in alpha alone, at a fixed Mach: what the control search
    /// needs (defaults to the alpha sections of [`Self::coefficients`]; a model may compute
    /// them directly, with the same values and alpha partials).
    fn axial_normal_in_alpha(&self, mach: f64, alpha_rad: f64) -> Result<[Jet<1>; 2], Error> {
        let s = self.coefficients(mach, alpha_rad)?;
        Ok([s.ca.section(1), s.cn.section(1)])
    }
}

/// Index of density in the engine jets.
pub const ENGINE_DENSITY: usize = 0;
/// Index of the Earth-relative speed in the engine jets.
pub const ENGINE_SPEED: usize = 1;
/// Index of Mach in the engine jets.
pub const ENGINE_MACH: usize = 2;
/// Index of the angle of attack (rad) in the engine jets.
pub const ENGINE_ALPHA: usize = 3;

/// Engine output with first and second partials in (density [slug/ft^3], relative speed [ft/s],
/// Mach, alpha [rad]) at a given throttle, plus first partials in the throttle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineSample {
    /// Thrust (lbf) along the body x-axis, Eq. (5.10).
    pub thrust_lbf: Jet<4>,
    /// Specific impulse (s).
    pub isp_s: Jet<4>,
    /// Fuel mass flow (slug/s), mdot = T / (G0 Isp), Eq. (3.20).
    pub fuel_flow_slug_s: Jet<4>,
    /// dT/dphi_t (lbf per unit throttle).
    pub thrust_dthrottle: f64,
    /// dIsp/dphi_t (s per unit throttle).
    pub isp_dthrottle: f64,
    /// d(mdot)/dphi_t (slug/s per unit throttle).
    pub fuel_flow_dthrottle: f64,
}

/// Engine output, values only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineValues {
    /// Thrust (lbf).
    pub thrust_lbf: f64,
    /// Specific impulse (s).
    pub isp_s: f64,
    /// Fuel mass flow (slug/s).
    pub fuel_flow_slug_s: f64,
}

impl EngineSample {
    /// The values without the partials.
    pub fn values(&self) -> EngineValues {
        EngineValues {
            thrust_lbf: self.thrust_lbf.v,
            isp_s: self.isp_s.v,
            fuel_flow_slug_s: self.fuel_flow_slug_s.v,
        }
    }
}

/// An air-breathing engine model: thrust and fuel flow from the flight condition and throttle,
/// the general thrust law T = f(Isp, phi_t, alpha, Ma, x) of Eq. (3.23).
pub trait Engine {
    /// Largest throttle setting accepted (the smallest is 0).
    fn max_throttle(&self) -> f64;

    /// The Mach range `(min, max)` the engine model is defined on (evaluations outside it are
    /// errors); unbounded by default.
    fn mach_range(&self) -> (f64, f64) {
        (0.0, f64::INFINITY)
    }

    /// Thrust, Isp and fuel flow with partials in (density, relative speed, Mach, alpha [rad]),
    /// see [`EngineSample`]; `throttle` is a plain input in `[0, max_throttle]`.
    fn sample(
        &self,
        density_slug_ft3: f64,
        relative_speed_ft_s: f64,
        mach: f64,
        alpha_rad: f64,
        throttle: f64,
    ) -> Result<EngineSample, Error>;

    /// [`Self::sample`] for callers that use first partials only: the same values and first
    /// partials, the second partials may be left zero (defaults to the full sample).
    fn sample_first_order(
        &self,
        density_slug_ft3: f64,
        relative_speed_ft_s: f64,
        mach: f64,
        alpha_rad: f64,
        throttle: f64,
    ) -> Result<EngineSample, Error> {
        self.sample(
            density_slug_ft3,
            relative_speed_ft_s,
            mach,
            alpha_rad,
            throttle,
        )
    }

    /// Values only (the fast path; defaults to the values of [`Self::sample`]).
    fn values(
        &self,
        density_slug_ft3: f64,
        relative_speed_ft_s: f64,
        mach: f64,
        alpha_rad: f64,
        throttle: f64,
    ) -> Result<EngineValues, Error> {
        self.sample(
            density_slug_ft3,
            relative_speed_ft_s,
            mach,
            alpha_rad,
            throttle,
        )
        .map(|s| s.values())
    }

    /// (thrust, fuel flow) with partials in alpha alone, at a fixed flight condition and
    /// throttle: what the control search needs (defaults to the alpha sections of
    /// [`Self::sample`]; a model may compute them directly, with the same values and alpha
    /// partials).
    fn thrust_flow_in_alpha(
        &self,
        density_slug_ft3: f64,
        relative_speed_ft_s: f64,
        mach: f64,
        alpha_rad: f64,
        throttle: f64,
    ) -> Result<[Jet<1>; 2], Error> {
        let s = self.sample(
            density_slug_ft3,
            relative_speed_ft_s,
            mach,
            alpha_rad,
            throttle,
        )?;
        Ok([
            s.thrust_lbf.section(ENGINE_ALPHA),
            s.fuel_flow_slug_s.section(ENGINE_ALPHA),
        ])
    }
}

/// Axial and normal coefficients from lift and drag, Eq. (5.5) and Eq. (5.6):
/// `CA = -CL sin(alpha) + CD cos(alpha)`, `CN = CL cos(alpha) + CD sin(alpha)`.
/// (The text's Eq. (5.6) prints `CD cos + CD sin`; this is the corrected form.)
pub fn axial_normal(cl: f64, cd: f64, alpha_rad: f64) -> (f64, f64) {
    axial_normal_generic(cl, cd, alpha_rad)
}

/// [`axial_normal`] on jets (any number of variables).
pub fn axial_normal_jet<const N: usize>(
    cl: Jet<N>,
    cd: Jet<N>,
    alpha_rad: Jet<N>,
) -> (Jet<N>, Jet<N>) {
    axial_normal_generic(cl, cd, alpha_rad)
}

/// The models are written once over [`Scalar`] (`f64` for fast values, [`Jet`] for partials,
/// with identical values: every operation is the same IEEE operation in both; no `/` between
/// two scalars is used, only `recip`).
pub(crate) fn axial_normal_generic<S: Scalar>(cl: S, cd: S, alpha: S) -> (S, S) {
    let (s, c) = alpha.sin_cos();
    // Eq. (5.5) and Eq. (5.6) (corrected).
    (cd * c - cl * s, cl * c + cd * s)
}

#[cfg(test)]
mod tests;
