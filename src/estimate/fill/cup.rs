//! Cup detection from the depth alone: an oriented point cloud from the depth image, the table
//! plane, the outer cylinder (RANSAC), the rim height, the inner wall's radius profile, and the
//! raw liquid height h_r with its viewing angle α (paper 1, III-A and III-B, Fig. 3).

use super::ransac::{
    self, fit_circle, fit_cylinder, fit_plane, Cylinder, OrientedCloud, RansacParams,
};
use super::recording::{Pinhole, View};
use anyhow::{bail, Result};
use glam::Vec3;

/// Pixels between cloud points.
pub const CLOUD_STRIDE: usize = 1;
/// Half-size of the window whose principal plane gives a point's normal (px): the Kinect's 1/8-px
/// disparity steps make ±1 px differences too coarse at 0.5–1 m.
pub const NORMAL_WINDOW: i32 = 3;
/// Fewest depth points inside the cup that give a raw height.
pub const MIN_INTERIOR_POINTS: usize = 20;
/// How far inside the inner wall h_r is read (m), clear of the points the matching window smears
/// off the wall. (8 mm, clear of a mug's bottom fillet too, loses more steep views than it gains.)
pub const INTERIOR_MARGIN_M: f32 = 0.004;
/// Wall thickness assumed when only the inner wall is seen (m; a usual ceramic mug).
pub const WALL_THICKNESS_M: f32 = 0.0045;

/// The detected cup in the depth camera's frame: heights are along `up` from the table plane.
#[derive(Clone, Copy, Debug)]
pub struct CupFrame {
    /// Where the axis meets the table plane (m, depth-camera frame).
    pub origin: Vec3,
    /// Unit axis, pointing out of the cup's opening.
    pub up: Vec3,
    /// Outer wall radius (m).
    pub outer_radius_m: f32,
    /// Rim height above the table (m).
    pub rim_height_m: f32,
    /// Inner wall radius r(h) = a + b·h (m; h above the table), fitted to the visible inner wall.
    pub inner_radius: [f32; 2],
    /// Outer-cylinder inliers (a confidence figure).
    pub inliers: usize,
}

impl CupFrame {
    /// Height of `p` above the table along the axis (m).
    pub fn height(&self, p: Vec3) -> f32 {
        (p - self.origin).dot(self.up)
    }

    /// Distance of `p` from the axis (m).
    pub fn radius(&self, p: Vec3) -> f32 {
        let q = p - self.origin;
        (q - self.up * q.dot(self.up)).length()
    }

    /// Inner wall radius at height `h` above the table (m).
    pub fn inner_radius_at(&self, h: f32) -> f32 {
        self.inner_radius[0] + self.inner_radius[1] * h
    }

    /// The point at height `h`, radius `r` and azimuth `theta` (rad) around the axis.
    pub fn point(&self, h: f32, r: f32, theta: f32) -> Vec3 {
        let u = self.up.any_orthonormal_vector();
        let w = self.up.cross(u);
        self.origin + self.up * h + (u * theta.cos() + w * theta.sin()) * r
    }

    /// Whether the segment from `eye` to `p` (a point inside the cup) passes the rim plane inside
    /// the inner rim (shrunk by `margin_m`), i.e. the rim does not hide `p` from `eye`.
    pub fn seen_over_rim(&self, eye: Vec3, p: Vec3, margin_m: f32) -> bool {
        let (he, hp) = (self.height(eye), self.height(p));
        if he <= self.rim_height_m || hp > self.rim_height_m {
            return false;
        }
        let t = (self.rim_height_m - he) / (hp - he);
        let q = eye + (p - eye) * t;
        self.radius(q) < self.inner_radius_at(self.rim_height_m) - margin_m
    }
}

