//! `cargo bench --bench physics`: one world's physics step and a 256-world pool
//! step on the default lunar world (robot standing under PD on rough terrain); and the
//! arm's forward kinematics through `World::reset` against `ArmChain`, and one search of
//! the servo's joint-space goal (`task.arm_servo_goal_steps`).
//! For the comparison with MuJoCo on the same robot see `benches/compare_mujoco.py`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use lunar_sim::config::{WorldConfig, NUM_JOINTS, NUM_LEG_JOINTS};
use lunar_sim::env::task_shared;
use lunar_sim::pool::WorldPool;
use lunar_sim::task::{Env, TaskConfig};
use lunar_sim::world::{World, WorldTemplate};
use rapier3d::prelude::{Pose, Vector};

fn physics(c: &mut Criterion) {
    let template = WorldTemplate::new(WorldConfig::default()).expect("default world builds");
    let mut world = World::new(template.clone());
    for _ in 0..200 {
        world.step();
    }
    let mut group = c.benchmark_group("physics");
    group.throughput(Throughput::Elements(1));
    group.bench_function("world_step", |b| b.iter(|| black_box(&mut world).step()));

    let n = 256;
    let mut pool = WorldPool::new(&template, n);
    let targets: Vec<f32> = (0..n)
        .flat_map(|_| template.config.robot.default_q)
        .collect();
    assert_eq!(targets.len(), n * NUM_JOINTS);
    pool.step(&targets, 50);
    group.throughput(Throughput::Elements(2 * n as u64));
    group.sample_size(10);
    group.bench_function("pool_256_decimation_2", |b| {
        b.iter(|| pool.step(black_box(&targets), 2))
    });
    group.finish();
}

fn arm_kinematics(c: &mut Criterion) {
    let template = WorldTemplate::new(WorldConfig::default()).expect("default world builds");
    let mut world = World::new(template.clone());
    let state = world.default_state(0.0, 0.0, 0.0);
    let arm: [f32; 6] = std::array::from_fn(|i| state.q[NUM_LEG_JOINTS + i] + 0.1);
    let mut q = state.q;
    q[NUM_LEG_JOINTS..].copy_from_slice(&arm);
    let posed = lunar_sim::world::RobotState { q, ..state };
    let mut group = c.benchmark_group("arm_kinematics");
    group.bench_function("ee_pose_through_reset", |b| {
        b.iter(|| {
            world.reset(black_box(&posed));
            world.ee_pose()
        })
    });
    let chain = world.arm_chain().clone();
    let base = Pose::from_parts(state.base_position, state.base_rotation);
    group.bench_function("ee_pose_by_chain", |b| {
        b.iter(|| chain.ee_pose(black_box(base), black_box(&arm)))
    });

    // One goal search for a target 0.4 m ahead, 0.1 m to the side, of a standing robot.
    let task = TaskConfig {
        arm_twist_scale: [0.25, 0.5],
        arm_servo_gain: 4.0,
        arm_servo_goal_steps: 5,
        arm_goal_orientation_weight: 0.3,
        ..TaskConfig::default()
    };
    let task_template = WorldTemplate::new(task.world.clone()).expect("default world builds");
    let shared = task_shared(task, &task_template);
    let mut env = Env::new(World::new(task_template), &shared, 0);
    env.reset(&shared);
    let ee = env.world().ee_pose();
    let target = Pose::from_parts(ee.translation + Vector::new(0.4, 0.1, -0.1), ee.rotation);
    env.set_target(target);
    group.bench_function("plan_arm_goal", |b| b.iter(|| env.plan_arm_goal(&shared)));
    group.finish();
}

criterion_group!(benches, physics, arm_kinematics);
criterion_main!(benches);
