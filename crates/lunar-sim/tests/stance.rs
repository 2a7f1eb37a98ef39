//! The stance table (`task::stance`) against the simulator's own kinematics and by hand:
//! every stance it admits puts the EE on the target when the robot is placed there, the
//! default pose's targets admit the stance they came from, the distance and the reward term
//! by hand, and nothing when the term is off or the target is out of reach.

use lunar_sim::env::EnvPool;
use lunar_sim::task::command::rotation_angle;
use lunar_sim::task::reward::{base_gate, pose_reward, stance_reward};
use lunar_sim::task::stance::{nearest_stance, stance_distance};
use lunar_sim::task::{wrap_angle, TaskConfig, OBS_DIM};
use lunar_sim::terrain::{TerrainConfig, TerrainPreset};
use lunar_sim::world::RobotState;
use rapier3d::prelude::*;

/// A flat task with the stance term on and a small table (the default's 200 000 samples
/// take seconds to build without optimisation).
fn stance_task() -> TaskConfig {
    let mut cfg = TaskConfig::default();
    cfg.world.terrain = TerrainConfig::preset(TerrainPreset::Flat, 0);
    cfg.reward.stance_weight = 2.0;
    cfg.reward.stance_samples = 20_000;
    cfg
}

#[test]
fn every_admitted_stance_puts_the_ee_on_the_target() {
    let cfg = stance_task();
    let m = cfg.reward.stance_match();
    let mut pool = EnvPool::new(cfg, 4, 11).unwrap();
    pool.reset();
    let targets: Vec<Pose> = pool.envs().iter().map(|e| e.target()).collect();
    let (shared, envs) = pool.shared_and_envs_mut();
    let table = shared
        .stance_table
        .as_ref()
        .expect("built when the weight is > 0");
    assert!(
        table.len() > 15_000,
        "{} samples outside the trunk",
        table.len()
    );
    let (mut checked, mut waists) = (0, Vec::new());
    for target in targets {
        let world = envs[0].world_mut();
        let candidates = table.candidates(target, world.ground(), &m);
        assert!(!candidates.is_empty());
        // Spread over the list, so that stances turned about the waist's axis are checked,
        // not only the sampled ones.
        let within: Vec<_> = candidates.iter().filter(|c| c.mismatch <= 1.0).collect();
        for c in within.iter().step_by((within.len() / 8).max(1)) {
            let [x, y, yaw] = c.stance;
            // The robot placed by the simulator at the stance, standing, with the arm's
            // joints of the candidate: the EE's pose is read from the physics world.
            let mut state: RobotState = world.default_state(x, y, yaw);
            state.q[12..].copy_from_slice(&c.arm_joints);
            world.reset(&state);
            let ee = world.ee_pose();
            let d = ee.translation - target.translation;
            let rotation = rotation_angle(ee.rotation, target.rotation);
            assert!(d.x.hypot(d.y) < 2e-3, "horizontal {d:?}");
            assert!(d.z.abs() <= m.height_tolerance + 2e-3, "height {}", d.z);
            assert!(
                rotation <= m.rotation_tolerance + 2e-3,
                "rotation {rotation}"
            );
            checked += 1;
            waists.push(c.arm_joints[0]);
        }
    }
    assert!(
        checked >= 8,
        "only {checked} stances within both tolerances"
    );
    let span = waists.iter().fold(f32::NEG_INFINITY, |a, b| a.max(*b))
        - waists.iter().fold(f32::INFINITY, |a, b| a.min(*b));
    assert!(span > 2.0, "the waist angles checked span only {span} rad");
}

