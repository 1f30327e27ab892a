//! The truth simulation's step (`no_std`, allocation-free), shared by `ghv simulate` and the C
//! ABI's `ghv_sim_*`: fixed-step RK4 of the 3-D point-mass dynamics on the truth models (US76
//! with the density factor or the sinusoid of Eq. (7.5), the thrust and CL0 factors, the truth
//! winds), the command held through the step. The attitude follows the command ideally, or
//! through a first-order lag of time constant `attitude_lag_s`, starting at the first command.
//! The command is constant through a step, so the lag is solved exactly there
//! (`a(t) = a_c + (a_0 - a_c) exp(-t / tau)`) and RK4 sees it as a known function of time:
//! stable and exact for any lag, even one far below the step.
//!
//! End (engine cut-off): the run ends when the inertial speed reaches the target speed (the
//! crossing located inside the RK4 step by regula falsi), or at the time limit given to the step
//! (the last step shortened to land on it).

use crate::config::{ConfigError, GuidanceConfig, Problem, TruthConfig};
use crate::guidance::{Command, NavState};
use crate::models::ModelSet;
use ghv_core::ad::v3;
use ghv_core::dynamics::{rk4_step, state_derivative, Aux, Control, Environment};
use ghv_core::ocp::control::wrap;
use ghv_core::units::Scales;
use ghv_core::wind::WindTable;
use ghv_core::Error;

/// Regula-falsi iterations locating the target-speed crossing inside the last step.
pub const CUTOFF_ITERATIONS: usize = 8;

/// The truth vehicle: models, state (r, V, m, and the lagged alpha and roll), time.
#[derive(Debug, Clone)]
pub struct TruthSim {
    models: ModelSet,
    env: Environment,
    /// r, V, m (nondimensional), alpha, roll (rad).
    y: [f64; 9],
    t: f64,
    steps: u64,
    step_s: f64,
    lag_s: f64,
    v_target: f64,
    attitude_set: bool,
    done: bool,
}

impl TruthSim {
    /// The vehicle at the initial state of `cfg`, flying the truth models of `truth` through
    /// `wind`.
    pub fn new(
        cfg: &GuidanceConfig,
        truth: &TruthConfig,
        wind: WindTable,
    ) -> Result<Self, ConfigError> {
        truth.validate()?;
        let (params, scales) = cfg.params()?;
        let model = |key, e| ConfigError {
            key,
            problem: Problem::Model(e),
        };
        // The constant factors through the one path plans use too (`ModelSet::with_factors`).
        let factors = crate::models::ModelFactors {
            density_factor: truth.density_factor,
            thrust_factor: truth.thrust_factor,
            cl0_factor: truth.cl0_factor,
        };
        let mut set = ModelSet::default().with_factors(
            &factors,
            &[
                "truth.density_factor",
                "truth.thrust_factor",
                "truth.cl0_factor",
            ],
        )?;
        if truth.density_sinusoid {
            set.atmosphere = set
                .atmosphere
                .with_sinusoid(
                    truth.density_sinusoid_amplitude,
                    truth.density_sinusoid_wavelength_km,
                    truth.density_sinusoid_phase_deg,
                )
                .map_err(|e| model("truth.density_sinusoid_amplitude", e))?;
        }
        let mut wind = wind;
        // Skipped when neutral so an undispersed run is the same, bit for bit.
        if truth.wind_scale != 1.0 || truth.wind_direction_deg != 0.0 {
            wind.scale_and_turn(truth.wind_scale, truth.wind_direction_deg)
                .map_err(|e| model("truth.wind_scale", e))?;
        }
        // The truth's initial state off the plan's: errors on the solver's (inertial) initial
        // altitude, speed, flight path, heading and mass; each added only when nonzero, for the
        // same reason.
        let mut p = params;
        let d = 1.0 / ghv_core::units::DEG;
        let errors = [
            (
                truth.initial_altitude_error_ft,
                &mut p.altitude,
                1.0 / ghv_core::units::R0_FT,
            ),
            (
                truth.initial_speed_error_ft_s,
                &mut p.speed,
                scales.speed(1.0),
            ),
            (truth.initial_flight_path_error_deg, &mut p.flight_path, d),
            (truth.initial_heading_error_deg, &mut p.heading, d),
            (
                truth.initial_weight_error_lb,
                &mut p.mass,
                1.0 / cfg.initial_weight_lb,
            ),
        ];
        for (e, x, per_unit) in errors {
            if e != 0.0 {
                *x += e * per_unit;
            }
        }
        let x0 = p
            .initial_state()
            .map_err(|e| model("truth.initial_altitude_error_ft", e))?;
        let mut y = [0.0; 9];
        y[..7].copy_from_slice(&x0);
        Ok(Self {
            models: ModelSet { wind, ..set },
            env: Environment {
                scales,
                omega: params.omega,
            },
            y,
            t: 0.0,
            steps: 0,
            step_s: truth.step_s,
            lag_s: truth.attitude_lag_s,
            v_target: params.target.speed,
            attitude_set: false,
            done: false,
        })
    }

    /// Time (s).
    pub fn time_s(&self) -> f64 {
        self.t
    }

    /// RK4 steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The run has ended (target speed reached or the time limit).
    pub fn done(&self) -> bool {
        self.done
    }

    /// The state: r, V, m (nondimensional), alpha, roll (rad).
    pub fn state(&self) -> &[f64; 9] {
        &self.y
    }

    /// The truth models.
    pub fn models(&self) -> &ModelSet {
        &self.models
    }

