//! The `liquidsim` command line.

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use liquidsim::dataset::generate::{self, GenerateOptions};
use liquidsim::dataset::shard::Shard;
use liquidsim::dataset::sweep::Sweep;
use liquidsim::dataset::{inspect, preview};
use liquidsim::gpu::{self, Backend};
use liquidsim::io::output_dir::{OutputDir, OutputKind};
use liquidsim::pipeline::BackendRecord;
use liquidsim::scene::{self, Overrides};
use liquidsim::{bench, pipeline};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "liquidsim",
    version,
    about = "Liquids in containers as an RGB-D camera sees them"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render one sample of a scene: rgb.png, depth_gt.exr, labels.png, meta.json.
    Render(RenderArgs),
    /// Measure closest-hit rays/s and the time of an RGB frame.
    Bench(BenchArgs),
    /// Render a sweep into a dataset folder (resumable; shardable), or `dataset merge DIR...`.
    #[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
    Dataset(DatasetArgs),
    /// Render the `[slosh]` push of a scene as a frame sequence (CPU; `sequence.json` has the
    /// per-frame truth: modal amplitudes, surface variance, container displacement).
    Sequence(SequenceArgs),
    /// Count what a dataset folder holds and report missing or damaged samples (exit 1 if any).
    Inspect {
        /// Dataset folder.
        dir: PathBuf,
    },
    /// Write a contact sheet (RGB, IR, depth, ground truth, labels) of one sample.
    Preview {
        /// Sample folder (e.g. DIR/samples/000000).
        sample: PathBuf,
        /// Output PNG (default: SAMPLE/preview.png); an existing file is replaced only when it is
        /// an earlier contact sheet.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Estimate from recordings (never reads ground truth): `estimate fill RUN_DIR`.
    Estimate {
        #[command(subcommand)]
        what: EstimateWhat,
    },
    /// Evaluate estimators against a dataset's ground truth: `eval fill DATASET`.
    Eval {
        #[command(subcommand)]
        what: EvalWhat,
    },
    /// Export a sample, a sequence or a dataset as a TUM RGB-D folder or an MCAP recording of
    /// ROS 2 messages (ros2 bag play, Foxglove, Rerun).
    Export(ExportArgs),
    /// Write the procedural containers as glTF binaries into a folder (default assets/containers).
    Assets {
        /// Output folder (the same rules as `render --out`; the shipped folder is marked as
        /// liquidsim's).
        #[arg(long, default_value = "assets/containers")]
        out: PathBuf,
    },
}

// The arguments of each subcommand (the help texts are the variants' doc comments above).

#[derive(Args)]
struct ExportArgs {
    /// A sample, sequence or dataset folder that liquidsim wrote.
    src: PathBuf,
    /// tum: rgb/, depth/, rgb.txt, depth.txt, associations.txt, groundtruth.txt; mcap:
    /// recording.mcap (one per sample for a dataset).
    #[arg(long, value_enum)]
    format: liquidsim::export::Format,
    /// Output folder (the same rules as `render --out`: replaced only when it is an earlier
    /// export).
    #[arg(long)]
    out: PathBuf,
    /// The camera of the exported depth: ir (the sensor's depth as it is) or rgb (registered
    /// into the RGB camera as the device does: z-buffered, holes kept; MCAP adds it as
    /// /camera/depth_registered/image_raw).
    #[arg(long, value_enum, default_value_t = liquidsim::export::DepthCamera::Ir)]
    register: liquidsim::export::DepthCamera,
    /// No progress bar and no summary.
    #[arg(long)]
    quiet: bool,
}

