//! The onboard settings (`no_std`): what flight software hands the guidance at construction
//! ([`GuidanceConfig`]) and what the truth simulation flies ([`TruthConfig`]), in interface units.
//! The TOML [`crate::Scenario`] converts into these once (`Scenario::guidance_config`,
//! `Scenario::truth_config`); the C ABI (`ghv-ffi`) maps its `ghv_config` onto the same struct.

use core::fmt;

use ghv_core::error::Num;
use ghv_core::frames;
use ghv_core::ocp::{Params, Target};
use ghv_core::units::{Scales, DEG, R0_FT};
use ghv_core::vehicle::{Aerodynamics, GhameAero};

/// Largest grid (intervals M) a scenario may ask for.
pub const MAX_INTERVALS: usize = 400;

/// Node capacity of the workspaces (grids up to [`MAX_INTERVALS`] intervals).
pub const CAP: usize = MAX_INTERVALS + 1;

/// Default grid: M = 100 intervals, as in the dissertation.
pub const DEFAULT_INTERVALS: usize = 100;

/// Default of [`GuidanceConfig::real_time_iterations`]: on. On the smoothed planning models
/// one Newton step contracts enough in nearly every cycle, nominal or dispersed: 2-3x fewer
/// Newton iterations per flight, the same final weights within 2 lb (README "Real-time cycle").
pub const REAL_TIME_ITERATIONS: bool = true;

/// Default of [`GuidanceConfig::reuse_factorization`]: on. The stale step costs two residual
/// sweeps and a back-substitution instead of two sweeps, the Jacobian sweep and the block
/// factorization; the closed loops fly the same within about 1 lb (README "Real-time cycle").
pub const REUSE_FACTORIZATION: bool = true;

/// Default of [`GuidanceConfig::freeze_tf_s`]: 0, the final time stays free until the
/// open-loop tail. Sec. 7.2 holds it in the last 50 s; for this vehicle (throttle not a control)
/// the held-time problem is ill-conditioned, its Newton steps stall (14-17 iterations a cycle
/// under density x0.9, the free-time retry flying in the end) and where it does converge it
/// costs fuel (density x1.1: 312 lb), README "Real-time cycle".
pub const FREEZE_TF_S: f64 = 0.0;

/// Default of [`GuidanceConfig::max_cycle_iterations`].
pub const CYCLE_ITERATIONS: usize = 60;

/// The angle-of-attack envelope of the vehicle (GHAME's aerodynamic model) in degrees, to
/// 1e-9 deg: the model states it in radians, and the conversion's rounding
/// (-3.0000000000000004) is no bound a user should read. The default bounds.
pub fn alpha_envelope_deg() -> (f64, f64) {
    let (lo, hi) = GhameAero::default().alpha_range();
    let deg = |a: f64| libm::round(a * DEG * 1e9) / 1e9;
    (deg(lo), deg(hi))
}

/// How the guidance flies the last plan when it does not re-plan (the last
/// `open_loop_last_s`, and after a failed re-plan).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "std", serde(rename_all = "lowercase"))]
pub enum TailMode {
    /// The plan's attitude interpolated in time (Sec. 7.2 as written).
    Time,
    /// The plan's attitude scheduled on the inertial speed (the plan's attitude where the
    /// plan had the vehicle's current speed): follows the plan's progress when the vehicle is
    /// faster or slower than planned.
    Speed,
    /// Speed-scheduled, plus an angle-of-attack correction tracking the plan's altitude and
    /// flight-path angle at the current speed (`guidance::track_correction`): the default.
    #[default]
    Track,
}

impl TailMode {
    /// Parses "time", "speed" or "track".
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "time" => Some(Self::Time),
            "speed" => Some(Self::Speed),
            "track" => Some(Self::Track),
            _ => None,
        }
    }

    /// The name `parse` reads.
    pub fn name(self) -> &'static str {
        match self {
            Self::Time => "time",
            Self::Speed => "speed",
            Self::Track => "track",
        }
    }
}

