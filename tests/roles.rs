//! Issue 16, roles: beside the full edit token an optional label-only token, enforced by the
//! server. A label-only save may relabel footprints; one that moves, reshapes, adds or
//! removes a footprint (or changes another property) is refused with a 403 problem+json
//! that says what it would change, and nothing is written. Restores are held to the same
//! rule. Against the router on a loopback port, plus the library's comparison itself.

mod common;

use common::server::TestServer;
use serde_json::{Value, json};
use vlgloc::map::footprints::changes_beyond_labels;
use vlgloc::map::geojson;
use vlgloc::server::ServerConfig;

const EDIT: &str = "edit-token-for-managers";
const LABEL: &str = "label-token-for-floor-staff";

/// The demo store served with the edit token and, when given, the label-only token.
async fn start(label_token: Option<&str>) -> TestServer {
    common::server::start(|config| {
        config.edit_token = Some(EDIT.into());
        config.label_token = label_token.map(String::from);
    })
    .await
}

impl TestServer {
    async fn get_map(&self) -> (Value, String) {
        let r = self
            .client
            .get(format!("{}/api/maps/demo-store", self.base))
            .send()
            .await
            .unwrap();
        let etag = r.headers()["etag"].to_str().unwrap().to_string();
        (r.json().await.unwrap(), etag)
    }

    async fn put(&self, footprints: &Value, etag: &str, token: &str) -> reqwest::Response {
        self.client
            .put(format!("{}/api/maps/demo-store/footprints", self.base))
            .header("content-type", "application/geo+json")
            .header("If-Match", etag)
            .header("Authorization", format!("Bearer {token}"))
            .body(footprints.to_string())
            .send()
            .await
            .unwrap()
    }

    fn on_disk(&self) -> String {
        std::fs::read_to_string(
            self.maps
                .path()
                .join("demo-store")
                .join("footprints.geojson"),
        )
        .unwrap()
    }
}

/// An edit of a FeatureCollection, applied to a copy of the map.
type Change = Box<dyn Fn(&mut Value)>;

fn feature<'a>(fc: &'a mut Value, id: &str) -> &'a mut Value {
    fc["features"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|f| f["properties"]["id"] == id)
        .unwrap()
}

