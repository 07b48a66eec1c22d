//! One RGB-D view as a real sensor would give it: `rgb.png`, `depth.exr` (or `depth_mm.png`) and the
//! cameras of `meta.json` (intrinsics and `T_world_camera`). Nothing else of `meta.json` is read:
//! the liquid, the container and the fill height in it are ground truth.

use crate::dataset::formats::read_depth_exr;
use anyhow::{bail, Context, Result};
use glam::{Mat4, Vec3};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The cameras' model: a pinhole in the OpenCV convention (shared with the renderer).
pub use crate::sensor::camera::Intrinsics as Pinhole;

/// One RGB-D view.
#[derive(Clone, Debug)]
pub struct View {
    /// The sample folder it was read from.
    pub dir: PathBuf,
    /// Sensor depth (m along the IR camera's axis; 0 = no reading), row-major.
    pub depth: Vec<f32>,
    /// The depth (IR) camera.
    pub depth_camera: Pinhole,
    /// Grayscale of `rgb.png` (0–1, OpenCV weights 0.299 R + 0.587 G + 0.114 B on the sRGB values).
    pub gray: Vec<f32>,
    /// The RGB camera.
    pub rgb_camera: Pinhole,
    /// Maps depth-camera coordinates to RGB-camera coordinates.
    pub rgb_from_depth: Mat4,
    /// The depth camera's pose, when the recording has one (used only by `eval` to calibrate).
    pub world_from_depth: Mat4,
    /// Midpoint of the projector–camera baseline in the depth camera's frame (m): the apex of
    /// the symmetric triangulation of paper 1's Fig. 3 (α = β). The depth camera's origin when
    /// the recording does not give the projector.
    pub baseline_midpoint: Vec3,
}

impl View {
    /// The RGB camera's centre in the depth camera's frame (m).
    pub fn rgb_eye(&self) -> Vec3 {
        self.rgb_from_depth.inverse().transform_point3(Vec3::ZERO)
    }
}

/// Reads the view in the sample folder `dir`.
pub fn read_view(dir: &Path) -> Result<View> {
    let meta_path = dir.join("meta.json");
    let text = std::fs::read_to_string(&meta_path)
        .with_context(|| format!("{}: cannot read", meta_path.display()))?;
    let meta: Value = serde_json::from_str(&text)
        .with_context(|| format!("{}: not valid JSON", meta_path.display()))?;
    let cameras = &meta["cameras"];
    let (depth_camera, world_from_depth) = camera(cameras, "ir", &meta_path)
        .with_context(|| format!("{}: this sample has no usable depth camera", dir.display()))?;
    let (rgb_camera, world_from_rgb) = camera(cameras, "rgb", &meta_path)?;

    let depth = read_depth(dir, &depth_camera)?;

    let rgb_path = dir.join("rgb.png");
    let rgb = image::open(&rgb_path)
        .with_context(|| format!("{}: cannot read", rgb_path.display()))?
        .into_rgb8();
    check_size(&rgb_path, rgb.dimensions(), &rgb_camera, "cameras.rgb")?;
    let gray = rgb
        .pixels()
        .map(|p| (0.299 * p.0[0] as f32 + 0.587 * p.0[1] as f32 + 0.114 * p.0[2] as f32) / 255.0)
        .collect();

    let baseline_midpoint = match camera_pose(cameras, "projector", &meta_path)? {
        Some(world_from_projector) => {
            let p = world_from_depth
                .inverse()
                .transform_point3(world_from_projector.transform_point3(Vec3::ZERO));
            0.5 * p
        }
        None => Vec3::ZERO,
    };
    Ok(View {
        baseline_midpoint,
        dir: dir.to_path_buf(),
        depth,
        depth_camera,
        gray,
        rgb_camera,
        rgb_from_depth: world_from_rgb.inverse() * world_from_depth,
        world_from_depth,
    })
}

/// The sensor depth of the sample folder `dir`: `depth.exr` (metres), or else `depth_mm.png`
/// (16-bit millimetres), checked against the depth camera's size and for finite, non-negative
/// values.
pub(crate) fn read_depth(dir: &Path, cam: &Pinhole) -> Result<Vec<f32>> {
    let depth_path = dir.join("depth.exr");
    let depth = if depth_path.exists() {
        let (w, h, z) = read_depth_exr(&depth_path)?;
        check_size(&depth_path, (w, h), cam, "cameras.ir")?;
        z
    } else {
        let mm_path = dir.join("depth_mm.png");
        let img = image::open(&mm_path)
            .with_context(|| {
                format!(
                    "{}: no depth.exr and no readable depth_mm.png",
                    dir.display()
                )
            })?
            .into_luma16();
        check_size(&mm_path, img.dimensions(), cam, "cameras.ir")?;
        img.pixels().map(|p| p.0[0] as f32 * 1e-3).collect()
    };
    if depth.iter().any(|z| !z.is_finite() || *z < 0.0) {
        bail!(
            "{}: depth values must be finite and ≥ 0",
            depth_path.display()
        );
    }
    Ok(depth)
}

