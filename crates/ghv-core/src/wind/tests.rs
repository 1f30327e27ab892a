use super::*;
use crate::units::FT_PER_M;

fn hand_table() -> WindTable {
    WindTable::new(
        &[0.0, 1000.0, 3000.0],
        &[10.0, 20.0, -10.0],
        &[0.0, 5.0, 5.0],
    )
    .unwrap()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * (1.0 + b.abs())
}

#[test]
fn interpolates_between_and_at_knots() {
    let w = hand_table();
    // (altitude, east, north, east', north'), by hand from the knots.
    let cases = [
        (0.0, 10.0, 0.0, 0.01, 0.005),
        (500.0, 15.0, 2.5, 0.01, 0.005),
        (250.0, 12.5, 1.25, 0.01, 0.005),
        (1000.0, 20.0, 5.0, -0.015, 0.0),
        (2000.0, 5.0, 5.0, -0.015, 0.0),
        (2999.0, -9.985, 5.0, -0.015, 0.0),
    ];
    for (h, e, n, de, dn) in cases {
        let s = w.sample(h).unwrap();
        assert!(close(s.east_ft_s, e), "east at {h}: {} vs {e}", s.east_ft_s);
        assert!(
            close(s.north_ft_s, n),
            "north at {h}: {} vs {n}",
            s.north_ft_s
        );
        assert!(close(s.east_dh, de), "east' at {h}: {} vs {de}", s.east_dh);
        assert!(
            close(s.north_dh, dn),
            "north' at {h}: {} vs {dn}",
            s.north_dh
        );
    }
}

#[test]
fn holds_end_values_outside() {
    let w = hand_table();
    for (h, e, n) in [
        (-1.0, 10.0, 0.0),
        (-1e9, 10.0, 0.0),
        (3000.0, -10.0, 5.0),
        (1e12, -10.0, 5.0),
    ] {
        let s = w.sample(h).unwrap();
        assert_eq!(
            s,
            WindSample {
                east_ft_s: e,
                north_ft_s: n,
                ..WindSample::default()
            },
            "at {h}"
        );
    }
}

#[test]
fn derivative_matches_central_differences() {
    let w = WindTable::guidance().unwrap();
    for i in 0..w.len() - 1 {
        let (a, b) = (w.altitudes_ft()[i], w.altitudes_ft()[i + 1]);
        let h = a + 0.37 * (b - a);
        let d = 0.1 * (b - a);
        let (p, m, s) = (
            w.sample(h + d).unwrap(),
            w.sample(h - d).unwrap(),
            w.sample(h).unwrap(),
        );
        let fe = (p.east_ft_s - m.east_ft_s) / (2.0 * d);
        let fnn = (p.north_ft_s - m.north_ft_s) / (2.0 * d);
        assert!((fe - s.east_dh).abs() < 1e-12, "east' at {h}");
        assert!((fnn - s.north_dh).abs() < 1e-12, "north' at {h}");
    }
}

/// The README's formulas (h in km, m/s): guidance east u, north v; truth 1.2 u + 2 and
/// v + 4 exp(-((h-35)/8)^2).
fn readme_winds(h_ft: f64) -> ([f64; 2], [f64; 2]) {
    let h = h_ft * 0.3048 / 1000.0;
    let sq = |x: f64| x * x;
    let u =
        5.0 + 25.0 * libm::exp(-sq((h - 12.0) / 5.0)) + 25.0 * libm::exp(-sq((h - 48.0) / 12.0));
    let v = 3.0 * libm::sin(2.0 * core::f64::consts::PI * h / 30.0);
    let truth = [1.2 * u + 2.0, v + 4.0 * libm::exp(-sq((h - 35.0) / 8.0))];
    (
        [u * FT_PER_M, v * FT_PER_M],
        [truth[0] * FT_PER_M, truth[1] * FT_PER_M],
    )
}

