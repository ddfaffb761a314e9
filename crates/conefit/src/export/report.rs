//! `conefit fit` output: DIR/report.json, everything in the model's units.

use super::candidate_lines::ToolReport;
use crate::export::write::{write_atomic, WriteError};
use crate::surface::Surface;
use crate::Atlas;
use crate::Fit;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Samples of the tool axis written per patch, at least.
pub const AXIS_SAMPLES: usize = 100;

/// The surface as fitted (report.json's "surface"), model units.
#[derive(Serialize)]
pub struct SurfaceReport {
    /// Triangles of the mesh the fit worked on.
    pub triangles: usize,
    /// Total area of the surface, model units squared.
    pub area: f64,
    /// The part of the area inside another solid of the part (not a face of the finished part: not
    /// machinable), model units squared.
    pub buried_area: f64,
    /// The rest, the machinable area that coverage fractions are of, model units squared.
    pub machinable_area: f64,
    /// The smallest corner of the axis-aligned bounding box, model units.
    pub bbox_min: [f64; 3],
    /// The largest corner of the axis-aligned bounding box, model units.
    pub bbox_max: [f64; 3],
    /// The tool was put on the other side of the surface (--flip).
    pub flip: bool,
    /// For a CAD model: the faces (model indices) whose normals were reversed to agree with their shell (see
    /// `conefit info`).
    pub reversed_faces: Vec<usize>,
    /// For a CAD model: the faces (model indices) whose side stays ambiguous.
    pub ambiguous_faces: Vec<usize>,
    /// For a mesh: how its long triangles were split before the curvature estimate (null when none was).
    pub refined: Option<crate::surface::refine::RefineReport>,
}

/// One patch (an entry of report.json's "patches"), model units.
#[derive(Serialize)]
pub struct PatchReport {
    /// Its index among the patches, largest covered area first (the K of the patch-K output files).
    pub id: usize,
    /// The greedy selection (Sec. 5) chose it.
    pub selected: bool,
    /// The fraction of the machinable area this patch covers (swept distance within the tolerance).
    pub area_fraction: f64,
    /// Every error sample within the tolerance.
    pub within_tolerance: bool,
    /// The largest dist(r_ij) - d_j: the worst undercut (material left), model units.
    pub max_error: f64,
    /// The smallest: the worst overcut (eq. 24's min), model units; negative means the tool cuts in.
    pub min_error: f64,
    /// The samples the errors were measured at (m x n).
    pub error_samples: [usize; 2],
    /// Where the patch came from: `{"kind": "chain", "lines"}`, `{"kind": "line", "line"}` or `{"kind": "gap",
    /// "line"}`.
    pub seed: crate::pipeline::patches::SeedKind,
    /// No point of any check surface comes deeper than the tolerance into the tool (flutes, shank, holder)
    /// at any time of the motion; null when checking was off.
    pub collision_free: Option<bool>,
    /// The smallest signed distance measured from any check surface to the tool body over the motion, model
    /// units (negative: the tool reaches into that surface, by at most the tolerance for a collision-free
    /// patch); null when checking was off or nothing came near.
    pub clearance: Option<f64>,
    /// The same over the check surfaces that are not machined, model units.
    pub clearance_other: Option<f64>,
    /// The label of the check surface `clearance_other` was measured on.
    pub clearance_other_surface: Option<String>,
    /// The check surfaces that stopped the motion (it would cut them beyond its ends), or that it cuts.
    pub limited_by: Vec<String>,
    /// The tool axis [px, py, pz, qx, qy, qz] at increasing times; p the end at distance w - cL/2.
    pub axis: Vec<[f64; 6]>,
}

/// report.json's "program": the linked program of program.apt ([`crate::program`]), model units.
#[derive(Serialize)]
pub struct ProgramReport {
    /// The approach and retract distance along the tool axis, model units.
    pub clearance: f64,
    /// The selected patches in machining order.
    pub order: Vec<usize>,
    /// Every approach, retract and link was proved collision-free; null when checking was off.
    pub collision_free: Option<bool>,
    /// Per patch of `order`: its approach along the axis was proved free (null: not checked).
    pub approaches_free: Vec<Option<bool>>,
    /// Per patch of `order`: its retract.
    pub retracts_free: Vec<Option<bool>>,
    /// The links between consecutive patches of `order`.
    pub links: Vec<LinkReport>,
}

/// One link of the program.
#[derive(Serialize)]
pub struct LinkReport {
    /// The patch left.
    pub from: usize,
    /// The patch entered.
    pub to: usize,
    /// Lifted by another clearance because the direct link cuts the part.
    pub lifted: bool,
    /// Proved free (null: not checked).
    pub collision_free: Option<bool>,
}

impl ProgramReport {
    fn new(p: &crate::program::Program, nz: &crate::surface::Normalization) -> ProgramReport {
        ProgramReport {
            clearance: nz.length_to_model(p.clearance),
            order: p.order.clone(),
            collision_free: p.checked.then(|| p.collision_free()),
            approaches_free: p.approaches.iter().map(|m| m.collision_free).collect(),
            retracts_free: p.retracts.iter().map(|m| m.collision_free).collect(),
            links: p
                .links
                .iter()
                .map(|l| LinkReport {
                    from: l.from,
                    to: l.to,
                    lifted: l.lifted,
                    collision_free: l.path.collision_free,
                })
                .collect(),
        }
    }
}

