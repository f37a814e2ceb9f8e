//! Per-technique images: the final image split by the path sampling technique that
//! carried each contribution.
//!
//! For researchers studying which technique carries which light transport: with
//! `weld render ... --technique-images DIR`, every contribution the VCM-family walks add
//! to the image is also added to an image of its own technique, identified by its
//! family (vertex connection `vc` or vertex merging `vm`), the number of light sub-path
//! vertices `s` and the number of camera sub-path vertices `t`. The path length (in
//! segments) is `k = s + t - 1` for connections (including emitter hits `s = 0`, next
//! event estimation `s = 1` and light-to-camera connections `t = 1`) and
//! `k = s + t - 2` for merges.
//!
//! The images are the mean over iterations, exactly like the main image (divided by the
//! iteration count), so the weighted images of one render sum to the final image up to
//! floating-point accumulation error. With `unweighted`, each technique also gets its
//! contributions divided by their MIS weight, i.e. what the technique estimates on its
//! own. Contributions whose MIS weight is exactly 0 (or not a number) cannot be
//! unweighted and are not recorded in the unweighted images (their weighted value is 0
//! anyway). For the unweighted algorithms (lt, ppm) the unweighted images equal the
//! weighted ones.
//!
//! The command line (`weld render --technique-images DIR [--unweighted]`) writes them as
//! EXR and PNG files with an HTML page; the Python package returns them as arrays.
//!
//! Only the algorithms that report to an [`Observer`] (lt ppm bpm bpt vcm) support
//! per-technique images; the command line rejects `-a el` and `-a pt`.
//!
//! # Accuracy, reproducibility, cost
//!
//! Contributions are accumulated with atomic f64 additions (compare-and-swap loops on
//! the bit pattern in an [`AtomicU64`]), race-free from any number of threads. Since the
//! order in which threads add to a pixel is not fixed, **technique images are not
//! bit-reproducible** (they vary in the last bits from run to run); the main image is
//! unaffected and stays bit-reproducible. Accumulating in f64 keeps the sum over many
//! iterations as exact as the main image's [`Accumulator`](crate::film::Accumulator).
//!
//! Each technique image is allocated on its first contribution and needs 24 bytes per
//! pixel (48 with `--unweighted`); with the default maximum path length of 10 a
//! `vcm` render has up to about 110 of them.

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock};

use crate::image_io::Image;
use crate::math::Rgb;

use super::observer::{Contribution, Observer, Technique};

/// The two technique families.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Family {
    /// Vertex connection: emitter hits (s = 0), next event estimation (s = 1),
    /// light-to-camera connections (t = 1) and connections (s, t > 1).
    Vc,
    /// Vertex merging.
    Vm,
}

impl Family {
    pub fn of(technique: Technique) -> Family {
        if technique.is_merge() {
            Family::Vm
        } else {
            Family::Vc
        }
    }

    /// `vc` or `vm`, as in the file names.
    pub fn name(self) -> &'static str {
        match self {
            Family::Vc => "vc",
            Family::Vm => "vm",
        }
    }
}

/// One technique: family and vertex counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TechniqueKey {
    pub family: Family,
    /// Light sub-path vertices.
    pub s: u32,
    /// Camera sub-path vertices.
    pub t: u32,
}

impl TechniqueKey {
    pub fn new(family: Family, s: u32, t: u32) -> TechniqueKey {
        TechniqueKey { family, s, t }
    }

    /// Path length in segments: `s + t - 1` for connections, `s + t - 2` for merges
    /// (negative only for impossible vertex counts).
    pub fn path_length(&self) -> i64 {
        let n = self.s as i64 + self.t as i64;
        match self.family {
            Family::Vc => n - 1,
            Family::Vm => n - 2,
        }
    }

    /// The technique's name (`emitter-hit`, `next-event`, `light-to-camera`,
    /// `connection` or `merge`).
    pub fn technique_name(&self) -> &'static str {
        match self.family {
            Family::Vm => Technique::Merge.name(),
            Family::Vc if self.s == 0 => Technique::EmitterHit.name(),
            Family::Vc if self.s == 1 => Technique::NextEvent.name(),
            Family::Vc if self.t == 1 => Technique::LightToCamera.name(),
            Family::Vc => Technique::Connection.name(),
        }
    }

    /// `vc-s2-t3` (file names without extension).
    pub fn stem(&self) -> String {
        format!("{}-s{}-t{}", self.family.name(), self.s, self.t)
    }
}

/// The mean over iterations of one technique's contributions.
#[derive(Clone, Debug)]
pub struct TechniqueImage {
    pub key: TechniqueKey,
    /// The weighted contributions (these sum to the final image).
    pub weighted: Image,
    /// The contributions divided by their MIS weight (with `unweighted` only).
    pub unweighted: Option<Image>,
}

/// Techniques with `s` and `t` below this use a lock-free table; the others (only ever
/// seen with very long paths) a locked map.
const DIRECT: usize = 64;

/// The per-pixel f64 RGB sums of one technique.
struct Buffers {
    weighted: Box<[AtomicU64]>,
    unweighted: Option<Box<[AtomicU64]>>,
}

