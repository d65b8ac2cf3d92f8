//! The supermarket world (`vlgloc sim --env supermarket`): its size, its taxonomy and how
//! categories recur, its unlabeled pillars, its determinism per layout seed, a map that
//! loads and checks, and a drive with odometry through it.

use std::collections::BTreeSet;
use vlgloc_core::geometry::Aabb;
use vlgloc_core::map::MapDir;
use vlgloc_core::map::check::check_map;
use vlgloc_sim::dataset::format::Dataset;
use vlgloc_sim::dataset::from_sim::{SimParams, simulate};
use vlgloc_sim::sim::world::supermarket::{CHECKOUTS, END_CAP_LABEL};
use vlgloc_sim::sim::world::{AnnotationNoise, Env, TrueWorld, annotate, generate_with_layout};

fn world(seed: u64) -> TrueWorld {
    generate_with_layout(Env::Supermarket, seed)
}

/// The centres of the parts labeled `label`.
fn centres(w: &TrueWorld, label: &str) -> Vec<[f64; 2]> {
    w.objects
        .iter()
        .flat_map(|o| &o.parts)
        .filter(|p| p.label.as_deref() == Some(label))
        .map(|p| {
            let b = Aabb::of_points(&p.ring);
            [0.5 * (b.min[0] + b.max[0]), 0.5 * (b.min[1] + b.max[1])]
        })
        .collect()
}

/// Groups of points closer than `gap_m` to one another (single linkage).
fn places(points: &[[f64; 2]], gap_m: f64) -> usize {
    let mut group: Vec<usize> = (0..points.len()).collect();
    let find = |g: &Vec<usize>, mut i: usize| {
        while g[i] != i {
            i = g[i];
        }
        i
    };
    for i in 0..points.len() {
        for j in 0..i {
            let d = (points[i][0] - points[j][0]).hypot(points[i][1] - points[j][1]);
            if d < gap_m {
                let (a, b) = (find(&group, i), find(&group, j));
                group[a] = b;
            }
        }
    }
    (0..points.len())
        .map(|i| find(&group, i))
        .collect::<BTreeSet<_>>()
        .len()
}

#[test]
fn the_supermarket_is_large_and_labeled_like_a_store() {
    assert!(!Env::PAPER.contains(&Env::Supermarket));
    assert_eq!(Env::from_name("supermarket"), Some(Env::Supermarket));
    let w = world(Env::Supermarket.default_layout_seed());
    let free = w.free_area_m2();
    assert!(free >= 7_500.0, "free area {free:.0} m²");
    let labels = w.labels();
    assert!(labels.len() >= 100, "{} labels", labels.len());
    let truth = w.true_footprints().footprints.len();
    assert!(truth >= 500, "{truth} true footprints");
    let map = annotate(&w, &AnnotationNoise::default(), 0);
    assert!(
        map.footprints.len() >= 500,
        "{} footprints",
        map.footprints.len()
    );

    // Drinks in three places, end caps all `promotion`, twelve identical checkouts.
    assert!(places(&centres(&w, "drinks"), 10.0) >= 3);
    let gondolas: Vec<_> = w.objects.iter().filter(|o| o.kind == "gondola").collect();
    assert!(gondolas.len() >= 20, "{} gondolas", gondolas.len());
    for g in &gondolas {
        let caps = &g.parts[g.parts.len() - 2..];
        assert!(
            caps.iter()
                .all(|p| p.label.as_deref() == Some(END_CAP_LABEL)),
            "{}",
            g.id
        );
    }
    assert_eq!(centres(&w, END_CAP_LABEL).len(), 2 * gondolas.len());
    let checkouts: Vec<_> = w.objects.iter().filter(|o| o.kind == "checkout").collect();
    assert_eq!(checkouts.len(), CHECKOUTS);
    assert_eq!(CHECKOUTS, 12);
    let size = |o: &&vlgloc_sim::sim::world::WorldObject| {
        let b = Aabb::of_points(&o.parts[0].ring);
        (
            (b.width() * 1e6).round() as i64,
            (b.height() * 1e6).round() as i64,
        )
    };
    assert!(checkouts.iter().all(|o| size(o) == size(&checkouts[0])));
    assert!(
        checkouts
            .iter()
            .all(|o| o.parts.len() == 1 && o.parts[0].label.as_deref() == Some("checkout"))
    );
    // Aisles alike: some labels recur on faces of several aisles.
    let recurring = labels
        .iter()
        .filter(|l| places(&centres(&w, l), 6.0) >= 2)
        .count();
    assert!(recurring >= 20, "{recurring} labels in two places or more");

    // Pillars: there, and never labeled.
    let pillars: Vec<_> = w.objects.iter().filter(|o| o.kind == "pillar").collect();
    assert!(pillars.len() >= 10, "{} pillars", pillars.len());
    assert!(
        pillars
            .iter()
            .flat_map(|o| &o.parts)
            .all(|p| p.label.is_none())
    );
    // Produce islands, some identical; perimeter counters for dairy, frozen, meat.
    assert!(centres(&w, "fruit").len() >= 3);
    for l in ["milk", "ice cream", "meat counter", "service desk"] {
        assert!(!centres(&w, l).is_empty(), "{l}");
    }
}

