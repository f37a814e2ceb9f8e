//! The memory-efficient variant of VCM [tech. rep. 6.2]: a single stage per iteration,
//! in which every pixel traces a light sub-path, connects its camera sub-path to it and
//! merges with the light vertices of the *previous* iteration, kept as compact vertices.
//!
//! [`CompactVertex`]: what merging needs of a stored light vertex, and nothing else, in 40
//! bytes.
//!
//! Merging evaluates the *camera* vertex's BSDF with the light vertex's incoming
//! direction, so a stored light vertex needs no BSDF: its position, throughput, incoming
//! direction, path length and the three radius-independent MIS quantities (`d_vcm`,
//! `c_vc`, `c_vm`, from which `d_vc`/`d_vm` follow for the merging radius [tech. rep.
//! (62), (63)]). The surface normal is not needed either: merging reads the camera
//! vertex's normal, and the Russian-roulette probability of the light walk's reverse
//! continuation is the camera vertex's (the same value whenever both vertices lie on one
//! material, the only case a merged path is a path of a single surface; the default mode
//! uses the light vertex's own, as SmallVCM does).
//!
//! Layout: position (12 bytes), throughput (12), `d_vcm`, `c_vc`, `c_vm` (12), incoming
//! direction as an octahedral pair of 16-bit integers (4; about 5e-5 rad of error). The
//! path length (up to 63) lives in the sign bits of the six non-negative floats.

use rayon::prelude::*;

use crate::accel::hash_grid::{GridPoint, HashGrid};
use crate::math::{Rgb, Vec3};
use crate::transport::mis::SubPathMis;
use crate::transport::observer::Observer;
use crate::transport::streams;
use crate::transport::techniques::Merging;

use super::camera_pass::trace_camera_path;
use super::light_pass::{trace_light_path, LightVertex, Splat, LIGHT_CHUNK};
use super::merging::{MergeSource, Merger};
use super::{add_splats, map_rows, Iteration, ThreadMerger, VcmRenderer};

/// Longest light sub-path whose vertices a [`CompactVertex`] can store.
pub const MAX_COMPACT_LENGTH: u32 = 63;

/// A stored light vertex without its BSDF (40 bytes).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct CompactVertex {
    position: [f32; 3],
    throughput: [f32; 3],
    mis: [f32; 3],
    dir: [u16; 2],
}

impl CompactVertex {
    /// Packs a light vertex. `dir_fix` is the unit direction towards the previous vertex;
    /// `length` (segments from the light) must be at most [`MAX_COMPACT_LENGTH`].
    pub fn new(
        position: Vec3,
        throughput: Rgb,
        dir_fix: Vec3,
        length: u32,
        mis: &SubPathMis,
    ) -> CompactVertex {
        debug_assert!(length <= MAX_COMPACT_LENGTH);
        let mut floats = [
            throughput.x.abs(),
            throughput.y.abs(),
            throughput.z.abs(),
            mis.d_vcm.abs(),
            mis.c_vc.abs(),
            mis.c_vm.abs(),
        ];
        for (bit, v) in floats.iter_mut().enumerate() {
            if (length >> bit) & 1 == 1 {
                *v = f32::from_bits(v.to_bits() | 0x8000_0000);
            }
        }
        CompactVertex {
            position: position.to_array(),
            throughput: [floats[0], floats[1], floats[2]],
            mis: [floats[3], floats[4], floats[5]],
            dir: oct_encode(dir_fix),
        }
    }

    #[inline]
    pub fn throughput(&self) -> Rgb {
        Rgb::new(
            self.throughput[0].abs(),
            self.throughput[1].abs(),
            self.throughput[2].abs(),
        )
    }

    #[inline]
    pub fn mis(&self) -> SubPathMis {
        SubPathMis {
            d_vcm: self.mis[0].abs(),
            c_vc: self.mis[1].abs(),
            c_vm: self.mis[2].abs(),
        }
    }

