//! The planner front end: a [`Scenario`] in interface units in, a fuel-optimal ascent with
//! interface-unit histories out (what `ghv solve` and the Python module return).

pub use crate::config::{CAP, DEFAULT_INTERVALS};
pub use crate::models::ModelSet;
use crate::models::MODEL_KEYS;
use crate::reversal::{clustered_grid, reversals};
use crate::scenario::Scenario;
use ghv_core::bvp::{BvpReport, BvpSettings};
use ghv_core::dynamics::{state_derivative, Control, Environment};
use ghv_core::frames;
use ghv_core::ocp::{
    check_reachable, cold_bvp_settings, cold_start, goal_eps_roll, optimal_control, solve_cold,
    split, AscentWorkspace, ColdPath, ColdProblem, ColdStage, ColdStartReport, ColdStartSettings,
    ContinuationSettings, ControlSolution, FeasibilitySettings, Grid, Infeasibility, OcpSettings,
    Params, BANK_LIMIT_MIX_EPS, COLD_MIX_EPS, I_TF,
};
use ghv_core::units::{Scales, DEG, R0_FT};
use ghv_core::wind::WindTable;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt;

/// Why a plan could not be produced.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanError {
    /// The scenario is invalid (exit code 2).
    Scenario(crate::ScenarioError),
    /// The solver ran and did not converge (exit code 1).
    NotConverged {
        /// Newton status of the last solve.
        status: String,
        /// Newton iterations over all solves.
        iterations: usize,
        /// Continuation link that failed and how far it got.
        link: String,
        /// Homotopy parameter reached on that link.
        reached: f64,
        /// Why that link's continuation stopped (e.g. the cold solve's iteration budget spent);
        /// empty when only the Newton status is known.
        reason: String,
    },
    /// The target fails a necessary condition of reachability (`ghv_core::ocp::check_reachable`):
    /// refused before any continuation (exit code 1).
    Infeasible(Infeasibility),
    /// A model or input error met during the solve.
    Model(ghv_core::Error),
}

/// A failed solve as `ghv solve --json` prints it: `converged` false, the status
/// (`Infeasible`, or the Newton status of the last solve), the one-line message and, for an
/// infeasible target, the condition and its numbers.
#[derive(Debug, Clone, Serialize)]
pub struct Failure {
    /// Always false.
    pub converged: bool,
    /// "Infeasible", "ModelError" or the Newton status of the last solve.
    pub status: String,
    /// The message of the error (the CLI's stderr line).
    pub message: String,
    /// The condition an infeasible target fails, with its numbers.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub infeasible: Option<Infeasibility>,
    /// How far the infeasible target is beyond the condition's bound (ft/s of target speed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub excess_ft_s: Option<f64>,
}

impl PlanError {
    /// The failure record of a solve error (`None` for an invalid scenario, which is no solve).
    pub fn failure(&self) -> Option<Failure> {
        let status = match self {
            PlanError::Scenario(_) => return None,
            PlanError::NotConverged { status, .. } => status.clone(),
            PlanError::Infeasible(_) => "Infeasible".into(),
            PlanError::Model(_) => "ModelError".into(),
        };
        let why = match self {
            PlanError::Infeasible(i) => Some(*i),
            _ => None,
        };
        Some(Failure {
            converged: false,
            status,
            message: self.to_string(),
            infeasible: why,
            excess_ft_s: why.map(|i| i.excess_ft_s()),
        })
    }
}

impl From<&ColdStartReport> for PlanError {
    /// A cold start that did not converge: where it stopped.
    fn from(r: &ColdStartReport) -> Self {
        // The continuation's reason, when it has one (e.g. the cold solve's iteration budget).
        let reason = match r.status {
            ghv_core::ocp::ColdStartStatus::Failed(_, Some(c)) => c.to_string(),
            _ => String::new(),
        };
        PlanError::NotConverged {
            status: format!("{:?}", r.last.status),
            iterations: r.newton_iterations,
            link: r.failed_link().map_or("", |l| l.name()).into(),
            reached: r.reached,
            reason,
        }
    }
}

impl fmt::Display for PlanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlanError::Scenario(e) => write!(f, "{e}"),
            PlanError::NotConverged {
                status,
                iterations,
                link,
                reached,
                reason,
            } => {
                let why = if reason.is_empty() {
                    String::new()
                } else {
                    format!(" ({reason})")
                };
                write!(
                    f,
                    "solve failed: status {status}{why} after {iterations} Newton iterations; continuation \"{link}\" reached {:.1} %",
                    100.0 * reached
                )
            }
            PlanError::Infeasible(why) => {
                write!(f, "solve failed: infeasible target ({}): {why}", why.name())
            }
            PlanError::Model(e) => write!(f, "solve failed: {e}"),
        }
    }
}

impl std::error::Error for PlanError {}

impl From<crate::ScenarioError> for PlanError {
    fn from(e: crate::ScenarioError) -> Self {
        PlanError::Scenario(e)
    }
}

impl From<ghv_core::Error> for PlanError {
    fn from(e: ghv_core::Error) -> Self {
        PlanError::Model(e)
    }
}

fn scenario_err(key: &str, e: ghv_core::Error) -> PlanError {
    PlanError::Scenario(crate::ScenarioError {
        key: key.into(),
        message: e.to_string(),
    })
}

/// The solver's nondimensional parameters of a scenario (through its [`crate::GuidanceConfig`]).
pub fn scenario_params(sc: &Scenario) -> Result<(Params, Scales), PlanError> {
    let cfg = sc.guidance_config()?;
    Ok(cfg.params().map_err(crate::ScenarioError::from)?)
}

/// A wind choice resolved: "none", "default" (the profile shipped for this role) or a CSV path.
pub fn load_wind(choice: &str, default_csv: &str, key: &str) -> Result<WindTable, PlanError> {
    let text = match choice {
        "none" => return Ok(WindTable::default()),
        "default" => default_csv.to_string(),
        path => std::fs::read_to_string(path).map_err(|e| {
            PlanError::Scenario(crate::ScenarioError {
                key: key.into(),
                message: format!("cannot read wind file {path}: {e}"),
            })
        })?,
    };
    WindTable::from_csv_str(&text).map_err(|e| scenario_err(key, e))
}

/// Node histories in interface units, keyed by the JSON names.
pub type Histories = BTreeMap<String, Vec<f64>>;

/// A solved ascent.
#[derive(Debug, Clone, Serialize)]
pub struct Solution {
    /// Scenario name.
    pub name: Option<String>,
    /// The solve converged.
    pub converged: bool,
    /// Newton status of the last solve.
    pub status: String,
    /// Final time (s).
    pub final_time_s: f64,
    /// Final weight (lb).
    pub final_weight_lb: f64,
    /// Final altitude (ft).
    pub final_altitude_ft: f64,
    /// Final inertial speed (ft/s).
    pub final_inertial_speed_ft_s: f64,
    /// Final inclination (deg).
    pub final_inclination_deg: f64,
    /// Final inertial flight-path angle (deg).
    pub final_flight_path_deg: f64,
    /// Largest angle of attack over the nodes (deg).
    pub max_alpha_deg: f64,
    /// Smallest angle of attack over the nodes (deg).
    pub min_alpha_deg: f64,
    /// Largest dynamic pressure over the nodes (psf).
    pub max_qbar_psf: f64,
    /// Largest |bank| over the nodes (deg).
    pub max_bank_deg: f64,
    /// Newton iterations over all solves (continuation included).
    pub newton_iterations: usize,
    /// Continuation steps taken.
    pub continuation_steps: usize,
    /// The solution is the deferred correction of the midpoint solution (fourth order; the
    /// scenario's `solver.deferred_correction`); false when not asked for, or when its solve
    /// did not converge (then the midpoint solution is returned and `start` says so).
    #[serde(default)]
    pub corrected: bool,
    /// The relaxation of the switches between maxima of H that the solution keeps (0: exact
    /// switches; `OcpSettings::mix_eps`: a cold solve's relaxed candidate, or a bank-limited
    /// solve's smoothing; `start` says where).
    #[serde(default)]
    pub mix_eps: f64,
    /// Half-width (geopotential m) over which the solution's US76 layer corners are rounded
    /// (0: the standard exactly; a cold solve's corner-rounded candidate, `start` says so).
    #[serde(default)]
    pub corner_smoothing_m: f64,
    /// How the solve started: "warm", or "cold (...)" saying the path ("atlas:K": continued from
    /// entry K of the solution atlas, `ghv_core::ocp::atlas`; "atlas:K, finished one parameter
    /// group at a time": its straight path stalled near the goal) and the exact symmetry
    /// (rotation about the polar axis, hemisphere mirror) it went through.
    pub start: String,
    /// Wall time of the solve (ms).
    pub solve_time_ms: f64,
    /// Grid intervals M.
    pub intervals: usize,
    /// Largest |dH/dalpha| over interior-alpha nodes (optimality check).
    pub max_abs_dh_dalpha: f64,
    /// Derivatives of the final weight with respect to the scenario's inputs, from the
    /// solution's multipliers ([`Sensitivities`]).
    pub sensitivities: Sensitivities,
    /// The extremal families solved by [`Planner::solve_extremals`] (`ghv solve
    /// --all-extremals`), this solution the best of them; `None` (and absent from the JSON)
    /// for a plain solve.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub extremals: Option<Vec<Extremal>>,
    /// Histories over the nodes.
    pub histories: Histories,
    /// The solver's node vectors (nondimensional), for warm starts.
    #[serde(skip)]
    pub nodes: Vec<[f64; ghv_core::ocp::NY]>,
    /// The scenario parameters solved (nondimensional).
    #[serde(skip)]
    pub params: Option<Params>,
    /// Where the nodes lie in scaled time.
    #[serde(skip)]
    pub grid: Grid,
}

/// One extremal family of a scenario as [`Planner::solve_extremals`] reports it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Extremal {
    /// The family: "default" (the scenario's solve), "upright" (|bank| <= 90 deg imposed),
    /// "released from upright" (the upright extremal continued back to the scenario's limit),
    /// "dive-first" and "climb-first" (high targets: solved from an initial flight path
    /// [`DIVE_CLIMB_SEED_DEG`] below / above the scenario's, then continued to it).
    pub family: String,
    /// The solve converged.
    pub converged: bool,
    /// Final weight (lb), when converged.
    pub final_weight_lb: Option<f64>,
    /// Final time (s), when converged.
    pub final_time_s: Option<f64>,
    /// Largest |bank| over the nodes (deg), when converged.
    pub max_bank_deg: Option<f64>,
    /// How far the extremal descends below its initial altitude (ft, 0 for a climb from the
    /// start), when converged: tells a dive-first arc from a climb-first one.
    pub dive_ft: Option<f64>,
    /// How it was solved (the `start` of its solution), or why it failed.
    pub start: String,
    /// Newton iterations it took (0 when it failed before any were counted).
    pub newton_iterations: usize,
    /// A solution of the scenario's own problem (its bank limit at most as tight as the
    /// scenario's): a candidate for the best. "upright" is one only when the scenario's limit
    /// is 90 deg or looser, which is always the case when it is tried.
    pub feasible: bool,
    /// This family's solution is the one returned.
    pub best: bool,
}

