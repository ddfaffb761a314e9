use crate::tool_args::MotionKind;
use crate::Failure;
use conefit::synth::{write_envelope, EnvelopeSpec, SynthWriteError};
use conefit::Cone;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The tool's motion
    #[arg(long, value_enum, default_value = "general")]
    motion: MotionKind,
    /// Tool axis length L
    #[arg(long, default_value_t = 0.2, allow_negative_numbers = true)]
    length: f64,
    /// Slope c of the distance along the axis (sine of the half angle), in [0, 1)
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true)]
    slope: f64,
    /// Width w: the distance from the axis midpoint to the surface
    #[arg(long, default_value_t = 0.03, allow_negative_numbers = true)]
    width: f64,
    /// Sweep the cone extended to E times its length (E >= 1), so the true axis lies inside the surface
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    extend: f64,
    /// Which side of the swept volume: 1 or -1
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    sheet: i32,
    /// Samples in time and along the axis: NT,NZ (2 (NT-1)(NZ-1) triangles)
    #[arg(long, value_parser = crate::tool_args::parse_pair::<usize>, default_value = "241,151")]
    resolution: (usize, usize),
    /// The envelope mesh to write (.stl, .ply or .obj); the ground truth goes beside it as .json
    #[arg(short, long)]
    output: PathBuf,
}

pub fn run(a: Args) -> Result<(), Failure> {
    let motion = a.motion.motion();
    // The built-in motions are about unit size: the tool is checked against a part of that size.
    let cone = Cone {
        length: a.length,
        slope: a.slope,
        width: a.width,
    };
    if let Err(e) = conefit::limits::check_tool(&conefit::Tool::cone(cone), 1.0) {
        let flag = match e.what {
            conefit::limits::Quantity::Length => "--length",
            conefit::limits::Quantity::Width => "--width",
            _ => "--slope and --width",
        };
        return Err(Failure::usage(format!("{flag}: {e}")));
    }
    // The mesh, its welding and its file: about 128 bytes a triangle, refused up front when there is not that.
    let (nt, nz) = a.resolution;
    let triangles = 2 * (nt.saturating_sub(1) as u64).saturating_mul(nz.saturating_sub(1) as u64);
    conefit::memory::check(triangles.saturating_mul(128), || {
        format!("an envelope of {triangles} triangles")
    })
    .map_err(Failure::io)?;
    let spec = EnvelopeSpec {
        cone,
        motion,
        extend: a.extend,
        sheet: a.sheet,
        resolution: a.resolution,
    };
    let (env, truth, json) = write_envelope(&spec, &a.output).map_err(|e| match e {
        SynthWriteError::Write(_) => Failure::io(e),
        _ => Failure::usage(e),
    })?;
    println!(
        "wrote {} ({} triangles, {} vertices) and {} ({} axis samples)",
        a.output.display(),
        env.triangles.len(),
        env.positions.len(),
        json.display(),
        truth.axis.len()
    );
    Ok(())
}
