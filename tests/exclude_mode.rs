//! `--exclude-mode unlabel|remove`: what excluding a label does to its footprints. `unlabel`
//! (the default) is the behaviour from before there was a choice; `remove` lets rays pass.

mod common;

use vlgloc::Pose2;
use vlgloc::likelihood::Objective;
use vlgloc::localizer::{
    ExcludeMode, PrepareOptions, PreparedMap, Query, localize, removed_footprints, terms_at_poses,
};
use vlgloc::observation::Detections;

/// A camera at the origin looking along +x sees `near` at 2–3 m; `far` stands behind it.
fn row() -> vlgloc::map::MapDir {
    common::footprint_map(common::boxes(&[
        ("near", [2.0, -1.5], [3.0, 1.5]),
        ("far", [4.0, -1.5], [5.0, 1.5]),
        ("side", [-1.0, 3.0], [1.0, 4.0]),
    ]))
}

fn detections(front: &[&str]) -> Detections {
    Detections::new(vec![
        front.iter().map(|s| s.to_string()).collect(),
        vec![],
        vec![],
    ])
}

#[test]
fn remove_lets_the_rays_pass_to_what_lies_behind() {
    let map = row();
    let excluded = vec!["near".to_string()];
    let removed = removed_footprints(&map.footprints, &excluded, ExcludeMode::Remove).unwrap();
    assert_eq!(removed.len(), 1);
    assert!(
        removed_footprints(&map.footprints, &excluded, ExcludeMode::Unlabel)
            .unwrap()
            .is_empty()
    );
    let options = PrepareOptions::default();
    let full = PreparedMap::new(&map, &options).unwrap();
    let without = PreparedMap::with_removed(&map, &options, &removed).unwrap();
    let pose = [Pose2::new(0.0, 0.0, 0.0)];
    let q = Query {
        exclude_labels: excluded.clone(),
        ..Default::default()
    };
    let det = detections(&["far"]);
    let seen = |p: &PreparedMap| {
        terms_at_poses(&map.footprints, p, &det, None, &pose, &q).unwrap()[0].simulated[0].clone()
    };
    assert_eq!(
        seen(&full),
        vec!["near"],
        "unlabel: the footprint still blocks"
    );
    assert_eq!(
        seen(&without),
        vec!["far"],
        "remove: the ray reaches the one behind"
    );
    // The same hypotheses either way.
    assert_eq!(*full.hypotheses(5000, 1), *without.hypotheses(5000, 1));

    // A query must be run on a map prepared for its exclusion.
    let remove = Query {
        detections: Some(det.clone()),
        objective: Some(Objective::Vision),
        hypotheses: 20_000,
        exclude_labels: excluded.clone(),
        exclude_mode: ExcludeMode::Remove,
        heatmap_cell_m: None,
        ..Default::default()
    };
    let e = localize(&map.footprints, &full, &remove)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("exclude objective remove") && e.contains("with_removed"),
        "{e}"
    );
    let unlabel = Query {
        exclude_mode: ExcludeMode::Unlabel,
        ..remove.clone()
    };
    assert!(localize(&map.footprints, &without, &unlabel).is_err());
    // Seeing `far` is explained by facing it through where `near` was only in remove mode.
    let r = localize(&map.footprints, &without, &remove).unwrap();
    assert_eq!(r.max_score, Some(1));
    let u = localize(&map.footprints, &full, &unlabel).unwrap();
    assert_eq!(u.max_score, Some(1));
    assert_ne!(r.pose(), u.pose());
}

fn json_without_timings(out: &std::process::Output) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let o = v.as_object_mut().unwrap();
    o.remove("timings");
    o.remove("prepare_ms");
    v
}

#[test]
fn unlabel_is_the_default_and_changes_no_answer() {
    assert_eq!(Query::default().exclude_mode, ExcludeMode::Unlabel);
    let frame = common::demo_store_dir().join("frames/frame-02");
    let map = common::demo_store_dir();
    let args = |extra: &[&str]| {
        let mut a: Vec<String> = [
            "localize",
            "--map",
            map.to_str().unwrap(),
            "--frame",
            frame.to_str().unwrap(),
            "--mode",
            "vision",
            "--hypotheses",
            "50000",
            "--exclude-label",
            "snack",
            "--json",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let plain = json_without_timings(&common::vlgloc_ok(&args(&[])));
    let unlabel = json_without_timings(&common::vlgloc_ok(&args(&["--exclude-mode", "unlabel"])));
    assert_eq!(plain, unlabel);
    assert!(
        plain.get("exclude_mode").is_none(),
        "unlabel answers carry no new field"
    );
    let remove = json_without_timings(&common::vlgloc_ok(&args(&["--exclude-mode", "remove"])));
    assert_eq!(remove["exclude_mode"], "remove");
    assert_eq!(remove["exclude_labels"], serde_json::json!(["snack"]));
}
