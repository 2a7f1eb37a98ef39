//! `policy`: the neural-network half of lunar_cat, written by hand with no autodiff framework.
//!
//! It knows matrices and nothing about physics:
//! * [`layers`]: Linear and ELU with explicit forward and backward, batched over rows;
//! * [`Mlp`]: any widths (the paper's 512-256-128 by default), PyTorch initialisation;
//! * [`ActorCritic`]: Gaussian policy (learnable state-independent log-std) and value MLP;
//! * [`RunningNorm`]: running observation normalisation;
//! * [`Adam`] and [`clip_grad_norm`]: PyTorch semantics;
//! * [`io`]: the safetensors policy/checkpoint file, readable from Python without Rust;
//! * [`InferencePolicy`]: single-observation inference in microseconds, optionally averaged
//!   with its mirror image ([`mirror`]).
//!
//! Everything numeric is generic over [`Real`] (`f32` for work, `f64` for the gradient-check
//! reference), so the tests check the very code that trains.

// Index loops mirror the maths (row/column/step indices) in the numeric kernels.
#![allow(clippy::needless_range_loop)]
#![warn(missing_docs)]

pub mod actor_critic;
pub mod adam;
pub mod fastmath;
pub mod gemm;
pub mod inference;
pub mod io;
pub mod layers;
pub mod mirror;
pub mod mlp;
pub mod normalizer;
pub mod real;

pub use actor_critic::{
    gaussian_entropy, gaussian_entropy_except, gaussian_log_prob, gaussian_log_prob_except,
    ActorCritic, ActorCriticConfig, ActorCriticWorkspace,
};
pub use adam::{clip_grad_norm, Adam, AdamConfig};
pub use inference::InferencePolicy;
pub use io::{load_policy, save_policy, FileError, SafeTensors, Tensor};
pub use mirror::{average_with_mirror, PolicyMirror, SignedPermutation};
pub use mlp::{Mlp, MlpWorkspace};
pub use normalizer::RunningNorm;
pub use real::Real;
