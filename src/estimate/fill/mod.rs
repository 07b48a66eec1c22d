//! Paper 1 (Do, Schubert, Burgard: "A Probabilistic Approach to Liquid Level Detection in Cups
//! Using an RGB-D Camera"): the fill level of a cup from a run of RGB-D views, by the RGB model
//! (edges), the depth model (refraction), both together, and the two baselines.
//!
//! Data flow: [`recording::read_view`] reads what the sensor gives → [`cup::detect_cup`] finds the
//! cup in the depth (RANSAC) → per view, [`cup::raw_height`] gives h_r and α and
//! [`edge::edge_height`] gives h_e ([`view_features`]) → [`FillModel::estimate`] maximises the
//! likelihoods over h ∈ [0, h_C] (Eq. 5, 7, 20, 22). [`FillModel::train`] fits the model's noise,
//! mixture and cup calibration on views with known heights (called by `eval`).
//!
//! ```no_run
//! use liquidsim::estimate::fill::{run_features, FillModel};
//! let dirs = vec![std::path::PathBuf::from("dataset/samples/000000")];
//! let (views, failures) = run_features(&dirs);
//! let est = FillModel::default().estimate(&views).unwrap();
//! println!("{:.1} mm ({} views, {} failed)", est.rgb_depth_m * 1e3, views.len(), failures.len());
//! ```

pub mod cup;
pub mod depth_model;
pub mod edge;
pub mod edge_model;
pub mod ransac;
pub mod recording;

use crate::estimate::sensor_files;
use anyhow::{bail, Context, Result};
use depth_model::{height_from_raw, DepthModel, DepthObservation, OPAQUE};
use edge_model::{EdgeKind, EdgeMixture, EdgeObservation};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// HARA14's fixed refractive index (water).
pub const HARA14_INDEX: f64 = 1.33;

/// Deepest cup accepted, metres (a tall jug is 0.3 m): a deeper "cup" is a failed detection,
/// and its height grid would grow without bound.
pub const MAX_CUP_HEIGHT_M: f64 = 0.5;

/// What one view gives, independent of any trained parameter (heights above the table plane).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewFeatures {
    /// The sample folder.
    pub dir: PathBuf,
    /// Outer radius of the detected cup (m).
    pub outer_radius_m: f64,
    /// Inner radius at the rim (m).
    pub inner_radius_rim_m: f64,
    /// Rim height above the table (m).
    pub rim_above_table_m: f64,
    /// Median height of the depth points inside the cup (m above the table), if there were any.
    pub raw_above_table_m: Option<f64>,
    /// Depth points behind `raw_above_table_m`.
    pub interior_points: usize,
    /// cos α from the depth camera.
    pub depth_cos_alpha: f64,
    /// Height of the circle on the strongest edge (m above the table).
    pub edge_above_table_m: Option<f64>,
    /// cos α from the RGB camera.
    pub rgb_cos_alpha: f64,
    /// World z of the cup's base point, from the depth camera's pose (calibration only).
    pub base_world_z_m: f64,
}

/// The features of the view in `dir`.
pub fn view_features(dir: &Path) -> Result<ViewFeatures> {
    let view = recording::read_view(dir)?;
    let (cup, cloud) = cup::detect_cup(&view, &ransac::RansacParams::default())?;
    let raw = cup::raw_height(&cup, &cloud, view.baseline_midpoint);
    let rgb_eye = view
        .rgb_from_depth
        .inverse()
        .transform_point3(glam::Vec3::ZERO);
    let mid = cup.origin + cup.up * (0.5 * cup.rim_height_m);
    let rgb_cos_alpha = cup.up.dot((rgb_eye - mid).normalize()) as f64;
    let depth_cos_alpha = match raw {
        Some((_, c, _)) => c as f64,
        None => cup.up.dot((view.baseline_midpoint - mid).normalize()) as f64,
    };
    let edge = edge::edge_height(&view, &cup);
    Ok(ViewFeatures {
        dir: dir.to_path_buf(),
        outer_radius_m: cup.outer_radius_m as f64,
        inner_radius_rim_m: cup.inner_radius_at(cup.rim_height_m) as f64,
        rim_above_table_m: cup.rim_height_m as f64,
        raw_above_table_m: raw.map(|r| r.0 as f64),
        interior_points: raw.map_or(0, |r| r.2),
        depth_cos_alpha,
        edge_above_table_m: edge.map(|e| e.0 as f64),
        rgb_cos_alpha,
        base_world_z_m: view.world_from_depth.transform_point3(cup.origin).z as f64,
    })
}

