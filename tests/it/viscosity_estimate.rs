//! Paper 2's viscosity estimators end to end on the shipped reduced sweep (three liquids in a pot
//! and a bowl, five trials each): `liquidsim eval viscosity` (leave-one-out nearest neighbour
//! and regression) with a disjoint test set (the reduced test sweep's unseen pot and bowl, and
//! kefir), and `estimate viscosity` on one sequence (paper-scale: 38 sequences of 700 frames);
//! plus the clear errors on bad input (quick, on a synthetic model).

use crate::common;

use serde_json::Value;
use std::path::Path;
use std::process::Output;

use crate::common::{expect_ok as ok, run_cli as liquidsim};

/// Mean regressed viscosity (cSt) of a report's sequences per training liquid: (milk, cream,
/// buttermilk).
fn liquid_means(seqs: &[Value]) -> (f64, f64, f64) {
    let mean = |liquid: &str| {
        let v: Vec<f64> = seqs
            .iter()
            .filter(|s| s["truth"]["liquid"] == liquid)
            .map(|s| s["viscosity_cst"].as_f64().unwrap())
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    (mean("milk"), mean("cream"), mean("buttermilk"))
}

/// The error of a command that must fail (exit 1): its stderr.
fn err(o: Output) -> String {
    assert_eq!(o.status.code(), Some(1));
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// (NN errors, regression-class errors, sequences counted) over a report's sequences of the
/// model's classes, computed here from each sequence's truth, NN class and regressed viscosity
/// against the model's class viscosities (the regression class is the class nearest in cSt; each
/// sequence's recorded `regression_class` must be that one).
fn count_errors(seqs: &[Value], model: &Value) -> (usize, usize, usize) {
    let classes: Vec<(String, f64)> = model["classes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["name"].as_str().unwrap().to_string(),
                c["viscosity_cst"].as_f64().unwrap(),
            )
        })
        .collect();
    let (mut nn, mut rc, mut m) = (0, 0, 0);
    for s in seqs {
        let liquid = s["truth"]["liquid"].as_str().unwrap();
        if !s["error"].is_null() || !classes.iter().any(|(c, _)| c == liquid) {
            continue;
        }
        m += 1;
        let nu = s["viscosity_cst"].as_f64().unwrap();
        let nearest = &classes
            .iter()
            .min_by(|a, b| (a.1 - nu).abs().total_cmp(&(b.1 - nu).abs()))
            .unwrap()
            .0;
        assert_eq!(s["regression_class"], nearest.as_str(), "{s}");
        nn += usize::from(s["nn_class"] != liquid);
        rc += usize::from(nearest != liquid);
    }
    (nn, rc, m)
}

/// The `a/b` figure that follows `label` in `text` (the report's own count, read back).
fn figure_after(text: &str, label: &str) -> (usize, usize) {
    let at = text
        .find(label)
        .unwrap_or_else(|| panic!("{label:?} not in:\n{text}"));
    let rest = text[at + label.len()..].trim_start();
    let figure: String = rest
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '/')
        .collect();
    let (a, b) = figure
        .split_once('/')
        .unwrap_or_else(|| panic!("no a/b after {label:?}: {rest:.40}"));
    (a.parse().unwrap(), b.parse().unwrap())
}

/// Renders a sweep file's dataset into `out` on the CPU.
fn render(sweep: &Path, out: &Path) {
    let start = std::time::Instant::now();
    ok(&liquidsim(&[
        "dataset",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]));
    eprintln!(
        "{} rendered in {:.0} s",
        sweep.display(),
        start.elapsed().as_secs_f64()
    );
}

