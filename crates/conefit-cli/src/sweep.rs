//! `conefit sweep`: every tool of a catalogue (or a grid of (L, c, w)) on one surface; the best tool and a plan.

use crate::progress::Bars;
use crate::tool_args::{CheckArgs, OutputArgs, SurfaceArgs};
use crate::Failure;
use conefit::export::sweep::{write_sweep, GridCells};
use conefit::sweep::catalogue::{Catalogue, ModelUnit};
use conefit::sweep::grid::{Cell, Grid};
use conefit::sweep::{sweep_with_progress, SweepError};
use conefit::{FitOptions, Params, Units};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    input: SurfaceArgs,
    /// The tool catalogue: a CSV with the header name,r1,r2,length (optionally shank_diameter,shank_length,
    /// holder_diameter,holder_length; one tool a row, # comments), or an Autodesk Fusion tool library (JSON:
    /// its tapered mills)
    #[arg(long, required_unless_present = "grid", conflicts_with = "grid")]
    tools: Option<PathBuf>,
    /// A grid of the paper's tool parameters instead of a catalogue: L=a:b:n,c=a:b:n,w=a:b:n (n values of each
    /// from a to b; a single value alone), e.g. L=0.2,c=0.05:0.15:5,w=0.02:0.04:5 with --normalized
    #[arg(long, value_parser = Grid::parse)]
    grid: Option<Grid>,
    /// Lengths (of the catalogue or grid, of --tolerance, --shank and --holder) are relative to the surface
    /// scaled to a longest bounding-box side of 1 (the paper's Table 1 units), not in the model's units
    #[arg(long)]
    normalized: bool,
    /// The allowed deviation of the envelope from the surface (model units, or relative to the longest
    /// bounding-box side with --normalized); default 5e-4 of the longest bounding-box side
    #[arg(long, allow_negative_numbers = true)]
    tolerance: Option<f64>,
    #[command(flatten)]
    checks: CheckArgs,
    /// The directory to write sweep.json, sweep.html and the outputs of the best tool and the plan's to
    #[arg(short, long, default_value = "conefit-sweep")]
    output: PathBuf,
    #[command(flatten)]
    out: OutputArgs,
}

pub fn run(a: Args) -> Result<(), Failure> {
    let surface = a.input.open()?;
    let loud = !(a.out.quiet || a.out.json);
    let mut notes = surface.source.warnings.clone();
    let (mut tools, cells, left_out) = match (&a.tools, &a.grid) {
        (Some(path), _) => {
            let unit = ModelUnit::of(surface.source.unit);
            let catalogue = Catalogue::read(path, unit).map_err(Failure::io)?;
            notes.extend(catalogue.warnings);
            (catalogue.tools, Vec::new(), Vec::new())
        }
        (None, Some(grid)) => {
            let (tools, left_out) = grid.tools();
            if tools.is_empty() {
                return Err(Failure::usage(
                    "--grid: no cell of the grid is a cone (every thin end past the apex)",
                ));
            }
            let (cells, tools): (Vec<Cell>, Vec<_>) = tools.into_iter().unzip();
            (tools, cells, left_out)
        }
        (None, None) => {
            return Err(Failure::usage(
                "give the tools as --tools FILE or --grid L=..,c=..,w=..",
            ))
        }
    };
    // --shank and --holder go on every tool that does not give its own.
    let extra = a.checks.tool(tools[0].tool.cone)?;
    for t in &mut tools {
        t.tool.shank = t.tool.shank.or(extra.shank);
        t.tool.holder = t.tool.holder.or(extra.holder);
    }
    let options = FitOptions {
        units: if a.normalized { Units::Normalized } else { Units::Model },
        tolerance: a.tolerance,
        params: Params::default(),
        check: a.checks.options(),
        clearance: a.checks.clearance,
    };
    if loud {
        for w in &notes {
            eprintln!("warning: {w}");
        }
    }
    let bars = Bars::new(!loud);
    let sweep = sweep_with_progress(&surface, &tools, &options, &bars).map_err(|e| match e {
        SweepError::Check(c) => Failure::io(c),
        e => Failure::usage(e),
    })?;
    let grid = a.grid.as_ref().map(|g| GridCells {
        grid: g,
        cells: &cells,
        left_out: &left_out,
        to_model: if a.normalized { surface.normalization.scale } else { 1.0 },
    });
    let (report, written) = write_sweep(&a.output, &surface, &sweep, grid.as_ref()).map_err(Failure::io)?;
    if a.out.json {
        println!("{}", serde_json::to_string(&report).map_err(Failure::io)?);
        return Ok(());
    }
    if a.out.quiet {
        return Ok(());
    }
    for w in &sweep.warnings {
        eprintln!("warning: {w}");
    }
    println!(
        "{:<28} {:>10} {:>10} {:>10} {:>10} {:>10} {:>8} {:>8}",
        "tool", "r1", "r2", "length", "all %", "selected %", "patches", "seconds"
    );
    for t in &report.tools {
        let mark = if report.best.as_deref() == Some(t.name.as_str()) {
            " best"
        } else if report.plan.iter().any(|p| p.name == t.name) {
            " plan"
        } else {
            ""
        };
        println!(
            "{:<28} {:>10.4} {:>10.4} {:>10.4} {:>10.1} {:>10.1} {:>8} {:>8.1}{mark}",
            t.name,
            t.r1,
            t.r2,
            t.length,
            100.0 * t.coverage,
            100.0 * t.selected_coverage,
            t.patches,
            t.seconds
        );
    }
    match &report.best {
        Some(b) => println!(
            "best single tool: {b}; plan: {} ({:.1}% together)",
            report
                .plan
                .iter()
                .map(|p| format!("{} +{:.1}%", p.name, 100.0 * p.added_coverage))
                .collect::<Vec<_>>()
                .join(", "),
            100.0 * report.plan_coverage
        ),
        None => println!("no tool of the sweep can flank-mill any of this surface within the tolerance"),
    }
    if !left_out.is_empty() {
        println!("{} grid cells are not cones (thin end past the apex)", left_out.len());
    }
    println!(
        "time shared {:.3} s, total {:.3} s",
        sweep.shared_seconds, sweep.seconds
    );
    for p in &written {
        println!("wrote {}", p.display());
    }
    Ok(())
}
