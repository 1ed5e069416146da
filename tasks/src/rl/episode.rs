//! An episode's lifecycle, whoever flies it: the scenario (named, file or random) built from the
//! configuration, reset with seeding, the closed loop advanced by one agent step with each UAV's
//! force override, and why an episode ended. [`super::env::TandemEnv`] (one learned UAV) and
//! [`super::team::TeamEnv`] (both learned) are the two faces of it.

use super::config::{DisturbanceChoice, EnvConfig, Role, RANDOM_SCENARIO};
use super::ending::{EndReason, Ending};
use super::observation::{self, EpisodeConsts, Source};
use super::random::{random_spec, RandomDraw};
use crate::closed_loop::ClosedLoop;
use crate::error::TaskError;
use crate::scenarios::{self, Task};
use nalgebra::Vector2;
use tandemlift_baselines::minsnap::{MinSnap, StartState};
use tandemlift_baselines::stack::ForceOverride;
use tandemlift_env::disturbance::DisturbanceConfig;
use tandemlift_env::rng::Rng;
use tandemlift_env::shared_world::{SharedWorld, Slot};
use tandemlift_env::world::World;

/// Both roles' observations side by side (leader's first): a team row, and the global state.
pub const TEAM_OBS_DIM: usize =
    observation::LEADER_LAYOUT.len() + observation::FOLLOWER_LAYOUT.len();

/// Seed stream of the episode seeds drawn for unseeded resets.
const EPISODE_SEED_STREAM: u64 = 40;

fn invalid(field: &str, reason: impl Into<String>) -> TaskError {
    TaskError::invalid(field, reason)
}

struct Episode {
    lp: ClosedLoop,
    consts: EpisodeConsts,
    ended: bool,
    /// Between [`EpisodeCore::begin_advance`] and [`EpisodeCore::end_advance`].
    advancing: Option<Advancing>,
}

/// An agent step under way: the overrides it holds and the outer periods it has still to fly.
#[derive(Debug, Clone, Copy)]
struct Advancing {
    leader: ForceOverride,
    follower: ForceOverride,
    periods_left: usize,
}

/// The episodes of one configuration: scenario setup once, then one [`ClosedLoop`] per reset.
pub struct EpisodeCore {
    config: EnvConfig,
    /// The named scenario's spec with `scenario_file` and `disturbance` applied (None for random).
    named: Option<Task>,
    file_env: Option<World>,
    disturbance: Option<DisturbanceConfig>,
    seeds: Rng,
    episode: Option<Episode>,
    seed: u64,
    /// What the current episode's random scenario drew (None for a named or file scenario).
    draw: Option<RandomDraw>,
}

impl EpisodeCore {
    /// Validates `config`, reads its files once; `entropy` seeds the episode seeds of resets
    /// without a seed until the first seeded reset.
    pub fn new(config: EnvConfig, entropy: u64) -> Result<Self, TaskError> {
        config.validate()?;
        let file_env = match &config.scenario_file {
            Some(p) => Some(World::from_file(p)?),
            None => None,
        };
        let disturbance = match &config.disturbance {
            DisturbanceChoice::ScenarioDefault => None,
            DisturbanceChoice::Off => Some(DisturbanceConfig::default()),
            DisturbanceChoice::Paper(row) => Some(DisturbanceConfig::paper_run(*row)?),
            DisturbanceChoice::File(p) => Some(World::from_file(p)?.disturbance),
        };
        let mut core = Self {
            config,
            named: None,
            file_env,
            disturbance,
            seeds: Rng::new(entropy, EPISODE_SEED_STREAM),
            episode: None,
            seed: 0,
            draw: None,
        };
        if core.config.scenario != RANDOM_SCENARIO {
            let mut spec = scenarios::by_name_with(&core.config.scenario, core.config.gains)?;
            core.customise(&mut spec);
            spec.world.validate()?;
            core.named = Some(spec);
        }
        Ok(core)
    }

    fn customise(&self, spec: &mut Task) {
        if let Some(file) = &self.file_env {
            spec.world = file.clone();
        }
        if let Some(d) = &self.disturbance {
            spec.world.disturbance = d.clone();
        }
    }

    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// Simulated time one step covers \[s\]: `action_repeat` outer periods of the scenario's
    /// timing (a step that ends the episode may be shorter).
    pub fn step_seconds(&self) -> Result<f64, TaskError> {
        let spec = match &self.named {
            Some(s) => s.clone(),
            None => {
                let (mut s, _) = random_spec(&self.config.random, self.config.gains, 0)?;
                self.customise(&mut s);
                s
            }
        };
        Ok(
            spec.world.plant.dt
                * (spec.timing.outer_steps * self.config.agent.action_repeat) as f64,
        )
    }

    /// What the current episode's random scenario drew (None for a named or file scenario).
    pub fn random_draw(&self) -> Option<&RandomDraw> {
        self.draw.as_ref()
    }

    /// Seed of the current episode.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The current episode's closed loop.
    pub fn closed_loop(&self) -> Option<&ClosedLoop> {
        self.episode.as_ref().map(|e| &e.lp)
    }

