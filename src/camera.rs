//! Cameras: perspective (a pinhole, or a thin lens for depth of field) and orthographic.
//!
//! Raster coordinates are continuous: pixel (x, y) covers [x, x+1) x [y, y+1), row 0 at
//! the top of the image. Both cameras put their image plane where one pixel has unit area
//! (in raster units), so sampling a raster position uniformly in a pixel has density 1;
//! all pdfs below are relative to that measure, as in the technical report's eq. (31)
//! and SmallVCM.
//!
//! # Thin lens
//! A perspective camera with a [`ThinLens`] starts its rays on a disk of radius
//! `radius` about `position`, perpendicular to `forward` (the lens), and aims them at the
//! point of the focal plane (depth `focus_distance` along `forward`) that the pinhole
//! would see through the raster position, as Mitsuba 3's `thinlens` does. The camera
//! vertex z_0 of a path is then the point on the lens, sampled uniformly with area pdf
//! [`Camera::lens_pdf_a`] both when a camera sub-path starts and when a light vertex is
//! connected to the camera (light tracing, t = 1). The two are the same density, so the
//! ratio p0_connect / p0_trace of [tech. rep. (46), (56)] is 1 and every MIS quantity
//! keeps its pinhole form; the direction pdf [`Camera::pdf_w`] of a ray leaving a lens
//! point is the pinhole's `(d / cos)^2 / cos` (the focal plane maps to the image plane by
//! a constant scale), and the importance W_e = p_lens (d / cos)^2 / cos^4 per unit lens
//! area, whose cosine at the lens and area pdf cancel in light tracing's estimate. The
//! brute-force oracle checks this (`transport/oracle/thin_lens.rs`). A camera without a
//! lens is the pinhole, computed as before: the lens is looked at once per camera ray and
//! once per light-to-camera connection.

use crate::filter::ImageFilter;
use crate::geometry::Ray;
use crate::math::{Vec2, Vec3};

/// Which projection a camera uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Projection {
    /// Pinhole; `fov` is across the image width.
    Perspective,
    /// Parallel rays along the view direction; the image plane is `ortho_width` wide.
    Orthographic,
}

/// A camera: position and orientation, resolution, projection.
#[derive(Clone, Debug)]
pub struct Camera {
    pub position: Vec3,
    /// Unit view direction.
    pub forward: Vec3,
    /// Unit vector pointing to the right of the image.
    pub right: Vec3,
    /// Unit vector pointing to the top of the image.
    pub up: Vec3,
    pub width: u32,
    pub height: u32,
    pub projection: Projection,
    /// Perspective: distance of the image plane in pixels (`width / (2 tan(fov / 2))`).
    pub image_plane_dist: f32,
    /// Orthographic: world-space size of one pixel edge.
    pub pixel_size: f32,
    /// The reconstruction filter: where a pixel's camera samples go and which pixels a
    /// point seen at a raster position contributes to (default: the box).
    pub filter: ImageFilter,
    /// Perspective only: the thin lens (depth of field); `None` (the default) for a
    /// pinhole at `position`.
    pub lens: Option<ThinLens>,
}

/// A thin lens: an aperture disk about the camera position, perpendicular to the view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThinLens {
    /// Aperture radius in world units (positive).
    pub radius: f32,
    /// Depth of the plane in focus along the view direction, in world units (positive).
    pub focus_distance: f32,
}

/// A point seen from the camera: where it lands on the image and what light tracing needs.
#[derive(Clone, Copy, Debug)]
pub struct CameraProjection {
    /// Continuous raster position.
    pub raster: Vec2,
    /// Unit direction from the point towards the camera.
    pub dir_to_camera: Vec3,
    /// Distance to the camera (perspective) or to its image plane (orthographic).
    pub distance: f32,
    /// Image-plane-area to solid-angle factor at the camera (perspective; 1 for
    /// orthographic, where the conversion is to the area perpendicular to the view).
    pub image_to_solid_angle: f32,
    /// 1 / distance^2 (perspective), for [`Camera::image_to_surface`] without a division.
    pub inv_distance_sq: f32,
}

