//! The matrix arithmetic of the filter's steps: a Cholesky factorisation that survives
//! semidefinite input, and hand-written forms of the covariance sums that keep nalgebra's bits.

use super::{UkfError, Weights};
use nalgebra::{Cholesky, Const, SMatrix, SVector};

/// Cholesky factorisation of the symmetric part of `m`; when that fails, retries with growing
/// diagonal jitter (relative to the mean diagonal) before giving up with a typed error.
#[inline(always)]
pub fn robust_cholesky<const D: usize>(
    m: &SMatrix<f64, D, D>,
    which: &'static str,
) -> Result<Cholesky<f64, Const<D>>, UkfError> {
    if !all_finite(m.as_slice()) {
        return Err(UkfError::NonFinite(which));
    }
    let sym = symmetrised(m);
    if let Some(c) = Cholesky::new(sym) {
        return Ok(c);
    }
    let scale = (sym.trace().abs() / D.max(1) as f64).max(f64::MIN_POSITIVE);
    const JITTERS: [f64; 4] = [1e-12, 1e-10, 1e-8, 1e-6];
    for rel in JITTERS {
        let mut s = sym;
        for i in 0..D {
            s[(i, i)] += rel * scale;
        }
        if let Some(c) = Cholesky::new(s) {
            return Ok(c);
        }
    }
    Err(UkfError::NotPositiveDefinite {
        which,
        jitter: JITTERS[JITTERS.len() - 1],
    })
}

// The helpers below reproduce nalgebra's arithmetic entry by entry, so that the filters' results
// are bit-identical to the plain matrix expressions they replace (`ukf_arithmetic_is_nalgebras`
// checks it). nalgebra's product of small static matrices (`gemm` through `gemv` and `axcpy`)
// sums `c_ij = a_i0 b_0j + a_i1 b_1j + ...` in that order, starting from the first term; its
// `(m + m^T) * 0.5` is `(m_ij + m_ji) * 0.5` per entry. Since IEEE addition and multiplication
// commute, the (i, j) and (j, i) entries of a symmetric product or a symmetrised matrix are the
// same numbers, so each is computed once, over the lower triangle. The loops run down the
// columns (contiguous storage), which the compiler vectorises.

/// `chol.solve(b)`: `s x = b` for the `s = L L^T` that `chol` factors, as nalgebra solves it
/// (per column of `b`, `L y = b` forward, then `L^T x = y` backward), without its views of
/// run-time length, which cost more than the arithmetic at the filters' sizes. nalgebra's
/// forward step is `b_k = (-y_i) L_ki * 1 + 1 * b_k` (an `axpy`), whose unit factors change no
/// bit, and its backward dot product starts from zero and adds the products in row order (its
/// eight-way unrolling starts only at eight rows).
#[inline(always)]
pub(super) fn cholesky_solve<const D: usize, const K: usize>(
    chol: &Cholesky<f64, Const<D>>,
    b: &SMatrix<f64, D, K>,
) -> SMatrix<f64, D, K> {
    let l = &chol.l_dirty().data.0;
    let mut x = *b;
    for col in x.data.0.iter_mut() {
        for i in 0..D {
            let coeff = col[i] / l[i][i];
            col[i] = coeff;
            for k in i + 1..D {
                col[k] += -coeff * l[i][k];
            }
        }
        for i in (0..D).rev() {
            let mut dot = 0.0;
            for k in i + 1..D {
                dot += l[i][k] * col[k];
            }
            col[i] = (col[i] - dot) / l[i][i];
        }
    }
    x
}

/// `(m + m^T) * 0.5`.
#[inline(always)]
pub(super) fn symmetrised<const D: usize>(m: &SMatrix<f64, D, D>) -> SMatrix<f64, D, D> {
    let mut out = *m;
    for j in 0..D {
        for i in j..D {
            let v = (m[(i, j)] + m[(j, i)]) * 0.5;
            out[(i, j)] = v;
            out[(j, i)] = v;
        }
    }
    out
}

