//! One-sided analytic sphere lights: emission on the outside (or, for spheres that emit
//! inwards, Mitsuba's `flip_normals`, on the inside), uniform positions on the sphere and
//! cosine-weighted directions for light sub-paths, and for next event estimation from a
//! receiver outside an outward-emitting sphere uniform directions in the cone of the cap
//! it sees; from anywhere else uniform positions on the whole sphere.
//!
//! With cone sampling the probability that next event estimation picks a point y0 of the
//! sphere depends on the receiver: p_connect(y0 | x) = p_cone(x) |cos_y0| / |x - y0|^2
//! per unit area, where p_cone(x) = 1 / (2 pi (1 - cos_max(x))) per unit solid angle and
//! sin_max(x) = radius / |x - center|. [`direct_pdf_a`] evaluates it for any receiver: the
//! MIS weights take it from the previous camera vertex when a camera sub-path hits the
//! sphere, and from y1 when a light sub-path leaves it (see
//! [`crate::transport::mis::SubPathMis::light_start_deferred`]).

use super::{Emission, HitRadiance, Illumination, Light};
use crate::math::sampling::{cos_hemisphere, cos_hemisphere_pdf_w, uniform_sphere};
use crate::math::{Frame, Rgb, Vec2, Vec3, EPS_COSINE, PI};

/// A receiver sees the sphere's cap by cone sampling when its squared distance from the
/// centre exceeds the squared radius by this factor: points on the surface (up to
/// rounding) and inside take area sampling, which is valid from anywhere. Both the
/// sampling and every pdf evaluation decide with [`cone_of`], from the same receiver, so
/// they always agree on the technique.
pub const OUTSIDE_FACTOR: f32 = 1.0 + 1e-3;

impl Light {
    /// A sphere light of `radiance` about `center`; `inward`: it emits towards its inside
    /// (Mitsuba's `flip_normals`), else towards its outside.
    pub fn sphere(center: Vec3, radius: f32, inward: bool, radiance: Rgb) -> Light {
        Light::Sphere {
            center,
            radius,
            inward,
            inv_area: 1.0 / (4.0 * PI * radius * radius),
            radiance,
        }
    }
}

/// The cone of directions in which a receiver sees an outward-emitting sphere: `Some((1 -
/// cos_max, distance to the centre))` when the receiver is outside it (beyond
/// [`OUTSIDE_FACTOR`]), `None` where area sampling is used (inside, on the surface, and
/// for spheres that emit inwards, which a receiver outside never sees lit).
#[inline]
pub fn cone_of(center: Vec3, radius: f32, inward: bool, receiver: Vec3) -> Option<(f32, f32)> {
    let d2 = (center - receiver).length_squared();
    let r2 = radius * radius;
    if inward || !(d2 > r2 * OUTSIDE_FACTOR) {
        return None;
    }
    let sin2_max = r2 / d2;
    let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
    // 1 - cos_max without cancellation for small caps.
    Some((sin2_max / (1.0 + cos_max), d2.sqrt()))
}

/// The unit normal at `point` of the sphere on its emitting side.
#[inline]
pub fn emitting_normal(center: Vec3, inward: bool, point: Vec3) -> Vec3 {
    let n = (point - center).normalize();
    if inward {
        -n
    } else {
        n
    }
}

/// p_connect(y0 | receiver) per unit area [tech. rep. (56)]: the density with which
/// [`illuminate`] from `receiver` picks `point` of the sphere (without the light-selection
/// probability). Cone sampling: p_cone |cos_y0| / dist^2; area sampling: 1 / area.
#[inline]
pub fn direct_pdf_a(
    center: Vec3,
    radius: f32,
    inward: bool,
    inv_area: f32,
    receiver: Vec3,
    point: Vec3,
) -> f32 {
    match cone_of(center, radius, inward, receiver) {
        None => inv_area,
        Some((one_minus_cos_max, _)) => {
            let to = receiver - point;
            let dist2 = to.length_squared();
            let cos = emitting_normal(center, inward, point).dot(to).abs() / dist2.sqrt();
            cos / (2.0 * PI * one_minus_cos_max * dist2)
        }
    }
}

