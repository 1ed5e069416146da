//! Reinforcement-learning environments on the closed loop (issue 4): one learned UAV, the other
//! flown by the paper's baseline stack. The Python module `tandemlift._core` batches these and
//! `tandemlift.envs` wraps them as Gymnasium / SB3 environments.
//!
//! # Step
//! One environment step is `action_repeat` outer periods of the [`ClosedLoop`] (default 5, i.e.
//! 50 ms, 20 Hz, with the paper's 100 Hz outer loop). The action is held over the step: it
//! overrides the learned UAV's payload-level horizontal force at every outer update of the step
//! (`ForceOverride::Replace` or `::Residual`), while the UAV's estimators, cable-force loop and
//! geometric controller run as in the baseline. The other UAV runs the baseline unchanged.
//!
//! # Actions
//! `a` in [-1, 1]^2 (clipped), mapped to a horizontal force on the payload, in the learned UAV's
//! own estimate of the payload frame (leader: x^B from UKF 2's theta; follower: its axis
//! estimate):
//! - leader, `Replace`: F_L^B x in [-2.6, 2.0] N, y in [-7, 10] N (the experiment's bounds,
//!   used for every scenario), affine in `a`;
//! - follower, `Replace`: F_F^B x, y in [-2, 2] N;
//! - either UAV, `Residual`: added to the baseline controller's force, +-1 N per component.
//!
//! # Observations
//! Built from the learned UAV's own stack telemetry only ([`LeaderTelemetry`] or
//! [`FollowerTelemetry`]): the follower's never contains the reference, the payload IMU or
//! anything of the leader's. Vectors are expressed in the UAV's own estimate of the payload frame;
//! every component is scaled to O(1), non-finite values become 0, and the whole vector is clipped
//! to [-10, 10]. Before the estimators have their first estimate the vector is all zeros (the
//! `valid` component says which).
//!
//! Leader (`LEADER_OBS_DIM` = 24), frame B^ = UKF 2's payload frame:
//!
//! | idx | meaning | unit (scale) | frame |
//! |---|---|---|---|
//! | 0, 1 | tracking errors x_e, y_e of c2 (eq 6) from UKF 2's p_c2 | m | B^ |
//! | 2, 3 | sin, cos of theta_e = theta_r - theta^ | - | - |
//! | 4 | reference speed v_r (eq 5) | m/s | - |
//! | 5 | reference yaw rate w_r | rad/s | - |
//! | 6, 7 | reference acceleration of c2 | m/s^2 | B^ |
//! | 8 | v^, UKF 2's speed of c1 along x^B (eq 39) | m/s | B^ |
//! | 9 | w^, UKF 2's yaw rate | rad/s | - |
//! | 10, 11 | F^_F x, y: UKF 2's follower cable force on the payload | N / 2 | B^ |
//! | 12, 13 | F^_L x, y: UKF 1's own cable force on the payload | N / 2 | B^ |
//! | 14 | F^_L z - m_p g / 2 | N / 2 | world z |
//! | 15, 16 | own velocity (UKF 1), horizontal | m/s | B^ |
//! | 17 | own vertical velocity | m/s | world z |
//! | 18, 19 | own position minus UKF 2's p_c1, horizontal | m / l1 | B^ |
//! | 20 | own altitude minus its set point z_r + l1 | m / 0.1 | world z |
//! | 21, 22 | the horizontal force commanded at the last outer step | N / 5 | B^ |
//! | 23 | valid: 1 once UKF 1 and UKF 2 have estimates | - | - |
//!
//! Follower (`FOLLOWER_OBS_DIM` = 15), frame A^ = its axis estimate (x along it, y = e3 x x):
//!
//! | idx | meaning | unit (scale) | frame |
//! |---|---|---|---|
//! | 0, 1 | f^_x, f^_y: its UKF's cable force on the payload (eqs 45-51 input) | N / 2 | A^ |
//! | 2 | F^_F z - m_p g / 2 | N / 2 | world z |
//! | 3, 4 | own velocity (UKF), horizontal | m/s | A^ |
//! | 5 | own vertical velocity | m/s | world z |
//! | 6 | own altitude minus its set point z_r + l2 | m / 0.1 | world z |
//! | 7 | lean error e = y - y_d (eq 51) | m / l2 | - |
//! | 8 | filtered e' | m/s / 0.5 | - |
//! | 9 | signed curvature kappa of its own path, clipped to +-5 | 1/m | - |
//! | 10 | normal acceleration a_n = v^2 kappa | m/s^2 | - |
//! | 11 | trigger enabled (eq 47): 0 or 1 | - | - |
//! | 12, 13 | the horizontal force commanded at the last outer step | N / 2 | A^ |
//! | 14 | valid: 1 once its UKF has an estimate | - | - |
//!
//! `privileged = true` (ablations only) keeps the layout but replaces every estimated quantity by
//! its ground truth (true payload frame, true forces, velocities, positions); the follower's
//! controller-internal quantities (7-11) and both commands stay as computed; `valid` is 1.
//!
//! # Rewards (per step, in [0, 1], from ground truth at the step's end)
//! - leader: `0.5 exp(-(x_e^2 + y_e^2) / 0.5^2) + 0.5 exp(-theta_e^2 / 0.5^2)` (the tracking
//!   objective of eqs 6-7);
//! - follower: `0.5 exp(-F_Fx^2 / 0.5^2) + 0.5 exp(-v_c2y^2 / 0.2^2)` (F_Fx -> 0, v_c2,y -> 0);
//!   with `team_reward` the mean of that and the leader's tracking term.
//!
//! A positive bounded reward makes surviving worth more than crashing without a tuned penalty.
//! Terminated on the closed loop's failure (crash, slack cable beyond its limit, divergence,
//! excessive tilt) or a numerical error of a stack; truncated at the scenario's end or after
//! `max_episode_seconds`.

