use crate::progress::Bars;
use crate::tool_args::{CheckArgs, OutputArgs, PostArgs, SurfaceArgs, ToolArgs};

use crate::Failure;
use conefit::export::report::Report;
use conefit::export::{write_outputs_with, OutputOptions};
use conefit::{Atlas, Fit, FitOptions, Params, Surface};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    input: SurfaceArgs,
    #[command(flatten)]
    tool: ToolArgs,
    #[command(flatten)]
    checks: CheckArgs,
    /// The allowed deviation of the envelope from the surface (model units, or relative to the longest
    /// bounding-box side with --normalized); default 5e-4 of the longest bounding-box side
    #[arg(long, allow_negative_numbers = true)]
    tolerance: Option<f64>,
    /// The directory to write the report, toolpaths and meshes to
    #[arg(short, long, default_value = "conefit-out")]
    output: PathBuf,
    #[command(flatten)]
    post: PostArgs,
    #[command(flatten)]
    out: OutputArgs,
}

pub fn run(a: Args) -> Result<(), Failure> {
    let surface = a.input.open()?;
    let post = a.post.options(surface.source.unit)?;
    let cone = a.tool.cone()?;
    let tool = a.checks.tool(cone)?;
    let options = FitOptions {
        units: a.tool.units(),
        tolerance: a.tolerance,
        params: Params::default(),
        check: a.checks.options(),
        clearance: a.checks.clearance,
    };
    let loud = !(a.out.quiet || a.out.json);
    // What reading said (faces that could not be built, a tool side left ambiguous); the checks' after the fit.
    if loud {
        for w in &surface.source.warnings {
            eprintln!("warning: {w}");
        }
    }
    let bars = Bars::new(!loud);
    let fit = conefit::fit_with_progress(&surface, &tool, &options, &bars).map_err(|e| a.tool.failure(e))?;
    if loud {
        for w in &fit.warnings {
            eprintln!("warning: {w}");
        }
    }
    finish(&a.output, &surface, &fit, a.out, &post)
}

/// Writes every output of a fit into `dir` and prints what the output mode asks for.
pub fn finish(dir: &Path, surface: &Surface, fit: &Fit, out: OutputArgs, post: &OutputOptions) -> Result<(), Failure> {
    let written = write_outputs_with(dir, surface, fit, post).map_err(Failure::io)?;
    if out.json {
        let report = Report::new(surface, fit);
        println!("{}", serde_json::to_string(&report).map_err(Failure::io)?);
    } else if !out.quiet {
        print_table(fit);
        for p in &written {
            println!("wrote {}", p.display());
        }
    }
    Ok(())
}

/// The short table of patches.
pub fn print_table(fit: &Fit) {
    let (atlas, nz, tol) = (&fit.atlas, fit.normalization, fit.tolerance());
    let c = atlas.lines.candidates.counts;
    println!(
        "{} movable lines, {} cluster centres, {} chains; {} seeds and {} gap seeds tried, {} skipped (little new contact){}",
        c.movable,
        atlas.centers.len(),
        atlas.chains.len(),
        atlas.seeds.tried,
        atlas.seeds.gap_tried,
        atlas.seeds.skipped,
        if atlas.seeds.colliding > 0 {
            format!(", {} skipped (the tool cuts the part there)", atlas.seeds.colliding)
        } else {
            String::new()
        }
    );
    if atlas.patches.is_empty() {
        println!("no patch of this tool fits the surface within the tolerance {tol:.3e}: nothing to flank-mill");
        print_check(atlas);
        return;
    }
    println!(
        "{:>3} {:>8} {:>8} {:>12} {:>12} {:>7} {:>9} {:>12}  seed",
        "id", "selected", "area %", "max error", "min error", "within", "no cut", "clearance"
    );
    for (id, p) in atlas.patches.iter().enumerate() {
        let (free, clearance) = match &p.check {
            None => ("-", "-".to_string()),
            Some(c) => (
                if c.collision_free { "yes" } else { "NO" },
                c.clearance
                    .map_or("-".to_string(), |c| format!("{:.3e}", nz.length_to_model(c.distance))),
            ),
        };
        println!(
            "{id:>3} {:>8} {:>8.2} {:>12.3e} {:>12.3e} {:>7} {free:>9} {clearance:>12}  {:?}",
            if atlas.selected.contains(&id) { "yes" } else { "" },
            100.0 * p.coverage.fraction,
            nz.length_to_model(p.errors.max_error()),
            nz.length_to_model(p.errors.min_error()),
            if p.within_tolerance { "yes" } else { "NO" },
            p.seed
        );
    }
    println!("units: {}", fit.unit.describe());
    println!(
        "coverage: {:.1}% by all patches, {:.1}% by the {} selected (tolerance {tol:.3e}){}",
        100.0 * atlas.coverage,
        100.0 * atlas.selected_coverage,
        atlas.selected.len(),
        if atlas.buried_area > 0.0 {
            format!(
                ", of the machinable area: {:.1}% of the surface is buried inside other solids of the part",
                100.0 * atlas.buried_area / atlas.area
            )
        } else {
            String::new()
        }
    );
    print_check(atlas);
    for (stage, s) in &atlas.timings {
        println!("time {stage:<20} {s:.3} s");
    }
}

/// What the collision check covered, and the notes a reader must see (checking off, no shank).
fn print_check(atlas: &Atlas) {
    if let Some(c) = &atlas.checks {
        let surfaces = c.sources.iter().filter(|s| !s.solid).count();
        let solids = c.sources.len() - surfaces;
        let plural = |n: usize, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
        println!(
            "collision check: the whole tool against {} ({} triangles){}{}",
            plural(surfaces, "check surface", "check surfaces"),
            c.triangles,
            if solids > 0 {
                format!(" and {}", plural(solids, "solid", "solids"))
            } else {
                String::new()
            },
            if c.unchecked.is_empty() {
                String::new()
            } else {
                format!(
                    "; {} could not be read and were NOT checked",
                    plural(c.unchecked.len(), "face", "faces")
                )
            }
        );
    }
    for note in conefit::export::report::check_notes(atlas) {
        println!("note: {note}");
    }
}