#[test]
fn shipped_profiles_parse_and_match_readme_formulas() {
    let g = WindTable::guidance().unwrap();
    let t = WindTable::truth().unwrap();
    assert_eq!(g.len(), 121);
    assert_eq!(t.len(), 121);
    assert_eq!(g.altitudes_ft()[120], 300_000.0);
    // Every knot, to the files' 3-decimal rounding.
    for i in 0..g.len() {
        let h = g.altitudes_ft()[i];
        assert_eq!(t.altitudes_ft()[i], h);
        let (gw, tw) = readme_winds(h);
        let (gs, ts) = (g.sample(h).unwrap(), t.sample(h).unwrap());
        let tol = 0.0005 + 1e-9;
        assert!((gs.east_ft_s - gw[0]).abs() <= tol, "guidance east at {h}");
        assert!(
            (gs.north_ft_s - gw[1]).abs() <= tol,
            "guidance north at {h}"
        );
        assert!((ts.east_ft_s - tw[0]).abs() <= tol, "truth east at {h}");
        assert!((ts.north_ft_s - tw[1]).abs() <= tol, "truth north at {h}");
    }
    // A few hand-checked values: h = 0 gives u = 5 + 25 exp(-5.76) + 25 exp(-16) = 5.0788 m/s.
    assert!((g.sample(0.0).unwrap().east_ft_s - 16.663).abs() < 1e-12);
    // Between knots, linear interpolation stays within 0.3 ft/s of the smooth profile.
    for h in [76_000.0, 101_234.0, 130_000.0, 199_999.0] {
        let (gw, _) = readme_winds(h);
        let s = g.sample(h).unwrap();
        assert!(
            (s.east_ft_s - gw[0]).abs() < 0.3,
            "guidance east between knots at {h}"
        );
    }
}

#[test]
fn csv_variants_and_errors() {
    let ok = "# comment\r\n altitude_ft, east_ft_s ,north_ft_s\r\n0,1,2\r\n\r\n10, 3 ,4\n";
    let w = WindTable::from_csv_str(ok).unwrap();
    assert_eq!(w.altitudes_ft(), &[0.0, 10.0]);
    assert_eq!(w.east_ft_s(), &[1.0, 3.0]);
    assert_eq!(w.north_ft_s(), &[2.0, 4.0]);
    let invalid = |csv: &str| matches!(WindTable::from_csv_str(csv), Err(Error::Invalid { .. }));
    assert!(invalid(""));
    assert!(invalid("alt,east,north\n0,1,2\n1,2,3\n"));
    assert!(invalid("altitude_ft,east_ft_s,north_ft_s\n0,1,2\n"));
    assert!(invalid("altitude_ft,east_ft_s,north_ft_s\n0,1,2\n1,2\n"));
    assert!(invalid(
        "altitude_ft,east_ft_s,north_ft_s\n0,1,2\n1,2,3,4\n"
    ));
    assert!(invalid("altitude_ft,east_ft_s,north_ft_s\n0,1,2\n1,x,3\n"));
    assert!(invalid("altitude_ft,east_ft_s,north_ft_s\n0,1,2\n0,2,3\n"));
    assert!(invalid("altitude_ft,east_ft_s,north_ft_s\n5,1,2\n1,2,3\n"));
    assert!(matches!(
        WindTable::from_csv_str("altitude_ft,east_ft_s,north_ft_s\n0,1,2\nNaN,2,3\n"),
        Err(Error::NonFinite { .. })
    ));
    assert!(matches!(
        WindTable::from_csv_str("altitude_ft,east_ft_s,north_ft_s\n0,1,2\n1,inf,3\n"),
        Err(Error::NonFinite { .. })
    ));
    // Too many rows for the fixed capacity.
    let mut big = std::string::String::from(WIND_CSV_HEADER);
    for i in 0..(WIND_TABLE_CAPACITY + 3) {
        big.push_str(&std::format!("\n{i},0,0"));
    }
    assert_eq!(
        WindTable::from_csv_str(&big),
        Err(Error::Capacity {
            what: "wind table knots",
            needed: WIND_TABLE_CAPACITY + 3,
            capacity: WIND_TABLE_CAPACITY
        })
    );
}

