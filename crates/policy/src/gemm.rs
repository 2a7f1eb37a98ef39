//! Dense matrix products for the MLP: `C (m×n) = A (m×k) · B (k×n)`, optionally accumulated.
//!
//! Every operand is addressed by a row stride and a column stride, so the three products a linear
//! layer needs (`X·Wᵀ`, `dY·W`, `dYᵀ·X`) are one routine with different strides and no transposed
//! copies. The `f32` path follows the classic BLIS/GotoBLAS scheme: `B` is packed into `KC×NR`
//! column panels that stay in L1, `A` into `MC×KC` blocks that stay in L2 (a row-major `A` is
//! read in place by the AVX-512 kernel instead), and a register-blocked `MR×NR` micro-kernel
//! (AVX-512 when the CPU has it, portable otherwise) does the arithmetic; bias, ELU and the
//! ELU derivative are applied to each finished tile while it is in L1 ([`Epilogue`]).
//! Large products are split over rayon threads along the larger output dimension; each thread
//! owns its packing buffers (thread-local, allocated once), so the hot loop does not allocate.
//! Each output element is always summed over `k` in the same order, whatever the thread count,
//! which keeps training bit-for-bit deterministic.

use std::cell::RefCell;
use std::sync::OnceLock;

/// Rows of the micro-kernel's register tile.
pub const MR: usize = 12;
/// Columns of the micro-kernel's register tile (two 16-lane AVX-512 vectors).
pub const NR: usize = 32;
/// Nominal depth of one packed block: a `KC×NR` panel of `B` (32 KiB) stays in L1 next to
/// the streaming A panel. `k` is split into equal blocks; up to `KC_MAX` stays one block (so
/// k = 261, the lunar observation width, is not split into 256 + 5).
const KC: usize = 256;
/// Deepest single block.
const KC_MAX: usize = KC + KC / 4;
/// Rows of one packed `A` block: `MC×KC` (144 KiB) fits in L2.
const MC: usize = 144;
/// Columns of one packed `B` block: `KC×NC` (1 MiB) fits in L2/L3.
const NC: usize = 1024;
/// Below this many multiply-adds a product runs on the calling thread.
const PAR_THRESHOLD: usize = 1 << 21;

/// Whether the AVX-512 kernels can run on this CPU (checked once).
pub fn has_avx512() -> bool {
    static FLAG: OnceLock<bool> = OnceLock::new();
    *FLAG.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            std::arch::is_x86_feature_detected!("avx512f")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    })
}

struct PackBuffers {
    a: Vec<f32>,
    b: Vec<f32>,
}

thread_local! {
    static PACK: RefCell<PackBuffers> = RefCell::new(PackBuffers {
        a: vec![0.0; MC * KC_MAX],
        b: vec![0.0; KC_MAX * NC.div_ceil(NR) * NR],
    });
}

#[derive(Clone, Copy)]
struct SendPtr<T>(*const T);
unsafe impl<T> Send for SendPtr<T> {}
unsafe impl<T> Sync for SendPtr<T> {}
#[derive(Clone, Copy)]
struct SendMutPtr<T>(*mut T);
unsafe impl<T> Send for SendMutPtr<T> {}
unsafe impl<T> Sync for SendMutPtr<T> {}

#[allow(clippy::too_many_arguments)]
fn check_bounds<T>(
    m: usize,
    n: usize,
    k: usize,
    a: &[T],
    rsa: usize,
    csa: usize,
    b: &[T],
    rsb: usize,
    csb: usize,
    c: &[T],
    rsc: usize,
) {
    if m == 0 || n == 0 {
        return;
    }
    assert!(c.len() > (m - 1) * rsc + (n - 1), "gemm: C too small");
    assert!(rsc >= n, "gemm: C rows overlap");
    if k > 0 {
        assert!(a.len() > (m - 1) * rsa + (k - 1) * csa, "gemm: A too small");
        assert!(b.len() > (k - 1) * rsb + (n - 1) * csb, "gemm: B too small");
    }
}

