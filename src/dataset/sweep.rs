//! Sweep files: what a dataset is made of. A sweep is a base scene plus axes; it expands, in a
//! fixed order, to a list of samples, each of which is a scene file of its own. Paper 1's unit is
//! the *run*: one container, liquid and level seen in `views_per_run` views along a camera path.
//!
//! ```toml
//! [sweep]
//! name = "quick"
//! seed = 7
//! max_samples = 10000           # more needs --yes
//!
//! [axes]
//! containers = [{ kind = "mug" }]          # [container] tables
//! liquids = ["water", "milk"]
//! fill_fractions = [0.5, 1.0]              # or { uniform = [0.2, 1.0], count = 4 }
//! lighting = [{ name = "dim", light = [{ kind = "point", position_m = [0.3, -0.2, 0.9], intensity_w_sr = [0.8, 0.8, 0.8] }] }]
//! sensor_profiles = ["kinect_v1"]
//! runs = 2
//! views_per_run = 3
//!
//! [path]                                   # the camera path of a run, from → to
//! angle_from_vertical_deg = [20.0, 50.0]
//! distance_m = [0.6, 0.8]
//! jitter_angle_deg = 1.0                   # hand-held pose noise (Gaussian σ, per view)
//!
//! [base]                                   # scene-file tables shared by every sample
//! sensor = { profile = "kinect_v1" }
//! render = { width_px = 320, height_px = 240, spp = 4 }
//! ```
//!
//! A sweep with a `[sequence]` table renders *sequences* instead of still samples (paper 2): each
//! run is one trial, a push with its distance, duration and direction drawn from the table's
//! ranges, rendered as `liquidsim sequence` would (`views_per_run` must then be 1):
//!
//! ```toml
//! [sequence]
//! frames = 500                             # at fps (30)
//! outputs = "depth"                        # or "all"
//! push = "human"                           # or "robot"
//! distance_m = [0.004, 0.008]              # each trial draws uniformly in [lo, hi]
//! # or, in place of distance_m: a share of what each container allows (slosh.peak_fraction)
//! # peak_fraction = [0.6, 0.95]
//! duration_s = [0.12, 0.2]                 # default: the push kind's own
//! direction_deg = [0.0, 360.0]             # default [0, 0]
//! back_and_forth = true                    # out and back (paper 2's slide); default false
//! ```
//!
//! Expansion order: container, liquid, level, lighting, sensor profile, run, view; the sample index
//! is the position in that order. Every random draw is a hash of (sweep seed, what it is for,
//! index), so a sample depends on the sweep and its index alone.
// Input reaches these modules: no panicking shortcuts outside tests (issue 23).
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

use crate::input::{read_text_limited, sanitize_message, user_text};
use crate::rng::{pcg_hash, SampleRng};
use crate::scene::{line_col, KeyIndex};
use anyhow::Result;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Default sample limit above which a sweep needs `--yes`.
pub const DEFAULT_MAX_SAMPLES: u64 = 10_000;

/// Largest sweep file read, bytes (pipes and devices included).
pub const MAX_SWEEP_BYTES: u64 = 1 << 20;

/// Most fill levels of a `{ uniform, count }` axis (or a list): checked before the levels are
/// drawn (`count = 4000000000` once allocated 16 GB before `max_samples` was looked at).
pub const MAX_FILL_LEVELS: u64 = 100_000;

/// Most samples any sweep may expand to, `--yes` or not: sample indices and seeds are hashed
/// as 32-bit halves, and 4·10⁹ renders is beyond any dataset.
pub const MAX_SWEEP_SAMPLES: u64 = 1 << 32;

/// The sweep file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SweepDesc {
    /// Name and seed.
    pub sweep: SweepMeta,
    /// What varies.
    pub axes: Axes,
    /// The camera path of each run.
    #[serde(default)]
    pub path: PathDesc,
    /// Scene-file tables every sample starts from (`container`, `liquid`, `camera.position_m`
    /// and `render.seed` are set by the sweep and must not be given here).
    #[serde(default)]
    pub base: toml::Table,
    /// Render every run as a pushed sequence (paper 2) instead of still views.
    pub sequence: Option<SequenceSweep>,
}

/// `[sequence]`: each run is a trial, a push drawn from these ranges.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SequenceSweep {
    /// Frames per trial. Paper 2 records 500.
    pub frames: u32,
    /// Frame rate, Hz. Default 30 (the Kinect's).
    #[serde(default = "thirty")]
    pub fps: f64,
    /// What each frame writes. Default `depth` (what paper 2's estimator reads).
    #[serde(default = "depth_outputs")]
    pub outputs: crate::pipeline::SequenceOutputs,
    /// `human` or `robot`.
    pub push: crate::scene::desc::PushKind,
    /// Push distance range, metres; each trial draws uniformly in [lo, hi].
    #[serde(default, deserialize_with = "crate::scene::strict::option_array")]
    pub distance_m: Option<[f32; 2]>,
    /// In place of `distance_m`: each trial pushes as hard as a fraction drawn uniformly in
    /// [lo, hi] ⊂ (0, 1) of the highest wall elevation its container allows (scene
    /// `slosh.peak_fraction`), so that small and large containers slosh alike.
    #[serde(default, deserialize_with = "crate::scene::strict::option_array")]
    pub peak_fraction: Option<[f32; 2]>,
    /// Push duration range, seconds. Default: the push kind's (0.15 s human, 0.6 s robot).
    #[serde(default, deserialize_with = "crate::scene::strict::option_array")]
    pub duration_s: Option<[f32; 2]>,
    /// Push direction range, degrees from +x. Default [0, 0].
    #[serde(default)]
    #[serde(deserialize_with = "crate::scene::strict::array")]
    pub direction_deg: [f32; 2],
    /// Radial modes in the model, 1–12. Default 4.
    #[serde(default = "four")]
    pub modes: u32,
    /// Boundary-layer surface factor, 1–3. Default 1.
    #[serde(default = "one")]
    pub surface_factor: f32,
    /// Push out and back again (paper 2's movement). Default false.
    #[serde(default)]
    pub back_and_forth: bool,
}

