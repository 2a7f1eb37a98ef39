//! Reward terms of the lunar reach task (SPEC §4). Each is a small pure
//! function of SI quantities, non-negative, so that ending an episode early can
//! never pay: a terminated episode simply stops collecting.

use serde::{Deserialize, Serialize};

use super::check_bounded_below;
use super::stance::StanceMatch;

/// Which form of the gated base term to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GateForm {
    /// r_pose · ((1 − g) + g · min(r_base, 1)): full pose reward once the base is
    /// within r of the target, a pull towards it from farther away (the paper's
    /// stated intent; continuous in d_base).
    IntentPreserving,
    /// r_pose · g · r_base, as printed in the paper: it vanishes once the base is
    /// inside r, against the paper's own stated intent. Kept for comparison.
    Printed,
}

/// Weights and kernel widths of every reward term.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardConfig {
    /// Weight of the gated pose term.
    pub pose_weight: f32,
    /// σ_pos of r_pos = exp(−e_pos/σ_pos), with e_pos the squared position error, m².
    pub sigma_pos: f32,
    /// σ_rot of r_rot = exp(−e_rot/σ_rot), with e_rot the rotation error angle, rad.
    pub sigma_rot: f32,
    /// Form of the base gate.
    pub gate: GateForm,
    /// Radius r within which the base counts as close enough to the target, m.
    pub base_radius: f32,
    /// Steepness k of the gate sigmoid g = σ(k (d_base − r)), 1/m.
    pub gate_steepness: f32,
    /// Length scale of r_base = exp(−(d_base − r)/scale), m.
    pub base_scale: f32,
    /// Distance, m, by which the point that d_base is measured to (for the gate, r_base and
    /// the approach term) lies behind the target's position, along the heading that faces
    /// the target orientation. 0, the default, is the paper's d_base, to the target itself.
    /// Why it exists: a base anywhere within r of the target earns the whole gated term,
    /// while the default posture gives the target orientation from a base that faces it
    /// with the target 0.32 m ahead. Tried at 0.32 m, it made the reach and the orientation
    /// worse (TRAINING_LOG §22).
    pub base_stance_offset: f32,
    /// Measure d_base (for the gate, r_base, the approach term and the waiting servo) to the
    /// nearest stance that admits the target's pose ([`super::stance`], nearest as
    /// d_stance counts it), horizontally, instead of to the target; where the target admits
    /// none, to the point `base_stance_offset` gives. Off by default (the paper's d_base).
    /// Why: with d_base to the target, any base within r earns the whole gated term, and
    /// the far targets' bases stop where the arm's best is 7 cm off (TRAINING_LOG §25).
    /// With it on, r is the distance from a stance within which the pose pays in full, so
    /// it wants a radius of a stance's spacing (0.1 m), not of the arm's reach.
    pub base_to_stance: bool,
    /// Weight of the leg power term.
    pub power_legs_weight: f32,
    /// μ_legs of exp(−P_legs/μ), W.
    pub power_legs_scale: f32,
    /// Weight of the arm power term.
    pub power_arm_weight: f32,
    /// μ_arm of exp(−P_arm/μ), W.
    pub power_arm_scale: f32,
    /// Weight of the leg action-rate term exp(−‖Δa_legs‖/scale).
    pub action_rate_legs_weight: f32,
    /// Weight of the arm action-rate term.
    pub action_rate_arm_weight: f32,
    /// Scale of the action-rate kernels (action units).
    pub action_rate_scale: f32,
    /// Weight of the approach term (0 = off, the paper's set of terms).
    pub approach_weight: f32,
    /// Base speed towards the target at which the approach term saturates, m/s.
    /// Below the base-speed constraint's limit, so that the term never pays for
    /// a violation.
    pub approach_speed: f32,
    /// Weight of the additive position term exp(−e_pos/σ_pos) (0 = off, the
    /// paper's set of terms).
    pub position_weight: f32,
    /// Weight of the additive orientation term exp(−e_rot/orientation_sigma) (0 = off,
    /// the paper's set of terms).
    pub orientation_weight: f32,
    /// Kernel width of the orientation term, rad. Fixed, not scheduled: the term is there
    /// to pay for turning the wrist while the error is still large, which the scheduled
    /// σ_rot does not once it has tightened.
    pub orientation_sigma: f32,
    /// Weight of the additive heading term exp(−|Δψ|/heading_sigma), Δψ the base's yaw
    /// from the one that faces the target orientation (0 = off, the paper's set of terms).
    pub heading_weight: f32,
    /// Kernel width of the heading term, rad.
    pub heading_sigma: f32,
    /// Weight of the additive stance term exp(−d_stance/stance_scale), d_stance the base's
    /// distance to the nearest stance from which the arm can give the target's pose
    /// ([`super::stance`]; 0 = off, the paper's set of terms). Why: from more than half of
    /// the final stances of the trained policies no such pose exists (TRAINING_LOG §23).
    pub stance_weight: f32,
    /// Length scale of the stance term, m.
    pub stance_scale: f32,
    /// How far a yaw mismatch of 1 rad counts in d_stance, m/rad.
    pub stance_yaw_length: f32,
    /// Rotation error a stance may leave the arm, rad (8.1°, the paper's figure).
    pub stance_rotation_tolerance: f32,
    /// Height error a stance may leave the arm, m.
    pub stance_height_tolerance: f32,
    /// Arm joint samples in the stance table, built once per pool.
    pub stance_samples: usize,
    /// Most arm samples kept per target, each turned through the waist's range into an arc
    /// of stances.
    pub stance_count: usize,
    /// Weight of the additive calf-clearance term, the mean over the calves of
    /// min(1, max(0, c/calf_clearance_height)), c a calf's clearance over the terrain, m
    /// ([`crate::world::World::calf_clearances`]; 0 = off, the paper's set of terms).
    /// Why: a calf on the terrain ends most of the episodes that end early, and CaT's
    /// contact constraint only sees it once it touches (TRAINING_LOG §38); this pays,
    /// before that, for keeping the shins clear.
    pub calf_clearance_weight: f32,
    /// Clearance at and above which a calf earns its whole share of the term, m.
    pub calf_clearance_height: f32,
    /// Weight of the additive support term, paid on each policy step that ends with a foot
    /// pushing on the terrain (0 = off, the paper's set of terms). Why: the foot-force std
    /// is stage 1's largest miss, and its breaks are landings, 1.75–3.8 m·g on the feet,
    /// of a walk that has no foot on the terrain on 17 % of its steps (TRAINING_LOG §46);
    /// a standing robot cannot break the limit. This pays for a gait without flight.
    /// Measured (§46): at 4 it halved the flight and took the std from 19.9 to 14.6 % of
    /// the time within 200 iterations, at 1.0 cm and 2.5° of the error; off in every preset.
    pub support_weight: f32,
    /// Stepwise tightening of σ_pos and σ_rot as the final errors fall.
    pub sigma_schedule: SigmaSchedule,
}

