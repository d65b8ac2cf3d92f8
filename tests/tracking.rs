//! Tracking (issue 14): the particle filter over the global step's likelihoods, on simulated
//! drives — convergence, recovery from a kidnap, bad input, determinism across thread counts.

use std::sync::Arc;
use vlgloc::dataset::format::{Dataset, FrameRecord};
use vlgloc::dataset::from_sim::{SimParams, simulate};
use vlgloc::eval::drives::{
    MotionNoiseSource, TrackReport, frames_to_converge, kidnapped, motion_noise_for,
    prepare_for_tracking, track_frame, track_frames,
};
use vlgloc::geometry::Pose2;
use vlgloc::likelihood::Objective;
use vlgloc::limits::Cancel;
use vlgloc::localizer::tracker::CHALLENGER_ESTABLISHED_FRAMES;
use vlgloc::localizer::{PreparedMap, TrackingOptions, TrackingSession, VisionLikelihood};
use vlgloc::map::MapDir;
use vlgloc::mcl::particle_filter::{FilterParams, MotionNoise, RecoveryParams};
use vlgloc::sim::world::Env;

fn drive(env: Env, seed: u64, frames: usize) -> (tempfile::TempDir, Dataset) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join(env.to_string());
    simulate(&SimParams::new(env, seed, frames), &dir, None).unwrap();
    let ds = Dataset::load(&dir).unwrap();
    (tmp, ds)
}

fn options(objective: Objective, seed: u64) -> TrackingOptions {
    TrackingOptions {
        objective,
        seed,
        filter: FilterParams {
            initial_particles: 100_000,
            max_particles: 100_000,
            ..Default::default()
        },
        ..Default::default()
    }
}

fn run(
    map: &MapDir,
    prepared: &Arc<PreparedMap>,
    o: TrackingOptions,
    frames: &[FrameRecord],
) -> TrackReport {
    track_frames(
        "test",
        &map.footprints,
        prepared.clone(),
        o,
        frames,
        &mut |_, _| {},
    )
    .unwrap()
}

fn print(what: &str, r: &TrackReport) {
    let e: Vec<String> = r.errors().iter().map(|e| format!("{e:.2}")).collect();
    eprintln!(
        "{what}: frames to converge {:?}, final {:.3} m, particles {:?}; errors {}",
        r.frames_to_converge,
        r.final_e_trans.unwrap_or(f64::NAN),
        r.frames
            .iter()
            .map(|f| f.step.particles)
            .collect::<Vec<_>>(),
        e.join(" ")
    );
}

#[test]
fn the_filter_converges_on_a_simulated_drive_with_vision_and_scan() {
    let (_tmp, ds) = drive(Env::Retail, 5, 30);
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Fused).unwrap();
    let r = run(&map, &prepared, options(Objective::Fused, 1), &ds.frames);
    print("retail fused", &r);
    // Converges within 10 frames (the goal; with the global step's λ = 1500 the scan
    // weighed nothing and this drive took longer) and stays within 0.5 m.
    let k = r.frames_to_converge.expect("converges");
    assert!(k <= 10, "converged after {k} frames");
    let after = r.after_convergence.unwrap();
    assert!(
        after.median <= 0.15,
        "median after convergence {}",
        after.median
    );
    let last = r.frames.last().unwrap();
    // The covariance is a covariance.
    let c = last.step.covariance.0;
    assert!(c[0][0] > 0.0 && c[1][1] > 0.0 && c[2][2] > 0.0);
}