impl Extremal {
    fn of(family: &str, r: &Result<Solution, PlanError>) -> Self {
        match r {
            Ok(s) => Extremal {
                family: family.into(),
                converged: true,
                final_weight_lb: Some(s.final_weight_lb),
                final_time_s: Some(s.final_time_s),
                max_bank_deg: Some(s.max_bank_deg),
                dive_ft: Some(s.dive_ft()),
                start: s.start.clone(),
                newton_iterations: s.newton_iterations,
                feasible: true,
                best: false,
            },
            Err(e) => Extremal {
                family: family.into(),
                converged: false,
                final_weight_lb: None,
                final_time_s: None,
                max_bank_deg: None,
                dive_ft: None,
                start: e.to_string(),
                newton_iterations: match e {
                    PlanError::NotConverged { iterations, .. } => *iterations,
                    _ => 0,
                },
                feasible: false,
                best: false,
            },
        }
    }
}

/// The bank limit of the upright family (deg).
pub const UPRIGHT_BANK_DEG: f64 = 90.0;

/// Targets at least this high (ft) get the "dive-first" and "climb-first" families of
/// [`Planner::solve_extremals`]: climbing far, an ascent may first dive to denser air (more
/// thrust) or climb at once.
pub const DIVE_CLIMB_MIN_TARGET_FT: f64 = 180_000.0;

/// The initial flight-path offset (deg) the dive-first / climb-first families are seeded
/// from: the scenario solved with its initial flight path this much lower / higher, then
/// continued back to its own.
pub const DIVE_CLIMB_SEED_DEG: f64 = 3.0;

impl Solution {
    /// How far the solution descends below its initial altitude (ft; 0 when it never does).
    pub fn dive_ft(&self) -> f64 {
        match self.histories.get("altitude_ft").map(|h| h.as_slice()) {
            Some([h0, rest @ ..]) => rest.iter().fold(0.0f64, |d, h| d.max(h0 - h)),
            _ => 0.0,
        }
    }
}

/// Derivatives of the final weight (lb) of the optimum with respect to the scenario's inputs
/// in interface units, from the solution's multipliers (`ghv_core::ocp::sensitivity`): the
/// costates at t0 for the initial state, nu for the targets, the adjoint integral of
/// dH/dtheta for the model factors. Initial speed and flight path are in the scenario's
/// velocity frame; with the default heading (the launch azimuth of the target inclination) the
/// target inclination moves the initial heading too, and its derivative includes that.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Sensitivities {
    /// d W_f / d initial altitude (lb/ft).
    pub initial_altitude_lb_per_ft: f64,
    /// d W_f / d initial speed (lb per ft/s).
    pub initial_speed_lb_per_ft_s: f64,
    /// d W_f / d initial flight-path angle (lb/deg).
    pub initial_flight_path_lb_per_deg: f64,
    /// d W_f / d initial weight (lb/lb).
    pub initial_weight_lb_per_lb: f64,
    /// d W_f / d target altitude (lb/ft).
    pub target_altitude_lb_per_ft: f64,
    /// d W_f / d target inertial speed (lb per ft/s).
    pub target_speed_lb_per_ft_s: f64,
    /// d W_f / d target inclination (lb/deg).
    pub target_inclination_lb_per_deg: f64,
    /// d W_f / d target flight-path angle (lb/deg).
    pub target_flight_path_lb_per_deg: f64,
    /// d W_f / d density factor (lb per unit factor).
    pub density_factor_lb: f64,
    /// d W_f / d thrust factor (lb per unit factor).
    pub thrust_factor_lb: f64,
    /// d W_f / d CL0 factor (lb per unit factor).
    pub cl0_factor_lb: f64,
}

