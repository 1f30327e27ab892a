//! Tests of the GHAME models: data transcription, fit accuracy, partials, identities, hand
//! checks, bad input.

use super::*;
use crate::vehicle::{axial_normal, Aerodynamics, Engine};

const FIT: GhameAero = GhameAero {
    source: ModelSource::Fit,
    cl0_factor: 1.0,
};
const TABLE: GhameAero = GhameAero {
    source: ModelSource::Table,
    cl0_factor: 1.0,
};
const ENG_FIT: GhameEngine = GhameEngine {
    source: ModelSource::Fit,
    thrust_factor: 1.0,
};
const ENG_TABLE: GhameEngine = GhameEngine {
    source: ModelSource::Table,
    thrust_factor: 1.0,
};

/// A 9 x 13 GHAME table.
type Table = [[f64; 13]; 9];

fn rad(deg: f64) -> f64 {
    deg / DEG
}

// ------------------------------------------------------------------------------------------
// Fits against their tables.

/// (RMS, max |fit - table|) of an aero component fit over the table columns `cols`.
fn aero_fit_error(
    c: &[f64; 10],
    table: &[[f64; 13]; 9],
    cols: core::ops::Range<usize>,
) -> (f64, f64) {
    let (mut s, mut mx, mut n) = (0.0, 0.0_f64, 0.0);
    for (i, &a) in data::ALPHA_DEG.iter().enumerate() {
        for j in cols.clone() {
            let e = aero_fit(c, 1.0 / data::MACH[j], a) - table[i][j];
            s += e * e;
            mx = mx.max(e.abs());
            n += 1.0;
        }
    }
    (libm::sqrt(s / n), mx)
}

/// `got` equals the README's printed figure `want` to within half a unit of its last digit.
fn assert_printed(what: &str, got: f64, want: f64, unit: f64) {
    assert!(
        (got - want).abs() <= 0.5 * unit * (1.0 + 1e-9),
        "{what}: measured {got:.6e}, data README prints {want:e}"
    );
}

/// The aero fits reproduce the Mach >= 2 columns with the errors the data README documents.
#[test]
fn aero_fits_match_tables_as_documented() {
    let m2 = 8..13; // Mach 2, 3, 6, 12, 24
    let cases: [(&str, &[f64; 10], &Table, [f64; 4]); 4] = [
        (
            "CL0",
            &CL0_FIT,
            &data::CL0_TABLE,
            [0.0102, 1e-4, 0.0236, 1e-4],
        ),
        (
            "CLa",
            &CLA_FIT,
            &data::CLA_TABLE,
            [7.3e-4, 1e-5, 1.75e-3, 1e-5],
        ),
        (
            "CD0",
            &CD0_FIT,
            &data::CD0_TABLE,
            [2.8e-3, 1e-4, 8.8e-3, 1e-4],
        ),
        (
            "CDa",
            &CDA_FIT,
            &data::CDA_TABLE,
            [2.2e-4, 1e-5, 6.1e-4, 1e-5],
        ),
    ];
    for (name, c, t, [rms, urms, mx, umx]) in cases {
        let (r, m) = aero_fit_error(c, t, m2.clone());
        assert_printed(name, r, rms, urms);
        assert_printed(name, m, mx, umx);
        #[cfg(feature = "std")]
        std::println!("{name}: fit - table over Mach >= 2: RMS {r:.4e}, max {m:.4e}");
    }
    // And they are NOT valid below Mach 2 (README: CL0 RMS 9.33 over the whole table).
    let (r, _) = aero_fit_error(&CL0_FIT, &data::CL0_TABLE, 0..13);
    assert_printed("CL0 (all)", r, 9.33, 0.01);
}

