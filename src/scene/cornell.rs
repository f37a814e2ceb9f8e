//! The built-in scenes: the reference Cornell box family (exactly as
//! `../shared/specs/cornell-box.md` defines it) and a white furnace.

use super::{CameraSettings, Scene};
use crate::bsdf::Material;
use crate::camera::{Camera, Projection};
use crate::error::{Error, Result};
use crate::geometry::{Primitive, Shape};
use crate::light::Light;
use crate::math::{Rgb, Vec3};

/// One option bit of the Cornell box family.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flag {
    LightCeiling,
    LightSun,
    LightPoint,
    LightBackground,
    LargeMirror,
    LargeGlass,
    SmallMirror,
    SmallGlass,
    GlossyFloor,
}

impl Flag {
    pub const ALL: [Flag; 9] = [
        Flag::LightCeiling,
        Flag::LightSun,
        Flag::LightPoint,
        Flag::LightBackground,
        Flag::LargeMirror,
        Flag::LargeGlass,
        Flag::SmallMirror,
        Flag::SmallGlass,
        Flag::GlossyFloor,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Flag::LightCeiling => "light-ceiling",
            Flag::LightSun => "light-sun",
            Flag::LightPoint => "light-point",
            Flag::LightBackground => "light-background",
            Flag::LargeMirror => "large-mirror",
            Flag::LargeGlass => "large-glass",
            Flag::SmallMirror => "small-mirror",
            Flag::SmallGlass => "small-glass",
            Flag::GlossyFloor => "glossy-floor",
        }
    }

    pub fn description(self) -> &'static str {
        match self {
            Flag::LightCeiling => "area light on the underside of the ceiling light box",
            Flag::LightSun => "directional light (sun)",
            Flag::LightPoint => "point light (removes the light box)",
            Flag::LightBackground => "constant environment light",
            Flag::LargeMirror => "one large mirror sphere",
            Flag::LargeGlass => "one large glass sphere (ignored with large-mirror)",
            Flag::SmallMirror => "small mirror sphere on the left",
            Flag::SmallGlass => "small glass sphere on the right",
            Flag::GlossyFloor => "glossy floor, blue back wall",
        }
    }

    fn bit(self) -> u32 {
        1 << (self as u32)
    }
}

/// A set of flags.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Flags(u32);

impl Flags {
    pub fn of(flags: &[Flag]) -> Flags {
        Flags(flags.iter().fold(0, |acc, f| acc | f.bit()))
    }

    pub fn has(self, f: Flag) -> bool {
        self.0 & f.bit() != 0
    }

    /// The spec's default flags: light-ceiling, small-mirror, small-glass.
    pub fn default_box() -> Flags {
        Flags::of(&[Flag::LightCeiling, Flag::SmallMirror, Flag::SmallGlass])
    }

    /// SmallVCM's presets 0 to 3.
    pub fn preset(i: usize) -> Option<Flags> {
        use Flag::*;
        Some(match i {
            0 => Flags::of(&[GlossyFloor, SmallMirror, SmallGlass, LightSun]),
            1 => Flags::of(&[GlossyFloor, LargeMirror, LightCeiling]),
            2 => Flags::of(&[GlossyFloor, SmallMirror, SmallGlass, LightPoint]),
            3 => Flags::of(&[GlossyFloor, SmallMirror, SmallGlass, LightBackground]),
            _ => return None,
        })
    }
}

/// What a built-in name denotes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Builtin {
    Cornell(Flags),
    /// A closed box whose walls emit radiance 1 and reflect with albedo 0.5, seen from
    /// inside: every pixel converges to 1 / (1 - 0.5) = 2 (truncated by the path length).
    Furnace,
    /// The default box with a displaced, finely tessellated sphere (1 036 800 triangles) in
    /// place of the small spheres: a mesh-heavy scene for benchmarks.
    BenchMesh,
}

/// Albedo and emitted radiance of the furnace scene.
pub const FURNACE_ALBEDO: f32 = 0.5;
pub const FURNACE_RADIANCE: f32 = 1.0;

