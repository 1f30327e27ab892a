//! The Rust half of `ghv.campaign` (crates/ghv-py/python/ghv/campaign.py): the spec check, the
//! runs of a list of ids (on the Rust thread pool), the summary of gathered records. The
//! Python half chooses the thread pool or an executor and gathers; both fly the same
//! [`run_one`], so a run's record depends on the campaign seed and its id only.

use crate::errors::{value_error, Error};
use ghv_guidance::campaign::{run_one, CampaignSpec, RunRecord, Summary};
use ghv_guidance::sim::Nominal;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// The last nominal plan, by spec text: a worker process given many chunks of one campaign
/// plans it once.
static NOMINAL: Mutex<Option<(String, Arc<Nominal>)>> = Mutex::new(None);

fn parse(text: &str) -> Result<CampaignSpec, Error> {
    CampaignSpec::from_toml(text).map_err(Error::Scenario)
}

fn nominal(text: &str, spec: &CampaignSpec) -> Result<Arc<Nominal>, Error> {
    if let Ok(guard) = NOMINAL.lock() {
        if let Some((t, n)) = guard.as_ref() {
            if t == text {
                return Ok(n.clone());
            }
        }
    }
    let n = Arc::new(Nominal::plan(&spec.scenario).map_err(Error::from)?);
    if let Ok(mut guard) = NOMINAL.lock() {
        *guard = Some((text.to_string(), n.clone()));
    }
    Ok(n)
}

/// `(text, info)`: the spec's TOML text (read from a path, or the text itself) after checking
/// it, and a dict of its `[campaign]` settings (`runs`, `seed`, `threads`), `name` and
/// `tolerance` (the four terminal tolerances).
#[pyfunction]
pub fn _campaign_spec<'py>(
    py: Python<'py>,
    spec: &Bound<'py, PyAny>,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let text = crate::scenario::source_text(spec)?;
    let s = parse(&text)?;
    let info = PyDict::new(py);
    info.set_item("runs", s.settings.runs)?;
    info.set_item("seed", s.settings.seed)?;
    info.set_item("threads", s.settings.threads)?;
    info.set_item("name", s.scenario.name.clone())?;
    let tol = PyDict::new(py);
    let t = &s.scenario.tolerance;
    tol.set_item("altitude_ft", t.altitude_ft)?;
    tol.set_item("speed_ft_s", t.speed_ft_s)?;
    tol.set_item("flight_path_deg", t.flight_path_deg)?;
    tol.set_item("inclination_deg", t.inclination_deg)?;
    info.set_item("tolerance", tol)?;
    Ok((text, info))
}

/// The `runs.jsonl` lines of runs `ids` of the campaign `text` under `seed`, in the order of
/// `ids`, flown on `threads` Rust threads (0: all cores), the GIL released. With `progress`,
/// a count on stderr.
#[pyfunction]
#[pyo3(signature = (text, seed, ids, threads=0, progress=false))]
pub fn _campaign_runs(
    py: Python<'_>,
    text: &str,
    seed: u64,
    ids: Vec<u64>,
    threads: usize,
    progress: bool,
) -> PyResult<Vec<String>> {
    let spec = parse(text)?;
    let out = py.detach(|| -> Result<Vec<String>, Error> {
        let nominal = nominal(text, &spec)?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| value_error(format!("cannot start the thread pool: {e}")))?;
        let done = AtomicU64::new(0);
        let n = ids.len();
        let lines: Vec<Result<String, String>> = pool.install(|| {
            ids.par_iter()
                .map(|&id| {
                    let r = run_one(&spec, &nominal, seed, id);
                    if progress {
                        let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                        eprint!("\rghv.campaign: {k}/{n} runs");
                        if k as usize == n {
                            eprintln!();
                        }
                    }
                    serde_json::to_string(&r).map_err(|e| e.to_string())
                })
                .collect()
        });
        lines.into_iter().map(|l| l.map_err(value_error)).collect()
    })?;
    Ok(out)
}

/// The `summary.json` text of gathered `runs.jsonl` lines (any order; sorted by id here).
#[pyfunction]
pub fn _campaign_summary(seed: u64, lines: Vec<String>) -> PyResult<String> {
    let mut records = Vec::with_capacity(lines.len());
    for l in &lines {
        let r: RunRecord = serde_json::from_str(l)
            .map_err(|e| value_error(format!("not a campaign run record: {e}")))?;
        records.push(r);
    }
    records.sort_by_key(|r| r.id);
    let s = Summary::of(seed, &records);
    serde_json::to_string(&s).map_err(|e| value_error(e.to_string()).into())
}