fn thirty() -> f64 {
    30.0
}
fn four() -> u32 {
    4
}
fn one() -> f32 {
    1.0
}
fn depth_outputs() -> crate::pipeline::SequenceOutputs {
    crate::pipeline::SequenceOutputs::Depth
}

/// One trial's push, drawn from [`SequenceSweep`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrialPush {
    /// Distance, metres (`None`: set by `peak_fraction`).
    pub distance_m: Option<f32>,
    /// Fraction of the highest wall elevation the container allows (`None`: set by distance).
    pub peak_fraction: Option<f32>,
    /// Duration, seconds (`None`: the push kind's default).
    pub duration_s: Option<f32>,
    /// Direction, degrees from +x.
    pub direction_deg: f32,
}

/// `[sweep]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SweepMeta {
    /// Name of the dataset (recorded in `dataset.json`).
    pub name: String,
    /// Seed of every random draw and of every sample's render seed.
    pub seed: u32,
    /// Largest expansion accepted without `--yes`. Default 10 000.
    #[serde(default = "default_max")]
    pub max_samples: u64,
}

fn default_max() -> u64 {
    DEFAULT_MAX_SAMPLES
}

/// `[axes]`: the cartesian product (and seeded draws) the dataset covers.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Axes {
    /// `[container]` tables.
    pub containers: Vec<toml::Table>,
    /// Liquid names from the library.
    pub liquids: Vec<String>,
    /// Fill levels, fractions of "full" (2 cm below the rim).
    pub fill_fractions: FillAxis,
    /// Lighting presets; empty: the base scene's lights.
    #[serde(default)]
    pub lighting: Vec<LightingPreset>,
    /// Sensor profiles (`kinect_v1`, `xtion`); empty: the base scene's `[sensor]` as it is.
    #[serde(default)]
    pub sensor_profiles: Vec<String>,
    /// Runs per combination.
    pub runs: u32,
    /// Views per run.
    pub views_per_run: u32,
}

/// Fill levels: a list, or `count` seeded uniform draws in `uniform = [lo, hi]`.
#[derive(Clone, Debug, PartialEq)]
pub enum FillAxis {
    /// These levels.
    List(Vec<f32>),
    /// `count` levels drawn uniformly in [lo, hi] (seeded).
    Uniform {
        /// [lo, hi].
        uniform: [f32; 2],
        /// How many.
        count: u32,
        /// One draw in each of `count` equal parts of [lo, hi] (in order), so that the levels
        /// span the range as a list would: four free draws can all land in its upper half.
        stratified: bool,
    },
}

/// Read by hand rather than `#[serde(untagged)]`: an untagged enum accepts unknown keys
/// (`{ uniform, count, seed }` lost the `seed`) and reports every mistake as "did not match any
/// variant".
impl<'de> Deserialize<'de> for FillAxis {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = FillAxis;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "a list of fill fractions or { uniform = [lo, hi], count = n[, stratified = true] }",
                )
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<FillAxis, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element::<f32>()? {
                    if v.len() as u64 >= MAX_FILL_LEVELS {
                        return Err(serde::de::Error::custom(format!(
                            "more than {MAX_FILL_LEVELS} fill levels"
                        )));
                    }
                    v.push(x);
                }
                Ok(FillAxis::List(v))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<FillAxis, A::Error> {
                const FIELDS: &[&str] = &["uniform", "count", "stratified"];
                let (mut uniform, mut count, mut stratified) = (None, None, None);
                while let Some(key) = map.next_key::<String>()? {
                    match key.as_str() {
                        "uniform" if uniform.is_none() => {
                            uniform =
                                Some(map.next_value::<crate::scene::strict::Exact<f32, 2>>()?.0)
                        }
                        "count" if count.is_none() => count = Some(map.next_value::<u32>()?),
                        "stratified" if stratified.is_none() => {
                            stratified = Some(map.next_value::<bool>()?)
                        }
                        "uniform" | "count" | "stratified" => {
                            return Err(serde::de::Error::custom(format!(
                                "duplicate field `{key}`"
                            )))
                        }
                        _ => {
                            return Err(serde::de::Error::unknown_field(
                                &crate::input::user_text(&key),
                                FIELDS,
                            ))
                        }
                    }
                }
                Ok(FillAxis::Uniform {
                    uniform: uniform.ok_or_else(|| serde::de::Error::missing_field("uniform"))?,
                    count: count.ok_or_else(|| serde::de::Error::missing_field("count"))?,
                    stratified: stratified.unwrap_or(false),
                })
            }
        }
        d.deserialize_any(V)
    }
}

/// A lighting preset: replaces the base scene's `[[light]]` list and/or `[environment]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LightingPreset {
    /// Name (recorded in the manifest).
    pub name: String,
    /// `[[light]]` tables.
    pub light: Option<Vec<toml::Table>>,
    /// `[environment]` table.
    pub environment: Option<toml::Table>,
}

