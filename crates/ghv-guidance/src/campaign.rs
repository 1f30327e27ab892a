//! Monte Carlo campaigns (`ghv campaign`): many seeded closed-loop runs of one scenario with
//! every dispersion drawn at once, a success rate with its confidence bound, every run
//! reproducible from its id.
//!
//! - Spec: a `ghv simulate` scenario plus `[campaign]` (runs, seed, threads) and
//!   `[dispersions]`, each key a [`Distribution`]. Every dispersion is a `[truth]` key of the
//!   same name, or a `[faults]` key (see [`DISPERSION_KEYS`]), so one nominal plan serves every
//!   run.
//! - Seeds: run `id` draws from a SplitMix64 stream started at `splitmix64(seed ^ id)`
//!   ([`run_seed`]), in the fixed order of [`DISPERSION_KEYS`]: a run's draws depend on the
//!   campaign seed and its id only, never on the thread count or the order runs finish in.
//! - Summary: the success rate and its 90 % one-sided Clopper-Pearson lower bound
//!   ([`clopper_pearson_lower`]), the final-weight spread, the worst terminal errors.

use crate::scenario::{Scenario, ScenarioError};
use crate::sim::{percentile, simulate_with, Nominal, SimError, SimOptions};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;

/// The dispersion keys a campaign accepts, in draw order; each sets the `[truth]` key of the
/// same name (the three `density_sinusoid_*` keys also turn the sinusoid on), the last eight
/// the `[faults]` key of the same name (`budget_zero_cycles` rounded): a campaign can draw when
/// a fault strikes. New keys go at the end: the draws of existing specs stay as they were.
pub const DISPERSION_KEYS: [&str; 22] = [
    "density_factor",
    "density_sinusoid_amplitude",
    "density_sinusoid_wavelength_km",
    "density_sinusoid_phase_deg",
    "thrust_factor",
    "cl0_factor",
    "wind_scale",
    "wind_direction_deg",
    "initial_altitude_error_ft",
    "initial_speed_error_ft_s",
    "initial_flight_path_error_deg",
    "initial_heading_error_deg",
    "initial_weight_error_lb",
    "attitude_lag_s",
    "nav_nan_at_s",
    "nav_jump_at_s",
    "nav_jump_ft",
    "throttle_stuck_at_s",
    "budget_zero_at_s",
    "budget_zero_cycles",
    "late_cycle_at_s",
    "late_cycle_s",
];

/// Most runs one campaign may ask for.
pub const MAX_RUNS: u64 = 10_000_000;

/// One dispersion's distribution.
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// Always this value (`key = 1.05`).
    Fixed(f64),
    /// Gaussian (`{ normal = [mean, sigma] }`, sigma >= 0).
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        sigma: f64,
    },
    /// Uniform on [lo, hi) (`{ uniform = [lo, hi] }`, lo <= hi).
    Uniform {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// One of the values, equally likely (`{ choice = [a, b, ...] }`, at least one).
    Choice(Vec<f64>),
}

/// `[campaign]`: the defaults of the command-line options.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CampaignSettings {
    /// Number of runs (ids 0..runs).
    pub runs: u64,
    /// Campaign seed.
    pub seed: u64,
    /// Worker threads; 0: all cores.
    pub threads: usize,
}

impl Default for CampaignSettings {
    fn default() -> Self {
        Self {
            runs: 100,
            seed: 1,
            threads: 0,
        }
    }
}

impl CampaignSettings {
    /// Checks the values: 1 to [`MAX_RUNS`] runs, at most 1024 threads.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        if !(1..=MAX_RUNS).contains(&self.runs) {
            return Err(bad(
                "campaign.runs",
                format!("{} is outside [1, {MAX_RUNS}]", self.runs),
            ));
        }
        if self.threads > 1024 {
            return Err(bad(
                "campaign.threads",
                format!("{} is outside [0, 1024]", self.threads),
            ));
        }
        Ok(())
    }
}

