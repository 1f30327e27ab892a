//! The closed-loop (and open-loop) truth simulation behind `ghv simulate` (Sec. 7.2): the
//! std driver of the onboard guidance step.
//!
//! - Truth: [`crate::truth::TruthSim`], the RK4 step shared with the C ABI.
//! - Guidance (closed loop): the flight code itself, through its two calls only: every truth
//!   step [`Guidance::replan`] (it re-plans every `1/guidance.rate_hz` s of navigation time, no
//!   computation delay) and [`Guidance::command`], whose command is held through the RK4 step.
//!   Perfect navigation: the truth state. The wall time of each re-plan is measured here,
//!   around the call.
//! - Open loop (`--open-loop`): the nominal plan's attitude interpolated in time, no re-plans
//!   (the same command call, the throttle law included).
//! - End (engine cut-off): the run ends when the inertial speed reaches the target speed, or, if
//!   it does not, [`MAX_OVERRUN_S`] after the final time of the plan being flown (the last
//!   plan's, or the nominal plan's in open loop; past it the tail law holds the plan's final
//!   attitude). Ending at the planned final time instead would turn every thrust or drag
//!   mismatch of the open-loop tail (the last `open_loop_last_s`) into a speed error; with the
//!   cut-off it shows in the final time, and the altitude, flight-path and inclination errors
//!   are those at the target speed. Same rule in both modes.
//! - Telemetry every [`OUTPUT_DT_S`] and at the final point. Deterministic: nothing depends on
//!   wall time except the reported re-plan wall times.

pub use crate::config::TailMode;
use crate::guidance::{Command, CycleOutcome, Guidance};
use crate::plan::{load_wind, ModelSet, PlanError, Planner, Solution};
use crate::scenario::Scenario;
use crate::truth::TruthSim;
use ghv_core::ad::v3;
use ghv_core::frames;
use ghv_core::units::{DEG, R0_FT};
use ghv_core::wind::{GUIDANCE_CSV, TRUTH_CSV};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt;

/// How long past the planned final time the vehicle may fly to reach the target speed (s).
pub const MAX_OVERRUN_S: f64 = 30.0;

/// Telemetry output interval (s).
pub const OUTPUT_DT_S: f64 = 0.5;

/// History names, in output order.
pub const HISTORY_NAMES: [&str; 14] = [
    "time_s",
    "altitude_ft",
    "relative_speed_ft_s",
    "inertial_speed_ft_s",
    "flight_path_deg",
    "heading_deg",
    "alpha_deg",
    "roll_deg",
    "qbar_psf",
    "mach",
    "weight_lb",
    "thrust_lbf",
    "throttle",
    "eta",
];

/// Why a simulation could not run.
#[derive(Debug, Clone, PartialEq)]
pub enum SimError {
    /// Invalid scenario or the nominal plan failed (see [`PlanError`]).
    Plan(PlanError),
    /// The flight could not be completed (a model left its envelope, ...).
    Flight {
        /// Time (s).
        time_s: f64,
        /// What happened.
        message: String,
    },
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::Plan(e) => write!(f, "{e}"),
            SimError::Flight { time_s, message } => {
                write!(f, "simulation failed at t = {time_s:.2} s: {message}")
            }
        }
    }
}

impl std::error::Error for SimError {}

impl From<PlanError> for SimError {
    fn from(e: PlanError) -> Self {
        SimError::Plan(e)
    }
}

