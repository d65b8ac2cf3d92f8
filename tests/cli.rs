//! The command line on good and bad input: clear errors that name the file and what is
//! wrong, non-zero exit, never a panic.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn vlgloc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vlgloc"))
        .args(args)
        .output()
        .expect("runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Fails with a message containing every one of `needles`, and does not panic.
fn assert_clear_error(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert!(
        !o.status.success(),
        "expected failure, got success: {}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(!err.contains("panicked"), "panic: {err}");
    for n in needles {
        assert!(err.contains(n), "error should mention {n:?}: {err}");
    }
}

/// A small valid map: a 6 m × 4 m free grid with a wall border and two boxes.
fn write_map(dir: &Path) {
    use vlgloc::map::occupancy::{FREE, OCCUPIED};
    let mut grid = vlgloc::map::OccupancyGrid::new_filled(120, 80, 0.05, [0.0, 0.0, 0.0], FREE);
    for r in 0..80 {
        for c in 0..120 {
            if r == 0 || c == 0 || r == 79 || c == 119 {
                let i = grid.index(c, r);
                grid.cells[i] = OCCUPIED;
            }
        }
    }
    vlgloc::map::ros::save_ros_map(&grid, dir, "map").unwrap();
    std::fs::write(dir.join("footprints.geojson"), GOOD_GEOJSON).unwrap();
}

const GOOD_GEOJSON: &str = r#"{"type":"FeatureCollection","features":[
 {"type":"Feature","properties":{"id":"a","label":"snack"},"geometry":{"type":"Polygon","coordinates":[[[1,1],[2,1],[2,1.5],[1,1.5],[1,1]]]}},
 {"type":"Feature","properties":{"id":"b","label":"drink"},"geometry":{"type":"Polygon","coordinates":[[[4,2.5],[5,2.5],[5,3],[4,3],[4,2.5]]]}}]}"#;

fn map_with_geojson(geojson: &str) -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    write_map(d.path());
    std::fs::write(d.path().join("footprints.geojson"), geojson).unwrap();
    d
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn help_is_there_for_every_command() {
    for cmd in [
        &["--help"][..],
        &["localize", "--help"],
        &["score", "--help"],
        &["check-map", "--help"],
        &["demo-store", "--help"],
    ] {
        let o = vlgloc(cmd);
        assert!(o.status.success(), "{cmd:?}");
        assert!(
            String::from_utf8_lossy(&o.stdout).contains("Usage"),
            "{cmd:?}"
        );
    }
}

#[test]
fn malformed_geojson_names_the_file() {
    let d = map_with_geojson("{not json");
    let o = vlgloc(&["check-map", d.path().to_str().unwrap()]);
    assert_clear_error(&o, &["footprints.geojson"]);
}

#[test]
fn polygon_with_two_points_names_the_feature() {
    let d = map_with_geojson(
        r#"{"type":"FeatureCollection","features":[{"type":"Feature","properties":{"id":"shelf-7","label":"gum"},"geometry":{"type":"Polygon","coordinates":[[[1,1],[2,1],[1,1]]]}}]}"#,
    );
    let o = vlgloc(&["check-map", d.path().to_str().unwrap()]);
    assert_clear_error(&o, &["footprints.geojson", "shelf-7"]);
}

#[test]
fn non_finite_coordinates_are_rejected() {
    let d = map_with_geojson(
        r#"{"type":"FeatureCollection","features":[{"type":"Feature","properties":{"id":"x","label":"gum"},"geometry":{"type":"Polygon","coordinates":[[[1,1],[2,1e999],[2,2],[1,2]]]}}]}"#,
    );
    let o = vlgloc(&["check-map", d.path().to_str().unwrap()]);
    assert_clear_error(&o, &["footprints.geojson"]);
}

#[test]
fn an_empty_map_is_an_error() {
    let d = tempfile::tempdir().unwrap();
    let o = vlgloc(&["check-map", d.path().to_str().unwrap()]);
    assert_clear_error(&o, &["empty map"]);
}

