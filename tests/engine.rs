//! The method on hand-computed cases and its invariants.

mod common;

use common::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vlgloc::Pose2;
use vlgloc::likelihood::Objective;
use vlgloc::likelihood::vision::consistency_score_of_sets;
use vlgloc::localizer::{
    PrepareOptions, PreparedMap, Query, VisibilityBackend, localize, terms_at_poses,
};
use vlgloc::map::{FootprintMap, LabelId, Polygon};
use vlgloc::observation::{Detections, ResolvedDetections};
use vlgloc::visibility::exact::ExactVisibility;
use vlgloc::visibility::scene::Scene;
use vlgloc::visibility::{RigRays, Visibility, simulated_labels};

fn names(map: &FootprintMap, sets: &[Vec<LabelId>]) -> Vec<Vec<String>> {
    let t = map.label_table();
    sets.iter()
        .map(|s| s.iter().map(|&i| t.name(i).to_string()).collect())
        .collect()
}

fn both_backends(map: &vlgloc::map::MapDir) -> PreparedMap {
    PreparedMap::new(map, &PrepareOptions::default()).unwrap()
}

#[test]
fn a_box_ahead_is_seen_by_the_front_camera_only() {
    // Robot at the origin facing +x; a 1 m wide box 3 m ahead. The front camera's rays span
    // ±43.5°, the side cameras look at ±120° ± 43.5°, so only the front camera hits it.
    let fp = boxes(&[
        ("snack", [3.0, -0.5], [3.5, 0.5]),
        ("wall-far", [-20.0, -20.0], [-19.0, 20.0]),
    ]);
    let map = footprint_map(fp.clone());
    let prepared = both_backends(&map);
    let pose = Pose2::new(0.0, 0.0, 0.0);
    for backend in [VisibilityBackend::Exact, VisibilityBackend::Fast] {
        let sim = simulated_labels(
            prepared.visibility(backend),
            &prepared.rays,
            &fp.label_table(),
            pose,
        );
        assert_eq!(
            names(&fp, &sim),
            vec![vec!["snack".to_string()], vec![], vec![]],
            "{backend:?}"
        );
    }
    // Turned by +120°, the box is in the right camera's view (yaw −120° relative to the robot).
    let turned = Pose2::new(0.0, 0.0, 120f64.to_radians());
    let sim = simulated_labels(
        prepared.exact.as_ref(),
        &prepared.rays,
        &fp.label_table(),
        turned,
    );
    assert_eq!(
        names(&fp, &sim),
        vec![vec![], vec![], vec!["snack".to_string()]]
    );
}

#[test]
fn only_rays_that_reach_the_box_count() {
    // A narrow box at bearing 40°: inside the front camera's 87° field of view but between
    // two of its rays? Rays are 87/9 = 9.67° apart from −43.5°: −43.5, …, 34.83, 44.5 (no).
    // The ray at 34.83° passes a box centred on 40° only if the box is wide enough.
    let rays = RigRays::from(&vlgloc::rig::Rig::default());
    let front: Vec<f64> = rays.cameras[0]
        .yaws_rad
        .iter()
        .map(|y| (*y as f64).to_degrees())
        .collect();
    assert!(
        (front[9] - 43.5).abs() < 1e-4 && (front[8] - 33.833).abs() < 1e-2,
        "{front:?}"
    );
    let at = |deg: f64, r: f64| [r * deg.to_radians().cos(), r * deg.to_radians().sin()];
    // A 0.2 m box centred at 38.7° (between rays 33.8° and 43.5°), 4 m away: no ray hits it.
    let c = at(38.7, 4.0);
    let fp = boxes(&[("gum", [c[0] - 0.1, c[1] - 0.1], [c[0] + 0.1, c[1] + 0.1])]);
    let vis = ExactVisibility::new(&Scene::from_footprints(&fp).unwrap());
    let sim = simulated_labels(&vis, &rays, &fp.label_table(), Pose2::default());
    assert!(sim.iter().all(Vec::is_empty), "{sim:?}");
    // Centred on the ray at 33.83°, it is hit.
    let c = at(33.833, 4.0);
    let fp = boxes(&[("gum", [c[0] - 0.1, c[1] - 0.1], [c[0] + 0.1, c[1] + 0.1])]);
    let vis = ExactVisibility::new(&Scene::from_footprints(&fp).unwrap());
    let sim = simulated_labels(&vis, &rays, &fp.label_table(), Pose2::default());
    assert_eq!(sim[0].len(), 1);
}

