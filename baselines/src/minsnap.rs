//! Minimum-snap trajectory of c2 through planar waypoints (paper sec. VII-B, eqs 73-74).
//!
//! Each axis (x, y) is a piecewise polynomial of degree N = 7 (eq 73), one piece per segment between
//! consecutive waypoints, minimising the snap integral J of eq 74 subject to:
//!
//! - **waypoints**: every piece starts and ends on its waypoints (position continuity included);
//! - **continuity**: velocity, acceleration, jerk and snap (derivatives 1-4) continuous at every
//!   interior waypoint;
//! - **boundary conditions**: at rest at both ends, i.e. velocity, acceleration and jerk zero at the
//!   first and at the last waypoint. Snap and higher are left free there (fixing them as well would
//!   over-constrain a degree-7 piece that is bounded by rest conditions at a single end).
//!
//! The paper hands the QP to a solver; here it is solved in closed form. The constraints are linear
//! equalities and the cost is a positive-definite quadratic on their null space, so the optimum is
//! the solution of one KKT system `[H A^T; A 0] [c; l] = [0; b]`, solved by dense LU (both axes share
//! the matrix and are solved as two right-hand sides). Derivatives 5 and 6 are left free at interior
//! waypoints; the Euler-Lagrange conditions of the optimum make them continuous as well (the optimum
//! is a C^6 septic spline), which the tests check as a certificate of optimality.
//!
//! Numerics: each piece is stored in its normalised time u = (t - t_{i-1}) / T_i in [0, 1], and the
//! segment times are divided by their mean before building the KKT matrix, so the matrix entries stay
//! O(1) for segment times of any magnitude.

use crate::reference::{RefSample, Reference};
use nalgebra::{DMatrix, Vector2};
use thiserror::Error;

/// Polynomial degree N of eq 73.
pub const DEGREE: usize = 7;
/// Coefficients per piece and axis.
const NC: usize = DEGREE + 1;
/// Interior-waypoint continuity is imposed on derivatives 1..=CONTINUITY (snap).
const CONTINUITY: usize = 4;
/// Derivatives 1..=REST_ORDER vanish at both ends (at rest: velocity, acceleration, jerk).
const REST_ORDER: usize = 3;
/// Speeds below this fraction of the trajectory's speed scale count as "at rest" for the heading.
const REST_SPEED_FRACTION: f64 = 1e-9;
/// Samples per segment used by [`MinSnap::with_speed`] to find the peak speed.
const PEAK_SAMPLES_PER_SEGMENT: usize = 256;

/// Most pieces (segments between waypoints) of one trajectory. The KKT system of eq 74 is dense,
/// about 16 rows a piece, and its full-pivot LU costs the cube of that: measured on this
/// project's 2-core machines (`cargo run --release -p tandemlift-baselines --example
/// minsnap_pieces`), 16 pieces solve in about 5 ms and 64 in about 0.3 s (0.3-1.7 s as the
/// machine is loaded); twice the pieces cost about eight times as long. Sixty-four keep every
/// construction (a retimed reference solves twice, an episode's reset once more) within seconds and
/// the matrix at about 8 MB; a longer flight is a sequence of references (a switch, a replan).
pub const MAX_PIECES: usize = 64;

/// Why a minimum-snap trajectory cannot be built.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum MinSnapError {
    /// A trajectory needs a start and an end.
    #[error("minimum snap needs at least 2 waypoints, got {0}")]
    TooFewWaypoints(usize),
    /// More pieces than [`MAX_PIECES`]: the dense KKT system would take too long to solve.
    #[error("{0} waypoints make {pieces} minimum-snap pieces, more than the bound of {MAX_PIECES} (the closed-form solve is a dense system of about (16 pieces)^2 entries)", pieces = .0 - 1)]
    TooManyWaypoints(usize),
    /// One segment time per pair of consecutive waypoints.
    #[error("{waypoints} waypoints need {} segment times, got {times}", waypoints - 1)]
    LengthMismatch { waypoints: usize, times: usize },
    /// A segment time that is NaN, infinite, zero or negative.
    #[error("segment time {index} = {value}: must be finite and > 0")]
    InvalidTime { index: usize, value: f64 },
    /// A waypoint with a NaN or infinite coordinate.
    #[error("waypoint {index} = ({x}, {y}): coordinates must be finite")]
    NonFiniteWaypoint { index: usize, x: f64, y: f64 },
    /// A speed for [`MinSnap::with_speed`] that is NaN, infinite, zero or negative.
    #[error("speed v_max = {0}: must be finite and > 0")]
    InvalidSpeed(f64),
    /// [`MinSnap::with_speed`] cannot give a zero-length segment a duration from its length.
    #[error("waypoints {index} and {} coincide: a segment time cannot be derived from a zero distance", index + 1)]
    ZeroLengthSegment { index: usize },
    /// The KKT system could not be solved accurately (extreme segment-time ratios).
    #[error("the minimum-snap KKT system is singular or too ill-conditioned (relative residual {residual:e})")]
    Singular { residual: f64 },
    /// A start velocity, acceleration or jerk for [`MinSnap::with_start`] that is not finite.
    #[error("start {0} must be finite")]
    NonFiniteStart(&'static str),
}

/// j (j-1) ... (j-k+1): the factor of u^(j-k) in the k-th derivative of u^j.
fn falling(j: usize, k: usize) -> f64 {
    if k > j {
        return 0.0;
    }
    ((j - k + 1)..=j).map(|v| v as f64).product()
}

/// `FALLING[j][k]` is [`falling`]`(j, k)`, for the rows sampled every control period. The
/// products are integers below 2^53 (at most 7! = 5040), exact in either form.
const FALLING: [[f64; NC]; NC] = {
    let mut t = [[0.0; NC]; NC];
    let mut j = 0;
    while j < NC {
        let mut k = 0;
        while k <= j {
            let mut p: u64 = 1;
            let mut v = j - k + 1;
            while v <= j {
                p *= v as u64;
                v += 1;
            }
            t[j][k] = p as f64;
            k += 1;
        }
        j += 1;
    }
    t
};

