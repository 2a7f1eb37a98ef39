//! `cargo bench --bench physics`: one world's physics step and a 256-world pool
//! step on the default lunar world (robot standing under PD on rough terrain).
//! For the comparison with MuJoCo on the same robot see `benches/compare_mujoco.py`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use lunar_sim::config::{WorldConfig, NUM_JOINTS};
use lunar_sim::pool::WorldPool;
use lunar_sim::world::{World, WorldTemplate};

fn physics(c: &mut Criterion) {
    let template = WorldTemplate::new(WorldConfig::default()).expect("default world builds");
    let mut world = World::new(template.clone());
    for _ in 0..200 {
        world.step();
    }
    let mut group = c.benchmark_group("physics");
    group.throughput(Throughput::Elements(1));
    group.bench_function("world_step", |b| b.iter(|| black_box(&mut world).step()));

    let n = 256;
    let mut pool = WorldPool::new(&template, n);
    let targets: Vec<f32> = (0..n)
        .flat_map(|_| template.config.robot.default_q)
        .collect();
    assert_eq!(targets.len(), n * NUM_JOINTS);
    pool.step(&targets, 50);
    group.throughput(Throughput::Elements(2 * n as u64));
    group.sample_size(10);
    group.bench_function("pool_256_decimation_2", |b| {
        b.iter(|| pool.step(black_box(&targets), 2))
    });
    group.finish();
}

criterion_group!(benches, physics);
criterion_main!(benches);
