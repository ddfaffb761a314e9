//! Writing APT CL data: the cutter values, the fixed-point numbers with 12 significant digits, and statements
//! and `$$` comments broken into lines of at most 72 columns with the continuation mark. The conventions are
//! those of the [toolpath module](super).

use super::{check_positions, invalid, ToolPosition};
use crate::geom::DVec3;
use crate::surface::unit::LengthUnit;
use crate::tool::Cone;
use std::io::{self, Write};

/// The column limit of an APT line.
pub const APT_COLUMNS: usize = 72;

/// Significant digits of the numbers in APT files.
const SIGNIFICANT: i32 = 12;
/// The continuation mark that ends a line to be continued (after a comma).
const CONTINUATION: &str = ", $";

/// The CUTTER/d,r,e,f,a,b,h values of a sharp-cornered taper mill (see the module documentation).
pub(super) fn cutter_values(cone: &Cone) -> Result<[f64; 7], String> {
    let (r1, _) = cone.radii();
    let values = [2.0 * r1, 0.0, r1, 0.0, 0.0, cone.half_angle().to_degrees(), cone.length];
    if values.iter().all(|x| x.is_finite()) && r1 >= 0.0 && cone.length > 0.0 {
        Ok(values)
    } else {
        Err(format!("the tool {cone:?} has no finite APT cutter"))
    }
}

/// Decimals for `SIGNIFICANT` significant digits relative to `magnitude` (none for zero).
fn decimals_for(magnitude: f64) -> usize {
    if !(magnitude > 0.0 && magnitude.is_finite()) {
        return 0;
    }
    let exponent = magnitude.log10().floor();
    (f64::from(SIGNIFICANT - 1) - exponent).clamp(0.0, 40.0) as usize
}

/// Fixed-point with `decimals` decimals, trailing zeros trimmed, never "-0".
fn fixed(x: f64, decimals: usize) -> String {
    let mut s = format!("{x:.decimals$}");
    if s.contains('.') {
        let trimmed = s.trim_end_matches('0').trim_end_matches('.').len();
        s.truncate(trimmed);
    }
    if s == "-0" {
        s = "0".into();
    }
    s
}

pub(super) fn format_scalar(x: f64) -> String {
    fixed(x, decimals_for(x.abs()))
}

pub(super) fn format_vec(v: DVec3) -> [String; 3] {
    let decimals = decimals_for(v.abs().max_element());
    v.to_array().map(|x| fixed(x, decimals))
}

/// Writes `head` followed by the comma-separated `items`, broken after commas into lines of at most
/// [`APT_COLUMNS`] columns, each but the last ending with the continuation mark.
pub(super) fn write_statement<W: Write + ?Sized>(w: &mut W, head: &str, items: &[String]) -> io::Result<()> {
    let mut line = String::from(head);
    for (k, item) in items.iter().enumerate() {
        let last = k + 1 == items.len();
        let reserve = if last { 0 } else { CONTINUATION.len() };
        if k == 0 {
            line.push_str(item);
        } else if line.len() + 2 + item.len() + reserve > APT_COLUMNS {
            writeln!(w, "{line}{CONTINUATION}")?;
            line.clone_from(item);
        } else {
            line.push_str(", ");
            line.push_str(item);
        }
    }
    writeln!(w, "{line}")
}

/// Writes `text` as `$$` comment lines of at most [`APT_COLUMNS`] columns, broken at spaces where possible
/// (continuation lines indented), with every character outside printable ASCII replaced by `?`.
pub(super) fn write_comment<W: Write + ?Sized>(w: &mut W, text: &str) -> io::Result<()> {
    let clean: String = text
        .chars()
        .map(|c| match c {
            ' '..='~' => c,
            '\t' | '\n' | '\r' => ' ',
            _ => '?',
        })
        .collect();
    let mut rest = clean.trim_end();
    let mut prefix = "$$ ";
    loop {
        let room = APT_COLUMNS - prefix.len();
        if rest.len() <= room {
            return writeln!(w, "{prefix}{rest}");
        }
        // Break at the last space that fits, else hard at the limit (all ASCII: bytes are columns).
        let cut = match rest[..=room].rfind(' ') {
            Some(i) if i > 0 => i,
            _ => room,
        };
        writeln!(w, "{prefix}{}", rest[..cut].trim_end())?;
        rest = rest[cut..].trim_start();
        prefix = "$$     ";
    }
}