/// The built-in names with a one-line description each, for `weld scenes` (the flags
/// that compose `cornell:FLAG+FLAG` are listed by [`Flag::ALL`]).
pub fn list() -> Vec<(String, String)> {
    let mut v = vec![
        (
            "smallvcm-0".into(),
            "glossy small spheres + sun (directional)".into(),
        ),
        (
            "smallvcm-1".into(),
            "glossy large mirror sphere + ceiling (area)".into(),
        ),
        ("smallvcm-2".into(), "glossy small spheres + point".into()),
        (
            "smallvcm-3".into(),
            "glossy small spheres + background (env. lighting)".into(),
        ),
        (
            "cornell".into(),
            "the default box: light-ceiling + small-mirror + small-glass".into(),
        ),
    ];
    v.push((
        "bench-mesh".into(),
        "the default box with a displaced sphere of 1 036 800 triangles (benchmarks)".into(),
    ));
    v.push((
        "furnace".into(),
        "white furnace: closed emitting box of albedo 0.5, converges to 2 everywhere".into(),
    ));
    v
}

/// Parses a built-in scene name.
pub fn parse_flags(name: &str) -> Result<Builtin> {
    if name == "furnace" {
        return Ok(Builtin::Furnace);
    }
    if name == "bench-mesh" {
        return Ok(Builtin::BenchMesh);
    }
    if name == "cornell" {
        return Ok(Builtin::Cornell(Flags::default_box()));
    }
    if let Some(n) = name.strip_prefix("smallvcm-") {
        if let Some(f) = n.parse::<usize>().ok().and_then(Flags::preset) {
            return Ok(Builtin::Cornell(f));
        }
    }
    if let Some(rest) = name.strip_prefix("cornell:") {
        let mut flags = Flags::default();
        for part in rest.split('+') {
            let f = Flag::ALL
                .iter()
                .copied()
                .find(|f| f.name() == part)
                .ok_or_else(|| {
                    let names: Vec<_> = Flag::ALL.iter().map(|f| f.name()).collect();
                    Error::scene(format!(
                        "unknown Cornell box flag '{}' in scene '{}' (flags: {})",
                        crate::error::quote(part),
                        crate::error::quote(name),
                        names.join(", ")
                    ))
                })?;
            flags = Flags(flags.0 | f.bit());
        }
        if !(flags.has(Flag::LightCeiling)
            || flags.has(Flag::LightSun)
            || flags.has(Flag::LightPoint)
            || flags.has(Flag::LightBackground))
        {
            return Err(Error::scene(format!(
                "scene '{}' has no light: add one of light-ceiling, light-sun, light-point, light-background",
                crate::error::quote(name)
            )));
        }
        return Ok(Builtin::Cornell(flags));
    }
    Err(Error::scene(format!(
        "unknown scene '{}' (built-in scenes: smallvcm-0..smallvcm-3, cornell, cornell:FLAG+FLAG, furnace; see `weld scenes`)",
        crate::error::quote(name)
    )))
}

/// Builds a built-in scene.
pub fn build(name: &str, cam: CameraSettings) -> Result<Scene> {
    match parse_flags(name)? {
        Builtin::Cornell(flags) => build_cornell(name, flags, cam),
        Builtin::Furnace => build_furnace(name, cam),
        Builtin::BenchMesh => {
            let mut scene = build_cornell(name, Flags::of(&[Flag::LightCeiling]), cam)?;
            let mut prims = std::mem::take(&mut scene.primitives);
            displaced_sphere(&mut prims, Vec3::new(0.0, 0.1, -0.55), 0.7, 720, 720, 0);
            Scene::new(
                name.to_string(),
                prims,
                scene.materials,
                scene.lights,
                scene.camera,
            )
        }
    }
}

const CAMERA_POS: Vec3 = Vec3::new(-0.0439815, -4.12529, 0.222539);
const CAMERA_FWD: Vec3 = Vec3::new(0.00688625, 0.998505, -0.0542161);
const CAMERA_UP: Vec3 = Vec3::new(3.73896e-4, 0.0542148, 0.998529);
const CAMERA_FOV: f32 = 45.0;

/// The camera of the built-in box; the orthographic variant's image plane is as wide as
/// the perspective view at the depth of `focus`.
fn box_camera(cam: CameraSettings, focus: Vec3) -> Camera {
    match cam.projection {
        Projection::Perspective => Camera::perspective(
            CAMERA_POS, CAMERA_FWD, CAMERA_UP, cam.width, cam.height, CAMERA_FOV,
        ),
        Projection::Orthographic => {
            let depth = (focus - CAMERA_POS).dot(CAMERA_FWD.normalize());
            let width = 2.0 * (CAMERA_FOV.to_radians() * 0.5).tan() * depth;
            Camera::orthographic(
                CAMERA_POS, CAMERA_FWD, CAMERA_UP, cam.width, cam.height, width,
            )
        }
    }
}

