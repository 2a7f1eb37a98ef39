//! Gaussian actor-critic: an actor MLP giving the action mean μ(s), a learnable
//! state-independent log-std, and a critic MLP giving V(s).

use crate::mlp::{Mlp, MlpWorkspace};
use crate::Real;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// ½·ln(2π), the constant of the Gaussian log-density.
pub const HALF_LN_2PI: f64 = 0.918_938_533_204_672_8;

/// Shapes and initial exploration noise of an [`ActorCritic`]; stored in every policy file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ActorCriticConfig {
    /// Observation width (after normalisation, same width).
    pub obs_dim: usize,
    /// Action width (18 for the lunar robot's joint offsets).
    pub action_dim: usize,
    /// Actor hidden widths; the paper uses 512-256-128.
    pub actor_hidden: Vec<usize>,
    /// Critic hidden widths; the paper uses 512-256-128.
    pub critic_hidden: Vec<usize>,
    /// Initial action standard deviation σ₀ (log-std starts at ln σ₀); rsl_rl uses 1.0.
    pub init_std: f64,
}

impl Default for ActorCriticConfig {
    fn default() -> Self {
        ActorCriticConfig {
            obs_dim: 0,
            action_dim: 0,
            actor_hidden: vec![512, 256, 128],
            critic_hidden: vec![512, 256, 128],
            init_std: 1.0,
        }
    }
}

impl ActorCriticConfig {
    /// Paper-sized networks for the given observation and action widths.
    pub fn new(obs_dim: usize, action_dim: usize) -> Self {
        ActorCriticConfig {
            obs_dim,
            action_dim,
            ..Default::default()
        }
    }
    /// Actor layer widths `[obs, hidden…, action]`.
    pub fn actor_sizes(&self) -> Vec<usize> {
        let mut v = vec![self.obs_dim];
        v.extend(&self.actor_hidden);
        v.push(self.action_dim);
        v
    }
    /// Critic layer widths `[obs, hidden…, 1]`.
    pub fn critic_sizes(&self) -> Vec<usize> {
        let mut v = vec![self.obs_dim];
        v.extend(&self.critic_hidden);
        v.push(1);
        v
    }
}

/// Actor, log-std and critic sharing one flat parameter vector `[actor | log_std | critic]`
/// (and a gradient vector of the same layout), so one Adam and one global grad-norm clip
/// cover everything, as in rsl_rl.
#[derive(Clone, Debug)]
pub struct ActorCritic<T> {
    cfg: ActorCriticConfig,
    actor: Mlp,
    critic: Mlp,
    /// All parameters, layout `[actor | log_std | critic]`.
    pub params: Vec<T>,
    /// Gradients, same layout as `params`.
    pub grads: Vec<T>,
}

/// Per-batch buffers for the actor and the critic.
#[derive(Clone, Debug)]
pub struct ActorCriticWorkspace<T> {
    /// Actor activations.
    pub actor: MlpWorkspace<T>,
    /// Critic activations.
    pub critic: MlpWorkspace<T>,
}

