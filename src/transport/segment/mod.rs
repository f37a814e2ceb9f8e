//! Segments through media and invisible boundaries, for scenes with media.
//!
//! A walk's segment from one vertex to the next may cross any number of `null`
//! boundaries (surfaces that only separate media, never path vertices) and runs through
//! one medium (or vacuum) between each two. [`trace`] samples where it ends (a medium
//! vertex, a surface, or nowhere); [`transmit`] evaluates a connection between two known
//! points (blocked, or its transmittance). Both record the runs' lengths and MIS
//! extinctions in [`SegmentPdfs`], from which the distance pdfs of either direction
//! follow (`transport::mis`, "Media").

#[cfg(test)]
mod restarting;

use crate::geometry::crossings::Crossings;
use crate::geometry::{offset_scale, Ray};
use crate::math::rng::Rng;
use crate::math::{Rgb, Vec3};
use crate::medium::{DistancePdf, MediumPoint};
use crate::scene::{Intersection, Scene};

pub use crate::medium::MAX_CROSSINGS;

/// The runs of a segment between boundaries, as the MIS weights need them: the first and
/// the last (extinction, length), and the product of the pass probabilities of those
/// between.
#[derive(Clone, Copy, Debug)]
pub struct SegmentPdfs {
    first: (Rgb, f32),
    last: (Rgb, f32),
    inner: f32,
    runs: u32,
}

impl Default for SegmentPdfs {
    fn default() -> SegmentPdfs {
        SegmentPdfs {
            first: (Rgb::ZERO, 0.0),
            last: (Rgb::ZERO, 0.0),
            inner: 1.0,
            runs: 0,
        }
    }
}

impl SegmentPdfs {
    /// Appends a run of length `t` in a medium of MIS extinction `sigma` (zero: vacuum).
    #[inline]
    pub fn push(&mut self, sigma: Rgb, t: f32) {
        if self.runs >= 2 {
            self.inner *= DistancePdf::pass(self.last.0, self.last.1);
        }
        if self.runs == 0 {
            self.first = (sigma, t);
        }
        self.last = (sigma, t);
        self.runs += 1;
    }

    fn end(run: (Rgb, f32), stops: bool) -> f32 {
        if stops {
            DistancePdf::stop(run.0, run.1)
        } else {
            DistancePdf::pass(run.0, run.1)
        }
    }

    /// The distance pdf of a walk from the segment's start reaching its end: passing
    /// every run, and stopping in the last if the end is a medium vertex.
    pub fn forward(&self, end_in_medium: bool) -> f32 {
        match self.runs {
            0 => 1.0,
            1 => Self::end(self.first, end_in_medium),
            _ => {
                DistancePdf::pass(self.first.0, self.first.1)
                    * self.inner
                    * Self::end(self.last, end_in_medium)
            }
        }
    }

    /// The same for a walk from the end back to the start.
    pub fn reverse(&self, start_in_medium: bool) -> f32 {
        match self.runs {
            0 => 1.0,
            1 => Self::end(self.first, start_in_medium),
            _ => {
                Self::end(self.first, start_in_medium)
                    * self.inner
                    * DistancePdf::pass(self.last.0, self.last.1)
            }
        }
    }
}

/// Where a traced segment ends.
#[derive(Clone, Copy, Debug)]
pub enum Arrival {
    Surface(Intersection),
    Medium {
        position: Vec3,
        point: MediumPoint,
    },
    /// Nothing ahead (or too many boundaries: then `weight` is zero).
    Escaped,
}

/// A sampled segment.
#[derive(Clone, Copy, Debug)]
pub struct Traced {
    pub arrival: Arrival,
    /// Distance from the segment's start (infinite when escaped).
    pub dist: f32,
    /// The throughput factor of the media on the way (Flight weights).
    pub weight: Rgb,
    pub pdfs: SegmentPdfs,
    /// The medium at the end (the one the last run is in).
    pub medium: Option<u32>,
}

