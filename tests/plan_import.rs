//! Issue 36, item 2: store plans from planogram and CAD tools. A CSV of one row per fixture
//! becomes labeled footprints (`map::plan`): two half-depth faces per segment for a
//! two-faced fixture on the correct sides, the full depth for one face, ids kept, extra
//! columns as properties; replace by default, `--merge` only the plan's fixtures,
//! `--dry-run` writes nothing; a bad row names its line and column and writes nothing; the
//! example `maps/demo-store/plan.csv` rebuilds the demo store; 500 gondolas import whole (their speed
//! is `cargo bench --bench plan_import`'s); and the
//! same over `POST /api/maps/{name}/plan` with the rules of every map change.

mod common;

use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use vlgloc::limits::Limits;
use vlgloc::map::footprints::{Footprint, signed_area};
use vlgloc::map::plan::{self, PlanOptions, PlanOutcome, PlanSummary};
use vlgloc::map::versions::{self, BasedOn, SavePolicy};
use vlgloc::map::{FOOTPRINTS_FILE, MapDir, geojson};

const HEADER: &str = "id,x,y,length_m,depth_m,angle_deg,front,back";

fn parse(text: &str) -> vlgloc::Result<plan::Plan> {
    plan::parse_plan(text.as_bytes(), "plan.csv", &Limits::default())
}

fn footprints_of(text: &str) -> Vec<Footprint> {
    parse(text).unwrap().footprints()
}

fn centroid(f: &Footprint) -> [f64; 2] {
    let r = &f.polygons[0].exterior;
    let n = r.len() as f64;
    [
        r.iter().map(|p| p[0]).sum::<f64>() / n,
        r.iter().map(|p| p[1]).sum::<f64>() / n,
    ]
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-5
}

/// A copy of the demo store in a scratch directory.
fn demo_copy() -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("demo-store");
    common::copy_dir(&common::demo_store_dir(), &dir);
    (tmp, dir)
}

fn import(dir: &Path, text: &str, options: PlanOptions) -> vlgloc::Result<PlanSummary> {
    let p = parse(text)?;
    match plan::import_plan(
        dir,
        &p,
        options,
        &BasedOn::Any,
        &Limits::default(),
        SavePolicy::Any,
    )? {
        PlanOutcome::Done(s) => Ok(s),
        other => panic!("{other:?}"),
    }
}

fn on_disk(dir: &Path) -> Vec<u8> {
    std::fs::read(dir.join(FOOTPRINTS_FILE)).unwrap()
}

fn ids(dir: &Path) -> Vec<String> {
    MapDir::load(dir)
        .unwrap()
        .footprints
        .footprints
        .into_iter()
        .map(|f| f.id)
        .collect()
}

#[test]
fn a_two_faced_fixture_makes_two_half_depth_footprints_per_segment_on_the_correct_sides() {
    // A 6 m × 1.2 m gondola at (10, 20) whose long side points 30° CCW from +x.
    let f = footprints_of(&format!(
        "{HEADER}\ng7,10,20,6,1.2,30,tea|coffee|cocoa,rice|pasta\n"
    ));
    let ids: Vec<&str> = f.iter().map(|f| f.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "g7-front-1",
            "g7-front-2",
            "g7-front-3",
            "g7-back-1",
            "g7-back-2"
        ]
    );
    let labels: Vec<&str> = f.iter().map(|f| f.label.as_str()).collect();
    assert_eq!(labels, ["tea", "coffee", "cocoa", "rice", "pasta"]);
    let (s, c) = 30f64.to_radians().sin_cos();
    let along = |p: [f64; 2]| (p[0] - 10.0) * c + (p[1] - 20.0) * s;
    let left = |p: [f64; 2]| -(p[0] - 10.0) * s + (p[1] - 20.0) * c;
    for fp in &f {
        let poly = &fp.polygons[0];
        assert_eq!(poly.exterior.len(), 4);
        assert!(
            signed_area(&poly.exterior) > 0.0,
            "{}: counter-clockwise",
            fp.id
        );
        let front = fp.id.contains("-front-");
        let segments = if front { 3.0 } else { 2.0 };
        // Half the depth each, the segment's share of the length.
        assert!(
            close(poly.area_m2(), 6.0 / segments * 0.6),
            "{}: {}",
            fp.id,
            poly.area_m2()
        );
        // The front on the left of the direction, the back on the right, meeting on the centre line.
        let across: Vec<f64> = poly.exterior.iter().map(|&p| left(p)).collect();
        let (lo, hi) = if front { (0.0, 0.6) } else { (-0.6, 0.0) };
        assert!(
            across.iter().all(|&t| t > lo - 1e-5 && t < hi + 1e-5),
            "{}: {across:?}",
            fp.id
        );
        let k: f64 = fp.id.rsplit('-').next().unwrap().parse().unwrap();
        let mid = along(centroid(fp));
        assert!(
            close(mid, -3.0 + (k - 0.5) * 6.0 / segments),
            "{}: segment k along the direction, {mid}",
            fp.id
        );
    }
}

