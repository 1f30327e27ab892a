//! Vehicle models (placeholder, being written).
