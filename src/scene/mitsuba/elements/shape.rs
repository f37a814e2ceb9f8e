//! Shapes: meshes (OBJ, PLY, serialized) and Mitsuba's analytic shapes, placed in the
//! world and given their material, emission and texture coordinates. Spheres and disks
//! stay analytic where `to_world` keeps their shape (tessellated otherwise, warned);
//! cylinders are analytic (a `to_world` that would make them elliptic is refused);
//! rectangles and cubes are triangles.

use std::rc::Rc;

use glam::DVec3;

use super::super::parser::quote_path;
use super::super::parser::Node;
use super::super::transform::Transform;
use super::checks::world_point;
use super::props::Props;
use super::{Loader, DISK_SEGMENTS, SPHERE_RINGS, SPHERE_SEGMENTS};
use crate::error::{quote, Result};
use crate::geometry::{Primitive, Shape, SurfaceAttributes};
use crate::light::{Light, TexturedTriangle};
use crate::math::{Rgb, Vec2, Vec3};
use crate::scene::mesh::{self, TriMesh};
use crate::scene::serialized;

impl Loader<'_> {
    pub(super) fn shape(&mut self, node: &Rc<Node>) -> Result<()> {
        let ty = node.attr("type").unwrap_or("");
        match ty {
            "shapegroup" => return self.shapegroup(node).map(|_| ()),
            "instance" => return self.instance(node),
            _ => {}
        }
        if !matches!(
            ty,
            "obj" | "ply" | "serialized" | "rectangle" | "cube" | "sphere" | "disk" | "cylinder"
        ) {
            let what = match ty {
                "heightfield" | "hair" | "bsplinecurve" | "linearcurve" | "sdfgrid"
                | "ellipsoids" | "ellipsoidsmesh" => "not supported by Weld's shapes",
                _ => "unknown shape plugin",
            };
            return self.unsupported(node, what, "the shape is skipped");
        }
        let p = Props::new(node)?;
        let to_world = p.transform("to_world")?.unwrap_or_default();
        if !to_world.is_affine() {
            self.warn(
                &node.loc,
                format!(
                    "{}: the projective part of to_world is ignored",
                    node.describe()
                ),
            );
        }
        let flip = p.boolean("flip_normals")?.unwrap_or(false);
        let mut material = None;
        let mut radiance = None;
        // A textured radiance (the constant part is then 1).
        let mut radiance_texture = None;
        let mut has_emitter = false;
        // The interior and exterior media, when given.
        let mut media = [None, None];
        for (i, obj) in p.objects.iter().enumerate() {
            let t = self.resolve(obj)?;
            match t.tag.as_str() {
                "bsdf" => {
                    if material.is_some() {
                        return Err(
                            obj.error(format!("{} has more than one <bsdf>", node.describe()))
                        );
                    }
                    p.objects_used[i].set(true);
                    material = Some(self.bsdf(&t)?);
                }
                "emitter" => {
                    if radiance.is_some() {
                        return Err(
                            obj.error(format!("{} has more than one <emitter>", node.describe()))
                        );
                    }
                    p.objects_used[i].set(true);
                    has_emitter = true;
                    if let Some((r, tex)) = self.area_emitter(&t)? {
                        radiance = Some(r);
                        radiance_texture = tex;
                    }
                    if radiance_texture.is_some() && matches!(ty, "sphere" | "disk" | "cylinder") {
                        return Err(t.error(format!(
                            "a textured radiance on a {ty} is not supported: Weld's {ty} lights                              emit a constant radiance (give the emitter to a mesh or a                              rectangle)"
                        )));
                    }
                }
                "medium" => {
                    p.objects_used[i].set(true);
                    self.shape_medium(node, obj, &t, &mut media)?;
                }
                _ => {}
            }
        }
        let material = match material {
            Some(m) => m,
            // Mitsuba 3: an emitter without a BSDF reflects nothing.
            None if has_emitter => self.emitter_material(),
            None => self.default_material(),
        };
        let material = self.material_with_media(material, media);
        let emits = radiance.is_some_and(|r| r.max_element() > 0.0);
        let analytic_flip = flip ^ (to_world.det3() < 0.0);
        let tris: Vec<([DVec3; 3], SurfaceAttributes)> = match ty {
            "obj" | "ply" | "serialized" => {
                let (name, fnode) = p
                    .string("filename")?
                    .ok_or_else(|| node.error("missing parameter 'filename'"))?;
                let mut face_normals = p.boolean("face_normals")?.unwrap_or(false);
                // Mitsuba flips OBJ texture coordinates by default (v = 0 at the top).
                let flip_uv = ty == "obj" && p.boolean("flip_tex_coords")?.unwrap_or(true);
                let shape_index = if ty == "serialized" {
                    let i = p.int("shape_index")?.unwrap_or(0);
                    let at = p.find("shape_index").unwrap_or(node);
                    u32::try_from(i)
                        .map_err(|_| at.error(format!("shape_index must be in 0..2^32, got {i}")))?
                } else {
                    0
                };
                if ty == "obj" {
                    p.consume(&["collapse"]);
                }
                let path = self.doc.resolve_path(fnode, name);
                let m = match ty {
                    "obj" => mesh::load_obj(&path),
                    "ply" => mesh::load_ply(&path),
                    _ => serialized::load_serialized(&path, shape_index).map(|s| {
                        face_normals |= s.face_normals;
                        s.mesh
                    }),
                }
                .map_err(|e| {
                    fnode.loc.error(format!(
                        "{}: cannot load mesh '{}' ({}): {e}",
                        node.describe(),
                        quote(name),
                        quote_path(&path)
                    ))
                })?;
                if m.triangles.is_empty() {
                    self.warn(
                        &fnode.loc,
                        format!(
                            "{}: mesh '{}' has no triangles",
                            node.describe(),
                            quote(name)
                        ),
                    );
                }
                mesh_triangles(&m, &to_world, face_normals, flip, flip_uv)
            }
            "rectangle" => {
                let c = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                    .map(|(x, y)| DVec3::new(x, y, 0.0));
                // Mitsuba's parameterisation: uv = ((x + 1) / 2, (y + 1) / 2).
                let uv = c.map(|p| Vec2::new(0.5 * (p.x as f32 + 1.0), 0.5 * (p.y as f32 + 1.0)));
                place(
                    &[
                        ([c[0], c[1], c[2]], [uv[0], uv[1], uv[2]]),
                        ([c[0], c[2], c[3]], [uv[0], uv[2], uv[3]]),
                    ],
                    &to_world,
                    analytic_flip,
                )
            }
            "disk" => {
                check_extent(&to_world, 2, node)?;
                // Analytic (intersection, Mitsuba's uv and normal) when to_world keeps it
                // circular; an ellipse is tessellated, with a warning.
                match analytic_disk(&to_world, flip) {
                    Ok(disk) => {
                        self.finish(&p);
                        let light = radiance.filter(|_| emits);
                        self.push_analytic(disk, material, light.unwrap_or(Rgb::ZERO));
                        return Ok(());
                    }
                    Err(NotAnalytic::TooSmall(r)) if emits => {
                        return Err(too_small_to_emit(node, r))
                    }
                    Err(NotAnalytic::TooSmall(r)) => {
                        self.finish(&p);
                        self.warn(
                            &node.loc,
                            format!(
                                "{}: its radius in world space, {r:e}, is too small for single \
                                 precision (its area underflows): the disk is skipped",
                                node.describe()
                            ),
                        );
                        return Ok(());
                    }
                    Err(NotAnalytic::Distorted) => self.warn(
                        &node.loc,
                        format!(
                            "{}: to_world does not keep the disk circular: tessellated",
                            node.describe()
                        ),
                    ),
                }
                // Mitsuba's parameterisation uv = (r, phi / 2 pi), at the vertices.
                let pt = |i: usize| {
                    let a = std::f64::consts::TAU * i as f64 / DISK_SEGMENTS as f64;
                    DVec3::new(a.cos(), a.sin(), 0.0)
                };
                let v = |i: f32| i / DISK_SEGMENTS as f32;
                let local: Vec<_> = (0..DISK_SEGMENTS)
                    .map(|i| {
                        let f = i as f32;
                        (
                            [DVec3::ZERO, pt(i), pt(i + 1)],
                            [
                                Vec2::new(0.0, v(f + 0.5)),
                                Vec2::new(1.0, v(f)),
                                Vec2::new(1.0, v(f + 1.0)),
                            ],
                        )
                    })
                    .collect();
                place(&local, &to_world, analytic_flip)
            }
            "cylinder" => {
                self.cylinder(node, &p, &to_world, flip, material, emits)?;
                return Ok(());
            }
            "cube" => place(&cube(), &to_world, analytic_flip),
            "sphere" => {
                let center = p.vector("center")?.unwrap_or(DVec3::ZERO);
                let radius = p.float("radius")?.unwrap_or(1.0);
                if radius <= 0.0 {
                    return Err(p
                        .find("radius")
                        .unwrap_or(node)
                        .error("the radius must be positive"));
                }
                let t = to_world
                    .then_before(Transform::translate(center))
                    .then_before(Transform::scale(DVec3::splat(radius)));
                check_extent(&t, 3, node)?;
                // Analytic when to_world keeps it a sphere; a sphere that does not emit has
                // only outward normals there, so a flipped one stays tessellated.
                match analytic_sphere(&t, flip) {
                    Ok(sphere) if emits || !flip => {
                        self.finish(&p);
                        let light = radiance.filter(|_| emits);
                        self.push_analytic(sphere, material, light.unwrap_or(Rgb::ZERO));
                        return Ok(());
                    }
                    Ok(_) => {}
                    Err(NotAnalytic::TooSmall(r)) if emits => {
                        return Err(too_small_to_emit(node, r));
                    }
                    Err(NotAnalytic::TooSmall(r)) => {
                        self.finish(&p);
                        self.warn(
                            &node.loc,
                            format!(
                                "{}: its radius in world space, {r:e}, is too small for single \
                                 precision (its area underflows): the sphere is skipped",
                                node.describe()
                            ),
                        );
                        return Ok(());
                    }
                    Err(NotAnalytic::Distorted) => self.warn(
                        &node.loc,
                        format!(
                            "{}: to_world scales the sphere non-uniformly or shears it: \
                             tessellated",
                            node.describe()
                        ),
                    ),
                }
                place(&sphere(), &t, analytic_flip)
            }
            _ => Vec::new(),
        };
        self.finish(&p);
        if self.leaves_out(material, emits) {
            return Ok(());
        }
        let (count, mut kept) = (tris.len(), 0);
        for ([a, b, c], attributes) in tris {
            let vertex = |v: DVec3| world_point(v, node, "a triangle's vertex");
            let (a, b, c) = (vertex(a)?, vertex(b)?, vertex(c)?);
            let area = 0.5 * (b - a).cross(c - a).length();
            if !(area > 0.0 && (1.0 / area).is_finite()) {
                self.degenerate += 1;
                continue;
            }
            kept += 1;
            let light = if emits {
                let id = self.lights.len() as u32;
                let light = match &radiance_texture {
                    None => Light::area(a, b, c, radiance.unwrap_or(Rgb::ZERO)),
                    Some(tex) => {
                        let uvs = match attributes {
                            SurfaceAttributes::Triangle { uvs: Some(uv), .. } => uv,
                            _ => [Vec2::ZERO; 3],
                        };
                        // The area was checked above: the light exists.
                        let t = TexturedTriangle::new(a, b, c, uvs, tex.clone())
                            .ok_or_else(|| node.error("a degenerate emitting triangle"))?;
                        Light::TexturedArea(std::sync::Arc::new(t))
                    }
                };
                self.lights.push(light);
                Some(id)
            } else {
                None
            };
            self.primitives.push(Primitive {
                shape: Shape::Triangle { a, b, c },
                material,
                light,
            });
            self.attributes.push(attributes);
        }
        if emits && count > 0 && kept == 0 {
            return Err(node.error(
                "every triangle of this emitting shape is degenerate (zero area in single \
                 precision after to_world), so it cannot emit",
            ));
        }
        Ok(())
    }
}

