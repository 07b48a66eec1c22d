//! `liquidsim inspect DIR`: what a dataset folder holds, and what is missing or damaged.

use super::generate::{is_complete, sample_path};
use super::shard::Shard;
use crate::io::output_dir;
use crate::records::{
    dataset::{DatasetEntry, ManifestEntry},
    meta::MetaSummary,
};
use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::fmt;
use std::fs;
use std::path::{Path, PathBuf};

/// The findings.
#[derive(Clone, Debug, Default)]
pub struct Inspection {
    /// Sweep name and hash from `dataset.json`.
    pub sweep: String,
    /// Samples the sweep has.
    pub expected: u64,
    /// Complete sample folders.
    pub complete: u64,
    /// Samples per liquid, per fill fraction, per container kind.
    pub per_liquid: BTreeMap<String, u64>,
    /// See `per_liquid` (keys are the fill fractions as written).
    pub per_level: BTreeMap<String, u64>,
    /// See `per_liquid`.
    pub per_container: BTreeMap<String, u64>,
    /// Bytes in all sample folders.
    pub bytes: u64,
    /// Mean and lowest valid-depth fraction over samples with a depth sensor.
    pub valid_depth: Option<(f64, f64)>,
    /// Indices with no complete folder.
    pub missing: Vec<u64>,
    /// (sample folder, what is wrong).
    pub damaged: Vec<(PathBuf, String)>,
    /// Manifest lines that are not a record of one of the sweep's samples: `file:line: why`.
    pub bad_manifest_lines: Vec<String>,
    /// Entries a dataset folder should not hold (not liquidsim's, or left by an interrupted
    /// render), with what they are.
    pub stray: Vec<(PathBuf, String)>,
}

/// Largest manifest read, bytes (a 16 800-sample dataset's is about 10 MB).
const MAX_MANIFEST_BYTES: u64 = 256 << 20;

/// Largest `meta.json` read, bytes (a 700-frame sequence sample lists every frame's files).
const MAX_META_BYTES: u64 = 64 << 20;

/// Manifest problems and stray entries named in the report (the rest are counted).
const LISTED: usize = 20;

impl Inspection {
    /// Whether every expected sample is present and sound, every manifest line is a sample's
    /// record, and the folder holds nothing else.
    pub fn is_sound(&self) -> bool {
        self.missing.is_empty()
            && self.damaged.is_empty()
            && self.bad_manifest_lines.is_empty()
            && self.stray.is_empty()
    }
}

/// Inspects the dataset at `dir`.
pub fn inspect(dir: &Path) -> Result<Inspection> {
    let id_path = dir.join("dataset.json");
    let id: DatasetEntry =
        serde_json::from_str(&fs::read_to_string(&id_path).with_context(|| {
            format!("{}: not a dataset folder (no dataset.json)", dir.display())
        })?)
        .with_context(|| format!("{}: damaged", id_path.display()))?;
    let mut out = Inspection {
        sweep: format!(
            "{} ({})",
            id.sweep.as_deref().unwrap_or("?"),
            id.sweep_hash.as_deref().unwrap_or("?")
        ),
        expected: id.samples.unwrap_or(0),
        ..Default::default()
    };
    let mut valid = Vec::new();
    for k in 0..out.expected {
        let sample = dir.join(sample_path(k));
        if !sample.exists() {
            out.missing.push(k);
            continue;
        }
        if !is_complete(&sample) {
            out.damaged.push((sample, "no meta.json".into()));
            continue;
        }
        match check_sample(&sample) {
            Ok((meta, bytes)) => {
                out.complete += 1;
                out.bytes += bytes;
                // As written; `null` for an absent field.
                let name = |v: Option<&String>| v.map_or_else(|| "null".to_string(), String::clone);
                let liquid = meta.liquid.as_ref();
                *out.per_liquid
                    .entry(name(liquid.and_then(|l| l.name.as_ref())))
                    .or_default() += 1;
                let level = liquid.and_then(|l| l.fill_fraction.as_ref());
                *out.per_level
                    .entry(level.map_or_else(|| "null".to_string(), |f| f.to_string()))
                    .or_default() += 1;
                *out.per_container
                    .entry(name(meta.container.as_ref().and_then(|c| c.kind.as_ref())))
                    .or_default() += 1;
                if let Some(v) = meta.depth.as_ref().and_then(|d| d.valid_fraction) {
                    valid.push(v);
                }
            }
            Err(e) => out.damaged.push((sample, format!("{e:#}"))),
        }
    }
    out.bad_manifest_lines = check_manifests(dir, out.expected)?;
    out.stray = stray_entries(dir, out.expected)?;
    if !valid.is_empty() {
        let mean = valid.iter().sum::<f64>() / valid.len() as f64;
        let min = valid.iter().copied().fold(f64::INFINITY, f64::min);
        out.valid_depth = Some((mean, min));
    }
    Ok(out)
}

