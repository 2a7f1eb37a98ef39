//! Small deterministic envs for tests and examples (no physics engine).

use crate::env::{ConstraintSpec, EnvMirror, SignedPermutation, StepView, VecEnv};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// N point masses in the plane, each reaching a random goal in the unit square.
///
/// * action: commanded velocity (2, clipped to ±1 m/s per axis); position `p += 0.1 s · v`;
/// * observation: `[g − p (2), p (2)]` in m;
/// * reward: `max(0, 1 − ‖p − g‖)` per step (≥ 0, as CaT wants);
/// * episodes of 32 steps (time-out, `truncated`); never `terminated`;
/// * optional soft constraint `speed`: violation `max(0, ‖v‖ − 0.5 m/s)`;
/// * a mirror y → −y ([`VecEnv::mirror`]; the square and the goals are symmetric), unless
///   `has_mirror` is cleared.
#[derive(Clone, Debug)]
pub struct PointMass {
    n: usize,
    pos: Vec<f32>,
    goal: Vec<f32>,
    t: Vec<u32>,
    obs: Vec<f32>,
    rew: Vec<f32>,
    viol: Vec<f32>,
    term: Vec<bool>,
    trunc: Vec<bool>,
    rng: ChaCha8Rng,
    specs: Vec<ConstraintSpec>,
    final_dist_sum: f64,
    final_count: u64,
    steps: u64,
    /// Emit a NaN reward at this global step (tests of the NaN guard).
    pub nan_at_step: Option<u64>,
    /// Whether [`VecEnv::mirror`] gives the reflection y → −y (true by default).
    pub has_mirror: bool,
}

/// Episode length of [`PointMass`] in policy steps.
pub const POINT_MASS_EPISODE: u32 = 32;
/// Speed limit of the constrained [`PointMass`], m/s.
pub const POINT_MASS_SPEED_LIMIT: f32 = 0.5;

impl PointMass {
    /// `n` envs, with the speed constraint if `constrained`.
    pub fn new(n: usize, constrained: bool) -> Self {
        let specs = if constrained {
            vec![ConstraintSpec::soft("speed", 0.2, 0.9)]
        } else {
            vec![]
        };
        let k = specs.len();
        let mut s = PointMass {
            n,
            pos: vec![0.0; 2 * n],
            goal: vec![0.0; 2 * n],
            t: vec![0; n],
            obs: vec![0.0; 4 * n],
            rew: vec![0.0; n],
            viol: vec![0.0; n * k],
            term: vec![false; n],
            trunc: vec![false; n],
            rng: ChaCha8Rng::seed_from_u64(0),
            specs,
            final_dist_sum: 0.0,
            final_count: 0,
            steps: 0,
            nan_at_step: None,
            has_mirror: true,
        };
        s.reset(0);
        s
    }
    fn reset_env(&mut self, e: usize) {
        for j in 0..2 {
            self.pos[2 * e + j] = self.rng.random_range(-1.0..1.0);
            self.goal[2 * e + j] = self.rng.random_range(-1.0..1.0);
        }
        self.t[e] = 0;
    }
    fn write_obs(&mut self, e: usize) {
        let o = &mut self.obs[4 * e..4 * e + 4];
        o[0] = self.goal[2 * e] - self.pos[2 * e];
        o[1] = self.goal[2 * e + 1] - self.pos[2 * e + 1];
        o[2] = self.pos[2 * e];
        o[3] = self.pos[2 * e + 1];
    }
}

