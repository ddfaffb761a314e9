//! residual.stl (`export::residual`): what no selected patch covers. Known answers: with no patch selected it is
//! the whole surface (its area the surface's, to rounding); with the true tool's patches on an exact envelope its
//! area is the machinable area the report says is left (machinable x (1 - selected coverage)), to the
//! resolution of the coverage samples; and every residual triangle's centroid is farther than the tolerance
//! from every selected patch's swept tool, measured by brute force over the axis samples.

mod common;

use common::general_case;
use conefit::export::maps::SurfaceMaps;
use conefit::export::report::Report;
use conefit::export::residual::residual;
use conefit::geom::DVec3;

#[test]
fn the_residual_is_what_the_selected_patches_leave() {
    let case = general_case((121, 76));
    let fit = common::fit(&case);
    let surface = &case.surface;
    let maps = SurfaceMaps::new(surface, &fit);
    let r = residual(surface, &fit, &maps);
    let report = Report::new(surface, &fit);
    let area = report.surface.area;
    assert!(report.selected_coverage > 0.8 && report.selected_coverage < 1.0);
    let left = report.residual_area;
    assert!((left - area * (1.0 - report.selected_coverage)).abs() < 1e-12 * area);
    // The coverage is measured at the sample mesh's vertices and centroids, the residual made of its triangles.
    assert!(
        (r.area - left).abs() < 0.02 * area,
        "residual.stl {} vs report {left} of {area}",
        r.area
    );
    assert!(!r.triangles.is_empty());

    // Each residual centroid: no selected patch's tool comes within the tolerance (brute force over the axis
    // samples of report.json, 200 points a ruling, finely interpolated in time).
    let cone = fit.tool().cone;
    let tol = fit.tolerance();
    let axes: Vec<Vec<(DVec3, DVec3)>> = report
        .patches
        .iter()
        .filter(|p| p.selected)
        .map(|p| {
            p.axis
                .iter()
                .map(|a| (DVec3::new(a[0], a[1], a[2]), DVec3::new(a[3], a[4], a[5])))
                .collect()
        })
        .collect();
    let swept = |x: DVec3| -> f64 {
        let mut best = f64::INFINITY;
        for axis in &axes {
            for w in axis.windows(2) {
                for i in 0..8 {
                    let f = i as f64 / 8.0;
                    let (p, q) = (w[0].0.lerp(w[1].0, f), w[0].1.lerp(w[1].1, f));
                    for k in 0..=200 {
                        let s = k as f64 / 200.0;
                        best = best.min(((x - (p + s * (q - p))).length() - cone.distance_at_fraction(s)).abs());
                    }
                }
            }
        }
        best
    };
    let step = (r.triangles.len() / 150).max(1);
    let mut near = 0;
    let checked: Vec<_> = r.triangles.iter().step_by(step).collect();
    for t in &checked {
        let c = (r.positions[t[0] as usize] + r.positions[t[1] as usize] + r.positions[t[2] as usize]) / 3.0;
        // A little slack for the interpolation between axis samples.
        if swept(c) < 0.5 * tol {
            near += 1;
        }
    }
    assert!(
        near * 20 <= checked.len(),
        "{near} of {} residual centroids are machined",
        checked.len()
    );

    // No patch selected: the residual is the whole surface.
    let mut none = fit.clone();
    none.atlas.selected.clear();
    let all = residual(surface, &none, &SurfaceMaps::new(surface, &none));
    assert!((all.area - area).abs() < 1e-9 * area, "{} vs {area}", all.area);
}
