//! The `[task]` tables as a file writes them: every key, its type, and that no other key is
//! there (serde, `deny_unknown_fields`), with the position of each value for the errors.

use crate::error::TaskError;
use serde::Deserialize;
use tandemlift_env::file::toml_error;
use tandemlift_env::world::World;
use toml::Spanned;

/// The `[task]` table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TaskTable {
    /// One line for `tandemlift list`.
    #[serde(default)]
    pub(super) description: String,
    /// Which of the paper's configurations the baseline stacks take: `simulation` (the
    /// simulation gains and an unbounded leader) or `experiment` (the flights' gains and the
    /// leader's force bounds).
    #[serde(default)]
    pub(super) baseline: Option<Spanned<String>>,
    /// Flight height of the bar z_r [m].
    pub(super) altitude: Option<Spanned<f64>>,
    pub(super) reference: Option<Spanned<ReferenceTable>>,
    pub(super) switch: Option<Spanned<SwitchTable>>,
    pub(super) world: Option<Spanned<WorldTable>>,
    pub(super) episode: Option<Spanned<EpisodeTable>>,
    pub(super) follower: Option<Spanned<FollowerTable>>,
}

/// `[task.follower]`: the follower's law. `paper` (the default) or `formation`, the
/// communicating follower that acts on the leader's broadcast when the World has a link.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FollowerTable {
    pub(super) law: Option<Spanned<String>>,
    pub(super) k_p: Option<Spanned<f64>>,
    pub(super) k_v: Option<Spanned<f64>>,
    pub(super) k_a: Option<Spanned<f64>>,
    pub(super) max_age: Option<Spanned<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ReferenceTable {
    pub(super) kind: Spanned<String>,
    // waypoints
    pub(super) points: Option<Spanned<Vec<[f64; 2]>>>,
    pub(super) segment_times: Option<Spanned<Vec<f64>>>,
    // shapes
    pub(super) speed: Option<Spanned<f64>>,
    pub(super) laps: Option<Spanned<f64>>,
    pub(super) start: Option<Spanned<[f64; 2]>>,
    pub(super) end: Option<Spanned<[f64; 2]>>,
    pub(super) center: Option<Spanned<[f64; 2]>>,
    pub(super) radius: Option<Spanned<f64>>,
    pub(super) start_angle: Option<Spanned<f64>>,
    pub(super) clockwise: Option<bool>,
    pub(super) width: Option<Spanned<f64>>,
    pub(super) height: Option<Spanned<f64>>,
    pub(super) corner_radius: Option<Spanned<f64>>,
    pub(super) heading: Option<Spanned<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SwitchTable {
    pub(super) time: Spanned<f64>,
    pub(super) points: Spanned<Vec<[f64; 2]>>,
    pub(super) segment_times: Spanned<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct WorldTable {
    pub(super) map: Spanned<String>,
    pub(super) resolution: Spanned<f64>,
    #[serde(default)]
    pub(super) origin: Option<Spanned<[f64; 2]>>,
    /// PGM only: darkness above which a pixel is occupied.
    pub(super) threshold: Option<Spanned<f64>>,
    pub(super) start: Spanned<[f64; 3]>,
    pub(super) goal: Spanned<[f64; 3]>,
    pub(super) sensing_range: Option<Spanned<f64>>,
    pub(super) replan: Option<bool>,
    pub(super) settle_time: Option<Spanned<f64>>,
    pub(super) goal_tolerance: Option<Spanned<f64>>,
    pub(super) planning: Option<PlanningTable>,
    pub(super) popups: Option<Spanned<Vec<PopupTable>>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PlanningTable {
    pub(super) v_max: Option<Spanned<f64>>,
    pub(super) waypoint_spacing: Option<Spanned<f64>>,
    pub(super) min_radius: Option<Spanned<f64>>,
    pub(super) margin: Option<Spanned<f64>>,
    pub(super) propeller_radius: Option<Spanned<f64>>,
    pub(super) bar_radius: Option<Spanned<f64>>,
    /// x_min, x_max, y_min, y_max [N].
    pub(super) bounds: Option<Spanned<[f64; 4]>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PopupTable {
    pub(super) time: Spanned<f64>,
    pub(super) min: Spanned<[f64; 2]>,
    pub(super) max: Spanned<[f64; 2]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct EpisodeTable {
    /// Flown this long past the reference's end [s].
    pub(super) hold: Option<Spanned<f64>>,
    /// The episode ends at this time at the latest [s].
    pub(super) duration: Option<Spanned<f64>>,
    pub(super) max_tracking_error: Option<Spanned<f64>>,
    pub(super) max_slack_time: Option<Spanned<f64>>,
    pub(super) max_tilt_deg: Option<Spanned<f64>>,
}

/// The file's top level as far as this module reads it.
#[derive(Debug, Deserialize)]
pub(super) struct TaskFile {
    pub(super) task: Option<Spanned<TaskTable>>,
    #[serde(flatten)]
    pub(super) _world: toml::Table,
}

/// The checks that read a file on its own, before it is merged with what it extends: TOML
/// syntax, unknown keys and types of the world tables and of `[task]`, named with the file's
/// own lines.
pub fn check_keys(text: &str, origin: &str) -> Result<(), TaskError> {
    toml::from_str::<World>(text).map_err(|e| {
        TaskError::Env(tandemlift_env::EnvError::WorldFile(format!(
            "{origin}: {}",
            toml_error(&e, text)
        )))
    })?;
    toml::from_str::<TaskFile>(text)
        .map_err(|e| TaskError::invalid("task", format!("{origin}: {}", toml_error(&e, text))))?;
    Ok(())
}

/// `task.description` of a scenario file's text, without building the task ("" if absent or
/// unreadable).
pub fn description_of(text: &str) -> String {
    #[derive(Deserialize)]
    struct Top {
        task: Option<Desc>,
    }
    #[derive(Deserialize)]
    struct Desc {
        #[serde(default)]
        description: String,
    }
    toml::from_str::<Top>(text)
        .ok()
        .and_then(|t| t.task)
        .map_or_else(String::new, |d| d.description)
}
