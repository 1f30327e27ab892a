//! Atmosphere models: the [`Atmosphere`] trait and the US Standard Atmosphere 1976 ([`Us76`]).
//!
//! The model is evaluated in SI from the constants of the 1976 standard and converted to the
//! interface units (ft, slug/ft^3, psf, deg R, ft/s). Density and speed of sound come with their
//! exact first and second derivatives in geometric altitude, which the costate equations need
//! (dRho/dr, dVs/dr and, through the Newton Jacobian, their second derivatives).
//!
//! # Range
//! - Geometric altitude from -5 km (the standard's lower limit) to 86 km (84.852 km geopotential,
//!   the top of the standard's seven geopotential layers): the 1976 standard.
//! - From 86 km to 1000 km ([`US76_MAX_ALTITUDE_FT`]): a smooth extrapolation, not the 1976 upper
//!   atmosphere. The molecular-scale temperature leaves the last layer's lapse rate L = -2 K/km
//!   exponentially, `T = T_top + L s (1 - exp(-(H - H_top)/s))` with `s = 2 km` geopotential
//!   (so T tends to 182.946 K), and pressure follows hydrostatically in closed form. Temperature,
//!   pressure, density and speed of sound are continuous with their first altitude derivatives at
//!   86 km (the second derivatives jump, as they do at every layer boundary of the standard).
//!   The extrapolated density is about 8 % below the 1976 value at 100 km and falls much faster than
//!   it above about 110 km, where the air no longer matters to an air-breathing vehicle.
//! - Below -5 km or above 1000 km: [`Error::OutOfRange`]; a non-finite altitude: [`Error::NonFinite`].
//!
//! # Limitations
//! Between 80 and 86 km the standard's kinetic temperature is the molecular-scale temperature times
//! the molecular-weight ratio M/M0 (down to 0.999579 at 86 km); ghv returns the molecular-scale
//! temperature there (at most 0.042 % high). Density, pressure and speed of sound depend only on the
//! molecular-scale temperature and are exact.

use crate::units::FT_PER_M;
use crate::Error;

/// Metres per foot (exact).
const M_PER_FT: f64 = 0.3048;
/// Kilograms per slug: lbm (0.45359237 kg) times standard gravity in ft/s^2 (exact definitions).
const KG_PER_SLUG: f64 = 0.453_592_37 * G0_SI / M_PER_FT;
/// Pascal per psf: lbf (0.45359237 kg x 9.80665 m/s^2) per square foot.
const PA_PER_PSF: f64 = 0.453_592_37 * G0_SI / (M_PER_FT * M_PER_FT);
/// kg/m^3 -> slug/ft^3.
const RHO_SI_TO_FT: f64 = M_PER_FT * M_PER_FT * M_PER_FT / KG_PER_SLUG;

/// US76: effective Earth radius r0 for geopotential altitude (m).
const R0_GEOPOTENTIAL_M: f64 = 6_356_766.0;
/// US76: standard gravity g0' (m^2/(s^2 m'), numerically m/s^2).
const G0_SI: f64 = 9.806_65;
/// US76: universal gas constant R* (J/(kmol K)).
const R_STAR: f64 = 8_314.32;
/// US76: sea-level mean molecular weight M0 (kg/kmol).
const M0: f64 = 28.964_4;
/// US76: ratio of specific heats.
const GAMMA: f64 = 1.4;
/// Hydrostatic constant g0' M0 / R* (K/m).
const K_HYDRO: f64 = G0_SI * M0 / R_STAR;

