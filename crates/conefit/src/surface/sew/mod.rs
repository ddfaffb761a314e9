//! Sewing the tessellated faces of a CAD model into one mesh, as CAD sewing joins faces along shared edges.
//!
//! Each face is tessellated alone ([`super::exact::tessellate_model`]), so two faces sample their common edge at
//! different points: welding would join only the corners, and every seam would stay a boundary. Sewing works on
//! the soup before welding:
//!
//! 1. **Snapping**: boundary vertices of different faces within the tolerance of each other are clustered
//!    (closest pairs first; every two members of a cluster within the tolerance of each other and never of one
//!    face, so a face's own edges never collapse) and take the position of the cluster's first vertex.
//! 2. **T-junctions**: a cluster within the tolerance of the inside of another face's boundary edge, and
//!    alongside it (one of its own boundary edges within 30 degrees of parallel, and not beyond the edge's end),
//!    is inserted into it: the triangle on that edge is split (a fan from its opposite corner, or from a point
//!    of the face at its centre in (u, v) when several of its edges receive vertices; never when a new triangle
//!    would turn over). The new vertex takes the exact position of the one inserted, so that welding joins
//!    them, and its (u, v) on the receiving face is the face's Newton closest point from the (u, v)
//!    interpolated along the edge. Passes repeat (at most [`PASSES`]) until nothing is inserted.
//!
//! A face's own periodic seam or collapsed edge (two boundary vertices of one face far apart in (u, v) at one
//! point) is sewn like a seam between faces.
//!
//! Only faces that can share an edge are sewn: of one shell, when the model says which shells its faces are
//! in (the blades of an impeller run into its hub without sharing an edge with it).
//!
//! **The tolerance** is derived from the model, as CAD sewing takes it from the model's own tolerances: every
//! boundary vertex lies on its face, and the other face's boundary edge is a chord of the shared edge, so gaps
//! up to about the tessellation's chord c could be expected. The gaps actually found (the distance of every
//! boundary vertex to the nearest boundary edge it may be sewn to and lies alongside, up to [`GAP_SEARCH`] c)
//! are sorted and followed from the smallest while each is at most twice the one before: the last one, G, is
//! the largest gap between matching boundaries, and the tolerance is max(2 G, [`LOOP_FACTOR`] c). On the
//! impeller G is 0.19 c (no other boundary vertex lies alongside an edge within 16 c); twice the chord would
//! sew the same seams but move vertices by up to 2 c. A join is moreover never longer than [`WIDTH_FRACTION`] of the
//! width (2 area / perimeter) of either face, so that distinct edges of a narrow face never merge.

mod geometry;
mod join;

use super::exact::TessellatedModel;
use crate::geom::DVec3;
use geometry::{boundary_edges, segment_closest, widths, Grid};

use rayon::prelude::*;
use serde::Serialize;

/// The sewing tolerance is at least this many chords of the tessellation: twice the 5% of the chord within
/// which the tessellation follows a face's trimming loops.
pub const LOOP_FACTOR: f64 = 0.1;
/// A join is at most this fraction of either face's width (2 area / perimeter).
pub const WIDTH_FRACTION: f64 = 0.25;
/// Gaps are measured up to this many chords.
pub const GAP_SEARCH: f64 = 16.0;
/// A boundary vertex lies alongside an edge when one of its own boundary edges is within 30 degrees of
/// parallel to it, ...
const PARALLEL: f64 = 0.866;
/// ... and its offset from the edge is not within 45 degrees of the edge's direction.
const BEYOND: f64 = std::f64::consts::FRAC_1_SQRT_2;
/// Insertion passes at most.
pub const PASSES: usize = 4;
/// Two boundary vertices of one face are one point of a closed face (a periodic seam, a pole) when their
/// parameters differ by more than this fraction of the domain.
const DISTANT_UV: f64 = 0.25;

/// What sewing did to a CAD model's faces (lengths in model units), and how the faces were oriented.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SewReport {
    /// Boundary vertices closer than this were joined, and inserted into boundary edges closer than this.
    pub tolerance: f64,
    /// The largest distance that sewing closed (a vertex moved, or a vertex's distance to the edge it was
    /// inserted into).
    pub largest_gap: f64,
    /// Vertices moved onto a vertex of another face.
    pub snapped: usize,
    /// Vertices inserted into an edge of another face.
    pub inserted: usize,
    /// Boundary edges of the faces as tessellated, each alone.
    pub boundary_edges_before: usize,
    /// Pairs of faces that share an edge of the sewn mesh (a face's own periodic seam not counted).
    pub seams: usize,
    /// The faces (model indices) whose triangles were reversed to agree with their shell: with the rest of
    /// their closed component (outwards), or with the larger area of their open one.
    pub reversed_faces: Vec<usize>,
    /// The faces (model indices) whose side stays ambiguous: in a non-orientable component, split between both
    /// sides, or in an open component whose two sides' areas are within 10% of each other.
    pub ambiguous_faces: Vec<usize>,
}