/// The guidance's configuration: the scenario of `ghv solve` / `ghv simulate` (initial state,
/// target, constraints, grid) and the cycle settings, same units and defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuidanceConfig {
    /// Initial geometric altitude (ft).
    pub initial_altitude_ft: f64,
    /// Initial speed (ft/s), inertial or Earth-relative per `initial_velocity_inertial`.
    pub initial_speed_ft_s: f64,
    /// Initial flight-path angle (deg), same frame as the speed.
    pub initial_flight_path_deg: f64,
    /// Initial heading from north (deg); NaN: the launch azimuth of the target inclination.
    pub initial_heading_deg: f64,
    /// Speed, flight path and heading are inertial (true, default) or Earth-relative.
    pub initial_velocity_inertial: bool,
    /// Initial geocentric latitude (deg).
    pub initial_latitude_deg: f64,
    /// Initial longitude (deg).
    pub initial_longitude_deg: f64,
    /// Initial weight (lb): the reference mass of the nondimensional units.
    pub initial_weight_lb: f64,
    /// Final geometric altitude (ft).
    pub target_altitude_ft: f64,
    /// Final inertial speed (ft/s).
    pub target_speed_ft_s: f64,
    /// Final orbital inclination (deg).
    pub target_inclination_deg: f64,
    /// Final inertial flight-path angle (deg).
    pub target_flight_path_deg: f64,
    /// Earth rotation on (default) or off.
    pub earth_rotating: bool,
    /// Lower angle-of-attack bound (deg).
    pub alpha_min_deg: f64,
    /// Upper angle-of-attack bound (deg).
    pub alpha_max_deg: f64,
    /// Bank limit |bank| <= max_bank_deg about the air-relative velocity (deg; 180: none), for
    /// the plans and the commands.
    pub max_bank_deg: f64,
    /// Grid intervals M of the nominal plan.
    pub nodes: usize,
    /// Finest grid the cold solve may refine to (0: twice `nodes`, at most [`MAX_INTERVALS`]).
    pub max_nodes: usize,
    /// Re-planning rate (Hz of navigation time).
    pub rate_hz: f64,
    /// Final time held fixed when less than this is left (s; [`FREEZE_TF_S`]: never).
    pub freeze_tf_s: f64,
    /// No re-plan when less than this is left: the last plan is flown (s).
    pub open_loop_last_s: f64,
    /// Dynamic-pressure limit of the throttle law (psf); +Inf: no limit.
    pub qbar_max_psf: f64,
    /// Look-ahead delta of the q-bar throttle law (s).
    pub qbar_lookahead_s: f64,
    /// Minimum thrust fraction eta_min of the throttle law.
    pub throttle_min: f64,
    /// Newton iterations one guidance cycle may spend over all its re-plan attempts.
    pub max_cycle_iterations: usize,
    /// Real-time iterations: one Newton step per cycle on the moved plan, flown when the
    /// convergence monitor accepts it, else the full warm re-solve (see `Guidance::replan`).
    pub real_time_iterations: bool,
    /// The real-time step first reuses the last cycle's factorization (a stale Jacobian: a
    /// residual sweep and a back-substitution instead of the Jacobian sweep and the block
    /// factorization), the fresh-Jacobian step following when the monitor refuses it.
    pub reuse_factorization: bool,
    /// How the last plan is flown when no re-plan runs.
    pub tail: TailMode,
}