/// Number of geopotential layers of the standard below 84.852 km.
const N_LAYERS: usize = 7;
/// Layer base geopotential altitudes Hb (m'); the last entry is the top of the last layer.
const LAYER_H: [f64; N_LAYERS + 1] = [
    0.0, 11_000.0, 20_000.0, 32_000.0, 47_000.0, 51_000.0, 71_000.0, 84_852.0,
];
/// Layer molecular-scale temperature gradients Lb (K/m').
const LAYER_L: [f64; N_LAYERS] = [-6.5e-3, 0.0, 1.0e-3, 2.8e-3, 0.0, -2.8e-3, -2.0e-3];
/// Layer base molecular-scale temperatures Tb (K): 288.15 K and the gradients above.
const LAYER_T: [f64; N_LAYERS + 1] = [
    288.15, 216.65, 216.65, 228.65, 270.65, 270.65, 214.65, 186.946,
];
/// Layer base pressures Pb (Pa): 101,325 Pa and the hydrostatic equation through the layers above,
/// evaluated in 40-digit arithmetic from the constants (the test `base_pressures_follow_from_constants`
/// recomputes them). The samples read their logs, [`LAYER_LN_P`].
#[cfg_attr(not(test), allow(dead_code))]
const LAYER_P: [f64; N_LAYERS + 1] = [
    101_325.0,
    22_632.063_973_462_93,
    5_474.888_669_677_78,
    868.018_684_755_227_4,
    110.906_305_554_965_88,
    66.938_873_118_687_27,
    3.956_420_428_040_728_7,
    0.373_383_589_976_215_8,
];
/// ln of [`LAYER_P`] (libm's log of each, to the last bit: a test checks), so a sample takes
/// one log fewer.
const LAYER_LN_P: [f64; N_LAYERS + 1] = [
    11.52608845149651,
    10.027122939659227,
    8.60792722017253,
    6.7662132406443645,
    4.708685750764905,
    4.203779861442011,
    1.3753396841602625,
    -0.9851489964133073,
];
/// Geopotential scale s (m') over which the temperature gradient decays above 84.852 km.
const EXTRAP_SCALE_M: f64 = 2_000.0;

/// Lowest accepted geometric altitude (ft): -5 km, the standard's lower limit.
pub const US76_MIN_ALTITUDE_FT: f64 = -5_000.0 * FT_PER_M;
/// Top of the 1976 standard's layers (ft): 84.852 km geopotential, 86 km geometric.
pub const US76_TOP_ALTITUDE_FT: f64 =
    R0_GEOPOTENTIAL_M * 84_852.0 / (R0_GEOPOTENTIAL_M - 84_852.0) * FT_PER_M;
/// Highest accepted geometric altitude (ft): 1000 km (the extrapolation's documented ceiling).
pub const US76_MAX_ALTITUDE_FT: f64 = 1_000_000.0 * FT_PER_M;

/// Atmospheric properties at one geometric altitude, with the altitude derivatives the costate equations need.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct AtmosphereSample {
    /// Density (slug/ft^3), perturbations included.
    pub density: f64,
    /// Static pressure (psf).
    pub pressure: f64,
    /// Temperature (deg R).
    pub temperature: f64,
    /// Speed of sound (ft/s).
    pub speed_of_sound: f64,
    /// d(density)/dh (slug/ft^3 per ft), geometric altitude h.
    pub density_dh: f64,
    /// d2(density)/dh2 (slug/ft^3 per ft^2).
    pub density_dh2: f64,
    /// d(speed of sound)/dh (1/s).
    pub speed_of_sound_dh: f64,
    /// d2(speed of sound)/dh2 (1/(ft s)).
    pub speed_of_sound_dh2: f64,
}

/// An atmosphere model: properties as functions of geometric altitude.
pub trait Atmosphere {
    /// Properties at geometric altitude `altitude_ft` (ft); bad input or settings give an error.
    fn sample(&self, altitude_ft: f64) -> Result<AtmosphereSample, Error>;
}

impl<A: Atmosphere + ?Sized> Atmosphere for &A {
    fn sample(&self, altitude_ft: f64) -> Result<AtmosphereSample, Error> {
        (**self).sample(altitude_ft)
    }
}

/// US Standard Atmosphere 1976 with the density perturbations of Sec. 7.2.3.
///
/// Density is `density_factor * rho_76(h)`, times `(1 + A sin(2 pi h_km / L + phi))` when
/// `density_sinusoid` is set (Eq. (7.5) with A = 0.2, L = 15 km, phi = 0, the defaults; h_km the
/// geometric altitude in km; a Monte Carlo campaign disperses A, L and phi); the derivatives
/// include the factors. Pressure, temperature and speed of sound are never perturbed.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default))]
pub struct Us76 {
    /// Constant factor on density (finite, > 0; 1 for the standard).
    pub density_factor: f64,
    /// Multiply density by the altitude-varying factor of Eq. (7.5).
    pub density_sinusoid: bool,
    /// Amplitude A of the sinusoid (0.2 in Eq. (7.5); |A| < 1 keeps the density positive).
    pub sinusoid_amplitude: f64,
    /// Wavelength L of the sinusoid (km; 15 in Eq. (7.5)).
    pub sinusoid_wavelength_km: f64,
    /// Phase phi of the sinusoid (deg; 0 in Eq. (7.5)).
    pub sinusoid_phase_deg: f64,
    /// Half-width w (geopotential m') of the band over which each interior layer boundary's
    /// temperature corner is rounded off; 0 (the default) is the standard exactly. See
    /// [`US76_PLANNING_CORNER_M`].
    pub corner_smoothing_m: f64,
}