#[derive(Args)]
struct RenderArgs {
    /// Scene file (TOML).
    scene: PathBuf,
    /// Output folder: created, or an empty folder, or an earlier sample liquidsim wrote there
    /// (replaced whole). A folder holding anything else is refused and left untouched.
    #[arg(long)]
    out: PathBuf,
    /// Image width in pixels (intrinsics scale with it).
    #[arg(long)]
    width: Option<u32>,
    /// Image height in pixels (intrinsics scale with it).
    #[arg(long)]
    height: Option<u32>,
    /// Samples per pixel.
    #[arg(long)]
    spp: Option<u32>,
    /// Seed of all random numbers.
    #[arg(long)]
    seed: Option<u32>,
    /// No progress bar and no summary lines (errors and warnings still go to stderr).
    #[arg(long, short)]
    quiet: bool,
    /// Also write the sensor depth as a point cloud (`cloud.ply`).
    #[arg(long)]
    cloud: bool,
    /// Where the depth sensor renders: `auto` takes a hardware GPU when there is one
    /// (`WGPU_BACKEND`, `WGPU_ADAPTER_NAME` narrow the choice), else the CPU.
    #[arg(long, value_enum, default_value_t = Backend::Auto)]
    backend: Backend,
}

#[derive(Args)]
struct BenchArgs {
    /// Scene file.
    #[arg(default_value = "scenes/mug_water.toml")]
    scene: PathBuf,
    /// Frame width.
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Frame height.
    #[arg(long, default_value_t = 480)]
    height: u32,
    /// Samples per pixel of the RGB frame.
    #[arg(long, default_value_t = 16)]
    spp: u32,
    /// Runs of each measurement (the best is reported).
    #[arg(long, default_value_t = 3)]
    runs: u32,
    /// Scene with a `[sensor]` for the depth-sensor benchmark.
    #[arg(long, default_value = "scenes/kinect_mug_water.toml")]
    sensor_scene: PathBuf,
    /// Also measure a GPU column: `auto` when a hardware GPU exists, `gpu` for any adapter
    /// (lavapipe included), `cpu` for the CPU column alone.
    #[arg(long, value_enum, default_value_t = Backend::Auto)]
    backend: Backend,
    /// Instead: samples/s of the first `--samples` samples of this sweep.
    #[arg(long)]
    dataset: Option<PathBuf>,
    /// Samples of the dataset benchmark.
    #[arg(long, default_value_t = 6)]
    samples: u64,
    /// Instead: frames/s of a depth-only sequence of this `[slosh]` scene (as given and in
    /// ideal depth mode), e.g. scenes/slosh_bench_qvga.toml.
    #[arg(long, conflicts_with = "dataset")]
    sequence: Option<PathBuf>,
    /// Frames of the sequence benchmark (paper 2 records 500 per trial).
    #[arg(long, default_value_t = 500)]
    frames: u32,
    /// Instead: samples/s of reading this dataset's samples into arrays (the reader of the
    /// Python package's `Dataset`; `--runs` passes, the best reported).
    #[arg(long, conflicts_with_all = ["dataset", "sequence", "scene"])]
    read: Option<PathBuf>,
}

#[derive(Args)]
struct DatasetArgs {
    #[command(subcommand)]
    action: Option<DatasetAction>,
    /// Sweep file (TOML), e.g. scenes/sweeps/quick.toml.
    #[arg(required = true)]
    sweep: Option<PathBuf>,
    /// Dataset folder: created, or an empty folder, or this sweep's dataset (a re-run skips
    /// the samples already there). Any other folder is refused and left untouched.
    #[arg(long, required = true)]
    out: Option<PathBuf>,
    /// Render only shard i of N (sample k belongs to shard k mod N).
    #[arg(long, default_value = "0/1")]
    shard: Shard,
    /// Where to render (see `render --backend`).
    #[arg(long, value_enum, default_value_t = Backend::Auto)]
    backend: Backend,
    /// Worker threads for the CPU backend (default: all cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Render a sweep larger than its max_samples.
    #[arg(long)]
    yes: bool,
    /// Render at most this many new samples, then write the manifest and stop (a smoke run;
    /// re-run without it to finish).
    #[arg(long)]
    limit: Option<u64>,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Args)]
