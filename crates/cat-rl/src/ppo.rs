//! PPO with rsl_rl's semantics: clipped surrogate, clipped value loss, entropy bonus, epochs ×
//! minibatches over one rollout, adaptive-KL learning rate, global grad-norm clipping, Adam.
//!
//! The loss and its gradient are written by hand in [`ppo_loss_and_grad`], generic over
//! [`Real`] so the tests can check them in `f64` against finite differences.

use crate::env::SignedPermutation;
use crate::storage::RolloutStorage;
use policy::{
    average_with_mirror, clip_grad_norm, gaussian_entropy_except, gaussian_log_prob_except,
    ActorCritic, ActorCriticWorkspace, Adam, AdamConfig, Real,
};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// How the learning rate evolves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LrSchedule {
    /// Constant learning rate.
    Fixed,
    /// rsl_rl's adaptive rule: ÷1.5 when KL > 2·desired, ×1.5 when KL < desired/2.
    Adaptive,
}

/// PPO hyper-parameters; defaults are rsl_rl's (and the paper's).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PpoConfig {
    /// Surrogate and value clip ε.
    pub clip_param: f64,
    /// Weight of the value loss.
    pub value_loss_coef: f64,
    /// Weight of the entropy bonus (SPEC: 0.005–0.01).
    pub entropy_coef: f64,
    /// Passes over each rollout.
    pub num_learning_epochs: usize,
    /// Minibatches per pass.
    pub num_mini_batches: usize,
    /// Initial learning rate.
    pub learning_rate: f64,
    /// Learning-rate schedule.
    pub schedule: LrSchedule,
    /// Target KL of the adaptive schedule.
    pub desired_kl: f64,
    /// Lower bound of the adaptive learning rate.
    pub lr_min: f64,
    /// Upper bound of the adaptive learning rate.
    pub lr_max: f64,
    /// Discount γ per policy step.
    pub gamma: f64,
    /// GAE λ.
    pub lam: f64,
    /// Global gradient-norm limit.
    pub max_grad_norm: f64,
    /// Clip the value loss around the old values (rsl_rl: true).
    pub use_clipped_value_loss: bool,
    /// Adam β and ε.
    pub adam: AdamConfig,
    /// Weight λ of the symmetry loss λ·mean‖μ(M_o s) − sg(M_a μ(s))‖² over each minibatch,
    /// M_o and M_a the env's mirror ([`crate::VecEnv::mirror`]) and sg a stop-gradient; 0,
    /// the default, is off. Why: the lunar policy falls only to its right, and its mirror
    /// image swaps the sides' endings (TRAINING_LOG §29); the robot and the task are
    /// left–right symmetric, so the policy should be too.
    ///
    /// With [`PpoConfig::mirror_averaged_actor`] it is a pull between the average's two
    /// passes instead, λ·mean‖M_a μ(M_o s) − μ(s)‖², differentiated through both (no
    /// stop-gradient). To first order it leaves the average itself unchanged and only
    /// draws the passes together. Why: trained averaged without it, the passes grew apart
    /// until neither walked alone (TRAINING_LOG §30). Measured, the pull took the gait, the
    /// more the larger λ (§31).
    pub symmetry_coef: f64,
    /// Train the actor averaged with its mirror image, μ_s(s) = ½ (μ(s) + M_a μ(M_o s)): the
    /// rollout acts with μ_s, the loss differentiates through both passes, and the policy
    /// files carry the mirror, so that `eval` runs what was trained. Symmetric by
    /// construction, where the symmetry loss only pulls towards it. Why: the average of the
    /// lunar policy with its mirror image ended a third as many episodes early and came
    /// 2.8 cm closer than the policy itself (TRAINING_LOG §30). Trained on from there, the two
    /// passes grew apart and the policy fell more (§30), so it is off by default; with
    /// [`PpoConfig::symmetry_coef`] > 0 beside it, a pull draws the passes together.
    pub mirror_averaged_actor: bool,
    /// Actions that the update leaves alone, as indices into the action vector: they are
    /// left out of the log-probability (so of the ratio and the KL) and of the entropy, and
    /// their mean and σ get no gradient (the mirror-averaged actor's pull leaves them out too;
    /// the plain actor's symmetry loss does not). The rollout still samples them. Empty, the default,
    /// learns every action. Why: with `arm_residual_scale` 0 the lunar arm's six actions move
    /// nothing (`eval --stochastic arm` gives the mean's episodes to the last digit), yet
    /// their noise, at σ 1, entered every ratio, where it could clip samples, weight them at
    /// random and take a share of the KL that sets the step. Measured there, leaving them
    /// out changed the clip fraction and the KL little, and the policy no more than the
    /// unchanged run moved (models/TRAINING_LOG.md, section 34).
    pub frozen_actions: Vec<usize>,
}

