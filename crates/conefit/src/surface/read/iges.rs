//! Reading IGES 5.3 files (the ASCII form of fixed 80-column records) into a [`CadModel`]: the model's
//! B-spline surfaces as faces, with their trimming loops sampled into closed polylines of the parameter domain.
//!
//! # Faces
//! In directory order:
//! - every independent trimmed surface (type 144): its surface (type 128) with the outer boundary and the holes
//!   (type 142, curves on a parametric surface) as [`UvLoop`]s;
//! - every independent rational B-spline surface (type 128) that no 144, 143 or 510 uses: untrimmed;
//! - every bounded surface (type 143, when independent) and every B-rep face (type 510): the B-spline surface,
//!   untrimmed (their boundaries, types 141 and 508, are not read; a warning says so);
//! - every other independent surface entity (108, 114, 118, 120, 122, 140, 190-198): listed with its kind and
//!   no geometry, as are 144s, 143s and 510s whose surface is not a type 128.
//!
//! "Independent" is the subordinate switch of the directory entry's status (columns 3-4 of field 9): 00 or 02
//! (logically dependent entities still stand on their own); physically dependent entities (01, 03) are parts of
//! others. Other independent entities (curves, points, annotation, ...) are ignored and counted in one warning.
//!
//! # Geometry
//! - Type 128: K1 + 1 control points along u (the first, fastest-varying index) and K2 + 1 along v, so
//!   `count_u = K1 + 1`, `degree_u = M1`, `knots_u` = the S sequence; weights `None` when PROP3 = 1
//!   (polynomial) or when all weights are equal (the surface is then polynomial). The transformation matrices
//!   (type 124, chained) of the surface and of the 144, 143 or 510 holding it are applied to the control points.
//! - The parameter range U0, U1, V0, V1 of a 128: where it lies strictly inside the knot domain, the rectangle
//!   [U0, U1] x [V0, V1] becomes the outer loop of an untrimmed face (and of a 144 whose outer boundary is the
//!   domain's, N1 = 0); the knots are not cut. A range outside the knot domain or empty is ignored with a
//!   warning. A 144 with holes but N1 = 0 gets that domain rectangle as its outer loop, so that outer and inner
//!   loops always come together.
//! - Boundary curves in parameter space (the 142's BPTR) may be composite curves (102) of lines (110), circular
//!   arcs (100), rational B-spline curves (126, their z ignored), copious data (106, forms 11-13 and 63) and
//!   points (116), with their own transformation matrices. They are sampled so that the chord error is at most
//!   [`LOOP_TOLERANCE`] times the larger side of the surface's parameter domain, clamped to the domain, and
//!   closed (the first point is not repeated at the end).
//! - Where a trim cannot be handled (a 142 with only a model-space curve, BPTR = 0; an unsupported curve type; a
//!   degenerate loop): a warning naming the entity, and the face's untrimmed surface.
//! - `reversed` is always false: IGES 144 has no orientation flag (the 514 shell's face orientations are not
//!   read).
//!
//! # Global section
//! The delimiters (fields 1 and 2, defaults ',' and ';'), the units flag (field 14, default 1 = inches) and the
//! units name (field 15) give [`CadModel::unit`]: the name the file gives when it agrees with the flag, otherwise
//! the flag's standard name (with a warning). The model space scale (field 13) is NOT applied: coordinates are
//! returned as the file gives them, with a warning when the scale is not 1.
//!
//! # Errors and limits
//! A malformed file (a truncated file, a record of the wrong length, a bad section letter, a pointer to a missing
//! entry, a count larger than the data, a number that is not one or not finite, knots that decrease or repeat more
//! than degree + 1 times, a non-positive weight, too few parameters) is a [`ReadError`] with the 1-based line of
//! the problem. A line of 73 to 79 columns (a sequence field written narrower than 7 columns) is accepted when the
//! sequence number it holds is the expected one, shorter lines never; white space beyond column 80 is ignored.
//! Files without line breaks (80-column records back to back) and with CR line ends are read too. Only the
//! entities that the faces use are parsed, and every count is checked against the parameters present before
//! anything is allocated for it. Degrees above [`MAX_DEGREE`] and files whose trims would need more than ten
//! million points fall back with warnings. No input makes the reader panic.

use super::{Location, ReadError};
use crate::geom::{DMat3, DVec3};
use crate::surface::cad::{CadFace, CadModel};
use crate::surface::nurbs::{NurbsSurface, TrimmedSurface, UvLoop};
use glam::DAffine3;
use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::Path;
use std::rc::Rc;

/// The highest degree of a surface or curve that is read (higher ones fall back with a warning).
pub const MAX_DEGREE: usize = 30;
/// The chord error of the sampled trimming loops, relative to the larger side of the parameter domain.
pub const LOOP_TOLERANCE: f64 = 1e-4;
/// How deep composite curves may nest and transformation matrices may chain.
const MAX_NESTING: usize = 16;
/// How often a piece of a B-spline curve may be halved to meet the tolerance.
const MAX_REFINE: u32 = 12;
/// The most trimming-loop points and surface control points one file may produce (beyond: warnings).
const POINT_BUDGET: usize = 10_000_000;
const CTRL_BUDGET: usize = 20_000_000;
/// The most curve pieces (composite curves included) that the trimming loops of one file may visit.
const CURVE_BUDGET: usize = 1_000_000;

/// Reads an IGES file's bytes; `path` names the source in errors.
pub fn read_iges(bytes: &[u8], path: &Path) -> Result<CadModel, ReadError> {
    read(bytes).map_err(|f| ReadError {
        path: path.to_path_buf(),
        location: f.line.map(Location::Line),
        message: f.message,
    })
}

/// An error before the path is attached.
#[derive(Debug)]
struct Fail {
    line: Option<usize>,
    message: String,
}

type Res<T> = Result<T, Fail>;
/// A result that is either usable or the reason it is not supported (a warning, not an error).
type Maybe<T> = Result<T, String>;

fn fail<T>(line: usize, message: impl Into<String>) -> Res<T> {
    Err(Fail {
        line: Some(line),
        message: message.into(),
    })
}

fn read(bytes: &[u8]) -> Res<CadModel> {
    let mut warnings = Vec::new();
    let records = split_records(bytes, &mut warnings)?;
    let global = read_global(&records.global, &mut warnings)?;
    let entries = read_directory(&records.directory)?;
    let mut reader = Reader {
        pd: global.pd,
        rd: global.rd,
        entries,
        parameter: records.parameter,
        params: HashMap::new(),
        warnings,
        points_left: POINT_BUDGET,
        ctrl_left: CTRL_BUDGET,
        curves_left: CURVE_BUDGET,
    };
    let faces = reader.faces()?;
    Ok(CadModel {
        faces,
        unit: global.unit,
        warnings: reader.warnings,
    })
}

// ---------------------------------------------------------------------------------------------------------------
// Records and sections

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Section {
    Start,
    Global,
    Directory,
    Parameter,
    Terminate,
}

impl Section {
    fn name(self) -> &'static str {
        match self {
            Section::Start => "start (S)",
            Section::Global => "global (G)",
            Section::Directory => "directory entry (D)",
            Section::Parameter => "parameter data (P)",
            Section::Terminate => "terminate (T)",
        }
    }
}

/// One 80-column record: its 1-based line in the file and its columns 1-72.
#[derive(Clone, Copy, Debug)]
struct Record<'a> {
    line: usize,
    text: &'a [u8],
}

struct Records<'a> {
    global: Vec<Record<'a>>,
    directory: Vec<Record<'a>>,
    parameter: Vec<Record<'a>>,
}

/// The physical lines: split at LF (a CR before it dropped), else at CR, else (no line breaks at all) into
/// 80-byte records when the length is a multiple of 80.
fn physical_lines(bytes: &[u8]) -> Vec<&[u8]> {
    let split_at = |sep: u8| {
        let mut v: Vec<&[u8]> = bytes
            .split(|&b| b == sep)
            .map(|l| l.strip_suffix(b"\r").unwrap_or(l))
            .collect();
        if bytes.last() == Some(&sep) {
            v.pop();
        }
        v
    };
    if bytes.contains(&b'\n') {
        split_at(b'\n')
    } else if bytes.contains(&b'\r') {
        split_at(b'\r')
    } else if !bytes.is_empty() && bytes.len() % 80 == 0 {
        bytes.chunks(80).collect()
    } else {
        vec![bytes]
    }
}

