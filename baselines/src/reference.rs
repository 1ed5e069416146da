//! The reference for point c2 (eqs 4-5): position and its derivatives, and the unicycle quantities
//! theta_r, v_r, w_r, w_r' the leader's kinematic controller needs (eq 44).

use nalgebra::Vector2;

/// One sample of a reference trajectory of c2 in the horizontal plane (z_r is constant).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RefSample {
    pub t: f64,
    /// Position p_r \[m\].
    pub p: Vector2<f64>,
    /// Velocity [m/s].
    pub v: Vector2<f64>,
    /// Acceleration [m/s^2].
    pub a: Vector2<f64>,
    /// Jerk [m/s^3].
    pub j: Vector2<f64>,
    /// Snap [m/s^4].
    pub s: Vector2<f64>,
    /// theta_r = atan2(y_r', x_r') (eq 5), held at its last value while the speed is near zero.
    pub theta: f64,
    /// v_r = |p_r'| [m/s].
    pub v_r: f64,
    /// w_r = theta_r' [rad/s].
    pub w_r: f64,
    /// w_r' = theta_r'' [rad/s^2].
    pub w_r_dot: f64,
}

/// Anything that gives c2's reference at a time.
pub trait Reference: Send + Sync {
    /// The sample at time `t` \[s\]; past the end it holds the final point at rest.
    fn sample(&self, t: f64) -> RefSample;
    /// Time at which the reference ends \[s\].
    fn duration(&self) -> f64;
}
