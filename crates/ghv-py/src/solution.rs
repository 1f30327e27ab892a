//! `ghv.Solution`, `ghv.solve` and `ghv.solve_many`.

use crate::errors::{to_exception, value_error, Error};
use crate::scenario::Scenario;
use ghv_guidance::control_law::ControlLaw;
use ghv_guidance::{PlanError, Planner, Scenario as CoreScenario, Solution as CoreSolution};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

/// A solved fuel-optimal ascent: the summary of `ghv solve --json`, the node histories and what
/// a warm start needs.
#[pyclass(name = "Solution", module = "ghv", frozen)]
pub struct Solution {
    /// The solution (shared: a warm start borrows it across the GIL release).
    pub inner: Arc<CoreSolution>,
    /// The scenario solved.
    pub scenario: CoreScenario,
    /// The control law, built by the first `controls_at` (100 control searches and the rates
    /// at the nodes) and kept for the calls after it.
    law: OnceLock<ControlLaw>,
}

impl Solution {
    /// The Python object of `inner`, a solution of `scenario`.
    pub fn new(inner: Arc<CoreSolution>, scenario: CoreScenario) -> Self {
        Self {
            inner,
            scenario,
            law: OnceLock::new(),
        }
    }

    /// The control law, built on first use.
    fn law(&self) -> Result<&ControlLaw, Error> {
        if let Some(law) = self.law.get() {
            return Ok(law);
        }
        let law = Planner::new().control_law(&self.scenario, &self.inner)?;
        // Another thread may have set it meanwhile: either is the same law.
        Ok(self.law.get_or_init(|| law))
    }
}

/// Two 1-D float64 arrays (`Solution.controls_at`).
type ArrayPair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

