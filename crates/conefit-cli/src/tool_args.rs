//! The tool as the user gives it: the paper's (L, c, w) or a machinist's radii, in model units or normalised.

use crate::Failure;
use conefit::collision::CheckOptions;
use conefit::limits::Quantity;
use conefit::surface::unit::LengthUnit;
use conefit::surface::Normalization;
use conefit::synth::TrueMotion;
use conefit::{Cone, Cylinder, FitError, Surface, SurfaceOptions, Tool, Units};
use std::path::PathBuf;

/// The surface to work on and which side the tool stands on.
#[derive(clap::Args, Clone, Debug)]
pub struct SurfaceArgs {
    /// The surface: a mesh (STL, OBJ, PLY) or a CAD model (IGES, STEP)
    pub surface: PathBuf,
    /// Put the tool on the other side of the surface (reverse the normals)
    #[arg(long)]
    pub flip: bool,
    /// For a CAD model: the faces to use, by index as `conefit info` lists them (e.g. 0,3,5-7); default: every
    /// B-spline face
    #[arg(long, value_parser = parse_faces)]
    pub faces: Option<FaceList>,
    /// For a CAD model: the chord error of its tessellation, relative to the longest side of the faces'
    /// control-point bounding box (footpoints are refined onto the exact B-splines whatever the chord)
    #[arg(long, default_value_t = conefit::surface::exact::CHORD, value_parser = parse_chord)]
    pub chord: f64,
    /// The model's length unit for a file that names none (a mesh): mm, cm, m, inch or ft. Written into
    /// report.json, the APT (UNITS/MM, UNITS/INCHES), the CSV headers and the HTML report, and scene.glb is
    /// scaled to metres; without it the unit is unknown and the outputs say so. A CAD file's own unit wins
    #[arg(long, value_parser = LengthUnit::parse)]
    pub units: Option<LengthUnit>,
}

/// Face indices, sorted, without repeats.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceList(pub Vec<usize>);

fn parse_chord(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(c) => conefit::limits::check_chord(c).map(|()| c).map_err(|e| e.to_string()),
        Err(e) => Err(format!("'{s}' is not a number: {e}")),
    }
}

/// The argument that gave a quantity of the tool (for the messages of the range checks).
fn flag(what: Quantity, radii: bool) -> &'static str {
    match what {
        Quantity::Length => "--length",
        Quantity::Width | Quantity::Radius1 | Quantity::Radius2 if radii => "--radii",
        Quantity::Width => "--width",
        Quantity::Radius1 | Quantity::Radius2 => "--slope and --width",
        Quantity::ShankDiameter | Quantity::ShankLength => "--shank",
        Quantity::HolderDiameter | Quantity::HolderLength => "--holder",
        Quantity::Tolerance => "--tolerance",
        Quantity::Chord => "--chord",
    }
}

/// The part's size in the units the user gives lengths in: 1 with --normalized, else the model's longest
/// bounding-box side.
fn user_size(normalized: bool, nz: &Normalization) -> f64 {
    if normalized {
        1.0
    } else {
        nz.scale
    }
}

/// Refuses (exit code 2) a tool, given in the user's units, whose lengths are absurd for the part
/// ([`conefit::limits::check_tool`]).
fn check_ranges(tool: &Tool, radii: bool, normalized: bool, nz: &Normalization) -> Result<(), Failure> {
    conefit::limits::check_tool(tool, user_size(normalized, nz))
        .map_err(|e| Failure::usage(format!("{}: {e}", flag(e.what, radii))))
}

/// Parses a face list like "0,3,5-7" (sorted, without repeats).
pub fn parse_faces(s: &str) -> Result<FaceList, String> {
    let mut out = Vec::new();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let num = |x: &str| {
            x.trim()
                .parse::<usize>()
                .map_err(|e| format!("'{}' is not a face index: {e}", x.trim()))
        };
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (num(a)?, num(b)?);
                if b < a || b - a > 1_000_000 {
                    return Err(format!("'{part}' is not a range of face indices (low-high)"));
                }
                out.extend(a..=b);
            }
            None => out.push(num(part)?),
        }
    }
    if out.is_empty() {
        return Err("the face list is empty".to_string());
    }
    out.sort_unstable();
    out.dedup();
    Ok(FaceList(out))
}

impl SurfaceArgs {
    /// Reads and prepares the surface (exit code 1 when it cannot be read).
    pub fn open(&self) -> Result<Surface, Failure> {
        self.open_surface().map_err(Failure::io)
    }