/// CT fit over the whole table, Isp fit over phi_t > 0 (README figures).
#[test]
fn engine_fits_match_tables_as_documented() {
    let stats = |f: &dyn Fn(usize, usize) -> f64,
                 rows: core::ops::Range<usize>,
                 cols: core::ops::Range<usize>| {
        let (mut s, mut mx, mut n) = (0.0, 0.0_f64, 0.0);
        for i in rows {
            for j in cols.clone() {
                let e = f(i, j);
                s += e * e;
                mx = mx.max(e.abs());
                n += 1.0;
            }
        }
        (libm::sqrt(s / n), mx)
    };
    let ct = |i: usize, j: usize| ct_fit(data::ALPHA_DEG[i], data::MACH[j]) - data::CT_TABLE[i][j];
    let isp =
        |i: usize, j: usize| isp_fit_raw(data::MACH[j], data::THROTTLE[i]) - data::ISP_TABLE[i][j];
    let (r, m) = stats(&ct, 0..9, 0..13);
    assert_printed("CT (all)", r, 0.141, 1e-3);
    assert_printed("CT (all)", m, 0.545, 1e-3);
    let (r2, m2) = stats(&ct, 0..9, 8..13);
    assert_printed("CT (M>=2)", r2, 0.160, 1e-3);
    assert_printed("CT (M>=2)", m2, 0.392, 1e-3);
    let (ri, mi) = stats(&isp, 1..9, 0..13);
    assert_printed("Isp (all)", ri, 90.2, 0.1);
    assert_printed("Isp (all)", mi, 269.0, 1.0);
    let (ri2, mi2) = stats(&isp, 1..9, 8..13);
    assert_printed("Isp (M>=2)", ri2, 139.0, 1.0);
    assert_printed("Isp (M>=2)", mi2, 269.0, 1.0);
    #[cfg(feature = "std")]
    std::println!(
        "CT: RMS {r:.4} max {m:.4} (all), {r2:.4} {m2:.4} (M>=2); \
         Isp: RMS {ri:.2} max {mi:.2} s (all), {ri2:.2} {mi2:.2} s (M>=2)"
    );
}

// ------------------------------------------------------------------------------------------
// Transcription: the embedded tables and coefficients equal the data folder.

#[cfg(feature = "std")]
fn data_dir() -> Option<std::path::PathBuf> {
    let d = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/ghame");
    if d.is_dir() {
        Some(d)
    } else {
        std::println!("note: {} absent, transcription check skipped", d.display());
        None
    }
}

#[cfg(feature = "std")]
#[test]
fn embedded_tables_equal_csv_files() {
    let Some(dir) = data_dir() else { return };
    let files: [(&str, &Table, &[f64; 9]); 6] = [
        ("cl0.csv", &data::CL0_TABLE, &data::ALPHA_DEG),
        ("cla.csv", &data::CLA_TABLE, &data::ALPHA_DEG),
        ("cd0.csv", &data::CD0_TABLE, &data::ALPHA_DEG),
        ("cda.csv", &data::CDA_TABLE, &data::ALPHA_DEG),
        ("ct.csv", &data::CT_TABLE, &data::ALPHA_DEG),
        ("isp.csv", &data::ISP_TABLE, &data::THROTTLE),
    ];
    for (name, table, rows) in files {
        let text = std::fs::read_to_string(dir.join(name)).expect("readable CSV");
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let header: std::vec::Vec<f64> = lines
            .next()
            .unwrap()
            .split(',')
            .skip(1)
            .map(|t| t.trim().parse().unwrap())
            .collect();
        assert_eq!(header.as_slice(), &data::MACH[..], "{name}: Mach header");
        let mut n = 0;
        for (i, line) in lines.enumerate() {
            let v: std::vec::Vec<f64> =
                line.split(',').map(|t| t.trim().parse().unwrap()).collect();
            assert_eq!(v.len(), 14, "{name} row {i}");
            assert_eq!(v[0], rows[i], "{name} row {i} breakpoint");
            assert_eq!(&v[1..], &table[i][..], "{name} row {i}");
            n += 1;
        }
        assert_eq!(n, 9, "{name}: rows");
    }
}

/// The coefficient blocks of fits.json (read with a small scanner: no JSON parser in the core).
#[cfg(feature = "std")]
#[test]
fn embedded_fit_coefficients_equal_fits_json() {
    let Some(dir) = data_dir() else { return };
    let text = std::fs::read_to_string(dir.join("fits.json")).expect("readable fits.json");
    let block = |name: &str| -> std::vec::Vec<f64> {
        let start = text
            .find(&std::format!("\"{name}\": {{"))
            .expect("fit present");
        let rest = &text[start..];
        let c = rest.find("\"coefficients\": {").unwrap() + "\"coefficients\": {".len();
        let body = &rest[c..c + rest[c..].find('}').unwrap()];
        body.split(',')
            .map(|kv| kv.split(':').nth(1).unwrap().trim().parse::<f64>().unwrap())
            .collect()
    };
    assert_eq!(block("CD0"), CD0_FIT.to_vec());
    assert_eq!(block("CDa"), CDA_FIT.to_vec());
    assert_eq!(block("CL0"), CL0_FIT.to_vec());
    assert_eq!(block("CLa"), CLA_FIT.to_vec());
    assert_eq!(block("CT"), CT_FIT.to_vec());
    assert_eq!(block("Isp"), ISP_FIT.to_vec());
}