#[test]
fn a_simulated_drive_declares_its_odometry_noise_and_scan_tracking_uses_it() {
    let (_tmp, ds) = drive(Env::Retail, 5, 30);
    // The simulator's odometry noise parameters (σ 3% of the translation and of the turn, 0.01 rad
    // per metre) at 3 σ, in AMCL's α's; what `track`, the eval and the editor use.
    let (noise, source) = motion_noise_for(None, &ds);
    assert_eq!(source, MotionNoiseSource::Dataset);
    let want = [0.0081, 0.0009, 0.0081, 0.0];
    for (a, w) in noise.alphas().iter().zip(want) {
        assert!((a - w).abs() < 1e-12, "{:?}", noise.alphas());
    }
    // Given noise wins; a dataset without a declaration gets nav2's defaults.
    let given = MotionNoise::from_alphas([0.1; 4]);
    assert_eq!(motion_noise_for(Some(given), &ds).0, given);
    let mut undeclared = ds.clone();
    undeclared.info.odometry_noise = None;
    undeclared.info.trajectory = None;
    assert_eq!(
        motion_noise_for(None, &undeclared),
        (MotionNoise::default(), MotionNoiseSource::Nav2Defaults)
    );
    // A declaration that is not a noise is refused naming the file and the field.
    let info = ds.dir.join("dataset.json");
    let text = std::fs::read_to_string(&info).unwrap();
    assert!(
        text.contains("\"odometry_noise\""),
        "the simulator writes it"
    );
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["odometry_noise"]["rot_from_rot"] = (-1.0).into();
    std::fs::write(&info, v.to_string()).unwrap();
    let e = Dataset::load(&ds.dir).unwrap_err().to_string();
    assert!(
        e.contains("dataset.json") && e.contains("odometry_noise") && e.contains("rot_from_rot"),
        "{e}"
    );
    std::fs::write(&info, text).unwrap();
    // The store's twin aisles look alike to the scan; a motion model as good as the
    // odometry carries the evidence of the first frames on to the next.
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Scan).unwrap();
    let mut o = options(Objective::Scan, 1);
    o.filter.motion = noise;
    let r = run(&map, &prepared, o, &ds.frames);
    print("retail scan, the drive's odometry noise", &r);
    assert_eq!(r.motion_noise, noise);
    let k = r.frames_to_converge.expect("converges");
    assert!(k <= 10, "converged after {k} frames");
}

#[test]
fn the_filter_recovers_from_a_kidnap_and_says_how_fast() {
    let (_tmp, ds) = drive(Env::Retail, 6, 60);
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Fused).unwrap();
    let at = 19;
    let frames = kidnapped(&ds.frames, at, 15).unwrap();
    let jump = frames[at]
        .ground_truth
        .unwrap()
        .distance_m(&frames[at + 1].ground_truth.unwrap());
    let r = run(&map, &prepared, options(Objective::Fused, 2), &frames);
    print("retail fused, kidnapped", &r);
    let e = r.errors();
    assert!(e[at] <= 0.5, "tracking before the kidnap: {}", e[at]);
    assert!(jump > 1.0, "the kidnap moves the robot ({jump} m)");
    assert!(
        e[at + 1] > 0.5,
        "the kidnap leaves the filter lost: {}",
        e[at + 1]
    );
    let recover = frames_to_converge(&e[at + 1..], 0.5).expect("recovers");
    // Here the lost cloud settles on a twin in the store, which explains the scan and the
    // labels almost as well, so the mean likelihood hardly falls and the recovery injects
    // little (135 global hypotheses over the 15 frames): mostly the spread of the cloud
    // finds the robot. Injection itself is tested in `mcl::particle_filter::filter` and below, and
    // counted in docs/results.md's kidnapped-robot rows.
    let injected: usize = r.frames[at + 1..].iter().map(|f| f.step.injected).sum();
    eprintln!(
        "kidnapped by {jump:.1} m after frame {at}: recovered in {recover} frames, {injected} global hypotheses injected"
    );
    assert!(recover <= 15, "recovered after {recover} frames");
}

