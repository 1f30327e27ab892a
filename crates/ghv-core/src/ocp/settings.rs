//! Settings of the optimal control problem: the vehicle's envelope (asked of the models), the
//! control bounds and regularization, and the control search's tolerances.

use crate::dynamics::Models;
use crate::vehicle::{Aerodynamics, Engine, GhameAero, GhameEngine};
use crate::Error;
use core::f64::consts::PI;

/// How the optimal control is found at each point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControlSearch {
    /// The global maximizer of H over the allowed range (deterministic scan plus refinement).
    Global,
    /// The local maximum reached by ascent from a reference control (the previous solution's):
    /// smooth along a continuation path even where another maximum overtakes it.
    Local,
}

/// The control envelope of a vehicle: the angle-of-attack range of its aerodynamic model and
/// the largest throttle of its engine (the OCP's bounds must lie inside it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Envelope {
    /// Smallest angle of attack (rad), [`Aerodynamics::alpha_range`].
    pub alpha_min: f64,
    /// Largest angle of attack (rad), [`Aerodynamics::alpha_range`].
    pub alpha_max: f64,
    /// Largest throttle phi_t, [`Engine::max_throttle`].
    pub max_throttle: f64,
}

impl Envelope {
    /// The envelope of an aerodynamic model and an engine.
    pub fn from_parts(aero: &dyn Aerodynamics, engine: &dyn Engine) -> Self {
        let (alpha_min, alpha_max) = aero.alpha_range();
        Self {
            alpha_min,
            alpha_max,
            max_throttle: engine.max_throttle(),
        }
    }

    /// The envelope of the models.
    pub fn of(models: &Models<'_>) -> Self {
        Self::from_parts(models.aero, models.engine)
    }

    /// The envelope of the crate's default vehicle, GHAME (fits and tables share it).
    pub fn ghame() -> Self {
        Self::from_parts(&GhameAero::default(), &GhameEngine::default())
    }
}

/// The switch smoothing ([`OcpSettings::mix_eps`]) of bank-limited solves that the limit's
/// continuation from the unconstrained optimum cannot reach (the Planner's fallback): at the
/// 55,000 ft start of Table 7.1 with |bank| <= 90 deg it leaves three midpoints relaxed, and the
/// final weight moves by 0.01 lb between 1e-4 and 5.6e-5.
pub const BANK_LIMIT_MIX_EPS: f64 = 1e-4;

/// The switch smoothing ([`OcpSettings::mix_eps`]) of a cold solve's first stage (the smoothed
/// models; the exact models' solve from there has the switches exact, and keeps this smoothing
/// only where that does not converge: an optimum with a relaxed arc). Where two maxima of H
/// tie along the path a continuation step with exact switches meets a jump of the residual; the
/// blend removes it (envelope draw 16: 1,360 -> 121 Newton iterations, the same optimum).
pub const COLD_MIX_EPS: f64 = 1e-4;

/// Settings of the optimal control problem (controls, regularization). The alpha bounds are the
/// path constraints, Eq. (6.6), of the solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OcpSettings {
    /// Lower bound of the angle of attack (rad), Eq. (4.84); the model's envelope by default.
    pub alpha_min: f64,
    /// Upper bound of the angle of attack (rad), Eq. (4.83); the model's envelope by default.
    pub alpha_max: f64,
    /// Throttle phi_t (the engine's largest by default: the optimum per Sec. 7.1.1).
    pub throttle: f64,
    /// Regularization weight eps of -(eps/2)(alpha - alpha_ref)^2 added to H (0: none).
    pub eps_alpha: f64,
    /// Reference angle of attack of the regularization (rad).
    pub alpha_ref: f64,
    /// Regularization weight of -(eps/2) wrap(roll - roll_ref)^2 added to H (0: none).
    pub eps_roll: f64,
    /// Reference roll of the regularization (rad).
    pub roll_ref: f64,
    /// Bank limit |roll| <= max_roll about the air-relative velocity (rad; pi: none).
    pub max_roll: f64,
    /// Smoothing of control switches (0: none, the global maximizer alone): where the two best
    /// local maxima of H at a midpoint (the two roll branches, or the two ends of the bank
    /// limit) are within a few `mix_eps` of each other, the right-hand side there is their
    /// convex combination with the weight 1 / (1 + exp((H1 - H2) / mix_eps)) of the second:
    /// the relaxed (chattering) control of a switch inside the interval, the maximizer of
    /// (1 - w) H1 + w H2 plus mix_eps times the entropy of w (nondimensional H units).
    pub mix_eps: f64,
    /// Free final time inside the Newton system (true) or a fixed final time (false).
    pub free_final_time: bool,
    /// Global or local control search.
    pub control_search: ControlSearch,
    /// Tolerances and caps of the control search.
    pub search: ControlSearchSettings,
    /// The vehicle's envelope the bounds and the throttle are checked against.
    pub envelope: Envelope,
}

impl Default for OcpSettings {
    /// The settings for the default vehicle (GHAME): [`OcpSettings::for_envelope`] of
    /// [`Envelope::ghame`].
    fn default() -> Self {
        Self::for_envelope(Envelope::ghame())
    }
}

impl OcpSettings {
    /// The default settings for the models: their whole alpha range, their largest throttle.
    pub fn for_models(models: &Models<'_>) -> Self {
        Self::for_envelope(Envelope::of(models))
    }

