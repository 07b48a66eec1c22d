//! A recording's sensor files, read defensively: every size that drives an allocation is checked
//! against a stated limit before the allocation (PNG and EXR headers are read first), images must
//! have the format and bit depth liquidsim writes, cameras must be plausible pinholes with rigid
//! poses, and depth must be metres inside the sensor's range. Each error names the file, the field
//! and the problem: an estimator must never turn garbage into a confident number.

use crate::records::meta::{SensorCameras, SensorMeta};
use anyhow::{bail, Context, Result};
use glam::{Mat3, Mat4};
use image::{ColorType, ImageDecoder};
use serde::de::DeserializeOwned;
use serde_json::Number;
use std::path::Path;

/// The cameras' model: a pinhole in the OpenCV convention (shared with the renderer).
pub use crate::sensor::camera::Intrinsics as Pinhole;

/// Largest image accepted, pixels: 8192², the renderer's own limit (268 MB of f32 depth).
pub const MAX_IMAGE_PIXELS: u64 = 8192 * 8192;
/// Largest `meta.json` read, bytes (liquidsim writes about 4 KB).
pub const MAX_META_BYTES: u64 = 1 << 20;
/// Largest `model.json`, `manifest.jsonl` or `sequence.json` read, bytes (a viscosity model of
/// 360 trainings is about 2 MB; a 10 000-sample manifest about 5 MB; `sequence.json` grows by
/// about 250 bytes a frame).
pub const MAX_TABLE_BYTES: u64 = 256 << 20;
/// Most channels of a `depth.exr` read (liquidsim writes `Z` alone; a Z-buffer export may add
/// a few).
pub const MAX_EXR_CHANNELS: usize = 4;
/// Tolerance of a rigid pose: entries of RᵀR − I, det R − 1 and the last row's deviation from
/// 0 0 0 1. A pose written as f32 is exact to ~1e-7; one typed with four decimals to ~1e-4.
pub const POSE_TOLERANCE: f32 = 1e-3;
/// Farthest camera from the world origin, metres (f32 poses lose millimetres beyond).
pub const MAX_CAMERA_DISTANCE_M: f32 = 1000.0;
/// Field of view accepted along each image axis, degrees: narrower is a telescope, wider is not
/// a pinhole (a Kinect's depth camera sees 58° x 45°).
pub const FOV_RANGE_DEG: [f32; 2] = [0.5, 170.0];
/// Depth range assumed when `meta.json` gives none (`depth.min_range_m`, `depth.max_range_m`),
/// metres: wide enough for any structured-light or time-of-flight camera, narrow enough to catch
/// millimetres or centimetres written as metres.
pub const DEFAULT_DEPTH_RANGE_M: [f32; 2] = [0.1, 20.0];
/// Slack on the depth range, relative: depth_mm.png rounds to 1 mm, EXR stores f32.
const RANGE_SLACK: f32 = 0.005;

/// Reads the text file `path`, refusing files over `max_bytes` (devices and pipes included:
/// nothing beyond the limit is read).
pub fn read_text(path: &Path, max_bytes: u64) -> Result<String> {
    use crate::input::{read_text_limited, ReadError};
    read_text_limited(path, max_bytes).map_err(|e| match e {
        ReadError::TooLarge { .. } => anyhow::anyhow!(
            "{}: larger than {max_bytes} bytes, not a file liquidsim writes",
            path.display()
        ),
        e => anyhow::anyhow!("{}: {e}", path.display()),
    })
}

/// Reads the JSON file `path` (at most `max_bytes`) as the record `T` (one of the readers' types
/// of [`crate::records`]): text that is no JSON is "not valid JSON"; JSON whose fields have
/// other types than the record's is named with the serde error (field type, line, column).
pub fn read_json<T: DeserializeOwned>(path: &Path, max_bytes: u64) -> Result<T> {
    let text = read_text(path, max_bytes)?;
    serde_json::from_str(&text).with_context(|| {
        format!(
            "{}: {}",
            path.display(),
            what_is_wrong(&text).unwrap_or("not valid JSON")
        )
    })
}

