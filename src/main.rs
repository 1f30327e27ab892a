//! The `ghv` command line.
//!
//! ```text
//! ghv solve [SCENARIO.toml] [--json] [--csv FILE] [--verbose] [--all-extremals]
//! ghv simulate [SCENARIO.toml] [--json] [--csv FILE] [--open-loop] [--tail time|speed|track]
//! ghv campaign SPEC.toml [--runs N] [--seed S] [--threads T] [--out DIR] [--rerun ID] [--json]
//! ghv regenerate-seed FILE
//! ghv atlas build [--out FILE]
//! ghv help [COMMAND] | ghv COMMAND --help | ghv --version
//! ```
//! Exit codes of `solve`: 0 converged, 1 the solve failed (reason on stderr) or the CSV file could
//! not be written, 2 invalid scenario or usage. Of `simulate`: 0 the run completed (whether or not
//! the targets are met), 1 it could not complete (nominal plan failed, a model left its envelope)
//! or the CSV file could not be written, 2 invalid scenario or usage. Of `campaign`: 0 the campaign
//! completed (whatever its success rate), 1 the nominal plan failed or DIR could not be written, 2
//! invalid spec or usage. `ghv help` prints them all.

use ghv_guidance::csv::CsvError;
use ghv_guidance::plan::{PlanError, Planner, Solution};
use ghv_guidance::sim::{SimError, SimResult};
use ghv_guidance::Scenario;
use std::fmt::Write as _;
use std::process::ExitCode;

/// The commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Cmd {
    Solve,
    Simulate,
    Campaign,
    RegenerateSeed,
    Atlas,
}

impl Cmd {
    fn parse(s: &str) -> Option<Self> {
        match s {
            "solve" => Some(Cmd::Solve),
            "simulate" => Some(Cmd::Simulate),
            "campaign" => Some(Cmd::Campaign),
            "regenerate-seed" => Some(Cmd::RegenerateSeed),
            "atlas" => Some(Cmd::Atlas),
            _ => None,
        }
    }

    /// The command's usage line.
    fn usage(self) -> &'static str {
        match self {
            Cmd::Solve => {
                "ghv solve [SCENARIO.toml] [--json] [--csv FILE] [--verbose] [--all-extremals]"
            }
            Cmd::Simulate => {
                "ghv simulate [SCENARIO.toml] [--json] [--csv FILE] [--open-loop] [--tail time|speed|track]"
            }
            Cmd::Campaign => {
                "ghv campaign SPEC.toml [--runs N] [--seed S] [--threads T] [--out DIR] [--rerun ID] [--json]"
            }
            Cmd::RegenerateSeed => "ghv regenerate-seed FILE",
            Cmd::Atlas => "ghv atlas build [--out FILE]",
        }
    }
}

const ALL: [Cmd; 5] = [
    Cmd::Solve,
    Cmd::Simulate,
    Cmd::Campaign,
    Cmd::RegenerateSeed,
    Cmd::Atlas,
];

/// The short usage printed with a usage error.
fn usage() -> String {
    let mut s = String::from("usage: ");
    for (i, c) in ALL.iter().enumerate() {
        if i > 0 {
            s.push_str("       ");
        }
        s.push_str(c.usage());
        s.push('\n');
    }
    s.push_str("       ghv help [COMMAND] | ghv COMMAND --help | ghv --version");
    s
}