impl Sensitivities {
    /// (JSON key, value) pairs in the order of the fields.
    pub fn items(&self) -> [(&'static str, f64); 11] {
        [
            (
                "initial_altitude_lb_per_ft",
                self.initial_altitude_lb_per_ft,
            ),
            ("initial_speed_lb_per_ft_s", self.initial_speed_lb_per_ft_s),
            (
                "initial_flight_path_lb_per_deg",
                self.initial_flight_path_lb_per_deg,
            ),
            ("initial_weight_lb_per_lb", self.initial_weight_lb_per_lb),
            ("target_altitude_lb_per_ft", self.target_altitude_lb_per_ft),
            ("target_speed_lb_per_ft_s", self.target_speed_lb_per_ft_s),
            (
                "target_inclination_lb_per_deg",
                self.target_inclination_lb_per_deg,
            ),
            (
                "target_flight_path_lb_per_deg",
                self.target_flight_path_lb_per_deg,
            ),
            ("density_factor_lb", self.density_factor_lb),
            ("thrust_factor_lb", self.thrust_factor_lb),
            ("cl0_factor_lb", self.cl0_factor_lb),
        ]
    }
}

/// How one input of [`Sensitivities`] moves the problem.
#[derive(Clone, Copy)]
enum Move {
    /// A field of the guidance configuration (the initial state or the target).
    Config(fn(&mut crate::GuidanceConfig, f64)),
    /// The initial weight (lb), as the initial mass at unchanged scales.
    Weight,
    /// A model factor: density, thrust, CL0.
    Factor(usize),
}

/// The inputs in the order of [`Sensitivities::items`], each with the step of its linear tf
/// response.
const MOVES: [(Move, f64); 11] = [
    (Move::Config(|c, e| c.initial_altitude_ft += e), 10.0),
    (Move::Config(|c, e| c.initial_speed_ft_s += e), 0.1),
    (Move::Config(|c, e| c.initial_flight_path_deg += e), 1e-3),
    (Move::Weight, 10.0),
    (Move::Config(|c, e| c.target_altitude_ft += e), 10.0),
    (Move::Config(|c, e| c.target_speed_ft_s += e), 0.1),
    (Move::Config(|c, e| c.target_inclination_deg += e), 1e-3),
    (Move::Config(|c, e| c.target_flight_path_deg += e), 1e-3),
    (Move::Factor(0), 1e-3),
    (Move::Factor(1), 1e-3),
    (Move::Factor(2), 1e-3),
];

/// The models with factor `j` (density, thrust, CL0) moved by `e`, built directly (a step may
/// leave the `[model]` input range, not the models').
fn factor_moved(set: &ModelSet, j: usize, e: f64) -> ModelSet {
    let mut m = set.clone();
    match j {
        0 => m.atmosphere.density_factor += e,
        1 => m.engine.thrust_factor += e,
        _ => m.aero.cl0_factor += e,
    }
    m
}

/// The sensitivities of the converged solution in `ws` (see [`Sensitivities`] and
/// `ghv_core::ocp::sensitivity`): explicit terms (P(t0) . dx0/dc, nu . dPsi/dc, the adjoint
/// integral) plus H_bar dtf/dc, the term of the discrete problem's final-time condition.
/// The adjoint sum weighs each interval by its step on the solution's grid.
///
/// The initial state x0 is a closed-form function of the interface inputs (position and
/// velocity from altitude, speed, angles; the Earth-relative conversion; the launch azimuth);
/// its partials dx0/dc come from central differences of that map (steps below), whose error
/// (rounding over the step, about 1e-10 relative) is far below the solve's. The model factors
/// enter the equations of motion linearly (density scales q-bar, thrust and fuel flow; the
/// thrust factor thrust and fuel flow; the CL0 factor C_L and through it C_A and C_N), so
/// df/dtheta is the central secant over a half-unit step, exact for an affine dependence up to
/// rounding (a test checks the linearity).
#[allow(clippy::too_many_arguments)]
fn sensitivities(
    ws: &mut AscentWorkspace<CAP>,
    set: &ModelSet,
    sc: &Scenario,
    goal: &Params,
    env: &Environment,
    settings: &OcpSettings,
    nodes: &[[f64; ghv_core::ocp::NY]],
) -> Result<Sensitivities, PlanError> {
    let cfg = sc.guidance_config()?;
    let w0 = env.scales.weight0_lb;
    let y0 = &nodes[0];
    let p0: [f64; 7] = core::array::from_fn(|i| y0[7 + i]);
    // P(t0) . dx0/dc by central differences of the interface-to-x0 map.
    let x0_of = |c: &crate::GuidanceConfig| -> Result<[f64; 7], PlanError> {
        let (p, _) = c.params().map_err(crate::ScenarioError::from)?;
        Ok(p.initial_state()?)
    };
    let dx0 = |step: f64, set_q: fn(&mut crate::GuidanceConfig, f64)| {
        let (mut a, mut b) = (cfg, cfg);
        set_q(&mut a, step);
        set_q(&mut b, -step);
        let (xa, xb) = (x0_of(&a)?, x0_of(&b)?);
        Ok::<f64, PlanError>((0..7).map(|i| p0[i] * (xa[i] - xb[i]) / (2.0 * step)).sum())
    };
    let d_alt = dx0(1.0, |c, e| c.initial_altitude_ft += e)?;
    let d_speed = dx0(1e-2, |c, e| c.initial_speed_ft_s += e)?;
    let d_fpa = dx0(1e-5, |c, e| c.initial_flight_path_deg += e)?;
    let d_heading_incl = dx0(1e-5, |c, e| c.target_inclination_deg += e)?;
    let yf: [f64; ghv_core::ocp::NY] = nodes[nodes.len() - 1];
    let g = ghv_core::ocp::target_gradient(&goal.target, &yf);
    // Model factors: the adjoint integral with df/dtheta from the factor-perturbed models.
    let f0 = set.factors();
    let steps = [
        0.5 * f0.density_factor,
        0.5 * f0.thrust_factor,
        0.5 * f0.cl0_factor.abs().max(1.0),
    ];
    let plus: Vec<ModelSet> = (0..3).map(|j| factor_moved(set, j, steps[j])).collect();
    let minus: Vec<ModelSet> = (0..3).map(|j| factor_moved(set, j, -steps[j])).collect();
    let models = set.models();
    let throttle = settings.throttle;
    let hints: Vec<f64> = ws.controls[..nodes.len()].iter().map(|c| c.roll).collect();
    let node_vecs: Vec<ghv_core::ocp::Node> = nodes
        .iter()
        .map(|n| ghv_core::ocp::Node::from_column_slice(n))
        .collect();
    let (factors, h_bar) = ghv_core::ocp::adjoint_integral::<3>(&node_vecs, ws.grid, |k, x, p| {
        let hint = hints.get(k).copied().unwrap_or(0.0);
        let sol = optimal_control(&models, env, settings, x, p, hint)?;
        let u = Control {
            alpha: sol.alpha,
            roll: sol.roll,
        };
        let (f, _) = state_derivative(&models, env, x, &u, throttle)?;
        let mut out = [[0.0; 7]; 3];
        for j in 0..3 {
            let (fa, _) = state_derivative(&plus[j].models(), env, x, &u, throttle)?;
            let (fb, _) = state_derivative(&minus[j].models(), env, x, &u, throttle)?;
            for i in 0..7 {
                out[j][i] = (fa[i] - fb[i]) / (2.0 * steps[j]);
            }
        }
        Ok((f, out))
    })?;
    let per_deg = 1.0 / DEG;
    // The explicit terms, d W_f / d c at fixed tf (lb per interface unit).
    let explicit = [
        w0 * d_alt,
        w0 * d_speed,
        w0 * d_fpa,
        // W_f = W0 m_f and the dynamics depend on the mass only through m W0: d W_f / d W0 is
        // Pm(t0).
        p0[6],
        w0 * g[0] / R0_FT,
        w0 * g[1] / ghv_core::units::speed_unit_ft_s(),
        w0 * (g[2] * per_deg + d_heading_incl),
        w0 * g[3] * per_deg,
        w0 * factors[0],
        w0 * factors[1],
        w0 * factors[2],
    ];
    // The final-time term H_bar dtf/dc, dtf/dc from the linear response of the solved system.
    let m = nodes.len() - 1;
    ws.m = m;
    for (k, n) in node_vecs.iter().enumerate() {
        ws.nodes[k] = *n;
    }
    // One factorization of the solved problem's Jacobian serves every moved problem. The
    // chord step is linear in the residual, so subtracting the solved problem's own step
    // cancels the solution's residual exactly: a forward difference (the steps are small,
    // and the term is ~1 % of a derivative). The initial state's and the target's moves
    // change only the boundary residuals, whose step needs no sweep: 4 residual sweeps (the
    // solved problem's and the three factors') instead of 12.
    let solved = goal.ascent(models, env.scales, settings)?;
    ws.factor_linear_response(&solved)?;
    let dtf0 = ws.linear_tf_step(&solved)?;
    let mut out = [0.0; 11];
    for (i, &(mv, e)) in MOVES.iter().enumerate() {
        let moved;
        let a = match mv {
            Move::Config(set_q) => {
                let mut c = cfg;
                set_q(&mut c, e);
                let (p, _) = c.params().map_err(crate::ScenarioError::from)?;
                p.ascent(models, env.scales, settings)?
            }
            Move::Weight => {
                let mut a = solved;
                a.x0[6] += e / w0;
                a
            }
            Move::Factor(j) => {
                moved = factor_moved(set, j, e);
                goal.ascent(moved.models(), env.scales, settings)?
            }
        };
        let dtf_dc = ws.linear_tf_change(&solved, &a, dtf0)? / e;
        // Nondimensional mass per unit c; the weight's row is already per lb.
        let scale = if matches!(mv, Move::Weight) { 1.0 } else { w0 };
        out[i] = explicit[i] + scale * h_bar * dtf_dc;
    }
    Ok(Sensitivities {
        initial_altitude_lb_per_ft: out[0],
        initial_speed_lb_per_ft_s: out[1],
        initial_flight_path_lb_per_deg: out[2],
        initial_weight_lb_per_lb: out[3],
        target_altitude_lb_per_ft: out[4],
        target_speed_lb_per_ft_s: out[5],
        target_inclination_lb_per_deg: out[6],
        target_flight_path_lb_per_deg: out[7],
        density_factor_lb: out[8],
        thrust_factor_lb: out[9],
        cl0_factor_lb: out[10],
    })
}

/// The start note of a solution that keeps relaxed switches: at how many of its interval
/// controls two maxima of H are blended (weight above 1e-6) with `mix_eps`.
fn relaxed_note(controls: &[ControlSolution], mix_eps: f64) -> String {
    let n = controls.iter().filter(|c| c.mix > 1e-6).count();
    format!(", switches relaxed at {n} midpoints (mix_eps {mix_eps:e})")
}

/// What a solve path hands to [`Planner::finish`].
struct Done {
    last: BvpReport,
    iterations: usize,
    steps: usize,
    start: String,
    elapsed_ms: f64,
    max_roll: f64,
    mix_eps: f64,
}

/// The layer-corner widths (m) a cold solve's exact polish steps through where it stalls
/// ([`Planner::cold_smoothed_first`]); the solution is returned on the last.
pub const COLD_CORNER_LADDER_M: [f64; 3] = [100.0, 10.0, 1.0];

/// Newton-iteration budget of the exact-switch cold path that a relaxed or corner-rounded
/// candidate of [`Planner::cold_smoothed_first`] is checked against: the cold solve's own
/// ([`ColdStartSettings::max_newton_iterations`]), so where the exact path converged before the
/// relaxed first stage, its extremal is still found (envelope draw 27 of seed 99: the relaxed
/// candidate is 7,179 lb lighter than the whole chain's extremal, found after 4,229 iterations;
/// with 2,000 it was missed). Within the cold solve's budget ([`COLD_BUDGET_ITERATIONS`]),
/// so by default the check gets what the first path left of 600; `--all-extremals` gives it
/// this whole cap ([`EXTREMAL_FAMILY_ITERATIONS`]).
pub const COLD_EXACT_RETRY_ITERATIONS: usize = 5_000;

/// Newton-iteration budget of a whole cold solve ([`Planner::max_newton_iterations`],
/// `[solver] max_newton_iterations`): every cold path, polish and the candidate check draw
/// from it, so a target no path reaches fails after at most this many (~0.6-0.9 s at
/// M = 100 on the 2-core machine, 1.0-1.8 ms an iteration). The reversal grid's and a kept
/// candidate's re-solves come after it, within their own Newton caps; a bank-limited solve
/// whose limit's continuation stalls solves the limited problem cold again, with a budget of
/// its own ([`Planner::relaxed_bank_limit`]).
pub const COLD_BUDGET_ITERATIONS: usize = 600;

/// The cold budget of each family of [`Planner::solve_extremals`], which searches the
/// families exhaustively: the first path and the candidate check each get their own full caps
/// ([`ColdStartSettings::max_newton_iterations`], [`COLD_EXACT_RETRY_ITERATIONS`]), as before
/// the budget.
pub const EXTREMAL_FAMILY_ITERATIONS: usize = 10_000;

/// The end tolerance (`max |E|`) of an atlas try in the first stage of
/// [`Planner::two_stage`] ([`ColdStartSettings::atlas_end_tol_residual`]): its solution only
/// starts the exact models' polish, which converges from there in as many iterations as from
/// the stage's exact root (the models' difference dominates its first residual, 2e-2-5e-2).
pub const FIRST_STAGE_END_TOL_RESIDUAL: f64 = 1e-4;

/// Relative final-mass margin within which the exact-switch path's solution is preferred to a
/// candidate of [`Planner::near_exact`] (5e-5, ~11 lb: above the differences that the grid,
/// M = 100 against 200, and the relaxation make on one family, 1.7-6.2 lb over the envelope
/// draws; far below the 460-7,200 lb between families seen).
pub const CANDIDATE_MARGIN: f64 = 5e-5;

/// A near-exact solution of [`Planner::near_exact`] with what re-evaluates it.
struct Candidate {
    outcome: ColdOutcome,
    models: ModelSet,
    settings: OcpSettings,
    /// Its nodes (on the planner's grid, `Planner::grid`).
    nodes: Vec<ghv_core::ocp::Node>,
}

/// How [`Planner::two_stage`] ended.
enum Stage {
    /// Both stages converged: the report and the start string.
    Polished(ColdStartReport, String),
    /// The first stage converged, Newton on the exact models did not: the first stage's
    /// report, its start string and its nodes.
    PolishStalled(ColdStartReport, String, Vec<ghv_core::ocp::Node>),
    /// The first stage did not converge after these Newton iterations.
    Failed(usize),
}

/// What [`Planner::cold_smoothed_first`] ended with.
struct ColdOutcome {
    report: ColdStartReport,
    start: String,
    /// The switch smoothing kept (0: exact switches).
    mix_eps: f64,
    /// The layer corners' rounding kept (m; 0: the models' own).
    corner_m: f64,
}

impl ColdOutcome {
    /// A solution of the problem as posed.
    fn exact(report: ColdStartReport, start: String) -> Self {
        Self {
            report,
            start,
            mix_eps: 0.0,
            corner_m: 0.0,
        }
    }
}

/// Owns the models and the workspace; reuse it for many solves.
pub struct Planner {
    ws: Box<AscentWorkspace<CAP>>,
    /// The planning models.
    pub models: ModelSet,
    /// Continuation settings of cold starts.
    pub continuation: ContinuationSettings,
    /// Print every continuation step to stderr.
    pub verbose: bool,
    /// Where the nodes lie in scaled time (the grid stays fixed for a solve and its
    /// refinements; `Grid::Uniform` by default).
    pub grid: Grid,
    /// Newton-iteration budget of the exact-switch path that a relaxed or corner-rounded
    /// candidate is checked against ([`COLD_EXACT_RETRY_ITERATIONS`] by default; 0: no check,
    /// the candidate is returned).
    pub exact_retry_iterations: usize,
    /// Re-solve a solution on the uniform grid whose roll reverses inside an interval on a grid
    /// clustered there ([`Planner::cluster_reversals`]; true by default).
    pub cluster_reversals: bool,
    /// Newton-iteration budget of a cold solve ([`COLD_BUDGET_ITERATIONS`] by default; the
    /// scenario's `[solver] max_newton_iterations` wins).
    pub max_newton_iterations: usize,
    /// The budget of the solve under way and what is left of it.
    budget: usize,
    left: usize,
    /// The last cold path's failure in the solve under way (with the furthest path's link and
    /// reach): what a spent budget reports.
    last_failure: Option<PlanError>,
}

impl Default for Planner {
    fn default() -> Self {
        Self::new()
    }
}

impl Planner {
    /// A planner with the nominal models (US76, GHAME fits, no wind).
    pub fn new() -> Self {
        Self {
            ws: AscentWorkspace::new_boxed(),
            models: ModelSet::default(),
            continuation: ContinuationSettings::default(),
            verbose: false,
            grid: Grid::Uniform,
            exact_retry_iterations: COLD_EXACT_RETRY_ITERATIONS,
            cluster_reversals: true,
            max_newton_iterations: COLD_BUDGET_ITERATIONS,
            budget: COLD_BUDGET_ITERATIONS,
            left: COLD_BUDGET_ITERATIONS,
            last_failure: None,
        }
    }

