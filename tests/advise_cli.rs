//! `vlgloc advise` end to end: its JSON fields, the heatmap, a confusion model measured from
//! an `eval --log` log, from a dataset's perception settings and from a file, and `--apply`.

mod common;

use common::ADVISE_FAST as FAST;

use serde_json::Value;
use std::path::Path;

fn advise(args: &[&str]) -> Value {
    let mut a = vec!["advise"];
    a.extend_from_slice(args);
    a.extend_from_slice(&FAST);
    a.push("--json");
    let out = common::vlgloc_ok(&a);
    serde_json::from_slice(&out.stdout).expect("advise --json prints one JSON object")
}

fn retail(dir: &Path, p: f64, frames: usize) {
    // The store with gum and chocolate reported as snack at rate p.
    let (gum, chocolate) = (format!("gum=snack:{p}"), format!("chocolate=snack:{p}"));
    common::vlgloc_ok(&[
        "sim",
        "--env",
        "retail",
        "--frames",
        &frames.to_string(),
        "--seed",
        "1",
        "--confusion",
        &gum,
        "--confusion",
        &chocolate,
        "--out",
        dir.to_str().unwrap(),
    ]);
}

#[test]
fn the_json_names_coverage_error_grid_and_suggestions() {
    let tmp = tempfile::tempdir().unwrap();
    let png = tmp.path().join("layer.png");
    let map = common::demo_store_dir();
    let a = advise(&[
        "--map",
        map.to_str().unwrap(),
        "--heatmap",
        png.to_str().unwrap(),
    ]);
    let coverage = a["coverage"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&coverage), "{coverage}");
    assert!(a["mean_expected_error_m"].as_f64().unwrap() > 0.0);
    assert_eq!(a["model"], "perfect detections");
    let grid = &a["grid"];
    let columns: Vec<&str> = grid["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert_eq!(columns[3], "expected_error_m");
    let rows = grid["values"].as_array().unwrap();
    assert_eq!(
        rows.len(),
        a["stats"]["grid_poses"].as_u64().unwrap() as usize
    );
    assert_eq!(rows[0].as_array().unwrap().len(), columns.len());
    let suggestions = a["suggestions"].as_array().unwrap();
    assert!(
        !suggestions.is_empty(),
        "a demo store with two `snack` and two `drink` faces can be improved"
    );
    for (i, s) in suggestions.iter().enumerate() {
        assert_eq!(s["rank"], i + 1);
        for key in [
            "kind",
            "labels",
            "footprints",
            "coverage_after",
            "mean_expected_error_m_after",
            "sentence",
        ] {
            assert!(s.get(key).is_some(), "suggestion without {key}: {s}");
        }
        assert!(
            s["mean_expected_error_m_after"].as_f64().unwrap()
                < a["mean_expected_error_m"].as_f64().unwrap()
        );
    }
    let img = image::open(&png).unwrap();
    assert_eq!(img.width() as u64, grid["cols"].as_u64().unwrap());
}

#[test]
fn a_measured_model_finds_the_snack_problem_and_apply_performs_it() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("retail");
    retail(&ds, 0.9, 120);
    let log = tmp.path().join("eval.jsonl");
    common::vlgloc_ok(&[
        "eval",
        "--dataset",
        ds.to_str().unwrap(),
        "--methods",
        "vo",
        "--hypotheses",
        "20000",
        "--log",
        log.to_str().unwrap(),
        "--out",
        tmp.path().join("eval").to_str().unwrap(),
    ]);
    let lines = std::fs::read_to_string(&log).unwrap();
    assert_eq!(lines.lines().count(), 120, "one record per frame");
    let map = ds.join("map");
    let a = advise(&[
        "--map",
        map.to_str().unwrap(),
        "--log",
        log.to_str().unwrap(),
    ]);
    assert!(
        a["model"]
            .as_str()
            .unwrap()
            .contains("120 logged localizations")
    );
    let gum = &a["confusion"]["labels"]["gum"];
    assert!(gum["reported_as"]["snack"].as_f64().unwrap() > 0.3, "{gum}");
    let top = &a["suggestions"][0];
    assert!(
        top["labels"]
            .as_array()
            .unwrap()
            .iter()
            .any(|l| l == "snack"),
        "the top suggestion is about snack: {top}"
    );
    // --apply writes the relabeled map.
    let out = tmp.path().join("edited");
    let mut args = vec![
        "advise",
        "--map",
        map.to_str().unwrap(),
        "--log",
        log.to_str().unwrap(),
        "--apply",
        "1",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(&FAST);
    common::vlgloc_ok(&args);
    let before = vlgloc::map::MapDir::load(&map).unwrap().footprints;
    let after = vlgloc::map::MapDir::load(&out).unwrap().footprints;
    for r in top["relabel"].as_array().unwrap() {
        let f = after
            .footprints
            .iter()
            .find(|f| f.id == r["footprint"].as_str().unwrap())
            .unwrap();
        assert_eq!(f.label, r["label"].as_str().unwrap());
    }
    assert_ne!(before.labels(), after.labels());
}

#[test]
fn a_dataset_or_a_file_gives_the_model() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("retail");
    retail(&ds, 0.6, 20);
    let model_file = tmp.path().join("model.json");
    let a = advise(&[
        "--dataset",
        ds.to_str().unwrap(),
        "--frames",
        "10",
        "--model-out",
        model_file.to_str().unwrap(),
        "--suggestions",
        "0",
    ]);
    assert!(
        a["model"]
            .as_str()
            .unwrap()
            .starts_with("perception settings")
    );
    assert_eq!(a["probes"]["poses"], 10);
    assert!(a["suggestions"].as_array().unwrap().is_empty());
    let b = advise(&[
        "--map",
        ds.join("map").to_str().unwrap(),
        "--confusion",
        model_file.to_str().unwrap(),
        "--suggestions",
        "0",
    ]);
    assert_eq!(a["coverage"], b["coverage"]);
    assert_eq!(a["mean_expected_error_m"], b["mean_expected_error_m"]);
    // A broken file is refused with where and why.
    std::fs::write(&model_file, r#"{"labels": {"gum": {"recall": 2}}}"#).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_vlgloc"))
        .args(["advise", "--map"])
        .arg(ds.join("map"))
        .arg("--confusion")
        .arg(&model_file)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("model.json") && err.contains("gum"), "{err}");
}
