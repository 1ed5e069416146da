//! The closed loop: the plant with its sensors and disturbances, and the two onboard stacks, each
//! fed only its own UAV's sensors. One outer period (estimators and payload-level control) is the
//! unit of progress; inside it the physics runs at its own step and the flight controllers at
//! theirs.
//!
//! Planning scenarios (a [`ScenarioSpec::world`], paper sec. VII): the leader plans its first
//! reference with hybrid A* and minimum snap on its map; obstacles that pop up appear in the true
//! world at their time and in the leader's map once it detects them; when one blocks the rest of
//! its reference the leader replans from its own estimate of c2 and switches reference (the
//! follower is not told). The true footprint is checked against the true world every outer
//! period; touching an obstacle ends the run with `collision: ...`.

use crate::error::BaselineError;
use crate::estimators;
use crate::leader_control::tracking_errors;
use crate::metrics::Metrics;
use crate::minsnap::MinSnap;
use crate::planning::map::MapPlotData;
use crate::planning::{DistanceField, HybridAStar, OccupancyMap, Pose};
use crate::reference::Reference;
use crate::scenarios::{plan_error, ObstacleWorld, Plan, ScenarioSpec, Timing};
use crate::stack::{FollowerStack, FollowerTelemetry, ForceOverride, LeaderStack, LeaderTelemetry};
use crate::trace::{Trace, TraceRow};
use nalgebra::{Vector2, Vector3};
use serde::Serialize;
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
    world: Option<WorldState>,
    true_estimates: bool,
}

/// One plan of the leader, for plots and reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanRecord {
    /// When the plan took effect [s].
    pub t: f64,
    /// The pose of c2 it started from (the leader's estimate, or its reference).
    pub start: Pose,
    /// Dense hybrid A* path of c2: [x, y, theta].
    pub path: Vec<[f64; 3]>,
    /// Waypoints handed to minimum snap.
    pub waypoints: Vec<[f64; 2]>,
    /// The smoothed reference of c2 in run time: [t, x, y].
    pub reference: Vec<[f64; 3]>,
    /// Nodes hybrid A* expanded.
    pub expanded: usize,
    /// Wall-clock planning time (search and smoothing) [ms].
    pub planning_ms: f64,
}

/// A popped-up obstacle and when the leader detected it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PopupRecord {
    pub time: f64,
    pub min: [f64; 2],
    pub max: [f64; 2],
    /// When the leader detected it [s] (None: not yet, or it has not appeared).
    pub detected: Option<f64>,
}

/// The obstacle world of a run as plain data: the true occupancy (static map plus the popped-up
/// obstacles that have appeared), the leader's plans, the popups.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorldView {
    pub map: MapPlotData,
    pub start: Pose,
    pub goal: Pose,
    pub goal_tolerance: f64,
    pub popups: Vec<PopupRecord>,
    pub plans: Vec<PlanRecord>,
    /// Radius of the true rotor discs and half-width of the bar the collision check uses [m].
    pub uav_radius: f64,
    pub bar_radius: f64,
}

/// Planning state of a run with an obstacle world.
struct WorldState {
    spec: ObstacleWorld,
    /// The leader's planner; its map is the static map plus the obstacles it has detected.
    planner: HybridAStar,
    /// Ground truth: the static map plus every popup that has appeared.
    truth_map: OccupancyMap,
    truth_field: DistanceField,
    appeared: Vec<bool>,
    detected: Vec<Option<f64>>,
    plans: Vec<PlanRecord>,
    /// Rotor disc radius of the true UAVs (arm + propeller, no margin) [m].
    uav_radius: f64,
    bar_radius: f64,
    /// Smallest true clearance seen between the system and an obstacle [m].
    min_clearance: f64,
    /// Closest c2 came to the goal once the leader's reference had arrived there [m].
    closest_after_arrival: f64,
}

/// Spacing of the samples of a reference checked against a newly detected obstacle [s].
const BLOCK_CHECK_DT: f64 = 0.1;

