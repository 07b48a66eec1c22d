//! Depth as the sensor computes it: the IR image is matched along rows against a reference image
//! of a plane at `z_ref` (zero-mean normalised cross-correlation over a square window), the
//! best integer shift is refined by a parabola through its neighbours, quantised to the sensor's
//! disparity step and turned into depth. A pixel reads 0 when its window has too little texture,
//! its best correlation is low, a second, distinct shift matches nearly as well (uniqueness), the
//! reference pixel it lands on matches back to another shift (left-right check), or the depth is
//! out of range.

use super::DepthImage;
use crate::sensor::ir::IrImage;
use crate::sensor::rig::Rig;
use rayon::prelude::*;

/// Matcher settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MatchSettings {
    /// Window side, pixels (odd). Kinect: 9.
    pub window_px: usize,
    /// Lowest accepted correlation of the best shift.
    pub min_correlation: f32,
    /// Lowest accepted standard deviation of the image window, 10-bit units.
    pub min_texture: f32,
    /// The best shift must beat every shift more than `uniqueness_exclusion_px` away by this
    /// much correlation.
    pub uniqueness_margin: f32,
    /// Shifts this close to the best belong to the same correlation peak (about the dot radius).
    pub uniqueness_exclusion_px: usize,
    /// Largest disagreement of the left-right check, pixels.
    pub left_right_px: f32,
}

impl Default for MatchSettings {
    fn default() -> Self {
        MatchSettings {
            window_px: 9,
            min_correlation: 0.5,
            min_texture: 2.0,
            uniqueness_margin: 0.02,
            uniqueness_exclusion_px: 1,
            left_right_px: 1.0,
        }
    }
}

/// Sums over windows via an integral image (f64 to keep 640x480 sums of squares exact enough).
struct Integral {
    w: usize,
    sum: Vec<f64>,
    sq: Vec<f64>,
}

impl Integral {
    fn new(v: &[f32], w: usize, h: usize) -> Integral {
        let mut sum = vec![0.0; (w + 1) * (h + 1)];
        let mut sq = vec![0.0; (w + 1) * (h + 1)];
        for y in 0..h {
            let (mut rs, mut rq) = (0.0, 0.0);
            for x in 0..w {
                let a = v[y * w + x] as f64;
                rs += a;
                rq += a * a;
                sum[(y + 1) * (w + 1) + x + 1] = sum[y * (w + 1) + x + 1] + rs;
                sq[(y + 1) * (w + 1) + x + 1] = sq[y * (w + 1) + x + 1] + rq;
            }
        }
        Integral { w, sum, sq }
    }

    /// (mean, standard deviation) over the window [x0, x1) × [y0, y1).
    fn stats(&self, x0: usize, x1: usize, y0: usize, y1: usize) -> (f32, f32) {
        let s = self.w + 1;
        let rect = |t: &[f64]| t[y1 * s + x1] - t[y0 * s + x1] - t[y1 * s + x0] + t[y0 * s + x0];
        let n = ((x1 - x0) * (y1 - y0)) as f64;
        let mean = rect(&self.sum) / n;
        let var = (rect(&self.sq) / n - mean * mean).max(0.0);
        (mean as f32, var.sqrt() as f32)
    }
}

/// The shifts searched for an image `width` pixels wide: (smallest shift, count), or `None` when
/// no shift fits a window. The reference pixel seeing the same projector ray as image pixel u is
/// u + δ, δ = f·b·(1/z_ref − 1/z), over the sensor's depth range (one pixel of slack each side).
pub fn shift_range(rig: &Rig, width: usize, window_px: usize) -> Option<(i64, usize)> {
    let r = window_px / 2;
    let fb = rig.ir.intrinsics.fx * rig.params.baseline_m;
    let shift = |z: f32| fb * (1.0 / rig.params.z_ref_m - 1.0 / z);
    // Shifts beyond the image width can never fit a window: clamp (a tiny min_range would
    // otherwise ask for thousands).
    let limit = width as i64 - 2 * r as i64 - 1;
    let d_min = (shift(rig.params.min_range_m).floor() as i64 - 1).max(-limit);
    let d_max = (shift(rig.params.max_range_m).ceil() as i64 + 1).min(limit);
    if d_max < d_min || limit <= 0 {
        return None;
    }
    Some((d_min, (d_max - d_min + 1) as usize))
}

