//! The exceptions: `conefit.Error` for what the library refuses (a surface that cannot be prepared, a check
//! surface that cannot be built, an output that cannot be written), `conefit.ReadError` (a subclass) for a file
//! that cannot be read or parsed, naming the file and the line (attributes `path`, `line`, `byte`, `reason`), and
//! Python's `ValueError` for arguments out of range (an impossible tool, a bad tolerance, an unknown parameter).

use conefit::surface::read::{Location, ReadError as LibReadError};
use conefit::surface::SurfaceError;
use conefit::FitError;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    conefit,
    Error,
    PyException,
    "What conefit refuses: a surface it cannot prepare, a check surface it cannot build, an output it cannot write."
);
pyo3::create_exception!(
    conefit,
    ReadError,
    Error,
    "A file that cannot be read or parsed: `path`, `line` (1-based, text files) or `byte` (0-based, binary files) \
     where known, and `reason` (the message without the place)."
);

/// A `conefit.ReadError` with `message` (the library's, place included) and the place as attributes.
pub fn located(
    py: Python<'_>,
    message: String,
    path: String,
    line: Option<usize>,
    byte: Option<u64>,
    reason: String,
) -> PyErr {
    let err = ReadError::new_err(message);
    let value = err.value(py);
    // Setting attributes on a fresh exception object cannot fail short of memory; the message has the place anyway.
    let _ = value.setattr("path", path);
    let _ = value.setattr("line", line);
    let _ = value.setattr("byte", byte);
    let _ = value.setattr("reason", reason);
    err
}

/// A read error as `conefit.ReadError`, its message the library's ("FILE:LINE: what"), with the place as
/// attributes.
pub fn read_error(py: Python<'_>, e: &LibReadError) -> PyErr {
    let (line, byte) = match e.location {
        Some(Location::Line(l)) => (Some(l), None),
        Some(Location::Byte(b)) => (None, Some(b)),
        None => (None, None),
    };
    located(
        py,
        e.to_string(),
        e.path.display().to_string(),
        line,
        byte,
        e.message.clone(),
    )
}

/// A surface that could not be made: a read error as `conefit.ReadError`, the rest as `conefit.Error`.
pub fn surface_error(py: Python<'_>, e: &SurfaceError) -> PyErr {
    match e {
        SurfaceError::Read(r) => read_error(py, r),
        e => Error::new_err(e.to_string()),
    }
}

/// A fit that could not start: a tool or tolerance out of range is a `ValueError`; a check file that cannot be
/// read a `conefit.ReadError`; other check surfaces a `conefit.Error`.
pub fn fit_error(py: Python<'_>, e: &FitError) -> PyErr {
    match e {
        FitError::Range(_) | FitError::Tolerance(_) | FitError::Params(_) | FitError::Clearance(_) => {
            PyValueError::new_err(e.to_string())
        }
        FitError::Check(conefit::collision::CheckError::Read(r)) => {
            let err = read_error(py, r);
            // "check surface FILE:LINE: ..." as the library says it.
            let _ = err.value(py).setattr("args", (e.to_string(),));
            err
        }
        FitError::Check(c) => Error::new_err(c.to_string()),
    }
}

/// An output that could not be written, as `conefit.Error` naming the file.
pub fn write_error(e: &conefit::export::write::WriteError) -> PyErr {
    Error::new_err(e.to_string())
}
