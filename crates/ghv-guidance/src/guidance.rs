//! The onboard guidance step (Sec. 7.2), `no_std` and allocation-free after construction: the two
//! calls flight software makes.
//!
//! - [`Guidance::replan`], the slow loop: takes the navigation state and, when a re-plan is due
//!   (every `1 / rate_hz` s of navigation time; the call may be made at any rate and returns at
//!   once when nothing is due), re-plans the rest of the ascent warm from the plan being flown
//!   moved to the measured state, within the cycle's Newton budget.
//!   - Warm start: the last good plan resampled onto the remaining time window
//!     ([`AscentWorkspace::resample`] by the time elapsed since it started), the initial state
//!     replaced by the measured one (mass nondimensional by the initial mass m0: m0 and the
//!     scales stay fixed for the whole flight), chord-Newton solves with the local control
//!     search from the previous plan's controls.
//!   - Free final time until `freeze_tf_s` to go (by the last plan), then the final time is
//!     held. In the last `open_loop_last_s` no re-plan: the tail law flies the last plan.
//!   - A failed re-plan (budget spent, Newton not converged, a model error, an invalid plan)
//!     never reaches the vehicle: the plans are double-buffered, the new one is written into the
//!     idle buffer and swapped in only when it is valid.
//! - [`Guidance::command`], the fast loop (every control step, no solve): the attitude and the
//!   throttle at the current state. After a converged re-plan its first attitude is held until
//!   the next cycle; otherwise (open-loop tail, a failed re-plan) the tail law ([`TailMode`])
//!   flies the last plan; the q-bar throttle law ([`crate::throttle`]) gives phi_t and eta on the
//!   guidance's own (planning) models.
//! - A navigation state that is not finite, not physical or jumps ([`NavFault`]) is refused by
//!   both calls: the plan is kept, and `command` still returns a valid command from it.
//!
//! Time comes from the caller (navigation time); nothing here reads a clock.

use core::fmt;
use core::mem::MaybeUninit;
use core::ptr::addr_of_mut;

use crate::config::{GuidanceConfig, TailMode, CAP};
use crate::flight_plan::{Attitude, FlightPlan, SpeedReference};
use crate::models::ModelSet;
use crate::throttle::{ThrottleCommand, ThrottleLaw};
use ghv_core::ad::v3;
use ghv_core::bvp::{BvpSettings, BvpStatus};
use ghv_core::dynamics::{state_derivative, Control, Environment, Models};
use ghv_core::frames;
use ghv_core::ocp::control::clamp_roll;
use ghv_core::ocp::{
    default_bvp_settings, solve_cold, warm_bvp_settings, Ascent, AscentWorkspace, ColdProblem,
    ColdStartSettings, ContinuationSettings, ControlSearch, ControlSolution, OcpSettings, Params,
    Target, BANK_LIMIT_MIX_EPS, I_TF, NY,
};
use ghv_core::units::{Scales, DEG, R0_FT};
use ghv_core::Error;

/// `roll` within the bank limit `max_roll` (the nearest allowed roll, `clamp_roll`); as it is
/// without a limit (pi), unwrapped.
fn bank_limited(roll: f64, max_roll: f64) -> f64 {
    if max_roll < core::f64::consts::PI {
        clamp_roll(roll, max_roll).0
    } else {
        roll
    }
}

/// Newton iteration cap of a re-plan's main attempt.
pub const MAX_NEWTON_ITERATIONS: usize = 15;

/// Cap on continuation steps of the last-resort attempt.
pub const CONTINUATION_STEPS: usize = 12;

/// Newton iteration cap of the other attempts (see [`Guidance::replan`]).
pub const RETRY_NEWTON_ITERATIONS: usize = 10;

/// Switch smoothing ([`OcpSettings::mix_eps`]) of a re-plan's retry: where the warm start has
/// left one branch of the optimal roll (or alpha) for the other at some midpoint, the retry's
/// global search meets a control switch inside an interval and Newton stalls between the two
/// branches; the relaxed switch makes the residual smooth there. Campaign runs 432, 724 and 757
/// of `examples/campaign_2000.toml` (thrust x1.16-1.19, density x1.08-1.09) failed 43-58
/// consecutive re-plans without it and no more than one with it (1e-4 was too sharp: 34 on run
/// 432).
pub const RETRY_MIX_EPS: f64 = 1e-3;

/// A line-search stall at or below this `max |E|` (nondimensional) is accepted as converged.
pub const ACCEPT_RESIDUAL: f64 = 1e-7;

/// Real-time iterations: the one Newton step's plan is flown when its `max |E|` is at most
/// this (nondimensional)... A safeguard against a step that lands far from the solution, not a
/// convergence test: the next cycle's step goes on from the flown plan (on the 13 closed-loop
/// cases 1e-3 against 1e-5 flies every cycle but the constrained 16,000 ft/s case's few on one
/// step, final weights within 0.2 lb; README, real-time cycle).
pub const RTI_ACCEPT_RESIDUAL: f64 = 1e-3;
/// ...and at most this fraction of the moved plan's `max |E|` (the step contracts).
pub const RTI_CONTRACTION: f64 = 0.5;

/// The re-plans' control search takes a concave Newton step in alpha shorter than this on its
/// quadratic model, without a line search and without evaluating H again
/// (`ControlSearchSettings::newton_take`, 1e-7 by default, where H changes by less than its
/// rounding). A re-plan's search starts from the last plan's control, within this of the
/// optimum at most midpoints; the step's error is of the order of its square (test
/// `short_newton_steps_on_the_model_land_on_the_optimum`: at most 2e-9 rad from starts 1e-5
/// off). Measured: 8.7 % fewer instructions per re-plan (nominal windy loop), the 13 closed-loop
/// cases of the README within 0.05 lb.
pub const REPLAN_NEWTON_TAKE: f64 = 1e-5;

/// Step halvings of the real-time step on the last cycle's factorization. One: a stale step
/// whose full length raises `||E||^2` often contracts at half length (over the 13 closed-loop
/// cases of the README it turns 6-17 of the CL0 and density x1.1 runs' refused stale steps into
/// flown ones); more halvings change nothing there, and a step that needs them is better taken
/// with a fresh Jacobian.
pub const RTI_STALE_HALVINGS: usize = 1;

/// The kept factorization is refreshed (the cycle's step takes a fresh Jacobian at once) when
/// the last flown step contracted `max |E|` by less than this: a stale Jacobian's contraction
/// degrades by a few hundredths a cycle, so the refresh comes before the monitor would refuse
/// a stale step (a refused step costs the cycle both steps).
pub const RTI_REFRESH_CONTRACTION: f64 = 0.25;

/// Natural frequency of the tail tracker (rad/s).
pub const TRACK_OMEGA_RAD_S: f64 = 0.4;
/// Damping ratio of the tail tracker.
pub const TRACK_ZETA: f64 = 0.9;
/// Largest tail-tracker alpha correction (deg).
pub const TRACK_MAX_DALPHA_DEG: f64 = 3.0;

/// Time to go (s) below which the tail tracker flies terminal targeting alone...
pub const TRACK_TERMINAL_S: f64 = 6.0;
/// ...blended in linearly from this time to go (s).
pub const TRACK_TERMINAL_BLEND_S: f64 = 10.0;
/// Largest alpha correction (deg) of the terminal targeting (blended from [`TRACK_MAX_DALPHA_DEG`]).
pub const TRACK_TERMINAL_MAX_DALPHA_DEG: f64 = 8.0;
/// Floor (s) of the terminal targeting's time to go: its gains stay bounded at the end.
pub const TRACK_TERMINAL_MIN_S: f64 = 1.0;