/// The error for an emitting sphere or disk of world-space radius `r` whose area is not
/// a normal f32 (it could not emit: its pdfs divide by the area).
fn too_small_to_emit(node: &Node, r: f64) -> crate::Error {
    node.error(format!(
        "an emitter of radius {r:e} in world space is too small for single precision \
         (its area underflows), so it could not emit"
    ))
}

/// Refuses an analytic shape (the unit sphere, or with `axes` 2 the unit disk, placed by
/// `t`) whose bounding box reaches beyond the largest world coordinate.
fn check_extent(t: &Transform, axes: usize, node: &Node) -> Result<()> {
    let c = t.point(DVec3::ZERO);
    let cols = [DVec3::X, DVec3::Y, DVec3::Z].map(|a| t.vector(a));
    let mut half = DVec3::ZERO;
    for col in &cols[..axes] {
        half += *col * *col;
    }
    let half = DVec3::new(half.x.sqrt(), half.y.sqrt(), half.z.sqrt());
    for v in [c - half, c + half] {
        world_point(v, node, "the shape's extent")?;
    }
    Ok(())
}

/// An analytic sphere or disk in world space, with its local axes for Mitsuba's
/// texture coordinates.
enum Analytic {
    /// `inward`: as a light it emits towards its inside (`flip_normals`).
    Sphere {
        center: Vec3,
        radius: f32,
        axes: [Vec3; 3],
        inward: bool,
    },
    Disk {
        center: Vec3,
        normal: Vec3,
        radius: f32,
        axes: [Vec3; 2],
    },
}

