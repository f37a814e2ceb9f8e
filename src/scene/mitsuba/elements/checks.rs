//! The checks a scene file's numbers pass on their way to the renderer, which computes
//! in single precision (f32) with world coordinates of at most
//! [`MAX_COORDINATE`](crate::scene::MAX_COORDINATE):
//!
//! - every number read ([`super::props::number`]) and every transform is finite as an
//!   f32: `1e39` is refused like `inf`, with the same message ([`NOT_FINITE`]);
//! - every radiometric quantity (a colour, an emitter's radiance, intensity or
//!   irradiance, an environment map's texels times its scale) is finite and
//!   non-negative as the f32 it becomes ([`radiometric`], [`single`]);
//! - every world-space point (a triangle's vertex after `to_world`, the extent of an
//!   analytic sphere or disk, a light's position) lies within `MAX_COORDINATE`
//!   ([`world_point`]), so that a shape never vanishes into f32 rounding.

use glam::DVec3;

use super::super::parser::Node;
use crate::error::Result;
use crate::math::{Rgb, Vec3};
use crate::scene::MAX_COORDINATE;

/// What a number beyond f32's range is said to be (infinite ones too).
pub(super) const NOT_FINITE: &str =
    "is not a (finite) number (the renderer computes in single precision: at most 3.4e38 in magnitude)";

/// Whether `x` is finite as an f32.
pub(super) fn fits_f32(x: f64) -> bool {
    x.is_finite() && x.abs() <= f32::MAX as f64
}

/// `x` as the f32 the renderer uses; an error at `at` naming `what` when it is not
/// finite there.
pub(super) fn single(x: f64, at: &Node, what: &str) -> Result<f32> {
    if fits_f32(x) {
        Ok(x as f32)
    } else {
        Err(at.error(format!("{what} {x:e} {NOT_FINITE}")))
    }
}

/// A radiometric colour (radiance, intensity, irradiance, a reflectance) as the f32
/// triple the renderer uses: refused, naming `what`, unless every channel is finite
/// there.
pub(super) fn radiometric(rgb: [f64; 3], at: &Node, what: &str) -> Result<Rgb> {
    if rgb.iter().all(|&c| fits_f32(c)) {
        return Ok(Rgb::new(rgb[0] as f32, rgb[1] as f32, rgb[2] as f32));
    }
    Err(at.error(format!(
        "{what} ({:e}, {:e}, {:e}) is not finite in single precision (at most 3.4e38 per channel)",
        rgb[0], rgb[1], rgb[2]
    )))
}

/// An emitter's `scale`: refused when negative (it would turn emission negative) or
/// when not finite.
pub(super) fn emitter_scale(scale: f64, at: &Node) -> Result<f64> {
    if scale < 0.0 {
        return Err(at.error(format!(
            "the emitter's scale {scale:e} is negative: emission cannot be negative"
        )));
    }
    single(scale, at, "the emitter's scale")?;
    Ok(scale)
}

/// A world-space point as the renderer stores it: refused, naming `what`, when a
/// coordinate is beyond [`MAX_COORDINATE`] (or not finite).
pub(super) fn world_point(v: DVec3, at: &Node, what: &str) -> Result<Vec3> {
    // Compared as stored (f32), as the scene's own check compares.
    let stored = v.as_vec3();
    if v.is_finite() && stored.abs().max_element() <= MAX_COORDINATE {
        return Ok(stored);
    }
    Err(at.error(format!(
        "{what} ({:e}, {:e}, {:e}) lies beyond {MAX_COORDINATE:e} in world space (after \
         to_world), the largest coordinate a finite image allows",
        v.x, v.y, v.z
    )))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::mitsuba::parser::parse_str;

    fn node() -> std::rc::Rc<Node> {
        let d = parse_str(
            "<scene version=\"3\"><emitter type=\"point\"/></scene>",
            std::path::Path::new("t.xml"),
            &[],
        )
        .unwrap();
        d.root.children[0].clone()
    }

    #[test]
    fn single_precision_bounds() {
        let n = node();
        assert!(single(3e38, &n, "x").is_ok());
        for bad in [1e39, -1e39, f64::INFINITY, f64::NAN] {
            let e = single(bad, &n, "x").unwrap_err().to_string();
            assert!(e.contains(NOT_FINITE), "{e}");
        }
        assert!(radiometric([1.0, 3e38, 0.0], &n, "radiance").is_ok());
        assert!(radiometric([1.0, 4e38, 0.0], &n, "radiance").is_err());
        assert!(emitter_scale(-1.0, &n).is_err());
        assert!(emitter_scale(-0.0, &n).is_ok());
        assert!(emitter_scale(1e39, &n).is_err());
        assert!(world_point(DVec3::splat(1e18), &n, "p").is_ok());
        let e = world_point(DVec3::new(0.0, -1.1e18, 0.0), &n, "p")
            .unwrap_err()
            .to_string();
        assert!(e.contains("beyond 1e18"), "{e}");
    }
}
