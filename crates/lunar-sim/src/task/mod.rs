//! The lunar reach task (SPEC §4–5) on one world: actions → PD targets (with
//! delay), observations, rewards, constraint violations, domain randomisation
//! and episodes. [`crate::env::EnvPool`] runs many of these in parallel.

pub mod command;
pub mod constraint;
pub mod mirror;
pub mod reward;
pub mod stance;

use std::ops::Range;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

use crate::arm_kinematics::coordinate_descent;
use crate::config::{arm_part, WorldConfig, NUM_ARM_JOINTS, NUM_JOINTS, NUM_LEG_JOINTS};
use crate::world::{heading, World, SCAN_POINTS};
use command::{rotation_angle, sample_target, CommandConfig};
use constraint::{
    violations, ConstraintConfig, ConstraintInputs, JointLimits, HARD, NUM_CONSTRAINTS,
};
use reward::{
    action_rate_reward, approach_reward, base_gate, calf_clearance_reward, heading_reward,
    joint_power, orientation_reward, pose_reward, position_reward, power_reward, stance_reward,
    support_reward, task_reward, RewardConfig, RewardTerms, REWARD_TERMS,
};
use stance::{nearest_stance, stance_distance, Stance, StanceTable};

/// Number of actions: one position offset per joint.
pub const ACTION_DIM: usize = NUM_JOINTS;

/// Damping λ of the arm's least-squares inverse kinematics (`arm_twist_scale`), in the
/// twist's units. Why: near a singular posture (the arm stretched out) the plain
/// pseudo-inverse asks for unbounded joint speeds; λ caps the gain at 1/(2λ) per axis.
pub const ARM_IK_DAMPING: f32 = 0.05;

/// Share of each arm joint's speed limit that `arm_twist_scale`'s joint speeds may use.
/// Why: the PD lags a moving target and overshoots when it stops, so a target moving at
/// the limit itself would break the joint-speed constraint.
pub const ARM_TWIST_SPEED_SHARE: f32 = 0.5;

/// Random arm configurations that the joint-space goal's search also starts from
/// (`arm_servo_goal_steps`). Why many: from the final stances of `arm-servo-pf-bs` at 6400,
/// 8 starts found poses 2.1 cm off on average, the final joints alone 5.1 cm (TRAINING_LOG
/// §26), and a start costs 30 forward kinematics.
pub const ARM_GOAL_STARTS: usize = 16;

/// How far above the terrain the lowest corner of every collision box the arm moves should
/// stay in the goal's search, m (the terrain's height read under the box's centre). Why:
/// an arm touching the terrain is body contact, a hard constraint. On `arm-servo-pf-bs` at
/// 6400 with the robot standing, a first goal that checked only the link origins (4 cm) put
/// the gripper on the terrain in 66 of 256 episodes. The boxes, the way's check
/// ([`ARM_GOAL_PATH_POINTS`]) and the joints kept to a straight line brought that to 4, against
/// 1 for the EE servo (TRAINING_LOG §27).
pub const ARM_GOAL_CLEARANCE: f32 = 0.06;

/// The goal's cost per metre a box's corner dips below [`ARM_GOAL_CLEARANCE`], m/m.
pub const ARM_GOAL_CLEARANCE_WEIGHT: f32 = 10.0;

/// How close to the goal every arm joint must be, rad, for the servo to follow the EE's
/// error instead (`arm_servo_goal_steps`).
pub const ARM_GOAL_NEAR: f32 = 0.15;

/// Metres of the goal's cost that a radian of the arm's travel to it costs when the
/// search picks between the poses of its starts (the largest joint's turn from where the
/// arm is), m/rad. Why: of two poses of about the same cost, the nearer is reached sooner,
/// and the arm's travel makes the goal it is already turning to the nearer one.
pub const ARM_GOAL_TRAVEL_WEIGHT: f32 = 0.01;

/// Points along the straight joint-space way to a goal at which the search checks the
/// arm's clearance (`arm_servo_goal_steps`). Why: the servo turns the joints, not the EE,
/// towards the goal, and a straight line in joint space can sweep the gripper through the
/// terrain between two poses clear of it.
pub const ARM_GOAL_PATH_POINTS: usize = 8;

/// How much more the arm's own pose must cost than the goal's (m) for the servo to turn
/// the joints to the goal instead of following the EE's error (`arm_servo_goal_steps`).
pub const ARM_GOAL_ENGAGE: f32 = 0.05;

/// Damped least-squares steps per start of the goal's search
/// ([`crate::arm_kinematics::ArmChain::solve_pose`]).
pub const ARM_GOAL_ITERATIONS: usize = 30;

/// How much lower (cost, m) a pose from another start must be to replace the refined last
/// goal. Why: two poses of nearly the same cost can lie far apart in joint space. A target
/// behind the robot is reached with the waist near +π or near −π, and the refined goal at
/// the waist's clamp is a centimetre or two off. With a 1 cm margin the goal flipped between
/// the two every few searches, and the standing arm ended 19 cm off; with 3 cm it ends
/// within 0.3 cm (pose 2 of `the_goal_servo_takes_poses_the_ee_servo_stops_short_of`).
pub const ARM_GOAL_SWITCH_MARGIN: f32 = 0.03;

/// Named slices of the observation vector, in order (all in the base frame).
pub const OBS_LAYOUT: [(&str, Range<usize>); 10] = [
    ("projected_gravity", 0..3),
    ("base_linear_velocity", 3..6),
    ("base_angular_velocity", 6..9),
    ("joint_position_offset", 9..27),
    ("joint_velocity", 27..45),
    ("previous_action", 45..63),
    ("foot_contact", 63..67),
    ("height_scan", 67..254),
    ("target_position", 254..257),
    ("target_orientation_wxyz", 257..261),
];

/// Length of the observation vector of SPEC §4 (see [`TaskConfig::obs_dim`] for the
/// length with the optional EE error and stance).
pub const OBS_DIM: usize = 261;

/// Named slices that [`TaskConfig::observe_ee_error`] appends after [`OBS_LAYOUT`] (base frame).
pub const EE_ERROR_LAYOUT: [(&str, Range<usize>); 2] = [
    ("ee_position_error", 261..264),
    ("ee_rotation_error", 264..267),
];

/// Names and widths of the slices that [`TaskConfig::observe_stance`] appends last, after
/// the EE error when that is observed: the nearest admitted stance's offset from the base,
/// m, in the base's heading frame (x forward, y left), and its yaw less the base's, rad,
/// wrapped to [−π, π].
pub const STANCE_OBS: [(&str, usize); 2] = [("stance_offset", 2), ("stance_yaw_error", 1)];

/// Gaussian observation noise, standard deviation per group (units of the group).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseConfig {
    /// Switch for all noise.
    pub enabled: bool,
    /// Projected gravity (unit vector components).
    pub gravity: f32,
    /// Base linear velocity, m/s.
    pub linear_velocity: f32,
    /// Base angular velocity, rad/s.
    pub angular_velocity: f32,
    /// Joint positions, rad.
    pub joint_position: f32,
    /// Joint velocities, rad/s.
    pub joint_velocity: f32,
    /// Height scan, m.
    pub height_scan: f32,
    /// EE pose error when observed ([`TaskConfig::observe_ee_error`]), m and rad: about what
    /// the joint-position noise gives at the end of the 0.6 m arm.
    pub ee_error: f32,
}

impl Default for NoiseConfig {
    /// legged_gym's figures.
    fn default() -> Self {
        Self {
            enabled: true,
            gravity: 0.05,
            linear_velocity: 0.1,
            angular_velocity: 0.2,
            joint_position: 0.01,
            joint_velocity: 1.5,
            height_scan: 0.1,
            ee_error: 0.01,
        }
    }
}

/// Domain randomisation drawn at every reset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RandomizationConfig {
    /// Switch for all of it (noise has its own switch).
    pub enabled: bool,
    /// Quadruped (trunk and legs) mass scale is uniform in 1 ± this.
    pub mass_fraction: f32,
    /// Largest action delay, s (uniform in whole physics steps from 0).
    pub max_action_delay: f32,
    /// Foot friction coefficient range.
    pub foot_friction: [f32; 2],
    /// Spawn offset from the tile centre, uniform in ± this along x and y, m.
    pub spawn_offset: f32,
}

impl Default for RandomizationConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            mass_fraction: 0.1,
            max_action_delay: 0.04,
            foot_friction: [0.3, 1.25],
            spawn_offset: 1.0,
        }
    }
}

