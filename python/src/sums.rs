//! `weld.Sums`: a render's per-pixel sums ([`weld::film::Accumulator`]), for Python to
//! ship between processes (pickle: Ray) and merge exactly.
//!
//! The serialised form is this module's own, small format (below). It stands in for the
//! state files of the checkpoint work (`weld::state`); switching [`Sums::to_bytes`] and
//! [`Sums::from_bytes`] to that format changes nothing else.
//!
//! Format, little-endian: the magic `WELDSUMS1\n`; width, height and iterations (u64
//! each); the channel count (u32); per channel its name's length (u32) and UTF-8 bytes,
//! its components (u32) and its `width * height * components` sums as (hi, lo) pairs of
//! f64.

use numpy::PyArray3;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyTuple};

use weld::film::{Accumulator, Channel, Sum};

use crate::errors::guard;
use crate::images::to_array;

const MAGIC: &[u8] = b"WELDSUMS1\n";

/// Most channels and longest channel name a serialised accumulator may have (a bound
/// against hostile input; real ones have a handful of short names).
const MAX_CHANNELS: u32 = 1024;
const MAX_NAME_BYTES: u32 = 4096;

/// The per-pixel sums of a render's iterations (radiance, its squares, any other
/// channel): merge the sums of disjoint iteration ranges of the same render, in any
/// order, to get the sums of their union; `image()` is their mean.
#[pyclass(module = "weld")]
#[derive(Clone)]
pub struct Sums {
    pub acc: Accumulator,
}

#[pymethods]
impl Sums {
    /// Width of the image in pixels.
    #[getter]
    fn width(&self) -> usize {
        self.acc.width
    }

    /// Height of the image in pixels.
    #[getter]
    fn height(&self) -> usize {
        self.acc.height
    }

    /// Iterations summed.
    #[getter]
    fn iterations(&self) -> u64 {
        self.acc.iterations()
    }

    /// Names of the channels, radiance first.
    #[getter]
    fn channels(&self) -> Vec<String> {
        self.acc.channels().iter().map(|c| c.name.clone()).collect()
    }

    /// Adds the sums of `other` (disjoint iterations of the same render: same size,
    /// same channels). Raises ValueError when they do not fit.
    fn merge(&mut self, other: &Sums) -> PyResult<()> {
        guard(|| {
            self.acc
                .merge(&other.acc)
                .map_err(|e| PyValueError::new_err(format!("Sums.merge: {e}")))
        })
    }

    /// The mean image over the iterations: (H, W, 3) float32.
    fn image<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f32>>> {
        guard(|| to_array(py, &self.acc.image()))
    }

    /// The per-pixel variance of the mean, from the spread of the iterations' estimates
    /// (zero below two iterations): (H, W, 3) float32.
    fn variance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f32>>> {
        guard(|| to_array(py, &self.acc.variance_of_mean()))
    }

    /// The sums as bytes ([`Sums::from_bytes`] reads them back).
    fn to_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &encode(&self.acc))
    }

    /// Sums from [`Sums::to_bytes`]'s bytes; ValueError when they are not such bytes.
    #[staticmethod]
    fn from_bytes(data: &[u8]) -> PyResult<Sums> {
        guard(|| {
            decode(data)
                .map(|acc| Sums { acc })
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
            self.acc.width,
            self.acc.height,
            self.acc.iterations(),
            self.channels()
        )
    }
}

/// The bytes of `acc` in this module's format.
fn encode(acc: &Accumulator) -> Vec<u8> {
    let mut out = MAGIC.to_vec();
    for v in [acc.width as u64, acc.height as u64, acc.iterations()] {
        out.extend(v.to_le_bytes());
    }
    out.extend((acc.channels().len() as u32).to_le_bytes());
    for c in acc.channels() {
        out.extend((c.name.len() as u32).to_le_bytes());
        out.extend(c.name.as_bytes());
        out.extend((c.components as u32).to_le_bytes());
        for s in &c.data {
            out.extend(s.hi.to_le_bytes());
            out.extend(s.lo.to_le_bytes());
        }
    }
    out
}

/// Reads bytes of this module's format, checking every length against what is left
/// before allocating.
fn decode(data: &[u8]) -> Result<Accumulator, String> {
    let mut r = Reader { data, at: 0 };
    if r.take(MAGIC.len())? != MAGIC {
        return Err("not Weld sums (bad magic)".into());
    }
    let width = usize::try_from(r.u64()?).map_err(|_| "width too large")?;
    let height = usize::try_from(r.u64()?).map_err(|_| "height too large")?;
    let iterations = r.u64()?;
    let pixels = width
        .checked_mul(height)
        .ok_or_else(|| format!("{width} x {height} pixels overflow"))?;
    let count = r.u32()?;
    if count > MAX_CHANNELS {
        return Err(format!("{count} channels (at most {MAX_CHANNELS})"));
    }
    let mut channels = Vec::new();
    for _ in 0..count {
        let len = r.u32()?;
        if len > MAX_NAME_BYTES {
            return Err(format!("a channel name of {len} bytes"));
        }
        let name = String::from_utf8(r.take(len as usize)?.to_vec())
            .map_err(|_| "a channel name is not UTF-8")?;
        let components = r.u32()? as usize;
        let values = pixels
            .checked_mul(components)
            .filter(|n| n.checked_mul(16).is_some_and(|b| b <= r.left()))
            .ok_or_else(|| format!("channel {name}: fewer bytes than its sums need"))?;
        let mut sums = Vec::with_capacity(values);
        for _ in 0..values {
            let hi = f64::from_le_bytes(r.array()?);
            let lo = f64::from_le_bytes(r.array()?);
            sums.push(Sum { hi, lo });
        }
        channels.push(Channel {
            name,
            components,
            data: sums,
        });
    }
    if r.left() != 0 {
        return Err(format!("{} bytes after the sums", r.left()));
    }
    Accumulator::from_parts(width, height, iterations, channels)
}

/// Reads a byte slice front to back.
struct Reader<'a> {
    data: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn left(&self) -> usize {
        self.data.len() - self.at
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        if n > self.left() {
            return Err("the data ends early".into());
        }
        let s = &self.data[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N)?);
        Ok(a)
    }

    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.array()?))
    }

    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.array()?))
    }
}