struct SequenceArgs {
    /// Scene file with a `[slosh]` table.
    scene: PathBuf,
    /// Output folder (the same rules as `render --out`: an earlier sequence is replaced
    /// whole, anything else is refused and left untouched).
    #[arg(long)]
    out: PathBuf,
    /// Frames.
    #[arg(long, default_value_t = 90)]
    frames: u32,
    /// Frames per second (the Kinect records 30).
    #[arg(long, default_value_t = 30.0)]
    fps: f64,
    /// What each frame writes: every sample file, or sensor depth only (`depth.exr` and
    /// `meta.json`, what paper 2's estimator reads; much faster).
    #[arg(long, value_enum, default_value_t = pipeline::SequenceOutputs::All)]
    outputs: pipeline::SequenceOutputs,
    /// Where to render (see `render --backend`); the surfaces are built on the CPU.
    #[arg(long, value_enum, default_value_t = Backend::Auto)]
    backend: Backend,
    /// No progress bar and no summary line.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Subcommand)]
enum EstimateWhat {
    /// Paper 1's fill level of a cup from a run of RGB-D views: height (m and % of full),
    /// refractiveness and clear/opaque, by RGB_DEPTH, RGB, DEPTH, HARA14 and RAW.
    Fill {
        /// A sample folder, a folder of sample folders, or a dataset folder with --run.
        run_dir: PathBuf,
        /// With a dataset folder: the run (the manifest's `run`) to estimate.
        #[arg(long)]
        run: Option<u64>,
        /// A trained model (model.json from `eval fill`); default: the untrained model.
        #[arg(long)]
        model: Option<PathBuf>,
        /// The cup's inner bottom above the table, metres: not visible from outside, so measure
        /// it once for a cup the model was not trained on (overrides the model's, which is its
        /// training cup's).
        #[arg(long, value_name = "METRES", allow_hyphen_values = true)]
        cup_bottom_m: Option<f64>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Paper 2's liquid class (nearest neighbour) and kinematic viscosity (polynomial
    /// regression) from the surface motion of a depth sequence after a push.
    Viscosity {
        /// A sequence folder (`frames/NNNNN/depth.exr` with `meta.json`).
        sequence_dir: PathBuf,
        /// The trained model (model.json from `eval viscosity`).
        #[arg(long)]
        model: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand)]
enum EvalWhat {
    /// Run every fill-level method on every run of a dataset, join with its ground truth, and
    /// write report.md, report.json, model.json and PNG plots (paper 1's Tables I–IV).
    Fill {
        /// Dataset folder (from `liquidsim dataset`).
        dataset: PathBuf,
        /// Training dataset; default: two-fold cross-validation over the runs of DATASET.
        #[arg(long)]
        train: Option<PathBuf>,
        /// The inner bottom of DATASET's cup above the table, metres, in place of the trained
        /// one (a cup the training never saw: see `estimate fill --cup-bottom-m`).
        #[arg(long, value_name = "METRES", allow_hyphen_values = true)]
        cup_bottom_m: Option<f64>,
        #[command(flatten)]
        user: UserEstimatorArgs,
        /// Report folder (default: DATASET/eval_fill); the same rules as `render --out`.
        #[arg(long)]
        out: Option<PathBuf>,
        /// No progress bar.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Paper 2's protocol: train the viscosity model on a sequence dataset (leave-one-out
    /// errors, parameter search), test it on further datasets, and write report.md,
    /// report.json, model.json and PNG plots.
    Viscosity {
        /// Training dataset of sequences (e.g. from scenes/sweeps/paper_viscosity_train.toml).
        dataset: PathBuf,
        /// Test datasets (unseen containers, liquids, fills, robot pushes); repeatable.
        #[arg(long)]
        test: Vec<PathBuf>,
        #[command(flatten)]
        user: UserEstimatorArgs,
        /// Report folder (default: DATASET/eval_viscosity); the same rules as `render --out`.
        #[arg(long)]
        out: Option<PathBuf>,
        /// How the regression's (N_d, N_ft) is chosen from its leave-one-out RMSE map:
        /// `minimum` (paper 2) or `one-se` (the fewest components within one standard error
        /// of the minimum).
        #[arg(long, value_enum, default_value_t)]
        regression_selection: liquidsim::estimate::viscosity::models::RegressionSelection,
        /// Variance window n of σ[t], frames (paper 2 leaves it open; at least 2).
        #[arg(long, default_value_t = liquidsim::estimate::viscosity::signal::DEFAULT_WINDOW)]
        window: usize,
        /// The trigger's relative threshold ρ in [0, 1): the crop starts once σ's rise over the
        /// level it settles to has fallen under ρ × its peak (paper 2's θ_sigma, "manually
        /// tuned"; 0 is its fixed threshold).
        #[arg(long, default_value_t = liquidsim::estimate::viscosity::TRIGGER_RHO)]
        trigger_rho: f64,
        /// No progress bar.
        #[arg(long, short)]
        quiet: bool,
    },
}

/// A user's own estimator, scored beside the built-in ones, and the thresholds that fail the
/// command.
#[derive(Args)]
struct UserEstimatorArgs {
    /// Your estimator's predictions for DATASET: JSON lines of {"run" or "sample": id,
    /// "fill_height_m": m} (eval fill) or {"run" or "sample": id, "viscosity_cst": cSt,
    /// "liquid": name} (eval viscosity); null where it gave none (docs/schema/predictions-*).
    #[arg(long)]
    predictions: Option<PathBuf>,
    /// Exit with status 3 when a report metric is above VALUE, e.g. rgb_depth_mean_mm=3 or
    /// predictions_mean_mm=2 (repeatable; report.json's "metrics" lists them all).
    #[arg(long, value_name = "METRIC=VALUE")]
    fail_above: Vec<liquidsim::eval::predictions::Threshold>,
}

/// The exit status of an evaluation whose metric crossed a `--fail-above` threshold (1 is any
/// other error).
const THRESHOLD_CROSSED: u8 = 3;

/// An evaluation's thresholds, checked: the crossed ones on stderr and `Err` with exit status
/// [`THRESHOLD_CROSSED`].
fn check_thresholds(
    thresholds: &[liquidsim::eval::predictions::Threshold],
    metrics: &std::collections::BTreeMap<String, f64>,
) -> Result<()> {
    let crossed = liquidsim::eval::predictions::crossed(thresholds, metrics);
    if crossed.is_empty() {
        return Ok(());
    }
    for c in &crossed {
        eprintln!("threshold crossed: {c}");
    }
    Err(ThresholdCrossed(crossed.len()).into())
}

/// `--fail-above` thresholds crossed (their number).
#[derive(Debug)]
struct ThresholdCrossed(usize);

impl std::fmt::Display for ThresholdCrossed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} --fail-above threshold(s) crossed", self.0)
    }
}

