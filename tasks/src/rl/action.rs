//! What an action means: `a` in [-1, 1]^d (clipped), held over the step, at the agent's
//! [`ActionLevel`]; in `replace` mode affine onto the level's range (each bound hit exactly at
//! a = -1 and a = 1), in `residual` mode `a` times the residual range, added to what the stack
//! commands there.
//! - `payload_force` (d = 2): a horizontal force on the payload in the learned UAV's own estimate
//!   of the payload frame (leader: x^B from UKF 2's theta; follower: its axis estimate);
//!   `replace`, leader: F_L^B in [x_min, x_max] x [y_min, y_max] (default the experiment's bounds,
//!   x in [-2.6, 2.0] N, y in [-7, 10] N); `replace`, follower: F_F^B x, y in
//!   [-follower_bound, follower_bound] (default 2 N); `residual`, either UAV: +-`residual_bound`
//!   per component (default 1 N).
//! - `acceleration` (d = 4): the thrust vector's acceleration a = f / m - g e3 along x^B, y^B
//!   (the same frame) and world z, each in +-`accel_bound` (default 8 m/s^2), and the yaw rate
//!   of the geometric controller's heading in +-`yaw_rate_bound` (default 2 rad/s);
//! - `ctbr` (d = 4): collective thrust T in [0, 4 f_max] (f_max = k w_max^2, the UAV's rotor
//!   limit: 24.0 N for the hummingbird), body rates p, q in +-`rate_bound` (default 7 rad/s), r in
//!   +-`yaw_rate_bound`;
//! - `rotor_thrusts` (d = 4): each rotor's thrust in [0, f_max] (6.0 N for the hummingbird).
//!
//! Below `payload_force` the `residual` range of a component is `level_residual_fraction`
//! (default 0.1) times half its `replace` range: +-0.8 m/s^2, +-0.2 rad/s yaw rate, +-1.2 N
//! thrust, +-0.7 rad/s roll and pitch rates, +-0.3 N per rotor.

use super::config::{ActionLevel, ActionMode, Agent, EnvConfig, Role};
use crate::closed_loop::UavOverride;
use crate::error::TaskError;
use nalgebra::Vector2;
use tandemlift_baselines::stack::{FlightOverride, ForceOverride};

/// Length of a `payload_force` action.
pub const ACTION_DIM: usize = 2;
/// The longest action of any level.
pub const MAX_ACTION_DIM: usize = 4;

/// What a level's ranges depend on beyond the keywords: the learned UAV's rotor limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavLimits {
    /// Largest thrust of one rotor, k w_max^2 \[N\].
    pub max_rotor_thrust: f64,
}

/// The physical range each action component maps onto, (low, high), in the agent's mode:
/// the `replace` range, or the residual's +-r. Its first `level.dim()` entries are used.
pub fn ranges(agent: &Agent, lim: &UavLimits) -> [(f64, f64); MAX_ACTION_DIM] {
    let replace = replace_ranges(agent, lim);
    if agent.action_mode == ActionMode::Replace {
        return replace;
    }
    if agent.action_level == ActionLevel::PayloadForce {
        let r = agent.residual_bound;
        return [(-r, r), (-r, r), (0.0, 0.0), (0.0, 0.0)];
    }
    replace.map(|(lo, hi)| {
        let r = agent.level_residual_fraction * 0.5 * (hi - lo);
        (-r, r)
    })
}

/// The `replace` range of each component (first `level.dim()` used).
fn replace_ranges(agent: &Agent, lim: &UavLimits) -> [(f64, f64); MAX_ACTION_DIM] {
    let sym = |b: f64| (-b, b);
    let f_max = lim.max_rotor_thrust;
    match agent.action_level {
        ActionLevel::PayloadForce => {
            let (lo, hi) = force_range(agent);
            [(lo.x, hi.x), (lo.y, hi.y), (0.0, 0.0), (0.0, 0.0)]
        }
        ActionLevel::Acceleration => [
            sym(agent.accel_bound),
            sym(agent.accel_bound),
            sym(agent.accel_bound),
            sym(agent.yaw_rate_bound),
        ],
        ActionLevel::Ctbr => [
            (0.0, 4.0 * f_max),
            sym(agent.rate_bound),
            sym(agent.rate_bound),
            sym(agent.yaw_rate_bound),
        ],
        ActionLevel::RotorThrusts => [(0.0, f_max); 4],
    }
}

/// `action` checked: its length that of the level, every component finite.
fn checked<'a>(agent: &Agent, action: &'a [f32]) -> Result<&'a [f32], TaskError> {
    let dim = agent.action_level.dim();
    if action.len() != dim {
        return Err(TaskError::invalid(
            "action",
            format!(
                "has {} components, expected {dim} (action_level `{}`)",
                action.len(),
                agent.action_level.name()
            ),
        ));
    }
    if let Some(i) = action.iter().position(|v| !v.is_finite()) {
        return Err(TaskError::invalid(
            "action",
            format!("component {i} is {} (must be finite)", action[i]),
        ));
    }
    Ok(action)
}