impl Default for GuidanceConfig {
    /// The nominal case of the dissertation (Table 7.1) with the default cycle settings.
    fn default() -> Self {
        let (alpha_min_deg, alpha_max_deg) = alpha_envelope_deg();
        Self {
            initial_altitude_ft: 85_000.0,
            initial_speed_ft_s: 5_500.0,
            initial_flight_path_deg: 0.0,
            initial_heading_deg: f64::NAN,
            initial_velocity_inertial: true,
            initial_latitude_deg: 28.5,
            initial_longitude_deg: -80.6,
            initial_weight_lb: 280_000.0,
            target_altitude_ft: 130_000.0,
            target_speed_ft_s: 14_000.0,
            target_inclination_deg: 51.6,
            target_flight_path_deg: 0.0,
            earth_rotating: true,
            alpha_min_deg,
            alpha_max_deg,
            max_bank_deg: 180.0,
            nodes: DEFAULT_INTERVALS,
            max_nodes: 0,
            rate_hz: 1.0,
            freeze_tf_s: FREEZE_TF_S,
            open_loop_last_s: 20.0,
            qbar_max_psf: f64::INFINITY,
            qbar_lookahead_s: 5.0,
            throttle_min: 0.1,
            max_cycle_iterations: CYCLE_ITERATIONS,
            real_time_iterations: REAL_TIME_ITERATIONS,
            reuse_factorization: REUSE_FACTORIZATION,
            tail: TailMode::Track,
        }
    }
}

/// What is wrong with a setting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Problem {
    /// Not a finite number.
    NotFinite(f64),
    /// Outside the accepted range.
    OutOfRange {
        /// The value given.
        value: f64,
        /// Smallest accepted.
        min: f64,
        /// Largest accepted.
        max: f64,
    },
    /// The target speed is not above the initial speed.
    TargetNotFaster {
        /// Target speed (ft/s).
        target: f64,
        /// Initial speed (ft/s).
        initial: f64,
    },
    /// No launch azimuth reaches the inclination from the latitude.
    InclinationBelowLatitude {
        /// Target inclination (deg).
        inclination: f64,
        /// Launch latitude (deg).
        latitude: f64,
    },
    /// The upper alpha bound is not above the lower.
    AlphaMaxNotAbove {
        /// Upper bound (deg).
        max: f64,
        /// Lower bound (deg).
        min: f64,
    },
    /// The models reject the value (e.g. a state that cannot be built).
    Model(ghv_core::Error),
}

/// An invalid setting: its dotted scenario key and the problem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConfigError {
    /// The scenario key (`initial.altitude_ft`, `guidance.rate_hz`, ...).
    pub key: &'static str,
    /// What is wrong.
    pub problem: Problem,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Problem::NotFinite(v) => write!(f, "{} is not a finite number", Num(v)),
            Problem::OutOfRange { value, min, max } => {
                write!(f, "{} is outside [{}, {}]", Num(value), Num(min), Num(max))
            }
            Problem::TargetNotFaster { target, initial } => write!(
                f,
                "{} ft/s is not above the initial speed {} ft/s: an accelerating ascent cannot end slower",
                Num(target),
                Num(initial)
            ),
            Problem::InclinationBelowLatitude {
                inclination,
                latitude,
            } => write!(
                f,
                "{} deg is below the launch latitude {} deg: no launch azimuth reaches it",
                Num(inclination),
                Num(latitude)
            ),
            Problem::AlphaMaxNotAbove { max, min } => {
                write!(f, "{} is not above alpha_min_deg {}", Num(max), Num(min))
            }
            Problem::Model(e) => write!(f, "{e}"),
        }
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.key, self.problem)
    }
}

#[cfg(feature = "std")]
impl std::error::Error for ConfigError {}

/// `Ok` when `v` is finite and in `[min, max]`.
pub(crate) fn check(key: &'static str, v: f64, min: f64, max: f64) -> Result<(), ConfigError> {
    let problem = if !v.is_finite() {
        Problem::NotFinite(v)
    } else if v < min || v > max {
        Problem::OutOfRange { value: v, min, max }
    } else {
        return Ok(());
    };
    Err(ConfigError { key, problem })
}

fn check_count(key: &'static str, n: usize, min: usize, max: usize) -> Result<(), ConfigError> {
    if (min..=max).contains(&n) {
        return Ok(());
    }
    Err(ConfigError {
        key,
        problem: Problem::OutOfRange {
            value: n as f64,
            min: min as f64,
            max: max as f64,
        },
    })
}