    /// Reads and prepares the surface, with the library's error.
    pub fn open_surface(&self) -> Result<Surface, conefit::surface::SurfaceError> {
        Surface::open(
            &self.surface,
            &SurfaceOptions {
                flip: self.flip,
                faces: self.faces.as_ref().map(|f| f.0.clone()),
                chord: self.chord,
                unit: self.units,
                ..Default::default()
            },
        )
    }
}

/// The built-in motions of exact envelopes.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum MotionKind {
    /// Rotation about an axis skew to the tool axis (its envelope is a surface of revolution)
    Rotation,
    /// The same rotation with a translation along its axis
    Helical,
    /// Rotation vector and translation cubic in time: no line glides freely on the envelope
    General,
}

impl MotionKind {
    pub fn motion(self) -> TrueMotion {
        match self {
            MotionKind::Rotation => TrueMotion::default_rotation(),
            MotionKind::Helical => TrueMotion::default_helical(),
            MotionKind::General => TrueMotion::default_general(),
        }
    }
}

#[derive(clap::Args, Clone, Debug)]
pub struct ToolArgs {
    /// Tool axis length L
    #[arg(long, allow_negative_numbers = true)]
    pub length: f64,
    /// Slope c of the distance along the axis (sine of the half angle), in [0, 1); with --width
    #[arg(long, allow_negative_numbers = true, requires = "width", conflicts_with = "radii")]
    pub slope: Option<f64>,
    /// Width w: the distance from the axis midpoint to the surface; with --slope
    #[arg(long, allow_negative_numbers = true, requires = "slope")]
    pub width: Option<f64>,
    /// The radii r1,r2 at the thin and thick ends of the tool, instead of --slope and --width
    #[arg(long, value_parser = parse_pair::<f64>, allow_negative_numbers = true, required_unless_present = "slope")]
    pub radii: Option<(f64, f64)>,
    /// Lengths are relative to the surface scaled to a longest bounding-box side of 1 (the paper's Table 1
    /// units), not in the model's units
    #[arg(long)]
    pub normalized: bool,
}

/// Parses "a,b" into two values of any type that parses from text.
pub fn parse_pair<T: std::str::FromStr>(s: &str) -> Result<(T, T), String>
where
    T::Err: std::fmt::Display,
{
    let (a, b) = s
        .split_once(',')
        .ok_or_else(|| format!("expected two values separated by a comma, got '{s}'"))?;
    let one = |x: &str| x.trim().parse::<T>().map_err(|e| format!("'{}': {e}", x.trim()));
    Ok((one(a)?, one(b)?))
}

impl ToolArgs {
    /// The cone as given (in [`ToolArgs::units`]); refused (exit code 2) when impossible.
    pub fn cone(&self) -> Result<Cone, Failure> {
        match (self.slope, self.width, self.radii) {
            (Some(c), Some(w), None) => Cone::new(self.length, c, w),
            (None, None, Some((r1, r2))) => Cone::from_radii(r1, r2, self.length),
            _ => return Err(Failure::usage("give the tool as --slope and --width, or as --radii")),
        }
        .map_err(Failure::usage)
    }

    /// The units the tool and the tolerance are given in.
    pub fn units(&self) -> Units {
        if self.normalized {
            Units::Normalized
        } else {
            Units::Model
        }
    }

    /// The cone in model units and in the surface's internal units; refused (exit code 2) when impossible.
    pub fn cones(&self, nz: &Normalization) -> Result<(Cone, Cone), Failure> {
        let given = self.cone()?;
        check_ranges(&Tool::cone(given), self.radii.is_some(), self.normalized, nz)?;
        Ok(if self.normalized {
            (given.scaled(nz.scale), given)
        } else {
            (given, given.scaled(1.0 / nz.scale))
        })
    }

    /// A fit that could not start, as the command's failure: a tool or tolerance out of range names the
    /// argument that gave it (exit code 2), a check surface that cannot be read is an input error (exit code 1).
    pub fn failure(&self, e: FitError) -> Failure {
        match e {
            FitError::Range(r) => Failure::usage(format!("{}: {r}", flag(r.what, self.radii.is_some()))),
            FitError::Tolerance(_) => Failure::usage(format!("--tolerance: {e}")),
            FitError::Check(c) => Failure::io(c),
            FitError::Params(p) => Failure::usage(p),
            FitError::Clearance(_) => Failure::usage(format!("--clearance: {e}")),
        }
    }
}