    /// Segments from the light to this vertex.
    #[inline]
    pub fn length(&self) -> u32 {
        let f = [
            self.throughput[0],
            self.throughput[1],
            self.throughput[2],
            self.mis[0],
            self.mis[1],
            self.mis[2],
        ];
        f.iter()
            .enumerate()
            .map(|(bit, v)| (v.to_bits() >> 31) << bit)
            .sum()
    }

    /// Unit direction towards the previous vertex of the light sub-path.
    #[inline]
    pub fn dir_fix(&self) -> Vec3 {
        oct_decode(self.dir)
    }
}

impl GridPoint for CompactVertex {
    #[inline(always)]
    fn position(&self) -> Vec3 {
        Vec3::from_array(self.position)
    }
}

/// Octahedral encoding of a unit vector into two 16-bit integers.
fn oct_encode(v: Vec3) -> [u16; 2] {
    let l1 = v.x.abs() + v.y.abs() + v.z.abs();
    let (mut x, mut y) = if l1 > 0.0 {
        (v.x / l1, v.y / l1)
    } else {
        (0.0, 0.0)
    };
    if v.z < 0.0 {
        let (ox, oy) = (x, y);
        x = (1.0 - oy.abs()) * ox.signum();
        y = (1.0 - ox.abs()) * oy.signum();
    }
    let q = |t: f32| (((t.clamp(-1.0, 1.0) * 0.5 + 0.5) * 65535.0).round()) as u16;
    [q(x), q(y)]
}

fn oct_decode(e: [u16; 2]) -> Vec3 {
    let x = e[0] as f32 / 65535.0 * 2.0 - 1.0;
    let y = e[1] as f32 / 65535.0 * 2.0 - 1.0;
    let z = 1.0 - x.abs() - y.abs();
    let (x, y) = if z < 0.0 {
        ((1.0 - y.abs()) * x.signum(), (1.0 - x.abs()) * y.signum())
    } else {
        (x, y)
    };
    Vec3::new(x, y, z).normalize()
}

impl<'s> VcmRenderer<'s> {
    /// The single-stage variant [tech. rep. 6.2]: per pixel, trace a light sub-path,
    /// connect the camera sub-path to it and merge with the previous iteration's light
    /// vertices; keep only compact copies of this iteration's light vertices. Returns the
    /// number of dropped estimates ([`crate::film::admit`]).
    pub(super) fn memory_efficient_iteration<O: Observer, M: Merger<'s>>(
        &mut self,
        it: &Iteration<'s>,
        mergers: &mut Vec<ThreadMerger<M>>,
        pixels: &mut [Rgb],
        obs: &O,
    ) -> u64 {
        let merging = it.techniques.merging != Merging::Off;
        if merging && self.previous.is_none() {
            // The first iteration merges with an initial set of light sub-paths, traced
            // for merging only: every iteration's estimator then has the same form.
            let initial = trace_compact_light_paths(it, obs);
            self.previous = Some(HashGrid::from_chunks(initial, it.max_radius));
        }
        let w = it.scene.camera.width as usize;
        let previous = if merging {
            self.previous.as_ref()
        } else {
            None
        };
        let merge = previous.map(MergeSource::Compact);
        let rows: Vec<(Vec<CompactVertex>, Vec<Splat>, u64)> =
            map_rows(mergers, pixels, w, &it.control, |y, row, merger| {
                let mut compact = Vec::new();
                let mut splats = Vec::new();
                let mut vertices = Vec::new();
                let mut history = Vec::new();
                for (x, px) in row.iter_mut().enumerate() {
                    let index = (y * w + x) as u32;
                    vertices.clear();
                    history.clear();
                    trace_light_path(
                        it,
                        index,
                        streams::LIGHT,
                        &mut vertices,
                        Some(&mut splats),
                        &mut history,
                        obs,
                    );
                    if merging {
                        compact.extend(
                            vertices
                                .iter()
                                .filter(|v| v.length <= MAX_COMPACT_LENGTH)
                                .map(|v| v.compact()),
                        );
                    }
                    *px = if it.techniques.traces_camera_paths() {
                        trace_camera_path(it, &vertices, None, merge, index, merger, obs)
                    } else {
                        Rgb::ZERO
                    };
                }
                if let Some(source) = merge {
                    merger.end_row(it, source, (y * w) as u32, row, obs);
                }
                // The row's camera sub-paths' estimates, merges included.
                let dropped =
                    crate::film::admit_all(row, it.scene.camera.filter.has_negative_lobes());
                (compact, splats, dropped)
            });
        let mut next = Vec::with_capacity(rows.len());
        let lists: Vec<&[Splat]> = rows.iter().map(|(_, s, _)| &s[..]).collect();
        let dropped =
            add_splats(&it.scene.camera, pixels, &lists) + rows.iter().map(|r| r.2).sum::<u64>();
        drop(lists);
        for (compact, _, _) in rows {
            next.push(compact);
        }
        // The previous iteration's vertices are done with: free them before the next grid
        // is built from this iteration's, row by row, so that at most two sets live at once.
        self.previous = None;
        if merging {
            // This iteration's vertices serve the next iteration, whose radius is smaller:
            // their MIS quantities are radius-independent [tech. rep. 6.1].
            let next_radius = it.radii.max(it.iteration.saturating_add(1));
            self.previous = Some(HashGrid::from_chunks(next, next_radius));
        }
        dropped
    }
}

