//! The RGB feature of paper 1, III-A: Scharr edges inside the cup's projected rim, and the height
//! h_e of the theoretical liquid-level circle that lies on the detected edge.
//!
//! Choice where the paper is brief: "which generated edge is closest to the detected edge" is
//! taken as the circle (1 mm height steps, only its part seen over the rim) that collects the
//! largest mean Scharr response across its own image direction. A circle on the liquid–cup edge
//! runs along that edge and collects its full gradient; a circle off it crosses no edge or only
//! cuts edges at an angle.

use super::cup::CupFrame;
use super::recording::View;
use glam::{Vec2, Vec3};

/// Height step of the theoretical circles (m).
pub const CIRCLE_STEP_M: f32 = 0.001;
/// Points per circle (the part hidden by the rim is dropped).
pub const CIRCLE_POINTS: usize = 180;
/// Inner rim margin (m): the rim's own edge is not a liquid edge.
pub const RIM_MARGIN_M: f32 = 0.003;

/// Scharr gradients (OpenCV's 3x3 kernel, divided by 32 so that a unit step reads 0.5) of a
/// row-major image; the border rows and columns are 0.
pub fn scharr(img: &[f32], width: usize, height: usize) -> (Vec<f32>, Vec<f32>) {
    let mut gx = vec![0.0; width * height];
    let mut gy = vec![0.0; width * height];
    for y in 1..height.saturating_sub(1) {
        for x in 1..width.saturating_sub(1) {
            let p = |dx: isize, dy: isize| {
                img[(y as isize + dy) as usize * width + (x as isize + dx) as usize]
            };
            gx[y * width + x] = (3.0 * (p(1, -1) - p(-1, -1))
                + 10.0 * (p(1, 0) - p(-1, 0))
                + 3.0 * (p(1, 1) - p(-1, 1)))
                / 32.0;
            gy[y * width + x] = (3.0 * (p(-1, 1) - p(-1, -1))
                + 10.0 * (p(0, 1) - p(0, -1))
                + 3.0 * (p(1, 1) - p(1, -1)))
                / 32.0;
        }
    }
    (gx, gy)
}

fn bilinear(img: &[f32], width: usize, height: usize, x: f32, y: f32) -> f32 {
    if !(x >= 0.0 && y >= 0.0 && x < (width - 1) as f32 && y < (height - 1) as f32) {
        return 0.0;
    }
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let at = |xx: usize, yy: usize| img[yy * width + xx];
    (at(x0, y0) * (1.0 - fx) + at(x0 + 1, y0) * fx) * (1.0 - fy)
        + (at(x0, y0 + 1) * (1.0 - fx) + at(x0 + 1, y0 + 1) * fx) * fy
}

/// The visible part of the liquid-level circle at height `h` (above the table), projected into
/// the RGB image: (pixel, unit image normal of the circle there).
pub fn circle_in_image(view: &View, cup: &CupFrame, h: f32) -> Vec<(Vec2, Vec2)> {
    let eye = view.rgb_eye();
    let r = cup.inner_radius_at(h);
    let project = |p: Vec3| {
        view.rgb_camera
            .project(view.rgb_from_depth.transform_point3(p))
            .map(|(u, v)| Vec2::new(u, v))
    };
    let dtheta = std::f32::consts::TAU / CIRCLE_POINTS as f32;
    let mut out = Vec::new();
    for k in 0..CIRCLE_POINTS {
        let theta = k as f32 * dtheta;
        let p = cup.point(h, r, theta);
        if !cup.seen_over_rim(eye, p, RIM_MARGIN_M) {
            continue;
        }
        let (Some(a), Some(b), Some(c)) = (
            project(p),
            project(cup.point(h, r, theta - 0.5 * dtheta)),
            project(cup.point(h, r, theta + 0.5 * dtheta)),
        ) else {
            continue;
        };
        let t = (c - b).normalize_or_zero();
        if t != Vec2::ZERO {
            out.push((a, t.perp()));
        }
    }
    out
}

