//! The task's left–right mirror: observations and actions reflected through the base's
//! x–z plane.
//!
//! Why: the robot is left–right symmetric to within millimetres (`assets/go2_wx250s.urdf`),
//! and so is the task's target distribution, but a learned policy need not be. On
//! `arm-servo-pf-goal-avg`, every one of the contacts made with the base tilted came rolled
//! to the right (TRAINING_LOG §29). The mirror lets a probe run a policy's mirror image,
//! π_M(o) = M_a π(M_o o), which acts on a state as the policy acts on its reflection.
//!
//! Each map is a signed permutation, its own inverse: out\[i\] = sign\[i\] × in\[source\[i\]\].
//! Under the reflection y → −y, a vector in the base frame (gravity, linear velocity,
//! positions) keeps x and z and negates y; a pseudo-vector (angular velocity, a rotation
//! vector) negates x and z and keeps y; a quaternion (w, x, y, z) becomes (w, −x, y, −z).
//! The left legs swap with the right ones, and the joints about x or z (hip abduction, the
//! arm's waist, forearm roll and wrist rotate) negate. Their default angles are 0 or
//! mirror images, so the offsets from the default pose mirror as the angles do.

use super::TaskConfig;
use crate::config::{NUM_JOINTS, NUM_LEG_JOINTS};
use crate::world::{SCAN_NX, SCAN_NY};

/// The arm joints (indices among its six: waist, forearm roll, wrist rotate) whose axis is z
/// or x in their parent's frame: a reflection negates them.
const NEGATED_ARM_JOINTS: [usize; 3] = [0, 3, 5];

/// A signed permutation of a vector's entries.
#[derive(Clone, Debug, PartialEq)]
struct SignedPermutation {
    source: Vec<usize>,
    sign: Vec<f32>,
}

impl SignedPermutation {
    fn identity(len: usize) -> Self {
        Self {
            source: (0..len).collect(),
            sign: vec![1.0; len],
        }
    }

    fn set(&mut self, at: usize, source: usize, sign: f32) {
        self.source[at] = source;
        self.sign[at] = sign;
    }

    /// A vector (x, y, z) at `at`: y negates.
    fn vector(&mut self, at: usize) {
        self.set(at + 1, at + 1, -1.0);
    }

    /// A pseudo-vector (x, y, z) at `at`: x and z negate.
    fn pseudo_vector(&mut self, at: usize) {
        self.set(at, at, -1.0);
        self.set(at + 2, at + 2, -1.0);
    }

    /// The 18 joints in [`crate::config::JOINT_NAMES`] order at `at`.
    fn joints(&mut self, at: usize) {
        for leg in 0..4 {
            // FL <-> FR, RL <-> RR: legs 0 <-> 1 and 2 <-> 3.
            let other = leg ^ 1;
            for k in 0..3 {
                let sign = if k == 0 { -1.0 } else { 1.0 };
                self.set(at + 3 * leg + k, at + 3 * other + k, sign);
            }
        }
        for i in NEGATED_ARM_JOINTS {
            let j = at + NUM_LEG_JOINTS + i;
            self.set(j, j, -1.0);
        }
    }

    fn apply(&self, input: &[f32], out: &mut [f32]) {
        for ((o, s), sign) in out.iter_mut().zip(&self.source).zip(&self.sign) {
            *o = sign * input[*s];
        }
    }
}

/// The mirror of one task's observations and actions (see the module's doc).
#[derive(Clone, Debug)]
pub struct Mirror {
    observation: SignedPermutation,
    action: SignedPermutation,
}

impl Mirror {
    /// The maps for `cfg`'s observation layout ([`TaskConfig::obs_layout`]) and arm
    /// actions: joint offsets or rates, or the EE's twist in the base frame with
    /// [`TaskConfig::arm_twist`].
    pub fn new(cfg: &TaskConfig) -> Self {
        let mut obs = SignedPermutation::identity(cfg.obs_dim());
        // Slice by slice from the task's own layout, so that a slice added to it must be
        // given its reflection here.
        for (name, range) in cfg.obs_layout() {
            let at = range.start;
            match name {
                "projected_gravity"
                | "base_linear_velocity"
                | "target_position"
                | "ee_position_error" => obs.vector(at),
                "base_angular_velocity" | "ee_rotation_error" => obs.pseudo_vector(at),
                // The previous action's arm part is its PD target's offset when the arm
                // integrates: a joint-space quantity either way.
                "joint_position_offset" | "joint_velocity" | "previous_action" => obs.joints(at),
                "foot_contact" => {
                    for (foot, other) in [(0, 1), (1, 0), (2, 3), (3, 2)] {
                        obs.set(at + foot, at + other, 1.0);
                    }
                }
                "height_scan" => {
                    for i in 0..SCAN_NX {
                        for k in 0..SCAN_NY {
                            let row = at + i * SCAN_NY;
                            obs.set(row + k, row + (SCAN_NY - 1 - k), 1.0);
                        }
                    }
                }
                // (w, x, y, z): x and z negate.
                "target_orientation_wxyz" => {
                    obs.set(at + 1, at + 1, -1.0);
                    obs.set(at + 3, at + 3, -1.0);
                }
                // (x forward, y left): y negates.
                "stance_offset" => obs.set(at + 1, at + 1, -1.0),
                "stance_yaw_error" => obs.set(at, at, -1.0),
                other => panic!("the mirror has no reflection for observation slice {other}"),
            }
        }
        let mut action = SignedPermutation::identity(NUM_JOINTS);
        action.joints(0);
        if cfg.arm_twist() {
            // The arm's actions are the EE's linear then angular velocity, base frame.
            for j in NUM_LEG_JOINTS..NUM_JOINTS {
                action.set(j, j, 1.0);
            }
            action.vector(NUM_LEG_JOINTS);
            action.pseudo_vector(NUM_LEG_JOINTS + 3);
        }
        Self {
            observation: obs,
            action,
        }
    }

    /// The observation's map as (source, sign): entry i of the mirror image is
    /// sign\[i\] × entry source\[i\] of the observation. For a trainer's symmetry loss.
    pub fn observation_map(&self) -> (&[usize], &[f32]) {
        (&self.observation.source, &self.observation.sign)
    }

    /// The action's map as (source, sign), as [`Mirror::observation_map`].
    pub fn action_map(&self) -> (&[usize], &[f32]) {
        (&self.action.source, &self.action.sign)
    }

    /// Writes the mirror image of one env's observation `obs` into `out` (both of
    /// [`TaskConfig::obs_dim`] entries).
    pub fn observation(&self, obs: &[f32], out: &mut [f32]) {
        assert_eq!(
            obs.len(),
            self.observation.source.len(),
            "observation length"
        );
        assert_eq!(out.len(), obs.len(), "output length");
        self.observation.apply(obs, out);
    }

    /// Writes the mirror image of one env's action `action` into `out` (both of
    /// [`super::ACTION_DIM`] entries).
    pub fn action(&self, action: &[f32], out: &mut [f32]) {
        assert_eq!(action.len(), NUM_JOINTS, "action length");
        assert_eq!(out.len(), NUM_JOINTS, "output length");
        self.action.apply(action, out);
    }
}
