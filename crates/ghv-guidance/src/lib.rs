//! Closed-loop ascent guidance for ghv (dissertation Sec. 4.1.5 and 7.2): the re-planning cycle,
//! the dynamic-pressure throttle law and the closed-loop simulation. (Being built: see the issues.)
#![deny(missing_docs)]

pub use ghv_core;
