//! Evaluation for projecting edges: curve points and parameters (B-splines through [`nurbs_curve_point`]), and a
//! face's surface (evaluated by [`NurbsSurface`]) with its seams and the projection onto it.

use super::geometry::{bbox_diagonal, Curve, Spline};
use crate::geom::DVec3;
use crate::surface::nurbs::{nurbs_curve_point, NurbsSurface};
use std::f64::consts::TAU;

impl Spline {
    pub(super) fn range(&self) -> (f64, f64) {
        (self.knots[self.degree], self.knots[self.ctrl.len()])
    }

    pub(super) fn point(&self, t: f64) -> DVec3 {
        let (lo, hi) = self.range();
        let t = match self.period {
            Some(per) => lo + (t - lo).rem_euclid(per),
            None => t,
        }
        .clamp(lo, hi);
        nurbs_curve_point(self.degree, &self.knots, &self.ctrl, self.weights.as_deref(), t)
    }
}

/// A face's surface prepared for evaluation and projection.
pub(super) struct Surf<'a> {
    s: &'a NurbsSurface,
    pub(super) lo: [f64; 2],
    pub(super) hi: [f64; 2],
    /// Whether the surface closes on itself along u (index 0) or v (index 1): a seam.
    pub(super) closed: [bool; 2],
    /// The diagonal of the control net's bounding box: the scale of tolerances.
    pub(super) size: f64,
    grid: Option<Grid>,
}

struct Grid {
    uv: Vec<[f64; 2]>,
    p: Vec<DVec3>,
}

impl<'a> Surf<'a> {
    pub(super) fn new(s: &'a NurbsSurface) -> Self {
        let lo = [s.knots_u[s.degree_u], s.knots_v[s.degree_v]];
        let hi = [s.knots_u[s.count_u], s.knots_v[s.count_v]];
        let size = bbox_diagonal(&s.ctrl).max(1e-300);
        let mut surf = Surf {
            s,
            lo,
            hi,
            closed: [false; 2],
            size,
            grid: None,
        };
        for d in 0..2 {
            let e = 1 - d;
            surf.closed[d] = (0..=8).all(|k| {
                let f = surf.lo[e] + (surf.hi[e] - surf.lo[e]) * k as f64 / 8.0;
                let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
                (a[d], b[d], a[e], b[e]) = (surf.lo[d], surf.hi[d], f, f);
                surf.eval(a).distance(surf.eval(b)) <= 1e-6 * size
            });
        }
        surf
    }

    pub(super) fn period(&self, d: usize) -> f64 {
        self.hi[d] - self.lo[d]
    }

    /// The parameter inside the domain: wrapped along closed directions, clamped along open ones.
    fn wrap(&self, uv: [f64; 2]) -> [f64; 2] {
        let mut out = uv;
        for d in 0..2 {
            if self.closed[d] {
                out[d] = self.lo[d] + (uv[d] - self.lo[d]).rem_euclid(self.period(d));
            }
            out[d] = out[d].clamp(self.lo[d], self.hi[d]);
        }
        out
    }

    /// Where an iteration may go: anywhere (within two periods) along closed directions, inside the domain
    /// along open ones.
    fn constrain(&self, uv: [f64; 2]) -> [f64; 2] {
        let mut out = uv;
        for d in 0..2 {
            let (lo, hi) = if self.closed[d] {
                let p = self.period(d);
                (self.lo[d] - 2.0 * p, self.hi[d] + 2.0 * p)
            } else {
                (self.lo[d], self.hi[d])
            };
            out[d] = if out[d].is_nan() { lo } else { out[d].clamp(lo, hi) };
        }
        out
    }

    pub(super) fn eval(&self, uv: [f64; 2]) -> DVec3 {
        self.eval_d1(uv).0
    }

    /// S, S_u, S_v.
    fn eval_d1(&self, uv: [f64; 2]) -> (DVec3, DVec3, DVec3) {
        let [u, v] = self.wrap(uv);
        let d = self.s.derivatives(u, v);
        (d.point, d.du, d.dv)
    }

