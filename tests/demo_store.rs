//! The bundled demo store: determinism, map consistency, sample frames, the LiDAR model, and
//! the write → load round trip.

use rand::SeedableRng;
use std::f64::consts::FRAC_PI_2;
use vlgloc::Pose2;
use vlgloc::map::grid::cast_grid_ray;
use vlgloc::map::{MapDir, OccupancyGrid};
use vlgloc::observation::{Detections, Scan};
use vlgloc::sim::demo_store::{self, DemoStore, DemoStoreParams, MISRECOGNIZED_FRAME};
use vlgloc::sim::sensors::lidar::LidarConfig;
use vlgloc::sim::sensors::on_map::{simulate_detections, simulate_scan};
use vlgloc::visibility::RigRays;
use vlgloc::visibility::exact::ExactVisibility;
use vlgloc::visibility::scene::Scene;

fn store() -> DemoStore {
    demo_store::generate(&DemoStoreParams::default())
}

fn cell_value(grid: &OccupancyGrid, p: [f64; 2]) -> Option<i8> {
    grid.world_to_cell(p)
        .map(|(c, r)| grid.cells[grid.index(c, r)])
}

#[test]
fn generation_is_deterministic() {
    let a = store();
    let b = store();
    assert_eq!(a.occupancy, b.occupancy);
    assert_eq!(a.footprints, b.footprints);
    assert_eq!(a.frames, b.frames);
    // The seed drives only the LiDAR noise.
    let c = demo_store::generate(&DemoStoreParams {
        seed: 7,
        ..Default::default()
    });
    assert_eq!(a.occupancy, c.occupancy);
    assert_eq!(a.footprints, c.footprints);
    assert_ne!(a.frames[0].scan, c.frames[0].scan);
    assert_eq!(a.frames[0].detections, c.frames[0].detections);
}

#[test]
fn grid_shape_and_free_area() {
    let s = store();
    let g = &s.occupancy;
    assert_eq!(g.resolution_m, 0.05);
    // 10 m × 7 m interior + 0.15 m walls + 0.5 m margin on each side.
    assert_eq!((g.width, g.height), (226, 166));
    assert!(g.cells.iter().all(|&v| v == -1 || v == 0 || v == 100));
    let free = s.free_area_m2();
    assert!((40.0..=80.0).contains(&free), "free area {free} m²");
    // Outside the walls is unknown, the walls are occupied, the interior near them free.
    assert_eq!(cell_value(g, [-0.4, 3.0]), Some(-1));
    assert_eq!(cell_value(g, [-0.07, 3.0]), Some(100));
    assert_eq!(cell_value(g, [0.1, 5.0]), Some(0));
    assert_eq!(cell_value(g, [5.0, 7.3]), Some(-1));
}

#[test]
fn footprints_lie_inside_the_grid_on_occupied_cells() {
    let s = store();
    let g = &s.occupancy;
    let extent = g.extent();
    assert_eq!(s.footprints.footprints.len(), 13);
    for f in &s.footprints.footprints {
        let bb = f.aabb();
        assert!(
            extent.contains(bb.min) && extent.contains(bb.max),
            "{} outside the grid",
            f.id
        );
        let mut covered = 0;
        for row in 0..g.height {
            for col in 0..g.width {
                if f.contains(g.cell_center(col, row)) {
                    covered += 1;
                    assert!(
                        OccupancyGrid::is_occupied_value(g.cells[g.index(col, row)]),
                        "{}: cell ({col}, {row}) is not occupied",
                        f.id
                    );
                }
            }
        }
        assert!(covered > 0, "{} covers no cell", f.id);
    }
}