/// Features of each view in `dirs` (in parallel, in order), or why it failed; `done` is called
/// after each view (progress).
pub fn features_each(
    dirs: &[PathBuf],
    done: &(dyn Fn() + Sync),
) -> Vec<(PathBuf, Result<ViewFeatures, String>)> {
    dirs.par_iter()
        .map(|d| {
            let f = view_features(d).map_err(|e| format!("{e:#}"));
            done();
            (d.clone(), f)
        })
        .collect()
}

/// Features of every view of a run (in parallel); the views that failed, with why.
pub fn run_features(dirs: &[PathBuf]) -> (Vec<ViewFeatures>, Vec<(PathBuf, String)>) {
    let mut ok = Vec::new();
    let mut failed = Vec::new();
    for (d, r) in features_each(dirs, &|| {}) {
        match r {
            Ok(f) => ok.push(f),
            Err(e) => failed.push((d, e)),
        }
    }
    (ok, failed)
}

/// `estimate fill RUN [--run N] [--model M] [--cup-bottom-m B]` as a record (what `--json`
/// prints; the Python bindings' `estimate_fill`): the run's views (a sample, a folder of samples, or run `run`
/// of a dataset) estimated by `model` (the untrained default without one), with the cup's inner
/// bottom at `cup_bottom_m` above the table when given ([`FillModel::with_cup_bottom`]). The
/// views that failed are listed in the record and left out; a run left with none is an error
/// saying why.
pub fn estimate_recording(
    run_dir: &Path,
    run: Option<u64>,
    model: Option<&Path>,
    cup_bottom_m: Option<f64>,
) -> Result<crate::records::estimate::FillEstimateOutput<FillEstimate>> {
    use crate::records::estimate::{FailedView, FillEstimateOutput};
    let mut model = match model {
        Some(p) => FillModel::load(p)?,
        None => FillModel::default(),
    };
    if let Some(m) = cup_bottom_m {
        model = model.with_cup_bottom(m).context("--cup-bottom-m")?;
    }
    let dirs = recording::run_dirs(run_dir, run)?;
    let (views, failed) = run_features(&dirs);
    let estimate = model
        .estimate_run(&views, &failed)
        .with_context(|| format!("{}: no fill level", run_dir.display()))?;
    Ok(FillEstimateOutput {
        run: run_dir.to_path_buf(),
        estimate,
        failed_views: failed
            .into_iter()
            .map(|(dir, error)| FailedView { dir, error })
            .collect(),
    })
}

/// A fill-level model: the cup calibration, the depth model and the RGB mixture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FillModel {
    /// [`crate::records::FILL_MODEL_VERSION`]; a model written before the field existed reads
    /// as version 1 (its shape is version 1).
    #[serde(default)]
    pub format_version: crate::records::FormatVersion<{ crate::records::FILL_MODEL_VERSION }>,
    /// Inner bottom above the table (m): not visible from outside, so a per-cup calibration
    /// (untrained default: 7 mm, a usual ceramic mug).
    pub bottom_thickness_m: f64,
    /// "Full" is this far below the rim (m; paper 1: 2 cm).
    pub full_below_rim_m: f64,
    /// Height grid step of the argmax (m).
    pub height_step_m: f64,
    /// Eq. 12–22.
    pub depth: DepthModel,
    /// Eq. 6–7.
    pub edge: EdgeMixture,
    /// Training provenance: runs and views, and the BIC of each mixture tried.
    #[serde(default)]
    pub training: Option<TrainingSummary>,
}

/// What a model was fitted on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct TrainingSummary {
    /// Training views with a depth feature / with an edge feature.
    pub depth_views: usize,
    /// See `depth_views`.
    pub edge_views: usize,
    /// BIC of each candidate mixture (components, BIC).
    pub bic: Vec<(Vec<EdgeKind>, f64)>,
}