/// The rest of the tool and what it must not cut: a shank and holder above the flutes, further check surfaces.
#[derive(clap::Args, Clone, Debug)]
pub struct CheckArgs {
    /// The tool's shank: a cylinder of diameter D and length H on the thick end of the cone, along its axis
    /// (model units, or normalised with --normalized); without it only the flutes' cone is checked
    #[arg(long, value_name = "D,H", value_parser = parse_pair::<f64>, allow_negative_numbers = true)]
    pub shank: Option<(f64, f64)>,
    /// The holder: a cylinder of diameter D and length H above the shank (on the cone when there is no shank)
    #[arg(long, value_name = "D,H", value_parser = parse_pair::<f64>, allow_negative_numbers = true)]
    pub holder: Option<(f64, f64)>,
    /// A further check surface in the input's coordinates, a mesh or a CAD file (a fixture, the stock, the rest
    /// of an assembly) that the tool must not cut; repeatable. Every face of a CAD input and a mesh input itself
    /// are always checked
    #[arg(long = "check", value_name = "FILE")]
    pub check: Vec<PathBuf>,
    /// Do not check the tool against the part: it is then judged on the fitted surface alone (as in the
    /// paper) and may cut the rest of the part; the output says so
    #[arg(long, conflicts_with = "check")]
    pub no_check: bool,
    /// How far along the tool axis program.apt approaches each patch from and retracts to (model units, or
    /// normalised with --normalized); default: the tool's axis length L
    #[arg(long, value_name = "D", allow_negative_numbers = true)]
    pub clearance: Option<f64>,
}

impl CheckArgs {
    /// The whole tool as given: `cone` with the shank and holder; refused (exit code 2) when a cylinder is
    /// impossible.
    pub fn tool(&self, cone: Cone) -> Result<Tool, Failure> {
        let given = |v: Option<(f64, f64)>, what: &str| -> Result<Option<Cylinder>, Failure> {
            v.map(|(d, h)| Cylinder::new(d, h).map_err(|e| Failure::usage(format!("--{what}: {e}"))))
                .transpose()
        };
        Ok(Tool {
            cone,
            shank: given(self.shank, "shank")?,
            holder: given(self.holder, "holder")?,
        })
    }

    /// What the tool is checked against: the part and every --check file, or nothing with --no-check.
    pub fn options(&self) -> CheckOptions {
        CheckOptions {
            enabled: !self.no_check,
            files: self.check.clone(),
        }
    }
}

/// The G-code post of program.nc: the machine and the feed.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct PostArgs {
    /// The machine program.nc is posted for: a preset (ac-table, bc-table, ac-head, bc-head-table) or a TOML
    /// machine file (README: "G-code"); default ac-table
    #[arg(long, value_name = "PRESET|FILE")]
    pub machine: Option<String>,
    /// The limits of the machine's tilting (inner) rotary axis in degrees, e.g. -120,120 (overrides the
    /// machine's)
    #[arg(long, value_name = "LO,HI", value_parser = parse_pair::<f64>, allow_negative_numbers = true)]
    pub a_limits: Option<(f64, f64)>,
    /// The cutting feed of program.nc, model units a minute (of the fastest point of the tool axis); default
    /// 1000 mm a minute in the model's unit
    #[arg(long, allow_negative_numbers = true)]
    pub feed: Option<f64>,
}

impl PostArgs {
    /// The output options for a model in `unit`: the machine (a preset or a file, its tilting limits
    /// overridden) and feed; refused (exit code 2) before any work when they cannot be.
    pub fn options(&self, unit: LengthUnit) -> Result<conefit::export::OutputOptions, Failure> {
        use conefit::export::post::machine::Machine;
        let mut o = conefit::export::OutputOptions::for_unit(unit);
        if let Some(m) = &self.machine {
            o.post.machine = match Machine::preset(m) {
                Some(p) => p,
                None => {
                    let text = std::fs::read_to_string(m).map_err(|e| {
                        Failure::usage(format!(
                            "--machine: '{m}' is neither a preset ({}) nor a readable machine file: {e}",
                            Machine::PRESETS.join(", ")
                        ))
                    })?;
                    Machine::from_toml(&text, m).map_err(Failure::usage)?
                }
            };
        }
        if let Some((lo, hi)) = self.a_limits {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(Failure::usage(format!(
                    "--a-limits: {lo},{hi} is not a range of degrees"
                )));
            }
            o.post.machine.rotary[1].limits = Some((lo, hi));
        }
        if let Some(f) = self.feed {
            if !(f > 0.0 && f.is_finite()) {
                return Err(Failure::usage(format!(
                    "--feed: the feed must be a positive number (got {f})"
                )));
            }
            o.post.feed = f;
        }
        Ok(o)
    }
}

/// How much the command prints.
#[derive(clap::Args, Clone, Copy, Debug)]
pub struct OutputArgs {
    /// Print only errors (no table, no progress)
    #[arg(long, short, conflicts_with = "json")]
    pub quiet: bool,
    /// Print the report (report.json) to stdout instead of the table
    #[arg(long)]
    pub json: bool,
}
