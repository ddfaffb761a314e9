//! Reading STEP files (ISO 10303-21 exchange structures of AP203, AP214 and AP242) into a [`CadModel`].
//!
//! Every ADVANCED_FACE (and FACE_SURFACE) becomes a [`CadFace`], in file order. Faces on a B-spline surface
//! (B_SPLINE_SURFACE_WITH_KNOTS, the Bezier, uniform and quasi-uniform forms, each also as the rational complex
//! instance) carry it as exact geometry with its trimming loops; faces on other surfaces (PLANE,
//! CYLINDRICAL_SURFACE, ...) are listed by kind without geometry. The length unit comes from the LENGTH_UNIT of
//! the representation contexts.
//!
//! Trimming loops are built in the parameter domain: the 3D curve of each edge (B-spline, line, circle,
//! ellipse, polyline; a SURFACE_CURVE's 3D curve, or its PCURVE on the face's surface, which gives the (u, v)
//! curve directly) is sampled between its vertices in the direction the loop uses it, each sample is projected
//! onto the surface (a coarse grid search for the first, a damped Gauss-Newton iteration started from the
//! previous one for the rest) and segments are split until the polyline, mapped back to 3D, follows the edge
//! within 1e-4 of the surface's size. On a surface that closes on itself (a seam), the loop is followed across
//! the seam in unwrapped coordinates and then shifted into the domain (a loop that straddles the seam without
//! a seam edge is clipped into one piece at each side); loops that go once around a closed surface (a band
//! between two circles, or a cap) are cut at the seam and joined into one. A bound
//! that cannot be built is reported in [`CadModel::warnings`] (naming the face and the entity) and the face
//! is kept untrimmed (or, for a hole, without that hole).
//!
//! The exchange structure is parsed by hand: ruststep 0.4 (under truck-stepio 0.3) rejects legal input (the
//! empty list in the test impeller's `DRAUGHTING_MODEL('',(),#18424)`, escaped quotes `'it''s'`) and, like
//! step-p21 0.1 (which reads the impeller), reports syntax errors at the `DATA;` line and keeps no positions.
//! This parser gives every error the line of the offending token or entity, never panics, allocates only as
//! the bytes it has read warrant (counts in the file are checked against the lists that follow), and bounds
//! nesting, recursion and iteration.

use super::{Location, ReadError};
use crate::geom::DVec3;
use crate::surface::cad::{CadFace, CadModel};
use crate::surface::nurbs::{NurbsSurface, TrimmedSurface, UvLoop};
use hashbrown::HashMap;
use std::f64::consts::TAU;
use std::path::Path;

/// Reads the faces of a STEP file (its bytes; `path` names it in errors).
///
/// Errors: a malformed exchange structure (syntax, a truncated file, a duplicate or missing instance, a
/// parameter of the wrong type, counts that disagree, a non-finite number), each with the line of the
/// offending token or instance. What the reader cannot handle in a well-formed file (a bound it cannot turn
/// into a trimming loop, an unsupported curve, assembly placements) is a warning in [`CadModel::warnings`].
pub fn read_step(bytes: &[u8], path: &Path) -> Result<CadModel, ReadError> {
    let to_error = |f: Fail| ReadError {
        path: path.to_path_buf(),
        location: f.line.map(Location::Line),
        message: f.message,
    };
    let model = parse(bytes).map_err(to_error)?;
    convert(&model).map_err(to_error)
}

// ------------------------------------------------------------------------------------------------------------
// Errors

/// A hard error: the file is malformed (at a line, where one applies).
#[derive(Debug)]
struct Fail {
    line: Option<usize>,
    message: String,
}

fn fail_at(line: usize, message: impl Into<String>) -> Fail {
    Fail {
        line: Some(line),
        message: message.into(),
    }
}

type R<T> = Result<T, Fail>;

/// Why a bound could not be turned into a trimming loop: the file is malformed (an error), or the geometry is
/// beyond what the reader handles (a warning; the face is kept untrimmed).
#[derive(Debug)]
enum TrimError {
    Hard(Fail),
    Soft(String),
}

impl From<Fail> for TrimError {
    fn from(f: Fail) -> Self {
        TrimError::Hard(f)
    }
}

fn soft<T>(message: impl Into<String>) -> Result<T, TrimError> {
    Err(TrimError::Soft(message.into()))
}

// ------------------------------------------------------------------------------------------------------------
// The exchange structure

/// One parameter of an entity record.
#[derive(Clone, Debug, PartialEq)]
enum Param {
    /// `$`
    Null,
    /// `*`
    Derived,
    Int(i64),
    Real(f64),
    Str(String),
    /// `.NAME.`, upper-cased
    Enum(String),
    Binary,
    /// `#n`
    Ref(u64),
    List(Vec<Param>),
    /// `NAME(value)`, e.g. LENGTH_MEASURE(1.0)
    Typed(String, Box<Param>),
}

/// `NAME(parameters)`.
#[derive(Clone, Debug, PartialEq)]
struct Record {
    name: String,
    params: Vec<Param>,
}

/// `#id = NAME(...);` (one record) or `#id = (A(...) B(...));` (a complex instance).
#[derive(Clone, Debug, PartialEq)]
struct Instance {
    id: u64,
    /// The line of `#id`.
    line: usize,
    records: Vec<Record>,
    complex: bool,
}

impl Instance {
    fn record(&self, name: &str) -> Option<&Record> {
        self.records.iter().find(|r| r.name == name)
    }

    /// The record of a simple instance.
    fn simple(&self) -> Option<&Record> {
        (!self.complex).then(|| self.records.first()).flatten()
    }

    /// "#12 CIRCLE" or "#12 (BOUNDED_SURFACE B_SPLINE_SURFACE ...)".
    fn label(&self) -> String {
        if self.complex {
            let names: Vec<&str> = self.records.iter().map(|r| r.name.as_str()).collect();
            format!("#{} ({})", self.id, names.join(" "))
        } else {
            format!("#{} {}", self.id, self.records.first().map_or("", |r| r.name.as_str()))
        }
    }
}

/// The data sections' instances in file order, indexed by id.
struct Model {
    instances: Vec<Instance>,
    index: HashMap<u64, usize>,
}

impl Model {
    /// The instance `id`, which `from` refers to as its `what`.
    fn get(&self, id: u64, from: &Instance, what: &str) -> R<&Instance> {
        match self.index.get(&id) {
            Some(&i) => Ok(&self.instances[i]),
            None => Err(fail_at(
                from.line,
                format!(
                    "{}: {what} refers to #{id}, which the file does not define",
                    from.label()
                ),
            )),
        }
    }
}

// ------------------------------------------------------------------------------------------------------------
// Tokenizer

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    /// A keyword, upper-cased; `!NAME` for user-defined ones. Includes ISO-10303-21 and END-ISO-10303-21.
    Kw(String),
    Inst(u64),
    Int(i64),
    Real(f64),
    Str(String),
    Enum(String),
    Binary,
    Dollar,
    Star,
    LParen,
    RParen,
    Comma,
    Semi,
    Eq,
    Eof,
}

fn describe(tok: &Tok) -> String {
    match tok {
        Tok::Kw(k) => k.clone(),
        Tok::Inst(n) => format!("#{n}"),
        Tok::Int(i) => i.to_string(),
        Tok::Real(r) => r.to_string(),
        Tok::Str(s) => format!("the string {}", quote(s)),
        Tok::Enum(e) => format!(".{e}."),
        Tok::Binary => "a binary value".into(),
        Tok::Dollar => "'$'".into(),
        Tok::Star => "'*'".into(),
        Tok::LParen => "'('".into(),
        Tok::RParen => "')'".into(),
        Tok::Comma => "','".into(),
        Tok::Semi => "';'".into(),
        Tok::Eq => "'='".into(),
        Tok::Eof => "the end of the file".into(),
    }
}

/// A string for a message: quoted, escaped, shortened.
fn quote(s: &str) -> String {
    let short: String = s.chars().take(40).collect();
    let more = if short.len() < s.len() { "..." } else { "" };
    format!("'{}{more}'", short.escape_default())
}

struct Lexer<'a> {
    s: &'a [u8],
    pos: usize,
    line: usize,
}

fn is_keyword_start(b: u8) -> bool {
    b.is_ascii_alphabetic() || b == b'_'
}

fn is_keyword_char(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_' || b == b'-'
}

impl<'a> Lexer<'a> {
    fn at(&self, k: usize) -> Option<u8> {
        self.s.get(self.pos + k).copied()
    }

    /// Skips white space and comments, counting lines.
    fn skip_blank(&mut self) -> R<()> {
        loop {
            match self.at(0) {
                Some(b'\n') => {
                    self.line += 1;
                    self.pos += 1;
                }
                Some(b) if b.is_ascii_whitespace() => self.pos += 1,
                Some(b'/') if self.at(1) == Some(b'*') => {
                    let start = self.line;
                    self.pos += 2;
                    loop {
                        match self.at(0) {
                            None => return Err(fail_at(start, "a comment /* is never closed by */")),
                            Some(b'*') if self.at(1) == Some(b'/') => {
                                self.pos += 2;
                                break;
                            }
                            Some(b) => {
                                self.line += usize::from(b == b'\n');
                                self.pos += 1;
                            }
                        }
                    }
                }
                _ => return Ok(()),
            }
        }
    }

    /// The next token and its line.
    fn next(&mut self) -> R<(Tok, usize)> {
        self.skip_blank()?;
        let line = self.line;
        let Some(b) = self.at(0) else {
            // The end of the file is on its last line, not on the empty one after a final newline.
            let last = if self.s.last() == Some(&b'\n') {
                line.saturating_sub(1).max(1)
            } else {
                line
            };
            return Ok((Tok::Eof, last));
        };
        let single = |t: Tok| Ok((t, line));
        match b {
            b'(' | b')' | b',' | b';' | b'=' | b'$' | b'*' => {
                self.pos += 1;
                single(match b {
                    b'(' => Tok::LParen,
                    b')' => Tok::RParen,
                    b',' => Tok::Comma,
                    b';' => Tok::Semi,
                    b'=' => Tok::Eq,
                    b'$' => Tok::Dollar,
                    _ => Tok::Star,
                })
            }
            b'#' => {
                self.pos += 1;
                let start = self.pos;
                while self.at(0).is_some_and(|b| b.is_ascii_digit()) {
                    self.pos += 1;
                }
                if self.pos == start {
                    return Err(fail_at(
                        line,
                        if self.at(0).is_some_and(is_keyword_start) {
                            "constant instance names (#NAME) are not supported; expected #number"
                        } else {
                            "'#' must be followed by an instance number"
                        },
                    ));
                }
                let digits = &self.s[start..self.pos];
                let id = std::str::from_utf8(digits).ok().and_then(|d| d.parse::<u64>().ok());
                match id {
                    Some(id) => single(Tok::Inst(id)),
                    None => Err(fail_at(
                        line,
                        format!("instance number #{} is too large", digits.escape_ascii()),
                    )),
                }
            }
            b'\'' => Ok((Tok::Str(self.string(line)?), line)),
            b'"' => {
                self.pos += 1;
                while self.at(0).is_some_and(|b| b.is_ascii_hexdigit()) {
                    self.pos += 1;
                }
                if self.at(0) != Some(b'"') {
                    return Err(fail_at(line, "a binary value \"... is not closed by '\"'"));
                }
                self.pos += 1;
                single(Tok::Binary)
            }
            b'.' if self.at(1).is_some_and(is_keyword_start) => {
                self.pos += 1;
                let start = self.pos;
                while self.at(0).is_some_and(|b| b.is_ascii_alphanumeric() || b == b'_') {
                    self.pos += 1;
                }
                let name = String::from_utf8_lossy(&self.s[start..self.pos]).to_ascii_uppercase();
                if self.at(0) != Some(b'.') {
                    return Err(fail_at(line, format!("the enumeration .{name} is not closed by '.'")));
                }
                self.pos += 1;
                single(Tok::Enum(name))
            }
            b'0'..=b'9' | b'+' | b'-' | b'.' => Ok((self.number(line)?, line)),
            b if is_keyword_start(b) || b == b'!' => {
                let start = self.pos;
                self.pos += 1;
                while self.at(0).is_some_and(is_keyword_char) {
                    self.pos += 1;
                }
                let word = String::from_utf8_lossy(&self.s[start..self.pos]).to_ascii_uppercase();
                single(Tok::Kw(word))
            }
            b'@' | b'&' => Err(fail_at(
                line,
                format!(
                    "'{}': value instances and scopes (ISO 10303-21 edition 3) are not supported",
                    b as char
                ),
            )),
            _ => Err(fail_at(line, format!("unexpected character '{}'", [b].escape_ascii()))),
        }
    }

    /// `'...'`, with `''` for a quote and the \\, \X\hh, \X2\...\X0\, \X4\...\X0\ and \S\c escapes decoded.
    fn string(&mut self, line: usize) -> R<String> {
        self.pos += 1;
        let mut out: Vec<u8> = Vec::new();
        loop {
            let Some(b) = self.at(0) else {
                return Err(fail_at(line, "a string beginning here is never closed by '"));
            };
            match b {
                b'\'' if self.at(1) == Some(b'\'') => {
                    out.push(b'\'');
                    self.pos += 2;
                }
                b'\'' => {
                    self.pos += 1;
                    return Ok(String::from_utf8_lossy(&out).into_owned());
                }
                b'\n' | b'\r' => {
                    // Writers wrap long strings; the line breaks are not part of the value.
                    self.line += usize::from(b == b'\n');
                    self.pos += 1;
                }
                b'\\' => self.escape(&mut out),
                _ => {
                    out.push(b);
                    self.pos += 1;
                }
            }
        }
    }

    fn escape(&mut self, out: &mut Vec<u8>) {
        let rest = &self.s[self.pos..];
        let hex = |bytes: &[u8]| {
            std::str::from_utf8(bytes)
                .ok()
                .and_then(|h| u32::from_str_radix(h, 16).ok())
        };
        let push = |out: &mut Vec<u8>, c: Option<char>| {
            let mut buf = [0u8; 4];
            out.extend_from_slice(c.unwrap_or('\u{fffd}').encode_utf8(&mut buf).as_bytes());
        };
        if rest.starts_with(b"\\\\") {
            out.push(b'\\');
            self.pos += 2;
        } else if rest.starts_with(b"\\X\\") && rest.len() >= 5 && hex(&rest[3..5]).is_some() {
            push(out, hex(&rest[3..5]).and_then(char::from_u32));
            self.pos += 5;
        } else if rest.starts_with(b"\\X2\\") || rest.starts_with(b"\\X4\\") {
            let width = if rest[2] == b'2' { 4 } else { 8 };
            let mut p = 4;
            let mut units: Vec<u16> = Vec::new();
            while p + width <= rest.len() && rest[p..p + width].iter().all(u8::is_ascii_hexdigit) {
                let v = hex(&rest[p..p + width]).unwrap_or(0xfffd);
                if width == 4 {
                    units.push(v as u16);
                } else {
                    push(out, char::from_u32(v));
                }
                p += width;
            }
            out.extend_from_slice(String::from_utf16_lossy(&units).as_bytes());
            if rest[p..].starts_with(b"\\X0\\") {
                p += 4;
            }
            self.pos += p;
        } else if rest.starts_with(b"\\S\\") && rest.len() >= 4 && rest[3] != b'\'' {
            push(out, char::from_u32(u32::from(rest[3]) + 128));
            self.pos += 4;
        } else if rest.starts_with(b"\\P") && rest.get(3) == Some(&b'\\') {
            self.pos += 4;
        } else {
            out.push(b'\\');
            self.pos += 1;
        }
    }

