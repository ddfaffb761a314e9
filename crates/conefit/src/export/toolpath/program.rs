//! DIR/program.apt: every selected patch in one APT CL program, in the machining order of the fit's
//! [`crate::program::Program`]: for each patch a labelled section (its id, area, errors, clearance and check),
//! a `RAPID` to the approach point a clearance up the tool axis from its first position, the approach down the
//! axis, the patch's `GOTO`s (the same positions as patch-K.apt), the retract up the axis, and a `RAPID` link
//! (direct, or lifted when the direct one cuts the part) to the next patch. Every approach, retract and link
//! says whether it was checked collision-free; a move that could not be proved free is marked `NOT
//! COLLISION-FREE` in its own comment and in the header. Model units.

use super::apt::{cutter_values, format_scalar, format_vec, write_comment, write_statement, write_units};
use super::{check_positions, invalid, tool_positions};
use crate::program::{Move, Pose};
use crate::Fit;
use std::io::{self, Write};

fn verdict(m: &Move) -> &'static str {
    match m.collision_free {
        None => "NOT CHECKED",
        Some(true) => "checked collision-free",
        Some(false) => "NOT COLLISION-FREE: the tool cuts the part on this move",
    }
}

/// Writes the program of `fit` (see the module documentation). Refused (`InvalidInput`) before anything is
/// written when a tool position is not finite.
pub fn write_program<W: Write + ?Sized>(w: &mut W, fit: &Fit) -> io::Result<()> {
    let (atlas, nz) = (&fit.atlas, &fit.normalization);
    let program = &atlas.program;
    program.check(atlas.patches.len()).map_err(invalid)?;
    let cone = &fit.tool().cone;
    let cutter = cutter_values(cone).map_err(invalid)?;
    let tol = fit.tolerance();
    let positions: Vec<_> = program
        .order
        .iter()
        .map(|&k| tool_positions(&atlas.patches[k].motion, nz, tol))
        .collect();
    for (p, &k) in positions.iter().zip(&program.order) {
        check_positions(p).map_err(|m| invalid(format!("patch {k}: {m}")))?;
    }
    let goto = |w: &mut W, (tip, axis): Pose| -> io::Result<()> {
        let [x, y, z] = format_vec(nz.to_model(tip));
        let [i, j, k] = format_vec(axis);
        write_statement(w, "GOTO/", &[x, y, z, i, j, k])
    };
    writeln!(w, "PARTNO/CONEFIT PROGRAM")?;
    write_units(w, fit.unit)?;
    write_comment(w, "conefit flank-milling program: every selected patch, linked")?;
    write_comment(w, &format!("source: {}", fit.input))?;
    write_comment(
        w,
        &format!(
            "order: patches {}; approach and retract {} along the tool axis",
            program
                .order
                .iter()
                .map(|k| k.to_string())
                .collect::<Vec<_>>()
                .join(", "),
            format_scalar(nz.length_to_model(program.clearance))
        ),
    )?;
    write_comment(
        w,
        if !program.checked {
            "links, approaches and retracts: NOT CHECKED against the part (--no-check)"
        } else if program.collision_free() {
            "links, approaches and retracts: all checked collision-free against the part"
        } else {
            "WARNING: some link, approach or retract is NOT COLLISION-FREE (marked below)"
        },
    )?;
    write_comment(
        w,
        "feeds and spindle speeds are the post processor's; RAPID marks the moves it may rapid",
    )?;
    writeln!(w, "MULTAX/ON")?;
    write_statement(w, "CUTTER/", &cutter.map(format_scalar))?;
    for (n, (&k, positions)) in program.order.iter().zip(&positions).enumerate() {
        let p = &atlas.patches[k];
        write_comment(
            w,
            &format!(
                "---- patch {k} ({} of {}): {:.2}% of the machinable area",
                n + 1,
                program.order.len(),
                100.0 * p.coverage.fraction
            ),
        )?;
        for note in super::patch_status(atlas, k, nz) {
            write_comment(w, &note)?;
        }
        let approach = &program.approaches[n];
        write_comment(w, &format!("approach: {}", verdict(approach)))?;
        writeln!(w, "RAPID")?;
        goto(w, approach.poses[0])?;
        for pos in positions {
            let [x, y, z] = format_vec(pos.point);
            let [i, j, kk] = format_vec(pos.axis);
            write_statement(w, "GOTO/", &[x, y, z, i, j, kk])?;
        }
        let retract = &program.retracts[n];
        write_comment(w, &format!("retract: {}", verdict(retract)))?;
        goto(w, retract.poses[1])?;
        if let Some(link) = program.links.get(n) {
            write_comment(
                w,
                &format!(
                    "link to patch {}{}: {}",
                    link.to,
                    if link.lifted {
                        " (lifted: the direct link cuts the part)"
                    } else {
                        ""
                    },
                    verdict(&link.path)
                ),
            )?;
            for &pose in &link.path.poses[1..link.path.poses.len() - 1] {
                writeln!(w, "RAPID")?;
                goto(w, pose)?;
            }
        }
    }
    writeln!(w, "FINI")
}
