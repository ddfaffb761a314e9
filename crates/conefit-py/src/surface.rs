//! `conefit.Surface`: a surface prepared for fitting (welded, oriented, scaled, with its search tree and
//! curvature), from a file ([`conefit::Surface::open`]: STL, OBJ, PLY, IGES, STEP) or from numpy arrays
//! ([`conefit::Surface::from_triangles`]). Model units on the way in and out.

use crate::errors::surface_error;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;

/// A surface to fit: open one with `Surface.open(path)` or make one from arrays with `Surface.from_arrays`.
#[pyclass(module = "conefit", frozen)]
pub struct Surface {
    /// The prepared surface, shared with the fits made on it.
    pub inner: Arc<conefit::Surface>,
}

/// `obj` as a C-contiguous numpy array of `dtype` ("float64", "int64"), refusing a dtype of another kind
/// (`kinds`: numpy's kind letters that convert without loss of meaning) and any shape but (rows, 3).
fn array_n3<'py>(obj: &Bound<'py, PyAny>, what: &str, dtype: &str, kinds: &str) -> PyResult<Bound<'py, PyAny>> {
    let np = obj.py().import("numpy")?;
    let a = np.call_method1("asarray", (obj,))?;
    let kind: String = a.getattr("dtype")?.getattr("kind")?.extract()?;
    if !kinds.contains(kind.as_str()) {
        let name: String = a.getattr("dtype")?.getattr("name")?.extract()?;
        return Err(PyValueError::new_err(format!(
            "{what} must be an array of {} (got dtype {name})",
            if dtype == "float64" { "numbers" } else { "integers" }
        )));
    }
    let shape: Vec<usize> = a.getattr("shape")?.extract()?;
    if shape.len() != 2 || shape[1] != 3 {
        return Err(PyValueError::new_err(format!(
            "{what} must have the shape (n, 3) (got {shape:?})"
        )));
    }
    np.call_method1("ascontiguousarray", (a, dtype))
}

/// The length unit a caller names ("mm", "cm", "m", "inch", "ft"); ValueError for another name.
fn unit_of(units: Option<&str>) -> PyResult<Option<conefit::surface::unit::LengthUnit>> {
    units
        .map(|u| conefit::surface::unit::LengthUnit::parse(u).map_err(|e| PyValueError::new_err(format!("units: {e}"))))
        .transpose()
}

#[pymethods]
impl Surface {
    /// Reads and prepares a surface file: a mesh (STL, OBJ, PLY) or a CAD model (IGES, STEP; its B-spline faces,
    /// or those of `faces`, by index as `info()["faces"]` lists them). `flip` puts the tool on the other side;
    /// `chord` is the tessellation's chord error relative to the faces' size (CAD models only). A file that
    /// cannot be read raises `conefit.ReadError` naming the file and line. `units` names the length unit of a file
    /// that names none (a mesh): "mm", "cm", "m", "inch" or "ft".
    #[staticmethod]
    #[pyo3(signature = (path, flip = false, faces = None, chord = None, units = None))]
    fn open(
        py: Python<'_>,
        path: PathBuf,
        flip: bool,
        faces: Option<Vec<usize>>,
        chord: Option<f64>,
        units: Option<&str>,
    ) -> PyResult<Surface> {
        let chord = chord.unwrap_or(conefit::surface::exact::CHORD);
        conefit::limits::check_chord(chord).map_err(|e| PyValueError::new_err(format!("chord: {e}")))?;
        if faces.as_ref().is_some_and(|f| f.is_empty()) {
            return Err(PyValueError::new_err("faces: the face list is empty"));
        }
        let options = conefit::SurfaceOptions {
            flip,
            faces,
            chord,
            unit: unit_of(units)?,
            ..Default::default()
        };
        let surface = py
            .detach(|| conefit::Surface::open(&path, &options))
            .map_err(|e| surface_error(py, &e))?;
        Ok(Surface {
            inner: Arc::new(surface),
        })
    }

