//! The two onboard computers. Each owns one UAV's estimators and controllers and is fed only that
//! UAV's sensors: the leader's `LeaderInputs` (own sensors plus the payload IMU) and the
//! reference; the follower's `FollowerInputs` (own sensors only). Nothing passes between the two
//! stacks except through the physics: the follower stack's methods cannot be handed the reference,
//! the payload IMU or anything of the leader's, because their signatures do not take them.
//!
//! Each stack has two rates: `outer` (estimators and the payload-level controller, sec. IV-V) and
//! `inner` (the geometric attitude controller, eqs 53-57, on the flight controller's attitude and
//! gyro samples).

use crate::error::BaselineError;
use crate::estimators::payload::{PayloadEstimate, PayloadUkf, PayloadUkfConfig};
use crate::estimators::uav_force::{UavCommand, UavForceConfig, UavForceEstimate, UavForceUkf};
use crate::follower_control::{
    FollowerControlConfig, FollowerControlInput, FollowerControlOutput, FollowerController,
};
use crate::geometric::{GeometricController, GeometricGains};
use crate::leader_control::{
    LeaderControlConfig, LeaderControlInput, LeaderControlOutput, LeaderController,
};
use crate::reference::{RefSample, Reference};
use nalgebra::{Vector2, Vector3};
use tandemlift_env::measurements::{FollowerInputs, LeaderInputs, UavMeasurements};
use tandemlift_env::rotor::Motors;
use tandemlift_env::{PayloadParams, QuadParams};

/// How an external command (a learned policy's action) enters a stack's payload-level force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ForceOverride {
    /// Use the stack's own controller.
    None,
    /// Replace the controller's horizontal force (payload frame of the stack's own estimate) [N].
    Replace(Vector2<f64>),
    /// Add to the controller's horizontal force [N].
    Residual(Vector2<f64>),
}

impl ForceOverride {
    fn apply(self, own: Vector2<f64>) -> Vector2<f64> {
        match self {
            ForceOverride::None => own,
            ForceOverride::Replace(f) => f,
            ForceOverride::Residual(df) => own + df,
        }
    }
}

