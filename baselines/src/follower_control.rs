//! The follower's payload-level controller (sec. V-B): the hysteresis trigger on |F^_Fx|
//! (eqs 45-48), the longitudinal switching law (eq 49) and the transverse impedance law (eqs 50-51).
//!
//! The follower uses its own signals only (own UKF: position, velocity, F^_F). Readings where the
//! paper is silent or inconsistent:
//! - **Payload axis.** The follower estimates x^B as the direction of its own horizontal velocity
//!   (under the nonholonomic motion c2, and the follower trailing it, move along x^B), low-pass
//!   filtered, held while slower than `axis_min_speed`, and held when the velocity points more than
//!   90 degrees away from it (the payload does not reverse; such readings are oscillation or
//!   noise). It starts from `initial_yaw`. y^B = e3 x x^B.
//! - **Signs in eq 49's enabled law.** Here, as in the whole workspace, F_F is the force the
//!   follower's cable exerts *on the payload*, and the command goes into eq 53, whose thrust
//!   T = (F + m g e3 + m v_d') . R e3 makes the UAV feel F_cmd - F_F horizontally. Taken literally,
//!   F_cmd = k_F1 v + F^_Fx cancels the cable's pull on the follower, so the follower is not
//!   dragged along: it resists (with a stiff coupling the payload stops accelerating,
//!   F_Fx -> -F_Lx), the opposite of the objective F_Fx -> 0 (eq 44'); and +k_F1 v is a negative
//!   damping of the follower/cable mode (the 1-D tow of the tests diverges with it). We use
//!   F_cmd = -(F^_Fx + k_F1 v^_Fx): the follower thrusts along the cable's pull, which doubles the
//!   restoring stiffness between it and c2 and drives F_Fx toward 0, and the velocity term damps
//!   the mode. The price is a steady drag of about k_F1 v / 2 on the payload at cruise (0.02 N at
//!   1 m/s with the experiment's k_F1 0.04).
//! - **p_dx** is the follower's horizontal position latched when the trigger switches to disabled.
//!   The disabled law uses k_F2 x^B . (p_d - p_F): the difference projected on the current axis
//!   estimate, which equals projecting both positions but does not jump when the axis rotates.
//!   The trigger starts disabled (eq 48: T^dis covers [0, t_0^en)) latched at the first position.
//! - **y** (eq 51's lean). y = l2 sin th_y with cos th_y = (m_p g / 2)/|F^_F| is the cable's tilt
//!   when F_Fx = 0 and the vertical share is m_p g/2; the exact geometry of the same quantity is the
//!   lateral component of the cable's direction, y = l2 F^_Fy / |F^_F| (the cable runs from c2 to
//!   the UAV along F_F). We use that form: it is signed (the side the cable leans), smooth through
//!   F^_Fy = 0, and not polluted by a longitudinal tilt.
//! - y_d = l2 sin th_yd with tan th_yd = a_n / g, a_n = v^2 kappa (signed, so y_d lies on the
//!   centre's side) and F_n = (m_p / 2) a_n, with v = v^_Fx as the paper says and kappa from
//!   [`crate::curvature`]. k_d is the configured value (the paper's 13.6 equals
//!   m_p g / (2 l2 cos th_yd) at th_yd = 0 for the simulation payload); e' is a low-pass filtered
//!   difference quotient.

use crate::check::{fields, InvalidParameter};
use crate::curvature::{CurvatureConfig, CurvatureError, CurvatureEstimate, CurvatureEstimator};
use crate::formation_control::{FormationError, FormationGains};
use nalgebra::{Vector2, Vector3};