#[test]
fn bad_frames_give_clear_errors_and_missing_odometry_a_warning() {
    let (_tmp, ds) = drive(Env::Retail, 7, 6);
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Fused).unwrap();
    let mut o = options(Objective::Fused, 3);
    o.filter.initial_particles = 20_000;
    let mut s = TrackingSession::new(
        &map.footprints,
        prepared.clone(),
        o.clone(),
        &Cancel::never(),
    )
    .unwrap();
    s.step(&track_frame(&ds.frames[0]), &Cancel::never())
        .unwrap();
    let mut no_odom = ds.frames[1].clone();
    no_odom.odometry = None;
    let step = s.step(&track_frame(&no_odom), &Cancel::never()).unwrap();
    assert!(
        step.warnings.iter().any(|w| w.contains("no odometry")),
        "{:?}",
        step.warnings
    );
    // The next frame has odometry but the previous has none: predicted the same way.
    let step = s
        .step(&track_frame(&ds.frames[2]), &Cancel::never())
        .unwrap();
    assert!(step.warnings.iter().any(|w| w.contains("no odometry")));
    let step = s
        .step(&track_frame(&ds.frames[3]), &Cancel::never())
        .unwrap();
    assert!(step.warnings.is_empty(), "{:?}", step.warnings);

    let mut nan = ds.frames[4].clone();
    nan.odometry = Some(Pose2::new(f64::NAN, 0.0, 0.0));
    let e = s
        .step(&track_frame(&nan), &Cancel::never())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&format!("frame {}", nan.id)) && e.contains("odometry"),
        "{e}"
    );

    let mut back = ds.frames[4].clone();
    back.t = ds.frames[0].t - 1.0;
    let e = s
        .step(&track_frame(&back), &Cancel::never())
        .unwrap_err()
        .to_string();
    assert!(e.contains("time goes back") && e.contains(&back.id), "{e}");

    let mut inf_t = ds.frames[4].clone();
    inf_t.t = f64::INFINITY;
    assert!(s.step(&track_frame(&inf_t), &Cancel::never()).is_err());
    // The session is still usable after the refused frames.
    s.step(&track_frame(&ds.frames[4]), &Cancel::never())
        .unwrap();

    let bad = TrackingOptions {
        lambda: 0.0,
        ..o.clone()
    };
    assert!(
        TrackingSession::new(&map.footprints, prepared.clone(), bad, &Cancel::never()).is_err()
    );
    let bad = TrackingOptions {
        exclude_labels: vec!["no such label".into()],
        ..o
    };
    assert!(TrackingSession::new(&map.footprints, prepared, bad, &Cancel::never()).is_err());
}

#[test]
fn extents_in_the_detections_weigh_the_particles_unless_turned_off() {
    // A simulated drive's detections carry extents (the simulator's realistic noise).
    let (_tmp, ds) = drive(Env::Retail, 9, 4);
    assert!(
        ds.frames
            .iter()
            .any(|f| f.detections.as_ref().is_some_and(|d| d
                .extents
                .iter()
                .flatten()
                .any(|e| e.is_some()))),
        "the drive has extents"
    );
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Vision).unwrap();
    let with = run(&map, &prepared, options(Objective::Vision, 3), &ds.frames);
    let mut o = options(Objective::Vision, 3);
    o.extent.enabled = false;
    let without = run(&map, &prepared, o, &ds.frames);
    assert!(with.frames.iter().all(|f| f.step.extents));
    assert!(without.frames.iter().all(|f| !f.step.extents));
    // Where in the image adds information: the first frame's weights differ.
    let (a, b) = (
        with.frames[0].step.effective_size,
        without.frames[0].step.effective_size,
    );
    assert!((a - b).abs() > 1.0, "effective sizes {a} and {b}");
    // Bad extent parameters are refused naming the field.
    let mut bad = options(Objective::Vision, 3);
    bad.extent.rays_per_label = 0;
    let e = TrackingSession::new(&map.footprints, prepared.clone(), bad, &Cancel::never())
        .err()
        .expect("refused")
        .to_string();
    assert!(e.contains("rays_per_label"), "{e}");
    // The eval's track-vo scores label sets, as the paper; track-vo-ext extents too.
    use vlgloc::eval::run::{EvalSettings, Evaluator, Method};
    let settings = EvalSettings {
        hypotheses: 20_000,
        ..Default::default()
    };
    let ev = Evaluator::new(&ds, settings, &[Method::TrackVo, Method::TrackVoExt]).unwrap();
    let vo = ev
        .track(Method::TrackVo, &ds.frames, &[], &|_, _| {})
        .unwrap();
    let vo_ext = ev
        .track(Method::TrackVoExt, &ds.frames, &[], &|_, _| {})
        .unwrap();
    assert!(vo.frames.iter().all(|f| !f.step.extents));
    assert!(vo_ext.frames.iter().all(|f| f.step.extents));
}

