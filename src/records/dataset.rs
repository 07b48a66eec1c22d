//! A dataset folder's records: `dataset.json` (which sweep it holds) and the lines of
//! `manifest.jsonl` (one per complete sample, by index).

use super::{FormatVersion, DATASET_VERSION, MANIFEST_LINE_VERSION};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// `dataset.json`: the sweep a dataset folder belongs to (a run refuses a folder of another).
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct DatasetRecord {
    /// [`DATASET_VERSION`].
    pub format_version: FormatVersion<DATASET_VERSION>,
    /// The liquidsim that created the folder.
    pub liquidsim_version: String,
    /// The sweep's name (`[sweep] name`).
    pub sweep: String,
    /// Hash of the sweep file's contents (hex).
    pub sweep_hash: String,
    /// Samples the sweep expands to.
    pub samples: u64,
}

/// One line of `manifest.jsonl`: a sample's place in the sweep and its headline truth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ManifestLine {
    /// [`MANIFEST_LINE_VERSION`].
    pub format_version: FormatVersion<MANIFEST_LINE_VERSION>,
    /// Sample index in the sweep.
    pub index: u64,
    /// The sample folder, relative to the dataset, `/`-separated (`samples/000042`).
    pub path: String,
    /// Container kind.
    pub container: String,
    /// Index into the sweep's `axes.containers`.
    pub container_index: usize,
    /// Liquid name.
    pub liquid: String,
    /// Fill fraction of "full".
    pub fill_fraction: f32,
    /// Index into the sweep's fill fractions.
    pub level: usize,
    /// Fill height above the inner bottom, metres.
    pub fill_height_m: f64,
    /// Whether the liquid is opaque to the IR pattern.
    pub opaque_ir: bool,
    /// Whether the liquid is opaque in the RGB image.
    pub opaque_visible: bool,
    /// Refractive index at 830 nm.
    pub n_830nm: f64,
    /// Lighting preset.
    pub lighting: String,
    /// Sensor profile.
    pub sensor_profile: String,
    /// Run id over the whole sweep (one liquid, level and container, several views).
    pub run: u64,
    /// Run index within its (container, liquid, level) combination.
    pub run_in_combination: u32,
    /// View index within its run.
    pub view: u32,
    /// Render seed.
    pub seed: u32,
    /// Camera angle from the vertical, degrees.
    pub angle_from_vertical_deg: f32,
    /// Camera azimuth, degrees.
    pub azimuth_deg: f32,
    /// Camera distance to the container, metres.
    pub distance_m: f32,
    /// Fraction of depth pixels with a reading; null without a depth sensor.
    pub valid_depth_fraction: Option<f64>,
    /// Kinematic viscosity, cSt.
    pub viscosity_cst: f64,
    /// A sequence trial's push; null for still views.
    pub push: Option<ManifestPush>,
    /// A sequence trial's frames; null for still views.
    pub frames: Option<u32>,
    /// The sample's files (a sequence: its top-level entries, `frames/` for the frame folders).
    pub files: Vec<String>,
}

/// A sequence trial's push in the manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ManifestPush {
    /// Distance, metres, as rendered.
    pub distance_m: f64,
    /// The fraction of the highest wall elevation the sweep asked for, if it drew the push so.
    pub peak_fraction: Option<f32>,
    /// Duration, seconds, as rendered.
    pub duration_s: f64,
    /// Direction, degrees from world +x.
    pub direction_deg: f32,
}
