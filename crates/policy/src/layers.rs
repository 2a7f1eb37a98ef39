//! Linear and ELU layers: explicit forward and hand-written backward, batched over rows.
//!
//! All tensors are row-major: a batch of `rows` vectors of width `d` is a `rows*d` slice.
//! Weights use PyTorch's `nn.Linear` layout, `W` is `out×in`, so files map 1:1 onto a
//! `state_dict`.

use crate::gemm::Epilogue;
use crate::Real;
use rayon::prelude::*;

/// Element count above which element-wise passes are split over rayon threads.
const PAR_ELEMS: usize = 1 << 16;

/// `y = x·Wᵀ + b` for `rows` inputs of width `in_dim`; `y` is `rows×out_dim`.
pub fn linear_forward<T: Real>(
    x: &[T],
    rows: usize,
    in_dim: usize,
    out_dim: usize,
    w: &[T],
    b: &[T],
    y: &mut [T],
) {
    linear_act_forward(x, rows, in_dim, out_dim, w, b, y, false)
}

/// `y = x·Wᵀ + b`, followed by ELU if `elu` (fused into the product's epilogue).
#[allow(clippy::too_many_arguments)]
pub fn linear_act_forward<T: Real>(
    x: &[T],
    rows: usize,
    in_dim: usize,
    out_dim: usize,
    w: &[T],
    b: &[T],
    y: &mut [T],
    elu: bool,
) {
    let y = &mut y[..rows * out_dim];
    if rows <= 4 {
        // Inference path: a few dot products of contiguous weight rows; no packing overhead.
        for r in 0..rows {
            let xr = &x[r * in_dim..(r + 1) * in_dim];
            for o in 0..out_dim {
                y[r * out_dim + o] = b[o] + T::dot(&w[o * in_dim..(o + 1) * in_dim], xr);
            }
        }
        if elu {
            T::elu_inplace(y);
        }
        return;
    }
    let epi = if elu {
        Epilogue::BiasElu(b)
    } else {
        Epilogue::Bias(b)
    };
    T::gemm(
        rows, out_dim, in_dim, x, in_dim, 1, w, 1, in_dim, y, out_dim, false, epi,
    );
}

/// Dot product with 32 independent accumulators, so the compiler can vectorise it (two
/// 16-lane vectors under AVX-512).
#[inline(always)]
pub fn dot_generic<T: Real>(a: &[T], b: &[T]) -> T {
    // 32 independent accumulators, so that the compiler can keep two 16-wide vector
    // registers busy without reassociating floating-point sums itself.
    let mut acc = [T::ZERO; 32];
    let ca = a.chunks_exact(32);
    let cb = b.chunks_exact(32);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..32 {
            acc[l] += x[l] * y[l];
        }
    }
    let mut s = T::ZERO;
    for (x, y) in ra.iter().zip(rb) {
        s += *x * *y;
    }
    // Pairwise reduction of the accumulators: 32 → 16 → 8 → 4 → 2 → 1.
    let mut width = 16;
    while width > 0 {
        for l in 0..width {
            let upper = acc[l + width];
            acc[l] += upper;
        }
        width /= 2;
    }
    s + acc[0]
}

/// Backward of [`linear_forward`]: accumulates `dW += dyᵀ·x` and `db += Σ_rows dy`, and, when
/// `dx` is given, overwrites `dx = dy·W` (skipped for the first layer, whose input needs none).
#[allow(clippy::too_many_arguments)]
pub fn linear_backward<T: Real>(
    x: &[T],
    rows: usize,
    in_dim: usize,
    out_dim: usize,
    w: &[T],
    dy: &[T],
    dw: &mut [T],
    db: &mut [T],
    dx: Option<&mut [T]>,
) {
    let dy = &dy[..rows * out_dim];
    linear_act_backward(x, rows, in_dim, out_dim, w, dy, dw, db, dx, None)
}

/// [`linear_backward`] where `dx` is then multiplied by ELU'(h) of the ELU that produced `x`
/// (`h` is that ELU's output, i.e. `x` itself), fused into the product's epilogue.
#[allow(clippy::too_many_arguments)]
pub fn linear_act_backward<T: Real>(
    x: &[T],
    rows: usize,
    in_dim: usize,
    out_dim: usize,
    w: &[T],
    dy: &[T],
    dw: &mut [T],
    db: &mut [T],
    dx: Option<&mut [T]>,
    elu_h: Option<&[T]>,
) {
    linear_act_backward_ws(x, rows, in_dim, out_dim, w, dy, dw, db, dx, elu_h, &mut [])
}

/// Rows per block of the parallel bias-gradient sum.
pub const COLSUM_BLOCK: usize = 2048;