impl std::error::Error for ThresholdCrossed {}

#[derive(Subcommand)]
enum DatasetAction {
    /// Join shard manifests (and move shard folders' samples into the first folder).
    Merge {
        /// Dataset folders of one sweep; the first receives the samples and manifest.jsonl.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
    },
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", liquidsim::input::error_message(&e));
            if e.downcast_ref::<ThresholdCrossed>().is_some() {
                return ExitCode::from(THRESHOLD_CROSSED);
            }
            ExitCode::FAILURE
        }
    }
}

/// A fraction as a percentage to one decimal that never reads 100 % or 0 % when it is not.
fn percent(f: f64) -> String {
    let p = 100.0 * f;
    match format!("{p:.1}").as_str() {
        "100.0" if p < 100.0 => "> 99.9 %".to_string(),
        "0.0" if p > 0.0 => "< 0.1 %".to_string(),
        s => format!("{s} %"),
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Render(args) => render(args),
        Command::Bench(args) => bench(args),
        Command::Dataset(DatasetArgs {
            action: Some(DatasetAction::Merge { dirs }),
            ..
        }) => dataset_merge(&dirs),
        Command::Dataset(args) => dataset(args),
        Command::Sequence(args) => sequence(args),
        Command::Inspect { dir } => inspect_dataset(&dir),
        Command::Preview { sample, out } => {
            let out = out.unwrap_or_else(|| sample.join("preview.png"));
            preview::preview(&sample, &out)?;
            println!("wrote {}", out.display());
            Ok(())
        }
        Command::Assets { out } => assets(&out),
        Command::Export(args) => export(args),
        Command::Estimate {
            what:
                EstimateWhat::Fill {
                    run_dir,
                    run,
                    model,
                    cup_bottom_m,
                    json,
                },
        } => estimate_fill(&run_dir, run, model.as_deref(), cup_bottom_m, json),
        Command::Estimate {
            what:
                EstimateWhat::Viscosity {
                    sequence_dir,
                    model,
                    json,
                },
        } => estimate_viscosity(&sequence_dir, &model, json),
        Command::Eval {
            what:
                EvalWhat::Fill {
                    dataset,
                    train,
                    cup_bottom_m,
                    user,
                    out,
                    quiet,
                },
        } => {
            let out = out.unwrap_or_else(|| dataset.join("eval_fill"));
            let report = liquidsim::eval::fill::evaluate(
                &dataset,
                train.as_deref(),
                cup_bottom_m,
                user.predictions.as_deref(),
                &user.fail_above,
                &out,
                quiet,
            )?;
            print!("{}", report.summary());
            println!("report -> {}", out.join("report.md").display());
            check_thresholds(&user.fail_above, &report.metrics)
        }
        Command::Eval {
            what:
                EvalWhat::Viscosity {
                    dataset,
                    test,
                    user,
                    out,
                    regression_selection,
                    window,
                    trigger_rho,
                    quiet,
                },
        } => {
            let out = out.unwrap_or_else(|| dataset.join("eval_viscosity"));
            let report = liquidsim::eval::viscosity::evaluate(
                &dataset,
                &test,
                &out,
                liquidsim::eval::viscosity::SignalSettings {
                    window,
                    trigger_rho,
                },
                regression_selection,
                &liquidsim::eval::viscosity::UserEstimator {
                    predictions: user.predictions.as_deref(),
                    fail_above: &user.fail_above,
                },
                quiet,
            )?;
            print!("{}", report.summary());
            println!("report -> {}", out.join("report.md").display());
            check_thresholds(&user.fail_above, &report.metrics)
        }
    }
}

