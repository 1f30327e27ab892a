//! Two-point boundary-value solver (placeholder, being written).
