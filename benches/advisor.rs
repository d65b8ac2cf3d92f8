//! Speed targets of the map advisor (issue 15): the demo store's localizability recomputed
//! after a relabel in ≤ 2 s (the signatures — the rays — are reused), with perfect detections
//! and under a confusion model; building the signatures once per geometry; and a 100 m ×
//! 100 m supermarket's whole advice in ≤ 60 s (its map preparation is `engine`'s
//! `prepare_map/supermarket_100m`, printed here once).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};
use vlgloc::advisor::{ConfusionModel, FootprintSignatures, GridOptions, LabelState, assess};
use vlgloc::localizer::{PrepareOptions, PreparedMap, VisibilityBackend};
use vlgloc::map::MapDir;
use vlgloc::sim::sensors::recognizer::PerceptionModel;
use vlgloc::sim::world::Env;

fn demo(c: &mut Criterion) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/demo-store");
    let map = MapDir::load(&dir).unwrap();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    let vis = prepared.visibility(VisibilityBackend::Fast);
    let options = GridOptions::default();
    let sigs = FootprintSignatures::build(&prepared, vis, &options, &[]).unwrap();
    // Two labelings: as shipped, and the second drink fridge relabeled.
    let as_is = LabelState::of_map(&map.footprints, &[]).unwrap();
    let mut relabeled = as_is.clone();
    let k = relabeled.labels.iter().rposition(|l| l == "drink").unwrap();
    relabeled.labels[k] = "beer".into();
    let model = ConfusionModel::from_perception(
        &PerceptionModel::for_env(Env::Retail),
        None,
        &map.footprints.labels(),
    );
    let a = assess(&sigs, &as_is, None, 1).unwrap();
    let m = assess(&sigs, &as_is, Some(&model), 32).unwrap();
    eprintln!(
        "demo store: {} grid poses ({} m × {} headings), population {}, {} footprint signatures built in {:.0} ms; {} label groups, {} label signatures; with the retail perception model, 32 draws per pose: {} distinct draws",
        sigs.grid.len(),
        sigs.grid.step_m,
        sigs.grid.headings.len(),
        sigs.population,
        sigs.len(),
        sigs.build_ms,
        a.groups,
        a.queries,
        m.draws
    );
    let mut g = c.benchmark_group("advisor");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    let mut flip = false;
    g.bench_function("relabel_recompute/demo_store", |b| {
        b.iter(|| {
            flip = !flip;
            let state = if flip { &relabeled } else { &as_is };
            black_box(assess(&sigs, state, None, 1).unwrap())
        })
    });
    g.bench_function("relabel_recompute_with_model/demo_store", |b| {
        b.iter(|| {
            flip = !flip;
            let state = if flip { &relabeled } else { &as_is };
            black_box(assess(&sigs, state, Some(&model), 32).unwrap())
        })
    });
    g.bench_function("signatures/demo_store", |b| {
        b.iter(|| black_box(FootprintSignatures::build(&prepared, vis, &options, &[]).unwrap()))
    });
    g.finish();
}

fn supermarket(c: &mut Criterion) {
    let market = vlgloc::sim::supermarket::generate(&Default::default());
    let t = Instant::now();
    let prepared = PreparedMap::new(&market, &PrepareOptions::default()).unwrap();
    let prepare_s = t.elapsed().as_secs_f64();
    let vis = prepared.visibility(VisibilityBackend::Fast);
    let options = GridOptions::default();
    let state = LabelState::of_map(&market.footprints, &[]).unwrap();
    let t = Instant::now();
    let sigs = FootprintSignatures::build(&prepared, vis, &options, &[]).unwrap();
    let sigs_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let a = assess(&sigs, &state, None, 1).unwrap();
    let assess_s = t.elapsed().as_secs_f64();
    eprintln!(
        "supermarket 100 m × 100 m: {:.0} m² free, {} footprints, {} labels; prepared in {prepare_s:.1} s; {} grid poses ({} m × {} headings), population {}, {} signatures in {sigs_s:.1} s; assessed in {assess_s:.2} s ({} label groups, {} label signatures): coverage {:.0}%, mean expected error {:.2} m",
        prepared.space.area_m2(),
        market.footprints.footprints.len(),
        market.footprints.labels().len(),
        sigs.grid.len(),
        sigs.grid.step_m,
        sigs.grid.headings.len(),
        sigs.population,
        sigs.len(),
        a.groups,
        a.queries,
        100.0 * a.grid.coverage,
        a.grid.mean_expected_error_m
    );
    // The whole advice with its suggestions (every candidate reassessed), timed once.
    let t = Instant::now();
    let advice = vlgloc::advisor::advise(
        &market.footprints,
        &sigs,
        None,
        &vlgloc::advisor::AdviseOptions::default(),
        &vlgloc::limits::Cancel::never(),
    )
    .unwrap();
    eprintln!(
        "supermarket whole advice (perfect detections): {:.1} s after the signatures, {} candidates, {} suggestions",
        t.elapsed().as_secs_f64(),
        advice.stats.candidates,
        advice.suggestions.len()
    );
    let mut g = c.benchmark_group("advisor");
    g.sample_size(10).measurement_time(Duration::from_secs(60));
    g.bench_function("signatures_and_assess/supermarket_100m", |b| {
        b.iter(|| {
            let sigs = FootprintSignatures::build(&prepared, vis, &options, &[]).unwrap();
            black_box(assess(&sigs, &state, None, 1).unwrap())
        })
    });
    g.finish();
}

criterion_group!(benches, demo, supermarket);
criterion_main!(benches);
