//! Average a trained policy with its mirror image into a new policy file.
//!
//! ```sh
//! cargo run --release --bin mirror-average -- \
//!     --policy runs/fine/checkpoint-at-8800.safetensors --out runs/fine/policy-sym.safetensors
//! ```
//!
//! The result acts as ½ (π(o) + M_a π(M_o o)), where M_o and M_a reflect the task's
//! observations and actions left to right: a policy symmetric by construction, at the cost
//! of a second pass of the network per step. `eval`, `play` and the Python package run it as
//! they run any policy file.

use std::path::PathBuf;

use clap::Parser;
use lunar_cat::policy_file::mirror_averaged;

#[derive(Parser)]
#[command(about = "Average a lunar_cat policy with its left-right mirror image")]
struct Args {
    /// Policy file or checkpoint written by `train`.
    #[arg(long)]
    policy: PathBuf,
    /// Policy file to write (atomically).
    #[arg(long)]
    out: PathBuf,
}

fn main() {
    let args = Args::parse();
    lunar_cat::exit_on_error(mirror_averaged(&args.policy, &args.out));
    println!(
        "wrote {}: {} averaged with its mirror image",
        args.out.display(),
        args.policy.display()
    );
}
