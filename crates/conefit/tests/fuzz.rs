//! Fuzzing the readers and the preparation of surfaces: a fixed-seed mutator over small valid STL (ASCII and
//! binary), OBJ, PLY (ASCII and binary), IGES and STEP files. Numbers are set to extreme values (weights of 1e12,
//! coordinates of 1e14, 1e-300, 1e308, NaN, counts of billions), digits and bytes are changed, lines
//! duplicated, files cut short; every case is read and prepared as `Surface::open` does (tessellation, welding,
//! topology, curvature, search tree) and queried. No case may panic, run away (each ends within
//! [`CASE_SECONDS`]) or make more triangles than its faces' cap allows. The same cases on every run: the seeds
//! are fixed.

use conefit::geom::DVec3;
use conefit::surface::nurbs::MAX_TRIANGLES;
use conefit::surface::read;
use conefit::synth::SplitMix64;
use conefit::{Surface, SurfaceOptions};
use std::path::Path;
use std::time::Instant;

/// The longest one case may take, seconds: a guard against runaway work (the cases take milliseconds), not a
/// benchmark.
const CASE_SECONDS: f64 = 5.0;

/// Numbers that drive work or break arithmetic when they stand where a coordinate, weight, knot, count or
/// degree is expected.
const EXTREMES: &[&str] = &[
    "1E12",
    "1E-12",
    "1E14",
    "-1E14",
    "1E-300",
    "1E300",
    "1E308",
    "-1E308",
    "0",
    "-0.",
    "0.5",
    "-1",
    "3",
    "31",
    "NaN",
    "inf",
    "999999999",
    "2147483647",
    "4294967296",
    "1E6",
];

/// A chord coarser than the default, so that each case's tessellation is small (the cap is what matters).
const CHORD: f64 = 1e-3;

/// Writes `bytes` to `dir/name` and opens it as the command line does, with the fuzzing chord; the surface and
/// the faces used (1 for a mesh), or the error's message.
fn open(dir: &Path, bytes: &[u8], name: &str) -> Result<(Surface, usize), String> {
    let path = dir.join(name);
    std::fs::write(&path, bytes).expect("a temporary file");
    let options = SurfaceOptions {
        chord: CHORD,
        ..Default::default()
    };
    let s = Surface::open(&path, &options).map_err(|e| e.to_string())?;
    let faces = s.exact.as_ref().map_or(1, |e| e.faces.len());
    Ok((s, faces))
}

/// One case: prepared (or refused) within the time bound, with at most the cap of triangles per face, and its
/// surface answers queries near and far. Whether it became a surface.
fn run_case(dir: &Path, bytes: &[u8], name: &str, what: &str) -> bool {
    let t = Instant::now();
    let result = open(dir, bytes, name);
    let seconds = t.elapsed().as_secs_f64();
    assert!(seconds < CASE_SECONDS, "{what}: {seconds:.1} s");
    match result {
        Ok((s, faces)) => {
            let n = s.mesh.triangles.len();
            assert!(n > 0 && n <= 2 * MAX_TRIANGLES * faces, "{what}: {n} triangles");
            assert!(s.mesh.positions.iter().all(|p| p.is_finite()), "{what}");
            let f = s.footpoint(s.mesh.positions[0] + DVec3::splat(0.01));
            assert!(f.distance.is_finite(), "{what}");
            let _ = s.footpoint(DVec3::new(1e300, -1e300, 1.0));
            true
        }
        Err(e) => {
            let path = dir.join(name).display().to_string();
            assert!(e.starts_with(&path), "{what}: the message names the file: {e}");
            false
        }
    }
}

fn pick<'a, T>(rng: &mut SplitMix64, items: &'a [T]) -> &'a T {
    &items[(rng.next_u64() % items.len() as u64) as usize]
}

fn below(rng: &mut SplitMix64, n: usize) -> usize {
    (rng.next_u64() % n.max(1) as u64) as usize
}

// ---------------------------------------------------------------------------------------------------------------
// The valid files