fn split_records<'a>(bytes: &'a [u8], warnings: &mut Vec<String>) -> Res<Records<'a>> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let lines = physical_lines(bytes);
    let Some(last) = lines.iter().rposition(|l| !l.iter().all(u8::is_ascii_whitespace)) else {
        return Err(Fail {
            line: None,
            message: if bytes.is_empty() {
                "the file is empty".into()
            } else {
                "the file contains only white space".into()
            },
        });
    };
    let mut sections: [Vec<Record<'a>>; 5] = Default::default();
    let mut current = Section::Start;
    let mut warned = [false; 5];
    for (i, raw) in lines[..=last].iter().enumerate() {
        let line = i + 1;
        let mut l: &[u8] = raw;
        if l.len() > 80 {
            if l[80..].iter().all(u8::is_ascii_whitespace) {
                l = &l[..80];
            } else {
                return fail(
                    line,
                    format!("the record is {} columns long; IGES records have 80", l.len()),
                );
            }
        }
        if l.len() < 73 {
            let what = if l.iter().all(u8::is_ascii_whitespace) {
                " (a blank line)"
            } else {
                ""
            };
            return fail(
                line,
                format!(
                    "the record is {} columns long{what}; IGES records have 80, with the section letter in \
                     column 73 and the sequence number in columns 74-80",
                    l.len()
                ),
            );
        }
        let section =
            match l[72] {
                b'S' => Section::Start,
                b'G' => Section::Global,
                b'D' => Section::Directory,
                b'P' => Section::Parameter,
                b'T' => Section::Terminate,
                b'F' if i == 0 => {
                    return fail(
                        line,
                        "binary IGES (F in column 73) is not supported; save as ASCII IGES",
                    )
                }
                b'C' if i == 0 => return fail(
                    line,
                    "compressed ASCII IGES (C in column 73) is not supported; save as ASCII IGES (80-column records)",
                ),
                c => {
                    return fail(
                        line,
                        format!("column 73 holds {}, not a section letter (S, G, D, P or T)", show(&[c])),
                    )
                }
            };
        if !sections[Section::Terminate as usize].is_empty() {
            return fail(
                line,
                "a line after the terminate (T) section, which has one line and ends the file",
            );
        }
        if section < current {
            return fail(
                line,
                format!(
                    "a line of the {} section after the {} section: the sections must come in the order S, G, D, P, T",
                    section.name(),
                    current.name()
                ),
            );
        }
        current = section;
        let seq_field = trim(&l[73..]);
        let list = &mut sections[section as usize];
        // A short record is accepted only when what is left of its sequence number is the expected one.
        if l.len() < 80 && parse_digits(seq_field) != Some(list.len() as u64 + 1) {
            return fail(
                line,
                format!(
                    "the record is {} columns long (IGES records have 80) and its sequence number {} is not {}: \
                     a truncated or damaged line",
                    l.len(),
                    show(seq_field),
                    list.len() + 1
                ),
            );
        }
        if !seq_field.is_empty() {
            let Some(seq) = parse_digits(seq_field) else {
                return fail(
                    line,
                    format!(
                        "the sequence number {} in columns 74-80 is not a number",
                        show(seq_field)
                    ),
                );
            };
            if seq != list.len() as u64 + 1 && !warned[section as usize] {
                warned[section as usize] = true;
                warnings.push(format!(
                    "line {line}: the sequence numbers of the {} section are not consecutive from 1 (found {seq}, \
                     expected {}); the records are taken in file order",
                    section.name(),
                    list.len() + 1
                ));
            }
        }
        list.push(Record { line, text: &l[..72] });
    }
    let [_start, global, directory, parameter, terminate] = sections;
    let last_line = last + 1;
    let Some(t) = terminate.first() else {
        return fail(
            last_line,
            format!(
                "the file ends in the {} section without the terminate (T) section: it is truncated",
                current.name()
            ),
        );
    };
    if global.is_empty() {
        return fail(t.line, "the file has no global (G) section");
    }
    if directory.len() % 2 != 0 {
        let line = directory.last().map_or(t.line, |r| r.line);
        return fail(
            line,
            format!(
                "the directory entry (D) section has an odd number of lines ({}): every entry has two",
                directory.len()
            ),
        );
    }
    check_terminate(
        t,
        [_start.len(), global.len(), directory.len(), parameter.len()],
        warnings,
    );
    Ok(Records {
        global,
        directory,
        parameter,
    })
}

/// The terminate record counts the lines of each section; a mismatch is only a warning.
fn check_terminate(t: &Record, counts: [usize; 4], warnings: &mut Vec<String>) {
    for (k, (letter, count)) in [b'S', b'G', b'D', b'P'].into_iter().zip(counts).enumerate() {
        let field = &t.text[8 * k..8 * k + 8];
        let stated = parse_digits(trim(&field[1..]));
        if field[0] != letter || stated != Some(count as u64) {
            warnings.push(format!(
                "line {}: the terminate record's count for the {} section is {}, but it has {count} lines",
                t.line,
                letter as char,
                show(field)
            ));
        }
    }
}

// ---------------------------------------------------------------------------------------------------------------
// Free-format text: the global section and the parameter data

/// The data columns of several records, joined, with the line each part came from.
#[derive(Debug, Default)]
struct Text {
    buf: Vec<u8>,
    /// (offset into buf, 1-based file line), by offset.
    starts: Vec<(usize, usize)>,
}

impl Text {
    fn push(&mut self, data: &[u8], line: usize) {
        self.starts.push((self.buf.len(), line));
        self.buf.extend_from_slice(data);
    }

    fn line_at(&self, offset: usize) -> usize {
        let i = self.starts.partition_point(|&(o, _)| o <= offset);
        self.starts.get(i.saturating_sub(1)).map_or(0, |s| s.1)
    }

    fn last_line(&self) -> usize {
        self.starts.last().map_or(0, |s| s.1)
    }
}

/// A parameter: a byte range of the text (for a string, its characters only).
#[derive(Clone, Copy, Debug)]
struct Field {
    start: usize,
    end: usize,
    string: bool,
}

/// Splits free-format text from `from` into fields separated by `pd` and ended by `rd`; returns the fields and the
/// offset of the record delimiter. Strings are Hollerith constants (nH followed by n characters, which may hold
/// the delimiters); blanks around other fields are dropped.
fn tokenize(text: &Text, from: usize, pd: u8, rd: u8, what: &str) -> Res<(Vec<Field>, usize)> {
    let b = &text.buf;
    let mut fields = Vec::new();
    let mut pos = from;
    let unterminated = |count: usize| {
        fail(
            text.last_line(),
            format!(
                "{what} ends without the record delimiter {} (after {} parameters): truncated or a wrong line count",
                show(&[rd]),
                count
            ),
        )
    };
    loop {
        let field_start = pos;
        while b.get(pos) == Some(&b' ') {
            pos += 1;
        }
        let digits = b[pos.min(b.len())..].iter().take_while(|c| c.is_ascii_digit()).count();
        if digits > 0 && b.get(pos + digits) == Some(&b'H') {
            let n = parse_digits(&b[pos..pos + digits]).unwrap_or(u64::MAX);
            let start = pos + digits + 1;
            let end = usize::try_from(n).ok().and_then(|n| start.checked_add(n));
            let Some(end) = end.filter(|&e| e <= b.len()) else {
                return fail(
                    text.line_at(pos),
                    format!(
                        "{what}: the string constant {}H... announces {n} characters, but only {} follow",
                        n,
                        b.len() - start
                    ),
                );
            };
            fields.push(Field {
                start,
                end,
                string: true,
            });
            pos = end;
            while b.get(pos) == Some(&b' ') {
                pos += 1;
            }
            match b.get(pos) {
                None => return unterminated(fields.len()),
                Some(&c) if c == rd => return Ok((fields, pos)),
                Some(&c) if c == pd => pos += 1,
                Some(&c) => {
                    return fail(
                        text.line_at(pos),
                        format!(
                            "{what}: after the string constant {}, expected {} or {}, found {}",
                            show(&b[start..end]),
                            show(&[pd]),
                            show(&[rd]),
                            show(&[c])
                        ),
                    )
                }
            }
        } else {
            let Some(len) = b[field_start.min(b.len())..].iter().position(|&c| c == pd || c == rd) else {
                return unterminated(fields.len());
            };
            let end = field_start + len;
            let (s, e) = trim_range(b, field_start, end);
            fields.push(Field {
                start: s,
                end: e,
                string: false,
            });
            if b[end] == rd {
                return Ok((fields, end));
            }
            pos = end + 1;
        }
    }
}

struct Global {
    pd: u8,
    rd: u8,
    unit: Option<String>,
}

/// Reads the delimiters (fields 1 and 2), the model space scale (13), the units flag (14) and name (15).
fn read_global(records: &[Record], warnings: &mut Vec<String>) -> Res<Global> {
    let mut text = Text::default();
    for r in records {
        text.push(r.text, r.line);
    }
    let b = &text.buf;
    let skip = |mut p: usize| {
        while b.get(p) == Some(&b' ') {
            p += 1;
        }
        p
    };
    let what = "the global section";
    let bad_start = |p: usize, which: &str| {
        fail(
            text.line_at(p),
            format!(
                "{what} must begin with the {which}: 1Hx for a character x, or nothing for the default; found {}",
                show(&b[p.min(b.len())..(p + 8).min(b.len())])
            ),
        )
    };
    // Field 1: the parameter delimiter, "1Hx" or empty (the default ',', which then ends the field).
    let mut p = skip(0);
    let pd = if b.get(p..p + 2) == Some(&b"1H"[..]) && p + 2 < b.len() {
        p += 3;
        b[p - 1]
    } else {
        b','
    };
    p = skip(p);
    if b.get(p) != Some(&pd) {
        return bad_start(p, "parameter delimiter followed by itself");
    }
    p = skip(p + 1);
    // Field 2: the record delimiter, "1Hy" or empty (the default ';').
    let rd = if b.get(p..p + 2) == Some(&b"1H"[..]) && p + 2 < b.len() {
        p += 3;
        b[p - 1]
    } else {
        b';'
    };
    for (c, name) in [(pd, "parameter"), (rd, "record")] {
        if c <= b' ' || c >= 0x7f || c.is_ascii_digit() || b"+-.DEHdeh".contains(&c) {
            return fail(
                text.line_at(p),
                format!(
                    "{what}: the {name} delimiter {} is not allowed (not a blank, digit, sign, point, D, E or H)",
                    show(&[c])
                ),
            );
        }
    }
    if pd == rd {
        return fail(
            text.line_at(p),
            format!("{what}: the parameter and record delimiters are both {}", show(&[pd])),
        );
    }
    p = skip(p);
    let fields = match b.get(p) {
        Some(&c) if c == pd => tokenize(&text, p + 1, pd, rd, what)?.0,
        Some(&c) if c == rd => Vec::new(),
        _ => return bad_start(p, "record delimiter after the parameter delimiter"),
    };
    // fields[k] is field k + 3.
    let field = |n: usize| fields.get(n - 3);
    let line_of = |n: usize| field(n).map_or(text.last_line(), |f| text.line_at(f.start));
    let string = |n: usize| -> Option<String> {
        let f = field(n)?;
        let s = String::from_utf8_lossy(&b[f.start..f.end]).trim().to_string();
        (!s.is_empty()).then_some(s)
    };
    let number = |n: usize, name: &str, int: bool| -> Res<Option<f64>> {
        let Some(f) = field(n) else { return Ok(None) };
        let tok = &b[f.start..f.end];
        let bad = |m: String| fail(line_of(n), format!("{what}: field {n} ({name}): {m}"));
        if f.string {
            return bad(format!("expected a number, found the string {}", show(tok)));
        }
        if int {
            parse_int(tok).map(|v| v.map(|v| v as f64)).or_else(bad)
        } else {
            parse_real(tok).or_else(bad)
        }
    };
    let scale = number(13, "model space scale", false)?.unwrap_or(1.0);
    if scale != 1.0 {
        warnings.push(format!(
            "the model space scale (global field 13) is {scale}; it is not applied: coordinates are returned as the \
             file gives them"
        ));
    }
    let flag = number(14, "units flag", true)?;
    let name = string(15);
    let unit = units(flag.map(|f| f as i64), name, warnings);
    Ok(Global { pd, rd, unit })
}

