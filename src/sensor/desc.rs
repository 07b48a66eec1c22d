//! The `[sensor]` table of a scene file: the structured-light sensor's profile and every number
//! that overrides it. The sensor owns its parameters ([`super::rig::build`] and
//! [`super::structured_light::StructuredLight::new`] validate and resolve them); the scene format
//! re-exports them as `scene::desc::SensorDesc`, so the file format is one.

use serde::Deserialize;

/// A sensor model with its published numbers.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum SensorProfile {
    /// Microsoft Kinect v1 (PrimeSense): 75 mm baseline, f ≈ 580 px, 0.5–4 m.
    #[default]
    KinectV1,
    /// ASUS Xtion PRO LIVE (same PrimeSense design): 75 mm baseline, f ≈ 570 px, 0.8–3.5 m.
    Xtion,
}

/// How depth is computed from the IR image.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum DepthMode {
    /// Block matching of the IR image against the reference image, as the sensor does.
    #[default]
    BlockMatching,
    /// Disparity straight from the traced projector coordinates (quantised, no matching).
    Ideal,
}

/// The structured-light sensor. Every number defaults to the profile's value.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SensorDesc {
    /// Sensor model. Default `kinect_v1`.
    #[serde(default)]
    pub profile: SensorProfile,
    /// Depth computation. Default `block_matching`.
    #[serde(default)]
    pub depth_mode: DepthMode,
    /// IR camera to projector distance along the IR camera's +x, metres, 0.005–1. Profile:
    /// 0.075.
    pub baseline_m: Option<f32>,
    /// IR camera to RGB camera distance along the IR camera's +x, metres, within ±1.
    /// Profile: 0.025.
    pub rgb_offset_m: Option<f32>,
    /// IR/depth image width, pixels. Profile: 640.
    pub ir_width_px: Option<u32>,
    /// IR/depth image height, pixels. Profile: 480.
    pub ir_height_px: Option<u32>,
    /// IR focal length, pixels, 0.05–50 times the IR width. Profile: 580 (Kinect v1), 570
    /// (Xtion).
    pub ir_fx_px: Option<f32>,
    /// IR focal length along y, pixels, 0.05–50 times the IR height and 0.25–4 times
    /// `ir_fx_px`. Default: `ir_fx_px`.
    pub ir_fy_px: Option<f32>,
    /// IR principal point x, pixels, inside the image. Default (width − 1)/2.
    pub ir_cx_px: Option<f32>,
    /// IR principal point y, pixels, inside the image. Default (height − 1)/2.
    pub ir_cy_px: Option<f32>,
    /// Distance of the reference plane the sensor matches against, metres, inside the range.
    /// Default 1.0.
    pub z_ref_m: Option<f32>,
    /// Disparity quantisation step, pixels, 1/1024–1. Profile: 1/8.
    pub disparity_step_px: Option<f32>,
    /// Nearest depth reported, metres, 0.05–100. Profile: 0.5 (Kinect v1), 0.8 (Xtion).
    pub min_range_m: Option<f32>,
    /// Farthest depth reported, metres, up to 100, at least two disparity steps beyond the
    /// nearest. Profile: 4.0 (Kinect v1), 3.5 (Xtion).
    pub max_range_m: Option<f32>,
    /// Largest vertical offset between camera and projector image rows that still matches,
    /// pixels, 0.01–16 (the sensor matches along rows only). Default 1.0.
    pub max_row_mismatch_px: Option<f32>,
    /// IR samples per pixel, stratified, 1–64: a sensor pixel integrates the pattern over its
    /// area, and point sampling (1) aliases the dots and adds sub-pixel jitter to the matcher.
    /// Default 4.
    #[serde(default = "four_u32")]
    pub ir_spp: u32,
    /// Seed of the dot pattern (fixed per device; independent of the render seed). Default 0.
    #[serde(default)]
    pub pattern_seed: u32,
    /// Dots over the 3x3 tiles, 900–200 000. Default 30 000.
    #[serde(default = "thirty_thousand")]
    pub pattern_dots: u32,
    /// Gaussian radius of a dot, IR pixels, 0.2–5. Default 0.7.
    #[serde(default = "dot_sigma")]
    pub dot_sigma_px: f32,
    /// Defocus blur of the projected pattern, IR pixels (Gaussian σ, adds to the dot size in
    /// quadrature), 0–5. Default 0.3.
    #[serde(default = "blur")]
    pub pattern_blur_px: f32,
    /// Brightness of the tile-centre dots over the ordinary ones, 1–100. Default 2.
    #[serde(default = "two_f32")]
    pub centre_dot_gain: f32,
    /// Pincushion coefficient of the pattern, |k| < 1. Default 0.02.
    #[serde(default = "pincushion")]
    pub pincushion: f32,
    /// A grey PNG to project instead of the generated pattern (relative to the scene file); it
    /// spans the IR camera's field plus 10 % and must be at least as wide as the IR image.
    pub pattern_png: Option<String>,
    /// IR value (10-bit) of a full dot on a white surface facing the projector at 1 m; values clip
    /// at 1023, so near surfaces saturate as on the device. Default 2000.
    #[serde(default = "peak")]
    pub peak_at_1m: f32,
    /// Ambient IR on a white surface, 10-bit units. Default 20.
    #[serde(default = "ambient")]
    pub ambient_ir: f32,
    /// Speckle and detector noise on the IR image. Default true.
    #[serde(default = "yes")]
    pub ir_noise: bool,
    /// Contrast (std/mean) of the part of a dot's brightness that changes from frame to frame
    /// and from the reference to the scene, in [0, 0.469]; the rest of Landau's spread (contrast
    /// 0.469 in all) is the projector's fixed dot-to-dot spread, which the reference image
    /// shares. Default 0.25, calibrated against Nguyen's axial noise (see `sensor::ir`).
    #[serde(default = "speckle_contrast")]
    pub speckle_contrast: f32,
    /// Block-matching window side, odd, 3–31 pixels. Default 9.
    #[serde(default = "nine")]
    pub window_px: u32,
    /// Lowest accepted correlation of a match, in (0, 1). Default 0.5.
    #[serde(default = "half")]
    pub min_correlation: f32,
}

fn four_u32() -> u32 {
    4
}
fn thirty_thousand() -> u32 {
    30_000
}
fn dot_sigma() -> f32 {
    0.7
}
fn blur() -> f32 {
    0.3
}
fn two_f32() -> f32 {
    2.0
}
fn pincushion() -> f32 {
    0.02
}
fn peak() -> f32 {
    2000.0
}
fn ambient() -> f32 {
    20.0
}
fn yes() -> bool {
    true
}
fn speckle_contrast() -> f32 {
    0.25
}
fn nine() -> u32 {
    9
}
fn half() -> f32 {
    0.5
}
