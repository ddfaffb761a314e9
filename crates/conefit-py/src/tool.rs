//! `conefit.Tool`: the conical flank of the tool as the paper gives it (axis length L, slope c, width w) or as a
//! machinist does (radii at the thin and the thick end and the flutes' length), with an optional shank and
//! holder (cylinders above the thick end) for the collision check ([`conefit::Tool`]).

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// A tool: `Tool(length=L, slope=c, width=w)` (the paper's Sec. 3) or `Tool.from_radii(r1, r2, length)`;
/// `shank` and `holder` are (diameter, length) pairs. Model units, unless the fit is told `normalized=True`.
#[pyclass(module = "conefit", frozen)]
#[derive(Clone)]
pub struct Tool {
    /// The library's tool.
    pub inner: conefit::Tool,
}

fn cylinder(v: Option<(f64, f64)>, what: &str) -> PyResult<Option<conefit::Cylinder>> {
    v.map(|(d, h)| conefit::Cylinder::new(d, h).map_err(|e| PyValueError::new_err(format!("{what}: {e}"))))
        .transpose()
}

fn with_parts(cone: conefit::Cone, shank: Option<(f64, f64)>, holder: Option<(f64, f64)>) -> PyResult<Tool> {
    Ok(Tool {
        inner: conefit::Tool {
            cone,
            shank: cylinder(shank, "shank")?,
            holder: cylinder(holder, "holder")?,
        },
    })
}

#[pymethods]
impl Tool {
    /// The paper's cone: axis length `length` (L), slope `slope` (c, the sine of the half angle, in [0, 1)) and
    /// width `width` (w, the distance from the axis midpoint to the surface). Raises ValueError when no such cone
    /// exists (the thin end past the apex, a negative length, ...).
    #[new]
    #[pyo3(signature = (*, length, slope, width, shank = None, holder = None))]
    fn new(
        length: f64,
        slope: f64,
        width: f64,
        shank: Option<(f64, f64)>,
        holder: Option<(f64, f64)>,
    ) -> PyResult<Tool> {
        let cone = conefit::Cone::new(length, slope, width).map_err(|e| PyValueError::new_err(e.to_string()))?;
        with_parts(cone, shank, holder)
    }

    /// The cone of a tapered mill as a catalogue names it: radius `r1` at the thin end (the tip), `r2` at the
    /// thick end, flutes of axial length `length`.
    #[staticmethod]
    #[pyo3(signature = (r1, r2, length, shank = None, holder = None))]
    fn from_radii(
        r1: f64,
        r2: f64,
        length: f64,
        shank: Option<(f64, f64)>,
        holder: Option<(f64, f64)>,
    ) -> PyResult<Tool> {
        let cone = conefit::Cone::from_radii(r1, r2, length).map_err(|e| PyValueError::new_err(e.to_string()))?;
        with_parts(cone, shank, holder)
    }

    /// L: the axis length.
    #[getter]
    fn length(&self) -> f64 {
        self.inner.cone.length
    }

    /// c: the slope (sine of the half angle).
    #[getter]
    fn slope(&self) -> f64 {
        self.inner.cone.slope
    }

    /// w: the width, the distance from the axis midpoint to the surface.
    #[getter]
    fn width(&self) -> f64 {
        self.inner.cone.width
    }

    /// The radius at the thin end.
    #[getter]
    fn r1(&self) -> f64 {
        self.inner.cone.radii().0
    }

    /// The radius at the thick end.
    #[getter]
    fn r2(&self) -> f64 {
        self.inner.cone.radii().1
    }

    /// The shank as (diameter, length), or None.
    #[getter]
    fn shank(&self) -> Option<(f64, f64)> {
        self.inner.shank.map(|c| (c.diameter, c.length))
    }

    /// The holder as (diameter, length), or None.
    #[getter]
    fn holder(&self) -> Option<(f64, f64)> {
        self.inner.holder.map(|c| (c.diameter, c.length))
    }

    fn __repr__(&self) -> String {
        let c = &self.inner.cone;
        let mut s = format!("Tool(length={}, slope={}, width={}", c.length, c.slope, c.width);
        if let Some((d, h)) = self.shank() {
            s += &format!(", shank=({d}, {h})");
        }
        if let Some((d, h)) = self.holder() {
            s += &format!(", holder=({d}, {h})");
        }
        s + ")"
    }

    fn __eq__(&self, other: &Tool) -> bool {
        self.inner == other.inner
    }
}