/// Gains of the loop that turns a desired cable force into the UAV's thrust-vector command, plus
/// the flight-controller and estimator tuning the paper leaves open.
///
/// The paper's eq 53 commands T = (F + m g e3 + m v'_d) . R e3 and leaves v'_d open. With the
/// cable taut the horizontal cable force is F_h = (tension / l) e, e the UAV's horizontal offset
/// from its cable end: the UAV is a pendulum about that end (sqrt(m_p g / (2 l m)) = 4.5 rad/s for
/// the simulation payload) that eq 53 alone does not damp. The leader therefore builds v'_d as
/// `accel_ff_weight * a_c1_model + align_kp (e_d - e) - align_kd e'`, with e_d = l F_d / |F_d|
/// the offset at which the cable points along the desired force, e the measured offset, e' the
/// UAV's velocity relative to c1 and a_c1_model the acceleration of c1 that the desired force
/// (and, weighted by `ff_follower`, UKF 2's F_F) would give the rigid bar (eqs 28-29). In the
/// UAV's offset coordinate this gives m e'' = (k_c + m align_kp)(e_d - e) - m align_kd e', so
/// the force settles at F_d. The follower, which cannot sense c2, compares force directions and
/// damps against its low-passed own velocity.
///
/// Why the defaults. They are the loop hand-tuned first, for the paper's published gains
/// ([`crate::gains::GainChoice::Paper`]); the default baseline ([`crate::gains::GainSet`],
/// `Tuned`) overrides `align_kp`, `align_kd`, `attitude_wn` and the UKF tuning with the values
/// of its gain search. Leader UKF 1's force estimate lags the true force by about 0.18 s with
/// `force_process` 0.3 / `uav_velocity_process` 0.1, and the UAV-to-cable-end relative mode is
/// ~9.7 rad/s (sqrt(k_c (1/m_U + 1/m_eff)), k_c = tension / l = 13.6 N/m, m_eff ~0.2 kg for the
/// bar end). With the paper's gains the bar yaws in a ~10 rad/s limit cycle; fed ground truth
/// instead of the UKFs' estimates (`ClosedLoop::use_true_estimates`) the same gains track w with
/// eta2 ~0.09 rad/s, so the cycle needs the estimators' lag inside the k_w = 11 loop. Measured
/// alternatives with the paper's gains (paper sensors):
/// - `align_kd` 20, `align_kp` 10, `motor_model` on: on `figure8` seeds 0-1 eta2 ~1.5 -> ~1.1
///   rad/s and the follower UKF's force error ~1.4 -> ~0.8 N, `S`/`U` errors roughly halved, but
///   y_e 0.62 -> 1.0-1.2 m and new failures (noise1 seed 1, U seed 2, switch seed 3); with
///   `align_kp` 8 switch seeds 0-1 fail instead. Not adopted: the regression gate forbids new
///   failures.
/// - more damping (`align_kd` 25-40) kills the limit cycle (force errors 0.2 N) but the leader
///   then trails c1 instead of leading it, no longer realises its commanded force, and the bar
///   drifts into a steady sideslip (y_e 1.2-1.6 m). Ground truth fed to both stacks shows the
///   same sideslip with the paper's gains (y_e 1.5 m): the follower law cannot hold
///   v_c2,y = 0 because its only axis estimate is its own velocity direction, which sideslips
///   with it. The tuned follower gains (stiffer k_d, heavier M_d) hold it.
/// - `accel_ff_weight` > 0 stiffens the relative mode but asks for end accelerations of
///   F / m_eff (35 m/s^2 at 7 N) and tips the leader over within a second.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableLoopGains {
    /// Leader: stiffness of the cable-alignment term [1/s^2].
    pub align_kp: f64,
    /// Leader: damping of the UAV's velocity relative to its cable end [1/s].
    pub align_kd: f64,
    /// Follower: stiffness of its force-direction alignment term [1/s^2].
    pub follower_align_kp: f64,
    /// Follower: damping against its low-passed own velocity [1/s].
    pub follower_align_kd: f64,
    /// Altitude PD holding each UAV at z_r + l [1/s^2].
    pub altitude_kp: f64,
    /// Altitude damping [1/s].
    pub altitude_kd: f64,
    /// Time constant of the follower's low-passed own velocity, its stand-in for the velocity of
    /// c2 that it cannot sense [s].
    pub follower_velocity_tau: f64,
    /// Weight of the leader's model feed-forward a_c1_model (0 disables). UKF 2's own a_c1 is
    /// not used: its 3 rad/s bandwidth makes it a lagging positive feedback (the hover check
    /// spun up with it).
    pub accel_ff_weight: f64,
    /// Weight of UKF 2's F_F estimate inside a_c1_model (0: the leader's own force only). F_F is
    /// computed as m_p a_p - F_L (eq 34), so it echoes UKF 1's lagging F_L.
    pub ff_follower: f64,
    /// Leader's measured offset e: blend in [0, 1] between UKF 2's p_L - p_c1 (0) and
    /// l F^_L / |F^_L| from UKF 1 (1), the same quantity before UKF 2's smoothing.
    pub offset_source: f64,
    /// Roll/pitch natural frequency of the geometric attitude loop [rad/s]: k_R = J w_n^2,
    /// k_W = 2 zeta w_n J (yaw keeps [`GeometricGains::default`]).
    pub attitude_wn: f64,
    /// Roll/pitch damping ratio of the attitude loop.
    pub attitude_zeta: f64,
    /// Force random walk of leader UKF 1 and the follower UKF [N/sqrt(s)].
    pub force_process: f64,
    /// Velocity process noise of leader UKF 1 and the follower UKF [m/s/sqrt(s)].
    pub uav_velocity_process: f64,
    /// UKF 2 position process noise [m/sqrt(s)].
    pub p1_position_process: f64,
    /// UKF 2 velocity process noise [m/s/sqrt(s)].
    pub p1_velocity_process: f64,
    /// UKF 2 acceleration random walk [m/s^2/sqrt(s)].
    pub p1_accel_process: f64,
    /// UKF 2 low-pass time constant of the payload rate w [s].
    pub p1_rate_tau: f64,
    /// UKF 2 low-pass time constant of w' [s].
    pub p1_rate_dot_tau: f64,
    /// Leader: weight of the desired acceleration of c1 (from v_d, w_d and their derivatives).
    pub track_ff: f64,
    /// Leader: gain on the error between the velocity c1 should have and the UAV's own [1/s].
    pub track_kv: f64,
    /// Leader: low-pass time constant of UKF 2's F_Fy before the feed-forward of eq 43 [s].
    pub ff_follower_tau: f64,
    /// Feed-forward of the desired body rate from R_d's finite difference in the geometric
    /// controller. The outer loop changes the thrust-vector command in 10 ms steps, so the
    /// finite difference turns each step into a rate spike.
    pub attitude_rate_ff: bool,
    /// Feed the UKFs (the process input T of eq 30) the thrust of the UAV's own model of its
    /// motors (`tandemlift_env::rotor::Motors`: first-order speed lag, f = k w^2 of eq 57, driven
    /// by the rotor commands the stack itself sends) instead of the commanded thrust. The
    /// commanded thrust leads the real one by the 12.5 ms motor lag and ignores saturation; that
    /// model error lands in the force estimate, which absorbs whatever v' the thrust does not
    /// explain. Measured on `figure8` seeds 0-1: eta2 1.59 -> 1.36 rad/s, follower F_Fx error
    /// 1.41 -> 1.01 N at the default alignment gains, but switch seeds 0-1, noise3 seed 1 and U
    /// seed 1 then fail, so it is off by default.
    pub motor_model: bool,
}

