//! Wind models (placeholder, being written).