#[pymethods]
impl Solution {
    /// Scenario name.
    #[getter]
    fn name(&self) -> Option<String> {
        self.inner.name.clone()
    }
    /// The solve converged (always true for a returned solution).
    #[getter]
    fn converged(&self) -> bool {
        self.inner.converged
    }
    /// Newton status of the last solve.
    #[getter]
    fn status(&self) -> String {
        self.inner.status.clone()
    }
    /// Final time (s).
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
    /// Largest angle of attack over the nodes (deg).
    #[getter]
    fn max_alpha_deg(&self) -> f64 {
        self.inner.max_alpha_deg
    }
    /// Smallest angle of attack over the nodes (deg).
    #[getter]
    fn min_alpha_deg(&self) -> f64 {
        self.inner.min_alpha_deg
    }
    /// Largest dynamic pressure over the nodes (psf).
    #[getter]
    fn max_qbar_psf(&self) -> f64 {
        self.inner.max_qbar_psf
    }
    /// Largest |bank| over the nodes (deg).
    #[getter]
    fn max_bank_deg(&self) -> f64 {
        self.inner.max_bank_deg
    }
    /// Newton iterations over all solves (continuation included).
    #[getter]
    fn newton_iterations(&self) -> usize {
        self.inner.newton_iterations
    }
    /// Continuation steps taken.
    #[getter]
    fn continuation_steps(&self) -> usize {
        self.inner.continuation_steps
    }
    /// The solution is the deferred correction of the midpoint solution (fourth order; the
    /// scenario's `solver.deferred_correction`).
    #[getter]
    fn corrected(&self) -> bool {
        self.inner.corrected
    }
    /// The relaxation of the switches between maxima of H the solution keeps (0: exact).
    #[getter]
    fn mix_eps(&self) -> f64 {
        self.inner.mix_eps
    }
    /// Half-width (m) over which the solution's US76 layer corners are rounded (0: exact).
    #[getter]
    fn corner_smoothing_m(&self) -> f64 {
        self.inner.corner_smoothing_m
    }
    /// How the solve started: "warm", or "cold (...)" saying which cold path it took.
    #[getter]
    fn start(&self) -> String {
        self.inner.start.clone()
    }
    /// Wall time of the solve (ms).
    #[getter]
    fn solve_time_ms(&self) -> f64 {
        self.inner.solve_time_ms
    }
    /// Grid intervals M (the histories have M + 1 nodes).
    #[getter]
    fn intervals(&self) -> usize {
        self.inner.intervals
    }
    /// Largest |dH/dalpha| over the nodes where alpha is interior (optimality check).
    #[getter]
    fn max_abs_dh_dalpha(&self) -> f64 {
        self.inner.max_abs_dh_dalpha
    }
    /// Derivatives of the final weight with respect to the scenario's inputs (lb per unit, the
    /// keys of `ghv solve --json`'s `sensitivities`), from the solution's multipliers.
    #[getter]
    fn sensitivities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in self.inner.sensitivities.items() {
            d.set_item(k, v)?;
        }
        Ok(d)
    }
    /// The extremal families of `solve(..., extremals=True)`: a list of dicts (`family`,
    /// `converged`, `final_weight_lb`, `final_time_s`, `max_bank_deg`, `dive_ft`, `start`,
    /// `newton_iterations`, `feasible`, `best`), this solution the best; None for a plain
    /// solve.
    #[getter]
    fn extremals<'py>(&self, py: Python<'py>) -> PyResult<Option<Vec<Bound<'py, PyDict>>>> {
        let Some(list) = &self.inner.extremals else {
            return Ok(None);
        };
        let mut out = Vec::with_capacity(list.len());
        for e in list {
            let d = PyDict::new(py);
            d.set_item("family", &e.family)?;
            d.set_item("converged", e.converged)?;
            d.set_item("final_weight_lb", e.final_weight_lb)?;
            d.set_item("final_time_s", e.final_time_s)?;
            d.set_item("max_bank_deg", e.max_bank_deg)?;
            d.set_item("dive_ft", e.dive_ft)?;
            d.set_item("start", &e.start)?;
            d.set_item("newton_iterations", e.newton_iterations)?;
            d.set_item("feasible", e.feasible)?;
            d.set_item("best", e.best)?;
            out.push(d);
        }
        Ok(Some(out))
    }
    /// The scenario solved.
    #[getter]
    fn scenario(&self) -> Scenario {
        Scenario {
            inner: self.scenario.clone(),
        }
    }

    /// Node histories: a dict of 1-D float64 arrays (M + 1 nodes), keyed like the JSON histories
    /// (`time_s`, `altitude_ft`, `inertial_speed_ft_s`, `alpha_deg`, `qbar_psf`, `weight_lb`, ...).
    #[getter]
    fn histories<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in &self.inner.histories {
            d.set_item(k, PyArray1::from_slice(py, v))?;
        }
        Ok(d)
    }

    /// The solution's control law at `times_s` (seconds from the start, clamped to the flight):
    /// the maximizer of H at the cubic-Hermite states and costates (`Planner::control_law`),
    /// which resolves fast roll reversals between the nodes. Returns `(alpha_deg, bank_deg)`,
    /// two 1-D float64 arrays. Raises `ConvergenceError`/`ValueError` for a non-finite time.
    /// The law is built by the first call and kept.
    fn controls_at<'py>(&self, py: Python<'py>, times_s: Vec<f64>) -> PyResult<ArrayPair<'py>> {
        let law = self.law()?;
        let (mut alpha, mut bank) = (Vec::with_capacity(times_s.len()), Vec::new());
        for t in times_s {
            let (a, r) = law.at(t).map_err(Error::from)?;
            alpha.push(a.to_degrees());
            bank.push(r.to_degrees());
        }
        Ok((
            PyArray1::from_slice(py, &alpha),
            PyArray1::from_slice(py, &bank),
        ))
    }

    /// The solution as `ghv solve --json` prints it.
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&*self.inner).map_err(|e| value_error(e.to_string()).into())
    }

    /// The JSON of `ghv solve --json` as a dict (histories as lists).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        py.import("json")?.call_method1("loads", (self.to_json()?,))
    }

    /// Writes the histories as CSV, one row per node, `time_s` first (as `ghv solve --csv`).
    fn to_csv(&self, path: PathBuf) -> PyResult<()> {
        self.inner
            .write_csv(&path)
            .map_err(|e| Error::from(e).into())
    }

    fn __repr__(&self) -> String {
        let s = &*self.inner;
        let name = match &s.name {
            Some(n) => format!("{n:?}: "),
            None => String::new(),
        };
        format!(
            "<ghv.Solution {name}{} after {:.2} s, {:.1} lb, {:.0} ft, {:.1} ft/s, {:.3} deg incl, {:.3} deg fpa; \
             alpha {:.2}..{:.2} deg, max qbar {:.0} psf; M = {}, {} start, {} Newton iterations, {:.0} ms>",
            s.status,
            s.final_time_s,
            s.final_weight_lb,
            s.final_altitude_ft,
            s.final_inertial_speed_ft_s,
            s.final_inclination_deg,
            s.final_flight_path_deg,
            s.min_alpha_deg,
            s.max_alpha_deg,
            s.max_qbar_psf,
            s.intervals,
            s.start,
            s.newton_iterations,
            s.solve_time_ms
        )
    }
}

