//! `ghv.SimResult` and `ghv.simulate`: the closed-loop (or open-loop) truth simulation of
//! `ghv simulate` (dissertation Sec. 7.2).

use crate::errors::{value_error, Error};
use crate::scenario::Scenario;
use crate::solution::Solution;
use ghv_guidance::sim::{simulate_with, Nominal, SimOptions, SimResult as CoreSimResult, TailMode};
use ghv_guidance::{Scenario as CoreScenario, Solution as CoreSolution};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::Arc;

/// A simulated ascent: the summary of `ghv simulate --json`, the telemetry histories, the
/// re-plan records and the nominal plan it started from.
#[pyclass(name = "SimResult", module = "ghv", frozen)]
pub struct SimResult {
    /// The simulation result.
    pub inner: Arc<CoreSimResult>,
    /// The nominal plan (planned with the guidance winds).
    pub plan: Arc<CoreSolution>,
    /// The scenario simulated.
    pub scenario: CoreScenario,
}

/// The JSON name of a tail mode ("time", "speed" or "track").
fn tail_name(t: TailMode) -> &'static str {
    match t {
        TailMode::Time => "time",
        TailMode::Speed => "speed",
        TailMode::Track => "track",
    }
}

/// A JSON-serializable value as a Python object (through `json.loads`).
fn json_to_py<'py, T: serde::Serialize + ?Sized>(
    py: Python<'py>,
    v: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(|e| value_error(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

#[pymethods]
impl SimResult {
    /// Scenario name.
    #[getter]
    fn name(&self) -> Option<String> {
        self.inner.name.clone()
    }
    /// "closed_loop" or "open_loop".
    #[getter]
    fn mode(&self) -> String {
        self.inner.mode.clone()
    }
    /// How the closed loop flew the last plan between re-plans: "time", "speed" or "track".
    #[getter]
    fn tail(&self) -> &'static str {
        tail_name(self.inner.tail)
    }
    /// All four terminal errors within the scenario's `[tolerance]`.
    #[getter]
    fn targets_met(&self) -> bool {
        self.inner.targets_met
    }
    /// Final time (s): the engine cut-off at the target speed.
    #[getter]
    fn final_time_s(&self) -> f64 {
        self.inner.final_time_s
    }
    /// Final weight (lb).
    #[getter]
    fn final_weight_lb(&self) -> f64 {
        self.inner.final_weight_lb
    }
    /// Final altitude (ft).
    #[getter]
    fn final_altitude_ft(&self) -> f64 {
        self.inner.final_altitude_ft
    }
    /// Final inertial speed (ft/s).
    #[getter]
    fn final_inertial_speed_ft_s(&self) -> f64 {
        self.inner.final_inertial_speed_ft_s
    }
    /// Final orbital inclination (deg).
    #[getter]
    fn final_inclination_deg(&self) -> f64 {
        self.inner.final_inclination_deg
    }
    /// Final inertial flight-path angle (deg).
    #[getter]
    fn final_flight_path_deg(&self) -> f64 {
        self.inner.final_flight_path_deg
    }
    /// Final altitude minus target (ft).
    #[getter]
    fn altitude_error_ft(&self) -> f64 {
        self.inner.altitude_error_ft
    }
    /// Final inertial speed minus target (ft/s).
    #[getter]
    fn speed_error_ft_s(&self) -> f64 {
        self.inner.speed_error_ft_s
    }
    /// Final inclination minus target (deg).
    #[getter]
    fn inclination_error_deg(&self) -> f64 {
        self.inner.inclination_error_deg
    }
    /// Final flight-path angle minus target (deg).
    #[getter]
    fn flight_path_error_deg(&self) -> f64 {
        self.inner.flight_path_error_deg
    }
    /// Largest flown angle of attack over every RK4 step (deg).
    #[getter]
    fn max_alpha_deg(&self) -> f64 {
        self.inner.max_alpha_deg
    }
    /// Smallest flown angle of attack (deg).
    #[getter]
    fn min_alpha_deg(&self) -> f64 {
        self.inner.min_alpha_deg
    }
    /// Largest dynamic pressure over every RK4 step (psf).
    #[getter]
    fn max_qbar_psf(&self) -> f64 {
        self.inner.max_qbar_psf
    }
    /// Largest q-bar above `guidance.qbar_max_psf` (psf, 0 when never above; None without a
    /// limit).
    #[getter]
    fn qbar_overshoot_psf(&self) -> Option<f64> {
        self.inner.qbar_overshoot_psf
    }
    /// Smallest engine throttle phi_t flown (0..2).
    #[getter]
    fn min_throttle(&self) -> f64 {
        self.inner.min_throttle
    }
    /// Smallest thrust fraction eta of the q-bar throttle law flown.
    #[getter]
    fn min_eta(&self) -> f64 {
        self.inner.min_eta
    }
    /// Re-plans attempted (0 open loop).
    #[getter]
    fn replans(&self) -> usize {
        self.inner.replans
    }
    /// Re-plans that failed (the last good plan was flown instead).
    #[getter]
    fn replan_failures(&self) -> usize {
        self.inner.replan_failures
    }
    /// Median re-plan wall time (ms).
    #[getter]
    fn replan_ms_median(&self) -> f64 {
        self.inner.replan_ms_median
    }
    /// 99th percentile of the re-plan wall times (ms).
    #[getter]
    fn replan_ms_p99(&self) -> f64 {
        self.inner.replan_ms_p99
    }
    /// Largest re-plan wall time (ms).
    #[getter]
    fn replan_ms_max(&self) -> f64 {
        self.inner.replan_ms_max
    }
    /// Median re-plan CPU time of the simulating thread (ms; the wall time less preemption and
    /// a hypervisor's steal).
    #[getter]
    fn replan_cpu_ms_median(&self) -> f64 {
        self.inner.replan_cpu_ms_median
    }
    /// 99th percentile of the re-plan CPU times (ms).
    #[getter]
    fn replan_cpu_ms_p99(&self) -> f64 {
        self.inner.replan_cpu_ms_p99
    }
    /// Largest re-plan CPU time (ms).
    #[getter]
    fn replan_cpu_ms_max(&self) -> f64 {
        self.inner.replan_cpu_ms_max
    }
    /// Median Newton iterations per re-plan.
    #[getter]
    fn replan_iterations_median(&self) -> f64 {
        self.inner.replan_iterations_median
    }
    /// Final time of the nominal plan (s).
    #[getter]
    fn plan_final_time_s(&self) -> f64 {
        self.inner.plan_final_time_s
    }
    /// Final weight of the nominal plan (lb).
    #[getter]
    fn plan_final_weight_lb(&self) -> f64 {
        self.inner.plan_final_weight_lb
    }
    /// Commands the guidance gave from its fallback (a state its models refused).
    #[getter]
    fn command_faults(&self) -> usize {
        self.inner.command_faults
    }
    /// RK4 steps taken.
    #[getter]
    fn steps(&self) -> usize {
        self.inner.steps
    }
    /// The scenario simulated.
    #[getter]
    fn scenario(&self) -> Scenario {
        Scenario {
            inner: self.scenario.clone(),
        }
    }
    /// The nominal plan the run started from, a `ghv.Solution` (planned with the guidance
    /// winds; in open loop, the commands flown).
    #[getter]
    fn plan(&self) -> Solution {
        Solution::new(Arc::clone(&self.plan), self.scenario.clone())
    }

    /// Per-cycle re-plan records, a list of dicts (`time_s`, `status`, `iterations`, `attempt`,
    /// `residual`, `wall_ms`, `cpu_ms`, `free_final_time`, `stale_step`, `time_to_go_s`,
    /// `predicted_weight_lb`); empty
    /// open loop.
    #[getter]
    fn cycles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &self.inner.cycles)
    }

    /// Telemetry histories: a dict of 1-D float64 arrays of one length, every 0.5 s and at the
    /// final point (`time_s`, `altitude_ft`, `relative_speed_ft_s`, `inertial_speed_ft_s`,
    /// `flight_path_deg`, `heading_deg`, `alpha_deg`, `roll_deg`, `qbar_psf`, `mach`,
    /// `weight_lb`, `thrust_lbf`, `throttle`, `eta`).
    #[getter]
    fn histories<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in &self.inner.histories {
            d.set_item(k, PyArray1::from_slice(py, v))?;
        }
        Ok(d)
    }

    /// The result as `ghv simulate --json` prints it.
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&*self.inner).map_err(|e| value_error(e.to_string()).into())
    }

    /// The JSON of `ghv simulate --json` as a dict (histories as lists).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &*self.inner)
    }

    /// Writes the histories as CSV, one row per output time (as `ghv simulate --csv`).
    fn to_csv(&self, path: PathBuf) -> PyResult<()> {
        self.inner
            .write_csv(&path)
            .map_err(|e| Error::from(e).into())
    }

    fn __repr__(&self) -> String {
        let r = &*self.inner;
        let name = match &r.name {
            Some(n) => format!("{n:?}: "),
            None => String::new(),
        };
        let mode = if r.mode == "open_loop" {
            "open loop".to_string()
        } else {
            format!("closed loop ({} tail)", tail_name(r.tail))
        };
        format!(
            "<ghv.SimResult {name}{mode}, targets {}, {:.2} s, {:.1} lb (plan {:.2} s, {:.1} lb); \
             errors {:+.1} ft, {:+.2} ft/s, {:+.4} deg incl, {:+.4} deg fpa; alpha {:.2}..{:.2} deg, \
             max qbar {:.0} psf; {} re-plans ({} failed)>",
            if r.targets_met { "met" } else { "missed" },
            r.final_time_s,
            r.final_weight_lb,
            r.plan_final_time_s,
            r.plan_final_weight_lb,
            r.altitude_error_ft,
            r.speed_error_ft_s,
            r.inclination_error_deg,
            r.flight_path_error_deg,
            r.min_alpha_deg,
            r.max_alpha_deg,
            r.max_qbar_psf,
            r.replans,
            r.replan_failures
        )
    }
}