// ------------------------------------------------------------------------------------------
// Partials against central differences.

/// Worst relative error of the gradient (against central differences of the value) and of the
/// Hessian (against central differences of the analytic gradient) of `f` at `x`. `scale` is
/// the size of each input (the step is 1e-5 of it); errors are relative to the entry, with a
/// floor of 1e-7 of the function's overall first- (second-) order size.
fn fd_check<const N: usize>(
    f: &dyn Fn(&[f64; N]) -> Jet<N>,
    x: [f64; N],
    scale: [f64; N],
) -> (f64, f64) {
    let j0 = f(&x);
    let mut g_size = j0.v.abs();
    let mut h_size = 0.0_f64;
    for i in 0..N {
        g_size = g_size.max((j0.g[i] * scale[i]).abs());
        for k in 0..N {
            h_size = h_size.max((j0.h[i][k] * scale[i] * scale[k]).abs());
        }
    }
    h_size = h_size.max(g_size);
    let (mut eg, mut eh) = (0.0_f64, 0.0_f64);
    for k in 0..N {
        let h = 1e-5 * scale[k];
        let (mut xp, mut xm) = (x, x);
        xp[k] += h;
        xm[k] -= h;
        let (jp, jm) = (f(&xp), f(&xm));
        let g_fd = (jp.v - jm.v) / (2.0 * h);
        let floor = 1e-7 * g_size / scale[k];
        eg = eg.max((j0.g[k] - g_fd).abs() / (j0.g[k].abs() + floor));
        for i in 0..N {
            let h_fd = (jp.g[i] - jm.g[i]) / (2.0 * h);
            let floor = 1e-7 * h_size / (scale[i] * scale[k]);
            eh = eh.max((j0.h[i][k] - h_fd).abs() / (j0.h[i][k].abs() + floor));
            assert_eq!(j0.h[i][k], j0.h[k][i], "Hessian exactly symmetric");
        }
    }
    (eg, eh)
}

const PARTIAL_TOL: f64 = 1e-5;

#[test]
fn aero_partials_match_central_differences() {
    // Fit: scramjet range, and below Mach 2 (held: zero Mach partials). Table: inside cells.
    let fit_points = [
        (5.0, 2.0),
        (7.3, 0.5),
        (11.0, 6.7),
        (15.9, -2.1),
        (22.0, 19.0),
        (1.3, 4.0),
    ];
    let table_points = [
        (4.3, 4.1),
        (7.7, 10.4),
        (13.0, -1.7),
        (1.1, 16.5),
        (0.5, 20.2),
    ];
    let mut worst = (0.0_f64, 0.0_f64);
    for (model, points) in [(FIT, &fit_points[..]), (TABLE, &table_points[..])] {
        for &(m, a_deg) in points {
            for k in 0..4 {
                let f = |x: &[f64; 2]| {
                    let s = model.coefficients(x[0], x[1]).unwrap();
                    [s.cl, s.cd, s.ca, s.cn][k]
                };
                let (eg, eh) = fd_check(&f, [m, rad(a_deg)], [m, 0.1]);
                assert!(
                    eg < PARTIAL_TOL && eh < PARTIAL_TOL,
                    "{model:?} M {m} a {a_deg} coef {k}: {eg:e} {eh:e}"
                );
                worst = (worst.0.max(eg), worst.1.max(eh));
            }
        }
    }
    let held = FIT.coefficients(1.3, rad(4.0)).unwrap();
    for j in [held.cl, held.cd, held.ca, held.cn] {
        assert_eq!(
            (j.g[0], j.h[0][0], j.h[0][1]),
            (0.0, 0.0, 0.0),
            "held below Mach 2"
        );
    }
    #[cfg(feature = "std")]
    std::println!(
        "aero partials: worst relative error gradient {:.2e}, Hessian {:.2e}",
        worst.0,
        worst.1
    );
}

