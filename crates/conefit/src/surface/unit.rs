//! The model's length unit: what a CAD file names (STEP's SI_UNIT / CONVERSION_BASED_UNIT, IGES's global
//! section), what the user gives for a mesh (meshes carry none), or unknown, which the outputs then say. Every
//! length leaves conefit in the model's own unit; the unit only labels them (report.json `units`, the APT
//! `UNITS/` statement, the CSV header, the HTML report) and scales scene.glb to metres as glTF requires.

use serde::Serialize;

/// A length unit of a model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LengthUnit {
    /// Millimetres.
    Mm,
    /// Centimetres.
    Cm,
    /// Metres.
    M,
    /// Inches.
    Inch,
    /// Feet.
    Ft,
    /// Not known: a mesh given without `--units`, or a CAD file naming a unit this does not know.
    #[default]
    Unknown,
}

impl LengthUnit {
    /// The units a user can name (`--units`), by their short names.
    pub const NAMED: [LengthUnit; 5] = [
        LengthUnit::Mm,
        LengthUnit::Cm,
        LengthUnit::M,
        LengthUnit::Inch,
        LengthUnit::Ft,
    ];

    /// The unit a file or a user names ("MM", "millimetre", "INCH", "in", "M", "metre", ...; case and plural
    /// ignored), Unknown for none or a name this does not know.
    pub fn from_name(name: Option<&str>) -> LengthUnit {
        match name.map(|n| n.trim().to_ascii_lowercase()).as_deref() {
            Some("mm" | "millimetre" | "millimeter" | "millimetres" | "millimeters") => LengthUnit::Mm,
            Some("cm" | "centimetre" | "centimeter" | "centimetres" | "centimeters") => LengthUnit::Cm,
            Some("m" | "metre" | "meter" | "metres" | "meters") => LengthUnit::M,
            Some("in" | "inch" | "inches") => LengthUnit::Inch,
            Some("ft" | "foot" | "feet") => LengthUnit::Ft,
            _ => LengthUnit::Unknown,
        }
    }

    /// A unit the user names with `--units` (mm, cm, m, inch, ft and their long names); the message lists them.
    pub fn parse(name: &str) -> Result<LengthUnit, String> {
        match LengthUnit::from_name(Some(name)) {
            LengthUnit::Unknown => Err(format!(
                "'{name}' is not a length unit: use {}",
                LengthUnit::NAMED.map(|u| u.name()).join(", ")
            )),
            u => Ok(u),
        }
    }

    /// The short name: "mm", "cm", "m", "inch", "ft" or "unknown" (report.json's `units`).
    pub fn name(self) -> &'static str {
        match self {
            LengthUnit::Mm => "mm",
            LengthUnit::Cm => "cm",
            LengthUnit::M => "m",
            LengthUnit::Inch => "inch",
            LengthUnit::Ft => "ft",
            LengthUnit::Unknown => "unknown",
        }
    }

    /// Millimetres per unit (None when unknown).
    pub fn millimetres(self) -> Option<f64> {
        match self {
            LengthUnit::Mm => Some(1.0),
            LengthUnit::Cm => Some(10.0),
            LengthUnit::M => Some(1000.0),
            LengthUnit::Inch => Some(25.4),
            LengthUnit::Ft => Some(304.8),
            LengthUnit::Unknown => None,
        }
    }

    /// Metres per unit, the scale glTF's metres need (None when unknown).
    pub fn metres(self) -> Option<f64> {
        self.millimetres().map(|mm| mm / 1000.0)
    }

    /// The APT `UNITS/` statement the unit has (`UNITS/MM`, `UNITS/INCHES`); None for the others, whose
    /// positions a post processor must be told the unit of (the header comment says it).
    pub fn apt(self) -> Option<&'static str> {
        match self {
            LengthUnit::Mm => Some("UNITS/MM"),
            LengthUnit::Inch => Some("UNITS/INCHES"),
            _ => None,
        }
    }

    /// How the outputs say it: "mm", ..., or "unknown (the input names no length unit)".
    pub fn describe(self) -> &'static str {
        match self {
            LengthUnit::Unknown => "unknown (the input names no length unit; give it with --units)",
            u => u.name(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::LengthUnit;

    #[test]
    fn names_parse_and_convert() {
        assert_eq!(LengthUnit::from_name(Some(" MILLIMETRE ")), LengthUnit::Mm);
        assert_eq!(LengthUnit::from_name(Some("INCH")), LengthUnit::Inch);
        assert_eq!(LengthUnit::from_name(Some("furlong")), LengthUnit::Unknown);
        assert_eq!(LengthUnit::from_name(None), LengthUnit::Unknown);
        for u in LengthUnit::NAMED {
            assert_eq!(LengthUnit::parse(u.name()), Ok(u));
        }
        assert!(LengthUnit::parse("parsec").unwrap_err().contains("mm, cm, m, inch, ft"));
        assert_eq!(LengthUnit::Inch.metres(), Some(0.0254));
        assert_eq!(LengthUnit::Unknown.metres(), None);
        assert_eq!(LengthUnit::Mm.apt(), Some("UNITS/MM"));
        assert_eq!(LengthUnit::M.apt(), None);
    }
}
