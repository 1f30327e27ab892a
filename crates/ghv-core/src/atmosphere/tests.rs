use super::*;
use ghv_testkit::assert_close;

const KM_TO_FT: f64 = 1000.0 * FT_PER_M;

/// (geometric altitude km, density kg/m^3, speed of sound m/s).
/// -5..81 km: the `ambiance` Python package 1.3.1 (ICAO 1993, identical to US76 below 80 km
/// geopotential, with base pressures rounded to 6 digits, hence ~1e-5 differences).
/// 84..86 km (beyond ambiance's 81.02 km ceiling): `fluids` 1.3.1 `ATMOSPHERE_1976`, an independent
/// implementation of the 1976 equations; at 86 km it matches the 1976 report's printed
/// 6.958e-6 kg/m^3 and 274.10 m/s.
const REFERENCE: [(f64, f64, f64); 20] = [
    (-5.0, 1.931123196732851, 358.98633008791035),
    (0.0, 1.225000018124288, 340.293988026089),
    (5.0, 0.7364286133691456, 320.545406859744),
    (11.0, 0.36480143683538285, 295.15359145115207),
    (15.0, 0.19475454731505212, 295.0694935090715),
    (20.0, 0.08890963815503643, 295.0694935090715),
    (25.0, 0.04008375667736631, 298.38903875267926),
    (32.0, 0.0135550971963344, 303.02488562498957),
    (40.0, 0.003995656276775823, 317.18924664001145),
    (47.0, 0.0014965111901401062, 329.2097283753692),
    (50.0, 0.0010268756898187358, 329.79873100377444),
    (51.0, 0.0009068993840302901, 329.79873100377444),
    (60.0, 0.00030967559388573, 315.07344460230036),
    (71.0, 7.196455538452299e-05, 295.20287500521437),
    (75.0, 3.992078021996827e-05, 289.39626127809885),
    (80.0, 1.845788586788023e-05, 282.53793155563386),
    (81.0, 1.5749640273197638e-05, 281.14749024251245),
    (84.0, 9.693872413784996e-06, 276.937016355638),
    (85.0, 8.219500504352634e-06, 275.52007570136857),
    (86.0, 6.957820368802233e-06, 274.09632075180207),
];

#[test]
fn matches_published_us76_values() {
    let atm = Us76::default();
    let (mut max_rho, mut max_a) = (0.0f64, 0.0f64);
    for &(km, rho_ref, a_ref) in REFERENCE.iter() {
        let s = atm.sample(km * KM_TO_FT).unwrap();
        let rho_si = s.density / RHO_SI_TO_FT;
        let a_si = s.speed_of_sound / FT_PER_M;
        assert_close!(rho_si, rho_ref, 2e-5, format!("density at {km} km"));
        assert_close!(a_si, a_ref, 2e-5, format!("speed of sound at {km} km"));
        max_rho = max_rho.max((rho_si / rho_ref - 1.0).abs());
        max_a = max_a.max((a_si / a_ref - 1.0).abs());
    }
    println!("max rel error: density {max_rho:e}, speed of sound {max_a:e}");
}

#[test]
fn sea_level_in_interface_units() {
    // US76 sea level: 1.225 kg/m^3 = 0.0023769 slug/ft^3, 101,325 Pa = 2116.22 psf,
    // 288.15 K = 518.67 R, 340.294 m/s = 1116.45 ft/s.
    let s = Us76::default().sample(0.0).unwrap();
    assert_close!(s.density, 0.002_376_89, 1e-5, "rho0");
    assert_close!(s.pressure, 2_116.217, 1e-6, "p0");
    assert_close!(s.temperature, 518.67, 1e-12, "T0");
    assert_close!(s.speed_of_sound, 1_116.450, 1e-6, "a0");
}

#[test]
fn base_pressures_follow_from_constants() {
    let mut p = LAYER_P[0];
    for b in 0..N_LAYERS {
        let dh = LAYER_H[b + 1] - LAYER_H[b];
        let t_top = LAYER_T[b] + LAYER_L[b] * dh;
        assert_close!(
            t_top,
            LAYER_T[b + 1],
            1e-14,
            format!("layer {b} top temperature")
        );
        p *= if LAYER_L[b] == 0.0 {
            libm::exp(-K_HYDRO * dh / LAYER_T[b])
        } else {
            libm::pow(t_top / LAYER_T[b], -K_HYDRO / LAYER_L[b])
        };
        assert_close!(
            p,
            LAYER_P[b + 1],
            1e-13,
            format!("layer {} base pressure", b + 1)
        );
    }
}

/// Central difference of `f` at `x` with step `d`, Richardson-extrapolated (error O(d^4)).
fn diff1(f: &dyn Fn(f64) -> f64, x: f64, d: f64) -> f64 {
    let c = |d: f64| (f(x + d) - f(x - d)) / (2.0 * d);
    (4.0 * c(d / 2.0) - c(d)) / 3.0
}

