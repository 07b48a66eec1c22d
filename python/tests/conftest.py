"""Fixtures of the Python package's tests: the CLI binary to compare with, independent file
readers (Pillow for PNG, OpenEXR for EXR), and datasets rendered once per session.

The binary is $LIQUIDSIM_BIN, or target/debug/liquidsim (which `cargo test` builds).
"""

import json
import os
import pathlib
import subprocess

import numpy as np
import OpenEXR
import pytest
from PIL import Image

import liquidsim

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = pathlib.Path(os.environ.get("LIQUIDSIM_BIN", ROOT / "target" / "debug" / "liquidsim"))

# A sequence sweep small enough for CI that paper 2's models still train on: milk and cream in
# the medium pot, five pushes each (10 sequences of 700 frames, 160x120 ideal depth).
VISCOSITY_SWEEP = """
[sweep]
name = "python_viscosity"
seed = 5

[axes]
containers = [{ kind = "pot", outer_radius_m = 0.08, height_m = 0.11, segments = 48 }]
liquids = ["milk", "cream"]
fill_fractions = [0.85]
runs = 5
views_per_run = 1

[path]
angle_from_vertical_deg = [25.0, 25.0]
distance_m = [0.85, 0.85]

[sequence]
frames = 700
outputs = "depth"
push = "human"
distance_m = [0.002, 0.004]
duration_s = [0.15, 0.25]
direction_deg = [0.0, 360.0]

[base]
sensor = { profile = "kinect_v1", depth_mode = "ideal", ir_width_px = 160, ir_height_px = 120, ir_spp = 1 }
render = { width_px = 160, height_px = 120, spp = 1 }
"""


def run_cli(*args):
    """The CLI's CompletedProcess (text mode)."""
    if not BIN.exists():
        pytest.fail(f"{BIN} is missing: run `cargo test` (or `cargo build`) first, or set LIQUIDSIM_BIN")
    env = dict(os.environ)
    env.setdefault("XDG_RUNTIME_DIR", "/tmp")
    return subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True, env=env)


def cli_ok(*args):
    out = run_cli(*args)
    assert out.returncode == 0, out.stderr
    return out


def read_exr(path):
    """An EXR's Z channel, by OpenEXR."""
    with OpenEXR.File(str(path)) as f:
        return np.array(f.channels()["Z"].pixels, dtype=np.float32)


def read_png(path):
    """A PNG's pixels, by Pillow (16-bit grey as uint16)."""
    img = Image.open(path)
    a = np.array(img)
    if img.mode in ("I;16", "I;16B", "I;16L"):
        a = a.astype(np.uint16)
    return a


def read_file(path):
    return read_exr(path) if path.suffix == ".exr" else read_png(path)


def tree(path):
    """Every file and folder under `path`, with sizes: what "nothing was written" compares."""
    return sorted(
        (str(p.relative_to(path)), p.stat().st_size if p.is_file() else -1) for p in path.rglob("*")
    )


@pytest.fixture(scope="session")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("python")


@pytest.fixture(scope="session")
def quick(work):
    """scenes/sweeps/quick.toml rendered by liquidsim.generate (8 samples), with the progress
    calls it made."""
    calls = []
    out = work / "quick"
    summary = liquidsim.generate(
        ROOT / "scenes" / "sweeps" / "quick.toml",
        out,
        progress=lambda done, total: calls.append((done, total)),
        backend="cpu",
    )
    return out, summary, calls


@pytest.fixture(scope="session")
def viscosity_dataset(work):
    sweep = work / "viscosity.toml"
    sweep.write_text(VISCOSITY_SWEEP)
    out = work / "viscosity"
    cli_ok("dataset", sweep, "--out", out, "--backend", "cpu", "--quiet")
    return out


def manifest(dataset):
    return [json.loads(line) for line in (dataset / "manifest.jsonl").read_text().splitlines() if line.strip()]