/// The authors' σ schedule: a wide kernel first, so that a far target still pays,
/// then sharper kernels as the policy gets close, so that precision pays.
///
/// The pool keeps an exponential moving average of the final errors of finished
/// episodes; once the average falls below a step's threshold, that step's σ
/// applies (σ only ever tightens). Disabled by default: a fixed σ keeps the
/// reward a plain function of the state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SigmaSchedule {
    /// Switch.
    pub enabled: bool,
    /// Steps `[threshold on the mean squared final position error (m²), σ_pos (m²)]`.
    pub pos: Vec<[f32; 2]>,
    /// Steps `[threshold on the mean final orientation error (rad), σ_rot (rad)]`.
    pub rot: Vec<[f32; 2]>,
    /// Weight of each finished episode in the moving average.
    pub smoothing: f32,
}

impl Default for SigmaSchedule {
    /// The authors' ranges: σ_pos 0.5 → 0.025 as e² falls below 1.0 … 0.05, σ_rot
    /// 0.5 → 0.05 as the angle falls below 1.57 … 0.1 rad (start from
    /// `sigma_pos = 0.5`, `sigma_rot = 0.5`).
    fn default() -> Self {
        Self {
            enabled: false,
            pos: vec![
                [1.0, 0.4],
                [0.5, 0.25],
                [0.2, 0.1],
                [0.1, 0.05],
                [0.05, 0.025],
            ],
            rot: vec![
                [1.57, 0.4],
                [1.0, 0.3],
                [0.5, 0.2],
                [0.25, 0.1],
                [0.1, 0.05],
            ],
            smoothing: 0.02,
        }
    }
}