/// [`linear_act_backward`] with a caller-owned scratch for the parallel bias-gradient sum
/// (`rows.div_ceil(COLSUM_BLOCK) * out_dim` values; with a shorter one it sums serially).
#[allow(clippy::too_many_arguments)]
pub fn linear_act_backward_ws<T: Real>(
    x: &[T],
    rows: usize,
    in_dim: usize,
    out_dim: usize,
    w: &[T],
    dy: &[T],
    dw: &mut [T],
    db: &mut [T],
    dx: Option<&mut [T]>,
    elu_h: Option<&[T]>,
    scratch: &mut [T],
) {
    let dy = &dy[..rows * out_dim];
    T::gemm(
        out_dim,
        in_dim,
        rows,
        dy,
        1,
        out_dim,
        x,
        in_dim,
        1,
        dw,
        in_dim,
        true,
        Epilogue::None,
    );
    column_sums(dy, out_dim, db, scratch);
    if let Some(dx) = dx {
        let epi = match elu_h {
            Some(h) => Epilogue::EluGrad(h),
            None => Epilogue::None,
        };
        T::gemm(
            rows, in_dim, out_dim, dy, out_dim, 1, w, in_dim, 1, dx, in_dim, false, epi,
        );
    }
}

/// `db += Σ_rows dy`, in fixed-size row blocks summed in a fixed order (parallel, yet
/// bit-for-bit independent of the thread count), using `scratch` for the block sums.
fn column_sums<T: Real>(dy: &[T], width: usize, db: &mut [T], scratch: &mut [T]) {
    let rows = dy.len() / width;
    let blocks = rows.div_ceil(COLSUM_BLOCK);
    if rows <= COLSUM_BLOCK || scratch.len() < blocks * width {
        for row in dy.chunks_exact(width) {
            db.iter_mut().zip(row).for_each(|(g, &d)| *g += d);
        }
        return;
    }
    scratch[..blocks * width]
        .par_chunks_mut(width)
        .zip(dy.par_chunks(COLSUM_BLOCK * width))
        .for_each(|(s, blk)| {
            s.iter_mut().for_each(|v| *v = T::ZERO);
            for row in blk.chunks_exact(width) {
                s.iter_mut().zip(row).for_each(|(g, &d)| *g += d);
            }
        });
    for p in scratch[..blocks * width].chunks_exact(width) {
        db.iter_mut().zip(p).for_each(|(g, &d)| *g += d);
    }
}

/// ELU(z) = z for z > 0, e^z − 1 otherwise (α = 1, as `torch.nn.ELU()`), in place.
pub fn elu_forward<T: Real>(z: &mut [T]) {
    if z.len() >= PAR_ELEMS {
        z.par_chunks_mut(8192).for_each(T::elu_inplace);
    } else {
        T::elu_inplace(z);
    }
}

/// Backward of ELU from its *output* `h` (no pre-activation kept): ELU'(z) = 1 for z > 0 and
/// e^z = h + 1 otherwise. Multiplies `dy` in place.
pub fn elu_backward<T: Real>(h: &[T], dy: &mut [T]) {
    let f = |(g, &hv): (&mut T, &T)| {
        if hv <= T::ZERO {
            *g *= hv + T::ONE;
        }
    };
    if dy.len() >= PAR_ELEMS {
        dy.par_chunks_mut(8192)
            .zip(h.par_chunks(8192))
            .for_each(|(g, hh)| g.iter_mut().zip(hh).for_each(f));
    } else {
        dy.iter_mut().zip(h).for_each(f);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic pseudo-random values in [-1, 1).
    fn values(n: usize, seed: u32) -> Vec<f32> {
        let mut s = seed.wrapping_mul(2_654_435_761).max(1);
        (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 17;
                s ^= s << 5;
                (s as f64 / u32::MAX as f64 * 2.0 - 1.0) as f32
            })
            .collect()
    }

    #[test]
    fn dot_matches_a_plain_sum_at_every_length() {
        for n in [0, 1, 7, 31, 32, 33, 64, 100, 261] {
            let (a, b) = (values(n, 1), values(n, 2));
            let exact: f64 = a.iter().zip(&b).map(|(x, y)| *x as f64 * *y as f64).sum();
            assert!((dot_generic(&a, &b) as f64 - exact).abs() < 1e-5, "n = {n}");
            assert!((f32::dot(&a, &b) as f64 - exact).abs() < 1e-5, "n = {n}");
        }
    }

    /// The few-row inference path (dot products) and the batched path (gemm) agree.
    #[test]
    fn small_and_large_batches_give_the_same_rows() {
        let (in_dim, out_dim) = (261, 40);
        let w = values(in_dim * out_dim, 3);
        let b = values(out_dim, 4);
        let x = values(8 * in_dim, 5);
        let mut big = vec![0.0; 8 * out_dim];
        linear_act_forward(&x, 8, in_dim, out_dim, &w, &b, &mut big, true);
        for rows in 1..=4 {
            let mut small = vec![0.0; rows * out_dim];
            linear_act_forward(&x, rows, in_dim, out_dim, &w, &b, &mut small, true);
            for (s, g) in small.iter().zip(&big) {
                assert!((s - g).abs() < 1e-5, "rows = {rows}: {s} vs {g}");
            }
        }
    }
}