impl Default for CableLoopGains {
    fn default() -> Self {
        Self {
            align_kp: 6.0,
            align_kd: 14.0,
            follower_align_kp: 3.0,
            follower_align_kd: 3.0,
            altitude_kp: 6.0,
            altitude_kd: 4.0,
            follower_velocity_tau: 0.5,
            accel_ff_weight: 0.0,
            offset_source: 0.0,
            attitude_wn: 20.0,
            attitude_zeta: 0.71,
            force_process: 0.3,
            ff_follower: 1.0,
            uav_velocity_process: 0.1,
            p1_position_process: 0.01,
            p1_velocity_process: 0.05,
            p1_accel_process: 0.3,
            p1_rate_tau: 0.03,
            p1_rate_dot_tau: 0.1,
            track_ff: 0.0,
            track_kv: 0.0,
            ff_follower_tau: 3.0,
            attitude_rate_ff: false,
            motor_model: false,
        }
    }
}

/// The flight controller of one UAV: the geometric controller on the latest attitude and gyro
/// samples, tracking the thrust-vector command set by the outer loop.
#[derive(Debug, Clone)]
struct FlightController {
    geo: GeometricController,
    hover_speed: f64,
    force_cmd: Vector3<f64>,
    accel_ff: Vector3<f64>,
    yaw_d: f64,
    thrust_sum: f64,
    thrust_count: usize,
    last_thrust: f64,
    /// The UAV's own model of its motors, driven by the speed commands it sends (see
    /// [`CableLoopGains::motor_model`]).
    motors: Motors,
    motor_model: bool,
}

