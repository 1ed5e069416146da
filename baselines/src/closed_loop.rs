//! The closed loop: the plant with its sensors and disturbances, and the two onboard stacks, each
//! fed only its own UAV's sensors. One outer period (estimators and payload-level control) is the
//! unit of progress; inside it the physics runs at its own step and the flight controllers at
//! theirs.

use crate::error::BaselineError;
use crate::leader_control::tracking_errors;
use crate::metrics::Metrics;
use crate::minsnap::MinSnap;
use crate::reference::Reference;
use crate::scenarios::{ScenarioSpec, Timing};
use crate::stack::{FollowerStack, FollowerTelemetry, ForceOverride, LeaderStack, LeaderTelemetry};
use crate::trace::{Trace, TraceRow};
use nalgebra::{Vector2, Vector3};
use tandemlift_env::plant::InitialPose;
use tandemlift_env::sim::Sim;
use tandemlift_env::{GroundTruth, UavId};

/// Limits past which a run is ended as failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FailureLimits {
    /// Distance of c2 from its reference [m].
    pub max_tracking_error: f64,
    /// Time a cable may stay slack without interruption [s].
    pub max_slack_time: f64,
    /// Tilt of a UAV's thrust axis from vertical [rad].
    pub max_tilt: f64,
}

impl Default for FailureLimits {
    fn default() -> Self {
        Self {
            max_tracking_error: 5.0,
            max_slack_time: 0.5,
            max_tilt: 60f64.to_radians(),
        }
    }
}

/// A run of the baseline (or of a baseline with one stack's force overridden by a policy).
pub struct ClosedLoop {
    scenario: String,
    seed: u64,
    sim: Sim,
    leader: LeaderStack,
    follower: FollowerStack,
    timing: Timing,
    end_time: f64,
    limits: FailureLimits,
    slack_since: [Option<f64>; 2],
    trace: Trace,
    record: bool,
    failure: Option<String>,
}

impl ClosedLoop {
    /// Builds the plant at the reference's start and both stacks; `seed` fixes every random
    /// stream (sensor noise, disturbances).
    pub fn new(spec: &ScenarioSpec, seed: u64) -> Result<Self, BaselineError> {
        spec.env.validate()?;
        if spec.timing.outer_steps == 0 || spec.timing.inner_steps == 0 {
            return Err(BaselineError::Invalid {
                field: "timing".into(),
                reason: "outer_steps and inner_steps must be at least 1".into(),
            });
        }
        let first = spec.reference.build()?;
        let start = first.sample(0.0);
        let init = InitialPose {
            c2: Vector3::new(start.p.x, start.p.y, spec.altitude),
            yaw: start.theta,
        };
        let sim = Sim::new(&spec.env, init, seed)?;
        let plant = &spec.env.plant;
        let gains = spec.cable_loop;
        // The stacks' models carry the scenario's nominal parameters. The follower's initial
        // estimate of the payload axis is the heading it was set down with before take-off.
        let mut leader_cfg = spec.leader;
        leader_cfg.payload.mass = plant.payload.mass;
        leader_cfg.payload.i_zz = plant.payload.izz;
        leader_cfg.payload.length = plant.payload.length;
        let mut follower_cfg = spec.follower;
        follower_cfg.physical.m_f = plant.follower.mass;
        follower_cfg.physical.m_p = plant.payload.mass;
        follower_cfg.physical.l2 = plant.payload.cable_follower;
        follower_cfg.physical.g = plant.gravity;
        follower_cfg.initial_yaw = start.theta;
        let mut leader = LeaderStack::new(
            &plant.leader,
            &plant.payload,
            plant.gravity,
            leader_cfg,
            Box::new(first.clone()),
            spec.altitude,
            gains,
        )?;
        if let Some(sw) = &spec.switch {
            let mut waypoints = vec![first.sample(sw.time).p];
            waypoints.extend(sw.waypoints.iter().copied());
            let second = MinSnap::new(&waypoints, &sw.segment_times)?;
            leader.schedule_reference(sw.time, Box::new(second));
        }
        let follower = FollowerStack::new(
            &plant.follower,
            &plant.payload,
            plant.gravity,
            follower_cfg,
            spec.altitude,
            gains,
        )?;
        let end_time = leader.reference_end();
        Ok(Self {
            scenario: spec.name.clone(),
            seed,
            sim,
            leader,
            follower,
            timing: spec.timing,
            end_time,
            limits: FailureLimits::default(),
            slack_since: [None, None],
            trace: Trace::default(),
            record: true,
            failure: None,
        })
    }

