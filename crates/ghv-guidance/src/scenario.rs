//! Scenario files: the TOML schema shared by `ghv solve`, `ghv simulate` and the Python module.
//!
//! Units are in the key names; every key is optional, with the nominal case of the dissertation
//! (85,000 ft, 5,500 ft/s, 280,000 lb to 130,000 ft, 14,000 ft/s, 51.6 deg, 0 deg) and the
//! defaults documented on each field filling in what is not given (launch from Kennedy Space
//! Center, inertial velocity on the launch azimuth of the target inclination, rotating Earth,
//! no constraints, no wind, unperturbed models (`[model]` and `[truth]` factors 1)). Unknown keys
//! are rejected.

pub use crate::config::alpha_envelope_deg;
use crate::config::{ConfigError, GuidanceConfig, TruthConfig};
use serde::{Deserialize, Serialize};
use std::fmt;

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// Optional name, shown in summaries.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Initial state.
    pub initial: Initial,
    /// Terminal conditions.
    pub target: TargetSpec,
    /// Earth model.
    pub earth: Earth,
    /// Optional path constraints.
    pub constraints: Constraints,
    /// Constant factors on the planning models (`ghv solve`, Python `solve`): a plan for a
    /// perturbed model, the same factors `[truth]` applies to the simulated vehicle.
    pub model: crate::models::ModelFactors,
    /// Solver options.
    pub solver: SolverSpec,
    /// Closed-loop guidance options (`ghv simulate`).
    pub guidance: GuidanceSpec,
    /// Truth models of the simulation (`ghv simulate`).
    pub truth: TruthSpec,
    /// What "targets met" means (`ghv simulate`).
    pub tolerance: ToleranceSpec,
    /// Injected faults (`ghv simulate`, fault injection); omitted when none.
    #[serde(skip_serializing_if = "FaultSpec::is_none")]
    pub faults: FaultSpec,
}

/// `[faults]` of `ghv simulate`: faults injected into the closed loop at given simulation
/// times (s; a negative time, the default, leaves that fault out). The guidance must keep
/// flying its last good plan; the run reports what each cost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FaultSpec {
    /// Navigation state NaN for one guidance cycle (both calls, every step of the cycle).
    pub nav_nan_at_s: f64,
    /// Navigation position off by `nav_jump_ft` (radially) for one guidance cycle.
    pub nav_jump_at_s: f64,
    /// Size of that jump (ft).
    pub nav_jump_ft: f64,
    /// Throttle stuck from this time on at the value it had then.
    pub throttle_stuck_at_s: f64,
    /// Re-plan budget cut to zero Newton iterations for `budget_zero_cycles` cycles from here.
    pub budget_zero_at_s: f64,
    /// How many cycles that lasts.
    pub budget_zero_cycles: u32,
    /// The re-plan due at this time runs `late_cycle_s` late (the calls before are skipped).
    pub late_cycle_at_s: f64,
    /// How late (s).
    pub late_cycle_s: f64,
}

impl Default for FaultSpec {
    fn default() -> Self {
        Self {
            nav_nan_at_s: -1.0,
            nav_jump_at_s: -1.0,
            nav_jump_ft: 10_000.0,
            throttle_stuck_at_s: -1.0,
            budget_zero_at_s: -1.0,
            budget_zero_cycles: 5,
            late_cycle_at_s: -1.0,
            late_cycle_s: 0.5,
        }
    }
}

impl FaultSpec {
    /// No fault injected.
    pub fn is_none(&self) -> bool {
        self.nav_nan_at_s < 0.0
            && self.nav_jump_at_s < 0.0
            && self.throttle_stuck_at_s < 0.0
            && self.budget_zero_at_s < 0.0
            && self.late_cycle_at_s < 0.0
    }

    /// Checks the values: finite times, a jump of 0-10^6 ft, at most 10^4 cycles, 0-100 s late.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        for (k, v) in [
            ("faults.nav_nan_at_s", self.nav_nan_at_s),
            ("faults.nav_jump_at_s", self.nav_jump_at_s),
            ("faults.throttle_stuck_at_s", self.throttle_stuck_at_s),
            ("faults.budget_zero_at_s", self.budget_zero_at_s),
            ("faults.late_cycle_at_s", self.late_cycle_at_s),
        ] {
            check(k, v, -1e9, 1e6)?;
        }
        check("faults.nav_jump_ft", self.nav_jump_ft, 0.0, 1e6)?;
        check(
            "faults.budget_zero_cycles",
            f64::from(self.budget_zero_cycles),
            0.0,
            1e4,
        )?;
        check("faults.late_cycle_s", self.late_cycle_s, 0.0, 100.0)?;
        Ok(())
    }
}

