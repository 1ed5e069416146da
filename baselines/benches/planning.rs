//! Hybrid A* planning time (paper sec. VII-A) on a 20 m x 20 m map at 0.05 m/cell (400 x 400
//! cells, `baselines/maps/bench20.pgm`: a few walls and discs), start and goal 19.5 m apart, experiment payload
//! (L = 1.59 m) at 1 m/s. Bar: a full plan (distance transform + heuristic + search) under 50 ms.
//!
//! Plain `main` (harness = false): prints the median, min and max over repeated runs of each
//! stage separately and of the whole plan, then the minimum-snap hand-over.

use nalgebra::Vector2;
use std::f64::consts::PI;
use std::hint::black_box;
use std::time::Instant;
use tandemlift_baselines::leader_control::ForceBounds;
use tandemlift_baselines::planning::{
    min_turning_radius, Footprint, HybridAStar, OccupancyMap, PlannerConfig, Pose,
};
use tandemlift_env::params::{PayloadParams, QuadParams};

const RUNS: usize = 31;

fn stats(name: &str, mut ms: Vec<f64>) {
    ms.sort_by(f64::total_cmp);
    println!(
        "{name:<28} median {:8.3} ms   min {:8.3} ms   max {:8.3} ms   ({} runs)",
        ms[ms.len() / 2],
        ms[0],
        ms[ms.len() - 1],
        ms.len()
    );
}

fn time<T>(mut f: impl FnMut() -> T) -> Vec<f64> {
    (0..RUNS)
        .map(|_| {
            let t0 = Instant::now();
            black_box(f());
            t0.elapsed().as_secs_f64() * 1e3
        })
        .collect()
}

fn main() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/maps/bench20.pgm");
    let map = OccupancyMap::from_pgm_file(std::path::Path::new(path), 0.05, Vector2::zeros(), 0.65)
        .expect("baselines/maps/bench20.pgm");
    let v_max = 1.0;
    let planner = planner_for(map.clone(), &PayloadParams::experiment(), v_max);
    let start = Pose::new(1.5, 2.0, PI / 2.0);
    let goal = Pose::new(16.0, 15.0, PI / 2.0);
    println!(
        "map {} x {} cells at {} m, R_min {:.3} m, UAV disc {:.3} m, start-goal {:.1} m",
        map.width(),
        map.height(),
        map.resolution(),
        planner.config().r_min,
        planner.footprint().uav_radius,
        (goal.x - start.x).hypot(goal.y - start.y)
    );

    let probe = planner
        .plan(start, goal)
        .expect("the benchmark map has a path");
    println!(
        "path: {:.2} m, {} dense poses, {} expansions, analytic end: {}",
        probe.length(),
        probe.poses.len(),
        probe.expanded,
        probe.analytic
    );

    stats("distance transform", time(|| map.distance_field()));
    stats(
        "heuristic grid (Dijkstra)",
        time(|| planner.heuristic_grid(&goal)),
    );
    let h = planner.heuristic_grid(&goal);
    stats(
        "search only",
        time(|| planner.plan_with(start, goal, &h).expect("path")),
    );
    stats(
        "full plan (incl. EDT)",
        time(|| {
            let p = HybridAStar::new(map.clone(), *planner.footprint(), *planner.config())
                .expect("planner");
            p.plan(start, goal).expect("path")
        }),
    );
    maze_case();
    let t0 = Instant::now();
    let reference = planner
        .reference(&probe, 1.5, v_max)
        .expect("clear reference");
    println!(
        "min-snap hand-over: {} waypoints, {} refinements, min slack {:.3} m, duration {:.1} s, \
         {:.1} ms",
        reference.waypoints.len(),
        reference.refinements,
        reference.min_slack,
        tandemlift_baselines::reference::Reference::duration(&reference.minsnap),
        t0.elapsed().as_secs_f64() * 1e3
    );
}

/// A harder search for context: the slalom maze `baselines/maps/maze_path.txt` (20 m x 15 m, 0.25 m/cell,
/// three walls with 3 m gaps) with the simulation payload (L = 1 m).
fn maze_case() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/maps/maze_path.txt");
    let text = std::fs::read_to_string(path).expect("baselines/maps/maze_path.txt");
    let map = OccupancyMap::from_text_grid(&text, 0.25, Vector2::zeros()).expect("valid maze");
    let planner = planner_for(map, &PayloadParams::simulation(), 1.0);
    let (start, goal) = (Pose::new(1.5, 2.0, 0.0), Pose::new(17.0, 12.0, PI / 2.0));
    let probe = planner.plan(start, goal).expect("the maze has a path");
    println!(
        "maze: path {:.2} m, {} expansions",
        probe.length(),
        probe.expanded
    );
    stats(
        "maze full plan",
        time(|| planner.plan(start, goal).expect("path")),
    );
}

/// The planner the scenarios build for `payload`: hummingbird UAVs, the experiments' force
/// bounds, 0.1 m propellers, a 0.02 m bar and a 0.1 m margin, turning radius for `v_max`.
fn planner_for(map: OccupancyMap, payload: &PayloadParams, v_max: f64) -> HybridAStar {
    let bounds = ForceBounds::experiment();
    let r_min = min_turning_radius(payload, &bounds, v_max).expect("valid parameters");
    let footprint = Footprint::from_params(
        payload,
        &QuadParams::rotors_hummingbird(),
        &bounds,
        0.1,
        0.02,
        0.1,
    )
    .expect("valid footprint");
    HybridAStar::new(map, footprint, PlannerConfig::for_radius(r_min)).expect("valid planner")
}
