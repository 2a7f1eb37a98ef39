//! Deployment path: raw observation(s) in, deterministic action mean out, no allocation.

use crate::io::{policy_from_safetensors, FileError, SafeTensors};
use crate::mirror::{average_with_mirror, PolicyMirror};
use crate::mlp::MlpWorkspace;
use crate::{ActorCritic, RunningNorm};
use std::path::Path;

/// A frozen policy with its normaliser and preallocated buffers, for evaluation and playback.
/// Returns the Gaussian mean μ(s) (no sampling), as rsl_rl's `act_inference`; with a mirror
/// ([`InferencePolicy::with_mirror`]), the mean averaged with its mirror image,
/// ½ (μ(o) + M_a μ(M_o o)).
#[derive(Clone, Debug)]
pub struct InferencePolicy {
    ac: ActorCritic<f32>,
    norm: RunningNorm,
    ws: MlpWorkspace<f32>,
    obs_buf: Vec<f32>,
    mirror: Option<MirrorPass>,
}

/// The mirror and the buffers of its second pass.
#[derive(Clone, Debug)]
struct MirrorPass {
    maps: PolicyMirror,
    /// M_o o, raw, `max_rows × obs_dim`.
    obs: Vec<f32>,
    /// μ(o) of the first pass, then the averaged actions, `max_rows × action_dim`.
    actions: Vec<f32>,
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
            mirror: None,
        }
    }
    /// The policy averaged with its mirror image: `act` then returns
    /// ½ (μ(o) + M_a μ(M_o o)), two passes of the network. Refuses maps that do not fit the
    /// network's widths or are not their own inverses.
    pub fn with_mirror(mut self, maps: PolicyMirror) -> Result<Self, String> {
        maps.validate(self.obs_dim(), self.action_dim())?;
        let rows = self.ws.max_rows();
        self.mirror = Some(MirrorPass {
            obs: vec![0.0; rows * self.obs_dim()],
            actions: vec![0.0; rows * self.action_dim()],
            maps,
        });
        Ok(self)
    }
    /// The mirror the policy is averaged with, if any.
    pub fn mirror(&self) -> Option<&PolicyMirror> {
        self.mirror.as_ref().map(|m| &m.maps)
    }
    /// Builds the policy from a policy file's tensors, with its mirror if it holds one.
    pub fn from_safetensors(st: &SafeTensors, max_rows: usize) -> Result<Self, FileError> {
        let (ac, norm) = policy_from_safetensors(st, None)?;
        let (d, a) = (ac.config().obs_dim, ac.config().action_dim);
        let policy = Self::new(ac, norm, max_rows);
        match PolicyMirror::from_safetensors(st, d, a)? {
            Some(maps) => policy.with_mirror(maps).map_err(FileError::Corrupt),
            None => Ok(policy),
        }
    }
    /// Loads a policy file (see [`crate::io`]), with its mirror if it holds one.
    pub fn load(path: &Path, max_rows: usize) -> Result<Self, FileError> {
        let st = SafeTensors::read(path)?;
        Self::from_safetensors(&st, max_rows).map_err(|e| e.at(path))
    }
    /// The network and normaliser it runs (without the mirror), to write them elsewhere.
    pub fn network(&self) -> (&ActorCritic<f32>, &RunningNorm) {
        (&self.ac, &self.norm)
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
        let (actor, params) = (self.ac.actor(), self.ac.actor_params());
        let Some(m) = &mut self.mirror else {
            return actor.forward(params, buf, rows, &mut self.ws);
        };
        let a = self.ac.config().action_dim;
        let actions = &mut m.actions[..rows * a];
        actions.copy_from_slice(actor.forward(params, buf, rows, &mut self.ws));
        let mirrored = &mut m.obs[..rows * d];
        for (out, row) in mirrored.chunks_exact_mut(d).zip(obs.chunks_exact(d)) {
            m.maps.observation.apply(row, out);
        }
        self.norm.normalize(mirrored, buf);
        let reflected = actor.forward(params, buf, rows, &mut self.ws);
        average_with_mirror(actions, reflected, &m.maps.action);
        actions
    }
}