fn build_cornell(name: &str, flags: Flags, cam: CameraSettings) -> Result<Scene> {
    use Flag::*;
    let c = [
        Vec3::new(-1.27029, 1.30455, -1.28002),
        Vec3::new(1.28975, 1.30455, -1.28002),
        Vec3::new(1.28975, 1.30455, 1.28002),
        Vec3::new(-1.27029, 1.30455, 1.28002),
        Vec3::new(-1.27029, -1.25549, -1.28002),
        Vec3::new(1.28975, -1.25549, -1.28002),
        Vec3::new(1.28975, -1.25549, 1.28002),
        Vec3::new(-1.27029, -1.25549, 1.28002),
    ];
    let rgb = |v: f32, w: f32, x: f32| Rgb::new(v, w, x);
    let white = Material::lambert(rgb(0.803922, 0.803922, 0.803922));
    let green = Material::lambert(rgb(0.156863, 0.803922, 0.172549));
    let red = Material::lambert(rgb(0.803922, 0.152941, 0.152941));
    let blue = Material::lambert(rgb(0.156863, 0.172549, 0.803922));
    let glossy = Material::glossy(Rgb::splat(0.1), Rgb::splat(0.7), 90.0);
    let mirror = Material::mirror(Rgb::ONE);
    let glass = Material::glass(1.6);
    let black = Material::black();
    let materials = vec![white, green, red, blue, glossy, mirror, glass, black];
    const WHITE: u32 = 0;
    const GREEN: u32 = 1;
    const RED: u32 = 2;
    const BLUE: u32 = 3;
    const GLOSSY: u32 = 4;
    const MIRROR: u32 = 5;
    const GLASS: u32 = 6;
    const BLACK: u32 = 7;

    let mut prims = Vec::new();
    let mut lights = Vec::new();
    let mut tri = |a: Vec3, b: Vec3, cc: Vec3, material: u32, light: Option<u32>| {
        prims.push(Primitive {
            shape: Shape::Triangle { a, b, c: cc },
            material,
            light,
        })
    };
    let glossy_floor = flags.has(GlossyFloor);
    let floor = if glossy_floor { GLOSSY } else { WHITE };
    let back = if glossy_floor { BLUE } else { WHITE };
    tri(c[0], c[4], c[5], floor, None);
    tri(c[5], c[1], c[0], floor, None);
    tri(c[0], c[1], c[2], back, None);
    tri(c[2], c[3], c[0], back, None);
    tri(c[2], c[6], c[7], WHITE, None);
    tri(c[7], c[3], c[2], WHITE, None);
    tri(c[3], c[7], c[4], GREEN, None);
    tri(c[4], c[0], c[3], GREEN, None);
    tri(c[1], c[5], c[6], RED, None);
    tri(c[6], c[2], c[1], RED, None);

    if !flags.has(LightPoint) {
        let l = [
            Vec3::new(-0.25, 0.25, 1.26002),
            Vec3::new(0.25, 0.25, 1.26002),
            Vec3::new(0.25, 0.25, 1.28002),
            Vec3::new(-0.25, 0.25, 1.28002),
            Vec3::new(-0.25, -0.25, 1.26002),
            Vec3::new(0.25, -0.25, 1.26002),
            Vec3::new(0.25, -0.25, 1.28002),
            Vec3::new(-0.25, -0.25, 1.28002),
        ];
        for (a, b, cc) in [
            (0, 2, 1),
            (2, 0, 3),
            (3, 4, 7),
            (4, 3, 0),
            (1, 6, 5),
            (6, 1, 2),
            (4, 5, 6),
            (6, 7, 4),
        ] {
            tri(l[a], l[b], l[cc], WHITE, None);
        }
        let bottom = [(0, 5, 4), (5, 0, 1)];
        if flags.has(LightCeiling) {
            let radiance = Rgb::splat(25.033298);
            for (a, b, cc) in bottom {
                let id = lights.len() as u32;
                lights.push(Light::area(l[a], l[b], l[cc], radiance));
                tri(l[a], l[b], l[cc], BLACK, Some(id));
            }
        } else {
            for (a, b, cc) in bottom {
                tri(l[a], l[b], l[cc], WHITE, None);
            }
        }
    }

    let left = (c[0] + c[4]) * 0.5 + Vec3::new(0.0, 0.0, 0.5);
    let right = (c[1] + c[5]) * 0.5 + Vec3::new(0.0, 0.0, 0.5);
    let xlen = right.x - left.x;
    let mut sphere = |center: Vec3, radius: f32, material: u32| {
        prims.push(Primitive {
            shape: Shape::Sphere { center, radius },
            material,
            light: None,
        })
    };
    if flags.has(SmallMirror) {
        sphere(left + Vec3::new(2.0 * xlen / 7.0, 0.0, 0.0), 0.5, MIRROR);
    }
    if flags.has(SmallGlass) {
        sphere(right - Vec3::new(2.0 * xlen / 7.0, 0.0, 0.0), 0.5, GLASS);
    }
    let large_center = (c[0] + c[1] + c[4] + c[5]) * 0.25 + Vec3::new(0.0, 0.0, 0.8);
    if flags.has(LargeMirror) {
        sphere(large_center, 0.8, MIRROR);
    } else if flags.has(LargeGlass) {
        sphere(large_center, 0.8, GLASS);
    }

    if flags.has(LightSun) {
        lights.push(Light::directional(
            Vec3::new(-1.0, 1.5, -1.0),
            Rgb::new(10.0, 4.0, 0.0),
        ));
    }
    if flags.has(LightPoint) {
        lights.push(Light::Point {
            position: Vec3::new(0.0, -0.5, 1.0),
            intensity: Rgb::splat(70.0 * 0.25 * crate::math::INV_PI),
        });
    }
    if flags.has(LightBackground) {
        lights.push(Light::Background {
            radiance: Rgb::new(135.0, 206.0, 250.0) / 255.0,
        });
    }
    let focus = (c[0] + c[6]) * 0.5;
    Scene::new(
        name.to_string(),
        prims,
        materials,
        lights,
        box_camera(cam, focus),
    )
}

