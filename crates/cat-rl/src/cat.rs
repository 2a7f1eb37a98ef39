//! Constraints as Terminations (Chane-Sane et al., 2024): each constraint's violation becomes a
//! probability of terminating the episode, which PPO sees as a float `done` and as a reward
//! scale `(1 − δ)`.

use crate::env::ConstraintSpec;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// CaT settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CatConfig {
    /// Apply CaT to soft constraints. `false` gives plain PPO (soft violations only logged);
    /// hard constraints always give δ = 1.
    pub enabled: bool,
    /// Polyak factor τ of the running batch-max violation: `c_max ← τ·c_max + (1−τ)·max_batch c`.
    pub tau: f32,
    /// Fraction of `max_iterations` after which soft p reaches `p_max` (the paper: 0.6).
    pub curriculum_fraction: f32,
    /// The baseline of "constraints as penalties": with `enabled = false`, each step's reward
    /// loses `penalty_weight · Σ_soft p_i·clip(c_i/c_max,i, 0, 1)`, the same normalised
    /// violations CaT would turn into δ. 0 (the default) adds no penalty.
    pub penalty_weight: f32,
    /// Names of soft constraints that stay penalties (at `penalty_weight`) while CaT is on
    /// for the others. Empty (the default): CaT for every soft constraint.
    ///
    /// Why: a soft termination also cuts the horizon, since GAE discounts by γ·(1 − δ), and
    /// the base speed and tilt limits are what walking breaks. Measured with those two as
    /// penalties, the policy still stopped walking to far targets (models/TRAINING_LOG.md,
    /// section 14); the switch stays for other splits.
    pub as_penalties: Vec<String>,
    /// The `p_max` of named soft constraints, in place of the env's (SPEC §5). Empty (the
    /// default): the env's. The curriculum rises from `p_min` to these, and a resumed run may
    /// change them (the constraints' names and kinds must still match the checkpoint's).
    ///
    /// Why: SPEC's base-speed maximum is 0.25, and a policy trained on from a good start
    /// breaks base speed and tilt first (models/TRAINING_LOG.md, section 31); this makes
    /// breaking them dearer without redefining the constraints the evaluation measures.
    pub p_max: BTreeMap<String, f32>,
}

impl Default for CatConfig {
    fn default() -> Self {
        CatConfig {
            enabled: true,
            tau: 0.95,
            curriculum_fraction: 0.6,
            penalty_weight: 0.0,
            as_penalties: Vec::new(),
            p_max: BTreeMap::new(),
        }
    }
}

impl CatConfig {
    /// Every name in `as_penalties` must be a soft constraint of `specs`, listed once; every
    /// name in `p_max` a soft constraint, with a maximum in `[p_min, 1]`.
    pub fn validate(&self, specs: &[ConstraintSpec]) -> Result<(), String> {
        for (k, name) in self.as_penalties.iter().enumerate() {
            soft_named(specs, "cat.as_penalties", name)?;
            if self.as_penalties[..k].contains(name) {
                return Err(format!("cat.as_penalties: {name:?} is listed twice"));
            }
        }
        for (name, &p) in &self.p_max {
            let spec = soft_named(specs, "cat.p_max", name)?;
            if !(spec.p_min..=1.0).contains(&p) {
                return Err(format!(
                    "cat.p_max: {name:?} = {p} must be in [p_min = {}, 1]",
                    spec.p_min
                ));
            }
        }
        Ok(())
    }

    /// `specs` with the `p_max` of this config in place of theirs (names it does not list keep
    /// their own). Validate first.
    pub fn apply_p_max(&self, mut specs: Vec<ConstraintSpec>) -> Vec<ConstraintSpec> {
        for s in &mut specs {
            if let Some(&p) = self.p_max.get(&s.name) {
                s.p_max = p;
            }
        }
        specs
    }
}

