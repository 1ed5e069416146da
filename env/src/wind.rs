//! Wind: a constant mean vector plus Dryden turbulence (MIL-F-8785C, low-altitude forms).
//!
//! The paper attributes part of its experimental error to airflow disturbance but gives no wind
//! model; TandemLift uses the standard Dryden shaping filters, with `tau_i = L_i / V`:
//!
//! - longitudinal `H_u(s) = sigma_u sqrt(2 L_u / (pi V)) / (1 + tau_u s)`,
//! - lateral and vertical `H_{v,w}(s) = sigma sqrt(L / (pi V)) (1 + sqrt(3) tau s) / (1 + tau s)^2`,
//!
//! driven by white noise. Only the shapes matter here: each filter is realised in state space,
//! discretised exactly over the physics step (transition matrix and noise covariance of the
//! continuous system, no Euler error, stable for any dt), and scaled so that its stationary
//! variance is exactly `sigma^2`, the defining property of the Dryden intensities. Filters start
//! from a draw of their stationary distribution, so the turbulence is stationary from t = 0.
//!
//! Frames: u is along the horizontal mean wind (world x when the mean wind has no horizontal
//! part), v is horizontal and to its left (`e3 x u`), w is vertical. Hovering multirotors fly at
//! no airspeed of their own, so `V` is a parameter (frozen turbulence convected past the vehicle
//! at speed V); a natural choice is the mean wind speed.

use crate::error::{self, Result};
use crate::limits;
use crate::rng::Rng;
use nalgebra::{Matrix2, Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// Wind parameters (scenario table `[disturbance.wind]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WindConfig {
    /// Mean wind, world frame [m/s].
    #[serde(deserialize_with = "crate::limits::de::mean")]
    pub mean: [f64; 3],
    /// Turbulence intensities sigma_u, sigma_v, sigma_w [m/s]; zero turns a component off.
    #[serde(deserialize_with = "crate::limits::de::sigma")]
    pub sigma: [f64; 3],
    /// Turbulence length scales L_u, L_v, L_w \[m\].
    #[serde(deserialize_with = "crate::limits::de::length_scale")]
    pub length_scale: [f64; 3],
    /// Convection speed V of the frozen turbulence [m/s].
    pub airspeed: f64,
}

impl Default for WindConfig {
    /// No wind; length scales of the low-altitude model at 2 m, V = 1 m/s.
    fn default() -> Self {
        let mut c = Self::low_altitude(2.0, 0.0);
        c.airspeed = 1.0;
        c
    }
}

impl WindConfig {
    /// MIL-F-8785C low-altitude scales and intensities at height `height_m` for a wind speed
    /// `w20` [m/s] at 20 ft: `L_w = h`, `L_u = L_v = h / (0.177 + 0.000823 h)^1.2`,
    /// `sigma_w = 0.1 w20`, `sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4` (h in ft in
    /// the formulas; converted here). The mean wind is `w20` along world x, and V = max(w20, 1).
    pub fn low_altitude(height_m: f64, w20: f64) -> Self {
        const FT: f64 = 0.3048;
        let h_ft = (height_m / FT).max(1.0);
        let k = 0.177 + 0.000823 * h_ft;
        let l_uv = h_ft / k.powf(1.2) * FT;
        let l_w = h_ft * FT;
        let s_w = 0.1 * w20;
        let s_uv = s_w / k.powf(0.4);
        Self {
            mean: [w20, 0.0, 0.0],
            sigma: [s_uv, s_uv, s_w],
            length_scale: [l_uv, l_uv, l_w],
            airspeed: w20.max(1.0),
        }
    }

    /// Whether any turbulence component is on.
    pub fn turbulent(&self) -> bool {
        self.sigma.iter().any(|&s| s > 0.0)
    }