#[test]
fn constructor_errors_and_non_finite_altitude() {
    assert!(matches!(
        WindTable::new(&[0.0], &[1.0], &[1.0]),
        Err(Error::Invalid { .. })
    ));
    assert!(matches!(
        WindTable::new(&[0.0, 1.0], &[1.0], &[1.0, 2.0]),
        Err(Error::Invalid { .. })
    ));
    assert!(matches!(
        WindTable::new(&[0.0, 2.0, 1.0], &[0.0; 3], &[0.0; 3]),
        Err(Error::Invalid { .. })
    ));
    assert!(matches!(
        WindTable::new(&[0.0, f64::NAN], &[0.0; 2], &[0.0; 2]),
        Err(Error::NonFinite { .. })
    ));
    assert!(matches!(
        WindTable::new(&[0.0, 1.0], &[0.0, 1.0], &[f64::INFINITY, 0.0]),
        Err(Error::NonFinite { .. })
    ));
    let many = [0.0; WIND_TABLE_CAPACITY + 1];
    assert!(matches!(
        WindTable::new(&many, &many, &many),
        Err(Error::Capacity { .. })
    ));
    let w = hand_table();
    assert_eq!(
        w.sample(f64::NAN),
        Err(Error::NonFinite {
            what: "altitude_ft"
        })
    );
    assert!(NoWind.sample(f64::NAN).is_err());
    assert_eq!(NoWind.sample(123.0), Ok(WindSample::default()));
    let dynamic: &dyn Wind = &w;
    assert_eq!(dynamic.sample(500.0), w.sample(500.0));
    assert!(!w.is_empty());
}

#[test]
fn scale_and_turn_rotates_like_a_heading() {
    let mut t = WindTable::new(&[0.0, 1000.0], &[10.0, 0.0], &[0.0, 20.0]).unwrap();
    // 90 deg clockwise: east -> south, north -> east; then doubled.
    t.scale_and_turn(2.0, 90.0).unwrap();
    let (e, n) = (t.east_ft_s(), t.north_ft_s());
    assert!(
        (e[0] - 0.0).abs() < 1e-12 && (n[0] + 20.0).abs() < 1e-12,
        "{e:?} {n:?}"
    );
    assert!(
        (e[1] - 40.0).abs() < 1e-12 && n[1].abs() < 1e-12,
        "{e:?} {n:?}"
    );
    assert!(t.scale_and_turn(f64::NAN, 0.0).is_err());
    assert!(t.scale_and_turn(1.0, f64::INFINITY).is_err());
}

