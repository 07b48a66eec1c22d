//! `liquidsim dataset`: renders a sweep into a dataset folder, resumably.
//!
//! ```text
//! DIR/dataset.json                        which sweep (name, file hash, sample count): refuses mixing
//! DIR/samples/000042/                     one sample: scene.toml + the files of docs/architecture.md
//! DIR/manifest.jsonl                      one line per sample, by index (a whole run or a merge)
//! DIR/manifest.shard-1-of-4.jsonl         what `--shard 1/4` wrote (joined by `dataset merge`)
//! ```
//!
//! Every sample is written to a hidden temporary folder and renamed into place when complete
//! ([`OutputDir`]), so a re-run skips complete samples, redoes interrupted ones, and a failure
//! (full disk, unwritable folder) stops with an error leaving every finished sample intact.

use super::shard::Shard;
use super::sweep::{SampleSpec, Sweep};
use crate::gpu::GpuContext;
use crate::io::output_dir::{self, OutputDir, OutputKind};
use crate::pipeline::{self, BackendRecord};
use crate::records::dataset::{DatasetEntry, DatasetRecord, ManifestLine, ManifestPush};
use crate::records::meta::SequenceSummary;
use crate::records::sequence::PushRecord;
use crate::records::{tidy_json, FormatVersion};
use crate::scene::{self, Scene};
use anyhow::{bail, Context, Result};
use serde_json::Value;
use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Options of a dataset run.
#[derive(Clone, Debug)]
pub struct GenerateOptions {
    /// Dataset folder.
    pub out: PathBuf,
    /// Which samples.
    pub shard: Shard,
    /// Accept a sweep larger than its `max_samples`.
    pub yes: bool,
    /// No progress bar.
    pub quiet: bool,
    /// Stop after this many newly rendered samples (benchmarks, smoke runs).
    pub limit: Option<u64>,
}

/// What a run did.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// Samples of this shard.
    pub in_shard: u64,
    /// Rendered now.
    pub rendered: u64,
    /// Already complete, skipped.
    pub skipped: u64,
    /// Wall time of the rendering, seconds.
    pub seconds: f64,
    /// Where the rendering's time went, stage by stage ([`crate::profile`]; the checks before
    /// it not included).
    pub stages: Vec<crate::profile::StageTotal>,
}

impl Summary {
    /// Samples per second of this run.
    pub fn samples_per_second(&self) -> f64 {
        self.rendered as f64 / self.seconds.max(1e-9)
    }
}

/// Folder of sample `index`.
pub fn sample_path(index: u64) -> PathBuf {
    PathBuf::from("samples").join(format!("{index:06}"))
}

/// Whether the sample folder at `dir` is complete (committed, with its `meta.json`).
pub fn is_complete(dir: &Path) -> bool {
    dir.join("meta.json").is_file()
}

/// The identity record of a dataset folder (`dataset.json`, [`DatasetRecord`]).
fn identity(sweep: &Sweep) -> DatasetRecord {
    DatasetRecord {
        format_version: FormatVersion,
        liquidsim_version: env!("CARGO_PKG_VERSION").to_string(),
        sweep: sweep.desc.sweep.name.clone(),
        sweep_hash: sweep.hash.clone(),
        samples: sweep.len(),
    }
}

/// A field of a read `dataset.json` as JSON shows it in a message (`"name"`, or `null` when
/// absent).
fn shown(field: &Option<String>) -> String {
    serde_json::to_string(field).unwrap_or_default()
}

/// Reads `dataset.json` at `path` (`text`) as a [`DatasetEntry`].
fn read_identity(path: &Path, text: &str, what: &str) -> Result<DatasetEntry> {
    serde_json::from_str(text).with_context(|| format!("{}: {what}", path.display()))
}

