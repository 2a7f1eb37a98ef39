//! The 11 constraints of SPEC §5, and two of ours (the calves' clearance, and the
//! foot-force std at the stance; each off unless configured), as raw violations c ≥ 0
//! (0 when satisfied).
//!
//! The environment only reports violations; turning them into termination
//! probabilities (CaT) is the trainer's job. Hard constraints (p = 1) also end
//! the episode here.

use serde::{Deserialize, Serialize};

use super::check_bounded_below;
use crate::config::{NUM_FEET, NUM_JOINTS};

/// How many of the first [`CONSTRAINT_NAMES`] are SPEC §5's; the rest are this project's.
/// Ours come last, so that SPEC's keep their columns, and each is off (c = 0) unless its
/// limit is set.
pub const SPEC_CONSTRAINTS: usize = 11;

/// Number of constraints: SPEC §5's [`SPEC_CONSTRAINTS`], then two of ours.
pub const NUM_CONSTRAINTS: usize = SPEC_CONSTRAINTS + 2;

/// Constraint names in the column order of the violation buffer.
pub const CONSTRAINT_NAMES: [&str; NUM_CONSTRAINTS] = [
    "joint_position",
    "joint_velocity",
    "joint_torque",
    "base_speed",
    "base_tilt",
    "foot_force_std",
    "body_contact",
    "fall",
    "min_height",
    "max_height",
    "foot_impact",
    "calf_clearance",
    "stance_foot_force_std",
];

/// Which constraints are hard (p = 1): they terminate and reset the episode.
pub const HARD: [bool; NUM_CONSTRAINTS] = [
    false, false, false, false, false, false, true, true, true, true, true, false, false,
];

/// CaT termination probabilities (p_min, p_max) per constraint, SPEC §5.
pub const P_RANGE: [(f32, f32); NUM_CONSTRAINTS] = [
    (0.05, 0.9),
    (0.05, 0.9),
    (0.05, 0.25),
    (0.05, 0.25),
    (0.05, 0.9),
    (0.05, 0.25),
    (1.0, 1.0),
    (1.0, 1.0),
    (1.0, 1.0),
    (1.0, 1.0),
    (1.0, 1.0),
    (0.05, 0.25),
    (0.05, 0.25),
];

/// Limits of the constraints (SI units).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ConstraintConfig {
    /// Soft joint range as a fraction of the URDF range, centred in it.
    pub soft_joint_range: f32,
    /// Nominal torque as a fraction of each joint's torque limit.
    pub nominal_torque: f32,
    /// Maximum base linear speed, m/s.
    pub max_base_speed: f32,
    /// Maximum base roll or pitch, rad.
    pub max_base_tilt: f32,
    /// Maximum standard deviation of the four foot normal forces, as a
    /// fraction of the robot's weight (m·g).
    pub max_foot_force_std: f32,
    /// Tilt of the base z axis from vertical beyond which the robot has fallen, rad.
    pub fall_tilt: f32,
    /// Minimum base height above the terrain, m.
    pub min_height: f32,
    /// Maximum base height above the terrain, m (low hops allowed, flights not).
    pub max_height: f32,
    /// Maximum foot impact force over the physics substeps, as a multiple of the weight.
    pub max_foot_force: f32,
    /// Measure the joint speed and torque violations as fractions of each joint's own limit
    /// ((|x| − l)/l) instead of in rad/s and N·m. Why: the worst joint sets c, and the torque
    /// is clipped at the effort limit, so in N·m the wrist-rotate servo (1.5 N·m, nominal
    /// 1.2) can exceed nominal by 0.3 at most while a calf can by 9: CaT's c/c_max scaling
    /// then hardly sees the wrist (models/TRAINING_LOG.md, section 15). Whether a step is in
    /// violation does not change, so the eval's violation times do not either.
    pub relative_joint_limits: bool,
    /// The least clearance of any calf over the terrain below which the soft
    /// `calf_clearance` constraint is violated, m ([`crate::world::World::calf_clearances`]);
    /// 0, the default, turns it off (c = 0). Not one of SPEC §5's. Why: a calf on the
    /// terrain is the most common first body contact of the policies that end early, the
    /// calf 0.6–2.2 cm over it a step before (TRAINING_LOG §39), and body contact is hard:
    /// CaT sees it only once it has happened, at p = 1. A soft limit a little above the
    /// terrain lets CaT's graded termination act on the near misses too, which are far
    /// more common than the contacts. A paid term for the same clearance ended a few fewer
    /// episodes and came no closer (§39).
    pub min_calf_clearance: f32,
    /// How far ahead the `calf_clearance` constraint also reads each calf's clearance, s:
    /// its sampled points moved on by their present velocities over this time, the lower
    /// of now and then taken ([`crate::world::World::calf_clearances_within`]). 0, the
    /// default, reads now only. Why: at a 1.5 cm limit the calves that then touched the
    /// terrain were 2.2 cm clear a policy step (0.02 s) before (TRAINING_LOG §42), so the
    /// limit read now never saw them coming. Trained at 0.04 s the policy stood taller and
    /// rolled, ending more episodes (§43): a calf over a landing foot is stopped by it, and
    /// the straight line ahead does not know that.
    pub calf_clearance_lookahead: f32,
    /// The horizontal distance of the base from its stance point within which the soft
    /// `stance_foot_force_std` constraint reads the foot-force std against
    /// `max_foot_force_std`, m; 0, the default, turns it off (c = 0). Not one of SPEC §5's:
    /// SPEC's `foot_force_std` reads everywhere, and this is the same excess read only
    /// near the stance. Why: as a CaT constraint everywhere the std stopped the walk to
    /// the far targets (a trot loads two feet at a time), and as a penalty the policy
    /// still sets its feet down on one step in six while its base stands at the target
    /// (TRAINING_LOG §43); here the walk keeps its trot and the stance is asked to stand.
    pub stance_foot_force_radius: f32,
}

