//! The processor-specific path of the filter's two hot operations: on x86-64 processors with
//! AVX2, [`super::Ukf::predict_sigma`] and [`super::Ukf::update_rows`] run a copy of the same code compiled
//! with AVX2 enabled (four doubles per vector instruction instead of SSE2's two). The results are
//! bit-identical to the portable path, which every other processor runs: Rust never contracts a
//! multiply and an add into an FMA, nor reassociates sums, so the instruction set changes only
//! how many entries one instruction processes, never an operation or its order
//! (`simd_path_is_bit_identical` checks it). The shipped build stays generic (no
//! `-C target-cpu=native`); the check is a cached CPUID read.

/// Whether the AVX2 path runs on this processor.
#[cfg(target_arch = "x86_64")]
#[inline]
pub fn has_avx2() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
}

#[cfg(target_arch = "x86_64")]
impl<const N: usize> super::Ukf<N> {
    /// [`super::Ukf::predict_sigma`] compiled with AVX2 enabled. Its portable body is
    /// `#[inline(always)]`, so it is compiled into this function whatever the inlining
    /// heuristics decide (a closure handed to a target-feature function is inlined only when
    /// LLVM judges it small enough, and falls back to SSE2 code otherwise).
    ///
    /// # Safety
    /// The processor must have AVX2 ([`has_avx2`]).
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn predict_sigma_avx2<F>(
        &mut self,
        transform: F,
        q: &nalgebra::SMatrix<f64, N, N>,
    ) -> Result<(), super::UkfError>
    where
        F: FnOnce(&mut super::SigmaPoints<N>),
    {
        self.predict_sigma_portable(transform, q)
    }

    /// [`super::Ukf::update_rows`] compiled with AVX2 enabled, as [`Self::predict_sigma_avx2`].
    ///
    /// # Safety
    /// The processor must have AVX2 ([`has_avx2`]).
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn update_rows_avx2<const M: usize>(
        &mut self,
        z: &nalgebra::SVector<f64, M>,
        offset: usize,
        r: &nalgebra::SMatrix<f64, M, M>,
    ) -> Result<(), super::UkfError> {
        self.update_rows_portable(z, offset, r)
    }
}

/// Whether the AVX2 path runs on this processor (never, off x86-64).
#[cfg(not(target_arch = "x86_64"))]
#[inline]
pub fn has_avx2() -> bool {
    false
}

#[cfg(test)]
mod tests {
    use super::super::{Ukf, UkfParams};
    use super::*;
    use nalgebra::{Matrix2, SMatrix, SVector, Vector2};
    use tandemlift_env::rng::Rng;

    /// The AVX2 copy of the hot operations gives the portable path's bits.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn simd_path_is_bit_identical() {
        if !has_avx2() {
            return;
        }
        let bits = |m: &[f64]| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let mut rng = Rng::new(5, 0);
        let a = SMatrix::<f64, 9, 9>::from_fn(|_, _| rng.normal());
        let x0 = SVector::<f64, 9>::from_fn(|_, _| rng.normal());
        let q = SMatrix::<f64, 9, 9>::from_diagonal_element(1e-3);
        let r = Matrix2::new(0.3, 0.05, 0.05, 0.2);
        let mut u1 = Ukf::new(x0, a * a.transpose(), UkfParams::default()).unwrap();
        let mut u2 = u1.clone();
        let f = |x: &SVector<f64, 9>| x.map(|v| v.sin() * 1.1 + 0.01 * v * v);
        for k in 0..50 {
            let z = Vector2::new(rng.normal(), rng.normal());
            u1.predict_sigma_portable(|p| p.for_each_mut(|x| *x = f(x)), &q)
                .unwrap();
            // SAFETY: AVX2 was detected above.
            unsafe { u2.predict_sigma_avx2(|p| p.for_each_mut(|x| *x = f(x)), &q) }.unwrap();
            u1.update_rows_portable(&z, k % 8, &r).unwrap();
            // SAFETY: as above.
            unsafe { u2.update_rows_avx2(&z, k % 8, &r) }.unwrap();
            assert_eq!(bits(u1.state().as_slice()), bits(u2.state().as_slice()));
            assert_eq!(
                bits(u1.covariance().as_slice()),
                bits(u2.covariance().as_slice())
            );
        }
    }
}
