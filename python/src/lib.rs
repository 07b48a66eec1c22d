//! `liquidsim._native`: the Rust core of the Python package `liquidsim` (python/liquidsim/).
//! Each function is a thin call into the same library the CLI runs; images cross into NumPy
//! without a copy (the arrays own the buffers Rust decoded or rendered into). The GIL is
//! released while Rust works.

use liquidsim::export::arrays::{self, ImageArray, Pixels};
use liquidsim::export::source::{self, SourceKind};
use liquidsim::gpu::{self, Backend};
use liquidsim::pipeline::{self, sample, BackendRecord};
use liquidsim::scene::{self, Overrides, SceneError as SceneFailure};
use numpy::ndarray::{Array, Array2, IxDyn};
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2};
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};

create_exception!(
    liquidsim,
    LiquidsimError,
    PyException,
    "An error of liquidsim (bad input, an unreadable or damaged file, a failed render); the message is the CLI's, naming the file, line and field."
);
create_exception!(
    liquidsim,
    SceneError,
    LiquidsimError,
    "A scene that cannot be used. Attributes: file, line, column (None when unknown), field (dotted, e.g. container.height_m) and message."
);

/// Why a call failed: a scene's located error, or any other.
enum Failure {
    Scene(SceneFailure),
    Other(anyhow::Error),
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        match e.downcast::<SceneFailure>() {
            Ok(s) => Failure::Scene(s),
            Err(e) => Failure::Other(e),
        }
    }
}

impl From<SceneFailure> for Failure {
    fn from(e: SceneFailure) -> Self {
        Failure::Scene(e)
    }
}

impl From<Failure> for PyErr {
    fn from(f: Failure) -> PyErr {
        match f {
            Failure::Other(e) => LiquidsimError::new_err(liquidsim::input::error_message(&e)),
            Failure::Scene(s) => Python::attach(|py| {
                let err = SceneError::new_err(s.to_string());
                let v = err.value(py);
                let set = || -> PyResult<()> {
                    v.setattr("file", s.file.display().to_string())?;
                    v.setattr("line", s.line)?;
                    v.setattr("column", s.column)?;
                    v.setattr("field", s.field.clone())?;
                    v.setattr("message", s.message.clone())
                };
                match set() {
                    Ok(()) => err,
                    Err(e) => e,
                }
            }),
        }
    }
}

type Fallible<T> = Result<T, Failure>;

fn backend_of(name: &str) -> PyResult<Backend> {
    match name {
        "cpu" => Ok(Backend::Cpu),
        "gpu" => Ok(Backend::Gpu),
        "auto" => Ok(Backend::Auto),
        other => Err(pyo3::exceptions::PyValueError::new_err(format!(
            "backend must be \"cpu\", \"gpu\" or \"auto\", not {other:?}"
        ))),
    }
}

/// An image's values as a C-contiguous NumPy array (H×W, or H×W×3), owning Rust's buffer.
fn to_numpy<'py>(py: Python<'py>, img: ImageArray) -> PyResult<Bound<'py, PyAny>> {
    let (h, w, c) = (
        img.height as usize,
        img.width as usize,
        img.channels as usize,
    );
    let shape = if c == 1 {
        IxDyn(&[h, w])
    } else {
        IxDyn(&[h, w, c])
    };
    fn array<'py, T: numpy::Element>(
        py: Python<'py>,
        shape: IxDyn,
        v: Vec<T>,
        name: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let a = Array::from_shape_vec(shape, v)
            .map_err(|e| LiquidsimError::new_err(format!("{name}: {e}")))?;
        Ok(a.into_pyarray(py).into_any())
    }
    match img.pixels {
        Pixels::U8(v) => array(py, shape, v, &img.name),
        Pixels::U16(v) => array(py, shape, v, &img.name),
        Pixels::F32(v) => array(py, shape, v, &img.name),
    }
}

fn images_dict<'py>(py: Python<'py>, images: Vec<ImageArray>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for img in images {
        let name = img.name.clone();
        d.set_item(name, to_numpy(py, img)?)?;
    }
    Ok(d)
}

