//! The `conefit` command end to end: what it writes, what it prints, how it fails.

mod common;
use common::*;
use conefit::geom::{Aabb, DVec3};
use conefit::{Cone, Surface, SurfaceOptions};
use std::path::Path;

/// Runs `conefit lines ARGS -o out`, which must succeed, and returns what it wrote and printed.
fn lines_json(args: &[&str], out: &Path) -> (serde_json::Value, String) {
    let mut a = vec!["lines"];
    a.extend_from_slice(args);
    a.extend_from_slice(&["-o", out.to_str().unwrap()]);
    let o = conefit(&a);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    (
        serde_json::from_slice(&std::fs::read(out).unwrap()).unwrap(),
        stdout(&o),
    )
}

/// `conefit synth` writes a mesh and its ground truth; at every true axis sample away from the edge the
/// footpoint distance to the written mesh is d(s) to within 5e-5 of the bounding box.
#[test]
fn synth_writes_an_exact_envelope_and_its_axis() {
    let dir = tempfile::tempdir().unwrap();
    for (motion, ext, extra) in [
        ("rotation", "stl", &["--extend", "1.3"][..]),
        ("helical", "ply", &["--sheet", "-1"][..]),
        (
            "general",
            "stl",
            &[
                "--length",
                "0.25",
                "--slope",
                "0.15",
                "--width",
                "0.04",
                "--resolution",
                "200,120",
            ][..],
        ),
    ] {
        let mesh = dir.path().join(format!("{motion}.{ext}"));
        let mut args = vec!["synth", "--motion", motion, "-o", mesh.to_str().unwrap()];
        args.extend_from_slice(extra);
        let o = conefit(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let truth: serde_json::Value =
            serde_json::from_slice(&std::fs::read(mesh.with_extension("json")).unwrap()).unwrap();
        let tool: Cone = serde_json::from_value(truth["tool"].clone()).unwrap();
        assert_eq!(
            truth["motion"]["type"].as_str().unwrap(),
            if motion == "general" { "general" } else { "screw" }
        );
        let axis: Vec<[f64; 6]> = serde_json::from_value(truth["axis"].clone()).unwrap();
        assert!(axis.len() >= 100);
        let surface = Surface::open(&mesh, &SurfaceOptions::default()).unwrap();
        let nz = surface.normalization;
        let bbox = Aabb::of(
            &surface
                .mesh
                .positions
                .iter()
                .map(|p| nz.to_model(*p))
                .collect::<Vec<_>>(),
        )
        .unwrap();
        let tol = 5e-5 * bbox.longest_side();
        let mut checked = 0;
        for a in &axis {
            let (p, q) = (DVec3::new(a[0], a[1], a[2]), DVec3::new(a[3], a[4], a[5]));
            assert!(((q - p).length() - tool.length).abs() < 1e-9);
            for k in 0..=20 {
                let u = k as f64 / 20.0;
                let f = surface.footpoint(nz.to_internal(p + u * (q - p)));
                if !f.on_boundary {
                    let err = (nz.length_to_model(f.distance) - tool.distance_at_fraction(u)).abs();
                    assert!(err <= tol, "{motion}: error {err:e} at u = {u}");
                    checked += 1;
                }
            }
        }
        assert!(checked > axis.len() * 15, "{motion}: only {checked} samples checked");
        // `conefit info` reads it back.
        let o = conefit(&["info", mesh.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stdout(&o).contains(&format!("triangles            {}", surface.mesh.triangles.len())));
    }
}

#[test]
fn synth_refuses_impossible_parameters_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = dir.path().join("e.stl");
    let m = mesh.to_str().unwrap();
    for (args, needle) in [
        (&["--width", "0.005"][..], "apex"),
        (&["--slope", "1.2"][..], "slope"),
        (&["--length", "-1"][..], "length"),
        (&["--extend", "0.5"][..], "extension"),
        (&["--sheet", "2"][..], "sheet"),
        (&["--resolution", "1,5"][..], "resolution"),
        (&["--width", "0.02", "--extend", "2.5"][..], "apex"),
    ] {
        let mut a = vec!["synth", "-o", m];
        a.extend_from_slice(args);
        let o = conefit(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(stderr(&o).to_lowercase().contains(needle), "{args:?}: {}", stderr(&o));
        assert!(
            std::fs::read_dir(dir.path()).unwrap().next().is_none(),
            "{args:?} left a file behind"
        );
    }
    let o = conefit(&["synth", "-o", dir.path().join("e.txt").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains(".stl, .ply or .obj"));
    let o = conefit(&["synth", "--resolution", "12", "-o", m]);
    assert_eq!(o.status.code(), Some(2));
    assert!(std::fs::read_dir(dir.path()).unwrap().next().is_none());
}

#[test]
fn info_describes_a_real_blade() {
    let blade = data("nasa_pyturbo_blade.stl");
    let o = conefit(&["info", blade.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    for needle in [
        "binary STL",
        "triangles",
        "vertices",
        "components",
        "boundary edges",
        "non-manifold edges",
        "bounding box",
        "area",
        "curvature k1",
        "curvature k2",
    ] {
        assert!(text.contains(needle), "missing {needle} in\n{text}");
    }
    let o = conefit(&["info", "--json", blade.to_str().unwrap()]);
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // 14,240 triangles in the file, a closed blade about 0.056 x 0.041 x 0.020 (SOURCES.md).
    assert_eq!(j["cleaning"]["input_triangles"], 14240);
    assert!(j["triangles"].as_u64().unwrap() >= 14230);
    assert_eq!(j["components"], 1);
    let size: Vec<f64> = (0..3)
        .map(|k| j["bbox_max"][k].as_f64().unwrap() - j["bbox_min"][k].as_f64().unwrap())
        .collect();
    assert!(
        (size[0] - 0.056).abs() < 0.001 && (size[1] - 0.041).abs() < 0.001 && (size[2] - 0.020).abs() < 0.001,
        "{size:?}"
    );
    // A blade is convex across most of its surface when seen from outside: k1 mostly negative.
    assert!(j["k1_percentiles"][1].as_f64().unwrap() < j["k2_percentiles"][1].as_f64().unwrap());
    // --flip reverses the side: the curvatures change sign and swap.
    let f = conefit(&["info", "--json", "--flip", blade.to_str().unwrap()]);
    let jf: serde_json::Value = serde_json::from_slice(&f.stdout).unwrap();
    let (a, b) = (j["k1_range"][0].as_f64().unwrap(), jf["k2_range"][1].as_f64().unwrap());
    assert!((a + b).abs() < 1e-9 * a.abs(), "{a} {b}");
    assert_eq!(jf["flipped"], true);
}

#[test]
fn info_on_bad_files_names_the_file_and_fails() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &[u8], &str); 5] = [
        ("empty.stl", b"", "empty"),
        ("garbage.bin", b"\x00\x01\x02 definitely not a mesh \xff\xfe", "format"),
        ("nan.obj", b"v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", ":3:"),
        ("range.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", ":4:"),
        (
            "part.stl",
            b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n",
            "part.stl",
        ),
    ];
    for (name, bytes, needle) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        let o = conefit(&["info", path.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{name}");
        let err = stderr(&o);
        assert!(err.contains(name) && err.contains(needle), "{name}: {err}");
        assert!(o.stdout.is_empty(), "{name}: printed {}", stdout(&o));
        assert!(!err.contains("panicked"), "{err}");
    }
    let o = conefit(&["info", dir.path().join("missing.stl").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("missing.stl"));
}

/// `conefit lines` on an exact envelope: counts per stage, and the lines as JSON (model units, p the end at
/// distance w - cL/2) and OBJ; the tool given by radii gives the same lines as by (c, w).
#[test]
fn lines_finds_and_writes_the_movable_lines() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = dir.path().join("general.stl");
    let o = conefit(&[
        "synth",
        "--motion",
        "general",
        "--extend",
        "1.3",
        "-o",
        mesh.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.path().join("lines.json");
    let m = mesh.to_str().unwrap();
    let (j, text) = lines_json(&[m, "--length", "0.2", "--slope", "0.1", "--width", "0.03"], &out);
    for stage in [
        "seeds",
        "straight curves",
        "cutter-matched",
        "movable",
        "gliding energy",
    ] {
        assert!(text.contains(stage), "missing {stage} in\n{text}");
    }
    assert_eq!(j["tool"]["length"], 0.2);
    let counts = &j["counts"];
    assert!(counts["seeds"].as_u64().unwrap() >= counts["straight"].as_u64().unwrap());
    assert!(counts["straight"].as_u64().unwrap() >= counts["cutter"].as_u64().unwrap());
    assert!(counts["cutter"].as_u64().unwrap() >= counts["movable"].as_u64().unwrap());
    let lines = j["lines"].as_array().unwrap();
    assert_eq!(lines.len() as u64, counts["movable"].as_u64().unwrap());
    assert!(lines.len() >= 100);
    let surface = Surface::open(&mesh, &SurfaceOptions::default()).unwrap();
    let nz = surface.normalization;
    let cone = Cone::new(0.2, 0.1, 0.03).unwrap();
    let tol = 2.5e-4 * nz.scale + 1e-9;
    for l in lines.iter().take(200) {
        let v = |k: &str| {
            DVec3::new(
                l[k][0].as_f64().unwrap(),
                l[k][1].as_f64().unwrap(),
                l[k][2].as_f64().unwrap(),
            )
        };
        let (p, q) = (v("p"), v("q"));
        assert!(((q - p).length() - 0.2).abs() < 1e-9);
        // Model units: the distances at the ends are the tool's.
        let dp = nz.length_to_model(surface.footpoint(nz.to_internal(p)).distance);
        let dq = nz.length_to_model(surface.footpoint(nz.to_internal(q)).distance);
        assert!(
            (dp - cone.distance_at(0.0)).abs() < tol && (dq - cone.distance_at(0.2)).abs() < tol,
            "{dp} {dq}"
        );
        assert!(l["gliding_energy"].as_f64().unwrap() < 0.005);
        assert!(!l["regions"].as_array().unwrap().is_empty());
    }
    // The OBJ beside it: two vertices and one polyline per segment.
    let obj = std::fs::read_to_string(out.with_extension("obj")).unwrap();
    assert_eq!(obj.lines().filter(|l| l.starts_with("v ")).count(), 2 * lines.len());
    assert_eq!(obj.lines().filter(|l| l.starts_with("l ")).count(), lines.len());
    // The same tool by its radii.
    let (r1, r2) = cone.radii();
    let out2 = dir.path().join("radii.json");
    let radii = format!("{r1},{r2}");
    let (j2, _) = lines_json(&[m, "--length", "0.2", "--radii", &radii], &out2);
    assert_eq!(j2["counts"], j["counts"]);
    // --normalized: lengths relative to the longest side (0.2 model units = 0.2 / scale).
    let out3 = dir.path().join("norm.json");
    let (l, w) = (format!("{}", 0.2 / nz.scale), format!("{}", 0.03 / nz.scale));
    let (j3, _) = lines_json(
        &[m, "--normalized", "--length", &l, "--slope", "0.1", "--width", &w],
        &out3,
    );
    assert!(
        (j3["tool"]["length"].as_f64().unwrap() - 0.2).abs() < 1e-9,
        "reported in model units"
    );
    assert_eq!(j3["counts"]["movable"], j["counts"]["movable"]);
}

#[test]
fn lines_refuses_impossible_tools_and_handles_nothing_to_machine() {
    let dir = tempfile::tempdir().unwrap();
    let blade = data("nasa_pyturbo_blade.stl");
    let b = blade.to_str().unwrap();
    let out = dir.path().join("l.json");
    let o_ = out.to_str().unwrap();
    for args in [
        &["--length", "0.2", "--slope", "1.5", "--width", "0.02", "--normalized"][..],
        &["--length", "0.2", "--slope", "0.1", "--width", "0.005", "--normalized"][..],
        &["--length", "-1", "--slope", "0.1", "--width", "0.02"][..],
        &["--length", "0.2", "--radii", "3,1"][..],
        &["--length", "0.2", "--slope", "0.1"][..],
        &["--length", "0.2"][..],
    ] {
        let mut a = vec!["lines", b, "-o", o_];
        a.extend_from_slice(args);
        let o = conefit(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(!out.exists(), "{args:?} wrote a file");
    }
    // A convex sphere has no admissible directions: no lines, and that is not an error.
    let sphere = dir.path().join("sphere.stl");
    let (p, t) = conefit::synth::analytic::Analytic::Sphere { radius: 0.5 }.mesh(5000, 0.0, 1);
    conefit::export::write::write_mesh(&sphere, &p, &t).unwrap();
    let tool = ["--length", "0.2", "--slope", "0.1", "--width", "0.02"];
    let (j, _) = lines_json(&[&[sphere.to_str().unwrap()][..], &tool].concat(), &out);
    assert_eq!(j["lines"].as_array().unwrap().len(), 0);
    // The real blade with the paper's tool, normalised: it runs and writes its lines.
    let (j, _) = lines_json(&[&[b, "--normalized"][..], &tool].concat(), &out);
    assert!(j["counts"]["seeds"].as_u64().unwrap() > 0);
    println!("blade: {}", j["counts"]);
}

/// `conefit demo` writes every output of a fit; without a terminal it draws no progress bars; --quiet prints
/// nothing; --json prints the report itself.
#[test]
fn demo_writes_every_output_and_honours_the_output_modes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let o = conefit(&["demo", "-o", out.to_str().unwrap()]);
    ok(&o);
    assert!(
        o.stderr.is_empty(),
        "no progress bars when stderr is not a terminal: {}",
        stderr(&o)
    );
    let report = json(&out.join("report.json"));
    let patches = report["patches"].as_array().unwrap().len();
    assert!(patches >= 1);
    let mut expected = vec![
        "envelope.stl",
        "envelope.json",
        "report.json",
        "report.html",
        "scene.glb",
        "preview.png",
        "surface-error.ply",
        "surface-patches.ply",
        "residual.stl",
        "program.apt",
        "program.nc",
        "conefit-files.json",
    ]
    .into_iter()
    .map(String::from)
    .collect::<Vec<_>>();
    for k in 0..patches {
        expected.push(format!("patch-{k}.apt"));
        expected.push(format!("patch-{k}.csv"));
        expected.push(format!("patch-{k}-envelope.ply"));
    }
    let mut found: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    found.sort();
    expected.sort();
    assert_eq!(found, expected, "exactly the documented files, nothing half-written");
    for name in ["report.html", "preview.png", "scene.glb"] {
        assert!(
            std::fs::metadata(out.join(name)).unwrap().len() > 1000,
            "{name} is empty"
        );
    }
    let stdout_text = stdout(&o);
    // The demo's envelope is printed by its own line, the manifest is not an output of the fit.
    for name in &expected {
        if !name.starts_with("envelope") && name != "conefit-files.json" {
            assert!(stdout_text.contains(name.as_str()), "{name} not listed");
        }
    }
    // --quiet: nothing at all on stdout or stderr.
    let q = conefit(&["demo", "--quiet", "-o", dir.path().join("q").to_str().unwrap()]);
    ok(&q);
    assert!(
        q.stdout.is_empty() && q.stderr.is_empty(),
        "{} {}",
        stdout(&q),
        stderr(&q)
    );
    // --json: exactly the report on stdout.
    let j = conefit(&["demo", "--json", "-o", dir.path().join("j").to_str().unwrap()]);
    ok(&j);
    let printed: serde_json::Value = serde_json::from_slice(&j.stdout).expect("stdout is the JSON report");
    let written = json(&dir.path().join("j").join("report.json"));
    let strip = |mut v: serde_json::Value| {
        v.as_object_mut().unwrap().remove("timings_s");
        v
    };
    assert_eq!(strip(printed), strip(written));
    // Deterministic: the same report as the first run, timings and input path aside.
    let strip_all = |mut v: serde_json::Value| {
        let o = v.as_object_mut().unwrap();
        o.remove("timings_s");
        o.remove("input");
        v
    };
    assert_eq!(
        strip_all(json(&dir.path().join("q").join("report.json"))),
        strip_all(report)
    );
}

/// Numbers the part cannot mean are refused before any work, with exit code 2 naming the argument, the value and
/// the range allowed, and nothing is written: a tool of width 1e300 (it made the search tree index out of bounds)
/// or of length 1e-300 (it wrote 100 patches of a tool of no length), radii, shanks and holders far off the part,
/// tolerances finer than f64 resolves on the part or larger than the part, chords below 1e-7.
#[test]
fn absurd_numbers_are_refused_with_their_range() {
    let dir = tempfile::tempdir().unwrap();
    let blade = data("nasa_pyturbo_blade.stl");
    let b = blade.to_str().unwrap();
    let out = dir.path().join("out");
    let o_ = out.to_str().unwrap();
    let tool = ["--length", "0.2", "--slope", "0.1", "--width", "0.02", "--normalized"];
    for (args, flag) in [
        (
            &["--length", "0.2", "--slope", "0.1", "--width", "1e300"][..],
            "--width",
        ),
        (
            &["--length", "1e-300", "--slope", "0.1", "--width", "0.02"][..],
            "--length",
        ),
        (&["--length", "0.2", "--radii", "1e-20,1e-19"][..], "--radii"),
        (&["--length", "1e9", "--radii", "1,2"][..], "--length"),
        (
            &["--normalized", "--length", "0.2", "--slope", "0.1", "--width", "2e6"][..],
            "--width",
        ),
        (&tool[..], "--tolerance"),
        (&tool[..], "--shank"),
        (&tool[..], "--holder"),
    ] {
        let mut a = vec!["fit", b, "-o", o_];
        a.extend_from_slice(args);
        match flag {
            "--tolerance" => a.extend(["--tolerance", "1e-300"]),
            "--shank" => a.extend(["--shank", "0.05,1e9"]),
            "--holder" => a.extend(["--holder", "1e-12,0.1"]),
            _ => {}
        }
        let o = conefit(&a);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {e}");
        assert!(
            e.contains(flag) && e.contains("out of range") && e.contains("times the part's size"),
            "{a:?}: {e}"
        );
        assert!(!out.exists(), "{a:?} wrote {o_}");
    }
    // A tolerance larger than the part, and not a number.
    for t in ["2", "nan", "-1"] {
        let o = conefit(&[&["fit", b, "-o", o_, "--tolerance", t][..], &tool].concat());
        assert_eq!(o.status.code(), Some(2), "--tolerance {t}: {}", stderr(&o));
        assert!(stderr(&o).contains("--tolerance"), "{}", stderr(&o));
    }
    // The values are printed as given: in the model's units, or normalised.
    let o = conefit(&[
        "lines", b, "-o", o_, "--length", "1e300", "--slope", "0", "--width", "0.02",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--length: the tool length L = 1e300 is out of range"),
        "{}",
        stderr(&o)
    );
    // Impossible before it is absurd: the message is still short.
    let o = conefit(&[
        "lines", b, "-o", o_, "--length", "1e300", "--slope", "0.1", "--width", "0.02",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("apex") && stderr(&o).len() < 300, "{}", stderr(&o));
    let o = conefit(&["info", b, "--chord", "1e-9"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--chord") && stderr(&o).contains("between 1e-7 and 0.1"),
        "{}",
        stderr(&o)
    );
    let mesh = dir.path().join("e.stl");
    let o = conefit(&["synth", "--length", "1e-300", "-o", mesh.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!mesh.exists());
}

/// A mesh whose size needs more memory than there is ends with exit code 1 and a message that says how much,
/// before anything is built (an 18-million-triangle STL aborted in welding when memory ran out): a binary STL
/// header claiming 18 million triangles over a short file, and a genuine 400,000-triangle file with the memory
/// limited by CONEFIT_MEMORY_LIMIT (to the file's size: it cannot be read; to 100 MB: it cannot be prepared).
#[test]
fn meshes_larger_than_the_memory_are_clean_errors() {
    let dir = tempfile::tempdir().unwrap();
    let claims = dir.path().join("claims.stl");
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&18_000_000u32.to_le_bytes());
    b.extend_from_slice(&[0u8; 50 * 10]);
    std::fs::write(&claims, &b).unwrap();
    let o = conefit(&["info", claims.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("claims 18000000 triangles"), "{}", stderr(&o));

    let big = dir.path().join("big.stl");
    let n = 400_000u32;
    let mut b = Vec::with_capacity(84 + 50 * n as usize);
    b.extend_from_slice(&[0u8; 80]);
    b.extend_from_slice(&n.to_le_bytes());
    for k in 0..n {
        let (i, j) = ((k / 2 % 400) as f32, (k / 800) as f32);
        let tri = if k % 2 == 0 {
            [[i, j, 0.0], [i + 1.0, j, 0.0], [i, j + 1.0, 0.0]]
        } else {
            [[i + 1.0, j, 0.0], [i + 1.0, j + 1.0, 0.0], [i, j + 1.0, 0.0]]
        };
        b.extend_from_slice(&[0u8; 12]);
        for v in tri {
            for c in v {
                b.extend_from_slice(&c.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0, 0]);
    }
    std::fs::write(&big, &b).unwrap();
    let p = big.to_str().unwrap();
    let t = std::time::Instant::now();
    let o = conefit_env(&["info", p], "CONEFIT_MEMORY_LIMIT", "100M");
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("not enough memory: preparing the 400000 triangles") && e.contains("CONEFIT_MEMORY_LIMIT"),
        "{e}"
    );
    let o = conefit_env(&["info", p], "CONEFIT_MEMORY_LIMIT", "10M");
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("not enough memory: reading the file"),
        "{}",
        stderr(&o)
    );
    assert!(t.elapsed().as_secs_f64() < 10.0, "refused up front");
    // With the memory the machine has, it is a surface.
    ok(&conefit(&["info", p]));
}
