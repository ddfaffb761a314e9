//! Meshes of a fit for viewing, always in the model's units: the envelope of each patch (the characteristic
//! curves of the cone along its motion), the ruled surface of the tool axis (eq. 18), the tool itself at one
//! time, and the coloured PLY files of `conefit fit` (DIR/patch-K-envelope.ply, DIR/surface-error.ply,
//! DIR/surface-patches.ply).
//!
//! The envelope (docs/algorithms.md, "Exact envelopes", in the world frame): at time t the axis point
//! a(s) = p + s (q - p) moves with velocity v(s) = p'(t) + s (q'(t) - p'(t)). With u the unit axis, v_u = v . u,
//! v_perp = v - v_u u, e1 = v_perp / |v_perp| and e2 = u x e1, the cone's unit normals are
//! N(th) = cos(a) (cos th e1 + sin th e2) - sin(a) u (the cone widens towards q), and the sphere S(a(s), d(s))
//! touches the envelope where N . v = 0: cos th = tan(a) v_u / |v_perp| =: r. Its two solutions
//! th = +-acos(r) are the two sheets of the swept volume; the contact point is a(s) + d(s) N. Where |r| >= 1
//! (the point moves too steeply along the axis) there is no characteristic, and the grid has a hole there.

use super::maps::{error_colour, SurfaceMaps};
use crate::export::write::{write_atomic, write_ply_binary_with, PlyScalar, WriteError};
use crate::geom::{orthonormal_basis, DVec3};
use crate::pipeline::motion::AxisMotion;
use crate::surface::{Normalization, Surface};
use crate::tool::Cone;
use crate::Fit;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Samples of an envelope in t (along the motion) and s (along the axis) for the files of a fit.
pub const ENVELOPE_SAMPLES: (usize, usize) = (160, 41);
/// Samples of the axis ruled surface in t and s (it is linear in s, so two suffice).
pub const AXIS_SAMPLES: (usize, usize) = (100, 2);
/// Segments around the tool.
pub const TOOL_SEGMENTS: usize = 48;

/// |r| = |cos th| above this counts as no characteristic: there the two sheets meet and the contact point
/// moves infinitely fast with the motion.
const MAX_RATIO: f64 = 1.0 - 1e-9;

/// The envelope of one motion as a mesh, with the distance of each vertex to the input surface.
#[derive(Clone, Debug, Default)]
pub struct EnvelopeMesh {
    /// Model units.
    pub positions: Vec<DVec3>,
    /// Wound so that the normals point to the tool (away from the material), like the input surface's.
    pub triangles: Vec<[u32; 3]>,
    /// The signed distance of each vertex to the input surface, internal units: positive on the tool side
    /// (material left), negative inside the material (the tool cuts in).
    pub distance: Vec<f64>,
    /// Grid samples without a characteristic (their triangles are left out).
    pub missing: usize,
}

/// One grid sample: the axis point, its distance d(s) and the two candidate contact normals (sheet +1, -1).
#[derive(Clone, Copy)]
struct Sample {
    axis: DVec3,
    d: f64,
    normals: [DVec3; 2],
}

/// The velocities (p'(t), q'(t)) by central differences (the curves continue as their end polynomials outside
/// the range, so this also holds at its ends).
fn velocities(motion: &AxisMotion, t: f64, h: f64) -> (DVec3, DVec3) {
    let (p0, q0) = motion.axis(t - h);
    let (p1, q1) = motion.axis(t + h);
    ((p1 - p0) / (2.0 * h), (q1 - q0) / (2.0 * h))
}