/// The spline through the shipped guidance knots against the README's smooth profile: values,
/// first and second derivatives (the profile's by central differences of the formula) over the
/// scramjet ascent, 60,000-250,000 ft, and a tighter fit of the derivative than the linear
/// table's slopes; at every knot the spline's derivatives are continuous where the linear
/// table's slope jumps.
#[test]
fn spline_follows_the_smooth_profile_with_continuous_derivatives() {
    let lin = WindTable::guidance().unwrap();
    let spl = lin.clone().with_interpolation(WindInterpolation::Spline);
    assert_eq!(spl.interpolation(), WindInterpolation::Spline);
    let (mut worst_lin, mut worst_spl) = ([0.0_f64; 2], [0.0_f64; 3]);
    let mut h = 60_000.0;
    while h <= 250_000.0 {
        let d = 10.0;
        let (gp, _) = readme_winds(h + d);
        let (g0, _) = readme_winds(h);
        let (gm, _) = readme_winds(h - d);
        let slope = (gp[0] - gm[0]) / (2.0 * d);
        let curv = (gp[0] - 2.0 * g0[0] + gm[0]) / (d * d);
        let (s, l) = (spl.sample(h).unwrap(), lin.sample(h).unwrap());
        worst_spl[0] = worst_spl[0].max((s.east_ft_s - g0[0]).abs());
        worst_spl[1] = worst_spl[1].max((s.east_dh - slope).abs());
        worst_spl[2] = worst_spl[2].max((s.east_dh2 - curv).abs());
        worst_lin[0] = worst_lin[0].max((l.east_ft_s - g0[0]).abs());
        worst_lin[1] = worst_lin[1].max((l.east_dh - slope).abs());
        assert_eq!(l.east_dh2, 0.0);
        h += 137.0;
    }
    std::println!("spline |dw|, |dw'|, |dw''| {worst_spl:?}; linear |dw|, |dw'| {worst_lin:?}");
    assert!(worst_spl[0] < 0.01, "spline value {}", worst_spl[0]);
    assert!(
        worst_spl[1] < 0.01 * worst_lin[1],
        "spline slope {worst_spl:?} vs {worst_lin:?}"
    );
    assert!(worst_spl[2] < 1e-8, "spline curvature {}", worst_spl[2]);
    // Continuity at the knots: one-sided limits of w' and w'' agree, the linear slope jumps.
    let eps = 1e-6;
    let mut jumps = [0.0_f64; 3];
    for &k in &lin.altitudes_ft()[1..lin.len() - 1] {
        let (a, b) = (spl.sample(k - eps).unwrap(), spl.sample(k + eps).unwrap());
        jumps[0] = jumps[0].max((a.east_dh - b.east_dh).abs() + (a.north_dh - b.north_dh).abs());
        jumps[1] =
            jumps[1].max((a.east_dh2 - b.east_dh2).abs() + (a.north_dh2 - b.north_dh2).abs());
        let (a, b) = (lin.sample(k - eps).unwrap(), lin.sample(k + eps).unwrap());
        jumps[2] = jumps[2].max((a.east_dh - b.east_dh).abs());
        // Through the knots exactly.
        let s = spl.sample(k).unwrap();
        let l = lin.sample(k).unwrap();
        assert!(close(s.east_ft_s, l.east_ft_s) && close(s.north_ft_s, l.north_ft_s));
    }
    assert!(
        jumps[0] < 1e-11 && jumps[1] < 1e-12,
        "spline jumps {jumps:?}"
    );
    assert!(
        jumps[2] > 1e-4,
        "the linear slope's largest jump {}",
        jumps[2]
    );
}

/// The spline's derivatives are those of its values (central differences inside segments), and
/// turning the knots turns the spline with them (it is refitted).
#[test]
fn spline_derivatives_and_refit() {
    let mut w = hand_table().with_interpolation(WindInterpolation::Spline);
    for h in [100.0, 700.0, 1500.0, 2900.0] {
        let d = 1e-3;
        let (p, m, s) = (
            w.sample(h + d).unwrap(),
            w.sample(h - d).unwrap(),
            w.sample(h).unwrap(),
        );
        assert!(((p.east_ft_s - m.east_ft_s) / (2.0 * d) - s.east_dh).abs() < 1e-8);
        assert!(((p.east_dh - m.east_dh) / (2.0 * d) - s.east_dh2).abs() < 1e-9);
        assert!(((p.north_dh - m.north_dh) / (2.0 * d) - s.north_dh2).abs() < 1e-9);
    }
    // Natural ends: zero curvature at the first and last knot.
    assert!(w.sample(0.0).unwrap().east_dh2.abs() < 1e-15);
    let before = w.sample(1500.0).unwrap();
    w.scale_and_turn(2.0, 90.0).unwrap();
    let after = w.sample(1500.0).unwrap();
    // Turned 90 deg clockwise: north -> east, east -> -north; scaled by 2.
    assert!((after.east_ft_s - 2.0 * before.north_ft_s).abs() < 1e-12);
    assert!((after.north_dh2 + 2.0 * before.east_dh2).abs() < 1e-12);
}