    /// True after a step that terminated or truncated, until the next reset.
    pub fn needs_reset(&self) -> bool {
        self.episode.as_ref().is_none_or(|e| e.ended)
    }

    /// Starts an episode. With `Some(seed)` the episode's closed loop gets exactly `seed` (so it
    /// matches `ClosedLoop::new(spec, seed)`) and later unseeded resets draw from a stream of
    /// `seed`; with `None` the next seed of that stream is used.
    pub fn reset(&mut self, seed: Option<u64>) -> Result<(), TaskError> {
        let seed = match seed {
            Some(s) => {
                self.seeds = Rng::new(s, EPISODE_SEED_STREAM);
                s
            }
            None => self.seeds.next_u64(),
        };
        // A failed build leaves no episode behind, so a later step cannot run a stale one.
        self.episode = None;
        self.draw = None;
        let spec = match &self.named {
            Some(s) => s.clone(),
            None => {
                let (mut s, draw) = random_spec(&self.config.random, self.config.gains, seed)?;
                self.draw = Some(draw);
                self.customise(&mut s);
                s
            }
        };
        let mut lp = ClosedLoop::new(&spec, seed)?;
        lp.set_recording(self.config.record_trace);
        let p = &spec.world.plant.payload;
        let consts = EpisodeConsts {
            half_weight: 0.5 * p.mass * spec.world.plant.gravity,
            cable_leader: p.cable_leader,
            cable_follower: p.cable_follower,
            z_leader: spec.altitude + p.cable_leader,
            z_follower: spec.altitude + p.cable_follower,
        };
        self.seed = seed;
        self.episode = Some(Episode {
            lp,
            consts,
            ended: false,
            advancing: None,
        });
        Ok(())
    }

    fn episode(&self) -> Result<&Episode, TaskError> {
        self.episode
            .as_ref()
            .ok_or_else(|| invalid("env", "no episode: call reset() first"))
    }

    /// One agent step: `action_repeat` outer periods with each UAV's override held
    /// (`ForceOverride::None` for both is bit-identical to `ClosedLoop::advance`). Terminated on
    /// the closed loop's failure or a numerical error of a stack; truncated at the scenario's end
    /// or after `max_episode_seconds`.
    pub fn advance(
        &mut self,
        leader: ForceOverride,
        follower: ForceOverride,
    ) -> Result<Ending, TaskError> {
        self.begin_advance(leader, follower)?;
        while self.physics_due(None) {
            self.physics_done(None);
        }
        Ok(self.end_advance())
    }

    /// [`EpisodeCore::advance`] in pieces, for a batch whose plants share a world: checks there
    /// is a running episode and holds the overrides for the step. Then
    /// [`EpisodeCore::physics_due`] and [`EpisodeCore::physics_done`] alternate around each
    /// engine step until `physics_due` is false, and [`EpisodeCore::end_advance`] says how the
    /// step ended.
    pub fn begin_advance(
        &mut self,
        leader: ForceOverride,
        follower: ForceOverride,
    ) -> Result<(), TaskError> {
        let repeat = self.config.agent.action_repeat;
        let ep = self
            .episode
            .as_mut()
            .ok_or_else(|| invalid("env", "no episode: call reset() first"))?;
        if ep.ended {
            return Err(invalid("env", "the episode has ended: call reset() first"));
        }
        ep.advancing = Some(Advancing {
            leader,
            follower,
            periods_left: repeat,
        });
        Ok(())
    }

    /// Whether the step begun by [`EpisodeCore::begin_advance`] needs another physics step: the
    /// closed loop has run up to it, its plant's half done ([`ClosedLoop::physics_due`]). False
    /// once the step's periods are flown, or the episode is over.
    pub fn physics_due(&mut self, mut world: Option<&mut SharedWorld>) -> bool {
        let limit = self.config.max_episode_seconds;
        let Some(ep) = self.episode.as_mut() else {
            return false;
        };
        let Some(adv) = ep.advancing.as_mut() else {
            return false;
        };
        let half_dt = 0.5 * ep.lp.sim().dt();
        loop {
            if ep.lp.physics_due(world.as_deref_mut()) {
                return true;
            }
            let time_up = limit.is_some_and(|s| ep.lp.time() >= s - half_dt);
            if adv.periods_left == 0 || ep.lp.done() || time_up {
                return false;
            }
            adv.periods_left -= 1;
            ep.lp.begin_period(adv.leader, adv.follower);
        }
    }

    /// The rest of a physics step after the engine's (see [`EpisodeCore::physics_due`]).
    pub fn physics_done(&mut self, world: Option<&SharedWorld>) {
        if let Some(ep) = self.episode.as_mut() {
            ep.lp.physics_done(world);
        }
    }

