use crate::fit::finish;
use crate::progress::Bars;
use crate::tool_args::MotionKind;
use crate::tool_args::OutputArgs;
use crate::Failure;
use conefit::synth::{write_envelope, EnvelopeSpec};
use conefit::{FitOptions, Surface, SurfaceOptions};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The motion of the built-in exact envelope
    #[arg(long, value_enum, default_value = "general")]
    motion: MotionKind,
    /// The directory to write the envelope and the report to
    #[arg(short, long, default_value = "conefit-demo")]
    output: PathBuf,
    #[command(flatten)]
    out: OutputArgs,
}

pub fn run(a: Args) -> Result<(), Failure> {
    let motion = a.motion.motion();
    let spec = EnvelopeSpec {
        extend: 1.3,
        ..EnvelopeSpec::new(motion)
    };
    std::fs::create_dir_all(&a.output)
        .map_err(|e| Failure::io(format!("{}: cannot create the directory: {e}", a.output.display())))?;
    let mesh = a.output.join("envelope.stl");
    write_envelope(&spec, &mesh).map_err(Failure::io)?;
    if !(a.out.quiet || a.out.json) {
        println!(
            "wrote the exact envelope {} and its true motion {}",
            mesh.display(),
            mesh.with_extension("json").display()
        );
    }
    let surface = Surface::open(&mesh, &SurfaceOptions::default()).map_err(Failure::io)?;
    // The default tolerance (5e-4 of the longest side) and checks (the envelope itself).
    let bars = Bars::new(a.out.quiet || a.out.json);
    let fit = conefit::fit_with_progress(&surface, &conefit::Tool::cone(spec.cone), &FitOptions::default(), &bars)
        .map_err(Failure::io)?;
    finish(
        &a.output,
        &surface,
        &fit,
        a.out,
        &conefit::export::OutputOptions::for_fit(&fit),
    )
}
