//! The command line's side of renders that survive interruption and are split across
//! machines: signal handling ([`signals`]) and `weld merge` ([`merge`]). Ranges, parts,
//! checkpoints and resumes are the library's ([`weld::request::plan`],
//! [`weld::request::checkpoint`], [`weld::state`]).

pub mod merge;
pub mod signals;