/// `ghv help [COMMAND]`: usage, options, the scenario file's sections, exit codes. `None`: all
/// commands.
fn help(cmd: Option<Cmd>) -> String {
    let mut s = String::new();
    let w = &mut s;
    match cmd {
        None => {
            let _ = writeln!(
                w,
                "ghv {}: fuel-optimal ascent trajectories and closed-loop guidance of the GHAME\n\
                 hypersonic vehicle's scramjet ascent (the indirect method of Murillo, 2010).\n\n{}\n\n\
                 commands:\n  \
                 solve            solve the fuel-optimal ascent of a scenario (no file: the nominal case)\n  \
                 simulate         fly the scenario's ascent in the truth simulation, re-planning at 1 Hz\n  \
                 campaign         fly many seeded dispersed runs of a scenario: success rate and its bound\n  \
                 regenerate-seed  recompute the stored nominal solution by the cold-start chain\n  \
                 atlas build      recompute the solution atlas that cold solves continue from\n  \
                 help [COMMAND]   print this help, or one command's (as COMMAND --help, -h)\n\n\
                 Interface units are in the key names: ft, ft/s, lb, s, deg, psf.",
                env!("CARGO_PKG_VERSION"),
                usage()
            );
        }
        Some(c) => {
            let what = match c {
                Cmd::Solve => {
                    "Solves the fuel-optimal ascent of the scenario (no file: the nominal case, the defaults\n\
                     below) and prints a summary, or the solution as JSON."
                }
                Cmd::Simulate => {
                    "Plans the scenario's ascent (with the [guidance] winds), then flies it on the [truth]\n\
                     models: closed loop, re-planning every 1/rate_hz s, or the plan's commands open loop.\n\
                     Prints a summary with the terminal errors, or the run as JSON."
                }
                Cmd::Campaign => {
                    "Plans the scenario's ascent once, then flies runs 0..N closed loop in parallel, each with\n\
                     every [dispersions] key drawn from its distribution (the run's seed derives from the\n\
                     campaign seed and its id only: the same whatever --threads). Prints the success rate,\n\
                     its 90 % one-sided Clopper-Pearson lower bound, the final-weight spread, the worst\n\
                     terminal errors and the failed ids, or the summary as JSON."
                }
                Cmd::RegenerateSeed => {
                    "Runs the whole cold-start chain on the nominal case and writes the result as the\n\
                     Rust source of crates/ghv-core/src/ocp/seed_data.rs (the stored solution that cold\n\
                     solves continue from) to FILE."
                }
                Cmd::Atlas => {
                    "Rebuilds the solution atlas (deterministic, one thread, minutes): seeded draws over\n\
                     the envelope, each continued from its nearest stored solution, the hard ones kept\n\
                     as entries with their parents. Writes the Rust source of\n\
                     crates/ghv-core/src/ocp/atlas_data.rs to FILE (without --out, to stdout); one\n\
                     progress line per draw on stderr."
                }
            };
            let _ = writeln!(w, "usage: {}\n\n{what}", c.usage());
        }
    }
    let cmds: Vec<Cmd> = cmd.map_or(ALL.to_vec(), |c| vec![c]);
    for c in &cmds {
        let _ = writeln!(
            w,
            "\noptions{}:",
            if cmd.is_none() {
                format!(" of {}", c.usage().split(' ').nth(1).unwrap_or(""))
            } else {
                String::new()
            }
        );
        let _ = w.write_str(options_help(*c));
    }
    if cmds
        .iter()
        .any(|c| !matches!(c, Cmd::RegenerateSeed | Cmd::Atlas))
    {
        let _ = w.write_str(&scenario_help(
            cmds.contains(&Cmd::Simulate) || cmds.contains(&Cmd::Campaign),
        ));
    }
    if cmds.contains(&Cmd::Campaign) {
        let _ = w.write_str(&campaign_help());
    }
    let _ = writeln!(
        w,
        "\nenvironment:\n  GHV_SIMD=baseline  the hot loops' baseline (SSE2) copies instead of the AVX2 ones\n                     (the same numbers; e.g. for valgrind, which does not decode all of AVX)"
    );
    let _ = writeln!(w, "\nexit codes:");
    for c in &cmds {
        let _ = w.write_str(exit_help(*c, cmd.is_none()));
    }
    if cmd.is_none() {
        let _ = writeln!(w, "  help, --help, --version: 0");
    }
    s
}

/// Every option of a command and what it does.
fn options_help(c: Cmd) -> &'static str {
    match c {
        Cmd::Solve => concat!(
            "  SCENARIO.toml   scenario file (sections below); without it, the nominal case\n",
            "  --json          print the solution as one JSON object instead of the summary\n",
            "  --csv FILE      also write the node histories to FILE (CSV, time_s first, one row per node)\n",
            "  -v, --verbose   print each continuation step of a cold solve on stderr\n",
            "  --all-extremals solve each extremal family of the scenario from its own start (the\n",
            "                  default; where it banks past 90 deg, upright (|bank| <= 90) and that one\n",
            "                  released back to the scenario's limit; for targets from 180,000 ft,\n",
            "                  dive-first and climb-first: seeded 3 deg below / above the initial\n",
            "                  flight path and continued back), report them all (JSON:\n",
            "                  \"extremals\") and return the best (heaviest final weight)\n",
            "  -h, --help      print this help\n",
        ),
        Cmd::Simulate => concat!(
            "  SCENARIO.toml   scenario file (sections below); without it, the nominal case\n",
            "  --json          print the run as one JSON object (summary, per-cycle records, histories)\n",
            "  --csv FILE      also write the histories to FILE (CSV, every 0.5 s and at the end)\n",
            "  --open-loop     fly the nominal plan's commands interpolated in time, without re-plans\n",
            "  --tail MODE     how the last plan is flown when no re-plan runs (overrides [guidance] tail):\n",
            "                  track (speed-scheduled attitude plus an alpha correction toward the plan's\n",
            "                  altitude and flight path), speed (speed-scheduled), time (as in Sec. 7.2)\n",
            "  -h, --help      print this help\n",
        ),
        Cmd::Campaign => concat!(
            "  SPEC.toml       a simulate scenario plus [campaign] and [dispersions] (below)\n",
            "  --runs N        number of runs (overrides [campaign] runs)\n",
            "  --seed S        campaign seed, a whole number (overrides [campaign] seed)\n",
            "  --threads T     worker threads, 0 all cores (overrides [campaign] threads)\n",
            "  --out DIR       write DIR/runs.jsonl (one JSON line per run) and DIR/summary.json\n",
            "  --rerun ID      fly run ID alone and print its runs.jsonl line (max_cycle_ms, a wall time,\n",
            "                  is the one field that differs)\n",
            "  --json          print the summary as JSON (summary.json) instead of the text summary\n",
            "  -h, --help      print this help\n",
        ),
        Cmd::RegenerateSeed => concat!(
            "  FILE            the Rust source file to write\n",
            "  -h, --help      print this help\n",
        ),
        Cmd::Atlas => concat!(
            "  build           the one subcommand: rebuild the atlas\n",
            "  --out FILE      the Rust source file to write (default: stdout)\n",
            "  -h, --help      print this help\n",
        ),
    }
}