/// A campaign: the scenario, its settings and its dispersions (in [`DISPERSION_KEYS`] order).
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignSpec {
    /// The scenario every run starts from.
    pub scenario: Scenario,
    /// `[campaign]`.
    pub settings: CampaignSettings,
    /// `[dispersions]`, in draw order.
    pub dispersions: Vec<(&'static str, Distribution)>,
}

fn bad(key: &str, message: impl Into<String>) -> ScenarioError {
    ScenarioError {
        key: key.into(),
        message: message.into(),
    }
}

/// A TOML number (integer or float) as f64.
fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

fn finite(key: &str, x: f64) -> Result<f64, ScenarioError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(bad(key, format!("{x} is not a finite number")))
    }
}

impl Distribution {
    /// Parses a distribution: a number, or a one-key table `normal`, `uniform` or `choice`.
    pub fn from_toml(key: &str, v: &toml::Value) -> Result<Self, ScenarioError> {
        const WANT: &str = "expected a number, { normal = [mean, sigma] }, { uniform = [lo, hi] } or { choice = [...] }";
        if let Some(x) = number(v) {
            return Ok(Self::Fixed(finite(key, x)?));
        }
        let Some(t) = v.as_table() else {
            return Err(bad(key, WANT));
        };
        let mut it = t.iter();
        let (Some((kind, args)), None) = (it.next(), it.next()) else {
            return Err(bad(key, WANT));
        };
        let Some(arr) = args.as_array() else {
            return Err(bad(key, format!("{kind}: expected an array of numbers")));
        };
        let mut xs = Vec::with_capacity(arr.len());
        for a in arr {
            let x = number(a).ok_or_else(|| bad(key, format!("{kind}: {a} is not a number")))?;
            xs.push(finite(key, x)?);
        }
        match (kind.as_str(), xs.as_slice()) {
            ("normal", &[mean, sigma]) if sigma >= 0.0 => Ok(Self::Normal { mean, sigma }),
            ("normal", &[_, sigma]) => Err(bad(key, format!("normal: sigma {sigma} is negative"))),
            ("normal", _) => Err(bad(key, "normal: expected [mean, sigma]")),
            ("uniform", &[lo, hi]) if lo <= hi => Ok(Self::Uniform { lo, hi }),
            ("uniform", &[lo, hi]) => Err(bad(key, format!("uniform: lo {lo} is above hi {hi}"))),
            ("uniform", _) => Err(bad(key, "uniform: expected [lo, hi]")),
            ("choice", []) => Err(bad(key, "choice: expected at least one value")),
            ("choice", _) => Ok(Self::Choice(xs)),
            (other, _) => Err(bad(key, format!("unknown distribution {other}: {WANT}"))),
        }
    }

    /// One draw from `rng`.
    pub fn draw(&self, rng: &mut SplitMix64) -> f64 {
        match self {
            Self::Fixed(x) => *x,
            Self::Normal { mean, sigma } => mean + sigma * rng.normal(),
            Self::Uniform { lo, hi } => lo + (hi - lo) * rng.uniform(),
            Self::Choice(xs) => {
                let i = ((rng.uniform() * xs.len() as f64) as usize).min(xs.len() - 1);
                xs[i]
            }
        }
    }
}

