//! What a fit returns: the [`Atlas`] of patches the stages produced (internal units), and the [`Fit`] that
//! carries it with the tool, the tolerance, the normalisation and the parameters, and answers in the model's
//! units. [`FitOptions`] says what to fit: the tolerance (by default the paper's 5e-4 of the longest
//! bounding-box side, Sec. 5), the units the tool and tolerance are given in, the parameters (Table 1) and what
//! the whole tool is checked against.

use crate::collision::{CheckError, CheckOptions};
use crate::limits::RangeError;
use crate::surface::{Normalization, Surface};
use crate::tool::Tool;
use crate::{Params, DEFAULT_TOLERANCE};

/// The atlas of conical envelopes fitted to a surface, in the surface's internal units (longest bounding-box
/// side 1): what the stages produced. [`Fit`] carries it with the tool, the tolerance and the normalisation,
/// and answers in model units.
#[derive(Clone, Debug)]
pub struct Atlas {
    /// The segmentation and the candidate lines (Sec. 4.1-4.5), with their timings.
    pub lines: crate::LineSearch,
    /// The cluster centres, as line indices (Sec. 4.6).
    pub centers: Vec<crate::pipeline::LineId>,
    /// The ordered chains of lines (Sec. 4.6).
    pub chains: Vec<Vec<crate::pipeline::LineId>>,
    /// How the seeds fared: tried, skipped (little new contact), skipped (the tool cuts the part), gap seeds.
    pub seeds: crate::pipeline::seeding::SeedCounts,
    /// The patches, largest covered area first.
    pub patches: Vec<crate::pipeline::patches::Patch>,
    /// Indices into `patches` chosen by the greedy selection (Sec. 5) among the patches within the tolerance
    /// everywhere, in pick order.
    pub selected: Vec<usize>,
    /// The fraction of the machinable area covered by all patches.
    pub coverage: f64,
    /// The fraction of the machinable area covered by the selected patches.
    pub selected_coverage: f64,
    /// The area of the machined surface, internal units.
    pub area: f64,
    /// The part of `area` buried inside other solids of the part (not machinable), internal units.
    pub buried_area: f64,
    /// The rest, the machinable area the coverage fractions are of, internal units.
    pub machinable_area: f64,
    /// Per sample point of the coverage ([`crate::pipeline::evaluate::SamplePoints`]: the vertices, then the triangle
    /// centroids of the surface's [`crate::pipeline::evaluate::SampleMesh`], on which the maps of every view are drawn): buried.
    pub buried: Vec<bool>,
    /// How the patches were grown (the tolerance in internal units).
    pub grow_options: crate::pipeline::patches::GrowOptions,
    /// The whole tool, internal units.
    pub tool: Tool,
    /// What the tool was checked against (None: checking was off).
    pub checks: Option<crate::collision::CheckSummary>,
    /// The selected patches as one linked program: order, approaches, retracts and links, checked
    /// ([`crate::program`]).
    pub program: crate::program::Program,
    /// Wall-clock seconds per stage, in stage order.
    pub timings: Vec<(String, f64)>,
}

/// The units a tool and a tolerance are given in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Units {
    /// The model's own units (the file's: millimetres for most CAD files).
    #[default]
    Model,
    /// Relative to the longest side of the surface's bounding box: the paper's Table 1 units, which are the
    /// internal units of the pipeline.
    Normalized,
}

/// What to fit besides the surface and the tool.
#[derive(Clone, Debug)]
pub struct FitOptions {
    /// The units of the tool and of `tolerance`.
    pub units: Units,
    /// The largest allowed deviation of an envelope from the surface; None: [`DEFAULT_TOLERANCE`] of the
    /// longest bounding-box side (the paper's 5e-4, Sec. 5).
    pub tolerance: Option<f64>,
    /// The parameters of the method (Table 1).
    pub params: Params,
    /// What the whole tool is checked against: by default the part itself (every face of a CAD model, a mesh
    /// itself); `enabled: false` judges the tool on the fitted surface alone, as in the paper.
    pub check: CheckOptions,
    /// How far along the tool axis the program approaches each patch from and retracts to, in `units`; None:
    /// the tool's axis length L ([`crate::program`]).
    pub clearance: Option<f64>,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            units: Units::Model,
            tolerance: None,
            params: Params::default(),
            check: CheckOptions::model(),
            clearance: None,
        }
    }
}

