//! Speed targets of the engine on this machine (docs/benchmarks.md):
//! vision scores for 1,000,000 hypotheses on the fast path (≤ 50 ms) and its ratio to exact
//! casting; scan log-likelihood, 60 beams × 1,000,000 hypotheses (≤ 300 ms); a whole
//! localization, fused (bounded and exhaustive) against vision-only (fused ≤ 1.5× vision);
//! map preprocessing of the demo store (≤ 2 s) and of a 100 m × 100 m supermarket (≤ 60 s,
//! 2 GiB); the extent likelihood on top of the set score (≤ 2× the set-only scoring).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;
use vlgloc::geometry::Pose2f;
use vlgloc::likelihood::Objective;
use vlgloc::likelihood::scan::PreparedScan;
use vlgloc::likelihood::vision::ObservationMasks;
use vlgloc::localizer::{PrepareOptions, PreparedMap, Query};
use vlgloc::map::MapDir;
use vlgloc::mcl::scoring::{consistency_scores, scan_log_likelihoods};
use vlgloc::observation::{Detections, ResolvedDetections, Scan};

const H: usize = 1_000_000;

fn demo() -> (MapDir, PreparedMap, Vec<Pose2f>) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/demo-store");
    let map = MapDir::load(&dir).expect("demo store");
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    let hyps = prepared.space.sample(H, Query::default().seed);
    (map, prepared, hyps)
}

fn frames() -> Vec<std::path::PathBuf> {
    let frames = Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/demo-store/frames");
    let mut dirs: Vec<_> = std::fs::read_dir(&frames)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    dirs.sort();
    dirs
}

fn first_frame(name: &str) -> std::path::PathBuf {
    frames()[0].join(name)
}

fn peak_rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|kb| kb.parse::<f64>().ok())
        .map(|kb| kb / 1024.0)
        .unwrap_or(f64::NAN)
}

fn vision(c: &mut Criterion) {
    let (map, prepared, hyps) = demo();
    let labels = map.footprints.label_table();
    let det = Detections::load(&first_frame("detections.json")).unwrap();
    let resolved =
        ResolvedDetections::resolve(&det, &labels, &[], prepared.rays.cameras.len()).unwrap();
    let masks = ObservationMasks::new(&resolved, &labels).unwrap();
    let table = prepared.table.as_ref().unwrap();
    let (sets, cast) = table.candidate_sets();
    eprintln!(
        "demo store table: {} cells at {:.3} m × {} bins, {:.1} MiB; {:.2} % unsure, {sets} candidate sets, {cast} entries cast exactly",
        table.filled_cells(),
        table.cell_m(),
        table.angle_bins(),
        table.memory_bytes() as f64 / (1 << 20) as f64,
        100.0 * table.unsure_fraction()
    );
    let mut g = c.benchmark_group("vision_scores");
    g.sample_size(20).measurement_time(Duration::from_secs(10));
    g.throughput(Throughput::Elements(H as u64));
    g.bench_function(BenchmarkId::new("fast_table", H), |b| {
        b.iter(|| black_box(consistency_scores(table, &prepared.rays, &masks, &hyps)))
    });
    // Exact casting is ~two orders slower: measure it on an evenly strided subset and compare
    // per hypothesis (criterion prints elements/s for both).
    let subset: Vec<Pose2f> = hyps.iter().step_by(50).copied().collect();
    g.throughput(Throughput::Elements(subset.len() as u64));
    g.bench_function(BenchmarkId::new("exact_parry2d", subset.len()), |b| {
        b.iter(|| {
            black_box(consistency_scores(
                prepared.exact.as_ref(),
                &prepared.rays,
                &masks,
                &subset,
            ))
        })
    });
    g.finish();
}

fn scan(c: &mut Criterion) {
    let (_, prepared, hyps) = demo();
    // The target is stated for 60 beams: use the first sample frame whose 60 chosen beams
    // all returned (the simulated lidar drops about 1% of beams).
    let field = prepared.field.as_ref().unwrap();
    let prepared_scan = frames()
        .iter()
        .map(|f| {
            PreparedScan::new(
                field,
                &Scan::load(&f.join("scan.json")).unwrap(),
                &Default::default(),
            )
        })
        .find(|s| s.beams_used() == 60)
        .expect("a demo frame with 60 valid chosen beams");
    let mut g = c.benchmark_group("scan_log_likelihood");
    g.sample_size(20);
    g.throughput(Throughput::Elements(H as u64));
    g.bench_function(BenchmarkId::new("60_beams", H), |b| {
        b.iter(|| black_box(scan_log_likelihoods(&prepared_scan, &hyps)))
    });
    g.finish();
}

