//! CAD surfaces behind the same interface as meshes: the B-spline faces of a model are tessellated (for the
//! segmentation, the BVH and the first guess of every footpoint) with a chord error well below the fitting
//! tolerance and sewn into one mesh ([`super::sew`]), and every footpoint is then refined onto the exact
//! B-spline by Newton's method from the mesh footpoint, with the exact normal and principal curvatures (across a
//! sewn seam, on the face the foot lies on). Later stages see no difference but accuracy.

use super::{read, sew, Footpoint, Surface, SurfaceError, SurfaceOptions};
use crate::geom::DVec3;
use conefit_cad::model::CadModel;
use conefit_cad::nurbs::{LocalGeometry, Tessellation, TrimmedSurface};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Default chord error of the tessellation, relative to the longest side of the chosen faces' control-point bounding box: a tenth
/// of the default fitting tolerance (5e-4). The mesh serves the segmentation, the search tree and the first
/// guess of each footpoint; the footpoints themselves are exact.
pub const CHORD: f64 = 5e-5;

/// The exact faces behind a tessellated surface, the face of every triangle and, for every mesh vertex, where
/// it lies on them (model units). A vertex on a sewn seam lies on two faces or more ([`super::sew`]), a vertex
/// on a closed face's own seam at two parameters of one face: it has one (face, (u, v)) for each.
#[derive(Clone, Debug)]
pub struct ExactGeometry {
    /// The faces used, with the index each has in the model (its --faces index).
    pub faces: Vec<(usize, TrimmedSurface)>,
    /// For every mesh triangle: the face (index into `faces`) it is a piece of.
    pub triangle_face: Vec<u32>,
    /// Per vertex, where its entries in `params` begin: vertex v's are `params[param_start[v]..param_start[v +
    /// 1]]` (one entry more than there are vertices).
    pub param_start: Vec<u32>,
    /// (face, (u, v)) of every vertex, the face an index into `faces`, in the order the faces were tessellated.
    pub params: Vec<(u32, [f64; 2])>,
    /// For every face: its triangles wind against its normal (cleaning reversed it to agree with its shell,
    /// or the tool was put on the other side), by the majority of its triangles.
    pub face_against: Vec<bool>,
}

/// Why the faces of a model cannot become a surface.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FaceError {
    /// No face to fit: none chosen, and the model has no free-form face with geometry; the number of faces
    /// it has.
    #[error("the model has no B-spline face to fit (its {0} faces are of other kinds)")]
    NoBSplineFace(usize),
    /// A chosen face index (--faces) beyond the model's faces.
    #[error("there is no face {index}: the model has {count} faces (0 to {last})", last = count.saturating_sub(1))]
    NoSuchFace {
        /// The index asked for.
        index: usize,
        /// The number of faces in the model.
        count: usize,
    },
    /// A chosen face the reader could not build.
    #[error("face {index} is a {kind} without geometry (the reader could not build it; its warnings say why)")]
    NoGeometry {
        /// The face's index in the model.
        index: usize,
        /// What the file calls its surface (the face's `kind`).
        kind: String,
    },
    /// A face whose trimmed region gave no triangles.
    #[error("face {index} has no triangles after tessellation (its trimmed region is empty)")]
    Empty {
        /// The face's index in the model.
        index: usize,
    },
    /// A face whose NURBS surface is inconsistent or extreme (`NurbsSurface::validate`, `check_extremes`).
    #[error("face {index} ({kind}) cannot be tessellated: {why}")]
    Unusable {
        /// The face's index in the model.
        index: usize,
        /// What the file calls its surface.
        kind: String,
        /// What the check refused.
        why: String,
    },
    /// The tessellation would need more memory than is available.
    #[error(transparent)]
    Memory(#[from] crate::memory::MemoryError),
}

/// The tessellation of a model's faces: a soup of positions (model units) and triangles, with the face and
/// (u, v) of every position. Every triangle's corners lie on one face.
pub struct TessellatedModel {
    /// Vertex positions (model units), face after face, not welded.
    pub positions: Vec<DVec3>,
    /// Vertex indices into `positions`.
    pub triangles: Vec<[u32; 3]>,
    /// The faces and, per position, the face and (u, v) it lies at.
    pub parts: ExactParts,
    /// The faces whose tessellation reached their size cap ([`conefit_cad::nurbs::triangle_cap`]) and the chord they
    /// got instead of the one asked for.
    pub warnings: Vec<String>,
    /// The largest chord error of the faces' tessellations (model units): the one asked for, or more where a
    /// face needed more triangles than the cap allows.
    pub chord: f64,
}

/// The faces used and, per input position, the face (index into `faces`) and (u, v) it lies at.
pub struct ExactParts {
    /// Per input position: the face (index into `faces`) and its (u, v) there.
    pub params: Vec<(u32, [f64; 2])>,
    /// The faces used, with the index each has in the model (its --faces index).
    pub faces: Vec<(usize, TrimmedSurface)>,
}

