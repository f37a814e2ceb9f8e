//! Explicit densities, re-derived from the spec: lobe selection and scattering pdfs at a
//! vertex, the lights' emission and direct pdfs, and the merging radius of a path.

use crate::bsdf::{fresnel_conductor, fresnel_dielectric, Material, MicrofacetKind, Transport};
use crate::camera::Projection;
use crate::light::Light;
use crate::math::{luminance, max_channel, Frame, Rgb, Vec3, EPS_COSINE};
use crate::scene::Scene;
use crate::transport::vcm::Iteration;

use super::{FullPath, Ov, Seg};

/// Lobes in the order the oracle indexes them.
pub(super) const DIFFUSE: usize = 0;
pub(super) const PHONG: usize = 1;
pub(super) const GLOSSY: usize = 2;
pub(super) const REFLECT: usize = 3;
pub(super) const REFRACT: usize = 4;

/// Lobe selection probabilities (diffuse, Phong, microfacet, mirror reflection, smooth
/// refraction) and Russian-roulette continuation, re-derived from the spec (and for the
/// microfacet lobe from `bsdf/microfacet.rs`'s documented rule, not from its code) for a walk whose
/// fixed direction makes signed cosine `cos_fix` with the (front-facing) normal.
///
/// Albedos: diffuse `lum(diffuse)`, times the coat transmission `1 - F_coat(|cos_fix|)`
/// for a rough plastic; Phong `lum(phong)`; microfacet `lum(specular F_c(|cos_fix|))` for a
/// conductor, `lum(specular) F_coat(|cos_fix|)` for a plastic's coat and
/// `lum(specular) F(cos_fix) + 1 - F(cos_fix)` for a rough dielectric; mirror
/// `F lum(mirror)`; refraction `1 - F`. Continuation: the maximum channel of the reflected
/// albedos (the microfacet reflectance counted like the mirror's) plus the transmitted
/// ones, clamped to 1. A mask of opacity alpha multiplies all of these by alpha and adds
/// 1 - alpha to the refraction (its straight pass-through) and to the continuation.
pub(super) fn lobes(m: &Material, cos_fix: f32) -> ([f32; 5], f32) {
    if let Some(exact) = super::exact::exact_lobes(m, cos_fix) {
        return exact;
    }
    let f = fresnel_dielectric(cos_fix, m.ior);
    let refr = if m.ior.is_some() { 1.0 - f } else { 0.0 };
    let (mf_reflect, mf_transmit, coat) = match &m.rough {
        None => (Rgb::ZERO, 0.0, 1.0),
        Some(mf) => {
            let c = cos_fix.abs();
            match mf.kind {
                MicrofacetKind::Conductor { eta, k } => (
                    mf.specular
                        * Rgb::new(
                            fresnel_conductor(c, eta.x, k.x),
                            fresnel_conductor(c, eta.y, k.y),
                            fresnel_conductor(c, eta.z, k.z),
                        ),
                    0.0,
                    1.0,
                ),
                MicrofacetKind::Plastic { ior } => {
                    let fc = fresnel_dielectric(c, Some(ior));
                    (mf.specular * fc, 0.0, 1.0 - fc)
                }
                MicrofacetKind::Dielectric { ior } => {
                    let fd = fresnel_dielectric(cos_fix, Some(ior));
                    (mf.specular * fd, 1.0 - fd, 1.0)
                }
            }
        }
    };
    // A textured blend weight scales the diffuse and the specular group.
    let (wd, ws) = super::blend::weight_factors(m);
    let (diffuse, phong, mirror, mf_reflect) =
        (m.diffuse * wd, m.phong * ws, m.mirror * ws, mf_reflect * ws);
    let mut a = [0.0f32; 5];
    a[DIFFUSE] = luminance(diffuse) * coat;
    a[PHONG] = luminance(phong);
    a[GLOSSY] = luminance(mf_reflect) + mf_transmit;
    a[REFLECT] = f * luminance(mirror);
    a[REFRACT] = refr;
    // A mask scales every albedo by alpha and passes 1 - alpha straight through.
    let (alpha, pass) = super::mask::opacity(m);
    a = a.map(|x| x * alpha);
    a[REFRACT] += pass;
    let total: f32 = a.iter().sum();
    if total < 1e-9 {
        return ([0.0; 5], 0.0);
    }
    let cont = (alpha
        * (max_channel(diffuse * coat + phong + mirror * f + mf_reflect) + refr + mf_transmit)
        + pass)
        .clamp(0.0, 1.0);
    (a.map(|x| x / total), cont)
}

