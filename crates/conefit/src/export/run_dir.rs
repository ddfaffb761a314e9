//! One run, one set of files: an output directory never mixes the files of two runs.
//!
//! A run ([`RunDir::begin`]) locks the directory (`.conefit-lock`, holding the process id: a second run into the
//! same directory while the first is going is refused, from another process or another thread alike), removes
//! what a killed run left there (its staging directory and temporary files, once its process is gone), and
//! writes every output into a fresh staging directory inside it. Only when everything is written does
//! [`RunDir::commit`] replace the earlier run: it removes the earlier run's report first (so that a directory
//! caught midway never holds a report without its outputs), then exactly the files the earlier run listed in
//! its manifest (`conefit-files.json`; files a user put there are left alone), writes the new manifest, moves the
//! new files in with the report last, and releases the lock. A run that fails while writing (a full disk, an
//! output that cannot be made) leaves the earlier run as it was. A directory written before manifests existed
//! is cleaned of the names conefit writes ([`is_output_name`]).

use super::write::{write_atomic, WriteError};
use serde::{Deserialize, Serialize};
use std::fs;
use std::io;
use std::path::{Path, PathBuf};

/// The manifest of a run: the names of the files and directories it wrote, one level deep.
pub const MANIFEST: &str = "conefit-files.json";
/// The lock of a directory being written, holding the writer's process id.
pub const LOCK: &str = ".conefit-lock";
/// The staging directories of runs are named this followed by the process id.
pub const STAGING: &str = ".conefit-run-";
/// Reports are moved in last and removed first: their presence means the run's outputs are there.
const REPORTS: [&str; 2] = ["report.json", "sweep.json"];

#[derive(Serialize, Deserialize)]
struct Manifest {
    version: u32,
    files: Vec<String>,
}

/// Whether `name` is one of the files or directories `conefit fit` and `conefit sweep` write into their
/// directory (for directories written before manifests: a sweep's tool directories are recognised by their
/// report.json).
pub fn is_output_name(name: &str) -> bool {
    let fixed = [
        "report.json",
        "report.html",
        "scene.glb",
        "preview.png",
        "surface-error.ply",
        "surface-patches.ply",
        "residual.stl",
        "program.apt",
        "program.nc",
        "sweep.json",
        "sweep.html",
    ];
    fixed.contains(&name)
        || name
            .strip_prefix("patch-")
            .and_then(|rest| {
                let digits = rest.find(|c: char| !c.is_ascii_digit()).unwrap_or(rest.len());
                (digits > 0).then(|| &rest[digits..])
            })
            .is_some_and(|tail| matches!(tail, ".apt" | ".csv" | "-envelope.ply"))
}

fn error(path: &Path, what: &str, e: io::Error) -> WriteError {
    WriteError {
        path: path.to_path_buf(),
        message: format!("{what}: {e}"),
    }
}

/// Whether the process `pid` is running (Linux: /proc; elsewhere every process is taken to be running, so a
/// stale lock is reported rather than broken).
fn alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        Path::new("/proc").join(pid.to_string()).exists()
    } else {
        true
    }
}

/// Removes a file or a directory tree; a missing one is not an error.
fn remove(path: &Path) -> io::Result<()> {
    let result = match fs::symlink_metadata(path) {
        Ok(m) if m.is_dir() => fs::remove_dir_all(path),
        Ok(_) => fs::remove_file(path),
        Err(e) => Err(e),
    };
    match result {
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        r => r,
    }
}

/// A run writing into a directory: see the module documentation.
#[derive(Debug)]
pub struct RunDir {
    dir: PathBuf,
    staging: PathBuf,
    lock: PathBuf,
}

