//! Ascent planning and closed-loop guidance for ghv (dissertation Sec. 4.1.5 and 7.2): scenario
//! files, the planner front end with interface-unit histories, and (being built) the
//! re-planning cycle, the dynamic-pressure throttle law and the closed-loop simulation.
#![deny(missing_docs)]

pub mod guidance;
pub mod plan;
pub mod scenario;
pub mod sim;
pub mod throttle;

pub use ghv_core;
pub use plan::{PlanError, Planner, Solution};
pub use scenario::{Scenario, ScenarioError};

/// Largest grid (intervals M) a scenario may ask for.
pub const MAX_INTERVALS: usize = 400;