/// A progress bar of `len` steps drawn with `template`, or a hidden one when `quiet`.
fn progress_bar(quiet: bool, len: u64, template: &'static str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    ProgressBar::new(len)
        .with_style(ProgressStyle::with_template(template).expect("static template"))
}

/// `liquidsim render`: one sample of a scene, its output folder claimed before the render.
fn render(args: RenderArgs) -> Result<()> {
    let RenderArgs {
        scene: path,
        out,
        width,
        height,
        spp,
        seed,
        quiet,
        cloud,
        backend,
    } = args;
    let ov = Overrides {
        width_px: width,
        height_px: height,
        spp,
        seed,
    };
    let scene = scene::load(&path, &ov)?;
    let gpu = gpu::select(backend)?;
    // Claim the output folder first: an unusable one fails before a long render.
    let sample_dir = OutputDir::create(&out, OutputKind::Sample)?;
    let rows = scene.camera.intrinsics.height as u64;
    let bar = progress_bar(
        quiet,
        rows,
        "{spinner} rendering rows {bar:40} {pos}/{len} [{elapsed} < {eta}]",
    );
    let (frame, stats) = pipeline::render_rgb_on(&scene, gpu.as_ref(), &|| bar.inc(1))
        .with_context(|| format!("rendering the RGB camera of {}", path.display()))?;
    bar.finish_and_clear();
    let sensor = pipeline::render_sensor(&scene, gpu.as_ref())
        .with_context(|| format!("rendering the depth sensor of {}", path.display()))?;
    let record = BackendRecord::all_on(gpu.as_ref());
    let dir = pipeline::write_sample(
        &scene,
        &path,
        &frame,
        sensor.as_ref(),
        sample_dir,
        cloud,
        &record,
    )?;
    if quiet {
        return Ok(());
    }
    if let Some(s) = &sensor {
        println!(
            "depth sensor frame in {:.2} s ({} valid depth)",
            s.seconds,
            percent(s.frame.depth.valid_fraction() as f64)
        );
    }
    let rate = if stats.rays > 0 {
        format!("{:.1} Mrays/s", stats.rays_per_second() / 1e6)
    } else {
        format!("on {}", record.adapter.as_deref().unwrap_or("the GPU"))
    };
    println!(
        "rendered {}x{} at {} spp in {:.2} s ({rate}) -> {}",
        frame.width,
        frame.height,
        scene.rgb.spp,
        stats.seconds,
        dir.display()
    );
    Ok(())
}

