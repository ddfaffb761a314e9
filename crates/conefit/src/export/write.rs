//! Writing triangle meshes (binary STL, binary PLY, OBJ), atomically.
//!
//! The format writers take any `Write`; pass a buffered one (as [`write_atomic`] does). They check every index
//! against the positions and return `InvalidInput` rather than panic.

use glam::DVec3;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// A mesh file that could not be written. Displays as "PATH: message".
#[derive(Clone, Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct WriteError {
    /// The file or directory that could not be written.
    pub path: PathBuf,
    /// What went wrong.
    pub message: String,
}

fn invalid(message: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, message)
}

fn check_indices(positions: &[DVec3], triangles: &[[u32; 3]]) -> io::Result<()> {
    let n = positions.len();
    match triangles
        .iter()
        .enumerate()
        .find(|(_, t)| t.iter().any(|&i| i as usize >= n))
    {
        Some((k, t)) => Err(invalid(format!("triangle {k} {t:?} refers past the {n} positions"))),
        None => Ok(()),
    }
}

/// Writes a binary STL: an 80-byte header (beginning "conefit", never "solid"), the count, and per triangle its
/// unit face normal (zero for a degenerate triangle), three vertices as f32 and a zero attribute.
pub fn write_stl_binary<W: Write + ?Sized>(w: &mut W, positions: &[DVec3], triangles: &[[u32; 3]]) -> io::Result<()> {
    check_indices(positions, triangles)?;
    let count = u32::try_from(triangles.len())
        .map_err(|_| invalid(format!("{} triangles are too many for binary STL", triangles.len())))?;
    let mut header = [b' '; 80];
    let text = b"conefit binary STL";
    header[..text.len()].copy_from_slice(text);
    w.write_all(&header)?;
    w.write_all(&count.to_le_bytes())?;
    let mut buf = Vec::with_capacity(50 * 1024);
    for chunk in triangles.chunks(1024) {
        buf.clear();
        for t in chunk {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            let normal = (b - a).cross(c - a).normalize_or_zero();
            for p in [normal, a, b, c] {
                for x in p.to_array() {
                    buf.extend_from_slice(&(x as f32).to_le_bytes());
                }
            }
            buf.extend_from_slice(&[0, 0]);
        }
        w.write_all(&buf)?;
    }
    Ok(())
}

/// Writes a binary little-endian PLY: `double` x y z, optionally `uchar` red green blue per vertex, and faces as
/// `property list uchar int vertex_indices`.
pub fn write_ply_binary<W: Write + ?Sized>(
    w: &mut W,
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    colors: Option<&[[u8; 3]]>,
) -> io::Result<()> {
    write_ply_binary_with(w, positions, triangles, colors, &[])
}

/// A per-vertex scalar property of a PLY file: its name and one value per vertex.
#[derive(Clone, Copy, Debug)]
pub enum PlyScalar<'a> {
    /// `property double NAME`.
    Double(&'a str, &'a [f64]),
    /// `property int NAME`.
    Int(&'a str, &'a [i32]),
    /// `property uchar NAME`.
    Uchar(&'a str, &'a [u8]),
}

impl PlyScalar<'_> {
    fn name(&self) -> &str {
        match self {
            PlyScalar::Double(n, _) | PlyScalar::Int(n, _) | PlyScalar::Uchar(n, _) => n,
        }
    }

    fn len(&self) -> usize {
        match self {
            PlyScalar::Double(_, v) => v.len(),
            PlyScalar::Int(_, v) => v.len(),
            PlyScalar::Uchar(_, v) => v.len(),
        }
    }

    fn header(&self) -> String {
        let ty = match self {
            PlyScalar::Double(..) => "double",
            PlyScalar::Int(..) => "int",
            PlyScalar::Uchar(..) => "uchar",
        };
        format!("property {ty} {}\n", self.name())
    }

    fn push(&self, k: usize, buf: &mut Vec<u8>) {
        match self {
            PlyScalar::Double(_, v) => buf.extend_from_slice(&v[k].to_le_bytes()),
            PlyScalar::Int(_, v) => buf.extend_from_slice(&v[k].to_le_bytes()),
            PlyScalar::Uchar(_, v) => buf.push(v[k]),
        }
    }
}