/// A doubly curved 6 x 5 grid of points.
fn grid() -> (Vec<[f64; 3]>, Vec<[usize; 4]>) {
    let mut p = Vec::new();
    for j in 0..5 {
        for i in 0..6 {
            let (x, y) = (i as f64 * 0.2, j as f64 * 0.25);
            p.push([x, y, 0.3 * (x * x - 0.5 * y * y)]);
        }
    }
    let mut quads = Vec::new();
    for j in 0..4 {
        for i in 0..5 {
            let a = j * 6 + i;
            quads.push([a, a + 1, a + 7, a + 6]);
        }
    }
    (p, quads)
}

fn triangles() -> Vec<[[f64; 3]; 3]> {
    let (p, quads) = grid();
    quads
        .iter()
        .flat_map(|q| [[p[q[0]], p[q[1]], p[q[2]]], [p[q[0]], p[q[2]], p[q[3]]]])
        .collect()
}

fn stl_ascii() -> Vec<u8> {
    let mut s = String::from("solid grid\n");
    for t in triangles() {
        s.push_str("facet normal 0 0 1\nouter loop\n");
        for v in t {
            s.push_str(&format!("vertex {} {} {}\n", v[0], v[1], v[2]));
        }
        s.push_str("endloop\nendfacet\n");
    }
    s.push_str("endsolid grid\n");
    s.into_bytes()
}

fn stl_binary() -> Vec<u8> {
    let t = triangles();
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&(t.len() as u32).to_le_bytes());
    for tri in t {
        b.extend_from_slice(&[0u8; 12]);
        for v in tri {
            for c in v {
                b.extend_from_slice(&(c as f32).to_le_bytes());
            }
        }
        b.extend_from_slice(&[0, 0]);
    }
    b
}

fn obj() -> Vec<u8> {
    let (p, quads) = grid();
    let mut s = String::from("# grid\n");
    for v in &p {
        s.push_str(&format!("v {} {} {}\n", v[0], v[1], v[2]));
    }
    for (k, q) in quads.iter().enumerate() {
        // Polygons, and the index forms i, i/j, i//k and negative ones.
        match k % 3 {
            0 => s.push_str(&format!("f {} {} {} {}\n", q[0] + 1, q[1] + 1, q[2] + 1, q[3] + 1)),
            1 => s.push_str(&format!(
                "f {}/1 {}/1 {}/1\nf {0}//2 {2}//2 {}//2\n",
                q[0] + 1,
                q[1] + 1,
                q[2] + 1,
                q[3] + 1
            )),
            _ => {
                let neg = |i: usize| i as i64 - p.len() as i64;
                s.push_str(&format!("f {} {} {} {}\n", neg(q[0]), neg(q[1]), neg(q[2]), neg(q[3])));
            }
        }
    }
    s.into_bytes()
}

fn ply_ascii() -> Vec<u8> {
    let (p, quads) = grid();
    let mut s = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
         element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        p.len(),
        quads.len()
    );
    for v in &p {
        s.push_str(&format!("{} {} {}\n", v[0], v[1], v[2]));
    }
    for q in &quads {
        s.push_str(&format!("4 {} {} {} {}\n", q[0], q[1], q[2], q[3]));
    }
    s.into_bytes()
}

