//! Sec. 5: measuring a patch on the real surface (algorithm-notes.md, "Measure on the real surface").
//!
//! - [`errors`]: eq. (24) over the m x n samples r_ij = R(t_i, s_j) of the ruled surface (18), with exact
//!   footpoints on the input mesh: e_ij = dist(r_ij, Φ) - d(s_j), signed (negative on the far side of Φ).
//! - [`swept_distance`]: the signed distance of a point to the swept tool, through the sphere family of the
//!   cone (algorithm-notes.md, "Tool model"): min over t and s of |x - R(t, s)| - d(s).
//! - [`coverage`]: the part of Φ that the swept tool reproduces within a tolerance, measured at area-weighted
//!   [`SamplePoints`] of the mesh; [`union_fraction`] and [`select`] (greedy set cover) combine patches. The
//!   paper leaves the selection open (Sec. 5: "an automatic selection of a subset of these patches is not a
//!   part of this work").

use crate::geom::DVec3;
use crate::motion::{AxisMotion, BSpline, DEGREE};
use crate::surface::Surface;
use crate::tool::Cone;
use rayon::prelude::*;
use serde::Serialize;

/// Eq. (24) over m x n samples r_ij = R(t_i, s_j) (t_i uniform over the motion's range, s_j uniform in [0, 1],
/// both ends included): e_ij = signed distance of r_ij to the surface (exact footpoints on the mesh, positive
/// on the tool side) minus d(s_j). Positive e is undercut (material left), negative e overcut (gouge).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ErrorSamples {
    /// Samples in t (rows) and along each ruling (columns).
    pub m: usize,
    pub n: usize,
    /// e_ij, row-major: `errors[i * n + j]`.
    pub errors: Vec<f64>,
    /// The footpoint of r_ij lies on the surface boundary (the sample reaches past the surface's edge, where
    /// its distance is measured to the edge), same layout.
    pub on_boundary: Vec<bool>,
}

impl ErrorSamples {
    /// The largest e_ij: the worst undercut (negative infinity without samples).
    pub fn max_error(&self) -> f64 {
        self.errors.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }

    /// The smallest e_ij: eq. (24)'s min, the worst overcut when negative (infinity without samples).
    pub fn min_error(&self) -> f64 {
        self.errors.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// max_j |e_ij| for every t_i (m values).
    pub fn row_max_abs(&self) -> Vec<f64> {
        if self.n == 0 {
            return vec![0.0; self.m];
        }
        self.errors
            .chunks(self.n)
            .map(|row| row.iter().fold(0.0f64, |a, e| a.max(e.abs())))
            .collect()
    }

    /// Every |e_ij| <= tol (the test of Fig. 19, eps = 5e-4 at 3000 samples); false if any error is NaN.
    pub fn within(&self, tol: f64) -> bool {
        self.errors.iter().all(|e| e.abs() <= tol)
    }
}

/// `count` uniform values over [a, b], both ends included (the midpoint for a single value).
fn uniform(a: f64, b: f64, count: usize) -> impl Iterator<Item = f64> {
    (0..count).map(move |i| {
        if count == 1 {
            0.5 * (a + b)
        } else {
            a + (b - a) * i as f64 / (count - 1) as f64
        }
    })
}

/// Eq. (24) at m x n samples of the ruled surface of `motion` (see [`ErrorSamples`]). The m n footpoints are
/// found in one parallel batch in path order: along each ruling, ruling after ruling (alternating direction, so
/// that consecutive queries stay close and warm-start each other).
pub fn errors(surface: &Surface, motion: &AxisMotion, cone: &Cone, m: usize, n: usize) -> ErrorSamples {
    let (t0, t1) = motion.range();
    let ss: Vec<f64> = uniform(0.0, 1.0, n).collect();
    // Path order k -> storage index i * n + j (odd rulings walked backwards).
    let index = |k: usize| {
        let (i, j) = (k / n, k % n);
        i * n + if i % 2 == 1 { n - 1 - j } else { j }
    };
    let mut points = vec![DVec3::ZERO; m * n];
    for (i, t) in uniform(t0, t1, m).enumerate() {
        let (p, q) = motion.axis(t);
        for (j, &s) in ss.iter().enumerate() {
            points[i * n + j] = (1.0 - s) * p + s * q;
        }
    }
    let path: Vec<DVec3> = (0..m * n).map(|k| points[index(k)]).collect();
    let feet = surface.footpoints(&path);
    let mut errors = vec![0.0; m * n];
    let mut on_boundary = vec![false; m * n];
    for (k, (f, x)) in feet.iter().zip(&path).enumerate() {
        let at = index(k);
        errors[at] = f.signed_distance(*x) - cone.distance_at_fraction(ss[at % n]);
        on_boundary[at] = f.on_boundary;
    }
    ErrorSamples {
        m,
        n,
        errors,
        on_boundary,
    }
}

/// Points on the surface at which coverage is measured, with area weights summing to the surface area: every
/// vertex (a sixth of each adjacent triangle's area: a third, halved) and every triangle centroid (half its
/// area). Per triangle this is the quadrature rule that is exact for linear functions, so the covered area
/// converges with the mesh; a mesh of 72,000 triangles gives about 108,000 points.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SamplePoints {
    /// Internal units, like the surface.
    pub points: Vec<DVec3>,
    pub weights: Vec<f64>,
    /// The sum of the weights: the surface area.
    pub total: f64,
}

