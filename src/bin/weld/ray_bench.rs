//! `weld bench SCENE --rays`: ray casting alone, on a fixed set of rays, through Weld's
//! BVH and (built with `--features embree`) through Embree 3, so that the two rates are
//! measured on the same rays and triangles.
//!
//! The rays: for every pixel, the camera ray; from its hit, a cosine-distributed bounce
//! (closest-hit queries, like a path's); and a shadow segment from the camera ray's hit
//! to the bounce's hit of a pixel a quarter of the image away (like a vertex connection;
//! bounded, any-hit). Only the scene's triangles take part (spheres are left out: Embree's
//! wrapper has no analytic spheres), so both backends see the same geometry.

use std::time::Instant;

use rayon::prelude::*;

use weld::error::Result;
use weld::geometry::bvh::Bvh;
use weld::geometry::{offset_origin, Ray, Shape};
use weld::math::rng::Rng;
use weld::math::sampling::cos_hemisphere;
use weld::math::{Frame, Vec2, Vec3};
use weld::scene::Scene;

/// Timed repetitions of each query set; the median is reported.
const REPETITIONS: usize = 3;

/// The fixed ray sets of a scene.
pub struct RaySet {
    /// Closest-hit rays (camera rays, then bounces).
    pub closest: Vec<Ray>,
    /// Shadow segments: ray and its far end's distance.
    pub shadow: Vec<(Ray, f32)>,
}

/// The scene's triangles.
pub fn triangles(scene: &Scene) -> Vec<[Vec3; 3]> {
    scene
        .primitives
        .iter()
        .filter_map(|p| match p.shape {
            Shape::Triangle { a, b, c } => Some([a, b, c]),
            Shape::Sphere { .. } | Shape::Disk { .. } | Shape::Cylinder { .. } => None,
        })
        .collect()
}

/// A camera ray's hit and its bounce.
#[derive(Clone, Copy)]
struct FirstHit {
    point: Vec3,
    /// The normal on the side the camera ray arrived from.
    normal: Vec3,
    bounce: Ray,
    /// Where the bounce hits, if it does.
    end: Option<Vec3>,
}

/// The rays described in the module documentation, traced through `bvh` to place them.
pub fn ray_set(scene: &Scene, bvh: &Bvh, shapes: &[Shape], seed: u64) -> RaySet {
    let cam = &scene.camera;
    let n = (cam.width * cam.height) as usize;
    let per_pixel: Vec<(Ray, Option<FirstHit>)> = (0..n)
        .into_par_iter()
        .map(|i| {
            let mut rng = Rng::new(seed, 0, i as u64);
            let (x, y) = (i as u32 % cam.width, i as u32 / cam.width);
            let primary = cam.generate_ray(Vec2::new(x as f32, y as f32) + rng.next_vec2());
            let Some(h) = bvh.intersect(&primary, f32::INFINITY) else {
                return (primary, None);
            };
            let point = primary.at(h.t);
            let mut normal = shapes[h.prim as usize].surface_point(&primary, h.t).normal;
            if normal.dot(primary.dir) > 0.0 {
                normal = -normal;
            }
            let dir = Frame::from_z(normal).to_world(cos_hemisphere(rng.next_vec2()).0);
            let bounce = Ray::new(offset_origin(point, normal, dir), dir);
            let end = bvh
                .intersect(&bounce, f32::INFINITY)
                .map(|b| bounce.at(b.t));
            let hit = FirstHit {
                point,
                normal,
                bounce,
                end,
            };
            (primary, Some(hit))
        })
        .collect();
    let mut closest: Vec<Ray> = per_pixel.iter().map(|(r, _)| *r).collect();
    closest.extend(per_pixel.iter().filter_map(|(_, h)| h.map(|h| h.bounce)));
    let shadow = (0..n)
        .filter_map(|i| {
            let from = per_pixel[i].1?;
            let end = per_pixel[(i + n / 4) % n].1?.end?;
            // Offset from the surface towards the far end, then aimed at it from there.
            let origin = offset_origin(from.point, from.normal, end - from.point);
            let to = end - origin;
            let d = to.length();
            let t_max = d * (1.0 - 1e-4);
            (t_max > 0.0).then(|| (Ray::new(origin, to / d), t_max))
        })
        .collect();
    RaySet { closest, shadow }
}

/// Median seconds of `REPETITIONS` runs of `f`.
fn median_seconds(mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..REPETITIONS)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

