//! Mitsuba's binary `.vol` grids: reading (every header field checked against the file
//! before the voxels are allocated), writing, and small generated grids for tests and
//! test scenes (a smooth cloud, a constant).
//!
//! The format, little endian: the bytes `V`, `O`, `L`, a version byte (3), an int32
//! encoding (1: float32), int32 `xres`, `yres`, `zres`, int32 `channels`, six float32
//! (`xmin ymin zmin xmax ymax zmax`), then `xres * yres * zres * channels` float32,
//! `data[((z * yres + y) * xres + x) * channels + c]`.
//!
//! Weld reads 1 or 3 channels (Mitsuba also has 6, which no medium uses), refuses values
//! that are negative, NaN or infinite (they are coefficients), a bounding box that is not
//! finite, and a file whose size is not the header's exactly (Mitsuba reads sequentially
//! and would ignore a tail: a tail means the header is wrong). A degenerate bounding box
//! is refused where it is used (`use_grid_bbox`, [`super::Volume::placed`]): Mitsuba
//! ignores the file's box otherwise.

use std::path::Path;

use crate::error::{number, quote, Error, Result};
use crate::math::{Rgb, Vec3};

use super::GridVolume;

/// Largest `.vol` file read (4 GiB: a billion floats).
pub const MAX_VOL_FILE_BYTES: u64 = 4 << 30;

/// Largest resolution along each axis.
pub const MAX_VOL_RESOLUTION: u32 = 1 << 14;

/// Bytes before the voxels.
const HEADER_BYTES: usize = 48;

impl GridVolume {
    /// Reads a `.vol` file, its header checked against the file's size before the voxels
    /// are allocated.
    ///
    /// # Errors
    /// [`Error::Io`] naming the file: it cannot be read or is larger than
    /// [`MAX_VOL_FILE_BYTES`], or the header or data is invalid (what is wrong is said).
    pub fn read(path: &Path) -> Result<GridVolume> {
        let bytes =
            crate::input::read_bounded(path, MAX_VOL_FILE_BYTES).map_err(|e| Error::io(path, e))?;
        GridVolume::from_bytes(&bytes)
            .map_err(|e| Error::io(path, format!("invalid .vol grid: {e}")))
    }