    /// Checks every field against its range in [`crate::limits`]; `field` prefixes the names
    /// (e.g. "disturbance.wind").
    pub fn validate(&self, field: &str) -> Result<()> {
        for (i, axis) in ["u", "v", "w"].iter().enumerate() {
            limits::WIND_MEAN.check(&format!("{field}.mean[{i}]"), self.mean[i])?;
            limits::WIND_SIGMA
                .check(&format!("{field}.sigma[{i}] (sigma_{axis})"), self.sigma[i])?;
            limits::WIND_LENGTH_SCALE.check(
                &format!("{field}.length_scale[{i}] (L_{axis})"),
                self.length_scale[i],
            )?;
        }
        limits::WIND_AIRSPEED.check(&format!("{field}.airspeed"), self.airspeed)?;
        Ok(())
    }
}

/// The Dryden longitudinal filter, first order: exactly an Ornstein-Uhlenbeck process.
#[derive(Debug, Clone)]
struct FirstOrder {
    phi: f64,
    noise_std: f64,
    x: f64,
}

impl FirstOrder {
    fn new(sigma: f64, tau: f64, dt: f64, rng: &mut Rng) -> Self {
        let phi = (-dt / tau).exp();
        // 1 - phi^2 through expm1 keeps precision when dt << tau.
        let noise_std = sigma * (-(-2.0 * dt / tau).exp_m1()).sqrt();
        Self {
            phi,
            noise_std,
            x: sigma * rng.normal(),
        }
    }

    fn step(&mut self, rng: &mut Rng) -> f64 {
        self.x = self.phi * self.x + self.noise_std * rng.normal();
        self.x
    }
}

/// The Dryden lateral/vertical filter `(a^2 + sqrt(3) a s) / (s^2 + 2 a s + a^2)`, a = 1/tau,
/// in controllable canonical form `x1' = x2, x2' = -a^2 x1 - 2 a x2 + n`, unit-intensity n.
#[derive(Debug, Clone)]
struct SecondOrder {
    phi: Matrix2<f64>,
    /// Cholesky factor of the per-step noise covariance.
    chol: Matrix2<f64>,
    c: Vector2<f64>,
    x: Vector2<f64>,
}

impl SecondOrder {
    fn new(sigma: f64, tau: f64, dt: f64, rng: &mut Rng) -> Self {
        let a = 1.0 / tau;
        // e^{A t} = e^{-a t} (I + (A + a I) t): A has the double eigenvalue -a.
        let exp_at = |t: f64| -> Matrix2<f64> {
            (-a * t).exp() * Matrix2::new(1.0 + a * t, t, -a * a * t, 1.0 - a * t)
        };
        let phi = exp_at(dt);
        // Stationary covariance of the unit-intensity filter (continuous Lyapunov equation,
        // solved by hand): P = diag(1 / (4 a^3), 1 / (4 a)); output variance C P C^T = a.
        let p_inf = Matrix2::new(0.25 / (a * a * a), 0.0, 0.0, 0.25 / a);
        // Per-step noise covariance Q = int_0^dt e^{As} B B^T e^{A^T s} ds. When a dt is small,
        // P - Phi P Phi^T cancels catastrophically, so integrate directly (Simpson, smooth
        // integrand); otherwise the closed form is accurate.
        let q = if a * dt > 0.5 {
            p_inf - phi * p_inf * phi.transpose()
        } else {
            let n = 64;
            let h = dt / n as f64;
            let integrand = |s: f64| {
                let g = (-a * s).exp() * Vector2::new(s, 1.0 - a * s);
                g * g.transpose()
            };
            let mut acc = integrand(0.0) + integrand(dt);
            for i in 1..n {
                let w = if i % 2 == 1 { 4.0 } else { 2.0 };
                acc += w * integrand(i as f64 * h);
            }
            acc * (h / 3.0)
        };
        let chol = chol2(&q);
        // Scale the output so its variance is sigma^2: gain sigma / sqrt(a).
        let gain = sigma / a.sqrt();
        let c = gain * Vector2::new(a * a, 3.0_f64.sqrt() * a);
        let x = Vector2::new(
            p_inf[(0, 0)].sqrt() * rng.normal(),
            p_inf[(1, 1)].sqrt() * rng.normal(),
        );
        Self { phi, chol, c, x }
    }

    fn step(&mut self, rng: &mut Rng) -> f64 {
        let n = Vector2::new(rng.normal(), rng.normal());
        self.x = self.phi * self.x + self.chol * n;
        self.c.dot(&self.x)
    }
}

