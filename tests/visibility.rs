//! Shadow rays between surfaces: no false occlusion where one surface sees the other at a
//! grazing angle (a light facing a ceiling a little below it, as in the Mitsuba `cbox`
//! scene with its upside-down light).

mod support;

use std::path::Path;

use weld::camera::Projection;
use weld::math::{Vec2, Vec3};
use weld::scene::mitsuba::{self, FileOptions};
use weld::scene::{CameraSettings, Scene};
use weld::transport::{Algorithm, Settings};

fn load(xml: &str, w: u32, h: u32) -> Scene {
    let opts = FileOptions {
        quiet: true,
        ..Default::default()
    };
    let file = mitsuba::load_str(xml, Path::new("inline.xml"), &opts).unwrap();
    let cam = CameraSettings {
        width: w,
        height: h,
        projection: Projection::Perspective,
    };
    file.into_scene("inline".into(), cam).unwrap()
}

/// Light sub-paths leave a tilted emitter without hitting it again: light tracing (which
/// starts every path there) gives the image path tracing gives. Without the first ray's
/// offset off the emitter, rounding would kill about half of these paths.
#[test]
fn light_paths_leave_a_tilted_emitter() {
    let xml = r#"<scene version="3.0.0">
        <sensor type="perspective"><float name="fov" value="50"/>
            <transform name="to_world"><lookat origin="0, 2, 3" target="0, 0, 0" up="0, 1, 0"/></transform>
        </sensor>
        <shape type="rectangle">
            <transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/></transform>
            <bsdf type="diffuse"/>
        </shape>
        <shape type="rectangle">
            <transform name="to_world"><scale value="0.4"/><rotate x="1" angle="63"/><rotate z="1" angle="21"/><translate x="0.137" y="1.21" z="0.093"/></transform>
            <emitter type="area"><rgb name="radiance" value="5"/></emitter>
        </shape>
    </scene>"#;
    let scene = load(xml, 32, 32);
    // Paths of exactly two segments: the floor lit by the emitter (light tracing does not
    // render the emitter seen directly).
    let settings = Settings {
        min_path_length: 2,
        max_path_length: 2,
        ..Settings::default()
    };
    let pt = support::render_stats(&scene, Algorithm::PathTracing, &settings, 64);
    let lt = support::render_stats(&scene, Algorithm::LightTracing, &settings, 64);
    // 5 standard errors of the difference (the spread of the per-iteration means); a loss
    // of half the light paths is hundreds of them.
    support::assert_means_agree("lt vs pt, tilted emitter", &pt, &lt, 5.0, 0.0);
}

#[test]
fn a_light_below_a_ceiling_is_visible_from_all_of_it() {
    let xml = r#"<scene version="3.0.0">
        <sensor type="perspective"><float name="fov" value="40"/>
            <transform name="to_world"><lookat origin="278, 273, -800" target="278, 273, 0" up="0, 1, 0"/></transform>
        </sensor>
        <shape type="rectangle">
            <transform name="to_world"><scale x="278" y="280"/><rotate x="1" angle="90"/><translate x="278" y="548.8" z="280"/></transform>
        </shape>
        <shape type="rectangle">
            <transform name="to_world"><scale x="65" y="52"/><rotate x="1" angle="-90"/><translate x="278" y="521.2" z="275"/></transform>
            <emitter type="area"><rgb name="radiance" value="10"/></emitter>
        </shape>
    </scene>"#;
    let opts = FileOptions {
        quiet: true,
        ..Default::default()
    };
    let file = mitsuba::load_str(xml, Path::new("inline.xml"), &opts).unwrap();
    let cam = CameraSettings {
        width: 8,
        height: 8,
        projection: Projection::Perspective,
    };
    let scene = file.into_scene("inline".into(), cam).unwrap();
    assert!(!scene.lights.is_empty());
    let n = Vec3::new(0.0, -1.0, 0.0);
    let (mut tested, mut occluded) = (0, 0);
    for i in 0..=20 {
        for k in 0..=20 {
            // Points all over the ceiling, up to 400 units from the light (cos ~ 0.07).
            let p = Vec3::new(2.0 + 27.6 * i as f32, 548.8, 2.0 + 27.6 * k as f32);
            for j in 0..16 {
                let u = Vec2::new((j % 4) as f32 / 4.0 + 0.1, (j / 4) as f32 / 4.0 + 0.1);
                for light in &scene.lights {
                    let Some(ill) = light.illuminate(&scene.sphere, p, u) else {
                        continue;
                    };
                    tested += 1;
                    if scene.occluded(p, n, ill.dir_to_light, ill.distance) {
                        occluded += 1;
                    }
                }
            }
        }
    }
    assert!(tested > 10_000, "only {tested} shadow rays");
    assert_eq!(
        occluded, 0,
        "{occluded} of {tested} shadow rays falsely occluded"
    );
}
