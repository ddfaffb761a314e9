//! The machine a post writes for: two rotary axes whose angles set the tool axis in part coordinates, with
//! their limits. With tool-centre-point control (G43.4-style: the program gives the tool tip in part
//! coordinates and the controller moves the linear axes for the rotaries), only this orientation map matters:
//!
//! axis(θ_outer, θ_inner) = R(u_outer, θ_outer) · R(u_inner, θ_inner) · z
//!
//! where R(u, θ) is the right-handed rotation by θ about the unit vector u (part coordinates at zero angles) and
//! z the tool axis at zero angles. The outer axis is the one farther from the tool in the kinematic chain of
//! the part (the table's C carrying the A cradle; the head's C carrying the B swivel). A table axis rotates the
//! part, which turns the tool relative to the part the other way: a machine file gives each direction as the tool
//! turns relative to the part (reversed for a table whose positive turn is counter-clockwise seen from above).
//! The presets:
//!
//! - `ac-table` (the default): C about z, A about x, A in [-120, 120]: axis = (sin A sin C, -sin A cos C, cos A).
//! - `bc-table`: C about z, B about y, B in [-120, 120]: axis = (sin B cos C, sin B sin C, cos B).
//! - `ac-head` (head-head: a C fork carrying an A swivel): the same formula as `ac-table` with A in [-110, 110].
//! - `bc-head-table` (head-table: a B swivel head over a C table): axis = (sin B cos C, sin B sin C, cos B),
//!   B in [-110, 110].
//!
//! A TOML machine file gives any other (see [`Machine::from_toml`]).

use crate::geom::DVec3;
use serde::Deserialize;

/// One rotary axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Rotary {
    /// Its address letter: A, B or C.
    pub name: char,
    /// The unit direction it turns about, part coordinates at zero angles (right-handed).
    pub axis: DVec3,
    /// Its range in degrees; None: continuous (unlimited turns).
    pub limits: Option<(f64, f64)>,
}

/// A five-axis machine with tool-centre-point control (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct Machine {
    /// Its name, for the program's header.
    pub name: String,
    /// What kind of kinematics it is (documentation only: "table-table", "head-head", "head-table").
    pub kinematics: String,
    /// The outer rotary axis, then the inner one.
    pub rotary: [Rotary; 2],
}