/// The depth image as an oriented cloud (every `stride`-th pixel with a full normal window).
pub fn oriented_cloud(depth: &[f32], cam: &Pinhole, stride: usize) -> OrientedCloud {
    let (w, h) = (cam.width as i32, cam.height as i32);
    let at = |u: i32, v: i32| depth[(v * w + u) as usize];
    let mut cloud = OrientedCloud::default();
    let k = NORMAL_WINDOW;
    for v in (k..h - k).step_by(stride) {
        for u in (k..w - k).step_by(stride) {
            let z = at(u, v);
            if z <= 0.0 {
                continue;
            }
            let p = cam.unproject(u as f32, v as f32) * z;
            // Principal plane of the window's points within 1 cm of this one in depth.
            let mut pts = [Vec3::ZERO; 49];
            let mut m = 0;
            for dv in (-k..=k).step_by(1) {
                for du in (-k..=k).step_by(1) {
                    let zz = at(u + du, v + dv);
                    if zz > 0.0 && (zz - z).abs() < 0.01 && m < pts.len() {
                        pts[m] = cam.unproject((u + du) as f32, (v + dv) as f32) * zz;
                        m += 1;
                    }
                }
            }
            if m < 12 {
                continue;
            }
            let Some(n) = principal_normal(&pts[..m]) else {
                continue;
            };
            let n = if n.dot(p) > 0.0 { -n } else { n };
            cloud.points.push(p);
            cloud.normals.push(n);
        }
    }
    cloud
}

fn principal_normal(pts: &[Vec3]) -> Option<Vec3> {
    let mean = pts.iter().copied().sum::<Vec3>() / pts.len() as f32;
    let mut c = nalgebra::Matrix3::<f32>::zeros();
    for p in pts {
        let q = *p - mean;
        let v = nalgebra::Vector3::new(q.x, q.y, q.z);
        c += v * v.transpose();
    }
    let eig = c.symmetric_eigen();
    let k = (0..3).min_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]))?;
    let e = eig.eigenvectors.column(k);
    let n = Vec3::new(e[0], e[1], e[2]);
    n.is_finite()
        .then(|| n.normalize_or_zero())
        .filter(|n| *n != Vec3::ZERO)
}

/// Finds the cup in a view's depth.
pub fn detect_cup(view: &View, params: &RansacParams) -> Result<(CupFrame, OrientedCloud)> {
    let cloud = oriented_cloud(&view.depth, &view.depth_camera, CLOUD_STRIDE);
    if cloud.len() < 200 {
        bail!(
            "{}: too few valid depth points ({}) for a point cloud",
            view.dir.display(),
            cloud.len()
        );
    }
    let Some((table, table_inliers)) = fit_plane(
        &cloud,
        &RansacParams {
            distance_m: 0.004,
            normal_deg: 20.0,
            ..*params
        },
    ) else {
        bail!("{}: no table plane found in the depth", view.dir.display());
    };
    if table_inliers.len() < cloud.len() / 10 {
        bail!(
            "{}: no dominant table plane in the depth",
            view.dir.display()
        );
    }
    // Candidates: points clearly above the table and not far above it.
    let above: Vec<usize> = (0..cloud.len())
        .filter(|&i| {
            let d = table.distance(cloud.points[i]);
            d > 0.004 && d < 0.4
        })
        .collect();
    let cand = cloud.select(&above);
    // The general RANSAC cylinder (outer wall) checks that the cup stands upright; where the
    // outer wall is barely seen (steep views), the table plane alone gives the axis.
    let general = fit_cylinder(&cand, params).filter(|(_, inl)| inl.len() >= 40);
    // A cylinder far from upright is a chance fit (a table edge, two walls): fall back to the
    // table normal, whose circle fit fails where there is no upright cup.
    let upright = |c: &Cylinder| c.axis.dot(table.normal).abs() > 15f32.to_radians().cos();
    let general = general.filter(|(c, _)| upright(c));
    // An upright cup's axis is the table normal (PCL's setAxis/setEpsAngle constraint): fit the
    // wall's circle in the table plane geometrically, among the points near the RANSAC cylinder.
    let up = table.normal;
    let u = up.any_orthonormal_vector();
    let w = up.cross(u);
    let near: Vec<usize> = match &general {
        Some((c, _)) => (0..cand.len())
            .filter(|&i| (c.radial(cand.points[i]).length() - c.radius).abs() < 0.012)
            .collect(),
        None => (0..cand.len()).collect(),
    };
    let flat = |p: Vec3| glam::Vec2::new(p.dot(u), p.dot(w));
    let pts: Vec<glam::Vec2> = near.iter().map(|&i| flat(cand.points[i])).collect();
    let nrm: Vec<glam::Vec2> = near
        .iter()
        .map(|&i| flat(cand.normals[i]).normalize_or_zero())
        .collect();
    let outer = fit_circle(&pts, &nrm, params).filter(|(_, inl)| inl.len() >= 40);
    let circle = match outer {
        Some((c, _)) => c,
        None => {
            // The inner wall instead (normals towards the axis), plus a usual wall thickness.
            let flipped: Vec<glam::Vec2> = nrm.iter().map(|n| -*n).collect();
            match fit_circle(&pts, &flipped, params).filter(|(_, inl)| inl.len() >= 40) {
                Some((c, _)) => ransac::Circle2 {
                    radius: c.radius + WALL_THICKNESS_M,
                    ..c
                },
                None => bail!(
                    "{}: no cup (cylinder) found in the depth",
                    view.dir.display()
                ),
            }
        }
    };
    let centre = u * circle.centre.x + w * circle.centre.y;
    let cyl = Cylinder {
        point: centre,
        axis: up,
        radius: circle.radius,
    };
    let inl: Vec<usize> = (0..cand.len())
        .filter(|&i| (cyl.radial(cand.points[i]).length() - cyl.radius).abs() < params.distance_m)
        .collect();
    // Axis ∩ table plane.
    let origin = centre - up * table.distance(centre);
    let mut frame = CupFrame {
        origin,
        up: cyl.axis,
        outer_radius_m: cyl.radius,
        rim_height_m: 0.0,
        inner_radius: [cyl.radius, 0.0],
        inliers: inl.len(),
    };
    frame.rim_height_m = rim_height(&frame, &cand, &cyl, &inl);
    if frame.rim_height_m < 0.01 {
        bail!("{}: the cup found is lower than 1 cm", view.dir.display());
    }
    frame.inner_radius = inner_profile(&frame, &cand);
    Ok((frame, cand))
}