/// `[initial]`: the state at the start of the scramjet ascent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Initial {
    /// Geometric altitude (ft).
    pub altitude_ft: f64,
    /// Speed (ft/s), inertial or Earth-relative per `velocity_frame`.
    pub speed_ft_s: f64,
    /// Flight-path angle (deg), in the same frame as the speed.
    pub flight_path_deg: f64,
    /// Heading from north (deg); default: the launch azimuth of Eq. (3.1) for the target inclination.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heading_deg: Option<f64>,
    /// "inertial" (default) or "relative".
    pub velocity_frame: VelocityFrame,
    /// Geocentric latitude (deg), default Kennedy Space Center 28.5.
    pub latitude_deg: f64,
    /// Longitude (deg), default -80.6.
    pub longitude_deg: f64,
    /// Weight (lb).
    pub weight_lb: f64,
}

impl Default for Initial {
    fn default() -> Self {
        Self {
            altitude_ft: 85_000.0,
            speed_ft_s: 5_500.0,
            flight_path_deg: 0.0,
            heading_deg: None,
            velocity_frame: VelocityFrame::Inertial,
            latitude_deg: 28.5,
            longitude_deg: -80.6,
            weight_lb: 280_000.0,
        }
    }
}

/// Frame of the initial speed, flight-path angle and heading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum VelocityFrame {
    /// Inertial (the solver's state; the reading consistent with Table 7.1).
    #[default]
    Inertial,
    /// Earth-relative.
    Relative,
}

/// `[target]`: the terminal conditions Psi = 0 of Sec. 4.1.4.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TargetSpec {
    /// Final geometric altitude (ft): r_f* of Eq. (4.54).
    pub altitude_ft: f64,
    /// Final inertial speed (ft/s): V_f* of Eq. (4.55).
    pub speed_ft_s: f64,
    /// Final orbital inclination (deg): i* of Eq. (4.56).
    pub inclination_deg: f64,
    /// Final inertial flight-path angle (deg): gamma_f* of Eq. (4.57).
    pub flight_path_deg: f64,
}

impl Default for TargetSpec {
    fn default() -> Self {
        Self {
            altitude_ft: 130_000.0,
            speed_ft_s: 14_000.0,
            inclination_deg: 51.6,
            flight_path_deg: 0.0,
        }
    }
}

/// `[earth]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Earth {
    /// Earth rotation on (default) or off.
    pub rotating: bool,
}

impl Default for Earth {
    fn default() -> Self {
        Self { rotating: true }
    }
}

/// `[constraints]`: angle-of-attack bounds and a bank limit, each optional.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Constraints {
    /// Lower alpha bound (deg) of Eq. (4.84), default the model's -3.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha_min_deg: Option<f64>,
    /// Upper alpha bound (deg) of Eq. (4.83), default the model's 21.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha_max_deg: Option<f64>,
    /// Bank limit |bank| <= max_bank_deg about the air-relative velocity (deg; none by default;
    /// 90: the vehicle flies upright). Honored by `ghv solve` and by the guidance of `ghv
    /// simulate` (its plans, re-plans and commands).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_bank_deg: Option<f64>,
}

impl Constraints {
    /// The bank limit in radians (pi: none), checked.
    pub fn max_roll(&self) -> Result<f64, ScenarioError> {
        match self.max_bank_deg {
            None => Ok(core::f64::consts::PI),
            Some(b) => {
                check("constraints.max_bank_deg", b, 1e-3, 180.0)?;
                Ok(b / ghv_core::units::DEG)
            }
        }
    }
}