/// The corner rounding the guidance plans with (m', [`Us76::corner_smoothing_m`]).
///
/// The standard's temperature is piecewise linear in geopotential altitude, so the density's
/// and the speed of sound's altitude derivatives, which the costate equations carry, jump at the
/// layer boundaries (11, 20, 32, 47, 51 and 71 km): a Newton iteration whose interval straddles
/// one cannot converge below the jump (a residual of ~1e-3 at 32 km in a pull-up). Within
/// |H - Hb| < w the temperature is `T + dL (x + w)^2 / (4 w) - dL max(x, 0)`, x = H - Hb,
/// dL the change of gradient: C1 in H, at most dL w / 4 (0.45 K at 32 km for w = 1 km) from
/// the standard, exactly the standard outside the bands.
pub const US76_PLANNING_CORNER_M: f64 = 1_000.0;

/// Largest accepted [`Us76::corner_smoothing_m`] (m'): the bands of the 47 and 51 km
/// boundaries must not overlap.
pub const US76_MAX_CORNER_M: f64 = 2_000.0;

/// Amplitude of the sinusoid of Eq. (7.5).
pub const SINUSOID_AMPLITUDE: f64 = 0.2;
/// Wavelength of the sinusoid of Eq. (7.5) (km).
pub const SINUSOID_WAVELENGTH_KM: f64 = 15.0;

impl Default for Us76 {
    fn default() -> Self {
        Self {
            density_factor: 1.0,
            density_sinusoid: false,
            sinusoid_amplitude: SINUSOID_AMPLITUDE,
            sinusoid_wavelength_km: SINUSOID_WAVELENGTH_KM,
            sinusoid_phase_deg: 0.0,
            corner_smoothing_m: 0.0,
        }
    }
}

/// The unperturbed standard in SI, with derivatives in geometric altitude z (m).
#[derive(Debug, Clone, Copy)]
struct StandardSi {
    /// Molecular-scale temperature (K).
    t: f64,
    /// Pressure (Pa).
    p: f64,
    /// Density (kg/m^3) and its first two z-derivatives.
    rho: [f64; 3],
    /// Speed of sound (m/s) and its first two z-derivatives.
    a: [f64; 3],
}

/// Temperature (K) with its first two H-derivatives, and ln(p / Pa), at geopotential altitude `h` (m').
fn temperature_and_log_pressure(h: f64) -> ([f64; 3], f64) {
    if h > LAYER_H[N_LAYERS] {
        // Extrapolation above 84.852 km: T = T_inf - L s e, e = exp(-x/s), T_inf = T_top + L s.
        // Hydrostatics: ln p = ln p_top - k [x / T_inf + (s / T_inf) ln(T / T_top)] (closed form).
        let l = LAYER_L[N_LAYERS - 1];
        let s = EXTRAP_SCALE_M;
        let t_top = LAYER_T[N_LAYERS];
        let t_inf = t_top + l * s;
        let x = h - LAYER_H[N_LAYERS];
        let e = libm::exp(-x / s);
        let t = t_inf - l * s * e;
        let ln_p =
            LAYER_LN_P[N_LAYERS] - K_HYDRO * (x / t_inf + (s / t_inf) * libm::log(t / t_top));
        return ([t, l * e, -l * e / s], ln_p);
    }
    // Layer b with LAYER_H[b] <= h (layer 0 also covers -5 km <= z < 0).
    let mut b = 0;
    while b + 1 < N_LAYERS && h >= LAYER_H[b + 1] {
        b += 1;
    }
    let (hb, tb, lb, ln_pb) = (LAYER_H[b], LAYER_T[b], LAYER_L[b], LAYER_LN_P[b]);
    let t = tb + lb * (h - hb);
    let ln_p = if lb == 0.0 {
        ln_pb - K_HYDRO * (h - hb) / tb
    } else {
        ln_pb - (K_HYDRO / lb) * libm::log(t / tb)
    };
    ([t, lb, 0.0], ln_p)
}

