//! Ascent planning and closed-loop guidance for ghv (dissertation Sec. 4.1.5 and 7.2).
//!
//! The onboard part builds without std (`--no-default-features`, e.g. for
//! `thumbv7em-none-eabihf`) and allocates nothing after construction: the settings
//! ([`config`]), the models ([`models`]), fixed-capacity plans ([`flight_plan`]), the guidance
//! step ([`guidance`]: re-plan cycle and command), the q-bar throttle law ([`throttle`]) and the
//! truth simulation's step ([`truth`]). With `std` (default): scenario files ([`scenario`]), the
//! planner front end with interface-unit histories ([`plan`]) and the whole-run simulation with
//! telemetry and wall-clock timing ([`sim`]), Monte Carlo campaigns of it ([`campaign`]), and the CSV output of their histories ([`csv`]).
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]
#![allow(clippy::neg_cmp_op_on_partial_ord)]

#[cfg(feature = "std")]
pub mod atlas;
#[cfg(feature = "std")]
pub mod campaign;
pub mod config;
#[cfg(feature = "std")]
pub mod control_law;
#[cfg(feature = "std")]
pub mod csv;
pub mod flight_plan;
pub mod guidance;
pub mod models;
pub mod throttle;
pub mod truth;

#[cfg(feature = "std")]
pub mod plan;
#[cfg(feature = "std")]
pub mod reversal;
#[cfg(feature = "std")]
pub mod scenario;
#[cfg(feature = "std")]
pub mod sim;

pub use config::{GuidanceConfig, TailMode, TruthConfig, CAP, MAX_INTERVALS};
pub use ghv_core;
pub use guidance::{Command, CycleInfo, CycleOutcome, Guidance, NavFault, NavState};
#[cfg(feature = "std")]
pub use plan::{PlanError, Planner, Solution};
#[cfg(feature = "std")]
pub use scenario::{Scenario, ScenarioError};
