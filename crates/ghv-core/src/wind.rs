//! Wind models: the [`Wind`] trait, [`NoWind`] (the default) and a tabulated profile [`WindTable`].
//!
//! A wind is the air's velocity relative to the rotating Earth, east and north components, as a
//! function of geometric altitude; the dynamics subtract it from the Earth-relative velocity to
//! get the air-relative velocity of Eq. (3.29). The costate equations also need its altitude
//! derivative, which every sample carries.
//!
//! The two shipped profiles ([`GUIDANCE_CSV`], [`TRUTH_CSV`]) are synthetic stand-ins for the
//! dissertation's Kennedy Space Center winds (`data/winds/README.md` of this crate).

use core::fmt;

use crate::Error;

/// Most knots a [`WindTable`] holds (it lives on the stack: no heap).
pub const WIND_TABLE_CAPACITY: usize = 256;

/// The wind profile the guidance plans with (0-300,000 ft every 2,500 ft).
pub const GUIDANCE_CSV: &str = include_str!("../data/winds/guidance.csv");

/// The wind profile the simulated vehicle flies through (0-300,000 ft every 2,500 ft).
pub const TRUTH_CSV: &str = include_str!("../data/winds/truth.csv");

/// The header line a wind CSV must start with.
pub const WIND_CSV_HEADER: &str = "altitude_ft,east_ft_s,north_ft_s";

/// Wind velocity (east, north), ft/s, and its altitude derivative at one altitude.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct WindSample {
    /// Eastward wind (ft/s).
    pub east_ft_s: f64,
    /// Northward wind (ft/s).
    pub north_ft_s: f64,
    /// d(east)/dh (1/s), geometric altitude h in ft.
    pub east_dh: f64,
    /// d(north)/dh (1/s).
    pub north_dh: f64,
    /// d2(east)/dh2 (1/(s ft)); zero for linear tables.
    pub east_dh2: f64,
    /// d2(north)/dh2 (1/(s ft)).
    pub north_dh2: f64,
}

/// A wind model: east/north wind as a function of geometric altitude.
pub trait Wind {
    /// Wind at geometric altitude `altitude_ft` (ft); a non-finite altitude is an error.
    fn sample(&self, altitude_ft: f64) -> Result<WindSample, Error>;
}

impl<W: Wind + ?Sized> Wind for &W {
    fn sample(&self, altitude_ft: f64) -> Result<WindSample, Error> {
        (**self).sample(altitude_ft)
    }
}

/// No wind: zero velocity and derivative at every altitude.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NoWind;

impl Wind for NoWind {
    fn sample(&self, altitude_ft: f64) -> Result<WindSample, Error> {
        Error::finite("altitude_ft", altitude_ft)?;
        Ok(WindSample::default())
    }
}

/// How a [`WindTable`] interpolates between its knots.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum WindInterpolation {
    /// Piecewise linear (the shipped data's own rule): the derivative jumps at every knot.
    #[default]
    Linear,
    /// Natural cubic spline through the knots: the wind, its derivative and its second
    /// derivative are continuous. The costate equations carry the wind's altitude derivative,
    /// so with linear winds their right-hand side jumps at every knot and a Newton iteration
    /// whose interval straddles one stalls at a residual of ~1e-5; the guidance plans on the
    /// spline (the dissertation's "smoothing was done on the data for guidance purposes").
    Spline,
}

/// Tabulated east/north wind versus geometric altitude, end values held.
///
/// [`WindInterpolation::Linear`] (the default): between knots the wind is linear and its
/// derivative is the segment's slope (a knot belongs to the segment above it).
/// [`WindInterpolation::Spline`]: the natural cubic spline through the knots (C2). Below the
/// first knot and at or above the last one the end values hold and the derivatives are 0.
///
/// # Memory
/// Five arrays of [`WIND_TABLE_CAPACITY`] `f64` (10 KiB) inline, whatever the number of knots.
#[derive(Clone, PartialEq)]
pub struct WindTable {
    altitude_ft: [f64; WIND_TABLE_CAPACITY],
    east_ft_s: [f64; WIND_TABLE_CAPACITY],
    north_ft_s: [f64; WIND_TABLE_CAPACITY],
    /// The spline's second derivatives at the knots (ft/s per ft^2; zero when linear).
    east_d2: [f64; WIND_TABLE_CAPACITY],
    north_d2: [f64; WIND_TABLE_CAPACITY],
    len: usize,
    interpolation: WindInterpolation,
}

