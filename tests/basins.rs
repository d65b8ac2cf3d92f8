//! The map-wide basins (`--search basins`, `mcl::basins`): on a supermarket, an answer in
//! the wrong aisle is not reported as sure.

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
#[test]
fn a_wrong_aisle_found_by_the_basins_is_not_reported_as_sure() {
    let dir = tempfile::tempdir().unwrap();
    let mut params = SimParams::new(Env::Supermarket, 11, 200);
    params.layout_seed = Some(11);
    simulate(&params, dir.path(), None).unwrap();
    let ds = Dataset::load(dir.path()).unwrap();
    let map = MapDir::load(&Path::new(dir.path()).join("map")).unwrap();
    let mut options = PrepareOptions::default();
    options.table.cell_m = 0.29;
    let prepared = PreparedMap::new(&map, &options).unwrap();
    let f = &ds.frames[129];
    let truth = f.ground_truth.unwrap();
    let answer = |search: Search| {
        let q = Query {
            detections: f.detections.clone(),
            scan: f.scan.clone(),
            objective: Some(Objective::Fused),
            hypotheses: 1_000_000,
            seed: 129,
            heatmap_cell_m: None,
            search,
            ..Default::default()
        };
        localizer::localize(&map.footprints, &prepared, &q).unwrap()
    };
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