/// Why `text` did not read as a record, when it is valid JSON: its fields are not of the
/// record's types (`None`: it is not valid JSON).
fn what_is_wrong(text: &str) -> Option<&'static str> {
    serde_json::from_str::<serde::de::IgnoredAny>(text)
        .is_ok()
        .then_some("a field is not of the type liquidsim writes")
}

/// A number as written, or `null` when absent (for messages).
fn shown(v: Option<&Number>) -> String {
    v.map_or_else(|| "null".to_string(), Number::to_string)
}

/// `cameras.NAME` of a `meta.json` (read from `meta`): checked intrinsics and a rigid pose.
pub fn camera(cameras: Option<&SensorCameras>, name: &str, meta: &Path) -> Result<(Pinhole, Mat4)> {
    let Some(c) = cameras.and_then(|c| c.get(name)) else {
        bail!("{}: no cameras.{name}", meta.display());
    };
    let field = |f: &str| format!("{}: cameras.{name}.{f}", meta.display());
    let num = |f: &str, v: Option<&Number>| -> Result<f32> {
        let x = v
            .and_then(Number::as_f64)
            .with_context(|| format!("{} is missing or not a number", field(f)))?
            as f32;
        if !x.is_finite() {
            bail!("{} = {} is not a finite f32", field(f), shown(v));
        }
        Ok(x)
    };
    let side = |f: &str, v: Option<&Number>| -> Result<u32> {
        v.and_then(Number::as_u64)
            .filter(|v| (1..=u64::from(u16::MAX)).contains(v))
            .map(|v| v as u32)
            .with_context(|| {
                format!(
                    "{} must be a whole number of pixels in [1, 65535], got {}",
                    field(f),
                    shown(v)
                )
            })
    };
    let cam = Pinhole {
        width: side("width", c.width.as_ref())?,
        height: side("height", c.height.as_ref())?,
        fx: num("fx", c.fx.as_ref())?,
        fy: num("fy", c.fy.as_ref())?,
        cx: num("cx", c.cx.as_ref())?,
        cy: num("cy", c.cy.as_ref())?,
    };
    let pixels = u64::from(cam.width) * u64::from(cam.height);
    if pixels > MAX_IMAGE_PIXELS {
        bail!(
            "{}x{}: {} is {pixels} pixels, at most {MAX_IMAGE_PIXELS} (8192x8192) are read",
            field("width"),
            cam.width,
            cam.height
        );
    }
    for (f, focal, size) in [("fx", cam.fx, cam.width), ("fy", cam.fy, cam.height)] {
        let fov = 2.0 * (0.5 * size as f32 / focal).atan().to_degrees();
        if !(focal > 0.0 && (FOV_RANGE_DEG[0]..=FOV_RANGE_DEG[1]).contains(&fov)) {
            bail!(
                "{} = {focal} px with an image {size} px across gives a field of view of {fov:.2}°, outside [{}, {}]°",
                field(f),
                FOV_RANGE_DEG[0],
                FOV_RANGE_DEG[1]
            );
        }
    }
    for (f, p, size) in [("cx", cam.cx, cam.width), ("cy", cam.cy, cam.height)] {
        if !(0.0..=size as f32).contains(&p) {
            bail!(
                "{} = {p} px: the principal point must lie in the image [0, {size}]",
                field(f)
            );
        }
    }
    let pose = camera_pose(cameras, name, meta)?
        .with_context(|| format!("{} is missing", field("T_world_camera")))?;
    Ok((cam, pose))
}

