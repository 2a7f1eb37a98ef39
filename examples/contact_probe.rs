//! What is a policy doing when a link other than a foot first touches the
//! terrain? For 256 episodes of the policy's own task (seed 0, the paper's
//! protocol, DR and noise on, the policy run deterministically), it records the
//! robot's state one policy step before each episode's first body contact, and
//! prints, per link, the means of that state next to the same means over every
//! step of every episode (TRAINING_LOG.md, section 23):
//!
//! - the base's pitch and roll (deg; pitch > 0 is nose down) and the share of
//!   steps with either above the tilt constraint's 0.3 rad;
//! - the base's height above the terrain under it and its horizontal speed;
//! - the horizontal distance from the base to the target;
//! - for a calf, its knee's height above the terrain, the calf joint's angle and the
//!   calf's clearance over the terrain (`World::calf_clearances`);
//! - the seconds into the episode;
//! - the arm's fastest joint, rad/s, the EE's horizontal reach from the base, m, and
//!   its sideways offset in the base frame, m, left positive.
//!
//! A second table goes back from each contact made with the base tilted past the
//! constraint to the roll's onset, the last step with the base within
//! [`ONSET_TILT`] of level, and prints the same state there, with the seconds from
//! the onset to the contact: whether the arm was swinging as the base began to roll
//! (TRAINING_LOG.md, section 29), and how many of those contacts came rolled right.
//!
//! `cargo run --release --example contact_probe -- POLICY_FILE [SEED]` (seed 0 by default)

use std::collections::BTreeMap;
use std::path::Path;

use lunar_cat::policy_file::load_lunar_policy;
use lunar_sim::config::NUM_LEG_JOINTS;
use lunar_sim::env::EnvPool;
use lunar_sim::task::{roll_pitch, Env};

const ENVS: usize = 256;
/// Legs FL, FR, RL, RR, for slicing the knee columns.
const LEGS: [usize; 4] = [0, 1, 2, 3];
/// The base-tilt constraint's limit, rad (SPEC §5).
const TILT_LIMIT: f32 = 0.3;
/// Roll and pitch, rad, within which the base counts as level for the onset table.
const ONSET_TILT: f32 = 0.15;

/// The state of one env before a step.
#[derive(Clone, Copy, Default)]
struct Snapshot {
    pitch_deg: f32,
    roll_deg: f32,
    tilted: f32,
    height: f32,
    speed: f32,
    target_distance: f32,
    seconds: f32,
    /// Knee height above the terrain (m), calf angle (rad) and calf clearance (m), per leg
    /// FL, FR, RL, RR.
    knees: [[f32; 3]; 4],
    /// The largest of the arm joints' speeds, rad/s.
    arm_speed: f32,
    /// The EE's horizontal distance from the base, m.
    ee_reach: f32,
    /// The EE's sideways offset in the base frame, m, left positive.
    ee_left: f32,
    /// Whether the base's roll and pitch are both within [`ONSET_TILT`].
    level: bool,
}

impl Snapshot {
    /// `env`'s state `seconds` into its episode; `calves` are the calf links' indices
    /// (into `RobotModel::links`), FL, FR, RL, RR.
    fn of(env: &Env, seconds: f32, calves: &[usize; 4]) -> Self {
        let world = env.world();
        let pose = world.base_pose();
        let (roll, pitch) = roll_pitch(pose.rotation);
        let v = world.base_linvel();
        let target = env.target().translation;
        let ground = world.ground();
        let clearances = world.calf_clearances();
        let knees = std::array::from_fn(|leg| {
            let knee = world.link_pose(calves[leg]).translation;
            [
                knee.z - ground.height_at(knee.x, knee.y),
                world.q()[3 * leg + 2],
                clearances[leg],
            ]
        });
        let ee = world.ee_pose().translation;
        Self {
            arm_speed: world.qd()[NUM_LEG_JOINTS..]
                .iter()
                .fold(0.0, |m, v| m.max(v.abs())),
            ee_reach: (ee.x - pose.translation.x).hypot(ee.y - pose.translation.y),
            ee_left: (pose.rotation.inverse() * (ee - pose.translation)).y,
            level: roll.abs() <= ONSET_TILT && pitch.abs() <= ONSET_TILT,
            pitch_deg: pitch.to_degrees(),
            roll_deg: roll.to_degrees(),
            tilted: (roll.abs() > TILT_LIMIT || pitch.abs() > TILT_LIMIT) as u8 as f32,
            height: world.base_height(),
            speed: v.x.hypot(v.y),
            target_distance: (target.x - pose.translation.x).hypot(target.y - pose.translation.y),
            seconds,
            knees,
        }
    }
}

/// Running sums of snapshots.
#[derive(Default)]
struct Mean {
    n: usize,
    sum: Snapshot,
}

impl Mean {
    fn add(&mut self, s: &Snapshot) {
        self.n += 1;
        let t = &mut self.sum;
        t.pitch_deg += s.pitch_deg;
        t.roll_deg += s.roll_deg;
        t.tilted += s.tilted;
        t.height += s.height;
        t.speed += s.speed;
        t.target_distance += s.target_distance;
        t.seconds += s.seconds;
        t.arm_speed += s.arm_speed;
        t.ee_reach += s.ee_reach;
        t.ee_left += s.ee_left;
        for (a, b) in t.knees.iter_mut().zip(&s.knees) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
    }