impl Analytic {
    fn shape(&self) -> Shape {
        match *self {
            Analytic::Sphere { center, radius, .. } => Shape::Sphere { center, radius },
            Analytic::Disk {
                center,
                normal,
                radius,
                ..
            } => Shape::Disk {
                center,
                normal,
                radius,
            },
        }
    }

    fn attributes(&self) -> SurfaceAttributes {
        match *self {
            Analytic::Sphere { center, axes, .. } => SurfaceAttributes::Sphere { center, axes },
            Analytic::Disk {
                center,
                radius,
                axes,
                ..
            } => SurfaceAttributes::Disk {
                center,
                axes,
                radius,
            },
        }
    }

    fn light(&self, radiance: Rgb) -> Light {
        match *self {
            Analytic::Sphere {
                center,
                radius,
                inward,
                ..
            } => Light::sphere(center, radius, inward, radiance),
            Analytic::Disk {
                center,
                normal,
                radius,
                ..
            } => Light::disk(center, normal, radius, radiance),
        }
    }
}

impl Loader<'_> {
    /// Mitsuba 3's `cylinder` (`p0`, `p1`, `radius`; an open tube), analytic. Mitsuba
    /// places the unit tube (radius 1 about z in [0, 1]) by to_world * translate(p0) *
    /// frame(p1 - p0) * scale(radius, radius, |p1 - p0|), the frame built from the
    /// direction as its `coordinate_system` does (Duff et al. 2017), and keeps the
    /// rotation and the scales of that: the frame fixes where u = 0 lies. A to_world that
    /// shears the tube or scales it unequally across its axis is refused (Mitsuba warns
    /// and renders a circular tube), and so is an emitting cylinder (Weld has no cylinder
    /// light). A mirror turns the normal inwards, as `flip_normals` does.
    fn cylinder(
        &mut self,
        node: &Node,
        p: &Props,
        to_world: &Transform,
        flip: bool,
        material: u32,
        emits: bool,
    ) -> Result<()> {
        let p0 = p.vector("p0")?.unwrap_or(DVec3::ZERO);
        let p1 = p.vector("p1")?.unwrap_or(DVec3::Z);
        let radius = p.float("radius")?.unwrap_or(1.0);
        self.finish(p);
        if emits {
            return self.unsupported(
                node,
                "an emitting cylinder is not supported (Weld has no cylinder light)",
                "the shape is skipped",
            );
        }
        let d = p1 - p0;
        let len = d.length();
        if !(len > 0.0) {
            return Err(p
                .find("p1")
                .unwrap_or(node)
                .error("p0 and p1 must differ (the cylinder's axis has no length)"));
        }
        if radius <= 0.0 {
            return Err(p
                .find("radius")
                .unwrap_or(node)
                .error("the radius must be positive"));
        }
        let [s, t] = mitsuba_basis(d / len);
        let x = to_world.vector(s * radius);
        let y = to_world.vector(t * radius);
        let z = to_world.vector(d);
        let (r, l) = (x.length(), z.length());
        let circular = r > 0.0
            && l > 0.0
            && (y.length() - r).abs() <= SIMILAR * r
            && x.dot(y).abs() <= SIMILAR * r * r
            && x.dot(z).abs() <= SIMILAR * r * l
            && y.dot(z).abs() <= SIMILAR * r * l;
        if !circular {
            return self.unsupported(
                node,
                "a to_world that shears the cylinder or scales it unequally across its axis is not supported (the tube would not stay circular)",
                "the shape is skipped",
            );
        }
        let base = world_point(to_world.point(p0), node, "the cylinder's p0")?;
        world_point(to_world.point(p1), node, "the cylinder's p1")?;
        let (radius_w, length_w) = (r as f32, l as f32);
        if !(radius_w.is_normal() && length_w.is_normal()) {
            self.warn(
                &node.loc,
                format!(
                    "{}: its radius or length in world space is too small for single precision: the cylinder is skipped",
                    node.describe()
                ),
            );
            return Ok(());
        }
        let axes = [x / r, y / r, z / l].map(|a| a.as_vec3());
        let shape = Shape::Cylinder {
            base,
            axis: axes[2],
            radius: radius_w,
            length: length_w,
            inward: flip ^ (x.cross(y).dot(z) < 0.0),
        };
        let b = shape.bounds();
        for v in [b.min, b.max] {
            world_point(v.as_dvec3(), node, "the cylinder's extent")?;
        }
        self.primitives.push(Primitive {
            shape,
            material,
            light: None,
        });
        self.attributes.push(SurfaceAttributes::Cylinder {
            base,
            axes,
            length: length_w,
        });
        Ok(())
    }

    /// Adds an analytic shape: one primitive, and one light when `radiance` is not black.
    fn push_analytic(&mut self, a: Analytic, material: u32, radiance: Rgb) {
        if self.leaves_out(material, radiance.max_element() > 0.0) {
            return;
        }
        let light = (radiance.max_element() > 0.0).then(|| {
            let id = self.lights.len() as u32;
            self.lights.push(a.light(radiance));
            id
        });
        self.primitives.push(Primitive {
            shape: a.shape(),
            material,
            light,
        });
        self.attributes.push(a.attributes());
    }
}

