//! What `conefit sweep -o DIR` writes: DIR/sweep.json (every tool's coverage, the best tool, the plan),
//! DIR/sweep.html (a self-contained page: coverage per tool, the plan and, for a grid, a heat map of the
//! selected coverage over (c, w) for each L), and the full outputs of the best tool and of each tool of the
//! plan in `DIR/<name>/` ([`super::write_outputs`]). Model units throughout.

use super::html::{esc, num, pct, ERROR_HOOK, STYLE};
use super::write::{write_atomic, WriteError};
use crate::surface::Surface;
use crate::sweep::grid::{Cell, Grid};
use crate::sweep::Sweep;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A grid sweep's cells: the grid, the cell of each fitted tool (in [`Sweep::fits`]' order) and the cells left
/// out with why.
pub struct GridCells<'a> {
    /// The grid.
    pub grid: &'a Grid,
    /// The cell of each fit, in the sweep's order.
    pub cells: &'a [Cell],
    /// The cells whose cones cannot exist, with why.
    pub left_out: &'a [(Cell, String)],
    /// Model units per unit of the grid's L and w (the longest bounding-box side for a normalised grid, else 1).
    pub to_model: f64,
}

/// sweep.json.
#[derive(Serialize)]
pub struct SweepReport {
    /// The layout's version (1).
    pub version: u32,
    /// The surface's file.
    pub input: String,
    /// The tolerance, model units.
    pub tolerance: f64,
    /// Every tool, in the catalogue's (or grid's) order.
    pub tools: Vec<SweepTool>,
    /// The name of the tool whose selected patches cover the most (null: none covers anything).
    pub best: Option<String>,
    /// The plan: tools in order, each with the fraction of the machinable area it adds.
    pub plan: Vec<PlanEntry>,
    /// The fraction of the machinable area the plan covers.
    pub plan_coverage: f64,
    /// For a grid sweep: its values and the cells left out.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub grid: Option<GridReport>,
    /// What building the check surfaces had to say.
    pub warnings: Vec<String>,
    /// Wall-clock seconds: the shared work and the whole sweep.
    pub timings_s: BTreeMap<String, f64>,
}

/// One tool of sweep.json.
#[derive(Serialize)]
pub struct SweepTool {
    /// Its name (and, for the best tool and the plan's, the directory of its outputs).
    pub name: String,
    /// Radii at the thin and the thick end and the flutes' length, model units.
    pub r1: f64,
    /// See `r1`.
    pub r2: f64,
    /// See `r1`.
    pub length: f64,
    /// The paper's slope c and width w (model units).
    pub slope: f64,
    /// See `slope`.
    pub width: f64,
    /// The shank's diameter and length, model units, when the tool has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shank: Option<[f64; 2]>,
    /// The fractions of the machinable area covered by all its patches and by its selected ones.
    pub coverage: f64,
    /// See `coverage`.
    pub selected_coverage: f64,
    /// How many patches it has, and how many the selection chose.
    pub patches: usize,
    /// See `patches`.
    pub selected: usize,
    /// Wall-clock seconds of its own fit.
    pub seconds: f64,
}

/// One step of the plan in sweep.json.
#[derive(Serialize)]
pub struct PlanEntry {
    /// The tool.
    pub name: String,
    /// The fraction of the machinable area it adds to the earlier tools of the plan.
    pub added_coverage: f64,
}

/// A grid in sweep.json.
#[derive(Serialize)]
pub struct GridReport {
    /// The values of L, c and w (L and w in model units).
    pub lengths: Vec<f64>,
    /// See `lengths`.
    pub slopes: Vec<f64>,
    /// See `lengths`.
    pub widths: Vec<f64>,
    /// The cells whose cones cannot exist, with why.
    pub left_out: Vec<String>,
}

