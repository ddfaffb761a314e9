//! Exact geometry of CAD input: rational B-spline (NURBS) surfaces, their trimming loops in the parameter
//! domain, evaluation with derivatives, closest points (Newton), principal curvatures, and tessellation.
//!
//! Conventions:
//! - The domain of a surface is `knots[degree] ..= knots[count]` in each direction (clamped or unclamped knot
//!   vectors). Parameters outside it are clamped onto it; a NaN parameter gives a NaN result. On a knot the
//!   span to the right is used, except at the end of the domain, where the last non-empty span closes.
//! - The methods of [`NurbsSurface`] assume [`NurbsSurface::validate`] passed (they may panic on inconsistent
//!   counts); `validate` itself never panics.
//! - Curvatures are positive where the surface bends towards the normal (a sphere with outward normals has
//!   k1 = k2 = -1/R), as in the rest of the crate.
//!
//! Tessellation ([`TrimmedSurface::tessellate`]) samples the parameter domain with a grid sized per knot cell
//! from second-derivative bounds, triangulates the trimmed region with a constrained Delaunay triangulation
//! (spade) whose constraints are the trimming loops (graded towards them by quadtrees), refines the triangles
//! that fail the chord bound and checks every triangle a posteriori; see there for what is guaranteed.

use crate::geom::{sym2_eigen, DVec3};
use glam::DVec4;
use rayon::prelude::*;
use spade::{ConstrainedDelaunayTriangulation, HasPosition, Point2, Triangulation};

/// A tensor-product rational B-spline surface: control points `ctrl[i * count_v + j]` (i along u, j along v),
/// optional weights (None: polynomial, all weights 1), and clamped or unclamped knot vectors of length
/// count + degree + 1 in each direction.
#[derive(Clone, Debug, PartialEq)]
pub struct NurbsSurface {
    pub degree_u: usize,
    pub degree_v: usize,
    pub count_u: usize,
    pub count_v: usize,
    pub knots_u: Vec<f64>,
    pub knots_v: Vec<f64>,
    pub ctrl: Vec<DVec3>,
    pub weights: Option<Vec<f64>>,
}

/// A closed loop in the parameter domain (u, v), as a polyline (first point not repeated at the end).
pub type UvLoop = Vec<[f64; 2]>;

/// A NURBS surface restricted to the region inside its outer loops and outside its inner loops (in the
/// parameter domain; even-odd over all loops). No loops at all: the whole domain.
#[derive(Clone, Debug, PartialEq)]
pub struct TrimmedSurface {
    pub surface: NurbsSurface,
    pub outer: Vec<UvLoop>,
    pub inner: Vec<UvLoop>,
    /// The face's normal is -(S_u x S_v) rather than S_u x S_v (STEP's same_sense = false, or a reversed face).
    pub reversed: bool,
}

/// The highest degree supported (in each direction of a surface, and of a curve). `validate` refuses more.
pub const MAX_DEGREE: usize = 31;

/// The most triangles [`TrimmedSurface::tessellate`] makes (about; the refinement stops once past it). A face
/// whose chord would need more is tessellated coarser, uniformly, and [`Tessellation::chord`] says how coarse.
pub const MAX_TRIANGLES: usize = 2_000_000;

/// Basis arrays on the stack: degrees below 8 use the small ones.
const SMALL: usize = 8;
const BIG: usize = MAX_DEGREE + 1;

/// A point of a surface with its first and second partial derivatives (of the rational surface).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Derivatives {
    /// S(u, v).
    pub point: DVec3,
    /// dS/du.
    pub du: DVec3,
    /// dS/dv.
    pub dv: DVec3,
    /// d2S/du2.
    pub duu: DVec3,
    /// d2S/dudv.
    pub duv: DVec3,
    /// d2S/dv2.
    pub dvv: DVec3,
}

/// The differential geometry of a surface at a point, on the side of its face normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalGeometry {
    /// S(u, v).
    pub point: DVec3,
    /// Unit normal: S_u x S_v normalised, negated when the face is reversed.
    pub normal: DVec3,
    /// Principal curvatures, k1 <= k2, positive where the surface bends towards `normal`.
    pub k1: f64,
    pub k2: f64,
    /// Unit principal directions of k1 and k2 (tangent; (d1, d2, normal) is right-handed).
    pub d1: DVec3,
    pub d2: DVec3,
    /// False at a degenerate point of the parametrisation (a pole, a collapsed edge: S_u x S_v ~ 0, or within
    /// 1e-4 of it relative to |S_u| |S_v| or between |S_u| and |S_v| scaled by the domain). Then `point` is exact
    /// and `normal` the limit of the normal towards the domain's centre, but the curvatures and directions are
    /// those of the nearest regular point that way (a step of 1e-4 to 1e-2 of the domain).
    pub regular: bool,
}

/// The result of [`NurbsSurface::closest_point`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Closest {
    /// The parameters of the closest point (in the domain).
    pub uv: [f64; 2],
    /// S(uv).
    pub point: DVec3,
    /// |x - point|.
    pub distance: f64,
    /// Newton's step fell below 1e-13 of the patch size (or the point is at a corner of the domain with the
    /// gradient pointing out, or no step could decrease the distance at round-off level).
    pub converged: bool,
}

/// A triangle mesh of a trimmed face: positions on the surface, their parameters and triangles wound so
/// that their normals agree with the face normal.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tessellation {
    /// Vertex positions, on the surface: `positions[i] = S(uv[i])`.
    pub positions: Vec<DVec3>,
    /// Vertex parameters.
    pub uv: Vec<[f64; 2]>,
    /// Vertex indices; the normal (b - a) x (c - a) points to the face normal's side.
    pub triangles: Vec<[u32; 3]>,
    /// The chord error the mesh is built for: the one requested, or the larger one the size cap
    /// ([`MAX_TRIANGLES`]) allowed.
    pub chord: f64,
}

// ---------------------------------------------------------------------------------------------------------
// B-spline basis functions (The NURBS Book, A2.1-A2.3).

