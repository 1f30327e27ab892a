//! The GHAME vehicle (Generic Hypersonic Aerodynamics Model Example, Chapter 5 and Appendix A):
//! aerodynamics [`GhameAero`] and engine [`GhameEngine`], each from the curve fits of Appendix A
//! (the default, as in the dissertation) or from its tables.
//!
//! # Model
//! - `CL = f_CL0 CL0(M, a) + CLa(M, a) a`, `CD = CD0(M, a) + CDa(M, a) a`, with `a` the angle of
//!   attack in degrees inside the fits and tables (Eq. (5.3) and Eq. (5.4), elevon 0), and
//!   `CA`, `CN` from [`super::axial_normal`]. `S_ref` = 6000 ft^2.
//! - Thrust `T = 0.029 phi_t Isp(M, phi_t) rho G0 Vr CT(a, M) Ac` (Eq. (5.10)), `Ac` = 300 ft^2,
//!   fuel flow `mdot = T / (G0 Isp) = 0.029 phi_t rho Vr CT Ac` (computed without the division,
//!   so it is well defined where Isp = 0).
//!
//! # Fits (Appendix A, each equation cited where it is coded; coefficients with every printed
//! digit; CDa's last two are reconstructed, see [`CDA_FIT`])
//! - The four aero fits were made on the table columns Mach >= 2 and diverge below (the CL0 fit
//!   is -32 at Mach 0.4 where the table has -0.04). Below Mach 2 the fit model is HELD at
//!   Mach 2: it is evaluated at `max(M, 2)` and its Mach partials are zero for `M < 2` (the value
//!   is continuous at Mach 2, the Mach derivative jumps there). Use [`ModelSource::Table`] for
//!   subsonic and transonic work; the scramjet ascent flies Mach 5-16.
//! - The CT fit (quadratic in ln M) is used over the whole envelope.
//! - The Isp fit `1000 / z` is used for `phi_t >= 0.25` (the smallest nonzero table throttle).
//!   Below that it is unusable: `z` has a `-0.0299/phi_t` term, so the fit has a spurious
//!   minimum near `phi_t = 0.03`, a pole near `phi_t = 0.005` and is negative below. For
//!   `0 <= phi_t < 0.25` the model continues the fit LINEARLY in `phi_t` from 0.25 (value and
//!   slope matched, so Isp is C1 in throttle; at `phi_t = 0`, Isp = 520-980 s depending on Mach).
//!   Thrust and fuel flow are exactly 0 at `phi_t = 0`, and every partial stays finite.
//!
//! # Tables
//! Piecewise bilinear interpolation in (alpha [deg], Mach) for the aero coefficients and CT and
//! in (phi_t, Mach) for Isp, in plain Mach (not ln Mach: the classic GHAME lookup, which
//! reproduces the breakpoint values exactly). Partials are those of the bilinear patch of the
//! cell containing the point; on a breakpoint the cell above it is used (right-hand derivative;
//! at the top breakpoint the last cell, left-hand). The Isp table's first row is the engine-off
//! value 0 and is used as printed, so in `0 < phi_t < 0.25` the table Isp ramps linearly from 0.
//!
//! # Dispersions
//! - `cl0_factor` multiplies CL0 only: `CL = f CL0 + CLa alpha`.
//! - `thrust_factor` multiplies thrust AND fuel flow at unchanged Isp: the dissertation's
//!   Sec. 7.2.3.2 scales "the total thrust" of the engine model, and its open-loop runs report
//!   that with lower thrust "mass rate is lower", i.e. the mass rate follows the thrust through
//!   `mdot = T / (G0 Isp)`.
//!
//! # Envelope
//! Mach 0.4-24, alpha -3..21 deg (with a 1e-9 rad tolerance at both ends), throttle 0..2,
//! density and relative speed >= 0. Outside: [`Error::OutOfRange`] naming the quantity
//! (`"mach"`, `"alpha_rad"`, `"throttle"`, `"density_slug_ft3"`, `"relative_speed_ft_s"`);
//! NaN or infinite input: [`Error::NonFinite`].