/// h_e of one view: the height above the table (m) of the circle on the strongest edge, with its
/// score (mean Scharr response); `None` when no circle has 12 visible points.
pub fn edge_height(view: &View, cup: &CupFrame) -> Option<(f32, f32)> {
    let cam = &view.rgb_camera;
    let (w, h) = (cam.width as usize, cam.height as usize);
    // Scharr only over the cup's bounding box in the image (plus a border).
    let rim = circle_rim_box(view, cup)?;
    let (x0, y0) = (rim.0.saturating_sub(2), rim.1.saturating_sub(2));
    let (x1, y1) = ((rim.2 + 3).min(w), (rim.3 + 3).min(h));
    if x1 <= x0 + 3 || y1 <= y0 + 3 {
        return None;
    }
    let (bw, bh) = (x1 - x0, y1 - y0);
    let mut crop = vec![0.0; bw * bh];
    for y in 0..bh {
        crop[y * bw..(y + 1) * bw]
            .copy_from_slice(&view.gray[(y0 + y) * w + x0..(y0 + y) * w + x1]);
    }
    let (gx, gy) = scharr(&crop, bw, bh);
    let steps = ((cup.rim_height_m - RIM_MARGIN_M) / CIRCLE_STEP_M).floor() as usize;
    let mut best: Option<(f32, f32)> = None;
    for s in 0..=steps {
        let hh = s as f32 * CIRCLE_STEP_M;
        let pts = circle_in_image(view, cup, hh);
        if pts.len() < 12 {
            continue;
        }
        let mut sum = 0.0;
        for (p, n) in &pts {
            let (x, y) = (p.x - x0 as f32, p.y - y0 as f32);
            let g = Vec2::new(bilinear(&gx, bw, bh, x, y), bilinear(&gy, bw, bh, x, y));
            sum += g.dot(*n).abs();
        }
        let score = sum / pts.len() as f32;
        if best.is_none_or(|(_, b)| score > b) {
            best = Some((hh, score));
        }
    }
    best
}

/// Pixel bounding box (x0, y0, x1, y1) of the projected outer rim.
fn circle_rim_box(view: &View, cup: &CupFrame) -> Option<(usize, usize, usize, usize)> {
    let cam = &view.rgb_camera;
    let (mut lo, mut hi) = (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN));
    for hh in [0.0, cup.rim_height_m] {
        for k in 0..64 {
            let p = cup.point(
                hh,
                cup.outer_radius_m,
                k as f32 / 64.0 * std::f32::consts::TAU,
            );
            let (u, v) = cam.project(view.rgb_from_depth.transform_point3(p))?;
            lo = lo.min(Vec2::new(u, v));
            hi = hi.max(Vec2::new(u, v));
        }
    }
    let clamp = |x: f32, m: u32| x.clamp(0.0, (m - 1) as f32) as usize;
    Some((
        clamp(lo.x.floor(), cam.width),
        clamp(lo.y.floor(), cam.height),
        clamp(hi.x.ceil(), cam.width),
        clamp(hi.y.ceil(), cam.height),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A vertical unit step between columns 4 and 5 reads 0.5 in both columns next to it and 0
    /// elsewhere; no vertical gradient. A horizontal step is the transpose.
    #[test]
    fn scharr_on_step_edges() {
        let (w, h) = (10, 8);
        let img: Vec<f32> = (0..w * h)
            .map(|k| if k % w >= 5 { 1.0 } else { 0.0 })
            .collect();
        let (gx, gy) = scharr(&img, w, h);
        for y in 1..h - 1 {
            for x in 1..w - 1 {
                let want = if x == 4 || x == 5 { 0.5 } else { 0.0 };
                assert!(
                    (gx[y * w + x] - want).abs() < 1e-6,
                    "gx({x},{y}) = {}",
                    gx[y * w + x]
                );
                assert_eq!(gy[y * w + x], 0.0);
            }
        }
        let img: Vec<f32> = (0..w * h)
            .map(|k| if k / w >= 4 { 2.0 } else { 0.0 })
            .collect();
        let (gx, gy) = scharr(&img, w, h);
        assert!((gy[3 * w + 5] - 1.0).abs() < 1e-6 && (gy[4 * w + 5] - 1.0).abs() < 1e-6);
        assert!(gx.iter().all(|g| *g == 0.0));
    }
}