#[test]
fn a_fixture_with_one_face_has_the_full_depth() {
    let f = footprints_of(&format!(
        "{HEADER}\nwall,2,3,4,0.5,90,dairy|cheese,\ncap,0,0,1,0.4,0,,promotion\n"
    ));
    let ids: Vec<&str> = f.iter().map(|f| f.id.as_str()).collect();
    assert_eq!(ids, ["wall-front-1", "wall-front-2", "cap-back-1"]);
    // Along +y, full depth across x: 1.75 … 2.25; segments 1 … 3 and 3 … 5.
    let bb = f[0].aabb();
    assert_eq!((bb.min, bb.max), ([1.75, 1.0], [2.25, 3.0]));
    let bb = f[1].aabb();
    assert_eq!((bb.min, bb.max), ([1.75, 3.0], [2.25, 5.0]));
    // A back face alone: the full depth too.
    let bb = f[2].aabb();
    assert_eq!((bb.min, bb.max), ([-0.5, -0.2], [0.5, 0.2]));
}

#[test]
fn unlabeled_segments_make_no_footprint_and_keep_the_others_in_place() {
    let f = footprints_of(&format!("{HEADER}\ng,0,0,3,1,0,a||c,\n"));
    let ids: Vec<&str> = f.iter().map(|f| f.id.as_str()).collect();
    assert_eq!(ids, ["g-front-1", "g-front-3"]);
    assert_eq!(f[1].aabb().min, [0.5, -0.5]);
    // No faces at all: a fixture without footprints.
    assert!(footprints_of(&format!("{HEADER}\npillar,0,0,1,1,0,,\n")).is_empty());
}

#[test]
fn extra_columns_become_properties_and_columns_may_come_in_any_order() {
    let text = "planogram,front,back,id,x,y,length_m,depth_m,angle_deg,category\n\
                PG-1,\"tea, green\",,g1,0,0,2,1,0,drinks\n\
                ,snack,,g2,5,0,2,1,0,\n";
    let f = footprints_of(text);
    assert_eq!(f[0].label, "tea, green");
    assert_eq!(
        Value::Object(f[0].properties.clone()),
        json!({"planogram": "PG-1", "category": "drinks"})
    );
    assert!(f[1].properties.is_empty(), "empty cells add no property");
    // Saved, the properties are the footprints' GeoJSON properties.
    let (_tmp, dir) = demo_copy();
    import(&dir, text, PlanOptions::default()).unwrap();
    let fc: Value = serde_json::from_slice(&on_disk(&dir)).unwrap();
    assert_eq!(
        fc["features"][0]["properties"],
        json!({"id": "g1-front-1", "label": "tea, green", "planogram": "PG-1", "category": "drinks"})
    );
    assert_eq!(
        fc["name"], "demo-store",
        "the collection's members are kept"
    );
}

#[test]
fn replacing_is_the_default_and_is_a_new_version() {
    let (_tmp, dir) = demo_copy();
    let (_, before) = versions::current(&dir).unwrap();
    let text = format!("{HEADER}\ng1,5,2,4,0.8,0,a|b,c\n");
    let s = import(&dir, &text, PlanOptions::default()).unwrap();
    assert_eq!(ids(&dir), ["g1-front-1", "g1-front-2", "g1-back-1"]);
    assert_eq!((s.fixtures, s.plan_footprints), (1, 3));
    assert_eq!((s.footprints_before, s.footprints_after), (13, 3));
    assert_eq!(s.changes.added.len(), 3);
    assert_eq!(s.changes.removed.len(), 13);
    assert!(s.written && !s.dry_run && !s.merge);
    assert_eq!(s.based_on, before);
    let after = s.version.clone().unwrap();
    assert_eq!(versions::current(&dir).unwrap().1, after);
    let history: Vec<String> = versions::list(&dir)
        .unwrap()
        .into_iter()
        .map(|h| h.version)
        .collect();
    assert_eq!(history, [before, after.clone()], "the old version is kept");
    // The same plan again changes nothing and writes no version.
    let again = import(&dir, &text, PlanOptions::default()).unwrap();
    assert!(!again.written);
    assert_eq!(again.version.as_deref(), Some(after.as_str()));
    assert_eq!(again.changes.unchanged.len(), 3);
    assert!(again.changes.added.is_empty() && again.changes.removed.is_empty());
}