use super::ghame_data as data;
use super::{
    axial_normal_generic, AeroSample, AeroValues, Aerodynamics, Engine, EngineSample, EngineValues,
};
use crate::ad::{Dual, Jet, Scalar};
use crate::units::{DEG, G0_FT_S2};
use crate::Error;

/// Reference area S_ref (ft^2).
pub const SREF_FT2: f64 = 6000.0;
/// Engine capture area A_c (ft^2).
pub const CAPTURE_AREA_FT2: f64 = 300.0;
/// Largest throttle setting phi_t.
pub const MAX_THROTTLE: f64 = 2.0;
/// Fuel/air ratio per unit throttle (stoichiometric at phi_t = 1), Eq. (5.10).
pub const FUEL_AIR_PER_THROTTLE: f64 = 0.029;
/// Smallest Mach number of the model.
pub const MACH_MIN: f64 = 0.4;
/// Largest Mach number of the model.
pub const MACH_MAX: f64 = 24.0;
/// Smallest angle of attack of the model (deg).
pub const ALPHA_MIN_DEG: f64 = -3.0;
/// Largest angle of attack of the model (deg).
pub const ALPHA_MAX_DEG: f64 = 21.0;
/// Tolerance (rad) accepted beyond the angle-of-attack ends (so a solver's bound is usable).
pub const ALPHA_TOL_RAD: f64 = 1e-9;
/// The aero fits are held at this Mach number below it (their fit domain starts here).
pub const AERO_FIT_MACH_MIN: f64 = 2.0;
/// Below this throttle the Isp fit is continued linearly (its fit domain starts here).
pub const ISP_FIT_THROTTLE_MIN: f64 = 0.25;

/// CD0 fit, Eq. (A.8): terms 1, x, x^2, x^3, y, y^2, y^3, xy, xy^2, x^2y (x = 1/M, y = alpha deg).
#[allow(clippy::excessive_precision)]
pub const CD0_FIT: [f64; 10] = [
    0.02288046350678314,
    -0.009838883993226041,
    0.5191974766999029,
    -0.6054070629390214,
    0.0004492661130680898,
    -0.0001089326853701854,
    -1.245491956603068E-05,
    0.005322199262109339,
    -0.001552558275058275,
    -0.006230753754297086,
];
/// CDalpha fit, Eq. (A.9), same terms. The print breaks off before the last two (xy^2, x^2y);
/// they are the linear least-squares fit to the CDalpha table over the columns Mach >= 2 (the
/// domain the other aero fits were made on) with the eight printed coefficients held fixed. An
/// unconstrained 10-term fit to those 45 points gives back the eight printed ones to 1e-12.
#[allow(clippy::excessive_precision)]
pub const CDA_FIT: [f64; 10] = [
    -0.001711432610477896,
    0.003113436406775853,
    -0.02328020149614377,
    0.03471224427423899,
    0.0001836383876779103,
    1.503198421948422E-05,
    -6.403541588726772E-08,
    0.001373090167597314,
    2.2749195249195262e-05,
    0.00013122489596526153,
];
/// CL0 fit, Eq. (A.10), same terms.
#[allow(clippy::excessive_precision)]
pub const CL0_FIT: [f64; 10] = [
    0.01525858829887088,
    -0.5487052370434285,
    2.365405789423327,
    -2.918197694819037,
    0.002628151805075891,
    -0.0009599723118316869,
    3.915139044768676E-06,
    -0.05342505647854649,
    0.001639042138417138,
    0.0008215234304324364,
];
/// CLalpha fit, Eq. (A.11), same terms.
#[allow(clippy::excessive_precision)]
pub const CLA_FIT: [f64; 10] = [
    0.004056183731744061,
    0.07649021439311123,
    -0.07390202521762121,
    0.1634541706944361,
    -8.894049021791353E-05,
    6.502099116161616E-05,
    -1.212869435091657E-06,
    0.001871609094346339,
    -8.018308080808081E-05,
    -0.002465907725710150,
];
/// CT fit, Eq. (A.14): terms 1, x, x^2, y, y^2, xy (x = alpha deg, y = ln M).
#[allow(clippy::excessive_precision)]
pub const CT_FIT: [f64; 6] = [
    0.2600464082059642,
    0.01527537816578171,
    -1.924001924002474E-08,
    -0.6017185588104934,
    0.6909092174165687,
    0.02169241439073307,
];
/// Isp fit, Eq. (A.22): `z = b[0] + sum b[k] f_k`, `Isp = 1000/z`, with the terms f1 to f7 of
/// `isp_fit_raw` and `isp_fit_mach_part` (Eq. (A.15) to Eq. (A.21)).
#[allow(clippy::excessive_precision)]
pub const ISP_FIT: [f64; 8] = [
    0.1040565990642441,
    0.3649668348281674,
    -0.02987940888679714,
    1.455398174797576,
    0.7012132017557569,
    -2.188899162976031,
    0.6295934403674957,
    -0.1053092147726738,
];

