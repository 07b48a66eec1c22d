//! `meta.json`: what one sample (or one frame of a sequence) is, in the cameras' and the world's
//! units: cameras, depth sensor, liquid, container, label table and the map of its files
//! (design.md's meta.json section; every name there is kept).

use super::{FormatVersion, META_VERSION};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The `meta.json` of a sample, of a sequence frame, or of a dataset's sequence sample.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct SampleMeta {
    /// [`META_VERSION`].
    pub format_version: FormatVersion<META_VERSION>,
    /// The liquidsim that wrote it (its Cargo package version).
    pub liquidsim_version: String,
    /// The render's seed (hash RNG of the RGB camera and the IR image).
    pub seed: u32,
    /// Frame number: 0 for a still sample, the frame's index in a sequence.
    pub frame: u32,
    /// The scene file as given on the command line (`scene.toml` inside a dataset sample).
    pub scene: String,
    /// Every camera of the sample.
    pub cameras: Cameras,
    /// The depth sensor's settings; null when the scene has no `[sensor]`.
    pub depth: Option<DepthRecord>,
    /// The liquid and its level.
    pub liquid: LiquidRecord,
    /// The container.
    pub container: ContainerRecord,
    /// Class id (decimal string) → class name, the table of `labels.png` and `rgb_labels.png`.
    pub labels: BTreeMap<String, String>,
    /// Every file of the sample (relative path; a sequence sample lists every frame's) → the
    /// camera its pixels belong to, null for files of no camera (`meta.json`, `scene.toml`,
    /// `sequence.json`).
    pub files: BTreeMap<String, Option<CameraName>>,
    /// The RGB camera's render settings.
    pub render: RenderRecord,
    /// Which implementation rendered each part (absent in a dataset's sequence sample, whose
    /// frames record it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub backend: Option<BackendMeta>,
    /// A dataset's sequence sample only: how its frames were rendered.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sequence: Option<SequenceSummary>,
}

/// A camera of the sample, as named in `cameras` and `files`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CameraName {
    /// The RGB camera.
    Rgb,
    /// The IR camera, the frame of sensor depth.
    Ir,
}

/// The sample's cameras.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct Cameras {
    /// The RGB camera.
    pub rgb: CameraRecord,
    /// The IR (depth) camera; absent without `[sensor]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ir: Option<CameraRecord>,
    /// The IR projector; absent without `[sensor]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub projector: Option<ProjectorRecord>,
}

/// A pinhole camera: intrinsics (pixels, OpenCV convention, pixel (u, v) centred at (u, v)) and
/// pose.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct CameraRecord {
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
    /// The 4x4 matrix mapping camera to world coordinates (metres), row-major.
    #[serde(rename = "T_world_camera")]
    pub t_world_camera: [f32; 16],
    /// The projection model.
    pub model: CameraModel,
}

/// A camera's projection model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CameraModel {
    /// Ideal pinhole, no distortion.
    Pinhole,
}

/// The IR projector: its pose (the IR camera's orientation, moved along the baseline) and its
/// dot pattern.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct ProjectorRecord {
    /// The 4x4 matrix mapping projector to world coordinates (metres), row-major.
    #[serde(rename = "T_world_camera")]
    pub t_world_camera: [f32; 16],
    /// The dot pattern.
    pub pattern: PatternRecord,
}

/// The projector's dot pattern.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct PatternRecord {
    /// Seed of the dot positions.
    pub seed: u32,
    /// Dots over the 3x3 tiles.
    pub dots: u32,
    /// Gaussian radius σ of a dot, IR-camera pixels at the IR focal length.
    pub dot_sigma_px: f32,
    /// Brightness of the tile-centre dots relative to the ordinary ones.
    pub centre_dot_gain: f32,
    /// Pincushion coefficient k (a dot at normalised radius r moves to r·(1 + k r²)).
    pub pincushion: f32,
    /// Half field of view, normalised units (tan of the half angle), x and y.
    pub half_extent: [f32; 2],
    /// The pattern PNG the scene named instead of the generated pattern, if any.
    pub png: Option<String>,
}

/// How sensor depth is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum DepthModeName {
    /// Exact triangulation of the projected dots (no matching noise).
    Ideal,
    /// The sensor's block matching with its disparity quantisation.
    BlockMatching,
}