/// Solid-angle pdfs, without selection probability, of the non-delta lobes (diffuse,
/// Phong, microfacet) generating the local direction `gen` from the local fixed direction
/// `fix`. Diffuse and Phong are re-derived (cosine-weighted hemisphere; the normalised
/// Phong lobe around the mirror direction, front side only); the microfacet density (the
/// half-vector Jacobians, chi-square tested in `bsdf/microfacet.rs`) is shared with the renderer.
pub(super) fn lobe_pdfs(m: &Material, fix: Vec3, gen: Vec3) -> [f64; 3] {
    let mut p = [0.0f64; 3];
    if fix.z >= EPS_COSINE && gen.z >= EPS_COSINE {
        p[DIFFUSE] = gen.z as f64 / std::f64::consts::PI;
        let cos_r = Vec3::new(-fix.x, -fix.y, fix.z).dot(gen) as f64;
        if cos_r > 0.0 {
            let n = m.phong_exponent as f64;
            p[PHONG] = (n + 1.0) / (2.0 * std::f64::consts::PI) * cos_r.powf(n);
        }
    }
    if let Some(mf) = &m.rough {
        p[GLOSSY] = mf.eval(fix, gen, Transport::Radiance).1 as f64;
    }
    p
}

/// The normal a two-sided material scatters with for a walk arriving along `in_dir`.
pub(super) fn facing_normal(m: &Material, n: Vec3, in_dir: Vec3) -> Vec3 {
    if m.two_sided && n.dot(in_dir) > 0.0 {
        -n
    } else {
        n
    }
}

/// Solid-angle pdf (with Russian roulette) of a walk at vertex `x` that arrived along
/// `in_dir` (direction of travel) sampling `out_dir`: the re-derived selection
/// probabilities of the lobes seen from the fixed direction times each lobe's density.
pub(super) fn scatter_pdf_w(scene: &Scene, x: &Ov, in_dir: Vec3, out_dir: Vec3) -> f64 {
    if let Some(m) = super::media::medium_of(x) {
        return super::media::medium_scatter_pdf_w(scene, x, m, in_dir, out_dir);
    }
    let Some(mi) = x.material else { return 0.0 };
    let m = &scene.materials[mi as usize];
    let n = facing_normal(m, x.n_scatter, in_dir);
    let frame = Frame::from_z(n);
    let (fix, gen) = (frame.to_local(-in_dir), frame.to_local(out_dir));
    if fix.z.abs() < EPS_COSINE {
        return 0.0; // the walk stops at grazing directions
    }
    let (probs, cont) = lobes(m, fix.z);
    if x.delta {
        // reflection keeps the side of the fixed direction, refraction changes it
        let p = if fix.z * gen.z > 0.0 {
            probs[REFLECT]
        } else {
            probs[REFRACT]
        };
        return (p * cont) as f64;
    }
    let pdfs = lobe_pdfs(m, fix, gen);
    let sum: f64 = (0..3).map(|l| probs[l] as f64 * pdfs[l]).sum();
    sum * cont as f64
}

/// p0_connect(y0 | receiver) of a sphere light per unit area, re-derived in f64 from the
/// spec (the module documentation of `light/sphere.rs`): cone sampling, uniform in the
/// solid angle of the cap seen from a receiver outside an outward-emitting sphere, else
/// uniform on the sphere. Only which of the two applies is the renderer's decision
/// ([`crate::light::sphere::cone_of`]), so that a receiver within rounding of the
/// threshold cannot make the two disagree.
pub(super) fn sphere_connect_pdf_a(light: &Light, receiver: Vec3, point: Vec3) -> f64 {
    let Light::Sphere {
        center,
        radius,
        inward,
        ..
    } = *light
    else {
        return 0.0;
    };
    let v = |p: Vec3| glam::DVec3::new(p.x as f64, p.y as f64, p.z as f64);
    let (c, x, y) = (v(center), v(receiver), v(point));
    let r = radius as f64;
    if crate::light::sphere::cone_of(center, radius, inward, receiver).is_none() {
        return 1.0 / (4.0 * std::f64::consts::PI * r * r);
    }
    let sin2_max = r * r / (c - x).length_squared();
    let solid_angle = 2.0 * std::f64::consts::PI * (1.0 - (1.0 - sin2_max).sqrt());
    let to = x - y;
    let cos = ((y - c) / r).dot(to).abs() / to.length();
    cos / (solid_angle * to.length_squared())
}

