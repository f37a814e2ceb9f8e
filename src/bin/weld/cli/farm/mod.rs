//! Renders that survive interruption and are split across machines: iteration ranges
//! (`-i FIRST..END`, `--part K/N`, `--part auto`), checkpoints (`--checkpoint`,
//! `--checkpoint-every`, `--resume`), signal handling ([`signals`]) and `weld merge`
//! ([`merge`]). The state files are the library's ([`weld::state`]).

pub mod checkpoint;
pub mod merge;
pub mod signals;

pub use super::options::{default_state_path, parse_range, Plan, DEFAULT_CHECKPOINT_EVERY};