impl Default for WindTable {
    /// A calm table: two knots (0 and 1 ft) with zero wind, so zero everywhere.
    fn default() -> Self {
        let mut t = Self::empty();
        t.len = 2;
        t.altitude_ft[1] = 1.0;
        t
    }
}

impl fmt::Debug for WindTable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("WindTable")
            .field("altitude_ft", &self.altitudes_ft())
            .field("east_ft_s", &self.east_ft_s())
            .field("north_ft_s", &self.north_ft_s())
            .field("interpolation", &self.interpolation)
            .finish()
    }
}

impl WindTable {
    /// A table from knots: altitudes (ft) finite and strictly increasing, 2 to
    /// [`WIND_TABLE_CAPACITY`] of them, and finite east and north winds (ft/s) of the same length.
    pub fn new(altitude_ft: &[f64], east_ft_s: &[f64], north_ft_s: &[f64]) -> Result<Self, Error> {
        let n = altitude_ft.len();
        if east_ft_s.len() != n || north_ft_s.len() != n {
            return Err(Error::Invalid {
                what: "wind table: altitude, east and north columns differ in length",
            });
        }
        if n > WIND_TABLE_CAPACITY {
            return Err(Error::Capacity {
                what: "wind table knots",
                needed: n,
                capacity: WIND_TABLE_CAPACITY,
            });
        }
        let mut table = Self::empty();
        table.altitude_ft[..n].copy_from_slice(altitude_ft);
        table.east_ft_s[..n].copy_from_slice(east_ft_s);
        table.north_ft_s[..n].copy_from_slice(north_ft_s);
        table.len = n;
        table.validate()?;
        table.fit();
        Ok(table)
    }

    /// Parses a CSV with the header [`WIND_CSV_HEADER`] and one knot per line (no heap).
    ///
    /// Blank lines and lines starting with `#` are skipped, fields may carry surrounding spaces,
    /// and `\r\n` line ends are accepted. The knots must satisfy [`WindTable::new`]'s conditions.
    pub fn from_csv_str(csv: &str) -> Result<Self, Error> {
        let mut lines = csv
            .lines()
            .map(|l| l.trim_start_matches('\u{feff}').trim())
            .filter(|l| !l.is_empty() && !l.starts_with('#'));
        match lines.next() {
            Some(header) if header_matches(header) => {}
            Some(_) => {
                return Err(Error::Invalid {
                    what: "wind CSV: the header must be `altitude_ft,east_ft_s,north_ft_s`",
                })
            }
            None => {
                return Err(Error::Invalid {
                    what: "wind CSV: empty",
                })
            }
        }
        let mut table = Self::empty();
        let mut rows = 0;
        for line in lines {
            let mut fields = line.split(',');
            let mut next = || -> Result<f64, Error> {
                let field = fields.next().ok_or(Error::Invalid {
                    what: "wind CSV: a row has fewer than 3 fields",
                })?;
                field.trim().parse::<f64>().map_err(|_| Error::Invalid {
                    what: "wind CSV: a field is not a number",
                })
            };
            let knot = [next()?, next()?, next()?];
            if fields.next().is_some() {
                return Err(Error::Invalid {
                    what: "wind CSV: a row has more than 3 fields",
                });
            }
            // Rows beyond the capacity are still parsed, to report how many are needed.
            if rows < WIND_TABLE_CAPACITY {
                table.altitude_ft[rows] = knot[0];
                table.east_ft_s[rows] = knot[1];
                table.north_ft_s[rows] = knot[2];
            }
            rows += 1;
        }
        if rows > WIND_TABLE_CAPACITY {
            return Err(Error::Capacity {
                what: "wind table knots",
                needed: rows,
                capacity: WIND_TABLE_CAPACITY,
            });
        }
        table.len = rows;
        table.validate()?;
        Ok(table)
    }