#[test]
fn tracking_is_a_function_of_the_seed_whatever_the_thread_count() {
    let (_tmp, ds) = drive(Env::Retail, 8, 5);
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Fused).unwrap();
    let go = |threads: usize, seed: u64| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let mut o = options(Objective::Fused, seed);
                o.filter.initial_particles = 30_000;
                run(&map, &prepared, o, &ds.frames)
                    .frames
                    .iter()
                    .map(|f| (f.step.pose, f.step.particles, f.step.covariance))
                    .collect::<Vec<_>>()
            })
    };
    let a = go(1, 4);
    assert_eq!(a, go(3, 4));
    assert_ne!(a, go(1, 5));
}

#[test]
fn a_recording_whose_stamps_go_back_is_replayed_with_a_warning() {
    // The session refuses time going back (above); a recorded dataset is replayed with no
    // time passing at that frame, as the CARMEN logs need (intel has such a frame).
    let (_tmp, ds) = drive(Env::Retail, 7, 5);
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Fused).unwrap();
    let mut o = options(Objective::Fused, 3);
    o.filter.initial_particles = 20_000;
    let mut frames = ds.frames.clone();
    frames[3].t = frames[2].t - 0.5;
    let r = track_frames(
        "drive",
        &map.footprints,
        prepared,
        o,
        &frames,
        &mut |_, _| {},
    )
    .unwrap();
    assert_eq!(r.frames.len(), 5);
    let w = &r.frames[3].step.warnings;
    assert!(
        w.iter().any(|w| w.contains("before the previous frame")),
        "{w:?}"
    );
    assert!(
        r.frames[4].step.warnings.is_empty(),
        "{:?}",
        r.frames[4].step.warnings
    );
}

#[test]
fn a_lost_filter_finds_the_robot_sooner_by_drawing_from_the_frames_likelihood() {
    // Scan tracking in the distinct-geometry hall, 7.6 m off right after the kidnap: AMCL's uniform draw
    // of a few hundred global hypotheses a frame needs more frames to land one near the robot
    // than drawing by the scan's likelihood from 100,000 uniform ones (the default). Found,
    // the robot takes the answer from the held track once it has followed the odometry
    // for `CHALLENGER_ESTABLISHED_FRAMES` frames: 6 frames against 8 (before the hold waited
    // for that, 2 against 5).
    let (_tmp, ds) = drive(Env::DgUa, 3, 60);
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Scan).unwrap();
    let at = 19;
    let frames = kidnapped(&ds.frames, at, 15).unwrap();
    let recover = |proposals: usize| {
        let mut o = options(Objective::Scan, 2);
        o.filter.motion = motion_noise_for(None, &ds).0;
        o.filter.recovery.proposals = proposals;
        let r = run(&map, &prepared, o, &frames);
        let e = r.errors();
        assert!(e[at] <= 0.5 && e[at + 1] > 5.0, "{e:?}");
        let scored: usize = r.frames[at + 1..].iter().map(|f| f.step.proposals).sum();
        (frames_to_converge(&e[at + 1..], 0.5), scored)
    };
    let default = RecoveryParams::default().proposals;
    let (by_likelihood, scored) = recover(default);
    let (uniform, none) = recover(0);
    eprintln!("recovered in {by_likelihood:?} frames ({scored} scored) against {uniform:?}");
    assert!(scored >= default && none == 0, "{scored} {none}");
    let established = CHALLENGER_ESTABLISHED_FRAMES - 1;
    assert!(
        by_likelihood.is_some_and(|k| k <= 2 + established),
        "{by_likelihood:?}"
    );
    assert!(
        uniform.is_none_or(|k| k > by_likelihood.unwrap()),
        "{uniform:?} {by_likelihood:?}"
    );
}

