//! The global search at a supermarket's size (issue 34, item 2): one fused and one scan
//! query on a held-out supermarket frame (layout 11, frame 170: the scan's sampled answer
//! is a twin aisle 5.3 m off) under each `--search`, and the same on the demo store, so
//! docs/benchmarks.md can set what branch and bound costs against the floor it covers.
//! Before criterion's runs it prints each search's answer error and, for branch and bound,
//! its roots, expanded nodes and scored lattice poses.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;
use vlgloc::dataset::format::Dataset;
use vlgloc::dataset::from_sim::{SimParams, simulate};
use vlgloc::geometry::Pose2;
use vlgloc::likelihood::Objective;
use vlgloc::localizer::{self, PrepareOptions, PreparedMap, Query, Search};
use vlgloc::map::MapDir;
use vlgloc::observation::{Detections, SampleFrame, Scan};
use vlgloc::sim::world::Env;

const SEARCHES: [Search; 3] = [Search::Sampled, Search::Basins, Search::BranchAndBound];

struct Case {
    name: &'static str,
    map: MapDir,
    prepared: PreparedMap,
    /// The frame's labels (without extents, as the paper's VS reads them) and scan.
    detections: Option<Detections>,
    scan: Option<Scan>,
    truth: Option<Pose2>,
    seed: u64,
    area_m2: f64,
}

fn supermarket(dir: &Path) -> Case {
    let mut params = SimParams::new(Env::Supermarket, 11, 200);
    params.layout_seed = Some(11);
    simulate(&params, dir, None).unwrap();
    let ds = Dataset::load(dir).unwrap();
    let map = MapDir::load(&dir.join("map")).unwrap();
    let mut options = PrepareOptions::default();
    options.table.cell_m = 0.29;
    let prepared = PreparedMap::new(&map, &options).unwrap();
    let f = &ds.frames[170];
    Case {
        name: "supermarket",
        detections: f.detections.as_ref().map(Detections::without_extents),
        scan: f.scan.clone(),
        truth: f.ground_truth,
        seed: 170,
        area_m2: prepared.space.area_m2(),
        map,
        prepared,
    }
}

fn demo() -> Case {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/demo-store");
    let map = MapDir::load(&dir).unwrap();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    let mut frames: Vec<_> = std::fs::read_dir(dir.join("frames"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    frames.sort();
    let f = SampleFrame::load(&frames[0]).unwrap();
    Case {
        name: "demo_store",
        detections: f.detections.as_ref().map(Detections::without_extents),
        scan: f.scan,
        truth: f.ground_truth,
        seed: 0,
        area_m2: prepared.space.area_m2(),
        map,
        prepared,
    }
}

fn query(case: &Case, objective: Objective, search: Search) -> Query {
    Query {
        detections: case.detections.clone(),
        scan: case.scan.clone(),
        objective: Some(objective),
        hypotheses: 1_000_000,
        seed: case.seed,
        heatmap_cell_m: None,
        search,
        ..Default::default()
    }
}

fn search(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let cases = [demo(), supermarket(dir.path())];
    let mut g = c.benchmark_group("search");
    g.sample_size(10).measurement_time(Duration::from_secs(15));
    for case in &cases {
        for objective in [Objective::Fused, Objective::Scan] {
            for s in SEARCHES {
                let q = query(case, objective, s);
                let run = || localizer::localize(&case.map.footprints, &case.prepared, &q).unwrap();
                let probe = run();
                let error = case.truth.map(|t| probe.pose().translation_error_m(&t));
                eprintln!(
                    "{} ({:.0} m² free) {objective} {s}: error {error:.2?} m, ambiguous {}, branch and bound {:?}",
                    case.name,
                    case.area_m2,
                    probe.ambiguous(),
                    probe.branch_bound
                );
                let id = BenchmarkId::new(format!("{}_{objective}", case.name), s);
                g.bench_function(id, |b| b.iter(|| black_box(run())));
            }
        }
    }
    g.finish();
}

criterion_group!(benches, search);
criterion_main!(benches);
