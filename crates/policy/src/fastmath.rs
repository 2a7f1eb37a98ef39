//! Vectorisable `expm1` for `f32`, so ELU runs at SIMD speed (the scalar libm call dominated
//! the training step). Range reduction `x = n·ln2 + r`, |r| ≤ ln2/2, a degree-8 Taylor polynomial
//! for `expm1(r)` and `expm1(x) = 2ⁿ·expm1(r) + (2ⁿ − 1)`, which keeps full relative accuracy
//! near 0 (where `exp(x) − 1` would cancel). Max relative error ≈ 2e-7 on [−87, 0].

#[inline(always)]
fn expm1_one(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    const SHIFTER: f32 = 12_582_912.0; // 1.5·2²³: adding it rounds to an integer
    let x = x.clamp(-87.0, 0.0);
    let t = x * LOG2E + SHIFTER;
    let n = t - SHIFTER;
    let r = x - n * LN2_HI - n * LN2_LO;
    let p = r
        * (1.0
            + r * (0.5
                + r * (1.0 / 6.0
                    + r * (1.0 / 24.0
                        + r * (1.0 / 120.0
                            + r * (1.0 / 720.0 + r * (1.0 / 5040.0 + r * (1.0 / 40320.0))))))));
    // n as an integer straight from t's mantissa bits (a float→int `as` cast would not vectorise).
    let ni = t.to_bits().wrapping_sub(SHIFTER.to_bits());
    let scale = f32::from_bits(ni.wrapping_add(127) << 23);
    scale * p + (scale - 1.0)
}

/// ELU over a slice with the inlined fast `expm1` (shared by the fused gemm epilogue).
#[inline(always)]
pub(crate) fn elu_slice_body(z: &mut [f32]) {
    for v in z.iter_mut() {
        let e = expm1_one(*v);
        *v = if *v > 0.0 { *v } else { e };
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn elu_slice_avx512(z: &mut [f32]) {
    elu_slice_body(z)
}

/// ELU in place with the fast `expm1` (AVX-512 code path when the CPU has it).
pub fn elu_f32(z: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if crate::gemm::has_avx512() {
        // SAFETY: the CPU supports AVX-512F (checked at run time).
        unsafe { elu_slice_avx512(z) };
        return;
    }
    elu_slice_body(z)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn dot_avx512(a: &[f32], b: &[f32]) -> f32 {
    crate::layers::dot_generic(a, b)
}

/// Dot product, compiled for AVX-512 when the CPU has it (single-observation inference).
#[inline]
pub fn dot_f32(a: &[f32], b: &[f32]) -> f32 {
    #[cfg(target_arch = "x86_64")]
    if crate::gemm::has_avx512() {
        // SAFETY: the CPU supports AVX-512F (checked at run time).
        return unsafe { dot_avx512(a, b) };
    }
    crate::layers::dot_generic(a, b)
}

#[cfg(test)]
mod tests {
    #[test]
    fn fast_expm1_is_accurate() {
        let mut worst = 0.0f64;
        let mut x = -30.0f64;
        while x <= 0.0 {
            let mut v = [x as f32];
            super::elu_f32(&mut v);
            let want = (x as f32 as f64).exp_m1();
            worst = worst.max((v[0] as f64 - want).abs() / want.abs().max(1e-30));
            x += 0.000_37;
        }
        assert!(worst < 5e-7, "worst relative error {worst:e}");
    }
}
