//! Loading the Go2 + WX250s URDF into Rapier as one multibody (reduced coordinates).
//!
//! The result is a [`RobotModel`] (handles and per-joint facts, immutable) and a
//! [`PhysicsState`] (the Rapier sets), built once and cloned into every world.

use rapier3d::glamx::EulerRot;
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

use crate::arm_kinematics::{ArmChain, LinkBox};
use crate::config::{RobotConfig, FOOT_LINKS, JOINT_NAMES, NUM_FEET, NUM_JOINTS, NUM_LEG_JOINTS};

/// Collision group of the terrain.
pub const TERRAIN_GROUP: Group = Group::GROUP_1;
/// Collision group of every robot collider. Robot colliders only test against
/// the terrain: self-contacts are off in the multibody, and the pool's worlds
/// never share a physics state.
pub const ROBOT_GROUP: Group = Group::GROUP_2;

/// All Rapier containers of one world. Cloning it is how a world is reset
/// exactly: contact caches and warm-start impulses come back with it.
#[derive(Clone, Default)]
pub struct PhysicsState {
    /// Rigid bodies (one per robot link, plus the fixed terrain body).
    pub bodies: RigidBodySet,
    /// Colliders.
    pub colliders: ColliderSet,
    /// Unused, but required by the pipeline.
    pub impulse_joints: ImpulseJointSet,
    /// The robot's multibody.
    pub multibody_joints: MultibodyJointSet,
    /// Island manager.
    pub islands: IslandManager,
    /// Broad phase.
    pub broad_phase: BroadPhaseBvh,
    /// Narrow phase, which holds the contact pairs.
    pub narrow_phase: NarrowPhase,
    /// Continuous collision detection state (unused at dt = 5 ms).
    pub ccd: CCDSolver,
    /// Unused, but required by the pipeline.
    pub soft_bodies: SoftBodySet,
}

/// One actuated revolute joint of the multibody.
#[derive(Clone, Copy, Debug)]
pub struct JointInfo {
    /// Multibody link index of the child link.
    pub link: usize,
    /// Index of this joint's coordinate in the multibody's generalised velocity.
    pub dof: usize,
    /// Rigid body of the child link.
    pub child: RigidBodyHandle,
    /// Rigid body of the parent link.
    pub parent: RigidBodyHandle,
    /// Joint axis in the child link frame (unit vector).
    pub axis_in_child: Vector,
    /// Lower and upper joint limit from the URDF, rad.
    pub limits: [f32; 2],
}

/// One link of the robot.
#[derive(Clone, Debug)]
pub struct LinkInfo {
    /// URDF link name.
    pub name: String,
    /// Its rigid body.
    pub body: RigidBodyHandle,
    /// Multibody link index.
    pub link: usize,
    /// Mass from the URDF, kg.
    pub mass: f32,
}

/// Immutable facts about the loaded robot, shared by all worlds.
#[derive(Clone, Debug)]
pub struct RobotModel {
    /// Index of the robot's multibody in the joint set.
    pub multibody: MultibodyIndex,
    /// Links in URDF order; `links[0]` is the root (`base`).
    pub links: Vec<LinkInfo>,
    /// Actuated joints in [`JOINT_NAMES`] order.
    pub joints: [JointInfo; NUM_JOINTS],
    /// Foot sphere colliders, FL, FR, RL, RR.
    pub feet: [ColliderHandle; NUM_FEET],
    /// Radius of the foot spheres, m.
    pub foot_radius: f32,
    /// Every other robot collider with the index (into `links`) of its link.
    pub body_colliders: Vec<(ColliderHandle, usize)>,
    /// Each calf's cylinders (the shin above its foot), FL, FR, RL, RR: the body colliders
    /// that end most episodes that end early, whose clearance the task may pay for.
    pub calf_cylinders: [Vec<ColliderHandle>; NUM_FEET],
    /// Index (into `links`) of the link carrying the end effector.
    pub ee_link: usize,
    /// End-effector frame in that link's frame.
    pub ee_offset: Pose,
    /// Total robot mass, kg.
    pub total_mass: f32,
    /// The arm's kinematic chain from the base to the EE, for searches that need no physics.
    pub arm_chain: ArmChain,
}

impl RobotModel {
    /// The links' URDF names, in [`RobotModel::links`] order (what a link index names).
    pub fn link_names(&self) -> Vec<&str> {
        self.links.iter().map(|l| l.name.as_str()).collect()
    }
}

