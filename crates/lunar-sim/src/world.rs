//! One physics world: the robot on the terrain, stepped at a fixed dt with
//! explicit PD torques, with readouts for the task layer.
//!
//! The pipeline, explicit and in this order, per [`World::step`]:
//! read q, q̇ → τ = clip(kp(q* − q) − kd·q̇) → apply τ as equal and opposite
//! body torques → Rapier step → refresh readouts (joint state, contacts).
//!
//! PD is explicit (not a Rapier joint motor) because multibody motor torques
//! cannot be read back, and the task needs the applied τ for its power reward
//! and torque constraint.

use std::sync::Arc;

use rapier3d::prelude::*;

use crate::arm_kinematics::{coordinate_descent, ArmChain};
use crate::config::{
    arm_part, WorldConfig, DEFAULT_URDF, NUM_ARM_JOINTS, NUM_FEET, NUM_JOINTS, NUM_LEG_JOINTS,
};
use crate::ground::Ground;
use crate::robot::{load_robot, PhysicsState, RobotModel, ROBOT_GROUP, TERRAIN_GROUP};
use crate::terrain::generate;

/// Number of points in the height scan: a 17 × 11 grid.
pub const SCAN_POINTS: usize = SCAN_NX * SCAN_NY;
/// Scan points along the base's heading (x), 0.1 m apart over 1.6 m.
pub const SCAN_NX: usize = 17;
/// Scan points across the heading (y), 0.1 m apart over 1.0 m.
pub const SCAN_NY: usize = 11;
/// Spacing of the scan grid, m.
pub const SCAN_SPACING: f32 = 0.1;

/// Points of the spawn search's spiral after the drawn one ([`World::spawn_state`]).
pub const SPAWN_SEARCH_POINTS: usize = 64;
/// Distance of the spawn search's last point from the drawn one, m: 64 points fill a
/// disc of this radius about 9 cm apart.
pub const SPAWN_SEARCH_RADIUS: f32 = 0.4;
/// The golden angle, rad: the turn between neighbouring points of a sunflower spiral.
const GOLDEN_ANGLE: f32 = 2.399_963;

/// Everything that worlds of one pool share: built once, read-only afterwards.
pub struct WorldTemplate {
    /// The configuration it was built from.
    pub config: WorldConfig,
    /// Robot handles and joint facts.
    pub model: RobotModel,
    /// The terrain.
    pub ground: Ground,
    /// The physics state right after construction: the reset source.
    state: PhysicsState,
    terrain_collider: ColliderHandle,
    kp: [f32; NUM_JOINTS],
    kd: [f32; NUM_JOINTS],
}

impl WorldTemplate {
    /// Builds the robot from the embedded URDF and generates the terrain.
    pub fn new(config: WorldConfig) -> Result<Arc<Self>, String> {
        let ground = Ground::new(generate(&config.terrain));
        Self::with_ground(config, ground, DEFAULT_URDF)
    }

    /// Builds from an explicit terrain and URDF text (tests, custom robots).
    pub fn with_ground(
        config: WorldConfig,
        ground: Ground,
        urdf: &str,
    ) -> Result<Arc<Self>, String> {
        config.validate()?;
        let (mut state, model) = load_robot(urdf, &config.robot)?;
        let terrain = ColliderBuilder::new(ground.shape().clone())
            .position(ground.pose())
            .friction(1.0)
            // Multiply wins over the robot's Average rule: foot friction passes through.
            .friction_combine_rule(CoefficientCombineRule::Multiply)
            .collision_groups(InteractionGroups::new(
                TERRAIN_GROUP,
                ROBOT_GROUP,
                InteractionTestMode::And,
            ))
            .build();
        let terrain_collider = state.colliders.insert(terrain);

        // One step in zero gravity far above the ground: Rapier computes masses and
        // the broad-phase tree lazily, at the first step. Nothing moves.
        let (_, top) = ground.grid().min_max();
        let root = model.links[0].body;
        state.bodies[root].set_position(
            Pose::from_translation(Vector::new(0.0, 0.0, top + 10.0)),
            true,
        );
        let mb = state
            .multibody_joints
            .get_multibody_mut(model.multibody)
            .ok_or("multibody vanished")?;
        mb.forward_kinematics(&state.bodies, true);
        mb.update_rigid_bodies(&mut state.bodies, true);
        let params = integration_parameters(&config);
        let mut pipeline = PhysicsPipeline::new();
        step_pipeline(&mut pipeline, &mut state, Vector::ZERO, &params);

        let kp = config.robot.per_joint(|g| g.kp);
        let kd = config.robot.per_joint(|g| g.kd);
        Ok(Arc::new(Self {
            config,
            model,
            ground,
            state,
            terrain_collider,
            kp,
            kd,
        }))
    }
}

