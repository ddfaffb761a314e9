//! Which faces of a CAD model cleaning reversed, and which stay ambiguous.
//!
//! Cleaning orients every connected component of the sewn mesh consistently ([`super::mesh::clean`]): outwards
//! for a closed one, by the larger area of the windings as read for an open one. A face is tessellated wound to
//! its own normal, so a face whose triangles cleaning reversed had its normal pointing against its shell (into
//! a closed shell's solid, or against the larger part of its sheet). The tool side then follows the mesh, the
//! exact normals and curvatures follow the triangles ([`super::Surface`]), so nothing else has to change.

use super::exact::ExactGeometry;
use super::mesh::CleanMap;
use super::sew::SewReport;
use super::topology::{Topology, BOUNDARY, NON_MANIFOLD};
use hashbrown::HashSet;

/// An open component's side is ambiguous when the areas of its two windings as read are this close (relative
/// to their sum).
pub const TIE: f64 = 0.1;

/// Fills in `report`'s seams, reversed and ambiguous faces from the cleaned mesh (`areas` per triangle, times
/// `area_scale` in model units), and returns the warnings to show for the ambiguous ones.
pub fn assess(
    report: &mut SewReport,
    exact: &ExactGeometry,
    topology: &Topology,
    map: &CleanMap,
    areas: &[f64],
    area_scale: f64,
) -> Vec<String> {
    let nf = exact.faces.len();
    let name = |f: usize| exact.faces[f].0;
    let face = |t: usize| exact.triangle_face[t] as usize;
    let mut pairs = HashSet::new();
    for (t, n) in topology.neighbors.iter().enumerate() {
        for &h in n {
            if h < NON_MANIFOLD && face(h as usize) != face(t) {
                pairs.insert((face(t).min(face(h as usize)), face(t).max(face(h as usize))));
            }
        }
    }
    report.seams = pairs.len();
    // Per face: the area kept and reversed.
    let (mut kept, mut reversed) = (vec![0.0; nf], vec![0.0; nf]);
    for (t, &a) in areas.iter().enumerate() {
        if map.reversed[t] {
            reversed[face(t)] += a;
        } else {
            kept[face(t)] += a;
        }
    }
    report.reversed_faces = (0..nf).filter(|&f| reversed[f] > kept[f]).map(name).collect();
    let mut ambiguous: Vec<usize> = (0..nf).filter(|&f| reversed[f] > 0.0 && kept[f] > 0.0).collect();
    let mut warnings: Vec<String> = ambiguous
        .iter()
        .map(|&f| {
            format!(
                "face {}: its pieces were oriented apart ({:.6} of its area as read, {:.6} reversed): the tool side                  on it is ambiguous",
                name(f),
                kept[f] * area_scale,
                reversed[f] * area_scale
            )
        })
        .collect();
    // Per component: its faces, whether it is closed, non-orientable, and the areas of both windings.
    let nc = topology.components;
    let mut faces: Vec<Vec<usize>> = vec![Vec::new(); nc];
    let mut open = vec![false; nc];
    let mut conflict = vec![false; nc];
    let (mut agree, mut against) = (vec![0.0; nc], vec![0.0; nc]);
    for (t, &a) in areas.iter().enumerate() {
        let c = topology.face_component[t] as usize;
        faces[c].push(face(t));
        open[c] |= topology.neighbors[t].contains(&BOUNDARY);
        conflict[c] |= map.non_orientable[t];
        if map.reversed[t] {
            against[c] += a;
        } else {
            agree[c] += a;
        }
    }
    let list = |fs: &[usize]| fs.iter().map(|&f| name(f).to_string()).collect::<Vec<_>>().join(", ");
    for c in 0..nc {
        let fs = &mut faces[c];
        fs.sort_unstable();
        fs.dedup();
        if conflict[c] {
            ambiguous.extend(fs.iter().copied());
            warnings.push(format!(
                "faces {} form a non-orientable sheet: the tool side on them is ambiguous",
                list(fs)
            ));
        } else if open[c] && against[c] > 0.0 && (agree[c] - against[c]).abs() <= TIE * (agree[c] + against[c]) {
            ambiguous.extend(fs.iter().copied());
            let (turned, stayed): (Vec<usize>, Vec<usize>) =
                fs.iter().partition(|&&f| report.reversed_faces.contains(&name(f)));
            warnings.push(format!(
                "the tool side on faces {} is ambiguous: their sheet is open and its faces disagree, with areas \
                 within {:.0}% of each other ({:.6} as read, {:.6} reversed); the tool is on the side of faces {}{}; \
                 --flip takes the other",
                list(fs),
                100.0 * TIE,
                agree[c] * area_scale,
                against[c] * area_scale,
                list(&stayed),
                if turned.is_empty() {
                    String::new()
                } else {
                    format!(" (faces {} reversed)", list(&turned))
                },
            ));
        }
    }
    ambiguous.sort_unstable();
    ambiguous.dedup();
    report.ambiguous_faces = ambiguous.into_iter().map(name).collect();
    warnings
}
