//! Rerun recordings (feature `rerun`): what a localization writes, decoded back from the
//! `.rrd`; concurrent recordings stay apart (library and server); the web viewer is served.
#![cfg(feature = "rerun")]

mod common;

use rerun::external::arrow::array::Array;
use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::sync::Arc;
use vlgloc::localizer::{self, LAYER_PARTICLES, PrepareOptions, PreparedMap, Query};
use vlgloc::map::MapDir;
use vlgloc::observation::{Detections, Scan};
use vlgloc::viz::{LocalizationRecord, RerunTarget, record_localization};

/// What an `.rrd` holds: recording ids, and instances per (entity, component).
#[derive(Default, Debug)]
struct Decoded {
    recording_ids: BTreeSet<String>,
    instances: BTreeMap<(String, String), usize>,
    blueprints: usize,
}

fn decode(path: &Path) -> Decoded {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut out = Decoded::default();
    for msg in DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
        let msg = msg.expect("a valid rrd message");
        if msg.store_id().is_blueprint() {
            out.blueprints += 1;
            continue;
        }
        out.recording_ids
            .insert(msg.store_id().recording_id().to_string());
        if let LogMsg::ArrowMsg(_, arrow) = &msg {
            let chunk = Chunk::from_arrow_msg(arrow).expect("a chunk");
            for (id, column) in chunk.components().0.iter() {
                *out.instances
                    .entry((chunk.entity_path().to_string(), id.as_str().to_string()))
                    .or_default() += column.list_array.values().len();
            }
        }
    }
    out
}

fn frame_inputs(map: &MapDir, frame: &str) -> (Query, Vec<Option<Vec<u8>>>, vlgloc::Pose2) {
    let dir = map.dir.join("frames").join(frame);
    let query = Query {
        detections: Some(Detections::load(&dir.join("detections.json")).unwrap()),
        scan: Some(Scan::load(&dir.join("scan.json")).unwrap()),
        hypotheses: 100_000,
        layers: true,
        ..Default::default()
    };
    let images = map
        .rig
        .cameras
        .iter()
        .map(|c| std::fs::read(dir.join(format!("{}.jpg", c.name))).ok())
        .collect();
    let pose: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("pose.json")).unwrap()).unwrap();
    let gt = vlgloc::Pose2::new(
        pose["x"].as_f64().unwrap(),
        pose["y"].as_f64().unwrap(),
        pose["theta"].as_f64().unwrap(),
    );
    (query, images, gt)
}

fn record_frame(map: &MapDir, prepared: &PreparedMap, frame: &str, path: &Path, id: &str) {
    let (query, images, gt) = frame_inputs(map, frame);
    let result = localizer::localize(&map.footprints, prepared, &query).unwrap();
    let why = localizer::explain(&map.footprints, prepared, &result, Some(gt));
    let record = LocalizationRecord {
        map,
        query: &query,
        result: &result,
        explanation: &why,
        images,
        recognizer: "detections file".into(),
    };
    record_localization(&RerunTarget::Save(path.to_path_buf()), id, &record).unwrap();
}

/// The names the recording's properties give it (what the viewer lists it as).
fn recording_names(path: &Path) -> Vec<String> {
    texts(path, "__properties", "RecordingInfo:name")
}

fn count(d: &Decoded, entity: &str, component: &str) -> usize {
    d.instances
        .get(&(format!("/{entity}"), component.to_string()))
        .copied()
        .unwrap_or(0)
}

/// The strings logged to `entity`'s `component` (e.g. a TextDocument's text).
fn texts(path: &Path, entity: &str, component: &str) -> Vec<String> {
    use rerun::external::arrow::array::{AsArray, StringArray};
    let file = std::fs::File::open(path).unwrap();
    let mut out = vec![];
    for msg in DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
        if let LogMsg::ArrowMsg(_, arrow) = &msg.unwrap() {
            let chunk = Chunk::from_arrow_msg(arrow).expect("a chunk");
            if chunk.entity_path().to_string() != format!("/{entity}") {
                continue;
            }
            for (id, column) in chunk.components().0.iter() {
                if id.as_str() == component {
                    let values: &StringArray = column.list_array.values().as_string();
                    out.extend(values.iter().flatten().map(String::from));
                }
            }
        }
    }
    out
}

/// One tracking state per frame on `tracking/state`, the step's.
fn assert_tracking_states(path: &Path, report: &vlgloc::eval::drives::TrackReport) {
    let states = texts(path, "tracking/state", "StateChange:state");
    assert_eq!(states.len(), report.frames.len(), "{states:?}");
    let expected: Vec<&str> = report
        .frames
        .iter()
        .map(|f| vlgloc::viz::tracking_record::tracking_state(&f.step))
        .collect();
    assert_eq!(states, expected);
    assert!(
        states
            .iter()
            .all(|s| ["converged", "ambiguous", "recovering", "lost"].contains(&s.as_str())),
        "{states:?}"
    );
}

