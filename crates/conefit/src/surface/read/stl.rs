//! STL, binary and ASCII. Positions are not welded: each triangle gets three positions of its own.

use super::{at_byte, at_line, finite_number, parse_f64, show, Fail, RawMesh, Tokens};
use glam::DVec3;

/// The 80-byte header and the u32 triangle count.
pub(super) const HEADER: usize = 84;
/// Bytes per triangle: normal, three vertices (3 x f32 each), u16 attribute.
const RECORD: u64 = 50;

fn binary_count(bytes: &[u8]) -> Option<u32> {
    let c = bytes.get(80..84)?;
    Some(u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
}

/// Whether the file size is exactly what its binary-STL header count demands.
pub(super) fn is_exact_binary_size(bytes: &[u8]) -> bool {
    binary_count(bytes).is_some_and(|n| bytes.len() as u64 == HEADER as u64 + RECORD * u64::from(n))
}

/// Reads a binary STL. `looks_text`: the header is printable text, worth a hint when the size is wrong.
pub(super) fn read_binary(bytes: &[u8], looks_text: bool) -> Result<RawMesh, Fail> {
    let len = bytes.len() as u64;
    let Some(n) = binary_count(bytes) else {
        return Err(at_byte(
            len,
            format!(
                "the file is {len} bytes, too short for a binary STL \
                 (which begins with an 80-byte header and a 4-byte triangle count)"
            ),
        ));
    };
    let needed = HEADER as u64 + RECORD * u64::from(n);
    let fits = (len - HEADER as u64) / RECORD;
    if len < needed {
        let hint = if looks_text {
            "; the file looks like text, but an ASCII STL must begin with \"solid\""
        } else {
            ""
        };
        return Err(at_byte(
            80,
            format!(
                "truncated binary STL: the header claims {n} triangles, which need {needed} bytes, \
                 but the file has only {len} bytes (room for {fits} complete triangles){hint}"
            ),
        ));
    }
    if n == 0 {
        let hint = if fits > 0 {
            format!(" although the file has room for {fits} more")
        } else {
            String::new()
        };
        return Err(at_byte(
            80,
            format!("no triangles: the binary STL header claims 0 triangles{hint}"),
        ));
    }
    if u64::from(n) * 3 > u64::from(u32::MAX) {
        return Err(at_byte(
            80,
            format!("{n} triangles are too many: 3 x {n} positions do not fit 32-bit indices"),
        ));
    }
    let mut mesh = RawMesh::default();
    if len > needed {
        mesh.warnings.push(format!(
            "{} bytes after the last of the {n} triangles were ignored",
            len - needed
        ));
    }
    let n = n as usize;
    let what = || format!("the {n} triangles of the binary STL");
    crate::memory::try_reserve(&mut mesh.positions, 3 * n, what)
        .and_then(|()| crate::memory::try_reserve(&mut mesh.triangles, n, what))
        .map_err(|e| at_byte(80, e.to_string()))?;
    let body = bytes.get(HEADER..HEADER + 50 * n).unwrap_or(&[]);
    for (t, rec) in body.chunks_exact(50).enumerate() {
        for v in 0..3 {
            let mut c = [0.0f64; 3];
            for (k, ck) in c.iter_mut().enumerate() {
                let off = 12 + 12 * v + 4 * k;
                let x = f32::from_le_bytes([rec[off], rec[off + 1], rec[off + 2], rec[off + 3]]);
                if !x.is_finite() {
                    let at = HEADER as u64 + RECORD * t as u64 + off as u64;
                    let axis = ["x", "y", "z"][k];
                    return Err(at_byte(
                        at,
                        format!(
                            "triangle {} of {n}, vertex {}: coordinate {axis} = {x} is not finite",
                            t + 1,
                            v + 1
                        ),
                    ));
                }
                *ck = f64::from(x);
            }
            mesh.positions.push(DVec3::from_array(c));
        }
        let b = (3 * t) as u32;
        mesh.triangles.push([b, b + 1, b + 2]);
    }
    Ok(mesh)
}

fn is_kw(token: &[u8], keyword: &str) -> bool {
    token.eq_ignore_ascii_case(keyword.as_bytes())
}

fn unexpected(token: &[u8], line: usize, expected: &str) -> Fail {
    at_line(line, format!("expected {expected}, found {}", show(token)))
}

/// Parses an ASCII STL: one or more `solid ... endsolid` blocks of facets; polygons are fan-triangulated.
pub(super) fn read_ascii(text: &[u8]) -> Result<RawMesh, Fail> {
    let mut tk = Tokens::new(text, 1);
    let mut mesh = RawMesh::default();
    // A facet takes well over 100 bytes of text, so this never reserves more than the text can hold.
    mesh.triangles.reserve(text.len() / 128);
    mesh.positions.reserve(3 * (text.len() / 128));
    let mut polygon: Vec<DVec3> = Vec::with_capacity(8);
    let mut solids = 0usize;
    while let Some(token) = tk.next_token() {
        if !is_kw(token, "solid") {
            let expected = if solids == 0 {
                "\"solid\""
            } else {
                "\"solid\" or the end of the file after \"endsolid\""
            };
            return Err(unexpected(token, tk.line(), expected));
        }
        solids += 1;
        let solid_line = tk.line();
        tk.skip_line(); // the solid's name
        loop {
            let Some(token) = tk.next_token() else {
                return Err(at_line(
                    tk.line(),
                    format!(
                        "unterminated solid: the file ends before the \"endsolid\" \
                         of the solid begun on line {solid_line}"
                    ),
                ));
            };
            if is_kw(token, "endsolid") {
                tk.skip_line();
                break;
            }
            if !is_kw(token, "facet") {
                return Err(unexpected(token, tk.line(), "\"facet\" or \"endsolid\""));
            }
            read_facet(&mut tk, &mut polygon)?;
            if mesh.positions.len() + 3 * polygon.len() > u32::MAX as usize {
                return Err(at_line(tk.line(), "too many vertices for 32-bit indices"));
            }
            for i in 1..polygon.len() - 1 {
                let b = mesh.positions.len() as u32;
                mesh.positions
                    .extend_from_slice(&[polygon[0], polygon[i], polygon[i + 1]]);
                mesh.triangles.push([b, b + 1, b + 2]);
            }
        }
    }
    Ok(mesh)
}

/// Reads a facet after its `facet` keyword, up to and including `endfacet`, into `polygon` (at least 3 vertices).
fn read_facet(tk: &mut Tokens, polygon: &mut Vec<DVec3>) -> Result<(), Fail> {
    let facet_line = tk.line();
    let eof = |tk: &Tokens| {
        at_line(
            tk.line(),
            format!("end of file inside the facet begun on line {facet_line}"),
        )
    };
    let mut token = tk.next_token().ok_or_else(|| eof(tk))?;
    if is_kw(token, "normal") {
        // The normal is not used; any number, even NaN (written by some exporters for degenerate facets), will do.
        let normal_line = tk.line();
        for _ in 0..3 {
            let t = tk.next_token().ok_or_else(|| eof(tk))?;
            if parse_f64(t).is_none() {
                let line = if tk.line() == normal_line {
                    tk.line()
                } else {
                    normal_line
                };
                return Err(at_line(
                    line,
                    format!("facet normal: expected 3 numbers, found {}", show(t)),
                ));
            }
        }
        token = tk.next_token().ok_or_else(|| eof(tk))?;
    }
    if !is_kw(token, "outer") {
        return Err(unexpected(token, tk.line(), "\"outer loop\""));
    }
    let token = tk.next_token().ok_or_else(|| eof(tk))?;
    if !is_kw(token, "loop") {
        return Err(unexpected(token, tk.line(), "\"loop\" after \"outer\""));
    }
    polygon.clear();
    loop {
        let token = tk.next_token().ok_or_else(|| eof(tk))?;
        if is_kw(token, "endloop") {
            break;
        }
        if !is_kw(token, "vertex") {
            let what = if polygon.len() < 3 {
                "\"vertex\""
            } else {
                "\"vertex\" or \"endloop\""
            };
            return Err(unexpected(token, tk.line(), what));
        }
        let vertex_line = tk.line();
        let mut c = [0.0f64; 3];
        for (k, ck) in c.iter_mut().enumerate() {
            let t = tk.next_token().ok_or_else(|| eof(tk))?;
            // A missing coordinate shows up as a token on a later line: blame the vertex's line.
            let line = if tk.line() == vertex_line {
                tk.line()
            } else {
                vertex_line
            };
            *ck = finite_number(t)
                .map_err(|m| at_line(line, format!("vertex {} coordinate: {m}", ["x", "y", "z"][k])))?;
        }
        polygon.push(DVec3::from_array(c));
    }
    if polygon.len() < 3 {
        return Err(at_line(
            tk.line(),
            format!("a facet needs at least 3 vertices, this one has {}", polygon.len()),
        ));
    }
    let token = tk.next_token().ok_or_else(|| eof(tk))?;
    if !is_kw(token, "endfacet") {
        return Err(unexpected(token, tk.line(), "\"endfacet\" after \"endloop\""));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::{read_mesh_bytes, Format, Location};
    use std::path::Path;

    const TRI: &str = "solid t\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   \
        vertex 0 1 0\n  endloop\n endfacet\nendsolid t\n";

    fn fail(text: &str) -> (Option<Location>, String) {
        let e = read_mesh_bytes(text.as_bytes(), Path::new("t.stl")).expect_err("should fail");
        (e.location, e.message)
    }

    #[test]
    fn ascii_basic_and_case_and_crlf() {
        let (m, f) = read_mesh_bytes(TRI.as_bytes(), Path::new("t.stl")).unwrap();
        assert_eq!(f, Format::StlAscii);
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
        assert_eq!(m.positions[1], glam::DVec3::X);
        let crlf = TRI.to_uppercase().replace('\n', "\r\n").replace(' ', "\t ");
        let (m, _) = read_mesh_bytes(crlf.as_bytes(), Path::new("t")).unwrap();
        assert_eq!(m.positions[2], glam::DVec3::Y);
    }

    #[test]
    fn ascii_quad_is_fanned() {
        let t = "solid\nfacet normal 0 0 1 outer loop vertex 0 0 0 vertex 1 0 0 vertex 1 1 0 vertex 0 1 0 \
            endloop endfacet endsolid";
        let (m, _) = read_mesh_bytes(t.as_bytes(), Path::new("q.stl")).unwrap();
        assert_eq!(m.triangles.len(), 2);
        assert_eq!(m.positions.len(), 6);
        assert_eq!(m.positions[3], glam::DVec3::ZERO);
        assert_eq!(m.positions[5], glam::DVec3::Y);
    }

    #[test]
    fn ascii_errors_have_lines() {
        let (l, m) = fail(&TRI.replace("vertex 1 0 0", "vertex 1 zero 0"));
        assert_eq!(l, Some(Location::Line(5)));
        assert!(m.contains("expected a number") && m.contains("zero"), "{m}");
        let (l, m) = fail(&TRI.replace("vertex 1 0 0", "vertex 1 0"));
        assert_eq!(l, Some(Location::Line(5)));
        assert!(m.contains("vertex z coordinate"), "{m}");
        let (l, m) = fail(&TRI.replace("vertex 0 1 0", "vertex 0 nan 0"));
        assert_eq!(l, Some(Location::Line(6)));
        assert!(m.contains("not finite"), "{m}");
        let (l, m) = fail(&TRI.replace("endloop", "endlop"));
        assert_eq!(l, Some(Location::Line(7)));
        assert!(m.contains("\"endlop\""), "{m}");
        let (l, m) = fail(&TRI.replace(" endfacet\n", ""));
        assert_eq!(l, Some(Location::Line(8)));
        assert!(m.contains("endfacet"), "{m}");
        let (l, m) = fail(&TRI.replace("endsolid t\n", ""));
        assert_eq!(l, Some(Location::Line(8)));
        assert!(m.contains("unterminated solid"), "{m}");
        let (l, m) = fail(&TRI[..TRI.find("  endloop").unwrap()]);
        assert_eq!(l, Some(Location::Line(6)));
        assert!(m.contains("end of file inside the facet begun on line 2"), "{m}");
        let (l, m) = fail(&TRI.replace("   vertex 0 1 0\n", ""));
        assert_eq!(l, Some(Location::Line(6)));
        assert!(m.contains("at least 3 vertices"), "{m}");
        let (l, m) = fail(&format!("{TRI}garbage\n"));
        assert_eq!(l, Some(Location::Line(10)));
        assert!(m.contains("garbage"), "{m}");
    }

    #[test]
    fn several_solids_and_nan_normal() {
        let two = format!("{}{}", TRI, TRI.replace("normal 0 0 1", "normal nan nan nan"));
        let (m, _) = read_mesh_bytes(two.as_bytes(), Path::new("t.stl")).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2], [3, 4, 5]]);
        let (_, msg) = fail("solid\nendsolid\n");
        assert!(msg.contains("no triangles"), "{msg}");
    }

    fn binary(n_claimed: u32, tris: &[[f32; 9]], header: &[u8]) -> Vec<u8> {
        let mut b = vec![b' '; 80];
        b[..header.len()].copy_from_slice(header);
        b.extend_from_slice(&n_claimed.to_le_bytes());
        for t in tris {
            b.extend_from_slice(&[0u8; 12]);
            t.iter().for_each(|x| b.extend_from_slice(&x.to_le_bytes()));
            b.extend_from_slice(&[0, 0]);
        }
        b
    }

    #[test]
    fn binary_basic_solid_header_and_trailing() {
        let t = [
            [0., 0., 0., 1., 0., 0., 0., 1., 0.],
            [1., 1., 1., 2., 1., 1., 1., 2., 1.],
        ];
        let b = binary(2, &t, b"solid by some exporter");
        let (m, f) = read_mesh_bytes(&b, Path::new("x.bin")).unwrap();
        assert_eq!(f, Format::StlBinary);
        assert_eq!(m.triangles, vec![[0, 1, 2], [3, 4, 5]]);
        assert_eq!(m.positions[4], glam::DVec3::new(2., 1., 1.));
        let mut longer = b.clone();
        longer.extend_from_slice(b"xyz");
        let (m, f) = read_mesh_bytes(&longer, Path::new("x.stl")).unwrap();
        assert_eq!((f, m.triangles.len()), (Format::StlBinary, 2));
        assert!(
            m.warnings.iter().any(|w| w.contains("3 bytes after")),
            "{:?}",
            m.warnings
        );
    }

    #[test]
    fn binary_errors_have_offsets() {
        let t = [[0., 0., 0., 1., 0., 0., 0., 1., 0.]; 2];
        let b = binary(3, &t, b"conefit");
        let e = read_mesh_bytes(&b, Path::new("x.stl")).unwrap_err();
        assert_eq!(e.location, Some(super::super::Location::Byte(80)));
        assert!(
            e.message.contains("claims 3 triangles") && e.message.contains("234 bytes"),
            "{}",
            e.message
        );
        assert!(e.message.contains("only 184 bytes"), "{}", e.message);
        let mut t2 = t;
        t2[1][5] = f32::INFINITY;
        let e = read_mesh_bytes(&binary(2, &t2, b""), Path::new("x.stl")).unwrap_err();
        assert_eq!(e.location, Some(Location::Byte(84 + 50 + 12 + 12 + 8)));
        assert!(
            e.message.contains("triangle 2 of 2, vertex 2") && e.message.contains("not finite"),
            "{}",
            e.message
        );
        let e = read_mesh_bytes(&binary(0, &[], b""), Path::new("x.stl")).unwrap_err();
        assert!(e.message.contains("no triangles"), "{}", e.message);
        let e = read_mesh_bytes(&[1u8; 60], Path::new("x.stl")).unwrap_err();
        assert!(e.message.contains("too short for a binary STL"), "{}", e.message);
    }
}
