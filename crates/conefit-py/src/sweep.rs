//! `conefit.sweep`: every tool of a catalogue (a CSV or Fusion library file, or a dict of `Tool`s), or a grid of
//! the paper's (L, c, w), fitted to one surface with the shared work done once ([`conefit::sweep::sweep`]): the
//! best tool, a plan of a few tools, and each tool's `Fit`.

use crate::errors::{located, write_error};
use crate::fit::{options, Fit};
use crate::progress::PyProgress;
use crate::surface::Surface;
use crate::tool::Tool;
use conefit::export::sweep::{write_sweep, GridCells, SweepReport};
use conefit::sweep::catalogue::{Catalogue, CatalogueError, CatalogueTool, ModelUnit};
use conefit::sweep::grid::{Cell, Grid};
use conefit::sweep::SweepError;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::Arc;

/// A catalogue that cannot be read as `conefit.ReadError`, with `path` and `line` taken from its place
/// ("FILE:LINE", "FILE: tool N" or "FILE").
fn catalogue_error(py: Python<'_>, e: &CatalogueError) -> PyErr {
    let (path, line) = match e.place.rsplit_once(':') {
        Some((file, l)) if l.trim().parse::<usize>().is_ok() => (file.to_string(), l.trim().parse::<usize>().ok()),
        _ => (
            e.place.split_once(": ").map_or(e.place.clone(), |(f, _)| f.to_string()),
            None,
        ),
    };
    located(py, e.to_string(), path, line, None, e.message.clone())
}

/// The result of a sweep: `best`, `plan`, `plan_coverage`, each tool's `Fit` in `fits`, `report()` (the
/// sweep.json dict) and `write(dir)`.
#[pyclass(module = "conefit", frozen)]
pub struct Sweep {
    surface: Arc<conefit::Surface>,
    inner: conefit::sweep::Sweep,
    grid: Option<GridSweep>,
    notes: Vec<String>,
}

/// A grid sweep's grid, the cell of each tool, the cells left out with why, and model units per grid unit
/// (what [`GridCells`] borrows).
struct GridSweep {
    grid: Grid,
    cells: Vec<Cell>,
    left_out: Vec<(Cell, String)>,
    to_model: f64,
}

impl Sweep {
    fn with_grid<R>(&self, f: impl FnOnce(Option<&GridCells>) -> R) -> R {
        match &self.grid {
            Some(g) => f(Some(&GridCells {
                grid: &g.grid,
                cells: &g.cells,
                left_out: &g.left_out,
                to_model: g.to_model,
            })),
            None => f(None),
        }
    }

    fn report_of(&self) -> SweepReport {
        self.with_grid(|g| SweepReport::new(&self.surface, &self.inner, g))
    }
}

#[pymethods]
impl Sweep {
    /// The name of the tool whose selected patches cover the most (None: no tool covers anything).
    #[getter]
    fn best(&self) -> Option<String> {
        self.inner.best.map(|i| self.inner.fits[i].name.clone())
    }

    /// The plan: (name, added coverage) in machining order.
    #[getter]
    fn plan(&self) -> Vec<(String, f64)> {
        self.inner
            .plan
            .iter()
            .map(|s| (self.inner.fits[s.tool].name.clone(), s.added_coverage))
            .collect()
    }

    /// The fraction of the machinable area the plan's tools cover together.
    #[getter]
    fn plan_coverage(&self) -> f64 {
        self.inner.plan_coverage
    }

    /// Every tool's fit by name, in the sweep's order.
    #[getter]
    fn fits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for t in &self.inner.fits {
            let fit = Fit::new(py, Arc::clone(&self.surface), t.fit.clone())?;
            d.set_item(&t.name, Py::new(py, fit)?)?;
        }
        Ok(d)
    }

    /// What reading the catalogue and building the check surfaces had to say.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        let mut w = self.notes.clone();
        w.extend(self.inner.warnings.iter().cloned());
        w
    }

    /// sweep.json as a dict.
    fn report(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        crate::json::to_python(py, &self.report_of())
    }

    /// Writes what `conefit sweep -o DIR` writes: DIR/sweep.json, DIR/sweep.html and the full outputs of the best
    /// tool and of the plan's tools in DIR/<name>/. Returns the paths written.
    fn write(&self, py: Python<'_>, dir: PathBuf) -> PyResult<Vec<String>> {
        let written = py
            .detach(|| self.with_grid(|g| write_sweep(&dir, &self.surface, &self.inner, g)))
            .map_err(|e| write_error(&e))?;
        Ok(written.1.iter().map(|p| p.display().to_string()).collect())
    }

    fn __repr__(&self) -> String {
        format!(
            "Sweep({} tools, best {:?}, plan {:?}, plan_coverage {:.4})",
            self.inner.fits.len(),
            self.best(),
            self.plan().iter().map(|p| p.0.clone()).collect::<Vec<_>>(),
            self.plan_coverage()
        )
    }
}