#[test]
fn a_tracking_recording_holds_the_run_and_its_motion_noise() {
    use vlgloc::dataset::format::Dataset;
    use vlgloc::eval::drives::{prepare_for_tracking, track_frames};
    let ds = Dataset::load(&common::demo_store_dir().join("drives/retail-walk")).unwrap();
    let (map, prepared) = prepare_for_tracking(&ds, vlgloc::likelihood::Objective::Vision).unwrap();
    let options = report_options(&ds);
    let frames = &ds.frames[..6];
    let report = track_frames(
        "retail-walk",
        &map.footprints,
        prepared,
        options,
        frames,
        &mut |_, _| {},
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("track.rrd");
    vlgloc::viz::record_tracking(&RerunTarget::Save(path.clone()), "rec-track", &map, &report)
        .unwrap();
    let d = decode(&path);
    assert_eq!(d.recording_ids, BTreeSet::from(["rec-track".to_string()]));
    let names = recording_names(&path);
    assert!(
        names.len() == 1 && names[0].contains("track vision · retail-walk"),
        "{names:?}"
    );
    // Per frame: an estimate arrow, an ellipse (an Ellipses2D placed by its transform), the
    // tracking state for the state timeline, a particle cloud, the error.
    assert_eq!(count(&d, "tracking/estimate", "Arrows2D:vectors"), 6);
    assert_eq!(
        count(&d, "tracking/uncertainty", "Ellipses2D:half_sizes"),
        6
    );
    assert_eq!(
        count(&d, "tracking/uncertainty", "Transform3D:translation"),
        6
    );
    assert_tracking_states(&path, &report);
    assert_eq!(
        count(&d, "tracking/error/translation_m", "Scalars:scalars"),
        6
    );
    assert!(count(&d, "tracking/particles", "Points2D:positions") >= 6);
    // Per frame, how many global hypotheses a lost filter injected.
    assert_eq!(count(&d, "tracking/injected_count", "Scalars:scalars"), 6);
    // Once: the method, the drive's odometry noise the filter predicted with, the recovery,
    // the vision likelihood (vision alone's default: the camera model).
    let settings = texts(&path, "tracking/settings", "TextDocument:text");
    assert_eq!(settings.len(), 1, "{settings:?}");
    assert!(
        settings[0].contains("**vision** tracking")
            && settings[0].contains("α1–α4 = 0.0081, 0.0009, 0.0081, 0")
            && settings[0].contains("from 100000 uniform global hypotheses (sensor resetting)")
            && settings[0]
                .contains("vision likelihood: detection: the rescore estimator's camera model")
            && settings[0].contains("start: the global hypotheses"),
        "{}",
        settings[0]
    );
    assert_eq!(
        count(&d, "tracking/start/ellipse", "Ellipses2D:half_sizes"),
        0
    );

    // Started around the first ground truth: the start's arrow and 3-σ ellipse, once, and
    // the settings say where.
    let mut options = report_options(&ds);
    let truth = ds.frames[0].ground_truth.unwrap();
    options.start = Some((
        truth,
        localizer::tracker::start_covariance(localizer::tracker::START_SIGMA),
    ));
    let report = track_frames(
        "retail-walk",
        &map.footprints,
        prepare_for_tracking(&ds, vlgloc::likelihood::Objective::Vision)
            .unwrap()
            .1,
        options,
        &ds.frames[..2],
        &mut |_, _| {},
    )
    .unwrap();
    let path = dir.path().join("track-started.rrd");
    vlgloc::viz::record_tracking(&RerunTarget::Save(path.clone()), "rec-start", &map, &report)
        .unwrap();
    let d = decode(&path);
    assert_eq!(
        count(&d, "tracking/start/ellipse", "Ellipses2D:half_sizes"),
        1
    );
    assert_eq!(count(&d, "tracking/start/pose", "Arrows2D:vectors"), 1);
    let settings = texts(&path, "tracking/settings", "TextDocument:text");
    assert!(
        settings[0].contains(
            "start: around (8.825 m, 5.125 m, -0.509 rad), σ 0.500 m, 0.500 m, 0.262 rad"
        ),
        "{}",
        settings[0]
    );
}

/// Vision tracking of the demo drive with 20,000 particles and its declared odometry noise.
fn report_options(ds: &vlgloc::dataset::format::Dataset) -> localizer::TrackingOptions {
    let mut options = localizer::TrackingOptions {
        objective: vlgloc::likelihood::Objective::Vision,
        ..Default::default()
    };
    options.filter.initial_particles = 20_000;
    options.filter.max_particles = 20_000;
    options.filter.motion = vlgloc::eval::drives::motion_noise_for(None, ds).0;
    options
}

#[test]
fn a_localization_recording_holds_every_layer() {
    let map = MapDir::load(&common::demo_store_dir()).unwrap();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("frame-01.rrd");
    record_frame(&map, &prepared, "frame-01", &path, "rec-frame-01");
    let d = decode(&path);
    assert_eq!(
        d.recording_ids,
        BTreeSet::from(["rec-frame-01".to_string()])
    );
    assert!(d.blueprints > 0, "the recording carries a blueprint");
    // Named, not `<unknown>`: the map, what ran, and when.
    let names = recording_names(&path);
    assert_eq!(names.len(), 1, "{names:?}");
    assert!(names[0].starts_with("demo-store · localize"), "{names:?}");
    assert!(names[0].ends_with(" GMT"), "{names:?}");

    // One closed strip per footprint ring, each labelled.
    let rings: usize = map
        .footprints
        .footprints
        .iter()
        .flat_map(|f| &f.polygons)
        .map(|p| 1 + p.holes.len())
        .sum();
    assert_eq!(count(&d, "map/footprints", "LineStrips2D:strips"), rings);
    assert_eq!(count(&d, "map/footprints", "LineStrips2D:labels"), rings);
    assert_eq!(count(&d, "map/occupancy", "EncodedImage:blob"), 1);
    // Fused mode: all three terms, each its own entity.
    for term in ["vision", "scan", "fused"] {
        let e = format!("localization/heatmap/{term}");
        assert_eq!(count(&d, &e, "Image:buffer"), 1, "{e}");
        assert_eq!(count(&d, &e, "Transform3D:translation"), 1, "{e}");
    }
    assert_eq!(
        count(&d, "localization/particles", "Points2D:positions"),
        LAYER_PARTICLES
    );
    assert_eq!(count(&d, "localization/estimate", "Arrows2D:vectors"), 1);
    assert_eq!(
        count(&d, "localization/ground_truth", "Arrows2D:vectors"),
        1
    );
    // The answer's uncertainty: its 3-σ ellipse, the modes, and the global step's pose
    // (fused mode refines).
    assert_eq!(
        count(&d, "localization/uncertainty", "Ellipses2D:half_sizes"),
        1
    );
    assert!(count(&d, "localization/modes", "Points2D:positions") >= 1);
    assert_eq!(
        count(&d, "localization/global_estimate", "Arrows2D:vectors"),
        1
    );
    let rays = prepared.rays.total_rays();
    assert_eq!(
        count(&d, "localization/rays/estimate", "LineStrips2D:strips"),
        rays
    );
    assert_eq!(
        count(&d, "localization/rays/ground_truth", "LineStrips2D:colors"),
        rays
    );
    for cam in &map.rig.cameras {
        assert_eq!(
            count(
                &d,
                &format!("cameras/{}/image", cam.name),
                "EncodedImage:blob"
            ),
            1
        );
        assert_eq!(
            count(
                &d,
                &format!("cameras/{}/labels", cam.name),
                "TextDocument:text"
            ),
            1
        );
    }
    assert_eq!(count(&d, "settings", "TextDocument:text"), 1);
    let settings = texts(&path, "settings", "TextDocument:text");
    assert!(
        settings[0].contains("**Search** sampled"),
        "{}",
        settings[0]
    );
    rrd_verify(&path);
}

#[test]
fn extents_are_logged_on_the_camera_images_and_as_rays() {
    let map = MapDir::load(&common::demo_store_dir()).unwrap();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    let (mut query, images, gt) = frame_inputs(&map, "frame-02");
    let located = vlgloc::sim::sensors::on_map::simulate_detections_with_extents(
        prepared.exact.as_ref(),
        &prepared.rays,
        &map.footprints.label_table(),
        gt,
        30,
    )
    .unwrap();
    query.detections = Some(located);
    let result = localizer::localize(&map.footprints, &prepared, &query).unwrap();
    let why = localizer::explain(&map.footprints, &prepared, &result, Some(gt));
    let reported = result
        .extent
        .as_ref()
        .expect("extents used")
        .reported
        .clone();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("extents.rrd");
    let record = LocalizationRecord {
        map: &map,
        query: &query,
        result: &result,
        explanation: &why,
        images,
        recognizer: "detections file".into(),
    };
    record_localization(&RerunTarget::Save(path.clone()), "rec-extents", &record).unwrap();
    let d = decode(&path);
    let rays = prepared.rays.total_rays();
    for at in ["estimate", "ground_truth"] {
        let e = format!("localization/rays/extents/{at}");
        assert_eq!(count(&d, &e, "LineStrips2D:strips"), rays, "{e}");
        assert_eq!(count(&d, &e, "LineStrips2D:colors"), rays, "{e}");
    }
    let mut boxes = 0;
    for (cam, extents) in map.rig.cameras.iter().zip(&reported) {
        let e = format!("cameras/{}/image/extents", cam.name);
        assert_eq!(count(&d, &e, "Boxes2D:half_sizes"), extents.len(), "{e}");
        assert_eq!(count(&d, &e, "Boxes2D:labels"), extents.len(), "{e}");
        boxes += extents.len();
    }
    assert!(boxes > 0);
    rrd_verify(&path);
}

#[test]
fn concurrent_recordings_never_mix() {
    let map = Arc::new(MapDir::load(&common::demo_store_dir()).unwrap());
    let prepared = Arc::new(PreparedMap::new(&map, &PrepareOptions::default()).unwrap());
    let dir = tempfile::tempdir().unwrap();
    let runs: Vec<(String, std::path::PathBuf)> = ["frame-01", "frame-02", "frame-03"]
        .iter()
        .map(|f| (f.to_string(), dir.path().join(format!("{f}.rrd"))))
        .collect();
    std::thread::scope(|s| {
        for (frame, path) in &runs {
            let (map, prepared) = (map.clone(), prepared.clone());
            s.spawn(move || record_frame(&map, &prepared, frame, path, &format!("rec-{frame}")));
        }
    });
    for (frame, path) in &runs {
        let d = decode(path);
        assert_eq!(d.recording_ids, BTreeSet::from([format!("rec-{frame}")]));
        assert_eq!(count(&d, "localization/estimate", "Arrows2D:vectors"), 1);
    }
}

/// `rerun rrd verify` from the viewer's CLI (`pip install rerun-sdk==0.36.3`), when present.
fn rrd_verify(path: &Path) {
    match std::process::Command::new("rerun")
        .args(["rrd", "verify"])
        .arg(path)
        .output()
    {
        Ok(out) => assert!(
            out.status.success(),
            "rerun rrd verify {}: {}{}",
            path.display(),
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ),
        Err(_) => eprintln!("skipping `rerun rrd verify`: no `rerun` CLI on PATH"),
    }
}

mod server {
    use super::*;
    use vlgloc::server::{AppState, ServerConfig, api};

    /// Wait for a recording file to be complete (the server logs after answering).
    fn wait_decoded(path: &Path, entity: &str) -> Decoded {
        for _ in 0..200 {
            if path.exists() {
                let d = decode(path);
                if count(&d, entity, "TextDocument:text") == 1 {
                    return d;
                }
            }
            std::thread::sleep(std::time::Duration::from_millis(100));
        }
        panic!("{} never held {entity}", path.display());
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn each_request_is_its_own_recording() {
        let maps = tempfile::tempdir().unwrap();
        common::copy_dir(&common::demo_store_dir(), &maps.path().join("demo-store"));
        let out = tempfile::tempdir().unwrap();
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = listener.local_addr().unwrap();
        let mut config = ServerConfig::new(maps.path().to_path_buf(), addr);
        config.rerun = Some(RerunTarget::Save(out.path().join("run.rrd")));
        let state = AppState::new(config).with_recorder().unwrap();
        let app = api::router(Arc::new(state));
        tokio::spawn(async move { axum::serve(listener, app).await.unwrap() });

        let client = reqwest::Client::new();
        let post = |frame: &str| {
            let det: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(
                    maps.path()
                        .join("demo-store/frames")
                        .join(frame)
                        .join("detections.json"),
                )
                .unwrap(),
            )
            .unwrap();
            client
                .post(format!("http://{addr}/api/maps/demo-store/localize"))
                .json(&serde_json::json!({"detections": det, "hypotheses": 50_000, "frame": frame}))
                .send()
        };
        let (a, b) = tokio::join!(post("frame-01"), post("frame-02"));
        let mut ids = vec![];
        for r in [a.unwrap(), b.unwrap()] {
            assert_eq!(r.status(), 200);
            let v: serde_json::Value = r.json().await.unwrap();
            ids.push(v["rerun"]["recording_id"].as_str().unwrap().to_string());
        }
        assert_ne!(ids[0], ids[1]);
        for id in &ids {
            let path = out.path().join(format!("run-{id}.rrd"));
            let d = tokio::task::spawn_blocking(move || wait_decoded(&path, "settings"))
                .await
                .unwrap();
            assert_eq!(d.recording_ids, BTreeSet::from([id.clone()]));
            assert_eq!(
                count(&d, "localization/particles", "Points2D:positions"),
                LAYER_PARTICLES
            );
            // The named frame's camera images are in the recording.
            assert_eq!(count(&d, "cameras/front/image", "EncodedImage:blob"), 1);
        }
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn the_web_viewer_is_served_next_to_its_grpc_server() {
        let maps = tempfile::tempdir().unwrap();
        common::copy_dir(&common::demo_store_dir(), &maps.path().join("demo-store"));
        // Free ports from the OS, released just before the viewer binds them.
        let free_port = || {
            std::net::TcpListener::bind("127.0.0.1:0")
                .unwrap()
                .local_addr()
                .unwrap()
                .port()
        };
        let (grpc_port, web_port) = (free_port(), free_port());
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = listener.local_addr().unwrap();
        let mut config = ServerConfig::new(maps.path().to_path_buf(), addr);
        config.rerun = Some(RerunTarget::Web);
        config.rerun_web.grpc_port = grpc_port;
        config.rerun_web.web_port = web_port;
        let state = AppState::new(config).with_recorder().unwrap();
        let app = api::router(Arc::new(state));
        tokio::spawn(async move { axum::serve(listener, app).await.unwrap() });

        let client = reqwest::Client::new();
        let page = client
            .get(format!("http://127.0.0.1:{web_port}/"))
            .send()
            .await
            .unwrap();
        assert_eq!(page.status(), 200);
        assert!(page.text().await.unwrap().contains("Rerun"));
        let det = serde_json::json!({"cameras": [["snack"], [], ["drink"]]});
        let r = client
            .post(format!("http://{addr}/api/maps/demo-store/localize"))
            .json(&serde_json::json!({"detections": det, "hypotheses": 20_000}))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 200);
        let v: serde_json::Value = r.json().await.unwrap();
        assert_eq!(v["rerun"]["web_viewer"]["web_port"], web_port);
        assert_eq!(v["rerun"]["web_viewer"]["grpc_port"], grpc_port);
    }
}

#[test]
fn an_eval_recording_has_a_step_per_frame_and_an_error_series_per_method() {
    let dir = tempfile::tempdir().unwrap();
    let (ds, rrd) = (dir.path().join("ds"), dir.path().join("eval.rrd"));
    let vlgloc = common::vlgloc_ok::<&str>;
    let ds_arg = ds.to_str().unwrap();
    vlgloc(&["sim", "--env", "tiny", "--out", ds_arg, "--frames", "4"]);
    let target = format!("save:{}", rrd.display());
    vlgloc(&[
        "eval",
        "--dataset",
        ds_arg,
        "--hypotheses",
        "20000",
        "--methods",
        "vo,vs,mcl",
        "--rerun",
        &target,
    ]);
    let d = decode(&rrd);
    assert_eq!(d.recording_ids.len(), 1);
    assert_eq!(count(&d, "eval/poses/ground_truth", "Arrows2D:vectors"), 4);
    for m in ["vo", "vs", "mcl"] {
        assert_eq!(
            count(
                &d,
                &format!("eval/error/translation_m/{m}"),
                "Scalars:scalars"
            ),
            4,
            "{m}"
        );
        assert_eq!(count(&d, &format!("eval/poses/{m}"), "Arrows2D:vectors"), 4);
    }
    rrd_verify(&rrd);
}

#[test]
fn an_advice_recording_holds_the_map_the_layer_and_the_suggestions() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("advice.rrd");
    let map = common::demo_store_dir();
    let target = format!("save:{}", path.display());
    let mut args = vec!["advise", "--map", map.to_str().unwrap(), "--rerun", &target];
    args.extend_from_slice(&common::ADVISE_FAST);
    let out = common::vlgloc_ok(&args);
    assert!(String::from_utf8_lossy(&out.stderr).contains("recorded advise-"));
    let d = decode(&path);
    assert_eq!(d.recording_ids.len(), 1);
    assert_eq!(count(&d, "map/occupancy", "EncodedImage:blob"), 1);
    assert_eq!(count(&d, "map/footprints", "LineStrips2D:strips"), 13);
    assert_eq!(
        count(&d, vlgloc::viz::LOCALIZABILITY_ENTITY, "EncodedImage:blob"),
        1
    );
    assert_eq!(
        count(&d, vlgloc::viz::SUGGESTIONS_ENTITY, "TextDocument:text"),
        1
    );
    rrd_verify(&path);
}
