//! A depth sequence as a real sensor records it: `frames/NNNNN/depth.exr` (or `depth_mm.png`) with
//! the depth camera of each frame's `meta.json` (`cameras.ir`). Nothing else is read: the liquid,
//! the push and `sequence.json` are ground truth.

use crate::estimate::fill::recording::{camera, read_depth, Pinhole};
use anyhow::{bail, Context, Result};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// The depth frames of one recording, in order.
#[derive(Clone, Debug)]
pub struct DepthSequence {
    /// The folder it was read from.
    pub dir: PathBuf,
    /// The depth camera (the first frame's; every frame must have the same size).
    pub camera: Pinhole,
    /// Per frame, depth in metres along the camera axis (0 = no reading), row-major.
    pub frames: Vec<Vec<f32>>,
}

/// Reads the frames of the sequence folder `dir` (`dir/frames/*`, sorted by name).
pub fn read_sequence(dir: &Path) -> Result<DepthSequence> {
    let frames_dir = dir.join("frames");
    let mut names: Vec<PathBuf> = std::fs::read_dir(&frames_dir)
        .with_context(|| {
            format!(
                "{}: not a sequence folder (no frames/ inside)",
                dir.display()
            )
        })?
        .filter_map(|e| e.ok())
        .filter(|e| e.file_type().map(|t| t.is_dir()).unwrap_or(false))
        .map(|e| e.path())
        .filter(|p| {
            !p.file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .starts_with('.')
        })
        .collect();
    names.sort();
    if names.is_empty() {
        bail!("{}: the sequence has no frames", frames_dir.display());
    }
    let meta_path = names[0].join("meta.json");
    let meta: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(&meta_path)
            .with_context(|| format!("{}: cannot read", meta_path.display()))?,
    )
    .with_context(|| format!("{}: not valid JSON", meta_path.display()))?;
    let (cam, _) = camera(&meta["cameras"], "ir", &meta_path)
        .with_context(|| format!("{}: no usable depth camera", dir.display()))?;
    let frames = names
        .par_iter()
        .map(|f| read_depth(f, &cam))
        .collect::<Result<Vec<_>>>()?;
    Ok(DepthSequence {
        dir: dir.to_path_buf(),
        camera: cam,
        frames,
    })
}
