"""`liquidsim export` read back by independent readers: Foxglove's `mcap` with
`mcap-ros2-support` (every ROS 2 message decoded from its CDR by the schema text the recording
carries), NumPy, Pillow and OpenEXR. Each message and file is compared with the sample files and
meta.json that liquidsim rendered.

The binary is $LIQUIDSIM_BIN, or target/debug/liquidsim (which `cargo test` builds).
"""

import json
import math
import os
import pathlib
import subprocess

import numpy as np
import OpenEXR
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from PIL import Image

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = pathlib.Path(os.environ.get("LIQUIDSIM_BIN", ROOT / "target" / "debug" / "liquidsim"))

# A 300-frame sequence small enough for CI: milk pushed in a mug, a Kinect v1 cropped to 160x120
# at its own focal length (ideal depth, so every frame is quick), an 80x60 RGB camera at 1 spp.
SEQUENCE_SCENE = """
[container]
kind = "mug"
[liquid]
name = "milk"
fill_fraction = 0.7
[camera]
angle_from_vertical_deg = 30
distance_m = 0.6
[sensor]
profile = "kinect_v1"
depth_mode = "ideal"
ir_width_px = 160
ir_height_px = 120
ir_spp = 1
[render]
width_px = 80
height_px = 60
spp = 1
[slosh]
push = "human"
distance_m = 0.005
duration_s = 0.3
"""

FRAMES = 300


def liquidsim(*args):
    if not BIN.exists():
        pytest.fail(f"{BIN} is missing: run `cargo test` (or `cargo build`) first, or set LIQUIDSIM_BIN")
    env = dict(os.environ)
    env.setdefault("XDG_RUNTIME_DIR", "/tmp")
    out = subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True, env=env)
    return out


def ok(*args):
    out = liquidsim(*args)
    assert out.returncode == 0, out.stderr
    return out


@pytest.fixture(scope="session")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("export")


@pytest.fixture(scope="session")
def still(work):
    """A still Kinect sample of the shipped water mug (block-matched depth)."""
    out = work / "still"
    ok("render", ROOT / "scenes" / "kinect_mug_water.toml", "--out", out, "--spp", "1", "--backend", "cpu", "--quiet")
    return out


@pytest.fixture(scope="session")
def sequence(work):
    scene = work / "slosh.toml"
    scene.write_text(SEQUENCE_SCENE)
    out = work / "sequence"
    ok("sequence", scene, "--out", out, "--frames", FRAMES, "--backend", "cpu", "--quiet")
    return out


def read_exr(path):
    with OpenEXR.File(str(path)) as f:
        return np.array(f.channels()["Z"].pixels, dtype=np.float32)


def read_png(path):
    return np.array(Image.open(path))


def meta(frame_dir):
    return json.loads((frame_dir / "meta.json").read_text())


def pose(camera):
    return np.array(camera["T_world_camera"], dtype=np.float64).reshape(4, 4)


def quat_matrix(q):
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def messages(path):
    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        for schema, channel, message, msg in reader.iter_decoded_messages(log_time_order=False):
            out.setdefault(channel.topic, []).append((schema.name, message, msg))
    return out


TOPICS = {
    "/tf": "tf2_msgs/msg/TFMessage",
    "/camera/rgb/image_raw": "sensor_msgs/msg/Image",
    "/camera/rgb/camera_info": "sensor_msgs/msg/CameraInfo",
    "/camera/depth/image_raw": "sensor_msgs/msg/Image",
    "/camera/depth/camera_info": "sensor_msgs/msg/CameraInfo",
    "/camera/depth/points": "sensor_msgs/msg/PointCloud2",
    "/camera/ir/image_raw": "sensor_msgs/msg/Image",
    "/camera/ir/camera_info": "sensor_msgs/msg/CameraInfo",
    "/liquidsim/truth": "std_msgs/msg/String",
}


def check_camera_info(info, camera):
    assert (info.width, info.height) == (camera["width"], camera["height"])
    k = np.array(info.k).reshape(3, 3)
    assert np.allclose(k, [[camera["fx"], 0, camera["cx"]], [0, camera["fy"], camera["cy"]], [0, 0, 1]], atol=1e-9)
    assert list(info.d) == [0.0] * 5


