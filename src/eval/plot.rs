//! PNG figures of the evaluation reports (plotters, drawn into a buffer and encoded by `image`).
//! Text uses the bundled DejaVu Sans (`assets/fonts`, Bitstream Vera licence), so plots look the
//! same on every machine, fonts installed or not.

use super::fill::{mean_std, FillReport, METHODS, PAPER_TABLE_I};
use anyhow::{anyhow, Context, Result};
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../../assets/fonts/DejaVuSans.ttf"),
        );
    });
}

const SIZE: (u32, u32) = (800, 500);

/// The label of a category axis with category k spanning [k, k + 1): its name at the centre tick,
/// nothing at the others.
fn category_label(names: &[String], x: f64) -> String {
    let k = x.floor() as usize;
    if (x - x.floor() - 0.5).abs() < 0.01 && k < names.len() {
        names[k].clone()
    } else {
        String::new()
    }
}

/// Draws into an RGB buffer with `draw`, then writes it as PNG at `path` (atomically).
fn png(
    path: &Path,
    draw: impl FnOnce(DrawingArea<BitMapBackend, plotters::coord::Shift>) -> Result<()>,
) -> Result<()> {
    register_font();
    let mut buf = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        draw(root.clone())?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    let img = image::RgbImage::from_raw(SIZE.0, SIZE.1, buf).context("plot buffer")?;
    let tmp = path.with_extension("png.tmp");
    img.save_with_format(&tmp, image::ImageFormat::Png)
        .with_context(|| format!("{}: cannot write", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("{}: cannot write", path.display()))
}

fn e<E: std::fmt::Display>(x: E) -> anyhow::Error {
    anyhow!("plotting: {x}")
}

/// The series legend every plot uses: a light box with a black border.
fn legend<'a, DB, CT>(chart: &mut ChartContext<'a, DB, CT>) -> Result<()>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(e)
}

/// Writes errors_by_method.png, error_by_level.png and refractiveness.png.
pub fn fill_plots(rep: &FillReport, out: &Path) -> Result<()> {
    let pd = usize::from(rep.sweep.contains("two"));
    // Mean |error| per method (ours, the paper's) with ±σ whiskers.
    png(&out.join("errors_by_method.png"), |root| {
        let top = METHODS
            .iter()
            .enumerate()
            .map(|(k, m)| {
                let (a, b, ..) = rep.table_i[*m];
                let p = PAPER_TABLE_I[pd][k];
                (a + b).max(p.0 + p.1)
            })
            .filter(|x| x.is_finite())
            .fold(1.0, f64::max);
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "Fill-level error per method (mean ± std)",
                ("sans-serif", 22),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(0f64..METHODS.len() as f64, 0f64..top * 1.1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(METHODS.len() * 2 + 1)
            .x_label_formatter(&|x| category_label(METHODS.map(str::to_string).as_slice(), *x))
            .y_desc("|error| [mm]")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        for (k, m) in METHODS.iter().enumerate() {
            let (a, b, ..) = rep.table_i[*m];
            let p = PAPER_TABLE_I[pd][k];
            for (off, (mean, sd), color) in [
                (0.15, (a, b), BLUE.mix(0.8)),
                (0.5, (p.0, p.1), RED.mix(0.5)),
            ] {
                if !mean.is_finite() {
                    continue;
                }
                let x0 = k as f64 + off;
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
            }
        }
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(0.0, 0.0), (0.0, 0.0)],
                BLUE.mix(0.8).filled(),
            )))
            .map_err(e)?
            .label("liquidsim (simulated)")
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], BLUE.mix(0.8).filled()));
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(0.0, 0.0), (0.0, 0.0)],
                RED.mix(0.5).filled(),
            )))
            .map_err(e)?
            .label(format!("paper 1, dataset {}", ["one", "two"][pd]))
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], RED.mix(0.5).filled()));
        legend(&mut chart)?;
        Ok(())
    })?;
    // Mean |error| in % of full per level, one line per method.
    let levels = [0.25, 0.5, 0.75, 1.0];
    png(&out.join("error_by_level.png"), |root| {
        let series: Vec<(&str, Vec<(f64, f64)>)> = METHODS
            .iter()
            .map(|m| {
                let pts = levels
                    .iter()
                    .filter_map(|f| {
                        let v: Vec<f64> = rep
                            .runs
                            .iter()
                            .filter(|r| (r.truth.fill_fraction - f).abs() < 1e-6)
                            .filter_map(|r| {
                                r.height(m).map(|h| {
                                    100.0 * (h - r.truth.fill_height_m).abs()
                                        / r.truth.full_height_m
                                })
                            })
                            .collect();
                        let (mean, _) = mean_std(&v);
                        mean.is_finite().then_some((f * 100.0, mean))
                    })
                    .collect();
                (*m, pts)
            })
            .collect();
        let top = series
            .iter()
            .flat_map(|s| s.1.iter().map(|p| p.1))
            .fold(1.0, f64::max);
        let mut chart = ChartBuilder::on(&root)
            .caption("Error by fill level", ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(20f64..105f64, 0f64..top * 1.1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("fill level [% of full]")
            .y_desc("mean |error| [% of full]")
            .label_style(("sans-serif", 14))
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
        legend(&mut chart)?;
        Ok(())
    })?;
    // Estimated refractiveness per run against the tabulated index (∞ drawn at the top).
    png(&out.join("refractiveness.png"), |root| {
        let liquids: Vec<String> = rep.table_ii.keys().cloned().collect();
        let inf_at = 1.52;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "Eq. 22 refractiveness per run (top row: ∞ = opaque)",
                ("sans-serif", 22),
            )
            .margin(15)
            .x_label_area_size(60)
            .y_label_area_size(55)
            .build_cartesian_2d(0f64..liquids.len().max(1) as f64, 1.30f64..1.54f64)
            .map_err(e)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(liquids.len() * 2 + 1)
            .x_label_formatter(&|x| category_label(&liquids, *x))
            .y_desc("refractiveness r")
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(e)?;
        for (k, l) in liquids.iter().enumerate() {
            let runs: Vec<_> = rep.runs.iter().filter(|r| &r.truth.liquid == l).collect();
            let pts: Vec<(f64, f64)> = runs
                .iter()
                .enumerate()
                .filter_map(|(j, r)| {
                    let est = r.estimate.as_ref().ok()?;
                    let x = k as f64 + 0.2 + 0.6 * (j as f64 + 0.5) / runs.len() as f64;
                    Some((x, est.refractiveness.unwrap_or(inf_at)))
                })
                .collect();
            chart
                .draw_series(pts.into_iter().map(|p| Circle::new(p, 3, BLUE.filled())))
                .map_err(e)?;
            let truth = runs.first().and_then(|r| r.truth.n_ir).unwrap_or(inf_at);
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(k as f64 + 0.1, truth), (k as f64 + 0.9, truth)],
                    RED.stroke_width(2),
                )))
                .map_err(e)?;
        }
        Ok(())
    })?;
    Ok(())
}

