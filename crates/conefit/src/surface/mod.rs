//! The design surface Φ: a welded, consistently oriented triangle mesh scaled to a longest bounding-box side of
//! 1 (Table 1 assumes it), with a BVH for closest points and smooth normals and curvatures for the local
//! second-order model of the distance function (Sec. 3.3, eq. 8).
//!
//! The tool stands on the side the normals point to: outside, for a closed mesh ([`mesh::clean`] orients
//! closed components outwards); [`SurfaceOptions::flip`] takes the other side. Curvatures are positive where the
//! surface bends towards the tool.

pub mod bvh;
pub mod curvature;
pub(crate) mod edges;
pub mod exact;
pub mod mesh;
pub mod orientation;
pub mod read;
pub mod refine;
pub mod sew;
pub mod sign;
pub mod topology;
pub mod unit;
pub mod winding;

use crate::geom::{orthonormal_basis, sym2_eigen, Aabb, DVec3, Sym3};
use bvh::Bvh;
use curvature::VertexGeometry;
use mesh::{CleanError, CleanReport, Mesh};
use rayon::prelude::*;
use read::{Format, ReadError};
use std::path::{Path, PathBuf};
use topology::Topology;

/// The extension of `path`, lower-cased ("" when it has none): the format hint of readers and writers.
pub(crate) fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// How to turn a mesh into a surface.
#[derive(Clone, Debug)]
pub struct SurfaceOptions {
    /// Put the tool on the other side: reverse every normal.
    pub flip: bool,
    /// Weld tolerance relative to the bounding-box diagonal ([`mesh::WELD_TOLERANCE`] by default).
    pub weld_tolerance: f64,
    /// For a CAD model: the faces to use, by index in the file (default: every B-spline face).
    pub faces: Option<Vec<usize>>,
    /// For a CAD model: the chord error of the tessellation, relative to the longest side of the faces'
    /// control-point bounding box ([`exact::CHORD`] by default).
    pub chord: f64,
    /// For a mesh: triangles with a longer edge are split before curvature and integration ([`refine`]),
    /// relative to the longest side of the bounding box ([`refine::MAX_EDGE`] by default; 0: never).
    pub max_edge: f64,
    /// The amplitude of noise in a mesh that the curvature estimate averages out, relative to the longest side
    /// of the bounding box: the neighbourhood of every jet is sized from it ([`curvature::radius_for_noise`];
    /// by default the default fitting tolerance, [`crate::DEFAULT_TOLERANCE`]).
    pub noise: f64,
    /// The model's length unit when the file names none (a mesh; a CAD file's own unit wins, with a warning when
    /// they differ); None: unknown, which the outputs say.
    pub unit: Option<unit::LengthUnit>,
}

impl Default for SurfaceOptions {
    fn default() -> Self {
        SurfaceOptions {
            flip: false,
            weld_tolerance: mesh::WELD_TOLERANCE,
            faces: None,
            chord: exact::CHORD,
            max_edge: refine::MAX_EDGE,
            noise: crate::DEFAULT_TOLERANCE,
            unit: None,
        }
    }
}

/// Why a surface could not be made.
#[derive(Debug, thiserror::Error)]
pub enum SurfaceError {
    /// The file could not be read, or not parsed as a mesh or a CAD model.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The mesh could not be cleaned ([`mesh::clean`]).
    #[error("{path}: {source}")]
    Clean {
        /// The file (or `"<memory>"` for triangles given in memory).
        path: String,
        /// Why cleaning failed.
        source: CleanError,
    },
    /// The faces of a CAD model could not be made into a surface ([`exact::tessellate_model`]).
    #[error("{path}: {source}")]
    Faces {
        /// The file.
        path: String,
        /// Why the faces could not be used.
        source: exact::FaceError,
    },
    /// All vertices coincide: there is no bounding box to scale to a longest side of 1.
    #[error("{path}: the surface has no extent (all vertices coincide)")]
    NoExtent {
        /// The file (or `"<memory>"`).
        path: String,
    },
    /// Preparing the surface would need more memory than is available.
    #[error("{path}: {source}")]
    Memory {
        /// The file (or `"<memory>"`).
        path: String,
        /// How much was needed for what.
        source: crate::memory::MemoryError,
    },
}

