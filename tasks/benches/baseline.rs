//! Real-time factor of the whole baseline closed loop on `figure8`, single thread: simulated
//! seconds per wall second, physics (1 kHz), sensors, three UKFs (100 Hz), both controllers and
//! both flight controllers (500 Hz) included. Its bar (the benchmark table in `README.md`) is 100x.
//!
//! `cargo bench -p tandemlift-tasks --bench baseline`

use std::time::Instant;
use tandemlift_tasks::closed_loop::ClosedLoop;
use tandemlift_tasks::scenarios;

fn main() {
    let task = scenarios::by_name("figure8").expect("figure8 is a known scenario");
    let mut factors = Vec::new();
    for rep in 0..5 {
        let mut run = ClosedLoop::new(&task, rep).expect("figure8 builds");
        let start = Instant::now();
        run.advance(20.0).expect("closed loop runs");
        let wall = start.elapsed().as_secs_f64();
        factors.push(run.time() / wall);
    }
    factors.sort_by(f64::total_cmp);
    println!(
        "closed loop figure8 (20 s, 5 seeds): real-time factor median {:.0}x (min {:.0}x, max {:.0}x)",
        factors[2], factors[0], factors[4]
    );
}