impl Default for PpoConfig {
    fn default() -> Self {
        PpoConfig {
            clip_param: 0.2,
            value_loss_coef: 1.0,
            entropy_coef: 0.005,
            num_learning_epochs: 5,
            num_mini_batches: 4,
            learning_rate: 1e-3,
            schedule: LrSchedule::Adaptive,
            desired_kl: 0.01,
            lr_min: 1e-5,
            lr_max: 1e-2,
            gamma: 0.99,
            lam: 0.95,
            max_grad_norm: 1.0,
            use_clipped_value_loss: true,
            adam: AdamConfig::default(),
            symmetry_coef: 0.0,
            mirror_averaged_actor: false,
            frozen_actions: Vec::new(),
        }
    }
}

/// One minibatch of transitions (row-major, `rows` rows).
#[derive(Clone, Copy, Debug)]
pub struct MiniBatch<'a, T> {
    /// Number of transitions.
    pub rows: usize,
    /// Normalised observations, `rows×D`.
    pub obs: &'a [T],
    /// Actions taken, `rows×A`.
    pub actions: &'a [T],
    /// log π_old(a|s), `rows`.
    pub old_log_prob: &'a [T],
    /// μ_old(s), `rows×A`.
    pub old_mu: &'a [T],
    /// log σ_old, `A`.
    pub old_log_std: &'a [T],
    /// Advantages (already normalised), `rows`.
    pub advantages: &'a [T],
    /// Value targets, `rows`.
    pub returns: &'a [T],
    /// V_old(s), `rows`.
    pub old_values: &'a [T],
    /// The mirror images M_o s of the observations, normalised, `rows×D`, and M_a, for
    /// the symmetry loss or the mirror-averaged actor; `None` without them.
    pub mirrored: Option<(&'a [T], &'a SignedPermutation)>,
}

/// Loss terms of one minibatch (as `f64`, whatever the precision of the computation).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LossStats {
    /// surrogate + c_v·value − c_e·entropy.
    pub loss: f64,
    /// Clipped surrogate loss (to minimise).
    pub surrogate: f64,
    /// (Clipped) value loss.
    pub value: f64,
    /// Mean policy entropy (nats).
    pub entropy: f64,
    /// Mean KL(π_old ‖ π) over the minibatch, before the step.
    pub kl: f64,
    /// Fraction of samples with |ratio − 1| > ε.
    pub clip_fraction: f64,
    /// The symmetry loss, weighted (0 when off).
    #[serde(default)]
    pub symmetry: f64,
}

/// Scratch for [`ppo_loss_and_grad`].
#[derive(Clone, Debug)]
pub struct PpoWorkspace<T> {
    /// Network activations.
    pub ac: ActorCriticWorkspace<T>,
    /// The actor's activations on the mirrored observations (mirror-averaged actor), kept
    /// beside the plain pass's so that neither is computed twice.
    mirror_ac: ActorCriticWorkspace<T>,
    mu: Vec<T>,
    /// The averaged actor's asymmetry M_a μ(M_o s) − μ(s), `rows×A`, for the pull.
    pull: Vec<T>,
    v: Vec<T>,
    d_mu: Vec<T>,
    d_v: Vec<T>,
    d_ls: Vec<T>,
    target: Vec<T>,
    dims: PerDim<T>,
}