/// Claims `out` for `sweep`: creates it with `dataset.json`, or checks that the one there
/// belongs to the same sweep.
fn claim(out: &Path, sweep: &Sweep) -> Result<()> {
    output_dir::check_destination(out)?;
    fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let id_path = out.join("dataset.json");
    let ours = identity(sweep);
    match fs::read_to_string(&id_path) {
        Ok(text) => {
            let theirs = read_identity(&id_path, &text, "not a liquidsim dataset record")?;
            if theirs.sweep_hash.as_deref() != Some(ours.sweep_hash.as_str())
                || theirs.sweep.as_deref() != Some(ours.sweep.as_str())
            {
                bail!(
                    "{} holds another sweep's dataset ({} {}); this sweep is {} {}: choose another --out",
                    out.display(),
                    shown(&theirs.sweep),
                    shown(&theirs.sweep_hash),
                    shown(&Some(ours.sweep.clone())),
                    shown(&Some(ours.sweep_hash.clone()))
                );
            }
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let nonempty = fs::read_dir(out)?.next().is_some();
            if nonempty {
                bail!(
                    "{} is not empty and is not a liquidsim dataset (no dataset.json): choose an empty or new folder; nothing was changed",
                    out.display()
                );
            }
            // Through `tidy_json`: the keys sorted, as every record liquidsim writes.
            let text = serde_json::to_string_pretty(&tidy_json(&ours)?)? + "\n";
            write_atomically(&id_path, &text)
        }
        Err(e) => Err(e).with_context(|| format!("cannot read {}", id_path.display())),
    }
}