/// `[path]`: the camera orbit of a run, interpolated linearly from the first to the last view,
/// with optional hand-held noise.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PathDesc {
    /// Viewing angle from the vertical at the first and last view, degrees. Default [30, 30].
    #[serde(deserialize_with = "crate::scene::strict::array")]
    pub angle_from_vertical_deg: [f32; 2],
    /// Distance to the target, metres. Default [0.7, 0.7].
    #[serde(deserialize_with = "crate::scene::strict::array")]
    pub distance_m: [f32; 2],
    /// Azimuth around the container, degrees. Default [-90, -90].
    #[serde(deserialize_with = "crate::scene::strict::array")]
    pub azimuth_deg: [f32; 2],
    /// Each run's azimuth is offset by a seeded uniform draw in ±spread/2, degrees. Default 0.
    pub run_azimuth_spread_deg: f32,
    /// Hand-held noise per view: Gaussian σ of the angle, degrees. Default 0.
    pub jitter_angle_deg: f32,
    /// Gaussian σ of the azimuth, degrees. Default 0.
    pub jitter_azimuth_deg: f32,
    /// Gaussian σ of the distance, metres. Default 0.
    pub jitter_distance_m: f32,
}

impl Default for PathDesc {
    fn default() -> Self {
        PathDesc {
            angle_from_vertical_deg: [30.0, 30.0],
            distance_m: [0.7, 0.7],
            azimuth_deg: [-90.0, -90.0],
            run_azimuth_spread_deg: 0.0,
            jitter_angle_deg: 0.0,
            jitter_azimuth_deg: 0.0,
            jitter_distance_m: 0.0,
        }
    }
}

/// One sample of the expansion.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleSpec {
    /// Position in the expansion.
    pub index: u64,
    /// Index into `axes.containers`.
    pub container: usize,
    /// Liquid name.
    pub liquid: String,
    /// Index of the level in the fill axis.
    pub level: usize,
    /// Fill fraction of "full".
    pub fill_fraction: f32,
    /// Lighting preset name ("base" when the axis is empty).
    pub lighting: String,
    /// Sensor profile ("base" when the axis is empty).
    pub sensor_profile: String,
    /// Run number within its combination, and the run's global number.
    pub run: u32,
    /// Global run number (the expansion's run counter).
    pub run_index: u64,
    /// View within the run.
    pub view: u32,
    /// Render seed.
    pub seed: u32,
    /// Camera angle from the vertical, degrees.
    pub angle_deg: f32,
    /// Camera azimuth, degrees.
    pub azimuth_deg: f32,
    /// Camera distance, metres.
    pub distance_m: f32,
    /// The trial's push, for a sequence sweep.
    pub push: Option<TrialPush>,
}

/// A loaded, validated sweep.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The file it came from.
    pub path: PathBuf,
    /// Its parsed content.
    pub desc: SweepDesc,
    /// FNV-1a hash of the file's bytes: identifies the sweep a dataset folder belongs to.
    pub hash: String,
    fills: Vec<f32>,
    /// The file's text and where its keys are, to locate per-sample errors.
    text: String,
    keys: KeyIndex,
}

/// The sweep file being checked: errors name it with the line and column of the key.
struct SweepSource<'a> {
    path: &'a Path,
    text: &'a str,
    keys: &'a KeyIndex,
}

impl SweepSource<'_> {
    /// `file:line:col: ` of `field` (or its closest given parent), `file: ` when not found.
    fn at(&self, field: &str) -> String {
        match self.keys.position(self.text, field) {
            (Some(l), Some(c)) => format!("{}:{l}:{c}", self.path.display()),
            _ => self.path.display().to_string(),
        }
    }
}

/// Stream ids of the sweep's random draws.
const DRAW_FILL: u32 = 1;
const DRAW_RUN: u32 = 2;
const DRAW_VIEW: u32 = 3;
const DRAW_SEED: u32 = 4;
const DRAW_PUSH: u32 = 5;

fn invalid(src: &SweepSource, field: &str, message: impl std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("{}: {field}: {message}", src.at(field))
}

impl Sweep {
    /// Reads and validates the sweep at `path`.
    pub fn load(path: &Path) -> Result<Sweep> {
        let text = read_text_limited(path, MAX_SWEEP_BYTES)
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let keys = KeyIndex::new(&text);
        let desc: SweepDesc = toml::from_str(&text).map_err(|e| {
            let raw = e.message().trim();
            let message = sanitize_message(raw);
            let offset = keys
                .unknown_key(raw, e.span())
                .map(|(_, off)| off)
                .or(e.span().map(|s| s.start));
            let at = offset.map_or(String::new(), |off| {
                let (line, col) = line_col(&text, off);
                format!("{line}:{col}: ")
            });
            let field = offset.map(|off| keys.path_at(off)).unwrap_or_default();
            let field = if field.is_empty() {
                String::new()
            } else {
                format!("{field}: ")
            };
            anyhow::anyhow!("{}:{at}{field}{message}", path.display())
        })?;
        let hash = format!("{:016x}", fnv1a(text.as_bytes()));
        let src = SweepSource {
            path,
            text: &text,
            keys: &keys,
        };
        let fills = validate(&src, &desc)?;
        Ok(Sweep {
            path: path.to_path_buf(),
            desc,
            hash,
            fills,
            text,
            keys,
        })
    }

