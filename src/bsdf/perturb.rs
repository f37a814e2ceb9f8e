//! Perturbed shading normals, as Mitsuba 3's `normalmap` and `bumpmap` BSDFs build them:
//! a [`NormalPerturbation`] kept by a [`Material`](super::Material) turns the shading
//! normal of a hit into the perturbed one, before the BSDF is set up on it
//! ([`crate::scene::Scene::intersect`] applies it, so that every algorithm, the oracle
//! and the AOVs see the same normal).
//!
//! - `normalmap`: the texture's RGB c in [0, 1] is the normal 2 c - 1 (normalised) in the
//!   hit's shading frame: z the shading normal n_s, x the tangent
//!   s = normalize(dp/du - n_s (n_s . dp/du)) (Gram-Schmidt, as Mitsuba's
//!   `initialize_sh_frame`), y = n_s x s.
//! - `bumpmap`: the height h (the texture's luminance, times `scale`) tilts the tangents:
//!   dp/du' = dp/du + n_s (dh/du - n_s . dp/du), likewise for v, and the normal is
//!   normalize(dp/du' x dp/dv') turned to the geometric normal's side. dh/du and dh/dv
//!   are the derivatives of the bilinear interpolant ([`crate::texture::Texture::gradient_1`]).
//!
//! The perturbed normal is then an ordinary shading normal: Weld's rules hold for it (the
//! geometric normal decides sides, the adjoint correction keeps light and camera
//! sub-paths consistent; see [`Bsdf`](super::Bsdf)). Where it falls on the other side of
//! the geometric surface the geometric normal is used (as for interpolated normals), and
//! one within 1e-5 of the unperturbed normal is that normal, so that a flat map renders
//! exactly as the nested BSDF alone.

use std::sync::Arc;

use crate::math::{Frame, Rgb, Vec2, Vec3};
use crate::texture::Texture;

/// Perturbed normals closer than this (squared distance) to the unperturbed shading normal
/// are replaced by it.
const SAME_NORMAL_EPS2: f32 = 1e-10;

/// Which of Mitsuba's perturbations.
#[derive(Clone, Debug, PartialEq)]
pub enum PerturbationKind {
    /// `normalmap`: the texture's colour encodes the normal in the shading frame.
    NormalMap(Arc<Texture>),
    /// `bumpmap`: a height field (the texture's luminance) times `scale`.
    BumpMap { height: Arc<Texture>, scale: f32 },
}

/// A perturbation of the shading normal (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct NormalPerturbation {
    pub kind: PerturbationKind,
    /// True when Mitsuba's `twosided` wraps the perturbation (`twosided` around
    /// `normalmap`): Mitsuba mirrors the direction through the unperturbed tangent plane
    /// on the back, so the back sees the perturbed normal mirrored through that plane,
    /// where the other order (`normalmap` around `twosided`) sees it negated.
    pub mirrored_back: bool,
}

/// The differential geometry of a hit a perturbation reads: geometric and shading normal
/// (unit, the shading normal on the geometric normal's side), texture coordinates and the
/// position's derivatives along them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TangentSpace {
    pub normal: Vec3,
    pub shading_normal: Vec3,
    pub uv: Vec2,
    pub dp_du: Vec3,
    pub dp_dv: Vec3,
}

impl NormalPerturbation {
    /// The perturbed shading normal at `hit` (unit, on the geometric normal's side; the
    /// geometric normal where the perturbation falls below the surface or degenerates).
    /// `back`: the hit is on the geometric back of a two-sided material (only read with
    /// [`NormalPerturbation::mirrored_back`]).
    pub fn perturb(&self, hit: &TangentSpace, back: bool) -> Vec3 {
        let ns = hit.shading_normal;
        let n = match &self.kind {
            PerturbationKind::NormalMap(t) => normal_mapped(t.eval(hit.uv), hit),
            PerturbationKind::BumpMap { height, scale } => {
                bumped(height.gradient_1(hit.uv) * *scale, hit)
            }
        };
        let Some(mut n) = n else {
            return ns;
        };
        if self.mirrored_back && back {
            n = ns * (2.0 * n.dot(ns)) - n;
        }
        if !n.is_finite() || !(n.dot(hit.normal) > 0.0) {
            return hit.normal;
        }
        if (n - ns).length_squared() < SAME_NORMAL_EPS2 {
            return ns;
        }
        n
    }
}

/// The unit tangent s of the shading frame: dp/du made orthogonal to n_s, or the x axis
/// of [`Frame::from_z`] where dp/du is degenerate or along n_s.
fn tangent(ns: Vec3, dp_du: Vec3) -> Vec3 {
    let s = (dp_du - ns * ns.dot(dp_du)).normalize_or_zero();
    if s == Vec3::ZERO || !s.is_finite() {
        Frame::from_z(ns).x
    } else {
        s
    }
}

/// `normalmap`: colour `c` read as a normal in the shading frame (`None`: c = (0.5, 0.5,
/// 0.5), no direction).
fn normal_mapped(c: Rgb, hit: &TangentSpace) -> Option<Vec3> {
    let local = (Vec3::new(c.x, c.y, c.z) * 2.0 - Vec3::ONE).normalize_or_zero();
    if local == Vec3::ZERO {
        return None;
    }
    let ns = hit.shading_normal;
    let s = tangent(ns, hit.dp_du);
    let t = ns.cross(s);
    Some((s * local.x + t * local.y + ns * local.z).normalize_or_zero())
}