impl SurfaceError {
    /// The file is a CAD model without a B-spline face: nothing to make a surface of (its faces can still be
    /// listed, [`model_info`](crate::export::info::model_info)).
    pub fn is_no_bspline_face(&self) -> bool {
        matches!(
            self,
            SurfaceError::Faces {
                source: exact::FaceError::NoBSplineFace(_),
                ..
            }
        )
    }
}

/// The map between the model's units and the internal normalised frame: model = center + scale * internal.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Normalization {
    /// The model-space centre of the bounding box.
    pub center: DVec3,
    /// The longest side of the model-space bounding box.
    pub scale: f64,
}

impl Normalization {
    /// A point from internal to model units.
    pub fn to_model(&self, p: DVec3) -> DVec3 {
        self.center + self.scale * p
    }
    /// A point from model to internal units.
    pub fn to_internal(&self, p: DVec3) -> DVec3 {
        (p - self.center) / self.scale
    }
    /// A length from internal to model units.
    pub fn length_to_model(&self, l: f64) -> f64 {
        l * self.scale
    }
    /// A length from model to internal units.
    pub fn length_to_internal(&self, l: f64) -> f64 {
        l / self.scale
    }
    /// Curvatures scale inversely to lengths.
    pub fn curvature_to_model(&self, k: f64) -> f64 {
        k / self.scale
    }
}

/// Where a surface came from and what reading and cleaning did.
#[derive(Clone, Debug, Default)]
pub struct Source {
    /// The file read; None for a surface made from triangles in memory.
    pub path: Option<PathBuf>,
    /// The mesh format, or None for a CAD model (see `cad`).
    pub format: Option<Format>,
    /// A CAD model: its format, all its faces (those used are listed in `Surface::exact`).
    pub cad: Option<(read::CadFormat, conefit_cad::CadModel)>,
    /// What welding and cleaning did to the mesh (or to the faces' tessellation).
    pub clean: CleanReport,
    /// A CAD model: how its faces were sewn and oriented.
    pub sewing: Option<sew::SewReport>,
    /// A mesh: how its long triangles were split before the curvature estimate ([`refine`]).
    pub refine: Option<refine::RefineReport>,
    /// What the reader, the tessellation, the refinement and the orientation had to say, for the user.
    pub warnings: Vec<String>,
    /// The normals were reversed to put the tool on the other side ([`SurfaceOptions::flip`]).
    pub flipped: bool,
    /// The model's length unit: the one a CAD file names, else [`SurfaceOptions::unit`], else unknown.
    pub unit: unit::LengthUnit,
}

/// The closest point of the surface to a query point, with the local differential geometry there.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Footpoint {
    /// The closest point on the mesh.
    pub point: DVec3,
    /// The triangle holding it (index into the mesh's triangles).
    pub triangle: u32,
    /// Its barycentric coordinates in that triangle, one per corner in the triangle's order.
    pub bary: [f64; 3],
    /// Distance from the query point to `point` (internal units).
    pub distance: f64,
    /// Smooth unit normal (interpolated from the vertex jets) at the foot of the query point on the smooth
    /// surface (see [`Surface::footpoint`]), on the tool side.
    pub normal: DVec3,
    /// The smaller principal curvature (1 / internal units), positive where the surface bends towards the
    /// normal (the tool side); with `k2`, the curvature of the local model of eq. 8.
    pub k1: f64,
    /// The larger principal curvature, k2 >= k1, with the sign convention of `k1`.
    pub k2: f64,
    /// Unit principal direction of k1, tangent to `normal`.
    pub d1: DVec3,
    /// Unit principal direction of k2, tangent to `normal`; (d1, d2, normal) is right-handed.
    pub d2: DVec3,
    /// The closest point lies on a boundary edge or vertex of the surface.
    pub on_boundary: bool,
    /// The query point lies on the side away from the tool (inside a closed surface), decided by the
    /// pseudo-normal of the mesh feature the closest point lies on, or by the exact normal where the exact
    /// footpoint is a foot of a perpendicular ([`sign`]); not by the smooth `normal`, which points along the
    /// surface at thin edges and creases.
    pub inside: bool,
}

