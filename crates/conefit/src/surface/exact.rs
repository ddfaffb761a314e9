//! CAD surfaces behind the same interface as meshes: the B-spline faces of a model are tessellated (for the
//! segmentation, the BVH and the first guess of every footpoint) with a chord error well below the fitting
//! tolerance, and every footpoint is then refined onto the exact B-spline by Newton's method from the mesh
//! footpoint, with the exact normal and principal curvatures. Later stages see no difference but accuracy.

use super::cad::CadModel;
use super::nurbs::{LocalGeometry, Tessellation, TrimmedSurface};
use crate::geom::DVec3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Default chord error of the tessellation, relative to the longest side of the model's bounding box: a tenth
/// of the default fitting tolerance (5e-4). The mesh serves the segmentation, the search tree and the first
/// guess of each footpoint; the footpoints themselves are exact.
pub const CHORD: f64 = 5e-5;

/// The exact faces behind a tessellated surface and, for every mesh vertex, where it lies on them (model
/// units).
#[derive(Clone, Debug)]
pub struct ExactGeometry {
    /// The faces used, with the index each has in the model (its --faces index).
    pub faces: Vec<(usize, TrimmedSurface)>,
    /// For every mesh vertex (after welding): the face (index into `faces`) and its (u, v).
    pub vertex_param: Vec<(u32, [f64; 2])>,
}

/// Why the faces of a model cannot become a surface.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FaceError {
    #[error("the model has no B-spline face to fit (its {0} faces are of other kinds)")]
    NoBSplineFace(usize),
    #[error("there is no face {index}: the model has {count} faces (0 to {last})", last = count.saturating_sub(1))]
    NoSuchFace { index: usize, count: usize },
    #[error("face {index} is a {kind} without geometry (the reader could not build it; its warnings say why)")]
    NoGeometry { index: usize, kind: String },
    #[error("face {index} has no triangles after tessellation (its trimmed region is empty)")]
    Empty { index: usize },
    #[error("face {index} ({kind}) cannot be tessellated: {why}")]
    Unusable { index: usize, kind: String, why: String },
    #[error(transparent)]
    Memory(#[from] crate::memory::MemoryError),
}

/// The tessellation of a model's faces: a soup of positions (model units) and triangles, with the face and
/// (u, v) of every position.
pub struct TessellatedModel {
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
    pub parts: ExactParts,
    /// The faces whose tessellation reached their size cap ([`super::nurbs::triangle_cap`]) and the chord they
    /// got instead of the one asked for.
    pub warnings: Vec<String>,
}

/// The faces used and, per input position, the face (index into `faces`) and (u, v) it lies at.
pub struct ExactParts {
    pub params: Vec<(u32, [f64; 2])>,
    pub faces: Vec<(usize, TrimmedSurface)>,
}

