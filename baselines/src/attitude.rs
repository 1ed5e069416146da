//! Attitude helpers for USQUE (Crassidis & Markley 2003, "Unscented filtering for spacecraft
//! attitude estimation"), the error-quaternion parameterisation the paper's UAV UKFs use for
//! eps (sec. IV-B, eq 31: x = [p, v, F, eps, w]).
//!
//! Convention: quaternions map body to world (Hamilton, nalgebra's product). The error is taken in
//! the body frame, q = q_ref * dq, so that it lives in the same frame as the gyro's body rates;
//! Crassidis & Markley use the equivalent left error of their (JPL) convention.

use crate::ukf::{SigmaPoints, UkfError};
use nalgebra::{Quaternion, SVector, UnitQuaternion, Vector3};

/// Generalised Rodrigues parameters p = f q_v / (a + q_w) of an error quaternion
/// (Crassidis & Markley 2003, eq 32), and the inverse (their eq 33).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grp {
    a: f64,
    f: f64,
}

impl Default for Grp {
    /// a = 1, f = 2 (a + 1) = 4, the choice of Crassidis & Markley: then |p| is the rotation angle
    /// to first order, so attitude noise in radians carries over to p unchanged, and the chart is
    /// singular only at a full turn.
    fn default() -> Self {
        Self { a: 1.0, f: 4.0 }
    }
}

impl Grp {
    /// GRP with parameters a in [0, 1] and f > 0.
    pub fn new(a: f64, f: f64) -> Result<Self, UkfError> {
        if !(a.is_finite() && (0.0..=1.0).contains(&a)) {
            return Err(UkfError::InvalidParameter {
                name: "grp.a",
                value: a,
                reason: "must lie in [0, 1]",
            });
        }
        if !(f.is_finite() && f > 0.0) {
            return Err(UkfError::InvalidParameter {
                name: "grp.f",
                value: f,
                reason: "must be finite and positive",
            });
        }
        Ok(Self { a, f })
    }

    /// Error quaternion -> GRP vector, on the hemisphere q_w >= 0 (the shorter rotation).
    pub fn from_quaternion(&self, dq: &UnitQuaternion<f64>) -> Vector3<f64> {
        let (w, v) = if dq.w < 0.0 {
            (-dq.w, -dq.imag())
        } else {
            (dq.w, dq.imag())
        };
        v * (self.f / (self.a + w))
    }

    /// GRP vector -> error quaternion.
    pub fn to_quaternion(&self, p: &Vector3<f64>) -> UnitQuaternion<f64> {
        let (a, f) = (self.a, self.f);
        let n2 = p.norm_squared();
        let w = (-a * n2 + f * (f * f + (1.0 - a * a) * n2).sqrt()) / (f * f + n2);
        let v = p * ((a + w) / f);
        UnitQuaternion::new_normalize(Quaternion::new(w, v.x, v.y, v.z))
    }
}

/// q_ref^-1 * q: the body-frame rotation from the reference to `q`.
pub fn error_quaternion(
    q_ref: &UnitQuaternion<f64>,
    q: &UnitQuaternion<f64>,
) -> UnitQuaternion<f64> {
    q_ref.inverse() * q
}

/// Attitude after holding body rate `w` [rad/s] for `dt` \[s\]: q * exp(w dt / 2), exact for a
/// constant rate (the paper's attitude kinematics, forward in time).
pub fn integrate_body_rate(
    q: &UnitQuaternion<f64>,
    w: &Vector3<f64>,
    dt: f64,
) -> UnitQuaternion<f64> {
    q * UnitQuaternion::from_scaled_axis(w * dt)
}

/// Heading of the body x axis in the world x-y plane \[rad\] (theta of the payload frame).
pub fn yaw_of_x_axis(q: &UnitQuaternion<f64>) -> f64 {
    let x = q * Vector3::x();
    x.y.atan2(x.x)
}

/// The USQUE bookkeeping of one attitude inside a UKF state: the reference quaternion kept outside
/// the state, and where in the state its 3-parameter error sits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UsqueAttitude<const N: usize> {
    reference: UnitQuaternion<f64>,
    offset: usize,
    grp: Grp,
}