fn integration_parameters(config: &WorldConfig) -> IntegrationParameters {
    IntegrationParameters {
        dt: config.dt,
        num_solver_iterations: config.solver.substeps,
        normalized_prediction_distance: config.solver.prediction_distance,
        max_ccd_substeps: 0,
        ..IntegrationParameters::default()
    }
}

fn step_pipeline(
    pipeline: &mut PhysicsPipeline,
    s: &mut PhysicsState,
    gravity: Vector,
    params: &IntegrationParameters,
) {
    pipeline.step(
        gravity,
        params,
        &mut s.islands,
        &mut s.broad_phase,
        &mut s.narrow_phase,
        &mut s.bodies,
        &mut s.colliders,
        &mut s.impulse_joints,
        &mut s.multibody_joints,
        &mut s.soft_bodies,
        &mut s.ccd,
        &(),
        &(),
    );
}

/// The state a world is reset to. Positions in m, angles in rad, velocities in
/// the world frame (m/s, rad/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotState {
    /// Base (root link) position in the world.
    pub base_position: Vector,
    /// Base orientation.
    pub base_rotation: Rotation,
    /// Base linear velocity (of the root COM, which is the root frame origin).
    pub base_linvel: Vector,
    /// Base angular velocity.
    pub base_angvel: Vector,
    /// Joint positions in [`crate::config::JOINT_NAMES`] order.
    pub q: [f32; NUM_JOINTS],
    /// Joint velocities.
    pub qd: [f32; NUM_JOINTS],
}

/// One physics world.
pub struct World {
    template: Arc<WorldTemplate>,
    state: PhysicsState,
    pipeline: PhysicsPipeline,
    params: IntegrationParameters,
    gravity: Vector,
    q_target: [f32; NUM_JOINTS],
    tau: [f32; NUM_JOINTS],
    q: [f32; NUM_JOINTS],
    qd: [f32; NUM_JOINTS],
    foot_force: [f32; NUM_FEET],
    /// Normal contact force with the terrain per robot link, N (feet excluded).
    body_force: Vec<f32>,
    time: f64,
}

impl World {
    /// A world in the template's state, with the robot standing in its default
    /// pose at the spawn height above the terrain at the origin.
    pub fn new(template: Arc<WorldTemplate>) -> Self {
        let g = template.config.gravity.magnitude();
        let params = integration_parameters(&template.config);
        let mut world = Self {
            state: template.state.clone(),
            pipeline: PhysicsPipeline::new(),
            params,
            gravity: Vector::new(0.0, 0.0, -g),
            q_target: template.config.robot.default_q,
            tau: [0.0; NUM_JOINTS],
            q: [0.0; NUM_JOINTS],
            qd: [0.0; NUM_JOINTS],
            foot_force: [0.0; NUM_FEET],
            body_force: vec![0.0; template.model.links.len()],
            time: 0.0,
            template,
        };
        let spawn = world.default_state(0.0, 0.0, 0.0);
        world.reset(&spawn);
        world
    }

    /// The default pose at (x, y) with heading `yaw` (rad), at rest, lowered
    /// until its lowest foot sphere rests on the terrain (1 mm clearance), so a
    /// spawn does not start with a drop. Resets this world to find the feet.
    pub fn default_state(&mut self, x: f32, y: f32, yaw: f32) -> RobotState {
        let cfg = &self.template.config.robot;
        let z = self.template.ground.height_at(x, y) + cfg.spawn_height;
        let mut s = RobotState {
            base_position: Vector::new(x, y, z),
            base_rotation: Rotation::from_rotation_z(yaw),
            base_linvel: Vector::ZERO,
            base_angvel: Vector::ZERO,
            q: cfg.default_q,
            qd: [0.0; NUM_JOINTS],
        };
        self.reset(&s);
        let model = &self.template.model;
        let clearance = model
            .feet
            .iter()
            .map(|f| {
                let c = self.foot_centre(*f);
                c.z - model.foot_radius - self.template.ground.height_at(c.x, c.y)
            })
            .fold(f32::INFINITY, f32::min);
        s.base_position.z -= clearance - 1e-3;
        s
    }

