//! The readable form of [`super::trace`] and [`super::transmit`]: one closest-hit query
//! per boundary, each restarting from the boundary just crossed. The fast forms find all
//! boundaries before the stopping surface in one traversal; a test checks both agree.

use super::*;

/// Whether material `m` of a hit without emission is an invisible boundary.
#[inline]
fn is_boundary(scene: &Scene, hit: &Intersection) -> bool {
    hit.light.is_none() && scene.materials[hit.material as usize].is_null()
}

/// Samples a walk's segment from `ray` (its origin already off the surface of the
/// vertex at `from`), in `medium`: free flights in each medium, crossing boundaries.
/// The runs' lengths (and the distance) are measured between the points on the
/// boundaries, not from the offset origins, so that both directions of a segment give
/// its pdfs the same lengths.
pub fn trace_restarting(
    scene: &Scene,
    mut ray: Ray,
    from: Vec3,
    mut medium: Option<u32>,
    rng: &mut Rng,
) -> Traced {
    let mut pdfs = SegmentPdfs::default();
    let mut weight = Rgb::ONE;
    let mut last = from;
    for _ in 0..=MAX_CROSSINGS {
        let hit = scene.intersect(&ray);
        let t_max = hit.map_or(f32::INFINITY, |h| h.t);
        match medium {
            Some(m) => {
                let med = &scene.media.media[m as usize];
                let flight = med.sample_flight(ray.origin, ray.dir, t_max, rng);
                weight *= flight.weight;
                if let Some(point) = flight.scatter {
                    let position = ray.at(flight.t);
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
            None => pdfs.push(Rgb::ZERO, t_max),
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
        if let (true, Some(tr)) = (is_boundary(scene, &h), scene.transition(h.material)) {
            medium = tr.towards(ray.dir, h.point.normal);
            last = h.point.position;
            ray = Scene::spawn_ray(h.point.position, h.point.normal, ray.dir);
            continue;
        }
        return Traced {
            arrival: Arrival::Surface(h),
            dist: (h.point.position - from).length(),
            weight,
            pdfs,
            medium,
        };
    }
    Traced {
        arrival: Arrival::Escaped,
        dist: f32::INFINITY,
        weight: Rgb::ZERO,
        pdfs,
        medium,
    }
}

/// A connection from `p` (geometric normal `n`, zero at a medium point) along unit `dir`
/// over `distance` (infinite towards lights at infinity), starting in `medium`: `None`
/// when a surface other than a boundary blocks it, otherwise its transmittance (an
/// unbiased estimate in tracked media) and its runs.
pub fn transmit_restarting(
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
    let mut origin = crate::geometry::offset_origin(p, n, dir);
    // Runs are measured between the points on the boundaries (see `trace`).
    let mut last = p;
    for _ in 0..=MAX_CROSSINGS {
        // As `Scene::occluded`: the ray re-aimed at the far end from the offset origin,
        // stopping short of the surface the far end lies on.
        let (ray, t_max) = if distance.is_finite() {
            let to_far = far - origin;
            let d = to_far.length();
            if !(d > 0.0) {
                return Some((tr, pdfs));
            }
            (
                Ray::new(origin, to_far * (1.0 / d)),
                (d * (1.0 - 1e-4) - offset_scale(far), d),
            )
        } else {
            (Ray::new(origin, dir), (f32::INFINITY, f32::INFINITY))
        };
        let (reach, run) = t_max;
        let hit = scene.intersect(&ray).filter(|h| h.t < reach);
        let t = hit.map_or(run, |h| h.t);
        let length = match (hit, distance.is_finite()) {
            (Some(h), _) => (h.point.position - last).length(),
            (None, true) => (far - last).length(),
            (None, false) => f32::INFINITY,
        };
        match medium {
            Some(m) => {
                let med = &scene.media.media[m as usize];
                tr *= med.transmittance(ray.origin, ray.dir, t, rng);
                pdfs.push(med.mis_sigma(), length);
            }
            None => pdfs.push(Rgb::ZERO, length),
        }
        let Some(h) = hit else {
            return Some((tr, pdfs));
        };
        match (is_boundary(scene, &h), scene.transition(h.material)) {
            (true, Some(t)) => {
                medium = t.towards(ray.dir, h.point.normal);
                last = h.point.position;
                origin = crate::geometry::offset_origin(h.point.position, h.point.normal, dir);
            }
            _ => return None,
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::Material;
    use crate::camera::Projection;
    use crate::geometry::crossings::CROSSINGS_BATCH;
    use crate::geometry::{Primitive, Shape};
    use crate::medium::{DistancePdf, Homogeneous, Medium, Phase, SceneMedia, Transition};
    use crate::scene::{CameraSettings, SceneSpec};

    /// The default box holding `n` concentric `null` spheres that alternate between two
    /// media (more than one query's batch of boundaries along a ray from the centre).
    fn onion(n: usize) -> Scene {
        let base = SceneSpec::parse("cornell")
            .unwrap()
            .build(CameraSettings {
                width: 8,
                height: 8,
                projection: Projection::Perspective,
            })
            .unwrap();
        let mut primitives = base.primitives.clone();
        let mut materials = base.materials.clone();
        let mut transitions = vec![None; materials.len()];
        for k in 0..n {
            primitives.push(Primitive {
                shape: Shape::Sphere {
                    center: CENTRE,
                    radius: 0.05 + 0.04 * k as f32,
                },
                material: materials.len() as u32,
                light: None,
            });
            materials.push(Material::null());
            transitions.push(Some(Transition {
                interior: Some((k % 2) as u32),
                exterior: (k + 1 < n).then_some(((k + 1) % 2) as u32),
            }));
        }
        let fog = |s: u32| {
            let h = Homogeneous::new(sigma(s), Rgb::splat(0.8), Phase::Isotropic);
            Medium::Homogeneous(h.unwrap())
        };
        Scene::new(
            "onion".into(),
            primitives,
            materials,
            base.lights.clone(),
            base.camera.clone(),
        )
        .unwrap()
        .with_media(SceneMedia {
            media: vec![fog(0), fog(1)],
            transitions,
            camera: None,
            ambient: None,
            lights: Vec::new(),
        })
        .unwrap()
    }

    const CENTRE: Vec3 = Vec3::new(0.02, -0.01, 0.03);

    /// The onion's extinction per medium.
    fn sigma(m: u32) -> Rgb {
        let s = [0.7, 2.5][m as usize];
        Rgb::new(s, 0.5 * s, 2.0 * s)
    }

    /// Beer-Lambert along the segment from `p` to `q` through the onion of `n` shells,
    /// from the analytic crossings of the segment with every sphere, and the probability
    /// that a free flight passes every run.
    fn onion_transmittance(n: usize, p: Vec3, q: Vec3) -> (Rgb, f32) {
        let radius = |k: usize| 0.05 + 0.04 * k as f32;
        let d = q - p;
        let len = d.length();
        let dir = d / len;
        let mut ts = vec![0.0f32, len];
        for k in 0..n {
            let o = p - CENTRE;
            let b = o.dot(dir);
            let disc = b * b - (o.length_squared() - radius(k) * radius(k));
            if disc > 0.0 {
                for t in [-b - disc.sqrt(), -b + disc.sqrt()] {
                    if t > 0.0 && t < len {
                        ts.push(t);
                    }
                }
            }
        }
        ts.sort_by(f32::total_cmp);
        let mut optical = Rgb::ZERO;
        let mut pass = 1.0;
        for w in ts.windows(2) {
            let mid = p + dir * (0.5 * (w[0] + w[1]));
            let r = (mid - CENTRE).length();
            if let Some(k) = (0..n).find(|&k| r < radius(k)) {
                let s = sigma((k % 2) as u32);
                optical += s * (w[1] - w[0]);
                pass *= DistancePdf::pass(s, w[1] - w[0]);
            }
        }
        (
            Rgb::new((-optical.x).exp(), (-optical.y).exp(), (-optical.z).exp()),
            pass,
        )
    }

    fn close_to(a: f32, b: f32, rel: f32) -> bool {
        a == b || (a - b).abs() <= rel * a.abs().max(b.abs()) + 1e-6
    }

    /// Transmittances whose optical depths agree within `rel` of the depth.
    fn depth_close(a: Rgb, b: Rgb, rel: f32) -> bool {
        (0..3).all(|c| close_to(-a[c].ln(), -b[c].ln(), rel))
    }

    fn close3(a: Rgb, b: Rgb, rel: f32) -> bool {
        close_to(a.x, b.x, rel) && close_to(a.y, b.y, rel) && close_to(a.z, b.z, rel)
    }

    fn point(rng: &mut Rng) -> Vec3 {
        (rng.next_vec3() * 2.0 - Vec3::ONE) * 0.95
    }

    /// Connections through up to 42 boundaries: the fast form is Beer-Lambert along the
    /// exact runs, on every ray; the restarting form loses an offset (1e-4 of the scale)
    /// per boundary, a few per cent of the optical depth over 42, and more where a grazing
    /// ray meets a shell twice: it agrees on nearly every ray.
    #[test]
    fn one_traversal_transmits_as_one_query_per_boundary() {
        let n = CROSSINGS_BATCH + 5;
        let scene = onion(n);
        assert!(scene.has_boundaries());
        let mut rng = Rng::new(3, 1, 0);
        let (mut open, mut crossing_many, mut slow_off) = (0, 0, 0u32);
        for i in 0..4000 {
            let p = point(&mut rng);
            // Every fourth connection ends at the centre: through every shell.
            let q = if i % 4 == 0 { CENTRE } else { point(&mut rng) };
            let d = (q - p).length();
            let dir = (q - p) / d;
            let medium = medium_at(&scene, p, Vec3::ZERO, dir);
            let mut r1 = Rng::new(9, i, 0);
            let mut r2 = Rng::new(9, i, 0);
            let fast = transmit(&scene, p, Vec3::ZERO, dir, d, medium, &mut r1);
            let slow = transmit_restarting(&scene, p, Vec3::ZERO, dir, d, medium, &mut r2);
            match (fast, slow) {
                (None, None) => {}
                (Some((a, pa)), Some((b, pb))) => {
                    open += 1;
                    crossing_many += (pa.runs as usize > CROSSINGS_BATCH) as usize;
                    let (exact, pass) = onion_transmittance(n, p, q);
                    // Within 1e-3: a boundary in the last 1e-4 of the segment (short of the far end,
                    // as every connection stops) leaves its sliver in the wrong medium.
                    assert!(close3(a, exact, 1e-3), "ray {i}: {a:?}, exactly {exact:?}");
                    slow_off += !depth_close(b, exact, 5e-2) as u32;
                    for (fast, slow) in [
                        (pa.forward(false), pb.forward(false)),
                        (pa.reverse(false), pb.reverse(false)),
                    ] {
                        assert!(
                            close_to(fast, pass, 1e-3),
                            "ray {i}: {fast}, exactly {pass}"
                        );
                        slow_off += !close_to(slow.ln(), pass.ln(), 5e-2) as u32;
                    }
                }
                // A grazing ray, blocked or not by a hair's breadth.
                _ => slow_off += 1,
            }
        }
        assert!(
            open > 1000 && crossing_many > 100,
            "{open} open, {crossing_many} long"
        );
        // The restarting form's offsets add up, and grazing rays re-meet a shell.
        assert!(
            slow_off * 50 < open,
            "restarting form off on {slow_off} of {open}"
        );
    }

    /// Free flights through the same: with the same random numbers, the two forms end in
    /// the same place but where a sampled distance falls within the restarting form's
    /// lost offsets.
    #[test]
    fn one_traversal_traces_as_one_query_per_boundary() {
        let scene = onion(CROSSINGS_BATCH + 5);
        let mut rng = Rng::new(4, 1, 0);
        let (mut media_vertices, mut differ) = (0, 0);
        let rays = 4000;
        for i in 0..rays {
            let p = if i % 2 == 0 { CENTRE } else { point(&mut rng) };
            let dir = crate::math::sampling::uniform_sphere(rng.next_vec2()).0;
            let medium = medium_at(&scene, p, Vec3::ZERO, dir);
            let ray = Ray::new(p, dir);
            let a = trace(&scene, ray, p, medium, &mut Rng::new(11, i as u64, 0));
            let b = trace_restarting(&scene, ray, p, medium, &mut Rng::new(11, i as u64, 0));
            let kind = |t: &Traced| match t.arrival {
                Arrival::Surface(h) => (0, h.material),
                Arrival::Medium { .. } => (1, 0),
                Arrival::Escaped => (2, 0),
            };
            media_vertices += (kind(&a).0 == 1) as u32;
            let (fa, fb) = (
                a.pdfs.forward(kind(&a).0 == 1),
                b.pdfs.forward(kind(&b).0 == 1),
            );
            let same = kind(&a) == kind(&b)
                && a.medium == b.medium
                && close_to(a.dist, b.dist, 1e-2)
                && close3(a.weight, b.weight, 1e-1)
                && close_to(fa.ln(), fb.ln(), 5e-2);
            differ += !same as u32;
        }
        assert!(media_vertices > 1000, "{media_vertices}");
        assert!(differ * 50 < rays, "{differ} of {rays} rays end elsewhere");
    }
}