def check_transform(t, matrix):
    tr, q = t.transform.translation, t.transform.rotation
    assert np.allclose([tr.x, tr.y, tr.z], matrix[:3, 3], atol=1e-6)
    assert np.allclose(quat_matrix([q.x, q.y, q.z, q.w]), matrix[:3, :3], atol=1e-6)


def test_a_300_frame_sequence_exports_to_mcap_and_reads_back_exactly(sequence, work):
    out = work / "mcap"
    ok("export", sequence, "--format", "mcap", "--out", out, "--quiet")
    seq = json.loads((sequence / "sequence.json").read_text())
    msgs = messages(out / "recording.mcap")
    assert {t: m[0][0] for t, m in msgs.items()} == TOPICS
    for topic, ms in msgs.items():
        assert len(ms) == FRAMES, topic
        times = [m[1].log_time for m in ms]
        assert times == sorted(times) and len(set(times)) == FRAMES, f"{topic}: times not increasing"
        expected = [round(f["t_s"] * 1e9) for f in seq["per_frame"]]
        assert times == expected, topic
        assert all(m[1].publish_time == m[1].log_time for m in ms)
    for k in (0, 1, 37, FRAMES - 1):
        frame = sequence / "frames" / f"{k:05d}"
        m = meta(frame)
        ir, rgb = m["cameras"]["ir"], m["cameras"]["rgb"]
        stamp = msgs["/camera/depth/image_raw"][k][2].header.stamp
        assert stamp.sec * 10**9 + stamp.nanosec == msgs["/camera/depth/image_raw"][k][1].log_time
        # RGB: the rgb.png pixels, byte for byte.
        img = msgs["/camera/rgb/image_raw"][k][2]
        assert (img.encoding, img.width, img.height, img.step) == ("rgb8", rgb["width"], rgb["height"], 3 * rgb["width"])
        assert bytes(img.data) == read_png(frame / "rgb.png").tobytes()
        assert img.header.frame_id == "camera_rgb_optical_frame"
        # Depth: 32FC1 metres equal to depth.exr, NaN where it holds 0.
        d = msgs["/camera/depth/image_raw"][k][2]
        assert (d.encoding, d.width, d.height, d.header.frame_id) == ("32FC1", ir["width"], ir["height"], "camera_depth_optical_frame")
        depth = np.frombuffer(bytes(d.data), dtype="<f4").reshape(d.height, d.width)
        exr = read_exr(frame / "depth.exr")
        assert np.array_equal(np.nan_to_num(depth, nan=0.0), exr)
        assert np.isnan(depth[exr == 0]).all()
        # IR: mono16 equal to ir.png.
        i = msgs["/camera/ir/image_raw"][k][2]
        assert i.encoding == "mono16"
        assert np.array_equal(np.frombuffer(bytes(i.data), dtype="<u2").reshape(i.height, i.width), read_png(frame / "ir.png"))
        check_camera_info(msgs["/camera/rgb/camera_info"][k][2], rgb)
        check_camera_info(msgs["/camera/depth/camera_info"][k][2], ir)
        check_camera_info(msgs["/camera/ir/camera_info"][k][2], ir)
        # The cloud: every valid reading back-projected with the IR intrinsics.
        c = msgs["/camera/depth/points"][k][2]
        assert [f.name for f in c.fields] == ["x", "y", "z"] and c.point_step == 12
        pts = np.frombuffer(bytes(c.data), dtype="<f4").reshape(-1, 3)
        v, u = np.nonzero(exr > 0)
        z = exr[v, u]
        expected = np.stack([(u - ir["cx"]) / ir["fx"] * z, (v - ir["cy"]) / ir["fy"] * z, z], axis=1)
        assert c.width == len(z) and np.allclose(pts, expected, atol=1e-6)
        # tf: the container moves by the truth's offset; the cameras sit at meta.json's poses.
        tf = {t.child_frame_id: t for t in msgs["/tf"][k][2].transforms}
        assert {t.header.frame_id for t in tf.values()} == {"world"}
        truth = seq["per_frame"][k]
        offset = np.eye(4)
        offset[:2, 3] = truth["container_offset_m"]
        check_transform(tf["container"], offset)
        check_transform(tf["camera_rgb_optical_frame"], pose(rgb))
        check_transform(tf["camera_depth_optical_frame"], pose(ir))
        # The truth topic: sequence.json's frame and meta.json's level.
        t = json.loads(msgs["/liquidsim/truth"][k][2].data)
        assert t["frame"] == k and t["t_s"] == truth["t_s"]
        assert t["modal_amplitudes_m"] == truth["modal_amplitudes_m"]
        assert t["surface_variance_m2"] == truth["surface_variance_m2"]
        assert t["fill_height_m"] == pytest.approx(m["liquid"]["fill_height_m"], abs=1e-7)
    # The container is pushed: its offset grows during the sequence.
    last = msgs["/tf"][-1][2].transforms[0]
    assert last.child_frame_id == "container" and math.hypot(last.transform.translation.x, last.transform.translation.y) > 1e-3