    /// Stop (or resume) recording the trace; metrics then cover only what was recorded.
    pub fn set_recording(&mut self, record: bool) {
        self.record = record;
    }

    pub fn time(&self) -> f64 {
        self.sim.time()
    }

    /// The scenario's end time [s].
    pub fn duration(&self) -> f64 {
        self.end_time
    }

    /// Length of one outer period [s].
    pub fn period(&self) -> f64 {
        self.sim.dt() * self.timing.outer_steps as f64
    }

    /// The scenario ended or the run failed.
    pub fn done(&self) -> bool {
        self.failure.is_some() || self.time() >= self.end_time - 0.5 * self.sim.dt()
    }

    pub fn failure(&self) -> Option<&str> {
        self.failure.as_deref()
    }

    pub fn truth(&self) -> &GroundTruth {
        self.sim.truth()
    }

    pub fn sim(&self) -> &Sim {
        &self.sim
    }

    pub fn leader_telemetry(&self) -> &LeaderTelemetry {
        self.leader.telemetry()
    }

    pub fn follower_telemetry(&self) -> &FollowerTelemetry {
        self.follower.telemetry()
    }

    /// Schedules a new leader reference from time `t` on (the follower is not told).
    pub fn schedule_leader_reference(&mut self, t: f64, reference: Box<dyn Reference>) {
        self.leader.schedule_reference(t, reference);
        self.end_time = self.leader.reference_end();
    }

    pub fn trace(&self) -> &Trace {
        &self.trace
    }

    pub fn metrics(&self) -> Metrics {
        Metrics::from_trace(&self.scenario, self.seed, &self.trace, self.failure.clone())
    }

    /// Simulates up to `seconds` more, or to the end of the scenario.
    pub fn advance(&mut self, seconds: f64) -> Result<(), BaselineError> {
        let stop = (self.time() + seconds).min(self.end_time);
        while !self.done() && self.time() < stop - 0.5 * self.sim.dt() {
            self.step_period(ForceOverride::None, ForceOverride::None)?;
        }
        Ok(())
    }

    /// One outer period: both stacks' outer steps (with optional overrides of their horizontal
    /// force), the trace row, then the physics and the flight controllers until the next one.
    pub fn step_period(
        &mut self,
        leader_action: ForceOverride,
        follower_action: ForceOverride,
    ) -> Result<(), BaselineError> {
        if self.failure.is_some() {
            return Ok(());
        }
        let t = self.sim.time();
        let period = self.period();
        let leader_inputs = self.sim.leader_inputs();
        self.leader
            .outer(t, period, &leader_inputs, leader_action)?;
        let follower_inputs = self.sim.follower_inputs();
        self.follower
            .outer(t, period, &follower_inputs, follower_action)?;
        if self.record {
            let row = self.row();
            self.trace.rows.push(row);
        }
        let dt = self.sim.dt();
        let inner_dt = dt * self.timing.inner_steps as f64;
        for k in 0..self.timing.outer_steps {
            if k % self.timing.inner_steps == 0 {
                let cmd_l = self.leader.inner(inner_dt, &self.sim.leader_inputs())?;
                let cmd_f = self.follower.inner(inner_dt, &self.sim.follower_inputs())?;
                self.sim.set_rotor_commands(UavId::Leader, cmd_l)?;
                self.sim.set_rotor_commands(UavId::Follower, cmd_f)?;
            }
            self.sim.step();
        }
        self.failure = self.check_failure();
        Ok(())
    }

