//! Toolpaths of a motion as APT CL data and CSV: positions against the motion (reference point, axis, density),
//! the written files read back, reader errors, and the per-patch files of a fitted atlas written atomically.

mod common;

use conefit::export::toolpath::{
    read_apt, tool_positions, write_apt, write_csv, write_toolpaths, ToolPosition, APT_COLUMNS,
};
use conefit::geom::DVec3;
use conefit::pipeline::motion::AxisMotion;
use conefit::surface::unit::LengthUnit;
use conefit::surface::Normalization;
use conefit::synth::{ExactCase, TrueMotion};
use conefit::Cone;
use std::path::Path;
use std::sync::OnceLock;

/// The default general exact envelope (about 0.5 model units across) and its true motion over [0, 1].
struct Fixture {
    case: ExactCase,
    truth: AxisMotion,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let case = ExactCase::new(TrueMotion::default_general(), 1.3).unwrap();
        let truth = case.true_motion(0.0, 1.0, 20);
        Fixture { case, truth }
    })
}

/// Interior fractions of an interval at which the linear move is checked (none of them an eighth, at which
/// `tool_positions` itself checks).
const FRACTIONS: [f64; 7] = [0.06, 0.19, 0.31, 0.45, 0.57, 0.7, 0.93];

/// The axis ends in model units at t.
fn ends(motion: &AxisMotion, nz: &Normalization, t: f64) -> (DVec3, DVec3) {
    let (p, q) = motion.axis(t);
    (nz.to_model(p), nz.to_model(q))
}

fn close(a: DVec3, b: DVec3, rel: f64) -> bool {
    a.distance(b) <= rel * a.length().max(b.length()).max(1.0)
}

/// Positions against their motion: t increases from t0 to t1, each point is the p end, each axis the unit
/// p -> q, and between neighbours the linear move of both ends (the q end along its chord, and as the tip plus
/// the interpolated, renormalised axis times the interpolated length) stays within `tol` of the motion.
fn check_positions(motion: &AxisMotion, nz: &Normalization, positions: &[ToolPosition], tol: f64) {
    let (t0, t1) = motion.range();
    assert!(positions.len() >= 2);
    assert_eq!((positions[0].t, positions[positions.len() - 1].t), (t0, t1));
    for p in positions {
        let (a, b) = ends(motion, nz, p.t);
        assert!(close(p.point, a, 1e-12), "{p:?} against p = {a}");
        assert!((p.axis.length() - 1.0).abs() < 1e-12, "{p:?}");
        assert!(p.axis.distance((b - a).normalize()) < 1e-12, "{p:?}");
    }
    let mut worst = 0.0f64;
    for w in positions.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        assert!(a.t < b.t, "t must increase: {a:?} {b:?}");
        let (pa, qa) = ends(motion, nz, a.t);
        let (pb, qb) = ends(motion, nz, b.t);
        let (la, lb) = (pa.distance(qa), pb.distance(qb));
        for s in FRACTIONS {
            let (p, q) = ends(motion, nz, a.t + s * (b.t - a.t));
            let tip = a.point.lerp(b.point, s);
            let axis = a.axis.lerp(b.axis, s).normalize();
            let tool_q = tip + (la + s * (lb - la)) * axis;
            let dev = tip.distance(p).max(qa.lerp(qb, s).distance(q)).max(tool_q.distance(q));
            worst = worst.max(dev);
        }
    }
    assert!(worst <= tol, "deviation {worst} over the tolerance {tol}");
}

fn write_to_string(patch: usize, cone: &Cone, positions: &[ToolPosition], source: &str) -> String {
    let mut out = Vec::new();
    write_apt(&mut out, patch, cone, positions, source).unwrap();
    String::from_utf8(out).unwrap()
}

fn check_cutter(cutter: &[f64], cone: &Cone) {
    let (r1, _) = cone.radii();
    let want = [2.0 * r1, 0.0, r1, 0.0, 0.0, cone.half_angle().to_degrees(), cone.length];
    assert_eq!(cutter.len(), 7, "{cutter:?}");
    for (a, b) in cutter.iter().zip(want) {
        assert!((a - b).abs() <= 1e-9 * b.abs(), "CUTTER {cutter:?}, expected {want:?}");
    }
}

