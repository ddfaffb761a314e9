//! The valid files the fuzzing starts from: a doubly curved grid as ASCII and binary STL, OBJ (polygons and
//! every index form), ASCII and binary PLY; a trimmed rational bicubic IGES patch with a hole and the patch alone;
//! a curved STEP B-spline face with a hole and a rational quarter cylinder.

/// A doubly curved 6 x 5 grid of points.
pub fn grid() -> (Vec<[f64; 3]>, Vec<[usize; 4]>) {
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

pub fn triangles() -> Vec<[[f64; 3]; 3]> {
    let (p, quads) = grid();
    quads
        .iter()
        .flat_map(|q| [[p[q[0]], p[q[1]], p[q[2]]], [p[q[0]], p[q[2]], p[q[3]]]])
        .collect()
}

pub fn stl_ascii() -> Vec<u8> {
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

pub fn stl_binary() -> Vec<u8> {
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

pub fn obj() -> Vec<u8> {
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

pub fn ply_ascii() -> Vec<u8> {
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

pub fn ply_binary() -> Vec<u8> {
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
pub struct Ent {
    etype: u32,
    dependent: bool,
    params: Vec<String>,
}

/// An IGES 5.3 file of these entities (the k-th at directory line 2k + 1).
pub fn iges(ents: &[Ent]) -> Vec<u8> {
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

pub fn nums(xs: &[f64]) -> Vec<String> {
    xs.iter().map(|x| format!("{x:?}")).collect()
}

/// A rational bicubic patch over [0, 1]^2 whose sixth weight is `w` (the others 1), i along u fastest.
pub fn patch128(w: f64) -> Vec<String> {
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
pub fn curve126(degree: usize, knots: &[f64], w: Option<&[f64]>, pts: &[[f64; 2]]) -> Vec<String> {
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
pub fn iges_trimmed() -> Vec<u8> {
    iges_trimmed_by([[0.05, 0.05], [0.95, 0.05], [0.95, 0.95], [0.05, 0.95], [0.05, 0.05]])
}

/// The patch trimmed by the polygon `rect` (closed: the last point is the first) with a circular hole.
pub fn iges_trimmed_by(rect: [[f64; 2]; 5]) -> Vec<u8> {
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
pub fn iges_untrimmed_with(w: f64) -> Vec<u8> {
    iges(&[Ent {
        etype: 128,
        dependent: false,
        params: patch128(w),
    }])
}

pub fn iges_untrimmed() -> Vec<u8> {
    iges_untrimmed_with(2.0)
}

pub fn step(body: &str) -> Vec<u8> {
    format!(
        "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('fuzz'),'2;1');\nFILE_NAME('f.step','2024-01-01T00:00:00',\
         ('me'),(''),'','','');\nFILE_SCHEMA(('AUTOMOTIVE_DESIGN {{ 1 0 10303 214 1 1 1 1 }}'));\nENDSEC;\nDATA;\n\
         {body}ENDSEC;\nEND-ISO-10303-21;\n"
    )
    .into_bytes()
}

/// A curved bicubic B-spline face over [0, 10]^2 with a square outer bound and a square hole.
pub fn step_face() -> Vec<u8> {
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
pub fn step_cylinder() -> Vec<u8> {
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