    /// Parses the bytes of a `.vol` file (see the module documentation); the error says
    /// what is wrong, without the file's name.
    pub(super) fn from_bytes(bytes: &[u8]) -> Result<GridVolume, String> {
        if bytes.len() < HEADER_BYTES {
            return Err(format!(
                "truncated: {} bytes, the header alone has {HEADER_BYTES}",
                bytes.len()
            ));
        }
        if &bytes[0..3] != b"VOL" {
            let start = String::from_utf8_lossy(&bytes[0..3]);
            return Err(format!(
                "not a .vol file (it starts with {}, not VOL)",
                quote(&start)
            ));
        }
        if bytes[3] != 3 {
            return Err(format!("version {} (only version 3 is read)", bytes[3]));
        }
        let int = |at: usize| {
            i32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
        };
        let float = |at: usize| {
            f32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
        };
        let encoding = int(4);
        if encoding != 1 {
            return Err(format!("encoding {encoding} (only 1, float32, is read)"));
        }
        let (x, y, z, channels) = (int(8), int(12), int(16), int(20));
        let in_range = |r: i32| r >= 1 && r as u32 <= MAX_VOL_RESOLUTION;
        if !(in_range(x) && in_range(y) && in_range(z)) {
            return Err(format!(
                "resolution {x} x {y} x {z} (each must lie in 1..={MAX_VOL_RESOLUTION})"
            ));
        }
        if channels != 1 && channels != 3 {
            return Err(format!("{channels} channels (1 or 3 are read)"));
        }
        let resolution = [x as u32, y as u32, z as u32];
        let floats = (x as u64)
            .checked_mul(y as u64)
            .and_then(|n| n.checked_mul(z as u64))
            .and_then(|n| n.checked_mul(channels as u64));
        let need = floats
            .and_then(|n| n.checked_mul(4))
            .and_then(|n| n.checked_add(HEADER_BYTES as u64));
        let Some((floats, need)) = floats.zip(need) else {
            return Err(format!("resolution {x} x {y} x {z} overflows"));
        };
        if need != bytes.len() as u64 {
            let which = if need > bytes.len() as u64 {
                "truncated"
            } else {
                "too long"
            };
            return Err(format!(
                "{which}: the header's {x} x {y} x {z} voxels of {channels} channel(s) need \
                 {need} bytes, the file has {}",
                bytes.len()
            ));
        }
        let b: Vec<f32> = (0..6).map(|i| float(24 + 4 * i)).collect();
        let (bbox_min, bbox_max) = (Vec3::new(b[0], b[1], b[2]), Vec3::new(b[3], b[4], b[5]));
        if !(bbox_min.is_finite() && bbox_max.is_finite()) {
            return Err(format!(
                "the bounding box {bbox_min} .. {bbox_max} is not finite"
            ));
        }
        let mut data = Vec::new();
        data.try_reserve_exact(floats as usize)
            .map_err(|_| format!("{floats} voxel values do not fit in memory"))?;
        data.extend(
            bytes[HEADER_BYTES..]
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])),
        );
        let grid = GridVolume {
            resolution,
            channels: channels as u32,
            data,
            bbox_min,
            bbox_max,
        };
        grid.check_values()?;
        Ok(grid)
    }

    /// Checks that the data has `resolution` x `channels` values (1 or 3 channels), each
    /// finite and non-negative; the error names the first bad voxel.
    pub(super) fn check_values(&self) -> Result<(), String> {
        let [x, y, z] = self.resolution;
        if self.channels != 1 && self.channels != 3 {
            return Err(format!("{} channels (1 or 3)", self.channels));
        }
        let n = (x as u64) * (y as u64) * (z as u64) * self.channels as u64;
        if x == 0 || y == 0 || z == 0 || n != self.data.len() as u64 {
            return Err(format!(
                "{} values for a {x} x {y} x {z} grid of {} channel(s)",
                self.data.len(),
                self.channels
            ));
        }
        if let Some(i) = self.data.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
            let c = self.channels as usize;
            let voxel = i / c;
            let (vx, vy, vz) = (
                voxel % x as usize,
                (voxel / x as usize) % y as usize,
                voxel / (x as usize * y as usize),
            );
            return Err(format!(
                "voxel ({vx}, {vy}, {vz}) channel {} is {}: values must be finite and \
                 non-negative",
                i % c,
                number(self.data[i])
            ));
        }
        Ok(())
    }

    /// The bytes of the grid as a `.vol` file.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(HEADER_BYTES + 4 * self.data.len());
        out.extend_from_slice(b"VOL");
        out.push(3);
        out.extend_from_slice(&1i32.to_le_bytes());
        for r in self.resolution {
            out.extend_from_slice(&(r as i32).to_le_bytes());
        }
        out.extend_from_slice(&(self.channels as i32).to_le_bytes());
        for v in self
            .bbox_min
            .to_array()
            .into_iter()
            .chain(self.bbox_max.to_array())
        {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for v in &self.data {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out
    }

    /// Writes the grid as a `.vol` file (atomically, [`crate::fs::write_file_atomic`]).
    ///
    /// # Errors
    /// [`Error::Io`] naming `path` where it cannot be written.
    pub fn write(&self, path: &Path) -> Result<()> {
        crate::fs::write_file_atomic(path, &self.to_bytes())
    }

    /// A grid of `resolution` voxels with `channels` values each from `value(x, y, z)` at
    /// the voxel centres ((i + 0.5) / res in the unit cube), bounding box [0, 1]^3 (as
    /// Mitsuba's Python `VolumeGrid` writes).
    pub fn from_fn(
        resolution: [u32; 3],
        channels: u32,
        mut value: impl FnMut(Vec3) -> Rgb,
    ) -> GridVolume {
        let [nx, ny, nz] = resolution;
        let mut data = Vec::with_capacity((nx * ny * nz * channels) as usize);
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    let p = (Vec3::new(x as f32, y as f32, z as f32) + 0.5)
                        / Vec3::new(nx as f32, ny as f32, nz as f32);
                    let v = value(p);
                    if channels == 1 {
                        data.push(v.x);
                    } else {
                        data.extend_from_slice(&v.to_array());
                    }
                }
            }
        }
        GridVolume {
            resolution,
            channels,
            data,
            bbox_min: Vec3::ZERO,
            bbox_max: Vec3::ONE,
        }
    }

    /// A smooth cloud of `n`^3 voxels (1 channel, density in [0, 1]): a few overlapping
    /// soft blobs inside the unit cube, zero near its faces, for test scenes.
    pub fn cloud(n: u32) -> GridVolume {
        let blobs = [
            (Vec3::new(0.5, 0.45, 0.5), 0.30, 1.0),
            (Vec3::new(0.33, 0.55, 0.42), 0.18, 0.8),
            (Vec3::new(0.66, 0.58, 0.6), 0.2, 0.7),
        ];
        GridVolume::from_fn([n, n, n], 1, |p| {
            let d: f32 = blobs
                .iter()
                .map(|&(c, r, a)| {
                    let q = 1.0 - (p - c).length_squared() / (r * r);
                    a * q.max(0.0).powi(2)
                })
                .sum();
            Rgb::splat(d.min(1.0))
        })
    }

    /// A grid of one voxel holding `value` (3 channels): with Mitsuba's clamped lookup,
    /// `value` everywhere, bounded by its placement. Mitsuba bounds a `heterogeneous`
    /// medium by its `sigma_t` volume's box even where `sigma_t` is a constant
    /// (`constvolume`, placed by its `to_world`): a loader that wants that bound places
    /// this grid where it would place the constant.
    pub fn constant(value: Rgb) -> GridVolume {
        GridVolume::from_fn([1, 1, 1], 3, |_| value)
    }
}
