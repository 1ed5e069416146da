//! Runs a named scenario with the baseline and prints its metrics as JSON, with the wall time.
//! `cargo run --release -p tandemlift-baselines --example run_scenario -- figure8 [seed] [trace.csv]`
//! With `TL_HOLD=1` both stacks command zero horizontal force (a hover check of the low level).

use tandemlift_baselines::closed_loop::ClosedLoop;
use tandemlift_baselines::scenarios;
use tandemlift_baselines::stack::ForceOverride;
use tandemlift_baselines::trace::COLUMNS;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map(String::as_str).unwrap_or("figure8");
    let seed: u64 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(0);
    let mut spec = scenarios::by_name(name)?;
    // Tuning knobs: TL_GAINS="align_kp,align_kd,altitude_kp,altitude_kd,follower_velocity_tau,accel_ff_weight"
    if let Ok(g) = std::env::var("TL_GAINS") {
        let v: Vec<f64> = g.split(',').map(|x| x.parse()).collect::<Result<_, _>>()?;
        let c = &mut spec.cable_loop;
        [c.align_kp, c.align_kd, c.altitude_kp, c.altitude_kd, c.follower_velocity_tau, c.accel_ff_weight] =
            [v[0], v[1], v[2], v[3], v[4], v[5]];
    }
    let mut run = ClosedLoop::new(&spec, seed)?;
    let hold = std::env::var("TL_HOLD").is_ok();
    let start = std::time::Instant::now();
    if hold {
        let zero = ForceOverride::Replace(nalgebra::Vector2::zeros());
        while !run.done() && run.time() < 20.0 {
            run.step_period(zero, zero)?;
        }
    } else {
        run.advance(f64::INFINITY)?;
    }
    let wall = start.elapsed().as_secs_f64();
    println!("{}", serde_json::to_string_pretty(&run.metrics())?);
    eprintln!(
        "simulated {:.1} s in {:.2} s wall: {:.0}x real time",
        run.time(),
        wall,
        run.time() / wall
    );
    if let Some(path) = args.get(3) {
        let mut out = COLUMNS.join(",") + "\n";
        for row in &run.trace().rows {
            let vals: Vec<String> = row.values().iter().map(|v| format!("{v:.6}")).collect();
            out += &(vals.join(",") + "\n");
        }
        std::fs::write(path, out)?;
    }
    Ok(())
}
