//! The inline SVG charts, readable without JavaScript: the error colour bar and the histograms of the errors.

use super::text::{num, pct, rgb};
use crate::export::maps::{error_colour, RANGE};
use std::fmt::Write as _;

/// Histogram bins over [-RANGE, RANGE] tolerances (half a tolerance each).
const BINS: usize = 40;

/// Counts of values in tolerances over [-range, range] in `BINS` bins; the rest below, above or missing.
pub(super) struct Histogram {
    range: f64,
    bins: Vec<usize>,
    below: usize,
    above: usize,
    missing: usize,
    total: usize,
}

impl Histogram {
    /// Over the smallest of +-1, 2, 5 or 10 tolerances that holds 99% of the values with a value.
    pub(super) fn of(values: &[f64]) -> Self {
        let mut sizes: Vec<f64> = values.iter().filter(|v| !v.is_nan()).map(|v| v.abs()).collect();
        sizes.sort_by(f64::total_cmp);
        let q99 = sizes
            .get((sizes.len() as f64 * 0.99) as usize)
            .or(sizes.last())
            .copied()
            .unwrap_or(0.0);
        let range = [1.0, 2.0, 5.0].into_iter().find(|&r| q99 <= r).unwrap_or(RANGE);
        Self::over(values, range)
    }

    fn over(values: &[f64], range: f64) -> Self {
        let mut h = Histogram {
            range,
            bins: vec![0; BINS],
            below: 0,
            above: 0,
            missing: 0,
            total: values.len(),
        };
        for &v in values {
            if v.is_nan() {
                h.missing += 1;
            } else if v < -range {
                h.below += 1;
            } else if v > range {
                h.above += 1;
            } else {
                let k = ((v + range) / (2.0 * range) * BINS as f64).floor() as usize;
                h.bins[k.min(BINS - 1)] += 1;
            }
        }
        h
    }
}

/// SVG geometry shared by the colour bar and the histograms: the x axis spans [-RANGE, RANGE] tolerances.
const SVG_W: f64 = 640.0;
const SVG_LEFT: f64 = 72.0;
const SVG_RIGHT: f64 = 16.0;

fn svg_x(v: f64, range: f64) -> f64 {
    SVG_LEFT + (v + range) / (2.0 * range) * (SVG_W - SVG_LEFT - SVG_RIGHT)
}

/// The error colour scale: blue overcut, white, red undercut over +-RANGE tolerances; an SVG gradient with stops
/// at the breaks of [`error_colour`] (which is piecewise linear between them), ticks in tolerances and in model
/// units.
pub(super) fn colour_bar_svg(tol_model: f64) -> String {
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg class=\"colour-bar\" viewBox=\"0 0 {SVG_W} 74\" width=\"{SVG_W}\" height=\"74\" role=\"img\" \
         aria-label=\"error colour scale\"><defs><linearGradient id=\"error-scale\" x1=\"0\" x2=\"1\" y1=\"0\" \
         y2=\"0\">"
    );
    for v in [-RANGE, -1.0, 0.0, 1.0, RANGE] {
        let _ = write!(
            s,
            "<stop offset=\"{:.4}\" stop-color=\"{}\"/>",
            (v + RANGE) / (2.0 * RANGE),
            rgb(error_colour(v, 1.0))
        );
    }
    let (x0, x1) = (svg_x(-RANGE, RANGE), svg_x(RANGE, RANGE));
    let _ = write!(
        s,
        "</linearGradient></defs><text x=\"{x0}\" y=\"11\" class=\"lbl\">overcut (the tool cuts in)</text>\
         <text x=\"{x1}\" y=\"11\" class=\"lbl\" text-anchor=\"end\">undercut (material left)</text>\
         <rect x=\"{x0}\" y=\"16\" width=\"{}\" height=\"18\" fill=\"url(#error-scale)\" stroke=\"#666\" \
         stroke-width=\"0.5\"/>",
        x1 - x0
    );
    for v in ticks(RANGE) {
        let x = svg_x(v, RANGE);
        let _ = write!(
            s,
            "<line x1=\"{x:.1}\" x2=\"{x:.1}\" y1=\"34\" y2=\"39\" stroke=\"#333\"/><text x=\"{x:.1}\" y=\"51\" \
             text-anchor=\"middle\" class=\"tick\">{}</text>",
            tick(v),
        );
        // Model units where there is room for them (not at +-1 tolerance, next to 0).
        if v.abs() != 1.0 {
            let _ = write!(
                s,
                "<text x=\"{x:.1}\" y=\"64\" text-anchor=\"middle\" class=\"tick sub\">{}</text>",
                num(v * tol_model)
            );
        }
    }
    let _ = write!(
        s,
        "<text x=\"4\" y=\"51\" class=\"tick\">tol</text><text x=\"4\" y=\"64\" class=\"tick sub\">model</text>\
         </svg>"
    );
    s
}

/// Ticks over [-range, range] tolerances: the ends, the halves, +-1 and 0.
fn ticks(range: f64) -> Vec<f64> {
    let mut t = vec![-range, -0.5 * range, -1.0, 0.0, 1.0, 0.5 * range, range];
    t.retain(|v| v.abs() <= range);
    t.sort_by(f64::total_cmp);
    t.dedup();
    t
}