/// Everything that defines the task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TaskConfig {
    /// The physics world.
    pub world: WorldConfig,
    /// Physics steps per policy step (2: 100 Hz policy, the paper; 4: 50 Hz, the authors' code).
    pub decimation: usize,
    /// Episode length, s.
    pub episode_length: f32,
    /// Action scale σ of the legs: q* = σ·a + q_default, rad.
    pub action_scale_legs: f32,
    /// Action scale σ of the arm, rad.
    pub action_scale_arm: f32,
    /// Actions are clipped to ± this before scaling.
    pub action_clip: f32,
    /// When > 0, the arm's six actions are joint speeds, rad/s per unit action: each policy
    /// step adds speed × step time to the arm's PD target, which stays within the soft joint
    /// range, and the arm's `previous_action` slots observe that target's offset from the
    /// default pose, rad. 0 (the default) keeps SPEC §4's offsets from the default pose.
    /// Why: an offset puts the exploration noise straight into the PD error, and the small
    /// servos' torque limits punish any jump (TRAINING_LOG §18), so the policies keep the arm
    /// still; integrated speeds move the target smoothly and let zero mean "hold".
    pub arm_rate_scale: f32,
    /// With arm speed actions, how far inside the soft joint range the integrated PD target
    /// stays, rad (0, the default, clamps it at the range itself). Why: a target parked on
    /// the joint-position constraint's own limit holds the joint on it, and the PD overshoot
    /// then breaks it (TRAINING_LOG §19).
    pub arm_target_margin: f32,
    /// When either is > 0, the arm's six actions are the EE's velocity in the base frame:
    /// linear, m/s per unit action (actions 12..15, scale first), then angular, rad/s per
    /// unit action (15..18, scale second). Damped least squares on the arm's Jacobian
    /// ([`World::arm_ee_jacobian`], damping [`ARM_IK_DAMPING`]) turns that into joint
    /// speeds, each capped at [`ARM_TWIST_SPEED_SHARE`] of its limit, which are integrated
    /// into the PD target as with `arm_rate_scale` (which must then be 0). [0, 0], the
    /// default, is off. Why: with
    /// the EE's error observed, the arm's best action is then close to a fixed multiple of
    /// that error, which is far easier to learn than the arm's inverse kinematics.
    pub arm_twist_scale: [f32; 2],
    /// With EE velocity actions, a proportional servo on the EE's pose error added to the
    /// commanded velocity, 1/s: gain × error, its linear and angular parts each capped at
    /// one unit action (`arm_twist_scale`). The policy's arm actions are then a residual on
    /// it. 0, the default, is off. Why: the servo alone holds a reachable target to a few
    /// mm (tested), so the policy's task is left to bringing the target within reach and
    /// correcting the servo, which a model-based arm controller on a learned walking base
    /// does too; it is a departure from the paper's end-to-end policy, reported as such.
    pub arm_servo_gain: f32,
    /// With EE velocity actions, solve for the linear velocity first and give the angular
    /// velocity only what the joint speeds left over can do (the null space of the linear
    /// rows, each solve damped as above), leaving out any joint whose target sits on its
    /// clamp and would be pushed further. false, the default, solves both together. Why:
    /// where the target's pose is out of the arm's reach, the joint solve trades one against
    /// the other, and with the servo's angular part saturated at a few degrees of error it
    /// left the EE 12–21 cm off targets within 0.6 m of a standing robot, which the arm
    /// reaches kinematically to 1–3 cm (TRAINING_LOG §21); the position is what the base
    /// cannot make up for.
    pub arm_twist_position_first: bool,
    /// With `arm_twist_position_first`, metres of the EE's position the joint solve may give
    /// for a radian of its orientation: 0, the default, keeps the strict priority (the
    /// orientation only in the position's null space); k > 0 solves both rows together, the
    /// angular ones weighted by k (m/rad), still leaving out the joints on their clamps.
    /// Why it was tried: from the final stances of `arm-servo-pf-r0` at 3200, the arm alone
    /// could take a pose within 3 cm and 8.1° in 43 % of the episodes (`pose_probe`,
    /// TRAINING_LOG §23), where the strict priority keeps the position and leaves 40° of
    /// orientation. It gives up the position without buying the orientation (tested).
    pub arm_twist_orientation_weight: f32,
    /// With `arm_twist_position_first` and the servo, the EE's distance from the target's
    /// position, m, within which the joint solve drops the linear rows (the residual's
    /// linear velocity with them) and turns the EE alone: 0, the default, never. Why: it
    /// lets the position give up to this much for the orientation, and no more, where the
    /// pose is out of reach (`pose_probe`, TRAINING_LOG §23).
    pub arm_twist_position_slack: f32,
    /// With the servo, scale its velocity by 1 − g(d_base), the pose term's gate
    /// (`reward.base_radius`, `reward.gate_steepness`): the arm holds its target while the
    /// base is far from the target and reaches as it comes within r. false, the default,
    /// servos all the time. Why: on `servo_pf_r0_tilt` at 3600, 24 of 71 first body contacts
    /// were the arm touching the terrain with the base already rolled 56–60° (`contact_probe`,
    /// TRAINING_LOG §23); an arm that reaches while the base walks moves its centre of mass.
    pub arm_servo_waits: bool,
    /// With `arm_servo_waits`, the radius of the waiting servo's gate, m, in place of the
    /// pose term's `reward.base_radius`: 0, the default, takes the pose term's. Why: at the
    /// pose term's 0.15 m, the waiting goal servo of `arm-servo-pf-goal-avg` ended 7 cm
    /// farther off, 9 cm on the far targets (TRAINING_LOG §28); a wider gate holds the arm
    /// only while the base is farther away.
    pub arm_wait_radius: f32,
    /// With the servo, the base's horizontal speed, m/s, above which the servo's velocity
    /// (and the goal's joint speeds) fade: at full share up to it, linearly to nothing at
    /// twice it. 0, the default, never holds. It multiplies the waiting gate's share when
    /// both are on. Why: of `arm-servo-pf-goal`'s endings at 7400, the arm's contacts came
    /// with the base rolled 50–71° at 0.33–0.43 m/s (`contact_probe`, TRAINING_LOG §28),
    /// and the waiting gate that held the arm until the base stood near the target cost the
    /// far targets; this one holds it only while the base moves fast.
    pub arm_hold_speed: f32,
    /// With the servo (`arm_servo_gain`), the share of the policy's arm actions that is
    /// added to the servo's velocity: 1, the default, all of it; 0 leaves the arm to the
    /// servo alone and the policy only the base. Why: on `arm-servo-pf` at 1600 the learned
    /// correction costs 4 cm and 17° against the same policy with its arm actions at zero
    /// (`servo_probe`, TRAINING_LOG §22).
    pub arm_residual_scale: f32,
    /// With the servo, every this many policy steps (and whenever a target is drawn or
    /// set) a kinematic search over [`crate::arm_kinematics::ArmChain`] from the base's
    /// current pose sets a joint-space goal for the arm ([`Env::arm_goal`]). 0, the
    /// default, is off.
    ///
    /// The search minimises position error + `arm_goal_orientation_weight` × orientation
    /// error, plus [`ARM_GOAL_CLEARANCE_WEIGHT`] per metre that a collision box of the arm
    /// dips below [`ARM_GOAL_CLEARANCE`] above the terrain. It takes damped least-squares
    /// steps ([`crate::arm_kinematics::ArmChain::solve_pose`]) from the last goal, the
    /// arm's joints and [`ARM_GOAL_STARTS`] fixed random starts. It picks by cost, plus
    /// [`ARM_GOAL_TRAVEL_WEIGHT`] × the arm's travel and the clearance's cost of the mean dip
    /// along the straight way there ([`ARM_GOAL_PATH_POINTS`]). A new pose replaces the last
    /// goal only if it is [`ARM_GOAL_SWITCH_MARGIN`] better, and a [`coordinate_descent`] on
    /// the whole cost from the best ends the search.
    ///
    /// Until the next search, the servo turns each arm joint towards the goal, if the arm's
    /// own pose costs [`ARM_GOAL_ENGAGE`] more than the goal's and a joint is over
    /// [`ARM_GOAL_NEAR`] from it. It does so at `arm_servo_gain` × the joint's error, rad/s,
    /// every joint slowed alike when one would pass its cap (the EE servo's), and through
    /// the default pose when the straight way dips and that way dips less. Otherwise it
    /// follows the EE's error, as without a goal. `arm_servo_waits` scales the goal's joint
    /// speeds as it scales the EE servo's velocity, and `arm_goal_speed_share` caps them.
    ///
    /// Why: the velocity servo follows the local error and stops in a local minimum. From
    /// where `arm-servo-pf-bs`'s bases stop, it ends 9.0 cm off, where the arm has a pose
    /// 2.1 cm off from the best of 8 random starts (`pose_probe`, TRAINING_LOG §26). Why
    /// the EE servo near the goal: searched from a base that the arm's own swing rocks, the
    /// goal moves by tenths of a radian from one search to the next, and on a standing
    /// robot the arm chased it 2–12 cm around a pose within reach (TRAINING_LOG §27). The
    /// EE's error does not move with the base's rocking.
    pub arm_servo_goal_steps: usize,
    /// Metres of position error that one radian of orientation error costs in the goal's
    /// search (`arm_servo_goal_steps`), m/rad.
    pub arm_goal_orientation_weight: f32,
    /// Share of each arm joint's speed limit that the goal's joint speeds may use
    /// (`arm_servo_goal_steps`); [`ARM_TWIST_SPEED_SHARE`], the EE servo's, by default.
    /// Why lower: with the EE servo's share, `arm-servo-pf-goal` at 7400 broke the
    /// joint-speed constraint seven times as often as `arm-servo-pf-bs` with the EE servo
    /// (0.074 % of the time against 0.010 %, TRAINING_LOG §27).
    pub arm_goal_speed_share: f32,
    /// Metres that each radian of the goal's largest joint turn from the arm's pose adds to
    /// what the arm's own pose must cost over the goal's ([`ARM_GOAL_ENGAGE`]) for the servo
    /// to turn the joints to it (`arm_servo_goal_steps`), m/rad. 0, the default, adds
    /// nothing. Why: an arm at the target, a few centimetres and degrees off while the base
    /// rocks, still costs [`ARM_GOAL_ENGAGE`] more than a pose with the wrist turned over,
    /// and the servo left it for that pose, turning 1.2–3.4 rad over one to three seconds
    /// through poses 20 cm and 90° off; 8 of 256 episodes of
    /// `arm-servo-pf-mirror-orient2-10800` ended in or just after such a turn, 9–24 cm and
    /// 25–114° off (TRAINING_LOG §37). A far goal is worth the way only from far off.
    pub arm_goal_engage_per_rad: f32,
    /// The legs' stance hold, m: once the EE is within this distance of the target's
    /// position, with all four feet on the ground and the base's horizontal speed under
    /// `leg_hold_speed`, the legs' PD targets stay where they are and the policy's leg
    /// actions are ignored, until the EE's position error passes twice this. 0, the
    /// default, is off. Why: the foot-force std is stage 1's largest miss (19.8 % of the
    /// time, TRAINING_LOG §45), it is the policy's steps that break it (held still, the
    /// robot breaks it 0.14 % of the time, §43), and the policy goes on stepping at its
    /// target; every way of training that out of it cost the walk to the far targets
    /// (§43–44). With the arm's servo the arm alone finishes the reach from a stance.
    /// Measured on calf25-12200 without retraining (§46): the held steps keep the std's
    /// limit, but they are a seventh to a fifth of the steps, and a stance frozen on a
    /// slope breaks base tilt; off in every preset.
    pub leg_hold_error: f32,
    /// The base's horizontal speed, m/s, under which the stance hold (`leg_hold_error`)
    /// may begin.
    pub leg_hold_speed: f32,
    /// While the stance hold holds, the legs' PD targets turn towards the default pose at
    /// this speed, rad/s per joint; 0, the default, keeps them where the hold found them.
    /// Why it was tried: held where the policy left them, mid-stride, the legs kept the
    /// foot-force std over its limit and the base tilted more (TRAINING_LOG §46).
    pub leg_hold_relax_speed: f32,
    /// Target sampling.
    pub command: CommandConfig,
    /// Reward terms.
    pub reward: RewardConfig,
    /// Constraint limits.
    pub constraints: ConstraintConfig,
    /// Observation noise.
    pub noise: NoiseConfig,
    /// Domain randomisation.
    pub randomization: RandomizationConfig,
    /// Appends the EE's pose error to the observation ([`EE_ERROR_LAYOUT`]): target − EE
    /// position, m, and the rotation vector taking the EE to the target, rad, both in the
    /// base frame. Off by default (SPEC §4's layout). Why: otherwise the policy has to learn
    /// the arm's forward kinematics from the joint angles to see how far off it is; the robot
    /// has that pose from its encoders, so the observation is deployable.
    pub observe_ee_error: bool,
    /// Appends the nearest admitted stance ([`STANCE_OBS`], [`Env::stances`]) to the
    /// observation, and builds the stance table for it even when `reward.stance_weight` is 0.
    /// Off by default. Why: paying for the stance taught the policy nothing (TRAINING_LOG
    /// §24); seeing where it is says it directly. Zeros when no stance is admitted.
    pub observe_stance: bool,
}

