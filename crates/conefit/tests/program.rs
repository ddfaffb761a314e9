//! One linked program (`conefit::program`, program.apt): the selected patches in a nearest-next order, each
//! entered along its tool axis from the clearance and left the same way, and rapid links between them, every
//! move checked against the part. Known answers: on an exact envelope (an open sheet with the tool on one side)
//! moving straight up the tool axis from any position of a patch is free; a wall across a direct link makes it
//! cut (the link is lifted over a low wall, and marked NOT collision-free behind a tall one); and program.apt
//! holds exactly the approach point, the patch positions and the retract point of each patch in order, with
//! the lifted links' points between.

mod common;

use common::{general_case, TOL};
use conefit::collision::{CheckMesh, CheckPart, Checker};
use conefit::export::toolpath::{read_apt, tool_positions, write_program};
use conefit::geom::DVec3;
use conefit::program::{plan, Pose};
use conefit::synth::ExactCase;
use conefit::Fit;
use std::sync::OnceLock;

fn fixture() -> &'static (ExactCase, Fit) {
    static F: OnceLock<(ExactCase, Fit)> = OnceLock::new();
    F.get_or_init(|| {
        let case = general_case((121, 76));
        let fit = common::fit(&case);
        assert!(
            fit.atlas.selected.len() >= 2,
            "the fixture needs two selected patches to link"
        );
        (case, fit)
    })
}

fn close(a: Pose, b: Pose) -> bool {
    a.0.distance(b.0) < 1e-12 && a.1.distance(b.1) < 1e-12
}

#[test]
fn the_fits_program_orders_every_selected_patch_and_its_axis_moves_are_free() {
    let (_, fit) = fixture();
    let (atlas, program) = (&fit.atlas, &fit.atlas.program);
    let mut order = program.order.clone();
    order.sort_unstable();
    let mut selected = atlas.selected.clone();
    selected.sort_unstable();
    assert_eq!(order, selected);
    assert_eq!(program.order[0], atlas.selected[0], "the largest gain first");
    assert!(program.checked);
    // The default clearance is the tool's axis length.
    assert!((program.clearance - fit.internal_tool().cone.length).abs() < 1e-15);
    for (n, &k) in program.order.iter().enumerate() {
        let motion = &atlas.patches[k].motion;
        let (t0, t1) = motion.range();
        let (p0, q0) = motion.axis(t0);
        let (p1, q1) = motion.axis(t1);
        let (a, r) = (&program.approaches[n], &program.retracts[n]);
        let axis0 = (q0 - p0).normalize();
        let axis1 = (q1 - p1).normalize();
        assert!(close(a.poses[1], (p0, axis0)) && close(a.poses[0], (p0 + program.clearance * axis0, axis0)));
        assert!(close(r.poses[0], (p1, axis1)) && close(r.poses[1], (p1 + program.clearance * axis1, axis1)));
        // Straight up the axis, away from an open sheet the tool stands on: nothing to hit.
        assert_eq!(
            (a.collision_free, r.collision_free),
            (Some(true), Some(true)),
            "patch {k}"
        );
    }
    assert_eq!(program.links.len(), program.order.len() - 1);
    for (n, l) in program.links.iter().enumerate() {
        assert_eq!((l.from, l.to), (program.order[n], program.order[n + 1]));
        assert!(close(l.path.poses[0], program.retracts[n].poses[1]));
        assert!(close(*l.path.poses.last().unwrap(), program.approaches[n + 1].poses[0]));
        assert!(l.path.collision_free.is_some());
    }
    // Nearest next: no remaining patch's approach point is closer to a retract point than the one taken.
    for n in 0..program.links.len() {
        let here = program.retracts[n].poses[1].0;
        let taken = program.approaches[n + 1].poses[0].0.distance(here);
        for m in n + 2..program.order.len() {
            assert!(program.approaches[m].poses[0].0.distance(here) >= taken - 1e-12);
        }
    }
}

