//! Writing the tool positions as CSV (`t,x,y,z,i,j,k`, the coordinates named with the unit when known), every number in Rust's shortest round-trip form.

use super::{check_positions, invalid, ToolPosition};
use crate::surface::unit::LengthUnit;
use std::io::{self, Write};

/// Writes the positions as CSV: the header `t,x,y,z,i,j,k` (the coordinates named with the model's unit when it
/// is known: `t,x_mm,y_mm,z_mm,i,j,k`), then one row per position (model units, shortest round-trip numbers). A
/// position that is not finite is refused (`InvalidInput`) before anything is written.
pub fn write_csv<W: Write + ?Sized>(w: &mut W, positions: &[ToolPosition], unit: LengthUnit) -> io::Result<()> {
    check_positions(positions).map_err(invalid)?;
    match unit {
        LengthUnit::Unknown => writeln!(w, "t,x,y,z,i,j,k")?,
        u => {
            let n = u.name();
            writeln!(w, "t,x_{n},y_{n},z_{n},i,j,k")?
        }
    }
    for p in positions {
        let (a, b) = (p.point, p.axis);
        writeln!(w, "{},{},{},{},{},{},{}", p.t, a.x, a.y, a.z, b.x, b.y, b.z)?;
    }
    Ok(())
}