impl<T: Real> ActorCritic<T> {
    /// Builds and initialises the networks ([`Mlp::init_pytorch`]; log-std = ln `init_std`).
    pub fn new<R: Rng + ?Sized>(cfg: ActorCriticConfig, rng: &mut R) -> Self {
        let mut ac = Self::zeros(cfg);
        let (na, a) = (ac.actor.num_params(), ac.cfg.action_dim);
        let actor = ac.actor.clone();
        let critic = ac.critic.clone();
        actor.init_pytorch(&mut ac.params[..na], rng);
        critic.init_pytorch(&mut ac.params[na + a..], rng);
        let ls = T::from_f64(ac.cfg.init_std.ln());
        ac.params[na..na + a].iter_mut().for_each(|p| *p = ls);
        ac
    }
    /// All-zero parameters of the right shapes (to be filled from a file).
    pub fn zeros(cfg: ActorCriticConfig) -> Self {
        assert!(
            cfg.obs_dim > 0 && cfg.action_dim > 0,
            "obs_dim and action_dim must be > 0"
        );
        let actor = Mlp::new(&cfg.actor_sizes());
        let critic = Mlp::new(&cfg.critic_sizes());
        let n = actor.num_params() + cfg.action_dim + critic.num_params();
        ActorCritic {
            cfg,
            actor,
            critic,
            params: vec![T::ZERO; n],
            grads: vec![T::ZERO; n],
        }
    }
    /// The configuration this network was built from.
    pub fn config(&self) -> &ActorCriticConfig {
        &self.cfg
    }
    /// Actor shapes.
    pub fn actor(&self) -> &Mlp {
        &self.actor
    }
    /// Critic shapes.
    pub fn critic(&self) -> &Mlp {
        &self.critic
    }
    /// Total number of parameters.
    pub fn num_params(&self) -> usize {
        self.params.len()
    }
    /// Offset of the log-std block in `params`.
    pub fn log_std_offset(&self) -> usize {
        self.actor.num_params()
    }
    /// Offset of the critic block in `params`.
    pub fn critic_offset(&self) -> usize {
        self.actor.num_params() + self.cfg.action_dim
    }
    /// Actor parameters.
    pub fn actor_params(&self) -> &[T] {
        &self.params[..self.log_std_offset()]
    }
    /// Log-std per action dimension.
    pub fn log_std(&self) -> &[T] {
        &self.params[self.log_std_offset()..self.critic_offset()]
    }
    /// Critic parameters.
    pub fn critic_params(&self) -> &[T] {
        &self.params[self.critic_offset()..]
    }
    /// Mutable `(actor, log_std, critic)` gradient blocks.
    pub fn grads_mut(&mut self) -> (&mut [T], &mut [T], &mut [T]) {
        let (ls, cr) = (self.log_std_offset(), self.critic_offset());
        let (a, rest) = self.grads.split_at_mut(ls);
        let (l, c) = rest.split_at_mut(cr - ls);
        (a, l, c)
    }
    /// Sets every gradient to zero (call before accumulating a new minibatch).
    pub fn zero_grads(&mut self) {
        self.grads.iter_mut().for_each(|g| *g = T::ZERO);
    }
    /// Buffers for batches of up to `max_rows` observations.
    pub fn workspace(&self, max_rows: usize) -> ActorCriticWorkspace<T> {
        ActorCriticWorkspace {
            actor: self.actor.workspace(max_rows),
            critic: self.critic.workspace(max_rows),
        }
    }
    /// Action means μ(s) for `rows` normalised observations (`rows×action_dim`).
    pub fn actor_forward<'w>(
        &self,
        obs: &[T],
        rows: usize,
        ws: &'w mut ActorCriticWorkspace<T>,
    ) -> &'w [T] {
        self.actor
            .forward(self.actor_params(), obs, rows, &mut ws.actor)
    }
    /// Values V(s) for `rows` normalised observations (`rows`).
    pub fn critic_forward<'w>(
        &self,
        obs: &[T],
        rows: usize,
        ws: &'w mut ActorCriticWorkspace<T>,
    ) -> &'w [T] {
        self.critic
            .forward(self.critic_params(), obs, rows, &mut ws.critic)
    }
    /// Accumulates actor gradients from `∂L/∂μ` after [`ActorCritic::actor_forward`] on `obs`.
    pub fn actor_backward(
        &mut self,
        obs: &[T],
        rows: usize,
        d_mu: &[T],
        ws: &mut ActorCriticWorkspace<T>,
    ) {
        let ls = self.log_std_offset();
        self.actor.backward(
            &self.params[..ls],
            &mut self.grads[..ls],
            obs,
            rows,
            d_mu,
            &mut ws.actor,
        );
    }
    /// Accumulates critic gradients from `∂L/∂V` after [`ActorCritic::critic_forward`] on `obs`.
    pub fn critic_backward(
        &mut self,
        obs: &[T],
        rows: usize,
        d_v: &[T],
        ws: &mut ActorCriticWorkspace<T>,
    ) {
        let c = self.critic_offset();
        self.critic.backward(
            &self.params[c..],
            &mut self.grads[c..],
            obs,
            rows,
            d_v,
            &mut ws.critic,
        );
    }
    /// Same network in another precision (used for the `f64` gradient-check reference).
    pub fn cast<U: Real>(&self) -> ActorCritic<U> {
        let mut out = ActorCritic::<U>::zeros(self.cfg.clone());
        for (o, p) in out.params.iter_mut().zip(&self.params) {
            *o = U::from_f64(p.to_f64());
        }
        out
    }
    /// True if every parameter is finite (the runner's NaN guard).
    pub fn params_finite(&self) -> bool {
        self.params.iter().all(|p| p.is_finite())
    }
    /// The same networks with `n` more inputs at input index `at`, their first-layer weights
    /// zero. Why: a trained policy gains observations without being trained again, because
    /// the widened networks give the same outputs as before whatever the new inputs are.
    ///
    /// # Panics
    /// If `at` is beyond the observation width.
    pub fn with_inputs_inserted(&self, at: usize, n: usize) -> Self {
        let mut cfg = self.cfg.clone();
        cfg.obs_dim += n;
        let mut out = Self::zeros(cfg);
        out.params = self.widen_flat(&self.params, at, n);
        out
    }
    /// Maps a vector of this network's parameter layout (the parameters, or Adam's moments)
    /// to the layout of [`ActorCritic::with_inputs_inserted`]`(at, n)`, zero at the new
    /// first-layer weights.
    ///
    /// # Panics
    /// If `flat` is not [`ActorCritic::num_params`] long or `at` is beyond the observation
    /// width.
    pub fn widen_flat(&self, flat: &[T], at: usize, n: usize) -> Vec<T> {
        assert_eq!(flat.len(), self.num_params(), "not this network's layout");
        let d = self.cfg.obs_dim;
        assert!(at <= d, "input index {at} is beyond the {d} inputs");
        let (ls, co) = (self.log_std_offset(), self.critic_offset());
        let widen = |block: &[T], mlp: &Mlp, out: &mut Vec<T>| {
            let (w, b) = mlp.layer_offsets(0);
            for row in block[w..b].chunks_exact(d) {
                out.extend_from_slice(&row[..at]);
                out.extend(std::iter::repeat_n(T::ZERO, n));
                out.extend_from_slice(&row[at..]);
            }
            out.extend_from_slice(&block[b..]);
        };
        let mut out = Vec::with_capacity(flat.len());
        widen(&flat[..ls], &self.actor, &mut out);
        out.extend_from_slice(&flat[ls..co]);
        widen(&flat[co..], &self.critic, &mut out);
        out
    }
}

