//! What fixes an environment: the role, the scenario, the action mode and the rest, with their
//! defaults and checks. The Python environments take exactly these keywords
//! ([`EnvConfig::keywords`]); nothing is validated or defaulted a second time there.

use super::random::RandomScenarioConfig;
use super::reward::Shaping;
use crate::error::TaskError;
use crate::scenarios;
use crate::scenarios::limits::{outside, Range};
use std::path::PathBuf;
use tandemlift_baselines::gains::GainChoice;
use tandemlift_baselines::leader_control::ForceBounds;

pub use super::agent::{ActionLevel, ActionMode, Agent};
use super::agent::{ACCEL_BOUND, ACTION_REPEAT, FORCE_BOUND, RATE_BOUND, RESIDUAL_FRACTION};
pub use super::random::RANDOM_SCENARIO;
pub use super::role::Role;

fn invalid(field: &str, reason: impl Into<String>) -> TaskError {
    TaskError::invalid(field, reason)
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
    pub fn parse(s: Option<&str>) -> Result<Self, TaskError> {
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

    /// The keyword value [`DisturbanceChoice::parse`] reads back as `self`.
    pub fn keyword(&self) -> Option<String> {
        match self {
            Self::ScenarioDefault => None,
            Self::Off => Some("none".into()),
            Self::Paper(row) => Some(format!("noise{row}")),
            Self::File(p) => Some(p.display().to_string()),
        }
    }
}

/// Everything that fixes an environment: the Task it flies (a scenario, its World's overrides,
/// the `random` ranges, the baseline's gains) and the [`Agent`] that learns in it.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvConfig {
    /// The learned UAV: role, action, reward and observation options.
    pub agent: Agent,
    /// A name of [`scenarios::NAMES`], a task file's path, or [`RANDOM_SCENARIO`].
    pub scenario: String,
    pub disturbance: DisturbanceChoice,
    /// Replaces plant, sensors and disturbance by those of a world file (applied before
    /// `disturbance`).
    pub scenario_file: Option<PathBuf>,
    /// Truncate after this much simulated time \[s\].
    pub max_episode_seconds: Option<f64>,
    /// Record the closed loop's trace (needed for `metrics`).
    pub record_trace: bool,
    pub random: RandomScenarioConfig,
    /// The file `random` was read from (None: the default ranges).
    pub random_ranges: Option<PathBuf>,
    /// The gains of the baseline stack(s) in the episode (`tandemlift_baselines::gains`).
    pub gains: GainChoice,
    /// Shaping terms added to every learned agent's reward (off by default).
    pub reward: Shaping,
}

impl EnvConfig {
    /// Defaults for a role: figure-8, scenario disturbance, the [`Agent::new`] defaults.
    pub fn new(role: Role) -> Self {
        Self {
            agent: Agent::new(role),
            scenario: "figure8".into(),
            disturbance: DisturbanceChoice::ScenarioDefault,
            scenario_file: None,
            max_episode_seconds: None,
            record_trace: false,
            random: RandomScenarioConfig::default(),
            random_ranges: None,
            gains: GainChoice::default(),
            reward: Shaping::default(),
        }
    }

    /// Checks every field that can be checked without building an episode.
    pub fn validate(&self) -> Result<(), TaskError> {
        let known = self.scenario == RANDOM_SCENARIO
            || scenarios::is_path(&self.scenario)
            || scenarios::NAMES.contains(&self.scenario.as_str());
        if !known {
            return Err(TaskError::UnknownScenario(format!(
                "unknown scenario `{}` (known: {}, {RANDOM_SCENARIO}, or a .toml scenario file)",
                self.scenario,
                scenarios::NAMES.join(", ")
            )));
        }
        self.agent.validate()?;
        if let Some(s) = self.max_episode_seconds {
            if !(s.is_finite() && s > 0.0) {
                return Err(invalid(
                    "max_episode_seconds",
                    format!("must be finite and > 0, got {s}"),
                ));
            }
        }
        self.random.validate()?;
        check_domains(&self.keywords())
    }
}

