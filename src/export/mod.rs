//! `liquidsim export`: a sample, a sequence or a dataset in the formats robotics tools read,
//! a TUM RGB-D folder ([`tum`]) or an MCAP recording of ROS 2 messages ([`recording`]). Only
//! liquidsim's own output is read ([`source`]); the export is written like every output (a
//! hidden folder moved into place when complete, with its marker: `io::output_dir`).

pub mod arrays;
pub mod recording;
pub mod registration;
pub mod ros2;
pub mod source;
pub mod tum;

use crate::io::output_dir::{OutputDir, OutputKind};
use anyhow::{Context, Result};
use source::SourceKind;
use std::path::{Path, PathBuf};

/// The format to write (a closed set).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// A TUM RGB-D folder: rgb/, depth/ (16-bit PNG, 5000 per metre), rgb.txt, depth.txt,
    /// associations.txt, groundtruth.txt.
    Tum,
    /// An MCAP recording of ROS 2 messages (CDR), for ros2 bag play, Foxglove and Rerun.
    Mcap,
}

/// The camera the exported depth belongs to.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum DepthCamera {
    /// The IR camera's depth as the sensor gives it: exact, no resampling.
    #[default]
    Ir,
    /// Resampled into the RGB camera as the device's registration mode does (z-buffered,
    /// holes kept).
    Rgb,
}

/// What an export wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportSummary {
    /// The finished output folder.
    pub out: PathBuf,
    /// Recordings (TUM folders or MCAP files) written: one, or one per dataset sample.
    pub recordings: usize,
    /// Frames exported in all.
    pub frames: usize,
    /// Depth readings beyond the 16-bit range of a TUM depth PNG, written as no reading.
    pub clipped_readings: usize,
}

/// The name of the recording file inside an MCAP export folder.
pub const MCAP_FILE: &str = "recording.mcap";

/// Exports `src` (a sample, a sequence or a dataset folder) as `format` into the folder `out`.
/// `on_progress(done, total)` is called with frames. Every frame's `meta.json` (cameras, depth
/// range, truth) is read and checked before the first file is written, each image as its frame
/// is exported; on any failure nothing is left at `out` (the export is written beside it).
pub fn export(
    src: &Path,
    out: &Path,
    format: Format,
    depth_camera: DepthCamera,
    on_progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<ExportSummary> {
    let kind = source::identify(src)?;
    // (name inside `out`, frames): one recording, or one per dataset sample.
    let recordings: Vec<(Option<String>, Vec<source::Frame>)> = match kind {
        SourceKind::Dataset => source::dataset_samples(src)?
            .into_iter()
            .map(|sample| {
                let name = sample.file_name().map(|n| n.to_string_lossy().into_owned());
                let frames = source::frames(&sample, source::identify(&sample)?)?;
                Ok((name, frames))
            })
            .collect::<Result<_>>()?,
        _ => vec![(None, source::frames(src, kind)?)],
    };
    let total: usize = recordings.iter().map(|(_, f)| f.len()).sum();
    let dir = OutputDir::create(out, OutputKind::Export)?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let tick = || {
        let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        on_progress(n, total);
    };
    let mut clipped = 0;
    for (name, frames) in &recordings {
        match format {
            Format::Tum => {
                let folder = match name {
                    Some(n) => {
                        let p = dir.file(n);
                        std::fs::create_dir(&p)
                            .with_context(|| format!("cannot create {}", p.display()))?;
                        p
                    }
                    None => dir.file(""),
                };
                clipped += tum::write(frames, &folder, depth_camera, &tick)?.clipped_readings;
            }
            Format::Mcap => {
                let file = match name {
                    Some(n) => dir.file(&format!("{n}.mcap")),
                    None => dir.file(MCAP_FILE),
                };
                recording::write(frames, &file, depth_camera, &tick)?;
            }
        }
    }
    let out = dir.commit()?;
    Ok(ExportSummary {
        out,
        recordings: recordings.len(),
        frames: total,
        clipped_readings: clipped,
    })
}