impl FlightController {
    /// A flight controller hovering its UAV with half the payload's weight on its cable.
    fn new(
        quad: &QuadParams,
        payload_mass: f64,
        gravity: f64,
        gains: &CableLoopGains,
    ) -> Result<Self, BaselineError> {
        let force0 = Vector3::new(0.0, 0.0, 0.5 * payload_mass * gravity);
        let hover_thrust = quad.mass * gravity + force0.z;
        let mut geo = GeometricGains::default();
        for i in 0..2 {
            geo.k_r[i] = quad.inertia[i] * gains.attitude_wn.powi(2);
            geo.k_omega[i] = 2.0 * gains.attitude_zeta * gains.attitude_wn * quad.inertia[i];
        }
        geo.rate_feedforward = gains.attitude_rate_ff;
        Ok(Self {
            geo: GeometricController::new(quad, geo)?,
            hover_speed: (hover_thrust / 4.0 / quad.motor_constant).sqrt(),
            force_cmd: force0,
            accel_ff: Vector3::zeros(),
            yaw_d: 0.0,
            thrust_sum: 0.0,
            thrust_count: 0,
            last_thrust: hover_thrust,
            motors: Motors::new(quad, (hover_thrust / 4.0 / quad.motor_constant).sqrt()),
            motor_model: gains.motor_model,
        })
    }

    /// Rotor speed commands; before the first attitude sample, hover speed on every rotor.
    fn step(&mut self, dt: f64, meas: &UavMeasurements) -> Result<[f64; 4], BaselineError> {
        let (Some(att), Some(gyro)) = (meas.attitude, meas.gyro) else {
            return Ok([self.hover_speed; 4]);
        };
        let out = self.geo.update(
            dt,
            &att.value,
            &gyro.value,
            &self.force_cmd,
            &self.accel_ff,
            self.yaw_d,
        )?;
        let realised = if self.motor_model {
            let f = self.motors.step(dt, out.rotor_speeds);
            self.motors.wrench(f).0
        } else {
            out.thrust
        };
        self.thrust_sum += realised;
        self.thrust_count += 1;
        self.last_thrust = realised;
        Ok(out.rotor_speeds)
    }

    /// Mean thrust since the last call (the estimators' process input): the motor model's
    /// realised thrust, or the commanded one when `motor_model` is off.
    fn take_mean_thrust(&mut self) -> f64 {
        let t = if self.thrust_count > 0 {
            self.thrust_sum / self.thrust_count as f64
        } else {
            self.last_thrust
        };
        self.thrust_sum = 0.0;
        self.thrust_count = 0;
        t
    }
}

fn uav_ukf_config(quad: &QuadParams, gravity: f64, gains: &CableLoopGains) -> UavForceConfig {
    let mut c = UavForceConfig::for_quad(quad, gravity);
    c.force_process = gains.force_process;
    c.velocity_process = gains.uav_velocity_process;
    c
}

fn unit_or(v: &Vector3<f64>, fallback: Vector3<f64>) -> Vector3<f64> {
    let n = v.norm();
    if n > 1e-9 {
        v / n
    } else {
        fallback
    }
}

fn horizontal(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.x, v.y, 0.0)
}

/// What the leader stack computed at its last outer step (for traces and observations).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LeaderTelemetry {
    pub reference: RefSample,
    pub control: Option<LeaderControlOutput>,
    pub own: Option<UavForceEstimate>,
    pub payload: Option<PayloadEstimate>,
    /// The horizontal force the leader commanded, payload frame of its estimate [N].
    pub force_cmd: Vector2<f64>,
}

/// The leader's onboard computer: leader UKF 1 and 2, backstepping, flight controller.
pub struct LeaderStack {
    ukf1: UavForceUkf,
    ukf2: PayloadUkf,
    control: LeaderController,
    fc: FlightController,
    gains: CableLoopGains,
    /// References with the time each takes effect, in order; the leader may change its
    /// reference in flight (Simulation 2).
    references: Vec<(f64, Box<dyn Reference>)>,
    payload: PayloadParams,
    gravity: f64,
    z_uav: f64,
    ff_y_filtered: Option<f64>,
    telemetry: LeaderTelemetry,
}