    /// The closest point to x near `start` (damped Gauss-Newton): its (u, v), unwrapped along closed
    /// directions, and its distance.
    pub(super) fn project(&self, x: DVec3, start: [f64; 2]) -> ([f64; 2], f64) {
        let mut uv = self.constrain(start);
        let (mut p, mut su, mut sv) = self.eval_d1(uv);
        let mut f = (p - x).length_squared();
        let mut lambda = 1e-6;
        let step_tol = 1e-14 * (self.period(0) + self.period(1));
        for _ in 0..60 {
            if f <= (1e-13 * self.size).powi(2) {
                break;
            }
            let r = p - x;
            let (a, b, c) = (su.dot(su), su.dot(sv), sv.dot(sv));
            let (g0, g1) = (su.dot(r), sv.dot(r));
            let damp = lambda * a.max(c).max(1e-300);
            let (a2, c2) = (a + damp, c + damp);
            let det = a2 * c2 - b * b;
            if !(det > 0.0) || !det.is_finite() {
                lambda *= 10.0;
                if lambda > 1e10 {
                    break;
                }
                continue;
            }
            let du = -(c2 * g0 - b * g1) / det;
            let dv = -(a2 * g1 - b * g0) / det;
            let cand = self.constrain([uv[0] + du, uv[1] + dv]);
            let (pc, suc, svc) = self.eval_d1(cand);
            let fc = (pc - x).length_squared();
            if fc < f {
                let step = (cand[0] - uv[0]).abs() + (cand[1] - uv[1]).abs();
                (uv, p, su, sv, f) = (cand, pc, suc, svc, fc);
                lambda = (lambda * 0.1).max(1e-12);
                if step <= step_tol {
                    break;
                }
            } else {
                lambda *= 10.0;
                if lambda > 1e10 {
                    break;
                }
            }
        }
        (uv, f.sqrt())
    }

    /// The closest point to x over the whole surface: the best of Gauss-Newton runs from the nearest points
    /// of a coarse grid.
    pub(super) fn project_global(&mut self, x: DVec3) -> ([f64; 2], f64) {
        if self.grid.is_none() {
            let s = self.s;
            let nu = ((s.count_u - s.degree_u) * 4 + 1).clamp(9, 81);
            let nv = ((s.count_v - s.degree_v) * 4 + 1).clamp(9, 81);
            let mut grid = Grid {
                uv: Vec::with_capacity(nu * nv),
                p: Vec::with_capacity(nu * nv),
            };
            for i in 0..nu {
                for j in 0..nv {
                    let uv = [
                        self.lo[0] + self.period(0) * i as f64 / (nu - 1) as f64,
                        self.lo[1] + self.period(1) * j as f64 / (nv - 1) as f64,
                    ];
                    grid.uv.push(uv);
                    grid.p.push(self.eval(uv));
                }
            }
            self.grid = Some(grid);
        }
        let Some(grid) = &self.grid else {
            return (self.lo, f64::INFINITY);
        };
        let mut best: [(f64, usize); 4] = [(f64::INFINITY, 0); 4];
        for (k, p) in grid.p.iter().enumerate() {
            let d = p.distance_squared(x);
            if d < best[3].0 {
                best[3] = (d, k);
                best.sort_by(|a, b| a.0.total_cmp(&b.0));
            }
        }
        let mut out = (self.lo, f64::INFINITY);
        for &(d, k) in &best {
            if d.is_finite() {
                let r = self.project(x, grid.uv[k]);
                if r.1 < out.1 {
                    out = r;
                }
            }
        }
        out
    }
}

impl Curve {
    /// The period of a closed curve (its parameter wraps).
    pub(super) fn period(&self) -> Option<f64> {
        match self {
            Curve::Conic { .. } => Some(TAU),
            Curve::Spline(s) => s.period,
            Curve::Polyline(p) => {
                let closed = p.len() > 2 && p[0].distance(p[p.len() - 1]) <= 1e-9 * bbox_diagonal(p);
                closed.then(|| (p.len() - 1) as f64)
            }
            Curve::Line { .. } => None,
        }
    }

    pub(super) fn point(&self, t: f64) -> DVec3 {
        match self {
            Curve::Line { origin, dir } => *origin + *dir * t,
            Curve::Conic { center, x, y, a, b } => *center + *x * (a * t.cos()) + *y * (b * t.sin()),
            Curve::Spline(s) => s.point(t),
            Curve::Polyline(p) => {
                let n = (p.len() - 1) as f64;
                let t = match self.period() {
                    Some(per) => t.rem_euclid(per),
                    None => t.clamp(0.0, n),
                };
                let i = (t.floor().max(0.0) as usize).min(p.len() - 2);
                let f = (t - i as f64).clamp(0.0, 1.0);
                p[i].lerp(p[i + 1], f)
            }
        }
    }