/// Vision alone over `ds` from 30,000 uniform particles (filter seed 4), weighed by `v`
/// (`None`: the default), with or without the detections' extents: the vision likelihood
/// that weighed the first frame, and the median error over frames 16–30.
fn follow_by_vision(
    ds: &Dataset,
    map: &MapDir,
    prepared: &Arc<PreparedMap>,
    v: Option<VisionLikelihood>,
    extents: bool,
) -> (Option<VisionLikelihood>, f64) {
    let mut o = options(Objective::Vision, 4);
    o.filter.initial_particles = 30_000;
    o.filter.max_particles = 30_000;
    o.filter.motion = motion_noise_for(None, ds).0;
    o.vision_likelihood = v;
    o.extent.enabled = extents;
    let r = run(map, prepared, o, &ds.frames);
    print(
        &format!("{} vision, {v:?}, extents {extents}", ds.info.name),
        &r,
    );
    assert!(r.frames.iter().all(|f| f.step.extents == extents));
    let mut late = r.errors()[15..].to_vec();
    late.sort_by(f64::total_cmp);
    (r.frames[0].step.vision_likelihood, late[late.len() / 2])
}

#[test]
fn vision_alone_is_weighed_by_the_camera_model_and_follows_the_robot_closer_than_the_score() {
    // σ(α(S − μ_S)) ties every pose that sees the reported labels and more, so a filter on
    // it spreads over the tie region; the camera model (walls occluding, a label close in
    // view that was not reported counting against) tells those poses apart.
    let (_tmp, ds) = drive(Env::DgDa, 2, 30);
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Vision).unwrap();
    // The label sets alone (the drive's detections carry extents).
    let follow = |v| follow_by_vision(&ds, &map, &prepared, v, false);
    let (default, by_model) = follow(None);
    let (score, by_score) = follow(Some(VisionLikelihood::Score));
    assert_eq!(
        default,
        Some(VisionLikelihood::Detection),
        "vision alone's default"
    );
    assert_eq!(score, Some(VisionLikelihood::Score));
    eprintln!(
        "median error over frames 16–30: {by_model:.3} m by the camera model, {by_score:.3} m by the score"
    );
    assert!(by_model <= 0.3, "{by_model}");
    assert!(by_model < by_score, "{by_model} against {by_score}");
}

#[test]
fn vision_with_extents_adds_the_extent_term_to_the_camera_model_and_follows_closer() {
    // The drive's realistic extents: the camera model plus (α/D)(E − μ_E) against the
    // score's σ((α/D)(T − μ_T)), which still ties the poses that see more than was reported.
    let (_tmp, ds) = drive(Env::DgDa, 2, 30);
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Vision).unwrap();
    let follow = |v, extents| follow_by_vision(&ds, &map, &prepared, v, extents);
    let (default, by_model) = follow(None, true);
    let (_, by_score) = follow(Some(VisionLikelihood::Score), true);
    let (_, by_labels) = follow(None, false);
    assert_eq!(default, Some(VisionLikelihood::Detection));
    eprintln!(
        "median error over frames 16–30: {by_model:.3} m by the camera model with extents, {by_score:.3} m by the score with extents, {by_labels:.3} m by the camera model on the labels"
    );
    assert!(by_model <= 0.3, "{by_model}");
    assert!(by_model < by_score, "{by_model} against {by_score}");
}

#[test]
fn the_camera_models_temperature_flattens_each_frames_weights() {
    // A label's report and its errors persist over consecutive frames, so vision alone
    // divides the camera model's log L by T: one frame keeps more of the particles, and
    // T = 0 or NaN is refused by name.
    let (_tmp, ds) = drive(Env::DgDa, 2, 3);
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Vision).unwrap();
    let first_frame_ess = |t: f64| {
        let mut o = options(Objective::Vision, 4);
        o.filter.initial_particles = 20_000;
        o.filter.max_particles = 20_000;
        o.detection_temperature = t;
        run(&map, &prepared, o, &ds.frames[..1]).frames[0]
            .step
            .effective_size
    };
    let (untempered, tempered) = (first_frame_ess(1.0), first_frame_ess(3.0));
    eprintln!(
        "first frame's effective sample size: {untempered:.0} untempered, {tempered:.0} at T = 3"
    );
    assert!(
        tempered > 1.5 * untempered,
        "{tempered} against {untempered}"
    );
    assert_eq!(
        TrackingOptions::default().detection_temperature,
        vlgloc::localizer::tracker::DETECTION_TEMPERATURE
    );
    for bad in [0.0, f64::NAN, -3.0] {
        let o = TrackingOptions {
            detection_temperature: bad,
            ..Default::default()
        };
        let e = o.validate().unwrap_err().to_string();
        assert!(e.contains("detection_temperature"), "{e}");
    }
}

