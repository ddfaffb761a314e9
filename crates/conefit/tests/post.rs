//! The G-code post (`export::post`, program.nc): for every kinematics offered, the angles it chooses turn back
//! into the tool axis of the CL data to 1e-9; a continuous rotary winds on rather than unwinding inside a cut; a
//! path through the singularity (the tool along the outer axis) passes the inner axis through zero instead of
//! spinning the outer one; an axis out of the limits is refused; and program.nc holds the program's positions
//! in order, with G20/G21 from the model's unit and inverse-time feeds.

mod common;

use common::general_case;
use conefit::export::post::machine::Machine;
use conefit::export::post::{angles, write_gcode, PostOptions};
use conefit::export::toolpath::tool_positions;
use conefit::geom::DVec3;
use conefit::rng::SplitMix64;
use conefit::surface::unit::LengthUnit;

fn machines() -> Vec<Machine> {
    let mut out: Vec<Machine> = Machine::PRESETS.iter().map(|n| Machine::preset(n).unwrap()).collect();
    // A machine file: a tilted B head on a C table (axes not orthogonal to each other, nor to z).
    let text = "name = \"skew\"\nkinematics = \"head-table\"\n[[rotary]]\nname = \"C\"\naxis = [0, 0.1, 1]\n\
                [[rotary]]\nname = \"B\"\naxis = [0, 1, 0.2]\nlimits = [-100, 100]\n";
    out.push(Machine::from_toml(text, "skew.toml").unwrap());
    out
}

#[test]
fn every_kinematics_inverts_to_the_tool_axis() {
    let mut rng = SplitMix64::new(7);
    for m in machines() {
        let mut reached = 0;
        for _ in 0..2000 {
            // Random unit axes in the upper half space and a little below.
            let v = loop {
                let v = DVec3::new(
                    2.0 * rng.next_f64() - 1.0,
                    2.0 * rng.next_f64() - 1.0,
                    2.0 * rng.next_f64() - 0.6,
                );
                if v.length() > 0.1 && v.length() < 1.0 {
                    break v.normalize();
                }
            };
            for &(o, i) in &m.solutions(v, 0.0) {
                assert!(m.axis(o, i).distance(v) < 1e-9, "{}: {v} -> ({o}, {i})", m.name);
            }
            if let Some((o, i)) = angles(&m, &[v], None)[0] {
                reached += 1;
                assert!(m.axis(o, i).distance(v) < 1e-9, "{}: {v}", m.name);
                if let Some((lo, hi)) = m.rotary[1].limits {
                    assert!(i >= lo - 1e-9 && i <= hi + 1e-9);
                }
            }
        }
        assert!(reached > 1000, "{}: {reached} of 2000 reached", m.name);
    }
}

#[test]
fn a_continuous_axis_winds_on_and_the_singularity_does_not_spin() {
    let m = Machine::preset("ac-table").unwrap();
    // Three turns of a tool tilted 30 degrees about z: C winds on past 360, no step larger than the path's.
    let axes: Vec<DVec3> = (0..=1080)
        .map(|d| {
            let t = (d as f64).to_radians();
            DVec3::new(0.5 * t.cos(), 0.5 * t.sin(), 0.75f64.sqrt())
        })
        .collect();
    let a: Vec<(f64, f64)> = angles(&m, &axes, None).into_iter().map(Option::unwrap).collect();
    for (k, w) in a.windows(2).enumerate() {
        assert!(
            (w[1].0 - w[0].0).abs() < 1.5 && (w[1].1 - w[0].1).abs() < 1e-6,
            "step {k}: {w:?}"
        );
        assert!(m.axis(w[1].0, w[1].1).distance(axes[k + 1]) < 1e-9);
    }
    assert!(
        (a.last().unwrap().0 - a[0].0).abs() > 1000.0,
        "C wound on through three turns"
    );
    // Through the pole in the xz plane: A passes through zero to the other sign, C stays put.
    let axes: Vec<DVec3> = (-20..=20)
        .rev()
        .map(|d| {
            let t = (d as f64).to_radians();
            DVec3::new(t.sin(), 0.0, t.cos())
        })
        .collect();
    let a: Vec<(f64, f64)> = angles(&m, &axes, None).into_iter().map(Option::unwrap).collect();
    for (k, w) in a.windows(2).enumerate() {
        assert!((w[1].0 - w[0].0).abs() < 1e-6, "C moved at step {k}: {w:?}");
        assert!(m.axis(w[1].0, w[1].1).distance(axes[k + 1]) < 1e-9);
    }
    assert!(
        a[0].1 * a.last().unwrap().1 < 0.0,
        "A changed sign: {:?} {:?}",
        a[0],
        a.last()
    );
    // An axis beyond A's limits (more than 120 degrees from z) cannot be reached.
    assert_eq!(angles(&m, &[DVec3::new(0.0, 0.8, -0.6).normalize()], None), vec![None]);
}