#[derive(Clone, Debug)]
struct PerDim<T> {
    log_std: Vec<T>,
    inv_var: Vec<T>,
    old_sigma: Vec<T>,
}

impl<T: Real> PpoWorkspace<T> {
    /// Buffers for minibatches of up to `max_rows`.
    pub fn new(ac: &ActorCritic<T>, max_rows: usize) -> Self {
        let a = ac.config().action_dim;
        PpoWorkspace {
            ac: ac.workspace(max_rows),
            mirror_ac: ac.workspace(max_rows),
            mu: vec![T::ZERO; max_rows * a],
            pull: vec![T::ZERO; max_rows * a],
            v: vec![T::ZERO; max_rows],
            d_mu: vec![T::ZERO; max_rows * a],
            d_v: vec![T::ZERO; max_rows],
            d_ls: vec![T::ZERO; a],
            target: vec![T::ZERO; max_rows * a],
            dims: PerDim {
                log_std: vec![T::ZERO; a],
                inv_var: vec![T::ZERO; a],
                old_sigma: vec![T::ZERO; a],
            },
        }
    }
}

/// The PPO loss of one minibatch and its gradient, written into `ac.grads` (overwritten).
///
/// ```text
/// r      = exp(log π(a|s) − log π_old(a|s))
/// L_surr = mean(max(−A·r, −A·clip(r, 1−ε, 1+ε)))
/// V_c    = V_old + clip(V − V_old, −ε, ε)
/// L_V    = mean(max((V − R)², (V_c − R)²))          (or mean((V − R)²) unclipped)
/// L      = L_surr + c_v·L_V − c_e·mean(H[π])  (+ the symmetry loss, below)
/// ```
/// Where `max` ties, the gradient follows the unclipped branch (it is the same value there).
/// With `mb.mirrored` and `cfg.symmetry_coef` > 0 it adds [`symmetry_loss_and_grad`] towards
/// the target M_a μ(s), taken as a constant. With `mb.mirrored` and
/// `cfg.mirror_averaged_actor`, μ is the mirror-averaged ½ (μ(s) + M_a μ(M_o s)) throughout,
/// and `cfg.symmetry_coef` > 0 adds the pull λ·mean‖M_a μ(M_o s) − μ(s)‖² between its two
/// passes, differentiated through both.
pub fn ppo_loss_and_grad<T: Real>(
    ac: &mut ActorCritic<T>,
    mb: &MiniBatch<'_, T>,
    cfg: &PpoConfig,
    ws: &mut PpoWorkspace<T>,
) -> LossStats {
    let rows = mb.rows;
    let a = ac.config().action_dim;
    ac.zero_grads();
    let averaged = match mb.mirrored {
        Some(m) if cfg.mirror_averaged_actor => Some(m),
        _ => None,
    };
    let pull_on = averaged.is_some() && cfg.symmetry_coef > 0.0;
    let mut pull_sum = 0.0f64;
    {
        let mu = ac.actor_forward(mb.obs, rows, &mut ws.ac);
        ws.mu[..rows * a].copy_from_slice(&mu[..rows * a]);
        if let Some((mirrored_obs, action_mirror)) = averaged {
            // μ_s = ½ (μ(s) + M_a μ(M_o s)).
            let reflected = ac.actor_forward(mirrored_obs, rows, &mut ws.mirror_ac);
            if pull_on {
                // The asymmetry M_a μ(M_o s) − μ(s), before μ is averaged.
                let rows_of = ws.pull.chunks_mut(a).zip(reflected.chunks(a));
                for (i, (r, m)) in rows_of.take(rows).enumerate() {
                    action_mirror.apply(m, r);
                    let plain = &ws.mu[i * a..(i + 1) * a];
                    for (d, (x, p)) in r.iter_mut().zip(plain).enumerate() {
                        *x = if cfg.frozen_actions.contains(&d) {
                            T::ZERO
                        } else {
                            *x - *p
                        };
                        pull_sum += (*x * *x).to_f64();
                    }
                }
            }
            average_with_mirror(&mut ws.mu[..rows * a], reflected, action_mirror);
        }
        let v = ac.critic_forward(mb.obs, rows, &mut ws.ac);
        ws.v[..rows].copy_from_slice(&v[..rows]);
    }
    // Per-dimension constants, kept in the workspace (no allocation per minibatch).
    let PerDim {
        log_std,
        inv_var,
        old_sigma,
    } = &mut ws.dims;
    for d in 0..a {
        log_std[d] = ac.log_std()[d];
        let s = log_std[d].exp();
        inv_var[d] = T::ONE / (s * s);
        old_sigma[d] = mb.old_log_std[d].exp();
    }
    let (log_std, inv_var, old_sigma) = (&*log_std, &*inv_var, &*old_sigma);
    let frozen = &cfg.frozen_actions[..];
    let eps = T::from_f64(cfg.clip_param);
    let (lo, hi) = (T::ONE - eps, T::ONE + eps);
    let inv_n = T::from_f64(1.0 / rows as f64);
    let two = T::from_f64(2.0);
    let half = T::from_f64(0.5);
    let vcoef = T::from_f64(cfg.value_loss_coef);
    ws.d_ls.iter_mut().for_each(|g| *g = T::ZERO);
    let (mut surr_sum, mut v_sum, mut kl_sum) = (0.0f64, 0.0f64, 0.0f64);
    let mut clipped = 0usize;
    for i in 0..rows {
        let act = &mb.actions[i * a..(i + 1) * a];
        let mu = &ws.mu[i * a..(i + 1) * a];
        let logp = gaussian_log_prob_except(act, mu, log_std, frozen);
        let ratio = (logp - mb.old_log_prob[i]).exp();
        let adv = mb.advantages[i];
        let s1 = -adv * ratio;
        let s2 = -adv * ratio.max(lo).min(hi);
        surr_sum += s1.max(s2).to_f64();
        if (ratio - T::ONE).abs() > eps {
            clipped += 1;
        }
        // ∂L/∂logp = (∂L/∂r)·r, nonzero only where the unclipped branch is the max.
        let d_logp = if s1 >= s2 {
            -adv * ratio * inv_n
        } else {
            T::ZERO
        };
        let dmu = &mut ws.d_mu[i * a..(i + 1) * a];
        for d in 0..a {
            if frozen.contains(&d) {
                dmu[d] = T::ZERO;
                continue;
            }
            let diff = act[d] - mu[d];
            dmu[d] = d_logp * diff * inv_var[d];
            ws.d_ls[d] += d_logp * (diff * diff * inv_var[d] - T::ONE);
            let om = mb.old_mu[i * a + d] - mu[d];
            let kl = (log_std[d] - mb.old_log_std[d])
                + (old_sigma[d] * old_sigma[d] + om * om) * half * inv_var[d]
                - half;
            kl_sum += kl.to_f64();
        }
        // Value loss.
        let v = ws.v[i];
        let ret = mb.returns[i];
        let e1 = v - ret;
        let l1 = e1 * e1;
        let dv = if cfg.use_clipped_value_loss {
            let vo = mb.old_values[i];
            let dvo = v - vo;
            let vc = vo + dvo.max(-eps).min(eps);
            let e2 = vc - ret;
            let l2 = e2 * e2;
            v_sum += l1.max(l2).to_f64();
            if l1 >= l2 {
                two * e1
            } else if dvo.abs() < eps {
                two * e2
            } else {
                T::ZERO
            }
        } else {
            v_sum += l1.to_f64();
            two * e1
        };
        ws.d_v[i] = vcoef * dv * inv_n;
    }
    let entropy = gaussian_entropy_except(log_std, frozen).to_f64();
    let ecoef = T::from_f64(cfg.entropy_coef);
    {
        let (_, g_ls, _) = ac.grads_mut();
        for d in 0..a {
            g_ls[d] = if frozen.contains(&d) {
                T::ZERO
            } else {
                ws.d_ls[d] - ecoef
            };
        }
    }
    let (mut d_mu, d_v) = (std::mem::take(&mut ws.d_mu), std::mem::take(&mut ws.d_v));
    if let Some((mirrored_obs, action_mirror)) = averaged {
        // ∂L/∂μ(M_o s) = ½ M_aᵀ ∂L/∂μ_s and ∂L/∂μ(s) = ½ ∂L/∂μ_s; the pull adds
        // 2λ/n·M_aᵀ r and −2λ/n·r to them, r = M_a μ(M_o s) − μ(s).
        let mut d_reflected = std::mem::take(&mut ws.target);
        let half = T::from_f64(0.5);
        if pull_on {
            let c = T::from_f64(2.0 * cfg.symmetry_coef / rows as f64);
            for (g, r) in d_mu.iter_mut().zip(ws.pull.iter_mut()).take(rows * a) {
                let d_s = *g;
                *g = half * d_s - c * *r;
                // r now holds ∂L/∂(M_a μ(M_o s)), reflected back below.
                *r = half * d_s + c * *r;
            }
            for (t, g) in d_reflected.chunks_mut(a).zip(ws.pull.chunks(a)).take(rows) {
                action_mirror.apply_transposed(g, T::ONE, t);
            }
        } else {
            for (t, g) in d_reflected.chunks_mut(a).zip(d_mu.chunks(a)).take(rows) {
                action_mirror.apply_transposed(g, half, t);
            }
            d_mu[..rows * a].iter_mut().for_each(|x| *x = half * *x);
        }
        ac.actor_backward(
            mirrored_obs,
            rows,
            &d_reflected[..rows * a],
            &mut ws.mirror_ac,
        );
        ws.target = d_reflected;
    }
    ac.actor_backward(mb.obs, rows, &d_mu, &mut ws.ac);
    ac.critic_backward(mb.obs, rows, &d_v, &mut ws.ac);
    ws.d_mu = d_mu;
    ws.d_v = d_v;
    let symmetry = match mb.mirrored {
        Some((mirrored_obs, action_mirror)) if cfg.symmetry_coef > 0.0 && averaged.is_none() => {
            let mut target = std::mem::take(&mut ws.target);
            for (t, m) in target.chunks_mut(a).zip(ws.mu.chunks(a)).take(rows) {
                action_mirror.apply(m, t);
            }
            let l = symmetry_loss_and_grad(
                ac,
                mirrored_obs,
                &target[..rows * a],
                rows,
                cfg.symmetry_coef,
                ws,
            );
            ws.target = target;
            l
        }
        _ if pull_on => cfg.symmetry_coef * pull_sum / rows as f64,
        _ => 0.0,
    };
    let n = rows as f64;
    let surrogate = surr_sum / n;
    let value = v_sum / n;
    LossStats {
        loss: surrogate + cfg.value_loss_coef * value - cfg.entropy_coef * entropy + symmetry,
        surrogate,
        value,
        entropy,
        kl: kl_sum / n,
        clip_fraction: clipped as f64 / n,
        symmetry,
    }
}