impl SamplePoints {
    /// The vertices, then the triangle centroids, of `surface`'s mesh (on CAD geometry: the centroids' exact
    /// footpoints).
    pub fn of(surface: &Surface) -> Self {
        let mesh = &surface.mesh;
        let mut weights = vec![0.0; mesh.positions.len()];
        for (t, &a) in mesh.triangles.iter().zip(&surface.face_areas) {
            for &v in t {
                weights[v as usize] += a / 6.0;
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
        weights.extend(surface.face_areas.iter().map(|&a| 0.5 * a));
        let total = weights.iter().fold(0.0, |a, w| a + w);
        SamplePoints { points, weights, total }
    }
}

/// The sphere-family signed distance of x to the swept cone: min over t in the motion's range and s in [0, 1]
/// of |x - R(t, s)| - d(s), with d(s) = w + c L (s - 1/2) (algorithm-notes.md, "Tool model"; caps aside: the
/// ends are the spheres of radius d(0), d(1)). Positive: x lies beyond the tool (on the surface, undercut);
/// negative: the tool reaches past x (it cuts into the surface there). For many points build a [`SweptTool`]
/// once.
pub fn swept_distance(motion: &AxisMotion, cone: &Cone, x: DVec3) -> f64 {
    SweptTool::new(motion, cone).distance(x)
}

/// The part of the surface whose swept distance lies within [-tolerance, tolerance]: where the envelope of the
/// tool reproduces the surface (Sec. 5; the paper reports the area covered by envelopes meeting eps = 5e-4).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Coverage {
    /// Per sample point.
    pub covered: Vec<bool>,
    /// The covered area (sum of the covered points' weights), internal units.
    pub area: f64,
    /// `area` over the total area.
    pub fraction: f64,
}

/// Measures the [`Coverage`] of `motion` at `samples` (in parallel). Points farther than d_max + tolerance from
/// the control-point boxes of every B-spline span are culled without evaluation (the ruled surface over a span
/// lies in the convex hull of its eight control points, so this is exact); the rest are decided by
/// [`SweptTool`], which stops as soon as the coarse samples settle the answer.
pub fn coverage(samples: &SamplePoints, motion: &AxisMotion, cone: &Cone, tolerance: f64) -> Coverage {
    assert_eq!(
        samples.points.len(),
        samples.weights.len(),
        "one weight per sample point"
    );
    let tool = SweptTool::new(motion, cone);
    let covered: Vec<bool> = samples
        .points
        .par_iter()
        .with_min_len(512)
        .map_init(|| Scratch::new(&tool), |scratch, &x| tool.covers(x, tolerance, scratch))
        .collect();
    let area: f64 = covered
        .iter()
        .zip(&samples.weights)
        .filter(|(c, _)| **c)
        .map(|(_, w)| w)
        .fold(0.0, |a, w| a + w);
    Coverage {
        covered,
        area,
        fraction: fraction(area, samples.total),
    }
}

fn fraction(area: f64, total: f64) -> f64 {
    if total > 0.0 {
        area / total
    } else {
        0.0
    }
}

/// The fraction of the total area covered by at least one of `coverages` (each measured at `samples`).
pub fn union_fraction(samples: &SamplePoints, coverages: &[&Coverage]) -> f64 {
    for c in coverages {
        assert_eq!(
            c.covered.len(),
            samples.weights.len(),
            "coverage measured at other sample points"
        );
    }
    let area: f64 = samples
        .weights
        .iter()
        .enumerate()
        .filter(|&(k, _)| coverages.iter().any(|c| c.covered[k]))
        .map(|(_, w)| w)
        .fold(0.0, |a, w| a + w);
    fraction(area, samples.total)
}

/// Greedy set cover (the paper leaves selection open, Sec. 5; the optimal subset is NP-hard, the greedy one is
/// within a factor ln(n) of it): repeatedly picks the patch that adds the most uncovered area (ties: the lower
/// index), and stops when the best gain is below `min_gain` times the total area ([`crate::Params`]'s
/// `min_selected_gain`) or adds nothing. Returns the indices into `coverages` in pick order.
pub fn select(samples: &SamplePoints, coverages: &[&Coverage], min_gain: f64) -> Vec<usize> {
    // Each patch as the list of the sample points it covers.
    let lists: Vec<Vec<u32>> = coverages
        .par_iter()
        .map(|c| {
            assert_eq!(
                c.covered.len(),
                samples.weights.len(),
                "coverage measured at other sample points"
            );
            c.covered
                .iter()
                .enumerate()
                .filter(|(_, &v)| v)
                .map(|(k, _)| k as u32)
                .collect()
        })
        .collect();
    let mut taken = vec![false; samples.weights.len()];
    let mut remaining: Vec<usize> = (0..coverages.len()).collect();
    let mut picked = Vec::new();
    while !remaining.is_empty() {
        let gains: Vec<f64> = remaining
            .par_iter()
            .map(|&c| {
                lists[c]
                    .iter()
                    .filter(|&&k| !taken[k as usize])
                    .map(|&k| samples.weights[k as usize])
                    .fold(0.0, |a, w| a + w)
            })
            .collect();
        // Largest gain, first index on ties (`remaining` stays sorted).
        let (best, gain) = gains
            .iter()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |b, (i, &g)| if g > b.1 { (i, g) } else { b });
        if !(gain > 0.0) || gain < min_gain * samples.total {
            break;
        }
        let c = remaining.remove(best);
        for &k in &lists[c] {
            taken[k as usize] = true;
        }
        picked.push(c);
    }
    picked
}

