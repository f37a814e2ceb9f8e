//! Weld: a physically based renderer built around vertex connection and merging.
//!
//! Layout: [`math`] (vectors, frames, RNG, sampling), [`geometry`] (shapes, BVH),
//! [`camera`], [`bsdf`] (materials), [`texture`], [`light`], [`scene`] (built-in scenes),
//! [`accel`] (hash grid for merging), [`transport`] (integrators and MIS),
//! [`film`] (accumulation), [`image_io`] (file formats), [`render`] (the loop),
//! [`cli`] (the command line), [`platform`] (what is about the machine: huge-page
//! buffers, prefetch hints; [`memory`] is [`platform::memory`]).

pub mod accel;
pub mod error;
pub mod geometry;
pub mod image_io;
pub mod math;
pub mod platform;
/// The huge-page buffers, by their earlier path.
pub use platform::memory;

pub use error::{Error, Result};
pub mod bench;
pub mod bsdf;
pub mod camera;
pub mod cli;
pub mod film;
pub mod light;
pub mod ray_bench;
pub mod render;
pub mod report;
pub mod scene;
pub mod texture;
pub mod transport;