impl<const N: usize> UsqueAttitude<N> {
    /// The error occupies state rows `offset..offset + 3` of the N-state.
    pub fn new(reference: UnitQuaternion<f64>, offset: usize, grp: Grp) -> Result<Self, UkfError> {
        if offset + 3 > N {
            return Err(UkfError::InvalidParameter {
                name: "usque.offset",
                value: offset as f64,
                reason: "attitude error rows must fit in the state",
            });
        }
        if !reference.coords.iter().all(|v| v.is_finite()) {
            return Err(UkfError::NonFinite("reference quaternion"));
        }
        Ok(Self {
            reference,
            offset,
            grp,
        })
    }

    /// The reference quaternion.
    pub fn reference(&self) -> &UnitQuaternion<f64> {
        &self.reference
    }

    /// Row of the first error component in the state.
    pub fn offset(&self) -> usize {
        self.offset
    }

    fn error_of(&self, x: &SVector<f64, N>) -> Vector3<f64> {
        // In range: `new` checked offset + 3 <= N.
        Vector3::new(x[self.offset], x[self.offset + 1], x[self.offset + 2])
    }

    fn set_error(&self, x: &mut SVector<f64, N>, e: &Vector3<f64>) {
        x[self.offset] = e.x;
        x[self.offset + 1] = e.y;
        x[self.offset + 2] = e.z;
    }

    /// The attitude a state stands for: q_ref * dq(eps).
    pub fn attitude_of(&self, x: &SVector<f64, N>) -> UnitQuaternion<f64> {
        self.reference * self.grp.to_quaternion(&self.error_of(x))
    }

    /// [`UsqueAttitude::attitude_of`] of each of `points` (states as their N entries), step by
    /// step across the points: each step's square roots and divisions for all of them in one
    /// loop, which the compiler turns into vector instructions. The operations per point are
    /// those of `attitude_of`, in its order: nalgebra's `norm_squared` of a 3-vector is
    /// `0 + ((x^2 + y^2) + z^2)`, of a quaternion (coordinates i, j, k, w)
    /// `0 + ((i^2 + k^2) + (j^2 + w^2))`, and `new_normalize` divides each coordinate by the
    /// square root of that.
    pub fn attitudes_of(&self, points: &[[f64; N]; N]) -> [UnitQuaternion<f64>; N] {
        let (a, f, o) = (self.grp.a, self.grp.f, self.offset);
        let p: [[f64; 3]; N] =
            std::array::from_fn(|j| [points[j][o], points[j][o + 1], points[j][o + 2]]);
        let n2: [f64; N] = std::array::from_fn(|j| {
            let [x, y, z] = p[j];
            0.0 + ((x * x + y * y) + z * z)
        });
        let root: [f64; N] = std::array::from_fn(|j| (f * f + (1.0 - a * a) * n2[j]).sqrt());
        let w: [f64; N] = std::array::from_fn(|j| (-a * n2[j] + f * root[j]) / (f * f + n2[j]));
        let scale: [f64; N] = std::array::from_fn(|j| (a + w[j]) / f);
        let v: [[f64; 3]; N] = std::array::from_fn(|j| p[j].map(|c| c * scale[j]));
        let norm: [f64; N] = std::array::from_fn(|j| {
            let [i, jj, k] = v[j];
            (0.0 + ((i * i + k * k) + (jj * jj + w[j] * w[j]))).sqrt()
        });
        std::array::from_fn(|j| {
            let [i, jj, k] = v[j];
            let n = norm[j];
            let dq = Quaternion::new(w[j] / n, i / n, jj / n, k / n);
            self.reference * UnitQuaternion::new_unchecked(dq)
        })
    }

    /// The measured error eps^m of a measured attitude relative to the reference (eq 32's eps^m).
    pub fn measured_error(&self, q_meas: &UnitQuaternion<f64>) -> Vector3<f64> {
        self.grp
            .from_quaternion(&error_quaternion(&self.reference, q_meas))
    }