/// Writes `text` to `path` all or nothing ([`crate::io::write_atomically`]).
fn write_atomically(path: &Path, text: &str) -> Result<()> {
    crate::io::write_atomically(path, text.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Loads the scene of sample `s`.
/// Errors name the sweep file and the line of the sweep key that set the offending field.
pub fn sample_scene(sweep: &Sweep, s: &SampleSpec) -> Result<(String, Scene)> {
    sweep.load_sample_scene(s)
}

/// Names sample `s` in messages: the sweep file and the sample's place in it.
fn describe(sweep: &Sweep, s: &SampleSpec) -> String {
    format!(
        "{} (sample {}: {} {} at {:.2} of full, run {}, view {})",
        sweep.path.display(),
        s.index,
        crate::input::user_text(&container_kind(sweep, s.container)),
        s.liquid,
        s.fill_fraction,
        s.run,
        s.view
    )
}

fn container_kind(sweep: &Sweep, i: usize) -> String {
    sweep.desc.axes.containers[i]
        .get("kind")
        .and_then(|k| k.as_str())
        .unwrap_or("?")
        .to_string()
}

/// Checks the sweep before any rendering: size, and that the first and last view of every
/// combination compile (a bad container table or a camera inside a wall fails here, at once).
pub fn preflight(sweep: &Sweep, yes: bool) -> Result<()> {
    let n = sweep.len();
    if n == 0 {
        let a = &sweep.desc.axes;
        let empty: Vec<&str> = [
            ("axes.containers", a.containers.is_empty()),
            ("axes.liquids", a.liquids.is_empty()),
            (
                "axes.fill_fractions",
                match &a.fill_fractions {
                    super::sweep::FillAxis::List(v) => v.is_empty(),
                    super::sweep::FillAxis::Uniform { count, .. } => *count == 0,
                },
            ),
            ("axes.runs", a.runs == 0),
            ("axes.views_per_run", a.views_per_run == 0),
        ]
        .into_iter()
        .filter_map(|(k, e)| e.then_some(k))
        .collect();
        bail!(
            "{}: the sweep expands to no samples ({} empty or zero)",
            sweep.path.display(),
            empty.join(", ")
        );
    }
    let max = sweep.desc.sweep.max_samples;
    if n > max && !yes {
        bail!(
            "{}: the sweep expands to {n} samples, more than its max_samples = {max}; pass --yes to render them",
            sweep.path.display()
        );
    }
    let views = sweep.desc.axes.views_per_run as u64;
    let per_combination = views * sweep.desc.axes.runs as u64;
    // In parallel (each compile is mostly serial); the first failing sample by index is the
    // one reported.
    use rayon::prelude::*;
    let firsts: Vec<u64> = (0..n).step_by(per_combination.max(1) as usize).collect();
    let first_error = firsts
        .par_iter()
        .flat_map_iter(|&k| [k, k + views - 1])
        .map(|index| sample_scene(sweep, &sweep.sample(index)).map(|_| ()))
        .find_first(|r| r.is_err());
    if let Some(e) = first_error {
        return e;
    }
    if let Some(opts) = sequence_options(sweep) {
        // Each trial draws its own push: check that none spills before rendering any. Each
        // check builds the trial's scene (its sensor's reference image included), about 0.1 s
        // each: in parallel, and the first failing trial by index is the one reported.
        let first_error = (0..n)
            .into_par_iter()
            .map(|index| -> Result<()> {
                let spec = sweep.sample(index);
                let (_, scene) = sample_scene(sweep, &spec)?;
                pipeline::plan_sequence(&scene, Path::new(&describe(sweep, &spec)), &opts)
                    .map_err(|e| match e.downcast::<scene::SceneError>() {
                        Ok(se) => sweep.sample_error(&spec, &se.field, &se.message),
                        Err(e) => e,
                    })?;
                Ok(())
            })
            .find_first(|r| r.is_err());
        if let Some(e) = first_error {
            return e;
        }
    }
    Ok(())
}

/// How a sequence sweep renders each trial (`None` for still samples).
fn sequence_options(sweep: &Sweep) -> Option<pipeline::SequenceOptions> {
    sweep
        .desc
        .sequence
        .as_ref()
        .map(|q| pipeline::SequenceOptions {
            frames: q.frames,
            fps: q.fps,
            outputs: q.outputs,
        })
}

/// Renders the samples of `opts.shard` that are not complete yet, then writes the shard's
/// manifest.
pub fn generate(
    sweep: &Sweep,
    opts: &GenerateOptions,
    gpu: Option<&GpuContext>,
) -> Result<Summary> {
    generate_with_progress(sweep, opts, gpu, &|_, _| true)
}

/// [`generate`], calling `progress(done, to_render)` after each sample; when it returns false
/// the run stops there (the samples rendered so far are complete, the manifest is written and
/// a later run resumes: the Python bindings' progress callback, and Ctrl-C there).
pub fn generate_with_progress(
    sweep: &Sweep,
    opts: &GenerateOptions,
    gpu: Option<&GpuContext>,
    progress: &dyn Fn(u64, u64) -> bool,
) -> Result<Summary> {
    preflight(sweep, opts.yes)?;
    claim(&opts.out, sweep)?;
    let n = sweep.len();
    let mine: Vec<u64> = (0..n).filter(|k| opts.shard.contains(*k)).collect();
    let todo: Vec<u64> = mine
        .iter()
        .copied()
        .filter(|k| !is_complete(&opts.out.join(sample_path(*k))))
        .collect();
    let skipped = mine.len() as u64 - todo.len() as u64;
    let todo: Vec<u64> = match opts.limit {
        Some(l) => todo.into_iter().take(l as usize).collect(),
        None => todo,
    };
    let bar = if opts.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(todo.len() as u64).with_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} samples {bar:40} {pos}/{len} [{elapsed} < {eta}] {per_sec}",
            )
            .expect("static template"),
        )
    };
    let record = BackendRecord {
        rgb: if gpu.is_some() { "gpu" } else { "cpu" },
        sensor: if gpu.is_some() { "gpu" } else { "cpu" },
        adapter: gpu.map(|g| g.describe()),
    };
    let before = crate::profile::snapshot();
    let start = Instant::now();
    let mut rendered = 0u64;
    for &k in &todo {
        render_sample(sweep, k, &opts.out, gpu, &record)
            .with_context(|| format!("sample {k} of {}", sweep.path.display()))?;
        bar.inc(1);
        rendered += 1;
        if !progress(rendered, todo.len() as u64) {
            break;
        }
    }
    bar.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();
    let stages = crate::profile::since(&before);
    write_manifest(sweep, &opts.out, opts.shard)?;
    Ok(Summary {
        in_shard: mine.len() as u64,
        rendered,
        skipped,
        seconds,
        stages,
    })
}

