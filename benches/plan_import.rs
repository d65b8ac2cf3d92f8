//! Issue 36, item 2: a store plan of 500 fixtures imported in ≤ 5 s. 500 two-faced gondolas
//! of 12 m, 4 segments per face (4,000 footprints, ~56 kB of CSV): parsed, and imported into
//! a map directory (validated as a save is, checked against the grid, saved as a new
//! version), as `vlgloc import plan` and `POST /api/maps/{name}/plan` do.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use vlgloc::limits::Limits;
use vlgloc::map::plan::{PlanOptions, import_plan, parse_plan};
use vlgloc::map::versions::{BasedOn, SavePolicy};

#[path = "../tests/common/plans.rs"]
mod plans;
use plans::gondolas;

fn import(c: &mut Criterion) {
    let limits = Limits::default();
    let plans = [gondolas(500, " a"), gondolas(500, " b")];
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("store");
    std::fs::create_dir(&dir).unwrap();
    let run = |text: &str, dir: &Path, dry_run: bool| {
        let plan = parse_plan(text.as_bytes(), "plan.csv", &limits).unwrap();
        let options = PlanOptions {
            merge: false,
            dry_run,
        };
        import_plan(dir, &plan, options, &BasedOn::Any, &limits, SavePolicy::Any).unwrap()
    };
    run(&plans[0], &dir, false);
    let mut g = c.benchmark_group("plan_import");
    g.sample_size(10);
    g.bench_function("parse/500_fixtures", |b| {
        b.iter(|| black_box(parse_plan(plans[0].as_bytes(), "plan.csv", &limits).unwrap()))
    });
    g.bench_function("dry_run/500_fixtures", |b| {
        b.iter(|| black_box(run(&plans[1], &dir, true)))
    });
    let mut k = 0;
    g.bench_function("import/500_fixtures", |b| {
        b.iter(|| {
            k += 1;
            black_box(run(&plans[k % 2], &dir, false))
        })
    });
    g.finish();
}

criterion_group!(benches, import);
criterion_main!(benches);