fn plan_record(t: f64, start: Pose, plan: &Plan, planning_ms: f64) -> PlanRecord {
    let ms = &plan.reference.minsnap;
    let n = (ms.duration() / 0.05).ceil() as usize;
    let reference = (0..=n)
        .map(|k| {
            let tau = (k as f64 * 0.05).min(ms.duration());
            let s = ms.sample(tau);
            [t + tau, s.p.x, s.p.y]
        })
        .collect();
    PlanRecord {
        t,
        start,
        path: plan
            .path
            .poses
            .iter()
            .map(|p| [p.x, p.y, p.theta])
            .collect(),
        waypoints: plan
            .reference
            .waypoints
            .iter()
            .map(|w| [w.x, w.y])
            .collect(),
        reference,
        expanded: plan.path.expanded,
        planning_ms,
    }
}

/// Exact test of a disc against the occupied cells (as squares) of `map`; outside the map counts
/// as occupied. Returns whether they overlap.
fn disc_hits(map: &OccupancyMap, field: &DistanceField, c: Vector2<f64>, r: f64) -> bool {
    // Fast path: the distance field's lower bound proves most discs clear with one look-up.
    if field.clearance(c.x, c.y) > r {
        return false;
    }
    let res = map.resolution();
    let o = map.origin();
    let lo = ((c - Vector2::new(r, r) - o) / res).map(|v| v.floor());
    let hi = ((c + Vector2::new(r, r) - o) / res).map(|v| v.floor());
    if lo.x < 0.0 || lo.y < 0.0 || hi.x >= map.width() as f64 || hi.y >= map.height() as f64 {
        return true;
    }
    let h = 0.5 * res;
    for j in lo.y as usize..=hi.y as usize {
        for i in lo.x as usize..=hi.x as usize {
            if map.is_occupied_cell(i, j) {
                let cc = map.cell_center(i, j);
                let dx = ((c.x - cc.x).abs() - h).max(0.0);
                let dy = ((c.y - cc.y).abs() - h).max(0.0);
                if dx * dx + dy * dy <= r * r {
                    return true;
                }
            }
        }
    }
    false
}

impl WorldState {
    fn new(
        spec: &ObstacleWorld,
        planner: HybridAStar,
        first: &Plan,
        planning_ms: f64,
        quad_arm: f64,
    ) -> Self {
        let truth_map = (*spec.map).clone();
        let truth_field = truth_map.distance_field();
        Self {
            planner,
            truth_field,
            truth_map,
            appeared: vec![false; spec.popups.len()],
            detected: vec![None; spec.popups.len()],
            plans: vec![plan_record(0.0, spec.start, first, planning_ms)],
            uav_radius: quad_arm + spec.planning.propeller_radius,
            bar_radius: spec.planning.bar_radius,
            min_clearance: f64::INFINITY,
            closest_after_arrival: f64::INFINITY,
            spec: spec.clone(),
        }
    }

