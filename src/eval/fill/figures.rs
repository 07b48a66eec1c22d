//! The fill-level evaluation's figures: Table I as bars beside the paper's, the error by fill
//! level, and Eq. 22's refractiveness per run against the tabulated index.

use super::{FillReport, METHODS, PAPER_TABLE_I};
use crate::eval::plot::{axes, category_axes, chart_on, e, legend, legend_box, png, Chart, Figure};
use crate::eval::stats::mean_std;
use anyhow::Result;
use plotters::prelude::*;
use std::path::Path;

/// The fill levels of paper 1's sweeps, fractions of full.
const LEVELS: [f64; 4] = [0.25, 0.5, 0.75, 1.0];

/// Where the refractiveness plot draws r = ∞ (an opaque liquid): its top row.
const INFINITE_R_AT: f64 = 1.52;

/// Writes errors_by_method.png, error_by_level.png and refractiveness.png into `out`.
pub(super) fn write_all(rep: &FillReport, out: &Path) -> Result<()> {
    png(&out.join("errors_by_method.png"), |root| {
        errors_by_method(rep, &root)
    })?;
    png(&out.join("error_by_level.png"), |root| {
        error_by_level(rep, &root)
    })?;
    png(&out.join("refractiveness.png"), |root| {
        refractiveness(rep, &root)
    })
}

/// Mean |error| per method (ours, the paper's) with ±σ whiskers; a user's predictions, when
/// given, as the first bar.
fn errors_by_method(rep: &FillReport, root: &Figure) -> Result<()> {
    let pd = rep.paper_dataset();
    // (label, ours (mean, std), the paper's (mean, std)).
    type Bar = (String, (f64, f64), (f64, f64));
    let mut bars: Vec<Bar> = Vec::new();
    if let Some(p) = &rep.predictions {
        bars.push((
            "predictions".into(),
            (p.table_i.0, p.table_i.1),
            (f64::NAN, f64::NAN),
        ));
    }
    for (k, m) in METHODS.iter().enumerate() {
        let (a, b, ..) = rep.table_i[*m];
        let p = PAPER_TABLE_I[pd][k];
        bars.push((m.to_string(), (a, b), (p.0, p.1)));
    }
    let top = bars
        .iter()
        .map(|(_, (a, b), (c, d))| (a + b).max(c + d))
        .filter(|x| x.is_finite())
        .fold(1.0, f64::max);
    let mut chart = chart_on(
        root,
        "Fill-level error per method (mean ± std)",
        22,
        (40, 55),
    )
    .build_cartesian_2d(0f64..bars.len() as f64, 0f64..top * 1.1)
    .map_err(e)?;
    let labels: Vec<String> = bars.iter().map(|b| b.0.clone()).collect();
    category_axes(&mut chart, &labels, "|error| [mm]", 14)?;
    for (k, (_, ours, paper)) in bars.iter().enumerate() {
        for (off, (mean, sd), color) in [(0.15, *ours, BLUE.mix(0.8)), (0.5, *paper, RED.mix(0.5))]
        {
            if mean.is_finite() {
                bar_with_whisker(&mut chart, k as f64 + off, mean, sd, color)?;
            }
        }
    }
    legend_box(&mut chart, BLUE.mix(0.8), "liquidsim (simulated)".into())?;
    legend_box(
        &mut chart,
        RED.mix(0.5),
        format!("paper 1, dataset {}", ["one", "two"][pd]),
    )?;
    legend(&mut chart)
}

/// A bar 0.33 wide from `x0` up to `mean`, with a whisker from `mean − sd` (at least 0) to
/// `mean + sd` at its centre.
fn bar_with_whisker(
    chart: &mut Chart,
    x0: f64,
    mean: f64,
    sd: f64,
    color: RGBAColor,
) -> Result<()> {
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(x0, 0.0), (x0 + 0.33, mean)],
            color.filled(),
        )))
        .map_err(e)?;
    let xc = x0 + 0.165;
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(xc, (mean - sd).max(0.0)), (xc, mean + sd)],
            BLACK,
        )))
        .map_err(e)?;
    Ok(())
}