fn quantile(v: &mut [f32], q: f32) -> f32 {
    v.sort_by(f32::total_cmp);
    v[((v.len() - 1) as f32 * q).round() as usize]
}

fn rim_height(frame: &CupFrame, cloud: &OrientedCloud, cyl: &Cylinder, inl: &[usize]) -> f32 {
    // The top of the wall: the highest points near the outer radius (wall and rim top).
    let mut hs: Vec<f32> = cloud
        .points
        .iter()
        .filter(|p| frame.radius(**p) < cyl.radius + 0.004 && frame.radius(**p) > 0.5 * cyl.radius)
        .map(|p| frame.height(*p))
        .collect();
    if hs.len() < 10 {
        hs = inl.iter().map(|&i| frame.height(cloud.points[i])).collect();
    }
    quantile(&mut hs, 0.95)
}

fn inner_profile(frame: &CupFrame, cloud: &OrientedCloud) -> [f32; 2] {
    let r_out = frame.outer_radius_m;
    let cos_tol = 40f32.to_radians().cos();
    let mut pts = Vec::new();
    for (p, n) in cloud.points.iter().zip(&cloud.normals) {
        let h = frame.height(*p);
        let q = *p - frame.origin;
        let radial = q - frame.up * q.dot(frame.up);
        let r = radial.length();
        if r > 0.6 * r_out
            && r < r_out - 0.001
            && h > 0.01
            && h < frame.rim_height_m - 0.004
            && n.dot(-radial / r) > cos_tol
        {
            pts.push((h, r));
        }
    }
    // Wall thickness when the inner wall is not seen: the usual 4–5 mm of a ceramic mug.
    let fallback = [r_out - WALL_THICKNESS_M, 0.0];
    if pts.len() < 30 {
        return fallback;
    }
    let mut fit = line_fit(&pts);
    // One pass of outlier rejection (the refracted wall below a clear liquid is not the wall).
    let resid: Vec<f32> = pts
        .iter()
        .map(|(h, r)| (r - fit[0] - fit[1] * h).abs())
        .collect();
    let mut sorted = resid.clone();
    let cut = quantile(&mut sorted, 0.8).max(0.0015);
    let kept: Vec<(f32, f32)> = pts
        .iter()
        .zip(&resid)
        .filter(|(_, e)| **e <= cut)
        .map(|(p, _)| *p)
        .collect();
    if kept.len() >= 20 {
        fit = line_fit(&kept);
    }
    let at_rim = fit[0] + fit[1] * frame.rim_height_m;
    if fit[1].abs() > 0.3 || at_rim > r_out || at_rim < 0.5 * r_out {
        return fallback;
    }
    fit
}