impl Camera {
    /// A pinhole camera at `position` looking along `forward`, `up` roughly up, with a
    /// horizontal field of view of `fov_deg` degrees.
    pub fn perspective(
        position: Vec3,
        forward: Vec3,
        up: Vec3,
        width: u32,
        height: u32,
        fov_deg: f32,
    ) -> Camera {
        let (forward, right, up) = basis(forward, up);
        let tan_half = (fov_deg.to_radians() * 0.5).tan();
        Camera {
            position,
            forward,
            right,
            up,
            width,
            height,
            projection: Projection::Perspective,
            image_plane_dist: width as f32 / (2.0 * tan_half),
            pixel_size: 0.0,
            filter: ImageFilter::box_filter(),
            lens: None,
        }
    }

    /// An orthographic camera with the same position and orientation whose image plane is
    /// `plane_width` world units wide.
    pub fn orthographic(
        position: Vec3,
        forward: Vec3,
        up: Vec3,
        width: u32,
        height: u32,
        plane_width: f32,
    ) -> Camera {
        let (forward, right, up) = basis(forward, up);
        Camera {
            position,
            forward,
            right,
            up,
            width,
            height,
            projection: Projection::Orthographic,
            image_plane_dist: 0.0,
            pixel_size: plane_width / width as f32,
            filter: ImageFilter::box_filter(),
            lens: None,
        }
    }

    /// The same camera with reconstruction filter `filter`.
    pub fn with_filter(mut self, filter: ImageFilter) -> Camera {
        self.filter = filter;
        self
    }

    /// The same perspective camera with a thin lens of aperture `radius` focused at depth
    /// `focus_distance` (both positive and finite); `radius` 0 keeps the pinhole.
    /// Orthographic cameras keep no lens.
    pub fn with_thin_lens(mut self, radius: f32, focus_distance: f32) -> Camera {
        self.lens =
            (radius > 0.0 && self.projection == Projection::Perspective).then_some(ThinLens {
                radius,
                focus_distance,
            });
        self
    }

    /// Area pdf, on the lens, of the lens point z_0 (uniform on the aperture disk):
    /// `1 / (pi radius^2)`; 1 for cameras without a lens, whose z_0 is fixed.
    #[inline]
    pub fn lens_pdf_a(&self) -> f32 {
        match self.lens {
            Some(l) => 1.0 / (std::f32::consts::PI * l.radius * l.radius),
            None => 1.0,
        }
    }

    /// The point of the lens that `u` (uniform in the unit square) picks, with density
    /// [`lens_pdf_a`](Self::lens_pdf_a) (Mitsuba's concentric mapping to the disk).
    #[inline]
    pub fn sample_lens(&self, lens: &ThinLens, u: Vec2) -> Vec3 {
        let d = crate::math::sampling::concentric_disc(u) * lens.radius;
        self.position + self.right * d.x + self.up * d.y
    }

    /// The camera ray through `raster`: from the pinhole, or, with a lens, from a lens
    /// point drawn with `lens_sample` (called only then, so that a pinhole camera draws
    /// no random numbers for it).
    #[inline]
    pub fn sample_ray(&self, raster: Vec2, lens_sample: impl FnOnce() -> Vec2) -> Ray {
        match &self.lens {
            None => self.generate_ray(raster),
            Some(lens) => self.lens_ray(lens, raster, self.sample_lens(lens, lens_sample())),
        }
    }

    /// The thin lens's ray through `raster` that starts at lens point `origin`: towards
    /// the point of the focal plane the pinhole sees through `raster`.
    #[inline]
    pub fn lens_ray(&self, lens: &ThinLens, raster: Vec2, origin: Vec3) -> Ray {
        let c = self.centred(raster);
        let d = self.forward * self.image_plane_dist + self.right * c.x + self.up * c.y;
        let focus = self.position + d * (lens.focus_distance / self.image_plane_dist);
        Ray::new(origin, (focus - origin).normalize())
    }