def tum_lines(path):
    return [line.split() for line in path.read_text().splitlines() if not line.startswith("#")]


def test_a_300_frame_sequence_exports_to_tum_within_a_fifth_of_a_millimetre(sequence, work):
    out = work / "tum"
    ok("export", sequence, "--format", "tum", "--out", out, "--quiet")
    seq = json.loads((sequence / "sequence.json").read_text())
    rgb, depth, assoc, truth = (tum_lines(out / n) for n in ("rgb.txt", "depth.txt", "associations.txt", "groundtruth.txt"))
    container = tum_lines(out / "container.txt")
    assert len(rgb) == len(depth) == len(assoc) == len(truth) == len(container) == FRAMES
    # TUM's layout: three comment lines in the lists and the trajectories, none in the pairs.
    for name in ("rgb.txt", "depth.txt", "groundtruth.txt", "container.txt"):
        lines = (out / name).read_text().splitlines()
        assert all(l.startswith("#") for l in lines[:3]) and not lines[3].startswith("#"), name
    assert not any(l.startswith("#") for l in (out / "associations.txt").read_text().splitlines())
    stamps = [float(f["t_s"]) for f in seq["per_frame"]]
    for k, (r, d, a, g, c) in enumerate(zip(rgb, depth, assoc, truth, container)):
        assert float(r[0]) == pytest.approx(stamps[k], abs=1e-6)
        assert a == [r[0], r[1], d[0], d[1]]
        assert g[0] == r[0] == c[0]
    cams = json.loads((out / "cameras.json").read_text())
    assert cams["depth_camera"] == "ir" and cams["depth_scale"] == 5000
    o3d = json.loads((out / "camera_intrinsic.json").read_text())
    for k in (0, 150, FRAMES - 1):
        frame = sequence / "frames" / f"{k:05d}"
        m = meta(frame)
        ir = m["cameras"]["ir"]
        exr = read_exr(frame / "depth.exr")
        png = read_png(out / depth[k][1])
        assert png.dtype == np.uint16 and png.shape == exr.shape
        assert np.array_equal(png == 0, exr == 0)
        assert np.abs(png / 5000.0 - exr).max() <= 0.0002
        assert read_png(out / rgb[k][1]).tobytes() == read_png(frame / "rgb.png").tobytes()
        g = [float(x) for x in truth[k][1:]]
        expected = pose(ir)
        assert np.allclose(g[:3], expected[:3, 3], atol=1e-6)
        assert np.allclose(quat_matrix(g[3:]), expected[:3, :3], atol=1e-6)
        off = [float(x) for x in container[k][1:3]]
        assert np.allclose(off, seq["per_frame"][k]["container_offset_m"], atol=1e-7)
    assert o3d["width"] == ir["width"] and o3d["intrinsic_matrix"] == [ir["fx"], 0, 0, 0, ir["fy"], 0, ir["cx"], ir["cy"], 1]