/// Appends a sphere tessellated into `rings` x `segments` quads (two triangles each, wound
/// outwards), its radius displaced by a few percent in a bumpy pattern.
fn displaced_sphere(
    prims: &mut Vec<Primitive>,
    center: Vec3,
    radius: f32,
    rings: u32,
    segments: u32,
    material: u32,
) {
    let point = |i: u32, j: u32| {
        let theta = std::f32::consts::PI * i as f32 / rings as f32;
        let phi = 2.0 * std::f32::consts::PI * j as f32 / segments as f32;
        let bump = 1.0 + 0.04 * (9.0 * theta).sin() * (11.0 * phi).sin();
        let d = Vec3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        );
        center + d * (radius * bump)
    };
    prims.reserve((2 * rings * segments) as usize);
    for i in 0..rings {
        for j in 0..segments {
            let (a, b, c, d) = (
                point(i, j),
                point(i + 1, j),
                point(i + 1, j + 1),
                point(i, j + 1),
            );
            for (p, q, r) in [(a, b, c), (a, c, d)] {
                prims.push(Primitive {
                    shape: Shape::Triangle { a: p, b: q, c: r },
                    material,
                    light: None,
                });
            }
        }
    }
}

fn build_furnace(name: &str, cam: CameraSettings) -> Result<Scene> {
    // The box [-1, 1]^3 with inward-facing walls that emit and reflect.
    let materials = vec![Material::lambert(Rgb::splat(FURNACE_ALBEDO))];
    let mut prims = Vec::new();
    let mut lights = Vec::new();
    let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let quads = [
        [
            p(-1., -1., -1.),
            p(-1., 1., -1.),
            p(1., 1., -1.),
            p(1., -1., -1.),
        ],
        [
            p(-1., -1., 1.),
            p(1., -1., 1.),
            p(1., 1., 1.),
            p(-1., 1., 1.),
        ],
        [
            p(-1., -1., -1.),
            p(1., -1., -1.),
            p(1., -1., 1.),
            p(-1., -1., 1.),
        ],
        [
            p(-1., 1., -1.),
            p(-1., 1., 1.),
            p(1., 1., 1.),
            p(1., 1., -1.),
        ],
        [
            p(-1., -1., -1.),
            p(-1., -1., 1.),
            p(-1., 1., 1.),
            p(-1., 1., -1.),
        ],
        [
            p(1., -1., -1.),
            p(1., 1., -1.),
            p(1., 1., 1.),
            p(1., -1., 1.),
        ],
    ];
    for q in quads {
        for (a, b, c) in [(q[0], q[1], q[2]), (q[0], q[2], q[3])] {
            // wind every triangle so that its normal points into the box
            let inward = (b - a).cross(c - a).dot(-(a + b + c)) > 0.0;
            let (b, c) = if inward { (b, c) } else { (c, b) };
            let id = lights.len() as u32;
            lights.push(Light::area(a, b, c, Rgb::splat(FURNACE_RADIANCE)));
            prims.push(Primitive {
                shape: Shape::Triangle { a, b, c },
                material: 0,
                light: Some(id),
            });
        }
    }
    let pos = Vec3::new(0.1, -0.8, 0.05);
    let fwd = Vec3::new(0.1, 1.0, 0.2);
    let camera = match cam.projection {
        Projection::Perspective => {
            Camera::perspective(pos, fwd, Vec3::Z, cam.width, cam.height, 70.0)
        }
        Projection::Orthographic => {
            Camera::orthographic(pos, fwd, Vec3::Z, cam.width, cam.height, 1.0)
        }
    };
    Scene::new(name.to_string(), prims, materials, lights, camera)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> CameraSettings {
        CameraSettings {
            width: 64,
            height: 64,
            projection: Projection::Perspective,
        }
    }

    #[test]
    fn every_listed_name_parses_and_builds() {
        for (name, _) in list() {
            assert!(build(&name, settings()).is_ok(), "{name}");
        }
        for f in Flag::ALL {
            let name = format!("cornell:{}+light-point", f.name());
            assert!(build(&name, settings()).is_ok(), "{name}");
        }
    }

    #[test]
    fn geometry_matches_the_spec() {
        let s = build("cornell", settings()).unwrap();
        // 10 box triangles + 10 light box triangles + 2 spheres; 2 area lights
        assert_eq!(s.primitives.len(), 22);
        assert_eq!(s.lights.len(), 2);
        // floor normal points up, ceiling down, left wall +x
        let n = |i: usize| match s.primitives[i].shape {
            Shape::Triangle { a, b, c } => (b - a).cross(c - a).normalize(),
            _ => unreachable!(),
        };
        assert!(n(0).z > 0.99 && n(1).z > 0.99);
        assert!(n(4).z < -0.99);
        assert!(n(6).x > 0.99);
        assert!(n(8).x < -0.99);
        assert!(n(2).y < -0.99); // back wall faces the camera
                                 // the light emits downwards
        match &s.lights[0] {
            Light::Area { frame, .. } => assert!(frame.z.z < -0.99),
            _ => panic!("first light must be the ceiling light"),
        }
        let p2 = build("smallvcm-2", settings()).unwrap();
        assert_eq!(p2.primitives.len(), 12); // no light box with the point light
    }

    #[test]
    fn bad_names_are_errors() {
        for n in [
            "cornell:",
            "cornell:light-moon",
            "smallvcm-4",
            "smallvcm-",
            "box",
            "cornell:small-glass",
        ] {
            assert!(parse_flags(n).is_err(), "{n}");
        }
    }

    #[test]
    fn no_leaks_or_self_occlusion_at_box_edges_and_corners() {
        // Points on the furnace's walls within 1e-4 .. 1e-2 of an edge or a corner: rays
        // leaving them into the box always hit a wall (nothing leaks through the seams),
        // and two such points on neighbouring walls see each other (no false occlusion).
        use crate::math::rng::Rng;
        use crate::math::sampling::cos_hemisphere;
        use crate::math::Frame;
        let s = build("furnace", settings()).unwrap();
        let mut rng = Rng::new(11, 0, 0);
        let near = |rng: &mut Rng| 1.0 - 10f32.powf(-4.0 + 2.0 * rng.next_f32());
        for _ in 0..20_000 {
            // a point near the edge x = +1, z = -1 (floor side) or near the corner
            let on_floor = rng.next_f32() < 0.5;
            let corner = rng.next_f32() < 0.3;
            let along = if corner {
                near(&mut rng)
            } else {
                2.0 * rng.next_f32() - 1.0
            };
            let (p, n) = if on_floor {
                (Vec3::new(near(&mut rng), along, -1.0), Vec3::Z)
            } else {
                (Vec3::new(1.0, along, -near(&mut rng)), -Vec3::X)
            };
            let d = Frame::from_z(n).to_world(cos_hemisphere(rng.next_vec2()).0);
            let ray = Scene::spawn_ray(p, n, d);
            assert!(
                s.intersect(&ray).is_some(),
                "ray from {p:?} along {d:?} escaped the box"
            );
            // a point on the other wall near the same edge
            let q = if on_floor {
                Vec3::new(1.0, along, -near(&mut rng))
            } else {
                Vec3::new(near(&mut rng), along, -1.0)
            };
            let to_q = q - p;
            let dist = to_q.length();
            if n.dot(to_q) > 1e-3 * dist {
                assert!(
                    !s.occluded(p, n, to_q / dist, dist),
                    "{p:?} and {q:?} do not see each other"
                );
            }
        }
    }
}
