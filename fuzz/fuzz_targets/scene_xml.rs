//! Mitsuba XML front end: any bytes, read as a scene file with a virtual name, load or
//! fail with an error that names a place; never a panic or a hang.
//!
//! The virtual file lies in a directory that does not exist, so relative `<include>`,
//! mesh and envmap names resolve to nothing; absolute names still reach the file system
//! (bounded reads of regular files only).
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use weld::camera::Projection;
use weld::scene::mitsuba::{self, FileOptions};
use weld::scene::CameraSettings;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    for lenient in [false, true] {
        let opts = FileOptions {
            lenient,
            quiet: true,
            ..Default::default()
        };
        let path = Path::new("/nonexistent-weld-fuzz/scene.xml");
        if let Ok(file) = mitsuba::load_str(text, path, &opts) {
            // the camera and the renderable scene are built from what loaded
            let cam = CameraSettings {
                width: 4,
                height: 4,
                projection: Projection::Perspective,
            };
            let _ = file.camera(cam);
            let _ = file.into_scene("fuzz".into(), cam);
        }
    }
});
