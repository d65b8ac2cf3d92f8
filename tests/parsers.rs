//! Property tests over every parser a request or a map directory reaches: GeoJSON, map
//! YAML, PGM/PNG, detections, scans, rigs, poses CSV and the multipart upload. Each gets
//! arbitrary bytes and arbitrary-but-typed documents and must return a value or an error:
//! never panic, and within a bounded time.

mod common;

use proptest::prelude::*;
use serde_json::{Value, json};
use std::time::{Duration, Instant};
use vlgloc::limits::Limits;
use vlgloc::map::geojson::parse_footprints_with;
use vlgloc::map::ros::{RosMapYaml, grid_from_image_bytes};
use vlgloc::observation::poses_csv::parse_poses_csv;
use vlgloc::observation::{Detections, Scan};
use vlgloc::rig::Rig;

/// Each parse must finish within this (debug builds included).
const BOUND: Duration = Duration::from_secs(2);

fn bounded<T>(what: &str, f: impl FnOnce() -> T) -> T {
    let t = Instant::now();
    let out = f();
    assert!(t.elapsed() < BOUND, "{what} took {:?}", t.elapsed());
    out
}

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 128,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// Numbers a hostile or careless file might hold.
fn number() -> impl Strategy<Value = Value> {
    prop_oneof![
        (-20.0f64..20.0).prop_map(|x| json!(x)),
        (0i64..4).prop_map(|x| json!(x)),
        Just(json!(1e308)),
        Just(json!(-1e300)),
        Just(json!(5e-324)),
        Just(json!(u64::MAX)),
        Just(json!("NaN")),
        Just(Value::Null),
    ]
}

/// A JSON value of bounded depth and size.
fn any_json() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        number(),
        any::<bool>().prop_map(Value::Bool),
        "[a-z ]{0,12}".prop_map(Value::String),
    ];
    leaf.prop_recursive(4, 64, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(Value::Array),
            prop::collection::vec(("[a-z]{1,8}", inner), 0..6)
                .prop_map(|kv| Value::Object(kv.into_iter().collect())),
        ]
    })
}

fn ring() -> impl Strategy<Value = Value> {
    prop::collection::vec(prop::collection::vec(number(), 0..4), 0..12).prop_map(|r| json!(r))
}

fn feature() -> impl Strategy<Value = Value> {
    (
        "[a-z0-9]{0,6}",
        prop_oneof!["[a-z ]{0,10}".prop_map(Value::String), any_json()],
        prop::collection::vec(ring(), 0..3),
        prop_oneof![Just("Polygon"), Just("MultiPolygon"), Just("Point")],
        any::<bool>(),
    )
        .prop_map(|(id, label, rings, kind, nest)| {
            let coordinates = if nest { json!([rings]) } else { json!(rings) };
            json!({
                "type": "Feature",
                "properties": {"id": id, "label": label},
                "geometry": {"type": kind, "coordinates": coordinates},
            })
        })
}

