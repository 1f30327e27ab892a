//! The models on 1-D arrays, for `ghv.models` (which broadcasts and reshapes).

use crate::errors::{value_error, Error};
use ghv_core::atmosphere::{Atmosphere, Us76};
use ghv_core::units::DEG;
use ghv_core::vehicle::{Aerodynamics, GhameAero, GhameEngine, ModelSource};
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;

type Arrays<'py, const N: usize> = [Bound<'py, PyArray1<f64>>; N];

fn arrays<'py, const N: usize>(py: Python<'py>, cols: [Vec<f64>; N]) -> Arrays<'py, N> {
    cols.map(|c| PyArray1::from_vec(py, c))
}

/// An element's error, with its index when there are several.
fn at(i: usize, n: usize, e: ghv_core::Error) -> Error {
    if n == 1 {
        Error::Model(e)
    } else {
        Error::Py(crate::errors::ModelError::new_err(format!(
            "element {i}: {e}"
        )))
    }
}

/// US76 at each altitude (ft): density (slug/ft^3), pressure (psf), temperature (R), speed of
/// sound (ft/s).
#[pyfunction]
pub fn us76_arrays<'py>(
    py: Python<'py>,
    altitude_ft: PyReadonlyArray1<'py, f64>,
) -> PyResult<Arrays<'py, 4>> {
    let h = altitude_ft.as_array();
    let n = h.len();
    let atm = Us76::default();
    let mut cols: [Vec<f64>; 4] = core::array::from_fn(|_| Vec::with_capacity(n));
    for (i, &x) in h.iter().enumerate() {
        let s = atm.sample(x).map_err(|e| at(i, n, e))?;
        cols[0].push(s.density);
        cols[1].push(s.pressure);
        cols[2].push(s.temperature);
        cols[3].push(s.speed_of_sound);
    }
    Ok(arrays(py, cols))
}

/// GHAME at each (Mach, alpha [deg], throttle): CL, CD, CA, CN, CT, Isp (s).
#[pyfunction]
pub fn ghame_arrays<'py>(
    py: Python<'py>,
    mach: PyReadonlyArray1<'py, f64>,
    alpha_deg: PyReadonlyArray1<'py, f64>,
    throttle: PyReadonlyArray1<'py, f64>,
    source: &str,
) -> PyResult<Arrays<'py, 6>> {
    let source = match source {
        "fit" => ModelSource::Fit,
        "table" => ModelSource::Table,
        s => return Err(value_error(format!("source is \"fit\" or \"table\", not {s:?}")).into()),
    };
    let (m, a, p) = (mach.as_array(), alpha_deg.as_array(), throttle.as_array());
    let n = m.len();
    if a.len() != n || p.len() != n {
        return Err(value_error(format!(
            "mach, alpha_deg and throttle have lengths {}, {}, {}: they must be equal",
            n,
            a.len(),
            p.len()
        ))
        .into());
    }
    let aero = GhameAero {
        source,
        ..GhameAero::default()
    };
    let engine = GhameEngine {
        source,
        ..GhameEngine::default()
    };
    let mut cols: [Vec<f64>; 6] = core::array::from_fn(|_| Vec::with_capacity(n));
    for i in 0..n {
        let alpha = a[i] / DEG;
        let c = aero
            .coefficient_values(m[i], alpha)
            .map_err(|e| at(i, n, e))?;
        let ct = engine
            .capture_coefficient(m[i], alpha)
            .map_err(|e| at(i, n, e))?;
        let isp = engine
            .specific_impulse(m[i], p[i])
            .map_err(|e| at(i, n, e))?;
        for (col, v) in cols.iter_mut().zip([c.cl, c.cd, c.ca, c.cn, ct.v, isp.v]) {
            col.push(v);
        }
    }
    Ok(arrays(py, cols))
}
