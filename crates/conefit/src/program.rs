//! One linked program: the selected patches in a machining order, each entered by an approach along the tool
//! axis from a clearance distance and left by a retract along it, and rapid links between them, every move
//! checked against the part when checks apply (the patches themselves are checked by the fit).
//!
//! - **Order**: the selection's first patch (it covers the most), then repeatedly the nearest remaining selected
//!   patch: the one whose approach point is closest to the current retract point (ties: the lower id). Each
//!   patch is cut in the direction it was fitted (its motion's t increasing).
//! - **Approach**: from the first position's tip moved `clearance` along the tool axis (away from the part)
//!   straight down the axis to the first position; **retract**: from the last position straight up the axis
//!   by `clearance`.
//! - **Link**: from a retract point to the next approach point, tip and axis interpolated linearly (a
//!   five-axis linear rapid). When the check finds that this cuts a check surface, the link is lifted: up the
//!   axis by another `clearance` at both ends and across between the lifted points. A link that still cuts is
//!   kept and marked so (program.apt says so, report.json too): the program never claims a move it could not
//!   prove free.
//!
//! The moves are checked like the patches ([`crate::collision`]: no check point deeper than the tolerance
//! into the whole tool) against check surfaces built for the tool's reach plus twice the clearance, so that
//! every check surface a move can come near is included.

use crate::atlas::{Atlas, FitOptions};
use crate::collision::{CheckError, CheckMesh, Checker};
use crate::geom::DVec3;
use crate::pipeline::motion::{AxisMotion, BSpline};
use crate::surface::Surface;
use crate::tool::Tool;
use serde::Serialize;

/// One tool position of a move: the tip (the thin end's centre) and the unit axis from the tip to the shank,
/// internal units.
pub type Pose = (DVec3, DVec3);

/// A move through poses, straight between consecutive ones, and whether the whole tool stays clear of the part
/// over it (None: not checked).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Move {
    /// The poses, internal units.
    pub poses: Vec<Pose>,
    /// Collision-free over every stretch between consecutive poses; None when checking is off.
    pub collision_free: Option<bool>,
}

/// A rapid link between two patches.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Link {
    /// The patch left (an index into `Atlas::patches`).
    pub from: usize,
    /// The patch entered next.
    pub to: usize,
    /// The direct link cut the part and was lifted by another clearance.
    pub lifted: bool,
    /// The link's move: from `from`'s retract point to `to`'s approach point.
    pub path: Move,
}

/// The program of a fit (internal units).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Program {
    /// The approach and retract distance along the tool axis, internal units.
    pub clearance: f64,
    /// The selected patches in machining order.
    pub order: Vec<usize>,
    /// Per entry of `order`: its approach.
    pub approaches: Vec<Move>,
    /// Per entry of `order`: its retract.
    pub retracts: Vec<Move>,
    /// Between consecutive entries of `order`.
    pub links: Vec<Link>,
    /// The moves were checked against the part.
    pub checked: bool,
}

impl Program {
    /// Whether the program fits an atlas of `patches` patches: every patch it orders exists, and there is an
    /// approach and a retract per patch and a link between consecutive ones (a program edited by hand, or kept
    /// from another fit, is refused by the writers rather than read out of bounds).
    pub fn check(&self, patches: usize) -> Result<(), String> {
        if let Some(&k) = self.order.iter().find(|&&k| k >= patches) {
            return Err(format!(
                "the program orders patch {k}, but the fit has {patches} patches"
            ));
        }
        let n = self.order.len();
        let moves_ok = |m: &[Move], len: usize| m.iter().all(|m| m.poses.len() >= len);
        if self.approaches.len() != n
            || self.retracts.len() != n
            || self.links.len() != n.saturating_sub(1)
            || !moves_ok(&self.approaches, 2)
            || !moves_ok(&self.retracts, 2)
            || !self.links.iter().all(|l| l.path.poses.len() >= 2)
        {
            return Err(format!(
                "the program's moves do not match its {n} patches ({} approaches, {} retracts, {} links)",
                self.approaches.len(),
                self.retracts.len(),
                self.links.len()
            ));
        }
        Ok(())
    }

    /// Every approach, retract and link was proved collision-free (false when checking was off).
    pub fn collision_free(&self) -> bool {
        self.checked
            && self
                .approaches
                .iter()
                .chain(&self.retracts)
                .chain(self.links.iter().map(|l| &l.path))
                .all(|m| m.collision_free == Some(true))
    }
}

/// The tool at the start (`end` false) or the end of a motion: the tip and the unit axis.
fn pose_at(motion: &AxisMotion, end: bool) -> Pose {
    let (t0, t1) = motion.range();
    let (p, q) = motion.axis(if end { t1 } else { t0 });
    (p, (q - p).normalize_or(DVec3::Z))
}