/// The unit from the units flag and name (global fields 14 and 15).
fn units(flag: Option<i64>, name: Option<String>, warnings: &mut Vec<String>) -> Option<String> {
    let standard: Option<(&str, &[&str])> = match flag.unwrap_or(1) {
        1 => Some(("INCH", &["IN", "INCH", "INCHES"])),
        2 => Some(("MM", &["MM"])),
        4 => Some(("FT", &["FT", "FOOT", "FEET"])),
        5 => Some(("MI", &["MI", "MILE", "MILES"])),
        6 => Some(("M", &["M", "METER", "METRE", "METERS", "METRES"])),
        7 => Some(("KM", &["KM"])),
        8 => Some(("MIL", &["MIL", "MILS"])),
        9 => Some(("UM", &["UM", "MICRON", "MICRONS"])),
        10 => Some(("CM", &["CM"])),
        11 => Some(("UIN", &["UIN"])),
        _ => None,
    };
    match (flag, standard, name) {
        (None, _, None) => {
            warnings.push("the global section gives no unit; IGES's default is inches".into());
            Some("INCH".into())
        }
        (None, _, Some(name)) => Some(name),
        (_, Some((std, names)), Some(name)) => {
            if names.iter().any(|n| n.eq_ignore_ascii_case(&name)) {
                Some(name)
            } else {
                warnings.push(format!(
                    "the units flag (global field 14) says {std} but the units name (field 15) is \"{name}\"; the \
                     flag is used"
                ));
                Some(std.into())
            }
        }
        (_, Some((std, _)), None) => Some(std.into()),
        (Some(3), None, Some(name)) => Some(name),
        (Some(f), None, Some(name)) => {
            warnings.push(format!(
                "the units flag (global field 14) is {f}, which IGES does not define; the units name \"{name}\" is used"
            ));
            Some(name)
        }
        (Some(f), None, None) => {
            warnings.push(format!(
                "the units flag (global field 14) is {f} and there is no units name: the unit is unknown"
            ));
            None
        }
    }
}

// ---------------------------------------------------------------------------------------------------------------
// Directory

#[derive(Clone, Copy, Debug)]
struct Entry {
    /// The sequence number of its first line (odd): the "D5" that pointers name.
    de: usize,
    /// The file line of its first record.
    line: usize,
    etype: i64,
    pdata: i64,
    transform: i64,
    blank: bool,
    subordinate: u8,
    plines: i64,
    form: i64,
}

impl Entry {
    fn independent(&self) -> bool {
        self.subordinate == 0 || self.subordinate == 2
    }

    /// "D5 (type 128, rational B-spline surface)", for messages.
    fn label(&self) -> String {
        format!("D{} (type {}, {})", self.de, self.etype, type_name(self.etype))
    }
}

fn read_directory(records: &[Record]) -> Res<Vec<Entry>> {
    let mut entries = Vec::with_capacity(records.len() / 2);
    for (k, pair) in records.chunks_exact(2).enumerate() {
        let (a, b) = (pair[0], pair[1]);
        let de = 2 * k + 1;
        // Field k of the entry: 1-9 on the first line, 11-19 on the second (10 and 20 are the sequence numbers).
        let int = |r: &Record, k: usize, name: &str| -> Res<i64> {
            let c = if k < 10 { 8 * (k - 1) } else { 8 * (k - 11) };
            let s = &r.text[c..c + 8];
            match parse_int(s) {
                Ok(v) => Ok(v.unwrap_or(0)),
                Err(_) => fail(
                    r.line,
                    format!(
                        "directory entry D{de}: the {name} (field {k}, columns {}-{}) is {}, not an integer",
                        c + 1,
                        c + 8,
                        show(s)
                    ),
                ),
            }
        };
        let etype = int(&a, 1, "entity type")?;
        let etype2 = int(&b, 11, "entity type")?;
        if etype != etype2 {
            return fail(
                b.line,
                format!(
                    "directory entry D{de}: the entity type is {etype} on its first line but {etype2} on its second"
                ),
            );
        }
        let status = &a.text[64..72];
        let mut pairs = [0u8; 4];
        for (i, v) in pairs.iter_mut().enumerate() {
            let s = trim(&status[2 * i..2 * i + 2]);
            *v = if s.is_empty() {
                0
            } else {
                match parse_digits(s) {
                    Some(n) => n as u8,
                    None => {
                        return fail(
                            a.line,
                            format!(
                            "directory entry D{de}: the status number (columns 65-72) {} is not four 2-digit numbers",
                            show(status)
                        ),
                        )
                    }
                }
            };
        }
        entries.push(Entry {
            de,
            line: a.line,
            etype,
            pdata: int(&a, 2, "parameter data pointer")?,
            transform: int(&a, 7, "transformation matrix pointer")?,
            blank: pairs[0] == 1,
            subordinate: pairs[1],
            plines: int(&b, 14, "parameter line count")?,
            form: int(&b, 15, "form number")?,
        });
    }
    Ok(entries)
}

// ---------------------------------------------------------------------------------------------------------------
// Parameter data of one entity

struct Params {
    who: String,
    text: Text,
    /// fields[0] is the entity type; fields[i] parameter i.
    fields: Vec<Field>,
    end_line: usize,
}

impl Params {
    /// The number of parameters after the entity type.
    fn count(&self) -> usize {
        self.fields.len().saturating_sub(1)
    }

    fn line(&self, i: usize) -> usize {
        self.fields.get(i).map_or(self.end_line, |f| self.text.line_at(f.start))
    }

    fn require(&self, n: usize, what: impl FnOnce() -> String) -> Res<()> {
        if self.count() >= n {
            Ok(())
        } else {
            fail(
                self.end_line,
                format!(
                    "{}: too few parameters: {} needs {n}, the entity has {}",
                    self.who,
                    what(),
                    self.count()
                ),
            )
        }
    }

    fn token(&self, i: usize, what: &dyn Fn() -> String) -> Res<&[u8]> {
        let Some(f) = self.fields.get(i) else {
            return fail(
                self.end_line,
                format!(
                    "{}: too few parameters: {} would be parameter {i}, the entity has {}",
                    self.who,
                    what(),
                    self.count()
                ),
            );
        };
        let tok = &self.text.buf[f.start..f.end];
        if f.string {
            return fail(
                self.line(i),
                format!(
                    "{}: {}: expected a number, found the string {}",
                    self.who,
                    what(),
                    show(tok)
                ),
            );
        }
        Ok(tok)
    }

    /// Parameter i as a real; empty is 0.
    fn real(&self, i: usize, what: impl Fn() -> String) -> Res<f64> {
        let tok = self.token(i, &what)?;
        match parse_real(tok) {
            Ok(v) => Ok(v.unwrap_or(0.0)),
            Err(m) => fail(self.line(i), format!("{}: {}: {m}", self.who, what())),
        }
    }

    /// Parameter i as an integer; empty is 0.
    fn int(&self, i: usize, what: impl Fn() -> String) -> Res<i64> {
        let tok = self.token(i, &what)?;
        match parse_int(tok) {
            Ok(v) => Ok(v.unwrap_or(0)),
            Err(m) => fail(self.line(i), format!("{}: {}: {m}", self.who, what())),
        }
    }

    fn point(&self, i: usize, what: impl Fn() -> String) -> Res<DVec3> {
        Ok(DVec3::new(
            self.real(i, &what)?,
            self.real(i + 1, &what)?,
            self.real(i + 2, &what)?,
        ))
    }

    /// Parameter i as a count of items of `per` parameters each that must follow from parameter `from` on.
    fn count_of(&self, i: usize, per: usize, from: usize, what: &str) -> Res<usize> {
        let n = self.int(i, || what.to_string())?;
        let fits = usize::try_from(n)
            .ok()
            .and_then(|n| n.checked_mul(per))
            .and_then(|m| m.checked_add(from - 1))
            .is_some_and(|last| last <= self.count());
        if !fits {
            return fail(
                self.line(i),
                format!(
                    "{}: {what} is {n}, but {} parameters follow",
                    self.who,
                    self.count().saturating_sub(from - 1)
                ),
            );
        }
        Ok(n as usize)
    }
}

// ---------------------------------------------------------------------------------------------------------------
// The reader: entities on demand

struct Reader<'a> {
    pd: u8,
    rd: u8,
    entries: Vec<Entry>,
    parameter: Vec<Record<'a>>,
    params: HashMap<usize, Rc<Params>>,
    warnings: Vec<String>,
    points_left: usize,
    ctrl_left: usize,
    curves_left: usize,
}

/// A B-spline surface with its parameter domain [u0, u1] x [v0, v1] (restricted by U0..V1 when `restricted`).
struct Surf {
    surface: NurbsSurface,
    domain: [f64; 4],
    restricted: bool,
}

impl Surf {
    fn rect(&self) -> UvLoop {
        let [u0, u1, v0, v1] = self.domain;
        vec![[u0, v0], [u1, v0], [u1, v1], [u0, v1]]
    }

    fn size(&self) -> f64 {
        let [u0, u1, v0, v1] = self.domain;
        (u1 - u0).max(v1 - v0)
    }

    /// Untrimmed: no loops, or the restricted domain's rectangle.
    fn untrimmed(self) -> TrimmedSurface {
        let outer = if self.restricted { vec![self.rect()] } else { Vec::new() };
        TrimmedSurface {
            surface: self.surface,
            outer,
            inner: Vec::new(),
            reversed: false,
        }
    }
}

/// A B-spline curve in the plane: homogeneous control points (x w, y w, w).
struct Curve2 {
    degree: usize,
    knots: Vec<f64>,
    ctrl: Vec<[f64; 3]>,
}