use crate::closed_loop::ClosedLoop;
use crate::error::BaselineError;
use crate::gains::GainChoice;
use crate::leader_control::{tracking_errors, ForceBounds};
use crate::minsnap::{MinSnap, StartState};
use crate::reference::RefSample;
use crate::scenarios::{self, RefSpec, ScenarioSpec};
use crate::stack::{FollowerTelemetry, ForceOverride, LeaderTelemetry};
use nalgebra::{Vector2, Vector3};
use std::path::PathBuf;
use tandemlift_env::disturbance::DisturbanceConfig;
use tandemlift_env::rng::{stream, Rng};
use tandemlift_env::scenario::Scenario;
use tandemlift_env::GroundTruth;

/// Length of the leader's observation vector.
pub const LEADER_OBS_DIM: usize = 24;
/// Length of the follower's observation vector.
pub const FOLLOWER_OBS_DIM: usize = 15;
/// Length of an action.
pub const ACTION_DIM: usize = 2;
/// Observations are clipped to [-OBS_LIMIT, OBS_LIMIT].
pub const OBS_LIMIT: f32 = 10.0;
/// Names of the per-step numbers [`StepInfo::values`] holds, in order.
pub const INFO_KEYS: [&str; INFO_DIM] = [
    "t",
    "x_e",
    "y_e",
    "theta_e",
    "F_Fx",
    "v_c2y",
    "baseline_action_x",
    "baseline_action_y",
];
/// Number of per-step info numbers.
pub const INFO_DIM: usize = 8;
/// The scenario name that draws a random training scenario from each reset's seed.
pub const RANDOM_SCENARIO: &str = "random";
/// Seed stream of the episode seeds drawn for unseeded resets.
const EPISODE_SEED_STREAM: u64 = 40;

fn invalid(field: &str, reason: impl Into<String>) -> BaselineError {
    BaselineError::Invalid {
        field: field.into(),
        reason: reason.into(),
    }
}

/// Which UAV the agent flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Leader,
    Follower,
}

impl Role {
    /// `"leader"` or `"follower"`.
    pub fn parse(s: &str) -> Result<Self, BaselineError> {
        match s {
            "leader" => Ok(Role::Leader),
            "follower" => Ok(Role::Follower),
            other => Err(invalid(
                "role",
                format!("`{other}`: expected `leader` or `follower`"),
            )),
        }
    }

    /// Length of this role's observation vector.
    pub fn obs_dim(self) -> usize {
        match self {
            Role::Leader => LEADER_OBS_DIM,
            Role::Follower => FOLLOWER_OBS_DIM,
        }
    }
}

/// How an action enters the learned UAV's payload-level force.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionMode {
    /// The action is the force (`ForceOverride::Replace`).
    Replace,
    /// The action is added to the baseline controller's force (`ForceOverride::Residual`).
    Residual,
}

impl ActionMode {
    /// `"replace"` or `"residual"`.
    pub fn parse(s: &str) -> Result<Self, BaselineError> {
        match s {
            "replace" => Ok(ActionMode::Replace),
            "residual" => Ok(ActionMode::Residual),
            other => Err(invalid(
                "action_mode",
                format!("`{other}`: expected `replace` or `residual`"),
            )),
        }
    }
}

/// The disturbance an episode flies with.
#[derive(Debug, Clone, PartialEq)]
pub enum DisturbanceChoice {
    /// The scenario's own (for `random`: a random row of the paper's table, or none).
    ScenarioDefault,
    /// No random forces, wind, impulses or dropouts.
    Off,
    /// Row 1, 2 or 3 of the paper's table of disturbances and noise.
    Paper(u32),
    /// The `[disturbance]` table of a TOML scenario file (its plant and sensors are not used).
    File(PathBuf),
}

impl DisturbanceChoice {
    /// `None` -> scenario default; `"none"`; `"noise1"`..`"noise3"`; a path ending in `.toml`.
    pub fn parse(s: Option<&str>) -> Result<Self, BaselineError> {
        match s {
            None => Ok(Self::ScenarioDefault),
            Some("none") => Ok(Self::Off),
            Some("noise1") => Ok(Self::Paper(1)),
            Some("noise2") => Ok(Self::Paper(2)),
            Some("noise3") => Ok(Self::Paper(3)),
            Some(p) if p.ends_with(".toml") => Ok(Self::File(PathBuf::from(p))),
            Some(other) => Err(invalid(
                "disturbance",
                format!("`{other}`: expected None, `none`, `noise1`..`noise3` or a .toml path"),
            )),
        }
    }
}

/// Ranges of the random training scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RandomScenarioConfig {
    /// Number of waypoints, inclusive range.
    pub waypoints: (usize, usize),
    /// Waypoints lie in [-half_box, half_box]^2 [m].
    pub half_box: f64,
    /// Shortest distance between consecutive waypoints [m].
    pub min_leg: f64,
    /// Peak reference speed range, `MinSnap::with_speed` [m/s].
    pub speed: (f64, f64),
    /// Payload mass range [kg].
    pub payload_mass: (f64, f64),
    /// Cable length range, drawn separately for each cable [m].
    pub cable_length: (f64, f64),
}

impl Default for RandomScenarioConfig {
    fn default() -> Self {
        Self {
            waypoints: (3, 6),
            half_box: 5.0,
            min_leg: 1.5,
            speed: (0.3, 0.8),
            payload_mass: (0.4, 0.6),
            cable_length: (0.15, 0.22),
        }
    }
}