/// The knot span s in [p, n - 1] with knots[s] <= t < knots[s + 1]; at (and beyond) the end of the domain the
/// last non-empty span. `n` is the number of control points. NaN gives some span (and NaN values later).
#[inline]
fn find_span(knots: &[f64], p: usize, n: usize, t: f64) -> usize {
    if !(t < knots[n]) {
        let mut s = n - 1;
        while s > p && !(knots[s] < knots[s + 1]) {
            s -= 1;
        }
        return s;
    }
    if !(t > knots[p]) {
        let mut s = p;
        while s + 1 < n && !(knots[s + 1] > knots[p]) {
            s += 1;
        }
        return s;
    }
    let (mut lo, mut hi) = (p, n);
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if t < knots[mid] {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    lo
}

/// `t` clamped to [lo, hi]; NaN stays NaN.
#[inline]
fn clamp_nan(t: f64, lo: f64, hi: f64) -> f64 {
    if t < lo {
        lo
    } else if t > hi {
        hi
    } else {
        t
    }
}

/// The p + 1 basis functions of degree p non-zero on span s, at t (A2.2).
#[inline]
fn basis_values<const N: usize>(knots: &[f64], s: usize, p: usize, t: f64) -> [f64; N] {
    let mut left = [0.0; N];
    let mut right = [0.0; N];
    let mut n = [0.0; N];
    n[0] = 1.0;
    for j in 1..=p {
        left[j] = t - knots[s + 1 - j];
        right[j] = knots[s + j] - t;
        let mut saved = 0.0;
        for r in 0..j {
            let temp = n[r] / (right[r + 1] + left[j - r]);
            n[r] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        n[j] = saved;
    }
    n
}

/// 1 / (t_{s+r} - t_{s+r-k}) for r = 1..=k: the knot differences of the derivatives of degree k on span s.
#[inline]
fn inverse_differences<const N: usize>(knots: &[f64], s: usize, k: usize) -> [f64; N] {
    let mut inv = [0.0; N];
    for r in 1..=k {
        inv[r] = 1.0 / (knots[s + r] - knots[s + r - k]);
    }
    inv
}

/// Derivatives of the degree-k functions N_{s-k+r,k}, r = 0..=k, from the degree k - 1 values (or derivatives)
/// `lower` (indexed the same way for degree k - 1): N' = k (N_{i,k-1} / (t_{i+k} - t_i) - N_{i+1,k-1} / ...);
/// `inv` from [`inverse_differences`] (both terms share them).
#[inline]
fn derive_level<const N: usize>(k: usize, lower: &[f64; N], inv: &[f64; N]) -> [f64; N] {
    let mut out = [0.0; N];
    let kf = k as f64;
    for r in 0..=k {
        let mut d = 0.0;
        if r >= 1 {
            d += lower[r - 1] * inv[r];
        }
        if r < k {
            d -= lower[r] * inv[r + 1];
        }
        out[r] = kf * d;
    }
    out
}

/// Values, first and second derivatives of the p + 1 basis functions non-zero on span s, at t (as A2.3, by
/// keeping the degree p - 1 and p - 2 values of the Cox-de Boor triangle).
#[inline]
fn basis_ders<const N: usize>(knots: &[f64], s: usize, p: usize, t: f64) -> [[f64; N]; 3] {
    let mut left = [0.0; N];
    let mut right = [0.0; N];
    let mut n = [0.0; N];
    let mut lower1 = [0.0; N];
    let mut lower2 = [0.0; N];
    n[0] = 1.0;
    for j in 1..=p {
        if j + 1 == p {
            lower2 = n;
        }
        if j == p {
            lower1 = n;
        }
        left[j] = t - knots[s + 1 - j];
        right[j] = knots[s + j] - t;
        let mut saved = 0.0;
        for r in 0..j {
            let temp = n[r] / (right[r + 1] + left[j - r]);
            n[r] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        n[j] = saved;
    }
    if p == 0 {
        return [n, [0.0; N], [0.0; N]];
    }
    let inv_p = inverse_differences::<N>(knots, s, p);
    let d1 = derive_level(p, &lower1, &inv_p);
    let d2 = if p >= 2 {
        let lower_d1 = derive_level(p - 1, &lower2, &inverse_differences::<N>(knots, s, p - 1));
        derive_level(p, &lower_d1, &inv_p)
    } else {
        [0.0; N]
    };
    [n, d1, d2]
}

/// Checks a knot vector for `count` control points of degree `degree`; `what` names it in messages.
fn check_knots(what: &str, degree: usize, count: usize, knots: &[f64]) -> Result<(), String> {
    if degree == 0 {
        return Err(format!("{what}: degree 0 is not supported"));
    }
    if degree > MAX_DEGREE {
        return Err(format!(
            "{what}: degree {degree} exceeds the supported maximum {MAX_DEGREE}"
        ));
    }
    if count < degree + 1 {
        return Err(format!(
            "{what}: {count} control points are too few for degree {degree} (at least {})",
            degree + 1
        ));
    }
    let expected = count
        .checked_add(degree + 1)
        .ok_or_else(|| format!("{what}: count overflows"))?;
    if knots.len() != expected {
        return Err(format!(
            "{what}: {} knots, expected {expected} (count {count} + degree {degree} + 1)",
            knots.len()
        ));
    }
    if let Some(i) = knots.iter().position(|k| !k.is_finite()) {
        return Err(format!("{what}: knot {i} is not finite ({})", knots[i]));
    }
    if let Some(i) = knots.windows(2).position(|w| !(w[0] <= w[1])) {
        return Err(format!(
            "{what}: knots decrease at {} ({} > {})",
            i + 1,
            knots[i],
            knots[i + 1]
        ));
    }
    let mut run = 1;
    for i in 1..knots.len() {
        run = if knots[i] == knots[i - 1] { run + 1 } else { 1 };
        if run > degree + 1 {
            return Err(format!(
                "{what}: knot {} has multiplicity above degree + 1 = {}",
                knots[i],
                degree + 1
            ));
        }
    }
    if !(knots[degree] < knots[count]) {
        return Err(format!("{what}: empty domain [{}, {}]", knots[degree], knots[count]));
    }
    Ok(())
}

fn check_weights(what: &str, weights: Option<&[f64]>, count: usize) -> Result<(), String> {
    if let Some(w) = weights {
        if w.len() != count {
            return Err(format!("{what}: {} weights for {count} control points", w.len()));
        }
        if let Some(i) = w.iter().position(|w| !(w.is_finite() && *w > 0.0)) {
            return Err(format!(
                "{what}: weight {i} is {} (weights must be positive and finite)",
                w[i]
            ));
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------------------
// Surfaces.

impl NurbsSurface {
    /// The parameter domain `([u0, u1], [v0, v1]) = ([knots_u[degree_u], knots_u[count_u]], same in v)`.
    pub fn domain(&self) -> ([f64; 2], [f64; 2]) {
        (
            [self.knots_u[self.degree_u], self.knots_u[self.count_u]],
            [self.knots_v[self.degree_v], self.knots_v[self.count_v]],
        )
    }

    /// Checks the counts, the knot vectors (lengths, finite, non-decreasing, multiplicities at most
    /// degree + 1, a non-empty domain), the weights (count, positive, finite) and the control points
    /// (count, finite). Degrees from 1 to [`MAX_DEGREE`]. Never panics.
    pub fn validate(&self) -> Result<(), String> {
        check_knots("u", self.degree_u, self.count_u, &self.knots_u)?;
        check_knots("v", self.degree_v, self.count_v, &self.knots_v)?;
        let n = self
            .count_u
            .checked_mul(self.count_v)
            .ok_or_else(|| "the number of control points overflows".to_string())?;
        if self.ctrl.len() != n {
            return Err(format!(
                "{} control points, expected {n} ({} x {})",
                self.ctrl.len(),
                self.count_u,
                self.count_v
            ));
        }
        if let Some(i) = self.ctrl.iter().position(|p| !p.is_finite()) {
            return Err(format!("control point {i} is not finite ({})", self.ctrl[i]));
        }
        check_weights("surface", self.weights.as_deref(), n)
    }

    /// The bounding box (min, max) of the control points; it contains the surface.
    pub fn control_bounds(&self) -> (DVec3, DVec3) {
        let mut lo = DVec3::INFINITY;
        let mut hi = DVec3::NEG_INFINITY;
        for p in &self.ctrl {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        (lo, hi)
    }

    #[inline]
    fn spans(&self, u: f64, v: f64) -> (usize, usize, f64, f64) {
        let ([u0, u1], [v0, v1]) = self.domain();
        let u = clamp_nan(u, u0, u1);
        let v = clamp_nan(v, v0, v1);
        let su = find_span(&self.knots_u, self.degree_u, self.count_u, u);
        let sv = find_span(&self.knots_v, self.degree_v, self.count_v, v);
        (su, sv, u, v)
    }

    /// The homogeneous control point k: (w P, w).
    #[inline]
    fn pw(&self, k: usize) -> DVec4 {
        match &self.weights {
            Some(w) => (self.ctrl[k] * w[k]).extend(w[k]),
            None => self.ctrl[k].extend(1.0),
        }
    }

    /// The surface point at (u, v) (clamped to the domain).
    pub fn eval(&self, u: f64, v: f64) -> DVec3 {
        let (su, sv, u, v) = self.spans(u, v);
        self.eval_in(su, sv, u, v)
    }

    /// The point, evaluated with the polynomial pieces of knot spans (su, sv) (also at their closing ends).
    #[inline]
    fn eval_in(&self, su: usize, sv: usize, u: f64, v: f64) -> DVec3 {
        if self.degree_u.max(self.degree_v) < SMALL {
            self.eval_in_n::<SMALL>(su, sv, u, v)
        } else {
            self.eval_in_n::<BIG>(su, sv, u, v)
        }
    }

    fn eval_in_n<const N: usize>(&self, su: usize, sv: usize, u: f64, v: f64) -> DVec3 {
        let (pu, pv) = (self.degree_u, self.degree_v);
        let nu = basis_values::<N>(&self.knots_u, su, pu, u);
        let nv = basis_values::<N>(&self.knots_v, sv, pv, v);
        let mut a = DVec4::ZERO;
        for r in 0..=pu {
            let row = (su - pu + r) * self.count_v + (sv - pv);
            let mut t = DVec4::ZERO;
            for s in 0..=pv {
                t += nv[s] * self.pw(row + s);
            }
            a += nu[r] * t;
        }
        a.truncate() / a.w
    }

    /// The point and its first and second partial derivatives at (u, v) (clamped to the domain): the
    /// homogeneous surface and its derivatives, then the quotient rule (The NURBS Book, A3.6 and A4.4).
    pub fn derivatives(&self, u: f64, v: f64) -> Derivatives {
        let (su, sv, u, v) = self.spans(u, v);
        self.derivatives_in(su, sv, u, v)
    }

    /// [`Self::derivatives`] with the polynomial pieces of knot spans (su, sv).
    #[inline]
    fn derivatives_in(&self, su: usize, sv: usize, u: f64, v: f64) -> Derivatives {
        let a = if self.degree_u.max(self.degree_v) < SMALL {
            self.homogeneous_ders::<SMALL>(su, sv, u, v)
        } else {
            self.homogeneous_ders::<BIG>(su, sv, u, v)
        };
        let [a, au, av, auu, auv, avv] = a;
        let inv = 1.0 / a.w;
        let point = a.truncate() * inv;
        let du = (au.truncate() - au.w * point) * inv;
        let dv = (av.truncate() - av.w * point) * inv;
        let duu = (auu.truncate() - 2.0 * au.w * du - auu.w * point) * inv;
        let duv = (auv.truncate() - au.w * dv - av.w * du - auv.w * point) * inv;
        let dvv = (avv.truncate() - 2.0 * av.w * dv - avv.w * point) * inv;
        Derivatives {
            point,
            du,
            dv,
            duu,
            duv,
            dvv,
        }
    }

    /// The homogeneous surface A (w S, w) and A_u, A_v, A_uu, A_uv, A_vv.
    #[inline]
    fn homogeneous_ders<const N: usize>(&self, su: usize, sv: usize, u: f64, v: f64) -> [DVec4; 6] {
        let nu = basis_ders::<N>(&self.knots_u, su, self.degree_u, u);
        let nv = basis_ders::<N>(&self.knots_v, sv, self.degree_v, v);
        match &self.weights {
            Some(w) => self.contract(su, sv, &nu, &nv, |k| (self.ctrl[k] * w[k]).extend(w[k])),
            None => self.contract(su, sv, &nu, &nv, |k| self.ctrl[k].extend(1.0)),
        }
    }

    #[inline(always)]
    fn contract<const N: usize>(
        &self,
        su: usize,
        sv: usize,
        nu: &[[f64; N]; 3],
        nv: &[[f64; N]; 3],
        pw: impl Fn(usize) -> DVec4,
    ) -> [DVec4; 6] {
        let (pu, pv) = (self.degree_u, self.degree_v);
        let mut a = [DVec4::ZERO; 6];
        for r in 0..=pu {
            let row = (su - pu + r) * self.count_v + (sv - pv);
            let (mut t0, mut t1, mut t2) = (DVec4::ZERO, DVec4::ZERO, DVec4::ZERO);
            for s in 0..=pv {
                let q = pw(row + s);
                t0 += nv[0][s] * q;
                t1 += nv[1][s] * q;
                t2 += nv[2][s] * q;
            }
            a[0] += nu[0][r] * t0;
            a[1] += nu[1][r] * t0;
            a[2] += nu[0][r] * t1;
            a[3] += nu[2][r] * t0;
            a[4] += nu[1][r] * t1;
            a[5] += nu[0][r] * t2;
        }
        a
    }

    /// Normal, principal curvatures and directions at (u, v) from the first and second fundamental forms, on
    /// the side of S_u x S_v (or of its opposite when `reversed`). At a degenerate point of the
    /// parametrisation (|S_u x S_v| ~ 0: a pole) the values of a nearby regular point, flagged `regular:
    /// false`; None when no regular point is found nearby or the input is not finite.
    pub fn geometry_at(&self, u: f64, v: f64, reversed: bool) -> Option<LocalGeometry> {
        let ([u0, u1], [v0, v1]) = self.domain();
        let (wu, wv) = (u1 - u0, v1 - v0);
        let d = self.derivatives(u, v);
        if !d.point.is_finite() {
            return None;
        }
        if let Some(g) = shape(&d, reversed, wu, wv) {
            return Some(g);
        }
        // Degenerate: the normal is the limit of S_u x S_v towards the domain's centre (to first order:
        // c(t) = c + t c', c' = S_u' x S_v + S_u x S_v' along the direction (a, b)); the curvatures and
        // directions are those of the nearest regular point on that way.
        let (u, v) = (clamp_nan(u, u0, u1), clamp_nan(v, v0, v1));
        let (cu, cv) = (0.5 * (u0 + u1), 0.5 * (v0 + v1));
        let a = if cu >= u { wu } else { -wu };
        let b = if cv >= v { wv } else { -wv };
        let c0 = d.du.cross(d.dv);
        let c1 = (d.duu * a + d.duv * b).cross(d.dv) + d.du.cross(d.duv * a + d.dvv * b);
        let c = c0 + 1e-8 * c1;
        let limit = if reversed { -c.normalize() } else { c.normalize() };
        for e in [1e-4, 3e-4, 1e-3, 3e-3, 1e-2] {
            let dn = self.derivatives(u + e * a, v + e * b);
            if let Some(mut g) = shape(&dn, reversed, wu, wv) {
                g.point = d.point;
                g.regular = false;
                if limit.is_finite() {
                    g.normal = limit;
                    g.d1 = (g.d1 - limit * g.d1.dot(limit)).normalize();
                    g.d2 = limit.cross(g.d1);
                }
                return Some(g);
            }
        }
        None
    }

    /// The closest point to `x` near the parameters `start` (clamped to the domain): Newton's method on the
    /// squared distance (exact Hessian with the second derivatives; Gauss-Newton when it is not positive
    /// definite), bound-constrained to the domain (a variable at a bound with the gradient pointing out is held
    /// there), with a backtracking line search. Local: it finds the minimum of the basin `start` lies in.
    pub fn closest_point(&self, x: DVec3, start: [f64; 2]) -> Closest {
        let ([u0, u1], [v0, v1]) = self.domain();
        let lo = [u0, v0];
        let hi = [u1, v1];
        let mut uv = [0, 1].map(|k| {
            if start[k].is_nan() {
                0.5 * (lo[k] + hi[k])
            } else {
                clamp_nan(start[k], lo[k], hi[k])
            }
        });
        let mut d = self.derivatives(uv[0], uv[1]);
        let mut r = d.point - x;
        let mut f = r.length_squared();
        let mut converged = false;
        for _ in 0..60 {
            if !f.is_finite() {
                break;
            }
            let g = [r.dot(d.du), r.dot(d.dv)];
            let juu = d.du.length_squared();
            let juv = d.du.dot(d.dv);
            let jvv = d.dv.length_squared();
            let huu = juu + r.dot(d.duu);
            let huv = juv + r.dot(d.duv);
            let hvv = jvv + r.dot(d.dvv);
            let free = [0, 1].map(|k| !((uv[k] <= lo[k] && g[k] > 0.0) || (uv[k] >= hi[k] && g[k] < 0.0)));
            let tiny = 1e-14 * (juu * (u1 - u0) * (u1 - u0) + jvv * (v1 - v0) * (v1 - v0)).max(f64::MIN_POSITIVE);
            let step = match free {
                [true, true] => {
                    let det = huu * hvv - huv * huv;
                    if huu > 0.0 && det > 0.0 {
                        [-(hvv * g[0] - huv * g[1]) / det, -(huu * g[1] - huv * g[0]) / det]
                    } else {
                        // Gauss-Newton, slightly damped (singular at poles).
                        let (a, c) = (juu + tiny, jvv + tiny);
                        let det = a * c - juv * juv;
                        [-(c * g[0] - juv * g[1]) / det, -(a * g[1] - juv * g[0]) / det]
                    }
                }
                [true, false] => [-g[0] / if huu > 0.0 { huu } else { juu + tiny }, 0.0],
                [false, true] => [0.0, -g[1] / if hvv > 0.0 { hvv } else { jvv + tiny }],
                [false, false] => {
                    converged = true;
                    break;
                }
            };
            if !(step[0].is_finite() && step[1].is_finite()) {
                break;
            }
            let len = (d.du.length() * (u1 - u0)).max(d.dv.length() * (v1 - v0));
            let scale = len + r.length();
            let predicted = (d.du * step[0] + d.dv * step[1]).length();
            if predicted <= 1e-13 * scale {
                converged = true;
                break;
            }
            // Backtracking line search on the projected step; a small step is Newton's final, quadratically
            // convergent one, taken as it is (the squared distance cannot resolve its decrease).
            let final_step = predicted <= 1e-6 * scale;
            let mut t = 1.0;
            let mut accepted = false;
            for _ in 0..40 {
                let trial = [0, 1].map(|k| clamp_nan(uv[k] + t * step[k], lo[k], hi[k]));
                if trial == uv {
                    break;
                }
                let dt = self.derivatives(trial[0], trial[1]);
                let rt = dt.point - x;
                let ft = rt.length_squared();
                if ft <= f || final_step {
                    uv = trial;
                    d = dt;
                    r = rt;
                    f = ft;
                    accepted = true;
                    break;
                }
                t *= 0.5;
            }
            if !accepted {
                // No decrease: at the minimum to round-off, or stuck against a bound.
                converged = predicted <= 1e-8 * scale;
                break;
            }
        }
        Closest {
            uv,
            point: d.point,
            distance: f.sqrt(),
            converged,
        }
    }
}

/// Normal, principal curvatures and directions from the derivatives; None when the parametrisation is
/// degenerate there (or the derivatives are not finite). `wu`, `wv`: the domain's widths (for scale).
fn shape(d: &Derivatives, reversed: bool, wu: f64, wv: f64) -> Option<LocalGeometry> {
    let c = d.du.cross(d.dv);
    let (lu, lv) = (d.du.length(), d.dv.length());
    let nc = c.length();
    let (su, sv) = (lu * wu, lv * wv);
    // Regular: the tangents are far from parallel and neither is negligible against the other (scaled by the
    // domain widths): near a pole the second fundamental form loses its digits as |S_u| -> 0.
    // The curvatures lose about 1e-16 / ratio^2 of their digits: below 1e-4, the point counts as degenerate.
    let finite = nc.is_finite() && d.duu.is_finite() && d.duv.is_finite() && d.dvv.is_finite();
    let regular = nc > 1e-4 * lu * lv && su.min(sv) > 1e-4 * su.max(sv);
    if !(finite && regular) {
        return None;
    }
    let normal = if reversed { -c / nc } else { c / nc };
    let e1 = d.du / lu;
    let e2 = normal.cross(e1);
    // Tangent coordinates of S_u and S_v in (e1, e2): J = [[a, b], [0, cc]].
    let a = lu;
    let b = d.dv.dot(e1);
    let cc = d.dv.dot(e2);
    let l = d.duu.dot(normal);
    let m = d.duv.dot(normal);
    let n = d.dvv.dot(normal);
    // Shape operator in the orthonormal frame: W = J^-T II J^-1, J^-1 = [[1/a, -b/(a cc)], [0, 1/cc]].
    let (i00, i01, i11) = (1.0 / a, -b / (a * cc), 1.0 / cc);
    // II J^-1 = [[l i00, l i01 + m i11], [m i00, m i01 + n i11]]; W = J^-T (II J^-1), J^-T = [[i00, 0], [i01, i11]]
    // (symmetric: its lower left entry equals w01).
    let x00 = l * i00;
    let x01 = l * i01 + m * i11;
    let x11 = m * i01 + n * i11;
    let w00 = i00 * x00;
    let w01 = i00 * x01;
    let w11 = i01 * x01 + i11 * x11;
    let (k1, k2, (cx, cy)) = sym2_eigen(w00, w01, w11);
    let d1 = (e1 * cx + e2 * cy).normalize();
    let d2 = normal.cross(d1);
    if !(k1.is_finite() && k2.is_finite() && d1.is_finite()) {
        return None;
    }
    Some(LocalGeometry {
        point: d.point,
        normal,
        k1,
        k2,
        d1,
        d2,
        regular: true,
    })
}

// ---------------------------------------------------------------------------------------------------------
// Curves.

/// Checks a B-spline or NURBS curve (as for surfaces: degree 1 to [`MAX_DEGREE`], knots, weights, finite
/// control points). Never panics.
pub fn validate_curve(degree: usize, knots: &[f64], ctrl: &[DVec3], weights: Option<&[f64]>) -> Result<(), String> {
    check_knots("curve", degree, ctrl.len(), knots)?;
    if let Some(i) = ctrl.iter().position(|p| !p.is_finite()) {
        return Err(format!("curve: control point {i} is not finite ({})", ctrl[i]));
    }
    check_weights("curve", weights, ctrl.len())
}

/// The point at `t` (clamped to the domain `knots[degree] ..= knots[ctrl.len()]`) of the B-spline curve (NURBS
/// with `weights`). NaN when the curve is inconsistent (see [`validate_curve`]); never panics.
pub fn nurbs_curve_point(degree: usize, knots: &[f64], ctrl: &[DVec3], weights: Option<&[f64]>, t: f64) -> DVec3 {
    let n = ctrl.len();
    if degree == 0
        || degree > MAX_DEGREE
        || n < degree + 1
        || knots.len() != n + degree + 1
        || weights.is_some_and(|w| w.len() != n)
        || !(knots[degree] < knots[n])
    {
        return DVec3::NAN;
    }
    let t = clamp_nan(t, knots[degree], knots[n]);
    let s = find_span(knots, degree, n, t);
    let b = if degree < SMALL {
        curve_point_n::<SMALL>(degree, knots, ctrl, weights, s, t)
    } else {
        curve_point_n::<BIG>(degree, knots, ctrl, weights, s, t)
    };
    b.truncate() / b.w
}

fn curve_point_n<const N: usize>(
    degree: usize,
    knots: &[f64],
    ctrl: &[DVec3],
    weights: Option<&[f64]>,
    s: usize,
    t: f64,
) -> DVec4 {
    let nb = basis_values::<N>(knots, s, degree, t);
    let mut a = DVec4::ZERO;
    for r in 0..=degree {
        let k = s - degree + r;
        let w = weights.map_or(1.0, |w| w[k]);
        a += nb[r] * (ctrl[k] * w).extend(w);
    }
    a
}

/// [`sample_curve_range`] over the whole domain of the curve.
pub fn sample_curve(degree: usize, knots: &[f64], ctrl: &[DVec3], weights: Option<&[f64]>, chord: f64) -> Vec<DVec3> {
    let n = ctrl.len();
    if degree == 0 || degree > MAX_DEGREE || n < degree + 1 || knots.len() != n + degree + 1 {
        return Vec::new();
    }
    sample_curve_range(degree, knots, ctrl, weights, [knots[degree], knots[n]], chord)
}

/// A polyline through points of the curve from `t = range[0]` to `t = range[1]` (either order; clamped to the
/// domain), both ends included, whose segments stay within `chord` of the curve: every knot span in the range
/// is cut into degree + 1 pieces, then pieces are bisected until the curve points at 1/4, 1/2 and 3/4 of a
/// piece lie within `chord` of its segment (at most 40 bisections, at most a million points). A non-positive or
/// NaN chord is taken as 1e-9 of the control points' bounding box. Empty when the curve is inconsistent. The
/// polyline of a closed curve repeats its first point at the end.
pub fn sample_curve_range(
    degree: usize,
    knots: &[f64],
    ctrl: &[DVec3],
    weights: Option<&[f64]>,
    range: [f64; 2],
    chord: f64,
) -> Vec<DVec3> {
    if validate_curve(degree, knots, ctrl, weights).is_err() || !(range[0].is_finite() && range[1].is_finite()) {
        return Vec::new();
    }
    let n = ctrl.len();
    let (lo, hi) = (knots[degree], knots[n]);
    let (a, b) = (clamp_nan(range[0], lo, hi), clamp_nan(range[1], lo, hi));
    let (t0, t1) = (a.min(b), a.max(b));
    let chord = if chord > 0.0 {
        chord
    } else {
        let (mut l, mut h) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        for p in ctrl {
            l = l.min(*p);
            h = h.max(*p);
        }
        1e-9 * (h - l).length().max(f64::MIN_POSITIVE)
    };
    let at = |t: f64| nurbs_curve_point(degree, knots, ctrl, weights, t);
    // Breakpoints: the range's ends and the distinct knots strictly inside it.
    let mut breaks = vec![t0];
    for &k in &knots[degree..=n] {
        if k > t0 && k < t1 && k > *breaks.last().unwrap() {
            breaks.push(k);
        }
    }
    breaks.push(t1);
    let mut out = vec![at(t0)];
    if t1 > t0 {
        const CAP: usize = 1_000_000;
        for w in breaks.windows(2) {
            let pieces = degree + 1;
            for i in 0..pieces {
                let ta = w[0] + (w[1] - w[0]) * i as f64 / pieces as f64;
                let tb = if i + 1 == pieces {
                    w[1]
                } else {
                    w[0] + (w[1] - w[0]) * (i + 1) as f64 / pieces as f64
                };
                let pa = *out.last().unwrap();
                let pb = at(tb);
                subdivide_curve(&at, ta, tb, pa, pb, chord, 40, CAP, &mut out);
            }
        }
    }
    if a > b {
        out.reverse();
    }
    out
}

/// Distance from `p` to the segment [a, b].
fn segment_distance(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let l2 = ab.length_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + t * ab)).length()
}

/// Appends the polyline of the curve from `ta` (point `pa`, already in `out`) to `tb` (point `pb`).
#[allow(clippy::too_many_arguments)]
fn subdivide_curve(
    at: &dyn Fn(f64) -> DVec3,
    ta: f64,
    tb: f64,
    pa: DVec3,
    pb: DVec3,
    chord: f64,
    depth: u32,
    cap: usize,
    out: &mut Vec<DVec3>,
) {
    let tm = 0.5 * (ta + tb);
    let pm = at(tm);
    let q1 = at(0.5 * (ta + tm));
    let q3 = at(0.5 * (tm + tb));
    let dev = segment_distance(pm, pa, pb)
        .max(segment_distance(q1, pa, pb))
        .max(segment_distance(q3, pa, pb));
    if dev <= chord || depth == 0 || out.len() >= cap || !(tm > ta && tm < tb) {
        out.push(pb);
        return;
    }
    subdivide_curve(at, ta, tm, pa, pm, chord, depth - 1, cap, out);
    subdivide_curve(at, tm, tb, pm, pb, chord, depth - 1, cap, out);
}

// ---------------------------------------------------------------------------------------------------------
// Trimmed surfaces.

/// Even-odd rule over polygons (crossings of the ray towards +u).
fn even_odd<'a>(loops: impl IntoIterator<Item = &'a [[f64; 2]]>, p: [f64; 2]) -> bool {
    let mut inside = false;
    for l in loops {
        let n = l.len();
        if n < 3 {
            continue;
        }
        let mut j = n - 1;
        for i in 0..n {
            let (a, b) = (l[i], l[j]);
            if (a[1] > p[1]) != (b[1] > p[1]) {
                let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
                if p[0] < x {
                    inside = !inside;
                }
            }
            j = i;
        }
    }
    inside
}

impl TrimmedSurface {
    /// Whether `uv` lies in the trimmed face: inside the domain (to 1e-12 of its size) and, even-odd over all
    /// loops, inside the outer ones and outside the inner ones. With no outer loop, the domain's boundary is
    /// the outer loop; with no loop at all, the whole domain.
    pub fn contains(&self, uv: [f64; 2]) -> bool {
        let ([u0, u1], [v0, v1]) = self.surface.domain();
        let (tu, tv) = (1e-12 * (u1 - u0), 1e-12 * (v1 - v0));
        if !(uv[0] >= u0 - tu && uv[0] <= u1 + tu && uv[1] >= v0 - tv && uv[1] <= v1 + tv) {
            return false;
        }
        if self.untrimmed() {
            return true;
        }
        let loops = self.outer.iter().chain(&self.inner).map(|l| l.as_slice());
        if self.outer.is_empty() {
            !even_odd(loops, uv)
        } else {
            even_odd(loops, uv)
        }
    }

    /// A triangle mesh of the trimmed face whose chord error (distance from a point of a triangle to the
    /// surface) stays below `chord`, wound so that its normals agree with the face normal (`reversed`
    /// respected). Deterministic.
    ///
    /// How: the second derivatives are sampled in every knot cell ((p + 3) x (q + 3) points, at least 5 x 5, at
    /// most 12 x 12, 4 x 4 beyond 100 000 cells; plus 25%), and each knot span gets uniform grid lines such that
    /// (M_uu h_u^2 + 2 M_uv h_u h_v + M_vv h_v^2) / 8 <= chord in each of its cells (and, where one direction is
    /// refined, the other's edges are at most 4 times longer in space). Untrimmed (no loop, or one along the
    /// domain's boundary): that grid, two triangles a cell. Trimmed: a constrained Delaunay triangulation (spade)
    /// in (u, v) whose constraints are the loops (clamped into the domain, simplified within 5% of the chord,
    /// cut at knot lines and to the grid spacing, graded along each loop to at most
    /// 1.5 between neighbouring pieces), whose points are the grid nodes and, near loop pieces shorter than a
    /// cell, the nodes of a quadtree in the cell graded by the distance to them (so that the mesh grades from
    /// the loops' sampling to the grid), minus nodes within 0.35 of their square from a loop; the regions
    /// between constraints are kept where `contains` holds. Triangles failing the bound are split at the
    /// midpoint of their longest non-constraint edge (in grid spacings).
    ///
    /// Guarantee: for every triangle, with du, dv the extents of its (u, v) bounding box and M the maxima over
    /// the knot cells that box overlaps, (M_uu du^2 + 2 M_uv du dv + M_vv dv^2) / 8 <= chord. Since the
    /// triangle is the linear interpolant of the surface over its (u, v) triangle, this bounds |S(x) - T(x)|
    /// (hence the distance from the triangle to the surface) by chord whenever the sampled maxima bound the
    /// true ones; in addition the deviation at every triangle's centroid and edge midpoints is checked (three
    /// rounds on the grid, then up to twelve on the triangles of a trimmed face) and refined. Triangles
    /// straddling a C0 knot line near a trimming loop rely on that check only. Triangles degenerate in space
    /// (at poles: two corners at the same point; or smaller than 1e-12 of the face) are dropped; vertices are
    /// not shared across seams or poles (weld the mesh for topology).
    ///
    /// Beyond about [`MAX_TRIANGLES`] the grid is coarsened uniformly and [`Tessellation::chord`] reports the
    /// bound reached (at least one grid cell per knot cell is kept); a non-positive or NaN chord asks for the
    /// finest mesh the cap allows. An empty trimmed region gives an empty mesh.
    pub fn tessellate(&self, chord: f64) -> Tessellation {
        let mut t = self.tessellate_all(chord);
        let reversed = self.reversed;
        let positions = &t.positions;
        let (lo, hi) = self.surface.control_bounds();
        let tiny = 1e-12 * (hi - lo).length();
        let keep: Vec<[u32; 3]> = t
            .triangles
            .iter()
            .filter(|tri| !degenerate_in_space(tri.map(|i| positions[i as usize]), tiny))
            .map(|&[a, b, c]| if reversed { [a, c, b] } else { [a, b, c] })
            .collect();
        // Compact the vertices that are still used.
        let mut map = vec![u32::MAX; t.positions.len()];
        for tri in &keep {
            for &i in tri {
                map[i as usize] = 0;
            }
        }
        let mut next = 0u32;
        let (mut positions, mut uv) = (Vec::new(), Vec::new());
        for (i, m) in map.iter_mut().enumerate() {
            if *m == 0 {
                *m = next;
                next += 1;
                positions.push(t.positions[i]);
                uv.push(t.uv[i]);
            }
        }
        t.triangles = keep.into_iter().map(|tri| tri.map(|i| map[i as usize])).collect();
        t.positions = positions;
        t.uv = uv;
        t
    }

    /// The area of the trimmed face: a degree-5 (7-point) quadrature of |S_u x S_v| over the (u, v) triangles
    /// of a tessellation with a chord of 1e-4 of the control points' bounding-box diagonal. Exact up to the
    /// quadrature error of the smooth integrand and of the loops (taken as polylines, followed within 5e-6 of
    /// the diagonal).
    pub fn area(&self) -> f64 {
        let (lo, hi) = self.surface.control_bounds();
        let diag = (hi - lo).length();
        if !(diag > 0.0) {
            return 0.0;
        }
        let t = self.tessellate_all(1e-4 * diag);
        let s = &self.surface;
        let a = (6.0 - 15f64.sqrt()) / 21.0;
        let b = (6.0 + 15f64.sqrt()) / 21.0;
        let wa = (155.0 - 15f64.sqrt()) / 1200.0;
        let wb = (155.0 + 15f64.sqrt()) / 1200.0;
        let rule: [([f64; 3], f64); 7] = [
            ([1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0], 9.0 / 40.0),
            ([a, a, 1.0 - 2.0 * a], wa),
            ([a, 1.0 - 2.0 * a, a], wa),
            ([1.0 - 2.0 * a, a, a], wa),
            ([b, b, 1.0 - 2.0 * b], wb),
            ([b, 1.0 - 2.0 * b, b], wb),
            ([1.0 - 2.0 * b, b, b], wb),
        ];
        t.triangles
            .par_iter()
            .map(|tri| {
                let [p, q, r] = tri.map(|i| t.uv[i as usize]);
                let jac = ((q[0] - p[0]) * (r[1] - p[1]) - (r[0] - p[0]) * (q[1] - p[1])).abs() * 0.5;
                let mut sum = 0.0;
                for (l, w) in rule {
                    let u = l[0] * p[0] + l[1] * q[0] + l[2] * r[0];
                    let v = l[0] * p[1] + l[1] * q[1] + l[2] * r[1];
                    let d = s.derivatives(u, v);
                    sum += w * d.du.cross(d.dv).length();
                }
                sum * jac
            })
            .sum()
    }

    /// Whether the face is its whole surface: no loops, or one outer loop running along the domain's boundary
    /// (every edge on one side of it, the whole domain spanned), as IGES writes an untrimmed surface.
    fn untrimmed(&self) -> bool {
        if !self.inner.is_empty() || self.outer.len() > 1 {
            return false;
        }
        let Some(l) = self.outer.first() else {
            return true;
        };
        let ([u0, u1], [v0, v1]) = self.surface.domain();
        let (eu, ev) = (1e-9 * (u1 - u0).abs().max(1e-300), 1e-9 * (v1 - v0).abs().max(1e-300));
        let sides = |p: &[f64; 2]| {
            [
                (p[0] - u0).abs() <= eu,
                (p[0] - u1).abs() <= eu,
                (p[1] - v0).abs() <= ev,
                (p[1] - v1).abs() <= ev,
            ]
        };
        let along = (0..l.len()).all(|i| {
            let (a, b) = (sides(&l[i]), sides(&l[(i + 1) % l.len()]));
            (0..4).any(|k| a[k] && b[k])
        });
        let span = |k: usize, lo: f64, hi: f64, e: f64| {
            let (a, b) = l.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p[k]), b.max(p[k]))
            });
            (a - lo).abs() <= e && (b - hi).abs() <= e
        };
        l.len() >= 4 && along && span(0, u0, u1, eu) && span(1, v0, v1, ev)
    }

    /// The tessellation with every triangle (also those degenerate in space), wound counter-clockwise in (u, v).
    fn tessellate_all(&self, chord: f64) -> Tessellation {
        let s = &self.surface;
        if s.validate().is_err() {
            return Tessellation {
                chord,
                ..Tessellation::default()
            };
        }
        let cells = Cells::sample(s);
        let mut plan = Plan::new(&cells, chord);
        // A posteriori check of the grid: spans whose cells deviate more than the chord are refined.
        let mut grid = plan.grid(s, &cells);
        for _ in 0..3 {
            if !plan.refine_failing(s, &cells, &grid) {
                break;
            }
            grid = plan.grid(s, &cells);
        }
        let target = plan.chord;
        if self.untrimmed() {
            return grid.into_tessellation(target);
        }
        trimmed(self, &cells, &plan, &grid, target)
    }
}