#[test]
fn duplicate_labels_count_once_per_camera() {
    // Two `snack` boxes both in front, one `drink` behind (seen by both rear cameras).
    let fp = boxes(&[
        ("snack", [3.0, -2.0], [3.5, -0.5]),
        ("snack", [3.0, 0.5], [3.5, 2.0]),
        ("drink", [-4.0, -6.0], [-3.5, 6.0]),
    ]);
    let map = footprint_map(fp.clone());
    let prepared = both_backends(&map);
    let table = fp.label_table();
    let sim = simulated_labels(
        prepared.exact.as_ref(),
        &prepared.rays,
        &table,
        Pose2::default(),
    );
    assert_eq!(
        names(&fp, &sim),
        vec![vec!["snack"], vec!["drink"], vec!["drink"]]
    );
    let det = Detections {
        extents: vec![],
        cameras: vec![
            vec!["snack".into(), "snack".into()],
            vec!["drink".into(), "snack".into()],
            vec![],
        ],
    };
    let resolved = ResolvedDetections::resolve(&det, &table, &[], 3).unwrap();
    // Camera 0: {snack} ∩ {snack} = 1; camera 1: {drink, snack} ∩ {drink} = 1; camera 2: 0.
    assert_eq!(consistency_score_of_sets(&resolved.labels, &sim), 2);
    let rows = terms_at_poses(
        &fp,
        &prepared,
        &det,
        None,
        &[Pose2::default()],
        &Query::default(),
    )
    .unwrap();
    assert_eq!(rows[0].score, 2);
}

fn random_world(rng: &mut ChaCha8Rng, n: usize) -> FootprintMap {
    let labels = ["a", "b", "c", "d", "e"];
    let specs: Vec<(String, [f64; 2], [f64; 2])> = (0..n)
        .map(|_| {
            let x = rng.random_range(-8.0..8.0);
            let y = rng.random_range(-8.0..8.0);
            let w = rng.random_range(0.3..2.0);
            let h = rng.random_range(0.3..2.0);
            (
                labels[rng.random_range(0..labels.len())].to_string(),
                [x, y],
                [x + w, y + h],
            )
        })
        .collect();
    let refs: Vec<(&str, [f64; 2], [f64; 2])> =
        specs.iter().map(|(l, a, b)| (l.as_str(), *a, *b)).collect();
    boxes(&refs)
}

#[test]
fn score_is_invariant_under_consistent_relabeling() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let fp = random_world(&mut rng, 12);
    let map = footprint_map(fp.clone());
    let prepared = both_backends(&map);
    let det = Detections {
        extents: vec![],
        cameras: vec![
            vec!["a".into(), "b".into()],
            vec!["c".into()],
            vec!["d".into(), "e".into(), "a".into()],
        ],
    };
    let rename = |s: &str| format!("label-{}", s.to_uppercase());
    let mut relabeled = fp.clone();
    for f in &mut relabeled.footprints {
        f.label = rename(&f.label);
    }
    let det2 = Detections {
        extents: vec![],
        cameras: det
            .cameras
            .iter()
            .map(|c| c.iter().map(|l| rename(l)).collect())
            .collect(),
    };
    let poses: Vec<Pose2> = (0..300)
        .map(|_| {
            Pose2::new(
                rng.random_range(-9.0..9.0),
                rng.random_range(-9.0..9.0),
                rng.random_range(-3.1..3.1),
            )
        })
        .collect();
    for backend in [VisibilityBackend::Exact, VisibilityBackend::Fast] {
        let q = Query {
            visibility: backend,
            ..Default::default()
        };
        let a = terms_at_poses(&fp, &prepared, &det, None, &poses, &q).unwrap();
        // Same prepared geometry: relabeling must not need a new table.
        let b = terms_at_poses(&relabeled, &prepared, &det2, None, &poses, &q).unwrap();
        let sa: Vec<u32> = a.iter().map(|r| r.score).collect();
        let sb: Vec<u32> = b.iter().map(|r| r.score).collect();
        assert_eq!(sa, sb, "{backend:?}");
        assert!(
            sa.iter().any(|&s| s > 0),
            "the test must exercise non-zero scores"
        );
    }
}