    /// Solves a scenario: cold (from nothing but the scenario) or warm from a previous solution
    /// (a neighbouring scenario: continuation from its parameters to these).
    pub fn solve(&mut self, sc: &Scenario, warm: Option<&Solution>) -> Result<Solution, PlanError> {
        let t0 = std::time::Instant::now();
        let (goal, scales) = scenario_params(sc)?;
        self.budget = sc
            .solver
            .max_newton_iterations
            .unwrap_or(self.max_newton_iterations);
        self.left = self.budget;
        self.last_failure = None;
        // The scenario's `[model]` factors on the planner's models (the truth's path too).
        let mut set = self.planning_models(sc)?;
        let base = OcpSettings::for_models(&set.models());
        // The bank limit: a warm start solves with it directly (its previous solution is
        // expected to have it); a cold solve finds the unconstrained optimum first and then
        // continues the limit onto it (below).
        let max_roll = sc.constraints.max_roll()?;
        let limited = max_roll < core::f64::consts::PI;
        // A bank-limited solve may end relaxed (`relaxed_bank_limit`); a warm start from it
        // keeps the same smoothing.
        let warm_mix = if limited { BANK_LIMIT_MIX_EPS } else { 0.0 };
        let warm_base = OcpSettings {
            max_roll,
            mix_eps: warm_mix,
            ..base
        };
        let mut mix_eps = warm_mix;
        // Necessary conditions first (milliseconds): a target no solution can reach is refused
        // with the condition and its margin instead of a failed continuation.
        let reach = check_reachable(
            &set.models(),
            base.throttle,
            &goal,
            &FeasibilitySettings::default(),
        )?;
        if let Some(why) = reach.verdict {
            return Err(PlanError::Infeasible(why));
        }
        let (iterations, steps, last, start) = match warm.and_then(|w| w.params.map(|p| (w, p))) {
            Some((w, wp)) => {
                // Without an explicit grid a warm start keeps the previous solution's (which
                // a cold solve may have refined); where it stalls, the same path runs again on
                // grids twice as fine, as in a cold solve (`solve_cold`).
                let m = sc.solver.nodes.unwrap_or(w.nodes.len().saturating_sub(1));
                let m_max = sc
                    .solver
                    .max_nodes
                    .unwrap_or(2 * m)
                    .clamp(m, crate::MAX_INTERVALS.max(m));
                let cs = self.continuation;
                // The same control definition as a cold solve: the planar roll regularization
                // of the goal (and of the previous solution) blended along the path.
                let (r0, r1) = (goal_eps_roll(&wp), goal_eps_roll(&goal));
                let mut grid = m;
                let mut its = 0;
                let c = loop {
                    self.ws.grid = self.grid;
                    self.ws.load_on(&w.nodes, None, w.grid, grid)?;
                    let models = set.models();
                    let mut c = self.ws.continuation(
                        |s| {
                            let mut b = warm_base;
                            b.eps_roll = r0 + s * (r1 - r0);
                            Params::blend(&wp, &goal, s).ascent(models, scales, &b)
                        },
                        &cs,
                        |_, _, _| {},
                    )?;
                    its += c.newton_iterations;
                    c.newton_iterations = its;
                    if c.converged() || 2 * grid > m_max {
                        break c;
                    }
                    grid *= 2;
                };
                if !c.converged() {
                    return Err(PlanError::NotConverged {
                        status: format!("{:?}", c.last.status),
                        iterations: c.newton_iterations,
                        link: "warm start".into(),
                        reached: c.reached,
                        reason: c.status.to_string(),
                    });
                }
                (c.newton_iterations, c.steps, c.last, "warm".to_string())
            }
            None => {
                let out = match self.cold_smoothed_first(&set, scales, &base, &goal, sc) {
                    Ok(out) => out,
                    Err(e) => return Err(self.budget_note(e)),
                };
                let r = out.report;
                let (mut its, mut steps, mut last) = (r.newton_iterations, r.steps, r.last);
                let mut start = out.start;
                mix_eps = out.mix_eps;
                if out.corner_m > 0.0 {
                    // The solution is one of these models' (see `cold_smoothed_first`).
                    set.atmosphere.corner_smoothing_m = out.corner_m;
                }
                if limited {
                    match self.bank_limit(&set, &goal, scales, &base, max_roll) {
                        Ok(c) => {
                            its += c.newton_iterations;
                            steps += c.steps;
                            last = c.last;
                        }
                        Err(PlanError::NotConverged { .. }) => {
                            // A second cold solve (of the limited problem), with its own budget.
                            self.left = self.budget;
                            let (r2, s2, mix) = self
                                .relaxed_bank_limit(&set, scales, &base, max_roll, &goal, sc)
                                .map_err(|e| self.budget_note(e))?;
                            its += r2.newton_iterations;
                            steps += r2.steps;
                            last = r2.last;
                            start = s2;
                            mix_eps = mix;
                        }
                        Err(e) => return Err(self.budget_note(e)),
                    }
                }
                (its, steps, last, start)
            }
        };
        let elapsed = t0.elapsed().as_secs_f64() * 1e3;
        let done = Done {
            last,
            iterations,
            steps,
            start,
            elapsed_ms: elapsed,
            max_roll,
            mix_eps,
        };
        self.finish(&set, sc, &goal, scales, done)
    }

    /// The solution in the workspace summarized, with its sensitivities and the solve's figures.
    fn finish(
        &mut self,
        set: &ModelSet,
        sc: &Scenario,
        goal: &Params,
        scales: Scales,
        mut done: Done,
    ) -> Result<Solution, PlanError> {
        let m = self.ws.m;
        let env = Environment {
            scales,
            omega: goal.omega,
        };
        let settings = OcpSettings {
            mix_eps: done.mix_eps,
            ..control_settings(goal, done.max_roll, &set.models())
        };
        let regrid = sc.solver.reversal_grid != Some(false);
        if let Some((r, note)) = self.cluster_reversals(set, goal, scales, &settings, regrid)? {
            done.iterations += r.iterations;
            done.last = r;
            done.start.push_str(&note);
        }
        let mut corrected = false;
        if sc.solver.deferred_correction == Some(true) {
            let t0 = std::time::Instant::now();
            let a = goal.ascent(set.models(), scales, &settings)?;
            let r = self
                .ws
                .deferred_correction(&a, &ghv_core::ocp::default_bvp_settings())?;
            self.log_solve("deferred correction", &r);
            done.iterations += r.iterations;
            done.elapsed_ms += t0.elapsed().as_secs_f64() * 1e3;
            if r.converged() {
                corrected = true;
                done.last = r;
            } else {
                done.start.push_str(&format!(
                    "; deferred correction not converged ({:?})",
                    r.status
                ));
            }
        }
        let mut sol = self.summarize(set, sc, goal, scales, m, &done.last, done.max_roll)?;
        sol.corrected = corrected;
        sol.mix_eps = done.mix_eps;
        sol.sensitivities =
            sensitivities(&mut self.ws, set, sc, goal, &env, &settings, &sol.nodes)?;
        sol.newton_iterations = done.iterations;
        sol.continuation_steps = done.steps;
        sol.start = done.start;
        sol.solve_time_ms = done.elapsed_ms;
        Ok(sol)
    }

    /// Where the solution on the uniform grid reverses its roll inside an interval
    /// ([`reversals`], which the midpoint rule does not resolve: the RK4 re-flight of the
    /// solution's control law misses by 0.05-2 kft), the solution re-solved on a grid clustered
    /// at those reversals ([`clustered_grid`]): the Newton solve's report and the start note.
    /// `None` (the workspace as it was) where there is none, the grid is not uniform, the
    /// planner or the scenario (`regrid`: `[solver] reversal_grid`) turns it off, or the
    /// clustered solve does not converge.
    fn cluster_reversals(
        &mut self,
        set: &ModelSet,
        goal: &Params,
        scales: Scales,
        settings: &OcpSettings,
        regrid: bool,
    ) -> Result<Option<(BvpReport, String)>, PlanError> {
        let m = self.ws.m;
        if !(self.cluster_reversals && regrid && self.ws.grid.is_uniform()) || m < 4 {
            return Ok(None);
        }
        let peaks = reversals(&self.ws.controls[..m]);
        if peaks.is_empty() {
            return Ok(None);
        }
        let (nodes, controls) = (
            self.ws.nodes[..=m].to_vec(),
            self.ws.controls[..=m].to_vec(),
        );
        // Both reversals refined, else the largest alone; each the whole refinement at once,
        // else in thirds (a continuation in the grid, each step from the last one's solution:
        // a sharp reversal's resampled start can stall Newton). The first to reach the whole
        // refinement is kept, else the deepest partial one.
        let mut kept: Option<(f64, usize, Grid, Vec<ghv_core::ocp::Node>)> = None;
        let mut iterations = 0;
        'zones: for zones in (1..=peaks.len()).rev() {
            for ladder in [&[1.0][..], &[1.0 / 3.0, 2.0 / 3.0, 1.0]] {
                self.load_uniform(&nodes, &controls)?;
                for &f in ladder {
                    // Zones that overlap too deeply for a valid grid: not these zones.
                    let Ok(grid) = clustered_grid(&peaks[..zones], f) else {
                        continue 'zones;
                    };
                    let (from, before) = (self.ws.grid, self.ws.nodes[..=m].to_vec());
                    self.ws.grid = grid;
                    self.ws.load_on(&before, None, from, m)?;
                    let p = self.polish(set, goal, scales, settings, "reversal grid", false)?;
                    iterations += p.iterations;
                    if !p.converged() {
                        break;
                    }
                    if kept.as_ref().is_none_or(|k| f > k.0) {
                        kept = Some((f, zones, grid, self.ws.nodes[..=m].to_vec()));
                    }
                }
                if kept.as_ref().is_some_and(|k| k.0 == 1.0) {
                    break 'zones;
                }
            }
        }
        let Some((f, zones, grid, kept_nodes)) = kept else {
            self.load_uniform(&nodes, &controls)?;
            return Ok(None);
        };
        // The kept solution back in the workspace, its controls re-evaluated by a solve.
        self.ws.grid = grid;
        self.ws.load_on(&kept_nodes, None, grid, m)?;
        let mut r = self.polish(set, goal, scales, settings, "reversal grid", false)?;
        iterations += r.iterations;
        if !r.converged() {
            self.load_uniform(&nodes, &controls)?;
            return Ok(None);
        }
        r.iterations = iterations;
        let at: Vec<String> = peaks[..zones]
            .iter()
            .map(|p| format!("{:.3}", p.tau))
            .collect();
        Ok(Some((
            r,
            format!(
                "; re-solved on a grid clustered at its roll reversals (t / tf = {}{})",
                at.join(", "),
                if f < 1.0 {
                    format!(", {f:.2} of the refinement")
                } else {
                    String::new()
                }
            ),
        )))
    }

