//! `Scene.render`: the render runs on a worker thread (its own rayon pool) with the GIL
//! released; the calling thread waits in short slices, calls the progress callback with
//! what the worker reports, and checks for signals between slices. A KeyboardInterrupt
//! (or an exception from the callback) abandons the render ([`Control::request_abandon`]:
//! it stops within the iteration in progress), waits for the worker and raises.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use numpy::PyArray3;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFloat, PyInt, PyString, PyTuple};

use weld::filter::Filter;
use weld::render::{Control, Progress, Rendered};
use weld::request::{Hooks, RenderRequest as Request};
use weld::scene::{CameraSettings, Scene as BuiltScene};
use weld::transport::observer::NoObserver;
use weld::transport::technique_images::{TechniqueImage, TechniqueImages};
use weld::transport::Algorithm;

use crate::errors::{panic_error, IntoPy};
use crate::images::to_array;
use crate::options::Value;
use crate::sums::Sums;
use weld::state::State;

/// How long the calling thread waits, without the GIL, between checks for signals.
const SLICE: Duration = Duration::from_millis(20);

/// An option's Python value as the command line's text: `True`/`False` for flags, ints,
/// floats (their shortest round-trip text) and strings as they are.
pub fn option_value(name: &str, v: &Bound<'_, PyAny>) -> PyResult<Value> {
    if let Ok(b) = v.cast::<pyo3::types::PyBool>() {
        return Ok(Value::Flag(b.is_true()));
    }
    if v.is_instance_of::<PyInt>() || v.is_instance_of::<PyFloat>() {
        return Ok(Value::Text(v.repr()?.to_string()));
    }
    if let Ok(s) = v.cast::<PyString>() {
        return Ok(Value::Text(s.to_string()));
    }
    Err(PyValueError::new_err(format!(
        "{name}: expected a number, a string or a bool, got {}",
        v.get_type().name()?
    )))
}

/// `resolution=(W, H)` or `"WxH"` as the command line's `WxH`.
pub fn resolution_value(v: &Bound<'_, PyAny>) -> PyResult<Value> {
    if let Ok(t) = v.cast::<PyTuple>() {
        if t.len() == 2 {
            let text = |i| -> PyResult<String> {
                let item = t.get_item(i)?;
                match option_value("resolution", &item)? {
                    Value::Text(s) if item.is_instance_of::<PyInt>() => Ok(s),
                    _ => Err(PyValueError::new_err(
                        "resolution: expected (width, height) as two integers",
                    )),
                }
            };
            return Ok(Value::Text(format!("{}x{}", text(0)?, text(1)?)));
        }
        return Err(PyValueError::new_err(
            "resolution: expected (width, height) or 'WxH'",
        ));
    }
    option_value("resolution", v)
}

/// What `Scene.render` asks for beyond the job.
pub struct RenderRequest<'py> {
    pub job: Request,
    pub progress: Option<Bound<'py, PyAny>>,
    /// Record per-technique images.
    pub techniques: bool,
    /// With them, the unweighted images too.
    pub unweighted: bool,
    /// Global index of the first iteration (a range of a larger render).
    pub first_iteration: u64,
}

/// A scene built for a camera set-up and a replaced reconstruction filter.
pub struct BuiltFor {
    pub camera: CameraSettings,
    pub filter: Option<Filter>,
    pub scene: Arc<BuiltScene>,
}

/// The built scenes a render may reuse: the one loaded at its default camera set-up, and
/// the one last built for another (kept, so that a series of renders at one resolution
/// builds it once).
pub struct Scenes<'a> {
    pub camera: CameraSettings,
    pub built: &'a Arc<BuiltScene>,
    pub other: &'a Mutex<Option<BuiltFor>>,
}

/// What the worker sends the calling thread.
enum Message {
    Progress(u64, f64),
    Done(Result<weld::Result<Outcome>, String>),
}

struct Outcome {
    rendered: Rendered,
    /// The scene rendered (built for the job, or reused).
    scene: Arc<BuiltScene>,
    techniques: Option<Vec<TechniqueImage>>,
}