#[tokio::test(flavor = "multi_thread")]
async fn the_label_token_relabels_but_never_moves_shelves() {
    let s = start(Some(LABEL)).await;
    let (map, etag) = s.get_map().await;

    // A relabel: accepted.
    let mut fc = map["footprints"].clone();
    feature(&mut fc, "gondola-1-south")["properties"]["label"] = json!("chewing gum");
    let r = s.put(&fc, &etag, LABEL).await;
    assert_eq!(r.status(), 200);
    let version: Value = r.json().await.unwrap();
    let etag = format!("\"{}\"", version["version"].as_str().unwrap());
    assert!(s.on_disk().contains("chewing gum"));

    // Each kind of change beyond labels: refused with a 403 naming it, nothing written.
    let before = s.on_disk();
    let cases: Vec<(&str, Change)> = vec![
        (
            "changes the shape of footprint \"gondola-2-south\"",
            Box::new(|fc| {
                feature(fc, "gondola-2-south")["geometry"]["coordinates"][0][1][0] = json!(8.1);
            }),
        ),
        (
            "adds footprint \"fp-new00000\"",
            Box::new(|fc| {
                fc["features"].as_array_mut().unwrap().push(json!({
                    "type": "Feature",
                    "properties": {"id": "fp-new00000", "label": "pasta"},
                    "geometry": {"type": "Polygon", "coordinates": [[[8.4, 4.4], [8.9, 4.4], [8.9, 4.7], [8.4, 4.7], [8.4, 4.4]]]},
                }));
            }),
        ),
        (
            "removes footprint \"register\"",
            Box::new(|fc| {
                fc["features"]
                    .as_array_mut()
                    .unwrap()
                    .retain(|f| f["properties"]["id"] != "register");
            }),
        ),
        (
            "changes properties [\"height_m\"] of footprint \"drink-fridge-1\"",
            Box::new(|fc| {
                feature(fc, "drink-fridge-1")["properties"]["height_m"] = json!(2.4);
            }),
        ),
    ];
    for (expected, change) in cases {
        let mut fc = map["footprints"].clone();
        feature(&mut fc, "gondola-1-south")["properties"]["label"] = json!("chewing gum");
        // The relabel rides along: the whole save is refused, not half of it.
        feature(&mut fc, "register")["properties"]["label"] = json!("checkout");
        change(&mut fc);
        let r = s.put(&fc, &etag, LABEL).await;
        assert_eq!(r.status(), 403, "{expected}");
        assert_eq!(
            r.headers()["content-type"].to_str().unwrap(),
            "application/problem+json"
        );
        let body: Value = r.json().await.unwrap();
        assert_eq!(body["error"], "label_only");
        let detail = body["detail"].as_str().unwrap();
        assert!(
            detail.contains("label-only token may change labels only"),
            "{detail}"
        );
        assert!(detail.contains(expected), "{detail} should name {expected}");
        assert!(
            body["changes"]
                .as_array()
                .unwrap()
                .iter()
                .any(|c| c == expected),
            "{body}"
        );
        assert_eq!(s.on_disk(), before, "nothing written for {expected}");
    }

    // The same shape change with the edit token: saved.
    let mut fc = map["footprints"].clone();
    feature(&mut fc, "gondola-2-south")["geometry"]["coordinates"][0][1][0] = json!(8.1);
    let r = s.put(&fc, &etag, EDIT).await;
    assert_eq!(r.status(), 200, "{}", r.text().await.unwrap());

    // A wrong token is 401 naming both tokens.
    let r = s.put(&fc, &etag, "guess").await;
    assert_eq!(r.status(), 401);
    let body: Value = r.json().await.unwrap();
    assert!(
        body["detail"]
            .as_str()
            .unwrap()
            .contains("label-only token")
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn a_label_token_restore_is_held_to_the_same_rule() {
    let s = start(Some(LABEL)).await;
    let (map, etag) = s.get_map().await;
    let original = map["version"].as_str().unwrap().to_string();
    // A manager moves a shelf.
    let mut fc = map["footprints"].clone();
    feature(&mut fc, "gondola-2-south")["geometry"]["coordinates"][0][1][0] = json!(8.1);
    let r = s.put(&fc, &etag, EDIT).await;
    assert_eq!(r.status(), 200);
    let moved: Value = r.json().await.unwrap();
    let moved = moved["version"].as_str().unwrap().to_string();
    // Restoring the version before the move would move it back: not with the label token.
    let restore = |token: &'static str| {
        s.client
            .post(format!(
                "{}/api/maps/demo-store/history/{original}/restore",
                s.base
            ))
            .header("If-Match", format!("\"{moved}\""))
            .header("Authorization", format!("Bearer {token}"))
            .send()
    };
    let r = restore(LABEL).await.unwrap();
    assert_eq!(r.status(), 403);
    let body: Value = r.json().await.unwrap();
    assert!(body["detail"].as_str().unwrap().contains("gondola-2-south"));
    assert_eq!(s.get_map().await.0["version"], moved.as_str());
    let r = restore(EDIT).await.unwrap();
    assert_eq!(r.status(), 200);
}

#[tokio::test(flavor = "multi_thread")]
async fn the_auth_route_tells_the_editor_its_role() {
    let s = start(Some(LABEL)).await;
    let role = |token: Option<&'static str>| {
        let mut req = s.client.get(format!("{}/api/auth", s.base));
        if let Some(t) = token {
            req = req.header("Authorization", format!("Bearer {t}"));
        }
        async move { req.send().await.unwrap().json::<Value>().await.unwrap() }
    };
    assert_eq!(
        role(None).await,
        json!({"token_required": true, "label_token": true, "role": null})
    );
    assert_eq!(role(Some(EDIT)).await["role"], "edit");
    assert_eq!(role(Some(LABEL)).await["role"], "label");
    assert_eq!(role(Some("nope")).await["role"], Value::Null);

    // Without a label token, it is simply not a token.
    let s = start(None).await;
    let (map, etag) = s.get_map().await;
    let r = s.put(&map["footprints"], &etag, LABEL).await;
    assert_eq!(r.status(), 401);
}

