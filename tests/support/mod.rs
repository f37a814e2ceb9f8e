//! The shared harness of the integration tests, included by each test file with
//! `mod support;`: a runner of the `weld` binary ([`bin`]), temporary directories that
//! clean up after themselves ([`temp`]), the recording allocator of the bounded-memory
//! tests ([`alloc`]), the few functions through which tests call the library's render
//! entry points ([`render`]), the statistics of the noise tests ([`stats`]), and
//! Mitsuba `.vol` grids for the media tests ([`vol`]).
//!
//! Each test file is its own crate and uses only part of this module.

#![allow(dead_code, unused_imports)]

pub mod alloc;
pub mod bin;
pub mod media_scene;
pub mod render;
pub mod stats;
pub mod temp;
pub mod vol;

pub use bin::{ok, refused, run, run_command, weld_command, Run, WELD};
pub use media_scene::{media_scene, media_scene_path};
pub use render::{
    render, render_iteration, render_iteration_observed, render_observed, render_range,
};
pub use stats::*;
pub use temp::{entries, TempDir};
