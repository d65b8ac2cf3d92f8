//! CBGL and its parts on hand-made cases: CAER, ray marching, point-to-line ICP, and a
//! global localization in a synthetic room.

use rand::SeedableRng;
use vlgloc::Pose2;
use vlgloc::baselines::cbgl::{Cbgl, CbglMap, CbglParams, caer};
use vlgloc::baselines::icp::{IcpParams, MapLines, icp_point_to_line};
use vlgloc::map::OccupancyGrid;
use vlgloc::map::grid::{DistanceField, cast_grid_ray};
use vlgloc::map::occupancy::{FREE, OCCUPIED};
use vlgloc::mcl::hypotheses::HypothesisSpace;
use vlgloc::observation::Scan;
use vlgloc::sim::sensors::lidar::LidarConfig;
use vlgloc::sim::sensors::on_map::simulate_scan;

/// A 10 m × 6 m room at 5 cm with walls, an L-shaped block and a pillar (no symmetry).
fn room() -> OccupancyGrid {
    let (w, h) = (200, 120);
    let mut g = OccupancyGrid::new_filled(w, h, 0.05, [0.0, 0.0, 0.0], FREE);
    let mut fill = |x0: f64, y0: f64, x1: f64, y1: f64| {
        for r in 0..h {
            for c in 0..w {
                let p = g.cell_center(c, r);
                if p[0] >= x0 && p[0] <= x1 && p[1] >= y0 && p[1] <= y1 {
                    let i = g.index(c, r);
                    g.cells[i] = OCCUPIED;
                }
            }
        }
    };
    fill(0.0, 0.0, 10.0, 0.1);
    fill(0.0, 5.9, 10.0, 6.0);
    fill(0.0, 0.0, 0.1, 6.0);
    fill(9.9, 0.0, 10.0, 6.0);
    fill(2.0, 1.5, 4.5, 2.0);
    fill(4.0, 1.5, 4.5, 3.5);
    fill(7.0, 4.0, 7.4, 4.4);
    g
}

fn laser_points(scan: &Scan) -> Vec<[f64; 2]> {
    (0..scan.ranges.len())
        .filter(|&i| scan.is_valid_range(scan.ranges[i]))
        .map(|i| {
            let (r, a) = (scan.ranges[i].unwrap(), scan.beam_angle(i));
            [r * a.cos(), r * a.sin()]
        })
        .collect()
}

#[test]
fn caer_sums_absolute_errors_over_rays_valid_in_both() {
    let real = [Some(1.0), None, Some(3.0), Some(2.0), Some(50.0)];
    let virt = [Some(1.5), Some(2.0), None, Some(1.0), Some(5.0)];
    // Valid real ranges are below 10 m: rays 0 and 3 are compared.
    let (sum, n) = caer(&real, &virt, |r| r.is_some_and(|r| r < 10.0));
    assert_eq!(n, 2);
    assert!((sum - 1.5).abs() < 1e-12);
    let (sum, n) = caer(&real, &real, |r| r.is_some());
    assert_eq!((sum, n), (0.0, 4));
}

#[test]
fn ray_marching_agrees_with_exact_grid_traversal() {
    let g = room();
    let field = DistanceField::new(&g);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    use rand::RngExt;
    let mut n = 0;
    for _ in 0..2000 {
        let p = [rng.random_range(0.3..9.7), rng.random_range(0.3..5.7)];
        let (c, r) = g.world_to_cell(p).unwrap();
        if !OccupancyGrid::is_free_value(g.cells[g.index(c, r)]) {
            continue;
        }
        let a = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        let exact = cast_grid_ray(&g, p, a, 20.0).unwrap();
        let marched = field.march(p, a, 20.0).unwrap();
        // The march stops inside the first occupied cell, at most half a cell past its
        // boundary; grazing a corner it may miss that cell and stop at the next.
        assert!(marched >= exact - 1e-6, "{p:?} {a}: {marched} < {exact}");
        if marched - exact <= 0.026 {
            n += 1;
        }
    }
    assert!(n > 1800, "{n} of ~2000 rays within half a cell");
}

#[test]
fn icp_converges_from_a_perturbed_start() {
    let g = room();
    let lines = MapLines::new(&g, 1.0);
    let truth = Pose2::new(6.0, 2.5, 0.4);
    let cfg = LidarConfig {
        beams: 360,
        ..LidarConfig::default()
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let scan = simulate_scan(&g, truth, &cfg.noiseless(), &mut rng);
    let points = laser_points(&scan);
    for start in [
        Pose2::new(6.25, 2.3, 0.52),
        Pose2::new(5.8, 2.7, 0.3),
        Pose2::new(6.2, 2.6, 0.25),
    ] {
        let r = icp_point_to_line(&lines, &points, start, &IcpParams::default());
        assert!(r.converged, "{r:?}");
        assert!(r.pose.distance_m(&truth) < 0.03, "{start:?} → {r:?}");
        assert!(
            vlgloc::geometry::wrap_angle(r.pose.theta - truth.theta).abs() < 0.01,
            "{r:?}"
        );
        assert!(r.rms_m < 0.03, "{r:?}");
    }
}

#[test]
fn cbgl_finds_the_pose_in_an_asymmetric_room() {
    let g = room();
    let space = HypothesisSpace::new(Some(&g), &Default::default()).unwrap();
    let cbgl = Cbgl::new(CbglMap::new(&g, space), CbglParams::default()).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    let cfg = LidarConfig {
        noise_sigma_m: 0.01,
        dropout_prob: 0.02,
        ..LidarConfig::default()
    };
    for truth in [Pose2::new(6.0, 2.5, 0.4), Pose2::new(1.2, 4.4, -2.0)] {
        let scan = simulate_scan(&g, truth, &cfg, &mut rng);
        let r = cbgl.localize(&scan, 0).unwrap();
        assert!(r.pose.distance_m(&truth) < 0.1, "{truth:?} → {:?}", r.pose);
        assert!(vlgloc::geometry::wrap_angle(r.pose.theta - truth.theta).abs() < 0.05);
        assert_eq!(r.hypotheses, r.positions * 32);
        assert_eq!(r.candidates.len(), 10);
        // The second query reuses the panoramic scans.
        let again = cbgl.localize(&scan, 0).unwrap();
        assert!(again.timings.virtual_scans_cached);
        assert_eq!(again.pose, r.pose);
    }
    // A scan that sees nothing cannot be ranked.
    let empty = Scan {
        angle_min: 0.0,
        angle_increment: 0.1,
        range_min: 0.1,
        range_max: 10.0,
        ranges: vec![None; 63],
        pose: None,
    };
    let e = cbgl.localize(&empty, 0).unwrap_err().to_string();
    assert!(e.contains("no valid range"), "{e}");
    // Bad parameters are errors, not panics.
    let space = HypothesisSpace::new(Some(&g), &Default::default()).unwrap();
    let bad = CbglParams {
        da: 0,
        ..Default::default()
    };
    assert!(Cbgl::new(CbglMap::new(&g, space), bad).is_err());
}