fn zeros(n: usize) -> Box<[AtomicU64]> {
    // 0u64 is the bit pattern of +0.0.
    (0..n).map(|_| AtomicU64::new(0)).collect()
}

/// Adds `v` to the f64 stored as bits in `a`.
#[inline]
fn atomic_add(a: &AtomicU64, v: f64) {
    let mut cur = a.load(Ordering::Relaxed);
    loop {
        let new = (f64::from_bits(cur) + v).to_bits();
        match a.compare_exchange_weak(cur, new, Ordering::Relaxed, Ordering::Relaxed) {
            Ok(_) => return,
            Err(actual) => cur = actual,
        }
    }
}

impl Buffers {
    fn new(pixels: usize, unweighted: bool) -> Buffers {
        Buffers {
            weighted: zeros(pixels * 3),
            unweighted: unweighted.then(|| zeros(pixels * 3)),
        }
    }

    #[inline]
    fn add(&self, pixel: usize, value: Rgb, weight: f32) {
        let px = &self.weighted[pixel * 3..pixel * 3 + 3];
        atomic_add(&px[0], f64::from(value.x));
        atomic_add(&px[1], f64::from(value.y));
        atomic_add(&px[2], f64::from(value.z));
        if let Some(u) = &self.unweighted {
            // A weight of exactly 0 (or NaN) cannot be undone: not recorded.
            if weight > 0.0 {
                let inv = 1.0 / f64::from(weight);
                let px = &u[pixel * 3..pixel * 3 + 3];
                atomic_add(&px[0], f64::from(value.x) * inv);
                atomic_add(&px[1], f64::from(value.y) * inv);
                atomic_add(&px[2], f64::from(value.z) * inv);
            }
        }
    }

    fn mean(buf: &[AtomicU64], width: usize, height: usize, iterations: u64) -> Image {
        let inv = if iterations > 0 {
            1.0 / iterations as f64
        } else {
            0.0
        };
        let mut img = Image::new(width, height);
        for (d, s) in img.data.iter_mut().zip(buf.chunks_exact(3)) {
            let c = |a: &AtomicU64| (f64::from_bits(a.load(Ordering::Relaxed)) * inv) as f32;
            *d = Rgb::new(c(&s[0]), c(&s[1]), c(&s[2]));
        }
        img
    }
}

/// An [`Observer`] that accumulates one image per technique (see the module docs).
///
/// Hand it to [`RenderRequest::run`](crate::request::RenderRequest::run) in its hooks (or to
/// [`vcm::render_iteration_observed`](super::vcm::render_iteration_observed) for each
/// iteration), then read the result with [`TechniqueImages::images`].
pub struct TechniqueImages {
    width: usize,
    height: usize,
    unweighted: bool,
    /// Indexed by `(family * DIRECT + s) * DIRECT + t`.
    direct: Box<[OnceLock<Buffers>]>,
    overflow: Mutex<HashMap<TechniqueKey, Buffers>>,
}

