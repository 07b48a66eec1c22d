"""liquidsim: liquids in cups, pots and bowls as an RGB-D structured-light camera sees them.

Render a scene, read datasets and sequences as NumPy arrays, run the papers' estimators, and
score any estimator against the exact ground truth. The Rust core (the same library as the
``liquidsim`` command line) does the work; arrays come without a copy.

>>> import liquidsim
>>> s = liquidsim.render("scenes/kinect_mug_water.toml", width=160, height=120, spp=1)
>>> s.rgb.shape, s.depth.dtype
((120, 160, 3), dtype('float32'))

Conventions (docs/architecture.md): metres, world z up with the table top at z = 0; cameras
follow OpenCV (x right, y down, z forward); ``T_world_camera`` maps camera to world; depth 0
means no reading.
"""

from __future__ import annotations

import json
import math
import numbers
import os
import re
import tempfile
from pathlib import Path
from typing import Any, Callable, Dict, Iterator, List, Mapping, Optional, Sequence as Seq, Union

import numpy as np

from . import _native
from ._native import LiquidsimError, SceneError

__version__ = _native.__version__

__all__ = [
    "LiquidsimError",
    "SceneError",
    "Sample",
    "Dataset",
    "Sequence",
    "render",
    "read_sample",
    "scene_toml",
    "generate",
    "estimate_fill",
    "estimate_viscosity",
    "evaluate_fill",
    "evaluate_viscosity",
]

PathLike = Union[str, "os.PathLike[str]"]

# Attribute -> the sample file it is read from (docs/architecture.md, per-sample files).
_FILES = {
    "rgb": "rgb.png",
    "depth": "depth.exr",
    "depth_mm": "depth_mm.png",
    "ir": "ir.png",
    "depth_gt": "depth_gt.exr",
    "labels": "labels.png",
    "rgb_depth_gt": "rgb_depth_gt.exr",
    "rgb_labels": "rgb_labels.png",
}