    /// USQUE propagation of a sigma-point set: every point is turned into a quaternion,
    /// `f(x, q) -> (x', q')` propagates it (the attitude rows of `x'` are ignored), the propagated
    /// centre's quaternion becomes the new reference, and every point's attitude rows are set to
    /// its error relative to that reference. Call inside [`crate::ukf::Ukf::predict_sigma`].
    pub fn propagate<F>(&mut self, pts: &mut SigmaPoints<N>, mut f: F)
    where
        F: FnMut(&SVector<f64, N>, &UnitQuaternion<f64>) -> (SVector<f64, N>, UnitQuaternion<f64>),
    {
        let q0 = self.attitude_of(pts.center());
        let (mut x0, q0_next) = f(pts.center(), &q0);
        self.set_error(&mut x0, &Vector3::zeros());
        *pts.center_mut() = x0;
        let old = *self;
        let new_ref = q0_next;
        for points in pts.offsets_mut() {
            // Three passes rather than one pass of three steps: each step of a point is a chain
            // of square roots, divisions or a sincos that needs nothing but that point, and in a
            // pass of one step the processor overlaps neighbouring points' chains. Every point's
            // arithmetic, and the order of the calls to `f`, are those of a single pass.
            let attitudes = old.attitudes_of(points);
            let mut next = [UnitQuaternion::identity(); N];
            for ((point, q), q_next) in points.iter_mut().zip(&attitudes).zip(&mut next) {
                let (xn, qn) = f(&SVector::from(*point), q);
                *point = xn.data.0[0];
                *q_next = qn;
            }
            for (point, qn) in points.iter_mut().zip(&next) {
                let e = old.grp.from_quaternion(&error_quaternion(&new_ref, qn));
                point[old.offset..old.offset + 3].copy_from_slice(e.as_slice());
            }
        }
        self.reference = new_ref;
    }

    /// USQUE reset: folds the state's attitude error into the reference and zeroes it. The
    /// covariance is left as is (it is unchanged to first order).
    pub fn fold(&mut self, x: &mut SVector<f64, N>) {
        let q = self.attitude_of(x);
        self.reference = q;
        self.set_error(x, &Vector3::zeros());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ukf::{Ukf, UkfParams};
    use nalgebra::{SMatrix, SVector, Vector6};
    use tandemlift_env::rng::Rng;

    /// The batched attitudes are `attitude_of`'s bits, point by point, for GRPs other than the
    /// default too, and for a zero error.
    #[test]
    fn attitudes_of_is_attitude_of_bit_for_bit() {
        let mut rng = Rng::new(3, 0);
        for (a, f) in [(1.0, 4.0), (0.0, 1.0), (0.5, 2.5)] {
            let reference = UnitQuaternion::from_scaled_axis(rng.normal3(1.0));
            let att = UsqueAttitude::<6>::new(reference, 2, Grp::new(a, f).unwrap()).unwrap();
            let mut points = [[0.0; 6]; 6];
            for (j, p) in points.iter_mut().enumerate().skip(1) {
                for v in p.iter_mut() {
                    *v = rng.normal() * 10f64.powi(j as i32 - 3);
                }
            }
            let batched = att.attitudes_of(&points);
            for (p, q) in points.iter().zip(&batched) {
                let one = att.attitude_of(&SVector::from(*p));
                assert_eq!(
                    one.coords.map(f64::to_bits),
                    q.coords.map(f64::to_bits),
                    "{p:?}"
                );
            }
        }
    }

    #[test]
    fn grp_round_trip_and_small_angle() {
        let g = Grp::default();
        let axis = Vector3::new(0.3, -0.5, 0.8).normalize();
        for angle in [1e-6, 0.01, 0.5, 2.0, 3.0] {
            let dq = UnitQuaternion::from_scaled_axis(axis * angle);
            let p = g.from_quaternion(&dq);
            assert!(g.to_quaternion(&p).angle_to(&dq) < 1e-12);
            // |p| = 4 tan(angle / 4) for a = 1, f = 4.
            assert!((p.norm() - 4.0 * (angle / 4.0).tan()).abs() < 1e-12);
            // -dq is the same rotation and maps to the same parameters.
            let neg = UnitQuaternion::new_unchecked(-dq.into_inner());
            assert!((g.from_quaternion(&neg) - p).norm() < 1e-12);
        }
        let gibbs = Grp::new(0.0, 1.0).unwrap();
        let dq = UnitQuaternion::from_scaled_axis(axis * 0.7);
        let p = gibbs.from_quaternion(&dq);
        assert!((p.norm() - (0.35f64).tan()).abs() < 1e-12);
        assert!(gibbs.to_quaternion(&p).angle_to(&dq) < 1e-12);
        assert!(Grp::new(1.5, 4.0).is_err());
        assert!(Grp::new(1.0, -1.0).is_err());
    }

    #[test]
    fn yaw_and_rate_integration() {
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.4);
        assert!((yaw_of_x_axis(&q) - 0.4).abs() < 1e-12);
        let q2 = integrate_body_rate(&q, &Vector3::new(0.0, 0.0, 0.5), 2.0);
        assert!((yaw_of_x_axis(&q2) - 1.4).abs() < 1e-12);
    }

