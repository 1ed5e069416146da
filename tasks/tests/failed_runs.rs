//! A run that fails inside a stack still has what it flew, with the failure named.

use nalgebra::Vector2;
use tandemlift_baselines::stack::ForceOverride;
use tandemlift_tasks::closed_loop::ClosedLoop;
use tandemlift_tasks::scenarios;

#[test]
fn a_numerical_failure_ends_the_run_and_keeps_the_trace() {
    let mut run = ClosedLoop::new(&scenarios::by_name("figure8").unwrap(), 0).unwrap();
    run.advance(1.0).unwrap();
    let rows = run.trace().rows.len();
    assert_eq!(rows, 100);
    // A non-finite force command cannot be flown: the flight controller refuses it.
    let nan = ForceOverride::Replace(Vector2::new(f64::NAN, 0.0));
    run.step_period(nan, ForceOverride::None).unwrap();
    let why = run.failure().expect("the run failed").to_string();
    assert!(why.starts_with("error: "), "{why}");
    assert!(run.done());
    // What was flown is kept, and the metrics name the failure.
    assert!(run.trace().rows.len() >= rows);
    let m = run.metrics();
    assert_eq!(m.failure.as_deref(), Some(why.as_str()));
    // Later periods do nothing.
    let t = run.time();
    run.advance(1.0).unwrap();
    assert_eq!(run.time(), t);
}