/// Highest inner bottom [`FillModel::with_cup_bottom`] takes, metres (a cup's bottom is at most
/// a few centimetres thick).
pub const MAX_CUP_BOTTOM_M: f64 = 0.1;

/// Refuses an inner-bottom height outside [0, [`MAX_CUP_BOTTOM_M`]] metres (or not a number).
pub fn check_cup_bottom(metres: f64) -> Result<()> {
    if !(metres.is_finite() && (0.0..=MAX_CUP_BOTTOM_M).contains(&metres)) {
        bail!(
            "the cup's inner bottom must be between 0 and {MAX_CUP_BOTTOM_M} m above the table (got {metres} m)"
        );
    }
    Ok(())
}

impl FillModel {
    /// This model for another cup whose inner bottom lies `metres` above the table. The inner
    /// bottom is not visible from outside, so it is the one calibration a new cup needs: a model
    /// trained on one cup carries that cup's (`bottom_thickness_m`), and every height it gives
    /// on another is off by the difference (docs/fill-level.md, "Independent copies and an
    /// unseen mug").
    pub fn with_cup_bottom(mut self, metres: f64) -> Result<FillModel> {
        check_cup_bottom(metres)?;
        self.bottom_thickness_m = metres;
        Ok(self)
    }
}

impl Default for FillModel {
    fn default() -> Self {
        FillModel {
            format_version: crate::records::FormatVersion,
            bottom_thickness_m: 0.007,
            full_below_rim_m: 0.02,
            height_step_m: 0.00025,
            depth: DepthModel::default(),
            edge: EdgeMixture::default(),
            training: None,
        }
    }
}

/// Every method's answer for one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct FillEstimate {
    /// Views used.
    pub views: usize,
    /// Views with a depth feature / an edge feature.
    pub depth_views: usize,
    /// See `depth_views`.
    pub edge_views: usize,
    /// Cup height h_C: rim above the inner bottom (m).
    pub cup_height_m: f64,
    /// Outer radius of the cup (m).
    pub cup_radius_m: f64,
    /// "Full" height (m above the inner bottom).
    pub full_height_m: f64,
    /// RGB_DEPTH (Eq. 5) height (m).
    pub rgb_depth_m: f64,
    /// RGB (Eq. 7) height (m); `None` without edges.
    pub rgb_m: Option<f64>,
    /// DEPTH (Eq. 20) height (m).
    pub depth_m: f64,
    /// Eq. 22's joint height (m) and refractiveness (`None` = ∞, opaque).
    pub eq22_height_m: f64,
    /// See `eq22_height_m`.
    pub refractiveness: Option<f64>,
    /// Whether Eq. 22 calls the liquid opaque (r = ∞).
    pub opaque: bool,
    /// HARA14 (n = 1.33) height (m).
    pub hara14_m: f64,
    /// RAW height (the point cloud's) (m).
    pub raw_m: f64,
}

/// The median, NaN for no values.
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

impl FillModel {
    /// The depth and edge observations of a run's views (heights above the inner bottom), and h_C.
    pub fn observations(
        &self,
        views: &[ViewFeatures],
    ) -> (Vec<DepthObservation>, Vec<EdgeObservation>, f64) {
        let h_c =
            median(views.iter().map(|v| v.rim_above_table_m).collect()) - self.bottom_thickness_m;
        let depth = views
            .iter()
            .filter_map(|v| {
                v.raw_above_table_m.map(|r| DepthObservation {
                    h_r: r - self.bottom_thickness_m,
                    cos_alpha: v.depth_cos_alpha,
                })
            })
            .collect();
        let edge = views
            .iter()
            .filter_map(|v| {
                v.edge_above_table_m.map(|e| EdgeObservation {
                    h_e: e - self.bottom_thickness_m,
                    cos_alpha: v.rgb_cos_alpha,
                    h_c,
                })
            })
            .collect();
        (depth, edge, h_c)
    }

