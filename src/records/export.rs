//! What `export` writes besides the images: the truth message of an MCAP recording's
//! `/liquidsim/truth` topic (a JSON document in a `std_msgs/String`) and the `cameras.json` of a
//! TUM RGB-D folder.

use super::meta::CameraName;
use super::{FormatVersion, EXPORT_CAMERAS_VERSION, EXPORT_TRUTH_VERSION};
use schemars::JsonSchema;
use serde::Serialize;

/// The truth of a frame, as the recording's truth topic carries it.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct FrameTruthMessage {
    /// [`EXPORT_TRUTH_VERSION`].
    pub format_version: FormatVersion<EXPORT_TRUTH_VERSION>,
    /// Frame index (0 for a still sample).
    pub frame: u32,
    /// Time of the frame, seconds from the first.
    pub t_s: f64,
    /// Liquid name.
    pub liquid: String,
    /// Fill height above the container's inner bottom (the mean level), metres.
    pub fill_height_m: f64,
    /// World z of the mean free surface, metres.
    pub surface_z_m: f64,
    /// Container offset in the table plane (world x, y), metres.
    pub container_offset_m: [f32; 2],
    /// Each driven sloshing mode's amplitude at the wall, metres (empty for a still sample).
    pub modal_amplitudes_m: Vec<f64>,
    /// Variance of the free surface's height over its area, m² (0 at rest).
    pub surface_variance_m2: f64,
}

/// `cameras.json` of a TUM RGB-D export: which camera the depth images and `groundtruth.txt`
/// belong to, and both cameras.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct TumCameras {
    /// [`EXPORT_CAMERAS_VERSION`].
    pub format_version: FormatVersion<EXPORT_CAMERAS_VERSION>,
    /// The camera of `depth/` and of `groundtruth.txt`: `ir` (the sensor's depth as it is) or
    /// `rgb` (registered into the RGB camera with `--register rgb`).
    pub depth_camera: CameraName,
    /// Depth PNG units per metre (TUM's 5000: 0.2 mm steps; 0 = no reading).
    pub depth_scale: f64,
    /// The RGB camera (`rgb/`).
    pub rgb: TumCamera,
    /// The IR camera, when the source has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ir: Option<TumCamera>,
}

/// A pinhole camera of a [`TumCameras`]: intrinsics (pixels, pixel (u, v) centred at (u, v))
/// and the pose of its first frame.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct TumCamera {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
    /// Camera → world at the first frame, row-major 4x4, metres.
    #[serde(rename = "T_world_camera")]
    pub t_world_camera: [f64; 16],
}
