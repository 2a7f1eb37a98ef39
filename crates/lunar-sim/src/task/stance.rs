//! Where the base may stand for the arm to give a target pose.
//!
//! Why: from more than half of the final stances of the trained policies no arm pose
//! within 3 cm and 8.1° of the target exists at all (`pose_probe`, TRAINING_LOG §23), so
//! the base has to learn where to stop, and d_base to the target says nothing about it.
//!
//! How: the EE poses the arm reaches from a level base standing at its default height are
//! sampled once over the arm's joints ([`StanceTable::build`]). A sample with EE pose
//! (p, R) in the base frame gives a target (p*, R*) from the level base of yaw ψ at
//! x = p* − R_z(ψ)·p, with ψ the yaw that best turns R onto R* (the rest of the rotation
//! error is what a level base cannot make up), and, the waist turned while the base turns
//! back about its axis, a whole arc of such stances. [`StanceTable::stances`] keeps the
//! stances whose leftover rotation and height errors are within tolerance, and
//! [`stance_distance`] measures the base's distance to the nearest of them.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;

use super::command::rotation_angle;
use crate::config::{NUM_ARM_JOINTS, NUM_JOINTS, NUM_LEG_JOINTS};
use crate::ground::Ground;
use crate::world::{heading, RobotState, World};

/// A base stance: world x and y of the base, m, and its yaw, rad.
pub type Stance = [f32; 3];

/// How the admitted stances are chosen (see [`StanceTable::stances`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StanceMatch {
    /// Rotation error a stance may leave, rad.
    pub rotation_tolerance: f32,
    /// Height error a stance may leave, m: between the base height the sample needs and
    /// the standing height over the ground at the stance.
    pub height_tolerance: f32,
    /// Most samples kept, each standing for an arc of stances (see
    /// [`StanceTable::candidates`]).
    pub count: usize,
}

/// One arm sample: the EE pose in the base frame of a level base.
#[derive(Clone, Copy, Debug)]
struct ArmSample {
    /// The arm's joints, rad.
    joints: [f32; NUM_ARM_JOINTS],
    position: Vector,
    rotation: Rotation,
    /// World up in the EE frame, R⁻¹ẑ: the part of R a base yaw cannot change.
    up: Vector,
}

/// The EE poses of sampled arm joints, in the base frame, sorted by height.
#[derive(Clone, Debug)]
pub struct StanceTable {
    samples: Vec<ArmSample>,
    /// Height of the standing base over the ground, m.
    standing_height: f32,
    /// The waist joint, when its axis is vertical in the base frame.
    waist: Option<Waist>,
}

/// The arm's first joint turning about a vertical axis. Why it matters: turning the base
/// about that axis while the waist turns back leaves the arm where it was in the world,
/// so each sample stands for a whole arc of stances, and the table needs no samples for
/// them.
#[derive(Clone, Copy, Debug)]
struct Waist {
    /// A point of the axis in the base frame, m.
    axis_point: Vector,
    /// +1 when the joint turns about +z, −1 about −z.
    sign: f32,
    /// The waist angles sampled, rad.
    bounds: [f32; 2],
}

/// Spacing of the waist angles each sample's arc of stances is read at, rad.
const WAIST_STEP: f32 = 0.1;

/// A stance with the arm joints that give the target from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StanceCandidate {
    /// The base's stance.
    pub stance: Stance,
    /// The arm's joints, rad.
    pub arm_joints: [f32; NUM_ARM_JOINTS],
    /// The larger of the rotation and height errors over their tolerances.
    pub mismatch: f32,
}

/// Samples whose EE lies within this box of the base frame (m, half-widths in x and y,
/// top in z) are dropped: there the arm would be inside the trunk or among the legs.
const TRUNK_BOX: [f32; 3] = [0.35, 0.2, 0.05];

/// Whether an EE position in the base frame (m) is inside [`TRUNK_BOX`].
fn inside_trunk(p: Vector) -> bool {
    p.x.abs() < TRUNK_BOX[0] && p.y.abs() < TRUNK_BOX[1] && p.z < TRUNK_BOX[2]
}

/// Widest height error of a sample considered at all, m: rough terrain moves the ground
/// under a stance by less than this from the ground under the target.
const HEIGHT_SEARCH_BAND: f32 = 0.3;