/// Errors of the follower controller.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FollowerControlError {
    #[error("follower controller parameter `{name}` = {value} is invalid: {reason}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    #[error("follower controller input `{0}` is not finite")]
    NonFinite(&'static str),
    #[error("follower controller input `dt` = {0} must be > 0")]
    NonPositiveDt(f64),
    #[error(transparent)]
    Curvature(#[from] CurvatureError),
    #[error(transparent)]
    Formation(#[from] FormationError),
}

impl InvalidParameter for FollowerControlError {
    fn invalid(name: &'static str, value: f64, reason: &'static str) -> Self {
        Self::InvalidParameter {
            name,
            value,
            reason,
        }
    }
}

/// Gains and thresholds of eqs 45-51.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FollowerGains {
    /// Velocity gain of the enabled law (eq 49) [N s/m].
    pub k_f1: f64,
    /// Position gain of the disabled law (eq 49) [N/m].
    pub k_f2: f64,
    /// Desired stiffness (eq 51) [N/m].
    pub k_d: f64,
    /// Desired damping (eq 51) [N s/m].
    pub b_d: f64,
    /// Desired inertia (eq 51) \[kg\].
    pub m_d: f64,
    /// Trigger enables when |F^_Fx| reaches this \[N\] (eqs 45-46).
    pub f_upper: f64,
    /// Trigger disables when |F^_Fx| falls to this \[N\] (eq 45).
    pub f_lower: f64,
}

impl FollowerGains {
    /// Simulation: k_F1 1, k_F2 3, k_d 13.6, b_d 2.0, M_d 1.5, F_upper 0.3, F_lower 0.2.
    pub fn simulation() -> Self {
        Self {
            k_f1: 1.0,
            k_f2: 3.0,
            k_d: 13.6,
            b_d: 2.0,
            m_d: 1.5,
            f_upper: 0.3,
            f_lower: 0.2,
        }
    }

    /// Experiment: k_F1 0.04, k_F2 4, k_d 12.26, b_d 2.0, M_d 2, F_upper 0.3, F_lower 0.25.
    pub fn experiment() -> Self {
        Self {
            k_f1: 0.04,
            k_f2: 4.0,
            k_d: 12.26,
            b_d: 2.0,
            m_d: 2.0,
            f_upper: 0.3,
            f_lower: 0.25,
        }
    }

    /// Positive gains, 0 <= F_lower < F_upper (the hysteresis band that rules out Zeno switching).
    pub fn validate(&self) -> Result<(), FollowerControlError> {
        FollowerControlError::positive(fields!(self, k_f1, k_f2, k_d, b_d, m_d, f_upper))?;
        FollowerControlError::non_negative(fields!(self, f_lower))?;
        if self.f_lower >= self.f_upper {
            return Err(FollowerControlError::InvalidParameter {
                name: "f_lower",
                value: self.f_lower,
                reason: "must be below f_upper",
            });
        }
        Ok(())
    }
}

/// The physical constants the follower law uses: its own mass m_F, the payload mass m_p, its cable
/// length l2 and gravity g.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FollowerPhysical {
    pub m_f: f64,
    pub m_p: f64,
    pub l2: f64,
    pub g: f64,
}

impl FollowerPhysical {
    /// Simulation: RotorS hummingbird (0.68 kg), m_p 0.5, l2 0.18, g 9.81.
    pub fn simulation() -> Self {
        Self {
            m_f: 0.68,
            m_p: 0.5,
            l2: 0.18,
            g: 9.81,
        }
    }

    /// Experiment payload (m_p 0.5, l2 0.2). The paper does not give the F450's mass and the
    /// workspace flies the RotorS hummingbird in every scenario, so m_F stays 0.68 kg; set `m_f`
    /// for another airframe.
    pub fn experiment() -> Self {
        Self {
            m_f: 0.68,
            m_p: 0.5,
            l2: 0.2,
            g: 9.81,
        }
    }

    /// All positive.
    pub fn validate(&self) -> Result<(), FollowerControlError> {
        FollowerControlError::positive(fields!(self, m_f, m_p, l2, g))
    }

    /// m_p g / (2 l2 cos th_yd): the stiffness for which k_d y_d = F_n (eq 51's note).
    pub fn matched_stiffness(&self, theta_yd: f64) -> f64 {
        self.m_p * self.g / (2.0 * self.l2 * theta_yd.cos())
    }
}

/// Everything the follower controller is configured with.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FollowerControlConfig {
    pub gains: FollowerGains,
    pub physical: FollowerPhysical,
    pub curvature: CurvatureConfig,
    /// Initial estimate of x^B as a yaw angle from world +x \[rad\] (the payload's initial yaw,
    /// known from the setup before take-off).
    pub initial_yaw: f64,
    /// Below this horizontal speed the axis estimate is held [m/s].
    pub axis_min_speed: f64,
    /// Time constant of the axis low-pass \[s\] (0: follow the velocity direction directly).
    pub axis_tau: f64,
    /// Time constant of the low-pass on the difference quotient of e \[s\] (0: raw).
    pub e_dot_tau: f64,
    /// The formation term of a communicating follower ([`crate::formation_control`]), used
    /// when a link brings it the leader's broadcast; None (the paper's follower): never.
    #[serde(default)]
    pub formation: Option<FormationGains>,
}