/// Everything that fixes an environment.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvConfig {
    pub role: Role,
    /// A name of [`scenarios::NAMES`] or [`RANDOM_SCENARIO`].
    pub scenario: String,
    pub disturbance: DisturbanceChoice,
    /// Replaces plant, sensors and disturbance by those of a TOML file (applied before
    /// `disturbance`).
    pub scenario_file: Option<PathBuf>,
    pub action_mode: ActionMode,
    /// Outer periods per environment step.
    pub action_repeat: usize,
    pub privileged: bool,
    pub team_reward: bool,
    /// Truncate after this much simulated time [s].
    pub max_episode_seconds: Option<f64>,
    /// Record the closed loop's trace (needed for `metrics`).
    pub record_trace: bool,
    pub random: RandomScenarioConfig,
    /// The leader's `Replace` range [N].
    pub leader_bounds: ForceBounds,
    /// The follower's `Replace` range, +- per component [N].
    pub follower_bound: f64,
    /// The `Residual` range, +- per component [N].
    pub residual_bound: f64,
    /// The gains of the baseline stack(s) in the episode ([`crate::gains`]).
    pub gains: GainChoice,
}

impl EnvConfig {
    /// Defaults for a role: figure-8, scenario disturbance, `Replace`, 5 periods per step.
    pub fn new(role: Role) -> Self {
        Self {
            role,
            scenario: "figure8".into(),
            disturbance: DisturbanceChoice::ScenarioDefault,
            scenario_file: None,
            action_mode: ActionMode::Replace,
            action_repeat: 5,
            privileged: false,
            team_reward: false,
            max_episode_seconds: None,
            record_trace: false,
            random: RandomScenarioConfig::default(),
            leader_bounds: ForceBounds::experiment(),
            follower_bound: 2.0,
            residual_bound: 1.0,
            gains: GainChoice::default(),
        }
    }

    /// Checks every field that can be checked without building an episode.
    pub fn validate(&self) -> Result<(), BaselineError> {
        if self.scenario != RANDOM_SCENARIO && !scenarios::NAMES.contains(&self.scenario.as_str()) {
            return Err(BaselineError::UnknownScenario(format!(
                "unknown scenario `{}` (known: {}, {RANDOM_SCENARIO})",
                self.scenario,
                scenarios::NAMES.join(", ")
            )));
        }
        if !(1..=10_000).contains(&self.action_repeat) {
            return Err(invalid(
                "action_repeat",
                format!("must be in 1..=10000, got {}", self.action_repeat),
            ));
        }
        if let Some(s) = self.max_episode_seconds {
            if !(s.is_finite() && s > 0.0) {
                return Err(invalid(
                    "max_episode_seconds",
                    format!("must be finite and > 0, got {s}"),
                ));
            }
        }
        self.leader_bounds.validate()?;
        for (name, v) in [
            ("follower_bound", self.follower_bound),
            ("residual_bound", self.residual_bound),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(name, format!("must be finite and > 0, got {v}")));
            }
        }
        let r = &self.random;
        if r.waypoints.0 < 2 || r.waypoints.0 > r.waypoints.1 {
            return Err(invalid("random.waypoints", "need 2 <= min <= max"));
        }
        for (name, (lo, hi)) in [
            ("random.speed", r.speed),
            ("random.payload_mass", r.payload_mass),
            ("random.cable_length", r.cable_length),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
                return Err(invalid(
                    name,
                    format!("need 0 < min <= max, got ({lo}, {hi})"),
                ));
            }
        }
        if !(r.half_box.is_finite() && r.min_leg.is_finite() && r.min_leg > 0.0)
            || r.min_leg > r.half_box
        {
            return Err(invalid("random", "need 0 < min_leg <= half_box"));
        }
        Ok(())
    }
}

/// A random training scenario from `seed`: 3-6 waypoints in a 10 m box joined by minimum snap at
/// a random peak speed (sec. VII-B), a random row (or none) of the paper's disturbance table, and
/// domain-randomised payload mass and cable lengths. Plant, gains and the baseline's models are
/// those of the simulation scenarios; the baseline's models take the drawn values (as
/// `ClosedLoop::new` gives them the plant's).
pub fn random_spec(
    cfg: &RandomScenarioConfig,
    gains: GainChoice,
    seed: u64,
) -> Result<ScenarioSpec, BaselineError> {
    let mut spec = scenarios::by_name_with("figure8", gains)?;
    spec.name = RANDOM_SCENARIO.into();
    let mut rng = Rng::new(seed, stream::SCENARIO);
    let span = (cfg.waypoints.1 - cfg.waypoints.0 + 1) as u64;
    let n = cfg.waypoints.0 + (rng.next_u64() % span) as usize;
    let h = cfg.half_box;
    let mut points: Vec<Vector2<f64>> = Vec::with_capacity(n);
    let mut attempts = 0;
    while points.len() < n {
        attempts += 1;
        if attempts > 10_000 {
            return Err(invalid(
                "random",
                "could not place waypoints min_leg apart inside the box",
            ));
        }
        let p = Vector2::new(rng.uniform_in(-h, h), rng.uniform_in(-h, h));
        if points.last().is_none_or(|q| (p - q).norm() >= cfg.min_leg) {
            points.push(p);
        }
    }
    let speed = rng.uniform_in(cfg.speed.0, cfg.speed.1);
    let trajectory = MinSnap::with_speed(&points, speed)?;
    spec.reference = RefSpec {
        segment_times: trajectory.segment_times().to_vec(),
        waypoints: points,
    };
    let row = rng.next_u64() % 4;
    spec.env.disturbance = if row == 0 {
        DisturbanceConfig::default()
    } else {
        DisturbanceConfig::paper_run(row as u32)?
    };
    let mut dr = Rng::new(seed, stream::DOMAIN_RANDOMISATION);
    let payload = &mut spec.env.plant.payload;
    payload.mass = dr.uniform_in(cfg.payload_mass.0, cfg.payload_mass.1);
    payload.cable_leader = dr.uniform_in(cfg.cable_length.0, cfg.cable_length.1);
    payload.cable_follower = dr.uniform_in(cfg.cable_length.0, cfg.cable_length.1);
    Ok(spec)
}

