//! The models a plan is made with, or the truth flies (`no_std`: all plain data, the wind table
//! included), and the constant dispersion factors both apply the same way ([`ModelFactors`]).

use crate::config::{check, ConfigError, Problem};
use ghv_core::atmosphere::{Us76, US76_PLANNING_CORNER_M};
use ghv_core::dynamics::Models;
use ghv_core::vehicle::{GhameAero, GhameEngine};
use ghv_core::wind::{WindInterpolation, WindTable};

/// Owned models: US76 (with its dispersion factors), the GHAME fits and a wind table.
#[derive(Debug, Clone, Default)]
pub struct ModelSet {
    /// Atmosphere.
    pub atmosphere: Us76,
    /// Aerodynamics.
    pub aero: GhameAero,
    /// Engine.
    pub engine: GhameEngine,
    /// Winds.
    pub wind: WindTable,
}

impl ModelSet {
    /// Borrowed views for the core.
    pub fn models(&self) -> Models<'_> {
        Models {
            atmosphere: &self.atmosphere,
            aero: &self.aero,
            engine: &self.engine,
            wind: &self.wind,
        }
    }

    /// The same models smoothed for planning: the wind a natural cubic spline through its
    /// knots ([`WindInterpolation::Spline`]) and the atmosphere's layer corners rounded off
    /// ([`US76_PLANNING_CORNER_M`]). Both models' altitude derivatives, which the costate
    /// equations carry, then are continuous: with the kinks a warm re-plan whose grid interval
    /// straddles a wind knot or a layer boundary stalls at its residual jump.
    pub fn smoothed(mut self) -> Self {
        self.atmosphere.corner_smoothing_m = US76_PLANNING_CORNER_M;
        self.wind = self.wind.with_interpolation(WindInterpolation::Spline);
        self
    }

    /// The constant dispersion factors these models carry.
    pub fn factors(&self) -> ModelFactors {
        ModelFactors {
            density_factor: self.atmosphere.density_factor,
            thrust_factor: self.engine.thrust_factor,
            cl0_factor: self.aero.cl0_factor,
        }
    }

    /// The same models with the constant factors `f` in place of theirs (the density sinusoid
    /// and the wind kept): the one place a plan's `[model]` and the truth's `[truth]` factors
    /// reach the models. `keys` name the three factors in errors (`[density, thrust, cl0]`).
    pub fn with_factors(
        &self,
        f: &ModelFactors,
        keys: &[&'static str; 3],
    ) -> Result<ModelSet, ConfigError> {
        f.validate_as(keys)?;
        let model = |key, e| ConfigError {
            key,
            problem: Problem::Model(e),
        };
        let atmosphere = Us76 {
            density_factor: f.density_factor,
            ..self.atmosphere
        };
        atmosphere.validate().map_err(|e| model(keys[0], e))?;
        let engine = GhameEngine {
            thrust_factor: f.thrust_factor,
            ..self.engine
        };
        engine.validate().map_err(|e| model(keys[1], e))?;
        let aero = GhameAero {
            cl0_factor: f.cl0_factor,
            ..self.aero
        };
        aero.validate().map_err(|e| model(keys[2], e))?;
        Ok(ModelSet {
            atmosphere,
            aero,
            engine,
            wind: self.wind.clone(),
        })
    }
}

/// Constant dispersion factors on the models (Sec. 7.2.3): density (US76), thrust and fuel
/// flow at unchanged Isp (GHAME engine), CL0 (GHAME aerodynamics, Eq. (7.4)). 1 is nominal.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "std", serde(deny_unknown_fields, default))]
pub struct ModelFactors {
    /// Constant factor on density.
    pub density_factor: f64,
    /// Factor on thrust and fuel flow.
    pub thrust_factor: f64,
    /// Factor on CL0.
    pub cl0_factor: f64,
}

impl Default for ModelFactors {
    fn default() -> Self {
        Self {
            density_factor: 1.0,
            thrust_factor: 1.0,
            cl0_factor: 1.0,
        }
    }
}

/// Accepted range of the density and thrust factors.
pub const FACTOR_RANGE: (f64, f64) = (0.1, 10.0);
/// Accepted range of the CL0 factor (a sign change is allowed).
pub const CL0_FACTOR_RANGE: (f64, f64) = (-10.0, 10.0);

/// The `[model]` keys of the factors, in the order of [`ModelSet::with_factors`].
pub const MODEL_KEYS: [&str; 3] = [
    "model.density_factor",
    "model.thrust_factor",
    "model.cl0_factor",
];

impl ModelFactors {
    /// Checks the ranges, naming the `[model]` keys.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.validate_as(&MODEL_KEYS)
    }

    /// Checks the ranges, naming the factors `keys` (`[density, thrust, cl0]`).
    pub fn validate_as(&self, keys: &[&'static str; 3]) -> Result<(), ConfigError> {
        let (lo, hi) = FACTOR_RANGE;
        check(keys[0], self.density_factor, lo, hi)?;
        check(keys[1], self.thrust_factor, lo, hi)?;
        let (lo, hi) = CL0_FACTOR_RANGE;
        check(keys[2], self.cl0_factor, lo, hi)
    }
}