impl Default for TaskConfig {
    fn default() -> Self {
        Self {
            world: WorldConfig::default(),
            decimation: 2,
            episode_length: 10.0,
            action_scale_legs: 0.25,
            action_scale_arm: 0.5,
            action_clip: 10.0,
            arm_rate_scale: 0.0,
            arm_target_margin: 0.0,
            arm_twist_scale: [0.0; 2],
            arm_servo_gain: 0.0,
            arm_twist_position_first: false,
            arm_twist_orientation_weight: 0.0,
            arm_twist_position_slack: 0.0,
            arm_servo_waits: false,
            arm_wait_radius: 0.0,
            arm_hold_speed: 0.0,
            arm_residual_scale: 1.0,
            arm_servo_goal_steps: 0,
            arm_goal_orientation_weight: 0.05,
            arm_goal_speed_share: ARM_TWIST_SPEED_SHARE,
            arm_goal_engage_per_rad: 0.0,
            leg_hold_error: 0.0,
            leg_hold_speed: 0.05,
            leg_hold_relax_speed: 0.0,
            command: CommandConfig::default(),
            reward: RewardConfig::default(),
            constraints: ConstraintConfig::default(),
            noise: NoiseConfig::default(),
            randomization: RandomizationConfig::default(),
            observe_ee_error: false,
            observe_stance: false,
        }
    }
}

impl TaskConfig {
    /// Parses a TOML document; unknown keys and bad values are errors naming the key.
    pub fn from_toml(text: &str) -> Result<Self, String> {
        let cfg: Self = toml::from_str(text).map_err(|e| format!("bad task config: {e}"))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks every field; the message names the offending setting.
    pub fn validate(&self) -> Result<(), String> {
        self.world.validate()?;
        if self.decimation == 0 || self.decimation > 100 {
            return Err("decimation must be in 1..=100".into());
        }
        if self.episode_length.is_nan() || self.episode_length <= 0.0 {
            return Err("episode_length must be > 0 s".into());
        }
        if !(self.action_scale_legs >= 0.0
            && self.action_scale_arm >= 0.0
            && self.action_clip > 0.0
            && self.arm_rate_scale >= 0.0)
        {
            return Err(
                "action scales and arm_rate_scale must be >= 0, and action_clip > 0".into(),
            );
        }
        let [lin, ang] = self.arm_twist_scale;
        if !(lin >= 0.0 && ang >= 0.0) {
            return Err("arm_twist_scale must be >= 0".into());
        }
        if self.arm_twist() && self.arm_rate_scale > 0.0 {
            return Err("arm_twist_scale and arm_rate_scale exclude each other".into());
        }
        if !(self.arm_servo_gain >= 0.0 && (self.arm_servo_gain == 0.0 || self.arm_twist())) {
            return Err("arm_servo_gain must be >= 0, and needs arm_twist_scale > 0".into());
        }
        if self.arm_twist_position_first && !self.arm_twist() {
            return Err("arm_twist_position_first needs arm_twist_scale > 0".into());
        }
        let slack = self.arm_twist_position_slack;
        if !((0.0..=0.2).contains(&slack)
            && (slack == 0.0 || (self.arm_twist_position_first && self.arm_servo_gain > 0.0)))
        {
            return Err(
                "arm_twist_position_slack must be in 0..=0.2 m, and above 0 needs arm_twist_position_first and arm_servo_gain"
                    .into(),
            );
        }
        if self.arm_servo_waits && self.arm_servo_gain <= 0.0 {
            return Err("arm_servo_waits needs arm_servo_gain > 0".into());
        }
        let radius = self.arm_wait_radius;
        if !((0.0..=2.0).contains(&radius) && (radius == 0.0 || self.arm_servo_waits)) {
            return Err(
                "arm_wait_radius must be in 0..=2 m, and above 0 needs arm_servo_waits".into(),
            );
        }
        let hold = self.arm_hold_speed;
        if !((0.0..=1.0).contains(&hold) && (hold == 0.0 || self.arm_servo_gain > 0.0)) {
            return Err(
                "arm_hold_speed must be in 0..=1 m/s, and above 0 needs arm_servo_gain > 0".into(),
            );
        }
        let k = self.arm_twist_orientation_weight;
        if !((0.0..=10.0).contains(&k) && (k == 0.0 || self.arm_twist_position_first)) {
            return Err(
                "arm_twist_orientation_weight must be in 0..=10 m/rad, and above 0 needs arm_twist_position_first"
                    .into(),
            );
        }
        let residual = self.arm_residual_scale;
        if !((0.0..=1.0).contains(&residual) && (residual == 1.0 || self.arm_servo_gain > 0.0)) {
            return Err(
                "arm_residual_scale must be in 0..=1, and below 1 needs arm_servo_gain > 0".into(),
            );
        }
        if self.arm_servo_goal_steps > 0 && self.arm_servo_gain <= 0.0 {
            return Err("arm_servo_goal_steps needs arm_servo_gain > 0".into());
        }
        if !(0.0..=10.0).contains(&self.arm_goal_orientation_weight) {
            return Err("arm_goal_orientation_weight must be in 0..=10 m/rad".into());
        }
        let share = self.arm_goal_speed_share;
        if !(share > 0.0 && share <= ARM_TWIST_SPEED_SHARE) {
            return Err(format!(
                "arm_goal_speed_share must be in (0, {ARM_TWIST_SPEED_SHARE}]"
            ));
        }
        if !(0.0..=1.0).contains(&self.arm_goal_engage_per_rad) {
            return Err("arm_goal_engage_per_rad must be in 0..=1 m/rad".into());
        }
        if !((0.0..=0.5).contains(&self.leg_hold_error)
            && (0.0..=1.0).contains(&self.leg_hold_speed)
            && (0.0..=10.0).contains(&self.leg_hold_relax_speed))
        {
            return Err(
                "leg_hold_error must be in 0..=0.5 m, leg_hold_speed in 0..=1 m/s and \
                 leg_hold_relax_speed in 0..=10 rad/s"
                    .into(),
            );
        }
        if !(0.0..=0.5).contains(&self.arm_target_margin) {
            return Err("arm_target_margin must be in 0..=0.5 rad".into());
        }
        let r = &self.randomization;
        let valid = (0.0..1.0).contains(&r.mass_fraction)
            && (0.0..=0.5).contains(&r.max_action_delay)
            && 0.0 <= r.foot_friction[0]
            && r.foot_friction[0] <= r.foot_friction[1]
            && r.spawn_offset >= 0.0;
        if !valid {
            return Err(
                "randomization: mass_fraction in [0, 1), max_action_delay in [0, 0.5] s, \
                        foot_friction = [lo, hi] with 0 <= lo <= hi, spawn_offset >= 0"
                    .into(),
            );
        }
        self.command.validate()?;
        self.reward.validate()?;
        let r = &self.reward;
        if self.uses_stance_table() && (r.stance_samples == 0 || r.stance_count == 0) {
            return Err(
                "reward.stance_samples and reward.stance_count must be > 0 when \
                 reward.stance_weight > 0, observe_stance or reward.base_to_stance is on"
                    .into(),
            );
        }
        self.constraints.validate()
    }

    /// Length of the observation vector: [`OBS_DIM`], plus the EE error's 6 and the
    /// stance's 3 when observed.
    /// Counted, not read off [`TaskConfig::obs_layout`], because every env step asks for it
    /// and the layout is a new Vec.
    pub fn obs_dim(&self) -> usize {
        let ee_error = if self.observe_ee_error {
            EE_ERROR_LAYOUT[1].1.end - OBS_DIM
        } else {
            0
        };
        let stance: usize = if self.observe_stance {
            STANCE_OBS.iter().map(|(_, width)| width).sum()
        } else {
            0
        };
        OBS_DIM + ee_error + stance
    }

    /// The observation's named slices: [`OBS_LAYOUT`], then [`EE_ERROR_LAYOUT`] and
    /// [`STANCE_OBS`] when observed.
    pub fn obs_layout(&self) -> Vec<(&'static str, Range<usize>)> {
        let mut layout = OBS_LAYOUT.to_vec();
        if self.observe_ee_error {
            layout.extend(EE_ERROR_LAYOUT.iter().cloned());
        }
        if self.observe_stance {
            for (name, width) in STANCE_OBS {
                let at = layout.last().map_or(0, |(_, r)| r.end);
                layout.push((name, at..at + width));
            }
        }
        layout
    }

    /// Whether the pool needs the stance table: for the stance term, its observation or
    /// d_base to the nearest stance (`reward.base_to_stance`).
    pub fn uses_stance_table(&self) -> bool {
        self.reward.stance_weight > 0.0 || self.observe_stance || self.reward.base_to_stance
    }

    /// Policy steps per episode.
    pub fn episode_steps(&self) -> usize {
        (self.episode_length / self.policy_dt()).round() as usize
    }

    /// Policy steps between two targets of one episode (0 = one target per episode).
    pub fn resample_steps(&self) -> usize {
        (self.command.resample_interval / self.policy_dt()).round() as usize
    }

    /// Policy step, s.
    pub fn policy_dt(&self) -> f32 {
        self.world.dt * self.decimation as f32
    }

    /// Whether the arm's actions are the EE's velocity (`arm_twist_scale`).
    pub fn arm_twist(&self) -> bool {
        self.arm_twist_scale.iter().any(|s| *s > 0.0)
    }

    /// Whether the arm's PD target is integrated from speeds (joint or EE) rather than
    /// set as an offset from the default pose each step.
    pub fn arm_integrates(&self) -> bool {
        self.arm_rate_scale > 0.0 || self.arm_twist()
    }

    /// Largest action delay in physics steps.
    pub fn max_delay_steps(&self) -> usize {
        (self.randomization.max_action_delay / self.world.dt).round() as usize
    }
}

/// Statistics of one finished episode.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EpisodeInfo {
    /// Policy steps taken.
    pub length: usize,
    /// The policy step the episode's clock started at: 0, or more for an episode whose
    /// clock [`Env::start_clock_at`] moved on, which is cut short by as many steps. Why:
    /// such an episode is a fragment, and the σ schedule and the training metrics leave
    /// it out.
    pub clock_start: usize,
    /// Sum of each reward term, in [`reward::REWARD_TERMS`] order.
    pub reward_sums: [f32; REWARD_TERMS.len()],
    /// Steps with each constraint violated (c > 0).
    pub violation_steps: [u32; NUM_CONSTRAINTS],
    /// End-effector position error at the last step, m.
    pub final_position_error: f32,
    /// End-effector orientation error at the last step, rad.
    pub final_orientation_error: f32,
    /// Ended by a hard constraint.
    pub terminated: bool,
    /// Ended by the time limit.
    pub truncated: bool,
    /// Horizontal distance of the target from the spawn point, m.
    pub target_distance: f32,
    /// Direction of the target from the spawn point, relative to the spawn heading,
    /// rad in [−π, π] (0 straight ahead, positive to the left).
    pub target_bearing: f32,
    /// Base yaw at the last step minus the spawn yaw, rad in [−π, π]. Why: the target
    /// orientation is fixed at the spawn heading, so a base that turns towards a target
    /// turns the EE away from it unless the arm makes up the turn.
    pub final_heading_change: f32,
    /// Sum over the policy steps of the mechanical power Σ|q̇·τ| of the legs and of
    /// the arm at the end of each step, W (divide by `length` for the mean power).
    pub power_sums: [f32; 2],
    /// The link (index into `RobotModel::links`) that pushed hardest on the terrain in the
    /// first physics step with any body contact, if there was one. Why: body contact ends
    /// the episode, and whether a leg or the reaching arm touched decides the fix.
    pub first_body_contact_link: Option<usize>,
}

