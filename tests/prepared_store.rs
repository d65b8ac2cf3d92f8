//! The prepared-map cache on disk (`localizer::prepared_store`): what it reads back is what a
//! build gives, bit for bit; a relabel reads the same file; a change of geometry, rig or
//! options misses; a damaged file is rebuilt with a warning; the CLI reports the hit.

mod common;

use std::process::Command;
use vlgloc::localizer::{PrepareOptions, PreparedMap, PreparedStore, Query, localize};
use vlgloc::map::MapDir;
use vlgloc::observation::Detections;

fn detections(frame: &str) -> Detections {
    let dir = common::demo_store_dir().join("frames").join(frame);
    Detections::load(&dir.join("detections.json")).unwrap()
}

fn store() -> (tempfile::TempDir, PreparedStore) {
    let d = tempfile::tempdir().unwrap();
    let s = PreparedStore::new(d.path().join("prepared"));
    (d, s)
}

/// The answer without its timings, and the heatmap's bits.
fn answer(map: &MapDir, p: &PreparedMap) -> (String, Vec<u64>) {
    let q = Query {
        detections: Some(detections("frame-02")),
        hypotheses: 100_000,
        ..Default::default()
    };
    let r = localize(&map.footprints, p, &q).unwrap();
    let mut v = serde_json::to_value(&r).unwrap();
    v.as_object_mut().unwrap().remove("timings");
    let heat = r
        .heatmap
        .map(|h| h.values.iter().map(|x| x.to_bits()).collect());
    (v.to_string(), heat.unwrap_or_default())
}

#[test]
fn a_loaded_map_equals_a_fresh_one_bit_for_bit() {
    let map = common::demo_store();
    let (_d, store) = store();
    let options = PrepareOptions::default();
    let fresh = PreparedMap::new(&map, &options).unwrap();
    let (built, first) = store.prepare(&map, &options, &[]).unwrap();
    assert!(!first.hit && first.warnings.is_empty(), "{first:?}");
    assert!(first.file_bytes.unwrap() > 1000, "{first:?}");
    let (loaded, second) = store.prepare(&map, &options, &[]).unwrap();
    assert!(second.hit && second.warnings.is_empty(), "{second:?}");
    assert_eq!(second.file_bytes, first.file_bytes);
    for p in [&built, &loaded] {
        assert!(
            p.table
                .as_ref()
                .unwrap()
                .identical(fresh.table.as_ref().unwrap())
        );
        assert!(p.space.identical(&fresh.space));
        assert_eq!(p.memory_bytes(), fresh.memory_bytes());
        assert_eq!(p.occluded.is_some(), fresh.occluded.is_some());
    }
    assert_eq!(
        loaded.field.as_ref().unwrap().distances_m(),
        fresh.field.as_ref().unwrap().distances_m()
    );
    assert_eq!(answer(&map, &loaded), answer(&map, &fresh));
}

#[test]
fn walls_and_removed_footprints_round_trip_too() {
    let map = common::demo_store();
    let (_d, store) = store();
    let options = PrepareOptions {
        walls: Some(Default::default()),
        ..Default::default()
    };
    let removed = [vlgloc::map::FootprintIndex(0)];
    let fresh = PreparedMap::with_removed(&map, &options, &removed).unwrap();
    store.prepare(&map, &options, &removed).unwrap();
    let (loaded, r) = store.prepare(&map, &options, &removed).unwrap();
    assert!(r.hit, "{r:?}");
    assert!(
        loaded
            .table
            .as_ref()
            .unwrap()
            .identical(fresh.table.as_ref().unwrap())
    );
    assert_eq!(loaded.removed, fresh.removed);
    // The full map is another file.
    let (_, full) = store.prepare(&map, &options, &[]).unwrap();
    assert!(!full.hit && full.path != r.path, "{full:?}");
}

#[test]
fn a_relabel_reads_the_same_file_and_changes_miss() {
    let map = common::demo_store();
    let (_d, store) = store();
    let options = PrepareOptions::default();
    let (_, first) = store.prepare(&map, &options, &[]).unwrap();
    let mut relabeled = map.clone();
    relabeled.footprints.footprints[0].label = "mint".into();
    let (_, r) = store.prepare(&relabeled, &options, &[]).unwrap();
    assert!(r.hit && r.path == first.path, "a relabel rebuilt: {r:?}");

    let mut moved = map.clone();
    let ring = &mut moved.footprints.footprints[0].polygons[0].exterior;
    ring[0][0] += 0.01;
    let mut rig = map.clone();
    rig.rig.cameras[0].max_range_m += 1.0;
    let other_options = PrepareOptions {
        max_occ_dist_m: options.max_occ_dist_m + 0.5,
        ..Default::default()
    };
    for (what, m, o) in [
        ("geometry", &moved, &options),
        ("rig", &rig, &options),
        ("options", &map, &other_options),
    ] {
        let (loaded, r) = store.load(m, o, &[]);
        assert!(loaded.is_none() && !r.hit, "a {what} change hit the cache");
    }
}

#[test]
fn a_damaged_file_is_rebuilt_with_a_warning() {
    let map = common::demo_store();
    let (_d, store) = store();
    let options = PrepareOptions::default();
    let fresh = PreparedMap::new(&map, &options).unwrap();
    let (_, first) = store.prepare(&map, &options, &[]).unwrap();
    let good = std::fs::read(&first.path).unwrap();
    let mut flipped = good.clone();
    let middle = flipped.len() / 2;
    flipped[middle] ^= 0x10;
    for (what, bytes) in [
        ("truncated", good[..good.len() - 100].to_vec()),
        ("flipped", flipped),
        ("empty", vec![]),
        ("foreign", b"not a prepared map at all".to_vec()),
    ] {
        std::fs::write(&first.path, &bytes).unwrap();
        let (p, r) = store.prepare(&map, &options, &[]).unwrap();
        assert!(!r.hit, "{what}: {r:?}");
        assert!(
            r.warnings.iter().any(|w| w.contains("damaged")),
            "{what}: {r:?}"
        );
        assert!(
            p.table
                .as_ref()
                .unwrap()
                .identical(fresh.table.as_ref().unwrap())
        );
        // Rewritten: the next one reads it.
        assert_eq!(std::fs::read(&first.path).unwrap(), good, "{what}");
        let (_, again) = store.prepare(&map, &options, &[]).unwrap();
        assert!(again.hit && again.warnings.is_empty(), "{what}: {again:?}");
    }
}

#[test]
fn check_map_reports_the_cache_hit_on_its_second_run() {
    let d = tempfile::tempdir().unwrap();
    let run = || {
        let o = Command::new(env!("CARGO_BIN_EXE_vlgloc"))
            .args(["check-map", common::demo_store_dir().to_str().unwrap()])
            .arg("--prepared-cache")
            .arg(d.path())
            .env_remove("VLGLOC_NO_CACHE")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let first = run();
    assert!(
        first.contains("prepared geometry: ") && first.contains(", built in "),
        "{first}"
    );
    assert!(first.contains("on disk: "), "{first}");
    let second = run();
    assert!(second.contains("read from the cache"), "{second}");
    // VLGLOC_NO_CACHE=1 (tests/all.sh) keeps it off the disk.
    let o = Command::new(env!("CARGO_BIN_EXE_vlgloc"))
        .args(["check-map", common::demo_store_dir().to_str().unwrap()])
        .env("VLGLOC_NO_CACHE", "1")
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("built (no cache)"), "{out}");
}