/// Samples a walk's segment from `ray` (its origin already off the surface of the
/// vertex at `from`), in `medium`: free flights in each medium, crossing boundaries.
/// The runs' lengths (and the distance) are measured between the points on the
/// boundaries, not from the offset origins, so that both directions of a segment give
/// its pdfs the same lengths. The boundaries come from one traversal per
/// [`crate::geometry::crossings::CROSSINGS_BATCH`] of them
/// (`restarting::trace_restarting`, in the tests, is the same with a query per boundary).
pub fn trace(
    scene: &Scene,
    ray: Ray,
    from: Vec3,
    mut medium: Option<u32>,
    rng: &mut Rng,
) -> Traced {
    let mut pdfs = SegmentPdfs::default();
    let mut weight = Rgb::ONE;
    let mut last = from;
    let mut crossed = 0u32;
    let mut crossings = Crossings::default();
    // Where the run in `medium` starts along `ray`.
    let mut t0 = 0.0f32;
    loop {
        let stop = scene.intersect_crossing(&ray, f32::INFINITY, &mut crossings);
        let stop_t = stop.map_or(f32::INFINITY, |h| h.t);
        let complete = crossings.complete(stop_t);
        // The boundaries, then the stopping surface (or nothing) when the list is whole.
        let events = crossings
            .hits()
            .iter()
            .map(Some)
            .chain(complete.then_some(None));
        for event in events {
            let (t1, hit) = match event {
                Some(&b) => (b.t, Some(scene.crossing_point(&ray, b))),
                None => (stop_t, stop),
            };
            match medium {
                Some(m) => {
                    let med = &scene.media.media[m as usize];
                    let flight = med.sample_flight(ray.at(t0), ray.dir, t1 - t0, rng);
                    weight *= flight.weight;
                    if let Some(point) = flight.scatter {
                        let position = ray.at(t0 + flight.t);
                        pdfs.push(med.mis_sigma(), (position - last).length());
                        return Traced {
                            arrival: Arrival::Medium { position, point },
                            dist: (position - from).length(),
                            weight,
                            pdfs,
                            medium,
                        };
                    }
                    let run = hit.map_or(f32::INFINITY, |h| (h.point.position - last).length());
                    pdfs.push(med.mis_sigma(), run);
                }
                None => pdfs.push(
                    Rgb::ZERO,
                    hit.map_or(f32::INFINITY, |h| (h.point.position - last).length()),
                ),
            }
            let Some(h) = hit else {
                return Traced {
                    arrival: Arrival::Escaped,
                    dist: f32::INFINITY,
                    weight,
                    pdfs,
                    medium,
                };
            };
            if event.is_none() {
                return Traced {
                    arrival: Arrival::Surface(h),
                    dist: (h.point.position - from).length(),
                    weight,
                    pdfs,
                    medium,
                };
            }
            crossed += 1;
            if crossed > MAX_CROSSINGS {
                return Traced {
                    arrival: Arrival::Escaped,
                    dist: f32::INFINITY,
                    weight: Rgb::ZERO,
                    pdfs,
                    medium,
                };
            }
            medium = scene
                .transition(h.material)
                .and_then(|tr| tr.towards(ray.dir, h.point.normal));
            last = h.point.position;
            t0 = t1;
        }
        // More boundaries than one query holds: the same ray, after the last one crossed.
        crossings.next_batch();
    }
}

