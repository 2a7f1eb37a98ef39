//! Is a servo policy's orientation error the base's doing or the arm's? For the
//! episodes of 256 (seed 0, the paper's protocol, DR and noise on, the policy
//! run deterministically) that run to the time limit, it takes the robot's state
//! one policy step before the end and asks what the arm alone could do from there,
//! with the base and legs held where they are: a kinematic inverse kinematics over
//! the six arm joints within the servo's joint clamp (soft range less
//! `arm_target_margin`), by coordinate descent from the final joints and from
//! `STARTS` (or the third argument) random ones, forward kinematics through
//! `World::reset`. Two costs:
//!
//! - position error + w · orientation error, w = `ROT_WEIGHT` m/rad or the second
//!   argument: the best pose from that stance;
//! - orientation error + 1 rad per centimetre of position error beyond 3 cm: is a
//!   pose within stage 1's 4 cm and 8.1° there at all?
//!
//! It prints, by the target's distance from the spawn point and then by its bearing
//! from the spawn heading (ahead, to the side, behind), the episodes' own final
//! errors, the best pose, and the shares of episodes within 4 cm and 8.1° for the
//! policy and for the second search (TRAINING_LOG.md, sections 23 and 26). Last, the
//! base's distance d_stance to the nearest stance the stance table admits
//! (`task::stance`, 200 000 samples, the default tolerances, with 16, 64 and 256 samples
//! kept), for the stances from which a stage-1 pose exists and for the others: does
//! d_stance tell them apart?
//!
//! `cargo run --release --example pose_probe -- POLICY_FILE [W [STARTS]]`

use std::path::Path;

use lunar_cat::eval::distance_bins;
use lunar_cat::policy_file::load_lunar_policy;
use lunar_sim::config::{NUM_JOINTS, NUM_LEG_JOINTS};
use lunar_sim::env::EnvPool;
use lunar_sim::task::arm_search_bounds;
use lunar_sim::task::command::rotation_angle;
use lunar_sim::task::reward::RewardConfig;
use lunar_sim::task::stance::{stance_distance, StanceMatch, StanceTable};
use lunar_sim::world::{heading, RobotState, World};
use rand::{Rng, SeedableRng};
use rapier3d::prelude::Pose;

const ENVS: usize = 256;
const SEED: u64 = 0;
const BINS: [f32; 5] = [0.0, 0.3, 0.6, 0.9, 1.21];
/// |Bearing| bands, degrees: ahead, to the side, behind (the eval's `target_bearing_deg`).
const BEARING_BINS: [f32; 4] = [0.0, 45.0, 135.0, 180.1];
/// Metres of position error worth one radian of orientation error in the IK's cost, by
/// default: 5 cm a radian puts the position first without ignoring the orientation.
const ROT_WEIGHT: f32 = 0.05;
/// Random arm configurations the IK also starts from (local minima), by default.
const STARTS: usize = 8;
/// How many of the least mismatched samples d_stance is read over (`reward.stance_count`).
const STANCE_COUNTS: [usize; 3] = [16, 64, 256];

/// EE position (m) and orientation (rad) errors of `ee` against `target`.
fn errors(ee: Pose, target: &Pose) -> [f32; 2] {
    [
        (ee.translation - target.translation).length(),
        rotation_angle(ee.rotation, target.rotation),
    ]
}

/// An episode that ran to the time limit: the state and the target before its last
/// step, the target's distance from the spawn point (m) and |bearing| from the spawn
/// heading (degrees), and its own final position (m) and orientation (rad) errors.
type Final = (RobotState, Pose, [f32; 2], [f32; 2]);

/// [`World::arm_search`] from `q` on `cost` of the pose errors; returns the errors
/// of the best joints found.
fn descend(
    world: &mut World,
    state: &RobotState,
    q: [f32; NUM_JOINTS],
    bounds: &[[f32; 2]; NUM_JOINTS],
    target: &Pose,
    cost: &impl Fn([f32; 2]) -> f32,
) -> [f32; 2] {
    let start = RobotState { q, ..*state };
    let (best, _) = world.arm_search(&start, bounds, |ee| cost(errors(ee, target)));
    world.reset(&RobotState { q: best, ..*state });
    errors(world.ee_pose(), target)
}

