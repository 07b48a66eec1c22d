//! The viscosity evaluation's figures: σ[t] with its fitted exponential and the spectra (paper
//! 2's Fig. 3), the parameter-search maps (Fig. 4) and the regression per condition (Fig. 5 for
//! training, Fig. 6 for the tests).

use super::{DatasetResults, SequenceResult, ViscosityReport};
use crate::estimate::viscosity::models::SearchMap;
use crate::eval::plot::{axes, chart_on, e, legend, png, Figure};
use anyhow::Result;
use plotters::prelude::*;
use std::path::Path;

/// One colour per example liquid, in the examples' order (repeating after six).
const COLORS: [RGBColor; 6] = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK];

/// Frames of σ[t] drawn after the trigger.
const SIGMA_FRAMES: usize = 300;

/// Spectrum bins drawn (from bin 1).
const SPECTRUM_BINS: usize = 150;

/// Writes sigma.png, spectra.png, search_nn.png, search_regression.png and conditions*.png into
/// `out`.
pub(super) fn write_all(rep: &ViscosityReport, out: &Path) -> Result<()> {
    png(&out.join("sigma.png"), |root| sigma(rep, &root))?;
    png(&out.join("spectra.png"), |root| spectra(rep, &root))?;
    for (name, map, what) in [
        (
            "search_nn.png",
            &rep.model.search.nn,
            "E_NN (leave-one-out error rate)",
        ),
        (
            "search_regression.png",
            &rep.model.search.regression,
            "E_R (leave-one-out RMSE, cSt)",
        ),
    ] {
        png(&out.join(name), |root| search_map(map, what, &root))?;
    }
    let sets = std::iter::once(("conditions.png".to_string(), &rep.training)).chain(
        rep.tests
            .iter()
            .enumerate()
            .map(|(i, t)| (format!("conditions_test{}.png", i + 1), t))
            .chain(
                rep.predictions
                    .iter()
                    .map(|p| ("conditions_predictions.png".to_string(), &p.results)),
            ),
    );
    for (name, d) in sets {
        png(&out.join(&name), |root| conditions(d, &root))?;
    }
    Ok(())
}

/// σ[t] of one trial per liquid with its fitted exponential (Fig. 3, left).
fn sigma(rep: &ViscosityReport, root: &Figure) -> Result<()> {
    let top = rep
        .examples
        .iter()
        .flat_map(|(_, t)| t.d_raw.iter().copied())
        .fold(1e-9, f64::max);
    let mut chart = chart_on(
        root,
        "σ[t] after the trigger, with α e^(−k t) fitted up to t_cutoff",
        20,
        (40, 60),
    )
    .build_cartesian_2d(0f64..SIGMA_FRAMES as f64, 0f64..top * 1.05)
    .map_err(e)?;
    axes(
        &mut chart,
        "frame after the trigger (30 Hz)",
        "σ / trigger threshold",
    )
    .draw()
    .map_err(e)?;
    for (i, (liquid, t)) in rep.examples.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        chart
            .draw_series(LineSeries::new(
                t.d_raw
                    .iter()
                    .take(SIGMA_FRAMES)
                    .enumerate()
                    .map(|(k, v)| (k as f64, *v)),
                c.mix(0.6),
            ))
            .map_err(e)?
            .label(format!("{liquid}: k = {:.4}/frame", t.fit.k))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], c));
        chart
            .draw_series(LineSeries::new(
                (0..=t.fit.t_cutoff).map(|k| (k as f64, t.fit.alpha * (-t.fit.k * k as f64).exp())),
                c.stroke_width(3),
            ))
            .map_err(e)?;
    }
    legend(&mut chart)
}

/// Power spectra of d_raw (Fig. 3, right), bins 1 to [`SPECTRUM_BINS`], on a log scale.
fn spectra(rep: &ViscosityReport, root: &Figure) -> Result<()> {
    let bins = SPECTRUM_BINS;
    let vals: Vec<f64> = rep
        .examples
        .iter()
        .flat_map(|(_, t)| t.spectrum.iter().skip(1).take(bins).copied())
        .collect();
    let top = vals.iter().copied().fold(1e-12, f64::max);
    let bottom = (top * 1e-8).max(
        vals.iter()
            .copied()
            .filter(|v| *v > 0.0)
            .fold(top, f64::min),
    );
    let mut chart = chart_on(
        root,
        "Power spectrum of d_raw (bins 1–150 of 250)",
        20,
        (40, 70),
    )
    .build_cartesian_2d(0f64..bins as f64, (bottom..top * 2.0).log_scale())
    .map_err(e)?;
    // A log-scale y axis: not a [`crate::eval::plot::Chart`], so its axes are set here.
    chart
        .configure_mesh()
        .x_desc("frequency bin (30 Hz / 500 per bin)")
        .y_desc("|X|² of d_raw")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(e)?;
    for (i, (liquid, t)) in rep.examples.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        chart
            .draw_series(LineSeries::new(
                t.spectrum
                    .iter()
                    .enumerate()
                    .skip(1)
                    .take(bins)
                    .map(|(k, v)| (k as f64, v.max(bottom))),
                c,
            ))
            .map_err(e)?
            .label(liquid.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], c));
    }
    legend(&mut chart)
}