impl SigmaSchedule {
    /// The σ that applies at a mean error `mean` given the current σ: the
    /// tightest step whose threshold the mean is below, never looser than `current`.
    pub fn tighten(steps: &[[f32; 2]], mean: f32, current: f32) -> f32 {
        steps
            .iter()
            .filter(|[threshold, _]| mean < *threshold)
            .map(|[_, sigma]| *sigma)
            .fold(current, f32::min)
    }
}

impl Default for RewardConfig {
    /// The authors' figures (SPEC §4), with σ_pos at the middle of their schedule.
    fn default() -> Self {
        Self {
            pose_weight: 5.0,
            sigma_pos: 0.1,
            sigma_rot: 0.5,
            gate: GateForm::IntentPreserving,
            base_radius: 0.6,
            gate_steepness: 10.0,
            base_scale: 0.5,
            base_stance_offset: 0.0,
            base_to_stance: false,
            power_legs_weight: 0.5,
            power_legs_scale: 450.0,
            power_arm_weight: 0.2,
            power_arm_scale: 20.0,
            action_rate_legs_weight: 0.2,
            action_rate_arm_weight: 0.25,
            action_rate_scale: 0.25,
            approach_weight: 0.0,
            approach_speed: 0.2,
            position_weight: 0.0,
            orientation_weight: 0.0,
            orientation_sigma: 1.0,
            heading_weight: 0.0,
            heading_sigma: 0.5,
            stance_weight: 0.0,
            stance_scale: 0.1,
            stance_yaw_length: 0.3,
            stance_rotation_tolerance: 0.1414,
            stance_height_tolerance: 0.03,
            stance_samples: 200_000,
            stance_count: 256,
            calf_clearance_weight: 0.0,
            calf_clearance_height: 0.05,
            support_weight: 0.0,
            sigma_schedule: SigmaSchedule::default(),
        }
    }
}

impl RewardConfig {
    /// How the stance term chooses its stances ([`super::stance::StanceTable::candidates`]).
    pub fn stance_match(&self) -> StanceMatch {
        StanceMatch {
            rotation_tolerance: self.stance_rotation_tolerance,
            height_tolerance: self.stance_height_tolerance,
            count: self.stance_count,
        }
    }

    /// Kernel widths and scales must be positive, weights non-negative.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("sigma_pos", self.sigma_pos),
            ("sigma_rot", self.sigma_rot),
            ("base_scale", self.base_scale),
            ("power_legs_scale", self.power_legs_scale),
            ("power_arm_scale", self.power_arm_scale),
            ("action_rate_scale", self.action_rate_scale),
            ("approach_speed", self.approach_speed),
            ("orientation_sigma", self.orientation_sigma),
            ("heading_sigma", self.heading_sigma),
            ("stance_scale", self.stance_scale),
            ("stance_rotation_tolerance", self.stance_rotation_tolerance),
            ("stance_height_tolerance", self.stance_height_tolerance),
            ("calf_clearance_height", self.calf_clearance_height),
        ];
        check_bounded_below("reward", &positive, 0.0, false)?;
        let weights = [
            ("pose_weight", self.pose_weight),
            ("power_legs_weight", self.power_legs_weight),
            ("power_arm_weight", self.power_arm_weight),
            ("action_rate_legs_weight", self.action_rate_legs_weight),
            ("action_rate_arm_weight", self.action_rate_arm_weight),
            ("approach_weight", self.approach_weight),
            ("position_weight", self.position_weight),
            ("orientation_weight", self.orientation_weight),
            ("heading_weight", self.heading_weight),
            ("stance_weight", self.stance_weight),
            ("calf_clearance_weight", self.calf_clearance_weight),
            ("support_weight", self.support_weight),
            ("stance_yaw_length", self.stance_yaw_length),
            ("base_radius", self.base_radius),
            ("gate_steepness", self.gate_steepness),
            ("base_stance_offset", self.base_stance_offset),
        ];
        check_bounded_below("reward", &weights, 0.0, true)?;
        let s = &self.sigma_schedule;
        let steps_ok = s
            .pos
            .iter()
            .chain(&s.rot)
            .all(|[t, sigma]| *t > 0.0 && *sigma > 0.0);
        if !(steps_ok && s.smoothing > 0.0 && s.smoothing <= 1.0) {
            return Err(
                "reward.sigma_schedule: thresholds and sigmas must be > 0, smoothing in (0, 1]"
                    .into(),
            );
        }
        Ok(())
    }
}