impl LeaderStack {
    pub fn new(
        quad: &QuadParams,
        payload: &PayloadParams,
        gravity: f64,
        control: LeaderControlConfig,
        reference: Box<dyn Reference>,
        altitude: f64,
        gains: CableLoopGains,
    ) -> Result<Self, BaselineError> {
        Ok(Self {
            ukf1: UavForceUkf::new(uav_ukf_config(quad, gravity, &gains))?,
            ukf2: PayloadUkf::new({
                let mut c = PayloadUkfConfig::for_payload(payload, gravity);
                c.position_process = gains.p1_position_process;
                c.velocity_process = gains.p1_velocity_process;
                c.accel_process = gains.p1_accel_process;
                c.rate_filter_tau = gains.p1_rate_tau;
                c.rate_derivative_tau = gains.p1_rate_dot_tau;
                c
            })?,
            control: LeaderController::new(control)?,
            fc: FlightController::new(quad, payload.mass, gravity, &gains)?,
            gains,
            references: vec![(0.0, reference)],
            payload: payload.clone(),
            gravity,
            z_uav: altitude + payload.cable_leader,
            ff_y_filtered: None,
            telemetry: LeaderTelemetry::default(),
        })
    }

    /// From time `t` on, follow `reference` (its own time starts at 0 at `t`).
    pub fn schedule_reference(&mut self, t: f64, reference: Box<dyn Reference>) {
        self.references.push((t, reference));
    }

    /// The active reference's sample at time `t`.
    pub fn reference_at(&self, t: f64) -> RefSample {
        let (t0, r) = self
            .references
            .iter()
            .rev()
            .find(|(t0, _)| *t0 <= t)
            .unwrap_or(&self.references[0]);
        let mut s = r.sample(t - t0);
        s.t = t;
        s
    }

    /// End time of the last scheduled reference [s].
    pub fn reference_end(&self) -> f64 {
        self.references
            .iter()
            .map(|(t0, r)| t0 + r.duration())
            .fold(0.0, f64::max)
    }

    pub fn telemetry(&self) -> &LeaderTelemetry {
        &self.telemetry
    }

    /// Outer step at time `t`: estimators, backstepping, and the thrust-vector command.
    pub fn outer(
        &mut self,
        t: f64,
        dt: f64,
        inputs: &LeaderInputs,
        action: ForceOverride,
    ) -> Result<&LeaderTelemetry, BaselineError> {
        let thrust = self.fc.take_mean_thrust();
        self.telemetry.reference = self.reference_at(t);
        let own = self
            .ukf1
            .step(dt, &UavCommand::thrust(thrust), &inputs.own)?;
        self.telemetry.own = own;
        let Some(own) = own else {
            return Ok(&self.telemetry);
        };
        let payload = self.ukf2.step(dt, &own, &inputs.payload_imu)?;
        self.telemetry.payload = payload;
        let Some(pe) = payload else {
            return Ok(&self.telemetry);
        };
        self.command(dt, &own, &pe, action)
    }

    /// Ablation only: the outer step at time `t` on estimates handed in by the caller instead
    /// of those of UKF 1 and 2, which are not run. `ClosedLoop::use_true_estimates` feeds it
    /// ground truth to separate the estimators' share of the tracking error from the
    /// controllers' and the plant's; it breaks the stack's isolation by design, so nothing
    /// else calls it.
    pub fn outer_with_estimates(
        &mut self,
        t: f64,
        dt: f64,
        own: &UavForceEstimate,
        pe: &PayloadEstimate,
        action: ForceOverride,
    ) -> Result<&LeaderTelemetry, BaselineError> {
        self.fc.take_mean_thrust();
        self.telemetry.reference = self.reference_at(t);
        self.telemetry.own = Some(*own);
        self.telemetry.payload = Some(*pe);
        self.command(dt, own, pe, action)
    }