/// The numbers of one step's `info` (see [`INFO_KEYS`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepInfo {
    pub values: [f64; INFO_DIM],
}

/// One step's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct StepResult {
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    /// Why the episode ended, if it did.
    pub reason: Option<String>,
    pub info: StepInfo,
}

/// Quantities of the episode's stacks the observations scale by.
#[derive(Debug, Clone, Copy)]
struct EpisodeConsts {
    half_weight: f64,
    cable_leader: f64,
    cable_follower: f64,
    z_leader: f64,
    z_follower: f64,
}

struct Episode {
    lp: ClosedLoop,
    consts: EpisodeConsts,
    ended: bool,
}

/// One environment: a [`ClosedLoop`] per episode with one UAV's force overridden by actions.
pub struct TandemEnv {
    config: EnvConfig,
    /// The named scenario's spec with `scenario_file` and `disturbance` applied (None for random).
    named: Option<ScenarioSpec>,
    file_env: Option<Scenario>,
    disturbance: Option<DisturbanceConfig>,
    seeds: Rng,
    episode: Option<Episode>,
    seed: u64,
}

impl TandemEnv {
    /// Validates `config`, reads its files once; `entropy` seeds the episode seeds of resets
    /// without a seed until the first seeded reset.
    pub fn new(config: EnvConfig, entropy: u64) -> Result<Self, BaselineError> {
        config.validate()?;
        let file_env = match &config.scenario_file {
            Some(p) => Some(Scenario::from_file(p)?),
            None => None,
        };
        let disturbance = match &config.disturbance {
            DisturbanceChoice::ScenarioDefault => None,
            DisturbanceChoice::Off => Some(DisturbanceConfig::default()),
            DisturbanceChoice::Paper(row) => Some(DisturbanceConfig::paper_run(*row)?),
            DisturbanceChoice::File(p) => Some(Scenario::from_file(p)?.disturbance),
        };
        let mut env = Self {
            config,
            named: None,
            file_env,
            disturbance,
            seeds: Rng::new(entropy, EPISODE_SEED_STREAM),
            episode: None,
            seed: 0,
        };
        if env.config.scenario != RANDOM_SCENARIO {
            let mut spec = scenarios::by_name_with(&env.config.scenario, env.config.gains)?;
            env.customise(&mut spec);
            spec.env.validate()?;
            env.named = Some(spec);
        }
        Ok(env)
    }

    fn customise(&self, spec: &mut ScenarioSpec) {
        if let Some(file) = &self.file_env {
            spec.env = file.clone();
        }
        if let Some(d) = &self.disturbance {
            spec.env.disturbance = d.clone();
        }
    }

    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// Simulated time one step covers [s]: `action_repeat` outer periods of the scenario's
    /// timing (a step that ends the episode may be shorter).
    pub fn step_seconds(&self) -> Result<f64, BaselineError> {
        let spec = match &self.named {
            Some(s) => s.clone(),
            None => {
                let mut s = random_spec(&self.config.random, self.config.gains, 0)?;
                self.customise(&mut s);
                s
            }
        };
        Ok(spec.env.plant.dt * (spec.timing.outer_steps * self.config.action_repeat) as f64)
    }

    /// Length of the observation vector.
    pub fn obs_dim(&self) -> usize {
        self.config.role.obs_dim()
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
    /// `seed`; with `None` the next seed of that stream is used. Writes the first observation.
    pub fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<StepInfo, BaselineError> {
        self.check_obs_len(obs)?;
        let seed = match seed {
            Some(s) => {
                self.seeds = Rng::new(s, EPISODE_SEED_STREAM);
                s
            }
            None => self.seeds.next_u64(),
        };
        // A failed build leaves no episode behind, so a later step cannot run a stale one.
        self.episode = None;
        let spec = match &self.named {
            Some(s) => s.clone(),
            None => {
                let mut s = random_spec(&self.config.random, self.config.gains, seed)?;
                self.customise(&mut s);
                s
            }
        };
        let mut lp = ClosedLoop::new(&spec, seed)?;
        lp.set_recording(self.config.record_trace);
        let p = &spec.env.plant.payload;
        let consts = EpisodeConsts {
            half_weight: 0.5 * p.mass * spec.env.plant.gravity,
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
        });
        self.observe(obs)?;
        Ok(self.info())
    }

    fn check_obs_len(&self, obs: &[f32]) -> Result<(), BaselineError> {
        if obs.len() != self.obs_dim() {
            return Err(invalid(
                "obs",
                format!(
                    "buffer of length {} for an observation of {}",
                    obs.len(),
                    self.obs_dim()
                ),
            ));
        }
        Ok(())
    }

    fn episode(&self) -> Result<&Episode, BaselineError> {
        self.episode
            .as_ref()
            .ok_or_else(|| invalid("env", "no episode: call reset() first"))
    }