/// Coarse time samples per unit of the smallest tool distance: consecutive samples are at most half of
/// min d(s) apart along the axis ends' control polygons (at least [`MIN_COARSE`] samples).
const COARSE_PER_DISTANCE: f64 = 2.0;
/// At least Table 1's m time samples in the coarse pass.
const MIN_COARSE: usize = 100;
/// At most this many (a runaway motion).
const MAX_COARSE: usize = 100_000;
/// The refinement stops when t is known to within the time the axis needs to move this far (internal units):
/// near a minimum the distance is then exact to ~ 1e-16 / d.
const REFINE_DISPLACEMENT: f64 = 1e-8;
/// [`coverage`] only compares the distance with a tolerance: its refinement stops once a parabolic step gains
/// less than this (internal units), which saves about a third of the evaluations.
const COVER_FTOL: f64 = 1e-10;

/// One position of the axis, prepared for the closed-form minimisation over s.
#[derive(Clone, Copy, Debug)]
struct Axis {
    p: DVec3,
    /// q - p.
    u: DVec3,
    /// 1 / |q - p| (0 when the minimiser is fixed).
    inv_l: f64,
    /// tan of the effective half angle: d changes by c L over the length |q - p|, so sin = c L / |q - p|.
    tan: f64,
    /// The minimiser is clamped to [smin, smax]: [0, 1], or a single end when the axis is too short for the
    /// slope (|c L| >= |q - p|, or zero length: the distance then falls monotonically along it).
    smin: f64,
    smax: f64,
}