/// Per method (and the user's predictions), the mean |error| in % of full at each fill level
/// that has estimates: (level in %, mean).
fn errors_by_level(rep: &FillReport) -> Vec<(&'static str, Vec<(f64, f64)>)> {
    // Each series' estimates as (fill fraction, |error| in % of full).
    let mut series: Vec<(&'static str, Vec<(f64, f64)>)> = Vec::new();
    if let Some(p) = &rep.predictions {
        let full: std::collections::BTreeMap<u64, f64> = rep
            .runs
            .iter()
            .map(|r| (r.truth.run, r.truth.full_height_m))
            .collect();
        let errors = p
            .scored
            .iter()
            .filter_map(|s| {
                let h = s.predicted_m?;
                let pct = 100.0 * (h - s.fill_height_m).abs() / full.get(&s.run)?;
                Some((s.fill_fraction, pct))
            })
            .collect();
        series.push(("predictions", errors));
    }
    for m in METHODS {
        let errors = rep
            .runs
            .iter()
            .filter_map(|r| {
                let h = r.height(m)?;
                let pct = 100.0 * (h - r.truth.fill_height_m).abs() / r.truth.full_height_m;
                Some((r.truth.fill_fraction, pct))
            })
            .collect();
        series.push((m, errors));
    }
    series
        .into_iter()
        .map(|(name, errors)| {
            let means = LEVELS
                .iter()
                .filter_map(|f| {
                    let v: Vec<f64> = errors
                        .iter()
                        .filter(|(fraction, _)| (fraction - f).abs() < 1e-6)
                        .map(|e| e.1)
                        .collect();
                    let (mean, _) = mean_std(&v);
                    mean.is_finite().then_some((f * 100.0, mean))
                })
                .collect();
            (name, means)
        })
        .collect()
}

/// Mean |error| in % of full per level, one line per method.
fn error_by_level(rep: &FillReport, root: &Figure) -> Result<()> {
    let series = errors_by_level(rep);
    let top = series
        .iter()
        .flat_map(|s| s.1.iter().map(|p| p.1))
        .fold(1.0, f64::max);
    let mut chart = chart_on(root, "Error by fill level", 22, (40, 55))
        .build_cartesian_2d(20f64..105f64, 0f64..top * 1.1)
        .map_err(e)?;
    axes(
        &mut chart,
        "fill level [% of full]",
        "mean |error| [% of full]",
    )
    .draw()
    .map_err(e)?;
    for (k, (m, pts)) in series.into_iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
            .map_err(e)?
            .label(m)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 15, y)], color.stroke_width(2))
            });
        chart
            .draw_series(pts.into_iter().map(|p| Circle::new(p, 4, color.filled())))
            .map_err(e)?;
    }
    legend(&mut chart)
}

/// Estimated refractiveness per run against the tabulated index (∞ drawn at the top).
fn refractiveness(rep: &FillReport, root: &Figure) -> Result<()> {
    let liquids: Vec<String> = rep.table_ii.keys().cloned().collect();
    let mut chart = chart_on(
        root,
        "Eq. 22 refractiveness per run (top row: ∞ = opaque)",
        22,
        (60, 55),
    )
    .build_cartesian_2d(0f64..liquids.len().max(1) as f64, 1.30f64..1.54f64)
    .map_err(e)?;
    category_axes(&mut chart, &liquids, "refractiveness r", 13)?;
    for (k, l) in liquids.iter().enumerate() {
        let runs: Vec<_> = rep.runs.iter().filter(|r| &r.truth.liquid == l).collect();
        let pts: Vec<(f64, f64)> = runs
            .iter()
            .enumerate()
            .filter_map(|(j, r)| {
                let est = r.estimate.as_ref().ok()?;
                let x = k as f64 + 0.2 + 0.6 * (j as f64 + 0.5) / runs.len() as f64;
                Some((x, est.refractiveness.unwrap_or(INFINITE_R_AT)))
            })
            .collect();
        chart
            .draw_series(pts.into_iter().map(|p| Circle::new(p, 3, BLUE.filled())))
            .map_err(e)?;
        let truth = runs
            .first()
            .and_then(|r| r.truth.n_ir)
            .unwrap_or(INFINITE_R_AT);
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(k as f64 + 0.1, truth), (k as f64 + 0.9, truth)],
                RED.stroke_width(2),
            )))
            .map_err(e)?;
    }
    Ok(())
}