    /// Offset of a raster position from the image centre, in raster units (x right, y up).
    #[inline]
    fn centred(&self, raster: Vec2) -> Vec2 {
        Vec2::new(
            raster.x - 0.5 * self.width as f32,
            0.5 * self.height as f32 - raster.y,
        )
    }

    /// The primary ray through a continuous raster position.
    #[inline]
    pub fn generate_ray(&self, raster: Vec2) -> Ray {
        let c = self.centred(raster);
        match self.projection {
            Projection::Perspective => {
                let d = self.forward * self.image_plane_dist + self.right * c.x + self.up * c.y;
                Ray::new(self.position, d.normalize())
            }
            Projection::Orthographic => {
                let o = self.position + (self.right * c.x + self.up * c.y) * self.pixel_size;
                Ray::new(o, self.forward)
            }
        }
    }

    /// Solid-angle pdf (perspective) with which [`generate_ray`](Self::generate_ray) picks
    /// direction `dir`, for a raster position sampled with unit density: the
    /// image-to-solid-angle factor `(d / cos)^2 / cos` of [tech. rep. (31)]. Equal to the
    /// importance `W_e` of that direction under this normalisation. For the orthographic
    /// camera the direction is fixed and the positional density on the plane
    /// perpendicular to it is returned instead: `1 / pixel_size^2` [tech. rep. 5.2].
    #[inline]
    pub fn pdf_w(&self, dir: Vec3) -> f32 {
        match self.projection {
            Projection::Perspective => {
                let cos = self.forward.dot(dir);
                if cos <= 0.0 {
                    return 0.0;
                }
                let d = self.image_plane_dist / cos;
                d * d / cos
            }
            Projection::Orthographic => 1.0 / (self.pixel_size * self.pixel_size),
        }
    }

    /// The importance `W_e` for a ray leaving the camera along `dir` (same normalisation
    /// as [`pdf_w`](Self::pdf_w): the camera's sampling is perfectly importance-driven).
    #[inline]
    pub fn importance(&self, dir: Vec3) -> f32 {
        self.pdf_w(dir)
    }