/// Renders a scene at rest (frame 0) in memory: (meta.json text, {file name: array}), the
/// files `liquidsim render` would write. `scene` is a path, or TOML text when `is_text`.
#[pyfunction]
#[pyo3(signature = (scene, is_text, width=None, height=None, spp=None, seed=None, backend="auto"))]
#[allow(clippy::too_many_arguments)]
fn render<'py>(
    py: Python<'py>,
    scene: String,
    is_text: bool,
    width: Option<u32>,
    height: Option<u32>,
    spp: Option<u32>,
    seed: Option<u32>,
    backend: &str,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let backend = backend_of(backend)?;
    let ov = Overrides {
        width_px: width,
        height_px: height,
        spp,
        seed,
    };
    let (meta, images) = py.detach(move || -> Fallible<(String, Vec<ImageArray>)> {
        let (scene, path) = if is_text {
            let origin = PathBuf::from("<scene text>");
            (
                scene::load_text(&scene, &origin, Path::new("."), &ov)?,
                origin,
            )
        } else {
            let path = PathBuf::from(&scene);
            (scene::load(&path, &ov)?, path)
        };
        let gpu = gpu::select(backend).map_err(anyhow::Error::from)?;
        let (frame, _) =
            pipeline::render_rgb_on(&scene, gpu.as_ref(), &|| {}).map_err(anyhow::Error::from)?;
        let sensor = pipeline::render_sensor(&scene, gpu.as_ref()).map_err(anyhow::Error::from)?;
        let record = BackendRecord::all_on(gpu.as_ref());
        let files = sample::sample_images(&scene, &frame, sensor.as_ref());
        let names = files
            .iter()
            .map(|f| (f.name.to_string(), f.camera))
            .collect();
        let meta = sample::sample_meta(&scene, &path, 0, sensor.as_ref(), names, &record);
        let meta = liquidsim::records::tidy_json(&meta).map_err(anyhow::Error::from)?;
        let images = files.into_iter().map(ImageArray::of).collect();
        Ok((meta.to_string(), images))
    })?;
    Ok((meta, images_dict(py, images)?))
}

/// Reads a sample (or sequence frame) folder: (meta.json text, {file name: array}).
#[pyfunction]
fn read_sample<'py>(py: Python<'py>, dir: PathBuf) -> PyResult<(String, Bound<'py, PyDict>)> {
    let stored = py.detach(|| arrays::read_sample(&dir).map_err(Failure::from))?;
    Ok((stored.meta_json, images_dict(py, stored.images)?))
}

/// A dataset's manifest lines, checked, as JSON texts.
#[pyfunction]
fn read_manifest(py: Python<'_>, dataset: PathBuf) -> PyResult<Vec<String>> {
    let lines = py.detach(|| arrays::read_manifest(&dataset).map_err(Failure::from))?;
    Ok(lines
        .into_iter()
        .map(|l| serde_json::Value::Object(l).to_string())
        .collect())
}

/// A sequence folder: (its frame folders in time order, {truth name: array}).
#[pyfunction]
fn read_sequence<'py>(
    py: Python<'py>,
    dir: PathBuf,
) -> PyResult<(Vec<String>, Bound<'py, PyDict>)> {
    let frames = py.detach(|| -> Fallible<Vec<source::Frame>> {
        if source::identify(&dir)? != SourceKind::Sequence {
            return Err(Failure::Other(anyhow::anyhow!(
                "{}: not a sequence folder (no sequence.json)",
                dir.display()
            )));
        }
        Ok(source::frames(&dir, SourceKind::Sequence)?)
    })?;
    let n = frames.len();
    // One row of amplitudes per frame, every row the sequence's driven modes.
    let modes = frames
        .first()
        .map_or(0, |f| f.truth.modal_amplitudes_m.len());
    if let Some(f) = frames
        .iter()
        .find(|f| f.truth.modal_amplitudes_m.len() != modes)
    {
        return Err(LiquidsimError::new_err(format!(
            "{}: frame {} of sequence.json has {} modal amplitudes, frame 0 has {modes}",
            dir.join("sequence.json").display(),
            f.truth.frame,
            f.truth.modal_amplitudes_m.len()
        )));
    }
    let mut amplitudes = Array2::<f64>::zeros((n, modes));
    let mut offsets = Array2::<f64>::zeros((n, 2));
    let (mut t, mut variance, mut fill) = (Vec::new(), Vec::new(), Vec::new());
    for (i, f) in frames.iter().enumerate() {
        for (j, a) in f.truth.modal_amplitudes_m.iter().enumerate() {
            amplitudes[[i, j]] = *a;
        }
        offsets[[i, 0]] = f64::from(f.truth.container_offset_m[0]);
        offsets[[i, 1]] = f64::from(f.truth.container_offset_m[1]);
        t.push(f.time_s);
        variance.push(f.truth.surface_variance_m2);
        fill.push(f.truth.fill_height_m);
    }
    let d = PyDict::new(py);
    d.set_item("t_s", t.into_pyarray(py))?;
    d.set_item("modal_amplitudes_m", amplitudes.into_pyarray(py))?;
    d.set_item("surface_variance_m2", variance.into_pyarray(py))?;
    d.set_item("container_offset_m", offsets.into_pyarray(py))?;
    d.set_item("fill_height_m", fill.into_pyarray(py))?;
    let dirs = frames.iter().map(|f| f.dir.display().to_string()).collect();
    Ok((dirs, d))
}

