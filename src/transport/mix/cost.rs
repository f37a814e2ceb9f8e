//! The adaptive mix's cost model: an iteration's cost as a weighted count of what it did,
//! in units of one closest-hit ray. Counts, not clock readings, so that the decision is
//! the same on every machine and at every load; the weights were measured on this code
//! (`weld bench` event counts against wall time on the built-in and test scenes,
//! docs/performance.md, "The adaptive mix's cost model").

/// What an iteration did (the walks' [`crate::transport::observer::Event`]s).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    pub closest_rays: u64,
    pub shadow_rays: u64,
    pub light_paths: u64,
    pub camera_paths: u64,
    pub stored_vertices: u64,
    pub merge_queries: u64,
    pub merge_candidates: u64,
}

/// A closest-hit ray with its shading and sampling.
pub const CLOSEST_RAY: f64 = 1.0;
/// A shadow ray with the light sample and BSDF evaluation that precede it.
pub const SHADOW_RAY: f64 = 0.7;
/// Starting a sub-path (camera or light sample, the first ray's setup).
pub const PATH: f64 = 0.3;
/// Storing a light vertex for connections.
pub const STORED_VERTEX: f64 = 0.15;
/// Entering a stored light vertex into the range search (its build).
pub const GRID_ENTRY: f64 = 0.25;
/// One camera vertex's range query, and each candidate it examines.
pub const MERGE_QUERY: f64 = 0.4;
pub const MERGE_CANDIDATE: f64 = 0.05;

impl Counts {
    /// The cost of everything but merging (the range search's build and queries).
    pub fn without_merging(&self) -> f64 {
        self.closest_rays as f64 * CLOSEST_RAY
            + self.shadow_rays as f64 * SHADOW_RAY
            + (self.light_paths + self.camera_paths) as f64 * PATH
            + self.stored_vertices as f64 * STORED_VERTEX
    }

    /// The range search's build over the stored vertices.
    pub fn grid(&self) -> f64 {
        self.stored_vertices as f64 * GRID_ENTRY
    }
}

/// The cost of `queries` range queries examining `candidates` candidates in all.
pub fn merges(queries: u64, candidates: u64) -> f64 {
    queries as f64 * MERGE_QUERY + candidates as f64 * MERGE_CANDIDATE
}
