//! One run, one set of files (`export::run_dir`): an output directory never mixes two runs. A run with fewer
//! patches removes the earlier run's patch files (exactly those, a user's own files stay), a killed run's
//! leftovers are cleaned by the next, a directory another run is writing is refused untouched, a run that fails
//! while writing leaves the earlier run as it was, a directory from before manifests is cleaned of conefit's
//! names only, and a sweep replaces the earlier sweep's tool directories.

mod common;

use common::{general_case, options};
use conefit::export::run_dir::{RunDir, LOCK, MANIFEST, STAGING};
use conefit::export::write_outputs;
use conefit::sweep::catalogue::CatalogueTool;
use conefit::synth::ExactCase;
use conefit::Fit;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::OnceLock;

/// The general exact envelope at 18,000 triangles and its fit (several patches).
fn fixture() -> &'static (ExactCase, Fit) {
    static F: OnceLock<(ExactCase, Fit)> = OnceLock::new();
    F.get_or_init(|| {
        let case = general_case((121, 76));
        let fit = common::fit(&case);
        assert!(fit.atlas.patches.len() >= 2, "the fixture needs patches to drop");
        (case, fit)
    })
}

/// Every entry of `dir` with its contents (directories as "<dir>").
fn contents(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let name = e.file_name().to_string_lossy().into_owned();
            let bytes = if e.path().is_dir() {
                b"<dir>".to_vec()
            } else {
                std::fs::read(e.path()).unwrap()
            };
            (name, bytes)
        })
        .collect()
}

fn manifest(dir: &Path) -> Vec<String> {
    let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join(MANIFEST)).unwrap()).unwrap();
    m["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect()
}

fn patch_files(dir: &Path) -> Vec<String> {
    contents(dir).into_keys().filter(|n| n.starts_with("patch-")).collect()
}

/// The fit with only its first `n` patches.
fn with_patches(fit: &Fit, n: usize) -> Fit {
    let mut f = fit.clone();
    f.atlas.patches.truncate(n);
    f.atlas.selected.retain(|&k| k < n);
    // The program of what is left (unchecked: these tests are about the files).
    let clearance = f.atlas.program.clearance;
    f.atlas.program = conefit::program::plan(&f.atlas, f.internal_tool(), clearance, None);
    f
}

#[test]
fn a_run_with_fewer_patches_leaves_no_stale_files_and_keeps_the_users() {
    let (case, fit) = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let written = write_outputs(&out, &case.surface, fit).unwrap();
    let n = fit.atlas.patches.len();
    assert_eq!(patch_files(&out).len(), 3 * n);
    assert!(
        written.iter().all(|p| p.parent() == Some(out.as_path()) && p.exists()),
        "{written:?}"
    );
    let listed = manifest(&out);
    let mut present: Vec<String> = contents(&out)
        .into_keys()
        .filter(|k| k != MANIFEST && k != "notes.txt")
        .collect();
    present.sort();
    assert_eq!(listed, present);

    write_outputs(&out, &case.surface, &with_patches(fit, 1)).unwrap();
    assert_eq!(
        patch_files(&out),
        ["patch-0-envelope.ply", "patch-0.apt", "patch-0.csv"]
    );
    write_outputs(&out, &case.surface, &with_patches(fit, 0)).unwrap();
    assert!(patch_files(&out).is_empty());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["patches"].as_array().unwrap().len(), 0);
    assert_eq!(std::fs::read_to_string(out.join("notes.txt")).unwrap(), "mine");
    // Nothing of the runs' machinery is left: no lock, no staging directory, no temporary file.
    let left: Vec<String> = contents(&out).into_keys().filter(|n| n.starts_with('.')).collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn a_killed_runs_leftovers_are_cleaned_by_the_next() {
    let (case, fit) = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    // A process id above Linux's largest (pid_max is at most 2^22): never running.
    let dead = 4_194_305u32;
    std::fs::write(out.join(LOCK), format!("{dead}\n")).unwrap();
    let staging = out.join(format!("{STAGING}{dead}"));
    std::fs::create_dir(&staging).unwrap();
    std::fs::write(staging.join("report.json"), "{}").unwrap();
    std::fs::write(out.join(format!(".{MANIFEST}.{dead}.0.tmp")), "[").unwrap();
    write_outputs(out, &case.surface, &with_patches(fit, 1)).unwrap();
    let left: Vec<String> = contents(out).into_keys().filter(|n| n.starts_with('.')).collect();
    assert!(left.is_empty(), "{left:?}");
    assert!(out.join("report.json").exists());
}

