//! Depth as the sensor computes it: the IR image is matched along rows against a reference image
//! of a plane at `z_ref` (zero-mean normalised cross-correlation over a square window), the
//! best integer shift is refined by a parabola through its neighbours, quantised to the sensor's
//! disparity step and turned into depth. A pixel reads 0 when its window has too little texture,
//! its best correlation is low, a second, distinct shift matches nearly as well (uniqueness), the
//! reference pixel it lands on matches back to another shift (left-right check), or the depth is
//! out of range.

use super::{DepthImage, IrImage, Triangulation};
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
pub fn shift_range(t: &Triangulation, width: usize, window_px: usize) -> Option<(i64, usize)> {
    let r = window_px / 2;
    let fb = t.focal_px * t.baseline_m;
    let shift = |z: f32| fb * (1.0 / t.z_ref_m - 1.0 / z);
    // Shifts beyond the image width can never fit a window: clamp (a tiny min_range would
    // otherwise ask for thousands).
    let limit = width as i64 - 2 * r as i64 - 1;
    let d_min = (shift(t.min_range_m).floor() as i64 - 1).max(-limit);
    let d_max = (shift(t.max_range_m).ceil() as i64 + 1).min(limit);
    if d_max < d_min || limit <= 0 {
        return None;
    }
    Some((d_min, (d_max - d_min + 1) as usize))
}

/// Block-matched depth of `image` against `reference` (both from the same IR camera), turned into
/// depth by `triangulation`.
pub fn depth(
    image: &IrImage,
    reference: &IrImage,
    triangulation: &Triangulation,
    s: &MatchSettings,
) -> DepthImage {
    let (w, h) = (image.width as usize, image.height as usize);
    let Some((d_min, shifts)) = shift_range(triangulation, w, s.window_px) else {
        return DepthImage {
            width: image.width,
            height: image.height,
            z: vec![0.0; w * h],
        };
    };
    let ii = Integral::new(&image.values, w, h);
    let ir = Integral::new(&reference.values, w, h);
    let rows: Vec<usize> = (0..h).collect();
    let task = Task {
        image,
        reference,
        triangulation,
        s,
        ii: &ii,
        ir: &ir,
        d_min,
        shifts,
    };
    let z = rows
        .par_chunks(ROWS_PER_TASK)
        .flat_map_iter(|chunk| task.run(chunk))
        .collect();
    DepthImage {
        width: image.width,
        height: image.height,
        z,
    }
}

/// What every task of one image reads.
struct Task<'a> {
    image: &'a IrImage,
    reference: &'a IrImage,
    triangulation: &'a Triangulation,
    s: &'a MatchSettings,
    ii: &'a Integral,
    ir: &'a Integral,
    d_min: i64,
    shifts: usize,
}

impl Task<'_> {
    /// The depth of `rows` (consecutive), row-major.
    fn run(&self, rows: &[usize]) -> Vec<f32> {
        let (w, h) = (self.image.width as usize, self.image.height as usize);
        let (s, t, shifts, d_min) = (self.s, self.triangulation, self.shifts, self.d_min);
        let r = s.window_px / 2;
        let mut window = ColumnSums::new(self.image, self.reference, r, d_min, shifts);
        let mut out = Vec::with_capacity(rows.len() * w);
        let mut scores = Vec::new();
        for &v in rows {
            let mut row = vec![0.0f32; w];
            if v >= r && v + r < h {
                window.move_to(v);
                window.scores(self.ii, self.ir, v, &mut scores);
                let back = back_matches(&scores, w, d_min, shifts);
                for (u, z) in row.iter_mut().enumerate() {
                    *z = pick(&scores, &back, u, w, r, d_min, shifts, self.ii, v, s)
                        .map(|delta| t.depth_from_disparity(t.quantise(-delta)))
                        .filter(|&z| t.in_range(z))
                        .unwrap_or(0.0);
                }
            }
            out.extend(row);
        }
        out
    }
}

/// Rows matched by one task: the vertical window sums slide down within a task (and start
/// afresh, exact, at each task's first row).
const ROWS_PER_TASK: usize = 16;

/// Columns after which the horizontal window sums are summed afresh instead of slid (bounds the
/// f32 rounding that sliding accumulates).
const RESUM_EVERY: usize = 16;