impl TechniqueImages {
    /// An empty set for a `width` x `height` image; `unweighted` also accumulates the
    /// contributions divided by their MIS weight.
    pub fn new(width: usize, height: usize, unweighted: bool) -> TechniqueImages {
        TechniqueImages {
            width,
            height,
            unweighted,
            direct: (0..2 * DIRECT * DIRECT).map(|_| OnceLock::new()).collect(),
            overflow: Mutex::new(HashMap::new()),
        }
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// Whether unweighted images are accumulated too.
    pub fn unweighted(&self) -> bool {
        self.unweighted
    }

    fn direct_index(key: TechniqueKey) -> Option<usize> {
        let (s, t) = (key.s as usize, key.t as usize);
        (s < DIRECT && t < DIRECT).then(|| (key.family as usize * DIRECT + s) * DIRECT + t)
    }

    fn key_of_index(i: usize) -> TechniqueKey {
        let family = if i / (DIRECT * DIRECT) == 0 {
            Family::Vc
        } else {
            Family::Vm
        };
        let r = i % (DIRECT * DIRECT);
        TechniqueKey::new(family, (r / DIRECT) as u32, (r % DIRECT) as u32)
    }

    /// The techniques that received at least one contribution, sorted.
    pub fn keys(&self) -> Vec<TechniqueKey> {
        self.keys_with(&self.lock_overflow())
    }

    fn keys_with(&self, overflow: &HashMap<TechniqueKey, Buffers>) -> Vec<TechniqueKey> {
        let mut keys: Vec<TechniqueKey> = self
            .direct
            .iter()
            .enumerate()
            .filter(|(_, b)| b.get().is_some())
            .map(|(i, _)| Self::key_of_index(i))
            .collect();
        keys.extend(overflow.keys().copied());
        keys.sort_by_key(|k| (k.path_length(), k.s, k.family));
        keys
    }

    fn lock_overflow(&self) -> std::sync::MutexGuard<'_, HashMap<TechniqueKey, Buffers>> {
        self.overflow.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The mean over `iterations` of every technique that received anything, sorted by
    /// path length, then s, then family. Call it when no render is running.
    pub fn images(&self, iterations: u64) -> Vec<TechniqueImage> {
        let (w, h) = (self.width, self.height);
        let overflow = self.lock_overflow();
        self.keys_with(&overflow)
            .into_iter()
            .map(|key| {
                let b = match Self::direct_index(key) {
                    Some(i) => self.direct[i].get().expect("listed key"),
                    None => &overflow[&key],
                };
                TechniqueImage {
                    key,
                    weighted: Buffers::mean(&b.weighted, w, h, iterations),
                    unweighted: b
                        .unweighted
                        .as_ref()
                        .map(|u| Buffers::mean(u, w, h, iterations)),
                }
            })
            .collect()
    }
}

impl Observer for TechniqueImages {
    #[inline]
    fn contribution(&self, c: &Contribution) {
        let key = TechniqueKey::new(Family::of(c.technique), c.s, c.t);
        let pixel = c.pixel as usize;
        assert!(
            pixel < self.width * self.height,
            "contribution to pixel {pixel} of a {}x{} image",
            self.width,
            self.height
        );
        let n = self.width * self.height;
        match Self::direct_index(key) {
            Some(i) => self.direct[i]
                .get_or_init(|| Buffers::new(n, self.unweighted))
                .add(pixel, c.value, c.weight),
            None => self
                .lock_overflow()
                .entry(key)
                .or_insert_with(|| Buffers::new(n, self.unweighted))
                .add(pixel, c.value, c.weight),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transport::observer::Technique;

    fn contribution(
        technique: Technique,
        s: u32,
        t: u32,
        pixel: u32,
        weight: f32,
        v: f32,
    ) -> Contribution<'static> {
        Contribution {
            technique,
            s,
            t,
            pixel,
            weight,
            value: Rgb::new(v, 2.0 * v, 3.0 * v),
            light_path: &[],
            camera_path: &[],
        }
    }

    #[test]
    fn path_lengths_and_names() {
        let vc = |s, t| TechniqueKey::new(Family::Vc, s, t);
        assert_eq!(vc(0, 3).path_length(), 2);
        assert_eq!(vc(0, 3).technique_name(), "emitter-hit");
        assert_eq!(vc(1, 3).technique_name(), "next-event");
        assert_eq!(vc(3, 1).technique_name(), "light-to-camera");
        assert_eq!(vc(2, 2).technique_name(), "connection");
        assert_eq!(vc(2, 2).path_length(), 3);
        let vm = TechniqueKey::new(Family::Vm, 2, 2);
        assert_eq!(vm.path_length(), 2);
        assert_eq!(vm.stem(), "vm-s2-t2");
        assert_eq!(Family::of(Technique::Merge), Family::Vm);
        assert_eq!(Family::of(Technique::NextEvent), Family::Vc);
    }

    /// Many threads adding to the same pixels lose nothing, in the lock-free table and in
    /// the locked overflow map alike.
    #[test]
    fn concurrent_accumulation_is_exact() {
        let obs = TechniqueImages::new(4, 2, true);
        let threads = 8;
        let per_thread = 40_000;
        let start = std::sync::Barrier::new(threads);
        std::thread::scope(|sc| {
            for _ in 0..threads {
                sc.spawn(|| {
                    start.wait();
                    for i in 0..per_thread {
                        let pixel = (i % 8) as u32;
                        obs.contribution(&contribution(
                            Technique::Connection,
                            2,
                            3,
                            pixel,
                            0.25,
                            1.0,
                        ));
                        obs.contribution(&contribution(Technique::Merge, 70, 2, pixel, 0.5, 1.0));
                        // Weight 0: recorded weighted, not unweighted.
                        obs.contribution(&contribution(
                            Technique::NextEvent,
                            1,
                            2,
                            pixel,
                            0.0,
                            1.0,
                        ));
                    }
                });
            }
        });
        let images = obs.images(2);
        let keys: Vec<_> = images.iter().map(|i| i.key).collect();
        assert_eq!(
            keys,
            vec![
                TechniqueKey::new(Family::Vc, 1, 2),
                TechniqueKey::new(Family::Vc, 2, 3),
                TechniqueKey::new(Family::Vm, 70, 2),
            ]
        );
        // Each pixel gets threads * per_thread / 8 contributions, divided by 2 iterations.
        let n = (threads * per_thread / 8) as f32 / 2.0;
        for ti in &images {
            for p in &ti.weighted.data {
                assert_eq!(*p, Rgb::new(n, 2.0 * n, 3.0 * n), "{:?}", ti.key);
            }
            let u = ti.unweighted.as_ref().unwrap();
            let factor = match ti.key.s {
                1 => 0.0,
                2 => 4.0,
                _ => 2.0,
            };
            for p in &u.data {
                assert_eq!(*p, Rgb::new(n, 2.0 * n, 3.0 * n) * factor, "{:?}", ti.key);
            }
        }
        assert!(TechniqueImages::new(1, 1, false).images(1).is_empty());
    }
}