    /// Scales and Earth rotation.
    pub fn environment(&self) -> &Environment {
        &self.env
    }

    fn scales(&self) -> Scales {
        self.env.scales
    }

    /// The navigation state (perfect navigation): time, ECI position and velocity, weight.
    pub fn nav(&self) -> NavState {
        let s = self.scales();
        NavState {
            t_s: self.t,
            r_eci_ft: core::array::from_fn(|i| s.length_ft(self.y[i])),
            v_eci_ft_s: core::array::from_fn(|i| s.speed_ft_s(self.y[3 + i])),
            weight_lb: s.weight_lb(self.y[6]),
        }
    }

    /// The attitude flown under command `cmd` (rad): the command, or the lagged state.
    pub fn flown_attitude(&self, cmd: &Command) -> Control<f64> {
        if self.lag_s > 0.0 && self.attitude_set {
            Control {
                alpha: self.y[7],
                roll: self.y[8],
            }
        } else {
            let a = cmd.attitude();
            Control {
                alpha: a.alpha,
                roll: a.roll,
            }
        }
    }

    /// The truth models' auxiliary outputs (q-bar, Mach, thrust, ...) at the current state
    /// under command `cmd`.
    pub fn aux(&self, cmd: &Command) -> Result<Aux, Error> {
        let x: [f64; 7] = core::array::from_fn(|i| self.y[i]);
        let u = self.flown_attitude(cmd);
        Ok(state_derivative(&self.models.models(), &self.env, &x, &u, cmd.throttle)?.1)
    }

    /// One RK4 step of `step_s` (shortened to end at `limit_s`) with `cmd` held through it.
    /// Returns whether the run has ended (the target speed crossed inside the step: the state
    /// is then the crossing; or the time limit reached). A non-finite command is an error.
    pub fn step(&mut self, cmd: &Command, limit_s: f64) -> Result<bool, Error> {
        if self.done || self.t >= limit_s - 1e-9 {
            self.done = true;
            return Ok(true);
        }
        for v in [cmd.alpha_deg, cmd.bank_deg, cmd.throttle] {
            Error::finite("command", v)?;
        }
        let target = cmd.attitude();
        if !self.attitude_set {
            self.y[7] = target.alpha;
            self.y[8] = target.roll;
            self.attitude_set = true;
        }
        let scales = self.scales();
        let lag = self.lag_s;
        let tau = scales.time(lag.max(1e-9));
        let models = self.models.models();
        let env = self.env;
        let phi = cmd.throttle;
        // The lagged attitude at time t into the step (nondimensional), from the step's start.
        let (a0, droll) = (self.y[7], wrap(target.roll - self.y[8]));
        let r0 = self.y[8];
        let lagged = move |t: f64| -> (f64, f64) {
            let decay = libm::exp(-t / tau);
            (
                target.alpha + (a0 - target.alpha) * decay,
                r0 + droll * (1.0 - decay),
            )
        };
        let mut f = |t: f64, s: &[f64; 9]| -> Result<[f64; 9], Error> {
            let u = if lag > 0.0 {
                let (alpha, roll) = lagged(t);
                Control { alpha, roll }
            } else {
                Control {
                    alpha: target.alpha,
                    roll: target.roll,
                }
            };
            let xs: [f64; 7] = core::array::from_fn(|i| s[i]);
            let (dx, _) = state_derivative(&models, &env, &xs, &u, phi)?;
            let mut out = [0.0; 9];
            out[..7].copy_from_slice(&dx);
            Ok(out)
        };
        let h_nom = self.step_s;
        let h_s = h_nom.min(limit_s - self.t);
        let h = scales.time(h_s);
        let t0 = self.t;
        let y_prev = self.y;
        // Stages 7 and 8 carry no derivative: the attitude is set from the exact solution.
        let set_attitude = |y: &mut [f64; 9], t: f64| {
            if lag > 0.0 {
                (y[7], y[8]) = lagged(t);
            }
        };
        let mut y = rk4_step(&mut f, 0.0, &y_prev, h)?;
        set_attitude(&mut y, h);
        self.steps += 1;
        let speed = |y: &[f64; 9]| v3::norm(&[y[3], y[4], y[5]]);
        let (v0, v1) = (speed(&y_prev), speed(&y));
        let vt = self.v_target;
        if v1 >= vt && v0 < vt {
            // The target speed is crossed inside the step: regula falsi on the step fraction.
            let (mut w_lo, mut w_hi, mut g_lo, mut g_hi) = (0.0, 1.0, v0 - vt, v1 - vt);
            let mut w = 1.0;
            for _ in 0..CUTOFF_ITERATIONS {
                w = w_lo - g_lo * (w_hi - w_lo) / (g_hi - g_lo);
                y = rk4_step(&mut f, 0.0, &y_prev, h * w)?;
                set_attitude(&mut y, h * w);
                let g = speed(&y) - vt;
                if g.abs() <= 1e-12 {
                    break;
                }
                if g < 0.0 {
                    w_lo = w;
                    g_lo = g;
                } else {
                    w_hi = w;
                    g_hi = g;
                }
            }
            y[8] = wrap(y[8]);
            self.y = y;
            self.t = t0 + h_s * w;
            self.done = true;
            return Ok(true);
        }
        y[8] = wrap(y[8]);
        self.y = y;
        // Time from the step count (no drift from summing steps); a shortened step lands on
        // the limit.
        self.t = if h_s < h_nom {
            limit_s
        } else {
            self.steps as f64 * h_nom
        };
        self.done = self.t >= limit_s - 1e-9;
        Ok(self.done)
    }
}
