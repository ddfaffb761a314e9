//! DIR/scene.glb: the input surface and the patches of a fit as one binary glTF 2.0 file, model units.
//!
//! The node tree: a root "conefit" whose translation is the model-space centre of the surface (the vertex data
//! are stored relative to it, so that float32 keeps its precision far from the origin) and, when the model's
//! unit is known, whose scale takes model units to the metres glTF is in (translation and scale then in metres;
//! an unknown unit is left unscaled and named in the root's extras), with the children
//! "surface" (vertex colours by the signed error of `SurfaceMaps`) and, per patch K (its index into
//! `Atlas::patches`, as in the report), "patch K" with the children "patch K envelope" (vertex colours by the
//! distance of the envelope to the surface), "patch K axis" (the ruled surface of the axis, eq. 18) and
//! "patch K tool at P%" (the tool at [`TOOL_POSITIONS`] times evenly over the motion, from its start to its
//! end). A node whose mesh would be empty (an envelope without any characteristic) has no mesh.
//!
//! Every primitive has float32 POSITION (with min and max) and NORMAL (smooth, split at creases sharper than
//! [`CREASE_DEGREES`]) and u32 indices; the coloured ones have COLOR_0 as normalised unsigned-byte RGBA, in
//! linear RGB as glTF wants (the colour scales of `maps` are sRGB). Every accessor has its own tightly packed
//! buffer view, 4-byte aligned, in the one binary buffer; every accessor carries min and max.

use super::maps::{error_colour, patch_colour, SurfaceMaps};
use super::mesh::{axis_surface, patch_envelopes, tool_mesh, AXIS_SAMPLES, TOOL_SEGMENTS};
use crate::export::write::{write_atomic, WriteError};
use crate::geom::DVec3;
use crate::surface::topology::VertexFaces;
use crate::surface::Surface;
use crate::Fit;
use serde_json::{json, Value};
use std::path::Path;

/// Tool positions shown per patch.
pub const TOOL_POSITIONS: usize = 5;
/// Adjacent triangles meeting at a sharper angle than this get separate normals (the rims of the tool).
pub const CREASE_DEGREES: f64 = 45.0;

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const UNSIGNED_BYTE: u32 = 5121;
const UNSIGNED_INT: u32 = 5125;
const FLOAT: u32 = 5126;
const GLB_MAGIC: u32 = 0x4654_6c67;
const CHUNK_JSON: u32 = 0x4e4f_534a;
const CHUNK_BIN: u32 = 0x004e_4942;

/// An sRGB colour channel in linear RGB, [0, 1].
fn linear(c: u8) -> f64 {
    let c = c as f64 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// An sRGB colour as the linear, normalised RGBA bytes of COLOR_0 (opaque).
fn vertex_colour(c: [u8; 3]) -> [u8; 4] {
    let [r, g, b] = c.map(|x| (linear(x) * 255.0).round() as u8);
    [r, g, b, 255]
}

/// A mesh with one normal (and colour) per vertex, vertices split where the normal must jump.
#[derive(Debug, Default)]
struct Shaded {
    positions: Vec<DVec3>,
    normals: Vec<DVec3>,
    colours: Vec<[u8; 4]>,
    triangles: Vec<[u32; 3]>,
}

/// Smooth vertex normals, split at creases: at each corner of a triangle the normal is the area-weighted sum of
/// the normals of the triangles around that vertex that lie within the crease angle of the corner's own, and
/// corners of a vertex with the same normal share one output vertex. Vertices no triangle uses are dropped.
fn shade(positions: &[DVec3], triangles: &[[u32; 3]], colours: Option<&[[u8; 4]]>, crease_cos: f64) -> Shaded {
    let n = positions.len();
    let around = VertexFaces::build(triangles, n);
    let weighted: Vec<DVec3> = triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            (b - a).cross(c - a)
        })
        .collect();
    let unit: Vec<DVec3> = weighted.iter().map(|w| w.normalize_or_zero()).collect();
    let mut out = Shaded {
        triangles: vec![[u32::MAX; 3]; triangles.len()],
        ..Default::default()
    };
    let mut local: Vec<(DVec3, u32)> = Vec::new();
    for v in 0..n {
        let faces = around.of(v as u32);
        if faces.is_empty() {
            continue;
        }
        local.clear();
        let all: DVec3 = faces.iter().map(|&g| weighted[g as usize]).sum();
        let fallback = all.normalize_or(DVec3::Z);
        for (k, &f) in faces.iter().enumerate() {
            // A triangle with a repeated vertex lists it twice; its corners were set the first time.
            if k > 0 && faces[k - 1] == f {
                continue;
            }
            let own = unit[f as usize];
            let sum: DVec3 = faces
                .iter()
                .enumerate()
                .filter(|&(i, &g)| (i == 0 || faces[i - 1] != g) && unit[g as usize].dot(own) >= crease_cos)
                .map(|(_, &g)| weighted[g as usize])
                .sum();
            let normal = sum.normalize_or(fallback);
            let index = match local.iter().find(|(m, _)| *m == normal) {
                Some(&(_, i)) => i,
                None => {
                    let i = out.positions.len() as u32;
                    out.positions.push(positions[v]);
                    out.normals.push(normal);
                    if let Some(c) = colours {
                        out.colours.push(c[v]);
                    }
                    local.push((normal, i));
                    i
                }
            };
            for (corner, &w) in triangles[f as usize].iter().enumerate() {
                if w as usize == v {
                    out.triangles[f as usize][corner] = index;
                }
            }
        }
    }
    out
}

