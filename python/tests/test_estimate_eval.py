"""The estimators from Python equal the CLI's, and any estimator's predictions are scored
against the exact truth: `eval fill|viscosity --predictions` and `--fail-above`, from the CLI
and from `liquidsim.evaluate_fill`/`evaluate_viscosity`."""

import json

import numpy as np
import pytest

import liquidsim
from conftest import cli_ok, manifest, run_cli, tree


def test_estimate_fill_equals_the_cli(quick):
    out, _, _ = quick
    for run in (0, 3):
        cli = json.loads(cli_ok("estimate", "fill", out, "--run", run, "--json").stdout)
        assert liquidsim.estimate_fill(out, run=run) == cli
    one = out / "samples" / "000000"
    assert liquidsim.estimate_fill(one) == json.loads(cli_ok("estimate", "fill", one, "--json").stdout)
    with pytest.raises(liquidsim.LiquidsimError, match="not a folder"):
        liquidsim.estimate_fill(out / "nothing")
    # A cup whose inner bottom is 3 mm higher than the untrained 7 mm: the CLI's answer, and the
    # RGB height (the level circle's height above the table, less the inner bottom) 3 mm lower.
    raised = liquidsim.estimate_fill(out, run=0, cup_bottom_m=0.010)
    assert raised == json.loads(
        cli_ok("estimate", "fill", out, "--run", 0, "--cup-bottom-m", "0.010", "--json").stdout
    )
    base = liquidsim.estimate_fill(out, run=0)["estimate"]["rgb_m"]
    assert abs(base - raised["estimate"]["rgb_m"] - 0.003) < 3e-4
    with pytest.raises(liquidsim.LiquidsimError, match="--cup-bottom-m"):
        liquidsim.estimate_fill(out, run=0, cup_bottom_m=-0.01)


def runs_truth(dataset):
    runs = {}
    for e in manifest(dataset):
        runs.setdefault(e["run"], e)
    return runs


def write_jsonl(path, rows):
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    return path


def test_truth_as_predictions_scores_zero(quick, tmp_path):
    out, _, _ = quick
    truth = [{"run": r, "fill_height_m": e["fill_height_m"], "opaque": e["opaque_ir"]} for r, e in runs_truth(out).items()]
    rep = liquidsim.evaluate_fill(out, truth)
    p = rep["predictions"]
    assert p["unit"] == "run" and p["failed"] == 0
    mean_mm, std_mm, mean_pct, _, n = p["table_i"]
    assert n == 4 and mean_mm < 1e-9 and std_mm < 1e-9 and mean_pct < 1e-9
    assert rep["metrics"]["predictions_mean_mm"] < 1e-9
    assert rep["metrics"]["predictions_clear_opaque_error_pct"] == 0.0
    # The built-in methods are beside them, as without predictions.
    assert set(rep["table_i"]) == {"RGB_DEPTH", "RGB", "DEPTH", "HARA14", "RAW"}
    # Per sample: each view scored (8 of them); one view 2 mm off.
    rows = [{"sample": e["index"], "fill_height_m": e["fill_height_m"] + (0.002 if e["index"] == 5 else 0.0)}
            for e in manifest(out)]
    p = liquidsim.evaluate_fill(out, write_jsonl(tmp_path / "views.jsonl", rows))["predictions"]
    assert p["unit"] == "sample" and p["table_i"][4] == 8
    assert abs(p["table_i"][0] - 2.0 / 8) < 1e-9


def test_the_built_in_rgb_depth_as_predictions_reproduces_its_row(quick, work):
    out, _, _ = quick
    report_dir = work / "eval_reference"
    rep = liquidsim.evaluate_fill(out, out=report_dir)
    heights = {r["truth"]["run"]: (r["estimate"].get("Ok") or {}).get("rgb_depth_m") for r in rep["runs"]}
    pred = write_jsonl(work / "rgb_depth.jsonl", [{"run": k, "fill_height_m": v} for k, v in heights.items()])
    again = liquidsim.evaluate_fill(out, pred)
    assert rep["table_i"]["RGB_DEPTH"][4] == 4, "every run has an RGB_DEPTH estimate"
    assert again["predictions"]["table_i"] == rep["table_i"]["RGB_DEPTH"]
    assert again["predictions"]["table_ii"] == {
        liquid: {level: cells["RGB_DEPTH"] for level, cells in levels.items()}
        for liquid, levels in rep["table_ii"].items()
    }
    # The CLI reports the same row, and --fail-above fails (exit 3) only once a threshold is
    # crossed.
    mean = rep["metrics"]["rgb_depth_mean_mm"]
    report = work / "eval_cli"
    base = ["eval", "fill", out, "--predictions", pred, "--out", report, "--quiet"]
    passed = run_cli(*base, "--fail-above", f"predictions_mean_mm={mean + 0.01}", "--fail-above", f"rgb_depth_mean_mm={mean + 0.01}")
    assert passed.returncode == 0, passed.stderr
    cli = json.loads((report / "report.json").read_text())
    assert cli["predictions"]["table_i"] == rep["table_i"]["RGB_DEPTH"]
    failed = run_cli(*base, "--fail-above", f"predictions_mean_mm={mean - 0.01}")
    assert failed.returncode == 3, failed.stderr
    assert "threshold crossed: predictions_mean_mm" in failed.stderr
    failed = run_cli(*base, "--fail-above", f"rgb_depth_mean_mm={mean - 0.01}")
    assert failed.returncode == 3
    # The report is still written for the user to read.
    assert (report / "report.md").read_text().count("predictions (`") == 1