    /// `[+-]digits[.digits][E[+-]digits]`: an integer, or a real when it has a point or an exponent.
    fn number(&mut self, line: usize) -> R<Tok> {
        let start = self.pos;
        if matches!(self.at(0), Some(b'+' | b'-')) {
            self.pos += 1;
        }
        let mut digits = 0;
        let mut count_digits = |lx: &mut Self| {
            while lx.at(0).is_some_and(|b| b.is_ascii_digit()) {
                lx.pos += 1;
                digits += 1;
            }
        };
        count_digits(self);
        let mut real = false;
        if self.at(0) == Some(b'.') {
            real = true;
            self.pos += 1;
            count_digits(self);
        }
        let mut exponent_ok = true;
        if matches!(self.at(0), Some(b'e' | b'E')) {
            real = true;
            self.pos += 1;
            if matches!(self.at(0), Some(b'+' | b'-')) {
                self.pos += 1;
            }
            exponent_ok = self.at(0).is_some_and(|b| b.is_ascii_digit());
            while self.at(0).is_some_and(|b| b.is_ascii_digit()) {
                self.pos += 1;
            }
        }
        let text = String::from_utf8_lossy(&self.s[start..self.pos]).into_owned();
        if digits == 0 || !exponent_ok {
            return Err(fail_at(line, format!("malformed number \"{text}\"")));
        }
        if real {
            match text.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(Tok::Real(v)),
                _ => Err(fail_at(line, format!("the number {text} is not finite"))),
            }
        } else {
            text.parse::<i64>()
                .map(Tok::Int)
                .map_err(|_| fail_at(line, format!("the integer {text} is too large")))
        }
    }
}

// ------------------------------------------------------------------------------------------------------------
// Parser

/// Lists nest at most this deep (real files use 3); deeper input is refused rather than recursed into.
const MAX_DEPTH: usize = 32;

struct Parser<'a> {
    lx: Lexer<'a>,
    ahead: Option<(Tok, usize)>,
    /// The instance being parsed, for messages: (id, line).
    current: Option<(u64, usize)>,
}

impl<'a> Parser<'a> {
    fn bump(&mut self) -> R<(Tok, usize)> {
        match self.ahead.take() {
            Some(t) => Ok(t),
            None => self.lx.next(),
        }
    }

    fn peek(&mut self) -> R<&Tok> {
        if self.ahead.is_none() {
            self.ahead = Some(self.lx.next()?);
        }
        Ok(match &self.ahead {
            Some((t, _)) => t,
            None => &Tok::Eof,
        })
    }

    /// An error at `line`, naming the instance being parsed.
    fn error(&self, line: usize, message: impl Into<String>) -> Fail {
        let message = message.into();
        match self.current {
            Some((id, start)) if start != line => fail_at(line, format!("in #{id} (line {start}): {message}")),
            Some((id, _)) => fail_at(line, format!("in #{id}: {message}")),
            None => fail_at(line, message),
        }
    }

    fn unexpected(&self, tok: &Tok, line: usize, wanted: &str) -> Fail {
        let truncated = if *tok == Tok::Eof {
            " (is the file truncated?)"
        } else {
            ""
        };
        self.error(line, format!("expected {wanted}, found {}{truncated}", describe(tok)))
    }

    fn expect(&mut self, want: Tok, wanted: &str) -> R<()> {
        let (tok, line) = self.bump()?;
        if tok == want {
            Ok(())
        } else {
            Err(self.unexpected(&tok, line, wanted))
        }
    }

    fn keyword(&mut self, wanted: &str) -> R<(String, usize)> {
        match self.bump()? {
            (Tok::Kw(k), line) => Ok((k, line)),
            (tok, line) => Err(self.unexpected(&tok, line, wanted)),
        }
    }

    /// `(p, p, ...)` after a record's keyword.
    fn arguments(&mut self, name: &str) -> R<Vec<Param>> {
        self.expect(Tok::LParen, &format!("'(' after {name}"))?;
        self.list_rest(1, name)
    }

    /// The rest of a list whose '(' was read.
    fn list_rest(&mut self, depth: usize, name: &str) -> R<Vec<Param>> {
        let mut items = Vec::new();
        if *self.peek()? == Tok::RParen {
            self.bump()?;
            return Ok(items);
        }
        loop {
            items.push(self.param(depth, name)?);
            match self.bump()? {
                (Tok::Comma, _) => {}
                (Tok::RParen, _) => return Ok(items),
                (tok, line) => {
                    return Err(self.unexpected(&tok, line, &format!("',' or ')' in the parameters of {name}")))
                }
            }
        }
    }

    fn param(&mut self, depth: usize, name: &str) -> R<Param> {
        let (tok, line) = self.bump()?;
        Ok(match tok {
            Tok::LParen => {
                if depth >= MAX_DEPTH {
                    return Err(self.error(line, format!("lists nest deeper than {MAX_DEPTH} levels")));
                }
                Param::List(self.list_rest(depth + 1, name)?)
            }
            Tok::Kw(k) => {
                if *self.peek()? != Tok::LParen {
                    let what = if matches!(k.as_str(), "NAN" | "INF" | "INFINITY") {
                        format!("{k} is not a number: STEP parameters must be finite")
                    } else {
                        format!("expected '(' after the type name {k}")
                    };
                    return Err(self.error(line, what));
                }
                if depth >= MAX_DEPTH {
                    return Err(self.error(line, format!("parameters nest deeper than {MAX_DEPTH} levels")));
                }
                self.bump()?;
                let inner = self.param(depth + 1, &k)?;
                self.expect(Tok::RParen, &format!("')' closing the typed parameter {k}(...)"))?;
                Param::Typed(k, Box::new(inner))
            }
            Tok::Inst(n) => Param::Ref(n),
            Tok::Int(i) => Param::Int(i),
            Tok::Real(r) => Param::Real(r),
            Tok::Str(s) => Param::Str(s),
            Tok::Enum(e) => Param::Enum(e),
            Tok::Binary => Param::Binary,
            Tok::Dollar => Param::Null,
            Tok::Star => Param::Derived,
            tok => return Err(self.unexpected(&tok, line, &format!("a parameter of {name}"))),
        })
    }

    /// `#id = NAME(...);` or `#id = (A(...) B(...));`, the `#id` read.
    fn instance(&mut self, id: u64, line: usize) -> R<Instance> {
        self.current = Some((id, line));
        self.expect(Tok::Eq, &format!("'=' after #{id}"))?;
        let (tok, tline) = self.bump()?;
        let (records, complex) = match tok {
            Tok::Kw(name) => {
                let params = self.arguments(&name)?;
                (vec![Record { name, params }], false)
            }
            Tok::LParen => {
                let mut records = Vec::new();
                loop {
                    match self.bump()? {
                        (Tok::Kw(name), _) => {
                            let params = self.arguments(&name)?;
                            records.push(Record { name, params });
                        }
                        (Tok::RParen, l) if records.is_empty() => {
                            return Err(self.error(l, "a complex instance () must hold at least one record"))
                        }
                        (Tok::RParen, _) => break,
                        (tok, l) => {
                            return Err(self.unexpected(&tok, l, "an entity name or ')' in a complex instance"))
                        }
                    }
                }
                (records, true)
            }
            tok => return Err(self.unexpected(&tok, tline, &format!("an entity name after #{id} =",))),
        };
        self.expect(Tok::Semi, &format!("';' ending #{id}"))?;
        self.current = None;
        Ok(Instance {
            id,
            line,
            records,
            complex,
        })
    }
}

/// Parses the exchange structure: header (checked for syntax only), data sections (instances kept).
fn parse(bytes: &[u8]) -> R<Model> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let mut p = Parser {
        lx: Lexer {
            s: bytes,
            pos: 0,
            line: 1,
        },
        ahead: None,
        current: None,
    };
    match p.bump()? {
        (Tok::Kw(k), _) if k == "ISO-10303-21" => {}
        (Tok::Eof, _) => return Err(fail_at(1, "the file is empty")),
        (tok, line) => {
            return Err(fail_at(
                line,
                format!(
                    "not a STEP file: it must begin with ISO-10303-21; but begins with {}",
                    describe(&tok)
                ),
            ))
        }
    }
    p.expect(Tok::Semi, "';' after ISO-10303-21")?;
    let (k, line) = p.keyword("HEADER")?;
    if k != "HEADER" {
        return Err(fail_at(line, format!("expected HEADER; found {k}")));
    }
    p.expect(Tok::Semi, "';' after HEADER")?;
    loop {
        let (k, _) = p.keyword("a header entity or ENDSEC")?;
        if k == "ENDSEC" {
            p.expect(Tok::Semi, "';' after ENDSEC")?;
            break;
        }
        p.arguments(&k)?;
        p.expect(Tok::Semi, &format!("';' after the header entity {k}"))?;
    }
    let mut instances: Vec<Instance> = Vec::new();
    let mut index: HashMap<u64, usize> = HashMap::new();
    let mut data_sections = 0;
    loop {
        let (k, line) = p.keyword("DATA, or END-ISO-10303-21")?;
        match k.as_str() {
            "END-ISO-10303-21" => {
                p.expect(Tok::Semi, "';' after END-ISO-10303-21")?;
                break;
            }
            "DATA" => {
                data_sections += 1;
                if *p.peek()? == Tok::LParen {
                    p.arguments("DATA")?;
                }
                p.expect(Tok::Semi, "';' after DATA")?;
                loop {
                    match p.bump()? {
                        (Tok::Inst(id), line) => {
                            let inst = p.instance(id, line)?;
                            if let Some(&first) = index.get(&id) {
                                let first_line = instances[first].line;
                                return Err(fail_at(
                                    line,
                                    format!("#{id} is defined twice (first on line {first_line})"),
                                ));
                            }
                            index.insert(id, instances.len());
                            instances.push(inst);
                        }
                        (Tok::Kw(k), _) if k == "ENDSEC" => {
                            p.expect(Tok::Semi, "';' after ENDSEC")?;
                            break;
                        }
                        (tok, line) => return Err(p.unexpected(&tok, line, "an entity instance #n = ... or ENDSEC")),
                    }
                }
            }
            "ANCHOR" | "REFERENCE" | "SIGNATURE" => {
                return Err(fail_at(
                    line,
                    format!("the {k} section (ISO 10303-21 edition 3) is not supported"),
                ))
            }
            _ => return Err(fail_at(line, format!("expected DATA or END-ISO-10303-21, found {k}"))),
        }
    }
    if data_sections == 0 {
        return Err(fail_at(p.lx.line, "the file has no DATA section"));
    }
    Ok(Model { instances, index })
}

// ------------------------------------------------------------------------------------------------------------
// Reading parameters

fn describe_param(p: &Param) -> String {
    match p {
        Param::Null => "$".into(),
        Param::Derived => "*".into(),
        Param::Int(i) => i.to_string(),
        Param::Real(r) => r.to_string(),
        Param::Str(s) => quote(s),
        Param::Enum(e) => format!(".{e}."),
        Param::Binary => "a binary value".into(),
        Param::Ref(n) => format!("#{n}"),
        Param::List(l) => format!("a list of {}", l.len()),
        Param::Typed(n, _) => format!("{n}(...)"),
    }
}

/// The attributes of one record of an instance, from `off` on (1 skips the name of a simple instance).
#[derive(Clone, Copy)]
struct Args<'a> {
    inst: &'a Instance,
    rec: &'a Record,
    off: usize,
}

impl<'a> Args<'a> {
    fn new(inst: &'a Instance, rec: &'a Record, off: usize) -> Self {
        Args { inst, rec, off }
    }

    fn err(&self, message: impl std::fmt::Display) -> Fail {
        let label = if self.inst.complex {
            format!("#{} ({} of a complex instance)", self.inst.id, self.rec.name)
        } else {
            format!("#{} {}", self.inst.id, self.rec.name)
        };
        fail_at(self.inst.line, format!("{label}: {message}"))
    }

    fn get(&self, i: usize, what: &str) -> R<&'a Param> {
        self.rec.params.get(self.off + i).ok_or_else(|| {
            self.err(format_args!(
                "{what} (parameter {}) is missing: the record has {} parameters",
                self.off + i + 1,
                self.rec.params.len()
            ))
        })
    }

    fn wrong(&self, i: usize, what: &str, expected: &str, found: &Param) -> Fail {
        self.err(format_args!(
            "{what} (parameter {}) must be {expected}, found {}",
            self.off + i + 1,
            describe_param(found)
        ))
    }

    fn real(&self, i: usize, what: &str) -> R<f64> {
        let p = self.get(i, what)?;
        as_real(p).ok_or_else(|| self.wrong(i, what, "a number", p))
    }

    fn int(&self, i: usize, what: &str) -> R<i64> {
        let p = self.get(i, what)?;
        as_int(p).ok_or_else(|| self.wrong(i, what, "an integer", p))
    }

    fn reference(&self, i: usize, what: &str) -> R<u64> {
        match self.get(i, what)? {
            Param::Ref(n) => Ok(*n),
            p => Err(self.wrong(i, what, "a reference #n", p)),
        }
    }

    fn opt_reference(&self, i: usize, what: &str) -> R<Option<u64>> {
        match self.get(i, what)? {
            Param::Ref(n) => Ok(Some(*n)),
            Param::Null => Ok(None),
            p => Err(self.wrong(i, what, "a reference #n or $", p)),
        }
    }

    fn list(&self, i: usize, what: &str) -> R<&'a [Param]> {
        match self.get(i, what)? {
            Param::List(l) => Ok(l),
            p => Err(self.wrong(i, what, "a list (...)", p)),
        }
    }

    fn boolean(&self, i: usize, what: &str) -> R<bool> {
        match self.get(i, what)? {
            Param::Enum(e) if e == "T" => Ok(true),
            Param::Enum(e) if e == "F" => Ok(false),
            p => Err(self.wrong(i, what, ".T. or .F.", p)),
        }
    }

    /// The references of a list attribute.
    fn refs(&self, i: usize, what: &str) -> R<Vec<u64>> {
        self.list(i, what)?
            .iter()
            .map(|p| match p {
                Param::Ref(n) => Ok(*n),
                p => Err(self.wrong(i, what, "a list of references #n", p)),
            })
            .collect()
    }

    /// A list of numbers.
    fn reals(&self, i: usize, what: &str) -> R<Vec<f64>> {
        self.list(i, what)?
            .iter()
            .map(|p| as_real(p).ok_or_else(|| self.wrong(i, what, "a list of numbers", p)))
            .collect()
    }
}

fn as_real(p: &Param) -> Option<f64> {
    match p {
        Param::Real(r) => Some(*r),
        Param::Int(i) => Some(*i as f64),
        Param::Typed(_, inner) => as_real(inner),
        _ => None,
    }
}

/// An integer; also an integral real such as 3., which some writers emit.
fn as_int(p: &Param) -> Option<i64> {
    match p {
        Param::Int(i) => Some(*i),
        Param::Real(r) if r.fract() == 0.0 && r.abs() < 9.0e15 => Some(*r as i64),
        Param::Typed(_, inner) => as_int(inner),
        _ => None,
    }
}

/// The args of a simple instance of type `name` (after its name attribute), or an error saying what it is.
fn simple_args<'a>(inst: &'a Instance, names: &[&str], what: &str) -> R<Args<'a>> {
    match inst.simple() {
        Some(rec) if names.contains(&rec.name.as_str()) => Ok(Args::new(inst, rec, 1)),
        _ => Err(fail_at(inst.line, format!("{} is not {what}", inst.label()))),
    }
}

// ------------------------------------------------------------------------------------------------------------
// Geometry entities

/// The highest B-spline degree read (real files stay below 10); higher ones are listed without geometry.
const MAX_DEGREE: usize = 25;
const NB: usize = MAX_DEGREE + 1;

