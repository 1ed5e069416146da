//! Cost of one plant step against the bare Rapier world it wraps.
//!
//! (a) `bare_rapier_step`: three bodies without colliders and two rope joints, set up like the
//!     plant at hover (constant lifting forces stand in for the rotors), one `PhysicsPipeline::step`.
//! (b) `plant_step`: one `Plant::step` at hover (motor model, wrenches, Rapier, ground truth).
//!
//! After the criterion groups, an interleaved timing loop prints
//! `plant_step/bare_rapier_step ratio: X` (median over repeats of 20k steps of each), so both are
//! measured in the same run on the same machine state. The budget: plant step <= 6 us.

use criterion::Criterion;
use rapier3d_f64::prelude::*;
use std::hint::black_box;
use std::time::Instant;
use tandemlift_env::disturbance::DisturbanceConfig;
use tandemlift_env::plant::{InitialPose, Plant};
use tandemlift_env::scenario::Scenario;
use tandemlift_env::sim::Sim;
use tandemlift_env::PlantConfig;

/// The bare world: the same bodies, masses, ropes and integration parameters as the plant.
struct BareWorld {
    gravity: Vector,
    params: IntegrationParameters,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: DefaultBroadPhase,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd_solver: CCDSolver,
}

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
        Self {
            gravity: Vector::new(0.0, 0.0, -cfg.gravity),
            params: IntegrationParameters {
                dt: cfg.dt,
                num_solver_iterations: cfg.solver_iterations,
                ..IntegrationParameters::default()
            },
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: DefaultBroadPhase::default(),
            narrow_phase: NarrowPhase::new(),
            bodies,
            colliders: ColliderSet::new(),
            impulse_joints,
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            ccd_solver: CCDSolver::new(),
        }
    }

    /// Rewrites the UAVs' (unchanged) forces through Rapier's mutable accessor, as any wrapper
    /// applying per-step rotor forces must; Rapier then rebuilds its joint assembly.
    fn touch_uavs(&mut self) {
        let handles: Vec<RigidBodyHandle> = self.bodies.iter().map(|(h, _)| h).take(2).collect();
        for h in handles {
            let rb = &mut self.bodies[h];
            let f = rb.user_force();
            rb.reset_forces(false);
            rb.add_force(f, false);
        }
    }

    fn step(&mut self) {
        self.pipeline.step(
            self.gravity,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd_solver,
            &(),
            &(),
        );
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

fn main() {
    let cfg = PlantConfig::default();
    let mut c = Criterion::default().configure_from_args();

    let mut bare = BareWorld::new(&cfg);
    c.bench_function("bare_rapier_step", |b| {
        b.iter(|| {
            bare.step();
            black_box(&bare.bodies);
        })
    });
    let mut plant = hover_plant(&cfg);
    c.bench_function("plant_step", |b| {
        b.iter(|| {
            plant.step();
            black_box(plant.truth());
        })
    });
    // One 10 ms control period of the whole plant: 10 physics steps with the paper's sensor
    // noise and disturbances (noise row 3), every sensor sampling at its rate.
    let disturbance = match DisturbanceConfig::paper_run(3) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("paper disturbance rejected: {e}");
            std::process::exit(1);
        }
    };
    let scenario = Scenario {
        disturbance,
        ..Default::default()
    };
    let mut sim = match Sim::new(
        &scenario,
        InitialPose {
            c2: nalgebra::Vector3::new(-0.5, 0.0, 2.0),
            yaw: 0.0,
        },
        7,
    ) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("scenario rejected: {e}");
            std::process::exit(1);
        }
    };
    c.bench_function("sim_control_period_10ms", |b| {
        b.iter(|| {
            for _ in 0..10 {
                sim.step();
            }
            black_box(sim.leader_inputs());
            black_box(sim.follower_inputs());
        })
    });
    c.final_summary();

    // Interleaved repeats so that both see the same machine state (frequency, cache, neighbours).
    let n = 20_000;
    let mut bare = BareWorld::new(&cfg);
    let mut plant = hover_plant(&cfg);
    let mut touched = BareWorld::new(&cfg);
    let (mut tb, mut tp, mut tt, mut ratio) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for _ in 0..7 {
        let b = per_step(n, || {
            bare.step();
            black_box(&bare.bodies);
        });
        let t = per_step(n, || {
            touched.touch_uavs();
            touched.step();
            black_box(&touched.bodies);
        });
        tt.push(t);
        let p = per_step(n, || {
            plant.step();
            black_box(plant.truth());
        });
        tb.push(b);
        tp.push(p);
        ratio.push(p / b);
    }
    let (b, p, r) = (median(&mut tb), median(&mut tp), median(&mut ratio));
    let t = median(&mut tt);
    println!(
        "bare_rapier_step: {:.3} us, bare step with UAV forces rewritten: {:.3} us, \
         plant_step: {:.3} us (median of 7 x {n} steps)",
        b * 1e6,
        t * 1e6,
        p * 1e6
    );
    println!("plant_step/bare_rapier_step ratio: {r:.3}");
    // The plant still hovers after all those steps: the benchmark measured the intended state.
    let t = plant.truth();
    println!(
        "after {:.0} s simulated: leader tension {:.6} N, payload z {:.6} m",
        t.time, t.leader_cable.tension, t.payload.position.z
    );
}
