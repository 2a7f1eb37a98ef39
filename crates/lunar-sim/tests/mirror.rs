//! The task's left–right mirror ([`lunar_sim::task::mirror::Mirror`]) against the physics:
//! on flat ground, a robot put into the reflection of another's state and driven by the
//! reflection of its actions observes the reflection of its observations, step by step.
//! The reflection of a state is written here from its definition (y → −y in the world),
//! independently of the mirror's tables.

use lunar_sim::config::{NUM_JOINTS, NUM_LEG_JOINTS};
use lunar_sim::env::EnvPool;
use lunar_sim::task::mirror::Mirror;
use lunar_sim::task::{TaskConfig, ACTION_DIM};
use lunar_sim::terrain::{TerrainConfig, TerrainPreset};
use lunar_sim::world::{RobotState, SCAN_NY, SCAN_POINTS};
use rand::{Rng, SeedableRng};
use rapier3d::glamx::EulerRot;
use rapier3d::prelude::*;

/// Flat ground, no noise and no randomisation: both robots see the same world.
fn exact_task() -> TaskConfig {
    let mut cfg = TaskConfig::default();
    cfg.world.terrain = TerrainConfig::preset(TerrainPreset::Flat, 0);
    cfg.noise.enabled = false;
    cfg.randomization.enabled = false;
    cfg
}

fn reflect(v: Vector) -> Vector {
    Vector::new(v.x, -v.y, v.z)
}

/// The reflection y → −y of a world-frame pseudo-vector (an angular velocity).
fn reflect_pseudo(w: Vector) -> Vector {
    Vector::new(-w.x, w.y, -w.z)
}

/// The rotation M R M, M = diag(1, −1, 1).
fn reflect_rotation(r: Rotation) -> Rotation {
    Rotation::from_xyzw(-r.x, r.y, -r.z, r.w)
}

/// Joint angles or speeds of the reflected robot: the left legs' become the right legs',
/// with the hips' (about x) negated, and the arm's waist, forearm roll and wrist rotate
/// (about z, x and x) negated.
fn reflect_joints(q: &[f32; NUM_JOINTS]) -> [f32; NUM_JOINTS] {
    let names = lunar_sim::config::JOINT_NAMES;
    std::array::from_fn(|j| {
        let name = names[j];
        let source = if j < NUM_LEG_JOINTS {
            let other = match &name[..2] {
                "FL" => "FR",
                "FR" => "FL",
                "RL" => "RR",
                _ => "RL",
            };
            let twin = format!("{other}{}", &name[2..]);
            names.iter().position(|n| *n == twin).expect("a twin joint")
        } else {
            j
        };
        let negated = name.ends_with("hip_joint")
            || ["waist", "forearm_roll", "wrist_rotate"].contains(&name);
        if negated {
            -q[source]
        } else {
            q[source]
        }
    })
}

fn reflect_state(s: &RobotState) -> RobotState {
    RobotState {
        base_position: reflect(s.base_position),
        base_rotation: reflect_rotation(s.base_rotation),
        base_linvel: reflect(s.base_linvel),
        base_angvel: reflect_pseudo(s.base_angvel),
        q: reflect_joints(&s.q),
        qd: reflect_joints(&s.qd),
    }
}

/// Env 0 in a random state with a random target, its feet 0.1 m or more above the ground,
/// env 1 in their reflections; both driven for `steps` policy steps, env 1 by the mirror
/// of env 0's random actions. Returns, per observation entry over the steps, the largest
/// gap between env 1's observation and the mirror of env 0's, and the largest magnitude of
/// env 0's.
fn mirrored_run(cfg: TaskConfig, seed: u64, steps: usize) -> (Vec<f32>, Vec<f32>) {
    let mirror = Mirror::new(&cfg);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut p = EnvPool::new(cfg.clone(), 2, seed).expect("pool builds");
    let start = p.envs()[0].world().robot_state();
    let u = |rng: &mut rand_chacha::ChaCha8Rng, a: f32| rng.random_range(-a..a);
    let state = RobotState {
        base_position: Vector::new(u(&mut rng, 0.5), u(&mut rng, 0.5), 0.45),
        base_rotation: Rotation::from_euler(
            EulerRot::ZYX,
            u(&mut rng, 3.0),
            u(&mut rng, 0.1),
            u(&mut rng, 0.1),
        ),
        base_linvel: Vector::new(u(&mut rng, 0.3), u(&mut rng, 0.3), 0.0),
        base_angvel: Vector::new(u(&mut rng, 0.3), u(&mut rng, 0.3), u(&mut rng, 0.3)),
        q: std::array::from_fn(|j| start.q[j] + u(&mut rng, 0.2)),
        qd: std::array::from_fn(|_| u(&mut rng, 1.0)),
    };
    let base = state.base_position;
    let target = Pose::from_parts(
        base + Vector::new(u(&mut rng, 1.0), u(&mut rng, 1.0), 0.2),
        Rotation::from_euler(
            EulerRot::ZYX,
            u(&mut rng, 3.0),
            u(&mut rng, 0.5),
            u(&mut rng, 0.5),
        ),
    );
    let envs = p.envs_mut();
    envs[0].world_mut().reset(&state);
    envs[0].set_target(target);
    envs[1].world_mut().reset(&reflect_state(&state));
    envs[1].set_target(Pose::from_parts(
        reflect(target.translation),
        reflect_rotation(target.rotation),
    ));
    let dim = cfg.obs_dim();
    let mut gap = vec![0.0f32; dim];
    let mut scale = vec![0.0f32; dim];
    let mut actions = vec![0.0; 2 * ACTION_DIM];
    let mut mirrored_obs = vec![0.0; dim];
    for _ in 0..steps {
        for a in &mut actions[..ACTION_DIM] {
            *a = u(&mut rng, 1.0);
        }
        let (first, second) = actions.split_at_mut(ACTION_DIM);
        mirror.action(first, second);
        p.step(&actions).expect("steps");
        let obs = p.observations();
        mirror.observation(&obs[..dim], &mut mirrored_obs);
        for i in 0..dim {
            gap[i] = gap[i].max((mirrored_obs[i] - obs[dim + i]).abs());
            scale[i] = scale[i].max(obs[i].abs());
        }
    }
    (gap, scale)
}

