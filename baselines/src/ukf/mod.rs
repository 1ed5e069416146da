//! A generic unscented Kalman filter on stack-allocated nalgebra types (sec. IV-A of the paper,
//! which follows Wan & van der Merwe 2000, "The unscented Kalman filter for nonlinear estimation").
//!
//! Scaled sigma points with parameters alpha, beta, kappa; additive process noise Q (eq 27:
//! x_{k+1} = f(x_k, u_k) + w_k) and additive measurement noise R. The state size N is a const
//! generic, the measurement size M a const generic of each [`Ukf::update`] call, so one filter can
//! run sequential updates with different sensors and no step allocates on the heap.
//!
//! The 2N+1 sigma points are stored as a centre and two N x N matrices (the "+" and "-" columns)
//! because stable Rust cannot size an array by `2 * N + 1`.
//!
//! Attitude (or any manifold) components: [`Ukf::predict_sigma`] hands the whole sigma-point set
//! to the caller, who may re-express every point in a local chart around the propagated centre
//! before the mean and covariance are taken. This is the hook USQUE needs (Crassidis & Markley
//! 2003; see [`crate::attitude::UsqueAttitude`]).
//!
//! - [`kernels`]: the matrix arithmetic the filter's steps run on, bit for bit nalgebra's;
//! - [`simd`]: the AVX2 copy of the hot operations.

pub mod kernels;
pub mod simd;

pub use kernels::{robust_cholesky, selection};

use kernels::{
    add_to_columns, all_finite, cholesky_solve, downdated, selected_sum, subtract_from_columns,
    symmetrised, weighted_covariance,
};
use nalgebra::{Cholesky, SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// Why a UKF operation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UkfError {
    /// A filter parameter is out of its domain.
    #[error("invalid UKF parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// A covariance stayed indefinite after symmetrising and adding diagonal jitter.
    #[error(
        "{which} covariance is not positive definite (still failing with relative jitter {jitter:e})"
    )]
    NotPositiveDefinite { which: &'static str, jitter: f64 },
    /// A NaN or infinity appeared in an input or in a result.
    #[error("non-finite value in {0}")]
    NonFinite(&'static str),
}

/// Scaled unscented-transform parameters (Wan & van der Merwe 2000, sec. 3).
///
/// lambda = alpha^2 (N + kappa) - N; weights W0m = lambda / (N + lambda),
/// W0c = W0m + 1 - alpha^2 + beta, Wi = 1 / (2 (N + lambda)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UkfParams {
    /// Spread of the sigma points around the mean, in (0, 1] usually.
    pub alpha: f64,
    /// Prior knowledge of the distribution; 2 is optimal for Gaussians.
    pub beta: f64,
    /// Secondary scaling.
    pub kappa: f64,
}