/// The renderer's light pdfs for emission from `x0` along `dir` towards `receiver`:
/// (direct pdf, emission pdf, cosine at the light), without selection probability.
pub(super) fn light_pdfs_for(
    scene: &Scene,
    light: &Light,
    dir: Vec3,
    x0: Vec3,
    receiver: Vec3,
) -> (f32, f32, f32) {
    match light {
        Light::Area { .. }
        | Light::TexturedArea(_)
        | Light::Disk { .. }
        | Light::Sphere { .. }
        | Light::Background { .. }
        | Light::EnvMap(_) => {
            let r = light.radiance(&scene.sphere, receiver, x0, -dir).unwrap();
            let cos = match light {
                Light::Area { .. }
                | Light::TexturedArea(_)
                | Light::Disk { .. }
                | Light::Sphere { .. } => light.surface_normal(x0).dot(dir),
                _ => 1.0,
            };
            (r.direct_pdf_a, r.emission_pdf_w, cos)
        }
        Light::Spot { cos_cutoff, .. } => (1.0, crate::light::cone_pdf_w(*cos_cutoff), 1.0),
        Light::Point { .. } | Light::Directional { .. } | Light::Projector(_) => {
            let ill = light
                .illuminate(&scene.sphere, receiver, crate::math::Vec2::ZERO)
                .unwrap();
            (1.0, ill.emission_pdf_w, 1.0)
        }
    }
}

/// The renderer's next-event pdfs for the light vertex `x0` at the start of `seg`:
/// (direct pdf w.r.t. solid angle, emission pdf, cosine at the light).
pub(super) fn illuminate_pdfs_for(
    scene: &Scene,
    light: &Light,
    seg: Seg,
    x0: Vec3,
    receiver: Vec3,
) -> (f32, f32, f32) {
    match light {
        Light::Disk { .. } | Light::Sphere { .. } | Light::TexturedArea(_) => {
            let cos = light.surface_normal(x0).dot(seg.dir);
            let d2 = seg.dist * seg.dist;
            let r = light
                .radiance(&scene.sphere, receiver, x0, -seg.dir)
                .unwrap();
            (
                light.direct_pdf_a(receiver, x0) * d2 / cos,
                r.emission_pdf_w,
                cos,
            )
        }
        Light::Area {
            inv_area, frame, ..
        } => {
            let cos = frame.z.dot(seg.dir);
            let d2 = seg.dist * seg.dist;
            (
                inv_area * d2 / cos,
                inv_area * cos * crate::math::INV_PI,
                cos,
            )
        }
        Light::Spot { cos_cutoff, .. } => (
            seg.dist * seg.dist,
            crate::light::cone_pdf_w(*cos_cutoff),
            1.0,
        ),
        Light::EnvMap(_) => {
            let r = light
                .radiance(&scene.sphere, receiver, receiver, -seg.dir)
                .unwrap();
            (r.direct_pdf_a, r.emission_pdf_w, 1.0)
        }
        _ => {
            let ill = light
                .illuminate(&scene.sphere, receiver, crate::math::Vec2::ZERO)
                .unwrap();
            (ill.direct_pdf_w, ill.emission_pdf_w, ill.cos_at_light)
        }
    }
}

/// The merging radius of a path [tech. rep. 6.1]: the global one, or the pixel footprint
/// after the camera-side distance to the first vertex whose material has a non-specular
/// part, re-derived here from the path.
pub(super) fn path_radius(scene: &Scene, it: &Iteration, p: &FullPath) -> f32 {
    if it.radii.is_global() {
        return it.radius;
    }
    let k = p.v.len() - 1;
    let cam = &scene.camera;
    let primary = -p.seg[k - 1].dir;
    let mut distance = 0.0f32;
    for i in (0..k).rev() {
        distance += p.seg[i].dist;
        // the camera walk arrives at x_i along -seg[i]
        let non_specular = p.v[i].material.is_some_and(|m| {
            let m = &scene.materials[m as usize];
            let in_dir = -p.seg[i].dir;
            let n = facing_normal(m, p.v[i].n_c, in_dir);
            let (probs, _) = lobes(m, n.dot(-in_dir));
            probs[DIFFUSE] + probs[PHONG] + probs[GLOSSY] > 0.0
        });
        if non_specular {
            let footprint = match cam.projection {
                Projection::Perspective => distance / cam.pdf_w(primary).sqrt(),
                Projection::Orthographic => cam.pixel_size,
            };
            return it.pixel_radius(footprint);
        }
    }
    it.radius // no non-specular vertex: no technique depends on the radius
}