/// The best of [`descend`] from the state's own joints and from `starts` random ones.
fn best_pose(
    world: &mut World,
    state: &RobotState,
    bounds: &[[f32; 2]; NUM_JOINTS],
    target: &Pose,
    (rng, starts): (&mut impl Rng, usize),
    cost: &impl Fn([f32; 2]) -> f32,
) -> [f32; 2] {
    let mut best = descend(world, state, state.q, bounds, target, cost);
    for _ in 0..starts {
        let mut q = state.q;
        for j in NUM_LEG_JOINTS..NUM_JOINTS {
            q[j] = rng.random_range(bounds[j][0]..=bounds[j][1]);
        }
        let e = descend(world, state, q, bounds, target, cost);
        if cost(e) < cost(best) {
            best = e;
        }
    }
    best
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first() else {
        panic!("usage: pose_probe POLICY_FILE [W [STARTS]]");
    };
    let starts: usize = args.get(2).map_or(STARTS, |n| {
        n.parse()
            .unwrap_or_else(|e| panic!("STARTS must be a count: {e}"))
    });
    let rot_weight: f32 = args.get(1).map_or(ROT_WEIGHT, |w| {
        w.parse()
            .unwrap_or_else(|e| panic!("W must be a number, m/rad: {e}"))
    });
    let (mut policy, mut task) =
        load_lunar_policy(Path::new(path), ENVS).unwrap_or_else(|e| panic!("{e}"));
    task.command.use_paper_protocol();
    let max_steps = task.episode_steps() + 1;
    let mut pool = EnvPool::new(task, ENVS, SEED).unwrap_or_else(|e| panic!("{e}"));
    pool.reset();
    // The servo's clamp on the arm; the legs are not searched.
    let bounds = arm_search_bounds(pool.shared());
    // Per env: the state and target before the last step, and then its first episode
    // if the time limit ended it (the pool resets an env, and draws a new target, at
    // the end of each episode).
    let mut before: Vec<(RobotState, Pose)> = pool
        .envs()
        .iter()
        .map(|e| (e.world().robot_state(), e.target()))
        .collect();
    let mut ended: Vec<Option<Option<Final>>> = vec![None; ENVS];
    for _ in 0..max_steps {
        if ended.iter().all(Option::is_some) {
            break;
        }
        for (i, env) in pool.envs().iter().enumerate() {
            before[i] = (env.world().robot_state(), env.target());
        }
        let actions = policy.act(pool.observations()).to_vec();
        pool.step(&actions).unwrap_or_else(|e| panic!("{e}"));
        for (i, info) in pool.finished().iter().enumerate() {
            if let (None, Some(info)) = (&ended[i], info) {
                ended[i] = Some((!info.terminated).then_some((
                    before[i].0,
                    before[i].1,
                    [info.target_distance, info.target_bearing.abs().to_degrees()],
                    [info.final_position_error, info.final_orientation_error],
                )));
            }
        }
    }
    let defaults = RewardConfig::default();
    let table = {
        let world = pool.envs_mut()[0].world_mut();
        let standing = world.default_state(0.0, 0.0, 0.0);
        StanceTable::build(world, &standing, &bounds, defaults.stance_samples, 0)
    };
    let matching = defaults.stance_match();
    let mut rng = rand::rngs::StdRng::seed_from_u64(SEED);
    let mut rows = Vec::new();
    let mut stance_rows = Vec::new();
    for (i, env) in pool.envs_mut().iter_mut().enumerate() {
        let Some(Some((state, target, place, own))) = ended[i] else {
            continue;
        };
        let world = env.world_mut();
        let weighted = |e: [f32; 2]| e[0] + rot_weight * e[1];
        let best = best_pose(
            world,
            &state,
            &bounds,
            &target,
            (&mut rng, starts),
            &weighted,
        );
        // The smallest orientation error with the position within 3 cm (a penalty of
        // 1 rad a centimetre beyond): can this stance give stage 1's pose at all?
        let stage1 = |e: [f32; 2]| e[1] + 100.0 * (e[0] - 0.03).max(0.0);
        let feasible = best_pose(world, &state, &bounds, &target, (&mut rng, starts), &stage1);
        rows.push((place, own, best, feasible));
        let p = state.base_position;
        let yaw = heading(state.base_rotation);
        let mut admitted = 0;
        let d = STANCE_COUNTS.map(|count| {
            let m = StanceMatch { count, ..matching };
            let candidates = table.candidates(target, world.ground(), &m);
            admitted = admitted.max(candidates.iter().filter(|c| c.mismatch <= 1.0).count());
            let stances: Vec<_> = candidates.iter().map(|c| c.stance).collect();
            stance_distance(&stances, [p.x, p.y], yaw, defaults.stance_yaw_length)
        });
        let exists = feasible[0] <= 0.04 && feasible[1] <= 8.1f32.to_radians();
        stance_rows.push((exists, admitted, d));
    }
    println!(
        "{} of {ENVS} episodes (seed {SEED}) ran to the time limit: final error position cm / orientation deg (bin means); IK cost weight {rot_weight} m/rad, {starts} random starts",
        rows.len()
    );
    for (title, k, edges) in [
        ("target distance (m)", 0, &BINS[..]),
        ("|bearing| (deg)", 1, &BEARING_BINS[..]),
    ] {
        println!("{title} | n | the policy | the arm's best from its final stance | within 4 cm and 8.1 deg: the policy; a pose exists");
        let values: Vec<f32> = rows.iter().map(|r| r.0[k]).collect();
        for (label, sel) in distance_bins(&values, edges) {
            let n = sel.len().max(1) as f32;
            let mean = |f: &dyn Fn(usize) -> f32| sel.iter().map(|&i| f(i)).sum::<f32>() / n;
            let stage1 = |e: [f32; 2]| (e[0] <= 0.04 && e[1] <= 8.1f32.to_radians()) as u8 as f32;
            let own_within = mean(&|i| stage1(rows[i].1));
            let within = mean(&|i| stage1(rows[i].3));
            println!(
                "{label} | {} | {:.1} / {:.1} | {:.1} / {:.1} | {:.0} %; {:.0} %",
                sel.len(),
                100.0 * mean(&|i| rows[i].1[0]),
                mean(&|i| rows[i].1[1]).to_degrees(),
                100.0 * mean(&|i| rows[i].2[0]),
                mean(&|i| rows[i].2[1]).to_degrees(),
                100.0 * own_within,
                100.0 * within,
            );
        }
    }
    let admitted: Vec<usize> = stance_rows.iter().map(|r| r.1).collect();
    println!(
        "stance table: {} samples; within {:.1} deg and {:.0} cm the target admits stances in {} of {} episodes, {:.0} on average (from the {} samples kept at most)",
        table.len(),
        matching.rotation_tolerance.to_degrees(),
        100.0 * matching.height_tolerance,
        admitted.iter().filter(|n| **n > 0).count(),
        stance_rows.len(),
        admitted.iter().sum::<usize>() as f32 / admitted.len().max(1) as f32,
        STANCE_COUNTS[STANCE_COUNTS.len() - 1],
    );
    println!("samples kept | d_stance mean / median (m), within 0.1 m: from the stances a stage-1 pose exists from | from the others");
    for (k, count) in STANCE_COUNTS.iter().enumerate() {
        let summary = |exists: bool| {
            let mut d: Vec<f32> = stance_rows
                .iter()
                .filter(|r| r.0 == exists)
                .map(|r| r.2[k])
                .collect();
            d.sort_by(f32::total_cmp);
            let n = d.len().max(1) as f32;
            format!(
                "{:.2} / {:.2}, {:.0} % (n {})",
                d.iter().sum::<f32>() / n,
                d.get(d.len() / 2).copied().unwrap_or(f32::NAN),
                100.0 * d.iter().filter(|x| **x <= 0.1).count() as f32 / n,
                d.len()
            )
        };
        println!("{count} | {} | {}", summary(true), summary(false));
    }
}