fn small_limits() -> Limits {
    Limits {
        max_features: 8,
        max_vertices: 40,
        max_grid_cells: 10_000,
        ..Limits::default()
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn geojson_bytes(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = bounded("geojson", || parse_footprints_with(&text, "fp.geojson", &Limits::default()));
    }

    #[test]
    fn geojson_documents(features in prop::collection::vec(feature(), 0..10), extra in any_json()) {
        let doc = json!({"type": "FeatureCollection", "features": features, "x": extra});
        let text = doc.to_string();
        for limits in [Limits::default(), small_limits()] {
            let parsed = bounded("geojson", || parse_footprints_with(&text, "fp.geojson", &limits));
            if let Ok(map) = parsed {
                prop_assert!(map.footprints.len() <= limits.max_features);
                let vertices: usize = map
                    .footprints
                    .iter()
                    .flat_map(|f| f.polygons.iter().flat_map(|p| p.rings()))
                    .map(Vec::len)
                    .sum();
                prop_assert!(vertices <= limits.max_vertices);
                // What parsed is something the checks and the engine accept.
                let dir = common::footprint_map(map);
                let _ = bounded("check", || vlgloc::map::check::check_map_within(&dir, &limits));
            }
        }
    }

    #[test]
    fn map_yaml(text in "[a-z_:\\[\\], 0-9.\\n-]{0,200}") {
        let _ = bounded("yaml", || RosMapYaml::from_yaml_str(&text, "map.yaml"));
    }

    #[test]
    fn map_yaml_documents(
        resolution in number(), origin in prop::collection::vec(number(), 0..4),
        negate in any_json(), occ in number(), free in number(), mode in "[a-z]{0,8}",
    ) {
        let text = format!(
            "image: m.pgm\nresolution: {resolution}\norigin: {}\nnegate: {negate}\noccupied_thresh: {occ}\nfree_thresh: {free}\nmode: {mode}\n",
            json!(origin)
        );
        let _ = bounded("yaml", || RosMapYaml::from_yaml_str(&text, "map.yaml"));
    }

    #[test]
    fn map_images(bytes in prop::collection::vec(any::<u8>(), 0..300), w in 0u32..200_000, h in 0u32..200_000, pgm in any::<bool>()) {
        let meta = RosMapYaml::from_yaml_str(
            "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            "map.yaml",
        ).unwrap();
        let limits = small_limits();
        // Raw bytes, and a plausible header claiming any size over them.
        let _ = bounded("image", || grid_from_image_bytes(&bytes, &meta, "m.pgm", &limits));
        let mut headed = if pgm {
            format!("P5\n{w} {h}\n255\n").into_bytes()
        } else {
            let mut png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR".to_vec();
            png.extend_from_slice(&w.to_be_bytes());
            png.extend_from_slice(&h.to_be_bytes());
            png.extend_from_slice(&[8, 0, 0, 0, 0]);
            png
        };
        headed.extend_from_slice(&bytes);
        if let Ok(grid) = bounded("image", || grid_from_image_bytes(&headed, &meta, "m.pgm", &limits)) {
            prop_assert!(grid.cells.len() <= limits.max_grid_cells);
        }
    }

    #[test]
    fn detections(bytes in prop::collection::vec(any::<u8>(), 0..300), doc in any_json(),
                  lists in prop::collection::vec(prop::collection::vec("[a-z ]{0,8}", 0..5), 0..5)) {
        let _ = bounded("detections", || Detections::from_json_str(&String::from_utf8_lossy(&bytes), "d"));
        let _ = bounded("detections", || Detections::from_json_str(&doc.to_string(), "d"));
        let typed = json!({"cameras": lists}).to_string();
        prop_assert!(Detections::from_json_str(&typed, "d").is_ok() || lists.iter().flatten().any(|n| n.trim().is_empty()));
    }

    #[test]
    fn scans(bytes in prop::collection::vec(any::<u8>(), 0..300), angle_min in number(), inc in number(),
             rmin in number(), rmax in number(), ranges in prop::collection::vec(number(), 0..40)) {
        let _ = bounded("scan", || Scan::from_json_str(&String::from_utf8_lossy(&bytes), "s"));
        let doc = json!({"angle_min": angle_min, "angle_increment": inc, "range_min": rmin, "range_max": rmax, "ranges": ranges});
        let _ = bounded("scan", || Scan::from_json_str(&doc.to_string(), "s"));
    }

    #[test]
    fn rigs(doc in any_json(), yaw in number(), hfov in number(), rays in number(), range in number()) {
        let _ = bounded("rig", || Rig::from_json_str(&doc.to_string(), "rig.json"));
        let rig = json!({"cameras": [{"name": "c", "yaw_deg": yaw, "hfov_deg": hfov, "rays": rays, "max_range_m": range}]});
        let _ = bounded("rig", || Rig::from_json_str(&rig.to_string(), "rig.json"));
    }

    #[test]
    fn poses_csv(text in "[xythea0-9.,eE+\\- \\n]{0,200}", bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        let _ = bounded("poses", || parse_poses_csv(&text, "p.csv"));
        let _ = bounded("poses", || parse_poses_csv(&String::from_utf8_lossy(&bytes), "p.csv"));
        let _ = bounded("poses", || parse_poses_csv(&format!("x,y,theta\n{text}"), "p.csv"));
    }
}

// ---------------------------------------------------------------------------------------
// Multipart, through the router
// ---------------------------------------------------------------------------------------

mod multipart {
    use super::*;
    use axum::body::Body;
    use axum::http::Request;
    use std::sync::{Arc, OnceLock};
    use tower::ServiceExt;
    use vlgloc::server::{AppState, ServerConfig, api};

    fn app() -> axum::Router {
        static STATE: OnceLock<(tempfile::TempDir, Arc<AppState>)> = OnceLock::new();
        let (_, state) = STATE.get_or_init(|| {
            let maps = tempfile::tempdir().unwrap();
            common::copy_dir(&common::demo_store_dir(), &maps.path().join("demo-store"));
            let mut config =
                ServerConfig::new(maps.path().to_path_buf(), "127.0.0.1:8080".parse().unwrap());
            config.limits.max_hypotheses = 2000;
            (maps, Arc::new(AppState::new(config)))
        });
        api::router(state.clone())
    }

    fn runtime() -> &'static tokio::runtime::Runtime {
        static RT: OnceLock<tokio::runtime::Runtime> = OnceLock::new();
        RT.get_or_init(|| {
            tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .enable_all()
                .build()
                .unwrap()
        })
    }

    fn post(body: Vec<u8>) -> u16 {
        runtime().block_on(async {
            let request = Request::post("/api/maps/demo-store/localize")
                .header("host", "127.0.0.1:8080")
                .header("content-type", "multipart/form-data; boundary=XyZ")
                .body(Body::from(body))
                .unwrap();
            let t = Instant::now();
            let r = app().oneshot(request).await.unwrap();
            assert!(t.elapsed() < Duration::from_secs(10), "{:?}", t.elapsed());
            r.status().as_u16()
        })
    }

    fn part() -> impl Strategy<Value = Vec<u8>> {
        (
            prop_oneof![
                Just("options".to_string()),
                Just("detections".to_string()),
                Just("scan".to_string()),
                Just("image0".to_string()),
                "[a-z0-9]{0,8}",
            ],
            prop_oneof![
                any_json().prop_map(|v| v.to_string().into_bytes()),
                prop::collection::vec(any::<u8>(), 0..64),
                Just(
                    json!({"hypotheses": 500, "mode": "vision"})
                        .to_string()
                        .into_bytes()
                ),
                Just(
                    json!({"cameras": [["snack"], [], ["drink"]]})
                        .to_string()
                        .into_bytes()
                ),
            ],
        )
            .prop_map(|(name, content)| {
                let mut p =
                    format!("--XyZ\r\nContent-Disposition: form-data; name=\"{name}\"\r\n\r\n")
                        .into_bytes();
                p.extend_from_slice(&content);
                p.extend_from_slice(b"\r\n");
                p
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..config() })]

        #[test]
        fn arbitrary_bodies(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
            let status = post(bytes);
            prop_assert!(status != 500 && status != 0, "{status}");
        }

        #[test]
        fn arbitrary_parts(parts in prop::collection::vec(part(), 0..6), close in any::<bool>()) {
            let mut body: Vec<u8> = parts.concat();
            if close {
                body.extend_from_slice(b"--XyZ--\r\n");
            }
            let status = post(body);
            prop_assert!(status < 500 || status == 503, "{status}");
        }
    }
}