impl EpisodeInfo {
    /// Whether the episode ran from its first step: not a fragment cut by
    /// [`Env::start_clock_at`]. Why: a fragment says little of how the policy ends, so the
    /// σ schedule and the training metrics count only whole episodes.
    pub fn is_whole(&self) -> bool {
        self.clock_start == 0
    }
}

/// Facts shared by every environment of a pool.
pub struct TaskShared {
    /// The configuration.
    pub config: TaskConfig,
    /// Constraint joint limits.
    pub limits: JointLimits,
    /// Robot weight m·g, N.
    pub weight: f32,
    /// EE orientation in the base frame at the default pose.
    pub ee_default: Rotation,
    /// Indices (into `RobotModel::links`) of the quadruped's links (mass DR).
    pub quadruped_links: Vec<usize>,
    /// The arm's reach from a standing base, for the stance term and observation; built
    /// only when [`TaskConfig::uses_stance_table`].
    pub stance_table: Option<StanceTable>,
    /// The joint-space goal's fixed random starts within the arm's clamp
    /// ([`ARM_GOAL_STARTS`] of them; empty unless `arm_servo_goal_steps` > 0), rad.
    pub arm_goal_starts: Vec<[f32; NUM_ARM_JOINTS]>,
}

/// One environment: a world plus the task's state.
pub struct Env {
    world: World,
    rng: ChaCha8Rng,
    target: Pose,
    spawn_xy: [f32; 2],
    /// Base yaw at reset, rad.
    spawn_yaw: f32,
    delay: usize,
    /// Ring of the last PD targets, one per physics step (index = step mod len).
    history: Vec<[f32; NUM_JOINTS]>,
    physics_step: usize,
    action: [f32; NUM_JOINTS],
    previous_action: [f32; NUM_JOINTS],
    /// The PD targets of the last policy step (before the delay), rad.
    pd_target: [f32; NUM_JOINTS],
    step: usize,
    episode: EpisodeInfo,
    mass_scale: f32,
    foot_friction: f32,
    /// The stances that admit the target's pose (empty without a stance table).
    stances: Vec<Stance>,
    /// The arm's joint-space goal (`arm_servo_goal_steps`), rad.
    arm_goal: [f32; NUM_ARM_JOINTS],
    /// Whether the goal must be searched again before the next step (a new target).
    arm_goal_stale: bool,
    /// The joints the goal servo turns to: the goal, or the default pose on the way to it, rad.
    arm_waypoint: [f32; NUM_ARM_JOINTS],
    /// Whether the servo turns the joints to the goal (the arm's own pose is worse than the
    /// goal's) or follows the EE's error, as it does without a goal.
    arm_goal_active: bool,
    /// Whether the stance hold (`leg_hold_error`) holds the legs' PD targets.
    legs_held: bool,
}

/// What one policy step of one environment returns (besides its observation).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepResult {
    /// Step reward (≥ 0).
    pub reward: f32,
    /// The weighted terms of the reward.
    pub terms: RewardTerms,
    /// Raw constraint violations.
    pub violations: [f32; NUM_CONSTRAINTS],
    /// A hard constraint ended the episode.
    pub terminated: bool,
    /// The time limit ended the episode.
    pub truncated: bool,
}

/// The clamp of joint `j`'s integrated arm target, rad: its soft range less
/// `arm_target_margin` at each end (at most half the range).
pub fn arm_target_bounds(shared: &TaskShared, j: usize) -> [f32; 2] {
    let [lo, hi] = shared.limits.soft_range[j];
    let margin = shared.config.arm_target_margin.min(0.5 * (hi - lo));
    [lo + margin, hi - margin]
}

/// Every joint's range for a kinematic search of the arm: the soft range for the legs
/// (which the searches hold), [`arm_target_bounds`] for the arm, rad.
pub fn arm_search_bounds(shared: &TaskShared) -> [[f32; 2]; NUM_JOINTS] {
    let mut bounds = shared.limits.soft_range;
    for (j, b) in bounds.iter_mut().enumerate().skip(NUM_LEG_JOINTS) {
        *b = arm_target_bounds(shared, j);
    }
    bounds
}

