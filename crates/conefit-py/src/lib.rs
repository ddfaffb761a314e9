//! conefit for Python: the library's [`conefit::Surface`], [`conefit::Tool`], [`conefit::fit`] and
//! [`conefit::sweep::sweep`] as the extension module `conefit._conefit` (pyo3, the stable ABI from Python 3.9),
//! re-exported by the package `conefit` (python/conefit). Lengths are the model's own units unless a call says
//! `normalized=True`; results answer in model units, as the library's `Fit` does.
//!
//! - [`surface`]: `Surface.open` (every format the CLI reads) and `Surface.from_arrays` (numpy vertices and
//!   triangles), `Surface.info()`.
//! - [`tool`]: `Tool(length=, slope=, width=)` (the paper's L, c, w) and `Tool.from_radii(r1, r2, length)`, with
//!   shank and holder.
//! - [`fit`]: `fit(surface, tool, ...)` and its `Fit` and `Patch` objects; the GIL is released while it runs.
//! - [`sweep`]: `sweep(surface, tools, ...)`: a catalogue file, a dict of tools or a grid.
//! - [`errors`]: `conefit.Error`, `conefit.ReadError` (with `path` and `line`), `ValueError` for bad arguments.

use pyo3::prelude::*;

pub mod errors;
pub mod fit;
pub mod json;
pub mod progress;
pub mod surface;
pub mod sweep;
pub mod tool;

/// The extension module `conefit._conefit`.
#[pymodule]
fn _conefit(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("DEFAULT_TOLERANCE", conefit::DEFAULT_TOLERANCE)?;
    m.add("Error", py.get_type::<errors::Error>())?;
    m.add("ReadError", py.get_type::<errors::ReadError>())?;
    m.add_class::<surface::Surface>()?;
    m.add_class::<tool::Tool>()?;
    m.add_class::<fit::Fit>()?;
    m.add_class::<fit::Patch>()?;
    m.add_class::<sweep::Sweep>()?;
    m.add_function(wrap_pyfunction!(fit::fit, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(fit::default_params, m)?)?;
    Ok(())
}