/// `a a^T` (symmetric bit for bit: `c_ij` and `c_ji` sum the same products in the same order).
/// Whole columns of fixed length: the compiler unrolls and vectorises them, which costs less
/// than skipping the upper triangle with loops of varying length.
#[inline(always)]
pub(super) fn gram<const R: usize, const C: usize>(a: &SMatrix<f64, R, C>) -> SMatrix<f64, R, R> {
    let mut g = SMatrix::<f64, R, R>::zeros();
    if C == 0 {
        return g;
    }
    let cols = &a.data.0;
    for (j, out) in g.data.0.iter_mut().enumerate() {
        let ajk = cols[0][j];
        for (o, x) in out.iter_mut().zip(&cols[0]) {
            *o = x * ajk;
        }
        for col in &cols[1..] {
            let ajk = col[j];
            for (o, x) in out.iter_mut().zip(col) {
                *o += x * ajk;
            }
        }
    }
    g
}

/// The predicted covariance from the centre deviation `d0` and the "+" and "-" deviations:
/// `(P + P^T) / 2` of `P = W0c d0 d0^T + Wi (dp dp^T + dm dm^T) + q`.
#[inline(always)]
pub(super) fn weighted_covariance<const N: usize>(
    d0: &SVector<f64, N>,
    dp: &SMatrix<f64, N, N>,
    dm: &SMatrix<f64, N, N>,
    w: Weights,
    q: &SMatrix<f64, N, N>,
) -> SMatrix<f64, N, N> {
    let (gp, gm) = (gram(dp), gram(dm));
    let mut p = SMatrix::<f64, N, N>::zeros();
    for j in 0..N {
        for i in j..N {
            let b = d0[i] * d0[j] * w.wc0 + (gp[(i, j)] + gm[(i, j)]) * w.wi;
            let v = ((b + q[(i, j)]) + (b + q[(j, i)])) * 0.5;
            p[(i, j)] = v;
            p[(j, i)] = v;
        }
    }
    p
}

/// `(D + D^T) / 2` of `D = p - a b` (a Kalman downdate `P - Pxz K^T`).
#[inline(always)]
pub(super) fn downdated<const N: usize, const M: usize>(
    p: &SMatrix<f64, N, N>,
    a: &SMatrix<f64, N, M>,
    b: &SMatrix<f64, M, N>,
) -> SMatrix<f64, N, N> {
    let mut d = *p;
    if M > 0 {
        let acols = &a.data.0;
        for (dcol, bj) in d.data.0.iter_mut().zip(&b.data.0) {
            // Column j of a b: the columns of `a` weighted by b[k, j], summed in k's order.
            let mut t = [0.0; N];
            for (o, x) in t.iter_mut().zip(&acols[0]) {
                *o = x * bj[0];
            }
            for k in 1..M {
                let bkj = bj[k];
                for (o, x) in t.iter_mut().zip(&acols[k]) {
                    *o += x * bkj;
                }
            }
            for (dv, tv) in dcol.iter_mut().zip(&t) {
                *dv -= tv;
            }
        }
    }
    symmetrised(&d)
}

/// Adds `v` to every column of `m`.
#[inline(always)]
pub(super) fn add_to_columns<const R: usize, const C: usize>(
    m: &mut SMatrix<f64, R, C>,
    v: &SVector<f64, R>,
) {
    for mut c in m.column_iter_mut() {
        c += v;
    }
}

/// Subtracts `v` from every column of `m`.
#[inline(always)]
pub(super) fn subtract_from_columns<const R: usize, const C: usize>(
    m: &mut SMatrix<f64, R, C>,
    v: &SVector<f64, R>,
) {
    for mut c in m.column_iter_mut() {
        c -= v;
    }
}

/// Whether every entry is finite. Folds without early exit over the contiguous storage, which
/// compiles to a few vector compares; nalgebra's strided element iterator costs several times as
/// many instructions, and these checks run on every matrix of every filter step.
#[inline]
pub(super) fn all_finite(values: &[f64]) -> bool {
    // Non-finite exactly when the exponent bits are all ones: integer tests, which vectorise.
    const EXPONENT: u64 = 0x7ff0_0000_0000_0000;
    !values
        .iter()
        .fold(false, |bad, v| bad | (v.to_bits() & EXPONENT == EXPONENT))
}