/// The soft constraint called `name`, or an error that says which setting (`field`) named it.
fn soft_named<'a>(
    specs: &'a [ConstraintSpec],
    field: &str,
    name: &str,
) -> Result<&'a ConstraintSpec, String> {
    match specs.iter().find(|s| s.name == name) {
        None => {
            let known: Vec<&str> = specs.iter().map(|s| s.name.as_str()).collect();
            Err(format!(
                "{field}: no constraint named {name:?} (known: {})",
                known.join(", ")
            ))
        }
        Some(s) if s.hard => Err(format!(
            "{field}: {name:?} is a hard constraint; only soft ones can be named here"
        )),
        Some(s) => Ok(s),
    }
}

/// Curriculum value of a soft constraint's maximum probability at `iteration` of
/// `max_iterations`: linear from `p_min` (iteration 0) to `p_max` (at `fraction` of training),
/// constant after.
pub fn curriculum_p(
    spec: &ConstraintSpec,
    iteration: usize,
    max_iterations: usize,
    fraction: f32,
) -> f32 {
    if spec.hard {
        return 1.0;
    }
    let end = fraction as f64 * max_iterations as f64;
    let s = if end <= 0.0 {
        1.0
    } else {
        (iteration as f64 / end).min(1.0)
    };
    (spec.p_min as f64 + (spec.p_max as f64 - spec.p_min as f64) * s) as f32
}

/// Per-constraint statistics over one iteration's rollout.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct ConstraintStats {
    /// Constraint name.
    pub name: String,
    /// Fraction of env steps with c > 0.
    pub violation_rate: f64,
    /// Mean termination probability p_i over env steps.
    pub mean_p: f64,
    /// Running max c_max at the end of the rollout.
    pub running_max: f64,
    /// Curriculum p_max in force during the rollout.
    pub p_max_now: f64,
}

/// Turns raw violations into per-env termination probabilities δ and keeps the statistics.
#[derive(Clone, Debug, PartialEq)]
pub struct ConstraintManager {
    specs: Vec<ConstraintSpec>,
    cfg: CatConfig,
    running_max: Vec<f32>,
    /// Per constraint: whether c_max has been seeded by a first batch.
    seeded: Vec<bool>,
    p_now: Vec<f32>,
    viol_count: Vec<u64>,
    p_sum: Vec<f64>,
    samples: u64,
    penalties: Vec<f32>,
    /// Per constraint: whether it terminates (δ) rather than taxes the reward.
    terminates: Vec<bool>,
}

impl ConstraintManager {
    /// A manager for these constraints (curriculum at iteration 0). Names in
    /// `cfg.as_penalties` that match no soft constraint are ignored here; the runner checks
    /// them first with [`CatConfig::validate`].
    pub fn new(specs: Vec<ConstraintSpec>, cfg: CatConfig) -> Self {
        let k = specs.len();
        let terminates = specs
            .iter()
            .map(|s| s.hard || (cfg.enabled && !cfg.as_penalties.contains(&s.name)))
            .collect();
        let p_now = specs
            .iter()
            .map(|s| if s.hard { 1.0 } else { s.p_min })
            .collect();
        ConstraintManager {
            specs,
            cfg,
            running_max: vec![0.0; k],
            seeded: vec![false; k],
            p_now,
            viol_count: vec![0; k],
            p_sum: vec![0.0; k],
            samples: 0,
            penalties: Vec::new(),
            terminates,
        }
    }
    /// The constraints.
    pub fn specs(&self) -> &[ConstraintSpec] {
        &self.specs
    }
    /// Running maxima c_max (all 0 before the first batch).
    pub fn running_max(&self) -> &[f32] {
        &self.running_max
    }
    /// Whether every c_max has been seeded by a first batch.
    pub fn is_initialized(&self) -> bool {
        self.seeded.iter().all(|s| *s)
    }
    /// Restores c_max (checkpoint resume) for the first `v.len()` constraints. Those after
    /// them start unseeded, at 0, as in a fresh run: their first batch seeds them. Why: a
    /// resume may add constraints at the end of the list (the runner checks that the saved
    /// list is a prefix of the env's), and the saved maxima are of the others.
    pub fn set_running_max(&mut self, v: &[f32], initialized: bool) {
        assert!(
            v.len() <= self.running_max.len(),
            "more maxima than constraints"
        );
        self.running_max.fill(0.0);
        self.running_max[..v.len()].copy_from_slice(v);
        self.seeded.fill(false);
        self.seeded[..v.len()].fill(initialized);
    }
    /// Current curriculum maxima p_max,i(t).
    pub fn p_now(&self) -> &[f32] {
        &self.p_now
    }
    /// Sets the curriculum for `iteration` of `max_iterations` (call once per iteration).
    pub fn set_progress(&mut self, iteration: usize, max_iterations: usize) {
        for (p, s) in self.p_now.iter_mut().zip(&self.specs) {
            *p = curriculum_p(s, iteration, max_iterations, self.cfg.curriculum_fraction);
        }
    }

