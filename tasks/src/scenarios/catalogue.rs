//! The paper's scenarios by name: `figure8` (Simulation 1), `switch` (Simulation 2), `noise1`..
//! `noise3` (the table of disturbances and noise), `S` and `U` (the experiments' trajectories with
//! the experiment parameters, gains and leader force bounds); and two planning scenarios (sec. VII):
//! `obstacles` (the leader's reference is planned around the static obstacles of a map by hybrid
//! A* and smoothed by minimum snap) and `popup` (the same, and an obstacle appears across the path
//! in flight; the leader detects it, replans and switches reference; the follower is not told).

use super::{ObstacleWorld, PopupObstacle, RefSpec, ScenarioSpec, SwitchSpec, Timing};
use crate::error::TaskError;
use nalgebra::Vector2;
use std::sync::Arc;
use tandemlift_baselines::follower_control::FollowerControlConfig;
use tandemlift_baselines::gains::{GainChoice, GainSet};
use tandemlift_baselines::leader_control::{ForceBounds, LeaderControlConfig};
use tandemlift_baselines::planning::{map::MapError, OccupancyMap, PlanError, PlanningSpec, Pose};
use tandemlift_baselines::stack::StackTuning;
use tandemlift_env::disturbance::DisturbanceConfig;
use tandemlift_env::scenario::Scenario;
use tandemlift_env::sensors::SensorConfig;
use tandemlift_env::PayloadParams;

/// Every scenario name `by_name` accepts.
pub const NAMES: &[&str] = &[
    "figure8",
    "switch",
    "noise1",
    "noise2",
    "noise3",
    "S",
    "U",
    "obstacles",
    "popup",
];

/// The static map of the planning scenarios, `tasks/maps/obstacles38.txt`: 38 m x 20 m at 0.2 m/cell, a
/// 4 m x 6 m block in the middle of the way (x 11-15 m, y 7-13 m) and two gates of wall stubs from
/// the edges (x 5-7 m leaving y 4-16 m open, x 20-22 m leaving y 3-17 m open). Compiled
/// in so that the scenarios work from any directory. The gaps are wide because the map was drawn
/// for the baseline with the paper's gains, whose c2 sideslips by a metre or more in turns.
const OBSTACLES38_TXT: &str = include_str!("../../maps/obstacles38.txt");

/// Resolution of `tasks/maps/obstacles38.txt` [m/cell].
pub const OBSTACLES38_RESOLUTION: f64 = 0.2;

fn obstacles38() -> Result<OccupancyMap, MapError> {
    OccupancyMap::from_text_grid(OBSTACLES38_TXT, OBSTACLES38_RESOLUTION, Vector2::zeros())
}

/// The `obstacles` / `popup` world: simulation payload, start (2.5 m, 10 m) heading east at the
/// block's height, goal (33 m, 10 m) heading east, so the path swings round the block and through
/// both gates; peak speed 1 m/s, turning radius at least 3 m, footprint margin 1 m, goal tolerance
/// one bar length. Why these numbers: `docs/PLANNING_SCENARIOS.md`.
fn bench_world() -> Result<ObstacleWorld, TaskError> {
    Ok(ObstacleWorld {
        map: Arc::new(obstacles38().map_err(PlanError::from)?),
        start: Pose::new(2.5, 10.0, 0.0),
        goal: Pose::new(33.0, 10.0, 0.0),
        popups: Vec::new(),
        sensing_range: None,
        replan: true,
        settle_time: 5.0,
        goal_tolerance: 1.0,
        planning: PlanningSpec {
            v_max: 1.0,
            waypoint_spacing: 1.5,
            bounds: ForceBounds::experiment(),
            min_radius: 3.0,
            margin: 1.0,
            propeller_radius: 0.1,
            bar_radius: 0.02,
        },
    })
}

fn planning_spec(
    name: &str,
    world: ObstacleWorld,
    gains: GainChoice,
) -> Result<ScenarioSpec, TaskError> {
    world.validate()?;
    let mut spec = simulation_spec(
        name,
        SensorConfig::paper(),
        DisturbanceConfig::default(),
        gains,
    );
    let planner = world.route_planner(
        &spec.env.plant.payload,
        &spec.env.plant.leader,
        spec.leader.bounds,
    )?;
    let plan = planner.plan(world.start)?;
    spec.reference = RefSpec {
        waypoints: plan.reference.minsnap.waypoints().to_vec(),
        segment_times: plan.reference.minsnap.segment_times().to_vec(),
    };
    spec.world = Some(world);
    Ok(spec)
}

/// The figure-8 waypoints of Simulation 1 (c2, metres).
pub const FIGURE8_WAYPOINTS: [(f64, f64); 8] = [
    (1.0, 1.0),
    (3.0, 5.0),
    (12.0, 0.0),
    (3.0, -5.0),
    (-3.0, 5.0),
    (-12.0, 0.0),
    (-3.0, -5.0),
    (0.0, 0.0),
];

fn figure8_reference() -> RefSpec {
    RefSpec::from_pairs(&FIGURE8_WAYPOINTS, vec![16.0; 7])
}

