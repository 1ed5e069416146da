//! The paper's two configurations of the baseline a Task starts from (sec. VI for the
//! simulations, sec. VIII for the flights), and the hand-over of an obstacle map to the
//! leader's planner.

use super::FailureLimits;
use super::{ObstacleMap, RefSpec, Task, Timing};
use crate::error::TaskError;
use tandemlift_baselines::follower_control::FollowerControlConfig;
use tandemlift_baselines::gain_rule::KnownSystem;
use tandemlift_baselines::gains::{GainChoice, GainSet};
use tandemlift_baselines::leader_control::LeaderControlConfig;
use tandemlift_baselines::stack::StackTuning;
use tandemlift_env::world::World;

/// `task` flown among `obstacles`: the leader plans its first reference there (the plan for the
/// Task's own plant is stored as its `reference`, the closed loop replans for the plant it flies).
pub(super) fn with_obstacles(mut task: Task, obstacles: ObstacleMap) -> Result<Task, TaskError> {
    obstacles.validate()?;
    let planner = obstacles.route_planner(
        &task.world.plant.payload,
        &task.world.plant.leader,
        task.leader.bounds,
    )?;
    let plan = planner.plan(obstacles.start)?;
    task.reference = RefSpec {
        waypoints: plan.reference.minsnap.waypoints().to_vec(),
        segment_times: plan.reference.minsnap.segment_times().to_vec(),
    };
    task.obstacles = Some(obstacles);
    Ok(task)
}

/// The paper's configuration of the baseline in the World `world`: the simulation's (gains,
/// unbounded leader) or, with `experiment`, the flights' (gains, the leader's force bounds),
/// flying `reference`. With `tuned` gains the Task records the payload they were tuned for, so
/// that the closed loop carries them to the payload it flies.
pub(super) fn base_task(
    name: &str,
    experiment: bool,
    world: World,
    reference: RefSpec,
    gains: GainChoice,
) -> Task {
    let (leader, follower, set, tuned_for) = if experiment {
        (
            LeaderControlConfig::experiment(),
            FollowerControlConfig::experiment(),
            GainSet::experiment(gains),
            KnownSystem::experiment(),
        )
    } else {
        (
            LeaderControlConfig::simulation(),
            FollowerControlConfig::simulation(),
            GainSet::simulation(gains),
            KnownSystem::simulation(),
        )
    };
    Task {
        name: name.to_string(),
        world,
        reference,
        switch: None,
        leader,
        follower,
        altitude: 1.0,
        timing: Timing::default(),
        tuning: StackTuning::default(),
        gains_tuned_for: gains.follows_system().then_some(tuned_for),
        obstacles: None,
        hold: 0.0,
        max_duration: None,
        limits: FailureLimits::default(),
    }
    .with_gains(set)
}