/// Why a fit could not start: the tool or tolerance cannot mean anything on this part, or a check surface
/// cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// A length of the tool or the tolerance lies outside its range ([`crate::limits`]).
    #[error(transparent)]
    Range(#[from] RangeError),
    /// The tolerance is zero, negative or not a number.
    #[error("the tolerance must be a positive number (got {0})")]
    Tolerance(f64),
    /// A check surface could not be read or built.
    #[error(transparent)]
    Check(#[from] CheckError),
    /// A parameter of [`Params`] lies outside its range ([`Params::check`]).
    #[error("{0}")]
    Params(String),
    /// The clearance is zero, negative, not a number, or more than ten times the part's size.
    #[error("the clearance must be a positive number up to ten times the part's longest side (got {0})")]
    Clearance(f64),
}

/// The tool and the tolerance of a fit in both unit systems, from what the caller gave in `units`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Scaled {
    pub tool: Tool,
    pub tolerance: f64,
    pub internal_tool: Tool,
    pub internal_tolerance: f64,
    /// The program's approach and retract distance, internal units.
    pub internal_clearance: f64,
}

impl Scaled {
    /// Converts and checks `tool`, `tolerance` and `clearance` (in `units`) for a surface normalised by `nz`:
    /// every length of the tool and the tolerance must lie in their ranges relative to the part
    /// ([`crate::limits`]), the clearance be positive and at most ten times the part's longest side (default:
    /// the tool's axis length).
    pub(crate) fn new(
        tool: &Tool,
        tolerance: Option<f64>,
        clearance: Option<f64>,
        units: Units,
        nz: &Normalization,
    ) -> Result<Scaled, FitError> {
        let s = nz.scale;
        let size = match units {
            Units::Model => s,
            Units::Normalized => 1.0,
        };
        crate::limits::check_tool(tool, size)?;
        let (model, internal) = match units {
            Units::Model => (*tool, tool.scaled(1.0 / s)),
            Units::Normalized => {
                let model = tool.scaled(s);
                (
                    model,
                    Tool {
                        cone: tool.cone,
                        ..model.scaled(1.0 / s)
                    },
                )
            }
        };
        let (tolerance, internal_tolerance) = match tolerance {
            // The default is relative to the longest side: exactly DEFAULT_TOLERANCE inside.
            None => (DEFAULT_TOLERANCE * s, DEFAULT_TOLERANCE),
            Some(t) => {
                if !(t > 0.0 && t.is_finite()) {
                    return Err(FitError::Tolerance(t));
                }
                crate::limits::check_tolerance(t, size)?;
                match units {
                    Units::Model => (t, t / s),
                    Units::Normalized => (t * s, t),
                }
            }
        };
        let internal_clearance = match clearance {
            None => internal.cone.length,
            Some(c) => {
                let inside = match units {
                    Units::Model => c / s,
                    Units::Normalized => c,
                };
                if !(inside > 0.0 && inside <= 10.0 && c.is_finite()) {
                    return Err(FitError::Clearance(c));
                }
                inside
            }
        };
        Ok(Scaled {
            tool: model,
            tolerance,
            internal_tool: internal,
            internal_tolerance,
            internal_clearance,
        })
    }
}