#[test]
fn score_is_invariant_under_rigid_motion_of_world_and_pose() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let fp = random_world(&mut rng, 10);
    let motion = Pose2::new(3.7, -12.25, 0.9);
    let mut moved = fp.clone();
    for f in &mut moved.footprints {
        f.polygons = f
            .polygons
            .iter()
            .map(|p| Polygon {
                exterior: p
                    .exterior
                    .iter()
                    .map(|v| motion.transform_point(*v))
                    .collect(),
                holes: vec![],
            })
            .collect();
    }
    let vis_a = ExactVisibility::new(&Scene::from_footprints(&fp).unwrap());
    let vis_b = ExactVisibility::new(&Scene::from_footprints(&moved).unwrap());
    let rays = RigRays::from(&vlgloc::rig::Rig::default());
    let (ta, tb) = (fp.label_table(), moved.label_table());
    let mut nonempty = 0;
    for _ in 0..500 {
        let p = Pose2::new(
            rng.random_range(-9.0..9.0),
            rng.random_range(-9.0..9.0),
            rng.random_range(-3.1..3.1),
        );
        if fp.contains([p.x, p.y]) {
            continue;
        }
        let a = simulated_labels(&vis_a, &rays, &ta, p);
        let b = simulated_labels(&vis_b, &rays, &tb, motion.compose(&p));
        assert_eq!(a, b, "pose {p:?}");
        nonempty += a.iter().filter(|s| !s.is_empty()).count();
    }
    assert!(nonempty > 100);
}

#[test]
fn first_hit_is_the_nearest_boundary_from_inside_too() {
    // A ray starting inside a footprint sees that footprint's boundary first.
    let fp = boxes(&[
        ("outer", [-1.0, -1.0], [1.0, 1.0]),
        ("beyond", [3.0, -1.0], [4.0, 1.0]),
    ]);
    let vis = ExactVisibility::new(&Scene::from_footprints(&fp).unwrap());
    assert_eq!(vis.first_hit([0.0, 0.0], 0.0, 10.0), 0);
    assert_eq!(vis.first_hit([2.0, 0.0], 0.0, 10.0), 1);
}

#[test]
fn localization_is_deterministic_by_seed() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let fp = random_world(&mut rng, 15);
    let map = footprint_map(fp);
    let prepared = both_backends(&map);
    let q = Query {
        detections: Some(Detections {
            extents: vec![],
            cameras: vec![vec!["a".into()], vec!["b".into(), "c".into()], vec![]],
        }),
        hypotheses: 50_000,
        seed: 11,
        ..Default::default()
    };
    let a = localize(&map.footprints, &prepared, &q).unwrap();
    let b = localize(&map.footprints, &prepared, &q).unwrap();
    assert_eq!(a.estimate, b.estimate);
    assert_eq!(a.heatmap, b.heatmap);
    let c = localize(
        &map.footprints,
        &prepared,
        &Query {
            seed: 12,
            ..q.clone()
        },
    )
    .unwrap();
    assert_ne!(a.estimate.pose, c.estimate.pose);
    assert_eq!(a.objective, Objective::Vision);
}