class Sample:
    """One rendered sample (or one frame of a sequence): its images as NumPy arrays and its
    ``meta.json``.

    With a depth sensor, ``depth_gt``/``labels`` belong to the IR camera (as the files do) and
    ``rgb_depth_gt``/``rgb_labels`` to the RGB camera; without one, ``depth_gt``/``labels`` are
    the RGB camera's and ``rgb_depth_gt``/``rgb_labels`` are the same arrays. An image the
    sample does not hold is ``None`` (a depth-only sequence frame has ``depth`` alone).
    """

    __slots__ = ("_images", "meta", "path")

    def __init__(self, meta: Dict[str, Any], images: Dict[str, np.ndarray], path: Optional[Path]):
        self.meta: Dict[str, Any] = meta
        """``meta.json`` as a dict (cameras, liquid, container, seed, settings, files)."""
        self.path: Optional[Path] = path
        """The sample's folder, or None for an in-memory render."""
        self._images = images

    def _image(self, name: str) -> Optional[np.ndarray]:
        return self._images.get(_FILES[name])

    @property
    def rgb(self) -> Optional[np.ndarray]:
        """H×W×3 uint8 sRGB colour image."""
        return self._image("rgb")

    @property
    def depth(self) -> Optional[np.ndarray]:
        """H×W float32 sensor depth along the IR optical axis, metres; 0 = no reading."""
        return self._image("depth")

    @property
    def depth_mm(self) -> Optional[np.ndarray]:
        """H×W uint16 sensor depth, millimetres; 0 = no reading (as TUM/ROS tools read it)."""
        return self._image("depth_mm")

    @property
    def ir(self) -> Optional[np.ndarray]:
        """H×W uint16 IR image of the dot pattern (10-bit sensor units × 64)."""
        return self._image("ir")

    @property
    def depth_gt(self) -> Optional[np.ndarray]:
        """H×W float32 first-surface z-depth, metres, 0 = nothing seen (the IR camera's with a
        sensor, else the RGB camera's)."""
        return self._image("depth_gt")

    @property
    def labels(self) -> Optional[np.ndarray]:
        """H×W uint8 class ids: 0 background, 1 table, 2 outer wall, 3 inner wall, 4 inner
        bottom, 5 liquid surface, 6 rim (the camera of ``depth_gt``)."""
        return self._image("labels")

    @property
    def rgb_depth_gt(self) -> Optional[np.ndarray]:
        """H×W float32 first-surface z-depth in the RGB camera, metres."""
        img = self._image("rgb_depth_gt")
        return img if img is not None or self.has_sensor else self._image("depth_gt")

    @property
    def rgb_labels(self) -> Optional[np.ndarray]:
        """H×W uint8 class ids in the RGB camera."""
        img = self._image("rgb_labels")
        return img if img is not None or self.has_sensor else self._image("labels")

    @property
    def has_sensor(self) -> bool:
        """Whether the sample has a depth sensor (an IR camera)."""
        return "ir" in self.meta.get("cameras", {})

    @property
    def files(self) -> Dict[str, np.ndarray]:
        """Every image by its file name (``rgb.png``, ``depth.exr``, ...)."""
        return dict(self._images)

    def _camera(self, camera: str) -> Dict[str, Any]:
        cams = self.meta.get("cameras", {})
        if camera not in cams:
            raise ValueError(
                f"no camera {camera!r} in this sample (it has {', '.join(sorted(cams))})"
            )
        return cams[camera]

    def intrinsics(self, camera: str = "ir") -> np.ndarray:
        """3×3 float64 pinhole matrix K of ``camera`` ("rgb" or "ir"), pixels; pixel (u, v) is
        centred at (u, v)."""
        c = self._camera(camera)
        return np.array(
            [[c["fx"], 0.0, c["cx"]], [0.0, c["fy"], c["cy"]], [0.0, 0.0, 1.0]], dtype=np.float64
        )

    def T_world_camera(self, camera: str = "ir") -> np.ndarray:  # noqa: N802 (the files' name)
        """4×4 float64 camera → world transform of ``camera`` ("rgb", "ir" or "projector"),
        metres."""
        c = self._camera(camera)
        return np.array(c["T_world_camera"], dtype=np.float64).reshape(4, 4)

    def point_cloud(self) -> np.ndarray:
        """N×3 float32 points (metres) of the valid sensor depths, in the IR camera's frame
        (OpenCV axes), row by row: the points of ``render --cloud``'s ``cloud.ply``."""
        if self.depth is None:
            raise ValueError("this sample has no sensor depth (no [sensor] in its scene)")
        c = self._camera("ir")
        return _native.point_cloud(
            np.ascontiguousarray(self.depth), c["fx"], c["fy"], c["cx"], c["cy"]
        )

    def __repr__(self) -> str:
        where = f" at {self.path}" if self.path else ""
        liquid = self.meta.get("liquid", {})
        return (
            f"<liquidsim.Sample{where}: {liquid.get('name', '?')}, fill "
            f"{liquid.get('fill_height_m', float('nan')):.4f} m, {', '.join(sorted(self._images))}>"
        )


def _sample(meta_json: str, images: Dict[str, np.ndarray], path: Optional[Path]) -> Sample:
    return Sample(json.loads(meta_json), images, path)


def read_sample(path: PathLike) -> Sample:
    """Reads a sample folder (``liquidsim render``'s output, a dataset's ``samples/NNNNNN``
    or a sequence's ``frames/NNNNN``)."""
    p = Path(path)
    meta, images = _native.read_sample(str(p))
    return _sample(meta, images, p)


def _toml_string(v: str) -> str:
    # A JSON string is a TOML basic string once every character stays itself (no surrogate
    # pairs for characters beyond the BMP) and DEL, which TOML wants escaped, is escaped.
    return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007F")


def _toml_key(k: Any) -> str:
    k = str(k)
    bare = k and all(c.isascii() and (c.isalnum() or c in "_-") for c in k)
    return k if bare else _toml_string(k)