/// Simulates a scenario's ascent on the truth models (`ghv simulate`).
///
/// `scenario` is a `Scenario`, a TOML file path or TOML text (default: the nominal case). The
/// nominal plan is solved first (with the guidance winds); then the closed loop re-plans every
/// `1/guidance.rate_hz` s, or with `open_loop=True` the nominal commands are flown without
/// re-plans. `tail` ("time", "speed" or "track"; default the scenario's `guidance.tail`, itself
/// "track" by default) is how the closed loop flies
/// the last plan in the last `guidance.open_loop_last_s` and after a failed re-plan. The GIL is
/// released while it runs. Raises `ScenarioError` for a bad scenario, `ConvergenceError` when
/// the nominal plan cannot be solved and `SimulationError` when the flight cannot be completed;
/// a run that completes returns a `SimResult` whether or not it meets the targets.
#[pyfunction]
#[pyo3(signature = (scenario=None, open_loop=false, *, tail=None))]
pub fn simulate(
    py: Python<'_>,
    scenario: Option<&Bound<'_, PyAny>>,
    open_loop: bool,
    tail: Option<&str>,
) -> PyResult<SimResult> {
    let sc = Scenario::from_arg(scenario)?;
    let tail = match tail {
        None => None,
        Some(s) => Some(TailMode::parse(s).ok_or_else(|| {
            value_error(format!(
                "tail must be \"time\", \"speed\" or \"track\", not {s:?}"
            ))
        })?),
    };
    let opts = SimOptions { open_loop, tail };
    let run = py.detach(|| {
        let nominal = Nominal::plan(&sc)?;
        let res = simulate_with(&sc, &nominal, &opts)?;
        Ok::<_, ghv_guidance::sim::SimError>((res, nominal.solution))
    });
    let (res, plan) = run.map_err(Error::from)?;
    Ok(SimResult {
        inner: Arc::new(res),
        plan: Arc::new(plan),
        scenario: sc,
    })
}
