//! Where merging radii come from [tech. rep. 6.1].
//!
//! Every mode follows the same schedule over iterations: an initial radius `r_0` that
//! shrinks as `r_i = r_0 / (i + 1)^((1 - alpha) / 2)` (the progressive photon mapping
//! reduction [tech. rep. (17)] in SmallVCM's form). What differs is `r_0`, and whether one
//! radius serves the whole iteration:
//!
//! - [`RadiusMode::Scene`]: one radius per iteration, `radius_factor` times the radius of
//!   the scene's bounding sphere (SmallVCM's rule; the built-in presets use it, so that
//!   their images can be compared with SmallVCM's).
//! - [`RadiusMode::Camera`] (scene files): a radius per camera sub-path, `radius_scale`
//!   times the pixel's footprint (the width of its ray cone) at the sub-path's first
//!   non-specular vertex, clamped to a factor [`PIXEL_RADIUS_CLAMP`] around
//!   `radius_scale` times the *typical* footprint, the median over the image of the
//!   footprint at the first non-specular vertex that the camera sees
//!   ([`typical_footprint`]). Only what the camera sees sets the radius: geometry it
//!   never sees (an enclosing sphere, a huge ground triangle) changes nothing, and the
//!   blur of merging stays about a pixel wide on every scene and at every resolution.
//!   The clamp bounds the range search's cell size relative to the typical query, so
//!   that a few pixels that see far surfaces do not make every query scan large cells.
//! - [`RadiusMode::Pixel`]: the same per-sub-path footprint rule, but clamped around the
//!   scene-bound radius of [`RadiusMode::Scene`] (kept for comparisons).
//!
//! Per-sub-path radii need the radius-independent MIS quantities of [tech. rep. 6.1]
//! (`transport::mis`): a light vertex does not know which camera sub-path will merge with
//! it. A light-to-camera path (t = 1) uses the radius that a camera sub-path seeing its
//! last light vertex directly would have.

use crate::bsdf::{Bsdf, MaterialTerms, Transport};
use crate::camera::Projection;
use crate::math::rng::Rng;
use crate::math::{Vec2, Vec3};
use crate::scene::Scene;
use crate::transport::{RadiusMode, Settings};

/// Refuses a merging radius that cannot give a finite image (the command line and the
/// Python bindings check every job with it): the weights multiply the disc's area by the
/// number of light sub-paths (eta_VCM = pi r^2 n_VM, [tech. rep. (20)]), which must stay
/// finite in f32 for the largest radius a camera sub-path may use at the first iteration
/// (radii only shrink after it). Algorithms that do not merge pass.
pub fn check_merging_radius(
    scene: &Scene,
    algorithm: crate::transport::Algorithm,
    settings: &Settings,
) -> crate::error::Result<()> {
    let merges =
        crate::transport::techniques::Techniques::of(algorithm).is_some_and(|t| t.vertex_merging());
    if !merges {
        return Ok(());
    }
    let r = RadiusSchedule::new(scene, settings, || typical_footprint(scene)).max(0);
    let n_light = settings
        .light_paths
        .unwrap_or(scene.camera.width * scene.camera.height) as f32;
    let eta = std::f32::consts::PI * r * r * n_light;
    if !eta.is_finite() {
        return Err(crate::error::Error::usage(format!(
            "--radius-factor / --radius-scale: a merging radius of {r:e} in a scene of radius {:e} is too large: pi r^2 times {n_light} light sub-paths overflows",
            scene.sphere.radius
        )));
    }
    Ok(())
}

/// Factor of the per-sub-path radius clamp around the iteration's typical radius.
pub(crate) const PIXEL_RADIUS_CLAMP: f32 = 2.0;

/// Most pixels [`typical_footprint`] looks through (an evenly spaced subset of larger
/// images): enough for a stable median, a few percent of one iteration's camera rays.
const FOOTPRINT_SAMPLES: u32 = 128 * 128;

/// Most specular bounces followed to the first non-specular vertex.
const FOOTPRINT_MAX_BOUNCES: u32 = 16;

/// Smallest radius any mode gives (a zero radius would make eta_VCM zero).
const MIN_RADIUS: f32 = 1e-7;

/// The radii of one iteration.
#[derive(Clone, Copy, Debug)]
pub struct RadiusSchedule {
    pub mode: RadiusMode,
    /// The initial radius around which per-sub-path radii are clamped (and the radius of
    /// every sub-path in [`RadiusMode::Scene`]).
    pub r0: f32,
    /// Multiple of the pixel footprint (per-sub-path modes).
    pub scale: f32,
    /// Radius reduction exponent.
    pub alpha: f32,
}

