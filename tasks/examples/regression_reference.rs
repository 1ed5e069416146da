//! Regenerates `tasks/reference/baseline_metrics.json`, the reference of the baseline RMSE
//! regression test (see `tandemlift_tasks::regression` for seeds and tolerance), and prints
//! each scenario's mean and spread.
//! `cargo run --release -p tandemlift-tasks --example regression_reference`

use std::collections::BTreeMap;
use tandemlift_tasks::regression::{self, CHECKED};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/reference/baseline_metrics.json"
    );
    let mut all = BTreeMap::new();
    for name in regression::keys() {
        let r = regression::reference_of(name)?;
        let row: Vec<String> = CHECKED
            .iter()
            .map(|m| format!("{m} {:.3}±{:.3}", r.mean[*m], r.spread[*m]))
            .collect();
        println!(
            "{name:8} {}  failed seeds {:?}",
            row.join("  "),
            r.failed_seeds
        );
        all.insert(name.to_string(), r);
    }
    std::fs::write(path, serde_json::to_string_pretty(&all)? + "\n")?;
    println!("wrote {path}");
    Ok(())
}
