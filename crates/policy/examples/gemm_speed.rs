//! Quick GFLOP/s probe of the f32 gemm for the three products of a 512-wide layer at batch
//! 24576 (forward X·Wᵀ, input-grad dY·W, weight-grad dYᵀ·X).
//! `cargo run --release -p policy --example gemm_speed`

#![allow(clippy::needless_range_loop)]
use policy::gemm::{sgemm, Epilogue};
use std::time::Instant;

fn main() {
    println!(
        "kernel peak {:.1} GFLOP/s",
        policy::gemm::kernel_peak_probe(200_000)
    );
    mlp_step_phases();
    if std::env::args().any(|a| a == "--step-only") {
        return;
    }
    let (b, i, o) = (24576usize, 256usize, 512usize);
    let x = vec![0.5f32; b * i];
    let w = vec![0.25f32; o * i];
    let dy = vec![0.1f32; b * o];
    let mut y = vec![0.0f32; b * o];
    let mut dx = vec![0.0f32; b * i];
    let mut dw = vec![0.0f32; o * i];
    let flops = 2.0 * (b * i * o) as f64;
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            for (name, f) in [
                (
                    "fwd  X·Wᵀ ",
                    &mut (|| {
                        sgemm(
                            b,
                            o,
                            i,
                            &x,
                            i,
                            1,
                            &w,
                            1,
                            i,
                            &mut y,
                            o,
                            false,
                            Epilogue::None,
                        )
                    }) as &mut dyn FnMut(),
                ),
                (
                    "dX   dY·W ",
                    &mut (|| {
                        sgemm(
                            b,
                            i,
                            o,
                            &dy,
                            o,
                            1,
                            &w,
                            i,
                            1,
                            &mut dx,
                            i,
                            false,
                            Epilogue::None,
                        )
                    }),
                ),
                (
                    "dW   dYᵀ·X",
                    &mut (|| {
                        sgemm(
                            o,
                            i,
                            b,
                            &dy,
                            1,
                            o,
                            &x,
                            i,
                            1,
                            &mut dw,
                            i,
                            true,
                            Epilogue::None,
                        )
                    }),
                ),
            ] {
                f();
                let t = Instant::now();
                let n = 5;
                for _ in 0..n {
                    f();
                }
                let dt = t.elapsed().as_secs_f64() / n as f64;
                println!(
                    "threads {threads} {name}: {:6.1} ms  {:6.1} GFLOP/s",
                    dt * 1e3,
                    flops / dt / 1e9
                );
            }
        });
    }
}

/// Same step as benches/mlp.rs, timed per phase (forward, backward, Adam).
fn mlp_step_phases() {
    use policy::{Adam, AdamConfig, Mlp};
    let (obs, act, bsz) = (261usize, 18usize, 24576usize);
    let mlp = Mlp::new(&[obs, 512, 256, 128, act]);
    let mut params = vec![0.01f32; mlp.num_params()];
    for (i, p) in params.iter_mut().enumerate() {
        *p = ((i as f32 * 0.618).fract() - 0.5) * 0.1;
    }
    let mut grads = vec![0.0f32; mlp.num_params()];
    let mut adam = Adam::<f32>::new(mlp.num_params(), AdamConfig::default());
    let mut ws = mlp.workspace::<f32>(bsz);
    let x: Vec<f32> = (0..bsz * obs).map(|i| (i as f32 * 0.37).sin()).collect();
    let d_out = vec![1e-4f32; bsz * act];
    let (mut tf, mut tb, mut ta) = (0.0, 0.0, 0.0);
    let n = 6;
    for it in 0..n + 1 {
        let t0 = Instant::now();
        mlp.forward(&params, &x, bsz, &mut ws);
        let t1 = Instant::now();
        grads.iter_mut().for_each(|g| *g = 0.0);
        mlp.backward(&params, &mut grads, &x, bsz, &d_out, &mut ws);
        let t2 = Instant::now();
        policy::clip_grad_norm(&mut grads, 1.0);
        adam.step(&mut params, &grads, 1e-4);
        let t3 = Instant::now();
        if it > 0 {
            tf += (t1 - t0).as_secs_f64();
            tb += (t2 - t1).as_secs_f64();
            ta += (t3 - t2).as_secs_f64();
        }
    }
    let k = 1e3 / n as f64;
    println!(
        "mlp step: forward {:.1} ms, backward {:.1} ms, adam {:.2} ms, total {:.1} ms = {:.0} samples/s",
        tf * k,
        tb * k,
        ta * k,
        (tf + tb + ta) * k,
        bsz as f64 / ((tf + tb + ta) / n as f64)
    );
}