/// A finished fit: the atlas with everything needed to read it in the model's units. Exporters take it.
#[derive(Clone, Debug)]
pub struct Fit {
    /// The input as the outputs name it (the path the surface was opened from, or "(in memory)").
    pub input: String,
    /// The stages' result, in the surface's internal units: convert with [`Fit::normalization`], or use the
    /// model-unit accessors.
    pub atlas: Atlas,
    /// The map between the model's units and the internal ones.
    pub normalization: Normalization,
    /// The parameters the fit ran with.
    pub params: Params,
    /// What building the check surfaces had to say (faces that could not be read, ...).
    pub warnings: Vec<String>,
    /// The model's length unit ([`crate::surface::Source::unit`]): what the outputs label lengths with.
    pub unit: crate::surface::unit::LengthUnit,
    pub(crate) scaled: Scaled,
}

/// One patch of a fit, in model units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PatchSummary {
    /// The greedy selection (Sec. 5) chose it.
    pub selected: bool,
    /// The fraction of the machinable area it covers.
    pub area_fraction: f64,
    /// The largest signed distance of its envelope from the surface (eq. 24): the worst undercut, model units.
    pub max_error: f64,
    /// The smallest signed distance (eq. 24; negative: the tool cuts into the surface), model units.
    pub min_error: f64,
    /// Every error sample lies within the tolerance.
    pub within_tolerance: bool,
    /// Some(free) when the whole tool was checked against the part: free is true when it never cuts it.
    pub collision_free: Option<bool>,
    /// The smallest distance between the whole tool and the check surfaces along the motion, model units
    /// (None when not checked or not measured).
    pub clearance: Option<f64>,
}

impl Fit {
    /// The whole tool, model units.
    pub fn tool(&self) -> &Tool {
        &self.scaled.tool
    }

    /// The tolerance, model units.
    pub fn tolerance(&self) -> f64 {
        self.scaled.tolerance
    }

    /// The whole tool in the surface's internal units (what the stages used).
    pub fn internal_tool(&self) -> &Tool {
        &self.scaled.internal_tool
    }

    /// The tolerance in the surface's internal units (what the stages used).
    pub fn internal_tolerance(&self) -> f64 {
        self.scaled.internal_tolerance
    }

    /// The fraction of the machinable area covered by all patches.
    pub fn coverage(&self) -> f64 {
        self.atlas.coverage
    }

    /// The fraction of the machinable area covered by the selected patches.
    pub fn selected_coverage(&self) -> f64 {
        self.atlas.selected_coverage
    }

    /// Each patch, in model units, in the atlas's order (largest covered area first).
    pub fn patches(&self) -> Vec<PatchSummary> {
        let nz = &self.normalization;
        (0..self.atlas.patches.len())
            .map(|k| {
                let p = &self.atlas.patches[k];
                PatchSummary {
                    selected: self.atlas.selected.contains(&k),
                    area_fraction: p.coverage.fraction,
                    max_error: nz.length_to_model(p.errors.max_error()),
                    min_error: nz.length_to_model(p.errors.min_error()),
                    within_tolerance: p.within_tolerance,
                    collision_free: p.check.as_ref().map(|c| c.collision_free),
                    clearance: p
                        .check
                        .as_ref()
                        .and_then(|c| c.clearance.as_ref())
                        .map(|c| nz.length_to_model(c.distance)),
                }
            })
            .collect()
    }

    /// The fit of `surface` whose stages gave `atlas`, with `options`' parameters and the tool and tolerance
    /// `scaled`.
    pub(crate) fn new(
        surface: &Surface,
        atlas: Atlas,
        options: &FitOptions,
        warnings: Vec<String>,
        scaled: Scaled,
    ) -> Fit {
        Fit {
            input: Fit::input_of(surface),
            atlas,
            normalization: surface.normalization,
            params: options.params.clone(),
            warnings,
            unit: surface.source.unit,
            scaled,
        }
    }

    /// The name of a surface's input for the outputs.
    pub(crate) fn input_of(surface: &Surface) -> String {
        surface
            .source
            .path
            .as_ref()
            .map_or_else(|| "(in memory)".to_string(), |p| p.display().to_string())
    }
}
