//! What the file says about its coordinates: the length unit of the representation contexts, and a warning
//! when assembly placements would move a part (they are not applied).

use super::entity::Args;
use super::parser::{Instance, Model, Param};

/// The name of a LENGTH_UNIT instance: "MM", "M", "INCH", ...
fn unit_name(inst: &Instance) -> Option<String> {
    if let Some(si) = inst.record("SI_UNIT") {
        let prefix = match si.params.first() {
            Some(Param::Enum(p)) => Some(p.as_str()),
            _ => None,
        };
        let Some(Param::Enum(name)) = si.params.get(1) else {
            return None;
        };
        if name != "METRE" {
            return Some(name.clone());
        }
        let short = match prefix {
            None => "M",
            Some("MILLI") => "MM",
            Some("CENTI") => "CM",
            Some("DECI") => "DM",
            Some("KILO") => "KM",
            Some("MICRO") => "UM",
            Some("NANO") => "NM",
            Some(p) => return Some(format!("{p}METRE")),
        };
        return Some(short.into());
    }
    match inst.record("CONVERSION_BASED_UNIT")?.params.first() {
        Some(Param::Str(s)) => Some(s.trim().to_ascii_uppercase()),
        _ => None,
    }
}

/// The length unit of the representation contexts (the first, with a warning if they disagree).
pub(super) fn length_unit(m: &Model, warnings: &mut Vec<String>) -> Option<String> {
    let mut names: Vec<String> = Vec::new();
    fn add(names: &mut Vec<String>, inst: &Instance) {
        if inst.record("LENGTH_UNIT").is_some() {
            if let Some(n) = unit_name(inst) {
                if !names.contains(&n) {
                    names.push(n);
                }
            }
        }
    }
    for inst in &m.instances {
        if let Some(r) = inst.record("GLOBAL_UNIT_ASSIGNED_CONTEXT") {
            for p in r.params.iter().flat_map(|p| match p {
                Param::List(l) => &l[..],
                _ => &[],
            }) {
                if let Param::Ref(id) = p {
                    if let Some(&i) = m.index.get(id) {
                        add(&mut names, &m.instances[i]);
                    }
                }
            }
        }
    }
    if names.is_empty() {
        m.instances.iter().for_each(|inst| add(&mut names, inst));
    }
    if names.len() > 1 {
        warnings.push(format!(
            "the file's representation contexts use several length units ({}); using {}",
            names.join(", "),
            names[0]
        ));
    }
    names.into_iter().next()
}

/// Assembly placements are not applied: say so when the file has any that move a part.
pub(super) fn assembly_warnings(m: &Model, warnings: &mut Vec<String>) {
    for inst in &m.instances {
        if let Some(rec) = inst.simple().filter(|r| r.name == "ITEM_DEFINED_TRANSFORMATION") {
            let a = Args::new(inst, rec, 2);
            let place = |i| {
                a.reference(i, "transform_item")
                    .and_then(|id| m.placement(id, inst, "transform_item"))
            };
            let moves = match (place(0), place(1)) {
                (Ok(p), Ok(q)) => p
                    .iter()
                    .zip(&q)
                    .any(|(a, b)| a.distance(*b) > 1e-9 * (1.0 + a.length())),
                _ => true,
            };
            if moves {
                warnings.push(format!(
                    "#{} ITEM_DEFINED_TRANSFORMATION (line {}): assembly placements are not applied; faces are \
                     in the coordinates of their own part",
                    inst.id, inst.line
                ));
                return;
            }
        }
        if inst.simple().is_some_and(|r| r.name == "MAPPED_ITEM") {
            warnings.push(format!(
                "#{} MAPPED_ITEM (line {}): mapped items are not applied; faces are in the coordinates of their \
                 own part",
                inst.id, inst.line
            ));
            return;
        }
    }
}