    /// True for cameras whose first vertex is a direction rather than a point: the area
    /// conversion of the first segment has no distance factor [tech. rep. 5.2].
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.projection == Projection::Perspective
    }

    /// Where world point `p` lands on the image, if in front of the camera and inside the
    /// image or, with a filter wider than the box, close enough to its border to lie in a
    /// border pixel's support ([`ImageFilter::margin`]).
    #[inline]
    pub fn project(&self, p: Vec3) -> Option<CameraProjection> {
        match self.projection {
            Projection::Perspective => {
                let v = p - self.position;
                let z = v.dot(self.forward);
                if z <= 0.0 {
                    return None;
                }
                let inv_z = 1.0 / z;
                let s = self.image_plane_dist * inv_z;
                let raster = Vec2::new(
                    v.dot(self.right) * s + 0.5 * self.width as f32,
                    0.5 * self.height as f32 - v.dot(self.up) * s,
                );
                if !self.in_reach(raster) {
                    return None;
                }
                let distance = v.length();
                // Two divisions in all (of the six the quotients would take): 1 / z above,
                // 1 / distance here; 1 / cos = distance / z.
                let inv_distance = 1.0 / distance;
                let dir_to_camera = -v * inv_distance;
                let inv_cos = distance * inv_z;
                let d = self.image_plane_dist * inv_cos;
                Some(CameraProjection {
                    raster,
                    dir_to_camera,
                    distance,
                    image_to_solid_angle: d * d * inv_cos,
                    inv_distance_sq: inv_distance * inv_distance,
                })
            }
            Projection::Orthographic => {
                let v = p - self.position;
                let z = v.dot(self.forward);
                if z <= 0.0 {
                    return None;
                }
                let inv = 1.0 / self.pixel_size;
                let raster = Vec2::new(
                    v.dot(self.right) * inv + 0.5 * self.width as f32,
                    0.5 * self.height as f32 - v.dot(self.up) * inv,
                );
                if !self.in_reach(raster) {
                    return None;
                }
                Some(CameraProjection {
                    raster,
                    dir_to_camera: -self.forward,
                    distance: z,
                    image_to_solid_angle: 1.0,
                    inv_distance_sq: 1.0 / (z * z),
                })
            }
        }
    }

    /// Where world point `p` lands on the image when seen from lens point `lens_point` of
    /// `lens`: the raster position of the focal-plane point on the line from the lens
    /// point through `p` (the image of `p` through that part of the lens), with the
    /// direction, distance and factors of that line as [`project`](Self::project) gives
    /// them for the pinhole.
    #[inline]
    pub fn project_through_lens(
        &self,
        lens: &ThinLens,
        p: Vec3,
        lens_point: Vec3,
    ) -> Option<CameraProjection> {
        let v = p - lens_point;
        let z = v.dot(self.forward);
        if z <= 0.0 {
            return None;
        }
        let inv_z = 1.0 / z;
        // The focal-plane point, relative to the lens centre, seen from the pinhole.
        let w = (lens_point - self.position) + v * (lens.focus_distance * inv_z);
        let s = self.image_plane_dist / lens.focus_distance;
        let raster = Vec2::new(
            w.dot(self.right) * s + 0.5 * self.width as f32,
            0.5 * self.height as f32 - w.dot(self.up) * s,
        );
        if !self.in_reach(raster) {
            return None;
        }
        let distance = v.length();
        let inv_distance = 1.0 / distance;
        let inv_cos = distance * inv_z;
        let d = self.image_plane_dist * inv_cos;
        Some(CameraProjection {
            raster,
            dir_to_camera: -v * inv_distance,
            distance,
            image_to_solid_angle: d * d * inv_cos,
            inv_distance_sq: inv_distance * inv_distance,
        })
    }

    /// Inverse of [`project`](Self::project) for a point at depth `depth` along the ray
    /// through `raster`: the world point the ray reaches after `depth` units of distance.
    #[inline]
    pub fn raster_to_world(&self, raster: Vec2, depth: f32) -> Vec3 {
        self.generate_ray(raster).at(depth)
    }

    /// True for raster positions some pixel's filter support contains: inside the image
    /// for the box, within [`ImageFilter::margin`] of it otherwise.
    #[inline]
    pub fn in_reach(&self, raster: Vec2) -> bool {
        let m = self.filter.margin();
        if m == 0.0 {
            return self.in_image(raster);
        }
        raster.x > -m
            && raster.y > -m
            && raster.x < self.width as f32 + m
            && raster.y < self.height as f32 + m
    }

    #[inline]
    pub fn in_image(&self, raster: Vec2) -> bool {
        raster.x >= 0.0
            && raster.y >= 0.0
            && raster.x < self.width as f32
            && raster.y < self.height as f32
    }

    /// Pixel index (row-major, row 0 at the top) of a raster position inside the image.
    #[inline]
    pub fn pixel_index(&self, raster: Vec2) -> usize {
        let x = (raster.x as u32).min(self.width - 1);
        let y = (raster.y as u32).min(self.height - 1);
        (y * self.width + x) as usize
    }
}

/// Orthonormal (forward, right, up) from a view direction and an approximate up vector.
fn basis(forward: Vec3, up: Vec3) -> (Vec3, Vec3, Vec3) {
    let forward = forward.normalize();
    let right = forward.cross(up).normalize();
    let up = right.cross(forward);
    (forward, right, up)
}