#[test]
fn excluding_an_unknown_label_is_an_error_and_unknown_detections_are_reported() {
    let fp = boxes(&[
        ("snack", [3.0, -0.5], [3.5, 0.5]),
        ("drink", [-3.0, -3.0], [-2.5, 3.0]),
    ]);
    let map = footprint_map(fp);
    let prepared = both_backends(&map);
    let q = Query {
        detections: Some(Detections {
            extents: vec![],
            cameras: vec![vec!["snack".into(), "wooden panel".into()], vec![], vec![]],
        }),
        hypotheses: 2000,
        exclude_labels: vec!["gum".into()],
        ..Default::default()
    };
    let e = localize(&map.footprints, &prepared, &q)
        .unwrap_err()
        .to_string();
    assert!(e.contains("\"gum\"") && e.contains("snack"), "{e}");
    let r = localize(
        &map.footprints,
        &prepared,
        &Query {
            exclude_labels: vec![],
            ..q
        },
    )
    .unwrap();
    assert_eq!(
        r.unmatched,
        vec![vec!["wooden panel".to_string()], vec![], vec![]]
    );
    assert_eq!(r.recognized[0], vec!["snack".to_string()]);
}

#[test]
fn modes_need_their_inputs() {
    let fp = boxes(&[
        ("snack", [3.0, -0.5], [3.5, 0.5]),
        ("drink", [-3.0, -3.0], [-2.5, 3.0]),
    ]);
    let map = footprint_map(fp);
    let prepared = both_backends(&map);
    let e = localize(&map.footprints, &prepared, &Query::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("nothing to localize"), "{e}");
    let q = Query {
        objective: Some(Objective::Scan),
        scan: Some(vlgloc::observation::Scan {
            angle_min: 0.0,
            angle_increment: 0.1,
            range_min: 0.1,
            range_max: 5.0,
            ranges: vec![Some(1.0)],
            pose: None,
        }),
        ..Default::default()
    };
    let e = localize(&map.footprints, &prepared, &q)
        .unwrap_err()
        .to_string();
    assert!(e.contains("occupancy grid"), "{e}");
}

#[test]
fn walls_occlude_only_when_asked() {
    use vlgloc::map::occupancy::{FREE, OCCUPIED};
    use vlgloc::visibility::scene::WallOcclusion;
    // A 10 m × 4 m free grid; a wall (occupied cells far from any footprint) at x = 2 m
    // between the robot at x = 1 m and a `drink` box at x = 4 m.
    let mut grid = vlgloc::map::OccupancyGrid::new_filled(200, 80, 0.05, [0.0, 0.0, 0.0], FREE);
    for r in 20..60 {
        for c in 40..42 {
            let i = grid.index(c, r);
            grid.cells[i] = OCCUPIED;
        }
    }
    for r in 30..50 {
        for c in 80..90 {
            let i = grid.index(c, r);
            grid.cells[i] = OCCUPIED;
        }
    }
    let fp = boxes(&[("drink", [4.0, 1.5], [4.5, 2.5])]);
    let mut map = footprint_map(fp.clone());
    map.occupancy = Some(grid);
    let pose = Pose2::new(1.0, 2.0, 0.0);
    let seen = |walls: Option<WallOcclusion>| {
        let prepared = PreparedMap::new(
            &map,
            &PrepareOptions {
                walls,
                ..Default::default()
            },
        )
        .unwrap();
        [VisibilityBackend::Exact, VisibilityBackend::Fast].map(|b| {
            names(
                &fp,
                &simulated_labels(
                    prepared.visibility(b),
                    &prepared.rays,
                    &fp.label_table(),
                    pose,
                ),
            )[0]
            .clone()
        })
    };
    assert_eq!(
        seen(None),
        [vec!["drink".to_string()], vec!["drink".to_string()]]
    );
    assert_eq!(
        seen(Some(WallOcclusion::default())),
        [Vec::<String>::new(), vec![]]
    );
}
