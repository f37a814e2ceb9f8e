//! Affine transforms of Mitsuba scene files (`translate`, `rotate`, `scale`, `matrix`,
//! `lookat`), in double precision. Each operation of a `<transform>` is applied after the
//! ones before it: the new operation's matrix multiplies the accumulated one from the left.

use glam::{DMat3, DMat4, DVec3};

/// A 4x4 transform (points are columns: `p' = M p`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    pub m: DMat4,
}

impl Default for Transform {
    fn default() -> Self {
        Transform::IDENTITY
    }
}

impl Transform {
    pub const IDENTITY: Transform = Transform { m: DMat4::IDENTITY };

    pub fn translate(v: DVec3) -> Transform {
        Transform {
            m: DMat4::from_translation(v),
        }
    }

    pub fn scale(v: DVec3) -> Transform {
        Transform {
            m: DMat4::from_scale(v),
        }
    }

    /// Right-handed rotation by `angle_deg` degrees about `axis`; `None` for a zero or
    /// non-finite axis.
    pub fn rotate(axis: DVec3, angle_deg: f64) -> Option<Transform> {
        let a = axis.try_normalize()?;
        Some(Transform {
            m: DMat4::from_axis_angle(a, angle_deg.to_radians()),
        })
    }

    /// From 16 values in row-major order (Mitsuba's `<matrix value="...">`).
    pub fn from_rows(v: &[f64; 16]) -> Transform {
        Transform {
            m: DMat4::from_cols_array(v).transpose(),
        }
    }

    /// From 9 values in row-major order (a 3x3 linear part).
    pub fn from_rows3(v: &[f64; 9]) -> Transform {
        Transform {
            m: DMat4::from_mat3(DMat3::from_cols_array(v).transpose()),
        }
    }

    /// Mitsuba's `look_at`: local +z points at `target`, +y is `up` made orthogonal, +x is
    /// `cross(up, dir)` (the camera's left), the origin is `origin`. `None` when degenerate.
    pub fn look_at(origin: DVec3, target: DVec3, up: DVec3) -> Option<Transform> {
        let dir = (target - origin).try_normalize()?;
        let up = if up.length_squared() == 0.0 {
            dir.any_orthonormal_vector()
        } else {
            up
        };
        let left = up.cross(dir).try_normalize()?;
        let new_up = dir.cross(left);
        let m = DMat4::from_cols(
            left.extend(0.0),
            new_up.extend(0.0),
            dir.extend(0.0),
            origin.extend(1.0),
        );
        m.is_finite().then_some(Transform { m })
    }

    /// `op` applied after `self`.
    pub fn then(self, op: Transform) -> Transform {
        Transform { m: op.m * self.m }
    }

    /// `op` applied before `self` (`self * op`).
    pub fn then_before(self, op: Transform) -> Transform {
        Transform { m: self.m * op.m }
    }

    pub fn point(&self, p: DVec3) -> DVec3 {
        self.m.transform_point3(p)
    }

    pub fn vector(&self, v: DVec3) -> DVec3 {
        self.m.transform_vector3(v)
    }

    /// Transforms a normal (by the inverse transpose of the linear part).
    pub fn normal(&self, n: DVec3) -> DVec3 {
        let lin = DMat3::from_mat4(self.m);
        lin.inverse().transpose() * n
    }

    /// Determinant of the linear part (negative for mirroring transforms).
    pub fn det3(&self) -> f64 {
        DMat3::from_mat4(self.m).determinant()
    }

    /// True when the bottom row is (0, 0, 0, 1).
    pub fn is_affine(&self) -> bool {
        let r = self.m.row(3);
        r.x == 0.0 && r.y == 0.0 && r.z == 0.0 && r.w == 1.0
    }

    pub fn is_finite(&self) -> bool {
        self.m.is_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: DMat4, b: DMat4) -> bool {
        a.abs_diff_eq(b, 1e-12)
    }

    #[test]
    fn composition_left_multiplies() {
        // translate then rotate 90 degrees about z: the point (1, 0, 0) goes to (1, 0, 0) +
        // (0, 0, 5) and then to (0, 1, 5).
        let t = Transform::IDENTITY
            .then(Transform::translate(DVec3::new(0.0, 0.0, 5.0)))
            .then(Transform::rotate(DVec3::Z, 90.0).unwrap());
        let p = t.point(DVec3::X);
        assert!((p - DVec3::new(0.0, 1.0, 5.0)).length() < 1e-12, "{p}");
        // hand-computed matrix: R * T
        let expected = DMat4::from_cols_array(&[
            0.0, 1.0, 0.0, 0.0, //
            -1.0, 0.0, 0.0, 0.0, //
            0.0, 0.0, 1.0, 0.0, //
            0.0, 0.0, 5.0, 1.0,
        ]);
        assert!(close(t.m, expected), "{:?}", t.m);
        // scale then translate: (1,1,1) -> (2,3,4) -> (3,3,4)
        let s = Transform::IDENTITY
            .then(Transform::scale(DVec3::new(2.0, 3.0, 4.0)))
            .then(Transform::translate(DVec3::X));
        assert_eq!(s.point(DVec3::ONE), DVec3::new(3.0, 3.0, 4.0));
    }

    #[test]
    fn matrix_is_row_major() {
        let t = Transform::from_rows(&[
            1.0, 0.0, 0.0, 7.0, //
            0.0, 1.0, 0.0, 8.0, //
            0.0, 0.0, 1.0, 9.0, //
            0.0, 0.0, 0.0, 1.0,
        ]);
        assert_eq!(t.point(DVec3::ZERO), DVec3::new(7.0, 8.0, 9.0));
        let r = Transform::from_rows3(&[0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        assert!((r.point(DVec3::X) - DVec3::Y).length() < 1e-12);
    }

    #[test]
    fn look_at_axes() {
        let t = Transform::look_at(
            DVec3::new(1.0, 2.0, 3.0),
            DVec3::new(1.0, 5.0, 3.0),
            DVec3::Z,
        )
        .unwrap();
        assert_eq!(t.point(DVec3::ZERO), DVec3::new(1.0, 2.0, 3.0));
        assert!((t.vector(DVec3::Z) - DVec3::Y).length() < 1e-12); // forward
        assert!((t.vector(DVec3::Y) - DVec3::Z).length() < 1e-12); // up
        assert!((t.vector(DVec3::X) - DVec3::new(-1.0, 0.0, 0.0)).length() < 1e-12); // left
        assert!(Transform::look_at(DVec3::ZERO, DVec3::ZERO, DVec3::Z).is_none());
        assert!(Transform::look_at(DVec3::ZERO, DVec3::Z, DVec3::Z).is_none());
        assert!(Transform::rotate(DVec3::ZERO, 10.0).is_none());
    }

    #[test]
    fn normals_and_mirrors() {
        let t = Transform::scale(DVec3::new(1.0, 1.0, -2.0));
        assert!(t.det3() < 0.0);
        let n = t.normal(DVec3::Z).normalize();
        assert!((n - DVec3::new(0.0, 0.0, -1.0)).length() < 1e-12);
    }
}