/// A glTF document being assembled with its binary buffer.
#[derive(Default)]
struct Scene {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    meshes: Vec<Value>,
    materials: Vec<Value>,
    nodes: Vec<Value>,
}

impl Scene {
    /// A buffer view of `bytes`, appended to the buffer at a 4-byte boundary.
    fn view(&mut self, bytes: &[u8], target: u32) -> usize {
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.bin.resize(self.bin.len().next_multiple_of(4), 0);
        self.views.push(json!({
            "buffer": 0,
            "byteOffset": offset,
            "byteLength": bytes.len(),
            "target": target,
        }));
        self.views.len() - 1
    }

    fn accessor(
        &mut self,
        view: usize,
        component: u32,
        normalized: bool,
        kind: &str,
        count: usize,
        range: [Value; 2],
    ) -> usize {
        let [min, max] = range;
        let mut a = json!({
            "bufferView": view,
            "componentType": component,
            "count": count,
            "type": kind,
            "min": min,
            "max": max,
        });
        if normalized {
            a["normalized"] = json!(true);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    /// A VEC3 float accessor with its per-component min and max.
    fn vectors(&mut self, data: &[DVec3]) -> usize {
        let data: Vec<[f32; 3]> = data.iter().map(|p| p.to_array().map(|x| x as f32)).collect();
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        let mut bytes = Vec::with_capacity(12 * data.len());
        for p in &data {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
                bytes.extend_from_slice(&p[k].to_le_bytes());
            }
        }
        let view = self.view(&bytes, ARRAY_BUFFER);
        let range = [lo, hi].map(|v| json!(v.map(f64::from)));
        self.accessor(view, FLOAT, false, "VEC3", data.len(), range)
    }

    /// A normalised unsigned-byte VEC4 accessor (its min and max in the stored integers, as glTF says).
    fn colours(&mut self, data: &[[u8; 4]]) -> usize {
        let (mut lo, mut hi) = ([u8::MAX; 4], [0u8; 4]);
        for c in data {
            for k in 0..4 {
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
            }
        }
        let view = self.view(data.as_flattened(), ARRAY_BUFFER);
        self.accessor(view, UNSIGNED_BYTE, true, "VEC4", data.len(), [json!(lo), json!(hi)])
    }

    fn indices(&mut self, triangles: &[[u32; 3]]) -> usize {
        let flat = triangles.as_flattened();
        let (lo, hi) = flat.iter().fold((u32::MAX, 0), |(lo, hi), &i| (lo.min(i), hi.max(i)));
        let bytes: Vec<u8> = flat.iter().flat_map(|i| i.to_le_bytes()).collect();
        let view = self.view(&bytes, ELEMENT_ARRAY_BUFFER);
        self.accessor(
            view,
            UNSIGNED_INT,
            false,
            "SCALAR",
            flat.len(),
            [json!([lo]), json!([hi])],
        )
    }

    /// A material: metal-free and rough, `rgba` in linear RGB; blended when it is not opaque.
    fn material(&mut self, name: &str, rgba: [f64; 4], double_sided: bool) -> usize {
        let mut m = json!({
            "name": name,
            "pbrMetallicRoughness": {
                "baseColorFactor": rgba,
                "metallicFactor": 0.0,
                "roughnessFactor": 0.8,
            },
            "doubleSided": double_sided,
        });
        if rgba[3] < 1.0 {
            m["alphaMode"] = json!("BLEND");
        }
        self.materials.push(m);
        self.materials.len() - 1
    }

    /// A triangle mesh (positions relative to the root's translation, sRGB vertex colours if any), or None when
    /// it has no triangles.
    fn mesh(
        &mut self,
        name: &str,
        positions: &[DVec3],
        triangles: &[[u32; 3]],
        colours: Option<&[[u8; 3]]>,
        material: usize,
    ) -> Result<Option<usize>, String> {
        if triangles.is_empty() {
            return Ok(None);
        }
        if let Some(k) = positions.iter().position(|p| !p.is_finite()) {
            return Err(format!("{name}: vertex {k} is not finite ({})", positions[k]));
        }
        if let Some(t) = triangles
            .iter()
            .find(|t| t.iter().any(|&i| i as usize >= positions.len()))
        {
            return Err(format!(
                "{name}: triangle {t:?} refers past the {} vertices",
                positions.len()
            ));
        }
        if let Some(c) = colours {
            if c.len() != positions.len() {
                return Err(format!("{name}: {} colours for {} vertices", c.len(), positions.len()));
            }
        }
        let linear: Option<Vec<[u8; 4]>> = colours.map(|c| c.iter().map(|&c| vertex_colour(c)).collect());
        let crease = CREASE_DEGREES.to_radians().cos();
        let s = shade(positions, triangles, linear.as_deref(), crease);
        let mut attributes = json!({
            "POSITION": self.vectors(&s.positions),
            "NORMAL": self.vectors(&s.normals),
        });
        if linear.is_some() {
            attributes["COLOR_0"] = json!(self.colours(&s.colours));
        }
        let indices = self.indices(&s.triangles);
        self.meshes.push(json!({
            "name": name,
            "primitives": [{
                "attributes": attributes,
                "indices": indices,
                "material": material,
                "mode": 4,
            }],
        }));
        Ok(Some(self.meshes.len() - 1))
    }

    /// Reserves a node, to be filled by [`Scene::set_node`] once its children exist.
    fn reserve_node(&mut self) -> usize {
        self.nodes.push(Value::Null);
        self.nodes.len() - 1
    }

    fn set_node(&mut self, id: usize, name: &str, mesh: Option<usize>, children: Vec<usize>) {
        let mut node = json!({ "name": name });
        if let Some(m) = mesh {
            node["mesh"] = json!(m);
        }
        if !children.is_empty() {
            node["children"] = json!(children);
        }
        self.nodes[id] = node;
    }

    /// A leaf node with a mesh (or none).
    fn leaf(&mut self, name: &str, mesh: Option<usize>) -> usize {
        let id = self.reserve_node();
        self.set_node(id, name, mesh, Vec::new());
        id
    }

    /// The binary glTF: header, JSON chunk (padded with spaces) and BIN chunk (the buffer, 4-byte aligned).
    fn into_glb(self, roots: &[usize]) -> Result<Vec<u8>, String> {
        let mut doc = json!({
            "asset": { "version": "2.0", "generator": "conefit" },
            "scene": 0,
            "scenes": [{ "name": "conefit", "nodes": roots }],
            "nodes": self.nodes,
        });
        for (key, list) in [
            ("meshes", self.meshes),
            ("materials", self.materials),
            ("accessors", self.accessors),
            ("bufferViews", self.views),
        ] {
            if !list.is_empty() {
                doc[key] = Value::Array(list);
            }
        }
        if !self.bin.is_empty() {
            doc["buffers"] = json!([{ "byteLength": self.bin.len() }]);
        }
        let mut text = serde_json::to_vec(&doc).map_err(|e| format!("cannot encode the glTF JSON: {e}"))?;
        text.resize(text.len().next_multiple_of(4), b' ');
        let bin_chunk = if self.bin.is_empty() { 0 } else { 8 + self.bin.len() };
        let total = 12 + 8 + text.len() + bin_chunk;
        let total32 = u32::try_from(total).map_err(|_| format!("{total} bytes are too many for one GLB file"))?;
        let mut out = Vec::with_capacity(total);
        for word in [GLB_MAGIC, 2, total32, text.len() as u32, CHUNK_JSON] {
            out.extend_from_slice(&word.to_le_bytes());
        }
        out.extend_from_slice(&text);
        if !self.bin.is_empty() {
            out.extend_from_slice(&(self.bin.len() as u32).to_le_bytes());
            out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
            out.extend_from_slice(&self.bin);
        }
        Ok(out)
    }
}

/// The colour of patch K as a linear RGBA base colour.
fn patch_rgba(k: usize, alpha: f64) -> [f64; 4] {
    let [r, g, b] = patch_colour(Some(k as u32)).map(linear);
    [r, g, b, alpha]
}

/// The scene of a fit as GLB bytes (see the module documentation).
fn scene_glb(surface: &Surface, fit: &Fit, maps: &SurfaceMaps) -> Result<Vec<u8>, String> {
    let (atlas, cone) = (&fit.atlas, &fit.internal_tool().cone);
    let nz = surface.normalization;
    let vertices = maps.positions.len();
    if maps.error.len() != vertices {
        return Err(format!(
            "the error map has {} values for the {vertices} vertices of the surface",
            maps.error.len()
        ));
    }
    let local = |p: DVec3| p - nz.center;
    let mut scene = Scene::default();
    let root = scene.reserve_node();
    let by_error = scene.material("error colours", [1.0; 4], true);
    let positions: Vec<DVec3> = maps.positions.iter().map(|&p| local(nz.to_model(p))).collect();
    let colours = maps.error_colours();
    let mesh = scene.mesh("surface", &positions, &maps.triangles, Some(&colours), by_error)?;
    let mut children = vec![scene.leaf("surface", mesh)];
    for (k, env) in patch_envelopes(surface, fit) {
        let motion = &atlas.patches[k].motion;
        let patch = scene.reserve_node();
        let mut parts = Vec::new();
        let name = format!("patch {k} envelope");
        let positions: Vec<DVec3> = env.positions.iter().map(|&p| local(p)).collect();
        let colours: Vec<[u8; 3]> = env.distance.iter().map(|&e| error_colour(e, maps.tolerance)).collect();
        let mesh = scene.mesh(&name, &positions, &env.triangles, Some(&colours), by_error)?;
        parts.push(scene.leaf(&name, mesh));
        let name = format!("patch {k} axis");
        let material = scene.material(&name, patch_rgba(k, 0.6), true);
        let (positions, triangles) = axis_surface(motion, &nz, AXIS_SAMPLES);
        let positions: Vec<DVec3> = positions.into_iter().map(local).collect();
        let mesh = scene.mesh(&name, &positions, &triangles, None, material)?;
        parts.push(scene.leaf(&name, mesh));
        let material = scene.material(&format!("patch {k} tool"), patch_rgba(k, 0.35), false);
        let (t0, t1) = motion.range();
        for i in 0..TOOL_POSITIONS {
            let f = i as f64 / (TOOL_POSITIONS - 1).max(1) as f64;
            let name = format!("patch {k} tool at {:.0}%", 100.0 * f);
            let (positions, triangles) = tool_mesh(motion, cone, &nz, t0 + f * (t1 - t0), TOOL_SEGMENTS);
            let positions: Vec<DVec3> = positions.into_iter().map(local).collect();
            let mesh = scene.mesh(&name, &positions, &triangles, None, material)?;
            parts.push(scene.leaf(&name, mesh));
        }
        scene.set_node(patch, &format!("patch {k}"), None, parts);
        children.push(patch);
    }
    scene.set_node(root, "conefit", None, children);
    // glTF's unit is the metre: a model of known unit is scaled to it on the root (the data stay in model units
    // relative to the centre: world = metres per unit x (centre + local)); an unknown unit is left as it is.
    let metres = fit.unit.metres();
    let s = metres.unwrap_or(1.0);
    scene.nodes[root]["translation"] = json!((s * nz.center).to_array());
    if metres.is_some() {
        scene.nodes[root]["scale"] = json!([s, s, s]);
    }
    scene.nodes[root]["extras"] = json!({
        "units": fit.unit.name(),
        "metres_per_unit": metres,
        "scale": nz.scale,
        "tolerance": nz.length_to_model(maps.tolerance),
        "selected": atlas.selected,
    });
    scene.into_glb(&[root])
}

/// Writes one binary glTF 2.0 file `path` (DIR/scene.glb) atomically: the input surface coloured by
/// `maps.error`, and per patch its envelope, axis ruled surface and the tool at [`TOOL_POSITIONS`]
/// times (see the module documentation for the node tree); model units.
pub fn write_scene(path: &Path, surface: &Surface, fit: &Fit, maps: &SurfaceMaps) -> Result<(), WriteError> {
    let glb = scene_glb(surface, fit, maps).map_err(|message| WriteError {
        path: path.to_path_buf(),
        message,
    })?;
    write_atomic(path, |w| w.write_all(&glb))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unit cube, 8 vertices and 12 triangles wound outwards.
    fn cube() -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let p: Vec<DVec3> = (0..8)
            .map(|i| DVec3::new((i & 1) as f64, ((i >> 1) & 1) as f64, (i >> 2) as f64))
            .collect();
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let t = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        (p, t)
    }

