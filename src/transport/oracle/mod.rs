//! The brute-force MIS oracle (tests only).
//!
//! For full paths produced by the real walks (recorded through the [`Observer`] sink),
//! the oracle computes the pdf of *every* technique that could have produced the path
//! explicitly, Veach style [tech. rep. (10), (12)], from the recorded vertices:
//! `p_VC,j = prod_{i<j} pl[i] * prod_{i>=j} pc[i]` and
//! `p_VM,j = prod_{i<=j-1} pl[i] * prod_{i>=j-1} pc[i] * pi r^2`, where `pl[i]` (`pc[i]`)
//! is the area density with which a light (camera) walk generates vertex x_i. The light
//! emission pdfs, lobe selection and Russian roulette are re-derived here from the spec,
//! independently of the renderer; only the non-delta BSDF pdfs (checked separately by
//! chi-square tests) are shared.
//!
//! It checks, for the VC-only (bpt), VM-only (bpm) and full (vcm) technique sets:
//! (a) the recursive weight the renderer used equals the explicit one, and
//! (b) re-running the renderer's recursive weight functions for every technique of the
//!     path gives the explicit weights, which sum to one.
//!
//! A merged path's two merged vertices are one vertex of the explicit path, with the
//! light walk arriving at the light vertex and the camera walk at the camera vertex, and
//! the camera vertex's BSDF scattering between the two [tech. rep. 4.3, Figure 3].
//!
//! Files by what they hold: [`record`] copies the walks' contributions and rebuilds the
//! explicit path from them, [`pdfs`] re-derives the vertex densities from the spec,
//! [`weights`] computes each technique's explicit and recursive weight, [`check`] runs a
//! scene and compares them, [`cases`] holds the scenes and the tests, [`analytic`] those
//! with sphere and disk lights, [`exact`] Mitsuba's exact models, [`mask`] the one with
//! opacity masks, [`anisotropic`] the one with anisotropic microfacet lobes, [`blend`]
//! the one with a textured blend weight, [`thin_lens`] those seen through a thin lens,
//! [`envmap`] the environment map's pdf and its tests, [`textured`] the textured
//! emitters' pdfs and theirs. The types they share are here.

mod analytic;
mod anisotropic;
mod blend;
mod cases;
mod check;
mod envmap;
mod exact;
mod many_lights;
mod mask;
mod media;
mod mix;
mod pdfs;
mod record;
mod textured;
mod thin_lens;
mod weights;

use std::sync::Mutex;

use crate::math::Vec3;
use crate::scene::Scene;
use crate::transport::mis::MisFactors;
use crate::transport::observer::{PathVertex, Technique, VertexKind};
use crate::transport::vcm::Iteration;

/// An owned copy of a contribution with its path.
#[derive(Clone, Debug)]
struct Record {
    technique: Technique,
    s: u32,
    t: u32,
    weight: f32,
    light_path: Vec<PathVertex>,
    camera_path: Vec<PathVertex>,
}

/// Keeps the first `cap` records per (technique, path length).
struct Recorder {
    cap: usize,
    records: Mutex<Vec<Record>>,
    counts: Mutex<std::collections::HashMap<(Technique, u32), usize>>,
}

/// A vertex of the explicit full path.
#[derive(Clone, Copy, Debug)]
struct Ov {
    kind: VertexKind,
    position: Vec3,
    /// Normal seen by the walk arriving from the light side (lower index) and from the
    /// camera side; they differ only at a merged vertex.
    n_l: Vec3,
    n_c: Vec3,
    /// Scattering here is through a delta lobe.
    delta: bool,
    /// Material (and normal) whose BSDF scatters here.
    material: Option<u32>,
    n_scatter: Vec3,
}

/// Geometry of the segment from x_i to x_{i+1}: unit direction from x_i to x_{i+1} and
/// distance (infinite at lights at infinity).
#[derive(Clone, Copy, Debug)]
struct Seg {
    dir: Vec3,
    dist: f32,
}

/// A full path x_0 (light) .. x_k (camera).
struct FullPath {
    v: Vec<Ov>,
    seg: Vec<Seg>,
}

/// Explicit oracle for one iteration's constants.
struct Oracle<'a> {
    scene: &'a Scene,
    it: &'a Iteration<'a>,
    /// The merging radius every technique of the current path uses, and its constants.
    radius: f32,
    f: MisFactors,
    /// Factor on the lens pdf of light tracing's connections to a thin-lens camera: 1,
    /// but in the test that shows the check fails with a wrong one ([`thin_lens`]).
    lens_connect_factor: f64,
    /// Whether the current path's camera sub-path merges (the adaptive mix's mask).
    path_merges: bool,
}

/// What the checks saw, for coverage assertions.
#[derive(Default, Debug)]
struct Coverage {
    checked: usize,
    /// Merges checked, and merges skipped because they join two materials or two faces
    /// (no single explicit path): [`Coverage::assert_merges_covered`].
    checked_merges: usize,
    skipped_merges: usize,
    max_length: usize,
    through_specular: usize,
    techniques: std::collections::HashSet<(Technique, usize)>,
    /// Checked paths starting on a spot light and on an environment map.
    spot_paths: usize,
    envmap_paths: usize,
    /// Checked paths that scatter non-specularly at a rough conductor, rough plastic and
    /// rough dielectric vertex, and paths refracted through a rough dielectric.
    microfacet_paths: [usize; 3],
    rough_refractions: usize,
    /// Techniques of checked paths starting on a sphere light (`true`) or a disk light.
    analytic: std::collections::HashSet<(Technique, bool)>,
    /// Checked paths with a medium vertex.
    medium_paths: usize,
    /// Techniques of checked paths whose replay overflowed f32, with an explicit weight
    /// below [`check::NEGLIGIBLE_WEIGHT`].
    negligible_replays: usize,
}

impl Coverage {
    /// Adds another scene's or setting's counts.
    fn add_merges(&mut self, other: &Coverage) {
        self.checked_merges += other.checked_merges;
        self.skipped_merges += other.skipped_merges;
    }

    /// Most merges must be checked: a merge joining two materials or two faces has no
    /// single explicit path and is skipped, and how many are depends on the radius and
    /// on the sampled paths (it moves by a few per cent between instruction sets), so the
    /// bound is a fraction of the merges made, twice the largest seen (10 %): a fifth may
    /// be skipped, and at least 20 must be checked where the set merges.
    fn assert_merges_covered(&self, what: &str) {
        let made = self.checked_merges + self.skipped_merges;
        assert!(
            self.skipped_merges * 5 <= made,
            "{what}: {} of {made} merges skipped",
            self.skipped_merges
        );
        assert!(
            made == 0 || self.checked_merges >= 20,
            "{what}: only {} merges checked",
            self.checked_merges
        );
    }
}