/// A simulated ascent.
#[derive(Debug, Clone, Serialize)]
pub struct SimResult {
    /// Scenario name.
    pub name: Option<String>,
    /// "closed_loop" or "open_loop".
    pub mode: String,
    /// How the closed loop flew the last plan between re-plans.
    pub tail: TailMode,
    /// All four terminal errors within the `[tolerance]` section.
    pub targets_met: bool,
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
    /// Final altitude minus target (ft).
    pub altitude_error_ft: f64,
    /// Final speed minus target (ft/s).
    pub speed_error_ft_s: f64,
    /// Final inclination minus target (deg).
    pub inclination_error_deg: f64,
    /// Final flight-path angle minus target (deg).
    pub flight_path_error_deg: f64,
    /// Largest flown angle of attack (deg), over every RK4 step.
    pub max_alpha_deg: f64,
    /// Smallest flown angle of attack (deg).
    pub min_alpha_deg: f64,
    /// Largest dynamic pressure (psf), over every RK4 step.
    pub max_qbar_psf: f64,
    /// Largest q-bar above the limit (psf; 0 when never above; absent without a limit).
    pub qbar_overshoot_psf: Option<f64>,
    /// Smallest engine throttle phi_t flown (0..2).
    pub min_throttle: f64,
    /// Smallest thrust fraction eta flown.
    pub min_eta: f64,
    /// Re-plans attempted.
    pub replans: usize,
    /// Re-plans that failed (the last good plan was flown instead).
    pub replan_failures: usize,
    /// Median re-plan wall time (ms).
    pub replan_ms_median: f64,
    /// 99th percentile of the re-plan wall times (ms; linear between order statistics).
    pub replan_ms_p99: f64,
    /// Largest re-plan wall time (ms).
    pub replan_ms_max: f64,
    /// Median re-plan CPU time of the simulating thread (ms): the wall time less preemption
    /// and, on a virtual machine, the hypervisor's steal (what a dedicated core would take;
    /// NaN where the platform has no thread clock).
    pub replan_cpu_ms_median: f64,
    /// 99th percentile of the re-plan CPU times (ms).
    pub replan_cpu_ms_p99: f64,
    /// Largest re-plan CPU time (ms).
    pub replan_cpu_ms_max: f64,
    /// Median Newton iterations per re-plan.
    pub replan_iterations_median: f64,
    /// Commands the guidance gave from its fallback (a state its models refused).
    pub command_faults: usize,
    /// The injected faults (`[faults]`) and what the guidance did about each; absent when none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub fault_events: Vec<FaultEvent>,
    /// Final time of the nominal plan (s).
    pub plan_final_time_s: f64,
    /// Final weight of the nominal plan (lb).
    pub plan_final_weight_lb: f64,
    /// RK4 steps taken.
    pub steps: usize,
    /// Per-cycle re-plan records.
    pub cycles: Vec<CycleRecord>,
    /// Histories every [`OUTPUT_DT_S`] s and at the final point.
    pub histories: BTreeMap<String, Vec<f64>>,
}

/// Everything a run needs besides the scenario: built once, reusable across dispersions that
/// share the nominal plan (same initial state, targets, constraints and guidance winds).
pub struct Nominal {
    /// The nominal plan.
    pub solution: Solution,
    /// Planning models (the `[model]` factors, guidance winds).
    pub planning: ModelSet,
}

impl Nominal {
    /// Plans the nominal ascent of a scenario (cold start) with its guidance winds.
    pub fn plan(sc: &Scenario) -> Result<Self, SimError> {
        sc.validate().map_err(PlanError::Scenario)?;
        let mut base = ModelSet {
            wind: load_wind(&sc.guidance.wind, GUIDANCE_CSV, "guidance.wind")?,
            ..ModelSet::default()
        };
        if sc.guidance.smooth_models {
            base = base.smoothed();
        }
        let mut planner = Planner::new();
        planner.models = base.clone();
        // The guidance loads the plan's nodes as uniform-grid nodes and flies its controls at
        // uniform midpoint times (`flight_plan`): plan it on that grid whatever the default.
        planner.grid = ghv_core::ocp::Grid::Uniform;
        planner.cluster_reversals = false;
        let solution = planner.solve(sc, None)?;
        Ok(Self {
            solution,
            // The plan's `[model]` factors, as the planner applied them.
            planning: base
                .with_factors(&sc.model, &crate::models::MODEL_KEYS)
                .map_err(|e| PlanError::Scenario(e.into()))?,
        })
    }
}

/// Simulation options beyond the scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SimOptions {
    /// Fly the nominal plan's commands open loop (interpolated in time), no re-plans.
    pub open_loop: bool,
    /// How the closed loop flies the last plan between re-plans; `None`: the scenario's
    /// `[guidance] tail`.
    pub tail: Option<TailMode>,
}

