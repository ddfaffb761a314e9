//! Data between Rust and Python through JSON: a serialisable value becomes the dict `json.loads` makes of it
//! (the same as reading the file the CLI writes), and a Python dict becomes a `serde_json::Value`.

use pyo3::prelude::*;
use serde::Serialize;

/// `value` as Python objects (dicts, lists, floats, ...): `json.loads` of its JSON.
pub fn to_python<T: Serialize>(py: Python<'_>, value: &T) -> PyResult<Py<PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| crate::errors::Error::new_err(e.to_string()))?;
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}

/// A Python object (a dict of numbers, lists, strings) as JSON, through `json.dumps`.
pub fn from_python(obj: &Bound<'_, PyAny>) -> PyResult<serde_json::Value> {
    let py = obj.py();
    let text: String = py
        .import("json")?
        .call_method1("dumps", (obj,))
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(format!("not JSON data: {e}")))?
        .extract()?;
    serde_json::from_str(&text).map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))
}