def _plain(v: Any) -> Any:
    """NumPy scalars and arrays as the Python values they hold."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    return v


def _toml_value(v: Any, where: str) -> str:
    v = _plain(v)
    if v is None:
        raise ValueError(f"{where}: None has no TOML form (leave the key out for its default)")
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, numbers.Integral):
        return str(int(v))
    if isinstance(v, numbers.Real):
        x = float(v)
        if not math.isfinite(x):
            raise ValueError(f"{where}: {x} is not a finite number")
        return repr(x)
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x, f"{where}[{i}]") for i, x in enumerate(v)) + "]"
    if isinstance(v, Mapping):
        items = ", ".join(f"{_toml_key(k)} = {_toml_value(x, f'{where}.{k}')}" for k, x in v.items())
        return "{" + items + "}"
    raise TypeError(f"{where}: a {type(v).__name__} has no TOML form")


def scene_toml(scene: Mapping[str, Any]) -> str:
    """The TOML text of a scene given as a dict with the scene file's tables (what
    :func:`render` parses for a dict, so the line and column of a :class:`SceneError` point into
    it): each table as ``[table]``, a list of tables such as ``light`` as ``[[light]]``, NumPy
    values as the numbers they hold."""
    head: List[str] = []
    lines: List[str] = []
    for table, body in scene.items():
        body = _plain(body)
        if isinstance(body, Mapping):
            lines.append(f"[{_toml_key(table)}]")
            lines += [f"{_toml_key(k)} = {_toml_value(v, f'{table}.{k}')}" for k, v in body.items()]
            lines.append("")
        elif isinstance(body, (list, tuple)) and body and all(isinstance(b, Mapping) for b in body):
            for i, b in enumerate(body):
                lines.append(f"[[{_toml_key(table)}]]")
                lines += [f"{_toml_key(k)} = {_toml_value(v, f'{table}[{i}].{k}')}" for k, v in b.items()]
                lines.append("")
        else:
            # Plain keys (an empty list of lights, say) come before the first table.
            head.append(f"{_toml_key(table)} = {_toml_value(body, table)}")
    return "\n".join(head + [""] + lines) if head else "\n".join(lines)


def render(
    scene: Union[PathLike, str, Mapping[str, Any]],
    *,
    width: Optional[int] = None,
    height: Optional[int] = None,
    spp: Optional[int] = None,
    seed: Optional[int] = None,
    backend: str = "auto",
) -> Sample:
    """Renders a scene at rest, in memory, as ``liquidsim render`` does (the same arrays as
    the files it writes for the same scene and seed).

    ``scene`` is a scene-file path, TOML text, or a dict with the scene file's tables
    (``{"container": {"kind": "mug"}, "liquid": {"name": "water", "fill_fraction": 0.75}}``).
    Relative paths in TOML text or a dict (a glTF container, a pattern PNG) are resolved
    against the current folder, in a file against the file's folder. ``width``/``height`` keep
    the RGB camera's field of view; ``backend`` is "cpu", "gpu" or "auto". A bad scene raises
    :class:`SceneError` naming file, line, column and field (for text or a dict the file is
    ``<scene text>`` and the line is of the text, or of :func:`scene_toml`'s text of the dict).
    """
    if isinstance(scene, Mapping):
        text, is_text = scene_toml(scene), True
    elif isinstance(scene, os.PathLike):
        text, is_text = os.fspath(scene), False
    elif isinstance(scene, str):
        # An existing file is a path; otherwise TOML text has a table header or a key = value
        # line, and anything else is a path (whose reading then fails with its name).
        one_line = "\n" not in scene
        looks_like_toml = not one_line or (
            ("=" in scene or scene.lstrip().startswith("[")) and not scene.endswith(".toml")
        )
        is_text = looks_like_toml and not os.path.isfile(scene)
        text = scene
    else:
        raise TypeError(f"scene must be a path, TOML text or a dict, not {type(scene).__name__}")
    meta, images = _native.render(text, is_text, width, height, spp, seed, backend)
    return _sample(meta, images, None)


class Dataset:
    """A dataset folder (``liquidsim dataset``'s output) as a sequence of :class:`Sample`\\ s,
    read lazily from disk.

    ``len(ds)``, ``ds[i]`` (negative indices too) and iteration give samples in the manifest's
    order; ``manifest`` holds its lines as dicts. Works as the source of a
    ``torch.utils.data.Dataset`` (see the README) without torch being a dependency.
    """

    def __init__(self, path: PathLike, _entries: Optional[List[Dict[str, Any]]] = None):
        self.path = Path(path)
        if _entries is None:
            _entries = [json.loads(line) for line in _native.read_manifest(str(self.path))]
        self.manifest: List[Dict[str, Any]] = _entries
        """The manifest's lines (one dict per sample: index, path, liquid, fill_fraction,
        fill_height_m, run, view, viscosity_cst, ...)."""

    def __len__(self) -> int:
        return len(self.manifest)

    def __getitem__(self, i: int) -> Sample:
        if not isinstance(i, (int, np.integer)):
            raise TypeError(f"dataset indices are integers, not {type(i).__name__}")
        n = len(self.manifest)
        k = int(i) + n if i < 0 else int(i)
        if not 0 <= k < n:
            raise IndexError(f"sample {i} of a dataset of {n}")
        return self._read(self.manifest[k])

    def __iter__(self) -> Iterator[Sample]:
        for entry in self.manifest:
            yield self._read(entry)

    def _read(self, entry: Dict[str, Any]) -> Sample:
        path = self.path / entry["path"]
        if (path / "sequence.json").is_file():
            raise LiquidsimError(
                f"{path}: a sequence, not a still sample: use liquidsim.Sequence({str(path)!r})"
            )
        return read_sample(path)

    def sequence(self, i: int) -> "Sequence":
        """Sample ``i`` of a sequence dataset as a :class:`Sequence`."""
        return Sequence(self.path / self.manifest[i]["path"])

    def select(self, **criteria: Any) -> "Dataset":
        """The samples whose manifest fields equal the given values (a list or tuple matches
        any of its values; floats match within 1e-9), e.g.
        ``ds.select(liquid="water", fill_fraction=[0.5, 1.0], run=3)``."""
        known = set().union(*(e.keys() for e in self.manifest)) if self.manifest else set()
        for k in criteria:
            if k not in known:
                raise KeyError(f"{k!r} is not a manifest field (fields: {', '.join(sorted(known))})")

        def matches(value: Any, want: Any) -> bool:
            wants = want if isinstance(want, (list, tuple, set)) else [want]
            for w in wants:
                if isinstance(w, float) or isinstance(value, float):
                    if value is not None and w is not None and abs(float(value) - float(w)) <= 1e-9:
                        return True
                elif value == w:
                    return True
            return False

        kept = [e for e in self.manifest if all(matches(e.get(k), v) for k, v in criteria.items())]
        return Dataset(self.path, kept)

    def __repr__(self) -> str:
        return f"<liquidsim.Dataset {self.path}: {len(self)} samples>"


class Sequence:
    """A pushed-liquid sequence folder (``liquidsim sequence``'s output, or a sequence
    dataset's sample): frames as :class:`Sample`\\ s, and the per-frame truth as arrays."""

    def __init__(self, path: PathLike):
        self.path = Path(path)
        dirs, truth = _native.read_sequence(str(self.path))
        self._frames = [Path(d) for d in dirs]
        self.truth: Dict[str, np.ndarray] = truth
        """Per-frame truth: ``t_s`` (N), ``modal_amplitudes_m`` (N×modes, each driven mode's
        amplitude at the wall), ``surface_variance_m2`` (N), ``container_offset_m`` (N×2, world
        x, y) and ``fill_height_m`` (N)."""
        with open(self.path / "sequence.json", encoding="utf-8") as f:
            self.record: Dict[str, Any] = json.load(f)
            """``sequence.json`` as a dict (fps, liquid, viscosity, push, modes)."""

    @property
    def fps(self) -> float:
        """Frame rate, Hz."""
        return float(self.record["fps"])

    def __len__(self) -> int:
        return len(self._frames)

    def __getitem__(self, i: int) -> Sample:
        return read_sample(self._frames[i])

    def __iter__(self) -> Iterator[Sample]:
        for d in self._frames:
            yield read_sample(d)

    def __repr__(self) -> str:
        return f"<liquidsim.Sequence {self.path}: {len(self)} frames at {self.fps:g} fps>"


def generate(
    sweep: PathLike,
    out: PathLike,
    shard: Optional[str] = None,
    limit: Optional[int] = None,
    *,
    progress: Optional[Callable[[int, int], None]] = None,
    backend: str = "auto",
    yes: bool = False,
) -> Dict[str, Any]:
    """Renders a sweep into the dataset folder ``out`` as ``liquidsim dataset`` does
    (resumable: complete samples are skipped; ``shard="i/N"`` renders one shard; ``limit``
    stops after that many new samples). ``progress(done, total)`` is called after each sample;
    an exception it raises (or Ctrl-C) stops the run after that sample, the dataset left
    resumable. Returns the run's summary (in_shard, rendered, skipped, seconds,
    samples_per_second)."""
    return _native.generate(os.fspath(sweep), os.fspath(out), shard, limit, yes, backend, progress)


def estimate_fill(
    path: PathLike,
    *,
    run: Optional[int] = None,
    model: Optional[PathLike] = None,
    cup_bottom_m: Optional[float] = None,
) -> Dict[str, Any]:
    """Paper 1's fill-level estimate of a run (a sample, a folder of samples, or run ``run``
    of a dataset) as ``liquidsim estimate fill --json`` prints it. ``model``: a model.json from
    ``eval fill`` (default: the untrained model). ``cup_bottom_m``: the cup's inner bottom above
    the table, metres, for a cup the model was not trained on (``--cup-bottom-m``)."""
    return json.loads(
        _native.estimate_fill(
            os.fspath(path),
            run,
            None if model is None else os.fspath(model),
            None if cup_bottom_m is None else float(cup_bottom_m),
        )
    )


def estimate_viscosity(path: PathLike, *, model: PathLike) -> Dict[str, Any]:
    """Paper 2's viscosity estimate of a sequence as ``liquidsim estimate viscosity --json``
    prints it; ``model`` is a model.json from ``eval viscosity``."""
    return json.loads(_native.estimate_viscosity(os.fspath(path), os.fspath(model)))


Predictions = Union[PathLike, Seq[Mapping[str, Any]]]


def _prediction_json(p: Mapping[str, Any], i: int) -> str:
    def value(v: Any) -> Any:
        v = _plain(v)
        if isinstance(v, float) and not math.isfinite(v):
            return None  # NaN: the estimator gave no number
        return v

    try:
        return json.dumps({str(k): value(v) for k, v in dict(p).items()}, allow_nan=False)
    except (TypeError, ValueError) as e:
        raise TypeError(f"predictions[{i}]: {e}") from None


def _with_predictions(
    predictions: Optional[Predictions], out: Optional[PathLike], run: Callable[[Optional[str], str], str]
) -> Dict[str, Any]:
    with tempfile.TemporaryDirectory(prefix="liquidsim-eval-") as tmp:
        file: Optional[str] = None
        listed = predictions is not None and not isinstance(predictions, (str, os.PathLike))
        if listed:
            file = os.path.join(tmp, "predictions.jsonl")
            with open(file, "w", encoding="utf-8") as f:
                for i, p in enumerate(predictions):
                    f.write(_prediction_json(p, i) + "\n")
        elif predictions is not None:
            file = os.fspath(predictions)
        target = os.fspath(out) if out is not None else os.path.join(tmp, "report")
        try:
            report = json.loads(run(file, target))
        except LiquidsimError as e:
            if not listed:
                raise
            # Name the list's entry, not the temporary file's line.
            msg = re.sub(re.escape(str(file)) + r":(\d+)", lambda m: f"predictions[{int(m.group(1)) - 1}]", str(e))
            raise LiquidsimError(msg.replace(str(file), "predictions")) from None
        if listed and report.get("predictions"):
            report["predictions"]["file"] = f"<a list of {len(predictions)} predictions>"
        return report


def evaluate_fill(
    dataset: PathLike,
    predictions: Optional[Predictions] = None,
    *,
    train: Optional[PathLike] = None,
    cup_bottom_m: Optional[float] = None,
    out: Optional[PathLike] = None,
) -> Dict[str, Any]:
    """``liquidsim eval fill``: paper 1's methods on every run of ``dataset`` (trained on
    ``train``, or by two-fold cross-validation; ``cup_bottom_m``: the inner bottom of
    ``dataset``'s cup, metres, in place of the trained one) and, with ``predictions``, your
    estimator beside them. ``predictions`` is a JSON-lines file or a list of dicts
    ``{"run": id, "fill_height_m": h}`` (or ``"sample"``; ``None`` where it gave none; an
    optional ``"opaque"``; NumPy numbers are fine and NaN means none). Returns report.json as a
    dict (``metrics``, ``table_i``, ``predictions``, ...); the report folder is written to
    ``out`` when given (with a list, its report.json names a temporary file)."""
    return _with_predictions(
        predictions,
        out,
        lambda file, target: _native.evaluate_fill(
            os.fspath(dataset),
            target,
            file,
            None if train is None else os.fspath(train),
            None if cup_bottom_m is None else float(cup_bottom_m),
        ),
    )


def evaluate_viscosity(
    dataset: PathLike,
    predictions: Optional[Predictions] = None,
    *,
    tests: Seq[PathLike] = (),
    out: Optional[PathLike] = None,
) -> Dict[str, Any]:
    """``liquidsim eval viscosity``: paper 2's protocol trained on the sequence dataset
    ``dataset`` (leave-one-out), tested on ``tests``, and, with ``predictions``
    (``{"sample" or "run": id, "viscosity_cst": v, "liquid": name}``), your estimator on
    ``dataset`` beside it. Returns report.json as a dict."""
    return _with_predictions(
        predictions,
        out,
        lambda file, target: _native.evaluate_viscosity(
            os.fspath(dataset), target, file, [os.fspath(t) for t in tests]
        ),
    )