impl CampaignSpec {
    /// Parses a campaign spec: a scenario with `[campaign]` and `[dispersions]`.
    pub fn from_toml(text: &str) -> Result<Self, ScenarioError> {
        let mut table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| bad("", crate::scenario::toml_message(&e)))?;
        let mut settings = CampaignSettings::default();
        if let Some(c) = table.remove("campaign") {
            let c = c
                .as_table()
                .ok_or_else(|| bad("campaign", "expected a table"))?;
            for (k, v) in c {
                let key = format!("campaign.{k}");
                let n = match v {
                    toml::Value::Integer(i) if *i >= 0 => *i as u64,
                    _ => return Err(bad(&key, format!("{v} is not a whole number >= 0"))),
                };
                match k.as_str() {
                    "runs" => settings.runs = n,
                    "seed" => settings.seed = n,
                    "threads" => settings.threads = usize::try_from(n).unwrap_or(usize::MAX),
                    _ => return Err(bad(&key, "unknown key; expected runs, seed or threads")),
                }
            }
        }
        settings.validate()?;
        let mut dispersions = Vec::new();
        if let Some(d) = table.remove("dispersions") {
            let d = d
                .as_table()
                .ok_or_else(|| bad("dispersions", "expected a table"))?;
            for k in d.keys() {
                if !DISPERSION_KEYS.contains(&k.as_str()) {
                    return Err(bad(
                        &format!("dispersions.{k}"),
                        format!(
                            "unknown key; expected one of {}",
                            DISPERSION_KEYS.join(", ")
                        ),
                    ));
                }
            }
            for k in DISPERSION_KEYS {
                if let Some(v) = d.get(k) {
                    dispersions.push((k, Distribution::from_toml(&format!("dispersions.{k}"), v)?));
                }
            }
        }
        // The rest is the scenario (its own unknown-key and range checks).
        let rest = toml::to_string(&table).map_err(|e| bad("", e.to_string()))?;
        let scenario = Scenario::from_toml(&rest)?;
        Ok(Self {
            scenario,
            settings,
            dispersions,
        })
    }

    /// The draws of run `id` under campaign seed `seed`, in [`DISPERSION_KEYS`] order.
    pub fn draws(&self, seed: u64, id: u64) -> Vec<(&'static str, f64)> {
        let mut rng = SplitMix64::new(run_seed(seed, id));
        self.dispersions
            .iter()
            .map(|(k, d)| (*k, d.draw(&mut rng)))
            .collect()
    }

    /// The scenario of one run: the spec's with the draws set in `[truth]` and `[faults]`.
    pub fn dispersed(&self, draws: &[(&'static str, f64)]) -> Scenario {
        let mut sc = self.scenario.clone();
        let (t, f) = (&mut sc.truth, &mut sc.faults);
        for &(k, v) in draws {
            let field = match k {
                "nav_nan_at_s" => &mut f.nav_nan_at_s,
                "nav_jump_at_s" => &mut f.nav_jump_at_s,
                "nav_jump_ft" => &mut f.nav_jump_ft,
                "throttle_stuck_at_s" => &mut f.throttle_stuck_at_s,
                "budget_zero_at_s" => &mut f.budget_zero_at_s,
                "late_cycle_at_s" => &mut f.late_cycle_at_s,
                "late_cycle_s" => &mut f.late_cycle_s,
                "budget_zero_cycles" => {
                    // Rounded; out-of-range counts saturate and the scenario's validate() names them.
                    f.budget_zero_cycles = v.round().clamp(0.0, f64::from(u32::MAX)) as u32;
                    continue;
                }
                "density_factor" => &mut t.density_factor,
                "density_sinusoid_amplitude" => &mut t.density_sinusoid_amplitude,
                "density_sinusoid_wavelength_km" => &mut t.density_sinusoid_wavelength_km,
                "density_sinusoid_phase_deg" => &mut t.density_sinusoid_phase_deg,
                "thrust_factor" => &mut t.thrust_factor,
                "cl0_factor" => &mut t.cl0_factor,
                "wind_scale" => &mut t.wind_scale,
                "wind_direction_deg" => &mut t.wind_direction_deg,
                "initial_altitude_error_ft" => &mut t.initial_altitude_error_ft,
                "initial_speed_error_ft_s" => &mut t.initial_speed_error_ft_s,
                "initial_flight_path_error_deg" => &mut t.initial_flight_path_error_deg,
                "initial_heading_error_deg" => &mut t.initial_heading_error_deg,
                "initial_weight_error_lb" => &mut t.initial_weight_error_lb,
                "attitude_lag_s" => &mut t.attitude_lag_s,
                // DISPERSION_KEYS is the parser's list: nothing else reaches here.
                _ => continue,
            };
            *field = v;
            if k.starts_with("density_sinusoid_") {
                t.density_sinusoid = true;
            }
        }
        sc
    }
}

/// SplitMix64 (Steele, Lea and Flood 2014): the seed mixer and the draws' generator.
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator starting at `state`.
    pub fn new(state: u64) -> Self {
        Self(state)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform on [0, 1), 53 bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform on [a, b) (the same bits as `a + (b - a) * uniform()`).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }

    /// Standard normal (Box-Muller, the cosine branch; two uniforms per draw).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // (0, 1]: the log is finite
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// The seed of run `id`: SplitMix64's first output from state `seed ^ id`.
pub fn run_seed(seed: u64, id: u64) -> u64 {
    SplitMix64::new(seed ^ id).next_u64()
}

/// One run's record: a line of `runs.jsonl` (read back by the Python front's summary).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// Run id (0..runs).
    pub id: u64,
    /// The run's seed ([`run_seed`]).
    pub seed: u64,
    /// The drawn values, by dispersion key.
    pub draws: BTreeMap<String, f64>,
    /// The run completed with all four terminal errors within `[tolerance]`.
    pub targets_met: bool,
    /// Final weight (lb); null when the run did not complete.
    pub final_weight_lb: Option<f64>,
    /// Final altitude minus target (ft).
    pub altitude_error_ft: Option<f64>,
    /// Final inertial speed minus target (ft/s).
    pub speed_error_ft_s: Option<f64>,
    /// Final flight-path angle minus target (deg).
    pub flight_path_error_deg: Option<f64>,
    /// Final inclination minus target (deg).
    pub inclination_error_deg: Option<f64>,
    /// Re-plans attempted.
    pub replans: usize,
    /// Re-plans that failed (the last good plan flown instead).
    pub replan_failures: usize,
    /// Most Newton iterations one cycle spent.
    pub max_cycle_iterations: usize,
    /// Commands given from the fallback (a navigation state the guidance refused): 0 when every
    /// cycle issued a valid command from its state.
    pub command_faults: usize,
    /// Longest re-plan wall time (ms): the one field that differs between two flights of the
    /// same run (wall clock).
    pub max_cycle_ms: f64,
    /// Why the run did not complete (an invalid draw, a model leaving its envelope); null when
    /// it completed.
    pub reason: Option<String>,
}

