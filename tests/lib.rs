//! Integration tests of ghv, one binary (modules below).
