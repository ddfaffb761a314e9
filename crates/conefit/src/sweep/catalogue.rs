//! A tool catalogue: the tools a sweep fits, one a row of a CSV file, or the tapered mills of an Autodesk Fusion
//! (HSM) tool library.
//!
//! **CSV.** A header names the columns, in any order: `name`, `r1`, `r2`, `length` (the radii at the thin and
//! the thick end of the flutes and the flutes' length along the axis, as a machinist names a tapered mill), and
//! optionally `shank_diameter` and `shank_length` (a cylinder on the thick end) and `holder_diameter` and
//! `holder_length` (one above the shank). Lengths are in the surface's model units (or normalised, as the
//! sweep is told). Lines starting with `#` are comments, blank lines are skipped, fields may be quoted. Every
//! row that is not a tool is an error naming the file and its line.
//!
//! **Fusion tool library** (the JSON its Tool Library exports, `{"data": [...]}`; a `.tools` file is a zip of it
//! and is not read): every tool of type `"tapered mill"` becomes a catalogue tool. Its tip diameter `DC`, taper
//! angle `TA` (degrees, from the axis) and flute length `LCF` give r1 = DC / 2, L = LCF and
//! r2 = r1 + L tan TA; its shaft diameter `SFDM` and the length below the holder `LB` (or the overall length
//! `OAL`) give the shank, of length LB - LCF (or OAL - LCF). Lengths are converted from the library's `unit`
//! ("millimeters" or "inches") to the model's. A tapered ball-nose mill (corner radius `RE` > 0) is read as the
//! cone of its flank, which its ball tip does not follow over the last R (1 - sin TA) of the flutes: a warning
//! says so. Other tool types are skipped (counted in the warnings).

use crate::tool::{Cone, Cylinder, Tool};
use std::path::Path;

/// The names of the files a sweep writes beside the tools' output directories: no tool may take them.
pub const RESERVED: [&str; 2] = ["sweep.json", "sweep.html"];

/// The line (from 1) of `text` at a csv position, from its byte offset (the csv crate's own line count leaves
/// out blank lines), the blank lines before it skipped.
fn line_of(text: &str, p: &csv::Position) -> u64 {
    let bytes = text.as_bytes();
    let mut end = (p.byte() as usize).min(text.len());
    // A record's position is where the previous one ended: step over the blank lines between them.
    while end < bytes.len() && bytes[end].is_ascii_whitespace() {
        end += 1;
    }
    bytes[..end].iter().filter(|&&b| b == b'\n').count() as u64 + 1
}

/// One tool of a catalogue.
#[derive(Clone, Debug, PartialEq)]
pub struct CatalogueTool {
    /// The tool's name: unique in its catalogue, and the name of its output directory.
    pub name: String,
    /// The whole tool, in the units of the catalogue's file (model units for a CSV, converted for a Fusion
    /// library).
    pub tool: Tool,
    /// Where the tool is defined: "FILE:LINE" (CSV) or "FILE: tool N" (Fusion).
    pub source: String,
}

/// A tool catalogue read from a file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Catalogue {
    /// The tools, in the file's order.
    pub tools: Vec<CatalogueTool>,
    /// What reading had to say (skipped tools, ball tips).
    pub warnings: Vec<String>,
}

/// A catalogue that could not be read: the file, the line where known, and what is wrong.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{place}: {message}")]
pub struct CatalogueError {
    /// "FILE:LINE", "FILE: tool N" or "FILE".
    pub place: String,
    /// What is wrong.
    pub message: String,
}

/// Millimetres per model unit of a Fusion library's conversion, when the model's unit is known.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelUnit {
    /// How many millimetres one model unit is (1 for millimetres, 25.4 for inches).
    pub millimetres: f64,
    /// Whether the unit was known or assumed (millimetres) for want of one.
    pub assumed: bool,
}

