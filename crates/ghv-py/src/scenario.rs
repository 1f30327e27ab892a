//! `ghv.Scenario`: the TOML scenario of `ghv solve`, from a file, a string or keyword arguments.

use crate::errors::{bad_key, Error};
use ghv_guidance::Scenario as CoreScenario;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString};
use std::path::PathBuf;
use toml::{Table, Value};

/// A scenario: initial state, target, Earth model, constraints and solver options, and for
/// `ghv.simulate` the guidance, truth-model and tolerance options.
///
/// `Scenario(source=None, **kwargs)`: `source` is a TOML file path (str or os.PathLike) or TOML
/// text; keyword arguments set keys on top of it, either flat (`initial_altitude_ft=70000`) or
/// as one dict per table (`initial={"altitude_ft": 70000}`), plus `name`. Every key is optional
/// with the nominal defaults; unknown keys and bad values raise `ghv.ScenarioError`.
///
/// The tables (the TOML schema of `ghv solve` and `ghv simulate`; `Scenario().to_dict()` shows
/// every default): `initial` (altitude_ft, speed_ft_s, flight_path_deg, heading_deg,
/// velocity_frame, latitude_deg, longitude_deg, weight_lb), `target` (altitude_ft, speed_ft_s,
/// inclination_deg, flight_path_deg), `earth` (rotating), `constraints` (alpha_min_deg,
/// alpha_max_deg, max_bank_deg), `model` (density_factor, thrust_factor, cl0_factor: the planning
/// models), `solver` (nodes, max_nodes, deferred_correction, reversal_grid,
/// max_newton_iterations); read by `ghv.simulate` only: `guidance`
/// (rate_hz, freeze_tf_s, open_loop_last_s, wind, smooth_models, qbar_max_psf, qbar_lookahead_s, throttle_min,
/// max_cycle_iterations, real_time_iterations, reuse_factorization), `truth` (density_factor, density_sinusoid, thrust_factor, cl0_factor,
/// wind, step_s, attitude_lag_s) and `tolerance` (altitude_ft, speed_ft_s, flight_path_deg,
/// inclination_deg). A wind is "none" (the default), "default" (the profile shipped for guidance
/// or for truth) or a CSV file path. So `truth_density_factor=0.9` and
/// `truth={"density_factor": 0.9}` are the same dispersion.
#[pyclass(name = "Scenario", module = "ghv", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct Scenario {
    /// The scenario, validated.
    pub inner: CoreScenario,
}

/// The tables of the schema (the top-level keys besides `name`).
fn tables() -> Vec<String> {
    match Value::try_from(CoreScenario::default()) {
        Ok(Value::Table(t)) => t.keys().cloned().collect(),
        _ => Vec::new(),
    }
}

/// Deserializes a scenario, naming the first bad key of `t` (unknown, or a value of the wrong type),
/// then validates it.
pub fn from_table(t: Table) -> Result<CoreScenario, Error> {
    let probe = |v: Table, key: &str| -> Result<(), Error> {
        Value::Table(v)
            .try_into::<CoreScenario>()
            .map(|_| ())
            .map_err(|e| bad_key(key, ghv_guidance::scenario::toml_message(&e)))
    };
    for (k, v) in &t {
        let shallow = match v {
            Value::Table(_) => Value::Table(Table::new()),
            other => other.clone(),
        };
        probe(Table::from_iter([(k.clone(), shallow)]), k)?;
        if let Value::Table(inner) = v {
            for (kk, vv) in inner {
                let one = Table::from_iter([(kk.clone(), vv.clone())]);
                probe(
                    Table::from_iter([(k.clone(), Value::Table(one))]),
                    &format!("{k}.{kk}"),
                )?;
            }
        }
    }
    let sc: CoreScenario = Value::Table(t)
        .try_into()
        .map_err(|e| bad_key("", ghv_guidance::scenario::toml_message(&e)))?;
    sc.validate()?;
    Ok(sc)
}