impl FollowerControlConfig {
    /// Simulation gains and physical constants, default curvature fit, axis along world +x.
    pub fn simulation() -> Self {
        Self {
            gains: FollowerGains::simulation(),
            physical: FollowerPhysical::simulation(),
            curvature: CurvatureConfig::default(),
            initial_yaw: 0.0,
            axis_min_speed: 0.05,
            axis_tau: 0.1,
            e_dot_tau: 0.05,
            formation: None,
        }
    }

    /// Experiment gains and payload ([`FollowerPhysical::experiment`]).
    pub fn experiment() -> Self {
        Self {
            gains: FollowerGains::experiment(),
            physical: FollowerPhysical::experiment(),
            ..Self::simulation()
        }
    }

    /// Validates every part.
    pub fn validate(&self) -> Result<(), FollowerControlError> {
        self.gains.validate()?;
        self.physical.validate()?;
        self.curvature.validate()?;
        if !self.initial_yaw.is_finite() {
            return Err(FollowerControlError::InvalidParameter {
                name: "initial_yaw",
                value: self.initial_yaw,
                reason: "must be finite",
            });
        }
        FollowerControlError::positive(fields!(self, axis_min_speed))?;
        FollowerControlError::non_negative(fields!(self, axis_tau, e_dot_tau))?;
        if let Some(f) = &self.formation {
            f.validate()?;
        }
        Ok(())
    }
}

/// One update's inputs: the follower's own UKF estimates.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FollowerControlInput {
    /// Time \[s\] (must increase between updates).
    pub t: f64,
    /// Time since the previous update \[s\].
    pub dt: f64,
    /// Own position estimate, world \[m\].
    pub position: Vector3<f64>,
    /// Own velocity estimate, world [m/s].
    pub velocity: Vector3<f64>,
    /// F^_F: the force its cable exerts on the payload, world \[N\].
    pub force: Vector3<f64>,
}

/// One update's result.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FollowerControlOutput {
    /// (F_Fx, F_Fy) of eqs 49 and 51 in the follower's x^B estimate frame \[N\]: the force command
    /// for eq 53 (force on the payload convention).
    pub force: Vector2<f64>,
    /// The x^B estimate (unit, world horizontal).
    pub axis: Vector2<f64>,
    /// `force` in world horizontal coordinates \[N\].
    pub force_world_horizontal: Vector2<f64>,
    /// Whether the trigger is enabled (t in T^en, eq 47).
    pub triggered: bool,
    /// F^_F projected on the axis estimate and on y^B \[N\].
    pub f_hat_x: f64,
    pub f_hat_y: f64,
    /// v^_Fx: own velocity along the axis estimate [m/s].
    pub v_x: f64,
    /// Lean y, its set point y_d, e = y - y_d and the filtered e' (eq 51).
    pub y: f64,
    pub y_d: f64,
    pub e: f64,
    pub e_dot: f64,
    /// Signed curvature of the own path [1/m] and radius (capped) \[m\].
    pub kappa: f64,
    pub rho: f64,
    /// Normal acceleration a_n = v^2 kappa [m/s^2] and F_n = (m_p/2) a_n \[N\].
    pub a_n: f64,
    pub f_n: f64,
    /// Number of trigger switches so far.
    pub switches: u64,
}

/// The follower controller of eqs 45-51, with its trigger, latch, axis and e' filter state.
#[derive(Debug, Clone)]
pub struct FollowerController {
    config: FollowerControlConfig,
    curvature: CurvatureEstimator,
    axis: Vector2<f64>,
    enabled: bool,
    latch: Option<Vector2<f64>>,
    prev_e: Option<f64>,
    e_dot: f64,
    last_t: Option<f64>,
    switches: u64,
}