impl VecEnv for PointMass {
    fn num_envs(&self) -> usize {
        self.n
    }
    fn obs_dim(&self) -> usize {
        4
    }
    fn action_dim(&self) -> usize {
        2
    }
    fn constraints(&self) -> &[ConstraintSpec] {
        &self.specs
    }
    fn reset(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        for e in 0..self.n {
            self.reset_env(e);
            self.write_obs(e);
        }
    }
    fn observations(&self) -> &[f32] {
        &self.obs
    }
    /// Each env's step counter drawn uniform in `[0, POINT_MASS_EPISODE)`.
    fn stagger_episodes(&mut self, seed: u64) -> Result<(), String> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for t in &mut self.t {
            *t = rng.random_range(0..POINT_MASS_EPISODE);
        }
        Ok(())
    }
    fn mirror(&self) -> Option<EnvMirror> {
        self.has_mirror.then(|| EnvMirror {
            // [g − p, p]: both y components negate; so does the commanded vy.
            observation: SignedPermutation {
                source: vec![0, 1, 2, 3],
                sign: vec![1.0, -1.0, 1.0, -1.0],
            },
            action: SignedPermutation {
                source: vec![0, 1],
                sign: vec![1.0, -1.0],
            },
        })
    }
    fn step(&mut self, actions: &[f32]) -> StepView<'_> {
        let k = self.specs.len();
        for e in 0..self.n {
            let vx = actions[2 * e].clamp(-1.0, 1.0);
            let vy = actions[2 * e + 1].clamp(-1.0, 1.0);
            self.pos[2 * e] += 0.1 * vx;
            self.pos[2 * e + 1] += 0.1 * vy;
            let dx = self.pos[2 * e] - self.goal[2 * e];
            let dy = self.pos[2 * e + 1] - self.goal[2 * e + 1];
            let dist = (dx * dx + dy * dy).sqrt();
            self.rew[e] = (1.0 - dist).max(0.0);
            if self.nan_at_step == Some(self.steps) {
                self.rew[e] = f32::NAN;
            }
            if k > 0 {
                self.viol[e] = ((vx * vx + vy * vy).sqrt() - POINT_MASS_SPEED_LIMIT).max(0.0);
            }
            self.t[e] += 1;
            self.term[e] = false;
            self.trunc[e] = self.t[e] >= POINT_MASS_EPISODE;
            if self.trunc[e] {
                self.final_dist_sum += dist as f64;
                self.final_count += 1;
                self.reset_env(e);
            }
            self.write_obs(e);
        }
        self.steps += 1;
        StepView {
            obs: &self.obs,
            rewards: &self.rew,
            violations: &self.viol,
            terminated: &self.term,
            truncated: &self.trunc,
        }
    }
    fn episode_info(&mut self) -> Vec<(String, f64)> {
        let out = if self.final_count > 0 {
            vec![(
                "final_distance_m".to_string(),
                self.final_dist_sum / self.final_count as f64,
            )]
        } else {
            vec![]
        };
        self.final_dist_sum = 0.0;
        self.final_count = 0;
        out
    }
    fn save_state(&self) -> Option<Vec<u8>> {
        let mut b = Vec::new();
        for v in self.pos.iter().chain(&self.goal).chain(&self.obs) {
            b.extend_from_slice(&v.to_le_bytes());
        }
        for t in &self.t {
            b.extend_from_slice(&t.to_le_bytes());
        }
        b.extend_from_slice(&self.rng.get_seed());
        b.extend_from_slice(&self.rng.get_stream().to_le_bytes());
        b.extend_from_slice(&self.rng.get_word_pos().to_le_bytes());
        b.extend_from_slice(&self.steps.to_le_bytes());
        Some(b)
    }
    fn load_state(&mut self, s: &[u8]) -> Result<(), String> {
        let n = self.n;
        let want = (2 * n + 2 * n + 4 * n + n) * 4 + 32 + 8 + 16 + 8;
        if s.len() != want {
            return Err(format!(
                "point-mass state is {} bytes, expected {want} for {n} envs",
                s.len()
            ));
        }
        let f = |i: usize| f32::from_le_bytes(s[4 * i..4 * i + 4].try_into().unwrap());
        let mut i = 0;
        for v in self
            .pos
            .iter_mut()
            .chain(self.goal.iter_mut())
            .chain(self.obs.iter_mut())
        {
            *v = f(i);
            i += 1;
        }
        for t in self.t.iter_mut() {
            *t = u32::from_le_bytes(s[4 * i..4 * i + 4].try_into().unwrap());
            i += 1;
        }
        let o = 4 * i;
        self.rng = ChaCha8Rng::from_seed(s[o..o + 32].try_into().unwrap());
        self.rng
            .set_stream(u64::from_le_bytes(s[o + 32..o + 40].try_into().unwrap()));
        self.rng
            .set_word_pos(u128::from_le_bytes(s[o + 40..o + 56].try_into().unwrap()));
        self.steps = u64::from_le_bytes(s[o + 56..o + 64].try_into().unwrap());
        Ok(())
    }
}