/// Parses TOML text to a table (syntax errors name no key).
fn parse(text: &str) -> Result<Table, Error> {
    text.parse::<Table>()
        .map_err(|e| bad_key("", ghv_guidance::scenario::toml_message(&e)))
}

/// TOML text of a `source` argument: the file it names, or the text itself.
///
/// A str is read as a file when it has no newline, `=` or `[` and names an existing file or
/// ends in `.toml`; otherwise it is TOML text.
pub(crate) fn source_text(source: &Bound<'_, PyAny>) -> Result<String, Error> {
    let read =
        |p: PathBuf| std::fs::read_to_string(&p).map_err(|e| Error::Io(p.display().to_string(), e));
    if let Ok(s) = source.cast::<PyString>() {
        let s: String = s.extract()?;
        let s = s.as_str();
        let looks_like_path = !s.contains(['\n', '=', '[']) && !s.trim().is_empty();
        if looks_like_path && (std::path::Path::new(s).is_file() || s.ends_with(".toml")) {
            return read(PathBuf::from(s));
        }
        return Ok(s.to_string());
    }
    if source.hasattr("__fspath__")? {
        return read(source.extract::<PathBuf>()?);
    }
    Err(crate::errors::value_error(format!(
        "a scenario source is a file path or TOML text, not {}",
        source.get_type().name()?
    )))
}

/// A Python value as a TOML value (`None` for a Python `None`: the key keeps its default).
fn to_toml(key: &str, v: &Bound<'_, PyAny>) -> Result<Option<Value>, Error> {
    if v.is_none() {
        return Ok(None);
    }
    if v.is_instance_of::<PyBool>() {
        return Ok(Some(Value::Boolean(v.extract()?)));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(Some(Value::Integer(v.extract()?)));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(Some(Value::Float(v.extract()?)));
    }
    if let Ok(s) = v.cast::<PyString>() {
        return Ok(Some(Value::String(s.extract()?)));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = Table::new();
        for (k, vv) in d.iter() {
            let k: String = k.extract()?;
            if let Some(x) = to_toml(&format!("{key}.{k}"), &vv)? {
                t.insert(k, x);
            }
        }
        return Ok(Some(Value::Table(t)));
    }
    // numpy scalars and other numbers.
    if let Ok(i) = v.extract::<i64>() {
        return Ok(Some(Value::Integer(i)));
    }
    if let Ok(f) = v.extract::<f64>() {
        return Ok(Some(Value::Float(f)));
    }
    Err(bad_key(
        key,
        format!(
            "a {} is not a scenario value (number, bool, str or dict)",
            v.get_type().name()?
        ),
    ))
}

/// Keyword arguments as a TOML table: `name`, `table={...}` or `table_key=value`.
fn kwargs_table(kwargs: &Bound<'_, PyDict>) -> Result<Table, Error> {
    let tables = tables();
    let mut out = Table::new();
    for (k, v) in kwargs.iter() {
        let k: String = k.extract()?;
        if tables.contains(&k) {
            match to_toml(&k, &v)? {
                Some(Value::Table(t)) => merge(&mut out, Table::from_iter([(k, Value::Table(t))])),
                Some(_) => return Err(bad_key(&k, "expected a dict of keys")),
                None => {}
            }
            continue;
        }
        if k == "name" {
            if let Some(x) = to_toml(&k, &v)? {
                out.insert(k, x);
            }
            continue;
        }
        let Some(table) = tables.iter().find(|t| {
            k.len() > t.len() + 1 && k.starts_with(t.as_str()) && k.as_bytes()[t.len()] == b'_'
        }) else {
            return Err(bad_key(
                &k,
                format!(
                    "unknown keyword argument: expected name, one of the tables ({}) or <table>_<key>",
                    tables.join(", ")
                ),
            ));
        };
        let key = &k[table.len() + 1..];
        if let Some(x) = to_toml(&format!("{table}.{key}"), &v)? {
            let one = Table::from_iter([(key.to_string(), x)]);
            merge(
                &mut out,
                Table::from_iter([(table.clone(), Value::Table(one))]),
            );
        }
    }
    Ok(out)
}