#[test]
fn merge_replaces_only_the_plans_fixtures() {
    let (_tmp, dir) = demo_copy();
    import(
        &dir,
        &format!("{HEADER}\nA,2,2,3,1,0,a1|a2|a3,b1\nB,2,5,2,1,0,x,\n"),
        PlanOptions::default(),
    )
    .unwrap();
    // Someone draws one footprint by hand beside the plan's.
    let mut map = MapDir::load(&dir).unwrap().footprints;
    map.footprints.push(Footprint::new(
        "hand-drawn",
        "bin",
        vlgloc::map::Polygon::rectangle([8.0, 1.0], [8.5, 1.5]),
    ));
    versions::save(&dir, &map, &BasedOn::Any, &Limits::default()).unwrap();
    // The new plan: A loses a front segment and relabels one, C is new; B is not in it.
    let text = format!("{HEADER}\nA,2,2,3,1,0,a1|z,b1\nC,6,5,1,1,0,c,\n");
    let merge = PlanOptions {
        merge: true,
        dry_run: false,
    };
    let s = import(&dir, &text, merge).unwrap();
    assert_eq!(
        ids(&dir),
        [
            "A-front-1",
            "A-front-2",
            "A-back-1",
            "B-front-1",
            "hand-drawn",
            "C-front-1"
        ],
        "A's new footprints where its old ones were, C's at the end, the others kept"
    );
    assert_eq!(s.changes.added, ["C-front-1"]);
    assert_eq!(s.changes.replaced, ["A-front-1", "A-front-2"]);
    assert_eq!(s.changes.unchanged, ["A-back-1"]);
    assert_eq!(s.changes.removed, ["A-front-3"]);
    assert_eq!(s.changes.kept, 2);
    assert_eq!((s.footprints_before, s.footprints_after), (6, 6));
    let a2 = MapDir::load(&dir).unwrap().footprints.footprints[1].clone();
    assert_eq!(
        (a2.label.as_str(), a2.aabb().min, a2.aabb().max),
        ("z", [2.0, 2.0], [3.5, 2.5])
    );
}