impl RadiusSchedule {
    /// The schedule of `settings` on `scene`; `typical` is [`typical_footprint`] (only
    /// read in camera mode).
    pub fn new(scene: &Scene, settings: &Settings, typical: impl FnOnce() -> f32) -> Self {
        let mode = settings.radius_mode;
        let scene_r0 = settings.radius_factor * scene.sphere.radius;
        let r0 = match mode {
            RadiusMode::Scene | RadiusMode::Pixel => scene_r0,
            RadiusMode::Camera => settings.radius_scale * typical(),
        };
        RadiusSchedule {
            mode,
            r0,
            scale: settings.radius_scale,
            alpha: settings.radius_alpha,
        }
    }

    /// `r_i / r_0` = (i + 1)^(-(1 - alpha) / 2) (for the tests: [`RadiusSchedule::global`]
    /// computes it SmallVCM's way).
    #[cfg(test)]
    fn shrink(&self, iteration: u32) -> f32 {
        (iteration as f32 + 1.0).powf(-0.5 * (1.0 - self.alpha))
    }

    /// The iteration's radius: every sub-path's in scene mode, the centre of the clamp
    /// otherwise.
    pub fn global(&self, iteration: u32) -> f32 {
        // Written as SmallVCM does (a division by the power), so that scene-mode radii
        // keep their bits.
        let r = self.r0 / ((iteration as f32 + 1.0).powf(0.5 * (1.0 - self.alpha)));
        r.max(MIN_RADIUS)
    }

    /// The largest radius any sub-path of the iteration may use (the range search's
    /// build radius).
    pub fn max(&self, iteration: u32) -> f32 {
        match self.mode {
            RadiusMode::Scene => self.global(iteration),
            RadiusMode::Pixel | RadiusMode::Camera => self.global(iteration) * PIXEL_RADIUS_CLAMP,
        }
    }

    /// The radius of a camera sub-path whose pixel footprint at its first non-specular
    /// vertex is `footprint` [tech. rep. 6.1].
    pub fn path(&self, iteration: u32, footprint: f32) -> f32 {
        match self.mode {
            RadiusMode::Scene => self.global(iteration),
            RadiusMode::Pixel | RadiusMode::Camera => {
                let global = self.global(iteration);
                let shrink = global / self.r0.max(1e-30);
                let r = (self.scale * footprint)
                    .clamp(self.r0 / PIXEL_RADIUS_CLAMP, self.r0 * PIXEL_RADIUS_CLAMP);
                (r * shrink).clamp(global / PIXEL_RADIUS_CLAMP, global * PIXEL_RADIUS_CLAMP)
            }
        }
    }

    /// True when every sub-path has the iteration's radius.
    pub fn is_global(&self) -> bool {
        self.mode == RadiusMode::Scene
    }
}

/// Width of a pixel's ray cone after `distance` units along a ray that left the camera in
/// direction `primary_dir`.
pub fn footprint(scene: &Scene, primary_dir: Vec3, distance: f32) -> f32 {
    let cam = &scene.camera;
    match cam.projection {
        Projection::Perspective => distance / cam.pdf_w(primary_dir).max(1e-30).sqrt(),
        Projection::Orthographic => cam.pixel_size,
    }
}

/// The median, over (a regular subset of) the image's pixels, of the pixel footprint at
/// the first vertex with a non-specular, non-black part that the ray through the pixel's
/// centre reaches, following specular bounces (sampled with a fixed random stream per
/// pixel). Pixels that see nothing of the kind (the sky, black emitters) do not count.
/// When no pixel sees anything, the footprint a sphere around the scene would have.
///
/// Deterministic: it depends on the scene and camera only.
pub fn typical_footprint(scene: &Scene) -> f32 {
    use rayon::prelude::*;
    let cam = &scene.camera;
    let (w, h) = (cam.width.max(1), cam.height.max(1));
    let pixels = w as u64 * h as u64;
    // Every `stride`-th pixel along both axes.
    let stride = ((pixels as f64 / FOOTPRINT_SAMPLES as f64).sqrt().ceil() as u32).max(1);
    let (nx, ny) = (w.div_ceil(stride), h.div_ceil(stride));
    let terms: Vec<MaterialTerms> = scene.materials.iter().map(MaterialTerms::of).collect();
    let mut samples: Vec<f32> = (0..nx * ny)
        .into_par_iter()
        .with_min_len(256)
        .filter_map(|k| {
            let (x, y) = ((k % nx) * stride, (k / nx) * stride);
            first_footprint(scene, &terms, x, y)
        })
        .collect();
    if samples.is_empty() {
        // Nothing visible to merge on: any radius serves; one of the scene's size.
        return footprint(
            scene,
            cam.forward,
            (scene.sphere.center - cam.position).length() + scene.sphere.radius,
        );
    }
    let mid = samples.len() / 2;
    let (_, median, _) = samples.select_nth_unstable_by(mid, f32::total_cmp);
    *median
}