impl SweepReport {
    /// The report of `sweep` on `surface`; `grid` for a grid sweep.
    pub fn new(surface: &Surface, sweep: &Sweep, grid: Option<&GridCells>) -> SweepReport {
        let nz = surface.normalization;
        let tools = sweep
            .fits
            .iter()
            .map(|t| {
                let tool = t.fit.tool();
                let (r1, r2) = tool.cone.radii();
                SweepTool {
                    name: t.name.clone(),
                    r1,
                    r2,
                    length: tool.cone.length,
                    slope: tool.cone.slope,
                    width: tool.cone.width,
                    shank: tool.shank.map(|s| [s.diameter, s.length]),
                    coverage: t.fit.coverage(),
                    selected_coverage: t.fit.selected_coverage(),
                    patches: t.fit.atlas.patches.len(),
                    selected: t.fit.atlas.selected.len(),
                    seconds: t.seconds,
                }
            })
            .collect();
        let name = |i: usize| sweep.fits[i].name.clone();
        let grid = grid.map(|g| GridReport {
            lengths: g.grid.lengths.iter().map(|l| l * g.to_model).collect(),
            slopes: g.grid.slopes.clone(),
            widths: g.grid.widths.iter().map(|w| w * g.to_model).collect(),
            left_out: g.left_out.iter().map(|(_, why)| why.clone()).collect(),
        });
        SweepReport {
            version: 1,
            input: sweep
                .fits
                .first()
                .map_or_else(|| crate::Fit::input_of(surface), |f| f.fit.input.clone()),
            tolerance: sweep
                .fits
                .first()
                .map_or(nz.length_to_model(crate::DEFAULT_TOLERANCE), |f| f.fit.tolerance()),
            tools,
            best: sweep.best.map(name),
            plan: sweep
                .plan
                .iter()
                .map(|s| PlanEntry {
                    name: name(s.tool),
                    added_coverage: s.added_coverage,
                })
                .collect(),
            plan_coverage: sweep.plan_coverage,
            grid,
            warnings: sweep.warnings.clone(),
            timings_s: BTreeMap::from([
                ("shared".to_string(), sweep.shared_seconds),
                ("total".to_string(), sweep.seconds),
            ]),
        }
    }
}

/// The tools whose full outputs a sweep writes: the best, then the plan's others, without repeats.
pub fn written_tools(sweep: &Sweep) -> Vec<usize> {
    let mut out: Vec<usize> = sweep.best.into_iter().collect();
    for s in &sweep.plan {
        if !out.contains(&s.tool) {
            out.push(s.tool);
        }
    }
    out
}

/// Writes DIR/sweep.json, the full outputs of the best tool and the plan's in `DIR/<name>/`, then DIR/sweep.html,
/// as one run ([`super::run_dir`]: the earlier sweep's files and tool directories are replaced, never mixed in);
/// returns the report written and the paths written (of the tools' outputs, their directories).
pub fn write_sweep(
    dir: &Path,
    surface: &Surface,
    sweep: &Sweep,
    grid: Option<&GridCells>,
) -> Result<(SweepReport, Vec<PathBuf>), WriteError> {
    // One run, one set of files: an earlier sweep's tool directories go with it (super::run_dir).
    let run = super::run_dir::RunDir::begin(dir)?;
    let staging = run.path();
    let report = SweepReport::new(surface, sweep, grid);
    let mut written = Vec::new();
    let json = staging.join("sweep.json");
    write_atomic(&json, |w| {
        serde_json::to_writer_pretty(&mut *w, &report).map_err(std::io::Error::other)?;
        w.write_all(b"\n")
    })?;
    written.push(json);
    for i in written_tools(sweep) {
        let sub = staging.join(&sweep.fits[i].name);
        super::write_outputs(&sub, surface, &sweep.fits[i].fit)?;
        written.push(sub);
    }
    let page = staging.join("sweep.html");
    let text = html(&report, grid);
    write_atomic(&page, |w| w.write_all(text.as_bytes()))?;
    written.push(page);
    Ok((report, run.commit(&written)?))
}

