//! The arm's kinematic chain against Rapier's own forward kinematics: the EE's pose,
//! the EE link's origin and the lowest corners of the arm's collision boxes (against
//! parry's bounding boxes) for random joints and base poses, and a search over the chain
//! against the same search through `World::reset`.

// Joint-indexed arrays read more clearly with index loops.
#![allow(clippy::needless_range_loop)]

use std::sync::Arc;

use lunar_sim::arm_kinematics::coordinate_descent;
use lunar_sim::config::{WorldConfig, NUM_ARM_JOINTS, NUM_JOINTS, NUM_LEG_JOINTS};
use lunar_sim::task::command::rotation_angle;
use lunar_sim::terrain::{TerrainConfig, TerrainPreset};
use lunar_sim::world::{RobotState, World, WorldTemplate};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;

fn world() -> World {
    let template = WorldTemplate::new(WorldConfig {
        terrain: TerrainConfig::preset(TerrainPreset::Flat, 3),
        ..WorldConfig::default()
    })
    .expect("default config builds");
    World::new(Arc::clone(&template))
}

/// A random robot state: base anywhere within a metre, any heading, tilted up to 0.3 rad
/// about x and y; every joint uniform within its URDF limits.
fn random_state(world: &mut World, rng: &mut ChaCha8Rng) -> RobotState {
    let mut s = world.default_state(0.0, 0.0, 0.0);
    s.base_position += Vector::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-0.1..0.1),
    );
    s.base_rotation = Rotation::from_rotation_z(rng.random_range(-3.1..3.1))
        * Rotation::from_rotation_x(rng.random_range(-0.3..0.3))
        * Rotation::from_rotation_y(rng.random_range(-0.3..0.3));
    let joints = world.template().model.joints;
    for (q, j) in s.q.iter_mut().zip(joints) {
        *q = rng.random_range(j.limits[0]..=j.limits[1]);
    }
    s
}

fn arm(q: &[f32; NUM_JOINTS]) -> [f32; NUM_ARM_JOINTS] {
    std::array::from_fn(|i| q[NUM_LEG_JOINTS + i])
}

#[test]
fn the_chain_puts_the_ee_where_rapier_does() {
    let mut world = world();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let ee_link = world.template().model.ee_link;
    for _ in 0..50 {
        let s = random_state(&mut world, &mut rng);
        world.reset(&s);
        let truth = world.ee_pose();
        let chain = world.arm_chain();
        // The WX250s's six links, waist to gripper, as the module's docs say.
        assert_eq!(chain.num_links(), 6);
        let mut origins = vec![Vector::ZERO; chain.num_links()];
        let base = Pose::from_parts(s.base_position, s.base_rotation);
        let ee = chain.ee_pose_with_links(base, &arm(&s.q), &mut origins);
        let position = (ee.translation - truth.translation).length();
        let angle = rotation_angle(ee.rotation, truth.rotation);
        assert!(position < 2e-5, "EE {position} m from Rapier's");
        assert!(angle < 1e-4, "EE {angle} rad from Rapier's");
        let last = origins[origins.len() - 1];
        let link = world.link_pose(ee_link).translation;
        assert!((last - link).length() < 2e-5, "{last:?} against {link:?}");
        // The plain call agrees with the one that writes the origins.
        let plain = chain.ee_pose(base, &arm(&s.q));
        assert_eq!(plain.translation, ee.translation);
    }
}

#[test]
fn the_chain_finds_the_lowest_corner_of_every_box_the_arm_moves() {
    let mut world = world();
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let model = world.template().model.clone();
    let arm_bodies: Vec<_> = model.joints[NUM_LEG_JOINTS..]
        .iter()
        .map(|j| j.child)
        .collect();
    for _ in 0..20 {
        let s = random_state(&mut world, &mut rng);
        world.reset(&s);
        // Parry's world bounding box of each of the arm's colliders, from its body's pose.
        let mut truth: Vec<[f32; 3]> = model
            .body_colliders
            .iter()
            .filter(|(_, link)| arm_bodies.contains(&model.links[*link].body))
            .map(|(handle, link)| {
                let collider = &world.physics().colliders[*handle];
                let body = world.link_pose(*link);
                let local = collider
                    .position_wrt_parent()
                    .copied()
                    .unwrap_or(Pose::IDENTITY);
                let aabb = collider.shape().compute_aabb(&(body * local));
                let c = aabb.center();
                [c.x, c.y, aabb.mins.z]
            })
            .collect();
        let mut bottoms = Vec::new();
        let base = Pose::from_parts(s.base_position, s.base_rotation);
        let ee = world
            .arm_chain()
            .ee_pose_with_box_bottoms(base, &arm(&s.q), |x, y, z| bottoms.push([x, y, z]));
        assert_eq!(
            ee.translation,
            world.arm_chain().ee_pose(base, &arm(&s.q)).translation
        );
        assert!(truth.len() >= 6, "{} boxes", truth.len());
        assert_eq!(bottoms.len(), truth.len());
        truth.sort_by(|a, b| a[2].total_cmp(&b[2]));
        bottoms.sort_by(|a, b| a[2].total_cmp(&b[2]));
        for (t, b) in truth.iter().zip(&bottoms) {
            for k in 0..3 {
                assert!((t[k] - b[k]).abs() < 2e-5, "{b:?} against parry's {t:?}");
            }
        }
    }
}

