//! Atmosphere models (placeholder, being written).