/// `[solver]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSpec {
    /// Grid intervals M (default 100).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nodes: Option<usize>,
    /// Finest grid a cold solve may refine to when `nodes` does not converge (default twice
    /// `nodes`, at most `MAX_INTERVALS`; equal to `nodes` turns refinement off).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_nodes: Option<usize>,
    /// Lift the converged solution to fourth order on its grid by one deferred-correction solve
    /// (`AscentWorkspace::deferred_correction`; default false: the dissertation's
    /// second-order midpoint solution).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub deferred_correction: Option<bool>,
    /// Re-solve a solution whose roll reverses inside an interval on a grid clustered at its
    /// reversals (`Planner::cluster_reversals`; default true; `ghv simulate` plans on the
    /// uniform grid, which the guidance flies, whatever this says).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reversal_grid: Option<bool>,
    /// Newton-iteration budget of a cold solve (`Planner::max_newton_iterations`, default
    /// `plan::COLD_BUDGET_ITERATIONS`): past it the solve fails, saying so.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_newton_iterations: Option<usize>,
}

impl SolverSpec {
    /// The grid to solve on: `nodes` or the default.
    pub fn intervals(&self) -> usize {
        self.nodes.unwrap_or(crate::config::DEFAULT_INTERVALS)
    }

    /// The finest grid a cold solve may refine to.
    pub fn max_intervals(&self) -> usize {
        let m = self.intervals();
        self.max_nodes
            .unwrap_or(2 * m)
            .clamp(m, crate::MAX_INTERVALS.max(m))
    }
}

/// A wind profile choice: "none", "default" (the shipped profile) or a CSV path.
pub type WindChoice = String;

/// `[guidance]` of `ghv simulate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GuidanceSpec {
    /// Re-planning rate (Hz).
    pub rate_hz: f64,
    /// Final time held fixed when less than this is left (s; 0, the default: never).
    pub freeze_tf_s: f64,
    /// No re-plan when less than this is left: the last plan is flown (s).
    pub open_loop_last_s: f64,
    /// Winds the guidance plans with.
    pub wind: WindChoice,
    /// Plan on smoothed models (`ModelSet::smoothed`: the winds' cubic spline, the
    /// atmosphere's layer corners rounded off) so that the costate equations are continuous;
    /// false plans on the models the truth flies. Default true.
    pub smooth_models: bool,
    /// Dynamic-pressure limit (psf); none by default.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub qbar_max_psf: Option<f64>,
    /// Look-ahead delta of the q-bar throttle law (s).
    pub qbar_lookahead_s: f64,
    /// Minimum thrust fraction eta_min of the throttle law.
    pub throttle_min: f64,
    /// Newton iterations one guidance cycle may spend over all its re-plan attempts.
    pub max_cycle_iterations: usize,
    /// Real-time iterations: one Newton step per cycle, the full re-solve when the convergence
    /// monitor refuses it.
    pub real_time_iterations: bool,
    /// The real-time step first reuses the last cycle's factorization (a stale Jacobian), the
    /// fresh-Jacobian step following when the monitor refuses it.
    pub reuse_factorization: bool,
    /// How the last plan is flown when no re-plan runs: "track" (default), "speed" or "time"
    /// (the literal Sec. 7.2 rule; see `config::TailMode`).
    pub tail: crate::config::TailMode,
}

impl Default for GuidanceSpec {
    fn default() -> Self {
        Self {
            rate_hz: 1.0,
            freeze_tf_s: crate::config::FREEZE_TF_S,
            open_loop_last_s: 20.0,
            wind: "none".into(),
            smooth_models: true,
            qbar_max_psf: None,
            qbar_lookahead_s: 5.0,
            throttle_min: 0.1,
            max_cycle_iterations: crate::config::CYCLE_ITERATIONS,
            real_time_iterations: crate::config::REAL_TIME_ITERATIONS,
            reuse_factorization: crate::config::REUSE_FACTORIZATION,
            tail: crate::config::TailMode::Track,
        }
    }
}

/// `[truth]` of `ghv simulate`: the models the simulated vehicle really flies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TruthSpec {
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
    /// CL0 factor, Eq. (7.4).
    pub cl0_factor: f64,
    /// Winds flown through.
    pub wind: WindChoice,
    /// Factor on the winds flown through.
    pub wind_scale: f64,
    /// Turn of the winds flown through (deg, clockwise as a heading).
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