fn check_size(path: &Path, got: (u32, u32), cam: &Pinhole, field: &str) -> Result<()> {
    if got != (cam.width, cam.height) {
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

pub(crate) fn camera(cameras: &Value, name: &str, meta: &Path) -> Result<(Pinhole, Mat4)> {
    let c = &cameras[name];
    if c.is_null() {
        bail!("{}: no cameras.{name}", meta.display());
    }
    let num = |field: &str| -> Result<f64> {
        c[field].as_f64().with_context(|| {
            format!(
                "{}: cameras.{name}.{field} is missing or not a number",
                meta.display()
            )
        })
    };
    let cam = Pinhole {
        width: num("width")? as u32,
        height: num("height")? as u32,
        fx: num("fx")? as f32,
        fy: num("fy")? as f32,
        cx: num("cx")? as f32,
        cy: num("cy")? as f32,
    };
    if cam.width == 0 || cam.height == 0 || !(cam.fx > 0.0 && cam.fy > 0.0) {
        bail!(
            "{}: cameras.{name} needs a positive size and focal length",
            meta.display()
        );
    }
    let pose = camera_pose(cameras, name, meta)?.with_context(|| {
        format!(
            "{}: cameras.{name}.T_world_camera is missing",
            meta.display()
        )
    })?;
    Ok((cam, pose))
}

/// `cameras.NAME.T_world_camera`, if the camera is there.
fn camera_pose(cameras: &Value, name: &str, meta: &Path) -> Result<Option<Mat4>> {
    let c = &cameras[name];
    if c.is_null() {
        return Ok(None);
    }
    let t = c["T_world_camera"]
        .as_array()
        .filter(|a| a.len() == 16)
        .with_context(|| {
            format!(
                "{}: cameras.{name}.T_world_camera must be 16 numbers",
                meta.display()
            )
        })?;
    let mut m = [0f32; 16];
    for (k, v) in t.iter().enumerate() {
        m[k] = v.as_f64().with_context(|| {
            format!(
                "{}: cameras.{name}.T_world_camera[{k}] is not a number",
                meta.display()
            )
        })? as f32;
    }
    // Row-major in the file; glam is column-major.
    Ok(Some(Mat4::from_cols_array(&m).transpose()))
}

/// The sample folders of a run: `path` itself when it is a sample (has `meta.json`), run `run`
/// of the dataset at `path` (grouped by the manifest's `run`), or the sample folders directly
/// inside `path` (or inside `path/samples`), sorted by name.
pub fn run_dirs(path: &Path, run: Option<u64>) -> Result<Vec<PathBuf>> {
    if !path.is_dir() {
        bail!("{}: not a folder", path.display());
    }
    let manifest = path.join("manifest.jsonl");
    if let Some(run) = run {
        let text = std::fs::read_to_string(&manifest).with_context(|| {
            format!(
                "{}: --run needs a dataset folder with manifest.jsonl",
                path.display()
            )
        })?;
        let mut dirs = Vec::new();
        for (k, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let v: Value = serde_json::from_str(line)
                .with_context(|| format!("{}:{}: not valid JSON", manifest.display(), k + 1))?;
            if v["run"].as_u64() == Some(run) {
                let rel = v["path"]
                    .as_str()
                    .with_context(|| format!("{}:{}: no \"path\"", manifest.display(), k + 1))?;
                dirs.push(path.join(rel));
            }
        }
        if dirs.is_empty() {
            bail!("{}: the manifest has no run {run}", manifest.display());
        }
        return Ok(dirs);
    }
    if path.join("meta.json").exists() {
        return Ok(vec![path.to_path_buf()]);
    }
    if manifest.exists() {
        bail!(
            "{}: this is a dataset; pick a run with --run N (or evaluate all with `liquidsim eval fill`)",
            path.display()
        );
    }
    let mut dirs = Vec::new();
    for base in [path.to_path_buf(), path.join("samples")] {
        if let Ok(rd) = std::fs::read_dir(&base) {
            for e in rd.flatten() {
                if e.path().join("meta.json").exists() {
                    dirs.push(e.path());
                }
            }
        }
    }
    dirs.sort();
    if dirs.is_empty() {
        bail!(
            "{}: no sample folders (with meta.json) in it",
            path.display()
        );
    }
    Ok(dirs)
}
