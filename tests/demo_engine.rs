//! The engine on the bundled demo store: fast/exact agreement and end-to-end localization.

mod common;

use vlgloc::Pose2;
use vlgloc::likelihood::Objective;
use vlgloc::localizer::{PrepareOptions, PreparedMap, Query, localize, table_agreement};
use vlgloc::map::MapDir;
use vlgloc::observation::{Detections, Scan};
use vlgloc::sim::sensors::on_map::simulate_detections;

fn frame(id: &str) -> (Pose2, Scan) {
    let dir = common::demo_store_dir().join("frames").join(id);
    let pose: Pose2 =
        serde_json::from_str(&std::fs::read_to_string(dir.join("pose.json")).unwrap()).unwrap();
    (pose, Scan::load(&dir.join("scan.json")).unwrap())
}

#[test]
fn fast_table_agrees_with_exact_casting_on_100k_poses() {
    let map = common::demo_store();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    let frames = [
        "frame-01", "frame-02", "frame-03", "frame-04", "frame-05", "frame-06",
    ];
    let observations: Vec<Detections> = frames
        .iter()
        .map(|f| {
            Detections::load(
                &common::demo_store_dir()
                    .join("frames")
                    .join(f)
                    .join("detections.json"),
            )
            .unwrap()
        })
        .collect();
    let a = table_agreement(&map.footprints, &prepared, &observations, 100_000, 1).unwrap();
    for (f, share) in frames.iter().zip(&a.identical_score) {
        assert!(
            *share >= 0.99,
            "{f}: identical S on only {:.2}% of poses",
            100.0 * share
        );
    }
    // The strictest case (every label reported by every camera) is documented, not hidden:
    // it is the fraction the table module's docs explain.
    assert!(a.identical_score_all_labels >= 0.98, "{a:?}");
    assert!(a.identical_rays >= 0.998, "{a:?}");
}

#[test]
fn batched_table_scores_equal_pose_by_pose_scores() {
    use vlgloc::likelihood::vision::{ObservationMasks, consistency_score};
    use vlgloc::mcl::scoring::consistency_scores;
    use vlgloc::observation::ResolvedDetections;
    let map = common::demo_store();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    let table = prepared.table.as_ref().unwrap();
    let labels = map.footprints.label_table();
    let hypotheses = prepared.space.sample(200_000, 3);
    let mut observations: Vec<Detections> = (1..=6)
        .map(|i| {
            let dir = common::demo_store_dir().join(format!("frames/frame-0{i}"));
            Detections::load(&dir.join("detections.json")).unwrap()
        })
        .collect();
    observations.push(Detections {
        extents: vec![],
        cameras: vec![labels.labels.clone(); 3],
    });
    for (k, d) in observations.iter().enumerate() {
        let resolved = ResolvedDetections::resolve(d, &labels, &[], 3).unwrap();
        let masks = ObservationMasks::new(&resolved, &labels).unwrap();
        let batched = consistency_scores(table, &prepared.rays, &masks, &hypotheses);
        let mut scratch = vec![];
        let mismatches = hypotheses
            .iter()
            .zip(&batched)
            .filter(|(h, s)| {
                consistency_score(table, &prepared.rays, &masks, **h, &mut scratch) != **s as u32
            })
            .count();
        assert_eq!(mismatches, 0, "observation {k}");
        assert!(
            batched.iter().any(|&s| s > 0),
            "observation {k} scores something"
        );
    }
}

#[test]
fn localizes_from_distinctive_simulated_detections() {
    let map = common::demo_store();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    let labels = map.footprints.label_table();
    for id in ["frame-02", "frame-03", "frame-04", "frame-05"] {
        let (truth, scan) = frame(id);
        let detections =
            simulate_detections(prepared.exact.as_ref(), &prepared.rays, &labels, truth);
        let vision = Query {
            detections: Some(detections.clone()),
            seed: 5,
            ..Default::default()
        };
        let r = localize(&map.footprints, &prepared, &vision).unwrap();
        assert_eq!(r.objective, Objective::Vision);
        let e = r.pose().distance_m(&truth);
        assert!(
            e < 1.0,
            "{id}: vision-only error {e:.3} m (ties {}, spread {:.2} m)",
            r.estimate.ties,
            r.estimate.tie_spread_m
        );

        let fused = Query {
            scan: Some(scan),
            ..vision
        };
        let r = localize(&map.footprints, &prepared, &fused).unwrap();
        assert_eq!(r.objective, Objective::Fused);
        let e = r.pose().distance_m(&truth);
        let e_rot = vlgloc::geometry::wrap_angle(r.pose().theta - truth.theta).abs();
        assert!(e < 0.3, "{id}: fused error {e:.3} m");
        assert!(e_rot < 0.2, "{id}: fused heading error {e_rot:.3} rad");
    }
}