/// In the air, for a tenth of a second: on the ground the contacts' timing turns the
/// model's small asymmetries (the WX250s's lower forearm carries its centre of mass 5 mm
/// to one side) into large ones within two steps. In the air they stay within 1 % of each
/// entry's size, 5 % for the arm's joint speeds (measured over these seeds), where a wrong
/// sign or swap in the mirror is off by the entry's own size or twice it.
#[test]
fn the_mirror_of_a_state_observes_the_mirror_of_its_observation() {
    let mut twist = exact_task();
    twist.observe_ee_error = true;
    twist.arm_twist_scale = [0.25, 0.5];
    for (name, cfg) in [("joint-offset arm", exact_task()), ("EE-twist arm", twist)] {
        for seed in 0..3 {
            let (gap, scale) = mirrored_run(cfg.clone(), seed, 5);
            for (i, (g, s)) in gap.iter().zip(&scale).enumerate() {
                // The arm's joint speeds carry the forearm's asymmetry: up to 5 %.
                let share = if (27 + NUM_LEG_JOINTS..45).contains(&i) {
                    0.1
                } else {
                    0.01
                };
                assert!(
                    *g <= share * s + 1e-3,
                    "{name}, seed {seed}: entry {i} of the observation is {g} off its mirror, of {s}"
                );
            }
        }
    }
}

#[test]
fn the_mirror_reflects_the_height_scan_through_the_heading() {
    // Fill the scan with the base-frame sideways offset of each point: its mirror must
    // read the negated offsets, for a base at any heading.
    let cfg = exact_task();
    let mirror = Mirror::new(&cfg);
    let mut p = EnvPool::new(cfg.clone(), 1, 0).expect("pool builds");
    let state = RobotState {
        base_rotation: Rotation::from_rotation_z(0.7),
        ..p.envs()[0].world().robot_state()
    };
    p.envs_mut()[0].world_mut().reset(&state);
    let world = p.envs()[0].world();
    let pose = world.base_pose();
    let points = world.scan_points();
    let sideways: Vec<f32> = points
        .iter()
        .map(|[x, y]| {
            let local = pose.rotation.inverse()
                * Vector::new(x - pose.translation.x, y - pose.translation.y, 0.0);
            local.y
        })
        .collect();
    let mut obs = vec![0.0; cfg.obs_dim()];
    obs[67..67 + SCAN_POINTS].copy_from_slice(&sideways);
    let mut out = vec![0.0; obs.len()];
    mirror.observation(&obs, &mut out);
    for n in 0..SCAN_POINTS {
        assert!(
            (out[67 + n] + sideways[n]).abs() < 1e-5,
            "scan point {n} (row {}, column {}): {} against {}",
            n / SCAN_NY,
            n % SCAN_NY,
            out[67 + n],
            -sideways[n]
        );
    }
}

#[test]
fn the_mirror_is_its_own_inverse_and_reflects_the_stance() {
    let mut cfg = exact_task();
    cfg.observe_ee_error = true;
    cfg.observe_stance = true;
    cfg.arm_twist_scale = [0.25, 0.5];
    let mirror = Mirror::new(&cfg);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let obs: Vec<f32> = (0..cfg.obs_dim())
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let (mut once, mut twice) = (vec![0.0; obs.len()], vec![0.0; obs.len()]);
    mirror.observation(&obs, &mut once);
    mirror.observation(&once, &mut twice);
    assert_eq!(obs, twice);
    assert_ne!(obs, once);
    // The stance's offset (x forward, y left) and yaw error are the last three entries.
    let n = obs.len();
    assert_eq!(
        [once[n - 3], once[n - 2], once[n - 1]],
        [obs[n - 3], -obs[n - 2], -obs[n - 1]]
    );
    let action: Vec<f32> = (0..ACTION_DIM)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let (mut a1, mut a2) = (vec![0.0; ACTION_DIM], vec![0.0; ACTION_DIM]);
    mirror.action(&action, &mut a1);
    mirror.action(&a1, &mut a2);
    assert_eq!(action, a2);
    // The EE twist: linear (x, y, z) keeps x and z; angular negates x and z.
    let arm = NUM_LEG_JOINTS;
    assert_eq!(
        a1[arm..],
        [
            action[arm],
            -action[arm + 1],
            action[arm + 2],
            -action[arm + 3],
            action[arm + 4],
            -action[arm + 5]
        ]
    );
}
