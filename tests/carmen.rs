//! CARMEN logs: parsing, clear errors for malformed lines, import as a dataset, and the real
//! Radish logs when the shared data is present.

use std::path::PathBuf;
use vlgloc::dataset::carmen::{ImportParams, ODOMETRY_IS_REFERENCE, import, parse_log, read_log};
use vlgloc::dataset::format::Dataset;

const LOG: &str = "# CARMEN Logfile
# message_name [message contents] ipc_timestamp ipc_hostname logger_timestamp
PARAM robot_frontlaser_offset 0.0 nohost 0
ODOM 0 0 0 0 0 0 0.000246 pippo 0.000246
FLASER 4 1.0 2.0 81.91 0.5 1.5 -2.0 0.1 1.4 -2.1 0.2 10.5 pippo 10.6
NEFF 1.0
FLASER 3 3.0 3.5 4.0 1.6 -2.1 0.2 1.5 -2.0 0.21 11.0 pippo 11.1
";

#[test]
fn flaser_lines_are_parsed_and_other_messages_skipped() {
    let m = parse_log(LOG, "test.log").unwrap();
    assert_eq!(m.len(), 2);
    assert_eq!(m[0].line, 5);
    assert_eq!(m[0].ranges, vec![1.0, 2.0, 81.91, 0.5]);
    assert_eq!(
        (m[0].pose.x, m[0].pose.y, m[0].pose.theta),
        (1.5, -2.0, 0.1)
    );
    assert_eq!(
        (m[0].odometry.x, m[0].odometry.y, m[0].odometry.theta),
        (1.4, -2.1, 0.2)
    );
    assert_eq!(m[0].timestamp, 10.5);
    assert_eq!(m[1].line, 7);
    // 81.91 is beyond the range limit: no return.
    let scan = vlgloc::dataset::carmen::to_scan(&m[0], &ImportParams::default());
    assert_eq!(scan.ranges, vec![Some(1.0), Some(2.0), None, Some(0.5)]);
    assert!((scan.angle_min + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
}

#[test]
fn malformed_lines_name_the_line_and_the_field() {
    let cases = [
        ("FLASER 3 1.0 x 3.0 0 0 0 0 0 0 1 h 1", "line 1", "range 2"),
        (
            "#c\nFLASER 3 1.0 2.0 3.0 0 0 0 0 0 zz h 1",
            "line 2",
            "odom_theta",
        ),
        ("\n\nFLASER 5 1.0 2.0", "line 3", "at least 11 fields"),
        ("FLASER -2 1.0", "line 1", "beam count"),
        ("FLASER 2 1.0 -2.0 0 0 0 0 0 0", "line 1", "negative"),
        ("FLASER 1 1.0 0 inf 0 0 0 0", "line 1", "`y` must be finite"),
        ("FLASER", "line 1", "missing the beam count"),
    ];
    for (text, line, what) in cases {
        let e = parse_log(text, "bad.log").unwrap_err().to_string();
        assert!(
            e.contains("bad.log") && e.contains(line) && e.contains(what),
            "{text:?}: {e}"
        );
    }
}

#[test]
#[expect(clippy::too_many_lines, reason = "one scenario, step by step")]
fn a_synthetic_log_becomes_a_dataset_with_a_map() {
    // A robot driving along a 10 m × 4 m corridor, scans cast on a known room.
    use rand::SeedableRng;
    use vlgloc::map::OccupancyGrid;
    use vlgloc::map::occupancy::{FREE, OCCUPIED};
    let mut room = OccupancyGrid::new_filled(200, 80, 0.05, [0.0, 0.0, 0.0], FREE);
    for r in 0..80 {
        for c in 0..200 {
            let block = (91..100).contains(&c) && r < 30;
            if !(2..78).contains(&r) || !(2..198).contains(&c) || block {
                let i = room.index(c, r);
                room.cells[i] = OCCUPIED;
            }
        }
    }
    let cfg = vlgloc::sim::sensors::lidar::LidarConfig {
        beams: 180,
        fov_rad: std::f64::consts::PI,
        range_max_m: 30.0,
        noise_sigma_m: 0.0,
        dropout_prob: 0.0,
        ..Default::default()
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut log = String::from("# synthetic\n");
    for k in 0..40 {
        let pose = vlgloc::Pose2::new(
            1.0 + 0.2 * k as f64,
            2.0 + 0.3 * (k as f64 * 0.3).sin(),
            0.1 * k as f64,
        );
        let scan = vlgloc::sim::sensors::on_map::simulate_scan(&room, pose, &cfg, &mut rng);
        let ranges: Vec<String> = scan
            .ranges
            .iter()
            .map(|r| format!("{:.3}", r.unwrap_or(81.91)))
            .collect();
        log.push_str(&format!(
            "FLASER 180 {} {} {} {} {} {} {} {k}.0 host {k}.0\n",
            ranges.join(" "),
            pose.x,
            pose.y,
            pose.theta,
            pose.x,
            pose.y,
            pose.theta
        ));
    }
    let tmp = tempfile::tempdir().unwrap();
    let log_path = tmp.path().join("synthetic.log");
    std::fs::write(&log_path, log).unwrap();
    let out = tmp.path().join("ds");
    let s = import(&log_path, &out, &ImportParams::default()).unwrap();
    assert_eq!((s.messages, s.frames, s.beams), (40, 40, 180));
    let ds = Dataset::load(&out).unwrap();
    assert!(!ds.info.has_detections);
    // Its odometry fields are its poses, as in the Radish corrected logs: said, and no
    // odometry noise is declared for it (tracking then uses nav2's defaults).
    assert!(s.odometry_is_reference);
    assert!(ds.info.notes.iter().any(|n| n == ODOMETRY_IS_REFERENCE));
    assert_eq!(ds.odometry_noise(), None);
    // Odometry in its own frame (shifted by 1 m) is not the reference.
    let shifted: String = std::fs::read_to_string(&log_path)
        .unwrap()
        .lines()
        .map(|l| {
            let mut f: Vec<String> = l.split(' ').map(String::from).collect();
            if f[0] == "FLASER" {
                let odom_x = 2 + 180 + 3;
                f[odom_x] = format!("{}", f[odom_x].parse::<f64>().unwrap() + 1.0);
            }
            f.join(" ") + "\n"
        })
        .collect();
    std::fs::write(&log_path, shifted).unwrap();
    let s2 = import(&log_path, &tmp.path().join("ds2"), &ImportParams::default()).unwrap();
    assert!(!s2.odometry_is_reference);
    let map = vlgloc::map::MapDir::load(&ds.map_dir()).unwrap();
    let grid = map.occupancy.unwrap();
    // The wall the robot faces is occupied, the corridor free.
    let occ = |p: [f64; 2]| {
        let (c, r) = grid.world_to_cell(p).unwrap();
        grid.cells[grid.index(c, r)]
    };
    assert!(
        [1.4, 1.45, 1.5, 1.55]
            .iter()
            .any(|&y| occ([4.75, y]) == OCCUPIED),
        "the top face of the block is mapped"
    );
    assert_eq!(occ([3.0, 3.0]), FREE);
    // The scan methods run on it; the vision methods are skipped with the reason.
    let settings = vlgloc::eval::run::EvalSettings {
        hypotheses: 20_000,
        frames: Some(3),
        ..Default::default()
    };
    let r = vlgloc::eval::run::evaluate(
        &ds,
        &settings,
        &vlgloc::eval::run::Method::ALL,
        &[],
        &|_, _| {},
    )
    .unwrap();
    assert_eq!(r.methods.len(), 2);
    assert_eq!(r.skipped.len(), 2);
    assert!(r.skipped[0].1.contains("no camera detections"));
    assert!(
        r.summary(vlgloc::eval::run::Method::Cbgl)
            .unwrap()
            .e_trans
            .median
            < 0.5
    );
}

#[test]
fn a_log_over_the_cap_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let log = tmp.path().join("small.log");
    std::fs::write(&log, LOG).unwrap();
    assert_eq!(
        vlgloc::dataset::carmen::read_log_within(&log, 10_000)
            .unwrap()
            .len(),
        2
    );
    let e = vlgloc::dataset::carmen::read_log_within(&log, 100)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("small.log") && e.contains("more than 100 bytes"),
        "{e}"
    );
    // The command's flag.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_vlgloc"))
        .args(["import", "carmen"])
        .arg(&log)
        .arg("--out")
        .arg(tmp.path().join("ds"))
        .args(["--max-import-bytes", "100"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--max-import-bytes"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// `../shared/data/radish` next to the repository, when present.
fn radish() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/radish");
    dir.join("intel.log.gz").exists().then_some(dir)
}

#[test]
fn the_real_radish_logs_parse() {
    let Some(dir) = radish() else {
        eprintln!("skipping: ../shared/data/radish/{{intel,csail}}.log.gz not found");
        return;
    };
    let intel = read_log(&dir.join("intel.log.gz")).unwrap();
    assert_eq!(intel.len(), 910);
    assert!(intel.iter().all(|m| m.ranges.len() == 180));
    // The corrected logs' odometry fields are their corrected poses (what the import warns
    // about): tracking on them has error-free odometry.
    assert!(intel.iter().all(|m| m.odometry == m.pose));
    if dir.join("csail.log.gz").exists() {
        let csail = read_log(&dir.join("csail.log.gz")).unwrap();
        assert_eq!(csail.len(), 406);
        assert!(csail.iter().all(|m| m.ranges.len() == 361));
        assert!(csail.iter().all(|m| m.odometry == m.pose));
    }
}

/// Frames of the FHW log (≈ 1 m apart) the hold is tested on: from the truth at frame 40,
/// through the corridor where main's filter, its tracked mode out of particles, jumped
/// 36 m at frame 55 and stayed lost.
const HOLD_FRAMES: std::ops::Range<usize> = 40..70;

/// Issue 33's rule: tracking is never worse than localizing each frame alone. Wherever the
/// tracker's answer is more than 0.3 m off on a real log whose odometry is its reference
/// trajectory, the global query of that frame alone (10⁶ hypotheses, refined) must be off
/// too.
#[test]
fn tracking_a_real_log_is_never_worse_than_localizing_each_frame_alone() {
    use vlgloc::eval::drives::{motion_noise_for, prepare_for_tracking, track_frames};
    use vlgloc::likelihood::Objective;
    use vlgloc::localizer::tracker::{START_SIGMA, start_covariance};
    use vlgloc::localizer::{Query, TrackingOptions, localize};
    use vlgloc::mcl::particle_filter::FilterParams;
    let Some(log) = radish()
        .map(|d| d.join("fhw.log.gz"))
        .filter(|l| l.exists())
    else {
        eprintln!("skipping: ../shared/data/radish/fhw.log.gz not found");
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("fhw");
    import(&log, &out, &ImportParams::default()).unwrap();
    let ds = Dataset::load(&out).unwrap();
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Scan).unwrap();
    let frames = &ds.frames[HOLD_FRAMES];
    let truth = frames[0].ground_truth.unwrap();
    let options = TrackingOptions {
        objective: Objective::Scan,
        filter: FilterParams {
            initial_particles: 100_000,
            motion: motion_noise_for(None, &ds).0,
            ..Default::default()
        },
        start: Some((truth, start_covariance(START_SIGMA))),
        ..Default::default()
    };
    let report = track_frames(
        "fhw",
        &map.footprints,
        prepared.clone(),
        options,
        frames,
        &mut |_, _| {},
    )
    .unwrap();
    let errors = report.errors();
    let ms = report.elapsed_ms / frames.len() as f64;
    eprintln!("tracked errors [m] ({ms:.0} ms per frame): {errors:.2?}");
    let mut worse = vec![];
    for (k, &e) in errors.iter().enumerate().filter(|(_, e)| **e > 0.3) {
        let f = &frames[k];
        let query = Query {
            scan: f.scan.clone(),
            objective: Some(Objective::Scan),
            hypotheses: 1_000_000,
            seed: (HOLD_FRAMES.start + k) as u64,
            heatmap_cell_m: None,
            ..Default::default()
        };
        let alone = localize(&map.footprints, &prepared, &query).unwrap().pose();
        let e_alone = alone.translation_error_m(&f.ground_truth.unwrap());
        if e_alone <= 0.3 {
            worse.push((f.id.clone(), e, e_alone));
            // Enough to show the rule broken; each global query takes seconds.
            if worse.len() == 3 {
                break;
            }
        }
    }
    assert!(
        worse.is_empty(),
        "tracking worse than each frame alone at (frame, tracked error, alone) {worse:.2?}"
    );
    // Frames 55–66 are where the scan fits a place 5–45 m away better than the truth; the
    // held track keeps the answer at the robot through them (without the hold the answer
    // went there: 20.85 m off at frame 66).
    let largest = errors.iter().copied().fold(0.0, f64::max);
    assert!(largest <= 1.0, "the answer left the robot: {largest:.2} m");
}