/// The scenario file's sections and keys, with the defaults of the nominal case.
fn scenario_help(simulate: bool) -> String {
    let d = Scenario::nominal();
    let (i, t) = (&d.initial, &d.target);
    let mut s = String::from(
        "\nscenario file (TOML; every key optional, its default in parentheses; unknown keys are errors):\n",
    );
    let mut section = |name: &str, items: &[String]| {
        // Wrapped at 100 columns, continuation lines indented under the first key.
        let indent = 19;
        let _ = write!(s, "  {name:<width$}", width = indent - 2);
        let mut col = indent;
        for (k, item) in items.iter().enumerate() {
            let sep = if k + 1 < items.len() { "," } else { "" };
            let len = item.len() + sep.len() + 1;
            if col > indent && col + len > 100 {
                let _ = write!(s, "\n{:indent$}", "");
                col = indent;
            } else if col > indent {
                s.push(' ');
                col += 1;
            }
            s.push_str(item);
            s.push_str(sep);
            col += len - 1;
        }
        s.push('\n');
    };
    section("name", &["shown in summaries".into()]);
    section(
        "[initial]",
        &[
            format!("altitude_ft ({})", i.altitude_ft),
            format!("speed_ft_s ({})", i.speed_ft_s),
            format!("flight_path_deg ({})", i.flight_path_deg),
            "heading_deg (the launch azimuth for the target inclination)".into(),
            "velocity_frame (inertial | relative: the frame of speed, flight path and heading)"
                .into(),
            format!("latitude_deg ({})", i.latitude_deg),
            format!("longitude_deg ({})", i.longitude_deg),
            format!("weight_lb ({})", i.weight_lb),
        ],
    );
    section(
        "[target]",
        &[
            format!("altitude_ft ({})", t.altitude_ft),
            format!("speed_ft_s ({}, inertial)", t.speed_ft_s),
            format!("inclination_deg ({})", t.inclination_deg),
            format!("flight_path_deg ({}, inertial)", t.flight_path_deg),
        ],
    );
    section("[earth]", &[format!("rotating ({})", d.earth.rotating)]);
    section(
        "[constraints]",
        &[
            "alpha_min_deg, alpha_max_deg (the model's range)".into(),
            "max_bank_deg (none: |bank| about the air-relative velocity; 90: upright)".into(),
        ],
    );
    let md = &d.model;
    section(
        "[model]",
        &[
            format!("density_factor ({})", md.density_factor),
            format!("thrust_factor ({}: thrust and fuel flow)", md.thrust_factor),
            format!(
                "cl0_factor ({}: the planning models' factors)",
                md.cl0_factor
            ),
        ],
    );
    section(
        "[solver]",
        &[
            format!("nodes (grid intervals M, {})", d.solver.intervals()),
            "max_nodes (the finest grid a cold solve may refine to, 2 x nodes)".into(),
            "deferred_correction (false: true lifts the solution to fourth order on its grid)"
                .into(),
            "reversal_grid (true: a roll reversal inside an interval re-solved on a grid dense there)"
                .into(),
            format!(
                "max_newton_iterations ({}: a cold solve's budget; past it the solve fails)",
                ghv_guidance::plan::COLD_BUDGET_ITERATIONS
            ),
        ],
    );
    let (g, tr, to) = (&d.guidance, &d.truth, &d.tolerance);
    if simulate {
        section(
            "[guidance]",
            &[
                format!("rate_hz ({})", g.rate_hz),
                format!(
                    "freeze_tf_s ({}: final time held with less to go; 0 never)",
                    g.freeze_tf_s
                ),
                format!(
                    "open_loop_last_s ({}: no re-plan with less to go)",
                    g.open_loop_last_s
                ),
                format!(
                    "wind ({}; none | default | a CSV file: the winds planned with)",
                    g.wind
                ),
                format!(
                    "smooth_models ({}: plan on the wind's spline and rounded US76 layer corners)",
                    g.smooth_models
                ),
                "qbar_max_psf (no limit)".into(),
                format!("qbar_lookahead_s ({})", g.qbar_lookahead_s),
                format!(
                    "throttle_min ({}: eta_min of the q-bar law)",
                    g.throttle_min
                ),
                format!(
                    "max_cycle_iterations ({}: Newton iterations per cycle)",
                    g.max_cycle_iterations
                ),
                format!(
                    "real_time_iterations ({}: one Newton step per cycle, full re-solve as fallback)",
                    g.real_time_iterations
                ),
                format!(
                    "reuse_factorization ({}: the real-time step first on the last cycle's factorization)",
                    g.reuse_factorization
                ),
                format!(
                    "tail ({}: see --tail)",
                    format!("{:?}", g.tail).to_lowercase()
                ),
            ],
        );
        section(
            "[truth]",
            &[
                format!("density_factor ({})", tr.density_factor),
                format!("density_sinusoid ({}: Eq. (7.5))", tr.density_sinusoid),
                format!("thrust_factor ({})", tr.thrust_factor),
                format!("cl0_factor ({})", tr.cl0_factor),
                format!("wind ({}: the winds flown through)", tr.wind),
                format!("step_s ({}: RK4 step)", tr.step_s),
                format!("attitude_lag_s ({}: ideal attitude)", tr.attitude_lag_s),
                format!(
                    "density_sinusoid_amplitude ({})",
                    tr.density_sinusoid_amplitude
                ),
                format!(
                    "density_sinusoid_wavelength_km ({})",
                    tr.density_sinusoid_wavelength_km
                ),
                format!(
                    "density_sinusoid_phase_deg ({}: the sinusoid's)",
                    tr.density_sinusoid_phase_deg
                ),
                format!("wind_scale ({})", tr.wind_scale),
                format!(
                    "wind_direction_deg ({}: the winds flown through scaled and turned clockwise)",
                    tr.wind_direction_deg
                ),
                "initial_altitude_error_ft (0)".into(),
                "initial_speed_error_ft_s (0)".into(),
                "initial_flight_path_error_deg (0)".into(),
                "initial_heading_error_deg (0)".into(),
                "initial_weight_error_lb (0; up to +5000: the guidance's weight band)".into(),
                "the initial_*_error keys: the truth's initial state minus the plan's (inertial)"
                    .into(),
            ],
        );
        section(
            "[tolerance]",
            &[
                format!("altitude_ft ({})", to.altitude_ft),
                format!("speed_ft_s ({})", to.speed_ft_s),
                format!("flight_path_deg ({})", to.flight_path_deg),
                format!(
                    "inclination_deg ({}): the largest terminal errors that count as on target",
                    to.inclination_deg
                ),
            ],
        );
        let f = ghv_guidance::scenario::FaultSpec::default();
        section(
            "[faults]",
            &[
                "nav_nan_at_s (NaN/Inf navigation for one cycle)".into(),
                format!(
                    "nav_jump_at_s, nav_jump_ft ({}: position off radially for one cycle)",
                    f.nav_jump_ft
                ),
                "throttle_stuck_at_s (throttle held from then on)".into(),
                format!(
                    "budget_zero_at_s, budget_zero_cycles ({}: re-plan budget cut to zero)",
                    f.budget_zero_cycles
                ),
                format!(
                    "late_cycle_at_s, late_cycle_s ({}: that re-plan runs late)",
                    f.late_cycle_s
                ),
                "the *_at_s keys: simulation times (s; < 0, the default, leaves the fault out)"
                    .into(),
                "what the guidance did: fault_events in --json".into(),
            ],
        );
    } else {
        s.push_str(
            "  [guidance], [truth], [tolerance], [faults]: the simulation's (ghv help simulate), checked, unused\n",
        );
    }
    s
}