fn read(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn bad_input_is_refused_before_anything_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let model = tmp.path().join("model.json");
    crate::hostile_recordings::synthetic_model(&model);
    // A folder that is no sequence; a damaged model.
    let e = err(liquidsim(&[
        "estimate",
        "viscosity",
        tmp.path().to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
    ]));
    assert!(e.contains("not a sequence folder"), "{e}");
    let bad = tmp.path().join("bad.json");
    std::fs::write(&bad, "{\"window\": 3}").unwrap();
    let e = err(liquidsim(&[
        "estimate",
        "viscosity",
        tmp.path().to_str().unwrap(),
        "--model",
        bad.to_str().unwrap(),
    ]));
    assert!(
        e.contains("bad.json") && e.contains("not a viscosity model"),
        "{e}"
    );
    // eval on a dataset of still views, or on no dataset at all.
    let still = tmp.path().join("still");
    std::fs::create_dir_all(&still).unwrap();
    std::fs::write(
        still.join("manifest.jsonl"),
        "{\"index\": 0, \"path\": \"samples/000000\", \"liquid\": \"milk\"}\n",
    )
    .unwrap();
    let e = err(liquidsim(&[
        "eval",
        "viscosity",
        still.to_str().unwrap(),
        "--quiet",
    ]));
    assert!(e.contains("still view, not a sequence"), "{e}");
    let empty = tmp.path().join("empty");
    std::fs::create_dir_all(empty.join("frames")).unwrap();
    let e = err(liquidsim(&[
        "eval",
        "viscosity",
        empty.to_str().unwrap(),
        "--quiet",
    ]));
    assert!(e.contains("no manifest.jsonl"), "{e}");
    // Signal settings out of range are refused before anything is read or written.
    for (setting, says) in [
        ("--window=1", "variance window n must be at least 2"),
        ("--trigger-rho=1.0", "must lie in [0, 1)"),
        ("--trigger-rho=-0.1", "must lie in [0, 1)"),
    ] {
        let e = err(liquidsim(&[
            "eval",
            "viscosity",
            still.to_str().unwrap(),
            setting,
            "--quiet",
        ]));
        assert!(e.contains(says), "{setting}: {e}");
    }
    assert!(!still.join("eval_viscosity").exists() && !empty.join("eval_viscosity").exists());
}