/// The scenario of an argument, with the `nodes` override.
fn scenario_arg(
    arg: Option<&Bound<'_, PyAny>>,
    nodes: Option<usize>,
) -> Result<CoreScenario, Error> {
    let mut sc = Scenario::from_arg(arg)?;
    if nodes.is_some() {
        sc.solver.nodes = nodes;
        sc.validate()?;
    }
    Ok(sc)
}

/// Solves a scenario for the fuel-optimal ascent.
///
/// `scenario` is a `Scenario`, a TOML file path or TOML text (default: the nominal case);
/// `nodes` overrides the grid intervals M (default 100); `warm_start` is a previous solution
/// of a neighbouring scenario to continue from; `extremals=True` solves each extremal family
/// of the scenario from its own start (as `ghv solve --all-extremals`), returns the best and
/// lists them all in `Solution.extremals` (not with `warm_start`). The GIL is released while
/// the solver runs. Raises `ScenarioError` for a bad scenario and `ConvergenceError` when the
/// solve fails.
#[pyfunction]
#[pyo3(signature = (scenario=None, *, nodes=None, warm_start=None, extremals=false))]
pub fn solve(
    py: Python<'_>,
    scenario: Option<&Bound<'_, PyAny>>,
    nodes: Option<usize>,
    warm_start: Option<PyRef<'_, Solution>>,
    extremals: bool,
) -> PyResult<Solution> {
    let sc = scenario_arg(scenario, nodes)?;
    if extremals && warm_start.is_some() {
        return Err(value_error("extremals=True solves cold: no warm_start").into());
    }
    let warm = warm_start.map(|w| Arc::clone(&w.inner));
    let result = py.detach(|| {
        let mut planner = Planner::new();
        if extremals {
            planner.solve_extremals(&sc)
        } else {
            planner.solve(&sc, warm.as_deref())
        }
    });
    let sol = result.map_err(Error::from)?;
    Ok(Solution::new(Arc::new(sol), sc))
}

/// Solves many scenarios in parallel on Rust threads (one planner each), for sweeps.
///
/// Returns a list in the order of `scenarios`: a `Solution` for each solve that converged and
/// the exception (`ConvergenceError`, ...) for each that did not; nothing is raised for a
/// failed solve. A bad scenario raises `ScenarioError` before any solve starts. `threads`
/// defaults to the number of CPUs (at most one per scenario).
#[pyfunction]
#[pyo3(signature = (scenarios, *, threads=None, nodes=None))]
pub fn solve_many(
    py: Python<'_>,
    scenarios: &Bound<'_, PyAny>,
    threads: Option<usize>,
    nodes: Option<usize>,
) -> PyResult<Vec<Py<PyAny>>> {
    let mut list = Vec::new();
    for item in scenarios.try_iter()? {
        list.push(scenario_arg(Some(&item?), nodes)?);
    }
    if threads == Some(0) {
        return Err(value_error("threads must be at least 1").into());
    }
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = threads.unwrap_or(cpus).min(list.len()).max(1);
    let results = py.detach(|| run_parallel(&list, threads));
    list.into_iter()
        .zip(results)
        .map(|(sc, r)| match r {
            Ok(sol) => Solution::new(Arc::new(sol), sc)
                .into_pyobject(py)
                .map(|b| b.into_any().unbind()),
            Err(e) => Ok(to_exception(py, Error::from(e))),
        })
        .collect()
}

/// Solves `list` on `threads` threads taking the next scenario from a shared counter.
fn run_parallel(list: &[CoreScenario], threads: usize) -> Vec<Result<CoreSolution, PlanError>> {
    let next = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<Result<CoreSolution, PlanError>>>> =
        list.iter().map(|_| Mutex::new(None)).collect();
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| {
                let mut planner = Planner::new();
                for i in std::iter::repeat_with(|| next.fetch_add(1, Ordering::Relaxed))
                    .take_while(|&i| i < list.len())
                {
                    let r = planner.solve(&list[i], None);
                    if let Ok(mut slot) = slots[i].lock() {
                        *slot = Some(r);
                    }
                }
            });
        }
    });
    slots
        .into_iter()
        .map(|m| {
            m.into_inner()
                .ok()
                .flatten()
                .unwrap_or(Err(PlanError::Model(ghv_core::Error::Invalid {
                    what: "solver thread panicked",
                })))
        })
        .collect()
}
