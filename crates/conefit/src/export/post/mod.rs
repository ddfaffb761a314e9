//! A G-code post for five-axis machines with tool-centre-point control: DIR/program.nc, the linked program
//! of [`crate::program`] as blocks of tip X Y Z (part coordinates, model units) and the two rotary angles of
//! the [`machine::Machine`] (degrees).
//!
//! - **Angles**: every tool axis has up to two solutions ([`machine::Machine::solutions`]); along the program the
//!   one is taken that moves the rotaries least from the previous position (a continuous axis unwrapped by whole
//!   turns to the nearest equivalent, so there is no 360-degree unwind inside a cut) and lies within the
//!   limits. Near the singularity (the tool along the outer axis, A = 0 on an AC table) the outer angle is ill
//!   defined; choosing the least motion lets the inner axis pass through zero to the other sign instead of the
//!   outer axis spinning half a turn, and exactly on the singularity the outer angle is held.
//! - **Feeds**: rapids (approach points and links) as G0; cutting moves (approach, patch, retract) as G1 in
//!   inverse time (G93): F = feed / the longest distance any point of the tool axis travels on the block, so
//!   that no point of the axis moves faster than `feed` (model units a minute) however the rotaries turn.
//! - **Units**: G21 for millimetres, G20 for inches (the model's other units are converted: a
//!   metre model to millimetres, ...); for an unknown unit neither is written and the header says so.
//!
//! [`angles`] is the inverse kinematics on its own: tests turn its angles back into tool axes.

pub mod machine;

use crate::geom::DVec3;
use crate::surface::unit::LengthUnit;
use crate::Fit;
use machine::Machine;
use std::io::{self, Write};

/// How to post.
#[derive(Clone, Debug)]
pub struct PostOptions {
    /// The machine's kinematics and limits.
    pub machine: Machine,
    /// The cutting feed: model units a minute of the fastest point of the tool axis.
    pub feed: f64,
}

/// One block's angles: the outer and the inner rotary, degrees.
pub type Angles = (f64, f64);

/// The angle equivalent to `a` by whole turns nearest to `near`, within `limits` when given (None if no
/// equivalent lies within them).
fn unwrap(a: f64, near: f64, limits: Option<(f64, f64)>) -> Option<f64> {
    let k = ((near - a) / 360.0).round();
    let best = a + 360.0 * k;
    match limits {
        None => Some(best),
        Some((lo, hi)) => [best, best - 360.0, best + 360.0, a]
            .into_iter()
            .filter(|x| *x >= lo - 1e-9 && *x <= hi + 1e-9)
            .min_by(|x, y| (x - near).abs().total_cmp(&(y - near).abs())),
    }
}

/// The rotary angles for each unit tool axis of `axes` in turn (see the module documentation), starting from
/// `start` (None: the solution nearest to zero); None for an axis no solution within the limits reaches.
pub fn angles(machine: &Machine, axes: &[DVec3], start: Option<Angles>) -> Vec<Option<Angles>> {
    let [outer, inner] = &machine.rotary;
    let mut prev = start;
    axes.iter()
        .map(|&v| {
            let (po, pi) = prev.unwrap_or((0.0, 0.0));
            let best = machine
                .solutions(v.normalize_or(DVec3::Z), po)
                .into_iter()
                .filter_map(|(o, i)| Some((unwrap(o, po, outer.limits)?, unwrap(i, pi, inner.limits)?)))
                .min_by(|a, b| {
                    let cost = |x: &Angles| (x.0 - po).abs() + (x.1 - pi).abs();
                    cost(a).total_cmp(&cost(b))
                });
            if best.is_some() {
                prev = best;
            }
            best
        })
        .collect()
}