/// Lower Cholesky factor of a 2x2 symmetric positive semi-definite matrix; rounding that makes a
/// pivot slightly negative is clamped to zero.
fn chol2(q: &Matrix2<f64>) -> Matrix2<f64> {
    let l11 = q[(0, 0)].max(0.0).sqrt();
    let l21 = if l11 > 0.0 { q[(1, 0)] / l11 } else { 0.0 };
    let l22 = (q[(1, 1)] - l21 * l21).max(0.0).sqrt();
    Matrix2::new(l11, 0.0, l21, l22)
}

/// Mean wind plus Dryden turbulence, stepped once per physics step.
#[derive(Debug, Clone)]
pub struct Wind {
    mean: Vector3<f64>,
    axes: [Vector3<f64>; 3],
    u: Option<FirstOrder>,
    v: Option<SecondOrder>,
    w: Option<SecondOrder>,
    rng: Rng,
    current: Vector3<f64>,
}

impl Wind {
    /// Builds the generator; `rng` should be `Rng::new(seed, rng::stream::WIND)`.
    pub fn new(cfg: &WindConfig, dt: f64, mut rng: Rng) -> Result<Self> {
        cfg.validate("disturbance.wind")?;
        error::positive("plant.dt", dt)?;
        let mean = Vector3::from(cfg.mean);
        let horizontal = Vector3::new(mean.x, mean.y, 0.0);
        let e_u = if horizontal.norm() > 1e-9 {
            horizontal.normalize()
        } else {
            Vector3::x()
        };
        let e_w = Vector3::z();
        let e_v = e_w.cross(&e_u);
        let tau = |i: usize| cfg.length_scale[i] / cfg.airspeed;
        let u = (cfg.sigma[0] > 0.0).then(|| FirstOrder::new(cfg.sigma[0], tau(0), dt, &mut rng));
        let v = (cfg.sigma[1] > 0.0).then(|| SecondOrder::new(cfg.sigma[1], tau(1), dt, &mut rng));
        let w = (cfg.sigma[2] > 0.0).then(|| SecondOrder::new(cfg.sigma[2], tau(2), dt, &mut rng));
        let mut wind = Self {
            mean,
            axes: [e_u, e_v, e_w],
            u,
            v,
            w,
            rng,
            current: mean,
        };
        wind.current = wind.compose(
            wind.u.as_ref().map_or(0.0, |f| f.x),
            wind.v.as_ref().map_or(0.0, |f| f.c.dot(&f.x)),
            wind.w.as_ref().map_or(0.0, |f| f.c.dot(&f.x)),
        );
        Ok(wind)
    }

    fn compose(&self, u: f64, v: f64, w: f64) -> Vector3<f64> {
        self.mean + u * self.axes[0] + v * self.axes[1] + w * self.axes[2]
    }

    /// Advances the turbulence by one physics step and returns the new wind, world frame [m/s].
    pub fn step(&mut self) -> Vector3<f64> {
        let u = self.u.as_mut().map_or(0.0, |f| f.step(&mut self.rng));
        let v = self.v.as_mut().map_or(0.0, |f| f.step(&mut self.rng));
        let w = self.w.as_mut().map_or(0.0, |f| f.step(&mut self.rng));
        self.current = self.compose(u, v, w);
        self.current
    }