impl Axis {
    #[inline]
    fn new(p: DVec3, q: DVec3, cl: f64) -> Axis {
        let u = q - p;
        let l = u.length();
        let k = if l > 0.0 { cl / l } else { f64::INFINITY * cl.signum() };
        if k.abs() < 1.0 {
            Axis {
                p,
                u,
                inv_l: 1.0 / l,
                tan: k / (1.0 - k * k).sqrt(),
                smin: 0.0,
                smax: 1.0,
            }
        } else {
            let end = if k > 0.0 { 1.0 } else { 0.0 };
            Axis {
                p,
                u,
                inv_l: 0.0,
                tan: 0.0,
                smin: end,
                smax: end,
            }
        }
    }

    /// min over s in [0, 1] of |x - (p + s u)| - (w + cl (s - 1/2)). The function is convex in s; in the
    /// meridian plane of x (axial coordinate z, radius rho, arc length along the axis) its stationary point is
    /// z + rho tan(a) (the foot of the cone normal through x), clamped to the axis.
    #[inline]
    fn distance(&self, x: DVec3, w: f64, cl: f64) -> f64 {
        let dx = x - self.p;
        let z = dx.dot(self.u) * self.inv_l;
        let rho = (dx.length_squared() - z * z).max(0.0).sqrt();
        let s = ((z + rho * self.tan) * self.inv_l).max(self.smin).min(self.smax);
        (dx - s * self.u).length() - (w + cl * (s - 0.5))
    }
}

/// The coarse axis positions as columns (the coarse pass runs over contiguous samples and vectorises).
#[derive(Clone, Debug, Default)]
struct Columns {
    p: [Vec<f64>; 3],
    u: [Vec<f64>; 3],
    inv_l: Vec<f64>,
    tan: Vec<f64>,
    smin: Vec<f64>,
    smax: Vec<f64>,
}

impl Columns {
    fn of(axes: &[Axis]) -> Columns {
        let mut c = Columns::default();
        for a in axes {
            for k in 0..3 {
                c.p[k].push(a.p[k]);
                c.u[k].push(a.u[k]);
            }
            c.inv_l.push(a.inv_l);
            c.tan.push(a.tan);
            c.smin.push(a.smin);
            c.smax.push(a.smax);
        }
        c
    }

    /// [`Axis::distance`] at samples a..a + out.len().
    #[inline]
    fn distances(&self, x: DVec3, w: f64, cl: f64, a: usize, out: &mut [f64]) {
        let n = out.len();
        let r = a..a + n;
        let (px, py, pz) = (&self.p[0][r.clone()], &self.p[1][r.clone()], &self.p[2][r.clone()]);
        let (ux, uy, uz) = (&self.u[0][r.clone()], &self.u[1][r.clone()], &self.u[2][r.clone()]);
        let (inv_l, tan) = (&self.inv_l[r.clone()], &self.tan[r.clone()]);
        let (smin, smax) = (&self.smin[r.clone()], &self.smax[r]);
        for i in 0..n {
            let (dx, dy, dz) = (x.x - px[i], x.y - py[i], x.z - pz[i]);
            let z = (dx * ux[i] + dy * uy[i] + dz * uz[i]) * inv_l[i];
            let rho = (dx * dx + dy * dy + dz * dz - z * z).max(0.0).sqrt();
            let s = ((z + rho * tan[i]) * inv_l[i]).max(smin[i]).min(smax[i]);
            let (vx, vy, vz) = (dx - s * ux[i], dy - s * uy[i], dz - s * uz[i]);
            out[i] = (vx * vx + vy * vy + vz * vz).sqrt() - (w + cl * (s - 0.5));
        }
    }
}

/// A cubic B-spline as one polynomial per span, for fast evaluation: on span k, with local parameter
/// u = (t - t0) / h - k in [0, 1], x(t) = c0 + c1 u + c2 u^2 + c3 u^3.
#[derive(Clone, Debug)]
struct Pieces {
    t0: f64,
    /// 1 / span length (0 for an empty range).
    inv_h: f64,
    coef: Vec<[DVec3; 4]>,
}