/// r_pos · r_rot: the product, so a smaller position error never buys back a
/// worse orientation. `e_pos2` is the squared position error (m²), `e_rot` the
/// rotation error angle (rad).
pub fn pose_reward(e_pos2: f32, e_rot: f32, sigma_pos: f32, sigma_rot: f32) -> f32 {
    position_reward(e_pos2, sigma_pos) * (-e_rot / sigma_rot).exp()
}

/// The base gate g = σ(k (d_base − r)): 0 when the base is well inside r of the
/// target, 1 well outside.
pub fn base_gate(d_base: f32, radius: f32, steepness: f32) -> f32 {
    1.0 / (1.0 + (-steepness * (d_base - radius)).exp())
}

/// The gated pose term (before its weight): `r_pose` combined with the base
/// distance `d_base` (m, horizontal) as `cfg.gate` says.
pub fn task_reward(r_pose: f32, d_base: f32, cfg: &RewardConfig) -> f32 {
    let g = base_gate(d_base, cfg.base_radius, cfg.gate_steepness);
    let r_base = (-(d_base - cfg.base_radius) / cfg.base_scale).exp();
    match cfg.gate {
        GateForm::IntentPreserving => r_pose * ((1.0 - g) + g * r_base.min(1.0)),
        GateForm::Printed => r_pose * g * r_base,
    }
}

/// The approach term (before its weight): the base's horizontal speed towards
/// the target, `speed_towards` (m/s, negative when moving away), as a fraction
/// of `cfg.approach_speed`, clipped to [0, 1], times the base gate at `d_base`
/// (m). It pays for walking towards a target that is out of the arm's reach,
/// and fades to nothing once the base is within `base_radius`.
///
/// Why: the pose term pays for walking only through r_pos, which is tiny while
/// the target is far, so a policy that has not yet found a gait sees almost no
/// signal for one. This dense, non-negative term gives it one; it is off by
/// default because the paper's reward has no such term.
pub fn approach_reward(speed_towards: f32, d_base: f32, cfg: &RewardConfig) -> f32 {
    let g = base_gate(d_base, cfg.base_radius, cfg.gate_steepness);
    g * (speed_towards / cfg.approach_speed).clamp(0.0, 1.0)
}

/// The position term (before its weight): exp(−e_pos2/σ_pos), the position
/// kernel of r_pose on its own, with `e_pos2` the squared position error (m²).
///
/// Why: in r_pose = r_pos · r_rot the position signal is scaled by r_rot, which
/// stays small (0.1–0.4) while σ_rot tightens, so a policy learns the cheap wrist
/// turn and keeps its arm at one posture for every target. This additive term
/// pays for reaching whatever the orientation; it is off by default because the
/// paper's reward has no such term (TRAINING_LOG.md, section 10).
pub fn position_reward(e_pos2: f32, sigma_pos: f32) -> f32 {
    (-e_pos2 / sigma_pos).exp()
}

/// The orientation term (before its weight): exp(−e_rot/sigma), with `e_rot` the
/// rotation error angle (rad) and `sigma` a fixed width (rad).
///
/// Why: every policy that learnt to reach ended 44–101° off in orientation, because
/// r_rot = exp(−e_rot/σ_rot) at the scheduled σ_rot (0.3–0.4 rad) and a 1.5 rad error is
/// about 0.02, so r_pos · r_rot pays almost nothing for turning the wrist. A wide fixed
/// kernel keeps a slope at large errors. Off by default: the paper's reward has no such
/// term (TRAINING_LOG.md, section 14).
pub fn orientation_reward(e_rot: f32, sigma: f32) -> f32 {
    (-e_rot / sigma).exp()
}

