//! The media scene files of `tests/data/media/`, loaded square at a given size with the
//! projection their sensor asks for.

use std::path::{Path, PathBuf};

use weld::camera::Projection;
use weld::scene::mitsuba::{self, FileOptions};
use weld::scene::{CameraSettings, Scene};

/// The path of `tests/data/media/NAME`.
pub fn media_scene_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/media")
        .join(name)
}

/// `tests/data/media/NAME` at `size` x `size` (panics naming the file on any error).
pub fn media_scene(name: &str, size: u32) -> Scene {
    let opts = FileOptions {
        quiet: true,
        ..Default::default()
    };
    let file =
        mitsuba::load(&media_scene_path(name), &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
    let projection = file
        .sensor
        .as_ref()
        .map_or(Projection::Perspective, |s| s.projection);
    file.into_scene(
        name.into(),
        CameraSettings {
            width: size,
            height: size,
            projection,
        },
    )
    .unwrap_or_else(|e| panic!("{name}: {e}"))
}
