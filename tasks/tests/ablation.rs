//! The ground-truth ablation behind the README's analysis of the paper's gains: their yaw limit
//! cycle needs the estimators' lag, so feeding both stacks ground truth removes it.

use tandemlift_baselines::gains::GainChoice;
use tandemlift_tasks::closed_loop::ClosedLoop;
use tandemlift_tasks::metrics::Metrics;
use tandemlift_tasks::scenarios;

fn fly(gains: GainChoice, truth: bool, seconds: f64) -> Metrics {
    let task = scenarios::by_name_with("figure8", gains).unwrap();
    let mut run = ClosedLoop::new(&task, 0).unwrap();
    run.use_true_estimates(truth);
    run.advance(seconds).unwrap();
    run.metrics()
}

#[test]
fn the_papers_gains_limit_cycle_only_with_the_ukfs() {
    let ukf = fly(GainChoice::Paper, false, 40.0);
    let truth = fly(GainChoice::Paper, true, 40.0);
    assert!(ukf.failure.is_none() && truth.failure.is_none());
    assert!(ukf.rmse["eta2"] > 0.8, "UKFs: eta2 {}", ukf.rmse["eta2"]);
    assert!(
        truth.rmse["eta2"] < 0.2,
        "truth: eta2 {}",
        truth.rmse["eta2"]
    );
    // The estimates are the truth, so the force-estimate errors vanish.
    assert!(truth.rmse["F_Fx_hat"] < 1e-9 && truth.rmse["F_Fy_hat"] < 1e-9);
}

#[test]
fn true_estimates_are_off_by_default_and_change_the_run() {
    let task = scenarios::by_name("figure8").unwrap();
    let mut a = ClosedLoop::new(&task, 0).unwrap();
    let mut b = ClosedLoop::new(&task, 0).unwrap();
    b.use_true_estimates(false);
    a.advance(5.0).unwrap();
    b.advance(5.0).unwrap();
    assert_eq!(a.metrics().rmse, b.metrics().rmse);
    let c = fly(GainChoice::Tuned, true, 5.0);
    assert_ne!(a.metrics().rmse["y_e"], c.rmse["y_e"]);
}
