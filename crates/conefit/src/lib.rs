//! conefit: automatic fitting of conical envelopes to free-form surfaces for flank CNC machining, after
//! "Automatic fitting of conical envelopes to free-form surfaces for flank CNC machining" (the paper).
//!
//! Open a surface (a mesh: STL, OBJ, PLY; or a CAD model: IGES, STEP), give the tool in the model's units (or
//! as the paper's (L, c, w) relative to the part with [`Units::Normalized`]) and fit; the [`Fit`] answers in
//! model units and every exporter takes it:
//!
//! ```
//! use conefit::{Cone, FitOptions, Surface, SurfaceOptions, Tool};
//! # let dir = tempfile::tempdir().unwrap();
//! # let path = dir.path().join("envelope.stl");
//! # // An exact envelope of the cone below (0.5 model units across), coarsely meshed so that the example is quick.
//! # let spec = conefit::synth::EnvelopeSpec {
//! #     resolution: (81, 51),
//! #     ..conefit::synth::EnvelopeSpec::new(conefit::synth::TrueMotion::default_rotation())
//! # };
//! # conefit::synth::write_envelope(&spec, &path).unwrap();
//! let surface = Surface::open(&path, &SurfaceOptions::default())?;
//! // The paper's tool: axis length L, slope c, width w (model units); or Cone::from_radii(r1, r2, L).
//! let tool = Tool::cone(Cone::new(0.2, 0.1, 0.03)?);
//! // The default tolerance is 5e-4 of the longest bounding-box side; the tool is checked against the part.
//! let fit = conefit::fit(&surface, &tool, &FitOptions::default())?;
//! println!("{:.1}% of the surface can be flank-milled within {:.2e}", 100.0 * fit.selected_coverage(), fit.tolerance());
//! for (k, p) in fit.patches().iter().enumerate() {
//!     println!("patch {k}: {:.1}% of the area, errors {:.2e} to {:.2e}", 100.0 * p.area_fraction, p.min_error, p.max_error);
//! }
//! assert!(fit.selected_coverage() > 0.5);
//! conefit::export::write_outputs(&dir.path().join("out"), &surface, &fit)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! The pipeline (Sec. 4-5 of the paper), one module per stage in [`pipeline`] and plain data between them:
//! ```text
//! file --Surface::open--> Surface (welded, oriented, scaled to a longest side of 1, BVH, curvature)
//!      --segment::segment--> Segmentation (Sec. 4.2: VSA regions, barycentres, adjacency)
//!      --candidates::region_seeds, candidates::candidate_lines--> CandidateLines (Sec. 4.1, 4.3-4.5)
//!      --cluster::cluster, order::order--> chains of lines (Sec. 4.6)
//!      --patches::patch_seeds, seeding (patches::grow: motion, optimize)--> motions within the tolerance (Sec. 4.7)
//!      --patches::free_parts (collision)--> their stretches where the whole tool clears the whole part
//!      --evaluate::select_patches--> Atlas { patches, coverage, selection } (Sec. 5), in a Fit
//! ```
//! [`find_lines`] runs the stages up to the candidate lines, [`fit`] all of them. The CAD kernel (NURBS, the IGES
//! and STEP readers) is the crate `conefit_cad`.
// Numeric code: `!(x > 0.0)` is how a NaN is refused along with the non-positive numbers, and indexed loops
// over small fixed arrays read like the formulas they implement.
#![warn(missing_docs)]
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]
pub mod atlas;
pub mod collision;
pub mod export;
pub mod geom;
pub mod limits;
pub mod linalg;
pub mod memory;
pub mod params;
pub mod pipeline;
pub mod program;
pub mod progress;
pub mod rng;
pub mod surface;
pub mod sweep;
pub mod synth;
pub mod tool;

pub use atlas::{Atlas, Fit, FitError, FitOptions, PatchSummary, Units};
pub use params::{Params, DEFAULT_TOLERANCE};
pub use progress::{Progress, Silent};
pub use surface::{Footpoint, Surface, SurfaceOptions};
pub use tool::{Cone, Cylinder, Tool};

use pipeline::{candidates, cluster, evaluate, order, patches, seeding, segment};
use std::time::Instant;

/// The candidate lines of a cone on a surface and what produced them.
#[derive(Clone, Debug)]
pub struct LineSearch {
    /// The VSA segmentation of the surface (Sec. 4.2).
    pub segmentation: segment::Segmentation,
    /// The movable candidate lines (Sec. 4.1, 4.3-4.5), internal units.
    pub candidates: candidates::CandidateLines,
    /// Wall-clock seconds per stage.
    pub timings: Vec<(String, f64)>,
}