/// Whether a triangle has (almost) no area in space: twice its area below 1e-12 of its longest edge squared,
/// or its longest edge below `tiny`.
fn degenerate_in_space([a, b, c]: [DVec3; 3], tiny: f64) -> bool {
    let cross = (b - a).cross(c - a).length();
    let longest = (b - a)
        .length_squared()
        .max((c - a).length_squared())
        .max((c - b).length_squared());
    !(cross > 1e-12 * longest) || !(longest > tiny * tiny)
}

/// The knot cells of a surface (non-empty span pairs) with sampled bounds of the second derivatives.
struct Cells {
    /// Breakpoints (the distinct knots of the domain) in u and v.
    bu: Vec<f64>,
    bv: Vec<f64>,
    /// The knot span index of each u interval, v interval.
    spu: Vec<usize>,
    spv: Vec<usize>,
    /// Per cell (i * nv + j): maxima of |S_uu|, |S_uv|, |S_vv|, |S_u|, |S_v| (the first three with a margin).
    muu: Vec<f64>,
    muv: Vec<f64>,
    mvv: Vec<f64>,
    tu: Vec<f64>,
    tv: Vec<f64>,
}

/// Margin on the sampled second-derivative maxima.
const SAFETY: f64 = 1.25;
/// Most edge-length ratio of a grid cell in a direction refined for the chord.
const ASPECT: f64 = 4.0;
/// Rounds of chord refinement of trimmed faces.
const REFINE_ROUNDS: usize = 12;
/// Grid nodes nearer than this (in grid spacings) to a trimming loop are left out.
const NEAR: f64 = 0.35;
/// The deepest subdivision (2^k x 2^k) of a grid cell near a densely sampled trimming loop.
const MAX_LEVEL: u8 = 10;
/// Along a loop, a piece is at most this much longer than its neighbour (after cutting).
const GRADING: f64 = 1.5;
/// A quadtree square is subdivided while a finer piece lies within this many of its sizes.
const REACH: f64 = 2.0;

