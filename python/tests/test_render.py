"""`liquidsim.render` and `liquidsim.read_sample` against the files `liquidsim render` writes
for the same scene and seed, read by Pillow and OpenEXR."""

import json
import struct

import numpy as np
import pytest

import liquidsim
from conftest import ROOT, cli_ok, read_file

KINECT = ROOT / "scenes" / "kinect_mug_water.toml"
ARGS = dict(width=160, height=120, spp=1, seed=11, backend="cpu")


@pytest.fixture(scope="module")
def rendered(work):
    out = work / "kinect"
    cli_ok("render", KINECT, "--out", out, "--width", 160, "--height", 120, "--spp", 1, "--seed", 11,
           "--backend", "cpu", "--cloud", "--quiet")
    return out


def read_ply(path):
    """A binary little-endian PLY of float32 x, y, z vertices."""
    data = path.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode()
    n = int(next(line.split()[2] for line in header.splitlines() if line.startswith("element vertex")))
    assert "binary_little_endian" in header
    return np.frombuffer(data[end:], dtype="<f4", count=3 * n).reshape(n, 3)


def test_render_equals_the_files_of_liquidsim_render(rendered):
    s = liquidsim.render(str(KINECT), **ARGS)
    names = {p.name for p in rendered.iterdir() if p.suffix in (".png", ".exr")}
    assert set(s.files) == names, (sorted(s.files), sorted(names))
    for name, array in s.files.items():
        want = read_file(rendered / name)
        assert array.dtype == want.dtype, name
        assert array.shape == want.shape, name
        assert np.array_equal(array, want), f"{name}: {np.count_nonzero(array != want)} pixels differ"
    # Value for value is not vacuous: the images hold what the scene shows.
    assert s.rgb.shape == (120, 160, 3) and s.depth.shape == (480, 640)
    assert 0.3 < np.mean(s.depth > 0) < 1.0
    assert set(np.unique(s.labels)) >= {1, 2, 5}
    # meta.json: the same record, field for field (the CLI also wrote --cloud's cloud.ply).
    written = json.loads((rendered / "meta.json").read_text())
    assert written["files"].pop("cloud.ply") == "ir"
    assert s.meta == written
    # The accessors are the files under their names; the RGB camera's truth is rgb_*.
    assert s.depth_gt is s.files["depth_gt.exr"] and s.rgb_depth_gt.shape == (120, 160)
    assert np.array_equal(s.depth_mm, read_file(rendered / "depth_mm.png"))
    # The point cloud is render --cloud's.
    assert np.array_equal(s.point_cloud(), read_ply(rendered / "cloud.ply"))


def test_read_sample_equals_the_files(rendered):
    s = liquidsim.read_sample(rendered)
    assert set(s.files) == {p.name for p in rendered.iterdir() if p.suffix in (".png", ".exr")}
    assert len(s.files) == 8
    for name, array in s.files.items():
        assert np.array_equal(array, read_file(rendered / name)), name
    assert s.meta == json.loads((rendered / "meta.json").read_text())
    assert s.path == rendered


def test_arrays_are_handed_over_without_a_copy(rendered):
    for s in (liquidsim.render(str(KINECT), **ARGS), liquidsim.read_sample(rendered)):
        for name, a in s.files.items():
            assert a.flags["C_CONTIGUOUS"], name
            # NumPy does not own the buffer: it is Rust's, held by the array's base object.
            assert not a.flags["OWNDATA"] and a.base is not None, name
            assert type(a.base).__name__ == "PySliceContainer", name


def test_cameras(rendered):
    s = liquidsim.read_sample(rendered)
    m = s.meta["cameras"]
    k = s.intrinsics("ir")
    assert k.shape == (3, 3) and k.dtype == np.float64
    assert (k[0, 0], k[1, 1], k[0, 2], k[1, 2]) == (m["ir"]["fx"], m["ir"]["fy"], m["ir"]["cx"], m["ir"]["cy"])
    t = s.T_world_camera("rgb")
    assert t.shape == (4, 4) and np.allclose(t[3], [0, 0, 0, 1])
    assert np.allclose(t.ravel(), m["rgb"]["T_world_camera"])
    # A rigid motion.
    assert np.allclose(t[:3, :3] @ t[:3, :3].T, np.eye(3), atol=1e-5)
    # A point cloud point moved by T_world_camera("ir") lands at its true world height: the
    # table (label 1) at z = 0.
    depth, labels = s.depth, s.labels
    v, u = np.nonzero((labels == 1) & (depth > 0))
    z = depth[v, u]
    p = np.stack([(u - k[0, 2]) / k[0, 0] * z, (v - k[1, 2]) / k[1, 1] * z, z, np.ones_like(z)])
    world = s.T_world_camera("ir") @ p
    assert np.median(np.abs(world[2])) < 0.003
    with pytest.raises(ValueError, match="no camera 'thermal'"):
        s.intrinsics("thermal")


