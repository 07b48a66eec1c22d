//! What `export` reads: a liquidsim output folder (a sample, a sequence, or a dataset of either),
//! as a list of frames with their times, cameras and truth. Only the files liquidsim writes are
//! read, each checked as the estimators check a recording (sizes, ranges, rigid poses).

use crate::estimate::sensor_files::{self, Pinhole, MAX_META_BYTES, MAX_TABLE_BYTES};
use crate::records::export::FrameTruthMessage;
use crate::records::meta::{MetaSummary, SensorMeta};
use crate::records::sequence::SequenceTruth;
use anyhow::{bail, Context, Result};
use glam::Mat4;
use image::ColorType;
use std::path::{Path, PathBuf};

/// The kind of output folder (a closed set).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SourceKind {
    /// One rendered sample (`render`, or a still dataset's sample).
    Sample,
    /// A pushed-liquid sequence (`sequence`, or a sequence dataset's sample).
    Sequence,
    /// A dataset: every sample is exported on its own.
    Dataset,
}

/// What a folder is, from the file that only that kind holds.
pub fn identify(src: &Path) -> Result<SourceKind> {
    if !src.is_dir() {
        bail!(
            "{}: not a folder (export reads a sample, a sequence or a dataset folder)",
            src.display()
        );
    }
    Ok(if src.join("dataset.json").is_file() {
        SourceKind::Dataset
    } else if src.join("sequence.json").is_file() {
        SourceKind::Sequence
    } else if src.join("meta.json").is_file() {
        SourceKind::Sample
    } else {
        bail!(
            "{}: not a liquidsim output: no meta.json (a sample), sequence.json (a sequence) or dataset.json (a dataset)",
            src.display()
        )
    })
}

/// The samples of a dataset folder that are complete (a marker and a `meta.json`), by name:
/// `samples/NNNNNN/`. Hidden folders (a sample being written) are left out.
pub fn dataset_samples(dataset: &Path) -> Result<Vec<PathBuf>> {
    let dir = dataset.join("samples");
    let entries = std::fs::read_dir(&dir)
        .with_context(|| format!("{}: cannot list the samples", dir.display()))?;
    let mut samples = Vec::new();
    for entry in entries {
        let entry = entry.with_context(|| format!("{}: cannot list the samples", dir.display()))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let path = entry.path();
        if name.starts_with('.') || !path.is_dir() {
            continue;
        }
        if !name.bytes().all(|b| b.is_ascii_digit()) {
            bail!(
                "{}: not a sample folder of liquidsim's (samples/NNNNNN)",
                path.display()
            );
        }
        if path.join(crate::io::output_dir::MARKER).is_file() && path.join("meta.json").is_file() {
            samples.push(path);
        }
    }
    samples.sort();
    if samples.is_empty() {
        bail!(
            "{}: the dataset holds no complete sample",
            dataset.display()
        );
    }
    Ok(samples)
}

/// A camera of a frame: checked intrinsics and its pose in the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameCamera {
    /// Intrinsics, pixels.
    pub intrinsics: Pinhole,
    /// Camera → world, metres (x right, y down, z forward: an optical frame).
    pub t_world_camera: Mat4,
}

/// One frame to export.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Its folder (`meta.json` and the images).
    pub dir: PathBuf,
    /// Time, seconds from the recording's first frame.
    pub time_s: f64,
    /// The IR (depth) camera; `None` in a scene without a sensor.
    pub ir: Option<FrameCamera>,
    /// The RGB camera.
    pub rgb: FrameCamera,
    /// The sensor's depth range, metres (readings outside it are refused as another unit).
    pub depth_range: [f32; 2],
    /// The truth.
    pub truth: FrameTruthMessage,
}

impl Frame {
    /// Whether the frame holds the sensor's depth (`depth.exr` or `depth_mm.png`, read by
    /// [`sensor_depth`]).
    pub fn has_depth(&self) -> bool {
        self.ir.is_some()
            && (self.file("depth.exr").is_some() || self.file("depth_mm.png").is_some())
    }

    /// `name` in the frame's folder, if it is there.
    pub fn file(&self, name: &str) -> Option<PathBuf> {
        let p = self.dir.join(name);
        p.is_file().then_some(p)
    }
}

/// Latest frame time an export takes, seconds: ROS 2 stamps hold whole seconds in an `i32`.
pub const MAX_TIME_S: f64 = 2_147_483_647.0;