#[test]
fn engine_partials_match_central_differences() {
    // (rho, Vr, Mach, alpha deg, throttle); table points inside cells (throttle too).
    let points = [
        (2.0e-4, 5500.0, 5.3, 2.0, 1.95),
        (6.0e-5, 9000.0, 9.1, 7.2, 1.6),
        (1.5e-5, 14000.0, 14.2, -1.3, 0.1),
        (3.0e-3, 900.0, 0.85, 13.3, 0.6),
    ];
    let mut worst = (0.0_f64, 0.0_f64, 0.0_f64);
    for model in [ENG_FIT, ENG_TABLE] {
        for &(rho, vr, m, a_deg, phi) in &points {
            let x = [rho, vr, m, rad(a_deg)];
            for k in 0..3 {
                let f = |x: &[f64; 4]| {
                    let s = model.sample(x[0], x[1], x[2], x[3], phi).unwrap();
                    [s.thrust_lbf, s.isp_s, s.fuel_flow_slug_s][k]
                };
                let (eg, eh) = fd_check(&f, x, [rho, vr, m, 0.1]);
                assert!(
                    eg < PARTIAL_TOL && eh < PARTIAL_TOL,
                    "{model:?} {x:?} phi {phi} out {k}: {eg:e} {eh:e}"
                );
                worst = (worst.0.max(eg), worst.1.max(eh), worst.2);
            }
            // Throttle partials.
            let h = 1e-6;
            let s = model.sample(rho, vr, m, rad(a_deg), phi).unwrap();
            let p = model.values(rho, vr, m, rad(a_deg), phi + h).unwrap();
            let q = model.values(rho, vr, m, rad(a_deg), phi - h).unwrap();
            for (an, fp, fq) in [
                (s.thrust_dthrottle, p.thrust_lbf, q.thrust_lbf),
                (s.isp_dthrottle, p.isp_s, q.isp_s),
                (
                    s.fuel_flow_dthrottle,
                    p.fuel_flow_slug_s,
                    q.fuel_flow_slug_s,
                ),
            ] {
                let fd = (fp - fq) / (2.0 * h);
                let e = (an - fd).abs() / an.abs().max(1e-300);
                assert!(e < PARTIAL_TOL, "{model:?} throttle partial {an} vs {fd}");
                worst.2 = worst.2.max(e);
            }
        }
    }
    // CT and Isp on their own (Isp in Mach and throttle, including the linear continuation).
    for model in [ENG_FIT, ENG_TABLE] {
        for &(m, a_deg) in &[(6.5, 4.4), (17.0, 11.2)] {
            let f = |x: &[f64; 2]| model.capture_coefficient(x[0], x[1]).unwrap();
            let (eg, eh) = fd_check(&f, [m, rad(a_deg)], [m, 0.1]);
            assert!(
                eg < PARTIAL_TOL && eh < PARTIAL_TOL,
                "CT {model:?}: {eg:e} {eh:e}"
            );
        }
        for &(m, phi) in &[(6.5, 1.9), (8.0, 0.6), (16.5, 0.13)] {
            let f = |x: &[f64; 2]| model.specific_impulse(x[0], x[1]).unwrap();
            let (eg, eh) = fd_check(&f, [m, phi], [m, 0.1]);
            assert!(
                eg < PARTIAL_TOL && eh < PARTIAL_TOL,
                "Isp {model:?}: {eg:e} {eh:e}"
            );
            worst = (worst.0.max(eg), worst.1.max(eh), worst.2);
        }
    }
    #[cfg(feature = "std")]
    std::println!(
        "engine partials: worst relative error gradient {:.2e}, Hessian {:.2e}, throttle {:.2e}",
        worst.0,
        worst.1,
        worst.2
    );
}

// ------------------------------------------------------------------------------------------
// Identities, hand checks, behaviour at the edges.

