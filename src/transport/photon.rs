//! The compact light vertex of the memory-efficient VCM variant, by its earlier path; it
//! lives with that variant, in [`super::vcm`].

pub use super::vcm::{CompactVertex, MAX_COMPACT_LENGTH};