#[test]
fn a_search_over_the_chain_finds_what_the_search_through_reset_finds() {
    let mut world = world();
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let state = world.default_state(0.0, 0.0, 0.4);
    let mut bounds = [[0.0f32; 2]; NUM_JOINTS];
    for (b, j) in bounds.iter_mut().zip(world.template().model.joints) {
        *b = j.limits;
    }
    // A pose the arm can take from this stance: the EE at a random configuration.
    let mut posed = state;
    for j in NUM_LEG_JOINTS..NUM_JOINTS {
        posed.q[j] = rng.random_range(0.5 * bounds[j][0]..=0.5 * bounds[j][1]);
    }
    world.reset(&posed);
    let target = world.ee_pose();
    let cost = |ee: Pose| {
        (ee.translation - target.translation).length()
            + 0.05 * rotation_angle(ee.rotation, target.rotation)
    };
    let chain = world.arm_chain().clone();
    let base = Pose::from_parts(state.base_position, state.base_rotation);
    let arm_bounds = std::array::from_fn(|i| bounds[NUM_LEG_JOINTS + i]);
    for _ in 0..3 {
        let mut start = state;
        for j in NUM_LEG_JOINTS..NUM_JOINTS {
            start.q[j] = rng.random_range(bounds[j][0]..=bounds[j][1]);
        }
        let (through_reset, reset_cost) = world.arm_search(&start, &bounds, cost);
        let (over_chain, chain_cost) =
            coordinate_descent(arm(&start.q), &arm_bounds, |q| cost(chain.ee_pose(base, q)));
        assert!(
            (reset_cost - chain_cost).abs() < 1e-4,
            "{reset_cost} against {chain_cost}"
        );
        for (a, b) in arm(&through_reset).iter().zip(over_chain) {
            assert!(
                (a - b).abs() < 1e-2,
                "{through_reset:?} against {over_chain:?}"
            );
        }
    }
}

#[test]
fn the_chains_jacobian_matches_finite_differences_and_rapiers() {
    let mut world = world();
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    let h = 1e-3;
    for _ in 0..10 {
        let s = random_state(&mut world, &mut rng);
        world.reset(&s);
        let chain = world.arm_chain().clone();
        let base = Pose::from_parts(s.base_position, s.base_rotation);
        let q = arm(&s.q);
        let (_, jac) = chain.ee_pose_and_jacobian(base, &q);
        let rapier = world.arm_ee_jacobian();
        for i in 0..NUM_ARM_JOINTS {
            let (mut up, mut down) = (q, q);
            up[i] += h;
            down[i] -= h;
            let (a, b) = (chain.ee_pose(base, &up), chain.ee_pose(base, &down));
            let v = (a.translation - b.translation) / (2.0 * h);
            let w = (a.rotation * b.rotation.inverse()).to_scaled_axis() / (2.0 * h);
            let column = v.to_array().into_iter().chain(w.to_array());
            for (row, fd) in column.enumerate() {
                assert!(
                    (jac[(row, i)] - fd).abs() < 5e-3,
                    "joint {i}, row {row}: {} against {fd} by finite differences",
                    jac[(row, i)]
                );
                assert!(
                    (jac[(row, i)] - rapier[(row, i)]).abs() < 1e-4,
                    "joint {i}, row {row}: {} against Rapier's {}",
                    jac[(row, i)],
                    rapier[(row, i)]
                );
            }
        }
    }
}

#[test]
fn solve_pose_reaches_a_pose_within_reach_from_nearby_joints() {
    let mut world = world();
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let joints = world.template().model.joints;
    let bounds: [[f32; 2]; NUM_ARM_JOINTS] =
        std::array::from_fn(|i| joints[NUM_LEG_JOINTS + i].limits);
    for _ in 0..20 {
        let s = random_state(&mut world, &mut rng);
        let chain = world.arm_chain();
        let base = Pose::from_parts(s.base_position, s.base_rotation);
        let mut truth = arm(&s.q);
        // Inside the limits, so that the start below stays within them.
        for (t, b) in truth.iter_mut().zip(&bounds) {
            *t = t.clamp(b[0] + 0.3, b[1] - 0.3);
        }
        let target = chain.ee_pose(base, &truth);
        let start = std::array::from_fn(|i| truth[i] + rng.random_range(-0.3..0.3));
        let q = chain.solve_pose(base, start, &bounds, target, 0.3, 100);
        let ee = chain.ee_pose(base, &q);
        let position = (ee.translation - target.translation).length();
        let angle = rotation_angle(ee.rotation, target.rotation);
        assert!(
            position < 1e-4 && angle < 1e-3,
            "{position} m and {angle} rad from {truth:?}"
        );
    }
}
