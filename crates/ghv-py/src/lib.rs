//! Python bindings of ghv: the extension module `ghv._ghv` of the Python package `ghv`
//! (crates/ghv-py/python/ghv), built by maturin.
//!
//! Mirror classes (`Scenario`, `Solution`, `SimResult`) wrap the ghv-guidance types; every error
//! conversion is in [`errors`]. Solves and simulations release the GIL; `solve_many` and
//! campaigns run on Rust threads.
#![deny(missing_docs)]

pub mod campaign;
pub mod errors;
pub mod models;
pub mod scenario;
pub mod sim;
pub mod solution;

use pyo3::prelude::*;

/// The extension module `ghv._ghv` (re-exported by the `ghv` package).
#[pymodule]
fn _ghv(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_INTERVALS", ghv_guidance::MAX_INTERVALS)?;
    m.add("ScenarioError", py.get_type::<errors::ScenarioError>())?;
    m.add(
        "ConvergenceError",
        py.get_type::<errors::ConvergenceError>(),
    )?;
    m.add("InfeasibleError", py.get_type::<errors::InfeasibleError>())?;
    m.add("ModelError", py.get_type::<errors::ModelError>())?;
    m.add("SimulationError", py.get_type::<errors::SimulationError>())?;
    m.add_class::<scenario::Scenario>()?;
    m.add_class::<solution::Solution>()?;
    m.add_class::<sim::SimResult>()?;
    m.add_function(wrap_pyfunction!(solution::solve, m)?)?;
    m.add_function(wrap_pyfunction!(solution::solve_many, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(campaign::_campaign_spec, m)?)?;
    m.add_function(wrap_pyfunction!(campaign::_campaign_runs, m)?)?;
    m.add_function(wrap_pyfunction!(campaign::_campaign_summary, m)?)?;
    m.add_function(wrap_pyfunction!(models::us76_arrays, m)?)?;
    m.add_function(wrap_pyfunction!(models::ghame_arrays, m)?)?;
    Ok(())
}