    /// A solution on the uniform grid (its nodes and controls) back in the workspace.
    fn load_uniform(
        &mut self,
        nodes: &[ghv_core::ocp::Node],
        controls: &[ControlSolution],
    ) -> Result<(), PlanError> {
        self.ws.grid = Grid::Uniform;
        self.ws
            .load_on(nodes, Some(controls), Grid::Uniform, nodes.len() - 1)?;
        Ok(())
    }

    /// The scenario's extremal families, each solved from its own start, all reported
    /// ([`Solution::extremals`]) and the best (heaviest final weight among the converged
    /// solutions of the scenario's own problem) returned (`ghv solve --all-extremals`):
    /// - "default": the scenario solved as [`Planner::solve`] does (cold);
    /// - where the default banks past [`UPRIGHT_BANK_DEG`] and the scenario's own limit allows
    ///   that: "upright", the scenario with |bank| <= 90 deg (a feasible point of the
    ///   scenario's problem, at least as light as its optimum), and "released from upright",
    ///   that extremal continued back to the scenario's limit ([`Planner::release_limit`]),
    ///   which may end on another rolled extremal than the default's;
    /// - for targets at least [`DIVE_CLIMB_MIN_TARGET_FT`] high: "dive-first" and
    ///   "climb-first", the scenario solved (cold) with its initial flight path
    ///   [`DIVE_CLIMB_SEED_DEG`] lower / higher, where the optimum dives / climbs at once, then
    ///   continued back to the scenario ([`Planner::solve`] warm from it).
    ///
    /// The families are tried in that order; a failed one is reported (converged false, the
    /// reason in `start`). An error only when no family converged (the default's).
    pub fn solve_extremals(&mut self, sc: &Scenario) -> Result<Solution, PlanError> {
        // The exhaustive search: each family within [`EXTREMAL_FAMILY_ITERATIONS`] (unless the
        // scenario sets its own budget).
        let own = self.max_newton_iterations;
        self.max_newton_iterations = own.max(EXTREMAL_FAMILY_ITERATIONS);
        let out = self.extremals(sc);
        self.max_newton_iterations = own;
        out
    }

    fn extremals(&mut self, sc: &Scenario) -> Result<Solution, PlanError> {
        let t0 = std::time::Instant::now();
        let default = self.solve(sc, None);
        if let Err(PlanError::Scenario(_) | PlanError::Infeasible(_)) = default {
            return default;
        }
        let mut found: Vec<(Extremal, Option<Solution>)> = vec![(
            Extremal::of("default", &default),
            default.as_ref().ok().cloned(),
        )];
        let own_roll = sc.constraints.max_roll()?;
        let rolls_past = default
            .as_ref()
            .map_or(true, |s| s.max_bank_deg > UPRIGHT_BANK_DEG + 1e-9);
        if rolls_past && own_roll > UPRIGHT_BANK_DEG / DEG {
            let mut up_sc = sc.clone();
            up_sc.constraints.max_bank_deg = Some(UPRIGHT_BANK_DEG);
            let upright = self.solve(&up_sc, None);
            found.push((
                Extremal::of("upright", &upright),
                upright.as_ref().ok().cloned(),
            ));
            if let Ok(up) = &upright {
                let released = self.release_limit(sc, up);
                found.push((
                    Extremal::of("released from upright", &released),
                    released.ok(),
                ));
            }
        }
        if sc.target.altitude_ft >= DIVE_CLIMB_MIN_TARGET_FT {
            for (family, sign) in [("dive-first", -1.0), ("climb-first", 1.0)] {
                let r = self.seeded_by_flight_path(sc, sign * DIVE_CLIMB_SEED_DEG);
                found.push((Extremal::of(family, &r), r.ok()));
            }
        }
        // The heaviest; an earlier family wins a tie within 1e-6 lb (the same extremal
        // reached again from another start).
        let mut best: Option<(usize, f64)> = None;
        for (k, (e, s)) in found.iter().enumerate() {
            let Some(w) = e.final_weight_lb.filter(|_| e.feasible && s.is_some()) else {
                continue;
            };
            if best.is_none_or(|(_, wb)| w > wb + 1e-6) {
                best = Some((k, w));
            }
        }
        let best = best.map(|(k, _)| k);
        let Some(k) = best else {
            return default;
        };
        found[k].0.best = true;
        let list: Vec<Extremal> = found.iter().map(|(e, _)| e.clone()).collect();
        let mut sol = found
            .swap_remove(k)
            .1
            .ok_or(PlanError::Model(ghv_core::Error::Invalid {
                what: "the best extremal has no solution",
            }))?;
        sol.start = format!("{} [extremal family \"{}\"]", sol.start, list[k].family);
        sol.newton_iterations = list.iter().map(|e| e.newton_iterations).sum();
        sol.solve_time_ms = t0.elapsed().as_secs_f64() * 1e3;
        sol.extremals = Some(list);
        Ok(sol)
    }

    /// The families "dive-first" / "climb-first" of [`Planner::solve_extremals`]: the scenario
    /// solved cold with its initial flight path moved by `offset_deg`, then continued back to
    /// the scenario (a warm [`Planner::solve`]); the Newton iterations of both counted.
    fn seeded_by_flight_path(
        &mut self,
        sc: &Scenario,
        offset_deg: f64,
    ) -> Result<Solution, PlanError> {
        let t0 = std::time::Instant::now();
        let mut seed_sc = sc.clone();
        seed_sc.initial.flight_path_deg += offset_deg;
        let seed = self.solve(&seed_sc, None)?;
        let mut sol = self.solve(sc, Some(&seed))?;
        sol.start = format!(
            "continued from the initial flight path {:+} deg ({}, {} iterations)",
            offset_deg, seed.start, seed.newton_iterations
        );
        sol.newton_iterations += seed.newton_iterations;
        sol.solve_time_ms = t0.elapsed().as_secs_f64() * 1e3;
        Ok(sol)
    }

    /// The family "released from upright" of [`Planner::solve_extremals`]: the upright
    /// solution `up` continued in the bank limit from [`UPRIGHT_BANK_DEG`] to the scenario's
    /// (none: 180 deg), the switches relaxed along the way (`BANK_LIMIT_MIX_EPS`); where that
    /// continuation stalls, one relaxed Newton solve at the scenario's limit straight from `up`.
    /// Then one pure Newton solve (kept if it converges; else the relaxed solution is returned
    /// and its start says so).
    fn release_limit(&mut self, sc: &Scenario, up: &Solution) -> Result<Solution, PlanError> {
        let t0 = std::time::Instant::now();
        let (goal, scales) = scenario_params(sc)?;
        let set = self.planning_models(sc)?;
        let models = set.models();
        let base = OcpSettings::for_models(&models);
        let max_roll = sc.constraints.max_roll()?;
        let from = UPRIGHT_BANK_DEG / DEG;
        let eps_roll = goal_eps_roll(&goal);
        let m = up.nodes.len().saturating_sub(1);
        self.ws.grid = up.grid;
        self.ws.load_on(&up.nodes, None, up.grid, m)?;
        let verbose = self.verbose;
        let c = self.ws.continuation(
            |s| {
                let b = OcpSettings {
                    max_roll: from + s * (max_roll - from),
                    mix_eps: BANK_LIMIT_MIX_EPS,
                    eps_roll,
                    ..base
                };
                goal.ascent(models, scales, &b)
            },
            &self.continuation,
            step_log(verbose, "limit released"),
        )?;
        let mut iterations = c.newton_iterations;
        let mut last = c.last;
        let mut how = String::new();
        if !c.converged() {
            // The limit's continuation crossed a switch it could not follow: one Newton solve
            // at the scenario's limit straight from the upright extremal (relaxed).
            self.ws.load_on(&up.nodes, None, up.grid, m)?;
            let b = OcpSettings {
                max_roll,
                mix_eps: BANK_LIMIT_MIX_EPS,
                eps_roll,
                ..base
            };
            let r = self
                .ws
                .solve(&goal.ascent(models, scales, &b)?, &self.continuation.newton)?;
            iterations += r.iterations;
            if !r.converged() {
                return Err(PlanError::NotConverged {
                    status: format!("{:?}", r.status),
                    iterations,
                    link: "limit released".into(),
                    reached: c.reached,
                    reason: format!("{}; the direct solve did not converge either", c.status),
                });
            }
            last = r;
            how = format!(
                ", in one solve after the limit's continuation stalled at {:.0} deg",
                (from + c.reached * (max_roll - from)) * DEG
            );
        }
        let saved: Vec<ghv_core::ocp::Node> = self.ws.nodes[..=m].to_vec();
        let controls: Vec<ControlSolution> = self.ws.controls[..=m].to_vec();
        let pure = OcpSettings {
            max_roll,
            eps_roll,
            ..base
        };
        let p = self.ws.solve(
            &goal.ascent(models, scales, &pure)?,
            &self.continuation.newton,
        )?;
        iterations += p.iterations;
        let released = format!(
            "released from the upright extremal ({:.0} -> {:.0} deg{how})",
            UPRIGHT_BANK_DEG,
            max_roll * DEG
        );
        let (start, mix_eps) = if p.converged() {
            last = p;
            (released, 0.0)
        } else {
            self.ws.nodes[..=m].copy_from_slice(&saved);
            self.ws.controls[..=m].copy_from_slice(&controls);
            self.ws.reference[..=m].copy_from_slice(&controls);
            (
                format!(
                    "{released}{}",
                    relaxed_note(&controls[..m], BANK_LIMIT_MIX_EPS)
                ),
                BANK_LIMIT_MIX_EPS,
            )
        };
        let done = Done {
            last,
            iterations,
            steps: c.steps,
            start,
            elapsed_ms: t0.elapsed().as_secs_f64() * 1e3,
            max_roll,
            mix_eps,
        };
        self.finish(&set, sc, &goal, scales, done)
    }

