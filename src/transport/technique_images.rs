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
//! # Command line
//!
//! - `--technique-images DIR`: creates `DIR` if needed and writes, for every
//!   (family, s, t) that received any contribution,
//!   - `DIR/{vc|vm}-s{S}-t{T}.exr`: the weighted contributions, linear, the mean over
//!     iterations exactly like the main image (divided by the iteration count), so the
//!     weighted images of one render sum to the final image up to floating-point
//!     accumulation error;
//!   - `DIR/{vc|vm}-s{S}-t{T}.png`: the same, tone mapped with one exposure for every
//!     image of the directory (the 99th percentile of the final image's luminance maps
//!     to 1), so brightness is comparable between images;
//!   - `DIR/final.exr` and `DIR/final.png`: the final image, for reference;
//!   - `DIR/index.html`: a grid with one row per path length k and one column per s,
//!     each cell showing the technique's PNG with its label (family, technique, s, t, k
//!     and the image mean).
//!
//!   Files of an earlier run that this run did not produce are left alone (the page
//!   links only this run's files). Every file is written atomically (temporary file,
//!   then rename).
//! - `--unweighted` (only together with `--technique-images`): also writes
//!   `DIR/{vc|vm}-s{S}-t{T}-unweighted.{exr,png}`, the contributions divided by their
//!   MIS weight, i.e. what each technique estimates on its own. Contributions whose MIS
//!   weight is exactly 0 (or not a number) cannot be unweighted and are not recorded in
//!   the unweighted images (their weighted value is 0 anyway). For the unweighted
//!   algorithms (lt, ppm) the unweighted images equal the weighted ones.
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
use std::fmt::Write as _;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock};

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::image_io::{write_image, Image};
use crate::math::{luminance, Rgb};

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
/// Feed it to [`render_observed`](crate::render::render_observed) (or to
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

/// The exposure the PNGs share: 1 / the 99th percentile (nearest rank) of the finite
/// luminances of `img`; 1 for an image without positive luminance.
pub fn exposure(img: &Image) -> f32 {
    let mut l: Vec<f32> = img
        .data
        .iter()
        .map(|&p| luminance(p))
        .filter(|l| l.is_finite())
        .map(|l| l.max(0.0))
        .collect();
    if l.is_empty() {
        return 1.0;
    }
    l.sort_by(f32::total_cmp);
    let rank = ((0.99 * l.len() as f64).ceil() as usize).clamp(1, l.len());
    // Finite and non-negative (NaN and infinities were dropped above).
    let mut p = l[rank - 1];
    if p <= 0.0 {
        p = l[l.len() - 1];
    }
    if p > 0.0 && (1.0 / p).is_finite() {
        1.0 / p
    } else {
        1.0
    }
}

fn scaled(img: &Image, k: f32) -> Image {
    Image {
        width: img.width,
        height: img.height,
        data: img.data.iter().map(|&p| p * k).collect(),
    }
}

fn channel_mean(img: &Image) -> f32 {
    let m = img.mean();
    (m.x + m.y + m.z) / 3.0
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// What the page says about the render.
#[derive(Clone, Debug)]
pub struct PageInfo {
    /// One line, e.g. `vcm cornell 16x16, 4 iterations`.
    pub description: String,
    pub max_path_length: u32,
}

/// Writes the technique images, the final image and `index.html` into `dir` (created if
/// needed); returns the number of image files written.
pub fn write_dir(
    dir: &Path,
    final_image: &Image,
    images: &[TechniqueImage],
    info: &PageInfo,
) -> Result<usize> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let k = exposure(final_image);
    let mut jobs: Vec<(String, &Image)> = vec![("final".to_string(), final_image)];
    for ti in images {
        let stem = ti.key.stem();
        if let Some(u) = &ti.unweighted {
            jobs.push((format!("{stem}-unweighted"), u));
        }
        jobs.push((stem, &ti.weighted));
    }
    // In parallel: the time goes into flushing each file to disk.
    jobs.par_iter().try_for_each(|(stem, img)| -> Result<()> {
        write_image(&dir.join(format!("{stem}.exr")), img)?;
        write_image(&dir.join(format!("{stem}.png")), &scaled(img, k))
    })?;
    let files = 2 * jobs.len();
    let html = page(final_image, images, info, k);
    let index = dir.join("index.html");
    let tmp = dir.join(format!(".index.html.tmp-{}", std::process::id()));
    std::fs::write(&tmp, html).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, &index).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(&index, e)
    })?;
    Ok(files)
}