/// Per column u and shift k, the sum over the window's rows of I(u, y)·R(u + δ_k, y), kept up to
/// date as the window slides down one row at a time (two products per entry and row instead of
/// one per window row). Stored u-major (`sums[u · shifts + k]`): for a fixed column the
/// reference pixels of consecutive shifts are consecutive, so every inner loop runs over
/// contiguous memory and vectorises. f32: products of 10-bit values and their sums over a window
/// column stay far inside f32's exact range, and a task slides over at most 16 rows.
struct ColumnSums<'a> {
    image: &'a IrImage,
    reference: &'a IrImage,
    r: usize,
    d_min: i64,
    shifts: usize,
    row: Option<usize>,
    sums: Vec<f32>,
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

    /// The shifts k whose reference column u + δ_k lies inside [lo, hi): k in [k0, k1).
    fn shifts_within(&self, u: usize, lo: i64, hi: i64) -> (usize, usize) {
        let base = u as i64 + self.d_min;
        let k0 = (lo - base).clamp(0, self.shifts as i64) as usize;
        let k1 = (hi - base).clamp(k0 as i64, self.shifts as i64) as usize;
        (k0, k1)
    }

    #[inline(always)]
    /// Adds the products of image row `add` and subtracts those of row `sub` (if any), at every
    /// column and shift.
    fn update(&mut self, add: usize, sub: Option<usize>) {
        let w = self.image.width as usize;
        let row = |img: &'a IrImage, y: usize| &img.values[y * w..(y + 1) * w];
        let (img_add, ref_add) = (row(self.image, add), row(self.reference, add));
        let sub = sub.map(|y| (row(self.image, y), row(self.reference, y)));
        for u in 0..w {
            let (k0, k1) = self.shifts_within(u, 0, w as i64);
            if k0 == k1 {
                continue;
            }
            let j0 = (u as i64 + self.d_min + k0 as i64) as usize;
            let sums = &mut self.sums[u * self.shifts + k0..u * self.shifts + k1];
            let a = img_add[u];
            let ra = &ref_add[j0..j0 + (k1 - k0)];
            match sub {
                Some((img_sub, ref_sub)) => {
                    let b = img_sub[u];
                    let rb = &ref_sub[j0..j0 + (k1 - k0)];
                    for ((s, x), y) in sums.iter_mut().zip(ra).zip(rb) {
                        *s += a * x - b * y;
                    }
                }
                None => {
                    for (s, x) in sums.iter_mut().zip(ra) {
                        *s += a * x;
                    }
                }
            }
        }
    }

    /// Centres the window on row `v`.
    fn move_to(&mut self, v: usize) {
        let r = self.r;
        match self.row {
            Some(prev) if prev + 1 == v => self.update(v + r, Some(prev - r)),
            _ => {
                self.sums.iter_mut().for_each(|x| *x = 0.0);
                for y in v - r..=v + r {
                    self.update(y, None);
                }
            }
        }
        self.row = Some(v);
    }

    /// ZNCC of every pixel of row `v` at every shift: `scores[u · shifts + k]` for shift
    /// `d_min + k` (−2 where the shifted window leaves the image or a window is flat).
    #[inline(always)]
    fn scores(&self, ii: &Integral, ir: &Integral, v: usize, scores: &mut Vec<f32>) {
        let (w, r, shifts) = (self.image.width as usize, self.r, self.shifts);
        let n = ((2 * r + 1) * (2 * r + 1)) as f32;
        // Window statistics of both images along this row, computed once: the mean and
        // 1/(n·σ) (0 marks a flat window or one that leaves the image), so the inner loop
        // multiplies instead of dividing. ZNCC = (Σ I·R − n·μ_I·μ_R) / (n·σ_I·σ_R).
        let stats = |t: &Integral| -> (Vec<f32>, Vec<f32>) {
            (0..w)
                .map(|u| {
                    if u < r || u + r >= w {
                        return (0.0, 0.0);
                    }
                    let (m, d) = t.stats(u - r, u + r + 1, v - r, v + r + 1);
                    if d > 0.0 {
                        (m, (1.0 / (n as f64 * d as f64)) as f32)
                    } else {
                        (0.0, 0.0)
                    }
                })
                .unzip()
        };
        let ((mean_i, inv_i), (mean_r, inv_r)) = (stats(ii), stats(ir));
        // Every entry is written below (−2 or a score): the buffer is reused from row to row.
        scores.resize(w * shifts, -2.0);
        let mut window = vec![0.0f32; shifts];
        let column = |u: usize| &self.sums[u * shifts..(u + 1) * shifts];
        // Columns whose window leaves the image.
        for u in (0..r.min(w)).chain(w.saturating_sub(r).max(r)..w) {
            scores[u * shifts..(u + 1) * shifts].fill(-2.0);
        }
        for u in r..w.saturating_sub(r) {
            // Horizontal window sums of every shift: slid from the previous column, summed
            // afresh every RESUM_EVERY columns.
            if u == r || (u - r) % RESUM_EVERY == 0 {
                window.iter_mut().for_each(|x| *x = 0.0);
                for j in u - r..=u + r {
                    for (acc, c) in window.iter_mut().zip(column(j)) {
                        *acc += c;
                    }
                }
            } else {
                for ((acc, add), sub) in window.iter_mut().zip(column(u + r)).zip(column(u - r - 1))
                {
                    *acc += add - sub;
                }
            }
            let pixel = &mut scores[u * shifts..(u + 1) * shifts];
            let (k0, k1) = self.shifts_within(u, r as i64, (w - r) as i64);
            if inv_i[u] == 0.0 || k0 == k1 {
                pixel.fill(-2.0);
                continue;
            }
            pixel[..k0].fill(-2.0);
            pixel[k1..].fill(-2.0);
            let j0 = (u as i64 + self.d_min + k0 as i64) as usize;
            let len = k1 - k0;
            let (mi, scale) = (n * mean_i[u], n * inv_i[u]);
            let out = &mut pixel[k0..k1];
            let sums = &window[k0..k1];
            let (mr, ivr) = (&mean_r[j0..j0 + len], &inv_r[j0..j0 + len]);
            for (((o, acc), m), iv) in out.iter_mut().zip(sums).zip(mr).zip(ivr) {
                let zncc = (acc - mi * m) * (scale * iv);
                *o = if *iv == 0.0 { -2.0 } else { zncc };
            }
        }
    }
}