def table_points_world(folder, depth_name, pose_row, intr):
    """The export's depth image back-projected into the world by its intrinsics and pose."""
    png = read_png(folder / depth_name).astype(np.float64) / 5000.0
    k = np.array(intr["intrinsic_matrix"]).reshape(3, 3).T
    v, u = np.nonzero(png > 0)
    z = png[v, u]
    cam = np.stack([(u - k[0, 2]) / k[0, 0] * z, (v - k[1, 2]) / k[1, 1] * z, z, np.ones_like(z)])
    g = [float(x) for x in pose_row[1:]]
    t = np.eye(4)
    t[:3, :3] = quat_matrix(g[3:])
    t[:3, 3] = g[:3]
    world = (t @ cam)[:3].T
    # The table: far from the container's axis (the mug with its handle is within 8 cm).
    far = np.hypot(world[:, 0], world[:, 1]) > 0.10
    return world[far]


@pytest.mark.parametrize("register", ["ir", "rgb"])
def test_a_still_tum_export_puts_the_table_plane_at_z_0(still, work, register):
    out = work / f"tum_still_{register}"
    ok("export", still, "--format", "tum", "--out", out, "--register", register, "--quiet")
    depth, truth = tum_lines(out / "depth.txt"), tum_lines(out / "groundtruth.txt")
    intr = json.loads((out / "camera_intrinsic.json").read_text())
    cams = json.loads((out / "cameras.json").read_text())
    assert cams["depth_camera"] == register
    size = cams[register]
    assert (intr["width"], intr["height"]) == (size["width"], size["height"])
    table = table_points_world(out, depth[0][1], truth[0], intr)
    assert len(table) > 10000
    assert abs(np.median(table[:, 2])) < 0.002, np.median(table[:, 2])
    assert np.mean(np.abs(table[:, 2]) < 0.005) > 0.9


def test_open3d_reads_the_registered_tum_export_with_the_table_at_z_0(still, work):
    try:
        import open3d as o3d
    except ImportError:
        print("SKIPPED (visible): open3d is not installed; the same check ran with NumPy above")
        pytest.skip("open3d is not installed")
    out = work / "tum_o3d"
    ok("export", still, "--format", "tum", "--out", out, "--register", "rgb", "--quiet")
    assoc, truth = tum_lines(out / "associations.txt"), tum_lines(out / "groundtruth.txt")
    intrinsic = o3d.io.read_pinhole_camera_intrinsic(str(out / "camera_intrinsic.json"))
    color = o3d.io.read_image(str(out / assoc[0][1]))
    depth = o3d.io.read_image(str(out / assoc[0][3]))
    rgbd = o3d.geometry.RGBDImage.create_from_color_and_depth(
        color, depth, depth_scale=5000.0, depth_trunc=10.0, convert_rgb_to_intensity=False
    )
    g = [float(x) for x in truth[0][1:]]
    t = np.eye(4)
    t[:3, :3] = quat_matrix(g[3:])
    t[:3, 3] = g[:3]
    cloud = o3d.geometry.PointCloud.create_from_rgbd_image(rgbd, intrinsic, extrinsic=np.linalg.inv(t))
    pts = np.asarray(cloud.points)
    table = pts[np.hypot(pts[:, 0], pts[:, 1]) > 0.10]
    assert len(table) > 10000
    assert abs(np.median(table[:, 2])) < 0.002, np.median(table[:, 2])


def test_bad_sources_and_formats_are_refused_and_nothing_is_written(work, still):
    foreign = work / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    out = liquidsim("export", foreign, "--format", "tum", "--out", work / "never")
    assert out.returncode != 0 and "not a liquidsim output" in out.stderr
    assert not (work / "never").exists()
    out = liquidsim("export", still, "--format", "bag", "--out", work / "never")
    assert out.returncode != 0 and "bag" in out.stderr
    assert not (work / "never").exists()
    # A folder that is not an earlier export is not replaced.
    out = liquidsim("export", still, "--format", "mcap", "--out", foreign)
    assert out.returncode != 0
    assert sorted(p.name for p in foreign.iterdir()) == ["notes.txt"]