    /// One table row; `legs` picks the knee columns, their mean over those legs.
    fn row(&self, label: &str, legs: &[usize]) -> String {
        let n = self.n.max(1) as f32;
        let t = &self.sum;
        let knee =
            |k: usize| legs.iter().map(|l| t.knees[*l][k]).sum::<f32>() / (n * legs.len() as f32);
        format!(
            "{label} | {} | {:.1} | {:.1} | {:.0} % | {:.3} | {:.3} | {:.2} | {:.3} | {:.2} | {:.3} | {:.1} | {:.2} | {:.2} | {:.2}",
            self.n,
            t.pitch_deg / n,
            t.roll_deg / n,
            100.0 * t.tilted / n,
            t.height / n,
            t.speed / n,
            t.target_distance / n,
            knee(0),
            knee(1),
            knee(2),
            t.seconds / n,
            t.arm_speed / n,
            t.ee_reach / n,
            t.ee_left / n,
        )
    }
}

fn main() {
    let usage = "usage: contact_probe POLICY_FILE [SEED]";
    let path = std::env::args().nth(1).expect(usage);
    let seed: u64 = std::env::args()
        .nth(2)
        .map_or(0, |s| s.parse().expect(usage));
    let (mut policy, mut task) =
        load_lunar_policy(Path::new(&path), ENVS).unwrap_or_else(|e| panic!("{e}"));
    task.command.use_paper_protocol();
    let dt = task.policy_dt();
    let max_steps = task.episode_steps() + 1;
    let mut pool = EnvPool::new(task, ENVS, seed).unwrap_or_else(|e| panic!("{e}"));
    pool.reset();
    let links: Vec<String> = pool.envs()[0]
        .world()
        .template()
        .model
        .link_names()
        .into_iter()
        .map(String::from)
        .collect();
    let calves = ["FL", "FR", "RL", "RR"].map(|leg| {
        links
            .iter()
            .position(|l| *l == format!("{leg}_calf"))
            .expect("the Go2 has four calves")
    });
    let mut done = vec![false; ENVS];
    let mut history: Vec<Vec<Snapshot>> = vec![Vec::new(); ENVS];
    let mut every_step = Mean::default();
    let mut by_link: BTreeMap<String, Mean> = BTreeMap::new();
    let mut onset_by_link: BTreeMap<String, Mean> = BTreeMap::new();
    // Contacts made tilted past the constraint, and those of them rolled right (roll > 0).
    let (mut tilted_contacts, mut rolled_right) = (0usize, 0usize);
    for step in 0..max_steps {
        if done.iter().all(|d| *d) {
            break;
        }
        for (i, env) in pool.envs().iter().enumerate() {
            if !done[i] {
                let now = Snapshot::of(env, step as f32 * dt, &calves);
                every_step.add(&now);
                history[i].push(now);
            }
        }
        let actions = policy.act(pool.observations()).to_vec();
        pool.step(&actions).unwrap_or_else(|e| panic!("{e}"));
        for (i, info) in pool.finished().iter().enumerate() {
            if let (false, Some(info)) = (done[i], info) {
                done[i] = true;
                if let Some(link) = info.first_body_contact_link {
                    let last = *history[i].last().expect("a step was taken");
                    by_link.entry(links[link].clone()).or_default().add(&last);
                    let onset = history[i].iter().rev().find(|s| s.level);
                    if last.tilted > 0.0 {
                        tilted_contacts += 1;
                        rolled_right += (last.roll_deg > 0.0) as usize;
                    }
                    if let (true, Some(onset)) = (last.tilted > 0.0, onset) {
                        // The onset's seconds become the time left to the contact.
                        let mut at = *onset;
                        at.seconds = last.seconds + dt - onset.seconds;
                        onset_by_link
                            .entry(links[link].clone())
                            .or_default()
                            .add(&at);
                    }
                }
            }
        }
    }
    println!(
        "{ENVS} episodes (seed {seed}): the state one policy step before the first body contact"
    );
    let header = "link | n | pitch deg | roll deg | tilt > 0.3 rad | base height m | speed m/s | to target m | knee height m | calf rad | calf clearance m | s | arm's fastest joint rad/s | EE reach m | EE left m";
    let leg_of = |name: &str| {
        ["FL", "FR", "RL", "RR"]
            .iter()
            .position(|p| name.starts_with(p) && name.ends_with("calf"))
            .map_or(&LEGS[2..], |leg| &LEGS[leg..=leg])
    };
    println!("{header}");
    for (name, mean) in &by_link {
        println!("{}", mean.row(name, leg_of(name)));
    }
    println!("{}", every_step.row("every step (rear knees)", &LEGS[2..]));
    println!("{}", every_step.row("every step (front knees)", &LEGS[..2]));
    println!();
    println!(
        "the contacts made tilted past {TILT_LIMIT} rad: the state at the roll's onset, the last step within {ONSET_TILT} rad of level (s: to the contact)"
    );
    println!("{rolled_right} of the {tilted_contacts} rolled right (roll > 0)");
    println!("{header}");
    for (name, mean) in &onset_by_link {
        println!("{}", mean.row(name, leg_of(name)));
    }
}