fn localize(c: &mut Criterion) {
    let (map, prepared, _) = demo();
    let f = vlgloc::observation::SampleFrame::load(&frames()[0]).unwrap();
    let query = |objective: Objective, exhaustive: bool| Query {
        detections: f.detections.clone(),
        scan: f.scan.clone(),
        objective: Some(objective),
        hypotheses: H,
        heatmap_cell_m: None,
        exhaustive,
        ..Default::default()
    };
    let ties = Query {
        estimator: Some(vlgloc::mcl::estimate::Estimator::Ties),
        ..query(Objective::Vision, false)
    };
    let run = |q: &Query| vlgloc::localizer::localize(&map.footprints, &prepared, q).unwrap();
    let probe = run(&query(Objective::Fused, false));
    eprintln!(
        "demo store frame-01 fused: scan likelihood computed for {:?}",
        probe.bounded
    );
    let mut g = c.benchmark_group("localize");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    // The hypotheses are sampled once and kept by the prepared map (as in the server), so
    // these are the per-query costs after sampling; refinement is on in fused mode.
    // Vision with the paper's estimator (ties) and with the default (rescore); fused (argmax,
    // refined) bounded and exhaustive.
    for (name, q) in [
        ("vision_ties", ties),
        ("vision_rescore", query(Objective::Vision, false)),
        ("fused", query(Objective::Fused, false)),
        ("fused_exhaustive", query(Objective::Fused, true)),
    ] {
        g.bench_function(BenchmarkId::new(name, H), |b| b.iter(|| black_box(run(&q))));
    }
    g.finish();
}

fn preprocessing(c: &mut Criterion) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/demo-store");
    let map = MapDir::load(&dir).unwrap();
    let mut g = c.benchmark_group("prepare_map");
    g.sample_size(10);
    g.bench_function("demo_store", |b| {
        b.iter(|| black_box(PreparedMap::new(&map, &PrepareOptions::default()).unwrap()))
    });
    let market = vlgloc::sim::supermarket::generate(&Default::default());
    let before = peak_rss_mib();
    let probe = PreparedMap::new(&market, &PrepareOptions::default()).unwrap();
    let t = probe.table.as_ref().unwrap();
    let (sets, cast) = t.candidate_sets();
    eprintln!(
        "supermarket 100 m × 100 m: {} footprints, table {} cells at {:.3} m × {} bins = {:.0} MiB, {sets} candidate sets, {cast} entries cast exactly; peak RSS {:.0} MiB (before build {:.0} MiB)",
        probe.n_footprints,
        t.filled_cells(),
        t.cell_m(),
        t.angle_bins(),
        t.memory_bytes() as f64 / (1 << 20) as f64,
        peak_rss_mib(),
        before
    );
    drop(probe);
    g.measurement_time(Duration::from_secs(60));
    g.bench_function("supermarket_100m", |b| {
        b.iter(|| black_box(PreparedMap::new(&market, &PrepareOptions::default()).unwrap()))
    });
    g.finish();
}

/// The extent likelihood's cost (issue 17: at most 2× the set-only scoring): S alone, and S
/// with T = D·S + E + C, for 1,000,000 hypotheses with frame-01's labels and their
/// extents from a perfect recognizer at the frame's pose, with the rig's 10 rays per camera
/// and with 30 extent rays per camera.
fn extents(c: &mut Criterion) {
    use vlgloc::likelihood::extent::{ExtentObservation, ExtentParams};
    use vlgloc::limits::Cancel;
    use vlgloc::mcl::extent_scoring::{fused_vision_scores, vision_and_extent_scores_until};
    use vlgloc::sim::sensors::on_map::simulate_detections_with_extents;
    let (map, prepared, hyps) = demo();
    let labels = map.footprints.label_table();
    let pose: vlgloc::Pose2 =
        serde_json::from_str(&std::fs::read_to_string(first_frame("pose.json")).unwrap()).unwrap();
    let det = simulate_detections_with_extents(
        prepared.exact.as_ref(),
        &prepared.rays,
        &labels,
        pose,
        30,
    )
    .unwrap();
    let resolved =
        ResolvedDetections::resolve(&det, &labels, &[], prepared.rays.cameras.len()).unwrap();
    let masks = ObservationMasks::new(&resolved, &labels).unwrap();
    let table = prepared.table.as_ref().unwrap();
    let mut g = c.benchmark_group("extent_scores");
    g.sample_size(20).measurement_time(Duration::from_secs(10));
    g.throughput(Throughput::Elements(H as u64));
    g.bench_function(BenchmarkId::new("set_only", H), |b| {
        b.iter(|| black_box(consistency_scores(table, &prepared.rays, &masks, &hyps)))
    });
    for m in [0, 30] {
        let params = ExtentParams {
            rays_per_camera: m,
            ..Default::default()
        };
        let obs = ExtentObservation::new(&resolved, &labels, &prepared.rays, &params)
            .unwrap()
            .expect("extents");
        // What a localization runs: S and E in one pass when the extent rays are the rig's.
        let m = obs.rays.cameras[0].yaws_rad.len();
        g.bench_function(
            BenchmarkId::new(format!("set_and_extent_{m}_rays"), H),
            |b| {
                b.iter(|| {
                    black_box(vision_and_extent_scores_until(
                        table,
                        &prepared.rays,
                        &masks,
                        &obs,
                        &hyps,
                        &Cancel::never(),
                    ))
                })
            },
        );
        if m == prepared.rays.cameras[0].yaws_rad.len() {
            // The same as two passes (S, then E from S), for comparison.
            g.bench_function(BenchmarkId::new(format!("two_passes_{m}_rays"), H), |b| {
                b.iter(|| {
                    let s = consistency_scores(table, &prepared.rays, &masks, &hyps);
                    black_box(fused_vision_scores(table, &obs, &hyps, &s))
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, vision, scan, localize, preprocessing, extents);
criterion_main!(benches);