    /// The force override an action stands for (`None`: the baseline's own force).
    pub fn action_override(
        &self,
        action: Option<[f32; 2]>,
    ) -> Result<ForceOverride, BaselineError> {
        let Some(a) = action else {
            return Ok(ForceOverride::None);
        };
        if let Some(i) = a.iter().position(|v| !v.is_finite()) {
            return Err(invalid(
                "action",
                format!("component {i} is {} (must be finite)", a[i]),
            ));
        }
        let a = Vector2::new(
            f64::from(a[0]).clamp(-1.0, 1.0),
            f64::from(a[1]).clamp(-1.0, 1.0),
        );
        Ok(match self.config.action_mode {
            ActionMode::Residual => ForceOverride::Residual(a * self.config.residual_bound),
            ActionMode::Replace => {
                // Interpolating between the corners hits both bounds exactly at a = +-1.
                let (lo, hi) = self.replace_range();
                let u = (a + Vector2::repeat(1.0)) * 0.5;
                ForceOverride::Replace(
                    lo.component_mul(&(Vector2::repeat(1.0) - u)) + hi.component_mul(&u),
                )
            }
        })
    }

    /// Lower and upper corners of the `Replace` force range [N].
    fn replace_range(&self) -> (Vector2<f64>, Vector2<f64>) {
        match self.config.role {
            Role::Leader => {
                let b = &self.config.leader_bounds;
                (
                    Vector2::new(b.x_min, b.y_min),
                    Vector2::new(b.x_max, b.y_max),
                )
            }
            Role::Follower => (
                Vector2::repeat(-self.config.follower_bound),
                Vector2::repeat(self.config.follower_bound),
            ),
        }
    }

    /// The action that, in this mode, stands for the baseline controller's force of the last
    /// outer step (clipped into [-1, 1]): zeros in `Residual` mode. Informational: the force the
    /// baseline will compute at the next outer step is not known before it runs, so exact
    /// baseline steps take `action = None`.
    pub fn baseline_action(&self) -> [f64; 2] {
        let Some(ep) = self.episode.as_ref() else {
            return [0.0; 2];
        };
        if self.config.action_mode == ActionMode::Residual {
            return [0.0; 2];
        }
        let own = match self.config.role {
            Role::Leader => ep.lp.leader_telemetry().control.map(|c| c.force),
            Role::Follower => ep.lp.follower_telemetry().control.map(|c| c.force),
        };
        let Some(f) = own else {
            return [0.0; 2];
        };
        let (lo, hi) = self.replace_range();
        let a = (f - lo).component_div(&(hi - lo)) * 2.0 - Vector2::repeat(1.0);
        [a.x.clamp(-1.0, 1.0), a.y.clamp(-1.0, 1.0)]
    }

    /// One environment step: `action_repeat` outer periods with the action held (`None`: the
    /// baseline's own force, bit-identical to `ClosedLoop::advance`). Writes the observation.
    pub fn step(
        &mut self,
        action: Option<[f32; 2]>,
        obs: &mut [f32],
    ) -> Result<StepResult, BaselineError> {
        self.check_obs_len(obs)?;
        let ovr = self.action_override(action)?;
        let (role, repeat, limit) = (
            self.config.role,
            self.config.action_repeat,
            self.config.max_episode_seconds,
        );
        let ep = self
            .episode
            .as_mut()
            .ok_or_else(|| invalid("env", "no episode: call reset() first"))?;
        if ep.ended {
            return Err(invalid("env", "the episode has ended: call reset() first"));
        }
        let (leader, follower) = match role {
            Role::Leader => (ovr, ForceOverride::None),
            Role::Follower => (ForceOverride::None, ovr),
        };
        let half_dt = 0.5 * ep.lp.sim().dt();
        let time_up = |lp: &ClosedLoop| limit.is_some_and(|s| lp.time() >= s - half_dt);
        let mut error = None;
        for _ in 0..repeat {
            if ep.lp.done() || time_up(&ep.lp) {
                break;
            }
            if let Err(e) = ep.lp.step_period(leader, follower) {
                error = Some(e);
                break;
            }
        }
        let (terminated, truncated, reason) = if let Some(e) = error {
            (true, false, Some(format!("error: {e}")))
        } else if let Some(f) = ep.lp.failure() {
            (true, false, Some(f.to_string()))
        } else if ep.lp.done() {
            (false, true, Some("end of scenario".to_string()))
        } else if time_up(&ep.lp) {
            (false, true, Some("time limit".to_string()))
        } else {
            (false, false, None)
        };
        ep.ended = terminated || truncated;
        let reward = reward(role, self.config.team_reward, &ep.lp);
        self.observe(obs)?;
        Ok(StepResult {
            reward,
            terminated,
            truncated,
            reason,
            info: self.info(),
        })
    }

    /// Ground-truth tracking errors and the baseline action at the current instant.
    pub fn info(&self) -> StepInfo {
        let Some(ep) = self.episode.as_ref() else {
            return StepInfo::default();
        };
        let truth = ep.lp.truth();
        let e = truth_errors(&ep.lp);
        let b = self.baseline_action();
        StepInfo {
            values: [
                truth.time, e.x_e, e.y_e, e.theta_e, e.f_fx, e.v_c2y, b[0], b[1],
            ],
        }
    }

    /// Writes the current observation of the learned UAV into `obs`.
    pub fn observe(&self, obs: &mut [f32]) -> Result<(), BaselineError> {
        self.check_obs_len(obs)?;
        let ep = self.episode()?;
        let k = &ep.consts;
        let lp = &ep.lp;
        match (self.config.role, self.config.privileged) {
            (Role::Leader, false) => leader_obs(lp.leader_telemetry(), k, obs),
            (Role::Leader, true) => {
                leader_obs_privileged(lp.leader_telemetry(), lp.truth(), k, obs)
            }
            (Role::Follower, false) => follower_obs(lp.follower_telemetry(), k, obs),
            (Role::Follower, true) => {
                follower_obs_privileged(lp.follower_telemetry(), lp.truth(), k, obs)
            }
        }
        for v in obs.iter_mut() {
            *v = if v.is_finite() {
                v.clamp(-OBS_LIMIT, OBS_LIMIT)
            } else {
                0.0
            };
        }
        Ok(())
    }