/// Block-matched depth of `image` against `reference` (both from the rig's IR camera).
pub fn depth(image: &IrImage, reference: &IrImage, rig: &Rig, s: &MatchSettings) -> DepthImage {
    let (w, h) = (image.width as usize, image.height as usize);
    let r = s.window_px / 2;
    let Some((d_min, shifts)) = shift_range(rig, w, s.window_px) else {
        return DepthImage {
            width: image.width,
            height: image.height,
            z: vec![0.0; w * h],
        };
    };
    let ii = Integral::new(&image.values, w, h);
    let ir = Integral::new(&reference.values, w, h);
    let rows: Vec<usize> = (0..h).collect();
    let z = rows
        .par_chunks(ROWS_PER_TASK)
        .flat_map_iter(|chunk| {
            let mut window = ColumnSums::new(image, reference, r, d_min, shifts);
            let mut out = Vec::with_capacity(chunk.len() * w);
            for &v in chunk {
                let mut row = vec![0.0f32; w];
                if v >= r && v + r < h {
                    window.move_to(v);
                    let scores = window.scores(&ii, &ir, v);
                    for (u, z) in row.iter_mut().enumerate() {
                        *z = pick(&scores, u, w, r, d_min, shifts, &ii, v, s)
                            .map(|delta| rig.depth_from_disparity(rig.quantise(-delta)))
                            .filter(|z| {
                                (rig.params.min_range_m..=rig.params.max_range_m).contains(z)
                            })
                            .unwrap_or(0.0);
                    }
                }
                out.extend(row);
            }
            out
        })
        .collect();
    DepthImage {
        width: image.width,
        height: image.height,
        z,
    }
}

/// Rows matched by one task: the vertical window sums slide down within a task.
const ROWS_PER_TASK: usize = 16;

/// Per shift and column, the sum over the window's rows of I(u, y)·R(u + δ, y), kept up to date
/// as the window slides down one row at a time (two products per entry and row instead of one
/// per window row).
struct ColumnSums<'a> {
    image: &'a IrImage,
    reference: &'a IrImage,
    r: usize,
    d_min: i64,
    shifts: usize,
    row: Option<usize>,
    sums: Vec<f64>,
}

impl<'a> ColumnSums<'a> {
    fn new(
        image: &'a IrImage,
        reference: &'a IrImage,
        r: usize,
        d_min: i64,
        shifts: usize,
    ) -> Self {
        ColumnSums {
            image,
            reference,
            r,
            d_min,
            shifts,
            row: None,
            sums: vec![0.0; shifts * image.width as usize],
        }
    }

    /// Adds `sign` × the products of image row `y` at every shift.
    fn add_row(&mut self, y: usize, sign: f64) {
        let w = self.image.width as usize;
        let img = &self.image.values[y * w..(y + 1) * w];
        let reference = &self.reference.values[y * w..(y + 1) * w];
        for k in 0..self.shifts {
            let delta = self.d_min + k as i64;
            let sums = &mut self.sums[k * w..(k + 1) * w];
            let lo = (-delta).max(0) as usize;
            let hi = (w as i64 - delta).clamp(0, w as i64) as usize;
            for u in lo..hi {
                sums[u] += sign * (img[u] * reference[(u as i64 + delta) as usize]) as f64;
            }
        }
    }

    /// Centres the window on row `v`.
    fn move_to(&mut self, v: usize) {
        let r = self.r;
        match self.row {
            Some(prev) if prev + 1 == v => {
                self.add_row(prev - r, -1.0);
                self.add_row(v + r, 1.0);
            }
            _ => {
                self.sums.iter_mut().for_each(|x| *x = 0.0);
                for y in v - r..=v + r {
                    self.add_row(y, 1.0);
                }
            }
        }
        self.row = Some(v);
    }