/// Largest tail roll correction steering the orbit plane (deg): large, since a plan's roll in
/// its last seconds can be far from what the plane needs once the vehicle is off its timing.
pub const TRACK_MAX_DROLL_DEG: f64 = 60.0;
/// Gain of the plane steering on the inclination error over the time to go in the terminal
/// phase (1 before it, blended as the alpha law is): above 1, so the error is gone before the
/// end (it decays as t_go^gain) when the vehicle turns slower than the guidance's models say.
pub const PLANE_TERMINAL_GAIN: f64 = 2.0;
/// Newton steps on the roll of the plane steering.
pub const PLANE_NEWTON_STEPS: usize = 2;
/// Shortest time constant of the tail's plane steering (s): the inclination error is taken out
/// over the time to go, but never faster than this.
pub const TRACK_PLANE_MIN_S: f64 = 2.0;

/// Shortest time (s) between the two navigation states of the measured speed rate.
pub const SPEED_RATE_MIN_DT_S: f64 = 1e-3;
/// Time constant (s) of the low-pass on the measured-over-modelled speed rate.
pub const RATE_RATIO_TAU_S: f64 = 1.0;
/// Range a single measured-over-modelled speed rate is clipped to (a glitch cannot run away).
pub const RATE_RATIO_RANGE: (f64, f64) = (0.5, 2.0);

/// A position this far (ft) from the last good one moved along its velocity is a jump.
pub const NAV_JUMP_FT: f64 = 3_000.0;
/// A velocity change this large (ft/s) beyond [`NAV_MAX_ACCEL_FT_S2`] is a jump.
pub const NAV_JUMP_FT_S: f64 = 300.0;
/// Largest acceleration (ft/s^2, 20 g) the jump test allows between two navigation states.
pub const NAV_MAX_ACCEL_FT_S2: f64 = 20.0 * 32.174;
/// Navigation altitudes outside [0, this] ft are not physical.
pub const NAV_MAX_ALTITUDE_FT: f64 = 1.0e6;
/// Navigation speeds above this (ft/s) are not physical.
pub const NAV_MAX_SPEED_FT_S: f64 = 100_000.0;
/// Navigation times outside [0, this] s are refused.
pub const NAV_MAX_TIME_S: f64 = 1.0e6;
/// A navigation weight more than this (lb) above the last good one is refused: the vehicle only
/// burns propellant, and the margin covers an initial weight off the plan's.
pub const NAV_WEIGHT_RISE_LB: f64 = 5_000.0;
/// Navigation weights above this multiple of the plan's initial weight are not physical.
pub const NAV_MAX_WEIGHT_FACTOR: f64 = 1.5;

/// The navigation state guidance is given: ECI position and velocity (x toward the Greenwich
/// meridian at time zero, z along the north polar axis; `ghv_core::frames`), weight, time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NavState {
    /// Navigation time (s) since the start of the ascent.
    pub t_s: f64,
    /// ECI position (ft).
    pub r_eci_ft: [f64; 3],
    /// ECI (inertial) velocity (ft/s).
    pub v_eci_ft_s: [f64; 3],
    /// Weight (lb).
    pub weight_lb: f64,
}

/// One command (interface units): attitude about the air-relative velocity and throttle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// Angle of attack (deg).
    pub alpha_deg: f64,
    /// Bank (roll about the air-relative velocity, deg).
    pub bank_deg: f64,
    /// Engine throttle phi_t in [0, 2].
    pub throttle: f64,
    /// Thrust fraction eta (1: full thrust).
    pub eta: f64,
}

impl Command {
    /// The attitude in radians.
    pub fn attitude(&self) -> Attitude {
        Attitude {
            alpha: self.alpha_deg / DEG,
            roll: self.bank_deg / DEG,
        }
    }
}

/// Why a navigation state was refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NavFault {
    /// A NaN or infinity in the state or time.
    NonFinite,
    /// Weight not positive, above [`NAV_MAX_WEIGHT_FACTOR`] times the plan's initial weight, or
    /// more than [`NAV_WEIGHT_RISE_LB`] above the last good one.
    Mass,
    /// Altitude, speed or time outside the physical range.
    Envelope,
    /// Time earlier than the last good state's.
    TimeBackwards,
    /// Position or velocity jumped from the last good state.
    Jump,
    /// The guidance's models reject the state (outside their envelope).
    Model(Error),
}

impl NavFault {
    /// A readable name.
    pub fn name(&self) -> &'static str {
        match self {
            NavFault::NonFinite => "navigation state not finite",
            NavFault::Mass => "navigation weight not physical",
            NavFault::Envelope => "navigation state outside the envelope",
            NavFault::TimeBackwards => "navigation time went backwards",
            NavFault::Jump => "navigation state jumped",
            NavFault::Model(_) => "navigation state outside the models",
        }
    }
}

/// Which re-plan attempt converged (see [`Guidance::replan`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Attempt {
    /// The main attempt.
    Main = 1,
    /// The retry: global control search with relaxed switches (and free final time in the
    /// held phase).
    Retry = 2,
    /// The continuation of the initial state from the predicted to the measured state.
    Continuation = 3,
}

/// What a guidance cycle did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CycleOutcome {
    /// No re-plan due at this time.
    NotDue,
    /// In the open-loop tail (the last `open_loop_last_s`): no re-plan, the tail law flies.
    OpenLoopTail,
    /// A new plan, from this attempt.
    Converged(Attempt),
    /// The cycle's Newton budget was spent before any attempt converged.
    BudgetSpent,
    /// The last attempt's Newton solve ended with this status.
    Bvp(BvpStatus),
    /// A model or input error in the solve.
    Model(Error),
    /// The solve converged to an unusable plan (final time not positive, a non-finite control).
    InvalidPlan(Error),
    /// The navigation state was refused.
    Nav(NavFault),
}

impl CycleOutcome {
    /// A new plan is being flown.
    pub fn converged(&self) -> bool {
        matches!(self, CycleOutcome::Converged(_))
    }

    /// A re-plan was attempted (converged or failed).
    pub fn replanned(&self) -> bool {
        !matches!(
            self,
            CycleOutcome::NotDue | CycleOutcome::OpenLoopTail | CycleOutcome::Nav(_)
        )
    }

    /// The attempt that converged (0 when none).
    pub fn attempt(&self) -> usize {
        match self {
            CycleOutcome::Converged(a) => *a as usize,
            _ => 0,
        }
    }

    /// The stable numeric code of the C ABI (`ghv_outcome`).
    pub fn code(&self) -> i32 {
        match self {
            CycleOutcome::NotDue => 0,
            CycleOutcome::Converged(Attempt::Main) => 1,
            CycleOutcome::Converged(Attempt::Retry) => 2,
            CycleOutcome::Converged(Attempt::Continuation) => 3,
            CycleOutcome::OpenLoopTail => 4,
            CycleOutcome::BudgetSpent => 5,
            CycleOutcome::Bvp(_) => 6,
            CycleOutcome::Model(_) => 7,
            CycleOutcome::InvalidPlan(_) => 8,
            CycleOutcome::Nav(_) => 9,
        }
    }

    /// A readable name (telemetry, JSON).
    pub fn name(&self) -> &'static str {
        match self {
            CycleOutcome::NotDue => "not due",
            CycleOutcome::OpenLoopTail => "open-loop tail",
            CycleOutcome::Converged(_) => "converged",
            CycleOutcome::BudgetSpent => "cycle iteration budget spent",
            CycleOutcome::Bvp(BvpStatus::Converged) => "Converged",
            CycleOutcome::Bvp(BvpStatus::MaxIterations) => "MaxIterations",
            CycleOutcome::Bvp(BvpStatus::LineSearchStalled) => "LineSearchStalled",
            CycleOutcome::Bvp(BvpStatus::Stalled) => "Stalled",
            CycleOutcome::Bvp(BvpStatus::SingularJacobian) => "SingularJacobian",
            CycleOutcome::Bvp(BvpStatus::NonFinite) => "NonFinite",
            CycleOutcome::Model(_) => "model error",
            CycleOutcome::InvalidPlan(_) => "invalid plan",
            CycleOutcome::Nav(f) => f.name(),
        }
    }
}