#[test]
fn the_eval_tracks_from_the_truth_when_asked_and_names_a_frame_without_one() {
    use vlgloc::eval::run::{EvalSettings, Evaluator, Method};
    use vlgloc::localizer::tracker::{START_SIGMA, start_covariance};
    let (_tmp, ds) = drive(Env::Retail, 5, 8);
    let settings = EvalSettings {
        hypotheses: 5_000,
        tracking_from_truth: true,
        ..Default::default()
    };
    let ev = Evaluator::new(&ds, settings, &[Method::TrackMcl]).unwrap();
    let r = ev
        .track(Method::TrackMcl, &ds.frames, &[], &|_, _| {})
        .unwrap();
    let truth = ds.frames[0].ground_truth.unwrap();
    assert_eq!(r.start, Some((truth, start_covariance(START_SIGMA))));
    // Around the truth, the scan holds the robot from the first frame on.
    let e = r.errors();
    assert_eq!(e.len(), 8);
    assert!(e.iter().all(|&e| e < 0.5), "errors {e:?}");
    // The eval's report says so.
    let report = ev.run(&[Method::TrackMcl], &[], &|_, _| {}).unwrap();
    assert!(
        vlgloc::eval::report::report_markdown(&report)
            .contains("the tracking methods started around the first frame's ground truth"),
        "{}",
        vlgloc::eval::report::report_markdown(&report)
    );
    // A global run starts nowhere in particular.
    let global = Evaluator::new(
        &ds,
        EvalSettings {
            hypotheses: 5_000,
            ..Default::default()
        },
        &[Method::TrackMcl],
    )
    .unwrap()
    .track(Method::TrackMcl, &ds.frames, &[], &|_, _| {})
    .unwrap();
    assert_eq!(global.start, None);
    // Frames without a ground truth to start from: the error names the first.
    let mut frames = ds.frames.clone();
    frames[0].ground_truth = None;
    let e = ev
        .track(Method::TrackMcl, &frames, &[], &|_, _| {})
        .expect_err("refused")
        .to_string();
    assert!(
        e.contains(&format!("frame {} has no ground truth", frames[0].id)),
        "{e}"
    );
}

#[test]
fn the_tracking_section_tracks_from_the_truth_too_and_checks_the_goals() {
    use vlgloc::eval::results::tracking::{TrackingResultsOptions, render, track_dataset};
    use vlgloc::eval::run::Method;
    let (tmp, ds) = drive(Env::Retail, 5, 24);
    let o = TrackingResultsOptions {
        out: tmp.path().join("results.md"),
        work: tmp.path().to_path_buf(),
        sim_frames: 24,
        runs: 2,
        frames: 12,
        particles: 5_000,
        seed: 0,
        kidnap_at: 5,
        kidnap_skip: 6,
        lambda: None,
        mode_switch_ratio: None,
        odometry_noise: None,
        recovery_proposals: None,
        vision_likelihood: None,
        detection_temperature: None,
        carmen_dir: None,
        worlds: vec![Env::Retail],
        methods: vec![Method::TrackMcl],
        command: "test".into(),
    };
    let runs = track_dataset(&ds, &[Method::TrackMcl], &o, &|_| {}).unwrap();
    let m = &runs.methods[0];
    assert_eq!(m.runs.len(), 2);
    assert_eq!(m.from_truth.len(), 2);
    // The runs from the truth start there; the others globally.
    for (r, g) in m.from_truth.iter().zip(&m.runs) {
        assert_eq!(r.start.map(|s| s.0), r.frames[0].ground_truth);
        assert_eq!(g.start, None);
    }
    let fig = tmp.path().join("fig");
    std::fs::create_dir_all(&fig).unwrap();
    let md = render(&o, &[runs], &fig, 0.0).unwrap();
    eprintln!("{md}");
    assert!(md.contains("Started at the truth"), "{md}");
    assert!(md.contains("| Retail | track-mcl | 2/2 | 2/2 |"), "{md}");
    assert!(md.contains("### Goals, checked"), "{md}");
    assert!(
        md.contains("no frame says `converged` more than 0.5 m off"),
        "{md}"
    );
    assert!(
        md.contains(
            "median error after convergence ≤ 0.15 m with the scan, simulated worlds — the largest"
        ),
        "{md}"
    );
    // Neither a vision method nor a real recording ran: no line for them.
    assert!(!md.contains("with vision alone"), "{md}");
    assert!(!md.contains("real recordings"), "{md}");
}