impl Camera {
    /// Density, per unit surface area, with which the camera samples a surface point seen
    /// as `proj` whose surface makes cosine `cos_surface` with the direction to the camera:
    /// the image-to-surface factor of light tracing (pixel area 1).
    #[inline]
    pub fn image_to_surface(&self, proj: &CameraProjection, cos_surface: f32) -> f32 {
        match self.projection {
            Projection::Perspective => {
                proj.image_to_solid_angle * cos_surface.abs() * proj.inv_distance_sq
            }
            Projection::Orthographic => cos_surface.abs() / (self.pixel_size * self.pixel_size),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cams() -> Vec<Camera> {
        let pos = Vec3::new(-0.0439815, -4.12529, 0.222539);
        let fwd = Vec3::new(0.00688625, 0.998505, -0.0542161);
        let up = Vec3::new(3.73896e-4, 0.0542148, 0.998529);
        vec![
            Camera::perspective(pos, fwd, up, 1024, 512, 45.0),
            Camera::orthographic(pos, fwd, up, 1024, 512, 3.0),
        ]
    }

    #[test]
    fn raster_world_round_trip_at_corners_and_centre() {
        for cam in cams() {
            let (w, h) = (cam.width as f32, cam.height as f32);
            let pts = [
                Vec2::new(0.5, 0.5),
                Vec2::new(w - 0.5, 0.5),
                Vec2::new(0.5, h - 0.5),
                Vec2::new(w - 0.5, h - 0.5),
                Vec2::new(w * 0.5, h * 0.5),
            ];
            for r in pts {
                for depth in [0.5f32, 4.0, 9.0] {
                    let p = cam.raster_to_world(r, depth);
                    let proj = cam.project(p).expect("point must project into the image");
                    assert!(
                        (proj.raster - r).length() < 2e-2,
                        "{:?} {:?} -> {:?}",
                        cam.projection,
                        r,
                        proj.raster
                    );
                    // the direction back to the camera retraces the primary ray
                    let ray = cam.generate_ray(r);
                    assert!((proj.dir_to_camera + ray.dir).length() < 1e-4);
                }
            }
        }
    }

    #[test]
    fn row_zero_is_top_and_column_zero_is_left() {
        for cam in cams() {
            let top = cam.generate_ray(Vec2::new(512.0, 0.5));
            let bottom = cam.generate_ray(Vec2::new(512.0, 511.5));
            let left = cam.generate_ray(Vec2::new(0.5, 256.0));
            let right = cam.generate_ray(Vec2::new(1023.5, 256.0));
            assert!(top.at(4.0).z > bottom.at(4.0).z);
            assert!(left.at(4.0).x < right.at(4.0).x);
        }
    }

    #[test]
    fn pixels_are_square_on_non_square_images() {
        let cam = &cams()[0];
        let c = cam.raster_to_world(Vec2::new(512.0, 256.0), 4.0);
        let dx = cam.raster_to_world(Vec2::new(513.0, 256.0), 4.0) - c;
        let dy = cam.raster_to_world(Vec2::new(512.0, 257.0), 4.0) - c;
        assert!((dx.length() / dy.length() - 1.0).abs() < 1e-3);
    }

    #[test]
    fn perspective_pdf_matches_the_solid_angle_of_the_image() {
        // Sum over pixels of 1 / pdf_w (= solid angle of a pixel) must equal the analytic
        // solid angle of the rectangular image pyramid: 4 asin(w h / sqrt((w^2+4f^2)(h^2+4f^2))).
        let cam = &cams()[0];
        let (w, h, f) = (1024.0f64, 512.0f64, cam.image_plane_dist as f64);
        let mut total = 0.0f64;
        for j in 0..512 {
            for i in 0..1024 {
                let d = cam
                    .generate_ray(Vec2::new(i as f32 + 0.5, j as f32 + 0.5))
                    .dir;
                total += 1.0 / cam.pdf_w(d) as f64;
            }
        }
        let exact = 4.0 * (w * h / ((w * w + 4.0 * f * f) * (h * h + 4.0 * f * f)).sqrt()).asin();
        assert!((total - exact).abs() / exact < 1e-4, "{total} vs {exact}");
    }
}
