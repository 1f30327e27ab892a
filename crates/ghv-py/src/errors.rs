//! Every conversion of a ghv error into a Python exception, and the exception classes.

use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::IntoPyObjectExt;

create_exception!(
    ghv,
    ScenarioError,
    PyValueError,
    "An invalid scenario: an unknown key, a value out of range or an infeasible combination.\n\n\
     `key` names the offending key, dotted (`initial.altitude_ft`); empty for a TOML syntax error."
);
create_exception!(
    ghv,
    ConvergenceError,
    PyRuntimeError,
    "A solve that ran and did not converge.\n\n\
     `status` is the Newton status of the last solve (`LineSearchStalled`, `Stalled`, \
     `MaxIterations`, ...), `iterations` the Newton iterations over all solves, `link` the \
     continuation link that failed and `reached` how far along it the homotopy got (0 to 1)."
);
create_exception!(
    ghv,
    InfeasibleError,
    ConvergenceError,
    "A target refused before the solve: it fails a necessary condition of reachability.\n\n\
     `condition` names it (`target_mach`: the target's Mach number is beyond the models'; \
     `thrust_drag`: beyond the speed where thrust can beat drag, the energy bound), \
     `target_speed_ft_s` and `max_speed_ft_s` are the target's speed and the bound's, \
     `excess_ft_s` their difference. `status` is \"Infeasible\", `iterations` 0, `link` \"\" and \
     `reached` 0 (as a `ConvergenceError`)."
);
create_exception!(
    ghv,
    SimulationError,
    PyRuntimeError,
    "A simulation that could not complete its flight (a truth model left its envelope, ...).\n\n\
     `time_s` is the simulated time of the failure (s) and `message` what happened."
);
create_exception!(
    ghv,
    ModelError,
    PyValueError,
    "A model input out of the model's envelope, or not finite."
);

/// Errors of the bindings, converted to Python exceptions by [`From<Error> for PyErr`].
#[derive(Debug)]
pub enum Error {
    /// Bad scenario (`ghv.ScenarioError`).
    Scenario(ghv_guidance::ScenarioError),
    /// Failed plan (`ghv.ConvergenceError`, or `ghv.ScenarioError` for a scenario error).
    Plan(ghv_guidance::PlanError),
    /// A simulated flight that could not complete (`ghv.SimulationError`).
    Flight {
        /// Simulated time of the failure (s).
        time_s: f64,
        /// What happened.
        message: String,
    },
    /// Model input error outside a solve (`ghv.ModelError`).
    Model(ghv_core::Error),
    /// A file could not be read or written (`OSError`).
    Io(String, std::io::Error),
    /// Already a Python exception.
    Py(PyErr),
}

impl From<ghv_guidance::csv::CsvError> for Error {
    fn from(e: ghv_guidance::csv::CsvError) -> Self {
        Error::Io(e.path.display().to_string(), e.source)
    }
}

impl From<ghv_guidance::ScenarioError> for Error {
    fn from(e: ghv_guidance::ScenarioError) -> Self {
        Error::Scenario(e)
    }
}

impl From<ghv_guidance::PlanError> for Error {
    fn from(e: ghv_guidance::PlanError) -> Self {
        match e {
            ghv_guidance::PlanError::Scenario(s) => Error::Scenario(s),
            other => Error::Plan(other),
        }
    }
}

impl From<ghv_guidance::sim::SimError> for Error {
    fn from(e: ghv_guidance::sim::SimError) -> Self {
        match e {
            ghv_guidance::sim::SimError::Plan(p) => Error::from(p),
            ghv_guidance::sim::SimError::Flight { time_s, message } => {
                Error::Flight { time_s, message }
            }
        }
    }
}

impl From<ghv_core::Error> for Error {
    fn from(e: ghv_core::Error) -> Self {
        Error::Model(e)
    }
}

impl From<PyErr> for Error {
    fn from(e: PyErr) -> Self {
        Error::Py(e)
    }
}

