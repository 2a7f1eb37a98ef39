//! Record episodes to MCAP for Foxglove (3D robot, terrain, target, EE trail and
//! per-step scalars).
//!
//! ```sh
//! cargo run --release --bin play -- --checkpoint runs/cpu-seed1/policy.safetensors --out episode.mcap
//! cargo run --release --bin play -- --actions zero --out world.mcap   # no policy: inspect the world
//! ```
//!
//! Open the file in Foxglove (File → Open local file) and add a 3D panel (frame
//! `world`) and a Plot panel on `/step` fields.

use std::path::PathBuf;

use clap::{Parser, ValueEnum};
use lunar_cat::eval::override_world;
use lunar_cat::play::{record, ActionSource, DeltaModel};
use lunar_cat::policy_file::load_lunar_policy;
use lunar_sim::task::TaskConfig;
use policy::io::SafeTensors;
use rand::SeedableRng;

#[derive(Clone, Copy, ValueEnum)]
enum Actions {
    /// The checkpoint's policy (needs --checkpoint).
    Policy,
    /// Zero actions: the PD controller holds the default pose.
    Zero,
    /// Uniform random actions in ±1.
    Random,
}

#[derive(Parser)]
#[command(about = "Record lunar_cat episodes to an MCAP file for Foxglove")]
struct Args {
    /// Policy file or checkpoint; its task config is used.
    #[arg(long)]
    checkpoint: Option<PathBuf>,
    /// Output MCAP file.
    #[arg(long, default_value = "episode.mcap")]
    out: PathBuf,
    /// Episodes to record.
    #[arg(long, default_value_t = 1)]
    episodes: usize,
    /// Seed of the environment (target, spawn, randomisation, noise).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Action source (default: policy with --checkpoint, zero without).
    #[arg(long, value_enum)]
    actions: Option<Actions>,
    /// Terrain preset (flat, rough, craters, hills, curriculum).
    #[arg(long)]
    terrain: Option<String>,
    /// Gravity: moon, mars, earth or m/s^2.
    #[arg(long)]
    gravity: Option<String>,
}

fn main() {
    lunar_cat::exit_on_error(run(&Args::parse()));
}

fn run(args: &Args) -> Result<(), String> {
    let choice = args.actions.unwrap_or(if args.checkpoint.is_some() {
        Actions::Policy
    } else {
        Actions::Zero
    });
    let (mut task, policy, delta) = match &args.checkpoint {
        Some(path) => {
            let (policy, task) = load_lunar_policy(path, 1)?;
            let st = SafeTensors::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
            let delta = st
                .get_f32("cat.running_max", None)
                .ok()
                .map(|running_max| DeltaModel::new(running_max, st.meta("checkpoint").ok()));
            (task, Some(policy), delta)
        }
        None => (TaskConfig::default(), None, None),
    };
    override_world(&mut task, args.terrain.as_deref(), args.gravity.as_deref())?;
    // A replay shows the task as evaluated: one target per episode.
    task.command.use_paper_protocol();
    let source = match (choice, policy) {
        (Actions::Policy, Some(p)) => ActionSource::Policy(Box::new(p)),
        (Actions::Policy, None) => {
            return Err("--actions policy needs --checkpoint".into());
        }
        (Actions::Zero, _) => ActionSource::Zero,
        (Actions::Random, _) => {
            ActionSource::Random(Box::new(rand_chacha::ChaCha8Rng::seed_from_u64(args.seed)))
        }
    };
    let summary = record(
        task,
        args.seed,
        args.episodes,
        source,
        delta.as_ref(),
        &args.out,
    )?;
    println!(
        "recorded {} episodes ({} policy steps) to {}",
        summary.episodes,
        summary.steps,
        args.out.display()
    );
    for (k, (pos, rot, len, term)) in summary.episode_results.iter().enumerate() {
        println!(
            "  episode {k}: {len} steps{}, final EE error {:.1} cm / {:.1} deg",
            if *term {
                " (ended by a hard constraint)"
            } else {
                ""
            },
            100.0 * pos,
            rot.to_degrees()
        );
    }
    for (topic, n) in &summary.messages {
        println!("  {topic}: {n} messages");
    }
    Ok(())
}