#[test]
fn ca_cn_identities_on_the_model() {
    for model in [FIT, TABLE] {
        for m in [3.0, 8.0, 20.0] {
            let s = model.coefficients(m, 0.0).unwrap();
            assert_eq!(s.ca.v, s.cd.v, "CA = CD at alpha 0");
            assert_eq!(s.cn.v, s.cl.v, "CN = CL at alpha 0");
            // At 90 deg (outside the envelope: the identity function itself).
            let (ca, cn) = axial_normal(s.cl.v, s.cd.v, core::f64::consts::FRAC_PI_2);
            assert!((ca + s.cl.v).abs() < 1e-15 && (cn - s.cd.v).abs() < 1e-15);
        }
    }
}

#[test]
fn thrust_by_hand_eq_5_10() {
    // Table model at a knot (Mach 6, alpha 3 deg, phi_t 2): CT = 1.68873, Isp = 3146.1499 s
    // (Appendix A). T = 0.029 * 2 * 3146.1499 * 1e-4 * 32.174 * 6000 * 1.68873 * 300.
    let (rho, vr) = (1.0e-4, 6000.0);
    let s = ENG_TABLE.values(rho, vr, 6.0, rad(3.0), 2.0).unwrap();
    let want = 1_784_617.657_646_450_7;
    assert!(
        (s.thrust_lbf - want).abs() < 1e-9 * want,
        "{} vs {want}",
        s.thrust_lbf
    );
    assert!((s.isp_s - 3146.1499).abs() < 1e-9);
    let mdot = want / (G0_FT_S2 * 3146.1499);
    assert!((s.fuel_flow_slug_s - mdot).abs() < 1e-12 * mdot);
    // Fit model at Mach 10, alpha 5 deg, phi_t 2: CT and Isp evaluated from the printed
    // formulas, Eq. (A.14) and Eq. (A.22), independently (Python): 2.8637880587082614,
    // 1854.833966501755 s.
    let (ct, isp) = (2.8637880587082614, 1854.833966501755);
    let s = ENG_FIT.values(rho, vr, 10.0, rad(5.0), 2.0).unwrap();
    let want = 0.029 * 2.0 * isp * rho * G0_FT_S2 * vr * ct * 300.0;
    assert!(
        (s.thrust_lbf - want).abs() < 1e-12 * want,
        "{} vs {want}",
        s.thrust_lbf
    );
    assert!((s.isp_s - isp).abs() < 1e-10);
}

#[test]
fn tables_reproduce_breakpoints() {
    for (i, &a) in data::ALPHA_DEG.iter().enumerate() {
        for (j, &m) in data::MACH.iter().enumerate() {
            // a / DEG * DEG may differ from a by an ulp: the bilinear patch keeps that harmless.
            let c = TABLE.components(m, a / DEG);
            let want = [
                data::CL0_TABLE[i][j],
                data::CLA_TABLE[i][j],
                data::CD0_TABLE[i][j],
                data::CDA_TABLE[i][j],
            ];
            for k in 0..4 {
                assert!((c[k] - want[k]).abs() < 1e-14, "table {k} at ({a}, {m})");
            }
            let p = data::THROTTLE[i];
            let isp = ENG_TABLE.specific_impulse(m, p).unwrap().v;
            assert!(
                (isp - data::ISP_TABLE[i][j]).abs() < 1e-10,
                "Isp at ({p}, {m})"
            );
        }
    }
}

#[test]
fn fast_path_equals_jet_values_bit_for_bit() {
    for model in [FIT, TABLE] {
        for &(m, a) in &[(1.1, 3.0), (5.0, -3.0), (9.7, 8.8), (24.0, 21.0)] {
            let j = model.coefficients(m, rad(a)).unwrap().values();
            assert_eq!(j, model.coefficient_values(m, rad(a)).unwrap());
        }
    }
    for model in [ENG_FIT, ENG_TABLE] {
        for &(m, a, p) in &[(0.5, 1.0, 0.0), (5.0, 3.0, 0.2), (12.0, 20.0, 2.0)] {
            let j = model.sample(1e-4, 5000.0, m, rad(a), p).unwrap().values();
            assert_eq!(j, model.values(1e-4, 5000.0, m, rad(a), p).unwrap());
        }
    }
}