fn ply_binary() -> Vec<u8> {
    let (p, quads) = grid();
    let mut b = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty double x\nproperty double y\n\
         property double z\nelement face {}\nproperty list uchar uint vertex_indices\nend_header\n",
        p.len(),
        quads.len()
    )
    .into_bytes();
    for v in &p {
        for c in v {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    for q in &quads {
        b.push(4);
        for &i in q {
            b.extend_from_slice(&(i as u32).to_le_bytes());
        }
    }
    b
}

/// An IGES entity: type, form, whether it is dependent, parameters (after the type).
struct Ent {
    etype: u32,
    dependent: bool,
    params: Vec<String>,
}

/// An IGES 5.3 file of these entities (the k-th at directory line 2k + 1).
fn iges(ents: &[Ent]) -> Vec<u8> {
    let mut lines = vec![format!("{:<72}S{:>7}", "conefit fuzz", 1)];
    let g = ",,7Hconefit,8Hfuzz.igs,7Hconefit,3H1.0,32,308,15,308,15,7Hconefit,1.,2,2HMM,1,0.01,\
             15H20240101.120000,1E-07,100.,6Htester,7Hconefit,11,0,15H20240101.120000;";
    let g: Vec<char> = g.chars().collect();
    for (k, c) in g.chunks(72).enumerate() {
        lines.push(format!("{:<72}G{:>7}", c.iter().collect::<String>(), k + 1));
    }
    let ng = lines.len() - 1;
    let (mut p, mut starts) = (Vec::new(), Vec::new());
    for (k, e) in ents.iter().enumerate() {
        let start = p.len() + 1;
        let mut tokens = vec![e.etype.to_string()];
        tokens.extend(e.params.iter().cloned());
        let mut chunks = vec![String::new()];
        let n = tokens.len();
        for (i, t) in tokens.into_iter().enumerate() {
            let t = t + if i + 1 == n { ";" } else { "," };
            if chunks.last().map_or(0, String::len) + t.len() > 64 {
                chunks.push(String::new());
            }
            if let Some(c) = chunks.last_mut() {
                c.push_str(&t);
            }
        }
        for c in chunks {
            p.push(format!("{c:<64} {:>7}P{:>7}", 2 * k + 1, p.len() + 1));
        }
        starts.push((start, p.len() + 1 - start));
    }
    let mut d = Vec::new();
    for (k, e) in ents.iter().enumerate() {
        let ((start, count), s1) = (starts[k], 2 * k + 1);
        let status = if e.dependent { "00010000" } else { "00000000" };
        d.push(format!(
            "{:>8}{start:>8}{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}{status:>8}D{s1:>7}",
            e.etype, 0, 0, 0, 0, 0, 0
        ));
        d.push(format!(
            "{:>8}{:>8}{:>8}{count:>8}{:>8}{:>24}{:>8}D{:>7}",
            e.etype,
            0,
            0,
            0,
            "",
            0,
            s1 + 1
        ));
    }
    let (nd, np) = (d.len(), p.len());
    lines.extend(d);
    lines.extend(p);
    lines.push(format!("S{:>7}G{ng:>7}D{nd:>7}P{np:>7}{:<40}T{:>7}", 1, "", 1));
    let mut s = lines.join("\n");
    s.push('\n');
    s.into_bytes()
}

fn nums(xs: &[f64]) -> Vec<String> {
    xs.iter().map(|x| format!("{x:?}")).collect()
}

/// A rational bicubic patch over [0, 1]^2 whose sixth weight is `w` (the others 1), i along u fastest.
fn patch128(w: f64) -> Vec<String> {
    let mut p: Vec<String> = ["3", "3", "3", "3", "0", "0", "0", "0", "0"].map(String::from).to_vec();
    let k = [0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0];
    p.extend(nums(&k));
    p.extend(nums(&k));
    p.extend(nums(&(0..16).map(|i| if i == 5 { w } else { 1.0 }).collect::<Vec<_>>()));
    for j in 0..4 {
        for i in 0..4 {
            let (x, y) = (i as f64 / 3.0, j as f64 / 3.0);
            p.extend(nums(&[
                x,
                y,
                0.2 * ((i as f64 - 1.5).powi(2) - (j as f64 - 1.5).powi(2)) / 2.25,
            ]));
        }
    }
    p.extend(nums(&[0.0, 1.0, 0.0, 1.0]));
    p
}

/// A planar B-spline curve (126) through `pts`, with its weights (None: polynomial).
fn curve126(degree: usize, knots: &[f64], w: Option<&[f64]>, pts: &[[f64; 2]]) -> Vec<String> {
    let n = pts.len();
    let mut p = vec![
        (n - 1).to_string(),
        degree.to_string(),
        "1".into(),
        "0".into(),
        if w.is_some() { "0" } else { "1" }.into(),
        "0".into(),
    ];
    p.extend(nums(knots));
    p.extend(w.map_or_else(|| vec!["1.".to_string(); n], nums));
    for q in pts {
        p.extend(nums(&[q[0], q[1], 0.0]));
    }
    p.extend(nums(&[knots[degree], knots[n], 0.0, 0.0, 1.0]));
    p
}

/// The patch trimmed by a rectangle (126 of degree 1) with a circular hole (rational 126).
fn iges_trimmed() -> Vec<u8> {
    iges_trimmed_by([[0.05, 0.05], [0.95, 0.05], [0.95, 0.95], [0.05, 0.95], [0.05, 0.05]])
}

/// The patch trimmed by the polygon `rect` (closed: the last point is the first) with a circular hole.
fn iges_trimmed_by(rect: [[f64; 2]; 5]) -> Vec<u8> {
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let dirs = [
        (1., 0.),
        (1., 1.),
        (0., 1.),
        (-1., 1.),
        (-1., 0.),
        (-1., -1.),
        (0., -1.),
        (1., -1.),
        (1., 0.),
    ];
    let circle: Vec<[f64; 2]> = dirs.iter().map(|&(x, y)| [0.5 + 0.2 * x, 0.5 + 0.2 * y]).collect();
    let w = [1., h, 1., h, 1., h, 1., h, 1.];
    let knots = [0., 0., 0., 1., 1., 2., 2., 3., 3., 4., 4., 4.];
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    iges(&[
        Ent {
            etype: 144,
            dependent: false,
            params: s(&["3", "1", "1", "5", "9"]),
        },
        Ent {
            etype: 128,
            dependent: true,
            params: patch128(2.0),
        },
        Ent {
            etype: 142,
            dependent: true,
            params: s(&["0", "3", "7", "0", "1"]),
        },
        Ent {
            etype: 126,
            dependent: true,
            params: curve126(1, &[0., 0., 1., 2., 3., 4., 4.], None, &rect),
        },
        Ent {
            etype: 142,
            dependent: true,
            params: s(&["0", "3", "11", "0", "1"]),
        },
        Ent {
            etype: 126,
            dependent: true,
            params: curve126(2, &knots, Some(&w), &circle),
        },
    ])
}

/// The patch alone (an untrimmed 128) with its sixth weight `w`.
fn iges_untrimmed_with(w: f64) -> Vec<u8> {
    iges(&[Ent {
        etype: 128,
        dependent: false,
        params: patch128(w),
    }])
}

fn iges_untrimmed() -> Vec<u8> {
    iges_untrimmed_with(2.0)
}

fn step(body: &str) -> Vec<u8> {
    format!(
        "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('fuzz'),'2;1');\nFILE_NAME('f.step','2024-01-01T00:00:00',\
         ('me'),(''),'','','');\nFILE_SCHEMA(('AUTOMOTIVE_DESIGN {{ 1 0 10303 214 1 1 1 1 }}'));\nENDSEC;\nDATA;\n\
         {body}ENDSEC;\nEND-ISO-10303-21;\n"
    )
    .into_bytes()
}

/// A curved bicubic B-spline face over [0, 10]^2 with a square outer bound and a square hole.
fn step_face() -> Vec<u8> {
    let mut body = String::new();
    for i in 0..4 {
        for j in 0..4 {
            let (x, y) = (i as f64 * 10.0 / 3.0, j as f64 * 10.0 / 3.0);
            let z = 0.1 * (x - 5.0) * (y - 5.0);
            body += &format!("#{}=CARTESIAN_POINT('',({x:?},{y:?},{z:?}));\n", 100 + 4 * i + j);
        }
    }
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
    body += &format!(
        "#30=B_SPLINE_SURFACE_WITH_KNOTS('',3,3,({}),.UNSPECIFIED.,.F.,.F.,.F.,(4,4),(4,4),(0.,1.),(0.,1.),\
         .UNSPECIFIED.);\n",
        rows.join(",")
    );
    // The bounds as POLY_LOOPs of points on the surface (projected by the reader).
    let s = |x: f64, y: f64| {
        let (u, v) = (x / 10.0, y / 10.0);
        let b = |t: f64| {
            [
                (1.0 - t).powi(3),
                3.0 * t * (1.0 - t).powi(2),
                3.0 * t * t * (1.0 - t),
                t.powi(3),
            ]
        };
        let (bu, bv) = (b(u), b(v));
        let mut z = 0.0;
        for (i, bi) in bu.iter().enumerate() {
            for (j, bj) in bv.iter().enumerate() {
                let (px, py) = (i as f64 * 10.0 / 3.0, j as f64 * 10.0 / 3.0);
                z += bi * bj * 0.1 * (px - 5.0) * (py - 5.0);
            }
        }
        format!("({x:?},{y:?},{z:?})")
    };
    let square = |first: usize, lo: f64, hi: f64| {
        let mut t = String::new();
        for (k, (x, y)) in [(lo, lo), (hi, lo), (hi, hi), (lo, hi)].into_iter().enumerate() {
            t += &format!("#{}=CARTESIAN_POINT('',{});\n", first + k, s(x, y));
        }
        t += &format!(
            "#{}=POLY_LOOP('',(#{},#{},#{},#{}));\n",
            first + 4,
            first,
            first + 1,
            first + 2,
            first + 3
        );
        t
    };
    body += &square(200, 1.0, 9.0);
    body += &square(210, 4.0, 6.0);
    body += "#220=FACE_OUTER_BOUND('',#204,.T.);\n#221=FACE_BOUND('',#214,.F.);\n\
             #222=ADVANCED_FACE('',(#220,#221),#30,.T.);\n";
    step(&body)
}

/// A rational quarter cylinder, bounded by two circles and two lines.
fn step_cylinder() -> Vec<u8> {
    let w2 = 2.0 * std::f64::consts::FRAC_1_SQRT_2;
    step(&format!(
        "#10=CARTESIAN_POINT('',(5.,0.,0.));\n#11=CARTESIAN_POINT('',(5.,0.,10.));\n\
         #12=CARTESIAN_POINT('',(5.,5.,0.));\n#13=CARTESIAN_POINT('',(5.,5.,10.));\n\
         #14=CARTESIAN_POINT('',(0.,5.,0.));\n#15=CARTESIAN_POINT('',(0.,5.,10.));\n\
         #30=(BOUNDED_SURFACE()\nB_SPLINE_SURFACE(2,1,((#10,#11),(#12,#13),(#14,#15)),.CYLINDRICAL_SURF.,.F.,.F.,.F.)\n\
         B_SPLINE_SURFACE_WITH_KNOTS((3,3),(2,2),(0.,1.),(0.,10.),.UNSPECIFIED.)\nGEOMETRIC_REPRESENTATION_ITEM()\n\
         RATIONAL_B_SPLINE_SURFACE(((1.,1.),({w2:.17},{w2:.17}),(4.,4.)))\nREPRESENTATION_ITEM('')\nSURFACE());\n\
         #40=CARTESIAN_POINT('',(5.,0.,2.));\n#41=CARTESIAN_POINT('',(0.,5.,2.));\n\
         #42=CARTESIAN_POINT('',(0.,5.,8.));\n#43=CARTESIAN_POINT('',(5.,0.,8.));\n\
         #44=VERTEX_POINT('',#40);\n#45=VERTEX_POINT('',#41);\n#46=VERTEX_POINT('',#42);\n#47=VERTEX_POINT('',#43);\n\
         #50=DIRECTION('',(0.,0.,1.));\n#51=DIRECTION('',(1.,0.,0.));\n\
         #52=CARTESIAN_POINT('',(0.,0.,2.));\n#53=CARTESIAN_POINT('',(0.,0.,8.));\n\
         #54=AXIS2_PLACEMENT_3D('',#52,#50,#51);\n#55=AXIS2_PLACEMENT_3D('',#53,#50,$);\n\
         #56=CIRCLE('',#54,5.);\n#57=CIRCLE('',#55,5.);\n\
         #58=VECTOR('',#50,6.);\n#59=LINE('',#41,#58);\n#60=LINE('',#40,#58);\n\
         #61=EDGE_CURVE('',#44,#45,#56,.T.);\n#62=EDGE_CURVE('',#45,#46,#59,.T.);\n\
         #63=EDGE_CURVE('',#47,#46,#57,.T.);\n#64=EDGE_CURVE('',#44,#47,#60,.T.);\n\
         #65=ORIENTED_EDGE('',*,*,#61,.T.);\n#66=ORIENTED_EDGE('',*,*,#62,.T.);\n\
         #67=ORIENTED_EDGE('',*,*,#63,.F.);\n#68=ORIENTED_EDGE('',*,*,#64,.F.);\n\
         #69=EDGE_LOOP('',(#65,#66,#67,#68));\n#70=FACE_BOUND('',#69,.T.);\n#71=ADVANCED_FACE('',(#70),#30,.F.);\n"
    ))
}

// ---------------------------------------------------------------------------------------------------------------
// Mutations

/// The byte ranges of the numbers of a text (runs of digits, signs, points and exponents holding a digit).
fn numbers(text: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < text.len() {
        let part = |c: u8| c.is_ascii_digit() || matches!(c, b'.' | b'-' | b'+' | b'E' | b'e' | b'D');
        if part(text[i]) && (i == 0 || !text[i - 1].is_ascii_alphabetic()) {
            let start = i;
            while i < text.len() && part(text[i]) {
                i += 1;
            }
            if text[start..i].iter().any(u8::is_ascii_digit) && (i == text.len() || !text[i].is_ascii_alphabetic()) {
                out.push((start, i));
            }
        } else {
            i += 1;
        }
    }
    out
}

/// Edits of a text file: numbers set to extremes or their digits changed, bytes deleted or inserted, a line
/// duplicated, the file cut short.
fn mutate_text(rng: &mut SplitMix64, mut b: Vec<u8>) -> (Vec<u8>, String) {
    let mut log = Vec::new();
    for _ in 0..1 + below(rng, 3) {
        let nums = numbers(&b);
        let op = below(rng, 10);
        match op {
            0..=4 if !nums.is_empty() => {
                let (s, e) = *pick(rng, &nums);
                let x = *pick(rng, EXTREMES);
                log.push(format!("{} -> {x}", String::from_utf8_lossy(&b[s..e])));
                b.splice(s..e, x.bytes());
            }
            5 if !nums.is_empty() => {
                let (s, e) = *pick(rng, &nums);
                let i = s + below(rng, e - s);
                if b[i].is_ascii_digit() {
                    b[i] = b'0' + below(rng, 10) as u8;
                    log.push(format!("digit at {i}"));
                }
            }
            6 if !b.is_empty() => {
                let i = below(rng, b.len());
                let e = (i + 1 + below(rng, 8)).min(b.len());
                b.drain(i..e);
                log.push(format!("delete {i}..{e}"));
            }
            7 => {
                let i = below(rng, b.len() + 1);
                let c = *pick(rng, b"0123456789,;.-+ \n()#E/");
                b.insert(i, c);
                log.push(format!("insert {:?} at {i}", c as char));
            }
            8 if !b.is_empty() => {
                let i = below(rng, b.len());
                let start = b[..i].iter().rposition(|&c| c == b'\n').map_or(0, |p| p + 1);
                let end = b[i..].iter().position(|&c| c == b'\n').map_or(b.len(), |p| i + p + 1);
                let line = b[start..end].to_vec();
                b.splice(start..start, line);
                log.push(format!("duplicate the line at {start}"));
            }
            _ => {
                let i = below(rng, b.len() + 1);
                if i > b.len() / 2 {
                    b.truncate(i);
                    log.push(format!("cut at {i}"));
                }
            }
        }
    }
    (b, log.join("; "))
}

/// Edits of a binary file after its `header` bytes: values set to extreme floats or huge integers, bytes
/// changed, the file cut short.
fn mutate_binary(rng: &mut SplitMix64, mut b: Vec<u8>, header: usize, width: usize) -> (Vec<u8>, String) {
    let mut log = Vec::new();
    for _ in 0..1 + below(rng, 3) {
        let slots = (b.len().saturating_sub(header)) / width;
        match below(rng, 6) {
            0..=2 if slots > 0 => {
                let at = header + width * below(rng, slots);
                let v: [u8; 8] = match below(rng, 8) {
                    0 => f64::NAN.to_le_bytes(),
                    1 => 1e14f64.to_le_bytes(),
                    2 => 1e300f64.to_le_bytes(),
                    3 => 1e-300f64.to_le_bytes(),
                    4 => (f32::MAX as f64).to_le_bytes(),
                    5 => u64::MAX.to_le_bytes(),
                    6 => 4_000_000_000u64.to_le_bytes(),
                    _ => (-1e14f64).to_le_bytes(),
                };
                let v = if width == 4 {
                    let x = f64::from_le_bytes(v);
                    let f = if below(rng, 4) == 0 {
                        (x as u64 as u32).to_le_bytes()
                    } else {
                        (x as f32).to_le_bytes()
                    };
                    f.to_vec()
                } else {
                    v.to_vec()
                };
                b[at..at + width].copy_from_slice(&v);
                log.push(format!("value at {at}"));
            }
            3 if !b.is_empty() => {
                let i = below(rng, b.len());
                b[i] = rng.next_u64() as u8;
                log.push(format!("byte at {i}"));
            }
            4 if b.len() > 84 => {
                // The STL triangle count (or PLY header bytes).
                let n = [u32::MAX, 18_000_000, 1 << 31, 0, 7][below(rng, 5)];
                b[80..84].copy_from_slice(&n.to_le_bytes());
                log.push(format!("count {n}"));
            }
            _ => {
                let i = below(rng, b.len() + 1);
                b.truncate(i);
                log.push(format!("cut at {i}"));
            }
        }
    }
    (b, log.join("; "))
}

/// The IGES cases: one parameter of one entity set to an extreme or its digits changed (the file stays well
/// formed, so the geometry is reached), or the text edited as any other.
fn mutate_iges(rng: &mut SplitMix64, build: fn() -> Vec<u8>) -> (Vec<u8>, String) {
    if below(rng, 4) == 0 {
        return mutate_text(rng, build());
    }
    // Rebuild with parameters replaced: the k-th number of the parameter section.
    let text = build();
    let p_start = text
        .split(|&c| c == b'\n')
        .take_while(|l| l.get(72) != Some(&b'P'))
        .map(|l| l.len() + 1)
        .sum::<usize>();
    let mut b = text.clone();
    let mut log = Vec::new();
    for _ in 0..1 + below(rng, 2) {
        // Numbers in the parameter data only (columns 1-64), replaced keeping the record 80 columns wide.
        let lines: Vec<(usize, usize)> = {
            let mut v = Vec::new();
            let mut at = p_start;
            for l in b[p_start..].split(|&c| c == b'\n') {
                if l.get(72) == Some(&b'P') {
                    v.push((at, at + 64));
                }
                at += l.len() + 1;
            }
            v
        };
        let (ls, le) = *pick(rng, &lines);
        let nums: Vec<(usize, usize)> = numbers(&b[ls..le]).into_iter().map(|(s, e)| (ls + s, ls + e)).collect();
        if nums.is_empty() {
            continue;
        }
        let (s, e) = *pick(rng, &nums);
        let x = *pick(rng, EXTREMES);
        let used = b[ls..le].iter().rposition(|&c| c != b' ').map_or(0, |p| p + 1);
        if used - (e - s) + x.len() > 64 {
            continue;
        }
        log.push(format!("{} -> {x}", String::from_utf8_lossy(&b[s..e])));
        let mut line: Vec<u8> = b[ls..ls + used].to_vec();
        line.splice(s - ls..e - ls, x.bytes());
        line.resize(64, b' ');
        b.splice(ls..le, line);
    }
    (b, log.join("; "))
}

// ---------------------------------------------------------------------------------------------------------------
// The runs

fn run(name: &str, cases: usize, seed: u64, mut case: impl FnMut(&mut SplitMix64) -> (Vec<u8>, String)) {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let mut rng = SplitMix64::new(seed);
    let (mut surfaces, mut errors) = (0, 0);
    let t = Instant::now();
    let mut slowest = (0.0f64, String::new());
    for k in 0..cases {
        let (bytes, log) = case(&mut rng);
        let what = format!("{name} case {k}: {log}");
        let tc = Instant::now();
        if run_case(dir.path(), &bytes, name, &what) {
            surfaces += 1;
        } else {
            errors += 1;
        }
        let seconds = tc.elapsed().as_secs_f64();
        if seconds > slowest.0 {
            slowest = (seconds, what);
        }
    }
    println!(
        "{name}: {surfaces} surfaces, {errors} errors in {:.1} s; the slowest, {:.2} s: {}",
        t.elapsed().as_secs_f64(),
        slowest.0,
        slowest.1
    );
    assert!(
        surfaces > 0 && errors > 0,
        "{name}: the mutations exercised one side only"
    );
}

#[test]
fn the_valid_files_are_surfaces() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    for (bytes, name) in [
        (stl_ascii(), "a.stl"),
        (stl_binary(), "b.stl"),
        (obj(), "c.obj"),
        (ply_ascii(), "d.ply"),
        (ply_binary(), "e.ply"),
        (iges_trimmed(), "f.igs"),
        (iges_untrimmed(), "g.igs"),
        (step_face(), "h.step"),
        (step_cylinder(), "i.step"),
    ] {
        let (s, _) = open(dir.path(), &bytes, name).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(s.mesh.triangles.len() >= 40, "{name}");
        assert!(s.source.warnings.is_empty(), "{name}: {:?}", s.source.warnings);
    }
}

