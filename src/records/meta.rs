//! `meta.json`: what one sample (or one frame of a sequence) is, in the cameras' and the world's
//! units: cameras, depth sensor, liquid, container, label table and the map of its files
//! (docs/architecture.md's `meta.json` section; every name there is kept).
//!
//! Written as [`SampleMeta`]; read back as [`SensorMeta`] by the estimators (only what a real
//! sensor's recording gives: the cameras and the depth range) and as [`MetaSummary`] by
//! `inspect` and `eval` (the truth and the file map). The readers' fields are optional, their
//! numbers kept as written ([`serde_json::Number`]), so that a reader says which field is
//! missing or implausible, with its value, rather than that the file does not parse.

use super::{FormatVersion, META_VERSION};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use serde_json::Number;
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

/// The part of a `meta.json` that a real sensor's recording gives, as the estimators read it:
/// the cameras and the sensor's depth range. Nothing of the truth (liquid, container) is in it.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
pub struct SensorMeta {
    /// The cameras ([`SampleMeta::cameras`]).
    pub cameras: Option<SensorCameras>,
    /// The depth sensor's range ([`SampleMeta::depth`]).
    pub depth: Option<SensorDepthRange>,
}

/// The cameras of a recording ([`Cameras`]).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
pub struct SensorCameras {
    /// The RGB camera.
    pub rgb: Option<SensorCamera>,
    /// The IR (depth) camera.
    pub ir: Option<SensorCamera>,
    /// The IR projector (its pose only is read).
    pub projector: Option<SensorCamera>,
}

impl SensorCameras {
    /// The camera `name` (`rgb`, `ir`, `projector`), if the recording has it.
    pub fn get(&self, name: &str) -> Option<&SensorCamera> {
        match name {
            "rgb" => self.rgb.as_ref(),
            "ir" => self.ir.as_ref(),
            "projector" => self.projector.as_ref(),
            _ => None,
        }
    }
}

/// A camera as recorded ([`CameraRecord`], [`ProjectorRecord`]), each field as written.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
pub struct SensorCamera {
    /// Image width, pixels.
    pub width: Option<Number>,
    /// Image height, pixels.
    pub height: Option<Number>,
    /// Focal length along x, pixels.
    pub fx: Option<Number>,
    /// Focal length along y, pixels.
    pub fy: Option<Number>,
    /// Principal point x, pixels.
    pub cx: Option<Number>,
    /// Principal point y, pixels.
    pub cy: Option<Number>,
    /// The camera-to-world matrix, row-major (16 numbers when sound).
    #[serde(rename = "T_world_camera")]
    pub t_world_camera: Option<Vec<Number>>,
}

/// The depth sensor's range ([`DepthRecord::min_range_m`], [`DepthRecord::max_range_m`]).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
pub struct SensorDepthRange {
    /// Nearest reported depth, metres.
    pub min_range_m: Option<Number>,
    /// Farthest reported depth, metres.
    pub max_range_m: Option<Number>,
}

/// A `meta.json` as `inspect` and `eval` read it: what the sample holds, its cameras' sizes and
/// the truth they report.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
pub struct MetaSummary {
    /// The sample's files → the camera of their pixels ([`SampleMeta::files`]; a camera name
    /// this liquidsim does not know is kept, its file's size is not checked).
    pub files: Option<BTreeMap<String, Option<String>>>,
    /// The cameras ([`SampleMeta::cameras`]).
    pub cameras: Option<SensorCameras>,
    /// The liquid ([`SampleMeta::liquid`]).
    pub liquid: Option<LiquidSummary>,
    /// The container ([`SampleMeta::container`]).
    pub container: Option<ContainerSummary>,
    /// The depth sensor ([`SampleMeta::depth`]).
    pub depth: Option<DepthSummary>,
}

/// The liquid of a [`MetaSummary`] ([`LiquidRecord`]).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
pub struct LiquidSummary {
    /// Library name.
    pub name: Option<String>,
    /// Fill height as a fraction of "full", as written (`inspect` counts samples by it).
    pub fill_fraction: Option<Number>,
    /// "Full" height above the inner bottom, metres.
    pub full_height_m: Option<f64>,
    /// Fill height above the inner bottom, metres ([`LiquidRecord::fill_height_m`]).
    pub fill_height_m: Option<f64>,
    /// World z of the mean free surface, metres ([`LiquidRecord::surface_z_m`]).
    pub surface_z_m: Option<f64>,
}

/// The container of a [`MetaSummary`] ([`ContainerRecord`]).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
pub struct ContainerSummary {
    /// Container kind.
    pub kind: Option<String>,
    /// World z of the inner bottom, metres.
    pub inner_bottom_z_m: Option<f64>,
}

/// The depth sensor of a [`MetaSummary`] ([`DepthRecord`]).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
pub struct DepthSummary {
    /// Fraction of depth pixels with a reading, in [0, 1].
    pub valid_fraction: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::records::sequence::{PushRecord, SequenceOutputs};

    fn camera(width: u32) -> CameraRecord {
        let mut t = [0f32; 16];
        for k in [0, 5, 10, 15] {
            t[k] = 1.0;
        }
        t[3] = 0.25;
        CameraRecord {
            width,
            height: 120,
            fx: 580.5,
            fy: 581.0,
            cx: 79.5,
            cy: 59.5,
            t_world_camera: t,
            model: CameraModel::Pinhole,
        }
    }