def test_a_scene_as_a_dict_or_toml_text():
    scene = {
        "container": {"kind": "mug"},
        "liquid": {"name": "olive_oil", "fill_fraction": 0.5},
        "camera": {"angle_from_vertical_deg": 40, "distance_m": 0.45},
        "render": {"width_px": 64, "height_px": 48, "spp": 1, "seed": 3},
    }
    a = liquidsim.render(scene, backend="cpu")
    assert a.rgb.shape == (48, 64, 3) and a.depth is None and not a.has_sensor
    assert a.meta["liquid"]["name"] == "olive_oil"
    assert abs(a.meta["liquid"]["fill_fraction"] - 0.5) < 1e-6
    # Without a sensor the plain truth is the RGB camera's, and rgb_depth_gt is the same array.
    assert a.rgb_depth_gt is a.depth_gt and a.depth_gt.shape == (48, 64)
    text = """
[container]
kind = "mug"
[liquid]
name = "olive_oil"
fill_fraction = 0.5
[camera]
angle_from_vertical_deg = 40
distance_m = 0.45
[render]
width_px = 64
height_px = 48
spp = 1
seed = 3
"""
    b = liquidsim.render(text, backend="cpu")
    for name in a.files:
        assert np.array_equal(a.files[name], b.files[name]), name
    with pytest.raises(liquidsim.SceneError):
        liquidsim.render(text, width=0, backend="cpu")


def test_scene_errors_carry_the_clis_location(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        '[container]\nkind = "mug"\nwall_thickness_m = -0.004\n[liquid]\nname = "water"\n'
        "[camera]\nangle_from_vertical_deg = 40\ndistance_m = 0.45\n"
    )
    cli = liquidsim_cli_error(bad)
    with pytest.raises(liquidsim.SceneError) as e:
        liquidsim.render(str(bad), backend="cpu")
    err = e.value
    assert str(err) == cli
    assert (err.line, err.field) == (3, "container.wall_thickness_m")
    assert err.file == str(bad) and "positive" in err.message
    assert isinstance(err, liquidsim.LiquidsimError)
    with pytest.raises(liquidsim.SceneError) as e:
        liquidsim.render({"container": {"kind": "teacup"}, "liquid": {"name": "water"}, "camera": {"distance_m": 0.45}})
    assert e.value.field.startswith("container")
    with pytest.raises(liquidsim.LiquidsimError, match="cannot read|No such file"):
        liquidsim.render(str(tmp_path / "missing.toml"))
    with pytest.raises(ValueError, match="backend"):
        liquidsim.render(str(bad), backend="tpu")


def liquidsim_cli_error(scene):
    from conftest import run_cli

    out = run_cli("render", scene, "--out", scene.parent / "never")
    assert out.returncode == 1
    assert not (scene.parent / "never").exists()
    line = out.stderr.strip().splitlines()[-1]
    assert line.startswith("error: ")
    return line[len("error: "):]


def test_dict_scenes_take_numpy_values_nested_tables_and_lists_of_lights():
    text = """
[container]
kind = "mug"
glaze = { albedo_rgb = [0.2, 0.6, 0.9] }
[liquid]
name = "water"
fill_fraction = 0.75
[camera]
angle_from_vertical_deg = 40
distance_m = 0.45
[render]
width_px = 48
height_px = 36
spp = 1
seed = 2
[[light]]
kind = "point"
position_m = [0.3, -0.2, 0.6]
intensity_w_sr = [2.0, 2.0, 2.0]
"""
    scene = {
        "container": {"kind": "mug", "glaze": {"albedo_rgb": np.array([0.2, 0.6, 0.9])}},
        "liquid": {"name": "water", "fill_fraction": np.float64(0.75)},
        "camera": {"angle_from_vertical_deg": np.int64(40), "distance_m": np.float32(0.45).item()},
        "render": {"width_px": 48, "height_px": 36, "spp": 1, "seed": np.uint32(2)},
        "light": [{"kind": "point", "position_m": [0.3, -0.2, 0.6], "intensity_w_sr": (2.0, 2.0, 2.0)}],
    }
    a, b = liquidsim.render(scene, backend="cpu"), liquidsim.render(text, backend="cpu")
    for name in a.files:
        assert np.array_equal(a.files[name], b.files[name]), name
    # An empty list of lights is no lights (not the default ones), as `light = []` in TOML.
    dark = dict(scene, light=[])
    assert "light = []" in liquidsim.scene_toml(dark)
    no_lights = liquidsim.render(dark, backend="cpu").rgb.mean()
    assert no_lights < a.rgb.mean()
    default = liquidsim.render({k: v for k, v in scene.items() if k != "light"}, backend="cpu").rgb.mean()
    assert abs(no_lights - default) > 1.0
    # Characters beyond the BMP survive as themselves (a TOML string cannot hold JSON's
    # surrogate pairs); None has no TOML form.
    assert '"mug 🍵"' in liquidsim.scene_toml({"container": {"kind": "mug 🍵"}})
    with pytest.raises(liquidsim.SceneError) as e:
        liquidsim.render({**scene, "container": {"kind": "mug 🍵"}}, backend="cpu")
    assert e.value.field == "container.kind"
    with pytest.raises(ValueError, match="container.glaze: None has no TOML form"):
        liquidsim.render({**scene, "container": {"kind": "mug", "glaze": None}})


def test_a_missing_path_is_named_as_a_path(tmp_path):
    with pytest.raises(liquidsim.LiquidsimError, match="a=b.toml"):
        liquidsim.render(str(tmp_path / "a=b.toml"))