/// sweep.html: a self-contained page (no network, no script needed to read it).
pub fn html(report: &SweepReport, grid: Option<&GridCells>) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" \
         content=\"width=device-width, initial-scale=1\">\n<title>{}</title>\n<style>\n{STYLE}</style>\n<script>\n\
         {ERROR_HOOK}</script>\n</head>\n<body>\n",
        esc(&format!("conefit sweep: {}", report.input))
    ));
    s.push_str(&format!(
        "<h1>Which tool: {} tools on <code>{}</code></h1>\n",
        report.tools.len(),
        esc(&report.input)
    ));
    let verdict = match &report.best {
        Some(b) => {
            let t = report
                .tools
                .iter()
                .find(|t| &t.name == b)
                .expect("the best tool is a tool");
            format!(
                "<p class=\"verdict ok\">Best single tool: <b>{}</b> (r1 {}, r2 {}, length {}): {}% of the machinable \
                 area in selected patches. The plan of {} tool(s) covers {}%.</p>\n",
                esc(b),
                num(t.r1),
                num(t.r2),
                num(t.length),
                pct(t.selected_coverage),
                report.plan.len(),
                pct(report.plan_coverage)
            )
        }
        None => "<p class=\"verdict none\">No tool of the sweep can flank-mill any of this surface within the \
                 tolerance.</p>\n"
            .to_string(),
    };
    s.push_str(&verdict);
    s.push_str(&format!(
        "<p class=\"note\">Tolerance {} (model units). Coverage is of the machinable area; selected patches are \
         within the tolerance everywhere and, where checks apply, collision-free.</p>\n",
        num(report.tolerance)
    ));
    s.push_str("<section id=\"chart\">\n<h2>Coverage per tool</h2>\n");
    s.push_str(&bar_chart(report));
    s.push_str("</section>\n<section id=\"plan\">\n<h2>Plan</h2>\n");
    if report.plan.is_empty() {
        s.push_str("<p>No tool covers anything.</p>\n");
    } else {
        s.push_str("<table>\n<tr><th>order</th><th>tool</th><th>adds %</th><th>outputs</th></tr>\n");
        for (k, p) in report.plan.iter().enumerate() {
            s.push_str(&format!(
                "<tr><td>{}</td><td>{}</td><td class=\"num\">{}</td><td><code>{}/</code></td></tr>\n",
                k + 1,
                esc(&p.name),
                pct(p.added_coverage),
                esc(&p.name)
            ));
        }
        s.push_str(&format!(
            "<tr><th></th><th>together</th><th class=\"num\">{}</th><th></th></tr>\n</table>\n",
            pct(report.plan_coverage)
        ));
    }
    s.push_str("</section>\n");
    if let Some(g) = grid {
        s.push_str(&heat_maps(report, g));
    }
    s.push_str("<section id=\"tools\">\n<h2>Tools</h2>\n<table>\n<tr><th>tool</th><th>r1</th><th>r2</th><th>length</th>\
                <th>c</th><th>w</th><th>coverage %</th><th>selected %</th><th>patches</th><th>selected</th><th>s</th></tr>\n");
    for t in &report.tools {
        s.push_str(&format!(
            "<tr><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td>\
             <td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td>\
             <td class=\"num\">{}</td><td class=\"num\">{:.1}</td></tr>\n",
            esc(&t.name),
            num(t.r1),
            num(t.r2),
            num(t.length),
            num(t.slope),
            num(t.width),
            pct(t.coverage),
            pct(t.selected_coverage),
            t.patches,
            t.selected,
            t.seconds
        ));
    }
    s.push_str("</table>\n</section>\n");
    if !report.warnings.is_empty() {
        s.push_str("<section id=\"warnings\">\n<h2>Warnings</h2>\n<ul>\n");
        for w in &report.warnings {
            s.push_str(&format!("<li>{}</li>\n", esc(w)));
        }
        s.push_str("</ul>\n</section>\n");
    }
    s.push_str("</body>\n</html>\n");
    s
}

/// Horizontal bars: all patches (light) and selected patches (dark) per tool; the best and the plan marked.
fn bar_chart(report: &SweepReport) -> String {
    let (row, label, width) = (22.0, 230.0, 420.0);
    let height = 30.0 + row * report.tools.len() as f64;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{:.0}\" height=\"{height:.0}\" viewBox=\"0 0 {:.0} {height:.0}\" \
         role=\"img\" aria-label=\"coverage per tool\">\n",
        label + width + 70.0,
        label + width + 70.0
    );
    for k in 0..=4 {
        let x = label + width * k as f64 / 4.0;
        s.push_str(&format!(
            "<line x1=\"{x:.1}\" y1=\"14\" x2=\"{x:.1}\" y2=\"{:.1}\" stroke=\"#ddd\"/><text x=\"{x:.1}\" y=\"11\" \
             text-anchor=\"middle\">{}%</text>\n",
            height - 4.0,
            25 * k
        ));
    }
    for (i, t) in report.tools.iter().enumerate() {
        let y = 18.0 + row * i as f64;
        let in_plan = report.plan.iter().any(|p| p.name == t.name);
        let best = report.best.as_deref() == Some(t.name.as_str());
        let mark = if best {
            " (best)"
        } else if in_plan {
            " (plan)"
        } else {
            ""
        };
        s.push_str(&format!(
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\" class=\"lbl\">{}{}</text>\n\
             <rect x=\"{label:.1}\" y=\"{y:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"#c6dbef\"/>\n\
             <rect x=\"{label:.1}\" y=\"{y:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"{}\"/>\n\
             <text x=\"{:.1}\" y=\"{:.1}\">{}%</text>\n",
            label - 6.0,
            y + 13.0,
            esc(&t.name),
            mark,
            width * t.coverage.clamp(0.0, 1.0),
            row - 6.0,
            width * t.selected_coverage.clamp(0.0, 1.0),
            row - 6.0,
            if best {
                "#08519c"
            } else if in_plan {
                "#3182bd"
            } else {
                "#6baed6"
            },
            label + width + 6.0,
            y + 13.0,
            pct(t.selected_coverage)
        ));
    }
    s.push_str("</svg>\n<p class=\"hint\">Dark: selected patches; light: all patches.</p>\n");
    s
}