/// The largest of the arm joints' differences between `a` and `b`, rad: how far the
/// slowest joint has to turn, with every joint at the same speed.
fn largest_turn(a: &[f32; NUM_ARM_JOINTS], b: &[f32; NUM_ARM_JOINTS]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

/// Damped least squares for an R-row task on the arm's joints: q̇ = Aᵀ(AAᵀ + λ²I)⁻¹b, with
/// λ = [`ARM_IK_DAMPING`]. Why damped: near a singularity the plain pseudo-inverse asks for
/// unbounded joint speeds.
fn damped_least_squares<const R: usize>(
    a: &nalgebra::SMatrix<f32, R, NUM_ARM_JOINTS>,
    b: &nalgebra::SVector<f32, R>,
) -> nalgebra::SVector<f32, NUM_ARM_JOINTS> {
    let damped = a * a.transpose()
        + nalgebra::SMatrix::<f32, R, R>::identity() * (ARM_IK_DAMPING * ARM_IK_DAMPING);
    // AAᵀ + λ²I is symmetric positive definite, so Cholesky always succeeds for λ > 0.
    damped
        .cholesky()
        .map(|c| a.transpose() * c.solve(b))
        .unwrap_or_else(nalgebra::SVector::zeros)
}

/// Joint speeds that give the EE the linear velocity `v` (m/s) first, and the angular
/// velocity `w` (rad/s) only within the null space of the linear rows of `jac`
/// ([`World::arm_ee_jacobian`]): q̇₁ = J_v⁺v, q̇ = q̇₁ + N (J_ω N)⁺ (w − J_ω q̇₁), each ⁺ the
/// damped least squares above (the task-priority scheme of Siciliano and Slotine, 1991).
/// N is the exact projector onto the null space of J_v (from its SVD, singular values
/// below [`ARM_IK_DAMPING`] counted as zero). Why exact: the damped one, I − J_v⁺J_v,
/// lets the angular part leak λ²/(σ² + λ²) of its speed into the linear velocity, which
/// held the EE centimetres off a reachable position in the probe (TRAINING_LOG §21).
fn position_first_speeds(
    jac: &nalgebra::SMatrix<f32, 6, NUM_ARM_JOINTS>,
    v: &nalgebra::Vector3<f32>,
    w: &nalgebra::Vector3<f32>,
) -> nalgebra::SVector<f32, NUM_ARM_JOINTS> {
    let linear: nalgebra::SMatrix<f32, 3, NUM_ARM_JOINTS> = jac.fixed_rows::<3>(0).into();
    let angular: nalgebra::SMatrix<f32, 3, NUM_ARM_JOINTS> = jac.fixed_rows::<3>(3).into();
    let first = damped_least_squares(&linear, v);
    let mut null = nalgebra::SMatrix::<f32, NUM_ARM_JOINTS, NUM_ARM_JOINTS>::identity();
    let svd = linear.svd(false, true);
    if let Some(v_t) = svd.v_t {
        for (k, sigma) in svd.singular_values.iter().enumerate() {
            if *sigma > ARM_IK_DAMPING {
                let row = v_t.row(k);
                null -= row.transpose() * row;
            }
        }
    }
    let rest = w - angular * first;
    first + null * damped_least_squares(&(angular * null), &rest)
}

/// Joint speeds for the EE's linear velocity `v` (m/s) and angular velocity `w` (rad/s)
/// solved together, the angular rows of `jac` and `w` weighted by `k` (m/rad): damped
/// least squares on [J_v; k·J_ω] q̇ = [v; k·w]. Where the pose is out of reach it settles
/// where a radian of orientation error costs as much as k metres of position error.
fn weighted_twist_speeds(
    jac: &nalgebra::SMatrix<f32, 6, NUM_ARM_JOINTS>,
    v: &nalgebra::Vector3<f32>,
    w: &nalgebra::Vector3<f32>,
    k: f32,
) -> nalgebra::SVector<f32, NUM_ARM_JOINTS> {
    let mut a = *jac;
    for mut row in a.fixed_rows_mut::<3>(3).row_iter_mut() {
        row *= k;
    }
    let b = nalgebra::Vector6::new(v.x, v.y, v.z, k * w.x, k * w.y, k * w.z);
    damped_least_squares(&a, &b)
}

impl Env {
    /// A new environment with its own RNG stream; call [`Env::reset`] before use.
    pub fn new(world: World, shared: &TaskShared, seed: u64) -> Self {
        let len = shared.config.max_delay_steps() + 1;
        Self {
            world,
            rng: ChaCha8Rng::seed_from_u64(seed),
            target: Pose::IDENTITY,
            spawn_xy: [0.0; 2],
            spawn_yaw: 0.0,
            delay: 0,
            history: vec![[0.0; NUM_JOINTS]; len],
            physics_step: 0,
            action: [0.0; NUM_JOINTS],
            previous_action: [0.0; NUM_JOINTS],
            pd_target: shared.config.world.robot.default_q,
            step: 0,
            episode: EpisodeInfo::default(),
            mass_scale: 1.0,
            foot_friction: shared.config.world.robot.foot_friction,
            stances: Vec::new(),
            arm_goal: arm_part(&shared.config.world.robot.default_q),
            arm_goal_stale: true,
            arm_waypoint: arm_part(&shared.config.world.robot.default_q),
            arm_goal_active: false,
            legs_held: false,
        }
    }

    /// The physics world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The physics world, for tests and tools that place the robot by hand.
    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }

    /// The target EE pose in the world frame.
    pub fn target(&self) -> Pose {
        self.target
    }

    /// Sets the target (tests, scripted commands).
    /// The stances are not recomputed: call [`Env::update_stances`] for the stance term and
    /// observation.
    pub fn set_target(&mut self, target: Pose) {
        self.target = target;
        self.arm_goal_stale = true;
    }

    /// The arm's joint-space goal (`arm_servo_goal_steps`; the default pose's arm joints
    /// until the first search), rad.
    pub fn arm_goal(&self) -> [f32; NUM_ARM_JOINTS] {
        self.arm_goal
    }

    /// Searches the arm's joint-space goal from the base's current pose
    /// (`arm_servo_goal_steps`): the cost and the starts as documented there.
    pub fn plan_arm_goal(&mut self, shared: &TaskShared) {
        let cfg = &shared.config;
        let chain = self.world.arm_chain();
        let ground = self.world.ground();
        let base = self.world.base_pose();
        let target = self.target;
        let weight = cfg.arm_goal_orientation_weight;
        let bounds = arm_part(&arm_search_bounds(shared));
        let clamped = |q: [f32; NUM_ARM_JOINTS]| -> [f32; NUM_ARM_JOINTS] {
            std::array::from_fn(|i| q[i].clamp(bounds[i][0], bounds[i][1]))
        };
        // How far the arm's boxes dip below the clearance, summed, m; and the EE's pose.
        let dip = |q: &[f32; NUM_ARM_JOINTS]| {
            let mut dip = 0.0;
            let ee = chain.ee_pose_with_box_bottoms(base, q, |x, y, z| {
                dip += (ARM_GOAL_CLEARANCE - (z - ground.height_at(x, y))).max(0.0);
            });
            (dip, ee)
        };
        let cost = |q: &[f32; NUM_ARM_JOINTS]| {
            let (dip, ee) = dip(q);
            (ee.translation - target.translation).length()
                + weight * rotation_angle(ee.rotation, target.rotation)
                + ARM_GOAL_CLEARANCE_WEIGHT * dip
        };
        // The mean dip along the straight line in joint space, which the servo roughly
        // follows, m.
        let path_dip = |from: &[f32; NUM_ARM_JOINTS], to: &[f32; NUM_ARM_JOINTS]| {
            (1..=ARM_GOAL_PATH_POINTS)
                .map(|k| {
                    let t = k as f32 / ARM_GOAL_PATH_POINTS as f32;
                    dip(&std::array::from_fn(|i| from[i] + t * (to[i] - from[i]))).0
                })
                .sum::<f32>()
                / ARM_GOAL_PATH_POINTS as f32
        };
        let solve = |start: [f32; NUM_ARM_JOINTS]| {
            let q = chain.solve_pose(base, start, &bounds, target, weight, ARM_GOAL_ITERATIONS);
            (q, cost(&q))
        };
        let joints = clamped(arm_part(self.world.q()));
        // A pose's cost plus the way the arm has to turn to it, and the way's dip.
        let score = |(q, c): ([f32; NUM_ARM_JOINTS], f32)| {
            let travel = largest_turn(&q, &joints);
            let way = ARM_GOAL_CLEARANCE_WEIGHT * path_dip(&joints, &q);
            (q, c + ARM_GOAL_TRAVEL_WEIGHT * travel + way)
        };
        let (mut best, refined_score) = score(solve(self.arm_goal));
        let mut best_score = refined_score - ARM_GOAL_SWITCH_MARGIN;
        for start in std::iter::once(&joints).chain(&shared.arm_goal_starts) {
            let (q, c) = score(solve(*start));
            if c < best_score {
                (best, best_score) = (q, c);
            }
        }
        // The steps know nothing of the terrain: descend on the whole cost from the best.
        let (goal, goal_cost) = coordinate_descent(best, &bounds, cost);
        self.arm_goal = goal;
        // Through the default pose when the straight way dips and that way dips less.
        let stow = clamped(arm_part(&cfg.world.robot.default_q));
        let direct = path_dip(&joints, &goal);
        let via_stow = direct > 0.0 && path_dip(&joints, &stow) + path_dip(&stow, &goal) < direct;
        self.arm_waypoint = if via_stow { stow } else { goal };
        let apart = largest_turn(&self.arm_waypoint, &joints);
        let engage = ARM_GOAL_ENGAGE + cfg.arm_goal_engage_per_rad * apart;
        self.arm_goal_active =
            via_stow || (apart > ARM_GOAL_NEAR && cost(&joints) > goal_cost + engage);
        self.arm_goal_stale = false;
    }

    /// The action delay drawn at reset, in physics steps.
    pub fn delay_steps(&self) -> usize {
        self.delay
    }

    /// The quadruped mass scale drawn at reset.
    pub fn mass_scale(&self) -> f32 {
        self.mass_scale
    }

    /// The foot friction coefficient drawn at reset.
    pub fn foot_friction(&self) -> f32 {
        self.foot_friction
    }

    /// The statistics of the episode so far.
    pub fn episode(&self) -> &EpisodeInfo {
        &self.episode
    }

    /// Moves the current episode's clock on to policy step `step`, so that the time limit
    /// ends it `step` steps early; to be called right after a reset. Why: episodes that
    /// start together end together and stay in phase, and each update then sees one part
    /// of the episode (models/TRAINING_LOG.md, section 40). Errors if `step` is not below
    /// the time limit, [`TaskConfig::episode_steps`].
    pub fn start_clock_at(&mut self, step: usize, shared: &TaskShared) -> Result<(), String> {
        let limit = shared.config.episode_steps();
        if step >= limit {
            return Err(format!(
                "clock start {step} must be below the time limit of {limit} policy steps"
            ));
        }
        self.step = step;
        self.episode.clock_start = step;
        Ok(())
    }

    /// New episode: a random tile and heading, domain randomisation, a new target.
    pub fn reset(&mut self, shared: &TaskShared) {
        let cfg = &shared.config;
        let dr = &cfg.randomization;
        let tiles = &self.world.ground().terrain().tiles;
        let (cx, cy) = if tiles.is_empty() {
            (0.0, 0.0)
        } else {
            let t = &tiles[self.rng.random_range(0..tiles.len())];
            (t.center[0], t.center[1])
        };
        let offset = if dr.enabled { dr.spawn_offset } else { 0.0 };
        let mut jitter = || {
            if offset > 0.0 {
                self.rng.random_range(-offset..offset)
            } else {
                0.0
            }
        };
        let (x, y) = (cx + jitter(), cy + jitter());
        let yaw = self
            .rng
            .random_range(-std::f32::consts::PI..std::f32::consts::PI);
        let state = self.world.spawn_state(x, y, yaw);
        let (x, y) = (state.base_position.x, state.base_position.y);
        if dr.enabled {
            self.mass_scale = 1.0 + self.rng.random_range(-1.0..=1.0) * dr.mass_fraction;
            self.foot_friction = self
                .rng
                .random_range(dr.foot_friction[0]..=dr.foot_friction[1]);
            self.delay = self.rng.random_range(0..self.history.len());
        } else {
            self.mass_scale = 1.0;
            self.foot_friction = cfg.world.robot.foot_friction;
            self.delay = 0;
        }
        self.world
            .scale_link_masses(&shared.quadruped_links, self.mass_scale);
        self.world.set_foot_friction(self.foot_friction);
        self.spawn_xy = [x, y];
        self.spawn_yaw = yaw;
        self.target = sample_target(
            &mut self.rng,
            &cfg.command,
            self.world.ground(),
            self.spawn_xy,
            yaw,
            shared.ee_default,
        );
        self.history.fill(state.q);
        self.physics_step = 0;
        self.action = [0.0; NUM_JOINTS];
        self.previous_action = [0.0; NUM_JOINTS];
        self.pd_target = cfg.world.robot.default_q;
        self.step = 0;
        self.arm_goal = arm_part(&state.q);
        self.arm_waypoint = self.arm_goal;
        self.arm_goal_active = false;
        self.arm_goal_stale = true;
        self.legs_held = false;
        let t = self.target.translation;
        self.episode = EpisodeInfo {
            target_distance: ((t.x - x).powi(2) + (t.y - y).powi(2)).sqrt(),
            target_bearing: wrap_angle((t.y - y).atan2(t.x - x) - yaw),
            ..EpisodeInfo::default()
        };
        self.update_stances(shared);
    }

    /// Recomputes [`Env::stances`] for the current target (a no-op without a stance
    /// table). [`Env::reset`] calls it; call it after [`Env::set_target`].
    pub fn update_stances(&mut self, shared: &TaskShared) {
        if let Some(table) = &shared.stance_table {
            let m = shared.config.reward.stance_match();
            self.stances = table.stances(self.target, self.world.ground(), &m);
        }
    }

    /// The stances that admit the target's pose (empty without a stance table):
    /// [`StanceTable::stances`] for the current target.
    pub fn stances(&self) -> &[Stance] {
        &self.stances
    }

    /// d_stance: the base's distance to the nearest of [`Env::stances`], m (see
    /// [`stance_distance`]); infinite without a stance table.
    pub fn stance_distance(&self, shared: &TaskShared) -> f32 {
        let pose = self.world.base_pose();
        let p = pose.translation;
        stance_distance(
            &self.stances,
            [p.x, p.y],
            heading(pose.rotation),
            shared.config.reward.stance_yaw_length,
        )
    }

    /// The nearest of [`Env::stances`] as [`STANCE_OBS`] observes it: its offset from the
    /// base in the base's heading frame, m, and its yaw less the base's, rad; zeros when
    /// there are none.
    pub fn stance_observation(&self, shared: &TaskShared) -> [f32; 3] {
        let pose = self.world.base_pose();
        let p = pose.translation;
        let yaw = heading(pose.rotation);
        let yaw_length = shared.config.reward.stance_yaw_length;
        match nearest_stance(&self.stances, [p.x, p.y], yaw, yaw_length) {
            Some(([x, y, stance_yaw], _)) => {
                let (s, c) = yaw.sin_cos();
                let (dx, dy) = (x - p.x, y - p.y);
                [
                    c * dx + s * dy,
                    c * dy - s * dx,
                    wrap_angle(stance_yaw - yaw),
                ]
            }
            None => [0.0; 3],
        }
    }

    /// The EE's pose error in the world frame: target − EE position, m, and the rotation
    /// vector taking the EE's orientation to the target's (the short way round), rad.
    fn ee_error(&self) -> (Vector, Vector) {
        let ee = self.world.ee_pose();
        let mut rel = self.target.rotation * ee.rotation.inverse();
        if rel.w < 0.0 {
            rel = -rel;
        }
        (
            self.target.translation - ee.translation,
            rel.to_scaled_axis(),
        )
    }

    /// Whether the stance hold (`leg_hold_error`, m; 0 is off) holds the legs this step:
    /// it begins with the EE within that distance of the target's position, every foot
    /// pushing on the terrain and the base's horizontal speed under `leg_hold_speed`, and
    /// ends once the EE is over twice that distance off.
    fn stance_held(&self, cfg: &TaskConfig) -> bool {
        let limit = cfg.leg_hold_error;
        if limit <= 0.0 {
            return false;
        }
        let (pos_err, _) = self.ee_errors();
        if self.legs_held {
            return pos_err <= 2.0 * limit;
        }
        let v = self.world.base_linvel();
        pos_err < limit
            && v.x.hypot(v.y) < cfg.leg_hold_speed
            && self.world.foot_contacts().iter().all(|c| *c)
    }

    /// Whether the stance hold holds the legs' PD targets (`leg_hold_error`).
    pub fn legs_held(&self) -> bool {
        self.legs_held
    }

    /// The servo's share while the base moves (`arm_hold_speed`, m/s; 0 is off): 1 up to
    /// that horizontal speed, falling linearly to 0 at twice it.
    fn arm_hold_share(&self, hold_speed: f32) -> f32 {
        if hold_speed <= 0.0 {
            return 1.0;
        }
        let v = self.world.base_linvel();
        let speed = v.x.hypot(v.y);
        (2.0 - speed / hold_speed).clamp(0.0, 1.0)
    }

    /// The arm's joint speeds, rad/s, that move the EE at the twist its actions command
    /// (`arm_twist_scale`, base frame), plus the servo's (`arm_servo_gain`): damped least
    /// squares, q̇ = Jᵀ(JJᵀ + λ²I)⁻¹ẋ (or the linear part first,
    /// `arm_twist_position_first`), each then capped at [`ARM_TWIST_SPEED_SHARE`] of the
    /// joint's speed limit.
    fn arm_twist_speeds(&self, shared: &TaskShared) -> [f32; NUM_ARM_JOINTS] {
        let cfg = &shared.config;
        let [lin, ang] = cfg.arm_twist_scale;
        let a = &self.action[NUM_LEG_JOINTS..];
        let rotation = self.world.base_pose().rotation;
        let share = cfg.arm_residual_scale;
        let mut v = rotation * (share * lin * Vector::new(a[0], a[1], a[2]));
        let mut w = rotation * (share * ang * Vector::new(a[3], a[4], a[5]));
        let mut within_slack = false;
        let goal_servo = cfg.arm_servo_goal_steps > 0 && self.arm_goal_active;
        // The servo's own share: 1 − g(d_base) while it waits for the base, times the hold
        // while the base moves fast.
        let reach = if cfg.arm_servo_waits {
            let r = &cfg.reward;
            let radius = if cfg.arm_wait_radius > 0.0 {
                cfg.arm_wait_radius
            } else {
                r.base_radius
            };
            1.0 - base_gate(self.base_distance(shared), radius, r.gate_steepness)
        } else {
            1.0
        } * self.arm_hold_share(cfg.arm_hold_speed);
        if cfg.arm_servo_gain > 0.0 && !goal_servo {
            let (position, turn) = self.ee_error();
            within_slack = position.length() < cfg.arm_twist_position_slack;
            v += reach * (cfg.arm_servo_gain * position).clamp_length_max(lin);
            w += reach * (cfg.arm_servo_gain * turn).clamp_length_max(ang);
        }
        let mut jac = self.world.arm_ee_jacobian();
        let v = nalgebra::Vector3::new(v.x, v.y, v.z);
        let w = nalgebra::Vector3::new(w.x, w.y, w.z);
        let speeds = if cfg.arm_twist_position_first {
            // A joint whose target sits on its clamp and is asked to go further cannot
            // move: solve again without it, so that the others make up its share.
            let at_clamp: [[bool; 2]; NUM_ARM_JOINTS] = std::array::from_fn(|i| {
                let j = NUM_LEG_JOINTS + i;
                let [lo, hi] = arm_target_bounds(shared, j);
                [self.pd_target[j] <= lo, self.pd_target[j] >= hi]
            });
            let k = cfg.arm_twist_orientation_weight;
            let solve = |jac: &nalgebra::SMatrix<f32, 6, NUM_ARM_JOINTS>| {
                if within_slack {
                    let angular: nalgebra::SMatrix<f32, 3, NUM_ARM_JOINTS> =
                        jac.fixed_rows::<3>(3).into();
                    damped_least_squares(&angular, &w)
                } else if k > 0.0 {
                    weighted_twist_speeds(jac, &v, &w, k)
                } else {
                    position_first_speeds(jac, &v, &w)
                }
            };
            let mut left_out = [false; NUM_ARM_JOINTS];
            let mut speeds = solve(&jac);
            for _ in 0..NUM_ARM_JOINTS {
                let mut blocked = false;
                for i in 0..NUM_ARM_JOINTS {
                    let [low, high] = at_clamp[i];
                    let pushed = (high && speeds[i] > 0.0) || (low && speeds[i] < 0.0);
                    if pushed && !left_out[i] {
                        jac.set_column(i, &nalgebra::Vector6::zeros());
                        (left_out[i], blocked) = (true, true);
                    }
                }
                if !blocked {
                    break;
                }
                speeds = solve(&jac);
            }
            // A joint left out keeps only the rounding error of the SVD as its speed.
            speeds
        } else {
            damped_least_squares(&jac, &nalgebra::Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z))
        };
        let q = self.world.q();
        let cap = |i: usize| ARM_TWIST_SPEED_SHARE * shared.limits.velocity[NUM_LEG_JOINTS + i];
        // The goal servo acts on the joints' measured angles, so the PD target keeps moving
        // until the joint itself is there (the arm sags under gravity), and it slows every
        // joint alike when one would pass its cap, so that the joints move along the
        // straight line whose clearance the search checked.
        let mut goal = [0.0f32; NUM_ARM_JOINTS];
        if goal_servo {
            for (i, g) in goal.iter_mut().enumerate() {
                *g = cfg.arm_servo_gain * (self.arm_waypoint[i] - q[NUM_LEG_JOINTS + i]);
            }
            let goal_cap =
                |i: usize| cfg.arm_goal_speed_share * shared.limits.velocity[NUM_LEG_JOINTS + i];
            let over = (0..NUM_ARM_JOINTS)
                .map(|i| goal[i].abs() / goal_cap(i))
                .fold(1.0, f32::max);
            goal.iter_mut().for_each(|g| *g *= reach / over);
        }
        std::array::from_fn(|i| (speeds[i] + goal[i]).clamp(-cap(i), cap(i)))
    }

    /// One policy step: `action` (clipped, scaled, offset from the default
    /// pose) becomes the PD target, delayed by the drawn number of physics
    /// steps, for `decimation` physics steps. Does not reset; see
    /// [`Env::step_autoreset`].
    pub fn step(&mut self, action: &[f32], shared: &TaskShared) -> StepResult {
        let cfg = &shared.config;
        let robot = &cfg.world.robot;
        self.previous_action = self.action;
        for (j, a) in action.iter().enumerate().take(NUM_JOINTS) {
            self.action[j] = a.clamp(-cfg.action_clip, cfg.action_clip);
        }
        self.legs_held = self.stance_held(cfg);
        if !self.legs_held {
            for j in 0..NUM_LEG_JOINTS {
                self.pd_target[j] = robot.default_q[j] + cfg.action_scale_legs * self.action[j];
            }
        } else if cfg.leg_hold_relax_speed > 0.0 {
            let turn = cfg.leg_hold_relax_speed * cfg.policy_dt();
            for j in 0..NUM_LEG_JOINTS {
                let offset = self.pd_target[j] - robot.default_q[j];
                self.pd_target[j] -= offset.clamp(-turn, turn);
            }
        }
        let goal_steps = cfg.arm_servo_goal_steps;
        if goal_steps > 0 && (self.arm_goal_stale || self.step.is_multiple_of(goal_steps)) {
            self.plan_arm_goal(shared);
        }
        if cfg.arm_integrates() {
            let speeds = if cfg.arm_twist() {
                self.arm_twist_speeds(shared)
            } else {
                std::array::from_fn(|i| cfg.arm_rate_scale * self.action[NUM_LEG_JOINTS + i])
            };
            for (i, speed) in speeds.iter().enumerate() {
                let j = NUM_LEG_JOINTS + i;
                let [lo, hi] = arm_target_bounds(shared, j);
                self.pd_target[j] = (self.pd_target[j] + speed * cfg.policy_dt()).clamp(lo, hi);
            }
        } else {
            for j in NUM_LEG_JOINTS..NUM_JOINTS {
                self.pd_target[j] = robot.default_q[j] + cfg.action_scale_arm * self.action[j];
            }
        }
        let target = self.pd_target;
        let mut peak_foot_force: f32 = 0.0;
        let mut body_contact_force: f32 = 0.0;
        let len = self.history.len();
        for _ in 0..cfg.decimation {
            self.physics_step += 1;
            self.history[self.physics_step % len] = target;
            let applied = self.history[(self.physics_step + len - self.delay) % len];
            self.world.set_targets(&applied);
            self.world.step();
            peak_foot_force = self
                .world
                .foot_forces()
                .iter()
                .fold(peak_foot_force, |m, f| m.max(*f));
            let forces = self.world.body_contact_forces();
            body_contact_force = body_contact_force.max(forces.iter().sum());
            if self.episode.first_body_contact_link.is_none() {
                self.episode.first_body_contact_link = forces
                    .iter()
                    .enumerate()
                    .filter(|(_, f)| **f > 0.0)
                    .max_by(|a, b| a.1.total_cmp(b.1))
                    .map(|(link, _)| link);
            }
        }
        self.step += 1;

        let w = &self.world;
        let pose = w.base_pose();
        let (roll, pitch) = roll_pitch(pose.rotation);
        let up = pose.rotation * Vector::Z;
        let inputs = ConstraintInputs {
            q: *w.q(),
            qd: *w.qd(),
            tau: *w.tau(),
            base_linvel: w.base_linvel().to_array(),
            roll_pitch: [roll, pitch],
            tilt: up.z.clamp(-1.0, 1.0).acos(),
            height: w.base_height(),
            foot_forces: *w.foot_forces(),
            peak_foot_force,
            body_contact_force,
            calf_clearance: if cfg.constraints.min_calf_clearance > 0.0 {
                w.calf_clearances_within(cfg.constraints.calf_clearance_lookahead)
                    .into_iter()
                    .fold(f32::INFINITY, f32::min)
            } else {
                f32::INFINITY
            },
            base_distance: if cfg.constraints.stance_foot_force_radius > 0.0 {
                self.base_distance(shared)
            } else {
                f32::INFINITY
            },
        };
        let violations = violations(&inputs, &shared.limits, &cfg.constraints, shared.weight);
        let (pos_err, rot_err) = self.ee_errors();
        let terms = self.reward_terms(shared, pos_err, rot_err);
        let terminated = violations
            .iter()
            .zip(HARD)
            .any(|(c, hard)| hard && *c > 0.0);
        let truncated = !terminated && self.step >= cfg.episode_steps();

        let e = &mut self.episode;
        e.length = self.step - e.clock_start;
        for (sum, t) in e.reward_sums.iter_mut().zip(terms.as_array()) {
            *sum += t;
        }
        for (n, c) in e.violation_steps.iter_mut().zip(&violations) {
            *n += (*c > 0.0) as u32;
        }
        let (qd, tau) = (w.qd(), w.tau());
        e.power_sums[0] += joint_power(&qd[..NUM_LEG_JOINTS], &tau[..NUM_LEG_JOINTS]);
        e.power_sums[1] += joint_power(&qd[NUM_LEG_JOINTS..], &tau[NUM_LEG_JOINTS..]);
        self.episode.final_position_error = pos_err;
        self.episode.final_orientation_error = rot_err;
        self.episode.final_heading_change = wrap_angle(heading(pose.rotation) - self.spawn_yaw);
        self.episode.terminated = terminated;
        self.episode.truncated = truncated;
        let every = cfg.resample_steps();
        if every > 0 && self.step.is_multiple_of(every) && !terminated && !truncated {
            self.resample_target(shared);
        }
        StepResult {
            reward: terms.total(),
            terms,
            violations,
            terminated,
            truncated,
        }
    }

    /// A new target around the robot's current XY and heading, drawn as at reset
    /// (`command.resample_interval`).
    fn resample_target(&mut self, shared: &TaskShared) {
        let pose = self.world.base_pose();
        let t = pose.translation;
        self.target = sample_target(
            &mut self.rng,
            &shared.config.command,
            self.world.ground(),
            [t.x, t.y],
            heading(pose.rotation),
            shared.ee_default,
        );
        self.arm_goal_stale = true;
        self.update_stances(shared);
    }

    /// [`Env::step`], then a reset if the episode ended; returns the finished
    /// episode's statistics in that case.
    pub fn step_autoreset(
        &mut self,
        action: &[f32],
        shared: &TaskShared,
    ) -> (StepResult, Option<EpisodeInfo>) {
        let result = self.step(action, shared);
        if result.terminated || result.truncated {
            let info = self.episode;
            self.reset(shared);
            (result, Some(info))
        } else {
            (result, None)
        }
    }

    /// EE position error (m) and orientation error (rad) against the target.
    pub fn ee_errors(&self) -> (f32, f32) {
        let ee = self.world.ee_pose();
        let d = ee.translation - self.target.translation;
        (
            d.length(),
            rotation_angle(ee.rotation, self.target.rotation),
        )
    }

    /// The base's yaw from the yaw that faces the target orientation, rad in [−π, π]:
    /// the heading of target · ee_default⁻¹ (about the spawn heading plus the yaw of
    /// the sampled offset), so that facing it leaves the arm only the offset's roll and pitch.
    pub fn heading_error(&self, shared: &TaskShared) -> f32 {
        wrap_angle(heading(self.world.base_pose().rotation) - self.facing(shared))
    }

    /// The yaw that faces the target orientation, rad: the heading of target · ee_default⁻¹.
    fn facing(&self, shared: &TaskShared) -> f32 {
        heading(self.target.rotation * shared.ee_default.inverse())
    }

    /// The horizontal point the base's distance d_base is measured to, m (world XY): with
    /// `reward.base_to_stance`, the nearest of [`Env::stances`]; otherwise, or when there
    /// are none, the target's position moved `reward.base_stance_offset` back along
    /// [`Env::facing`].
    pub fn stance_point(&self, shared: &TaskShared) -> [f32; 2] {
        let r = &shared.config.reward;
        if r.base_to_stance {
            let pose = self.world.base_pose();
            let p = pose.translation;
            let yaw = heading(pose.rotation);
            if let Some(([x, y, _], _)) =
                nearest_stance(&self.stances, [p.x, p.y], yaw, r.stance_yaw_length)
            {
                return [x, y];
            }
        }
        let t = self.target.translation;
        let offset = r.base_stance_offset;
        if offset == 0.0 {
            // The paper's d_base, without a heading to compute every step.
            return [t.x, t.y];
        }
        let (sin, cos) = self.facing(shared).sin_cos();
        [t.x - offset * cos, t.y - offset * sin]
    }

    /// d_base: the base's horizontal distance from the point it walks to
    /// ([`Env::stance_point`]), m.
    pub fn base_distance(&self, shared: &TaskShared) -> f32 {
        horizontal_distance(
            self.world.base_pose().translation,
            self.stance_point(shared),
        )
    }

    /// The weighted reward terms for the current state, given its EE position
    /// error (m) and orientation error (rad) from [`Env::ee_errors`].
    pub fn reward_terms(&self, shared: &TaskShared, pos_err: f32, e_rot: f32) -> RewardTerms {
        let cfg = &shared.config.reward;
        let w = &self.world;
        let e_pos2 = pos_err * pos_err;
        let base = w.base_pose().translation;
        let [sx, sy] = self.stance_point(shared);
        let d_base = horizontal_distance(base, [sx, sy]);
        let r_pose = pose_reward(e_pos2, e_rot, cfg.sigma_pos, cfg.sigma_rot);
        let v = w.base_linvel();
        let speed_towards = if d_base > 0.0 {
            (v.x * (sx - base.x) + v.y * (sy - base.y)) / d_base
        } else {
            0.0
        };
        let (qd, tau) = (w.qd(), w.tau());
        let legs = 0..NUM_LEG_JOINTS;
        let arm = NUM_LEG_JOINTS..NUM_JOINTS;
        RewardTerms {
            pose: cfg.pose_weight * task_reward(r_pose, d_base, cfg),
            power_legs: cfg.power_legs_weight
                * power_reward(
                    joint_power(&qd[legs.clone()], &tau[legs.clone()]),
                    cfg.power_legs_scale,
                ),
            power_arm: cfg.power_arm_weight
                * power_reward(
                    joint_power(&qd[arm.clone()], &tau[arm.clone()]),
                    cfg.power_arm_scale,
                ),
            action_rate_legs: cfg.action_rate_legs_weight
                * action_rate_reward(
                    &self.action[legs.clone()],
                    &self.previous_action[legs],
                    cfg.action_rate_scale,
                ),
            action_rate_arm: cfg.action_rate_arm_weight
                * action_rate_reward(
                    &self.action[arm.clone()],
                    &self.previous_action[arm],
                    cfg.action_rate_scale,
                ),
            approach: cfg.approach_weight * approach_reward(speed_towards, d_base, cfg),
            position: cfg.position_weight * position_reward(e_pos2, cfg.sigma_pos),
            orientation: cfg.orientation_weight * orientation_reward(e_rot, cfg.orientation_sigma),
            heading: cfg.heading_weight
                * heading_reward(self.heading_error(shared), cfg.heading_sigma),
            stance: if cfg.stance_weight > 0.0 {
                cfg.stance_weight * stance_reward(self.stance_distance(shared), cfg.stance_scale)
            } else {
                0.0
            },
            calf_clearance: if cfg.calf_clearance_weight > 0.0 {
                cfg.calf_clearance_weight
                    * calf_clearance_reward(&w.calf_clearances(), cfg.calf_clearance_height)
            } else {
                0.0
            },
            support: cfg.support_weight * support_reward(&w.foot_contacts()),
        }
    }

    /// Writes the observation (see [`TaskConfig::obs_layout`]) into `out`, with noise when
    /// enabled (none on the stance, which is as exact as the target's own slices).
    ///
    /// # Panics
    /// If `out.len()` is not [`TaskConfig::obs_dim`].
    pub fn observe(&mut self, shared: &TaskShared, out: &mut [f32]) {
        let cfg = &shared.config;
        let dim = cfg.obs_dim();
        assert_eq!(out.len(), dim, "observation buffer must hold {dim} values");
        let w = &self.world;
        let pose = w.base_pose();
        let inv = pose.rotation.inverse();
        let put =
            |out: &mut [f32], at: usize, v: Vector| out[at..at + 3].copy_from_slice(&v.to_array());
        put(out, 0, inv * Vector::new(0.0, 0.0, -1.0));
        put(out, 3, inv * w.base_linvel());
        put(out, 6, inv * w.base_angvel());
        for j in 0..NUM_JOINTS {
            out[9 + j] = w.q()[j] - cfg.world.robot.default_q[j];
            out[27 + j] = w.qd()[j];
            out[45 + j] = self.action[j];
        }
        if cfg.arm_integrates() {
            for j in NUM_LEG_JOINTS..NUM_JOINTS {
                out[45 + j] = self.pd_target[j] - cfg.world.robot.default_q[j];
            }
        }
        for (f, c) in w.foot_contacts().iter().enumerate() {
            out[63 + f] = *c as u8 as f32;
        }
        let mut scan = [0.0; SCAN_POINTS];
        w.height_scan(&mut scan);
        for (o, h) in out[67..67 + SCAN_POINTS].iter_mut().zip(scan) {
            *o = (h - pose.translation.z).clamp(-1.0, 1.0);
        }
        put(out, 254, inv * (self.target.translation - pose.translation));
        let mut q = inv * self.target.rotation;
        if q.w < 0.0 {
            q = -q;
        }
        out[257..261].copy_from_slice(&[q.w, q.x, q.y, q.z]);
        if cfg.observe_ee_error {
            let (position, rotation) = self.ee_error();
            put(out, 261, inv * position);
            put(out, 264, inv * rotation);
        }
        if cfg.observe_stance {
            let stance = self.stance_observation(shared);
            out[dim - stance.len()..].copy_from_slice(&stance);
        }
        let n = &cfg.noise;
        if n.enabled {
            let ee_error = if cfg.observe_ee_error {
                EE_ERROR_LAYOUT[0].1.start..EE_ERROR_LAYOUT[1].1.end
            } else {
                0..0
            };
            let groups = [
                (0..3, n.gravity),
                (3..6, n.linear_velocity),
                (6..9, n.angular_velocity),
                (9..27, n.joint_position),
                (27..45, n.joint_velocity),
                (67..67 + SCAN_POINTS, n.height_scan),
                (ee_error, n.ee_error),
            ];
            for (range, std) in groups {
                if std > 0.0 {
                    for o in &mut out[range] {
                        let z: f32 = StandardNormal.sample(&mut self.rng);
                        *o += std * z;
                    }
                }
            }
        }
    }
}