#[test]
fn yaml_with_a_missing_key_names_it() {
    let d = map_with_geojson(GOOD_GEOJSON);
    let yaml = std::fs::read_to_string(d.path().join("map.yaml")).unwrap();
    let without: String = yaml
        .lines()
        .filter(|l| !l.starts_with("resolution"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(d.path().join("map.yaml"), without).unwrap();
    let o = vlgloc(&["check-map", d.path().to_str().unwrap()]);
    assert_clear_error(&o, &["map.yaml", "resolution"]);
}

#[test]
fn a_scan_with_empty_ranges_is_rejected() {
    let d = map_with_geojson(GOOD_GEOJSON);
    let scan = write(
        d.path(),
        "scan.json",
        r#"{"angle_min":0,"angle_increment":0.01,"range_min":0.1,"range_max":10,"ranges":[]}"#,
    );
    let o = vlgloc(&[
        "localize",
        "--map",
        d.path().to_str().unwrap(),
        "--scan",
        &scan,
        "--hypotheses",
        "1000",
    ]);
    assert_clear_error(&o, &["scan.json", "ranges"]);
}

#[test]
fn unknown_detected_labels_are_reported_not_dropped() {
    let d = map_with_geojson(GOOD_GEOJSON);
    let det = write(
        d.path(),
        "det.json",
        r#"{"cameras":[["snack","wooden panel"],[],["drink"]]}"#,
    );
    let o = vlgloc(&[
        "localize",
        "--map",
        d.path().to_str().unwrap(),
        "--detections",
        &det,
        "--hypotheses",
        "5000",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("wooden panel"));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in [
        "x", "y", "theta", "score", "estimate", "mode", "cameras", "rays",
    ] {
        assert!(v.get(key).is_some(), "missing {key}: {v}");
    }
    assert!(v["estimate"]["ties"].as_u64().unwrap() >= 1, "{v}");
    assert_eq!(v["mode"], "vision");
    assert_eq!(v["cameras"][0]["unmatched"][0], "wooden panel");
}

#[test]
fn excluding_a_label_the_map_lacks_is_an_error() {
    let d = map_with_geojson(GOOD_GEOJSON);
    let det = write(d.path(), "det.json", r#"{"cameras":[["snack"],[],[]]}"#);
    let o = vlgloc(&[
        "localize",
        "--map",
        d.path().to_str().unwrap(),
        "--detections",
        &det,
        "--exclude-label",
        "gum",
        "--hypotheses",
        "100",
    ]);
    assert_clear_error(&o, &["gum", "no such label"]);
}

#[test]
fn wrong_number_of_cameras_is_explained() {
    let d = map_with_geojson(GOOD_GEOJSON);
    let det = write(d.path(), "det.json", r#"{"cameras":[["snack"]]}"#);
    let o = vlgloc(&[
        "localize",
        "--map",
        d.path().to_str().unwrap(),
        "--detections",
        &det,
        "--hypotheses",
        "100",
    ]);
    assert_clear_error(&o, &["1 camera", "rig has 3"]);
}

#[test]
fn score_prints_the_documented_csv() {
    let d = map_with_geojson(GOOD_GEOJSON);
    let det = write(
        d.path(),
        "det.json",
        r#"{"cameras":[["snack"],[],["drink"]]}"#,
    );
    let poses = write(
        d.path(),
        "poses.csv",
        "x,y,theta\n1.5,0.5,1.5707963\n3,2,0\n",
    );
    let o = vlgloc(&[
        "score",
        "--map",
        d.path().to_str().unwrap(),
        "--detections",
        &det,
        "--poses",
        &poses,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let mut lines = out.lines();
    assert_eq!(
        lines.next(),
        Some("x,y,theta,S,vision_log_likelihood,scan_log_likelihood,cam0,cam1,cam2")
    );
    // At (1.5, 0.5) facing +y, the snack box (1..2 × 1..1.5) is straight ahead.
    let first: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(first[3], "1", "{first:?}");
    assert_eq!(first[6], "snack");
    let bad = write(d.path(), "bad.csv", "x,y,theta\n1,2\n");
    let o = vlgloc(&[
        "score",
        "--map",
        d.path().to_str().unwrap(),
        "--detections",
        &det,
        "--poses",
        &bad,
    ]);
    assert_clear_error(&o, &["bad.csv:2"]);
}

#[test]
fn localize_a_demo_frame() {
    let frames = common::demo_store_dir().join("frames");
    let mut dirs: Vec<_> = std::fs::read_dir(&frames)
        .expect("demo frames")
        .map(|e| e.unwrap().path())
        .collect();
    dirs.sort();
    let o = vlgloc(&[
        "localize",
        "--map",
        common::demo_store_dir().to_str().unwrap(),
        "--frame",
        dirs[0].to_str().unwrap(),
        "--hypotheses",
        "200000",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["mode"], "fused");
    assert!(v["error_m"].as_f64().unwrap() < 0.5, "{v}");
    assert_eq!(v["ros"]["header"]["frame_id"], "map");
    assert_eq!(v["ros"]["pose"]["pose"]["position"]["y"], v["y"]);
    assert_eq!(v["ros"]["pose"]["covariance"][7], v["covariance"][1][1]);
}

#[test]
fn heatmap_is_written_as_png_covering_the_grid() {
    let d = map_with_geojson(GOOD_GEOJSON);
    let det = write(
        d.path(),
        "det.json",
        r#"{"cameras":[["snack"],[],["drink"]]}"#,
    );
    let png = d.path().join("heat.png");
    let o = vlgloc(&[
        "localize",
        "--map",
        d.path().to_str().unwrap(),
        "--detections",
        &det,
        "--hypotheses",
        "20000",
        "--heatmap",
        png.to_str().unwrap(),
        "--heatmap-cell",
        "0.2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(&png).unwrap();
    // The 6 m × 4 m grid at 0.2 m per heatmap cell.
    assert_eq!((img.width(), img.height()), (30, 20));
}

#[test]
fn the_no_cache_variable_takes_1_and_0() {
    let d = map_with_geojson(GOOD_GEOJSON);
    let det = write(d.path(), "det.json", r#"{"cameras":[["snack"],[],[]]}"#);
    for value in ["1", "0", "true"] {
        let o = Command::new(env!("CARGO_BIN_EXE_vlgloc"))
            .args([
                "localize",
                "--map",
                d.path().to_str().unwrap(),
                "--detections",
                &det,
                "--hypotheses",
                "1000",
            ])
            .env("VLGLOC_NO_CACHE", value)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "VLGLOC_NO_CACHE={value}: {}",
            stderr(&o)
        );
    }
}

#[test]
fn track_starts_around_a_given_pose_or_the_first_ground_truth() {
    let drive = Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/demo-store/drives/retail-walk");
    let drive = drive.to_str().unwrap();
    let base = [
        "track",
        "--dataset",
        drive,
        "--method",
        "mcl",
        "--frames",
        "3",
        "--particles",
        "3000",
        "--min-particles",
        "1000",
        "--json",
    ];
    let with = |extra: &[&str]| vlgloc(&[&base[..], extra].concat());
    // Succeeds, and stderr says where the run started.
    let started = |o: &Output, start: &str| {
        assert!(o.status.success(), "{}", stderr(o));
        assert!(
            stderr(o).contains(&format!("start: {start}")),
            "{}",
            stderr(o)
        );
    };
    // At the first frame's ground truth (8.825, 5.125, −0.50904), nav2's σ's: the scan holds
    // the robot from the first frame on.
    let o = with(&["--start", "truth"]);
    started(
        &o,
        "around (8.825 m, 5.125 m, -0.509 rad), σ 0.500 m, 0.500 m, 0.262 rad",
    );
    let errors: Vec<f64> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["error_m"]
                .as_f64()
                .unwrap()
        })
        .collect();
    assert_eq!(errors.len(), 3);
    assert!(errors.iter().all(|&e| e < 0.1), "errors {errors:?}");
    // A pose and σ's of its own.
    started(
        &with(&["--start", "8.9,5.0,-0.4", "--start-sigma", "0.2,0.2,0.1"]),
        "around (8.900 m, 5.000 m, -0.400 rad), σ 0.200 m, 0.200 m, 0.100 rad",
    );
    // Without --start the run is global, and says so.
    started(&with(&[]), "the global hypotheses");
    // Bad values are named.
    assert_clear_error(
        &with(&["--start", "1,2"]),
        &["--start", "2 numbers, expected 3"],
    );
    assert_clear_error(
        &with(&["--start", "1,nan,0"]),
        &["--start", "not a finite number"],
    );
    assert_clear_error(
        &with(&["--start", "here"]),
        &["--start", "X,Y,THETA or `truth`"],
    );
    assert_clear_error(
        &with(&["--start", "truth", "--start-sigma", "0.5,-1,0.1"]),
        &["--start-sigma", "negative"],
    );
    assert_clear_error(&with(&["--start-sigma", "0.5,0.5,0.1"]), &["--start"]);
    // Off the map: said, not followed.
    assert_clear_error(
        &with(&["--start", "100,100,0"]),
        &["start (100, 100)", "free space"],
    );
}

/// A reader that stops early (`vlgloc advise --json … | head -c 16`) ends the command as
/// it ends `cat`: by SIGPIPE, with no panic and no message.
#[cfg(unix)]
#[test]
fn a_closed_pipe_ends_the_command_without_a_panic() {
    use std::io::Read;
    use std::process::{Command, Stdio};
    // The advice's JSON (~650 kB) is far more than a pipe holds: the write meets the
    // closed pipe.
    let root = env!("CARGO_MANIFEST_DIR");
    let mut child = Command::new(env!("CARGO_BIN_EXE_vlgloc"))
        .args(["advise", "--map", &format!("{root}/maps/demo-store")])
        .args(["--suggestions", "0", "--json", "--no-prepared-cache"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = child.stdout.take().unwrap();
    let mut first = [0u8; 16];
    out.read_exact(&mut first).unwrap();
    drop(out);
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let status = child.wait().unwrap();
    assert!(!err.contains("panicked"), "{err}");
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(status.signal(), Some(libc_sigpipe()), "{status:?}: {err}");
}

/// SIGPIPE's number on Linux and the BSDs.
#[cfg(unix)]
fn libc_sigpipe() -> i32 {
    13
}
