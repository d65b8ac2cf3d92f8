//! CBGL per query against the authors' rule of thumb: about 10 µs × free area [m²] × rays
//! (under 4 s for 2000 m² with a 360-ray scan).
//!
//! Maps: the simulated retail store (~50 m²), the DG/DA loft (~200 m²), the UG/DA hall
//! (~750 m²) and a synthetic supermarket of ~2000 m² free floor. Each query localizes one
//! 360-beam scan. `cold` draws new positions every query (panoramic virtual scans cast each
//! time, as CBGL does); `warm` reuses them (only CAER ranking and ICP).
//!
//! `cargo bench --bench cbgl`; the rule-of-thumb budget of each map is printed first.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use std::hint::black_box;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;
use vlgloc::Pose2;
use vlgloc::baselines::cbgl::{Cbgl, CbglMap, CbglParams};
use vlgloc::map::OccupancyGrid;
use vlgloc::mcl::hypotheses::HypothesisSpace;
use vlgloc::observation::Scan;
use vlgloc::sim::sensors::lidar::LidarConfig;
use vlgloc::sim::sensors::on_map::simulate_scan;
use vlgloc::sim::world::{Env, generate, rasterize};

fn maps() -> Vec<(String, OccupancyGrid)> {
    let mut out: Vec<(String, OccupancyGrid)> = [Env::Retail, Env::DgDa, Env::UgDa]
        .iter()
        .map(|&e| (e.name().to_string(), rasterize(&generate(e), 0.05)))
        .collect();
    let market = vlgloc::sim::supermarket::generate(&vlgloc::sim::supermarket::SupermarketParams {
        size_m: 50.0,
        ..Default::default()
    });
    out.push(("supermarket-50m".into(), market.occupancy.expect("grid")));
    out
}

/// A scan from a free pose near the middle of the map.
fn scan_in(grid: &OccupancyGrid, space: &HypothesisSpace) -> (Pose2, Scan) {
    let p = space.sample(1, 99)[0];
    let pose = Pose2::new(p.x as f64, p.y as f64, p.theta as f64);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let cfg = LidarConfig {
        noise_sigma_m: 0.02,
        dropout_prob: 0.02,
        ..LidarConfig::default()
    };
    (pose, simulate_scan(grid, pose, &cfg, &mut rng))
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("cbgl_query");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(20))
        .warm_up_time(Duration::from_secs(1));
    for (name, grid) in maps() {
        let space = HypothesisSpace::new(Some(&grid), &Default::default()).expect("free space");
        let area = space.area_m2();
        let (pose, scan) = scan_in(&grid, &space);
        let cbgl = Cbgl::new(CbglMap::new(&grid, space), CbglParams::default()).expect("params");
        let rays = scan.ranges.len();
        let r = cbgl.localize(&scan, 0).expect("localizes");
        eprintln!(
            "{name}: free area {area:.0} m², {} positions × 32 = {} hypotheses, {rays} rays; rule of thumb 10 µs × area × rays = {:.0} ms; one cold query {:.0} ms (virtual scans {:.0}, CAER {:.0}, ICP {:.0}); error {:.3} m",
            r.positions,
            r.hypotheses,
            10e-3 * area * rays as f64,
            r.timings.total_ms,
            r.timings.virtual_scans_ms,
            r.timings.caer_ms,
            r.timings.icp_ms,
            r.pose.distance_m(&pose)
        );
        let seed = AtomicU64::new(1);
        g.bench_function(BenchmarkId::new("cold", &name), |b| {
            b.iter(|| {
                black_box(
                    cbgl.localize(&scan, seed.fetch_add(1, Ordering::Relaxed))
                        .expect("localizes"),
                )
            })
        });
        g.bench_function(BenchmarkId::new("warm", &name), |b| {
            b.iter(|| black_box(cbgl.localize(&scan, 0).expect("localizes")))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