fn line_fit(pts: &[(f32, f32)]) -> [f32; 2] {
    let n = pts.len() as f64;
    let (sx, sy) = pts
        .iter()
        .fold((0.0, 0.0), |a, (x, y)| (a.0 + *x as f64, a.1 + *y as f64));
    let (mx, my) = (sx / n, sy / n);
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for (x, y) in pts {
        sxx += (*x as f64 - mx).powi(2);
        sxy += (*x as f64 - mx) * (*y as f64 - my);
    }
    let b = if sxx > 1e-12 { sxy / sxx } else { 0.0 };
    [(my - b * mx) as f32, b as f32]
}

/// Raw height and viewing angle of one view: the median height (above the table) of the depth
/// points inside the cup that face up (normal within 30° of the axis, at least 4 mm inside the
/// inner wall: the liquid surface or the refracted bottom, not the wall), and cos α between the
/// axis and the direction from their centroid to `apex` (the baseline's midpoint, where the
/// symmetric rays of Fig. 3 meet; depth-camera frame). `None` with fewer than
/// [`MIN_INTERIOR_POINTS`]. A radius test alone would lose the steep views, where only a crescent
/// by the far wall is seen.
pub fn raw_height(
    frame: &CupFrame,
    cloud: &OrientedCloud,
    apex: Vec3,
) -> Option<(f32, f32, usize)> {
    let mut hs = Vec::new();
    let mut pts = Vec::new();
    let cos_tol = 30f32.to_radians().cos();
    for (p, n) in cloud.points.iter().zip(&cloud.normals) {
        let h = frame.height(*p);
        if h < -0.02 || h > frame.rim_height_m - 0.005 || n.dot(frame.up) < cos_tol {
            continue;
        }
        if frame.radius(*p) < frame.inner_radius_at(h.max(0.0)) - INTERIOR_MARGIN_M {
            hs.push(h);
            pts.push(*p);
        }
    }
    if hs.len() < MIN_INTERIOR_POINTS {
        return None;
    }
    // The surface (or the refracted bottom) is flat: take the densest 2 mm of heights, so that
    // the few points smeared off the wall by the matching window do not pull the median.
    let (lo, hi) = hs
        .iter()
        .fold((f32::MAX, f32::MIN), |a, h| (a.0.min(*h), a.1.max(*h)));
    let bins = (((hi - lo) / 0.001).ceil() as usize).max(1);
    let mut count = vec![0usize; bins + 1];
    for h in &hs {
        count[((h - lo) / 0.001) as usize] += 1;
    }
    let window: Vec<usize> = (0..=bins)
        .map(|k| count[k] + count.get(k + 1).copied().unwrap_or(0))
        .collect();
    let k = (0..window.len())
        .max_by_key(|&k| (window[k], std::cmp::Reverse(k)))
        .unwrap_or(0);
    let centre = lo + (k as f32 + 1.0) * 0.001;
    let (mut near, mut c) = (Vec::new(), Vec3::ZERO);
    for (h, p) in hs.iter().zip(&pts) {
        if (h - centre).abs() < 0.003 {
            near.push(*h);
            c += *p;
        }
    }
    let n = near.len();
    if n < MIN_INTERIOR_POINTS {
        return None;
    }
    c /= n as f32;
    let cos_alpha = frame.up.dot((apex - c).normalize());
    // The mean, not the median: the surface is tilted in the image, so its pixels straddle
    // several 1/8-px disparity levels and their mean dithers the quantisation away.
    let mean = near.iter().sum::<f32>() / n as f32;
    Some((mean, cos_alpha, n))
}
