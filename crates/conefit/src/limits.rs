//! The ranges of the numeric parameters, relative to the part they are used on. A tool, tolerance or chord far
//! outside them cannot mean anything (a tool a billionth of the part, a tolerance finer than f64 resolves on
//! it) and would drive the work without bound (every span, sample or triangle sized by them), so they are
//! refused before any work starts, with an error that names the quantity, its value and the range allowed.
//!
//! The part's size is the longest side of the bounding box of the surface used (the internal unit, see
//! [`crate::surface::Normalization`]); the ranges are checked in whichever units the caller gives both in.

use crate::tool::Tool;

/// The tool's lengths (axis length L, width w, the end radii, the shank's and the holder's diameter and length)
/// must lie in [`MIN_TOOL`, `MAX_TOOL`] times the part's size.
pub const MIN_TOOL: f64 = 1e-9;
/// See [`MIN_TOOL`].
pub const MAX_TOOL: f64 = 1e6;
/// The fitting tolerance must lie in [`MIN_TOLERANCE`, `MAX_TOLERANCE`] times the part's size (the collision
/// check tessellates the part at a tenth of it).
pub const MIN_TOLERANCE: f64 = 1e-7;
/// See [`MIN_TOLERANCE`].
pub const MAX_TOLERANCE: f64 = 1.0;
/// The relative chord of a CAD tessellation ([`crate::SurfaceOptions::chord`]) must lie in
/// [`MIN_CHORD`, `MAX_CHORD`].
pub const MIN_CHORD: f64 = 1e-7;
/// See [`MIN_CHORD`].
pub const MAX_CHORD: f64 = 0.1;

/// A numeric parameter that is checked against the part.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// The cone's axis length L.
    Length,
    /// The cone's width w (the distance from the axis midpoint to the surface).
    Width,
    /// The cone's radius at its thin end.
    Radius1,
    /// The cone's radius at its thick end.
    Radius2,
    /// The shank's diameter.
    ShankDiameter,
    /// The shank's length.
    ShankLength,
    /// The holder's diameter.
    HolderDiameter,
    /// The holder's length.
    HolderLength,
    /// The fitting tolerance.
    Tolerance,
    /// The relative chord of a CAD tessellation.
    Chord,
}

impl std::fmt::Display for Quantity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Quantity::Length => "the tool length L",
            Quantity::Width => "the tool width w",
            Quantity::Radius1 => "the tool radius r1 at the thin end",
            Quantity::Radius2 => "the tool radius r2 at the thick end",
            Quantity::ShankDiameter => "the shank diameter",
            Quantity::ShankLength => "the shank length",
            Quantity::HolderDiameter => "the holder diameter",
            Quantity::HolderLength => "the holder length",
            Quantity::Tolerance => "the tolerance",
            Quantity::Chord => "the relative chord",
        })
    }
}

/// A parameter outside its range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "{what} = {} is out of range: it must lie between {} and {}{}",
    number(*value),
    number(*lo),
    number(*hi),
    if *relative {
        format!(" ({} to {} times the part's size {})", number(lo / size), number(hi / size), number(*size))
    } else {
        String::new()
    }
)]
pub struct RangeError {
    /// Which parameter.
    pub what: Quantity,
    /// Its value, in the caller's units.
    pub value: f64,
    /// The smallest value allowed, in the caller's units.
    pub lo: f64,
    /// The largest value allowed, in the caller's units.
    pub hi: f64,
    /// The part's size in the caller's units (1 for a relative quantity).
    pub size: f64,
    /// Whether the range is relative to the part's size.
    pub relative: bool,
}

/// A number for a message, to four significant digits: as a decimal between 1e-4 and 1e6, else in exponent form.
pub fn number(x: f64) -> String {
    let trim = |m: &str| {
        if m.contains('.') {
            m.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            m.to_string()
        }
    };
    if !x.is_finite() || x == 0.0 {
        return x.to_string();
    }
    if x.abs() >= 1e-4 && x.abs() < 1e6 {
        let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
        return trim(&format!("{x:.digits$}"));
    }
    let s = format!("{x:.3e}");
    match s.split_once('e') {
        Some((m, e)) => format!("{}e{e}", trim(m)),
        None => s,
    }
}

/// Checks that `value` is a finite number in [lo, hi] times `size`.
fn check(what: Quantity, value: f64, lo: f64, hi: f64, size: f64) -> Result<(), RangeError> {
    let (lo, hi) = (lo * size, hi * size);
    if value >= lo && value <= hi {
        Ok(())
    } else {
        Err(RangeError {
            what,
            value,
            lo,
            hi,
            size,
            relative: true,
        })
    }
}