impl fmt::Display for CycleOutcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CycleOutcome::Model(e) => write!(f, "model error: {e}"),
            CycleOutcome::InvalidPlan(e) => write!(f, "invalid plan: {e}"),
            CycleOutcome::Nav(NavFault::Model(e)) => write!(f, "{}: {e}", self.name()),
            _ => f.write_str(self.name()),
        }
    }
}

#[cfg(feature = "std")]
impl serde::Serialize for CycleOutcome {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// What one [`Guidance::replan`] call did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleInfo {
    /// Navigation time of the call (s).
    pub time_s: f64,
    /// The outcome.
    pub outcome: CycleOutcome,
    /// Newton iterations over all attempts.
    pub iterations: usize,
    /// `max |E|` of the accepted (or the last failed) solve (infinite when none ran).
    pub residual: f64,
    /// The re-plan had a free final time (true) or held it (false).
    pub free_final_time: bool,
    /// The flown plan is the real-time step on the last cycle's factorization (no Jacobian was
    /// evaluated or factored this cycle).
    pub stale_step: bool,
    /// Absolute final time of the plan flown after the call (s).
    pub plan_end_s: f64,
    /// Final weight that plan predicts (lb).
    pub plan_final_weight_lb: f64,
}

/// Why guidance could not be constructed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InitError {
    /// An invalid setting.
    Config(crate::config::ConfigError),
    /// A model or input error while planning.
    Model(Error),
    /// The nominal plan did not converge (the last Newton status and the iterations spent).
    NotConverged {
        /// Newton status of the last solve.
        status: BvpStatus,
        /// Newton iterations over all solves.
        iterations: usize,
    },
}

impl fmt::Display for InitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InitError::Config(e) => write!(f, "invalid configuration: {e}"),
            InitError::Model(e) => write!(f, "nominal plan: {e}"),
            InitError::NotConverged { status, iterations } => write!(
                f,
                "nominal plan: not converged ({status:?} after {iterations} Newton iterations)"
            ),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for InitError {}

/// What the fast loop flies.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    /// A new plan: hold its first command until the next cycle.
    Hold(Attitude),
    /// The tail law on the last good plan.
    Tail,
}

/// The tail tracker: the angle-of-attack correction that makes the altitude error to the plan
/// (at the same inertial speed) a damped second-order response,
/// `d(alpha) = [w^2 (h_ref - h) + 2 zeta w V (sin gamma_ref - sin gamma)] / (d a_up / d alpha)`,
/// with the radial acceleration's alpha derivative from the guidance's (planning) models at the
/// current state (central difference, +-0.5 deg), capped at [`TRACK_MAX_DALPHA_DEG`].
///
/// In the last seconds the plan's speed schedule stops telling the time left (a vehicle
/// faster than planned, as under a thrust dispersion, reaches the final speed seconds early, before
/// the plan's pull-up is done): with the time to go `t_go` (the caller's, [`time_to_go`]) below
/// [`TRACK_TERMINAL_BLEND_S`], the law blends into terminal targeting of the target's own
/// altitude and climb rate, the minimum-effort double-integrator command
/// `h_dd = 6 ZEM / t_go^2 - 2 ZEV / t_go` (ZEM = h* - h - h_dot t_go, ZEV = V* sin gamma* - h_dot,
/// `t_go` floored at [`TRACK_TERMINAL_MIN_S`]), fully from [`TRACK_TERMINAL_S`] on, the radial
/// acceleration `h_dd = r.a / r + (V^2 - h_dot^2) / r` under the plan's attitude taken off.
pub fn track_correction(
    models: &Models<'_>,
    env: &Environment,
    x: &[f64; 7],
    rf: &SpeedReference,
    phi: f64,
    target: &Target,
    t_go: f64,
) -> Result<f64, Error> {
    let r = [x[0], x[1], x[2]];
    let v = [x[3], x[4], x[5]];
    let rn = v3::norm(&r);
    let vn = v3::norm(&v);
    let gamma = frames::flight_path_angle(&r, &v);
    let d = 0.5 / DEG;
    let (lo_env, hi_env) = models.aero.alpha_range();
    let a0 = rf.attitude.alpha.clamp(lo_env + d, hi_env - d);
    let acc = |alpha: f64| -> Result<[f64; 7], Error> {
        let u = Control {
            alpha,
            roll: rf.attitude.roll,
        };
        Ok(state_derivative(models, env, x, &u, phi)?.0)
    };
    let (fp, fm, f0) = (acc(a0 + d)?, acc(a0 - d)?, acc(rf.attitude.alpha)?);
    let mut a_alpha = 0.0;
    let mut a_up = 0.0;
    for i in 0..3 {
        a_alpha += r[i] / rn * (fp[3 + i] - fm[3 + i]) / (2.0 * d);
        a_up += r[i] / rn * f0[3 + i];
    }
    if a_alpha.is_nan() || a_alpha <= 1e-9 {
        return Ok(0.0);
    }
    // Nondimensional frequency: w [1/s] times the time unit.
    let w = TRACK_OMEGA_RAD_S / env.scales.time(1.0);
    let track = w * w * (rf.height - (rn - 1.0))
        + 2.0 * TRACK_ZETA * w * vn * (libm::sin(rf.gamma) - libm::sin(gamma));
    let t_go = t_go.max(env.scales.time(TRACK_TERMINAL_MIN_S));
    let blend = terminal_blend(&env.scales, t_go);
    let hdd = if blend > 0.0 {
        let h_dot = vn * libm::sin(gamma);
        let zem = (target.radius - rn) - h_dot * t_go;
        let zev = target.speed * libm::sin(target.flight_path) - h_dot;
        let terminal = 6.0 * zem / (t_go * t_go) - 2.0 * zev / t_go;
        // The radial acceleration under the plan's attitude: gravity, lift and the centripetal
        // term of the curved path.
        let h_dd = a_up + (vn * vn - h_dot * h_dot) / rn;
        (1.0 - blend) * track + blend * (terminal - h_dd)
    } else {
        track
    };
    let cap = (TRACK_MAX_DALPHA_DEG
        + blend * (TRACK_TERMINAL_MAX_DALPHA_DEG - TRACK_MAX_DALPHA_DEG))
        / DEG;
    Ok((hdd / a_alpha).clamp(-cap, cap))
}

/// Weight of the tail's terminal phase at time to go `t_go` (nondimensional): 0 before
/// [`TRACK_TERMINAL_BLEND_S`], linear to 1 at [`TRACK_TERMINAL_S`].
fn terminal_blend(s: &Scales, t_go: f64) -> f64 {
    let (t_full, t_blend) = (s.time(TRACK_TERMINAL_S), s.time(TRACK_TERMINAL_BLEND_S));
    ((t_blend - t_go) / (t_blend - t_full)).clamp(0.0, 1.0)
}

/// Time to go to the target speed at speed rate `v_dot`, `(V* - V) / v_dot` (nondimensional;
/// 0 when the vehicle is not accelerating: the laws then use their floors).
pub fn time_to_go(target_speed: f64, v: f64, v_dot: f64) -> f64 {
    if v_dot > 0.0 {
        ((target_speed - v) / v_dot).max(0.0)
    } else {
        0.0
    }
}