/// The characteristic sample at (t, s), or None where the characteristic does not exist.
fn characteristic(
    (p, q): (DVec3, DVec3),
    (vp, vq): (DVec3, DVec3),
    s: f64,
    cone: &Cone,
    (sin_a, cos_a): (f64, f64),
) -> Option<Sample> {
    let axis = q - p;
    let u = axis.try_normalize()?;
    let v = vp + s * (vq - vp);
    let v_u = v.dot(u);
    let v_perp = v - v_u * u;
    let lateral = v_perp.length();
    // A point that does not move sideways at all (relative to the speeds of the ends) has no characteristic.
    if !(lateral > 1e-12 * (vp.length() + vq.length())) {
        return None;
    }
    let r = sin_a / cos_a * v_u / lateral;
    if !(r.abs() < MAX_RATIO) {
        return None;
    }
    let e1 = v_perp / lateral;
    let e2 = u.cross(e1);
    let side = (1.0 - r * r).sqrt();
    let normal = |sign: f64| cos_a * (r * e1 + sign * side * e2) - sin_a * u;
    let sample = Sample {
        axis: p + s * axis,
        d: cone.distance_at_fraction(s),
        normals: [normal(1.0), normal(-1.0)],
    };
    (sample.axis.is_finite() && sample.normals.iter().all(|n| n.is_finite())).then_some(sample)
}

/// `count` uniform values over [a, b], both ends included.
fn uniform(a: f64, b: f64, count: usize) -> Vec<f64> {
    (0..count)
        .map(|i| a + (b - a) * i as f64 / (count - 1) as f64)
        .collect()
}

/// The envelope of `motion` swept by `cone` (internal units) on the side of `surface`, sampled at
/// `samples` = (m, n) times and axis fractions (each at least 2): see [`envelope_mesh`].
pub fn envelope(surface: &Surface, motion: &AxisMotion, cone: &Cone, samples: (usize, usize)) -> EnvelopeMesh {
    let (m, n) = (samples.0.max(2), samples.1.max(2));
    let (t0, t1) = motion.range();
    if !(t1 > t0) || !(cone.slope.abs() < 1.0) {
        return EnvelopeMesh::default();
    }
    let (sin_a, cos_a) = (cone.slope, (1.0 - cone.slope * cone.slope).sqrt());
    let h = 1e-6 * (t1 - t0);
    let ts = uniform(t0, t1, m);
    let ss = uniform(0.0, 1.0, n);
    let grid: Vec<Option<Sample>> = ts
        .par_iter()
        .flat_map_iter(|&t| {
            let axis = motion.axis(t);
            let vel = velocities(motion, t, h);
            ss.iter()
                .map(move |&s| characteristic(axis, vel, s, cone, (sin_a, cos_a)))
        })
        .collect();
    let missing = grid.iter().filter(|g| g.is_none()).count();
    // The valid samples in path order (along each ruling, alternating direction) so that the footpoint
    // queries warm-start each other.
    let order: Vec<usize> = (0..m)
        .flat_map(|i| (0..n).map(move |j| i * n + if i % 2 == 0 { j } else { n - 1 - j }))
        .filter(|&k| grid[k].is_some())
        .collect();
    if order.is_empty() {
        return EnvelopeMesh {
            missing,
            ..Default::default()
        };
    }
    let contact = |k: usize, sheet: usize| {
        let g = grid[k].as_ref().expect("only valid samples are in the order");
        g.axis + g.d * g.normals[sheet]
    };
    let feet: [Vec<crate::Footpoint>; 2] = [0, 1].map(|sheet| {
        let xs: Vec<DVec3> = order.iter().map(|&k| contact(k, sheet)).collect();
        surface.footpoints(&xs)
    });
    // Per ruling, the sheet on the side of the surface: the one whose contact points lie nearer it, summed
    // along the ruling (one choice per ruling keeps it whole; the choice may change from ruling to ruling, as
    // it does in this frame where the motion turns back).
    let mut score = vec![0.0f64; m];
    for (i, &k) in order.iter().enumerate() {
        score[k / n] += feet[1][i].distance - feet[0][i].distance;
    }
    let sheet_of = |k: usize| if score[k / n] >= 0.0 { 0 } else { 1 };
    let mut index = vec![u32::MAX; m * n];
    let mut internal = Vec::with_capacity(order.len());
    let mut distance = Vec::with_capacity(order.len());
    for (i, &k) in order.iter().enumerate() {
        let sheet = sheet_of(k);
        let x = contact(k, sheet);
        index[k] = internal.len() as u32;
        internal.push(x);
        distance.push(feet[sheet][i].signed_distance());
    }
    // Two triangles per grid cell, each kept where all three of its samples have a characteristic.
    let mut triangles = Vec::with_capacity(2 * (m - 1) * (n - 1));
    for i in 0..m - 1 {
        for j in 0..n - 1 {
            let (a, b, c, d) = (i * n + j, (i + 1) * n + j, (i + 1) * n + j + 1, i * n + j + 1);
            for tri in [[a, b, c], [a, c, d]] {
                if tri.iter().all(|&k| index[k] != u32::MAX) {
                    triangles.push(tri.map(|k| index[k]));
                }
            }
        }
    }
    // Wind each triangle so that its normal points from the contact points towards the axis (to the tool);
    // where the motion turns back the grid's orientation turns with it.
    let normal_of = |v: u32| {
        let k = order[v as usize];
        grid[k].as_ref().expect("valid").normals[sheet_of(k)]
    };
    for t in &mut triangles {
        let [a, b, c] = t.map(|v| internal[v as usize]);
        let inward = -(normal_of(t[0]) + normal_of(t[1]) + normal_of(t[2]));
        if (b - a).cross(c - a).dot(inward) < 0.0 {
            t.swap(1, 2);
        }
    }
    // Drop the samples no triangle uses (isolated ones between holes).
    let mut used = vec![false; internal.len()];
    for t in &triangles {
        for &v in t {
            used[v as usize] = true;
        }
    }
    let mut remap = vec![u32::MAX; internal.len()];
    let nz = surface.normalization;
    let (mut positions, mut kept) = (Vec::new(), Vec::new());
    for (v, &u) in used.iter().enumerate() {
        if u {
            remap[v] = positions.len() as u32;
            positions.push(nz.to_model(internal[v]));
            kept.push(distance[v]);
        }
    }
    for t in &mut triangles {
        *t = t.map(|v| remap[v as usize]);
    }
    if positions.is_empty() {
        return EnvelopeMesh {
            missing,
            ..Default::default()
        };
    }
    EnvelopeMesh {
        positions,
        triangles,
        distance: kept,
        missing,
    }
}