/// The valid readings of an H×W depth image (m, 0 = none) as N×3 points in its camera's frame
/// (the `cloud.ply` of `render --cloud`).
#[pyfunction]
fn point_cloud<'py>(
    py: Python<'py>,
    depth: PyReadonlyArray2<'py, f32>,
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let a = depth.as_array();
    let (h, w) = a.dim();
    let image = liquidsim::depth::DepthImage {
        width: w as u32,
        height: h as u32,
        z: a.iter().copied().collect(),
    };
    let k = liquidsim::sensor::Intrinsics {
        width: w as u32,
        height: h as u32,
        fx,
        fy,
        cx,
        cy,
    };
    let points = sample::cloud_points(&image, &k);
    let n = points.len();
    let flat: Vec<f32> = points.into_iter().flatten().collect();
    let arr =
        Array2::from_shape_vec((n, 3), flat).map_err(|e| LiquidsimError::new_err(e.to_string()))?;
    Ok(arr.into_pyarray(py))
}

/// Renders (a shard of) a sweep into a dataset folder, resumably; `progress(done, total)` is
/// called after each sample and may stop the run by raising. Returns the run's summary.
#[pyfunction]
#[pyo3(signature = (sweep, out, shard=None, limit=None, yes=false, backend="auto", progress=None))]
#[allow(clippy::too_many_arguments)]
fn generate<'py>(
    py: Python<'py>,
    sweep: PathBuf,
    out: PathBuf,
    shard: Option<String>,
    limit: Option<u64>,
    yes: bool,
    backend: &str,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    use liquidsim::dataset::{generate, shard::Shard, sweep::Sweep};
    let backend = backend_of(backend)?;
    let shard: Shard = match shard {
        Some(s) => s
            .parse()
            .map_err(|e: String| pyo3::exceptions::PyValueError::new_err(format!("shard: {e}")))?,
        None => Shard::ALL,
    };
    let stopped: std::sync::Mutex<Option<PyErr>> = std::sync::Mutex::new(None);
    let summary = py.detach(|| -> Fallible<generate::Summary> {
        let sweep = Sweep::load(&sweep)?;
        let gpu = gpu::select(backend).map_err(anyhow::Error::from)?;
        let opts = generate::GenerateOptions {
            out: out.clone(),
            shard,
            yes,
            quiet: true,
            limit,
        };
        let report = |done: u64, total: u64| -> bool {
            Python::attach(|py| {
                let r = py.check_signals().and_then(|()| match &progress {
                    Some(cb) => cb.call1(py, (done, total)).map(|_| ()),
                    None => Ok(()),
                });
                match r {
                    Ok(()) => true,
                    Err(e) => {
                        if let Ok(mut s) = stopped.lock() {
                            *s = Some(e);
                        }
                        false
                    }
                }
            })
        };
        Ok(generate::generate_with_progress(
            &sweep,
            &opts,
            gpu.as_ref(),
            &report,
        )?)
    })?;
    if let Some(e) = stopped.lock().ok().and_then(|mut s| s.take()) {
        return Err(e);
    }
    let d = PyDict::new(py);
    d.set_item("in_shard", summary.in_shard)?;
    d.set_item("rendered", summary.rendered)?;
    d.set_item("skipped", summary.skipped)?;
    d.set_item("seconds", summary.seconds)?;
    d.set_item("samples_per_second", summary.samples_per_second())?;
    Ok(d)
}

