//! Deployment path: raw observation(s) in, deterministic action mean out, no allocation.

use crate::io::{load_policy, FileError};
use crate::mlp::MlpWorkspace;
use crate::{ActorCritic, RunningNorm};
use std::path::Path;

/// A frozen policy with its normaliser and preallocated buffers, for evaluation and playback.
/// Returns the Gaussian mean μ(s) (no sampling), as rsl_rl's `act_inference`.
#[derive(Clone, Debug)]
pub struct InferencePolicy {
    ac: ActorCritic<f32>,
    norm: RunningNorm,
    ws: MlpWorkspace<f32>,
    obs_buf: Vec<f32>,
}

impl InferencePolicy {
    /// Wraps a trained network and normaliser; batches of up to `max_rows` are accepted.
    pub fn new(ac: ActorCritic<f32>, norm: RunningNorm, max_rows: usize) -> Self {
        assert_eq!(
            norm.dim(),
            ac.config().obs_dim,
            "normaliser width differs from obs_dim"
        );
        let ws = ac.actor().workspace(max_rows);
        let obs_buf = vec![0.0; max_rows * ac.config().obs_dim];
        InferencePolicy {
            ac,
            norm,
            ws,
            obs_buf,
        }
    }
    /// Loads a policy file (see [`crate::io`]).
    pub fn load(path: &Path, max_rows: usize) -> Result<Self, FileError> {
        let (ac, norm) = load_policy(path)?;
        Ok(Self::new(ac, norm, max_rows))
    }
    /// Observation width.
    pub fn obs_dim(&self) -> usize {
        self.ac.config().obs_dim
    }
    /// Action width.
    pub fn action_dim(&self) -> usize {
        self.ac.config().action_dim
    }
    /// Actions for `obs.len() / obs_dim` raw observations (`rows×action_dim`).
    pub fn act(&mut self, obs: &[f32]) -> &[f32] {
        let d = self.obs_dim();
        let rows = obs.len() / d;
        assert_eq!(
            rows * d,
            obs.len(),
            "observation length is not a multiple of obs_dim"
        );
        assert!(
            rows <= self.ws.max_rows(),
            "batch larger than the policy's max_rows"
        );
        let buf = &mut self.obs_buf[..rows * d];
        self.norm.normalize(obs, buf);
        self.ac
            .actor()
            .forward(self.ac.actor_params(), buf, rows, &mut self.ws)
    }
}
