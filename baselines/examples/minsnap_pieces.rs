//! How long the closed-form minimum-snap solve takes for a given number of pieces: the
//! measurement behind `minsnap::MAX_PIECES` (the KKT system is dense, about 16 rows a piece,
//! and its full-pivot LU grows with the cube of that).
//!
//! ```text
//! cargo run --release -p tandemlift-baselines --example minsnap_pieces [PIECES ...]
//! ```
//!
//! Prints one line per piece count: the median of three solves of waypoints on a circle with
//! one-second segments.

use nalgebra::Vector2;
use std::time::Instant;
use tandemlift_baselines::minsnap::{MinSnap, MAX_PIECES};

fn main() {
    let counts: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let counts = if counts.is_empty() {
        vec![8, 16, 32, MAX_PIECES]
    } else {
        counts
    };
    for m in counts {
        let points: Vec<Vector2<f64>> = (0..=m)
            .map(|k| {
                let phi = 0.5 * k as f64;
                Vector2::new(6.0 * phi.cos(), 6.0 * phi.sin())
            })
            .collect();
        let times = vec![1.0; m];
        let mut seconds: Vec<f64> = (0..3)
            .map(|_| {
                let t0 = Instant::now();
                let result = MinSnap::new(&points, &times);
                let dt = t0.elapsed().as_secs_f64();
                if let Err(e) = result {
                    println!("{m} pieces: {e}");
                }
                dt
            })
            .collect();
        seconds.sort_by(f64::total_cmp);
        println!("{m:4} pieces: {:.3} s (median of 3)", seconds[1]);
    }
}