/// The `UNITS/` statement of `unit` when APT has one, and the `$$` comment naming the unit (or saying it is not
/// known): the header of every APT file conefit writes.
pub(super) fn write_units<W: Write + ?Sized>(w: &mut W, unit: LengthUnit) -> io::Result<()> {
    if let Some(units) = unit.apt() {
        writeln!(w, "{units}")?;
    }
    write_comment(
        w,
        &match unit {
            LengthUnit::Unknown => {
                "units: model units, NOT KNOWN (the source names none: give --units), angles in degrees".to_string()
            }
            u => format!("units: {} (those of the source surface), angles in degrees", u.name()),
        },
    )
}

/// Writes the positions of patch `patch_id` as APT CL data: `PARTNO`, `$$` comments (the patch, "model units",
/// the source, the conventions, the tool), `MULTAX/ON`, the tool as `CUTTER/d,r,e,f,a,b,h` (d = 2 r1, r = 0,
/// e = d/2, f = 0, a = 0, b = the half angle in degrees, h = L; `cone_model` in model units), one
/// `GOTO/x,y,z,i,j,k` per position (the tip and the unit axis tip -> shank) and `FINI`. Lines of at most 72
/// columns (continued with `$`), numbers with 12 significant digits (see the module documentation). A tool or
/// position that is not finite is refused (`InvalidInput`) before anything is written.
pub fn write_apt<W: Write + ?Sized>(
    w: &mut W,
    patch_id: usize,
    cone_model: &Cone,
    positions: &[ToolPosition],
    source: &str,
) -> io::Result<()> {
    write_apt_with(w, patch_id, cone_model, positions, source, &[], LengthUnit::Unknown)
}

