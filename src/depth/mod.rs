//! Depth as the sensor computes it: disparity against a reference plane, quantised to the
//! sensor's step, converted to z along the IR camera's optical axis (0 = no reading).
//!
//! Pure image algorithms: an [`IrImage`] and a [`Triangulation`] in, a [`DepthImage`] out. The
//! sensor (`crate::sensor`) renders the IR images and traces the ideal depth; nothing here traces
//! a ray or knows the rig.

pub mod block_match;

/// An IR image (the IR camera's view of the projected pattern), row-major, 10-bit units as
/// floats.
#[derive(Clone, Debug, PartialEq)]
pub struct IrImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Pixel values, 10-bit units (0–1023).
    pub values: Vec<f32>,
}

impl IrImage {
    /// The image as 16-bit values (10-bit units × 64, the full 16-bit range) for `ir.png`.
    pub fn to_u16(&self) -> Vec<u16> {
        self.values
            .iter()
            .map(|v| (v * 64.0).round().clamp(0.0, 65535.0) as u16)
            .collect()
    }
}

/// How a disparity against the reference plane becomes depth: the camera–projector pair
/// triangulates like a stereo pair of focal length `focal_px` and baseline `baseline_m`, with
/// disparities counted from the reference plane at `z_ref_m`, quantised to `disparity_step_px`
/// and reported within `min_range_m..=max_range_m`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangulation {
    /// The IR camera's focal length along x (the matching direction), pixels.
    pub focal_px: f32,
    /// IR camera to projector, metres.
    pub baseline_m: f32,
    /// Reference plane distance, metres.
    pub z_ref_m: f32,
    /// Disparity quantisation step, pixels.
    pub disparity_step_px: f32,
    /// Nearest reported depth, metres.
    pub min_range_m: f32,
    /// Farthest reported depth, metres.
    pub max_range_m: f32,
}

impl Triangulation {
    /// Depth along the IR optical axis from a disparity `d` in pixels relative to the reference
    /// plane: 1/z = 1/z_ref + d/(f·b), with d > 0 for points nearer than the reference.
    pub fn depth_from_disparity(&self, d: f32) -> f32 {
        let fb = self.focal_px * self.baseline_m;
        1.0 / (1.0 / self.z_ref_m + d / fb)
    }

    /// Disparity in pixels relative to the reference plane of a point at depth `z`.
    pub fn disparity_from_depth(&self, z: f32) -> f32 {
        let fb = self.focal_px * self.baseline_m;
        fb * (1.0 / z - 1.0 / self.z_ref_m)
    }

    /// Rounds a disparity to the sensor's step.
    pub fn quantise(&self, d: f32) -> f32 {
        let s = self.disparity_step_px;
        (d / s).round() * s
    }

    /// Depth step between neighbouring disparity levels at depth `z`: ≈ z²·step/(f·b).
    pub fn depth_step_at(&self, z: f32) -> f32 {
        let fb = self.focal_px * self.baseline_m;
        z * z * self.disparity_step_px / fb
    }

    /// Whether the sensor reports depth `z` (metres).
    pub fn in_range(&self, z: f32) -> bool {
        (self.min_range_m..=self.max_range_m).contains(&z)
    }
}

/// A depth image in the IR camera, row-major.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DepthImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Depth along the optical axis, metres; 0 where the sensor gives no reading.
    pub z: Vec<f32>,
}

impl DepthImage {
    /// Fraction of pixels with a reading.
    pub fn valid_fraction(&self) -> f32 {
        self.z.iter().filter(|z| **z > 0.0).count() as f32 / self.z.len().max(1) as f32
    }

    /// Depth in millimetres as 16-bit values (the TUM/ROS `depth_mm.png` convention).
    pub fn millimetres(&self) -> Vec<u16> {
        self.z
            .iter()
            .map(|z| (z * 1000.0).round().clamp(0.0, u16::MAX as f32) as u16)
            .collect()
    }
}
