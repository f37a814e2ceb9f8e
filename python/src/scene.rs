//! `weld.load` and `weld.Scene`: a scene as the command line names it (a built-in name or
//! a scene file with `-D` parameters), built once at its default camera.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use weld::camera::Projection;
use weld::math::Vec3;
use weld::scene::CameraSettings;

use crate::errors::{guard, IntoPy};
use crate::options;
use crate::render::{self, BuiltFor, Render, RenderRequest, Scenes};

/// A loaded scene: built at its default resolution (a file's film, 512 x 512 for the
/// built-in scenes) and camera; `render` rebuilds it where its options change either.
#[pyclass(frozen, module = "weld")]
pub struct Scene {
    /// The name it was loaded by (built-in name or file path).
    pub name: String,
    /// Scene-file parameters (`-D NAME=VALUE`).
    pub defines: Vec<(String, String)>,
    /// Unsupported plugins as stand-ins (`--lenient`).
    pub lenient: bool,
    /// The camera set-up `built` was built with.
    pub camera: CameraSettings,
    pub built: Arc<weld::scene::Scene>,
    /// The scene last built for another camera set-up or filter by `render` (kept, so
    /// that a series of renders at one resolution builds it once).
    pub other: Mutex<Option<BuiltFor>>,
}

/// A scene parameter's value as a scene file reads it: `true`/`false` for booleans,
/// Python's `str()` otherwise.
fn define_text(value: &Bound<'_, PyAny>) -> PyResult<String> {
    if let Ok(b) = value.cast::<pyo3::types::PyBool>() {
        return Ok(if b.is_true() { "true" } else { "false" }.into());
    }
    Ok(value.str()?.to_string())
}

/// Loads a scene: a built-in name (`weld.scenes()`, or `cornell:FLAG+FLAG`) or a Mitsuba
/// scene file, whose `$NAME` parameters the keyword arguments set (the command line's
/// `-D NAME=VALUE`). `lenient=True` replaces unsupported plugins by stand-ins (with
/// warnings) instead of failing. Raises SceneError for errors in scene files, ValueError
/// for bad names and parameters, OSError for files that cannot be read.
#[pyfunction]
#[pyo3(signature = (scene, lenient = false, **params))]
pub fn load(
    py: Python<'_>,
    scene: PathBuf,
    lenient: bool,
    params: Option<&Bound<'_, PyDict>>,
) -> PyResult<Scene> {
    guard(|| {
        let name = scene
            .to_str()
            .ok_or_else(|| PyValueError::new_err("load: the scene's name is not UTF-8"))?
            .to_string();
        let mut defines = Vec::new();
        if let Some(params) = params {
            for (k, v) in params.iter() {
                defines.push((k.cast::<PyString>()?.to_string(), define_text(&v)?));
            }
        }
        let job = options::resolve(&name, &defines, lenient, &[]).py_err(py)?;
        let built = py.detach(|| job.load_scene()).py_err(py)?;
        Ok(Scene {
            name,
            defines,
            lenient,
            camera: job.camera,
            built: Arc::new(built),
            other: Mutex::new(None),
        })
    })
}

/// The built-in scenes: (name, description) pairs.
#[pyfunction]
pub fn scenes() -> Vec<(String, String)> {
    weld::scene::cornell::list()
}

fn triple(v: Vec3) -> (f32, f32, f32) {
    (v.x, v.y, v.z)
}

#[pymethods]
impl Scene {
    /// The name it was loaded by.
    #[getter]
    fn name(&self) -> &str {
        &self.name
    }

    /// Default resolution (width, height).
    #[getter]
    fn resolution(&self) -> (u32, u32) {
        (self.camera.width, self.camera.height)
    }

