//! Shared helpers of the integration tests: scenario builders, a logging solve (`assert_close!`
//! and `assert_within!` come from ghv-testkit, imported in `tests/lib.rs`).

use ghv_guidance::{PlanError, Planner, Scenario, Solution};

/// A scenario: 5,500 ft/s, 280,000 lb, flight path 0 at `h0_ft` to `hf_ft`, `vf_ft_s`, 51.6 deg, 0 deg.
pub fn scenario(h0_ft: f64, hf_ft: f64, vf_ft_s: f64, alpha_max_deg: Option<f64>) -> Scenario {
    let mut sc = Scenario::nominal();
    sc.name = Some(format!(
        "{h0_ft:.0} ft -> {hf_ft:.0} ft, {vf_ft_s:.0} ft/s{}",
        alpha_max_deg.map_or(String::new(), |a| format!(", alpha <= {a} deg"))
    ));
    sc.initial.altitude_ft = h0_ft;
    sc.initial.speed_ft_s = 5_500.0;
    sc.initial.weight_lb = 280_000.0;
    sc.initial.flight_path_deg = 0.0;
    sc.target.altitude_ft = hf_ft;
    sc.target.speed_ft_s = vf_ft_s;
    sc.target.inclination_deg = 51.6;
    sc.target.flight_path_deg = 0.0;
    sc.constraints.alpha_max_deg = alpha_max_deg;
    sc
}

/// Solves (cold when `warm` is None) and prints one line with the figures the report quotes.
pub fn solve_logged(sc: &Scenario, warm: Option<&Solution>) -> Result<Solution, PlanError> {
    let mut planner = Planner::new();
    let t0 = std::time::Instant::now();
    let r = planner.solve(sc, warm);
    let wall = t0.elapsed().as_secs_f64();
    let name = sc.name.as_deref().unwrap_or("scenario");
    match &r {
        Ok(s) => eprintln!(
            "[solve] {name} (M = {}, {}): tf {:.2} s, W {:.1} lb, alt {:.3} ft, V {:.4} ft/s, \
             incl {:.6} deg, fpa {:.6} deg, alpha {:.2}..{:.2} deg, max |bank| {:.1} deg, \
             max qbar {:.0} psf, {} Newton its, {} steps, {:.1} s",
            s.intervals,
            s.start,
            s.final_time_s,
            s.final_weight_lb,
            s.final_altitude_ft,
            s.final_inertial_speed_ft_s,
            s.final_inclination_deg,
            s.final_flight_path_deg,
            s.min_alpha_deg,
            s.max_alpha_deg,
            s.max_bank_deg,
            s.max_qbar_psf,
            s.newton_iterations,
            s.continuation_steps,
            wall
        ),
        Err(e) => eprintln!("[solve] {name}: FAILED after {wall:.1} s: {e:?}"),
    }
    r
}

/// Asserts the terminal conditions of `sc` are met by `s` (summary and last history node):
/// altitude 1 ft, speed 0.1 ft/s, inclination and flight path 1e-4 deg.
pub fn assert_targets_met(sc: &Scenario, s: &Solution) {
    let name = sc.name.as_deref().unwrap_or("scenario");
    let t = &sc.target;
    assert!(s.converged, "{name}: not converged ({})", s.status);
    assert_within!(
        s.final_altitude_ft,
        t.altitude_ft,
        1.0,
        format!("{name}: final altitude (ft)")
    );
    assert_within!(
        s.final_inertial_speed_ft_s,
        t.speed_ft_s,
        0.1,
        format!("{name}: final inertial speed (ft/s)")
    );
    assert_within!(
        s.final_inclination_deg,
        t.inclination_deg,
        1e-4,
        format!("{name}: final inclination (deg)")
    );
    assert_within!(
        s.final_flight_path_deg,
        t.flight_path_deg,
        1e-4,
        format!("{name}: final flight path (deg)")
    );
    let last = |k: &str| *s.histories[k].last().expect("history");
    assert_within!(
        last("altitude_ft"),
        t.altitude_ft,
        1.0,
        format!("{name}: altitude history end")
    );
    assert_within!(
        last("inertial_speed_ft_s"),
        t.speed_ft_s,
        0.1,
        format!("{name}: speed history end")
    );
    assert_within!(
        last("flight_path_deg"),
        t.flight_path_deg,
        1e-4,
        format!("{name}: flight-path history end")
    );
    assert_within!(
        last("time_s"),
        s.final_time_s,
        1e-9,
        format!("{name}: time history end")
    );
    assert_within!(
        last("weight_lb"),
        s.final_weight_lb,
        1e-6,
        format!("{name}: weight history end")
    );
}

/// The nominal case (85,000 ft, 5,500 ft/s, 280,000 lb to 130,000 ft, 14,000 ft/s, 51.6 deg, 0 deg),
/// solved cold once per test binary and shared by the tests that need it.
pub fn nominal_solution() -> &'static Solution {
    static NOMINAL: std::sync::OnceLock<Solution> = std::sync::OnceLock::new();
    NOMINAL.get_or_init(|| {
        let sc = scenario(85_000.0, 130_000.0, 14_000.0, None);
        let s = solve_logged(&sc, None).expect("nominal case: cold solve");
        assert_targets_met(&sc, &s);
        s
    })
}

/// Runs the `ghv` binary with `args`: (exit code, stdout, stderr).
pub fn run_ghv(args: &[&str]) -> (Option<i32>, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ghv"))
        .args(args)
        .output()
        .expect("run ghv");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}