#[test]
fn the_layout_seed_varies_the_supermarket_and_fixes_it() {
    let a = world(3);
    assert_eq!(a, world(3));
    let b = world(4);
    assert_ne!(a, b);
    // The same store, otherwise: the labels and the number of objects stay.
    assert_eq!(a.labels(), b.labels());
    assert_eq!(a.objects.len(), b.objects.len());
    assert_eq!(a.env, Env::Supermarket);
    assert_eq!((a.layout_seed, b.layout_seed), (3, 4));
}

#[test]
fn a_drive_through_the_supermarket_has_odometry_and_a_map_that_checks() {
    let tmp = tempfile::tempdir().unwrap();
    let s = simulate(&SimParams::new(Env::Supermarket, 1, 12), tmp.path(), None).unwrap();
    assert_eq!((s.env, s.frames), (Env::Supermarket, 12));
    assert!(s.free_area_m2 >= 7_500.0, "{}", s.free_area_m2);
    assert!(s.labels >= 100 && s.footprints >= 500, "{s:?}");
    assert!(s.trajectory_length_m > 3.0, "{s:?}");

    let ds = Dataset::load(tmp.path()).unwrap();
    for f in &ds.frames {
        assert!(f.odometry.is_some() && f.ground_truth.is_some() && f.scan.is_some());
        assert!(f.detections.is_some());
    }
    // Odometry follows the drive: the distance it integrates is within 10 % of the true one.
    let dist =
        |p: &dyn Fn(&vlgloc_sim::dataset::format::FrameRecord) -> vlgloc_core::geometry::Pose2| {
            ds.frames
                .windows(2)
                .map(|w| p(&w[0]).distance_m(&p(&w[1])))
                .sum::<f64>()
        };
    let (truth, odom) = (
        dist(&|f| f.ground_truth.unwrap()),
        dist(&|f| f.odometry.unwrap()),
    );
    assert!(
        (odom - truth).abs() <= 0.1 * truth,
        "odometry {odom:.2} m, truth {truth:.2} m"
    );
    // Cameras see labels along the drive.
    let seen = ds
        .frames
        .iter()
        .filter(|f| {
            f.visible
                .as_ref()
                .is_some_and(|v| v.iter().any(|c| !c.is_empty()))
        })
        .count();
    assert!(
        seen >= ds.frames.len() / 2,
        "{seen} frames with labels seen"
    );

    // The map loads and checks, and no two parts of one gondola overlap after annotation.
    let map = MapDir::load(&tmp.path().join("map")).unwrap();
    let report = check_map(&map);
    assert_eq!(report.footprints, s.footprints);
    let same_gondola = report
        .warnings
        .iter()
        .filter(|w| w.contains("overlaps"))
        .filter(|w| {
            let ids: Vec<&str> = w.split('"').skip(1).step_by(4).collect();
            ids.len() == 2
                && ids[0].starts_with("gondola")
                && ids[0].rsplit_once('-').map(|x| x.0) == ids[1].rsplit_once('-').map(|x| x.0)
        })
        .collect::<Vec<_>>();
    assert!(same_gondola.is_empty(), "{same_gondola:#?}");
}
