//! Cost of one plant step against the bare Rapier world it wraps.
//!
//! (a) `bare_rapier_step`: three bodies without colliders and two rope joints, set up like the
//!     plant at hover (constant lifting forces stand in for the rotors), one `PhysicsPipeline::step`.
//! (b) `plant_step`: one `Plant::step` at hover (motor model, wrenches, Rapier, ground truth).
//!
//! (c) `sim_control_period_10ms`: ten `Sim::step`s with the paper's noise and disturbances.
//!
//! (d) in the timing loop only: 64 plants at hover in one [`SharedWorld`], each step their
//!     `begin_physics`, one world step and their `finish_physics`, per system-step (the native batch's
//!     arrangement on one thread), beside 64 plants each stepping its own world.
//!
//! After the criterion groups, an interleaved timing loop prints
//! `plant_step/bare_rapier_step ratio: X` (median over repeats of 20k steps of each), so both are
//! measured in the same run on the same machine state. With `TL_PLANT_BENCH_STEPS=N` only that
//! loop runs (N steps a repeat) and prints one JSON line: `benchmarks/plant_vs_mujoco.py` puts it
//! beside MuJoCo's step of the same system.

use criterion::Criterion;
use rapier3d_f64::prelude::*;
use std::hint::black_box;
use std::time::Instant;
use tandemlift_env::disturbance::DisturbanceConfig;
use tandemlift_env::plant::{InitialPose, Plant, RapierWorld};
use tandemlift_env::shared_world::{SharedWorld, Slot};
use tandemlift_env::sim::Sim;
use tandemlift_env::world::World;
use tandemlift_env::PlantConfig;

/// The bare world: the same bodies, masses, ropes and integration parameters as the plant, in the
/// plant's own [`RapierWorld`].
struct BareWorld(RapierWorld);

impl BareWorld {
    fn new(cfg: &PlantConfig) -> Self {
        let pay = &cfg.payload;
        let z = 2.0;
        let mut bodies = RigidBodySet::new();
        let mut make = |x: f64, z: f64, mass: f64, inertia: [f64; 3], lift: f64| {
            let mut rb = RigidBodyBuilder::dynamic()
                .translation(Vector::new(x, 0.0, z))
                .additional_mass_properties(MassProperties::new(
                    Vector::ZERO,
                    mass,
                    Vector::from_array(inertia),
                ))
                .can_sleep(false)
                .build();
            // Rapier keeps user forces between steps: set once, they hold the UAVs at hover.
            rb.add_force(Vector::new(0.0, 0.0, lift), true);
            bodies.insert(rb)
        };
        let half = 0.5 * pay.length;
        let lift = |m: f64| (m + 0.5 * pay.mass) * cfg.gravity;
        let leader = make(
            half,
            z + pay.cable_leader,
            cfg.leader.mass,
            cfg.leader.inertia,
            lift(cfg.leader.mass),
        );
        let follower = make(
            -half,
            z + pay.cable_follower,
            cfg.follower.mass,
            cfg.follower.inertia,
            lift(cfg.follower.mass),
        );
        let payload = make(0.0, z, pay.mass, pay.principal_inertia(), 0.0);
        let mut impulse_joints = ImpulseJointSet::new();
        for (uav, end, len) in [
            (leader, half, pay.cable_leader),
            (follower, -half, pay.cable_follower),
        ] {
            let rope = RopeJointBuilder::new(len)
                .local_anchor1(Vector::ZERO)
                .local_anchor2(Vector::new(end, 0.0, 0.0))
                .contacts_enabled(false);
            impulse_joints.insert(uav, payload, rope, true);
        }
        let params = IntegrationParameters {
            dt: cfg.dt,
            num_solver_iterations: cfg.solver_iterations,
            ..IntegrationParameters::default()
        };
        Self(RapierWorld::new(
            Vector::new(0.0, 0.0, -cfg.gravity),
            params,
            bodies,
            impulse_joints,
        ))
    }

    /// Rewrites the UAVs' (unchanged) forces through Rapier's mutable accessor, as any wrapper
    /// applying per-step rotor forces must; Rapier then rebuilds its joint assembly.
    fn touch_uavs(&mut self) {
        let handles: Vec<RigidBodyHandle> = self.0.bodies.iter().map(|(h, _)| h).take(2).collect();
        for h in handles {
            let rb = &mut self.0.bodies[h];
            let f = rb.user_force();
            rb.reset_forces(false);
            rb.add_force(f, false);
        }
    }

    fn step(&mut self) {
        self.0.step();
    }
}

fn hover_plant(cfg: &PlantConfig) -> Plant {
    let init = InitialPose {
        c2: nalgebra::Vector3::new(-0.5, 0.0, 2.0),
        yaw: 0.0,
    };
    match Plant::new(cfg.clone(), init) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("default plant config rejected: {e}");
            std::process::exit(1);
        }
    }
}

/// Seconds per step over `n` steps.
fn per_step(n: usize, mut f: impl FnMut()) -> f64 {
    let t0 = Instant::now();
    for _ in 0..n {
        f();
    }
    t0.elapsed().as_secs_f64() / n as f64
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The 10 ms control period of the whole plant: 10 physics steps with the paper's sensor noise
/// and disturbances (noise row 3), every sensor sampling at its rate.
fn paper_sim() -> Sim {
    let disturbance = match DisturbanceConfig::paper_run(3) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("paper disturbance rejected: {e}");
            std::process::exit(1);
        }
    };
    let scenario = World {
        disturbance,
        ..Default::default()
    };
    let init = InitialPose {
        c2: nalgebra::Vector3::new(-0.5, 0.0, 2.0),
        yaw: 0.0,
    };
    match Sim::new(&scenario, init, 7) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("scenario rejected: {e}");
            std::process::exit(1);
        }
    }
}

