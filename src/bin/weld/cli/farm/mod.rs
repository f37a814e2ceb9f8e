//! Renders that survive interruption and are split across machines: iteration ranges
//! (`-i FIRST..END`, `--part K/N`, `--part auto`), checkpoints (`--checkpoint`,
//! `--checkpoint-every`, `--resume`), signal handling ([`signals`]) and `weld merge`
//! ([`merge`]). The state files are the library's ([`weld::state`]); the options' own
//! validation (`Plan`, `resolve_plan`) is in [`super::options`].

pub mod checkpoint;
pub mod merge;
pub mod signals;
