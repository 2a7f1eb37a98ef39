//! The full PPO loss w.r.t. every parameter (actor, log-std, critic): hand-written gradient
//! against central finite differences in f64, and the f32 path against the f64 one.

#![allow(clippy::needless_range_loop)]

use cat_rl::{
    ppo_loss_and_grad, symmetry_loss_and_grad, MiniBatch, PpoConfig, PpoWorkspace,
    SignedPermutation,
};
use policy::{
    gaussian_entropy_except, gaussian_log_prob, gaussian_log_prob_except, ActorCritic,
    ActorCriticConfig,
};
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
        mirrored: None,
    }
}

#[derive(Clone)]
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

/// The worst relative error, over every parameter, between `g` and the central finite
/// difference (h = 1e-6) of `loss`.
fn worst_fd_error(
    ac: &mut ActorCritic<f64>,
    g: &[f64],
    mut loss: impl FnMut(&mut ActorCritic<f64>) -> f64,
) -> f64 {
    let h = 1e-6;
    let mut worst = 0.0f64;
    for i in 0..ac.params.len() {
        let p0 = ac.params[i];
        ac.params[i] = p0 + h;
        let lp = loss(ac);
        ac.params[i] = p0 - h;
        let lm = loss(ac);
        ac.params[i] = p0;
        let fd = (lp - lm) / (2.0 * h);
        worst = worst.max((g[i] - fd).abs() / g[i].abs().max(fd.abs()).max(1e-6));
    }
    worst
}

/// A batch for the mirror tests, with observations to use as its mirror images.
fn make_with_mirrored(seed: u64) -> (ActorCritic<f64>, BatchT<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (ac, b) = make(&mut rng);
    let mirrored_obs = (0..b.rows * 4)
        .map(|_| rng.random_range(-1.5..1.5))
        .collect();
    (ac, cast::<f64>(&b), mirrored_obs)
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
    let worst = worst_fd_error(&mut ac, &g, |ac| {
        ppo_loss_and_grad(ac, &mb(&b64), &cfg, &mut ws).loss
    });
    assert!(worst <= 1e-4, "worst relative error {worst:e}");
    let h = 1e-6;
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

/// The 3 actions mirrored: the first two swap, the third negates.
fn action_mirror() -> SignedPermutation {
    SignedPermutation {
        source: vec![1, 0, 2],
        sign: vec![1.0, 1.0, -1.0],
    }
}

#[test]
fn symmetry_loss_gradient_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let (mut ac, b) = make(&mut rng);
    let rows = b.rows;
    let mirrored: Vec<f64> = (0..rows * 4).map(|_| rng.random_range(-1.5..1.5)).collect();
    let target: Vec<f64> = (0..rows * 3).map(|_| rng.random_range(-1.0..1.0)).collect();
    let coef = 0.7;
    let mut ws = PpoWorkspace::new(&ac, rows);
    ac.zero_grads();
    let loss = symmetry_loss_and_grad(&mut ac, &mirrored, &target, rows, coef, &mut ws);
    let g = ac.grads.clone();
    // By hand: λ · mean over rows of the squared distance to the target.
    let mut aws = ac.workspace(rows);
    let mu = ac.actor_forward(&mirrored, rows, &mut aws).to_vec();
    let by_hand = coef
        * mu.iter()
            .zip(&target)
            .map(|(m, t)| (m - t) * (m - t))
            .sum::<f64>()
        / rows as f64;
    assert!((loss - by_hand).abs() < 1e-12, "{loss} against {by_hand}");
    let h = 1e-6;
    let mut worst = 0.0f64;
    for i in 0..ac.params.len() {
        let p0 = ac.params[i];
        ac.params[i] = p0 + h;
        let lp = symmetry_loss_and_grad(&mut ac, &mirrored, &target, rows, coef, &mut ws);
        ac.params[i] = p0 - h;
        let lm = symmetry_loss_and_grad(&mut ac, &mirrored, &target, rows, coef, &mut ws);
        ac.params[i] = p0;
        let fd = (lp - lm) / (2.0 * h);
        worst = worst.max((g[i] - fd).abs() / g[i].abs().max(fd.abs()).max(1e-6));
    }
    assert!(worst <= 1e-4, "worst relative error {worst:e}");
    // The log-std and the critic take no part.
    assert!(g[ac.log_std_offset()..].iter().all(|x| *x == 0.0));
    // At its target the loss and its gradient vanish.
    ac.zero_grads();
    let at = symmetry_loss_and_grad(&mut ac, &mirrored, &mu, rows, coef, &mut ws);
    assert!(at.abs() < 1e-24 && ac.grads.iter().all(|x| x.abs() < 1e-12));
}