/// Second central difference of `f` at `x` with step `d`, Richardson-extrapolated.
fn diff2(f: &dyn Fn(f64) -> f64, x: f64, d: f64) -> f64 {
    let c = |d: f64| (f(x + d) - 2.0 * f(x) + f(x - d)) / (d * d);
    (4.0 * c(d / 2.0) - c(d)) / 3.0
}

/// Checks the density and speed-of-sound derivatives against central differences; returns the
/// worst relative errors of (rho', rho'', a', a'') and of (rho'', a'') from second differences.
fn check_derivatives(atm: &Us76, km: &[f64]) -> [f64; 6] {
    let mut worst = [0.0f64; 6];
    let get = |h: f64| atm.sample(h).unwrap();
    let rho = |h: f64| get(h).density;
    let rho_h = |h: f64| get(h).density_dh;
    let a = |h: f64| get(h).speed_of_sound;
    let a_h = |h: f64| get(h).speed_of_sound_dh;
    for &k in km {
        let h = k * KM_TO_FT;
        let s = get(h);
        // Steps: density varies on a ~20,000 ft scale height, temperature on ~6,500 ft (above
        // 86 km); the second differences of values need larger steps against roundoff.
        let fd = [
            diff1(&rho, h, 100.0),
            diff1(&rho_h, h, 100.0),
            diff1(&a, h, 100.0),
            diff1(&a_h, h, 100.0),
            diff2(&rho, h, 200.0),
            diff2(&a, h, 200.0),
        ];
        let an = [
            s.density_dh,
            s.density_dh2,
            s.speed_of_sound_dh,
            s.speed_of_sound_dh2,
            s.density_dh2,
            s.speed_of_sound_dh2,
        ];
        // Floors for the relative errors, so that derivatives that vanish (isothermal layers,
        // zeros of the perturbation) are judged against the size they would have.
        let (rf1, rf2) = (s.density / 2.0e4, s.density / 4.0e8);
        let (af1, af2) = (s.speed_of_sound / 1.0e6, s.speed_of_sound / 1.0e12);
        let floor = [rf1, rf2, af1, af2, rf2, af2];
        let tol = [1e-8, 1e-8, 1e-8, 1e-8, 1e-6, 1e-5];
        for i in 0..6 {
            let e = (fd[i] - an[i]).abs() / an[i].abs().max(floor[i]);
            assert!(
                e < tol[i],
                "{k} km, check {i}: fd {:e} analytic {:e}, rel {e:e}",
                fd[i],
                an[i]
            );
            worst[i] = worst[i].max(e);
        }
    }
    worst
}

/// Altitudes inside the layers (km, geometric), and above 86 km in the extrapolation.
const INSIDE: [f64; 14] = [
    -3.0, 2.0, 8.0, 16.0, 26.0, 38.0, 44.0, 49.0, 55.0, 65.0, 78.0, 83.0, 90.0, 150.0,
];

#[test]
fn derivatives_match_central_differences() {
    let worst = check_derivatives(&Us76::default(), &INSIDE);
    println!("standard: worst rel errors rho' rho'' a' a'' (rho'' a'' from values): {worst:?}");
    let perturbed = Us76::new(1.3, true).unwrap();
    let worst = check_derivatives(&perturbed, &INSIDE);
    println!("perturbed: worst rel errors rho' rho'' a' a'' (rho'' a'' from values): {worst:?}");
}

#[test]
fn perturbations_scale_density_only() {
    let std = Us76::default();
    let pert = Us76::new(0.8, true).unwrap();
    for km in [3.75, 10.0, 33.0, 61.0] {
        let (a, b) = (
            std.sample(km * KM_TO_FT).unwrap(),
            pert.sample(km * KM_TO_FT).unwrap(),
        );
        // Eq. (7.5): 1 + 0.2 sin(2 pi h_km / 15).
        let factor = 0.8 * (1.0 + 0.2 * libm::sin(2.0 * core::f64::consts::PI * km / 15.0));
        assert_close!(
            b.density,
            factor * a.density,
            1e-14,
            format!("perturbed density at {km} km")
        );
        assert_eq!(b.speed_of_sound, a.speed_of_sound);
        assert_eq!(b.speed_of_sound_dh, a.speed_of_sound_dh);
        assert_eq!(b.pressure, a.pressure);
        assert_eq!(b.temperature, a.temperature);
    }
    // Peak of the sinusoid at h = 3.75 km: exactly 1.2 times the constant factor.
    let a = std.sample(3.75 * KM_TO_FT).unwrap();
    let b = pert.sample(3.75 * KM_TO_FT).unwrap();
    assert_close!(b.density, 0.96 * a.density, 1e-14, "peak factor");
}