#[test]
fn scan_only_needs_no_detections_and_beats_chance() {
    let map = common::demo_store();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    let (truth, scan) = frame("frame-05");
    let q = Query {
        scan: Some(scan),
        hypotheses: 300_000,
        ..Default::default()
    };
    let r = localize(&map.footprints, &prepared, &q).unwrap();
    assert_eq!(r.objective, Objective::Scan);
    assert!(r.scan_beams_used.unwrap() > 50);
    // The store is not symmetric around the drinks, so the scan alone finds this pose.
    assert!(
        r.pose().distance_m(&truth) < 0.5,
        "{:?} vs {truth:?}",
        r.pose()
    );
}

#[test]
fn relabeling_reuses_the_prepared_map() {
    let map = common::demo_store();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    let (truth, _) = frame("frame-02");
    // Rename a label frame-02 sees.
    let seen = simulate_detections(
        prepared.exact.as_ref(),
        &prepared.rays,
        &map.footprints.label_table(),
        truth,
    );
    let renamed = seen.cameras.iter().flatten().next().unwrap().clone();
    let mut relabeled = map.footprints.clone();
    for f in &mut relabeled.footprints {
        if f.label == renamed {
            f.label = "mint".into();
        }
    }
    let labels = relabeled.label_table();
    let detections = simulate_detections(prepared.exact.as_ref(), &prepared.rays, &labels, truth);
    let q = Query {
        detections: Some(detections),
        hypotheses: 200_000,
        ..Default::default()
    };
    assert!(
        q.detections
            .as_ref()
            .unwrap()
            .cameras
            .iter()
            .flatten()
            .any(|l| l == "mint"),
        "frame-02 sees the relabeled footprint"
    );
    // The same prepared geometry answers for the new labels exactly as a map prepared
    // afresh for them does...
    let reused = localize(&relabeled, &prepared, &q).unwrap();
    let fresh_map = MapDir {
        footprints: relabeled.clone(),
        ..map.clone()
    };
    let fresh = PreparedMap::new(&fresh_map, &PrepareOptions::default()).unwrap();
    let afresh = localize(&relabeled, &fresh, &q).unwrap();
    assert_eq!(fingerprint(&reused), fingerprint(&afresh));
    // ...and the new labels are read: under the old ones "mint" is no map label.
    let old = localize(&map.footprints, &prepared, &q).unwrap();
    assert!(
        reused.unmatched.iter().all(Vec::is_empty),
        "{:?}",
        reused.unmatched
    );
    assert!(
        old.unmatched.iter().flatten().any(|l| l == "mint"),
        "{:?}",
        old.unmatched
    );
    assert!(reused.pose().distance_m(&truth) < 1.5);
}

/// The localization as JSON without its timings (which vary run to run), and its heatmap
/// values bit for bit.
fn fingerprint(r: &vlgloc::localizer::Localization) -> (String, Vec<u64>) {
    let mut v = serde_json::to_value(r).unwrap();
    v.as_object_mut().unwrap().remove("timings");
    let heat = r
        .heatmap
        .as_ref()
        .map(|h| h.values.iter().map(|x| x.to_bits()).collect())
        .unwrap_or_default();
    (v.to_string(), heat)
}