/// Renders sample `k` into `out/samples/NNNNNN`, atomically.
fn render_sample(
    sweep: &Sweep,
    k: u64,
    out: &Path,
    gpu: Option<&GpuContext>,
    record: &BackendRecord,
) -> Result<()> {
    let spec = sweep.sample(k);
    let (text, scene) = sample_scene(sweep, &spec)?;
    let kind = match sequence_options(sweep) {
        Some(_) => OutputKind::Sequence,
        None => OutputKind::Sample,
    };
    let dir = OutputDir::create(&out.join(sample_path(k)), kind)?;
    fs::write(dir.file("scene.toml"), &text)
        .with_context(|| format!("cannot write the scene of sample {k}"))?;
    if let Some(opts) = sequence_options(sweep) {
        let root = dir.file("");
        pipeline::render_sequence_into(&scene, Path::new("scene.toml"), &root, &opts, gpu, &|| {})?;
        write_sequence_meta(&scene, &root, &opts)?;
        dir.commit()?;
        return Ok(());
    }
    let (frame, _) = pipeline::render_rgb_on(&scene, gpu, &|| {})?;
    let sensor = pipeline::render_sensor(&scene, gpu)?;
    pipeline::write_sample(
        &scene,
        Path::new("scene.toml"),
        &frame,
        sensor.as_ref(),
        dir,
        false,
        record,
    )?;
    Ok(())
}

/// The `meta.json` of a sequence sample: the scene's record at rest (cameras, liquid, container),
/// `sequence` with the frame count, rate and outputs, and in `files` every frame's files (so
/// `liquidsim inspect` checks them all).
fn write_sequence_meta(scene: &Scene, root: &Path, opts: &pipeline::SequenceOptions) -> Result<()> {
    // The frame the sequence ended on: what `meta.json` has always recorded here.
    let last = opts.frames.saturating_sub(1);
    let mut meta = pipeline::meta(scene, Path::new("scene.toml"), last);
    meta.files.insert("scene.toml".into(), None);
    meta.files.insert("sequence.json".into(), None);
    let mut valid = Vec::new();
    for k in 0..opts.frames {
        let frame = format!("frames/{k:05}");
        let path = root.join(&frame).join("meta.json");
        let fm: Value = serde_json::from_str(
            &fs::read_to_string(&path)
                .with_context(|| format!("cannot read {}", path.display()))?,
        )
        .with_context(|| format!("{}: damaged", path.display()))?;
        if let Some(v) = fm["depth"]["valid_fraction"].as_f64() {
            valid.push(v);
        }
        for (name, camera) in fm["files"].as_object().into_iter().flatten() {
            let camera = serde_json::from_value(camera.clone())
                .with_context(|| format!("{}: files.{name}: not a camera", path.display()))?;
            meta.files.insert(format!("{frame}/{name}"), camera);
        }
    }
    let seq_path = root.join("sequence.json");
    let rendered: Value = serde_json::from_str(
        &fs::read_to_string(&seq_path)
            .with_context(|| format!("cannot read {}", seq_path.display()))?,
    )
    .with_context(|| format!("{}: damaged", seq_path.display()))?;
    // The push as rendered, `sequence.json`'s record (a `peak_fraction` resolved to its
    // distance).
    let push: PushRecord = serde_json::from_value(rendered["push"].clone())
        .with_context(|| format!("{}: push", seq_path.display()))?;
    meta.sequence = Some(SequenceSummary {
        frames: opts.frames,
        fps: opts.fps,
        outputs: opts.outputs,
        push,
    });
    if let Some(depth) = meta.depth.as_mut().filter(|_| !valid.is_empty()) {
        depth.valid_fraction = Some(valid.iter().sum::<f64>() / valid.len() as f64);
    }
    crate::io::formats::write_json(&root.join("meta.json"), &tidy_json(&meta)?)
}

