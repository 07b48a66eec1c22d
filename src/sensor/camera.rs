//! Pinhole cameras in the OpenCV convention: x right, y down, z forward; pixel (u, v) has its centre
//! at (u, v). `T_world_camera` maps camera coordinates to world coordinates.

use glam::{Mat3, Mat4, Vec3};
use serde::Serialize;

/// Pinhole intrinsics, pixels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Intrinsics {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Focal length along x, pixels.
    pub fx: f32,
    /// Focal length along y, pixels.
    pub fy: f32,
    /// Principal point x, pixels.
    pub cx: f32,
    /// Principal point y, pixels.
    pub cy: f32,
}

impl Intrinsics {
    /// Direction (not normalised, z = 1) of the ray through continuous pixel position (u, v).
    pub fn unproject(&self, u: f32, v: f32) -> Vec3 {
        Vec3::new((u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0)
    }

    /// Pixel position of camera-frame point `p` (z > 0), or `None` behind the camera.
    pub fn project(&self, p: Vec3) -> Option<(f32, f32)> {
        (p.z > 0.0).then(|| (self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy))
    }
}

/// A posed pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PinholeCamera {
    /// Intrinsics.
    pub intrinsics: Intrinsics,
    /// Camera centre in the world, metres.
    pub position: Vec3,
    /// Columns: camera x (right), y (down), z (forward) axes in world coordinates.
    pub rotation: Mat3,
}

impl PinholeCamera {
    /// A camera at `position` looking at `target`, with world +z as "up" in the image (or world +y
    /// when looking straight up or down). Returns `None` if the two points coincide.
    pub fn look_at(intrinsics: Intrinsics, position: Vec3, target: Vec3) -> Option<Self> {
        let forward = (target - position).try_normalize()?;
        let right = forward
            .cross(Vec3::Z)
            .try_normalize()
            .unwrap_or_else(|| forward.cross(Vec3::Y).normalize());
        let down = forward.cross(right);
        Some(PinholeCamera {
            intrinsics,
            position,
            rotation: Mat3::from_cols(right, down, forward),
        })
    }

    /// Unit world-space direction of the ray through continuous pixel position (u, v).
    pub fn ray_direction(&self, u: f32, v: f32) -> Vec3 {
        (self.rotation * self.intrinsics.unproject(u, v)).normalize()
    }

    /// Camera-frame coordinates of world point `p`.
    pub fn to_camera(&self, p: Vec3) -> Vec3 {
        self.rotation.transpose() * (p - self.position)
    }

    /// The optical axis (camera +z) in world coordinates.
    pub fn forward(&self) -> Vec3 {
        self.rotation.z_axis
    }

    /// `T_world_camera` as a 4x4 matrix.
    pub fn world_from_camera(&self) -> Mat4 {
        Mat4::from_cols(
            self.rotation.x_axis.extend(0.0),
            self.rotation.y_axis.extend(0.0),
            self.rotation.z_axis.extend(0.0),
            self.position.extend(1.0),
        )
    }

    /// `T_world_camera`, 16 numbers row-major (the `meta.json` convention).
    pub fn world_from_camera_row_major(&self) -> [f32; 16] {
        self.world_from_camera().transpose().to_cols_array()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn look_at_projects_the_target_to_the_principal_point() {
        let k = Intrinsics {
            width: 640,
            height: 480,
            fx: 525.0,
            fy: 525.0,
            cx: 319.5,
            cy: 239.5,
        };
        let cam = PinholeCamera::look_at(k, Vec3::new(0.0, -0.5, 0.4), Vec3::ZERO).unwrap();
        let (u, v) = k.project(cam.to_camera(Vec3::ZERO)).unwrap();
        assert!((u - 319.5).abs() < 1e-3 && (v - 239.5).abs() < 1e-3);
        // A point above the target appears higher in the image (smaller v): y is down.
        let (_, v_up) = k.project(cam.to_camera(Vec3::new(0.0, 0.0, 0.05))).unwrap();
        assert!(v_up < v);
        // Row-major T_world_camera: last column is the position.
        let m = cam.world_from_camera_row_major();
        assert_eq!([m[3], m[7], m[11], m[15]], [0.0, -0.5, 0.4, 1.0]);
    }
}