/// Checks every manifest of `dir` (`manifest.jsonl` and the shard manifests) line by line: each must
/// be a JSON object whose `index` is one of the sweep's `expected` samples, given once, with the
/// matching `path`.
fn check_manifests(dir: &Path, expected: u64) -> Result<Vec<String>> {
    let mut bad = Vec::new();
    for entry in fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))? {
        let entry = entry?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if name != "manifest.jsonl" && Shard::from_manifest_name(&name).is_none() {
            continue;
        }
        let text = match crate::input::read_limited(&entry.path(), MAX_MANIFEST_BYTES) {
            Ok(bytes) => String::from_utf8_lossy(&bytes).into_owned(),
            Err(e) => {
                bad.push(format!("{name}: cannot read: {e}"));
                continue;
            }
        };
        let mut seen = std::collections::BTreeSet::new();
        for (i, line) in text.lines().enumerate() {
            let at = format!("{name}:{}", i + 1);
            let why = match serde_json::from_str::<ManifestEntry>(line) {
                Err(e) if e.is_data() => Some(format!("not a manifest line ({e})")),
                Err(e) => Some(format!("not JSON ({e})")),
                Ok(v) => match v.index {
                    None => Some("no sample index".to_string()),
                    Some(k) if k >= expected => Some(format!(
                        "index {k} is not one of the sweep's {expected} samples"
                    )),
                    Some(k) if !seen.insert(k) => Some(format!("sample {k} is listed twice")),
                    Some(k) => {
                        let want = sample_path(k).to_string_lossy().replace('\\', "/");
                        (v.path.as_deref() != Some(want.as_str()))
                            .then(|| format!("sample {k}'s path is not {want}"))
                    }
                },
            };
            if let Some(why) = why {
                bad.push(format!("{at}: {why}"));
            }
        }
    }
    bad.sort();
    Ok(bad)
}

/// What a dataset folder holds besides its record, manifests, sample folders and liquidsim's own
/// outputs (such as `eval_fill/`): anything else at the top level, and in `samples/` anything but
/// the sweep's sample folders.
fn stray_entries(dir: &Path, expected: u64) -> Result<Vec<(PathBuf, String)>> {
    let mut stray = Vec::new();
    let read = |d: &Path| fs::read_dir(d).with_context(|| format!("cannot read {}", d.display()));
    for entry in read(dir)? {
        let entry = entry?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let is_dir = entry.file_type()?.is_dir();
        let known = match name.as_str() {
            "dataset.json" | "manifest.jsonl" => !is_dir,
            "samples" => is_dir,
            _ if Shard::from_manifest_name(&name).is_some() => !is_dir,
            _ => is_dir && matches!(output_dir::read_marker(&entry.path()), Ok(Some(_))),
        };
        if !known {
            stray.push((entry.path(), "not part of a liquidsim dataset".to_string()));
        }
    }
    let samples = dir.join("samples");
    if samples.is_dir() {
        for entry in read(&samples)? {
            let entry = entry?;
            let name = entry.file_name().to_string_lossy().into_owned();
            let index = (name.len() == 6)
                .then(|| name.parse::<u64>().ok())
                .flatten();
            let why = match index {
                Some(k) if k < expected && entry.file_type()?.is_dir() => continue,
                Some(k) if k >= expected => {
                    format!("sample {k} is not one of the sweep's {expected} samples")
                }
                _ if name.starts_with('.') && name.contains(".partial-") => {
                    "left by an interrupted render (the next run removes it)".to_string()
                }
                _ => "not a sample folder".to_string(),
            };
            stray.push((entry.path(), why));
        }
    }
    stray.sort();
    Ok(stray)
}

