//! What is about the machine rather than the algorithms: buffers on huge pages
//! ([`memory`]) and cache prefetch hints ([`prefetch`]).

pub mod memory;
pub mod prefetch;