impl GuidanceConfig {
    /// The finest grid a cold solve may refine to.
    pub fn max_intervals(&self) -> usize {
        let m = self.nodes;
        let max = if self.max_nodes == 0 {
            2 * m
        } else {
            self.max_nodes
        };
        max.clamp(m, MAX_INTERVALS.max(m))
    }

    /// Checks every value's range and the obvious infeasibilities (the scenario's checks of the
    /// keys it shares, in the same order).
    pub fn validate(&self) -> Result<(), ConfigError> {
        check(
            "initial.altitude_ft",
            self.initial_altitude_ft,
            20_000.0,
            250_000.0,
        )?;
        check(
            "initial.speed_ft_s",
            self.initial_speed_ft_s,
            1_000.0,
            26_000.0,
        )?;
        check(
            "initial.flight_path_deg",
            self.initial_flight_path_deg,
            -30.0,
            30.0,
        )?;
        let launch_azimuth = self.initial_heading_deg.is_nan();
        if !launch_azimuth {
            check(
                "initial.heading_deg",
                self.initial_heading_deg,
                -360.0,
                360.0,
            )?;
        }
        check(
            "initial.latitude_deg",
            self.initial_latitude_deg,
            -89.0,
            89.0,
        )?;
        check(
            "initial.longitude_deg",
            self.initial_longitude_deg,
            -360.0,
            360.0,
        )?;
        check(
            "initial.weight_lb",
            self.initial_weight_lb,
            1_000.0,
            10_000_000.0,
        )?;
        check(
            "target.altitude_ft",
            self.target_altitude_ft,
            20_000.0,
            400_000.0,
        )?;
        check(
            "target.speed_ft_s",
            self.target_speed_ft_s,
            1_000.0,
            26_000.0,
        )?;
        check(
            "target.inclination_deg",
            self.target_inclination_deg,
            0.0,
            180.0,
        )?;
        check(
            "target.flight_path_deg",
            self.target_flight_path_deg,
            -30.0,
            30.0,
        )?;
        if self.target_speed_ft_s <= self.initial_speed_ft_s {
            return Err(ConfigError {
                key: "target.speed_ft_s",
                problem: Problem::TargetNotFaster {
                    target: self.target_speed_ft_s,
                    initial: self.initial_speed_ft_s,
                },
            });
        }
        if launch_azimuth {
            let lat = self.initial_latitude_deg.abs();
            let i = self.target_inclination_deg;
            if i.min(180.0 - i) < lat {
                return Err(ConfigError {
                    key: "target.inclination_deg",
                    problem: Problem::InclinationBelowLatitude {
                        inclination: i,
                        latitude: self.initial_latitude_deg,
                    },
                });
            }
        }
        check("constraints.max_bank_deg", self.max_bank_deg, 1e-3, 180.0)?;
        let (lo, hi) = alpha_envelope_deg();
        check("constraints.alpha_min_deg", self.alpha_min_deg, lo, hi)?;
        check("constraints.alpha_max_deg", self.alpha_max_deg, lo, hi)?;
        if self.alpha_max_deg <= self.alpha_min_deg {
            return Err(ConfigError {
                key: "constraints.alpha_max_deg",
                problem: Problem::AlphaMaxNotAbove {
                    max: self.alpha_max_deg,
                    min: self.alpha_min_deg,
                },
            });
        }
        check_count("solver.nodes", self.nodes, 10, MAX_INTERVALS)?;
        if self.max_nodes != 0 {
            check_count(
                "solver.max_nodes",
                self.max_nodes,
                self.nodes,
                MAX_INTERVALS,
            )?;
        }
        check("guidance.rate_hz", self.rate_hz, 0.01, 100.0)?;
        check("guidance.freeze_tf_s", self.freeze_tf_s, 0.0, 10_000.0)?;
        check(
            "guidance.open_loop_last_s",
            self.open_loop_last_s,
            0.0,
            10_000.0,
        )?;
        if self.qbar_max_psf != f64::INFINITY {
            check("guidance.qbar_max_psf", self.qbar_max_psf, 1.0, 100_000.0)?;
        }
        check(
            "guidance.qbar_lookahead_s",
            self.qbar_lookahead_s,
            0.01,
            100.0,
        )?;
        check("guidance.throttle_min", self.throttle_min, 0.0, 1.0)?;
        check_count(
            "guidance.max_cycle_iterations",
            self.max_cycle_iterations,
            1,
            10_000,
        )?;
        Ok(())
    }