/// The weight of a reward shaping term: a pure number (negative weights penalise).
pub const SHAPING_WEIGHT: Range = Range::new(-1e3, 1e3, "");
/// The width of a reward shaping term's bell.
pub const SHAPING_WIDTH: Range = Range::new(1e-6, 1e3, "rad/s");
/// [`ACTION_REPEAT`] as a range of the keyword table.
const ACTION_REPEAT_RANGE: Range = Range::new(
    *ACTION_REPEAT.start() as f64,
    *ACTION_REPEAT.end() as f64,
    "periods",
);

/// Every keyword's value inside its [`Domain`], or an error in the keyword's own unit.
fn check_domains(keywords: &[Keyword]) -> Result<(), TaskError> {
    for k in keywords {
        if let Some(why) = k.domain.outside(&k.value, k.unit) {
            return Err(invalid(k.name, why));
        }
    }
    Ok(())
}

/// A keyword's value as the bindings see it.
#[derive(Debug, Clone, PartialEq)]
pub enum KeywordValue {
    Str(String),
    OptStr(Option<String>),
    Int(u64),
    Bool(bool),
    Float(f64),
    OptFloat(Option<f64>),
    /// x_min, x_max, y_min, y_max \[N\].
    Bounds([f64; 4]),
}

/// The value of keyword `name` among `keywords` (its kind, on a default configuration).
pub(crate) fn kind_of(keywords: Vec<Keyword>, name: &str) -> Option<KeywordValue> {
    keywords
        .into_iter()
        .find(|k| k.name == name)
        .map(|k| k.value)
}

/// One keyword of an environment: name, value, what it means, its unit and the values it
/// takes. The bindings build the env classes' signatures and docs from these.
#[derive(Debug, Clone, PartialEq)]
pub struct Keyword {
    pub name: &'static str,
    pub value: KeywordValue,
    pub doc: &'static str,
    /// The unit of a number (`-` for a pure number), empty for a name, path or flag.
    pub unit: &'static str,
    pub domain: Domain,
}

/// The values a keyword takes beyond its kind.
#[derive(Debug, Clone, PartialEq)]
pub enum Domain {
    /// Any value of its kind (text, a path, a flag), checked where it is used.
    Any,
    /// One of these names.
    Choice(&'static [&'static str]),
    /// A number in the range, in the range's unit (each entry, for a box).
    Range(Range),
    /// A finite number above this (None allowed where the kind is optional).
    Above(f64),
}

