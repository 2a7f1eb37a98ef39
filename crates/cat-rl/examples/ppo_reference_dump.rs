//! Dumps a fixed PPO minibatch, the network parameters, and the Rust loss terms and gradients
//! (f32, the training path) as JSON, for the independent JAX check in
//! `tests/python/test_ppo_reference.py`.
//!
//! `cargo run -p cat-rl --example ppo_reference_dump -- out.json`

#![allow(clippy::needless_range_loop)]

use cat_rl::{ppo_loss_and_grad, MiniBatch, PpoConfig, PpoWorkspace};
use policy::io::policy_to_safetensors;
use policy::{gaussian_log_prob, ActorCritic, ActorCriticConfig, RunningNorm};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Map, Value};

fn main() {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "ppo_reference.json".into());
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let cfg = ActorCriticConfig {
        obs_dim: 6,
        action_dim: 3,
        actor_hidden: vec![32, 16],
        critic_hidden: vec![24, 8],
        init_std: 0.8,
    };
    let mut ac = ActorCritic::<f32>::new(cfg.clone(), &mut rng);
    let rows = 64; // > 4 rows: the packed SIMD gemm path, as in training
    let (d, a) = (cfg.obs_dim, cfg.action_dim);
    let mut u =
        |n: usize, s: f32| -> Vec<f32> { (0..n).map(|_| rng.random_range(-s..s)).collect() };
    let obs = u(rows * d, 2.0);
    let noise = u(rows * a, 1.2);
    let jitter = u(rows, 0.5);
    let adv = u(rows, 2.0);
    let ret = u(rows, 1.0);
    let vj = u(rows, 0.4);
    let mut ws = ac.workspace(rows);
    let mu = ac.actor_forward(&obs, rows, &mut ws).to_vec();
    let v = ac.critic_forward(&obs, rows, &mut ws).to_vec();
    let act: Vec<f32> = mu.iter().zip(&noise).map(|(m, n)| m + n).collect();
    let logp: Vec<f32> = (0..rows)
        .map(|r| {
            gaussian_log_prob(
                &act[r * a..(r + 1) * a],
                &mu[r * a..(r + 1) * a],
                ac.log_std(),
            ) + jitter[r]
        })
        .collect();
    let old_mu: Vec<f32> = mu.iter().map(|m| m - 0.03).collect();
    let old_ls: Vec<f32> = ac.log_std().iter().map(|l| l + 0.05).collect();
    let old_v: Vec<f32> = v.iter().zip(&vj).map(|(x, y)| x + y).collect();
    let ppo = PpoConfig {
        entropy_coef: 0.01,
        ..PpoConfig::default()
    };
    let mb = MiniBatch {
        rows,
        obs: &obs,
        actions: &act,
        old_log_prob: &logp,
        old_mu: &old_mu,
        old_log_std: &old_ls,
        advantages: &adv,
        returns: &ret,
        old_values: &old_v,
        mirrored: None,
    };
    let mut pws = PpoWorkspace::new(&ac, rows);
    let stats = ppo_loss_and_grad(&mut ac, &mb, &ppo, &mut pws);

    // Name parameters and gradients exactly as the policy file does.
    let norm = RunningNorm::new(d, 5.0, 1e-2);
    let named = |vals: &[f32]| -> Map<String, Value> {
        let mut tmp = ac.clone();
        tmp.params.copy_from_slice(vals);
        let st = policy_to_safetensors(&tmp, &norm);
        let mut m = Map::new();
        for (name, t) in &st.tensors {
            if name.starts_with("obs_norm") {
                continue;
            }
            let data: Vec<f32> = t
                .data
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                .collect();
            m.insert(name.clone(), json!({"shape": t.shape, "data": data}));
        }
        m
    };
    // A policy file with a non-trivial normaliser, and the Rust inference actions for raw
    // observations, so Python can check it reads the file without Rust.
    let mut fnorm = RunningNorm::new(d, 5.0, 1e-2);
    let raw: Vec<f32> = obs
        .iter()
        .enumerate()
        .map(|(i, o)| 3.0 * o + (i % d) as f32)
        .collect();
    fnorm.update(&raw);
    let policy_path = format!("{out}.safetensors");
    policy::io::save_policy(std::path::Path::new(&policy_path), &ac, &fnorm).expect("write policy");
    let mut inf = policy::InferencePolicy::new(ac.clone(), fnorm, rows);
    let raw8 = &raw[..8 * d];
    let inf_actions = inf.act(raw8).to_vec();
    let doc = json!({
        "policy_file": policy_path,
        "inference": {"raw_obs": raw8, "actions": inf_actions},
        "config": {"actor_sizes": cfg.actor_sizes(), "critic_sizes": cfg.critic_sizes(),
                    "clip_param": ppo.clip_param, "value_loss_coef": ppo.value_loss_coef,
                    "entropy_coef": ppo.entropy_coef, "use_clipped_value_loss": ppo.use_clipped_value_loss},
        "batch": {"rows": rows, "obs": obs, "actions": act, "old_log_prob": logp, "old_mu": old_mu,
                  "old_log_std": old_ls, "advantages": adv, "returns": ret, "old_values": old_v},
        "params": named(&ac.params),
        "grads": named(&ac.grads),
        "stats": stats,
    });
    std::fs::write(&out, serde_json::to_string(&doc).unwrap()).expect("write dump");
    eprintln!("wrote {out}: loss {:.6}", stats.loss);
}