/// An exception instance with attributes set on it.
fn with_attrs(err: PyErr, attrs: &[(&str, Py<PyAny>)]) -> PyErr {
    Python::attach(|py| {
        let v = err.value(py);
        for (k, a) in attrs {
            // Exception instances take any attribute; a failure here would be a bug in pyo3.
            let _ = v.setattr(*k, a.bind(py));
        }
    });
    err
}

fn obj<'py, T: IntoPyObject<'py>>(py: Python<'py>, v: T) -> Py<PyAny> {
    v.into_py_any(py).unwrap_or_else(|_| py.None())
}

impl From<Error> for PyErr {
    fn from(e: Error) -> PyErr {
        match e {
            Error::Scenario(s) => {
                let err = ScenarioError::new_err(s.to_string());
                let key = Python::attach(|py| obj(py, s.key.clone()));
                with_attrs(err, &[("key", key)])
            }
            Error::Plan(ghv_guidance::PlanError::Infeasible(why)) => {
                let msg = ghv_guidance::PlanError::Infeasible(why).to_string();
                let (target, max) = match why {
                    ghv_core::ocp::Infeasibility::TargetMach {
                        target_speed_ft_s,
                        max_speed_ft_s,
                        ..
                    }
                    | ghv_core::ocp::Infeasibility::ThrustDrag {
                        target_speed_ft_s,
                        max_speed_ft_s,
                        ..
                    } => (target_speed_ft_s, max_speed_ft_s),
                };
                let attrs = Python::attach(|py| {
                    [
                        ("status", obj(py, "Infeasible")),
                        ("iterations", obj(py, 0usize)),
                        ("link", obj(py, "")),
                        ("reached", obj(py, 0.0)),
                        ("condition", obj(py, why.name())),
                        ("target_speed_ft_s", obj(py, target)),
                        ("max_speed_ft_s", obj(py, max)),
                        ("excess_ft_s", obj(py, why.excess_ft_s())),
                    ]
                });
                with_attrs(InfeasibleError::new_err(msg), &attrs)
            }
            Error::Plan(p) => {
                let msg = p.to_string();
                let (status, iterations, link, reached) = match &p {
                    ghv_guidance::PlanError::NotConverged {
                        status,
                        iterations,
                        link,
                        reached,
                        ..
                    } => (status.clone(), *iterations, link.clone(), *reached),
                    // A model error met during the solve: the solve failed without a Newton status.
                    _ => ("ModelError".to_string(), 0, String::new(), 0.0),
                };
                let attrs = Python::attach(|py| {
                    [
                        ("status", obj(py, status)),
                        ("iterations", obj(py, iterations)),
                        ("link", obj(py, link)),
                        ("reached", obj(py, reached)),
                    ]
                });
                with_attrs(ConvergenceError::new_err(msg), &attrs)
            }
            Error::Flight { time_s, message } => {
                let err = SimulationError::new_err(format!(
                    "simulation failed at t = {time_s:.2} s: {message}"
                ));
                let attrs = Python::attach(|py| {
                    [("time_s", obj(py, time_s)), ("message", obj(py, message))]
                });
                with_attrs(err, &attrs)
            }
            Error::Model(m) => ModelError::new_err(m.to_string()),
            Error::Io(path, io) => PyOSError::new_err(format!("{path}: {io}")),
            Error::Py(p) => p,
        }
    }
}

/// The exception object of an error (for lists of results such as `solve_many`'s).
pub fn to_exception(py: Python<'_>, e: Error) -> Py<PyAny> {
    let err: PyErr = e.into();
    err.into_value(py).into_any()
}

/// A `ScenarioError` for `key`.
pub fn bad_key(key: &str, message: impl Into<String>) -> Error {
    Error::Scenario(ghv_guidance::ScenarioError {
        key: key.into(),
        message: message.into(),
    })
}

/// `ValueError` with a message.
pub fn value_error(message: impl Into<String>) -> Error {
    Error::Py(PyValueError::new_err(message.into()))
}
