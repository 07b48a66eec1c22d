//! A sample, or a frame of a sequence, read back as arrays (the Python bindings' `Sample`):
//! every image file of [`crate::pipeline::sample::sample_images`] that the folder holds,
//! decoded and checked against its camera's size in `meta.json`, and `meta.json` itself. An
//! in-memory render becomes the same arrays through [`ImageArray::of`], so a rendered sample
//! and its files read back compare value for value.

use super::source::{self, SourceKind};
use crate::estimate::sensor_files::{self, Pinhole};
use crate::io::formats;
use crate::pipeline::sample::{SampleFile, SampleImage};
use crate::records::meta::CameraName;
use anyhow::{bail, Result};
use image::ColorType;
use std::path::Path;

/// An image's pixels, row-major (`channels` values per pixel, interleaved).
#[derive(Clone, Debug, PartialEq)]
pub enum Pixels {
    /// 8-bit: `rgb.png` (3 channels), `labels.png` and `rgb_labels.png` (class ids).
    U8(Vec<u8>),
    /// 16-bit: `ir.png` (10-bit units × 64), `depth_mm.png` (mm, 0 = no reading).
    U16(Vec<u16>),
    /// float32 metres: `depth.exr`, `depth_gt.exr`, `rgb_depth_gt.exr` (0 = none).
    F32(Vec<f32>),
}

impl Pixels {
    /// The size of the values, bytes.
    pub fn bytes(&self) -> usize {
        match self {
            Pixels::U8(v) => v.len(),
            Pixels::U16(v) => 2 * v.len(),
            Pixels::F32(v) => 4 * v.len(),
        }
    }
}

/// One image of a sample as arrays.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageArray {
    /// Its file name in the sample folder.
    pub name: String,
    /// The camera it belongs to.
    pub camera: CameraName,
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// Values per pixel (3 for RGB, else 1).
    pub channels: u32,
    /// The values.
    pub pixels: Pixels,
}

impl ImageArray {
    /// The arrays of an image as it is written (the RGB pixels copied once into a flat
    /// buffer; the others moved when owned).
    pub fn of(file: SampleFile<'_>) -> ImageArray {
        let (channels, pixels) = match file.image {
            SampleImage::Rgb8(px) => (3, Pixels::U8(bytemuck::cast_slice(&px).to_vec())),
            SampleImage::Gray8(px) => (1, Pixels::U8(px.into_owned())),
            SampleImage::Gray16(px) => (1, Pixels::U16(px.into_owned())),
            SampleImage::Depth(z) => (1, Pixels::F32(z.into_owned())),
        };
        ImageArray {
            name: file.name.to_string(),
            camera: file.camera,
            width: file.width,
            height: file.height,
            channels,
            pixels,
        }
    }
}

/// A sample folder read back.
#[derive(Clone, Debug)]
pub struct StoredSample {
    /// `meta.json` as written.
    pub meta_json: String,
    /// Its images, in [`crate::pipeline::sample::sample_images`]' order.
    pub images: Vec<ImageArray>,
}

/// How a sample file is stored.
#[derive(Clone, Copy)]
enum Stored {
    Rgb8,
    Gray8,
    Gray16,
    Depth,
}