fn apply(t: Option<DAffine3>, p: DVec3) -> DVec3 {
    t.map_or(p, |t| t.transform_point3(p))
}

/// `outer` after `inner`.
fn compose(outer: Option<DAffine3>, inner: Option<DAffine3>) -> Option<DAffine3> {
    match (outer, inner) {
        (Some(o), Some(i)) => Some(o * i),
        (o, i) => o.or(i),
    }
}

impl Reader<'_> {
    fn faces(&mut self) -> Res<Vec<CadFace>> {
        // The surfaces that faces use: not listed again as untrimmed faces of their own.
        let mut used = HashSet::new();
        for idx in 0..self.entries.len() {
            let e = self.entries[idx];
            let slot = match e.etype {
                144 | 510 => 1,
                143 => 2,
                _ => continue,
            };
            let p = self.params(idx)?;
            let ptr = p.int(slot, || "the surface pointer".into())?;
            let s = self.resolve(ptr, p.line(slot), &|| format!("{}: the surface pointer", e.label()))?;
            used.insert(s);
        }
        let mut faces = Vec::new();
        let mut ignored: BTreeMap<i64, usize> = BTreeMap::new();
        let (mut blanked, mut brep, mut without) = (Vec::new(), 0usize, Vec::new());
        for idx in 0..self.entries.len() {
            let e = self.entries[idx];
            let face = match e.etype {
                0 => continue,
                510 => {
                    brep += 1;
                    self.face_on(idx, 1)?
                }
                _ if !e.independent() => continue,
                144 => self.face_144(idx)?,
                143 => {
                    let f = self.face_on(idx, 2)?;
                    if f.geometry.is_some() {
                        self.warnings.push(format!(
                            "{}: the boundaries of a bounded surface (type 141) are not read; the face is used \
                             untrimmed",
                            e.label()
                        ));
                    }
                    f
                }
                128 if used.contains(&idx) => continue,
                128 => {
                    let geometry = match self.surface_128(idx, None)? {
                        Ok(s) => Some(s.untrimmed()),
                        Err(why) => {
                            self.warnings.push(format!("{why}; the face has no geometry"));
                            None
                        }
                    };
                    CadFace {
                        kind: kind(128),
                        id: format!("D{}", e.de),
                        geometry,
                    }
                }
                t if is_surface(t) => CadFace {
                    kind: kind(t),
                    id: format!("D{}", e.de),
                    geometry: None,
                },
                t => {
                    *ignored.entry(t).or_default() += 1;
                    continue;
                }
            };
            if e.blank {
                blanked.push(face.id.clone());
            }
            if face.geometry.is_none() {
                without.push(face.id.clone());
            }
            faces.push(face);
        }
        if brep > 0 {
            self.warnings.push(format!(
                "{brep} B-rep faces (type 510): their loops (type 508) are not read; the faces are used untrimmed"
            ));
        }
        if !blanked.is_empty() {
            self.warnings.push(format!(
                "{} faces are blanked (hidden) in the file but listed: {}",
                blanked.len(),
                short_list(&blanked)
            ));
        }
        if !without.is_empty() {
            self.warnings.push(format!(
                "{} of {} faces have no B-spline geometry (listed, not fitted): {}",
                without.len(),
                faces.len(),
                short_list(&without)
            ));
        }
        if !ignored.is_empty() {
            let total: usize = ignored.values().sum();
            let list: Vec<String> = ignored
                .iter()
                .map(|(t, n)| format!("{n} x type {t} ({})", type_name(*t)))
                .collect();
            self.warnings.push(format!(
                "ignored {total} independent entities that are not surfaces: {}",
                list.join(", ")
            ));
        }
        if faces.is_empty() {
            self.warnings.push("the file holds no surfaces".into());
        }
        Ok(faces)
    }

    /// The directory index that DE pointer `ptr` names.
    fn resolve(&self, ptr: i64, line: usize, what: &dyn Fn() -> String) -> Res<usize> {
        let n = self.entries.len() as u64;
        if ptr > 0 && ptr % 2 == 1 && (((ptr - 1) / 2) as u64) < n {
            return Ok(((ptr - 1) / 2) as usize);
        }
        let range = if n == 0 {
            "the directory has no entries".to_string()
        } else {
            format!("the entries are D1, D3, ..., D{}", 2 * n - 1)
        };
        fail(
            line,
            format!("{} points to D{ptr}, which is not a directory entry ({range})", what()),
        )
    }

    /// The parsed parameter data of entry `idx` (cached).
    fn params(&mut self, idx: usize) -> Res<Rc<Params>> {
        if let Some(p) = self.params.get(&idx) {
            return Ok(p.clone());
        }
        let e = self.entries[idx];
        let who = e.label();
        let np = self.parameter.len();
        if e.pdata < 1 || e.pdata as u64 > np as u64 {
            return fail(
                e.line,
                format!(
                    "{who}: the parameter data pointer P{} lies outside the parameter section (P1 to P{np})",
                    e.pdata
                ),
            );
        }
        let first = (e.pdata - 1) as usize;
        let end = usize::try_from(e.plines)
            .ok()
            .filter(|&n| n >= 1)
            .and_then(|n| first.checked_add(n))
            .filter(|&end| end <= np);
        let Some(end) = end else {
            return fail(
                e.line + 1,
                format!(
                    "{who}: the parameter line count {} from P{} runs past the parameter section's {np} lines",
                    e.plines, e.pdata
                ),
            );
        };
        let mut text = Text::default();
        for r in &self.parameter[first..end] {
            let back = trim(&r.text[65..72]);
            if !back.is_empty() && parse_digits(back) != Some(e.de as u64) {
                return fail(
                    r.line,
                    format!(
                        "{who}: its parameter line belongs to D{} (columns 66-72), not to D{}: a wrong pointer or \
                         line count",
                        String::from_utf8_lossy(back),
                        e.de
                    ),
                );
            }
            text.push(&r.text[..64], r.line);
        }
        let (fields, end_offset) = tokenize(&text, 0, self.pd, self.rd, &format!("the parameter data of {who}"))?;
        let end_line = text.line_at(end_offset);
        let p = Params {
            who,
            text,
            fields,
            end_line,
        };
        let t = p.int(0, || "the entity type".into())?;
        if t != e.etype {
            return fail(
                p.line(0),
                format!(
                    "{}: the parameter data begin with entity type {t}, the directory entry says {}",
                    p.who, e.etype
                ),
            );
        }
        let p = Rc::new(p);
        self.params.insert(idx, p.clone());
        Ok(p)
    }

    /// The transformation of entry `idx`: its matrix (type 124), after the matrix's own, and so on.
    fn transform(&mut self, idx: usize) -> Res<Option<DAffine3>> {
        let mut total: Option<DAffine3> = None;
        let mut cur = idx;
        for _ in 0..=MAX_NESTING {
            let e = self.entries[cur];
            if e.transform == 0 {
                return Ok(total);
            }
            let m = self.resolve(e.transform, e.line, &|| {
                format!("{}: the transformation matrix pointer (field 7)", e.label())
            })?;
            let me = self.entries[m];
            if me.etype != 124 {
                return fail(
                    e.line,
                    format!(
                        "{}: the transformation matrix pointer names {}, not a transformation matrix (type 124)",
                        e.label(),
                        me.label()
                    ),
                );
            }
            let p = self.params(m)?;
            let mut r = [0.0; 12];
            for (k, v) in r.iter_mut().enumerate() {
                *v = p.real(k + 1, || format!("matrix element {}", k + 1))?;
            }
            let a = DAffine3::from_mat3_translation(
                DMat3::from_cols(
                    DVec3::new(r[0], r[4], r[8]),
                    DVec3::new(r[1], r[5], r[9]),
                    DVec3::new(r[2], r[6], r[10]),
                ),
                DVec3::new(r[3], r[7], r[11]),
            );
            total = compose(Some(a), total);
            cur = m;
        }
        fail(
            self.entries[idx].line,
            format!(
                "{}: transformation matrices chain more than {MAX_NESTING} deep (a cycle?)",
                self.entries[idx].label()
            ),
        )
    }

    /// A face whose surface pointer is parameter `slot` (143, 510): the surface untrimmed.
    fn face_on(&mut self, idx: usize, slot: usize) -> Res<CadFace> {
        let e = self.entries[idx];
        let p = self.params(idx)?;
        let ptr = p.int(slot, || "the surface pointer".into())?;
        let s = self.resolve(ptr, p.line(slot), &|| format!("{}: the surface pointer", e.label()))?;
        let se = self.entries[s];
        let kind = format!("{} of {}", kind(e.etype), kind(se.etype));
        let id = format!("D{}", e.de);
        if se.etype != 128 {
            return Ok(CadFace {
                kind,
                id,
                geometry: None,
            });
        }
        let t = self.transform(idx)?;
        let geometry = match self.surface_128(s, t)? {
            Ok(s) => Some(s.untrimmed()),
            Err(why) => {
                self.warnings
                    .push(format!("{}: {why}; the face has no geometry", e.label()));
                None
            }
        };
        Ok(CadFace { kind, id, geometry })
    }

    /// A trimmed surface (type 144): PTS, N1, N2, PTO, PTI(1..N2).
    fn face_144(&mut self, idx: usize) -> Res<CadFace> {
        let e = self.entries[idx];
        let who = e.label();
        let p = self.params(idx)?;
        p.require(4, || "a trimmed surface (PTS, N1, N2, PTO)".into())?;
        let s_idx = self.resolve(p.int(1, || "PTS".into())?, p.line(1), &|| {
            format!("{who}: PTS, the surface")
        })?;
        let n1 = p.int(2, || "N1".into())?;
        if n1 != 0 && n1 != 1 {
            return fail(p.line(2), format!("{who}: N1 = {n1}, must be 0 or 1"));
        }
        let n2 = p.count_of(3, 1, 5, "N2, the number of inner boundaries")?;
        let pto = p.int(4, || "PTO".into())?;
        let se = self.entries[s_idx];
        let kind = format!("{} of {}", kind(144), kind(se.etype));
        let id = format!("D{}", e.de);
        if se.etype != 128 {
            return Ok(CadFace {
                kind,
                id,
                geometry: None,
            });
        }
        let t = self.transform(idx)?;
        let s = match self.surface_128(s_idx, t)? {
            Ok(s) => s,
            Err(why) => {
                self.warnings.push(format!("{who}: {why}; the face has no geometry"));
                return Ok(CadFace {
                    kind,
                    id,
                    geometry: None,
                });
            }
        };
        let mut boundaries = Vec::with_capacity(n2 + 1);
        if n1 == 1 {
            if pto == 0 {
                return fail(
                    p.line(4),
                    format!("{who}: N1 = 1 (an outer boundary is given) but PTO is 0"),
                );
            }
            boundaries.push((4, pto));
        }
        for k in 0..n2 {
            boundaries.push((5 + k, p.int(5 + k, || format!("PTI({})", k + 1))?));
        }
        let mut loops = Vec::with_capacity(boundaries.len());
        let mut fallback = None;
        for (slot, ptr) in boundaries {
            let b = self.resolve(ptr, p.line(slot), &|| format!("{who}: boundary pointer {slot}"))?;
            match self.boundary(b, s_idx, &s)? {
                Ok(l) => loops.push(l),
                Err(why) => {
                    fallback = Some(why);
                    break;
                }
            }
        }
        if let Some(why) = fallback {
            self.warnings.push(format!("{who}: {why}; the face is used untrimmed"));
            return Ok(CadFace {
                kind,
                id,
                geometry: Some(s.untrimmed()),
            });
        }
        let (outer, inner) = if n1 == 1 {
            let inner = loops.split_off(1);
            (loops, inner)
        } else if !loops.is_empty() || s.restricted {
            (vec![s.rect()], loops)
        } else {
            (Vec::new(), loops)
        };
        Ok(CadFace {
            kind,
            id,
            geometry: Some(TrimmedSurface {
                surface: s.surface,
                outer,
                inner,
                reversed: false,
            }),
        })
    }

    /// A boundary of a trimmed surface: a curve on a parametric surface (type 142), sampled in parameter space.
    fn boundary(&mut self, b: usize, s_idx: usize, s: &Surf) -> Res<Maybe<UvLoop>> {
        let e = self.entries[b];
        let who = e.label();
        if e.etype != 142 {
            return Ok(Err(format!(
                "the boundary {who} is not a curve on a parametric surface (type 142)"
            )));
        }
        let p = self.params(b)?;
        p.require(4, || "a curve on a parametric surface (CRTN, SPTR, BPTR, CPTR)".into())?;
        let sptr = p.int(2, || "SPTR".into())?;
        if sptr != 0 {
            let si = self.resolve(sptr, p.line(2), &|| format!("{who}: SPTR, the surface"))?;
            if si != s_idx {
                self.warnings.push(format!(
                    "{who}: SPTR names D{sptr}, not the trimmed surface's D{}; the curve is used on D{}",
                    self.entries[s_idx].de, self.entries[s_idx].de
                ));
            }
        }
        let bptr = p.int(3, || "BPTR".into())?;
        let cptr = p.int(4, || "CPTR".into())?;
        if bptr == 0 {
            return Ok(Err(format!(
                "the boundary {who} has only a model-space curve (CPTR = D{cptr}), no parameter-space curve \
                 (BPTR = 0), and model-space curves are not projected onto the surface"
            )));
        }
        let c = self.resolve(bptr, p.line(3), &|| format!("{who}: BPTR, the parameter-space curve"))?;
        let tol = LOOP_TOLERANCE * s.size();
        let mut pts = Vec::new();
        if let Err(why) = self.curve(c, tol, None, 0, &mut pts)? {
            return Ok(Err(format!("the boundary {who}: {why}")));
        }
        Ok(self.finish_loop(pts, tol, s, &who))
    }

    /// Closes, cleans and clamps a sampled boundary.
    fn finish_loop(&mut self, mut pts: Vec<[f64; 2]>, tol: f64, s: &Surf, who: &str) -> Maybe<UvLoop> {
        if pts.iter().flatten().any(|v| !v.is_finite()) {
            return Err(format!("the boundary {who} has non-finite points"));
        }
        let eps = 1e-3 * tol;
        let near = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]) <= eps;
        pts.dedup_by(|b, a| near(*a, *b));
        if let (Some(&first), Some(&last)) = (pts.first(), pts.last()) {
            let gap = (first[0] - last[0]).hypot(first[1] - last[1]);
            if gap > 10.0 * tol {
                self.warnings.push(format!(
                    "{who}: the boundary is not closed (its ends are {gap:.3e} apart in parameter space); closed \
                     with a straight segment"
                ));
            }
        }
        while pts.len() > 1 && near(pts[0], pts[pts.len() - 1]) {
            pts.pop();
        }
        if pts.len() < 3 {
            return Err(format!(
                "the boundary {who} is degenerate ({} distinct points)",
                pts.len()
            ));
        }
        let [u0, u1, v0, v1] = s.domain;
        let mut out = 0.0f64;
        for q in &mut pts {
            let c = [q[0].clamp(u0, u1), q[1].clamp(v0, v1)];
            out = out.max((q[0] - c[0]).abs()).max((q[1] - c[1]).abs());
            *q = c;
        }
        if out > 10.0 * tol {
            self.warnings.push(format!(
                "{who}: the boundary leaves the parameter domain [{u0}, {u1}] x [{v0}, {v1}] by up to {out:.3e}; \
                 clamped to it"
            ));
        }
        Ok(pts)
    }

    fn push(&mut self, out: &mut Vec<[f64; 2]>, t: Option<DAffine3>, p: DVec3) -> Maybe<()> {
        if self.points_left == 0 {
            return Err(budget_message());
        }
        self.points_left -= 1;
        let q = apply(t, p);
        out.push([q.x, q.y]);
        Ok(())
    }

    /// Samples a parameter-space curve (its x and y are u and v) onto `out`, under `outer` transformation.
    fn curve(
        &mut self,
        idx: usize,
        tol: f64,
        outer: Option<DAffine3>,
        depth: usize,
        out: &mut Vec<[f64; 2]>,
    ) -> Res<Maybe<()>> {
        let e = self.entries[idx];
        let who = e.label();
        if depth > MAX_NESTING {
            return fail(
                e.line,
                format!("{who}: composite curves nest more than {MAX_NESTING} deep (a cycle?)"),
            );
        }
        if self.curves_left == 0 {
            return Ok(Err(format!(
                "the trimming curves have more than {CURVE_BUDGET} pieces in all"
            )));
        }
        self.curves_left -= 1;
        if !matches!(e.etype, 100 | 102 | 106 | 110 | 116 | 126) {
            return Ok(Err(format!(
                "the curve {who} is not a supported parameter-space curve (types 100, 102, 106, 110, 116, 126)"
            )));
        }
        let own = self.transform(idx)?;
        let t = compose(outer, own);
        let p = self.params(idx)?;
        match e.etype {
            110 => {
                if e.form != 0 {
                    return Ok(Err(format!(
                        "the line {who} is unbounded (form {}), not a segment",
                        e.form
                    )));
                }
                let a = p.point(1, || "the start point".into())?;
                let b = p.point(4, || "the end point".into())?;
                Ok(self.push(out, t, a).and_then(|_| self.push(out, t, b)))
            }
            116 => {
                let a = p.point(1, || "the point".into())?;
                Ok(self.push(out, t, a))
            }
            102 => {
                let n = p.count_of(1, 1, 2, "N, the number of pieces")?;
                for k in 0..n {
                    let ptr = p.int(2 + k, || format!("piece {}", k + 1))?;
                    let c = self.resolve(ptr, p.line(2 + k), &|| format!("{who}: piece {}", k + 1))?;
                    if let Err(why) = self.curve(c, tol, t, depth + 1, out)? {
                        return Ok(Err(why));
                    }
                }
                Ok(Ok(()))
            }
            100 => self.arc(&p, tol, t, out),
            106 => self.copious(&p, e.form, t, out),
            _ => self.bspline(&p, tol, t, out),
        }
    }

    /// A circular arc (type 100): ZT, the centre, the start, the end; counter-clockwise.
    fn arc(&mut self, p: &Params, tol: f64, t: Option<DAffine3>, out: &mut Vec<[f64; 2]>) -> Res<Maybe<()>> {
        let zt = p.real(1, || "ZT".into())?;
        let xy = |i: usize, what: &str| -> Res<[f64; 2]> {
            Ok([p.real(i, || what.to_string())?, p.real(i + 1, || what.to_string())?])
        };
        let (c, a, b) = (xy(2, "the centre")?, xy(4, "the start point")?, xy(6, "the end point")?);
        let r = (a[0] - c[0]).hypot(a[1] - c[1]);
        let at = |x: f64, y: f64| DVec3::new(x, y, zt);
        if !(r > 0.0) || !r.is_finite() {
            return Ok(self.push(out, t, at(a[0], a[1])));
        }
        let a0 = (a[1] - c[1]).atan2(a[0] - c[0]);
        let a1 = (b[1] - c[1]).atan2(b[0] - c[0]);
        let full = (a[0] - b[0]).hypot(a[1] - b[1]) <= 1e-12 * r;
        let mut sweep = (a1 - a0).rem_euclid(std::f64::consts::TAU);
        if full || sweep <= 0.0 {
            sweep = std::f64::consts::TAU;
        }
        let step = if tol < r { 2.0 * (1.0 - tol / r).acos() } else { 1.0 };
        let step = step.clamp(1e-9, std::f64::consts::FRAC_PI_4);
        let n = (sweep / step).ceil();
        if !(n <= self.points_left as f64) {
            return Ok(Err(budget_message()));
        }
        let n = (n as usize).max(1);
        for k in 0..=n {
            let q = if k == n && !full {
                at(b[0], b[1])
            } else {
                let th = a0 + sweep * k as f64 / n as f64;
                at(c[0] + r * th.cos(), c[1] + r * th.sin())
            };
            if let Err(why) = self.push(out, t, q) {
                return Ok(Err(why));
            }
        }
        Ok(Ok(()))
    }

    /// Copious data (type 106) as a polyline: forms 11-13 and 63.
    fn copious(&mut self, p: &Params, form: i64, t: Option<DAffine3>, out: &mut Vec<[f64; 2]>) -> Res<Maybe<()>> {
        if !matches!(form, 11..=13 | 63) {
            return Ok(Err(format!(
                "the copious data {} of form {form} are not a polyline (forms 11, 12, 13, 63)",
                p.who
            )));
        }
        let ip = p.int(1, || "IP, the data type".into())?;
        let (stride, first) = match ip {
            1 => (2, 4),
            2 => (3, 3),
            3 => (6, 3),
            _ => return fail(p.line(1), format!("{}: IP = {ip}, must be 1, 2 or 3", p.who)),
        };
        let n = p.count_of(2, stride, first, "N, the number of points")?;
        let zt = if ip == 1 { p.real(3, || "ZT".into())? } else { 0.0 };
        for k in 0..n {
            let i = first + stride * k;
            let x = p.real(i, || format!("point {}", k + 1))?;
            let y = p.real(i + 1, || format!("point {}", k + 1))?;
            let z = if ip == 1 {
                zt
            } else {
                p.real(i + 2, || format!("point {}", k + 1))?
            };
            if let Err(why) = self.push(out, t, DVec3::new(x, y, z)) {
                return Ok(Err(why));
            }
        }
        Ok(Ok(()))
    }

    /// A rational B-spline curve (type 126): K, M, PROP1-4, knots, weights, control points, V0, V1.
    fn bspline(&mut self, p: &Params, tol: f64, t: Option<DAffine3>, out: &mut Vec<[f64; 2]>) -> Res<Maybe<()>> {
        let who = &p.who;
        let (k, m) = (p.int(1, || "K".into())?, p.int(2, || "M, the degree".into())?);
        let (n, degree) = counts(p, k, 1, m, 2, "K", "M")?;
        let nk = n + degree + 1;
        let needed = 8 + nk + 4 * n;
        p.require(needed, || {
            format!("a rational B-spline curve with K = {k}, M = {m} (up to V1)")
        })?;
        if degree > MAX_DEGREE {
            return Ok(Err(format!(
                "the curve {who} has degree {degree}, above the supported {MAX_DEGREE}"
            )));
        }
        let polynomial = p.int(5, || "PROP3".into())? == 1;
        let knots = read_knots(p, 7, nk, degree, "T")?;
        check_domain(p, &knots, degree, n, 7, "T")?;
        let mut ctrl = Vec::with_capacity(n);
        for i in 0..n {
            let w = if polynomial {
                1.0
            } else {
                weight(p, 7 + nk + i, || format!("weight W({i})"))?
            };
            let q = apply(t, p.point(7 + nk + n + 3 * i, || format!("control point {i}"))?);
            ctrl.push([q.x * w, q.y * w, w]);
        }
        let (lo, hi) = (knots[degree], knots[n]);
        let (v0, v1) = (
            p.real(7 + nk + 4 * n, || "V0".into())?,
            p.real(8 + nk + 4 * n, || "V1".into())?,
        );
        let (t0, t1) = (v0.max(lo), v1.min(hi));
        let (t0, t1) = if t0 < t1 {
            (t0, t1)
        } else {
            self.warnings.push(format!(
                "{who}: the parameter range V0, V1 = {v0}, {v1} does not overlap the knot domain [{lo}, {hi}]; the \
                 knot domain is used"
            ));
            (lo, hi)
        };
        let curve = Curve2 { degree, knots, ctrl };
        if !sample_bspline(&curve, t0, t1, tol, out, &mut self.points_left) {
            return Ok(Err(budget_message()));
        }
        Ok(Ok(()))
    }

    /// A rational B-spline surface (type 128) under the transformation `outer` (of the face holding it).
    fn surface_128(&mut self, idx: usize, outer: Option<DAffine3>) -> Res<Maybe<Surf>> {
        let e = self.entries[idx];
        let p = self.params(idx)?;
        let who = &p.who;
        let (k1, k2) = (p.int(1, || "K1".into())?, p.int(2, || "K2".into())?);
        let (m1, m2) = (
            p.int(3, || "M1, the degree in u".into())?,
            p.int(4, || "M2, the degree in v".into())?,
        );
        let (cu, du) = counts(&p, k1, 1, m1, 3, "K1", "M1")?;
        let (cv, dv) = counts(&p, k2, 2, m2, 4, "K2", "M2")?;
        let (nku, nkv) = (cu + du + 1, cv + dv + 1);
        let c = cu.checked_mul(cv).filter(|&c| c <= p.count());
        let needed = c
            .and_then(|c| c.checked_mul(4))
            .and_then(|c4| c4.checked_add(13 + nku + nkv));
        let what = || format!("a rational B-spline surface with K1 = {k1}, K2 = {k2}, M1 = {m1}, M2 = {m2}");
        let Some((c, needed)) = c.zip(needed) else {
            return fail(
                p.line(1),
                format!(
                    "{who}: too few parameters: {} needs more than the {} there are",
                    what(),
                    p.count()
                ),
            );
        };
        p.require(needed, what)?;
        if du > MAX_DEGREE || dv > MAX_DEGREE {
            return Ok(Err(format!(
                "the surface {who} has degree {du} x {dv}, above the supported {MAX_DEGREE}"
            )));
        }
        if c > self.ctrl_left {
            return Ok(Err(format!(
                "the surface {who}: the file's surfaces have more than {CTRL_BUDGET} control points in all"
            )));
        }
        let polynomial = p.int(7, || "PROP3".into())? == 1;
        let knots_u = read_knots(&p, 10, nku, du, "S")?;
        let knots_v = read_knots(&p, 10 + nku, nkv, dv, "T")?;
        check_domain(&p, &knots_u, du, cu, 10, "S")?;
        check_domain(&p, &knots_v, dv, cv, 10 + nku, "T")?;
        let t = compose(outer, self.transform(idx)?);
        let (wbase, pbase) = (10 + nku + nkv, 10 + nku + nkv + c);
        let mut ctrl = Vec::with_capacity(c);
        let mut weights = Vec::with_capacity(if polynomial { 0 } else { c });
        // The file runs i (along u) fastest; ctrl[i * count_v + j].
        for i in 0..cu {
            for j in 0..cv {
                let k = i + j * cu;
                let q = apply(t, p.point(pbase + 3 * k, || format!("control point ({i}, {j})"))?);
                if !q.is_finite() {
                    return fail(
                        e.line,
                        format!("{who}: the transformation makes control point ({i}, {j}) non-finite"),
                    );
                }
                ctrl.push(q);
                if !polynomial {
                    weights.push(weight(&p, wbase + k, || format!("weight W({i}, {j})"))?);
                }
            }
        }
        let weights = (!polynomial && weights.iter().any(|&w| w != weights[0])).then_some(weights);
        let base = 10 + nku + nkv + 4 * c;
        let range = [
            p.real(base, || "U0".into())?,
            p.real(base + 1, || "U1".into())?,
            p.real(base + 2, || "V0".into())?,
            p.real(base + 3, || "V1".into())?,
        ];
        let mut domain = [knots_u[du], knots_u[cu], knots_v[dv], knots_v[cv]];
        let mut restricted = false;
        for (d, name) in [(0, "U"), (2, "V")] {
            let (lo, hi) = (domain[d], domain[d + 1]);
            let (a, b) = (range[d], range[d + 1]);
            let eps = 1e-9 * (hi - lo);
            if a < b && a >= lo - eps && b <= hi + eps {
                if a > lo + eps || b < hi - eps {
                    restricted = true;
                    domain[d] = a.max(lo);
                    domain[d + 1] = b.min(hi);
                }
            } else {
                self.warnings.push(format!(
                    "{who}: the parameter range {name}0, {name}1 = {a}, {b} is not inside the knot domain \
                     [{lo}, {hi}]; the knot domain is used"
                ));
            }
        }
        let surface = NurbsSurface {
            degree_u: du,
            degree_v: dv,
            count_u: cu,
            count_v: cv,
            knots_u,
            knots_v,
            ctrl,
            weights,
        };
        // The checks above cover it; this guards against a stricter definition of a valid surface.
        if let Err(why) = surface.validate() {
            return Ok(Err(format!("the surface {who} is not usable: {why}")));
        }
        self.ctrl_left -= c;
        Ok(Ok(Surf {
            surface,
            domain,
            restricted,
        }))
    }
}

