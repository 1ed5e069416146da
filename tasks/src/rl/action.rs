//! What an action means: `a` in [-1, 1]^2 (clipped), a horizontal force on the payload in the
//! learned UAV's own estimate of the payload frame (leader: x^B from UKF 2's theta; follower: its
//! axis estimate), held over the step.
//! - `replace`, leader: F_L^B in [x_min, x_max] x [y_min, y_max] (default the experiment's bounds,
//!   x in [-2.6, 2.0] N, y in [-7, 10] N), affine in `a`;
//! - `replace`, follower: F_F^B x, y in [-follower_bound, follower_bound] (default 2 N);
//! - `residual`, either UAV: added to the baseline controller's force, +-`residual_bound` per
//!   component (default 1 N).

use super::config::{ActionMode, EnvConfig, Role};
use crate::error::TaskError;
use nalgebra::Vector2;
use tandemlift_baselines::stack::ForceOverride;

/// Length of an action.
pub const ACTION_DIM: usize = 2;

/// The force override `action` stands for (`None`: the baseline's own force).
pub fn force_override(
    config: &EnvConfig,
    action: Option<[f32; 2]>,
) -> Result<ForceOverride, TaskError> {
    let Some(a) = action else {
        return Ok(ForceOverride::None);
    };
    if let Some(i) = a.iter().position(|v| !v.is_finite()) {
        return Err(TaskError::invalid(
            "action",
            format!("component {i} is {} (must be finite)", a[i]),
        ));
    }
    let a = Vector2::new(
        f64::from(a[0]).clamp(-1.0, 1.0),
        f64::from(a[1]).clamp(-1.0, 1.0),
    );
    Ok(match config.agent.action_mode {
        ActionMode::Residual => ForceOverride::Residual(a * config.agent.residual_bound),
        ActionMode::Replace => {
            // Interpolating between the corners hits both bounds exactly at a = +-1.
            let (lo, hi) = replace_range(config);
            let u = (a + Vector2::repeat(1.0)) * 0.5;
            ForceOverride::Replace(
                lo.component_mul(&(Vector2::repeat(1.0) - u)) + hi.component_mul(&u),
            )
        }
    })
}

/// Lower and upper corners of the `replace` force range [N].
fn replace_range(config: &EnvConfig) -> (Vector2<f64>, Vector2<f64>) {
    match config.agent.role {
        Role::Leader => {
            let b = &config.agent.leader_bounds;
            (
                Vector2::new(b.x_min, b.y_min),
                Vector2::new(b.x_max, b.y_max),
            )
        }
        Role::Follower => (
            Vector2::repeat(-config.agent.follower_bound),
            Vector2::repeat(config.agent.follower_bound),
        ),
    }
}

/// The action that, in this mode, stands for the baseline controller's force `own` of the last
/// outer step (clipped into [-1, 1]): zeros in `residual` mode or before the controller ran.
/// Informational: the force the baseline will compute at the next outer step is not known before
/// it runs, so exact baseline steps take `action = None`.
pub fn baseline_action(config: &EnvConfig, own: Option<Vector2<f64>>) -> [f64; 2] {
    if config.agent.action_mode == ActionMode::Residual {
        return [0.0; 2];
    }
    let Some(f) = own else {
        return [0.0; 2];
    };
    let (lo, hi) = replace_range(config);
    let a = (f - lo).component_div(&(hi - lo)) * 2.0 - Vector2::repeat(1.0);
    [a.x.clamp(-1.0, 1.0), a.y.clamp(-1.0, 1.0)]
}