/// Reads the sample (or sequence frame) folder `dir`: `meta.json` and every image file of a
/// sample that is there (a depth-only sequence frame has `depth.exr` alone). A damaged,
/// truncated or wrongly sized file is an error naming it.
pub fn read_sample(dir: &Path) -> Result<StoredSample> {
    let meta_path = dir.join("meta.json");
    if !meta_path.is_file() {
        bail!(
            "{}: not a sample folder (no meta.json; a dataset's samples are in samples/NNNNNN, a sequence's frames in frames/NNNNN)",
            dir.display()
        );
    }
    let Some(frame) = source::frames(dir, SourceKind::Sample)?.pop() else {
        bail!("{}: holds no frame", dir.display());
    };
    let meta_json = sensor_files::read_text(&meta_path, sensor_files::MAX_META_BYTES)?;
    let sensor = frame.ir.is_some();
    // (file, how it is stored, its camera); the plain truth names are the IR camera's when
    // there is a sensor (as `sample_images` writes them).
    let truth_camera = if sensor {
        CameraName::Ir
    } else {
        CameraName::Rgb
    };
    let table = [
        ("rgb.png", Stored::Rgb8, CameraName::Rgb),
        ("depth_gt.exr", Stored::Depth, truth_camera),
        ("labels.png", Stored::Gray8, truth_camera),
        ("rgb_depth_gt.exr", Stored::Depth, CameraName::Rgb),
        ("rgb_labels.png", Stored::Gray8, CameraName::Rgb),
        ("ir.png", Stored::Gray16, CameraName::Ir),
        ("depth.exr", Stored::Depth, CameraName::Ir),
        ("depth_mm.png", Stored::Gray16, CameraName::Ir),
    ];
    let mut images = Vec::new();
    for (name, stored, camera) in table {
        let Some(path) = frame.file(name) else {
            continue;
        };
        let (cam, field) = match (camera, &frame.ir) {
            (CameraName::Ir, Some(ir)) => (ir.intrinsics, "cameras.ir"),
            (CameraName::Ir, None) => bail!(
                "{}: an IR camera's file, but {} has no cameras.ir",
                path.display(),
                meta_path.display()
            ),
            _ => (frame.rgb.intrinsics, "cameras.rgb"),
        };
        let (channels, pixels) = read_image(&path, stored, &cam, field)?;
        images.push(ImageArray {
            name: name.to_string(),
            camera,
            width: cam.width,
            height: cam.height,
            channels,
            pixels,
        });
    }
    Ok(StoredSample { meta_json, images })
}

/// One image file, checked to be `cam`'s size.
fn read_image(path: &Path, stored: Stored, cam: &Pinhole, field: &str) -> Result<(u32, Pixels)> {
    Ok(match stored {
        Stored::Rgb8 => {
            let img =
                sensor_files::read_png(path, cam, field, &[ColorType::Rgb8], "8-bit RGB (sRGB)")?;
            (3, Pixels::U8(img.into_rgb8().into_raw()))
        }
        Stored::Gray8 => {
            let img = sensor_files::read_png(path, cam, field, &[ColorType::L8], "8-bit grey")?;
            (1, Pixels::U8(img.into_luma8().into_raw()))
        }
        Stored::Gray16 => {
            let img = sensor_files::read_png(path, cam, field, &[ColorType::L16], "16-bit grey")?;
            (1, Pixels::U16(img.into_luma16().into_raw()))
        }
        Stored::Depth => {
            let (w, h, z) = formats::read_depth_exr(path)?;
            if (w, h) != (cam.width, cam.height) {
                bail!(
                    "{}: {w}x{h}, but {field} is {}x{}",
                    path.display(),
                    cam.width,
                    cam.height
                );
            }
            if let Some(k) = z.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
                bail!(
                    "{}: pixel ({}, {}) holds {}: depths are finite metres ≥ 0",
                    path.display(),
                    k as u32 % w,
                    k as u32 / w,
                    z[k]
                );
            }
            (1, Pixels::F32(z))
        }
    })
}

/// The lines of a dataset's `manifest.jsonl` (one JSON object per sample), each checked to
/// name its sample by `index` and a `path` of the form `samples/NNNNNN` inside the dataset.
/// Lines are returned as they are written, in order.
pub fn read_manifest(dataset: &Path) -> Result<Vec<serde_json::Map<String, serde_json::Value>>> {
    use anyhow::Context;
    if !dataset.is_dir() {
        bail!("{}: not a folder", dataset.display());
    }
    let path = dataset.join("manifest.jsonl");
    if !path.is_file() {
        bail!(
            "{}: not a dataset folder (no manifest.jsonl; a shard's folder needs `liquidsim dataset merge` first)",
            dataset.display()
        );
    }
    let text = sensor_files::read_text(&path, sensor_files::MAX_TABLE_BYTES)?;
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let at = || format!("{}:{}", path.display(), k + 1);
        let v: serde_json::Map<String, serde_json::Value> =
            serde_json::from_str(line).with_context(|| format!("{}: not a JSON object", at()))?;
        if v.get("index").and_then(serde_json::Value::as_u64).is_none() {
            bail!("{}: no \"index\" (a whole number)", at());
        }
        let ok = v
            .get("path")
            .and_then(serde_json::Value::as_str)
            .is_some_and(|p| {
                p.strip_prefix("samples/")
                    .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
            });
        if !ok {
            bail!("{}: \"path\" must be samples/NNNNNN", at());
        }
        out.push(v);
    }
    if out.is_empty() {
        bail!("{}: lists no samples", path.display());
    }
    Ok(out)
}