/// Next event estimation from `receiver` (see the module documentation). `None` where
/// the chosen point faces away (from inside an outward sphere, from outside an inward
/// one), at grazing angles and at zero distance.
#[inline]
pub(super) fn illuminate(
    center: Vec3,
    radius: f32,
    inward: bool,
    inv_area: f32,
    radiance: Rgb,
    receiver: Vec3,
    u: Vec2,
) -> Option<Illumination> {
    let (point, direct_pdf_w_cone) = match cone_of(center, radius, inward, receiver) {
        Some((one_minus_cos_max, dc)) => {
            // A direction uniform in the cone about the axis to the centre, and the first
            // point of the sphere along it.
            let axis = Frame::from_z((center - receiver) / dc);
            let cos_t = 1.0 - u.y * one_minus_cos_max;
            let sin2_t = (u.y * one_minus_cos_max * (1.0 + cos_t)).max(0.0);
            let (sin_phi, cos_phi) = (2.0 * PI * u.x).sin_cos();
            let sin_t = sin2_t.sqrt();
            let dir = axis.to_world(Vec3::new(sin_t * cos_phi, sin_t * sin_phi, cos_t));
            // Distance along dir to the near intersection: dc cos_t - sqrt(r^2 - dc^2 sin^2).
            let disc = (radius * radius - dc * dc * sin2_t).max(0.0);
            let t = dc * cos_t - disc.sqrt();
            let n = (receiver + dir * t - center).normalize();
            (center + n * radius, Some(1.0 / (2.0 * PI * one_minus_cos_max)))
        }
        None => (center + uniform_sphere(u).0 * radius, None),
    };
    let to_light = point - receiver;
    let dist_sqr = to_light.length_squared();
    let distance = dist_sqr.sqrt();
    let dir_to_light = to_light / distance;
    let cos_at_light = emitting_normal(center, inward, point).dot(-dir_to_light);
    if cos_at_light < EPS_COSINE || !distance.is_finite() || distance == 0.0 {
        return None;
    }
    Some(Illumination {
        radiance,
        dir_to_light,
        distance,
        direct_pdf_w: direct_pdf_w_cone.unwrap_or(inv_area * dist_sqr / cos_at_light),
        emission_pdf_w: inv_area * cos_hemisphere_pdf_w(cos_at_light),
        cos_at_light,
    })
}

/// A light sub-path leaving a uniform point of the sphere in a cosine-weighted direction
/// about its emitting normal. Its `direct_pdf_a` is the area sampling's 1 / area; the
/// light walk replaces it by p_connect seen from y1 ([`Light::has_receiver_dependent_pdf`]).
#[inline]
pub(super) fn emit(
    center: Vec3,
    radius: f32,
    inward: bool,
    inv_area: f32,
    radiance: Rgb,
    u_dir: Vec2,
    u_pos: Vec2,
) -> Emission {
    let out = uniform_sphere(u_pos).0;
    let position = center + out * radius;
    let frame = Frame::from_z(if inward { -out } else { out });
    let (mut local, pdf_w) = cos_hemisphere(u_dir);
    // The walk must leave the surface: bias grazing samples to the threshold.
    local.z = local.z.max(EPS_COSINE);
    Emission {
        energy: radiance * local.z,
        position,
        dir: frame.to_world(local),
        emission_pdf_w: pdf_w * inv_area,
        direct_pdf_a: inv_area,
        cos_at_light: local.z,
    }
}

/// What a ray from `from` along `ray_dir` receives where it hits the sphere at `hit`;
/// `None` from the back.
#[inline]
#[allow(clippy::too_many_arguments)]
pub(super) fn radiance(
    center: Vec3,
    radius: f32,
    inward: bool,
    inv_area: f32,
    radiance: Rgb,
    from: Vec3,
    hit: Vec3,
    ray_dir: Vec3,
) -> Option<HitRadiance> {
    let cos = emitting_normal(center, inward, hit).dot(-ray_dir);
    if cos <= 0.0 {
        return None;
    }
    Some(HitRadiance {
        radiance,
        direct_pdf_a: direct_pdf_a(center, radius, inward, inv_area, from, hit),
        emission_pdf_w: cos_hemisphere_pdf_w(cos) * inv_area,
    })
}