/// The alpha-only jets the control search asks for equal the alpha sections of the full jets
/// bit for bit (forward jets carry each variable's partials independently), on both sources,
/// across the envelope, below the fit's Mach floor and at zero throttle; and bad input is
/// refused the same way.
#[test]
fn reduced_samples_equal_the_full_jets() {
    use crate::vehicle::ENGINE_ALPHA;
    // The first-order samples: the full jets' values and gradients, bit for bit.
    fn first_order<const K: usize>(reduced: &Jet<K>, full: &Jet<K>, what: &str) {
        assert_eq!((reduced.v, reduced.g), (full.v, full.g), "{what}");
        assert_eq!(reduced.h, [[0.0; K]; K], "{what}: second partials");
    }
    let mut n = 0;
    for model in [
        FIT,
        TABLE,
        GhameAero {
            cl0_factor: 1.1,
            ..FIT
        },
    ] {
        for m in [0.4, 1.1, 1.9, 2.0, 3.7, 5.0, 9.7, 15.3, 24.0] {
            for a in [-3.0, -1.2, 0.0, 3.0, 6.5, 8.8, 14.0, 21.0] {
                let full = model.coefficients(m, rad(a)).unwrap();
                let [ca, cn] = model.axial_normal_in_alpha(m, rad(a)).unwrap();
                assert_eq!(ca, full.ca.section(1), "CA at M {m}, alpha {a}");
                assert_eq!(cn, full.cn.section(1), "CN at M {m}, alpha {a}");
                let first = model.coefficients_first_order(m, rad(a)).unwrap();
                for (r, f) in [(first.cl, full.cl), (first.cd, full.cd)] {
                    first_order(&r, &f, &format!("CL/CD at M {m}, alpha {a}"));
                }
                for (r, f) in [(first.ca, full.ca), (first.cn, full.cn)] {
                    first_order(&r, &f, &format!("CA/CN at M {m}, alpha {a}"));
                }
                n += 1;
            }
        }
        assert!(model.axial_normal_in_alpha(25.0, 0.1).is_err());
        assert!(model.axial_normal_in_alpha(5.0, f64::NAN).is_err());
        assert!(model.coefficients_first_order(0.1, 0.1).is_err());
    }
    let eng_disp = GhameEngine {
        thrust_factor: 0.9,
        ..ENG_FIT
    };
    for model in [ENG_FIT, ENG_TABLE, eng_disp] {
        for m in [0.5, 1.9, 3.0, 7.2, 12.0, 24.0] {
            for a in [-3.0, 1.0, 5.5, 20.0] {
                for p in [0.0, 0.2, 1.0, 1.7, 2.0] {
                    let (rho, vr) = (3.1e-5, 340.0 * m);
                    let full = model.sample(rho, vr, m, rad(a), p).unwrap();
                    let [t, f] = model.thrust_flow_in_alpha(rho, vr, m, rad(a), p).unwrap();
                    assert_eq!(t, full.thrust_lbf.section(ENGINE_ALPHA), "T at M {m}");
                    assert_eq!(
                        f,
                        full.fuel_flow_slug_s.section(ENGINE_ALPHA),
                        "mdot at M {m}"
                    );
                    let first = model.sample_first_order(rho, vr, m, rad(a), p).unwrap();
                    first_order(&first.thrust_lbf, &full.thrust_lbf, &format!("T at M {m}"));
                    first_order(&first.isp_s, &full.isp_s, &format!("Isp at M {m}"));
                    first_order(
                        &first.fuel_flow_slug_s,
                        &full.fuel_flow_slug_s,
                        &format!("mdot at M {m}"),
                    );
                    assert_eq!(
                        [
                            first.thrust_dthrottle,
                            first.isp_dthrottle,
                            first.fuel_flow_dthrottle
                        ],
                        [
                            full.thrust_dthrottle,
                            full.isp_dthrottle,
                            full.fuel_flow_dthrottle
                        ],
                        "throttle partials at M {m}"
                    );
                    n += 1;
                }
            }
        }
        assert!(model
            .thrust_flow_in_alpha(-1e-5, 3000.0, 5.0, 0.1, 1.0)
            .is_err());
        assert!(model
            .thrust_flow_in_alpha(1e-5, 3000.0, 5.0, 0.1, 2.5)
            .is_err());
        assert!(model
            .sample_first_order(1e-5, 3000.0, 5.0, f64::INFINITY, 1.0)
            .is_err());
    }
    assert_eq!(n, 3 * 72 + 3 * 120);
}

