//! What is about the machine rather than the algorithm.

pub mod isa;
