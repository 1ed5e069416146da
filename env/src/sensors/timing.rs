//! When a sensor samples: its period in whole physics steps (the module docs of `sensors`,
//! "Timing"). Apart from the channels so that every sensor, the obstacle sensor included, and the
//! disturbances' holds count steps the same way without depending on one another.

/// Sampling period in physics steps for a rate: `max(1, round(1 / (rate_hz * dt)))`.
pub fn period_steps(rate_hz: f64, dt: f64) -> u64 {
    let n = (1.0 / (rate_hz * dt)).round();
    if n.is_finite() && n >= 1.0 {
        n as u64
    } else {
        1
    }
}

/// The rate actually realised after rounding the period to whole steps \[Hz\].
pub fn effective_rate(rate_hz: f64, dt: f64) -> f64 {
    1.0 / (period_steps(rate_hz, dt) as f64 * dt)
}
