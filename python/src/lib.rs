//! The compiled half of the `weld` Python package (`weld._weld`): scenes, renders, sums
//! and image files, with NumPy arrays. `python/python/weld/__init__.py` re-exports it with
//! docstrings; `python/python/weld/_weld.pyi` types it.
//!
//! Layout: [`options`] (keyword arguments into the library's render request),
//! [`scene`] (`weld.load`, `Scene`), [`render`] (`Scene.render` on a worker thread,
//! `Render`), [`sums`] (`Sums`: an accumulator Python can pickle and merge, for Ray),
//! [`images`] (`weld.read`, `weld.write`, arrays), [`errors`] (Weld's errors as Python
//! exceptions; no panic crosses into Python).

use pyo3::prelude::*;

mod errors;
mod images;
mod options;
mod render;
mod scene;
mod sums;

#[pymodule]
fn _weld(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(scene::load, m)?)?;
    m.add_function(wrap_pyfunction!(scene::scenes, m)?)?;
    m.add_function(wrap_pyfunction!(images::read, m)?)?;
    m.add_function(wrap_pyfunction!(images::write, m)?)?;
    m.add_class::<scene::Scene>()?;
    m.add_class::<render::Render>()?;
    m.add_class::<sums::Sums>()?;
    m.add(
        "ALGORITHMS",
        weld::transport::Algorithm::ALL.map(|a| a.name()).to_vec(),
    )?;
    Ok(())
}