fn budget_message() -> String {
    format!("the trimming curves need more than {POINT_BUDGET} points in all")
}

/// The control point count K + 1 and the degree M of a B-spline, checked: K >= M >= 1 and K + 1 parameters
/// present at least (so that nothing larger than the data is ever allocated).
fn counts(p: &Params, k: i64, k_slot: usize, m: i64, m_slot: usize, kn: &str, mn: &str) -> Res<(usize, usize)> {
    if k < 0 || k >= p.count() as i64 {
        return fail(
            p.line(k_slot),
            format!(
                "{}: {kn} = {k}: {}",
                p.who,
                if k < 0 {
                    "a count cannot be negative".to_string()
                } else {
                    format!("more control points than the entity's {} parameters", p.count())
                }
            ),
        );
    }
    if m < 1 || m > k {
        return fail(
            p.line(m_slot),
            format!(
                "{}: the degree {mn} = {m} must be at least 1 and at most {kn} = {k} (degree + 1 control points)",
                p.who
            ),
        );
    }
    Ok((k as usize + 1, m as usize))
}

/// `n` knots from parameter `first` on: non-decreasing, none repeated more than degree + 1 times.
fn read_knots(p: &Params, first: usize, n: usize, degree: usize, name: &str) -> Res<Vec<f64>> {
    let mut v: Vec<f64> = Vec::with_capacity(n);
    let mut run = 0;
    for k in 0..n {
        let x = p.real(first + k, || format!("knot {} of {name}", k + 1))?;
        if let Some(&prev) = v.last() {
            if x < prev {
                return fail(
                    p.line(first + k),
                    format!(
                        "{}: the knots {name} must not decrease, but knot {} = {x} follows {prev}",
                        p.who,
                        k + 1
                    ),
                );
            }
            run = if x == prev { run + 1 } else { 1 };
        } else {
            run = 1;
        }
        if run > degree + 1 {
            return fail(
                p.line(first + k),
                format!(
                    "{}: knot {} of {name} ({x}) is repeated more than degree + 1 = {} times",
                    p.who,
                    k + 1,
                    degree + 1
                ),
            );
        }
        v.push(x);
    }
    Ok(v)
}