/// The frames of a sample or a sequence folder, in time order.
pub fn frames(src: &Path, kind: SourceKind) -> Result<Vec<Frame>> {
    match kind {
        SourceKind::Sample => Ok(vec![frame(src, 0, 0.0, None)?]),
        SourceKind::Sequence => {
            let path = src.join("sequence.json");
            let seq: SequenceTruth = sensor_files::read_json(&path, MAX_TABLE_BYTES)?;
            if seq.per_frame.is_empty() {
                bail!(
                    "{}: per_frame is empty: a sequence without frames",
                    path.display()
                );
            }
            if !(seq.fps.is_finite() && seq.fps > 0.0) {
                bail!(
                    "{}: fps = {} must be a positive frame rate",
                    path.display(),
                    seq.fps
                );
            }
            let mut out = Vec::with_capacity(seq.per_frame.len());
            let mut last = f64::NEG_INFINITY;
            for (k, truth) in seq.per_frame.iter().enumerate() {
                if truth.frame != k || !(truth.t_s.is_finite() && truth.t_s > last) {
                    bail!(
                        "{}: per_frame[{k}]: frame {} at t_s = {}: frames must be numbered 0, 1, … at increasing times",
                        path.display(),
                        truth.frame,
                        truth.t_s
                    );
                }
                if !(0.0..MAX_TIME_S).contains(&truth.t_s) {
                    bail!(
                        "{}: per_frame[{k}].t_s = {}: frame times must lie in [0, {MAX_TIME_S}) s",
                        path.display(),
                        truth.t_s
                    );
                }
                if !truth
                    .container_offset_m
                    .iter()
                    .all(|v| v.is_finite() && v.abs() <= 10.0)
                    || !truth.surface_variance_m2.is_finite()
                    || !truth.modal_amplitudes_m.iter().all(|a| a.is_finite())
                {
                    bail!(
                        "{}: per_frame[{k}]: container_offset_m, surface_variance_m2 and modal_amplitudes_m must be finite (the offset within 10 m)",
                        path.display()
                    );
                }
                last = truth.t_s;
                let dir = src.join("frames").join(format!("{k:05}"));
                if !dir.join("meta.json").is_file() {
                    bail!("{}: frame {k} is missing (no meta.json)", dir.display());
                }
                out.push(frame(&dir, k as u32, truth.t_s, Some(truth))?);
            }
            Ok(out)
        }
        SourceKind::Dataset => bail!("{}: a dataset is exported sample by sample", src.display()),
    }
}

/// The frame in `dir` at `time_s`, with a sequence's truth of that frame when given.
fn frame(
    dir: &Path,
    index: u32,
    time_s: f64,
    sequence: Option<&crate::records::sequence::FrameTruth>,
) -> Result<Frame> {
    let meta_path = dir.join("meta.json");
    // Read once, parsed as the two readers' records.
    let text = sensor_files::read_text(&meta_path, MAX_META_BYTES)?;
    let parse_error = |e: serde_json::Error| anyhow::anyhow!("{}: {e}", meta_path.display());
    let sensor: SensorMeta = serde_json::from_str(&text).map_err(parse_error)?;
    let summary: MetaSummary = serde_json::from_str(&text).map_err(parse_error)?;
    let camera = |name: &str| -> Result<FrameCamera> {
        let (intrinsics, t_world_camera) =
            sensor_files::camera(sensor.cameras.as_ref(), name, &meta_path)?;
        Ok(FrameCamera {
            intrinsics,
            t_world_camera,
        })
    };
    let has_ir = sensor.cameras.as_ref().is_some_and(|c| c.ir.is_some());
    let ir = has_ir.then(|| camera("ir")).transpose()?;
    let rgb = camera("rgb")?;
    let liquid = summary.liquid.unwrap_or_default();
    let number = |field: &str, v: Option<f64>| -> Result<f64> {
        v.filter(|v| v.is_finite()).with_context(|| {
            format!(
                "{}: liquid.{field} is missing or not a number",
                meta_path.display()
            )
        })
    };
    let truth = FrameTruthMessage {
        format_version: crate::records::FormatVersion,
        frame: index,
        t_s: time_s,
        liquid: liquid.name.clone().unwrap_or_default(),
        fill_height_m: number("fill_height_m", liquid.fill_height_m)?,
        surface_z_m: number("surface_z_m", liquid.surface_z_m)?,
        container_offset_m: sequence.map_or([0.0; 2], |t| t.container_offset_m),
        modal_amplitudes_m: sequence.map_or_else(Vec::new, |t| t.modal_amplitudes_m.clone()),
        surface_variance_m2: sequence.map_or(0.0, |t| t.surface_variance_m2),
    };
    Ok(Frame {
        dir: dir.to_path_buf(),
        time_s,
        ir,
        rgb,
        depth_range: sensor_files::depth_range(&sensor, &meta_path)?,
        truth,
    })
}

/// The sensor depth of `frame` (metres, 0 = no reading) in the IR camera, checked.
pub fn sensor_depth(frame: &Frame) -> Result<Option<Vec<f32>>> {
    let (true, Some(ir)) = (frame.has_depth(), &frame.ir) else {
        return Ok(None);
    };
    sensor_files::read_depth(&frame.dir, &ir.intrinsics, frame.depth_range).map(Some)
}

/// `rgb.png` of `frame` as 8-bit RGB rows, checked against the RGB camera's size.
pub fn rgb_image(frame: &Frame) -> Result<Option<image::RgbImage>> {
    let Some(path) = frame.file("rgb.png") else {
        return Ok(None);
    };
    let img = sensor_files::read_png(
        &path,
        &frame.rgb.intrinsics,
        "cameras.rgb",
        &[ColorType::Rgb8, ColorType::Rgba8],
        "8-bit RGB or RGBA (sRGB)",
    )?;
    Ok(Some(img.into_rgb8()))
}

/// `ir.png` of `frame` (16-bit, 10-bit units), checked against the IR camera's size.
pub fn ir_image(frame: &Frame) -> Result<Option<image::ImageBuffer<image::Luma<u16>, Vec<u16>>>> {
    let (Some(path), Some(ir)) = (frame.file("ir.png"), &frame.ir) else {
        return Ok(None);
    };
    let img = sensor_files::read_png(
        &path,
        &ir.intrinsics,
        "cameras.ir",
        &[ColorType::L16],
        "16-bit grayscale",
    )?;
    Ok(Some(img.into_luma16()))
}

/// `m` (a rigid camera → world or child → parent motion) as translation and unit quaternion.
pub fn translation_rotation(m: &Mat4) -> (glam::DVec3, glam::DQuat) {
    let m = m.as_dmat4();
    (m.w_axis.truncate(), glam::DQuat::from_mat4(&m).normalize())
}
