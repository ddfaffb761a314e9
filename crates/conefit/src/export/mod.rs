//! What leaves the library, always in the model's own units: the report (JSON and HTML), toolpaths (APT CL data
//! and CSV), meshes (PLY, glTF) and a picture (PNG).

pub mod candidate_lines;
pub mod gltf;
pub mod html;
pub mod info;
pub mod maps;
pub mod mesh;
pub mod post;
pub mod render;
pub mod report;
pub mod residual;
pub mod run_dir;
pub mod sweep;
pub mod toolpath;
pub mod write;

use crate::export::write::WriteError;
use crate::surface::Surface;
use crate::Fit;
use std::path::{Path, PathBuf};

/// Everything `conefit fit -o DIR` writes about `fit` of `surface`: report.json; patch-K.apt, patch-K.csv and
/// patch-K-envelope.ply for every patch K; program.apt (the selected patches linked, [`crate::program`]) and
/// program.nc (its G-code for a five-axis machine, [`post`]); surface-error.ply and surface-patches.ply; residual.stl (what no
/// selected patch covers, [`residual`]); report.html; scene.glb;
/// preview.png; and the manifest conefit-files.json. One run, one set of files ([`run_dir`]): everything is
/// written into a staging directory first and replaces the earlier run's files (exactly those) only when all is
/// written, so DIR never mixes two runs nor holds a report without its outputs; a run into a directory another
/// run is writing is refused. Returns the paths written, in the order written.
pub fn write_outputs(dir: &Path, surface: &Surface, fit: &Fit) -> Result<Vec<PathBuf>, WriteError> {
    write_outputs_with(dir, surface, fit, &OutputOptions::for_fit(fit))
}

/// The cutting feed of program.nc when none is given: 1000 mm a minute in the model's unit (1000 model units a
/// minute when the unit is unknown).
pub const DEFAULT_FEED_MM: f64 = 1000.0;

/// What the outputs need beyond the fit: the machine and feed of program.nc ([`post`]).
#[derive(Clone, Debug)]
pub struct OutputOptions {
    /// The post's machine and feed.
    pub post: post::PostOptions,
}

impl OutputOptions {
    /// The defaults for `fit`: the `ac-table` machine (A in [-120, 120] degrees) and [`DEFAULT_FEED_MM`].
    pub fn for_fit(fit: &Fit) -> OutputOptions {
        OutputOptions::for_unit(fit.unit)
    }

    /// The defaults for a model in `unit` (see [`OutputOptions::for_fit`]).
    pub fn for_unit(unit: crate::surface::unit::LengthUnit) -> OutputOptions {
        OutputOptions {
            post: post::PostOptions {
                machine: post::machine::Machine::preset("ac-table").expect("the default machine"),
                feed: DEFAULT_FEED_MM / unit.millimetres().unwrap_or(1.0),
            },
        }
    }
}

/// [`write_outputs`] with `options` (program.nc's machine and feed).
pub fn write_outputs_with(
    dir: &Path,
    surface: &Surface,
    fit: &Fit,
    options: &OutputOptions,
) -> Result<Vec<PathBuf>, WriteError> {
    let run = run_dir::RunDir::begin(dir)?;
    let written = write_outputs_into(run.path(), surface, fit, options)?;
    run.commit(&written)
}

/// [`write_outputs`]' files, written straight into `dir` (a run's staging directory).
fn write_outputs_into(
    dir: &Path,
    surface: &Surface,
    fit: &Fit,
    options: &OutputOptions,
) -> Result<Vec<PathBuf>, WriteError> {
    let mut written = Vec::new();
    let report = dir.join("report.json");
    report::Report::new(surface, fit).write(&report)?;
    written.push(report);
    written.extend(toolpath::write_toolpaths(dir, fit)?);
    let program = dir.join("program.apt");
    write::write_atomic(&program, |w| toolpath::write_program(w, fit))?;
    written.push(program);
    let nc = dir.join("program.nc");
    write::write_atomic(&nc, |w| post::write_gcode_or_refusal(w, fit, &options.post))?;
    written.push(nc);
    let maps = maps::SurfaceMaps::new(surface, fit);
    written.extend(mesh::write_meshes(dir, surface, fit, &maps)?);
    let rest = dir.join("residual.stl");
    residual::write_residual(&rest, &residual::residual(surface, fit, &maps))?;
    written.push(rest);
    let page = dir.join("report.html");
    html::write_html(&page, surface, fit, &maps)?;
    written.push(page);
    let scene = dir.join("scene.glb");
    gltf::write_scene(&scene, surface, fit, &maps)?;
    written.push(scene);
    let picture = dir.join("preview.png");
    render::fit_picture(surface, fit, &maps, 1200, 800).write_png(&picture)?;
    written.push(picture);
    Ok(written)
}