/// The depth sensor's settings.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct DepthRecord {
    /// How depth is computed.
    pub mode: DepthModeName,
    /// Sensor profile (`kinect_v1`, `xtion`).
    pub profile: String,
    /// IR camera to projector, metres, along the IR camera's +x.
    pub baseline_m: f32,
    /// IR camera to RGB camera, metres, along the IR camera's +x.
    pub rgb_offset_m: f32,
    /// Disparity quantisation step, pixels.
    pub disparity_step_px: f32,
    /// Reference plane distance, metres.
    pub z_ref_m: f32,
    /// Nearest reported depth, metres.
    pub min_range_m: f32,
    /// Farthest reported depth, metres.
    pub max_range_m: f32,
    /// Largest row offset between camera and projector images that still matches, pixels.
    pub max_row_mismatch_px: f32,
    /// Block-matching window side, pixels.
    pub window_px: usize,
    /// Lowest normalised correlation accepted as a match.
    pub min_correlation: f32,
    /// IR samples per pixel.
    pub ir_spp: u32,
    /// IR image brightness of a white surface at 1 m (image units).
    pub ir_peak_at_1m: f32,
    /// Ambient IR level (image units).
    pub ir_ambient: f32,
    /// Whether the IR image has shot and read noise.
    pub ir_noise: bool,
    /// Laser speckle contrast (0: none).
    pub speckle_contrast: f32,
    /// Fraction of depth pixels with a reading (non-zero), in [0, 1]; a sequence sample holds
    /// the mean over its frames. Absent when no depth image was written.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub valid_fraction: Option<f64>,
}

/// The liquid and its level.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct LiquidRecord {
    /// Library name.
    pub name: String,
    /// Refractive index at 589 nm.
    pub n_589nm: f32,
    /// Refractive index at 830 nm (the Kinect's IR).
    pub n_830nm: f32,
    /// Whether the liquid is opaque to the IR pattern (a diffuse surface at 830 nm).
    pub opaque_ir: bool,
    /// Whether the liquid is opaque in the RGB image (paper 1's sense).
    pub opaque_visible: bool,
    /// Kinematic viscosity, cSt (mm²/s).
    pub viscosity_cst: f32,
    /// Density, kg/m³.
    pub density_kg_m3: f32,
    /// Surface tension against air, N/m.
    pub surface_tension_n_m: f32,
    /// Fill height above the container's inner bottom, metres.
    pub fill_height_m: f32,
    /// Fill height as a fraction of "full" (2 cm below the rim).
    pub fill_fraction: f32,
    /// "Full" height above the inner bottom, metres.
    pub full_height_m: f32,
    /// World z of the (mean) free surface: `inner_bottom_z_m + fill_height_m`, metres.
    pub surface_z_m: f32,
    /// Optics in visible light (RGB camera).
    pub visible: OpticsRecord,
    /// Optics at 830 nm (IR projector and camera).
    pub ir: OpticsRecord,
}

/// How the liquid interacts with light in one band.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum OpticsRecord {
    /// A clear (possibly absorbing) dielectric.
    Clear {
        /// Refractive index in this band.
        n: f32,
        /// Absorption coefficient per channel (red, green, blue; IR: three equal), 1/m.
        sigma_a_per_m: [f32; 3],
    },
    /// A strongly scattering liquid: a diffuse surface under a smooth interface.
    Diffuse {
        /// Refractive index of the surface.
        n: f32,
        /// Diffuse albedo per channel (red, green, blue; IR: three equal).
        albedo: [f32; 3],
    },
}

/// The container.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct ContainerRecord {
    /// Container kind (`mug`, `glass`, `gltf`, ...).
    pub kind: String,
    /// World z of the inner bottom, metres.
    pub inner_bottom_z_m: f32,
    /// World z of the rim, metres.
    pub rim_z_m: f32,
    /// Inner radius at the free surface's height, metres; null when empty.
    pub inner_radius_m: Option<f32>,
    /// How far the inner wall is from round at the free surface: (max − min) / mean of the
    /// contact line's distance from the axis; null when empty. Above 0.02 the radius and fill
    /// labels (which assume a round cup) are approximate, and liquidsim warns.
    pub inner_radius_spread: Option<f32>,
    /// Triangles of the container mesh.
    pub triangles: usize,
    /// The glTF file the container came from, if any.
    pub source: Option<String>,
}

/// The RGB camera's render settings.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct RenderRecord {
    /// Samples per pixel.
    pub spp: u32,
    /// Path-tracing bounces.
    pub max_bounces: u32,
    /// Exposure multiplier.
    pub exposure: f32,
    /// Read noise, standard deviation in linear units.
    pub noise_read_std: f32,
    /// Shot-noise gain.
    pub noise_shot_gain: f32,
}

/// Which implementation produced each part of the sample.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct BackendMeta {
    /// `cpu` or `gpu` for the RGB camera; absent where no RGB image was rendered (depth-only
    /// sequence frames).
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(extend("enum" = ["cpu", "gpu"]))]
    pub rgb: Option<String>,
    /// `cpu` or `gpu` for the depth sensor (IR image, depth and its ground truth).
    #[schemars(extend("enum" = ["cpu", "gpu"]))]
    pub sensor: String,
    /// The GPU adapter, null when everything ran on the CPU.
    pub adapter: Option<String>,
}

/// How a dataset's sequence sample was rendered.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct SequenceSummary {
    /// Frames.
    pub frames: u32,
    /// Frame rate, Hz.
    pub fps: f64,
    /// What each frame holds.
    pub outputs: super::sequence::SequenceOutputs,
    /// The push as rendered (`sequence.json`'s `push`).
    pub push: super::sequence::PushRecord,
}