fn breakpoints(knots: &[f64], p: usize, n: usize) -> (Vec<f64>, Vec<usize>) {
    let mut b = vec![knots[p]];
    let mut spans = Vec::new();
    for s in p..n {
        if knots[s] < knots[s + 1] {
            b.push(knots[s + 1]);
            spans.push(s);
        }
    }
    (b, spans)
}

/// The intervals k of breakpoints `b` (b[k], b[k + 1]) that [lo, hi] overlaps (with positive length; a point
/// on a breakpoint belongs to the interval on its right, the end of the domain to the last one).
fn overlapped(b: &[f64], lo: f64, hi: f64) -> (usize, usize) {
    let m = b.len() - 1;
    let i0 = b[1..].partition_point(|&x| x <= lo).min(m - 1);
    let i1 = b[..m].partition_point(|&x| x < hi).saturating_sub(1).clamp(i0, m - 1);
    (i0, i1)
}

impl Cells {
    fn sample(s: &NurbsSurface) -> Cells {
        let (bu, spu) = breakpoints(&s.knots_u, s.degree_u, s.count_u);
        let (bv, spv) = breakpoints(&s.knots_v, s.degree_v, s.count_v);
        let (mu, mv) = (spu.len(), spv.len());
        // Fewer samples per cell when there are very many cells (then each is small anyway).
        let (lo, hi) = if mu * mv > 100_000 { (3, 4) } else { (5, 12) };
        let ku = (s.degree_u + 3).clamp(lo, hi);
        let kv = (s.degree_v + 3).clamp(lo, hi);
        let per_cell: Vec<[f64; 5]> = (0..mu * mv)
            .into_par_iter()
            .map(|c| {
                let (i, j) = (c / mv, c % mv);
                let mut m = [0.0f64; 5];
                for a in 0..ku {
                    let u = bu[i] + (bu[i + 1] - bu[i]) * a as f64 / (ku - 1) as f64;
                    for b in 0..kv {
                        let v = bv[j] + (bv[j + 1] - bv[j]) * b as f64 / (kv - 1) as f64;
                        let d = s.derivatives_in(spu[i], spv[j], u, v);
                        let vals = [
                            d.duu.length(),
                            d.duv.length(),
                            d.dvv.length(),
                            d.du.length(),
                            d.dv.length(),
                        ];
                        for k in 0..5 {
                            // NaN (a failed evaluation) counts as infinitely curved.
                            m[k] = if vals[k].is_nan() {
                                f64::INFINITY
                            } else {
                                m[k].max(vals[k])
                            };
                        }
                    }
                }
                m
            })
            .collect();
        Cells {
            muu: per_cell.iter().map(|m| SAFETY * m[0]).collect(),
            muv: per_cell.iter().map(|m| SAFETY * m[1]).collect(),
            mvv: per_cell.iter().map(|m| SAFETY * m[2]).collect(),
            tu: per_cell.iter().map(|m| m[3]).collect(),
            tv: per_cell.iter().map(|m| m[4]).collect(),
            bu,
            bv,
            spu,
            spv,
        }
    }