impl FollowerController {
    /// Validates the configuration and starts disabled, with the configured axis.
    pub fn new(config: FollowerControlConfig) -> Result<Self, FollowerControlError> {
        config.validate()?;
        Ok(Self {
            curvature: CurvatureEstimator::new(config.curvature)?,
            axis: Vector2::new(config.initial_yaw.cos(), config.initial_yaw.sin()),
            config,
            enabled: false,
            latch: None,
            prev_e: None,
            e_dot: 0.0,
            last_t: None,
            switches: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &FollowerControlConfig {
        &self.config
    }

    /// The current x^B estimate.
    pub fn axis(&self) -> Vector2<f64> {
        self.axis
    }

    /// Whether the trigger is enabled.
    pub fn triggered(&self) -> bool {
        self.enabled
    }

    /// The latest curvature estimate.
    pub fn curvature(&self) -> CurvatureEstimate {
        self.curvature.estimate()
    }

    /// One control update (eqs 45-51).
    pub fn update(
        &mut self,
        input: &FollowerControlInput,
    ) -> Result<FollowerControlOutput, FollowerControlError> {
        check_input(input)?;
        if let Some(t_prev) = self.last_t {
            if input.t <= t_prev {
                return Err(FollowerControlError::InvalidParameter {
                    name: "t",
                    value: input.t,
                    reason: "time must increase between updates",
                });
            }
        }
        self.last_t = Some(input.t);
        let FollowerGains {
            k_f1,
            k_f2,
            k_d,
            b_d,
            m_d,
            f_upper,
            f_lower,
        } = self.config.gains;
        let FollowerPhysical { m_f, m_p, l2, g } = self.config.physical;
        let dt = input.dt;
        let p = input.position.xy();
        let v_h = input.velocity.xy();

        self.update_axis(&v_h, dt);
        let ax = self.axis;
        let ay = Vector2::new(-ax.y, ax.x);
        let f_h = input.force.xy();
        let f_hat_x = ax.dot(&f_h);
        let f_hat_y = ay.dot(&f_h);
        let v_x = ax.dot(&v_h);

        // Eqs 45-48: hysteresis on |F^_Fx|.
        let latch = *self.latch.get_or_insert(p);
        if !self.enabled && f_hat_x.abs() >= f_upper {
            self.enabled = true;
            self.switches += 1;
        } else if self.enabled && f_hat_x.abs() <= f_lower {
            self.enabled = false;
            self.latch = Some(p);
            self.switches += 1;
        }
        let latch = if self.enabled {
            latch
        } else {
            self.latch.unwrap_or(p)
        };

        // Eq 49 (signs as argued in the module docs).
        let f_x = if self.enabled {
            -(f_hat_x + k_f1 * v_x)
        } else {
            k_f2 * ax.dot(&(latch - p))
        };

        // Eqs 50-51.
        let est = self.curvature.push(input.t, p)?;
        let kappa = if est.valid { est.kappa } else { 0.0 };
        let a_n = v_x * v_x * kappa;
        let f_n = 0.5 * m_p * a_n;
        let y_d = l2 * a_n / (a_n * a_n + g * g).sqrt();
        let f_norm = input.force.norm();
        let y = if f_norm > 1e-9 {
            l2 * f_hat_y / f_norm
        } else {
            0.0
        };
        let e = y - y_d;
        if let Some(e_prev) = self.prev_e {
            let raw = (e - e_prev) / dt;
            let alpha = dt / (self.config.e_dot_tau + dt);
            self.e_dot += alpha * (raw - self.e_dot);
        }
        self.prev_e = Some(e);
        let f_y = f_n - m_f / m_d * (b_d * self.e_dot + k_d * e);

        let force = Vector2::new(f_x, f_y);
        Ok(FollowerControlOutput {
            force,
            axis: ax,
            force_world_horizontal: ax * f_x + ay * f_y,
            triggered: self.enabled,
            f_hat_x,
            f_hat_y,
            v_x,
            y,
            y_d,
            e,
            e_dot: self.e_dot,
            kappa,
            rho: est.rho,
            a_n,
            f_n,
            switches: self.switches,
        })
    }

    fn update_axis(&mut self, v_h: &Vector2<f64>, dt: f64) {
        let speed = v_h.norm();
        if speed < self.config.axis_min_speed {
            return;
        }
        let dir = v_h / speed;
        if dir.dot(&self.axis) <= 0.0 {
            return;
        }
        let alpha = dt / (self.config.axis_tau + dt);
        let blended = self.axis + alpha * (dir - self.axis);
        let n = blended.norm();
        if n > 1e-9 {
            self.axis = blended / n;
        }
    }
}

fn check_input(input: &FollowerControlInput) -> Result<(), FollowerControlError> {
    let finite3 = |v: &Vector3<f64>| v.iter().all(|c| c.is_finite());
    if !input.t.is_finite() {
        return Err(FollowerControlError::NonFinite("t"));
    }
    if !input.dt.is_finite() {
        return Err(FollowerControlError::NonFinite("dt"));
    }
    if input.dt <= 0.0 {
        return Err(FollowerControlError::NonPositiveDt(input.dt));
    }
    if !finite3(&input.position) {
        return Err(FollowerControlError::NonFinite("position"));
    }
    if !finite3(&input.velocity) {
        return Err(FollowerControlError::NonFinite("velocity"));
    }
    if !finite3(&input.force) {
        return Err(FollowerControlError::NonFinite("force"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    struct OneDResult {
        f_rms_moving: f64,
        f_max_end: f64,
        switches: u64,
        min_dwell: f64,
        final_triggered: bool,
        switches_last_5s: u64,
        follower_speed_end: f64,
    }

    /// 1-D tow: the payload (mass m_p, linear drag c_p) is pulled by a constant leader force for
    /// 15 s, then released; the follower UAV (mass m_F) feels its thrust command minus the cable
    /// force; the cable's horizontal force is the taut cable's pendulum stiffness
    /// (m_p g / 2) / l2 times the horizontal offset (the axial stiffness is far larger, so the tilt
    /// sets the force). The follower's UKF is emulated by a first-order lag on the true force.
    /// `literal` replaces the enabled law by the literal +F^_Fx (without the velocity term, which
    /// makes it diverge) for comparison.
    fn tow(literal: bool) -> OneDResult {
        let cfg = FollowerControlConfig::simulation();
        let mut ctl = FollowerController::new(cfg).unwrap();
        let FollowerPhysical { m_f, m_p, l2, g } = cfg.physical;
        let k_cable = m_p * g / (2.0 * l2);
        let (c_p, f_leader, t_pull, t_end, dt, tau) = (1.0, 1.0, 15.0, 30.0, 1e-3, 0.05);
        let (mut xp, mut vp, mut xf, mut vf) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        let mut f_hat = 0.0;
        let mut sum_sq = 0.0;
        let mut n_moving = 0usize;
        let mut f_max_end: f64 = 0.0;
        let mut last_switch_t = f64::NEG_INFINITY;
        let mut min_dwell = f64::INFINITY;
        let mut prev_switches = 0;
        let mut switches_at_25 = 0;
        let steps = (t_end / dt) as usize;
        for k in 0..steps {
            let t = k as f64 * dt;
            let f_true = k_cable * (xf - xp);
            f_hat += dt / tau * (f_true - f_hat);
            let out = ctl
                .update(&FollowerControlInput {
                    t,
                    dt,
                    position: Vector3::new(xf, 0.0, 1.0),
                    velocity: Vector3::new(vf, 0.0, 0.0),
                    force: Vector3::new(f_hat, 0.0, 0.5 * m_p * g),
                })
                .unwrap();
            if out.switches != prev_switches {
                min_dwell = min_dwell.min(t - last_switch_t);
                last_switch_t = t;
                prev_switches = out.switches;
            }
            let mut u = out.force_world_horizontal.x;
            if literal && out.triggered {
                u = f_hat;
            }
            let fl = if t < t_pull { f_leader } else { 0.0 };
            let af = (u - f_true) / m_f;
            let ap = (fl + f_true - c_p * vp) / m_p;
            vf += af * dt;
            xf += vf * dt;
            vp += ap * dt;
            xp += vp * dt;
            if (2.0..t_pull).contains(&t) {
                sum_sq += f_true * f_true;
                n_moving += 1;
            }
            if t > 25.0 {
                f_max_end = f_max_end.max(f_true.abs());
            } else {
                switches_at_25 = out.switches;
            }
        }
        OneDResult {
            f_rms_moving: (sum_sq / n_moving as f64).sqrt(),
            f_max_end,
            switches: ctl.switches,
            min_dwell,
            final_triggered: ctl.triggered(),
            switches_last_5s: ctl.switches - switches_at_25,
            follower_speed_end: vf.abs(),
        }
    }

    #[test]
    fn longitudinal_law_drives_the_follower_force_toward_zero_without_zeno() {
        let r = tow(false);
        let resisting = tow(true);
        // The literal sign resists: the follower cancels the pull, and the cable force is the whole
        // drag-limited tow force; the reinterpreted law carries a fraction of it.
        assert!(
            resisting.f_rms_moving > 0.3,
            "literal rms {}",
            resisting.f_rms_moving
        );
        assert!(
            r.f_rms_moving < 0.5 * resisting.f_rms_moving,
            "rms {} vs literal {}",
            r.f_rms_moving,
            resisting.f_rms_moving
        );
        // The hysteresis band keeps a dwell time far above the 1 ms step, and the number of
        // switches is bounded (at most a few per second while towing, none once at rest).
        assert!(r.switches > 0);
        assert!(r.min_dwell > 0.05, "min dwell {}", r.min_dwell);
        assert!(r.switches < 5 * 15, "switches {}", r.switches);
        assert_eq!(r.switches_last_5s, 0);
        assert!(!r.final_triggered);
        // At rest the cable is vertical again and the follower still.
        assert!(r.f_max_end < cfg_lower(), "end force {}", r.f_max_end);
        assert!(
            r.follower_speed_end < 0.02,
            "end speed {}",
            r.follower_speed_end
        );
    }

    fn cfg_lower() -> f64 {
        FollowerGains::simulation().f_lower
    }

    fn input(t: f64, v: Vector3<f64>, f: Vector3<f64>) -> FollowerControlInput {
        FollowerControlInput {
            t,
            dt: 0.01,
            position: v * t,
            velocity: v,
            force: f,
        }
    }

    #[test]
    fn trigger_has_hysteresis_and_latches_the_position() {
        let mut ctl = FollowerController::new(FollowerControlConfig::simulation()).unwrap();
        let w = 0.5 * 0.5 * 9.81;
        let v = Vector3::new(0.5, 0.0, 0.0);
        let mut t = 0.0;
        let step = |ctl: &mut FollowerController, t: &mut f64, fx: f64| {
            *t += 0.01;
            ctl.update(&input(*t, v, Vector3::new(fx, 0.0, w))).unwrap()
        };
        assert!(!step(&mut ctl, &mut t, -0.25).triggered); // below F_upper: stays disabled
        let o = step(&mut ctl, &mut t, -0.3); // reaches F_upper
        assert!(o.triggered);
        // Enabled: thrust along the cable's pull (+0.3 N), damped by the velocity term (-0.5 N).
        assert!(
            (o.force.x - (0.3 - 1.0 * 0.5)).abs() < 1e-9,
            "{}",
            o.force.x
        );
        assert!(step(&mut ctl, &mut t, -0.25).triggered); // inside the band: stays enabled
        let o = step(&mut ctl, &mut t, -0.2); // falls to F_lower
        assert!(!o.triggered);
        assert_eq!(o.switches, 2);
        // Disabled: spring to the latched position, which the follower (moving on) leaves behind.
        let latched_x = o.axis.dot(&(v * t).xy());
        for _ in 0..10 {
            let o = step(&mut ctl, &mut t, 0.0);
            let expected = 3.0 * (latched_x - o.axis.dot(&(v * t).xy()));
            assert!((o.force.x - expected).abs() < 1e-9);
            assert!(o.force.x < 0.0);
        }
    }

    #[test]
    fn axis_follows_the_velocity_and_holds_when_slow_or_reversed() {
        let cfg = FollowerControlConfig {
            axis_tau: 0.0,
            ..FollowerControlConfig::simulation()
        };
        let mut ctl = FollowerController::new(cfg).unwrap();
        let w = Vector3::new(0.0, 0.0, 2.45);
        let dir = Vector3::new(0.6, 0.8, 0.0);
        let o = ctl.update(&input(0.01, dir * 0.5, w)).unwrap();
        assert!((o.axis - dir.xy()).norm() < 1e-12);
        let o = ctl.update(&input(0.02, dir * 0.01, w)).unwrap();
        assert!((o.axis - dir.xy()).norm() < 1e-12, "slow: held");
        let o = ctl.update(&input(0.03, -dir * 0.5, w)).unwrap();
        assert!((o.axis - dir.xy()).norm() < 1e-12, "reversed: held");
        // A force along y^B = e3 x x^B projects on f_hat_y only.
        let yb = Vector3::new(-0.8, 0.6, 0.0);
        let o = ctl.update(&input(0.04, dir * 0.5, w + yb * 0.4)).unwrap();
        assert!(o.f_hat_x.abs() < 1e-12 && (o.f_hat_y - 0.4).abs() < 1e-12);
    }

    #[test]
    fn transverse_law_on_a_circle_targets_the_centripetal_lean() {
        // The follower circles at radius 2 m, 1 m/s counter-clockwise, with the cable leaning exactly
        // as needed (F_y = m_p a_n / 2 toward the centre): e -> 0 and F_Fy -> F_n.
        let cfg = FollowerControlConfig {
            initial_yaw: std::f64::consts::FRAC_PI_2,
            ..FollowerControlConfig::simulation()
        };
        let FollowerPhysical { m_p, l2, g, .. } = cfg.physical;
        let mut ctl = FollowerController::new(cfg).unwrap();
        let (r, sp) = (2.0, 1.0);
        let w = sp / r;
        let a_n = sp * sp / r;
        let mut o = FollowerControlOutput::default();
        for k in 1..=600 {
            let t = 0.01 * k as f64;
            let (s, c) = (w * t).sin_cos();
            let pos = Vector3::new(r * c, r * s, 1.0);
            let vel = Vector3::new(-sp * s, sp * c, 0.0);
            let to_centre = Vector3::new(-c, -s, 0.0);
            let f = to_centre * (0.5 * m_p * a_n) + Vector3::new(0.0, 0.0, 0.5 * m_p * g);
            o = ctl
                .update(&FollowerControlInput {
                    t,
                    dt: 0.01,
                    position: pos,
                    velocity: vel,
                    force: f,
                })
                .unwrap();
        }
        assert!((o.rho - r).abs() < 0.05 * r, "rho {}", o.rho);
        assert!((o.a_n - a_n).abs() < 0.05 * a_n, "a_n {}", o.a_n);
        let y_expected = l2 * (a_n / g).atan().sin();
        assert!(
            (o.y - y_expected).abs() < 1e-3 * l2,
            "y {} vs {}",
            o.y,
            y_expected
        );
        assert!(o.e.abs() < 0.05 * y_expected, "e {}", o.e);
        assert!(
            (o.force.y - o.f_n).abs() < 0.02,
            "F_Fy {} F_n {}",
            o.force.y,
            o.f_n
        );
        assert!(o.f_n > 0.0, "centre is on the left, +y^B");
        // A cable leaning further out than required (y < y_d) makes the law push toward the centre.
        let mut ctl2 = ctl.clone();
        let t = 6.01;
        let (s, c) = (w * t).sin_cos();
        let o2 = ctl2
            .update(&FollowerControlInput {
                t,
                dt: 0.01,
                position: Vector3::new(r * c, r * s, 1.0),
                velocity: Vector3::new(-sp * s, sp * c, 0.0),
                force: Vector3::new(0.0, 0.0, 0.5 * m_p * g),
            })
            .unwrap();
        assert!(o2.e < 0.0 && o2.force.y > o2.f_n);
    }

    #[test]
    fn matched_stiffness_reproduces_the_paper_value() {
        // k_d = m_p g / (2 l2 cos th_yd) = 13.6 at th_yd = 0 for the simulation payload.
        let k = FollowerPhysical::simulation().matched_stiffness(0.0);
        assert!((k - 13.625).abs() < 1e-9);
        assert!((k - FollowerGains::simulation().k_d).abs() < 0.03);
    }

    #[test]
    fn invalid_configuration_and_input_are_rejected() {
        let mut c = FollowerControlConfig::simulation();
        c.gains.f_lower = 0.3;
        assert!(matches!(
            FollowerController::new(c),
            Err(FollowerControlError::InvalidParameter {
                name: "f_lower",
                ..
            })
        ));
        let mut c = FollowerControlConfig::simulation();
        c.physical.l2 = -1.0;
        assert!(FollowerController::new(c).is_err());
        let mut c = FollowerControlConfig::simulation();
        c.initial_yaw = f64::INFINITY;
        assert!(FollowerController::new(c).is_err());
        let mut c = FollowerControlConfig::experiment();
        c.physical.m_f = f64::NAN;
        assert!(FollowerController::new(c).is_err());
        let mut ctl = FollowerController::new(FollowerControlConfig::experiment()).unwrap();
        let mut i = FollowerControlInput {
            t: 0.0,
            dt: 0.01,
            ..FollowerControlInput::default()
        };
        i.force.x = f64::NAN;
        assert_eq!(
            ctl.update(&i),
            Err(FollowerControlError::NonFinite("force"))
        );
        i.force.x = 0.0;
        i.dt = 0.0;
        assert_eq!(
            ctl.update(&i),
            Err(FollowerControlError::NonPositiveDt(0.0))
        );
        i.dt = 0.01;
        assert!(ctl.update(&i).is_ok());
        assert!(ctl.update(&i).is_err(), "time must increase");
    }
}