impl StanceTable {
    /// Samples `samples` arm joint vectors, the first `state.q`'s and the rest uniform
    /// within `bounds` (rad; the legs at `state.q`), with the base of `state` (its yaw
    /// taken as 0, its height over the ground as the standing height), seeded by `seed` so
    /// that the table is the same every time. Why the first: the default pose's targets
    /// then admit the stance they were drawn from. Leaves the world at the last sample.
    pub fn build(
        world: &mut World,
        state: &RobotState,
        bounds: &[[f32; 2]; NUM_JOINTS],
        samples: usize,
        seed: u64,
    ) -> Self {
        let base = Pose::from_parts(state.base_position, Rotation::IDENTITY);
        let standing_height = state.base_position.z
            - world
                .ground()
                .height_at(state.base_position.x, state.base_position.y);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut table = Vec::with_capacity(samples);
        for n in 0..samples {
            let mut q = state.q;
            for j in (NUM_LEG_JOINTS..NUM_JOINTS).filter(|_| n > 0) {
                let [lo, hi] = bounds[j];
                q[j] = if hi > lo {
                    rng.random_range(lo..=hi)
                } else {
                    lo
                };
            }
            world.reset(&RobotState {
                q,
                base_rotation: Rotation::IDENTITY,
                ..*state
            });
            let ee = base.inverse() * world.ee_pose();
            let p = ee.translation;
            if !inside_trunk(p) {
                let rotation = ee.rotation.normalize();
                table.push(ArmSample {
                    joints: std::array::from_fn(|k| q[NUM_LEG_JOINTS + k]),
                    position: p,
                    rotation,
                    up: rotation.inverse() * Vector::Z,
                });
            }
        }
        table.sort_by(|a, b| a.position.z.total_cmp(&b.position.z));
        // The waist's axis, from the simulator's own pose of its child link.
        world.reset(&RobotState {
            base_rotation: Rotation::IDENTITY,
            ..*state
        });
        let model = &world.template().model;
        let joint = &model.joints[NUM_LEG_JOINTS];
        let waist = model
            .links
            .iter()
            .position(|l| l.body == joint.child)
            .and_then(|link| {
                let pose = base.inverse() * world.link_pose(link);
                let axis = pose.rotation * joint.axis_in_child;
                (axis.z.abs() > 1.0 - 1e-5).then_some(Waist {
                    axis_point: pose.translation,
                    sign: axis.z.signum(),
                    bounds: bounds[NUM_LEG_JOINTS],
                })
            });
        Self {
            samples: table,
            standing_height,
            waist,
        }
    }

    /// Number of samples kept (those outside the trunk).
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether no sample was kept.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Height of the standing base over the ground, m.
    pub fn standing_height(&self) -> f32 {
        self.standing_height
    }

    /// The stances of a level, standing base from which the arm gives `target` (world),
    /// on `ground`: those of [`StanceTable::candidates`], without their joints.
    pub fn stances(&self, target: Pose, ground: &Ground, m: &StanceMatch) -> Vec<Stance> {
        self.candidates(target, ground, m)
            .iter()
            .map(|c| c.stance)
            .collect()
    }