/// A parameter-search map (Fig. 4): the leave-one-out error `what` over (N_d, N_ft), dark low,
/// light high, grey where nothing was fitted.
fn search_map(map: &SearchMap, what: &str, root: &Figure) -> Result<()> {
    let (nd, nft) = (map.error.len(), map.error.first().map_or(0, |r| r.len()));
    let vals: Vec<f64> = map.error.iter().flatten().flatten().copied().collect();
    let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let caption = format!(
        "{what}: best {:.3} at N_d = {}, N_ft = {} (dark = low, grey = not fitted)",
        map.best_error, map.best.n_d, map.best.n_ft
    );
    let mut chart = chart_on(root, caption, 16, (40, 50))
        .build_cartesian_2d(0.5f64..nd as f64 + 0.5, 0.5f64..nft as f64 + 0.5)
        .map_err(e)?;
    axes(&mut chart, "N_d", "N_ft")
        .disable_mesh()
        .draw()
        .map_err(e)?;
    let cells = map
        .error
        .iter()
        .enumerate()
        .flat_map(|(i, row)| row.iter().enumerate().map(move |(j, v)| (i + 1, j + 1, *v)));
    chart
        .draw_series(cells.map(|(i, j, v)| {
            let color = match v {
                Some(v) if hi > lo => {
                    let t = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
                    HSLColor(0.66 * t, 0.8, 0.25 + 0.5 * t).to_rgba()
                }
                Some(_) => HSLColor(0.0, 0.8, 0.25).to_rgba(),
                None => RGBColor(200, 200, 200).to_rgba(),
            };
            Rectangle::new(
                [
                    (i as f64 - 0.5, j as f64 - 0.5),
                    (i as f64 + 0.5, j as f64 + 0.5),
                ],
                color.filled(),
            )
        }))
        .map_err(e)?;
    Ok(())
}

/// Per condition of `d`: every sequence's regression viscosity (blue where NN classified it
/// right, red where wrong) and the true one as a bar (Fig. 5 for training, Fig. 6 for a test).
fn conditions(d: &DatasetResults, root: &Figure) -> Result<()> {
    let groups = d.by_condition();
    let names: Vec<String> = groups.keys().cloned().collect();
    let top = d
        .sequences
        .iter()
        .filter_map(|s| s.viscosity_cst)
        .chain(d.sequences.iter().map(|s| s.truth.viscosity_cst))
        .fold(1.0, f64::max);
    let bottom = d
        .sequences
        .iter()
        .filter_map(|s| s.viscosity_cst)
        .fold(0.0, f64::min);
    let mut chart = chart_on(
        root,
        "Regression viscosity per sequence (blue: NN right, red: NN wrong; bar: truth)",
        16,
        (30, 55),
    )
    .build_cartesian_2d(0f64..names.len().max(1) as f64, bottom * 1.1..top * 1.2)
    .map_err(e)?;
    let x_desc = format!(
        "{} conditions (container, fill, liquid; see report.md)",
        names.len()
    );
    axes(&mut chart, &x_desc, "ν [cSt]")
        .disable_x_mesh()
        .x_labels(0)
        .draw()
        .map_err(e)?;
    for (k, c) in names.iter().enumerate() {
        let nu = groups[c].4;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(k as f64 + 0.1, nu), (k as f64 + 0.9, nu)],
                BLACK.stroke_width(2),
            )))
            .map_err(e)?;
        let members: Vec<&SequenceResult> = d
            .sequences
            .iter()
            .filter(|s| s.error.is_none() && s.truth.condition() == *c)
            .collect();
        let n = members.len().max(1) as f64;
        for (m, s) in members.iter().enumerate() {
            let right = s.nn_class.as_deref() == Some(s.truth.liquid.as_str());
            let color = if right { BLUE } else { RED };
            let x = k as f64 + 0.2 + 0.6 * (m as f64 + 0.5) / n;
            chart
                .draw_series(std::iter::once(Circle::new(
                    (x, s.viscosity_cst.unwrap_or(0.0)),
                    3,
                    color.filled(),
                )))
                .map_err(e)?;
        }
    }
    Ok(())
}