/// The initial light pass of the memory-efficient variant: light sub-paths used for
/// merging only.
fn trace_compact_light_paths<O: Observer>(it: &Iteration, obs: &O) -> Vec<Vec<CompactVertex>> {
    let chunks: Vec<u32> = (0..it.n_light.div_ceil(LIGHT_CHUNK)).collect();
    let parts: Vec<Vec<CompactVertex>> = chunks
        .par_iter()
        .map(|&c| {
            let mut out = Vec::new();
            let mut vertices = Vec::new();
            let mut history = Vec::new();
            let end = ((c + 1) * LIGHT_CHUNK).min(it.n_light);
            for i in c * LIGHT_CHUNK..end {
                vertices.clear();
                history.clear();
                trace_light_path(
                    it,
                    i,
                    streams::LIGHT_INITIAL,
                    &mut vertices,
                    None,
                    &mut history,
                    obs,
                );
                out.extend(
                    vertices
                        .iter()
                        .filter(|v| v.length <= MAX_COMPACT_LENGTH)
                        .map(|v| v.compact()),
                );
            }
            out
        })
        .collect();
    parts
}

impl LightVertex<'_> {
    /// The compact copy of this vertex for merging.
    pub fn compact(&self) -> CompactVertex {
        CompactVertex::new(
            self.position,
            self.throughput,
            self.bsdf.world_dir_fix(),
            self.length,
            &self.mis,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::Rng;
    use crate::math::sampling::uniform_sphere;

    #[test]
    fn compact_vertex_is_40_bytes() {
        assert_eq!(std::mem::size_of::<CompactVertex>(), 40);
    }

    #[test]
    fn round_trip_keeps_everything() {
        let mut rng = Rng::new(5, 0, 0);
        for length in 0..=MAX_COMPACT_LENGTH {
            let dir = uniform_sphere(rng.next_vec2()).0;
            let mis = SubPathMis {
                d_vcm: rng.next_f32() * 10.0,
                c_vc: rng.next_f32(),
                c_vm: 0.0,
            };
            let p = Vec3::new(rng.next_f32(), -rng.next_f32(), 3.0);
            let t = Rgb::new(rng.next_f32(), 0.0, 25.0);
            let v = CompactVertex::new(p, t, dir, length, &mis);
            assert_eq!(v.length(), length);
            assert_eq!(v.position(), p);
            assert_eq!(v.throughput(), t);
            assert_eq!(v.mis(), mis);
            let back = v.dir_fix();
            assert!((back - dir).length() < 1e-4, "{dir:?} -> {back:?}");
        }
    }
}
