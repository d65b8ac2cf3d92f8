//! The map advisor on the demo store: its tie sets are the localizer's, a relabel reuses the
//! prepared signatures and answers as a fresh build does, and a confusion model moves the
//! prediction the way the localizer moves with the same reports.

mod common;

use vlgloc::Pose2;
use vlgloc::advisor::{
    ConfusionModel, Face, FootprintSignatures, GridOptions, LabelConfusion, LabelGroups, Labeling,
    Outcomes, localizability,
};
use vlgloc::geometry::Pose2f;
use vlgloc::likelihood::Objective;
use vlgloc::localizer::{PrepareOptions, PreparedMap, Query, VisibilityBackend, localize};
use vlgloc::map::MapDir;
use vlgloc::mcl::estimate::Estimator;
use vlgloc::observation::Detections;
use vlgloc::visibility::simulated_labels;

const POPULATION: usize = 100_000;

fn options() -> GridOptions {
    GridOptions {
        step_m: Some(0.5),
        headings: Some(8),
        population: Some(POPULATION),
        seed: 3,
    }
}

fn prepared() -> (MapDir, PreparedMap) {
    let map = common::demo_store();
    let p = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    (map, p)
}

/// The localizer's vision-only estimate from `detections` on the advisor's population, with
/// the paper's estimator (the mean of the ties), which the advisor predicts.
fn vision_estimate(map: &MapDir, p: &PreparedMap, detections: Detections) -> Pose2 {
    let q = Query {
        detections: Some(detections),
        objective: Some(Objective::Vision),
        estimator: Some(Estimator::Ties),
        hypotheses: POPULATION,
        seed: options().seed,
        heatmap_cell_m: None,
        ..Default::default()
    };
    localize(&map.footprints, p, &q).unwrap().pose()
}

fn names(map: &MapDir, sets: Vec<Vec<vlgloc::map::LabelId>>) -> Detections {
    let t = map.footprints.label_table();
    Detections {
        cameras: sets
            .into_iter()
            .map(|s| s.into_iter().map(|l| t.name(l).to_string()).collect())
            .collect(),
        extents: vec![],
    }
}

#[test]
fn perfect_detections_give_the_localizers_estimate() {
    let (map, p) = prepared();
    let vis = p.visibility(VisibilityBackend::Fast);
    let sigs = FootprintSignatures::build(&p, vis, &options(), &[]).unwrap();
    let labeling = Labeling::new(&map.footprints, &[]).unwrap();
    let groups = LabelGroups::new(&sigs, &labeling);
    let l = localizability(&sigs, &groups, None, 1);
    assert_eq!(l.values.len(), sigs.grid.len());
    assert!(
        l.grid.coverage > 0.0 && l.grid.coverage < 1.0,
        "{:?}",
        l.grid
    );
    // Every 97th grid pose: the localizer on the same hypotheses, reporting what the map
    // predicts, errs exactly as predicted.
    let labels = map.footprints.label_table();
    for k in (0..sigs.grid.len()).step_by(97) {
        let x = sigs.pose(k);
        let truth = Pose2::from(x);
        let seen = simulated_labels(vis, &p.rays, &labels, truth);
        let est = vision_estimate(&map, &p, names(&map, seen));
        let e = est.translation_error_m(&truth);
        let predicted = l.values[k].perfect_error_m as f64;
        assert!(
            (e - predicted).abs() < 1e-4,
            "grid pose {k} {x:?}: localizer errs {e} m, advisor predicted {predicted} m"
        );
    }
}

/// The tie set from the shortest lists (a group missing k observed pairs is on one of the
/// k + 1 shortest) is the tie set from counting every list: for every grid pose's own
/// labels, those labels less one camera's, and those plus a label the pose may not see.
#[test]
fn the_tie_set_from_the_shortest_lists_is_the_counted_one() {
    let (map, p) = prepared();
    let vis = p.visibility(VisibilityBackend::Fast);
    let sigs = FootprintSignatures::build(&p, vis, &options(), &[]).unwrap();
    let labeling = Labeling::new(&map.footprints, &[]).unwrap();
    let groups = LabelGroups::new(&sigs, &labeling);
    let (mut a, mut b) = (groups.scratch(), groups.scratch());
    let w = groups.words;
    let mut checked = 0;
    for q in 0..groups.queries() {
        let own = groups.query(q).to_vec();
        let mut less = own.clone();
        less[..w].iter_mut().for_each(|x| *x = 0);
        let mut more = own.clone();
        more[w] |= 1u64 << (q % groups.n_labels.min(64));
        for obs in [own, less, more] {
            for modes in [true, false] {
                let fast = groups.ties(&obs, modes, &mut a);
                let counted = groups.ties_by_count(&obs, modes, &mut b);
                assert_eq!(fast, counted, "query {q}, observed {obs:?}");
                checked += 1;
            }
        }
    }
    assert!(checked > 1000, "{checked}");
}

