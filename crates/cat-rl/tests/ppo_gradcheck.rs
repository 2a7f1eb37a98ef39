//! The full PPO loss w.r.t. every parameter (actor, log-std, critic): hand-written gradient
//! against central finite differences in f64, and the f32 path against the f64 one.

#![allow(clippy::needless_range_loop)]

use cat_rl::{ppo_loss_and_grad, MiniBatch, PpoConfig, PpoWorkspace};
use policy::{gaussian_log_prob, ActorCritic, ActorCriticConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

struct Batch {
    rows: usize,
    obs: Vec<f64>,
    act: Vec<f64>,
    logp: Vec<f64>,
    mu: Vec<f64>,
    ls: Vec<f64>,
    adv: Vec<f64>,
    ret: Vec<f64>,
    val: Vec<f64>,
}

fn make(rng: &mut ChaCha8Rng) -> (ActorCritic<f64>, Batch) {
    let cfg = ActorCriticConfig {
        obs_dim: 4,
        action_dim: 3,
        actor_hidden: vec![8, 6],
        critic_hidden: vec![7],
        init_std: 0.7,
    };
    let mut ac = ActorCritic::<f64>::new(cfg, rng);
    // Non-trivial log-std so its gradient is exercised away from the init.
    let ls0 = ac.log_std_offset();
    ac.params[ls0] = -0.3;
    ac.params[ls0 + 2] = 0.2;
    let rows = 12;
    let mut u =
        |n: usize, s: f64| -> Vec<f64> { (0..n).map(|_| rng.random_range(-s..s)).collect() };
    let obs = u(rows * 4, 1.5);
    let noise = u(rows * 3, 1.0);
    let jitter = u(rows, 0.6);
    let adv = u(rows, 2.0);
    let ret = u(rows, 1.0);
    let vjit = u(rows, 0.5);
    let mut ws = ac.workspace(rows);
    let mu = ac.actor_forward(&obs, rows, &mut ws).to_vec();
    let v = ac.critic_forward(&obs, rows, &mut ws).to_vec();
    let ls: Vec<f64> = ac.log_std().iter().map(|l| l + 0.1).collect();
    let act: Vec<f64> = (0..rows * 3).map(|i| mu[i] + noise[i]).collect();
    // Old log-probs jittered by ±0.6 so some ratios fall outside [0.8, 1.2] (clipped branch).
    let logp: Vec<f64> = (0..rows)
        .map(|r| {
            gaussian_log_prob(&act[r * 3..r * 3 + 3], &mu[r * 3..r * 3 + 3], ac.log_std())
                + jitter[r]
        })
        .collect();
    let old_mu: Vec<f64> = mu.iter().map(|m| m + 0.05).collect();
    // Old values ±0.5 away: some value losses take the clipped branch.
    let val: Vec<f64> = v.iter().zip(&vjit).map(|(a, b)| a + b).collect();
    (
        ac,
        Batch {
            rows,
            obs,
            act,
            logp,
            mu: old_mu,
            ls,
            adv,
            ret,
            val,
        },
    )
}

fn mb<'a, T>(b: &'a BatchT<T>) -> MiniBatch<'a, T> {
    MiniBatch {
        rows: b.rows,
        obs: &b.obs,
        actions: &b.act,
        old_log_prob: &b.logp,
        old_mu: &b.mu,
        old_log_std: &b.ls,
        advantages: &b.adv,
        returns: &b.ret,
        old_values: &b.val,
    }
}

struct BatchT<T> {
    rows: usize,
    obs: Vec<T>,
    act: Vec<T>,
    logp: Vec<T>,
    mu: Vec<T>,
    ls: Vec<T>,
    adv: Vec<T>,
    ret: Vec<T>,
    val: Vec<T>,
}

fn cast<T: policy::Real>(b: &Batch) -> BatchT<T> {
    let c = |v: &Vec<f64>| v.iter().map(|&x| T::from_f64(x)).collect();
    BatchT {
        rows: b.rows,
        obs: c(&b.obs),
        act: c(&b.act),
        logp: c(&b.logp),
        mu: c(&b.mu),
        ls: c(&b.ls),
        adv: c(&b.adv),
        ret: c(&b.ret),
        val: c(&b.val),
    }
}

#[test]
fn ppo_loss_gradient_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut ac, b) = make(&mut rng);
    let b64 = cast::<f64>(&b);
    let cfg = PpoConfig {
        entropy_coef: 0.01,
        ..PpoConfig::default()
    };
    let mut ws = PpoWorkspace::new(&ac, b.rows);
    let stats = ppo_loss_and_grad(&mut ac, &mb(&b64), &cfg, &mut ws);
    assert!(
        stats.clip_fraction > 0.0 && stats.clip_fraction < 1.0,
        "both surrogate branches exercised: {stats:?}"
    );
    let g = ac.grads.clone();
    let h = 1e-6;
    let mut worst = 0.0f64;
    for i in 0..ac.params.len() {
        let p0 = ac.params[i];
        ac.params[i] = p0 + h;
        let lp = ppo_loss_and_grad(&mut ac, &mb(&b64), &cfg, &mut ws).loss;
        ac.params[i] = p0 - h;
        let lm = ppo_loss_and_grad(&mut ac, &mb(&b64), &cfg, &mut ws).loss;
        ac.params[i] = p0;
        let fd = (lp - lm) / (2.0 * h);
        let e = (g[i] - fd).abs() / g[i].abs().max(fd.abs()).max(1e-6);
        worst = worst.max(e);
    }
    assert!(worst <= 1e-4, "worst relative error {worst:e}");
    // Also the unclipped value loss variant.
    let cfg2 = PpoConfig {
        use_clipped_value_loss: false,
        ..cfg.clone()
    };
    ppo_loss_and_grad(&mut ac, &mb(&b64), &cfg2, &mut ws);
    let g2 = ac.grads.clone();
    let c0 = ac.critic_offset();
    for i in c0..ac.params.len() {
        let p0 = ac.params[i];
        ac.params[i] = p0 + h;
        let lp = ppo_loss_and_grad(&mut ac, &mb(&b64), &cfg2, &mut ws).loss;
        ac.params[i] = p0 - h;
        let lm = ppo_loss_and_grad(&mut ac, &mb(&b64), &cfg2, &mut ws).loss;
        ac.params[i] = p0;
        let fd = (lp - lm) / (2.0 * h);
        assert!((g2[i] - fd).abs() / g2[i].abs().max(fd.abs()).max(1e-6) <= 1e-4);
    }
}

#[test]
fn ppo_f32_matches_f64_reference() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let (mut ac, b) = make(&mut rng);
    let cfg = PpoConfig::default();
    let mut ws = PpoWorkspace::new(&ac, b.rows);
    let s64 = ppo_loss_and_grad(&mut ac, &mb(&cast::<f64>(&b)), &cfg, &mut ws);
    let mut ac32 = ac.cast::<f32>();
    let mut ws32 = PpoWorkspace::new(&ac32, b.rows);
    let s32 = ppo_loss_and_grad(&mut ac32, &mb(&cast::<f32>(&b)), &cfg, &mut ws32);
    assert!((s32.loss - s64.loss).abs() < 1e-5 * s64.loss.abs().max(1.0));
    assert!((s32.kl - s64.kl).abs() < 1e-6);
    let scale = ac.grads.iter().fold(0.0f64, |m, g| m.max(g.abs()));
    for (a, b) in ac32.grads.iter().zip(&ac.grads) {
        assert!((*a as f64 - b).abs() <= 1e-5 * scale, "{a} vs {b}");
    }
}
