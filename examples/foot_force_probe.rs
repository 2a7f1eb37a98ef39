//! How uneven is a policy's stance? Runs a policy deterministically on 64 envs for
//! 400 policy steps and prints the distribution of the std of the four foot
//! forces, in units of the robot's weight m·g: read at the last physics step of
//! each policy step (what the `foot_force_std` constraint reads) and averaged over
//! the policy step's physics steps. A third column bins the last physics step of
//! the policy steps on which the base stood still (speed under 0.05 m/s), to tell a
//! gait's uneven load from a stance's. A fourth bins those on which the task's
//! stance hold held the legs (`leg_hold_error`; empty when it is off). Last, the
//! steps over the policy's `max_foot_force_std` (0.5 m·g in the `cpu` presets) by the
//! number of feet in contact, with their summed foot force: a std over 0.5 m·g needs
//! more than 1.15 m·g on the feet, so it tells a landing's impact from a stance's
//! uneven load (and the share of steps with no foot on the terrain, in flight).
//!
//! `cargo run --release --example foot_force_probe -- models/lunar-cpu/policy.safetensors`
//!
//! With `--hold` after the file, every action is 0 instead of the policy's: the legs
//! held at their default pose on the policy's own task (terrain, randomisation), the
//! stance without any steps, to compare with the policy's.
//!
//! The task runs at decimation 1 with each action held for the policy's own
//! decimation, so that every physics step's foot forces can be read; the
//! behaviour is the policy's (TRAINING_LOG.md, section 7), but for the stance hold,
//! which is then checked at every physics step instead of every policy step.

use std::path::Path;

use lunar_cat::policy_file::load_lunar_policy;
use lunar_sim::env::EnvPool;

const ENVS: usize = 64;
const POLICY_STEPS: usize = 400;
/// Histogram bin width, in m·g.
const BIN: f32 = 0.25;
const BINS: usize = 8;
/// Base speed under which a policy step counts as standing, in m/s.
const STILL_SPEED: f32 = 0.05;

fn std_of_four(f: &[f32; 4]) -> f32 {
    let mean = f.iter().sum::<f32>() / 4.0;
    (f.iter().map(|x| (x - mean) * (x - mean)).sum::<f32>() / 4.0).sqrt()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: foot_force_probe POLICY_FILE [--hold]";
    let path = args.get(1).expect(usage);
    let hold = match args.get(2).map(String::as_str) {
        None => false,
        Some("--hold") => true,
        Some(other) => panic!("{usage}: unknown argument {other:?}"),
    };
    let (mut policy, mut task) =
        load_lunar_policy(Path::new(path), ENVS).unwrap_or_else(|e| panic!("{e}"));
    let decimation = task.decimation;
    let limit = task.constraints.max_foot_force_std;
    task.decimation = 1;
    let mut pool = EnvPool::new(task, ENVS, 7).unwrap_or_else(|e| panic!("{e}"));
    pool.reset();
    let weight = pool.shared().weight;
    let mut last_hist = [0usize; BINS];
    let mut mean_hist = [0usize; BINS];
    let mut still_hist = [0usize; BINS];
    let mut held_hist = [0usize; BINS];
    // Over the limit, by feet in contact (0..=4): steps and summed force, N.
    let mut over_by_feet = [(0usize, 0f64); 5];
    let mut airborne = 0usize;
    for _ in 0..POLICY_STEPS {
        let action = if hold {
            vec![0.0; ENVS * lunar_sim::task::ACTION_DIM]
        } else {
            policy.act(pool.observations()).to_vec()
        };
        let mut mean = vec![[0f32; 4]; ENVS];
        for _ in 0..decimation {
            pool.step(&action).unwrap_or_else(|e| panic!("{e}"));
            for (m, env) in mean.iter_mut().zip(pool.envs()) {
                for (m, f) in m.iter_mut().zip(env.world().foot_forces()) {
                    *m += f / decimation as f32;
                }
            }
        }
        for (m, env) in mean.iter().zip(pool.envs()) {
            let bin = |s: f32| ((s / weight / BIN) as usize).min(BINS - 1);
            let last = bin(std_of_four(env.world().foot_forces()));
            last_hist[last] += 1;
            mean_hist[bin(std_of_four(m))] += 1;
            if env.world().base_linvel().length() < STILL_SPEED {
                still_hist[last] += 1;
            }
            if env.legs_held() {
                held_hist[last] += 1;
            }
            let forces = env.world().foot_forces();
            let feet = env.world().foot_contacts().iter().filter(|c| **c).count();
            airborne += (feet == 0) as usize;
            if std_of_four(forces) > limit * weight {
                over_by_feet[feet].0 += 1;
                over_by_feet[feet].1 += forces.iter().sum::<f32>() as f64;
            }
        }
    }
    let total = (ENVS * POLICY_STEPS) as f64;
    println!("weight m·g = {weight:.1} N, {ENVS} envs × {POLICY_STEPS} policy steps");
    let still = still_hist.iter().sum::<usize>() as f64;
    println!(
        "standing (base under {STILL_SPEED} m/s): {:.1} % of the policy steps",
        100.0 * still / total
    );
    let held = held_hist.iter().sum::<usize>() as f64;
    println!(
        "legs held (leg_hold_error): {:.1} % of the policy steps",
        100.0 * held / total
    );
    println!(
        "foot-force std (m·g) | last physics step | policy-step mean | last, standing | last, held"
    );
    for b in 0..BINS {
        let upper = if b + 1 == BINS {
            "∞".to_string()
        } else {
            format!("{:.2}", (b + 1) as f32 * BIN)
        };
        println!(
            "{:.2}–{upper} | {:.2} % | {:.2} % | {:.2} % | {:.2} %",
            b as f32 * BIN,
            100.0 * last_hist[b] as f64 / total,
            100.0 * mean_hist[b] as f64 / total,
            100.0 * still_hist[b] as f64 / still.max(1.0),
            100.0 * held_hist[b] as f64 / held.max(1.0)
        );
    }
    println!(
        "no foot on the terrain: {:.2} % of the policy steps",
        100.0 * airborne as f64 / total
    );
    println!("over {limit} m·g, by feet in contact | share of the policy steps | mean summed foot force (m·g)");
    for (feet, (n, sum)) in over_by_feet.iter().enumerate() {
        println!(
            "{feet} | {:.2} % | {:.2}",
            100.0 * *n as f64 / total,
            sum / (*n).max(1) as f64 / weight as f64
        );
    }
}