/// Row of the k-th u-derivative of the monomials [1, u, ..., u^7] at u.
fn monomial_derivs(k: usize, u: f64) -> [f64; NC] {
    monomial_derivs_of(k, &powers(u))
}

/// u^0, ..., u^7, each the `u.powi(n)` the derivative rows multiply by: computed once, they serve
/// every derivative order of one sample.
fn powers(u: f64) -> [f64; NC] {
    std::array::from_fn(|n| u.powi(n as i32))
}

/// [`monomial_derivs`] from the powers of u.
fn monomial_derivs_of(k: usize, pw: &[f64; NC]) -> [f64; NC] {
    let mut row = [0.0; NC];
    for (j, r) in row.iter_mut().enumerate().skip(k) {
        *r = FALLING[j][k] * pw[j - k];
    }
    row
}

/// Snap Hessian of one piece in normalised time: Q_jl = int_0^1 (u^j)''''(u^l)'''' du.
fn snap_hessian() -> [[f64; NC]; NC] {
    let mut q = [[0.0; NC]; NC];
    for (j, row) in q.iter_mut().enumerate().skip(4) {
        for (l, v) in row.iter_mut().enumerate().skip(4) {
            *v = falling(j, 4) * falling(l, 4) / ((j + l - 7) as f64);
        }
    }
    q
}

fn check_waypoints(waypoints: &[Vector2<f64>]) -> Result<(), MinSnapError> {
    if waypoints.len() < 2 {
        return Err(MinSnapError::TooFewWaypoints(waypoints.len()));
    }
    if waypoints.len() > MAX_PIECES + 1 {
        return Err(MinSnapError::TooManyWaypoints(waypoints.len()));
    }
    for (index, w) in waypoints.iter().enumerate() {
        if !(w.x.is_finite() && w.y.is_finite()) {
            return Err(MinSnapError::NonFiniteWaypoint {
                index,
                x: w.x,
                y: w.y,
            });
        }
    }
    Ok(())
}

/// Velocity, acceleration and jerk with which a trajectory leaves its first waypoint [m/s,
/// m/s^2, m/s^3]; the default is at rest.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StartState {
    pub v: Vector2<f64>,
    pub a: Vector2<f64>,
    pub j: Vector2<f64>,
}

impl StartState {
    /// The state of a reference sample.
    pub fn of(sample: &RefSample) -> Self {
        Self {
            v: sample.v,
            a: sample.a,
            j: sample.j,
        }
    }
}

/// A minimum-snap piecewise polynomial through planar waypoints (eqs 73-74), at rest at the end
/// and, unless built [`MinSnap::with_start`], at the start.
#[derive(Debug, Clone, PartialEq)]
pub struct MinSnap {
    waypoints: Vec<Vector2<f64>>,
    /// Segment durations T_i [s].
    times: Vec<f64>,
    /// Waypoint times t_0 = 0, t_i = t_{i-1} + T_i [s].
    knots: Vec<f64>,
    /// Per piece, the coefficients of u^0..u^7 (normalised time), both axes at once [m].
    coeffs: Vec<[Vector2<f64>; NC]>,
    /// The snap integral J of eq 74, both axes [m^2 / s^7].
    cost: f64,
    heading_start: f64,
    heading_end: f64,
    /// The trajectory leaves its first waypoint with a non-zero velocity, acceleration or jerk.
    moving_start: bool,
    /// Length scale: the longest chord, or 1 m for a trajectory that never moves [m].
    len_scale: f64,
    /// Time scale: the mean segment time [s].
    time_scale: f64,
}

impl MinSnap {
    /// The minimum-snap trajectory (eqs 73-74) through `waypoints`, reaching waypoint i at
    /// `sum(segment_times[..i])`, at rest (zero velocity, acceleration and jerk) at both ends.
    pub fn new(waypoints: &[Vector2<f64>], segment_times: &[f64]) -> Result<MinSnap, MinSnapError> {
        Self::with_start(waypoints, segment_times, &StartState::default())
    }

    /// As [`MinSnap::new`], but leaving the first waypoint with the velocity, acceleration and
    /// jerk of `start` instead of at rest (it still ends at rest). A reference that takes over
    /// from another one in flight (the leader's switch of Simulation 2, a replan around an
    /// obstacle) starts this way, continuous up to jerk with the one it replaces.
    pub fn with_start(
        waypoints: &[Vector2<f64>],
        segment_times: &[f64],
        start: &StartState,
    ) -> Result<MinSnap, MinSnapError> {
        check_waypoints(waypoints)?;
        for (name, d) in [("v", start.v), ("a", start.a), ("j", start.j)] {
            if !(d.x.is_finite() && d.y.is_finite()) {
                return Err(MinSnapError::NonFiniteStart(name));
            }
        }
        let m = waypoints.len() - 1;
        if segment_times.len() != m {
            return Err(MinSnapError::LengthMismatch {
                waypoints: waypoints.len(),
                times: segment_times.len(),
            });
        }
        for (index, &value) in segment_times.iter().enumerate() {
            if !(value.is_finite() && value > 0.0) {
                return Err(MinSnapError::InvalidTime { index, value });
            }
        }
        let time_scale = segment_times.iter().sum::<f64>() / m as f64;
        if !time_scale.is_finite() {
            return Err(MinSnapError::InvalidTime {
                index: 0,
                value: time_scale,
            });
        }
        let coeffs = solve_kkt(waypoints, segment_times, time_scale, start)?;

        let q = snap_hessian();
        let mut cost = 0.0;
        for (c, &t) in coeffs.iter().zip(segment_times) {
            let mut piece = 0.0;
            for j in 0..NC {
                for l in 0..NC {
                    piece += q[j][l] * c[j].dot(&c[l]);
                }
            }
            cost += piece / t.powi(7);
        }

        let mut knots = Vec::with_capacity(m + 1);
        knots.push(0.0);
        for &t in segment_times {
            knots.push(knots.last().copied().unwrap_or(0.0) + t);
        }
        let len_scale = waypoints
            .windows(2)
            .map(|w| (w[1] - w[0]).norm())
            .fold(0.0, f64::max);
        let len_scale = if len_scale > 0.0 { len_scale } else { 1.0 };

        let mut traj = MinSnap {
            waypoints: waypoints.to_vec(),
            times: segment_times.to_vec(),
            knots,
            coeffs,
            cost: cost.max(0.0),
            heading_start: 0.0,
            heading_end: 0.0,
            moving_start: *start != StartState::default(),
            len_scale,
            time_scale,
        };
        traj.heading_start = if start.v.norm() > 0.0 {
            start.v.y.atan2(start.v.x)
        } else {
            traj.rest_heading(0, 0.0, true)
                .or_else(|| chord_heading(&traj.waypoints, 0))
                .unwrap_or(0.0)
        };
        traj.heading_end = traj
            .rest_heading(m - 1, 1.0, false)
            .or_else(|| chord_heading(&traj.waypoints, m - 1))
            .unwrap_or(traj.heading_start);
        Ok(traj)
    }