/// The symmetry loss λ·mean over rows of ‖μ(s_M) − target‖² for `rows` normalised
/// observations `mirrored_obs` (`rows×D`) and constant targets (`rows×A`), and its
/// gradient, **added** to `ac.grads` (the actor's weights only). Returns the loss.
pub fn symmetry_loss_and_grad<T: Real>(
    ac: &mut ActorCritic<T>,
    mirrored_obs: &[T],
    target: &[T],
    rows: usize,
    coef: f64,
    ws: &mut PpoWorkspace<T>,
) -> f64 {
    let a = ac.config().action_dim;
    let mut d_mu = std::mem::take(&mut ws.d_mu);
    let scale = T::from_f64(coef / rows as f64);
    let two = T::from_f64(2.0);
    let mut sum = 0.0f64;
    {
        let mu = ac.actor_forward(mirrored_obs, rows, &mut ws.ac);
        for i in 0..rows * a {
            let r = mu[i] - target[i];
            sum += (r * r).to_f64();
            d_mu[i] = two * scale * r;
        }
    }
    ac.actor_backward(mirrored_obs, rows, &d_mu[..rows * a], &mut ws.ac);
    ws.d_mu = d_mu;
    coef * sum / rows as f64
}

/// Averages of one update (all epochs and minibatches).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UpdateStats {
    /// Mean loss terms.
    pub mean: LossStats,
    /// Mean global gradient norm before clipping.
    pub grad_norm: f64,
    /// Learning rate after the update.
    pub learning_rate: f64,
}