impl Footpoint {
    /// The distance, negative when the query point lies on the side away from the tool ([`Footpoint::inside`]).
    pub fn signed_distance(&self) -> f64 {
        if self.inside {
            -self.distance
        } else {
            self.distance
        }
    }

    /// +1 on the tool side, -1 on the other.
    pub fn side(&self) -> f64 {
        if self.inside {
            -1.0
        } else {
            1.0
        }
    }

    /// The gradient of the signed distance at the query point `x`: the unit vector from the footpoint to `x`
    /// turned to the tool side (the smooth normal where `x` lies on the surface).
    pub fn gradient(&self, x: DVec3) -> DVec3 {
        match (x - self.point).try_normalize() {
            Some(g) => self.side() * g,
            None => self.normal,
        }
    }
}

/// Splits the triangles of a mesh surface (internal units) with an edge longer than `max_edge` and than
/// [`refine::RESOLUTION_MULTIPLE`] times the mesh's own resolution ([`refine`]),
/// so that curvature and integration see well-shaped neighbourhoods; `scale` turns lengths to model units. Also
/// a warning when the cap on triangles made the edges allowed longer.
fn refine_long_triangles(mesh: &mut Mesh, max_edge: f64, scale: f64) -> (Option<refine::RefineReport>, Vec<String>) {
    if !(max_edge > 0.0) {
        return (None, Vec::new());
    }
    let longest = refine::longest_edge(&mesh.positions, &mesh.triangles);
    let max_edge = max_edge.max(refine::RESOLUTION_MULTIPLE * refine::resolution(&mesh.positions, &mesh.triangles));
    if longest <= max_edge {
        return (None, Vec::new());
    }
    let n = mesh.triangles.len();
    let limit = refine::MAX_TRIANGLES.max(2 * n);
    let spacing = refine::spacing_within(&mesh.positions, &mesh.triangles, max_edge, limit);
    let mut warnings = Vec::new();
    if spacing > max_edge {
        warnings.push(format!(
            "long triangles refined only to edges of {:.4e} (not {:.4e}): {} triangles at most",
            spacing * scale,
            max_edge * scale,
            limit
        ));
    }
    let b = refine::split(&mesh.positions, &mesh.triangles, spacing);
    let report = refine::RefineReport {
        split: b.split,
        triangles_before: n,
        triangles_after: b.triangles.len(),
        max_edge: spacing * scale,
        longest_input_edge: longest * scale,
    };
    mesh.positions = b.positions;
    mesh.triangles = b.triangles;
    (Some(report), warnings)
}

/// Which boundary vertices have a triangle not around them within `gap` (an unstitched seam runs there), in
/// parallel.
fn seams(mesh: &Mesh, topology: &Topology, bvh: &Bvh, gap: f64) -> Vec<bool> {
    (0..mesh.positions.len() as u32)
        .into_par_iter()
        .map(|v| {
            topology.vertex_on_boundary[v as usize] && {
                let fan = topology.faces_of(v);
                bvh.closest_where(mesh.positions[v as usize], fan.first().copied(), |t| !fan.contains(&t))
                    .is_some_and(|c| c.distance <= gap)
            }
        })
        .collect()
}

/// A design surface ready for queries, in the internal normalised frame (see [`Normalization`]).
pub struct Surface {
    /// The cleaned mesh in internal coordinates.
    pub mesh: Mesh,
    /// Neighbours, boundaries and components of `mesh`.
    pub topology: Topology,
    /// The map between model and internal units.
    pub normalization: Normalization,
    /// Per triangle: its unit normal, on the tool side (zero for a face too small to have one).
    pub face_normals: Vec<DVec3>,
    /// Per triangle: its area, internal units.
    pub face_areas: Vec<f64>,
    /// Smooth per-vertex normals and curvature tensors.
    pub vertices: VertexGeometry,
    /// Where the surface came from and what reading and cleaning did.
    pub source: Source,
    /// For a CAD model: the exact B-spline faces behind the mesh, onto which footpoints are refined.
    pub exact: Option<exact::ExactGeometry>,
    /// The angle-weighted vertex normals that decide the side of a point ([`sign`]).
    pub pseudo_normals: sign::PseudoNormals,
    /// How far apart (internal units) the boundaries of two separate pieces of the mesh may lie and still be
    /// one seam of the surface (CAD faces tessellated apart: twice the chord; meshes: twice the weld
    /// tolerance): at a footpoint on a boundary, pieces that come this close decide the side too.
    pub seam_gap: f64,
    /// Per vertex: on the boundary, with a triangle not around it within [`Surface::seam_gap`] (the boundary
    /// runs along another piece: an unstitched seam).
    pub seam_vertices: Vec<bool>,
    bvh: Bvh,
}