/// Checks that every named value is finite and above `floor` (or at least
/// `floor` when `inclusive`); the error names the first that is not, as
/// `section.name`.
pub(crate) fn check_bounded_below(
    section: &str,
    values: &[(&str, f32)],
    floor: f32,
    inclusive: bool,
) -> Result<(), String> {
    for (name, v) in values {
        let ok = v.is_finite() && if inclusive { *v >= floor } else { *v > floor };
        if !ok {
            let op = if inclusive { ">=" } else { ">" };
            return Err(format!("{section}.{name} must be {op} {floor}, got {v}"));
        }
    }
    Ok(())
}

/// Horizontal distance from `p` to the point `xy`, m.
fn horizontal_distance(p: Vector, [x, y]: [f32; 2]) -> f32 {
    ((p.x - x).powi(2) + (p.y - y).powi(2)).sqrt()
}

/// Roll and pitch (rad) of a rotation, ZYX convention.
pub fn roll_pitch(r: Rotation) -> (f32, f32) {
    let (_, pitch, roll) = r.to_euler(rapier3d::glamx::EulerRot::ZYX);
    (roll, pitch)
}

/// `angle` wrapped into [−π, π], rad.
pub fn wrap_angle(angle: f32) -> f32 {
    use std::f32::consts::{PI, TAU};
    (angle + PI).rem_euclid(TAU) - PI
}
