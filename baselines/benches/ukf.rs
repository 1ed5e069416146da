//! One predict + update cycle of each estimator type, every sensor fresh (the worst case): the
//! closed loop runs three of them at 100 Hz and must stay >= 100x real time.

use criterion::{criterion_group, criterion_main, Criterion};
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

fn uav_meas(seq: u64) -> UavMeasurements {
    // Small seq-dependent wiggles keep the filter from settling into a trivially fixed point.
    let s = (seq as f64 * 0.37).sin();
    UavMeasurements {
        position: sample(Vector3::new(0.01 * s, 0.0, 2.0), seq),
        velocity: sample(Vector3::new(0.0, 0.01 * s, 0.0), seq),
        attitude: sample(UnitQuaternion::from_euler_angles(0.01 * s, 0.0, 0.2), seq),
        gyro: sample(Vector3::new(0.0, 0.0, 0.05 * s), seq),
        accel: None,
    }
}

fn bench_uav_force(c: &mut Criterion) {
    let cfg = UavForceConfig::default();
    let thrust = cfg.mass * cfg.gravity + 2.45;
    let mut ukf = UavForceUkf::new(cfg).expect("default config is valid");
    let cmd = UavCommand::thrust(thrust);
    let mut seq = 0u64;
    ukf.step(0.01, &cmd, &uav_meas(seq)).expect("init");
    c.bench_function("uav_force_ukf_cycle", |b| {
        b.iter(|| {
            seq += 1;
            let est = ukf.step(0.01, black_box(&cmd), black_box(&uav_meas(seq)));
            black_box(est.ok())
        })
    });
}

fn bench_payload(c: &mut Criterion) {
    let mut ukf = PayloadUkf::new(PayloadUkfConfig::default()).expect("default config is valid");
    let leader = UavForceEstimate {
        position: Vector3::new(0.0, 0.0, 2.0),
        velocity: Vector3::new(0.3, 0.0, 0.0),
        force: Vector3::new(0.5, 0.0, 2.45),
        attitude: UnitQuaternion::identity(),
        body_rates: Vector3::zeros(),
    };
    let imu = |seq: u64| {
        let s = (seq as f64 * 0.37).sin();
        PayloadImuMeasurements {
            orientation: sample(UnitQuaternion::from_euler_angles(0.0, 0.0, 0.1 * s), seq),
            gyro: sample(Vector3::new(0.0, 0.0, 0.1 * s), seq),
            accel: sample(Vector3::new(0.1 * s, 0.0, 9.81), seq),
        }
    };
    let mut seq = 0u64;
    ukf.step(0.01, &leader, &imu(seq)).expect("init");
    c.bench_function("payload_ukf_cycle", |b| {
        b.iter(|| {
            seq += 1;
            let est = ukf.step(0.01, black_box(&leader), black_box(&imu(seq)));
            black_box(est.ok())
        })
    });
}

criterion_group!(benches, bench_uav_force, bench_payload);
criterion_main!(benches);