    /// A minimum-snap trajectory whose segment times come from the waypoint distances.
    ///
    /// Heuristic (the paper gives its segment times by hand): segment times are first made
    /// proportional to the chord lengths, T_i = |w_i - w_{i-1}| / v_max, and then all scaled by one
    /// factor so that the peak speed of the resulting trajectory equals `v_max` (uniform time scaling
    /// of a minimum-snap problem rescales its optimum exactly, and divides all speeds by the factor).
    /// The peak is found on 256 samples per segment, so it matches `v_max` to about 1e-4 relative.
    /// Coincident consecutive waypoints are rejected: their distance gives no duration.
    pub fn with_speed(waypoints: &[Vector2<f64>], v_max: f64) -> Result<MinSnap, MinSnapError> {
        check_waypoints(waypoints)?;
        if !(v_max.is_finite() && v_max > 0.0) {
            return Err(MinSnapError::InvalidSpeed(v_max));
        }
        let mut times = Vec::with_capacity(waypoints.len() - 1);
        for (index, w) in waypoints.windows(2).enumerate() {
            let d = (w[1] - w[0]).norm();
            if d <= 0.0 {
                return Err(MinSnapError::ZeroLengthSegment { index });
            }
            times.push(d / v_max);
        }
        let first = MinSnap::new(waypoints, &times)?;
        let peak = first.peak_speed();
        if !(peak.is_finite() && peak > 0.0) {
            return Ok(first);
        }
        let factor = peak / v_max;
        let scaled: Vec<f64> = times.iter().map(|t| t * factor).collect();
        MinSnap::new(waypoints, &scaled)
    }

    /// The snap integral J of eq 74 at the optimum, summed over x and y [m^2 / s^7].
    pub fn cost(&self) -> f64 {
        self.cost
    }

    /// The segment durations T_i \[s\].
    pub fn segment_times(&self) -> &[f64] {
        &self.times
    }

    /// The waypoints the trajectory passes through.
    pub fn waypoints(&self) -> &[Vector2<f64>] {
        &self.waypoints
    }

    /// The times at which the waypoints are reached, starting at 0 \[s\].
    pub fn waypoint_times(&self) -> &[f64] {
        &self.knots
    }

    /// The largest speed over the trajectory, sampled at 256 points per segment [m/s].
    pub fn peak_speed(&self) -> f64 {
        let mut peak: f64 = 0.0;
        for seg in 0..self.times.len() {
            for i in 0..=PEAK_SAMPLES_PER_SEGMENT {
                let u = i as f64 / PEAK_SAMPLES_PER_SEGMENT as f64;
                peak = peak.max(self.deriv(seg, u, 1).norm());
            }
        }
        peak
    }

    /// The k-th time derivative of piece `seg` at normalised time u [m / s^k].
    fn deriv(&self, seg: usize, u: f64, k: usize) -> Vector2<f64> {
        self.deriv_of(seg, &powers(u), k)
    }

    /// [`MinSnap::deriv`] from the powers of u (see [`powers`]).
    fn deriv_of(&self, seg: usize, pw: &[f64; NC], k: usize) -> Vector2<f64> {
        let row = monomial_derivs_of(k, pw);
        let c = &self.coeffs[seg];
        let mut d = Vector2::zeros();
        for j in k..NC {
            d += c[j] * row[j];
        }
        d / self.times[seg].powi(k as i32)
    }

    /// The heading the trajectory has as it leaves (`forward`) or approaches (backward) a point of
    /// zero velocity: the direction of the lowest non-vanishing derivative d_k, since there
    /// p'(t + h) ~ d_k h^(k-1) / (k-1)!; approaching, the factor (-h)^(k-1) flips odd powers.
    fn rest_heading(&self, seg: usize, u: f64, forward: bool) -> Option<f64> {
        for k in 2..=DEGREE {
            let d = self.deriv(seg, u, k);
            let tol = REST_SPEED_FRACTION * self.len_scale / self.time_scale.powi(k as i32);
            if d.norm() > tol {
                let flip = !forward && k % 2 == 0;
                let d = if flip { -d } else { d };
                return Some(d.y.atan2(d.x));
            }
        }
        None
    }

    fn rest_sample(&self, t: f64, p: Vector2<f64>, theta: f64) -> RefSample {
        RefSample {
            t,
            p,
            theta,
            ..RefSample::default()
        }
    }
}