    /// ZNCC of every pixel of row `v` at every shift: `scores[u · shifts + k]` for shift
    /// `d_min + k` (−2 where the shifted window leaves the image or a window is flat).
    fn scores(&self, ii: &Integral, ir: &Integral, v: usize) -> Vec<f32> {
        let (w, r, shifts) = (self.image.width as usize, self.r, self.shifts);
        let n = ((2 * r + 1) * (2 * r + 1)) as f32;
        // Window statistics of both images along this row, computed once.
        let stats = |t: &Integral| -> Vec<(f32, f32)> {
            (0..w)
                .map(|u| {
                    if u < r || u + r >= w {
                        (0.0, 0.0)
                    } else {
                        t.stats(u - r, u + r + 1, v - r, v + r + 1)
                    }
                })
                .collect()
        };
        let (si, sr) = (stats(ii), stats(ir));
        // ZNCC = (Σ I·R − n·μ_I·μ_R) / (n·σ_I·σ_R): the per-pixel factors once per row, so the
        // inner loop multiplies instead of dividing (0 marks a flat window).
        let scale = |v: &[(f32, f32)]| -> Vec<(f64, f64)> {
            v.iter()
                .map(|&(m, d)| {
                    if d > 0.0 {
                        (m as f64, 1.0 / (n as f64 * d as f64))
                    } else {
                        (0.0, 0.0)
                    }
                })
                .collect()
        };
        let (si, sr) = (scale(&si), scale(&sr));
        let n = n as f64;
        let mut scores = vec![-2.0f32; w * shifts];
        for k in 0..shifts {
            let delta = self.d_min + k as i64;
            let column = &self.sums[k * w..(k + 1) * w];
            let mut acc: f64 = column[..(2 * r + 1).min(w)].iter().sum();
            for u in r..w.saturating_sub(r) {
                if u > r {
                    acc += column[u + r] - column[u - r - 1];
                }
                let ur = u as i64 + delta;
                if ur < r as i64 || ur + r as i64 >= w as i64 {
                    continue;
                }
                let (mi, inv_i) = si[u];
                let (mr, inv_r) = sr[ur as usize];
                if inv_i == 0.0 || inv_r == 0.0 {
                    continue;
                }
                scores[u * shifts + k] = ((acc - n * mi * mr) * (inv_i * n * inv_r)) as f32;
            }
        }
        scores
    }
}

/// The refined shift of pixel `u`, if it passes the validity checks.
#[allow(clippy::too_many_arguments)]
fn pick(
    scores: &[f32],
    u: usize,
    w: usize,
    r: usize,
    d_min: i64,
    shifts: usize,
    ii: &Integral,
    v: usize,
    s: &MatchSettings,
) -> Option<f32> {
    if u < r || u + r >= w {
        return None;
    }
    let (_, texture) = ii.stats(u - r, u + r + 1, v - r, v + r + 1);
    if texture < s.min_texture {
        return None;
    }
    let row = &scores[u * shifts..(u + 1) * shifts];
    let (best_k, &best) = row.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    if best < s.min_correlation {
        return None;
    }
    let second = row
        .iter()
        .enumerate()
        .filter(|(k, _)| k.abs_diff(best_k) > s.uniqueness_exclusion_px)
        .map(|(_, v)| *v)
        .fold(-2.0f32, f32::max);
    if second > best - s.uniqueness_margin {
        return None;
    }
    // Left-right: the reference pixel u + δ must match back to (nearly) the same shift.
    let delta = d_min + best_k as i64;
    let ur = u as i64 + delta;
    let back = (0..shifts)
        .filter_map(|k| {
            let ui = ur - (d_min + k as i64);
            (ui >= 0 && (ui as usize) < w).then(|| (k, scores[ui as usize * shifts + k]))
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    if (back.0 as f32 - best_k as f32).abs() > s.left_right_px {
        return None;
    }
    // Parabola through the neighbours.
    let sub = if best_k > 0 && best_k + 1 < shifts {
        let (a, b, c) = (row[best_k - 1], best, row[best_k + 1]);
        let denom = a - 2.0 * b + c;
        if a > -2.0 && c > -2.0 && denom < 0.0 {
            (0.5 * (a - c) / denom).clamp(-0.5, 0.5)
        } else {
            0.0
        }
    } else {
        0.0
    };
    Some(delta as f32 + sub)
}