#[test]
fn labels_and_gondola_faces() {
    let s = store();
    let counts = s.footprints.label_counts();
    for label in [
        "snack",
        "gum",
        "chocolate",
        "cup noodle",
        "bread",
        "rice ball",
        "drink",
        "microwave oven",
        "register",
        "staff-only door",
        "entrance",
    ] {
        assert!(counts.contains_key(label), "missing label {label:?}");
    }
    assert!(counts["snack"] >= 2, "snack should repeat across faces");
    let mut ids: Vec<&str> = s
        .footprints
        .footprints
        .iter()
        .map(|f| f.id.as_str())
        .collect();
    ids.sort();
    ids.dedup();
    assert_eq!(ids.len(), s.footprints.footprints.len(), "ids are unique");
    for n in 1..=3 {
        let face = |side: &str| {
            let id = format!("gondola-{n}-{side}");
            s.footprints
                .footprints
                .iter()
                .find(|f| f.id == id)
                .unwrap_or_else(|| panic!("{id}"))
                .clone()
        };
        let (south, north) = (face("south"), face("north"));
        assert_ne!(south.label, north.label);
        // The two faces share the long edge.
        let (a, b) = (south.aabb(), north.aabb());
        assert_eq!(
            (a.min[0], a.max[0], a.max[1]),
            (b.min[0], b.max[0], b.min[1])
        );
    }
}

#[test]
fn sample_frames_stand_in_free_space() {
    let s = store();
    let g = &s.occupancy;
    assert!((5..=6).contains(&s.frames.len()));
    for f in &s.frames {
        let p = [f.pose.x, f.pose.y];
        assert_eq!(cell_value(g, p), Some(0), "{} not on a free cell", f.id);
        assert!(!s.footprints.contains(p), "{} inside a footprint", f.id);
        // Room for a robot: no occupied cell within 0.35 m.
        for row in 0..g.height {
            for col in 0..g.width {
                let c = g.cell_center(col, row);
                if OccupancyGrid::is_occupied_value(g.cells[g.index(col, row)]) {
                    assert!(
                        (c[0] - p[0]).hypot(c[1] - p[1]) > 0.35,
                        "{} too close to ({col}, {row})",
                        f.id
                    );
                }
            }
        }
        assert_eq!(f.detections.cameras.len(), s.rig.cameras.len());
        assert_eq!(f.scan.ranges.len(), 360);
        f.scan.validate(&f.id).unwrap();
        assert!(
            f.scan.ranges.iter().filter(|r| r.is_some()).count() > 330,
            "{}: too few returns",
            f.id
        );
    }
}

#[test]
fn detections_are_perfect_except_the_misrecognized_frame() {
    let s = store();
    let vis = ExactVisibility::new(&Scene::from_footprints(&s.footprints).unwrap());
    let rays = RigRays::from(&s.rig);
    let labels = s.footprints.label_table();
    let mut erroneous = vec![];
    for f in &s.frames {
        let perfect = simulate_detections(&vis, &rays, &labels, f.pose);
        assert!(
            perfect.cameras.iter().any(|c| !c.is_empty()),
            "{} sees nothing",
            f.id
        );
        if perfect != f.detections {
            erroneous.push(f.id.clone());
        }
    }
    assert_eq!(erroneous, vec![MISRECOGNIZED_FRAME]);
    // frame-01: the front camera sees the gum face and reports snack.
    let f = s.frame(MISRECOGNIZED_FRAME).unwrap();
    let perfect = simulate_detections(&vis, &rays, &labels, f.pose);
    assert!(perfect.cameras[0].contains(&"gum".to_string()));
    assert!(!f.detections.cameras[0].contains(&"gum".to_string()));
    assert!(f.detections.cameras[0].contains(&"snack".to_string()));
    assert_eq!(perfect.cameras[1..], f.detections.cameras[1..]);
}