/// `liquidsim bench`: the RGB and depth-sensor benchmarks, or a dataset's or a sequence's.
fn bench(args: BenchArgs) -> Result<()> {
    if let Some(dataset) = args.read {
        println!("{}", bench::run_read(&dataset, args.runs)?);
        return Ok(());
    }
    if let Some(path) = args.sequence {
        println!("{}", bench::run_sequence(&path, args.frames, args.backend)?);
        return Ok(());
    }
    if let Some(sweep) = args.dataset {
        println!(
            "{}",
            bench::run_dataset(&sweep, args.samples, args.backend)?
        );
        return Ok(());
    }
    let report = bench::run(&args.scene, args.width, args.height, args.spp, args.runs)?;
    println!("{report}");
    let sensor = bench::run_sensor(&args.sensor_scene, args.runs, args.backend)?;
    println!("{sensor}");
    Ok(())
}

/// `liquidsim dataset merge DIR...`: joins the shards into the first folder.
fn dataset_merge(dirs: &[PathBuf]) -> Result<()> {
    let (merged, total) = generate::merge(dirs)?;
    println!(
        "merged {merged} of {total} samples into {}",
        dirs[0].join("manifest.jsonl").display()
    );
    if merged < total {
        println!(
            "{} samples are still missing: render their shards and merge again",
            total - merged
        );
    }
    Ok(())
}

/// `liquidsim dataset SWEEP --out DIR`: renders (a shard of) a sweep.
fn dataset(args: DatasetArgs) -> Result<()> {
    let DatasetArgs {
        action: _,
        sweep,
        out,
        shard,
        backend,
        jobs,
        yes,
        limit,
        quiet,
    } = args;
    let (Some(sweep_path), Some(out)) = (sweep, out) else {
        anyhow::bail!("dataset needs a SWEEP file and --out DIR");
    };
    if let Some(n) = jobs {
        if n == 0 {
            anyhow::bail!("--jobs must be at least 1");
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("cannot set up the worker threads")?;
    }
    let sweep = Sweep::load(&sweep_path)?;
    let gpu = gpu::select(backend)?;
    let opts = GenerateOptions {
        out: out.clone(),
        shard,
        yes,
        quiet,
        limit,
    };
    let summary = generate::generate(&sweep, &opts, gpu.as_ref())?;
    println!(
        "{}: shard {shard}: {} samples, {} rendered in {:.1} s ({:.2} samples/s), {} already complete -> {}",
        sweep.desc.sweep.name,
        summary.in_shard,
        summary.rendered,
        summary.seconds,
        summary.samples_per_second(),
        summary.skipped,
        out.display()
    );
    Ok(())
}

/// `liquidsim sequence SCENE --out DIR`: the scene's `[slosh]` push, frame by frame.
fn sequence(args: SequenceArgs) -> Result<()> {
    let SequenceArgs {
        scene: path,
        out,
        frames,
        fps,
        outputs,
        backend,
        quiet,
    } = args;
    let scene = scene::load(&path, &Overrides::default())?;
    let gpu = gpu::select(backend)?;
    let bar = progress_bar(
        quiet,
        frames as u64,
        "{spinner} frames {bar:40} {pos}/{len} [{elapsed} < {eta}] {per_sec}",
    );
    let opts = pipeline::SequenceOptions {
        frames,
        fps,
        outputs,
    };
    let t = pipeline::render_sequence(&scene, &path, &out, &opts, gpu.as_ref(), &|| bar.inc(1))?;
    bar.finish_and_clear();
    if !quiet {
        println!("{t} -> {}", out.display());
    }
    Ok(())
}

/// `liquidsim export SRC --format F --out OUT`.
fn export(args: ExportArgs) -> Result<()> {
    let bar = progress_bar(
        args.quiet,
        0,
        "{spinner} frames {bar:40} {pos}/{len} [{elapsed} < {eta}] {per_sec}",
    );
    let summary = liquidsim::export::export(
        &args.src,
        &args.out,
        args.format,
        args.register,
        &|done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        },
    )?;
    bar.finish_and_clear();
    if summary.clipped_readings > 0 {
        eprintln!(
            "warning: {} depth readings beyond 13.1 m (the 16-bit range of a TUM depth PNG) were written as no reading",
            summary.clipped_readings
        );
    }
    if !args.quiet
        && args.format == liquidsim::export::Format::Tum
        && args.register == liquidsim::export::DepthCamera::Ir
    {
        println!("note: depth/ and groundtruth.txt are the IR camera's (cameras.json); tools that take rgb/ and depth/ as one registered camera want --register rgb");
    }
    if !args.quiet {
        println!(
            "exported {} frames ({} recording{}) -> {}",
            summary.frames,
            summary.recordings,
            if summary.recordings == 1 { "" } else { "s" },
            summary.out.display()
        );
    }
    Ok(())
}

