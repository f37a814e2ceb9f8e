//! Arbitrary output variables (AOVs): per-pixel images beside the rendered one, for
//! denoisers and for judging convergence, and the image's mean relative standard error.
//!
//! The AOVs are computed by their own pass over the camera's pixel samples, one sample a
//! pixel per iteration with its own random stream ([`AOV_STREAM`]), not inside the
//! integrators: any algorithm gets the same AOVs, and the radiance image is untouched.
//! Their per-pixel sums are extra channels of the render's [`Accumulator`], so they merge
//! and are checkpointed with the image; their images are the means over iterations.
//!
//! What each holds ([`Aov`]):
//! - `albedo`, `normal`: what Intel Open Image Denoise expects: the reflectance and the
//!   shading normal (world space, facing the camera ray) of the first non-specular hit,
//!   following specular surfaces (mirrors, glass; the albedo is then multiplied by their
//!   weights). The reflectance is the directional albedo of the surface's BSDF, estimated
//!   by one BSDF sample (f cos / pdf) a pixel and iteration: exactly the reflectance of a
//!   Lambertian surface.
//! - `depth`: the distance along the camera ray to the first hit; `position`: that hit's
//!   world position (specular surfaces not followed).
//! - `variance`: the per-pixel variance of the mean of the radiance image, from the sums
//!   of squares ([`Accumulator::variance_of_mean`]); needs no pass of its own. It is
//!   never infinite: a variance beyond f32 (estimates near f32's largest value) is
//!   clamped to f32's largest value, with a warning ([`clamped_variance_warning`]).
//! - `samples`: the number of camera samples of each pixel.
//!
//! A sample that escapes counts 0 for albedo, normal, depth and position (the mean over a
//! pixel crossing a silhouette blends the two sides, as a box filter does); so does a
//! non-finite value.

use std::ops::Range;

use rayon::prelude::*;

use crate::bsdf::{Bsdf, Transport};
use crate::error::{quote, Error, Result};
use crate::film::{Accumulator, Sum};
use crate::image_io::{Image, Layer};
use crate::math::rng::Rng;
use crate::math::{Rgb, Vec3};
use crate::scene::Scene;

/// The random stream of the AOV pass (distinct from the integrators' streams).
pub const AOV_STREAM: u64 = 0xA0;

/// Most specular surfaces followed before the albedo and normal give up (zero).
const MAX_SPECULAR_BOUNCES: u32 = 16;

/// The output variables `--aov` accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Aov {
    Albedo,
    Normal,
    Depth,
    Position,
    Variance,
    Samples,
}

impl Aov {
    pub const ALL: [Aov; 6] = [
        Aov::Albedo,
        Aov::Normal,
        Aov::Depth,
        Aov::Position,
        Aov::Variance,
        Aov::Samples,
    ];

    /// The name on the command line, and the layer name in EXR files.
    pub fn name(self) -> &'static str {
        match self {
            Aov::Albedo => "albedo",
            Aov::Normal => "normal",
            Aov::Depth => "depth",
            Aov::Position => "position",
            Aov::Variance => "variance",
            Aov::Samples => "samples",
        }
    }

    /// The channel names within the layer (`albedo.R`, `normal.X`, `depth.Z`, ...).
    pub fn channel_names(self) -> &'static [&'static str] {
        match self {
            Aov::Albedo | Aov::Variance => &["R", "G", "B"],
            Aov::Normal | Aov::Position => &["X", "Y", "Z"],
            Aov::Depth => &["Z"],
            Aov::Samples => &["Y"],
        }
    }

    /// The accumulator channel holding this AOV's sums (`None`: derived from the radiance
    /// sums).
    pub fn accumulator_channel(self) -> Option<&'static str> {
        match self {
            Aov::Albedo => Some("aov.albedo"),
            Aov::Normal => Some("aov.normal"),
            Aov::Depth => Some("aov.depth"),
            Aov::Position => Some("aov.position"),
            Aov::Samples => Some("aov.samples"),
            Aov::Variance => None,
        }
    }

    /// Parses a comma-separated list (`albedo,normal`): each name once, in the order given.
    pub fn parse_list(list: &str) -> Result<Vec<Aov>> {
        let mut out = Vec::new();
        for part in list.split(',').map(str::trim) {
            let aov = Aov::ALL
                .into_iter()
                .find(|a| a.name() == part)
                .ok_or_else(|| {
                    let names: Vec<_> = Aov::ALL.iter().map(|a| a.name()).collect();
                    Error::usage(format!(
                        "--aov: '{}' is not an output variable ({})",
                        quote(part),
                        names.join(", ")
                    ))
                })?;
            if out.contains(&aov) {
                return Err(Error::usage(format!(
                    "--aov: '{}' is given twice",
                    aov.name()
                )));
            }
            out.push(aov);
        }
        Ok(out)
    }
}

/// What the AOV pass records for one camera sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AovSample {
    pub albedo: Rgb,
    pub normal: Vec3,
    pub depth: f32,
    pub position: Vec3,
}