/// The tools of `tools`: a catalogue file (CSV or Fusion library), a dict {name: Tool} or a list of Tools
/// (named "tool 0", "tool 1", ...). Returns them with the catalogue's warnings.
fn tools_from(
    py: Python<'_>,
    surface: &conefit::Surface,
    tools: &Bound<'_, PyAny>,
) -> PyResult<(Vec<CatalogueTool>, Vec<String>)> {
    if let Ok(d) = tools.cast::<PyDict>() {
        let mut out = Vec::new();
        for (k, v) in d.iter() {
            let name: String = k.extract()?;
            let tool: PyRef<Tool> = v
                .extract()
                .map_err(|_| PyTypeError::new_err(format!("tools['{name}'] is not a conefit.Tool")))?;
            out.push(CatalogueTool {
                source: format!("tools['{name}']"),
                name,
                tool: tool.inner,
            });
        }
        return Ok((out, Vec::new()));
    }
    if let Ok(path) = tools.extract::<PathBuf>() {
        let unit = ModelUnit::of(surface.source.unit);
        let c = Catalogue::read(&path, unit).map_err(|e| catalogue_error(py, &e))?;
        return Ok((c.tools, c.warnings));
    }
    let list: Vec<PyRef<Tool>> = tools
        .extract()
        .map_err(|_| PyTypeError::new_err("tools must be a catalogue file, a dict of name: Tool or a list of Tools"))?;
    Ok((
        list.iter()
            .enumerate()
            .map(|(k, t)| CatalogueTool {
                name: format!("tool {k}"),
                tool: t.inner,
                source: format!("tools[{k}]"),
            })
            .collect(),
        Vec::new(),
    ))
}

/// Sweeps tools over `surface`: `tools` (a catalogue file: a CSV `name,r1,r2,length[,shank_diameter,...]` or an
/// Autodesk Fusion tool library; a dict {name: Tool}; a list of Tools) or `grid` ("L=a:b:n,c=a:b:n,w=a:b:n").
/// `shank` and `holder` ((diameter, length)) go on every tool that has none. The other arguments as for `fit`.
/// The names must be unique: they name the output directories of `write`.
#[pyfunction]
#[pyo3(signature = (surface, tools = None, grid = None, tolerance = None, params = None, check = None, normalized = false, shank = None, holder = None, progress = None, clearance = None))]
#[allow(clippy::too_many_arguments)]
pub fn sweep(
    py: Python<'_>,
    surface: &Surface,
    tools: Option<&Bound<'_, PyAny>>,
    grid: Option<&str>,
    tolerance: Option<f64>,
    params: Option<&Bound<'_, PyDict>>,
    check: Option<&Bound<'_, PyAny>>,
    normalized: bool,
    shank: Option<(f64, f64)>,
    holder: Option<(f64, f64)>,
    progress: Option<Py<PyAny>>,
    clearance: Option<f64>,
) -> PyResult<Sweep> {
    let s = Arc::clone(&surface.inner);
    let (mut list, notes, grid) = match (tools, grid) {
        (Some(t), None) => {
            let (list, notes) = tools_from(py, &s, t)?;
            (list, notes, None)
        }
        (None, Some(spec)) => {
            let g = Grid::parse(spec).map_err(|e| PyValueError::new_err(format!("grid: {e}")))?;
            let (cells, left_out) = g.tools();
            if cells.is_empty() {
                return Err(PyValueError::new_err(
                    "grid: no cell of the grid is a cone (every thin end past the apex)",
                ));
            }
            let (cells, list): (Vec<Cell>, Vec<CatalogueTool>) = cells.into_iter().unzip();
            let to_model = if normalized { s.normalization.scale } else { 1.0 };
            let grid = GridSweep {
                grid: g,
                cells,
                left_out,
                to_model,
            };
            (list, Vec::new(), Some(grid))
        }
        _ => return Err(PyTypeError::new_err("give either tools or grid")),
    };
    let cylinder = |v: Option<(f64, f64)>, what: &str| {
        v.map(|(d, h)| conefit::Cylinder::new(d, h).map_err(|e| PyValueError::new_err(format!("{what}: {e}"))))
            .transpose()
    };
    let (shank, holder) = (cylinder(shank, "shank")?, cylinder(holder, "holder")?);
    for t in &mut list {
        t.tool.shank = t.tool.shank.or(shank);
        t.tool.holder = t.tool.holder.or(holder);
    }
    let mut seen = std::collections::HashSet::new();
    if let Some(t) = list.iter().find(|t| !seen.insert(t.name.clone())) {
        return Err(PyValueError::new_err(format!("two tools are named '{}'", t.name)));
    }
    let options = options(tolerance, params, check, normalized, clearance)?;
    let progress = progress.map(PyProgress::new);
    let result = py.detach(|| match &progress {
        Some(p) => conefit::sweep::sweep_with_progress(&s, &list, &options, p),
        None => conefit::sweep::sweep(&s, &list, &options),
    });
    if let Some(e) = progress.as_ref().and_then(|p| p.take_error()) {
        return Err(e);
    }
    let inner = result.map_err(|e| match e {
        SweepError::Check(c) => crate::errors::fit_error(py, &conefit::FitError::Check(c)),
        SweepError::NoTools => PyValueError::new_err("no tool to sweep"),
        e => PyValueError::new_err(e.to_string()),
    })?;
    Ok(Sweep {
        surface: s,
        inner,
        grid,
        notes,
    })
}
