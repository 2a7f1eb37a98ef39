//! Is a policy left–right symmetric? For N episodes of its own task (seed 0, the paper's
//! protocol, DR and noise on, run deterministically), it prints the final EE errors and
//! the share of episodes ended early, by the target's bearing from the spawn heading,
//! for three controllers:
//!
//! - the policy;
//! - its mirror image, M_a π(M_o o) ([`lunar_sim::task::mirror::Mirror`]): it acts on a
//!   state as the policy acts on the state's reflection, so a policy that is symmetric
//!   gives the same figures on either side, and an asymmetric one swaps its sides;
//! - the two averaged, ½ (π(o) + M_a π(M_o o)): a symmetric policy made of the two.
//!
//! It also prints the policy's asymmetry on the states each of the last two visits: the
//! mean of ‖M_a π(M_o o) − π(o)‖² over steps and envs (0 for a symmetric policy), for the
//! legs' actions and the arm's.
//!
//! `cargo run --release --example mirror_probe -- POLICY_FILE [EPISODES]` (256 by
//! default; TRAINING_LOG.md, section 29).

use std::path::Path;

use lunar_cat::eval::error_cell;
use lunar_cat::policy_file::load_lunar_policy;
use lunar_sim::config::NUM_LEG_JOINTS;
use lunar_sim::env::EnvPool;
use lunar_sim::task::mirror::Mirror;
use lunar_sim::task::{EpisodeInfo, ACTION_DIM};

const SEED: u64 = 0;
/// Bearing sectors, deg from the spawn heading (left positive); the last wraps round.
const SECTORS: [(&str, f32, f32); 5] = [
    ("ahead", -45.0, 45.0),
    ("left", 45.0, 135.0),
    ("right", -135.0, -45.0),
    ("behind left", 135.0, 180.0),
    ("behind right", -180.0, -135.0),
];

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first() else {
        panic!("usage: mirror_probe POLICY_FILE [EPISODES]");
    };
    let envs: usize = args
        .get(1)
        .map_or(256, |n| n.parse().expect("EPISODES is a count"));
    let (mut policy, mut task) =
        load_lunar_policy(Path::new(path), envs).unwrap_or_else(|e| panic!("{e}"));
    task.command.use_paper_protocol();
    let mirror = Mirror::new(&task);
    let dim = task.obs_dim();
    let steps = task.episode_steps() + 1;
    // The episodes, and the mean over steps and envs of ‖M_a π(M_o o) − π(o)‖², legs and arm.
    let mut run = |how: &str| -> (Vec<EpisodeInfo>, [f64; 2]) {
        let mut pool = EnvPool::new(task.clone(), envs, SEED).unwrap_or_else(|e| panic!("{e}"));
        pool.reset();
        let mut mirrored_obs = vec![0.0; envs * dim];
        let (mut asymmetry, mut rows) = ([0.0f64; 2], 0usize);
        let act = |obs: &[f32]| -> Vec<f32> {
            let direct = policy.act(obs).to_vec();
            if how == "policy" {
                return direct;
            }
            for (m, o) in mirrored_obs.chunks_mut(dim).zip(obs.chunks(dim)) {
                mirror.observation(o, m);
            }
            let reflected = policy.act(&mirrored_obs).to_vec();
            let mut out = vec![0.0; envs * ACTION_DIM];
            for (o, r) in out.chunks_mut(ACTION_DIM).zip(reflected.chunks(ACTION_DIM)) {
                mirror.action(r, o);
            }
            for (i, (o, d)) in out.iter().zip(&direct).enumerate() {
                asymmetry[(i % ACTION_DIM >= NUM_LEG_JOINTS) as usize] +=
                    ((o - d) * (o - d)) as f64;
            }
            rows += envs;
            if how == "average" {
                for (o, d) in out.iter_mut().zip(&direct) {
                    *o = 0.5 * (*o + d);
                }
            }
            out
        };
        let episodes = pool
            .first_episodes(steps, act, |_| {})
            .unwrap_or_else(|e| panic!("{e}"));
        let per_row = |sum: f64| sum / rows.max(1) as f64;
        (episodes, asymmetry.map(per_row))
    };
    let cases = [
        ("policy", run("policy")),
        ("mirror", run("mirror")),
        ("average", run("average")),
    ];
    println!(
        "{envs} episodes (seed {SEED}), final error: position cm / orientation deg; ended early"
    );
    for (name, (_, [legs, arm])) in &cases[1..] {
        println!(
            "asymmetry on the states of the {name} run, the mean of |M_a pi(M_o o) - pi(o)|^2 over its steps: legs {legs:.4}, arm {arm:.4}"
        );
    }
    println!("target bearing | n | policy | mirror image | the two averaged");
    let bearings: Vec<f32> = cases[0]
        .1
         .0
        .iter()
        .map(|e| e.target_bearing.to_degrees())
        .collect();
    let mut rows: Vec<(String, Vec<usize>)> = SECTORS
        .iter()
        .map(|(name, low, high)| {
            let sel = (0..envs)
                .filter(|&i| {
                    (*low..*high).contains(&bearings[i]) || (*high == 180.0 && bearings[i] == 180.0)
                })
                .collect();
            (name.to_string(), sel)
        })
        .collect();
    rows.push(("all".into(), (0..envs).collect()));
    for (label, sel) in rows {
        let cells: Vec<String> = cases
            .iter()
            .map(|(_, (infos, _))| error_cell(infos, &sel, 1))
            .collect();
        println!("{label} | {} | {}", sel.len(), cells.join(" | "));
    }
}