/// Heading of the chord from waypoint i to waypoint i + 1, if they differ.
fn chord_heading(waypoints: &[Vector2<f64>], i: usize) -> Option<f64> {
    let d = waypoints[i + 1] - waypoints[i];
    (d.norm() > 0.0).then(|| d.y.atan2(d.x))
}

/// Builds and solves the KKT system of eq 74; returns the normalised-time coefficients per piece.
fn solve_kkt(
    waypoints: &[Vector2<f64>],
    segment_times: &[f64],
    time_scale: f64,
    start: &StartState,
) -> Result<Vec<[Vector2<f64>; NC]>, MinSnapError> {
    let m = segment_times.len();
    let n = NC * m;
    let n_con = 2 * (1 + REST_ORDER) + (m - 1) * (2 + CONTINUITY);
    let size = n + n_con;
    let tn: Vec<f64> = segment_times.iter().map(|t| t / time_scale).collect();
    // Time ratios so extreme that T^-7 over- or underflows cannot be weighted meaningfully.
    if tn
        .iter()
        .any(|t| !(t.powi(-7).is_normal() && t.powi(7).is_normal()))
    {
        return Err(MinSnapError::Singular {
            residual: f64::INFINITY,
        });
    }

    let mut kkt = DMatrix::<f64>::zeros(size, size);
    let mut rhs = DMatrix::<f64>::zeros(size, 2);

    // Cost block. A common positive factor does not move the optimum, so the largest piece weight is
    // normalised to one to keep the Hessian entries comparable to the constraint entries.
    let q = snap_hessian();
    let weights: Vec<f64> = tn.iter().map(|t| t.powi(-7)).collect();
    let w_max = weights.iter().copied().fold(0.0, f64::max);
    let q_max = q[DEGREE][DEGREE];
    for (seg, w) in weights.iter().enumerate() {
        let s = w / (w_max * q_max);
        for j in 0..NC {
            for l in 0..NC {
                kkt[(seg * NC + j, seg * NC + l)] = s * q[j][l];
            }
        }
    }

    let mut row = n;
    let mut put = |kkt: &mut DMatrix<f64>,
                   rhs: &mut DMatrix<f64>,
                   terms: &[(usize, [f64; NC])],
                   value: Vector2<f64>| {
        for (seg, coefs) in terms {
            for (j, &a) in coefs.iter().enumerate() {
                kkt[(row, seg * NC + j)] += a;
                kkt[(seg * NC + j, row)] += a;
            }
        }
        rhs[(row, 0)] = value.x;
        rhs[(row, 1)] = value.y;
        row += 1;
    };
    let zero = Vector2::zeros();

    // At rest at both ends.
    put(
        &mut kkt,
        &mut rhs,
        &[(0, monomial_derivs(0, 0.0))],
        waypoints[0],
    );
    put(
        &mut kkt,
        &mut rhs,
        &[(m - 1, monomial_derivs(0, 1.0))],
        waypoints[m],
    );
    // The first piece's coefficients are in its own normalised time u = t / T_0, so a physical
    // derivative d enters as d T_0^k.
    let start_derivs = [start.v, start.a, start.j];
    for k in 1..=REST_ORDER {
        let d = start_derivs[k - 1] * segment_times[0].powi(k as i32);
        put(&mut kkt, &mut rhs, &[(0, monomial_derivs(k, 0.0))], d);
        put(
            &mut kkt,
            &mut rhs,
            &[(m - 1, monomial_derivs(k, 1.0))],
            zero,
        );
    }
    // Interior waypoints: both neighbouring pieces touch the waypoint, derivatives 1-4 agree in
    // (scaled) physical time: T_a^-k p_a^(k)(1) = T_b^-k p_b^(k)(0).
    for (i, &wi) in waypoints.iter().enumerate().take(m).skip(1) {
        let (a, b) = (i - 1, i);
        put(&mut kkt, &mut rhs, &[(a, monomial_derivs(0, 1.0))], wi);
        put(&mut kkt, &mut rhs, &[(b, monomial_derivs(0, 0.0))], wi);
        for k in 1..=CONTINUITY {
            let sa = tn[a].powi(-(k as i32));
            let sb = -tn[b].powi(-(k as i32));
            let ra = monomial_derivs(k, 1.0).map(|v| v * sa);
            let rb = monomial_derivs(k, 0.0).map(|v| v * sb);
            put(&mut kkt, &mut rhs, &[(a, ra), (b, rb)], zero);
        }
    }

    let sol = kkt
        .clone()
        .full_piv_lu()
        .solve(&rhs)
        .ok_or(MinSnapError::Singular {
            residual: f64::INFINITY,
        })?;
    let residual = (&kkt * &sol - &rhs).norm();
    let scale = kkt.norm() * sol.norm() + rhs.norm();
    let rel = if scale > 0.0 { residual / scale } else { 0.0 };
    if !(rel.is_finite() && rel < 1e-9 && sol.iter().all(|v| v.is_finite())) {
        return Err(MinSnapError::Singular { residual: rel });
    }

    Ok((0..m)
        .map(|seg| {
            std::array::from_fn(|j| Vector2::new(sol[(seg * NC + j, 0)], sol[(seg * NC + j, 1)]))
        })
        .collect())
}

