//! Which tool: fit every tool of a catalogue (or of a grid of the paper's (L, c, w), the analysis of Fig. 12
//! as a measured result) to one surface, name the tool whose selected patches cover most, and plan a few tools
//! that together cover the most with the fewest tool changes.
//!
//! The work that does not depend on the tool (reading, cleaning, the BVH and curvature, the segmentation of
//! Sec. 4.2, the coverage samples and which of them are buried) is done once; the check surfaces are built once
//! for the longest reach among the tools; the tools' fits run in parallel, each deterministic, so the sweep is
//! too.
//!
//! The plan is a greedy set cover over the coverage samples: first the best tool, then each time the tool whose
//! selected patches add the most to what the plan covers, while a tool adds at least
//! [`crate::Params::min_selected_gain`] of the machinable area. Selected patches are within the tolerance
//! everywhere and, where checks apply, collision-free, so the plan's coverage is machinable.

pub mod catalogue;
pub mod grid;

use crate::atlas::Scaled;
use crate::collision::{self, CheckError};
use crate::pipeline::evaluate::{self, Coverage, SamplePoints};
use crate::progress::{Progress, Silent};
use crate::surface::Surface;
use crate::{Fit, FitError, FitOptions, Shared};
use catalogue::CatalogueTool;
use rayon::prelude::*;
use std::time::Instant;

/// One tool's fit in a sweep.
#[derive(Clone, Debug)]
pub struct ToolFit {
    /// The tool's name in the catalogue.
    pub name: String,
    /// Its fit (model units through [`Fit`]'s accessors).
    pub fit: Fit,
    /// Wall-clock seconds of its own stages (the shared work not included; the tools run in parallel).
    pub seconds: f64,
}

/// One step of the plan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanStep {
    /// The tool, an index into [`Sweep::fits`].
    pub tool: usize,
    /// The fraction of the machinable area its selected patches add to the plan's earlier tools.
    pub added_coverage: f64,
}

/// The result of a sweep.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// Every tool's fit, in the catalogue's order.
    pub fits: Vec<ToolFit>,
    /// The tool whose selected patches cover the most (ties: the first), None when no tool covers anything.
    pub best: Option<usize>,
    /// The plan: tools in machining order with what each adds.
    pub plan: Vec<PlanStep>,
    /// The fraction of the machinable area the plan's tools cover together.
    pub plan_coverage: f64,
    /// Seconds of the shared work (segmentation, samples, check surfaces) and of the whole sweep.
    pub shared_seconds: f64,
    /// Wall-clock seconds of the whole sweep.
    pub seconds: f64,
    /// What building the check surfaces had to say.
    pub warnings: Vec<String>,
}

/// Why a sweep could not start.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The catalogue is empty.
    #[error("no tool to sweep")]
    NoTools,
    /// A tool or the tolerance is out of range for the part.
    #[error("tool '{name}' ({source_place}): {error}")]
    Tool {
        /// The tool's name.
        name: String,
        /// Where the catalogue defines it.
        source_place: String,
        /// What is wrong with it.
        error: FitError,
    },
    /// A check surface could not be read or built.
    #[error(transparent)]
    Check(#[from] CheckError),
    /// A parameter of [`crate::Params`] lies outside its range ([`crate::Params::check`]).
    #[error("{0}")]
    Params(String),
}

/// Fits every tool of `tools` (their lengths in `options.units`) to `surface` with the tolerance, parameters and
/// checks of `options`; see the module documentation.
pub fn sweep(surface: &Surface, tools: &[CatalogueTool], options: &FitOptions) -> Result<Sweep, SweepError> {
    sweep_with_progress(surface, tools, options, &Silent)
}