/// The exit codes of a command (`named`: prefixed with the command's name).
fn exit_help(c: Cmd, named: bool) -> &'static str {
    match (c, named) {
        (Cmd::Solve, false) => concat!(
            "  0  converged\n",
            "  1  the solve failed (the reason on stderr; with --json also a JSON object on stdout: converged\n",
            "     false, status, message and, for a target refused as unreachable before the solve\n",
            "     (status Infeasible), the condition that fails and by how much) or the CSV file could not\n",
            "     be written\n",
            "  2  invalid scenario (the message names the key) or usage\n",
        ),
        (Cmd::Solve, true) => "  solve: 0 converged, 1 the solve failed or the CSV file could not be written, 2 invalid\n         scenario or usage\n",
        (Cmd::Simulate, false) => concat!(
            "  0  the run completed, whether or not the targets are met (see targets met / targets_met)\n",
            "  1  it could not complete (the nominal plan failed, a model left its envelope) or the CSV\n",
            "     file could not be written\n",
            "  2  invalid scenario (the message names the key) or usage\n",
        ),
        (Cmd::Simulate, true) => "  simulate: 0 the run completed (targets met or not), 1 it could not complete or the CSV\n            file could not be written, 2 invalid scenario or usage\n",
        (Cmd::Campaign, false) => concat!(
            "  0  the campaign completed, whatever its success rate\n",
            "  1  the nominal plan failed, or DIR could not be written\n",
            "  2  invalid spec (the message names the key) or usage\n",
        ),
        (Cmd::Campaign, true) => "  campaign: 0 completed (whatever the success rate), 1 the nominal plan failed or DIR could\n            not be written, 2 invalid spec or usage\n",
        (Cmd::RegenerateSeed, false) => concat!(
            "  0  written\n",
            "  1  the cold-start chain failed or FILE could not be written\n",
            "  2  usage\n",
        ),
        (Cmd::RegenerateSeed, true) => "  regenerate-seed: 0 written, 1 the chain failed or FILE could not be written, 2 usage\n",
        (Cmd::Atlas, false) => concat!(
            "  0  written\n",
            "  1  a solve failed or FILE could not be written\n",
            "  2  usage\n",
        ),
        (Cmd::Atlas, true) => "  atlas: 0 written, 1 a solve failed or FILE could not be written, 2 usage\n",
    }
}