/// Tessellates the chosen faces (default: every free-form B-spline face) with the chord error `chord_rel` times the
/// longest side of their control points' bounding box. A face that would need more than its cap
/// ([`conefit_cad::nurbs::triangle_cap`]) is tessellated coarser (a warning names it and its chord); all faces together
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
    let reached = meshes.iter().flatten().map(|m| m.chord).fold(chord, f64::max);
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
        chord: reached,
    })
}

impl ExactGeometry {
    /// The exact geometry behind a cleaned mesh of `nv` vertices made from the tessellated `parts` with the
    /// input `triangles` (`map`: where cleaning took its positions and triangles): every vertex collects the
    /// distinct (face, (u, v)) of the positions welded into it.
    pub fn new(parts: ExactParts, triangles: &[[u32; 3]], nv: usize, map: &super::mesh::CleanMap) -> Self {
        let ExactParts { params, faces } = parts;
        let mut order: Vec<(u32, u32)> = map
            .vertex_of_input
            .iter()
            .enumerate()
            .filter(|(_, &v)| v != u32::MAX)
            .map(|(i, &v)| (v, i as u32))
            .collect();
        order.sort_unstable();
        let mut param_start = Vec::with_capacity(nv + 1);
        let mut out: Vec<(u32, [f64; 2])> = Vec::with_capacity(order.len());
        let mut next = 0;
        for v in 0..nv as u32 {
            param_start.push(out.len() as u32);
            let first = out.len();
            while next < order.len() && order[next].0 == v {
                let p = params[order[next].1 as usize];
                if !out[first..].contains(&p) {
                    out.push(p);
                }
                next += 1;
            }
        }
        param_start.push(out.len() as u32);
        // Every corner of an input triangle lies on its face: the first corner's says which.
        let triangle_face: Vec<u32> = map
            .triangle_of_input
            .iter()
            .map(|&t| params[triangles[t as usize][0] as usize].0)
            .collect();
        let mut votes = vec![0i64; faces.len()];
        for (&f, &r) in triangle_face.iter().zip(&map.reversed) {
            votes[f as usize] += if r { 1 } else { -1 };
        }
        ExactGeometry {
            faces,
            triangle_face,
            param_start,
            params: out,
            face_against: votes.into_iter().map(|v| v > 0).collect(),
        }
    }

    /// Where vertex `v` lies: (face, (u, v)) on each face it is on.
    pub fn params_of(&self, v: u32) -> &[(u32, [f64; 2])] {
        let v = v as usize;
        match (self.param_start.get(v), self.param_start.get(v + 1)) {
            (Some(&a), Some(&b)) => &self.params[a as usize..b as usize],
            _ => &[],
        }
    }

    /// The (u, v) of vertex `v` on `face`: of several (a closed face's own seam), the one nearest `near`.
    fn uv_on(&self, v: u32, face: u32, near: Option<[f64; 2]>) -> Option<[f64; 2]> {
        let mut on = self.params_of(v).iter().filter(|p| p.0 == face).map(|p| p.1);
        let first = on.next()?;
        let Some(n) = near else { return Some(first) };
        let d = |uv: [f64; 2]| (uv[0] - n[0]).abs() + (uv[1] - n[1]).abs();
        Some(on.fold(first, |best, uv| if d(uv) < d(best) { uv } else { best }))
    }

    /// The exact footpoint of `x` (model units) near the mesh footpoint with barycentric weights `bary` in
    /// `triangle`, whose vertices are `corners`: Newton on the triangle's face from the (u, v) interpolated
    /// between its corners' (u, v) on that face (on a seam, each corner's on this face). Where that is not the
    /// foot of a perpendicular (Newton stopped on the face's edge: the foot may lie across a sewn seam), the
    /// other faces the corners lie on are tried too, from their corners' (u, v) there, and the nearest result
    /// inside its face is taken. None when every result ends outside its trimmed face (then the mesh footpoint,
    /// which lies on the surface's boundary, stands).
    ///
    /// Returns the foot and the face it lies on.
    pub fn refine(&self, triangle: u32, corners: [u32; 3], bary: [f64; 3], x: DVec3) -> Option<(LocalGeometry, u32)> {
        let face = *self.triangle_face.get(triangle as usize)?;
        let own = self.refine_on(face, corners, bary, x);
        if let Some((g, true)) = own {
            return Some((g, face));
        }
        let mut best = own.map(|(g, _)| (g, face));
        let mut others: Vec<u32> = corners
            .iter()
            .flat_map(|&v| self.params_of(v).iter().map(|p| p.0))
            .filter(|&f| f != face)
            .collect();
        others.sort_unstable();
        others.dedup();
        for f in others {
            // The weights of the corners on that face, renormalised.
            let on = corners.map(|v| self.params_of(v).iter().any(|p| p.0 == f));
            let w: f64 = (0..3).filter(|&k| on[k]).map(|k| bary[k].max(0.0) + 1e-3).sum();
            let weights = [0, 1, 2].map(|k| if on[k] { (bary[k].max(0.0) + 1e-3) / w } else { 0.0 });
            if let Some((g, _)) = self.refine_on(f, corners, weights, x) {
                if best.is_none_or(|b| g.point.distance(x) < b.0.point.distance(x)) {
                    best = Some((g, f));
                }
            }
        }
        best
    }