/// A boundary edge of a face: triangle `tri`'s edge from corner k to corner k + 1.
type Edge = (u32, u8);
/// An edge split by a pass: its endpoints (in its triangle's winding) and the vertices inserted, in order.
type Split = ((u32, u32), Vec<u32>);

/// Sews the faces of `m` in place (see the module): moves and inserts boundary vertices so that welding
/// joins the faces along their shared edges.
///
/// `shells` (a shell's faces, as model indices) restricts sewing to faces of one shell; faces in no shell may
/// be sewn to any.
pub fn sew(m: &mut TessellatedModel, shells: &[Vec<usize>]) -> SewReport {
    let chord = m.chord;
    let face_of_tri: Vec<u32> = m.triangles.iter().map(|t| m.parts.params[t[0] as usize].0).collect();
    let mut edges = boundary_edges(&m.triangles, m.positions.len());
    let mut report = SewReport {
        boundary_edges_before: edges.len(),
        ..Default::default()
    };
    if edges.is_empty() {
        return report;
    }
    let limit = widths(m, &face_of_tri, &edges)
        .into_iter()
        .map(|w| WIDTH_FRACTION * w)
        .collect();
    let shell_of = m
        .parts
        .faces
        .iter()
        .map(|(i, _)| {
            let mut of: Vec<u32> = (0..shells.len() as u32)
                .filter(|&s| shells[s as usize].contains(i))
                .collect();
            of.sort_unstable();
            of
        })
        .collect();
    let mut s = Sewer {
        domains: m
            .parts
            .faces
            .iter()
            .map(|(_, f)| {
                let ([u0, u1], [v0, v1]) = f.surface.domain();
                [u1 - u0, v1 - v0]
            })
            .collect(),
        m,
        face_of_tri,
        limit,
        shell_of,
        around: Vec::new(),
        tol: 0.0,
    };
    s.follow(&edges);
    s.tol = s.tolerance(&edges, chord);
    report.tolerance = s.tol;
    if !(s.tol > 0.0) {
        return report;
    }
    for _ in 0..PASSES {
        s.follow(&edges);
        let clusters = s.snap(&edges, &mut report);
        let before: Vec<(u32, u32)> = edges.iter().map(|&e| s.endpoints(e)).collect();
        let first_new = s.m.triangles.len() as u32;
        let split = s.insert(&edges, &clusters, &mut report);
        if split.is_empty() {
            break;
        }
        // The boundary now: the old boundary edges not split, and the pieces of the split ones.
        edges = s.boundary_of(&edges, &before, &split, first_new);
    }
    report
}

/// A vertex inserted into a boundary edge: the edge (index into the pass's edges), where along it, and the
/// cluster whose position it takes.
struct Insertion {
    edge: u32,
    t: f64,
    cluster: u32,
}

/// Clusters of boundary vertices after snapping: members (position indices, the first is the representative).
struct Clusters {
    members: Vec<Vec<u32>>,
    /// For every position, its cluster (u32::MAX: not a boundary vertex).
    of: Vec<u32>,
}

struct Sewer<'a> {
    m: &'a mut TessellatedModel,
    face_of_tri: Vec<u32>,
    /// Per face: the extent of its parameter domain in u and v.
    domains: Vec<[f64; 2]>,
    /// Per face: the longest join it may take part in ([`WIDTH_FRACTION`] of its width).
    limit: Vec<f64>,
    /// Per face: the shells it is in (sorted).
    shell_of: Vec<Vec<u32>>,
    /// Per position: its neighbours before and after it along the boundary (u32::MAX: none).
    around: Vec<[u32; 2]>,
    tol: f64,
}