fn control_period(sim: &mut Sim) {
    for _ in 0..10 {
        sim.step();
    }
    black_box(sim.leader_inputs());
    black_box(sim.follower_inputs());
}

/// Plants in a shared world, and the same number each in its own.
const SHARED: usize = 64;

/// `SHARED` hover plants moved into one world.
fn shared_plants(cfg: &PlantConfig) -> (SharedWorld, Vec<Plant>) {
    let mut world = SharedWorld::new(SHARED);
    let plants = (0..SHARED)
        .map(|k| {
            let mut p = hover_plant(cfg);
            if !p.move_into(&mut world, Slot(k), 10) {
                eprintln!("plant {k} refused by the shared world");
                std::process::exit(1);
            }
            p
        })
        .collect();
    (world, plants)
}

fn shared_step(world: &mut SharedWorld, plants: &mut [Plant]) {
    for p in plants.iter_mut() {
        p.begin_physics(Some(world));
    }
    world.step();
    for p in plants.iter_mut() {
        p.finish_physics(Some(world));
    }
    black_box(plants[0].truth());
}

/// Interleaved repeats of `n` steps of each, so that all see the same machine state (frequency,
/// cache, neighbours): medians [s] of the bare step, the bare step with the UAV forces rewritten,
/// the plant step, the sim's control period, the median plant/bare ratio, and the per-system
/// step of `SHARED` plants in one world and of `SHARED` plants each in its own.
fn interleaved(cfg: &PlantConfig, n: usize) -> [f64; 7] {
    let mut bare = BareWorld::new(cfg);
    let mut plant = hover_plant(cfg);
    let mut touched = BareWorld::new(cfg);
    let mut sim = paper_sim();
    let (mut world, mut in_world) = shared_plants(cfg);
    let mut alone: Vec<Plant> = (0..SHARED).map(|_| hover_plant(cfg)).collect();
    let mut t: [Vec<f64>; 7] = Default::default();
    for _ in 0..7 {
        let b = per_step(n, || {
            bare.step();
            black_box(&bare.0.bodies);
        });
        t[1].push(per_step(n, || {
            touched.touch_uavs();
            touched.step();
            black_box(&touched.0.bodies);
        }));
        let p = per_step(n, || {
            plant.step();
            black_box(plant.truth());
        });
        t[3].push(per_step(n / 10, || control_period(&mut sim)));
        let rounds = (n / SHARED).max(10);
        t[5].push(per_step(rounds, || shared_step(&mut world, &mut in_world)) / SHARED as f64);
        t[6].push(
            per_step(rounds, || {
                for p in alone.iter_mut() {
                    p.step();
                }
                black_box(alone[0].truth());
            }) / SHARED as f64,
        );
        t[0].push(b);
        t[2].push(p);
        t[4].push(p / b);
    }
    // The plant still hovers after all those steps: the benchmark measured the intended state.
    let truth = plant.truth();
    eprintln!(
        "after {:.0} s simulated: leader tension {:.6} N, payload z {:.6} m",
        truth.time, truth.leader_cable.tension, truth.payload.position.z
    );
    // The shared world's plants flew the same bits as the plants alone.
    if in_world
        .iter()
        .zip(&alone)
        .any(|(a, b)| a.truth() != b.truth())
    {
        eprintln!("a plant in the shared world differs from its twin alone");
        std::process::exit(1);
    }
    t.map(|mut v| median(&mut v))
}

fn main() {
    let cfg = PlantConfig::default();
    // Timing-only mode for benchmarks/plant_vs_mujoco.py: one JSON line, no criterion.
    if let Some(n) = std::env::var("TL_PLANT_BENCH_STEPS")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        let [b, t, p, s, r, sh, own] = interleaved(&cfg, n.max(10));
        println!(
            "{{\"bare_rapier_step_us\": {:.4}, \"bare_touched_step_us\": {:.4}, \
             \"plant_step_us\": {:.4}, \"sim_period_us\": {:.4}, \"plant_over_bare\": {r:.4}, \
             \"shared{SHARED}_plant_step_us\": {:.4}, \"own{SHARED}_plant_step_us\": {:.4}}}",
            b * 1e6,
            t * 1e6,
            p * 1e6,
            s * 1e6,
            sh * 1e6,
            own * 1e6
        );
        return;
    }
    let mut c = Criterion::default().configure_from_args();
    let mut bare = BareWorld::new(&cfg);
    c.bench_function("bare_rapier_step", |b| {
        b.iter(|| {
            bare.step();
            black_box(&bare.0.bodies);
        })
    });
    let mut plant = hover_plant(&cfg);
    c.bench_function("plant_step", |b| {
        b.iter(|| {
            plant.step();
            black_box(plant.truth());
        })
    });
    let mut sim = paper_sim();
    c.bench_function("sim_control_period_10ms", |b| {
        b.iter(|| control_period(&mut sim))
    });
    c.final_summary();

    let n = 20_000;
    let [b, t, p, s, r, sh, own] = interleaved(&cfg, n);
    println!(
        "bare_rapier_step: {:.3} us, bare step with UAV forces rewritten: {:.3} us, \
         plant_step: {:.3} us, sim control period: {:.3} us (median of 7 x {n} steps)",
        b * 1e6,
        t * 1e6,
        p * 1e6,
        s * 1e6
    );
    println!("plant_step/bare_rapier_step ratio: {r:.3}");
    println!(
        "per system-step, {SHARED} plants in one shared world: {:.3} us, each in its own: {:.3} us",
        sh * 1e6,
        own * 1e6
    );
}
