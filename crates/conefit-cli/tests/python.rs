//! The Python package (crates/conefit-py): built by pip (maturin) into a fresh virtual environment under the
//! target directory and its pytest suite (crates/conefit-py/tests) run against this build of the command line,
//! so that `cargo test` tests it with everything else. Needs Python 3.9+ with `venv` (`$PYTHON`, or `python3`)
//! and the Python package index (maturin, numpy, pytest); the package is compiled into its own target directory
//! (target/python/build), so this build's is not locked.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The target directory this test runs from (target/<profile>/deps/<this test>).
fn target_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test's own path");
    exe.ancestors()
        .nth(3)
        .expect("the test runs from target/<profile>/deps")
        .to_path_buf()
}

fn run(what: &str, cmd: &mut Command) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot run {cmd:?}: {e}"));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{what} failed ({}):\n{text}", out.status);
    println!("{what}:\n{text}");
}

#[test]
fn python_package_builds_installs_and_passes_its_tests() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let package = root.join("crates/conefit-py");
    let base = target_dir().join("python");
    let venv = base.join("venv");
    // A fresh environment every run: nothing of an earlier install is tested by accident.
    if venv.exists() {
        std::fs::remove_dir_all(&venv).expect("remove the old virtual environment");
    }
    std::fs::create_dir_all(&base).expect("create target/python");
    let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".to_string());
    run("python -m venv", Command::new(&python).arg("-m").arg("venv").arg(&venv));
    let py = venv.join("bin/python");
    run(
        "pip install crates/conefit-py pytest",
        Command::new(&py)
            .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check"])
            .arg(&package)
            .arg("pytest")
            .env("CARGO_TARGET_DIR", base.join("build")),
    );
    run(
        "pytest crates/conefit-py/tests",
        Command::new(&py)
            .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
            .arg(package.join("tests"))
            .env("CONEFIT_CLI", env!("CARGO_BIN_EXE_conefit"))
            .current_dir(&base),
    );
}