#[test]
fn a_default_pose_target_admits_the_stance_it_was_drawn_from() {
    let cfg = stance_task();
    let (w, scale) = (cfg.reward.stance_weight, cfg.reward.stance_scale);
    let mut pool = EnvPool::new(cfg, 1, 3).unwrap();
    let (shared, envs) = pool.shared_and_envs_mut();
    let env = &mut envs[0];
    let state = env.world_mut().default_state(0.7, -0.4, 1.1);
    env.world_mut().reset(&state);
    env.set_target(env.world().ee_pose());
    env.update_stances(shared);
    let d = env.stance_distance(shared);
    assert!(
        d < 5e-3,
        "d_stance {d} m at the stance the target came from"
    );
    let terms = env.reward_terms(shared, 0.0, 0.0);
    assert!((terms.stance - w * (-d / scale).exp()).abs() < 1e-6);
    // Walked 0.3 m sideways and turned 0.5 rad: the distance is to the nearest stance,
    // so at most the way back to the first, √(0.3² + (0.3 · 0.5)²) m, and more than none.
    let mut moved = state;
    moved.base_position.y += 0.3;
    moved.base_rotation = Rotation::from_rotation_z(1.6);
    env.world_mut().reset(&moved);
    let d = env.stance_distance(shared);
    let back = (0.3f32.powi(2) + (0.3f32 * 0.5).powi(2)).sqrt();
    assert!(
        d > 0.01 && d <= back + 1e-3,
        "d_stance {d} m, the way back {back} m"
    );
    let terms = env.reward_terms(shared, 0.0, 0.0);
    assert!((terms.stance - w * (-d / scale).exp()).abs() < 1e-6);
}

#[test]
fn stance_distance_and_term_by_hand() {
    let stances = [[0.0, 0.0, 0.0], [1.0, 0.0, std::f32::consts::FRAC_PI_2]];
    // To the second: √(0.3² + (0.3 · π/2)²) = 0.558 7 m, against √(1 + 0.09) to the first.
    let d = stance_distance(&stances, [1.0, 0.3], 0.0, 0.3);
    assert!((d - 0.558_72).abs() < 1e-4, "{d}");
    // The yaw difference is wrapped: π − 0.1 against −π + 0.1 is 0.2 rad.
    let wrapped = stance_distance(&[[0.0, 0.0, -3.041_592_7]], [0.0, 0.0], 3.041_592_7, 1.0);
    assert!((wrapped - 0.2).abs() < 1e-5, "{wrapped}");
    assert_eq!(stance_distance(&[], [0.0, 0.0], 0.0, 0.3), f32::INFINITY);
    // exp(−0.1/0.1) = e⁻¹; nothing for no stance at all.
    assert!((stance_reward(0.1, 0.1) - (-1.0f32).exp()).abs() < 1e-7);
    assert_eq!(stance_reward(0.0, 0.1), 1.0);
    assert_eq!(stance_reward(f32::INFINITY, 0.1), 0.0);
}

#[test]
fn a_target_out_of_reach_admits_no_stance_and_pays_nothing() {
    let cfg = stance_task();
    let mut pool = EnvPool::new(cfg, 1, 3).unwrap();
    let (shared, envs) = pool.shared_and_envs_mut();
    let env = &mut envs[0];
    let ee = env.world().ee_pose();
    env.set_target(Pose::from_parts(
        ee.translation + Vector::new(0.0, 0.0, 3.0),
        ee.rotation,
    ));
    env.update_stances(shared);
    assert!(env.stances().is_empty());
    assert_eq!(env.reward_terms(shared, 0.0, 0.0).stance, 0.0);
}

#[test]
fn the_stance_term_is_off_by_default() {
    let cfg = TaskConfig::default();
    assert_eq!(cfg.reward.stance_weight, 0.0, "the paper has no such term");
    let mut cfg = stance_task();
    cfg.reward.stance_weight = 0.0;
    let pool = EnvPool::new(cfg, 1, 3).unwrap();
    assert!(pool.shared().stance_table.is_none());
    let env = &pool.envs()[0];
    assert!(env.stances().is_empty());
    assert_eq!(env.reward_terms(pool.shared(), 0.0, 0.0).stance, 0.0);
}

#[test]
fn a_stance_term_without_samples_is_a_clear_error() {
    let mut cfg = stance_task();
    cfg.reward.stance_samples = 0;
    let e = EnvPool::new(cfg.clone(), 1, 3)
        .err()
        .expect("no table to read d_stance from");
    assert!(e.contains("stance_samples"), "{e}");
    // The same for the observation alone.
    cfg.reward.stance_weight = 0.0;
    cfg.observe_stance = true;
    let e = EnvPool::new(cfg, 1, 3).err().expect("no table to observe");
    assert!(e.contains("observe_stance"), "{e}");
}