/// Parses the URDF text and inserts the robot into a fresh [`PhysicsState`].
///
/// Applies what the loader leaves out: armature and damping per DoF (the free
/// root gets none, undoing Rapier's default 0.1 angular damping), joint-limit
/// softness, friction and collision groups.
pub fn load_robot(urdf: &str, cfg: &RobotConfig) -> Result<(PhysicsState, RobotModel), String> {
    let options = UrdfLoaderOptions {
        create_colliders_from_collision_shapes: true,
        create_colliders_from_visual_shapes: false,
        apply_imported_mass_props: true,
        rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
        collider_blueprint: ColliderBuilder::default().density(0.0).collision_groups(
            InteractionGroups::new(ROBOT_GROUP, TERRAIN_GROUP, InteractionTestMode::And),
        ),
        ..Default::default()
    };
    let (urdf_robot, robot) = UrdfRobot::from_str(urdf, options, std::path::Path::new("."))
        .map_err(|e| format!("cannot parse URDF: {e}"))?;
    let link_names: Vec<String> = urdf_robot
        .links
        .iter()
        .map(|l| robot.links[l.urdf_link_index].name.clone())
        .collect();
    let link_masses: Vec<f32> = urdf_robot
        .links
        .iter()
        .map(|l| robot.links[l.urdf_link_index].inertial.mass.value as f32)
        .collect();
    let joint_names: Vec<String> = urdf_robot
        .joints
        .iter()
        .map(|j| robot.joints[j.urdf_joint_index].name.clone())
        .collect();
    let joint_limits: Vec<[f32; 2]> = urdf_robot
        .joints
        .iter()
        .map(|j| {
            let l = &robot.joints[j.urdf_joint_index].limit;
            [l.lower as f32, l.upper as f32]
        })
        .collect();
    let urdf_robot_link_index: Vec<usize> =
        urdf_robot.links.iter().map(|l| l.urdf_link_index).collect();
    let joint_links: Vec<(usize, usize)> = urdf_robot
        .joints
        .iter()
        .map(|j| (j.link1, j.link2))
        .collect();

    let mut state = PhysicsState::default();
    let handles = urdf_robot.insert_using_multibody_joints(
        &mut state.bodies,
        &mut state.colliders,
        &mut state.multibody_joints,
        UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
    );

    let root_body = handles.links[0].body;
    let multibody = state
        .multibody_joints
        .rigid_body_link(root_body)
        .ok_or("the URDF root is not part of a multibody")?
        .multibody;
    let link_of = |state: &PhysicsState, body: RigidBodyHandle| -> Result<usize, String> {
        let id = state
            .multibody_joints
            .rigid_body_link(body)
            .ok_or("a robot link is not part of the multibody")?;
        if id.multibody != multibody {
            return Err("the robot must form a single multibody".into());
        }
        Ok(id.id)
    };

    let mut links = Vec::with_capacity(handles.links.len());
    for (i, h) in handles.links.iter().enumerate() {
        // The loader ignores an inertial origin's rotation: refuse it rather than mis-simulate.
        let inertial = &robot.links[urdf_robot_link_index[i]].inertial;
        if inertial.origin.rpy.iter().any(|a| *a != 0.0) {
            return Err(format!(
                "link {}: inertial rpy must be 0 (give the tensor in the link frame)",
                link_names[i]
            ));
        }
        links.push(LinkInfo {
            name: link_names[i].clone(),
            body: h.body,
            link: link_of(&state, h.body)?,
            mass: link_masses[i],
        });
    }
    if links[0].link != 0 {
        return Err("the URDF root link must be the multibody root".into());
    }

    let mb = state
        .multibody_joints
        .get_multibody_mut(multibody)
        .ok_or("multibody vanished")?;
    let mut joints = Vec::with_capacity(NUM_JOINTS);
    for (j, name) in JOINT_NAMES.iter().enumerate() {
        let k = joint_names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| format!("URDF has no joint named {name}"))?;
        let (parent_link, child_link) = joint_links[k];
        let child = handles.links[child_link].body;
        let parent = handles.links[parent_link].body;
        let link_id = links[child_link].link;
        let link = mb.link_mut(link_id).ok_or("missing multibody link")?;
        if link.joint().ndofs() != 1 {
            return Err(format!("joint {name} must be revolute (1 DoF)"));
        }
        let group = cfg.group(j);
        let (freq, ratio) = cfg.joint_limit_softness;
        link.joint.data.softness = SpringCoefficients::new(freq, ratio);
        let axis_in_child = link.joint().data.local_frame2.rotation * Vector::X;
        let dof = link.assembly_id();
        mb.armature_mut()[dof] = group.armature;
        mb.damping_mut()[dof] = group.damping;
        joints.push(JointInfo {
            link: link_id,
            dof,
            child,
            parent,
            axis_in_child,
            limits: joint_limits[k],
        });
    }
    // The free root: no artificial damping, no armature.
    for dof in 0..6 {
        mb.damping_mut()[dof] = 0.0;
        mb.armature_mut()[dof] = 0.0;
    }
    if mb.ndofs() != 6 + NUM_JOINTS {
        return Err(format!(
            "expected {} DoFs, the URDF gives {}",
            6 + NUM_JOINTS,
            mb.ndofs()
        ));
    }

    let mut feet = Vec::with_capacity(NUM_FEET);
    let mut foot_radius = 0.0;
    let mut body_colliders = Vec::new();
    let mut calf_cylinders: [Vec<ColliderHandle>; NUM_FEET] = Default::default();
    for (i, h) in handles.links.iter().enumerate() {
        let foot_slot = FOOT_LINKS.iter().position(|n| *n == link_names[i]);
        for c in &h.colliders {
            let collider = &mut state.colliders[c.handle];
            let ball = collider.shape().as_ball().map(|b| b.radius);
            match (foot_slot, ball) {
                (Some(slot), Some(radius)) => {
                    collider.set_friction(cfg.foot_friction);
                    feet.push((slot, c.handle));
                    foot_radius = radius;
                }
                _ => {
                    if let (Some(slot), Some(_)) = (foot_slot, collider.shape().as_cylinder()) {
                        calf_cylinders[slot].push(c.handle);
                    }
                    collider.set_friction(cfg.body_friction);
                    body_colliders.push((c.handle, i));
                }
            }
        }
    }
    feet.sort_by_key(|(slot, _)| *slot);
    if feet.len() != NUM_FEET {
        return Err(format!(
            "expected {NUM_FEET} foot spheres on the calves, found {}",
            feet.len()
        ));
    }
    if let Some(leg) = calf_cylinders.iter().position(Vec::is_empty) {
        return Err(format!("calf {} has no cylinder", FOOT_LINKS[leg]));
    }

    // The end effector: a massless link (squeezed away by the loader) on the gripper.
    let ee_joint = robot
        .joints
        .iter()
        .find(|j| j.child.link == "ee_gripper_link")
        .ok_or("URDF has no ee_gripper_link")?;
    let ee_link = link_names
        .iter()
        .position(|n| *n == ee_joint.parent.link)
        .ok_or("the end-effector parent link is missing")?;
    let o = &ee_joint.origin;
    let ee_offset = Pose::from_parts(
        Vector::new(o.xyz[0] as f32, o.xyz[1] as f32, o.xyz[2] as f32),
        Rotation::from_euler(
            EulerRot::ZYX,
            o.rpy[2] as f32,
            o.rpy[1] as f32,
            o.rpy[0] as f32,
        ),
    );

    let arm_links = std::array::from_fn(|i| joints[NUM_LEG_JOINTS + i].link);
    let mb = state
        .multibody_joints
        .get_multibody(multibody)
        .ok_or("multibody vanished")?;
    // Each link's collision boxes: its colliders' local bounding boxes, in the link's frame.
    let boxes = |id: usize| -> Vec<LinkBox> {
        let Some(i) = links.iter().position(|l| l.link == id) else {
            return Vec::new();
        };
        handles.links[i]
            .colliders
            .iter()
            .map(|c| {
                let collider = &state.colliders[c.handle];
                let aabb = collider.shape().compute_local_aabb();
                let local = collider
                    .position_wrt_parent()
                    .copied()
                    .unwrap_or(Pose::IDENTITY);
                LinkBox {
                    centre: local * Pose::from_translation(aabb.center()),
                    half_extents: aabb.half_extents(),
                }
            })
            .collect()
    };
    let arm_chain = ArmChain::from_multibody(mb, links[ee_link].link, arm_links, ee_offset, boxes)?;

    let model = RobotModel {
        multibody,
        links,
        joints: joints.try_into().map_err(|_| "joint count")?,
        feet: std::array::from_fn(|i| feet[i].1),
        calf_cylinders,
        foot_radius,
        body_colliders,
        ee_link,
        ee_offset,
        total_mass: link_masses.iter().sum(),
        arm_chain,
    };
    Ok((state, model))
}