/// The manifest line of sample `spec`, from its `meta.json` (`meta_path`, named in errors).
fn manifest_line(
    sweep: &Sweep,
    spec: &SampleSpec,
    meta: &Value,
    meta_path: &Path,
) -> Result<ManifestLine> {
    let number = |v: &Value, field: &str| {
        v.as_f64()
            .with_context(|| format!("{}: {field} is not a number (got {v})", meta_path.display()))
    };
    let flag = |v: &Value, field: &str| {
        v.as_bool().with_context(|| {
            format!(
                "{}: {field} is not true or false (got {v})",
                meta_path.display()
            )
        })
    };
    let liquid = &meta["liquid"];
    let sequence = &meta["sequence"];
    let mut files: Vec<String> = meta["files"]
        .as_object()
        .map(|m| m.keys().cloned().collect())
        .unwrap_or_default();
    files.sort();
    if sequence.is_object() {
        files = ["meta.json", "scene.toml", "sequence.json", "frames/"]
            .map(String::from)
            .to_vec();
    }
    let push = match spec.push {
        Some(p) => Some(ManifestPush {
            distance_m: number(&sequence["push"]["distance_m"], "sequence.push.distance_m")?,
            peak_fraction: p.peak_fraction,
            duration_s: number(&sequence["push"]["duration_s"], "sequence.push.duration_s")?,
            direction_deg: p.direction_deg,
        }),
        None => None,
    };
    let frames = match &sequence["frames"] {
        Value::Null => None,
        v => Some(
            v.as_u64()
                .and_then(|n| u32::try_from(n).ok())
                .with_context(|| {
                    format!(
                        "{}: sequence.frames is not a frame count (got {v})",
                        meta_path.display()
                    )
                })?,
        ),
    };
    let valid_depth_fraction = match &meta["depth"]["valid_fraction"] {
        Value::Null => None,
        v => Some(number(v, "depth.valid_fraction")?),
    };
    Ok(ManifestLine {
        format_version: FormatVersion,
        index: spec.index,
        path: sample_path(spec.index).to_string_lossy().replace('\\', "/"),
        container: container_kind(sweep, spec.container),
        container_index: spec.container,
        liquid: spec.liquid.clone(),
        fill_fraction: spec.fill_fraction,
        level: spec.level,
        fill_height_m: number(&liquid["fill_height_m"], "liquid.fill_height_m")?,
        opaque_ir: flag(&liquid["opaque_ir"], "liquid.opaque_ir")?,
        opaque_visible: flag(&liquid["opaque_visible"], "liquid.opaque_visible")?,
        n_830nm: number(&liquid["n_830nm"], "liquid.n_830nm")?,
        lighting: spec.lighting.clone(),
        sensor_profile: spec.sensor_profile.clone(),
        run: spec.run_index,
        run_in_combination: spec.run,
        view: spec.view,
        seed: spec.seed,
        angle_from_vertical_deg: spec.angle_deg,
        azimuth_deg: spec.azimuth_deg,
        distance_m: spec.distance_m,
        valid_depth_fraction,
        viscosity_cst: number(&liquid["viscosity_cst"], "liquid.viscosity_cst")?,
        push,
        frames,
        files,
    })
}

/// Writes the manifest of `shard`: a line for every complete sample of it, by index.
pub fn write_manifest(sweep: &Sweep, out: &Path, shard: Shard) -> Result<()> {
    let mut text = String::new();
    for k in (0..sweep.len()).filter(|k| shard.contains(*k)) {
        let dir = out.join(sample_path(k));
        if !is_complete(&dir) {
            continue;
        }
        let meta_path = dir.join("meta.json");
        let meta: Value = serde_json::from_str(&fs::read_to_string(&meta_path)?)
            .with_context(|| format!("{}: damaged meta.json", meta_path.display()))?;
        let line = manifest_line(sweep, &sweep.sample(k), &meta, &meta_path)?;
        text += &serde_json::to_string(&tidy_json(&line)?)?;
        text.push('\n');
    }
    write_atomically(&out.join(shard.manifest_name()), &text)
}

