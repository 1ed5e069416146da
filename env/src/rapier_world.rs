//! The bare Rapier world both a plant of its own and a shared world step: bodies, impulse
//! joints, no colliders, and the pipeline's state. Apart from `plant.rs` and `shared_world.rs`
//! so that each can hold one without importing the other.

use rapier3d_f64::prelude::{
    CCDSolver, ColliderSet, DefaultBroadPhase, ImpulseJointSet, IntegrationParameters,
    IslandManager, MultibodyJointSet, NarrowPhase, PhysicsPipeline, RigidBodySet, SoftBodySet,
    Vector,
};

/// A Rapier world of rigid bodies and impulse joints without colliders, and its pipeline: what
/// the plant steps, public so that the plant benchmark can time the bare world it wraps.
pub struct RapierWorld {
    pub gravity: Vector,
    pub params: IntegrationParameters,
    pub pipeline: PhysicsPipeline,
    pub islands: IslandManager,
    pub broad_phase: DefaultBroadPhase,
    pub narrow_phase: NarrowPhase,
    pub bodies: RigidBodySet,
    pub colliders: ColliderSet,
    pub impulse_joints: ImpulseJointSet,
    pub multibody_joints: MultibodyJointSet,
    pub soft_bodies: SoftBodySet,
    pub ccd_solver: CCDSolver,
}

impl RapierWorld {
    /// The world of `bodies` and `impulse_joints` under `gravity` [m/s^2, world], stepped with
    /// `params`. CCD is switched off (`max_ccd_substeps = 0`): it sweeps colliders, which this
    /// world has none of, so that only skips its bookkeeping.
    pub fn new(
        gravity: Vector,
        params: IntegrationParameters,
        bodies: RigidBodySet,
        impulse_joints: ImpulseJointSet,
    ) -> Self {
        Self {
            gravity,
            params: IntegrationParameters {
                max_ccd_substeps: 0,
                ..params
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

    /// One pipeline step of `params.dt`.
    pub fn step(&mut self) {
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