impl Default for TruthSpec {
    fn default() -> Self {
        let t = TruthConfig::default();
        Self {
            density_factor: t.density_factor,
            density_sinusoid: t.density_sinusoid,
            density_sinusoid_amplitude: t.density_sinusoid_amplitude,
            density_sinusoid_wavelength_km: t.density_sinusoid_wavelength_km,
            density_sinusoid_phase_deg: t.density_sinusoid_phase_deg,
            thrust_factor: t.thrust_factor,
            cl0_factor: t.cl0_factor,
            wind: "none".into(),
            wind_scale: t.wind_scale,
            wind_direction_deg: t.wind_direction_deg,
            initial_altitude_error_ft: t.initial_altitude_error_ft,
            initial_speed_error_ft_s: t.initial_speed_error_ft_s,
            initial_flight_path_error_deg: t.initial_flight_path_error_deg,
            initial_heading_error_deg: t.initial_heading_error_deg,
            initial_weight_error_lb: t.initial_weight_error_lb,
            step_s: t.step_s,
            attitude_lag_s: t.attitude_lag_s,
        }
    }
}

/// `[tolerance]` of `ghv simulate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ToleranceSpec {
    /// Final altitude (ft).
    pub altitude_ft: f64,
    /// Final inertial speed (ft/s).
    pub speed_ft_s: f64,
    /// Final flight-path angle (deg).
    pub flight_path_deg: f64,
    /// Final inclination (deg).
    pub inclination_deg: f64,
}

impl Default for ToleranceSpec {
    fn default() -> Self {
        Self {
            altitude_ft: 500.0,
            speed_ft_s: 20.0,
            flight_path_deg: 0.2,
            inclination_deg: 0.05,
        }
    }
}

/// An invalid scenario: the key and what is wrong with it.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// The offending key, dotted (`initial.altitude_ft`), or empty for a parse error.
    pub key: String,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.is_empty() {
            write!(f, "invalid scenario: {}", self.message)
        } else {
            write!(f, "invalid scenario: {}: {}", self.key, self.message)
        }
    }
}

impl std::error::Error for ScenarioError {}

impl From<ConfigError> for ScenarioError {
    fn from(e: ConfigError) -> Self {
        bad(e.key, e.problem.to_string())
    }
}

/// The dotted key (`table.key`) of the `key = value` line holding byte `pos` of `text`, or ""
/// when that line is not one.
fn key_at(text: &str, pos: usize) -> String {
    let pos = pos.min(text.len());
    let start = text[..pos].rfind('\n').map_or(0, |i| i + 1);
    let line = text[start..].lines().next().unwrap_or("");
    let Some((k, _)) = line.split_once('=') else {
        return String::new();
    };
    let table = text[..start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('[') && l.ends_with(']'))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim());
    match table {
        Some(t) => format!("{t}.{}", k.trim()),
        None => k.trim().to_string(),
    }
}

fn bad(key: &str, message: impl Into<String>) -> ScenarioError {
    ScenarioError {
        key: key.into(),
        message: message.into(),
    }
}

use crate::config::check;

impl Scenario {
    /// The built-in nominal scenario.
    pub fn nominal() -> Self {
        Self {
            name: Some("nominal".into()),
            ..Self::default()
        }
    }

    /// Parses and validates a TOML scenario.
    pub fn from_toml(text: &str) -> Result<Self, ScenarioError> {
        let s: Scenario = toml::from_str(text).map_err(|e| {
            // toml names an unknown field in its message; for a bad value, name the key from
            // the line the error points at (its `[table]` and the text before `=`).
            let key = e.span().map(|r| key_at(text, r.start)).unwrap_or_default();
            bad(&key, toml_message(&e))
        })?;
        s.validate()?;
        Ok(s)
    }

