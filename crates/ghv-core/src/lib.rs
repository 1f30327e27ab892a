//! # ghv-core
//!
//! Models and the solver of ghv, the fuel-optimal ascent guidance of a hypersonic air-breathing
//! vehicle (Murillo 2010, "A fast ascent trajectory optimization method for hypersonic
//! air-breathing vehicles"; equation numbers in the docs refer to it).
//!
//! The crate is `no_std` without `alloc` when built with `--no-default-features`; every
//! transcendental goes through `libm`, so the `std` and `no_std` builds give bit-identical numbers.
//! Nothing on the solve path allocates: the caller owns the workspaces.
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]

pub mod ad;
pub mod atmosphere;
pub mod bvp;
pub mod error;
pub mod frames;
pub mod units;
pub mod vehicle;
pub mod wind;

pub use error::Error;
