//! The command: a target end-effector pose in the world frame, drawn at reset
//! and fixed for the episode (SPEC §4).

use rand::Rng;
use rapier3d::glamx::EulerRot;
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

use crate::ground::Ground;

/// Where targets are drawn.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CommandConfig {
    /// Radius of the cylinder around the robot's spawn XY, m (uniform over its area).
    pub radius: f32,
    /// Lowest target height above the local ground, m.
    pub min_height: f32,
    /// Span of target heights above `min_height`, m.
    pub height_span: f32,
    /// Bound of the roll, pitch and yaw offsets from the default EE orientation, rad.
    pub max_angle: f32,
    /// Draw a new target around the robot every this many seconds of an episode
    /// (0 = never: one target per episode, the paper's protocol). A training
    /// aid: 128 envs with 10 s episodes see only ~6 new targets per iteration,
    /// and the arm's reach has to generalise over targets.
    pub resample_interval: f32,
    /// Share of the targets whose bearing from the robot's heading is drawn from the rear
    /// sector alone (|bearing| ≥ 135°), the rest over the whole circle as the paper does
    /// (0, the default). A training aid: the rear quarter of the disc holds a quarter of
    /// the targets and 43 % of the trained policies' position error, because its stances
    /// face the spawn heading behind the robot (TRAINING_LOG §26). The evaluation always
    /// draws uniformly ([`CommandConfig::use_paper_protocol`]).
    pub rear_fraction: f32,
    /// Curriculum on the target radius.
    pub range_curriculum: RangeCurriculum,
}

/// Targets start close (within the arm's reach, no walking needed) and move out to
/// `radius` in steps, each time the finished episodes' mean final position error
/// falls below `advance_below`. Disabled by default: the paper samples the full range.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RangeCurriculum {
    /// Switch.
    pub enabled: bool,
    /// Target radius at the start, m.
    pub start_radius: f32,
    /// Radius added at each advance, m.
    pub step: f32,
    /// Advance when the moving average of the final position error is below this, m.
    pub advance_below: f32,
}

impl Default for RangeCurriculum {
    fn default() -> Self {
        Self {
            enabled: false,
            start_radius: 0.4,
            step: 0.2,
            advance_below: 0.2,
        }
    }
}

impl Default for CommandConfig {
    fn default() -> Self {
        Self {
            radius: 1.2,
            min_height: 0.1,
            height_span: 0.7,
            max_angle: 30f32.to_radians(),
            resample_interval: 0.0,
            rear_fraction: 0.0,
            range_curriculum: RangeCurriculum::default(),
        }
    }
}

impl CommandConfig {
    /// The paper's evaluation protocol: the full target range (no range
    /// curriculum) and one target per episode (no resampling), whatever the
    /// policy was trained with.
    pub fn use_paper_protocol(&mut self) {
        self.range_curriculum.enabled = false;
        self.resample_interval = 0.0;
        self.rear_fraction = 0.0;
    }

    /// All extents must be non-negative.
    pub fn validate(&self) -> Result<(), String> {
        let ok = [
            self.radius,
            self.min_height,
            self.height_span,
            self.max_angle,
            self.resample_interval,
        ]
        .iter()
        .all(|v| *v >= 0.0 && v.is_finite());
        if !ok {
            return Err(
                "command: radius, heights, max_angle and resample_interval must be finite and >= 0"
                    .into(),
            );
        }
        if !(0.0..=1.0).contains(&self.rear_fraction) {
            return Err("command.rear_fraction must be in [0, 1]".into());
        }
        let c = &self.range_curriculum;
        if !(c.start_radius >= 0.0 && c.step > 0.0 && c.advance_below > 0.0) {
            return Err(
                "command.range_curriculum: start_radius >= 0, step > 0 and advance_below > 0"
                    .into(),
            );
        }
        Ok(())
    }
}

/// Draws a target pose. `centre` is the robot's XY at reset, `heading` its yaw
/// (rad), and `ee_default` the EE orientation in the base frame at the default
/// pose. The orientation is the default one at that heading, rotated in its own
/// frame by roll, pitch and yaw offsets, each uniform in ±`max_angle`. With
/// `rear_fraction` > 0, that share of the bearings is drawn within 45° of straight behind.
pub fn sample_target<R: Rng>(
    rng: &mut R,
    cfg: &CommandConfig,
    ground: &Ground,
    centre: [f32; 2],
    heading: f32,
    ee_default: Rotation,
) -> Pose {
    let r = cfg.radius * rng.random::<f32>().sqrt();
    use std::f32::consts::{FRAC_PI_4, PI, TAU};
    // The extra draw only when asked for, so that the paper's targets stay those of a seed.
    let phi = if cfg.rear_fraction > 0.0 && rng.random::<f32>() < cfg.rear_fraction {
        heading + PI + rng.random_range(-FRAC_PI_4..=FRAC_PI_4)
    } else {
        rng.random_range(0.0..TAU)
    };
    let (x, y) = (centre[0] + r * phi.cos(), centre[1] + r * phi.sin());
    let z = ground.height_at(x, y) + cfg.min_height + cfg.height_span * rng.random::<f32>();
    let mut angle = || {
        if cfg.max_angle > 0.0 {
            rng.random_range(-cfg.max_angle..=cfg.max_angle)
        } else {
            0.0
        }
    };
    let (roll, pitch, yaw) = (angle(), angle(), angle());
    let offset = Rotation::from_euler(EulerRot::ZYX, yaw, pitch, roll);
    let rotation = Rotation::from_rotation_z(heading) * ee_default * offset;
    Pose::from_parts(Vector::new(x, y, z), rotation)
}

/// Angle of the rotation taking `a` to `b`, rad in [0, π].
pub fn rotation_angle(a: Rotation, b: Rotation) -> f32 {
    let rel = a.inverse() * b;
    let v = Vector::new(rel.x, rel.y, rel.z).length();
    2.0 * v.atan2(rel.w.abs())
}