    fn check_failure(&mut self) -> Option<String> {
        let truth = *self.sim.truth();
        let t = truth.time;
        if truth.crashed {
            return Some(format!("crash: a body reached the ground at t = {t:.2} s"));
        }
        let finite = [truth.leader, truth.follower, truth.payload]
            .iter()
            .all(|b| {
                b.position
                    .iter()
                    .chain(b.velocity.iter())
                    .all(|x| x.is_finite())
            });
        if !finite {
            return Some(format!("diverged: non-finite state at t = {t:.2} s"));
        }
        let r = self.leader.reference_at(t);
        let err = (r.p - truth.c2_position.xy()).norm();
        if err > self.limits.max_tracking_error {
            return Some(format!(
                "diverged: c2 is {err:.2} m from its reference at t = {t:.2} s"
            ));
        }
        for (i, id) in UavId::BOTH.iter().enumerate() {
            let tilt = (truth.uav(*id).orientation * Vector3::z())
                .z
                .clamp(-1.0, 1.0)
                .acos();
            if tilt > self.limits.max_tilt {
                return Some(format!(
                    "excessive tilt: {} at {:.0} deg at t = {t:.2} s",
                    id.name(),
                    tilt.to_degrees()
                ));
            }
            if truth.cable(*id).slack {
                let since = *self.slack_since[i].get_or_insert(t);
                if t - since > self.limits.max_slack_time {
                    return Some(format!(
                        "{} cable slack for more than {} s at t = {t:.2} s",
                        id.name(),
                        self.limits.max_slack_time
                    ));
                }
            } else {
                self.slack_since[i] = None;
            }
        }
        None
    }

    /// The trace row at the current instant: ground truth against what the stacks computed.
    fn row(&self) -> TraceRow {
        let truth = self.sim.truth();
        let lt = self.leader.telemetry();
        let ft = self.follower.telemetry();
        let reference = lt.reference;
        let theta = truth.payload_yaw();
        let (c, s) = (theta.cos(), theta.sin());
        let x_b = Vector3::new(c, s, 0.0);
        let y_b = Vector3::new(-s, c, 0.0);
        let in_frame = |f: &Vector3<f64>| Vector2::new(f.dot(&x_b), f.dot(&y_b));
        let (x_e, y_e, theta_e) = tracking_errors(&reference, &truth.c2_position.xy(), theta);
        let v = truth.payload.velocity.dot(&x_b);
        let w = truth.payload_yaw_rate();
        let (v_d, w_d) = lt.control.map_or((0.0, 0.0), |c| (c.v_d, c.w_d));
        let fl = in_frame(&truth.leader_cable.force_on_payload);
        let ff = in_frame(&truth.follower_cable.force_on_payload);
        let ff_hat = ft.own.map_or(Vector2::zeros(), |o| in_frame(&o.force));
        let leader_ff_hat = lt
            .payload
            .map_or(Vector2::zeros(), |p| in_frame(&p.follower_force));
        TraceRow {
            t: truth.time,
            ref_x: reference.p.x,
            ref_y: reference.p.y,
            c2_x: truth.c2_position.x,
            c2_y: truth.c2_position.y,
            x_e,
            y_e,
            theta_e,
            eta1: v_d - v,
            eta2: w_d - w,
            v,
            v_hat: lt.payload.map_or(0.0, |p| p.v),
            v_d,
            w,
            w_hat: lt.payload.map_or(0.0, |p| p.omega),
            w_d,
            theta,
            theta_r: reference.theta,
            FL_x_des: lt.force_cmd.x,
            FL_y_des: lt.force_cmd.y,
            FL_x: fl.x,
            FL_y: fl.y,
            FF_x: ff.x,
            FF_y: ff.y,
            FF_x_hat: ff_hat.x,
            FF_y_hat: ff_hat.y,
            leader_FF_x_hat: leader_ff_hat.x,
            leader_FF_y_hat: leader_ff_hat.y,
            FF_x_cmd: ft.force_cmd.x,
            FF_y_cmd: ft.force_cmd.y,
            trigger: ft
                .control
                .map_or(0.0, |c| if c.triggered { 1.0 } else { 0.0 }),
            v_c2y: truth.c2_velocity.dot(&y_b),
            tension_L: truth.leader_cable.tension,
            tension_F: truth.follower_cable.tension,
            z_L: truth.leader.position.z,
            z_F: truth.follower.position.z,
            z_c2: truth.c2_position.z,
        }
    }
}

/// Read-only views the Gymnasium environments (`crate::rl`) need.
impl ClosedLoop {
    /// The leader's active reference at time `t` (eqs 4-5): what the tracking errors of eqs 6-7
    /// are taken against.
    pub fn reference_at(&self, t: f64) -> crate::reference::RefSample {
        self.leader.reference_at(t)
    }
}
