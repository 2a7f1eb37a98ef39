//! The arm's forward kinematics without the physics, and a bounded coordinate descent
//! over joint angles.
//!
//! Why: a kinematic search through [`crate::world::World::reset`] clones the whole physics
//! state for every pose it tries (about a millisecond for a search), which is fine for a
//! probe and far too slow inside an environment step. The chain here is read once from the
//! multibody's joint frames and composes three poses for each of its six links per
//! evaluation.

use rapier3d::dynamics::Multibody;
use rapier3d::prelude::{Pose, Rotation, Vector};

use crate::config::NUM_ARM_JOINTS;

/// Damping λ of [`ArmChain::solve_pose`]'s least-squares steps, in the error's units (m).
/// Why: near a singular posture the plain pseudo-inverse asks for unbounded steps.
pub const SOLVE_DAMPING: f32 = 0.02;

/// The largest change of any joint in one step of [`ArmChain::solve_pose`], rad. Why: the
/// linearisation holds only near the current joints.
pub const SOLVE_MAX_STEP: f32 = 0.5;

/// One multibody link on the way from the base to the EE's link: where its joint sits
/// in the parent link (`frame1`) and the inverse of where it sits in this link
/// (`frame2_inverse`), and which arm joint (0..6) turns it, if any (fixed links: none).
#[derive(Clone, Debug)]
struct ChainLink {
    frame1: Pose,
    frame2_inverse: Pose,
    arm_joint: Option<usize>,
    /// The link's collision boxes, if the arm's joints move it.
    boxes: Vec<LinkBox>,
}

/// A box bounding one of a link's colliders: its centre and axes in the link's frame,
/// and its half extents along them, m.
#[derive(Clone, Copy, Debug)]
pub struct LinkBox {
    /// Centre and axes in the link's frame.
    pub centre: Pose,
    /// Half extents along the box's axes, m.
    pub half_extents: Vector,
}

/// The kinematic chain from the base (root link) to the end effector, with the arm's six
/// joint angles as its only inputs (the legs do not move the arm).
#[derive(Clone, Debug)]
pub struct ArmChain {
    links: Vec<ChainLink>,
    ee_offset: Pose,
}

impl ArmChain {
    /// Reads the chain from `multibody`: the links from the root to multibody link
    /// `ee_link` (the EE's link), with `arm_links[i]` the multibody link that arm joint `i`
    /// turns, and `ee_offset` the EE frame in the EE's link frame. Every joint on the way
    /// must be fixed or one of the arm's revolute joints (about its frame's X axis, as
    /// Rapier's revolute joints are). `boxes(id)` gives multibody link `id`'s collision
    /// boxes; they are kept for the links from the first arm joint on.
    pub fn from_multibody(
        multibody: &Multibody,
        ee_link: usize,
        arm_links: [usize; NUM_ARM_JOINTS],
        ee_offset: Pose,
        boxes: impl Fn(usize) -> Vec<LinkBox>,
    ) -> Result<Self, String> {
        let mut links = Vec::new();
        let mut id = ee_link;
        while id != 0 {
            let link = multibody
                .link(id)
                .ok_or_else(|| format!("multibody link {id} is missing"))?;
            let arm_joint = arm_links.iter().position(|l| *l == id);
            let dofs = link.joint().ndofs();
            if dofs != arm_joint.map_or(0, |_| 1) {
                return Err(format!(
                    "link {id} on the arm's chain has {dofs} DoFs: only the arm's joints may move it"
                ));
            }
            let data = &link.joint().data;
            links.push(ChainLink {
                frame1: data.local_frame1,
                frame2_inverse: data.local_frame2.inverse(),
                arm_joint,
                boxes: boxes(id),
            });
            id = link
                .parent_id()
                .ok_or_else(|| format!("multibody link {id} has no parent"))?;
        }
        links.reverse();
        // The boxes of the links that the arm's joints do not move are the base's.
        let first = links
            .iter()
            .position(|l| l.arm_joint.is_some())
            .unwrap_or(0);
        for link in &mut links[..first] {
            link.boxes.clear();
        }

        if (0..NUM_ARM_JOINTS).any(|j| !links.iter().any(|l| l.arm_joint == Some(j))) {
            return Err("every arm joint must lie between the base and the EE".into());
        }
        Ok(Self { links, ee_offset })
    }

