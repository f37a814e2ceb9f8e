//! Weld: a physically based renderer built around vertex connection and merging.
//!
//! Layout: [`math`] (vectors, frames, RNG, sampling), [`geometry`] (shapes, BVH),
//! [`camera`] (with its reconstruction [`filter`]), [`bsdf`] (materials), [`texture`], [`light`], [`scene`] (built-in scenes),
//! [`accel`] (hash grid for merging), [`transport`] (integrators and MIS),
//! [`film`] (accumulation), [`image_io`] (file formats), [`fs`] (atomic writes of every
//! output file), [`input`] (bounded reads of input files), [`request`] (the render
//! request: options, validation, orchestration; the one entry point of a render),
//! [`render`] (its loop),
//! [`platform`] (what is about the machine: instruction sets, huge-page buffers,
//! prefetch hints).
//!
//! The `weld` command line (`src/bin/weld/`) is a client of this library like any other;
//! the library needs none of it.

// `!(x > 0.0)` is how this code rejects NaN together with the non-positive values (a NaN
// compares false, so `x <= 0.0` would let it through); clippy's suggestion would change
// that meaning.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod accel;
pub mod error;
pub mod fs;
pub mod geometry;
pub mod image_io;
pub mod input;
pub mod math;
pub mod platform;

pub use error::{Error, Result};
pub mod aov;
pub mod bsdf;
pub mod camera;
pub mod control;
pub mod film;
pub mod filter;
pub mod light;
pub mod medium;
pub mod render;
pub mod request;
pub mod scene;
pub mod state;
pub mod texture;
pub mod transport;