impl Sewer<'_> {
    fn endpoints(&self, e: Edge) -> (u32, u32) {
        let t = self.m.triangles[e.0 as usize];
        (t[e.1 as usize], t[(e.1 as usize + 1) % 3])
    }

    /// Whether positions i and j may become one point: on different faces that may share an edge (in one
    /// shell, or either in none), or far apart in the parameters of their one face (its periodic seam or a
    /// pole).
    fn joinable(&self, i: u32, j: u32) -> bool {
        let (fi, a) = self.m.parts.params[i as usize];
        let (fj, b) = self.m.parts.params[j as usize];
        if fi != fj {
            let (si, sj) = (&self.shell_of[fi as usize], &self.shell_of[fj as usize]);
            return si.is_empty() || sj.is_empty() || si.iter().any(|s| sj.binary_search(s).is_ok());
        }
        let w = self.domains[fi as usize];
        (0..2).any(|k| (a[k] - b[k]).abs() > DISTANT_UV * w[k])
    }

    /// Records every boundary vertex's neighbours along the boundary.
    fn follow(&mut self, edges: &[Edge]) {
        self.around.clear();
        self.around.resize(self.m.positions.len(), [u32::MAX; 2]);
        for &e in edges {
            let (a, b) = self.endpoints(e);
            self.around[a as usize][1] = b;
            self.around[b as usize][0] = a;
        }
    }

    /// Whether boundary vertex `v` (at `x`) lies alongside the edge from `pa` to `pb` rather than beyond its end
    /// or across it: one of its own boundary edges runs within 30 degrees of parallel to it, and, where its
    /// nearest point on the edge is an end (`t` = 0 or 1), its offset from it is not along the edge (as where
    /// two faces' outer boundaries continue each other at a corner).
    fn alongside(&self, v: u32, x: DVec3, pa: DVec3, pb: DVec3, t: f64) -> bool {
        let e = (pb - pa).normalize_or_zero();
        let p = &self.m.positions;
        let parallel = self.around[v as usize]
            .iter()
            .filter(|&&w| w != u32::MAX)
            .any(|&w| (p[w as usize] - x).normalize_or_zero().dot(e).abs() >= PARALLEL);
        let end = if t <= 0.0 {
            Some(pa)
        } else if t >= 1.0 {
            Some(pb)
        } else {
            None
        };
        let beyond = end.is_some_and(|q| (x - q).normalize_or_zero().dot(e).abs() > BEYOND);
        parallel && !beyond
    }

    /// The longest join between positions i and j: the tolerance, or less on a narrow face.
    fn reach(&self, i: u32, j: u32) -> f64 {
        let f = |v: u32| self.limit[self.m.parts.params[v as usize].0 as usize];
        self.tol.min(f(i)).min(f(j))
    }

    /// The boundary vertices, sorted.
    fn vertices(&self, edges: &[Edge]) -> Vec<u32> {
        let mut v: Vec<u32> = edges
            .iter()
            .flat_map(|&e| {
                let (a, b) = self.endpoints(e);
                [a, b]
            })
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// A grid of the boundary edges, cut into pieces no longer than its cells, each piece's box grown by `r`.
    fn edge_grid(&self, edges: &[Edge], r: f64) -> Grid {
        let p = &self.m.positions;
        let mut lengths: Vec<f64> = edges
            .iter()
            .map(|&e| {
                let (a, b) = self.endpoints(e);
                p[a as usize].distance(p[b as usize])
            })
            .collect();
        lengths.sort_unstable_by(f64::total_cmp);
        let median = lengths.get(lengths.len() / 2).copied().unwrap_or(0.0);
        let h = (2.0 * r).max(median).max(1e-300);
        let boxes = edges.iter().enumerate().flat_map(|(i, &e)| {
            let (a, b) = self.endpoints(e);
            let (a, b) = (p[a as usize], p[b as usize]);
            let pieces = ((a.distance(b) / h).ceil() as usize).clamp(1, 1 << 20);
            (0..pieces).map(move |k| {
                let (s, t) = (k as f64 / pieces as f64, (k + 1) as f64 / pieces as f64);
                let (x, y) = (a.lerp(b, s), a.lerp(b, t));
                (x.min(y) - DVec3::splat(r), x.max(y) + DVec3::splat(r), i as u32)
            })
        });
        Grid::of(h, boxes)
    }

    /// Every boundary vertex's gap: the distance to the nearest boundary edge it could be sewn to, if within
    /// `r`.
    fn gaps(&self, edges: &[Edge], r: f64) -> Vec<f64> {
        let grid = self.edge_grid(edges, r);
        let p = &self.m.positions;
        self.vertices(edges)
            .par_iter()
            .filter_map(|&v| {
                let x = p[v as usize];
                let mut best = f64::INFINITY;
                grid.for_each_near(x, 0.0, |i| {
                    let (a, b) = self.endpoints(edges[i as usize]);
                    if a != v && b != v && self.joinable(v, a) && self.joinable(v, b) {
                        let (pa, pb) = (p[a as usize], p[b as usize]);
                        let (t, d) = segment_closest(x, pa, pb);
                        if d < best && self.alongside(v, x, pa, pb, t) {
                            best = d;
                        }
                    }
                });
                (best <= r).then_some(best)
            })
            .collect()
    }

    /// The sewing tolerance (see the module): max([`CHORD_FACTOR`] c, 2 G), G the largest gap between
    /// matching boundaries.
    fn tolerance(&self, edges: &[Edge], chord: f64) -> f64 {
        if !(chord > 0.0 && chord.is_finite()) {
            return 0.0;
        }
        let mut gaps = self.gaps(edges, GAP_SEARCH * chord);
        gaps.sort_unstable_by(f64::total_cmp);
        // Gaps below a thousandth of the chord are rounding: the walk starts above them.
        let floor = 1e-3 * chord;
        let mut largest = 0.0;
        for &g in gaps.iter().filter(|&&g| g > floor) {
            if largest > 0.0 && g > 2.0 * largest {
                break;
            }
            largest = g;
        }
        (LOOP_FACTOR * chord).max(2.0 * largest)
    }
}