#[test]
fn ppo_loss_with_symmetry_adds_the_pull_towards_the_mirrored_mean() {
    let (mut ac, b64, mirrored_obs) = make_with_mirrored(14);
    let rows = b64.rows;
    let mirror = action_mirror();
    let cfg = PpoConfig {
        symmetry_coef: 0.3,
        ..PpoConfig::default()
    };
    let mut ws = PpoWorkspace::new(&ac, rows);
    let plain = ppo_loss_and_grad(&mut ac, &mb(&b64), &cfg, &mut ws);
    let g_plain = ac.grads.clone();
    let with = ppo_loss_and_grad(
        &mut ac,
        &MiniBatch {
            mirrored: Some((&mirrored_obs, &mirror)),
            ..mb(&b64)
        },
        &cfg,
        &mut ws,
    );
    let g_with = ac.grads.clone();
    // The target M_a μ(s), by hand: (μ₁, μ₀, −μ₂) per row.
    let mut aws = ac.workspace(rows);
    let mu = ac.actor_forward(&b64.obs, rows, &mut aws).to_vec();
    let target: Vec<f64> = mu.chunks(3).flat_map(|m| [m[1], m[0], -m[2]]).collect();
    ac.zero_grads();
    let alone = symmetry_loss_and_grad(&mut ac, &mirrored_obs, &target, rows, 0.3, &mut ws);
    assert!(alone > 0.0 && plain.symmetry == 0.0);
    assert!((with.symmetry - alone).abs() < 1e-12);
    assert!((with.loss - plain.loss - alone).abs() < 1e-12);
    for i in 0..g_with.len() {
        let want = g_plain[i] + ac.grads[i];
        assert!(
            (g_with[i] - want).abs() <= 1e-12 * want.abs().max(1.0),
            "parameter {i}: {} against {want}",
            g_with[i]
        );
    }
}

/// A 3-cycle with a sign: not its own transpose, so the backward's M_aᵀ is exercised.
fn three_cycle() -> SignedPermutation {
    SignedPermutation {
        source: vec![1, 2, 0],
        sign: vec![1.0, -1.0, 1.0],
    }
}

/// The identity on 3 actions: with the observations as their own images, both passes agree.
fn identity3() -> SignedPermutation {
    SignedPermutation {
        source: vec![0, 1, 2],
        sign: vec![1.0; 3],
    }
}

/// The mirror-averaged actor's loss, with an entropy bonus so that log σ has a gradient.
fn averaged_config() -> PpoConfig {
    PpoConfig {
        entropy_coef: 0.01,
        mirror_averaged_actor: true,
        ..PpoConfig::default()
    }
}

fn assert_same_grads(got: &[f64], want: &[f64]) {
    for (a, b) in got.iter().zip(want) {
        assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{a} against {b}");
    }
}

#[test]
fn mirror_averaged_actor_gradient_matches_finite_differences() {
    let (mut ac, b64, mirrored_obs) = make_with_mirrored(15);
    let rows = b64.rows;
    let cycle = three_cycle();
    let cfg = averaged_config();
    let batch = MiniBatch {
        mirrored: Some((&mirrored_obs, &cycle)),
        ..mb(&b64)
    };
    let mut ws = PpoWorkspace::new(&ac, rows);
    let stats = ppo_loss_and_grad(&mut ac, &batch, &cfg, &mut ws);
    assert!(
        stats.clip_fraction > 0.0 && stats.clip_fraction < 1.0,
        "{stats:?}"
    );
    assert_eq!(stats.symmetry, 0.0);
    // Different from the plain actor's loss: the average is in use.
    let plain = ppo_loss_and_grad(&mut ac, &mb(&b64), &cfg, &mut ws);
    assert!(
        (plain.loss - stats.loss).abs() > 1e-3,
        "{plain:?} {stats:?}"
    );
    ppo_loss_and_grad(&mut ac, &batch, &cfg, &mut ws);
    let g = ac.grads.clone();
    let worst = worst_fd_error(&mut ac, &g, |ac| {
        ppo_loss_and_grad(ac, &batch, &cfg, &mut ws).loss
    });
    assert!(worst <= 1e-4, "worst relative error {worst:e}");

    // With the identity for a mirror and the observations as their own images, the average
    // is the plain actor: same loss, same gradient.
    let identity = identity3();
    let same = ppo_loss_and_grad(
        &mut ac,
        &MiniBatch {
            mirrored: Some((&b64.obs, &identity)),
            ..mb(&b64)
        },
        &cfg,
        &mut ws,
    );
    let g_same = ac.grads.clone();
    let plain = ppo_loss_and_grad(&mut ac, &mb(&b64), &cfg, &mut ws);
    assert!((same.loss - plain.loss).abs() < 1e-12);
    assert_same_grads(&g_same, &ac.grads);
}

