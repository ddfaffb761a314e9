//! Toolpaths: the tool positions of every patch's motion, in model units, as APT CL data and as CSV.
//!
//! # Conventions
//!
//! - **Reference point and axis.** Every position is the tool *tip*, the thin end p of the axis (at distance
//!   w - cL/2 from the surface, radius r1), and the unit tool axis from the tip towards the shank, i.e. along
//!   p -> q (the thick end, radius r2). A position is written as the 5-axis `GOTO/x,y,z,i,j,k` of APT CL data
//!   (ISO 4343 style), preceded by `MULTAX/ON`.
//! - **Cutter.** The 7-parameter APT cutter `CUTTER/d,r,e,f,a,b,h`: d the diameter at the tip, r the corner
//!   radius, e the horizontal distance of the corner centre from the axis, f its height above the tip plane,
//!   a the base angle, b the taper angle between the axis and the side of the cone, h the height (here: of the
//!   fluted cone). A sharp-cornered taper mill is d = 2 r1, r = 0, e = d/2, f = 0, a = 0, b = the half angle
//!   in degrees, h = L. Sources checked: the APT cutter statement `CUTTER/dia, radius, e, f, alpha, beta, h`
//!   with the points given as the tool end centre (expertsmind.com, "Start Point and Cutter"); the parameter
//!   meanings D, Rc, Rr (corner centre to centreline), Rz (corner centre to tip plane), alpha (tip cone to the
//!   horizontal plane), beta (centreline to wall cone) (HiAPI manual, "APT Tool Definition",
//!   superhightech.com.tw); and the HSMWorks / Autodesk APT post processors, which write e = d/2 - r, f = r and
//!   the taper angle in degrees.
//! - **Units.** Model units (those of the surface file) throughout; no `UNITS/` statement is written since the
//!   file's unit is unknown, a `$$` comment says so. Angles in degrees.
//! - **What is not written.** Only the cutting motion of one patch: no approach or retract, feed rate, spindle
//!   or tool change. A post processor or the user's CAM adds those.
//! - **Numbers** are written fixed-point (no exponent) with 12 significant digits relative to the largest
//!   component of their vector (each CUTTER value on its own), so they read back within 1e-11 relative.
//! - **Lines** are at most 72 columns ([`APT_COLUMNS`]); a longer statement breaks after a comma and ends the
//!   line with the continuation mark ` $`. Comments are `$$` lines, ASCII only.
//!
//! The CSV (`t,x,y,z,i,j,k`) holds the same positions with the motion's parameter t, every number in Rust's
//! shortest round-trip form.

mod apt;
mod apt_reader;
mod csv;
#[cfg(test)]
mod fixtures;
mod positions;
mod program;

pub use apt::{write_apt, write_apt_with, APT_COLUMNS};
pub use apt_reader::{read_apt, AptData};
pub use csv::write_csv;
pub use positions::{tool_positions, MAX_POSITIONS};
pub use program::write_program;

use crate::export::write::{write_atomic, WriteError};
use crate::geom::DVec3;
use crate::surface::Normalization;
use crate::Atlas;
use crate::Fit;
use apt::cutter_values;
use rayon::prelude::*;
use std::io;
use std::path::{Path, PathBuf};

/// One tool position, model units: the motion's parameter t, the reference point (the tip: the p end of the
/// axis) and the unit tool axis from p towards q.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToolPosition {
    /// The motion's parameter t at this position.
    pub t: f64,
    /// The reference point: the tip, the p end of the axis, model units.
    pub point: DVec3,
    /// The unit tool axis, from p towards q.
    pub axis: DVec3,
}

impl ToolPosition {
    fn is_finite(&self) -> bool {
        self.t.is_finite() && self.point.is_finite() && self.axis.is_finite()
    }
}

fn invalid(message: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, message)
}

/// The first position that cannot be written, as a message.
fn check_positions(positions: &[ToolPosition]) -> Result<(), String> {
    match positions.iter().enumerate().find(|(_, p)| !p.is_finite()) {
        Some((k, p)) => Err(format!(
            "tool position {k} is not finite (t = {}, point = {}, axis = {})",
            p.t, p.point, p.axis
        )),
        None => Ok(()),
    }
}

