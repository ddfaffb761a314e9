//! `conefit.fit`: the whole method (Sec. 4-5) on a surface with a tool, as [`conefit::fit`]; its `Fit` answers in
//! model units like the library's, `Fit.report()` is the report.json dict and `Fit.write(dir)` writes every file
//! `conefit fit -o DIR` writes.

use crate::errors::{fit_error, write_error};
use crate::progress::PyProgress;
use crate::surface::Surface;
use crate::tool::Tool;
use conefit::collision::CheckOptions;
use conefit::export::report::Report;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::Arc;

/// Table 1's parameters from a dict of the names [`conefit::Params`] uses (any subset; the rest keep their
/// defaults). Unknown names, values of the wrong type and values out of range raise ValueError.
pub fn params_from(params: Option<&Bound<'_, PyDict>>) -> PyResult<conefit::Params> {
    let mut value =
        serde_json::to_value(conefit::Params::default()).map_err(|e| crate::errors::Error::new_err(e.to_string()))?;
    if let Some(given) = params {
        let given = crate::json::from_python(given.as_any())?;
        let (Some(defaults), Some(given)) = (value.as_object_mut(), given.as_object()) else {
            return Err(PyValueError::new_err(
                "params must be a dict of parameter names and values",
            ));
        };
        for (k, v) in given {
            if !defaults.contains_key(k) {
                let mut names: Vec<&String> = defaults.keys().collect();
                names.sort();
                return Err(PyValueError::new_err(format!(
                    "unknown parameter '{k}' (the parameters are {})",
                    names.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
                )));
            }
            defaults.insert(k.clone(), v.clone());
        }
    }
    let params: conefit::Params =
        serde_json::from_value(value).map_err(|e| PyValueError::new_err(format!("params: {e}")))?;
    params.check().map_err(PyValueError::new_err)?;
    Ok(params)
}

/// What the tool is checked against: None or True, the part itself (every face of a CAD model, a mesh itself);
/// False, nothing (the tool is judged on the fitted surface alone, as in the paper); a path or a list of paths,
/// the part and those files (meshes or CAD models in the input's coordinates).
pub fn check_from(check: Option<&Bound<'_, PyAny>>) -> PyResult<CheckOptions> {
    let Some(c) = check else {
        return Ok(CheckOptions::model());
    };
    if c.is_none() {
        return Ok(CheckOptions::model());
    }
    if let Ok(b) = c.extract::<bool>() {
        return Ok(CheckOptions {
            enabled: b,
            files: Vec::new(),
        });
    }
    if let Ok(p) = c.extract::<PathBuf>() {
        return Ok(CheckOptions {
            enabled: true,
            files: vec![p],
        });
    }
    match c.extract::<Vec<PathBuf>>() {
        Ok(files) => Ok(CheckOptions { enabled: true, files }),
        Err(_) => Err(PyTypeError::new_err(
            "check must be None, True, False, a path or a list of paths",
        )),
    }
}

/// The options of a fit or a sweep.
pub fn options(
    tolerance: Option<f64>,
    params: Option<&Bound<'_, PyDict>>,
    check: Option<&Bound<'_, PyAny>>,
    normalized: bool,
    clearance: Option<f64>,
) -> PyResult<conefit::FitOptions> {
    Ok(conefit::FitOptions {
        units: if normalized {
            conefit::Units::Normalized
        } else {
            conefit::Units::Model
        },
        tolerance,
        params: params_from(params)?,
        check: check_from(check)?,
        clearance,
    })
}

/// One patch of a fit, model units: the fields of its report.json entry.
#[pyclass(module = "conefit", frozen, get_all)]
pub struct Patch {
    /// Its index among the patches (largest covered area first): the K of the patch-K files.
    pub id: usize,
    /// The greedy selection (Sec. 5) chose it.
    pub selected: bool,
    /// The fraction of the machinable area it covers.
    pub area_fraction: f64,
    /// The largest signed error (eq. 24): the worst undercut, model units.
    pub max_error: f64,
    /// The smallest signed error: the worst overcut (negative: the tool cuts in), model units.
    pub min_error: f64,
    /// Every error sample lies within the tolerance.
    pub within_tolerance: bool,
    /// True when the whole tool clears the part over the whole motion, None when not checked.
    pub collision_free: Option<bool>,
    /// The smallest signed distance from a check surface to the tool body, model units (None: not checked, or
    /// nothing came near).
    pub clearance: Option<f64>,
    /// The check surfaces that stopped the motion or that it cuts.
    pub limited_by: Vec<String>,
    axis_rows: Vec<[f64; 6]>,
}

#[pymethods]
impl Patch {
    /// The tool axis at increasing times as an (n, 6) float64 array: the ends p (x, y, z), where the distance
    /// to the surface is w - cL/2, and q (x, y, z), model units (report.json's "axis").
    #[getter]
    fn axis<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let flat: Vec<f64> = self.axis_rows.iter().flatten().copied().collect();
        Ok(PyArray1::from_vec(py, flat)
            .reshape([self.axis_rows.len(), 6])?
            .into_any())
    }

    fn __repr__(&self) -> String {
        let py_bool = |b: bool| if b { "True" } else { "False" };
        format!(
            "Patch(id={}, selected={}, area_fraction={:.4}, max_error={:.3e}, min_error={:.3e}, within_tolerance={}, collision_free={})",
            self.id,
            py_bool(self.selected),
            self.area_fraction,
            self.max_error,
            self.min_error,
            py_bool(self.within_tolerance),
            self.collision_free.map_or("None", py_bool)
        )
    }
}