/// Flies run `id` of a campaign from its nominal plan.
pub fn run_one(spec: &CampaignSpec, nominal: &Nominal, seed: u64, id: u64) -> RunRecord {
    let draws = spec.draws(seed, id);
    let mut rec = RunRecord {
        id,
        seed: run_seed(seed, id),
        draws: draws.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        targets_met: false,
        final_weight_lb: None,
        altitude_error_ft: None,
        speed_error_ft_s: None,
        flight_path_error_deg: None,
        inclination_error_deg: None,
        replans: 0,
        replan_failures: 0,
        max_cycle_iterations: 0,
        command_faults: 0,
        max_cycle_ms: 0.0,
        reason: None,
    };
    let sc = spec.dispersed(&draws);
    let res = sc
        .validate()
        .map_err(|e| SimError::Plan(crate::plan::PlanError::Scenario(e)))
        .and_then(|()| simulate_with(&sc, nominal, &SimOptions::default()));
    match res {
        Ok(r) => {
            rec.targets_met = r.targets_met;
            rec.final_weight_lb = Some(r.final_weight_lb);
            rec.altitude_error_ft = Some(r.altitude_error_ft);
            rec.speed_error_ft_s = Some(r.speed_error_ft_s);
            rec.flight_path_error_deg = Some(r.flight_path_error_deg);
            rec.inclination_error_deg = Some(r.inclination_error_deg);
            rec.replans = r.replans;
            rec.replan_failures = r.replan_failures;
            rec.max_cycle_iterations = r.cycles.iter().map(|c| c.iterations).max().unwrap_or(0);
            rec.command_faults = r.command_faults;
            rec.max_cycle_ms = r.replan_ms_max;
        }
        Err(e) => rec.reason = Some(e.to_string()),
    }
    rec
}

