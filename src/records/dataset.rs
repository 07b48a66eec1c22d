//! A dataset folder's records: `dataset.json` (which sweep it holds) and the lines of
//! `manifest.jsonl` (one per complete sample, by index), as written ([`DatasetRecord`],
//! [`ManifestLine`]) and as read back ([`DatasetEntry`], [`ManifestEntry`]: the fields the
//! readers use, each optional, so that a reader names the one that is missing).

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

/// `dataset.json` as `inspect`, `eval` and the dataset generator (claiming a folder, `dataset
/// merge`) read it: the fields of [`DatasetRecord`], absent or null as `None` (a damaged record is
/// still inspected); others are ignored.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
pub struct DatasetEntry {
    /// See [`DatasetRecord::format_version`].
    pub format_version: Option<u64>,
    /// See [`DatasetRecord::liquidsim_version`].
    pub liquidsim_version: Option<String>,
    /// See [`DatasetRecord::sweep`].
    pub sweep: Option<String>,
    /// See [`DatasetRecord::sweep_hash`].
    pub sweep_hash: Option<String>,
    /// See [`DatasetRecord::samples`].
    pub samples: Option<u64>,
}

/// A line of `manifest.jsonl` as its readers take it (`inspect`, `eval fill`, `eval
/// viscosity`, `estimate fill --run`): the fields of [`ManifestLine`] they use, absent or null
/// as `None`, so that each reader says which field its use needs and a line of another
/// liquidsim (fields added or left out) still reads; the others are ignored.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
pub struct ManifestEntry {
    /// See [`ManifestLine::index`].
    pub index: Option<u64>,
    /// See [`ManifestLine::path`].
    pub path: Option<String>,
    /// See [`ManifestLine::container`].
    pub container: Option<String>,
    /// See [`ManifestLine::container_index`].
    pub container_index: Option<u64>,
    /// See [`ManifestLine::liquid`].
    pub liquid: Option<String>,
    /// See [`ManifestLine::fill_fraction`].
    pub fill_fraction: Option<f64>,
    /// See [`ManifestLine::fill_height_m`].
    pub fill_height_m: Option<f64>,
    /// See [`ManifestLine::opaque_ir`].
    pub opaque_ir: Option<bool>,
    /// See [`ManifestLine::n_830nm`].
    pub n_830nm: Option<f64>,
    /// See [`ManifestLine::viscosity_cst`].
    pub viscosity_cst: Option<f64>,
    /// See [`ManifestLine::run`].
    pub run: Option<u64>,
    /// See [`ManifestLine::run_in_combination`].
    pub run_in_combination: Option<u64>,
    /// See [`ManifestLine::frames`] (`None`: a still view).
    pub frames: Option<u64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line() -> ManifestLine {
        ManifestLine {
            format_version: FormatVersion,
            index: 42,
            path: "samples/000042".into(),
            container: "mug".into(),
            container_index: 1,
            liquid: "milk".into(),
            fill_fraction: 0.5,
            level: 1,
            fill_height_m: 0.04,
            opaque_ir: true,
            opaque_visible: true,
            n_830nm: 1.35,
            lighting: "lab".into(),
            sensor_profile: "kinect_v1".into(),
            run: 7,
            run_in_combination: 2,
            view: 0,
            seed: 3,
            angle_from_vertical_deg: 30.0,
            azimuth_deg: 0.0,
            distance_m: 0.6,
            valid_depth_fraction: Some(0.9),
            viscosity_cst: 2.0,
            push: None,
            frames: Some(12),
            files: vec!["meta.json".into()],
        }
    }

    /// The readers' fields are the writer's: a written line reads back with every value.
    #[test]
    fn a_written_manifest_line_reads_back() {
        let text = serde_json::to_string(&super::super::tidy_json(&line()).unwrap()).unwrap();
        let e: ManifestEntry = serde_json::from_str(&text).unwrap();
        assert_eq!(
            e,
            ManifestEntry {
                index: Some(42),
                path: Some("samples/000042".into()),
                container: Some("mug".into()),
                container_index: Some(1),
                liquid: Some("milk".into()),
                fill_fraction: Some(0.5),
                fill_height_m: Some(0.04),
                opaque_ir: Some(true),
                n_830nm: Some(1.35),
                viscosity_cst: Some(2.0),
                run: Some(7),
                run_in_combination: Some(2),
                frames: Some(12),
            }
        );
        let still: ManifestEntry =
            serde_json::from_str(r#"{"index": 0, "path": "samples/000000", "frames": null}"#)
                .unwrap();
        assert_eq!(
            (still.index, still.frames, still.run),
            (Some(0), None, None)
        );
        let record = DatasetRecord {
            format_version: FormatVersion,
            liquidsim_version: "0.1.0".into(),
            sweep: "paper".into(),
            sweep_hash: "ab12".into(),
            samples: 8,
        };
        let read: DatasetEntry =
            serde_json::from_value(serde_json::to_value(&record).unwrap()).unwrap();
        assert_eq!(
            read,
            DatasetEntry {
                format_version: Some(u64::from(DATASET_VERSION)),
                liquidsim_version: Some("0.1.0".into()),
                sweep: Some("paper".into()),
                sweep_hash: Some("ab12".into()),
                samples: Some(8),
            }
        );
    }
}