/// The tangent vectors Mitsuba 3's `coordinate_system` gives the unit vector `n` (Duff et
/// al., "Building an orthonormal basis, revisited", JCGT 2017): (s, t, n) is right-handed.
fn mitsuba_basis(n: DVec3) -> [DVec3; 2] {
    let sign = 1f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    [
        DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        DVec3::new(b, sign + n.y * n.y * a, -n.y),
    ]
}

/// Relative tolerance within which a transform counts as a similarity (equal axis lengths,
/// orthogonal axes).
const SIMILAR: f64 = 1e-6;

/// Why a placed sphere or disk is not kept analytic.
enum NotAnalytic {
    /// `to_world` scales it non-uniformly or shears it.
    Distorted,
    /// Its world-space radius makes its area (or 1 / area) not a normal f32.
    TooSmall(f64),
}

/// Whether unit-sphere axes mapped to `axes` keep their lengths equal and their angles
/// right, within [`SIMILAR`]; their common length.
fn similar(axes: &[DVec3]) -> std::result::Result<f64, NotAnalytic> {
    let r = axes[0].length();
    let shape_kept = r > 0.0
        && axes.iter().all(|a| (a.length() - r).abs() <= SIMILAR * r)
        && axes.iter().enumerate().all(|(i, a)| {
            axes[i + 1..]
                .iter()
                .all(|b| a.dot(*b).abs() <= SIMILAR * r * r)
        });
    if !shape_kept {
        return Err(if r > 0.0 || !r.is_finite() {
            NotAnalytic::Distorted
        } else {
            NotAnalytic::TooSmall(r)
        });
    }
    // Its area (and 1 / area, for a light) must be a normal f32.
    let area = (4.0 * std::f64::consts::PI * r * r) as f32;
    if !(area.is_normal() && (1.0 / area).is_normal()) {
        return Err(NotAnalytic::TooSmall(r));
    }
    Ok(r)
}