#[test]
fn a_relabel_regroups_the_same_signatures_like_a_fresh_build() {
    let (mut map, p) = prepared();
    let vis = p.visibility(VisibilityBackend::Fast);
    let sigs = FootprintSignatures::build(&p, vis, &options(), &[]).unwrap();
    // Give the second `snack` face a label of its own.
    let k = map
        .footprints
        .footprints
        .iter()
        .rposition(|f| f.label == "snack")
        .unwrap();
    let before = localizability(
        &sigs,
        &LabelGroups::new(&sigs, &Labeling::new(&map.footprints, &[]).unwrap()),
        None,
        1,
    );
    map.footprints.footprints[k].label = "snack 2".into();
    let labeling = Labeling::new(&map.footprints, &[]).unwrap();
    let after = localizability(&sigs, &LabelGroups::new(&sigs, &labeling), None, 1);
    // A fresh preparation of the relabeled map answers identically.
    let p2 = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    let sigs2 =
        FootprintSignatures::build(&p2, p2.visibility(VisibilityBackend::Fast), &options(), &[])
            .unwrap();
    let fresh = localizability(&sigs2, &LabelGroups::new(&sigs2, &labeling), None, 1);
    assert_eq!(after.values, fresh.values);
    // A distinct label can only split tie sets: no pose gets more modes or a larger spread,
    // and the map as a whole does not get worse.
    assert!(after.grid.mean_perfect_error_m <= before.grid.mean_perfect_error_m + 1e-9);
    assert!(after.grid.perfect_coverage >= before.grid.perfect_coverage);
}

#[test]
fn a_confusion_moves_the_prediction_as_the_same_reports_move_the_localizer() {
    let (map, p) = prepared();
    let vis = p.visibility(VisibilityBackend::Fast);
    // One probe facing the gum face from the aisle south of gondola 1.
    let probe = Pose2f {
        x: 5.4,
        y: 1.05,
        theta: std::f32::consts::FRAC_PI_2,
    };
    let sigs = FootprintSignatures::build(&p, vis, &options(), &[probe]).unwrap();
    let labeling = Labeling::new(&map.footprints, &[]).unwrap();
    let groups = LabelGroups::new(&sigs, &labeling);
    let mut model = ConfusionModel::perfect();
    model.labels.insert(
        "gum".into(),
        LabelConfusion {
            reported_as: [("snack".to_string(), 1.0)].into(),
            ..LabelConfusion::exact(0.0)
        },
    );
    let faces: Vec<Face> = map
        .footprints
        .footprints
        .iter()
        .map(|f| Face::of_label(&f.label))
        .collect();
    let outcomes = Outcomes::new(&model, &faces, &labeling);
    let l = localizability(&sigs, &groups, Some(&outcomes), 4);
    let v = l.values[sigs.grid.len()];
    // The localizer, given the probe's view with gum reported as snack.
    let labels = map.footprints.label_table();
    let truth = Pose2::from(probe);
    let mut seen = names(&map, simulated_labels(vis, &p.rays, &labels, truth));
    assert!(seen.cameras[0].contains(&"gum".to_string()), "{seen:?}");
    for cam in &mut seen.cameras {
        for l in cam.iter_mut() {
            if l == "gum" {
                *l = "snack".into();
            }
        }
        cam.sort();
        cam.dedup();
    }
    let e = vision_estimate(&map, &p, seen).translation_error_m(&truth);
    assert!((e - v.expected_error_m as f64).abs() < 1e-4, "{e} vs {v:?}");
    assert!(v.expected_error_m > v.perfect_error_m, "{v:?}");
    assert!(l.probes.is_some());
}