    /// How the step begun by [`EpisodeCore::begin_advance`] ended (not ended while no step was
    /// begun).
    pub fn end_advance(&mut self) -> Ending {
        let limit = self.config.max_episode_seconds;
        let Some(ep) = self.episode.as_mut() else {
            return Ending::default();
        };
        if ep.advancing.take().is_none() {
            return Ending::default();
        }
        let half_dt = 0.5 * ep.lp.sim().dt();
        let time_up = |lp: &ClosedLoop| limit.is_some_and(|s| lp.time() >= s - half_dt);
        let ending = if let (Some(kind), Some(f)) = (ep.lp.failure_kind(), ep.lp.failure()) {
            Ending::of(EndReason::of_failure(kind), f.to_string())
        } else if ep.lp.done() {
            Ending::of(EndReason::EndOfScenario, "end of scenario".to_string())
        } else if time_up(&ep.lp) {
            Ending::of(EndReason::TimeLimit, "time limit".to_string())
        } else {
            Ending::default()
        };
        ep.ended = ending.ended();
        ending
    }

    /// Moves the episode's plant into `slot` of `world` ([`ClosedLoop::move_plant_into`]);
    /// false without an episode or when it cannot share that world.
    pub fn move_plant_into(&mut self, world: &mut SharedWorld, slot: Slot) -> bool {
        self.episode
            .as_mut()
            .is_some_and(|ep| ep.lp.move_plant_into(world, slot))
    }

    /// The force `role`'s baseline controller computed at the last outer step (None before it
    /// ran or without an episode).
    pub fn baseline_force(&self, role: Role) -> Option<Vector2<f64>> {
        let lp = &self.episode.as_ref()?.lp;
        match role {
            Role::Leader => lp.leader_telemetry().control.map(|c| c.force),
            Role::Follower => lp.follower_telemetry().control.map(|c| c.force),
        }
    }

    /// Writes `role`'s observation from its own stack (or, `privileged`, its ground-truth
    /// variant) into `obs`, which must have that role's length.
    pub fn observe(&self, role: Role, privileged: bool, obs: &mut [f32]) -> Result<(), TaskError> {
        check_obs_len(role, obs)?;
        let ep = self.episode()?;
        let lp = &ep.lp;
        let source = match (role, privileged) {
            (Role::Leader, false) => Source::Leader(lp.leader_telemetry()),
            (Role::Leader, true) => Source::LeaderPrivileged(lp.leader_telemetry(), lp.truth()),
            (Role::Follower, false) => Source::Follower(lp.follower_telemetry()),
            (Role::Follower, true) => {
                Source::FollowerPrivileged(lp.follower_telemetry(), lp.truth())
            }
        };
        observation::write(source, &ep.consts, obs);
        Ok(())
    }

    /// Writes the global state, for centralised critics during training only: the ground truth
    /// in both roles' observation layouts (their privileged observations), leader's first.
    pub fn write_state(&self, state: &mut [f32]) -> Result<(), TaskError> {
        if state.len() != TEAM_OBS_DIM {
            return Err(invalid(
                "state",
                format!(
                    "buffer of length {} for a state of {TEAM_OBS_DIM}",
                    state.len()
                ),
            ));
        }
        let (leader, follower) = state.split_at_mut(Role::Leader.obs_dim());
        self.observe(Role::Leader, true, leader)?;
        self.observe(Role::Follower, true, follower)
    }

    /// From time `at` (default: now) the leader follows a minimum-snap reference from the active
    /// reference's position at `at` through `waypoints` (as Simulation 2's switch); the follower
    /// is not told. Extends the scenario's end to the new reference's.
    pub fn schedule_leader_reference(
        &mut self,
        at: Option<f64>,
        waypoints: &[Vector2<f64>],
        segment_times: &[f64],
    ) -> Result<(), TaskError> {
        let ep = self
            .episode
            .as_mut()
            .ok_or_else(|| invalid("env", "no episode: call reset() first"))?;
        let t = at.unwrap_or_else(|| ep.lp.time());
        if !(t.is_finite() && t >= 0.0) {
            return Err(invalid("at", format!("must be finite and >= 0, got {t}")));
        }
        let most = tandemlift_baselines::minsnap::MAX_PIECES;
        if waypoints.len() > most {
            return Err(invalid(
                "waypoints",
                format!(
                    "has {} points, more than the bound of {most} (a reference of at most {most} \
                     minimum-snap pieces, from where the active one is at `at`)",
                    waypoints.len()
                ),
            ));
        }
        let now = ep.lp.reference_at(t);
        let mut points = vec![now.p];
        points.extend_from_slice(waypoints);
        let reference = MinSnap::with_start(&points, segment_times, &StartState::of(&now))?;
        ep.lp.schedule_leader_reference(t, Box::new(reference))
    }
}

/// `obs` must hold exactly one observation of `role`.
pub(crate) fn check_obs_len(role: Role, obs: &[f32]) -> Result<(), TaskError> {
    if obs.len() != role.obs_dim() {
        return Err(invalid(
            "obs",
            format!(
                "buffer of length {} for an observation of {}",
                obs.len(),
                role.obs_dim()
            ),
        ));
    }
    Ok(())
}