def test_bad_predictions_are_clear_errors_and_write_nothing(quick, tmp_path):
    out, _, _ = quick
    runs = sorted(runs_truth(out))
    before = tree(out)
    cases = {
        "missing": ([{"run": r, "fill_height_m": 0.03} for r in runs[1:]], f"no prediction for 1 of the dataset's 4 runs: runs {runs[0]}"),
        "duplicate": ([{"run": r, "fill_height_m": 0.03} for r in runs + runs[:1]], f"run {runs[0]} is predicted twice"),
        "unknown": ([{"run": r, "fill_height_m": 0.03} for r in runs + [99]], "run 99 is not in the dataset"),
        "typo": ([{"run": runs[0], "fill_hieght_m": 0.03}], "not a prediction record"),
    }
    for name, (rows, says) in cases.items():
        f = write_jsonl(tmp_path / f"{name}.jsonl", rows)
        with pytest.raises(liquidsim.LiquidsimError, match=says.replace("(", r"\(").replace(")", r"\)")):
            liquidsim.evaluate_fill(out, f)
        report = tmp_path / f"report_{name}"
        cli = run_cli("eval", "fill", out, "--predictions", f, "--out", report, "--quiet")
        assert cli.returncode == 1 and says in cli.stderr and f"{f.name}:" in cli.stderr, cli.stderr
        assert not report.exists()
    unknown = run_cli("eval", "fill", out, "--fail-above", "rgb_depht_mean_mm=3", "--out", tmp_path / "r", "--quiet")
    assert unknown.returncode == 1 and "no such metric" in unknown.stderr
    assert not (tmp_path / "r").exists()
    assert tree(out) == before


def test_viscosity_predictions(viscosity_dataset, tmp_path):
    lines = manifest(viscosity_dataset)
    truth = [{"sample": e["index"], "viscosity_cst": e["viscosity_cst"], "liquid": e["liquid"]} for e in lines]
    rep = liquidsim.evaluate_viscosity(viscosity_dataset, truth)
    p = rep["predictions"]
    assert p["class_errors"] == [0, 10] and p["regression_class_errors"] == [0, 10]
    assert p["rmse_cst"] == 0.0 and p["failed"] == 0
    assert rep["metrics"]["predictions_class_error_pct"] == 0.0
    # Paper 2's models are beside them (leave-one-out on the same sequences).
    assert len(rep["training"]["sequences"]) == 10
    # Every milk called cream, one sequence without a prediction.
    wrong = [dict(r, liquid="cream") for r in truth]
    wrong[0] = {"sample": truth[0]["sample"], "viscosity_cst": None, "liquid": None}
    f = write_jsonl(tmp_path / "wrong.jsonl", wrong)
    p = liquidsim.evaluate_viscosity(viscosity_dataset, f)["predictions"]
    milk = sum(1 for e in lines[1:] if e["liquid"] == "milk")
    assert p["failed"] == 1 and p["class_errors"] == [milk, 9]
    # A list with NumPy numbers and NaN (no estimate); errors name the list's entry.
    listed = [dict(r, viscosity_cst=np.float32(r["viscosity_cst"])) for r in truth]
    listed[1] = {"sample": np.int64(truth[1]["sample"]), "viscosity_cst": float("nan"), "liquid": None}
    p = liquidsim.evaluate_viscosity(viscosity_dataset, listed)["predictions"]
    assert p["failed"] == 1 and p["file"] == "<a list of 10 predictions>"
    with pytest.raises(liquidsim.LiquidsimError, match=r"predictions\[2\]: liquid: .*crem"):
        liquidsim.evaluate_viscosity(viscosity_dataset, truth[:2] + [dict(truth[2], liquid="crem")] + truth[3:])
    out = tmp_path / "report"
    cli = run_cli("eval", "viscosity", viscosity_dataset, "--predictions", f, "--out", out, "--quiet",
                  "--fail-above", "predictions_class_error_pct=10")
    assert cli.returncode == 3 and "predictions_class_error_pct" in cli.stderr
    assert json.loads((out / "report.json").read_text())["predictions"]["class_errors"] == [milk, 9]
    assert (out / "conditions_predictions.png").is_file()
    assert "## Predictions of" in (out / "report.md").read_text()


def test_estimate_viscosity_equals_the_cli(viscosity_dataset, tmp_path):
    out = tmp_path / "eval"
    rep = liquidsim.evaluate_viscosity(viscosity_dataset, out=out)
    assert (out / "model.json").is_file() and (out / "conditions.png").is_file()
    model = out / "model.json"
    seq = viscosity_dataset / manifest(viscosity_dataset)[3]["path"]
    cli = json.loads(cli_ok("estimate", "viscosity", seq, "--model", model, "--json").stdout)
    mine = liquidsim.estimate_viscosity(seq, model=model)
    assert mine == cli
    assert mine["estimate"]["nn_class"] in {c["name"] for c in rep["model"]["classes"]}
    with pytest.raises(liquidsim.LiquidsimError, match="not a sequence folder"):
        liquidsim.estimate_viscosity(tmp_path, model=model)
