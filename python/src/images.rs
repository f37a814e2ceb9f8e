//! Images between Weld and NumPy, and `weld.read` / `weld.write`.
//!
//! An image is a `float32` array of shape (H, W, 3): linear RGB, rows top to bottom, as
//! [`weld::image_io::Image`] holds it.

use std::path::PathBuf;

use numpy::ndarray::Array3;
use numpy::{PyArray3, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use weld::image_io::{read_image, write_image, Image};
use weld::math::Rgb;

use crate::errors::{guard, IntoPy};

/// `img` as a new (H, W, 3) `float32` array, read-only (a render's image is its result,
/// not a buffer to draw into; `.copy()` gives a writable one).
pub fn to_array<'py>(py: Python<'py>, img: &Image) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let flat: Vec<f32> = img.data.iter().flat_map(|c| [c.x, c.y, c.z]).collect();
    let array = Array3::from_shape_vec((img.height, img.width, 3), flat).map_err(|e| {
        PyValueError::new_err(format!("image of {} x {}: {e}", img.width, img.height))
    })?;
    let array = PyArray3::from_owned_array(py, array);
    let kwargs = PyDict::new(py);
    kwargs.set_item("write", false)?;
    array.call_method("setflags", (), Some(&kwargs))?;
    Ok(array)
}

/// An (H, W, 3) array as an image.
fn from_array(array: &PyReadonlyArray3<'_, f32>) -> PyResult<Image> {
    let shape = array.shape();
    let (h, w) = (shape[0], shape[1]);
    if shape[2] != 3 || w == 0 || h == 0 {
        return Err(PyValueError::new_err(format!(
            "image: expected an array of shape (H, W, 3) with H, W > 0, got {shape:?}"
        )));
    }
    let view = array.as_array();
    let mut img = Image::new(w, h);
    for (y, row) in img.data.chunks_exact_mut(w).enumerate() {
        for (x, px) in row.iter_mut().enumerate() {
            *px = Rgb::new(view[[y, x, 0]], view[[y, x, 1]], view[[y, x, 2]]);
        }
    }
    Ok(img)
}

/// Reads an image file (.pfm, .exr, .hdr, .png, .jpg) into an (H, W, 3) float32 array.
#[pyfunction]
pub fn read<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyArray3<f32>>> {
    guard(|| {
        let img = py.detach(|| read_image(&path)).py_err(py)?;
        to_array(py, &img)
    })
}

/// Writes an (H, W, 3) float32 array; the extension picks the format (.exr, .pfm,
/// .hdr, .png). Written to a temporary file and renamed, so no reader sees half of it.
#[pyfunction]
pub fn write(py: Python<'_>, path: PathBuf, image: PyReadonlyArray3<'_, f32>) -> PyResult<()> {
    guard(|| {
        let img = from_array(&image)?;
        py.detach(|| write_image(&path, &img)).py_err(py)
    })
}