#[test]
fn continuous_across_layer_boundaries_and_top() {
    let atm = Us76::default();
    let r0 = R0_GEOPOTENTIAL_M;
    for &hb in LAYER_H.iter().skip(1) {
        let z_ft = r0 * hb / (r0 - hb) * FT_PER_M;
        let (lo, hi) = (
            atm.sample(z_ft - 1e-7).unwrap(),
            atm.sample(z_ft + 1e-7).unwrap(),
        );
        assert_close!(
            hi.density,
            lo.density,
            1e-10,
            format!("density at H = {hb}")
        );
        assert_close!(
            hi.speed_of_sound,
            lo.speed_of_sound,
            1e-10,
            format!("a at H = {hb}")
        );
        assert_close!(hi.pressure, lo.pressure, 1e-10, format!("p at H = {hb}"));
    }
    // At the top (86 km) the extrapolation also continues the first derivatives.
    let (lo, hi) = (
        atm.sample(US76_TOP_ALTITUDE_FT - 1e-7).unwrap(),
        atm.sample(US76_TOP_ALTITUDE_FT + 1e-7).unwrap(),
    );
    assert_close!(hi.density_dh, lo.density_dh, 1e-8, "rho' at 86 km");
    assert_close!(
        hi.speed_of_sound_dh,
        lo.speed_of_sound_dh,
        1e-8,
        "a' at 86 km"
    );
    assert_close!(US76_TOP_ALTITUDE_FT * M_PER_FT, 86_000.0, 1e-6, "86 km top");
    // Monotone density all the way to the ceiling, finite and positive.
    let mut prev = f64::INFINITY;
    for i in 0..=200 {
        let h = US76_MIN_ALTITUDE_FT
            + (US76_MAX_ALTITUDE_FT - US76_MIN_ALTITUDE_FT) * (i as f64) / 200.0;
        let s = atm.sample(h).unwrap();
        assert!(s.density > 0.0 && s.density < prev, "density at {h} ft");
        assert!(s.speed_of_sound.is_finite() && s.density_dh2.is_finite());
        prev = s.density;
    }
}

#[test]
fn bad_input_gives_typed_errors() {
    let atm = Us76::default();
    assert_eq!(
        atm.sample(f64::NAN),
        Err(Error::NonFinite {
            what: "altitude_ft"
        })
    );
    assert!(matches!(
        atm.sample(f64::INFINITY),
        Err(Error::NonFinite { .. })
    ));
    assert!(matches!(
        atm.sample(-10.0 * KM_TO_FT),
        Err(Error::OutOfRange {
            what: "altitude_ft",
            ..
        })
    ));
    assert!(matches!(
        atm.sample(US76_MAX_ALTITUDE_FT * 1.01),
        Err(Error::OutOfRange { .. })
    ));
    assert!(atm.sample(US76_MIN_ALTITUDE_FT).is_ok());
    assert!(atm.sample(US76_MAX_ALTITUDE_FT).is_ok());
    for f in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(Us76::new(f, false).is_err(), "density_factor {f}");
        let bad = Us76 {
            density_factor: f,
            density_sinusoid: true,
            ..Us76::default()
        };
        assert!(bad.sample(1000.0).is_err());
    }
    assert!(matches!(
        Us76::new(-1.0, false),
        Err(Error::OutOfRange {
            what: "density_factor",
            ..
        })
    ));
    assert!(matches!(
        Us76::new(f64::NAN, false),
        Err(Error::NonFinite {
            what: "density_factor"
        })
    ));
    // Through a reference and a trait object.
    let dynamic: &dyn Atmosphere = &atm;
    assert!((&dynamic).sample(0.0).is_ok());
}

/// The dispersed sinusoid: amplitude, wavelength and phase as given; the defaults are Eq. (7.5).
#[test]
fn sinusoid_amplitude_wavelength_phase() {
    let eq75 = Us76::new(1.0, true).unwrap();
    let same = Us76::default().with_sinusoid(0.2, 15.0, 0.0).unwrap();
    let s = Us76::default().with_sinusoid(0.1, 10.0, 90.0).unwrap();
    let plain = Us76::default();
    for km in [1.0, 20.0, 31.3] {
        let h = km * KM_TO_FT;
        let r = plain.sample(h).unwrap().density;
        assert_eq!(eq75.sample(h).unwrap(), same.sample(h).unwrap());
        let want = 1.0
            + 0.1
                * libm::sin(2.0 * core::f64::consts::PI * km / 10.0 + core::f64::consts::FRAC_PI_2);
        let got = s.sample(h).unwrap().density / r;
        assert!((got - want).abs() < 1e-12, "{km} km: {got} vs {want}");
    }
    assert!(Us76::default().with_sinusoid(1.0, 15.0, 0.0).is_err());
    assert!(Us76::default().with_sinusoid(0.2, 0.0, 0.0).is_err());
    assert!(Us76::default().with_sinusoid(0.2, 15.0, f64::NAN).is_err());
}