/// Rays per second of closest-hit and shadow queries through `closest` and `occluded`,
/// with the number of closest hits and of blocked segments (printed, so that the backends'
/// answers can be compared as well as their rates).
fn rates(
    set: &RaySet,
    closest: impl Fn(&Ray) -> bool + Sync,
    occluded: impl Fn(&Ray, f32) -> bool + Sync,
) -> (f64, f64, usize, usize) {
    let mut hits = 0;
    let tc = median_seconds(|| hits = set.closest.par_iter().filter(|r| closest(r)).count());
    let mut blocked = 0;
    let ts = median_seconds(|| {
        blocked = set
            .shadow
            .par_iter()
            .filter(|(r, t)| occluded(r, *t))
            .count();
    });
    (
        set.closest.len() as f64 / tc,
        set.shadow.len() as f64 / ts,
        hits,
        blocked,
    )
}

/// Prints the figures, one `name value unit` line each.
pub fn run(scene: &Scene, threads: usize) -> Result<()> {
    let tris = triangles(scene);
    let shapes: Vec<Shape> = tris
        .iter()
        .map(|t| Shape::Triangle {
            a: t[0],
            b: t[1],
            c: t[2],
        })
        .collect();
    let t0 = Instant::now();
    let bvh = Bvh::build(&shapes);
    let build = t0.elapsed().as_secs_f64();
    let set = ray_set(scene, &bvh, &shapes, 7);
    println!("scene {} -", scene.name);
    println!("threads {} -", threads);
    println!("triangles {} count", tris.len());
    println!("closest_hit_rays {} count", set.closest.len());
    println!("shadow_rays {} count", set.shadow.len());
    println!("weld_bvh_build {:.4} s", build);
    let (c, s, hits, blocked) = rates(
        &set,
        |r| bvh.intersect(r, f32::INFINITY).is_some(),
        |r, t| bvh.occluded(r, t),
    );
    println!("weld_closest_hit_rays_per_second {:.0} rays/s", c);
    println!("weld_shadow_rays_per_second {:.0} rays/s", s);
    println!("weld_closest_hits {} count", hits);
    println!("weld_shadow_blocked {} count", blocked);
    embree_rates(&tris, &set);
    Ok(())
}

#[cfg(feature = "embree")]
fn embree_rates(tris: &[[Vec3; 3]], set: &RaySet) {
    let t0 = Instant::now();
    weld::geometry::embree::with_triangles(tris, |e| {
        println!("embree_backend present -");
        println!("embree_build {:.4} s", t0.elapsed().as_secs_f64());
        let (c, s, hits, blocked) = rates(
            set,
            |r| e.intersect(r, f32::INFINITY).is_some(),
            |r, t| e.occluded(r, t),
        );
        println!("embree_closest_hit_rays_per_second {:.0} rays/s", c);
        println!("embree_shadow_rays_per_second {:.0} rays/s", s);
        println!("embree_closest_hits {} count", hits);
        println!("embree_shadow_blocked {} count", blocked);
    });
}

#[cfg(not(feature = "embree"))]
fn embree_rates(_: &[[Vec3; 3]], _: &RaySet) {
    println!("embree_backend absent -");
    eprintln!("(Embree 3: cargo build --release --features embree, with libembree-dev)");
}

#[cfg(test)]
mod tests {
    use super::*;
    use weld::camera::Projection;
    use weld::scene::{CameraSettings, SceneSpec};

    /// The ray set of a SmallVCM box: a camera ray and a bounce per pixel (the box fills
    /// the image), the same for the same seed, and segments whose far ends are reached
    /// (the BVH says unblocked for most: only the walls and the light fixture are
    /// triangles, and no segment between two points inside the box crosses a wall).
    #[test]
    fn ray_set_of_the_box() {
        let cam = CameraSettings {
            width: 32,
            height: 32,
            projection: Projection::Perspective,
        };
        let scene = SceneSpec::parse("smallvcm-1").unwrap().build(cam).unwrap();
        let tris = triangles(&scene);
        assert_eq!(tris.len(), 20);
        let shapes: Vec<Shape> = tris
            .iter()
            .map(|t| Shape::Triangle {
                a: t[0],
                b: t[1],
                c: t[2],
            })
            .collect();
        let bvh = Bvh::build(&shapes);
        let a = ray_set(&scene, &bvh, &shapes, 3);
        let b = ray_set(&scene, &bvh, &shapes, 3);
        assert_eq!(a.closest.len(), 2 * 1024);
        let key = |s: &RaySet| -> Vec<(Vec3, Vec3)> {
            s.closest.iter().map(|r| (r.origin, r.dir)).collect()
        };
        assert_eq!(key(&a), key(&b));
        // A segment needs its pixel's bounce partner to hit: bounces that leave through the
        // open front have no far end (a fifth of them here).
        assert!(a.shadow.len() > 700, "{}", a.shadow.len());
        let blocked = a.shadow.iter().filter(|(r, t)| bvh.occluded(r, *t)).count();
        assert!(
            blocked < a.shadow.len() / 10,
            "{blocked} of {}",
            a.shadow.len()
        );
    }
}
