//! The points at which coverage is measured (Sec. 5), on any triangulation: the surface mesh refined by
//! longest-edge bisection until no edge is longer than a spacing ([`SampleMesh`]), then every vertex and every
//! centroid of the refined mesh with its share of the area ([`SamplePoints`]).
//!
//! Weighting the input mesh's own vertices overstates coverage on sliver triangles (a CAD export's 4 m slivers
//! along a hull): a sliver's corners carry area far from where they are, so one covered corner counts a strip
//! of the sliver that the tool never reaches. After the refinement every sample stands for area within a spacing
//! of it, whatever the input's triangle shapes, and the maps drawn on the refined mesh colour only what each
//! sample decided.

use crate::geom::DVec3;
use crate::surface::Surface;
use hashbrown::HashMap;
use serde::Serialize;

/// The spacing of the samples: this many times the edge of an equilateral triangle of the mesh's mean
/// triangle area, so that a mesh of well-shaped triangles is left as it is.
const SPACING_OF_MEAN: f64 = 1.5;
/// At most this spacing (internal units: of the surface's longest bounding-box side), so that coarse meshes
/// are sampled finely enough for coverage to resolve a patch's edges.
const MAX_SPACING: f64 = 0.01;
/// At most about this many refined triangles; the spacing grows until the refinement stays below.
const MAX_TRIANGLES: usize = 6_000_000;

/// The surface mesh refined for sampling: every triangle of the input split by repeated bisection of its
/// longest edge until no edge exceeds `spacing`. An edge is always split at its midpoint and only by its own
/// length, so both triangles sharing it split it alike and the refined mesh is conforming. Positions are
/// internal units; on a CAD surface the new vertices are moved onto the exact faces.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SampleMesh {
    /// The input's vertices first (unchanged), then the new ones.
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
    /// The input triangle each refined triangle lies in.
    pub parent: Vec<u32>,
    /// The area of each refined triangle (flat, before any vertex is moved onto exact geometry; they sum to
    /// the input's area).
    pub areas: Vec<f64>,
    /// The longest edge allowed, internal units.
    pub spacing: f64,
    /// Input triangles that were split.
    pub split: usize,
}

impl SampleMesh {
    /// Refines `surface`'s mesh to the spacing [`SPACING_OF_MEAN`] times the equilateral edge of its mean
    /// triangle area, at most [`MAX_SPACING`] (coarser when the refinement would exceed [`MAX_TRIANGLES`]).
    pub fn of(surface: &Surface) -> SampleMesh {
        let mesh = &surface.mesh;
        let n = mesh.triangles.len().max(1);
        let mean = surface.area() / n as f64;
        let mut spacing = (SPACING_OF_MEAN * (4.0 * mean / 3f64.sqrt()).sqrt()).min(MAX_SPACING);
        if !(spacing > 0.0) {
            spacing = MAX_SPACING;
        }
        while leaves(&mesh.positions, &mesh.triangles, spacing) > MAX_TRIANGLES.max(2 * n) {
            spacing *= std::f64::consts::SQRT_2;
        }
        let mut s = refine(&mesh.positions, &mesh.triangles, &surface.face_areas, spacing);
        let first_new = mesh.positions.len();
        if surface.exact.is_some() && s.positions.len() > first_new {
            let feet = surface.footpoints(&s.positions[first_new..]);
            for (p, f) in s.positions[first_new..].iter_mut().zip(feet) {
                if f.point.is_finite() {
                    *p = f.point;
                }
            }
        }
        s
    }
}

/// Squared length of the longest edge of (a, b, c) and which edge it is (0: a-b, 1: b-c, 2: c-a).
#[inline]
fn longest(p: &[DVec3], t: [u32; 3]) -> (f64, usize) {
    let mut best = (-1.0, 0);
    for k in 0..3 {
        let l = p[t[k] as usize].distance_squared(p[t[(k + 1) % 3] as usize]);
        if l > best.0 {
            best = (l, k);
        }
    }
    best
}