/// [`write_ply_binary`] with further per-vertex scalar properties after the colours (numbers, not only colours:
/// the signed error, the covering patch), one value per vertex each.
pub fn write_ply_binary_with<W: Write + ?Sized>(
    w: &mut W,
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    colors: Option<&[[u8; 3]]>,
    scalars: &[PlyScalar],
) -> io::Result<()> {
    check_indices(positions, triangles)?;
    if let Some(s) = scalars.iter().find(|s| s.len() != positions.len()) {
        return Err(invalid(format!(
            "{} values of '{}' for {} positions",
            s.len(),
            s.name(),
            positions.len()
        )));
    }
    if let Some(c) = colors {
        if c.len() != positions.len() {
            return Err(invalid(format!(
                "{} colours for {} positions",
                c.len(),
                positions.len()
            )));
        }
    }
    if positions.len() > i32::MAX as usize {
        return Err(invalid(format!(
            "{} positions are too many for PLY int indices",
            positions.len()
        )));
    }
    let mut header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment written by conefit\nelement vertex {}\n\
         property double x\nproperty double y\nproperty double z\n",
        positions.len()
    );
    if colors.is_some() {
        header.push_str("property uchar red\nproperty uchar green\nproperty uchar blue\n");
    }
    for s in scalars {
        header.push_str(&s.header());
    }
    header.push_str(&format!(
        "element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        triangles.len()
    ));
    w.write_all(header.as_bytes())?;
    let mut buf = Vec::with_capacity(32 * 1024);
    for (k, p) in positions.iter().enumerate() {
        for x in p.to_array() {
            buf.extend_from_slice(&x.to_le_bytes());
        }
        if let Some(c) = colors {
            buf.extend_from_slice(&c[k]);
        }
        for s in scalars {
            s.push(k, &mut buf);
        }
        if buf.len() >= 32 * 1024 - 32 - 8 * scalars.len() {
            w.write_all(&buf)?;
            buf.clear();
        }
    }
    for t in triangles {
        buf.push(3);
        for i in t {
            buf.extend_from_slice(&(*i as i32).to_le_bytes());
        }
        if buf.len() >= 32 * 1024 - 16 {
            w.write_all(&buf)?;
            buf.clear();
        }
    }
    w.write_all(&buf)
}

/// Writes a Wavefront OBJ: `v x y z` (shortest text that reads back the same f64) and `f a b c` (1-based).
pub fn write_obj<W: Write + ?Sized>(w: &mut W, positions: &[DVec3], triangles: &[[u32; 3]]) -> io::Result<()> {
    check_indices(positions, triangles)?;
    writeln!(
        w,
        "# written by conefit: {} vertices, {} triangles",
        positions.len(),
        triangles.len()
    )?;
    for p in positions {
        writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
    }
    for t in triangles {
        writeln!(
            w,
            "f {} {} {}",
            u64::from(t[0]) + 1,
            u64::from(t[1]) + 1,
            u64::from(t[2]) + 1
        )?;
    }
    Ok(())
}

/// Removes the temporary file unless disarmed, also when the writer panics.
struct TempGuard(Option<PathBuf>);

impl Drop for TempGuard {
    fn drop(&mut self) {
        if let Some(p) = self.0.take() {
            let _ = fs::remove_file(p);
        }
    }
}

fn create_temp(path: &Path) -> io::Result<(File, PathBuf)> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let pid = std::process::id();
    let mut attempt = 0u32;
    loop {
        let temp = dir.join(format!(".{name}.{pid}.{attempt}.tmp"));
        match OpenOptions::new().write(true).create_new(true).open(&temp) {
            Ok(f) => return Ok((f, temp)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists && attempt < 1000 => attempt += 1,
            Err(e) => return Err(e),
        }
    }
}

