//! Helpers shared by the end-to-end tests of the `conefit` command.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the `conefit` binary built for these tests.
pub fn conefit(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_conefit"))
        .args(args)
        .output()
        .expect("the conefit binary runs")
}

/// Runs the `conefit` binary with one environment variable set.
pub fn conefit_env(args: &[&str], var: &str, value: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_conefit"))
        .args(args)
        .env(var, value)
        .output()
        .expect("the conefit binary runs")
}

/// A real surface from ../shared/data beside the project.
pub fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(name)
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Fails the test with the command's output unless it succeeded.
pub fn ok(o: &Output) {
    assert!(o.status.success(), "{}\n{}", stdout(o), stderr(o));
}

/// A JSON file.
pub fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// The tool axis samples [px, py, pz, qx, qy, qz] of a report's patch as (p, q) pairs.
pub fn axis_of(v: &serde_json::Value) -> Vec<(conefit::geom::DVec3, conefit::geom::DVec3)> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|a| {
            let f = |k: usize| a[k].as_f64().unwrap();
            (
                conefit::geom::DVec3::new(f(0), f(1), f(2)),
                conefit::geom::DVec3::new(f(3), f(4), f(5)),
            )
        })
        .collect()
}