impl Domain {
    /// Why `value` is outside the domain (in `unit`), or None.
    pub fn outside(&self, value: &KeywordValue, unit: &str) -> Option<String> {
        use KeywordValue as V;
        let numbers: Vec<f64> = match value {
            V::Int(i) => vec![*i as f64],
            V::Float(f) => vec![*f],
            V::OptFloat(Some(f)) => vec![*f],
            V::Bounds(b) => b.to_vec(),
            _ => Vec::new(),
        };
        match self {
            Domain::Any => None,
            Domain::Choice(names) => match value {
                V::Str(s) if !names.contains(&s.as_str()) => Some(format!(
                    "`{s}`: expected one of {}",
                    names
                        .iter()
                        .map(|n| format!("`{n}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )),
                _ => None,
            },
            Domain::Range(range) => numbers.into_iter().find_map(|v| outside(*range, v)),
            Domain::Above(min) => numbers
                .into_iter()
                .find(|v| !(v.is_finite() && v > min))
                .map(|v| {
                    let unit = if unit.is_empty() || unit == "-" {
                        String::new()
                    } else {
                        format!(" {unit}")
                    };
                    format!("must be finite and > {min}{unit}, got {v}{unit}")
                }),
        }
    }
}

impl EnvConfig {
    /// Every keyword of the environments with its value in `self`; on [`EnvConfig::new`] these
    /// are the defaults, the only place they are written down. The bindings build their
    /// signatures and docs from this list and set values through [`EnvConfig::set_keyword`].
    pub fn keywords(&self) -> Vec<Keyword> {
        use KeywordValue as V;
        let b = &self.agent.leader_bounds;
        vec![
            Keyword {
                name: "scenario",
                value: V::Str(self.scenario.clone()),
                doc: "a named scenario (`tandemlift list`), a .toml scenario file with a [task], \
                      or `random` (training: random waypoints, payload and disturbance row drawn \
                      from each reset's seed)",
                unit: "",
                domain: Domain::Any,
            },
            Keyword {
                name: "disturbance",
                value: V::OptStr(self.disturbance.keyword()),
                doc: "None (the scenario's own), `none`, `noise1`..`noise3` (the paper's table) \
                      or a .toml scenario file whose [disturbance] table is used",
                unit: "",
                domain: Domain::Any,
            },
            Keyword {
                name: "scenario_file",
                value: V::OptStr(self.scenario_file.as_ref().map(|p| p.display().to_string())),
                doc: "a TOML scenario file replacing plant, sensors and disturbance",
                unit: "",
                domain: Domain::Any,
            },
            Keyword {
                name: "random_ranges",
                value: V::OptStr(self.random_ranges.as_ref().map(|p| p.display().to_string())),
                doc: "a .toml file with the `random` scenario's ranges ([random] table, as \
                      tasks/scenarios/ranges/default.toml); None: those defaults",
                unit: "",
                domain: Domain::Any,
            },
            Keyword {
                name: "action_mode",
                value: V::Str(self.agent.action_mode.name().into()),
                doc: "`replace` (the action is the force) or `residual` (added to the \
                      baseline's force)",
                unit: "",
                domain: Domain::Choice(&ActionMode::NAMES),
            },
            Keyword {
                name: "action_level",
                value: V::Str(self.agent.action_level.name().into()),
                doc: "where the action enters the UAV's stack: `payload_force` (the horizontal \
                      force on the payload, 2 numbers), `acceleration` (thrust-vector \
                      acceleration and yaw rate into the geometric controller), `ctbr` \
                      (collective thrust and body rates into the body-rate law) or \
                      `rotor_thrusts` (four rotor thrusts into the motors)",
                unit: "",
                domain: Domain::Choice(&ActionLevel::NAMES),
            },
            Keyword {
                name: "action_repeat",
                value: V::Int(self.agent.action_repeat as u64),
                doc: "control periods of the action level per step, 1..=10000: outer periods \
                      (10 ms) for `payload_force` and `acceleration`, inner periods (2 ms) for \
                      `ctbr` and `rotor_thrusts`",
                unit: "periods",
                domain: Domain::Range(ACTION_REPEAT_RANGE),
            },
            Keyword {
                name: "privileged",
                value: V::Bool(self.agent.privileged),
                doc: "ground-truth observations in the same layout (ablations only)",
                unit: "",
                domain: Domain::Any,
            },
            Keyword {
                name: "team_reward",
                value: V::Bool(self.agent.team_reward),
                doc: "follower: average its reward with the leader's tracking terms",
                unit: "",
                domain: Domain::Any,
            },
            Keyword {
                name: "max_episode_seconds",
                value: V::OptFloat(self.max_episode_seconds),
                doc: "truncate after this much simulated time [s]; None: the scenario's end",
                unit: "s",
                domain: Domain::Above(0.0),
            },
            Keyword {
                name: "record_trace",
                value: V::Bool(self.record_trace),
                doc: "keep the closed loop's trace (for metrics() and trace())",
                unit: "",
                domain: Domain::Any,
            },
            Keyword {
                name: "leader_bounds",
                value: V::Bounds([b.x_min, b.x_max, b.y_min, b.y_max]),
                doc: "the leader's `replace` force range (x_min, x_max, y_min, y_max) [N]",
                unit: "N",
                domain: Domain::Any,
            },
            Keyword {
                name: "follower_bound",
                value: V::Float(self.agent.follower_bound),
                doc: "the follower's `replace` force range, +- per component [N]",
                unit: "N",
                domain: Domain::Range(FORCE_BOUND),
            },
            Keyword {
                name: "residual_bound",
                value: V::Float(self.agent.residual_bound),
                doc: "the `residual` range, +- per component [N]",
                unit: "N",
                domain: Domain::Range(FORCE_BOUND),
            },
            Keyword {
                name: "accel_bound",
                value: V::Float(self.agent.accel_bound),
                doc: "`acceleration`: the `replace` range of each acceleration component, +- \
                      [m/s^2]",
                unit: "m/s^2",
                domain: Domain::Range(ACCEL_BOUND),
            },
            Keyword {
                name: "rate_bound",
                value: V::Float(self.agent.rate_bound),
                doc: "`ctbr`: the `replace` range of the roll and pitch rates, +- [rad/s]",
                unit: "rad/s",
                domain: Domain::Range(RATE_BOUND),
            },
            Keyword {
                name: "yaw_rate_bound",
                value: V::Float(self.agent.yaw_rate_bound),
                doc: "`acceleration` and `ctbr`: the `replace` range of the yaw rate, +- [rad/s]",
                unit: "rad/s",
                domain: Domain::Range(RATE_BOUND),
            },
            Keyword {
                name: "level_residual_fraction",
                value: V::Float(self.agent.level_residual_fraction),
                doc: "below `payload_force`: the `residual` range of each component, as a \
                      fraction of half its `replace` range",
                unit: "-",
                domain: Domain::Range(RESIDUAL_FRACTION),
            },
            Keyword {
                name: "gains",
                value: V::Str(self.gains.name().into()),
                doc: "the baseline's gain set: `tuned` (re-tuned for this plant, following the payload by the gain rule), `tuned_fixed` (the same numbers whatever the payload) or `paper`",
                unit: "",
                domain: Domain::Choice(&GainChoice::NAMES),
            },
            Keyword {
                name: "reward_yaw_rate_weight",
                value: V::Float(self.reward.yaw_rate_weight),
                doc: "adds weight * exp(-(w - w_r)^2 / width^2) to every learned agent's reward: \
                      the payload's true yaw rate w against the reference's w_r (0: off; in \
                      `info` as `reward_yaw_rate` when on)",
                unit: "-",
                domain: Domain::Range(SHAPING_WEIGHT),
            },
            Keyword {
                name: "reward_yaw_rate_width",
                value: V::Float(self.reward.yaw_rate_width),
                doc: "the width of the yaw-rate term",
                unit: "rad/s",
                domain: Domain::Range(SHAPING_WIDTH),
            },
            Keyword {
                name: "reward_eta2_weight",
                value: V::Float(self.reward.eta2_weight),
                doc: "adds weight * exp(-eta2^2 / width^2) to every learned agent's reward: \
                      eta2 = w_d - w the leader's yaw-rate error, w_d = w_r + v_r k2 y_e + k3 \
                      sin theta_e (eq 44) from the true errors and the gains the episode's \
                      leader flies with (0: off; in `info` as `reward_eta2` when on)",
                unit: "-",
                domain: Domain::Range(SHAPING_WEIGHT),
            },
            Keyword {
                name: "reward_eta2_width",
                value: V::Float(self.reward.eta2_width),
                doc: "the width of the eta2 term",
                unit: "rad/s",
                domain: Domain::Range(SHAPING_WIDTH),
            },
        ]
    }

    /// The kind of value keyword `name` takes (its default's), or None for an unknown keyword.
    pub fn keyword_kind(name: &str) -> Option<KeywordValue> {
        kind_of(EnvConfig::new(Role::Leader).keywords(), name)
    }

    /// Sets keyword `name`; a value of the wrong kind or out of its set of names is an
    /// [`TaskError::Invalid`] naming the keyword. Ranges are checked by [`EnvConfig::validate`].
    pub fn set_keyword(&mut self, name: &str, value: KeywordValue) -> Result<(), TaskError> {
        use KeywordValue as V;
        match (name, value) {
            ("scenario", V::Str(s)) => self.scenario = s,
            ("disturbance", V::OptStr(s)) => {
                self.disturbance = DisturbanceChoice::parse(s.as_deref())?
            }
            ("scenario_file", V::OptStr(s)) => self.scenario_file = s.map(PathBuf::from),
            ("random_ranges", V::OptStr(s)) => {
                let path = s.map(PathBuf::from);
                self.random = match &path {
                    Some(p) => RandomScenarioConfig::from_file(p)?,
                    None => RandomScenarioConfig::default(),
                };
                self.random_ranges = path;
            }
            ("action_mode", V::Str(s)) => self.agent.action_mode = ActionMode::parse(&s)?,
            ("action_level", V::Str(s)) => self.agent.action_level = ActionLevel::parse(&s)?,
            ("action_repeat", V::Int(n)) => {
                self.agent.action_repeat = usize::try_from(n).unwrap_or(usize::MAX)
            }
            ("privileged", V::Bool(b)) => self.agent.privileged = b,
            ("team_reward", V::Bool(b)) => self.agent.team_reward = b,
            ("max_episode_seconds", V::OptFloat(s)) => self.max_episode_seconds = s,
            ("record_trace", V::Bool(b)) => self.record_trace = b,
            ("leader_bounds", V::Bounds([x_min, x_max, y_min, y_max])) => {
                self.agent.leader_bounds = ForceBounds {
                    x_min,
                    x_max,
                    y_min,
                    y_max,
                }
            }
            ("follower_bound", V::Float(v)) => self.agent.follower_bound = v,
            ("residual_bound", V::Float(v)) => self.agent.residual_bound = v,
            ("accel_bound", V::Float(v)) => self.agent.accel_bound = v,
            ("rate_bound", V::Float(v)) => self.agent.rate_bound = v,
            ("yaw_rate_bound", V::Float(v)) => self.agent.yaw_rate_bound = v,
            ("level_residual_fraction", V::Float(v)) => self.agent.level_residual_fraction = v,
            ("gains", V::Str(s)) => self.gains = GainChoice::parse(&s)?,
            ("reward_yaw_rate_weight", V::Float(v)) => self.reward.yaw_rate_weight = v,
            ("reward_yaw_rate_width", V::Float(v)) => self.reward.yaw_rate_width = v,
            ("reward_eta2_weight", V::Float(v)) => self.reward.eta2_weight = v,
            ("reward_eta2_width", V::Float(v)) => self.reward.eta2_width = v,
            (name, value) => {
                return Err(match Self::keyword_kind(name) {
                    None => invalid(name, "unknown keyword"),
                    Some(kind) => invalid(
                        name,
                        format!("expected a value like {kind:?}, got {value:?}"),
                    ),
                })
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::team::TeamConfig;

    #[test]
    fn a_keywords_unit_is_its_ranges_and_every_default_is_inside_its_domain() {
        let keywords = EnvConfig::new(Role::Leader)
            .keywords()
            .into_iter()
            .chain(TeamConfig::default().keywords());
        for k in keywords {
            if let Domain::Range(r) = &k.domain {
                let unit = if r.unit.is_empty() { "-" } else { r.unit };
                let own = if k.unit.is_empty() { "-" } else { k.unit };
                assert_eq!(own, unit, "{}", k.name);
            }
            assert_eq!(k.domain.outside(&k.value, k.unit), None, "{}", k.name);
        }
    }

    #[test]
    fn a_value_outside_its_domain_is_refused_in_its_own_unit() {
        for (name, value, unit) in [
            ("rate_bound", 1e4, "rad/s"),
            ("accel_bound", 0.0, "m/s^2"),
            ("reward_eta2_width", 0.0, "rad/s"),
            ("follower_bound", -1.0, "N"),
        ] {
            let mut c = EnvConfig::new(Role::Follower);
            c.set_keyword(name, KeywordValue::Float(value)).unwrap();
            let err = c.validate().unwrap_err().to_string();
            assert!(err.contains(name) && err.contains(unit), "{err}");
        }
        let mut c = EnvConfig::new(Role::Follower);
        c.set_keyword("level_residual_fraction", KeywordValue::Float(10.0))
            .unwrap();
        let err = c.validate().unwrap_err().to_string();
        assert!(err.contains("[0.001, 1]") && !err.contains(" N"), "{err}");
    }
}