fn main() -> ExitCode {
    // `GHV_SIMD=baseline`: the hot loops' baseline (SSE2) copies instead of the AVX2 ones (the
    // same numbers; for comparisons and for profilers that do not decode AVX, e.g. valgrind).
    if std::env::var("GHV_SIMD").is_ok_and(|v| v == "baseline") {
        ghv_core::cpu::set_baseline_only(true);
    }
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(first) = args.first().map(String::as_str) else {
        eprintln!("{}", usage());
        return ExitCode::from(2);
    };
    if let Some(cmd) = Cmd::parse(first) {
        return match parse(&args[1..], cmd) {
            Ok(opts) if opts.help => {
                print!("{}", help(Some(cmd)));
                ExitCode::SUCCESS
            }
            Ok(opts) => match cmd {
                Cmd::Solve => solve(&opts),
                Cmd::Simulate => simulate(&opts),
                Cmd::Campaign => campaign(&opts),
                Cmd::RegenerateSeed => regenerate_seed(&opts),
                Cmd::Atlas => atlas(&opts),
            },
            Err(e) => {
                eprintln!(
                    "ghv: {e}\nusage: {}\n(ghv help {first} for more)",
                    cmd.usage()
                );
                ExitCode::from(2)
            }
        };
    }
    match (first, args.get(1).map(String::as_str), args.len()) {
        ("-h" | "--help" | "help", None, _) => {
            print!("{}", help(None));
            ExitCode::SUCCESS
        }
        ("help", Some(c), 2) if Cmd::parse(c).is_some() => {
            print!("{}", help(Cmd::parse(c)));
            ExitCode::SUCCESS
        }
        ("-V" | "--version", None, _) => {
            println!("ghv {}", env!("CARGO_PKG_VERSION"));
            ExitCode::SUCCESS
        }
        _ => {
            eprintln!(
                "ghv: unknown command or option: {}\n{}",
                args.join(" "),
                usage()
            );
            ExitCode::from(2)
        }
    }
}

/// `ghv regenerate-seed FILE`: recompute the stored nominal solution by the cold-start chain.
fn regenerate_seed(opts: &Opts) -> ExitCode {
    let Some(path) = &opts.file else {
        eprintln!(
            "ghv: regenerate-seed needs a FILE\nusage: {}",
            Cmd::RegenerateSeed.usage()
        );
        return ExitCode::from(2);
    };
    match ghv_guidance::plan::regenerate_seed_source() {
        Ok(src) => match std::fs::write(path, src) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("ghv: cannot write {path}: {e}");
                ExitCode::from(1)
            }
        },
        Err(e) => {
            eprintln!("ghv: {e}");
            ExitCode::from(1)
        }
    }
}

/// `ghv atlas build [--out FILE]`: rebuild the solution atlas.
fn atlas(opts: &Opts) -> ExitCode {
    if opts.file.as_deref() != Some("build") {
        eprintln!(
            "ghv: atlas needs the subcommand build\nusage: {}",
            Cmd::Atlas.usage()
        );
        return ExitCode::from(2);
    }
    use ghv_guidance::atlas::{atlas_source, build_atlas, ATLAS_BUILD_DRAWS, ATLAS_BUILD_SEED};
    let t0 = std::time::Instant::now();
    let built = build_atlas(ATLAS_BUILD_SEED, ATLAS_BUILD_DRAWS, &mut |line| {
        eprintln!("[{:7.1} s] {line}", t0.elapsed().as_secs_f64())
    });
    let entries = match built {
        Ok(e) => e,
        Err(e) => {
            eprintln!("ghv: {e}");
            return ExitCode::from(1);
        }
    };
    let bytes: usize = entries
        .iter()
        .map(|e| 4 * (e.nodes.len() * ghv_core::ocp::NY + 2 * e.controls.len()))
        .sum();
    eprintln!(
        "{} entries, {bytes} bytes of f32 data, built in {:.1} s",
        entries.len(),
        t0.elapsed().as_secs_f64()
    );
    let src = atlas_source(&entries);
    match &opts.out {
        Some(path) => match std::fs::write(path, src) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("ghv: cannot write {path}: {e}");
                ExitCode::from(1)
            }
        },
        None => {
            print!("{src}");
            ExitCode::SUCCESS
        }
    }
}

struct Opts {
    /// The positional argument: the scenario file (`regenerate-seed`: the output file).
    file: Option<String>,
    json: bool,
    csv: Option<String>,
    verbose: bool,
    all_extremals: bool,
    help: bool,
    sim: ghv_guidance::sim::SimOptions,
    runs: Option<u64>,
    seed: Option<u64>,
    threads: Option<usize>,
    out: Option<String>,
    rerun: Option<u64>,
}

/// Parses the options of a command: `--json` and `--csv` for `solve` and `simulate`,
/// `--verbose` and `--all-extremals` for `solve`, `--open-loop` and `--tail` for `simulate`, `--runs`, `--seed`,
/// `--threads`, `--out`, `--rerun` and `--json` for `campaign`, `--help` for all.
fn parse(args: &[String], cmd: Cmd) -> Result<Opts, String> {
    let mut o = Opts {
        file: None,
        json: false,
        csv: None,
        verbose: false,
        all_extremals: false,
        help: false,
        sim: ghv_guidance::sim::SimOptions::default(),
        runs: None,
        seed: None,
        threads: None,
        out: None,
        rerun: None,
    };
    let (solve, simulate) = (cmd == Cmd::Solve, cmd == Cmd::Simulate);
    let campaign = cmd == Cmd::Campaign;
    fn whole<T: std::str::FromStr>(opt: &str, v: Option<&String>) -> Result<T, String> {
        v.and_then(|s| s.parse().ok())
            .ok_or_else(|| format!("{opt} needs a whole number"))
    }
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--help" | "-h" => o.help = true,
            "--json" if solve || simulate || campaign => o.json = true,
            "--runs" if campaign => o.runs = Some(whole("--runs", it.next())?),
            "--seed" if campaign => o.seed = Some(whole("--seed", it.next())?),
            "--threads" if campaign => o.threads = Some(whole("--threads", it.next())?),
            "--rerun" if campaign => o.rerun = Some(whole("--rerun", it.next())?),
            "--out" if campaign => {
                o.out = Some(it.next().ok_or("--out needs a directory")?.clone())
            }
            "--out" if cmd == Cmd::Atlas => {
                o.out = Some(it.next().ok_or("--out needs a file name")?.clone())
            }
            "--verbose" | "-v" if solve => o.verbose = true,
            "--all-extremals" if solve => o.all_extremals = true,
            "--csv" if solve || simulate => {
                o.csv = Some(it.next().ok_or("--csv needs a file name")?.clone())
            }
            "--open-loop" if simulate => o.sim.open_loop = true,
            "--tail" if simulate => {
                o.sim.tail = Some(
                    it.next()
                        .and_then(|s| ghv_guidance::sim::TailMode::parse(s))
                        .ok_or("--tail needs time, speed or track")?,
                )
            }
            s if s.starts_with('-') => return Err(format!("unknown option {s}")),
            s => {
                if o.file.is_some() {
                    return Err("only one file".into());
                }
                o.file = Some(s.to_string());
            }
        }
    }
    Ok(o)
}

