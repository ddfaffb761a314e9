//! Sewing's geometry: the faces' boundary edges and widths, a grid for proximity queries, closest points on
//! segments.

use super::{Edge, TessellatedModel};
use crate::geom::DVec3;
use crate::surface::topology::VertexFaces;
use hashbrown::HashMap;
use rayon::prelude::*;

/// Half-edges without their reverse: the faces' own boundaries (vertices are not shared between faces, and
/// every face's tessellation is wound consistently), in order.
pub(super) fn boundary_edges(tris: &[[u32; 3]], nv: usize) -> Vec<Edge> {
    let around = VertexFaces::build(tris, nv);
    tris.par_iter()
        .enumerate()
        .flat_map_iter(|(f, t)| {
            let around = &around;
            (0..3u8).filter_map(move |k| {
                let (a, b) = (t[k as usize], t[(k as usize + 1) % 3]);
                // The reverse half-edge b -> a: a triangle around b in which a follows b.
                let reversed = around.of(b).iter().any(|&g| {
                    let u = tris[g as usize];
                    (0..3).any(|j| u[j] == b && u[(j + 1) % 3] == a)
                });
                (!reversed).then_some((f as u32, k))
            })
        })
        .collect()
}

/// The width 2 area / perimeter of every face (a strip of width w: about w; a face without boundary:
/// infinite).
pub(super) fn widths(m: &TessellatedModel, face_of_tri: &[u32], edges: &[Edge]) -> Vec<f64> {
    let n = m.parts.faces.len();
    let (mut area, mut perimeter) = (vec![0.0; n], vec![0.0; n]);
    let p = &m.positions;
    for (t, &f) in m.triangles.iter().zip(face_of_tri) {
        let [a, b, c] = t.map(|i| p[i as usize]);
        area[f as usize] += 0.5 * (b - a).cross(c - a).length();
    }
    for &(t, k) in edges {
        let tri = m.triangles[t as usize];
        let (a, b) = (tri[k as usize], tri[(k as usize + 1) % 3]);
        perimeter[face_of_tri[t as usize] as usize] += p[a as usize].distance(p[b as usize]);
    }
    (0..n)
        .map(|f| {
            if perimeter[f] > 0.0 {
                2.0 * area[f] / perimeter[f]
            } else {
                f64::INFINITY
            }
        })
        .collect()
}

/// A uniform grid of cells `h` wide holding indices. Cells are keyed by their coordinates modulo 2^21 (cells
/// that far apart share a key and a list: queries test distances anyway).
pub(super) struct Grid {
    pub(super) h: f64,
    /// Per occupied key, its range in `ids`.
    cells: HashMap<u64, (u32, u32)>,
    ids: Vec<u32>,
}

fn cell(p: DVec3, h: f64) -> [i64; 3] {
    let q = (p / h).floor();
    [q.x as i64, q.y as i64, q.z as i64]
}

fn key(x: i64, y: i64, z: i64) -> u64 {
    const M: i64 = (1 << 21) - 1;
    (((x & M) as u64) << 42) | (((y & M) as u64) << 21) | (z & M) as u64
}

impl Grid {
    /// The grid of cells `h` wide holding every id in the cells its box [lo, hi] overlaps.
    pub(super) fn of(h: f64, boxes: impl Iterator<Item = (DVec3, DVec3, u32)>) -> Self {
        let mut entries: Vec<(u64, u32)> = Vec::new();
        for (lo, hi, id) in boxes {
            let (a, b) = (cell(lo, h), cell(hi, h));
            for x in a[0]..=b[0] {
                for y in a[1]..=b[1] {
                    for z in a[2]..=b[2] {
                        entries.push((key(x, y, z), id));
                    }
                }
            }
        }
        entries.par_sort_unstable();
        let mut cells = HashMap::with_capacity(entries.len() / 2 + 1);
        let mut i = 0;
        while i < entries.len() {
            let mut j = i + 1;
            while j < entries.len() && entries[j].0 == entries[i].0 {
                j += 1;
            }
            cells.insert(entries[i].0, (i as u32, j as u32));
            i = j;
        }
        Grid {
            h,
            cells,
            ids: entries.into_iter().map(|e| e.1).collect(),
        }
    }

    /// Calls `f` with every id in the cells the box around `p` of half-width `r` overlaps (an id may come
    /// more than once).
    pub(super) fn for_each_near(&self, p: DVec3, r: f64, mut f: impl FnMut(u32)) {
        let (a, b) = (cell(p - DVec3::splat(r), self.h), cell(p + DVec3::splat(r), self.h));
        for x in a[0]..=b[0] {
            for y in a[1]..=b[1] {
                for z in a[2]..=b[2] {
                    if let Some(&(i, j)) = self.cells.get(&key(x, y, z)) {
                        self.ids[i as usize..j as usize].iter().for_each(|&i| f(i));
                    }
                }
            }
        }
    }
}

/// The closest point of the segment [a, b] to p: (parameter in [0, 1], distance).
pub(super) fn segment_closest(p: DVec3, a: DVec3, b: DVec3) -> (f64, f64) {
    let d = b - a;
    let l2 = d.length_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(d) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (t, p.distance(a + t * d))
}