/// The server's stream cancels the advice when its reader goes away; the advice stops at
/// the next band of the layer.
#[test]
fn an_advice_cancelled_while_it_paints_stops_at_the_next_band() {
    use vlgloc::advisor::{AdviceProgress, AdviseOptions, advise_with_progress};
    use vlgloc::limits::Cancel;
    let (map, p) = prepared();
    let vis = p.visibility(VisibilityBackend::Fast);
    let sigs = FootprintSignatures::build(&p, vis, &options(), &[]).unwrap();
    let cancel = Cancel::new(None);
    let mut bands = vec![];
    let options = AdviseOptions {
        grid: options(),
        ..Default::default()
    };
    let r = advise_with_progress(&map.footprints, &sigs, None, &options, &cancel, &mut |p| {
        if let AdviceProgress::Layer { done, values, .. } = p {
            let known = values
                .iter()
                .filter(|v| !v.expected_error_m.is_nan())
                .count();
            bands.push((done, known));
            if done == 2 {
                cancel.cancel();
            }
        }
    });
    assert!(r.is_err(), "cancelled, yet it answered");
    assert_eq!(bands.len(), 2, "{bands:?}");
    assert!(0 < bands[0].1 && bands[0].1 < bands[1].1, "{bands:?}");
}

/// Every candidate edit reassessed at the poses it can change (`advisor::reassess`) answers
/// as the whole map assessed again, with perfect detections and under a confusion model
/// with confusions and false positives; and the poses it recomputes are a strict subset of
/// the map for the edits of one label.
#[test]
fn an_edit_reassessed_where_it_can_change_answers_as_the_whole_map_assessed_again() {
    use vlgloc::advisor::{LabelState, assess, changed_poses, reassess, suggest::candidates};
    let (map, p) = prepared();
    let vis = p.visibility(VisibilityBackend::Fast);
    let probe = Pose2f {
        x: 5.4,
        y: 1.05,
        theta: std::f32::consts::FRAC_PI_2,
    };
    let sigs = FootprintSignatures::build(&p, vis, &options(), &[probe]).unwrap();
    let mut confused = ConfusionModel::perfect();
    confused.labels.insert(
        "gum".into(),
        LabelConfusion {
            reported_as: [("snack".to_string(), 0.6)].into(),
            ..LabelConfusion::exact(0.3)
        },
    );
    confused.labels.insert(
        "snack".into(),
        LabelConfusion {
            reported_as: [("bread".to_string(), 0.2)].into(),
            ..LabelConfusion::exact(0.7)
        },
    );
    confused.false_positives.insert("drink".into(), 0.05);
    let state = LabelState::of_map(&map.footprints, &[]).unwrap();
    let mut partial = 0;
    for model in [None, Some(&confused)] {
        let before = assess(&sigs, &state, model, 4).unwrap();
        let edits = candidates(&state, model);
        assert!(edits.len() >= 4, "{}", edits.len());
        for edit in &edits {
            let after = state.after(edit, 0.8).unwrap();
            let full = assess(&sigs, &after, model, 4).unwrap();
            let again = reassess(&sigs, &state, &before, edit, &after, model, 4).unwrap();
            let changed = changed_poses(&sigs, &state, edit, &after, model);
            partial += (changed.len() < sigs.poses()) as usize;
            for (k, (a, b)) in again.values.iter().zip(&full.values).enumerate() {
                let close = |x: f32, y: f32| (x - y).abs() <= 1e-5 * (1.0 + y.abs());
                assert!(
                    close(a.expected_error_m, b.expected_error_m)
                        && close(a.perfect_error_m, b.perfect_error_m)
                        && close(a.spread_m, b.spread_m)
                        && a.modes == b.modes
                        && a.within == b.within,
                    "{edit:?} pose {k}: {a:?} vs {b:?} (recomputed: {})",
                    changed.binary_search(&k).is_ok()
                );
            }
            assert!(
                (again.grid.mean_expected_error_m - full.grid.mean_expected_error_m).abs() < 1e-6
            );
            assert_eq!(again.grid.coverage, full.grid.coverage, "{edit:?}");
        }
    }
    assert!(
        partial > 3,
        "{partial} edits recomputed only part of the map"
    );
}
