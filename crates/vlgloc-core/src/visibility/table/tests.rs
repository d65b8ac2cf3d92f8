//! The table against exact casting: agreement, grazing rays, the packed counter.

use super::lookup::*;
use super::marks::PackedMarks;
use crate::geometry::{Aabb, Pose2f};
use crate::map::{Footprint, FootprintMap, Polygon};
use crate::visibility::CameraRays;
use crate::visibility::exact::ExactVisibility;
use crate::visibility::scene::Scene;
use crate::visibility::*;
use std::sync::Arc;

fn two_boxes() -> (Scene, Arc<ExactVisibility>) {
    let map = FootprintMap::new(vec![
        Footprint::new("a", "a", Polygon::rectangle([2.0, -1.0], [3.0, 1.0])),
        Footprint::new("b", "b", Polygon::rectangle([-4.0, -4.0], [4.0, -3.0])),
    ]);
    let scene = Scene::from_footprints(&map).unwrap();
    let exact = Arc::new(ExactVisibility::new(&scene));
    (scene, exact)
}

const BOUNDS: Aabb = Aabb {
    min: [-5.0, -5.0],
    max: [5.0, 5.0],
};

/// The table over the region above box b and left of box a.
pub(super) fn table_left_of_a() -> (VisibilityTable, Arc<ExactVisibility>) {
    let (scene, exact) = two_boxes();
    let region = |p: [f64; 2]| p[1] > -3.0 && p[0] < 1.9;
    let config = TableConfig::default();
    let table =
        VisibilityTable::build(&scene, exact.clone(), BOUNDS, &region, 10.0, config).unwrap();
    (table, exact)
}

#[test]
fn table_matches_exact_and_falls_back_outside() {
    let (scene, exact) = two_boxes();
    let region =
        |p: [f64; 2]| !(p[0] > 2.0 && p[0] < 3.0 && p[1] > -1.0 && p[1] < 1.0) && p[1] > -3.0;
    let table = VisibilityTable::build(
        &scene,
        exact.clone(),
        BOUNDS,
        &region,
        10.0,
        TableConfig::default(),
    )
    .unwrap();
    assert_eq!(table.first_hit([0.0, 0.0], 0.0, 10.0), 0);
    assert_eq!(
        table.first_hit([0.0, 0.0], -std::f32::consts::FRAC_PI_2, 10.0),
        1
    );
    assert_eq!(
        table.first_hit([0.0, 0.0], std::f32::consts::FRAC_PI_2, 10.0),
        HIT_NONE
    );
    assert_eq!(
        table.first_hit([2.5, 0.0], 0.0, 10.0),
        exact.first_hit([2.5, 0.0], 0.0, 10.0)
    );
    assert_eq!(
        table.first_hit([0.0, 0.0], 0.0, 1.0),
        HIT_NONE,
        "a different range falls back to exact casting"
    );
    assert!(
        table.unsure_fraction() > 0.0 && table.unsure_fraction() < 0.2,
        "{}",
        table.unsure_fraction()
    );
}

#[test]
fn grazing_rays_at_a_corner_are_resolved_exactly() {
    let (table, exact) = table_left_of_a();
    // Rays from an off-centre position sweeping across the corner (2, 1) of box a.
    let origin = [0.013f32, 0.021];
    let corner = (1.0f32 - origin[1]).atan2(2.0 - origin[0]);
    for i in -200..=200 {
        let a = corner + i as f32 * 1e-4;
        assert_eq!(
            table.first_hit(origin, a, 10.0),
            exact.first_hit(origin, a, 10.0),
            "angle {a}"
        );
    }
}

#[test]
fn packed_counter_equals_pose_by_pose_counts() {
    let (mut table, _) = table_left_of_a();
    let rig = crate::rig::Rig::default();
    let rays = RigRays::from(&rig);
    // Two footprints (codes 0, 1) and the empty entry; distinct bits per camera.
    let stride = 3;
    let marks = [1, 2, 0, 0, 1, 0, 3, 4, 0];
    // Poses inside and outside the table, headings all round.
    let poses: Vec<Pose2f> = (0..20_000)
        .map(|i| {
            let f = i as f32;
            Pose2f {
                x: -6.0 + (f * 0.618_034).fract() * 9.0,
                y: -4.0 + (f * 0.414_214).fract() * 9.5,
                theta: -3.2 + (f * 0.732_051).fract() * 6.4,
            }
        })
        .collect();
    let mut scratch = Vec::new();
    let expected: Vec<u16> = poses
        .iter()
        .map(|&p| table.count_marked(&rays, p, &marks, stride, &mut scratch) as u16)
        .collect();
    assert!(expected.iter().any(|&s| s > 1), "the poses see something");
    for global in [true, false] {
        // With one block, per-row bases are 0, so clearing the flag only makes the
        // counter conservative (every unsure ray might add): the per-block path.
        table.global_candidates = global;
        assert!(PackedMarks::new(&table, &rays, &marks, stride).is_some());
        let mut out = vec![0; poses.len()];
        table
            .mark_counter(&rays, &marks, stride)
            .count_many(&poses, &mut out);
        assert_eq!(out, expected, "global candidates: {global}");
    }
    // More than 32 labels in one camera's marks: the pose-by-pose path answers.
    let wide = [1 << 40, 2, 0, 0, 1, 0, 3, 4, 0];
    assert!(PackedMarks::new(&table, &rays, &wide, stride).is_none());
}