    /// The true system against the true world: the bar c2 -> c1 as a capsule and a rotor disc
    /// around each UAV's horizontal position. Some(description) on contact. The bar is sampled
    /// every quarter cell with discs widened by a quarter cell, which covers the capsule.
    fn collision(&mut self, truth: &GroundTruth) -> Option<String> {
        let map = &self.truth_map;
        let field = &self.truth_field;
        let res = map.resolution();
        let leader = truth.leader.position.xy();
        let follower = truth.follower.position.xy();
        let (c1, c2) = (truth.c1_position.xy(), truth.c2_position.xy());
        let clearance = [
            field.clearance(leader.x, leader.y) - self.uav_radius,
            field.clearance(follower.x, follower.y) - self.uav_radius,
            field.clearance(c1.x, c1.y) - self.bar_radius,
            field.clearance(c2.x, c2.y) - self.bar_radius,
        ]
        .into_iter()
        .fold(f64::INFINITY, f64::min);
        self.min_clearance = self.min_clearance.min(clearance.max(0.0));
        for (what, p) in [("leader", leader), ("follower", follower)] {
            if disc_hits(map, field, p, self.uav_radius) {
                return Some(format!(
                    "the {what} UAV hit an obstacle (or left the map) at ({:.2}, {:.2})",
                    p.x, p.y
                ));
            }
        }
        let n = ((c1 - c2).norm() / (0.25 * res)).ceil().max(1.0) as usize;
        for k in 0..=n {
            let p = c2 + (c1 - c2) * (k as f64 / n as f64);
            if disc_hits(map, field, p, self.bar_radius + 0.25 * res) {
                return Some(format!(
                    "the payload hit an obstacle (or left the map) at ({:.2}, {:.2})",
                    p.x, p.y
                ));
            }
        }
        None
    }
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
        let plant = &spec.env.plant;
        let (first, world) = match &spec.world {
            Some(w) => {
                w.validate()?;
                let planner = w.planner(&plant.payload, &plant.leader, spec.leader.bounds)?;
                let t0 = std::time::Instant::now();
                let plan = w.plan(&planner, w.start).map_err(plan_error)?;
                let ms = t0.elapsed().as_secs_f64() * 1e3;
                let first = plan.reference.minsnap.clone();
                let state = WorldState::new(w, planner, &plan, ms, plant.leader.arm_length);
                (first, Some(state))
            }
            None => (spec.reference.build()?, None),
        };
        let start = first.sample(0.0);
        let init = InitialPose {
            c2: Vector3::new(start.p.x, start.p.y, spec.altitude),
            yaw: start.theta,
        };
        let sim = Sim::new(&spec.env, init, seed)?;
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
        if let (Some(sw), None) = (&spec.switch, &world) {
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
        let end_time = leader.reference_end() + world.as_ref().map_or(0.0, |w| w.spec.settle_time);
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
            world,
            true_estimates: false,
        })
    }

    /// Ablation only: from the next period on, both stacks act on ground-truth estimates
    /// ([`crate::estimators::truth`]) instead of their UKFs'. The follower still takes the
    /// payload axis from its own (now true) velocity. Off by default; the paper's method never
    /// has this information.
    pub fn use_true_estimates(&mut self, on: bool) {
        self.true_estimates = on;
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
        self.end_time = self.leader.reference_end() + self.settle_time();
    }

    fn settle_time(&self) -> f64 {
        self.world.as_ref().map_or(0.0, |w| w.spec.settle_time)
    }

    pub fn trace(&self) -> &Trace {
        &self.trace
    }

    pub fn metrics(&self) -> Metrics {
        let mut m =
            Metrics::from_trace(&self.scenario, self.seed, &self.trace, self.failure.clone());
        if let Some(w) = &self.world {
            let c2 = self.sim.truth().c2_position.xy();
            let d = (c2 - Vector2::new(w.spec.goal.x, w.spec.goal.y)).norm();
            m.goal_distance = Some(d);
            m.goal_reached = Some(
                self.failure.is_none()
                    && self.done()
                    && w.closest_after_arrival <= w.spec.goal_tolerance,
            );
            m.replans = Some(w.plans.len() - 1);
            m.min_clearance = w.min_clearance.is_finite().then_some(w.min_clearance);
        }
        m
    }

    /// The obstacle world of a planning scenario as plain data (None for the others).
    pub fn world_view(&self) -> Option<WorldView> {
        let w = self.world.as_ref()?;
        Some(WorldView {
            map: w.truth_map.plot_data(),
            start: w.spec.start,
            goal: w.spec.goal,
            goal_tolerance: w.spec.goal_tolerance,
            popups: w
                .spec
                .popups
                .iter()
                .zip(&w.detected)
                .map(|(o, d)| PopupRecord {
                    time: o.time,
                    min: [o.min.x, o.min.y],
                    max: [o.max.x, o.max.y],
                    detected: *d,
                })
                .collect(),
            plans: w.plans.clone(),
            uav_radius: w.uav_radius,
            bar_radius: w.bar_radius,
        })
    }

    /// Popups that appear by `t` join the true world; those within the leader's sensing range join
    /// its map; if a newly detected one blocks the rest of the leader's reference, the leader
    /// replans from its estimate of c2 (heading included) to the goal and follows the new
    /// reference from now on. Ok(Some(reason)) when replanning failed: the run ends there.
    fn update_world(&mut self, t: f64) -> Result<Option<String>, BaselineError> {
        let Some(w) = self.world.as_mut() else {
            return Ok(None);
        };
        let half_dt = 0.5 * self.sim.dt();
        let mut changed = false;
        for (k, o) in w.spec.popups.iter().enumerate() {
            if !w.appeared[k] && t >= o.time - half_dt {
                w.appeared[k] = true;
                w.truth_map
                    .add_box(o.min, o.max)
                    .map_err(|e| plan_error(e.into()))?;
                changed = true;
            }
        }
        if changed {
            w.truth_field = w.truth_map.distance_field();
        }
        let estimate = self.leader.telemetry().payload;
        // The leader's own view of c2: its payload UKF once it runs, else its reference.
        let reference_now = self.leader.reference_at(t);
        let c2_hat = estimate.map_or(reference_now.p, |e| e.p_c2.xy());
        let mut newly = false;
        for (k, o) in w.spec.popups.iter().enumerate() {
            if !w.appeared[k] || w.detected[k].is_some() {
                continue;
            }
            let in_range = w.spec.sensing_range.is_none_or(|r| {
                let dx = (o.min.x - c2_hat.x).max(c2_hat.x - o.max.x).max(0.0);
                let dy = (o.min.y - c2_hat.y).max(c2_hat.y - o.max.y).max(0.0);
                dx.hypot(dy) <= r
            });
            if in_range {
                w.detected[k] = Some(t);
                w.planner.add_box(o.min, o.max).map_err(plan_error)?;
                newly = true;
            }
        }
        if !newly || !w.spec.replan {
            return Ok(None);
        }
        let end = self.leader.reference_end();
        let n = ((end - t) / BLOCK_CHECK_DT).ceil().max(0.0) as usize;
        let blocked = (0..=n).any(|k| {
            let s = self
                .leader
                .reference_at((t + k as f64 * BLOCK_CHECK_DT).min(end));
            !w.planner.is_clear(&Pose::new(s.p.x, s.p.y, s.theta))
        });
        if !blocked {
            return Ok(None);
        }
        // Start from the leader's estimate of c2 and of the bar heading, so the new reference
        // begins where the payload is (as the Simulation 2 switch, at rest); if that pose is not
        // clear by the planner's margin (sideslip towards an obstacle), from the reference now.
        let mut starts = Vec::new();
        if let Some(e) = estimate {
            starts.push(Pose::new(e.p_c2.x, e.p_c2.y, e.theta));
        }
        starts.push(Pose::new(
            reference_now.p.x,
            reference_now.p.y,
            reference_now.theta,
        ));
        let mut last_err = None;
        for start in starts {
            let t0 = std::time::Instant::now();
            match w.spec.plan(&w.planner, start) {
                Ok(plan) => {
                    let ms = t0.elapsed().as_secs_f64() * 1e3;
                    w.plans.push(plan_record(t, start, &plan, ms));
                    let settle = w.spec.settle_time;
                    self.leader
                        .schedule_reference(t, Box::new(plan.reference.minsnap));
                    self.end_time = self.leader.reference_end() + settle;
                    return Ok(None);
                }
                Err(e) => last_err = Some(e),
            }
        }
        Ok(Some(format!(
            "replanning failed at t = {t:.2} s: {}",
            last_err.map_or_else(String::new, |e| e.to_string())
        )))
    }

    /// Simulates up to `seconds` more, or to the end of the scenario.
    pub fn advance(&mut self, seconds: f64) -> Result<(), BaselineError> {
        // The end is re-read every period: an in-flight replan moves it.
        let target = self.time() + seconds;
        while !self.done() && self.time() < target.min(self.end_time) - 0.5 * self.sim.dt() {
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
        if let Some(why) = self.update_world(t)? {
            self.failure = Some(why);
            return Ok(());
        }
        let period = self.period();
        if self.true_estimates {
            let truth = self.sim.truth();
            let (own_l, own_f) = (
                estimators::truth::uav_estimate(truth, UavId::Leader),
                estimators::truth::uav_estimate(truth, UavId::Follower),
            );
            let pe = estimators::truth::payload_estimate(truth);
            self.leader
                .outer_with_estimates(t, period, &own_l, &pe, leader_action)?;
            self.follower
                .outer_with_estimate(t, period, &own_f, follower_action)?;
        } else {
            let leader_inputs = self.sim.leader_inputs();
            self.leader
                .outer(t, period, &leader_inputs, leader_action)?;
            let follower_inputs = self.sim.follower_inputs();
            self.follower
                .outer(t, period, &follower_inputs, follower_action)?;
        }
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
        if let Some(w) = self.world.as_mut() {
            if let Some(what) = w.collision(&truth) {
                return Some(format!("collision: {what} at t = {t:.2} s"));
            }
            if t >= self.leader.reference_end() {
                let goal = Vector2::new(w.spec.goal.x, w.spec.goal.y);
                let d = (truth.c2_position.xy() - goal).norm();
                w.closest_after_arrival = w.closest_after_arrival.min(d);
            }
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