    /// The spawn at (x, y) with heading `yaw` (rad): [`World::default_state`] there if
    /// every link but the feet is `robot.spawn_clearance` (m) clear of the terrain,
    /// else at the first point of a fixed sunflower spiral around (x, y) (up to
    /// [`SPAWN_SEARCH_RADIUS`] away) that is, else at the clearest point tried. The
    /// spiral draws no random numbers, so every other episode stays as it was. Resets
    /// this world (to the returned state's pose, at rest).
    pub fn spawn_state(&mut self, x: f32, y: f32, yaw: f32) -> RobotState {
        let need = self.template.config.robot.spawn_clearance;
        if need == 0.0 {
            let s = self.default_state(x, y, yaw);
            self.reset(&s);
            return s;
        }
        let mut best: Option<(f32, RobotState)> = None;
        for k in 0..=SPAWN_SEARCH_POINTS {
            let radius = SPAWN_SEARCH_RADIUS * (k as f32 / SPAWN_SEARCH_POINTS as f32).sqrt();
            let angle = k as f32 * GOLDEN_ANGLE;
            let s = self.default_state(x + radius * angle.cos(), y + radius * angle.sin(), yaw);
            self.reset(&s);
            let (clearance, _) = self.body_clearance(need);
            if clearance >= need {
                return s;
            }
            if best.as_ref().is_none_or(|(c, _)| clearance > *c) {
                best = Some((clearance, s));
            }
        }
        let (_, s) = best.expect("the spiral tries at least the drawn point");
        self.reset(&s);
        s
    }

