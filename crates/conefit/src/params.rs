//! The paper's Table 1: every parameter and threshold of the algorithm, with its default, for a surface scaled
//! to a longest bounding-box side of 1.

use serde::{Deserialize, Serialize};

/// The fitting tolerance when none is given, relative to the longest bounding-box side: the paper's 5e-4
/// (Sec. 5).
pub const DEFAULT_TOLERANCE: f64 = 5e-4;

/// Table 1 of the paper. Lengths are relative to the longest bounding-box side of the surface.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Params {
    /// #n_VSA: number of proxies of the variational shape approximation (Sec. 4.2, eq. 12).
    pub n_vsa: usize,
    /// #n_nor: points sampled on the surface normal through each VSA barycentre (Sec. 4.3).
    pub n_nor: usize,
    /// delta: integration step of the admissible vector field (Sec. 4.3, Fig. 10).
    pub delta: f64,
    /// epsilon_linear: largest angle between consecutive admissible directions, degrees (eq. 13).
    pub eps_linear_deg: f64,
    /// epsilon_gliding: largest gliding energy F_l of a movable line (Sec. 4.4, eqs. 14-15).
    pub eps_gliding: f64,
    /// Not in Table 1: the largest angle, degrees, between an integral curve's direction and its starting
    /// direction. Eq. (13) bounds only consecutive directions, which lets a curve turn by tens of degrees over
    /// L (docs/algorithms.md, "Candidate lines"); this bounds the whole turn, so the curve stays close to its chord
    /// (within about L tan(eps_turn) / 4).
    pub eps_turn_deg: f64,
    /// Not in Table 1: samples per candidate line, for the boundary test, the distance profile and the gliding
    /// energy (the paper's n = 20 in Sec. 4.6).
    pub line_samples: usize,
    /// Not in Table 1: the largest deviation of a candidate line's distances from d(s) (Sec. 4.5), measured
    /// with exact footpoints at its samples; half the default fitting tolerance of 5e-4.
    pub line_tolerance: f64,
    /// k: number of k-means clusters of candidate lines (Sec. 4.6).
    pub k: usize,
    /// omega_1: weight of the direction term of the line proximity (eq. 16).
    pub omega1: f64,
    /// omega_2: weight of the footpoint-direction term of the line proximity (eq. 16).
    pub omega2: f64,
    /// epsilon_shear: smallest angle between a line and the motion of its midpoint, degrees (eq. 17).
    pub eps_shear_deg: f64,
    /// Not in Table 1: ordered chains with fewer lines than this are dropped (Sec. 4.6); single lines still
    /// seed patches through their instantaneous motion.
    pub min_chain: usize,
    /// m: samples of the ruled surface in the time direction (Sec. 4.7, eq. 19).
    pub m: usize,
    /// n: samples of the ruled surface along a ruling (Sec. 4.7, eq. 19).
    pub n: usize,
    /// mu_1..mu_4: weights of F_plane, F_fair, F_point and F_rigid in F_approx (eq. 23).
    pub mu: [f64; 4],
    /// Not in Table 1: the greedy selection of patches (Sec. 5) stops when no remaining patch adds at least
    /// this fraction of the surface's area to what the selected ones cover.
    pub min_selected_gain: f64,
}