/// The scenario of a command (the nominal case without a file), or the exit code 2.
fn scenario(opts: &Opts) -> Result<Scenario, ExitCode> {
    match &opts.file {
        None => Ok(Scenario::nominal()),
        Some(path) => std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read {path}: {e}"))
            .and_then(|text| Scenario::from_toml(&text).map_err(|e| e.to_string())),
    }
    .map_err(|e| {
        eprintln!("ghv: {e}");
        ExitCode::from(2)
    })
}

/// Writes the result: `--csv` through `write_csv` (exit 1 with a message naming the file when
/// it cannot be written), then JSON (`--json`) or the summary.
fn output<T: serde::Serialize>(
    opts: &Opts,
    value: &T,
    write_csv: fn(&T, &str) -> Result<(), CsvError>,
    summary: impl FnOnce(),
) -> ExitCode {
    if let Some(path) = &opts.csv {
        if let Err(e) = write_csv(value, path) {
            eprintln!("ghv: {e}");
            return ExitCode::from(1);
        }
    }
    if opts.json {
        match serde_json::to_string(value) {
            Ok(s) => println!("{s}"),
            Err(e) => {
                eprintln!("ghv: {e}");
                return ExitCode::from(1);
            }
        }
    } else {
        summary();
    }
    ExitCode::SUCCESS
}

fn solve(opts: &Opts) -> ExitCode {
    let sc = match scenario(opts) {
        Ok(x) => x,
        Err(code) => return code,
    };
    let mut planner = Planner::new();
    planner.verbose = opts.verbose;
    let solved = if opts.all_extremals {
        planner.solve_extremals(&sc)
    } else {
        planner.solve(&sc, None)
    };
    match solved {
        Ok(sol) => output(
            opts,
            &sol,
            |s, p| s.write_csv(p),
            || print_summary(&sc, &sol),
        ),
        Err(e) => {
            eprintln!("ghv: {e}");
            // --json: the failure as one JSON object too (an infeasible target with its
            // condition and numbers).
            if let (true, Some(f)) = (opts.json, e.failure()) {
                if let Ok(s) = serde_json::to_string(&f) {
                    println!("{s}");
                }
            }
            let invalid = matches!(e, PlanError::Scenario(_));
            ExitCode::from(if invalid { 2 } else { 1 })
        }
    }
}

fn print_summary(sc: &Scenario, s: &Solution) {
    let i = &sc.initial;
    let t = &sc.target;
    println!("ghv solve: {}", s.name.as_deref().unwrap_or("scenario"));
    println!(
        "  initial   {:>10.0} ft  {:>8.0} ft/s  {:>9.0} lb",
        i.altitude_ft, i.speed_ft_s, i.weight_lb
    );
    println!(
        "  target    {:>10.0} ft  {:>8.0} ft/s  {:>6.2} deg incl  {:>6.2} deg fpa",
        t.altitude_ft, t.speed_ft_s, t.inclination_deg, t.flight_path_deg
    );
    println!("  {:<28} {}", "status", s.status);
    let rows = [
        ("final time (s)", s.final_time_s, 2),
        ("final weight (lb)", s.final_weight_lb, 1),
        ("final altitude (ft)", s.final_altitude_ft, 1),
        (
            "final inertial speed (ft/s)",
            s.final_inertial_speed_ft_s,
            2,
        ),
        ("final inclination (deg)", s.final_inclination_deg, 4),
        ("final flight path (deg)", s.final_flight_path_deg, 4),
        ("alpha min / max (deg)", s.min_alpha_deg, 2),
        ("", s.max_alpha_deg, 2),
        ("max bank (deg)", s.max_bank_deg, 1),
        ("max qbar (psf)", s.max_qbar_psf, 0),
    ];
    for (name, v, p) in rows {
        if name.is_empty() {
            continue;
        }
        if name.starts_with("alpha") {
            println!(
                "  {:<28} {:.2} / {:.2}",
                name, s.min_alpha_deg, s.max_alpha_deg
            );
        } else {
            println!("  {:<28} {:.*}", name, p, v);
        }
    }
    println!(
        "  {:<28} {} ({} continuation steps, {} start), M = {}, {:.0} ms",
        "Newton iterations",
        s.newton_iterations,
        s.continuation_steps,
        s.start,
        s.intervals,
        s.solve_time_ms
    );
    if let Some(list) = &s.extremals {
        println!("  extremal families (* the one returned):");
        for e in list {
            let mark = if e.best { "*" } else { " " };
            match (e.final_weight_lb, e.final_time_s, e.max_bank_deg) {
                (Some(w), Some(t), Some(b)) => println!(
                    "  {mark} {:<24} {w:>11.1} lb  {t:>7.2} s  max bank {b:>6.1} deg  dive {:>6.0} ft  {} its  {}",
                    e.family,
                    e.dive_ft.unwrap_or(0.0),
                    e.newton_iterations,
                    e.start
                ),
                _ => println!("  {mark} {:<24} not converged: {}", e.family, e.start),
            }
        }
    }
}