#[test]
fn mutated_meshes_are_surfaces_or_errors_in_bounded_time() {
    run("m.stl", 300, 0xf022_0001, |r| mutate_text(r, stl_ascii()));
    run("m.stl", 300, 0xf022_0002, |r| mutate_binary(r, stl_binary(), 84, 4));
    run("m.obj", 300, 0xf022_0003, |r| mutate_text(r, obj()));
    run("m.ply", 300, 0xf022_0004, |r| mutate_text(r, ply_ascii()));
    let header = ply_binary()
        .windows(11)
        .position(|w| w == b"end_header\n")
        .map_or(0, |p| p + 11);
    run("m.ply", 300, 0xf022_0005, |r| mutate_binary(r, ply_binary(), header, 8));
}

#[test]
fn mutated_iges_files_are_surfaces_or_errors_in_bounded_time() {
    run("m.igs", 150, 0xf022_0011, |r| mutate_iges(r, iges_trimmed));
    run("m.igs", 100, 0xf022_0012, |r| mutate_iges(r, iges_untrimmed));
}

#[test]
fn mutated_step_files_are_surfaces_or_errors_in_bounded_time() {
    run("m.step", 150, 0xf022_0021, |r| mutate_text(r, step_face()));
    run("m.step", 100, 0xf022_0022, |r| mutate_text(r, step_cylinder()));
}