    /// Serializes to TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// The onboard guidance configuration of this scenario: the one conversion from the file's
    /// sections (initial, target, earth, constraints, solver, guidance) to the settings the
    /// guidance step runs with. Checked as [`GuidanceConfig::validate`] does.
    pub fn guidance_config(&self) -> Result<GuidanceConfig, ScenarioError> {
        let i = &self.initial;
        let t = &self.target;
        let c = &self.constraints;
        let g = &self.guidance;
        if let Some(h) = i.heading_deg {
            // NaN is the config's "launch azimuth": a NaN in the file is an error instead.
            crate::config::check("initial.heading_deg", h, -360.0, 360.0)?;
        }
        if self.solver.max_nodes == Some(0) {
            return Err(bad(
                "solver.max_nodes",
                format!(
                    "0 is outside [{}, {}]",
                    self.solver.intervals(),
                    crate::MAX_INTERVALS
                ),
            ));
        }
        let (alpha_lo, alpha_hi) = alpha_envelope_deg();
        let cfg = GuidanceConfig {
            initial_altitude_ft: i.altitude_ft,
            initial_speed_ft_s: i.speed_ft_s,
            initial_flight_path_deg: i.flight_path_deg,
            initial_heading_deg: i.heading_deg.unwrap_or(f64::NAN),
            initial_velocity_inertial: i.velocity_frame == VelocityFrame::Inertial,
            initial_latitude_deg: i.latitude_deg,
            initial_longitude_deg: i.longitude_deg,
            initial_weight_lb: i.weight_lb,
            target_altitude_ft: t.altitude_ft,
            target_speed_ft_s: t.speed_ft_s,
            target_inclination_deg: t.inclination_deg,
            target_flight_path_deg: t.flight_path_deg,
            earth_rotating: self.earth.rotating,
            alpha_min_deg: c.alpha_min_deg.unwrap_or(alpha_lo),
            alpha_max_deg: c.alpha_max_deg.unwrap_or(alpha_hi),
            max_bank_deg: c.max_bank_deg.unwrap_or(180.0),
            nodes: self.solver.intervals(),
            max_nodes: self.solver.max_nodes.unwrap_or(0),
            rate_hz: g.rate_hz,
            freeze_tf_s: g.freeze_tf_s,
            open_loop_last_s: g.open_loop_last_s,
            qbar_max_psf: g.qbar_max_psf.unwrap_or(f64::INFINITY),
            qbar_lookahead_s: g.qbar_lookahead_s,
            throttle_min: g.throttle_min,
            max_cycle_iterations: g.max_cycle_iterations,
            real_time_iterations: g.real_time_iterations,
            reuse_factorization: g.reuse_factorization,
            tail: g.tail,
        };
        cfg.validate()?;
        Ok(cfg)
    }

    /// The truth configuration of this scenario (its `[truth]` section but the wind profile's
    /// choice; its scale and turn are in).
    pub fn truth_config(&self) -> Result<TruthConfig, ScenarioError> {
        let tr = &self.truth;
        let cfg = TruthConfig {
            density_factor: tr.density_factor,
            density_sinusoid: tr.density_sinusoid,
            density_sinusoid_amplitude: tr.density_sinusoid_amplitude,
            density_sinusoid_wavelength_km: tr.density_sinusoid_wavelength_km,
            density_sinusoid_phase_deg: tr.density_sinusoid_phase_deg,
            thrust_factor: tr.thrust_factor,
            cl0_factor: tr.cl0_factor,
            wind_scale: tr.wind_scale,
            wind_direction_deg: tr.wind_direction_deg,
            initial_altitude_error_ft: tr.initial_altitude_error_ft,
            initial_speed_error_ft_s: tr.initial_speed_error_ft_s,
            initial_flight_path_error_deg: tr.initial_flight_path_error_deg,
            initial_heading_error_deg: tr.initial_heading_error_deg,
            initial_weight_error_lb: tr.initial_weight_error_lb,
            step_s: tr.step_s,
            attitude_lag_s: tr.attitude_lag_s,
        };
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks every value's range and the obvious infeasibilities.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.guidance_config()?;
        self.constraints.max_roll()?;
        self.model.validate()?;
        self.truth_config()?;
        let to = &self.tolerance;
        check("tolerance.altitude_ft", to.altitude_ft, 0.0, 1e6)?;
        check("tolerance.speed_ft_s", to.speed_ft_s, 0.0, 1e5)?;
        check("tolerance.flight_path_deg", to.flight_path_deg, 0.0, 90.0)?;
        check("tolerance.inclination_deg", to.inclination_deg, 0.0, 90.0)?;
        self.faults.validate()?;
        if let Some(n) = self.solver.max_newton_iterations {
            if !(1..=1_000_000).contains(&n) {
                return Err(bad(
                    "solver.max_newton_iterations",
                    format!("{n} is outside [1, 1000000]"),
                ));
            }
        }
        Ok(())
    }
}