/// Mean, standard deviation and the 1st and 99th percentiles of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (n - 1; 0 for one value).
    pub std: f64,
    /// 1st percentile (linear interpolation between order statistics).
    pub p01: f64,
    /// 99th percentile.
    pub p99: f64,
}

/// The worst value of one terminal error and the run it came from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Worst {
    /// The error of largest magnitude (signed).
    pub value: f64,
    /// Its run.
    pub id: u64,
}

/// The worst terminal errors over the completed runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WorstErrors {
    /// Altitude (ft).
    pub altitude_error_ft: Option<Worst>,
    /// Inertial speed (ft/s).
    pub speed_error_ft_s: Option<Worst>,
    /// Flight-path angle (deg).
    pub flight_path_error_deg: Option<Worst>,
    /// Inclination (deg).
    pub inclination_error_deg: Option<Worst>,
}

/// A campaign's summary (`summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Runs flown.
    pub runs: u64,
    /// Campaign seed.
    pub seed: u64,
    /// Runs meeting the targets.
    pub successes: u64,
    /// successes / runs.
    pub success_rate: f64,
    /// 90 % one-sided Clopper-Pearson lower bound of the success probability.
    pub success_lower_90: f64,
    /// Runs that did not complete (a reason given).
    pub incomplete: u64,
    /// Final weight over the completed runs (lb); null when none completed.
    pub final_weight_lb: Option<Spread>,
    /// The worst terminal errors.
    pub worst: WorstErrors,
    /// Re-plans that failed, over all runs.
    pub replan_failures: usize,
    /// Most Newton iterations one cycle spent, over all runs.
    pub max_cycle_iterations: usize,
    /// Fallback commands over all runs (0: every cycle of every run issued a valid command).
    pub command_faults: usize,
    /// Longest re-plan wall time over all runs (ms).
    pub max_cycle_ms: f64,
    /// Ids of the runs that did not meet the targets.
    pub failed_ids: Vec<u64>,
}

