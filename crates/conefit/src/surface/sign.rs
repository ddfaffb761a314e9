//! The side of a point: angle-weighted pseudo-normals of the mesh (Bærentzen and Aanæs, "Signed distance
//! computation using the angle weighted pseudonormal", 2005).
//!
//! Eq. (24), the candidate lines' distance test and the optimiser's residuals need the sign of the distance
//! from a point to the surface. The smooth normal at the footpoint gives the wrong sign where the footpoint falls
//! on a thin edge or a crease (a blade's trailing edge, a box's corner): there the smooth normal is an average
//! that points along the surface, and a point outside gets about -2 d. The pseudo-normal of the feature the
//! closest point lies on (the face's normal inside a triangle, the sum of the two faces' normals on an edge, the
//! angle-weighted sum of the faces' normals at a vertex) does not: for a closed, consistently oriented mesh,
//! x lies outside exactly when (x - closest point) . pseudo-normal > 0, whatever the shape. On an open sheet it
//! gives the side of the sheet as its nearest feature sees it.

use super::mesh::Mesh;
use super::topology::{Topology, BOUNDARY, NON_MANIFOLD};
use crate::geom::DVec3;

/// Barycentric weights at most this are zero: the closest point lies on the opposite edge (the closest-point
/// routine returns exact zeros on edges and corners; this only absorbs rounding).
const ON_FEATURE: f64 = 1e-12;

/// Per-vertex angle-weighted normals of a mesh (unnormalised: only their direction matters).
#[derive(Clone, Debug, Default)]
pub struct PseudoNormals {
    vertex: Vec<DVec3>,
}

impl PseudoNormals {
    /// The angle-weighted sum of the unit normals of the triangles around each vertex (`face_normals` unit or
    /// zero).
    pub fn build(mesh: &Mesh, face_normals: &[DVec3]) -> PseudoNormals {
        let mut vertex = vec![DVec3::ZERO; mesh.positions.len()];
        for (t, n) in mesh.triangles.iter().zip(face_normals) {
            if *n == DVec3::ZERO {
                continue;
            }
            let p = t.map(|v| mesh.positions[v as usize]);
            for k in 0..3 {
                let (a, b) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
                let angle = a.cross(b).length().atan2(a.dot(b));
                vertex[t[k] as usize] += angle * *n;
            }
        }
        PseudoNormals { vertex }
    }

    /// The pseudo-normal at the point with barycentric weights `bary` of `triangle`: the face normal inside it,
    /// the sum of the normals of the faces sharing the edge on an edge (all of them at a non-manifold edge, the
    /// one face at a boundary edge), the vertex normal at a corner. Falls back to the face normal where a sum
    /// cancels.
    pub fn at(&self, mesh: &Mesh, topology: &Topology, face_normals: &[DVec3], triangle: u32, bary: [f64; 3]) -> DVec3 {
        let f = triangle as usize;
        let own = face_normals[f];
        let zero: Vec<usize> = (0..3).filter(|&k| bary[k] <= ON_FEATURE).collect();
        let t = mesh.triangles[f];
        let n = match zero.len() {
            // A corner: the vertex whose weight is not zero.
            2 => {
                let k = (0..3).find(|k| !zero.contains(k)).unwrap_or(0);
                self.vertex[t[k] as usize]
            }
            // An edge: the one opposite the zero weight, from corner k + 1 to corner k + 2 (edge k + 1).
            1 => {
                let e = (zero[0] + 1) % 3;
                match topology.neighbors[f][e] {
                    BOUNDARY => own,
                    NON_MANIFOLD => {
                        let (a, b) = (t[e], t[(e + 1) % 3]);
                        topology
                            .faces_of(a)
                            .iter()
                            .filter(|&&g| mesh.triangles[g as usize].contains(&b))
                            .map(|&g| face_normals[g as usize])
                            .sum()
                    }
                    g => own + face_normals[g as usize],
                }
            }
            _ => own,
        };
        if n.length_squared() > 1e-24 {
            n
        } else {
            own
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corner_of_a_cube_has_the_diagonal_pseudo_normal() {
        // The corner at the origin of the unit cube's three faces x = 0, y = 0, z = 0 (outward normals -x,
        // -y, -z), each split into two triangles: the angle weights give the diagonal, though the corner has
        // two triangles on one face and one on another.
        let positions = vec![
            DVec3::ZERO,
            DVec3::X,
            DVec3::Y,
            DVec3::Z,
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 1.0),
            DVec3::new(1.0, 0.0, 1.0),
        ];
        let triangles = vec![[0, 2, 4], [0, 4, 1], [0, 3, 5], [0, 5, 2], [0, 1, 6], [0, 6, 3]];
        let mesh = Mesh { positions, triangles };
        let normals: Vec<DVec3> = mesh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| mesh.positions[v as usize]);
                (b - a).cross(c - a).normalize()
            })
            .collect();
        let p = PseudoNormals::build(&mesh, &normals);
        let topology = Topology::build(&mesh);
        let n = p.at(&mesh, &topology, &normals, 0, [1.0, 0.0, 0.0]).normalize();
        assert!((n - DVec3::splat(-1.0).normalize()).length() < 1e-12, "{n}");
        // On the edge between the faces z = 0 and y = 0 (the x axis): the sum of their normals.
        let e = p.at(&mesh, &topology, &normals, 1, [0.5, 0.0, 0.5]).normalize();
        assert!((e - DVec3::new(0.0, -1.0, -1.0).normalize()).length() < 1e-12, "{e}");
    }
}