    /// Estimates the fill level of one run from its views' features.
    pub fn estimate(&self, views: &[ViewFeatures]) -> Result<FillEstimate> {
        if views.is_empty() {
            bail!("no usable view");
        }
        let (depth, edge, h_c) = self.observations(views);
        if h_c.is_nan() || h_c < 0.01 {
            bail!(
                "the detected cup is only {:.1} mm deep above its calibrated bottom",
                h_c * 1e3
            );
        }
        if h_c > MAX_CUP_HEIGHT_M {
            bail!(
                "the detected cup is {:.0} mm deep, more than any cup ({:.0} mm): not a cup",
                h_c * 1e3,
                MAX_CUP_HEIGHT_M * 1e3
            );
        }
        if depth.is_empty() {
            bail!("too few valid depth points inside the cup in every view (no raw height)");
        }
        let steps = (h_c / self.height_step_m).floor() as usize;
        let heights: Vec<f64> = (0..=steps).map(|k| k as f64 * self.height_step_m).collect();
        let ln_depth: Vec<f64> = heights
            .iter()
            .map(|&h| self.depth.ln_likelihood(&depth, h))
            .collect();
        let ln_rgb: Vec<f64> = heights
            .iter()
            .map(|&h| self.edge.ln_likelihood(&edge, h))
            .collect();
        // The grid height with the largest log-likelihood (the first on ties).
        let argmax = |ln: &dyn Fn(usize) -> f64| -> f64 {
            let k = (0..heights.len()).fold(0, |best, k| if ln(k) > ln(best) { k } else { best });
            heights[k]
        };
        let depth_m = argmax(&|k| ln_depth[k]);
        let rgb_m = (!edge.is_empty()).then(|| argmax(&|k| ln_rgb[k]));
        let rgb_depth_m = argmax(&|k| ln_depth[k] + ln_rgb[k]);
        let (eq22_height_m, r, _) =
            self.depth
                .refractiveness(&depth, &heights, &self.depth.r_grid());
        // HARA14: least squares of h_r = g_i h with g_i from n = 1.33 (Gaussian ν_r).
        let (num, den) = depth.iter().fold((0.0, 0.0), |a, o| {
            let g = height_from_raw(1.0, o.cos_alpha, HARA14_INDEX).recip();
            (a.0 + g * o.h_r, a.1 + g * g)
        });
        let raw_m = depth.iter().map(|o| o.h_r).sum::<f64>() / depth.len() as f64;
        Ok(FillEstimate {
            views: views.len(),
            depth_views: depth.len(),
            edge_views: edge.len(),
            cup_height_m: h_c,
            cup_radius_m: median(views.iter().map(|v| v.outer_radius_m).collect()),
            full_height_m: h_c - self.full_below_rim_m,
            rgb_depth_m,
            rgb_m,
            depth_m,
            eq22_height_m,
            refractiveness: (r != OPAQUE).then_some(r),
            opaque: r == OPAQUE,
            hara14_m: (num / den).clamp(0.0, h_c),
            raw_m,
        })
    }

    /// [`FillModel::estimate`] of a run whose views `failed` (folder, why) gave no features:
    /// when none is left, the error says why each failed (the first three, and how many).
    pub fn estimate_run(
        &self,
        views: &[ViewFeatures],
        failed: &[(PathBuf, String)],
    ) -> Result<FillEstimate> {
        if views.is_empty() && !failed.is_empty() {
            let reasons: Vec<String> = failed.iter().take(3).map(|(_, e)| e.clone()).collect();
            bail!(
                "{} of {} views failed: {}{}",
                failed.len(),
                failed.len(),
                reasons.join("; "),
                if failed.len() > 3 { "; …" } else { "" }
            );
        }
        self.estimate(views)
    }

