//! MLP throughput: forward + backward + Adam of obs→512-256-128→18 (ELU) at minibatch 24576
//! (the paper's 4096 envs × 24 steps / 4 minibatches), in samples/s; inference latency for 1
//! and 4096 observations. Compare with `benches/torch_mlp.py` (same shapes, same loss).
//!
//! `CARGO_TARGET_DIR=/work/target-learn cargo bench -p policy --bench mlp`

#![allow(clippy::needless_range_loop)]

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use policy::{ActorCritic, ActorCriticConfig, Adam, AdamConfig, InferencePolicy, Mlp, RunningNorm};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

/// Observation width of the lunar task (SPEC §4: 3+3+3+18+18+18+4+187+7).
const OBS: usize = 261;
const ACT: usize = 18;
const BATCH: usize = 24576;

fn train_step(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mlp = Mlp::new(&[OBS, 512, 256, 128, ACT]);
    let mut params = vec![0.0f32; mlp.num_params()];
    mlp.init_pytorch(&mut params, &mut rng);
    let mut grads = vec![0.0f32; mlp.num_params()];
    let mut adam = Adam::<f32>::new(mlp.num_params(), AdamConfig::default());
    let mut ws = mlp.workspace::<f32>(BATCH);
    let x: Vec<f32> = (0..BATCH * OBS)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let target: Vec<f32> = (0..BATCH * ACT)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let mut d_out = vec![0.0f32; BATCH * ACT];
    let mut g = c.benchmark_group("mlp_train");
    g.sample_size(10);
    g.throughput(Throughput::Elements(BATCH as u64));
    g.bench_function("fwd_bwd_adam_261-512-256-128-18_b24576", |b| {
        b.iter(|| {
            // Loss = mean squared error to a fixed target: dL/dy = 2(y − t)/B.
            let y = mlp.forward(&params, &x, BATCH, &mut ws);
            let s = 2.0 / BATCH as f32;
            for ((d, &yi), &ti) in d_out.iter_mut().zip(y).zip(&target) {
                *d = s * (yi - ti);
            }
            grads.iter_mut().for_each(|g| *g = 0.0);
            mlp.backward(&params, &mut grads, &x, BATCH, &d_out, &mut ws);
            policy::clip_grad_norm(&mut grads, 1.0);
            adam.step(&mut params, &grads, 1e-4);
            black_box(&params);
        })
    });
    g.finish();
}

fn inference(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let cfg = ActorCriticConfig::new(OBS, ACT);
    let ac = ActorCritic::<f32>::new(cfg, &mut rng);
    let norm = RunningNorm::new(OBS, 5.0, 1e-2);
    let mut pol = InferencePolicy::new(ac, norm, 4096);
    let obs: Vec<f32> = (0..4096 * OBS)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let mut g = c.benchmark_group("inference");
    g.bench_function("act_1_obs", |b| {
        b.iter(|| black_box(pol.act(black_box(&obs[..OBS]))[0]))
    });
    g.sample_size(20);
    g.bench_function("act_4096_obs", |b| {
        b.iter(|| black_box(pol.act(black_box(&obs))[0]))
    });
    g.finish();
}

criterion_group!(benches, train_step, inference);
criterion_main!(benches);