/// The straight move between two poses as a motion (tip and shank end linear in t over [0, 1]).
fn straight(a: Pose, b: Pose, length: f64) -> AxisMotion {
    let line = |x: DVec3, y: DVec3| BSpline {
        t0: 0.0,
        t1: 1.0,
        ctrl: vec![x, x + (y - x) / 3.0, x + 2.0 * (y - x) / 3.0, y],
    };
    AxisMotion {
        p: line(a.0, b.0),
        q: line(a.0 + length * a.1, b.0 + length * b.1),
    }
}

/// Checks a move leg by leg; None without a checker.
fn check(poses: &[Pose], length: f64, checker: Option<&Checker>) -> Option<bool> {
    checker.map(|c| {
        poses
            .windows(2)
            .all(|w| c.check(&straight(w[0], w[1], length), (0.0, 1.0)).free())
    })
}

/// The approach, retract and link moves of the selected patches of `atlas` with `tool` (internal units) and
/// `clearance` (internal units), checked with `checker` when there is one.
pub fn plan(atlas: &Atlas, tool: &Tool, clearance: f64, checker: Option<&Checker>) -> Program {
    let length = tool.cone.length;
    let start = |k: usize| pose_at(&atlas.patches[k].motion, false);
    let end = |k: usize| pose_at(&atlas.patches[k].motion, true);
    let up = |(tip, axis): Pose, h: f64| (tip + h * axis, axis);
    // The order: nearest approach point from the current retract point.
    let mut left: Vec<usize> = atlas.selected.clone();
    let mut order = Vec::with_capacity(left.len());
    if !left.is_empty() {
        order.push(left.remove(0));
    }
    while !left.is_empty() {
        let here = up(end(*order.last().unwrap_or(&0)), clearance).0;
        let (i, _) = left
            .iter()
            .enumerate()
            .map(|(i, &k)| (i, up(start(k), clearance).0.distance(here)))
            .fold((0, f64::INFINITY), |best, x| if x.1 < best.1 { x } else { best });
        order.push(left.remove(i));
    }
    let approaches: Vec<Move> = order
        .iter()
        .map(|&k| {
            let poses = vec![up(start(k), clearance), start(k)];
            Move {
                collision_free: check(&poses, length, checker),
                poses,
            }
        })
        .collect();
    let retracts: Vec<Move> = order
        .iter()
        .map(|&k| {
            let poses = vec![end(k), up(end(k), clearance)];
            Move {
                collision_free: check(&poses, length, checker),
                poses,
            }
        })
        .collect();
    let links = order
        .windows(2)
        .map(|w| {
            let (a, b) = (up(end(w[0]), clearance), up(start(w[1]), clearance));
            let direct = vec![a, b];
            let free = check(&direct, length, checker);
            if free != Some(false) {
                return Link {
                    from: w[0],
                    to: w[1],
                    lifted: false,
                    path: Move {
                        poses: direct,
                        collision_free: free,
                    },
                };
            }
            let lifted = vec![a, up(a, clearance), up(b, clearance), b];
            Link {
                from: w[0],
                to: w[1],
                lifted: true,
                path: Move {
                    collision_free: check(&lifted, length, checker),
                    poses: lifted,
                },
            }
        })
        .collect();
    Program {
        clearance,
        order,
        approaches,
        retracts,
        links,
        checked: checker.is_some(),
    }
}

/// The program of a fit's `atlas` on `surface` with the whole `tool` and `tolerance` (internal units): its
/// moves checked against check surfaces built for them when `options` check (those of the fit, out to the
/// tool's reach plus twice the clearance); `clearance` in internal units.
pub(crate) fn plan_for(
    surface: &Surface,
    atlas: &Atlas,
    tool: &Tool,
    tolerance: f64,
    clearance: f64,
    options: &FitOptions,
) -> Result<Program, CheckError> {
    let mesh = if atlas.selected.is_empty() {
        None
    } else {
        move_checks(surface, Checker::reach(tool) + 2.0 * clearance, tolerance, options)?
    };
    Ok(plan_against(atlas, tool, tolerance, clearance, mesh.as_ref()))
}

/// The check surfaces for the moves of tools reaching `reach` (a tool's reach plus twice its clearance; the
/// longest of them for a sweep, whose tools share them), or None when checking is off.
pub(crate) fn move_checks(
    surface: &Surface,
    reach: f64,
    tolerance: f64,
    options: &FitOptions,
) -> Result<Option<CheckMesh>, CheckError> {
    crate::checks_for(surface, reach, tolerance, options, &mut Vec::new())
}

/// [`plan`] with the moves checked against `mesh` (None: not checked).
pub(crate) fn plan_against(
    atlas: &Atlas,
    tool: &Tool,
    tolerance: f64,
    clearance: f64,
    mesh: Option<&CheckMesh>,
) -> Program {
    let checker = mesh.map(|m| Checker::new(m, tool, tolerance));
    plan(atlas, tool, clearance, checker.as_ref())
}