/// The envelope surface of a patch: the characteristic curves of `cone` (internal units) along `motion`
/// (internal units), on the side of `surface`, sampled at `samples` = (m, n) times over the motion's range
/// and fractions s in [0, 1] along the axis, and triangulated on that grid; where the characteristic does not
/// exist the triangles touching it are left out. Of the two sheets of the swept volume it takes, ruling by
/// ruling, the one whose contact points lie nearer the surface (summed over the ruling's footpoint distances):
/// a motion that turns back swaps them in the frame (e1, e2). Positions in model units; each triangle is
/// wound so that its normal points to the tool.
pub fn envelope_mesh(
    surface: &Surface,
    motion: &AxisMotion,
    cone: &Cone,
    samples: (usize, usize),
) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let e = envelope(surface, motion, cone, samples);
    (e.positions, e.triangles)
}

/// The triangles of an m x n grid of vertices stored row by row (rows along the first index).
fn grid_triangles(m: usize, n: usize) -> Vec<[u32; 3]> {
    let mut out = Vec::with_capacity(2 * (m - 1) * (n - 1));
    for i in 0..m - 1 {
        for j in 0..n - 1 {
            let id = |a: usize, b: usize| (a * n + b) as u32;
            out.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            out.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    out
}

/// The ruled surface R(t, s) = (1 - s) p(t) + s q(t) of the axis (eq. 18) sampled at `samples` = (m, n)
/// uniform times over the motion's range and fractions s in [0, 1] (each at least 2), model units.
pub fn axis_surface(motion: &AxisMotion, nz: &Normalization, samples: (usize, usize)) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let (m, n) = (samples.0.max(2), samples.1.max(2));
    let (t0, t1) = motion.range();
    let ss = uniform(0.0, 1.0, n);
    let mut positions = Vec::with_capacity(m * n);
    for t in uniform(t0, t1, m) {
        let (p, q) = motion.axis(t);
        positions.extend(ss.iter().map(|&s| nz.to_model(p + s * (q - p))));
    }
    (positions, grid_triangles(m, n))
}

/// The tool at time t: a truncated cone around the axis p(t) -> q(t) with radius r1 at p and r2 at q, as a
/// closed mesh (`segments` >= 3 around, a fan on each cap), wound outwards, model units (`cone` in internal
/// units). Vertices: the ring at p, the ring at q (`segments` each, starting in the same direction), then the
/// centres of the caps at p and q.
pub fn tool_mesh(
    motion: &AxisMotion,
    cone: &Cone,
    nz: &Normalization,
    t: f64,
    segments: usize,
) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let k = segments.max(3);
    let (p, q) = motion.axis(t);
    let (p, q) = (nz.to_model(p), nz.to_model(q));
    let (r1, r2) = cone.radii();
    let (r1, r2) = (nz.length_to_model(r1), nz.length_to_model(r2));
    let u = (q - p).normalize_or(DVec3::Z);
    let (e1, e2) = orthonormal_basis(u);
    let ring = |i: usize| {
        let th = std::f64::consts::TAU * i as f64 / k as f64;
        th.cos() * e1 + th.sin() * e2
    };
    let mut positions = Vec::with_capacity(2 * k + 2);
    positions.extend((0..k).map(|i| p + r1 * ring(i)));
    positions.extend((0..k).map(|i| q + r2 * ring(i)));
    positions.push(p);
    positions.push(q);
    let (k32, cp, cq) = (k as u32, 2 * k as u32, 2 * k as u32 + 1);
    let mut triangles = Vec::with_capacity(4 * k);
    for i in 0..k32 {
        let j = (i + 1) % k32;
        triangles.push([i, j, k32 + j]);
        triangles.push([i, k32 + j, k32 + i]);
        triangles.push([cp, j, i]);
        triangles.push([cq, k32 + i, k32 + j]);
    }
    (positions, triangles)
}