    /// The planner's models with the scenario's `[model]` factors applied (they multiply the
    /// planner's own, so a planner built for a perturbed model keeps it).
    pub(crate) fn planning_models(&self, sc: &Scenario) -> Result<ModelSet, PlanError> {
        let own = self.models.factors();
        let factors = crate::models::ModelFactors {
            density_factor: own.density_factor * sc.model.density_factor,
            thrust_factor: own.thrust_factor * sc.model.thrust_factor,
            cl0_factor: own.cl0_factor * sc.model.cl0_factor,
        };
        Ok(self
            .models
            .with_factors(&factors, &MODEL_KEYS)
            .map_err(crate::ScenarioError::from)?)
    }

    /// A cold solve on the smoothed models first ([`ModelSet::smoothed`]: C1 costate equations,
    /// so no continuation step stalls at a layer boundary or a wind knot) with the switches
    /// relaxed ([`COLD_MIX_EPS`]: where two maxima of H nearly tie, their smooth blend, so a
    /// switch of the optimal control moves the residual continuously), then Newton on `set`'s own
    /// models from that solution with the switches exact (the optimum moves by about a pound):
    /// [`Planner::two_stage`]. Where that last solve does not converge, a candidate
    /// ([`Planner::near_exact`]: the switches relaxed, or the layer corners rounded within 1 m)
    /// checked against the exact-switch path ([`Planner::exact_or_candidate`]). Where the first
    /// stage fails, [`Planner::cold`] on `set` itself, as before (the iterations spent are
    /// counted). A set that is already smooth is solved directly.
    fn cold_smoothed_first(
        &mut self,
        set: &ModelSet,
        scales: Scales,
        base: &OcpSettings,
        goal: &Params,
        sc: &Scenario,
    ) -> Result<ColdOutcome, PlanError> {
        let smooth = set.clone().smoothed();
        if smooth.atmosphere == set.atmosphere && smooth.wind == set.wind {
            let (report, start) = self.cold(set, scales, base, goal, sc, None, false)?;
            return Ok(ColdOutcome::exact(report, start));
        }
        let relaxed = OcpSettings {
            mix_eps: COLD_MIX_EPS,
            ..*base
        };
        let spent = match self.two_stage(set, scales, &relaxed, goal, sc, None)? {
            Stage::Polished(r, start) => return Ok(ColdOutcome::exact(r, start)),
            Stage::PolishStalled(r, start, stage) => {
                match self.near_exact(set, goal, scales, &stage, r, start)? {
                    Some(c) => return self.exact_or_candidate(set, scales, base, goal, sc, c),
                    None => r.newton_iterations,
                }
            }
            Stage::Failed(iterations) => iterations,
        };
        let (mut r, start) = self
            .cold(set, scales, base, goal, sc, None, false)
            .map_err(|mut e| {
                if let PlanError::NotConverged { iterations, .. } = &mut e {
                    *iterations += spent;
                }
                e
            })?;
        r.newton_iterations += spent;
        Ok(ColdOutcome::exact(r, start))
    }

    /// A cold solve of `goal` on the smoothed models with `stage` settings (the switches relaxed
    /// or exact; within `budget` Newton iterations, default the cold solve's), then Newton on
    /// `set`'s models with the switches exact from there.
    fn two_stage(
        &mut self,
        set: &ModelSet,
        scales: Scales,
        stage: &OcpSettings,
        goal: &Params,
        sc: &Scenario,
        budget: Option<usize>,
    ) -> Result<Stage, PlanError> {
        let smooth = set.clone().smoothed();
        let (mut r, start) = match self.cold(&smooth, scales, stage, goal, sc, budget, true) {
            Ok(v) => v,
            Err(PlanError::NotConverged { iterations, .. }) => {
                return Ok(Stage::Failed(iterations))
            }
            Err(e) => return Err(e),
        };
        let m = self.ws.m;
        let nodes: Vec<ghv_core::ocp::Node> = self.ws.nodes[..=m].to_vec();
        let exact = OcpSettings {
            eps_roll: goal_eps_roll(goal),
            mix_eps: 0.0,
            ..*stage
        };
        let switches = if stage.mix_eps > 0.0 {
            ""
        } else {
            " with exact switches"
        };
        let start = format!("{start} on the smoothed models{switches}, then the exact ones");
        let polish = self.polish(set, goal, scales, &exact, "exact polish", true)?;
        r.newton_iterations += polish.iterations;
        if polish.converged() {
            r.last = polish;
            return Ok(Stage::Polished(r, start));
        }
        Ok(Stage::PolishStalled(r, start, nodes))
    }

    /// Where the exact polish of [`Planner::cold_smoothed_first`] stalls, from the first stage's
    /// solution `stage` (its report `r`, its start string `start`):
    /// - the switches relaxed on `set`'s models: an optimum with a relaxed arc (two maxima of H
    ///   tying along it), kept with the smoothing;
    /// - else `set`'s layer corners sharpened in steps ([`COLD_CORNER_LADDER_M`]), the solution
    ///   kept on the last (1 m): a grid midpoint on a layer boundary, where the sharp corner's
    ///   jump of the costate equations leaves the discrete problem without a root nearby
    ///   (envelope draw 30: 100 / 10 / 1 m give 211,480.45 / .50 / .51 lb; the sharp corner's
    ///   other root, found by the chain in 2,475 iterations, is 1.9 lb lighter);
    /// - else the corners sharpened with the switches relaxed: both smoothings kept (the
    ///   75,000 -> 190,000 ft gap at 16,000 ft/s with alpha <= 8.5 deg).
    ///
    /// The candidate with its models and settings, or `None` (the workspace holds `stage` then).
    fn near_exact(
        &mut self,
        set: &ModelSet,
        goal: &Params,
        scales: Scales,
        stage: &[ghv_core::ocp::Node],
        mut r: ColdStartReport,
        start: String,
    ) -> Result<Option<Candidate>, PlanError> {
        let m = self.ws.m;
        let exact = &OcpSettings {
            eps_roll: goal_eps_roll(goal),
            ..OcpSettings::for_models(&set.models())
        };
        self.ws.nodes[..=m].copy_from_slice(stage);
        let mixed = OcpSettings {
            mix_eps: COLD_MIX_EPS,
            ..*exact
        };
        let p = self.polish(set, goal, scales, &mixed, "relaxed polish", true)?;
        r.newton_iterations += p.iterations;
        if p.converged() {
            r.last = p;
            return Ok(Some(Candidate {
                outcome: ColdOutcome {
                    report: r,
                    start: format!(
                        "{start}{}",
                        relaxed_note(&self.ws.controls[..m], COLD_MIX_EPS)
                    ),
                    mix_eps: COLD_MIX_EPS,
                    corner_m: 0.0,
                },
                models: set.clone(),
                settings: mixed,
                nodes: self.ws.nodes[..=m].to_vec(),
            }));
        }
        // The corners sharpened with the switches exact, else relaxed (both at once: the
        // 75,000 -> 190,000 ft alpha-bound gap, where neither alone converges).
        for settings in [exact, &mixed] {
            self.ws.nodes[..=m].copy_from_slice(stage);
            let mut cornered = set.clone();
            let mut ok = true;
            for w in COLD_CORNER_LADDER_M {
                cornered.atmosphere.corner_smoothing_m = w;
                let p =
                    self.polish(&cornered, goal, scales, settings, "corners sharpened", true)?;
                r.newton_iterations += p.iterations;
                r.last = p;
                ok = p.converged();
                if !ok {
                    break;
                }
            }
            if !ok {
                continue;
            }
            let w = cornered.atmosphere.corner_smoothing_m;
            let relaxed = if settings.mix_eps > 0.0 {
                relaxed_note(&self.ws.controls[..m], settings.mix_eps)
            } else {
                String::new()
            };
            return Ok(Some(Candidate {
                outcome: ColdOutcome {
                    report: r,
                    start: format!(
                        "{start} with the layer corners rounded within {w} m (a midpoint on a layer boundary){relaxed}"
                    ),
                    mix_eps: settings.mix_eps,
                    corner_m: w,
                },
                models: cornered,
                settings: *settings,
                nodes: self.ws.nodes[..=m].to_vec(),
            }));
        }
        self.ws.nodes[..=m].copy_from_slice(stage);
        Ok(None)
    }

    /// The cold path with the switches exact ([`Planner::two_stage`], else `set`'s own cold
    /// path, within [`Planner::exact_retry_iterations`] in all) against the candidate `c` of
    /// [`Planner::near_exact`]: the exact path's solution unless the candidate is heavier by
    /// more than [`CANDIDATE_MARGIN`] (the candidate on a failure), the iterations of both
    /// counted. A relaxed path can end on a worse family: the 195,000 ft dive-first seed's
    /// relaxed candidate is 746 lb lighter than the exact path's extremal, the climb-first
    /// seed's corner-rounded one 461 lb.
    fn exact_or_candidate(
        &mut self,
        set: &ModelSet,
        scales: Scales,
        base: &OcpSettings,
        goal: &Params,
        sc: &Scenario,
        c: Candidate,
    ) -> Result<ColdOutcome, PlanError> {
        let mc = c.nodes.len() - 1;
        let m_cand = c.nodes[mc][6];
        let spent = c.outcome.report.newton_iterations;
        // Within what the solve's budget has left.
        let budget = self.exact_retry_iterations.min(self.left);
        let mut retry = if budget == 0 {
            Err(0)
        } else {
            match self.two_stage(set, scales, base, goal, sc, Some(budget))? {
                Stage::Polished(r, start) => Ok((r, start)),
                Stage::PolishStalled(r, ..) => Err(r.newton_iterations),
                Stage::Failed(iterations) => Err(iterations),
            }
        };
        // The exact models' cold path with what the first try left of the budget (where it
        // left nothing: the candidate, not an invalid zero-iteration solve).
        let spent_first = match retry {
            Err(its) if its < budget => Some(its),
            _ => None,
        };
        if let Some(its) = spent_first {
            retry = match self.cold(set, scales, base, goal, sc, Some(budget - its), false) {
                Ok((mut r, start)) => {
                    r.newton_iterations += its;
                    Ok((r, start))
                }
                Err(PlanError::NotConverged { iterations, .. }) => Err(its + iterations),
                Err(e) => return Err(e),
            };
        }
        let retry = match retry {
            Ok((mut r, start)) => {
                let m = self.ws.m;
                // The same family within the grids' and the smoothing's differences: the
                // problem as posed wins.
                if self.ws.nodes[m][6] >= m_cand * (1.0 - CANDIDATE_MARGIN) {
                    r.newton_iterations += spent;
                    return Ok(ColdOutcome::exact(r, start));
                }
                r.newton_iterations
            }
            Err(its) => its,
        };
        // The candidate back in the workspace, its controls re-evaluated by a solve there.
        self.ws.grid = self.grid;
        self.ws.load_on(&c.nodes, None, self.grid, mc)?;
        let p = self.polish(&c.models, goal, scales, &c.settings, "candidate", false)?;
        let mut out = c.outcome;
        out.report.newton_iterations += retry + p.iterations;
        if !p.converged() {
            return Err(PlanError::NotConverged {
                status: format!("{:?}", p.status),
                iterations: out.report.newton_iterations,
                link: "candidate".into(),
                reached: 1.0,
                reason: "the kept candidate did not re-converge".into(),
            });
        }
        out.report.last = p;
        Ok(out)
    }