/// A summary (the mesh alone can be millions of entries): where it came from, its size and frame.
impl std::fmt::Debug for Surface {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Surface")
            .field("path", &self.source.path)
            .field("format", &self.source.format)
            .field(
                "cad",
                &self
                    .source
                    .cad
                    .as_ref()
                    .map(|(format, model)| (format, model.faces.len())),
            )
            .field("vertices", &self.mesh.positions.len())
            .field("triangles", &self.mesh.triangles.len())
            .field("components", &self.topology.components)
            .field("normalization", &self.normalization)
            .field("exact_faces", &self.exact.as_ref().map(|e| e.faces.len()))
            .field("flipped", &self.source.flipped)
            .finish_non_exhaustive()
    }
}

impl Surface {
    /// Reads, cleans and prepares a mesh file.
    pub fn open(path: &Path, options: &SurfaceOptions) -> Result<Surface, SurfaceError> {
        let bytes = read::read_file(path)?;
        if let Some(format) = read::cad_format(&bytes, path) {
            let model = read::read_cad_bytes(&bytes, path, format)?;
            let mut s = Self::from_cad(path.display().to_string(), model, format, options)?;
            s.source.path = Some(path.to_path_buf());
            return Ok(s);
        }
        let (raw, format) = read::read_mesh_bytes(&bytes, path)?;
        let mut s = Self::build(
            path.display().to_string(),
            &raw.positions,
            &raw.triangles,
            None,
            options,
        )?;
        s.source.path = Some(path.to_path_buf());
        s.source.format = Some(format);
        // What the reader said first, then what preparing the mesh said (e.g. a refinement that hit its cap).
        let prepared = std::mem::take(&mut s.source.warnings);
        s.source.warnings = raw.warnings;
        s.source.warnings.extend(prepared);
        Ok(s)
    }

    /// Prepares a surface from triangles in model units (welded and oriented like a file's).
    pub fn from_triangles(
        positions: &[DVec3],
        triangles: &[[u32; 3]],
        options: &SurfaceOptions,
    ) -> Result<Surface, SurfaceError> {
        Self::build("<memory>".into(), positions, triangles, None, options)
    }