/// Steps twin sessions (same seed, same frames) through `good`, sending `bad` to the first
/// one only after two frames; `bad` must be refused, and the twins must then answer every
/// later frame identically: a refused frame leaves the session as it was.
fn assert_refused_frame_changes_nothing(
    footprints: &vlgloc::map::FootprintMap,
    prepared: &Arc<PreparedMap>,
    o: &TrackingOptions,
    good: &[FrameRecord],
    bad: &FrameRecord,
    refusal: &str,
) {
    let mut a =
        TrackingSession::new(footprints, prepared.clone(), o.clone(), &Cancel::never()).unwrap();
    let mut b =
        TrackingSession::new(footprints, prepared.clone(), o.clone(), &Cancel::never()).unwrap();
    for (k, f) in good.iter().enumerate() {
        if k == 2 {
            let e = a
                .step(&track_frame(bad), &Cancel::never())
                .unwrap_err()
                .to_string();
            assert!(e.contains(refusal) && e.contains(&bad.id), "{e}");
        }
        let (sa, sb) = (
            a.step(&track_frame(f), &Cancel::never()).unwrap(),
            b.step(&track_frame(f), &Cancel::never()).unwrap(),
        );
        assert_eq!(
            (sa.pose, sa.filter_pose, sa.particles_next),
            (sb.pose, sb.filter_pose, sb.particles_next),
            "frame {k} after a refused frame ({refusal})"
        );
        assert_eq!(sa.effective_size, sb.effective_size, "frame {k}");
    }
}

fn without_extents(frames: &[FrameRecord]) -> Vec<FrameRecord> {
    let mut frames = frames.to_vec();
    for f in &mut frames {
        if let Some(d) = &mut f.detections {
            d.extents.clear();
        }
    }
    frames
}

#[test]
fn a_refused_frame_leaves_the_session_as_it_was() {
    let (_tmp, ds) = drive(Env::Retail, 7, 6);
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Fused).unwrap();
    let mut o = options(Objective::Fused, 3);
    o.filter.initial_particles = 20_000;
    let plain = without_extents(&ds.frames);
    // Extents that would lift T beyond 16 bits: D·S + 2·rays > 65535.
    let mut wide = o.clone();
    wide.extent.rays_per_label = 40_000;
    let with_extents = ds.frames[3].clone();
    assert!(with_extents.detections.as_ref().unwrap().has_extents());
    assert_refused_frame_changes_nothing(
        &map.footprints,
        &prepared,
        &wide,
        &plain,
        &with_extents,
        "exceeds",
    );
    // A camera reporting more map labels than the masks hold: the map with copies of a
    // footprint under 65 new labels, one camera reporting them all.
    let mut many = map.clone();
    for i in 0..65 {
        let mut f = many.footprints.footprints[0].clone();
        f.id = format!("copy {i}");
        f.label = format!("label {i}");
        many.footprints.footprints.push(f);
    }
    let many_prepared =
        Arc::new(PreparedMap::new(&many, &vlgloc::localizer::PrepareOptions::default()).unwrap());
    let mut too_many = ds.frames[3].clone();
    let d = too_many.detections.as_mut().unwrap();
    d.extents.clear();
    d.cameras[0] = (0..65).map(|i| format!("label {i}")).collect();
    assert_refused_frame_changes_nothing(
        &many.footprints,
        &many_prepared,
        &o,
        &plain,
        &too_many,
        "at most 64",
    );
    // Extents from a rig one of whose cameras casts a single ray.
    let mut one_ray = map.clone();
    one_ray.rig.cameras[0].rays = 1;
    let one_ray_prepared = Arc::new(
        PreparedMap::new(&one_ray, &vlgloc::localizer::PrepareOptions::default()).unwrap(),
    );
    assert_refused_frame_changes_nothing(
        &map.footprints,
        &one_ray_prepared,
        &o,
        &plain,
        &with_extents,
        "single ray",
    );
}