impl Model {
    /// The instance `id` as one of the simple entity types `names`, which `from` refers to as its `what`.
    fn typed(&self, id: u64, from: &Instance, what: &str, names: &[&str]) -> R<Args<'_>> {
        let inst = self.get(id, from, what)?;
        match inst.simple() {
            Some(rec) if names.contains(&rec.name.as_str()) => Ok(Args::new(inst, rec, 1)),
            _ => Err(fail_at(
                from.line,
                format!(
                    "{}: {what} #{id} is {}, expected {}",
                    from.label(),
                    inst.label(),
                    names.join(" or ")
                ),
            )),
        }
    }

    /// A CARTESIAN_POINT (two coordinates: z = 0).
    fn point(&self, id: u64, from: &Instance, what: &str) -> R<DVec3> {
        let a = self.typed(id, from, what, &["CARTESIAN_POINT"])?;
        let c = a.reals(0, "coordinates")?;
        match c[..] {
            [x, y, z] => Ok(DVec3::new(x, y, z)),
            [x, y] => Ok(DVec3::new(x, y, 0.0)),
            _ => Err(a.err(format_args!("has {} coordinates, expected 2 or 3", c.len()))),
        }
    }

    /// A DIRECTION, normalised.
    fn direction(&self, id: u64, from: &Instance, what: &str) -> R<DVec3> {
        let a = self.typed(id, from, what, &["DIRECTION"])?;
        let c = a.reals(0, "direction_ratios")?;
        let d = match c[..] {
            [x, y, z] => DVec3::new(x, y, z),
            [x, y] => DVec3::new(x, y, 0.0),
            _ => return Err(a.err(format_args!("has {} ratios, expected 2 or 3", c.len()))),
        };
        let n = d.length();
        if !(n > 0.0 && n.is_finite()) {
            return Err(a.err("the direction has zero length"));
        }
        Ok(d / n)
    }

    /// AXIS2_PLACEMENT_3D or _2D: origin and an orthonormal frame (x, y, z).
    fn placement(&self, id: u64, from: &Instance, what: &str) -> R<[DVec3; 4]> {
        let a = self.typed(id, from, what, &["AXIS2_PLACEMENT_3D", "AXIS2_PLACEMENT_2D"])?;
        let origin = self.point(a.reference(0, "location")?, a.inst, "location")?;
        let (z, xref) = if a.rec.name == "AXIS2_PLACEMENT_3D" {
            let z = match a.opt_reference(1, "axis")? {
                Some(r) => self.direction(r, a.inst, "axis")?,
                None => DVec3::Z,
            };
            let x = match a.opt_reference(2, "ref_direction")? {
                Some(r) => Some(self.direction(r, a.inst, "ref_direction")?),
                None => None,
            };
            (z, x)
        } else {
            let x = match a.opt_reference(1, "ref_direction")? {
                Some(r) => Some(self.direction(r, a.inst, "ref_direction")?),
                None => None,
            };
            (DVec3::Z, x)
        };
        let x = xref.map(|x| x - z * x.dot(z)).filter(|x| x.length() > 1e-9);
        let x = match x {
            Some(x) => x.normalize(),
            None => crate::geom::orthonormal_basis(z).0,
        };
        Ok([origin, x, z.cross(x), z])
    }

    /// The control points of a list of references.
    fn points(&self, a: &Args, refs: &[Param], what: &str) -> R<Vec<DVec3>> {
        refs.iter()
            .map(|p| match p {
                Param::Ref(id) => self.point(*id, a.inst, what),
                p => Err(a.err(format_args!(
                    "{what} must be a reference #n, found {}",
                    describe_param(p)
                ))),
            })
            .collect()
    }
}

/// Which records of an instance make up a B-spline curve or surface.
struct BSplineParts<'a> {
    /// degree(s), control points, form, closed, self_intersect.
    base: Args<'a>,
    knots: KnotForm<'a>,
    weights: Option<Args<'a>>,
    kind: &'static str,
}

#[derive(Clone, Copy)]
enum KnotForm<'a> {
    /// multiplicities and knots: (u, v) for surfaces at 0, 1 and 2, 3; a curve's at 0 and 1.
    Explicit(Args<'a>),
    Bezier,
    Uniform,
    QuasiUniform,
    Missing,
}

/// The B-spline parts of a surface (`surface`) or curve instance, or None if it is no B-spline.
fn bspline_parts(inst: &Instance, surface: bool) -> Option<BSplineParts<'_>> {
    let names: [&'static str; 6] = if surface {
        [
            "B_SPLINE_SURFACE",
            "B_SPLINE_SURFACE_WITH_KNOTS",
            "BEZIER_SURFACE",
            "UNIFORM_SURFACE",
            "QUASI_UNIFORM_SURFACE",
            "RATIONAL_B_SPLINE_SURFACE",
        ]
    } else {
        [
            "B_SPLINE_CURVE",
            "B_SPLINE_CURVE_WITH_KNOTS",
            "BEZIER_CURVE",
            "UNIFORM_CURVE",
            "QUASI_UNIFORM_CURVE",
            "RATIONAL_B_SPLINE_CURVE",
        ]
    };
    let base_len = if surface { 7 } else { 5 };
    if let Some(rec) = inst.simple() {
        let kind = names[1..5].iter().copied().find(|n| *n == rec.name)?;
        let knots = match kind {
            _ if kind == names[1] => KnotForm::Explicit(Args::new(inst, rec, 1 + base_len)),
            _ if kind == names[2] => KnotForm::Bezier,
            _ if kind == names[3] => KnotForm::Uniform,
            _ => KnotForm::QuasiUniform,
        };
        return Some(BSplineParts {
            base: Args::new(inst, rec, 1),
            knots,
            weights: None,
            kind,
        });
    }
    let base = Args::new(inst, inst.record(names[0])?, 0);
    let (kind, knots) = if let Some(r) = inst.record(names[1]) {
        (names[1], KnotForm::Explicit(Args::new(inst, r, 0)))
    } else if inst.record(names[2]).is_some() {
        (names[2], KnotForm::Bezier)
    } else if inst.record(names[3]).is_some() {
        (names[3], KnotForm::Uniform)
    } else if inst.record(names[4]).is_some() {
        (names[4], KnotForm::QuasiUniform)
    } else {
        (names[0], KnotForm::Missing)
    };
    let weights = inst.record(names[5]).map(|r| Args::new(inst, r, 0));
    Some(BSplineParts {
        base,
        knots,
        weights,
        kind,
    })
}

/// A degree attribute: at least 1; Ok(None) past [`MAX_DEGREE`].
fn degree(a: &Args, i: usize, what: &str) -> R<Option<usize>> {
    let d = a.int(i, what)?;
    if d < 1 {
        return Err(a.err(format_args!("{what} is {d}, it must be at least 1")));
    }
    Ok(usize::try_from(d).ok().filter(|&d| d <= MAX_DEGREE))
}

/// The full knot vector (count + degree + 1 knots) of one direction.
fn knot_vector(
    parts: &BSplineParts,
    which: usize,
    surface: bool,
    count: usize,
    degree: usize,
    dir: &str,
) -> R<Vec<f64>> {
    let need = count + degree + 1;
    let knots: Vec<f64> = match parts.knots {
        KnotForm::Explicit(a) => {
            let (mi, ki) = if surface { (which, which + 2) } else { (0, 1) };
            let mname = format!("{dir}multiplicities");
            let kname = format!("{dir}knots");
            let mults = a.list(mi, &mname)?;
            let values = a.reals(ki, &kname)?;
            if mults.len() != values.len() {
                return Err(a.err(format_args!(
                    "{mname} has {} entries but {kname} has {}",
                    mults.len(),
                    values.len()
                )));
            }
            let mut total = 0usize;
            let mut counts = Vec::with_capacity(mults.len());
            for m in mults {
                let m = as_int(m).ok_or_else(|| a.wrong(mi, &mname, "a list of integers", m))?;
                if m < 1 || m > degree as i64 + 1 {
                    return Err(a.err(format_args!(
                        "{mname}: a multiplicity of {m} is not between 1 and degree + 1 = {}",
                        degree + 1
                    )));
                }
                total += m as usize;
                counts.push(m as usize);
            }
            if total != need {
                return Err(a.err(format_args!(
                    "{mname} add up to {total}, but {count} control points of degree {degree} need {need} knots"
                )));
            }
            if let Some(w) = values.windows(2).find(|w| w[1] < w[0]) {
                return Err(a.err(format_args!("{kname} decrease ({} after {})", w[1], w[0])));
            }
            let mut out = Vec::with_capacity(need);
            for (&m, &k) in counts.iter().zip(&values) {
                out.extend(std::iter::repeat_n(k, m));
            }
            out
        }
        KnotForm::Bezier => {
            if (count - 1) % degree != 0 {
                return Err(parts.base.err(format_args!(
                    "a Bezier form of degree {degree} needs a multiple of {degree} plus one control points, \
                     found {count}{}",
                    if dir.is_empty() {
                        String::new()
                    } else {
                        format!(" in {}", &dir[..1])
                    }
                )));
            }
            let segments = (count - 1) / degree;
            let mut out = vec![0.0; degree + 1];
            for s in 1..segments {
                out.extend(std::iter::repeat_n(s as f64, degree));
            }
            out.extend(std::iter::repeat_n(segments as f64, degree + 1));
            out
        }
        KnotForm::Uniform => (0..need).map(|i| i as f64 - degree as f64).collect(),
        KnotForm::QuasiUniform => {
            let last = (count - degree) as f64;
            let mut out = vec![0.0; degree + 1];
            out.extend((1..count - degree).map(|i| i as f64));
            out.extend(std::iter::repeat_n(last, degree + 1));
            out
        }
        KnotForm::Missing => {
            return Err(parts
                .base
                .err("the B-spline has no knots (no WITH_KNOTS, BEZIER, UNIFORM or QUASI_UNIFORM record)"))
        }
    };
    if !(knots[degree] < knots[count]) {
        return Err(parts.base.err(format_args!(
            "the {dir}knots span no parameter range ({} to {})",
            knots[degree], knots[count]
        )));
    }
    Ok(knots)
}

/// A B-spline curve (2D curves with z = 0).
#[derive(Clone, Debug)]
struct Spline {
    degree: usize,
    knots: Vec<f64>,
    ctrl: Vec<DVec3>,
    weights: Option<Vec<f64>>,
    /// Set when the curve closes on itself: evaluation wraps the parameter.
    period: Option<f64>,
}

/// An edge curve.
#[derive(Clone, Debug)]
enum Curve {
    /// origin + t * dir
    Line {
        origin: DVec3,
        dir: DVec3,
    },
    /// center + a cos t x + b sin t y (a circle: a = b)
    Conic {
        center: DVec3,
        x: DVec3,
        y: DVec3,
        a: f64,
        b: f64,
    },
    Spline(Spline),
    /// Vertex i at t = i.
    Polyline(Vec<DVec3>),
}

/// What a face's surface is.
enum SurfaceOut {
    Nurbs(NurbsSurface, String),
    /// A B-spline beyond the reader (the kind and why).
    Unsupported(String, String),
    /// Another kind of surface, listed by name.
    Other(String),
}

/// Record names that do not tell what a complex instance is.
const GENERIC: [&str; 8] = [
    "REPRESENTATION_ITEM",
    "GEOMETRIC_REPRESENTATION_ITEM",
    "SURFACE",
    "BOUNDED_SURFACE",
    "CURVE",
    "BOUNDED_CURVE",
    "TOPOLOGICAL_REPRESENTATION_ITEM",
    "FACE",
];

fn kind_name(inst: &Instance) -> String {
    if let Some(r) = inst.simple() {
        return r.name.clone();
    }
    let names: Vec<&str> = inst
        .records
        .iter()
        .map(|r| r.name.as_str())
        .filter(|n| !GENERIC.contains(n))
        .collect();
    if names.is_empty() {
        inst.records
            .iter()
            .map(|r| r.name.as_str())
            .collect::<Vec<_>>()
            .join("+")
    } else {
        names.join("+")
    }
}

impl Model {
    /// The surface a face lies on.
    fn surface(&self, id: u64, face: &Instance) -> R<SurfaceOut> {
        let inst = self.get(id, face, "face_geometry")?;
        let Some(parts) = bspline_parts(inst, true) else {
            let kind = kind_name(inst);
            if kind.contains("SURFACE") || kind.contains("PLANE") {
                return Ok(SurfaceOut::Other(kind));
            }
            return Err(fail_at(
                face.line,
                format!(
                    "{}: face_geometry #{id} is {}, not a surface",
                    face.label(),
                    inst.label()
                ),
            ));
        };
        let kind = if parts.weights.is_some() {
            format!("{} (rational)", parts.kind)
        } else {
            parts.kind.to_string()
        };
        let a = parts.base;
        let (Some(du), Some(dv)) = (degree(&a, 0, "u_degree")?, degree(&a, 1, "v_degree")?) else {
            let why = format!("its degree exceeds {MAX_DEGREE}, the highest this reader evaluates");
            return Ok(SurfaceOut::Unsupported(kind, why));
        };
        let rows = a.list(2, "control_points_list")?;
        fn grid<'p>(a: &Args, rows: &'p [Param], what: &str) -> R<Vec<&'p [Param]>> {
            let mut out = Vec::with_capacity(rows.len());
            for (i, r) in rows.iter().enumerate() {
                match r {
                    Param::List(l) => out.push(&l[..]),
                    p => {
                        return Err(a.err(format_args!(
                            "{what}: row {} must be a list, found {}",
                            i + 1,
                            describe_param(p)
                        )))
                    }
                }
            }
            if let Some((i, r)) = out.iter().enumerate().find(|(_, r)| r.len() != out[0].len()) {
                return Err(a.err(format_args!(
                    "{what}: row {} has {} entries but row 1 has {}",
                    i + 1,
                    r.len(),
                    out[0].len()
                )));
            }
            Ok(out)
        }
        let rows = grid(&a, rows, "control_points_list")?;
        let count_u = rows.len();
        let count_v = rows.first().map_or(0, |r| r.len());
        if count_u < du + 1 || count_v < dv + 1 {
            return Err(a.err(format_args!(
                "{count_u} x {count_v} control points are too few for degrees {du} x {dv}"
            )));
        }
        let mut ctrl = Vec::with_capacity(count_u * count_v);
        for r in &rows {
            ctrl.extend(self.points(&a, r, "a control point")?);
        }
        let knots_u = knot_vector(&parts, 0, true, count_u, du, "u_")?;
        let knots_v = knot_vector(&parts, 1, true, count_v, dv, "v_")?;
        let weights = match parts.weights {
            None => None,
            Some(w) => {
                let wrows = grid(&w, w.list(0, "weights_data")?, "weights_data")?;
                if wrows.len() != count_u || wrows.first().map_or(0, |r| r.len()) != count_v {
                    return Err(w.err(format_args!(
                        "weights_data is {} x {} but there are {count_u} x {count_v} control points",
                        wrows.len(),
                        wrows.first().map_or(0, |r| r.len())
                    )));
                }
                let mut out = Vec::with_capacity(count_u * count_v);
                for r in wrows {
                    for p in r {
                        match as_real(p) {
                            Some(x) if x > 0.0 => out.push(x),
                            _ => {
                                return Err(w.err(format_args!(
                                    "weights_data: the weight {} is not a positive number",
                                    describe_param(p)
                                )))
                            }
                        }
                    }
                }
                Some(out)
            }
        };
        Ok(SurfaceOut::Nurbs(
            NurbsSurface {
                degree_u: du,
                degree_v: dv,
                count_u,
                count_v,
                knots_u,
                knots_v,
                ctrl,
                weights,
            },
            kind,
        ))
    }

    /// An edge curve; `depth` bounds chains of references (TRIMMED_CURVE, SURFACE_CURVE).
    fn curve(&self, id: u64, from: &Instance, what: &str, depth: usize) -> Result<Curve, TrimError> {
        let inst = self.get(id, from, what)?;
        if depth > 8 {
            return Err(fail_at(
                inst.line,
                format!("{}: curves refer to curves too deeply (a cycle?)", inst.label()),
            )
            .into());
        }
        if let Some(parts) = bspline_parts(inst, false) {
            return self.spline(&parts);
        }
        let Some(rec) = inst.simple() else {
            return soft(format!("edge curve {} is not supported", inst.label()));
        };
        let a = Args::new(inst, rec, 1);
        Ok(match rec.name.as_str() {
            "LINE" => {
                let origin = self.point(a.reference(0, "pnt")?, inst, "pnt")?;
                let v = self.typed(a.reference(1, "dir")?, inst, "dir", &["VECTOR"])?;
                let d = self.direction(v.reference(0, "orientation")?, v.inst, "orientation")?;
                let m = v.real(1, "magnitude")?;
                if !(m > 0.0) {
                    return Err(v.err(format_args!("the magnitude {m} is not positive")).into());
                }
                Curve::Line { origin, dir: d * m }
            }
            "CIRCLE" | "ELLIPSE" => {
                let [center, x, y, _] = self.placement(a.reference(0, "position")?, inst, "position")?;
                let (ra, rb) = if rec.name == "CIRCLE" {
                    let r = a.real(1, "radius")?;
                    (r, r)
                } else {
                    (a.real(1, "semi_axis_1")?, a.real(2, "semi_axis_2")?)
                };
                if !(ra > 0.0 && rb > 0.0) {
                    return Err(a.err(format_args!("the radius {} is not positive", ra.min(rb))).into());
                }
                Curve::Conic {
                    center,
                    x,
                    y,
                    a: ra,
                    b: rb,
                }
            }
            "POLYLINE" => {
                let pts = self.points(&a, a.list(0, "points")?, "a point")?;
                if pts.len() < 2 {
                    return Err(a.err("a polyline needs at least 2 points").into());
                }
                Curve::Polyline(pts)
            }
            "TRIMMED_CURVE" => self.curve(a.reference(0, "basis_curve")?, inst, "basis_curve", depth + 1)?,
            "SURFACE_CURVE" | "SEAM_CURVE" | "INTERSECTION_CURVE" => {
                self.curve(a.reference(0, "curve_3d")?, inst, "curve_3d", depth + 1)?
            }
            _ => return soft(format!("edge curve {} is not supported", inst.label())),
        })
    }

    fn spline(&self, parts: &BSplineParts) -> Result<Curve, TrimError> {
        let a = parts.base;
        let Some(degree) = degree(&a, 0, "degree")? else {
            return soft(format!(
                "{}: degree above {MAX_DEGREE} is not supported",
                a.inst.label()
            ));
        };
        let ctrl = self.points(&a, a.list(1, "control_points_list")?, "a control point")?;
        let count = ctrl.len();
        if count < degree + 1 {
            return Err(a
                .err(format_args!("{count} control points are too few for degree {degree}"))
                .into());
        }
        let knots = knot_vector(parts, 0, false, count, degree, "")?;
        let weights = match parts.weights {
            None => None,
            Some(w) => {
                let ws = w.reals(0, "weights_data")?;
                if ws.len() != count {
                    return Err(w
                        .err(format_args!("{} weights for {count} control points", ws.len()))
                        .into());
                }
                if let Some(x) = ws.iter().find(|x| !(**x > 0.0)) {
                    return Err(w.err(format_args!("the weight {x} is not positive")).into());
                }
                Some(ws)
            }
        };
        let mut s = Spline {
            degree,
            knots,
            ctrl,
            weights,
            period: None,
        };
        let (lo, hi) = s.range();
        let size = bbox_diagonal(&s.ctrl);
        if s.point(lo).distance(s.point(hi)) <= 1e-7 * size {
            s.period = Some(hi - lo);
        }
        Ok(Curve::Spline(s))
    }
}

