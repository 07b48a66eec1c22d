//! The liquid surface patch S and paper 2's circular region C on it, found from the depth of the
//! sequence's first frame (the paper picks S by hand from a segmentation; we find it).
//!
//! The table is the largest plane (RANSAC on the oriented cloud); "up" is its normal towards the
//! camera. S is the up-facing points (within 20° of up) more than 8 mm above the table in the
//! densest 4 mm height band: the liquid at rest is the largest level surface above the table (a
//! rim is a thin ring). Paper 2 assumes S lies in a horizontal plane and places a circle C so that
//! about 50 % of S's horizontal projections fall inside it; C here is centred on the projections'
//! centroid with their median distance as radius, which puts exactly half of them inside.

use crate::estimate::fill::cup::oriented_cloud;
use crate::estimate::fill::ransac::{fit_plane, OrientedCloud, RansacParams};
use crate::estimate::fill::recording::Pinhole;
use anyhow::{bail, Result};
use glam::{Vec2, Vec3};

/// Height band that holds the liquid surface, metres.
const BAND_M: f32 = 0.004;
/// Points this close above the table belong to it, metres.
const ABOVE_TABLE_M: f32 = 0.008;
/// Largest angle of a surface normal from up, degrees.
const UP_DEG: f32 = 20.0;
/// Fewest surface points for a usable patch.
const MIN_PATCH_POINTS: usize = 30;

/// Where the elevation maps are read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceRegion {
    /// Table plane: unit normal (up, towards the camera) in the camera frame.
    pub up: Vec3,
    /// Table plane offset: the height of p above the table is `up · p + d`, metres.
    pub d: f32,
    /// Horizontal basis (perpendicular to `up`).
    pub e1: Vec3,
    /// See `e1`.
    pub e2: Vec3,
    /// Centre of C in the horizontal basis, metres.
    pub centre: Vec2,
    /// Radius of C, metres.
    pub radius_m: f32,
    /// Mean height of S above the table, metres (the liquid at rest).
    pub surface_height_m: f32,
    /// Points in S.
    pub patch_points: usize,
}

impl SurfaceRegion {
    /// Height of camera-frame point `p` above the table, metres.
    pub fn height(&self, p: Vec3) -> f32 {
        self.up.dot(p) + self.d
    }

    /// Whether `p`'s horizontal projection lies inside C.
    pub fn inside(&self, p: Vec3) -> bool {
        (Vec2::new(self.e1.dot(p), self.e2.dot(p)) - self.centre).length() < self.radius_m
    }
}

/// The table: the largest plane, unless a good share of the points lies beyond it (then the
/// largest plane was the liquid of a container filling the view, and the table is sought among
/// the points below). Returns (up, d) with up towards the camera.
fn table_plane(cloud: &OrientedCloud) -> Result<(Vec3, f32)> {
    let params = RansacParams::default();
    let mut points = cloud.clone();
    for _ in 0..3 {
        let Some((plane, inliers)) = fit_plane(&points, &params) else {
            break;
        };
        if inliers.len() < MIN_TABLE_POINTS {
            break;
        }
        // Up points towards the camera (the origin is above the table).
        let (up, d) = if plane.d > 0.0 {
            (plane.normal, plane.d)
        } else {
            (-plane.normal, -plane.d)
        };
        let below: Vec<usize> = (0..points.len())
            .filter(|&i| up.dot(points.points[i]) + d < -BELOW_TABLE_M)
            .collect();
        if below.len() < points.len() / 10 {
            return Ok((up, d));
        }
        points = OrientedCloud {
            points: below.iter().map(|&i| points.points[i]).collect(),
            normals: below.iter().map(|&i| points.normals[i]).collect(),
        };
    }
    bail!("no table plane found in the first frame's depth")
}

/// Points this far beyond a candidate table plane mean it is not the table, metres.
const BELOW_TABLE_M: f32 = 0.015;
/// Fewest inliers of the table plane.
const MIN_TABLE_POINTS: usize = 200;

