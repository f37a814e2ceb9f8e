//! Mitsuba's binary `.vol` grids for the media tests: an encoder of the format
//! (`VOL`, version 3, float32 encoding, little endian) and the deterministic cloud of
//! `tests/data/media/cloud.vol`, built from basic arithmetic only so that every machine
//! makes the same bytes.

/// The bytes of a `.vol` file: `res` voxels (x fastest), `channels` floats per voxel,
/// the bounding box `min`..`max`.
pub fn vol_bytes(
    res: [u32; 3],
    channels: u32,
    min: [f32; 3],
    max: [f32; 3],
    data: &[f32],
) -> Vec<u8> {
    let mut b = Vec::with_capacity(48 + 4 * data.len());
    b.extend_from_slice(b"VOL");
    b.push(3);
    b.extend_from_slice(&1i32.to_le_bytes());
    for r in res {
        b.extend_from_slice(&(r as i32).to_le_bytes());
    }
    b.extend_from_slice(&(channels as i32).to_le_bytes());
    for v in min.iter().chain(&max) {
        b.extend_from_slice(&v.to_le_bytes());
    }
    for v in data {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b
}

/// Side of the cloud's grid.
pub const CLOUD_RES: u32 = 16;
/// The cloud's bounding box (world units: `cloud.xml` places it with `use_grid_bbox`).
pub const CLOUD_MIN: [f32; 3] = [-0.5, -0.7, -0.5];
pub const CLOUD_MAX: [f32; 3] = [0.5, 0.3, 0.5];

/// The cloud's densities in [0, 1]: three overlapping smooth blobs (each
/// (1 - d^2 / r^2)^2 inside its radius) with a gentle ripple, zero at the grid's faces.
pub fn cloud_density() -> Vec<f32> {
    let n = CLOUD_RES as usize;
    let blobs: [([f64; 3], f64, f64); 3] = [
        ([0.5, 0.45, 0.5], 0.38, 1.0),
        ([0.32, 0.6, 0.45], 0.25, 0.7),
        ([0.68, 0.55, 0.6], 0.22, 0.6),
    ];
    let mut out = Vec::with_capacity(n * n * n);
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let p = [x, y, z].map(|i| (i as f64 + 0.5) / n as f64);
                let mut d = 0.0;
                for (c, r, w) in blobs {
                    let q: f64 = (0..3).map(|k| (p[k] - c[k]) * (p[k] - c[k])).sum();
                    let s = 1.0 - q / (r * r);
                    if s > 0.0 {
                        d += w * s * s;
                    }
                }
                // A ripple in 0.85..1.15, polynomial (no transcendental functions).
                let u = 4.0 * p[0] * (1.0 - p[0]) * 4.0 * p[2] * (1.0 - p[2]);
                d *= 0.85 + 0.3 * u;
                let edge = [x, y, z].iter().any(|&i| i == 0 || i == n - 1);
                out.push(if edge { 0.0 } else { d.clamp(0.0, 1.0) as f32 });
            }
        }
    }
    out
}

/// The bytes of `tests/data/media/cloud.vol`.
pub fn cloud_vol() -> Vec<u8> {
    let r = CLOUD_RES;
    vol_bytes([r, r, r], 1, CLOUD_MIN, CLOUD_MAX, &cloud_density())
}