/// [`sweep`], reporting the shared stages and the tools done to `progress`.
pub fn sweep_with_progress(
    surface: &Surface,
    tools: &[CatalogueTool],
    options: &FitOptions,
    progress: &dyn Progress,
) -> Result<Sweep, SweepError> {
    if tools.is_empty() {
        return Err(SweepError::NoTools);
    }
    options.params.check().map_err(SweepError::Params)?;
    let started = Instant::now();
    let nz = &surface.normalization;
    let scaled = tools
        .iter()
        .map(|t| {
            Scaled::new(&t.tool, options.tolerance, options.clearance, options.units, nz).map_err(|error| {
                SweepError::Tool {
                    name: t.name.clone(),
                    source_place: t.source.clone(),
                    error,
                }
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let tolerance = scaled[0].internal_tolerance;
    let mut warnings = Vec::new();
    let reach = scaled
        .iter()
        .map(|s| collision::Checker::reach(&s.internal_tool))
        .fold(0.0, f64::max);
    let checks = crate::checks_for(surface, reach, tolerance, options, &mut warnings)?;
    let shared = Shared::new(surface, &options.params, checks.as_ref(), progress);
    // The programs' moves reach farther than the patches: one set of check surfaces out to the longest tool's
    // reach plus twice its clearance, shared by every tool.
    let move_reach = scaled
        .iter()
        .map(|s| collision::Checker::reach(&s.internal_tool) + 2.0 * s.internal_clearance)
        .fold(0.0, f64::max);
    let move_checks = crate::program::move_checks(surface, move_reach, tolerance, options)?;
    let shared_seconds = started.elapsed().as_secs_f64();
    progress.stage("tools", tools.len() as u64);
    let fits: Vec<ToolFit> = tools
        .par_iter()
        .zip(&scaled)
        .map(|(t, s)| {
            let begun = Instant::now();
            let mut atlas = crate::stages(
                surface,
                &shared,
                &s.internal_tool,
                &options.params,
                tolerance,
                checks.as_ref(),
                &Silent,
            );
            atlas.program = crate::program::plan_against(
                &atlas,
                &s.internal_tool,
                tolerance,
                s.internal_clearance,
                move_checks.as_ref(),
            );
            progress.step(1);
            ToolFit {
                name: t.name.clone(),
                fit: Fit::new(surface, atlas, options, warnings.clone(), *s),
                seconds: begun.elapsed().as_secs_f64(),
            }
        })
        .collect();
    progress.done();
    let best = (0..fits.len())
        .filter(|&i| fits[i].fit.selected_coverage() > 0.0)
        .fold(None, |b: Option<usize>, i| match b {
            Some(j) if fits[j].fit.selected_coverage() >= fits[i].fit.selected_coverage() => Some(j),
            _ => Some(i),
        });
    let (plan, plan_coverage) = plan(&shared.samples, &fits, best, options.params.min_selected_gain);
    Ok(Sweep {
        fits,
        best,
        plan,
        plan_coverage,
        shared_seconds,
        seconds: started.elapsed().as_secs_f64(),
        warnings,
    })
}

/// What a fit's selected patches cover together.
fn selected_cover(samples: &SamplePoints, fit: &Fit) -> Coverage {
    let parts: Vec<&Coverage> = fit
        .atlas
        .selected
        .iter()
        .map(|&i| &fit.atlas.patches[i].coverage)
        .collect();
    Coverage::union(samples, &parts)
}

/// The greedy plan (see the module documentation): the selection's set cover ([`evaluate::select`]) over what
/// each tool's selected patches cover, opened by the best tool even when it adds less than a tool change is
/// worth; and the fraction the plan covers.
fn plan(samples: &SamplePoints, fits: &[ToolFit], best: Option<usize>, min_gain: f64) -> (Vec<PlanStep>, f64) {
    if !(samples.total > 0.0) {
        return (Vec::new(), 0.0);
    }
    let covers: Vec<Coverage> = fits.par_iter().map(|f| selected_cover(samples, &f.fit)).collect();
    let refs: Vec<&Coverage> = covers.iter().collect();
    let mut order = evaluate::select(samples, &refs, min_gain);
    if order.is_empty() {
        order.extend(best);
    }
    let (mut steps, mut chosen, mut before) = (Vec::new(), Vec::new(), 0.0);
    for tool in order {
        chosen.push(&covers[tool]);
        let now = evaluate::union_fraction(samples, &chosen);
        steps.push(PlanStep {
            tool,
            added_coverage: now - before,
        });
        before = now;
    }
    (steps, before)
}