#[test]
fn without_extents_the_scores_are_the_papers_bit_for_bit() {
    use vlgloc::likelihood::extent::ExtentParams;
    use vlgloc::likelihood::vision::ObservationMasks;
    use vlgloc::mcl::heatmap::Heatmap;
    use vlgloc::mcl::scoring::{HypothesisScores, consistency_scores, mean_score};
    use vlgloc::observation::ResolvedDetections;
    use vlgloc::sim::sensors::on_map::simulate_detections_with_extents;
    let map = common::demo_store();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    let labels = map.footprints.label_table();
    for id in ["frame-01", "frame-04"] {
        let dir = common::demo_store_dir().join("frames").join(id);
        let (truth, scan) = frame(id);
        let plain = Detections::load(&dir.join("detections.json")).unwrap();
        // The same names as objects without extents, and the same with extents.
        let objects: Vec<Vec<serde_json::Value>> = plain
            .cameras
            .iter()
            .map(|c| c.iter().map(|n| serde_json::json!({"label": n})).collect())
            .collect();
        let as_objects = Detections::from_json_str(
            &serde_json::json!({ "cameras": objects }).to_string(),
            "objects",
        )
        .unwrap();
        assert!(!as_objects.has_extents());
        let located = simulate_detections_with_extents(
            prepared.exact.as_ref(),
            &prepared.rays,
            &labels,
            truth,
            30,
        )
        .unwrap();
        assert!(located.has_extents(), "{id}");
        for objective in [Objective::Vision, Objective::Fused] {
            let q = |d: &Detections, extent: ExtentParams| Query {
                detections: Some(d.clone()),
                scan: Some(scan.clone()),
                objective: Some(objective),
                hypotheses: 300_000,
                seed: 11,
                extent,
                ..Default::default()
            };
            let on = ExtentParams::default();
            let off = ExtentParams {
                enabled: false,
                ..on
            };
            let paper = localize(&map.footprints, &prepared, &q(&plain, on)).unwrap();
            assert!(paper.extent.is_none());
            let want = fingerprint(&paper);
            assert_eq!(
                fingerprint(&localize(&map.footprints, &prepared, &q(&as_objects, on)).unwrap()),
                want,
                "{id} {objective}: objects without extents"
            );
            // Extents present but switched off: the names alone, as in the paper.
            let names_only = located.without_extents();
            let a = localize(&map.footprints, &prepared, &q(&names_only, on)).unwrap();
            let b = localize(&map.footprints, &prepared, &q(&located, off)).unwrap();
            assert!(b.extent.is_none());
            assert_eq!(
                fingerprint(&b),
                fingerprint(&a),
                "{id} {objective}: extents off"
            );
        }
        // And the paper's pipeline computed by hand gives the same heatmap, bit for bit.
        let resolved =
            ResolvedDetections::resolve(&plain, &labels, &[], prepared.rays.cameras.len()).unwrap();
        let masks = ObservationMasks::new(&resolved, &labels).unwrap();
        let hyps = prepared.hypotheses(300_000, 11);
        let table = prepared.table.as_ref().unwrap();
        let s = consistency_scores(table, &prepared.rays, &masks, &hyps);
        let terms = HypothesisScores {
            scores: Some(&s),
            mean_score: mean_score(&s),
            alpha: vlgloc::likelihood::vision::DEFAULT_ALPHA,
            scan: None,
            lambda: vlgloc::likelihood::fusion::DEFAULT_LAMBDA,
        };
        let ll = terms.all(Objective::Vision, hyps.len());
        let heat = Heatmap::max_over_theta(&hyps, &ll, prepared.bounds, 0.1);
        let q = Query {
            detections: Some(plain.clone()),
            objective: Some(Objective::Vision),
            hypotheses: 300_000,
            seed: 11,
            ..Default::default()
        };
        let r = localize(&map.footprints, &prepared, &q).unwrap();
        let got: Vec<u64> = r
            .heatmap
            .unwrap()
            .values
            .iter()
            .map(|x| x.to_bits())
            .collect();
        let want: Vec<u64> = heat.values.iter().map(|x| x.to_bits()).collect();
        assert_eq!(got, want, "{id}");
    }
}

#[test]
fn perfect_extents_shrink_the_vision_only_ties() {
    use vlgloc::sim::sensors::on_map::simulate_detections_with_extents;
    let map = common::demo_store();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    let labels = map.footprints.label_table();
    let (mut with, mut without) = (vec![], vec![]);
    for id in [
        "frame-01", "frame-02", "frame-03", "frame-04", "frame-05", "frame-06",
    ] {
        let (truth, _) = frame(id);
        let located = simulate_detections_with_extents(
            prepared.exact.as_ref(),
            &prepared.rays,
            &labels,
            truth,
            30,
        )
        .unwrap();
        let q = |d: Detections| Query {
            detections: Some(d),
            objective: Some(Objective::Vision),
            seed: 5,
            ..Default::default()
        };
        let a = localize(&map.footprints, &prepared, &q(located.without_extents())).unwrap();
        let b = localize(&map.footprints, &prepared, &q(located.clone())).unwrap();
        let outcome = b.extent.as_ref().expect("extents were used");
        assert!(outcome.extent_score_at_estimate > 0, "{id}: {outcome:?}");
        assert!(
            b.estimate.tie_spread_m <= a.estimate.tie_spread_m,
            "{id}: ties spread {:.3} m with extents, {:.3} m without",
            b.estimate.tie_spread_m,
            a.estimate.tie_spread_m
        );
        without.push(a.pose().distance_m(&truth));
        with.push(b.pose().distance_m(&truth));
        eprintln!(
            "{id}: error {:.3} m / {:.3} m, ties {} / {}, spread {:.3} m / {:.3} m (with / without extents)",
            with.last().unwrap(),
            without.last().unwrap(),
            b.estimate.ties,
            a.estimate.ties,
            b.estimate.tie_spread_m,
            a.estimate.tie_spread_m
        );
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (v[2] + v[3]) / 2.0
    };
    let (w, wo) = (median(&mut with), median(&mut without));
    assert!(
        w < wo,
        "median error {w:.3} m with extents, {wo:.3} m without"
    );
}