/// The footprint at the first non-specular, non-black vertex of pixel `(x, y)`'s central
/// ray, if it reaches one.
fn first_footprint(scene: &Scene, terms: &[MaterialTerms], x: u32, y: u32) -> Option<f32> {
    let cam = &scene.camera;
    let mut rng = Rng::new(0x005A_D105, x as u64, y as u64);
    let primary = cam.generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
    let mut ray = primary;
    let mut distance = 0.0f32;
    for _ in 0..=FOOTPRINT_MAX_BOUNCES {
        let hit = scene.intersect(&ray)?;
        distance += hit.t;
        let m = hit.material as usize;
        let bsdf = Bsdf::at_with(
            &scene.materials[m],
            &terms[m],
            ray.dir,
            &hit.shading(),
            Transport::Radiance,
        )?;
        // `is_delta` is also true for black materials: nothing is merged there.
        if !bsdf.is_delta() {
            let f = footprint(scene, primary.dir, distance);
            return (f.is_finite() && f > 0.0).then_some(f);
        }
        let s = bsdf.sample(rng.next_vec3())?;
        ray = Scene::spawn_ray(hit.point.position, hit.point.normal, s.dir);
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{CameraSettings, SceneSpec};

    fn scene(name: &str, w: u32, h: u32) -> Scene {
        SceneSpec::parse(name)
            .unwrap()
            .build(CameraSettings {
                width: w,
                height: h,
                projection: Projection::Perspective,
            })
            .unwrap()
    }

    #[test]
    fn scene_mode_keeps_smallvcm_radii() {
        let s = scene("smallvcm-1", 32, 32);
        let settings = Settings::default();
        let r = RadiusSchedule::new(&s, &settings, || unreachable!());
        for i in [0u32, 1, 7, 100] {
            let expected = settings.radius_factor * s.sphere.radius
                / ((i as f32 + 1.0).powf(0.5 * (1.0 - settings.radius_alpha)));
            assert_eq!(r.global(i), expected);
            assert_eq!(r.path(i, 123.0), expected);
            assert_eq!(r.max(i), expected);
        }
    }

    #[test]
    fn camera_mode_follows_the_footprint_within_the_clamp() {
        let s = scene("cornell", 64, 48);
        let settings = Settings {
            radius_mode: RadiusMode::Camera,
            radius_scale: 1.5,
            ..Settings::default()
        };
        let typical = typical_footprint(&s);
        assert!(typical > 0.0 && typical.is_finite());
        let r = RadiusSchedule::new(&s, &settings, || typical);
        assert_eq!(r.r0, 1.5 * typical);
        for i in [0u32, 9] {
            let shrink = r.shrink(i);
            let g = r.global(i);
            assert!((g / (r.r0 * shrink) - 1.0).abs() < 1e-5);
            // Within the clamp: proportional to the footprint.
            let a = r.path(i, typical);
            let b = r.path(i, 1.5 * typical);
            assert!((b / a - 1.5).abs() < 1e-5, "{a} {b}");
            // Beyond it: clamped, never above the build radius.
            assert_eq!(r.path(i, 100.0 * typical), r.max(i));
            assert!((r.path(i, 0.001 * typical) - g / PIXEL_RADIUS_CLAMP).abs() <= 1e-6 * g);
        }
    }

    #[test]
    fn typical_footprint_is_a_pixel_wide_and_scales_with_resolution() {
        // The Cornell box seen at 64 and 128 pixels wide: the walls are the same distance
        // away, a pixel is half as wide.
        let a = typical_footprint(&scene("cornell", 64, 64));
        let b = typical_footprint(&scene("cornell", 128, 128));
        assert!((a / b - 2.0).abs() < 0.1, "{a} {b}");
        // A pixel's footprint at distance d is d * (2 tan(fov/2) / width); the walls of
        // the box are a few units away from the camera.
        let s = scene("cornell", 64, 64);
        let at_camera_distance = footprint(&s, s.camera.forward, 1.0);
        let distance = a / at_camera_distance;
        assert!(distance > 0.5 * s.sphere.radius && distance < 4.0 * s.sphere.radius);
    }
}