/// A non-finite value found during the update; the offending step was **not** applied.
#[derive(Clone, Debug, PartialEq)]
pub struct NonFinite(pub String);

/// PPO optimiser state: Adam, the adaptive learning rate, and minibatch buffers.
#[derive(Clone, Debug)]
pub struct Ppo {
    /// Hyper-parameters.
    pub cfg: PpoConfig,
    /// Adam over all actor-critic parameters.
    pub optimizer: Adam<f32>,
    /// Current learning rate.
    pub learning_rate: f64,
    ws: PpoWorkspace<f32>,
    perm: Vec<usize>,
    mb_obs: Vec<f32>,
    mb_act: Vec<f32>,
    mb_mu: Vec<f32>,
    mb_logp: Vec<f32>,
    mb_adv: Vec<f32>,
    mb_ret: Vec<f32>,
    mb_val: Vec<f32>,
    mb_mirrored: Vec<f32>,
    action_mirror: Option<SignedPermutation>,
}

impl Ppo {
    /// Optimiser for `ac` and rollouts of `batch_size` transitions.
    pub fn new(cfg: PpoConfig, ac: &ActorCritic<f32>, batch_size: usize) -> Self {
        let mbs = batch_size.div_ceil(cfg.num_mini_batches.max(1));
        let (d, a) = (ac.config().obs_dim, ac.config().action_dim);
        Ppo {
            optimizer: Adam::new(ac.num_params(), cfg.adam.clone()),
            learning_rate: cfg.learning_rate,
            ws: PpoWorkspace::new(ac, mbs),
            perm: (0..batch_size).collect(),
            mb_obs: vec![0.0; mbs * d],
            mb_act: vec![0.0; mbs * a],
            mb_mu: vec![0.0; mbs * a],
            mb_logp: vec![0.0; mbs],
            mb_adv: vec![0.0; mbs],
            mb_ret: vec![0.0; mbs],
            mb_val: vec![0.0; mbs],
            mb_mirrored: Vec::new(),
            action_mirror: None,
            cfg,
        }
    }

