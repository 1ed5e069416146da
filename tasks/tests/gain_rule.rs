//! The gain rule in flight (`tandemlift_baselines::gain_rule`): at the tuning point it changes
//! nothing, and on a lighter payload it removes the longitudinal lag the fixed gains leave.

use std::path::Path;
use tandemlift_baselines::gains::GainChoice;
use tandemlift_tasks::closed_loop::ClosedLoop;
use tandemlift_tasks::metrics::Metrics;
use tandemlift_tasks::scenarios::{self, Task};

fn fly(task: &Task, seconds: f64) -> Metrics {
    let mut run = ClosedLoop::new(task, 0).unwrap();
    run.advance(seconds).unwrap();
    run.metrics()
}

fn light(gains: GainChoice) -> Task {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/examples/figure8_light.toml");
    scenarios::from_file(&path, gains).unwrap()
}

#[test]
fn at_the_tuning_point_the_rule_flies_the_fixed_gains_bit_for_bit() {
    let tuned = scenarios::by_name_with("figure8", GainChoice::Tuned).unwrap();
    let fixed = scenarios::by_name_with("figure8", GainChoice::TunedFixed).unwrap();
    assert!(tuned.gains_tuned_for.is_some() && fixed.gains_tuned_for.is_none());
    assert_eq!(fly(&tuned, 8.0).rmse, fly(&fixed, 8.0).rmse);
}

#[test]
fn on_a_light_payload_the_rule_keeps_the_longitudinal_error_of_the_tuning_point() {
    // With fixed gains the follower's drag k_F1 v / 2 (eq 49) weighs more on a 0.3 kg payload
    // than on the 0.5 kg one the gains were tuned for, and x_e grows with 1 / m_p; the rule
    // scales k_F1 with m_p and x_e stays where it was.
    let seconds = 48.0;
    let reference = fly(&scenarios::by_name("figure8").unwrap(), seconds).rmse["x_e"];
    let fixed = fly(&light(GainChoice::TunedFixed), seconds).rmse["x_e"];
    let tuned = fly(&light(GainChoice::Tuned), seconds).rmse["x_e"];
    assert!(
        fixed > 1.3 * reference,
        "fixed {fixed} vs 0.5 kg {reference}"
    );
    assert!(
        (tuned / reference - 1.0).abs() < 0.1,
        "rule {tuned} vs 0.5 kg {reference}"
    );
}
