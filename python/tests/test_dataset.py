"""`liquidsim.Dataset` and `liquidsim.generate` over a rendered quick.toml dataset: length,
manifest, every sample's arrays against its files (Pillow, OpenEXR), selection, bad paths and a
damaged sample (clear exceptions, nothing written), and PyTorch's DataLoader when torch is
installed."""

import shutil

import numpy as np
import pytest

import liquidsim
from conftest import ROOT, manifest, read_file, tree


def test_generate_reports_progress_and_renders_the_sweep(quick):
    out, summary, calls = quick
    assert summary["in_shard"] == 8 and summary["rendered"] == 8 and summary["skipped"] == 0
    assert calls == [(k, 8) for k in range(1, 9)]
    # Resumable: a second run renders nothing.
    again = liquidsim.generate(ROOT / "scenes" / "sweeps" / "quick.toml", out, backend="cpu")
    assert (again["rendered"], again["skipped"]) == (0, 8)


def test_a_raising_progress_callback_stops_the_run_resumably(tmp_path):
    out = tmp_path / "stopped"

    def stop(done, total):
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        liquidsim.generate(ROOT / "scenes" / "sweeps" / "quick.toml", out, progress=stop, backend="cpu")
    done = sorted(p.name for p in (out / "samples").iterdir() if not p.name.startswith("."))
    assert done == ["000000", "000001"]
    rest = liquidsim.generate(ROOT / "scenes" / "sweeps" / "quick.toml", out, limit=1, backend="cpu")
    assert (rest["rendered"], rest["skipped"]) == (1, 2)


def test_dataset_samples_equal_their_files(quick):
    out, _, _ = quick
    ds = liquidsim.Dataset(out)
    lines = manifest(out)
    assert len(ds) == 8 == len(lines)
    assert ds.manifest == lines
    for field in ("index", "path", "liquid", "fill_fraction", "fill_height_m", "run", "view"):
        assert all(field in e for e in ds.manifest), field
    n = 0
    for entry, s in zip(ds.manifest, ds):
        folder = out / entry["path"]
        assert s.path == folder
        assert set(s.files) == {p.name for p in folder.iterdir() if p.suffix in (".png", ".exr")}
        for name, a in s.files.items():
            assert np.array_equal(a, read_file(folder / name)), f"{folder / name}"
        assert abs(s.meta["liquid"]["fill_height_m"] - entry["fill_height_m"]) < 1e-6
        n += 1
    assert n == 8
    assert ds[-1].path == out / ds.manifest[-1]["path"]
    with pytest.raises(IndexError):
        ds[8]
    with pytest.raises(TypeError):
        ds["0"]


def test_select(quick):
    out, _, _ = quick
    ds = liquidsim.Dataset(out)
    water = ds.select(liquid="water")
    assert len(water) == 4 and all(e["liquid"] == "water" for e in water.manifest)
    half = ds.select(liquid=["water", "milk"], fill_fraction=0.5)
    assert len(half) == 4 and all(abs(e["fill_fraction"] - 0.5) < 1e-9 for e in half.manifest)
    run = ds.select(run=ds.manifest[0]["run"])
    assert len(run) == 2
    assert len(ds.select(liquid="cola")) == 0
    with pytest.raises(KeyError, match="not a manifest field"):
        ds.select(colour="red")


def test_bad_paths_and_a_damaged_sample_raise_and_write_nothing(quick, tmp_path):
    out, _, _ = quick
    with pytest.raises(liquidsim.LiquidsimError, match="not a folder"):
        liquidsim.Dataset(tmp_path / "missing")
    with pytest.raises(liquidsim.LiquidsimError, match="no manifest.jsonl"):
        liquidsim.Dataset(tmp_path)
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    # A truncated PNG and a damaged manifest line.
    rgb = copy / "samples" / "000003" / "rgb.png"
    rgb.write_bytes(rgb.read_bytes()[:200])
    before = tree(copy)
    ds = liquidsim.Dataset(copy)
    ds[2]  # an intact sample reads
    with pytest.raises(liquidsim.LiquidsimError) as e:
        ds[3]
    assert str(rgb) in str(e.value), str(e.value)
    with pytest.raises(liquidsim.LiquidsimError):
        list(ds)
    with pytest.raises(liquidsim.LiquidsimError, match="no meta.json|not a sample folder"):
        liquidsim.read_sample(copy)
    lines = (copy / "manifest.jsonl").read_text().splitlines()
    lines[5] = lines[5][:40]
    (copy / "manifest.jsonl").write_text("\n".join(lines) + "\n")
    with pytest.raises(liquidsim.LiquidsimError, match=r"manifest.jsonl:6: not a JSON object"):
        liquidsim.Dataset(copy)
    after = tree(copy)
    assert [p for p in after if "manifest" not in p[0]] == [p for p in before if "manifest" not in p[0]]


def test_pytorch_dataloader(quick):
    torch = pytest.importorskip("torch", reason="torch is not installed: the DataLoader example is not run")
    out, _, _ = quick

    class Depths(torch.utils.data.Dataset):
        def __init__(self, path):
            self.ds = liquidsim.Dataset(path)

        def __len__(self):
            return len(self.ds)

        def __getitem__(self, i):
            s = self.ds[i]
            return torch.from_numpy(s.depth), s.meta["liquid"]["fill_height_m"]

    batches = list(torch.utils.data.DataLoader(Depths(out), batch_size=4))
    assert len(batches) == 2 and batches[0][0].shape == (4, 480, 640)