/// One guidance cycle's re-plan (telemetry).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleRecord {
    /// Navigation time of the cycle (s).
    pub time_s: f64,
    /// The outcome ("converged" or why it failed), by name.
    pub status: CycleOutcome,
    /// Newton iterations (over all attempts).
    pub iterations: usize,
    /// Which attempt converged (1: the main one; 2: the retry: global search, switches relaxed,
    /// free final time; 3: the continuation); 0 when all failed.
    pub attempt: usize,
    /// `max |E|` of the accepted (or the last failed) solve.
    pub residual: f64,
    /// Wall time of the re-plan call (ms).
    pub wall_ms: f64,
    /// CPU time of the re-plan call on the simulating thread (ms; see
    /// `SimResult::replan_cpu_ms_median`).
    pub cpu_ms: f64,
    /// Free final time (true) or held (false).
    pub free_final_time: bool,
    /// The flown plan is the real-time step on the last cycle's factorization (no Jacobian this
    /// cycle).
    pub stale_step: bool,
    /// Time to go of the plan flown after the cycle (s).
    pub time_to_go_s: f64,
    /// Final weight that plan predicts (lb).
    pub predicted_weight_lb: f64,
}

/// One injected fault (`[faults]`) as it happened.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultEvent {
    /// Simulation time it started (s).
    pub time_s: f64,
    /// Which: "nav_nan", "nav_jump", "throttle_stuck", "budget_zero" or "late_cycle".
    pub fault: &'static str,
    /// What the guidance said: the refusal, or the outcome of the cycles it hit.
    pub guidance: String,
}

/// Plans the nominal ascent and simulates it ([`simulate_with`]).
pub fn simulate(sc: &Scenario, opts: &SimOptions) -> Result<SimResult, SimError> {
    let nominal = Nominal::plan(sc)?;
    simulate_with(sc, &nominal, opts)
}

/// Percentile `p` (0..1) of sorted values, linear between order statistics (0 when empty).
pub(crate) fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let x = p * (sorted.len() - 1) as f64;
    let (i, f) = (x.floor() as usize, x - x.floor());
    let j = (i + 1).min(sorted.len() - 1);
    sorted[i] + f * (sorted[j] - sorted[i])
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn flight_err(t: f64, e: impl fmt::Display) -> SimError {
    SimError::Flight {
        time_s: t,
        message: e.to_string(),
    }
}