fn simulation_spec(
    name: &str,
    sensors: SensorConfig,
    disturbance: DisturbanceConfig,
    gains: GainChoice,
) -> ScenarioSpec {
    let mut env = Scenario::default();
    env.plant.payload = PayloadParams::simulation();
    env.sensors = sensors;
    env.disturbance = disturbance;
    ScenarioSpec {
        name: name.to_string(),
        env,
        reference: figure8_reference(),
        switch: None,
        leader: LeaderControlConfig::simulation(),
        follower: FollowerControlConfig::simulation(),
        altitude: 1.0,
        timing: Timing::default(),
        tuning: StackTuning::default(),
        world: None,
    }
    .with_gains(GainSet::simulation(gains))
}

fn experiment_spec(name: &str, reference: RefSpec, gains: GainChoice) -> ScenarioSpec {
    let mut env = Scenario::default();
    env.plant.payload = PayloadParams::experiment();
    env.sensors = SensorConfig::paper();
    ScenarioSpec {
        name: name.to_string(),
        env,
        reference,
        switch: None,
        leader: LeaderControlConfig::experiment(),
        follower: FollowerControlConfig::experiment(),
        altitude: 1.0,
        timing: Timing::default(),
        tuning: StackTuning::default(),
        world: None,
    }
    .with_gains(GainSet::experiment(gains))
}

/// A named scenario, flown with the default ([`GainChoice::Tuned`]) gains.
pub fn by_name(name: &str) -> Result<ScenarioSpec, TaskError> {
    by_name_with(name, GainChoice::default())
}

/// A named scenario flown with the gain set `gains`.
pub fn by_name_with(name: &str, gains: GainChoice) -> Result<ScenarioSpec, TaskError> {
    let spec = match name {
        "figure8" => simulation_spec(
            name,
            SensorConfig::paper(),
            DisturbanceConfig::default(),
            gains,
        ),
        "switch" => {
            let mut s = simulation_spec(
                name,
                SensorConfig::paper(),
                DisturbanceConfig::default(),
                gains,
            );
            // The first reference is the figure-8; at 40 s, in its third segment, the leader turns
            // away to a second route the follower never learns of.
            s.switch = Some(SwitchSpec {
                time: 40.0,
                waypoints: vec![
                    Vector2::new(4.0, -10.0),
                    Vector2::new(-4.0, -6.0),
                    Vector2::new(-2.0, 2.0),
                ],
                segment_times: vec![16.0, 16.0, 16.0],
            });
            s
        }
        "noise1" | "noise2" | "noise3" => {
            let run = name[5..].parse::<u32>().unwrap_or(1);
            simulation_spec(
                name,
                SensorConfig::paper(),
                DisturbanceConfig::paper_run(run)?,
                gains,
            )
        }
        "S" => experiment_spec(
            name,
            RefSpec::from_pairs(
                &[(-1.20, 0.90), (-0.80, 0.85), (0.00, 0.15), (0.40, 0.10)],
                vec![5.0, 6.0, 5.0],
            ),
            gains,
        ),
        "obstacles" => planning_spec(name, bench_world()?, gains)?,
        "popup" => {
            let mut world = bench_world()?;
            // Across the last straight, 3 m beyond the second gate; it appears at 18 s and the
            // leader sees it from 10 m, so at once (`docs/PLANNING_SCENARIOS.md`).
            world.popups = vec![PopupObstacle {
                time: 18.0,
                min: Vector2::new(25.0, 10.5),
                max: Vector2::new(26.4, 13.7),
            }];
            world.sensing_range = Some(10.0);
            planning_spec(name, world, gains)?
        }
        "U" => experiment_spec(
            name,
            RefSpec::from_pairs(
                &[(-1.20, 0.90), (-0.40, 0.90), (-0.15, 0.45), (-0.35, 0.45)],
                vec![7.0, 5.0, 3.0],
            ),
            gains,
        ),
        other => {
            return Err(TaskError::UnknownScenario(format!(
                "unknown scenario `{other}` (known: {})",
                NAMES.join(", ")
            )))
        }
    };
    Ok(spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_builds() {
        for name in NAMES {
            let s = by_name(name).unwrap();
            s.env.validate().unwrap();
            s.reference.build().unwrap();
        }
        assert!(by_name("figure9")
            .unwrap_err()
            .to_string()
            .contains("figure9"));
    }

    #[test]
    fn planning_worlds_validate() {
        let mut s = by_name("popup").unwrap();
        let w = s.world.as_mut().unwrap();
        assert_eq!(w.popups.len(), 1);
        w.popups[0].max.x = w.popups[0].min.x - 1.0;
        assert!(w.validate().unwrap_err().to_string().contains("popups[0]"));
        let mut w = by_name("obstacles").unwrap().world.unwrap();
        w.start = Pose::new(-5.0, 1.0, 0.0);
        assert!(w
            .validate()
            .unwrap_err()
            .to_string()
            .contains("outside the map"));
    }

    #[test]
    fn noise_rows_carry_the_papers_variances() {
        let s = by_name("noise2").unwrap();
        assert_eq!(s.env.disturbance.leader_force.variance, 1.5);
        assert_eq!(s.env.disturbance.follower_force.variance, 0.5);
    }
}