/// `sum_k h[a, k] v[k]` for the selection row h[a] = e_{sel}^T, as nalgebra's gemm rounds it:
/// every other term is a signed zero, so the sum is `v[sel]`, except that an exact zero comes out
/// as -0 only when every term is -0 (each `v[k]` has its sign bit set).
#[inline]
pub(super) fn selected_sum<I: Iterator<Item = f64>>(sel: f64, mut column: I) -> f64 {
    if sel != 0.0 {
        sel
    } else if column.all(|v| v.is_sign_negative()) {
        -0.0
    } else {
        0.0
    }
}

/// The M x N matrix selecting state rows `offset..offset + M`, for [`super::Ukf::update_linear`].
/// Rows past the end of the state are left zero.
pub fn selection<const M: usize, const N: usize>(offset: usize) -> SMatrix<f64, M, N> {
    let mut h = SMatrix::<f64, M, N>::zeros();
    for i in 0..M {
        if offset + i < N {
            h[(i, offset + i)] = 1.0;
        }
    }
    h
}

#[cfg(test)]
mod tests {
    use super::super::UkfParams;
    use super::*;
    use nalgebra::Vector2;
    use tandemlift_env::rng::Rng;

    #[test]
    fn cholesky_jitter_rescues_semidefinite() {
        // Rank-deficient PSD matrix: plain Cholesky fails or is marginal, jitter makes it work.
        let v = Vector2::new(1.0, 2.0);
        let m = v * v.transpose();
        let l = robust_cholesky(&m, "test").unwrap().unpack();
        assert!((l * l.transpose() - m).amax() < 1e-5);
    }

    /// The hand-written helpers give nalgebra's bits for the expressions they replace, signed
    /// zeros included.
    #[test]
    fn ukf_arithmetic_is_nalgebras() {
        let bits = |m: &[f64]| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let mut rng = Rng::new(11, 0);
        for trial in 0..30 {
            let mut draw = |zeros: bool| {
                SMatrix::<f64, 7, 7>::from_fn(|i, j| {
                    if zeros && (i + j) % 3 == 0 {
                        if (i * j) % 2 == 0 {
                            -0.0
                        } else {
                            0.0
                        }
                    } else {
                        rng.normal() * 10f64.powi((i as i32 - 3) * 2)
                    }
                })
            };
            let zeros = trial % 2 == 0;
            let (a, b, c, q) = (draw(zeros), draw(zeros), draw(zeros), draw(false));
            let d0 = a.column(0).into_owned();
            assert_eq!(
                bits(symmetrised(&a).as_slice()),
                bits(((a + a.transpose()) * 0.5).as_slice())
            );
            let w = UkfParams::default().weights(7).unwrap();
            let mut p = d0 * d0.transpose() * w.wc0;
            p += (b * b.transpose() + c * c.transpose()) * w.wi;
            p += q;
            let p = (p + p.transpose()) * 0.5;
            assert_eq!(
                bits(weighted_covariance(&d0, &b, &c, w, &q).as_slice()),
                bits(p.as_slice())
            );
            let s = a.fixed_view::<3, 3>(0, 0) * a.fixed_view::<3, 3>(0, 0).transpose()
                + SMatrix::<f64, 3, 3>::identity();
            let chol = robust_cholesky(&s, "test").unwrap();
            let rhs = b.fixed_rows::<3>(0).into_owned();
            assert_eq!(
                bits(cholesky_solve(&chol, &rhs).as_slice()),
                bits(chol.solve(&rhs).as_slice())
            );
            let pxz = b.fixed_columns::<3>(0).into_owned();
            let kt = c.fixed_rows::<3>(0).into_owned();
            let d = a - pxz * kt;
            assert_eq!(
                bits(downdated(&a, &pxz, &kt).as_slice()),
                bits(((d + d.transpose()) * 0.5).as_slice())
            );
        }
    }

    #[test]
    fn all_finite_flags_nan_and_infinity() {
        assert!(all_finite(&[0.0, -1.0, 1e308]));
        assert!(!all_finite(&[0.0, f64::NAN, 1.0]));
        assert!(!all_finite(&[f64::NEG_INFINITY]));
        assert!(all_finite(&[]));
    }
}