    /// Folder that relative asset paths of the base scene resolve against.
    pub fn asset_dir(&self) -> &Path {
        self.path.parent().unwrap_or(Path::new("."))
    }

    /// Number of samples the sweep expands to (at most [`MAX_SWEEP_SAMPLES`], checked on
    /// loading).
    pub fn len(&self) -> u64 {
        expansion_len(&self.desc.axes, self.fills.len() as u64).unwrap_or(u64::MAX)
    }

    /// Whether the sweep expands to nothing.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The sample at position `index` of the expansion.
    pub fn sample(&self, index: u64) -> SampleSpec {
        let a = &self.desc.axes;
        let views = a.views_per_run as u64;
        let view = (index % views) as u32;
        let mut rest = index / views;
        let run = (rest % a.runs as u64) as u32;
        let run_index = rest;
        rest /= a.runs as u64;
        let n_sensor = a.sensor_profiles.len().max(1) as u64;
        let sensor = (rest % n_sensor) as usize;
        rest /= n_sensor;
        let n_light = a.lighting.len().max(1) as u64;
        let lighting = (rest % n_light) as usize;
        rest /= n_light;
        let level = (rest % self.fills.len() as u64) as usize;
        rest /= self.fills.len() as u64;
        let liquid = (rest % a.liquids.len() as u64) as usize;
        let container = (rest / a.liquids.len() as u64) as usize;

        let p = &self.desc.path;
        let seed = self.desc.sweep.seed;
        let t = if views > 1 {
            view as f32 / (views - 1) as f32
        } else {
            0.0
        };
        let lerp = |r: [f32; 2]| r[0] + t * (r[1] - r[0]);
        let mut run_rng =
            SampleRng::new(seed, DRAW_RUN, run_index as u32, (run_index >> 32) as u32);
        let offset = (run_rng.next_f32() - 0.5) * p.run_azimuth_spread_deg;
        let mut view_rng = SampleRng::new(seed, DRAW_VIEW, index as u32, (index >> 32) as u32);
        let angle = (lerp(p.angle_from_vertical_deg)
            + p.jitter_angle_deg * view_rng.next_gaussian())
        .clamp(0.0, 89.0);
        let azimuth =
            lerp(p.azimuth_deg) + offset + p.jitter_azimuth_deg * view_rng.next_gaussian();
        let distance =
            (lerp(p.distance_m) + p.jitter_distance_m * view_rng.next_gaussian()).max(0.05);
        SampleSpec {
            index,
            container,
            liquid: a.liquids[liquid].clone(),
            level,
            fill_fraction: self.fills[level],
            lighting: a
                .lighting
                .get(lighting)
                .map_or("base".to_string(), |l| l.name.clone()),
            sensor_profile: a
                .sensor_profiles
                .get(sensor)
                .cloned()
                .unwrap_or_else(|| "base".to_string()),
            run,
            run_index,
            view,
            seed: pcg_hash(
                seed ^ pcg_hash(
                    DRAW_SEED ^ pcg_hash(index as u32 ^ pcg_hash((index >> 32) as u32)),
                ),
            ),
            angle_deg: angle,
            azimuth_deg: azimuth,
            distance_m: distance,
            push: self.desc.sequence.as_ref().map(|q| {
                let mut rng =
                    SampleRng::new(seed, DRAW_PUSH, run_index as u32, (run_index >> 32) as u32);
                let mut draw = |r: [f32; 2]| r[0] + rng.next_f32() * (r[1] - r[0]);
                TrialPush {
                    distance_m: q.distance_m.map(&mut draw),
                    peak_fraction: q.peak_fraction.map(&mut draw),
                    duration_s: q.duration_s.map(&mut draw),
                    direction_deg: draw(q.direction_deg),
                }
            }),
        }
    }