    fn nv(&self) -> usize {
        self.spv.len()
    }

    /// The chord bound of a parameter box of extents (du, dv) over the cells (iu0..=iu1) x (iv0..=iv1).
    fn bound(&self, (iu0, iu1): (usize, usize), (iv0, iv1): (usize, usize), du: f64, dv: f64) -> f64 {
        let nv = self.nv();
        let (mut muu, mut muv, mut mvv) = (0.0f64, 0.0f64, 0.0f64);
        for i in iu0..=iu1 {
            for j in iv0..=iv1 {
                let c = i * nv + j;
                muu = muu.max(self.muu[c]);
                muv = muv.max(self.muv[c]);
                mvv = mvv.max(self.mvv[c]);
            }
        }
        let t = muu * du * du + 2.0 * muv * du * dv + mvv * dv * dv;
        // 0 * inf (a flat direction without extent) is no error.
        if t.is_nan() {
            f64::INFINITY
        } else {
            t / 8.0
        }
    }

    /// The chord bound of the parameter box [u0, u1] x [v0, v1].
    fn box_bound(&self, u0: f64, u1: f64, v0: f64, v1: f64) -> f64 {
        let iu = overlapped(&self.bu, u0, u1);
        let iv = overlapped(&self.bv, v0, v1);
        self.bound(iu, iv, u1 - u0, v1 - v0)
    }
}

/// Grid divisions per knot span and the chord they reach.
struct Plan {
    nu: Vec<usize>,
    nv: Vec<usize>,
    /// The chord the plan is for (the requested one, or more when capped).
    chord: f64,
    /// Whether doubling spans may still raise the triangle count (not capped).
    capped: bool,
}

/// Grid lines of a plan, with the knot interval of each grid interval and the positions of the nodes.
struct Grid {
    gu: Vec<f64>,
    gv: Vec<f64>,
    /// Knot interval (index into Cells::spu / spv) of each grid interval.
    iu: Vec<usize>,
    iv: Vec<usize>,
    /// Node (a, b) at a * gv.len() + b.
    positions: Vec<DVec3>,
}

const MAX_PER_SPAN: f64 = 1e7;

fn triangle_estimate(nu: &[usize], nv: &[usize]) -> f64 {
    2.0 * nu.iter().sum::<usize>() as f64 * nv.iter().sum::<usize>() as f64
}

impl Plan {
    fn new(cells: &Cells, chord: f64) -> Plan {
        let c = if chord > 0.0 { chord } else { 0.0 };
        let (mu, mv) = (cells.spu.len(), cells.spv.len());
        let wu: Vec<f64> = cells.bu.windows(2).map(|w| w[1] - w[0]).collect();
        let wv: Vec<f64> = cells.bv.windows(2).map(|w| w[1] - w[0]).collect();
        let count = |w: f64, m: f64| -> usize {
            // w sqrt(M / (4 c)) divisions give M h^2 / 8 <= c / 2.
            let n = (w * (m / (4.0 * c)).sqrt()).ceil();
            if n.is_nan() {
                1
            } else {
                n.clamp(1.0, MAX_PER_SPAN) as usize
            }
        };
        let mut nu = vec![1usize; mu];
        let mut nv = vec![1usize; mv];
        for i in 0..mu {
            for j in 0..mv {
                let k = i * mv + j;
                nu[i] = nu[i].max(count(wu[i], cells.muu[k]));
                nv[j] = nv[j].max(count(wv[j], cells.mvv[k]));
            }
        }
        // The whole bound, with the mixed term, per cell: refine both directions where it exceeds the chord.
        for i in 0..mu {
            for j in 0..mv {
                let b = cells.bound((i, i), (j, j), wu[i] / nu[i] as f64, wv[j] / nv[j] as f64);
                let f = (b / c).sqrt();
                if f > 1.0 {
                    let f = f.min(MAX_PER_SPAN);
                    nu[i] = ((nu[i] as f64 * f).ceil()).min(MAX_PER_SPAN) as usize;
                    nv[j] = ((nv[j] as f64 * f).ceil()).min(MAX_PER_SPAN) as usize;
                }
            }
        }
        let chord_only = (nu.clone(), nv.clone());
        // Aspect: where a direction was refined, the other's edges stay within ASPECT times its edges.
        for i in 0..mu {
            for j in 0..mv {
                let k = i * mv + j;
                let lu = cells.tu[k] * wu[i] / nu[i] as f64;
                let lv = cells.tv[k] * wv[j] / nv[j] as f64;
                if nu[i] > 1 && lu > 0.0 && lv > ASPECT * lu {
                    let n = (cells.tv[k] * wv[j] / (ASPECT * lu)).ceil();
                    nv[j] = nv[j].max(n.min(MAX_PER_SPAN) as usize);
                }
                if nv[j] > 1 && lv > 0.0 && lu > ASPECT * lv {
                    let n = (cells.tu[k] * wu[i] / (ASPECT * lv)).ceil();
                    nu[i] = nu[i].max(n.min(MAX_PER_SPAN) as usize);
                }
            }
        }
        if triangle_estimate(&nu, &nv) > MAX_TRIANGLES as f64 {
            (nu, nv) = chord_only;
        }
        let est = triangle_estimate(&nu, &nv);
        let mut capped = false;
        if est > MAX_TRIANGLES as f64 {
            capped = true;
            let f = (est / MAX_TRIANGLES as f64).sqrt();
            for n in nu.iter_mut().chain(nv.iter_mut()) {
                *n = ((*n as f64 / f).floor() as usize).max(1);
            }
        }
        let mut plan = Plan {
            nu,
            nv,
            chord: c,
            capped,
        };
        if capped {
            plan.chord = plan.reached(cells);
        }
        plan
    }

