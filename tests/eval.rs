//! The evaluation: simulator determinism, the paper's error metrics, and `sim` then `eval`
//! end to end on the tiny world.

mod common;

use std::f64::consts::PI;
use std::path::Path;
use std::process::Command;
use vlgloc::Pose2;
use vlgloc::dataset::format::Dataset;
use vlgloc::dataset::from_sim::{SimParams, simulate};
use vlgloc::eval::metrics::Stats;
use vlgloc::eval::run::{EvalSettings, Method, evaluate};
use vlgloc::sim::world::Env;

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn error_metrics_are_the_papers() {
    let gt = Pose2::new(1.0, 2.0, 3.1);
    // e_trans: Euclidean distance.
    assert!((Pose2::new(4.0, 6.0, 0.0).translation_error_m(&gt) - 5.0).abs() < 1e-12);
    // e_rot = |wrap(θ̂ − θ)|: across the ±π cut the error is small, not 2π − small.
    let e = Pose2::new(0.0, 0.0, -3.1).rotation_error_rad(&gt);
    assert!((e - (2.0 * PI - 6.2)).abs() < 1e-12, "{e}");
    assert!((Pose2::new(0.0, 0.0, 3.1 + PI).rotation_error_rad(&gt) - PI).abs() < 1e-9);
    assert_eq!(gt.rotation_error_rad(&gt), 0.0);
    assert!(
        (Pose2::new(0.0, 0.0, 3.1 + 4.0 * PI + 0.25).rotation_error_rad(&gt) - 0.25).abs() < 1e-9
    );
    // Mean ± population std, as in the tables.
    let s = Stats::of(&[1.0, 2.0, 3.0, 4.0]);
    assert_eq!(s.mean, 2.5);
    assert!((s.std - 1.25f64.sqrt()).abs() < 1e-12);
    assert_eq!(s.median, 2.5);
    assert_eq!(s.paper(), "2.50±1.12");
    assert_eq!(Stats::of(&[]).paper(), "—");
}

#[test]
fn simulation_is_determined_by_the_seed() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b, c) = (
        tmp.path().join("a"),
        tmp.path().join("b"),
        tmp.path().join("c"),
    );
    for env in [Env::Tiny, Env::Retail] {
        simulate(&SimParams::new(env, 7, 15), &a, None).unwrap();
        simulate(&SimParams::new(env, 7, 15), &b, None).unwrap();
        simulate(&SimParams::new(env, 8, 15), &c, None).unwrap();
        for f in [
            "frames.jsonl",
            "dataset.json",
            "map/footprints.geojson",
            "map/map.pgm",
            "truth/world.json",
        ] {
            assert_eq!(read(&a.join(f)), read(&b.join(f)), "{env}: {f}");
        }
        assert_ne!(read(&a.join("frames.jsonl")), read(&c.join("frames.jsonl")));
        // The world and its raster do not depend on the seed; the annotations do.
        assert_eq!(
            read(&a.join("truth/world.json")),
            read(&c.join("truth/world.json"))
        );
        assert_eq!(read(&a.join("map/map.pgm")), read(&c.join("map/map.pgm")));
        if env == Env::Retail {
            assert_ne!(
                read(&a.join("map/footprints.geojson")),
                read(&c.join("map/footprints.geojson"))
            );
        }
    }
    // More frames extend the trajectory without changing the first ones.
    simulate(&SimParams::new(Env::Tiny, 7, 15), &a, None).unwrap();
    simulate(&SimParams::new(Env::Tiny, 7, 20), &c, None).unwrap();
    let short = String::from_utf8(read(&a.join("frames.jsonl"))).unwrap();
    let long = String::from_utf8(read(&c.join("frames.jsonl"))).unwrap();
    assert!(long.starts_with(&short));
}

#[test]
fn a_simulated_dataset_is_a_normal_map_and_frames() {
    let tmp = tempfile::tempdir().unwrap();
    simulate(&SimParams::new(Env::Retail, 1, 12), tmp.path(), None).unwrap();
    let ds = Dataset::load(tmp.path()).unwrap();
    assert_eq!(ds.frames.len(), 12);
    let map = vlgloc::map::MapDir::load(&ds.map_dir()).unwrap();
    assert!(map.occupancy.is_some() && map.rig_from_file);
    assert!(map.footprints.labels().contains(&"snack".to_string()));
    let mut t_prev = -1.0;
    for f in &ds.frames {
        let scan = f.scan.as_ref().unwrap();
        assert_eq!(scan.ranges.len(), 360);
        let det = f.detections.as_ref().unwrap();
        assert_eq!(det.cameras.len(), 3);
        assert!(f.odometry.is_some() && f.images.is_none());
        let dt = f.t - t_prev;
        assert!(
            t_prev < 0.0 || (0.95..=2.15).contains(&dt),
            "frame spacing {dt}"
        );
        t_prev = f.t;
        // Ground truth in the free space of the map.
        let g = map.occupancy.as_ref().unwrap();
        let (c, r) = g
            .world_to_cell({
                let g = f.ground_truth.unwrap();
                [g.x, g.y]
            })
            .unwrap();
        assert!(vlgloc::map::OccupancyGrid::is_free_value(
            g.cells[g.index(c, r)]
        ));
    }
}

