//! A one-entry memo of a model sampled by altitude.
//!
//! At one grid midpoint the control search samples the atmosphere and the wind in plain numbers
//! and the residual's duals sample them again at the same altitude (the duals' values are the
//! same IEEE operations): the second call is a copy. The key is the altitude's bits, so a hit
//! returns exactly what the model would.

use core::cell::Cell;

use crate::atmosphere::{Atmosphere, AtmosphereSample};
use crate::wind::{Wind, WindSample};
use crate::Error;

/// `model` with its last successful sample kept.
pub struct LastSample<'a, M: ?Sized, S: Copy> {
    /// The model sampled.
    pub model: &'a M,
    last: Cell<Option<(u64, S)>>,
}

impl<'a, M: ?Sized, S: Copy> LastSample<'a, M, S> {
    /// An empty memo of `model`.
    pub fn new(model: &'a M) -> Self {
        Self {
            model,
            last: Cell::new(None),
        }
    }

    #[inline(always)]
    fn get(&self, h: f64, sample: impl FnOnce(&M, f64) -> Result<S, Error>) -> Result<S, Error> {
        let key = h.to_bits();
        if let Some((k, s)) = self.last.get() {
            if k == key {
                return Ok(s);
            }
        }
        let s = sample(self.model, h)?;
        self.last.set(Some((key, s)));
        Ok(s)
    }
}

impl<M: Atmosphere + ?Sized> Atmosphere for LastSample<'_, M, AtmosphereSample> {
    fn sample(&self, altitude_ft: f64) -> Result<AtmosphereSample, Error> {
        self.get(altitude_ft, |m, h| m.sample(h))
    }
}

impl<M: Wind + ?Sized> Wind for LastSample<'_, M, WindSample> {
    fn sample(&self, altitude_ft: f64) -> Result<WindSample, Error> {
        self.get(altitude_ft, |m, h| m.sample(h))
    }
}

#[cfg(test)]
mod tests;