/// The tail's plane steering: the roll correction that takes the inclination error out over the
/// time left, solving `di/dt(roll_ref + d(roll)) = -k (i - i*) / T` with
/// `T = max(t_go, TRACK_PLANE_MIN_S)`, the caller's time to go `t_go` ([`time_to_go`]: it
/// adapts when the flight is shorter or longer than the plan), the gain `k` 1, rising to
/// [`PLANE_TERMINAL_GAIN`] over the terminal blend, and the inclination rate `di/dt = -d(cos i)/dt / sin i`, `cos i = h_z / |h|`, `dh/dt = r x a`
/// from the guidance's (planning) models at the current state (roll central difference,
/// +-0.5 deg; [`PLANE_NEWTON_STEPS`] Newton steps on the roll); capped at
/// [`TRACK_MAX_DROLL_DEG`]. Zero near an equatorial or polar-retrograde
/// plane (sin i ~ 0), where the inclination rate is not defined.
pub fn plane_correction(
    models: &Models<'_>,
    env: &Environment,
    x: &[f64; 7],
    attitude: &Attitude,
    phi: f64,
    target: &Target,
    t_go: f64,
) -> Result<f64, Error> {
    let r = [x[0], x[1], x[2]];
    let v = [x[3], x[4], x[5]];
    let h = v3::cross(&r, &v);
    let hn = v3::norm(&h);
    let vn = v3::norm(&v);
    if !(hn > 0.0 && vn > 0.0) {
        return Ok(0.0);
    }
    let cos_i = (h[2] / hn).clamp(-1.0, 1.0);
    let sin_i = libm::sqrt(1.0 - cos_i * cos_i);
    if sin_i < 1e-3 {
        return Ok(0.0);
    }
    let inc = libm::acos(cos_i);
    // di/dt at roll `roll`.
    let rates = |roll: f64| -> Result<f64, Error> {
        let u = Control {
            alpha: attitude.alpha,
            roll,
        };
        let dx = state_derivative(models, env, x, &u, phi)?.0;
        let a = [dx[3], dx[4], dx[5]];
        let dh = v3::cross(&r, &a);
        let dcos = dh[2] / hn - h[2] * v3::dot(&h, &dh) / (hn * hn * hn);
        Ok(-dcos / sin_i)
    };
    let d = 0.5 / DEG;
    let cap = TRACK_MAX_DROLL_DEG / DEG;
    let t_min = env.scales.time(TRACK_PLANE_MIN_S);
    let i0 = rates(attitude.roll)?;
    let to_go = t_go.max(t_min);
    // The target itself, not the plan's inclination at this speed: off the plan's timing its
    // last seconds' roll (often large, where the cost no longer cares) would turn the plane on.
    let gain = 1.0 + (PLANE_TERMINAL_GAIN - 1.0) * terminal_blend(&env.scales, to_go);
    let want = -gain * (inc - target.inclination) / to_go;
    // Newton on the roll (the rate goes as sin(roll)): PLANE_NEWTON_STEPS steps, capped.
    let mut droll = 0.0;
    let mut rate = i0;
    for k in 0..PLANE_NEWTON_STEPS {
        let roll = attitude.roll + droll;
        if k > 0 {
            rate = rates(roll)?;
        }
        let (ip, im) = (rates(roll + d)?, rates(roll - d)?);
        let i_roll = (ip - im) / (2.0 * d);
        if !(i_roll.is_finite() && i_roll.abs() > 1e-12) {
            break;
        }
        let next = (droll + (want - rate) / i_roll).clamp(-cap, cap);
        if next.is_nan() {
            break;
        }
        droll = next;
    }
    Ok(droll)
}

/// The onboard guidance: the workspace, two plan buffers, the planning models and the cycle
/// state. About [`Guidance::MEMORY_BYTES`] bytes; build it in caller memory or a `static` with
/// [`Guidance::init_in`] (or `Guidance::new_boxed` with std), never on the stack.
pub struct Guidance {
    ws: AscentWorkspace<CAP>,
    plans: [FlightPlan; 2],
    active: usize,
    models: ModelSet,
    env: Environment,
    target: Target,
    /// OCP settings of re-plans (local control search).
    settings: OcpSettings,
    cfg: GuidanceConfig,
    /// Grid of the re-plans (the nominal plan's).
    m: usize,
    law: ThrottleLaw,
    mode: Mode,
    tail: TailMode,
    next_cycle: u64,
    last_nav: NavState,
    /// A navigation state has been accepted (`last_nav` is a measurement, not the plan's
    /// initial state).
    nav_seen: bool,
    last_cmd: Command,
    last_phi: f64,
    /// Inertial speed rate (ft/s^2) between the last two accepted navigation states and their
    /// time step, not yet taken into `rate_ratio` (NaN: none).
    measured_rate: (f64, f64),
    /// Measured over modelled speed rate, low-passed ([`RATE_RATIO_TAU_S`]): how much faster
    /// the vehicle gains speed than the guidance's models say (thrust and drag off). 1 at first.
    rate_ratio: f64,
    /// Newton budget of a cycle: `cfg.max_cycle_iterations` unless cut ([`Guidance::set_cycle_budget`]).
    cycle_budget: usize,
    /// The workspace holds the factorization of a main attempt's Jacobian (free final time or
    /// not) from the last cycle: what the next real-time step may reuse. `None`: none usable.
    factored: Option<bool>,
    /// `max |E|` after over before the last flown real-time step: how well the kept
    /// factorization still contracts ([`RTI_REFRESH_CONTRACTION`]).
    last_contraction: f64,
}

/// A re-plan: (iterations, attempt, residual, stale step) or (failure, iterations, residual).
/// A re-plan that flies the step on the last cycle's factorization says so in the flag.
type ReplanResult = Result<(usize, Attempt, f64, bool), (CycleOutcome, usize, f64)>;

impl Guidance {
    /// Size of the guidance state (bytes): the memory [`Guidance::init_in`] needs.
    pub const MEMORY_BYTES: usize = core::mem::size_of::<Self>();