fn simulate(opts: &Opts) -> ExitCode {
    let sc = match scenario(opts) {
        Ok(x) => x,
        Err(code) => return code,
    };
    match ghv_guidance::sim::simulate(&sc, &opts.sim) {
        Ok(res) => output(
            opts,
            &res,
            |r, p| r.write_csv(p),
            || print_sim_summary(&sc, &res),
        ),
        Err(e) => {
            eprintln!("ghv: {e}");
            let invalid = matches!(e, SimError::Plan(PlanError::Scenario(_)));
            ExitCode::from(if invalid { 2 } else { 1 })
        }
    }
}

fn print_sim_summary(sc: &Scenario, r: &SimResult) {
    let t = &sc.target;
    println!(
        "ghv simulate ({}): {}",
        r.mode,
        r.name.as_deref().unwrap_or("scenario")
    );
    println!(
        "  target    {:>10.0} ft  {:>8.0} ft/s  {:>6.2} deg incl  {:>6.2} deg fpa",
        t.altitude_ft, t.speed_ft_s, t.inclination_deg, t.flight_path_deg
    );
    println!("  {:<28} {}", "targets met", r.targets_met);
    println!(
        "  {:<28} {:.2} (plan {:.2})",
        "final time (s)", r.final_time_s, r.plan_final_time_s
    );
    println!(
        "  {:<28} {:.1} (plan {:.1})",
        "final weight (lb)", r.final_weight_lb, r.plan_final_weight_lb
    );
    println!(
        "  {:<28} {:.1} ({:+.1})",
        "final altitude (ft)", r.final_altitude_ft, r.altitude_error_ft
    );
    println!(
        "  {:<28} {:.2} ({:+.2})",
        "final inertial speed (ft/s)", r.final_inertial_speed_ft_s, r.speed_error_ft_s
    );
    println!(
        "  {:<28} {:.4} ({:+.4})",
        "final inclination (deg)", r.final_inclination_deg, r.inclination_error_deg
    );
    println!(
        "  {:<28} {:.4} ({:+.4})",
        "final flight path (deg)", r.final_flight_path_deg, r.flight_path_error_deg
    );
    println!(
        "  {:<28} {:.2} / {:.2}",
        "alpha min / max (deg)", r.min_alpha_deg, r.max_alpha_deg
    );
    println!("  {:<28} {:.1}", "max qbar (psf)", r.max_qbar_psf);
    println!(
        "  {:<28} {:.3} / {:.3}",
        "min throttle phi_t / eta", r.min_throttle, r.min_eta
    );
    println!(
        "  {:<28} {} ({} failed), median {:.1} ms, p99 {:.1} ms, max {:.1} ms",
        "re-plans",
        r.replans,
        r.replan_failures,
        r.replan_ms_median,
        r.replan_ms_p99,
        r.replan_ms_max
    );
    println!(
        "  {:<28} median {:.2} ms, p99 {:.2} ms, max {:.2} ms",
        "re-plan CPU time", r.replan_cpu_ms_median, r.replan_cpu_ms_p99, r.replan_cpu_ms_max
    );
}

/// The `[campaign]` and `[dispersions]` sections of a campaign spec.
fn campaign_help() -> String {
    let d = ghv_guidance::campaign::CampaignSettings::default();
    let mut s = format!(
        "  [campaign]       runs ({}), seed ({}), threads ({}: all cores)\n",
        d.runs, d.seed, d.threads
    );
    s.push_str(
        "  [dispersions]    each key a number or { normal = [mean, sigma] }, { uniform = [lo, hi] },\n\
         \x20                  { choice = [a, b, ...] }, drawn per run and set as the [truth] or\n\
         \x20                  [faults] key of the same name (a density_sinusoid_* key also turns the\n\
         \x20                  sinusoid on; budget_zero_cycles is rounded):\n",
    );
    let keys = ghv_guidance::campaign::DISPERSION_KEYS;
    let mut line = String::from("                  ");
    for (i, k) in keys.iter().enumerate() {
        let item = format!("{k}{}", if i + 1 < keys.len() { "," } else { "" });
        if line.len() + item.len() + 1 > 100 {
            s.push_str(line.trim_end());
            s.push('\n');
            line = String::from("                  ");
        }
        line.push(' ');
        line.push_str(&item);
    }
    s.push_str(line.trim_end());
    s.push('\n');
    s
}