    /// The largest chord bound over the grid cells of the plan.
    fn reached(&self, cells: &Cells) -> f64 {
        let mv = cells.spv.len();
        let mut worst = 0.0f64;
        for i in 0..self.nu.len() {
            let du = (cells.bu[i + 1] - cells.bu[i]) / self.nu[i] as f64;
            for j in 0..mv {
                let dv = (cells.bv[j + 1] - cells.bv[j]) / self.nv[j] as f64;
                worst = worst.max(cells.bound((i, i), (j, j), du, dv));
            }
        }
        worst
    }

    fn grid(&self, s: &NurbsSurface, cells: &Cells) -> Grid {
        let lines = |b: &[f64], n: &[usize]| -> (Vec<f64>, Vec<usize>) {
            let mut g = Vec::with_capacity(n.iter().sum::<usize>() + 1);
            let mut idx = Vec::with_capacity(n.iter().sum::<usize>());
            for (k, &m) in n.iter().enumerate() {
                for a in 0..m {
                    g.push(b[k] + (b[k + 1] - b[k]) * a as f64 / m as f64);
                    idx.push(k);
                }
            }
            g.push(*b.last().unwrap());
            (g, idx)
        };
        let (gu, iu) = lines(&cells.bu, &self.nu);
        let (gv, iv) = lines(&cells.bv, &self.nv);
        let nvg = gv.len();
        let positions: Vec<DVec3> = (0..gu.len() * nvg)
            .into_par_iter()
            .map(|k| {
                let (a, b) = (k / nvg, k % nvg);
                // A node on the closing end of the domain belongs to the last interval.
                let ku = iu[a.min(iu.len() - 1)];
                let kv = iv[b.min(iv.len() - 1)];
                s.eval_in(cells.spu[ku], cells.spv[kv], gu[a], gv[b])
            })
            .collect();
        Grid {
            gu,
            gv,
            iu,
            iv,
            positions,
        }
    }

    /// Checks the deviation of the grid's triangles from the surface at their centroids and edge midpoints;
    /// doubles the divisions of the spans of failing cells (within the cap). Whether anything changed.
    fn refine_failing(&mut self, s: &NurbsSurface, cells: &Cells, grid: &Grid) -> bool {
        if self.capped {
            return false;
        }
        let chord = self.chord;
        let (nug, nvg) = (grid.gu.len(), grid.gv.len());
        let flags: Vec<(bool, bool)> = (0..(nug - 1) * (nvg - 1))
            .into_par_iter()
            .map(|k| {
                let (a, b) = (k / (nvg - 1), k % (nvg - 1));
                let (ku, kv) = (cells.spu[grid.iu[a]], cells.spv[grid.iv[b]]);
                let (u0, u1, v0, v1) = (grid.gu[a], grid.gu[a + 1], grid.gv[b], grid.gv[b + 1]);
                let (p00, p10) = (grid.node(a, b), grid.node(a + 1, b));
                let (p01, p11) = (grid.node(a, b + 1), grid.node(a + 1, b + 1));
                let off = |u: f64, v: f64, q: DVec3| !((s.eval_in(ku, kv, u, v) - q).length() <= chord);
                let (um, vm) = (0.5 * (u0 + u1), 0.5 * (v0 + v1));
                let (du, dv) = (u1 - u0, v1 - v0);
                let fu = off(um, v0, 0.5 * (p00 + p10)) || off(um, v1, 0.5 * (p01 + p11));
                let fv = off(u0, vm, 0.5 * (p00 + p01)) || off(u1, vm, 0.5 * (p10 + p11));
                let fc = off(um, vm, 0.5 * (p00 + p11))
                    || off(u0 + 2.0 * du / 3.0, v0 + dv / 3.0, (p00 + p10 + p11) / 3.0)
                    || off(u0 + du / 3.0, v0 + 2.0 * dv / 3.0, (p00 + p11 + p01) / 3.0);
                (fu || fc, fv || fc)
            })
            .collect();
        let mut ru = vec![false; self.nu.len()];
        let mut rv = vec![false; self.nv.len()];
        for (k, &(fu, fv)) in flags.iter().enumerate() {
            let (a, b) = (k / (nvg - 1), k % (nvg - 1));
            ru[grid.iu[a]] |= fu;
            rv[grid.iv[b]] |= fv;
        }
        if !ru.iter().chain(&rv).any(|&f| f) {
            return false;
        }
        let double = |n: &[usize], r: &[bool]| -> Vec<usize> {
            n.iter()
                .zip(r)
                .map(|(&n, &r)| if r { (2 * n).min(MAX_PER_SPAN as usize) } else { n })
                .collect()
        };
        let (nu, nv) = (double(&self.nu, &ru), double(&self.nv, &rv));
        if triangle_estimate(&nu, &nv) > MAX_TRIANGLES as f64 || (nu == self.nu && nv == self.nv) {
            return false;
        }
        self.nu = nu;
        self.nv = nv;
        true
    }
}

impl Grid {
    fn node(&self, a: usize, b: usize) -> DVec3 {
        self.positions[a * self.gv.len() + b]
    }

    fn into_tessellation(self, chord: f64) -> Tessellation {
        let nvg = self.gv.len();
        let mut uv = Vec::with_capacity(self.positions.len());
        for &u in &self.gu {
            for &v in &self.gv {
                uv.push([u, v]);
            }
        }
        let mut triangles = Vec::with_capacity(2 * (self.gu.len() - 1) * (nvg - 1));
        for a in 0..self.gu.len() - 1 {
            for b in 0..nvg - 1 {
                let p00 = (a * nvg + b) as u32;
                let p10 = ((a + 1) * nvg + b) as u32;
                let p01 = (a * nvg + b + 1) as u32;
                let p11 = ((a + 1) * nvg + b + 1) as u32;
                triangles.push([p00, p10, p11]);
                triangles.push([p00, p11, p01]);
            }
        }
        Tessellation {
            positions: self.positions,
            uv,
            triangles,
            chord,
        }
    }
}

/// The knot interval containing t (the right one on a breakpoint, the last at the end).
fn interval_of(b: &[f64], t: f64) -> usize {
    overlapped(b, t, t).0
}

/// A piece of a trimming loop in the parameter domain with the grid spacing (hu, hv) around it.
struct Piece {
    a: [f64; 2],
    b: [f64; 2],
    hu: f64,
    hv: f64,
}

/// Appends the pieces of the loop edge a -> b: cut at the knot lines it crosses, then within the local grid
/// spacing and the chord bound.
fn cut_edge(a: [f64; 2], b: [f64; 2], cells: &Cells, hu: &[f64], hv: &[f64], chord: f64, pieces: &mut Vec<Piece>) {
    let mut ts = vec![0.0, 1.0];
    for (k, bk) in [(0, &cells.bu), (1, &cells.bv)] {
        let (lo, hi) = (a[k].min(b[k]), a[k].max(b[k]));
        let i0 = bk.partition_point(|&x| x <= lo);
        let i1 = bk.partition_point(|&x| x < hi);
        for &x in &bk[i0..i1.max(i0)] {
            let t = (x - a[k]) / (b[k] - a[k]);
            if t > 0.0 && t < 1.0 {
                ts.push(t);
            }
        }
    }
    ts.sort_by(f64::total_cmp);
    // Cuts closer than a fifth of a grid spacing to the ends or to each other are left out (they would make
    // slivers; a knot line then passes near a loop point rather than through one).
    let (iu, iv) = (
        overlapped(&cells.bu, a[0].min(b[0]), a[0].max(b[0])),
        overlapped(&cells.bv, a[1].min(b[1]), a[1].max(b[1])),
    );
    let hu_min = hu[iu.0..=iu.1].iter().copied().fold(f64::INFINITY, f64::min);
    let hv_min = hv[iv.0..=iv.1].iter().copied().fold(f64::INFINITY, f64::min);
    let spacings = ((b[0] - a[0]).abs() / hu_min)
        .max((b[1] - a[1]).abs() / hv_min)
        .max(1.0);
    let gap = 0.2 / spacings;
    let mut kept = vec![0.0];
    for &t in &ts[1..ts.len() - 1] {
        if t - kept[kept.len() - 1] >= gap && 1.0 - t >= gap {
            kept.push(t);
        }
    }
    kept.push(1.0);
    let ts = kept;
    let at = |t: f64| [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t];
    for w in ts.windows(2) {
        let (p, q) = (at(w[0]), at(w[1]));
        let m = at(0.5 * (w[0] + w[1]));
        let (i, j) = (interval_of(&cells.bu, m[0]), interval_of(&cells.bv, m[1]));
        let (du, dv) = ((q[0] - p[0]).abs(), (q[1] - p[1]).abs());
        let mut k = (du / hu[i]).max(dv / hv[j]).ceil().clamp(1.0, 1e6);
        let bnd = cells.bound((i, i), (j, j), du / k, dv / k);
        if bnd > chord {
            k = (k * (bnd / chord).sqrt()).ceil().clamp(1.0, 1e6);
        }
        let k = k as usize;
        for r in 0..k {
            let t0 = w[0] + (w[1] - w[0]) * r as f64 / k as f64;
            let t1 = if r + 1 == k {
                w[1]
            } else {
                w[0] + (w[1] - w[0]) * (r + 1) as f64 / k as f64
            };
            pieces.push(Piece {
                a: at(t0),
                b: at(t1),
                hu: hu[i],
                hv: hv[j],
            });
        }
    }
}