#[test]
fn fit_is_held_below_mach_2_and_continuous_there() {
    let at2 = FIT.coefficient_values(2.0, rad(5.0)).unwrap();
    for m in [0.4, 0.9, 1.5, 1.999] {
        assert_eq!(FIT.coefficient_values(m, rad(5.0)).unwrap(), at2);
    }
    let above = FIT.coefficient_values(2.0 + 1e-9, rad(5.0)).unwrap();
    assert!((above.cl - at2.cl).abs() < 1e-8 && (above.cd - at2.cd).abs() < 1e-8);
}

#[test]
fn zero_throttle_and_isp_continuation() {
    for model in [ENG_FIT, ENG_TABLE] {
        for m in [0.4, 2.0, 6.0, 16.0, 24.0] {
            let s = model.sample(1e-4, 6000.0, m, rad(4.0), 0.0).unwrap();
            assert_eq!(s.thrust_lbf.v, 0.0);
            assert_eq!(s.fuel_flow_slug_s.v, 0.0);
            assert!(
                s.thrust_lbf.is_finite() && s.isp_s.is_finite() && s.fuel_flow_slug_s.is_finite()
            );
            assert!(s.thrust_dthrottle.is_finite() && s.isp_dthrottle.is_finite());
            assert!(s.fuel_flow_dthrottle > 0.0);
            if model.source == ModelSource::Fit {
                assert!(s.isp_s.v > 500.0, "Isp(phi=0) from the continuation");
                assert!(s.thrust_dthrottle > 0.0, "T ~ Isp(0) phi near 0");
            } else {
                assert_eq!(s.isp_s.v, 0.0, "engine-off row of the table");
                assert_eq!(s.thrust_dthrottle, 0.0, "T ~ phi^2 near 0 with the table");
            }
        }
    }
    // C1 at phi_t = 0.25 for the fit: value and slope continuous.
    for m in [3.0, 10.0, 20.0] {
        let lo = isp_model_fit(
            Jet::<2>::variable(m, 0),
            Jet::<2>::variable(0.25 - 1e-12, 1),
        );
        let hi = isp_model_fit(Jet::<2>::variable(m, 0), Jet::<2>::variable(0.25, 1));
        assert!((lo.v - hi.v).abs() < 1e-8 * hi.v);
        assert!((lo.g[1] - hi.g[1]).abs() < 1e-9 * hi.g[1].abs());
        assert!((lo.g[0] - hi.g[0]).abs() < 1e-9 * hi.g[0].abs());
    }
}

#[test]
fn envelope_scan_is_finite_and_physical() {
    for im in 0..=60 {
        let m = MACH_MIN + (MACH_MAX - MACH_MIN) * im as f64 / 60.0;
        for ia in 0..=24 {
            let a = rad(ALPHA_MIN_DEG + ia as f64);
            for model in [FIT, TABLE] {
                let s = model.coefficients(m, a).unwrap();
                assert!(
                    s.cl.is_finite() && s.cd.is_finite() && s.ca.is_finite() && s.cn.is_finite()
                );
            }
            for model in [ENG_FIT, ENG_TABLE] {
                for ip in 0..=16 {
                    let s = model.sample(1e-4, 5000.0, m, a, ip as f64 / 8.0).unwrap();
                    assert!(
                        s.thrust_lbf.is_finite()
                            && s.isp_s.is_finite()
                            && s.fuel_flow_slug_s.is_finite()
                    );
                    assert!(s.isp_s.v >= 0.0 && s.thrust_lbf.v >= 0.0);
                    assert!(model.capture_coefficient(m, a).unwrap().v > 0.0);
                }
            }
        }
    }
    // The fit drag stays positive where the fits are valid.
    for im in 0..=44 {
        let m = 2.0 + 22.0 * im as f64 / 44.0;
        for ia in 0..=24 {
            let cd = FIT
                .coefficient_values(m, rad(ALPHA_MIN_DEG + ia as f64))
                .unwrap()
                .cd;
            assert!(cd > 0.0, "CD({m}, {ia}) = {cd}");
        }
    }
}