    /// The scene file of sample `s`: the base tables with the sample's container, liquid, level,
    /// lighting, sensor profile, camera pose and seed set.
    pub fn scene_text(&self, s: &SampleSpec) -> String {
        use toml::Value;
        let a = &self.desc.axes;
        let mut doc = self.desc.base.clone();
        doc.insert(
            "container".into(),
            Value::Table(a.containers[s.container].clone()),
        );
        let mut liquid = match doc.remove("liquid") {
            Some(Value::Table(t)) => t,
            _ => toml::Table::new(),
        };
        liquid.insert("name".into(), Value::String(s.liquid.clone()));
        liquid.insert("fill_fraction".into(), Value::Float(s.fill_fraction as f64));
        doc.insert("liquid".into(), Value::Table(liquid));
        let table = |doc: &mut toml::Table, key: &str| -> toml::Table {
            match doc.remove(key) {
                Some(Value::Table(t)) => t,
                _ => toml::Table::new(),
            }
        };
        let mut camera = table(&mut doc, "camera");
        camera.insert(
            "angle_from_vertical_deg".into(),
            Value::Float(s.angle_deg as f64),
        );
        camera.insert("distance_m".into(), Value::Float(s.distance_m as f64));
        camera.insert("azimuth_deg".into(), Value::Float(s.azimuth_deg as f64));
        doc.insert("camera".into(), Value::Table(camera));
        let mut render = table(&mut doc, "render");
        render.insert("seed".into(), Value::Integer(s.seed as i64));
        doc.insert("render".into(), Value::Table(render));
        if let Some(preset) = a.lighting.iter().find(|l| l.name == s.lighting) {
            if let Some(lights) = &preset.light {
                doc.insert(
                    "light".into(),
                    Value::Array(lights.iter().cloned().map(Value::Table).collect()),
                );
            }
            if let Some(env) = &preset.environment {
                doc.insert("environment".into(), Value::Table(env.clone()));
            }
        }
        if s.sensor_profile != "base" {
            let mut sensor = table(&mut doc, "sensor");
            sensor.insert("profile".into(), Value::String(s.sensor_profile.clone()));
            doc.insert("sensor".into(), Value::Table(sensor));
        }
        if let (Some(q), Some(p)) = (&self.desc.sequence, s.push) {
            let mut slosh = toml::Table::new();
            let kind = match q.push {
                crate::scene::desc::PushKind::Human => "human",
                crate::scene::desc::PushKind::Robot => "robot",
            };
            slosh.insert("push".into(), Value::String(kind.into()));
            if let Some(d) = p.distance_m {
                slosh.insert("distance_m".into(), Value::Float(d as f64));
            }
            if let Some(f) = p.peak_fraction {
                slosh.insert("peak_fraction".into(), Value::Float(f as f64));
            }
            if let Some(d) = p.duration_s {
                slosh.insert("duration_s".into(), Value::Float(d as f64));
            }
            slosh.insert("direction_deg".into(), Value::Float(p.direction_deg as f64));
            slosh.insert("modes".into(), Value::Integer(q.modes as i64));
            slosh.insert(
                "surface_factor".into(),
                Value::Float(q.surface_factor as f64),
            );
            slosh.insert("back_and_forth".into(), Value::Boolean(q.back_and_forth));
            doc.insert("slosh".into(), Value::Table(slosh));
        }
        // A table parsed from TOML always serialises back.
        #[allow(clippy::expect_used)]
        toml::to_string(&doc).expect("a TOML table always serialises")
    }
}

impl Sweep {
    /// Loads the scene of sample `s` (its text and the compiled scene). An error names the
    /// sweep file, the line and column of the sweep key the bad value came from (an
    /// `axes.containers` entry, `[base]`, `[path]`, a lighting preset, `[sequence]`), that
    /// key, the problem, and which sample and scene field it was.
    pub fn load_sample_scene(&self, s: &SampleSpec) -> Result<(String, crate::scene::Scene)> {
        let text = self.scene_text(s);
        let origin = PathBuf::from(format!("{} (sample {})", self.path.display(), s.index));
        let overrides = crate::scene::Overrides::default();
        let scene = crate::scene::load_text(&text, &origin, self.asset_dir(), &overrides)
            .map_err(|e| self.sample_error(s, &e.field, &e.message))?;
        Ok((text, scene))
    }

    /// A problem of sample `s`'s scene field `field` (dotted, as the scene loader names it),
    /// located at the sweep key that set it.
    pub fn sample_error(&self, s: &SampleSpec, field: &str, message: &str) -> anyhow::Error {
        let key = self.sweep_key_of(s, field);
        let src = SweepSource {
            path: &self.path,
            text: &self.text,
            keys: &self.keys,
        };
        let scene_field = if field.is_empty() {
            String::new()
        } else {
            format!("; scene field {field}")
        };
        anyhow::anyhow!(
            "{}: {key}: {message} (sample {}: {} {} at {:.2} of full, run {}, view {}{scene_field})",
            src.at(&key),
            s.index,
            user_text(
                self.desc.axes.containers[s.container]
                    .get("kind")
                    .and_then(|k| k.as_str())
                    .unwrap_or("?")
            ),
            s.liquid,
            s.fill_fraction,
            s.run,
            s.view
        )
    }

    /// The sweep key that sets scene field `field` of sample `s` (`container.kind` →
    /// `axes.containers[1].kind`, `camera.distance_m` → `path.distance_m`, ...).
    fn sweep_key_of(&self, s: &SampleSpec, field: &str) -> String {
        let (head, rest) = match field.find(['.', '[']) {
            Some(i) => (&field[..i], &field[i..]),
            None => (field, ""),
        };
        let a = &self.desc.axes;
        let preset = a.lighting.iter().position(|l| l.name == s.lighting);
        let from_preset = |has: bool| match (preset, has) {
            (Some(i), true) => Some(format!("axes.lighting[{i}]")),
            _ => None,
        };
        match head {
            "container" => format!("axes.containers[{}]{rest}", s.container),
            "liquid" => match rest {
                ".name" => {
                    let i = a.liquids.iter().position(|l| *l == s.liquid).unwrap_or(0);
                    format!("axes.liquids[{i}]")
                }
                ".fill_fraction" | "" => match a.fill_fractions {
                    FillAxis::List(_) => format!("axes.fill_fractions[{}]", s.level),
                    FillAxis::Uniform { .. } => "axes.fill_fractions".to_string(),
                },
                _ => format!("base.liquid{rest}"),
            },
            "camera" => match rest {
                ".angle_from_vertical_deg" | ".distance_m" | ".azimuth_deg" => {
                    format!("path{rest}")
                }
                _ => format!("base.camera{rest}"),
            },
            "render" if rest == ".seed" => "sweep.seed".to_string(),
            "light" => match from_preset(preset.is_some_and(|i| a.lighting[i].light.is_some())) {
                Some(p) => format!("{p}.light{rest}"),
                None => format!("base.light{rest}"),
            },
            "environment" => {
                match from_preset(preset.is_some_and(|i| a.lighting[i].environment.is_some())) {
                    Some(p) => format!("{p}.environment{rest}"),
                    None => format!("base.environment{rest}"),
                }
            }
            "sensor" if rest == ".profile" && s.sensor_profile != "base" => {
                let i = a
                    .sensor_profiles
                    .iter()
                    .position(|p| *p == s.sensor_profile)
                    .unwrap_or(0);
                format!("axes.sensor_profiles[{i}]")
            }
            "slosh" => match rest {
                ".push" | ".distance_m" | ".peak_fraction" | ".duration_s" | ".direction_deg"
                | ".modes" | ".surface_factor" | ".back_and_forth" => format!("sequence{rest}"),
                _ => "sequence".to_string(),
            },
            "" => "base".to_string(),
            _ => format!("base.{field}"),
        }
    }
}

