use super::*;
use crate::atmosphere::Us76;
use core::cell::Cell;

/// US76 with its calls counted.
struct Counted {
    inner: Us76,
    calls: Cell<usize>,
}

impl Atmosphere for Counted {
    fn sample(&self, altitude_ft: f64) -> Result<AtmosphereSample, Error> {
        self.calls.set(self.calls.get() + 1);
        self.inner.sample(altitude_ft)
    }
}

#[test]
fn a_repeated_altitude_is_sampled_once_and_returns_the_models_sample() {
    let model = Counted {
        inner: Us76::default(),
        calls: Cell::new(0),
    };
    let memo = LastSample::new(&model as &dyn Atmosphere);
    let a = memo.sample(100_000.0).unwrap();
    let b = memo.sample(100_000.0).unwrap();
    assert_eq!(model.calls.get(), 1);
    assert_eq!(a, b);
    assert_eq!(a, Us76::default().sample(100_000.0).unwrap());
    // The next altitude up (one ulp) is another key.
    let up = memo
        .sample(f64::from_bits(100_000.0f64.to_bits() + 1))
        .unwrap();
    assert_eq!(model.calls.get(), 2);
    assert_eq!(
        up,
        Us76::default()
            .sample(f64::from_bits(100_000.0f64.to_bits() + 1))
            .unwrap()
    );
    // An error is not kept: asked again, the model is asked again (and errs again).
    assert!(memo.sample(f64::NAN).is_err());
    assert!(memo.sample(f64::NAN).is_err());
    assert_eq!(model.calls.get(), 4);
    // The kept sample survives the errors.
    assert_eq!(
        memo.sample(f64::from_bits(100_000.0f64.to_bits() + 1))
            .unwrap(),
        up
    );
    assert_eq!(model.calls.get(), 4);
}