impl Reference for MinSnap {
    /// Position and derivatives of c2 and the unicycle quantities of eq 5:
    /// theta_r = atan2(y', x'), v_r = |p'|, w_r = (x' y'' - y' x'') / |p'|^2 and its derivative
    /// w_r' = (x' y''' - y' x''') / |p'|^2 - 2 w_r (p' . p'') / |p'|^2.
    ///
    /// Where the speed vanishes (the two ends, and any interior stop) theta_r takes its one-sided
    /// limit, the direction of the lowest non-vanishing derivative (at the start: the initial snap,
    /// else the first chord), and w_r, w_r' are reported as zero. Before t = 0 (or for a NaN time) the
    /// start is held at rest; from the end on, the final waypoint is held at rest with the final
    /// heading.
    fn sample(&self, t: f64) -> RefSample {
        let m = self.times.len();
        let end = self.knots[m];
        // A trajectory that leaves its start in motion is evaluated at t = 0 itself; one that
        // leaves at rest reports the exact rest sample there.
        if t.is_nan() || t < 0.0 || (t == 0.0 && !self.moving_start) {
            return self.rest_sample(t, self.waypoints[0], self.heading_start);
        }
        if t >= end {
            return self.rest_sample(t, self.waypoints[m], self.heading_end);
        }
        // Index of the piece containing t: the last knot <= t.
        let seg = (self.knots.partition_point(|&k| k <= t).max(1) - 1).min(m - 1);
        let u = ((t - self.knots[seg]) / self.times[seg]).clamp(0.0, 1.0);
        let pw = powers(u);
        let p = self.deriv_of(seg, &pw, 0);
        let v = self.deriv_of(seg, &pw, 1);
        let a = self.deriv_of(seg, &pw, 2);
        let j = self.deriv_of(seg, &pw, 3);
        let s = self.deriv_of(seg, &pw, 4);
        let speed = v.norm();
        let rest = REST_SPEED_FRACTION * self.len_scale / self.time_scale;
        let (theta, w_r, w_r_dot) = if speed > rest {
            let v2 = speed * speed;
            let w = (v.x * a.y - v.y * a.x) / v2;
            let w_dot = (v.x * j.y - v.y * j.x) / v2 - 2.0 * w * v.dot(&a) / v2;
            (v.y.atan2(v.x), w, w_dot)
        } else {
            let theta = self
                .rest_heading(seg, u, true)
                .unwrap_or(self.heading_start);
            (theta, 0.0, 0.0)
        };
        RefSample {
            t,
            p,
            v,
            a,
            j,
            s,
            theta,
            v_r: speed,
            w_r,
            w_r_dot,
        }
    }

