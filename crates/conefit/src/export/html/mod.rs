//! `conefit fit` output: DIR/report.html, one self-contained page (no network, no external scripts, fonts or
//! images) with the report's numbers and a WebGL 1 view of the fit.
//!
//! The tables, the colour bar and the histograms are plain HTML and inline SVG written here, so they read
//! without JavaScript; the 3D view (`html/view.js`, plain hand-written WebGL) draws the input surface coloured
//! by signed error or by covering patch, each patch's tool axis (rulings p(t)-q(t)) and the tool at the start,
//! middle and end of its motion. The geometry travels as base64 little-endian typed arrays in a JSON block, in
//! model units recentred on the surface's bounding-box centre (for float precision).
//!
//! The page records its own state for tests and for anyone wondering why the view is blank: script errors go
//! to `#conefit-errors` (shown), and after the first frame `#conefit-status` gets `data-state="drawn"` with
//! the renderer, the count of non-background pixels and of distinct colours on the canvas (`data-pixels`,
//! `data-colours`), the index chunks drawn and so on; `data-state="no-webgl"` when there is no context.
//! The view takes `#colour=patch` (start coloured by patch) and `#maxverts=N` (draw in chunks of at most N
//! vertices with 16-bit indices, the fallback when OES_element_index_uint is missing) from the URL fragment.

mod charts;
mod scene;
mod text;

use super::maps::{error_colour, patch_colour, SurfaceMaps, BURIED, RANGE};
use super::report::Report;
use crate::export::write::{write_atomic, WriteError};
use crate::surface::Surface;
use crate::Fit;
use charts::{colour_bar_svg, histogram_svg, Histogram};
use scene::view_data;
use std::fmt::Write as _;
use std::path::Path;
use text::{flatten, ratio, rgb, script_json, seed_text};

pub use scene::base64;
pub use text::esc;
pub(crate) use text::{num, pct};

/// Rulings p(t)-q(t) drawn per patch, at uniform t over its range.
pub const RULINGS: usize = 30;
/// Where along each patch's range (fractions of it) the tool is drawn.
pub const TOOL_POSITIONS: [f64; 3] = [0.0, 0.5, 1.0];

pub(crate) const STYLE: &str = include_str!("style.css");
pub(crate) const ERROR_HOOK: &str = include_str!("errors.js");
const VIEW: &str = include_str!("view.js");

/// Writes [`html`] to `path`, atomically.
pub fn write_html(path: &Path, surface: &Surface, fit: &Fit, maps: &SurfaceMaps) -> Result<(), WriteError> {
    let page = html(surface, fit, maps);
    write_atomic(path, |w| w.write_all(page.as_bytes()))
}