    #[test]
    fn usque_offset_must_fit() {
        assert!(UsqueAttitude::<6>::new(UnitQuaternion::identity(), 4, Grp::default()).is_err());
        assert!(UsqueAttitude::<6>::new(UnitQuaternion::identity(), 3, Grp::default()).is_ok());
    }

    /// State [eps, w] (6), body rate constant, measurement: noisy attitude quaternions. The filter
    /// must lock on to the true attitude and rate of a body spinning at a constant rate.
    #[test]
    fn usque_tracks_constant_rate_rotation() {
        let dt = 0.01;
        let w_true = Vector3::new(0.4, -0.2, 0.9);
        let mut q_true = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.0);
        let meas_std = 0.02;
        let mut rng = Rng::new(5, 1);
        // Start 0.3 rad off and with zero rate.
        let q0 = q_true * UnitQuaternion::from_scaled_axis(Vector3::new(0.2, -0.2, 0.1));
        let mut att = UsqueAttitude::<6>::new(q0, 0, Grp::default()).unwrap();
        let p0 = SMatrix::<f64, 6, 6>::from_diagonal(&Vector6::new(0.1, 0.1, 0.1, 1.0, 1.0, 1.0));
        let mut ukf = Ukf::new(SVector::<f64, 6>::zeros(), p0, UkfParams::default()).unwrap();
        let q =
            SMatrix::<f64, 6, 6>::from_diagonal(&Vector6::new(1e-7, 1e-7, 1e-7, 1e-6, 1e-6, 1e-6));
        let r = SMatrix::<f64, 3, 3>::identity() * meas_std * meas_std;
        let mut worst_late_angle: f64 = 0.0;
        let mut worst_late_rate: f64 = 0.0;
        for k in 0..1000 {
            q_true = integrate_body_rate(&q_true, &w_true, dt);
            ukf.predict_sigma(
                |pts| {
                    att.propagate(pts, |x, q| {
                        let w = Vector3::new(x[3], x[4], x[5]);
                        (*x, integrate_body_rate(q, &w, dt))
                    })
                },
                &q,
            )
            .unwrap();
            let q_meas = q_true * UnitQuaternion::from_scaled_axis(rng.normal3(meas_std));
            let z = att.measured_error(&q_meas);
            ukf.update(&z, |x| Vector3::new(x[0], x[1], x[2]), &r)
                .unwrap();
            att.fold(ukf.state_mut());
            if k >= 500 {
                let s = ukf.state();
                let w_est = Vector3::new(s[3], s[4], s[5]);
                worst_late_angle = worst_late_angle.max(att.reference().angle_to(&q_true));
                worst_late_rate = worst_late_rate.max((w_est - w_true).norm());
            }
        }
        // Below the single-measurement noise (0.02 rad per axis, ~0.035 rad in norm).
        assert!(worst_late_angle < 0.02, "angle error {worst_late_angle}");
        assert!(worst_late_rate < 0.05, "rate error {worst_late_rate}");
    }
}