impl RunDir {
    /// Creates `dir` if needed, locks it, clears what a killed run left and makes a fresh staging directory.
    /// Refused when another run holds the lock.
    pub fn begin(dir: &Path) -> Result<RunDir, WriteError> {
        fs::create_dir_all(dir).map_err(|e| error(dir, "cannot create the directory", e))?;
        let lock = dir.join(LOCK);
        take_lock(&lock)?;
        let pid = std::process::id();
        let staging = dir.join(format!("{STAGING}{pid}"));
        // From here on the lock is ours (Drop releases it).
        let run = RunDir {
            dir: dir.to_path_buf(),
            staging,
            lock,
        };
        // No other run can be writing now: every staging directory and manifest temporary is a killed run's.
        let entries = fs::read_dir(dir).map_err(|e| error(dir, "cannot list the directory", e))?;
        for entry in entries.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            let stale =
                name.starts_with(STAGING) || (name.starts_with(&format!(".{MANIFEST}.")) && name.ends_with(".tmp"));
            if stale {
                remove(&entry.path()).map_err(|e| error(&entry.path(), "cannot remove a killed run's leftovers", e))?;
            }
        }
        fs::create_dir(&run.staging).map_err(|e| error(&run.staging, "cannot create the staging directory", e))?;
        Ok(run)
    }

    /// The staging directory: write the run's outputs here.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// Replaces the earlier run's outputs by the staged ones (see the module documentation). `written` are the
    /// staged paths in the order they were written; returns them as they now lie in the directory.
    pub fn commit(self, written: &[PathBuf]) -> Result<Vec<PathBuf>, WriteError> {
        let dir = &self.dir;
        let mut names: Vec<String> = fs::read_dir(&self.staging)
            .map_err(|e| error(&self.staging, "cannot list the staged outputs", e))?
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        // The earlier run: its manifest, or for a directory from before manifests the names conefit writes (and
        // the tool directories its sweep.json names).
        let manifest = dir.join(MANIFEST);
        let earlier: Vec<String> = match fs::read_to_string(&manifest) {
            Ok(text) => serde_json::from_str::<Manifest>(&text)
                .map(|m| m.files)
                .unwrap_or_default(),
            Err(_) => {
                let tools = legacy_sweep_tools(dir);
                fs::read_dir(dir)
                    .map_err(|e| error(dir, "cannot list the directory", e))?
                    .flatten()
                    .filter_map(|e| {
                        let name = e.file_name().to_string_lossy().into_owned();
                        let tool = e.path().is_dir() && tools.contains(&name) && is_run(&e.path());
                        (is_output_name(&name) || tool).then_some(name)
                    })
                    .collect()
            }
        };
        // Before anything is removed: a directory in the way of a new output that is no conefit output is left
        // alone and the run refused.
        for name in &names {
            let to = dir.join(name);
            if to.is_dir() && !earlier.contains(name) && !is_run(&to) {
                return Err(WriteError {
                    path: to,
                    message: "a directory of this name is in the way and holds no conefit outputs: move it away"
                        .to_string(),
                });
            }
        }
        // Never a name outside the directory (a manifest edited by hand), nor the lock or a staging directory.
        let plain = |n: &String| !n.is_empty() && !n.contains(['/', '\\']) && !n.starts_with('.');
        let (reports, rest): (Vec<&String>, Vec<&String>) = earlier
            .iter()
            .filter(|n| plain(n))
            .partition(|n| REPORTS.contains(&n.as_str()));
        for name in reports.into_iter().chain(rest) {
            let path = dir.join(name);
            remove(&path).map_err(|e| error(&path, "cannot remove the earlier run's output", e))?;
        }
        let text = serde_json::to_string_pretty(&Manifest {
            version: 1,
            files: names.clone(),
        })
        .map_err(|e| error(&manifest, "cannot write", io::Error::other(e)))?;
        write_atomic(&manifest, |w| writeln!(w, "{text}"))?;
        let (last, first): (Vec<&String>, Vec<&String>) = names.iter().partition(|n| REPORTS.contains(&n.as_str()));
        for name in first.into_iter().chain(last) {
            let (from, to) = (self.staging.join(name), dir.join(name));
            // A directory of the same name that no manifest listed but that holds conefit's outputs (a tool's,
            // from before manifests; others were refused above).
            if to.is_dir() {
                remove(&to).map_err(|e| error(&to, "cannot replace the earlier output", e))?;
            }
            fs::rename(&from, &to).map_err(|e| error(&to, "cannot move the output into place", e))?;
        }
        Ok(written
            .iter()
            .map(|p| match p.strip_prefix(&self.staging) {
                Ok(rel) => dir.join(rel),
                Err(_) => p.clone(),
            })
            .collect())
    }
}

impl Drop for RunDir {
    fn drop(&mut self) {
        let _ = remove(&self.staging);
        let _ = fs::remove_file(&self.lock);
    }
}

/// Whether `dir` holds a conefit run's outputs (a manifest or a report).
fn is_run(dir: &Path) -> bool {
    dir.join(MANIFEST).is_file() || dir.join("report.json").is_file()
}

/// The tool names of a sweep.json in `dir` (a sweep written before manifests), if there is one.
fn legacy_sweep_tools(dir: &Path) -> Vec<String> {
    let Ok(text) = fs::read_to_string(dir.join("sweep.json")) else {
        return Vec::new();
    };
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
        return Vec::new();
    };
    v["tools"]
        .as_array()
        .map(|a| a.iter().filter_map(|t| t["name"].as_str().map(String::from)).collect())
        .unwrap_or_default()
}

/// Creates the lock file with this process's id; a lock whose process is gone is taken over.
fn take_lock(lock: &Path) -> Result<(), WriteError> {
    use std::io::Write;
    let pid = std::process::id();
    for _ in 0..2 {
        match fs::OpenOptions::new().write(true).create_new(true).open(lock) {
            Ok(mut f) => {
                return writeln!(f, "{pid}").map_err(|e| error(lock, "cannot write the lock", e));
            }
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {
                let holder = fs::read_to_string(lock).ok().and_then(|t| t.trim().parse::<u32>().ok());
                match holder {
                    Some(p) if !alive(p) => {
                        remove(lock).map_err(|e| error(lock, "cannot remove a stale lock", e))?;
                    }
                    _ => {
                        let who = holder.map_or("another conefit run".to_string(), |p| {
                            if p == pid {
                                "another run of this process".to_string()
                            } else {
                                format!("another conefit run (process {p})")
                            }
                        });
                        return Err(WriteError {
                            path: lock.to_path_buf(),
                            message: format!(
                                "{who} is writing into this directory; wait for it to finish, or remove this file if no run is going"
                            ),
                        });
                    }
                }
            }
            Err(e) => return Err(error(lock, "cannot create the lock", e)),
        }
    }
    Err(WriteError {
        path: lock.to_path_buf(),
        message: "cannot take the lock (it keeps coming back)".to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::is_output_name;

    #[test]
    fn output_names() {
        for n in [
            "report.json",
            "patch-0.apt",
            "patch-12.csv",
            "patch-3-envelope.ply",
            "sweep.html",
            "scene.glb",
        ] {
            assert!(is_output_name(n), "{n}");
        }
        for n in [
            "notes.txt",
            "patch-.apt",
            "patch-1.txt",
            "patch-a.csv",
            "report.json.bak",
            "my-patch-1.apt",
        ] {
            assert!(!is_output_name(n), "{n}");
        }
    }
}