/// Finds the table, S and C in one depth frame.
pub fn find_region(depth: &[f32], cam: &Pinhole) -> Result<SurfaceRegion> {
    let cloud = oriented_cloud(depth, cam, 1);
    if cloud.len() < 200 {
        bail!(
            "too few valid depth points ({}) to find the table and the liquid",
            cloud.len()
        );
    }
    let (up, d) = table_plane(&cloud)?;
    let cos_up = UP_DEG.to_radians().cos();
    let candidates: Vec<(Vec3, f32)> = cloud
        .points
        .iter()
        .zip(&cloud.normals)
        .filter(|(_, n)| n.dot(up) > cos_up)
        .map(|(p, _)| (*p, up.dot(*p) + d))
        .filter(|(_, h)| *h > ABOVE_TABLE_M)
        .collect();
    if candidates.len() < MIN_PATCH_POINTS {
        bail!(
            "no liquid surface found: {} up-facing points above the table",
            candidates.len()
        );
    }
    // Densest band: sort the heights and slide a window of BAND_M.
    let mut heights: Vec<f32> = candidates.iter().map(|c| c.1).collect();
    heights.sort_by(f32::total_cmp);
    let (mut best, mut best_lo, mut j) = (0usize, 0usize, 0usize);
    for i in 0..heights.len() {
        while heights[j] < heights[i] - BAND_M {
            j += 1;
        }
        if i + 1 - j > best {
            best = i + 1 - j;
            best_lo = j;
        }
    }
    let (lo, hi) = (heights[best_lo], heights[best_lo] + BAND_M);
    let patch: Vec<Vec3> = candidates
        .iter()
        .filter(|(_, h)| (lo..=hi).contains(h))
        .map(|c| c.0)
        .collect();
    if patch.len() < MIN_PATCH_POINTS {
        bail!(
            "no liquid surface found: its densest level band holds only {} points",
            patch.len()
        );
    }
    let e1 = up.any_orthonormal_vector();
    let e2 = up.cross(e1);
    let xy: Vec<Vec2> = patch
        .iter()
        .map(|p| Vec2::new(e1.dot(*p), e2.dot(*p)))
        .collect();
    let centre = xy.iter().copied().sum::<Vec2>() / xy.len() as f32;
    let mut dist: Vec<f32> = xy.iter().map(|q| (*q - centre).length()).collect();
    dist.sort_by(f32::total_cmp);
    let radius_m = dist[dist.len() / 2];
    let surface_height_m = patch.iter().map(|p| up.dot(*p) + d).sum::<f32>() / patch.len() as f32;
    Ok(SurfaceRegion {
        up,
        d,
        e1,
        e2,
        centre,
        radius_m,
        surface_height_m,
        patch_points: patch.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// Depth of a table (z = 0) with a level liquid disc of radius `r` at height `h` around the
    /// origin, seen from 0.8 m at 25° from the vertical (exact ray casting).
    fn scene_depth(r: f32, h: f32) -> (Vec<f32>, Pinhole) {
        let cam = Pinhole {
            width: 160,
            height: 120,
            fx: 580.0,
            fy: 580.0,
            cx: 79.5,
            cy: 59.5,
        };
        let a = 25f32.to_radians();
        let pos = Vec3::new(0.0, -0.8 * a.sin(), 0.8 * a.cos() + h);
        let f = (Vec3::new(0.0, 0.0, h) - pos).normalize();
        let right = f.cross(Vec3::Z).normalize();
        let down = f.cross(right);
        let mut depth = vec![0.0; 160 * 120];
        for v in 0..120 {
            for u in 0..160 {
                let c = cam.unproject(u as f32, v as f32);
                let d = right * c.x + down * c.y + f * c.z;
                let t_disc = (h - pos.z) / d.z;
                let p = pos + d * t_disc;
                let t = if p.truncate().length() < r {
                    t_disc
                } else {
                    -pos.z / d.z
                };
                depth[v * 160 + u] = t; // z along the axis: c.z = 1
            }
        }
        (depth, cam)
    }

    #[test]
    fn the_region_is_half_of_the_level_surface_above_the_table() {
        let (r, h) = (0.05, 0.04);
        let (depth, cam) = scene_depth(r, h);
        let region = find_region(&depth, &cam).unwrap();
        assert!((region.surface_height_m - h).abs() < 1e-3, "{region:?}");
        // C holds half the disc's points: radius r/√2 for a uniformly sampled disc (the
        // oblique view samples it nearly uniformly; 5 %).
        let expect = r / 2f32.sqrt();
        assert!(
            (region.radius_m / expect - 1.0).abs() < 0.05,
            "{} vs {expect}",
            region.radius_m
        );
        // Its centre is the disc's: the camera-frame point above the origin projects onto it.
        let on_axis = Vec3::new(0.0, 0.0, 0.8); // the camera looks at the disc's centre
        assert!(region.inside(on_axis));
        let edge_ratio =
            (Vec2::new(region.e1.dot(on_axis), region.e2.dot(on_axis)) - region.centre).length()
                / region.radius_m;
        assert!(edge_ratio < 0.1, "centre off by {edge_ratio} radii");
        // A bare table has no surface above it.
        let (bare, cam) = scene_depth(0.0, 0.0);
        assert!(find_region(&bare, &cam).is_err());
    }
}