    /// The parameter of the curve's point closest to x; at a closed curve's seam, its start, unless
    /// `prefer_end`.
    pub(super) fn param_of(&self, x: DVec3, prefer_end: bool) -> f64 {
        match self {
            Curve::Line { origin, dir } => (x - *origin).dot(*dir) / dir.length_squared(),
            Curve::Conic {
                center,
                x: ex,
                y: ey,
                a,
                b,
            } => {
                let r = x - *center;
                (r.dot(*ey) / b).atan2(r.dot(*ex) / a).rem_euclid(TAU)
            }
            Curve::Polyline(p) => {
                let mut best = (f64::INFINITY, 0.0);
                for (i, w) in p.windows(2).enumerate() {
                    let e = w[1] - w[0];
                    let s = if e.length_squared() > 0.0 {
                        ((x - w[0]).dot(e) / e.length_squared()).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let d = w[0].lerp(w[1], s).distance_squared(x);
                    if d < best.0 || (prefer_end && d <= best.0) {
                        best = (d, i as f64 + s);
                    }
                }
                best.1
            }
            Curve::Spline(s) => {
                let (lo, hi) = s.range();
                let tol = 1e-9 * bbox_diagonal(&s.ctrl);
                let (dlo, dhi) = (s.point(lo).distance(x), s.point(hi).distance(x));
                if dhi <= tol && (prefer_end || dlo > tol) {
                    return hi;
                }
                if dlo <= tol {
                    return lo;
                }
                let spans = s.knots.windows(2).filter(|w| w[1] > w[0]).count();
                let n = (spans * 8 * s.degree).clamp(32, 4096);
                let at = |k: usize| lo + (hi - lo) * k as f64 / n as f64;
                let (mut best, mut kbest) = (f64::INFINITY, 0);
                for k in 0..=n {
                    let d = s.point(at(k)).distance_squared(x);
                    if d < best {
                        (best, kbest) = (d, k);
                    }
                }
                let (mut a, mut b) = (at(kbest.saturating_sub(1)), at((kbest + 1).min(n)));
                let g = 0.5 * (5f64.sqrt() - 1.0);
                let f = |t: f64| s.point(t).distance_squared(x);
                let (mut m1, mut m2) = (b - g * (b - a), a + g * (b - a));
                let (mut f1, mut f2) = (f(m1), f(m2));
                for _ in 0..80 {
                    if b - a <= 1e-15 * (hi - lo) {
                        break;
                    }
                    if f1 < f2 {
                        b = m2;
                        (m2, f2) = (m1, f1);
                        m1 = b - g * (b - a);
                        f1 = f(m1);
                    } else {
                        a = m1;
                        (m1, f1) = (m2, f2);
                        m2 = a + g * (b - a);
                        f2 = f(m2);
                    }
                }
                0.5 * (a + b)
            }
        }
    }

    /// Parameters from t0 to t1 (either way) that sample the curve well enough to start from: every knot or
    /// polyline vertex between, and a few points per piece.
    pub(super) fn initial_params(&self, t0: f64, t1: f64) -> Vec<f64> {
        let (a, b) = (t0.min(t1), t0.max(t1));
        let mut breaks = vec![a, b];
        let per_piece = match self {
            Curve::Line { .. } => {
                breaks.extend((1..4).map(|k| a + (b - a) * k as f64 / 4.0));
                1
            }
            Curve::Conic { .. } => {
                let n = ((b - a) / (TAU / 32.0)).ceil().clamp(2.0, 64.0) as usize;
                breaks.extend((1..n).map(|k| a + (b - a) * k as f64 / n as f64));
                1
            }
            Curve::Polyline(p) => {
                let first = a.ceil();
                let n = ((b - first).floor().max(0.0) as usize).min(4 * p.len() + 4);
                breaks.extend((0..=n).map(|k| first + k as f64).filter(|&t| t > a && t < b));
                1
            }
            Curve::Spline(s) => {
                let (lo, hi) = s.range();
                let shifts: Vec<f64> = match s.period {
                    Some(per) => (-2..=2).map(|k| k as f64 * per).collect(),
                    None => vec![0.0],
                };
                for sh in shifts {
                    for w in s.knots.windows(2) {
                        let k = w[1] + sh;
                        if w[1] > w[0] && w[1] > lo && w[1] < hi && k > a && k < b {
                            breaks.push(k);
                        }
                    }
                }
                (2 * s.degree).clamp(2, 16)
            }
        };
        breaks.sort_by(f64::total_cmp);
        breaks.dedup_by(|x, y| (*x - *y).abs() <= 1e-14 * (1.0 + y.abs()));
        let mut out = Vec::with_capacity(breaks.len() * per_piece + 1);
        for w in breaks.windows(2).take(4096) {
            for k in 0..per_piece {
                out.push(w[0] + (w[1] - w[0]) * k as f64 / per_piece as f64);
            }
        }
        out.push(b);
        if t1 < t0 {
            out.reverse();
        }
        out
    }
}