/// `liquidsim estimate fill PATH [--run N] [--model M] [--cup-bottom-m B] --json`, as JSON text.
#[pyfunction]
#[pyo3(signature = (path, run=None, model=None, cup_bottom_m=None))]
fn estimate_fill(
    py: Python<'_>,
    path: PathBuf,
    run: Option<u64>,
    model: Option<PathBuf>,
    cup_bottom_m: Option<f64>,
) -> PyResult<String> {
    py.detach(|| -> Fallible<String> {
        let out = liquidsim::estimate::fill::estimate_recording(
            &path,
            run,
            model.as_deref(),
            cup_bottom_m,
        )?;
        Ok(serde_json::to_value(&out)
            .map_err(anyhow::Error::from)?
            .to_string())
    })
    .map_err(PyErr::from)
}

/// `liquidsim estimate viscosity PATH --model M --json`, as JSON text.
#[pyfunction]
fn estimate_viscosity(py: Python<'_>, path: PathBuf, model: PathBuf) -> PyResult<String> {
    py.detach(|| -> Fallible<String> {
        let model = liquidsim::estimate::viscosity::ViscosityModel::load(&model)?;
        let out = liquidsim::estimate::viscosity::estimate_recording(&path, &model)?;
        Ok(serde_json::to_value(&out)
            .map_err(anyhow::Error::from)?
            .to_string())
    })
    .map_err(PyErr::from)
}

/// The report.json an evaluation wrote into `out`.
fn report_json(out: &Path) -> Fallible<String> {
    let report = out.join("report.json");
    std::fs::read_to_string(&report)
        .map_err(|e| Failure::Other(anyhow::anyhow!("{}: {e}", report.display())))
}

/// `liquidsim eval fill DATASET [--train T] [--cup-bottom-m B] [--predictions P] --out OUT`;
/// report.json's text.
#[pyfunction]
#[pyo3(signature = (dataset, out, predictions=None, train=None, cup_bottom_m=None))]
fn evaluate_fill(
    py: Python<'_>,
    dataset: PathBuf,
    out: PathBuf,
    predictions: Option<PathBuf>,
    train: Option<PathBuf>,
    cup_bottom_m: Option<f64>,
) -> PyResult<String> {
    py.detach(|| -> Fallible<String> {
        liquidsim::eval::fill::evaluate(
            &dataset,
            train.as_deref(),
            cup_bottom_m,
            predictions.as_deref(),
            &[],
            &out,
            true,
        )?;
        report_json(&out)
    })
    .map_err(PyErr::from)
}

/// `liquidsim eval viscosity DATASET [--test T ...] [--predictions P] --out OUT`; report.json's
/// text.
#[pyfunction]
#[pyo3(signature = (dataset, out, predictions=None, tests=Vec::new()))]
fn evaluate_viscosity(
    py: Python<'_>,
    dataset: PathBuf,
    out: PathBuf,
    predictions: Option<PathBuf>,
    tests: Vec<PathBuf>,
) -> PyResult<String> {
    use liquidsim::eval::viscosity::{self, SignalSettings, UserEstimator};
    py.detach(|| -> Fallible<String> {
        viscosity::evaluate(
            &dataset,
            &tests,
            &out,
            SignalSettings::default(),
            Default::default(),
            &UserEstimator {
                predictions: predictions.as_deref(),
                fail_above: &[],
            },
            true,
        )?;
        report_json(&out)
    })
    .map_err(PyErr::from)
}

/// The extension module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("LiquidsimError", py.get_type::<LiquidsimError>())?;
    m.add("SceneError", py.get_type::<SceneError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(render, m)?)?;
    m.add_function(wrap_pyfunction!(read_sample, m)?)?;
    m.add_function(wrap_pyfunction!(read_manifest, m)?)?;
    m.add_function(wrap_pyfunction!(read_sequence, m)?)?;
    m.add_function(wrap_pyfunction!(point_cloud, m)?)?;
    m.add_function(wrap_pyfunction!(generate, m)?)?;
    m.add_function(wrap_pyfunction!(estimate_fill, m)?)?;
    m.add_function(wrap_pyfunction!(estimate_viscosity, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate_fill, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate_viscosity, m)?)?;
    Ok(())
}