/// Reads a sample's `meta.json` and checks every file it lists: present, non-empty, and (PNG,
/// EXR) decodable at the size of its camera. Returns the metadata and the folder's size.
fn check_sample(dir: &Path) -> Result<(MetaSummary, u64)> {
    let meta: MetaSummary = serde_json::from_str(&crate::input::read_text_limited(
        &dir.join("meta.json"),
        MAX_META_BYTES,
    )?)
    .context("meta.json does not parse")?;
    let files = meta.files.as_ref().context("meta.json lists no files")?;
    let mut bytes = 0;
    for (name, camera) in files {
        let path = dir.join(name);
        let len = fs::metadata(&path)
            .map(|m| m.len())
            .with_context(|| format!("{name} is missing"))?;
        if len == 0 {
            anyhow::bail!("{name} is empty");
        }
        bytes += len;
        let Some(cam) = camera.as_deref() else {
            continue;
        };
        let camera = meta.cameras.as_ref().and_then(|c| c.get(cam));
        let size = (
            camera.and_then(|c| c.width.as_ref()?.as_u64()),
            camera.and_then(|c| c.height.as_ref()?.as_u64()),
        );
        let got = if name.ends_with(".png") {
            // Decoded whole: the header alone would pass a truncated file.
            let img = image::ImageReader::open(&path)
                .map_err(anyhow::Error::from)
                .and_then(|r| Ok(r.with_guessed_format()?.decode()?))
                .with_context(|| format!("{name} does not decode"))?;
            Some((img.width() as u64, img.height() as u64))
        } else if name.ends_with(".exr") {
            let (w, h, _) = crate::io::formats::read_depth_exr(&path)
                .with_context(|| format!("{name} does not decode"))?;
            Some((w as u64, h as u64))
        } else {
            None
        };
        if let (Some(got), (Some(w), Some(h))) = (got, size) {
            if got != (w, h) {
                anyhow::bail!("{name} is {}x{}, its camera {w}x{h}", got.0, got.1);
            }
        }
    }
    Ok((meta, bytes + fs::metadata(dir.join("meta.json"))?.len()))
}

impl fmt::Display for Inspection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "sweep {}", self.sweep)?;
        writeln!(
            f,
            "samples: {} of {} complete, {} missing, {} damaged",
            self.complete,
            self.expected,
            self.missing.len(),
            self.damaged.len()
        )?;
        let list = |m: &BTreeMap<String, u64>| {
            m.iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        writeln!(f, "per liquid: {}", list(&self.per_liquid))?;
        writeln!(f, "per fill fraction: {}", list(&self.per_level))?;
        writeln!(f, "per container: {}", list(&self.per_container))?;
        writeln!(
            f,
            "size: {:.1} MB ({:.2} MB per sample)",
            self.bytes as f64 / 1e6,
            self.bytes as f64 / 1e6 / self.complete.max(1) as f64
        )?;
        match self.valid_depth {
            Some((mean, min)) => writeln!(
                f,
                "valid depth: {:.1} % on average, {:.1} % at least",
                100.0 * mean,
                100.0 * min
            )?,
            None => writeln!(f, "valid depth: no depth sensor")?,
        }
        if !self.missing.is_empty() {
            let shown: Vec<String> = self
                .missing
                .iter()
                .take(20)
                .map(|k| k.to_string())
                .collect();
            writeln!(
                f,
                "missing: {}{}",
                shown.join(", "),
                if self.missing.len() > 20 { ", ..." } else { "" }
            )?;
        }
        for (dir, why) in &self.damaged {
            writeln!(f, "damaged: {}: {why}", dir.display())?;
        }
        for line in self.bad_manifest_lines.iter().take(LISTED) {
            writeln!(f, "bad manifest line: {line}")?;
        }
        for (path, why) in self.stray.iter().take(LISTED) {
            writeln!(f, "stray: {}: {why}", path.display())?;
        }
        let hidden = self.bad_manifest_lines.len().saturating_sub(LISTED)
            + self.stray.len().saturating_sub(LISTED);
        if hidden > 0 {
            writeln!(
                f,
                "... and {hidden} more bad manifest lines or stray entries"
            )?;
        }
        Ok(())
    }
}
