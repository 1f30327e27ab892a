//! The `ghv` command line.
//!
//! ```text
//! ghv solve [SCENARIO.toml] [--json] [--csv FILE]
//! ghv simulate [SCENARIO.toml] [--json] [--csv FILE] [--open-loop] [--tail time|speed|track]
//! ```
//! Exit codes of `solve`: 0 converged, 1 the solve failed (reason on stderr), 2 invalid scenario
//! or usage. Of `simulate`: 0 the run completed (whether or not the targets are met), 1 it could
//! not complete (nominal plan failed, a model left its envelope), 2 invalid scenario or usage.

use ghv_guidance::plan::{PlanError, Planner, Solution};
use ghv_guidance::sim::{SimError, SimResult};
use ghv_guidance::Scenario;
use std::io::Write;
use std::process::ExitCode;

const USAGE: &str = "usage: ghv solve [SCENARIO.toml] [--json] [--csv FILE]\n       ghv simulate [SCENARIO.toml] [--json] [--csv FILE] [--open-loop] [--tail time|speed|track]";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("solve") => solve(&args[1..]),
        Some("simulate") => simulate(&args[1..]),
        Some("regenerate-seed") => regenerate_seed(&args[1..]),
        Some("-h") | Some("--help") | Some("help") => {
            println!("{USAGE}");
            ExitCode::SUCCESS
        }
        _ => {
            eprintln!("{USAGE}");
            ExitCode::from(2)
        }
    }
}

/// `ghv regenerate-seed FILE`: recompute the stored nominal solution by the cold-start chain.
fn regenerate_seed(args: &[String]) -> ExitCode {
    let Some(path) = args.first() else {
        eprintln!("usage: ghv regenerate-seed FILE");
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

struct Opts {
    file: Option<String>,
    json: bool,
    csv: Option<String>,
    verbose: bool,
    sim: ghv_guidance::sim::SimOptions,
}

/// Parses the options of `solve` (`simulate`: also `--open-loop` and `--tail`).
fn parse(args: &[String], simulate: bool) -> Result<Opts, String> {
    let mut o = Opts {
        file: None,
        json: false,
        csv: None,
        verbose: false,
        sim: ghv_guidance::sim::SimOptions::default(),
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--json" => o.json = true,
            "--verbose" | "-v" => o.verbose = true,
            "--csv" => o.csv = Some(it.next().ok_or("--csv needs a file name")?.clone()),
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
                    return Err("only one scenario file".into());
                }
                o.file = Some(s.to_string());
            }
        }
    }
    Ok(o)
}

/// The options and the scenario of a command, or its exit code (2: usage or invalid scenario).
fn setup(args: &[String], simulate: bool) -> Result<(Opts, Scenario), ExitCode> {
    let opts = parse(args, simulate).map_err(|e| {
        eprintln!("ghv: {e}\n{USAGE}");
        ExitCode::from(2)
    })?;
    let sc = match &opts.file {
        None => Ok(Scenario::nominal()),
        Some(path) => std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read {path}: {e}"))
            .and_then(|text| Scenario::from_toml(&text).map_err(|e| e.to_string())),
    }
    .map_err(|e| {
        eprintln!("ghv: {e}");
        ExitCode::from(2)
    })?;
    Ok((opts, sc))
}

/// Writes the result: `--csv` through `write_csv`, then JSON (`--json`) or the summary.
fn output<T: serde::Serialize>(
    opts: &Opts,
    value: &T,
    write_csv: fn(&T, &str) -> std::io::Result<()>,
    summary: impl FnOnce(),
) -> ExitCode {
    if let Some(path) = &opts.csv {
        if let Err(e) = write_csv(value, path) {
            eprintln!("ghv: cannot write {path}: {e}");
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

fn solve(args: &[String]) -> ExitCode {
    let (opts, sc) = match setup(args, false) {
        Ok(x) => x,
        Err(code) => return code,
    };
    let mut planner = Planner::new();
    planner.verbose = opts.verbose;
    match planner.solve(&sc, None) {
        Ok(sol) => output(&opts, &sol, write_csv, || print_summary(&sc, &sol)),
        Err(e) => {
            eprintln!("ghv: {e}");
            let invalid = matches!(e, PlanError::Scenario(_));
            ExitCode::from(if invalid { 2 } else { 1 })
        }
    }
}

/// Writes the histories as CSV, one row per node.
pub fn write_csv(sol: &Solution, path: &str) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    let keys: Vec<&String> = sol.histories.keys().collect();
    let first = ["time_s"];
    let mut order: Vec<&str> = first.to_vec();
    order.extend(
        keys.iter()
            .map(|k| k.as_str())
            .filter(|k| !first.contains(k)),
    );
    writeln!(f, "{}", order.join(","))?;
    let n = sol.histories["time_s"].len();
    for i in 0..n {
        let row: Vec<String> = order
            .iter()
            .map(|k| format!("{}", sol.histories[*k][i]))
            .collect();
        writeln!(f, "{}", row.join(","))?;
    }
    Ok(())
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
}

fn simulate(args: &[String]) -> ExitCode {
    let (opts, sc) = match setup(args, true) {
        Ok(x) => x,
        Err(code) => return code,
    };
    match ghv_guidance::sim::simulate(&sc, &opts.sim) {
        Ok(res) => output(&opts, &res, write_sim_csv, || print_sim_summary(&sc, &res)),
        Err(e) => {
            eprintln!("ghv: {e}");
            let invalid = matches!(e, SimError::Plan(PlanError::Scenario(_)));
            ExitCode::from(if invalid { 2 } else { 1 })
        }
    }
}

/// Writes the simulation histories as CSV, one row per output time.
fn write_sim_csv(r: &SimResult, path: &str) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    let names = ghv_guidance::sim::HISTORY_NAMES;
    writeln!(f, "{}", names.join(","))?;
    let n = r.histories["time_s"].len();
    for i in 0..n {
        let row: Vec<String> = names
            .iter()
            .map(|k| format!("{}", r.histories[*k][i]))
            .collect();
        writeln!(f, "{}", row.join(","))?;
    }
    Ok(())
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
        "  {:<28} {} ({} failed), median {:.1} ms, max {:.1} ms",
        "re-plans", r.replans, r.replan_failures, r.replan_ms_median, r.replan_ms_max
    );
}