/// The result of `Scene.render`.
#[pyclass(frozen, module = "weld")]
pub struct Render {
    image: Py<PyArray3<f32>>,
    /// Iterations in the image.
    #[pyo3(get)]
    iterations: u64,
    /// Wall-clock seconds the render took.
    #[pyo3(get)]
    seconds: f64,
    /// Estimates dropped as non-finite or negative (0 for a healthy scene).
    #[pyo3(get)]
    dropped: u64,
    /// The algorithm's name.
    #[pyo3(get)]
    algorithm: &'static str,
    /// Global index of the first iteration rendered.
    #[pyo3(get)]
    first_iteration: u64,
    sums: Py<Sums>,
    techniques: Option<Vec<TechniqueImage>>,
}

#[pymethods]
impl Render {
    /// The mean image: float32 (H, W, 3), linear RGB, rows top to bottom (read-only).
    #[getter]
    fn image(&self, py: Python<'_>) -> Py<PyArray3<f32>> {
        self.image.clone_ref(py)
    }

    /// The per-pixel sums (weld.Sums): merge those of disjoint iteration ranges.
    #[getter]
    fn sums(&self, py: Python<'_>) -> Py<Sums> {
        self.sums.clone_ref(py)
    }

    /// Per-technique images, keyed by ("vc" | "vm", s, t) (s light vertices, t camera
    /// vertices); each the technique's MIS-weighted share of `image` (they add up to it),
    /// or with `unweighted=True` its contributions divided by their weights. Needs
    /// `render(..., techniques=True)` (and `unweighted=True` for the unweighted ones).
    #[pyo3(signature = (unweighted = false))]
    fn techniques<'py>(&self, py: Python<'py>, unweighted: bool) -> PyResult<Bound<'py, PyDict>> {
        let images = self.techniques.as_ref().ok_or_else(|| {
            PyValueError::new_err("techniques: render with techniques=True to record them")
        })?;
        let d = PyDict::new(py);
        for t in images {
            let img = if unweighted {
                t.unweighted.as_ref().ok_or_else(|| {
                    PyValueError::new_err(
                        "techniques(unweighted=True): render with unweighted=True to record them",
                    )
                })?
            } else {
                &t.weighted
            };
            let key = (t.key.family.name(), t.key.s, t.key.t);
            d.set_item(key, to_array(py, img)?)?;
        }
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "weld.Render({}, {} iterations, {:.3} s)",
            self.algorithm, self.iterations, self.seconds
        )
    }
}

/// Runs `request` on `scene`: see the module's documentation.
pub fn render(py: Python<'_>, scene: Scenes<'_>, request: RenderRequest<'_>) -> PyResult<Render> {
    let RenderRequest {
        job,
        progress,
        techniques,
        unweighted,
        first_iteration,
    } = request;
    if techniques && matches!(job.algorithm, Algorithm::EyeLight | Algorithm::PathTracing) {
        return Err(PyValueError::new_err(format!(
            "techniques: per-technique images need one of lt ppm bpm bpt vcm, not {}",
            job.algorithm.name()
        )));
    }
    if unweighted && !techniques {
        return Err(PyValueError::new_err(
            "unweighted: only valid together with techniques=True",
        ));
    }
    // The scene as loaded where the camera set-up is the same, or as built for the last
    // render with this one, else built anew (on the worker, without the GIL).
    let reuse = if job.fits(scene.camera, None) {
        Some(scene.built.clone())
    } else {
        scene.other.lock().ok().and_then(|o| {
            o.as_ref()
                .filter(|b| job.fits(b.camera, b.filter))
                .map(|b| b.scene.clone())
        })
    };
    let control = Control::new();
    let (tx, rx) = mpsc::channel::<Message>();
    // In a mutex, so that a reference to it may go to the thread that waits without the
    // GIL (a receiver is not shared between threads otherwise).
    let rx = Mutex::new(rx);
    let worker = {
        let control = control.clone();
        let job = job.clone();
        std::thread::Builder::new()
            .name("weld-render".into())
            .spawn(move || {
                let done = catch_unwind(AssertUnwindSafe(|| {
                    run(
                        &job,
                        reuse,
                        control,
                        first_iteration,
                        techniques,
                        unweighted,
                        &tx,
                    )
                }))
                .map_err(|p| panic_error(&*p).to_string());
                let _ = tx.send(Message::Done(done));
            })
            .map_err(|e| PyRuntimeError::new_err(format!("cannot start a render thread: {e}")))?
    };
    // Abandons the render, waits for the worker, and returns `err`.
    let stop = |py: Python<'_>, err: PyErr| -> PyResult<Render> {
        control.request_abandon();
        py.detach(|| worker_join(&rx));
        Err(err)
    };
    loop {
        let message = py.detach(|| match rx.lock() {
            Ok(rx) => rx.recv_timeout(SLICE),
            Err(_) => Err(RecvTimeoutError::Disconnected),
        });
        match message {
            Ok(Message::Progress(iterations, seconds)) => {
                if let Some(callback) = &progress {
                    if let Err(e) = callback.call1((iterations, seconds)) {
                        return finish(worker, stop(py, e));
                    }
                }
            }
            Ok(Message::Done(done)) => {
                let joined = py.detach(|| worker.join());
                if joined.is_err() {
                    return Err(PyRuntimeError::new_err("weld: the render thread failed"));
                }
                let outcome = done.map_err(PyRuntimeError::new_err)?.py_err(py)?;
                if !Arc::ptr_eq(&outcome.scene, scene.built) {
                    if let Ok(mut other) = scene.other.lock() {
                        *other = Some(BuiltFor {
                            camera: job.camera,
                            filter: job.filter,
                            scene: outcome.scene.clone(),
                        });
                    }
                }
                return make_render(py, &job, first_iteration, outcome);
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => {
                let _ = py.detach(|| worker.join());
                return Err(PyRuntimeError::new_err(
                    "weld: the render thread ended early",
                ));
            }
        }
        if let Err(e) = py.check_signals() {
            return finish(worker, stop(py, e));
        }
    }
}