fn check_domain(p: &Params, knots: &[f64], degree: usize, n: usize, first: usize, name: &str) -> Res<()> {
    if knots[degree] < knots[n] {
        Ok(())
    } else {
        fail(
            p.line(first),
            format!(
                "{}: the knots {name} leave an empty parameter domain [{}, {}]",
                p.who, knots[degree], knots[n]
            ),
        )
    }
}

fn weight(p: &Params, i: usize, what: impl Fn() -> String) -> Res<f64> {
    let w = p.real(i, &what)?;
    if w > 0.0 {
        Ok(w)
    } else {
        fail(p.line(i), format!("{}: {} = {w} is not positive", p.who, what()))
    }
}

// ---------------------------------------------------------------------------------------------------------------
// Curve evaluation and sampling

impl Curve2 {
    /// The knot span of t: knots[k] <= t < knots[k + 1] with degree <= k < n (the last non-empty one at the end).
    fn span(&self, t: f64) -> usize {
        let (p, n) = (self.degree, self.ctrl.len());
        let mut k = self.knots[..=n]
            .partition_point(|&x| x <= t)
            .saturating_sub(1)
            .clamp(p, n - 1);
        while k > p && self.knots[k] >= self.knots[k + 1] {
            k -= 1;
        }
        k
    }