impl Params {
    /// Whether every parameter lies in its range (counts at least 1, m >= 3 and n >= 2 samples, positive steps
    /// and thresholds, angles in degrees within (0, 90), weights finite and not negative with mu_1 > 0, the
    /// selection's gain in [0, 1]); the message names the first that does not. [`crate::fit`] and
    /// [`crate::sweep::sweep`] refuse parameters that fail it.
    pub fn check(&self) -> Result<(), String> {
        let count = |name: &str, v: usize, lo: usize, hi: usize| {
            if v < lo || v > hi {
                Err(format!(
                    "the parameter {name} must be an integer from {lo} to {hi} (got {v})"
                ))
            } else {
                Ok(())
            }
        };
        let real = |name: &str, v: f64, lo: f64, hi: f64, open_lo: bool| {
            let ok = v.is_finite() && (if open_lo { v > lo } else { v >= lo }) && v <= hi;
            if ok {
                Ok(())
            } else {
                let bracket = if open_lo { "(" } else { "[" };
                Err(format!(
                    "the parameter {name} must lie in {bracket}{lo}, {hi}] (got {v})"
                ))
            }
        };
        count("n_vsa", self.n_vsa, 1, 1_000_000)?;
        count("n_nor", self.n_nor, 1, 10_000)?;
        real("delta", self.delta, 0.0, 1.0, true)?;
        real("eps_linear_deg", self.eps_linear_deg, 0.0, 90.0, true)?;
        real("eps_gliding", self.eps_gliding, 0.0, 1e6, true)?;
        real("eps_turn_deg", self.eps_turn_deg, 0.0, 90.0, true)?;
        count("line_samples", self.line_samples, 2, 10_000)?;
        real("line_tolerance", self.line_tolerance, 0.0, 1.0, true)?;
        count("k", self.k, 1, 1_000_000)?;
        real("omega1", self.omega1, 0.0, 1e6, false)?;
        real("omega2", self.omega2, 0.0, 1e6, false)?;
        real("eps_shear_deg", self.eps_shear_deg, 0.0, 90.0, false)?;
        count("min_chain", self.min_chain, 1, 1_000_000)?;
        count("m", self.m, 3, 10_000)?;
        count("n", self.n, 2, 1_000)?;
        for (i, &mu) in self.mu.iter().enumerate() {
            real(&format!("mu[{i}]"), mu, 0.0, 1e12, i == 0)?;
        }
        real("min_selected_gain", self.min_selected_gain, 0.0, 1.0, false)
    }
}

impl Default for Params {
    fn default() -> Self {
        Params {
            n_vsa: 400,
            n_nor: 20,
            delta: 0.01,
            eps_linear_deg: 2.0,
            eps_gliding: 0.005,
            eps_turn_deg: 2.0,
            line_samples: 20,
            line_tolerance: 2.5e-4,
            k: 200,
            omega1: 1.0,
            omega2: 1.0,
            eps_shear_deg: 40.0,
            min_chain: 3,
            m: 100,
            n: 30,
            mu: [1.0, 0.1, 0.001, 0.1],
            min_selected_gain: 0.01,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Params;

    /// A change that puts one parameter out of range.
    type Spoil = fn(&mut Params);

    #[test]
    fn the_defaults_pass_and_each_value_out_of_range_is_named() {
        assert_eq!(Params::default().check(), Ok(()));
        let bad: [(&str, Spoil); 18] = [
            ("n_vsa", |p| p.n_vsa = 0),
            ("n_nor", |p| p.n_nor = 0),
            ("delta", |p| p.delta = 0.0),
            ("eps_linear_deg", |p| p.eps_linear_deg = 95.0),
            ("eps_gliding", |p| p.eps_gliding = f64::NAN),
            ("eps_turn_deg", |p| p.eps_turn_deg = -1.0),
            ("line_samples", |p| p.line_samples = 1),
            ("line_tolerance", |p| p.line_tolerance = 0.0),
            ("k", |p| p.k = 0),
            ("omega1", |p| p.omega1 = -1.0),
            ("omega2", |p| p.omega2 = f64::INFINITY),
            ("eps_shear_deg", |p| p.eps_shear_deg = 90.5),
            ("min_chain", |p| p.min_chain = 0),
            ("m", |p| p.m = 2),
            ("n", |p| p.n = 1),
            ("mu[0]", |p| p.mu[0] = 0.0),
            ("mu[3]", |p| p.mu[3] = -0.1),
            ("min_selected_gain", |p| p.min_selected_gain = 1.5),
        ];
        for (name, spoil) in bad {
            let mut p = Params::default();
            spoil(&mut p);
            let e = p.check().expect_err(name);
            assert!(e.starts_with(&format!("the parameter {name} must")), "{name}: {e}");
        }
        // Edges that are allowed: no fairing, no point term, a zero gain, the least samples.
        let p = Params {
            mu: [1.0, 0.0, 0.0, 0.0],
            min_selected_gain: 0.0,
            m: 3,
            n: 2,
            ..Params::default()
        };
        assert_eq!(p.check(), Ok(()));
    }
}