/// By hand: the mean over rows of Σ_{d in dims} (M_a μ(M_o s) − μ(s))_d², with
/// (M_a y)_d = sign_d · y[source_d], for 3 actions.
fn pull_by_hand(
    ac: &mut ActorCritic<f64>,
    obs: &[f64],
    mirrored_obs: &[f64],
    mirror: &SignedPermutation,
    dims: &[usize],
) -> f64 {
    let rows = obs.len() / 4;
    let mut aws = ac.workspace(rows);
    let mu = ac.actor_forward(obs, rows, &mut aws).to_vec();
    let reflected = ac.actor_forward(mirrored_obs, rows, &mut aws).to_vec();
    let mut sum = 0.0f64;
    for (m, y) in mu.chunks(3).zip(reflected.chunks(3)) {
        for &d in dims {
            let r = f64::from(mirror.sign[d]) * y[mirror.source[d]] - m[d];
            sum += r * r;
        }
    }
    sum / rows as f64
}

#[test]
fn mirror_averaged_actor_pull_matches_hand_and_finite_differences() {
    let (mut ac, b64, mirrored_obs) = make_with_mirrored(16);
    let rows = b64.rows;
    let cycle = three_cycle();
    let averaged = averaged_config();
    let cfg = PpoConfig {
        symmetry_coef: 0.3,
        ..averaged.clone()
    };
    let batch = MiniBatch {
        mirrored: Some((&mirrored_obs, &cycle)),
        ..mb(&b64)
    };
    let mut ws = PpoWorkspace::new(&ac, rows);
    let without = ppo_loss_and_grad(&mut ac, &batch, &averaged, &mut ws);
    let with = ppo_loss_and_grad(&mut ac, &batch, &cfg, &mut ws);
    let g = ac.grads.clone();
    let by_hand = 0.3 * pull_by_hand(&mut ac, &b64.obs, &mirrored_obs, &cycle, &[0, 1, 2]);
    assert!(by_hand > 1e-3, "{by_hand}");
    assert!(
        (with.symmetry - by_hand).abs() < 1e-12,
        "{with:?} {by_hand}"
    );
    assert!((with.loss - without.loss - by_hand).abs() < 1e-12);
    // The pull leaves the surrogate, the value and the KL alone: the average is unchanged.
    assert_eq!((with.surrogate, with.kl), (without.surrogate, without.kl));
    let worst = worst_fd_error(&mut ac, &g, |ac| {
        ppo_loss_and_grad(ac, &batch, &cfg, &mut ws).loss
    });
    assert!(worst <= 1e-4, "worst relative error {worst:e}");

    // With the identity and the observations as their own images the passes agree: the pull
    // is 0 and so is its gradient.
    let identity = identity3();
    let same = MiniBatch {
        mirrored: Some((&b64.obs, &identity)),
        ..mb(&b64)
    };
    let pulled = ppo_loss_and_grad(&mut ac, &same, &cfg, &mut ws);
    let g_pulled = ac.grads.clone();
    let free = ppo_loss_and_grad(&mut ac, &same, &averaged, &mut ws);
    assert!(pulled.symmetry.abs() < 1e-24 && (pulled.loss - free.loss).abs() < 1e-12);
    assert_same_grads(&g_pulled, &ac.grads);
}

/// `make`'s batch with the old log-probs of the actions other than `frozen` (the rollout's,
/// with `ppo.frozen_actions`), jittered as `make` jitters them.
fn make_frozen(seed: u64, frozen: &[usize]) -> (ActorCritic<f64>, BatchT<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (ac, b) = make(&mut rng);
    let mut b64 = cast::<f64>(&b);
    let mut ws = ac.workspace(b.rows);
    let mu = ac.actor_forward(&b.obs, b.rows, &mut ws).to_vec();
    for r in 0..b.rows {
        let (act, m) = (&b.act[r * 3..r * 3 + 3], &mu[r * 3..r * 3 + 3]);
        let jitter = b.logp[r] - gaussian_log_prob(act, m, ac.log_std());
        b64.logp[r] = gaussian_log_prob_except(act, m, ac.log_std(), frozen) + jitter;
    }
    (ac, b64)
}

#[test]
fn gaussian_log_prob_except_leaves_out_the_listed_dimensions_by_hand() {
    // Dims 0 and 2 of N(μ, σ²): z = (1.5 − 0.5)/e^0 = 1 and (−1 − 0)/e^{ln 2} = −0.5.
    let (a, mu, ls) = ([1.5, 9.0, -1.0], [0.5, -3.0, 0.0], [0.0, 0.7, 2f64.ln()]);
    let h = 0.5 * (2.0 * std::f64::consts::PI).ln();
    let want = (-0.5 - h) + (-0.5 * 0.25 - 2f64.ln() - h);
    assert!((gaussian_log_prob_except(&a, &mu, &ls, &[1]) - want).abs() < 1e-12);
    let all = gaussian_log_prob(&a, &mu, &ls);
    assert!((gaussian_log_prob_except(&a, &mu, &ls, &[]) - all).abs() == 0.0);
    let entropy = 2.0 * (0.5 + h) + 2f64.ln();
    assert!((gaussian_entropy_except(&ls, &[1]) - entropy).abs() < 1e-12);
}