#[test]
fn a_directory_another_run_is_writing_is_refused_untouched() {
    let (case, fit) = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    write_outputs(out, &case.surface, &with_patches(fit, 1)).unwrap();
    // Process 1 is always running; this process is running too (another thread's run).
    for (holder, says) in [
        (1, "process 1".to_string()),
        (std::process::id(), "this process".to_string()),
    ] {
        std::fs::write(out.join(LOCK), format!("{holder}\n")).unwrap();
        let before = contents(out);
        let e = write_outputs(out, &case.surface, fit).unwrap_err();
        assert_eq!(e.path, out.join(LOCK));
        assert!(
            e.message.contains(&says) && e.message.contains("is writing into this directory"),
            "{e}"
        );
        assert_eq!(contents(out), before, "a refused run changes nothing");
        std::fs::remove_file(out.join(LOCK)).unwrap();
    }
}

#[test]
fn a_run_that_fails_while_writing_leaves_the_earlier_run_as_it_was() {
    let (case, fit) = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    write_outputs(out, &case.surface, fit).unwrap();
    let before = contents(out);
    // A patch whose tool positions cannot be computed: the toolpaths fail after report.json was staged.
    let mut broken = fit.clone();
    broken.atlas.patches[0].motion.p.t1 = f64::NAN;
    broken.atlas.patches[0].motion.q.t1 = f64::NAN;
    let e = write_outputs(out, &case.surface, &broken).unwrap_err();
    assert!(e.message.contains("no tool positions"), "{e}");
    assert_eq!(contents(out), before);
    // The same through the run itself: staged but never committed.
    let run = RunDir::begin(out).unwrap();
    std::fs::write(run.path().join("report.json"), "{}").unwrap();
    assert!(out.join(LOCK).exists());
    drop(run);
    assert_eq!(contents(out), before);
}

#[test]
fn a_directory_from_before_manifests_loses_only_conefits_names() {
    let (case, fit) = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    for name in [
        "report.json",
        "patch-7.apt",
        "patch-7.csv",
        "patch-7-envelope.ply",
        "notes.txt",
        "patch-7.txt",
    ] {
        std::fs::write(out.join(name), "old").unwrap();
    }
    // Another run's directory inside it, not named by a sweep.json: not this run's to remove.
    std::fs::create_dir(out.join("old-run")).unwrap();
    std::fs::write(out.join("old-run").join("report.json"), "old").unwrap();
    write_outputs(out, &case.surface, &with_patches(fit, 1)).unwrap();
    let names: Vec<String> = contents(out).into_keys().collect();
    for gone in ["patch-7.apt", "patch-7.csv", "patch-7-envelope.ply"] {
        assert!(!names.contains(&gone.to_string()), "{gone} left: {names:?}");
    }
    for kept in ["notes.txt", "patch-7.txt", "old-run/report.json"] {
        assert_eq!(std::fs::read_to_string(out.join(kept)).unwrap(), "old");
    }
    assert_ne!(std::fs::read_to_string(out.join("report.json")).unwrap(), "old");
}

#[test]
fn a_sweep_replaces_the_earlier_sweeps_tool_directories() {
    let (case, _) = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    let named = |name: &str| CatalogueTool {
        name: name.to_string(),
        tool: case.tool(),
        source: format!("test: {name}"),
    };
    for name in ["first", "second"] {
        let s = conefit::sweep::sweep(&case.surface, &[named(name)], &options()).unwrap();
        assert_eq!(s.best, Some(0));
        let (_, written) = conefit::export::sweep::write_sweep(out, &case.surface, &s, None).unwrap();
        assert!(written.contains(&out.join(name)), "{written:?}");
        assert!(out.join(name).join("report.json").exists());
        assert_eq!(manifest(out), [name, "sweep.html", "sweep.json"]);
    }
    assert!(
        !out.join("first").exists(),
        "the earlier sweep's tool directory is gone"
    );
    let left: Vec<String> = contents(&out.join("second"))
        .into_keys()
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(left.is_empty(), "{left:?}");
    // A directory of a tool's name that holds no conefit outputs is in the way: refused, nothing changed.
    std::fs::create_dir(out.join("third")).unwrap();
    std::fs::write(out.join("third").join("mine.txt"), "mine").unwrap();
    let before = contents(out);
    let s = conefit::sweep::sweep(&case.surface, &[named("third")], &options()).unwrap();
    let Err(e) = conefit::export::sweep::write_sweep(out, &case.surface, &s, None) else {
        panic!("a directory in the way is refused");
    };
    assert_eq!(e.path, out.join("third"), "{e}");
    assert!(e.message.contains("in the way"), "{e}");
    assert_eq!(contents(out), before);
    assert_eq!(
        std::fs::read_to_string(out.join("third").join("mine.txt")).unwrap(),
        "mine"
    );
}