impl ModelUnit {
    /// The unit a CAD file names ("MM", "millimetre", "INCH", "M", ...), or millimetres, assumed, when it names
    /// none or one this does not know.
    pub fn from_name(name: Option<&str>) -> ModelUnit {
        ModelUnit::of(crate::surface::unit::LengthUnit::from_name(name))
    }

    /// The unit of a surface ([`crate::surface::Source::unit`]), millimetres assumed when it is unknown.
    pub fn of(unit: crate::surface::unit::LengthUnit) -> ModelUnit {
        match unit.millimetres() {
            Some(millimetres) => ModelUnit {
                millimetres,
                assumed: false,
            },
            None => ModelUnit {
                millimetres: 1.0,
                assumed: true,
            },
        }
    }
}

impl Catalogue {
    /// Reads a catalogue: a Fusion tool library when the file is JSON (it starts with `{`), else a CSV. `unit` is
    /// the model's unit, used to convert a Fusion library's lengths (a CSV is in model units already).
    pub fn read(path: &Path, unit: ModelUnit) -> Result<Catalogue, CatalogueError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| CatalogueError {
            place: file.clone(),
            message: format!("cannot read the tool catalogue: {e}"),
        })?;
        if text.trim_start().starts_with('{') {
            Self::from_fusion(&text, &file, unit)
        } else {
            Self::from_csv(&text, &file)
        }
    }

    /// Parses a CSV catalogue (see the module documentation); `file` names it in errors.
    pub fn from_csv(text: &str, file: &str) -> Result<Catalogue, CatalogueError> {
        let at = |line: u64, message: String| CatalogueError {
            place: format!("{file}:{line}"),
            message,
        };
        // Comment lines are blanked rather than left to the csv crate, whose line count would leave them out.
        let uncommented: String = text
            .split_inclusive('\n')
            .map(|l| if l.trim_start().starts_with('#') { "\n" } else { l })
            .collect();
        let text = uncommented.as_str();
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .flexible(true)
            .from_reader(text.as_bytes());
        let header = reader
            .headers()
            .map_err(|e| {
                at(
                    e.position().map_or(1, |p| line_of(text, p)),
                    format!("cannot read the header: {e}"),
                )
            })?
            .clone();
        // The header is the first line that is neither blank nor a comment.
        let header_line = text
            .lines()
            .position(|l| !(l.trim().is_empty() || l.trim_start().starts_with('#')))
            .map_or(1, |i| i as u64 + 1);
        let column = |name: &str| header.iter().position(|h| h.eq_ignore_ascii_case(name));
        let required = ["name", "r1", "r2", "length"];
        let missing: Vec<&str> = required.iter().copied().filter(|c| column(c).is_none()).collect();
        if !missing.is_empty() {
            return Err(at(
                header_line,
                format!(
                    "the header must name the columns name, r1, r2 and length (and optionally shank_diameter, \
                     shank_length, holder_diameter, holder_length); it lacks {}",
                    missing.join(", ")
                ),
            ));
        }
        let known = [
            "name",
            "r1",
            "r2",
            "length",
            "shank_diameter",
            "shank_length",
            "holder_diameter",
            "holder_length",
        ];
        if let Some(h) = header.iter().find(|h| !known.iter().any(|k| h.eq_ignore_ascii_case(k))) {
            return Err(at(
                header_line,
                format!("unknown column '{h}' (known: {})", known.join(", ")),
            ));
        }
        let mut catalogue = Catalogue::default();
        for record in reader.records() {
            let record = record.map_err(|e| at(e.position().map_or(0, |p| line_of(text, p)), format!("{e}")))?;
            let line = record.position().map_or(0, |p| line_of(text, p));
            if record.iter().all(|f| f.is_empty()) {
                continue;
            }
            if record.len() != header.len() {
                return Err(at(
                    line,
                    format!("{} fields, but the header has {}", record.len(), header.len()),
                ));
            }
            let field = |name: &str| column(name).map(|i| &record[i]);
            let number = |name: &str| -> Result<Option<f64>, CatalogueError> {
                match field(name) {
                    None | Some("") => Ok(None),
                    Some(s) => s
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                        .map(Some)
                        .ok_or_else(|| at(line, format!("{name}: '{s}' is not a number"))),
                }
            };
            let need = |name: &str| number(name)?.ok_or_else(|| at(line, format!("{name} is empty")));
            let name = field("name").unwrap_or("").to_string();
            let (r1, r2, length) = (need("r1")?, need("r2")?, need("length")?);
            let cone = Cone::from_radii(r1, r2, length).map_err(|e| at(line, format!("tool '{name}': {e}")))?;
            let cylinder = |d: &str, h: &str| -> Result<Option<Cylinder>, CatalogueError> {
                match (number(d)?, number(h)?) {
                    (None, None) => Ok(None),
                    (Some(dv), Some(hv)) => Cylinder::new(dv, hv)
                        .map(Some)
                        .map_err(|e| at(line, format!("tool '{name}': {d}, {h}: {e}"))),
                    _ => Err(at(line, format!("tool '{name}': give both {d} and {h}, or neither"))),
                }
            };
            let tool = Tool {
                cone,
                shank: cylinder("shank_diameter", "shank_length")?,
                holder: cylinder("holder_diameter", "holder_length")?,
            };
            catalogue.push(name, tool, format!("{file}:{line}"))?;
        }
        if catalogue.tools.is_empty() {
            return Err(CatalogueError {
                place: file.to_string(),
                message: "the catalogue holds no tool".to_string(),
            });
        }
        Ok(catalogue)
    }

    /// Parses a Fusion tool library (see the module documentation); `file` names it in errors, `unit` is the
    /// model's.
    pub fn from_fusion(text: &str, file: &str, unit: ModelUnit) -> Result<Catalogue, CatalogueError> {
        let value: serde_json::Value = serde_json::from_str(text).map_err(|e| CatalogueError {
            place: format!("{file}:{}", e.line()),
            message: format!("not a Fusion tool library (JSON): {e}"),
        })?;
        let data = value
            .get("data")
            .and_then(|d| d.as_array())
            .ok_or_else(|| CatalogueError {
                place: file.to_string(),
                message: "not a Fusion tool library: no \"data\" array of tools".to_string(),
            })?;
        let mut catalogue = Catalogue::default();
        let mut skipped = std::collections::BTreeMap::<String, usize>::new();
        for (k, entry) in data.iter().enumerate() {
            let place = format!("{file}: tool {}", k + 1);
            let at = |message: String| CatalogueError {
                place: place.clone(),
                message,
            };
            let kind = entry.get("type").and_then(|t| t.as_str()).unwrap_or("");
            if kind != "tapered mill" {
                *skipped
                    .entry(if kind.is_empty() {
                        "untyped".to_string()
                    } else {
                        kind.to_string()
                    })
                    .or_default() += 1;
                continue;
            }
            let mm = match entry.get("unit").and_then(|u| u.as_str()) {
                Some(u) if u.starts_with("millimeter") || u.starts_with("millimetre") => 1.0,
                Some(u) if u.starts_with("inch") => 25.4,
                Some(u) => return Err(at(format!("unknown unit '{u}' (millimeters or inches)"))),
                None => return Err(at("no \"unit\"".to_string())),
            };
            let scale = mm / unit.millimetres;
            let geometry = entry.get("geometry").ok_or_else(|| at("no \"geometry\"".to_string()))?;
            let number = |key: &str| geometry.get(key).and_then(|v| v.as_f64()).filter(|x| x.is_finite());
            let need = |key: &str| number(key).ok_or_else(|| at(format!("no number \"{key}\" in its geometry")));
            let (dc, ta, lcf) = (need("DC")?, need("TA")?, need("LCF")?);
            if !(ta > 0.0 && ta < 45.0) {
                return Err(at(format!(
                    "taper angle TA = {ta} degrees: a tapered mill's lies between 0 and 45"
                )));
            }
            let r1 = 0.5 * dc * scale;
            let length = lcf * scale;
            let r2 = r1 + length * ta.to_radians().tan();
            let name = ["description", "product-id", "guid"]
                .iter()
                .find_map(|key| entry.get(key).and_then(|v| v.as_str()).filter(|s| !s.trim().is_empty()))
                .map_or_else(|| format!("tool {}", k + 1), |s| s.trim().to_string());
            let cone = Cone::from_radii(r1, r2, length).map_err(|e| at(format!("'{name}': {e}")))?;
            let shank = match (number("SFDM"), number("LB").or(number("OAL"))) {
                (Some(d), Some(total)) if total > lcf && d > 0.0 => {
                    Some(Cylinder::new(d * scale, (total - lcf) * scale).map_err(|e| at(format!("'{name}': {e}")))?)
                }
                _ => None,
            };
            if let Some(re) = number("RE").filter(|&re| re > 0.0) {
                catalogue.warnings.push(format!(
                    "{place} ('{name}'): a tapered ball-nose mill (RE {re}); read as the cone of its flank, which its \
                     ball tip leaves over the last {:.3} of the flutes",
                    re * (1.0 - ta.to_radians().sin()) * scale
                ));
            }
            let name = catalogue.unique(name);
            catalogue.push(
                name,
                Tool {
                    cone,
                    shank,
                    holder: None,
                },
                place.clone(),
            )?;
        }
        if !skipped.is_empty() {
            let list: Vec<String> = skipped.iter().map(|(k, n)| format!("{n} {k}")).collect();
            catalogue.warnings.push(format!(
                "{file}: skipped the tools that are not tapered mills ({})",
                list.join(", ")
            ));
        }
        if unit.assumed && !catalogue.tools.is_empty() {
            catalogue.warnings.push(format!(
                "{file}: the model does not say its unit; the library's lengths were converted to millimetres"
            ));
        }
        if catalogue.tools.is_empty() {
            return Err(CatalogueError {
                place: file.to_string(),
                message: "the tool library holds no tapered mill".to_string(),
            });
        }
        Ok(catalogue)
    }

    /// `name`, or `name (2)`, `name (3)`, ... when the catalogue has it already (Fusion libraries repeat
    /// descriptions).
    fn unique(&self, name: String) -> String {
        if !self.tools.iter().any(|t| t.name == name) {
            return name;
        }
        (2..)
            .map(|k| format!("{name} ({k})"))
            .find(|n| !self.tools.iter().any(|t| &t.name == n))
            .expect("some suffix is free")
    }

    /// Adds a tool, refusing a name that cannot name a directory or repeats one.
    fn push(&mut self, name: String, tool: Tool, source: String) -> Result<(), CatalogueError> {
        let bad = |message: String| CatalogueError {
            place: source.clone(),
            message,
        };
        if name.is_empty() {
            return Err(bad("the tool has no name".to_string()));
        }
        if name == "." || name == ".." || name.chars().any(|c| matches!(c, '/' | '\\' | '\0') || c.is_control()) {
            return Err(bad(format!(
                "tool name '{name}': it names the tool's output directory, so it may not be . or .. or hold / \\ or \
                 control characters"
            )));
        }
        if RESERVED.iter().any(|r| r.eq_ignore_ascii_case(&name)) {
            return Err(bad(format!(
                "tool name '{name}': the sweep writes a file of that name beside the tools' directories"
            )));
        }
        if let Some(first) = self.tools.iter().find(|t| t.name == name) {
            return Err(bad(format!("tool name '{name}' repeats the tool of {}", first.source)));
        }
        self.tools.push(CatalogueTool { name, tool, source });
        Ok(())
    }
}