/// `ghv campaign`: fly the runs (or one with `--rerun`), write `--out`, print the summary.
fn campaign(opts: &Opts) -> ExitCode {
    use ghv_guidance::campaign::{run_campaign, run_one, CampaignError, CampaignSpec, Summary};
    use std::io::IsTerminal as _;
    let Some(path) = &opts.file else {
        eprintln!(
            "ghv: campaign needs a SPEC.toml\nusage: {}",
            Cmd::Campaign.usage()
        );
        return ExitCode::from(2);
    };
    let spec = match std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {path}: {e}"))
        .and_then(|t| CampaignSpec::from_toml(&t).map_err(|e| e.to_string()))
    {
        Ok(s) => s,
        Err(e) => {
            eprintln!("ghv: {e}");
            return ExitCode::from(2);
        }
    };
    let mut settings = spec.settings;
    settings.runs = opts.runs.unwrap_or(settings.runs);
    settings.seed = opts.seed.unwrap_or(settings.seed);
    settings.threads = opts.threads.unwrap_or(settings.threads);
    if let Err(e) = settings.validate() {
        eprintln!("ghv: {e}");
        return ExitCode::from(2);
    }
    let fail = |e: CampaignError| {
        eprintln!("ghv: {e}");
        ExitCode::from(if matches!(e, CampaignError::Spec(_)) {
            2
        } else {
            1
        })
    };
    let nominal = match ghv_guidance::sim::Nominal::plan(&spec.scenario) {
        Ok(n) => n,
        Err(e) => return fail(e.into()),
    };
    if let Some(id) = opts.rerun {
        let rec = run_one(&spec, &nominal, settings.seed, id);
        return match line(&rec) {
            Ok(s) => {
                println!("{s}");
                ExitCode::SUCCESS
            }
            Err(e) => fail(CampaignError::Run(e)),
        };
    }
    let bar = std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(settings.runs);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} runs, {elapsed} ({eta} left)",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    let tick = || {
        if let Some(b) = &bar {
            b.inc(1);
        }
    };
    let records = match run_campaign(&spec, &nominal, &settings, &tick) {
        Ok(r) => r,
        Err(e) => return fail(e),
    };
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let summary = Summary::of(settings.seed, &records);
    let summary_json = match line(&summary) {
        Ok(s) => s,
        Err(e) => return fail(CampaignError::Run(e)),
    };
    if let Some(dir) = &opts.out {
        let mut runs = String::new();
        for r in &records {
            match line(r) {
                Ok(s) => {
                    runs.push_str(&s);
                    runs.push('\n');
                }
                Err(e) => return fail(CampaignError::Run(e)),
            }
        }
        let dir = std::path::Path::new(dir);
        let written = std::fs::create_dir_all(dir)
            .and_then(|()| std::fs::write(dir.join("runs.jsonl"), runs))
            .and_then(|()| std::fs::write(dir.join("summary.json"), format!("{summary_json}\n")));
        if let Err(e) = written {
            eprintln!("ghv: cannot write {}: {e}", dir.display());
            return ExitCode::from(1);
        }
    }
    if opts.json {
        println!("{summary_json}");
    } else {
        print_campaign_summary(&spec, &summary);
    }
    ExitCode::SUCCESS
}

/// One JSON line (a run record or the summary).
fn line<T: serde::Serialize>(v: &T) -> Result<String, String> {
    serde_json::to_string(v).map_err(|e| e.to_string())
}

fn print_campaign_summary(
    spec: &ghv_guidance::campaign::CampaignSpec,
    s: &ghv_guidance::campaign::Summary,
) {
    println!(
        "ghv campaign: {} ({} runs, seed {})",
        spec.scenario.name.as_deref().unwrap_or("scenario"),
        s.runs,
        s.seed
    );
    println!(
        "  {:<28} {} of {} ({:.2} %), 90 % lower bound {:.3} %",
        "targets met",
        s.successes,
        s.runs,
        100.0 * s.success_rate,
        100.0 * s.success_lower_90
    );
    println!("  {:<28} {}", "runs not completed", s.incomplete);
    if let Some(w) = &s.final_weight_lb {
        println!(
            "  {:<28} mean {:.1}, std {:.1}, p01 {:.1}, p99 {:.1}",
            "final weight (lb)", w.mean, w.std, w.p01, w.p99
        );
    }
    let worst = [
        ("worst altitude error (ft)", s.worst.altitude_error_ft, 1),
        ("worst speed error (ft/s)", s.worst.speed_error_ft_s, 2),
        (
            "worst flight path err (deg)",
            s.worst.flight_path_error_deg,
            4,
        ),
        (
            "worst inclination err (deg)",
            s.worst.inclination_error_deg,
            4,
        ),
    ];
    for (name, w, p) in worst {
        if let Some(w) = w {
            println!("  {:<28} {:+.*} (run {})", name, p, w.value, w.id);
        }
    }
    println!(
        "  {:<28} {} failed re-plans, at most {} iterations and {:.1} ms in one cycle",
        "cycles", s.replan_failures, s.max_cycle_iterations, s.max_cycle_ms
    );
    println!(
        "  {:<28} {} (commands from the fallback, all runs)",
        "command faults", s.command_faults
    );
    let ids: Vec<String> = s.failed_ids.iter().take(20).map(u64::to_string).collect();
    println!(
        "  {:<28} {}{}",
        "failed ids",
        if ids.is_empty() {
            "none".into()
        } else {
            ids.join(" ")
        },
        if s.failed_ids.len() > 20 { " ..." } else { "" }
    );
}
