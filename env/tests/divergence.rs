//! Extreme but accepted plant inputs: the plant must say on the step it happens which quantity
//! went non-finite, instead of giving NaN tensions and frozen bodies (a wind of 1e300 m/s through
//! drag) or silently losing the input (an impulse of 1e154 N s). Scenario files cannot ask for
//! these (`tandemlift_env::limits` bounds them); the plant's own API can.

use nalgebra::Vector3;
use tandemlift_env::plant::{InitialPose, Plant};
use tandemlift_env::{BodyId, PlantConfig};

#[test]
fn an_enormous_wind_through_drag_is_reported_on_the_first_step() {
    let mut cfg = PlantConfig::default();
    cfg.leader.linear_drag = 0.1;
    let mut p = Plant::new(cfg, InitialPose::default()).unwrap();
    assert_eq!(p.truth().non_finite, None);
    p.set_wind(Vector3::new(1e300, 0.0, 0.0));
    p.step();
    let n = p.truth().non_finite.expect("reported on the first step");
    // The drag c (v - w) = 1e299 N is finite, but its square is not: it is what went wrong.
    assert_eq!(n.quantity, "leader.force");
    assert_eq!(n.time, p.dt());
    // The force was applied, not dropped: the leader was blown away, not frozen in place.
    assert!(
        p.truth().leader.velocity.x > 1e290,
        "{}",
        p.truth().leader.velocity
    );
    // Latched: later steps keep the first report.
    for _ in 0..10 {
        p.step();
    }
    assert_eq!(p.truth().non_finite, Some(n));
}

/// The default plant after `input`, which it must accept, and one step.
fn after_one_step(input: impl FnOnce(&mut Plant) -> tandemlift_env::Result<()>) -> Plant {
    let mut p = Plant::new(PlantConfig::default(), InitialPose::default()).unwrap();
    input(&mut p).unwrap();
    p.step();
    p
}

#[test]
fn an_overflowing_impulse_is_applied_and_reported() {
    let p = after_one_step(|p| p.try_apply_impulse(BodyId::Payload, Vector3::new(1e154, 0.0, 0.0)));
    let t = p.truth();
    // Rapier's 400 m/s cap would scale the velocity by 400 / |v| = 0 and lose the impulse.
    assert!(t.payload.velocity.x > 1e150, "{}", t.payload.velocity);
    let n = t.non_finite.expect("reported on the first step");
    assert_eq!(n.time, p.dt());
    assert_eq!(t.find_non_finite(), Some(n.quantity));
}

#[test]
fn a_force_whose_acceleration_overflows_names_the_payload() {
    let p = after_one_step(|p| {
        p.try_set_disturbance_force(BodyId::Payload, Vector3::new(1e300, 0.0, 0.0))
    });
    let n = p.truth().non_finite.expect("reported on the first step");
    assert!(n.quantity.starts_with("payload."), "{n:?}");
}

#[test]
fn ordinary_flight_reports_nothing() {
    let mut cfg = PlantConfig::default();
    cfg.leader.linear_drag = 0.5;
    let mut p = Plant::new(cfg, InitialPose::default()).unwrap();
    p.set_wind(Vector3::new(50.0, -50.0, 10.0));
    p.apply_impulse(BodyId::Payload, Vector3::new(100.0, 0.0, 0.0));
    for _ in 0..1000 {
        p.step();
        assert_eq!(p.truth().non_finite, None);
        assert_eq!(p.truth().find_non_finite(), None);
    }
}