/// The heading term (before its weight): exp(−|Δψ|/sigma), with `heading_error` Δψ
/// the base's yaw from the yaw that faces the target orientation (rad, wrapped to
/// [−π, π]) and `sigma` a fixed width (rad).
///
/// Why: the target orientation is fixed at the spawn heading, and in the reaching
/// policies the orientation error follows how far the base turned (correlation 0.74 in
/// `hybrid-ff` at 3270; 110° for turns above 90°, 41° below 15°). Facing the target
/// orientation leaves the arm only the sampled roll and pitch to make up, and the legs
/// set the yaw directly, so this term is dense where r_rot is flat. Measured (resumed
/// from `hybrid-ff` at 3270 to 6000): the base turns less (35° against 44°) and the
/// orientation error falls from 67° to 56°, for 2 cm of reach. Off by default: the
/// paper's reward has no such term (TRAINING_LOG.md, section 17).
pub fn heading_reward(heading_error: f32, sigma: f32) -> f32 {
    (-heading_error.abs() / sigma).exp()
}

/// The stance term (before its weight): exp(−d_stance/scale), with `d_stance` the base's
/// distance to the nearest stance that admits the target's pose
/// ([`super::stance::stance_distance`], m) and `scale` in m.
pub fn stance_reward(d_stance: f32, scale: f32) -> f32 {
    (-d_stance / scale).exp()
}

/// The calf-clearance term (before its weight): the mean over the calves of
/// min(1, max(0, c/height)), `clearances` in m ([`crate::world::World::calf_clearances`])
/// and `height` in m. Bounded in 0..=1, as every term is non-negative, so that a calf
/// driven into the terrain costs its share and no more.
pub fn calf_clearance_reward(clearances: &[f32], height: f32) -> f32 {
    let shares: f32 = clearances
        .iter()
        .map(|c| (c / height).clamp(0.0, 1.0))
        .sum();
    shares / clearances.len() as f32
}

/// The support term (before its weight): 1 when any foot is in contact (`contacts`, as
/// [`crate::world::World::foot_contacts`] reads them), 0 in flight.
pub fn support_reward(contacts: &[bool]) -> f32 {
    contacts.iter().any(|c| *c) as u8 as f32
}

/// Mechanical power Σ|q̇ᵢ·τᵢ| over a group of joints, W.
pub fn joint_power(qd: &[f32], tau: &[f32]) -> f32 {
    qd.iter().zip(tau).map(|(v, t)| (v * t).abs()).sum()
}

/// exp(−P/μ): 1 at zero power, falling with the power spent.
pub fn power_reward(power: f32, scale: f32) -> f32 {
    (-power / scale).exp()
}

/// exp(−‖Δa‖/scale) over a group of actions.
pub fn action_rate_reward(action: &[f32], previous: &[f32], scale: f32) -> f32 {
    let norm = action
        .iter()
        .zip(previous)
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f32>()
        .sqrt();
    (-norm / scale).exp()
}

/// Names of the reward terms, in the order of [`RewardTerms::as_array`].
pub const REWARD_TERMS: [&str; 12] = [
    "pose",
    "power_legs",
    "power_arm",
    "action_rate_legs",
    "action_rate_arm",
    "approach",
    "position",
    "orientation",
    "heading",
    "stance",
    "calf_clearance",
    "support",
];

/// One step's weighted reward terms; their sum is the step reward.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RewardTerms {
    /// Weighted gated pose term.
    pub pose: f32,
    /// Weighted leg power term.
    pub power_legs: f32,
    /// Weighted arm power term.
    pub power_arm: f32,
    /// Weighted leg action-rate term.
    pub action_rate_legs: f32,
    /// Weighted arm action-rate term.
    pub action_rate_arm: f32,
    /// Weighted approach term.
    pub approach: f32,
    /// Weighted additive position term.
    pub position: f32,
    /// Weighted additive orientation term.
    pub orientation: f32,
    /// Weighted additive heading term.
    pub heading: f32,
    /// Weighted additive stance term.
    pub stance: f32,
    /// Weighted additive calf-clearance term.
    pub calf_clearance: f32,
    /// Weighted additive support term.
    pub support: f32,
}

impl RewardTerms {
    /// The terms in [`REWARD_TERMS`] order.
    pub fn as_array(&self) -> [f32; REWARD_TERMS.len()] {
        [
            self.pose,
            self.power_legs,
            self.power_arm,
            self.action_rate_legs,
            self.action_rate_arm,
            self.approach,
            self.position,
            self.orientation,
            self.heading,
            self.stance,
            self.calf_clearance,
            self.support,
        ]
    }

    /// The step reward.
    pub fn total(&self) -> f32 {
        self.as_array().iter().sum()
    }
}