#[test]
fn the_stance_observation_sits_last_in_the_layout() {
    let mut cfg = TaskConfig {
        observe_stance: true,
        ..TaskConfig::default()
    };
    let layout = cfg.obs_layout();
    assert_eq!(
        layout[layout.len() - 2..],
        [
            ("stance_offset", OBS_DIM..OBS_DIM + 2),
            ("stance_yaw_error", OBS_DIM + 2..OBS_DIM + 3)
        ]
    );
    assert_eq!(cfg.obs_dim(), OBS_DIM + 3);
    cfg.observe_ee_error = true;
    let layout = cfg.obs_layout();
    assert_eq!(layout[layout.len() - 3].0, "ee_rotation_error");
    assert_eq!(layout.last().unwrap().1, OBS_DIM + 8..OBS_DIM + 9);
    assert_eq!(cfg.obs_dim(), OBS_DIM + 9);
    assert!(cfg.uses_stance_table() && !TaskConfig::default().uses_stance_table());
}

/// The stance of `stances` nearest to a base at `xy` (m) with heading `yaw` (rad), each
/// one's d_stance computed alone: the truth `nearest_stance` is checked against.
fn nearest_by_brute_force(
    stances: &[[f32; 3]],
    xy: [f32; 2],
    yaw: f32,
    yaw_length: f32,
) -> [f32; 3] {
    *stances
        .iter()
        .min_by(|a, b| {
            let d = |s: &[f32; 3]| stance_distance(&[*s], xy, yaw, yaw_length);
            d(a).total_cmp(&d(b))
        })
        .expect("the target admits stances")
}

#[test]
fn the_stance_observation_is_the_nearest_stance_in_the_heading_frame() {
    let mut cfg = stance_task();
    // The observation alone builds the table; EE error observed too, so that the stance's
    // slice is read at the very end.
    cfg.reward.stance_weight = 0.0;
    cfg.observe_stance = true;
    cfg.observe_ee_error = true;
    cfg.noise.enabled = false;
    let dim = cfg.obs_dim();
    let yaw_length = cfg.reward.stance_yaw_length;
    let mut pool = EnvPool::new(cfg, 1, 3).unwrap();
    let (shared, envs) = pool.shared_and_envs_mut();
    assert!(shared.stance_table.is_some(), "built for the observation");
    let env = &mut envs[0];
    let state = env.world_mut().default_state(0.7, -0.4, 1.1);
    env.world_mut().reset(&state);
    env.set_target(env.world().ee_pose());
    env.update_stances(shared);
    let mut obs = vec![0.0; dim];
    env.observe(shared, &mut obs);
    // At the stance the target came from: nothing to walk.
    for v in &obs[dim - 3..] {
        assert!(v.abs() < 5e-3, "{:?}", &obs[dim - 3..]);
    }
    // Moved and turned: the nearest stance by brute force, its offset turned into the
    // base's heading frame by the simulator's own rotation.
    let mut moved = state;
    moved.base_position.x += 0.25;
    moved.base_position.y += 0.3;
    let yaw = 1.6;
    moved.base_rotation = Rotation::from_rotation_z(yaw);
    env.world_mut().reset(&moved);
    env.observe(shared, &mut obs);
    let p = env.world().base_pose().translation;
    let nearest = &nearest_by_brute_force(env.stances(), [p.x, p.y], yaw, yaw_length);
    let offset =
        Rotation::from_rotation_z(-yaw) * Vector::new(nearest[0] - p.x, nearest[1] - p.y, 0.0);
    let want = [offset.x, offset.y, wrap_angle(nearest[2] - yaw)];
    for (got, want) in obs[dim - 3..].iter().zip(want) {
        assert!(
            (got - want).abs() < 1e-4,
            "{:?} against {want:?}",
            &obs[dim - 3..]
        );
    }
    assert!(
        want[0].hypot(want[1]) > 0.05,
        "the test moved the base: {want:?}"
    );
    let (stance, d) = nearest_stance(env.stances(), [p.x, p.y], yaw, yaw_length).unwrap();
    assert_eq!(&stance, nearest);
    assert_eq!(d, env.stance_distance(shared));
    // No stance at all: zeros, as if there were nowhere to walk.
    let ee = env.world().ee_pose();
    env.set_target(Pose::from_parts(
        ee.translation + Vector::new(0.0, 0.0, 3.0),
        ee.rotation,
    ));
    env.update_stances(shared);
    env.observe(shared, &mut obs);
    assert_eq!(&obs[dim - 3..], &[0.0; 3]);
    assert!(nearest_stance(&[], [0.0; 2], 0.0, 0.3).is_none());
}