    /// The camera: position, forward, right and up vectors, projection, and (for a
    /// perspective camera) the horizontal field of view in degrees.
    #[getter]
    fn camera<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = &self.built.camera;
        let d = PyDict::new(py);
        d.set_item("position", triple(c.position))?;
        d.set_item("forward", triple(c.forward))?;
        d.set_item("right", triple(c.right))?;
        d.set_item("up", triple(c.up))?;
        match c.projection {
            Projection::Perspective => {
                d.set_item("projection", "perspective")?;
                let fov = 2.0 * (c.width as f32 / (2.0 * c.image_plane_dist)).atan();
                d.set_item("fov", fov.to_degrees())?;
            }
            Projection::Orthographic => {
                d.set_item("projection", "orthographic")?;
                d.set_item("pixel_size", c.pixel_size)?;
            }
        }
        Ok(d)
    }

    /// Number of lights (emitting shapes count one each, an environment one).
    #[getter]
    fn light_count(&self) -> usize {
        self.built.lights.len()
    }

    /// Axis-aligned bounds of the geometry: ((min x, y, z), (max x, y, z)).
    #[getter]
    fn bounds(&self) -> ((f32, f32, f32), (f32, f32, f32)) {
        let b = self.built.bvh.bounds();
        (triple(b.min), triple(b.max))
    }

    /// The scene's bounding sphere ((centre), radius), from which the scene radius
    /// mode's merging radius follows.
    #[getter]
    fn bounding_sphere(&self) -> ((f32, f32, f32), f32) {
        (triple(self.built.sphere.center), self.built.sphere.radius)
    }

    /// The render options accepted as keywords (the command line's, snake_case).
    #[staticmethod]
    fn options() -> Vec<String> {
        options::keywords()
    }

    /// Renders the scene and returns a `weld.Render`.
    ///
    /// algorithm: el pt lt ppm bpm bpt vcm (default vcm). iterations: how many (default:
    /// a scene file's sample count, else 1); time: seconds instead (wins; at least one
    /// iteration). resolution: (W, H) or "WxH" (default: the scene's). seed: default
    /// 1234. threads: default all cores; the image is the same whatever the count.
    /// progress: called on this thread after every iteration with (iterations, seconds).
    /// techniques: record per-technique images (`Render.techniques()`), unweighted too
    /// with unweighted=True. first_iteration: global index of the first iteration (a
    /// range of a larger render whose `Render.sums` merge). Other keywords: the command
    /// line's options in snake_case (`Scene.options()`): max_path_length,
    /// min_path_length, radius_factor, radius_alpha, radius_mode, radius_scale,
    /// mis_power, memory_efficient, light_paths, rfilter, camera; None means the default.
    ///
    /// The same seed and options give the same pixels as `weld render`, bit for bit. The
    /// GIL is released while rendering; Ctrl-C stops the render within the iteration in
    /// progress and raises KeyboardInterrupt. Raises ValueError naming the option for bad
    /// options, SceneError or OSError where the scene must be rebuilt and cannot be.
    #[pyo3(signature = (
        algorithm = None, iterations = None, time = None, resolution = None, seed = None,
        threads = None, progress = None, techniques = false, unweighted = false,
        first_iteration = None, **options
    ))]
    #[allow(clippy::too_many_arguments)]
    fn render(
        &self,
        py: Python<'_>,
        algorithm: Option<&Bound<'_, PyAny>>,
        iterations: Option<&Bound<'_, PyAny>>,
        time: Option<&Bound<'_, PyAny>>,
        resolution: Option<&Bound<'_, PyAny>>,
        seed: Option<&Bound<'_, PyAny>>,
        threads: Option<&Bound<'_, PyAny>>,
        progress: Option<Bound<'_, PyAny>>,
        techniques: bool,
        unweighted: bool,
        first_iteration: Option<&Bound<'_, PyAny>>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Render> {
        guard(|| {
            let mut opts = Vec::new();
            let mut push = |name: &str, v: Option<&Bound<'_, PyAny>>| -> PyResult<()> {
                if let Some(v) = v.filter(|v| !v.is_none()) {
                    opts.push((name.to_string(), render::option_value(name, v)?));
                }
                Ok(())
            };
            push("algorithm", algorithm)?;
            push("iterations", iterations)?;
            push("time", time)?;
            push("seed", seed)?;
            push("threads", threads)?;
            if let Some(r) = resolution.filter(|v| !v.is_none()) {
                opts.push(("resolution".into(), render::resolution_value(r)?));
            }
            if let Some(options) = options {
                for (k, v) in options.iter() {
                    let name = k.cast::<PyString>()?.to_string();
                    if !v.is_none() {
                        opts.push((name.clone(), render::option_value(&name, &v)?));
                    }
                }
            }
            let job =
                options::resolve(&self.name, &self.defines, self.lenient, &opts).py_err(py)?;
            let first_iteration = match first_iteration.filter(|v| !v.is_none()) {
                Some(v) => Some(render::option_value("first_iteration", v)?),
                None => None,
            };
            let first_iteration = options::first_iteration(first_iteration, &job).py_err(py)?;
            let scenes = Scenes {
                camera: self.camera,
                built: &self.built,
                other: &self.other,
            };
            render::render(
                py,
                scenes,
                RenderRequest {
                    job,
                    progress,
                    techniques,
                    unweighted,
                    first_iteration,
                },
            )
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "weld.Scene({:?}, {} x {}, {} lights)",
            self.name,
            self.camera.width,
            self.camera.height,
            self.built.lights.len()
        )
    }
}