    #[test]
    fn creases_split_and_smooth_parts_do_not() {
        let (p, t) = cube();
        let crease = CREASE_DEGREES.to_radians().cos();
        let s = shade(&p, &t, None, crease);
        // Every corner of the cube gets three normals, one per face, each an axis direction pointing out.
        assert_eq!((s.positions.len(), s.triangles.len()), (24, 12));
        for tri in &s.triangles {
            let [a, b, c] = tri.map(|i| s.positions[i as usize]);
            let face = (b - a).cross(c - a).normalize();
            for &i in tri {
                assert!(s.normals[i as usize].distance(face) < 1e-15);
            }
            let centre = (a + b + c) / 3.0 - DVec3::splat(0.5);
            assert!(face.dot(centre) > 0.0);
        }
        // A gently curved grid keeps one vertex each, with colours carried along.
        let (n, m) = (6, 5);
        let grid: Vec<DVec3> = (0..n * m)
            .map(|k| {
                let (i, j) = ((k / m) as f64 * 0.1, (k % m) as f64 * 0.1);
                DVec3::new(i, j, 0.3 * i * i)
            })
            .collect();
        let mut tris = Vec::new();
        for i in 0..n - 1 {
            for j in 0..m - 1 {
                let id = |a: usize, b: usize| (a * m + b) as u32;
                tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        let colours: Vec<[u8; 4]> = (0..n * m).map(|k| [k as u8, 0, 0, 255]).collect();
        let s = shade(&grid, &tris, Some(&colours), crease);
        assert_eq!(s.positions.len(), n * m);
        for (k, x) in s.positions.iter().enumerate() {
            let v = grid.iter().position(|g| g == x).unwrap();
            assert_eq!(s.colours[k], colours[v]);
            assert!(s.normals[k].z > 0.9 && (s.normals[k].length() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn colours_are_linearised() {
        assert_eq!(vertex_colour([0, 255, 188]), [0, 255, 128, 255]);
        assert!((linear(247) - 0.930).abs() < 1e-3);
    }

    #[test]
    fn a_small_scene_is_valid_gltf() {
        let (p, t) = cube();
        let mut scene = Scene::default();
        let root = scene.reserve_node();
        let m = scene.material("grey", [0.5, 0.5, 0.5, 0.4], false);
        let colours: Vec<[u8; 3]> = (0..8).map(|i| [30 * i as u8, 0, 255]).collect();
        let a = scene.mesh("cube", &p, &t, Some(&colours), m).unwrap();
        let b = scene.mesh("empty", &p, &[], None, m).unwrap();
        assert!(b.is_none());
        let shifted: Vec<DVec3> = p.iter().map(|x| *x * 3.0 + DVec3::X).collect();
        let c = scene.mesh("big", &shifted, &t[..3], None, m).unwrap();
        let leaves = vec![scene.leaf("cube", a), scene.leaf("nothing", b), scene.leaf("big", c)];
        scene.set_node(root, "root", None, leaves);
        assert!(scene.mesh("bad", &[DVec3::NAN; 3], &[[0, 1, 2]], None, m).is_err());
        assert!(scene.mesh("bad", &p, &[[0, 1, 8]], None, m).is_err());
        let glb = scene.into_glb(&[root]).unwrap();
        assert_eq!(glb.len() % 4, 0);
        assert_eq!(u32::from_le_bytes(glb[8..12].try_into().unwrap()) as usize, glb.len());
        let doc = ::gltf::Gltf::from_slice(&glb).unwrap();
        assert_eq!(doc.nodes().count(), 4);
        assert_eq!(doc.meshes().count(), 2);
        let blob = doc.blob.as_ref().unwrap();
        assert_eq!(doc.buffers().next().unwrap().length(), blob.len());
        let cube = doc.meshes().next().unwrap().primitives().next().unwrap();
        let reader = cube.reader(|_| Some(blob));
        let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
        assert_eq!(positions.len(), 24);
        let colours: Vec<[u8; 4]> = reader.read_colors(0).unwrap().into_rgba_u8().collect();
        assert_eq!(colours[0][3], 255);
        assert_eq!(reader.read_indices().unwrap().into_u32().count(), 36);
        let bounds = cube.bounding_box();
        assert_eq!((bounds.min, bounds.max), ([0.0; 3], [1.0; 3]));
    }
}