    /// The point at t (de Boor's algorithm on the homogeneous control points).
    fn eval(&self, t: f64, work: &mut Vec<[f64; 3]>) -> [f64; 2] {
        let p = self.degree;
        let k = self.span(t);
        work.clear();
        work.extend_from_slice(&self.ctrl[k - p..=k]);
        for r in 1..=p {
            for j in (r..=p).rev() {
                let i = j + k - p;
                let denom = self.knots[i + p + 1 - r] - self.knots[i];
                let a = if denom > 0.0 { (t - self.knots[i]) / denom } else { 0.0 };
                for c in 0..3 {
                    work[j][c] = (1.0 - a) * work[j - 1][c] + a * work[j][c];
                }
            }
        }
        let h = work[p];
        [h[0] / h[2], h[1] / h[2]]
    }
}

fn distance_to_segment(q: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let s = if l2 > 0.0 {
        (((q[0] - a[0]) * dx + (q[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (q[0] - a[0] - s * dx).hypot(q[1] - a[1] - s * dy)
}

struct Sampler<'c, 'o> {
    curve: &'c Curve2,
    tol: f64,
    work: Vec<[f64; 3]>,
    out: &'o mut Vec<[f64; 2]>,
    budget: &'o mut usize,
}

impl Sampler<'_, '_> {
    fn eval(&mut self, t: f64) -> [f64; 2] {
        self.curve.eval(t, &mut self.work)
    }

    fn push(&mut self, q: [f64; 2]) -> bool {
        if *self.budget == 0 {
            return false;
        }
        *self.budget -= 1;
        self.out.push(q);
        true
    }

    /// Pushes the points after (ta, qa) up to (tb, qb), halving the piece while its midpoint strays from the chord.
    fn refine(&mut self, ta: f64, qa: [f64; 2], tb: f64, qb: [f64; 2], depth: u32) -> bool {
        if depth < MAX_REFINE && self.curve.degree > 1 {
            let tm = 0.5 * (ta + tb);
            let qm = self.eval(tm);
            if distance_to_segment(qm, qa, qb) > self.tol {
                return self.refine(ta, qa, tm, qm, depth + 1) && self.refine(tm, qm, tb, qb, depth + 1);
            }
        }
        self.push(qb)
    }
}

/// Samples the curve over [t0, t1] within chord error `tol`: every knot span in degree + 1 pieces, each halved
/// while needed (a degree-1 curve exactly, at its knots). False when the point budget runs out.
fn sample_bspline(c: &Curve2, t0: f64, t1: f64, tol: f64, out: &mut Vec<[f64; 2]>, budget: &mut usize) -> bool {
    let mut breaks = vec![t0];
    for &k in &c.knots {
        if k > breaks[breaks.len() - 1] && k < t1 {
            breaks.push(k);
        }
    }
    breaks.push(t1);
    let mut s = Sampler {
        curve: c,
        tol,
        work: Vec::with_capacity(c.degree + 1),
        out,
        budget,
    };
    let first = s.eval(t0);
    if !s.push(first) {
        return false;
    }
    let pieces = if c.degree == 1 { 1 } else { c.degree + 1 };
    for w in breaks.windows(2) {
        let (a, b) = (w[0], w[1]);
        let (mut ta, mut qa) = (a, s.eval(a));
        for k in 1..=pieces {
            let tb = if k == pieces {
                b
            } else {
                a + (b - a) * k as f64 / pieces as f64
            };
            let qb = s.eval(tb);
            if !s.refine(ta, qa, tb, qb, 0) {
                return false;
            }
            (ta, qa) = (tb, qb);
        }
    }
    true
}

// ---------------------------------------------------------------------------------------------------------------
// Entity names and small helpers

/// The IGES 5.3 name of an entity type.
fn type_name(t: i64) -> &'static str {
    match t {
        0 => "null",
        100 => "circular arc",
        102 => "composite curve",
        104 => "conic arc",
        106 => "copious data",
        108 => "plane",
        110 => "line",
        112 => "parametric spline curve",
        114 => "parametric spline surface",
        116 => "point",
        118 => "ruled surface",
        120 => "surface of revolution",
        122 => "tabulated cylinder",
        123 => "direction",
        124 => "transformation matrix",
        125 => "flash",
        126 => "rational B-spline curve",
        128 => "rational B-spline surface",
        130 => "offset curve",
        132 => "connect point",
        134 => "node",
        136 => "finite element",
        138 => "nodal displacement and rotation",
        140 => "offset surface",
        141 => "boundary",
        142 => "curve on a parametric surface",
        143 => "bounded surface",
        144 => "trimmed surface",
        146 => "nodal results",
        148 => "element results",
        150 => "block",
        152 => "right angular wedge",
        154 => "right circular cylinder",
        156 => "right circular cone frustum",
        158 => "sphere",
        160 => "torus",
        162 => "solid of revolution",
        164 => "solid of linear extrusion",
        168 => "ellipsoid",
        180 => "boolean tree",
        182 => "selected component",
        184 => "solid assembly",
        186 => "manifold solid B-rep object",
        190 => "plane surface",
        192 => "right circular cylindrical surface",
        194 => "right circular conical surface",
        196 => "spherical surface",
        198 => "toroidal surface",
        202 => "angular dimension",
        204 => "curve dimension",
        206 => "diameter dimension",
        208 => "flag note",
        210 => "general label",
        212 => "general note",
        213 => "new general note",
        214 => "leader (arrow)",
        216 => "linear dimension",
        218 => "ordinate dimension",
        220 => "point dimension",
        222 => "radius dimension",
        228 => "general symbol",
        230 => "sectioned area",
        302 => "associativity definition",
        304 => "line font definition",
        306 => "macro definition",
        308 => "subfigure definition",
        310 => "text font definition",
        312 => "text display template",
        314 => "color definition",
        316 => "units data",
        320 => "network subfigure definition",
        322 => "attribute table definition",
        402 => "associativity instance",
        404 => "drawing",
        406 => "property",
        408 => "singular subfigure instance",
        410 => "view",
        412 => "rectangular array subfigure instance",
        414 => "circular array subfigure instance",
        416 => "external reference",
        418 => "nodal load/constraint",
        420 => "network subfigure instance",
        430 => "solid instance",
        502 => "vertex",
        504 => "edge",
        508 => "loop",
        510 => "face",
        514 => "shell",
        600..=699 | 10000..=99999 => "macro instance",
        _ => "unknown",
    }
}

/// The surface entities that are listed (with no geometry unless handled).
fn is_surface(t: i64) -> bool {
    matches!(
        t,
        108 | 114 | 118 | 120 | 122 | 128 | 140 | 143 | 144 | 190 | 192 | 194 | 196 | 198 | 510
    )
}

/// A face kind: "IGES 128 (rational B-spline surface)".
fn kind(t: i64) -> String {
    format!("IGES {t} ({})", type_name(t))
}

fn short_list(ids: &[String]) -> String {
    let mut s = ids.iter().take(10).cloned().collect::<Vec<_>>().join(", ");
    if ids.len() > 10 {
        s.push_str(&format!(" and {} more", ids.len() - 10));
    }
    s
}

/// A token for a message: quoted, escaped, shortened.
fn show(token: &[u8]) -> String {
    let n = token.len().min(40);
    let more = if token.len() > n { "..." } else { "" };
    format!("\"{}{more}\"", token[..n].escape_ascii())
}

fn trim(s: &[u8]) -> &[u8] {
    let (a, b) = trim_range(s, 0, s.len());
    &s[a..b]
}

fn trim_range(s: &[u8], mut a: usize, mut b: usize) -> (usize, usize) {
    while a < b && s[a].is_ascii_whitespace() {
        a += 1;
    }
    while b > a && s[b - 1].is_ascii_whitespace() {
        b -= 1;
    }
    (a, b)
}

/// Unsigned decimal digits only (at most 18, so no overflow).
fn parse_digits(s: &[u8]) -> Option<u64> {
    if s.is_empty() || s.len() > 18 || !s.iter().all(u8::is_ascii_digit) {
        return None;
    }
    Some(s.iter().fold(0u64, |v, &d| v * 10 + u64::from(d - b'0')))
}

/// A real constant: digits, sign, point, an exponent with E or D (Fortran's double precision). Empty: None.
fn parse_real(tok: &[u8]) -> Result<Option<f64>, String> {
    let t = trim(tok);
    if t.is_empty() {
        return Ok(None);
    }
    let mut buf = [0u8; 64];
    let not_a_number = || {
        let lower = t.to_ascii_lowercase();
        if lower.windows(3).any(|w| w == b"nan" || w == b"inf") {
            format!("{} is not a finite number (NaN or infinite)", show(t))
        } else {
            format!("expected a number, found {}", show(t))
        }
    };
    if t.len() > buf.len() {
        return Err(not_a_number());
    }
    for (d, &c) in buf.iter_mut().zip(t) {
        *d = match c {
            b'D' | b'd' => b'E',
            b'0'..=b'9' | b'+' | b'-' | b'.' | b'E' | b'e' => c,
            _ => return Err(not_a_number()),
        };
    }
    let s = std::str::from_utf8(&buf[..t.len()]).map_err(|_| not_a_number())?;
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(Some(v)),
        Ok(_) => Err(format!("{} is not a finite number (it overflows)", show(t))),
        Err(_) => Err(not_a_number()),
    }
}

/// An integer constant; an integral real ("3.", "3.0D0"), which some writers emit, is accepted. Empty: None.
fn parse_int(tok: &[u8]) -> Result<Option<i64>, String> {
    let t = trim(tok);
    if t.is_empty() {
        return Ok(None);
    }
    let (neg, digits) = match t[0] {
        b'-' => (true, &t[1..]),
        b'+' => (false, &t[1..]),
        _ => (false, t),
    };
    if let Some(v) = parse_digits(digits) {
        let v = v as i64;
        return Ok(Some(if neg { -v } else { v }));
    }
    match parse_real(t) {
        Ok(Some(v)) if v.fract() == 0.0 && v.abs() < 9.0e15 => Ok(Some(v as i64)),
        _ => Err(format!("expected an integer, found {}", show(t))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(s: &str) -> Text {
        let mut t = Text::default();
        t.push(s.as_bytes(), 7);
        t
    }

    fn strings(t: &Text, fields: &[Field]) -> Vec<String> {
        fields
            .iter()
            .map(|f| {
                let s = String::from_utf8_lossy(&t.buf[f.start..f.end]);
                if f.string {
                    format!("'{s}'")
                } else {
                    s.into_owned()
                }
            })
            .collect()
    }

    #[test]
    fn numbers() {
        assert_eq!(parse_real(b" 1.5D3 "), Ok(Some(1500.0)));
        assert_eq!(parse_real(b"-2.5d-1"), Ok(Some(-0.25)));
        assert_eq!(parse_real(b"1."), Ok(Some(1.0)));
        assert_eq!(parse_real(b".5E+1"), Ok(Some(5.0)));
        assert_eq!(parse_real(b"+3"), Ok(Some(3.0)));
        assert_eq!(parse_real(b"   "), Ok(None));
        assert!(parse_real(b"NaN").unwrap_err().contains("not a finite number"));
        assert!(parse_real(b"-inf").unwrap_err().contains("not a finite number"));
        assert!(parse_real(b"1E999").unwrap_err().contains("not a finite number"));
        assert!(parse_real(b"1.2.3").unwrap_err().contains("expected a number"));
        assert!(parse_real(b"1 2").unwrap_err().contains("expected a number"));
        assert_eq!(parse_int(b"  -12"), Ok(Some(-12)));
        assert_eq!(parse_int(b"3."), Ok(Some(3)));
        assert_eq!(parse_int(b"3.0D0"), Ok(Some(3)));
        assert_eq!(parse_int(b""), Ok(None));
        assert!(parse_int(b"3.5").is_err());
        assert!(parse_int(b"99999999999999999999").is_err());
        assert_eq!(parse_digits(b"0000012"), Some(12));
        assert_eq!(parse_digits(b" 12"), None);
    }

    #[test]
    fn tokenizer_hollerith_and_blanks() {
        let t = text("128, 3H,;x ,1.5D2,,  -7 ;rest, ignored");
        let (f, end) = tokenize(&t, 0, b',', b';', "test").map_err(|f| f.message).unwrap();
        assert_eq!(strings(&t, &f), ["128", "',;x'", "1.5D2", "", "-7"]);
        assert_eq!(t.buf[end], b';');
        // Redefined delimiters; a string holding them.
        let t = text("1/4H/#/#/2.0#");
        let (f, _) = tokenize(&t, 0, b'/', b'#', "test").map_err(|f| f.message).unwrap();
        assert_eq!(strings(&t, &f), ["1", "'/#/#'", "2.0"]);
    }

    #[test]
    fn tokenizer_errors() {
        let err = |s: &str| tokenize(&text(s), 0, b',', b';', "test").unwrap_err();
        let e = err("1,2,3");
        assert!(e.message.contains("without the record delimiter"), "{}", e.message);
        assert_eq!(e.line, Some(7));
        assert!(err("1,10Habc;").message.contains("announces 10 characters"));
        assert!(err("1,2Habc;").message.contains("after the string constant"));
        assert!(err("1,99999999999999999999Habc;").message.contains("announces"));
    }

    #[test]
    fn lines_are_tracked_across_records() {
        let mut t = Text::default();
        t.push(b"1,2,", 10);
        t.push(b"3;", 11);
        let (f, end) = tokenize(&t, 0, b',', b';', "test").map_err(|f| f.message).unwrap();
        assert_eq!(t.line_at(f[1].start), 10);
        assert_eq!(t.line_at(f[2].start), 11);
        assert_eq!(t.line_at(end), 11);
    }

    #[test]
    fn physical_lines_of_all_kinds() {
        assert_eq!(physical_lines(b"a\r\nb\r\n"), [&b"a"[..], b"b"]);
        assert_eq!(physical_lines(b"a\nb"), [&b"a"[..], b"b"]);
        assert_eq!(physical_lines(b"a\rb\r"), [&b"a"[..], b"b"]);
        let fixed = [b'x'; 160];
        assert_eq!(physical_lines(&fixed).len(), 2);
        assert_eq!(physical_lines(b"abc").len(), 1);
    }

    #[test]
    fn global_delimiters_and_units() {
        let global = |s: &str| {
            let padded: Vec<u8> = s.bytes().collect();
            let rec = Record { line: 2, text: &padded };
            let mut w = Vec::new();
            read_global(&[rec], &mut w)
                .map(|g| (g.pd as char, g.rd as char, g.unit, w))
                .map_err(|f| f.message)
        };
        let (pd, rd, unit, w) = global(",,,,,,,,,,,,1.,2,2HMM;").unwrap();
        assert_eq!((pd, rd, unit.as_deref()), (',', ';', Some("MM")));
        assert!(w.is_empty(), "{w:?}");
        let (pd, rd, unit, _) = global("1H//1H#/4Ha/#b////////// 1.0D0/3/5HMETER#").unwrap();
        assert_eq!((pd, rd, unit.as_deref()), ('/', '#', Some("METER")));
        let (_, _, unit, w) = global(",;").unwrap();
        assert_eq!(unit.as_deref(), Some("INCH"));
        assert!(w[0].contains("default is inches"));
        let (_, _, unit, w) = global(",,,,,,,,,,,,0.5,2,2HIN;").unwrap();
        assert_eq!(unit.as_deref(), Some("MM"));
        assert!(w.iter().any(|w| w.contains("scale")) && w.iter().any(|w| w.contains("flag is used")));
        assert!(global("1H,;,").unwrap_err().contains("must begin"));
        assert!(global("1HDD1H;D").unwrap_err().contains("not allowed"));
        assert!(global(",,,,,,,,,,,,,x;").unwrap_err().contains("field 14"));
    }

    fn line_curve(pts: &[[f64; 2]]) -> Curve2 {
        let n = pts.len();
        let mut knots = vec![0.0];
        knots.extend((0..n).map(|i| i as f64));
        knots.push((n - 1) as f64);
        Curve2 {
            degree: 1,
            knots,
            ctrl: pts.iter().map(|p| [p[0], p[1], 1.0]).collect(),
        }
    }

    #[test]
    fn de_boor_on_a_rational_quarter_circle() {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let c = Curve2 {
            degree: 2,
            knots: vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
            ctrl: vec![[1.0, 0.0, 1.0], [h, h, h], [0.0, 1.0, 1.0]],
        };
        let mut work = Vec::new();
        for k in 0..=10 {
            let q = c.eval(k as f64 / 10.0, &mut work);
            assert!((q[0].hypot(q[1]) - 1.0).abs() < 1e-12, "{q:?}");
        }
        assert_eq!(c.eval(0.0, &mut work), [1.0, 0.0]);
        let end = c.eval(1.0, &mut work);
        assert!(end[0].abs() < 1e-15 && (end[1] - 1.0).abs() < 1e-15);
        // Sampled within the tolerance: every chord's midpoint is close to the circle.
        let mut out = Vec::new();
        let mut budget = 1000;
        assert!(sample_bspline(&c, 0.0, 1.0, 1e-4, &mut out, &mut budget));
        assert!(out.len() > 10 && out.len() < 200, "{}", out.len());
        for w in out.windows(2) {
            let m = [(w[0][0] + w[1][0]) / 2.0, (w[0][1] + w[1][1]) / 2.0];
            assert!(1.0 - m[0].hypot(m[1]) < 1.1e-4);
        }
        let mut small = 5;
        assert!(!sample_bspline(&c, 0.0, 1.0, 1e-9, &mut Vec::new(), &mut small));
    }

    #[test]
    fn degree_one_is_sampled_at_its_knots() {
        let c = line_curve(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]);
        assert_eq!(c.span(2.0), 2);
        assert_eq!(c.span(0.0), 1);
        let mut out = Vec::new();
        assert!(sample_bspline(&c, 0.0, 2.0, 1e-4, &mut out, &mut 100));
        assert_eq!(out, [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]);
    }

    #[test]
    fn type_names() {
        assert_eq!(kind(128), "IGES 128 (rational B-spline surface)");
        assert_eq!(kind(190), "IGES 190 (plane surface)");
        assert!(is_surface(118) && !is_surface(110));
    }
}