/// `liquidsim inspect DIR`: the dataset's report; an error when anything is missing or damaged.
fn inspect_dataset(dir: &Path) -> Result<()> {
    let report = inspect::inspect(dir)?;
    print!("{report}");
    if !report.is_sound() {
        anyhow::bail!(
            "{}: {} samples missing, {} damaged, {} bad manifest lines, {} stray entries",
            dir.display(),
            report.missing.len(),
            report.damaged.len(),
            report.bad_manifest_lines.len(),
            report.stray.len()
        );
    }
    Ok(())
}

/// `liquidsim assets`: the procedural containers as glTF binaries in a folder of their own.
fn assets(out: &Path) -> Result<()> {
    let dir = OutputDir::create(out, OutputKind::Assets)?;
    let written = liquidsim::geometry::assets::write_all(&dir.file(""))
        .with_context(|| format!("writing containers to {}", out.display()))?;
    dir.commit()?;
    for p in written {
        let name = p.file_name().map(PathBuf::from).unwrap_or_default();
        println!("wrote {}", out.join(name).display());
    }
    Ok(())
}

fn estimate_viscosity(dir: &std::path::Path, model: &std::path::Path, json: bool) -> Result<()> {
    let model = liquidsim::estimate::viscosity::ViscosityModel::load(model)?;
    let out = liquidsim::estimate::viscosity::estimate_recording(dir, &model)?;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::to_value(&out)?)?
        );
        return Ok(());
    }
    let est = &out.estimate;
    println!(
        "{}: {} (nearest neighbour), {:.1} cSt (regression, nearest class {}); decay k = {:.4}/frame from frame {}",
        dir.display(),
        est.nn_class,
        est.viscosity_cst,
        model.classes[est.regression_label].name,
        est.k_per_frame,
        est.start_frame
    );
    Ok(())
}

fn estimate_fill(
    run_dir: &std::path::Path,
    run: Option<u64>,
    model: Option<&std::path::Path>,
    cup_bottom_m: Option<f64>,
    json: bool,
) -> Result<()> {
    let out = liquidsim::estimate::fill::estimate_recording(run_dir, run, model, cup_bottom_m)?;
    // A run of many views goes on without its broken ones (each named, and counted below).
    for f in &out.failed_views {
        eprintln!("warning: {}: view skipped: {}", f.dir.display(), f.error);
    }
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::to_value(&out)?)?
        );
        return Ok(());
    }
    println!("{}", out.estimate.describe());
    if !out.failed_views.is_empty() {
        println!(
            "{} of {} views failed and were left out (see the warnings)",
            out.failed_views.len(),
            out.failed_views.len() + out.estimate.views
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentages_never_round_to_a_whole_they_are_not() {
        assert_eq!(percent(0.9968), "99.7 %");
        assert_eq!(percent(0.99996), "> 99.9 %");
        assert_eq!(percent(1.0), "100.0 %");
        assert_eq!(percent(0.0004), "< 0.1 %");
        assert_eq!(percent(0.0), "0.0 %");
    }

    #[test]
    fn a_cause_that_repeats_its_parent_is_printed_once() {
        // An image error wraps the I/O error and prints it too (the disk-full case).
        let io = std::io::Error::from_raw_os_error(28);
        let os = io.to_string();
        let wrapped = image::ImageError::IoError(io);
        let e = anyhow::Error::new(wrapped).context("writing out/rgb.png");
        let text = liquidsim::input::error_message(&e);
        assert_eq!(text.matches(&os).count(), 1, "{text}");
        assert!(text.starts_with("writing out/rgb.png: "), "{text}");
    }
}
