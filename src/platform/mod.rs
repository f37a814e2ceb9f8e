//! What is about the machine rather than the algorithms: the instruction set the hot code
//! runs with ([`isa`]), buffers on huge pages ([`memory`]) and cache prefetch hints
//! ([`prefetch`]).

pub mod isa;
pub mod memory;
pub mod prefetch;