    /// The shipped guidance profile ([`GUIDANCE_CSV`]).
    pub fn guidance() -> Result<Self, Error> {
        Self::from_csv_str(GUIDANCE_CSV)
    }

    /// The shipped truth profile ([`TRUTH_CSV`]).
    pub fn truth() -> Result<Self, Error> {
        Self::from_csv_str(TRUTH_CSV)
    }

    /// The same knots interpolated by `interpolation`.
    pub fn with_interpolation(mut self, interpolation: WindInterpolation) -> Self {
        self.interpolation = interpolation;
        self.fit();
        self
    }

    /// How the table interpolates.
    pub fn interpolation(&self) -> WindInterpolation {
        self.interpolation
    }

    /// Number of knots.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the table has no knots (never true for a constructed table).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Knot altitudes (ft).
    pub fn altitudes_ft(&self) -> &[f64] {
        &self.altitude_ft[..self.len]
    }

    /// East wind at the knots (ft/s).
    pub fn east_ft_s(&self) -> &[f64] {
        &self.east_ft_s[..self.len]
    }

    /// North wind at the knots (ft/s).
    pub fn north_ft_s(&self) -> &[f64] {
        &self.north_ft_s[..self.len]
    }

    /// The same profile with every knot's wind scaled by `scale` and turned by `turn_deg`
    /// (clockwise seen from above, as a heading: a wind blowing toward azimuth psi then blows
    /// toward psi + turn), in place. A campaign's `wind_scale` and `wind_direction_deg`.
    pub fn scale_and_turn(&mut self, scale: f64, turn_deg: f64) -> Result<(), Error> {
        Error::in_range("wind_scale", scale, 0.0, 100.0)?;
        Error::in_range("wind_direction_deg", turn_deg, -3600.0, 3600.0)?;
        let t = turn_deg * (core::f64::consts::PI / 180.0);
        let (s, c) = libm::sincos(t);
        for i in 0..self.len {
            let (e, n) = (self.east_ft_s[i], self.north_ft_s[i]);
            // North = |w| cos(psi), east = |w| sin(psi); psi -> psi + t.
            self.east_ft_s[i] = scale * (e * c + n * s);
            self.north_ft_s[i] = scale * (n * c - e * s);
        }
        self.fit();
        Ok(())
    }

    /// A table with no knots (not valid until filled).
    fn empty() -> Self {
        Self {
            altitude_ft: [0.0; WIND_TABLE_CAPACITY],
            east_ft_s: [0.0; WIND_TABLE_CAPACITY],
            north_ft_s: [0.0; WIND_TABLE_CAPACITY],
            east_d2: [0.0; WIND_TABLE_CAPACITY],
            north_d2: [0.0; WIND_TABLE_CAPACITY],
            len: 0,
            interpolation: WindInterpolation::Linear,
        }
    }

    /// The spline's second derivatives at the knots (natural ends: zero at the first and the
    /// last knot), or zeros when linear.
    fn fit(&mut self) {
        let n = self.len;
        self.east_d2 = [0.0; WIND_TABLE_CAPACITY];
        self.north_d2 = [0.0; WIND_TABLE_CAPACITY];
        if self.interpolation == WindInterpolation::Linear || n < 3 {
            return;
        }
        let x = &self.altitude_ft;
        // The tridiagonal system of the interior second derivatives M_1..M_{n-2}:
        // h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (s_i - s_{i-1}), s_i the
        // slope of segment i; solved by the Thomas algorithm (diagonally dominant: no pivoting).
        let mut c = [0.0; WIND_TABLE_CAPACITY];
        for (y, m) in [
            (&self.east_ft_s, &mut self.east_d2),
            (&self.north_ft_s, &mut self.north_d2),
        ] {
            for i in 1..n - 1 {
                let (h0, h1) = (x[i] - x[i - 1], x[i + 1] - x[i]);
                let rhs = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
                let diag = 2.0 * (h0 + h1) - h0 * c[i - 1];
                c[i] = h1 / diag;
                m[i] = (rhs - h0 * m[i - 1]) / diag;
            }
            for i in (1..n - 1).rev() {
                m[i] -= c[i] * m[i + 1];
            }
        }
    }