/// The unit sphere placed by `t` (centre, radius, to_world), if `t` keeps it a sphere
/// (a uniform scale, rotations, mirrors and translations); `flip` (`flip_normals`) makes a
/// light of it emit inwards.
fn analytic_sphere(t: &Transform, flip: bool) -> std::result::Result<Analytic, NotAnalytic> {
    let axes = [DVec3::X, DVec3::Y, DVec3::Z].map(|a| t.vector(a));
    let r = similar(&axes)?;
    Ok(Analytic::Sphere {
        center: t.point(DVec3::ZERO).as_vec3(),
        radius: r as f32,
        axes: axes.map(|a| (a / r).as_vec3()),
        inward: flip,
    })
}

/// Mitsuba's unit disk (z = 0, normal +z) placed by `t`, if `t` keeps it circular (its x
/// and y axes of equal length and orthogonal); the normal is the transformed +z (inverse
/// transpose, so mirrors turn it as they turn the tessellated disk), negated by `flip`.
fn analytic_disk(t: &Transform, flip: bool) -> std::result::Result<Analytic, NotAnalytic> {
    let axes = [DVec3::X, DVec3::Y].map(|a| t.vector(a));
    let r = similar(&axes)?;
    let n = t.normal(DVec3::Z).normalize_or_zero();
    if n == DVec3::ZERO {
        return Err(NotAnalytic::Distorted);
    }
    Ok(Analytic::Disk {
        center: t.point(DVec3::ZERO).as_vec3(),
        normal: if flip { -n } else { n }.as_vec3(),
        radius: r as f32,
        axes: axes.map(|a| (a / r).as_vec3()),
    })
}

