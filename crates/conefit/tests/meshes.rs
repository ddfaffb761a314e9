//! The meshes of a fit: the envelope of the true motion of an exact envelope lies on it and covers what it
//! sweeps; the PLY files and the glTF scene of a real fit read back, with consistent counts, names, bounds and
//! chunk lengths.

mod common;

use common::TOL;
use conefit::export::gltf::{write_scene, TOOL_POSITIONS};
use conefit::export::maps::SurfaceMaps;
use conefit::export::mesh::{envelope, patch_envelopes, ENVELOPE_SAMPLES};
use conefit::geom::DVec3;
use conefit::surface::read::read_mesh_file;
use conefit::synth::{ExactCase, TrueMotion};
use conefit::{Atlas, Fit, Surface, SurfaceOptions};
use std::sync::OnceLock;
use std::time::Instant;

struct Fixture {
    case: &'static ExactCase,
    fit: &'static Fit,
    atlas: &'static Atlas,
    maps: SurfaceMaps,
}

/// The demo fit (the default general exact envelope, cone extended to 1.3 L) and its maps.
fn fit() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let demo = common::demo();
        assert!(!demo.fit.atlas.selected.is_empty());
        let maps = SurfaceMaps::new(&demo.case.surface, &demo.fit);
        Fixture {
            case: &demo.case,
            fit: &demo.fit,
            atlas: &demo.fit.atlas,
            maps,
        }
    })
}

fn area(p: &[DVec3], t: &[[u32; 3]]) -> f64 {
    t.iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| p[i as usize]);
            0.5 * (b - a).cross(c - a).length()
        })
        .sum()
}

#[test]
fn envelope_of_the_true_motion_lies_on_and_covers_the_exact_envelope() {
    let case = ExactCase::new(TrueMotion::default_general(), 1.3).unwrap();
    let nz = case.surface.normalization;
    let (t0, t1) = (0.2, 0.8);
    let truth = case.true_motion(t0, t1, 20);
    let t = Instant::now();
    let env = envelope(&case.surface, &truth, &case.cone, ENVELOPE_SAMPLES);
    let elapsed = t.elapsed().as_secs_f64();
    let (m, n) = ENVELOPE_SAMPLES;
    assert_eq!(env.missing, 0);
    assert_eq!(
        (env.positions.len(), env.triangles.len()),
        (m * n, 2 * (m - 1) * (n - 1))
    );
    // On the surface: the footpoint distance of every vertex, internal units.
    let mut worst = 0.0f64;
    for (x, d) in env.positions.iter().zip(&env.distance) {
        let f = case.surface.footpoint(nz.to_internal(*x));
        assert!(!f.on_boundary);
        assert!((f.distance - d.abs()).abs() < 1e-12);
        worst = worst.max(f.distance);
    }
    eprintln!("envelope of the true motion ({elapsed:.3} s): largest footpoint distance {worst:.2e} (internal)");
    assert!(worst < 0.05 * TOL, "an envelope vertex lies {worst:e} off the surface");

    // Covers what the motion sweeps: the exact surface's grid (241 x 151 samples over t in [0, 1] and the
    // body-frame z in [-0.65 L, 0.65 L]) between t = 0.2 and 0.8 and z in [-L/2, L/2] (p to q), cells cut by
    // z = -+L/2 counted by the part of their z interval inside.
    let (nt, nzs) = case.spec.resolution;
    let grid = &case.envelope.positions;
    let half = 0.5 * case.spec.extend;
    let z = |j: usize| -half + 2.0 * half * j as f64 / (nzs - 1) as f64;
    let (i0, i1) = (
        (t0 * (nt - 1) as f64).round() as usize,
        (t1 * (nt - 1) as f64).round() as usize,
    );
    let mut swept = 0.0;
    for i in i0..i1 {
        for j in 0..nzs - 1 {
            let inside = (z(j + 1).min(0.5) - z(j).max(-0.5)).max(0.0) / (z(j + 1) - z(j));
            let id = |a: usize, b: usize| (a * nzs + b) as u32;
            let cell = [
                [id(i, j), id(i + 1, j), id(i + 1, j + 1)],
                [id(i, j), id(i + 1, j + 1), id(i, j + 1)],
            ];
            swept += inside * area(grid, &cell);
        }
    }
    let got = area(&env.positions, &env.triangles);
    eprintln!(
        "envelope area {got:.6} vs swept area {swept:.6} (model units): ratio {:.6}",
        got / swept
    );
    assert!((got / swept - 1.0).abs() < 2e-3, "area {got} vs {swept}");
    // And every surface vertex well inside that part lies on the envelope mesh.
    let mesh = Surface::from_triangles(&env.positions, &env.triangles, &SurfaceOptions::default()).unwrap();
    let enz = mesh.normalization;
    let mut farthest = 0.0f64;
    let mut checked = 0;
    for i in i0 + 2..=i1 - 2 {
        for j in 0..nzs {
            if z(j).abs() > 0.48 {
                continue;
            }
            let x = grid[i * nzs + j];
            let f = mesh.footpoint(enz.to_internal(x));
            assert!(
                !f.on_boundary,
                "the envelope ends before the surface sample at row {i}, column {j}"
            );
            farthest = farthest.max(nz.length_to_internal(enz.length_to_model(f.distance)));
            checked += 1;
        }
    }
    eprintln!(
        "{checked} surface vertices of the swept part: farthest from the envelope mesh {farthest:.2e} (internal)"
    );
    assert!(
        farthest < 0.05 * TOL,
        "a swept surface vertex lies {farthest:e} off the envelope"
    );
}

