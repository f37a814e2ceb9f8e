//! Vector math, orthonormal frames, random numbers and sampling routines.
//!
//! Vectors are `glam::Vec3` (f32). Colours are linear RGB stored in a `Vec3`.

pub mod rng;
pub mod sampling;

pub use glam::{Vec2, Vec3};

/// Linear RGB colour.
pub type Rgb = Vec3;

pub const PI: f32 = std::f32::consts::PI;
pub const INV_PI: f32 = std::f32::consts::FRAC_1_PI;

/// Cosines below this are treated as grazing and rejected (SmallVCM's `EPS_COSINE`).
pub const EPS_COSINE: f32 = 1e-6;

/// Luminance of a linear RGB colour (Rec. 709 weights, as the spec's albedo uses).
#[inline]
pub fn luminance(c: Rgb) -> f32 {
    0.212671 * c.x + 0.715160 * c.y + 0.072169 * c.z
}

/// Largest channel.
#[inline]
pub fn max_channel(c: Rgb) -> f32 {
    c.x.max(c.y).max(c.z)
}

/// True when every channel is exactly zero.
#[inline]
pub fn is_black(c: Rgb) -> bool {
    c.x == 0.0 && c.y == 0.0 && c.z == 0.0
}

/// An orthonormal frame (tangent `x`, bitangent `y`, normal `z`).
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    pub x: Vec3,
    pub y: Vec3,
    pub z: Vec3,
}

impl Frame {
    /// A frame whose `z` axis is the unit vector `n` (Duff et al.'s branchless basis).
    #[inline]
    pub fn from_z(n: Vec3) -> Frame {
        Frame::from_z_quotient(n, Frame::quotient(n))
    }

    /// The one quotient of [`Frame::from_z`]'s basis for the unit vector `n`,
    /// a = -1 / (sign(n.z) + n.z): storing `n` and `a` (16 bytes) keeps a whole frame.
    #[inline]
    pub fn quotient(n: Vec3) -> f32 {
        -1.0 / (1.0f32.copysign(n.z) + n.z)
    }

    /// [`Frame::from_z`] with its quotient `a` = [`Frame::quotient`]`(n)` given: the same
    /// bits, no division.
    #[inline]
    pub fn from_z_quotient(n: Vec3, a: f32) -> Frame {
        let sign = 1.0f32.copysign(n.z);
        let b = n.x * n.y * a;
        let x = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let y = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Frame { x, y, z: n }
    }

    #[inline]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.x), v.dot(self.y), v.dot(self.z))
    }

    #[inline]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.x * v.x + self.y * v.y + self.z * v.z
    }
}

/// Converts a solid-angle pdf at a point into an area pdf at a point `dist` away whose
/// surface makes cosine `cos_there` with the connecting direction.
#[inline]
pub fn pdf_w_to_a(pdf_w: f32, dist: f32, cos_there: f32) -> f32 {
    pdf_w * cos_there.abs() / (dist * dist)
}

/// Converts an area pdf into a solid-angle pdf (inverse of [`pdf_w_to_a`]).
#[inline]
pub fn pdf_a_to_w(pdf_a: f32, dist: f32, cos_there: f32) -> f32 {
    pdf_a * (dist * dist) / cos_there.abs()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Flat hits take a frame's quotient from the scene and negate it for the back side
    /// (`Bsdf::at_with`): that must be the quotient of the negated normal, bit for bit.
    #[test]
    fn quotient_of_negated_normal_is_negated_quotient() {
        let mut rng = rng::Rng::new(3, 1, 4);
        let mut normals = vec![
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            Vec3::new(0.6, 0.8, 0.0),
            Vec3::new(0.6, 0.8, -0.0),
            Vec3::new(0.0, -1.0, 1e-30),
        ];
        for _ in 0..10_000 {
            normals.push(sampling::uniform_sphere(rng.next_vec2()).0);
        }
        for n in normals {
            let (q, q_neg) = (Frame::quotient(n), Frame::quotient(-n));
            assert_eq!(q_neg.to_bits(), (-q).to_bits(), "{n:?}");
            let (a, b) = (Frame::from_z_quotient(-n, -q), Frame::from_z(-n));
            assert_eq!((a.x, a.y, a.z), (b.x, b.y, b.z), "{n:?}");
        }
    }

    #[test]
    fn frame_is_orthonormal_and_round_trips() {
        let mut rng = rng::Rng::new(7, 0, 0);
        for _ in 0..1000 {
            let n = sampling::uniform_sphere(rng.next_vec2()).0;
            let f = Frame::from_z(n);
            assert!((f.x.length() - 1.0).abs() < 1e-4);
            assert!((f.y.length() - 1.0).abs() < 1e-4);
            assert!(f.x.dot(f.y).abs() < 1e-4 && f.x.dot(f.z).abs() < 1e-4);
            assert!((f.x.cross(f.y) - f.z).length() < 1e-4);
            let v = Vec3::new(0.3, -0.2, 0.9);
            assert!((f.to_world(f.to_local(v)) - v).length() < 1e-5);
        }
    }
}
