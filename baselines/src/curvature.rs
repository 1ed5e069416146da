//! Radius of curvature of the follower's own recent horizontal path (sec. V-B, used by eqs 50-51).
//!
//! The paper says only that rho is "obtained based on the latest trajectory approximated by a
//! polynomial". The follower has no reference, so it fits its own recent positions: a least-squares
//! polynomial `x(tau), y(tau)` in time (degree 2 or 3) over a sliding window of the last N samples,
//! then evaluates the signed curvature `kappa = (x' y'' - y' x'') / |v|^3` at the middle of the
//! window. The middle, not the newest sample, because a low-degree fit's derivatives are far more
//! accurate there (a quadratic over a quarter turn is ~2 % off at the end and ~0.1 % at the middle);
//! the price is a lag of half the window span, small against how slowly a planned path's curvature
//! changes.
//! Samples live in a fixed-capacity ring buffer allocated once, so an update never allocates.

use crate::check::{fields, InvalidParameter};
use nalgebra::{Matrix4, Vector2, Vector4};

/// Errors of the curvature estimator.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CurvatureError {
    #[error("curvature parameter `{name}` = {value} is invalid: {reason}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    #[error("curvature sample is not finite: {0}")]
    NonFinite(&'static str),
}

impl InvalidParameter for CurvatureError {
    fn invalid(name: &'static str, value: f64, reason: &'static str) -> Self {
        Self::InvalidParameter {
            name,
            value,
            reason,
        }
    }
}

/// Settings of [`CurvatureEstimator`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CurvatureConfig {
    /// Number of samples in the fitting window (at least degree + 2).
    pub window: usize,
    /// Polynomial degree, 2 or 3.
    pub degree: usize,
    /// Samples closer in time than this to the previous kept one are skipped \[s\], so that a fast
    /// control loop does not shrink the window's time span (which would amplify noise in x'').
    pub min_spacing: f64,
    /// Below this fitted speed the curvature is undefined and reported as 0 [m/s].
    pub min_speed: f64,
    /// Cap on |rho| for straight paths \[m\].
    pub rho_max: f64,
}

impl Default for CurvatureConfig {
    fn default() -> Self {
        Self {
            window: 25,
            degree: 2,
            min_spacing: 0.02,
            min_speed: 0.05,
            rho_max: 1.0e3,
        }
    }
}

impl CurvatureConfig {
    /// Checks every field; the error names the offending one.
    pub fn validate(&self) -> Result<(), CurvatureError> {
        let bad = |name, value, reason| Err(CurvatureError::invalid(name, value, reason));
        if !(2..=3).contains(&self.degree) {
            return bad("degree", self.degree as f64, "must be 2 or 3");
        }
        if self.window < self.degree + 2 {
            return bad("window", self.window as f64, "must be at least degree + 2");
        }
        CurvatureError::non_negative(fields!(self, min_spacing))?;
        CurvatureError::positive(fields!(self, min_speed, rho_max))
    }
}

/// The fitted path quantities at the middle of the window.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CurvatureEstimate {
    /// Signed curvature [1/m], positive when the path turns left (centre on the +y side of the
    /// direction of travel); 0 when undefined (too few samples or too slow).
    pub kappa: f64,
    /// Signed radius of curvature 1/kappa \[m\], |rho| capped at `rho_max` (a straight path gives
    /// `rho_max`, with the sign of kappa, positive for exactly 0).
    pub rho: f64,
    /// Fitted velocity at the middle of the window [m/s].
    pub velocity: Vector2<f64>,
    /// Fitted acceleration at the middle of the window [m/s^2].
    pub acceleration: Vector2<f64>,
    /// Whether the window was full enough and the speed above `min_speed`.
    pub valid: bool,
}

/// Sliding-window polynomial fit of the recent path, giving the curvature used by eqs 50-51.
#[derive(Debug, Clone)]
pub struct CurvatureEstimator {
    config: CurvatureConfig,
    t: Vec<f64>,
    p: Vec<Vector2<f64>>,
    /// Index where the next sample goes.
    head: usize,
    len: usize,
    last: CurvatureEstimate,
}

impl CurvatureEstimator {
    /// Allocates the ring buffer once.
    pub fn new(config: CurvatureConfig) -> Result<Self, CurvatureError> {
        config.validate()?;
        Ok(Self {
            config,
            t: vec![0.0; config.window],
            p: vec![Vector2::zeros(); config.window],
            head: 0,
            len: 0,
            last: CurvatureEstimate {
                rho: config.rho_max,
                ..CurvatureEstimate::default()
            },
        })
    }

    /// The configuration.
    pub fn config(&self) -> &CurvatureConfig {
        &self.config
    }