/// `cameras.NAME.T_world_camera`, if the camera is there: 16 numbers, row-major, a rigid motion
/// (finite, rotation orthonormal with det +1, last row 0 0 0 1, within [`POSE_TOLERANCE`]).
pub fn camera_pose(
    cameras: Option<&SensorCameras>,
    name: &str,
    meta: &Path,
) -> Result<Option<Mat4>> {
    let Some(c) = cameras.and_then(|c| c.get(name)) else {
        return Ok(None);
    };
    let field = format!("{}: cameras.{name}.T_world_camera", meta.display());
    let t = c
        .t_world_camera
        .as_ref()
        .filter(|a| a.len() == 16)
        .with_context(|| format!("{field} must be 16 numbers"))?;
    let mut m = [0f32; 16];
    for (k, v) in t.iter().enumerate() {
        m[k] = v
            .as_f64()
            .with_context(|| format!("{field}[{k}] is not a number"))? as f32;
        if !m[k].is_finite() {
            bail!("{field}[{k}] = {v} is not a finite f32");
        }
    }
    check_rigid(&m).with_context(|| format!("{field} is not a camera pose"))?;
    // Row-major in the file; glam is column-major.
    Ok(Some(Mat4::from_cols_array(&m).transpose()))
}

/// Checks that the row-major 4x4 `m` is a rigid motion (see [`camera_pose`]).
fn check_rigid(m: &[f32; 16]) -> Result<()> {
    let last = [m[12], m[13], m[14], m[15]];
    let want = [0.0, 0.0, 0.0, 1.0];
    if last
        .iter()
        .zip(want)
        .any(|(a, b)| (a - b).abs() > POSE_TOLERANCE)
    {
        bail!("its last row must be 0 0 0 1, got {last:?}");
    }
    // Column-major for glam: column j holds row-major entries m[j], m[4 + j], m[8 + j].
    let r = Mat3::from_cols_array(&[m[0], m[4], m[8], m[1], m[5], m[9], m[2], m[6], m[10]]);
    let e = r.transpose() * r - Mat3::IDENTITY;
    let off = e.to_cols_array().iter().fold(0f32, |a, v| a.max(v.abs()));
    if off > POSE_TOLERANCE {
        bail!("its rotation is not orthonormal: |RᵀR − I| reaches {off:.3e} (at most {POSE_TOLERANCE:e})");
    }
    let det = r.determinant();
    if (det - 1.0).abs() > POSE_TOLERANCE {
        bail!("its rotation has det {det:.4}, not +1 (a reflection)");
    }
    let t = glam::Vec3::new(m[3], m[7], m[11]);
    if t.length() > MAX_CAMERA_DISTANCE_M {
        bail!(
            "its camera lies {:.0} m from the origin, at most {MAX_CAMERA_DISTANCE_M} m",
            t.length()
        );
    }
    Ok(())
}

/// The sensor's depth range `[min, max]` from `meta.json`'s `depth.min_range_m` and
/// `depth.max_range_m`, or [`DEFAULT_DEPTH_RANGE_M`] when it gives none.
pub fn depth_range(meta_json: &SensorMeta, meta: &Path) -> Result<[f32; 2]> {
    let d = meta_json.depth.as_ref();
    let (lo, hi) = (
        d.and_then(|d| d.min_range_m.as_ref()),
        d.and_then(|d| d.max_range_m.as_ref()),
    );
    if lo.is_none() && hi.is_none() {
        return Ok(DEFAULT_DEPTH_RANGE_M);
    }
    match (lo.and_then(Number::as_f64), hi.and_then(Number::as_f64)) {
        (Some(lo), Some(hi)) if lo > 0.0 && hi > lo && hi <= 1000.0 => Ok([lo as f32, hi as f32]),
        _ => bail!(
            "{}: depth.min_range_m = {} and depth.max_range_m = {} must satisfy 0 < min < max ≤ 1000 m",
            meta.display(),
            shown(lo),
            shown(hi)
        ),
    }
}

/// "16-bit RGB" and the like.
fn describe(ct: ColorType) -> String {
    let channels = ct.channel_count().max(1);
    let kind = match channels {
        1 => "grayscale",
        2 => "grayscale with alpha",
        3 => "RGB",
        _ => "RGBA",
    };
    let float = matches!(ct, ColorType::Rgb32F | ColorType::Rgba32F);
    format!(
        "{}-bit{} {kind}",
        8 * u32::from(ct.bytes_per_pixel()) / u32::from(channels),
        if float { " float" } else { "" }
    )
}

