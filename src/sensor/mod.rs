//! Sensors: the cameras that look at the scene and the images they produce.
// Input reaches these modules: no panicking shortcuts outside tests (issue 23).
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

pub mod camera;
pub mod connection;
pub mod desc;
pub mod ideal_depth;
pub mod ir;
pub mod kept;
pub mod projector;
pub mod rgb;
pub mod rig;
pub mod scene_frame;
pub mod static_samples;
pub mod structured_light;

pub use camera::{Intrinsics, PinholeCamera};
pub use scene_frame::SceneFrame;

/// One rendered frame of a camera with its ground truth, row-major, `width × height` pixels.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frame {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// 8-bit sRGB colour.
    pub rgb: Vec<[u8; 3]>,
    /// First-surface z-depth along the optical axis, metres; 0 where no surface is seen.
    pub depth_gt: Vec<f32>,
    /// Class id of the first surface ([`Label`](crate::geometry::Label)).
    pub labels: Vec<u8>,
}

impl Frame {
    /// An empty frame of the given size, ready to be filled row by row.
    pub fn new(width: u32, height: u32) -> Frame {
        let n = width as usize * height as usize;
        Frame {
            width,
            height,
            rgb: Vec::with_capacity(n),
            depth_gt: Vec::with_capacity(n),
            labels: Vec::with_capacity(n),
        }
    }

    /// Row-major index of pixel (u, v).
    pub fn index(&self, u: u32, v: u32) -> usize {
        v as usize * self.width as usize + u as usize
    }
}