#[test]
fn mesh_files_read_back() {
    let f = fit();
    let dir = tempfile::tempdir().unwrap();
    let t = Instant::now();
    let paths = conefit::export::mesh::write_meshes(dir.path(), &f.case.surface, f.fit, &f.maps).unwrap();
    let elapsed = t.elapsed().as_secs_f64();
    let envelopes = patch_envelopes(&f.case.surface, f.fit);
    assert_eq!(paths.len(), envelopes.len() + 2);
    // The surface as the maps are drawn on it: refined where its triangles are long.
    let surface_triangles = f.maps.triangles.len();
    assert!(surface_triangles >= f.case.surface.mesh.triangles.len());
    let mut expected: Vec<(String, usize, usize)> = envelopes
        .iter()
        .map(|(k, e)| (format!("patch-{k}-envelope.ply"), e.positions.len(), e.triangles.len()))
        .collect();
    for name in ["surface-error.ply", "surface-patches.ply"] {
        expected.push((name.into(), f.maps.positions.len(), surface_triangles));
    }
    let mut total = 0;
    for (path, (name, vertices, triangles)) in paths.iter().zip(&expected) {
        assert_eq!(path.file_name().unwrap().to_str().unwrap(), name);
        let bytes = std::fs::read(path).unwrap();
        total += bytes.len();
        let header_end = bytes.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
        let header = std::str::from_utf8(&bytes[..header_end]).unwrap();
        assert!(
            header.contains(&format!("element vertex {vertices}\n")),
            "{name}: {header}"
        );
        assert!(header.contains("property uchar red\nproperty uchar green\nproperty uchar blue\n"));
        // 3 doubles and 3 colour bytes per vertex and its scalars (an envelope: its distance, a double; the
        // surface: error, a double, patch, an int, and buried, a byte), a count byte and 3 ints per triangle.
        let surface = name.starts_with("surface");
        let scalars = if surface {
            assert!(
                header.contains("property double error\nproperty int patch\nproperty uchar buried\nelement face"),
                "{header}"
            );
            13
        } else {
            assert!(header.contains("property double distance\nelement face"), "{header}");
            8
        };
        assert_eq!(
            bytes.len(),
            header_end + (27 + scalars) * vertices + 13 * triangles,
            "{name}"
        );
        if surface {
            // The numbers are the maps' in model units: read them back at every vertex.
            let nz = f.case.surface.normalization;
            let stride = 27 + scalars;
            for v in 0..*vertices {
                let at = header_end + v * stride + 27;
                let e = f64::from_le_bytes(bytes[at..at + 8].try_into().unwrap());
                let p = i32::from_le_bytes(bytes[at + 8..at + 12].try_into().unwrap());
                let want = nz.length_to_model(f.maps.error[v]);
                assert!(
                    e == want || (e.is_nan() && want.is_nan()),
                    "{name} vertex {v}: {e} vs {want}"
                );
                assert_eq!(p, f.maps.patch[v].map_or(-1, |k| k as i32), "{name} vertex {v}");
                assert_eq!(bytes[at + 12], u8::from(f.maps.buried.get(v).copied().unwrap_or(false)));
            }
        }
        let (raw, _) = read_mesh_file(path).unwrap();
        assert_eq!(
            (raw.positions.len(), raw.triangles.len()),
            (*vertices, *triangles),
            "{name}"
        );
        eprintln!(
            "{name}: {vertices} vertices, {triangles} triangles, {} bytes",
            bytes.len()
        );
    }
    eprintln!("write_meshes: {} files, {total} bytes, {elapsed:.3} s", paths.len());
    // The input surface in model units: it reads back where the synthesised envelope was.
    let (raw, _) = read_mesh_file(&paths[envelopes.len()]).unwrap();
    let worst = raw
        .positions
        .iter()
        .zip(&f.case.envelope.positions)
        .map(|(a, b)| a.distance(*b))
        .fold(0.0, f64::max);
    assert!(worst < 1e-12, "{worst:e}");
    // The envelopes of fitted patches lie on the surface: most of their vertices within the tolerance.
    for (k, e) in &envelopes {
        let within = e.distance.iter().filter(|d| d.abs() <= TOL).count() as f64 / e.distance.len() as f64;
        eprintln!(
            "patch {k}: {:.1}% of the envelope vertices within the tolerance",
            100.0 * within
        );
        assert!(within > 0.9, "patch {k}: only {within} within the tolerance");
    }
}