/// The AOV sample of pixel `(x, y)` at `iteration`: the camera sample's position is drawn
/// from the reconstruction filter (its weight multiplies the values, as it multiplies
/// radiance).
pub fn sample_pixel(scene: &Scene, seed: u64, iteration: u64, x: u32, y: u32) -> AovSample {
    let cam = &scene.camera;
    let index = u64::from(y) * u64::from(cam.width) + u64::from(x);
    let mut rng = Rng::new(seed ^ AOV_STREAM, iteration, index);
    let (raster, weight) = cam.filter.sample_raster(x, y, rng.next_vec2());
    let mut ray = cam.generate_ray(raster);
    let mut out = AovSample::default();
    let mut throughput = Rgb::ONE;
    for bounce in 0..MAX_SPECULAR_BOUNCES {
        let Some(hit) = scene.intersect(&ray) else {
            break;
        };
        if bounce == 0 {
            out.depth = hit.t;
            out.position = hit.point.position;
        }
        // The shading normal on the side the ray arrives from.
        let n = hit.shading_normal;
        let facing = if n.dot(ray.dir) > 0.0 { -n } else { n };
        let material = &scene.materials[hit.material as usize];
        let Some(bsdf) = Bsdf::at(material, ray.dir, &hit.shading(), Transport::Radiance) else {
            out.normal = facing;
            break;
        };
        let sampled = bsdf.sample(rng.next_vec3());
        if !bsdf.is_delta() {
            // The first non-specular hit: one-sample estimate of its directional albedo.
            out.normal = facing;
            if let Some(s) = sampled {
                out.albedo = throughput * s.f * (s.cos_gen / s.pdf_fwd_w);
            }
            break;
        }
        // A specular surface (or one that scatters nothing): follow it.
        let Some(s) = sampled else {
            out.normal = facing;
            break;
        };
        throughput *= s.f * (s.cos_gen / s.pdf_fwd_w);
        ray = Scene::spawn_ray(hit.point.position, bsdf.normal(), s.dir);
    }
    AovSample {
        albedo: out.albedo * weight,
        normal: out.normal * weight,
        depth: out.depth * weight,
        position: out.position * weight,
    }
}

/// Adds the channels `aovs` need to `acc` (none for `variance`).
pub fn add_channels(acc: &mut Accumulator, aovs: &[Aov]) {
    for aov in aovs {
        if let Some(name) = aov.accumulator_channel() {
            acc.add_channel(name, aov.channel_names().len());
        }
    }
}

/// Runs the AOV pass for the global iterations `iterations` and adds its samples to the
/// channels of `aovs` in `acc` (added if missing). The caller passes the iterations the
/// radiance sums hold, so that the AOV images are means over the same iterations. The
/// sums are the same whatever the thread count.
pub fn accumulate(
    scene: &Scene,
    seed: u64,
    iterations: Range<u64>,
    aovs: &[Aov],
    acc: &mut Accumulator,
) {
    add_channels(acc, aovs);
    let w = scene.camera.width as usize;
    let h = scene.camera.height as usize;
    let wants = |a: Aov| aovs.contains(&a);
    let mut samples = vec![AovSample::default(); w * h];
    for iteration in iterations {
        if aovs
            .iter()
            .any(|a| a.accumulator_channel().is_some() && *a != Aov::Samples)
        {
            samples.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
                for (x, s) in row.iter_mut().enumerate() {
                    *s = sample_pixel(scene, seed, iteration, x as u32, y as u32);
                }
            });
        }
        let add = |acc: &mut Accumulator, name: &str, value: &dyn Fn(&AovSample) -> [f32; 3]| {
            let Some(c) = acc.channel_mut(name) else {
                return;
            };
            let k = c.components;
            for (sums, s) in c.data.chunks_exact_mut(k).zip(&samples) {
                for (sum, v) in sums.iter_mut().zip(value(s)) {
                    // A non-finite value (a broken material's albedo) would spoil the
                    // pixel's sum and the state holding it: it counts 0, as the
                    // radiance's dropped estimates do.
                    sum.add(if v.is_finite() { f64::from(v) } else { 0.0 });
                }
            }
        };
        if wants(Aov::Albedo) {
            add(acc, "aov.albedo", &|s| s.albedo.to_array());
        }
        if wants(Aov::Normal) {
            add(acc, "aov.normal", &|s| s.normal.to_array());
        }
        if wants(Aov::Depth) {
            add(acc, "aov.depth", &|s| [s.depth, 0.0, 0.0]);
        }
        if wants(Aov::Position) {
            add(acc, "aov.position", &|s| s.position.to_array());
        }
        if wants(Aov::Samples) {
            add(acc, "aov.samples", &|_| [1.0, 0.0, 0.0]);
        }
    }
}

