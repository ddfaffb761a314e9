//! DIR/residual.stl: the part of the machinable surface that no selected patch covers, the input of a
//! point-milling finish (the paper's Sec. 6 leaves it to one). It is made of the triangles of the coverage
//! samples' mesh ([`crate::pipeline::evaluate::SampleMesh`], which the maps draw on) whose centroid sample no
//! selected patch covers and that are not buried inside another solid of the part; model units. Its area in
//! report.json (`residual_area`) is the measured one: the machinable area less what the selected patches cover.

use super::maps::SurfaceMaps;
use super::write::{write_atomic, write_stl_binary, WriteError};
use crate::geom::DVec3;
use crate::surface::Surface;
use crate::Fit;
use std::path::Path;

/// The uncovered region as a mesh in model units.
#[derive(Clone, Debug, Default)]
pub struct Residual {
    /// Vertex positions, model units (only those the triangles use).
    pub positions: Vec<DVec3>,
    /// Triangles, as indices into `positions`.
    pub triangles: Vec<[u32; 3]>,
    /// The area of these triangles, model units squared.
    pub area: f64,
}

/// The sample-mesh triangles of `maps` whose centroid sample no selected patch of `fit` covers, and that are not
/// buried (the samples are the mesh's vertices, then its triangles' centroids, as in the fit).
pub fn residual(surface: &Surface, fit: &Fit, maps: &SurfaceMaps) -> Residual {
    let (atlas, nz) = (&fit.atlas, surface.normalization);
    let nv = maps.positions.len();
    let covered = |t: usize| {
        atlas
            .selected
            .iter()
            .any(|&k| atlas.patches[k].coverage.covered.get(nv + t).copied().unwrap_or(false))
    };
    let buried = |t: usize| atlas.buried.get(nv + t).copied().unwrap_or(false);
    let mut index = vec![u32::MAX; nv];
    let mut out = Residual::default();
    for (t, tri) in maps.triangles.iter().enumerate() {
        if covered(t) || buried(t) {
            continue;
        }
        let corners = tri.map(|v| {
            let v = v as usize;
            if index[v] == u32::MAX {
                index[v] = out.positions.len() as u32;
                out.positions.push(nz.to_model(maps.positions[v]));
            }
            index[v]
        });
        let [a, b, c] = corners.map(|i| out.positions[i as usize]);
        out.area += 0.5 * (b - a).cross(c - a).length();
        out.triangles.push(corners);
    }
    out
}

/// Writes DIR/residual.stl (binary STL, model units; no triangles when the selected patches cover everything).
pub fn write_residual(path: &Path, residual: &Residual) -> Result<(), WriteError> {
    write_atomic(path, |w| write_stl_binary(w, &residual.positions, &residual.triangles))
}