    /// From time `at` (default: now) the leader follows a minimum-snap reference from the active
    /// reference's position at `at` through `waypoints` (as Simulation 2's switch); the follower
    /// is not told. Extends the scenario's end to the new reference's.
    pub fn schedule_leader_reference(
        &mut self,
        at: Option<f64>,
        waypoints: &[Vector2<f64>],
        segment_times: &[f64],
    ) -> Result<(), BaselineError> {
        let ep = self
            .episode
            .as_mut()
            .ok_or_else(|| invalid("env", "no episode: call reset() first"))?;
        let t = at.unwrap_or_else(|| ep.lp.time());
        if !(t.is_finite() && t >= 0.0) {
            return Err(invalid("at", format!("must be finite and >= 0, got {t}")));
        }
        let now = ep.lp.reference_at(t);
        let mut points = vec![now.p];
        points.extend_from_slice(waypoints);
        let reference = MinSnap::with_start(&points, segment_times, &StartState::of(&now))?;
        ep.lp.schedule_leader_reference(t, Box::new(reference));
        Ok(())
    }
}

/// Ground-truth errors the rewards and `info` use.
struct TruthErrors {
    x_e: f64,
    y_e: f64,
    theta_e: f64,
    /// F_F along the true x^B [N].
    f_fx: f64,
    /// Velocity of c2 along the true y^B [m/s].
    v_c2y: f64,
}

fn truth_errors(lp: &ClosedLoop) -> TruthErrors {
    let truth = lp.truth();
    let theta = truth.payload_yaw();
    let reference = lp.reference_at(truth.time);
    let (x_e, y_e, theta_e) = tracking_errors(&reference, &truth.c2_position.xy(), theta);
    let (x_b, y_b) = frame(theta);
    TruthErrors {
        x_e,
        y_e,
        theta_e,
        f_fx: truth.follower_cable.force_on_payload.dot(&x_b),
        v_c2y: truth.c2_velocity.dot(&y_b),
    }
}

/// The per-step reward of the module docs (objectives of eqs 6-7 and of the follower, sec. V).
fn reward(role: Role, team: bool, lp: &ClosedLoop) -> f64 {
    let e = truth_errors(lp);
    let tracking = 0.5 * (-(e.x_e * e.x_e + e.y_e * e.y_e) / 0.25).exp()
        + 0.5 * (-(e.theta_e * e.theta_e) / 0.25).exp();
    let r = match role {
        Role::Leader => tracking,
        Role::Follower => {
            let own =
                0.5 * (-(e.f_fx * e.f_fx) / 0.25).exp() + 0.5 * (-(e.v_c2y * e.v_c2y) / 0.04).exp();
            if team {
                0.5 * (own + tracking)
            } else {
                own
            }
        }
    };
    if r.is_finite() {
        r
    } else {
        0.0
    }
}

/// The payload frame of yaw `theta`: x^B and y^B = e3 x x^B.
fn frame(theta: f64) -> (Vector3<f64>, Vector3<f64>) {
    let (c, s) = (theta.cos(), theta.sin());
    (Vector3::new(c, s, 0.0), Vector3::new(-s, c, 0.0))
}

fn in_frame(v: &Vector3<f64>, x_b: &Vector3<f64>, y_b: &Vector3<f64>) -> (f64, f64) {
    (v.dot(x_b), v.dot(y_b))
}

fn in_frame2(v: &Vector2<f64>, x_b: &Vector3<f64>, y_b: &Vector3<f64>) -> (f64, f64) {
    in_frame(&Vector3::new(v.x, v.y, 0.0), x_b, y_b)
}

fn write(obs: &mut [f32], values: &[f64]) {
    for (o, v) in obs.iter_mut().zip(values) {
        *o = *v as f32;
    }
}

/// The reference-derived part of the leader's observation (0-7) in the frame of yaw `theta`.
fn leader_reference_part(r: &RefSample, p_c2: &Vector2<f64>, theta: f64) -> [f64; 8] {
    let (x_b, y_b) = frame(theta);
    let (x_e, y_e, th_e) = tracking_errors(r, p_c2, theta);
    let (ax, ay) = in_frame2(&r.a, &x_b, &y_b);
    [x_e, y_e, th_e.sin(), th_e.cos(), r.v_r, r.w_r, ax, ay]
}

fn leader_obs(lt: &LeaderTelemetry, k: &EpisodeConsts, obs: &mut [f32]) {
    obs.fill(0.0);
    let (Some(own), Some(pe)) = (lt.own, lt.payload) else {
        return;
    };
    let (x_b, y_b) = frame(pe.theta);
    let head = leader_reference_part(&lt.reference, &pe.p_c2.xy(), pe.theta);
    let (ffx, ffy) = in_frame(&pe.follower_force, &x_b, &y_b);
    let (flx, fly) = in_frame(&own.force, &x_b, &y_b);
    let (vx, vy) = in_frame(&own.velocity, &x_b, &y_b);
    let (dx, dy) = in_frame(&(own.position - pe.p_c1), &x_b, &y_b);
    let tail = [
        pe.v,
        pe.omega,
        ffx / 2.0,
        ffy / 2.0,
        flx / 2.0,
        fly / 2.0,
        (own.force.z - k.half_weight) / 2.0,
        vx,
        vy,
        own.velocity.z,
        dx / k.cable_leader,
        dy / k.cable_leader,
        (own.position.z - k.z_leader) / 0.1,
        lt.force_cmd.x / 5.0,
        lt.force_cmd.y / 5.0,
        1.0,
    ];
    write(&mut obs[..8], &head);
    write(&mut obs[8..], &tail);
}

