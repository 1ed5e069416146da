//! One predict + update cycle of each estimator type, every sensor fresh (the worst case): the
//! closed loop runs three of them at 100 Hz. The targets (`docs/PERFORMANCE.md`): UAV UKF <= 5 us,
//! UKF 2 <= 2 us.
//!
//! Before the criterion groups, each filter runs 2000 cycles from the same inputs and prints a
//! fingerprint of every estimate and covariance diagonal (FNV-1a over the bits): a change that
//! keeps the arithmetic must keep the fingerprints. `TL_UKF_FINGERPRINT_ONLY=1` stops there (a
//! fixed workload for callgrind).
//!
//! `cargo bench -p tandemlift-baselines --bench ukf`

use criterion::Criterion;
use nalgebra::{UnitQuaternion, Vector3};
use std::hint::black_box;
use tandemlift_baselines::estimators::payload::{PayloadUkf, PayloadUkfConfig};
use tandemlift_baselines::estimators::uav_force::{
    UavCommand, UavForceConfig, UavForceEstimate, UavForceUkf,
};
use tandemlift_env::measurements::{PayloadImuMeasurements, Sample, UavMeasurements};

fn sample<T>(value: T, seq: u64) -> Option<Sample<T>> {
    Some(Sample {
        value,
        stamp: seq as f64 * 0.01,
        seq,
    })
}

/// Small seq-dependent wiggles keep the filters from settling into a trivially fixed point.
fn wiggle(seq: u64) -> f64 {
    (seq as f64 * 0.37).sin()
}

fn uav_meas(seq: u64) -> UavMeasurements {
    let s = wiggle(seq);
    UavMeasurements {
        position: sample(Vector3::new(0.01 * s, 0.0, 2.0), seq),
        velocity: sample(Vector3::new(0.0, 0.01 * s, 0.0), seq),
        attitude: sample(UnitQuaternion::from_euler_angles(0.01 * s, 0.0, 0.2), seq),
        gyro: sample(Vector3::new(0.0, 0.0, 0.05 * s), seq),
        accel: None,
    }
}

fn imu(seq: u64) -> PayloadImuMeasurements {
    let s = wiggle(seq);
    PayloadImuMeasurements {
        orientation: sample(UnitQuaternion::from_euler_angles(0.0, 0.0, 0.1 * s), seq),
        gyro: sample(Vector3::new(0.0, 0.0, 0.1 * s), seq),
        accel: sample(Vector3::new(0.1 * s, 0.0, 9.81), seq),
    }
}

fn leader_estimate() -> UavForceEstimate {
    UavForceEstimate {
        position: Vector3::new(0.0, 0.0, 2.0),
        velocity: Vector3::new(0.3, 0.0, 0.0),
        force: Vector3::new(0.5, 0.0, 2.45),
        attitude: UnitQuaternion::identity(),
        body_rates: Vector3::zeros(),
    }
}

fn uav_filter() -> (UavForceUkf, UavCommand) {
    let cfg = UavForceConfig::default();
    let thrust = cfg.mass * cfg.gravity + 2.45;
    let ukf = UavForceUkf::new(cfg).expect("default config is valid");
    (ukf, UavCommand::thrust(thrust))
}

fn payload_filter() -> PayloadUkf {
    PayloadUkf::new(PayloadUkfConfig::default()).expect("default config is valid")
}

/// FNV-1a over the bits of a stream of numbers.
#[derive(Default)]
struct Fingerprint(u64);

impl Fingerprint {
    fn add(&mut self, values: impl IntoIterator<Item = f64>) {
        if self.0 == 0 {
            self.0 = 0xcbf2_9ce4_8422_2325;
        }
        for v in values {
            for b in v.to_bits().to_le_bytes() {
                self.0 = (self.0 ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
    }

    /// Adds the components of each vector in turn.
    fn vectors<'a>(&mut self, vectors: impl IntoIterator<Item = &'a Vector3<f64>>) {
        self.add(vectors.into_iter().flatten().copied());
    }
}

/// Prints the fingerprint of 2000 cycles of one filter: `cycle(seq, fp)` steps it and adds what
/// it reports.
fn fingerprint(name: &str, mut cycle: impl FnMut(u64, &mut Fingerprint)) {
    let mut fp = Fingerprint::default();
    for seq in 0..2000 {
        cycle(seq, &mut fp);
    }
    println!("{name} fingerprint {:016x}", fp.0);
}

fn fingerprints() {
    let (mut ukf, cmd) = uav_filter();
    fingerprint("uav_force_ukf", |seq, fp| {
        if let Ok(Some(e)) = ukf.step(0.01, &cmd, &uav_meas(seq)) {
            fp.vectors([&e.position, &e.velocity, &e.force]);
            fp.add(e.attitude.coords.iter().chain(&e.body_rates).copied());
        }
        fp.add(ukf.covariance_diagonal().iter().flatten().copied());
    });
    let mut ukf = payload_filter();
    let leader = leader_estimate();
    fingerprint("payload_ukf", |seq, fp| {
        if let Ok(Some(e)) = ukf.step(0.01, &leader, &imu(seq)) {
            fp.vectors([
                &e.p_c1,
                &e.v_c1,
                &e.a_c1,
                &e.follower_force,
                &e.p_c2,
                &e.v_c2,
            ]);
            fp.add([e.theta, e.omega, e.omega_dot, e.v]);
        }
        fp.add(ukf.covariance_diagonal().iter().flatten().copied());
    });
}

/// Benchmarks `cycle(seq)` with a fresh sequence number per iteration (every sample fresh).
fn bench_cycle<T>(c: &mut Criterion, name: &str, mut cycle: impl FnMut(u64) -> T) {
    let mut seq = 0u64;
    cycle(seq);
    c.bench_function(name, |b| {
        b.iter(|| {
            seq += 1;
            black_box(cycle(seq))
        })
    });
}

fn main() {
    fingerprints();
    // `TL_UKF_FINGERPRINT_ONLY=1`: a fixed amount of work (2000 cycles of each filter), for
    // instruction counts under `valgrind --tool=callgrind`.
    if std::env::var_os("TL_UKF_FINGERPRINT_ONLY").is_some() {
        return;
    }
    let mut c = Criterion::default().configure_from_args();
    let (mut uav, cmd) = uav_filter();
    bench_cycle(&mut c, "uav_force_ukf_cycle", |seq| {
        uav.step(0.01, black_box(&cmd), black_box(&uav_meas(seq)))
            .ok()
    });
    let mut payload = payload_filter();
    let leader = leader_estimate();
    bench_cycle(&mut c, "payload_ukf_cycle", |seq| {
        payload
            .step(0.01, black_box(&leader), black_box(&imu(seq)))
            .ok()
    });
    c.final_summary();
}
