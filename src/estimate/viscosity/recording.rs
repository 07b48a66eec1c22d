//! A depth sequence as a real sensor records it: `frames/NNNNN/depth.exr` (or `depth_mm.png`) with
//! the depth camera of each frame's `meta.json` (`cameras.ir`), and the frame count of
//! `sequence.json` when there is one. Nothing else is read: the liquid and the push in them are
//! ground truth.
//!
//! A recording is refused, with the frame that shows it, when a frame is missing (the frames
//! must be numbered 0, 1, … without a gap, as many as `sequence.json` says), when a frame's
//! camera differs from the first's, when it would not fit in memory ([`MAX_DEPTH_VALUES`]), or
//! when one of its files is unreadable or implausible ([`crate::estimate::sensor_files`]).

use crate::estimate::sensor_files::{
    camera, depth_range, read_depth, read_json, Pinhole, MAX_META_BYTES, MAX_TABLE_BYTES,
};
use crate::records::{meta::SensorMeta, sequence::SensorSequence};
use anyhow::{bail, Context, Result};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Most frames of one recording: 100 000 (55 minutes at 30 Hz; paper 2's are 700).
pub const MAX_FRAMES: usize = 100_000;
/// Most depth values of one recording held in memory (frames × pixels): 2²⁹ f32, 2 GiB
/// (700 frames of 640x480 are 215 million).
pub const MAX_DEPTH_VALUES: u64 = 1 << 29;

/// The depth frames of one recording, in order.
#[derive(Clone, Debug)]
pub struct DepthSequence {
    /// The folder it was read from.
    pub dir: PathBuf,
    /// The depth camera (the first frame's; every frame must have the same).
    pub camera: Pinhole,
    /// Per frame, depth in metres along the camera axis (0 = no reading), row-major.
    pub frames: Vec<Vec<f32>>,
}

/// The frame numbers of `frames_dir`: its sub-folders, each named by a number (hidden folders,
/// a writer's leftovers, are skipped), sorted.
fn frame_numbers(frames_dir: &Path, dir: &Path) -> Result<Vec<(usize, PathBuf)>> {
    let entries = std::fs::read_dir(frames_dir).with_context(|| {
        format!(
            "{}: not a sequence folder (no frames/ inside)",
            dir.display()
        )
    })?;
    let mut frames = Vec::new();
    for e in entries {
        let e = e.with_context(|| format!("{}: cannot list", frames_dir.display()))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') || !e.file_type().map(|t| t.is_dir()).unwrap_or(false) {
            continue;
        }
        let Some(k) = name
            .parse::<usize>()
            .ok()
            .filter(|_| name.bytes().all(|b| b.is_ascii_digit()))
        else {
            bail!(
                "{}: a folder that is not a frame number in the sequence",
                e.path().display()
            );
        };
        if frames.len() >= MAX_FRAMES || k >= MAX_FRAMES {
            bail!(
                "{}: more than {MAX_FRAMES} frames, more than one recording holds",
                frames_dir.display()
            );
        }
        frames.push((k, e.path()));
    }
    frames.sort();
    Ok(frames)
}

/// Reads the frames of the sequence folder `dir` (`dir/frames/00000`, `00001`, …).
pub fn read_sequence(dir: &Path) -> Result<DepthSequence> {
    let frames_dir = dir.join("frames");
    let frames = frame_numbers(&frames_dir, dir)?;
    if frames.is_empty() {
        bail!("{}: the sequence has no frames", frames_dir.display());
    }
    // Gaps: frame k must sit at position k.
    if let Some(k) = (0..frames.len()).find(|&k| frames[k].0 != k) {
        let missing = frames_dir.join(format!("{k:05}"));
        bail!(
            "{}: frame {k} is missing (the sequence holds {} frames, numbered up to {}): a gap makes the surface signal's time axis wrong",
            missing.display(),
            frames.len(),
            frames[frames.len() - 1].0
        );
    }
    let seq_json = dir.join("sequence.json");
    if seq_json.exists() {
        let s: SensorSequence = read_json(&seq_json, MAX_TABLE_BYTES)?;
        if let Some(n) = s.frames {
            if n != frames.len() as u64 {
                bail!(
                    "{}: frame {} is missing: sequence.json says {n} frames, frames/ holds {}",
                    frames_dir
                        .join(format!("{:05}", frames.len().min(n as usize)))
                        .display(),
                    frames.len().min(n as usize),
                    frames.len()
                );
            }
        }
    }
    let read_meta = |f: &Path| -> Result<(Pinhole, [f32; 2])> {
        let meta_path = f.join("meta.json");
        let meta: SensorMeta = read_json(&meta_path, MAX_META_BYTES)?;
        let (cam, _) = camera(meta.cameras.as_ref(), "ir", &meta_path)
            .with_context(|| format!("{}: no usable depth camera", f.display()))?;
        Ok((cam, depth_range(&meta, &meta_path)?))
    };
    let (cam, range) = read_meta(&frames[0].1)?;
    let values = frames.len() as u64 * u64::from(cam.width) * u64::from(cam.height);
    if values > MAX_DEPTH_VALUES {
        bail!(
            "{}: {} frames of {}x{} are {values} depth values, at most {MAX_DEPTH_VALUES} are held in memory",
            dir.display(),
            frames.len(),
            cam.width,
            cam.height
        );
    }
    let frames = frames
        .par_iter()
        .map(|(_, f)| {
            let (c, _) = read_meta(f)?;
            if c != cam {
                bail!(
                    "{}: cameras.ir differs from the first frame's ({c:?} vs {cam:?})",
                    f.join("meta.json").display()
                );
            }
            read_depth(f, &cam, range)
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(DepthSequence {
        dir: dir.to_path_buf(),
        camera: cam,
        frames,
    })
}
