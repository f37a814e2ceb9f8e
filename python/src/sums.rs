//! `weld.Sums`: a render's state ([`weld::state::State`]: the per-pixel sums, the
//! iteration ranges they hold and the fingerprint of the scene and settings), for Python
//! to ship between processes (pickle: Ray) and merge exactly, with the checks of
//! `weld merge` (same fingerprint, disjoint ranges). Its bytes are a state file's, so
//! `weld merge` reads what Python writes (`open(p, "wb").write(sums.to_bytes())`).

use numpy::PyArray3;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyTuple};

use weld::state::{merge, State};

use crate::errors::guard;
use crate::images::to_array;

/// The per-pixel sums of a render's iterations (radiance, its squares, any other
/// channel): merge the sums of disjoint iteration ranges of the same render, in any
/// order, to get the sums of their union; `image()` is their mean.
#[pyclass(module = "weld")]
#[derive(Clone)]
pub struct Sums {
    pub state: State,
}

#[pymethods]
impl Sums {
    /// Width of the image in pixels.
    #[getter]
    fn width(&self) -> usize {
        self.state.accumulator().width
    }

    /// Height of the image in pixels.
    #[getter]
    fn height(&self) -> usize {
        self.state.accumulator().height
    }

    /// Iterations summed.
    #[getter]
    fn iterations(&self) -> u64 {
        self.state.accumulator().iterations()
    }

    /// Names of the channels, radiance first.
    #[getter]
    fn channels(&self) -> Vec<String> {
        self.state
            .accumulator()
            .channels()
            .iter()
            .map(|c| c.name.clone())
            .collect()
    }

    /// The global iteration ranges held, as (first, end) pairs.
    #[getter]
    fn ranges(&self) -> Vec<(u64, u64)> {
        self.state
            .ranges()
            .iter()
            .map(|r| (r.start, r.end))
            .collect()
    }

    /// Adds the sums of `other`: disjoint iterations of the same render (the same scene
    /// and settings: the fingerprints must be equal). Raises ValueError when they do not
    /// fit, naming what differs, and for sums merged with themselves (whose iterations
    /// overlap).
    fn merge(slf: &Bound<'_, Self>, other: &Bound<'_, Sums>) -> PyResult<()> {
        guard(|| {
            if slf.is(other) {
                return Err(PyValueError::new_err(
                    "Sums.merge: these sums are the other sums (a merge with themselves adds their iterations twice)",
                ));
            }
            let theirs = other.try_borrow().map_err(|e| {
                PyValueError::new_err(format!("Sums.merge: the other sums are in use: {e}"))
            })?;
            let mut ours = slf.try_borrow_mut().map_err(|e| {
                PyValueError::new_err(format!("Sums.merge: these sums are in use: {e}"))
            })?;
            let both = [ours.state.clone(), theirs.state.clone()];
            let names = ["these sums".to_string(), "the other sums".to_string()];
            let merged = merge(&both, &names)
                .map_err(|e| PyValueError::new_err(format!("Sums.merge: {e}")))?;
            ours.state = merged.state;
            Ok(())
        })
    }

    /// The mean image over the iterations: (H, W, 3) float32.
    fn image<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f32>>> {
        guard(|| to_array(py, &self.state.accumulator().image()))
    }

    /// The per-pixel variance of the mean, from the spread of the iterations' estimates
    /// (zero below two iterations): (H, W, 3) float32.
    fn variance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f32>>> {
        guard(|| to_array(py, &self.state.accumulator().variance_of_mean()))
    }

    /// The sums as bytes ([`Sums::from_bytes`] reads them back).
    fn to_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &self.state.to_bytes())
    }

    /// Sums from [`Sums::to_bytes`]'s bytes; ValueError when they are not such bytes.
    #[staticmethod]
    fn from_bytes(data: &[u8]) -> PyResult<Sums> {
        guard(|| {
            State::from_bytes(data)
                .map(|state| Sums { state })
                .map_err(|e| PyValueError::new_err(format!("Sums.from_bytes: {e}")))
        })
    }

    /// Pickling (Ray ships sums between processes): rebuilt by `Sums.from_bytes`.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let from_bytes = slf.get_type().getattr("from_bytes")?;
        let bytes = slf.borrow().to_bytes(py);
        PyTuple::new(
            py,
            [from_bytes.into_any(), PyTuple::new(py, [bytes])?.into_any()],
        )
    }

    fn __repr__(&self) -> String {
        format!(
            "Sums({} x {}, {} iterations, channels {:?})",
            self.state.accumulator().width,
            self.state.accumulator().height,
            self.state.accumulator().iterations(),
            self.channels()
        )
    }
}