    /// World pose of a robot collider, from its body's current pose. Why: Rapier places
    /// colliders only in a step, so after a reset theirs are the template's until the
    /// next one.
    fn collider_pose(&self, handle: ColliderHandle) -> Pose {
        let c = &self.state.colliders[handle];
        let body = c
            .parent()
            .expect("robot colliders are attached to their links");
        let local = c.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY);
        *self.state.bodies[body].position() * local
    }

    /// World position of a foot sphere's centre.
    fn foot_centre(&self, foot: ColliderHandle) -> Vector {
        self.collider_pose(foot).translation
    }

    /// World positions of the four foot-sphere centres, m (FL, FR, RL, RR).
    pub fn foot_positions(&self) -> [Vector; NUM_FEET] {
        self.template.model.feet.map(|f| self.foot_centre(f))
    }

    /// Puts the world exactly into `s`: the physics state is restored from the
    /// template (contacts and solver caches included), so a reset world and a
    /// fresh world evolve identically. PD targets are set to `s.q`.
    pub fn reset(&mut self, s: &RobotState) {
        self.state.clone_from(&self.template.state);
        let model = &self.template.model;
        let root = model.links[0].body;
        let bodies = &mut self.state.bodies;
        bodies[root].set_position(Pose::from_parts(s.base_position, s.base_rotation), true);
        let mb = self
            .state
            .multibody_joints
            .get_multibody_mut(model.multibody)
            .expect("the robot multibody exists for the world's lifetime");
        // Template coordinates are exactly zero, so adding q gives q bit for bit.
        let mut disp = [0.0; 6 + NUM_JOINTS];
        let mut vel = [0.0; 6 + NUM_JOINTS];
        vel[..3].copy_from_slice(&s.base_linvel.to_array());
        vel[3..6].copy_from_slice(&s.base_angvel.to_array());
        for (j, info) in model.joints.iter().enumerate() {
            disp[info.dof] = s.q[j] - mb.link(info.link).map_or(0.0, |l| l.joint().coords()[3]);
            vel[info.dof] = s.qd[j];
        }
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().copy_from_slice(&vel);
        mb.forward_kinematics(bodies, true);
        mb.update_rigid_bodies(bodies, true);
        // Keep the bodies' velocities consistent with the multibody for readouts.
        bodies[root].set_linvel(s.base_linvel, true);
        bodies[root].set_angvel(s.base_angvel, true);
        self.q_target = s.q;
        self.tau = [0.0; NUM_JOINTS];
        self.foot_force = [0.0; NUM_FEET];
        self.body_force.fill(0.0);
        self.time = 0.0;
        self.read_joints();
    }

    fn multibody(&self) -> &Multibody {
        self.state
            .multibody_joints
            .get_multibody(self.template.model.multibody)
            .expect("the robot multibody exists for the world's lifetime")
    }

    fn read_joints(&mut self) {
        let mb = self
            .state
            .multibody_joints
            .get_multibody(self.template.model.multibody)
            .expect("the robot multibody exists for the world's lifetime");
        let vel = mb.generalized_velocity();
        for (j, info) in self.template.model.joints.iter().enumerate() {
            self.q[j] = mb.link(info.link).map_or(0.0, |l| l.joint().coords()[3]);
            self.qd[j] = vel[info.dof];
        }
    }

    /// Sets the PD position targets q*, rad, in joint order.
    pub fn set_targets(&mut self, q_target: &[f32; NUM_JOINTS]) {
        self.q_target = *q_target;
    }

    /// Advances the world by one physics step (dt), with PD torques from the
    /// current targets.
    pub fn step(&mut self) {
        let t = &*self.template;
        let limits = &t.config.robot.effort_limit;
        for (j, tau) in self.tau.iter_mut().enumerate() {
            let pd = t.kp[j] * (self.q_target[j] - self.q[j]) - t.kd[j] * self.qd[j];
            *tau = pd.clamp(-limits[j], limits[j]);
        }
        for link in &t.model.links {
            self.state.bodies[link.body].reset_torques(false);
        }
        for (j, info) in t.model.joints.iter().enumerate() {
            let axis = self.state.bodies[info.child].position().rotation * info.axis_in_child;
            let torque = axis * self.tau[j];
            self.state.bodies[info.child].add_torque(torque, false);
            self.state.bodies[info.parent].add_torque(-torque, false);
        }
        step_pipeline(
            &mut self.pipeline,
            &mut self.state,
            self.gravity,
            &self.params,
        );
        self.time += self.params.dt as f64;
        self.read_joints();
        self.read_contacts();
    }

    fn read_contacts(&mut self) {
        let t = &*self.template;
        let inv_dt = 1.0 / self.params.dt;
        let force = |c: ColliderHandle| {
            self.state
                .narrow_phase
                .contact_pair(t.terrain_collider, c)
                .map_or(0.0, |p| p.total_impulse_magnitude() * inv_dt)
        };
        for (i, foot) in t.model.feet.iter().enumerate() {
            self.foot_force[i] = force(*foot);
        }
        self.body_force.fill(0.0);
        for (c, link) in &t.model.body_colliders {
            let f = force(*c);
            self.body_force[*link] += f;
        }
    }

    /// Scales the mass and inertia of the given links (indices into
    /// `RobotModel::links`) to `scale` × their URDF values. Takes effect at the
    /// next step (Rapier recomputes mass properties then). A reset undoes it.
    pub fn scale_link_masses(&mut self, links: &[usize], scale: f32) {
        if scale == 1.0 {
            return;
        }
        for &i in links {
            let body = self.template.model.links[i].body;
            let mut mp = self.template.state.bodies[body]
                .mass_properties()
                .local_mprops;
            mp.set_mass(mp.mass() * scale, true);
            self.state.bodies[body].set_additional_mass_properties(mp, true);
        }
    }

    /// Sets the Coulomb friction coefficient of the four feet.
    pub fn set_foot_friction(&mut self, friction: f32) {
        for foot in self.template.model.feet {
            self.state.colliders[foot].set_friction(friction);
        }
    }

    /// The shared template (config, robot model, terrain).
    pub fn template(&self) -> &Arc<WorldTemplate> {
        &self.template
    }

    /// The terrain.
    pub fn ground(&self) -> &Ground {
        &self.template.ground
    }

    /// The Rapier state, for inspection (tests, rendering).
    pub fn physics(&self) -> &PhysicsState {
        &self.state
    }

    /// Simulated time since the last reset, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Physics time step, s.
    pub fn dt(&self) -> f32 {
        self.params.dt
    }

    /// Gravity vector, m/s².
    pub fn gravity(&self) -> Vector {
        self.gravity
    }

    /// Base (root link) pose in the world. The root frame is the fused trunk's
    /// centre of mass with the Go2 trunk's axes (see `docs/ROBOT.md`).
    pub fn base_pose(&self) -> Pose {
        *self.state.bodies[self.template.model.links[0].body].position()
    }

    /// Base linear velocity (of the root COM) in the world frame, m/s.
    ///
    /// Read from the multibody's generalised velocity: Rapier copies velocities
    /// to the link rigid bodies at the start of the next step, so theirs lag by one.
    pub fn base_linvel(&self) -> Vector {
        let v = self.multibody().generalized_velocity();
        Vector::new(v[0], v[1], v[2])
    }

    /// Base angular velocity in the world frame, rad/s.
    pub fn base_angvel(&self) -> Vector {
        let v = self.multibody().generalized_velocity();
        Vector::new(v[3], v[4], v[5])
    }

    /// Joint positions, rad.
    pub fn q(&self) -> &[f32; NUM_JOINTS] {
        &self.q
    }

    /// Joint velocities, rad/s.
    pub fn qd(&self) -> &[f32; NUM_JOINTS] {
        &self.qd
    }

    /// Torques applied during the last step, N·m (after clipping).
    pub fn tau(&self) -> &[f32; NUM_JOINTS] {
        &self.tau
    }

    /// Current PD targets, rad.
    pub fn targets(&self) -> &[f32; NUM_JOINTS] {
        &self.q_target
    }

    /// Normal contact force of each foot on the terrain during the last step, N.
    pub fn foot_forces(&self) -> &[f32; NUM_FEET] {
        &self.foot_force
    }

    /// Whether each foot pushed on the terrain during the last step.
    pub fn foot_contacts(&self) -> [bool; NUM_FEET] {
        self.foot_force.map(|f| f > 0.0)
    }

    /// Normal contact force on the terrain per link (index as in
    /// `RobotModel::links`), feet excluded, during the last step, N.
    pub fn body_contact_forces(&self) -> &[f32] {
        &self.body_force
    }

    /// Whether any non-foot collider pushed on the terrain during the last step.
    pub fn body_contact(&self) -> bool {
        self.body_force.iter().any(|f| *f > 0.0)
    }

    /// World pose of a link (index as in `RobotModel::links`).
    pub fn link_pose(&self, link: usize) -> Pose {
        *self.state.bodies[self.template.model.links[link].body].position()
    }

    /// Each calf's clearance over the terrain, FL, FR, RL, RR, m (negative when it is in
    /// the terrain): the least, over its cylinders and over the two ends and the middle of
    /// each one's axis, of the point's height over the terrain straight below it, less
    /// the vertical reach of the rim there, r·√(1 − a_z²) for an axis `a`. Exact over flat
    /// ground; over rough ground the terrain is sampled under those points only. Why: a
    /// calf on the terrain is what ends most of the episodes that end early
    /// (TRAINING_LOG §38), and CaT only sees it once it touches.
    pub fn calf_clearances(&self) -> [f32; NUM_FEET] {
        self.calf_clearances_within(0.0)
    }

    /// [`World::calf_clearances`], each the lower of now and `lookahead` s ahead, with
    /// every sampled point moved on by its present velocity over that time (the calf's
    /// axis keeps its present direction). 0 is now only. Why: the calves that touch the
    /// terrain are 2 cm clear of it a policy step before (TRAINING_LOG §42), a swing's
    /// speed that a clearance read now does not see.
    pub fn calf_clearances_within(&self, lookahead: f32) -> [f32; NUM_FEET] {
        let model = &self.template.model;
        std::array::from_fn(|leg| {
            model.calf_cylinders[leg]
                .iter()
                .map(|handle| self.cylinder_clearance(*handle, lookahead))
                .fold(f32::INFINITY, f32::min)
        })
    }

    /// [`World::calf_clearances_within`] for one cylinder collider.
    fn cylinder_clearance(&self, handle: ColliderHandle, lookahead: f32) -> f32 {
        let collider = &self.state.colliders[handle];
        let cylinder = collider
            .shape()
            .as_cylinder()
            .expect("calf_cylinders holds cylinders only");
        let body = collider.parent().expect("a calf cylinder is on its link");
        let body = &self.state.bodies[body];
        let pose = self.collider_pose(handle);
        let axis = pose.rotation * Vector::Y;
        let rim = cylinder.radius * (1.0 - axis.z * axis.z).max(0.0).sqrt();
        let ground = &self.template.ground;
        let clearance = |p: Vector| p.z - ground.height_at(p.x, p.y) - rim;
        [-1.0f32, 0.0, 1.0]
            .iter()
            .map(|s| {
                let p = pose.translation + axis * (s * cylinder.half_height);
                clearance(p).min(clearance(p + body.velocity_at_point(p) * lookahead))
            })
            .fold(f32::INFINITY, f32::min)
    }

    /// The least distance, m, from any collider other than a foot to the terrain
    /// (negative when it is in the terrain, by its depth while that is shallow: a
    /// terrain triangle has no inside, so a link sunk past half its own thickness may
    /// read as pushed out below; one wholly under it reads its centre's depth), with the index
    /// (into `RobotModel::links`) of its link; `f32::INFINITY` and link 0 when none is
    /// within `range` (m). From the bodies' poses, so it is right after a reset too.
    /// Why: the spawn sets the feet down and must also keep the rest of the robot off
    /// the terrain (TRAINING_LOG §45).
    pub fn body_clearance(&self, range: f32) -> (f32, usize) {
        let ground = &self.template.ground;
        let mut least = (f32::INFINITY, 0);
        for (handle, link) in &self.template.model.body_colliders {
            let pose = self.collider_pose(*handle);
            let contact = rapier3d::parry::query::contact(
                &pose,
                self.state.colliders[*handle].shape(),
                &ground.pose(),
                ground.shape().as_ref(),
                range,
            )
            .expect("parry answers contact queries between primitives and a heightfield");
            // A collider wholly under the surface touches no triangle: its centre's
            // height over the terrain tells (negative).
            let p = pose.translation;
            let buried = Some(p.z - ground.height_at(p.x, p.y)).filter(|h| *h < 0.0);
            for dist in contact.map(|c| c.dist).into_iter().chain(buried) {
                if dist < least.0 {
                    least = (dist, *link);
                }
            }
        }
        least
    }

    /// World pose of the end-effector frame (between the gripper's finger pads).
    pub fn ee_pose(&self) -> Pose {
        let m = &self.template.model;
        self.link_pose(m.ee_link) * m.ee_offset
    }

    /// The arm joints that minimise `cost` of the EE pose with the robot at `state`,
    /// searched kinematically: [`coordinate_descent`] over the six arm joints within
    /// `bounds` (rad), from `state.q`, each pose put in place by [`World::reset`] (which
    /// leaves the world at the last one tried). Returns the best joints (the legs' as in
    /// `state`) and their cost. Why: the probes ask what the arm alone could do from a
    /// given stance; [`ArmChain`] does the same far faster where no contact matters.
    pub fn arm_search(
        &mut self,
        state: &RobotState,
        bounds: &[[f32; 2]; NUM_JOINTS],
        cost: impl Fn(Pose) -> f32,
    ) -> ([f32; NUM_JOINTS], f32) {
        let with_arm = |arm: &[f32; NUM_ARM_JOINTS]| {
            let mut q = state.q;
            q[NUM_LEG_JOINTS..].copy_from_slice(arm);
            q
        };
        let (arm, best) = coordinate_descent(arm_part(&state.q), &arm_part(bounds), |arm| {
            self.reset(&RobotState {
                q: with_arm(arm),
                ..*state
            });
            cost(self.ee_pose())
        });
        (with_arm(&arm), best)
    }

    /// The arm's kinematic chain from the base to the EE (the same for every world).
    pub fn arm_chain(&self) -> &ArmChain {
        &self.template.model.arm_chain
    }

    /// Jacobian of the EE frame's twist in the world (rows: linear velocity of the EE
    /// point, m/s, then angular velocity, rad/s) with respect to the arm's six joint speeds
    /// (columns, rad/s, joint order), the base held still. Read from the multibody's link
    /// Jacobians as of the last forward kinematics; the link's is at its centre of mass, so
    /// the linear rows are moved to the EE point: v_ee = v_com + ω × (p_ee − p_com).
    pub fn arm_ee_jacobian(&self) -> nalgebra::SMatrix<f32, 6, NUM_ARM_JOINTS> {
        let m = &self.template.model;
        let link = &m.links[m.ee_link];
        let jac = self.multibody().body_jacobian(link.link);
        let rb = &self.state.bodies[link.body];
        let com = *rb.position() * rb.mass_properties().local_mprops.local_com;
        let r = self.ee_pose().translation - com;
        let mut out = nalgebra::SMatrix::<f32, 6, NUM_ARM_JOINTS>::zeros();
        for (c, info) in m.joints[NUM_LEG_JOINTS..].iter().enumerate() {
            let v = Vector::new(jac[(0, info.dof)], jac[(1, info.dof)], jac[(2, info.dof)]);
            let w = Vector::new(jac[(3, info.dof)], jac[(4, info.dof)], jac[(5, info.dof)]);
            let v_ee = v + w.cross(r);
            for (row, x) in v_ee.to_array().into_iter().chain(w.to_array()).enumerate() {
                out[(row, c)] = x;
            }
        }
        out
    }

    /// Centre of mass of the whole robot in the world, m (from the current
    /// link poses; Rapier's cached world COM lags by one step).
    pub fn center_of_mass(&self) -> Vector {
        let mut sum = Vector::ZERO;
        let mut mass = 0.0;
        for link in &self.template.model.links {
            let rb = &self.state.bodies[link.body];
            let com = *rb.position() * rb.mass_properties().local_mprops.local_com;
            sum += com * rb.mass();
            mass += rb.mass();
        }
        sum / mass
    }

    /// Linear momentum of the robot, kg·m/s: Σ mᵢ·(Jᵢ q̇)ᵢ over the links, with
    /// the multibody's link Jacobians and generalised velocity.
    pub fn linear_momentum(&self) -> Vector {
        let mb = self.multibody();
        let v = mb.generalized_velocity();
        let mut p = Vector::ZERO;
        for link in &self.template.model.links {
            let jac = mb.body_jacobian(link.link);
            let mass = self.state.bodies[link.body].mass();
            for (axis, out) in [&mut p.x, &mut p.y, &mut p.z].into_iter().enumerate() {
                *out += mass * jac.row(axis).dot(&v.transpose());
            }
        }
        p
    }

    /// Terrain heights (world z, m) on the 17 × 11 scan grid around the base,
    /// aligned with its heading (yaw only). Point (i, k), with i along the
    /// heading from −0.8 m and k across it from −0.5 m, is at `out[i * 11 + k]`.
    pub fn height_scan(&self, out: &mut [f32; SCAN_POINTS]) {
        for (h, [x, y]) in out.iter_mut().zip(self.scan_points()) {
            *h = self.template.ground.height_at(x, y);
        }
    }

    /// World (x, y) of every scan point, in the order of [`World::height_scan`].
    pub fn scan_points(&self) -> [[f32; 2]; SCAN_POINTS] {
        let pose = self.base_pose();
        let (sin, cos) = heading(pose.rotation).sin_cos();
        std::array::from_fn(|n| {
            let (i, k) = (n / SCAN_NY, n % SCAN_NY);
            let dx = (i as f32 - (SCAN_NX / 2) as f32) * SCAN_SPACING;
            let dy = (k as f32 - (SCAN_NY / 2) as f32) * SCAN_SPACING;
            [
                pose.translation.x + cos * dx - sin * dy,
                pose.translation.y + sin * dx + cos * dy,
            ]
        })
    }

    /// Height of the base above the terrain directly below it, m.
    pub fn base_height(&self) -> f32 {
        let p = self.base_pose().translation;
        p.z - self.template.ground.height_at(p.x, p.y)
    }

    /// A snapshot of the robot's state, as accepted by [`World::reset`].
    pub fn robot_state(&self) -> RobotState {
        let pose = self.base_pose();
        RobotState {
            base_position: pose.translation,
            base_rotation: pose.rotation,
            base_linvel: self.base_linvel(),
            base_angvel: self.base_angvel(),
            q: self.q,
            qd: self.qd,
        }
    }
}

/// Heading (yaw about world z, rad) of a rotation.
pub fn heading(r: Rotation) -> f32 {
    let forward = r * Vector::X;
    forward.y.atan2(forward.x)
}