    /// One Newton solve of `goal` on `set` with `settings` from the nodes in the workspace
    /// ([`cold_bvp_settings`]), logged as `what`. `budgeted`: within what the solve's budget has
    /// left (none: not converged, no solve); else outside it, within its own cap alone (the
    /// re-solves of a found solution after the search: a kept candidate, the reversal grid).
    fn polish(
        &mut self,
        set: &ModelSet,
        goal: &Params,
        scales: Scales,
        settings: &OcpSettings,
        what: &str,
        budgeted: bool,
    ) -> Result<BvpReport, PlanError> {
        let cap = if budgeted { self.left } else { usize::MAX };
        if cap == 0 {
            return Ok(BvpReport::new(ghv_core::bvp::BvpStatus::MaxIterations));
        }
        let a = goal.ascent(set.models(), scales, settings)?;
        let d = cold_bvp_settings();
        let newton = BvpSettings {
            max_iterations: d.max_iterations.min(cap),
            ..d
        };
        let r = self.ws.solve(&a, &newton)?;
        if budgeted {
            self.left = self.left.saturating_sub(r.iterations);
        }
        self.log_solve(what, &r);
        Ok(r)
    }

    /// The failure of a cold solve whose Newton-iteration budget ran out before a path
    /// converged: where the last path stopped ([`Planner::budget_note`] completes it).
    fn budget_spent(&self) -> PlanError {
        self.last_failure
            .clone()
            .unwrap_or_else(|| PlanError::NotConverged {
                status: format!("{:?}", ghv_core::bvp::BvpStatus::MaxIterations),
                iterations: 0,
                link: String::new(),
                reached: 0.0,
                reason: String::new(),
            })
    }

    /// A cold solve's failure once its budget is spent: the reason says so and the iterations
    /// are the budget's.
    fn budget_note(&self, e: PlanError) -> PlanError {
        match e {
            PlanError::NotConverged {
                status,
                link,
                reached,
                ..
            } if self.left == 0 => PlanError::NotConverged {
                status,
                iterations: self.budget,
                link,
                reached,
                reason: format!(
                    "the cold solve's budget of {} Newton iterations spent, no path reached the target",
                    self.budget
                ),
            },
            e => e,
        }
    }

    /// A cold solve of `goal` with `base` (`solve_cold`): the report and the start string.
    /// `then_polished`: the caller polishes the solution with another Newton solve, so an
    /// atlas try's end may stop at [`FIRST_STAGE_END_TOL_RESIDUAL`].
    #[allow(clippy::too_many_arguments)]
    fn cold(
        &mut self,
        set: &ModelSet,
        scales: Scales,
        base: &OcpSettings,
        goal: &Params,
        sc: &Scenario,
        budget: Option<usize>,
        then_polished: bool,
    ) -> Result<(ColdStartReport, String), PlanError> {
        let m = sc.solver.intervals();
        let d = ColdStartSettings::default();
        // Within what the solve's budget has left.
        let cap = budget.unwrap_or(d.max_newton_iterations).min(self.left);
        if cap == 0 {
            return Err(self.budget_spent());
        }
        let cs = ColdStartSettings {
            continuation: self.continuation,
            max_newton_iterations: cap,
            atlas_end_tol_residual: if then_polished {
                FIRST_STAGE_END_TOL_RESIDUAL
            } else {
                d.atlas_end_tol_residual
            },
            ..d
        };
        let models = set.models();
        let verbose = self.verbose;
        let furthest = std::cell::Cell::new((None::<ColdStage>, 0.0));
        let pb = ColdProblem {
            base: *base,
            m_max: sc.solver.max_intervals(),
            settings: cs,
            ..ColdProblem::new(models, scales, *goal, m)
        }
        .with_log(|link: ColdStage, s: f64, r: &BvpReport| {
            if verbose {
                match link {
                    ColdStage::FromAtlas(k) => {
                        eprintln!(
                            "  {:>20} s = {s:.5}: {}",
                            format!("{link} {k}"),
                            solve_line(r)
                        )
                    }
                    _ => eprintln!("  {link:>20} s = {s:.5}: {}", solve_line(r)),
                }
            }
            // The furthest any path got: what a failure reports.
            if r.converged() && s > furthest.get().1 {
                furthest.set((Some(link), s));
            }
        });
        // The stored solution is loaded onto this grid (`AscentWorkspace::load`).
        self.ws.grid = self.grid;
        let (r, path, sym) = solve_cold(&mut self.ws, pb)?;
        self.left = self.left.saturating_sub(r.newton_iterations);
        if !r.converged() {
            let mut e = PlanError::from(&r);
            if let PlanError::NotConverged { link, reached, .. } = &mut e {
                // The furthest path's stage and reach where it beat the last path's.
                if let (Some(stage), s) = furthest.get() {
                    if s > *reached {
                        *link = match stage {
                            ColdStage::FromAtlas(k) => format!("from atlas entry {k}"),
                            other => other.name().to_string(),
                        };
                        *reached = s;
                    }
                }
            }
            self.last_failure = Some(e.clone());
            return Err(e);
        }
        let from = match path {
            ColdPath::StoredSeed => "from the stored nominal solution".to_string(),
            ColdPath::Chain => "full continuation chain".to_string(),
            ColdPath::Atlas(k) => format!("atlas:{k}"),
            ColdPath::AtlasStaged(k) => {
                format!("atlas:{k}, finished one parameter group at a time")
            }
        };
        // The exact symmetry the solve went through (`solve_cold`), if any.
        let start = match (sym.rotation != 0.0, sym.mirrored) {
            (false, false) => format!("cold ({from})"),
            (rot, mir) => format!(
                "cold ({from}, solved {}{}{} and mapped back exactly)",
                if rot {
                    format!("rotated {:.3} deg about the polar axis", sym.rotation * DEG)
                } else {
                    String::new()
                },
                if rot && mir { ", " } else { "" },
                if mir { "mirrored z -> -z" } else { "" },
            ),
        };
        Ok((r, start))
    }

    /// The bank-limited optimum where the limit's continuation from the unconstrained one
    /// stalls (a switch of the clamped control it cannot follow, e.g. the 55,000 ft start of
    /// Table 7.1 upright): a cold solve with the limit on all along and the switches relaxed
    /// (`OcpSettings::mix_eps` = [`BANK_LIMIT_MIX_EPS`]: at a midpoint where the two best
    /// maxima of H nearly tie, their convex combination, so the clamped roll's jumps between
    /// the ends of the limit and between the roll branches are continuous in the unknowns).
    /// Then one Newton solve without the smoothing from there: kept if it converges, else the
    /// relaxed solution stays. The report, the start string and the smoothing kept.
    fn relaxed_bank_limit(
        &mut self,
        set: &ModelSet,
        scales: Scales,
        base: &OcpSettings,
        max_roll: f64,
        goal: &Params,
        sc: &Scenario,
    ) -> Result<(ColdStartReport, String, f64), PlanError> {
        let relaxed = OcpSettings {
            max_roll,
            mix_eps: BANK_LIMIT_MIX_EPS,
            ..*base
        };
        let (mut r, s) = self.cold(set, scales, &relaxed, goal, sc, None, false)?;
        let m = self.ws.m;
        let nodes: Vec<ghv_core::ocp::Node> = self.ws.nodes[..=m].to_vec();
        let controls: Vec<ControlSolution> = self.ws.controls[..=m].to_vec();
        let reference: Vec<ControlSolution> = self.ws.reference[..=m].to_vec();
        let pure = OcpSettings {
            mix_eps: 0.0,
            eps_roll: goal_eps_roll(goal),
            ..relaxed
        };
        let p = self.ws.solve(
            &goal.ascent(set.models(), scales, &pure)?,
            &self.continuation.newton,
        )?;
        r.newton_iterations += p.iterations;
        if p.converged() {
            r.last = p;
            return Ok((r, format!("{s}, bank limit on all along"), 0.0));
        }
        self.ws.nodes[..=m].copy_from_slice(&nodes);
        self.ws.controls[..=m].copy_from_slice(&controls);
        self.ws.reference[..=m].copy_from_slice(&reference);
        Ok((
            r,
            format!(
                "{s}, bank limit on all along{}",
                relaxed_note(&controls[..m], BANK_LIMIT_MIX_EPS)
            ),
            BANK_LIMIT_MIX_EPS,
        ))
    }