fn tick(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else {
        format!("{v:+}").replace('-', "&minus;")
    }
}

/// A histogram as SVG, bars coloured by the error scale, with the counts outside the range and missing.
pub(super) fn histogram_svg(h: &Histogram, what: &str, tol_model: f64) -> String {
    let (height, top, bottom) = (200.0, 14.0, 150.0);
    let r = h.range;
    let x = |v: f64| svg_x(v, r);
    let peak = h.bins.iter().copied().max().unwrap_or(0);
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg class=\"histogram\" viewBox=\"0 0 {SVG_W} {height}\" width=\"{SVG_W}\" height=\"{height}\" \
         role=\"img\" aria-label=\"histogram of the errors of the {what}\" data-total=\"{}\" data-range=\"{r}\">",
        h.total
    );
    if peak == 0 {
        let _ = write!(
            s,
            "<text x=\"{}\" y=\"80\" text-anchor=\"middle\" class=\"lbl\">no {what} with an error within \
             &plusmn;{r} tolerances</text>",
            SVG_W / 2.0
        );
    }
    let width = 2.0 * r / BINS as f64;
    for (k, &count) in h.bins.iter().enumerate() {
        let a = -r + width * k as f64;
        let bh = if peak > 0 {
            (bottom - top) * count as f64 / peak as f64
        } else {
            0.0
        };
        let _ = write!(
            s,
            "<rect x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"{}\" stroke=\"#555\" \
             stroke-width=\"0.4\"><title>{} to {} tolerances: {count} {what}</title></rect>",
            x(a),
            bottom - bh,
            x(a + width) - x(a),
            bh,
            rgb(error_colour(a + 0.5 * width, 1.0)),
            tick(a),
            tick(a + width),
        );
    }
    for v in [-1.0, 1.0] {
        let _ = write!(
            s,
            "<line x1=\"{0:.1}\" x2=\"{0:.1}\" y1=\"{top}\" y2=\"{bottom}\" stroke=\"#333\" stroke-dasharray=\"3 3\"/>",
            x(v)
        );
    }
    let _ = write!(
        s,
        "<line x1=\"{}\" x2=\"{}\" y1=\"{bottom}\" y2=\"{bottom}\" stroke=\"#333\"/><text x=\"{}\" y=\"{}\" \
         text-anchor=\"end\" class=\"tick\">{peak}</text><text x=\"{}\" y=\"{bottom}\" text-anchor=\"end\" \
         class=\"tick\">0</text>",
        x(-r),
        x(r),
        SVG_LEFT - 4.0,
        top + 4.0,
        SVG_LEFT - 4.0
    );
    for v in ticks(r) {
        let _ = write!(
            s,
            "<line x1=\"{0:.1}\" x2=\"{0:.1}\" y1=\"{bottom}\" y2=\"{1}\" stroke=\"#333\"/><text x=\"{0:.1}\" \
             y=\"{2}\" text-anchor=\"middle\" class=\"tick\">{3}</text>",
            x(v),
            bottom + 5.0,
            bottom + 17.0,
            tick(v)
        );
    }
    let pct_of = |n: usize| {
        if h.total > 0 {
            format!(" ({}%)", pct(n as f64 / h.total as f64))
        } else {
            String::new()
        }
    };
    let _ = write!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" class=\"lbl\">error / tolerance (1 tolerance = {} model \
         units); {} {what} in all</text><text x=\"{}\" y=\"{}\" text-anchor=\"middle\" class=\"tick\">below \
         &minus;{r}: {}{}; above +{r}: {}{}; no value: {}{}</text></svg>",
        SVG_W / 2.0,
        bottom + 32.0,
        num(tol_model),
        h.total,
        SVG_W / 2.0,
        bottom + 46.0,
        h.below,
        pct_of(h.below),
        h.above,
        pct_of(h.above),
        h.missing,
        pct_of(h.missing),
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_bins_and_outliers() {
        let h = Histogram::over(&[-20.0, -10.0, -0.1, 0.0, 0.2, 10.0, 11.0, f64::NAN], RANGE);
        assert_eq!((h.below, h.above, h.missing, h.total), (1, 1, 1, 8));
        assert_eq!(h.bins.iter().sum::<usize>(), 5);
        assert_eq!(h.bins[0], 1);
        assert_eq!(h.bins[BINS - 1], 1);
        assert_eq!(h.bins[BINS / 2 - 1], 1);
        assert_eq!(h.bins[BINS / 2], 2);
        // The range holds 99% of the values: +-1 tolerance for small errors, wider for more.
        assert_eq!(Histogram::of(&[0.1, -0.2, f64::NAN]).range, 1.0);
        assert_eq!(Histogram::of(&[0.1, -3.0]).range, 5.0);
        assert_eq!(Histogram::of(&[50.0]).range, RANGE);
        assert_eq!(Histogram::of(&[]).range, 1.0);
        assert_eq!(ticks(1.0), vec![-1.0, -0.5, 0.0, 0.5, 1.0]);
        assert_eq!(ticks(2.0), vec![-2.0, -1.0, 0.0, 1.0, 2.0]);
    }
}