/// The envelopes of every patch of `atlas` (with their indices into `Atlas::patches`, the ids of the report)
/// at [`ENVELOPE_SAMPLES`], in parallel; `cone` in internal units.
pub fn patch_envelopes(surface: &Surface, fit: &Fit) -> Vec<(usize, EnvelopeMesh)> {
    let cone = &fit.internal_tool().cone;
    fit.atlas
        .patches
        .par_iter()
        .enumerate()
        .map(|(k, p)| (k, envelope(surface, &p.motion, cone, ENVELOPE_SAMPLES)))
        .collect()
}

/// Writes, atomically, per patch K (its index into `Atlas::patches`, as in the report)
/// DIR/patch-K-envelope.ply (binary PLY of [`envelope`], its vertices coloured by their signed distance to
/// the input surface on the scale of [`error_colour`]), DIR/surface-error.ply (the input surface in model
/// units coloured by `maps.error`) and DIR/surface-patches.ply (coloured by `maps.patch`); returns the paths
/// written, in that order. The directory must exist.
pub fn write_meshes(dir: &Path, surface: &Surface, fit: &Fit, maps: &SurfaceMaps) -> Result<Vec<PathBuf>, WriteError> {
    let mut paths = Vec::new();
    let nz = surface.normalization;
    for (k, env) in patch_envelopes(surface, fit) {
        let path = dir.join(format!("patch-{k}-envelope.ply"));
        let colours: Vec<[u8; 3]> = env.distance.iter().map(|&e| error_colour(e, maps.tolerance)).collect();
        let distance: Vec<f64> = env.distance.iter().map(|&e| nz.length_to_model(e)).collect();
        write_atomic(&path, |w| {
            write_ply_binary_with(
                w,
                &env.positions,
                &env.triangles,
                Some(&colours),
                &[PlyScalar::Double("distance", &distance)],
            )
        })?;
        paths.push(path);
    }
    let positions: Vec<DVec3> = maps.positions.iter().map(|&p| nz.to_model(p)).collect();
    let triangles = &maps.triangles;
    // The numbers beside the colours: the signed error (model units; NaN: no selected patch within RANGE
    // tolerances), the covering patch (-1: none) and whether the vertex is buried (1) in both files.
    let error: Vec<f64> = maps.error.iter().map(|&e| nz.length_to_model(e)).collect();
    let patch: Vec<i32> = maps.patch.iter().map(|p| p.map_or(-1, |k| k as i32)).collect();
    let buried: Vec<u8> = (0..positions.len())
        .map(|v| u8::from(maps.buried.get(v).copied().unwrap_or(false)))
        .collect();
    let scalars = [
        PlyScalar::Double("error", &error),
        PlyScalar::Int("patch", &patch),
        PlyScalar::Uchar("buried", &buried),
    ];
    let (error_colours, patch_colours) = (maps.error_colours(), maps.patch_colours());
    for (name, colours) in [
        ("surface-error.ply", error_colours),
        ("surface-patches.ply", patch_colours),
    ] {
        let path = dir.join(name);
        write_atomic(&path, |w| {
            write_ply_binary_with(w, &positions, triangles, Some(&colours), &scalars)
        })?;
        paths.push(path);
    }
    Ok(paths)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::motion::BSpline;
    use crate::SurfaceOptions;
    use std::collections::HashMap;

    /// A straight-line curve from a to b over [t0, t1] (equally spaced control points: linear in t).
    fn line(a: DVec3, b: DVec3, t0: f64, t1: f64) -> BSpline {
        BSpline {
            t0,
            t1,
            ctrl: (0..4).map(|i| a + (b - a) * (i as f64 / 3.0)).collect(),
        }
    }

    /// A rectangle grid mesh in model units: corner o, edges e1 (nx cells) and e2 (ny cells).
    fn rectangle(o: DVec3, e1: DVec3, e2: DVec3, nx: usize, ny: usize) -> Surface {
        let mut p = Vec::new();
        for i in 0..=nx {
            for j in 0..=ny {
                p.push(o + e1 * (i as f64 / nx as f64) + e2 * (j as f64 / ny as f64));
            }
        }
        Surface::from_triangles(&p, &grid_triangles(nx + 1, ny + 1), &SurfaceOptions::default()).unwrap()
    }

    fn area(p: &[DVec3], t: &[[u32; 3]]) -> f64 {
        t.iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| p[i as usize]);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }

    /// A motion given in model units, converted to the surface's internal units.
    fn internal_motion(nz: &Normalization, p: [DVec3; 2], q: [DVec3; 2], t: (f64, f64)) -> AxisMotion {
        let i = |x: DVec3| nz.to_internal(x);
        AxisMotion {
            p: line(i(p[0]), i(p[1]), t.0, t.1),
            q: line(i(q[0]), i(q[1]), t.0, t.1),
        }
    }

    #[test]
    fn translated_cylinder_sweeps_a_plane_at_distance_w() {
        // Cylinder along z (length 0.2, radius 0.03) moving along x from x = 0.1 to 0.4; the surface is the
        // plane y = -0.03 below it (and a copy of the plane far above would be the other sheet).
        let (l, w) = (0.2, 0.03);
        let surface = rectangle(DVec3::new(0.0, -w, -0.05), DVec3::X * 0.5, DVec3::Z * 0.3, 20, 12);
        let nz = surface.normalization;
        let cone = Cone::new(l, 0.0, w).unwrap().scaled(1.0 / nz.scale);
        let (a, b) = (DVec3::new(0.1, 0.0, 0.0), DVec3::new(0.4, 0.0, 0.0));
        let motion = internal_motion(&nz, [a, b], [a + DVec3::Z * l, b + DVec3::Z * l], (0.0, 1.0));
        let e = envelope(&surface, &motion, &cone, (31, 11));
        assert_eq!(
            (e.positions.len(), e.triangles.len(), e.missing),
            (31 * 11, 2 * 30 * 10, 0)
        );
        let worst = e.positions.iter().map(|x| (x.y + w).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-12, "off the plane y = -w by {worst:e}");
        let a_env = area(&e.positions, &e.triangles);
        assert!((a_env - 0.3 * l).abs() < 1e-12, "area {a_env} vs {}", 0.3 * l);
        assert!(e.distance.iter().all(|d| d.abs() < 1e-12));
        // Wound towards the tool: +y.
        for t in &e.triangles {
            let [a, b, c] = t.map(|i| e.positions[i as usize]);
            assert!((b - a).cross(c - a).y > 0.0);
        }
        // The same motion above a plane on the other side takes the other sheet.
        let above = rectangle(DVec3::new(0.0, w, -0.05), DVec3::X * 0.5, DVec3::Z * 0.3, 20, 12);
        let nz2 = above.normalization;
        let motion2 = internal_motion(&nz2, [a, b], [a + DVec3::Z * l, b + DVec3::Z * l], (0.0, 1.0));
        let cone2 = Cone::new(l, 0.0, w).unwrap().scaled(1.0 / nz2.scale);
        let e2 = envelope(&above, &motion2, &cone2, (31, 11));
        assert!(e2.positions.iter().all(|x| (x.y - w).abs() < 1e-12));
    }

    #[test]
    fn a_motion_that_turns_back_stays_on_the_surface_side() {
        // The cylinder of the test above goes out along x and comes back (x = 0.1 + 1.2 t - 1.2 t^2): the
        // sideways velocity reverses at t = 1/2, and with it the frame (e1, e2) of the characteristic.
        let (l, w) = (0.2, 0.03);
        let surface = rectangle(DVec3::new(0.0, -w, -0.05), DVec3::X * 0.5, DVec3::Z * 0.3, 20, 12);
        let nz = surface.normalization;
        let cone = Cone::new(l, 0.0, w).unwrap().scaled(1.0 / nz.scale);
        // Bezier control points of the quadratic.
        let x = [0.1, 0.1 + 0.4, 0.1 + 0.8 - 0.4, 0.1];
        let curve = |z: f64| BSpline {
            t0: 0.0,
            t1: 1.0,
            ctrl: x.iter().map(|&x| nz.to_internal(DVec3::new(x, 0.0, z))).collect(),
        };
        let motion = AxisMotion {
            p: curve(0.0),
            q: curve(l),
        };
        let e = envelope(&surface, &motion, &cone, (30, 11));
        assert_eq!((e.triangles.len(), e.missing), (2 * 29 * 10, 0));
        let worst = e.positions.iter().map(|x| (x.y + w).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-12, "off the plane y = -w by {worst:e}");
        for t in &e.triangles {
            let [a, b, c] = t.map(|i| e.positions[i as usize]);
            assert!((b - a).cross(c - a).y > 0.0);
        }
    }

    #[test]
    fn obliquely_translated_cone_sweeps_a_plane() {
        // A cone translated along a direction with an axial part: its envelope is a tangent plane of the cone
        // that contains the direction, N . x constant. A wrong sign of the axial term would bend it.
        let cone_model = Cone::new(0.2, 0.25, 0.04).unwrap();
        let (tan_a, v) = (0.25 / (1.0 - 0.0625f64).sqrt(), DVec3::new(0.3, 0.0, 0.5));
        // cos th = tan(a) v_u / |v_perp| = tan(a) 0.5 / 0.3.
        let r = tan_a * 0.5 / 0.3;
        let ca = (1.0 - 0.0625f64).sqrt();
        let normal = |sign: f64| DVec3::new(ca * r, sign * ca * (1.0 - r * r).sqrt(), -0.25);
        // The surface: a patch of the plane on the sheet -1 side (normal with -y), offset from p0 by d(0).
        let p0 = DVec3::ZERO;
        let n = normal(-1.0);
        let d0 = cone_model.distance_at_fraction(0.0);
        let origin = p0 + d0 * n;
        let (t1, t2) = (v.normalize(), n.cross(v).normalize());
        let surface = rectangle(origin - 0.3 * t1 - 0.3 * t2, 1.2 * t1, 0.8 * t2, 30, 20);
        let nz = surface.normalization;
        let cone = cone_model.scaled(1.0 / nz.scale);
        let q0 = p0 + DVec3::Z * 0.2;
        let motion = internal_motion(&nz, [p0, p0 + v], [q0, q0 + v], (0.0, 1.0));
        let e = envelope(&surface, &motion, &cone, (21, 9));
        assert_eq!((e.triangles.len(), e.missing), (2 * 20 * 8, 0));
        let c = n.dot(origin);
        let worst = e.positions.iter().map(|x| (n.dot(*x) - c).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-12, "off the tangent plane by {worst:e}");
        // Too steep: along the axis with only a little sideways motion, no characteristic anywhere.
        let steep = DVec3::new(0.05, 0.0, 0.5);
        let motion = internal_motion(&nz, [p0, p0 + steep], [q0, q0 + steep], (0.0, 1.0));
        let e = envelope(&surface, &motion, &cone, (21, 9));
        assert!(e.positions.is_empty() && e.triangles.is_empty());
        assert_eq!(e.missing, 21 * 9);
    }

    #[test]
    fn cone_rotating_about_a_parallel_axis_sweeps_a_cone_of_revolution() {
        // Tool axis parallel to the z axis at distance R, rotating about z by 1 radian: v is tangential (no axial
        // part), N = cos(a) (+-radial) - sin(a) z, and the envelope sheets are cones of revolution about z with
        // meridians rho(s) = R -+ cos(a) d(s), z(s) = s L - sin(a) d(s).
        let (big_r, l) = (0.3, 0.2);
        let cone_model = Cone::new(l, 0.2, 0.05).unwrap();
        let (sa, ca) = (0.2, (1.0 - 0.04f64).sqrt());
        let meridian = |s: f64, sign: f64| {
            let d = cone_model.distance_at_fraction(s);
            (big_r + sign * ca * d, s * l - sa * d)
        };
        let (ns, angle) = (40, 1.0);
        for sign in [-1.0, 1.0] {
            // The surface: that sheet over angles -0.3..1.3 and a little past both ends of the axis.
            let (nth, nsurf) = (96, 24);
            let mut p = Vec::new();
            for i in 0..=nth {
                let th = -0.3 + 1.6 * i as f64 / nth as f64;
                for j in 0..=nsurf {
                    let (rho, z) = meridian(-0.1 + 1.2 * j as f64 / nsurf as f64, sign);
                    p.push(DVec3::new(rho * th.cos(), rho * th.sin(), z));
                }
            }
            let surface =
                Surface::from_triangles(&p, &grid_triangles(nth + 1, nsurf + 1), &SurfaceOptions::default()).unwrap();
            let nz = surface.normalization;
            let cone = cone_model.scaled(1.0 / nz.scale);
            // p(t), q(t) on circles; cubic B-splines fitted to samples of them.
            let ts: Vec<f64> = (0..200).map(|i| i as f64 / 199.0).collect();
            let at =
                |t: f64, z: f64| nz.to_internal(DVec3::new(big_r * (angle * t).cos(), big_r * (angle * t).sin(), z));
            let ps: Vec<DVec3> = ts.iter().map(|&t| at(t, 0.0)).collect();
            let qs: Vec<DVec3> = ts.iter().map(|&t| at(t, l)).collect();
            let motion = AxisMotion {
                p: BSpline::fit(&ts, &ps, 0.0, 1.0, 40, 0.0).unwrap(),
                q: BSpline::fit(&ts, &qs, 0.0, 1.0, 40, 0.0).unwrap(),
            };
            let e = envelope(&surface, &motion, &cone, (101, ns));
            assert_eq!(e.missing, 0);
            // Every vertex on the meridian of its sheet: the line through (rho(0), z(0)) and (rho(1), z(1)).
            let (a, b) = (meridian(0.0, sign), meridian(1.0, sign));
            let (dr, dz) = (b.0 - a.0, b.1 - a.1);
            let len = dr.hypot(dz);
            let mut worst = 0.0f64;
            for x in &e.positions {
                let rho = x.x.hypot(x.y);
                let off = ((rho - a.0) * dz - (x.z - a.1) * dr).abs() / len;
                worst = worst.max(off);
                let th = x.y.atan2(x.x);
                assert!((-1e-6..=angle + 1e-6).contains(&th), "angle {th}");
            }
            // The spline fit of the circles is good to about 1e-9 of the radius.
            eprintln!("sheet {sign}: off the meridian by {worst:e}");
            assert!(worst < 1e-8, "sheet {sign}: off the meridian by {worst:e}");
            // The area of the band of the cone of revolution: angle * slant * mean radius, less the chord loss.
            let exact = angle * len * 0.5 * (a.0 + b.0);
            let got = area(&e.positions, &e.triangles);
            assert!((got / exact - 1.0).abs() < 1e-4, "area {got} vs {exact}");
        }
    }

    #[test]
    fn tool_mesh_is_closed_with_the_right_radii() {
        let nz = Normalization {
            center: DVec3::new(10.0, -5.0, 2.0),
            scale: 40.0,
        };
        let cone = Cone::new(0.2, 0.1, 0.03).unwrap();
        let motion = AxisMotion {
            p: line(DVec3::ZERO, DVec3::new(0.3, 0.1, 0.0), 0.0, 1.0),
            q: line(
                DVec3::new(0.0, 0.05, 0.2 * 0.99875),
                DVec3::new(0.3, 0.15, 0.2 * 0.99875),
                0.0,
                1.0,
            ),
        };
        let k = 32;
        let (pos, tri) = tool_mesh(&motion, &cone, &nz, 0.4, k);
        assert_eq!((pos.len(), tri.len()), (2 * k + 2, 4 * k));
        let (p, q) = motion.axis(0.4);
        let (p, q) = (nz.to_model(p), nz.to_model(q));
        let (r1, r2) = cone.radii();
        let (r1, r2) = (r1 * nz.scale, r2 * nz.scale);
        let u = (q - p).normalize();
        for i in 0..k {
            assert!((pos[i].distance(p) - r1).abs() < 1e-12 && (pos[i] - p).dot(u).abs() < 1e-12);
            assert!((pos[k + i].distance(q) - r2).abs() < 1e-12 && (pos[k + i] - q).dot(u).abs() < 1e-12);
        }
        assert!(pos[2 * k].distance(p) < 1e-12 && pos[2 * k + 1].distance(q) < 1e-12);
        // Closed and consistently wound: every directed edge once, and its reverse once.
        let mut edges: HashMap<(u32, u32), usize> = HashMap::new();
        for t in &tri {
            for e in 0..3 {
                *edges.entry((t[e], t[(e + 1) % 3])).or_default() += 1;
            }
        }
        assert_eq!(edges.len(), 3 * tri.len());
        assert!(edges
            .iter()
            .all(|(&(a, b), &n)| n == 1 && edges.get(&(b, a)) == Some(&1)));
        // Wound outwards: the signed volume is the volume of the polygonal frustum.
        let volume: f64 = tri
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| pos[i as usize] - p);
                a.dot(b.cross(c)) / 6.0
            })
            .sum();
        let poly = |r: f64| 0.5 * k as f64 * r * r * (std::f64::consts::TAU / k as f64).sin();
        let h = p.distance(q);
        let exact = h / 3.0 * (poly(r1) + poly(r2) + (poly(r1) * poly(r2)).sqrt());
        assert!((volume / exact - 1.0).abs() < 1e-12, "volume {volume} vs {exact}");
    }

    #[test]
    fn axis_surface_lies_on_the_ruled_surface() {
        let nz = Normalization {
            center: DVec3::new(1.0, 2.0, 3.0),
            scale: 2.0,
        };
        let motion = AxisMotion {
            p: line(DVec3::ZERO, DVec3::X, -1.0, 2.0),
            q: line(DVec3::Z, DVec3::new(1.0, 1.0, 1.0), -1.0, 2.0),
        };
        let (pos, tri) = axis_surface(&motion, &nz, (11, 3));
        assert_eq!((pos.len(), tri.len()), (33, 2 * 10 * 2));
        for i in 0..11 {
            let t = -1.0 + 3.0 * i as f64 / 10.0;
            for (j, s) in [0.0, 0.5, 1.0].into_iter().enumerate() {
                assert!(pos[i * 3 + j].distance(nz.to_model(motion.point(t, s))) < 1e-12);
            }
        }
        // The first and last rows are the axis at the ends of the range.
        let (p, q) = motion.axis(2.0);
        assert!(pos[30].distance(nz.to_model(p)) < 1e-12 && pos[32].distance(nz.to_model(q)) < 1e-12);
    }
}