/// A shank or holder, model units.
#[derive(Serialize)]
pub struct CylinderReport {
    /// Diameter, model units.
    pub diameter: f64,
    /// Length along the tool axis, model units.
    pub length: f64,
}

/// The whole tool: the cone, and the shank and holder when given (null otherwise).
#[derive(Serialize)]
pub struct FitToolReport {
    /// The flutes' cone; its keys stand in the tool object itself.
    #[serde(flatten)]
    pub cone: ToolReport,
    /// The shank above the cone's thick end.
    pub shank: Option<CylinderReport>,
    /// The holder above the shank.
    pub holder: Option<CylinderReport>,
}

/// What the tool was checked against.
#[derive(Serialize)]
pub struct CheckReport {
    /// The whole tool was checked against the part (false: --no-check; the lists of surfaces are then empty).
    pub enabled: bool,
    /// The check surfaces: every face of a CAD model within the tool's reach of the machined faces, the input
    /// mesh, the --check files.
    pub surfaces: Vec<String>,
    /// The solids of the part (its closed shells, or the closed components of a mesh): a tool standing wholly
    /// inside one cuts it although no surface crosses the tool; points of the machined surface inside another
    /// one are buried.
    pub solids: Vec<String>,
    /// Faces that could not be made into check surfaces (not checked).
    pub unchecked: Vec<String>,
    /// Triangles of the check mesh.
    pub triangles: usize,
    /// How far the check triangles may stand off the surfaces (the CAD tessellation's chord), model units: the
    /// check is conservative by this much.
    pub chord: f64,
    /// Whether a shank was given (without one only the flutes' cone is checked).
    pub shank_checked: bool,
    /// What a reader must know about the check ([`check_notes`], and faces left unchecked).
    pub notes: Vec<String>,
}

/// report.json: the whole fit, in model units.
#[derive(Serialize)]
pub struct Report<'a> {
    /// The version of the report's format (1).
    pub version: u32,
    /// The input as the outputs name it (the path the surface was opened from, or "(in memory)").
    pub input: &'a str,
    /// The model's length unit, that of every length in the report: "mm", "cm", "m", "inch", "ft", or "unknown"
    /// (a mesh given without --units, or a CAD file naming none).
    pub units: &'static str,
    /// The surface as fitted.
    pub surface: SurfaceReport,
    /// The whole tool, model units.
    pub tool: FitToolReport,
    /// What the tool was checked against.
    pub check: CheckReport,
    /// The largest allowed deviation of an envelope from the surface, model units.
    pub tolerance: f64,
    /// What the coverage fractions are fractions of: "machinable_area" (the surface less its buried area).
    pub coverage_of: &'static str,
    /// The area fraction covered by the union of all patches.
    pub coverage: f64,
    /// The area fraction covered by the selected patches.
    pub selected_coverage: f64,
    /// The machinable area no selected patch covers, model units squared: what a point-milling finish must
    /// machine (residual.stl): the machinable area times (1 - selected_coverage).
    pub residual_area: f64,
    /// Every patch, largest covered area first.
    pub patches: Vec<PatchReport>,
    /// The selected patches linked into one program (program.apt).
    pub program: ProgramReport,
    /// How the seeds fared (Sec. 4.7, [`crate::pipeline::seeding`]).
    pub seeds: crate::pipeline::seeding::SeedCounts,
    /// The parameters the fit ran with: "table1" (Table 1), "grow" (patch growth) and "vsa" (segmentation), lengths in
    /// internal units (relative to the longest bounding-box side), not the model's.
    pub params: serde_json::Value,
    /// Wall-clock seconds per stage, by stage name.
    pub timings_s: BTreeMap<String, f64>,
}