/// The report page of `fit` on `surface` (the surface it was fitted to): `maps` are the per-vertex maps of the
/// fit ([`SurfaceMaps::new`]; maps of another length than the surface's vertices are shown as "no value").
pub fn html(surface: &Surface, fit: &Fit, maps: &SurfaceMaps) -> String {
    let report = Report::new(surface, fit);
    let (input, atlas, _params) = (fit.input.as_str(), &fit.atlas, &fit.params);
    let (cone_model, tol_model) = (&fit.tool().cone, fit.tolerance());
    let _nz = surface.normalization;
    let tol_internal = fit.internal_tolerance();
    let maps_ok =
        !maps.positions.is_empty() && maps.error.len() == maps.positions.len() && maps.patch.len() == maps.error.len();
    let map_tol = if maps.tolerance > 0.0 {
        maps.tolerance
    } else {
        tol_internal
    };
    let patch_count = report.patches.len();
    let failing: Vec<usize> = report
        .patches
        .iter()
        .filter(|p| !p.within_tolerance)
        .map(|p| p.id)
        .collect();

    let mut h = String::with_capacity(1 << 20);
    let title = format!("conefit report: {input}");
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{}</title>\n<style>\n{STYLE}</style>\n<script>\n{ERROR_HOOK}</script>\n</head>\n<body>\n",
        esc(&title)
    );

    // Header and verdict.
    let s = &report.surface;
    let _ = write!(
        h,
        "<header>\n<h1>conefit report</h1>\n<p class=\"input\">Surface <code id=\"input-path\">{}</code>: {} \
         triangles, {} vertices, area {}, bounding box [{}] to [{}]; <span id=\"units\">units: {}</span>.</p>\n",
        esc(input),
        s.triangles,
        surface.mesh.positions.len(),
        num(s.area),
        s.bbox_min.map(num).join(", "),
        s.bbox_max.map(num).join(", "),
        esc(fit.unit.describe()),
    );
    if s.buried_area > 0.0 {
        let _ = writeln!(
            h,
            "<p class=\"verdict warn\" id=\"buried\"><strong>Buried area:</strong> {} of that area ({}%) lies \
             inside another solid of the part (<span class=\"swatch\" style=\"background:{}\"></span> in the \
             view): it is not a face of the finished part and not machinable. Coverage is given as fractions of the \
             machinable area, {}.</p>",
            num(s.buried_area),
            pct(s.buried_area / s.area.max(1e-300)),
            rgb(BURIED),
            num(s.machinable_area)
        );
    }
    if patch_count == 0 {
        let _ = writeln!(
            h,
            "<p class=\"verdict none\" id=\"verdict\"><strong>Nothing to flank-mill with this tool:</strong> no \
             patch of it fits this surface within the tolerance {}.</p>",
            num(tol_model)
        );
    } else {
        let _ = writeln!(
            h,
            "<p class=\"verdict ok\" id=\"verdict\">{} selected {} <strong>{}%</strong> of the machinable area \
             within the tolerance {} ({} {} {}%); {}% is covered by none.</p>",
            atlas.selected.len(),
            if atlas.selected.len() == 1 {
                "patch covers"
            } else {
                "patches cover"
            },
            pct(report.selected_coverage),
            num(tol_model),
            patch_count,
            if patch_count == 1 {
                "patch in all covers"
            } else {
                "patches in all cover"
            },
            pct(report.coverage),
            pct(1.0 - report.selected_coverage),
        );
    }
    let colliding: Vec<usize> = report
        .patches
        .iter()
        .filter(|p| p.collision_free == Some(false))
        .map(|p| p.id)
        .collect();
    if !colliding.is_empty() {
        let _ = writeln!(
            h,
            "<p class=\"verdict bad\" id=\"colliding\"><strong>Cuts the part:</strong> the tool of patch{} {} \
             reaches deeper than the tolerance into a check surface (marked in the table; never selected).</p>",
            if colliding.len() == 1 { "" } else { "es" },
            colliding.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(", "),
        );
    }
    for note in &report.check.notes {
        let _ = writeln!(h, "<p class=\"verdict warn check-note\">{}</p>", esc(note));
    }
    if !failing.is_empty() {
        let _ = writeln!(
            h,
            "<p class=\"verdict bad\" id=\"not-within\"><strong>Not within the tolerance:</strong> patch{} {} \
             exceed{} the tolerance {} at some error samples (marked in the table).</p>",
            if failing.len() == 1 { "" } else { "es" },
            failing.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(", "),
            if failing.len() == 1 { "s" } else { "" },
            num(tol_model)
        );
    }
    h.push_str("</header>\n");

    // The 3D view and its legends.
    h.push_str(
        "<section id=\"view-section\">\n<div class=\"view-wrap\"><canvas id=\"view\" tabindex=\"0\"></canvas>\
         <div id=\"view-message\" hidden></div></div>\n<div class=\"controls\">\
         <span>Colour by <label><input type=\"radio\" name=\"colour\" value=\"error\" checked> signed error</label> \
         <label><input type=\"radio\" name=\"colour\" value=\"patch\"> covering patch</label></span>\
         <label><input type=\"checkbox\" id=\"show-axes\" checked> tool axes</label>\
         <label><input type=\"checkbox\" id=\"show-tools\" checked> tools</label>\
         <button type=\"button\" id=\"fit-view\">Fit view</button>\
         <span class=\"hint\">Left drag: rotate about the model's centre; right or shift drag: pan; wheel: zoom; \
         double click: fit.</span></div>\n",
    );
    let _ = writeln!(
        h,
        "<p class=\"note\">The surface as read, coloured by the signed error at each vertex: its distance to the \
         swept tool of the nearest selected patch (positive: material left, undercut; negative: the tool cuts \
         in, overcut). Per shown patch: {RULINGS} rulings p(t)-q(t) of the tool axis, the curves of its ends, \
         and the tool at the start, middle and end of the motion. Tick a patch in the table to show it.</p>"
    );
    let _ = writeln!(
        h,
        "<div id=\"legend-error\" class=\"legend\">{}<p><span class=\"swatch\" style=\"background:{}\"></span> no \
         value: farther than {} tolerances from every selected patch{}. 1 tolerance = {} model units.</p></div>",
        colour_bar_svg(tol_model),
        rgb(error_colour(f64::NAN, 1.0)),
        RANGE,
        if maps_ok {
            ""
        } else {
            " (no error map was given for this surface)"
        },
        num(tol_model)
    );
    if !maps.buried.is_empty() {
        let _ = writeln!(
            h,
            "<p class=\"legend-buried\"><span class=\"swatch\" style=\"background:{}\"></span> buried: inside \
             another solid of the part (not machinable)</p>",
            rgb(BURIED)
        );
    }
    h.push_str("<div id=\"legend-patch\" class=\"legend\" hidden><p>");
    for &i in &atlas.selected {
        let _ = write!(
            h,
            "<span class=\"key\"><span class=\"swatch\" style=\"background:{}\"></span> patch {i}</span> ",
            rgb(patch_colour(Some(i as u32)))
        );
    }
    let _ = write!(
        h,
        "<span class=\"key\"><span class=\"swatch\" style=\"background:{}\"></span> covered by no selected patch \
         (within the tolerance)</span></p></div>\n</section>\n",
        rgb(patch_colour(None))
    );

    // Patches.
    h.push_str("<section id=\"patches\">\n<h2>Patches</h2>\n");
    if patch_count == 0 {
        h.push_str(
            "<p class=\"empty\">No patches: nothing to flank-mill with this tool. The surface is still shown \
             above.</p>\n",
        );
    }
    let _ = write!(
        h,
        "<table class=\"patches\">\n<thead><tr><th>show</th><th>id</th><th>selected</th><th>area %</th>\
         <th>max error</th><th>min error</th><th>within tolerance</th><th>collision-free</th><th>clearance</th>\
         <th>seed</th><th>error samples</th></tr></thead>\n<tbody>\n"
    );
    for p in &report.patches {
        let bad = !p.within_tolerance;
        let cuts = p.collision_free == Some(false);
        let (ccls, collision) = match p.collision_free {
            None => ("no", "not checked".to_string()),
            Some(true) => ("yes", "yes".to_string()),
            Some(false) => ("no", "NO: cuts the part".to_string()),
        };
        let limited = if p.limited_by.is_empty() {
            String::new()
        } else {
            format!("<br><small>limited by {}</small>", esc(&p.limited_by.join(", ")))
        };
        let clearance = p.clearance.map_or("&ndash;".to_string(), |c| {
            format!("{} <small>({} tol)</small>", num(c), ratio(c, tol_model))
        });
        let _ = writeln!(
            h,
            "<tr data-patch=\"{id}\"{cls}><td><input type=\"checkbox\" class=\"show-patch\" data-id=\"{id}\"{chk} \
             aria-label=\"show patch {id}\"></td><td><span class=\"swatch\" style=\"background:{col}\"></span> {id}\
             </td><td>{sel}</td><td class=\"num\">{area}</td><td class=\"num\">{max} <small>({maxt} tol)</small>\
             </td><td class=\"num\">{min} <small>({mint} tol)</small></td><td class=\"{wcls}\">{within}</td>\
             <td class=\"{ccls} collision\">{collision}{limited}</td><td class=\"num\">{clearance}</td>\
             <td>{seed}</td><td class=\"num\">{m} &times; {n}</td></tr>",
            id = p.id,
            cls = if bad || cuts { " class=\"bad\"" } else { "" },
            chk = if p.selected { " checked" } else { "" },
            col = rgb(patch_colour(Some(p.id as u32))),
            sel = if p.selected { "yes" } else { "no" },
            area = pct(p.area_fraction),
            max = num(p.max_error),
            maxt = ratio(p.max_error, tol_model),
            min = num(p.min_error),
            mint = ratio(p.min_error, tol_model),
            wcls = if bad { "no" } else { "yes" },
            within = if bad { "NO: exceeds the tolerance" } else { "yes" },
            seed = esc(&seed_text(&p.seed)),
            m = p.error_samples[0],
            n = p.error_samples[1],
        );
    }
    let _ = write!(
        h,
        "</tbody>\n</table>\n<p class=\"note\">Errors are eq. (24) at the m &times; n samples of each motion \
         (model units, and in tolerances): dist(r<sub>ij</sub>) &minus; d<sub>j</sub>; the max is the worst \
         undercut (material left), the min the worst overcut when negative (the tool cuts in). Area: the part of \
         the surface whose swept distance to the patch's tool lies within the tolerance. Coverage: {}% by all \
         patches, {}% by the {} selected (greedy set cover).</p>\n</section>\n",
        pct(report.coverage),
        pct(report.selected_coverage),
        atlas.selected.len()
    );

    // Tool, tolerance, coverage, pipeline counts.
    let t = &report.tool.cone;
    let c = atlas.lines.candidates.counts;
    let unit_label = match fit.unit {
        crate::surface::unit::LengthUnit::Unknown => "model units, unit unknown",
        u => u.name(),
    };
    let _ = write!(
        h,
        "<section id=\"tool\">\n<h2>Tool, tolerance and coverage</h2>\n<div class=\"cols\">\n\
         <table class=\"kv\"><caption>Tool ({})</caption>\n\
         <tr><th>axis length L</th><td>{}</td></tr>\n<tr><th>slope c = sin(half angle)</th><td>{}</td></tr>\n\
         <tr><th>width w = d(L/2)</th><td>{}</td></tr>\n<tr><th>radius r1 (thin end p)</th><td>{}</td></tr>\n\
         <tr><th>radius r2 (thick end q)</th><td>{}</td></tr>\n<tr><th>half angle</th><td>{}&deg;</td></tr>\n\
         </table>\n<table class=\"kv\"><caption>Tolerance and coverage</caption>\n\
         <tr><th>tolerance</th><td>{} {} = {} of the longest bounding-box side</td></tr>\n\
         <tr><th>coverage, all patches</th><td>{}%</td></tr>\n\
         <tr><th>coverage, selected patches</th><td>{}%</td></tr>\n\
         <tr><th>left for a point-milling finish (residual.stl)</th><td id=\"residual\">{} {}&sup2;</td></tr>\n\
         <tr><th>patches</th><td>{} ({} selected, {} not within the tolerance)</td></tr>\n\
         <tr><th>vertices within the tolerance of a selected patch</th><td>{}</td></tr>\n</table>\n\
         <table class=\"kv\"><caption>Pipeline</caption>\n\
         <tr><th>line seeds</th><td>{}</td></tr>\n<tr><th>integral curves</th><td>{}</td></tr>\n\
         <tr><th>straight</th><td>{}</td></tr>\n<tr><th>matching the cutter</th><td>{}</td></tr>\n\
         <tr><th>movable lines</th><td>{}</td></tr>\n<tr><th>cluster centres</th><td>{}</td></tr>\n\
         <tr><th>chains</th><td>{}</td></tr>\n\
         <tr><th>patch seeds tried</th><td>{} and {} gap seeds ({} skipped: little new contact; {} where the tool cuts the part)</td></tr>\n</table>\n</div>\n\
         </section>\n",
        unit_label,
        num(t.length),
        num(t.slope),
        num(t.width),
        num(t.r1),
        num(t.r2),
        num(t.half_angle_deg),
        num(tol_model),
        unit_label,
        num(tol_internal),
        pct(report.coverage),
        pct(report.selected_coverage),
        num(report.residual_area),
        if fit.unit == crate::surface::unit::LengthUnit::Unknown { "model units" } else { fit.unit.name() },
        patch_count,
        atlas.selected.len(),
        failing.len(),
        if maps_ok {
            format!(
                "{} of {} ({}%)",
                maps.covered_vertices(),
                maps.patch.len(),
                pct(maps.covered_vertices() as f64 / maps.patch.len().max(1) as f64)
            )
        } else {
            "no map".to_string()
        },
        c.seeds,
        c.curves,
        c.straight,
        c.cutter,
        c.movable,
        atlas.centers.len(),
        atlas.chains.len(),
        atlas.seeds.tried,
        atlas.seeds.gap_tried,
        atlas.seeds.skipped,
        atlas.seeds.colliding,
    );

    // The collision check.
    let ck = &report.check;
    let cyl = |c: &Option<crate::export::report::CylinderReport>| {
        c.as_ref().map_or("none given".to_string(), |c| {
            format!("diameter {}, length {}", num(c.diameter), num(c.length))
        })
    };
    let _ = write!(
        h,
        "<section id=\"check\">\n<h2>Collision check</h2>\n<table class=\"kv\">\n\
         <tr><th>checking</th><td>{}</td></tr>\n<tr><th>shank</th><td>{}</td></tr>\n\
         <tr><th>holder</th><td>{}</td></tr>\n<tr><th>check surfaces</th><td>{} ({} triangles, within {} of the \
         surfaces they stand for)</td></tr>\n<tr><th>solids of the part</th><td>{}</td></tr>\n\
         <tr><th>not checked</th><td>{}</td></tr>\n</table>\n\
         <p class=\"note\">A point of a check surface is cut when it lies deeper than the tolerance inside the \
         tool (flutes, and shank and holder when given) at some time of the motion; the contact with the machined \
         surface within the tolerance is not a collision. Every face of a CAD model within the tool's reach of \
         the machined faces, a mesh input itself and every --check file are check surfaces. Clearance: the \
         smallest signed distance measured from a check surface to the tool.</p>\n",
        if ck.enabled { "on" } else { "OFF (--no-check)" },
        esc(&cyl(&report.tool.shank)),
        esc(&cyl(&report.tool.holder)),
        ck.surfaces.len(),
        ck.triangles,
        num(ck.chord),
        if ck.solids.is_empty() {
            "none (no closed shell)".to_string()
        } else {
            esc(&ck.solids.join(", "))
        },
        if ck.unchecked.is_empty() {
            "nothing".to_string()
        } else {
            esc(&ck.unchecked.join(", "))
        },
    );
    if !ck.surfaces.is_empty() {
        let _ = writeln!(
            h,
            "<details><summary>the {} check surfaces</summary><p class=\"note\">{}</p></details>",
            ck.surfaces.len(),
            esc(&ck.surfaces.join("; "))
        );
    }
    h.push_str("</section>\n");

    // Histograms.
    h.push_str("<section id=\"errors\">\n<h2>Errors</h2>\n<div class=\"cols\">\n");
    let vertex_values: Vec<f64> = if maps_ok {
        maps.error.iter().map(|e| e / map_tol).collect()
    } else {
        Vec::new()
    };
    let sample_values: Vec<f64> = atlas
        .selected
        .iter()
        .flat_map(|&i| atlas.patches[i].errors.errors.iter().map(|e| e / tol_internal))
        .collect();
    let on_boundary: usize = atlas
        .selected
        .iter()
        .map(|&i| atlas.patches[i].errors.on_boundary.iter().filter(|&&b| b).count())
        .sum();
    let _ = writeln!(
        h,
        "<figure id=\"hist-vertices\">{}<figcaption>The vertex error map (the colours of the view): at each of the \
         surface's vertices, the signed distance to the swept tool of the nearest selected patch, in tolerances; \
         vertices farther than {RANGE} tolerances from every selected patch have no value.</figcaption></figure>",
        histogram_svg(&Histogram::of(&vertex_values), "vertices", tol_model)
    );
    let _ = writeln!(
        h,
        "<figure id=\"hist-samples\">{}<figcaption>The error samples of eq. (24) of the selected patches (m \
         &times; n per patch, all of them, {on_boundary} with their footpoint on the surface boundary), in \
         tolerances; the table's max and min errors are the extremes of these.</figcaption></figure>",
        histogram_svg(&Histogram::of(&sample_values), "samples", tol_model)
    );
    h.push_str("</div>\n</section>\n");

    // Parameters and timings.
    h.push_str("<section id=\"params\">\n<h2>Parameters</h2>\n<div class=\"cols\">\n");
    if let serde_json::Value::Object(groups) = &report.params {
        let order = |k: &str| {
            ["table1", "grow", "vsa"]
                .iter()
                .position(|g| *g == k)
                .unwrap_or(usize::MAX)
        };
        let mut groups: Vec<_> = groups.iter().collect();
        groups.sort_by_key(|(k, _)| order(k));
        for (group, value) in groups {
            let mut rows = Vec::new();
            flatten("", value, &mut rows);
            let _ = writeln!(h, "<table class=\"kv\"><caption>{}</caption>", esc(group));
            for (k, v) in rows {
                let _ = writeln!(h, "<tr><th>{}</th><td>{}</td></tr>", esc(&k), esc(&v));
            }
            h.push_str("</table>\n");
        }
    }
    h.push_str(
        "</div>\n<p class=\"note\">table1: the paper's Table 1 (lengths relative to the longest bounding-box side); \
         grow: how patches are optimised and grown (internal units); vsa: the segmentation.</p>\n</section>\n",
    );
    h.push_str("<section id=\"timings\">\n<h2>Timings</h2>\n<table class=\"kv\">\n");
    let total: f64 = atlas.timings.iter().map(|(_, s)| s).sum();
    for (stage, secs) in &atlas.timings {
        let _ = writeln!(
            h,
            "<tr><th>{}</th><td class=\"num\">{:.3} s</td><td><span class=\"bar\" style=\"width:{:.1}px\"></span>\
             </td></tr>",
            esc(stage),
            secs,
            if total > 0.0 { 240.0 * secs / total } else { 0.0 }
        );
    }
    let _ = write!(
        h,
        "<tr><th>total</th><td class=\"num\">{total:.3} s</td><td></td></tr>\n</table>\n</section>\n\
         <footer>Written by conefit {}. Everything in this page is in the file itself.</footer>\n",
        env!("CARGO_PKG_VERSION")
    );

    // State for tests, the data and the view.
    h.push_str(
        "<pre id=\"conefit-errors\" hidden></pre>\n<div id=\"conefit-status\" data-state=\"loading\" hidden>\
         </div>\n<script type=\"application/json\" id=\"conefit-data\">",
    );
    h.push_str(&script_json(&view_data(surface, atlas, maps, maps_ok, cone_model)));
    let _ = write!(h, "</script>\n<script>\n{VIEW}</script>\n</body>\n</html>\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_sources_cannot_end_their_elements() {
        for src in [ERROR_HOOK, VIEW] {
            assert!(!src.to_ascii_lowercase().contains("</script"));
        }
        assert!(!STYLE.to_ascii_lowercase().contains("</style"));
    }
}