/// The product of every axis' length (checked: `None` on overflow).
fn expansion_len(a: &Axes, fills: u64) -> Option<u64> {
    [
        a.containers.len() as u64,
        a.liquids.len() as u64,
        fills,
        a.lighting.len().max(1) as u64,
        a.sensor_profiles.len().max(1) as u64,
        a.runs as u64,
        a.views_per_run as u64,
    ]
    .iter()
    .try_fold(1u64, |n, &k| n.checked_mul(k))
}

/// Checks what serde cannot; returns the fill levels.
fn validate(path: &SweepSource, d: &SweepDesc) -> Result<Vec<f32>> {
    if d.sweep.name.trim().is_empty() {
        return Err(invalid(path, "sweep.name", "must not be empty"));
    }
    check_base(path, &d.base)?;
    check_axes(path, &d.axes)?;
    let fills = fill_levels(path, d)?;
    if let Some(q) = &d.sequence {
        validate_sequence(path, d, q)?;
    } else if d.base.contains_key("slosh") {
        return Err(invalid(
            path,
            "base.slosh",
            "a still-sample sweep renders no pushes; give a [sequence] table to sweep sequences",
        ));
    }
    check_camera_path(path, &d.path)?;
    Ok(fills)
}

/// `[base]` leaves to the sweep what the sweep sets per sample: the container and liquid, the
/// camera pose and the seed.
fn check_base(path: &SweepSource, base: &toml::Table) -> Result<()> {
    for key in ["container", "liquid"] {
        if base.contains_key(key) {
            return Err(invalid(
                path,
                &format!("base.{key}"),
                "is set per sample by [axes]; remove it from [base]",
            ));
        }
    }
    if let Some(toml::Value::Table(cam)) = base.get("camera") {
        for key in [
            "position_m",
            "look_at_m",
            "angle_from_vertical_deg",
            "distance_m",
            "azimuth_deg",
        ] {
            if cam.contains_key(key) {
                return Err(invalid(
                    path,
                    &format!("base.camera.{key}"),
                    "the camera pose comes from [path]; remove it from [base]",
                ));
            }
        }
    }
    if let Some(toml::Value::Table(render)) = base.get("render") {
        if render.contains_key("seed") {
            return Err(invalid(
                path,
                "base.render.seed",
                "every sample's seed comes from sweep.seed and its index; remove it",
            ));
        }
    }
    Ok(())
}

/// Every liquid and sensor profile of `[axes]` is known, and the lighting presets are distinct.
fn check_axes(path: &SweepSource, a: &Axes) -> Result<()> {
    for (i, name) in a.liquids.iter().enumerate() {
        if crate::scene::liquids::by_name(name).is_none() {
            return Err(invalid(
                path,
                &format!("axes.liquids[{i}]"),
                format!(
                    "unknown liquid \"{}\"; known: {}",
                    user_text(name),
                    crate::scene::liquids::names().join(", ")
                ),
            ));
        }
    }
    for (i, p) in a.sensor_profiles.iter().enumerate() {
        if !matches!(p.as_str(), "kinect_v1" | "xtion") {
            return Err(invalid(
                path,
                &format!("axes.sensor_profiles[{i}]"),
                format!(
                    "unknown profile \"{}\"; known: kinect_v1, xtion",
                    user_text(p)
                ),
            ));
        }
    }
    let mut names: Vec<&str> = a.lighting.iter().map(|l| l.name.as_str()).collect();
    names.sort_unstable();
    if names.windows(2).any(|w| w[0] == w[1]) || names.contains(&"base") {
        return Err(invalid(
            path,
            "axes.lighting",
            "preset names must be distinct and not \"base\"",
        ));
    }
    Ok(())
}

