//! Speed of one tracking update (issue 14): predict, score (vision + scan, fused), weight,
//! estimate with refinement, resample — 5,000 particles (target ≤ 5 ms) and 1,000,000 (target:
//! the cost of one global query), on the demo store with frame-01's observation; and vision
//! alone at 5,000 under the paper's score and under the camera model.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;
use vlgloc::geometry::Pose2;
use vlgloc::likelihood::Objective;
use vlgloc::limits::Cancel;
use vlgloc::localizer::{
    PrepareOptions, PreparedMap, TrackFrame, TrackingOptions, TrackingSession, VisionLikelihood,
};
use vlgloc::map::MapDir;
use vlgloc::mcl::covariance::Covariance;
use vlgloc::observation::{Detections, Scan};

fn update(c: &mut Criterion) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/demo-store");
    let map = MapDir::load(&dir).expect("demo store");
    let prepared = Arc::new(PreparedMap::new(&map, &PrepareOptions::default()).unwrap());
    let frame = dir.join("frames/frame-01");
    let det = Detections::load(&frame.join("detections.json")).unwrap();
    let scan = Scan::load(&frame.join("scan.json")).unwrap();
    let truth: Pose2 =
        serde_json::from_str(&std::fs::read_to_string(frame.join("pose.json")).unwrap()).unwrap();
    let mut g = c.benchmark_group("tracking_update");
    // (bench name, mode, vision likelihood, particles).
    let cases = [
        ("fused_vision_scan", Objective::Fused, None, 5_000usize),
        ("fused_vision_scan", Objective::Fused, None, 1_000_000),
        // Vision alone: the paper's score against the camera model (vision alone's default).
        (
            "vision_score",
            Objective::Vision,
            Some(VisionLikelihood::Score),
            5_000,
        ),
        ("vision_detection", Objective::Vision, None, 5_000),
    ];
    for (name, objective, vision_likelihood, n) in cases {
        let mut o = TrackingOptions {
            objective,
            vision_likelihood,
            start: Some((truth, Covariance::diagonal(0.09, 0.09, 0.04))),
            ..Default::default()
        };
        // A fixed count, so the bench measures n particles on every update.
        o.filter.initial_particles = n;
        o.filter.min_particles = n;
        o.filter.max_particles = n;
        let mut s =
            TrackingSession::new(&map.footprints, prepared.clone(), o, &Cancel::never()).unwrap();
        let mut k = 0u64;
        if n > 100_000 {
            g.sample_size(10).measurement_time(Duration::from_secs(20));
        } else {
            g.sample_size(50).measurement_time(Duration::from_secs(10));
        }
        g.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
            b.iter(|| {
                k += 1;
                // The robot stands still: every update scores the same observation.
                let f = TrackFrame {
                    id: "bench",
                    t: k as f64,
                    odometry: Some(Pose2::new(0.0, 0.0, 0.0)),
                    detections: Some(&det),
                    scan: (objective == Objective::Fused).then_some(&scan),
                };
                let step = s.step(&f, &Cancel::never()).unwrap();
                assert_eq!(step.particles, n);
                step
            })
        });
    }
    g.finish();
}

criterion_group!(benches, update);
criterion_main!(benches);