/// The APT text read back: the cutter, and GOTOs that equal the positions.
fn check_apt(text: &str, cone: &Cone, positions: &[ToolPosition]) {
    for (k, line) in text.lines().enumerate() {
        assert!(
            line.len() <= APT_COLUMNS,
            "line {} has {} columns: {line}",
            k + 1,
            line.len()
        );
    }
    let (cutter, gotos) = read_apt(text).unwrap();
    check_cutter(&cutter, cone);
    assert_eq!(gotos.len(), positions.len());
    for ((point, axis), p) in gotos.iter().zip(positions) {
        assert!(close(*point, p.point, 1e-9), "GOTO {point} for {p:?}");
        assert!(axis.distance(p.axis) <= 1e-9, "GOTO axis {axis} for {p:?}");
    }
}

#[test]
fn positions_follow_the_motion_within_the_tolerance() {
    let f = fixture();
    let nz = f.case.surface.normalization;
    let mut counts = Vec::new();
    for tol in [1e-4, 1e-5, 1e-6, 1e-7] {
        let positions = tool_positions(&f.truth, &nz, tol);
        check_positions(&f.truth, &nz, &positions, tol);
        counts.push(positions.len());
    }
    // 1e-4 keeps the uniform samples (two per span) on this path of about 0.5; below, the count grows about as
    // one over the square root of the tolerance, far from the cap.
    assert_eq!(counts[0], 2 * (f.truth.control_points() - 3) + 1, "{counts:?}");
    assert!(counts.windows(2).all(|w| w[0] < w[1]), "{counts:?}");
    assert!(counts[3] > 5 * counts[1] && counts[3] < 5_000, "{counts:?}");
}

#[test]
fn positions_of_lines_through_from_lines() {
    // A ruled motion from lines at uniform t: the axis sweeps sideways and turns.
    let nz = Normalization {
        center: DVec3::new(100.0, 0.0, -40.0),
        scale: 80.0,
    };
    let lines: Vec<(DVec3, DVec3)> = (0..30)
        .map(|i| {
            let u = i as f64 / 29.0;
            let p = DVec3::new(u, 0.2 * (3.0 * u).sin(), 0.0);
            let dir = DVec3::new(0.3 * u, 0.2, 1.0).normalize();
            (p, p + 0.25 * dir)
        })
        .collect();
    let motion = AxisMotion::from_lines(&lines, 10).unwrap();
    for tol in [0.05, 0.002] {
        let positions = tool_positions(&motion, &nz, tol);
        check_positions(&motion, &nz, &positions, tol);
    }
}

#[test]
fn apt_file_reads_back_as_the_positions_on_the_motion() {
    let f = fixture();
    let nz = f.case.surface.normalization;
    let cone = f.case.spec.cone;
    let tol = 1e-4;
    let positions = tool_positions(&f.truth, &nz, tol);
    let text = write_to_string(3, &cone, &positions, "exact envelope (general motion)");
    assert!(text.starts_with("PARTNO/CONEFIT PATCH 3\n"), "{text}");
    assert!(text.contains("model units") && text.contains("exact envelope (general motion)"));
    assert!(text.lines().any(|l| l == "MULTAX/ON"));
    assert!(text.lines().any(|l| l.starts_with("CUTTER/")));
    assert_eq!(text.lines().last(), Some("FINI"));
    // Six numbers of 12 significant digits do not fit 72 columns: the GOTOs are continued.
    assert!(text.lines().any(|l| l.starts_with("GOTO/") && l.ends_with('$')));
    check_apt(&text, &cone, &positions);
    // Each GOTO on the motion itself: the tip p(t) and the unit axis along q(t) - p(t).
    let (_, gotos) = read_apt(&text).unwrap();
    for ((point, axis), p) in gotos.iter().zip(&positions) {
        let (a, b) = ends(&f.truth, &nz, p.t);
        assert!(close(*point, a, 1e-9), "{point} against p(t) = {a}");
        assert!((axis.length() - 1.0).abs() <= 1e-9);
        assert!(axis.distance((b - a).normalize()) <= 1e-9);
    }
    // The tool axis of the true motion has the tool's length, so the positions place the whole tool.
    for p in &positions {
        let (_, b) = ends(&f.truth, &nz, p.t);
        assert!((p.point + cone.length * p.axis).distance(b) < 1e-3 * cone.length);
    }
}