/// The planning variant with rounded layer corners ([`US76_PLANNING_CORNER_M`]): the standard
/// itself outside the bands; inside them the derivatives are those of its values (central
/// differences); at every interior boundary rho' and a'
/// are continuous where the standard's jump; the temperature stays within dL w / 4 of the
/// standard's, and from 20 km up the density within 0.3 %.
#[test]
fn rounded_corners_are_c1_and_close_to_the_standard() {
    let exact = Us76::default();
    let w = US76_PLANNING_CORNER_M;
    let round = Us76 {
        corner_smoothing_m: w,
        ..exact
    };
    let r0 = R0_GEOPOTENTIAL_M;
    let z_ft = |hgeo: f64| r0 * hgeo / (r0 - hgeo) * FT_PER_M;
    // Outside the bands: bit for bit the standard.
    for km in INSIDE {
        let h = km * KM_TO_FT;
        assert_eq!(
            round.sample(h).unwrap(),
            exact.sample(h).unwrap(),
            "{km} km"
        );
    }
    let mut worst_rho = 0.0_f64;
    for b in 1..N_LAYERS {
        let hb = LAYER_H[b];
        // Derivatives in the band, inside and near its edges (geometric km); not at Hb itself,
        // where the second derivatives jump (p stays the standard's, whose T' jumps there).
        let km: [f64; 4] = [-0.8, -0.3, 0.4, 0.8].map(|x| z_ft(hb + x * w) / KM_TO_FT);
        let worst = check_derivatives(&round, &km);
        assert!(worst.iter().all(|e| e.is_finite()), "{worst:?}");
        // Continuity of rho' and a' across the boundary (the standard's jump by dL/T).
        let z = z_ft(hb);
        let (lo, hi) = (
            round.sample(z - 1e-6).unwrap(),
            round.sample(z + 1e-6).unwrap(),
        );
        let (elo, ehi) = (
            exact.sample(z - 1e-6).unwrap(),
            exact.sample(z + 1e-6).unwrap(),
        );
        let jump = |a: f64, b: f64| (a - b).abs() / a.abs().max(b.abs());
        assert!(
            jump(lo.density_dh, hi.density_dh) < 1e-8,
            "rho' at H = {hb}"
        );
        assert!(
            (lo.speed_of_sound_dh - hi.speed_of_sound_dh).abs() < 1e-10,
            "a' at H = {hb}"
        );
        assert!(
            (elo.speed_of_sound_dh - ehi.speed_of_sound_dh).abs() > 1e-5,
            "the standard's a' jumps at H = {hb}"
        );
        // Closeness: the temperature within dL w / 4 (deg R = 1.8 K), density within 0.3 %.
        let dl = (LAYER_L[b] - LAYER_L[b - 1]).abs();
        for x in [-0.9, -0.5, 0.0, 0.5, 0.9] {
            let h = z_ft(hb + x * w);
            let (s, e) = (round.sample(h).unwrap(), exact.sample(h).unwrap());
            assert!(
                (s.temperature - e.temperature).abs() <= 1.8 * dl * w / 4.0 * (1.0 + 1e-9),
                "T at H = {hb} + {x} w"
            );
            assert_eq!(s.pressure, e.pressure);
            // Same pressure, so density moves inversely with the temperature.
            assert_close!(
                s.density / e.density,
                e.temperature / s.temperature,
                1e-13,
                format!("rho at H = {hb} + {x} w")
            );
            if b >= 2 {
                // The ascent's boundaries (20 km and above).
                worst_rho = worst_rho.max((s.density / e.density - 1.0).abs());
            }
        }
    }
    println!("rounded corners: largest density change from 20 km up {worst_rho:e}");
    assert!(worst_rho < 3e-3 && worst_rho > 0.0, "{worst_rho}");
    // Bad widths are refused.
    for bad in [-1.0, f64::NAN, US76_MAX_CORNER_M * 1.01] {
        let atm = Us76 {
            corner_smoothing_m: bad,
            ..exact
        };
        assert!(atm.sample(100_000.0).is_err(), "{bad}");
    }
}

#[test]
fn layer_log_pressures_are_the_logs_of_the_layer_pressures() {
    // The table of ln(p_b) is libm's log of each base pressure, to the last bit.
    for b in 0..LAYER_P.len() {
        assert_eq!(
            LAYER_LN_P[b].to_bits(),
            libm::log(LAYER_P[b]).to_bits(),
            "layer {b}"
        );
    }
}
