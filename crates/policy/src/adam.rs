//! Adam with PyTorch's exact update (`torch.optim.Adam`, no weight decay, no AMSGrad) and
//! `torch.nn.utils.clip_grad_norm_`-style global gradient clipping.

use crate::Real;
use serde::{Deserialize, Serialize};

/// Adam hyper-parameters (learning rate is passed per step, because PPO adapts it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AdamConfig {
    /// First-moment decay β₁.
    pub beta1: f64,
    /// Second-moment decay β₂.
    pub beta2: f64,
    /// ε added to √v̂ (outside the square root, as PyTorch).
    pub eps: f64,
}

impl Default for AdamConfig {
    fn default() -> Self {
        AdamConfig {
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }
}

/// Adam state: moments per parameter and the step counter used for bias correction.
#[derive(Clone, Debug, PartialEq)]
pub struct Adam<T> {
    /// Hyper-parameters.
    pub cfg: AdamConfig,
    /// Steps taken so far (t in the bias correction 1 − βᵗ).
    pub step: u64,
    /// First moments m.
    pub m: Vec<T>,
    /// Second moments v.
    pub v: Vec<T>,
}

impl<T: Real> Adam<T> {
    /// Zero moments for `n` parameters.
    pub fn new(n: usize, cfg: AdamConfig) -> Self {
        Adam {
            cfg,
            step: 0,
            m: vec![T::ZERO; n],
            v: vec![T::ZERO; n],
        }
    }

    /// One update with learning rate `lr`:
    /// `m ← β₁m + (1−β₁)g`, `v ← β₂v + (1−β₂)g²`,
    /// `p ← p − lr/(1−β₁ᵗ) · m / (√v/√(1−β₂ᵗ) + ε)`.
    pub fn step(&mut self, params: &mut [T], grads: &[T], lr: f64) {
        assert_eq!(params.len(), self.m.len());
        assert_eq!(grads.len(), self.m.len());
        self.step += 1;
        let t = self.step as i32;
        let (b1, b2) = (self.cfg.beta1, self.cfg.beta2);
        let step_size = T::from_f64(lr / (1.0 - b1.powi(t)));
        let bc2_sqrt = T::from_f64((1.0 - b2.powi(t)).sqrt());
        let eps = T::from_f64(self.cfg.eps);
        let (b1t, b2t) = (T::from_f64(b1), T::from_f64(b2));
        let (omb1, omb2) = (T::from_f64(1.0 - b1), T::from_f64(1.0 - b2));
        for i in 0..params.len() {
            let g = grads[i];
            let m = b1t * self.m[i] + omb1 * g;
            let v = b2t * self.v[i] + omb2 * g * g;
            self.m[i] = m;
            self.v[i] = v;
            params[i] -= step_size * m / (v.sqrt() / bc2_sqrt + eps);
        }
    }
}

/// Scales `grads` so their global L2 norm is at most `max_norm`; returns the norm before
/// clipping. Same rule as PyTorch: factor `min(1, max_norm / (norm + 1e-6))`.
pub fn clip_grad_norm<T: Real>(grads: &mut [T], max_norm: f64) -> f64 {
    let norm = grads
        .iter()
        .map(|g| g.to_f64() * g.to_f64())
        .sum::<f64>()
        .sqrt();
    let coef = (max_norm / (norm + 1e-6)).min(1.0);
    if coef < 1.0 {
        let c = T::from_f64(coef);
        grads.iter_mut().for_each(|g| *g *= c);
    }
    norm
}
