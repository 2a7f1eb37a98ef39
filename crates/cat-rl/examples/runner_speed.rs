//! Times one training iteration of the runner at the paper's sizes (4096 envs × 24 steps,
//! obs 261, 18 actions, 11 constraints, 512-256-128 actor and critic) on a trivial synthetic
//! env, so the split policy (rollout inference) / update (PPO) is measured without physics.
//!
//! `cargo run --release -p cat-rl --example runner_speed -- [num_envs] [iterations]`

#![allow(clippy::needless_range_loop)]

use cat_rl::{ConstraintSpec, Runner, StepView, TrainConfig, VecEnv};

/// Observations are a cheap deterministic function of the step; rewards and violations depend
/// on the actions so PPO has something to fit. No physics.
struct Synthetic {
    n: usize,
    t: u64,
    obs: Vec<f32>,
    rew: Vec<f32>,
    viol: Vec<f32>,
    term: Vec<bool>,
    trunc: Vec<bool>,
    specs: Vec<ConstraintSpec>,
}

const D: usize = 261;
const A: usize = 18;

impl Synthetic {
    fn new(n: usize) -> Self {
        let mut specs: Vec<ConstraintSpec> = (0..6)
            .map(|i| ConstraintSpec::soft(&format!("soft{i}"), 0.05, 0.9))
            .collect();
        specs.extend((0..5).map(|i| ConstraintSpec::hard(&format!("hard{i}"))));
        Synthetic {
            n,
            t: 0,
            obs: vec![0.0; n * D],
            rew: vec![0.0; n],
            viol: vec![0.0; n * 11],
            term: vec![false; n],
            trunc: vec![false; n],
            specs,
        }
    }
}

impl VecEnv for Synthetic {
    fn num_envs(&self) -> usize {
        self.n
    }
    fn obs_dim(&self) -> usize {
        D
    }
    fn action_dim(&self) -> usize {
        A
    }
    fn constraints(&self) -> &[ConstraintSpec] {
        &self.specs
    }
    fn reset(&mut self, seed: u64) {
        self.t = seed % 1000;
    }
    fn observations(&self) -> &[f32] {
        &self.obs
    }
    fn step(&mut self, actions: &[f32]) -> StepView<'_> {
        self.t += 1;
        for e in 0..self.n {
            let a = &actions[e * A..(e + 1) * A];
            let s: f32 = a.iter().map(|x| x * x).sum();
            self.rew[e] = (-s / A as f32).exp();
            for k in 0..11 {
                self.viol[e * 11 + k] = if k < 6 {
                    (a[k].abs() - 1.0).max(0.0)
                } else {
                    0.0
                };
            }
            self.trunc[e] = (self.t + e as u64).is_multiple_of(500);
            for (j, o) in self.obs[e * D..(e + 1) * D].iter_mut().enumerate() {
                *o = ((self.t as f32) * 0.01 + (j as f32) * 0.1 + e as f32).sin();
            }
        }
        StepView {
            obs: &self.obs,
            rewards: &self.rew,
            violations: &self.viol,
            terminated: &self.term,
            truncated: &self.trunc,
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(4096);
    let iters: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(2);
    let mut r = Runner::new(Synthetic::new(n), TrainConfig::default()).expect("runner");
    for _ in 0..iters {
        let m = r.step_iteration().expect("iteration");
        let t = m.timing;
        println!(
            "envs {n} × 24 steps: env {:.2} s, policy (rollout) {:.2} s, update {:.2} s, total {:.0} samples/s",
            t.env_s, t.policy_s, t.update_s, t.samples_per_s
        );
    }
}
