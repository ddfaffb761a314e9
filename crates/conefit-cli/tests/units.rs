//! The model's length unit on the way out: a mesh names none, so without `--units` every output says the unit is
//! unknown (report.json, the APT header, the HTML report) and scene.glb is left unscaled; with `--units inch` the
//! unit is in report.json, `UNITS/INCHES` follows `PARTNO`, the CSV header names it, the HTML report says it and
//! scene.glb is scaled to metres. A CAD file's own unit wins over `--units`, with a warning. A unit that is not
//! one is refused with the list of those that are.

mod common;
use common::*;
use std::path::Path;

/// A small exact envelope (8,000 triangles) written by `conefit synth`.
fn envelope(dir: &Path) -> std::path::PathBuf {
    let path = dir.join("envelope.stl");
    ok(&conefit(&[
        "synth",
        "--motion",
        "rotation",
        "--resolution",
        "81,51",
        "-o",
        path.to_str().unwrap(),
    ]));
    path
}

fn fit(input: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "fit",
        input.to_str().unwrap(),
        "--length",
        "0.2",
        "--slope",
        "0.1",
        "--width",
        "0.03",
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    conefit(&args)
}

/// The root node's scale and translation in scene.glb (None when the root has no scale).
fn glb_root(path: &Path) -> (Option<Vec<f64>>, Vec<f64>, serde_json::Value) {
    let bytes = std::fs::read(path).unwrap();
    let len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let doc: serde_json::Value = serde_json::from_slice(&bytes[20..20 + len]).unwrap();
    let root = doc["scenes"][0]["nodes"][0].as_u64().unwrap() as usize;
    let node = &doc["nodes"][root];
    let nums = |v: &serde_json::Value| v.as_array().map(|a| a.iter().map(|x| x.as_f64().unwrap()).collect());
    (
        nums(&node["scale"]),
        nums(&node["translation"]).unwrap(),
        node["extras"].clone(),
    )
}

#[test]
fn a_mesh_without_units_says_so_and_with_units_every_output_names_them() {
    let dir = tempfile::tempdir().unwrap();
    let input = envelope(dir.path());

    let plain = dir.path().join("plain");
    let o = fit(&input, &plain, &[]);
    ok(&o);
    assert!(stdout(&o).contains("units: unknown"), "{}", stdout(&o));
    let r = json(&plain.join("report.json"));
    assert_eq!(r["units"], "unknown");
    assert!(!r["patches"].as_array().unwrap().is_empty());
    let apt = std::fs::read_to_string(plain.join("patch-0.apt")).unwrap();
    assert!(!apt.contains("UNITS/") && apt.contains("NOT KNOWN"), "{apt}");
    let csv = std::fs::read_to_string(plain.join("patch-0.csv")).unwrap();
    assert!(csv.starts_with("t,x,y,z,i,j,k\n"));
    assert!(std::fs::read_to_string(plain.join("report.html"))
        .unwrap()
        .contains("units: unknown"));
    let (scale, translation_plain, extras) = glb_root(&plain.join("scene.glb"));
    assert_eq!((scale, &extras["units"]), (None, &serde_json::json!("unknown")));

    let inches = dir.path().join("inches");
    let o = fit(&input, &inches, &["--units", "inch"]);
    ok(&o);
    assert!(stdout(&o).contains("units: inch"), "{}", stdout(&o));
    let r = json(&inches.join("report.json"));
    assert_eq!(r["units"], "inch");
    let apt = std::fs::read_to_string(inches.join("patch-0.apt")).unwrap();
    assert!(apt.starts_with("PARTNO/CONEFIT PATCH 0\nUNITS/INCHES\n"), "{apt}");
    assert!(apt.contains("units: inch"));
    let csv = std::fs::read_to_string(inches.join("patch-0.csv")).unwrap();
    assert!(csv.starts_with("t,x_inch,y_inch,z_inch,i,j,k\n"));
    assert!(std::fs::read_to_string(inches.join("report.html"))
        .unwrap()
        .contains("units: inch"));
    // glTF is in metres: the root scales inches to them, its translation in metres too.
    let (scale, translation, extras) = glb_root(&inches.join("scene.glb"));
    assert_eq!(scale, Some(vec![0.0254; 3]));
    for k in 0..3 {
        assert!(
            (translation[k] - 0.0254 * translation_plain[k]).abs() < 1e-12,
            "{translation:?}"
        );
    }
    assert_eq!(extras["units"], "inch");
    // The numbers themselves stay the model's own: the same report but for the unit.
    let (a, b) = (json(&plain.join("report.json")), json(&inches.join("report.json")));
    assert_eq!(a["patches"], b["patches"]);
    assert_eq!(a["tolerance"], b["tolerance"]);

    let bad = fit(&input, &dir.path().join("bad"), &["--units", "parsec"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(stderr(&bad).contains("mm, cm, m, inch, ft"), "{}", stderr(&bad));
    assert!(!dir.path().join("bad").exists());
}

#[test]
fn program_nc_follows_the_machine_the_limits_and_the_feed() {
    let dir = tempfile::tempdir().unwrap();
    let input = envelope(dir.path());
    let bc = dir.path().join("bc");
    ok(&fit(
        &input,
        &bc,
        &["--units", "mm", "--machine", "bc-table", "--feed", "300", "-q"],
    ));
    let nc = std::fs::read_to_string(bc.join("program.nc")).unwrap();
    assert!(
        nc.contains("G21 G90") && nc.contains("G43.4") && nc.contains("(MACHINE bc-table - table-table"),
        "{}",
        &nc[..400]
    );
    let cuts: Vec<&str> = nc.lines().filter(|l| l.starts_with("G1 ")).collect();
    assert!(!cuts.is_empty());
    for l in &cuts {
        assert!(l.contains(" B") && l.contains(" C") && l.contains(" F"), "{l}");
    }
    // A tilting axis that cannot reach the part's axes: a program that moves nothing and says why.
    let stuck = dir.path().join("stuck");
    ok(&fit(&input, &stuck, &["--a-limits", "0,0.001", "-q"]));
    let nc = std::fs::read_to_string(stuck.join("program.nc")).unwrap();
    assert!(
        nc.contains("NOT POSTED") && !nc.lines().any(|l| l.starts_with("G0") || l.starts_with("G1")),
        "{nc}"
    );
    assert!(stuck.join("program.apt").exists(), "the CL program is still written");
    // Bad machines and feeds are refused before anything is written.
    for (args, needle) in [
        (&["--machine", "nosuch"][..], "neither a preset"),
        (&["--feed", "-5"][..], "--feed"),
        (&["--a-limits", "10,5"][..], "--a-limits"),
    ] {
        let out = dir.path().join("refused");
        let o = fit(&input, &out, args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(!out.exists(), "{args:?}: nothing written");
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn a_cad_files_own_unit_wins_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    // The propeller face (IGES, millimetres): a tool too long to fit anything, so the fit is quick.
    let o = conefit(&[
        "fit",
        data("bladex_propeller_blade_upper.iges").to_str().unwrap(),
        "--normalized",
        "--length",
        "3",
        "--slope",
        "0.1",
        "--width",
        "0.2",
        "--no-check",
        "--units",
        "inch",
        "-o",
        out.to_str().unwrap(),
    ]);
    ok(&o);
    assert!(
        stderr(&o).contains("the file names its length unit mm") && stderr(&o).contains("inch, is not used"),
        "{}",
        stderr(&o)
    );
    assert_eq!(json(&out.join("report.json"))["units"], "mm");
}
