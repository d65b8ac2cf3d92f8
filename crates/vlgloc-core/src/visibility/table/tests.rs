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