#[test]
fn dispersion_factors() {
    let (m, a) = (8.0, rad(6.0));
    let base = FIT.coefficients(m, a).unwrap();
    let f = GhameAero {
        cl0_factor: 1.2,
        ..FIT
    };
    let d = f.coefficients(m, a).unwrap();
    let cl0 = aero_fit(&CL0_FIT, 1.0 / m, 6.0);
    assert!((d.cl.v - base.cl.v - 0.2 * cl0).abs() < 1e-14);
    assert_eq!(d.cd.v, base.cd.v);
    let e = GhameEngine {
        thrust_factor: 1.05,
        ..ENG_FIT
    };
    let b = ENG_FIT.values(1e-4, 7000.0, m, a, 2.0).unwrap();
    let p = e.values(1e-4, 7000.0, m, a, 2.0).unwrap();
    assert!((p.thrust_lbf / b.thrust_lbf - 1.05).abs() < 1e-14);
    assert!((p.fuel_flow_slug_s / b.fuel_flow_slug_s - 1.05).abs() < 1e-14);
    assert_eq!(p.isp_s, b.isp_s);
}

#[test]
fn bad_input_gives_typed_errors() {
    let out = |e: Result<AeroSample, Error>, what: &str| match e {
        Err(Error::OutOfRange { what: w, .. }) => assert_eq!(w, what),
        other => panic!("expected OutOfRange({what}), got {other:?}"),
    };
    out(FIT.coefficients(30.0, 0.1), "mach");
    out(FIT.coefficients(0.3, 0.1), "mach");
    out(TABLE.coefficients(5.0, rad(25.0)), "alpha_rad");
    out(TABLE.coefficients(5.0, rad(-3.1)), "alpha_rad");
    assert_eq!(
        FIT.coefficients(f64::NAN, 0.1),
        Err(Error::NonFinite { what: "mach" })
    );
    assert_eq!(
        FIT.coefficients(5.0, f64::INFINITY),
        Err(Error::NonFinite { what: "alpha_rad" })
    );
    // The alpha ends are accepted with a 1e-9 rad tolerance.
    assert!(FIT.coefficients(5.0, rad(21.0) + 5e-10).is_ok());
    assert!(TABLE.coefficients(5.0, rad(-3.0) - 5e-10).is_ok());
    let eng = |r: Result<EngineSample, Error>| r.err().unwrap();
    let what = |e: Error| match e {
        Error::OutOfRange { what, .. } | Error::NonFinite { what } => what,
        _ => "",
    };
    assert_eq!(
        what(eng(ENG_FIT.sample(1e-4, 5000.0, 6.0, 0.1, -1.0))),
        "throttle"
    );
    assert_eq!(
        what(eng(ENG_FIT.sample(1e-4, 5000.0, 6.0, 0.1, 2.5))),
        "throttle"
    );
    assert_eq!(
        what(eng(ENG_FIT.sample(f64::NAN, 5000.0, 6.0, 0.1, 1.0))),
        "density_slug_ft3"
    );
    assert_eq!(
        what(eng(ENG_FIT.sample(-1e-4, 5000.0, 6.0, 0.1, 1.0))),
        "density_slug_ft3"
    );
    assert_eq!(
        what(eng(ENG_TABLE.sample(1e-4, -1.0, 6.0, 0.1, 1.0))),
        "relative_speed_ft_s"
    );
    assert_eq!(
        what(eng(ENG_TABLE.sample(1e-4, 5000.0, 30.0, 0.1, 1.0))),
        "mach"
    );
    assert_eq!(
        what(eng(ENG_TABLE.sample(1e-4, 5000.0, 6.0, rad(25.0), 1.0))),
        "alpha_rad"
    );
    assert!(ENG_FIT.specific_impulse(6.0, f64::NAN).is_err());
    let bad = GhameEngine {
        thrust_factor: -1.0,
        ..ENG_FIT
    };
    assert_eq!(
        what(bad.values(1e-4, 5000.0, 6.0, 0.1, 1.0).unwrap_err()),
        "thrust_factor"
    );
    let bad = GhameAero {
        cl0_factor: f64::NAN,
        ..FIT
    };
    assert_eq!(
        bad.coefficients(6.0, 0.1),
        Err(Error::NonFinite { what: "cl0_factor" })
    );
}