/// World-space triangles of a mesh, wound so that their geometric normal is the normal
/// Mitsuba shades with: the vertex normals' side unless `face_normals`, the winding
/// otherwise; `flip` reverses (and negates the shading normals). The vertex normals are
/// the file's, or where it has none Mitsuba 3's smooth ones computed from the world-space
/// positions ([`mesh::angle_weighted_normals`]). With their attributes: the world-space
/// unit vertex normals (unless `face_normals`; computed ones are left out on a triangle
/// where all three lie within [`FLAT_COSINE`] of its face normal, so flat parts shade
/// exactly flat) and the texture coordinates (v -> 1 - v with `flip_uv`).
fn mesh_triangles(
    m: &TriMesh,
    t: &Transform,
    face_normals: bool,
    flip: bool,
    flip_uv: bool,
) -> Vec<([DVec3; 3], SurfaceAttributes)> {
    let pts: Vec<DVec3> = m.positions.iter().map(|p| t.point(p.as_dvec3())).collect();
    let computed = !face_normals && m.normals.is_none();
    let normals: Option<Vec<DVec3>> = match &m.normals {
        _ if face_normals => None,
        Some(ns) => Some(ns.iter().map(|n| t.normal(n.as_dvec3())).collect()),
        None => Some(mesh::angle_weighted_normals(&pts, &m.triangles)),
    };
    let unit: Option<Vec<Vec3>> = normals.as_ref().map(|ns| {
        ns.iter()
            .map(|n| {
                let n = n.normalize_or_zero().as_vec3();
                if flip {
                    -n
                } else {
                    n
                }
            })
            .collect()
    });
    let uvs: Option<Vec<Vec2>> = m.uvs.as_ref().map(|ts| {
        ts.iter()
            .map(|t| {
                if flip_uv {
                    Vec2::new(t.x, 1.0 - t.y)
                } else {
                    *t
                }
            })
            .collect()
    });
    m.triangles
        .iter()
        .map(|&[i, j, k]| {
            let (a, b, c) = (pts[i as usize], pts[j as usize], pts[k as usize]);
            let mut swap = flip;
            if let Some(ns) = &normals {
                let s = ns[i as usize] + ns[j as usize] + ns[k as usize];
                if s.dot((b - a).cross(c - a)) < 0.0 {
                    swap = !swap;
                }
            }
            let order = if swap { [i, k, j] } else { [i, j, k] };
            let face = (b - a).cross(c - a).normalize_or_zero();
            let vertex_normals = match (&normals, &unit) {
                (Some(ns), Some(us)) => {
                    let flat = computed
                        && [i, j, k]
                            .iter()
                            .all(|&v| ns[v as usize].dot(face) > FLAT_COSINE);
                    (!flat).then(|| order.map(|v| us[v as usize]))
                }
                _ => None,
            };
            let attributes = if vertex_normals.is_none() && uvs.is_none() {
                SurfaceAttributes::None
            } else {
                SurfaceAttributes::Triangle {
                    normals: vertex_normals,
                    uvs: uvs.as_ref().map(|u| order.map(|v| u[v as usize])),
                }
            };
            (order.map(|v| pts[v as usize]), attributes)
        })
        .collect()
}