#[test]
fn scan_one_metre_from_the_back_wall() {
    let s = store();
    let g = &s.occupancy;
    // Facing north, 1 m below the inner face of the back wall (y = 7), clear of the furniture.
    let pose = Pose2::new(7.9, 6.0, FRAC_PI_2);
    assert_eq!(cell_value(g, [pose.x, pose.y]), Some(0));
    let ahead = 180; // angle_min = −π, 1° steps: beam 180 looks along the heading
    let exact = cast_grid_ray(g, [pose.x, pose.y], FRAC_PI_2, 12.0).unwrap();
    assert!((exact - 1.0).abs() < 1e-9, "{exact}");

    let cfg = LidarConfig::default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let clean = simulate_scan(g, pose, &cfg.noiseless(), &mut rng);
    assert!(clean.beam_angle(ahead).abs() < 1e-12);
    assert!(
        (clean.ranges[ahead].unwrap() - 1.0).abs() < 1e-4,
        "{:?}",
        clean.ranges[ahead]
    );
    // Behind (beam 0 at −π): the gondola 3 north face at y = 5.7, 0.3 m away.
    assert!(
        (clean.ranges[0].unwrap() - 0.3).abs() < 1e-4,
        "{:?}",
        clean.ranges[0]
    );
    assert!(
        clean.ranges.iter().all(Option::is_some),
        "a closed room returns every beam"
    );

    let noisy = simulate_scan(g, pose, &cfg, &mut rng);
    let r = noisy.ranges[ahead].expect("this seed does not drop beam 180");
    assert!((r - 1.0).abs() < 0.05, "{r}");
}

#[test]
fn write_then_load_round_trips() {
    let s = store();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("demo-store");
    demo_store::write(&s, &dir).unwrap();

    let loaded = MapDir::load(&dir).unwrap();
    assert_eq!(loaded.footprints, s.footprints);
    assert!(loaded.rig_from_file);
    assert_eq!(loaded.rig, s.rig);
    let grid = loaded.occupancy.expect("map.yaml written");
    assert_eq!(
        (grid.width, grid.height, grid.resolution_m),
        (s.occupancy.width, s.occupancy.height, 0.05)
    );
    assert_eq!(grid.origin, s.occupancy.origin);
    assert_eq!(grid.cells, s.occupancy.cells);

    for f in &s.frames {
        let fdir = dir.join("frames").join(&f.id);
        assert_eq!(
            Detections::load(&fdir.join("detections.json")).unwrap(),
            f.detections
        );
        assert_eq!(Scan::load(&fdir.join("scan.json")).unwrap(), f.scan);
        let pose: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(fdir.join("pose.json")).unwrap())
                .unwrap();
        assert_eq!(
            pose,
            serde_json::json!({"x": f.pose.x, "y": f.pose.y, "theta": f.pose.theta})
        );
    }

    // Writing again over the same directory works (atomic replacement).
    demo_store::regenerate(&dir, &DemoStoreParams::default()).unwrap();
    assert_eq!(MapDir::load(&dir).unwrap().footprints, s.footprints);
}

#[test]
fn other_resolutions_keep_the_map_consistent() {
    let s = demo_store::generate(&DemoStoreParams {
        resolution_m: 0.1,
        ..Default::default()
    });
    let g = &s.occupancy;
    assert_eq!((g.width, g.height), (113, 83));
    let free = s.free_area_m2();
    assert!((40.0..=80.0).contains(&free), "{free}");
    for row in 0..g.height {
        for col in 0..g.width {
            if g.cells[g.index(col, row)] == 0 {
                assert!(!s.footprints.contains(g.cell_center(col, row)));
            }
        }
    }
}

#[test]
fn invalid_parameters_are_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let bad = DemoStoreParams {
        resolution_m: 0.0,
        ..Default::default()
    };
    let e = demo_store::regenerate(tmp.path(), &bad).unwrap_err();
    assert!(e.to_string().contains("resolution_m"), "{e}");
    assert!(
        std::fs::read_dir(tmp.path()).unwrap().next().is_none(),
        "nothing written"
    );
}

/// Regenerate the bundled `maps/demo-store/`:
/// `cargo test --test demo_store -- --ignored write_bundled_demo_store`.
#[test]
#[ignore = "writes maps/demo-store in the source tree"]
fn write_bundled_demo_store() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("maps")
        .join("demo-store");
    demo_store::regenerate(&dir, &DemoStoreParams::default()).unwrap();
    MapDir::load(&dir).unwrap();
}