    /// Newton on `face` from the (u, v) of the `corners` on it, weighted by `weights` (zero for a corner not on
    /// it): the result, if inside the trimmed face, and whether it is the foot of a perpendicular from `x`.
    fn refine_on(&self, face: u32, corners: [u32; 3], weights: [f64; 3], x: DVec3) -> Option<(LocalGeometry, bool)> {
        // A corner with one (u, v) on the face anchors the others (a closed face's seam has two).
        let single = corners.iter().find_map(|&v| {
            let mut on = self.params_of(v).iter().filter(|p| p.0 == face);
            match (on.next(), on.next()) {
                (Some(p), None) => Some(p.1),
                _ => None,
            }
        });
        let mut uv = [0.0; 2];
        for (k, &v) in corners.iter().enumerate() {
            if weights[k] != 0.0 {
                let c = self.uv_on(v, face, single)?;
                uv = [uv[0] + weights[k] * c[0], uv[1] + weights[k] * c[1]];
            }
        }
        let (_, f) = self.faces.get(face as usize)?;
        let c = f.surface.closest_point(x, uv);
        if !c.point.is_finite() || !f.contains(c.uv) {
            return None;
        }
        let g = f.surface.geometry_at(c.uv[0], c.uv[1], f.reversed)?;
        let r = x - c.point;
        let tangential = (r - g.normal * r.dot(g.normal)).length();
        let perpendicular = tangential <= 1e-6 * r.length() + 1e-12 * (x.length() + c.point.length());
        Some((LocalGeometry { point: c.point, ..g }, perpendicular))
    }

    /// The exact normal and curvature at vertex `v` (model units), on the first face it lies on.
    pub fn at_vertex(&self, v: u32) -> Option<LocalGeometry> {
        let &(f, uv) = self.params_of(v).first()?;
        let (_, face) = &self.faces[f as usize];
        face.surface.geometry_at(uv[0], uv[1], face.reversed)
    }
}

impl Surface {
    /// Prepares the B-spline faces of a CAD model (all of them, or `options.faces`): tessellated for the mesh
    /// stages, sewn along their shared edges ([`sew`]) and oriented with their shells, with footpoints refined
    /// onto the exact faces (this module).
    pub fn from_cad(
        name: String,
        model: conefit_cad::CadModel,
        format: read::CadFormat,
        options: &SurfaceOptions,
    ) -> Result<Surface, SurfaceError> {
        let mut t = tessellate_model(&model, options.faces.as_deref(), options.chord).map_err(|source| {
            SurfaceError::Faces {
                path: name.clone(),
                source,
            }
        })?;
        let sewing = sew::sew(
            &mut t,
            &model.shells.iter().map(|s| s.faces.clone()).collect::<Vec<_>>(),
        );
        let mut s = Self::build(name, &t.positions, &t.triangles, Some((t.parts, sewing)), options)?;
        let mut warnings = model.warnings.clone();
        warnings.append(&mut s.source.warnings);
        warnings.extend(t.warnings);
        // The file's own unit wins over one given for it.
        let named = super::unit::LengthUnit::from_name(model.unit.as_deref());
        if named != super::unit::LengthUnit::Unknown {
            if let Some(given) = options.unit.filter(|&u| u != named) {
                warnings.push(format!(
                    "the file names its length unit {} ({}); the unit given for it, {}, is not used",
                    named.name(),
                    model.unit.as_deref().unwrap_or_default(),
                    given.name()
                ));
            }
            s.source.unit = named;
        }
        s.source.warnings = warnings;
        s.source.cad = Some((format, model));
        Ok(s)
    }

    /// For a CAD model: the footpoint refined onto the exact face (Newton from the mesh footpoint), with the
    /// exact normal turned to the mesh's side (`side`: the triangle's normal; for a foot across a sewn seam, on
    /// another face, the side that face's triangles wind to) and the exact curvatures, in internal units.
    pub(super) fn exact_foot(&self, x: DVec3, triangle: u32, bary: [f64; 3], side: DVec3) -> Option<Footpoint> {
        let ex = self.exact.as_ref()?;
        let nz = &self.normalization;
        let t = self.mesh.triangles[triangle as usize];
        let (f, face) = ex.refine(triangle, t, bary, nz.to_model(x))?;
        let side = if ex.triangle_face.get(triangle as usize) == Some(&face) {
            side
        } else if ex.face_against.get(face as usize) == Some(&true) {
            -f.normal
        } else {
            f.normal
        };
        let point = nz.to_internal(f.point);
        // Curvatures scale inversely to lengths; on the other side they change sign and swap.
        let s = nz.scale;
        let (normal, k1, k2, d1, d2) = if f.normal.dot(side) >= 0.0 {
            (f.normal, f.k1 * s, f.k2 * s, f.d1, f.d2)
        } else {
            (-f.normal, -f.k2 * s, -f.k1 * s, f.d2, f.d1)
        };
        Some(Footpoint {
            point,
            distance: point.distance(x),
            normal,
            k1,
            k2,
            d1,
            d2,
            ..Default::default()
        })
    }
}
