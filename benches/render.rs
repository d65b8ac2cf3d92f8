//! Render speed: one 640×480 camera image of the demo store, a full rig (3 images), and the
//! JPEG encoding that the demo frames use. `cargo bench --bench render`.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use vlgloc::Pose2;
use vlgloc::files::image::encode_jpeg;
use vlgloc::sim::demo_store::{self, DemoStoreParams};
use vlgloc::sim::render::{RenderConfig, World};

fn bench(c: &mut Criterion) {
    let store = demo_store::generate(&DemoStoreParams::default());
    let world = World::new(&store.footprints, Some(&store.occupancy)).unwrap();
    let cfg = RenderConfig::default();
    let pose = Pose2::new(5.5, 2.75, 0.0);
    let mut g = c.benchmark_group("render");
    g.sample_size(20);
    g.bench_function("demo store, one 640x480 camera", |b| {
        b.iter(|| {
            world
                .render_camera(black_box(pose), &store.rig.cameras[0], &cfg)
                .unwrap()
        })
    });
    g.bench_function("demo store, rig of 3 cameras", |b| {
        b.iter(|| world.render_rig(black_box(pose), &store.rig, &cfg).unwrap())
    });
    let img = world
        .render_camera(pose, &store.rig.cameras[0], &cfg)
        .unwrap();
    g.bench_function("JPEG q80 encoding, 640x480", |b| {
        b.iter(|| encode_jpeg(black_box(&img), 80).unwrap())
    });
    g.bench_function("world preparation (walls, signs)", |b| {
        b.iter(|| World::new(&store.footprints, Some(&store.occupancy)).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