    /// The number of link frames [`ArmChain::ee_pose_with_links`] writes.
    pub fn num_links(&self) -> usize {
        self.links.len()
    }

    /// World pose of the EE with the base (root link) at `base` and the arm's joints at
    /// `q`, rad.
    pub fn ee_pose(&self, base: Pose, q: &[f32; NUM_ARM_JOINTS]) -> Pose {
        self.walk(base, q, |_, _, _| {})
    }

    /// [`ArmChain::ee_pose`], writing the world origin of each link on the chain (base
    /// first excluded, the EE's link last) into `origins`, as many as it holds.
    pub fn ee_pose_with_links(
        &self,
        base: Pose,
        q: &[f32; NUM_ARM_JOINTS],
        origins: &mut [Vector],
    ) -> Pose {
        let mut k = 0;
        self.walk(base, q, |_, _, pose| {
            if let Some(o) = origins.get_mut(k) {
                *o = pose.translation;
            }
            k += 1;
        })
    }

    /// Composes the chain from `base` with the arm's joints at `q`, rad, calling `visit`
    /// for each link with the link, its joint's frame in the world (before the joint's
    /// turn) and the link's world pose; returns the EE's world pose. The one walk that
    /// every reading of the chain shares.
    fn walk(
        &self,
        base: Pose,
        q: &[f32; NUM_ARM_JOINTS],
        mut visit: impl FnMut(&ChainLink, Pose, Pose),
    ) -> Pose {
        let mut pose = base;
        for link in &self.links {
            let frame = pose * link.frame1;
            let turn = link
                .arm_joint
                .map_or(Rotation::IDENTITY, |j| Rotation::from_rotation_x(q[j]));
            pose = frame * Pose::from_rotation(turn) * link.frame2_inverse;
            visit(link, frame, pose);
        }
        pose * self.ee_offset
    }

    /// [`ArmChain::ee_pose`], and the Jacobian of the EE's twist in the world (rows: the
    /// EE point's linear velocity, m/s, then the angular velocity, rad/s) with respect to
    /// the arm's joint speeds (columns, rad/s): for revolute joint i with world axis aᵢ
    /// through pᵢ, column i is [aᵢ × (p_ee − pᵢ); aᵢ].
    pub fn ee_pose_and_jacobian(
        &self,
        base: Pose,
        q: &[f32; NUM_ARM_JOINTS],
    ) -> (Pose, nalgebra::SMatrix<f32, 6, NUM_ARM_JOINTS>) {
        let mut axes = [(Vector::ZERO, Vector::ZERO); NUM_ARM_JOINTS];
        let ee = self.walk(base, q, |link, frame, _| {
            if let Some(j) = link.arm_joint {
                axes[j] = (frame.rotation * Vector::X, frame.translation);
            }
        });
        let mut jac = nalgebra::SMatrix::<f32, 6, NUM_ARM_JOINTS>::zeros();
        for (i, (axis, at)) in axes.iter().enumerate() {
            let v = axis.cross(ee.translation - *at);
            for (row, x) in v.to_array().into_iter().chain(axis.to_array()).enumerate() {
                jac[(row, i)] = x;
            }
        }
        (ee, jac)
    }

