//! The communicating follower's formation term: the yardstick that weighs the paper's claim that
//! the pair needs no link.
//!
//! With a link (`tandemlift_env::link`) the follower receives what the leader knows
//! ([`crate::stack::messages::LeaderBroadcast`]): its reference for c2, which is the follower's
//! own bar end. The follower then tracks that reference itself, in the leader-follower
//! formation form (each agent steers its own formation point to the shared reference with a PD
//! term and the reference's acceleration as feedforward; Ren and Beard, *Distributed Consensus
//! in Multi-vehicle Cooperative Control*, 2008, ch. 1), added to the paper's follower laws
//! (eqs 45-51), which keep their impedance on the cable force:
//!
//! F_form = k_a m_p a_r + k_p (p_r - c2^) + k_v (v_r - v_c2^)
//!
//! - p_r, v_r, a_r: the broadcast reference, extrapolated over the message's age tau (its
//!   acceleration held): p_r + v_r tau + a_r tau^2 / 2, v_r + a_r tau;
//! - c2^ = p_F - l2 F^_F / |F^_F|: the bar end below the follower along its own cable-force
//!   estimate (the cable runs from c2 to the UAV along F_F), horizontal part; v_c2^ = the
//!   follower's horizontal velocity (the UAV moves with its end of the bar);
//! - k_a m_p a_r: the follower's share of the force the reference's acceleration needs (k_a = 1/2:
//!   half the bar's mass, the share the paper's statics gives each cable).
//!
//! A message older than `max_age` is not used: the follower flies the paper's laws alone. With
//! the tuned gains, k_p and k_v follow the payload's mass as k_F1 and k_F2 do
//! ([`crate::gain_rule`]; the closed loop applies it), and k_a m_p follows it by itself.

use crate::check::{fields, InvalidParameter};
use crate::stack::messages::LeaderBroadcast;
use nalgebra::{Vector2, Vector3};

/// An invalid formation gain.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FormationError {
    #[error("formation parameter `{name}` = {value} is invalid: {reason}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
}

impl InvalidParameter for FormationError {
    fn invalid(name: &'static str, value: f64, reason: &'static str) -> Self {
        Self::InvalidParameter {
            name,
            value,
            reason,
        }
    }
}

/// The gains of the formation term.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FormationGains {
    /// Stiffness on the bar end's position error \[N/m\].
    pub k_p: f64,
    /// Damping on its velocity error [N s/m].
    pub k_v: f64,
    /// Share of m_p a_r fed forward (1/2: half the bar).
    pub k_a: f64,
    /// Oldest message used \[s\].
    pub max_age: f64,
}

impl Default for FormationGains {
    /// The gains the search of `scripts/formation_search.py` kept (`docs/PRICE_OF_SILENCE.md`).
    fn default() -> Self {
        Self {
            k_p: 5.16,
            k_v: 1.96,
            k_a: 0.64,
            max_age: 0.5,
        }
    }
}

impl FormationGains {
    pub fn validate(&self) -> Result<(), FormationError> {
        FormationError::non_negative(fields!(self, k_p, k_v, k_a))?;
        FormationError::positive(fields!(self, max_age))
    }

    /// F_form, world horizontal \[N\], at time `t` from the broadcast `b` sent at `sent_at`, for a
    /// follower at `position` with `velocity` whose cable of length `cable` pulls the payload
    /// with `force`, carrying a bar of mass `payload_mass`; None when the message is too old or
    /// the cable-force estimate has no direction.
    #[allow(clippy::too_many_arguments)]
    pub fn force(
        &self,
        t: f64,
        sent_at: f64,
        b: &LeaderBroadcast,
        position: &Vector3<f64>,
        velocity: &Vector3<f64>,
        force: &Vector3<f64>,
        cable: f64,
        payload_mass: f64,
    ) -> Option<Vector2<f64>> {
        // The sender's time is its period times the period: a rounding below zero is "now".
        let tau = t - sent_at;
        if !(-1e-9..=self.max_age).contains(&tau) {
            return None;
        }
        let tau = tau.max(0.0);
        let along = force.try_normalize(1e-9)?;
        let c2 = position - cable * along;
        let p_r = b.reference_p + b.reference_v * tau + 0.5 * b.reference_a * tau * tau;
        let v_r = b.reference_v + b.reference_a * tau;
        let e = p_r - c2.xy();
        let e_dot = v_r - velocity.xy();
        Some(self.k_a * payload_mass * b.reference_a + self.k_p * e + self.k_v * e_dot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn broadcast(p: [f64; 2], v: [f64; 2], a: [f64; 2]) -> LeaderBroadcast {
        LeaderBroadcast {
            reference_p: Vector2::from(p),
            reference_v: Vector2::from(v),
            reference_a: Vector2::from(a),
            reference_theta: 0.0,
            c1_p: Vector3::zeros(),
            c1_v: Vector3::zeros(),
            theta: 0.0,
            omega: 0.0,
        }
    }

    #[test]
    fn on_its_reference_the_follower_adds_only_the_feedforward() {
        let g = FormationGains::default();
        // The UAV 1 m straight above c2 = (2, 0), cable vertical, moving with the reference.
        let b = broadcast([2.0, 0.0], [1.0, 0.0], [0.0, 0.5]);
        let up = Vector3::new(0.0, 0.0, 2.45);
        let f = g
            .force(
                0.0,
                0.0,
                &b,
                &Vector3::new(2.0, 0.0, 2.0),
                &Vector3::new(1.0, 0.0, 0.0),
                &up,
                1.0,
                0.5,
            )
            .unwrap();
        assert!(
            (f - Vector2::new(0.0, g.k_a * 0.5 * 0.5)).norm() < 1e-12,
            "{f}"
        );
    }

    #[test]
    fn it_pulls_its_end_toward_the_extrapolated_reference_and_drops_old_messages() {
        let g = FormationGains {
            k_a: 0.0,
            k_v: 0.0,
            ..FormationGains::default()
        };
        let b = broadcast([0.0, 0.0], [1.0, 0.0], [0.0, 0.0]);
        let at_origin = |t: f64| {
            g.force(
                t,
                0.0,
                &b,
                &Vector3::new(0.0, 0.0, 1.0),
                &Vector3::zeros(),
                &Vector3::z(),
                1.0,
                0.5,
            )
        };
        // 0.2 s after it was sent the reference is 0.2 m ahead: k_p 0.2 forward.
        let f = at_origin(0.2).unwrap();
        assert!((f - Vector2::new(g.k_p * 0.2, 0.0)).norm() < 1e-12, "{f}");
        assert_eq!(at_origin(g.max_age + 0.01), None);
        assert_eq!(at_origin(-0.01), None);
    }

    #[test]
    fn negative_gains_are_refused() {
        let g = FormationGains {
            k_p: -1.0,
            ..FormationGains::default()
        };
        assert!(g.validate().unwrap_err().to_string().contains("k_p"));
    }
}