#[test]
fn the_config_debug_hides_the_label_token() {
    let mut c = ServerConfig::new("maps".into(), "127.0.0.1:8080".parse().unwrap());
    c.label_token = Some("floor-staff-secret".into());
    let debug = format!("{c:?}");
    assert!(!debug.contains("floor-staff-secret"), "{debug}");
}

#[tokio::test]
async fn a_label_token_needs_an_edit_token_and_must_differ_from_it() {
    let mut c = ServerConfig::new(
        tempfile::tempdir().unwrap().path().into(),
        "127.0.0.1:0".parse().unwrap(),
    );
    c.label_token = Some(LABEL.into());
    let e = vlgloc::server::serve(c.clone()).await.unwrap_err();
    assert!(
        e.to_string().contains("--label-token needs --edit-token"),
        "{e}"
    );
    c.edit_token = Some(LABEL.into());
    let e = vlgloc::server::serve(c).await.unwrap_err();
    assert!(e.to_string().contains("must differ"), "{e}");
}

#[test]
fn changes_beyond_labels_ignores_order_and_labels_only() {
    let text =
        std::fs::read_to_string(common::demo_store_dir().join("footprints.geojson")).unwrap();
    let old = geojson::parse_footprints(&text, "old").unwrap();
    let mut new = old.clone();
    new.footprints.reverse();
    for f in &mut new.footprints {
        f.label = format!("{} (new)", f.label);
    }
    assert_eq!(changes_beyond_labels(&old, &new), Vec::<String>::new());
    new.footprints[0].polygons[0].exterior[0][0] += 1e-6;
    new.extra.insert("name".into(), json!("renamed"));
    let changes = changes_beyond_labels(&old, &new);
    assert_eq!(changes.len(), 2, "{changes:?}");
    assert!(changes[0].starts_with("changes the shape of footprint"));
    assert_eq!(changes[1], "changes the collection's members");
}

#[tokio::test(flavor = "multi_thread")]
async fn the_floor_plan_needs_the_edit_token() {
    let s = start(Some(LABEL)).await;
    // Any PNG will do: encode a small one.
    let img = image::RgbImage::from_pixel(40, 30, image::Rgb([250, 250, 250]));
    let png_bytes = vlgloc::files::image::encode_png(&img).unwrap();
    let put = |token: &'static str| {
        s.client
            .put(format!("{}/api/maps/demo-store/backdrop", s.base))
            .header("content-type", "image/png")
            .header("Authorization", format!("Bearer {token}"))
            .body(png_bytes.clone())
            .send()
    };
    let r = put(LABEL).await.unwrap();
    assert_eq!(r.status(), 403);
    let body: Value = r.json().await.unwrap();
    assert_eq!(body["error"], "label_only");
    let dir = s.maps.path().join("demo-store");
    assert!(!dir.join("backdrop.json").exists());
    let r = put(EDIT).await.unwrap();
    assert_eq!(r.status(), 200);
    assert!(dir.join("backdrop.png").exists() && dir.join("backdrop.json").exists());
    // The GeoJSON is not touched, and the map JSON carries the backdrop.
    let (map, _) = s.get_map().await;
    assert_eq!(map["backdrop"]["width"], 40);
    assert!(map["footprints"].get("backdrop").is_none());
}