/// Cosine above which a computed vertex normal counts as its triangle's face normal (0.5
/// degrees apart): a triangle whose three computed normals are all that close shades flat,
/// so that a quad whose corners are a little out of plane (the shared `cbox` scene's red
/// wall, 0.24 degrees) renders as a flat wall. Mitsuba interpolates them; the Lambert
/// factor differs by at most a relative tan(theta) * 0.0087 (0.0087 rad is 0.5 degrees),
/// on such triangles only.
const FLAT_COSINE: f64 = 0.999_961_923;

/// A local triangle with its vertex texture coordinates.
type UvTriangle = ([DVec3; 3], [Vec2; 3]);

/// Transforms local triangles to world space, reversing the winding when `flip`.
fn place(local: &[UvTriangle], t: &Transform, flip: bool) -> Vec<([DVec3; 3], SurfaceAttributes)> {
    local
        .iter()
        .map(|&([a, b, c], [ta, tb, tc])| {
            let (a, b, c) = (t.point(a), t.point(b), t.point(c));
            let (tri, uvs) = if flip {
                ([a, c, b], [ta, tc, tb])
            } else {
                ([a, b, c], [ta, tb, tc])
            };
            (
                tri,
                SurfaceAttributes::Triangle {
                    normals: None,
                    uvs: Some(uvs),
                },
            )
        })
        .collect()
}

/// Winds (a, b, c) so that its normal points along `out`.
fn outward(tri: [DVec3; 3], uv: [Vec2; 3], out: DVec3) -> UvTriangle {
    let [a, b, c] = tri;
    if (b - a).cross(c - a).dot(out) < 0.0 {
        ([a, c, b], [uv[0], uv[2], uv[1]])
    } else {
        (tri, uv)
    }
}

/// The cube [-1, 1]^3, normals outwards, each face covering [0, 1]^2 in uv.
fn cube() -> Vec<UvTriangle> {
    let mut v = Vec::with_capacity(12);
    let t = [
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(1.0, 1.0),
        Vec2::new(0.0, 1.0),
    ];
    for axis in 0..3 {
        for s in [-1.0, 1.0] {
            let mut n = DVec3::ZERO;
            n[axis] = s;
            let mut u = DVec3::ZERO;
            u[(axis + 1) % 3] = 1.0;
            let mut w = DVec3::ZERO;
            w[(axis + 2) % 3] = 1.0;
            let q = [n - u - w, n + u - w, n + u + w, n - u + w];
            v.push(outward([q[0], q[1], q[2]], [t[0], t[1], t[2]], n));
            v.push(outward([q[0], q[2], q[3]], [t[0], t[2], t[3]], n));
        }
    }
    v
}

