//! Depth as the sensor computes it: disparity against a reference plane, quantised to the
//! sensor's step, converted to z along the IR camera's optical axis (0 = no reading).

pub mod block_match;
pub mod ideal;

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