    fn duration(&self) -> f64 {
        self.knots[self.times.len()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn with_start_leaves_with_the_given_state_and_keeps_the_optimum_structure() {
        let w = [
            Vector2::new(0.0, 0.0),
            Vector2::new(4.0, 1.0),
            Vector2::new(6.0, -2.0),
        ];
        let start = StartState {
            v: Vector2::new(0.8, -0.3),
            a: Vector2::new(0.1, 0.2),
            j: Vector2::new(-0.05, 0.0),
        };
        let ms = MinSnap::with_start(&w, &[6.0, 5.0], &start).unwrap();
        let s0 = ms.sample(0.0);
        assert!((s0.v - start.v).norm() < 1e-9, "{:?}", s0.v);
        assert!((s0.a - start.a).norm() < 1e-9, "{:?}", s0.a);
        assert!((s0.j - start.j).norm() < 1e-9, "{:?}", s0.j);
        assert!((s0.theta - start.v.y.atan2(start.v.x)).abs() < 1e-12);
        assert!((s0.v_r - start.v.norm()).abs() < 1e-9);
        // Still through the waypoints, at rest at the end, and at rest-start when asked.
        assert!((ms.sample(6.0).p - w[1]).norm() < 1e-9);
        assert!(ms.sample(11.0).v.norm() < 1e-9);
        let rest = MinSnap::with_start(&w, &[6.0, 5.0], &StartState::default()).unwrap();
        assert_eq!(rest, MinSnap::new(&w, &[6.0, 5.0]).unwrap());
        let bad = StartState {
            a: Vector2::new(f64::NAN, 0.0),
            ..start
        };
        assert!(matches!(
            MinSnap::with_start(&w, &[6.0, 5.0], &bad),
            Err(MinSnapError::NonFiniteStart("a"))
        ));
    }
    use nalgebra::{SMatrix, SVector};

    /// Simulation 1's figure-8 (the `figure8` scenario of `tandemlift-tasks`).
    fn figure8() -> (Vec<Vector2<f64>>, Vec<f64>) {
        let w = [
            (1., 1.),
            (3., 5.),
            (12., 0.),
            (3., -5.),
            (-3., 5.),
            (-12., 0.),
            (-3., -5.),
            (0., 0.),
        ];
        (
            w.iter().map(|&(x, y)| Vector2::new(x, y)).collect(),
            vec![16.0; 7],
        )
    }

    fn uneven() -> (Vec<Vector2<f64>>, Vec<f64>) {
        (
            vec![
                Vector2::new(0.0, 0.0),
                Vector2::new(2.0, 1.0),
                Vector2::new(3.0, 4.0),
                Vector2::new(-1.0, 2.5),
                Vector2::new(0.5, -1.0),
            ],
            vec![3.0, 1.5, 4.0, 2.5],
        )
    }

    /// Snap integral by composite Simpson quadrature on the sampled snap (independent of the
    /// closed-form Hessian).
    fn quadrature_cost(traj: &MinSnap) -> f64 {
        let mut total = 0.0;
        for seg in 0..traj.times.len() {
            let n = 2000;
            let h = 1.0 / n as f64;
            let mut acc = 0.0;
            for i in 0..=n {
                let w = if i == 0 || i == n {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                acc += w * traj.deriv(seg, i as f64 * h, 4).norm_squared();
            }
            total += acc * h / 3.0 * traj.times[seg];
        }
        total
    }

    fn rel_close(a: Vector2<f64>, b: Vector2<f64>, scale: f64, tol: f64) -> bool {
        (a - b).norm() <= tol * (scale + a.norm().max(b.norm()))
    }

    #[test]
    fn passes_through_waypoints_and_is_at_rest_at_the_ends() {
        for (w, t) in [figure8(), uneven()] {
            let traj = MinSnap::new(&w, &t).unwrap();
            for (i, &tk) in traj.waypoint_times().iter().enumerate() {
                let p = traj.sample(tk).p;
                assert!((p - w[i]).norm() < 1e-9, "waypoint {i}: {p} vs {}", w[i]);
                let before = traj.sample(tk - 1e-9).p;
                assert!((before - w[i]).norm() < 1e-6);
            }
            let m = t.len();
            for k in 1..=3 {
                assert!(traj.deriv(0, 0.0, k).norm() < 1e-9, "start derivative {k}");
                assert!(
                    traj.deriv(m - 1, 1.0, k).norm() < 1e-9,
                    "end derivative {k}"
                );
            }
            assert!((traj.duration() - t.iter().sum::<f64>()).abs() < 1e-12);
        }
    }

    #[test]
    fn falling_table_is_falling() {
        for (j, row) in FALLING.iter().enumerate() {
            for (k, v) in row.iter().enumerate() {
                assert_eq!(v.to_bits(), falling(j, k).to_bits(), "{j} {k}");
            }
        }
    }

    #[test]
    fn derivatives_0_to_6_are_continuous_at_interior_waypoints() {
        // 0..4 are imposed; 5 and 6 are the Euler-Lagrange (optimality) conditions of eq 74.
        for (w, t) in [figure8(), uneven()] {
            let traj = MinSnap::new(&w, &t).unwrap();
            for i in 1..t.len() {
                for k in 0..=6 {
                    let left = traj.deriv(i - 1, 1.0, k);
                    let right = traj.deriv(i, 0.0, k);
                    let scale = (0..t.len())
                        .map(|s| traj.deriv(s, 0.5, k).norm())
                        .fold(0.0, f64::max);
                    assert!(
                        rel_close(left, right, scale, 1e-6),
                        "knot {i} derivative {k}: {left} vs {right}"
                    );
                }
            }
        }
    }

    #[test]
    fn derivatives_and_unicycle_quantities_match_finite_differences() {
        let (w, t) = uneven();
        let traj = MinSnap::new(&w, &t).unwrap();
        let h = 1e-5;
        let mut checked = 0;
        let mut time = 0.05;
        while time < traj.duration() - 0.05 {
            let (m1, c, p1) = (
                traj.sample(time - h),
                traj.sample(time),
                traj.sample(time + h),
            );
            let fd = |a: Vector2<f64>, b: Vector2<f64>| (b - a) / (2.0 * h);
            assert!(rel_close(fd(m1.p, p1.p), c.v, 1.0, 1e-6), "v at {time}");
            assert!(rel_close(fd(m1.v, p1.v), c.a, 1.0, 1e-6), "a at {time}");
            assert!(rel_close(fd(m1.a, p1.a), c.j, 1.0, 1e-6), "j at {time}");
            assert!(rel_close(fd(m1.j, p1.j), c.s, 1.0, 1e-5), "s at {time}");
            assert!((c.v_r - c.v.norm()).abs() < 1e-12);
            if c.v_r > 0.05 {
                let dtheta = (p1.theta - m1.theta + std::f64::consts::PI)
                    .rem_euclid(2.0 * std::f64::consts::PI)
                    - std::f64::consts::PI;
                let w_fd = dtheta / (2.0 * h);
                let wd_fd = (p1.w_r - m1.w_r) / (2.0 * h);
                assert!(
                    (w_fd - c.w_r).abs() < 1e-5 * (1.0 + c.w_r.abs()),
                    "w_r at {time}: {w_fd} vs {}",
                    c.w_r
                );
                assert!(
                    (wd_fd - c.w_r_dot).abs() < 1e-4 * (1.0 + c.w_r_dot.abs()),
                    "w_r' at {time}: {wd_fd} vs {}",
                    c.w_r_dot
                );
                checked += 1;
            }
            time += 0.0731;
        }
        assert!(checked > 100);
    }

    #[test]
    fn cost_matches_quadrature_of_the_snap() {
        for (w, t) in [figure8(), uneven()] {
            let traj = MinSnap::new(&w, &t).unwrap();
            let quad = quadrature_cost(&traj);
            assert!(
                (traj.cost() - quad).abs() < 1e-8 * quad,
                "{} vs {quad}",
                traj.cost()
            );
        }
    }

    /// The feasible set's directions: piecewise polynomials vanishing at the waypoints, with zero
    /// velocity/acceleration/jerk at both ends and derivatives 1-4 continuous. Built from the
    /// constraint rows by SVD; the test then checks feasibility by evaluation, not by the matrix.
    fn null_space(traj: &MinSnap) -> Vec<Vec<[f64; NC]>> {
        let m = traj.times.len();
        let mut rows: Vec<Vec<f64>> = Vec::new();
        let mut add = |terms: &[(usize, [f64; NC])]| {
            let mut r = vec![0.0; NC * m];
            for (seg, c) in terms {
                for j in 0..NC {
                    r[seg * NC + j] += c[j];
                }
            }
            rows.push(r);
        };
        add(&[(0, monomial_derivs(0, 0.0))]);
        add(&[(m - 1, monomial_derivs(0, 1.0))]);
        for k in 1..=3 {
            add(&[(0, monomial_derivs(k, 0.0))]);
            add(&[(m - 1, monomial_derivs(k, 1.0))]);
        }
        for i in 1..m {
            add(&[(i - 1, monomial_derivs(0, 1.0))]);
            add(&[(i, monomial_derivs(0, 0.0))]);
            for k in 1..=4 {
                let a = monomial_derivs(k, 1.0).map(|v| v / traj.times[i - 1].powi(k as i32));
                let b = monomial_derivs(k, 0.0).map(|v| -v / traj.times[i].powi(k as i32));
                add(&[(i - 1, a), (i, b)]);
            }
        }
        // Null space of A = eigenvectors of A^T A with zero eigenvalue.
        let a = DMatrix::from_fn(rows.len(), NC * m, |r, c| rows[r][c]);
        let eig = (a.transpose() * &a).symmetric_eigen();
        let max = eig.eigenvalues.max();
        (0..NC * m)
            .filter(|&i| eig.eigenvalues[i] < 1e-10 * max)
            .map(|i| {
                let v = eig.eigenvectors.column(i);
                (0..m)
                    .map(|seg| std::array::from_fn(|j| v[seg * NC + j]))
                    .collect()
            })
            .collect()
    }

    #[test]
    fn random_feasible_perturbations_never_lower_the_cost() {
        let w = vec![
            Vector2::new(0.0, 0.0),
            Vector2::new(1.0, 2.0),
            Vector2::new(3.0, 1.0),
        ];
        let t = vec![2.0, 3.0];
        let traj = MinSnap::new(&w, &t).unwrap();
        let basis = null_space(&traj);
        assert_eq!(
            basis.len(),
            2,
            "2 segments leave derivatives 5 and 6 free at the knot"
        );
        let base = quadrature_cost(&traj);
        // Deterministic pseudo-random coefficients (LCG); no rng dependency needed here.
        let mut state: u64 = 12345;
        let mut rand = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for trial in 0..40 {
            let eps = 10f64.powi(-(trial % 5)) * 0.5;
            let mut pert = traj.clone();
            for dir in &basis {
                let (cx, cy) = (rand() * eps, rand() * eps);
                for (seg, d) in dir.iter().enumerate() {
                    for (c, dj) in pert.coeffs[seg].iter_mut().zip(d) {
                        *c += Vector2::new(cx, cy) * *dj;
                    }
                }
            }
            // Still feasible: waypoints, rest at the ends, continuity of 1..4.
            for (i, wi) in w.iter().enumerate() {
                let seg = i.min(t.len() - 1);
                let u = if i == t.len() { 1.0 } else { 0.0 };
                assert!((pert.deriv(seg, u, 0) - wi).norm() < 1e-9);
            }
            assert!((pert.deriv(0, 1.0, 0) - w[1]).norm() < 1e-9);
            for k in 1..=4 {
                assert!((pert.deriv(0, 1.0, k) - pert.deriv(1, 0.0, k)).norm() < 1e-8);
            }
            for k in 1..=3 {
                assert!(pert.deriv(0, 0.0, k).norm() < 1e-9);
                assert!(pert.deriv(1, 1.0, k).norm() < 1e-9);
            }
            let c = quadrature_cost(&pert);
            assert!(c >= base * (1.0 - 1e-10), "trial {trial}: {c} < {base}");
        }
    }

    /// Degree-7 piece on [0, T] with derivatives 0..3 given at both ends (Hermite interpolation).
    fn hermite_piece(t: f64, start: [f64; 4], end: [f64; 4]) -> SVector<f64, 8> {
        let mut a = SMatrix::<f64, 8, 8>::zeros();
        let mut b = SVector::<f64, 8>::zeros();
        for k in 0..4 {
            for j in k..8 {
                let f = falling(j, k);
                a[(k, j)] = if j == k { f } else { 0.0 };
                a[(4 + k, j)] = f * t.powi((j - k) as i32);
            }
            b[k] = start[k];
            b[4 + k] = end[k];
        }
        a.lu().solve(&b).unwrap()
    }

    fn piece_snap_cost(t: f64, c: &SVector<f64, 8>) -> f64 {
        // Exact integral of (p'''')^2 over [0, T] for physical-time coefficients.
        let mut s = 0.0;
        for j in 4..8 {
            for l in 4..8 {
                s += c[j] * c[l] * falling(j, 4) * falling(l, 4) * t.powi((j + l - 7) as i32)
                    / (j + l - 7) as f64;
            }
        }
        s
    }

    #[test]
    fn matches_a_golden_section_search_over_the_free_interior_derivative() {
        // 0 -> 1 -> 0 on x with equal times is symmetric under time reversal, so the optimum has
        // zero velocity and jerk at the middle waypoint; only its acceleration is free.
        let tseg = 2.0;
        let w = vec![
            Vector2::new(0.0, 0.0),
            Vector2::new(1.0, 0.0),
            Vector2::new(0.0, 0.0),
        ];
        let traj = MinSnap::new(&w, &[tseg, tseg]).unwrap();
        let family = |acc: f64| {
            let c = hermite_piece(tseg, [0.0; 4], [1.0, 0.0, acc, 0.0]);
            2.0 * piece_snap_cost(tseg, &c)
        };
        let (mut lo, mut hi) = (-50.0, 50.0);
        let g = (5f64.sqrt() - 1.0) / 2.0;
        for _ in 0..200 {
            let x1 = hi - g * (hi - lo);
            let x2 = lo + g * (hi - lo);
            if family(x1) < family(x2) {
                hi = x2;
            } else {
                lo = x1;
            }
        }
        let best_acc = 0.5 * (lo + hi);
        let best = family(best_acc);
        assert!(
            traj.cost() <= best * (1.0 + 1e-9),
            "{} > {best}",
            traj.cost()
        );
        assert!(
            (traj.cost() - best).abs() < 1e-7 * best,
            "{} vs {best}",
            traj.cost()
        );
        let mid = traj.sample(tseg);
        assert!((mid.a.x - best_acc).abs() < 1e-4 * best_acc.abs().max(1.0));
        assert!(mid.v.norm() < 1e-9 && mid.j.norm() < 1e-7);
    }

    #[test]
    fn straight_line_has_constant_heading_and_no_turn_rate() {
        let dir = Vector2::new(2.0, 1.0);
        let w: Vec<_> = [0.0, 1.0, 3.0, 4.0].iter().map(|s| dir * *s).collect();
        let traj = MinSnap::new(&w, &[2.0, 3.0, 2.0]).unwrap();
        let heading = dir.y.atan2(dir.x);
        for i in 0..=700 {
            let s = traj.sample(i as f64 * 0.01);
            assert!(
                (s.theta - heading).abs() < 1e-9,
                "theta at {}: {}",
                s.t,
                s.theta
            );
            assert!(s.w_r.abs() < 1e-9 && s.w_r_dot.abs() < 1e-8);
        }
    }

    #[test]
    fn heading_at_rest_is_the_limit_of_the_moving_heading() {
        let (w, t) = uneven();
        let traj = MinSnap::new(&w, &t).unwrap();
        let start = traj.sample(0.0).theta;
        let soon = traj.sample(1e-3).theta;
        assert!((start - soon).abs() < 1e-2, "{start} vs {soon}");
        let end = traj.duration();
        let last = traj.sample(end).theta;
        let before = traj.sample(end - 1e-3).theta;
        assert!((last - before).abs() < 1e-2, "{last} vs {before}");
    }

    #[test]
    fn holds_the_final_point_at_rest_past_the_end() {
        let (w, t) = uneven();
        let traj = MinSnap::new(&w, &t).unwrap();
        for dt in [0.0, 0.5, 100.0] {
            let s = traj.sample(traj.duration() + dt);
            assert_eq!(s.p, w[w.len() - 1]);
            assert_eq!(s.v, Vector2::zeros());
            assert_eq!(s.a, Vector2::zeros());
            assert_eq!((s.v_r, s.w_r, s.w_r_dot), (0.0, 0.0, 0.0));
        }
        let s = traj.sample(-1.0);
        assert_eq!(s.p, w[0]);
        assert_eq!(s.v_r, 0.0);
    }

    #[test]
    fn two_waypoints_give_the_classic_rest_to_rest_profile() {
        // With v, a, j zero at both ends, the minimum-snap single segment is the septic smoothstep
        // 35u^4 - 84u^5 + 70u^6 - 20u^7 (the unique degree-7 polynomial with those 8 conditions).
        let w = vec![Vector2::new(1.0, -1.0), Vector2::new(4.0, 3.0)];
        let traj = MinSnap::new(&w, &[5.0]).unwrap();
        for i in 0..=20 {
            let u: f64 = i as f64 / 20.0;
            let s = 35.0 * u.powi(4) - 84.0 * u.powi(5) + 70.0 * u.powi(6) - 20.0 * u.powi(7);
            let expect = w[0] + (w[1] - w[0]) * s;
            assert!((traj.sample(5.0 * u).p - expect).norm() < 1e-10);
        }
        assert!((traj.sample(1.0).theta - (4.0f64).atan2(3.0)).abs() < 1e-12);
        assert!((traj.sample(0.0).theta - (4.0f64).atan2(3.0)).abs() < 1e-12);
    }

    #[test]
    fn with_speed_scales_times_to_the_peak_speed() {
        let (w, _) = figure8();
        let traj = MinSnap::with_speed(&w, 1.2).unwrap();
        assert!((traj.peak_speed() - 1.2).abs() < 1e-3 * 1.2);
        let times = traj.segment_times();
        for i in 1..times.len() {
            let ratio = times[i] / times[0];
            let d_ratio = (w[i + 1] - w[i]).norm() / (w[1] - w[0]).norm();
            assert!((ratio - d_ratio).abs() < 1e-12);
        }
        // Time scaling is exact: the shape does not change with the speed.
        let slow = MinSnap::with_speed(&w, 0.6).unwrap();
        assert!((slow.duration() - 2.0 * traj.duration()).abs() < 1e-9 * slow.duration());
        let a = traj.sample(0.3 * traj.duration()).p;
        let b = slow.sample(0.3 * slow.duration()).p;
        assert!((a - b).norm() < 1e-9);
    }

    #[test]
    fn rejects_bad_input_with_typed_errors() {
        let w = vec![Vector2::new(0.0, 0.0), Vector2::new(1.0, 0.0)];
        assert_eq!(
            MinSnap::new(&w[..1], &[]),
            Err(MinSnapError::TooFewWaypoints(1))
        );
        assert_eq!(
            MinSnap::new(&w, &[1.0, 2.0]),
            Err(MinSnapError::LengthMismatch {
                waypoints: 2,
                times: 2
            })
        );
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                MinSnap::new(&w, &[bad]),
                Err(MinSnapError::InvalidTime { index: 0, .. })
            ));
        }
        let nan = vec![Vector2::new(0.0, 0.0), Vector2::new(f64::NAN, 0.0)];
        assert!(matches!(
            MinSnap::new(&nan, &[1.0]),
            Err(MinSnapError::NonFiniteWaypoint { index: 1, .. })
        ));
        assert!(matches!(
            MinSnap::with_speed(&w, 0.0),
            Err(MinSnapError::InvalidSpeed(_))
        ));
        // One piece past the bound is refused before anything is allocated for it.
        let many: Vec<_> = (0..=MAX_PIECES + 1)
            .map(|k| Vector2::new(k as f64, 0.0))
            .collect();
        let e = MinSnap::new(&many, &vec![1.0; MAX_PIECES + 1]).unwrap_err();
        assert_eq!(e, MinSnapError::TooManyWaypoints(MAX_PIECES + 2));
        assert!(e
            .to_string()
            .contains("65 minimum-snap pieces, more than the bound of 64"));
        let dup = vec![w[0], w[1], w[1]];
        assert_eq!(
            MinSnap::with_speed(&dup, 1.0),
            Err(MinSnapError::ZeroLengthSegment { index: 1 })
        );
        // Extreme ratios of segment times overflow the weights T^-7.
        let w3 = vec![w[0], w[1], Vector2::new(2.0, 1.0)];
        assert!(matches!(
            MinSnap::new(&w3, &[1e-300, 1e300]),
            Err(MinSnapError::Singular { .. }) | Err(MinSnapError::InvalidTime { .. })
        ));
    }
}