    /// The arm's joints, within `bounds` (rad), that bring the EE to `target` from the base
    /// at `base`: up to `iterations` damped least-squares steps from `start` on the error
    /// [target − EE position, m; `weight` × the rotation vector from the EE's orientation
    /// to the target's, rad], each step capped at [`SOLVE_MAX_STEP`] per joint and the
    /// joints clamped to `bounds` after it. `weight` is in m/rad. Where the pose is out of
    /// reach it settles where the weighted errors balance. Why this and not
    /// [`coordinate_descent`] alone: coordinate descent crawls along the narrow valleys of
    /// a reachable pose and stops centimetres short of it, where these steps converge.
    pub fn solve_pose(
        &self,
        base: Pose,
        start: [f32; NUM_ARM_JOINTS],
        bounds: &[[f32; 2]; NUM_ARM_JOINTS],
        target: Pose,
        weight: f32,
        iterations: usize,
    ) -> [f32; NUM_ARM_JOINTS] {
        let mut q = start;
        for _ in 0..iterations {
            let (ee, mut jac) = self.ee_pose_and_jacobian(base, &q);
            let dp = target.translation - ee.translation;
            let mut rel = target.rotation * ee.rotation.inverse();
            if rel.w < 0.0 {
                rel = -rel;
            }
            let dr = weight * rel.to_scaled_axis();
            let error = nalgebra::Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z);
            if error.norm() < 1e-6 {
                break;
            }
            for mut row in jac.fixed_rows_mut::<3>(3).row_iter_mut() {
                row *= weight;
            }
            let damped = jac * jac.transpose()
                + nalgebra::Matrix6::identity() * (SOLVE_DAMPING * SOLVE_DAMPING);
            let Some(cholesky) = damped.cholesky() else {
                break;
            };
            let step = jac.transpose() * cholesky.solve(&error);
            let largest = step.amax();
            let scale = if largest > SOLVE_MAX_STEP {
                SOLVE_MAX_STEP / largest
            } else {
                1.0
            };
            for (i, qi) in q.iter_mut().enumerate() {
                *qi = (*qi + scale * step[i]).clamp(bounds[i][0], bounds[i][1]);
            }
        }
        q
    }

    /// [`ArmChain::ee_pose`], and the lowest corner of each collision box that the arm's
    /// joints move, passed to `lowest` as the box centre's world (x, y) and the corner's
    /// world z, m. Why the centre's (x, y): it is where a caller reads the terrain's height
    /// under the box, once per box.
    pub fn ee_pose_with_box_bottoms(
        &self,
        base: Pose,
        q: &[f32; NUM_ARM_JOINTS],
        mut lowest: impl FnMut(f32, f32, f32),
    ) -> Pose {
        self.walk(base, q, |link, _, pose| {
            for b in &link.boxes {
                let centre = pose * b.centre;
                // The box's axes' z components: the lowest corner sits Σ|zᵢ|·hᵢ below.
                let drop = (centre.rotation * Vector::X).z.abs() * b.half_extents.x
                    + (centre.rotation * Vector::Y).z.abs() * b.half_extents.y
                    + (centre.rotation * Vector::Z).z.abs() * b.half_extents.z;
                let c = centre.translation;
                lowest(c.x, c.y, c.z - drop);
            }
        })
    }
}

/// Minimises `cost` over `q` within `bounds` (rad) by coordinate descent: each
/// coordinate in turn tries a step either way, clamped to its bounds, and keeps any
/// improvement; steps start at 0.4 rad and halve, when a sweep improves nothing, down
/// to 1 mrad. Returns the best point and its cost. Why this and not Newton steps: the
/// costs searched have kinks (clamped joints, clearance penalties) and it needs no
/// derivatives.
pub fn coordinate_descent<const N: usize>(
    start: [f32; N],
    bounds: &[[f32; 2]; N],
    mut cost: impl FnMut(&[f32; N]) -> f32,
) -> ([f32; N], f32) {
    let (mut q, mut step) = (start, 0.4f32);
    let mut best = cost(&q);
    while step > 1e-3 {
        let mut improved = false;
        for j in 0..N {
            for sign in [-1.0f32, 1.0] {
                let mut c = q;
                c[j] = (c[j] + sign * step).clamp(bounds[j][0], bounds[j][1]);
                let e = cost(&c);
                if e < best {
                    (best, q, improved) = (e, c, true);
                }
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
    (q, best)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coordinate_descent_finds_a_bounded_quadratics_minimum() {
        // Minimum of (x − 0.3)² + (y + 2)² on [−1, 1]²: (0.3, −1), cost 1.
        let bounds = [[-1.0, 1.0]; 2];
        let (q, c) = coordinate_descent([0.0, 0.0], &bounds, |q| {
            (q[0] - 0.3).powi(2) + (q[1] + 2.0).powi(2)
        });
        assert!((q[0] - 0.3).abs() < 2e-3, "{q:?}");
        assert_eq!(q[1], -1.0);
        assert!((c - 1.0).abs() < 1e-5, "{c}");
    }
}