/// Checks every length of `tool` (its cone's L, w and end radii, the shank and the holder) against a part of
/// longest bounding-box side `size`, both in the same units: each in [`MIN_TOOL`, `MAX_TOOL`] times `size`.
/// A thin end of radius 0 or less is left to [`crate::Cone::new`] (a cone past its apex). A `size` that is not
/// a positive finite number refuses every tool.
pub fn check_tool(tool: &Tool, size: f64) -> Result<(), RangeError> {
    let c = &tool.cone;
    check(Quantity::Length, c.length, MIN_TOOL, MAX_TOOL, size)?;
    check(Quantity::Width, c.width, MIN_TOOL, MAX_TOOL, size)?;
    let (r1, r2) = c.radii();
    if r1 > 0.0 {
        check(Quantity::Radius1, r1, MIN_TOOL, MAX_TOOL, size)?;
    }
    check(Quantity::Radius2, r2, MIN_TOOL, MAX_TOOL, size)?;
    if let Some(s) = &tool.shank {
        check(Quantity::ShankDiameter, s.diameter, MIN_TOOL, MAX_TOOL, size)?;
        check(Quantity::ShankLength, s.length, MIN_TOOL, MAX_TOOL, size)?;
    }
    if let Some(h) = &tool.holder {
        check(Quantity::HolderDiameter, h.diameter, MIN_TOOL, MAX_TOOL, size)?;
        check(Quantity::HolderLength, h.length, MIN_TOOL, MAX_TOOL, size)?;
    }
    Ok(())
}

/// Checks a fitting tolerance against a part of longest bounding-box side `size` (the same units): in
/// [`MIN_TOLERANCE`, `MAX_TOLERANCE`] times `size`.
pub fn check_tolerance(tolerance: f64, size: f64) -> Result<(), RangeError> {
    check(Quantity::Tolerance, tolerance, MIN_TOLERANCE, MAX_TOLERANCE, size)
}

/// Checks a relative chord ([`crate::SurfaceOptions::chord`]): in [`MIN_CHORD`, `MAX_CHORD`].
pub fn check_chord(chord: f64) -> Result<(), RangeError> {
    check(Quantity::Chord, chord, MIN_CHORD, MAX_CHORD, 1.0).map_err(|e| RangeError { relative: false, ..e })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Cone, Cylinder};

    fn tool(length: f64, slope: f64, width: f64) -> Tool {
        Tool::cone(Cone { length, slope, width })
    }

    #[test]
    fn tools_far_from_the_part_are_refused() {
        let size = 48.0;
        assert!(check_tool(&tool(9.6, 0.05, 0.96), size).is_ok());
        assert!(check_tool(&tool(1e-9 * size, 0.0, 1e-9 * size), size).is_ok());
        for (t, what) in [
            (tool(1e-300, 0.1, 0.96), Quantity::Length),
            (tool(9.6, 0.1, 1e300), Quantity::Width),
            (tool(f64::NAN, 0.1, 0.96), Quantity::Length),
            (tool(9.6, 0.1, f64::INFINITY), Quantity::Width),
            (tool(1e8, 0.0, 1.0), Quantity::Length),
            // Half angle near 90 degrees: the thick end's radius is huge though w and L are not.
            (tool(9.6, 1.0 - 1e-15, 4.9), Quantity::Radius2),
        ] {
            let e = check_tool(&t, size).unwrap_err();
            assert_eq!(e.what, what, "{t:?}");
            assert!(e.to_string().contains("times the part's size"), "{e}");
        }
        let mut t = tool(9.6, 0.05, 0.96);
        t.shank = Some(Cylinder {
            diameter: 2.0,
            length: 1e-12,
        });
        assert_eq!(check_tool(&t, size).unwrap_err().what, Quantity::ShankLength);
        t.shank = None;
        t.holder = Some(Cylinder {
            diameter: 1e9,
            length: 10.0,
        });
        assert_eq!(check_tool(&t, size).unwrap_err().what, Quantity::HolderDiameter);
        assert!(check_tool(&tool(9.6, 0.05, 0.96), f64::NAN).is_err());
    }

    #[test]
    fn numbers_in_messages_are_short() {
        for (x, s) in [
            (0.2, "0.2"),
            (48.0, "48"),
            (0.5281804, "0.5282"),
            (5.2818e-8, "5.282e-8"),
            (1e300, "1e300"),
        ] {
            assert_eq!(number(x), s);
        }
        assert_eq!(number(-1.0), "-1");
        assert_eq!(number(f64::NAN), "NaN");
    }

    #[test]
    fn tolerances_and_chords_have_their_ranges() {
        assert!(check_tolerance(0.024, 48.0).is_ok());
        for t in [0.0, -1.0, 1e-300, 1e-7 * 47.9, 49.0, f64::NAN, f64::INFINITY] {
            assert!(check_tolerance(t, 48.0).is_err(), "{t}");
        }
        assert!(check_chord(5e-5).is_ok() && check_chord(1e-7).is_ok() && check_chord(0.1).is_ok());
        for c in [1e-9, 0.0, 0.5, f64::NAN] {
            let e = check_chord(c).unwrap_err();
            assert!(!e.to_string().contains("part's size"), "{e}");
        }
    }
}
