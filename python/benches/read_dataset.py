"""Samples/s of iterating a dataset with liquidsim.Dataset (every image of every sample read
into NumPy), beside the CLI's own read of the same samples (`liquidsim bench --read`, the same
decoders without Python) and beside a plain Pillow + OpenEXR read when those are installed.

    python python/benches/read_dataset.py DATASET [--runs 3] [--bin target/release/liquidsim]

Each figure is the best of --runs passes over every sample, run alternately in one process.
"""

import argparse
import re
import subprocess
import time

import numpy as np

import liquidsim


def passes(fn, runs):
    best = float("inf")
    for _ in range(runs):
        start = time.perf_counter()
        n = fn()
        best = min(best, time.perf_counter() - start)
    return n / best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--bin", default="target/release/liquidsim")
    args = ap.parse_args()
    ds = liquidsim.Dataset(args.dataset)

    def python_read():
        n = 0
        for s in ds:
            for a in s.files.values():
                assert a.size > 0
            n += 1
        return n

    def cli_read():
        out = subprocess.run([args.bin, "bench", "--read", args.dataset, "--runs", "2"],
                             capture_output=True, text=True, check=True).stdout
        return float(re.search(r"([\d.]+) samples/s", out).group(1))

    def pillow_read():
        import OpenEXR
        from PIL import Image

        n = 0
        for e in ds.manifest:
            folder = ds.path / e["path"]
            for f in folder.iterdir():
                if f.suffix == ".png":
                    np.asarray(Image.open(f))
                elif f.suffix == ".exr":
                    with OpenEXR.File(str(f)) as x:
                        np.asarray(x.channels()["Z"].pixels)
            n += 1
        return n

    rows = []
    for _ in range(args.runs):
        rows.append(("liquidsim.Dataset (Python)", passes(python_read, 1)))
        rows.append(("liquidsim bench --read (CLI)", cli_read()))
        try:
            rows.append(("Pillow + OpenEXR (Python)", passes(pillow_read, 1)))
        except ImportError:
            pass
    best = {}
    for name, v in rows:
        best[name] = max(best.get(name, 0.0), v)
    cli = best["liquidsim bench --read (CLI)"]
    first = ds[0]
    size = " ".join(f"{k}{tuple(v.shape)}" for k, v in sorted(first.files.items()))
    print(f"{len(ds)} samples ({size}), best of {args.runs} alternating passes:")
    for name, v in best.items():
        print(f"  {name:32s} {v:8.1f} samples/s   {v / cli:5.2f}x the CLI")


if __name__ == "__main__":
    main()