#[test]
fn program_nc_holds_the_programs_positions_with_units_and_feeds() {
    let case = general_case((121, 76));
    let mut fit = common::fit(&case);
    let nz = case.surface.normalization;
    let machine = Machine::preset("ac-table").unwrap();
    let post = PostOptions {
        machine: machine.clone(),
        feed: 500.0,
    };
    // The poses of the program in order: approach, positions, retract, lifted link points.
    let program = &fit.atlas.program;
    let mut poses: Vec<(DVec3, DVec3)> = Vec::new();
    for (n, &k) in program.order.iter().enumerate() {
        let a = program.approaches[n].poses[0];
        poses.push((nz.to_model(a.0), a.1));
        poses.extend(
            tool_positions(&fit.atlas.patches[k].motion, &nz, fit.tolerance())
                .iter()
                .map(|p| (p.point, p.axis)),
        );
        let r = program.retracts[n].poses[1];
        poses.push((nz.to_model(r.0), r.1));
        if let Some(l) = program.links.get(n) {
            poses.extend(
                l.path.poses[1..l.path.poses.len() - 1]
                    .iter()
                    .map(|p| (nz.to_model(p.0), p.1)),
            );
        }
    }
    for (unit, code) in [
        (LengthUnit::Mm, Some("G21")),
        (LengthUnit::Inch, Some("G20")),
        (LengthUnit::Unknown, None),
    ] {
        fit.unit = unit;
        let mut out = Vec::new();
        write_gcode(&mut out, &fit, &post).unwrap();
        let text = String::from_utf8(out).unwrap();
        let first = text
            .lines()
            .find(|l| l.starts_with("G9") || l.starts_with("G2"))
            .unwrap();
        match code {
            Some(c) => assert!(first.starts_with(&format!("{c} G90")), "{first}"),
            None => assert!(first.starts_with("G90") && text.contains("UNITS UNKNOWN")),
        }
        let moves: Vec<&str> = text
            .lines()
            .filter(|l| l.starts_with("G0 ") || l.starts_with("G1 "))
            .collect();
        assert_eq!(moves.len(), poses.len(), "one block a pose");
        let word = |l: &str, c: char| -> f64 {
            l.split_whitespace().find(|w| w.starts_with(c)).unwrap()[1..]
                .parse()
                .unwrap()
        };
        // Four decimals in millimetres, five in inches and in an unknown unit: the rounding of three coordinates.
        let rounding = if unit == LengthUnit::Mm { 1e-4 } else { 1e-5 };
        for (i, (l, (tip, axis))) in moves.iter().zip(&poses).enumerate() {
            let (x, y, z) = (word(l, 'X'), word(l, 'Y'), word(l, 'Z'));
            assert!(DVec3::new(x, y, z).distance(*tip) < rounding, "block {i}: {l}");
            let back = machine.axis(word(l, 'C'), word(l, 'A'));
            // Six decimals of a degree in the file.
            assert!(back.distance(*axis) < 1e-7, "block {i}: {l}: {back} vs {axis}");
            if l.starts_with("G1 ") {
                assert!(word(l, 'F') > 0.0);
            }
        }
        assert!(text.contains("G43.4") && text.trim_end().ends_with('%'));
    }
    // The angles themselves, not rounded: to 1e-9.
    let axes: Vec<DVec3> = poses.iter().map(|p| p.1).collect();
    for (a, v) in angles(&machine, &axes, None).iter().zip(&axes) {
        let (o, i) = a.unwrap();
        assert!(machine.axis(o, i).distance(*v) < 1e-9);
    }
}