fn check_size(path: &Path, got: (u64, u64), cam: &Pinhole, field: &str) -> Result<()> {
    if got != (u64::from(cam.width), u64::from(cam.height)) {
        bail!(
            "{}: image is {}x{} but meta.json {field} says {}x{}",
            path.display(),
            got.0,
            got.1,
            cam.width,
            cam.height
        );
    }
    Ok(())
}

/// Decodes the PNG `path` once its header says it is `cam`'s size (camera `field` of
/// `meta.json`) and one of the colour types `allowed` (`want` says which in words).
pub fn read_png(
    path: &Path,
    cam: &Pinhole,
    field: &str,
    allowed: &[ColorType],
    want: &str,
) -> Result<image::DynamicImage> {
    let reader = image::ImageReader::open(path)
        .with_context(|| format!("{}: cannot read", path.display()))?
        .with_guessed_format()
        .with_context(|| format!("{}: cannot read", path.display()))?;
    if reader.format() != Some(image::ImageFormat::Png) {
        bail!("{}: not a PNG file", path.display());
    }
    let decoder = reader
        .into_decoder()
        .with_context(|| format!("{}: not a readable PNG", path.display()))?;
    let (w, h) = decoder.dimensions();
    check_size(path, (w.into(), h.into()), cam, field)?;
    let ct = decoder.color_type();
    if !allowed.contains(&ct) {
        bail!(
            "{}: must be {want}, but it is {}",
            path.display(),
            describe(ct)
        );
    }
    image::DynamicImage::from_decoder(decoder)
        .with_context(|| format!("{}: damaged PNG", path.display()))
}

/// `rgb.png`'s grayscale (0–1, OpenCV weights 0.299 R + 0.587 G + 0.114 B on the sRGB values):
/// 8-bit RGB or RGBA, as liquidsim writes it, of `cam`'s size.
pub fn read_rgb_gray(path: &Path, cam: &Pinhole) -> Result<Vec<f32>> {
    let rgb = read_png(
        path,
        cam,
        "cameras.rgb",
        &[ColorType::Rgb8, ColorType::Rgba8],
        "8-bit RGB or RGBA (sRGB)",
    )?
    .into_rgb8();
    Ok(rgb
        .pixels()
        .map(|p| (0.299 * p.0[0] as f32 + 0.587 * p.0[1] as f32 + 0.114 * p.0[2] as f32) / 255.0)
        .collect())
}

/// The sensor depth of the sample folder `dir` (metres along the camera axis, 0 = no reading):
/// `depth.exr` (float channel `Z`, metres), or else `depth_mm.png` (16-bit grayscale,
/// millimetres), of `cam`'s size, every reading finite and inside `range` (metres, with 0.5 %
/// slack: a reading outside the sensor's range means another unit).
pub fn read_depth(dir: &Path, cam: &Pinhole, range: [f32; 2]) -> Result<Vec<f32>> {
    let exr_path = dir.join("depth.exr");
    let mm_path = dir.join("depth_mm.png");
    let (path, depth) = if exr_path.exists() {
        (exr_path.clone(), read_exr_depth(&exr_path, cam)?)
    } else if mm_path.exists() {
        let img = read_png(
            &mm_path,
            cam,
            "cameras.ir",
            &[ColorType::L16],
            "16-bit grayscale millimetres",
        )?
        .into_luma16();
        (
            mm_path,
            img.pixels().map(|p| p.0[0] as f32 * 1e-3).collect(),
        )
    } else {
        bail!("{}: no depth.exr and no depth_mm.png", dir.display());
    };
    check_depth_values(&path, &depth, cam.width as usize, range)?;
    Ok(depth)
}

