//! Sewing's two steps: snapping boundary vertices together, and inserting them into other faces' edges.

use super::geometry::{segment_closest, Grid};
use super::{Clusters, Edge, Insertion, SewReport, Sewer, Split};
use crate::geom::DVec3;
use hashbrown::HashSet;
use rayon::prelude::*;

/// The clusters inserted into one side of a triangle: its edge k and (parameter along it, cluster), in order.
type Side = (u8, Vec<(f64, u32)>);

impl Sewer<'_> {
    /// Clusters the boundary vertices within the tolerance of each other (closest pairs first; every two
    /// members joinable and within reach) and moves each cluster onto its first vertex.
    pub(super) fn snap(&mut self, edges: &[Edge], report: &mut SewReport) -> Clusters {
        let verts = self.vertices(edges);
        let p = &self.m.positions;
        let grid = Grid::of(
            self.tol,
            verts
                .iter()
                .enumerate()
                .map(|(i, &v)| (p[v as usize], p[v as usize], i as u32)),
        );
        let mut pairs: Vec<(f64, u32, u32)> = verts
            .par_iter()
            .enumerate()
            .flat_map_iter(|(i, &v)| {
                let x = p[v as usize];
                let mut near = Vec::new();
                grid.for_each_near(x, self.tol, |j| {
                    let w = verts[j as usize];
                    if j as usize > i {
                        let d = x.distance(p[w as usize]);
                        if d <= self.reach(v, w) && self.joinable(v, w) {
                            near.push((d, i as u32, j));
                        }
                    }
                });
                near
            })
            .collect();
        pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then((a.1, a.2).cmp(&(b.1, b.2))));
        let mut of: Vec<u32> = (0..verts.len() as u32).collect();
        let mut members: Vec<Vec<u32>> = (0..verts.len() as u32).map(|i| vec![i]).collect();
        for (_, i, j) in pairs {
            let (ci, cj) = (of[i as usize], of[j as usize]);
            if ci == cj {
                continue;
            }
            // Every two members joinable and within reach of each other (so none moves farther than that).
            let ok = members[ci as usize].iter().all(|&a| {
                members[cj as usize].iter().all(|&b| {
                    let (a, b) = (verts[a as usize], verts[b as usize]);
                    self.joinable(a, b) && p[a as usize].distance(p[b as usize]) <= self.reach(a, b)
                })
            });
            if !ok {
                continue;
            }
            let (keep, gone) = (ci.min(cj), ci.max(cj));
            let moved = std::mem::take(&mut members[gone as usize]);
            for &k in &moved {
                of[k as usize] = keep;
            }
            members[keep as usize].extend(moved);
        }
        let mut out = Clusters {
            members: Vec::new(),
            of: vec![u32::MAX; self.m.positions.len()],
        };
        for mut c in members.into_iter().filter(|c| !c.is_empty()) {
            c.sort_unstable();
            let c: Vec<u32> = c.into_iter().map(|k| verts[k as usize]).collect();
            let x = self.m.positions[c[0] as usize];
            for &v in &c[1..] {
                let d = self.m.positions[v as usize].distance(x);
                if d > 0.0 {
                    report.snapped += 1;
                    report.largest_gap = report.largest_gap.max(d);
                    self.m.positions[v as usize] = x;
                }
            }
            let id = out.members.len() as u32;
            for &v in &c {
                out.of[v as usize] = id;
            }
            out.members.push(c);
        }
        out
    }

    /// Inserts every cluster into the boundary edges of other faces within the tolerance of it (the nearest
    /// such edge of each face), splitting their triangles. Returns the edges split (their endpoints) with the
    /// new vertices along each, in order.
    pub(super) fn insert(&mut self, edges: &[Edge], clusters: &Clusters, report: &mut SewReport) -> Vec<Split> {
        let tol = self.tol;
        let grid = self.edge_grid(edges, tol);
        let p = &self.m.positions;
        let mut found: Vec<Insertion> = (0..clusters.members.len() as u32)
            .into_par_iter()
            .flat_map_iter(|c| {
                let members = &clusters.members[c as usize];
                let x = p[members[0] as usize];
                // Per receiving face, the nearest edge.
                let mut best: Vec<(u32, f64, f64, u32)> = Vec::new();
                grid.for_each_near(x, 0.0, |i| {
                    let e = edges[i as usize];
                    let (a, b) = self.endpoints(e);
                    if clusters.of[a as usize] == c || clusters.of[b as usize] == c {
                        return;
                    }
                    let (pa, pb) = (p[a as usize], p[b as usize]);
                    let (t, d) = segment_closest(x, pa, pb);
                    let clear = 1e-3 * tol;
                    if d > tol || x.distance(pa) <= clear || x.distance(pb) <= clear {
                        return;
                    }
                    if !members
                        .iter()
                        .all(|&v| self.joinable(v, a) && self.joinable(v, b) && d <= self.reach(v, a))
                    {
                        return;
                    }
                    if !members.iter().any(|&v| self.alongside(v, x, pa, pb, t)) {
                        return;
                    }
                    let face = self.face_of_tri[e.0 as usize];
                    match best.iter_mut().find(|b| b.0 == face) {
                        Some(b) if (d, i) < (b.2, b.3) => *b = (face, t, d, i),
                        Some(_) => {}
                        None => best.push((face, t, d, i)),
                    }
                });
                best.into_iter()
                    .map(move |(_, t, _, edge)| Insertion { edge, t, cluster: c })
            })
            .collect();
        found.sort_unstable_by(|a, b| {
            (a.edge, a.t, a.cluster)
                .partial_cmp(&(b.edge, b.t, b.cluster))
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        // Group by triangle: each split triangle is rebuilt once.
        let mut by_tri: Vec<(u32, Vec<Side>)> = Vec::new();
        for ins in &found {
            let (tri, k) = edges[ins.edge as usize];
            match by_tri.last_mut() {
                Some((t, sides)) if *t == tri => match sides.last_mut() {
                    Some((j, list)) if *j == k => list.push((ins.t, ins.cluster)),
                    _ => sides.push((k, vec![(ins.t, ins.cluster)])),
                },
                _ => by_tri.push((tri, vec![(k, vec![(ins.t, ins.cluster)])])),
            }
        }
        // Edges are sorted by triangle, so triangles come in order; within one, edges by k.
        let mut split = Vec::new();
        for (tri, sides) in by_tri {
            if let Some(new) = self.split(tri, &sides, clusters, report) {
                split.extend(new);
            }
        }
        split
    }

    /// Splits triangle `tri` at the clusters inserted into its sides (edge k, (parameter, cluster) in order).
    /// Returns, per side split, its endpoints and the new vertices in order; None (nothing changed) when a new
    /// triangle would turn over or be degenerate.
    fn split(&mut self, tri: u32, sides: &[Side], clusters: &Clusters, report: &mut SewReport) -> Option<Vec<Split>> {
        let t = self.m.triangles[tri as usize];
        let face = self.face_of_tri[tri as usize];
        let p = &self.m.positions;
        let corner = |i: usize| t[i % 3];
        let normal = (p[t[1] as usize] - p[t[0] as usize]).cross(p[t[2] as usize] - p[t[0] as usize]);
        // The polygon around the triangle: corners and the inserted points (as clusters, u32::MAX | corner).
        let mut ring: Vec<(DVec3, Option<u32>, u32)> = Vec::new(); // (position, cluster, corner or new)
        for k in 0..3u8 {
            ring.push((p[corner(k as usize) as usize], None, corner(k as usize)));
            if let Some((_, ins)) = sides.iter().find(|s| s.0 == k) {
                let mut last = None;
                for &(_, c) in ins {
                    if last != Some(c) {
                        ring.push((p[clusters.members[c as usize][0] as usize], Some(c), u32::MAX));
                        last = Some(c);
                    }
                }
            }
        }
        let params = &self.m.parts.params;
        let uv_of = |v: u32| params[v as usize].1;
        let surface = &self.m.parts.faces[face as usize].1.surface;
        // One side only: a fan from the opposite corner; otherwise from the face's point at the (u, v) centre.
        let centre = if sides.len() == 1 {
            None
        } else {
            let uv = [0, 1].map(|k| (0..3).map(|i| uv_of(t[i])[k]).sum::<f64>() / 3.0);
            Some((surface.eval(uv[0], uv[1]), uv))
        };
        let apex = match centre {
            None => ((sides[0].0 as usize + 2) % 3, None),
            Some(c) => (usize::MAX, Some(c)),
        };
        // The new triangles as ring indices (usize::MAX: the centre), checked before anything changes.
        let n = ring.len();
        let mut new: Vec<[usize; 3]> = Vec::new();
        match apex {
            (a, None) => {
                let start = ring.iter().position(|r| r.2 == corner(a)).unwrap_or(0);
                for i in 1..n - 1 {
                    new.push([start, (start + i) % n, (start + i + 1) % n]);
                }
            }
            _ => (0..n).for_each(|i| new.push([i, (i + 1) % n, usize::MAX])),
        }
        let pos = |i: usize| {
            if i == usize::MAX {
                centre.map_or(DVec3::ZERO, |c| c.0)
            } else {
                ring[i].0
            }
        };
        let unit = normal.normalize_or_zero();
        let turned = new.iter().any(|&[a, b, c]| {
            let (a, b, c) = (pos(a), pos(b), pos(c));
            let longest = a
                .distance_squared(b)
                .max(b.distance_squared(c))
                .max(c.distance_squared(a));
            // Wound as the triangle was, and far from degenerate (cleaning would drop it).
            !((b - a).cross(c - a).dot(unit) > 1e-9 * longest)
        });
        if turned || unit == DVec3::ZERO {
            return None;
        }
        // Commit: the new vertices (each on the edge of this face, its (u, v) by Newton from the edge's).
        let mut added: Vec<(usize, DVec3, [f64; 2], f64)> = Vec::new();
        let mut index = vec![0u32; n];
        for (i, r) in ring.iter().enumerate() {
            if r.1.is_none() {
                index[i] = r.2;
                continue;
            }
            // The corners around it in the ring.
            let prev = (0..n)
                .rev()
                .map(|d| (i + d) % n)
                .find(|&j| ring[j].1.is_none())
                .unwrap_or(0);
            let next = (1..n).map(|d| (i + d) % n).find(|&j| ring[j].1.is_none()).unwrap_or(0);
            let (a, b) = (ring[prev].2, ring[next].2);
            let (s, d) = segment_closest(r.0, p[a as usize], p[b as usize]);
            let (ua, ub) = (uv_of(a), uv_of(b));
            let start = [0, 1].map(|k| ua[k] + s * (ub[k] - ua[k]));
            let c = surface.closest_point(r.0, start);
            let uv = if c.point.is_finite() && c.distance <= 2.0 * self.tol {
                c.uv
            } else {
                start
            };
            added.push((i, r.0, uv, d));
        }
        for (i, x, uv, d) in added {
            report.inserted += 1;
            report.largest_gap = report.largest_gap.max(d);
            index[i] = self.m.positions.len() as u32;
            self.m.positions.push(x);
            self.m.parts.params.push((face, uv));
        }
        let centre_index = centre.map(|(x, uv)| {
            self.m.positions.push(x);
            self.m.parts.params.push((face, uv));
            self.m.positions.len() as u32 - 1
        });
        let id = |i: usize| {
            if i == usize::MAX {
                centre_index.unwrap_or(0)
            } else {
                index[i]
            }
        };
        for (j, &[a, b, c]) in new.iter().enumerate() {
            let tri_new = [id(a), id(b), id(c)];
            if j == 0 {
                self.m.triangles[tri as usize] = tri_new;
            } else {
                self.m.triangles.push(tri_new);
                self.face_of_tri.push(face);
            }
        }
        // Per side, the new vertices in order along it.
        let mut out = Vec::new();
        for k in 0..3usize {
            let from = ring.iter().position(|r| r.2 == corner(k)).unwrap_or(0);
            let vs: Vec<u32> = (1..n)
                .map(|d| (from + d) % n)
                .take_while(|&j| ring[j].1.is_some())
                .map(|j| index[j])
                .collect();
            if !vs.is_empty() {
                out.push(((corner(k), corner(k + 1)), vs));
            }
        }
        Some(out)
    }

    /// The boundary edges after a pass that split `split`: those of before (`edges`, with the endpoints
    /// `before`) not split, and the pieces of the split ones, as edges of the triangles that now hold them (the
    /// boundary triangles of before, and those from `first_new` on, the pass's new ones).
    pub(super) fn boundary_of(
        &self,
        edges: &[Edge],
        before: &[(u32, u32)],
        split: &[Split],
        first_new: u32,
    ) -> Vec<Edge> {
        let gone: HashSet<(u32, u32)> = split.iter().map(|s| s.0).collect();
        let mut keys: HashSet<(u32, u32)> = before.iter().copied().filter(|e| !gone.contains(e)).collect();
        for ((a, b), vs) in split {
            let chain: Vec<u32> = std::iter::once(*a)
                .chain(vs.iter().copied())
                .chain(std::iter::once(*b))
                .collect();
            keys.extend(chain.windows(2).map(|w| (w[0], w[1])));
        }
        let mut tris: Vec<u32> = edges.iter().map(|e| e.0).collect();
        tris.extend(first_new..self.m.triangles.len() as u32);
        tris.sort_unstable();
        tris.dedup();
        let mut out = Vec::new();
        for t in tris {
            let tri = self.m.triangles[t as usize];
            for k in 0..3u8 {
                if keys.contains(&(tri[k as usize], tri[(k as usize + 1) % 3])) {
                    out.push((t, k));
                }
            }
        }
        out
    }
}