    /// Forgets every sample.
    pub fn reset(&mut self) {
        self.head = 0;
        self.len = 0;
        self.last = CurvatureEstimate {
            rho: self.config.rho_max,
            ..CurvatureEstimate::default()
        };
    }

    /// Number of samples currently in the window.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the window holds no sample.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The latest estimate (as returned by the last [`Self::push`]).
    pub fn estimate(&self) -> CurvatureEstimate {
        self.last
    }

    fn newest_index(&self) -> usize {
        (self.head + self.config.window - 1) % self.config.window
    }

    /// Adds the position at time `t` (skipped if closer than `min_spacing` to the last kept sample,
    /// and rejected unless time increases) and refits. Returns the estimate at the window's middle.
    pub fn push(
        &mut self,
        t: f64,
        position: Vector2<f64>,
    ) -> Result<CurvatureEstimate, CurvatureError> {
        if !t.is_finite() {
            return Err(CurvatureError::NonFinite("time"));
        }
        if !(position.x.is_finite() && position.y.is_finite()) {
            return Err(CurvatureError::NonFinite("position"));
        }
        if self.len > 0 {
            let t_last = self.t[self.newest_index()];
            if t <= t_last || t - t_last < self.config.min_spacing {
                return Ok(self.last);
            }
        }
        self.t[self.head] = t;
        self.p[self.head] = position;
        self.head = (self.head + 1) % self.config.window;
        self.len = (self.len + 1).min(self.config.window);
        self.last = self.fit();
        Ok(self.last)
    }