    fn meta() -> SampleMeta {
        let optics = OpticsRecord::Clear {
            n: 1.33,
            sigma_a_per_m: [0.1, 0.2, 0.3],
        };
        SampleMeta {
            format_version: FormatVersion,
            liquidsim_version: "0.1.0".into(),
            seed: 1,
            frame: 0,
            scene: "scene.toml".into(),
            cameras: Cameras {
                rgb: camera(160),
                ir: Some(camera(640)),
                projector: Some(ProjectorRecord {
                    t_world_camera: camera(1).t_world_camera,
                    pattern: PatternRecord {
                        seed: 2,
                        dots: 100,
                        dot_sigma_px: 0.8,
                        centre_dot_gain: 1.5,
                        pincushion: 0.01,
                        half_extent: [0.5, 0.4],
                        png: None,
                    },
                }),
            },
            depth: Some(DepthRecord {
                mode: DepthModeName::Ideal,
                profile: "kinect_v1".into(),
                baseline_m: 0.075,
                rgb_offset_m: 0.025,
                disparity_step_px: 0.125,
                z_ref_m: 1.0,
                min_range_m: 0.5,
                max_range_m: 4.0,
                max_row_mismatch_px: 1.0,
                window_px: 9,
                min_correlation: 0.5,
                ir_spp: 1,
                ir_peak_at_1m: 1.0,
                ir_ambient: 0.01,
                ir_noise: false,
                speckle_contrast: 0.0,
                valid_fraction: Some(0.75),
            }),
            liquid: LiquidRecord {
                name: "water".into(),
                n_589nm: 1.333,
                n_830nm: 1.329,
                opaque_ir: false,
                opaque_visible: false,
                viscosity_cst: 1.0,
                density_kg_m3: 998.0,
                surface_tension_n_m: 0.072,
                fill_height_m: 0.05,
                fill_fraction: 0.5,
                full_height_m: 0.08,
                surface_z_m: 0.057,
                visible: optics,
                ir: optics,
            },
            container: ContainerRecord {
                kind: "mug".into(),
                inner_bottom_z_m: 0.007,
                rim_z_m: 0.1,
                inner_radius_m: Some(0.04),
                inner_radius_spread: Some(0.0),
                triangles: 1000,
                source: None,
            },
            labels: BTreeMap::from([("0".into(), "background".into())]),
            files: BTreeMap::from([
                ("rgb.png".into(), Some(CameraName::Rgb)),
                ("depth.exr".into(), Some(CameraName::Ir)),
                ("meta.json".into(), None),
            ]),
            render: RenderRecord {
                spp: 1,
                max_bounces: 4,
                exposure: 1.0,
                noise_read_std: 0.0,
                noise_shot_gain: 0.0,
            },
            backend: None,
            sequence: Some(SequenceSummary {
                frames: 2,
                fps: 30.0,
                outputs: SequenceOutputs::All,
                push: PushRecord {
                    kind: "human".into(),
                    distance_m: 0.01,
                    peak_fraction: None,
                    duration_s: 0.1,
                    back_and_forth: false,
                    direction_deg: 0.0,
                    surface_factor: 1.0,
                },
            }),
        }
    }

    /// The readers' fields are the writer's: a written `meta.json` reads back with its values.
    #[test]
    fn a_written_meta_reads_back_for_each_reader() {
        let text = serde_json::to_string(&super::super::tidy_json(&meta()).unwrap()).unwrap();
        let sensor: SensorMeta = serde_json::from_str(&text).unwrap();
        let cameras = sensor.cameras.as_ref().unwrap();
        let ir = cameras.get("ir").unwrap();
        assert_eq!(ir.width.as_ref().and_then(Number::as_u64), Some(640));
        assert_eq!(ir.fx.as_ref().and_then(Number::as_f64), Some(580.5));
        assert_eq!(ir.cy.as_ref().and_then(Number::as_f64), Some(59.5));
        let pose = ir.t_world_camera.as_ref().unwrap();
        assert_eq!(pose.len(), 16);
        assert_eq!(pose[3].as_f64(), Some(0.25));
        assert!(cameras.get("rgb").is_some() && cameras.get("projector").is_some());
        let range = sensor.depth.as_ref().unwrap();
        assert_eq!(
            range.min_range_m.as_ref().and_then(Number::as_f64),
            Some(0.5)
        );
        assert_eq!(
            range.max_range_m.as_ref().and_then(Number::as_f64),
            Some(4.0)
        );

        let summary: MetaSummary = serde_json::from_str(&text).unwrap();
        let files = summary.files.unwrap();
        assert_eq!(files["rgb.png"].as_deref(), Some("rgb"));
        assert_eq!(files["meta.json"], None);
        let liquid = summary.liquid.unwrap();
        assert_eq!(liquid.name.as_deref(), Some("water"));
        assert_eq!(liquid.fill_fraction.unwrap().to_string(), "0.5");
        assert_eq!(liquid.full_height_m, Some(0.08));
        let container = summary.container.unwrap();
        assert_eq!(container.kind.as_deref(), Some("mug"));
        assert_eq!(container.inner_bottom_z_m, Some(0.007));
        assert_eq!(summary.depth.unwrap().valid_fraction, Some(0.75));
    }
}