impl Pieces {
    fn new(curve: &BSpline) -> Pieces {
        let spans = curve.ctrl.len().saturating_sub(DEGREE).max(1);
        let h = (curve.t1 - curve.t0) / spans as f64;
        let coef = (0..spans)
            .map(|k| {
                // Interpolate the span's cubic at u = 0, 1/3, 2/3, 1 (Newton forward differences in v = 3u).
                let y: [DVec3; 4] = std::array::from_fn(|i| curve.eval(curve.t0 + h * (k as f64 + i as f64 / 3.0)));
                let d1 = y[1] - y[0];
                let d2 = y[2] - 2.0 * y[1] + y[0];
                let d3 = y[3] - 3.0 * y[2] + 3.0 * y[1] - y[0];
                [
                    y[0],
                    3.0 * (d1 - 0.5 * d2 + d3 / 3.0),
                    9.0 * (0.5 * d2 - 0.5 * d3),
                    27.0 * (d3 / 6.0),
                ]
            })
            .collect();
        Pieces {
            t0: curve.t0,
            inv_h: if h > 0.0 { 1.0 / h } else { 0.0 },
            coef,
        }
    }

    #[inline]
    fn eval(&self, t: f64) -> DVec3 {
        let (k, u) = if self.inv_h > 0.0 {
            let g = ((t - self.t0) * self.inv_h).max(0.0);
            // Truncation is the floor for g >= 0 (and needs no libm call).
            let k = (g as usize).min(self.coef.len() - 1);
            (k, g - k as f64)
        } else {
            (0, 0.0)
        };
        let c = &self.coef[k];
        ((c[3] * u + c[2]) * u + c[1]) * u + c[0]
    }
}

/// The swept tool of a motion, prepared for many distance queries ([`swept_distance`], [`coverage`]).
///
/// The distance min over t of g(t), g(t) = min over s of |x - R(t, s)| - d(s), is found by a coarse pass over
/// uniform sample times (at least Table 1's m = 100, and fine enough that the axis ends move at most half the
/// smallest tool distance between samples), then Brent's method (parabolic steps with a golden-section
/// safeguard) on the two intervals around every coarse local minimum that is within a sample's axis travel of
/// the best one. g is Lipschitz with the axis speed, so a minimum the coarse pass sees only between samples is
/// at most half a sample's travel below them; only minima closer together than a sample spacing can be missed.
#[derive(Clone, Debug)]
pub struct SweptTool {
    w: f64,
    /// c L: the change of d(s) over the axis.
    cl: f64,
    p: Pieces,
    q: Pieces,
    /// Coarse sample times t0 + (t1 - t0) i / N, i = 0..=N, and the axis there.
    times: Vec<f64>,
    columns: Columns,
    /// Per coarse interval: a bound on how far any axis point moves within it (chord of the faster end, with
    /// a margin for the arc).
    travel: Vec<f64>,
    /// Culling cells: the B-spline spans when p and q share their knots, each with the bounding box of its
    /// control points; cell k holds the coarse samples k * per_cell..=(k + 1) * per_cell.
    cells: Vec<(DVec3, DVec3)>,
    /// The box around all cells.
    bounds: (DVec3, DVec3),
    per_cell: usize,
    /// max(d(0), d(1)): no point of the tool is farther than this from the axis (caps aside).
    reach: f64,
    /// Coarse local minima this far above the best one are refined too.
    margin: f64,
    /// Absolute tolerance of the refinement in t.
    tol_t: f64,
}

/// Per-thread scratch for the coarse pass: no allocation per point.
struct Scratch {
    values: Vec<f64>,
    /// Runs of coarse samples a..=b to evaluate.
    runs: Vec<(usize, usize)>,
}

impl Scratch {
    fn new(tool: &SweptTool) -> Scratch {
        Scratch {
            values: vec![f64::INFINITY; tool.times.len()],
            runs: Vec::with_capacity(tool.cells.len()),
        }
    }
}