/// A finished fit: what `conefit.fit` returns.
#[pyclass(module = "conefit", frozen)]
pub struct Fit {
    /// The surface it was fitted to (the outputs draw on it).
    pub surface: Arc<conefit::Surface>,
    /// The library's fit.
    pub inner: conefit::Fit,
    /// Its patches as report.json has them, made once.
    patches: Vec<Py<Patch>>,
}

impl Fit {
    /// The fit `inner` of `surface`, with its patches read from its report once.
    pub fn new(py: Python<'_>, surface: Arc<conefit::Surface>, inner: conefit::Fit) -> PyResult<Fit> {
        let patches = Report::new(&surface, &inner)
            .patches
            .into_iter()
            .map(|p| {
                Py::new(
                    py,
                    Patch {
                        id: p.id,
                        selected: p.selected,
                        area_fraction: p.area_fraction,
                        max_error: p.max_error,
                        min_error: p.min_error,
                        within_tolerance: p.within_tolerance,
                        collision_free: p.collision_free,
                        clearance: p.clearance,
                        limited_by: p.limited_by,
                        axis_rows: p.axis,
                    },
                )
            })
            .collect::<PyResult<_>>()?;
        Ok(Fit {
            surface,
            inner,
            patches,
        })
    }

    fn report_of(&self) -> Report<'_> {
        Report::new(&self.surface, &self.inner)
    }
}

#[pymethods]
impl Fit {
    /// The fraction of the machinable area covered by all patches.
    #[getter]
    fn coverage(&self) -> f64 {
        self.inner.coverage()
    }

    /// The fraction of the machinable area covered by the selected patches.
    #[getter]
    fn selected_coverage(&self) -> f64 {
        self.inner.selected_coverage()
    }

    /// The tolerance, model units.
    #[getter]
    fn tolerance(&self) -> f64 {
        self.inner.tolerance()
    }

    /// The whole tool, model units.
    #[getter]
    fn tool(&self) -> Tool {
        Tool {
            inner: *self.inner.tool(),
        }
    }

    /// What building the check surfaces had to say.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings.clone()
    }

    /// The input as the outputs name it (the file, or "(in memory)").
    #[getter]
    fn input(&self) -> String {
        self.inner.input.clone()
    }

    /// Every patch, largest covered area first (the ids of report.json).
    #[getter]
    fn patches(&self, py: Python<'_>) -> Vec<Py<Patch>> {
        self.patches.iter().map(|p| p.clone_ref(py)).collect()
    }

    /// The ids of the selected patches, in the order the greedy selection picked them.
    #[getter]
    fn selected(&self) -> Vec<usize> {
        self.inner.atlas.selected.clone()
    }

    /// report.json as a dict (the same keys and values; the file the CLI and `write` write).
    fn report(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        crate::json::to_python(py, &self.report_of())
    }

    /// Writes every output of `conefit fit -o DIR` into `dir` (created if needed): report.json, report.html,
    /// patch-K.apt, patch-K.csv and patch-K-envelope.ply per patch, surface-error.ply, surface-patches.ply,
    /// scene.glb and preview.png. Returns the paths written, in order.
    fn write(&self, py: Python<'_>, dir: PathBuf) -> PyResult<Vec<String>> {
        let written = py
            .detach(|| conefit::export::write_outputs(&dir, &self.surface, &self.inner))
            .map_err(|e| write_error(&e))?;
        Ok(written.iter().map(|p| p.display().to_string()).collect())
    }

    fn __repr__(&self) -> String {
        format!(
            "Fit({} patches, {} selected, coverage {:.4}, selected_coverage {:.4}, tolerance {:.3e})",
            self.inner.atlas.patches.len(),
            self.inner.atlas.selected.len(),
            self.coverage(),
            self.selected_coverage(),
            self.tolerance()
        )
    }
}

/// Table 1's parameters with their defaults, as the dict `params=` takes (lengths relative to the longest
/// bounding-box side).
#[pyfunction]
pub fn default_params(py: Python<'_>) -> PyResult<Py<PyAny>> {
    crate::json::to_python(py, &conefit::Params::default())
}

/// Fits conical envelopes of `tool` to `surface` (the paper's Sec. 4-5) and returns the `Fit`.
///
/// `tolerance`: the largest allowed deviation, model units (default 5e-4 of the longest bounding-box side).
/// `params`: a dict of Table 1's parameters to change (see `default_params()`). `check`: None or True checks
/// the whole tool against the part, False does not, a path or list of paths adds check surfaces.
/// `normalized`: the tool's lengths and the tolerance are relative to the longest bounding-box side (the
/// paper's units). `progress`: a callable `(stage, done, total)`. `clearance`: how far along the tool axis the
/// program (program.apt) approaches and retracts (default: the tool's length). The GIL is released while the
/// fit runs.
#[pyfunction]
#[pyo3(signature = (surface, tool, tolerance = None, params = None, check = None, normalized = false, progress = None, clearance = None))]
#[allow(clippy::too_many_arguments)]
pub fn fit(
    py: Python<'_>,
    surface: &Surface,
    tool: &Tool,
    tolerance: Option<f64>,
    params: Option<&Bound<'_, PyDict>>,
    check: Option<&Bound<'_, PyAny>>,
    normalized: bool,
    progress: Option<Py<PyAny>>,
    clearance: Option<f64>,
) -> PyResult<Fit> {
    let options = options(tolerance, params, check, normalized, clearance)?;
    let progress = progress.map(PyProgress::new);
    let (s, t) = (Arc::clone(&surface.inner), tool.inner);
    let result = py.detach(|| match &progress {
        Some(p) => conefit::fit_with_progress(&s, &t, &options, p),
        None => conefit::fit(&s, &t, &options),
    });
    if let Some(e) = progress.as_ref().and_then(|p| p.take_error()) {
        return Err(e);
    }
    let inner = result.map_err(|e| fit_error(py, &e))?;
    Fit::new(py, s, inner)
}