    /// The solver's nondimensional parameters (validated first).
    pub fn params(&self) -> Result<(Params, Scales), ConfigError> {
        self.validate()?;
        let d = 1.0 / DEG;
        let model = |key, e| ConfigError {
            key,
            problem: Problem::Model(e),
        };
        let scales = Scales::new(self.initial_weight_lb);
        let omega = if self.earth_rotating {
            scales.omega_e()
        } else {
            0.0
        };
        let lat = self.initial_latitude_deg * d;
        let lon = self.initial_longitude_deg * d;
        let heading = if self.initial_heading_deg.is_nan() {
            frames::launch_azimuth(self.target_inclination_deg * d, lat, true)
                .map_err(|e| model("target.inclination_deg", e))?
        } else {
            self.initial_heading_deg * d
        };
        let radius = 1.0 + self.initial_altitude_ft / R0_FT;
        let speed0 = scales.speed(self.initial_speed_ft_s);
        let (speed, flight_path, heading) = if self.initial_velocity_inertial {
            (speed0, self.initial_flight_path_deg * d, heading)
        } else {
            let r = frames::position(radius, lat, lon);
            let vr = frames::velocity(&r, speed0, self.initial_flight_path_deg * d, heading)
                .map_err(|e| model("initial.speed_ft_s", e))?;
            let v = frames::inertial_velocity(&r, &vr, omega);
            frames::speed_path_heading(&r, &v).map_err(|e| model("initial.speed_ft_s", e))?
        };
        // The model's whole range is its own radian bounds (not their rounded degrees converted).
        let (alpha_lo, alpha_hi) = alpha_envelope_deg();
        let (alpha_lo_rad, alpha_hi_rad) = GhameAero::default().alpha_range();
        let p = Params {
            altitude: self.initial_altitude_ft / R0_FT,
            speed,
            flight_path,
            heading,
            latitude: lat,
            longitude: lon,
            mass: 1.0,
            target: Target {
                radius: 1.0 + self.target_altitude_ft / R0_FT,
                speed: scales.speed(self.target_speed_ft_s),
                inclination: self.target_inclination_deg * d,
                flight_path: self.target_flight_path_deg * d,
            },
            omega,
            eps_alpha: 0.0,
            alpha_min: if self.alpha_min_deg == alpha_lo {
                alpha_lo_rad
            } else {
                self.alpha_min_deg * d
            },
            alpha_max: if self.alpha_max_deg == alpha_hi {
                alpha_hi_rad
            } else {
                self.alpha_max_deg * d
            },
        };
        Ok((p, scales))
    }
}

