//! The derivatives dp/du and dp/dv of a surface point's position along its texture
//! coordinates, as Mitsuba 3 computes them (what normal and bump maps orient and tilt
//! the shading frame with; see [`crate::bsdf::perturb`]). Computed only for materials
//! that perturb their normal, never on the common path.

use super::{Shape, SurfaceAttributes};
use crate::math::{Frame, Vec3};

impl SurfaceAttributes {
    /// (dp/du, dp/dv) at point `p` of `shape` (geometric normal `normal`):
    /// - a triangle with vertex texture coordinates: the solution of
    ///   (b - a, c - a) = (dp/du, dp/dv) (uv_b - uv_a, uv_c - uv_a); without them, or with
    ///   a degenerate uv triangle, b - a and c - a (Mitsuba's barycentric parameterisation);
    /// - a sphere (u = phi / 2 pi, v = theta / pi about its axes): 2 pi (-y, x, 0) and
    ///   pi (z cos phi, z sin phi, -rho) in its frame (rho: the distance from its z axis);
    /// - a disk (u = r / radius, v = phi / 2 pi): radius (cos phi, sin phi) and
    ///   radius (-sin phi, cos phi) in its plane, as Mitsuba's disk;
    /// - anything else: the x and y axes of [`Frame::from_z`] of `normal` (Mitsuba's
    ///   `coordinate_system`).
    pub fn tangents(&self, shape: &Shape, p: Vec3, normal: Vec3) -> (Vec3, Vec3) {
        match (*self, *shape) {
            (
                SurfaceAttributes::Triangle { .. } | SurfaceAttributes::None,
                Shape::Triangle { a, b, c },
            ) => {
                let uvs = match *self {
                    SurfaceAttributes::Triangle { uvs, .. } => uvs,
                    _ => None,
                };
                let (dp0, dp1) = (b - a, c - a);
                if let Some([t0, t1, t2]) = uvs {
                    let (d0, d1) = (t1 - t0, t2 - t0);
                    let det = d0.x * d1.y - d0.y * d1.x;
                    if det != 0.0 && det.is_finite() {
                        let inv = 1.0 / det;
                        let du = (dp0 * d1.y - dp1 * d0.y) * inv;
                        let dv = (dp1 * d0.x - dp0 * d1.x) * inv;
                        if du.is_finite() && dv.is_finite() {
                            return (du, dv);
                        }
                    }
                }
                (dp0, dp1)
            }
            (SurfaceAttributes::Sphere { center, axes }, _) => {
                let d = p - center;
                let l = Vec3::new(d.dot(axes[0]), d.dot(axes[1]), d.dot(axes[2]));
                let rho = (l.x * l.x + l.y * l.y).sqrt();
                let (cos_phi, sin_phi) = if rho > 0.0 {
                    (l.x / rho, l.y / rho)
                } else {
                    (1.0, 0.0)
                };
                let two_pi = 2.0 * std::f32::consts::PI;
                let du = (axes[1] * l.x - axes[0] * l.y) * two_pi;
                let dv = (axes[0] * (l.z * cos_phi) + axes[1] * (l.z * sin_phi) - axes[2] * rho)
                    * std::f32::consts::PI;
                (du, dv)
            }
            (
                SurfaceAttributes::Disk {
                    center,
                    axes,
                    radius,
                },
                _,
            ) => {
                let d = p - center;
                let (x, y) = (d.dot(axes[0]), d.dot(axes[1]));
                let r = (x * x + y * y).sqrt();
                let (cos_phi, sin_phi) = if r > 0.0 { (x / r, y / r) } else { (1.0, 0.0) };
                (
                    (axes[0] * cos_phi + axes[1] * sin_phi) * radius,
                    (axes[1] * cos_phi - axes[0] * sin_phi) * radius,
                )
            }
            _ => {
                let f = Frame::from_z(normal);
                (f.x, f.y)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec2;

    /// A right triangle whose uvs map u to 2 x and v to 4 y: dp/du = (0.5, 0, 0), dp/dv =
    /// (0, 0.25, 0); without uvs the edges.
    #[test]
    fn triangle_tangents_invert_the_uv_map() {
        let shape = Shape::Triangle {
            a: Vec3::ZERO,
            b: Vec3::X,
            c: Vec3::Y,
        };
        let attrs = SurfaceAttributes::Triangle {
            normals: None,
            uvs: Some([Vec2::ZERO, Vec2::new(2.0, 0.0), Vec2::new(0.0, 4.0)]),
        };
        let (du, dv) = attrs.tangents(&shape, Vec3::ZERO, Vec3::Z);
        assert!((du - Vec3::new(0.5, 0.0, 0.0)).length() < 1e-7, "{du}");
        assert!((dv - Vec3::new(0.0, 0.25, 0.0)).length() < 1e-7, "{dv}");
        let (du, dv) = SurfaceAttributes::None.tangents(&shape, Vec3::ZERO, Vec3::Z);
        assert_eq!((du, dv), (Vec3::X, Vec3::Y));
    }

    /// The sphere's tangents are the finite differences of its parameterisation.
    #[test]
    fn sphere_tangents_are_the_derivatives_of_its_uvs() {
        let (center, r) = (Vec3::new(1.0, 2.0, 3.0), 2.0f32);
        let axes = [Vec3::X, Vec3::Y, Vec3::Z];
        let attrs = SurfaceAttributes::Sphere { center, axes };
        let shape = Shape::Sphere { center, radius: r };
        let at = |u: f32, v: f32| {
            let (phi, theta) = (u * 2.0 * std::f32::consts::PI, v * std::f32::consts::PI);
            center
                + Vec3::new(
                    theta.sin() * phi.cos(),
                    theta.sin() * phi.sin(),
                    theta.cos(),
                ) * r
        };
        let (u, v, h) = (0.3f32, 0.4f32, 1e-3f32);
        let p = at(u, v);
        let (du, dv) = attrs.tangents(&shape, p, (p - center) / r);
        let fd_u = (at(u + h, v) - at(u - h, v)) / (2.0 * h);
        let fd_v = (at(u, v + h) - at(u, v - h)) / (2.0 * h);
        assert!(
            (du - fd_u).length() < 1e-2 * fd_u.length(),
            "{du} vs {fd_u}"
        );
        assert!(
            (dv - fd_v).length() < 1e-2 * fd_v.length(),
            "{dv} vs {fd_v}"
        );
    }
}