/// Writes a file atomically: `f` writes into a buffered temporary file in the same directory, which is flushed,
/// synced and renamed over `path` only if everything succeeded; on any failure it is removed, so `path` is never
/// left half-written (an existing file there stays as it was).
pub fn write_atomic(path: &Path, f: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> Result<(), WriteError> {
    let error = |what: &str, e: io::Error| WriteError {
        path: path.to_path_buf(),
        message: format!("{what}: {e}"),
    };
    let (file, temp) = create_temp(path).map_err(|e| error("cannot create a temporary file next to it", e))?;
    let mut guard = TempGuard(Some(temp.clone()));
    let mut w = BufWriter::with_capacity(1 << 16, file);
    f(&mut w).map_err(|e| error("cannot write", e))?;
    let file = w.into_inner().map_err(|e| error("cannot write", e.into_error()))?;
    file.sync_all().map_err(|e| error("cannot write", e))?;
    drop(file);
    fs::rename(&temp, path).map_err(|e| error("cannot move the finished file into place", e))?;
    guard.0 = None;
    Ok(())
}

/// Writes a mesh in the format its extension names (case-insensitive): `.stl` binary STL, `.ply` binary PLY,
/// `.obj` OBJ; atomically.
pub fn write_mesh(path: &Path, positions: &[DVec3], triangles: &[[u32; 3]]) -> Result<(), WriteError> {
    let ext = crate::surface::extension(path);
    match ext.as_str() {
        "stl" => write_atomic(path, |w| write_stl_binary(w, positions, triangles)),
        "ply" => write_atomic(path, |w| write_ply_binary(w, positions, triangles, None)),
        "obj" => write_atomic(path, |w| write_obj(w, positions, triangles)),
        _ => {
            let found = if ext.is_empty() {
                "no extension".to_string()
            } else {
                format!("the extension \".{ext}\"")
            };
            Err(WriteError {
                path: path.to_path_buf(),
                message: format!("cannot choose a mesh format from {found}: use .stl, .ply or .obj"),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetra() -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let p = vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::new(0.1, 0.2, 1.0 / 3.0)];
        (p, vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]])
    }

    #[test]
    fn stl_layout() {
        let (p, t) = tetra();
        let mut out = Vec::new();
        write_stl_binary(&mut out, &p, &t).unwrap();
        assert_eq!(out.len(), 84 + 50 * 4);
        assert!(out.starts_with(b"conefit"));
        assert_eq!(u32::from_le_bytes(out[80..84].try_into().unwrap()), 4);
        let f = |o: usize| f32::from_le_bytes(out[o..o + 4].try_into().unwrap());
        // First triangle 0, 2, 1 lies in z = 0 facing -z.
        assert_eq!([f(84), f(88), f(92)], [0.0, 0.0, -1.0]);
        assert_eq!([f(84 + 24), f(84 + 28)], [0.0, 1.0]);
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let (p, _) = tetra();
        let mut out = Vec::new();
        let e = write_stl_binary(&mut out, &p, &[[0, 1, 4]]).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidInput);
        assert!(write_obj(&mut out, &p, &[[9, 1, 2]]).is_err());
        assert!(write_ply_binary(&mut out, &p, &[[0, 1, 2]], Some(&[[1, 2, 3]])).is_err());
    }

    #[test]
    fn degenerate_normal_is_zero() {
        let p = [DVec3::ZERO, DVec3::X, DVec3::X * 2.0];
        let mut out = Vec::new();
        write_stl_binary(&mut out, &p, &[[0, 1, 2]]).unwrap();
        assert!(out[84..96].iter().all(|&b| b == 0));
    }

    #[test]
    fn obj_text() {
        let (p, t) = tetra();
        let mut out = Vec::new();
        write_obj(&mut out, &p, &t[..1]).unwrap();
        let s = String::from_utf8(out).unwrap();
        assert!(s.contains("\nv 0.1 0.2 0.3333333333333333\n"), "{s}");
        assert!(s.ends_with("\nf 1 3 2\n"), "{s}");
    }

    #[test]
    fn atomic_failure_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.stl");
        fs::write(&path, b"old").unwrap();
        let e = write_atomic(&path, |w| {
            w.write_all(b"partial")?;
            Err(io::Error::other("disk on fire"))
        })
        .unwrap_err();
        assert!(e.to_string().starts_with(&format!("{}: ", path.display())), "{e}");
        assert!(e.message.contains("disk on fire"), "{e}");
        assert_eq!(fs::read(&path).unwrap(), b"old");
        assert_eq!(
            fs::read_dir(dir.path()).unwrap().count(),
            1,
            "the temporary must be gone"
        );
        write_atomic(&path, |w| w.write_all(b"new")).unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"new");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn atomic_panic_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.obj");
        let r = std::panic::catch_unwind(|| {
            let _ = write_atomic(&path, |w| {
                w.write_all(b"x")?;
                panic!("writer bug")
            });
        });
        assert!(r.is_err());
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn atomic_into_missing_directory_fails_cleanly() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("nope").join("m.ply");
        let e = write_atomic(&path, |w| w.write_all(b"x")).unwrap_err();
        assert!(e.message.contains("temporary"), "{e}");
    }

    #[test]
    fn mesh_by_extension() {
        let dir = tempfile::tempdir().unwrap();
        let (p, t) = tetra();
        for name in ["a.STL", "b.Ply", "c.obj"] {
            write_mesh(&dir.path().join(name), &p, &t).unwrap();
        }
        let stl = fs::read(dir.path().join("a.STL")).unwrap();
        assert_eq!(stl.len(), 284);
        assert!(fs::read(dir.path().join("b.Ply"))
            .unwrap()
            .starts_with(b"ply\nformat binary_little_endian"));
        assert!(fs::read(dir.path().join("c.obj"))
            .unwrap()
            .starts_with(b"# written by conefit"));
        let e = write_mesh(&dir.path().join("d.off"), &p, &t).unwrap_err();
        assert!(
            e.message.contains(".off") && e.message.contains(".stl, .ply or .obj"),
            "{e}"
        );
        let e = write_mesh(&dir.path().join("noext"), &p, &t).unwrap_err();
        assert!(e.message.contains("no extension"), "{e}");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 3);
    }
}