/// Drains the worker's messages until its last ([`Message::Done`]) or its end.
fn worker_join(rx: &Mutex<mpsc::Receiver<Message>>) {
    let Ok(rx) = rx.lock() else { return };
    while let Ok(m) = rx.recv() {
        if matches!(m, Message::Done(_)) {
            break;
        }
    }
}

/// Joins the worker (which has sent its last message) and passes `result` on.
fn finish(worker: std::thread::JoinHandle<()>, result: PyResult<Render>) -> PyResult<Render> {
    let _ = worker.join();
    result
}

/// The worker: builds the scene if needed, then runs the request on its own pool.
fn run(
    job: &Request,
    reuse: Option<Arc<BuiltScene>>,
    control: Control,
    first_iteration: u64,
    techniques: bool,
    unweighted: bool,
    tx: &mpsc::Sender<Message>,
) -> weld::Result<Outcome> {
    let scene = match reuse {
        Some(s) => s,
        None => Arc::new(job.load_scene()?),
    };
    let request = job.clone().starting_at(first_iteration);
    let mut report = |p: &Progress| {
        let _ = tx.send(Message::Progress(p.iterations, p.seconds));
    };
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    if techniques {
        let obs = TechniqueImages::new(w, h, unweighted);
        let hooks = Hooks {
            control,
            progress: Some(&mut report),
            observer: &obs,
        };
        let rendered = request.run(&scene, hooks)?;
        rendered.check_dropped()?;
        let images = obs.images(rendered.iterations);
        Ok(Outcome {
            rendered,
            scene: scene.clone(),
            techniques: Some(images),
        })
    } else {
        let hooks = Hooks {
            control,
            progress: Some(&mut report),
            observer: &NoObserver,
        };
        let rendered = request.run(&scene, hooks)?;
        rendered.check_dropped()?;
        Ok(Outcome {
            rendered,
            scene: scene.clone(),
            techniques: None,
        })
    }
}

fn make_render(
    py: Python<'_>,
    job: &Request,
    first_iteration: u64,
    outcome: Outcome,
) -> PyResult<Render> {
    let algorithm = job.algorithm;
    let Outcome {
        rendered,
        techniques,
        scene,
    } = outcome;
    let image = to_array(py, &rendered.image)?.unbind();
    // The sums as a state of the iterations done, with the fingerprint `weld merge` checks.
    let state = py.detach(|| {
        let fingerprint = job.fingerprint(&scene);
        let ranges = std::iter::once(first_iteration..rendered.next_iteration).collect();
        State::new(fingerprint, ranges, rendered.accumulator)
    });
    let state = state.map_err(|e| PyRuntimeError::new_err(format!("weld: {e}")))?;
    let sums = Py::new(py, Sums { state })?;
    Ok(Render {
        image,
        iterations: rendered.iterations,
        seconds: rendered.seconds,
        dropped: rendered.dropped,
        algorithm: algorithm.name(),
        first_iteration,
        sums,
        techniques,
    })
}