fn spread(v: &[f64]) -> Option<Spread> {
    if v.is_empty() {
        return None;
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    Some(Spread {
        mean,
        std: var.sqrt(),
        p01: percentile(&s, 0.01),
        p99: percentile(&s, 0.99),
    })
}

fn worst(records: &[RunRecord], f: impl Fn(&RunRecord) -> Option<f64>) -> Option<Worst> {
    records
        .iter()
        .filter_map(|r| f(r).map(|v| Worst { value: v, id: r.id }))
        .max_by(|a, b| a.value.abs().total_cmp(&b.value.abs()))
}

impl Summary {
    /// The summary of a campaign's records (in id order).
    pub fn of(seed: u64, records: &[RunRecord]) -> Self {
        let runs = records.len() as u64;
        let successes = records.iter().filter(|r| r.targets_met).count() as u64;
        let weights: Vec<f64> = records.iter().filter_map(|r| r.final_weight_lb).collect();
        Self {
            runs,
            seed,
            successes,
            success_rate: if runs > 0 {
                successes as f64 / runs as f64
            } else {
                0.0
            },
            success_lower_90: clopper_pearson_lower(successes, runs, 0.90),
            incomplete: records.iter().filter(|r| r.reason.is_some()).count() as u64,
            final_weight_lb: spread(&weights),
            worst: WorstErrors {
                altitude_error_ft: worst(records, |r| r.altitude_error_ft),
                speed_error_ft_s: worst(records, |r| r.speed_error_ft_s),
                flight_path_error_deg: worst(records, |r| r.flight_path_error_deg),
                inclination_error_deg: worst(records, |r| r.inclination_error_deg),
            },
            replan_failures: records.iter().map(|r| r.replan_failures).sum(),
            max_cycle_iterations: records
                .iter()
                .map(|r| r.max_cycle_iterations)
                .max()
                .unwrap_or(0),
            command_faults: records.iter().map(|r| r.command_faults).sum(),
            max_cycle_ms: records.iter().map(|r| r.max_cycle_ms).fold(0.0, f64::max),
            failed_ids: records
                .iter()
                .filter(|r| !r.targets_met)
                .map(|r| r.id)
                .collect(),
        }
    }
}

/// Why a campaign could not run.
#[derive(Debug, Clone, PartialEq)]
pub enum CampaignError {
    /// The spec or the scenario is invalid (the key named).
    Spec(ScenarioError),
    /// The nominal plan failed, or the thread pool could not start.
    Run(String),
}

impl fmt::Display for CampaignError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Spec(e) => write!(f, "{e}"),
            Self::Run(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for CampaignError {}

impl From<SimError> for CampaignError {
    fn from(e: SimError) -> Self {
        match e {
            SimError::Plan(crate::plan::PlanError::Scenario(s)) => Self::Spec(s),
            other => Self::Run(other.to_string()),
        }
    }
}

/// Runs ids `0..settings.runs` on `settings.threads` threads (0: all cores), calling `progress`
/// after each; the records come back in id order, the same whatever the thread count.
pub fn run_campaign(
    spec: &CampaignSpec,
    nominal: &Nominal,
    settings: &CampaignSettings,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<RunRecord>, CampaignError> {
    settings.validate().map_err(CampaignError::Spec)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(settings.threads)
        .build()
        .map_err(|e| CampaignError::Run(format!("cannot start the thread pool: {e}")))?;
    let seed = settings.seed;
    Ok(pool.install(|| {
        (0..settings.runs)
            .into_par_iter()
            .map(|id| {
                let r = run_one(spec, nominal, seed, id);
                progress();
                r
            })
            .collect()
    }))
}

/// ln Gamma(x) for x > 0.
fn ln_gamma(x: f64) -> f64 {
    libm::lgamma(x)
}

/// Continued fraction of the incomplete beta function (modified Lentz; Numerical Recipes
/// `betacf`), at most 300 terms.
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..=300 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// The regularized incomplete beta function I_x(a, b) (a, b > 0, x in [0, 1]).
pub fn beta_inc(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    let front = ln_front.exp();
    // The continued fraction converges fast for x < (a + 1) / (a + b + 2); else use symmetry.
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_cf(a, b, x) / a
    } else {
        1.0 - front * beta_cf(b, a, 1.0 - x) / b
    }
}

/// The `p` quantile of Beta(a, b): bisection on [`beta_inc`] (200 halvings, to the last bit).
pub fn beta_quantile(p: f64, a: f64, b: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if beta_inc(a, b, mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The one-sided Clopper-Pearson lower confidence bound at level `confidence` of a success
/// probability with `k` successes in `n` trials: the `1 - confidence` quantile of
/// Beta(k, n - k + 1); 0 when k = 0 (or n = 0).
pub fn clopper_pearson_lower(k: u64, n: u64, confidence: f64) -> f64 {
    if k == 0 || n == 0 || k > n {
        return 0.0;
    }
    if k == n {
        // The closed form: I_x(n, 1) = x^n.
        return (1.0 - confidence).powf(1.0 / n as f64);
    }
    beta_quantile(1.0 - confidence, k as f64, (n - k + 1) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clopper_pearson_known_values() {
        // All successes: 0.1^(1/n); 2000/2000 -> 0.998849 (NASA's 2,000-run rule).
        let b = clopper_pearson_lower(2000, 2000, 0.9);
        assert!((b - 0.1f64.powf(1.0 / 2000.0)).abs() < 1e-15, "{b}");
        assert!((b - 0.998_849_4).abs() < 1e-7, "{b}");
        assert_eq!(clopper_pearson_lower(0, 10, 0.9), 0.0);
        // k = n - 1: I_x(n - 1, 2) = n x^(n-1) - (n - 1) x^n (binomial tail, closed form),
        // so the bound solves that = 0.1.
        for n in [10u64, 100, 2000] {
            let x = clopper_pearson_lower(n - 1, n, 0.9);
            let nf = n as f64;
            let tail = nf * x.powf(nf - 1.0) - (nf - 1.0) * x.powf(nf);
            assert!((tail - 0.1).abs() < 1e-10, "n {n}: x {x}, tail {tail}");
        }
        // The quantile through the general path matches the closed form for k = n.
        let q = beta_quantile(0.1, 50.0, 1.0);
        assert!((q - 0.1f64.powf(1.0 / 50.0)).abs() < 1e-12, "{q}");
        // Beta(1, 1) is uniform; Beta(2, 2) has I_x = 3x^2 - 2x^3.
        assert!((beta_inc(1.0, 1.0, 0.37) - 0.37).abs() < 1e-14);
        let x = 0.3;
        assert!((beta_inc(2.0, 2.0, x) - (3.0 * x * x - 2.0 * x * x * x)).abs() < 1e-14);
        // 18/20: I_x(18, 3) = P(Bin(20, x) >= 18), summed by hand.
        let x = clopper_pearson_lower(18, 20, 0.9);
        let tail =
            190.0 * x.powi(18) * (1.0 - x).powi(2) + 20.0 * x.powi(19) * (1.0 - x) + x.powi(20);
        assert!((tail - 0.1).abs() < 1e-12, "x {x}, tail {tail}");
    }

    #[test]
    fn distributions_parse_and_reject() {
        let parse = |s: &str| {
            let t: toml::Table = format!("k = {s}").parse().unwrap();
            Distribution::from_toml("dispersions.k", &t["k"])
        };
        assert_eq!(parse("1.5"), Ok(Distribution::Fixed(1.5)));
        assert_eq!(parse("2"), Ok(Distribution::Fixed(2.0)));
        assert_eq!(
            parse("{ normal = [1.0, 0.05] }"),
            Ok(Distribution::Normal {
                mean: 1.0,
                sigma: 0.05
            })
        );
        assert_eq!(
            parse("{ uniform = [0, 1.5] }"),
            Ok(Distribution::Uniform { lo: 0.0, hi: 1.5 })
        );
        assert_eq!(
            parse("{ choice = [0, 0.1, 0.3] }"),
            Ok(Distribution::Choice(vec![0.0, 0.1, 0.3]))
        );
        for (s, want) in [
            ("{ normal = [1.0, -0.1] }", "sigma -0.1 is negative"),
            ("{ normal = [1.0] }", "expected [mean, sigma]"),
            ("{ uniform = [2, 1] }", "lo 2 is above hi 1"),
            ("{ choice = [] }", "at least one value"),
            ("{ gamma = [1, 2] }", "unknown distribution gamma"),
            ("{ uniform = [0, \"x\"] }", "is not a number"),
            ("{ uniform = [0, nan] }", "not a finite number"),
            ("\"wide\"", "expected a number"),
            (
                "{ normal = [1, 0.1], uniform = [0, 1] }",
                "expected a number",
            ),
        ] {
            let e = parse(s).unwrap_err();
            assert_eq!(e.key, "dispersions.k", "{s}");
            assert!(e.message.contains(want), "{s}: {}", e.message);
        }
    }

    #[test]
    fn spec_rejects_unknown_keys_naming_them() {
        let e = CampaignSpec::from_toml("[dispersions]\ndensity = 1.1\n").unwrap_err();
        assert_eq!(e.key, "dispersions.density");
        let e = CampaignSpec::from_toml("[campaign]\nworkers = 2\n").unwrap_err();
        assert_eq!(e.key, "campaign.workers");
        let e = CampaignSpec::from_toml("[campaign]\nruns = 0\n").unwrap_err();
        assert_eq!(e.key, "campaign.runs");
        let e = CampaignSpec::from_toml("[truth]\nbogus = 1\n").unwrap_err();
        assert!(e.to_string().contains("bogus"), "{e}");
        let s = CampaignSpec::from_toml(
            "[campaign]\nruns = 6\nseed = 7\n[truth]\nstep_s = 0.1\n[dispersions]\nthrust_factor = { uniform = [0.9, 1.2] }\ndensity_factor = 1.05\n",
        )
        .unwrap();
        assert_eq!(s.settings.runs, 6);
        assert_eq!(s.scenario.truth.step_s, 0.1);
        // Draw order is DISPERSION_KEYS order, not file order.
        assert_eq!(s.dispersions[0].0, "density_factor");
        assert_eq!(s.dispersions[1].0, "thrust_factor");
    }

    #[test]
    fn fault_keys_set_the_faults_of_each_run() {
        let s = CampaignSpec::from_toml(
            "[dispersions]\nthrust_factor = 1.1\nnav_nan_at_s = { uniform = [10, 150] }\nbudget_zero_at_s = 60\nbudget_zero_cycles = { choice = [2.6] }\n",
        )
        .unwrap();
        let draws = s.draws(3, 4);
        let sc = s.dispersed(&draws);
        let nan = draws.iter().find(|d| d.0 == "nav_nan_at_s").unwrap().1;
        assert!((10.0..150.0).contains(&nan));
        assert_eq!(sc.faults.nav_nan_at_s, nan);
        assert_eq!(sc.faults.budget_zero_at_s, 60.0);
        assert_eq!(sc.faults.budget_zero_cycles, 3);
        assert_eq!(sc.truth.thrust_factor, 1.1);
        // Faults absent from the spec stay off.
        assert!(sc.faults.nav_jump_at_s < 0.0 && sc.faults.late_cycle_at_s < 0.0);
        // A drawn count out of range is named by the scenario's validate().
        let bad = CampaignSpec::from_toml("[dispersions]\nbudget_zero_cycles = -5e9\n").unwrap();
        let sc = bad.dispersed(&bad.draws(1, 0));
        assert_eq!(sc.faults.budget_zero_cycles, 0);
        let big = CampaignSpec::from_toml("[dispersions]\nbudget_zero_cycles = 1e7\n").unwrap();
        let e = big.dispersed(&big.draws(1, 0)).validate().unwrap_err();
        assert!(e.to_string().contains("faults.budget_zero_cycles"), "{e}");
    }

    #[test]
    fn draws_depend_on_seed_and_id_only() {
        let s = CampaignSpec::from_toml(
            "[dispersions]\ndensity_factor = { normal = [1.0, 0.05] }\nwind_scale = { uniform = [0, 1.5] }\nattitude_lag_s = { choice = [0.0, 0.2] }\n",
        )
        .unwrap();
        let a = s.draws(1, 5);
        assert_eq!(a, s.draws(1, 5));
        assert_ne!(a, s.draws(1, 6));
        assert_ne!(a, s.draws(2, 5));
        // Moments of 20,000 draws: mean within 4 sigma/sqrt(n), uniform inside its range.
        let n = 20_000;
        let (mut sum, mut sum2) = (0.0, 0.0);
        for id in 0..n {
            let d = s.draws(3, id);
            sum += d[0].1;
            sum2 += (d[0].1 - 1.0) * (d[0].1 - 1.0);
            assert!((0.0..1.5).contains(&d[1].1));
            assert!(d[2].1 == 0.0 || d[2].1 == 0.2);
        }
        let mean = sum / n as f64;
        let sd = (sum2 / n as f64).sqrt();
        assert!(
            (mean - 1.0).abs() < 4.0 * 0.05 / (n as f64).sqrt(),
            "{mean}"
        );
        assert!((sd - 0.05).abs() < 0.002, "{sd}");
        let sc = s.dispersed(&[("density_sinusoid_phase_deg", 30.0)]);
        assert!(sc.truth.density_sinusoid);
        assert_eq!(sc.truth.density_sinusoid_phase_deg, 30.0);
    }

    #[test]
    fn spread_and_percentiles() {
        let v: Vec<f64> = (0..101).map(f64::from).collect();
        let s = spread(&v).unwrap();
        assert_eq!(s.mean, 50.0);
        assert_eq!(s.p01, 1.0);
        assert_eq!(s.p99, 99.0);
        // Sample std of 0..=100: sqrt(101 * 102 / 12 ... ) = sqrt(n(n+1)/12) with n = 101 terms.
        assert!(
            (s.std - (101.0f64 * 102.0 / 12.0).sqrt()).abs() < 1e-12,
            "{}",
            s.std
        );
    }
}