#[test]
fn rig_hits_agree_with_first_hit() {
    let (table, _) = table_left_of_a();
    let rays = RigRays {
        cameras: vec![
            CameraRays::new([0.0, 0.0], vec![-3.1, -1.0, 0.0], 10.0),
            CameraRays::new([0.0, 0.0], vec![1.5, 3.1], 10.0),
        ],
    };
    for theta in [-3.1f32, -1.0, 0.0, 0.7, 3.1, 7.0] {
        let pose = Pose2f {
            x: -1.0,
            y: 0.3,
            theta,
        };
        let mut out = vec![0; 5];
        table.rig_hits(&rays, pose, &mut out);
        let single: Vec<_> = [-3.1f32, -1.0, 0.0, 1.5, 3.1]
            .iter()
            .map(|y| table.first_hit([-1.0, 0.3], theta + y, 10.0))
            .collect();
        assert_eq!(out, single, "theta {theta}");
    }
}

#[test]
fn a_table_that_cannot_fit_its_budget_is_refused() {
    // 200 × 200 m of region at 720 bins takes over 100 MB even at 1 m cells: with a 1 MB
    // budget the build must say so instead of allocating past it.
    let (scene, exact) = two_boxes();
    let bounds = Aabb {
        min: [-100.0, -100.0],
        max: [100.0, 100.0],
    };
    let region = |p: [f64; 2]| !(p[0] > -4.0 && p[0] < 4.0 && p[1] > -4.0 && p[1] < 1.0);
    let config = TableConfig {
        max_bytes: 1 << 20,
        ..TableConfig::default()
    };
    let e = VisibilityTable::build(&scene, exact, bounds, &region, 10.0, config)
        .err()
        .expect("over the budget");
    let e = e.to_string();
    assert!(e.contains("1048576 bytes") && e.contains("exact"), "{e}");
}

/// `n` boxes of 0.3–1.5 m at pseudo-random places over `extent` × `extent` m.
fn random_boxes(n: usize, extent: f64, seed: u64) -> FootprintMap {
    // xorshift64* (the hypotheses' SplitMix64 lives in `mcl`, above this layer).
    let mut z = seed | 1;
    let mut next = move || {
        z ^= z >> 12;
        z ^= z << 25;
        z ^= z >> 27;
        (z.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    };
    let footprints = (0..n)
        .map(|i| {
            let (x, y) = (next() * (extent - 2.0), next() * (extent - 2.0));
            let (w, h) = (0.3 + next() * 1.2, 0.3 + next() * 1.2);
            let name = format!("f{}", i % 7);
            Footprint::new(&name, &name, Polygon::rectangle([x, y], [x + w, y + h]))
        })
        .collect();
    FootprintMap::new(footprints)
}

#[test]
fn streamed_build_equals_the_reference_build() {
    let cases: [(FootprintMap, f64, TableConfig); 3] = [
        // Few candidate sets: one list for the whole map.
        (random_boxes(6, 8.0, 1), 8.0, TableConfig::default()),
        // Many: per-block lists.
        (
            random_boxes(60, 20.0, 2),
            6.0,
            TableConfig {
                cell_m: 0.1,
                angle_bins: 360,
                ..TableConfig::default()
            },
        ),
        // A budget that coarsens the cells.
        (
            random_boxes(30, 14.0, 3),
            10.0,
            TableConfig {
                max_bytes: 40 << 20,
                ..TableConfig::default()
            },
        ),
    ];
    let mut globals = vec![];
    for (i, (map, range, config)) in cases.into_iter().enumerate() {
        let scene = Scene::from_footprints(&map).unwrap();
        let exact = Arc::new(ExactVisibility::new(&scene));
        let bounds = map.aabb();
        let region = |p: [f64; 2]| !map.contains(p);
        let new = VisibilityTable::build(&scene, exact.clone(), bounds, &region, range, config);
        let old = VisibilityTable::build_reference(&scene, exact, bounds, &region, range, config);
        let (new, old) = (new.unwrap(), old.unwrap());
        assert!(new.identical(&old), "case {i}: the tables differ");
        assert_eq!(new.unsure_entries, old.unsure_entries, "case {i}");
        assert!(new.unsure_entries > 0, "case {i}: something to resolve");
        globals.push(new.global_candidates);
    }
    assert_eq!(
        globals,
        [true, false, true],
        "both kinds of candidate lists"
    );
}

#[test]
fn a_lattice_too_fine_for_the_budget_is_given_up_early() {
    // 40 × 40 m at 2.5 cm is 2.56 million cells; the budget fits about 60,000 rows, so the
    // build coarsens about 20 times. Counting every lattice of those steps in full took
    // 13 million region tests; giving each one up once its count passes the budget takes
    // fewer than the finest lattice alone.
    let (scene, exact) = two_boxes();
    let bounds = Aabb {
        min: [-20.0, -20.0],
        max: [20.0, 20.0],
    };
    let calls = std::sync::atomic::AtomicUsize::new(0);
    let region = |p: [f64; 2]| {
        calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        !(p[0] > -4.0 && p[0] < 4.0 && p[1] > -4.0 && p[1] < 1.0)
    };
    let config = TableConfig {
        max_bytes: 170 << 20,
        ..TableConfig::default()
    };
    let table = VisibilityTable::build(&scene, exact, bounds, &region, 10.0, config).unwrap();
    assert!(table.cell_m > 0.15, "coarsened to {} m", table.cell_m);
    let calls = calls.into_inner();
    assert!(calls < 1600 * 1600, "{calls} region tests");
}