/// How many triangles the refinement to `spacing` makes (without making them): a triangle whose longest edge
/// exceeds the spacing becomes the refinements of its two halves, whose shapes depend only on its own.
fn leaves(positions: &[DVec3], triangles: &[[u32; 3]], spacing: f64) -> usize {
    let h2 = spacing * spacing;
    let mut total = 0usize;
    let mut stack: Vec<[DVec3; 3]> = Vec::new();
    for t in triangles {
        let [a, b, c] = t.map(|v| positions[v as usize]);
        if longest(positions, *t).0 <= h2 {
            total += 1;
            continue;
        }
        stack.push([a, b, c]);
        while let Some(q) = stack.pop() {
            let l = [0, 1, 2].map(|k| q[k].distance_squared(q[(k + 1) % 3]));
            let k = (0..3).fold(0, |b, k| if l[k] > l[b] { k } else { b });
            if l[k] <= h2 {
                total += 1;
                if total > MAX_TRIANGLES * 4 {
                    return total;
                }
                continue;
            }
            let (a, b, c) = (q[k], q[(k + 1) % 3], q[(k + 2) % 3]);
            let m = 0.5 * (a + b);
            stack.push([a, m, c]);
            stack.push([m, b, c]);
        }
    }
    total
}

/// Longest-edge bisection of every triangle to `spacing` (see [`SampleMesh`]); `areas` are the input
/// triangles' areas (a triangle left whole keeps its own).
fn refine(positions: &[DVec3], triangles: &[[u32; 3]], areas: &[f64], spacing: f64) -> SampleMesh {
    let h2 = spacing * spacing;
    let mut out = SampleMesh {
        positions: positions.to_vec(),
        triangles: Vec::with_capacity(triangles.len()),
        parent: Vec::with_capacity(triangles.len()),
        areas: Vec::with_capacity(triangles.len()),
        spacing,
        split: 0,
    };
    let mut midpoints: HashMap<(u32, u32), u32> = HashMap::new();
    let mut stack: Vec<[u32; 3]> = Vec::new();
    for (f, &t) in triangles.iter().enumerate() {
        if longest(positions, t).0 <= h2 {
            out.triangles.push(t);
            out.parent.push(f as u32);
            out.areas.push(areas[f]);
            continue;
        }
        out.split += 1;
        stack.push(t);
        while let Some(q) = stack.pop() {
            let (l, k) = longest(&out.positions, q);
            if l <= h2 {
                let [a, b, c] = q.map(|v| out.positions[v as usize]);
                out.triangles.push(q);
                out.parent.push(f as u32);
                out.areas.push(0.5 * (b - a).cross(c - a).length());
                continue;
            }
            let (a, b, c) = (q[k], q[(k + 1) % 3], q[(k + 2) % 3]);
            let key = (a.min(b), a.max(b));
            let m = *midpoints.entry(key).or_insert_with(|| {
                out.positions
                    .push(0.5 * (out.positions[a as usize] + out.positions[b as usize]));
                (out.positions.len() - 1) as u32
            });
            stack.push([m, b, c]);
            stack.push([a, m, c]);
        }
    }
    out
}

/// Points on the surface at which coverage is measured, with area weights summing to the surface area: every
/// vertex of the [`SampleMesh`] (a sixth of each adjacent triangle's area: a third, halved) and every triangle
/// centroid (half its area). Per triangle this is the quadrature rule that is exact for linear functions, and
/// every sample stands for area within the mesh's spacing of it, so the covered area converges whatever the
/// input triangles' shapes; a well-shaped mesh of 72,000 triangles is not refined and gives about 108,000
/// points.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SamplePoints {
    /// Internal units, like the surface: the sample mesh's vertices, then its triangles' centroids.
    pub points: Vec<DVec3>,
    pub weights: Vec<f64>,
    /// The input triangle each point lies in (a vertex: one of the triangles around it).
    pub triangle: Vec<u32>,
    /// The sum of the weights: the surface area (the machinable area once buried points are excluded).
    pub total: f64,
    /// Per point: excluded from the area (buried inside another solid of the part, [`SamplePoints::exclude`]).
    pub excluded: Vec<bool>,
    /// The area of the excluded points.
    pub excluded_area: f64,
    /// The refined mesh the points are the vertices and centroids of (the maps are drawn on it).
    #[serde(skip)]
    pub mesh: SampleMesh,
}

