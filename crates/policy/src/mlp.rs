//! Multi-layer perceptron `Linear → ELU → … → Linear` over a flat parameter slice.
//!
//! The network only describes shapes; parameters and gradients live in caller-owned flat
//! buffers so that an optimiser and gradient-norm clipping see one contiguous vector (as
//! `torch.nn.utils.clip_grad_norm_` over all parameters does). Layer `l` stores `W_l` (`out×in`,
//! row-major) followed by `b_l` (`out`).

use crate::layers::{linear_act_backward_ws, linear_act_forward, COLSUM_BLOCK};
use crate::Real;
use rand::Rng;

/// Shapes and parameter offsets of an MLP with ELU between layers and a linear output.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    sizes: Vec<usize>,
    offsets: Vec<(usize, usize)>,
    num_params: usize,
}

impl Mlp {
    /// `sizes = [input, hidden…, output]`; needs at least input and output.
    pub fn new(sizes: &[usize]) -> Self {
        assert!(sizes.len() >= 2, "an MLP needs an input and an output size");
        assert!(
            sizes.iter().all(|&s| s > 0),
            "layer widths must be positive"
        );
        let mut offsets = Vec::new();
        let mut off = 0;
        for l in 0..sizes.len() - 1 {
            let w = off;
            off += sizes[l] * sizes[l + 1];
            offsets.push((w, off));
            off += sizes[l + 1];
        }
        Mlp {
            sizes: sizes.to_vec(),
            offsets,
            num_params: off,
        }
    }
    /// Layer widths `[input, hidden…, output]`.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }
    /// Number of linear layers.
    pub fn num_layers(&self) -> usize {
        self.sizes.len() - 1
    }
    /// Input width.
    pub fn input_dim(&self) -> usize {
        self.sizes[0]
    }
    /// Output width.
    pub fn output_dim(&self) -> usize {
        *self.sizes.last().unwrap()
    }
    /// Total parameter count (weights and biases).
    pub fn num_params(&self) -> usize {
        self.num_params
    }
    /// `(weight offset, bias offset)` of layer `l` in the flat parameter slice.
    pub fn layer_offsets(&self, l: usize) -> (usize, usize) {
        self.offsets[l]
    }
    /// Largest layer width; sizes the backward scratch.
    pub fn max_width(&self) -> usize {
        *self.sizes.iter().max().unwrap()
    }

    /// PyTorch's default `nn.Linear` initialisation, so results are comparable with rsl_rl:
    /// weights `U(−1/√fan_in, +1/√fan_in)` (this is `kaiming_uniform_(a=√5)`, whose bound is
    /// `√(6/((1+a²)·fan_in)) = 1/√fan_in`) and biases `U(−1/√fan_in, +1/√fan_in)`.
    pub fn init_pytorch<T: Real, R: Rng + ?Sized>(&self, params: &mut [T], rng: &mut R) {
        for l in 0..self.num_layers() {
            let (fan_in, fan_out) = (self.sizes[l], self.sizes[l + 1]);
            let bound = 1.0 / (fan_in as f64).sqrt();
            let (w, b) = self.offsets[l];
            for p in &mut params[w..w + fan_in * fan_out] {
                *p = T::from_f64(rng.random_range(-bound..bound));
            }
            for p in &mut params[b..b + fan_out] {
                *p = T::from_f64(rng.random_range(-bound..bound));
            }
        }
    }

    /// Allocates the activation cache and backward scratch for batches of up to `max_rows`.
    pub fn workspace<T: Real>(&self, max_rows: usize) -> MlpWorkspace<T> {
        MlpWorkspace {
            max_rows,
            acts: self.sizes[1..]
                .iter()
                .map(|&s| vec![T::ZERO; max_rows * s])
                .collect(),
            d0: vec![T::ZERO; max_rows * self.max_width()],
            d1: vec![T::ZERO; max_rows * self.max_width()],
            colsum: vec![T::ZERO; max_rows.div_ceil(COLSUM_BLOCK) * self.max_width()],
        }
    }

    /// Forward pass over `rows` inputs (`x` is `rows×input`); returns the `rows×output` result,
    /// which stays valid (and is kept for [`Mlp::backward`]) until the next call.
    pub fn forward<'w, T: Real>(
        &self,
        params: &[T],
        x: &[T],
        rows: usize,
        ws: &'w mut MlpWorkspace<T>,
    ) -> &'w [T] {
        assert!(
            rows <= ws.max_rows,
            "batch of {rows} exceeds workspace of {}",
            ws.max_rows
        );
        assert!(x.len() >= rows * self.input_dim(), "input too short");
        assert_eq!(
            params.len(),
            self.num_params,
            "parameter slice has the wrong length"
        );
        let nl = self.num_layers();
        for l in 0..nl {
            let (din, dout) = (self.sizes[l], self.sizes[l + 1]);
            let (w, b) = self.offsets[l];
            let (before, rest) = ws.acts.split_at_mut(l);
            let input: &[T] = if l == 0 { x } else { &before[l - 1] };
            let out = &mut rest[0][..rows * dout];
            let elu = l + 1 < nl;
            linear_act_forward(
                input,
                rows,
                din,
                dout,
                &params[w..b],
                &params[b..b + dout],
                out,
                elu,
            );
        }
        &ws.acts[nl - 1][..rows * self.output_dim()]
    }

    /// Backward pass for the last [`Mlp::forward`] on the same `x`: given `d_out = ∂L/∂output`
    /// (`rows×output`), **accumulates** `∂L/∂params` into `grads`.
    pub fn backward<T: Real>(
        &self,
        params: &[T],
        grads: &mut [T],
        x: &[T],
        rows: usize,
        d_out: &[T],
        ws: &mut MlpWorkspace<T>,
    ) {
        assert!(rows <= ws.max_rows);
        assert_eq!(grads.len(), self.num_params);
        let nl = self.num_layers();
        let nout = rows * self.output_dim();
        ws.d0[..nout].copy_from_slice(&d_out[..nout]);
        for l in (0..nl).rev() {
            let (din, dout) = (self.sizes[l], self.sizes[l + 1]);
            let (w, b) = self.offsets[l];
            let input: &[T] = if l == 0 { x } else { &ws.acts[l - 1] };
            let (gw, gb) = grads[w..b + dout].split_at_mut(b - w);
            let (dx, h) = if l > 0 {
                (
                    Some(&mut ws.d1[..rows * din]),
                    Some(&ws.acts[l - 1][..rows * din]),
                )
            } else {
                (None, None)
            };
            linear_act_backward_ws(
                input,
                rows,
                din,
                dout,
                &params[w..b],
                &ws.d0,
                gw,
                gb,
                dx,
                h,
                &mut ws.colsum,
            );
            if l > 0 {
                std::mem::swap(&mut ws.d0, &mut ws.d1);
            }
        }
    }
}

/// Preallocated buffers for one MLP: per-layer outputs (kept for backward) and two deltas.
#[derive(Clone, Debug)]
pub struct MlpWorkspace<T> {
    max_rows: usize,
    acts: Vec<Vec<T>>,
    d0: Vec<T>,
    d1: Vec<T>,
    colsum: Vec<T>,
}

impl<T> MlpWorkspace<T> {
    /// Largest batch this workspace accepts.
    pub fn max_rows(&self) -> usize {
        self.max_rows
    }
}
