//! Python bindings of ghv (skeleton: the pyo3 module arrives with the Python issue).

pub use ghv_core;
