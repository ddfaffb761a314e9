//! Memory: how much is available, what preparing a surface will take, and allocations that fail with an error
//! instead of aborting the process (Rust aborts on a failed allocation). Inputs whose size (triangles, file
//! bytes) needs more than is available are refused up front, with an error that says how much they need; the
//! largest allocations of reading, welding and tessellating are made with `try_reserve` and become the same
//! error when the estimate was wrong.
//!
//! The memory available is the environment variable [`LIMIT_VAR`] when it is set (bytes, or a number with a K,
//! M or G suffix, powers of 1024), else `MemAvailable` of `/proc/meminfo`, else unknown (nothing is refused up
//! front; the fallible allocations still report failure).

/// The environment variable that sets the memory available to conefit (e.g. `CONEFIT_MEMORY_LIMIT=2G`).
pub const LIMIT_VAR: &str = "CONEFIT_MEMORY_LIMIT";

/// What a triangle of a surface takes through its preparation and the fit, bytes: the mesh, topology, vertex
/// geometry, search tree, segmentation, samples and the check surfaces (measured peaks over the input file's
/// bytes: 470 bytes for `conefit info` of a 1,000,000-triangle mesh, 540 for `conefit fit` of it; with room for
/// the check surfaces of a CAD model).
pub const BYTES_PER_TRIANGLE: u64 = 1024;

/// What a triangle of a tessellation takes until the surface is built from it (positions, parameters,
/// triangles, and their copies while the faces are joined), bytes.
pub const BYTES_PER_TESSELLATED_TRIANGLE: u64 = 160;

/// Not enough memory for something.
#[derive(Clone, Debug, PartialEq)]
pub struct MemoryError {
    /// What needs it ("the 18000000 triangles of the mesh").
    pub what: String,
    /// Bytes needed (estimated).
    pub needed: u64,
    /// Bytes available (0 when an allocation failed without a known limit).
    pub available: u64,
}

impl std::fmt::Display for MemoryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "not enough memory: {} needs about {}", self.what, size(self.needed))?;
        if self.available > 0 {
            write!(
                f,
                ", more than the {} available (set {LIMIT_VAR} to change the limit)",
                size(self.available)
            )
        } else {
            write!(f, ", more than could be allocated")
        }
    }
}

impl std::error::Error for MemoryError {}

/// Bytes in a short form: "756 MB", "2.1 GB".
pub fn size(bytes: u64) -> String {
    let b = bytes as f64;
    if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.0} MB", b / 1e6)
    } else {
        format!("{:.0} kB", (b / 1e3).ceil())
    }
}

/// Parses a size: bytes, or a number with a K, M or G suffix (powers of 1024; "kB" and "KiB" forms too).
pub fn parse_size(s: &str) -> Option<u64> {
    let s = s.trim();
    let digits = s.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(s.len());
    let (num, unit) = s.split_at(digits);
    let x: f64 = num.parse().ok()?;
    let factor = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1.0,
        "k" | "kb" | "kib" => 1024.0,
        "m" | "mb" | "mib" => 1024.0 * 1024.0,
        "g" | "gb" | "gib" => 1024.0 * 1024.0 * 1024.0,
        _ => return None,
    };
    let v = x * factor;
    (v.is_finite() && v >= 0.0).then_some(v as u64)
}

/// `MemAvailable` of a `/proc/meminfo` text, bytes.
fn mem_available(meminfo: &str) -> Option<u64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemAvailable:"))?;
    parse_size(line.trim_start_matches("MemAvailable:").trim())
}

/// The memory available: [`LIMIT_VAR`] when set and valid, else `MemAvailable`, else None (unknown).
pub fn available() -> Option<u64> {
    if let Some(limit) = std::env::var(LIMIT_VAR).ok().and_then(|v| parse_size(&v)) {
        return Some(limit);
    }
    mem_available(&std::fs::read_to_string("/proc/meminfo").ok()?)
}

/// Refuses `needed` bytes for `what` when more than is available is known to be needed.
pub fn check(needed: u64, what: impl FnOnce() -> String) -> Result<(), MemoryError> {
    match available() {
        Some(available) if needed > available => Err(MemoryError {
            what: what(),
            needed,
            available,
        }),
        _ => Ok(()),
    }
}

/// How many triangles fit in the memory available at `bytes_per_triangle` (unbounded when unknown).
pub fn triangle_budget(bytes_per_triangle: u64) -> usize {
    available().map_or(usize::MAX, |a| {
        usize::try_from(a / bytes_per_triangle.max(1)).unwrap_or(usize::MAX)
    })
}

/// Reserves room for `additional` more elements in `v`, or the error of not having it.
pub fn try_reserve<T>(v: &mut Vec<T>, additional: usize, what: impl FnOnce() -> String) -> Result<(), MemoryError> {
    v.try_reserve_exact(additional).map_err(|_| MemoryError {
        what: what(),
        needed: (additional as u64).saturating_mul(std::mem::size_of::<T>() as u64),
        available: available().unwrap_or(0),
    })
}

/// An empty vector with room for `n` elements, or the error of not having it.
pub fn try_with_capacity<T>(n: usize, what: impl FnOnce() -> String) -> Result<Vec<T>, MemoryError> {
    let mut v = Vec::new();
    try_reserve(&mut v, n, what)?;
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_print() {
        assert_eq!(parse_size("1024"), Some(1024));
        assert_eq!(parse_size("2K"), Some(2048));
        assert_eq!(parse_size("1.5G"), Some(1610612736));
        assert_eq!(parse_size(" 300 MiB"), Some(300 << 20));
        assert_eq!(parse_size("12 kB"), Some(12 << 10));
        assert_eq!(parse_size("lots"), None);
        assert_eq!(parse_size("-1"), None);
        assert_eq!(size(756_000_000), "756 MB");
        assert_eq!(size(2_140_000_000), "2.1 GB");
        let info = "MemTotal:       24570000 kB\nMemFree:        20000000 kB\nMemAvailable:   22000000 kB\n";
        assert_eq!(mem_available(info), Some(22_000_000 * 1024));
        assert_eq!(mem_available("MemTotal: 1 kB\n"), None);
    }

    #[test]
    fn impossible_reservations_are_errors() {
        let e = try_with_capacity::<[f64; 3]>(usize::MAX / 8, || "a huge thing".into()).unwrap_err();
        assert!(
            e.to_string().starts_with("not enough memory: a huge thing needs about"),
            "{e}"
        );
        assert!(try_with_capacity::<u8>(1000, || "a small thing".into()).is_ok());
    }
}