    /// The current wind, world frame [m/s].
    pub fn current(&self) -> Vector3<f64> {
        self.current
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Variance and lag-`lag` autocorrelation over a long run.
    fn stats(xs: &[f64], lag: usize) -> (f64, f64) {
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        let cov = xs
            .windows(lag + 1)
            .map(|w| (w[0] - mean) * (w[lag] - mean))
            .sum::<f64>()
            / (xs.len() - lag) as f64;
        (var, cov / var)
    }

    #[test]
    fn stationary_variance_matches_sigma_squared() {
        // tau = 0.5 s, dt = 10 ms: 1e6 steps span 20 000 correlation times.
        let cfg = WindConfig {
            mean: [0.0; 3],
            sigma: [1.5, 0.8, 0.4],
            length_scale: [1.0, 1.0, 1.0],
            airspeed: 2.0,
        };
        let dt = 0.01;
        let mut wind = Wind::new(&cfg, dt, Rng::new(11, 3)).unwrap();
        let n = 1_000_000;
        let mut series = [
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        ];
        for _ in 0..n {
            let v = wind.step();
            for (s, x) in series.iter_mut().zip(v.iter()) {
                s.push(*x);
            }
        }
        let tau = 0.5;
        for (i, xs) in series.iter().enumerate() {
            let (var, _) = stats(xs, 1);
            let want = cfg.sigma[i].powi(2);
            assert!((var / want - 1.0).abs() < 0.03, "axis {i}: {var} vs {want}");
        }
        // Autocorrelation at lag tau: Dryden u is exp(-t/tau); v, w are
        // (1 - t/(2 tau)) exp(-t/tau), i.e. 0.5 e^-1 at t = tau.
        let lag = (tau / dt) as usize;
        let (_, r_u) = stats(&series[0], lag);
        let (_, r_v) = stats(&series[1], lag);
        assert!((r_u - (-1.0_f64).exp()).abs() < 0.03, "r_u {r_u}");
        assert!((r_v - 0.5 * (-1.0_f64).exp()).abs() < 0.03, "r_v {r_v}");
    }

    #[test]
    fn small_step_discretisation_keeps_the_variance() {
        // a dt = 1e-5: the regime where P - Phi P Phi^T would lose all precision. The
        // one-step variance of the state must equal P - Phi P Phi^T computed in exact terms:
        // for the output, 1 - rho(dt)^2 of sigma^2 with rho the autocorrelation.
        let (sigma, tau, dt) = (1.0, 100.0, 1e-3);
        let mut rng = Rng::new(1, 3);
        let f = SecondOrder::new(sigma, tau, dt, &mut rng);
        let a = 1.0 / tau;
        let p = Matrix2::new(0.25 / (a * a * a), 0.0, 0.0, 0.25 / a);
        let q = f.chol * f.chol.transpose();
        let stationary = f.phi * p * f.phi.transpose() + q;
        for (i, j) in [(0, 0), (1, 1)] {
            let rel = (stationary[(i, j)] / p[(i, j)] - 1.0).abs();
            assert!(rel < 1e-9, "P[{i}{j}] drifts by {rel}");
        }
        assert!(((f.c.transpose() * p * f.c)[(0, 0)] - sigma * sigma).abs() < 1e-9);
        // Q22 ~ dt for unit-intensity noise: the integral of 1 over one step.
        assert!((q[(1, 1)] / dt - 1.0).abs() < 1e-3);
    }

    #[test]
    fn mean_only_wind_is_constant_and_axes_follow_it() {
        let cfg = WindConfig {
            mean: [0.0, 3.0, 0.5],
            sigma: [0.0; 3],
            ..WindConfig::default()
        };
        let mut w = Wind::new(&cfg, 1e-3, Rng::new(0, 3)).unwrap();
        for _ in 0..10 {
            assert_eq!(w.step(), Vector3::new(0.0, 3.0, 0.5));
        }
        // u along +y; v = e3 x u = -x.
        assert!((w.axes[0] - Vector3::y()).norm() < 1e-15);
        assert!((w.axes[1] + Vector3::x()).norm() < 1e-15);
    }

    #[test]
    fn low_altitude_model_and_validation() {
        let c = WindConfig::low_altitude(10.0 * 0.3048, 5.0);
        // h = 10 ft: L_u = 10 / 0.18523^1.2 ft = 75.6 ft.
        assert!(
            (c.length_scale[0] / 0.3048 - 75.6).abs() < 0.2,
            "{:?}",
            c.length_scale
        );
        assert!((c.sigma[2] - 0.5).abs() < 1e-12);
        c.validate("w").unwrap();
        let mut bad = c;
        bad.sigma[1] = -0.1;
        let e = bad.validate("disturbance.wind").unwrap_err().to_string();
        assert!(e.contains("disturbance.wind.sigma[1]"), "{e}");
        let mut bad = c;
        bad.airspeed = 0.0;
        assert!(Wind::new(&bad, 1e-3, Rng::new(0, 3)).is_err());
    }
}
