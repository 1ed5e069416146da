//! What the stacks say over a link, when the World has one (`tandemlift_env::link`): each message
//! is a flat list of numbers in the order named here, built from what the sender's stack knows
//! at its outer step. With no link nothing here is used.

use super::{FollowerTelemetry, LeaderTelemetry};
use nalgebra::{Vector2, Vector3};

/// The leader's message: its reference for c2 at the period it was sent and its payload
/// estimate, world frame, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeaderBroadcast {
    /// p_r, v_r, a_r of c2 (eqs 4-5).
    pub reference_p: Vector2<f64>,
    pub reference_v: Vector2<f64>,
    pub reference_a: Vector2<f64>,
    /// theta_r \[rad\].
    pub reference_theta: f64,
    /// UKF 2's c1 position and velocity.
    pub c1_p: Vector3<f64>,
    pub c1_v: Vector3<f64>,
    /// UKF 2's bar yaw \[rad\] and yaw rate [rad/s].
    pub theta: f64,
    pub omega: f64,
}

impl LeaderBroadcast {
    /// The names of [`LeaderBroadcast::to_values`], in order.
    pub const NAMES: [&'static str; 15] = [
        "ref_x",
        "ref_y",
        "ref_vx",
        "ref_vy",
        "ref_ax",
        "ref_ay",
        "ref_theta",
        "c1_x",
        "c1_y",
        "c1_z",
        "c1_vx",
        "c1_vy",
        "c1_vz",
        "theta",
        "omega",
    ];

    /// What the leader sends after an outer step (None until UKF 2 has an estimate).
    pub fn of(t: &LeaderTelemetry) -> Option<Self> {
        let pe = t.payload.as_ref()?;
        let r = &t.reference;
        Some(Self {
            reference_p: r.p,
            reference_v: r.v,
            reference_a: r.a,
            reference_theta: r.theta,
            c1_p: pe.p_c1,
            c1_v: pe.v_c1,
            theta: pe.theta,
            omega: pe.omega,
        })
    }

    pub fn to_values(&self) -> Vec<f64> {
        let mut v = Vec::with_capacity(Self::NAMES.len());
        for w in [self.reference_p, self.reference_v, self.reference_a] {
            v.extend_from_slice(w.as_slice());
        }
        v.push(self.reference_theta);
        v.extend_from_slice(self.c1_p.as_slice());
        v.extend_from_slice(self.c1_v.as_slice());
        v.extend_from_slice(&[self.theta, self.omega]);
        v
    }

    /// The message of `values` (None unless it has the layout's length and is finite).
    pub fn from_values(v: &[f64]) -> Option<Self> {
        if v.len() != Self::NAMES.len() || !v.iter().all(|x| x.is_finite()) {
            return None;
        }
        let v2 = |i: usize| Vector2::new(v[i], v[i + 1]);
        let v3 = |i: usize| Vector3::new(v[i], v[i + 1], v[i + 2]);
        Some(Self {
            reference_p: v2(0),
            reference_v: v2(2),
            reference_a: v2(4),
            reference_theta: v[6],
            c1_p: v3(7),
            c1_v: v3(10),
            theta: v[13],
            omega: v[14],
        })
    }
}

/// The names of [`follower_report`]'s numbers, in order: the follower's estimate of its UAV
/// (position, velocity) and of the force its cable exerts on the payload.
pub const FOLLOWER_REPORT: [&str; 9] = [
    "x", "y", "z", "vx", "vy", "vz", "force_x", "force_y", "force_z",
];

/// What the follower sends after an outer step (None until its UKF has an estimate).
pub fn follower_report(t: &FollowerTelemetry) -> Option<Vec<f64>> {
    let own = t.own.as_ref()?;
    let mut v = Vec::with_capacity(FOLLOWER_REPORT.len());
    for w in [own.position, own.velocity, own.force] {
        v.extend_from_slice(w.as_slice());
    }
    Some(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_leader_broadcast_reads_back_what_was_written() {
        let b = LeaderBroadcast {
            reference_p: Vector2::new(1.0, 2.0),
            reference_v: Vector2::new(3.0, 4.0),
            reference_a: Vector2::new(5.0, 6.0),
            reference_theta: 7.0,
            c1_p: Vector3::new(8.0, 9.0, 10.0),
            c1_v: Vector3::new(11.0, 12.0, 13.0),
            theta: 14.0,
            omega: 15.0,
        };
        let v = b.to_values();
        assert_eq!(v, (1..=15).map(f64::from).collect::<Vec<_>>());
        assert_eq!(LeaderBroadcast::from_values(&v), Some(b));
        assert_eq!(LeaderBroadcast::from_values(&v[1..]), None);
        let mut bad = v.clone();
        bad[3] = f64::NAN;
        assert_eq!(LeaderBroadcast::from_values(&bad), None);
    }
}