fn bbox_diagonal(points: &[DVec3]) -> f64 {
    let lo = points.iter().fold(DVec3::splat(f64::INFINITY), |a, p| a.min(*p));
    let hi = points.iter().fold(DVec3::splat(f64::NEG_INFINITY), |a, p| a.max(*p));
    let d = (hi - lo).length();
    if d.is_finite() {
        d
    } else {
        0.0
    }
}

// ------------------------------------------------------------------------------------------------------------
// Evaluation (private: enough for projecting edges; the surface type's own methods are for its users)

/// The span i (degree <= i < count) with knots[i] <= t < knots[i + 1], t clamped to the domain.
fn find_span(knots: &[f64], p: usize, count: usize, t: f64) -> usize {
    let (lo, hi) = (knots[p], knots[count]);
    if !(t < hi) {
        let mut s = count - 1;
        while s > p && !(knots[s] < knots[s + 1]) {
            s -= 1;
        }
        return s;
    }
    let t = t.max(lo);
    let (mut a, mut b) = (p, count);
    while b - a > 1 {
        let m = (a + b) / 2;
        if t < knots[m] {
            b = m;
        } else {
            a = m;
        }
    }
    a
}

/// The p + 1 non-zero basis functions at t of the span (Piegl and Tiller, A2.2).
fn basis(knots: &[f64], p: usize, span: usize, t: f64, n: &mut [f64; NB]) {
    let mut left = [0.0; NB];
    let mut right = [0.0; NB];
    n[0] = 1.0;
    for j in 1..=p {
        left[j] = t - knots[span + 1 - j];
        right[j] = knots[span + j] - t;
        let mut saved = 0.0;
        for r in 0..j {
            let den = right[r + 1] + left[j - r];
            let tmp = if den != 0.0 { n[r] / den } else { 0.0 };
            n[r] = saved + right[r + 1] * tmp;
            saved = left[j - r] * tmp;
        }
        n[j] = saved;
    }
}

/// Basis functions and their first derivatives.
fn basis_d1(knots: &[f64], p: usize, span: usize, t: f64, n: &mut [f64; NB], d: &mut [f64; NB]) {
    basis(knots, p, span, t, n);
    let mut low = [0.0; NB];
    basis(knots, p - 1, span, t, &mut low);
    for j in 0..=p {
        let i = span - p + j;
        let mut v = 0.0;
        if j >= 1 {
            let den = knots[i + p] - knots[i];
            if den > 0.0 {
                v += low[j - 1] / den;
            }
        }
        if j < p {
            let den = knots[i + p + 1] - knots[i + 1];
            if den > 0.0 {
                v -= low[j] / den;
            }
        }
        d[j] = p as f64 * v;
    }
}

impl Spline {
    fn range(&self) -> (f64, f64) {
        (self.knots[self.degree], self.knots[self.ctrl.len()])
    }

    fn point(&self, t: f64) -> DVec3 {
        let (lo, hi) = self.range();
        let t = match self.period {
            Some(per) => lo + (t - lo).rem_euclid(per),
            None => t,
        }
        .clamp(lo, hi);
        let p = self.degree;
        let span = find_span(&self.knots, p, self.ctrl.len(), t);
        let mut n = [0.0; NB];
        basis(&self.knots, p, span, t, &mut n);
        let (mut acc, mut w) = (DVec3::ZERO, 0.0);
        for j in 0..=p {
            let k = span - p + j;
            let wk = self.weights.as_ref().map_or(1.0, |ws| ws[k]) * n[j];
            acc += self.ctrl[k] * wk;
            w += wk;
        }
        if w != 0.0 {
            acc / w
        } else {
            acc
        }
    }
}

/// A face's surface prepared for evaluation and projection.
struct Surf<'a> {
    s: &'a NurbsSurface,
    lo: [f64; 2],
    hi: [f64; 2],
    /// Whether the surface closes on itself along u (index 0) or v (index 1): a seam.
    closed: [bool; 2],
    /// The diagonal of the control net's bounding box: the scale of tolerances.
    size: f64,
    grid: Option<Grid>,
}

struct Grid {
    uv: Vec<[f64; 2]>,
    p: Vec<DVec3>,
}

impl<'a> Surf<'a> {
    fn new(s: &'a NurbsSurface) -> Self {
        let lo = [s.knots_u[s.degree_u], s.knots_v[s.degree_v]];
        let hi = [s.knots_u[s.count_u], s.knots_v[s.count_v]];
        let size = bbox_diagonal(&s.ctrl).max(1e-300);
        let mut surf = Surf {
            s,
            lo,
            hi,
            closed: [false; 2],
            size,
            grid: None,
        };
        for d in 0..2 {
            let e = 1 - d;
            surf.closed[d] = (0..=8).all(|k| {
                let f = surf.lo[e] + (surf.hi[e] - surf.lo[e]) * k as f64 / 8.0;
                let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
                (a[d], b[d], a[e], b[e]) = (surf.lo[d], surf.hi[d], f, f);
                surf.eval(a).distance(surf.eval(b)) <= 1e-6 * size
            });
        }
        surf
    }

    fn period(&self, d: usize) -> f64 {
        self.hi[d] - self.lo[d]
    }

    /// The parameter inside the domain: wrapped along closed directions, clamped along open ones.
    fn wrap(&self, uv: [f64; 2]) -> [f64; 2] {
        let mut out = uv;
        for d in 0..2 {
            if self.closed[d] {
                out[d] = self.lo[d] + (uv[d] - self.lo[d]).rem_euclid(self.period(d));
            }
            out[d] = out[d].clamp(self.lo[d], self.hi[d]);
        }
        out
    }

    /// Where an iteration may go: anywhere (within two periods) along closed directions, inside the domain
    /// along open ones.
    fn constrain(&self, uv: [f64; 2]) -> [f64; 2] {
        let mut out = uv;
        for d in 0..2 {
            let (lo, hi) = if self.closed[d] {
                let p = self.period(d);
                (self.lo[d] - 2.0 * p, self.hi[d] + 2.0 * p)
            } else {
                (self.lo[d], self.hi[d])
            };
            out[d] = if out[d].is_nan() { lo } else { out[d].clamp(lo, hi) };
        }
        out
    }

    fn eval(&self, uv: [f64; 2]) -> DVec3 {
        self.eval_d1(uv).0
    }

    /// S, S_u, S_v.
    fn eval_d1(&self, uv: [f64; 2]) -> (DVec3, DVec3, DVec3) {
        let s = self.s;
        let [u, v] = self.wrap(uv);
        let (pu, pv) = (s.degree_u, s.degree_v);
        let su = find_span(&s.knots_u, pu, s.count_u, u);
        let sv = find_span(&s.knots_v, pv, s.count_v, v);
        let (mut nu, mut du, mut nv, mut dv) = ([0.0; NB], [0.0; NB], [0.0; NB], [0.0; NB]);
        basis_d1(&s.knots_u, pu, su, u, &mut nu, &mut du);
        basis_d1(&s.knots_v, pv, sv, v, &mut nv, &mut dv);
        let (mut a, mut au, mut av) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
        let (mut w, mut wu, mut wv) = (0.0, 0.0, 0.0);
        for i in 0..=pu {
            let row = (su - pu + i) * s.count_v;
            for j in 0..=pv {
                let k = row + sv - pv + j;
                let wk = s.weights.as_ref().map_or(1.0, |ws| ws[k]);
                let p = s.ctrl[k] * wk;
                let (b, bu, bv) = (nu[i] * nv[j], du[i] * nv[j], nu[i] * dv[j]);
                a += p * b;
                au += p * bu;
                av += p * bv;
                w += wk * b;
                wu += wk * bu;
                wv += wk * bv;
            }
        }
        if w == 0.0 {
            return (a, au, av);
        }
        let p = a / w;
        (p, (au - p * wu) / w, (av - p * wv) / w)
    }

    /// The closest point to x near `start` (damped Gauss-Newton): its (u, v), unwrapped along closed
    /// directions, and its distance.
    fn project(&self, x: DVec3, start: [f64; 2]) -> ([f64; 2], f64) {
        let mut uv = self.constrain(start);
        let (mut p, mut su, mut sv) = self.eval_d1(uv);
        let mut f = (p - x).length_squared();
        let mut lambda = 1e-6;
        let step_tol = 1e-14 * (self.period(0) + self.period(1));
        for _ in 0..60 {
            if f <= (1e-13 * self.size).powi(2) {
                break;
            }
            let r = p - x;
            let (a, b, c) = (su.dot(su), su.dot(sv), sv.dot(sv));
            let (g0, g1) = (su.dot(r), sv.dot(r));
            let damp = lambda * a.max(c).max(1e-300);
            let (a2, c2) = (a + damp, c + damp);
            let det = a2 * c2 - b * b;
            if !(det > 0.0) || !det.is_finite() {
                lambda *= 10.0;
                if lambda > 1e10 {
                    break;
                }
                continue;
            }
            let du = -(c2 * g0 - b * g1) / det;
            let dv = -(a2 * g1 - b * g0) / det;
            let cand = self.constrain([uv[0] + du, uv[1] + dv]);
            let (pc, suc, svc) = self.eval_d1(cand);
            let fc = (pc - x).length_squared();
            if fc < f {
                let step = (cand[0] - uv[0]).abs() + (cand[1] - uv[1]).abs();
                (uv, p, su, sv, f) = (cand, pc, suc, svc, fc);
                lambda = (lambda * 0.1).max(1e-12);
                if step <= step_tol {
                    break;
                }
            } else {
                lambda *= 10.0;
                if lambda > 1e10 {
                    break;
                }
            }
        }
        (uv, f.sqrt())
    }

    /// The closest point to x over the whole surface: the best of Gauss-Newton runs from the nearest points
    /// of a coarse grid.
    fn project_global(&mut self, x: DVec3) -> ([f64; 2], f64) {
        if self.grid.is_none() {
            let s = self.s;
            let nu = ((s.count_u - s.degree_u) * 4 + 1).clamp(9, 81);
            let nv = ((s.count_v - s.degree_v) * 4 + 1).clamp(9, 81);
            let mut grid = Grid {
                uv: Vec::with_capacity(nu * nv),
                p: Vec::with_capacity(nu * nv),
            };
            for i in 0..nu {
                for j in 0..nv {
                    let uv = [
                        self.lo[0] + self.period(0) * i as f64 / (nu - 1) as f64,
                        self.lo[1] + self.period(1) * j as f64 / (nv - 1) as f64,
                    ];
                    grid.uv.push(uv);
                    grid.p.push(self.eval(uv));
                }
            }
            self.grid = Some(grid);
        }
        let Some(grid) = &self.grid else {
            return (self.lo, f64::INFINITY);
        };
        let mut best: [(f64, usize); 4] = [(f64::INFINITY, 0); 4];
        for (k, p) in grid.p.iter().enumerate() {
            let d = p.distance_squared(x);
            if d < best[3].0 {
                best[3] = (d, k);
                best.sort_by(|a, b| a.0.total_cmp(&b.0));
            }
        }
        let mut out = (self.lo, f64::INFINITY);
        for &(d, k) in &best {
            if d.is_finite() {
                let r = self.project(x, grid.uv[k]);
                if r.1 < out.1 {
                    out = r;
                }
            }
        }
        out
    }
}

impl Curve {
    /// The period of a closed curve (its parameter wraps).
    fn period(&self) -> Option<f64> {
        match self {
            Curve::Conic { .. } => Some(TAU),
            Curve::Spline(s) => s.period,
            Curve::Polyline(p) => {
                let closed = p.len() > 2 && p[0].distance(p[p.len() - 1]) <= 1e-9 * bbox_diagonal(p);
                closed.then(|| (p.len() - 1) as f64)
            }
            Curve::Line { .. } => None,
        }
    }

    fn point(&self, t: f64) -> DVec3 {
        match self {
            Curve::Line { origin, dir } => *origin + *dir * t,
            Curve::Conic { center, x, y, a, b } => *center + *x * (a * t.cos()) + *y * (b * t.sin()),
            Curve::Spline(s) => s.point(t),
            Curve::Polyline(p) => {
                let n = (p.len() - 1) as f64;
                let t = match self.period() {
                    Some(per) => t.rem_euclid(per),
                    None => t.clamp(0.0, n),
                };
                let i = (t.floor().max(0.0) as usize).min(p.len() - 2);
                let f = (t - i as f64).clamp(0.0, 1.0);
                p[i].lerp(p[i + 1], f)
            }
        }
    }