/// The unit sphere as a UV grid, normals outwards (pole triangles of zero area are left
/// out), with Mitsuba's parameterisation (phi / 2 pi, theta / pi) at the vertices.
fn sphere() -> Vec<UvTriangle> {
    let p = |i: usize, j: usize| {
        let th = std::f64::consts::PI * i as f64 / SPHERE_RINGS as f64;
        let ph = std::f64::consts::TAU * j as f64 / SPHERE_SEGMENTS as f64;
        DVec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos())
    };
    let uv = |i: usize, j: usize| {
        Vec2::new(
            j as f32 / SPHERE_SEGMENTS as f32,
            i as f32 / SPHERE_RINGS as f32,
        )
    };
    let mut v = Vec::new();
    for i in 0..SPHERE_RINGS {
        for j in 0..SPHERE_SEGMENTS {
            let q = [p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1)];
            let t = [uv(i, j), uv(i + 1, j), uv(i + 1, j + 1), uv(i, j + 1)];
            if i > 0 {
                v.push(outward(
                    [q[0], q[1], q[3]],
                    [t[0], t[1], t[3]],
                    q[0] + q[1] + q[3],
                ));
            }
            if i + 1 < SPHERE_RINGS {
                v.push(outward(
                    [q[1], q[2], q[3]],
                    [t[1], t[2], t[3]],
                    q[1] + q[2] + q[3],
                ));
            }
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn analytic_tessellations_face_outwards() {
        for (t, _) in cube() {
            let n = (t[1] - t[0]).cross(t[2] - t[0]);
            assert!(n.dot(t[0] + t[1] + t[2]) > 0.0);
        }
        let s = sphere();
        assert_eq!(s.len(), SPHERE_SEGMENTS * (2 * SPHERE_RINGS - 2));
        for (t, _) in &s {
            let n = (t[1] - t[0]).cross(t[2] - t[0]);
            assert!(n.length() > 0.0);
            assert!(n.dot(t[0] + t[1] + t[2]) > 0.0);
        }
    }

    /// A mesh without normals gets the angle-weighted ones (a tetrahedron's vertex 0:
    /// three right angles, normal -(1, 1, 1) / sqrt 3), flipped with `flip_normals`;
    /// `face_normals` keeps it flat, and a planar mesh stays flat.
    #[test]
    fn meshes_without_normals_shade_smoothly_unless_face_normals() {
        let tetra = crate::scene::mesh::parse_obj(
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
        )
        .unwrap();
        let id = Transform::default();
        let first_normal = |tris: &[([DVec3; 3], SurfaceAttributes)]| match tris[0].1 {
            SurfaceAttributes::Triangle {
                normals: Some(n), ..
            } => Some(n[0]),
            _ => None,
        };
        let want = -Vec3::ONE.normalize();
        let smooth = mesh_triangles(&tetra, &id, false, false, false);
        let n = first_normal(&smooth).expect("computed normals");
        assert!((n - want).length() < 1e-6, "{n:?}");
        assert_eq!(smooth[0].0[0], DVec3::ZERO, "vertex 0 stays first");
        let flipped = mesh_triangles(&tetra, &id, false, true, false);
        let n = first_normal(&flipped).expect("computed normals");
        assert!((n + want).length() < 1e-6, "{n:?}");
        let faceted = mesh_triangles(&tetra, &id, true, false, false);
        assert!(faceted.iter().all(|t| t.1 == SurfaceAttributes::None));
        let quad =
            crate::scene::mesh::parse_obj(b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n")
                .unwrap();
        let flat = mesh_triangles(&quad, &id, false, false, false);
        assert!(flat.iter().all(|t| t.1 == SurfaceAttributes::None));
    }
}