impl<'a> Report<'a> {
    /// The report of `fit` on `surface` (the surface it was fitted to), in model units.
    pub fn new(surface: &Surface, fit: &'a Fit) -> Self {
        let (input, atlas, params) = (fit.input.as_str(), &fit.atlas, &fit.params);
        let (cone, tolerance) = (&fit.tool().cone, fit.tolerance());
        let nz = surface.normalization;
        let info = crate::export::info::SurfaceInfo::of(surface);
        let machinable = info.area - atlas.buried_area * nz.scale * nz.scale;
        let patches = atlas
            .patches
            .iter()
            .enumerate()
            .map(|(id, p)| {
                let labels = |ids: &[u32]| -> Vec<String> {
                    let sources = atlas.checks.as_ref().map_or(&[][..], |c| &c.sources[..]);
                    ids.iter()
                        .filter_map(|&i| sources.get(i as usize).map(|s| s.label.clone()))
                        .collect()
                };
                let check = p.check.as_ref();
                let (t0, t1) = p.motion.range();
                let axis = (0..AXIS_SAMPLES)
                    .map(|i| {
                        let t = t0 + (t1 - t0) * i as f64 / (AXIS_SAMPLES - 1) as f64;
                        let (a, b) = p.motion.axis(t);
                        let (a, b) = (nz.to_model(a), nz.to_model(b));
                        [a.x, a.y, a.z, b.x, b.y, b.z]
                    })
                    .collect();
                PatchReport {
                    id,
                    selected: atlas.selected.contains(&id),
                    area_fraction: p.coverage.fraction,
                    within_tolerance: p.within_tolerance,
                    max_error: nz.length_to_model(p.errors.max_error()),
                    min_error: nz.length_to_model(p.errors.min_error()),
                    error_samples: [p.errors.m, p.errors.n],
                    seed: p.seed,
                    collision_free: check.map(|c| c.collision_free),
                    clearance: check.and_then(|c| c.clearance).map(|c| nz.length_to_model(c.distance)),
                    clearance_other: check
                        .and_then(|c| c.clearance_other)
                        .map(|c| nz.length_to_model(c.distance)),
                    clearance_other_surface: check
                        .and_then(|c| c.clearance_other)
                        .and_then(|c| labels(&[c.source]).pop()),
                    limited_by: check.map_or(Vec::new(), |c| labels(&c.limited_by)),
                    axis,
                }
            })
            .collect();
        let params = serde_json::json!({
            "table1": params,
            "grow": atlas.grow_options,
            "vsa": crate::pipeline::segment::VsaOptions::from(params),
        });
        Report {
            version: 1,
            input,
            units: fit.unit.name(),
            surface: SurfaceReport {
                triangles: info.triangles,
                area: info.area,
                buried_area: atlas.buried_area * nz.scale * nz.scale,
                machinable_area: machinable,
                bbox_min: info.bbox_min,
                bbox_max: info.bbox_max,
                flip: info.flipped,
                reversed_faces: info
                    .sewing
                    .as_ref()
                    .map(|w| w.reversed_faces.clone())
                    .unwrap_or_default(),
                ambiguous_faces: info
                    .sewing
                    .as_ref()
                    .map(|w| w.ambiguous_faces.clone())
                    .unwrap_or_default(),
                refined: info.refined,
            },
            tool: FitToolReport {
                cone: ToolReport::new(cone),
                shank: atlas.tool.shank.map(|c| CylinderReport {
                    diameter: nz.length_to_model(c.diameter),
                    length: nz.length_to_model(c.length),
                }),
                holder: atlas.tool.holder.map(|c| CylinderReport {
                    diameter: nz.length_to_model(c.diameter),
                    length: nz.length_to_model(c.length),
                }),
            },
            check: CheckReport::new(atlas, &nz),
            tolerance,
            coverage_of: "machinable_area",
            coverage: atlas.coverage,
            selected_coverage: atlas.selected_coverage,
            residual_area: machinable * (1.0 - atlas.selected_coverage),
            patches,
            program: ProgramReport::new(&atlas.program, &nz),
            seeds: atlas.seeds,
            params,
            timings_s: atlas.timings.iter().cloned().collect(),
        }
    }

    /// Writes the report as JSON, atomically.
    pub fn write(&self, path: &Path) -> Result<(), WriteError> {
        write_atomic(path, |w| {
            serde_json::to_writer(&mut *w, self).map_err(std::io::Error::other)?;
            writeln!(w)
        })
    }
}

impl CheckReport {
    fn new(atlas: &Atlas, nz: &crate::surface::Normalization) -> CheckReport {
        let mut notes = check_notes(atlas);
        let Some(c) = &atlas.checks else {
            return CheckReport {
                enabled: false,
                surfaces: Vec::new(),
                solids: Vec::new(),
                unchecked: Vec::new(),
                triangles: 0,
                chord: 0.0,
                shank_checked: false,
                notes,
            };
        };
        if !c.unchecked.is_empty() {
            notes.push(format!(
                "{} faces could not be read as check surfaces and were not checked",
                c.unchecked.len()
            ));
        }
        CheckReport {
            enabled: true,
            surfaces: c.sources.iter().filter(|s| !s.solid).map(|s| s.label.clone()).collect(),
            solids: c.sources.iter().filter(|s| s.solid).map(|s| s.label.clone()).collect(),
            unchecked: c.unchecked.clone(),
            triangles: c.triangles,
            chord: nz.length_to_model(c.chord),
            shank_checked: atlas.tool.shank.is_some(),
            notes,
        }
    }
}

/// What a reader of the output must know about the collision check: that it was off, or that the shank was
/// not checked.
pub fn check_notes(atlas: &Atlas) -> Vec<String> {
    let mut notes = Vec::new();
    if atlas.checks.is_none() {
        notes.push(
            "collision checking is off (--no-check): the tool was judged on the fitted surface alone and may cut \
             the rest of the part"
                .to_string(),
        );
    } else if atlas.tool.shank.is_none() {
        notes
            .push("no shank was given (--shank D,H): only the flutes' cone was checked, not what holds it".to_string());
    }
    notes
}