/// The fill levels of `[axes]` (a list, or `count` uniform draws from the sweep's seed, one per
/// equal part of the range when stratified), each a fraction of full; refused before anything
/// is allocated when the sweep would be too large.
fn fill_levels(path: &SweepSource, d: &SweepDesc) -> Result<Vec<f32>> {
    let a = &d.axes;
    let levels = match &a.fill_fractions {
        FillAxis::List(v) => v.len() as u64,
        FillAxis::Uniform { count, .. } => *count as u64,
    };
    if levels > MAX_FILL_LEVELS {
        return Err(invalid(
            path,
            "axes.fill_fractions",
            format!("{levels} fill levels; at most {MAX_FILL_LEVELS}"),
        ));
    }
    // Before anything is allocated per level or sample: the whole expansion's size.
    match expansion_len(a, levels) {
        Some(n) if n <= MAX_SWEEP_SAMPLES => {}
        n => {
            let n = n.map_or("more than 2^64".to_string(), |n| n.to_string());
            return Err(invalid(
                path,
                "axes",
                format!(
                    "the axes expand to {n} samples; no sweep may exceed {MAX_SWEEP_SAMPLES} (not even with --yes)"
                ),
            ));
        }
    }
    let fills = match &a.fill_fractions {
        FillAxis::List(v) => v.clone(),
        FillAxis::Uniform {
            uniform,
            count,
            stratified,
        } => {
            let ordered = uniform.iter().all(|x| x.is_finite()) && uniform[0] <= uniform[1];
            if !ordered {
                return Err(invalid(
                    path,
                    "axes.fill_fractions.uniform",
                    "needs finite lo <= hi",
                ));
            }
            (0..*count)
                .map(|k| {
                    let mut rng = SampleRng::new(d.sweep.seed, DRAW_FILL, k, 0);
                    let u = rng.next_f32();
                    // Stratified: draw k lies in the k-th of `count` equal parts.
                    let t = if *stratified {
                        ((k as f32 + u) / *count as f32).min(1.0)
                    } else {
                        u
                    };
                    uniform[0] + t * (uniform[1] - uniform[0])
                })
                .collect()
        }
    };
    for (i, f) in fills.iter().enumerate() {
        if !(f.is_finite() && (0.0..=1.0).contains(f)) {
            return Err(invalid(
                path,
                &format!("axes.fill_fractions[{i}]"),
                format!("must be a fraction of full in [0, 1] (got {f})"),
            ));
        }
    }
    Ok(fills)
}

/// The camera path's angles, distances and jitters are finite and within their ranges.
fn check_camera_path(path: &SweepSource, p: &PathDesc) -> Result<()> {
    for (field, v) in [
        ("path.angle_from_vertical_deg", p.angle_from_vertical_deg),
        ("path.distance_m", p.distance_m),
        ("path.azimuth_deg", p.azimuth_deg),
    ] {
        if !v.iter().all(|x| x.is_finite()) {
            return Err(invalid(path, field, "must be finite"));
        }
    }
    if !p
        .angle_from_vertical_deg
        .iter()
        .all(|a| (0.0..90.0).contains(a))
    {
        return Err(invalid(
            path,
            "path.angle_from_vertical_deg",
            "must lie in [0, 90) degrees",
        ));
    }
    let far = crate::scene::build::MAX_CAMERA_DISTANCE_M;
    if !p.distance_m.iter().all(|d| *d > 0.05 && *d <= far) {
        return Err(invalid(
            path,
            "path.distance_m",
            format!(
                "must lie above 0.05 m and at most {far} m (got {:?})",
                p.distance_m
            ),
        ));
    }
    if !p.azimuth_deg.iter().all(|a| (-3600.0..=3600.0).contains(a)) {
        return Err(invalid(
            path,
            "path.azimuth_deg",
            format!(
                "must lie in [-3600, 3600] degrees (got {:?})",
                p.azimuth_deg
            ),
        ));
    }
    for (field, v, hi) in [
        (
            "path.run_azimuth_spread_deg",
            p.run_azimuth_spread_deg,
            360.0,
        ),
        ("path.jitter_angle_deg", p.jitter_angle_deg, 90.0),
        ("path.jitter_azimuth_deg", p.jitter_azimuth_deg, 360.0),
        ("path.jitter_distance_m", p.jitter_distance_m, 1.0),
    ] {
        if !(v.is_finite() && (0.0..=hi).contains(&v)) {
            return Err(invalid(
                path,
                field,
                format!("must lie in [0, {hi}] (got {v})"),
            ));
        }
    }
    Ok(())
}

/// Checks a `[sequence]` table and what it implies for the rest of the sweep.
fn validate_sequence(path: &SweepSource, d: &SweepDesc, q: &SequenceSweep) -> Result<()> {
    if d.base.contains_key("slosh") {
        return Err(invalid(
            path,
            "base.slosh",
            "is set per trial by [sequence]; remove it from [base]",
        ));
    }
    if d.axes.views_per_run != 1 {
        return Err(invalid(
            path,
            "axes.views_per_run",
            format!(
                "a sequence sweep films each trial from one camera: must be 1 (got {})",
                d.axes.views_per_run
            ),
        ));
    }
    if !(1..=100_000).contains(&q.frames) {
        return Err(invalid(
            path,
            "sequence.frames",
            format!("must be 1–100000 (got {})", q.frames),
        ));
    }
    if !(q.fps.is_finite() && q.fps > 0.0 && q.fps <= 1000.0) {
        return Err(invalid(
            path,
            "sequence.fps",
            format!("must lie in (0, 1000] Hz (got {})", q.fps),
        ));
    }
    match (q.distance_m, q.peak_fraction) {
        (Some(_), Some(_)) => {
            return Err(invalid(
                path,
                "sequence.peak_fraction",
                "give either distance_m or peak_fraction, not both",
            ))
        }
        (None, None) => {
            return Err(invalid(
                path,
                "sequence.distance_m",
                "missing: give the push's distance_m range (or a peak_fraction range)",
            ))
        }
        _ => {}
    }
    if let Some(f) = q.peak_fraction {
        if !(f.iter().all(|x| *x > 0.0 && *x < 1.0) && f[0] <= f[1]) {
            return Err(invalid(
                path,
                "sequence.peak_fraction",
                format!("needs lo <= hi within (0, 1) (got {f:?})"),
            ));
        }
    }
    let ranges = [
        ("sequence.distance_m", q.distance_m, -0.5, 0.5),
        ("sequence.duration_s", q.duration_s, 1e-3, 30.0),
        (
            "sequence.direction_deg",
            Some(q.direction_deg),
            -3600.0,
            3600.0,
        ),
    ];
    for (field, r, lo, hi) in ranges {
        let Some(r) = r else { continue };
        if !(r.iter().all(|x| x.is_finite() && (lo..=hi).contains(x)) && r[0] <= r[1]) {
            return Err(invalid(
                path,
                field,
                format!("needs finite lo <= hi within [{lo}, {hi}] (got {r:?})"),
            ));
        }
    }
    if !(1..=12).contains(&q.modes) {
        return Err(invalid(
            path,
            "sequence.modes",
            format!("must be 1–12 (got {})", q.modes),
        ));
    }
    if !(q.surface_factor.is_finite() && (1.0..=3.0).contains(&q.surface_factor)) {
        return Err(invalid(
            path,
            "sequence.surface_factor",
            format!("must lie in [1, 3] (got {})", q.surface_factor),
        ));
    }
    Ok(())
}

