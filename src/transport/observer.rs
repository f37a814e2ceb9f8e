//! An optional sink beside the hot path: it receives every contribution the VCM-family
//! walks add to the image, with its technique and MIS weight, and (for tests) the full
//! path that produced it.
//!
//! The walks are generic over [`Observer`]; [`NoObserver`] compiles to nothing.

use crate::math::{Rgb, Vec3};

/// The path sampling techniques.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Technique {
    /// s = 0: the camera sub-path hit an emitter (or escaped to the environment).
    EmitterHit,
    /// s = 1: next event estimation.
    NextEvent,
    /// t = 1: a light vertex connected to the camera.
    LightToCamera,
    /// s > 1, t > 1: vertex connection.
    Connection,
    /// Vertex merging.
    Merge,
}

impl Technique {
    pub const ALL: [Technique; 5] = [
        Technique::EmitterHit,
        Technique::NextEvent,
        Technique::LightToCamera,
        Technique::Connection,
        Technique::Merge,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Technique::EmitterHit => "emitter-hit",
            Technique::NextEvent => "next-event",
            Technique::LightToCamera => "light-to-camera",
            Technique::Connection => "connection",
            Technique::Merge => "merge",
        }
    }

    /// Vertex merging or vertex connection (the report's v).
    pub fn is_merge(self) -> bool {
        self == Technique::Merge
    }
}

/// What a recorded path vertex is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum VertexKind {
    /// The camera: its position (perspective) or a point on its image plane
    /// (orthographic).
    Camera,
    /// A point on light `light` (area, point), or for lights at infinity the direction
    /// `dir` in which their light travels (background, directional).
    Light { light: u32 },
    /// A scattering surface with material `material`.
    Surface { material: u32 },
    /// A scattering point of medium `medium`.
    Medium { medium: u32 },
}

/// One vertex of a recorded path.
#[derive(Clone, Copy, Debug)]
pub struct PathVertex {
    pub kind: VertexKind,
    pub position: Vec3,
    /// Geometric normal (zero for the camera, point and infinite lights).
    pub normal: Vec3,
    /// For lights at infinity: the direction light travels (into the scene).
    pub dir: Vec3,
    /// The walk that generated the next vertex from this one scattered through a delta lobe.
    pub delta: bool,
    /// Direction of travel and length of the segment along which this vertex's own walk
    /// reached it (zero for sub-path start vertices): the exact values the walk used.
    pub in_dir: Vec3,
    pub in_dist: f32,
}

/// One contribution to the image.
#[derive(Clone, Copy, Debug)]
pub struct Contribution<'a> {
    pub technique: Technique,
    /// Number of light sub-path vertices (y_0 .. y_{s-1}).
    pub s: u32,
    /// Number of camera sub-path vertices (z_0 .. z_{t-1}).
    pub t: u32,
    /// Pixel (row-major, row 0 at the top) that receives it.
    pub pixel: u32,
    /// The MIS weight (1 for unweighted techniques).
    pub weight: f32,
    /// The weighted contribution as added to the pixel (before the mean over iterations).
    pub value: Rgb,
    /// y_0 .. y_{s-1}, light first (empty unless [`Observer::RECORD_PATHS`]).
    pub light_path: &'a [PathVertex],
    /// z_0 .. z_{t-1}, camera first (empty unless [`Observer::RECORD_PATHS`]).
    pub camera_path: &'a [PathVertex],
}

/// Events the walks count for `weld bench`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event {
    /// A closest-hit ray was traced.
    ClosestRay,
    /// A shadow (any-hit) ray was traced.
    ShadowRay,
    /// A light sub-path was traced.
    LightPath,
    /// A camera sub-path was traced.
    CameraPath,
    /// A light vertex was stored.
    StoredVertex,
    /// A range query of a camera vertex of the sub-path of `pixel` examined `examined`
    /// merge candidates (the adaptive mix attributes merging's cost by the pixel)...
    MergeCandidates { pixel: u32, examined: u32 },
    /// ...and merged with this many.
    MergeAccepted(u32),
}

/// Receives contributions. Called from many threads.
pub trait Observer: Sync {
    /// Whether the walks record their vertices for [`Contribution::light_path`] and
    /// [`Contribution::camera_path`] (slow; for tests).
    const RECORD_PATHS: bool = false;
    /// Whether the walks report [`Event`]s.
    const COUNT_EVENTS: bool = false;

    fn contribution(&self, c: &Contribution);

    /// Called for each event when [`Observer::COUNT_EVENTS`] is set.
    #[inline(always)]
    fn event(&self, _e: Event) {}
}

/// The observer that ignores everything.
pub struct NoObserver;

impl Observer for NoObserver {
    #[inline(always)]
    fn contribution(&self, _: &Contribution) {}
}