/// Log-density of `a` under the diagonal Gaussian N(μ, diag(e^{2·log_std})), summed over dims.
pub fn gaussian_log_prob<T: Real>(a: &[T], mu: &[T], log_std: &[T]) -> T {
    gaussian_log_prob_except(a, mu, log_std, &[])
}

/// [`gaussian_log_prob`] without the dimensions listed in `skip`: the log-density of the
/// other dimensions' marginal (the Gaussian is diagonal, so they are independent).
pub fn gaussian_log_prob_except<T: Real>(a: &[T], mu: &[T], log_std: &[T], skip: &[usize]) -> T {
    let h = T::from_f64(HALF_LN_2PI);
    let half = T::from_f64(0.5);
    let mut s = T::ZERO;
    for (d, ((&ai, &mi), &ls)) in a.iter().zip(mu).zip(log_std).enumerate() {
        if skip.contains(&d) {
            continue;
        }
        let z = (ai - mi) / ls.exp();
        s += -half * z * z - ls - h;
    }
    s
}

/// Entropy of that Gaussian, Σ_d (½ + ½·ln 2π + log_std_d); independent of the state.
pub fn gaussian_entropy<T: Real>(log_std: &[T]) -> T {
    gaussian_entropy_except(log_std, &[])
}

/// [`gaussian_entropy`] without the dimensions listed in `skip`.
pub fn gaussian_entropy_except<T: Real>(log_std: &[T], skip: &[usize]) -> T {
    let c = T::from_f64(0.5 + HALF_LN_2PI);
    let kept = log_std
        .iter()
        .enumerate()
        .filter(|(d, _)| !skip.contains(d));
    kept.fold(T::ZERO, |s, (_, &l)| s + c + l)
}