    /// Fits the model on training views with known truth (`eval` supplies it): the cup's bottom
    /// thickness, the depth noise (ν_r from opaque views, ν_α from the clear views' excess
    /// variance, Eq. 13), and the RGB mixture with BIC.
    pub fn train(views: &[TrainingView]) -> Result<FillModel> {
        if views.is_empty() {
            bail!("no training views");
        }
        let mut model = FillModel {
            bottom_thickness_m: median(
                views
                    .iter()
                    .map(|v| v.inner_bottom_z_m - v.features.base_world_z_m)
                    .collect(),
            ),
            ..FillModel::default()
        };
        let t = model.bottom_thickness_m;
        // Depth residuals against the truth: e = h_r − f(cos α; n, h), g = ∂f/∂x.
        let mut opaque = Vec::new();
        let mut clear = Vec::new();
        for v in views {
            let Some(r) = v.features.raw_above_table_m else {
                continue;
            };
            let x = v.features.depth_cos_alpha;
            let n = v.n_ir.unwrap_or(OPAQUE);
            let e = r - t - depth_model::raw_height(x, n, v.fill_height_m);
            if n.is_infinite() {
                opaque.push(e * e);
            } else {
                clear.push((
                    e * e,
                    depth_model::raw_height_dx(x, n, v.fill_height_m).powi(2),
                ));
            }
        }
        let depth_views = opaque.len() + clear.len();
        if depth_views < 3 {
            bail!("fewer than 3 training views with a depth feature");
        }
        // Robust to the odd view whose cup fit went wrong: ν_r from the opaque views' median
        // absolute residual (σ = 1.4826 MAD), and the clear views' fit without their worst 10 %.
        let trim = |v: &mut Vec<(f64, f64)>| {
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            let keep = (v.len() * 9).div_ceil(10).max(1);
            v.truncate(keep);
        };
        trim(&mut clear);
        let var_r = if opaque.len() >= 3 {
            let abs: Vec<f64> = opaque.iter().map(|e2| e2.sqrt()).collect();
            (1.4826 * median(abs)).powi(2)
        } else {
            // Joint least squares of e² = σ_r² + g² σ_α² over the clear views.
            let n = clear.len() as f64;
            let (s1, sg, sgg, se, sge) =
                clear.iter().fold((0.0, 0.0, 0.0, 0.0, 0.0), |a, (e2, g2)| {
                    (a.0 + 1.0, a.1 + g2, a.2 + g2 * g2, a.3 + e2, a.4 + g2 * e2)
                });
            let det = s1 * sgg - sg * sg;
            if det.abs() > 1e-30 {
                (sgg * se - sg * sge) / det
            } else {
                se / n
            }
        };
        let var_r = var_r.max(1e-6 * 0.25);
        let var_a = if clear.is_empty() {
            0.0
        } else {
            let (num, den) = clear.iter().fold((0.0, 0.0), |a, (e2, g2)| {
                (a.0 + g2 * (e2 - var_r), a.1 + g2 * g2)
            });
            if den > 0.0 {
                (num / den).max(0.0)
            } else {
                0.0
            }
        };
        model.depth.noise = depth_model::DepthNoise {
            sigma_r_m: var_r.sqrt(),
            sigma_cos_alpha: var_a.sqrt().max(0.002),
        };
        // The RGB mixture.
        let edge_data: Vec<(EdgeObservation, f64)> = views
            .iter()
            .filter_map(|v| {
                v.features.edge_above_table_m.map(|e| {
                    (
                        EdgeObservation {
                            h_e: e - t,
                            cos_alpha: v.features.rgb_cos_alpha,
                            h_c: v.features.rim_above_table_m - t,
                        },
                        v.fill_height_m,
                    )
                })
            })
            .collect();
        let (edge, bic) = EdgeMixture::fit(&edge_data);
        model.edge = edge;
        model.training = Some(TrainingSummary {
            depth_views,
            edge_views: edge_data.len(),
            bic,
        });
        Ok(model)
    }
}

/// A training view: its features and the truth `eval` joins to them.
#[derive(Clone, Debug)]
pub struct TrainingView {
    /// The features.
    pub features: ViewFeatures,
    /// True fill height above the inner bottom (m).
    pub fill_height_m: f64,
    /// True world z of the inner bottom (m).
    pub inner_bottom_z_m: f64,
    /// The liquid's IR refractive index; `None` for an IR-opaque liquid.
    pub n_ir: Option<f64>,
}

impl FillModel {
    /// Reads a model written by `eval fill` (`model.json`, at most
    /// [`sensor_files::MAX_TABLE_BYTES`]) and checks every parameter ([`FillModel::check`]).
    pub fn load(path: &Path) -> Result<FillModel> {
        use anyhow::Context;
        let text = sensor_files::read_text(path, sensor_files::MAX_TABLE_BYTES)?;
        let m: FillModel = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a fill-level model", path.display()))?;
        m.check()
            .with_context(|| format!("{}: invalid model", path.display()))?;
        Ok(m)
    }