/// One heat map per L: the selected coverage of each (c, w) cell; cells left out are hatched grey.
fn heat_maps(report: &SweepReport, g: &GridCells) -> String {
    let mut s = String::from(
        "<section id=\"grid\">\n<h2>Selected coverage over (c, w)</h2>\n<p class=\"note\">The paper's Fig. 12 as a \
         measured result: one map per tool length L; rows are the slope c, columns the width w.</p>\n",
    );
    let (cell, left, top) = (34.0, 70.0, 30.0);
    let (nc, nw) = (g.grid.slopes.len(), g.grid.widths.len());
    for (li, &l) in g.grid.lengths.iter().enumerate() {
        let l = l * g.to_model;
        let (w, h) = (left + cell * nw as f64 + 10.0, top + cell * nc as f64 + 30.0);
        s.push_str(&format!(
            "<figure>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}\" height=\"{h:.0}\" viewBox=\"0 0 {w:.0} \
             {h:.0}\" role=\"img\" aria-label=\"coverage for L = {}\">\n",
            num(l)
        ));
        for (wi, wv) in g.grid.widths.iter().map(|w| w * g.to_model).enumerate() {
            s.push_str(&format!(
                "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" class=\"sub\">{}</text>\n",
                left + cell * (wi as f64 + 0.5),
                top - 8.0,
                num(wv)
            ));
        }
        for (ci, &cv) in g.grid.slopes.iter().enumerate() {
            let y = top + cell * ci as f64;
            s.push_str(&format!(
                "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\" class=\"sub\">c {}</text>\n",
                left - 6.0,
                y + cell * 0.6,
                num(cv)
            ));
            for wi in 0..nw {
                let x = left + cell * wi as f64;
                let here = Cell {
                    length: li,
                    slope: ci,
                    width: wi,
                };
                match g.cells.iter().position(|c| *c == here) {
                    Some(k) => {
                        let f = report.tools[k].selected_coverage.clamp(0.0, 1.0);
                        let best = report.best.as_deref() == Some(report.tools[k].name.as_str());
                        s.push_str(&format!(
                            "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{cell:.1}\" height=\"{cell:.1}\" fill=\"{}\" \
                             stroke=\"{}\" stroke-width=\"{}\"><title>{}: {}%</title></rect>\n<text x=\"{:.1}\" \
                             y=\"{:.1}\" text-anchor=\"middle\" class=\"sub\">{:.0}</text>\n",
                            heat(f),
                            if best { "#000" } else { "#fff" },
                            if best { 2 } else { 1 },
                            esc(&report.tools[k].name),
                            pct(f),
                            x + 0.5 * cell,
                            y + 0.62 * cell,
                            100.0 * f
                        ));
                    }
                    None => s.push_str(&format!(
                        "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{cell:.1}\" height=\"{cell:.1}\" fill=\"#eee\" \
                         stroke=\"#fff\"><title>no such cone</title></rect>\n"
                    )),
                }
            }
        }
        s.push_str(&format!(
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">w</text>\n</svg>\n<figcaption>L = {} (percent of \
             the machinable area in selected patches; outlined: the best tool)</figcaption>\n</figure>\n",
            left + 0.5 * cell * nw as f64,
            h - 8.0,
            num(l)
        ));
    }
    if !g.left_out.is_empty() {
        s.push_str(&format!(
            "<p class=\"note\">{} cells have no cone (the thin end past the apex).</p>\n",
            g.left_out.len()
        ));
    }
    s.push_str("</section>\n");
    s
}

/// A white-to-blue colour for a fraction in [0, 1].
fn heat(f: f64) -> String {
    let t = f.clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
    format!("rgb({},{},{})", lerp(247.0, 8.0), lerp(251.0, 48.0), lerp(255.0, 107.0))
}