/// `depth.exr`'s channel `Z`, its header checked before the pixels are read.
fn read_exr_depth(path: &Path, cam: &Pinhole) -> Result<Vec<f32>> {
    let meta = exr::meta::MetaData::read_from_file(path, false)
        .with_context(|| format!("{}: not a readable EXR file", path.display()))?;
    let Some(header) = meta.headers.first() else {
        bail!("{}: an EXR file without a layer", path.display());
    };
    let size = header.layer_size;
    check_size(path, (size.0 as u64, size.1 as u64), cam, "cameras.ir")?;
    if header.deep {
        bail!("{}: deep EXR data, not a depth image", path.display());
    }
    // Every channel is decoded: a file of many would allocate many images.
    let channels = header.channels.list.len();
    if channels > MAX_EXR_CHANNELS {
        bail!(
            "{}: {channels} channels, at most {MAX_EXR_CHANNELS} are read (liquidsim writes Z alone)",
            path.display()
        );
    }
    let Some(z) = header.channels.list.iter().find(|c| c.name.eq("Z")) else {
        bail!(
            "{}: no channel Z (sensor depth, float metres)",
            path.display()
        );
    };
    if z.sample_type == exr::meta::attribute::SampleType::U32 {
        bail!(
            "{}: channel Z holds 32-bit integers, not float metres",
            path.display()
        );
    }
    let (w, h, values) = crate::io::formats::read_depth_exr(path)
        .with_context(|| format!("{}: damaged EXR", path.display()))?;
    check_size(path, (w.into(), h.into()), cam, "cameras.ir")?;
    Ok(values)
}