/// Sec. 4.1-4.5: segments the surface (VSA), seeds the normals through the region barycentres and finds the
/// movable lines of `cone`, given in `units`.
pub fn find_lines(surface: &Surface, cone: &Cone, units: Units, params: &Params) -> LineSearch {
    find_lines_with_progress(surface, cone, units, params, &Silent)
}

/// [`find_lines`], reporting its stages to `progress`.
pub fn find_lines_with_progress(
    surface: &Surface,
    cone: &Cone,
    units: Units,
    params: &Params,
    progress: &dyn Progress,
) -> LineSearch {
    let cone = match units {
        Units::Model => cone.scaled(1.0 / surface.normalization.scale),
        Units::Normalized => *cone,
    };
    find_lines_internal(surface, &cone, params, progress)
}

/// [`find_lines`] with `cone` in the surface's internal units.
fn find_lines_internal(surface: &Surface, cone: &Cone, params: &Params, progress: &dyn Progress) -> LineSearch {
    let t = Instant::now();
    let segmentation = segmentation(surface, params, progress);
    let seconds = t.elapsed().as_secs_f64();
    lines_on(surface, segmentation, seconds, cone, params, progress)
}

/// Sec. 4.2: the VSA segmentation of `surface`, reported to `progress`.
fn segmentation(surface: &Surface, params: &Params, progress: &dyn Progress) -> segment::Segmentation {
    progress.stage("segmenting (VSA)", 0);
    let segmentation = segment::segment(surface, &segment::VsaOptions::from(params));
    progress.done();
    segmentation
}

/// Sec. 4.3-4.5 on a segmentation made in `seconds`: the candidate lines of `cone` (internal units).
fn lines_on(
    surface: &Surface,
    segmentation: segment::Segmentation,
    seconds: f64,
    cone: &Cone,
    params: &Params,
    progress: &dyn Progress,
) -> LineSearch {
    let mut timings = vec![("segmentation".to_string(), seconds)];
    let t = Instant::now();
    let seeds = candidates::region_seeds(surface, &segmentation, cone, params);
    progress.stage("candidate lines", seeds.len() as u64);
    let candidates =
        candidates::candidate_lines_with_progress(surface, &seeds, &segmentation.face_region, cone, params, progress);
    progress.done();
    timings.push(("candidate_lines".to_string(), t.elapsed().as_secs_f64()));
    LineSearch {
        segmentation,
        candidates,
        timings,
    }
}

/// The work of a fit that does not depend on the tool, done once when several tools are fitted to one surface
/// (a sweep): the segmentation (Sec. 4.2) and the coverage samples with the buried ones excluded.
pub(crate) struct Shared {
    /// The VSA segmentation and the seconds it took.
    pub segmentation: segment::Segmentation,
    pub segmentation_seconds: f64,
    /// The coverage samples of the surface; those inside other solids of the part (buried) excluded.
    pub samples: evaluate::SamplePoints,
}

impl Shared {
    /// The segmentation of `surface` and its coverage samples, checked for burial against `checks`' solids.
    pub(crate) fn new(
        surface: &Surface,
        params: &Params,
        checks: Option<&collision::CheckMesh>,
        progress: &dyn Progress,
    ) -> Shared {
        let t = Instant::now();
        let segmentation = segmentation(surface, params, progress);
        let segmentation_seconds = t.elapsed().as_secs_f64();
        let mut samples = evaluate::SamplePoints::of(surface);
        // Buried area: points of the machined surface inside another solid of the part are not part of the
        // finished part's surface; they count neither as covered nor in the machinable area.
        if let Some(m) = checks {
            let buried = collision::shells::buried(&samples, surface, &m.shells);
            samples.exclude(&buried);
        }
        Shared {
            segmentation,
            segmentation_seconds,
            samples,
        }
    }
}

/// The whole method (Sec. 4-5) on `surface` with the whole `tool` (cone, shank, holder), the tool and the
/// tolerance given in `options.units` (the model's by default; the tolerance by default 5e-4 of the longest
/// bounding-box side): candidate lines, clustering and ordering, seeds (chains and single lines), optimisation
/// and growth of every seed that adds enough new contact, then of gap seeds ([`seeding`]), the collision check
/// of the whole tool against the part ([`FitOptions::check`]; each motion cut to its collision-free stretches),
/// measurement, and selection among the patches within the tolerance and collision-free.
///
/// Refuses a tool or tolerance outside its range for the part, and check surfaces that cannot be read
/// ([`FitError`]).
pub fn fit(surface: &Surface, tool: &Tool, options: &FitOptions) -> Result<Fit, FitError> {
    fit_with_progress(surface, tool, options, &Silent)
}