/// A rectangle across the segment from `a` to `b` at its midpoint: `up` half-heights of `h` along `up`, lateral
/// half-width `w`, as two triangles.
fn wall(a: DVec3, b: DVec3, up: DVec3, h: f64, w: f64) -> CheckPart {
    let m = 0.5 * (a + b);
    let along = (b - a).normalize();
    let up = (up - up.dot(along) * along).normalize();
    let side = along.cross(up);
    let positions = vec![
        m - h * up - w * side,
        m - h * up + w * side,
        m + h * up + w * side,
        m + h * up - w * side,
    ];
    CheckPart {
        label: "wall".into(),
        machined: false,
        positions,
        triangles: vec![[0, 1, 2], [0, 2, 3]],
    }
}

#[test]
fn a_wall_across_a_link_lifts_it_and_a_tall_one_is_said_to_be_cut() {
    let (_, fit) = fixture();
    let mut atlas = fit.atlas.clone();
    let tool = *fit.internal_tool();
    let program = &fit.atlas.program;
    atlas.selected = program.order[..2].to_vec();
    let c = program.clearance;
    let (a, b) = (program.retracts[0].poses[1], program.approaches[1].poses[0]);
    let up = (a.1 + b.1).normalize();
    for (height, lifted_free) in [(0.5 * c, true), (4.0 * c, false)] {
        let mesh = CheckMesh::new(vec![wall(a.0, b.0, up, height, 2.0 * c)], 0.0);
        let checker = Checker::new(&mesh, &tool, TOL);
        let p = plan(&atlas, &tool, c, Some(&checker));
        let link = &p.links[0];
        assert!(link.lifted, "the direct link runs through the wall");
        assert_eq!(link.path.poses.len(), 4);
        assert!((link.path.poses[1].0 - (a.0 + c * a.1)).length() < 1e-12);
        assert_eq!(link.path.collision_free, Some(lifted_free), "wall {height}");
        assert_eq!(p.collision_free(), lifted_free);
    }
    // Without a checker nothing is claimed.
    let p = plan(&atlas, &tool, c, None);
    assert!(!p.checked && p.links[0].path.collision_free.is_none() && !p.links[0].lifted);
}

#[test]
fn program_apt_holds_every_patch_in_order_between_its_approach_and_retract() {
    let (case, fit) = fixture();
    let mut out = Vec::new();
    write_program(&mut out, fit).unwrap();
    let text = String::from_utf8(out).unwrap();
    assert!(text.starts_with("PARTNO/CONEFIT PROGRAM\n"));
    assert!(text.contains("all checked collision-free") || text.contains("NOT COLLISION-FREE"));
    let (_, gotos) = read_apt(&text).unwrap();
    let nz = case.surface.normalization;
    let program = &fit.atlas.program;
    let mut expected: Vec<(DVec3, DVec3)> = Vec::new();
    for (n, &k) in program.order.iter().enumerate() {
        let model = |(tip, axis): Pose| (nz.to_model(tip), axis);
        expected.push(model(program.approaches[n].poses[0]));
        for p in tool_positions(&fit.atlas.patches[k].motion, &nz, fit.tolerance()) {
            expected.push((p.point, p.axis));
        }
        expected.push(model(program.retracts[n].poses[1]));
        if let Some(l) = program.links.get(n) {
            expected.extend(l.path.poses[1..l.path.poses.len() - 1].iter().map(|&p| model(p)));
        }
    }
    assert_eq!(gotos.len(), expected.len());
    let size = nz.scale;
    for (i, ((p, a), (q, b))) in gotos.iter().zip(&expected).enumerate() {
        // 12 significant digits in the file.
        assert!(p.distance(*q) < 1e-9 * size && a.distance(*b) < 1e-9, "GOTO {i}");
    }
    assert_eq!(
        text.lines().filter(|l| *l == "RAPID").count(),
        program.order.len() + program.links.iter().map(|l| l.path.poses.len() - 2).sum::<usize>()
    );
}