/// A closed loop in (u, v) with the points dropped that lie within `tol` (in space, estimated with the largest
/// |S_u| and |S_v| of the knot cell) of the chord joining their kept neighbours (Douglas-Peucker). The trimming
/// curves come densely sampled, often with clusters at their ends: every point there would otherwise grade the
/// triangulation around it down to its spacing.
fn simplify_loop(l: &[[f64; 2]], cells: &Cells, tol: f64) -> Vec<[f64; 2]> {
    let n = l.len();
    if !(tol > 0.0) || n < 4 {
        return l.to_vec();
    }
    let speed = |p: [f64; 2]| {
        let (i, j) = (interval_of(&cells.bu, p[0]), interval_of(&cells.bv, p[1]));
        let k = i * cells.nv() + j;
        (cells.tu[k], cells.tv[k])
    };
    let deviation = |p: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        let (abx, aby) = (b[0] - a[0], b[1] - a[1]);
        let l2 = abx * abx + aby * aby;
        let t = if l2 > 0.0 {
            (((p[0] - a[0]) * abx + (p[1] - a[1]) * aby) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (du, dv) = (p[0] - a[0] - t * abx, p[1] - a[1] - t * aby);
        let (su, sv) = speed(p);
        let d = (du * su).hypot(dv * sv);
        if d.is_nan() {
            f64::INFINITY
        } else {
            d
        }
    };
    // Split the loop at its first point and the point farthest from it (in u, v), then simplify both halves.
    let far = (1..n)
        .max_by(|&a, &b| {
            let da = (l[a][0] - l[0][0]).hypot(l[a][1] - l[0][1]);
            let db = (l[b][0] - l[0][0]).hypot(l[b][1] - l[0][1]);
            da.total_cmp(&db)
        })
        .unwrap_or(n / 2);
    let mut keep = vec![false; n + 1];
    keep[0] = true;
    keep[far] = true;
    keep[n] = true;
    let at = |i: usize| l[i % n];
    let mut stack = vec![(0usize, far), (far, n)];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (pa, pb) = (at(a), at(b));
        let (mut worst, mut wi) = (-1.0f64, a + 1);
        for i in a + 1..b {
            let d = deviation(at(i), pa, pb);
            if d > worst {
                worst = d;
                wi = i;
            }
        }
        if worst > tol {
            keep[wi] = true;
            stack.push((a, wi));
            stack.push((wi, b));
        }
    }
    (0..n).filter(|&i| keep[i]).map(|i| l[i]).collect()
}

/// Distance from p to the segment [a, b] in the plane.
fn segment_distance_2d(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (abx, aby) = (b[0] - a[0], b[1] - a[1]);
    let l2 = abx * abx + aby * aby;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * abx + (p[1] - a[1]) * aby) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (dx, dy) = (p[0] - a[0] - t * abx, p[1] - a[1] - t * aby);
    (dx * dx + dy * dy).sqrt()
}

#[derive(Clone, Copy, Debug)]
struct CdtVertex {
    pos: Point2<f64>,
    uv: [f64; 2],
}

impl HasPosition for CdtVertex {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.pos
    }
}

type Cdt = ConstrainedDelaunayTriangulation<CdtVertex>;

/// The affine map between (u, v) and the triangulation's plane, where the grid spacing is about 1.
#[derive(Clone, Copy)]
struct Frame {
    u0: f64,
    v0: f64,
    su: f64,
    sv: f64,
}

impl Frame {
    fn to_plane(self, uv: [f64; 2]) -> Point2<f64> {
        // Coordinates tiny but not zero are refused by spade: flush them.
        let f = |x: f64| if x.abs() < 1e-30 { 0.0 } else { x + 0.0 };
        Point2::new(f((uv[0] - self.u0) * self.su), f((uv[1] - self.v0) * self.sv))
    }
    fn to_uv(self, p: Point2<f64>) -> [f64; 2] {
        [self.u0 + p.x / self.su, self.v0 + p.y / self.sv]
    }
}

/// The triangles of the trimmed face (counter-clockwise in (u, v)) over a grid refined for the chord.
///
/// Near loop pieces much shorter than a grid cell the cells are subdivided as quadtrees (graded by distance), and
/// the pieces are graded along their loops, so that the triangulation grades from the loops' sampling to the
/// grid instead of fanning out of them. All nodes stay aligned with the tensor grid.
fn trimmed(face: &TrimmedSurface, cells: &Cells, plan: &Plan, grid: &Grid, chord: f64) -> Tessellation {
    let s = &face.surface;
    let ([u0, u1], [v0, v1]) = s.domain();
    let empty = Tessellation {
        chord,
        ..Tessellation::default()
    };
    // The loops, clamped into the domain; the domain's boundary when there is no outer loop.
    let mut loops: Vec<Vec<[f64; 2]>> = Vec::new();
    if face.outer.is_empty() {
        loops.push(vec![[u0, v0], [u1, v0], [u1, v1], [u0, v1]]);
    }
    for l in face.outer.iter().chain(&face.inner) {
        let mut c: Vec<[f64; 2]> = l
            .iter()
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .map(|p| [p[0].clamp(u0, u1), p[1].clamp(v0, v1)])
            .collect();
        c.dedup();
        while c.len() > 1 && c.first() == c.last() {
            c.pop();
        }
        if c.len() >= 3 {
            let c = simplify_loop(&c, cells, 0.05 * chord);
            if c.len() >= 3 {
                loops.push(c);
            }
        }
    }
    let hu: Vec<f64> = (0..plan.nu.len())
        .map(|i| (cells.bu[i + 1] - cells.bu[i]) / plan.nu[i] as f64)
        .collect();
    let hv: Vec<f64> = (0..plan.nv.len())
        .map(|j| (cells.bv[j + 1] - cells.bv[j]) / plan.nv[j] as f64)
        .collect();
    let coarse: Vec<Vec<Piece>> = loops
        .iter()
        .map(|l| {
            let mut pieces = Vec::new();
            for i in 0..l.len() {
                cut_edge(l[i], l[(i + 1) % l.len()], cells, &hu, &hv, chord, &mut pieces);
            }
            pieces
        })
        .collect();
    let (nug, nvg) = (grid.gu.len(), grid.gv.len());
    let (ncu, ncv) = (nug - 1, nvg - 1);
    let cell_size = |a: usize, b: usize| (grid.gu[a + 1] - grid.gu[a], grid.gv[b + 1] - grid.gv[b]);
    let cells_of = |p: &[f64; 2], q: &[f64; 2], mu: f64, mv: f64| {
        (
            overlapped(&grid.gu, p[0].min(q[0]) - mu, p[0].max(q[0]) + mu),
            overlapped(&grid.gv, p[1].min(q[1]) - mv, p[1].max(q[1]) + mv),
        )
    };
    // Normalised length of a segment: in sizes of the grid cells it crosses (the largest).
    let norm_len = |p: &[f64; 2], q: &[f64; 2]| {
        let ((a0, a1), (b0, b1)) = cells_of(p, q, 0.0, 0.0);
        let mut l = 0.0f64;
        for a in a0..=a1 {
            for b in b0..=b1 {
                let (cu, cv) = cell_size(a, b);
                l = l.max(((q[0] - p[0]).abs() / cu).max((q[1] - p[1]).abs() / cv));
            }
        }
        l
    };
    // Pieces graded along each loop (none more than GRADING longer than its neighbour), then cut to that.
    let mut pieces: Vec<Piece> = Vec::new();
    let mut pts: Vec<[f64; 2]> = Vec::new();
    let mut edges: Vec<[usize; 2]> = Vec::new();
    for lp in &coarse {
        let n = lp.len();
        let len: Vec<f64> = lp.iter().map(|pc| norm_len(&pc.a, &pc.b)).collect();
        // Grading towards pieces finer than the quadtrees' finest level would only multiply the pieces of
        // their neighbours (a sliver of a loop next to a long edge): the finest level is the floor.
        let finest = 0.5f64.powi(MAX_LEVEL as i32);
        let mut target: Vec<f64> = len.iter().map(|&l| l.max(finest)).collect();
        for _ in 0..2 {
            for i in 0..2 * n {
                let (k, prev) = (i % n, (i + n - 1) % n);
                target[k] = target[k].min(GRADING * target[prev]);
            }
            for i in (0..2 * n).rev() {
                let (k, next) = (i % n, (i + 1) % n);
                target[k] = target[k].min(GRADING * target[next]);
            }
        }
        let start = pts.len();
        for (k, pc) in lp.iter().enumerate() {
            let m = if target[k] > 0.0 {
                (len[k] / target[k]).ceil().clamp(1.0, 1e6) as usize
            } else {
                1
            };
            let at = |t: f64| [pc.a[0] + (pc.b[0] - pc.a[0]) * t, pc.a[1] + (pc.b[1] - pc.a[1]) * t];
            for r in 0..m {
                let (pa, pb) = (
                    at(r as f64 / m as f64),
                    if r + 1 == m {
                        pc.b
                    } else {
                        at((r + 1) as f64 / m as f64)
                    },
                );
                pts.push(pa);
                pieces.push(Piece {
                    a: pa,
                    b: pb,
                    hu: pc.hu,
                    hv: pc.hv,
                });
            }
        }
        let n = pts.len() - start;
        for i in 0..n {
            edges.push([start + i, start + (i + 1) % n]);
        }
    }
    // The level of each piece: 2^-level about its normalised length.
    let piece_level: Vec<u8> = pieces
        .iter()
        .map(|pc| {
            let l = norm_len(&pc.a, &pc.b);
            if l > 0.0 {
                (1.0 / l).log2().floor().clamp(0.0, MAX_LEVEL as f64) as u8
            } else {
                MAX_LEVEL
            }
        })
        .collect();
    // Even-odd along each grid row, for the grid nodes.
    let mut rows: Vec<Vec<f64>> = vec![Vec::new(); nvg];
    for e in &edges {
        let (p, q) = (pts[e[0]], pts[e[1]]);
        let (lo, hi) = (p[1].min(q[1]), p[1].max(q[1]));
        let b0 = grid.gv.partition_point(|&v| v < lo);
        let b1 = grid.gv.partition_point(|&v| v < hi);
        for (b, row) in rows.iter_mut().enumerate().take(b1).skip(b0) {
            let v = grid.gv[b];
            row.push(p[0] + (v - p[1]) * (q[0] - p[0]) / (q[1] - p[1]));
        }
    }
    for row in &mut rows {
        row.sort_by(f64::total_cmp);
    }
    let node_inside = |a: usize, b: usize| {
        let row = &rows[b];
        (row.len() - row.partition_point(|&x| x <= grid.gu[a])) % 2 == 1
    };
    // Pieces registered in the cells within REACH cells of them (sorted (cell, piece) pairs).
    let mut registry: Vec<(usize, u32)> = Vec::new();
    for (k, pc) in pieces.iter().enumerate() {
        let ((a0, a1), (b0, b1)) = cells_of(&pc.a, &pc.b, 0.0, 0.0);
        let r = REACH as usize;
        for a in a0.saturating_sub(r)..=(a1 + r).min(ncu - 1) {
            for b in b0.saturating_sub(r)..=(b1 + r).min(ncv - 1) {
                registry.push((a * ncv + b, k as u32));
            }
        }
    }
    registry.sort_unstable();
    let pieces_in = |c: usize| {
        let i0 = registry.partition_point(|&(x, _)| x < c);
        let i1 = registry.partition_point(|&(x, _)| x <= c);
        registry[i0..i1].iter().map(|&(_, k)| k)
    };
    let frame = Frame {
        u0,
        v0,
        su: plan.nu.iter().sum::<usize>() as f64 / (u1 - u0),
        sv: plan.nv.iter().sum::<usize>() as f64 / (v1 - v0),
    };
    // Vertices: loop points, then nodes; exact duplicates merged.
    let mut verts: Vec<CdtVertex> = Vec::new();
    let mut index: hashbrown::HashMap<[u64; 2], usize> = hashbrown::HashMap::new();
    let mut add = |uv: [f64; 2], verts: &mut Vec<CdtVertex>| -> usize {
        let pos = frame.to_plane(uv);
        *index.entry([pos.x.to_bits(), pos.y.to_bits()]).or_insert_with(|| {
            verts.push(CdtVertex { pos, uv });
            verts.len() - 1
        })
    };
    let remap: Vec<usize> = pts.iter().map(|&p| add(p, &mut verts)).collect();
    let mut cons: Vec<[usize; 2]> = edges
        .iter()
        .map(|e| [remap[e[0]], remap[e[1]]])
        .filter(|e| e[0] != e[1])
        .map(|e| [e[0].min(e[1]), e[0].max(e[1])])
        .collect();
    cons.sort_unstable();
    cons.dedup();
    // Nodes: the grid's, in a quadtree near the loops. A cell with no piece within REACH cells lies on one side
    // of the loops: its corners are added when inside. Otherwise its squares are subdivided while a piece finer
    // than the square lies within REACH squares of it; corners within NEAR of a square's size from a piece are
    // left out (those of squares crossed by a loop may lie outside: they are harmless).
    let mut budget = MAX_TRIANGLES / 2;
    for a in 0..ncu {
        for b in 0..ncv {
            let list: Vec<u32> = pieces_in(a * ncv + b).collect();
            if list.is_empty() {
                if node_inside(a, b) {
                    for (x, y) in [(a, b), (a + 1, b), (a, b + 1), (a + 1, b + 1)] {
                        add([grid.gu[x], grid.gv[y]], &mut verts);
                    }
                }
                continue;
            }
            let (cu, cv) = cell_size(a, b);
            let square = Square {
                u: grid.gu[a],
                v: grid.gv[b],
                cu,
                cv,
                end_u: grid.gu[a + 1],
                end_v: grid.gv[b + 1],
            };
            square.refine(
                0,
                0,
                0,
                &list,
                &pieces,
                &piece_level,
                &mut |p| {
                    add(p, &mut verts);
                },
                &mut budget,
            );
        }
    }
    let mut conflicts = Vec::new();
    let Ok(mut cdt) = Cdt::try_bulk_load_cdt(verts, cons, |e| conflicts.push(e)) else {
        return empty;
    };
    for [a, b] in conflicts {
        use spade::handles::FixedVertexHandle;
        if a < cdt.num_vertices() && b < cdt.num_vertices() {
            cdt.add_constraint_and_split(
                FixedVertexHandle::from_index(a),
                FixedVertexHandle::from_index(b),
                |p| CdtVertex {
                    pos: p,
                    uv: frame.to_uv(p),
                },
            );
        }
    }
    // Chord: split the triangles failing the bound or the a posteriori check at the midpoint of their longest
    // edge (in local grid spacings) that is not a constraint, else at their centroid.
    let mut uv: Vec<[f64; 2]> = Vec::new();
    let mut positions: Vec<DVec3> = Vec::new();
    let mut inside;
    let mut round = 0;
    // Triangles (sorted corners) that passed: not checked again.
    let mut passed: hashbrown::HashSet<[usize; 3]> = hashbrown::HashSet::new();
    let key = |t: &[usize; 3]| {
        let mut k = *t;
        k.sort_unstable();
        k
    };
    loop {
        uv.extend(cdt.vertices().skip(uv.len()).map(|v| v.data().uv));
        let new: Vec<DVec3> = uv[positions.len()..].par_iter().map(|p| s.eval(p[0], p[1])).collect();
        positions.extend(new);
        inside = classify(&cdt, face);
        if round == REFINE_ROUNDS || inside.len() > MAX_TRIANGLES {
            break;
        }
        round += 1;
        let checks: Vec<Option<[f64; 2]>> = inside
            .par_iter()
            .map(|(t, constraint)| {
                if passed.contains(&key(t)) {
                    return None;
                }
                let [p, q, r] = t.map(|i| uv[i]);
                let [pp, pq, pr] = t.map(|i| positions[i]);
                let (lu, hi_u) = (p[0].min(q[0]).min(r[0]), p[0].max(q[0]).max(r[0]));
                let (lv, hi_v) = (p[1].min(q[1]).min(r[1]), p[1].max(q[1]).max(r[1]));
                let c = [(p[0] + q[0] + r[0]) / 3.0, (p[1] + q[1] + r[1]) / 3.0];
                let fails_bound = cells.box_bound(lu, hi_u, lv, hi_v) > chord * (1.0 + 1e-9);
                let off = |x: [f64; 2], y: DVec3| !((s.eval(x[0], x[1]) - y).length() <= chord);
                let mid = |a: [f64; 2], b: [f64; 2]| [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
                let fails = fails_bound
                    || off(c, (pp + pq + pr) / 3.0)
                    || off(mid(p, q), 0.5 * (pp + pq))
                    || off(mid(q, r), 0.5 * (pq + pr))
                    || off(mid(r, p), 0.5 * (pr + pp));
                if !fails {
                    return None;
                }
                let (i, j) = (interval_of(&cells.bu, c[0]), interval_of(&cells.bv, c[1]));
                let length = |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).abs() / hu[i]).max((a[1] - b[1]).abs() / hv[j]);
                let mut best: Option<(f64, [f64; 2])> = None;
                for (k, &(a, b)) in [(p, q), (q, r), (r, p)].iter().enumerate() {
                    let l = length(a, b);
                    if !constraint[k] && best.is_none_or(|(bl, _)| l > bl) {
                        best = Some((l, mid(a, b)));
                    }
                }
                Some(best.map_or(c, |(_, m)| m))
            })
            .collect();
        let mut splits = Vec::new();
        for ((t, _), c) in inside.iter().zip(checks) {
            match c {
                Some(c) => splits.push(c),
                None => {
                    passed.insert(key(t));
                }
            }
        }
        if splits.is_empty() {
            break;
        }
        splits.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
        splits.dedup();
        for c in splits {
            let _ = cdt.insert(CdtVertex {
                pos: frame.to_plane(c),
                uv: c,
            });
        }
    }
    let triangles = inside.iter().map(|(t, _)| t.map(|i| i as u32)).collect();
    Tessellation {
        positions,
        uv,
        triangles,
        chord,
    }
}

