//! The minimum turning radius of c2 (sec. VII-A): the tightest steady turn the leader's force
//! bounds and the bar's geometry allow at the planning speed.

use super::PlanError;
use crate::check::InvalidParameter;
use crate::leader_control::ForceBounds;
use std::f64::consts::PI;
use tandemlift_env::params::PayloadParams;

/// Fraction of each leader force bound budgeted for the steady turn's feed-forward force; the rest
/// stays available to the feedback terms of eqs 42-43.
pub const TURN_FORCE_BUDGET: f64 = 0.5;
/// Largest angle between c1's velocity and the bar, delta = atan(L / R) \[rad\]: 60 deg keeps the
/// leader's speed v / cos(delta) within twice the planning speed.
pub const MAX_LEADER_STEER: f64 = PI / 3.0;

/// The minimum turning radius R_min \[m\] of c2 at planning speed `v_max` [m/s].
///
/// Steady turn of c2 at speed v on radius R (yaw rate w = v / R), the turn centre at R y^B from c2.
/// The payload's centre of mass, at L/2 on x^B, then accelerates by w^2 (-L/2, R) in the payload
/// frame, so eqs 28-29 with v' = w' = 0 need F_Lx + F_Fx = -m_p L w^2 / 2 and F_Ly = F_Fy, with
/// F_Ly + F_Fy = m_p v^2 / R. The follower's impedance law (eq 51) supplies F_Fy = F_n =
/// (m_p / 2) v^2 / rho and drives F_Fx to 0, so the leader must supply
/// - F_Ly = m_p v^2 / (2 R) <= TURN_FORCE_BUDGET * F_y,max, i.e. R >= m_p v^2 / F_y,max with the
///   budget of 1/2, where F_y,max = min(|y_min|, y_max) so that both turn directions work;
/// - |F_Lx| = m_p L v^2 / (2 R^2) <= TURN_FORCE_BUDGET * |x_min|, i.e.
///   R >= v sqrt(m_p L / (2 TURN_FORCE_BUDGET |x_min|));
///
/// and kinematically c1 moves with v x^B + w L y^B, at angle delta = atan(L / R) to the bar, which
/// must stay below [`MAX_LEADER_STEER`]: R >= L / tan(MAX_LEADER_STEER) (0.58 L).
/// R_min is the largest of the three. The bounds must allow transverse force of both signs and a
/// negative longitudinal force, otherwise one turn direction (or any turn) is impossible.
pub fn min_turning_radius(
    payload: &PayloadParams,
    bounds: &ForceBounds,
    v_max: f64,
) -> Result<f64, PlanError> {
    PlanError::positive(&[
        ("v_max", v_max),
        ("payload.mass", payload.mass),
        ("payload.length", payload.length),
    ])?;
    bounds
        .validate()
        .map_err(|e| PlanError::InvalidBounds(e.to_string()))?;
    if !(bounds.y_min < 0.0 && bounds.y_max > 0.0 && bounds.x_min < 0.0) {
        return Err(PlanError::InvalidBounds(
            "turning needs y_min < 0 < y_max and x_min < 0".into(),
        ));
    }
    let fy = bounds.y_min.abs().min(bounds.y_max);
    let r_lateral = payload.mass * v_max * v_max / (2.0 * TURN_FORCE_BUDGET * fy);
    let r_longitudinal = v_max
        * (payload.mass * payload.length / (2.0 * TURN_FORCE_BUDGET * bounds.x_min.abs())).sqrt();
    let r_kinematic = payload.length / MAX_LEADER_STEER.tan();
    Ok(r_lateral.max(r_longitudinal).max(r_kinematic))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn turning_radius_meets_the_force_budget_in_a_steady_turn() {
        let p = PayloadParams::simulation();
        let b = ForceBounds::experiment();
        // Slow: kinematic limit L / tan 60 deg.
        let r1 = min_turning_radius(&p, &b, 1.0).unwrap();
        assert!((r1 - 1.0 / 3f64.sqrt()).abs() < 1e-12);
        for v in [1.0, 3.0, 6.0] {
            let r = min_turning_radius(&p, &b, v).unwrap();
            // Steady turn about (0, R) in the payload frame: the centre of mass at (L/2, 0)
            // accelerates by w^2 (centre - com); yaw balance splits F_y evenly (eq 29).
            let w = v / r;
            let acc = Vector2::new(-p.length / 2.0, r) * w * w;
            let f_total = acc * p.mass;
            let f_ly = f_total.y / 2.0;
            let f_lx = f_total.x;
            assert!(f_ly <= 0.5 * 7.0 + 1e-9, "v {v}: F_Ly {f_ly}");
            assert!(f_lx.abs() <= 0.5 * 2.6 + 1e-9, "v {v}: F_Lx {f_lx}");
            let steer = (p.length / r).atan();
            assert!(steer <= PI / 3.0 + 1e-12);
            // R_min is tight: one of the three limits is active.
            let active = (f_ly - 3.5).abs() < 1e-9
                || (f_lx.abs() - 1.3).abs() < 1e-9
                || (steer - PI / 3.0).abs() < 1e-9;
            assert!(active, "v {v}: no limit active at R = {r}");
        }
        assert!(min_turning_radius(&p, &b, 0.0).is_err());
        assert!(min_turning_radius(&p, &b, f64::NAN).is_err());
        let one_sided = ForceBounds {
            y_min: 1.0,
            ..ForceBounds::experiment()
        };
        assert!(matches!(
            min_turning_radius(&p, &one_sided, 1.0),
            Err(PlanError::InvalidBounds(_))
        ));
    }
}
