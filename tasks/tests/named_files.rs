//! The named scenarios are files (`tasks/scenarios/`); flown from them, the baseline gives the
//! metrics of the checked-in reference to the last bits a JSON round trip keeps. (When they became
//! files, this test passed against the reference made from the coded catalogue before them.)

use tandemlift_tasks::regression::{self, Reference, TEST_SEEDS};

#[test]
fn the_named_files_reproduce_the_reference_bit_for_bit() {
    let all: Reference =
        serde_json::from_str(include_str!("../reference/baseline_metrics.json")).unwrap();
    // One scenario of each kind: waypoints (simulation), waypoints (experiment), a world.
    for name in ["figure8", "S", "popup"] {
        let runs: Vec<_> = TEST_SEEDS
            .iter()
            .map(|&s| regression::run(name, s).unwrap())
            .collect();
        let means = regression::mean_of(&runs);
        for (metric, reference) in &all[name].mean {
            // serde_json reads a float back to within an ulp or two, not always exactly.
            let ours = means[metric];
            let ulps = (ours - reference).abs() / (f64::EPSILON * reference.abs());
            assert!(ulps <= 4.0, "{name} {metric}: {ours} against {reference}");
        }
    }
}