#[test]
fn a_blind_frame_moves_the_particles_but_neither_resamples_nor_injects() {
    let (_tmp, ds) = drive(Env::Retail, 6, 40);
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Fused).unwrap();
    let at = 19;
    let frames = kidnapped(&ds.frames, at, 15).unwrap();
    let mut s = TrackingSession::new(
        &map.footprints,
        prepared,
        options(Objective::Fused, 2),
        &Cancel::never(),
    )
    .unwrap();
    // Track until the lost filter injects global hypotheses, then send a frame that
    // observes nothing.
    let k = (0..frames.len() - 1)
        .find(|&k| {
            s.step(&track_frame(&frames[k]), &Cancel::never())
                .unwrap()
                .injected
                > 0
        })
        .expect("the kidnapped filter injects");
    let mut blind = frames[k + 1].clone();
    (blind.scan, blind.detections) = (None, None);
    let step = s.step(&track_frame(&blind), &Cancel::never()).unwrap();
    assert!(
        !step.resampled && step.injected == 0 && step.proposals == 0,
        "frame {k}+1, blind: resampled {}, injected {}, proposals {}",
        step.resampled,
        step.injected,
        step.proposals
    );
    assert_eq!(step.particles_next, step.particles);
}

/// Issue 33, item 2: a step stopped at any of its check points (between the stages, in the
/// recovery's scoring of proposals, just before it commits) leaves the session exactly as
/// it was: the same frame stepped again gives, bit for bit, what a twin that only ever got
/// it once gives, and so does every frame after it. A creation stopped is refused.
#[test]
fn a_cancelled_step_leaves_the_session_as_it_was() {
    let (_tmp, ds) = drive(Env::Retail, 6, 40);
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Fused).unwrap();
    // Kidnapped, so that the lost filter scores recovery proposals too.
    let frames = kidnapped(&ds.frames, 19, 15).unwrap();
    let mut o = options(Objective::Fused, 2);
    o.filter.initial_particles = 20_000;
    o.filter.max_particles = 20_000;
    let never = Cancel::never();
    let e = TrackingSession::new(
        &map.footprints,
        prepared.clone(),
        o.clone(),
        &Cancel::after_checks(0),
    )
    .err()
    .expect("stopped")
    .to_string();
    assert!(e.contains("cancelled"), "{e}");
    let mut s = TrackingSession::new(&map.footprints, prepared.clone(), o.clone(), &never).unwrap();
    let mut twin = TrackingSession::new(&map.footprints, prepared, o, &never).unwrap();
    let untimed = |mut step: vlgloc::localizer::TrackStep| {
        step.time_ms = 0.0;
        step
    };
    let mut injected_at = None;
    for (k, f) in frames.iter().enumerate() {
        // Stopped at its first check, then its second, … until it gets through.
        let mut checks = 0;
        let got = loop {
            match s.step(&track_frame(f), &Cancel::after_checks(checks)) {
                Ok(step) => break step,
                Err(e) => {
                    let e = e.to_string();
                    assert!(e.contains("cancelled") && e.contains(&f.id), "{e}");
                }
            }
            checks += 1;
        };
        let want = twin.step(&track_frame(f), &never).unwrap();
        assert!(checks >= 5, "frame {k}: {checks} check points");
        if want.proposals > 0 {
            assert!(
                checks >= 6,
                "frame {k} scored proposals: {checks} check points"
            );
        }
        let injected = want.injected;
        assert_eq!(untimed(got), untimed(want), "frame {k}");
        assert_eq!(s.frames(), twin.frames());
        if injected > 0 && injected_at.is_none() {
            injected_at = Some(k);
        } else if injected_at.is_some_and(|i| k > i + 1) {
            break;
        }
    }
    assert!(injected_at.is_some(), "the kidnapped filter injects");
}
