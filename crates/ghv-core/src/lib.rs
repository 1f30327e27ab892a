//! # ghv-core
//!
//! Models and the solver of ghv, the fuel-optimal ascent guidance of a hypersonic air-breathing
//! vehicle (Murillo 2010, "A fast ascent trajectory optimization method for hypersonic
//! air-breathing vehicles"; equation numbers in the docs refer to it).
//!
//! The crate is `no_std` without `alloc` when built with `--no-default-features`; every
//! transcendental goes through `libm`, so the `std` and `no_std` builds give bit-identical numbers.
//! Nothing on the solve path allocates: the caller owns the workspaces.
//!
//! Unit tests: every module that has them declares `#[cfg(test)] mod tests;` and keeps them in
//! `tests.rs` in the module's own folder (`atmosphere/tests.rs` for `atmosphere.rs`,
//! `bvp/tests.rs` for `bvp/mod.rs`); a folder module's tests cover its files.
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]
// Index loops mirror the equations; `!(x > 0.0)` is deliberate: it is also true for NaN.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

pub mod ad;
pub mod atmosphere;
pub mod bvp;
pub mod cpu;
pub mod dynamics;
pub mod error;
pub mod frames;
pub mod memo;
pub mod ocp;
pub mod units;
pub mod vehicle;
pub mod wind;

pub use error::Error;