    /// Backstepping (eqs 42-44) on the estimates, then the thrust-vector command (eq 53).
    fn command(
        &mut self,
        dt: f64,
        own: &UavForceEstimate,
        pe: &PayloadEstimate,
        action: ForceOverride,
    ) -> Result<&LeaderTelemetry, BaselineError> {
        let reference = self.telemetry.reference;
        let (c, s) = (pe.theta.cos(), pe.theta.sin());
        let x_b = Vector3::new(c, s, 0.0);
        let y_b = Vector3::new(-s, c, 0.0);
        let ctrl = self.control.update(&LeaderControlInput {
            reference,
            p_c2: pe.p_c2.xy(),
            theta: pe.theta,
            omega: pe.omega,
            v: pe.v,
            f_follower_y: {
                let raw = pe.follower_force.dot(&y_b);
                let a = (dt / self.gains.ff_follower_tau.max(dt)).min(1.0);
                let f = self.ff_y_filtered.map_or(raw, |f| f + a * (raw - f));
                self.ff_y_filtered = Some(f);
                f
            },
        })?;
        let f_xy = action.apply(ctrl.force);
        self.telemetry.control = Some(ctrl);
        self.telemetry.force_cmd = f_xy;

        let force = x_b * f_xy.x
            + y_b * f_xy.y
            + Vector3::new(0.0, 0.0, 0.5 * self.payload.mass * self.gravity);
        let g = &self.gains;
        let pp = &self.payload;
        let ff_hat = pe.follower_force;
        let (ffx, ffy) = (
            ff_hat.dot(&x_b) * g.ff_follower,
            ff_hat.dot(&y_b) * g.ff_follower,
        );
        let half = 0.5 * pp.length;
        let w_dot = half / pp.izz * (f_xy.y - ffy);
        let a_c1_model = x_b * ((f_xy.x + ffx) / pp.mass - half * pe.omega * pe.omega)
            + y_b * ((f_xy.y + ffy) / pp.mass + half * w_dot);
        let e_d = horizontal(&(self.payload.cable_leader * unit_or(&force, Vector3::z())));
        let e_f = horizontal(&(self.payload.cable_leader * unit_or(&own.force, Vector3::z())));
        let e_p = horizontal(&(own.position - pe.p_c1));
        let e = e_p + (e_f - e_p) * g.offset_source;
        let e_dot = horizontal(&(own.velocity - pe.v_c1));
        // The velocity and acceleration c1 should have if the bar moved as the kinematic
        // controller asks (speed v_d along x^B, yaw rate w_d): v_c1 = v_d x^B + w_d L y^B.
        let len = pp.length;
        let v_c1_des = x_b * ctrl.v_d + y_b * (ctrl.w_d * len);
        let a_c1_des = x_b * (ctrl.v_d_dot - len * ctrl.w_d * pe.omega)
            + y_b * (ctrl.v_d * pe.omega + len * ctrl.w_d_dot);
        let mut accel = g.accel_ff_weight * a_c1_model + g.align_kp * (e_d - e)
            - g.align_kd * e_dot
            + g.track_ff * a_c1_des
            + g.track_kv * horizontal(&(v_c1_des - own.velocity));
        accel.z = g.altitude_kp * (self.z_uav - own.position.z) - g.altitude_kd * own.velocity.z;
        self.fc.force_cmd = force;
        self.fc.accel_ff = accel;
        Ok(&self.telemetry)
    }

    /// Inner step: rotor speed commands from the flight controller.
    pub fn inner(&mut self, dt: f64, inputs: &LeaderInputs) -> Result<[f64; 4], BaselineError> {
        self.fc.step(dt, &inputs.own)
    }
}

/// What the follower stack computed at its last outer step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FollowerTelemetry {
    pub own: Option<UavForceEstimate>,
    pub control: Option<FollowerControlOutput>,
    /// The horizontal force it commanded, in its own estimate of the payload frame [N].
    pub force_cmd: Vector2<f64>,
}

/// The follower's onboard computer: its UKF, the triggered switching and impedance laws, its
/// flight controller. It never sees the reference, the payload IMU or anything of the leader's.
pub struct FollowerStack {
    ukf: UavForceUkf,
    control: FollowerController,
    fc: FlightController,
    gains: CableLoopGains,
    payload_mass: f64,
    cable: f64,
    gravity: f64,
    z_uav: f64,
    slow_velocity: Option<Vector3<f64>>,
    telemetry: FollowerTelemetry,
}

