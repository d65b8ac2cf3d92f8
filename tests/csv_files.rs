//! CSV in and out through the `csv` crate: pose lists as people write them (byte order mark,
//! quotes, CRLF, mistakes), and the evaluation's results and frames files read back.

use vlgloc::Pose2;
use vlgloc::eval::metrics::Stats;
use vlgloc::eval::records::{FrameRecord, ResultsRecord, from_csv};
use vlgloc::eval::report::{frames_csv, results_csv};
use vlgloc::eval::run::{EvalReport, FrameResult, Method, MethodSummary};
use vlgloc::observation::poses_csv::{load_poses_csv, parse_poses_csv};

fn poses(text: &str) -> Vec<Pose2> {
    parse_poses_csv(text, "poses.csv").unwrap_or_else(|e| panic!("{e}"))
}

fn error(text: &str) -> String {
    parse_poses_csv(text, "poses.csv").unwrap_err().to_string()
}

#[test]
fn poses_with_a_byte_order_mark_quotes_and_crlf() {
    let want = vec![Pose2::new(1.0, 2.0, 0.5), Pose2::new(-1.5, 0.0, 3.0)];
    assert_eq!(poses("x,y,theta\n1,2,0.5\n-1.5,0,3\n"), want);
    assert_eq!(poses("\u{feff}x,y,theta\n1,2,0.5\n-1.5,0,3\n"), want);
    assert_eq!(
        poses("\"x\",\"y\",\"theta\"\n\"1\",2,\" 0.5 \"\n-1.5,\"0\",3"),
        want
    );
    assert_eq!(poses("x,y,theta\r\n1,2,0.5\r\n\r\n-1.5,0,3\r\n"), want);
    assert_eq!(
        poses("\u{feff}\"x\",\"y\",\"theta\"\r\n 1 , 2 , 0.5\r\n-1.5,0,\"3\""),
        want
    );
    // A header alone is an empty list.
    assert_eq!(poses("x,y,theta\n"), vec![]);
    // Through a file, as `vlgloc score --poses` reads it.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.csv");
    std::fs::write(&path, "\u{feff}x,y,theta\r\n1,2,0.5\r\n-1.5,0,3\r\n").unwrap();
    assert_eq!(load_poses_csv(&path).unwrap(), want);
}

#[test]
fn malformed_poses_name_the_line_and_field() {
    let e = error("x,y,theta\n1,2,0.5\n\n3,four,0\n");
    assert!(e.starts_with("poses.csv:4: "), "{e}");
    assert!(e.contains("`y`") && e.contains("\"four\""), "{e}");
    let e = error("\u{feff}x,y,theta\r\n\r\n\r\n1,2,0.5\r\n1,x,0\r\n");
    assert!(e.starts_with("poses.csv:5: ") && e.contains("`y`"), "{e}");
    let e = error("x,y,theta\r\n1,2,0.5\r\n1,2\r\n");
    assert!(
        e.starts_with("poses.csv:3: ") && e.contains("3 fields"),
        "{e}"
    );
    let e = error("x,y,theta\n1,2,\"inf\"\n");
    assert!(
        e.starts_with("poses.csv:2: ") && e.contains("`theta`"),
        "{e}"
    );
    let e = error("x,y,yaw\n1,2,0.5\n");
    assert!(
        e.starts_with("poses.csv:1: ") && e.contains("header"),
        "{e}"
    );
    let e = error("\n\n");
    assert!(e.contains("empty file"), "{e}");
}