    /// `exact`: for a CAD model, the parameters of every input position and the faces they lie on, and what
    /// sewing did.
    fn build(
        name: String,
        positions: &[DVec3],
        triangles: &[[u32; 3]],
        exact: Option<(exact::ExactParts, sew::SewReport)>,
        options: &SurfaceOptions,
    ) -> Result<Surface, SurfaceError> {
        // Refused up front when its size alone needs more memory than there is (rather than aborting midway).
        let needed = (triangles.len() as u64).saturating_mul(crate::memory::BYTES_PER_TRIANGLE);
        crate::memory::check(needed, || {
            format!("preparing the {} triangles of the surface", triangles.len())
        })
        .map_err(|source| SurfaceError::Memory {
            path: name.clone(),
            source,
        })?;
        let (mut mesh, clean, map) =
            mesh::clean_with_map(positions, triangles, options.weld_tolerance).map_err(|source| {
                SurfaceError::Clean {
                    path: name.clone(),
                    source,
                }
            })?;
        let (mut exact, mut sewing) = match exact {
            Some((parts, sewing)) => (
                Some(exact::ExactGeometry::new(parts, triangles, mesh.positions.len(), &map)),
                Some(sewing),
            ),
            None => (None, None),
        };
        let bbox = Aabb::of(&mesh.positions).ok_or_else(|| SurfaceError::NoExtent { path: name.clone() })?;
        let scale = bbox.longest_side();
        if !(scale > 0.0 && scale.is_finite()) {
            return Err(SurfaceError::NoExtent { path: name });
        }
        let normalization = Normalization {
            center: bbox.center(),
            scale,
        };
        for p in &mut mesh.positions {
            *p = normalization.to_internal(*p);
        }
        // Refined before any flip, so that the refined mesh does not depend on the side asked for.
        let (refined, mut warnings) = match exact {
            None => refine_long_triangles(&mut mesh, options.max_edge, scale),
            Some(_) => (None, Vec::new()),
        };
        if options.flip {
            for t in &mut mesh.triangles {
                t.swap(1, 2);
            }
            exact
                .iter_mut()
                .for_each(|ex| ex.face_against.iter_mut().for_each(|a| *a = !*a));
        }
        let topology = Topology::build(&mesh);
        let (face_normals, face_areas): (Vec<DVec3>, Vec<f64>) = mesh
            .triangles
            .par_iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
                let n = (b - a).cross(c - a);
                let len = n.length();
                (if len > 0.0 { n / len } else { DVec3::ZERO }, 0.5 * len)
            })
            .unzip();
        let vertices = match &exact {
            Some(ex) => VertexGeometry::from_exact(&mesh, &topology, &face_normals, ex, normalization.scale),
            None => VertexGeometry::estimate(
                &mesh,
                &topology,
                &face_normals,
                curvature::radius_for_noise(options.noise),
            ),
        };
        let bvh = Bvh::build(&mesh.positions, &mesh.triangles);
        let pseudo_normals = sign::PseudoNormals::build(&mesh, &face_normals);
        let weld = options.weld_tolerance * bbox.size().length() / scale;
        let seam_gap = 2.0 * if exact.is_some() { options.chord.max(weld) } else { weld };
        let seam_vertices = seams(&mesh, &topology, &bvh, seam_gap);
        if let (Some(r), Some(ex)) = (&mut sewing, &exact) {
            warnings.extend(orientation::assess(r, ex, &topology, &map, &face_areas, scale * scale));
        }
        Ok(Surface {
            pseudo_normals,
            seam_gap,
            seam_vertices,
            mesh,
            topology,
            normalization,
            face_normals,
            face_areas,
            vertices,
            source: Source {
                clean,
                sewing,
                refine: refined,
                warnings,
                flipped: options.flip,
                unit: options.unit.unwrap_or_default(),
                ..Default::default()
            },
            exact,
            bvh,
        })
    }

    /// Total area, internal units.
    pub fn area(&self) -> f64 {
        self.face_areas.iter().sum()
    }

    /// The closest point on the mesh; `hint`, a triangle near the answer (the previous query's, for points in
    /// path order), only makes the search faster. `None` only for a non-finite query point.
    #[inline]
    pub fn closest_point(&self, x: DVec3, hint: Option<u32>) -> Option<bvh::Closest> {
        self.bvh.closest(x, hint)
    }

    /// The footpoint of `x` with normal and curvature there (Sec. 3.3: the data of eq. 8 and eq. 11). A
    /// non-finite `x` gives the default footpoint, with an infinite distance.
    pub fn footpoint(&self, x: DVec3) -> Footpoint {
        self.footpoint_hinted(x, None, true)
    }

    /// Like [`Surface::footpoint`], starting from a nearby triangle (the previous query's, for points in path
    /// order): the distance to it bounds the search from the start.
    pub fn footpoint_near(&self, x: DVec3, hint: u32) -> Footpoint {
        self.footpoint_hinted(x, Some(hint), true)
    }

    /// `exact`: refine onto the exact faces of a CAD model ([`Surface::footpoint_at`]).
    fn footpoint_hinted(&self, x: DVec3, hint: Option<u32>, exact: bool) -> Footpoint {
        match self.bvh.closest(x, hint) {
            Some(c) => self.footpoint_at(x, c, exact),
            None => Footpoint {
                distance: f64::INFINITY,
                ..Default::default()
            },
        }
    }

    /// Footpoints of many points, in parallel; consecutive points warm-start each other, so keep batches in
    /// path order (or spatially sorted).
    pub fn footpoints(&self, xs: &[DVec3]) -> Vec<Footpoint> {
        self.footpoints_with(xs, true)
    }

    /// [`Surface::footpoints`] on the mesh alone: for a CAD model, the closest points of its tessellation with
    /// the smooth normals and curvatures, not refined onto the exact faces (for a mesh input the same as
    /// [`Surface::footpoints`]). The feet lie within the tessellation's chord of the exact ones; for inner
    /// loops whose results are measured again with [`Surface::footpoints`] (the Gauss-Newton steps of
    /// [`crate::pipeline::optimize`]).
    pub fn footpoints_on_mesh(&self, xs: &[DVec3]) -> Vec<Footpoint> {
        self.footpoints_with(xs, false)
    }

    fn footpoints_with(&self, xs: &[DVec3], exact: bool) -> Vec<Footpoint> {
        let mut out = vec![Footpoint::default(); xs.len()];
        out.par_chunks_mut(256).zip(xs.par_chunks(256)).for_each(|(o, x)| {
            let mut hint = None;
            for (o, &x) in o.iter_mut().zip(x) {
                *o = self.footpoint_hinted(x, hint, exact);
                hint = Some(o.triangle);
            }
        });
        out
    }

    /// A local footpoint: starting from triangle `start`, walks to neighbouring triangles (across edges, and
    /// around the nearest corner) while they are closer, and returns that local minimum of the distance. For
    /// points that move a little from query to query (an integration path) it follows the global footpoint at
    /// a fraction of the cost of [`Surface::footpoint`], but it is not guaranteed global: where another part of
    /// the surface comes closer (across a thin wall) it stays on the part it started on. Results that matter
    /// are re-measured with [`Surface::footpoint`].
    pub fn footpoint_local(&self, x: DVec3, start: u32) -> Footpoint {
        self.footpoint_local_with(x, start, true)
    }

    /// [`Surface::footpoint_local`] of each of `xs` from the triangle beside it in `starts` (as many), in
    /// parallel, on the mesh alone as [`Surface::footpoints_on_mesh`] is.
    pub fn footpoints_local_on_mesh(&self, xs: &[DVec3], starts: &[u32]) -> Vec<Footpoint> {
        assert_eq!(xs.len(), starts.len(), "a start triangle for every point");
        let mut out = vec![Footpoint::default(); xs.len()];
        out.par_chunks_mut(256)
            .zip(xs.par_chunks(256).zip(starts.par_chunks(256)))
            .for_each(|(o, (x, t))| {
                for ((o, &x), &t) in o.iter_mut().zip(x).zip(t) {
                    *o = self.footpoint_local_with(x, t, false);
                }
            });
        out
    }

    fn footpoint_local_with(&self, x: DVec3, start: u32, exact: bool) -> Footpoint {
        let tris = &self.mesh.triangles;
        if start as usize >= tris.len() || !x.is_finite() {
            return self.footpoint_hinted(x, None, exact);
        }
        let test = |f: u32| {
            let [a, b, c] = tris[f as usize].map(|v| self.mesh.positions[v as usize]);
            let (p, w) = crate::geom::closest_point_on_triangle(x, a, b, c);
            (p.distance_squared(x), p, w)
        };
        let (mut best, mut point, mut bary) = test(start);
        let mut tri = start;
        let mut steps = 0;
        loop {
            let here = tris[tri as usize];
            // Nearest a corner: the triangles around it too (they need not share an edge with this one).
            let corner = (0..3).max_by(|&i, &j| bary[i].total_cmp(&bary[j])).unwrap_or(0);
            let ring: &[u32] = if bary[corner] > 1.0 - 1e-9 {
                self.topology.faces_of(here[corner])
            } else {
                &[]
            };
            let mut next = None;
            for &f in self.topology.neighbors[tri as usize].iter().chain(ring) {
                if f >= topology::NON_MANIFOLD || f == tri {
                    continue;
                }
                let (d2, p, w) = test(f);
                if d2 < best {
                    (best, point, bary) = (d2, p, w);
                    next = Some(f);
                }
            }
            steps += 1;
            match next {
                Some(f) if steps < tris.len() => tri = f,
                _ => break,
            }
        }
        self.footpoint_at(
            x,
            bvh::Closest {
                point,
                triangle: tri,
                bary,
                distance: best.sqrt(),
            },
            exact,
        )
    }

    /// The smooth normal and curvature tensor at barycentric weights `w` of `triangle`; weights slightly
    /// outside [0, 1] extrapolate linearly.
    #[inline]
    fn smooth_at(&self, triangle: u32, w: [f64; 3]) -> (DVec3, Sym3) {
        let t = self.mesh.triangles[triangle as usize];
        let p = &self.vertices.packed;
        let (a, b, c) = (&p[t[0] as usize], &p[t[1] as usize], &p[t[2] as usize]);
        let mut m = [0.0f64; 9];
        for k in 0..9 {
            m[k] = w[0] * a[k] + w[1] * b[k] + w[2] * c[k];
        }
        let normal = DVec3::new(m[0], m[1], m[2])
            .try_normalize()
            .unwrap_or(self.face_normals[triangle as usize]);
        (normal, Sym3([m[3], m[4], m[5], m[6], m[7], m[8]]))
    }

    /// The footpoint record of `x` from its closest point on the mesh. The mesh is flat between vertices, so
    /// for a point at tool distance its closest point lies off the smooth surface's foot by about the distance
    /// times the facet's tilt; the normal and curvatures are therefore taken at the foot on the smooth surface,
    /// found from the mesh footpoint by one step on its osculating quadric: with the tangential offset r_t of
    /// x, its height z and the tangential curvature tensor K there, the foot moves by (I - z K)^-1 r_t.
    /// With `exact`, on a CAD model, the foot is refined onto the exact face ([`exact`]).
    fn footpoint_at(&self, x: DVec3, c: bvh::Closest, exact: bool) -> Footpoint {
        let bvh::Closest {
            point,
            triangle,
            bary,
            distance,
        } = c;
        let (mut normal, mut tensor) = self.smooth_at(triangle, bary);
        let (mut t1, mut t2) = orthonormal_basis(normal);
        let r = x - point;
        let z = r.dot(normal);
        let (k11, k12, k22) = (tensor.form(t1, t1), tensor.form(t1, t2), tensor.form(t2, t2));
        let (m11, m12, m22) = (1.0 - z * k11, -z * k12, 1.0 - z * k22);
        let det = m11 * m22 - m12 * m12;
        // Only where the quadric step is well defined (far from the centres of curvature).
        if det > 0.0625 && m11 > 0.0 {
            let (r1, r2) = (r.dot(t1), r.dot(t2));
            let offset = ((m22 * r1 - m12 * r2) * t1 + (m11 * r2 - m12 * r1) * t2) / det;
            // Barycentric weights of the moved foot in this triangle's plane.
            let [a, b, cc] = self.mesh.triangles[triangle as usize].map(|i| self.mesh.positions[i as usize]);
            let (e1, e2, f) = (b - a, cc - a, point + offset - a);
            let (g11, g12, g22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
            let gdet = g11 * g22 - g12 * g12;
            if gdet > 0.0 && offset.is_finite() {
                let (f1, f2) = (f.dot(e1), f.dot(e2));
                let (wb, wc) = ((g22 * f1 - g12 * f2) / gdet, (g11 * f2 - g12 * f1) / gdet);
                (normal, tensor) = self.smooth_at(triangle, [1.0 - wb - wc, wb, wc]);
                (t1, t2) = orthonormal_basis(normal);
            }
        }
        let (k1, k2, (cs, sn)) = sym2_eigen(tensor.form(t1, t1), tensor.form(t1, t2), tensor.form(t2, t2));
        let d1 = cs * t1 + sn * t2;
        let on_boundary = self.on_boundary(triangle, bary);
        let inside = self.inside(x, point, triangle, bary, distance, on_boundary);
        let flat = self.face_normals[triangle as usize];
        let side = if flat == DVec3::ZERO { normal } else { flat };
        if let Some(foot) = exact.then(|| self.exact_foot(x, triangle, bary, side)).flatten() {
            // The exact normal decides where the exact foot is a foot of a perpendicular (x within 60 degrees of
            // the normal line); where Newton stopped on the face's edge, the mesh's feature does.
            let r = x - foot.point;
            let along = r.dot(foot.normal);
            let inside = if along.abs() >= 0.5 * r.length() {
                along < 0.0
            } else {
                inside
            };
            return Footpoint {
                triangle,
                bary,
                on_boundary,
                inside,
                ..foot
            };
        }
        Footpoint {
            point,
            triangle,
            bary,
            distance,
            normal,
            k1,
            k2,
            d1,
            d2: normal.cross(d1),
            on_boundary,
            inside,
        }
    }

    /// Whether `x` lies on the far side of the surface, seen from its closest point `point` on the mesh (in
    /// `triangle` at `bary`, at `distance`): by the pseudo-normal there ([`sign`]).
    ///
    /// Where the closest point is on a boundary of the mesh, another piece of the surface may come as close
    /// (within [`Surface::seam_gap`]) without sharing the edge: the other side of an unstitched seam (CAD faces
    /// tessellated apart, an export with unwelded seams). A closest point that close to a corner of its
    /// triangle is taken at the corner (a seam welded at some vertices: their fans hold both sides). When a
    /// triangle that comes as close (other than those around the point's own edge or corner) turns by more than
    /// 10 degrees from the point's own normal, the point is at such a seam, and of all of them the feature that
    /// `x` lies most squarely in front of or behind decides (at a convex edge between two faces, the one whose
    /// normal x is nearer to; this is what the pseudo-normal of the stitched edge would say). Otherwise the
    /// point is on the edge of an open sheet (or on a seam so smooth that the side is plain): a point beside the
    /// edge, whatever side of the sheet's plane, is not behind the surface, and only a point within 60 degrees
    /// of the far normal is inside (what lies beyond a sheet's edge is for the collision check to judge).
    fn inside(&self, x: DVec3, point: DVec3, triangle: u32, bary: [f64; 3], distance: f64, on_boundary: bool) -> bool {
        let pn = |t: u32, w: [f64; 3]| {
            self.pseudo_normals
                .at(&self.mesh, &self.topology, &self.face_normals, t, w)
                .normalize_or_zero()
        };
        let r = x - point;
        if !on_boundary {
            return r.dot(pn(triangle, bary)) < 0.0;
        }
        // Within the seam gap of a corner, the corner decides (on a seam welded at some vertices and not
        // between them, the fan of such a vertex holds both sides).
        let near = self.seam_gap + 1e-3 * distance;
        let t = self.mesh.triangles[triangle as usize];
        let bary = (0..3)
            .filter(|&k| self.mesh.positions[t[k] as usize].distance(point) <= near)
            .min_by(|&i, &j| {
                let d = |k: usize| self.mesh.positions[t[k] as usize].distance(point);
                d(i).total_cmp(&d(j))
            })
            .map_or(bary, |k| {
                let mut w = [0.0; 3];
                w[k] = 1.0;
                w
            });
        let own = pn(triangle, bary);
        // An open boundary, away from any other piece: no need to look for one.
        if !t.iter().any(|&v| self.seam_vertices[v as usize]) {
            return r.dot(own) < -0.5 * distance;
        }
        // The triangles around the own feature: its corner's fan, or the triangle itself on an edge.
        let corners = sign::feature(&self.mesh, triangle, bary);
        let star: &[u32] = match corners[..] {
            [v] => self.topology.faces_of(v),
            _ => std::slice::from_ref(&triangle),
        };
        let rn = r.normalize_or_zero();
        let (mut best, mut seam) = (rn.dot(own), false);
        let parallel = 10f64.to_radians().cos();
        self.bvh.for_each_within(x, distance + near, |c| {
            if !star.contains(&c.triangle) {
                seam |= self.face_normals[c.triangle as usize].dot(own) < parallel;
                let along = rn.dot(pn(c.triangle, c.bary));
                if along.abs() > best.abs() {
                    best = along;
                }
            }
        });
        if seam {
            best < 0.0
        } else {
            rn.dot(own) < -0.5
        }
    }

    /// Whether the point with barycentric coordinates `bary` in `triangle` lies on the surface boundary.
    fn on_boundary(&self, triangle: u32, bary: [f64; 3]) -> bool {
        const EPS: f64 = 1e-9;
        let t = self.mesh.triangles[triangle as usize];
        (0..3).any(|k| {
            (bary[(k + 2) % 3] <= EPS && self.topology.is_boundary_edge(triangle, k))
                || (bary[k] >= 1.0 - EPS && self.topology.vertex_on_boundary[t[k] as usize])
        })
    }
}
