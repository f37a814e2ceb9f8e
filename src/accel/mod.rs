//! Acceleration structures for range search over light vertices.

pub mod hash_grid;
