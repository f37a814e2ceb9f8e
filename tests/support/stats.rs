//! The statistics of the noise tests: render a scene iteration by iteration and measure
//! the noise from the spread of the per-iteration estimates.

use weld::camera::Projection;
use weld::image_io::{read_pfm, Image};
use weld::math::Rgb;
use weld::scene::{CameraSettings, Scene, SceneSpec};
use weld::transport::{Algorithm, Settings};

use super::render::render_iteration;

/// Side of the square blocks whose means are compared.
pub const BLOCK: usize = 8;

/// Mean image and per-iteration statistics of a render.
pub struct Stats {
    pub width: usize,
    pub height: usize,
    pub iterations: usize,
    pub image: Image,
    /// Per block (row-major over blocks): mean of the channel average, and its standard
    /// error estimated from the spread of the per-iteration block means.
    pub block_mean: Vec<f64>,
    pub block_se: Vec<f64>,
    /// Image mean (channel average) and its standard error.
    pub mean: f64,
    pub mean_se: f64,
}

pub fn build(name: &str, w: u32, h: u32, projection: Projection) -> Scene {
    SceneSpec::parse(name)
        .unwrap()
        .build(CameraSettings {
            width: w,
            height: h,
            projection,
        })
        .unwrap()
}

/// Renders `iterations` iterations of `algorithm` and gathers statistics.
pub fn render_stats(
    scene: &Scene,
    algorithm: Algorithm,
    settings: &Settings,
    iterations: usize,
) -> Stats {
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let (bw, bh) = (w / BLOCK, h / BLOCK);
    let mut pixels = vec![Rgb::ZERO; w * h];
    let mut sum = vec![[0.0f64; 3]; w * h];
    let mut bsum = vec![0.0f64; bw * bh];
    let mut bsum2 = vec![0.0f64; bw * bh];
    let (mut msum, mut msum2) = (0.0f64, 0.0f64);
    for i in 0..iterations {
        render_iteration(scene, algorithm, settings, i as u32, &mut pixels);
        let mut blocks = vec![0.0f64; bw * bh];
        let mut m = 0.0;
        for (j, p) in pixels.iter().enumerate() {
            sum[j][0] += p.x as f64;
            sum[j][1] += p.y as f64;
            sum[j][2] += p.z as f64;
            let v = (p.x as f64 + p.y as f64 + p.z as f64) / 3.0;
            m += v;
            let (x, y) = (j % w, j / w);
            if x / BLOCK < bw && y / BLOCK < bh {
                blocks[(y / BLOCK) * bw + x / BLOCK] += v / (BLOCK * BLOCK) as f64;
            }
        }
        m /= (w * h) as f64;
        msum += m;
        msum2 += m * m;
        for b in 0..blocks.len() {
            bsum[b] += blocks[b];
            bsum2[b] += blocks[b] * blocks[b];
        }
    }
    let n = iterations as f64;
    let se = |s: f64, s2: f64| ((s2 / n - (s / n) * (s / n)).max(0.0) / (n - 1.0).max(1.0)).sqrt();
    let mut image = Image::new(w, h);
    for (d, s) in image.data.iter_mut().zip(&sum) {
        *d = Rgb::new((s[0] / n) as f32, (s[1] / n) as f32, (s[2] / n) as f32);
    }
    Stats {
        width: w,
        height: h,
        iterations,
        image,
        block_mean: bsum.iter().map(|s| s / n).collect(),
        block_se: bsum.iter().zip(&bsum2).map(|(s, s2)| se(*s, *s2)).collect(),
        mean: msum / n,
        mean_se: se(msum, msum2),
    }
}

/// Block means of an image (channel average).
pub fn block_means(img: &Image) -> Vec<f64> {
    let (bw, bh) = (img.width / BLOCK, img.height / BLOCK);
    let mut b = vec![0.0f64; bw * bh];
    for y in 0..bh * BLOCK {
        for x in 0..bw * BLOCK {
            let p = img.get(x, y);
            b[(y / BLOCK) * bw + x / BLOCK] +=
                (p.x + p.y + p.z) as f64 / 3.0 / (BLOCK * BLOCK) as f64;
        }
    }
    b
}

/// Mean of the channel average of an image.
pub fn image_mean(img: &Image) -> f64 {
    let m = img.mean();
    (m.x as f64 + m.y as f64 + m.z as f64) / 3.0
}

/// Reads a committed reference image from tests/data.
pub fn reference(name: &str) -> Image {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name);
    read_pfm(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// Checks that two renders agree block by block: |a - b| <= z * sqrt(se_a^2 + se_b^2) +
/// rel * scale, where `scale` is the larger image mean (an allowance for the
/// consistent-but-biased merging techniques and for the rare fireflies that the spread
/// of a few iterations underestimates). Only blocks with `mask[b]` are compared.
/// Returns the number of blocks compared.
pub fn assert_blocks_agree(
    label: &str,
    a: &Stats,
    b: &Stats,
    z: f64,
    rel: f64,
    mask: Option<&[bool]>,
) -> usize {
    assert_eq!(a.block_mean.len(), b.block_mean.len());
    let scale = a.mean.max(b.mean);
    let mut compared = 0;
    let mut worst = (0.0f64, 0usize);
    for i in 0..a.block_mean.len() {
        if mask.is_some_and(|m| !m[i]) {
            continue;
        }
        compared += 1;
        let d = (a.block_mean[i] - b.block_mean[i]).abs();
        let tol = z * (a.block_se[i].powi(2) + b.block_se[i].powi(2)).sqrt() + rel * scale;
        if d / tol > worst.0 {
            worst = (d / tol, i);
        }
    }
    let i = worst.1;
    assert!(
        worst.0 <= 1.0,
        "{label}: block {i} differs: {} +- {} vs {} +- {} (allowed {:.3} of tolerance)",
        a.block_mean[i],
        a.block_se[i],
        b.block_mean[i],
        b.block_se[i],
        worst.0
    );
    compared
}

/// Checks image means: |a - b| <= z * sqrt(se_a^2 + se_b^2) + rel * max.
pub fn assert_means_agree(label: &str, a: &Stats, b: &Stats, z: f64, rel: f64) {
    let tol = z * (a.mean_se.powi(2) + b.mean_se.powi(2)).sqrt() + rel * a.mean.max(b.mean);
    assert!(
        (a.mean - b.mean).abs() <= tol,
        "{label}: means {} +- {} vs {} +- {} (tolerance {tol})",
        a.mean,
        a.mean_se,
        b.mean,
        b.mean_se
    );
}
