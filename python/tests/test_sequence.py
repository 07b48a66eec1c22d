"""`liquidsim.Sequence`: a pushed sequence's frames as samples, and its truth as arrays equal to
sequence.json."""

import json

import numpy as np
import pytest

import liquidsim
from conftest import cli_ok, read_exr

SCENE = """
[container]
kind = "mug"
[liquid]
name = "milk"
fill_fraction = 0.7
[camera]
angle_from_vertical_deg = 30
distance_m = 0.6
[sensor]
depth_mode = "ideal"
ir_spp = 1
ir_width_px = 64
ir_height_px = 48
ir_fx_px = 145
[render]
width_px = 64
height_px = 48
spp = 1
[slosh]
push = "robot"
distance_m = 0.005
duration_s = 0.3
"""


@pytest.fixture(scope="module")
def sequence(work):
    scene = work / "seq.toml"
    scene.write_text(SCENE)
    out = work / "seq"
    cli_ok("sequence", scene, "--out", out, "--frames", 40, "--backend", "cpu", "--quiet")
    return out


def test_truth_arrays_equal_sequence_json(sequence):
    seq = liquidsim.Sequence(sequence)
    record = json.loads((sequence / "sequence.json").read_text())
    per = record["per_frame"]
    assert len(seq) == 40 == len(per) and seq.fps == record["fps"]
    t = seq.truth
    assert np.allclose(t["t_s"], [f["t_s"] for f in per])
    assert np.array_equal(t["modal_amplitudes_m"], np.array([f["modal_amplitudes_m"] for f in per]))
    assert np.array_equal(t["surface_variance_m2"], [f["surface_variance_m2"] for f in per])
    assert np.allclose(t["container_offset_m"], [f["container_offset_m"] for f in per])
    # The fill height is each frame's meta.json's (the liquid's volume does not change).
    heights = [json.loads((sequence / "frames" / f"{k:05d}" / "meta.json").read_text())["liquid"]["fill_height_m"] for k in range(40)]
    assert np.array_equal(t["fill_height_m"], heights) and np.ptp(heights) == 0
    # The push moved the container and set the liquid moving.
    assert np.ptp(t["container_offset_m"]) > 1e-3 and t["surface_variance_m2"].max() > 0


def test_frames_are_samples(sequence):
    seq = liquidsim.Sequence(sequence)
    first, last = seq[0], seq[len(seq) - 1]
    assert np.array_equal(last.depth, read_exr(sequence / "frames" / "00039" / "depth.exr"))
    assert first.rgb.shape == (48, 64, 3) and first.depth.shape == (48, 64)
    assert sum(1 for _ in seq) == 40


def test_not_a_sequence(tmp_path):
    with pytest.raises(liquidsim.LiquidsimError, match="not a liquidsim output|not a sequence"):
        liquidsim.Sequence(tmp_path)