impl SweptTool {
    /// Prepares the swept tool of `motion` with the cone `cone` (same units).
    pub fn new(motion: &AxisMotion, cone: &Cone) -> SweptTool {
        let (t0, t1) = motion.range();
        let w = cone.width;
        let cl = cone.slope * cone.length;
        let (d0, d1) = (w - 0.5 * cl, w + 0.5 * cl);
        let p = Pieces::new(&motion.p);
        let q = Pieces::new(&motion.q);
        let shared = motion.p.ctrl.len() == motion.q.ctrl.len()
            && motion.p.t0 == motion.q.t0
            && motion.p.t1 == motion.q.t1
            && motion.p.ctrl.len() > DEGREE;
        let polygon = |c: &BSpline| c.ctrl.windows(2).map(|w| w[0].distance(w[1])).sum::<f64>();
        let step = d0.min(d1).max(0.01 * cone.length.abs()).max(1e-12) / COARSE_PER_DISTANCE;
        let need = (polygon(&motion.p).max(polygon(&motion.q)) / step).ceil();
        let need = if need.is_finite() {
            (need as usize).clamp(MIN_COARSE, MAX_COARSE)
        } else {
            MIN_COARSE
        };
        let bounds = |pts: &mut dyn Iterator<Item = &DVec3>| {
            pts.fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), x| {
                (lo.min(*x), hi.max(*x))
            })
        };
        let cells: Vec<(DVec3, DVec3)> = if shared {
            (0..motion.p.ctrl.len() - DEGREE)
                .map(|k| {
                    bounds(
                        &mut motion.p.ctrl[k..=k + DEGREE]
                            .iter()
                            .chain(&motion.q.ctrl[k..=k + DEGREE]),
                    )
                })
                .collect()
        } else {
            vec![bounds(&mut motion.p.ctrl.iter().chain(&motion.q.ctrl))]
        };
        let all = cells
            .iter()
            .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), c| {
                (lo.min(c.0), hi.max(c.1))
            });
        let per_cell = need.div_ceil(cells.len()).max(1);
        let count = per_cell * cells.len();
        let times: Vec<f64> = (0..=count).map(|i| t0 + (t1 - t0) * i as f64 / count as f64).collect();
        let ends: Vec<(DVec3, DVec3)> = times.iter().map(|&t| (p.eval(t), q.eval(t))).collect();
        let axes: Vec<Axis> = ends.iter().map(|&(a, b)| Axis::new(a, b, cl)).collect();
        let travel: Vec<f64> = ends
            .windows(2)
            .map(|e| 1.05 * e[0].0.distance(e[1].0).max(e[0].1.distance(e[1].1)))
            .collect();
        let largest = travel.iter().copied().fold(0.0f64, f64::max);
        let dt = (t1 - t0) / count as f64;
        let tol_t = if largest > 0.0 {
            (dt * REFINE_DISPLACEMENT / largest).min(1e-3 * dt)
        } else {
            1e-3 * dt
        }
        .max(1e-15 * (t0.abs() + t1.abs()));
        SweptTool {
            w,
            cl,
            p,
            q,
            times,
            columns: Columns::of(&axes),
            travel,
            cells,
            bounds: all,
            per_cell,
            reach: d0.max(d1),
            margin: largest,
            tol_t,
        }
    }

    /// g(t): the distance to the tool at time t.
    #[inline]
    fn at_time(&self, x: DVec3, t: f64) -> f64 {
        Axis::new(self.p.eval(t), self.q.eval(t), self.cl).distance(x, self.w, self.cl)
    }

    /// The signed distance of x to the swept tool (see [`swept_distance`]).
    pub fn distance(&self, x: DVec3) -> f64 {
        let mut scratch = Scratch::new(self);
        scratch.runs.push((0, self.times.len() - 1));
        self.minimum(x, None, &mut scratch)
    }

    /// Whether |distance(x)| <= tol, evaluating only the cells near x and stopping early when the coarse
    /// samples decide.
    fn covers(&self, x: DVec3, tol: f64, scratch: &mut Scratch) -> bool {
        let reach = self.reach + tol;
        let outside =
            |(lo, hi): &(DVec3, DVec3)| (*lo - x).max(x - *hi).max(DVec3::ZERO).length_squared() > reach * reach;
        if outside(&self.bounds) {
            return false;
        }
        scratch.runs.clear();
        let mut open = None;
        for (k, cell) in self.cells.iter().enumerate() {
            match (!outside(cell), open) {
                (true, None) => open = Some(k),
                (false, Some(a)) => {
                    scratch.runs.push((a * self.per_cell, k * self.per_cell));
                    open = None;
                }
                _ => {}
            }
        }
        if let Some(a) = open {
            scratch.runs.push((a * self.per_cell, self.cells.len() * self.per_cell));
        }
        if scratch.runs.is_empty() {
            return false;
        }
        self.minimum(x, Some(tol), scratch).abs() <= tol
    }

    /// The minimum over t of g, the coarse samples restricted to `scratch.runs` (elsewhere g is known to exceed
    /// the tolerance). With `early = Some(tol)` it may return as soon as the answer is known to lie below -tol
    /// (then it returns an upper bound of the minimum) or above tol (a lower bound).
    fn minimum(&self, x: DVec3, early: Option<f64>, scratch: &mut Scratch) -> f64 {
        let Scratch { values, runs } = scratch;
        let (mut best, mut bound) = (f64::INFINITY, f64::INFINITY);
        for &(a, b) in runs.iter() {
            let run = &mut values[a..=b];
            self.columns.distances(x, self.w, self.cl, a, run);
            best = run.iter().copied().fold(best, f64::min);
            // Lipschitz bound between consecutive samples: g >= (g_i + g_{i+1} - travel_i) / 2.
            for (pair, travel) in run.windows(2).zip(&self.travel[a..b]) {
                bound = bound.min(0.5 * (pair[0] + pair[1] - travel));
            }
        }
        if let Some(tol) = early {
            if best < -tol {
                return best;
            }
            if bound.min(best) > tol {
                return bound.min(best);
            }
        }
        let last = self.times.len() - 1;
        let mut result = best;
        for &(a, b) in runs.iter() {
            for i in a..=b {
                let g = values[i];
                let left = if i > a { values[i - 1] } else { f64::INFINITY };
                let right = if i < b { values[i + 1] } else { f64::INFINITY };
                if !(g <= left && g <= right && g <= best + self.margin) {
                    continue;
                }
                let (lo, hi) = (i.saturating_sub(1), (i + 1).min(last));
                let (ta, tb) = (self.times[lo], self.times[hi]);
                if !(tb > ta) {
                    continue;
                }
                // The better neighbour and the other one seed the first parabolic step.
                let mut known = [(self.times[i], g); 2];
                if left.is_finite() {
                    known[0] = (ta, left);
                }
                if right.is_finite() {
                    known[1] = (tb, right);
                }
                if known[1].1 < known[0].1 {
                    known.swap(0, 1);
                }
                let (_, v) = brent(
                    |t| self.at_time(x, t),
                    (ta, tb),
                    [(self.times[i], g), known[0], known[1]],
                    self.tol_t,
                    if early.is_some() { COVER_FTOL } else { 0.0 },
                );
                result = result.min(v);
                if let Some(tol) = early {
                    if result < -tol {
                        return result;
                    }
                }
            }
        }
        result
    }
}