impl SamplePoints {
    /// The vertices, then the triangle centroids, of the [`SampleMesh`] of `surface` (on CAD geometry: the
    /// centroids' exact footpoints).
    pub fn of(surface: &Surface) -> Self {
        let mesh = SampleMesh::of(surface);
        let nv = mesh.positions.len();
        let mut weights = vec![0.0; nv];
        let mut triangle = vec![0u32; nv];
        for ((t, &a), &f) in mesh.triangles.iter().zip(&mesh.areas).zip(&mesh.parent) {
            for &v in t {
                weights[v as usize] += a / 6.0;
                triangle[v as usize] = f;
            }
        }
        let mut points = mesh.positions.clone();
        let centroids: Vec<DVec3> = mesh
            .triangles
            .iter()
            .map(|t| t.map(|v| mesh.positions[v as usize]).iter().sum::<DVec3>() / 3.0)
            .collect();
        // On exact (CAD) geometry the centroids, which lie off the surface by up to the tessellation's chord, are
        // moved onto it: every sample is then a point of the design surface.
        match &surface.exact {
            Some(_) => points.extend(surface.footpoints(&centroids).iter().map(|f| f.point)),
            None => points.extend(centroids),
        }
        weights.extend(mesh.areas.iter().map(|&a| 0.5 * a));
        triangle.extend_from_slice(&mesh.parent);
        let total = weights.iter().fold(0.0, |a, w| a + w);
        let excluded = vec![false; points.len()];
        SamplePoints {
            points,
            weights,
            triangle,
            total,
            excluded,
            excluded_area: 0.0,
            mesh,
        }
    }

    /// Sample points with the given weights (none excluded, no mesh behind them).
    pub fn new(points: Vec<DVec3>, weights: Vec<f64>) -> Self {
        assert_eq!(points.len(), weights.len(), "one weight per point");
        let total = weights.iter().fold(0.0, |a, w| a + w);
        SamplePoints {
            excluded: vec![false; points.len()],
            excluded_area: 0.0,
            triangle: vec![0; points.len()],
            points,
            weights,
            total,
            mesh: SampleMesh::default(),
        }
    }

    /// Excludes the points flagged in `out` (buried: not part of the finished part's surface): their weight
    /// goes to zero, so they count neither as covered nor in the total, which becomes the machinable area.
    pub fn exclude(&mut self, out: &[bool]) {
        assert_eq!(out.len(), self.points.len(), "one flag per sample point");
        for (k, &b) in out.iter().enumerate() {
            if b && !self.excluded[k] {
                self.excluded[k] = true;
                self.excluded_area += self.weights[k];
                self.weights[k] = 0.0;
            }
        }
        self.total = self.weights.iter().fold(0.0, |a, w| a + w);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bisection_is_conforming_and_keeps_the_area() {
        // Two slivers sharing their long diagonal, 1 x 0.01: the shared edge is split alike from both sides.
        let p = vec![
            DVec3::ZERO,
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 0.01, 0.0),
            DVec3::new(0.0, 0.01, 0.0),
        ];
        let t = vec![[0, 1, 2], [0, 2, 3]];
        let s = refine(&p, &t, &[0.005, 0.005], 0.05);
        assert_eq!(s.split, 2);
        assert_eq!(s.triangles.len(), leaves(&p, &t, 0.05));
        let area: f64 = s.areas.iter().sum();
        assert!((area - 0.01).abs() < 1e-15);
        // Conforming: every interior edge has two triangles, in opposite directions.
        let mut count: HashMap<(u32, u32), i32> = HashMap::new();
        for q in &s.triangles {
            for k in 0..3 {
                let (a, b) = (q[k], q[(k + 1) % 3]);
                *count.entry((a.min(b), a.max(b))).or_default() += if a < b { 1 } else { -1 };
            }
            let [a, b, c] = q.map(|v| s.positions[v as usize]);
            assert!(a.distance(b).max(b.distance(c)).max(c.distance(a)) <= 0.05);
            assert!((b - a).cross(c - a).z > 0.0, "orientation kept");
        }
        let boundary = count.values().filter(|&&c| c != 0).count();
        // The boundary: 1 / 0.05 = 20 pieces on each long side (dyadic: 32), one on each short side.
        assert_eq!(boundary, 2 * 32 + 2);
    }
}