/// The reduced sweeps' renders (38 sequences of 700 frames, about 5 min on 2 cores): see
/// [`paper_scale::eval_viscosity_on_the_reduced_sweep`].
fn eval_viscosity_on_the_reduced_sweep() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("reduced");
    let sweeps = common::root().join("scenes/sweeps");
    // The test set shares no sequence with the training set: the reduced test sweep (another
    // seed, a pot and a bowl of other sizes, kefir unseen), one trial each (8 sequences).
    let test_sweep = tmp.path().join("reduced_test.toml");
    std::fs::write(
        &test_sweep,
        common::edit(
            &std::fs::read_to_string(sweeps.join("paper_viscosity_reduced_test.toml")).unwrap(),
            "runs = 2\n",
            "runs = 1\n",
        ),
    )
    .unwrap();
    let test = tmp.path().join("reduced_test");
    // The two sweeps render at once, as two processes: each frame's world is built on one core
    // beside its sensor, and two processes fill the cores better than one (docs/performance.md).
    std::thread::scope(|s| {
        s.spawn(|| render(&sweeps.join("paper_viscosity_reduced.toml"), &data));
        s.spawn(|| render(&test_sweep, &test));
    });
    let out = tmp.path().join("eval");
    let summary = ok(&liquidsim(&[
        "eval",
        "viscosity",
        data.to_str().unwrap(),
        "--test",
        test.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]));
    eprintln!("{summary}");
    let report = read(&out.join("report.json"));
    let model = read(&out.join("model.json"));
    let seqs = report["training"]["sequences"].as_array().unwrap();
    assert_eq!(seqs.len(), 30);
    assert!(
        seqs.iter().all(|s| s["error"].is_null()),
        "failed sequences: {seqs:?}"
    );
    // Nearest neighbour, leave-one-out: under 5 % wrong (at most one of 30).
    let (nn, rc, m) = count_errors(seqs, &model);
    assert_eq!(m, 30);
    assert!((nn as f64) < 0.05 * 30.0, "{nn} NN errors");
    assert!(
        (report["e_nn"].as_f64().unwrap() - nn as f64 / 30.0).abs() < 1e-12,
        "E_NN {} against {nn}/30 counted",
        report["e_nn"]
    );
    // The report states the counts that its sequences give (beside the paper's 7/360 and
    // 12/360), in the terminal summary and in report.md's table alike.
    assert_eq!(
        figure_after(&summary, "NN leave-one-out errors"),
        (nn, m),
        "{summary}"
    );
    assert_eq!(
        figure_after(&summary, "regression-based classification errors"),
        (rc, m),
        "{summary}"
    );
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert_eq!(figure_after(&md, "| NN classification error |"), (nn, m));
    assert_eq!(
        figure_after(&md, "| regression-based classification error |"),
        (rc, m)
    );
    // The regression orders the liquids: mean leave-one-out viscosity milk < cream <
    // buttermilk.
    let (mi, c, b) = liquid_means(seqs);
    assert!(
        mi < c && c < b,
        "milk {mi:.1}, cream {c:.1}, buttermilk {b:.1} cSt"
    );
    // The fitted decay follows the model's damping. σ is a variance and would decay at 2γ,
    // but the sloshing amplitude (1–2 mm) is below the Kinect's depth step at 0.85 m
    // (≈ 2 mm), where a quantised oscillation's variance grows like A rather than A²: k lies
    // between γ and 2γ (measured 0.46–0.64 of 2γ), and it orders the liquids.
    let ratio = &report["k_over_2gamma"];
    for (liquid, r) in ratio.as_object().unwrap() {
        let r = r.as_f64().unwrap();
        assert!((0.35..1.1).contains(&r), "{liquid}: k / 2γ = {r}");
    }
    let k_of = |liquid: &str| {
        let v: Vec<f64> = seqs
            .iter()
            .filter(|s| s["truth"]["liquid"] == liquid && s["truth"]["container"] == "pot")
            .map(|s| s["k"][0].as_f64().unwrap())
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    assert!(k_of("milk") < k_of("cream") && k_of("cream") < k_of("buttermilk"));
    // The test set: every sequence evaluated, kefir (unseen) outside the counts; the counts
    // the report states are the ones its sequences give.
    let tests = report["tests"].as_array().unwrap();
    assert_eq!(tests.len(), 1);
    let tseqs = tests[0]["sequences"].as_array().unwrap();
    assert_eq!(tseqs.len(), 8);
    assert!(
        tseqs.iter().all(|s| s["error"].is_null()),
        "failed test sequences: {tseqs:?}"
    );
    let (tnn, trc, tm) = count_errors(tseqs, &model);
    assert_eq!(tm, 6, "kefir is no training class");
    eprintln!("test set: NN errors {tnn}/{tm}, regression-class errors {trc}/{tm}");
    assert_eq!(figure_after(&summary, "NN errors"), (tnn, tm), "{summary}");
    // The nearest neighbour carries over to the unseen pot and bowl (measured 0 of 12 on both
    // trials of the test sweep): at most one of the six known-liquid sequences wrong.
    assert!(tnn <= 1, "{tnn} of {tm} NN errors on the unseen containers");
    for f in [
        "report.md",
        "report.json",
        "model.json",
        "sigma.png",
        "spectra.png",
        "search_nn.png",
        "search_regression.png",
        "conditions.png",
        "conditions_test1.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // estimate viscosity on one training sequence with the trained model: the same crop and
    // decay fit as the evaluation's, so the same start frame and k.
    let one = data.join("samples/000000");
    let model_path = out.join("model.json");
    let text = ok(&liquidsim(&[
        "estimate",
        "viscosity",
        one.to_str().unwrap(),
        "--model",
        model_path.to_str().unwrap(),
        "--json",
    ]));
    let est: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(est["estimate"]["nn_class"], "milk");
    let same = seqs
        .iter()
        .find(|s| {
            s["truth"]["dir"]
                .as_str()
                .unwrap()
                .ends_with("samples/000000")
        })
        .unwrap();
    assert_eq!(same["truth"]["liquid"], "milk");
    let (k_est, k_eval) = (
        est["estimate"]["k_per_frame"].as_f64().unwrap(),
        same["k"][0].as_f64().unwrap(),
    );
    assert!(
        (k_est - k_eval).abs() <= 1e-9 * k_eval.abs(),
        "estimate k {k_est} against eval's {k_eval}"
    );
    // The regressed viscosity of a training sequence lies within three leave-one-out RMS
    // errors of milk's.
    let nu = est["estimate"]["viscosity_cst"].as_f64().unwrap();
    let nu_milk = same["truth"]["viscosity_cst"].as_f64().unwrap();
    let e_r = report["e_r_cst"].as_f64().unwrap();
    assert!(
        (nu - nu_milk).abs() <= 3.0 * e_r,
        "ν {nu} cSt against milk's {nu_milk} (E_R {e_r})"
    );

    // The one-standard-error rule for the regression's (N_d, N_ft): a model no larger than
    // the minimum's, whose E_R lies within the recorded bound (the minimum plus its standard
    // error), and which still orders the liquids.
    let out_se = tmp.path().join("eval_one_se");
    ok(&liquidsim(&[
        "eval",
        "viscosity",
        data.to_str().unwrap(),
        "--out",
        out_se.to_str().unwrap(),
        "--regression-selection",
        "one-se",
        "--quiet",
    ]));
    let (m_min, m_se) = (model, read(&out_se.join("model.json")));
    assert_eq!(m_min["search"]["regression_selection"], "minimum_error");
    assert_eq!(m_se["search"]["regression_selection"], "one_standard_error");
    let size = |m: &Value| {
        m["regression_params"]["n_d"].as_u64().unwrap()
            + m["regression_params"]["n_ft"].as_u64().unwrap()
    };
    assert!(size(&m_se) <= size(&m_min));
    let best = m_se["search"]["regression"]["best_error"].as_f64().unwrap();
    let bound = m_se["search"]["regression_bound"].as_f64().unwrap();
    let (d, f) = (
        m_se["regression_params"]["n_d"].as_u64().unwrap() as usize,
        m_se["regression_params"]["n_ft"].as_u64().unwrap() as usize,
    );
    let chosen = m_se["search"]["regression"]["error"][d - 1][f - 1]
        .as_f64()
        .unwrap();
    assert!(
        best <= chosen && chosen <= bound && bound > best,
        "{best} {chosen} {bound}"
    );
    let r_se = read(&out_se.join("report.json"));
    let seqs_se = r_se["training"]["sequences"].as_array().unwrap();
    let (mi, c, b) = liquid_means(seqs_se);
    assert!(
        mi < c && c < b,
        "one-se: milk {mi:.1}, cream {c:.1}, buttermilk {b:.1} cSt"
    );

    // A sequence too short for N_raw.
    let short = tmp.path().join("short");
    std::fs::create_dir_all(short.join("frames")).unwrap();
    // 400 frames: the trigger fires (at about frame 160 for milk in the pot), N_raw = 500 do
    // not fit.
    for k in 0..400 {
        let name = format!("{k:05}");
        let from = one.join("frames").join(&name);
        let to = short.join("frames").join(&name);
        std::fs::create_dir_all(&to).unwrap();
        for f in ["depth.exr", "meta.json"] {
            std::fs::copy(from.join(f), to.join(f)).unwrap();
        }
    }
    let e = err(liquidsim(&[
        "estimate",
        "viscosity",
        short.to_str().unwrap(),
        "--model",
        model_path.to_str().unwrap(),
    ]));
    assert!(e.contains("too short"), "{e}");
}

/// Tests that render paper-scale data; they run with `LIQUIDSIM_FULL_TESTS=1`.
mod paper_scale {
    #[test]
    fn eval_viscosity_on_the_reduced_sweep() {
        skip_unless_full!();
        super::eval_viscosity_on_the_reduced_sweep();
    }
}