/// The data of an accessor as f64 per component, read from the blob by its view, offset and stride.
fn accessor_values(a: &gltf::Accessor, blob: &[u8]) -> Vec<Vec<f64>> {
    let view = a.view().unwrap();
    let comps = a.dimensions().multiplicity();
    let size = a.data_type().size();
    let stride = view.stride().unwrap_or(comps * size);
    let base = view.offset() + a.offset();
    assert!(base + stride * (a.count() - 1) + comps * size <= view.offset() + view.length());
    assert_eq!(base % size, 0);
    (0..a.count())
        .map(|i| {
            (0..comps)
                .map(|c| {
                    let o = base + i * stride + c * size;
                    let b = &blob[o..o + size];
                    match a.data_type() {
                        gltf::accessor::DataType::F32 => f32::from_le_bytes(b.try_into().unwrap()) as f64,
                        gltf::accessor::DataType::U32 => u32::from_le_bytes(b.try_into().unwrap()) as f64,
                        gltf::accessor::DataType::U16 => u16::from_le_bytes(b.try_into().unwrap()) as f64,
                        gltf::accessor::DataType::U8 => b[0] as f64,
                        other => panic!("unexpected component type {other:?}"),
                    }
                })
                .collect()
        })
        .collect()
}

#[test]
fn scene_is_valid_gltf_with_consistent_accessors() {
    let f = fit();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.glb");
    let t = Instant::now();
    write_scene(&path, &f.case.surface, f.fit, &f.maps).unwrap();
    let elapsed = t.elapsed().as_secs_f64();
    let bytes = std::fs::read(&path).unwrap();
    eprintln!("scene.glb: {} bytes, {elapsed:.3} s", bytes.len());
    // The container: header, a JSON chunk and a BIN chunk, little-endian, 4-byte aligned.
    let word = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap()) as usize;
    assert_eq!(&bytes[0..4], b"glTF");
    assert_eq!((word(4), word(8)), (2, bytes.len()));
    let json_len = word(12);
    assert_eq!((&bytes[16..20], json_len % 4), (&b"JSON"[..], 0));
    let bin_at = 20 + json_len;
    let bin_len = word(bin_at);
    assert_eq!((&bytes[bin_at + 4..bin_at + 8], bin_len % 4), (&b"BIN\0"[..], 0));
    assert_eq!(bin_at + 8 + bin_len, bytes.len());

    let doc = gltf::Gltf::from_slice(&bytes).unwrap();
    // (The gltf crate reads names only with its "names" feature: read them from the JSON chunk.)
    let json: serde_json::Value = serde_json::from_slice(&bytes[20..bin_at]).unwrap();
    let name_of = |n: &gltf::Node| json["nodes"][n.index()]["name"].as_str().unwrap().to_string();
    assert_eq!(doc.as_json().asset.version, "2.0");
    assert_eq!(doc.as_json().asset.generator.as_deref(), Some("conefit"));
    let blob = doc.blob.as_deref().unwrap();
    let buffer = doc.buffers().next().unwrap();
    assert_eq!(
        (doc.buffers().count(), buffer.length(), blob.len()),
        (1, bin_len, bin_len)
    );
    // Nodes: the root, the surface, and per patch its node with the envelope, axis and tools.
    let selected: Vec<usize> = (0..f.atlas.patches.len()).collect();
    let selected = &selected;
    assert_eq!(doc.nodes().count(), 2 + selected.len() * (3 + TOOL_POSITIONS));
    let scene = doc.default_scene().unwrap();
    let roots: Vec<gltf::Node> = scene.nodes().collect();
    assert_eq!(roots.len(), 1);
    let root = &roots[0];
    assert_eq!(name_of(root), "conefit");
    let nz = f.case.surface.normalization;
    let (translation, _, scale) = root.transform().decomposed();
    assert_eq!(translation, nz.center.to_array().map(|x| x as f32));
    assert_eq!(scale, [1.0; 3], "an unknown unit is not scaled");
    assert_eq!(json["nodes"][root.index()]["extras"]["units"], "unknown");
    // A model in millimetres: scaled to metres on the root, translation in metres.
    let mut in_mm = f.fit.clone();
    in_mm.unit = conefit::surface::unit::LengthUnit::Mm;
    let mm_path = dir.path().join("mm.glb");
    write_scene(&mm_path, &f.case.surface, &in_mm, &f.maps).unwrap();
    let mm = gltf::Gltf::from_slice(&std::fs::read(&mm_path).unwrap()).unwrap();
    let (t_mm, _, s_mm) = mm
        .default_scene()
        .unwrap()
        .nodes()
        .next()
        .unwrap()
        .transform()
        .decomposed();
    assert_eq!(s_mm, [0.001f32; 3]);
    assert_eq!(t_mm, (0.001 * nz.center).to_array().map(|x| x as f32));
    let children: Vec<gltf::Node> = root.children().collect();
    let mut names = vec!["surface".to_string()];
    names.extend(selected.iter().map(|k| format!("patch {k}")));
    assert_eq!(children.iter().map(name_of).collect::<Vec<_>>(), names);
    for (node, k) in children[1..].iter().zip(selected) {
        let mut parts = vec![format!("patch {k} envelope"), format!("patch {k} axis")];
        parts.extend((0..TOOL_POSITIONS).map(|i| format!("patch {k} tool at {}%", 100 * i / (TOOL_POSITIONS - 1))));
        let got: Vec<String> = node.children().map(|c| name_of(&c)).collect();
        assert_eq!(got, parts);
        assert!(node.children().all(|c| c.mesh().is_some()));
    }
    // The surface in model units: its bounds plus the root's translation are the model's bounding box.
    let surface = children[0].mesh().unwrap().primitives().next().unwrap();
    let bounds = surface.bounding_box();
    let (lo, hi) = f
        .case
        .envelope
        .positions
        .iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
    for k in 0..3 {
        assert!((bounds.min[k] as f64 + nz.center[k] - lo[k]).abs() < 1e-6 * nz.scale);
        assert!((bounds.max[k] as f64 + nz.center[k] - hi[k]).abs() < 1e-6 * nz.scale);
    }
    assert!(surface.get(&gltf::Semantic::Colors(0)).is_some() && surface.get(&gltf::Semantic::Normals).is_some());
    // Every accessor's min and max are those of its data; indices stay within their primitive's vertices.
    for a in doc.accessors() {
        let values = accessor_values(&a, blob);
        let (min, max) = (a.min().unwrap(), a.max().unwrap());
        let (min, max) = (min.as_array().unwrap(), max.as_array().unwrap());
        let comps = a.dimensions().multiplicity();
        assert_eq!((min.len(), max.len()), (comps, comps));
        for c in 0..comps {
            let lo = values.iter().map(|v| v[c]).fold(f64::INFINITY, f64::min);
            let hi = values.iter().map(|v| v[c]).fold(f64::NEG_INFINITY, f64::max);
            let (mut want, mut got) = ((lo, hi), (min[c].as_f64().unwrap(), max[c].as_f64().unwrap()));
            if a.data_type() == gltf::accessor::DataType::F32 {
                // As float32 (what they are): JSON numbers need not parse to the nearest f64.
                let f = |(a, b): (f64, f64)| ((a as f32) as f64, (b as f32) as f64);
                (want, got) = (f(want), f(got));
            }
            assert_eq!(got, want, "accessor {}", a.index());
        }
    }
    for mesh in doc.meshes() {
        for p in mesh.primitives() {
            let reader = p.reader(|_| Some(blob));
            let count = reader.read_positions().unwrap().count();
            let normals: Vec<[f32; 3]> = reader.read_normals().unwrap().collect();
            assert_eq!(normals.len(), count);
            assert!(normals
                .iter()
                .all(|n| (DVec3::from_array(n.map(f64::from)).length() - 1.0).abs() < 1e-5));
            let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
            assert!(indices.len().is_multiple_of(3) && indices.iter().all(|&i| (i as usize) < count));
        }
    }
}