/// The extremes of the issue, each on its own: a weight of 1e12 and a trimming coordinate of 1e14 are refused
/// with a warning (the face listed without geometry; the face untrimmed), quickly.
#[test]
fn absurd_weights_and_trimming_coordinates_are_refused_quickly() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let t = Instant::now();
    let model = read::iges::read_iges(&iges_untrimmed_with(1e12), Path::new("w.igs")).expect("reads");
    assert!(model.faces[0].geometry.is_none());
    assert!(
        model.warnings.iter().any(|w| w.contains("ratio above")),
        "{:?}",
        model.warnings
    );
    let e = open(dir.path(), &iges_untrimmed_with(1e12), "w.igs")
        .err()
        .unwrap_or_default();
    assert!(e.contains("no B-spline face"), "{e}");
    // Within the ratio: a surface.
    assert!(open(dir.path(), &iges_untrimmed_with(1e3), "w3.igs").is_ok());
    let far = iges_trimmed_by([[0.05, 0.05], [1e14, 0.05], [0.95, 0.95], [0.05, 0.95], [0.05, 0.05]]);
    let (s, _) = open(dir.path(), &far, "t.igs").expect("a surface");
    assert!(
        s.source
            .warnings
            .iter()
            .any(|w| w.contains("not a boundary of this surface")),
        "{:?}",
        s.source.warnings
    );
    assert!(t.elapsed().as_secs_f64() < CASE_SECONDS);
}
