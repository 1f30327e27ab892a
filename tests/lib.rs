//! Integration tests of ghv, one binary (modules below).
//!
//! Modules live in subdirectories (`name/mod.rs`): a top-level `tests/*.rs` file would also be
//! built by Cargo as a test binary of its own.

#[macro_use]
extern crate ghv_testkit;

mod common;

mod ascent;
mod campaign;
mod correction;
mod docs;
mod envelope;
mod faults;
mod feasibility;
mod grid;
mod guidance;
mod sensitivity;