impl Default for ConstraintConfig {
    fn default() -> Self {
        Self {
            soft_joint_range: 0.95,
            nominal_torque: 0.8,
            max_base_speed: 0.25,
            max_base_tilt: 0.3,
            max_foot_force_std: 0.25,
            fall_tilt: std::f32::consts::FRAC_PI_2,
            min_height: 0.12,
            max_height: 0.6,
            max_foot_force: 10.0,
            relative_joint_limits: false,
            min_calf_clearance: 0.0,
            calf_clearance_lookahead: 0.0,
            stance_foot_force_radius: 0.0,
        }
    }
}

impl ConstraintConfig {
    /// Ranges must be sensible; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.soft_joint_range > 0.0 && self.soft_joint_range <= 1.0) {
            return Err("constraints.soft_joint_range must be in (0, 1]".into());
        }
        if !(self.nominal_torque > 0.0 && self.nominal_torque <= 1.0) {
            return Err("constraints.nominal_torque must be in (0, 1]".into());
        }
        let positive = [
            ("max_base_speed", self.max_base_speed),
            ("max_base_tilt", self.max_base_tilt),
            ("max_foot_force_std", self.max_foot_force_std),
            ("fall_tilt", self.fall_tilt),
            ("max_foot_force", self.max_foot_force),
        ];
        check_bounded_below("constraints", &positive, 0.0, false)?;
        if !(0.0 <= self.min_height && self.min_height < self.max_height) {
            return Err("constraints: need 0 <= min_height < max_height".into());
        }
        if !(0.0..=0.2).contains(&self.min_calf_clearance) {
            return Err("constraints.min_calf_clearance must be in 0..=0.2 m (0 is off)".into());
        }
        if !(0.0..=0.1).contains(&self.calf_clearance_lookahead) {
            return Err(
                "constraints.calf_clearance_lookahead must be in 0..=0.1 s (0 is now only)".into(),
            );
        }
        if !(0.0..=2.0).contains(&self.stance_foot_force_radius) {
            return Err(
                "constraints.stance_foot_force_radius must be in 0..=2 m (0 is off)".into(),
            );
        }
        Ok(())
    }
}

/// What the constraints look at after a policy step (SI units).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ConstraintInputs {
    /// Joint positions, rad.
    pub q: [f32; NUM_JOINTS],
    /// Joint velocities, rad/s.
    pub qd: [f32; NUM_JOINTS],
    /// Applied joint torques, N·m.
    pub tau: [f32; NUM_JOINTS],
    /// Base linear velocity, m/s.
    pub base_linvel: [f32; 3],
    /// Base roll and pitch, rad.
    pub roll_pitch: [f32; 2],
    /// Angle between the base z axis and the world's vertical, rad.
    pub tilt: f32,
    /// Base height above the terrain under it, m.
    pub height: f32,
    /// Foot normal forces at the end of the step, N.
    pub foot_forces: [f32; NUM_FEET],
    /// Largest normal force of any foot over the physics substeps, N.
    pub peak_foot_force: f32,
    /// Total normal contact force on non-foot bodies over the substeps (max), N.
    pub body_contact_force: f32,
    /// The least of the four calves' clearances over the terrain at the end of the step, m,
    /// over `calf_clearance_lookahead` s ahead as well
    /// ([`crate::world::World::calf_clearances_within`]); only read when
    /// `min_calf_clearance` > 0, so the env may leave it at infinity otherwise.
    pub calf_clearance: f32,
    /// Horizontal distance of the base from its stance point, m (the rewards' d_base);
    /// only read when `stance_foot_force_radius` > 0.
    pub base_distance: f32,
}