/// The force override a `payload_force` action stands for (`None`: the baseline's own force).
pub fn force_override(
    config: &EnvConfig,
    action: Option<[f32; 2]>,
) -> Result<ForceOverride, TaskError> {
    let Some(a) = action else {
        return Ok(ForceOverride::None);
    };
    let mut agent = config.agent.clone();
    agent.action_level = ActionLevel::PayloadForce;
    checked(&agent, &a)?;
    Ok(payload_force(&agent, &a))
}

fn payload_force(agent: &Agent, a: &[f32]) -> ForceOverride {
    let a = Vector2::new(
        f64::from(a[0]).clamp(-1.0, 1.0),
        f64::from(a[1]).clamp(-1.0, 1.0),
    );
    match agent.action_mode {
        ActionMode::Residual => ForceOverride::Residual(a * agent.residual_bound),
        ActionMode::Replace => {
            // Interpolating between the corners hits both bounds exactly at a = +-1.
            let (lo, hi) = force_range(agent);
            let u = (a + Vector2::repeat(1.0)) * 0.5;
            ForceOverride::Replace(
                lo.component_mul(&(Vector2::repeat(1.0) - u)) + hi.component_mul(&u),
            )
        }
    }
}

/// What the agent's `action` overrides in its stack, at its level (`None`: nothing, the stack's
/// own commands). A wrong length or a non-finite component is an [`TaskError::Invalid`].
pub fn uav_override(
    agent: &Agent,
    lim: &UavLimits,
    action: Option<&[f32]>,
) -> Result<UavOverride, TaskError> {
    let Some(a) = action else {
        return Ok(UavOverride::NONE);
    };
    let a = checked(agent, a)?;
    let Some(level) = agent.action_level.flight() else {
        return Ok(UavOverride::force(payload_force(agent, a)));
    };
    let r = ranges(agent, lim);
    let mut v = [0.0; MAX_ACTION_DIM];
    for ((slot, x), (lo, hi)) in v.iter_mut().zip(a).zip(r) {
        let x = f64::from(*x).clamp(-1.0, 1.0);
        *slot = match agent.action_mode {
            ActionMode::Residual => x * hi,
            ActionMode::Replace => {
                let u = (x + 1.0) * 0.5;
                lo * (1.0 - u) + hi * u
            }
        };
    }
    let flight = match agent.action_mode {
        ActionMode::Replace => FlightOverride::Replace(level, v),
        ActionMode::Residual => FlightOverride::Residual(level, v),
    };
    Ok(UavOverride {
        force: ForceOverride::None,
        flight,
    })
}

/// Lower and upper corners of the `payload_force` `replace` range [N].
fn force_range(agent: &Agent) -> (Vector2<f64>, Vector2<f64>) {
    match agent.role {
        Role::Leader => {
            let b = &agent.leader_bounds;
            (
                Vector2::new(b.x_min, b.y_min),
                Vector2::new(b.x_max, b.y_max),
            )
        }
        Role::Follower => (
            Vector2::repeat(-agent.follower_bound),
            Vector2::repeat(agent.follower_bound),
        ),
    }
}

/// `own`, the stack's command at the agent's level in physical units, in `replace` action units
/// (clipped into [-1, 1]); its first `level.dim()` entries are used.
pub fn replace_units(agent: &Agent, lim: &UavLimits, own: &[f64; MAX_ACTION_DIM]) -> [f64; 4] {
    let r = replace_ranges(agent, lim);
    let mut out = [0.0; MAX_ACTION_DIM];
    for ((o, v), (lo, hi)) in out.iter_mut().zip(own).zip(r) {
        if hi > lo {
            *o = ((v - lo) / (hi - lo) * 2.0 - 1.0).clamp(-1.0, 1.0);
        }
    }
    out
}

/// The action that, in this mode, stands for the stack's own command `own` at the agent's level
/// (physical units) of the last control period (clipped into [-1, 1]): zeros in `residual` mode
/// or before the stack commanded anything there. Informational: the command the stack will
/// compute at the next control period is not known before it runs, so exact baseline steps
/// take `action = None`.
pub fn baseline_action(
    agent: &Agent,
    lim: &UavLimits,
    own: Option<[f64; MAX_ACTION_DIM]>,
) -> [f64; MAX_ACTION_DIM] {
    if agent.action_mode == ActionMode::Residual {
        return [0.0; MAX_ACTION_DIM];
    }
    let Some(own) = own else {
        return [0.0; MAX_ACTION_DIM];
    };
    if agent.action_level == ActionLevel::PayloadForce {
        // The payload level keeps its own arithmetic, bit for bit.
        let (lo, hi) = force_range(agent);
        let f = Vector2::new(own[0], own[1]);
        let a = (f - lo).component_div(&(hi - lo)) * 2.0 - Vector2::repeat(1.0);
        return [a.x.clamp(-1.0, 1.0), a.y.clamp(-1.0, 1.0), 0.0, 0.0];
    }
    replace_units(agent, lim, &own)
}
