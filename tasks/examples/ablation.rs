//! Where the baseline's tracking error comes from: each gain set ([`GainChoice`]) flown with its
//! UKFs on the scenario's sensors, with its UKFs on noiseless sensors, and on ground-truth
//! estimates (`ClosedLoop::use_true_estimates`); mean RMSE over the regression seeds, printed as
//! a Markdown table.
//! `cargo run --release -p tandemlift-tasks --example ablation -- [scenario ...]`
//! (default: figure8 noise3).

use tandemlift_baselines::gains::GainChoice;
use tandemlift_env::sensors::SensorConfig;
use tandemlift_tasks::closed_loop::ClosedLoop;
use tandemlift_tasks::regression::TEST_SEEDS;
use tandemlift_tasks::scenarios;

const METRICS: [&str; 6] = ["x_e", "y_e", "eta1", "eta2", "F_Fx_hat", "F_Fy_hat"];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let names: Vec<&str> = if args.is_empty() {
        vec!["figure8", "noise3"]
    } else {
        args.iter().map(String::as_str).collect()
    };
    println!("mean RMSE over seeds {TEST_SEEDS:?} (m, m/s, rad/s, N)\n");
    println!(
        "| scenario | gains | estimates | {} | failed seeds |",
        METRICS.join(" | ")
    );
    println!("|---|---|---|{}---|", "---|".repeat(METRICS.len()));
    for name in names {
        for gains in [GainChoice::Paper, GainChoice::Tuned] {
            for mode in ["UKFs", "UKFs, noiseless sensors", "ground truth"] {
                let mut task = scenarios::by_name_with(name, gains)?;
                if mode == "UKFs, noiseless sensors" {
                    task.world.sensors = SensorConfig::preset("none")?;
                }
                let truth = mode == "ground truth";
                let mut sums = [0.0; METRICS.len()];
                let mut failed = Vec::new();
                for &seed in &TEST_SEEDS {
                    let mut run = ClosedLoop::new(&task, seed)?;
                    run.use_true_estimates(truth);
                    run.advance(f64::INFINITY)?;
                    let m = run.metrics();
                    for (s, k) in sums.iter_mut().zip(METRICS) {
                        *s += m.rmse[k] / TEST_SEEDS.len() as f64;
                    }
                    if m.failure.is_some() {
                        failed.push(seed);
                    }
                }
                let cells: Vec<String> = sums.iter().map(|v| format!("{v:.2}")).collect();
                println!(
                    "| {name} | {} | {} | {} | {failed:?} |",
                    gains.name(),
                    mode,
                    cells.join(" | ")
                );
            }
        }
    }
    Ok(())
}