/// The molecular-scale temperature with its first two H-derivatives rounded off over the band
/// |H - Hb| < `w` of an interior layer boundary Hb ([`US76_PLANNING_CORNER_M`]); `None` outside
/// every band (or `w` = 0), where the standard holds.
fn rounded_temperature(h: f64, [t, t_h, t_hh]: [f64; 3], w: f64) -> Option<[f64; 3]> {
    if w <= 0.0 {
        return None;
    }
    for b in 1..N_LAYERS {
        let x = h - LAYER_H[b];
        if x.abs() < w {
            let dl = LAYER_L[b] - LAYER_L[b - 1];
            let (ramp, step) = if x >= 0.0 { (x, 1.0) } else { (0.0, 0.0) };
            let s = (x + w) * (x + w) / (4.0 * w);
            return Some([
                t + dl * (s - ramp),
                t_h + dl * ((x + w) / (2.0 * w) - step),
                t_hh + dl / (2.0 * w),
            ]);
        }
    }
    None
}

/// The 1976 standard at geometric altitude `z` (m), already range-checked, with the layer
/// corners rounded off over `corner_m` ([`rounded_temperature`]).
fn standard_si(z: f64, corner_m: f64) -> StandardSi {
    let r0 = R0_GEOPOTENTIAL_M;
    // Geopotential altitude H = r0 z / (r0 + z) and its z-derivatives.
    let h = r0 * z / (r0 + z);
    let hz = (r0 / (r0 + z)) * (r0 / (r0 + z));
    let hzz = -2.0 * hz / (r0 + z);

    let (exact, ln_p) = temperature_and_log_pressure(h);
    let p = libm::exp(ln_p);
    let ([t, t_h, t_hh], q, q_h) = match rounded_temperature(h, exact, corner_m) {
        None => {
            let [t, t_h, t_hh] = exact;
            // q = d ln(rho)/dH = -k/T - T'/T; rho_H = rho q, rho_HH = rho (q^2 + q').
            let q = -(K_HYDRO + t_h) / t;
            let q_h = (K_HYDRO * t_h + t_h * t_h) / (t * t) - t_hh / t;
            (exact, q, q_h)
        }
        Some([ts, ts_h, ts_hh]) => {
            // In a band: pressure stays hydrostatic on the standard's T (C1, its log slope
            // -k/T continuous); density p M0 / (R* Ts) and the speed of sound follow the
            // rounded Ts, so both are C1 with continuous first derivatives.
            let [t0, t0_h, _] = exact;
            let q = -K_HYDRO / t0 - ts_h / ts;
            let q_h = K_HYDRO * t0_h / (t0 * t0) - ts_hh / ts + (ts_h / ts) * (ts_h / ts);
            ([ts, ts_h, ts_hh], q, q_h)
        }
    };
    let rho = p * M0 / (R_STAR * t);
    let rho_h = rho * q;
    let rho_hh = rho * (q * q + q_h);

    // Chain rule to geometric altitude.
    let rho_z = rho_h * hz;
    let rho_zz = rho_hh * hz * hz + rho_h * hzz;
    let t_z = t_h * hz;
    let t_zz = t_hh * hz * hz + t_h * hzz;

    // a = sqrt(gamma R* T / M0): a' = a T'/(2T), a'' = a (T''/(2T) - T'^2/(4T^2)).
    let a = libm::sqrt(GAMMA * R_STAR * t / M0);
    let a_z = a * t_z / (2.0 * t);
    let a_zz = a * (t_zz / (2.0 * t) - t_z * t_z / (4.0 * t * t));

    StandardSi {
        t,
        p,
        rho: [rho, rho_z, rho_zz],
        a: [a, a_z, a_zz],
    }
}

impl Us76 {
    /// The standard with a constant density factor and optionally the factor of Eq. (7.5), validated.
    pub fn new(density_factor: f64, density_sinusoid: bool) -> Result<Self, Error> {
        let atm = Self {
            density_factor,
            density_sinusoid,
            ..Self::default()
        };
        atm.validate()?;
        Ok(atm)
    }