/// The rotation of `v` by `angle` (radians) about the unit vector `u` (Rodrigues).
pub fn rotate(u: DVec3, angle: f64, v: DVec3) -> DVec3 {
    let (s, c) = angle.sin_cos();
    v * c + u.cross(v) * s + u * u.dot(v) * (1.0 - c)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RotaryFile {
    name: String,
    axis: [f64; 3],
    limits: Option<[f64; 2]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MachineFile {
    name: String,
    kinematics: String,
    rotary: Vec<RotaryFile>,
}

impl Machine {
    /// A preset by name: `ac-table`, `bc-table`, `ac-head` or `bc-head-table` (see the module documentation).
    pub fn preset(name: &str) -> Option<Machine> {
        let r = |name: char, axis: DVec3, limits: Option<(f64, f64)>| Rotary { name, axis, limits };
        let (kinematics, outer, inner) = match name {
            "ac-table" => (
                "table-table",
                r('C', DVec3::Z, None),
                r('A', DVec3::X, Some((-120.0, 120.0))),
            ),
            "bc-table" => (
                "table-table",
                r('C', DVec3::Z, None),
                r('B', DVec3::Y, Some((-120.0, 120.0))),
            ),
            "ac-head" => (
                "head-head",
                r('C', DVec3::Z, None),
                r('A', DVec3::X, Some((-110.0, 110.0))),
            ),
            "bc-head-table" => (
                "head-table",
                r('C', DVec3::Z, None),
                r('B', DVec3::Y, Some((-110.0, 110.0))),
            ),
            _ => return None,
        };
        Some(Machine {
            name: name.to_string(),
            kinematics: kinematics.to_string(),
            rotary: [outer, inner],
        })
    }

    /// The names of the presets.
    pub const PRESETS: [&'static str; 4] = ["ac-table", "bc-table", "ac-head", "bc-head-table"];

    /// A machine file (`file` names it in the messages):
    ///
    /// ```toml
    /// name = "my BC trunnion"
    /// kinematics = "table-table"      # or head-head, head-table (documentation)
    /// [[rotary]]                      # the outer axis first
    /// name = "C"
    /// axis = [0, 0, 1]                # the direction the tool turns about relative to the part
    /// [[rotary]]
    /// name = "B"
    /// axis = [0, 1, 0]
    /// limits = [-30, 110]             # degrees; leave out for a continuous axis
    /// ```
    pub fn from_toml(text: &str, file: &str) -> Result<Machine, String> {
        let m: MachineFile = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            match line {
                Some(l) => format!("{file}:{l}: {}", e.message()),
                None => format!("{file}: {}", e.message()),
            }
        })?;
        if m.rotary.len() != 2 {
            return Err(format!(
                "{file}: a machine has two rotary axes, the outer first (got {})",
                m.rotary.len()
            ));
        }
        let mut rotary = Vec::new();
        for (k, r) in m.rotary.iter().enumerate() {
            let name = match r.name.trim() {
                "A" | "a" => 'A',
                "B" | "b" => 'B',
                "C" | "c" => 'C',
                other => {
                    return Err(format!(
                        "{file}: rotary {k}: the name must be A, B or C (got '{other}')"
                    ))
                }
            };
            let axis = DVec3::from_array(r.axis);
            if !(axis.is_finite() && axis.length() > 1e-9) {
                return Err(format!("{file}: rotary {name}: the axis must be a nonzero direction"));
            }
            let limits = match r.limits {
                Some([lo, hi]) if lo.is_finite() && hi.is_finite() && lo < hi => Some((lo, hi)),
                Some([lo, hi]) => return Err(format!("{file}: rotary {name}: limits [{lo}, {hi}] are not a range")),
                None => None,
            };
            rotary.push(Rotary {
                name,
                axis: axis.normalize(),
                limits,
            });
        }
        if rotary[0].name == rotary[1].name {
            return Err(format!(
                "{file}: the two rotary axes have the same name {}",
                rotary[0].name
            ));
        }
        if rotary[1].axis.cross(DVec3::Z).length() < 1e-6 {
            return Err(format!(
                "{file}: the inner axis {} is along the tool: it cannot tilt it",
                rotary[1].name
            ));
        }
        if rotary[0].axis.cross(rotary[1].axis).length() < 1e-6 {
            return Err(format!(
                "{file}: the two rotary axes are parallel: they cannot orient the tool"
            ));
        }
        let [outer, inner]: [Rotary; 2] = rotary.try_into().map_err(|_| format!("{file}: two rotary axes"))?;
        Ok(Machine {
            name: m.name,
            kinematics: m.kinematics,
            rotary: [outer, inner],
        })
    }

    /// The tool axis at the angles (degrees), part coordinates.
    pub fn axis(&self, outer_deg: f64, inner_deg: f64) -> DVec3 {
        let [o, i] = &self.rotary;
        rotate(
            o.axis,
            outer_deg.to_radians(),
            rotate(i.axis, inner_deg.to_radians(), DVec3::Z),
        )
    }

    /// Every (outer, inner) pair of angles in degrees, in (-180, 180], that points the tool along the unit
    /// vector `v` (none, one or two; Paden-Kahan subproblem 2): the inner rotation takes z to a point c that the
    /// outer rotation takes to v. At a singularity (v along the outer axis, where the outer angle is free) the
    /// outer angle is `free_outer`.
    pub fn solutions(&self, v: DVec3, free_outer: f64) -> Vec<(f64, f64)> {
        let [o, i] = &self.rotary;
        let (u1, u2) = (o.axis, i.axis);
        let a = u1.dot(u2);
        let (pq, pz) = (u1.dot(v), u2.dot(DVec3::Z));
        let det = 1.0 - a * a;
        let alpha = (pq - a * pz) / det;
        let beta = (pz - a * pq) / det;
        let n = u1.cross(u2);
        let g2 = (1.0 - alpha * alpha - beta * beta - 2.0 * alpha * beta * a) / n.length_squared();
        if g2 < -1e-9 {
            return Vec::new();
        }
        let g = g2.max(0.0).sqrt();
        let angle_about = |u: DVec3, from: DVec3, to: DVec3| -> Option<f64> {
            let (f, t) = (from - u * u.dot(from), to - u * u.dot(to));
            if f.length() < 1e-12 || t.length() < 1e-12 {
                return None;
            }
            Some(u.dot(f.cross(t)).atan2(f.dot(t)).to_degrees())
        };
        let mut out: Vec<(f64, f64)> = Vec::new();
        for sign in [1.0, -1.0] {
            let c = alpha * u1 + beta * u2 + sign * g * n;
            let inner = angle_about(u2, DVec3::Z, c).unwrap_or(0.0);
            let outer = angle_about(u1, c, v).unwrap_or(free_outer);
            if !out
                .iter()
                .any(|&(x, y)| (x - outer).abs() < 1e-9 && (y - inner).abs() < 1e-9)
            {
                out.push((outer, inner));
            }
            if g == 0.0 {
                break;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_is_the_issues_formula() {
        let m = Machine::preset("ac-table").unwrap();
        for (a, c) in [(30.0f64, 40.0f64), (-75.0, 200.0), (0.0, 10.0), (119.0, -170.0)] {
            let (ar, cr) = (a.to_radians(), c.to_radians());
            let want = DVec3::new(ar.sin() * cr.sin(), -ar.sin() * cr.cos(), ar.cos());
            assert!(m.axis(c, a).distance(want) < 1e-12, "{a} {c}");
        }
    }

    #[test]
    fn machine_files_are_read_and_bad_ones_refused_with_their_line() {
        let text = "name = \"bc\"\nkinematics = \"table-table\"\n[[rotary]]\nname = \"C\"\naxis = [0, 0, 1]\n\
                    [[rotary]]\nname = \"B\"\naxis = [0, 2, 0]\nlimits = [-30, 110]\n";
        let m = Machine::from_toml(text, "m.toml").unwrap();
        assert_eq!(m.rotary[1].axis, DVec3::Y);
        assert_eq!(m.rotary[1].limits, Some((-30.0, 110.0)));
        let bad = text.replace("axis = [0, 2, 0]", "axis = [0, 2]");
        let e = Machine::from_toml(&bad, "m.toml").unwrap_err();
        assert!(e.starts_with("m.toml:8:"), "{e}");
        let along = text.replace("axis = [0, 2, 0]", "axis = [0, 0, -1]");
        assert!(Machine::from_toml(&along, "m.toml")
            .unwrap_err()
            .contains("along the tool"));
        let parallel = text.replace("axis = [0, 0, 1]", "axis = [0, -3, 0]");
        assert!(Machine::from_toml(&parallel, "m.toml")
            .unwrap_err()
            .contains("parallel"));
        let one = "name = \"x\"\nkinematics = \"head-head\"\n[[rotary]]\nname = \"C\"\naxis = [0, 0, 1]\n";
        assert!(Machine::from_toml(one, "m.toml")
            .unwrap_err()
            .contains("two rotary axes"));
    }
}