#[test]
fn a_dry_run_lists_the_changes_and_writes_nothing() {
    let (_tmp, dir) = demo_copy();
    let bytes = on_disk(&dir);
    let text = format!("{HEADER}\ngondola-1,5.4,1.9,4.4,0.8,0,chocolate,gum\n");
    for merge in [false, true] {
        let s = import(
            &dir,
            &text,
            PlanOptions {
                merge,
                dry_run: true,
            },
        )
        .unwrap();
        assert!(s.dry_run && !s.written && s.version.is_none());
        assert_eq!(s.changes.added, ["gondola-1-front-1", "gondola-1-back-1"]);
        assert_eq!(s.changes.removed.len(), if merge { 0 } else { 13 });
        assert_eq!(s.changes.kept, if merge { 13 } else { 0 });
    }
    assert_eq!(on_disk(&dir), bytes);
    assert!(!dir.join(".history").exists(), "no version recorded");
    // The command line too.
    let plan_file = dir.join("plan.csv");
    std::fs::write(&plan_file, &text).unwrap();
    let out = common::vlgloc_ok(&[
        "import".as_ref(),
        "plan".as_ref(),
        plan_file.as_os_str(),
        "--map".as_ref(),
        dir.as_os_str(),
        "--dry-run".as_ref(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("added 2") && stdout.contains("gondola-1-front-1"),
        "{stdout}"
    );
    assert!(
        stdout.contains("removed 13") && stdout.contains("gondola-1-south"),
        "{stdout}"
    );
    assert!(stdout.contains("dry run: nothing written"), "{stdout}");
    assert_eq!(on_disk(&dir), bytes);
    assert!(!dir.join(".history").exists());
}

#[test]
fn a_bad_row_names_its_line_and_column_and_nothing_is_written() {
    let rows = [
        "g1,1,1,2,1,0,a,b",
        "g2,1,3,2,1,0,a,b",
        "g3,1,5,2,1,0,a,b",
        "g4,4,1,2,1,0,a,b",
        "g5,4,3,2,1,0,a,b",
    ];
    let with_row_7 = |row: &str| format!("{HEADER}\n{}\n{row}\n", rows.join("\n"));
    let cases = [
        (
            "g6,4,5,2,abc,0,a,b",
            "plan.csv line 7, column depth_m: \"abc\" is not a number",
        ),
        (
            "g6,4,5,,1,0,a,b",
            "plan.csv line 7, column length_m: is empty",
        ),
        (
            "g6,4,5,0,1,0,a,b",
            "plan.csv line 7, column length_m: \"0\" must be more than 0",
        ),
        (
            "g6,inf,5,2,1,0,a,b",
            "plan.csv line 7, column x: \"inf\" is not a finite number",
        ),
        (
            "g6,4,1e9,2,1,0,a,b",
            "plan.csv line 7, column y: field `y`: 1e9 is out of range",
        ),
        (
            "g2,4,5,2,1,0,a,b",
            "plan.csv line 7, column id: \"g2\" is already the id of the fixture on line 3",
        ),
        (",4,5,2,1,0,a,b", "plan.csv line 7, column id: is empty"),
        (
            "g6,4,5,2,1,0,a",
            "plan.csv line 7: 7 cells; the header has 8 columns",
        ),
        (
            "g6,4,5,2,1,zero,a,b",
            "plan.csv line 7, column angle_deg: \"zero\" is not a number",
        ),
    ];
    let (_tmp, dir) = demo_copy();
    let bytes = on_disk(&dir);
    for (row, message) in cases {
        let e = import(&dir, &with_row_7(row), PlanOptions::default()).unwrap_err();
        assert!(e.to_string().starts_with(message), "{row}: {e}");
    }
    // Invalid UTF-8 (a Latin-1 export) names the cell.
    let mut latin1 = with_row_7("g6,4,5,2,1,0,caf").into_bytes();
    latin1.insert(latin1.len() - 1, 0xE9);
    let e = plan::parse_plan(&latin1, "plan.csv", &Limits::default()).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("plan.csv line 7, column front: not UTF-8"),
        "{e}"
    );
    // The header.
    for (text, message) in [
        (
            "id,x,y,length_m,depth_m,front,back\n",
            "lacks the column angle_deg",
        ),
        (
            "id;x;y;length_m;depth_m;angle_deg;front;back\n",
            "separated by semicolons",
        ),
        (&format!("{HEADER},label\n"), "column label: is reserved"),
        (&format!("{HEADER},x\n"), "names column \"x\" twice"),
        ("\n\n", "empty file"),
    ] {
        let e = parse(text).unwrap_err();
        assert!(e.to_string().contains(message), "{text:?}: {e}");
    }
    assert_eq!(on_disk(&dir), bytes);
    assert!(!dir.join(".history").exists());
    // The command line exits non-zero with the same message, and writes nothing.
    let plan_file = dir.join("plan.csv");
    std::fs::write(&plan_file, with_row_7(cases[0].0)).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_vlgloc"))
        .args(["import", "plan"])
        .arg(&plan_file)
        .arg("--map")
        .arg(&dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("plan.csv line 7, column depth_m: \"abc\" is not a number"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(on_disk(&dir), bytes);
}

/// Polygons as sorted corner lists rounded to the micrometre, with their labels.
fn shapes(footprints: &[Footprint]) -> Vec<(String, Vec<[i64; 2]>)> {
    let mut out: Vec<(String, Vec<[i64; 2]>)> = footprints
        .iter()
        .map(|f| {
            let mut corners: Vec<[i64; 2]> = f.polygons[0]
                .exterior
                .iter()
                .map(|p| [(p[0] * 1e6).round() as i64, (p[1] * 1e6).round() as i64])
                .collect();
            corners.sort();
            (f.label.clone(), corners)
        })
        .collect();
    out.sort();
    out
}

#[test]
fn the_example_plan_imports_cleanly_and_rebuilds_the_demo_store() {
    let example = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("maps/demo-store/plan.csv");
    let (_tmp, dir) = demo_copy();
    let demo = MapDir::load(&dir).unwrap().footprints;
    let out = common::vlgloc_ok(&[
        "import".as_ref(),
        "plan".as_ref(),
        example.as_os_str(),
        "--map".as_ref(),
        dir.as_os_str(),
        "--json".as_ref(),
    ]);
    assert!(
        out.stderr.is_empty(),
        "no warnings: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s: PlanSummary = serde_json::from_slice(&out.stdout).unwrap();
    assert!(s.written && s.warnings.is_empty());
    assert_eq!((s.fixtures, s.plan_footprints), (9, 13));
    let imported = MapDir::load(&dir).unwrap();
    assert_eq!(
        shapes(&imported.footprints.footprints),
        shapes(&demo.footprints),
        "the same labeled rectangles as the hand-drawn demo store"
    );
    let report = vlgloc::map::check::check_map(&imported);
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    assert!(
        imported
            .footprints
            .footprints
            .iter()
            .all(|f| f.properties.contains_key("kind")),
        "the example's extra columns are properties"
    );
}

#[test]
fn five_hundred_gondolas_import_whole() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("supermarket");
    std::fs::create_dir(&dir).unwrap();
    let plan_file = tmp.path().join("plan.csv");
    std::fs::write(&plan_file, common::plans::gondolas(500, "")).unwrap();
    let out = common::vlgloc_ok(&[
        "import".as_ref(),
        "plan".as_ref(),
        plan_file.as_os_str(),
        "--map".as_ref(),
        dir.as_os_str(),
        "--json".as_ref(),
    ]);
    let s: PlanSummary = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!((s.fixtures, s.plan_footprints), (500, 4000));
    assert!(s.written);
    let map = MapDir::load(&dir).unwrap();
    assert_eq!(map.footprints.footprints.len(), 4000);
    assert_eq!(map.footprints.footprints[7].id, "g0-back-4");
    // Loads, and parses as a save would.
    let text = geojson::footprints_to_text(&map.footprints);
    geojson::parse_footprints_with(&text, "check", &Limits::default()).unwrap();
}

#[test]
fn plan_help_is_there() {
    let out = common::vlgloc_ok(&["import", "plan", "--help"]);
    let help = String::from_utf8_lossy(&out.stdout);
    for needle in [
        "id,x,y,length_m,depth_m,angle_deg,front,back",
        "--merge",
        "--dry-run",
        "--map",
    ] {
        assert!(help.contains(needle), "{needle}: {help}");
    }
}

mod server {
    use super::*;
    use common::server::{TestServer, start};

    const EDIT: &str = "edit-token";
    const LABEL: &str = "label-token";

    async fn post(
        s: &TestServer,
        query: &str,
        body: &str,
        if_match: Option<&str>,
        token: Option<&str>,
    ) -> reqwest::Response {
        let mut req = s
            .client
            .post(s.url(&format!("/api/maps/demo-store/plan{query}")))
            .header("content-type", "text/csv")
            .body(body.to_string());
        if let Some(v) = if_match {
            req = req.header("If-Match", format!("\"{v}\""));
        }
        if let Some(t) = token {
            req = req.header("Authorization", format!("Bearer {t}"));
        }
        req.send().await.unwrap()
    }

    async fn version(s: &TestServer) -> String {
        s.get_json("/api/maps/demo-store").await["version"]
            .as_str()
            .unwrap()
            .to_string()
    }

    fn example() -> String {
        std::fs::read_to_string(
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("maps/demo-store/plan.csv"),
        )
        .unwrap()
    }

    #[tokio::test(flavor = "multi_thread")]
    async fn a_dry_run_then_the_import_it_showed() {
        let s = start(|_| {}).await;
        let dir = s.map_dir();
        let bytes = on_disk(&dir);
        let v0 = version(&s).await;
        // The dry run: the summary, nothing written.
        let r = post(&s, "?dry_run=true", &example(), None, None).await;
        assert_eq!(r.status(), 200);
        assert!(r.headers().get("etag").is_none());
        let dry: PlanSummary = r.json().await.unwrap();
        assert!(dry.dry_run && !dry.written && dry.version.is_none());
        assert_eq!(dry.based_on, v0);
        assert_eq!(
            (dry.changes.added.len(), dry.changes.removed.len()),
            (13, 13)
        );
        assert_eq!(on_disk(&dir), bytes);
        // The import needs If-Match: 428 without, 412 when stale.
        let r = post(&s, "", &example(), None, None).await;
        assert_eq!(r.status(), 428);
        let r = post(&s, "", &example(), Some("0123456789abcdef"), None).await;
        assert_eq!(r.status(), 412);
        let body: Value = r.json().await.unwrap();
        assert_eq!(body["current_version"], v0.as_str());
        assert_eq!(on_disk(&dir), bytes);
        // Based on the dry run's version: imported, the summary and the new ETag.
        let r = post(&s, "", &example(), Some(&dry.based_on), None).await;
        assert_eq!(r.status(), 200);
        let etag = r.headers()["etag"]
            .to_str()
            .unwrap()
            .trim_matches('"')
            .to_string();
        let done: PlanSummary = r.json().await.unwrap();
        assert!(done.written);
        assert_eq!(done.version.as_deref(), Some(etag.as_str()));
        assert_eq!(done.changes, dry.changes, "what the dry run showed");
        assert_eq!(version(&s).await, etag);
        let map = s.get_json("/api/maps/demo-store").await;
        assert_eq!(
            map["footprints"]["features"][0]["properties"]["id"],
            "gondola-1-front-1"
        );
        // Merge, as a dry run: all unchanged, nothing else touched.
        let r = post(&s, "?merge&dry_run", &example(), None, None).await;
        let again: PlanSummary = r.json().await.unwrap();
        assert!(again.merge && again.changes.unchanged.len() == 13);
        assert!(again.changes.added.is_empty() && again.changes.replaced.is_empty());
    }

    #[tokio::test(flavor = "multi_thread")]
    async fn bad_plans_and_requests_are_refused_and_write_nothing() {
        let s = start(|_| {}).await;
        let dir = s.map_dir();
        let bytes = on_disk(&dir);
        let v0 = version(&s).await;
        let bad = format!("{HEADER}\ng1,1,1,2,1,0,a,b\ng2,1,3,2,abc,0,a,b\n");
        let r = post(&s, "", &bad, Some(&v0), None).await;
        assert_eq!(r.status(), 422);
        let body: Value = r.json().await.unwrap();
        assert_eq!(
            body["detail"],
            "plan.csv line 3, column depth_m: \"abc\" is not a number"
        );
        let r = s
            .client
            .post(s.url("/api/maps/demo-store/plan?dry_run=true"))
            .header("content-type", "text/plain")
            .body(example())
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 415);
        let r = post(&s, "?force=true", &example(), Some(&v0), None).await;
        assert_eq!(r.status(), 400);
        let r = s
            .client
            .post(s.url("/api/maps/no-such-map/plan?dry_run=true"))
            .header("content-type", "text/csv")
            .body(example())
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 404);
        assert_eq!(on_disk(&dir), bytes);
        assert!(!dir.join(".history").exists());
    }

    #[tokio::test(flavor = "multi_thread")]
    async fn the_tokens_rules_hold_for_plans() {
        let s = start(|c| {
            c.edit_token = Some(EDIT.into());
            c.label_token = Some(LABEL.into());
        })
        .await;
        let v0 = version(&s).await;
        let r = post(&s, "", &example(), Some(&v0), None).await;
        assert_eq!(r.status(), 401);
        // The label-only token may not move shelves (not even in a dry run)…
        for query in ["", "?dry_run=true"] {
            let r = post(&s, query, &example(), Some(&v0), Some(LABEL)).await;
            assert_eq!(r.status(), 403, "{query}");
            let body: Value = r.json().await.unwrap();
            assert_eq!(body["error"], "label_only");
        }
        let r = post(&s, "", &example(), Some(&v0), Some(EDIT)).await;
        assert_eq!(r.status(), 200);
        let v1 = version(&s).await;
        // …but may import a plan that only relabels.
        let relabelled = example().replace("chocolate,gum", "chocolate,mint");
        let r = post(&s, "", &relabelled, Some(&v1), Some(LABEL)).await;
        assert_eq!(r.status(), 200);
        let done: PlanSummary = r.json().await.unwrap();
        assert_eq!(done.changes.replaced, ["gondola-1-back-1"]);
    }
}