    /// The parameter of the curve's point closest to x; at a closed curve's seam, its start, unless
    /// `prefer_end`.
    fn param_of(&self, x: DVec3, prefer_end: bool) -> f64 {
        match self {
            Curve::Line { origin, dir } => (x - *origin).dot(*dir) / dir.length_squared(),
            Curve::Conic {
                center,
                x: ex,
                y: ey,
                a,
                b,
            } => {
                let r = x - *center;
                (r.dot(*ey) / b).atan2(r.dot(*ex) / a).rem_euclid(TAU)
            }
            Curve::Polyline(p) => {
                let mut best = (f64::INFINITY, 0.0);
                for (i, w) in p.windows(2).enumerate() {
                    let e = w[1] - w[0];
                    let s = if e.length_squared() > 0.0 {
                        ((x - w[0]).dot(e) / e.length_squared()).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let d = w[0].lerp(w[1], s).distance_squared(x);
                    if d < best.0 || (prefer_end && d <= best.0) {
                        best = (d, i as f64 + s);
                    }
                }
                best.1
            }
            Curve::Spline(s) => {
                let (lo, hi) = s.range();
                let tol = 1e-9 * bbox_diagonal(&s.ctrl);
                let (dlo, dhi) = (s.point(lo).distance(x), s.point(hi).distance(x));
                if dhi <= tol && (prefer_end || dlo > tol) {
                    return hi;
                }
                if dlo <= tol {
                    return lo;
                }
                let spans = s.knots.windows(2).filter(|w| w[1] > w[0]).count();
                let n = (spans * 8 * s.degree).clamp(32, 4096);
                let at = |k: usize| lo + (hi - lo) * k as f64 / n as f64;
                let (mut best, mut kbest) = (f64::INFINITY, 0);
                for k in 0..=n {
                    let d = s.point(at(k)).distance_squared(x);
                    if d < best {
                        (best, kbest) = (d, k);
                    }
                }
                let (mut a, mut b) = (at(kbest.saturating_sub(1)), at((kbest + 1).min(n)));
                let g = 0.5 * (5f64.sqrt() - 1.0);
                let f = |t: f64| s.point(t).distance_squared(x);
                let (mut m1, mut m2) = (b - g * (b - a), a + g * (b - a));
                let (mut f1, mut f2) = (f(m1), f(m2));
                for _ in 0..80 {
                    if b - a <= 1e-15 * (hi - lo) {
                        break;
                    }
                    if f1 < f2 {
                        b = m2;
                        (m2, f2) = (m1, f1);
                        m1 = b - g * (b - a);
                        f1 = f(m1);
                    } else {
                        a = m1;
                        (m1, f1) = (m2, f2);
                        m2 = a + g * (b - a);
                        f2 = f(m2);
                    }
                }
                0.5 * (a + b)
            }
        }
    }

    /// Parameters from t0 to t1 (either way) that sample the curve well enough to start from: every knot or
    /// polyline vertex between, and a few points per piece.
    fn initial_params(&self, t0: f64, t1: f64) -> Vec<f64> {
        let (a, b) = (t0.min(t1), t0.max(t1));
        let mut breaks = vec![a, b];
        let per_piece = match self {
            Curve::Line { .. } => {
                breaks.extend((1..4).map(|k| a + (b - a) * k as f64 / 4.0));
                1
            }
            Curve::Conic { .. } => {
                let n = ((b - a) / (TAU / 32.0)).ceil().clamp(2.0, 64.0) as usize;
                breaks.extend((1..n).map(|k| a + (b - a) * k as f64 / n as f64));
                1
            }
            Curve::Polyline(p) => {
                let first = a.ceil();
                let n = ((b - first).floor().max(0.0) as usize).min(4 * p.len() + 4);
                breaks.extend((0..=n).map(|k| first + k as f64).filter(|&t| t > a && t < b));
                1
            }
            Curve::Spline(s) => {
                let (lo, hi) = s.range();
                let shifts: Vec<f64> = match s.period {
                    Some(per) => (-2..=2).map(|k| k as f64 * per).collect(),
                    None => vec![0.0],
                };
                for sh in shifts {
                    for w in s.knots.windows(2) {
                        let k = w[1] + sh;
                        if w[1] > w[0] && w[1] > lo && w[1] < hi && k > a && k < b {
                            breaks.push(k);
                        }
                    }
                }
                (2 * s.degree).clamp(2, 16)
            }
        };
        breaks.sort_by(f64::total_cmp);
        breaks.dedup_by(|x, y| (*x - *y).abs() <= 1e-14 * (1.0 + y.abs()));
        let mut out = Vec::with_capacity(breaks.len() * per_piece + 1);
        for w in breaks.windows(2).take(4096) {
            for k in 0..per_piece {
                out.push(w[0] + (w[1] - w[0]) * k as f64 / per_piece as f64);
            }
        }
        out.push(b);
        if t1 < t0 {
            out.reverse();
        }
        out
    }
}

// ------------------------------------------------------------------------------------------------------------
// Trimming loops

/// An edge sample may lie this far (times the surface's size) from the surface.
const ON_SURFACE: f64 = 2e-3;
/// The (u, v) polyline of a loop, mapped to 3D, follows its edges this closely (times the surface's size).
const CHORD: f64 = 1e-4;
/// At most this many points in one loop.
const MAX_LOOP_POINTS: usize = 50_000;

/// A closed polyline in unwrapped (u, v), and how many periods it goes around each closed direction.
struct RawLoop {
    pts: Vec<[f64; 2]>,
    wraps: [i64; 2],
}

/// Where the (u, v) of an edge's samples come from.
enum Source<'c> {
    /// Projecting the 3D curve onto the surface.
    Project(&'c Curve),
    /// A PCURVE: the (u, v) curve itself.
    Pcurve(&'c Curve),
}

struct Trimmer<'m, 's> {
    m: &'m Model,
    surf: Surf<'s>,
    /// The face's surface entity, to find PCURVEs on it.
    surface_id: u64,
}

fn signed_area(pts: &[[f64; 2]]) -> f64 {
    let n = pts.len();
    (0..n)
        .map(|i| {
            let (a, b) = (pts[i], pts[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        * 0.5
}

impl<'m, 's> Trimmer<'m, 's> {
    fn tol(&self) -> f64 {
        ON_SURFACE * self.surf.size
    }

    /// Shifts uv by whole periods along closed directions to be nearest to `near`.
    fn unwrap_near(&self, mut uv: [f64; 2], near: [f64; 2]) -> [f64; 2] {
        for d in 0..2 {
            if self.surf.closed[d] {
                let p = self.surf.period(d);
                uv[d] += ((near[d] - uv[d]) / p).round() * p;
            }
        }
        uv
    }

    /// The (u, v) of the surface point closest to x, near `hint` if given (else anywhere).
    fn project(&mut self, x: DVec3, hint: Option<[f64; 2]>) -> Result<[f64; 2], TrimError> {
        if let Some(h) = hint {
            let (uv, d) = self.surf.project(x, h);
            if d <= self.tol() {
                return Ok(uv);
            }
        }
        let (uv, d) = self.surf.project_global(x);
        if !(d <= self.tol()) {
            return soft(format!(
                "the edge point ({:.6}, {:.6}, {:.6}) is {:.3e} from the surface (more than {:.1e})",
                x.x,
                x.y,
                x.z,
                d,
                self.tol()
            ));
        }
        Ok(match hint {
            Some(h) => self.unwrap_near(uv, h),
            None => uv,
        })
    }

    fn target(&self, src: &Source, t: f64) -> DVec3 {
        match src {
            Source::Project(c) => c.point(t),
            Source::Pcurve(c) => {
                let p = c.point(t);
                self.surf.eval([p.x, p.y])
            }
        }
    }

    fn uv(&mut self, src: &Source, t: f64, hint: Option<[f64; 2]>) -> Result<[f64; 2], TrimError> {
        match src {
            Source::Project(c) => self.project(c.point(t), hint),
            Source::Pcurve(c) => {
                let p = c.point(t);
                if !(p.x.is_finite() && p.y.is_finite()) {
                    return soft("the PCURVE leaves the parameter domain");
                }
                Ok([p.x, p.y])
            }
        }
    }

    /// Appends the (u, v) samples of a curve from t0 to t1, splitting segments until the polyline follows the
    /// curve; `out` holds the previous samples of the loop (its last one is the hint for the first).
    fn sample(
        &mut self,
        src: &Source,
        curve: &Curve,
        t0: f64,
        t1: f64,
        out: &mut Vec<[f64; 2]>,
    ) -> Result<(), TrimError> {
        let ts = curve.initial_params(t0, t1);
        let mut prev: Option<(f64, [f64; 2])> = None;
        for &t in &ts {
            let hint = prev.map(|p| p.1).or(out.last().copied());
            let uv = self.uv(src, t, hint)?;
            match prev {
                None => push_uv(out, uv),
                Some((tp, uvp)) => self.refine(src, (tp, uvp), (t, uv), 0, out)?,
            }
            prev = Some((t, uv));
        }
        Ok(())
    }

    fn refine(
        &mut self,
        src: &Source,
        a: (f64, [f64; 2]),
        b: (f64, [f64; 2]),
        depth: usize,
        out: &mut Vec<[f64; 2]>,
    ) -> Result<(), TrimError> {
        if depth < 12 && out.len() < MAX_LOOP_POINTS {
            let tm = 0.5 * (a.0 + b.0);
            let mid = [0.5 * (a.1[0] + b.1[0]), 0.5 * (a.1[1] + b.1[1])];
            let target = self.target(src, tm);
            if !(self.surf.eval(mid).distance(target) <= CHORD * self.surf.size) {
                let uvm = self.uv(src, tm, Some(mid))?;
                self.refine(src, a, (tm, uvm), depth + 1, out)?;
                return self.refine(src, (tm, uvm), b, depth + 1, out);
            }
        }
        push_uv(out, b.1);
        Ok(())
    }

    /// The (u, v) curve of an edge on this face, if its geometry is a SURFACE_CURVE with one PCURVE here.
    fn pcurve(&self, geom: &Instance) -> Result<Option<Curve>, TrimError> {
        let Some(rec) = geom.simple() else {
            return Ok(None);
        };
        if rec.name != "SURFACE_CURVE" || self.surf.closed.iter().any(|&c| c) {
            return Ok(None);
        }
        let a = Args::new(geom, rec, 1);
        let mut found = Vec::new();
        for id in a.refs(1, "associated_geometry")? {
            let g = self.m.get(id, geom, "associated_geometry")?;
            if let Some(prec) = g.simple().filter(|r| r.name == "PCURVE") {
                let pa = Args::new(g, prec, 1);
                if pa.reference(0, "basis_surface")? == self.surface_id {
                    found.push((g, pa.reference(1, "reference_to_curve")?));
                }
            }
        }
        let [(g, rep)] = found[..] else {
            return Ok(None);
        };
        let d = self
            .m
            .typed(rep, g, "reference_to_curve", &["DEFINITIONAL_REPRESENTATION"])?;
        let items = d.refs(0, "items")?;
        let Some(&item) = items.first() else {
            return Err(d.err("items is empty").into());
        };
        Ok(Some(self.m.curve(item, d.inst, "an item", 0)?))
    }

    /// One EDGE_LOOP or POLY_LOOP as a closed polyline in unwrapped (u, v).
    fn edge_loop(&mut self, lp: &Instance, orientation: bool) -> Result<RawLoop, TrimError> {
        let a = simple_args(lp, &["EDGE_LOOP", "POLY_LOOP"], "an EDGE_LOOP or POLY_LOOP")
            .map_err(|_| TrimError::Soft(format!("{} is not supported as a bound", lp.label())))?;
        let mut out: Vec<[f64; 2]> = Vec::new();
        let tol = self.tol();
        let mut first_3d: Option<DVec3> = None;
        let mut last_3d: Option<DVec3> = None;
        if a.rec.name == "POLY_LOOP" {
            let mut pts = self.m.points(&a, a.list(0, "polygon")?, "a polygon point")?;
            if pts.len() < 3 {
                return Err(a.err("a POLY_LOOP needs at least 3 points").into());
            }
            if !orientation {
                pts.reverse();
            }
            for i in 0..pts.len() {
                let (p, q) = (pts[i], pts[(i + 1) % pts.len()]);
                let line = Curve::Line { origin: p, dir: q - p };
                self.sample(&Source::Project(&line), &line, 0.0, 1.0, &mut out)?;
            }
            first_3d = pts.first().copied();
            last_3d = first_3d;
        } else {
            let mut uses = Vec::new();
            for oe in a.refs(0, "edge_list")? {
                uses.push(self.edge_use(oe, lp)?);
            }
            if !orientation {
                uses.reverse();
                for u in &mut uses {
                    u.1 = !u.1;
                }
            }
            for (edge, forward) in uses {
                let ea = Args::new(
                    edge,
                    edge.records.first().ok_or_else(|| fail_at(edge.line, "empty"))?,
                    1,
                );
                let vertex = |i: usize, what: &str| -> R<DVec3> {
                    let v = self.m.typed(ea.reference(i, what)?, edge, what, &["VERTEX_POINT"])?;
                    self.m
                        .point(v.reference(0, "vertex_geometry")?, v.inst, "vertex_geometry")
                };
                let (vs, ve) = (vertex(0, "edge_start")?, vertex(1, "edge_end")?);
                let geom_id = ea.reference(2, "edge_geometry")?;
                let same_sense = ea.boolean(3, "same_sense")?;
                let (va, vb) = if forward { (vs, ve) } else { (ve, vs) };
                let increasing = forward == same_sense;
                if let Some(l) = last_3d {
                    if !(l.distance(va) <= tol) {
                        return soft(format!(
                            "the loop {} is not closed: edge #{} does not start where the edge before it ends",
                            lp.label(),
                            edge.id
                        ));
                    }
                }
                first_3d.get_or_insert(va);
                last_3d = Some(vb);
                let c3 = self.m.curve(geom_id, edge, "edge_geometry", 0)?;
                let geom = self.m.get(geom_id, edge, "edge_geometry")?;
                let pc = self.pcurve(geom)?;
                let (curve, src) = match &pc {
                    Some(pc) => (pc, Source::Pcurve(pc)),
                    None => (&c3, Source::Project(&c3)),
                };
                let (ta, tb) = match &pc {
                    None => {
                        let ta = c3.param_of(va, !increasing);
                        let tb = c3.param_of(vb, increasing);
                        for (t, v) in [(ta, va), (tb, vb)] {
                            if !(c3.point(t).distance(v) <= tol) {
                                return soft(format!(
                                    "edge #{}: a vertex is {:.3e} from the edge's curve",
                                    edge.id,
                                    c3.point(t).distance(v)
                                ));
                            }
                        }
                        (ta, tb)
                    }
                    Some(pc) => {
                        let ua = self.project(va, out.last().copied())?;
                        let ub = self.project(vb, Some(ua))?;
                        let at = |uv: [f64; 2], end: bool| pc.param_of(DVec3::new(uv[0], uv[1], 0.0), end);
                        (at(ua, !increasing), at(ub, increasing))
                    }
                };
                let (ta, tb) = match curve.period() {
                    Some(per) => {
                        let eps = 1e-9 * per;
                        if increasing && tb <= ta + eps {
                            (ta, tb + per)
                        } else if !increasing && tb >= ta - eps {
                            (ta, tb - per)
                        } else {
                            (ta, tb)
                        }
                    }
                    None => {
                        if !((tb - ta).abs() > 0.0) {
                            return soft(format!(
                                "edge #{} is degenerate: both ends are at the same point",
                                edge.id
                            ));
                        }
                        (ta, tb)
                    }
                };
                self.sample(&src, curve, ta, tb, &mut out)?;
            }
        }
        if let (Some(f), Some(l)) = (first_3d, last_3d) {
            if !(f.distance(l) <= tol) {
                return soft(format!(
                    "the loop {} is not closed: its last edge ends away from its start",
                    lp.label()
                ));
            }
        }
        let (Some(&first), Some(&last)) = (out.first(), out.last()) else {
            return soft(format!("the loop {} has no edges", lp.label()));
        };
        let mut wraps = [0i64; 2];
        for d in 0..2 {
            if self.surf.closed[d] {
                let w = ((last[d] - first[d]) / self.surf.period(d)).round();
                if w.abs() > 4.0 || !w.is_finite() {
                    return soft(format!("the loop {} winds around the surface {w} times", lp.label()));
                }
                wraps[d] = w as i64;
            }
        }
        if wraps == [0, 0] && out.len() > 1 {
            let scale = self.surf.period(0) + self.surf.period(1);
            if (last[0] - first[0]).abs() + (last[1] - first[1]).abs() <= 1e-12 * scale {
                out.pop();
            }
        } else if wraps != [0, 0] {
            out.pop();
        }
        Ok(RawLoop { pts: out, wraps })
    }

    /// The EDGE_CURVE an ORIENTED_EDGE uses, and whether it goes along the edge (start to end).
    fn edge_use(&self, id: u64, lp: &Instance) -> R<(&'m Instance, bool)> {
        let mut inst = self.m.get(id, lp, "edge_list")?;
        let mut forward = true;
        for _ in 0..8 {
            match inst.simple().map(|r| r.name.as_str()) {
                Some("EDGE_CURVE") => return Ok((inst, forward)),
                Some("ORIENTED_EDGE") => {
                    let a = simple_args(inst, &["ORIENTED_EDGE"], "an ORIENTED_EDGE")?;
                    let element = a.reference(2, "edge_element")?;
                    forward ^= !a.boolean(3, "orientation")?;
                    inst = self.m.get(element, inst, "edge_element")?;
                }
                _ => {
                    return Err(fail_at(
                        lp.line,
                        format!(
                            "{}: the edge {} is not an ORIENTED_EDGE or EDGE_CURVE",
                            lp.label(),
                            inst.label()
                        ),
                    ))
                }
            }
        }
        Err(fail_at(
            inst.line,
            format!("{}: oriented edges nest too deeply (a cycle?)", inst.label()),
        ))
    }

    /// A loop that does not wind around the surface, in the domain: shifted by whole periods along closed
    /// directions, and where it straddles a seam, clipped into two pieces (one at each side of the seam; even-odd
    /// over all loops they bound the same region). Pieces of no area are dropped.
    fn split_into_domain(&self, pts: Vec<[f64; 2]>) -> Vec<Vec<[f64; 2]>> {
        let mut pieces = vec![pts];
        for d in 0..2 {
            if !self.surf.closed[d] {
                continue;
            }
            let (lo, hi, p) = (self.surf.lo[d], self.surf.hi[d], self.surf.period(d));
            let mut next = Vec::new();
            for mut piece in pieces {
                let min = piece.iter().map(|q| q[d]).fold(f64::INFINITY, f64::min);
                let k = ((lo - 1e-9 * p - min) / p).ceil();
                for q in &mut piece {
                    q[d] += k * p;
                }
                let max = piece.iter().map(|q| q[d]).fold(f64::NEG_INFINITY, f64::max);
                if max <= hi + 1e-6 * p {
                    next.push(piece);
                    continue;
                }
                let shifted: Vec<[f64; 2]> = piece
                    .iter()
                    .map(|q| if d == 0 { [q[0] - p, q[1]] } else { [q[0], q[1] - p] })
                    .collect();
                for part in [&piece, &shifted] {
                    let clipped = clip_half(&clip_half(part, d, lo, true), d, hi, false);
                    next.push(clipped);
                }
            }
            pieces = next;
        }
        let domain_area = self.surf.period(0) * self.surf.period(1);
        pieces
            .into_iter()
            .map(|p| self.clamp_to_domain(p))
            .filter(|p| p.len() >= 3 && signed_area(p).abs() > 1e-9 * domain_area)
            .collect()
    }

    /// A loop that goes once around closed direction d (sense s = +-1), cut at the seam: a path from one side
    /// of the domain to the other.
    fn cut_at_seam(&self, pts: &[[f64; 2]], d: usize, s: i64) -> Option<Vec<[f64; 2]>> {
        let (lo, hi, per) = (self.surf.lo[d], self.surf.hi[d], self.surf.period(d));
        let sf = s as f64;
        let n = pts.len();
        let at = |i: usize| {
            let mut q = pts[i % n];
            q[d] += (i / n) as f64 * sf * per;
            q
        };
        let v0 = pts.first()?[d];
        let c = if s > 0 {
            lo + ((v0 - lo) / per).ceil() * per
        } else {
            lo + ((v0 - lo) / per).floor() * per
        };
        // Progress along the sense of the loop.
        let prog = |q: [f64; 2]| sf * q[d];
        let (c0, c1) = (sf * c, sf * (c + sf * per));
        let lerp = |a: [f64; 2], b: [f64; 2], level: f64| {
            let (pa, pb) = (prog(a), prog(b));
            let f = if pb != pa {
                ((level - pa) / (pb - pa)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f]
        };
        let mut out = Vec::new();
        let mut started = false;
        for i in 0..2 * n {
            let (a, b) = (at(i), at(i + 1));
            if !started {
                if prog(b) >= c0 {
                    started = true;
                    out.push(lerp(a, b, c0));
                } else {
                    continue;
                }
            }
            if prog(b) >= c1 {
                out.push(lerp(a, b, c1));
                let shift = if s > 0 { lo - c } else { hi - c };
                for q in &mut out {
                    q[d] += shift;
                }
                return Some(self.clamp_to_domain(out));
            }
            out.push(b);
        }
        None
    }

    fn clamp_to_domain(&self, mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
        for q in &mut pts {
            for d in 0..2 {
                q[d] = q[d].clamp(self.surf.lo[d], self.surf.hi[d]);
            }
        }
        pts.dedup();
        pts
    }

    /// Joins the loops that wind once around a closed direction into one loop in the domain: two opposite
    /// ones (a band) side by side, a single one (a cap) with the side of the domain its interior lies on.
    fn join_wrapping(&self, loops: Vec<RawLoop>, same_sense: bool) -> Result<Vec<[f64; 2]>, String> {
        let dims: Vec<usize> = (0..2).filter(|&d| loops.iter().any(|l| l.wraps[d] != 0)).collect();
        let [d] = dims[..] else {
            return Err("loops wind around the surface in both directions".into());
        };
        let e = 1 - d;
        let mut paths = Vec::new();
        for l in &loops {
            let s = l.wraps[d];
            if s.abs() != 1 || l.wraps[e] != 0 {
                return Err(format!("a loop winds around the surface {s} times"));
            }
            let path = self
                .cut_at_seam(&l.pts, d, s)
                .ok_or("a loop could not be cut at the seam")?;
            paths.push((path, s));
        }
        match &paths[..] {
            [(a, sa), (b, sb)] if sa != sb => {
                let (a, b) = if *sa > 0 { (a, b) } else { (b, a) };
                Ok(a.iter().chain(b.iter()).copied().collect())
            }
            [(a, s)] => {
                // STEP: the face lies to the left of its loops seen from the face's normal; in (u, v) that is
                // the left when same_sense, the right otherwise.
                let left_is_low = (d == 1) == (*s > 0);
                let low = left_is_low == same_sense;
                let side = if low { self.surf.lo[e] } else { self.surf.hi[e] };
                let (start, end) = if *s > 0 {
                    (self.surf.lo[d], self.surf.hi[d])
                } else {
                    (self.surf.hi[d], self.surf.lo[d])
                };
                let mut out = a.clone();
                let mut corner = [0.0; 2];
                (corner[e], corner[d]) = (side, end);
                out.push(corner);
                (corner[e], corner[d]) = (side, start);
                out.push(corner);
                Ok(out)
            }
            _ => Err(format!(
                "{} loops wind around the closed surface; only a band (two opposite ones) or a cap (one) is handled",
                paths.len()
            )),
        }
    }
}

/// The part of a polygon with q[d] >= bound (`above`) or <= bound (Sutherland-Hodgman).
fn clip_half(pts: &[[f64; 2]], d: usize, bound: f64, above: bool) -> Vec<[f64; 2]> {
    let inside = |q: &[f64; 2]| if above { q[d] >= bound } else { q[d] <= bound };
    let n = pts.len();
    let mut out = Vec::with_capacity(n + 2);
    for i in 0..n {
        let (a, b) = (pts[i], pts[(i + 1) % n]);
        if inside(&a) {
            out.push(a);
        }
        if inside(&a) != inside(&b) {
            let f = (bound - a[d]) / (b[d] - a[d]);
            let mut q = [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f];
            q[d] = bound;
            out.push(q);
        }
    }
    out
}

fn push_uv(out: &mut Vec<[f64; 2]>, uv: [f64; 2]) {
    if out.last() != Some(&uv) {
        out.push(uv);
    }
}

/// The trimming loops of a face (outer, inner), or none (with a warning) where they cannot be built.
fn trim(
    m: &Model,
    face: &Instance,
    bounds: &[u64],
    surface: &NurbsSurface,
    surface_id: u64,
    same_sense: bool,
    warnings: &mut Vec<String>,
) -> R<(Vec<UvLoop>, Vec<UvLoop>)> {
    let mut t = Trimmer {
        m,
        surf: Surf::new(surface),
        surface_id,
    };
    let where_ = format!("face #{} (line {})", face.id, face.line);
    let mut built: Vec<(RawLoop, bool)> = Vec::new();
    let mut any_outer = false;
    let mut resolved = Vec::new();
    for &b in bounds {
        let ba = m.typed(b, face, "a bound", &["FACE_OUTER_BOUND", "FACE_BOUND"])?;
        let outer = ba.rec.name == "FACE_OUTER_BOUND";
        any_outer |= outer;
        let lp = m.get(ba.reference(0, "bound")?, ba.inst, "bound")?;
        resolved.push((b, outer, lp, ba.boolean(1, "orientation")?));
    }
    for (b, outer, lp, orientation) in resolved {
        if lp.simple().is_some_and(|r| r.name == "VERTEX_LOOP") {
            continue;
        }
        match t.edge_loop(lp, orientation) {
            Ok(l) => built.push((l, outer)),
            Err(TrimError::Hard(f)) => return Err(f),
            Err(TrimError::Soft(msg)) => {
                if outer || !any_outer {
                    warnings.push(format!("{where_}: bound #{b}: {msg}; the face is left untrimmed"));
                    return Ok((Vec::new(), Vec::new()));
                }
                warnings.push(format!(
                    "{where_}: bound #{b}: {msg}; the face is trimmed without this hole"
                ));
            }
        }
    }
    let (wrapping, plain): (Vec<_>, Vec<_>) = built.into_iter().partition(|(l, _)| l.wraps != [0, 0]);
    let extent = |l: &[[f64; 2]]| {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for q in l {
            for d in 0..2 {
                lo[d] = lo[d].min(q[d]);
                hi[d] = hi[d].max(q[d]);
            }
        }
        (hi[0] - lo[0]) * (hi[1] - lo[1])
    };
    let untrimmed = |warnings: &mut Vec<String>, msg: &str| {
        warnings.push(format!("{where_}: {msg}; the face is left untrimmed"));
        Ok((Vec::new(), Vec::new()))
    };
    // (points, outer, which bound): a loop split at a seam gives several pieces of one bound.
    let mut loops: Vec<(Vec<[f64; 2]>, bool, usize)> = Vec::new();
    let mut extents = Vec::new();
    for (k, (l, outer)) in plain.into_iter().enumerate() {
        extents.push(extent(&l.pts));
        let pieces = t.split_into_domain(l.pts);
        if pieces.is_empty() {
            return untrimmed(warnings, "a trimming loop encloses no area in the parameter domain");
        }
        loops.extend(pieces.into_iter().map(|p| (p, outer, k)));
    }
    if !wrapping.is_empty() {
        match t.join_wrapping(wrapping.into_iter().map(|(l, _)| l).collect(), same_sense) {
            Ok(joined) => {
                // The joined loop is the outer one; the others are holes in it.
                let domain_area = t.surf.period(0) * t.surf.period(1);
                if joined.len() < 3 || !(signed_area(&joined).abs() > 1e-9 * domain_area) {
                    return untrimmed(warnings, "the loops around the closed surface enclose no area");
                }
                loops.iter_mut().for_each(|l| l.1 = false);
                loops.push((joined, true, extents.len()));
                any_outer = true;
            }
            Err(msg) => return untrimmed(warnings, &msg),
        }
    }
    if !any_outer {
        // FACE_BOUNDs only: the bound of the largest extent is the outer one.
        if let Some(k) = (0..extents.len()).max_by(|&a, &b| extents[a].total_cmp(&extents[b])) {
            loops.iter_mut().filter(|l| l.2 == k).for_each(|l| l.1 = true);
        }
    }
    let (mut outer, mut inner) = (Vec::new(), Vec::new());
    for (mut l, is_outer, _) in loops {
        // Outer loops counter-clockwise in (u, v), holes clockwise.
        if (signed_area(&l) > 0.0) != is_outer {
            l.reverse();
        }
        if is_outer {
            outer.push(l);
        } else {
            inner.push(l);
        }
    }
    Ok((outer, inner))
}

// ------------------------------------------------------------------------------------------------------------
// The model

fn convert(m: &Model) -> R<CadModel> {
    let mut out = CadModel::default();
    for inst in &m.instances {
        let Some(rec) = inst
            .simple()
            .filter(|r| r.name == "ADVANCED_FACE" || r.name == "FACE_SURFACE")
        else {
            if inst.complex && inst.record("ADVANCED_FACE").is_some() {
                out.warnings.push(format!(
                    "{} (line {}): a face written as a complex instance is not read",
                    inst.label(),
                    inst.line
                ));
            }
            continue;
        };
        let face = face(m, inst, rec, &mut out.warnings)?;
        out.faces.push(face);
    }
    if out.faces.is_empty() {
        out.warnings
            .push("the file has no ADVANCED_FACE: nothing to read".into());
    }
    out.unit = length_unit(m, &mut out.warnings);
    assembly_warnings(m, &mut out.warnings);
    Ok(out)
}

fn face(m: &Model, inst: &Instance, rec: &Record, warnings: &mut Vec<String>) -> R<CadFace> {
    let a = Args::new(inst, rec, 1);
    let bounds = a.refs(0, "bounds")?;
    let geom = a.reference(1, "face_geometry")?;
    let same_sense = a.boolean(2, "same_sense")?;
    let id = format!("#{}", inst.id);
    Ok(match m.surface(geom, inst)? {
        SurfaceOut::Other(kind) => CadFace {
            kind,
            id,
            geometry: None,
        },
        SurfaceOut::Unsupported(kind, why) => {
            warnings.push(format!(
                "face #{} (line {}): the surface #{geom} ({kind}) is listed without geometry: {why}",
                inst.id, inst.line
            ));
            CadFace {
                kind,
                id,
                geometry: None,
            }
        }
        SurfaceOut::Nurbs(surface, kind) => {
            if let Err(why) = surface.validate() {
                let line = m.index.get(&geom).map_or(inst.line, |&i| m.instances[i].line);
                return Err(fail_at(line, format!("#{geom} ({kind}): {why}")));
            }
            let (outer, inner) = trim(m, inst, &bounds, &surface, geom, same_sense, warnings)?;
            CadFace {
                kind,
                id,
                geometry: Some(TrimmedSurface {
                    surface,
                    outer,
                    inner,
                    reversed: !same_sense,
                }),
            }
        }
    })
}

/// The name of a LENGTH_UNIT instance: "MM", "M", "INCH", ...
fn unit_name(inst: &Instance) -> Option<String> {
    if let Some(si) = inst.record("SI_UNIT") {
        let prefix = match si.params.first() {
            Some(Param::Enum(p)) => Some(p.as_str()),
            _ => None,
        };
        let Some(Param::Enum(name)) = si.params.get(1) else {
            return None;
        };
        if name != "METRE" {
            return Some(name.clone());
        }
        let short = match prefix {
            None => "M",
            Some("MILLI") => "MM",
            Some("CENTI") => "CM",
            Some("DECI") => "DM",
            Some("KILO") => "KM",
            Some("MICRO") => "UM",
            Some("NANO") => "NM",
            Some(p) => return Some(format!("{p}METRE")),
        };
        return Some(short.into());
    }
    match inst.record("CONVERSION_BASED_UNIT")?.params.first() {
        Some(Param::Str(s)) => Some(s.trim().to_ascii_uppercase()),
        _ => None,
    }
}

/// The length unit of the representation contexts (the first, with a warning if they disagree).
fn length_unit(m: &Model, warnings: &mut Vec<String>) -> Option<String> {
    let mut names: Vec<String> = Vec::new();
    fn add(names: &mut Vec<String>, inst: &Instance) {
        if inst.record("LENGTH_UNIT").is_some() {
            if let Some(n) = unit_name(inst) {
                if !names.contains(&n) {
                    names.push(n);
                }
            }
        }
    }
    for inst in &m.instances {
        if let Some(r) = inst.record("GLOBAL_UNIT_ASSIGNED_CONTEXT") {
            for p in r.params.iter().flat_map(|p| match p {
                Param::List(l) => &l[..],
                _ => &[],
            }) {
                if let Param::Ref(id) = p {
                    if let Some(&i) = m.index.get(id) {
                        add(&mut names, &m.instances[i]);
                    }
                }
            }
        }
    }
    if names.is_empty() {
        m.instances.iter().for_each(|inst| add(&mut names, inst));
    }
    if names.len() > 1 {
        warnings.push(format!(
            "the file's representation contexts use several length units ({}); using {}",
            names.join(", "),
            names[0]
        ));
    }
    names.into_iter().next()
}

/// Assembly placements are not applied: say so when the file has any that move a part.
fn assembly_warnings(m: &Model, warnings: &mut Vec<String>) {
    for inst in &m.instances {
        if let Some(rec) = inst.simple().filter(|r| r.name == "ITEM_DEFINED_TRANSFORMATION") {
            let a = Args::new(inst, rec, 2);
            let place = |i| {
                a.reference(i, "transform_item")
                    .and_then(|id| m.placement(id, inst, "transform_item"))
            };
            let moves = match (place(0), place(1)) {
                (Ok(p), Ok(q)) => p
                    .iter()
                    .zip(&q)
                    .any(|(a, b)| a.distance(*b) > 1e-9 * (1.0 + a.length())),
                _ => true,
            };
            if moves {
                warnings.push(format!(
                    "#{} ITEM_DEFINED_TRANSFORMATION (line {}): assembly placements are not applied; faces are \
                     in the coordinates of their own part",
                    inst.id, inst.line
                ));
                return;
            }
        }
        if inst.simple().is_some_and(|r| r.name == "MAPPED_ITEM") {
            warnings.push(format!(
                "#{} MAPPED_ITEM (line {}): mapped items are not applied; faces are in the coordinates of their \
                 own part",
                inst.id, inst.line
            ));
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const IMPELLER: &str = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/turbo3d_kj66_impeller.step"
    );

    fn step(body: &str) -> String {
        format!(
            "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION((''),'2;1');\nFILE_NAME('t','',(''),(''),'','','');\n\
             FILE_SCHEMA(('AUTOMOTIVE_DESIGN'));\nENDSEC;\nDATA;\n{body}ENDSEC;\nEND-ISO-10303-21;\n"
        )
    }

    fn tokens(text: &str) -> Vec<(Tok, usize)> {
        let mut lx = Lexer {
            s: text.as_bytes(),
            pos: 0,
            line: 1,
        };
        let mut out = Vec::new();
        loop {
            let t = lx.next().expect("lexes");
            if t.0 == Tok::Eof {
                return out;
            }
            out.push(t);
        }
    }

    #[test]
    fn tokenizer() {
        let t = tokens("#12 = FOO('it''s', .T., $, *, -1.5E-3, 42, \"0F\" /* a\ncomment */ bar)\n;");
        let kinds: Vec<Tok> = t.iter().map(|x| x.0.clone()).collect();
        assert_eq!(
            kinds,
            vec![
                Tok::Inst(12),
                Tok::Eq,
                Tok::Kw("FOO".into()),
                Tok::LParen,
                Tok::Str("it's".into()),
                Tok::Comma,
                Tok::Enum("T".into()),
                Tok::Comma,
                Tok::Dollar,
                Tok::Comma,
                Tok::Star,
                Tok::Comma,
                Tok::Real(-1.5e-3),
                Tok::Comma,
                Tok::Int(42),
                Tok::Comma,
                Tok::Binary,
                Tok::Kw("BAR".into()),
                Tok::RParen,
                Tok::Semi,
            ]
        );
        assert_eq!(t[17].1, 2, "the line after the comment");
        assert_eq!(t[19].1, 3);
        assert_eq!(tokens("1. 0. 1.E5 .5")[2].0, Tok::Real(1e5));
    }

    #[test]
    fn string_escapes() {
        let s = |text: &str| match &tokens(text)[0].0 {
            Tok::Str(s) => s.clone(),
            t => panic!("{t:?}"),
        };
        assert_eq!(s("'a''b'''"), "a'b'");
        assert_eq!(s("''"), "");
        assert_eq!(s(r"'C:\\dir'"), r"C:\dir");
        assert_eq!(s(r"'caf\X2\00E9\X0\'"), "caf\u{e9}");
        assert_eq!(s(r"'\X\E9t\X4\0001F600\X0\'"), "\u{e9}t\u{1F600}");
        assert_eq!(s(r"'\S\i'"), "\u{e9}");
        assert_eq!(s("'a /* not a comment */ b'"), "a /* not a comment */ b");
        assert_eq!(s("'long\nline'"), "longline");
    }

    #[test]
    fn lexer_errors_have_lines() {
        let e = |text: &str| {
            let mut lx = Lexer {
                s: text.as_bytes(),
                pos: 0,
                line: 1,
            };
            loop {
                match lx.next() {
                    Ok((Tok::Eof, _)) => panic!("no error in {text:?}"),
                    Ok(_) => {}
                    Err(f) => return f,
                }
            }
        };
        let f = e("a\nb\n'open");
        assert_eq!(f.line, Some(3));
        assert!(f.message.contains("never closed"), "{}", f.message);
        assert_eq!(e("x\n/* open\n\n").line, Some(2));
        assert!(e("1.E999").message.contains("not finite"));
        assert!(e("99999999999999999999").message.contains("too large"));
        assert!(e("#").message.contains("instance number"));
        assert!(e("#ABC").message.contains("not supported"));
        assert!(e(".T").message.contains("not closed"));
        assert!(e("1.E+").message.contains("malformed"));
        assert!(e("- 1").message.contains("malformed"));
        assert!(e("\n\n~").message.contains("unexpected character"));
        assert_eq!(e("\n\n~").line, Some(3));
    }

    #[test]
    fn parses_instances() {
        let text = step("#1=A(1,(2.,#3),B(4));\n#2=(C() D('x',$));\n#3=E((),());\n");
        let m = parse(text.as_bytes()).expect("parses");
        assert_eq!(m.instances.len(), 3);
        let a = &m.instances[0];
        assert_eq!((a.id, a.line, a.complex), (1, 8, false));
        assert_eq!(
            a.records[0].params,
            vec![
                Param::Int(1),
                Param::List(vec![Param::Real(2.0), Param::Ref(3)]),
                Param::Typed("B".into(), Box::new(Param::Int(4)))
            ]
        );
        let c = &m.instances[1];
        assert!(c.complex);
        assert_eq!(c.records.len(), 2);
        assert_eq!(c.label(), "#2 (C D)");
        assert_eq!(
            m.instances[2].records[0].params,
            vec![Param::List(vec![]), Param::List(vec![])]
        );
        assert_eq!(m.index[&3], 2);
    }

    #[test]
    fn deep_nesting_is_refused() {
        let text = step(&format!("#1=A({}1{});\n", "(".repeat(100), ")".repeat(100)));
        let f = parse(text.as_bytes()).err().expect("refused");
        assert!(f.message.contains("nest deeper"), "{}", f.message);
        assert_eq!(f.line, Some(8));
    }

    fn knots_of(text: &str, count: usize, degree: usize) -> R<Vec<f64>> {
        let m = parse(step(text).as_bytes())?;
        let inst = &m.instances[0];
        let parts = bspline_parts(inst, false).expect("a b-spline");
        knot_vector(&parts, 0, false, count, degree, "")
    }

    #[test]
    fn knot_forms() {
        let k = knots_of("#1=B_SPLINE_CURVE_WITH_KNOTS('',2,(#2,#3,#4,#5),.UNSPECIFIED.,.F.,.F.,(3,1,3),(0.,.5,1.),.UNSPECIFIED.);\n", 4, 2)
            .expect("knots");
        assert_eq!(k, vec![0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0]);
        let k = knots_of("#1=BEZIER_CURVE('',2,(#2,#3,#4,#5,#6),.UNSPECIFIED.,.F.,.F.);\n", 5, 2).expect("knots");
        assert_eq!(k, vec![0.0, 0.0, 0.0, 1.0, 1.0, 2.0, 2.0, 2.0]);
        let k = knots_of("#1=UNIFORM_CURVE('',2,(#2,#3,#4),.UNSPECIFIED.,.F.,.F.);\n", 3, 2).expect("knots");
        assert_eq!(k, vec![-2.0, -1.0, 0.0, 1.0, 2.0, 3.0]);
        let k = knots_of(
            "#1=QUASI_UNIFORM_CURVE('',2,(#2,#3,#4,#5),.UNSPECIFIED.,.F.,.F.);\n",
            4,
            2,
        )
        .expect("knots");
        assert_eq!(k, vec![0.0, 0.0, 0.0, 1.0, 2.0, 2.0, 2.0]);
        let e = knots_of(
            "#1=B_SPLINE_CURVE_WITH_KNOTS('',2,(#2,#3,#4,#5),.UNSPECIFIED.,.F.,.F.,(3,3),(0.,.5,1.),.UNSPECIFIED.);\n",
            4,
            2,
        );
        assert!(e.unwrap_err().message.contains("2 entries but knots has 3"));
        let e = knots_of(
            "#1=B_SPLINE_CURVE_WITH_KNOTS('',2,(#2,#3,#4,#5),.UNSPECIFIED.,.F.,.F.,(3,3),(0.,1.),.UNSPECIFIED.);\n",
            4,
            2,
        );
        assert!(e
            .unwrap_err()
            .message
            .contains("add up to 6, but 4 control points of degree 2 need 7"));
        let e = knots_of("#1=B_SPLINE_CURVE_WITH_KNOTS('',2,(#2,#3,#4,#5),.UNSPECIFIED.,.F.,.F.,(3,99999999999,3),(0.,.5,1.),.UNSPECIFIED.);\n", 4, 2);
        assert!(e.unwrap_err().message.contains("not between 1 and degree + 1"));
        let e = knots_of("#1=B_SPLINE_CURVE_WITH_KNOTS('',2,(#2,#3,#4,#5),.UNSPECIFIED.,.F.,.F.,(3,1,3),(0.,1.5,1.),.UNSPECIFIED.);\n", 4, 2);
        assert!(e.unwrap_err().message.contains("decrease"));
        let e = knots_of("#1=B_SPLINE_CURVE_WITH_KNOTS('',2,(#2,#3,#4,#5),.UNSPECIFIED.,.F.,.F.,(3,1,3),(1.,1.,1.),.UNSPECIFIED.);\n", 4, 2);
        assert!(e.unwrap_err().message.contains("no parameter range"));
    }

    #[test]
    fn basis_partition_and_derivative() {
        let knots = [0.0, 0.0, 0.0, 0.0, 0.3, 0.3, 0.7, 1.0, 1.0, 1.0, 1.0];
        let (p, count) = (3, 7);
        for k in 0..=50 {
            let t = k as f64 / 50.0;
            let span = find_span(&knots, p, count, t);
            assert!(knots[span] <= t && (t < knots[span + 1] || t == 1.0) && knots[span] < knots[span + 1]);
            let (mut n, mut d) = ([0.0; NB], [0.0; NB]);
            basis_d1(&knots, p, span, t, &mut n, &mut d);
            assert!((n[..=p].iter().sum::<f64>() - 1.0).abs() < 1e-12);
            assert!(d[..=p].iter().sum::<f64>().abs() < 1e-9);
            // Against a central difference.
            let h = 1e-6;
            let (ta, tb) = (t - h, t + h);
            let (mut na, mut nb) = ([0.0; NB], [0.0; NB]);
            let (sa, sb) = (find_span(&knots, p, count, ta), find_span(&knots, p, count, tb));
            if k > 0 && k < 50 && sa == span && sb == span {
                basis(&knots, p, span, ta, &mut na);
                basis(&knots, p, span, tb, &mut nb);
                for j in 0..=p {
                    assert!((d[j] - (nb[j] - na[j]) / (tb - ta)).abs() < 1e-5, "t {t} j {j}");
                }
            }
        }
    }

    /// The distance from x to a polyline.
    fn to_polyline(x: DVec3, poly: &[DVec3]) -> f64 {
        poly.windows(2)
            .map(|w| {
                let e = w[1] - w[0];
                let s = if e.length_squared() > 0.0 {
                    ((x - w[0]).dot(e) / e.length_squared()).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                w[0].lerp(w[1], s).distance(x)
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// Every trimming loop of the impeller, mapped to 3D (its points and the midpoints of its segments), lies
    /// on the edges of its face: within the chord tolerance of a dense polyline of the edges' curves.
    #[test]
    fn impeller_loops_lie_on_their_edges() {
        let bytes = std::fs::read(IMPELLER).expect("the impeller file");
        let m = parse(&bytes).expect("parses");
        let model = convert(&m).expect("converts");
        let mut worst: f64 = 0.0;
        let mut checked = 0;
        for f in &model.faces {
            let Some(g) = &f.geometry else { continue };
            let face = &m.instances[m.index[&f.id[1..].parse::<u64>().unwrap()]];
            let a = Args::new(face, &face.records[0], 1);
            // Dense polylines of every edge curve of the face.
            let mut polys: Vec<Vec<DVec3>> = Vec::new();
            for b in a.refs(0, "bounds").unwrap() {
                let ba = m.typed(b, face, "", &["FACE_OUTER_BOUND", "FACE_BOUND"]).unwrap();
                let lp = m.get(ba.reference(0, "").unwrap(), face, "").unwrap();
                let la = Args::new(lp, &lp.records[0], 1);
                for oe in la.refs(0, "").unwrap() {
                    let oa = m.typed(oe, lp, "", &["ORIENTED_EDGE"]).unwrap();
                    let ea = m.typed(oa.reference(2, "").unwrap(), lp, "", &["EDGE_CURVE"]).unwrap();
                    let vertex = |i| {
                        let v = m
                            .typed(ea.reference(i, "").unwrap(), ea.inst, "", &["VERTEX_POINT"])
                            .unwrap();
                        m.point(v.reference(0, "").unwrap(), v.inst, "").unwrap()
                    };
                    let (vs, ve) = (vertex(0), vertex(1));
                    let c = match m.curve(ea.reference(2, "").unwrap(), ea.inst, "", 0) {
                        Ok(c) => c,
                        Err(_) => panic!("curve"),
                    };
                    let poly: Vec<DVec3> = match &c {
                        Curve::Line { .. } => vec![vs, ve],
                        Curve::Conic { .. } => (0..=2000).map(|k| c.point(TAU * k as f64 / 2000.0)).collect(),
                        Curve::Spline(s) => {
                            let (lo, hi) = s.range();
                            (0..=4000)
                                .map(|k| s.point(lo + (hi - lo) * k as f64 / 4000.0))
                                .collect()
                        }
                        Curve::Polyline(p) => p.clone(),
                    };
                    polys.push(poly);
                }
            }
            let boxes: Vec<(DVec3, DVec3)> = polys
                .iter()
                .map(|p| {
                    let lo = p.iter().fold(DVec3::splat(f64::INFINITY), |a, q| a.min(*q));
                    (lo, p.iter().fold(DVec3::splat(f64::NEG_INFINITY), |a, q| a.max(*q)))
                })
                .collect();
            let nearest = |x: DVec3| {
                let mut best = f64::INFINITY;
                for (poly, (lo, hi)) in polys.iter().zip(&boxes) {
                    if (x.clamp(*lo, *hi) - x).length() < best {
                        best = best.min(to_polyline(x, poly));
                    }
                }
                best
            };
            let surf = Surf::new(&g.surface);
            let tol = CHORD * surf.size;
            let mut face_worst: f64 = 0.0;
            for l in g.outer.iter().chain(&g.inner) {
                for k in 0..l.len() {
                    let (p, q) = (l[k], l[(k + 1) % l.len()]);
                    for uv in [p, [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])]] {
                        let x = surf.eval(uv);
                        let d = nearest(x);
                        face_worst = face_worst.max(d / tol);
                        checked += 1;
                    }
                }
            }
            assert!(
                face_worst <= 1.5,
                "face {}: a loop point is {face_worst} chord tolerances from its edges",
                f.id
            );
            worst = worst.max(face_worst);
        }
        println!("{checked} loop points and midpoints checked; the farthest is {worst:.3} chord tolerances off");
    }

    /// A full cylinder as a rational B-spline closed in u, with a seam at u = 0.
    fn cylinder(bounds: &str, extra: &str) -> String {
        let w = std::f64::consts::FRAC_1_SQRT_2;
        let ring = [
            (1.0, 0.0),
            (1.0, 1.0),
            (0.0, 1.0),
            (-1.0, 1.0),
            (-1.0, 0.0),
            (-1.0, -1.0),
            (0.0, -1.0),
            (1.0, -1.0),
            (1.0, 0.0),
        ];
        let mut body = String::new();
        let mut rows = Vec::new();
        let mut weights = Vec::new();
        for (i, (x, y)) in ring.iter().enumerate() {
            body += &format!(
                "#{}=CARTESIAN_POINT('',({:.17},{:.17},0.));\n",
                100 + 2 * i,
                5.0 * x,
                5.0 * y
            );
            body += &format!(
                "#{}=CARTESIAN_POINT('',({:.17},{:.17},10.));\n",
                101 + 2 * i,
                5.0 * x,
                5.0 * y
            );
            rows.push(format!("(#{},#{})", 100 + 2 * i, 101 + 2 * i));
            let wi = if i % 2 == 1 { w } else { 1.0 };
            weights.push(format!("({wi:.17},{wi:.17})"));
        }
        body += &format!(
            "#30=(BOUNDED_SURFACE()B_SPLINE_SURFACE(2,1,({}),.UNSPECIFIED.,.T.,.F.,.F.)\
             B_SPLINE_SURFACE_WITH_KNOTS((3,2,2,2,3),(2,2),(0.,0.25,0.5,0.75,1.),(0.,10.),.UNSPECIFIED.)\
             GEOMETRIC_REPRESENTATION_ITEM()RATIONAL_B_SPLINE_SURFACE(({}))REPRESENTATION_ITEM('')SURFACE());\n",
            rows.join(","),
            weights.join(",")
        );
        body += "#40=CARTESIAN_POINT('',(5.,0.,2.));\n#41=CARTESIAN_POINT('',(5.,0.,8.));\n\
                 #42=VERTEX_POINT('',#40);\n#43=VERTEX_POINT('',#41);\n\
                 #44=CARTESIAN_POINT('',(0.,0.,2.));\n#45=CARTESIAN_POINT('',(0.,0.,8.));\n\
                 #46=DIRECTION('',(0.,0.,1.));\n#47=DIRECTION('',(1.,0.,0.));\n\
                 #48=AXIS2_PLACEMENT_3D('',#44,#46,#47);\n#49=AXIS2_PLACEMENT_3D('',#45,#46,#47);\n\
                 #50=CIRCLE('',#48,5.);\n#51=CIRCLE('',#49,5.);\n\
                 #52=EDGE_CURVE('',#42,#42,#50,.T.);\n#53=EDGE_CURVE('',#43,#43,#51,.T.);\n\
                 #54=ORIENTED_EDGE('',*,*,#52,.T.);\n#55=ORIENTED_EDGE('',*,*,#53,.F.);\n\
                 #56=EDGE_LOOP('',(#54));\n#57=EDGE_LOOP('',(#55));\n\
                 #58=FACE_OUTER_BOUND('',#56,.T.);\n#59=FACE_BOUND('',#57,.T.);\n";
        body += extra;
        body += &format!("#60=ADVANCED_FACE('',({bounds}),#30,.T.);\n");
        step(&body)
    }

    fn only_face(text: &str) -> (TrimmedSurface, Vec<String>) {
        let m = parse(text.as_bytes()).expect("parses");
        let model = convert(&m).expect("converts");
        let g = model.faces[0].geometry.clone().expect("geometry");
        (g, model.warnings)
    }

    fn bbox(l: &[[f64; 2]]) -> ([f64; 2], [f64; 2]) {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for q in l {
            for d in 0..2 {
                lo[d] = lo[d].min(q[d]);
                hi[d] = hi[d].max(q[d]);
            }
        }
        (lo, hi)
    }

    fn close(a: [f64; 2], b: [f64; 2]) -> bool {
        (a[0] - b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6
    }

    #[test]
    fn band_between_two_circles_is_joined_at_the_seam() {
        let (g, warnings) = only_face(&cylinder("#58,#59", ""));
        assert!(warnings.is_empty(), "{warnings:?}");
        assert!(Surf::new(&g.surface).closed[0] && !Surf::new(&g.surface).closed[1]);
        assert_eq!((g.outer.len(), g.inner.len()), (1, 0));
        let l = &g.outer[0];
        let (lo, hi) = bbox(l);
        assert!(close(lo, [0.0, 2.0]) && close(hi, [1.0, 8.0]), "{lo:?} {hi:?}");
        assert!((signed_area(l) - 6.0).abs() < 1e-6, "{}", signed_area(l));
        let surf = Surf::new(&g.surface);
        for q in l {
            let p = surf.eval(*q);
            assert!(((p.x * p.x + p.y * p.y).sqrt() - 5.0).abs() < 1e-9);
        }
    }

    #[test]
    fn cap_of_one_circle_takes_the_side_its_interior_is_on() {
        // The circle at z = 2 run counter-clockwise (seen from +z) with the normal outwards: the face is above it.
        let (g, warnings) = only_face(&cylinder("#58", ""));
        assert!(warnings.is_empty(), "{warnings:?}");
        let (lo, hi) = bbox(&g.outer[0]);
        assert!(close(lo, [0.0, 2.0]) && close(hi, [1.0, 10.0]), "{lo:?} {hi:?}");
        // The circle at z = 8 run clockwise: the face is below it.
        let (g, _) = only_face(&cylinder("#59", ""));
        let (lo, hi) = bbox(&g.outer[0]);
        assert!(close(lo, [0.0, 0.0]) && close(hi, [1.0, 8.0]), "{lo:?} {hi:?}");
    }

    #[test]
    fn seam_edge_loop_is_unwrapped() {
        // A band bounded by one loop: bottom circle, up the seam, top circle backwards, down the seam.
        let extra = "#61=CARTESIAN_POINT('',(5.,0.,0.));\n#62=VECTOR('',#46,1.);\n#63=LINE('',#61,#62);\n\
                     #64=SEAM_CURVE('',#63,(#30,#30),.CURVE_3D.);\n#65=EDGE_CURVE('',#42,#43,#64,.T.);\n\
                     #66=ORIENTED_EDGE('',*,*,#65,.T.);\n#67=ORIENTED_EDGE('',*,*,#65,.F.);\n\
                     #68=EDGE_LOOP('',(#54,#66,#55,#67));\n#69=FACE_OUTER_BOUND('',#68,.T.);\n";
        let (g, warnings) = only_face(&cylinder("#69", extra));
        assert!(warnings.is_empty(), "{warnings:?}");
        let l = &g.outer[0];
        let (lo, hi) = bbox(l);
        assert!(close(lo, [0.0, 2.0]) && close(hi, [1.0, 8.0]), "{lo:?} {hi:?}");
        assert!((signed_area(l) - 6.0).abs() < 1e-6, "{}", signed_area(l));
    }

    #[test]
    fn loop_straddling_the_seam_is_split_in_two() {
        // The patch -30 deg..30 deg, 2 <= z <= 8 of the cylinder: across its seam at u = 0.
        let (c, s) = (5.0 * 30f64.to_radians().cos(), 2.5);
        let extra = format!(
            "#70=CARTESIAN_POINT('',({c:.17},{:.17},2.));\n#71=CARTESIAN_POINT('',({c:.17},{s:.17},2.));\n\
             #72=CARTESIAN_POINT('',({c:.17},{s:.17},8.));\n#73=CARTESIAN_POINT('',({c:.17},{:.17},8.));\n\
             #74=VERTEX_POINT('',#70);\n#75=VERTEX_POINT('',#71);\n#76=VERTEX_POINT('',#72);\n#77=VERTEX_POINT('',#73);\n\
             #78=VECTOR('',#46,1.);\n#80=LINE('',#71,#78);\n#81=LINE('',#70,#78);\n\
             #82=EDGE_CURVE('',#74,#75,#50,.T.);\n#83=EDGE_CURVE('',#75,#76,#80,.T.);\n\
             #84=EDGE_CURVE('',#77,#76,#51,.T.);\n#85=EDGE_CURVE('',#74,#77,#81,.T.);\n\
             #86=ORIENTED_EDGE('',*,*,#82,.T.);\n#87=ORIENTED_EDGE('',*,*,#83,.T.);\n\
             #88=ORIENTED_EDGE('',*,*,#84,.F.);\n#89=ORIENTED_EDGE('',*,*,#85,.F.);\n\
             #90=EDGE_LOOP('',(#86,#87,#88,#89));\n#79=FACE_BOUND('',#90,.T.);\n",
            -s,
            -s
        );
        let (g, warnings) = only_face(&cylinder("#79", &extra));
        assert!(warnings.is_empty(), "{warnings:?}");
        assert_eq!(
            (g.outer.len(), g.inner.len()),
            (2, 0),
            "both pieces of the one bound are outer"
        );
        let (lo0, hi0) = bbox(&g.outer[0]);
        let (lo1, hi1) = bbox(&g.outer[1]);
        let (left, right) = if lo0[0] < lo1[0] {
            ((lo0, hi0), (lo1, hi1))
        } else {
            ((lo1, hi1), (lo0, hi0))
        };
        let a = left.1[0];
        assert!(close(left.0, [0.0, 2.0]) && (left.1[1] - 8.0).abs() < 1e-9, "{left:?}");
        assert!(
            close(right.1, [1.0, 8.0]) && (right.0[1] - 2.0).abs() < 1e-9,
            "{right:?}"
        );
        assert!(
            a > 0.05 && a < 0.12 && (right.0[0] - (1.0 - a)).abs() < 1e-6,
            "{a} {right:?}"
        );
        // The pieces meet the seam: the first at u = 0, the second at u = 1, over the whole height.
        let surf = Surf::new(&g.surface);
        let p = surf.eval([a, 2.0]);
        assert!((p.y.atan2(p.x).to_degrees() - 30.0).abs() < 1e-6, "{p}");
    }

    #[test]
    fn pcurve_gives_the_uv_curve() {
        // A flat Bezier patch x = 10 u, y = 10 v; the bottom edge carries a PCURVE 0.001 above the projection.
        let mut body = String::new();
        for i in 0..4 {
            for j in 0..4 {
                body += &format!(
                    "#{}=CARTESIAN_POINT('',({}.,{}.,0.));\n",
                    100 + 4 * i + j,
                    10 * i / 3,
                    10 * j / 3
                );
            }
        }
        // Control points evenly spaced: 0, 10/3, 20/3, 10.
        let body = body
            .replace("(3.,", "(3.3333333333333335,")
            .replace("(6.,", "(6.666666666666667,")
            .replace(",3.,0.", ",3.3333333333333335,0.")
            .replace(",6.,0.", ",6.666666666666667,0.");
        let rows: Vec<String> = (0..4)
            .map(|i| {
                format!(
                    "({})",
                    (0..4)
                        .map(|j| format!("#{}", 100 + 4 * i + j))
                        .collect::<Vec<_>>()
                        .join(",")
                )
            })
            .collect();
        let body = body
            + &format!(
                "#30=B_SPLINE_SURFACE_WITH_KNOTS('',3,3,({}),.UNSPECIFIED.,.F.,.F.,.F.,(4,4),(4,4),(0.,1.),(0.,1.),\
                 .UNSPECIFIED.);\n",
                rows.join(",")
            )
            + "#1=CARTESIAN_POINT('',(2.,2.,0.));\n#2=CARTESIAN_POINT('',(8.,2.,0.));\n\
               #3=CARTESIAN_POINT('',(8.,8.,0.));\n#4=CARTESIAN_POINT('',(2.,8.,0.));\n\
               #5=VERTEX_POINT('',#1);\n#6=VERTEX_POINT('',#2);\n#7=VERTEX_POINT('',#3);\n#8=VERTEX_POINT('',#4);\n\
               #9=POLY_LOOP('',(#1,#2,#3,#4));\n\
               #10=DIRECTION('',(1.,0.,0.));\n#11=VECTOR('',#10,1.);\n#12=LINE('',#1,#11);\n\
               #13=CARTESIAN_POINT('',(0.2,0.201));\n#14=DIRECTION('',(1.,0.));\n#15=VECTOR('',#14,1.);\n\
               #16=LINE('',#13,#15);\n#17=DEFINITIONAL_REPRESENTATION('',(#16),#18);\n\
               #18=(GEOMETRIC_REPRESENTATION_CONTEXT(2)PARAMETRIC_REPRESENTATION_CONTEXT()REPRESENTATION_CONTEXT('',''));\n\
               #19=PCURVE('',#30,#17);\n#20=SURFACE_CURVE('',#12,(#19),.CURVE_3D.);\n\
               #21=EDGE_CURVE('',#5,#6,#20,.T.);\n#22=POLYLINE('',(#2,#3,#4,#1));\n\
               #23=EDGE_CURVE('',#6,#5,#22,.T.);\n#24=ORIENTED_EDGE('',*,*,#21,.T.);\n\
               #25=ORIENTED_EDGE('',*,*,#23,.T.);\n#26=EDGE_LOOP('',(#24,#25));\n#27=FACE_OUTER_BOUND('',#26,.T.);\n\
               #28=FACE_BOUND('',#9,.T.);\n#60=ADVANCED_FACE('',(#27),#30,.T.);\n#61=ADVANCED_FACE('',(#28),#30,.F.);\n";
        let m = parse(step(&body).as_bytes()).expect("parses");
        let model = convert(&m).expect("converts");
        assert!(model.warnings.is_empty(), "{:?}", model.warnings);
        let g = model.faces[0].geometry.as_ref().expect("geometry");
        let l = &g.outer[0];
        let bottom: Vec<&[f64; 2]> = l.iter().filter(|q| q[1] < 0.25).collect();
        assert!(bottom.len() >= 2);
        // On the PCURVE, not at the projection's v = 0.2 (the corners are where the polyline edge starts).
        assert!(
            bottom
                .iter()
                .any(|q| (q[1] - 0.201).abs() < 1e-12 && q[0] > 0.3 && q[0] < 0.7),
            "{bottom:?}"
        );
        let (lo, hi) = bbox(l);
        assert!(close(lo, [0.2, 0.2]) && close(hi, [0.8, 0.8]), "{lo:?} {hi:?}");
        // The POLY_LOOP face: the same square, from projection; reversed.
        let g = model.faces[1].geometry.as_ref().expect("geometry");
        assert!(g.reversed);
        let l = &g.outer[0];
        for corner in [[0.2, 0.2], [0.8, 0.2], [0.8, 0.8], [0.2, 0.8]] {
            assert!(l.iter().any(|q| close(*q, corner)), "{corner:?} in {l:?}");
        }
        assert!(signed_area(l) > 0.0);
        assert!((signed_area(l) - 0.36).abs() < 1e-9);
    }
}