    /// Turns the mirror on, for the symmetry loss or the mirror-averaged actor: M_a, the
    /// reflection of one action row. The rollout then has to carry the mirrored observations
    /// ([`RolloutStorage::obs_mirrored`]).
    pub fn set_action_mirror(&mut self, mirror: SignedPermutation) {
        self.mb_mirrored = vec![0.0; self.mb_obs.len()];
        self.action_mirror = Some(mirror);
    }

    /// Runs `num_learning_epochs × num_mini_batches` gradient steps on the rollout (returns and
    /// normalised advantages already computed). Minibatches are a fresh random permutation per
    /// epoch, drawn from `rng`.
    pub fn update<R: Rng + ?Sized>(
        &mut self,
        ac: &mut ActorCritic<f32>,
        st: &RolloutStorage,
        rng: &mut R,
    ) -> Result<UpdateStats, NonFinite> {
        let b = st.batch_size();
        let nmb = self.cfg.num_mini_batches.max(1);
        let mbs = b / nmb;
        let (d, a) = (st.obs_dim, st.action_dim);
        let mut acc = LossStats::default();
        let mut gn = 0.0;
        let mut count = 0usize;
        for _ in 0..self.cfg.num_learning_epochs {
            // Fresh permutation from the identity: depends only on the RNG (exact resume).
            self.perm.iter_mut().enumerate().for_each(|(i, p)| *p = i);
            for i in (1..b).rev() {
                let j = rng.random_range(0..=i);
                self.perm.swap(i, j);
            }
            for m in 0..nmb {
                let idx = &self.perm[m * mbs..(m + 1) * mbs];
                for (r, &k) in idx.iter().enumerate() {
                    self.mb_obs[r * d..(r + 1) * d].copy_from_slice(&st.obs[k * d..(k + 1) * d]);
                    self.mb_act[r * a..(r + 1) * a]
                        .copy_from_slice(&st.actions[k * a..(k + 1) * a]);
                    self.mb_mu[r * a..(r + 1) * a].copy_from_slice(&st.mu[k * a..(k + 1) * a]);
                    self.mb_logp[r] = st.log_probs[k];
                    self.mb_adv[r] = st.advantages[k];
                    self.mb_ret[r] = st.returns[k];
                    self.mb_val[r] = st.values[k];
                }
                let mirrored = match &self.action_mirror {
                    Some(m) if self.cfg.symmetry_coef > 0.0 || self.cfg.mirror_averaged_actor => {
                        for (r, &k) in idx.iter().enumerate() {
                            self.mb_mirrored[r * d..(r + 1) * d]
                                .copy_from_slice(&st.obs_mirrored[k * d..(k + 1) * d]);
                        }
                        Some((&self.mb_mirrored[..mbs * d], m))
                    }
                    _ => None,
                };
                let mb = MiniBatch {
                    rows: mbs,
                    obs: &self.mb_obs[..mbs * d],
                    actions: &self.mb_act[..mbs * a],
                    old_log_prob: &self.mb_logp[..mbs],
                    old_mu: &self.mb_mu[..mbs * a],
                    old_log_std: &st.log_std,
                    advantages: &self.mb_adv[..mbs],
                    returns: &self.mb_ret[..mbs],
                    old_values: &self.mb_val[..mbs],
                    mirrored,
                };
                let ls = ppo_loss_and_grad(ac, &mb, &self.cfg, &mut self.ws);
                if !ls.loss.is_finite() || !ls.kl.is_finite() {
                    return Err(NonFinite(format!("non-finite loss {ls:?}")));
                }
                if self.cfg.schedule == LrSchedule::Adaptive && self.cfg.desired_kl > 0.0 {
                    if ls.kl > 2.0 * self.cfg.desired_kl {
                        self.learning_rate = (self.learning_rate / 1.5).max(self.cfg.lr_min);
                    } else if ls.kl < 0.5 * self.cfg.desired_kl && ls.kl > 0.0 {
                        self.learning_rate = (self.learning_rate * 1.5).min(self.cfg.lr_max);
                    }
                }
                let norm = clip_grad_norm(&mut ac.grads, self.cfg.max_grad_norm);
                if !norm.is_finite() {
                    return Err(NonFinite(format!("non-finite gradient norm {norm}")));
                }
                self.optimizer
                    .step(&mut ac.params, &ac.grads, self.learning_rate);
                acc.loss += ls.loss;
                acc.surrogate += ls.surrogate;
                acc.value += ls.value;
                acc.entropy += ls.entropy;
                acc.kl += ls.kl;
                acc.clip_fraction += ls.clip_fraction;
                acc.symmetry += ls.symmetry;
                gn += norm;
                count += 1;
            }
        }
        let c = count.max(1) as f64;
        let mean = LossStats {
            loss: acc.loss / c,
            surrogate: acc.surrogate / c,
            value: acc.value / c,
            entropy: acc.entropy / c,
            kl: acc.kl / c,
            clip_fraction: acc.clip_fraction / c,
            symmetry: acc.symmetry / c,
        };
        if !ac.params_finite() {
            return Err(NonFinite("non-finite parameters after the update".into()));
        }
        Ok(UpdateStats {
            mean,
            grad_norm: gn / c,
            learning_rate: self.learning_rate,
        })
    }
}
