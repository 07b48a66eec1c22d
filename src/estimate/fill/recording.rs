//! One RGB-D view as a real sensor would give it: `rgb.png`, `depth.exr` (or `depth_mm.png`), the
//! cameras of `meta.json` (intrinsics and `T_world_camera`) and the sensor's depth range
//! (`depth.min_range_m`, `depth.max_range_m`). Nothing else of `meta.json` is read: the liquid,
//! the container and the fill height in it are ground truth. Every file is checked before it is
//! used ([`crate::estimate::sensor_files`]): a broken view is an error naming the file.

use crate::estimate::sensor_files::{
    camera, camera_pose, depth_range, read_depth, read_json, read_rgb_gray, read_text,
    MAX_META_BYTES, MAX_TABLE_BYTES,
};
use crate::records::{dataset::ManifestEntry, meta::SensorMeta};
use anyhow::{bail, Context, Result};
use glam::{Mat4, Vec3};
use std::path::{Path, PathBuf};

pub use crate::estimate::sensor_files::Pinhole;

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

/// Reads the view in the sample folder `dir` (every file checked: see [`crate::estimate::sensor_files`]).
pub fn read_view(dir: &Path) -> Result<View> {
    let meta_path = dir.join("meta.json");
    let meta: SensorMeta = read_json(&meta_path, MAX_META_BYTES)?;
    let cameras = meta.cameras.as_ref();
    let (depth_camera, world_from_depth) = camera(cameras, "ir", &meta_path)
        .with_context(|| format!("{}: this sample has no usable depth camera", dir.display()))?;
    let (rgb_camera, world_from_rgb) = camera(cameras, "rgb", &meta_path)?;
    let range = depth_range(&meta, &meta_path)?;

    let depth = read_depth(dir, &depth_camera, range)?;
    let gray = read_rgb_gray(&dir.join("rgb.png"), &rgb_camera)?;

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

/// The sample folders of a run: `path` itself when it is a sample (has `meta.json`), run `run`
/// of the dataset at `path` (grouped by the manifest's `run`), or the sample folders directly
/// inside `path` (or inside `path/samples`), sorted by name.
pub fn run_dirs(path: &Path, run: Option<u64>) -> Result<Vec<PathBuf>> {
    if !path.is_dir() {
        bail!("{}: not a folder", path.display());
    }
    let manifest = path.join("manifest.jsonl");
    if let Some(run) = run {
        if !manifest.is_file() {
            bail!(
                "{}: --run needs a dataset folder with manifest.jsonl",
                path.display()
            );
        }
        let text = read_text(&manifest, MAX_TABLE_BYTES)?;
        let mut dirs = Vec::new();
        for (k, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let v: ManifestEntry = serde_json::from_str(line)
                .with_context(|| format!("{}:{}: not valid JSON", manifest.display(), k + 1))?;
            if v.run == Some(run) {
                let rel = v
                    .path
                    .as_deref()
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