    /// The default settings for a vehicle envelope: its whole alpha range, its largest
    /// throttle, no regularization, free final time, global control search.
    pub fn for_envelope(envelope: Envelope) -> Self {
        let d = core::f64::consts::PI / 180.0;
        Self {
            alpha_min: envelope.alpha_min,
            alpha_max: envelope.alpha_max,
            throttle: envelope.max_throttle,
            eps_alpha: 0.0,
            alpha_ref: 4.0 * d,
            eps_roll: 0.0,
            roll_ref: 0.0,
            max_roll: PI,
            mix_eps: 0.0,
            free_final_time: true,
            control_search: ControlSearch::Global,
            search: ControlSearchSettings::default(),
            envelope,
        }
    }

    /// Checks the settings (the bounds and the throttle against [`OcpSettings::envelope`]).
    pub fn validate(&self) -> Result<(), Error> {
        let e = &self.envelope;
        let pi = core::f64::consts::PI;
        Error::in_range("envelope alpha_min", e.alpha_min, -pi, pi)?;
        Error::in_range("envelope alpha_max", e.alpha_max, e.alpha_min, pi)?;
        Error::in_range("envelope max_throttle", e.max_throttle, 0.0, 1e6)?;
        Error::in_range(
            "alpha_min",
            self.alpha_min,
            e.alpha_min - 1e-12,
            e.alpha_max,
        )?;
        Error::in_range(
            "alpha_max",
            self.alpha_max,
            self.alpha_min,
            e.alpha_max + 1e-12,
        )?;
        Error::in_range("throttle", self.throttle, 0.0, e.max_throttle)?;
        Error::in_range("eps_alpha", self.eps_alpha, 0.0, 1e6)?;
        Error::finite("alpha_ref", self.alpha_ref)?;
        Error::in_range("eps_roll", self.eps_roll, 0.0, 1e6)?;
        Error::finite("roll_ref", self.roll_ref)?;
        // A bank limit of 0 leaves no roll to choose between the branches: at least 1e-6 rad.
        Error::in_range("max_roll", self.max_roll, 1e-6, PI)?;
        Error::in_range("mix_eps", self.mix_eps, 0.0, 1.0)?;
        self.search.validate()
    }
}

/// Tolerances and caps of the control search (the scan, the 1-D refinement in alpha and the
/// monotone ascents of [`super::local_control`] and of the regularized roll). Angles in radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlSearchSettings {
    /// Points of the coarse alpha scan per roll branch.
    pub scan_points: usize,
    /// Cap on the refinement iterations of each search (Newton/bisection in alpha, and each
    /// monotone ascent).
    pub refine_iterations: usize,
    /// The Newton/bisection refinement of the optimal alpha ends when its step or its bracket
    /// is shorter than this.
    pub alpha_tol: f64,
    /// An ascent ends when its Newton step in alpha and in roll is below this: such a step
    /// cannot raise H beyond rounding.
    pub step_tol: f64,
    /// A concave Newton step below this in alpha and roll is taken without a line search, as
    /// the last one (quadratic convergence: H changes by less than its rounding).
    pub newton_take: f64,
    /// Alpha within this of a bound, with the slope pointing out, counts as on the bound.
    pub bound_tol: f64,
    /// An accepted line-search step below this in alpha and roll ends the ascent.
    pub small_step: f64,
    /// Length of the gradient step where H is not concave.
    pub gradient_step: f64,
    /// Largest alpha change of one ascent step.
    pub max_alpha_step: f64,
    /// Largest roll change of one ascent step.
    pub max_roll_step: f64,
    /// Cap on step halvings of each line search.
    pub line_search_halvings: usize,
    /// Relative difference of H below which the two roll branches tie (the one nearer the
    /// roll hint is taken: planar symmetry).
    pub tie_tol: f64,
}

impl Default for ControlSearchSettings {
    fn default() -> Self {
        Self {
            scan_points: 13,
            refine_iterations: 30,
            alpha_tol: 1e-12,
            step_tol: 1e-12,
            newton_take: 1e-7,
            bound_tol: 1e-12,
            small_step: 1e-13,
            gradient_step: 0.01,
            max_alpha_step: 2.0 * PI / 180.0,
            max_roll_step: 0.5,
            line_search_halvings: 20,
            tie_tol: 1e-13,
        }
    }
}

impl ControlSearchSettings {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), Error> {
        if self.scan_points < 2 || self.scan_points > 1000 {
            return Err(Error::Invalid {
                what: "control search scan_points must be 2..=1000",
            });
        }
        if self.refine_iterations > 1000 {
            return Err(Error::Invalid {
                what: "control search refine_iterations must be at most 1000",
            });
        }
        if self.line_search_halvings == 0 || self.line_search_halvings > 60 {
            return Err(Error::Invalid {
                what: "control search line_search_halvings must be 1..=60",
            });
        }
        let positive = |what: &'static str, x: f64, max: f64| -> Result<(), Error> {
            Error::finite(what, x)?;
            if x > 0.0 && x <= max {
                Ok(())
            } else {
                Err(Error::OutOfRange {
                    what,
                    value: x,
                    min: 0.0,
                    max,
                })
            }
        };
        positive("control search alpha_tol", self.alpha_tol, 1e-3)?;
        positive("control search step_tol", self.step_tol, 1e-3)?;
        positive("control search newton_take", self.newton_take, 0.1)?;
        positive("control search bound_tol", self.bound_tol, 1e-3)?;
        positive("control search small_step", self.small_step, 1e-3)?;
        positive("control search gradient_step", self.gradient_step, PI)?;
        positive("control search max_alpha_step", self.max_alpha_step, PI)?;
        positive("control search max_roll_step", self.max_roll_step, PI)?;
        positive("control search tie_tol", self.tie_tol, 1e-3)?;
        Ok(())
    }
}