/// [`write_apt`] with further `$$` comment lines after the tool (the patch's status: selected, within the
/// tolerance, collision-free, clearance) and the model's length unit: `UNITS/MM` or `UNITS/INCHES` after
/// `PARTNO` when it has one, and named in the header comment either way.
pub fn write_apt_with<W: Write + ?Sized>(
    w: &mut W,
    patch_id: usize,
    cone_model: &Cone,
    positions: &[ToolPosition],
    source: &str,
    notes: &[String],
    unit: LengthUnit,
) -> io::Result<()> {
    let cutter = cutter_values(cone_model).map_err(invalid)?;
    check_positions(positions).map_err(invalid)?;
    let (r1, r2) = cone_model.radii();
    writeln!(w, "PARTNO/CONEFIT PATCH {patch_id}")?;
    write_units(w, unit)?;
    write_comment(w, &format!("conefit flank-milling toolpath of patch {patch_id}"))?;
    write_comment(
        w,
        &format!("source: {}", if source.is_empty() { "(unknown)" } else { source }),
    )?;
    write_comment(
        w,
        "GOTO/x,y,z,i,j,k: the tool tip (centre of the thin end) and the unit tool axis from the tip to the shank",
    )?;
    write_comment(
        w,
        &format!(
            "tool: cone with tip radius {}, shank-end radius {}, flute length {}, half angle {} deg",
            format_scalar(r1),
            format_scalar(r2),
            format_scalar(cone_model.length),
            format_scalar(cutter[5]),
        ),
    )?;
    for note in notes {
        write_comment(w, note)?;
    }
    if let (Some(first), Some(last)) = (positions.first(), positions.last()) {
        write_comment(
            w,
            &format!(
                "{} positions, motion parameter t from {} to {}",
                positions.len(),
                first.t,
                last.t
            ),
        )?;
    }
    writeln!(w, "MULTAX/ON")?;
    write_statement(w, "CUTTER/", &cutter.map(format_scalar))?;
    for p in positions {
        let [x, y, z] = format_vec(p.point);
        let [i, j, k] = format_vec(p.axis);
        write_statement(w, "GOTO/", &[x, y, z, i, j, k])?;
    }
    writeln!(w, "FINI")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::toolpath::fixtures::{cone, nz, turn};
    use crate::export::toolpath::{read_apt, tool_positions};
    use proptest::prelude::*;

    #[test]
    fn numbers_have_twelve_significant_digits() {
        assert_eq!(format_scalar(0.0), "0");
        assert_eq!(format_scalar(-0.0), "0");
        assert_eq!(format_scalar(1.5), "1.5");
        assert_eq!(format_scalar(10.0), "10");
        assert_eq!(format_scalar(1.0 / 3.0), "0.333333333333");
        assert_eq!(format_scalar(-123456.789), "-123456.789");
        assert_eq!(format_scalar(2.0e-7), "0.0000002");
        assert_eq!(
            format_vec(DVec3::new(100.0 / 3.0, -1e-20, 0.0)),
            ["33.3333333333", "0", "0"].map(String::from)
        );
        assert_eq!(format_vec(DVec3::new(-1e-14, 0.0, 1.0))[0], "0");
    }

    #[test]
    fn statements_break_at_72_columns() {
        let items: Vec<String> = (0..6).map(|i| format!("-{i}234.5678901234")).collect();
        let mut out = Vec::new();
        write_statement(&mut out, "GOTO/", &items).unwrap();
        let text = String::from_utf8(out).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert!(lines.len() > 1, "{text}");
        for (k, l) in lines.iter().enumerate() {
            assert!(l.len() <= APT_COLUMNS, "{l}");
            assert_eq!(l.ends_with(CONTINUATION), k + 1 < lines.len(), "{l}");
        }
        let joined: String = text.lines().map(|l| l.trim_end_matches('$')).collect();
        assert_eq!(joined, format!("GOTO/{}", items.join(", ")));
        // Short statements stay on one line.
        let mut out = Vec::new();
        write_statement(&mut out, "CUTTER/", &["3".to_string(), "0".to_string()]).unwrap();
        assert_eq!(out, b"CUTTER/3, 0\n");
    }

    #[test]
    fn comments_wrap_and_stay_ascii() {
        let mut out = Vec::new();
        let long = format!("source: /data/\u{e9}t\u{e9}/{}/part.stl\nsecond line", "x".repeat(150));
        write_comment(&mut out, &long).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.is_ascii());
        assert!(text.lines().count() >= 3, "{text}");
        for l in text.lines() {
            assert!(l.starts_with("$$ ") && l.len() <= APT_COLUMNS, "{l}");
        }
        assert!(text.contains("?t?"), "{text}");
        assert!(!text.contains('\r') && text.lines().all(|l| !l.contains('\t')));
    }

    #[test]
    fn apt_round_trips_and_reads_its_cutter() {
        let positions = tool_positions(&turn(), &nz(), 1e-3);
        let mut out = Vec::new();
        write_apt(&mut out, 7, &cone(), &positions, "test \u{2014} memory").unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.starts_with("PARTNO/CONEFIT PATCH 7\n$$ "), "{text}");
        assert!(text.ends_with("FINI\n"));
        assert!(text.lines().all(|l| l.len() <= APT_COLUMNS && l.is_ascii()));
        let (cutter, gotos) = read_apt(&text).unwrap();
        let (r1, _) = cone().radii();
        let want = [2.0 * r1, 0.0, r1, 0.0, 0.0, cone().half_angle().to_degrees(), 10.0];
        assert_eq!(cutter.len(), 7);
        for (a, b) in cutter.iter().zip(want) {
            assert!((a - b).abs() <= 1e-11 * b.abs().max(1.0), "{cutter:?} {want:?}");
        }
        assert_eq!(gotos.len(), positions.len());
        for ((p, a), want) in gotos.iter().zip(&positions) {
            assert!(p.distance(want.point) <= 1e-11 * want.point.length());
            assert!(a.distance(want.axis) <= 1e-11);
        }
    }

    proptest! {
        #[test]
        fn goto_numbers_round_trip(
            x in -1e6f64..1e6, y in -1e3f64..1e3, z in -1.0f64..1.0, e in -8i32..8,
            i in -1.0f64..1.0, j in -1.0f64..1.0, k in -1.0f64..1.0,
        ) {
            let point = DVec3::new(x, y, z) * 10f64.powi(e);
            let axis = DVec3::new(i, j, k).try_normalize().unwrap_or(DVec3::X);
            let mut out = Vec::new();
            let p = ToolPosition { t: 0.0, point, axis };
            write_apt(&mut out, 123_456, &cone(), &[p, p], "").unwrap();
            let text = String::from_utf8(out).unwrap();
            prop_assert!(text.lines().all(|l| l.len() <= APT_COLUMNS));
            let (_, gotos) = read_apt(&text).unwrap();
            prop_assert_eq!(gotos.len(), 2);
            prop_assert!(gotos[0].0.distance(point) <= 1e-11 * point.length().max(1e-300));
            prop_assert!(gotos[0].1.distance(axis) <= 1e-11);
        }
    }
}
