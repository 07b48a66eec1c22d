//! Paper 2's viscosity estimators end to end on the shipped reduced sweep (three liquids in a pot
//! and a bowl, five trials each): `liquidsim eval viscosity` (leave-one-out nearest neighbour
//! and regression) and `estimate viscosity` on one sequence; plus the clear errors on bad input.

mod common;

use serde_json::Value;
use std::process::Output;

use common::{expect_ok as ok, run_cli as liquidsim};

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

#[test]
fn eval_viscosity_on_the_reduced_sweep() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("reduced");
    let sweep = common::root().join("scenes/sweeps/paper_viscosity_reduced.toml");
    let start = std::time::Instant::now();
    ok(&liquidsim(&[
        "dataset",
        sweep.to_str().unwrap(),
        "--out",
        data.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]));
    eprintln!("rendered in {:.0} s", start.elapsed().as_secs_f64());
    let out = tmp.path().join("eval");
    let summary = ok(&liquidsim(&[
        "eval",
        "viscosity",
        data.to_str().unwrap(),
        "--test",
        data.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]));
    eprintln!("{summary}");
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let seqs = report["training"]["sequences"].as_array().unwrap();
    assert_eq!(seqs.len(), 30);
    assert!(
        seqs.iter().all(|s| s["error"].is_null()),
        "failed sequences: {seqs:?}"
    );
    // Nearest neighbour, leave-one-out: under 5 % wrong (at most one of 30).
    let wrong = seqs
        .iter()
        .filter(|s| s["nn_class"] != s["truth"]["liquid"])
        .count();
    assert!((wrong as f64) < 0.05 * 30.0, "{wrong} NN errors");
    assert!(report["e_nn"].as_f64().unwrap() < 0.05);
    // The regression orders the liquids: mean leave-one-out viscosity milk < cream < buttermilk.
    let (m, c, b) = liquid_means(seqs);
    assert!(
        m < c && c < b,
        "milk {m:.1}, cream {c:.1}, buttermilk {b:.1} cSt"
    );
    // The fitted decay follows the model's damping. σ is a variance and would decay at 2γ, but
    // the sloshing amplitude (1–2 mm) is below the Kinect's depth step at 0.85 m (≈ 2 mm), where
    // a quantised oscillation's variance grows like A rather than A²: k lies between γ and 2γ
    // (measured 0.46–0.64 of 2γ), and it orders the liquids.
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
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains("7/360") && md.contains("12/360"),
        "paper figures beside ours"
    );
    // estimate viscosity on one sequence with the trained model.
    let one = data.join("samples/000000");
    let model = out.join("model.json");
    let text = ok(&liquidsim(&[
        "estimate",
        "viscosity",
        one.to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
        "--json",
    ]));
    let est: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(est["estimate"]["nn_class"], "milk");
    assert!(est["estimate"]["viscosity_cst"]
        .as_f64()
        .unwrap()
        .is_finite());

    // The one-standard-error rule for the regression's (N_d, N_ft): a model no larger than the
    // minimum's, whose E_R lies within the recorded bound (the minimum plus its standard error),
    // and which still orders the liquids.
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
    let read = |p: std::path::PathBuf| -> Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let (m_min, m_se) = (read(model.clone()), read(out_se.join("model.json")));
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
    let r_se = read(out_se.join("report.json"));
    let seqs_se = r_se["training"]["sequences"].as_array().unwrap();
    let (m, c, b) = liquid_means(seqs_se);
    assert!(
        m < c && c < b,
        "one-se: milk {m:.1}, cream {c:.1}, buttermilk {b:.1} cSt"
    );

    // Bad input: a folder that is no sequence, a damaged model, a sequence too short for N_raw.
    let err = |o: Output| {
        assert_eq!(o.status.code(), Some(1));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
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
        one.to_str().unwrap(),
        "--model",
        bad.to_str().unwrap(),
    ]));
    assert!(
        e.contains("bad.json") && e.contains("not a viscosity model"),
        "{e}"
    );
    let short = tmp.path().join("short");
    std::fs::create_dir_all(short.join("frames")).unwrap();
    // 400 frames: the trigger fires (at about frame 160 for milk in the pot), N_raw = 500 do not fit.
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
        model.to_str().unwrap(),
    ]));
    assert!(e.contains("too short"), "{e}");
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
    let e = err(liquidsim(&[
        "eval",
        "viscosity",
        short.to_str().unwrap(),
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
    assert!(!still.join("eval_viscosity").exists() && !short.join("eval_viscosity").exists());
}