fn leader_obs_privileged(
    lt: &LeaderTelemetry,
    t: &GroundTruth,
    k: &EpisodeConsts,
    obs: &mut [f32],
) {
    let theta = t.payload_yaw();
    let (x_b, y_b) = frame(theta);
    let head = leader_reference_part(&lt.reference, &t.c2_position.xy(), theta);
    let ff = t.follower_cable.force_on_payload;
    let fl = t.leader_cable.force_on_payload;
    let (ffx, ffy) = in_frame(&ff, &x_b, &y_b);
    let (flx, fly) = in_frame(&fl, &x_b, &y_b);
    let (vx, vy) = in_frame(&t.leader.velocity, &x_b, &y_b);
    let (dx, dy) = in_frame(&(t.leader.position - t.c1_position), &x_b, &y_b);
    let tail = [
        t.c1_velocity.dot(&x_b),
        t.payload_yaw_rate(),
        ffx / 2.0,
        ffy / 2.0,
        flx / 2.0,
        fly / 2.0,
        (fl.z - k.half_weight) / 2.0,
        vx,
        vy,
        t.leader.velocity.z,
        dx / k.cable_leader,
        dy / k.cable_leader,
        (t.leader.position.z - k.z_leader) / 0.1,
        lt.force_cmd.x / 5.0,
        lt.force_cmd.y / 5.0,
        1.0,
    ];
    write(&mut obs[..8], &head);
    write(&mut obs[8..], &tail);
}

/// The follower controller's internal quantities (7-11).
fn follower_controller_part(ft: &FollowerTelemetry, k: &EpisodeConsts) -> [f64; 5] {
    ft.control.map_or([0.0; 5], |c| {
        [
            c.e / k.cable_follower,
            c.e_dot / 0.5,
            c.kappa.clamp(-5.0, 5.0),
            c.a_n,
            if c.triggered { 1.0 } else { 0.0 },
        ]
    })
}

fn follower_obs(ft: &FollowerTelemetry, k: &EpisodeConsts, obs: &mut [f32]) {
    obs.fill(0.0);
    let (Some(own), Some(ctrl)) = (ft.own, ft.control) else {
        return;
    };
    let theta = ctrl.axis.y.atan2(ctrl.axis.x);
    let (x_b, y_b) = frame(theta);
    let (vx, vy) = in_frame(&own.velocity, &x_b, &y_b);
    let head = [
        ctrl.f_hat_x / 2.0,
        ctrl.f_hat_y / 2.0,
        (own.force.z - k.half_weight) / 2.0,
        vx,
        vy,
        own.velocity.z,
        (own.position.z - k.z_follower) / 0.1,
    ];
    write(&mut obs[..7], &head);
    write(&mut obs[7..12], &follower_controller_part(ft, k));
    write(
        &mut obs[12..],
        &[ft.force_cmd.x / 2.0, ft.force_cmd.y / 2.0, 1.0],
    );
}