impl FollowerStack {
    pub fn new(
        quad: &QuadParams,
        payload: &PayloadParams,
        gravity: f64,
        control: FollowerControlConfig,
        altitude: f64,
        gains: CableLoopGains,
    ) -> Result<Self, BaselineError> {
        Ok(Self {
            ukf: UavForceUkf::new(uav_ukf_config(quad, gravity, &gains))?,
            control: FollowerController::new(control)?,
            fc: FlightController::new(quad, payload.mass, gravity, &gains)?,
            gains,
            payload_mass: payload.mass,
            cable: payload.cable_follower,
            gravity,
            z_uav: altitude + payload.cable_follower,
            slow_velocity: None,
            telemetry: FollowerTelemetry::default(),
        })
    }

    pub fn telemetry(&self) -> &FollowerTelemetry {
        &self.telemetry
    }

    /// Outer step at time `t`: its UKF, the follower laws, and the thrust-vector command.
    pub fn outer(
        &mut self,
        t: f64,
        dt: f64,
        inputs: &FollowerInputs,
        action: ForceOverride,
    ) -> Result<&FollowerTelemetry, BaselineError> {
        let thrust = self.fc.take_mean_thrust();
        let own = self
            .ukf
            .step(dt, &UavCommand::thrust(thrust), &inputs.own)?;
        self.telemetry.own = own;
        let Some(own) = own else {
            return Ok(&self.telemetry);
        };
        self.command(t, dt, &own, action)
    }

    /// Ablation only: the outer step on an estimate of its own UAV handed in by the caller
    /// instead of its UKF's (see [`LeaderStack::outer_with_estimates`]). The follower law still
    /// takes the payload axis from this UAV's own velocity.
    pub fn outer_with_estimate(
        &mut self,
        t: f64,
        dt: f64,
        own: &UavForceEstimate,
        action: ForceOverride,
    ) -> Result<&FollowerTelemetry, BaselineError> {
        self.fc.take_mean_thrust();
        self.telemetry.own = Some(*own);
        self.command(t, dt, own, action)
    }

    /// The follower laws (eqs 45-51) on its estimate, then the thrust-vector command (eq 53).
    fn command(
        &mut self,
        t: f64,
        dt: f64,
        own: &UavForceEstimate,
        action: ForceOverride,
    ) -> Result<&FollowerTelemetry, BaselineError> {
        let own = *own;
        let ctrl = self.control.update(&FollowerControlInput {
            t,
            dt,
            position: own.position,
            velocity: own.velocity,
            force: own.force,
        })?;
        let f_xy = action.apply(ctrl.force);
        self.telemetry.control = Some(ctrl);
        self.telemetry.force_cmd = f_xy;
        let x_b = Vector3::new(ctrl.axis.x, ctrl.axis.y, 0.0);
        let y_b = Vector3::new(-ctrl.axis.y, ctrl.axis.x, 0.0);
        let force = x_b * f_xy.x
            + y_b * f_xy.y
            + Vector3::new(0.0, 0.0, 0.5 * self.payload_mass * self.gravity);

        // The follower cannot sense c2; its cable points along its own force estimate, so the
        // alignment term compares directions, and its low-passed velocity stands in for c2's.
        let g = &self.gains;
        let alpha = (dt / g.follower_velocity_tau).min(1.0);
        let slow = match self.slow_velocity {
            Some(s) => s + alpha * (own.velocity - s),
            None => own.velocity,
        };
        self.slow_velocity = Some(slow);
        let dir_error = unit_or(&force, Vector3::z()) - unit_or(&own.force, Vector3::z());
        let mut accel = horizontal(
            &(g.follower_align_kp * self.cable * dir_error
                + g.follower_align_kd * (slow - own.velocity)),
        );
        accel.z = g.altitude_kp * (self.z_uav - own.position.z) - g.altitude_kd * own.velocity.z;
        self.fc.force_cmd = force;
        self.fc.accel_ff = accel;
        Ok(&self.telemetry)
    }

    /// Inner step: rotor speed commands from the flight controller.
    pub fn inner(&mut self, dt: f64, inputs: &FollowerInputs) -> Result<[f64; 4], BaselineError> {
        self.fc.step(dt, &inputs.own)
    }
}
