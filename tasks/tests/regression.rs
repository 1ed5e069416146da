//! Baseline RMSE regression: every named scenario on the fixed seeds must not exceed the
//! checked-in reference by more than its tolerance (see `tandemlift_tasks::regression`).

use tandemlift_tasks::regression::{self, Reference};

fn reference() -> Reference {
    let text = include_str!("../reference/baseline_metrics.json");
    serde_json::from_str(text).expect("the checked-in reference parses")
}

fn check(scenario: &str) {
    let all = reference();
    let r = all
        .get(scenario)
        .unwrap_or_else(|| panic!("no reference for {scenario}: regenerate it"));
    let problems = regression::check(scenario, r).expect("the scenario runs");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn every_scenario_has_a_reference() {
    let all = reference();
    for name in regression::keys() {
        assert!(all.contains_key(name), "{name} missing from the reference");
    }
}

#[test]
fn figure8_with_the_papers_gains() {
    check("figure8@paper");
}

#[test]
fn figure8() {
    check("figure8");
}

#[test]
fn switch() {
    check("switch");
}

#[test]
fn noise1() {
    check("noise1");
}

#[test]
fn noise2() {
    check("noise2");
}

#[test]
fn noise3() {
    check("noise3");
}

#[test]
fn experiment_s() {
    check("S");
}

#[test]
fn experiment_u() {
    check("U");
}

#[test]
fn planning_obstacles() {
    check("obstacles");
}

#[test]
fn planning_popup() {
    check("popup");
}