/// The message of a TOML syntax error, never empty (toml gives an empty one for some inputs,
/// e.g. a lone carriage return: found by the property tests).
pub fn toml_message(e: &toml::de::Error) -> String {
    let m = e.message().trim();
    match (m.is_empty(), e.span()) {
        (false, _) => m.to_string(),
        (true, Some(r)) => format!("invalid TOML at byte {}", r.start),
        (true, None) => "invalid TOML".to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_file_is_the_nominal_case() {
        let s = Scenario::from_toml("").unwrap();
        assert_eq!(s.initial.altitude_ft, 85_000.0);
        assert_eq!(s.target.inclination_deg, 51.6);
        assert!(s.earth.rotating);
    }

    #[test]
    fn unknown_keys_and_bad_values_name_the_key() {
        let e = Scenario::from_toml("[initial]\naltitude = 3\n").unwrap_err();
        assert!(e.to_string().contains("altitude"), "{e}");
        let e = Scenario::from_toml("[initial]\naltitude_ft = -5.0\n").unwrap_err();
        assert_eq!(e.key, "initial.altitude_ft");
        let e = Scenario::from_toml("[target]\nspeed_ft_s = 5000.0\n").unwrap_err();
        assert_eq!(e.key, "target.speed_ft_s");
        let e = Scenario::from_toml("[target]\ninclination_deg = 20.0\n").unwrap_err();
        assert_eq!(e.key, "target.inclination_deg");
        let e = Scenario::from_toml("[initial]\nweight_lb = nan\n").unwrap_err();
        assert_eq!(e.key, "initial.weight_lb");
        let e = Scenario::from_toml("[constraints]\nalpha_max_deg = 30.0\n").unwrap_err();
        assert_eq!(e.key, "constraints.alpha_max_deg");
        let e = Scenario::from_toml("[bogus]\nx = 1\n").unwrap_err();
        assert!(e.to_string().contains("bogus"), "{e}");
        // A value of the wrong type or an unknown choice: the key is named too.
        let e = Scenario::from_toml("name = \"x\"\n[guidance]\nrate_hz = \"fast\"\n").unwrap_err();
        assert_eq!(e.key, "guidance.rate_hz");
        let e = Scenario::from_toml("[guidance]\ntail = \"sideways\"\n").unwrap_err();
        assert_eq!(e.key, "guidance.tail");
        let s = Scenario::from_toml("[guidance]\ntail = \"time\"\n").unwrap();
        assert_eq!(s.guidance.tail, crate::config::TailMode::Time);
        assert_eq!(
            Scenario::nominal().guidance.tail,
            crate::config::TailMode::Track
        );
    }

    /// Values in messages: as short as the user wrote them, scientific when huge or tiny
    /// (not 309 digits for 1e308).
    #[test]
    fn invalid_values_print_short() {
        for (text, key, want) in [
            (
                "[initial]\nspeed_ft_s = 1e308\n",
                "initial.speed_ft_s",
                "1e308 is outside [1000, 26000]",
            ),
            (
                "[initial]\nweight_lb = -1.5e300\n",
                "initial.weight_lb",
                "-1.5e300 is outside [1000, 10000000]",
            ),
            (
                "[truth]\nstep_s = 1e-9\n",
                "truth.step_s",
                "1e-9 is outside [0.0001, 1]",
            ),
            (
                "[target]\naltitude_ft = 450000.5\n",
                "target.altitude_ft",
                "450000.5 is outside [20000, 400000]",
            ),
            (
                "[constraints]\nalpha_min_deg = 5.0\nalpha_max_deg = 4.5\n",
                "constraints.alpha_max_deg",
                "4.5 is not above alpha_min_deg 5",
            ),
            (
                "[initial]\nspeed_ft_s = 20000\n[target]\nspeed_ft_s = 1.5e4\n",
                "target.speed_ft_s",
                "15000 ft/s is not above the initial speed 20000 ft/s",
            ),
        ] {
            let e = Scenario::from_toml(text).unwrap_err();
            assert_eq!(e.key, key, "{text}");
            assert!(e.message.starts_with(want), "{text}: {}", e.message);
            assert!(e.to_string().len() < 200, "{e}");
        }
    }

    #[test]
    fn toml_round_trip() {
        let mut s = Scenario::nominal();
        s.constraints.alpha_max_deg = Some(8.5);
        s.initial.heading_deg = Some(40.0);
        let back = Scenario::from_toml(&s.to_toml()).unwrap();
        assert_eq!(s, back);
    }
}