/// Writes sigma.png, spectra.png, search_nn.png, search_regression.png and conditions*.png.
pub fn viscosity_plots(rep: &super::viscosity::ViscosityReport, out: &Path) -> Result<()> {
    let colors = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK];
    // σ[t] of one trial per liquid with its fitted exponential (Fig. 3, left).
    png(&out.join("sigma.png"), |root| {
        let top = rep
            .examples
            .iter()
            .flat_map(|(_, t)| t.d_raw.iter().copied())
            .fold(1e-9, f64::max);
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "σ[t] after the trigger, with α e^(−k t) fitted up to t_cutoff",
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0f64..300f64, 0f64..top * 1.05)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("frame after the trigger (30 Hz)")
            .y_desc("σ / trigger threshold")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        for (i, (liquid, t)) in rep.examples.iter().enumerate() {
            let c = colors[i % colors.len()];
            chart
                .draw_series(LineSeries::new(
                    t.d_raw
                        .iter()
                        .take(300)
                        .enumerate()
                        .map(|(k, v)| (k as f64, *v)),
                    c.mix(0.6),
                ))
                .map_err(e)?
                .label(format!("{liquid}: k = {:.4}/frame", t.fit.k))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], c));
            chart
                .draw_series(LineSeries::new(
                    (0..=t.fit.t_cutoff)
                        .map(|k| (k as f64, t.fit.alpha * (-t.fit.k * k as f64).exp())),
                    c.stroke_width(3),
                ))
                .map_err(e)?;
        }
        legend(&mut chart)?;
        Ok(())
    })?;
    // Power spectra (Fig. 3, right), first 150 bins.
    png(&out.join("spectra.png"), |root| {
        let bins = 150usize;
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
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "Power spectrum of d_raw (bins 1–150 of 250)",
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0f64..bins as f64, (bottom..top * 2.0).log_scale())
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("frequency bin (30 Hz / 500 per bin)")
            .y_desc("|X|² of d_raw")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        for (i, (liquid, t)) in rep.examples.iter().enumerate() {
            let c = colors[i % colors.len()];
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
        legend(&mut chart)?;
        Ok(())
    })?;
    // The parameter-search maps (Fig. 4).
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
        png(&out.join(name), |root| {
            let (nd, nft) = (map.error.len(), map.error.first().map_or(0, |r| r.len()));
            let vals: Vec<f64> = map.error.iter().flatten().flatten().copied().collect();
            let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let mut chart = ChartBuilder::on(&root)
                .caption(
                    format!(
                        "{what}: best {:.3} at N_d = {}, N_ft = {} (dark = low, grey = not fitted)",
                        map.best_error, map.best.n_d, map.best.n_ft
                    ),
                    ("sans-serif", 16),
                )
                .margin(15)
                .x_label_area_size(40)
                .y_label_area_size(50)
                .build_cartesian_2d(0.5f64..nd as f64 + 0.5, 0.5f64..nft as f64 + 0.5)
                .map_err(e)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("N_d")
                .y_desc("N_ft")
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(e)?;
            let cells =
                map.error.iter().enumerate().flat_map(|(i, row)| {
                    row.iter().enumerate().map(move |(j, v)| (i + 1, j + 1, *v))
                });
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
        })?;
    }
    // Per condition: every sequence's regression viscosity, the true one, NN right or wrong
    // (Fig. 5 for training, Fig. 6 for the tests).
    let sets = std::iter::once(("conditions.png".to_string(), &rep.training)).chain(
        rep.tests
            .iter()
            .enumerate()
            .map(|(i, t)| (format!("conditions_test{}.png", i + 1), t)),
    );
    for (name, d) in sets {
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
        png(&out.join(&name), |root| {
            let mut chart = ChartBuilder::on(&root)
                .caption(
                    "Regression viscosity per sequence (blue: NN right, red: NN wrong; bar: truth)",
                    ("sans-serif", 16),
                )
                .margin(15)
                .x_label_area_size(30)
                .y_label_area_size(55)
                .build_cartesian_2d(0f64..names.len().max(1) as f64, bottom * 1.1..top * 1.2)
                .map_err(e)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(0)
                .x_desc(format!(
                    "{} conditions (container, fill, liquid; see report.md)",
                    names.len()
                ))
                .y_desc("ν [cSt]")
                .label_style(("sans-serif", 14))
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
                let members: Vec<&super::viscosity::SequenceResult> = d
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
        })?;
    }
    Ok(())
}
