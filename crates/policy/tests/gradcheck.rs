//! Finite-difference checks of every layer's hand-written backward, in f64 (central
//! differences, h = 1e-6), plus agreement of the fast f32 path with the f64 reference.

#![allow(clippy::needless_range_loop)]

use policy::layers::{elu_backward, elu_forward, linear_backward, linear_forward};
use policy::{ActorCritic, ActorCriticConfig, Mlp};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const H: f64 = 1e-6;

fn rel_err(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-6)
}

fn randv(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()
}

/// Checks `analytic` against central differences of `f` at `x`.
fn check(name: &str, x: &mut [f64], analytic: &[f64], mut f: impl FnMut(&[f64]) -> f64) {
    let mut worst = 0.0f64;
    for i in 0..x.len() {
        let x0 = x[i];
        x[i] = x0 + H;
        let lp = f(x);
        x[i] = x0 - H;
        let lm = f(x);
        x[i] = x0;
        let fd = (lp - lm) / (2.0 * H);
        worst = worst.max(rel_err(analytic[i], fd));
    }
    assert!(worst <= 1e-4, "{name}: worst relative error {worst:e}");
}

#[test]
fn linear_layer_gradients() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let (rows, din, dout) = (6, 5, 4);
    let mut x = randv(&mut rng, rows * din);
    let mut w = randv(&mut rng, dout * din);
    let mut b = randv(&mut rng, dout);
    let r = randv(&mut rng, rows * dout); // L = Σ r ⊙ y
    let loss = |x: &[f64], w: &[f64], b: &[f64]| {
        let mut y = vec![0.0; rows * dout];
        linear_forward(x, rows, din, dout, w, b, &mut y);
        y.iter().zip(&r).map(|(a, b)| a * b).sum::<f64>()
    };
    let (mut dw, mut db, mut dx) = (
        vec![0.0; dout * din],
        vec![0.0; dout],
        vec![0.0; rows * din],
    );
    linear_backward(&x, rows, din, dout, &w, &r, &mut dw, &mut db, Some(&mut dx));
    let (w0, b0, x0) = (w.clone(), b.clone(), x.clone());
    check("linear dW", &mut w, &dw, |w| loss(&x0, w, &b0));
    check("linear db", &mut b, &db, |b| loss(&x0, &w0, b));
    check("linear dX", &mut x, &dx, |x| loss(x, &w0, &b0));
}

#[test]
fn elu_layer_gradient() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut z: Vec<f64> = randv(&mut rng, 40).iter().map(|v| 3.0 * v).collect();
    let r = randv(&mut rng, 40);
    let loss = |z: &[f64]| {
        let mut h = z.to_vec();
        elu_forward(&mut h);
        h.iter().zip(&r).map(|(a, b)| a * b).sum::<f64>()
    };
    let mut h = z.clone();
    elu_forward(&mut h);
    let mut g = r.clone();
    elu_backward(&h, &mut g);
    check("elu", &mut z, &g, loss);
}

#[test]
fn mlp_gradients_f64_and_fast_f32_path() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mlp = Mlp::new(&[7, 33, 17, 5]);
    let rows = 9; // > 4 rows: the f32 run goes through the packed SIMD gemm
    let mut p = vec![0.0f64; mlp.num_params()];
    mlp.init_pytorch(&mut p, &mut rng);
    let x = randv(&mut rng, rows * 7);
    let r = randv(&mut rng, rows * 5);
    let mut ws = mlp.workspace::<f64>(rows);
    let loss = |p: &[f64], ws: &mut policy::MlpWorkspace<f64>| {
        mlp.forward(p, &x, rows, ws)
            .iter()
            .zip(&r)
            .map(|(a, b)| a * b)
            .sum::<f64>()
    };
    loss(&p, &mut ws);
    let mut g = vec![0.0; p.len()];
    mlp.backward(&p, &mut g, &x, rows, &r, &mut ws);
    let g64 = g.clone();
    let mut ws2 = mlp.workspace::<f64>(rows);
    check("mlp params", &mut p, &g, |p| loss(p, &mut ws2));

    // f32 fast path against the f64 reference.
    let p32: Vec<f32> = p.iter().map(|&v| v as f32).collect();
    let x32: Vec<f32> = x.iter().map(|&v| v as f32).collect();
    let r32: Vec<f32> = r.iter().map(|&v| v as f32).collect();
    let mut ws32 = mlp.workspace::<f32>(rows);
    mlp.forward(&p32, &x32, rows, &mut ws32);
    let mut g32 = vec![0.0f32; p.len()];
    mlp.backward(&p32, &mut g32, &x32, rows, &r32, &mut ws32);
    let scale = g64.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (a, b) in g32.iter().zip(&g64) {
        assert!((*a as f64 - b).abs() <= 1e-4 * scale, "f32 {a} vs f64 {b}");
    }
}

#[test]
fn actor_critic_layout_and_init() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let cfg = ActorCriticConfig::new(48, 18);
    let ac = ActorCritic::<f32>::new(cfg, &mut rng);
    assert_eq!(ac.actor().sizes(), &[48, 512, 256, 128, 18]);
    assert_eq!(ac.critic().sizes(), &[48, 512, 256, 128, 1]);
    assert!(ac.log_std().iter().all(|&l| l == 0.0), "init std 1.0");
    // PyTorch init: |W| < 1/sqrt(fan_in) and roughly uniform (std = bound/sqrt(3)).
    let (w, b) = ac.actor().layer_offsets(1);
    let ws = &ac.actor_params()[w..b];
    let bound = 1.0 / (512f32).sqrt();
    assert!(ws.iter().all(|v| v.abs() <= bound));
    let std = (ws.iter().map(|v| v * v).sum::<f32>() / ws.len() as f32).sqrt();
    assert!(
        (std / (bound / 3f32.sqrt()) - 1.0).abs() < 0.02,
        "std {std}"
    );
}