/// `liquidsim dataset merge DIR...`: moves the samples of every further folder into the first
/// (all must hold the same sweep's dataset) and joins every shard manifest into one
/// `manifest.jsonl` ordered by index; the shard manifests it joined are removed from the target.
/// Returns (samples in the merged manifest, samples the sweep has).
pub fn merge(dirs: &[PathBuf]) -> Result<(u64, u64)> {
    let Some((target, others)) = dirs.split_first() else {
        bail!("dataset merge needs at least one folder");
    };
    let read_id = |d: &Path| -> Result<DatasetEntry> {
        let p = d.join("dataset.json");
        let text = fs::read_to_string(&p)
            .with_context(|| format!("{}: not a dataset folder (no dataset.json)", d.display()))?;
        read_identity(&p, &text, "damaged")
    };
    let id = read_id(target)?;
    for d in others {
        let theirs = read_id(d)?;
        if theirs != id {
            bail!(
                "{} and {} hold different sweeps ({} {} vs {} {})",
                target.display(),
                d.display(),
                shown(&id.sweep),
                shown(&id.sweep_hash),
                shown(&theirs.sweep),
                shown(&theirs.sweep_hash)
            );
        }
    }
    let mut lines: BTreeMap<u64, String> = BTreeMap::new();
    let mut shard_counts = Vec::new();
    for d in dirs {
        for entry in fs::read_dir(d).with_context(|| format!("cannot read {}", d.display()))? {
            let name = entry?.file_name().to_string_lossy().into_owned();
            let shard = Shard::from_manifest_name(&name);
            if shard.is_none() && name != "manifest.jsonl" {
                continue;
            }
            if let Some(s) = shard {
                shard_counts.push(s.count);
            }
            let path = d.join(&name);
            for (i, line) in fs::read_to_string(&path)?.lines().enumerate() {
                let record: ManifestLine = serde_json::from_str(line).with_context(|| {
                    format!("{}:{}: damaged manifest line", path.display(), i + 1)
                })?;
                let index = record.index;
                if let Some(prev) = lines.insert(index, line.to_string()) {
                    if prev != line {
                        bail!(
                            "sample {index} appears twice with different records ({}): overlapping shards of different runs?",
                            path.display()
                        );
                    }
                }
            }
        }
    }
    shard_counts.sort_unstable();
    shard_counts.dedup();
    if shard_counts.len() > 1 {
        bail!(
            "the shard manifests were made with different shard counts ({shard_counts:?}); merge shards of one split"
        );
    }
    // Move the samples into the target.
    for d in others {
        let samples = d.join("samples");
        if !samples.is_dir() {
            continue;
        }
        fs::create_dir_all(target.join("samples"))?;
        for entry in fs::read_dir(&samples)? {
            let entry = entry?;
            let name = entry.file_name();
            let from = entry.path();
            if name.to_string_lossy().starts_with('.') || !is_complete(&from) {
                continue; // a temporary or interrupted sample
            }
            let to = target.join("samples").join(&name);
            if to.exists() {
                continue; // the same sample, rendered twice: identical by construction
            }
            if fs::rename(&from, &to).is_err() {
                copy_dir(&from, &to)?;
            }
        }
    }
    for (index, line) in &lines {
        if !is_complete(&target.join(sample_path(*index))) {
            bail!(
                "the manifests list sample {index}, but {} has no complete folder for it",
                target.join(sample_path(*index)).display()
            );
        }
        let _ = line;
    }
    let mut text = String::new();
    for line in lines.values() {
        text += line;
        text.push('\n');
    }
    write_atomically(&target.join("manifest.jsonl"), &text)?;
    for entry in fs::read_dir(target)? {
        let name = entry?.file_name().to_string_lossy().into_owned();
        if Shard::from_manifest_name(&name).is_some() {
            fs::remove_file(target.join(&name))?;
        }
    }
    Ok((lines.len() as u64, id.samples.unwrap_or(0)))
}

/// Copies a sample folder (when a rename crosses file systems), through a temporary name.
fn copy_dir(from: &Path, to: &Path) -> Result<()> {
    let tmp = to.with_extension(format!("copy-{}", std::process::id()));
    fs::create_dir_all(&tmp)?;
    copy_tree(from, &tmp)?;
    fs::rename(&tmp, to)?;
    Ok(())
}

/// Copies the folder `from` into the existing folder `to`, sub-folders (a sequence's frames)
/// included.
fn copy_tree(from: &Path, to: &Path) -> Result<()> {
    for entry in fs::read_dir(from)? {
        let entry = entry?;
        let target = to.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            fs::create_dir_all(&target)?;
            copy_tree(&entry.path(), &target)?;
        } else {
            fs::copy(entry.path(), &target)
                .with_context(|| format!("cannot copy {}", entry.path().display()))?;
        }
    }
    Ok(())
}
