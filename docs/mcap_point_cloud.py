"""Draws one frame of an MCAP export's point cloud (`/camera/depth/points`), moved into the world
by the recording's `/tf`, as a picture: the README's replayed-sequence figure.

    python docs/mcap_point_cloud.py OUT/recording.mcap FRAME picture.png

Needs `mcap`, `mcap-ros2-support`, `numpy` and `pillow` (tests/python/requirements.txt). The view
looks at the container from the side and above; colour is height above the table (blue low,
yellow high), so the tilted surface of a sloshing liquid shows as a colour gradient.
"""

import sys

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from PIL import Image, ImageDraw


def quat_matrix(q):
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def frame_cloud(path, frame):
    clouds, tfs = [], []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(topics=["/camera/depth/points", "/tf"]):
            (clouds if channel.topic == "/camera/depth/points" else tfs).append(msg)
    cloud = clouds[frame]
    pts = np.frombuffer(bytes(cloud.data), dtype="<f4").reshape(-1, 3).astype(np.float64)
    t = next(t for t in tfs[frame].transforms if t.child_frame_id == cloud.header.frame_id)
    r = quat_matrix([t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w])
    p = np.array([t.transform.translation.x, t.transform.translation.y, t.transform.translation.z])
    return pts @ r.T + p


def draw(world, out, size=(640, 480)):
    # Keep the container and the table near it.
    near = np.hypot(world[:, 0], world[:, 1]) < 0.12
    world = world[near]
    # A virtual camera 0.5 m away, 35° above the table, looking at the container.
    elev, azim = np.radians(35.0), np.radians(-60.0)
    eye = 0.5 * np.array([np.cos(elev) * np.cos(azim), np.cos(elev) * np.sin(azim), np.sin(elev)])
    target = np.array([0.0, 0.0, 0.04])
    fwd = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(fwd, [0, 0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(fwd, right)
    rel = world - eye
    x, y, z = rel @ right, rel @ down, rel @ fwd
    f = 900.0
    u, v = f * x / z + size[0] / 2, f * y / z + size[1] / 2
    order = np.argsort(-z)  # far first, near drawn over
    h = world[:, 2]
    t = np.clip((h - h.min()) / max(h.max() - h.min(), 1e-6), 0, 1)
    colour = np.stack([255 * t, 80 + 150 * t, 255 * (1 - t)], axis=1).astype(np.uint8)
    img = Image.new("RGB", size, (16, 16, 16))
    px = img.load()
    for i in order:
        a, b = int(u[i]), int(v[i])
        if 0 <= a < size[0] - 1 and 0 <= b < size[1] - 1:
            c = tuple(int(x) for x in colour[i])
            px[a, b] = c
            px[a + 1, b] = c
            px[a, b + 1] = c
            px[a + 1, b + 1] = c
    ImageDraw.Draw(img).text((8, 8), f"{len(world)} points, /camera/depth/points in the world frame", fill=(220, 220, 220))
    img.save(out)


if __name__ == "__main__":
    path, frame, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    draw(frame_cloud(path, frame), out)