fn follower_obs_privileged(
    ft: &FollowerTelemetry,
    t: &GroundTruth,
    k: &EpisodeConsts,
    obs: &mut [f32],
) {
    let (x_b, y_b) = frame(t.payload_yaw());
    let ff = t.follower_cable.force_on_payload;
    let (fx, fy) = in_frame(&ff, &x_b, &y_b);
    let (vx, vy) = in_frame(&t.follower.velocity, &x_b, &y_b);
    let head = [
        fx / 2.0,
        fy / 2.0,
        (ff.z - k.half_weight) / 2.0,
        vx,
        vy,
        t.follower.velocity.z,
        (t.follower.position.z - k.z_follower) / 0.1,
    ];
    write(&mut obs[..7], &head);
    write(&mut obs[7..12], &follower_controller_part(ft, k));
    write(
        &mut obs[12..],
        &[ft.force_cmd.x / 2.0, ft.force_cmd.y / 2.0, 1.0],
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(role: Role, scenario: &str) -> TandemEnv {
        let mut c = EnvConfig::new(role);
        c.scenario = scenario.into();
        c.max_episode_seconds = Some(1.0);
        TandemEnv::new(c, 7).unwrap()
    }

    #[test]
    fn baseline_steps_reproduce_the_closed_loop_bitwise() {
        let mut c = EnvConfig::new(Role::Leader);
        c.record_trace = true;
        c.max_episode_seconds = Some(0.5);
        let mut e = TandemEnv::new(c, 0).unwrap();
        let mut obs = vec![0.0; e.obs_dim()];
        e.reset(Some(11), &mut obs).unwrap();
        let mut steps = 0;
        while !e.step(None, &mut obs).unwrap().truncated {
            steps += 1;
        }
        // 0.5 s of 10 ms periods, 5 per step: the tenth step truncates.
        assert_eq!(steps + 1, 10);
        let mut reference = ClosedLoop::new(&scenarios::by_name("figure8").unwrap(), 11).unwrap();
        reference.advance(0.5).unwrap();
        let (a, b) = (e.closed_loop().unwrap().trace(), reference.trace());
        assert_eq!(a.rows.len(), 50);
        assert_eq!(a.rows, b.rows);
    }

    #[test]
    fn same_seed_same_observations_and_reset_restarts() {
        let run = |e: &mut TandemEnv, seed| {
            let mut obs = vec![0.0; e.obs_dim()];
            e.reset(Some(seed), &mut obs).unwrap();
            let mut all = obs.clone();
            for i in 0..8 {
                let a = [(i as f32 * 0.3).sin(), 0.2];
                e.step(Some(a), &mut obs).unwrap();
                all.extend_from_slice(&obs);
            }
            all
        };
        let mut e = env(Role::Follower, "figure8");
        let first = run(&mut e, 5);
        assert_eq!(first, run(&mut e, 5));
        assert_ne!(first, run(&mut e, 6));
    }

    #[test]
    fn observations_become_valid_and_stay_bounded() {
        for role in [Role::Leader, Role::Follower] {
            let mut e = env(role, "figure8");
            let mut obs = vec![0.0; e.obs_dim()];
            e.reset(Some(1), &mut obs).unwrap();
            assert!(obs.iter().all(|v| *v == 0.0), "no estimate yet at t = 0");
            for _ in 0..4 {
                e.step(None, &mut obs).unwrap();
            }
            assert_eq!(*obs.last().unwrap(), 1.0, "{role:?} estimators running");
            assert!(obs.iter().all(|v| v.abs() <= OBS_LIMIT));
        }
    }

    #[test]
    fn leader_heading_features_are_a_unit_vector() {
        let mut e = env(Role::Leader, "figure8");
        let mut obs = vec![0.0; e.obs_dim()];
        e.reset(Some(2), &mut obs).unwrap();
        for _ in 0..6 {
            e.step(None, &mut obs).unwrap();
        }
        let n = (obs[2] * obs[2] + obs[3] * obs[3]).sqrt();
        assert!((n - 1.0).abs() < 1e-5, "sin^2 + cos^2 = {n}");
        // At rest on the reference's start the estimated tracking error is small.
        assert!(obs[0].abs() < 0.5 && obs[1].abs() < 0.5, "{:?}", &obs[..2]);
    }

    #[test]
    fn actions_map_onto_the_stated_force_ranges() {
        let e = env(Role::Leader, "figure8");
        assert_eq!(
            e.action_override(Some([-1.0, 1.0])).unwrap(),
            ForceOverride::Replace(Vector2::new(-2.6, 10.0))
        );
        assert_eq!(
            e.action_override(Some([1.0, -1.0])).unwrap(),
            ForceOverride::Replace(Vector2::new(2.0, -7.0))
        );
        // Out-of-range actions are clipped, NaN is refused.
        assert_eq!(
            e.action_override(Some([5.0, -5.0])).unwrap(),
            e.action_override(Some([1.0, -1.0])).unwrap()
        );
        let err = e.action_override(Some([f32::NAN, 0.0])).unwrap_err();
        assert!(err.to_string().contains("component 0"), "{err}");
        let f = env(Role::Follower, "figure8");
        assert_eq!(
            f.action_override(Some([0.5, -1.0])).unwrap(),
            ForceOverride::Replace(Vector2::new(1.0, -2.0))
        );
    }

    #[test]
    fn episode_truncates_at_the_time_limit_and_then_needs_a_reset() {
        let mut e = env(Role::Leader, "S");
        let mut obs = vec![0.0; e.obs_dim()];
        e.reset(Some(0), &mut obs).unwrap();
        let mut last = None;
        for _ in 0..100 {
            let r = e.step(Some([0.0, 0.0]), &mut obs).unwrap();
            if r.terminated || r.truncated {
                last = Some(r);
                break;
            }
        }
        let r = last.expect("a 1 s episode ends within 100 steps");
        assert!(
            r.terminated || r.reason.as_deref() == Some("time limit"),
            "{r:?}"
        );
        assert!(e.needs_reset());
        assert!(e
            .step(None, &mut obs)
            .unwrap_err()
            .to_string()
            .contains("reset"));
        e.reset(None, &mut obs).unwrap();
        assert!(!e.needs_reset());
    }

    #[test]
    fn random_scenarios_follow_the_seed_and_stay_in_their_ranges() {
        let cfg = RandomScenarioConfig::default();
        let g = GainChoice::default();
        let a = random_spec(&cfg, g, 3).unwrap();
        assert_eq!(a, random_spec(&cfg, g, 3).unwrap());
        let mut distinct = 0;
        for seed in 0..20 {
            let s = random_spec(&cfg, g, seed).unwrap();
            let n = s.reference.waypoints.len();
            assert!((3..=6).contains(&n));
            assert!(s
                .reference
                .waypoints
                .iter()
                .all(|p| p.x.abs() <= 5.0 && p.y.abs() <= 5.0));
            let p = &s.env.plant.payload;
            assert!((0.4..=0.6).contains(&p.mass));
            assert!((0.15..=0.22).contains(&p.cable_leader));
            assert!((0.15..=0.22).contains(&p.cable_follower));
            let peak = s.reference.build().unwrap().peak_speed();
            assert!((0.29..=0.81).contains(&peak), "peak speed {peak}");
            if s.reference != a.reference {
                distinct += 1;
            }
        }
        assert!(distinct >= 18);
    }

    #[test]
    fn bad_configurations_name_the_field() {
        let mut c = EnvConfig::new(Role::Leader);
        c.scenario = "figure9".into();
        assert!(TandemEnv::new(c, 0)
            .err()
            .unwrap()
            .to_string()
            .contains("figure9"));
        let mut c = EnvConfig::new(Role::Leader);
        c.action_repeat = 0;
        assert!(TandemEnv::new(c, 0)
            .err()
            .unwrap()
            .to_string()
            .contains("action_repeat"));
        let mut c = EnvConfig::new(Role::Leader);
        c.max_episode_seconds = Some(f64::NAN);
        assert!(TandemEnv::new(c, 0)
            .err()
            .unwrap()
            .to_string()
            .contains("max_episode_seconds"));
        assert!(DisturbanceChoice::parse(Some("noise4")).is_err());
        assert!(Role::parse("pilot").is_err());
        assert!(ActionMode::parse("add").is_err());
    }
}