#[test]
fn d_base_to_the_nearest_stance_by_hand_and_to_the_target_without_one() {
    let mut cfg = stance_task();
    // d_base to the stance alone builds the table.
    cfg.reward.stance_weight = 0.0;
    cfg.reward.base_to_stance = true;
    cfg.reward.approach_weight = 1.0;
    cfg.reward.base_radius = 0.1;
    let (radius, steepness, scale) = (0.1, cfg.reward.gate_steepness, cfg.reward.base_scale);
    let yaw_length = cfg.reward.stance_yaw_length;
    let mut pool = EnvPool::new(cfg, 1, 3).unwrap();
    let (shared, envs) = pool.shared_and_envs_mut();
    assert!(shared.stance_table.is_some(), "built for d_base");
    let env = &mut envs[0];
    let state = env.world_mut().default_state(0.7, -0.4, 1.1);
    env.world_mut().reset(&state);
    env.set_target(env.world().ee_pose());
    env.update_stances(shared);
    // Moved 0.6 m back from the stance the target came from, and turned: the nearest
    // stance, by brute force, is the point d_base is measured to.
    let mut moved = state;
    moved.base_position.x -= 0.5;
    moved.base_position.y += 0.33;
    let yaw = 1.3;
    moved.base_rotation = Rotation::from_rotation_z(yaw);
    env.world_mut().reset(&moved);
    let p = env.world().base_pose().translation;
    let nearest = nearest_by_brute_force(env.stances(), [p.x, p.y], yaw, yaw_length);
    let point = env.stance_point(shared);
    assert!(
        (point[0] - nearest[0]).abs() < 1e-6 && (point[1] - nearest[1]).abs() < 1e-6,
        "{point:?} against {nearest:?}"
    );
    let d = (p.x - nearest[0]).hypot(p.y - nearest[1]);
    assert!((env.base_distance(shared) - d).abs() < 1e-5);
    let t = env.target().translation;
    let to_target = (p.x - t.x).hypot(p.y - t.y);
    assert!(
        (d - to_target).abs() > 0.05,
        "the stance and the target must be told apart: {d} against {to_target}"
    );
    // The pose term's gate by hand at that distance (g = σ(k (d − r)), r_base capped at 1).
    let (pos, rot) = env.ee_errors();
    let r = &shared.config.reward;
    let r_pose = pose_reward(pos * pos, rot, r.sigma_pos, r.sigma_rot);
    let g = base_gate(d, radius, steepness);
    let r_base = (-(d - radius) / scale).exp().min(1.0);
    let pose = env.reward_terms(shared, pos, rot).pose;
    let by_hand = 5.0 * r_pose * ((1.0 - g) + g * r_base);
    assert!((pose - by_hand).abs() < 1e-5, "{pose} against {by_hand}");
    // No stance at all: d_base is the paper's, to the target.
    let ee = env.world().ee_pose();
    env.set_target(Pose::from_parts(
        ee.translation + Vector::new(0.4, 0.0, 3.0),
        ee.rotation,
    ));
    env.update_stances(shared);
    assert!(env.stances().is_empty());
    let t = env.target().translation;
    assert_eq!(env.stance_point(shared), [t.x, t.y]);
}
