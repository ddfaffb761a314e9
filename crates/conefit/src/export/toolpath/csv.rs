//! Writing the tool positions as CSV (`t,x,y,z,i,j,k`), every number in Rust's shortest round-trip form.

use super::{check_positions, invalid, ToolPosition};
use std::io::{self, Write};

/// Writes the positions as CSV: the header `t,x,y,z,i,j,k`, then one row per position (model units, shortest
/// round-trip numbers). A position that is not finite is refused (`InvalidInput`) before anything is written.
pub fn write_csv<W: Write + ?Sized>(w: &mut W, positions: &[ToolPosition]) -> io::Result<()> {
    check_positions(positions).map_err(invalid)?;
    writeln!(w, "t,x,y,z,i,j,k")?;
    for p in positions {
        let (a, b) = (p.point, p.axis);
        writeln!(w, "{},{},{},{},{},{},{}", p.t, a.x, a.y, a.z, b.x, b.y, b.z)?;
    }
    Ok(())
}