/// Every reading finite and 0 (none) or inside `range` (with [`RANGE_SLACK`]).
fn check_depth_values(path: &Path, depth: &[f32], width: usize, range: [f32; 2]) -> Result<()> {
    let (lo, hi) = (
        range[0] * (1.0 - RANGE_SLACK),
        range[1] * (1.0 + RANGE_SLACK),
    );
    let at = |i: usize| (i % width.max(1), i / width.max(1));
    if let Some(i) = depth.iter().position(|z| !z.is_finite()) {
        let count = depth.iter().filter(|z| !z.is_finite()).count();
        bail!(
            "{}: {count} depth readings are not finite (the first at pixel {:?}: {})",
            path.display(),
            at(i),
            depth[i]
        );
    }
    let bad = |z: f32| !(z == 0.0 || (lo..=hi).contains(&z));
    if let Some(i) = depth.iter().position(|z| bad(*z)) {
        let count = depth.iter().filter(|z| bad(**z)).count();
        bail!(
            "{}: {count} depth readings lie outside the sensor's range {}–{} m (the first, pixel ({}, {}), reads {}): the wrong unit, or not sensor depth",
            path.display(),
            range[0],
            range[1],
            i % width.max(1),
            i / width.max(1),
            depth[i]
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(rows: [[f32; 4]; 4]) -> [f32; 16] {
        let mut m = [0.0; 16];
        for (r, row) in rows.iter().enumerate() {
            m[4 * r..4 * r + 4].copy_from_slice(row);
        }
        m
    }

    #[test]
    fn a_meta_json_of_other_types_names_the_field_or_the_syntax() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("meta.json");
        let read = |text: &str| {
            std::fs::write(&p, text).unwrap();
            read_json::<SensorMeta>(&p, MAX_META_BYTES)
        };
        let e = format!("{:#}", read("{\"cameras\": ").unwrap_err());
        assert!(e.contains("meta.json: not valid JSON"), "{e}");
        let e = format!(
            "{:#}",
            read(r#"{"cameras": {"ir": {"fx": "580"}}}"#).unwrap_err()
        );
        assert!(
            e.contains("meta.json: a field is not of the type liquidsim writes")
                && e.contains("line 1 column"),
            "{e}"
        );
        // Absent and null fields read, for the checks to name them.
        let meta = read(r#"{"cameras": {"ir": {"fx": null}}, "depth": null}"#).unwrap();
        let e = format!("{:#}", camera(meta.cameras.as_ref(), "ir", &p).unwrap_err());
        assert!(
            e.contains("cameras.ir.width must be a whole number of pixels in [1, 65535], got null"),
            "{e}"
        );
        assert_eq!(depth_range(&meta, &p).unwrap(), DEFAULT_DEPTH_RANGE_M);
        let e = format!("{:#}", camera(None, "rgb", &p).unwrap_err());
        assert!(e.contains("no cameras.rgb"), "{e}");
    }

    #[test]
    fn a_pose_must_be_a_rigid_motion() {
        let (c, s) = (0.6f32, 0.8f32); // a rotation by atan2(0.8, 0.6) about z
        let good = pose([
            [c, -s, 0.0, 0.1],
            [s, c, 0.0, -0.3],
            [0.0, 0.0, 1.0, 0.5],
            [0.0, 0.0, 0.0, 1.0],
        ]);
        assert!(check_rigid(&good).is_ok());
        let err = |m: &[f32; 16]| format!("{:#}", check_rigid(m).unwrap_err());
        assert!(err(&[0.0; 16]).contains("last row must be 0 0 0 1"));
        let mut scaled = good;
        for k in [0, 1, 4, 5] {
            scaled[k] *= 2.0; // RᵀR − I reaches 3 in x and y
        }
        assert!(err(&scaled).contains("not orthonormal"), "{}", err(&scaled));
        let mut mirror = good;
        mirror[10] = -1.0; // det −1
        assert!(err(&mirror).contains("det -1.0000"), "{}", err(&mirror));
        let mut far = good;
        far[3] = 2000.0;
        assert!(
            err(&far).contains("2000 m from the origin"),
            "{}",
            err(&far)
        );
    }

    #[test]
    fn depth_outside_the_sensors_range_is_the_wrong_unit() {
        let p = Path::new("d/depth_mm.png");
        // 0.5–4 m (Kinect): 0 and readings in range pass, 1 mm slack at the ends.
        assert!(check_depth_values(p, &[0.0, 0.4980, 0.85, 4.0], 2, [0.5, 4.0]).is_ok());
        // Metres written where millimetres belong: 0.85 m reads 0.85 mm.
        let e = check_depth_values(p, &[0.0, 0.85e-3, 0.85e-3, 0.0], 2, [0.5, 4.0]).unwrap_err();
        let e = format!("{e:#}");
        assert!(
            e.contains("2 depth readings") && e.contains("pixel (1, 0)"),
            "{e}"
        );
        let e = check_depth_values(p, &[0.85, f32::NAN, 0.85, f32::INFINITY], 2, [0.5, 4.0]);
        let e = format!("{:#}", e.unwrap_err());
        assert!(
            e.contains("2 depth readings are not finite (the first at pixel (1, 0): NaN)"),
            "{e}"
        );
    }

    #[test]
    fn an_exr_of_many_channels_is_refused_before_it_is_decoded() {
        use exr::prelude::*;
        let dir = tempfile::tempdir().unwrap();
        let (w, h) = (8usize, 6usize);
        let channels: Vec<AnyChannel<FlatSamples>> = ["A", "B", "G", "R", "Z"]
            .iter()
            .map(|n| AnyChannel::new(*n, FlatSamples::F32(vec![0.7; w * h])))
            .collect();
        let layer = Layer::new(
            (w, h),
            LayerAttributes::named("depth"),
            Encoding::UNCOMPRESSED,
            AnyChannels::sort(channels.into_iter().collect()),
        );
        Image::from_layer(layer)
            .write()
            .to_file(dir.path().join("depth.exr"))
            .unwrap();
        let cam = Pinhole {
            width: w as u32,
            height: h as u32,
            fx: 8.0,
            fy: 8.0,
            cx: 3.5,
            cy: 2.5,
        };
        let e = format!(
            "{:#}",
            read_depth(dir.path(), &cam, [0.5, 4.0]).unwrap_err()
        );
        assert!(e.contains("depth.exr: 5 channels, at most 4"), "{e}");
    }

    #[test]
    fn oversized_text_files_are_refused_without_reading_them_whole() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("meta.json");
        std::fs::write(&p, vec![b' '; 2000]).unwrap();
        let e = format!("{:#}", read_text(&p, 1000).unwrap_err());
        assert!(e.contains("meta.json") && e.contains("larger than 1000 bytes"));
        // The zero device never ends: only the limit is read.
        let e = format!(
            "{:#}",
            read_text(Path::new("/dev/zero"), 1 << 16).unwrap_err()
        );
        assert!(e.contains("larger than 65536 bytes"), "{e}");
    }
}