#[test]
fn frozen_actions_leave_the_loss_and_its_gradient_to_the_others() {
    let frozen = PpoConfig {
        entropy_coef: 0.01,
        frozen_actions: vec![1],
        ..PpoConfig::default()
    };
    let (mut ac, b64) = make_frozen(21, &[1]);
    let rows = b64.rows;
    let mut ws = PpoWorkspace::new(&ac, rows);
    let stats = ppo_loss_and_grad(&mut ac, &mb(&b64), &frozen, &mut ws);
    assert!(
        stats.clip_fraction > 0.0 && stats.clip_fraction < 1.0,
        "{stats:?}"
    );
    let g = ac.grads.clone();
    // The frozen action's σ gets no gradient, not even the entropy bonus's.
    assert_eq!(g[ac.log_std_offset() + 1], 0.0);
    // Finite differences: the loss does not depend on the frozen action's mean, so its head
    // must get (almost exactly) no gradient either.
    let worst = worst_fd_error(&mut ac, &g, |ac| {
        ppo_loss_and_grad(ac, &mb(&b64), &frozen, &mut ws).loss
    });
    assert!(worst <= 1e-4, "worst relative error {worst:e}");
    // KL and entropy by hand over actions 0 and 2.
    let mut aws = ac.workspace(rows);
    let mu = ac.actor_forward(&b64.obs, rows, &mut aws).to_vec();
    let ls = ac.log_std().to_vec();
    let mut kl = 0.0;
    for r in 0..rows {
        for d in [0, 2] {
            let (so, s) = (b64.ls[d].exp(), ls[d].exp());
            let om = b64.mu[r * 3 + d] - mu[r * 3 + d];
            kl += ls[d] - b64.ls[d] + (so * so + om * om) / (2.0 * s * s) - 0.5;
        }
    }
    assert!((stats.kl - kl / rows as f64).abs() < 1e-12, "{stats:?}");
    let h = 0.5 * (2.0 * std::f64::consts::PI).ln();
    assert!((stats.entropy - (1.0 + 2.0 * h + ls[0] + ls[2])).abs() < 1e-12);
    // The frozen action's samples do not matter; without the option they do.
    let mut moved = b64.act.clone();
    for r in 0..rows {
        moved[r * 3 + 1] += 5.0 + r as f64;
    }
    let other = BatchT {
        act: moved,
        ..b64.clone()
    };
    let same = ppo_loss_and_grad(&mut ac, &mb(&other), &frozen, &mut ws);
    assert_eq!(same.loss, stats.loss);
    assert_same_grads(&ac.grads, &g);
    let live = PpoConfig {
        frozen_actions: Vec::new(),
        ..frozen.clone()
    };
    let a = ppo_loss_and_grad(&mut ac, &mb(&b64), &live, &mut ws).loss;
    let b = ppo_loss_and_grad(&mut ac, &mb(&other), &live, &mut ws).loss;
    assert!((a - b).abs() > 1e-3, "{a} {b}");
}

#[test]
fn frozen_actions_under_the_averaged_actor_and_its_pull_match_finite_differences() {
    let (mut ac, b64) = make_frozen(22, &[2]);
    let rows = b64.rows;
    let mirrored_obs: Vec<f64> = b64.obs.iter().rev().copied().collect();
    let cycle = three_cycle();
    let cfg = PpoConfig {
        symmetry_coef: 0.3,
        frozen_actions: vec![2],
        ..averaged_config()
    };
    let batch = MiniBatch {
        mirrored: Some((&mirrored_obs, &cycle)),
        ..mb(&b64)
    };
    let mut ws = PpoWorkspace::new(&ac, rows);
    let stats = ppo_loss_and_grad(&mut ac, &batch, &cfg, &mut ws);
    // The pull by hand over actions 0 and 1 only.
    let by_hand = 0.3 * pull_by_hand(&mut ac, &b64.obs, &mirrored_obs, &cycle, &[0, 1]);
    assert!((stats.symmetry - by_hand).abs() < 1e-12);
    let g = ac.grads.clone();
    assert_eq!(g[ac.log_std_offset() + 2], 0.0);
    let worst = worst_fd_error(&mut ac, &g, |ac| {
        ppo_loss_and_grad(ac, &batch, &cfg, &mut ws).loss
    });
    assert!(worst <= 1e-4, "worst relative error {worst:e}");
}