    /// The stances of a level, standing base from which the arm gives `target` (world),
    /// on `ground`, with their arm joints.
    ///
    /// A sample's mismatch is the larger of its rotation error over
    /// `m.rotation_tolerance` and its height error over `m.height_tolerance`. The `m.count`
    /// samples with the least mismatch (the height read over the ground under the target)
    /// are each turned through the waist's range in [`WAIST_STEP`]s (and at their own waist
    /// angle), the base turning back about the waist's axis: the rotation error stays, the
    /// height error is read again over the ground at each stance, and stances that would
    /// put the EE inside the trunk are dropped. Of these, those within both tolerances are
    /// kept, or the best one alone if none is.
    pub fn candidates(
        &self,
        target: Pose,
        ground: &Ground,
        m: &StanceMatch,
    ) -> Vec<StanceCandidate> {
        let t = target.translation;
        let target_up = target.rotation.inverse() * Vector::Z;
        // The EE height over the base that puts the base at its standing height over the
        // ground under the target.
        let wanted = t.z - ground.height_at(t.x, t.y) - self.standing_height;
        let from = self
            .samples
            .partition_point(|s| s.position.z < wanted - HEIGHT_SEARCH_BAND);
        let to = self
            .samples
            .partition_point(|s| s.position.z <= wanted + HEIGHT_SEARCH_BAND);
        // A rotation error is never below the angle between the up vectors, so samples
        // whose up vector is far off are skipped before anything else is computed.
        let up_cos = (4.0 * m.rotation_tolerance).min(std::f32::consts::PI).cos();
        // (mismatch, rotation error, the base yaw at the sample's own waist angle, sample)
        let mut scored: Vec<(f32, f32, f32, &ArmSample)> = Vec::new();
        for s in &self.samples[from..to] {
            if s.up.dot(target_up) < up_cos {
                continue;
            }
            let yaw = heading(target.rotation * s.rotation.inverse());
            let rotation_error =
                rotation_angle(Rotation::from_rotation_z(yaw) * s.rotation, target.rotation);
            let height_error = (wanted - s.position.z).abs();
            let mismatch =
                (rotation_error / m.rotation_tolerance).max(height_error / m.height_tolerance);
            scored.push((mismatch, rotation_error, yaw, s));
        }
        if scored.is_empty() {
            return Vec::new();
        }
        let count = m.count.clamp(1, scored.len());
        scored.select_nth_unstable_by(count - 1, |a, b| a.0.total_cmp(&b.0));
        scored.truncate(count);
        let mut out = Vec::new();
        for (_, rotation_error, yaw, s) in scored {
            let own = s.joints[0];
            // The waist's range in steps, then the sample's own angle (no allocation: this
            // runs at every reset and resampled target).
            let grid = self.waist.map(|w| {
                let steps = ((w.bounds[1] - w.bounds[0]) / WAIST_STEP).floor() as usize;
                (0..=steps).map(move |k| w.bounds[0] + k as f32 * WAIST_STEP)
            });
            for angle in grid.into_iter().flatten().chain([own]) {
                // The waist turned by δ turns the arm by R_z(±δ) about the waist's axis;
                // the base turned back by as much keeps the EE's world pose.
                let (p, turn) = match self.waist {
                    Some(w) => {
                        let delta = w.sign * (angle - own);
                        let r = Rotation::from_rotation_z(delta);
                        (w.axis_point + r * (s.position - w.axis_point), delta)
                    }
                    None => (s.position, 0.0),
                };
                if inside_trunk(p) {
                    continue;
                }
                let base_yaw = yaw - turn;
                let offset = Rotation::from_rotation_z(base_yaw) * p;
                let (x, y) = (t.x - offset.x, t.y - offset.y);
                let base_z = ground.height_at(x, y) + self.standing_height;
                let height_error = (t.z - s.position.z - base_z).abs();
                let mut arm_joints = s.joints;
                arm_joints[0] = angle;
                out.push(StanceCandidate {
                    stance: [x, y, base_yaw],
                    arm_joints,
                    mismatch: (rotation_error / m.rotation_tolerance)
                        .max(height_error / m.height_tolerance),
                });
            }
        }
        let best = out.iter().map(|c| c.mismatch).fold(f32::INFINITY, f32::min);
        let keep = best.max(1.0);
        out.retain(|c| c.mismatch <= keep);
        out
    }
}

/// Distance from the base at `xy` (m, world) with yaw `yaw` (rad) to the nearest of
/// `stances`, m: √(Δx² + Δy² + (ℓ·Δψ)²) with Δψ wrapped to [−π, π] and ℓ = `yaw_length`
/// (m/rad), so that standing in the right place facing the wrong way still counts as far.
/// Infinite when there are no stances.
pub fn stance_distance(stances: &[Stance], xy: [f32; 2], yaw: f32, yaw_length: f32) -> f32 {
    nearest_stance(stances, xy, yaw, yaw_length).map_or(f32::INFINITY, |(_, d)| d)
}

/// The nearest of `stances` to the base at `xy` with yaw `yaw`, with its distance as
/// [`stance_distance`] measures it; `None` when there are no stances.
pub fn nearest_stance(
    stances: &[Stance],
    [x, y]: [f32; 2],
    yaw: f32,
    yaw_length: f32,
) -> Option<(Stance, f32)> {
    stances
        .iter()
        .map(|s @ [sx, sy, syaw]| {
            let turn = super::wrap_angle(yaw - syaw) * yaw_length;
            (
                *s,
                ((x - sx).powi(2) + (y - sy).powi(2) + turn * turn).sqrt(),
            )
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
}