/// A connection from `p` (geometric normal `n`, zero at a medium point) along unit `dir`
/// over `distance` (infinite towards lights at infinity), starting in `medium`: `None`
/// when a surface other than a boundary blocks it, otherwise its transmittance (an
/// unbiased estimate in tracked media) and its runs. The boundaries come from one
/// traversal (`restarting::transmit_restarting`, in the tests, is the same with a query per
/// boundary).
pub fn transmit(
    scene: &Scene,
    p: Vec3,
    n: Vec3,
    dir: Vec3,
    distance: f32,
    mut medium: Option<u32>,
    rng: &mut Rng,
) -> Option<(Rgb, SegmentPdfs)> {
    let mut pdfs = SegmentPdfs::default();
    let mut tr = Rgb::ONE;
    let far = p + dir * distance;
    let origin = crate::geometry::offset_origin(p, n, dir);
    // Runs are measured between the points on the boundaries (see `trace`).
    let mut last = p;
    let mut crossed = 0u32;
    let mut crossings = Crossings::default();
    // As `Scene::occluded`: the ray aimed at the far end from the offset origin, stopping
    // short of the surface the far end lies on.
    let (ray, reach, end) = if distance.is_finite() {
        let to_far = far - origin;
        let d = to_far.length();
        if !(d > 0.0) {
            return Some((tr, pdfs));
        }
        let ray = Ray::new(origin, to_far * (1.0 / d));
        (ray, d * (1.0 - 1e-4) - offset_scale(far), d)
    } else {
        (Ray::new(origin, dir), f32::INFINITY, f32::INFINITY)
    };
    // Where the run in `medium` starts along `ray`.
    let mut t0 = 0.0f32;
    loop {
        if scene
            .intersect_crossing(&ray, reach, &mut crossings)
            .is_some()
        {
            return None;
        }
        let complete = crossings.complete(reach);
        for &b in crossings.hits() {
            let h = scene.crossing_point(&ray, b);
            let length = (h.point.position - last).length();
            match medium {
                Some(m) => {
                    let med = &scene.media.media[m as usize];
                    tr *= med.transmittance(ray.at(t0), ray.dir, b.t - t0, rng);
                    pdfs.push(med.mis_sigma(), length);
                }
                None => pdfs.push(Rgb::ZERO, length),
            }
            crossed += 1;
            if crossed > MAX_CROSSINGS {
                return None;
            }
            medium = scene
                .transition(h.material)
                .and_then(|t| t.towards(ray.dir, h.point.normal));
            last = h.point.position;
            t0 = b.t;
        }
        if !complete {
            // More boundaries than one query holds: the same ray, after the last one.
            crossings.next_batch();
            continue;
        }
        let length = if distance.is_finite() {
            (far - last).length()
        } else {
            f32::INFINITY
        };
        match medium {
            Some(m) => {
                let med = &scene.media.media[m as usize];
                tr *= med.transmittance(ray.at(t0), ray.dir, end - t0, rng);
                pdfs.push(med.mis_sigma(), length);
            }
            None => pdfs.push(Rgb::ZERO, length),
        }
        return Some((tr, pdfs));
    }
}

/// The medium around point `p` (on a surface of normal `n`, or zero), found along `dir`:
/// the side of the first boundary or other medium transition the ray meets that faces
/// `p`; the scene's ambient medium when it meets none (`SceneMedia::ambient`: the
/// camera's, where the camera too is outside every transition). Where a light sub-path
/// starts, as the camera walk reaching the light would find it.
pub fn medium_at(scene: &Scene, p: Vec3, n: Vec3, dir: Vec3) -> Option<u32> {
    scene
        .enclosing_transition(p, n, dir)
        .unwrap_or(scene.media.ambient)
}

/// The medium a light sub-path leaving light `light` at `p` along `dir` starts in: the
/// side its emitting shape faces `dir` on, where that shape separates media; otherwise
/// [`medium_at`] (`n`: the light's emitting normal, zero for lights without a surface).
pub fn light_start_medium(scene: &Scene, light: u32, p: Vec3, n: Vec3, dir: Vec3) -> Option<u32> {
    if let Some(t) = scene.media.lights.get(light as usize).copied().flatten() {
        let geometric = match scene.lights[light as usize] {
            crate::light::Light::Sphere { center, .. } => (p - center).normalize(),
            _ => n,
        };
        return t.towards(dir, geometric);
    }
    medium_at(scene, p, n, dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_run_pdfs_are_the_medium_densities() {
        let s = Rgb::new(0.5, 1.0, 2.0);
        let mut p = SegmentPdfs::default();
        p.push(s, 0.7);
        assert_eq!(p.forward(true), DistancePdf::stop(s, 0.7));
        assert_eq!(p.forward(false), DistancePdf::pass(s, 0.7));
        assert_eq!(p.reverse(true), DistancePdf::stop(s, 0.7));
    }

    #[test]
    fn several_runs_stop_only_at_their_ends() {
        let (a, b, c) = (Rgb::splat(1.0), Rgb::ZERO, Rgb::splat(3.0));
        let mut p = SegmentPdfs::default();
        p.push(a, 0.5);
        p.push(b, 2.0);
        p.push(c, 0.25);
        let pass = |s, t| DistancePdf::pass(s, t);
        let stop = |s, t| DistancePdf::stop(s, t);
        let fwd = pass(a, 0.5) * pass(b, 2.0) * stop(c, 0.25);
        let rev = stop(a, 0.5) * pass(b, 2.0) * pass(c, 0.25);
        assert!((p.forward(true) - fwd).abs() < 1e-7);
        assert!((p.reverse(true) - rev).abs() < 1e-7);
        assert!((p.forward(false) - pass(a, 0.5) * pass(c, 0.25)).abs() < 1e-7);
    }
}
