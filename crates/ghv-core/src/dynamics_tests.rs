//! Tests of the equations of motion and the RK4 propagator (being written).