/// Per reference pixel of a row, the shift whose image pixel matches it best (the left-right
/// check's other direction), or `u32::MAX` where no shift reaches it: the last best in order of
/// increasing shift, as a scan over shifts would find it. One pass over the scores in memory
/// order: image pixel u at shift k lands on reference pixel u + δ_k, and for a fixed u those are
/// consecutive, so a reference pixel meets its shifts from the largest down and keeps the first
/// best (strictly greater replaces).
#[inline(always)]
fn back_matches(scores: &[f32], w: usize, d_min: i64, shifts: usize) -> Vec<u32> {
    let mut best = vec![f32::NEG_INFINITY; w];
    let mut shift = vec![u32::MAX; w];
    for u in 0..w {
        let base = u as i64 + d_min;
        let k0 = (-base).clamp(0, shifts as i64) as usize;
        let k1 = (w as i64 - base).clamp(k0 as i64, shifts as i64) as usize;
        if k0 == k1 {
            continue;
        }
        let j0 = (base + k0 as i64) as usize;
        let row = &scores[u * shifts + k0..u * shifts + k1];
        let len = k1 - k0;
        let (best, shift) = (&mut best[j0..j0 + len], &mut shift[j0..j0 + len]);
        // Branch-free bit selects over equal-width lanes, so that the loop vectorises.
        for i in 0..len {
            let take = ((row[i] > best[i]) as u32).wrapping_neg();
            best[i] = select(take, row[i], best[i]);
            shift[i] = (take & (k0 + i) as u32) | (!take & shift[i]);
        }
    }
    shift
}

/// `a` where `mask` is all ones, `b` where it is zero (a branch-free select that SSE2 vectorises).
#[inline(always)]
fn select(mask: u32, a: f32, b: f32) -> f32 {
    f32::from_bits((mask & a.to_bits()) | (!mask & b.to_bits()))
}

/// Lanes of the vectorised reductions over a pixel's shifts.
const LANES: usize = 8;