/// Which representation of the GHAME data a model evaluates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ModelSource {
    /// The curve fits of Appendix A (what the dissertation flew).
    #[default]
    Fit,
    /// Bilinear interpolation of the Appendix A tables.
    Table,
}

/// GHAME aerodynamics (see the module docs for the model and its envelope).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct GhameAero {
    /// Fits (default) or tables.
    pub source: ModelSource,
    /// Dispersion factor on CL0 (default 1): `CL = f CL0 + CLa alpha`.
    pub cl0_factor: f64,
}

impl Default for GhameAero {
    fn default() -> Self {
        Self {
            source: ModelSource::Fit,
            cl0_factor: 1.0,
        }
    }
}

/// GHAME engine, Eq. (5.10) (see the module docs for the model and its envelope).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct GhameEngine {
    /// Fits (default) or tables.
    pub source: ModelSource,
    /// Dispersion factor on thrust and fuel flow (default 1), Sec. 7.2.3.2.
    pub thrust_factor: f64,
}

impl Default for GhameEngine {
    fn default() -> Self {
        Self {
            source: ModelSource::Fit,
            thrust_factor: 1.0,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Input checks.

fn check_mach(mach: f64) -> Result<f64, Error> {
    Error::in_range("mach", mach, MACH_MIN, MACH_MAX)
}

/// The angle-of-attack range [`ALPHA_MIN_DEG`, `ALPHA_MAX_DEG`] in radians (converted as
/// `deg * (pi / 180)`: the bounds an optimal control problem uses by default).
pub fn alpha_range_rad() -> (f64, f64) {
    let d = core::f64::consts::PI / 180.0;
    (ALPHA_MIN_DEG * d, ALPHA_MAX_DEG * d)
}

fn check_alpha(alpha_rad: f64) -> Result<f64, Error> {
    let a = Error::finite("alpha_rad", alpha_rad)?;
    let (lo, hi) = alpha_range_rad();
    if a < lo - ALPHA_TOL_RAD || a > hi + ALPHA_TOL_RAD {
        return Err(Error::OutOfRange {
            what: "alpha_rad",
            value: a,
            min: lo,
            max: hi,
        });
    }
    Ok(a)
}

fn check_throttle(throttle: f64) -> Result<f64, Error> {
    Error::in_range("throttle", throttle, 0.0, MAX_THROTTLE)
}

// ---------------------------------------------------------------------------------------------
// Fits and tables, generic over f64 / jets.

/// An aero fit in the printed nesting
/// `c0 + x(c1 + x(c2 + x c3)) + y(c4 + y(c5 + y c6)) + xy(c7 + y c8 + x c9)`: Eq. (A.8),
/// Eq. (A.9), Eq. (A.10) or Eq. (A.11) with its coefficients.
pub(crate) fn aero_fit<S: Scalar>(c: &[f64; 10], x: S, y: S) -> S {
    let px = ((x * c[3] + c[2]) * x + c[1]) * x;
    let py = ((y * c[6] + c[5]) * y + c[4]) * y;
    let pxy = x * y * (y * c[8] + x * c[9] + c[7]);
    px + py + pxy + c[0]
}

/// The CT fit, Eq. (A.14), at alpha (deg) and Mach.
pub(crate) fn ct_fit<S: Scalar>(alpha_deg: S, mach: S) -> S {
    // Eq. (A.13): x = alpha (deg); Eq. (A.12): y = ln M.
    let (x, y) = (alpha_deg, mach.ln());
    let c = &CT_FIT;
    // Eq. (A.14).
    (x * c[2] + c[1]) * x + (y * c[4] + c[3]) * y + x * y * c[5] + c[0]
}

/// The Mach part `sum_{k>=3} b_k f_k(M)` of the Isp fit's `z`: f3 = M, Eq. (A.17);
/// f4 = M ln M, Eq. (A.18); f5 = M sqrt(M), Eq. (A.19); f6 = M^2, Eq. (A.20);
/// f7 = M^2 ln M, Eq. (A.21).
fn isp_fit_mach_part<S: Scalar>(mach: S) -> S {
    let b = &ISP_FIT;
    let (m, lm) = (mach, mach.ln());
    let m2 = m * m;
    m * b[3] + m * lm * b[4] + m * m.sqrt() * b[5] + m2 * b[6] + m2 * lm * b[7]
}

/// The Isp fit `1000/z` exactly as printed (valid for phi_t > 0; see [`isp_model_fit`]).
pub(crate) fn isp_fit_raw<S: Scalar>(mach: S, throttle: S) -> S {
    let b = &ISP_FIT;
    // Eq. (A.22) with f1 = 1/sqrt(phi_t), Eq. (A.15), and f2 = 1/phi_t, Eq. (A.16).
    let z = isp_fit_mach_part(mach) + throttle.sqrt().recip() * b[1] + throttle.recip() * b[2];
    // Eq. (A.23) and Eq. (A.24): Isp = 1000 / z.
    (z + b[0]).recip() * 1000.0
}

/// The fit-based Isp model: the fit for phi_t >= 0.25, its linear continuation below.
pub(crate) fn isp_model_fit<S: Scalar>(mach: S, throttle: S) -> S {
    if throttle.value() >= ISP_FIT_THROTTLE_MIN {
        return isp_fit_raw(mach, throttle);
    }
    let b = &ISP_FIT;
    let p = ISP_FIT_THROTTLE_MIN;
    let sp = libm::sqrt(p);
    // z at phi_lo (a jet in Mach) and dz/dphi there (a number).
    let z = isp_fit_mach_part(mach) + (b[0] + b[1] / sp + b[2] / p);
    let dz_dphi = -0.5 * b[1] / (p * sp) - b[2] / (p * p);
    let r = z.recip();
    let isp_lo = r * 1000.0;
    let disp_dphi = r * r * (-1000.0 * dz_dphi);
    isp_lo + disp_dphi * (throttle - p)
}

/// The cell `i` (with `bp[i] <= x < bp[i+1]`, clamped to the first and last cells).
fn cell(bp: &[f64], x: f64) -> usize {
    let n = bp.len();
    let mut i = 0;
    while i + 2 < n && x >= bp[i + 1] {
        i += 1;
    }
    i
}

/// Bilinear interpolation of a 9 x 13 table at (row coordinate, Mach).
pub(crate) fn bilinear<S: Scalar>(table: &[[f64; 13]; 9], rows: &[f64; 9], r: S, mach: S) -> S {
    let i = cell(rows, r.value());
    let j = cell(&data::MACH, mach.value());
    let t = (r - rows[i]) * (1.0 / (rows[i + 1] - rows[i]));
    let u = (mach - data::MACH[j]) * (1.0 / (data::MACH[j + 1] - data::MACH[j]));
    let (f00, f01) = (table[i][j], table[i][j + 1]);
    let (f10, f11) = (table[i + 1][j], table[i + 1][j + 1]);
    t * (f10 - f00) + u * (f01 - f00) + t * u * (f11 - f10 - f01 + f00) + f00
}

// ---------------------------------------------------------------------------------------------
// Aerodynamics.

impl GhameAero {
    /// Checks the dispersion factor.
    pub fn validate(&self) -> Result<(), Error> {
        Error::finite("cl0_factor", self.cl0_factor).map(|_| ())
    }

    /// (CL0, CLalpha [per deg], CD0, CDalpha [per deg]) at Mach and alpha (rad).
    pub(crate) fn components<S: Scalar>(&self, mach: S, alpha_rad: S) -> [S; 4] {
        let a = alpha_rad * DEG;
        match self.source {
            ModelSource::Fit => {
                let m = if mach.value() < AERO_FIT_MACH_MIN {
                    S::cst(AERO_FIT_MACH_MIN)
                } else {
                    mach
                };
                // Eq. (A.7): x = 1/M; Eq. (A.6): y = alpha (deg), `a` above.
                let x = m.recip();
                [
                    aero_fit(&CL0_FIT, x, a),
                    aero_fit(&CLA_FIT, x, a),
                    aero_fit(&CD0_FIT, x, a),
                    aero_fit(&CDA_FIT, x, a),
                ]
            }
            ModelSource::Table => [
                bilinear(&data::CL0_TABLE, &data::ALPHA_DEG, a, mach),
                bilinear(&data::CLA_TABLE, &data::ALPHA_DEG, a, mach),
                bilinear(&data::CD0_TABLE, &data::ALPHA_DEG, a, mach),
                bilinear(&data::CDA_TABLE, &data::ALPHA_DEG, a, mach),
            ],
        }
    }

    /// (CL, CD, CA, CN) at checked inputs.
    fn eval<S: Scalar>(&self, mach: S, alpha_rad: S) -> [S; 4] {
        let [cl0, cla, cd0, cda] = self.components(mach, alpha_rad);
        let a = alpha_rad * DEG;
        // Eq. (5.3), elevon 0, with the CL0 factor of Eq. (7.4).
        let cl = cl0 * self.cl0_factor + cla * a;
        // Eq. (5.4).
        let cd = cd0 + cda * a;
        let (ca, cn) = axial_normal_generic(cl, cd, alpha_rad);
        [cl, cd, ca, cn]
    }

    fn check(&self, mach: f64, alpha_rad: f64) -> Result<(f64, f64), Error> {
        self.validate()?;
        Ok((check_mach(mach)?, check_alpha(alpha_rad)?))
    }
}

impl Aerodynamics for GhameAero {
    fn reference_area_ft2(&self) -> f64 {
        SREF_FT2
    }

    fn alpha_range(&self) -> (f64, f64) {
        alpha_range_rad()
    }

    fn mach_range(&self) -> (f64, f64) {
        (MACH_MIN, MACH_MAX)
    }

    fn coefficients(&self, mach: f64, alpha_rad: f64) -> Result<AeroSample, Error> {
        let (m, a) = self.check(mach, alpha_rad)?;
        let [cl, cd, ca, cn] = self
            .eval(Jet::<2>::variable(m, 0), Jet::<2>::variable(a, 1))
            .map(symmetric);
        Ok(AeroSample { cl, cd, ca, cn })
    }

    fn coefficients_first_order(&self, mach: f64, alpha_rad: f64) -> Result<AeroSample, Error> {
        let (m, a) = self.check(mach, alpha_rad)?;
        // First-order duals run the jets' first-order formulas: the same values and gradients
        // as `coefficients` bit for bit (test `reduced_samples_equal_the_full_jets`).
        let [cl, cd, ca, cn] = self
            .eval(Dual::<2>::variable(m, 0), Dual::<2>::variable(a, 1))
            .map(|d| d.to_jet());
        Ok(AeroSample { cl, cd, ca, cn })
    }

    fn coefficient_values(&self, mach: f64, alpha_rad: f64) -> Result<AeroValues, Error> {
        let (m, a) = self.check(mach, alpha_rad)?;
        let [cl, cd, ca, cn] = self.eval(m, a);
        Ok(AeroValues { cl, cd, ca, cn })
    }

    fn axial_normal_in_alpha(&self, mach: f64, alpha_rad: f64) -> Result<[Jet<1>; 2], Error> {
        let (m, a) = self.check(mach, alpha_rad)?;
        // Forward jets carry each variable's partials independently: these equal the alpha
        // sections of `coefficients` bit for bit (test `reduced_samples_equal_the_full_jets`).
        let [_, _, ca, cn] = self.eval(Jet::<1>::constant(m), Jet::<1>::variable(a, 0));
        Ok([ca, cn])
    }
}

// ---------------------------------------------------------------------------------------------
// Engine.

impl GhameEngine {
    /// Checks the dispersion factor (finite, >= 0).
    pub fn validate(&self) -> Result<(), Error> {
        Error::in_range("thrust_factor", self.thrust_factor, 0.0, f64::INFINITY).map(|_| ())
    }

    /// Capture-area coefficient CT with partials in (Mach, alpha [rad]).
    pub fn capture_coefficient(&self, mach: f64, alpha_rad: f64) -> Result<Jet<2>, Error> {
        let (m, a) = (check_mach(mach)?, check_alpha(alpha_rad)?);
        Ok(symmetric(
            self.ct(Jet::<2>::variable(m, 0), Jet::<2>::variable(a, 1)),
        ))
    }

    /// Specific impulse (s) with partials in (Mach, throttle).
    pub fn specific_impulse(&self, mach: f64, throttle: f64) -> Result<Jet<2>, Error> {
        let (m, p) = (check_mach(mach)?, check_throttle(throttle)?);
        Ok(symmetric(
            self.isp(Jet::<2>::variable(m, 0), Jet::<2>::variable(p, 1)),
        ))
    }

    fn ct<S: Scalar>(&self, mach: S, alpha_rad: S) -> S {
        let a = alpha_rad * DEG;
        match self.source {
            ModelSource::Fit => ct_fit(a, mach),
            ModelSource::Table => bilinear(&data::CT_TABLE, &data::ALPHA_DEG, a, mach),
        }
    }

    fn isp<S: Scalar>(&self, mach: S, throttle: S) -> S {
        match self.source {
            ModelSource::Fit => isp_model_fit(mach, throttle),
            ModelSource::Table => bilinear(&data::ISP_TABLE, &data::THROTTLE, throttle, mach),
        }
    }

    /// (thrust, Isp, fuel flow) at checked inputs: Eq. (5.10) (restated as Eq. (7.1)).
    fn eval<S: Scalar>(&self, rho: S, vr: S, mach: S, alpha_rad: S, throttle: S) -> [S; 3] {
        let ct = self.ct(mach, alpha_rad);
        let isp = self.isp(mach, throttle);
        // Eq. (5.9) over G0: the captured air mass flow (slug/s).
        let air = rho * vr * ct * CAPTURE_AREA_FT2;
        // Fuel mass flow: the fuel/air ratio 0.029 phi_t times the air flow.
        let fuel = air * throttle * (FUEL_AIR_PER_THROTTLE * self.thrust_factor);
        // Eq. (5.7), T = mdot G0 Isp (so mdot = T / (G0 Isp), Eq. (3.20) and Eq. (7.2)).
        let thrust = fuel * isp * G0_FT_S2;
        [thrust, isp, fuel]
    }

    fn check(
        &self,
        rho: f64,
        vr: f64,
        mach: f64,
        alpha_rad: f64,
        throttle: f64,
    ) -> Result<[f64; 5], Error> {
        self.validate()?;
        Ok([
            Error::in_range("density_slug_ft3", rho, 0.0, f64::INFINITY)?,
            Error::in_range("relative_speed_ft_s", vr, 0.0, f64::INFINITY)?,
            check_mach(mach)?,
            check_alpha(alpha_rad)?,
            check_throttle(throttle)?,
        ])
    }
}

/// Makes a Hessian exactly symmetric (the jet arithmetic sums the two triangles in different
/// orders, so they can differ in the last bit).
fn symmetric<const N: usize>(mut j: Jet<N>) -> Jet<N> {
    for i in 0..N {
        for k in 0..i {
            let m = 0.5 * (j.h[i][k] + j.h[k][i]);
            j.h[i][k] = m;
            j.h[k][i] = m;
        }
    }
    j
}

/// Splits a jet in (rho, Vr, M, alpha, phi) into the jet in the first four and d/dphi.
fn split_throttle(j: &Jet<5>) -> (Jet<4>, f64) {
    let mut out = Jet::<4>::constant(j.v);
    for i in 0..4 {
        out.g[i] = j.g[i];
        for k in 0..4 {
            out.h[i][k] = j.h[i][k];
        }
    }
    (symmetric(out), j.g[4])
}

/// [`split_throttle`] for a first-order dual: (value and first partials, dT/dphi_t).
fn split_throttle_first_order(d: &Dual<5>) -> (Jet<4>, f64) {
    let mut j = Jet::<4>::constant(d.v);
    j.g.copy_from_slice(&d.g[..4]);
    (j, d.g[4])
}

impl GhameEngine {
    /// The sample at checked inputs `x` over scalars `S` (jets or duals in the five inputs),
    /// each output's throttle partial split off by `split`.
    fn sample_over<S: Scalar>(
        &self,
        x: [f64; 5],
        variable: fn(f64, usize) -> S,
        split: fn(&S) -> (Jet<4>, f64),
    ) -> EngineSample {
        let v = |i: usize| variable(x[i], i);
        let [t, isp, mdot] = self.eval(v(0), v(1), v(2), v(3), v(4));
        let (thrust_lbf, thrust_dthrottle) = split(&t);
        let (isp_s, isp_dthrottle) = split(&isp);
        let (fuel_flow_slug_s, fuel_flow_dthrottle) = split(&mdot);
        EngineSample {
            thrust_lbf,
            isp_s,
            fuel_flow_slug_s,
            thrust_dthrottle,
            isp_dthrottle,
            fuel_flow_dthrottle,
        }
    }
}

impl Engine for GhameEngine {
    fn max_throttle(&self) -> f64 {
        MAX_THROTTLE
    }

    fn mach_range(&self) -> (f64, f64) {
        (MACH_MIN, MACH_MAX)
    }

    fn sample(
        &self,
        density_slug_ft3: f64,
        relative_speed_ft_s: f64,
        mach: f64,
        alpha_rad: f64,
        throttle: f64,
    ) -> Result<EngineSample, Error> {
        let x = self.check(
            density_slug_ft3,
            relative_speed_ft_s,
            mach,
            alpha_rad,
            throttle,
        )?;
        Ok(self.sample_over(x, Jet::<5>::variable, split_throttle))
    }

    fn sample_first_order(
        &self,
        density_slug_ft3: f64,
        relative_speed_ft_s: f64,
        mach: f64,
        alpha_rad: f64,
        throttle: f64,
    ) -> Result<EngineSample, Error> {
        let x = self.check(
            density_slug_ft3,
            relative_speed_ft_s,
            mach,
            alpha_rad,
            throttle,
        )?;
        // As `sample`, over first-order duals (see `coefficients_first_order`).
        Ok(self.sample_over(x, Dual::<5>::variable, split_throttle_first_order))
    }

    fn values(
        &self,
        density_slug_ft3: f64,
        relative_speed_ft_s: f64,
        mach: f64,
        alpha_rad: f64,
        throttle: f64,
    ) -> Result<EngineValues, Error> {
        let [rho, vr, m, a, p] = self.check(
            density_slug_ft3,
            relative_speed_ft_s,
            mach,
            alpha_rad,
            throttle,
        )?;
        let [thrust_lbf, isp_s, fuel_flow_slug_s] = self.eval(rho, vr, m, a, p);
        Ok(EngineValues {
            thrust_lbf,
            isp_s,
            fuel_flow_slug_s,
        })
    }

    fn thrust_flow_in_alpha(
        &self,
        density_slug_ft3: f64,
        relative_speed_ft_s: f64,
        mach: f64,
        alpha_rad: f64,
        throttle: f64,
    ) -> Result<[Jet<1>; 2], Error> {
        let [rho, vr, m, a, p] = self.check(
            density_slug_ft3,
            relative_speed_ft_s,
            mach,
            alpha_rad,
            throttle,
        )?;
        let c = Jet::<1>::constant;
        // One variable instead of five: the same alpha partials (see `axial_normal_in_alpha`).
        let [thrust, _, fuel] = self.eval(c(rho), c(vr), c(m), Jet::<1>::variable(a, 0), c(p));
        Ok([thrust, fuel])
    }
}

#[cfg(test)]
mod tests;