    /// Builds the guidance in `slot` (caller memory or a `static`) and plans the nominal ascent:
    /// cold (as `ghv solve` does, from the stored seed) when `nominal` is `None`, else from
    /// those converged nodes (a nominal solution of the same configuration and models). One
    /// warm Newton solve with the global control search then fills the controls. Nothing is
    /// allocated; the only large writes go into `slot`.
    pub fn init_in<'a>(
        slot: &'a mut MaybeUninit<Self>,
        cfg: &GuidanceConfig,
        models: ModelSet,
        nominal: Option<&[[f64; NY]]>,
    ) -> Result<&'a mut Self, InitError> {
        let (params, scales) = cfg.params().map_err(InitError::Config)?;
        let x0 = params.initial_state().map_err(InitError::Model)?;
        let env = Environment {
            scales,
            omega: params.omega,
        };
        // The bank limit as `ghv solve` applies it (a bank-limited plan may be relaxed:
        // `Planner::solve`), none at 180 deg.
        let max_roll = if cfg.max_bank_deg >= 180.0 {
            core::f64::consts::PI
        } else {
            cfg.max_bank_deg / DEG
        };
        let limited = max_roll < core::f64::consts::PI;
        let settings = OcpSettings {
            alpha_min: params.alpha_min,
            alpha_max: params.alpha_max,
            control_search: ControlSearch::Local,
            max_roll,
            mix_eps: if limited { BANK_LIMIT_MIX_EPS } else { 0.0 },
            ..OcpSettings::for_models(&models.models())
        };
        let law = ThrottleLaw {
            qbar_max_psf: (cfg.qbar_max_psf != f64::INFINITY).then_some(cfg.qbar_max_psf),
            lookahead_s: cfg.qbar_lookahead_s,
            eta_min: cfg.throttle_min,
        };
        let max_throttle = models.models().engine.max_throttle();
        let p = slot.as_mut_ptr();
        // SAFETY: `p` is valid for writes of one `Self` (it comes from `slot`). The workspace
        // is built in place by its own `init_in`; the plans are zero-filled (plain f64/usize/i8
        // data, all-zero is an empty plan); every other field is written before `slot` is read
        // as a `Self`.
        let g = unsafe {
            AscentWorkspace::<CAP>::init_in(&mut *(addr_of_mut!((*p).ws) as *mut MaybeUninit<_>));
            core::ptr::write_bytes(addr_of_mut!((*p).plans), 0, 1);
            addr_of_mut!((*p).active).write(0);
            addr_of_mut!((*p).models).write(models);
            addr_of_mut!((*p).env).write(env);
            addr_of_mut!((*p).target).write(params.target);
            addr_of_mut!((*p).settings).write(settings);
            addr_of_mut!((*p).cfg).write(*cfg);
            addr_of_mut!((*p).m).write(0);
            addr_of_mut!((*p).law).write(law);
            addr_of_mut!((*p).mode).write(Mode::Tail);
            addr_of_mut!((*p).tail).write(cfg.tail);
            addr_of_mut!((*p).next_cycle).write(0);
            addr_of_mut!((*p).last_nav).write(NavState::default());
            addr_of_mut!((*p).nav_seen).write(false);
            addr_of_mut!((*p).last_cmd).write(Command::default());
            addr_of_mut!((*p).last_phi).write(ThrottleCommand::full(max_throttle).phi);
            addr_of_mut!((*p).measured_rate).write((f64::NAN, 0.0));
            addr_of_mut!((*p).rate_ratio).write(1.0);
            addr_of_mut!((*p).cycle_budget).write(cfg.max_cycle_iterations);
            addr_of_mut!((*p).factored).write(None);
            addr_of_mut!((*p).last_contraction).write(0.0);
            &mut *p
        };
        g.plan_nominal(&params, x0, nominal)?;
        Ok(g)
    }

    /// A boxed guidance ([`Guidance::init_in`] on the heap).
    #[cfg(feature = "std")]
    pub fn new_boxed(
        cfg: &GuidanceConfig,
        models: ModelSet,
        nominal: Option<&[[f64; NY]]>,
    ) -> Result<std::boxed::Box<Self>, InitError> {
        let layout = std::alloc::Layout::new::<Self>();
        // SAFETY: the layout is that of `Self` (non-zero size); `init_in` initializes the
        // memory completely before the box is made, and on an error the memory is freed.
        unsafe {
            let p = std::alloc::alloc(layout) as *mut MaybeUninit<Self>;
            if p.is_null() {
                std::alloc::handle_alloc_error(layout);
            }
            match Self::init_in(&mut *p, cfg, models, nominal) {
                Ok(_) => Ok(std::boxed::Box::from_raw(p as *mut Self)),
                Err(e) => {
                    std::alloc::dealloc(p as *mut u8, layout);
                    Err(e)
                }
            }
        }
    }

    fn plan_nominal(
        &mut self,
        params: &Params,
        x0: [f64; 7],
        nominal: Option<&[[f64; NY]]>,
    ) -> Result<(), InitError> {
        let scales = self.env.scales;
        match nominal {
            None => {
                // As `ghv solve` does (`Planner::solve`): the same settings, the same path.
                // With a bank limit: the limit on all along (the relaxed path of
                // `Planner::solve`'s fallback); without, exactly `ghv solve`'s base.
                let mut base = ColdProblem::new(self.models.models(), scales, *params, 1).base;
                if self.settings.max_roll < core::f64::consts::PI {
                    base.max_roll = self.settings.max_roll;
                    base.mix_eps = self.settings.mix_eps;
                }
                let pb = ColdProblem {
                    base,
                    m_max: self.cfg.max_intervals(),
                    settings: ColdStartSettings {
                        continuation: ContinuationSettings::default(),
                        ..ColdStartSettings::default()
                    },
                    ..ColdProblem::new(self.models.models(), scales, *params, self.cfg.nodes)
                };
                let (r, _, _) = solve_cold(&mut self.ws, pb).map_err(InitError::Model)?;
                if !r.converged() {
                    return Err(InitError::NotConverged {
                        status: r.last.status,
                        iterations: r.newton_iterations,
                    });
                }
            }
            Some(nodes) => {
                let m = nodes.len().saturating_sub(1);
                self.ws.load(nodes, None, m).map_err(InitError::Model)?;
            }
        }
        // The same start either way: the nodes alone (controls as in a fresh workspace).
        self.ws.controls.fill(ControlSolution::default());
        self.ws.reference.fill(ControlSolution::default());
        self.m = self.ws.m;
        let global = OcpSettings {
            control_search: ControlSearch::Global,
            free_final_time: true,
            ..self.settings
        };
        let a = Ascent {
            models: self.models.models(),
            env: self.env,
            x0,
            target: self.target,
            settings: global,
            fixed_tf: 0.0,
        };
        let r = self
            .ws
            .solve(&a, &default_bvp_settings())
            .map_err(InitError::Model)?;
        if !r.converged() {
            return Err(InitError::NotConverged {
                status: r.status,
                iterations: r.iterations,
            });
        }
        // Its last factorization is of the same problem (free final time) at t = 0: the first
        // cycle's real-time step may run on it.
        self.factored = Some(true);
        self.last_contraction = 0.0;
        let models = self.models.models();
        self.plans[0]
            .fill(&models, &self.env, &global, &self.ws, 0.0)
            .map_err(InitError::Model)?;
        self.active = 0;
        let first = self.plans[0].first;
        self.mode = Mode::Hold(first);
        self.last_nav = NavState {
            t_s: 0.0,
            r_eci_ft: core::array::from_fn(|i| scales.length_ft(x0[i])),
            v_eci_ft_s: core::array::from_fn(|i| scales.speed_ft_s(x0[3 + i])),
            weight_lb: scales.weight_lb(x0[6]),
        };
        self.last_cmd = Command {
            alpha_deg: first.alpha * DEG,
            bank_deg: first.roll * DEG,
            throttle: self.models.models().engine.max_throttle(),
            eta: 1.0,
        };
        Ok(())
    }

    /// The plan being flown.
    pub fn plan(&self) -> &FlightPlan {
        &self.plans[self.active]
    }

    /// The configuration.
    pub fn config(&self) -> &GuidanceConfig {
        &self.cfg
    }

    /// The planning models.
    pub fn models(&self) -> &ModelSet {
        &self.models
    }

    /// The nondimensional scales and Earth rotation.
    pub fn environment(&self) -> &Environment {
        &self.env
    }

    /// The tail law in use.
    pub fn tail(&self) -> TailMode {
        self.tail
    }

    /// Absolute final time of the plan being flown (s).
    pub fn plan_end_s(&self) -> f64 {
        self.plan().end_s(&self.env.scales)
    }

    /// Final weight the plan being flown predicts (lb).
    pub fn plan_final_weight_lb(&self) -> f64 {
        self.env.scales.weight_lb(self.plan().final_mass)
    }

    /// Sets the Newton budget of the next cycles (fault injection: 0 makes every re-plan fail
    /// with [`CycleOutcome::BudgetSpent`], the last good plan flown on); at most the
    /// configured `max_cycle_iterations`.
    pub fn set_cycle_budget(&mut self, iterations: usize) {
        self.cycle_budget = iterations.min(self.cfg.max_cycle_iterations);
    }

    /// Flies the current plan open loop from now on: its attitude interpolated in time (the
    /// `time` tail), no re-plans (the caller stops calling [`Guidance::replan`]).
    pub fn fly_open_loop(&mut self) {
        self.mode = Mode::Tail;
        self.tail = TailMode::Time;
    }

    fn scales(&self) -> Scales {
        self.env.scales
    }

    /// Checks a navigation state and converts it to the solver's state (nondimensional, mass
    /// by m0); a good state becomes the reference of the next jump test.
    fn accept(&mut self, nav: &NavState) -> Result<[f64; 7], NavFault> {
        let finite = nav.t_s.is_finite()
            && nav.weight_lb.is_finite()
            && nav
                .r_eci_ft
                .iter()
                .chain(nav.v_eci_ft_s.iter())
                .all(|v| v.is_finite());
        if !finite {
            return Err(NavFault::NonFinite);
        }
        // The band, and the last good weight (not the plan's m0: the vehicle may start off it).
        let w0 = self.scales().weight0_lb;
        if !(nav.weight_lb > 0.0
            && nav.weight_lb <= NAV_MAX_WEIGHT_FACTOR * w0
            && nav.weight_lb <= self.last_nav.weight_lb + NAV_WEIGHT_RISE_LB)
        {
            return Err(NavFault::Mass);
        }
        let alt = v3::norm(&nav.r_eci_ft) - R0_FT;
        let speed = v3::norm(&nav.v_eci_ft_s);
        if !((0.0..=NAV_MAX_ALTITUDE_FT).contains(&alt)
            && speed <= NAV_MAX_SPEED_FT_S
            && (0.0..=NAV_MAX_TIME_S).contains(&nav.t_s))
        {
            return Err(NavFault::Envelope);
        }
        let last = &self.last_nav;
        let dt = nav.t_s - last.t_s;
        if dt < 0.0 {
            return Err(NavFault::TimeBackwards);
        }
        // Jumps are between navigation states: the first one is compared with nothing (the
        // plan's initial state is not a measurement; the vehicle may start off it).
        let dr: [f64; 3] = core::array::from_fn(|i| {
            nav.r_eci_ft[i] - (last.r_eci_ft[i] + last.v_eci_ft_s[i] * dt)
        });
        let dv: [f64; 3] = core::array::from_fn(|i| nav.v_eci_ft_s[i] - last.v_eci_ft_s[i]);
        let a = NAV_MAX_ACCEL_FT_S2;
        if self.nav_seen
            && (v3::norm(&dr) > NAV_JUMP_FT + 0.5 * a * dt * dt
                || v3::norm(&dv) > NAV_JUMP_FT_S + a * dt)
        {
            return Err(NavFault::Jump);
        }
        if self.nav_seen && dt >= SPEED_RATE_MIN_DT_S {
            self.measured_rate = ((speed - v3::norm(&last.v_eci_ft_s)) / dt, dt);
        }
        self.last_nav = *nav;
        self.nav_seen = true;
        let s = self.scales();
        Ok([
            s.length(nav.r_eci_ft[0]),
            s.length(nav.r_eci_ft[1]),
            s.length(nav.r_eci_ft[2]),
            s.speed(nav.v_eci_ft_s[0]),
            s.speed(nav.v_eci_ft_s[1]),
            s.speed(nav.v_eci_ft_s[2]),
            s.mass(nav.weight_lb),
        ])
    }

    fn info(&self, t_s: f64, outcome: CycleOutcome) -> CycleInfo {
        CycleInfo {
            time_s: t_s,
            outcome,
            iterations: 0,
            residual: f64::INFINITY,
            free_final_time: false,
            stale_step: false,
            plan_end_s: self.plan_end_s(),
            plan_final_weight_lb: self.plan_final_weight_lb(),
        }
    }

    /// The slow loop: re-plans when one is due at navigation time `nav.t_s` (every
    /// `1 / rate_hz` s; returns at once with [`CycleOutcome::NotDue`] otherwise).
    ///
    /// Two attempts from the same warm start. Free-final-time phase: (1) local control search,
    /// at most [`MAX_NEWTON_ITERATIONS`] Newton iterations; (2) global control search with the
    /// control switches relaxed ([`RETRY_MIX_EPS`]), at most [`RETRY_NEWTON_ITERATIONS`]. Held
    /// phase: (1) fixed final time, local search, at most [`RETRY_NEWTON_ITERATIONS`]; (2) free
    /// final time, global search, switches relaxed, at most [`MAX_NEWTON_ITERATIONS`] (under
    /// dispersions the held final time stops being reachable; the new final time is then held
    /// from the next cycle on). A solve that stalls in its line search with
    /// `max |E| <= ACCEPT_RESIDUAL` counts as converged (rounding floor). When both fail, (3) a
    /// continuation of the initial state from the plan's predicted state to the measured one
    /// (free final time, at most [`CONTINUATION_STEPS`] steps of at most
    /// [`RETRY_NEWTON_ITERATIONS`] iterations). All attempts together spend at most
    /// `max_cycle_iterations` Newton iterations: the cycle's budget, and the worst case.
    ///
    /// With `real_time_iterations` (the default) a cycle first takes one Newton step of the main
    /// attempt on the moved plan and flies it when the convergence monitor accepts it: `max |E|`
    /// after the step at most [`RTI_ACCEPT_RESIDUAL`] and at most [`RTI_CONTRACTION`] times
    /// before. With `reuse_factorization` (the default) that step runs on the factorization the
    /// last cycle left (no Jacobian sweep, no factorization) while the last flown step
    /// contracted by [`RTI_REFRESH_CONTRACTION`] or better; a refused stale step is followed
    /// by one with a fresh Jacobian from the moved plan. Otherwise the main attempt goes on from
    /// the fresh step's iterate (each step counts against the budget) and the retry starts from
    /// the moved plan again (README, closed-loop table).
    pub fn replan(&mut self, nav: &NavState) -> CycleInfo {
        let t = nav.t_s;
        let x = match self.accept(nav) {
            Ok(x) => x,
            Err(f) => return self.info(t, CycleOutcome::Nav(f)),
        };
        let dt = 1.0 / self.cfg.rate_hz;
        if t < self.next_cycle as f64 * dt - 1e-9 {
            return self.info(t, CycleOutcome::NotDue);
        }
        // The next cycle: the first multiple of dt after t (t is bounded by the nav check, so
        // the estimate is exact up to a rounding step either way).
        let mut n = ((t + 1e-9) / dt) as u64;
        for _ in 0..4 {
            if n as f64 * dt <= t + 1e-9 {
                n += 1;
            } else if n > 0 && (n - 1) as f64 * dt > t + 1e-9 {
                n -= 1;
            } else {
                break;
            }
        }
        self.next_cycle = n;
        let to_go = self.plan_end_s() - t;
        if to_go <= self.cfg.open_loop_last_s {
            self.mode = Mode::Tail;
            return self.info(t, CycleOutcome::OpenLoopTail);
        }
        let free = to_go > self.cfg.freeze_tf_s;
        let (outcome, iterations, residual, stale_step) = match self.attempts(t, &x, free, to_go) {
            Ok((iterations, attempt, residual, stale)) => {
                self.active = 1 - self.active;
                self.mode = Mode::Hold(self.plan().first);
                (
                    CycleOutcome::Converged(attempt),
                    iterations,
                    residual,
                    stale,
                )
            }
            Err((failure, iterations, residual)) => {
                self.mode = Mode::Tail;
                (failure, iterations, residual, false)
            }
        };
        CycleInfo {
            iterations,
            residual,
            stale_step,
            free_final_time: free,
            ..self.info(t, outcome)
        }
    }

    /// Loads the warm start: the plan being flown moved `t_s - start` along, final time held
    /// at `to_go_s` when `!free`.
    fn warm_start(&mut self, t_s: f64, free: bool, to_go_s: f64) -> Result<(), Error> {
        let p = &self.plans[self.active];
        let m = p.m;
        self.ws.load(&p.nodes[..=m], Some(&p.controls[..=m]), m)?;
        let elapsed = self.env.scales.time(t_s - p.start_s);
        self.ws.resample(self.m, elapsed)?;
        if !free {
            let fixed_tf = self.env.scales.time(to_go_s);
            let mm = self.ws.m;
            for n in self.ws.nodes[..=mm].iter_mut() {
                n[I_TF] = fixed_tf;
            }
        }
        Ok(())
    }

    /// The OCP settings of a re-plan attempt: a global search's switches relaxed
    /// ([`RETRY_MIX_EPS`]).
    fn replan_settings(&self, search: ControlSearch, free: bool) -> OcpSettings {
        let mut settings = self.settings;
        settings.free_final_time = free;
        settings.control_search = search;
        settings.search.newton_take = settings.search.newton_take.max(REPLAN_NEWTON_TAKE);
        if search == ControlSearch::Global {
            settings.mix_eps = settings.mix_eps.max(RETRY_MIX_EPS);
        }
        settings
    }

    /// The real-time iteration: one solve with `newton` (one iteration) from the nodes as they
    /// are; `None` when the solve could not run.
    fn one_step(
        &mut self,
        x: &[f64; 7],
        free: bool,
        search: ControlSearch,
        to_go_s: f64,
        newton: &BvpSettings<NY>,
    ) -> Option<ghv_core::bvp::BvpReport> {
        let a = Ascent {
            models: self.models.models(),
            env: self.env,
            x0: *x,
            target: self.target,
            settings: self.replan_settings(search, free),
            fixed_tf: if free {
                0.0
            } else {
                self.env.scales.time(to_go_s)
            },
        };
        self.ws.solve(&a, newton).ok()
    }

    /// The attempts of [`Guidance::replan`]; a converged plan is left in the idle buffer.
    fn attempts(&mut self, t_s: f64, x: &[f64; 7], free: bool, to_go_s: f64) -> ReplanResult {
        let mut total = 0usize;
        let mut last = (CycleOutcome::BudgetSpent, f64::INFINITY);
        let attempts: [(ControlSearch, bool, usize, Attempt); 2] = if free {
            [
                (
                    ControlSearch::Local,
                    true,
                    MAX_NEWTON_ITERATIONS,
                    Attempt::Main,
                ),
                (
                    ControlSearch::Global,
                    true,
                    RETRY_NEWTON_ITERATIONS,
                    Attempt::Retry,
                ),
            ]
        } else {
            [
                (
                    ControlSearch::Local,
                    false,
                    RETRY_NEWTON_ITERATIONS,
                    Attempt::Main,
                ),
                (
                    ControlSearch::Global,
                    true,
                    MAX_NEWTON_ITERATIONS,
                    Attempt::Retry,
                ),
            ]
        };
        let budget = self.cycle_budget;
        let idle = 1 - self.active;
        // A refused fresh step's iterate is where the main attempt goes on (the same problem,
        // one Newton iteration further than the moved plan: repeating that iteration is waste).
        let mut stepped = false;
        // What the workspace's factorization is of: set again below when this cycle's main
        // attempt converges (every solve here refactors or keeps the one it reused).
        let stale = self.cfg.reuse_factorization
            && self.factored == Some(attempts[0].1)
            && self.last_contraction <= RTI_REFRESH_CONTRACTION;
        self.factored = None;
        if self.cfg.real_time_iterations && budget > 0 {
            // The real-time iteration: one Newton step of the main attempt on the moved plan,
            // on the last cycle's factorization (a stale Jacobian: no Jacobian sweep, no
            // factorization) when that cycle factored the same problem and two of the budget's
            // iterations are left. The solver's monitor keeps that step only when it contracts
            // to RTI_ACCEPT_RESIDUAL and by RTI_CONTRACTION; else it goes back to the moved plan
            // and steps with a fresh Jacobian there (a refused stale step's iterate went where a
            // stale Jacobian pointed, a worse start: the 13 runs of the 2,000-run campaign with
            // failed re-plans going on from it had 15 of them, 1 when starting over). A
            // fresh step flies when it passes the same monitor, else the full warm re-solve
            // below goes on from its iterate. Each step is one of the cycle budget's iterations.
            let (search, free_i, _, _) = attempts[0];
            let stale = stale && budget >= 2;
            let one = BvpSettings {
                max_iterations: 1,
                chord_iterations: 0,
                reuse_factorization: stale,
                stale_max_halvings: RTI_STALE_HALVINGS,
                stale_max_residual: RTI_ACCEPT_RESIDUAL,
                stale_contraction: RTI_CONTRACTION,
                ..warm_bvp_settings()
            };
            if self.warm_start(t_s, free_i, to_go_s).is_ok() {
                if let Some(r) = self.one_step(x, free_i, search, to_go_s, &one) {
                    total += r.iterations + usize::from(r.stale_refused);
                    let flown_stale = stale && r.jacobian_calls == 0;
                    // The main attempt goes on from a fresh step's iterate.
                    stepped = r.jacobian_calls > 0;
                    let r0 = r.history().first().copied().unwrap_or(f64::INFINITY);
                    let ok = r.converged()
                        || (r.status == BvpStatus::MaxIterations
                            && r.residual <= RTI_ACCEPT_RESIDUAL
                            && r.residual <= RTI_CONTRACTION * r0);
                    if ok {
                        let settings = self.replan_settings(search, free_i);
                        let models = self.models.models();
                        if self.plans[idle]
                            .fill(&models, &self.env, &settings, &self.ws, t_s)
                            .is_ok()
                        {
                            self.factored = Some(free_i);
                            self.last_contraction = r.residual / r0;
                            return Ok((total, Attempt::Main, r.residual, flown_stale));
                        }
                    }
                }
            }
        }
        // Chord iterations: the first Jacobian's factorization reused while the residual falls.
        let mut newton = warm_bvp_settings();
        for (i, &(search, free_i, cap, attempt)) in attempts.iter().enumerate() {
            newton.max_iterations = cap.min(budget.saturating_sub(total));
            if newton.max_iterations == 0 {
                return Err((CycleOutcome::BudgetSpent, total, last.1));
            }
            if !(stepped && i == 0) {
                self.warm_start(t_s, free_i, to_go_s)
                    .map_err(|e| (CycleOutcome::Model(e), total, f64::INFINITY))?;
            }
            let settings = self.replan_settings(search, free_i);
            let a = Ascent {
                models: self.models.models(),
                env: self.env,
                x0: *x,
                target: self.target,
                settings,
                fixed_tf: if free_i {
                    0.0
                } else {
                    self.env.scales.time(to_go_s)
                },
            };
            let r = match self.ws.solve(&a, &newton) {
                Ok(r) => r,
                Err(e) => {
                    last = (CycleOutcome::Model(e), f64::INFINITY);
                    continue;
                }
            };
            total += r.iterations;
            let ok = r.converged()
                || (r.status == BvpStatus::LineSearchStalled && r.residual <= ACCEPT_RESIDUAL);
            if !ok {
                last = (CycleOutcome::Bvp(r.status), r.residual);
                continue;
            }
            let models = self.models.models();
            match self.plans[idle].fill(&models, &self.env, &settings, &self.ws, t_s) {
                Ok(()) => {
                    if attempt == Attempt::Main {
                        self.factored = Some(free_i);
                        self.last_contraction = 0.0;
                    }
                    return Ok((total, attempt, r.residual, false));
                }
                Err(e) => last = (CycleOutcome::InvalidPlan(e), r.residual),
            }
        }
        // Last resort: continuation of the initial state from where the plan predicted the
        // vehicle now (its resampled node 0, solved by the moved plan) to the measured state,
        // free final time, local search.
        self.warm_start(t_s, true, to_go_s)
            .map_err(|e| (CycleOutcome::Model(e), total, f64::INFINITY))?;
        if total >= budget {
            return Err((CycleOutcome::BudgetSpent, total, last.1));
        }
        let x_pred: [f64; 7] = core::array::from_fn(|i| self.ws.nodes[0][i]);
        let mut settings = self.settings;
        settings.free_final_time = true;
        settings.control_search = ControlSearch::Local;
        let base = Ascent {
            models: self.models.models(),
            env: self.env,
            x0: x_pred,
            target: self.target,
            settings,
            fixed_tf: 0.0,
        };
        let xa = *x;
        let cs = ContinuationSettings {
            max_steps: CONTINUATION_STEPS,
            max_newton_iterations: budget - total,
            newton: BvpSettings {
                max_iterations: RETRY_NEWTON_ITERATIONS,
                ..default_bvp_settings()
            },
            ..ContinuationSettings::default()
        };
        let c = self.ws.continuation(
            |s| {
                let mut a = base;
                for i in 0..7 {
                    a.x0[i] = x_pred[i] + s * (xa[i] - x_pred[i]);
                }
                Ok(a)
            },
            &cs,
            |_, _, _| {},
        );
        match c {
            Ok(c) if c.converged() => {
                total += c.newton_iterations;
                let models = self.models.models();
                match self.plans[idle].fill(&models, &self.env, &settings, &self.ws, t_s) {
                    Ok(()) => Ok((total, Attempt::Continuation, c.last.residual, false)),
                    Err(e) => Err((CycleOutcome::InvalidPlan(e), total, c.last.residual)),
                }
            }
            Ok(c) => {
                total += c.newton_iterations;
                Err((last.0, total, last.1))
            }
            Err(_) => Err((last.0, total, last.1)),
        }
    }

    /// A command from the last good plan without a usable state: its attitude at time `t_s`
    /// (the last command when the time is not usable), the last throttle.
    fn fallback(&self, t_s: f64) -> Command {
        let mut c = self.last_cmd;
        if t_s.is_finite() && t_s >= self.last_nav.t_s {
            let a = self.plan().commands().at(t_s);
            let s = &self.settings;
            c.alpha_deg = a.alpha.clamp(s.alpha_min, s.alpha_max) * DEG;
            c.bank_deg = bank_limited(a.roll, s.max_roll) * DEG;
        }
        c
    }

    /// The fast loop: the command at navigation state `nav` from the current plan (held first
    /// attitude, or the tail law), with the q-bar throttle law. No solve; allocation-free.
    /// A refused state (or one outside the models) still gets a valid command from the last
    /// good plan, with the fault.
    pub fn command(&mut self, nav: &NavState) -> (Command, Option<NavFault>) {
        let x = match self.accept(nav) {
            Ok(x) => x,
            Err(f) => return (self.fallback(nav.t_s), Some(f)),
        };
        self.update_rate_ratio(&x);
        match self.command_at(nav.t_s, &x) {
            Ok(c) => {
                self.last_cmd = c;
                self.last_phi = c.throttle;
                (c, None)
            }
            Err(e) => (self.fallback(nav.t_s), Some(NavFault::Model(e))),
        }
    }

    /// Takes a new measured speed rate into `rate_ratio`: over the modelled rate at state `x`
    /// under the last command (what was flown since the last state), within
    /// [`RATE_RATIO_RANGE`], first-order low-passed. A model error leaves the ratio as it is.
    fn update_rate_ratio(&mut self, x: &[f64; 7]) {
        let (measured, dt) = self.measured_rate;
        self.measured_rate = (f64::NAN, 0.0);
        if !measured.is_finite() {
            return;
        }
        let u = Control {
            alpha: self.last_cmd.alpha_deg / DEG,
            roll: self.last_cmd.bank_deg / DEG,
        };
        let Ok(modelled) = self.speed_rate(x, &u) else {
            return;
        };
        let s = self.scales();
        let modelled = s.speed_ft_s(modelled) / s.time_s(1.0);
        if !(modelled > 0.0) {
            return;
        }
        let (lo, hi) = RATE_RATIO_RANGE;
        let raw = (measured / modelled).clamp(lo, hi);
        let k = (dt / RATE_RATIO_TAU_S).min(1.0);
        self.rate_ratio += k * (raw - self.rate_ratio);
    }

    /// The modelled inertial speed rate (nondimensional) at state `x` under attitude `u`.
    fn speed_rate(&self, x: &[f64; 7], u: &Control<f64>) -> Result<f64, Error> {
        let dx = state_derivative(&self.models.models(), &self.env, x, u, self.last_phi)?.0;
        let v = [x[3], x[4], x[5]];
        Ok(v3::dot(&v, &[dx[3], dx[4], dx[5]]) / v3::norm(&v))
    }

    fn command_at(&self, t_s: f64, x: &[f64; 7]) -> Result<Command, Error> {
        let models = self.models.models();
        let att = match self.mode {
            Mode::Hold(a) => a,
            Mode::Tail => {
                let commands = self.plan().commands();
                let mut a = commands.at(t_s);
                let v = v3::norm(&[x[3], x[4], x[5]]);
                if self.tail != TailMode::Time {
                    if let Some(b) = commands.at_speed(v) {
                        a = b;
                    }
                }
                // Time to go: the models' speed rate under the plan's attitude (not the
                // corrected one: the corrections must not move their own time to go), scaled
                // by the measured ratio.
                let plan_u = Control {
                    alpha: a.alpha,
                    roll: a.roll,
                };
                let v_dot = self.rate_ratio * self.speed_rate(x, &plan_u)?;
                let t_go = time_to_go(self.target.speed, v, v_dot);
                let s = &self.settings;
                let dalpha = match (self.tail, commands.reference_at_speed(v)) {
                    (TailMode::Track, Some(mut rf)) => {
                        // The plan's roll fades out over the terminal blend: in its last seconds
                        // (where its cost no longer cares) it can roll to inverted, pointing
                        // down the lift the terminal law steers with; the plane steering below
                        // sets the roll there.
                        let fade = 1.0 - terminal_blend(&self.env.scales, t_go);
                        a.roll = fade * libm::remainder(a.roll, 2.0 * core::f64::consts::PI);
                        rf.attitude.roll = a.roll;
                        // Alpha tracks altitude and flight path; the roll then steers the
                        // plane under that alpha (the lift sets the plane's rate).
                        let dalpha = track_correction(
                            &models,
                            &self.env,
                            x,
                            &rf,
                            self.last_phi,
                            &self.target,
                            t_go,
                        )?;
                        let lifted = Attitude {
                            alpha: (a.alpha + dalpha).clamp(s.alpha_min, s.alpha_max),
                            roll: a.roll,
                        };
                        a.roll += plane_correction(
                            &models,
                            &self.env,
                            x,
                            &lifted,
                            self.last_phi,
                            &self.target,
                            t_go,
                        )?;
                        dalpha
                    }
                    _ => 0.0,
                };
                a.alpha = (a.alpha + dalpha).clamp(s.alpha_min, s.alpha_max);
                // The plane correction may roll past the bank limit: clamped to it.
                a.roll = bank_limited(a.roll, s.max_roll);
                a
            }
        };
        let u = Control {
            alpha: att.alpha,
            roll: att.roll,
        };
        let thr = self.law.command(&models, &self.env, x, &u)?;
        Ok(Command {
            alpha_deg: att.alpha * DEG,
            bank_deg: att.roll * DEG,
            throttle: thr.phi,
            eta: thr.eta,
        })
    }
}