/// A report on a dataset whose name and frame names need quoting.
fn report() -> EvalReport {
    let frame = |index: usize, method: Method, e: f64| FrameResult {
        frame: format!("frame {index}, \"left\""),
        index,
        method,
        estimate: Pose2::new(1.0 + e, 2.0, 0.123456),
        ground_truth: Pose2::new(1.0, 2.0, 0.1),
        e_trans: e,
        e_rot: 0.023456,
        ties: 3,
        time_ms: 12.34,
        covariance: Some(vlgloc::mcl::covariance::Covariance::diagonal(
            0.01, 0.04, 0.0001,
        )),
        mahalanobis: Some(1.5),
        mode_mahalanobis: Some(4.5),
        ambiguous: Some(index > 0),
    };
    let frames = vec![
        frame(0, Method::Mcl, 0.5),
        frame(4, Method::Mcl, 1.25),
        frame(0, Method::Vo, 0.0),
        frame(4, Method::Vo, 0.125),
    ];
    let methods = [Method::Mcl, Method::Vo]
        .into_iter()
        .map(|m| MethodSummary::of(m, &frames))
        .collect();
    EvalReport {
        dataset: "shop \"north\", level 2".into(),
        title: "Shop".into(),
        settings: Default::default(),
        exclude_labels: vec!["snack".into(), "gum, mint".into()],
        exclude_mode: Default::default(),
        frames_available: 10,
        frames_used: 2,
        free_area_m2: 50.0,
        table_cell_m: Some(0.1),
        prepare_ms: 1.0,
        methods,
        skipped: vec![],
        frames,
        elapsed_ms: 2.0,
    }
}

#[test]
fn results_and_frames_read_back_with_the_csv_crate() {
    let r = report();
    let results = results_csv(&[&r]);
    // The bytes the hand-written writer produced.
    assert_eq!(
        results.lines().next().unwrap(),
        "dataset,method,frames,e_trans_mean,e_trans_std,e_trans_median,e_rot_mean,e_rot_std,e_rot_median,success_rate,time_ms_mean,excluded_labels"
    );
    assert_eq!(
        results.lines().nth(1).unwrap(),
        "\"shop \"\"north\"\", level 2\",mcl,2,0.8750,0.3750,0.8750,0.0235,0.0000,0.0235,0.5000,12.3,\"snack|gum, mint\""
    );
    let frames = frames_csv(&r);
    assert_eq!(
        frames.lines().nth(2).unwrap(),
        "\"shop \"\"north\"\", level 2\",\"frame 4, \"\"left\"\"\",4,mcl,2.2500,2.0000,0.12346,1.0000,2.0000,0.10000,1.2500,0.02346,3,12.3,0.1000,0.2000,0.01000,1.5000,4.5000,true"
    );

    // Read back with the csv crate directly…
    let mut reader = csv::Reader::from_reader(results.as_bytes());
    let rows: Vec<ResultsRecord> = reader.deserialize().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0].dataset, r.dataset);
    assert_eq!(rows[1].method, "vo");
    assert_eq!(rows[1].e_trans_mean, 0.0625);
    assert_eq!(rows[0].excluded_labels, "snack|gum, mint");
    let stats = Stats::of(&[0.5, 1.25]);
    assert_eq!(rows[0].e_trans_std, (stats.std * 1e4).round() / 1e4);

    // …and through the library's reader, which names the file and line on errors.
    let rows: Vec<FrameRecord> = from_csv(&frames, "frames.csv").unwrap();
    assert_eq!(rows.len(), 4);
    assert_eq!(rows[1].frame, "frame 4, \"left\"");
    assert_eq!(rows[1].dataset, r.dataset);
    assert_eq!((rows[1].x, rows[1].theta, rows[1].ties), (2.25, 0.12346, 3));
    assert_eq!(
        (rows[1].sigma_y, rows[1].mahalanobis),
        (Some(0.2), Some(1.5))
    );
    assert_eq!(
        (rows[0].ambiguous, rows[1].ambiguous),
        (Some(false), Some(true))
    );
    let broken = frames.replacen(",3,12.3", ",three,12.3", 2);
    let e = from_csv::<FrameRecord>(&broken, "frames.csv").unwrap_err();
    assert!(e.to_string().starts_with("frames.csv:2: field 13"), "{e}");
    let lines: Vec<&str> = frames.lines().collect();
    let broken = format!(
        "{}\n\n{}\n{}\n",
        lines[0],
        lines[1],
        lines[2].replace(",mcl,", ",mcl")
    );
    let e = from_csv::<FrameRecord>(&broken, "frames.csv").unwrap_err();
    assert!(e.to_string().starts_with("frames.csv:4: "), "{e}");
}