    fn fit(&self) -> CurvatureEstimate {
        let invalid = CurvatureEstimate {
            rho: self.config.rho_max,
            ..CurvatureEstimate::default()
        };
        let n_coef = self.config.degree + 1;
        if self.len < n_coef + 1 {
            return invalid;
        }
        let newest = self.newest_index();
        let oldest = (self.head + self.config.window - self.len) % self.config.window;
        let span = self.t[newest] - self.t[oldest];
        // Scaling time to [-1/2, 1/2] keeps the normal equations well conditioned for any span.
        let t0 = 0.5 * (self.t[newest] + self.t[oldest]);
        if span <= 0.0 {
            return invalid;
        }
        let mut ata = Matrix4::<f64>::zeros();
        let mut atx = Vector4::<f64>::zeros();
        let mut aty = Vector4::<f64>::zeros();
        for k in 0..self.len {
            let i = (oldest + k) % self.config.window;
            let s = (self.t[i] - t0) / span;
            let mut phi = Vector4::<f64>::zeros();
            let mut pw = 1.0;
            for c in 0..n_coef {
                phi[c] = pw;
                pw *= s;
            }
            ata += phi * phi.transpose();
            atx += phi * self.p[i].x;
            aty += phi * self.p[i].y;
        }
        // Unused higher coefficients get an identity block so the 4x4 system stays invertible.
        for c in n_coef..4 {
            ata[(c, c)] = 1.0;
        }
        let Some(chol) = ata.cholesky() else {
            return invalid;
        };
        let cx = chol.solve(&atx);
        let cy = chol.solve(&aty);
        // At s = 0 (the window's middle): d/ds = c1, d2/ds2 = 2 c2; chain rule with ds/dt = 1/span.
        let velocity = Vector2::new(cx[1], cy[1]) / span;
        let acceleration = Vector2::new(2.0 * cx[2], 2.0 * cy[2]) / (span * span);
        let speed = velocity.norm();
        if !(speed.is_finite() && acceleration.x.is_finite() && acceleration.y.is_finite()) {
            return invalid;
        }
        if speed < self.config.min_speed {
            return CurvatureEstimate {
                velocity,
                acceleration,
                ..invalid
            };
        }
        let kappa = (velocity.x * acceleration.y - velocity.y * acceleration.x) / speed.powi(3);
        let rho = if kappa.abs() * self.config.rho_max <= 1.0 {
            if kappa < 0.0 {
                -self.config.rho_max
            } else {
                self.config.rho_max
            }
        } else {
            1.0 / kappa
        };
        CurvatureEstimate {
            kappa,
            rho,
            velocity,
            acceleration,
            valid: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle_estimate(
        radius: f64,
        speed: f64,
        ccw: bool,
        cfg: CurvatureConfig,
    ) -> CurvatureEstimate {
        let mut est = CurvatureEstimator::new(cfg).unwrap();
        let w = speed / radius * if ccw { 1.0 } else { -1.0 };
        let mut out = CurvatureEstimate::default();
        for k in 0..400 {
            let t = 0.01 * k as f64;
            let p = Vector2::new(3.0 + radius * (w * t).cos(), -1.0 + radius * (w * t).sin());
            out = est.push(t, p).unwrap();
        }
        out
    }

    #[test]
    fn circle_gives_its_radius_within_one_percent() {
        for &(r, v) in &[(1.0, 0.5), (2.5, 1.0), (10.0, 2.0)] {
            for degree in [2, 3] {
                let cfg = CurvatureConfig {
                    degree,
                    ..CurvatureConfig::default()
                };
                let e = circle_estimate(r, v, true, cfg);
                assert!(e.valid);
                assert!(
                    (e.rho - r).abs() < 0.01 * r,
                    "R {r} deg {degree}: rho {}",
                    e.rho
                );
                let e = circle_estimate(r, v, false, cfg);
                assert!(
                    (e.rho + r).abs() < 0.01 * r,
                    "clockwise R {r}: rho {}",
                    e.rho
                );
                assert!((e.velocity.norm() - v).abs() < 0.01 * v);
            }
        }
    }

    #[test]
    fn straight_line_has_zero_curvature_and_capped_radius() {
        let mut est = CurvatureEstimator::new(CurvatureConfig::default()).unwrap();
        let mut e = CurvatureEstimate::default();
        for k in 0..200 {
            let t = 0.01 * k as f64;
            // Accelerating along a line: speed changes but direction does not.
            e = est
                .push(
                    t,
                    Vector2::new(1.0, 2.0) + Vector2::new(0.6, -0.8) * (0.3 * t + 0.2 * t * t),
                )
                .unwrap();
        }
        assert!(e.valid);
        assert!(e.kappa.abs() < 1e-6, "kappa {}", e.kappa);
        assert_eq!(e.rho.abs(), 1.0e3);
    }

    #[test]
    fn noisy_circle_stays_close() {
        // 1 mm position noise (mocap class) on a 2 m circle at 1 m/s; deterministic LCG noise.
        let cfg = CurvatureConfig {
            window: 50,
            ..CurvatureConfig::default()
        };
        let mut est = CurvatureEstimator::new(cfg).unwrap();
        let mut state: u64 = 12345;
        let mut noise = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2e-3 * 3f64.sqrt()
        };
        let (r, w) = (2.0, 0.5);
        let mut kappas = Vec::new();
        for k in 0..2000 {
            let t = 0.01 * k as f64;
            let p = Vector2::new(r * (w * t).cos() + noise(), r * (w * t).sin() + noise());
            let e = est.push(t, p).unwrap();
            if k > 200 {
                kappas.push(e.kappa);
            }
        }
        let mean = kappas.iter().sum::<f64>() / kappas.len() as f64;
        assert!((mean - 0.5).abs() < 0.05, "mean kappa {mean}");
        let worst = kappas.iter().map(|k| (k - 0.5).abs()).fold(0.0, f64::max);
        assert!(worst < 0.3, "worst kappa error {worst}");
    }

    #[test]
    fn stationary_or_short_history_is_invalid() {
        let mut est = CurvatureEstimator::new(CurvatureConfig::default()).unwrap();
        let e = est.push(0.0, Vector2::new(1.0, 1.0)).unwrap();
        assert!(!e.valid);
        for k in 1..100 {
            let e = est.push(0.01 * k as f64, Vector2::new(1.0, 1.0)).unwrap();
            assert!(!e.valid);
            assert_eq!(e.kappa, 0.0);
        }
    }

    #[test]
    fn ring_buffer_skips_close_and_backward_samples() {
        let mut est = CurvatureEstimator::new(CurvatureConfig::default()).unwrap();
        est.push(0.0, Vector2::zeros()).unwrap();
        est.push(0.005, Vector2::zeros()).unwrap();
        est.push(-1.0, Vector2::zeros()).unwrap();
        assert_eq!(est.len(), 1);
        for k in 1..100 {
            est.push(0.02 * k as f64, Vector2::zeros()).unwrap();
        }
        assert_eq!(est.len(), 25);
    }

    #[test]
    fn bad_config_and_input_are_rejected() {
        let bad = CurvatureConfig {
            degree: 4,
            ..CurvatureConfig::default()
        };
        assert!(matches!(
            CurvatureEstimator::new(bad),
            Err(CurvatureError::InvalidParameter { name: "degree", .. })
        ));
        let bad = CurvatureConfig {
            window: 3,
            ..CurvatureConfig::default()
        };
        assert!(CurvatureEstimator::new(bad).is_err());
        let bad = CurvatureConfig {
            rho_max: f64::NAN,
            ..CurvatureConfig::default()
        };
        assert!(CurvatureEstimator::new(bad).is_err());
        let mut est = CurvatureEstimator::new(CurvatureConfig::default()).unwrap();
        assert!(est.push(0.0, Vector2::new(f64::NAN, 0.0)).is_err());
        assert!(est.push(f64::INFINITY, Vector2::zeros()).is_err());
    }
}