/// Element-wise work fused into the product, applied to each output tile while it is still in
/// L1 (saves one or two passes over a 24576×512 activation per layer).
#[derive(Clone, Copy, Debug)]
pub enum Epilogue<'a, T> {
    /// Plain product.
    None,
    /// `C += bias` broadcast over rows (`bias.len() == n`).
    Bias(&'a [T]),
    /// `C = ELU(C + bias)`.
    BiasElu(&'a [T]),
    /// `C *= ELU'(h)` with `h` the ELU *output*, laid out like C (backward through an ELU).
    EluGrad(&'a [T]),
}

/// Applies `epi` to the `m×n` block of C at `c` (row stride `rsc`); `bias`/`h` are already
/// offset to the block's first column / element.
#[inline]
unsafe fn apply_epilogue_block<T: crate::Real>(
    m: usize,
    n: usize,
    c: *mut T,
    rsc: usize,
    kind: u8,
    aux: *const T,
) {
    for i in 0..m {
        let row = std::slice::from_raw_parts_mut(c.add(i * rsc), n);
        match kind {
            1 | 2 => {
                let b = std::slice::from_raw_parts(aux, n);
                row.iter_mut().zip(b).for_each(|(v, &bb)| *v += bb);
                if kind == 2 {
                    T::elu_inplace(row);
                }
            }
            3 => {
                let h = std::slice::from_raw_parts(aux.add(i * rsc), n);
                row.iter_mut().zip(h).for_each(|(g, &hv)| {
                    let d = if hv <= T::ZERO { hv + T::ONE } else { T::ONE };
                    *g *= d;
                });
            }
            _ => {}
        }
    }
}

fn epi_parts<T>(epi: Epilogue<'_, T>, n: usize, m: usize, rsc: usize) -> (u8, *const T) {
    match epi {
        Epilogue::None => (0, std::ptr::null()),
        Epilogue::Bias(b) => {
            assert!(b.len() >= n, "gemm: bias too short");
            (1, b.as_ptr())
        }
        Epilogue::BiasElu(b) => {
            assert!(b.len() >= n, "gemm: bias too short");
            (2, b.as_ptr())
        }
        Epilogue::EluGrad(h) => {
            assert!(
                m == 0 || n == 0 || h.len() > (m - 1) * rsc + (n - 1),
                "gemm: h too short"
            );
            (3, h.as_ptr())
        }
    }
}

/// Reference product for any [`crate::Real`]: a straightforward triple loop. Used for `f64`
/// (gradient-check reference) and as ground truth when testing the fast kernel.
#[allow(clippy::too_many_arguments)]
pub fn gemm_naive<T: crate::Real>(
    m: usize,
    n: usize,
    k: usize,
    a: &[T],
    rsa: usize,
    csa: usize,
    b: &[T],
    rsb: usize,
    csb: usize,
    c: &mut [T],
    rsc: usize,
    accumulate: bool,
    epi: Epilogue<'_, T>,
) {
    check_bounds(m, n, k, a, rsa, csa, b, rsb, csb, c, rsc);
    let (kind, aux) = epi_parts(epi, n, m, rsc);
    for i in 0..m {
        let row = &mut c[i * rsc..i * rsc + n];
        if !accumulate {
            row.iter_mut().for_each(|x| *x = T::ZERO);
        }
        for p in 0..k {
            let aip = a[i * rsa + p * csa];
            for (j, cij) in row.iter_mut().enumerate() {
                *cij += aip * b[p * rsb + j * csb];
            }
        }
    }
    if kind != 0 && m > 0 && n > 0 {
        // SAFETY: C and aux bounds checked above.
        unsafe { apply_epilogue_block(m, n, c.as_mut_ptr(), rsc, kind, aux) };
    }
}

/// Fast single-precision product `C = A·B` (`C += A·B` when `accumulate`).
///
/// Element `(i, j)` of `A` is `a[i*rsa + j*csa]`, likewise for `B`; `C` is row-major with row
/// stride `rsc`. Panics if a slice is too small for the given shape and strides.
#[allow(clippy::too_many_arguments)]
pub fn sgemm(
    m: usize,
    n: usize,
    k: usize,
    a: &[f32],
    rsa: usize,
    csa: usize,
    b: &[f32],
    rsb: usize,
    csb: usize,
    c: &mut [f32],
    rsc: usize,
    accumulate: bool,
    epi: Epilogue<'_, f32>,
) {
    check_bounds(m, n, k, a, rsa, csa, b, rsb, csb, c, rsc);
    if m == 0 || n == 0 {
        return;
    }
    let (kind, aux) = epi_parts(epi, n, m, rsc);
    if k == 0 {
        if !accumulate {
            for i in 0..m {
                c[i * rsc..i * rsc + n].iter_mut().for_each(|x| *x = 0.0);
            }
        }
        // SAFETY: bounds checked above.
        unsafe { apply_epilogue_block(m, n, c.as_mut_ptr(), rsc, kind, aux) };
        return;
    }
    let auxp = SendPtr(aux);
    let ap = SendPtr(a.as_ptr());
    let bp = SendPtr(b.as_ptr());
    let cp = SendMutPtr(c.as_mut_ptr());
    let threads = rayon::current_num_threads();
    let work = m.saturating_mul(n).saturating_mul(k);
    if threads <= 1 || work < PAR_THRESHOLD {
        // SAFETY: bounds were checked above for the full shape.
        unsafe {
            gemm_serial(
                m, n, k, ap.0, rsa, csa, bp.0, rsb, csb, cp.0, rsc, accumulate, kind, aux,
            )
        };
        return;
    }
    // Split the larger output dimension into a few chunks per thread (tile-aligned) so both
    // threads stay busy; chunks write disjoint parts of C.
    // Every chunk packs the whole shared operand, so a weight-gradient shape (k = batch ≫ m, n)
    // gets one chunk per thread; otherwise two per thread for load balance.
    let chunks_wanted = if k >= m.max(n) { threads } else { threads * 2 };
    if m >= n {
        let rows = m.div_ceil(chunks_wanted).div_ceil(MR) * MR;
        let nchunks = m.div_ceil(rows);
        rayon::scope(|s| {
            for ci in 0..nchunks {
                s.spawn(move |_| {
                    let (ap, bp, cp, auxp) = (ap, bp, cp, auxp);
                    let i0 = ci * rows;
                    // Bias is per column (same for all row chunks); h is laid out like C.
                    let aux_i = if kind == 3 {
                        auxp.0.wrapping_add(i0 * rsc)
                    } else {
                        auxp.0
                    };
                    let mm = rows.min(m - i0);
                    // SAFETY: disjoint row range of C, in bounds by the check above.
                    unsafe {
                        gemm_serial(
                            mm,
                            n,
                            k,
                            ap.0.add(i0 * rsa),
                            rsa,
                            csa,
                            bp.0,
                            rsb,
                            csb,
                            cp.0.add(i0 * rsc),
                            rsc,
                            accumulate,
                            kind,
                            aux_i,
                        )
                    };
                });
            }
        });
    } else {
        let cols = n.div_ceil(chunks_wanted).div_ceil(NR) * NR;
        let nchunks = n.div_ceil(cols);
        rayon::scope(|s| {
            for ci in 0..nchunks {
                s.spawn(move |_| {
                    let (ap, bp, cp, auxp) = (ap, bp, cp, auxp);
                    let j0 = ci * cols;
                    let aux_j = auxp.0.wrapping_add(j0);
                    let nn = cols.min(n - j0);
                    // SAFETY: disjoint column range of C, in bounds by the check above.
                    unsafe {
                        gemm_serial(
                            m,
                            nn,
                            k,
                            ap.0,
                            rsa,
                            csa,
                            bp.0.add(j0 * csb),
                            rsb,
                            csb,
                            cp.0.add(j0),
                            rsc,
                            accumulate,
                            kind,
                            aux_j,
                        )
                    };
                });
            }
        });
    }
}

#[allow(clippy::too_many_arguments)]
unsafe fn gemm_serial(
    m: usize,
    n: usize,
    k: usize,
    a: *const f32,
    rsa: usize,
    csa: usize,
    b: *const f32,
    rsb: usize,
    csb: usize,
    c: *mut f32,
    rsc: usize,
    accumulate: bool,
    kind: u8,
    aux: *const f32,
) {
    let avx512 = has_avx512();
    // The AVX-512 kernels can read an operand in place instead of packing it:
    // * row-major A (batch side of forward and input-gradient products) is read as 12 row
    //   streams: the scalar gather into packed panels cost more than it saved. Used.
    // * column-major A (12 contiguous values per k, stride `csa`) and row-major B (32 per k,
    //   stride `rsb`) are supported by the kernels, but reading them in place measured slower
    //   for the weight gradient (k = 24576 rows: strided, TLB-unfriendly), so they stay packed.
    // Ragged edge panels are always packed (zero-padded). Without AVX-512 everything is packed.
    const DIRECT_A_COL: bool = false;
    const DIRECT_B: bool = false;
    let direct_a_row = avx512 && csa == 1;
    let direct_a_col = DIRECT_A_COL && avx512 && rsa == 1 && csa != 1;
    let direct_a = direct_a_row || direct_a_col;
    let direct_b = DIRECT_B && avx512 && csb == 1;
    PACK.with(|cell| {
        let mut bufs = cell.borrow_mut();
        let PackBuffers { a: packa, b: packb } = &mut *bufs;
        let mut tile = [0.0f32; MR * NR];
        for jc in (0..n).step_by(NC) {
            let nc = NC.min(n - jc);
            let kblocks = if k <= KC_MAX { 1 } else { k.div_ceil(KC) };
            let kstep = k.div_ceil(kblocks);
            for pc in (0..k).step_by(kstep) {
                let kc = kstep.min(k - pc);
                if !direct_b {
                    pack_b(kc, nc, b.add(pc * rsb + jc * csb), rsb, csb, packb);
                }
                let acc = accumulate || pc > 0;
                let last_k = pc + kc == k;
                for ic in (0..m).step_by(MC) {
                    let mc = MC.min(m - ic);
                    if !direct_a {
                        pack_a(mc, kc, a.add(ic * rsa + pc * csa), rsa, csa, packa);
                    }
                    for jr in (0..nc).step_by(NR) {
                        let nr = NR.min(nc - jr);
                        let bsrc = b.add(pc * rsb + (jc + jr) * csb);
                        let (bpanel, bstep) = if !direct_b {
                            (packb.as_ptr().add(jr * kc), NR)
                        } else if nr == NR {
                            (bsrc, rsb)
                        } else {
                            pack_b(kc, nr, bsrc, rsb, csb, packb);
                            (packb.as_ptr(), NR)
                        };
                        for ir in (0..mc).step_by(MR) {
                            let mr = MR.min(mc - ir);
                            let cij = c.add((ic + ir) * rsc + jc + jr);
                            let asrc = a.add((ic + ir) * rsa + pc * csa);
                            let full = mr == MR && nr == NR;
                            let (dst, drs, dacc) = if full {
                                (cij, rsc, acc)
                            } else {
                                (tile.as_mut_ptr(), NR, false)
                            };
                            if direct_a_row && mr == MR {
                                #[cfg(target_arch = "x86_64")]
                                kernel_avx512_rowmajor(
                                    kc, asrc, rsa, bpanel, bstep, dst, drs, dacc,
                                );
                            } else {
                                let (apanel, astep) = if direct_a_col && mr == MR {
                                    (asrc, csa)
                                } else if direct_a {
                                    pack_a(mr, kc, asrc, rsa, csa, packa);
                                    (packa.as_ptr(), MR)
                                } else {
                                    (packa.as_ptr().add(ir * kc), MR)
                                };
                                kernel(avx512, kc, apanel, astep, bpanel, bstep, dst, drs, dacc);
                            }
                            if !full {
                                copy_tile(&tile, mr, nr, cij, rsc, acc);
                            }
                            if last_k && kind != 0 {
                                let col = jc + jr;
                                let aux_t = if kind == 3 {
                                    aux.add((ic + ir) * rsc + col)
                                } else {
                                    aux.add(col)
                                };
                                epilogue_f32(avx512, mr, nr, cij, rsc, kind, aux_t);
                            }
                        }
                    }
                }
            }
        }
    });
}

/// f32 tile epilogue: one call per tile, compiled for AVX-512 when available (the generic
/// path calls the ELU once per row).
#[inline(always)]
unsafe fn epilogue_f32(
    avx512: bool,
    m: usize,
    n: usize,
    c: *mut f32,
    rsc: usize,
    kind: u8,
    aux: *const f32,
) {
    #[cfg(target_arch = "x86_64")]
    if avx512 {
        epilogue_f32_avx512(m, n, c, rsc, kind, aux);
        return;
    }
    let _ = avx512;
    apply_epilogue_block(m, n, c, rsc, kind, aux);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn epilogue_f32_avx512(
    m: usize,
    n: usize,
    c: *mut f32,
    rsc: usize,
    kind: u8,
    aux: *const f32,
) {
    for i in 0..m {
        let row = std::slice::from_raw_parts_mut(c.add(i * rsc), n);
        match kind {
            1 | 2 => {
                let b = std::slice::from_raw_parts(aux, n);
                row.iter_mut().zip(b).for_each(|(v, &bb)| *v += bb);
                if kind == 2 {
                    crate::fastmath::elu_slice_body(row);
                }
            }
            3 => {
                let h = std::slice::from_raw_parts(aux.add(i * rsc), n);
                row.iter_mut().zip(h).for_each(|(g, &hv)| {
                    let d = if hv <= 0.0 { hv + 1.0 } else { 1.0 };
                    *g *= d;
                });
            }
            _ => {}
        }
    }
}

#[inline(always)]
unsafe fn copy_tile(
    tile: &[f32; MR * NR],
    mr: usize,
    nr: usize,
    cij: *mut f32,
    rsc: usize,
    acc: bool,
) {
    for i in 0..mr {
        let crow = cij.add(i * rsc);
        for j in 0..nr {
            let v = tile[i * NR + j];
            if acc {
                *crow.add(j) += v;
            } else {
                *crow.add(j) = v;
            }
        }
    }
}

/// Packs an `mc×kc` block of A into MR-row micro-panels (`p*MR + i` within a panel), zero-padded.
unsafe fn pack_a(mc: usize, kc: usize, a: *const f32, rsa: usize, csa: usize, out: &mut [f32]) {
    let out = &mut out[..mc.div_ceil(MR) * MR * kc];
    for (pi, panel) in out.chunks_exact_mut(MR * kc).enumerate() {
        let i0 = pi * MR;
        let mr = MR.min(mc - i0);
        // Read MR row (or column) streams at once, write the panel contiguously.
        for p in 0..kc {
            let src = a.add(p * csa + i0 * rsa);
            let dst = &mut panel[p * MR..p * MR + MR];
            for (i, d) in dst[..mr].iter_mut().enumerate() {
                *d = *src.add(i * rsa);
            }
        }
        if mr < MR {
            for p in 0..kc {
                for i in mr..MR {
                    panel[p * MR + i] = 0.0;
                }
            }
        }
    }
}

/// Packs a `kc×nc` block of B into NR-column micro-panels (`p*NR + j` within a panel), zero-padded.
unsafe fn pack_b(kc: usize, nc: usize, b: *const f32, rsb: usize, csb: usize, out: &mut [f32]) {
    let out = &mut out[..nc.div_ceil(NR) * NR * kc];
    for (pj, panel) in out.chunks_exact_mut(NR * kc).enumerate() {
        let j0 = pj * NR;
        let nr = NR.min(nc - j0);
        if csb == 1 {
            for p in 0..kc {
                let src = std::slice::from_raw_parts(b.add(p * rsb + j0), nr);
                let dst = &mut panel[p * NR..p * NR + NR];
                dst[..nr].copy_from_slice(src);
                dst[nr..].iter_mut().for_each(|x| *x = 0.0);
            }
        } else {
            for j in 0..nr {
                let col = b.add((j0 + j) * csb);
                for p in 0..kc {
                    *panel.get_unchecked_mut(p * NR + j) = *col.add(p * rsb);
                }
            }
            if nr < NR {
                for p in 0..kc {
                    for j in nr..NR {
                        panel[p * NR + j] = 0.0;
                    }
                }
            }
        }
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn kernel(
    avx512: bool,
    kc: usize,
    a: *const f32,
    a_step: usize,
    b: *const f32,
    b_step: usize,
    c: *mut f32,
    rsc: usize,
    acc: bool,
) {
    #[cfg(target_arch = "x86_64")]
    if avx512 {
        kernel_avx512(kc, a, a_step, b, b_step, c, rsc, acc);
        return;
    }
    let _ = avx512;
    debug_assert!(
        a_step == MR && b_step == NR,
        "portable kernel reads packed panels only"
    );
    kernel_portable(kc, a, b, c, rsc, acc);
}

unsafe fn kernel_portable(
    kc: usize,
    a: *const f32,
    b: *const f32,
    c: *mut f32,
    rsc: usize,
    acc: bool,
) {
    let mut sum = [[0.0f32; NR]; MR];
    for p in 0..kc {
        let bp = std::slice::from_raw_parts(b.add(p * NR), NR);
        for (i, row) in sum.iter_mut().enumerate() {
            let ai = *a.add(p * MR + i);
            for (s, &bj) in row.iter_mut().zip(bp) {
                *s += ai * bj;
            }
        }
    }
    for (i, row) in sum.iter().enumerate() {
        let crow = std::slice::from_raw_parts_mut(c.add(i * rsc), NR);
        if acc {
            crow.iter_mut().zip(row).for_each(|(x, &s)| *x += s);
        } else {
            crow.copy_from_slice(row);
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
unsafe fn kernel_avx512(
    kc: usize,
    a: *const f32,
    a_step: usize,
    b: *const f32,
    b_step: usize,
    c: *mut f32,
    rsc: usize,
    acc: bool,
) {
    use std::arch::x86_64::*;
    let mut lo = [_mm512_setzero_ps(); MR];
    let mut hi = [_mm512_setzero_ps(); MR];
    let mut ap = a;
    let mut bp = b;
    for _ in 0..kc {
        let b0 = _mm512_loadu_ps(bp);
        let b1 = _mm512_loadu_ps(bp.add(16));
        for i in 0..MR {
            let ai = _mm512_set1_ps(*ap.add(i));
            lo[i] = _mm512_fmadd_ps(ai, b0, lo[i]);
            hi[i] = _mm512_fmadd_ps(ai, b1, hi[i]);
        }
        ap = ap.add(a_step);
        bp = bp.add(b_step);
    }
    for i in 0..MR {
        let cp = c.add(i * rsc);
        if acc {
            _mm512_storeu_ps(cp, _mm512_add_ps(_mm512_loadu_ps(cp), lo[i]));
            _mm512_storeu_ps(
                cp.add(16),
                _mm512_add_ps(_mm512_loadu_ps(cp.add(16)), hi[i]),
            );
        } else {
            _mm512_storeu_ps(cp, lo[i]);
            _mm512_storeu_ps(cp.add(16), hi[i]);
        }
    }
}

/// Same micro-kernel reading A in place from row-major storage (row stride `rsa`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
unsafe fn kernel_avx512_rowmajor(
    kc: usize,
    a: *const f32,
    rsa: usize,
    b: *const f32,
    b_step: usize,
    c: *mut f32,
    rsc: usize,
    acc: bool,
) {
    use std::arch::x86_64::*;
    let mut lo = [_mm512_setzero_ps(); MR];
    let mut hi = [_mm512_setzero_ps(); MR];
    let mut bp = b;
    let a4 = a.add(4 * rsa);
    let a8 = a.add(8 * rsa);
    for p in 0..kc {
        let b0 = _mm512_loadu_ps(bp);
        let b1 = _mm512_loadu_ps(bp.add(16));
        for i in 0..4 {
            for (base, off) in [(a, 0), (a4, 4), (a8, 8)] {
                let ai = _mm512_set1_ps(*base.add(i * rsa + p));
                lo[off + i] = _mm512_fmadd_ps(ai, b0, lo[off + i]);
                hi[off + i] = _mm512_fmadd_ps(ai, b1, hi[off + i]);
            }
        }
        bp = bp.add(b_step);
    }
    for i in 0..MR {
        let cp = c.add(i * rsc);
        if acc {
            _mm512_storeu_ps(cp, _mm512_add_ps(_mm512_loadu_ps(cp), lo[i]));
            _mm512_storeu_ps(
                cp.add(16),
                _mm512_add_ps(_mm512_loadu_ps(cp.add(16)), hi[i]),
            );
        } else {
            _mm512_storeu_ps(cp, lo[i]);
            _mm512_storeu_ps(cp.add(16), hi[i]);
        }
    }
}

/// Micro-kernel throughput on L1-resident panels (GFLOP/s), for tuning; not part of the API.
#[doc(hidden)]
pub fn kernel_peak_probe(reps: usize) -> f64 {
    let kc = 256;
    let a = vec![0.5f32; MR * kc];
    let b = vec![0.25f32; NR * kc];
    let mut c = vec![0.0f32; MR * NR];
    let avx = has_avx512();
    let t = std::time::Instant::now();
    for _ in 0..reps {
        // SAFETY: buffers sized for one MR×NR tile of depth kc.
        unsafe {
            kernel(
                avx,
                kc,
                a.as_ptr(),
                MR,
                b.as_ptr(),
                NR,
                c.as_mut_ptr(),
                NR,
                true,
            )
        };
    }
    let dt = t.elapsed().as_secs_f64();
    std::hint::black_box(&c);
    2.0 * (MR * NR * kc * reps) as f64 / dt / 1e9
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> f32 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 40) as f32 / (1u64 << 24) as f32) - 0.5
    }

    #[test]
    fn fast_matches_naive_all_layouts() {
        let mut s = 7u64;
        for &(m, n, k) in &[
            (1, 1, 1),
            (13, 33, 7),
            (150, 70, 300),
            (300, 1100, 40),
            (40, 20, 600),
        ] {
            let a: Vec<f32> = (0..m * k).map(|_| lcg(&mut s)).collect();
            let b: Vec<f32> = (0..k * n).map(|_| lcg(&mut s)).collect();
            for &(ta, tb) in &[(false, false), (true, false), (false, true), (true, true)] {
                let (rsa, csa) = if ta { (1, m) } else { (k, 1) };
                let (rsb, csb) = if tb { (1, k) } else { (n, 1) };
                for &accum in &[false, true] {
                    let mut c1: Vec<f32> = (0..m * n).map(|_| lcg(&mut s)).collect();
                    let mut c2 = c1.clone();
                    sgemm(
                        m,
                        n,
                        k,
                        &a,
                        rsa,
                        csa,
                        &b,
                        rsb,
                        csb,
                        &mut c1,
                        n,
                        accum,
                        Epilogue::None,
                    );
                    gemm_naive(
                        m,
                        n,
                        k,
                        &a,
                        rsa,
                        csa,
                        &b,
                        rsb,
                        csb,
                        &mut c2,
                        n,
                        accum,
                        Epilogue::None,
                    );
                    for (x, y) in c1.iter().zip(&c2) {
                        assert!((x - y).abs() < 1e-3, "{m}x{n}x{k} {ta} {tb}: {x} vs {y}");
                    }
                }
                // Fused epilogues against the naive path.
                let bias: Vec<f32> = (0..n).map(|_| lcg(&mut s)).collect();
                let h: Vec<f32> = (0..m * n).map(|_| lcg(&mut s)).collect();
                for epi in [
                    Epilogue::Bias(&bias[..]),
                    Epilogue::BiasElu(&bias[..]),
                    Epilogue::EluGrad(&h[..]),
                ] {
                    let mut c1 = vec![0.0f32; m * n];
                    let mut c2 = vec![0.0f32; m * n];
                    sgemm(m, n, k, &a, rsa, csa, &b, rsb, csb, &mut c1, n, false, epi);
                    gemm_naive(m, n, k, &a, rsa, csa, &b, rsb, csb, &mut c2, n, false, epi);
                    for (x, y) in c1.iter().zip(&c2) {
                        assert!((x - y).abs() < 1e-3, "{epi:?} {m}x{n}x{k}: {x} vs {y}");
                    }
                }
            }
        }
    }
}