    /// Checks at least 2 knots, finite values and strictly increasing altitudes.
    fn validate(&self) -> Result<(), Error> {
        if self.len < 2 {
            return Err(Error::Invalid {
                what: "wind table: at least 2 knots are needed",
            });
        }
        for i in 0..self.len {
            Error::finite("wind table altitude_ft", self.altitude_ft[i])?;
            Error::finite("wind table east_ft_s", self.east_ft_s[i])?;
            Error::finite("wind table north_ft_s", self.north_ft_s[i])?;
            if i > 0 && self.altitude_ft[i] <= self.altitude_ft[i - 1] {
                return Err(Error::Invalid {
                    what: "wind table: altitudes must be strictly increasing",
                });
            }
        }
        Ok(())
    }
}

/// Whether a CSV header line is [`WIND_CSV_HEADER`], ignoring spaces around the fields.
fn header_matches(line: &str) -> bool {
    let mut got = line.split(',').map(str::trim);
    let mut want = WIND_CSV_HEADER.split(',');
    for _ in 0..4 {
        match (got.next(), want.next()) {
            (None, None) => return true,
            (Some(g), Some(w)) if g == w => {}
            _ => return false,
        }
    }
    false
}

impl Wind for WindTable {
    fn sample(&self, altitude_ft: f64) -> Result<WindSample, Error> {
        let h = Error::finite("altitude_ft", altitude_ft)?;
        let n = self.len;
        let alt = &self.altitude_ft[..n];
        let hold = |i: usize| WindSample {
            east_ft_s: self.east_ft_s[i],
            north_ft_s: self.north_ft_s[i],
            ..WindSample::default()
        };
        if h < alt[0] {
            return Ok(hold(0));
        }
        if h >= alt[n - 1] {
            return Ok(hold(n - 1));
        }
        // alt[i] <= h < alt[i + 1].
        let i = alt.partition_point(|&a| a <= h) - 1;
        let dh = alt[i + 1] - alt[i];
        let t = (h - alt[i]) / dh;
        let de = self.east_ft_s[i + 1] - self.east_ft_s[i];
        let dn = self.north_ft_s[i + 1] - self.north_ft_s[i];
        if self.interpolation == WindInterpolation::Linear {
            return Ok(WindSample {
                east_ft_s: self.east_ft_s[i] + t * de,
                north_ft_s: self.north_ft_s[i] + t * dn,
                east_dh: de / dh,
                north_dh: dn / dh,
                ..WindSample::default()
            });
        }
        // The cubic on [alt[i], alt[i+1]] with end values y and second derivatives M, in
        // a = 1 - t, b = t: y = a y_i + b y_i1 + ((a^3 - a) M_i + (b^3 - b) M_i1) dh^2 / 6.
        let (a, b) = (1.0 - t, t);
        let spline = |y0: f64, dy: f64, m0: f64, m1: f64| {
            (
                y0 + b * dy + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * dh * dh / 6.0,
                dy / dh + ((1.0 - 3.0 * a * a) * m0 + (3.0 * b * b - 1.0) * m1) * dh / 6.0,
                a * m0 + b * m1,
            )
        };
        let (e, e1, e2) = spline(self.east_ft_s[i], de, self.east_d2[i], self.east_d2[i + 1]);
        let (nv, n1, n2) = spline(
            self.north_ft_s[i],
            dn,
            self.north_d2[i],
            self.north_d2[i + 1],
        );
        Ok(WindSample {
            east_ft_s: e,
            north_ft_s: nv,
            east_dh: e1,
            north_dh: n1,
            east_dh2: e2,
            north_dh2: n2,
        })
    }
}

#[cfg(test)]
mod tests;