/// A number with `d` decimals, without a negative zero.
fn fixed(x: f64, d: usize) -> String {
    let s = format!("{x:.d$}");
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// [`write_gcode`], or when the machine cannot post the program (a tool axis beyond its limits), a program.nc
/// that says why in comments and moves nothing (only `M30`): never a program that would drive the machine past
/// its limits, and never a missing file that an older run's could be mistaken for.
pub fn write_gcode_or_refusal<W: Write + ?Sized>(w: &mut W, fit: &Fit, o: &PostOptions) -> io::Result<()> {
    let mut text = Vec::new();
    match write_gcode(&mut text, fit, o) {
        Ok(()) => w.write_all(&text),
        Err(e) if e.kind() == io::ErrorKind::InvalidInput => {
            writeln!(w, "%")?;
            writeln!(
                w,
                "(CONEFIT PROGRAM NOT POSTED FOR MACHINE {})",
                o.machine.name.replace(['(', ')'], "")
            )?;
            writeln!(w, "({})", e.to_string().replace(['(', ')'], "").to_uppercase())?;
            writeln!(
                w,
                "(USE PROGRAM.APT WITH A POST FOR THIS MACHINE, OR --MACHINE / --A-LIMITS)"
            )?;
            writeln!(w, "M30")?;
            writeln!(w, "%")
        }
        Err(e) => Err(e),
    }
}

/// One pose of the program: tip (model units), unit axis, and whether the move to it is a rapid.
struct Block {
    tip: DVec3,
    axis: DVec3,
    rapid: bool,
    comment: Option<String>,
}

/// Writes DIR/program.nc for `fit` (see the module documentation). A position the machine cannot reach within
/// its limits makes the whole program an error (`InvalidInput`) naming the patch: nothing half-written.
pub fn write_gcode<W: Write + ?Sized>(w: &mut W, fit: &Fit, o: &PostOptions) -> io::Result<()> {
    let invalid = |m: String| io::Error::new(io::ErrorKind::InvalidInput, m);
    if !(o.feed > 0.0 && o.feed.is_finite()) {
        return Err(invalid(format!("the feed must be a positive number (got {})", o.feed)));
    }
    let (atlas, nz) = (&fit.atlas, &fit.normalization);
    let program = &atlas.program;
    program.check(atlas.patches.len()).map_err(invalid)?;
    let model = |(tip, axis): crate::program::Pose| (nz.to_model(tip), axis);
    let mut blocks: Vec<Block> = Vec::new();
    for (n, &k) in program.order.iter().enumerate() {
        let (tip, axis) = model(program.approaches[n].poses[0]);
        blocks.push(Block {
            tip,
            axis,
            rapid: true,
            comment: Some(format!("patch {k}: approach")),
        });
        for p in crate::export::toolpath::tool_positions(&atlas.patches[k].motion, nz, fit.tolerance()) {
            blocks.push(Block {
                tip: p.point,
                axis: p.axis,
                rapid: false,
                comment: None,
            });
        }
        let (tip, axis) = model(program.retracts[n].poses[1]);
        blocks.push(Block {
            tip,
            axis,
            rapid: false,
            comment: Some(format!("patch {k}: retract")),
        });
        if let Some(l) = program.links.get(n) {
            for &pose in &l.path.poses[1..l.path.poses.len() - 1] {
                let (tip, axis) = model(pose);
                blocks.push(Block {
                    tip,
                    axis,
                    rapid: true,
                    comment: Some(format!("link to patch {} (lifted)", l.to)),
                });
            }
        }
    }
    let axes: Vec<DVec3> = blocks.iter().map(|b| b.axis).collect();
    let solved = angles(&o.machine, &axes, None);
    let [outer, inner] = &o.machine.rotary;
    if let Some(i) = solved.iter().position(|a| a.is_none()) {
        return Err(invalid(format!(
            "the tool axis {} (block {i}) is out of the machine's reach: {} and {} within their limits cannot point it",
            axes[i], outer.name, inner.name
        )));
    }
    let (g_units, scale, decimals) = match fit.unit {
        LengthUnit::Mm | LengthUnit::Cm | LengthUnit::M => ("G21", fit.unit.millimetres().unwrap_or(1.0), 4),
        LengthUnit::Inch | LengthUnit::Ft => ("G20", fit.unit.millimetres().unwrap_or(25.4) / 25.4, 5),
        LengthUnit::Unknown => ("", 1.0, 5),
    };
    let length = fit.tool().cone.length;
    writeln!(w, "%")?;
    writeln!(w, "(CONEFIT PROGRAM - {})", fit.input.replace(['(', ')'], ""))?;
    writeln!(
        w,
        "(MACHINE {} - {} - {} OUTER, {} INNER, TOOL-CENTRE-POINT CONTROL)",
        o.machine.name.replace(['(', ')'], ""),
        o.machine.kinematics,
        outer.name,
        inner.name
    )?;
    match fit.unit {
        LengthUnit::Unknown => writeln!(w, "(UNITS UNKNOWN - NO G20 OR G21: SET THE MACHINE'S UNITS)")?,
        u => writeln!(
            w,
            "(MODEL UNITS {} - WRITTEN IN {})",
            u.name(),
            if g_units == "G21" { "MM" } else { "INCH" }
        )?,
    }
    writeln!(
        w,
        "(PATCHES {})",
        program
            .order
            .iter()
            .map(|k| k.to_string())
            .collect::<Vec<_>>()
            .join(" ")
    )?;
    if !program.checked {
        writeln!(w, "(WARNING - MOVES NOT CHECKED AGAINST THE PART)")?;
    } else if !program.collision_free() {
        writeln!(
            w,
            "(WARNING - SOME LINK, APPROACH OR RETRACT CUTS THE PART - SEE PROGRAM.APT)"
        )?;
    }
    writeln!(w, "(SPINDLE SPEED AND TOOL CHANGE ARE THE OPERATOR'S)")?;
    if g_units.is_empty() {
        writeln!(w, "G90 G17 G40 G80")?;
    } else {
        writeln!(w, "{g_units} G90 G17 G40 G80")?;
    }
    writeln!(w, "G43.4 H1")?;
    let mut last: Option<(DVec3, DVec3)> = None;
    let mut mode = "";
    for (b, a) in blocks.iter().zip(&solved) {
        let (ao, ai) = a.unwrap_or_default();
        if let Some(c) = &b.comment {
            writeln!(w, "({})", c.to_uppercase())?;
        }
        let p = scale * b.tip;
        let coords = format!(
            "X{} Y{} Z{} {}{} {}{}",
            fixed(p.x, decimals),
            fixed(p.y, decimals),
            fixed(p.z, decimals),
            inner.name,
            fixed(ai, 6),
            outer.name,
            fixed(ao, 6)
        );
        if b.rapid {
            if mode != "G94" {
                writeln!(w, "G94")?;
                mode = "G94";
            }
            writeln!(w, "G0 {coords}")?;
        } else {
            if mode != "G93" {
                writeln!(w, "G93")?;
                mode = "G93";
            }
            let travel = last.map_or(0.0, |(t, v)| {
                let (q0, q1) = (t + length * v, b.tip + length * b.axis);
                t.distance(b.tip).max(q0.distance(q1))
            });
            if travel <= 1e-12 * nz.scale {
                last = Some((b.tip, b.axis));
                continue;
            }
            writeln!(w, "G1 {coords} F{}", fixed(o.feed / travel, 4))?;
        }
        last = Some((b.tip, b.axis));
    }
    writeln!(w, "G94")?;
    writeln!(w, "G49")?;
    writeln!(w, "M30")?;
    writeln!(w, "%")
}