/// FNV-1a, 64 bit: a stable fingerprint of the sweep file (not a security hash).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SWEEP: &str = r#"
[sweep]
name = "t"
seed = 5
[axes]
containers = [{ kind = "mug" }, { kind = "bowl" }]
liquids = ["water", "milk", "cola"]
fill_fractions = { uniform = [0.2, 0.9], count = 2 }
lighting = [{ name = "a" }, { name = "b", environment = { radiance_rgb = [0.1, 0.1, 0.1] } }]
runs = 2
views_per_run = 3
[path]
run_azimuth_spread_deg = 40.0
"#;

    fn sweep() -> Sweep {
        static NEXT: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dir =
            std::env::temp_dir().join(format!("liquidsim-sweep-test-{}-{n}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.toml");
        std::fs::write(&path, SWEEP).unwrap();
        let s = Sweep::load(&path).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        s
    }

    #[test]
    fn expansion_visits_every_combination_once_in_order() {
        let s = sweep();
        assert_eq!(s.len(), 2 * 3 * 2 * 2 * 2 * 3);
        let mut seen = std::collections::BTreeSet::new();
        for k in 0..s.len() {
            let x = s.sample(k);
            assert_eq!(x.index, k);
            assert!(seen.insert((
                x.container,
                x.liquid.clone(),
                x.level,
                x.lighting.clone(),
                x.run,
                x.view
            )));
            // The run counter advances once per `views_per_run` samples.
            assert_eq!(x.run_index, k / 3);
            assert!((0.2..=0.9).contains(&x.fill_fraction));
            // One run keeps its azimuth offset across its views; the offset stays in ±20°.
            assert!((x.azimuth_deg + 90.0).abs() <= 20.0);
            assert_eq!(x.azimuth_deg, s.sample(x.run_index * 3).azimuth_deg);
        }
        // Seeds differ between samples and are a function of the index alone.
        let seeds: std::collections::BTreeSet<u32> =
            (0..s.len()).map(|k| s.sample(k).seed).collect();
        assert_eq!(seeds.len() as u64, s.len());
        assert_eq!(sweep().sample(17), s.sample(17));
    }

    #[test]
    fn a_sample_error_points_at_the_sweep_key_that_set_the_field() {
        let s = sweep();
        let file = s.path.display().to_string();
        // Sample 6: container 0, water, level 0, lighting "b" (which sets the environment).
        let x = s.sample(6);
        assert_eq!(
            (x.lighting.as_str(), x.container, x.liquid.as_str()),
            ("b", 0, "water")
        );
        // (scene field, sweep key it maps to, line of that key or its closest parent in SWEEP)
        for (field, key, line) in [
            ("container.height_m", "axes.containers[0].height_m", 6),
            ("container.kind", "axes.containers[0].kind", 6),
            ("liquid.name", "axes.liquids[0]", 7),
            ("liquid.fill_fraction", "axes.fill_fractions", 8),
            (
                "environment.radiance_rgb",
                "axes.lighting[1].environment.radiance_rgb",
                9,
            ),
            ("camera.distance_m", "path.distance_m", 12),
            ("render.seed", "sweep.seed", 4),
            ("render.spp", "base.render.spp", 0),
        ] {
            let e = s.sample_error(&x, field, "bad").to_string();
            let at = if line > 0 {
                format!("{file}:{line}:")
            } else {
                format!("{file}: ") // not in the file at all: no line to give
            };
            assert!(e.starts_with(&at), "{field}: {e}");
            assert!(
                e.contains(&format!(": {key}: bad (sample 6: mug water at ")),
                "{field}: {e}"
            );
            assert!(e.ends_with(&format!("; scene field {field})")), "{e}");
        }
    }

    #[test]
    fn a_sample_scene_carries_the_axes_values() {
        let s = sweep();
        let x = s.sample(40);
        let doc: toml::Table = toml::from_str(&s.scene_text(&x)).unwrap();
        assert_eq!(doc["liquid"]["name"].as_str(), Some(x.liquid.as_str()));
        assert_eq!(doc["render"]["seed"].as_integer(), Some(x.seed as i64));
        assert_eq!(
            doc["container"]["kind"].as_str(),
            Some(["mug", "bowl"][x.container])
        );
        let f = doc["liquid"]["fill_fraction"].as_float().unwrap();
        assert!((f - x.fill_fraction as f64).abs() < 1e-6);
        if x.lighting == "b" {
            assert!(doc.contains_key("environment"));
        }
    }
}