/// (index, value) of the largest entry of `row`, the last one among equals (as
/// `Iterator::max_by` picks), or `None` for an empty row.
fn last_argmax(row: &[f32]) -> Option<(usize, f32)> {
    let mut value = [f32::NEG_INFINITY; LANES];
    let mut index = [u32::MAX; LANES];
    let chunks = row.chunks_exact(LANES);
    let tail = chunks.remainder();
    for (c, chunk) in chunks.enumerate() {
        for l in 0..LANES {
            let take = ((chunk[l] >= value[l]) as u32).wrapping_neg();
            value[l] = select(take, chunk[l], value[l]);
            index[l] = (take & (c * LANES + l) as u32) | (!take & index[l]);
        }
    }
    let mut best: Option<(usize, f32)> = None;
    let lanes = (0..LANES)
        .filter(|&l| index[l] != u32::MAX)
        .map(|l| (index[l] as usize, value[l]));
    let rest = tail
        .iter()
        .enumerate()
        .map(|(i, &x)| (row.len() - tail.len() + i, x));
    for (i, x) in lanes.chain(rest) {
        best = match best {
            Some((bi, bx)) if bx > x || (bx == x && bi > i) => Some((bi, bx)),
            _ => Some((i, x)),
        };
    }
    best
}

/// The largest entry of `row` (−2, the "no score" mark, for an empty one).
fn max_of(row: &[f32]) -> f32 {
    let mut m = [-2.0f32; LANES];
    let chunks = row.chunks_exact(LANES);
    let tail = chunks.remainder();
    for chunk in chunks {
        for l in 0..LANES {
            m[l] = if chunk[l] > m[l] { chunk[l] } else { m[l] };
        }
    }
    tail.iter()
        .chain(&m)
        .fold(-2.0f32, |a, &b| if b > a { b } else { a })
}

/// The refined shift of pixel `u`, if it passes the validity checks.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn pick(
    scores: &[f32],
    back: &[u32],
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
    let (best_k, best) = last_argmax(row)?;
    if best < s.min_correlation {
        return None;
    }
    // The best shift outside its own peak.
    let excl = s.uniqueness_exclusion_px;
    let below = max_of(&row[..best_k.saturating_sub(excl)]);
    let above = max_of(&row[(best_k + excl + 1).min(shifts)..]);
    if below.max(above) > best - s.uniqueness_margin {
        return None;
    }
    // Left-right: the reference pixel u + δ must match back to (nearly) the same shift.
    let delta = d_min + best_k as i64;
    let ur = u as i64 + delta;
    let back = back[ur as usize];
    if back == u32::MAX || (back as f32 - best_k as f32).abs() > s.left_right_px {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SampleRng;

    /// Scores with many ties (a coarse grid of values) and −2 marks, as a matcher row holds.
    fn tied_scores(w: usize, shifts: usize, seed: u32) -> Vec<f32> {
        (0..w * shifts)
            .map(|i| {
                let x = SampleRng::new(seed, 0, i as u32, 0).next_f32();
                if x < 0.2 {
                    -2.0
                } else {
                    (x * 8.0).floor() / 8.0
                }
            })
            .collect()
    }

    #[test]
    fn the_peak_search_picks_what_max_by_picks() {
        for len in [0usize, 1, 5, 8, 13, 78, 131] {
            for seed in 0..20 {
                let row = tied_scores(len, 1, seed);
                let naive = row
                    .iter()
                    .copied()
                    .enumerate()
                    .max_by(|a, b| a.1.total_cmp(&b.1));
                assert_eq!(last_argmax(&row), naive, "len {len} seed {seed}");
                let max = row.iter().copied().fold(-2.0f32, f32::max);
                assert_eq!(max_of(&row), max);
            }
        }
    }

    #[test]
    fn back_matches_equal_a_scan_over_the_shifts_of_each_reference_pixel() {
        let (w, shifts) = (40usize, 11usize);
        for d_min in [-15i64, -5, 0, 3] {
            for seed in 0..5 {
                let scores = tied_scores(w, shifts, seed);
                let fast = back_matches(&scores, w, d_min, shifts);
                for ur in 0..w as i64 {
                    // The original left-right check: every shift whose image pixel is inside.
                    let naive = (0..shifts)
                        .filter_map(|k| {
                            let ui = ur - (d_min + k as i64);
                            (ui >= 0 && (ui as usize) < w)
                                .then(|| (k, scores[ui as usize * shifts + k]))
                        })
                        .max_by(|a, b| a.1.total_cmp(&b.1))
                        .map_or(u32::MAX, |(k, _)| k as u32);
                    assert_eq!(
                        fast[ur as usize], naive,
                        "d_min {d_min} seed {seed} ur {ur}"
                    );
                }
            }
        }
    }
}