/// Per-joint limits the constraints compare against.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Soft joint range (lower, upper), rad.
    pub soft_range: [[f32; 2]; NUM_JOINTS],
    /// Speed limit, rad/s.
    pub velocity: [f32; NUM_JOINTS],
    /// Nominal torque, N·m.
    pub torque: [f32; NUM_JOINTS],
}

impl JointLimits {
    /// Soft ranges centred in the URDF `ranges`, scaled by `cfg.soft_joint_range`.
    pub fn new(
        ranges: &[[f32; 2]; NUM_JOINTS],
        velocity: &[f32; NUM_JOINTS],
        effort: &[f32; NUM_JOINTS],
        cfg: &ConstraintConfig,
    ) -> Self {
        let soft_range = ranges.map(|[lo, hi]| {
            let (mid, half) = ((lo + hi) / 2.0, (hi - lo) / 2.0 * cfg.soft_joint_range);
            [mid - half, mid + half]
        });
        Self {
            soft_range,
            velocity: *velocity,
            torque: effort.map(|e| e * cfg.nominal_torque),
        }
    }
}

/// Largest excess of |x| (or of x outside a range) over all joints.
fn worst(excess: impl Iterator<Item = f32>) -> f32 {
    excess.fold(0.0, f32::max)
}

/// The violations, in [`CONSTRAINT_NAMES`] order. `weight` is m·g, N.
pub fn violations(
    s: &ConstraintInputs,
    limits: &JointLimits,
    cfg: &ConstraintConfig,
    weight: f32,
) -> [f32; NUM_CONSTRAINTS] {
    let joint_position = worst(
        s.q.iter()
            .zip(&limits.soft_range)
            .map(|(q, [lo, hi])| (lo - q).max(q - hi)),
    );
    let excess = |x: f32, l: f32| {
        if cfg.relative_joint_limits {
            (x.abs() - l) / l
        } else {
            x.abs() - l
        }
    };
    let joint_velocity = worst(
        s.qd.iter()
            .zip(&limits.velocity)
            .map(|(&v, &l)| excess(v, l)),
    );
    let joint_torque = worst(
        s.tau
            .iter()
            .zip(&limits.torque)
            .map(|(&t, &l)| excess(t, l)),
    );
    let [vx, vy, vz] = s.base_linvel;
    let speed = (vx * vx + vy * vy + vz * vz).sqrt();
    let tilt = s.roll_pitch[0].abs().max(s.roll_pitch[1].abs());
    let mean = s.foot_forces.iter().sum::<f32>() / NUM_FEET as f32;
    let var = s
        .foot_forces
        .iter()
        .map(|f| (f - mean) * (f - mean))
        .sum::<f32>()
        / NUM_FEET as f32;
    let foot_force_std = (var.sqrt() - cfg.max_foot_force_std * weight).max(0.0);
    let near_stance =
        cfg.stance_foot_force_radius > 0.0 && s.base_distance <= cfg.stance_foot_force_radius;
    [
        joint_position,
        joint_velocity,
        joint_torque,
        (speed - cfg.max_base_speed).max(0.0),
        (tilt - cfg.max_base_tilt).max(0.0),
        foot_force_std,
        s.body_contact_force.max(0.0),
        (s.tilt - cfg.fall_tilt).max(0.0),
        (cfg.min_height - s.height).max(0.0),
        (s.height - cfg.max_height).max(0.0),
        (s.peak_foot_force - cfg.max_foot_force * weight).max(0.0),
        if cfg.min_calf_clearance > 0.0 {
            (cfg.min_calf_clearance - s.calf_clearance).max(0.0)
        } else {
            0.0
        },
        if near_stance { foot_force_std } else { 0.0 },
    ]
}