    /// Checks every parameter's range; the error names the field. The ranges hold any cup and
    /// any household liquid with room to spare, and keep the height and index grids bounded.
    pub fn check(&self) -> Result<()> {
        let d = &self.depth;
        let within = |field: &str, v: f64, lo: f64, hi: f64, unit: &str| -> Result<()> {
            if !(lo..=hi).contains(&v) {
                bail!("{field} = {v}{unit} must lie in [{lo}, {hi}]{unit}");
            }
            Ok(())
        };
        within("height_step_m", self.height_step_m, 1e-5, 0.005, " m")?;
        within(
            "bottom_thickness_m",
            self.bottom_thickness_m,
            -0.05,
            0.1,
            " m",
        )?;
        within("full_below_rim_m", self.full_below_rim_m, 0.0, 0.2, " m")?;
        within("depth.noise.sigma_r_m", d.noise.sigma_r_m, 1e-6, 0.1, " m")?;
        within(
            "depth.noise.sigma_cos_alpha",
            d.noise.sigma_cos_alpha,
            0.0,
            1.0,
            "",
        )?;
        within("depth.p_clear", d.p_clear, 0.0, 1.0, "")?;
        if !(d.n_range[0] > 1.0 && d.n_range[1] > d.n_range[0] && d.n_range[1] <= 3.0) {
            bail!(
                "depth.n_range = {:?} must be [n_L, n_H] with 1 < n_L < n_H ≤ 3",
                d.n_range
            );
        }
        if !(3..=1001).contains(&d.n_nodes) {
            bail!("depth.n_nodes = {} must lie in [3, 1001]", d.n_nodes);
        }
        let c = &self.edge.components;
        if c.is_empty() || c.len() > 3 {
            bail!("edge.components: {} components, must be 1 to 3", c.len());
        }
        for (k, e) in c.iter().enumerate() {
            let at = |f: &str| format!("edge.components[{k}].{f}");
            if !(e.weight > 0.0 && e.weight <= 1.0) {
                bail!("{} = {} must lie in (0, 1]", at("weight"), e.weight);
            }
            within(&at("sigma_m"), e.sigma_m, 1e-6, 0.1, " m")?;
            match e.kind {
                // Unused by the true edge; δ_cr (m) for the rim's shadow; n_cb (EM searches
                // [1, 2]) for the cup bottom.
                edge_model::EdgeKind::TrueHeight => within(&at("param"), e.param, -1.0, 1.0, "")?,
                edge_model::EdgeKind::RimShadow => within(&at("param"), e.param, -0.2, 0.2, " m")?,
                edge_model::EdgeKind::CupBottom => within(&at("param"), e.param, 1.0, 3.0, "")?,
            }
        }
        let total: f64 = c.iter().map(|e| e.weight).sum();
        if (total - 1.0).abs() > 1e-3 {
            bail!("edge.components' weights sum to {total}, not 1");
        }
        Ok(())
    }
}

impl FillEstimate {
    /// Height as a percentage of "full".
    pub fn percent(&self, h: f64) -> f64 {
        100.0 * h / self.full_height_m
    }

    /// A human-readable summary.
    pub fn describe(&self) -> String {
        let line = |name: &str, h: Option<f64>| match h {
            Some(h) => format!(
                "  {name:<10} {:6.1} mm  {:5.1} % of full\n",
                h * 1e3,
                self.percent(h)
            ),
            None => format!("  {name:<10}    n/a (no edge found in any view)\n"),
        };
        let r = match self.refractiveness {
            Some(n) => format!("n = {n:.3} (clear)"),
            None => "∞ (opaque)".into(),
        };
        format!(
            "{} views ({} with depth inside the cup, {} with an edge); cup radius {:.1} mm, height h_C {:.1} mm, full at {:.1} mm\n{}{}{}{}{}  refractiveness (Eq. 22): {r}; {}\n",
            self.views,
            self.depth_views,
            self.edge_views,
            self.cup_radius_m * 1e3,
            self.cup_height_m * 1e3,
            self.full_height_m * 1e3,
            line("RGB_DEPTH", Some(self.rgb_depth_m)),
            line("RGB", self.rgb_m),
            line("DEPTH", Some(self.depth_m)),
            line("HARA14", Some(self.hara14_m)),
            line("RAW", Some(self.raw_m)),
            if self.opaque { "opaque" } else { "clear" },
        )
    }
}