/// [`fit`], reporting its stages to `progress`.
pub fn fit_with_progress(
    surface: &Surface,
    tool: &Tool,
    options: &FitOptions,
    progress: &dyn Progress,
) -> Result<Fit, FitError> {
    options.params.check().map_err(FitError::Params)?;
    let scaled = atlas::Scaled::new(
        tool,
        options.tolerance,
        options.clearance,
        options.units,
        &surface.normalization,
    )?;
    let (tool, tolerance) = (&scaled.internal_tool, scaled.internal_tolerance);
    let mut warnings = Vec::new();
    let t = Instant::now();
    let checks = checks_for(
        surface,
        collision::Checker::reach(tool),
        tolerance,
        options,
        &mut warnings,
    )?;
    let check_time = t.elapsed().as_secs_f64();
    let shared = Shared::new(surface, &options.params, checks.as_ref(), progress);
    let mut atlas = stages(
        surface,
        &shared,
        tool,
        &options.params,
        tolerance,
        checks.as_ref(),
        progress,
    );
    if checks.is_some() {
        atlas.timings.insert(0, ("check_surfaces".to_string(), check_time));
    }
    drop(checks);
    let t = Instant::now();
    atlas.program = program::plan_for(surface, &atlas, tool, tolerance, scaled.internal_clearance, options)?;
    atlas.timings.push(("program".to_string(), t.elapsed().as_secs_f64()));
    Ok(Fit::new(surface, atlas, options, warnings, scaled))
}

/// The check surfaces of `options.check` for tools reaching `reach` (internal units), or None when checking
/// is off.
pub(crate) fn checks_for(
    surface: &Surface,
    reach: f64,
    tolerance: f64,
    options: &FitOptions,
    warnings: &mut Vec<String>,
) -> Result<Option<collision::CheckMesh>, collision::CheckError> {
    if !options.check.enabled {
        return Ok(None);
    }
    collision::build_checks(surface, reach, tolerance, &options.check, warnings).map(Some)
}

/// The stages of [`fit`] on the surface's internal units, after the tool and the tolerance are converted and
/// checked, the check surfaces built (`checks` None: checking off) and the tool-independent work done
/// (`shared`).
pub(crate) fn stages(
    surface: &Surface,
    shared: &Shared,
    tool: &Tool,
    params: &Params,
    tolerance: f64,
    checks: Option<&collision::CheckMesh>,
    progress: &dyn Progress,
) -> Atlas {
    let cone = &tool.cone;
    let checker = checks.map(|m| collision::Checker::new(m, tool, tolerance));
    let segmentation = shared.segmentation.clone();
    let lines = lines_on(
        surface,
        segmentation,
        shared.segmentation_seconds,
        cone,
        params,
        progress,
    );
    let mut timings = lines.timings.clone();
    let t = Instant::now();
    let all = &lines.candidates.lines;
    let features = cluster::features(surface, all, params);
    let clustering = cluster::cluster(&features, params.k);
    let chains = order::order(all, &clustering.centers, &features, &lines.segmentation, params);
    timings.push(("clustering_ordering".to_string(), t.elapsed().as_secs_f64()));
    let t = Instant::now();
    let grow_options = patches::GrowOptions::new(params, tolerance);
    let samples = &shared.samples;
    let probes = patches::probes(surface, all);
    let seeds = patches::patch_seeds(all, &probes, &chains, &clustering.centers, cone);
    let seeding = seeding::Seeding {
        surface,
        cone,
        samples,
        grow: &grow_options,
        checker: checker.as_ref(),
        min_gain: params.min_selected_gain,
    };
    let (mut found, seeds) = seeding.run(&seeds, all, &probes, progress);
    timings.push(("patches".to_string(), t.elapsed().as_secs_f64()));
    found.sort_by(|a, b| b.coverage.area.total_cmp(&a.coverage.area));
    let selection = evaluate::select_patches(samples, &found, params.min_selected_gain);
    Atlas {
        lines,
        centers: clustering.centers,
        chains,
        seeds,
        patches: found,
        selected: selection.selected,
        coverage: selection.coverage,
        selected_coverage: selection.selected_coverage,
        area: samples.total + samples.excluded_area,
        buried_area: samples.excluded_area,
        machinable_area: samples.total,
        buried: samples.excluded.clone(),
        grow_options,
        tool: *tool,
        checks: checks.map(|c| c.summary()),
        program: program::Program::default(),
        timings,
    }
}
