//! The error type of ghv-core: `Copy`, `no_std`, only static strings and numbers.

use core::fmt;

/// Bad input or a model evaluated outside its envelope. (A solve that ran but did not converge is
/// not an error: it returns a report whose status says so.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Error {
    /// A value that must be finite was NaN or infinite.
    NonFinite {
        /// Which quantity.
        what: &'static str,
    },
    /// A value lies outside the range the model or setting accepts.
    OutOfRange {
        /// Which quantity.
        what: &'static str,
        /// The value given.
        value: f64,
        /// Smallest accepted value.
        min: f64,
        /// Largest accepted value.
        max: f64,
    },
    /// An input is inconsistent or meaningless (explained by the message).
    Invalid {
        /// What is wrong.
        what: &'static str,
    },
    /// A fixed-capacity buffer is too small for the request.
    Capacity {
        /// Which buffer.
        what: &'static str,
        /// Size needed.
        needed: usize,
        /// Capacity available.
        capacity: usize,
    },
}

impl Error {
    /// `Ok(x)` if `x` is finite, otherwise [`Error::NonFinite`] naming `what`.
    pub fn finite(what: &'static str, x: f64) -> Result<f64, Error> {
        if x.is_finite() {
            Ok(x)
        } else {
            Err(Error::NonFinite { what })
        }
    }

    /// `Ok(x)` if `x` is finite and in `[min, max]`, otherwise the matching error.
    pub fn in_range(what: &'static str, x: f64, min: f64, max: f64) -> Result<f64, Error> {
        let x = Error::finite(what, x)?;
        if x < min || x > max {
            Err(Error::OutOfRange {
                what,
                value: x,
                min,
                max,
            })
        } else {
            Ok(x)
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::NonFinite { what } => write!(f, "{what} is not a finite number"),
            Error::OutOfRange {
                what,
                value,
                min,
                max,
            } => write!(f, "{what} = {value} is outside [{min}, {max}]"),
            Error::Invalid { what } => write!(f, "{what}"),
            Error::Capacity {
                what,
                needed,
                capacity,
            } => write!(f, "{what}: {needed} needed, capacity {capacity}"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for Error {}