/// The truth models of the simulation (the dispersions of Sec. 7.2.3) and its integration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthConfig {
    /// Constant density factor.
    pub density_factor: f64,
    /// Sinusoidal density factor of Eq. (7.5).
    pub density_sinusoid: bool,
    /// Amplitude of the sinusoid (0.2 in Eq. (7.5)).
    pub density_sinusoid_amplitude: f64,
    /// Wavelength of the sinusoid (km; 15 in Eq. (7.5)).
    pub density_sinusoid_wavelength_km: f64,
    /// Phase of the sinusoid (deg; 0 in Eq. (7.5)).
    pub density_sinusoid_phase_deg: f64,
    /// Thrust factor.
    pub thrust_factor: f64,
    /// CL0 factor.
    pub cl0_factor: f64,
    /// Factor on the truth wind profile (1: as given).
    pub wind_scale: f64,
    /// Turn of the truth wind profile (deg, clockwise as a heading; 0: as given).
    pub wind_direction_deg: f64,
    /// Truth's initial altitude minus the plan's (ft).
    pub initial_altitude_error_ft: f64,
    /// Truth's initial inertial speed minus the plan's (ft/s).
    pub initial_speed_error_ft_s: f64,
    /// Truth's initial inertial flight-path angle minus the plan's (deg).
    pub initial_flight_path_error_deg: f64,
    /// Truth's initial inertial heading minus the plan's (deg).
    pub initial_heading_error_deg: f64,
    /// Truth's initial weight minus the plan's (lb); the guidance accepts a start up to
    /// `guidance::NAV_WEIGHT_RISE_LB` above the plan's weight.
    pub initial_weight_error_lb: f64,
    /// RK4 step (s).
    pub step_s: f64,
    /// First-order attitude lag time constant (s); 0 for ideal.
    pub attitude_lag_s: f64,
}

impl Default for TruthConfig {
    /// No dispersion, 0.02 s steps, ideal attitude.
    fn default() -> Self {
        Self {
            density_factor: 1.0,
            density_sinusoid: false,
            density_sinusoid_amplitude: ghv_core::atmosphere::SINUSOID_AMPLITUDE,
            density_sinusoid_wavelength_km: ghv_core::atmosphere::SINUSOID_WAVELENGTH_KM,
            density_sinusoid_phase_deg: 0.0,
            thrust_factor: 1.0,
            cl0_factor: 1.0,
            wind_scale: 1.0,
            wind_direction_deg: 0.0,
            initial_altitude_error_ft: 0.0,
            initial_speed_error_ft_s: 0.0,
            initial_flight_path_error_deg: 0.0,
            initial_heading_error_deg: 0.0,
            initial_weight_error_lb: 0.0,
            step_s: 0.02,
            attitude_lag_s: 0.0,
        }
    }
}

impl TruthConfig {
    /// Checks every value's range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let (lo, hi) = crate::models::FACTOR_RANGE;
        check("truth.density_factor", self.density_factor, lo, hi)?;
        check(
            "truth.density_sinusoid_amplitude",
            self.density_sinusoid_amplitude,
            -0.99,
            0.99,
        )?;
        check(
            "truth.density_sinusoid_wavelength_km",
            self.density_sinusoid_wavelength_km,
            0.1,
            1e4,
        )?;
        check(
            "truth.density_sinusoid_phase_deg",
            self.density_sinusoid_phase_deg,
            -3600.0,
            3600.0,
        )?;
        check("truth.thrust_factor", self.thrust_factor, lo, hi)?;
        let (lo, hi) = crate::models::CL0_FACTOR_RANGE;
        check("truth.cl0_factor", self.cl0_factor, lo, hi)?;
        check("truth.wind_scale", self.wind_scale, 0.0, 100.0)?;
        check(
            "truth.wind_direction_deg",
            self.wind_direction_deg,
            -3600.0,
            3600.0,
        )?;
        check(
            "truth.initial_altitude_error_ft",
            self.initial_altitude_error_ft,
            -50_000.0,
            50_000.0,
        )?;
        check(
            "truth.initial_speed_error_ft_s",
            self.initial_speed_error_ft_s,
            -5_000.0,
            5_000.0,
        )?;
        check(
            "truth.initial_flight_path_error_deg",
            self.initial_flight_path_error_deg,
            -30.0,
            30.0,
        )?;
        check(
            "truth.initial_heading_error_deg",
            self.initial_heading_error_deg,
            -180.0,
            180.0,
        )?;
        check(
            "truth.initial_weight_error_lb",
            self.initial_weight_error_lb,
            -1e6,
            1e6,
        )?;
        check("truth.step_s", self.step_s, 1e-4, 1.0)?;
        check("truth.attitude_lag_s", self.attitude_lag_s, 0.0, 100.0)?;
        Ok(())
    }
}