/// Writes DIR/patch-K.apt and DIR/patch-K.csv for every patch K of the atlas (K its index in `atlas.patches`,
/// as in the report), each atomically (a file is complete or absent, an older one is replaced only by a
/// complete one); creates DIR if needed. `nz` maps the atlas to model units, `cone_model` and `tolerance_model`
/// (see [`tool_positions`]) are in model units, `source` names the surface in the APT header. All positions are
/// computed and checked before the first file is written, so a tool, tolerance or patch that cannot be written
/// leaves DIR untouched. Returns the paths written, the .apt before the .csv of each patch. Files of patches
/// from an earlier run with more patches are left alone.
pub fn write_toolpaths(dir: &Path, fit: &Fit) -> Result<Vec<PathBuf>, WriteError> {
    let (atlas, nz, source) = (&fit.atlas, &fit.normalization, fit.input.as_str());
    let (cone_model, tolerance_model) = (&fit.tool().cone, fit.tolerance());
    let error = |path: PathBuf, message: String| WriteError { path, message };
    let apt = |k: usize| dir.join(format!("patch-{k}.apt"));
    let csv = |k: usize| dir.join(format!("patch-{k}.csv"));
    if !(tolerance_model > 0.0) {
        return Err(error(
            dir.to_path_buf(),
            format!("the toolpath tolerance must be a positive number (got {tolerance_model})"),
        ));
    }
    cutter_values(cone_model).map_err(|m| error(dir.to_path_buf(), m))?;
    let all: Vec<Vec<ToolPosition>> = atlas
        .patches
        .par_iter()
        .map(|p| tool_positions(&p.motion, nz, tolerance_model))
        .collect();
    for (k, positions) in all.iter().enumerate() {
        if positions.is_empty() {
            let (t0, t1) = atlas.patches[k].motion.range();
            return Err(error(
                apt(k),
                format!("patch {k} has no tool positions: its parameter range [{t0}, {t1}] is not finite"),
            ));
        }
        check_positions(positions).map_err(|m| error(apt(k), format!("patch {k}: {m}")))?;
    }
    std::fs::create_dir_all(dir).map_err(|e| error(dir.to_path_buf(), format!("cannot create the directory: {e}")))?;
    let mut written = Vec::with_capacity(2 * all.len());
    for (k, positions) in all.iter().enumerate() {
        let path = apt(k);
        let notes = patch_status(atlas, k, nz);
        write_atomic(&path, |w| {
            write_apt_with(w, k, cone_model, positions, source, &notes, fit.unit)
        })?;
        written.push(path);
        let path = csv(k);
        write_atomic(&path, |w| write_csv(w, positions, fit.unit))?;
        written.push(path);
    }
    Ok(written)
}

/// The status of patch `k` for its APT header: selected or not, within the tolerance, collision-free (and
/// against what), the clearance (model units), and what the check did not cover.
pub fn patch_status(atlas: &Atlas, k: usize, nz: &Normalization) -> Vec<String> {
    let p = &atlas.patches[k];
    let yes = |b: bool| if b { "yes" } else { "NO" };
    let mut out = vec![
        format!(
            "selected: {}; within the tolerance everywhere: {}",
            if atlas.selected.contains(&k) { "yes" } else { "no" },
            yes(p.within_tolerance)
        ),
        format!(
            "errors (eq. 24): max {} (material left), min {} (overcut), model units",
            nz.length_to_model(p.errors.max_error()),
            nz.length_to_model(p.errors.min_error())
        ),
    ];
    let sources = atlas.checks.as_ref().map_or(&[][..], |c| &c.sources[..]);
    let label = |i: u32| sources.get(i as usize).map_or("?".to_string(), |s| s.label.clone());
    match &p.check {
        None => out.push("collision-free: NOT CHECKED (--no-check): the tool may cut the rest of the part".into()),
        Some(c) => {
            let what = if atlas.tool.shank.is_some() {
                "the whole tool"
            } else {
                "the flutes' cone (no shank given: the shank was not checked)"
            };
            out.push(format!(
                "collision-free: {} ({what} against the check surfaces)",
                yes(c.collision_free)
            ));
            if let Some(cl) = c.clearance {
                out.push(format!(
                    "clearance: {} model units (smallest signed distance from a check surface to the tool)",
                    nz.length_to_model(cl.distance)
                ));
            }
            if !c.limited_by.is_empty() {
                let names: Vec<String> = c.limited_by.iter().map(|&i| label(i)).collect();
                out.push(format!("limited by: {}", names.join(", ")));
            }
        }
    }
    if let Some(c) = &atlas.checks {
        if !c.unchecked.is_empty() {
            out.push(format!("NOT checked (could not be read): {}", c.unchecked.join(", ")));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::fixtures::{cone, nz, translation};
    use super::*;
    use crate::tool::Cone;

    #[test]
    fn non_finite_input_is_refused_before_writing() {
        let mut positions = tool_positions(&translation(), &nz(), 1e-3);
        positions[3].point.y = f64::NAN;
        let mut out = Vec::new();
        let e = write_apt(&mut out, 0, &cone(), &positions, "").unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidInput);
        assert!(e.to_string().contains("position 3"), "{e}");
        assert!(out.is_empty());
        let e = write_csv(&mut out, &positions, crate::surface::unit::LengthUnit::Unknown).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidInput);
        assert!(out.is_empty());
        let bad = Cone {
            length: f64::INFINITY,
            slope: 0.1,
            width: 1.0,
        };
        assert!(write_apt(&mut out, 0, &bad, &positions[..2], "").is_err());
        assert!(out.is_empty());
    }
}