/// `bumpmap`: the normal of the tangents tilted by the height gradient `grad` (per unit
/// u and v), on the geometric normal's side (`None`: degenerate tangents).
fn bumped(grad: Vec2, hit: &TangentSpace) -> Option<Vec3> {
    let ns = hit.shading_normal;
    let du = hit.dp_du + ns * (grad.x - ns.dot(hit.dp_du));
    let dv = hit.dp_dv + ns * (grad.y - ns.dot(hit.dp_dv));
    let n = du.cross(dv).normalize_or_zero();
    if n == Vec3::ZERO {
        return None;
    }
    Some(if n.dot(hit.normal) < 0.0 { -n } else { n })
}

/// The colour of a normal map that tilts the normal to local direction `d` (unit, z > 0):
/// (d + 1) / 2, Mitsuba's encoding.
pub fn encode_normal(d: Vec3) -> Rgb {
    Rgb::new((d.x + 1.0) * 0.5, (d.y + 1.0) * 0.5, (d.z + 1.0) * 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image_io::Image;
    use crate::texture::{Bitmap, Filter, UvTransform, Wrap};

    fn constant(c: Rgb) -> Arc<Texture> {
        Arc::new(Texture::Checkerboard {
            color0: c,
            color1: c,
            to_uv: UvTransform::IDENTITY,
        })
    }

    /// A 2 x 1 bitmap of heights `h0`, `h1` (bilinear, clamped).
    fn ramp(h0: f32, h1: f32) -> Arc<Texture> {
        Arc::new(Texture::Bitmap(Bitmap {
            image: Image {
                width: 2,
                height: 1,
                data: vec![Rgb::splat(h0), Rgb::splat(h1)],
            },
            filter: Filter::Bilinear,
            wrap: Wrap::Clamp,
            to_uv: UvTransform::IDENTITY,
        }))
    }

    fn plane() -> TangentSpace {
        TangentSpace {
            normal: Vec3::Z,
            shading_normal: Vec3::Z,
            uv: Vec2::new(0.5, 0.5),
            dp_du: Vec3::new(2.0, 0.0, 0.0),
            dp_dv: Vec3::new(0.0, 3.0, 0.0),
        }
    }

    fn map(t: Arc<Texture>) -> NormalPerturbation {
        NormalPerturbation {
            kind: PerturbationKind::NormalMap(t),
            mirrored_back: false,
        }
    }

    #[test]
    fn flat_maps_keep_the_normal_exactly() {
        let hit = plane();
        assert_eq!(
            map(constant(Rgb::new(0.5, 0.5, 1.0))).perturb(&hit, false),
            Vec3::Z
        );
        let bump = NormalPerturbation {
            kind: PerturbationKind::BumpMap {
                height: ramp(0.3, 0.3),
                scale: 5.0,
            },
            mirrored_back: false,
        };
        assert_eq!(bump.perturb(&hit, false), Vec3::Z);
        // A tilted shading normal is kept too (not the geometric one).
        let ns = Vec3::new(0.3, 0.0, 1.0).normalize();
        let tilted = TangentSpace {
            shading_normal: ns,
            ..hit
        };
        assert_eq!(
            map(constant(Rgb::new(0.5, 0.5, 1.0))).perturb(&tilted, false),
            ns
        );
    }

    /// The map's x axis follows dp/du, its y axis n x dp/du: a normal (sin a, 0, cos a)
    /// tilts towards dp/du; with dp/du along y it tilts towards y; mirrored on the back
    /// only where `twosided` wraps the map.
    #[test]
    fn normal_map_axes_follow_dp_du() {
        let a = 0.4f32;
        let d = Vec3::new(a.sin(), 0.0, a.cos());
        let m = map(constant(encode_normal(d)));
        let n = m.perturb(&plane(), false);
        assert!((n - d).length() < 1e-6, "{n}");
        let along_y = TangentSpace {
            dp_du: Vec3::new(0.0, 1.0, 0.0),
            ..plane()
        };
        let n = m.perturb(&along_y, false);
        assert!(
            (n - Vec3::new(0.0, a.sin(), a.cos())).length() < 1e-6,
            "{n}"
        );
        let mirrored = NormalPerturbation {
            mirrored_back: true,
            ..m.clone()
        };
        assert_eq!(m.perturb(&plane(), true), m.perturb(&plane(), false));
        let n = mirrored.perturb(&plane(), true);
        assert!(
            (n - Vec3::new(-a.sin(), 0.0, a.cos())).length() < 1e-6,
            "{n}"
        );
        // Below the surface: the geometric normal.
        let under = map(constant(encode_normal(
            Vec3::new(1.0, 0.0, -0.2).normalize(),
        )));
        assert_eq!(under.perturb(&plane(), false), Vec3::Z);
    }

    /// A height ramp from 0 to 1 across a 2-texel bitmap has dh/du = 2 (one texel per
    /// half of u) between the texel centres: with dp/du = (2, 0, 0), scale s, the normal
    /// is (-2 s, 0, 2) normalised (the tangent (2, 0, 2 s) crossed with (0, 3, 0)).
    #[test]
    fn bump_map_tilts_by_the_height_gradient() {
        for s in [0.5f32, 1.0, 3.0] {
            let bump = NormalPerturbation {
                kind: PerturbationKind::BumpMap {
                    height: ramp(0.0, 1.0),
                    scale: s,
                },
                mirrored_back: false,
            };
            let n = bump.perturb(&plane(), false);
            let want = Vec3::new(-2.0 * s, 0.0, 2.0).normalize();
            assert!((n - want).length() < 1e-5, "scale {s}: {n} vs {want}");
        }
    }
}
