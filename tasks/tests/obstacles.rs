//! Planning scenarios end to end (paper sec. VII): the baseline flies the hybrid A* / minimum-snap
//! reference around static obstacles and, after an obstacle pops up across its path, the leader's
//! replanned one, to the goal without touching anything; with replanning off the same popup is
//! hit, which shows that the collision check works.

use tandemlift_baselines::planning::Pose;
use tandemlift_baselines::reference::Reference;
use tandemlift_tasks::closed_loop::ClosedLoop;
use tandemlift_tasks::scenarios::{self, Task};

fn fly(task: &Task, seed: u64) -> ClosedLoop {
    let mut run = ClosedLoop::new(task, seed).expect("the scenario builds");
    run.advance(f64::INFINITY).expect("the run completes");
    run
}

fn assert_reached(run: &ClosedLoop, replans: usize) {
    let m = run.metrics();
    assert_eq!(m.failure, None, "seed {}", m.seed);
    assert_eq!(m.goal_reached, Some(true), "seed {}: {m:?}", m.seed);
    assert_eq!(m.replans, Some(replans), "seed {}", m.seed);
    assert!(m.min_clearance.is_some_and(|c| c > 0.0));
}

#[test]
fn obstacles_reaches_the_goal_without_collision() {
    let task = scenarios::by_name("obstacles").unwrap();
    for seed in [0, 1] {
        assert_reached(&fly(&task, seed), 0);
    }
}

#[test]
fn popup_is_avoided_by_replanning() {
    let task = scenarios::by_name("popup").unwrap();
    let popup = task.obstacles.as_ref().unwrap().popups[0];
    for seed in [0, 1] {
        let run = fly(&task, seed);
        assert_reached(&run, 1);
        let view = run.obstacle_view().unwrap();
        // The popup was detected after it appeared, within the sensing range, and the new plan
        // starts then and keeps its reference out of the popup's box.
        let detected = view.popups[0].detected.expect("the leader saw the popup");
        assert!(detected >= popup.time);
        let replan = &view.plans[1];
        assert!((replan.t - detected).abs() < 1e-9);
        let sensing = task.obstacles.as_ref().unwrap().sensing_range.unwrap();
        let (sx, sy) = (replan.start.x, replan.start.y);
        let dx = (popup.min.x - sx).max(sx - popup.max.x).max(0.0);
        let dy = (popup.min.y - sy).max(sy - popup.max.y).max(0.0);
        assert!(
            dx.hypot(dy) <= sensing + 0.5,
            "detected from {}",
            dx.hypot(dy)
        );
        for [_, x, y] in &replan.reference {
            let inside = *x >= popup.min.x - 1.0
                && *x <= popup.max.x + 1.0
                && *y >= popup.min.y - 1.0
                && *y <= popup.max.y + 1.0;
            assert!(!inside, "the new reference passes ({x}, {y})");
        }
        // ...while the first plan went straight through it.
        let through = view.plans[0].reference.iter().any(|[_, x, y]| {
            (popup.min.x..=popup.max.x).contains(x) && (popup.min.y..=popup.max.y).contains(y)
        });
        assert!(through, "the popup must block the first plan");
        // The obstacle is in the true map the plot shows.
        let m = &view.map;
        let i = ((0.5 * (popup.min.x + popup.max.x) - m.origin[0]) / m.resolution) as usize;
        let j = ((0.5 * (popup.min.y + popup.max.y) - m.origin[1]) / m.resolution) as usize;
        assert_eq!(m.occupied[j * m.width + i], 1);
    }
}

#[test]
fn popup_without_replanning_collides() {
    let mut task = scenarios::by_name("popup").unwrap();
    task.obstacles.as_mut().unwrap().replan = false;
    let run = fly(&task, 0);
    let m = run.metrics();
    let why = m.failure.expect("the run must end early");
    assert!(why.starts_with("collision: "), "{why}");
    assert_eq!(m.goal_reached, Some(false));
    assert_eq!(m.replans, Some(0));
    // It hit the popup, not a wall: the run got past its appearance.
    assert!(m.duration > task.obstacles.as_ref().unwrap().popups[0].time);
}

#[test]
fn a_popup_off_the_path_causes_no_replan() {
    let mut task = scenarios::by_name("popup").unwrap();
    let w = task.obstacles.as_mut().unwrap();
    w.popups[0].min.y = 17.5;
    w.popups[0].max.y = 19.0;
    w.popups[0].min.x = 30.0;
    w.popups[0].max.x = 31.0;
    w.sensing_range = None;
    let run = fly(&task, 0);
    assert_eq!(run.metrics().replans, Some(0));
    assert!(run.obstacle_view().unwrap().popups[0].detected.is_some());
}

#[test]
fn the_first_reference_is_the_plan_and_starts_at_the_world_start() {
    let task = scenarios::by_name("obstacles").unwrap();
    let w = task.obstacles.as_ref().unwrap();
    let ms = task.reference.build().unwrap();
    let s0 = ms.sample(0.0);
    assert!((s0.p.x - w.start.x).abs() < 1e-9 && (s0.p.y - w.start.y).abs() < 1e-9);
    let end = ms.sample(ms.duration());
    assert!((end.p.x - w.goal.x).abs() < 1e-6 && (end.p.y - w.goal.y).abs() < 1e-6);
    // The planner's footprint is clear all along the reference on the static map.
    let planner = w
        .route_planner(&task.world.plant.payload, &task.world.plant.leader, None)
        .unwrap();
    let n = (ms.duration() / 0.05) as usize;
    for k in 0..=n {
        let s = ms.sample(k as f64 * 0.05);
        assert!(
            planner.is_clear(&Pose::new(s.p.x, s.p.y, s.theta)),
            "t {}",
            s.t
        );
    }
    // And the closed loop flies that same reference.
    let run = ClosedLoop::new(&task, 0).unwrap();
    assert!((run.duration() - ms.duration() - w.settle_time).abs() < 1e-9);
}

#[test]
fn a_world_with_the_goal_in_a_wall_is_an_error() {
    let mut task = scenarios::by_name("obstacles").unwrap();
    task.obstacles.as_mut().unwrap().goal = Pose::new(13.0, 10.0, 0.0);
    let err = ClosedLoop::new(&task, 0).err().expect("must fail");
    assert!(err.to_string().contains("goal pose"), "{err}");
    task.obstacles.as_mut().unwrap().goal = Pose::new(f64::NAN, 10.0, 0.0);
    let err = ClosedLoop::new(&task, 0).err().expect("must fail");
    assert!(err.to_string().contains("world.goal"), "{err}");
}