impl Default for UkfParams {
    /// alpha 1, beta 2, kappa 0: lambda = 0, so every weight is non-negative and the predicted
    /// covariance cannot lose definiteness through a negative centre weight (small alphas give
    /// W0c far below zero for the 15-state filters).
    fn default() -> Self {
        Self {
            alpha: 1.0,
            beta: 2.0,
            kappa: 0.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Weights {
    wm0: f64,
    wc0: f64,
    wi: f64,
    gamma: f64,
}

impl UkfParams {
    /// Checks the parameters for a state of size `n`.
    pub fn validate(&self, n: usize) -> Result<(), UkfError> {
        if !(self.alpha.is_finite() && self.alpha > 0.0) {
            return Err(UkfError::InvalidParameter {
                name: "alpha",
                value: self.alpha,
                reason: "must be finite and positive",
            });
        }
        if !self.beta.is_finite() {
            return Err(UkfError::InvalidParameter {
                name: "beta",
                value: self.beta,
                reason: "must be finite",
            });
        }
        if !(self.kappa.is_finite() && n as f64 + self.kappa > 0.0) {
            return Err(UkfError::InvalidParameter {
                name: "kappa",
                value: self.kappa,
                reason: "must be finite with N + kappa > 0",
            });
        }
        Ok(())
    }

    fn weights(&self, n: usize) -> Result<Weights, UkfError> {
        self.validate(n)?;
        let nf = n as f64;
        let lambda = self.alpha * self.alpha * (nf + self.kappa) - nf;
        let c = nf + lambda;
        let wm0 = lambda / c;
        Ok(Weights {
            wm0,
            wc0: wm0 + 1.0 - self.alpha * self.alpha + self.beta,
            wi: 0.5 / c,
            gamma: c.sqrt(),
        })
    }
}

/// The 2N+1 sigma points of an N-state: the centre, then N "+" points and N "-" points
/// (columns of `plus` and `minus`).
#[derive(Debug, Clone, PartialEq)]
pub struct SigmaPoints<const N: usize> {
    center: SVector<f64, N>,
    plus: SMatrix<f64, N, N>,
    minus: SMatrix<f64, N, N>,
}

impl<const N: usize> SigmaPoints<N> {
    /// Number of sigma points, 2N + 1.
    pub const COUNT: usize = 2 * N + 1;

    /// The centre point (the mean the set was drawn around).
    pub fn center(&self) -> &SVector<f64, N> {
        &self.center
    }

    /// Mutable centre point.
    pub fn center_mut(&mut self) -> &mut SVector<f64, N> {
        &mut self.center
    }

    /// The 2N non-centre points, in place: the N "+" points, then the N "-" points, each as its
    /// N entries.
    pub fn offsets_mut(&mut self) -> [&mut [[f64; N]; N]; 2] {
        [&mut self.plus.data.0, &mut self.minus.data.0]
    }

    /// Applies `f` to each of the 2N non-centre points, in place.
    pub fn for_each_offset_mut<F: FnMut(&mut SVector<f64, N>)>(&mut self, mut f: F) {
        for m in [&mut self.plus, &mut self.minus] {
            for j in 0..N {
                let mut x: SVector<f64, N> = m.column(j).into_owned();
                f(&mut x);
                m.set_column(j, &x);
            }
        }
    }

    /// Applies `f` to every point, the centre first.
    pub fn for_each_mut<F: FnMut(&mut SVector<f64, N>)>(&mut self, mut f: F) {
        f(&mut self.center);
        self.for_each_offset_mut(f);
    }

    fn is_finite(&self) -> bool {
        all_finite(self.center.as_slice())
            && all_finite(self.plus.as_slice())
            && all_finite(self.minus.as_slice())
    }
}

/// An unscented Kalman filter with an N-dimensional state (paper sec. IV-A).
#[derive(Debug, Clone, PartialEq)]
pub struct Ukf<const N: usize> {
    x: SVector<f64, N>,
    p: SMatrix<f64, N, N>,
    params: UkfParams,
    w: Weights,
}

impl<const N: usize> Ukf<N> {
    /// A filter at mean `x0` with covariance `p0` (which must be symmetric positive definite).
    pub fn new(
        x0: SVector<f64, N>,
        p0: SMatrix<f64, N, N>,
        params: UkfParams,
    ) -> Result<Self, UkfError> {
        let w = params.weights(N)?;
        if !all_finite(x0.as_slice()) {
            return Err(UkfError::NonFinite("initial state"));
        }
        let p = symmetrised(&p0);
        if Cholesky::new(p).is_none() {
            return Err(UkfError::NotPositiveDefinite {
                which: "initial",
                jitter: 0.0,
            });
        }
        Ok(Self {
            x: x0,
            p,
            params,
            w,
        })
    }

    /// The state mean.
    pub fn state(&self) -> &SVector<f64, N> {
        &self.x
    }

    /// Mutable state mean (used for the USQUE reset, which moves the attitude error into the
    /// reference quaternion without changing the covariance).
    pub fn state_mut(&mut self) -> &mut SVector<f64, N> {
        &mut self.x
    }

    /// The state covariance.
    pub fn covariance(&self) -> &SMatrix<f64, N, N> {
        &self.p
    }

    /// The unscented-transform parameters.
    pub fn params(&self) -> &UkfParams {
        &self.params
    }

    /// The sigma points of the current mean and covariance.
    pub fn sigma_points(&self) -> Result<SigmaPoints<N>, UkfError> {
        self.sigma_points_portable()
    }

    #[inline(always)]
    fn sigma_points_portable(&self) -> Result<SigmaPoints<N>, UkfError> {
        let l = robust_cholesky(&self.p, "state")?.unpack() * self.w.gamma;
        let mut plus = l;
        let mut minus = -l;
        add_to_columns(&mut plus, &self.x);
        add_to_columns(&mut minus, &self.x);
        Ok(SigmaPoints {
            center: self.x,
            plus,
            minus,
        })
    }

    /// Time update x_{k+1} = f(x_k) + w_k, w_k ~ N(0, Q) (eq 27).
    pub fn predict<F>(&mut self, mut f: F, q: &SMatrix<f64, N, N>) -> Result<(), UkfError>
    where
        F: FnMut(&SVector<f64, N>) -> SVector<f64, N>,
    {
        self.predict_sigma(|pts| pts.for_each_mut(|x| *x = f(x)), q)
    }

    /// Time update in which `transform` maps the whole sigma-point set in place. The mean and
    /// covariance are then the weighted sums over the transformed points, plus `q`. Use it when
    /// the points must be re-expressed relative to the propagated centre (USQUE). On error the
    /// filter is left unchanged.
    pub fn predict_sigma<F>(&mut self, transform: F, q: &SMatrix<f64, N, N>) -> Result<(), UkfError>
    where
        F: FnOnce(&mut SigmaPoints<N>),
    {
        #[cfg(target_arch = "x86_64")]
        if simd::has_avx2() {
            // SAFETY: the processor has AVX2.
            return unsafe { self.predict_sigma_avx2(transform, q) };
        }
        self.predict_sigma_portable(transform, q)
    }

    #[inline(always)]
    fn predict_sigma_portable<F>(
        &mut self,
        transform: F,
        q: &SMatrix<f64, N, N>,
    ) -> Result<(), UkfError>
    where
        F: FnOnce(&mut SigmaPoints<N>),
    {
        if !all_finite(q.as_slice()) {
            return Err(UkfError::NonFinite("process noise"));
        }
        let mut pts = self.sigma_points_portable()?;
        transform(&mut pts);
        if !pts.is_finite() {
            return Err(UkfError::NonFinite("propagated sigma points"));
        }
        let w = self.w;
        let mean = pts.center * w.wm0 + (pts.plus.column_sum() + pts.minus.column_sum()) * w.wi;
        let d0 = pts.center - mean;
        // The deviations overwrite the points: the set is not needed any more.
        subtract_from_columns(&mut pts.plus, &mean);
        subtract_from_columns(&mut pts.minus, &mean);
        let p = weighted_covariance(&d0, &pts.plus, &pts.minus, w, q);
        if !all_finite(p.as_slice()) {
            return Err(UkfError::NonFinite("predicted covariance"));
        }
        self.x = mean;
        self.p = p;
        Ok(())
    }

    /// Measurement update with z = h(x) + v, v ~ N(0, R). M may differ between calls, which allows
    /// sequential updates by sensor. On error the filter is left unchanged.
    pub fn update<const M: usize, H>(
        &mut self,
        z: &SVector<f64, M>,
        mut h: H,
        r: &SMatrix<f64, M, M>,
    ) -> Result<(), UkfError>
    where
        H: FnMut(&SVector<f64, N>) -> SVector<f64, M>,
    {
        if !all_finite(z.as_slice()) {
            return Err(UkfError::NonFinite("measurement"));
        }
        if !all_finite(r.as_slice()) {
            return Err(UkfError::NonFinite("measurement noise"));
        }
        let pts = self.sigma_points()?;
        let w = self.w;
        let z0 = h(&pts.center);
        let mut zp = SMatrix::<f64, M, N>::zeros();
        let mut zm = SMatrix::<f64, M, N>::zeros();
        for j in 0..N {
            let xp: SVector<f64, N> = pts.plus.column(j).into_owned();
            zp.set_column(j, &h(&xp));
            let xm: SVector<f64, N> = pts.minus.column(j).into_owned();
            zm.set_column(j, &h(&xm));
        }
        let z_hat = z0 * w.wm0 + (zp.column_sum() + zm.column_sum()) * w.wi;
        let dz0 = z0 - z_hat;
        let dx0 = pts.center - self.x;
        let (mut dxp, mut dxm) = (pts.plus, pts.minus);
        subtract_from_columns(&mut zp, &z_hat);
        subtract_from_columns(&mut zm, &z_hat);
        subtract_from_columns(&mut dxp, &self.x);
        subtract_from_columns(&mut dxm, &self.x);
        let mut s = dz0 * dz0.transpose() * w.wc0;
        s += (zp * zp.transpose() + zm * zm.transpose()) * w.wi;
        s += r;
        let mut pxz = dx0 * dz0.transpose() * w.wc0;
        pxz += (dxp * zp.transpose() + dxm * zm.transpose()) * w.wi;
        // K = Pxz S^-1, from S K^T = Pxz^T.
        let chol = robust_cholesky(&s, "innovation")?;
        let kt = cholesky_solve(&chol, &pxz.transpose());
        let k = kt.transpose();
        let x = self.x + k * (z - z_hat);
        self.accept_update(x, downdated(&self.p, &pxz, &kt))
    }

    /// Takes an updated state and its covariance, already re-symmetrised by [`downdated`]
    /// (rounding leaves `P - Pxz K^T` slightly asymmetric), refuses non-finite results, and
    /// keeps them.
    fn accept_update(&mut self, x: SVector<f64, N>, p: SMatrix<f64, N, N>) -> Result<(), UkfError> {
        if !(all_finite(x.as_slice()) && all_finite(p.as_slice())) {
            return Err(UkfError::NonFinite("updated state"));
        }
        self.x = x;
        self.p = p;
        Ok(())
    }

    /// Measurement update for a linear model z = H x + v. The unscented transform is exact for
    /// linear maps (z_hat = H x, S = H P H^T + R, Pxz = P H^T for any sigma-point set with the
    /// right first two moments; the centre deviation is zero, so beta drops out), so this is
    /// [`Ukf::update`] with `h = |x| H x`, without evaluating 2N+1 points. The estimators'
    /// measurements are all selections of state rows and use it to stay within their time budget.
    pub fn update_linear<const M: usize>(
        &mut self,
        z: &SVector<f64, M>,
        h: &SMatrix<f64, M, N>,
        r: &SMatrix<f64, M, M>,
    ) -> Result<(), UkfError> {
        if !all_finite(z.as_slice()) {
            return Err(UkfError::NonFinite("measurement"));
        }
        if !(all_finite(r.as_slice()) && all_finite(h.as_slice())) {
            return Err(UkfError::NonFinite("measurement model"));
        }
        let pxz = self.p * h.transpose();
        let s = h * pxz + r;
        let chol = robust_cholesky(&s, "innovation")?;
        let kt = cholesky_solve(&chol, &pxz.transpose());
        let x = self.x + kt.transpose() * (z - h * self.x);
        self.accept_update(x, downdated(&self.p, &pxz, &kt))
    }

    /// [`Ukf::update_linear`] with `h = selection(offset)` (z measures state rows
    /// `offset..offset + M` directly), with bit-identical results: the products with the 0/1
    /// matrix are replaced by the entries they select (see `selected_sum`), which saves the
    /// N x N x M product P H^T. The rows must lie inside the state.
    pub fn update_rows<const M: usize>(
        &mut self,
        z: &SVector<f64, M>,
        offset: usize,
        r: &SMatrix<f64, M, M>,
    ) -> Result<(), UkfError> {
        #[cfg(target_arch = "x86_64")]
        if simd::has_avx2() {
            // SAFETY: the processor has AVX2.
            return unsafe { self.update_rows_avx2(z, offset, r) };
        }
        self.update_rows_portable(z, offset, r)
    }

    #[inline(always)]
    fn update_rows_portable<const M: usize>(
        &mut self,
        z: &SVector<f64, M>,
        offset: usize,
        r: &SMatrix<f64, M, M>,
    ) -> Result<(), UkfError> {
        if offset + M > N {
            return Err(UkfError::InvalidParameter {
                name: "update_rows.offset",
                value: offset as f64,
                reason: "measured rows must lie inside the state",
            });
        }
        if !all_finite(z.as_slice()) {
            return Err(UkfError::NonFinite("measurement"));
        }
        if !all_finite(r.as_slice()) {
            return Err(UkfError::NonFinite("measurement model"));
        }
        // The zero-product shortcut needs a finite P (0 * inf is NaN); every constructor and
        // update keeps it finite, this only guards the invariant.
        if !all_finite(self.p.as_slice()) {
            return self.update_linear(z, &selection(offset), r);
        }
        // pxz = P H^T: column j is column offset + j of P.
        let mut pxz = SMatrix::<f64, N, M>::zeros();
        for (j, out) in pxz.data.0.iter_mut().enumerate() {
            for (i, (o, &v)) in out.iter_mut().zip(&self.p.data.0[offset + j]).enumerate() {
                *o = if v != 0.0 {
                    v
                } else {
                    selected_sum(v, self.p.row(i).iter().copied())
                };
            }
        }
        // s = H pxz + r: row a of H pxz is row offset + a of pxz.
        let mut s = SMatrix::<f64, M, M>::zeros();
        for b in 0..M {
            for a in 0..M {
                let hp = selected_sum(pxz[(offset + a, b)], pxz.column(b).iter().copied());
                s[(a, b)] = hp + r[(a, b)];
            }
        }
        let chol = robust_cholesky(&s, "innovation")?;
        let kt = cholesky_solve(&chol, &pxz.transpose());
        let mut hx = SVector::<f64, M>::zeros();
        for a in 0..M {
            hx[a] = selected_sum(self.x[offset + a], self.x.iter().copied());
        }
        let x = self.x + kt.transpose() * (z - hx);
        self.accept_update(x, downdated(&self.p, &pxz, &kt))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Matrix4, SMatrix, Vector2, Vector4};
    use tandemlift_env::rng::Rng;

    /// A constant-velocity 2D model with position measurements: the UKF is exact for linear
    /// models, so it must reproduce the Kalman filter's mean and covariance.
    #[test]
    fn matches_kalman_filter_on_linear_system() {
        let dt = 0.1;
        let f = Matrix4::new(
            1.0, 0.0, dt, 0.0, //
            0.0, 1.0, 0.0, dt, //
            0.0, 0.0, 1.0, 0.0, //
            0.0, 0.0, 0.0, 1.0,
        );
        let h = SMatrix::<f64, 2, 4>::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0);
        let q = Matrix4::from_diagonal(&Vector4::new(1e-4, 2e-4, 1e-2, 3e-2));
        let r = Matrix2::new(0.04, 0.01, 0.01, 0.09);
        let x0 = Vector4::new(0.5, -1.0, 0.2, 0.0);
        let p0 = Matrix4::from_diagonal(&Vector4::new(1.0, 2.0, 0.5, 0.7));
        for params in [
            UkfParams::default(),
            UkfParams {
                alpha: 0.3,
                beta: 2.0,
                kappa: 1.0,
            },
        ] {
            let mut ukf = Ukf::new(x0, p0, params).unwrap();
            let (mut xk, mut pk) = (x0, p0);
            let mut rng = Rng::new(1, 0);
            let mut truth = Vector4::new(0.0, 0.0, 1.0, -0.5);
            for _ in 0..500 {
                truth = f * truth;
                let z = h * truth + Vector2::new(0.2 * rng.normal(), 0.3 * rng.normal());
                ukf.predict(|x| f * x, &q).unwrap();
                ukf.update(&z, |x| h * x, &r).unwrap();
                xk = f * xk;
                pk = f * pk * f.transpose() + q;
                let s = h * pk * h.transpose() + r;
                let k = pk * h.transpose() * s.try_inverse().unwrap();
                xk += k * (z - h * xk);
                pk = (Matrix4::identity() - k * h) * pk;
                assert!(
                    (ukf.state() - xk).amax() < 1e-9,
                    "mean {}",
                    ukf.state() - xk
                );
                assert!((ukf.covariance() - pk).amax() < 1e-9, "cov");
            }
        }
    }

    #[test]
    fn linear_update_equals_unscented_update() {
        let a = Matrix4::new(
            2.0, 0.0, 0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.1, 0.2, 3.0, 0.0, 0.0, 0.3, 0.4, 1.5,
        );
        let x = Vector4::new(0.3, -0.2, 1.0, 2.0);
        let h = selection::<2, 4>(1);
        assert_eq!(h * x, Vector2::new(-0.2, 1.0));
        let r = Matrix2::new(0.5, 0.1, 0.1, 0.3);
        let z = Vector2::new(0.1, 1.4);
        for params in [
            UkfParams::default(),
            UkfParams {
                alpha: 0.1,
                beta: 2.0,
                kappa: 0.0,
            },
        ] {
            let mut u1 = Ukf::new(x, a * a.transpose(), params).unwrap();
            let mut u2 = u1.clone();
            u1.update(&z, |x| h * x, &r).unwrap();
            u2.update_linear(&z, &h, &r).unwrap();
            assert!((u1.state() - u2.state()).amax() < 1e-9);
            assert!((u1.covariance() - u2.covariance()).amax() < 1e-9);
        }
    }

    #[test]
    fn sigma_points_reproduce_mean_and_covariance() {
        let x = Vector4::new(1.0, 2.0, 3.0, 4.0);
        let a = Matrix4::new(
            2.0, 0.0, 0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.1, 0.2, 3.0, 0.0, 0.0, 0.3, 0.4, 1.5,
        );
        let p = a * a.transpose();
        let mut ukf = Ukf::new(x, p, UkfParams::default()).unwrap();
        // An identity prediction with no noise must leave mean and covariance unchanged.
        ukf.predict(|x| *x, &Matrix4::zeros()).unwrap();
        assert!((ukf.state() - x).amax() < 1e-12);
        assert!((ukf.covariance() - p).amax() < 1e-12);
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        let x = Vector2::new(0.0, 0.0);
        assert!(matches!(
            Ukf::new(x, -Matrix2::identity(), UkfParams::default()),
            Err(UkfError::NotPositiveDefinite { .. })
        ));
        assert!(matches!(
            Ukf::new(
                x,
                Matrix2::identity(),
                UkfParams {
                    alpha: 0.0,
                    ..Default::default()
                }
            ),
            Err(UkfError::InvalidParameter { name: "alpha", .. })
        ));
        let mut ukf = Ukf::new(x, Matrix2::identity(), UkfParams::default()).unwrap();
        let z = nalgebra::Vector1::new(f64::NAN);
        let r = nalgebra::Matrix1::new(1.0);
        assert!(matches!(
            ukf.update(&z, |x| nalgebra::Vector1::new(x[0]), &r),
            Err(UkfError::NonFinite(_))
        ));
        // A process that destroys the covariance: the filter reports it and keeps its old state.
        let before = ukf.clone();
        let err = ukf.predict(|_| Vector2::zeros(), &-Matrix2::identity());
        assert!(err.is_ok());
        assert!(matches!(
            ukf.sigma_points(),
            Err(UkfError::NotPositiveDefinite { .. })
        ));
        let mut ukf = before;
        assert!(matches!(
            ukf.predict(|x| x * f64::NAN, &Matrix2::zeros()),
            Err(UkfError::NonFinite(_))
        ));
        assert_eq!(ukf.state(), &x);
    }

    /// `update_rows` must reproduce `update_linear` with the selection matrix bit for bit,
    /// including the sign of exact zeros (covariances with decoupled, exactly-zero blocks and
    /// negative entries), for every offset.
    #[test]
    fn update_rows_is_bit_identical_to_update_linear() {
        let mut rng = Rng::new(7, 0);
        for trial in 0..40 {
            let a = SMatrix::<f64, 6, 6>::from_fn(|_, _| rng.normal());
            let mut p0 = a * a.transpose() + SMatrix::<f64, 6, 6>::identity();
            if trial % 2 == 0 {
                // Decouple rows 0..3 from 3..6: exact zeros, some of them negative zeros.
                for i in 0..3 {
                    for j in 3..6 {
                        let z = if (i + j) % 2 == 0 { -0.0 } else { 0.0 };
                        p0[(i, j)] = z;
                        p0[(j, i)] = z;
                    }
                }
            }
            let mut x0 = SVector::<f64, 6>::from_fn(|_, _| rng.normal());
            if trial % 4 == 0 {
                x0[1] = -0.0;
                x0[4] = 0.0;
            }
            let z = Vector2::new(rng.normal(), rng.normal());
            let r = Matrix2::new(0.3, 0.05, 0.05, 0.2);
            for offset in 0..=4 {
                let mut u1 = Ukf::new(x0, p0, UkfParams::default()).unwrap();
                let mut u2 = u1.clone();
                u1.update_linear(&z, &selection::<2, 6>(offset), &r)
                    .unwrap();
                u2.update_rows(&z, offset, &r).unwrap();
                let bits = |m: &[f64]| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(u1.state().as_slice()), bits(u2.state().as_slice()));
                assert_eq!(
                    bits(u1.covariance().as_slice()),
                    bits(u2.covariance().as_slice())
                );
            }
        }
        let mut u = Ukf::new(
            SVector::<f64, 3>::zeros(),
            SMatrix::identity(),
            UkfParams::default(),
        )
        .unwrap();
        let z = Vector2::new(1.0, 2.0);
        assert!(matches!(
            u.update_rows(&z, 2, &Matrix2::identity()),
            Err(UkfError::InvalidParameter { .. })
        ));
        assert!(matches!(
            u.update_rows(&Vector2::new(f64::NAN, 0.0), 0, &Matrix2::identity()),
            Err(UkfError::NonFinite("measurement"))
        ));
    }
}