/// A grid cell [u, end_u] x [v, end_v] of size (cu, cv), subdivided as a quadtree near the loops.
struct Square {
    u: f64,
    v: f64,
    cu: f64,
    cv: f64,
    end_u: f64,
    end_v: f64,
}

impl Square {
    /// The node (i, j) / 2^m of the cell (exact at its far sides, dyadic inside: equal across levels).
    fn node(&self, i: usize, j: usize, m: u8) -> [f64; 2] {
        let n = 1usize << m;
        let u = if i == n {
            self.end_u
        } else {
            self.u + self.cu * (i as f64 / n as f64)
        };
        let v = if j == n {
            self.end_v
        } else {
            self.v + self.cv * (j as f64 / n as f64)
        };
        [u, v]
    }

    /// Distance from p to a piece in sizes of the square of level m.
    fn distance(&self, p: [f64; 2], pc: &Piece, m: u8) -> f64 {
        let f = (1u64 << m) as f64;
        let sc = |x: [f64; 2]| [x[0] / self.cu * f, x[1] / self.cv * f];
        segment_distance_2d(sc(p), sc(pc.a), sc(pc.b))
    }

    /// Adds the corners of square (i, j) of level m that are not near a piece of `list`, then subdivides it
    /// while a piece finer than it lies within REACH of its sizes.
    #[allow(clippy::too_many_arguments)]
    fn refine(
        &self,
        i: usize,
        j: usize,
        m: u8,
        list: &[u32],
        pieces: &[Piece],
        level: &[u8],
        add: &mut dyn FnMut([f64; 2]),
        budget: &mut usize,
    ) {
        for (x, y) in [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)] {
            let p = self.node(x, y, m);
            if !list.iter().any(|&k| self.distance(p, &pieces[k as usize], m) < NEAR) {
                add(p);
                *budget = budget.saturating_sub(1);
            }
        }
        if m >= MAX_LEVEL || *budget == 0 {
            return;
        }
        let n = (1u64 << (m + 1)) as f64;
        let centre = [
            self.u + self.cu * ((2 * i + 1) as f64 / n),
            self.v + self.cv * ((2 * j + 1) as f64 / n),
        ];
        let near: Vec<u32> = list
            .iter()
            .copied()
            .filter(|&k| self.distance(centre, &pieces[k as usize], m) < REACH + 0.75)
            .collect();
        if near.iter().any(|&k| level[k as usize] > m) {
            for (di, dj) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                self.refine(2 * i + di, 2 * j + dj, m + 1, &near, pieces, level, add, budget);
            }
        }
    }
}

/// The triangles (vertex indices, counter-clockwise; whether each edge v_k v_k+1 is a constraint) of the
/// regions between constraint edges that lie in the trimmed face, judged by `contains` at the centroid of each
/// region's largest triangle.
fn classify(cdt: &Cdt, face: &TrimmedSurface) -> Vec<([usize; 3], [bool; 3])> {
    let nf = cdt.num_all_faces();
    let mut region = vec![u32::MAX; nf];
    let mut best: Vec<(f64, [f64; 2])> = Vec::new();
    let mut stack = Vec::new();
    for f in cdt.inner_faces() {
        if region[f.fix().index()] != u32::MAX {
            continue;
        }
        let r = best.len();
        best.push((-1.0, [0.0; 2]));
        region[f.fix().index()] = r as u32;
        stack.push(f);
        while let Some(h) = stack.pop() {
            let area = h.area();
            if area > best[r].0 {
                let [a, b, c] = h.vertices().map(|v| v.data().uv);
                best[r] = (area, [(a[0] + b[0] + c[0]) / 3.0, (a[1] + b[1] + c[1]) / 3.0]);
            }
            for e in h.adjacent_edges() {
                if e.is_constraint_edge() {
                    continue;
                }
                if let Some(nb) = e.rev().face().as_inner() {
                    let k = nb.fix().index();
                    if region[k] == u32::MAX {
                        region[k] = r as u32;
                        stack.push(nb);
                    }
                }
            }
        }
    }
    let keep: Vec<bool> = best.iter().map(|(_, c)| face.contains(*c)).collect();
    cdt.inner_faces()
        .filter(|f| keep[region[f.fix().index()] as usize])
        .map(|f| {
            (
                f.vertices().map(|v| v.fix().index()),
                f.adjacent_edges().map(|e| e.is_constraint_edge()),
            )
        })
        .collect()
}