/// Tessellates the chosen faces (default: every free-form B-spline face) with the chord error `chord_rel` times the
/// longest side of their control points' bounding box. A face that would need more than its cap
/// ([`super::nurbs::triangle_cap`]) is tessellated coarser (a warning names it and its chord); all faces together
/// may have no more triangles than the memory available holds once the surface is built from them
/// ([`crate::memory::BYTES_PER_TRIANGLE`] each; beyond: an error, and the remaining faces are not tessellated).
pub fn tessellate_model(
    model: &CadModel,
    chosen: Option<&[usize]>,
    chord_rel: f64,
) -> Result<TessellatedModel, FaceError> {
    let indices: Vec<usize> = match chosen {
        Some(list) => list.to_vec(),
        None => (0..model.faces.len())
            .filter(|&i| model.faces[i].freeform && model.faces[i].geometry.is_some())
            .collect(),
    };
    if indices.is_empty() {
        return Err(FaceError::NoBSplineFace(model.faces.len()));
    }
    let mut faces = Vec::with_capacity(indices.len());
    for &i in &indices {
        let face = model.faces.get(i).ok_or(FaceError::NoSuchFace {
            index: i,
            count: model.faces.len(),
        })?;
        let geometry = face.geometry.clone().ok_or_else(|| FaceError::NoGeometry {
            index: i,
            kind: face.kind.clone(),
        })?;
        if let Err(why) = geometry
            .surface
            .validate()
            .and_then(|()| geometry.surface.check_extremes())
        {
            return Err(FaceError::Unusable {
                index: i,
                kind: face.kind.clone(),
                why,
            });
        }
        faces.push((i, geometry));
    }
    let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    for (_, f) in &faces {
        for p in &f.surface.ctrl {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
    }
    let chord = chord_rel * (hi - lo).max_element().max(1e-300);
    let budget = crate::memory::triangle_budget(crate::memory::BYTES_PER_TRIANGLE);
    // Refused at once when the plan of the grids alone says the triangles will not fit.
    let estimate: usize = faces.par_iter().map(|(_, f)| f.triangle_estimate(chord)).sum();
    if estimate > budget {
        return Err(FaceError::Memory(crate::memory::MemoryError {
            what: format!(
                "the tessellation of the {} faces at a chord of {chord:.3e} (about {estimate} triangles)",
                faces.len()
            ),
            needed: (estimate as u64).saturating_mul(crate::memory::BYTES_PER_TRIANGLE),
            available: crate::memory::available().unwrap_or(0),
        }));
    }
    let used = AtomicUsize::new(0);
    let meshes: Vec<Option<Tessellation>> = faces
        .par_iter()
        .map(|(_, f)| {
            // Past the budget the outcome is known (an error): the remaining faces are not tessellated.
            if used.load(Ordering::Relaxed) > budget {
                return None;
            }
            let m = f.tessellate(chord);
            used.fetch_add(m.triangles.len(), Ordering::Relaxed);
            Some(m)
        })
        .collect();
    let total = used.load(Ordering::Relaxed);
    if total > budget {
        return Err(FaceError::Memory(crate::memory::MemoryError {
            what: format!(
                "the tessellation of the {} faces at a chord of {chord:.3e} (at least {total} triangles)",
                faces.len()
            ),
            needed: (total as u64).saturating_mul(crate::memory::BYTES_PER_TRIANGLE),
            available: crate::memory::available().unwrap_or(0),
        }));
    }
    let mut warnings = Vec::new();
    let (mut positions, mut triangles, mut params) = (Vec::new(), Vec::new(), Vec::new());
    let what = || format!("joining the tessellations of {} faces ({total} triangles)", faces.len());
    crate::memory::try_reserve(&mut triangles, total, what)?;
    for (k, m) in meshes.into_iter().enumerate() {
        let Some(m) = m else { continue };
        if m.triangles.is_empty() {
            return Err(FaceError::Empty { index: faces[k].0 });
        }
        if m.chord > chord * (1.0 + 1e-9) {
            let f = &model.faces[faces[k].0];
            warnings.push(format!(
                "face {} ({} {}): its tessellation is capped at {} triangles: its chord is {:.3e} instead of \
                 {chord:.3e} (footpoints stay exact; a coarser --chord avoids the cap)",
                faces[k].0,
                f.id,
                f.kind,
                m.triangles.len(),
                m.chord
            ));
        }
        let base = positions.len() as u32;
        positions.extend_from_slice(&m.positions);
        params.extend(m.uv.iter().map(|uv| (k as u32, *uv)));
        triangles.extend(m.triangles.iter().map(|t| t.map(|v| v + base)));
    }
    Ok(TessellatedModel {
        positions,
        triangles,
        parts: ExactParts { params, faces },
        warnings,
    })
}

impl ExactGeometry {
    /// The exact footpoint of `x` (model units) near the mesh footpoint with barycentric weights `bary` in the
    /// triangle whose vertices are `corners`: Newton on the face from the interpolated (u, v). None when the
    /// corners lie on different faces, or Newton ends outside the trimmed face (then the mesh footpoint,
    /// which lies on the face's boundary, stands).
    pub fn refine(&self, corners: [u32; 3], bary: [f64; 3], x: DVec3) -> Option<LocalGeometry> {
        let p = corners.map(|v| self.vertex_param[v as usize]);
        if p[0].0 != p[1].0 || p[0].0 != p[2].0 {
            return None;
        }
        let (_, face) = &self.faces[p[0].0 as usize];
        let uv = [0, 1].map(|k| bary[0] * p[0].1[k] + bary[1] * p[1].1[k] + bary[2] * p[2].1[k]);
        let c = face.surface.closest_point(x, uv);
        if !c.point.is_finite() || !face.contains(c.uv) {
            return None;
        }
        let g = face.surface.geometry_at(c.uv[0], c.uv[1], face.reversed)?;
        Some(LocalGeometry { point: c.point, ..g })
    }

    /// The exact normal and curvature at vertex `v` (model units).
    pub fn at_vertex(&self, v: u32) -> Option<LocalGeometry> {
        let (f, uv) = self.vertex_param[v as usize];
        let (_, face) = &self.faces[f as usize];
        face.surface.geometry_at(uv[0], uv[1], face.reversed)
    }
}