fn page(final_image: &Image, images: &[TechniqueImage], info: &PageInfo, exposure: f32) -> String {
    let mut o = String::new();
    let _ = write!(
        o,
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>Weld: per-technique images</title>\n<style>\
body{{font-family:sans-serif;background:#222;color:#ddd}} table{{border-collapse:collapse}} \
td,th{{padding:4px;text-align:center;vertical-align:top;border:1px solid #444}} \
img{{width:160px;image-rendering:pixelated}} figure{{margin:2px;display:inline-block}} \
figcaption,.meta{{font-size:12px;color:#aaa}}</style></head><body>\n\
<h1>Per-technique images</h1>\n<p>{}; max path length {}. Rows: path length k; columns: \
light sub-path vertices s (t = k + 1 - s for vc, t = k + 2 - s for vm). PNGs share one \
exposure ({exposure:.4}: the final image's 99th percentile luminance maps to 1); the EXRs \
are linear. The weighted images sum to the final image.</p>\n\
<figure><img src=\"final.png\" alt=\"final\"><figcaption>final image, mean {:.6}</figcaption></figure>\n",
        escape(&info.description),
        info.max_path_length,
        channel_mean(final_image),
    );
    if images.is_empty() {
        o.push_str("<p>No technique received a contribution.</p></body></html>\n");
        return o;
    }
    let max_s = images.iter().map(|i| i.key.s).max().unwrap_or(0);
    let mut lengths: Vec<i64> = images.iter().map(|i| i.key.path_length()).collect();
    lengths.dedup();
    o.push_str("<table>\n<tr><th>k</th>");
    for s in 0..=max_s {
        let _ = write!(o, "<th>s = {s}</th>");
    }
    o.push_str("</tr>\n");
    for &k in &lengths {
        let row: Vec<&TechniqueImage> =
            images.iter().filter(|i| i.key.path_length() == k).collect();
        let total: f32 = row.iter().map(|i| channel_mean(&i.weighted)).sum();
        let _ = write!(
            o,
            "<tr><th>k = {k}<div class=\"meta\">sum of means {total:.6}</div></th>"
        );
        for s in 0..=max_s {
            o.push_str("<td>");
            for ti in row.iter().filter(|i| i.key.s == s) {
                let key = ti.key;
                let stem = key.stem();
                let _ = write!(
                    o,
                    "<figure><img src=\"{stem}.png\" alt=\"{stem}\"><figcaption>{} {}<br>s={} t={} k={k}<br>mean {:.6}</figcaption></figure>",
                    key.family.name(),
                    key.technique_name(),
                    key.s,
                    key.t,
                    channel_mean(&ti.weighted)
                );
                if let Some(u) = &ti.unweighted {
                    let _ = write!(
                        o,
                        "<figure><img src=\"{stem}-unweighted.png\" alt=\"{stem}-unweighted\"><figcaption>{} {} unweighted<br>s={} t={} k={k}<br>mean {:.6}</figcaption></figure>",
                        key.family.name(),
                        key.technique_name(),
                        key.s,
                        key.t,
                        channel_mean(u)
                    );
                }
            }
            o.push_str("</td>");
        }
        o.push_str("</tr>\n");
    }
    o.push_str("</table></body></html>\n");
    o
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

    #[test]
    fn exposure_maps_the_99th_percentile_to_one() {
        let mut img = Image::new(100, 1);
        for (i, p) in img.data.iter_mut().enumerate() {
            *p = Rgb::splat(i as f32 + 1.0);
        }
        // Nearest rank 99 of 1..=100 is 99.
        assert!((exposure(&img) - 1.0 / 99.0).abs() < 1e-6);
        assert_eq!(exposure(&Image::new(3, 3)), 1.0);
        img.data[0] = Rgb::splat(f32::NAN);
        assert!(exposure(&img).is_finite());
    }

    #[test]
    fn writes_every_file_and_the_page() {
        let dir =
            std::env::temp_dir().join(format!("weld-technique-images-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let obs = TechniqueImages::new(2, 2, true);
        obs.contribution(&contribution(Technique::EmitterHit, 0, 2, 0, 0.5, 1.0));
        obs.contribution(&contribution(Technique::Merge, 2, 2, 3, 0.5, 1.0));
        let images = obs.images(1);
        let mut fin = Image::new(2, 2);
        fin.data[0] = Rgb::new(1.0, 2.0, 3.0);
        fin.data[3] = Rgb::new(1.0, 2.0, 3.0);
        let info = PageInfo {
            description: "test <scene>".into(),
            max_path_length: 10,
        };
        let n = write_dir(&dir.join("sub"), &fin, &images, &info).unwrap();
        assert_eq!(n, 10);
        let d = dir.join("sub");
        for f in [
            "final.exr",
            "final.png",
            "vc-s0-t2.exr",
            "vc-s0-t2.png",
            "vc-s0-t2-unweighted.exr",
            "vm-s2-t2-unweighted.png",
            "index.html",
        ] {
            assert!(d.join(f).is_file(), "{f} missing");
        }
        let html = std::fs::read_to_string(d.join("index.html")).unwrap();
        assert!(html.contains("test &lt;scene&gt;"));
        assert!(html.contains("src=\"vm-s2-t2.png\""));
        assert!(html.contains("vc emitter-hit"));
        let back = crate::image_io::read_image(&d.join("vc-s0-t2.exr")).unwrap();
        assert_eq!(back.data[0], Rgb::new(1.0, 2.0, 3.0));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