    /// For one batch (`violations` is `N×K`), updates c_max with the batch max, then writes
    /// `δ_n = max_i p_i` into `delta` (`N`), where soft `p_i = p_max,i(t)·clip(c_i/c_max,i, 0, 1)`
    /// and hard `p_i = 1` if `c_i > 0`.
    ///
    /// The first batch seeds `c_max` with its own maximum (no decay from 0); `c_max` is updated
    /// before it is used, so a batch is always scaled by a maximum that includes it.
    pub fn compute(&mut self, violations: &[f32], delta: &mut [f32]) {
        let k = self.specs.len();
        let n = delta.len();
        self.penalties.clear();
        self.penalties.resize(n, 0.0);
        if k == 0 {
            delta.iter_mut().for_each(|d| *d = 0.0);
            return;
        }
        assert_eq!(violations.len(), n * k, "violations must be N×K");
        for i in 0..k {
            let bmax = (0..n).map(|e| violations[e * k + i]).fold(0.0f32, f32::max);
            self.running_max[i] = if self.seeded[i] {
                self.cfg.tau * self.running_max[i] + (1.0 - self.cfg.tau) * bmax
            } else {
                bmax
            };
        }
        self.seeded.fill(true);
        for e in 0..n {
            let row = &violations[e * k..(e + 1) * k];
            let mut d = 0.0f32;
            let mut penalty = 0.0f32;
            for i in 0..k {
                let c = row[i];
                let violated = c > 0.0;
                let p = if !violated {
                    0.0
                } else if self.specs[i].hard {
                    1.0
                } else {
                    self.p_now[i] * (c / self.running_max[i].max(f32::MIN_POSITIVE)).min(1.0)
                };
                self.viol_count[i] += violated as u64;
                self.p_sum[i] += p as f64;
                if self.terminates[i] {
                    d = d.max(p);
                } else {
                    penalty += p;
                }
            }
            delta[e] = d;
            self.penalties[e] = self.cfg.penalty_weight * penalty;
        }
        self.samples += n as u64;
    }

    /// Per env, the penalty of the last [`ConstraintManager::compute`] call, to subtract from
    /// the reward: `penalty_weight` times the summed p of the soft constraints that do not
    /// terminate (all of them with CaT off, those in `as_penalties` with it on).
    pub fn penalties(&self) -> &[f32] {
        &self.penalties
    }

    /// Statistics since the last call (violation rate, mean p, c_max, p_max), then resets them.
    pub fn take_stats(&mut self) -> Vec<ConstraintStats> {
        let s = self.samples.max(1) as f64;
        let out = (0..self.specs.len())
            .map(|i| ConstraintStats {
                name: self.specs[i].name.clone(),
                violation_rate: self.viol_count[i] as f64 / s,
                mean_p: self.p_sum[i] / s,
                running_max: self.running_max[i] as f64,
                p_max_now: self.p_now[i] as f64,
            })
            .collect();
        self.viol_count.iter_mut().for_each(|v| *v = 0);
        self.p_sum.iter_mut().for_each(|v| *v = 0.0);
        self.samples = 0;
        out
    }
}
