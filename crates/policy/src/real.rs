//! The scalar abstraction that lets every layer run in `f32` (training, inference) and in `f64`
//! (the finite-difference reference used by the gradient tests), from one implementation.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A floating-point scalar the networks are generic over.
///
/// Only `f32` and `f64` implement it. `f32` dispatches matrix products to the cache-blocked SIMD
/// kernel in [`crate::gemm`]; `f64` uses a plain loop, because it only exists so the gradient
/// checks can compare against an honest double-precision computation of the *same* code.
pub trait Real:
    Copy
    + Send
    + Sync
    + Default
    + PartialOrd
    + Debug
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// Additive identity.
    const ZERO: Self;
    /// Multiplicative identity.
    const ONE: Self;
    /// Lossy conversion from `f64` (exact for `f64`).
    fn from_f64(x: f64) -> Self;
    /// Widening conversion to `f64`.
    fn to_f64(self) -> f64;
    /// e^x.
    fn exp(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// |x|.
    fn abs(self) -> Self;
    /// True unless NaN or ±∞; used by the NaN guards.
    fn is_finite(self) -> bool;
    /// Larger of two values (NaN-propagation unspecified).
    #[inline]
    fn max(self, o: Self) -> Self {
        if self >= o {
            self
        } else {
            o
        }
    }
    /// Smaller of two values.
    #[inline]
    fn min(self, o: Self) -> Self {
        if self <= o {
            self
        } else {
            o
        }
    }
    /// Dot product (inference path for a handful of rows); `f32` uses AVX-512 when present.
    #[inline]
    fn dot(a: &[Self], b: &[Self]) -> Self {
        crate::layers::dot_generic(a, b)
    }
    /// ELU in place (α = 1): `z` for z > 0, `e^z − 1` otherwise. `f32` uses a SIMD `expm1`.
    fn elu_inplace(z: &mut [Self]) {
        for v in z.iter_mut() {
            if *v <= Self::ZERO {
                *v = v.exp() - Self::ONE;
            }
        }
    }
    /// `C = A·B` (or `C += A·B` when `accumulate`) then `epi`, for strided matrices; see
    /// [`crate::gemm::sgemm`].
    #[allow(clippy::too_many_arguments)]
    fn gemm(
        m: usize,
        n: usize,
        k: usize,
        a: &[Self],
        rsa: usize,
        csa: usize,
        b: &[Self],
        rsb: usize,
        csb: usize,
        c: &mut [Self],
        rsc: usize,
        accumulate: bool,
        epi: crate::gemm::Epilogue<'_, Self>,
    );
}

macro_rules! impl_real_common {
    ($t:ty) => {
        const ZERO: Self = 0.0;
        const ONE: Self = 1.0;
        #[inline]
        fn from_f64(x: f64) -> Self {
            x as $t
        }
        #[inline]
        fn to_f64(self) -> f64 {
            self as f64
        }
        #[inline]
        fn exp(self) -> Self {
            <$t>::exp(self)
        }
        #[inline]
        fn ln(self) -> Self {
            <$t>::ln(self)
        }
        #[inline]
        fn sqrt(self) -> Self {
            <$t>::sqrt(self)
        }
        #[inline]
        fn abs(self) -> Self {
            <$t>::abs(self)
        }
        #[inline]
        fn is_finite(self) -> bool {
            <$t>::is_finite(self)
        }
    };
}

impl Real for f32 {
    impl_real_common!(f32);
    fn elu_inplace(z: &mut [f32]) {
        crate::fastmath::elu_f32(z)
    }
    #[inline]
    fn dot(a: &[f32], b: &[f32]) -> f32 {
        crate::fastmath::dot_f32(a, b)
    }
    fn gemm(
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
        epi: crate::gemm::Epilogue<'_, f32>,
    ) {
        crate::gemm::sgemm(m, n, k, a, rsa, csa, b, rsb, csb, c, rsc, accumulate, epi)
    }
}

impl Real for f64 {
    impl_real_common!(f64);
    fn elu_inplace(z: &mut [f64]) {
        for v in z.iter_mut() {
            if *v <= 0.0 {
                *v = v.exp_m1();
            }
        }
    }
    fn gemm(
        m: usize,
        n: usize,
        k: usize,
        a: &[f64],
        rsa: usize,
        csa: usize,
        b: &[f64],
        rsb: usize,
        csb: usize,
        c: &mut [f64],
        rsc: usize,
        accumulate: bool,
        epi: crate::gemm::Epilogue<'_, f64>,
    ) {
        crate::gemm::gemm_naive(m, n, k, a, rsa, csa, b, rsb, csb, c, rsc, accumulate, epi)
    }
}