/// Simulates a scenario from its nominal plan: closed loop, or the nominal commands open loop.
pub fn simulate_with(
    sc: &Scenario,
    nominal: &Nominal,
    opts: &SimOptions,
) -> Result<SimResult, SimError> {
    let open_loop = opts.open_loop;
    let tail = opts.tail.unwrap_or(sc.guidance.tail);
    let mut cfg = sc.guidance_config().map_err(PlanError::Scenario)?;
    cfg.tail = tail;
    let truth_cfg = sc.truth_config().map_err(PlanError::Scenario)?;
    let truth_wind = load_wind(&sc.truth.wind, TRUTH_CSV, "truth.wind")?;
    let mut truth =
        TruthSim::new(&cfg, &truth_cfg, truth_wind).map_err(|e| PlanError::Scenario(e.into()))?;
    let mut guidance = Guidance::new_boxed(
        &cfg,
        nominal.planning.clone(),
        Some(&nominal.solution.nodes),
    )
    .map_err(|e| flight_err(0.0, e))?;
    if open_loop {
        guidance.fly_open_loop();
    }
    let scales = guidance.environment().scales;
    let plan_final_weight_lb = guidance.plan_final_weight_lb();
    let plan_final_time_s = guidance.plan_end_s();

    let mut hist: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for n in HISTORY_NAMES {
        hist.insert(n.into(), Vec::new());
    }
    let mut cycles: Vec<CycleRecord> = Vec::new();
    let mut next_out = 0usize;
    let (mut max_a, mut min_a, mut max_q) = (f64::NEG_INFINITY, f64::INFINITY, 0.0f64);
    let (mut min_phi, mut min_eta) = (f64::INFINITY, f64::INFINITY);
    let mut faults = 0usize;
    let mut last_cmd;
    let fs = &sc.faults;
    let cycle_s = 1.0 / sc.guidance.rate_hz;
    let within = |t: f64, at: f64, len: f64| at >= 0.0 && t >= at - 1e-9 && t < at + len - 1e-9;
    let mut events: Vec<FaultEvent> = Vec::new();
    let mut event = |time_s: f64, fault: &'static str, guidance: String| {
        if !events.iter().any(|e| e.fault == fault) {
            events.push(FaultEvent {
                time_s,
                fault,
                guidance,
            });
        }
    };
    let mut stuck: Option<f64> = None;
    let mut budget_cut = false;

    let record = |hist: &mut BTreeMap<String, Vec<f64>>,
                  truth: &TruthSim,
                  cmd: &Command|
     -> Result<f64, SimError> {
        let t = truth.time_s();
        let y = truth.state();
        let aux = truth.aux(cmd).map_err(|e| flight_err(t, e))?;
        let att = truth.flown_attitude(cmd);
        let r = [y[0], y[1], y[2]];
        let v = [y[3], y[4], y[5]];
        let (speed, gamma, heading) =
            frames::speed_path_heading(&r, &v).map_err(|e| flight_err(t, e))?;
        let vals = [
            t,
            aux.altitude_ft,
            aux.relative_speed_ft_s,
            scales.speed_ft_s(speed),
            gamma * DEG,
            heading * DEG,
            att.alpha * DEG,
            att.roll * DEG,
            aux.qbar_psf,
            aux.mach,
            scales.weight_lb(y[6]),
            aux.thrust_lbf,
            cmd.throttle,
            cmd.eta,
        ];
        for (k, v) in HISTORY_NAMES.iter().zip(vals) {
            if let Some(h) = hist.get_mut(*k) {
                h.push(v);
            }
        }
        Ok(aux.qbar_psf)
    };

    loop {
        let mut nav = truth.nav();
        let t = nav.t_s;
        // Injected navigation faults: for one guidance cycle.
        let nav_nan = within(t, fs.nav_nan_at_s, cycle_s);
        let nav_jump = within(t, fs.nav_jump_at_s, cycle_s);
        if nav_nan {
            nav.r_eci_ft[0] = f64::NAN;
            nav.v_eci_ft_s[2] = f64::INFINITY;
        } else if nav_jump {
            let r = v3::norm(&nav.r_eci_ft);
            for x in nav.r_eci_ft.iter_mut() {
                *x *= 1.0 + fs.nav_jump_ft / r;
            }
        }
        let injected = nav_nan || nav_jump;
        let zero = within(
            t,
            fs.budget_zero_at_s,
            f64::from(fs.budget_zero_cycles) * cycle_s,
        );
        if zero != budget_cut {
            guidance.set_cycle_budget(if zero { 0 } else { cfg.max_cycle_iterations });
            budget_cut = zero;
        }
        let late = within(t, fs.late_cycle_at_s, fs.late_cycle_s);
        if late {
            event(
                t,
                "late_cycle",
                format!("re-plan delayed {} s", fs.late_cycle_s),
            );
        }
        if !open_loop && !truth.done() && !late {
            let wall = std::time::Instant::now();
            let cpu = thread_cpu_s();
            let info = guidance.replan(&nav);
            let cpu_ms = (thread_cpu_s() - cpu) * 1e3;
            let wall_ms = wall.elapsed().as_secs_f64() * 1e3;
            if let CycleOutcome::Nav(f) = info.outcome {
                if !injected {
                    // Perfect navigation: a refused state is the truth leaving the envelope.
                    return Err(flight_err(t, f.name()));
                }
                event(
                    t,
                    if nav_nan { "nav_nan" } else { "nav_jump" },
                    f.name().into(),
                );
            }
            if zero && info.outcome.replanned() {
                event(t, "budget_zero", info.outcome.name().into());
            }
            if info.outcome.replanned() {
                cycles.push(CycleRecord {
                    time_s: t,
                    status: info.outcome,
                    iterations: info.iterations,
                    attempt: info.outcome.attempt(),
                    residual: info.residual,
                    wall_ms,
                    cpu_ms,
                    free_final_time: info.free_final_time,
                    stale_step: info.stale_step,
                    time_to_go_s: info.plan_end_s - t,
                    predicted_weight_lb: info.plan_final_weight_lb,
                });
            }
        }
        let (mut cmd, fault) = guidance.command(&nav);
        if let Some(f) = fault {
            if injected {
                event(
                    t,
                    if nav_nan { "nav_nan" } else { "nav_jump" },
                    f.name().into(),
                );
            }
            faults += 1;
        }
        if fs.throttle_stuck_at_s >= 0.0 && t >= fs.throttle_stuck_at_s - 1e-9 {
            let phi = *stuck.get_or_insert(cmd.throttle);
            event(t, "throttle_stuck", format!("throttle held at {phi:.3}"));
            cmd.throttle = phi;
        }
        last_cmd = cmd;
        let limit = guidance.plan_end_s() + MAX_OVERRUN_S;
        let done = truth.done() || t >= limit - 1e-9;
        let out_due = t >= next_out as f64 * OUTPUT_DT_S - 1e-9;
        if out_due && !done {
            record(&mut hist, &truth, &cmd)?;
            while next_out as f64 * OUTPUT_DT_S <= t + 1e-9 {
                next_out += 1;
            }
        }
        let q = truth.aux(&cmd).map_err(|e| flight_err(t, e))?.qbar_psf;
        let att = truth.flown_attitude(&cmd);
        max_q = max_q.max(q);
        max_a = max_a.max(att.alpha);
        min_a = min_a.min(att.alpha);
        if done {
            record(&mut hist, &truth, &cmd)?;
            break;
        }
        min_phi = min_phi.min(cmd.throttle);
        min_eta = min_eta.min(cmd.eta);
        truth.step(&cmd, limit).map_err(|e| flight_err(t, e))?;
    }

    let t = truth.time_s();
    let y = truth.state();
    let r = [y[0], y[1], y[2]];
    let v = [y[3], y[4], y[5]];
    let alt = (v3::norm(&r) - 1.0) * R0_FT;
    let spd = scales.speed_ft_s(v3::norm(&v));
    let inc = frames::inclination(&r, &v) * DEG;
    let fpa = frames::flight_path_angle(&r, &v) * DEG;
    let tg = &sc.target;
    let tol = &sc.tolerance;
    let (ea, es, ei, ef) = (
        alt - tg.altitude_ft,
        spd - tg.speed_ft_s,
        inc - tg.inclination_deg,
        fpa - tg.flight_path_deg,
    );
    let targets_met = ea.abs() <= tol.altitude_ft
        && es.abs() <= tol.speed_ft_s
        && ei.abs() <= tol.inclination_deg
        && ef.abs() <= tol.flight_path_deg;
    let mut ms: Vec<f64> = cycles.iter().map(|c| c.wall_ms).collect();
    let mut its: Vec<f64> = cycles.iter().map(|c| c.iterations as f64).collect();
    let ms_max = ms.iter().copied().fold(0.0, f64::max);
    // `median` sorts, so the percentile below reads sorted values.
    let ms_median = median(&mut ms);
    let ms_p99 = percentile(&ms, 0.99);
    let mut cpu: Vec<f64> = cycles.iter().map(|c| c.cpu_ms).collect();
    let cpu_max = cpu.iter().copied().fold(0.0, f64::max);
    let cpu_median = median(&mut cpu);
    let cpu_p99 = percentile(&cpu, 0.99);
    if !min_phi.is_finite() {
        min_phi = last_cmd.throttle;
        min_eta = last_cmd.eta;
    }
    Ok(SimResult {
        name: sc.name.clone(),
        mode: if open_loop {
            "open_loop"
        } else {
            "closed_loop"
        }
        .into(),
        tail,
        targets_met,
        final_time_s: t,
        final_weight_lb: scales.weight_lb(y[6]),
        final_altitude_ft: alt,
        final_inertial_speed_ft_s: spd,
        final_inclination_deg: inc,
        final_flight_path_deg: fpa,
        altitude_error_ft: ea,
        speed_error_ft_s: es,
        inclination_error_deg: ei,
        flight_path_error_deg: ef,
        max_alpha_deg: max_a * DEG,
        min_alpha_deg: min_a * DEG,
        max_qbar_psf: max_q,
        qbar_overshoot_psf: sc.guidance.qbar_max_psf.map(|l| (max_q - l).max(0.0)),
        min_throttle: min_phi,
        min_eta,
        replans: cycles.len(),
        replan_failures: cycles.iter().filter(|c| !c.status.converged()).count(),
        replan_ms_median: ms_median,
        replan_ms_p99: ms_p99,
        replan_ms_max: ms_max,
        replan_cpu_ms_median: cpu_median,
        replan_cpu_ms_p99: cpu_p99,
        replan_cpu_ms_max: cpu_max,
        replan_iterations_median: median(&mut its),
        command_faults: faults,
        fault_events: events,
        plan_final_time_s,
        plan_final_weight_lb,
        steps: truth.steps() as usize,
        cycles,
        histories: hist,
    })
}

/// CPU time of the calling thread (s): it stops while the thread is preempted and, under a
/// hypervisor with steal accounting, while the virtual CPU is not running.
#[cfg(unix)]
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the call only writes it.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// No thread clock here: NaN.
#[cfg(not(unix))]
fn thread_cpu_s() -> f64 {
    f64::NAN
}