#[test]
fn sim_then_eval_end_to_end() {
    let tmp = tempfile::tempdir().unwrap();
    let ds_dir = tmp.path().join("tiny");
    let bin = env!("CARGO_BIN_EXE_vlgloc");
    let ds_arg = ds_dir.to_str().unwrap();
    common::vlgloc_ok(&[
        "sim", "--env", "tiny", "--frames", "12", "--seed", "3", "--out", ds_arg,
    ]);
    let eval_dir = tmp.path().join("eval");
    let out = Command::new(bin)
        .args([
            "eval",
            "--frames",
            "4",
            "--hypotheses",
            "20000",
            "--dataset",
        ])
        .arg(&ds_dir)
        .arg("--out")
        .arg(&eval_dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for m in ["MCL", "CBGL", "VLG-Loc (VO)", "VLG-Loc (VS)"] {
        assert!(stdout.contains(&format!("| {m} |")), "{stdout}");
    }
    for f in [
        "results.md",
        "results.csv",
        "frames.csv",
        "eval.json",
        "cdf_trans.svg",
        "cdf_trans.png",
        "cdf_rot.svg",
        "bars_trans.png",
        "bars_rot.svg",
    ] {
        assert!(eval_dir.join(f).exists(), "{f} missing");
    }
    let frames = std::fs::read_to_string(eval_dir.join("frames.csv")).unwrap();
    assert_eq!(frames.lines().count(), 1 + 4 * 4);
    // An unknown label to exclude is an error naming it.
    let out = Command::new(bin)
        .args([
            "eval",
            "--frames",
            "1",
            "--hypotheses",
            "1000",
            "--exclude-label",
            "no such thing",
            "--dataset",
        ])
        .arg(&ds_dir)
        .arg("--out")
        .arg(&eval_dir)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no such thing"));
    // A missing dataset says what it expected.
    let out = Command::new(bin)
        .args(["eval", "--dataset"])
        .arg(tmp.path())
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("dataset.json"));
}

#[test]
fn methods_share_hypotheses_and_localize_in_the_tiny_room() {
    let tmp = tempfile::tempdir().unwrap();
    simulate(&SimParams::new(Env::Tiny, 5, 10), tmp.path(), None).unwrap();
    let ds = Dataset::load(tmp.path()).unwrap();
    let settings = EvalSettings {
        hypotheses: 30_000,
        frames: Some(3),
        ..Default::default()
    };
    let a = evaluate(&ds, &settings, &Method::ALL, &[], &|_, _| {}).unwrap();
    let b = evaluate(&ds, &settings, &Method::ALL, &[], &|_, _| {}).unwrap();
    let strip = |r: &vlgloc::eval::run::EvalReport| {
        r.frames
            .iter()
            .map(|f| (f.method, f.estimate, f.ties))
            .collect::<Vec<_>>()
    };
    assert_eq!(strip(&a), strip(&b), "evaluation is deterministic");
    assert_eq!(a.frames_used, 3);
    // The scan methods find a 6 m × 4 m room with four boxes.
    for m in [Method::Mcl, Method::Cbgl, Method::Vs] {
        let s = a.summary(m).unwrap();
        assert!(s.e_trans.median < 0.5, "{m}: {:?}", s.e_trans);
    }
    // The ablation removes each of the four labels once.
    let abl = vlgloc::eval::ablate::ablate(&ds, &settings, Method::Vo, &|_, _| {}).unwrap();
    let mut labels: Vec<&str> = abl.rows.iter().map(|r| r.label.as_str()).collect();
    labels.sort();
    assert_eq!(labels, ["a", "b", "c", "d"]);
}

#[test]
fn datasets_with_bad_lines_name_the_line() {
    let tmp = tempfile::tempdir().unwrap();
    simulate(&SimParams::new(Env::Tiny, 1, 3), tmp.path(), None).unwrap();
    let frames = tmp.path().join("frames.jsonl");
    let mut text = std::fs::read_to_string(&frames).unwrap();
    text.push_str("{\"id\": \"x\", \"t\": 0, \"ground_truth\": {\"x\": 1}}\n");
    std::fs::write(&frames, text).unwrap();
    let e = Dataset::load(tmp.path()).unwrap_err().to_string();
    assert!(e.contains("frames.jsonl: line 4"), "{e}");
}
