//! The answer a robot acts on: the bounded fused scoring gives exactly the exhaustive answer,
//! refinement improves the sampled pose, the covariance and modes are reported, and
//! unusable inputs say so.

mod common;

use vlgloc::Pose2;
use vlgloc::dataset::format::Dataset;
use vlgloc::dataset::from_sim::{SimParams, simulate};
use vlgloc::likelihood::Objective;
use vlgloc::localizer::{
    Localization, PrepareOptions, PreparedMap, Query, localize, terms_at_poses,
};
use vlgloc::map::MapDir;
use vlgloc::mcl::estimate::Estimator;
use vlgloc::observation::SampleFrame;
use vlgloc::sim::world::Env;

fn demo_frames() -> Vec<SampleFrame> {
    let mut dirs: Vec<_> = std::fs::read_dir(common::demo_store_dir().join("frames"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    dirs.sort();
    dirs.iter().map(|d| SampleFrame::load(d).unwrap()).collect()
}

/// A fused query of a sample frame's labels and scan, without a heatmap.
fn fused_query(f: &SampleFrame, hypotheses: usize) -> Query {
    Query {
        detections: f.detections.clone(),
        scan: f.scan.clone(),
        hypotheses,
        heatmap_cell_m: None,
        ..Default::default()
    }
}

/// Everything the global step answers, for comparing two runs.
fn global_answer(r: &Localization) -> String {
    format!(
        "{:?} {:?} {:?} {:?}",
        r.estimate,
        r.estimate.covariance,
        r.refinement
            .as_ref()
            .map(|x| (x.pose, x.covariance, x.chosen)),
        r.ambiguous()
    )
}

fn assert_bounded_is_exhaustive(map: &MapDir, prepared: &PreparedMap, q: &Query, what: &str) {
    let bounded = localize(&map.footprints, prepared, q).unwrap();
    let exhaustive = localize(
        &map.footprints,
        prepared,
        &Query {
            exhaustive: true,
            ..q.clone()
        },
    )
    .unwrap();
    assert_eq!(bounded.objective, Objective::Fused);
    let stats = bounded.bounded.as_ref().expect("bounded stats");
    assert!(exhaustive.bounded.is_none());
    assert_eq!(
        global_answer(&bounded),
        global_answer(&exhaustive),
        "{what}: bounded and exhaustive differ"
    );
    assert_eq!(bounded.pose(), exhaustive.pose(), "{what}");
    assert!(
        stats.computed < q.hypotheses,
        "{what}: nothing was left out ({stats:?})"
    );
}

#[test]
fn bounded_fusion_equals_exhaustive_on_every_demo_frame() {
    let map = common::demo_store();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    for f in demo_frames() {
        for seed in [0, 7] {
            let q = Query {
                seed,
                ..fused_query(&f, 300_000)
            };
            assert_bounded_is_exhaustive(&map, &prepared, &q, &format!("{} seed {seed}", f.id));
        }
        // Without refinement too (the paper's answer), and with a heatmap (computed for
        // display on a strided subset, which must not change the estimate).
        let q = Query {
            refine: false,
            heatmap_cell_m: Some(0.1),
            ..fused_query(&f, 300_000)
        };
        assert_bounded_is_exhaustive(&map, &prepared, &q, &format!("{} unrefined", f.id));
    }
}

#[test]
fn bounded_fusion_equals_exhaustive_on_simulated_worlds() {
    let tmp = tempfile::tempdir().unwrap();
    for env in [Env::Retail, Env::DgUa, Env::UgDa, Env::UgUa] {
        let dir = tmp.path().join(env.to_string());
        simulate(&SimParams::new(env, 3, 8), &dir, None).unwrap();
        let ds = Dataset::load(&dir).unwrap();
        let map = MapDir::load(&ds.map_dir()).unwrap();
        let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
        for (i, f) in ds.frames.iter().enumerate().step_by(2) {
            let q = Query {
                detections: f.detections.clone(),
                scan: f.scan.clone(),
                hypotheses: 200_000,
                seed: i as u64,
                heatmap_cell_m: None,
                ..Default::default()
            };
            assert_bounded_is_exhaustive(&map, &prepared, &q, &format!("{env} frame {i}"));
        }
    }
}

#[test]
fn refinement_moves_the_sampled_answer_towards_the_truth() {
    let map = common::demo_store();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    let (mut before, mut after) = (vec![], vec![]);
    for f in demo_frames() {
        let truth = f.ground_truth.unwrap();
        let q = Query {
            scan: f.scan.clone(),
            hypotheses: 300_000,
            heatmap_cell_m: None,
            ..Default::default()
        };
        let r = localize(&map.footprints, &prepared, &q).unwrap();
        let refinement = r.refinement.as_ref().expect("scan objective refines");
        assert!(
            refinement.starts[refinement.chosen].log_likelihood
                >= refinement.starts[0].start_log_likelihood
        );
        assert_ne!(r.pose(), r.global_pose());
        before.push(r.global_pose().distance_m(&truth));
        after.push(r.pose().distance_m(&truth));
        let unrefined = localize(
            &map.footprints,
            &prepared,
            &Query {
                refine: false,
                ..q.clone()
            },
        )
        .unwrap();
        assert!(unrefined.refinement.is_none());
        assert_eq!(unrefined.pose(), r.global_pose());
        // The refined mode's covariance is finite, positive and tighter than the sampled
        // mode's (an ambiguous answer's covariance spans its other modes as well).
        let c = r.mode_covariance();
        assert!(c.is_finite() && c.std_devs().iter().all(|s| *s > 0.0));
        assert!(c.0[0][0] < unrefined.mode_covariance().0[0][0] + 1e-12);
        assert!(r.covariance().is_finite());
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (b, a) = (median(&mut before), median(&mut after));
    assert!(
        a < b,
        "median error {b:.3} m before refinement, {a:.3} m after"
    );
    assert!(a < 0.05, "refined median error {a:.3} m");
}

#[test]
fn vision_refinement_is_off_and_fused_refinement_keeps_the_vision_term() {
    let map = common::demo_store();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    let f = &demo_frames()[1];
    let q = Query {
        detections: f.detections.clone(),
        hypotheses: 200_000,
        heatmap_cell_m: None,
        ..Default::default()
    };
    let v = localize(&map.footprints, &prepared, &q).unwrap();
    assert!(v.refinement.is_none());
    let fused_query = Query {
        scan: f.scan.clone(),
        ..q
    };
    let fused = localize(&map.footprints, &prepared, &fused_query).unwrap();
    let r = fused.refinement.as_ref().unwrap();
    // S at the refined pose is at least its start's (the tie region is never left), with
    // the visibility the refinement held the vision term with.
    let start = r.starts[r.chosen].start;
    let at = terms_at_poses(
        &map.footprints,
        &prepared,
        f.detections.as_ref().unwrap(),
        None,
        &[start, r.pose],
        &fused_query,
    )
    .unwrap();
    assert!(start.distance_m(&r.pose) > 1e-4, "the refinement moved");
    assert!(
        at[1].score >= at[0].score,
        "S {} at the refined pose, {} at its start",
        at[1].score,
        at[0].score
    );
}

#[test]
fn no_usable_label_is_a_warning_and_ambiguous() {
    let map = common::demo_store();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    for cameras in [
        vec![vec![], vec![], vec![]],
        vec![vec!["spaceship".to_string()], vec![], vec![]],
    ] {
        let q = Query {
            detections: Some(vlgloc::observation::Detections::new(cameras)),
            hypotheses: 50_000,
            heatmap_cell_m: None,
            ..Default::default()
        };
        let r = localize(&map.footprints, &prepared, &q).unwrap();
        assert_eq!(r.estimate.ties, 50_000);
        assert!(r.ambiguous());
        assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
        assert!(
            r.warnings[0].contains("no usable label"),
            "{}",
            r.warnings[0]
        );
    }
}

#[test]
fn alpha_and_lambda_must_be_finite_and_positive() {
    let map = common::demo_store();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    let f = &demo_frames()[0];
    for (alpha, lambda) in [
        (f64::NAN, 1500.0),
        (0.0, 1500.0),
        (-1.0, 1500.0),
        (0.5, 0.0),
        (0.5, f64::INFINITY),
        (0.5, f64::NAN),
    ] {
        let q = Query {
            detections: f.detections.clone(),
            scan: f.scan.clone(),
            hypotheses: 1000,
            alpha,
            lambda,
            ..Default::default()
        };
        let e = localize(&map.footprints, &prepared, &q)
            .unwrap_err()
            .to_string();
        let name = if alpha.is_finite() && alpha > 0.0 {
            "lambda"
        } else {
            "alpha"
        };
        assert!(e.contains(name) && e.contains("greater than 0"), "{e}");
    }
}

#[test]
fn the_answer_reports_covariance_modes_and_the_global_pose() {
    let map = common::demo_store();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    let f = &demo_frames()[2];
    let q = fused_query(f, 200_000);
    let answered =
        vlgloc::answer::localize_and_explain(&map, &prepared, &q, f.ground_truth, None).unwrap();
    let json = serde_json::to_value(&answered.answer).unwrap();
    for key in [
        "x",
        "global",
        "refined",
        "covariance",
        "mode_covariance",
        "ellipse",
        "modes",
        "mode_count",
        "ambiguous",
        "warnings",
    ] {
        assert!(json.get(key).is_some(), "answer lacks {key}: {json}");
    }
    assert_eq!(json["refined"], true);
    let cov = json["covariance"].as_array().unwrap();
    assert_eq!(cov.len(), 3);
    assert!(cov.iter().all(|row| row.as_array().unwrap().len() == 3));
    assert_eq!(cov[0][1], cov[1][0]);
    let modes = json["modes"].as_array().unwrap();
    assert!(!modes.is_empty());
    let shares: f64 = modes.iter().map(|m| m["share"].as_f64().unwrap()).sum();
    assert!(shares <= 1.0 + 1e-9);
    assert_eq!(modes.iter().filter(|m| m["chosen"] == true).count(), 1);
    let gt: Pose2 = f.ground_truth.unwrap();
    let global: Pose2 = serde_json::from_value(json["global"].clone()).unwrap();
    assert!(global.distance_m(&gt) < 0.5);
}

/// An ambiguous answer's covariance spans its modes: every mode carrying at least 1/9 of the
/// weight lies inside the answer's 3-σ ellipsoid (Σ ⪰ w·d·dᵀ gives a squared Mahalanobis
/// distance ≤ 1/w); an unambiguous answer's is its mode's.
fn assert_covariance_spans_the_modes(r: &Localization, what: &str) -> bool {
    let (cov, own) = (r.covariance(), r.mode_covariance());
    let one_mode = r.refinement.is_some() || r.estimate.estimator != Estimator::Rescore;
    if !r.ambiguous() || r.chosen_mode().is_none() || !one_mode {
        assert_eq!(cov, own, "{what}");
        return false;
    }
    for (k, m) in r.estimate.modes.iter().enumerate() {
        if m.weight >= 1.0 / 9.0 {
            assert!(
                cov.contains(&r.pose(), &m.pose, 3.0),
                "{what}: objective {k} (share {:.2}) at {:?} outside the 3-σ ellipsoid of {:?} ({cov:?})",
                m.weight,
                m.pose,
                r.pose()
            );
        }
    }
    for i in 0..3 {
        assert!(
            cov.0[i][i] >= own.0[i][i] * (1.0 - 1e-9),
            "{what}: {cov:?} vs {own:?}"
        );
    }
    true
}

/// A simulated hall of identical columns (UG/UA, six frames): twins everywhere.
fn ug_ua_hall() -> (tempfile::TempDir, Dataset, MapDir, PreparedMap) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("ug-ua");
    simulate(&SimParams::new(Env::UgUa, 6, 3), &dir, None).unwrap();
    let ds = Dataset::load(&dir).unwrap();
    let map = MapDir::load(&ds.map_dir()).unwrap();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    (tmp, ds, map, prepared)
}

#[test]
fn an_ambiguous_answer_has_a_covariance_over_its_modes() {
    // A hall of identical columns, scan only: twins everywhere.
    let (_tmp, ds, map, prepared) = ug_ua_hall();
    let mut ambiguous = 0;
    for (i, f) in ds.frames.iter().enumerate() {
        // Scan alone, fused, and vision alone (`rescore`, whose covariance spans its
        // candidates by construction).
        for (detections, scan) in [
            (None, f.scan.clone()),
            (f.detections.clone(), f.scan.clone()),
            (f.detections.clone(), None),
        ] {
            let q = Query {
                detections,
                scan,
                hypotheses: 200_000,
                seed: i as u64,
                heatmap_cell_m: None,
                ..Default::default()
            };
            let r = localize(&map.footprints, &prepared, &q).unwrap();
            ambiguous +=
                assert_covariance_spans_the_modes(&r, &format!("UG/UA frame {i}")) as usize;
        }
    }
    assert!(ambiguous > 0, "no ambiguous answer in the symmetric hall");
    let map = common::demo_store();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    for (i, f) in demo_frames().iter().enumerate() {
        let r = localize(&map.footprints, &prepared, &fused_query(f, 200_000)).unwrap();
        assert_covariance_spans_the_modes(&r, &format!("demo frame {i}"));
    }
}

#[test]
fn twins_the_refinement_finds_equally_likely_share_the_weight_equally() {
    // A hall of identical columns, scan alone: the best sample of one twin may come closer
    // to its peak than the other's (97% against 3% of the sampled weight), but refined, the
    // twins reach the same log-likelihood, and the answer must say it could be either.
    let (_tmp, ds, map, prepared) = ug_ua_hall();
    let mut twins = 0;
    for (i, f) in ds.frames.iter().enumerate() {
        let q = Query {
            scan: f.scan.clone(),
            hypotheses: 200_000,
            seed: i as u64,
            heatmap_cell_m: None,
            ..Default::default()
        };
        let r = localize(&map.footprints, &prepared, &q).unwrap();
        let refinement = r.refinement.as_ref().expect("scan answers are refined");
        let mode_of_start = |k: usize| {
            if k == 0 {
                r.estimate.chosen_mode
            } else {
                let start = refinement.starts[k].start;
                r.estimate.modes.iter().position(|m| m.best == start)
            }
        };
        // The optima the starts reached, with the modes that reached each.
        let starts = &refinement.starts;
        let mut optima: Vec<(usize, Vec<usize>)> = vec![];
        for k in 0..starts.len() {
            let Some(objective) = mode_of_start(k) else {
                continue;
            };
            let same = |o: &&mut (usize, Vec<usize>)| {
                let (p, q) = (starts[o.0].pose, starts[k].pose);
                p.distance_m(&q) <= 0.1
                    && vlgloc::geometry::wrap_angle(p.theta - q.theta).abs() <= 0.05
            };
            match optima.iter_mut().find(|o| same(o)) {
                Some(o) if !o.1.contains(&objective) => o.1.push(objective),
                Some(_) => {}
                None => optima.push((k, vec![objective])),
            }
        }
        let share =
            |modes: &[usize]| -> f64 { modes.iter().map(|&m| r.estimate.modes[m].weight).sum() };
        for (a, (ka, ma)) in optima.iter().enumerate() {
            for (kb, mb) in &optima[a + 1..] {
                let (pa, pb) = (&starts[*ka], &starts[*kb]);
                let apart = pa.pose.distance_m(&pb.pose) > 1.0;
                let equal = (pa.log_likelihood - pb.log_likelihood).abs() < 0.1;
                let (wa, wb) = (share(ma), share(mb));
                if apart && equal {
                    twins += 1;
                    assert!(
                        wa < 3.0 * wb && wb < 3.0 * wa,
                        "frame {i}: twins {:?} and {:?} refined to log-likelihoods {:.3} and {:.3} carry shares {wa:.3} and {wb:.3}",
                        pa.pose,
                        pb.pose,
                        pa.log_likelihood,
                        pb.log_likelihood
                    );
                    assert!(r.ambiguous(), "frame {i}: twins, yet not ambiguous");
                }
            }
        }
    }
    assert!(twins > 0, "no twins refined in the symmetric hall");
}

#[test]
fn the_answer_carries_the_pose_with_covariance_nav2_takes() {
    use vlgloc::answer::ros::PoseWithCovarianceStamped;
    let map = common::demo_store();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    let f = &demo_frames()[1];
    for objective in [Objective::Vision, Objective::Scan, Objective::Fused] {
        let q = Query {
            detections: f.detections.clone(),
            scan: f.scan.clone(),
            objective: Some(objective),
            hypotheses: 100_000,
            heatmap_cell_m: None,
            ..Default::default()
        };
        let answered =
            vlgloc::answer::localize_and_explain(&map, &prepared, &q, f.ground_truth, None)
                .unwrap();
        let json = serde_json::to_value(&answered.answer).unwrap();
        let ros = &json["ros"];
        assert_eq!(ros["header"]["frame_id"], "map", "{objective:?}: {ros}");
        assert_eq!(ros["header"]["stamp"]["sec"], 0);
        assert_eq!(ros["pose"]["pose"]["position"]["x"], json["x"]);
        assert_eq!(ros["pose"]["pose"]["position"]["y"], json["y"]);
        assert_eq!(ros["pose"]["pose"]["position"]["z"], 0.0);
        let flat = ros["pose"]["covariance"].as_array().unwrap();
        assert_eq!(flat.len(), 36);
        // x, y and yaw are axes 0, 1 and 5 of the message's 6 × 6.
        let cov = &json["covariance"];
        for (i, a) in [0usize, 1, 5].into_iter().enumerate() {
            for (j, b) in [0usize, 1, 5].into_iter().enumerate() {
                assert_eq!(flat[a * 6 + b], cov[i][j], "{objective:?}: ({i}, {j})");
            }
        }
        assert!(
            flat.iter().any(|v| v.as_f64().unwrap() > 0.0),
            "{objective:?}: a zero covariance"
        );
        let msg: PoseWithCovarianceStamped = serde_json::from_value(ros.clone()).unwrap();
        let (pose, _) = msg.to_pose2();
        let theta = json["theta"].as_f64().unwrap();
        assert!(
            vlgloc::geometry::wrap_angle(pose.theta - theta).abs() < 1e-12,
            "{objective:?}: yaw {} vs theta {theta}",
            pose.theta
        );
    }
}

#[test]
fn a_cancelled_query_stops_in_every_mode() {
    let map = common::demo_store();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    let f = &demo_frames()[0];
    let cancel = vlgloc::limits::Cancel::new(None);
    cancel.cancel();
    for (objective, exhaustive) in [
        (Objective::Vision, false),
        (Objective::Scan, false),
        (Objective::Fused, false),
        (Objective::Fused, true),
    ] {
        let q = Query {
            detections: f.detections.clone(),
            scan: f.scan.clone(),
            objective: Some(objective),
            hypotheses: 200_000,
            exhaustive,
            cancel: cancel.clone(),
            ..Default::default()
        };
        let e = localize(&map.footprints, &prepared, &q).unwrap_err();
        assert!(
            e.to_string().contains("was cancelled"),
            "{objective:?} exhaustive {exhaustive}: {e}"
        );
    }
}