/// Brent's local minimisation of f on [a, b] (R. P. Brent, Algorithms for Minimization without Derivatives,
/// 1973, ch. 5), starting from the best known point x with two more known points w (second best) and v (may
/// repeat x), so that the first step is the parabola through the three; it stops when the bracket is within
/// `tol` of the minimiser, or (`ftol` > 0) as soon as a parabolic step improves the value by at most `ftol`
/// (near a smooth minimum the next step would gain far less). Returns the best point and value.
fn brent(
    mut f: impl FnMut(f64) -> f64,
    (mut a, mut b): (f64, f64),
    [(mut x, mut fx), (mut w, mut fw), (mut v, mut fv)]: [(f64, f64); 3],
    tol: f64,
    ftol: f64,
) -> (f64, f64) {
    const CGOLD: f64 = 0.381_966_011_250_105_1;
    if fw < fx {
        std::mem::swap(&mut x, &mut w);
        std::mem::swap(&mut fx, &mut fw);
    }
    if fv < fx {
        std::mem::swap(&mut x, &mut v);
        std::mem::swap(&mut fx, &mut fv);
    }
    // e: the step before last (a first parabolic step may be up to half the bracket); d: the last step.
    let (mut d, mut e) = if w != x && v != x && v != w {
        (b - a, b - a)
    } else {
        (0.0, 0.0)
    };
    for _ in 0..100 {
        let xm = 0.5 * (a + b);
        let tol2 = 2.0 * tol;
        if (x - xm).abs() <= tol2 - 0.5 * (b - a) {
            break;
        }
        let mut golden = true;
        if e.abs() > tol {
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            let etemp = e;
            e = d;
            if p.abs() < (0.5 * q * etemp).abs() && p > q * (a - x) && p < q * (b - x) {
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = tol.copysign(xm - x);
                }
                golden = false;
            }
        }
        if golden {
            e = if x >= xm { a - x } else { b - x };
            d = CGOLD * e;
        }
        let u = if d.abs() >= tol { x + d } else { x + tol.copysign(d) };
        let fu = f(u);
        if !golden && fu <= fx && fx - fu <= ftol {
            return (u, fu);
        }
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, fv) = (w, fw);
            (w, fw) = (x, fx);
            (x, fx) = (u, fu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, fv) = (w, fw);
                (w, fw) = (u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    (x, fx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_over_s_matches_dense_sampling() {
        let cl = 0.04;
        let w = 0.06;
        let mut worst = 0.0f64;
        for (p, q) in [
            (DVec3::ZERO, DVec3::new(0.0, 0.0, 0.4)),
            (DVec3::new(0.1, -0.2, 0.3), DVec3::new(0.4, 0.1, 0.1)),
            // Shorter than the slope allows (|c L| > |q - p|): the minimiser is the thick end.
            (DVec3::ZERO, DVec3::new(0.0, 0.0, 0.03)),
            // Degenerate axis.
            (DVec3::ONE, DVec3::ONE),
        ] {
            let axis = Axis::new(p, q, cl);
            for k in 0..200 {
                let a = k as f64 * 0.7;
                let x = p + DVec3::new(a.sin() * 0.3, (1.3 * a).cos() * 0.2, (0.37 * a).sin() * 0.5);
                let exact = axis.distance(x, w, cl);
                let dense = (0..=20_000)
                    .map(|j| {
                        let s = j as f64 / 20_000.0;
                        x.distance(p + s * (q - p)) - (w + cl * (s - 0.5))
                    })
                    .fold(f64::INFINITY, f64::min);
                assert!(exact <= dense + 1e-14, "{exact} > {dense}");
                worst = worst.max(dense - exact);
            }
        }
        assert!(worst < 1e-8, "{worst}");
    }

    #[test]
    fn pieces_reproduce_the_spline() {
        let curve = BSpline {
            t0: -0.3,
            t1: 1.7,
            ctrl: (0..9)
                .map(|i| DVec3::new(i as f64, ((i * i) % 5) as f64, (i as f64).sin()))
                .collect(),
        };
        let pieces = Pieces::new(&curve);
        for k in 0..=1000 {
            let t = -0.3 + 2.0 * k as f64 / 1000.0;
            assert!(pieces.eval(t).distance(curve.eval(t)) < 1e-12, "t = {t}");
        }
    }

    #[test]
    fn brent_finds_minima_to_the_tolerance() {
        let mut calls = 0;
        let f = |t: f64| (t - 0.3137).powi(2) + 0.1 * (t - 0.3137).powi(4) - 1.0;
        let (x, fx) = brent(
            |t| {
                calls += 1;
                f(t)
            },
            (0.2, 0.4),
            [(0.3, f(0.3)), (0.4, f(0.4)), (0.2, f(0.2))],
            1e-8,
            0.0,
        );
        assert!((x - 0.3137).abs() < 1e-7 && (fx + 1.0).abs() < 1e-14, "{x} {fx}");
        assert!(calls <= 8, "{calls} calls");
        // A minimum at the bracket's end, started there with no other known point.
        let g = |t: f64| t * t;
        let (x, _) = brent(g, (0.0, 0.1), [(0.0, 0.0); 3], 1e-12, 0.0);
        assert!(x.abs() < 1e-11);
        let (x, _) = brent(|t| -t, (0.0, 0.1), [(0.05, -0.05); 3], 1e-12, 0.0);
        assert!((x - 0.1).abs() < 1e-11, "{x}");
    }

    #[test]
    fn error_sample_summaries() {
        let e = ErrorSamples {
            m: 2,
            n: 3,
            errors: vec![1e-4, -3e-4, 2e-4, 0.0, 5e-4, -1e-4],
            on_boundary: vec![false; 6],
        };
        assert_eq!(e.max_error(), 5e-4);
        assert_eq!(e.min_error(), -3e-4);
        assert_eq!(e.row_max_abs(), vec![3e-4, 5e-4]);
        assert!(e.within(5e-4) && !e.within(4.9e-4));
        let nan = ErrorSamples {
            errors: vec![f64::NAN],
            m: 1,
            n: 1,
            on_boundary: vec![false],
        };
        assert!(!nan.within(1.0));
    }
}
