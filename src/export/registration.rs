//! The sensor's depth resampled into the RGB camera, as the device's registration mode does it:
//! each IR pixel's reading is moved to the 3D point it measured and projected into the RGB
//! image; where several land on one pixel the nearest wins (a z-buffer); pixels that none
//! reaches stay holes (0). No interpolation: every registered value is a reading.

use super::source::FrameCamera;
use glam::{DMat4, DVec3, DVec4};

/// `depth` (metres along the IR camera's axis, 0 = none, row-major at the IR camera's size)
/// as z-depth in the RGB camera (metres along its axis, 0 = none) at the RGB camera's size.
pub fn register_depth(depth: &[f32], ir: &FrameCamera, rgb: &FrameCamera) -> Vec<f32> {
    let (ki, kr) = (&ir.intrinsics, &rgb.intrinsics);
    let (wi, wr, hr) = (ki.width as usize, kr.width as usize, kr.height as usize);
    let world_ir = ir.t_world_camera.as_dmat4();
    let rgb_world: DMat4 = rgb.t_world_camera.as_dmat4().inverse();
    let rgb_ir = rgb_world * world_ir;
    let mut out = vec![f32::INFINITY; wr * hr];
    for (i, &z) in depth.iter().enumerate() {
        if z.is_nan() || z <= 0.0 {
            continue;
        }
        let (u, v) = ((i % wi) as f64, (i / wi) as f64);
        let z = z as f64;
        let p = DVec3::new(
            (u - ki.cx as f64) / ki.fx as f64 * z,
            (v - ki.cy as f64) / ki.fy as f64 * z,
            z,
        );
        let q = rgb_ir * DVec4::new(p.x, p.y, p.z, 1.0);
        if q.z <= 0.0 {
            continue;
        }
        let ur = (kr.fx as f64 * q.x / q.z + kr.cx as f64).round();
        let vr = (kr.fy as f64 * q.y / q.z + kr.cy as f64).round();
        if ur < 0.0 || vr < 0.0 || ur >= wr as f64 || vr >= hr as f64 {
            continue;
        }
        let slot = &mut out[vr as usize * wr + ur as usize];
        *slot = slot.min(q.z as f32);
    }
    for z in &mut out {
        if z.is_infinite() {
            *z = 0.0;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensor::Intrinsics;
    use glam::{Mat4, Vec3};

    fn camera(position: Vec3, w: u32, h: u32, f: f32) -> FrameCamera {
        FrameCamera {
            intrinsics: Intrinsics {
                width: w,
                height: h,
                fx: f,
                fy: f,
                cx: (w as f32 - 1.0) / 2.0,
                cy: (h as f32 - 1.0) / 2.0,
            },
            t_world_camera: Mat4::from_translation(position),
        }
    }

    /// A wall 1 m in front of two cameras 1/60 m apart (f = 60 px): each registered reading is
    /// the wall's distance and sits where the RGB camera sees the point (shifted by f · b / z
    /// = 1 pixel); the column the IR camera does not see stays a hole.
    #[test]
    fn a_flat_wall_registers_at_its_distance_shifted_by_the_baseline() {
        let (w, h, f) = (64, 48, 60.0);
        let ir = camera(Vec3::ZERO, w, h, f);
        let b = 1.0 / 60.0;
        let rgb = camera(Vec3::new(-b, 0.0, 0.0), w, h, f);
        let depth = vec![1.0f32; (w * h) as usize];
        let out = register_depth(&depth, &ir, &rgb);
        // The RGB camera sits to the left: the IR pixel u lands at u + 1.
        let row = &out[24 * w as usize..25 * w as usize];
        assert_eq!(row[0], 0.0, "left of the IR camera's view: a hole");
        for &z in &row[1..] {
            assert!((z - 1.0).abs() < 1e-6, "{z}");
        }
        // At 0.5 m the shift is 2 pixels: IR pixel 10 lands where pixel 11 of the wall does,
        // and the nearer reading wins.
        let mut depth = depth;
        depth[24 * w as usize + 10] = 0.5;
        let out = register_depth(&depth, &ir, &rgb);
        assert!((out[24 * w as usize + 12] - 0.5).abs() < 1e-6);
    }
}
