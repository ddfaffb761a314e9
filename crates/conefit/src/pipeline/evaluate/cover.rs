//! Coverage: the part of the surface a swept tool reproduces within a tolerance, measured at the
//! [`SamplePoints`], the union of several patches' coverage and the greedy selection (set cover) of patches.

use super::samples::SamplePoints;
use super::swept::{Scratch, SweptTool};
use crate::pipeline::motion::AxisMotion;
use crate::tool::Cone;
use rayon::prelude::*;
use serde::Serialize;

/// The part of the surface whose swept distance lies within [-tolerance, tolerance]: where the envelope of the
/// tool reproduces the surface (Sec. 5; the paper reports the area covered by envelopes meeting eps = 5e-4).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Coverage {
    /// Per sample point.
    pub covered: Vec<bool>,
    /// The covered area (sum of the covered points' weights), internal units.
    pub area: f64,
    /// `area` over the total area.
    pub fraction: f64,
}

/// Measures the [`Coverage`] of `motion` at `samples` (in parallel). Points farther than d_max + tolerance from
/// the control-point boxes of every B-spline span are culled without evaluation (the ruled surface over a span
/// lies in the convex hull of its eight control points, so this is exact); the rest are decided by
/// [`SweptTool`], which stops as soon as the coarse samples settle the answer.
pub fn coverage(samples: &SamplePoints, motion: &AxisMotion, cone: &Cone, tolerance: f64) -> Coverage {
    assert_eq!(
        samples.points.len(),
        samples.weights.len(),
        "one weight per sample point"
    );
    let tool = SweptTool::new(motion, cone);
    let covered: Vec<bool> = samples
        .points
        .par_iter()
        .with_min_len(512)
        .map_init(|| Scratch::new(&tool), |scratch, &x| tool.covers(x, tolerance, scratch))
        .collect();
    Coverage::of(samples, covered)
}

fn fraction(area: f64, total: f64) -> f64 {
    if total > 0.0 {
        area / total
    } else {
        0.0
    }
}

impl Coverage {
    /// The coverage of the sample points flagged in `covered`: their area (the sum of their weights) and its
    /// fraction of the total.
    fn of(samples: &SamplePoints, covered: Vec<bool>) -> Coverage {
        let area = samples
            .weights
            .iter()
            .zip(&covered)
            .filter(|(_, &c)| c)
            .map(|(w, _)| w)
            .fold(0.0, |a, w| a + w);
        Coverage {
            covered,
            area,
            fraction: fraction(area, samples.total),
        }
    }

    /// The sample points covered by at least one of `parts` (each measured at `samples`), with their area.
    pub fn union(samples: &SamplePoints, parts: &[&Coverage]) -> Coverage {
        for c in parts {
            assert_eq!(
                c.covered.len(),
                samples.weights.len(),
                "coverage measured at other sample points"
            );
        }
        let covered: Vec<bool> = (0..samples.weights.len())
            .map(|k| parts.iter().any(|c| c.covered[k]))
            .collect();
        Coverage::of(samples, covered)
    }
}

/// The fraction of the total area covered by at least one of `coverages` (each measured at `samples`).
pub fn union_fraction(samples: &SamplePoints, coverages: &[&Coverage]) -> f64 {
    Coverage::union(samples, coverages).fraction
}

/// Greedy set cover (the paper leaves selection open, Sec. 5; the optimal subset is NP-hard, the greedy one is
/// within a factor ln(n) of it): repeatedly picks the patch that adds the most uncovered area (ties: the lower
/// index), and stops when the best gain is below `min_gain` times the total area ([`crate::Params`]'s
/// `min_selected_gain`) or adds nothing. Returns the indices into `coverages` in pick order.
pub fn select(samples: &SamplePoints, coverages: &[&Coverage], min_gain: f64) -> Vec<usize> {
    // Each patch as the list of the sample points it covers.
    let lists: Vec<Vec<u32>> = coverages
        .par_iter()
        .map(|c| {
            assert_eq!(
                c.covered.len(),
                samples.weights.len(),
                "coverage measured at other sample points"
            );
            c.covered
                .iter()
                .enumerate()
                .filter(|(_, &v)| v)
                .map(|(k, _)| k as u32)
                .collect()
        })
        .collect();
    let mut taken = vec![false; samples.weights.len()];
    let mut remaining: Vec<usize> = (0..coverages.len()).collect();
    let mut picked = Vec::new();
    while !remaining.is_empty() {
        let gains: Vec<f64> = remaining
            .par_iter()
            .map(|&c| {
                lists[c]
                    .iter()
                    .filter(|&&k| !taken[k as usize])
                    .map(|&k| samples.weights[k as usize])
                    .fold(0.0, |a, w| a + w)
            })
            .collect();
        // Largest gain, first index on ties (`remaining` stays sorted).
        let (best, gain) = gains
            .iter()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |b, (i, &g)| if g > b.1 { (i, g) } else { b });
        if !(gain > 0.0) || gain < min_gain * samples.total {
            break;
        }
        let c = remaining.remove(best);
        for &k in &lists[c] {
            taken[k as usize] = true;
        }
        picked.push(c);
    }
    picked
}

/// The selection of Sec. 5 among `patches` (their coverages measured at `samples`), and what it covers.
#[derive(Clone, Debug, PartialEq)]
pub struct Selection {
    /// Indices into the patches, in pick order.
    pub selected: Vec<usize>,
    /// The fraction of the sample points' area covered by all patches.
    pub coverage: f64,
    /// The fraction of the sample points' area covered by the selected patches.
    pub selected_coverage: f64,
}

/// Chooses among `patches` greedily ([`select`]) and measures the union of all of them and of the chosen ones.
/// Only patches within the tolerance at every error sample and collision-free are candidates
/// ([`crate::pipeline::patches::Patch::eligible`]): a toolpath that gouges, leaves material beyond the
/// tolerance somewhere or cuts into the part is reported but never chosen.
pub fn select_patches(samples: &SamplePoints, patches: &[crate::pipeline::patches::Patch], min_gain: f64) -> Selection {
    let covers: Vec<&Coverage> = patches.iter().map(|p| &p.coverage).collect();
    let coverage = union_fraction(samples, &covers);
    let eligible: Vec<usize> = (0..patches.len()).filter(|&i| patches[i].eligible()).collect();
    let eligible_covers: Vec<&Coverage> = eligible.iter().map(|&i| covers[i]).collect();
    let selected: Vec<usize> = select(samples, &eligible_covers, min_gain)
        .into_iter()
        .map(|k| eligible[k])
        .collect();
    let chosen: Vec<&Coverage> = selected.iter().map(|&i| covers[i]).collect();
    let selected_coverage = union_fraction(samples, &chosen);
    Selection {
        selected,
        coverage,
        selected_coverage,
    }
}