    /// Prepares a surface from a triangle mesh held in memory, welded and oriented like a file's: `vertices` an
    /// (n, 3) array of positions (model units; converted to float64) and `triangles` an (m, 3) array of vertex
    /// indices (any integer dtype). `flip` puts the tool on the other side; `units` names the length unit.
    #[staticmethod]
    #[pyo3(signature = (vertices, triangles, flip = false, units = None))]
    fn from_arrays(
        py: Python<'_>,
        vertices: &Bound<'_, PyAny>,
        triangles: &Bound<'_, PyAny>,
        flip: bool,
        units: Option<&str>,
    ) -> PyResult<Surface> {
        let v = array_n3(vertices, "vertices", "float64", "fiu")?;
        let t = array_n3(triangles, "triangles", "int64", "iu")?;
        let v: PyReadonlyArray2<f64> = v.extract()?;
        let t: PyReadonlyArray2<i64> = t.extract()?;
        let positions: Vec<conefit::geom::DVec3> = v
            .as_slice()?
            .chunks_exact(3)
            .map(|p| conefit::geom::DVec3::new(p[0], p[1], p[2]))
            .collect();
        if let Some(k) = positions.iter().position(|p| !p.is_finite()) {
            return Err(PyValueError::new_err(format!("vertices[{k}] is not finite")));
        }
        let n = positions.len() as i64;
        let mut tris = Vec::with_capacity(t.shape()[0]);
        for (k, c) in t.as_slice()?.chunks_exact(3).enumerate() {
            if let Some(&bad) = c.iter().find(|&&i| i < 0 || i >= n) {
                return Err(PyValueError::new_err(format!(
                    "triangles[{k}] refers to vertex {bad}, but there are {n} vertices"
                )));
            }
            tris.push([c[0] as u32, c[1] as u32, c[2] as u32]);
        }
        if n > u32::MAX as i64 {
            return Err(PyValueError::new_err(format!(
                "{n} vertices are more than a mesh can index"
            )));
        }
        let options = conefit::SurfaceOptions {
            flip,
            unit: unit_of(units)?,
            ..Default::default()
        };
        let surface = py
            .detach(|| conefit::Surface::from_triangles(&positions, &tris, &options))
            .map_err(|e| surface_error(py, &e))?;
        Ok(Surface {
            inner: Arc::new(surface),
        })
    }

    /// What `conefit info --json` prints: triangles, vertices, components, boundary, bounding box and area (model
    /// units), curvature ranges, cleaning, sewing and the faces of a CAD model.
    fn info(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        crate::json::to_python(py, &conefit::export::info::SurfaceInfo::of(&self.inner))
    }

    /// The prepared mesh in model units: (vertices (n, 3) float64, triangles (m, 3) int64), welded and oriented
    /// (the tool stands on the side the normals point to), long triangles of a mesh split.
    fn mesh<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let s = &self.inner;
        let v: Vec<f64> = s
            .mesh
            .positions
            .iter()
            .flat_map(|&p| s.normalization.to_model(p).to_array())
            .collect();
        let t: Vec<i64> = s.mesh.triangles.iter().flat_map(|t| t.map(i64::from)).collect();
        let nv = s.mesh.positions.len();
        let nt = s.mesh.triangles.len();
        Ok((
            PyArray1::from_vec(py, v).reshape([nv, 3])?.into_any(),
            PyArray1::from_vec(py, t).reshape([nt, 3])?.into_any(),
        ))
    }

    /// The file the surface was read from (None for arrays).
    #[getter]
    fn path(&self) -> Option<String> {
        self.inner.source.path.as_ref().map(|p| p.display().to_string())
    }

    /// The number of triangles of the prepared mesh.
    #[getter]
    fn triangles(&self) -> usize {
        self.inner.mesh.triangles.len()
    }

    /// The longest side of the bounding box, model units: what `normalized=True` lengths are relative to.
    #[getter]
    fn size(&self) -> f64 {
        self.inner.normalization.scale
    }

    /// The model's length unit: "mm", "cm", "m", "inch", "ft" or "unknown" (a CAD file's own, else the one given
    /// as `units`).
    #[getter]
    fn units(&self) -> &'static str {
        self.inner.source.unit.name()
    }

    /// What reading and preparing the surface had to say.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.source.warnings.clone()
    }

    fn __repr__(&self) -> String {
        format!(
            "Surface({}, {} triangles, size {:.6})",
            self.path().map_or("from arrays".to_string(), |p| format!("{p:?}")),
            self.triangles(),
            self.size()
        )
    }
}