#[test]
fn csv_has_a_header_and_the_same_values() {
    let f = fixture();
    let nz = f.case.surface.normalization;
    let positions = tool_positions(&f.truth, &nz, 1e-4);
    for (unit, header) in [
        (LengthUnit::Mm, "t,x_mm,y_mm,z_mm,i,j,k"),
        (LengthUnit::Inch, "t,x_inch,y_inch,z_inch,i,j,k"),
    ] {
        let mut out = Vec::new();
        write_csv(&mut out, &positions, unit).unwrap();
        assert_eq!(String::from_utf8(out).unwrap().lines().next(), Some(header));
    }
    let mut out = Vec::new();
    write_csv(&mut out, &positions, LengthUnit::Unknown).unwrap();
    let text = String::from_utf8(out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,x,y,z,i,j,k"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), positions.len());
    for (row, p) in rows.iter().zip(&positions) {
        let want = [p.t, p.point.x, p.point.y, p.point.z, p.axis.x, p.axis.y, p.axis.z];
        assert_eq!(
            row.as_slice(),
            want.as_slice(),
            "shortest round-trip numbers read back exactly"
        );
    }
}

#[test]
fn read_apt_reports_malformed_gotos_by_line() {
    let f = fixture();
    let nz = f.case.surface.normalization;
    let positions = tool_positions(&f.truth, &nz, 1e-3);
    let text = write_to_string(0, &f.case.spec.cone, &positions, "");
    let lines: Vec<&str> = text.lines().collect();
    let goto = lines.iter().position(|l| l.starts_with("GOTO/")).unwrap();
    assert!(lines[goto].ends_with('$'), "{}", lines[goto]);
    let (first, second) = (goto + 1, goto + 2);
    let with = |k: usize, line: &str| {
        let mut v = lines.clone();
        v[k] = line;
        v.join("\n")
    };
    // The continuation cut short: too few numbers, named by the statement's lines.
    let e = read_apt(&with(goto + 1, "0.5")).unwrap_err();
    assert!(
        e.starts_with(&format!("lines {first}-{second}:")) && e.contains("found 4"),
        "{e}"
    );
    // A word where a number belongs.
    let e = read_apt(&with(goto + 1, "0.5, zero, 1")).unwrap_err();
    assert!(
        e.starts_with(&format!("lines {first}-{second}:")) && e.contains("\"zero\""),
        "{e}"
    );
    // A one-line GOTO with too few numbers.
    let e = read_apt(&with(goto, "GOTO/1, 2")).unwrap_err();
    assert!(e.starts_with(&format!("line {first}:")) && e.contains("found 2"), "{e}");
    // Truncated files: in a continuation, or without FINI.
    let e = read_apt(&lines[..=goto].join("\n")).unwrap_err();
    assert!(
        e.starts_with(&format!("line {first}:")) && e.contains("past the end"),
        "{e}"
    );
    let e = read_apt(&lines[..lines.len() - 1].join("\n")).unwrap_err();
    assert!(e.contains("FINI"), "{e}");
    // Continuations work however the statement is spread: one number per line, comments and blank lines in
    // between, lower case.
    let (_, gotos) =
        read_apt("goto/0.5, $\n$$ comment\n\n 0.25, $\n-1, $ rest ignored\n0, $\n0.6, $\n 0.8 $$ last\nfini\n")
            .unwrap();
    assert_eq!(gotos, vec![(DVec3::new(0.5, 0.25, -1.0), DVec3::new(0.0, 0.6, 0.8))]);
}

/// The names in a directory, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn write_toolpaths_of_a_fitted_atlas() {
    let f = fixture();
    let case = &f.case;
    let nz = case.surface.normalization;
    let mut fit = common::fit(case);
    fit.input = "envelope.stl".to_string();
    let n = fit.atlas.patches.len();
    assert!(n > 0);
    // The tool in model units: the case's, given normalised and scaled back (to rounding).
    let cone = fit.tool().cone;
    let spec = case.spec.cone;
    assert!((cone.length - spec.length).abs() < 1e-12 && (cone.width - spec.width).abs() < 1e-12);
    let tol = fit.tolerance();
    assert_eq!(tol, nz.length_to_model(common::TOL));
    let root = tempfile::tempdir().unwrap();

    // Everything, into a directory that does not exist yet.
    let dir = root.path().join("toolpaths");
    let written = write_toolpaths(&dir, &fit).unwrap();
    let expected: Vec<_> = (0..n)
        .flat_map(|k| [dir.join(format!("patch-{k}.apt")), dir.join(format!("patch-{k}.csv"))])
        .collect();
    assert_eq!(written, expected);
    let mut all: Vec<String> = (0..n)
        .flat_map(|k| [format!("patch-{k}.apt"), format!("patch-{k}.csv")])
        .collect();
    all.sort();
    assert_eq!(names(&dir), all, "exactly the toolpaths, no temporary files");
    for (k, patch) in fit.atlas.patches.iter().enumerate() {
        let positions = tool_positions(&patch.motion, &nz, tol);
        check_positions(&patch.motion, &nz, &positions, tol);
        let text = std::fs::read_to_string(dir.join(format!("patch-{k}.apt"))).unwrap();
        assert!(
            text.starts_with(&format!("PARTNO/CONEFIT PATCH {k}\n$$")),
            "no UNITS/ when not known"
        );
        assert!(text.contains("NOT KNOWN"));
        assert!(text.contains("envelope.stl"));
        check_apt(&text, &cone, &positions);
        let csv = std::fs::read_to_string(dir.join(format!("patch-{k}.csv"))).unwrap();
        assert_eq!(csv.lines().count(), positions.len() + 1);
        // The rigid motion's axis has the tool's length (to 1e-6 L).
        for p in &positions {
            let (_, q) = ends(&patch.motion, &nz, p.t);
            assert!((p.point + cone.length * p.axis).distance(q) < 1e-5 * cone.length);
        }
    }

    // A model in inches: UNITS/INCHES right after PARTNO, the unit in the header comment and the CSV header.
    let inches = root.path().join("inches");
    let mut inch_fit = fit.clone();
    inch_fit.unit = LengthUnit::Inch;
    write_toolpaths(&inches, &inch_fit).unwrap();
    let text = std::fs::read_to_string(inches.join("patch-0.apt")).unwrap();
    assert!(
        text.starts_with("PARTNO/CONEFIT PATCH 0\nUNITS/INCHES\n"),
        "{}",
        &text[..80]
    );
    assert!(text.contains("units: inch"));
    check_apt(&text, &cone, &tool_positions(&fit.atlas.patches[0].motion, &nz, tol));
    let csv = std::fs::read_to_string(inches.join("patch-0.csv")).unwrap();
    assert!(csv.starts_with("t,x_inch,y_inch,z_inch,i,j,k\n"));

    // A file that cannot be put in place (a directory in its way): an error naming it, the files before it
    // complete, no temporary file left.
    let blocked = root.path().join("blocked");
    std::fs::create_dir_all(blocked.join("patch-0.csv")).unwrap();
    let e = write_toolpaths(&blocked, &fit).unwrap_err();
    assert_eq!(e.path, blocked.join("patch-0.csv"), "{e}");
    assert_eq!(names(&blocked), ["patch-0.apt", "patch-0.csv"]);
    assert!(read_apt(&std::fs::read_to_string(blocked.join("patch-0.apt")).unwrap()).is_ok());

    // A patch that cannot be written: refused before anything is written, an older file kept.
    let kept = root.path().join("kept");
    std::fs::create_dir_all(&kept).unwrap();
    std::fs::write(kept.join("patch-0.apt"), "older\n").unwrap();
    fit.atlas.patches[n - 1].motion.p.ctrl[0].x = f64::NAN;
    let e = write_toolpaths(&kept, &fit).unwrap_err();
    assert_eq!(e.path, kept.join(format!("patch-{}.apt", n - 1)), "{e}");
    assert!(e.message.contains("not finite"), "{e}");
    assert_eq!(names(&kept), ["patch-0.apt"]);
    assert_eq!(std::fs::read_to_string(kept.join("patch-0.apt")).unwrap(), "older\n");
}