/// The image of `aov` from `acc`: the mean over its iterations (the count for `samples`,
/// the variance of the mean for `variance`). `None` when `acc` lacks its channel.
pub fn layer(acc: &Accumulator, aov: Aov) -> Option<Layer> {
    let channels: Vec<String> = aov.channel_names().iter().map(|c| c.to_string()).collect();
    let data: Vec<f32> = match aov.accumulator_channel() {
        None => acc
            .variance_of_mean()
            .data
            .iter()
            .flat_map(|p| p.to_array())
            .collect(),
        Some(name) => {
            let c = acc.channel(name)?;
            let inv = match (aov, acc.iterations()) {
                (Aov::Samples, _) | (_, 0) => 1.0,
                (_, n) => 1.0 / n as f64,
            };
            c.data.iter().map(|s| (s.value() * inv) as f32).collect()
        }
    };
    Some(Layer {
        name: aov.name().to_string(),
        channels,
        width: acc.width,
        height: acc.height,
        data,
    })
}

/// The warning to print when the `variance` layer of `aovs` has values clamped to f32's
/// largest value ([`Accumulator::clamped_variances`]); `None` when it has none.
pub fn clamped_variance_warning(acc: &Accumulator, aovs: &[Aov]) -> Option<String> {
    if !aovs.contains(&Aov::Variance) {
        return None;
    }
    match acc.clamped_variances() {
        0 => None,
        n => Some(format!(
            "the variance of {n} pixel channels is beyond f32's largest value and clamped to it ({:e}) in the variance layer",
            f32::MAX
        )),
    }
}

/// The layers of `aovs` from `acc` (those whose channels it has).
pub fn layers(acc: &Accumulator, aovs: &[Aov]) -> Vec<Layer> {
    aovs.iter().filter_map(|&a| layer(acc, a)).collect()
}

/// A three-component layer as an RGB image (for a denoiser's albedo and normal inputs).
pub fn layer_image(layer: &Layer) -> Option<Image> {
    if layer.channels.len() != 3 {
        return None;
    }
    let data = layer
        .data
        .chunks_exact(3)
        .map(|c| Rgb::new(c[0], c[1], c[2]))
        .collect();
    Some(Image {
        width: layer.width,
        height: layer.height,
        data,
    })
}

/// The image's mean relative standard error: the mean, over the colour channels of every
/// pixel whose mean in that channel is positive, of the standard error of the mean
/// (the square root of the variance of [`Accumulator::variance_of_mean`], in f64 and not
/// clamped) divided by the mean. `None` below two iterations (no spread to estimate from)
/// or when no channel is positive.
pub fn mean_relative_standard_error(acc: &Accumulator) -> Option<f64> {
    if acc.iterations() < 2 {
        return None;
    }
    let mean = acc.image();
    let mut sum = 0.0f64;
    let mut count = 0u64;
    for (m, v) in mean.data.iter().zip(acc.variances()) {
        for (m, v) in m.to_array().into_iter().zip(v) {
            if m > 0.0 && m.is_finite() {
                sum += v.sqrt() / f64::from(m);
                count += 1;
            }
        }
    }
    (count > 0).then(|| sum / count as f64)
}

/// The sums of one channel (for tests that check merging).
pub fn channel_sums(acc: &Accumulator, aov: Aov) -> Option<&[Sum]> {
    Some(&acc.channel(aov.accumulator_channel()?)?.data)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Projection;
    use crate::scene::{CameraSettings, SceneSpec};

    #[test]
    fn the_aov_stream_differs_from_the_integrators() {
        use crate::transport::streams;
        for s in [streams::CAMERA, streams::LIGHT, streams::LIGHT_INITIAL] {
            assert_ne!(s, AOV_STREAM);
        }
    }

    #[test]
    fn lists_parse_and_bad_names_are_refused() {
        assert_eq!(
            Aov::parse_list("albedo, normal,samples").unwrap(),
            [Aov::Albedo, Aov::Normal, Aov::Samples]
        );
        let all = Aov::parse_list("albedo,normal,depth,position,variance,samples").unwrap();
        assert_eq!(all, Aov::ALL);
        let e = Aov::parse_list("albedo,colour").unwrap_err().to_string();
        assert!(
            e.contains("'colour'") && e.contains("albedo, normal"),
            "{e}"
        );
        assert!(Aov::parse_list("depth,depth").is_err());
        assert!(Aov::parse_list("").is_err());
    }

    /// The same sums whatever the thread count; two disjoint ranges merge to the whole.
    #[test]
    fn sums_are_deterministic_and_merge() {
        let cam = CameraSettings {
            width: 12,
            height: 9,
            projection: Projection::Perspective,
        };
        let scene = SceneSpec::parse("cornell").unwrap().build(cam).unwrap();
        let run = |range: Range<u64>, threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut acc = Accumulator::new(12, 9);
            pool.install(|| accumulate(&scene, 7, range, &Aov::ALL, &mut acc));
            acc
        };
        let whole = run(0..4, 1);
        assert_eq!(whole, run(0..4, 3));
        let mut parts = run(2..4, 2);
        parts.merge(&run(0..2, 1)).unwrap();
        for aov in Aov::ALL {
            if let (Some(a), Some(b)) = (channel_sums(&parts, aov), channel_sums(&whole, aov)) {
                let same = a.iter().zip(b).all(|(x, y)| x.value() == y.value());
                assert!(same, "{aov:?}");
            }
        }
        let samples = layer(&whole, Aov::Samples).unwrap();
        assert!(samples.data.iter().all(|&n| n == 4.0));
    }
}