    /// The same standard with the sinusoid of Eq. (7.5) of amplitude `amplitude`, wavelength
    /// `wavelength_km` and phase `phase_deg` (turned on), validated.
    pub fn with_sinusoid(
        self,
        amplitude: f64,
        wavelength_km: f64,
        phase_deg: f64,
    ) -> Result<Self, Error> {
        let atm = Self {
            density_sinusoid: true,
            sinusoid_amplitude: amplitude,
            sinusoid_wavelength_km: wavelength_km,
            sinusoid_phase_deg: phase_deg,
            ..self
        };
        atm.validate()?;
        Ok(atm)
    }

    /// Checks the settings: `density_factor` finite and > 0; with the sinusoid, |amplitude| < 1
    /// (density stays positive), wavelength in [0.1, 1e4] km, phase finite.
    pub fn validate(&self) -> Result<(), Error> {
        if self.density_sinusoid {
            Error::in_range("sinusoid_amplitude", self.sinusoid_amplitude, -0.99, 0.99)?;
            Error::in_range(
                "sinusoid_wavelength_km",
                self.sinusoid_wavelength_km,
                0.1,
                1e4,
            )?;
            Error::in_range(
                "sinusoid_phase_deg",
                self.sinusoid_phase_deg,
                -3600.0,
                3600.0,
            )?;
        }
        Error::in_range(
            "corner_smoothing_m",
            self.corner_smoothing_m,
            0.0,
            US76_MAX_CORNER_M,
        )?;
        let f = Error::finite("density_factor", self.density_factor)?;
        if f <= 0.0 {
            return Err(Error::OutOfRange {
                what: "density_factor",
                value: f,
                min: f64::MIN_POSITIVE,
                max: f64::MAX,
            });
        }
        Ok(())
    }

    /// The density perturbation factor and its first two derivatives in geometric altitude (per m).
    fn density_factor_si(&self, z: f64) -> [f64; 3] {
        let f = self.density_factor;
        if !self.density_sinusoid {
            return [f, 0.0, 0.0];
        }
        // Eq. (7.5): 1 + A sin(2 pi h_km / L + phi) = 1 + A sin(w z + phi), w = 2 pi / (1000 L) m
        // (A = 0.2, L = 15 km, phi = 0 as printed: w z + 0 is w z, bit for bit).
        let a = self.sinusoid_amplitude;
        let w = 2.0 * core::f64::consts::PI / (self.sinusoid_wavelength_km * 1000.0);
        let arg = w * z + self.sinusoid_phase_deg * (core::f64::consts::PI / 180.0);
        let (s, c) = libm::sincos(arg);
        [f * (1.0 + a * s), f * a * w * c, -f * a * w * w * s]
    }
}

impl Atmosphere for Us76 {
    fn sample(&self, altitude_ft: f64) -> Result<AtmosphereSample, Error> {
        self.validate()?;
        let h_ft = Error::in_range(
            "altitude_ft",
            altitude_ft,
            US76_MIN_ALTITUDE_FT,
            US76_MAX_ALTITUDE_FT,
        )?;
        let z = h_ft * M_PER_FT;
        let std = standard_si(z, self.corner_smoothing_m);
        let [f, f_z, f_zz] = self.density_factor_si(z);
        let [r, r_z, r_zz] = std.rho;
        let rho = [
            f * r,
            f_z * r + f * r_z,
            f_zz * r + 2.0 * f_z * r_z + f * r_zz,
        ];
        Ok(AtmosphereSample {
            density: rho[0] * RHO_SI_TO_FT,
            pressure: std.p / PA_PER_PSF,
            temperature: std.t * 1.8,
            speed_of_sound: std.a[0] * FT_PER_M,
            density_dh: rho[1] * RHO_SI_TO_FT * M_PER_FT,
            density_dh2: rho[2] * RHO_SI_TO_FT * M_PER_FT * M_PER_FT,
            // (ft/s)/ft = (m/s)/m; (ft/s)/ft^2 = (m/s)/m^2 * (m/ft).
            speed_of_sound_dh: std.a[1],
            speed_of_sound_dh2: std.a[2] * M_PER_FT,
        })
    }
}

#[cfg(test)]
mod tests;