    /// Continues the bank limit |roll| <= pi + s (max_roll - pi), s from 0 to 1, from the
    /// unconstrained solution in the workspace onto the constrained arcs (the maximizing roll
    /// clamped, `ghv_core::ocp::control::clamp_roll`), as the alpha bound is handled. Nothing
    /// to do when that solution already keeps the limit (it is then the constrained optimum).
    fn bank_limit(
        &mut self,
        set: &ModelSet,
        goal: &Params,
        scales: Scales,
        base: &OcpSettings,
        max_roll: f64,
    ) -> Result<ghv_core::ocp::ContinuationReport, PlanError> {
        let m = self.ws.m;
        let worst = self.ws.controls[..=m]
            .iter()
            .fold(0.0f64, |a, c| a.max(c.roll.abs()));
        let mut rep = ghv_core::ocp::ContinuationReport {
            status: ghv_core::ocp::ContinuationStatus::Converged,
            reached: 1.0,
            steps: 0,
            failures: 0,
            newton_iterations: 0,
            last: BvpReport::new(ghv_core::bvp::BvpStatus::Converged),
            local_extremal: false,
        };
        if worst <= max_roll {
            return Ok(rep);
        }
        let models = set.models();
        let pi = core::f64::consts::PI;
        let eps_roll = goal_eps_roll(goal);
        let verbose = self.verbose;
        // Within what the solve's budget has left.
        if self.left == 0 {
            return Err(self.budget_spent());
        }
        let cs = ContinuationSettings {
            max_newton_iterations: self.left,
            ..self.continuation
        };
        rep = self.ws.continuation(
            |s| {
                let b = OcpSettings {
                    max_roll: pi + s * (max_roll - pi),
                    eps_roll,
                    ..*base
                };
                goal.ascent(models, scales, &b)
            },
            &cs,
            step_log(verbose, "bank limit"),
        )?;
        self.left = self.left.saturating_sub(rep.newton_iterations);
        if !rep.converged() {
            return Err(PlanError::NotConverged {
                status: format!("{:?}", rep.last.status),
                iterations: rep.newton_iterations,
                link: "bank limit".into(),
                reached: rep.reached,
                reason: rep.status.to_string(),
            });
        }
        Ok(rep)
    }

    #[allow(clippy::too_many_arguments)]
    fn summarize(
        &self,
        set: &ModelSet,
        sc: &Scenario,
        goal: &Params,
        scales: Scales,
        m: usize,
        last: &BvpReport,
        max_roll: f64,
    ) -> Result<Solution, PlanError> {
        let models = set.models();
        let env = Environment {
            scales,
            omega: goal.omega,
        };
        // The same control definition as the solve (the planar roll regularization included),
        // so the node controls are the ones the solution was computed with.
        let settings = control_settings(goal, max_roll, &models);
        let nodes: Vec<[f64; ghv_core::ocp::NY]> = self
            .ws
            .solution()
            .iter()
            .map(|n| core::array::from_fn(|i| n[i]))
            .collect();
        let tf = nodes[m][I_TF];
        let mut h: Histories = BTreeMap::new();
        let names = [
            "time_s",
            "altitude_ft",
            "relative_speed_ft_s",
            "inertial_speed_ft_s",
            "flight_path_deg",
            "heading_deg",
            "alpha_deg",
            "bank_deg",
            "qbar_psf",
            "mach",
            "weight_lb",
            "thrust_lbf",
            "latitude_deg",
            "longitude_deg",
        ];
        for n in names {
            h.insert(n.into(), Vec::with_capacity(m + 1));
        }
        let mut max_dh: f64 = 0.0;
        let mut roll_hint = 0.0;
        for (k, y) in nodes.iter().enumerate() {
            let t = match self.ws.grid {
                Grid::Uniform => tf * k as f64 / m as f64,
                g => tf * g.node_time(k, m),
            };
            let (x, p) = split(y);
            let sol = optimal_control(&models, &env, &settings, &x, &p, roll_hint)?;
            roll_hint = sol.roll;
            if sol.bound == 0 {
                let j = ghv_core::ocp::point_derivs(
                    &ghv_core::ocp::Ascent {
                        models,
                        env,
                        x0: x,
                        target: goal.target,
                        settings,
                        fixed_tf: 0.0,
                    },
                    &x,
                    &p,
                    &Control {
                        alpha: sol.alpha,
                        roll: sol.roll,
                    },
                )?;
                max_dh = max_dh.max(j.hu[0].abs());
            }
            let u = Control {
                alpha: sol.alpha,
                roll: sol.roll,
            };
            let (_, aux) = state_derivative(&models, &env, &x, &u, settings.throttle)?;
            let r = [x[0], x[1], x[2]];
            let v = [x[3], x[4], x[5]];
            let (_, lat, lon_i) = frames::spherical(&r);
            let (speed, gamma, heading) = frames::speed_path_heading(&r, &v)?;
            let lon = lon_i - goal.omega * t;
            let push = |h: &mut Histories, k: &str, v: f64| h.get_mut(k).map(|x| x.push(v));
            push(&mut h, "time_s", scales.time_s(t));
            push(&mut h, "altitude_ft", aux.altitude_ft);
            push(&mut h, "relative_speed_ft_s", aux.relative_speed_ft_s);
            push(&mut h, "inertial_speed_ft_s", scales.speed_ft_s(speed));
            push(&mut h, "flight_path_deg", gamma * DEG);
            push(&mut h, "heading_deg", heading * DEG);
            push(&mut h, "alpha_deg", sol.alpha * DEG);
            push(&mut h, "bank_deg", sol.roll * DEG);
            push(&mut h, "qbar_psf", aux.qbar_psf);
            push(&mut h, "mach", aux.mach);
            push(&mut h, "weight_lb", scales.weight_lb(x[6]));
            push(&mut h, "thrust_lbf", aux.thrust_lbf);
            push(&mut h, "latitude_deg", lat * DEG);
            push(
                &mut h,
                "longitude_deg",
                ghv_core::ocp::control::wrap(lon) * DEG,
            );
        }
        let yf = &nodes[m];
        let rf = [yf[0], yf[1], yf[2]];
        let vf = [yf[3], yf[4], yf[5]];
        let fold = |k: &str, f: fn(f64, f64) -> f64, init: f64| h[k].iter().copied().fold(init, f);
        Ok(Solution {
            name: sc.name.clone(),
            converged: last.converged(),
            status: format!("{:?}", last.status),
            final_time_s: scales.time_s(tf),
            final_weight_lb: scales.weight_lb(yf[6]),
            final_altitude_ft: (ghv_core::ad::v3::norm(&rf) - 1.0) * R0_FT,
            final_inertial_speed_ft_s: scales.speed_ft_s(ghv_core::ad::v3::norm(&vf)),
            final_inclination_deg: frames::inclination(&rf, &vf) * DEG,
            final_flight_path_deg: frames::flight_path_angle(&rf, &vf) * DEG,
            max_alpha_deg: fold("alpha_deg", f64::max, f64::NEG_INFINITY),
            min_alpha_deg: fold("alpha_deg", f64::min, f64::INFINITY),
            max_qbar_psf: fold("qbar_psf", f64::max, f64::NEG_INFINITY),
            max_bank_deg: h["bank_deg"].iter().fold(0.0f64, |a, b| a.max(b.abs())),
            newton_iterations: 0,
            continuation_steps: 0,
            corrected: false,
            mix_eps: 0.0,
            corner_smoothing_m: set.atmosphere.corner_smoothing_m,
            start: String::new(),
            solve_time_ms: 0.0,
            intervals: m,
            max_abs_dh_dalpha: max_dh,
            sensitivities: Sensitivities::default(),
            extremals: None,
            histories: h,
            nodes,
            params: Some(*goal),
            grid: self.ws.grid,
        })
    }
}

/// The control definition of a solution of `goal` (its alpha bounds, the planar roll
/// regularization, the bank limit `max_roll`) on `models`: the settings its node controls and
/// its control law ([`crate::control_law`]) are computed with.
pub(crate) fn control_settings(
    goal: &Params,
    max_roll: f64,
    models: &ghv_core::dynamics::Models<'_>,
) -> OcpSettings {
    OcpSettings {
        alpha_min: goal.alpha_min,
        alpha_max: goal.alpha_max,
        eps_roll: goal_eps_roll(goal),
        max_roll,
        ..OcpSettings::for_models(models)
    }
}

/// Runs the whole cold-start chain on the nominal case and formats the result as the Rust
/// source of `crates/ghv-core/src/ocp/seed_data.rs` (`ghv regenerate-seed FILE`).
pub fn regenerate_seed_source() -> Result<String, PlanError> {
    use ghv_core::ocp::seed::seed_params;
    let set = ModelSet::default();
    let models = set.models();
    let scales = Scales::new(280_000.0);
    let goal = seed_params();
    let m = ghv_core::ocp::SEED_CHAIN_INTERVALS;
    let mut ws = AscentWorkspace::<CAP>::new_boxed();
    let r = cold_start(&mut ws, ColdProblem::new(models, scales, goal, m))?;
    if !r.converged() {
        return Err(PlanError::from(&r));
    }
    let mut out = String::new();
    out.push_str("// Generated by `ghv regenerate-seed`: the cold-start chain's solution of the nominal case.\n");
    out.push_str("// Do not edit by hand.\n\n");
    out.push_str("/// Intervals of the stored solution.\n");
    out.push_str(&format!("pub const SEED_INTERVALS: usize = {m};\n"));
    out.push_str("/// Node vectors of the stored solution.\n");
    out.push_str(&format!(
        "pub static SEED_NODES: [[f64; 19]; {}] = [\n",
        m + 1
    ));
    for n in ws.solution() {
        let row: Vec<String> = n.iter().map(|v| format!("{v:?}")).collect();
        out.push_str(&format!("    [{}],\n", row.join(", ")));
    }
    out.push_str("];\n");
    out.push_str("/// Controls (alpha, roll; rad) of the stored solution: M midpoints then the final node.\n");
    out.push_str(&format!(
        "pub static SEED_CONTROLS: [[f64; 2]; {}] = [\n",
        m + 1
    ));
    for c in &ws.controls[..=m] {
        out.push_str(&format!("    [{:?}, {:?}],\n", c.alpha, c.roll));
    }
    out.push_str("];\n");
    Ok(out)
}

/// One Newton solve in a verbose log: status, iterations, halvings, `max |E|` at the start and
/// after each iteration.
fn solve_line(r: &BvpReport) -> String {
    let hist: Vec<String> = r.residual_history[..r.history_len]
        .iter()
        .map(|x| format!("{x:.0e}"))
        .collect();
    format!(
        "{:?}, {} iterations, {} halvings, max|E| {:.2e} ({})",
        r.status,
        r.iterations,
        r.halvings,
        r.residual,
        hist.join(" ")
    )
}

impl Planner {
    /// A verbose log line of one Newton solve outside a continuation.
    fn log_solve(&self, what: &str, r: &BvpReport) {
        if self.verbose {
            eprintln!("  {what:>20}: {}", solve_line(r));
        }
    }
}

/// The verbose log of one continuation step (`label` names the continuation).
fn step_log(
    verbose: bool,
    label: &'static str,
) -> impl FnMut(f64, &ghv_core::bvp::BvpReport, &[ghv_core::ocp::Node]) {
    move |s, r, _| {
        if verbose {
            eprintln!("  {label:>20} s = {s:.5}: {}", solve_line(r));
        }
    }
}
