//! The map-wide basins (`--search basins`, `mcl::basins`) and branch and bound over the
//! pose lattice (`--search branch-and-bound`, `mcl::branch_bound`): on a supermarket, an
//! answer in the wrong aisle is not reported as sure, and the lattice finds the right aisle
//! that no sample came near.

use std::path::Path;
use vlgloc::dataset::format::Dataset;
use vlgloc::dataset::from_sim::{SimParams, simulate};
use vlgloc::likelihood::Objective;
use vlgloc::localizer::{self, PrepareOptions, PreparedMap, Query, Search};
use vlgloc::map::MapDir;
use vlgloc::sim::world::Env;

/// Frame 129 of layout 11 (seed 11, 200 frames, 10⁶ hypotheses seeded 129): the sampled
/// search answers 5.3 m away in a twin aisle with `ambiguous: false`
/// (before the basins, every search was this one; docs/benchmarks.md).
/// Layout 11 of the supermarket (seed 11, 200 frames), prepared as `eval-all` prepares it.
fn held_out() -> (tempfile::TempDir, Dataset, MapDir, PreparedMap) {
    let dir = tempfile::tempdir().unwrap();
    let mut params = SimParams::new(Env::Supermarket, 11, 200);
    params.layout_seed = Some(11);
    simulate(&params, dir.path(), None).unwrap();
    let ds = Dataset::load(dir.path()).unwrap();
    let map = MapDir::load(&Path::new(dir.path()).join("map")).unwrap();
    let mut options = PrepareOptions::default();
    options.table.cell_m = 0.29;
    let prepared = PreparedMap::new(&map, &options).unwrap();
    (dir, ds, map, prepared)
}

/// Frame `index` of `ds` localized under `objective` and `search`, with 10⁶ hypotheses
/// seeded by the frame's index (as `vlgloc eval` seeds them).
fn localize_frame(
    (ds, map, prepared): (&Dataset, &MapDir, &PreparedMap),
    index: usize,
    objective: Objective,
    search: Search,
) -> localizer::Localization {
    let f = &ds.frames[index];
    let q = Query {
        detections: (objective != Objective::Scan)
            .then(|| f.detections.clone())
            .flatten(),
        scan: f.scan.clone(),
        objective: Some(objective),
        hypotheses: 1_000_000,
        seed: index as u64,
        heatmap_cell_m: None,
        search,
        ..Default::default()
    };
    localizer::localize(&map.footprints, prepared, &q).unwrap()
}

#[test]
fn a_wrong_aisle_found_by_the_basins_is_not_reported_as_sure() {
    let (_dir, ds, map, prepared) = held_out();
    let truth = ds.frames[129].ground_truth.unwrap();
    let answer = |search| localize_frame((&ds, &map, &prepared), 129, Objective::Fused, search);
    let sampled = answer(Search::Sampled);
    let e = sampled.pose().translation_error_m(&truth);
    assert!(
        e > 0.5 && !sampled.ambiguous(),
        "the case this test is about: sampled answers {e:.2} m off, ambiguous {}",
        sampled.ambiguous()
    );
    assert_eq!(sampled.search, Search::Sampled);
    let basins = answer(Search::Basins);
    assert_eq!(basins.search, Search::Basins);
    let e = basins.pose().translation_error_m(&truth);
    assert!(
        e <= 0.5 || basins.ambiguous(),
        "basins: {e:.2} m off and not ambiguous"
    );
    // The basins add competitors: more modes than the sampled search's.
    assert!(basins.estimate.mode_count > sampled.estimate.mode_count);
}

/// Frame 170 of the same layout, scan only (10⁶ hypotheses seeded 170): the truth's scan
/// log-likelihood is 8 nats above the sampled answer's 5.3 m away, but no sample came near
/// its peak, so the sampled search and the samples' basins answer the twin, sure of it.
#[test]
fn branch_and_bound_finds_the_aisle_no_sample_came_near() {
    let (_dir, ds, map, prepared) = held_out();
    let truth = ds.frames[170].ground_truth.unwrap();
    let answer = |search| localize_frame((&ds, &map, &prepared), 170, Objective::Scan, search);
    for search in [Search::Sampled, Search::Basins] {
        let a = answer(search);
        let e = a.pose().translation_error_m(&truth);
        assert!(
            e > 0.5 && !a.ambiguous(),
            "the case this test is about: {search} answers {e:.2} m off, ambiguous {}",
            a.ambiguous()
        );
    }
    let before = prepared.memory_bytes();
    let lattice = answer(Search::BranchAndBound);
    // The pooled tables it keeps (6 byte tables of the 2,432 × 1,712 grid, ~27 MB) count
    // in what a cache of prepared maps holds.
    assert!(prepared.memory_bytes() > before + 20_000_000);
    assert_eq!(lattice.search, Search::BranchAndBound);
    let e = lattice.pose().translation_error_m(&truth);
    assert!(e <= 0.1, "branch and bound: {e:.2} m off");
    let stats = lattice.branch_bound.as_ref().expect("the search's stats");
    assert!(stats.roots > 0 && stats.leaves > 0, "{stats:?}");
}
