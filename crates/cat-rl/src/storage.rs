//! Rollout storage (`T` steps × `N` envs, step-major) and GAE with **float** terminations.
//!
//! `dones[t, n] ∈ [0, 1]` is the probability that the episode ended at step t: 1 for a real
//! termination or a time-out, the CaT δ otherwise. It is stored per step and per env as `f32`
//! (rsl_rl's byte `dones` would round δ away).

/// Buffers of one rollout, flat and preallocated. Row `t*N + n` is env `n` at step `t`.
#[derive(Clone, Debug)]
pub struct RolloutStorage {
    /// Steps per env per iteration T.
    pub num_steps: usize,
    /// Envs N.
    pub num_envs: usize,
    /// Observation width.
    pub obs_dim: usize,
    /// Action width.
    pub action_dim: usize,
    /// Normalised observations the policy saw, `T·N×D`.
    pub obs: Vec<f32>,
    /// With the symmetry loss, the mirror images of the observations, normalised as the
    /// observations were, `T·N×D`; empty without it.
    pub obs_mirrored: Vec<f32>,
    /// Sampled actions, `T·N×A`.
    pub actions: Vec<f32>,
    /// log π_old(a|s), `T·N`.
    pub log_probs: Vec<f32>,
    /// μ_old(s), `T·N×A` (for the KL of the adaptive learning rate).
    pub mu: Vec<f32>,
    /// log σ_old (state-independent, constant during a rollout), `A`.
    pub log_std: Vec<f32>,
    /// V_old(s), `T·N`.
    pub values: Vec<f32>,
    /// Rewards after CaT scaling and time-out bootstrap, `T·N`.
    pub rewards: Vec<f32>,
    /// Float dones (see module doc), `T·N`.
    pub dones: Vec<f32>,
    /// GAE returns (value targets), `T·N`.
    pub returns: Vec<f32>,
    /// GAE advantages (normalised over the batch before the update), `T·N`.
    pub advantages: Vec<f32>,
}

impl RolloutStorage {
    /// Zeroed buffers for `num_steps × num_envs` transitions.
    pub fn new(num_steps: usize, num_envs: usize, obs_dim: usize, action_dim: usize) -> Self {
        let b = num_steps * num_envs;
        RolloutStorage {
            num_steps,
            num_envs,
            obs_dim,
            action_dim,
            obs: vec![0.0; b * obs_dim],
            obs_mirrored: Vec::new(),
            actions: vec![0.0; b * action_dim],
            log_probs: vec![0.0; b],
            mu: vec![0.0; b * action_dim],
            log_std: vec![0.0; action_dim],
            values: vec![0.0; b],
            rewards: vec![0.0; b],
            dones: vec![0.0; b],
            returns: vec![0.0; b],
            advantages: vec![0.0; b],
        }
    }
    /// Transitions per rollout, T·N.
    pub fn batch_size(&self) -> usize {
        self.num_steps * self.num_envs
    }
    /// Computes returns and advantages from the stored rewards, values and dones.
    pub fn compute_returns(&mut self, last_values: &[f32], gamma: f32, lam: f32) {
        compute_gae(
            &self.rewards,
            &self.values,
            &self.dones,
            last_values,
            self.num_steps,
            self.num_envs,
            gamma,
            lam,
            &mut self.returns,
            &mut self.advantages,
        );
    }
    /// Normalises advantages to zero mean, unit (sample) std over the whole rollout, as rsl_rl.
    pub fn normalize_advantages(&mut self) {
        let n = self.advantages.len() as f64;
        let mean = self.advantages.iter().map(|&a| a as f64).sum::<f64>() / n;
        let var = self
            .advantages
            .iter()
            .map(|&a| (a as f64 - mean).powi(2))
            .sum::<f64>()
            / (n - 1.0).max(1.0);
        let inv = 1.0 / (var.sqrt() + 1e-8);
        self.advantages
            .iter_mut()
            .for_each(|a| *a = ((*a as f64 - mean) * inv) as f32);
    }
}

/// Generalised advantage estimation with float terminations δ = `dones` (step-major `T×N`):
///
/// ```text
/// g_t   = r_t + γ·(1 − δ_t)·V_{t+1} − V_t
/// A_t   = g_t + γ·λ·(1 − δ_t)·A_{t+1}
/// R_t   = A_t + V_t
/// ```
/// with `V_T = last_values`. δ = 0 everywhere is standard GAE; δ = 1 cuts both the bootstrap
/// and the trace. `(1 − δ_t)` is the probability of surviving step t, so it multiplies both.
#[allow(clippy::too_many_arguments)]
pub fn compute_gae(
    rewards: &[f32],
    values: &[f32],
    dones: &[f32],
    last_values: &[f32],
    num_steps: usize,
    num_envs: usize,
    gamma: f32,
    lam: f32,
    returns: &mut [f32],
    advantages: &mut [f32],
) {
    let n = num_envs;
    for e in 0..n {
        let mut adv = 0.0f32;
        for t in (0..num_steps).rev() {
            let i = t * n + e;
            let next_v = if t + 1 == num_steps {
                last_values[e]
            } else {
                values[i + n]
            };
            let survive = 1.0 - dones[i];
            let g = rewards[i] + gamma * survive * next_v - values[i];
            adv = g + gamma * lam * survive * adv;
            advantages[i] = adv;
            returns[i] = adv + values[i];
        }
    }
}