/// Merges `top` into `base`, table by table (keys of `top` win).
fn merge(base: &mut Table, top: Table) {
    for (k, v) in top {
        match (base.get_mut(&k), v) {
            (Some(Value::Table(b)), Value::Table(t)) => merge(b, t),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// A TOML value as a Python object.
pub fn toml_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        Value::Float(f) => f.into_pyobject(py)?.into_any(),
        Value::Boolean(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(toml_to_py(py, x)?)?;
            }
            l.into_any()
        }
        Value::Table(t) => {
            let d = PyDict::new(py);
            for (k, x) in t {
                d.set_item(k, toml_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

impl Scenario {
    /// A Scenario from an argument that is a `Scenario`, a path or TOML text, or `None` (nominal).
    pub fn from_arg(arg: Option<&Bound<'_, PyAny>>) -> Result<CoreScenario, Error> {
        match arg {
            None => Ok(CoreScenario::nominal()),
            Some(a) if a.is_none() => Ok(CoreScenario::nominal()),
            Some(a) => {
                if let Ok(s) = a.cast::<Scenario>() {
                    return Ok(s.get().inner.clone());
                }
                from_table(parse(&source_text(a)?)?)
            }
        }
    }

    fn table(&self) -> Table {
        match Value::try_from(&self.inner) {
            Ok(Value::Table(t)) => t,
            _ => Table::new(),
        }
    }
}

#[pymethods]
impl Scenario {
    #[new]
    #[pyo3(signature = (source=None, **kwargs))]
    fn new(
        source: Option<&Bound<'_, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let mut t = match source {
            Some(s) if !s.is_none() => parse(&source_text(s)?)?,
            _ => {
                // The nominal case, named like `ghv solve` names it, unless kwargs change it.
                let mut t = Table::new();
                if kwargs.is_none_or(|k| k.is_empty()) {
                    t.insert("name".into(), Value::String("nominal".into()));
                }
                t
            }
        };
        if let Some(k) = kwargs {
            merge(&mut t, kwargs_table(k)?);
        }
        Ok(Self {
            inner: from_table(t)?,
        })
    }

    /// A scenario from TOML text.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        Ok(Self {
            inner: from_table(parse(text)?)?,
        })
    }

    /// A scenario from a TOML file.
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<Self> {
        let text =
            std::fs::read_to_string(&path).map_err(|e| Error::Io(path.display().to_string(), e))?;
        Self::from_toml(&text)
    }

    /// The built-in nominal scenario (85,000 ft, 5,500 ft/s, 280,000 lb to 130,000 ft,
    /// 14,000 ft/s, 51.6 deg, 0 deg).
    #[staticmethod]
    fn nominal() -> Self {
        Self {
            inner: CoreScenario::nominal(),
        }
    }

    /// A copy with keys changed (the same keyword arguments as the constructor).
    #[pyo3(signature = (**kwargs))]
    fn replace(&self, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut t = self.table();
        if let Some(k) = kwargs {
            merge(&mut t, kwargs_table(k)?);
        }
        Ok(Self {
            inner: from_table(t)?,
        })
    }

    /// The scenario as TOML text (the schema of `ghv solve`).
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// The scenario as a dict of tables (what `to_toml` writes).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        toml_to_py(py, &Value::Table(self.table()))
    }

    /// Scenario name, if any.
    #[getter]
    fn name(&self) -> Option<String> {
        self.inner.name.clone()
    }

    fn __repr__(&self) -> String {
        let i = &self.inner.initial;
        let t = &self.inner.target;
        let name = match &self.inner.name {
            Some(n) => format!("{n:?}: "),
            None => String::new(),
        };
        format!(
            "<ghv.Scenario {name}{:.0} ft, {:.0} ft/s, {:.0} lb -> {:.0} ft, {:.0} ft/s, {} deg incl, {} deg fpa>",
            i.altitude_ft,
            i.speed_ft_s,
            i.weight_lb,
            t.altitude_ft,
            t.speed_ft_s,
            t.inclination_deg,
            t.flight_path_deg
        )
    }
}
