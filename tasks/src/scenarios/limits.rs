//! The admissible range of every number of a `[task]` table, the bounds on the sizes derived
//! from them, and how long an episode may last: the task layer's counterpart of
//! `tandemlift_env::limits` (the world tables').
//!
//! Why bounds and not "finite and positive": a task that is finite and positive can still
//! allocate without end (a circle of `laps = 1e9` is twelve billion spline pieces), fly nothing
//! (a circle at `speed = 1e6` lasts microseconds) or run for simulated years (`hold = 1e9`). The
//! ranges are generous (kilometres of map, a day of flight); the sizes are set by what the code
//! behind them can do in bounded time (the minimum-snap solve is dense: see
//! [`tandemlift_baselines::minsnap::MAX_PIECES`]). `scenarios/README.md` lists every row of
//! [`TABLE`] (a unit test checks it).

pub use tandemlift_baselines::minsnap::MAX_PIECES;
pub use tandemlift_env::limits::Range;

/// A planar coordinate of a reference, a map or an obstacle: ten kilometres either way.
pub const COORDINATE: Range = Range::new(-1e4, 1e4, "m");
/// A length of a shape or a distance (radius, width, tolerance, range).
pub const LENGTH: Range = Range::new(1e-3, 1e4, "m");
/// A heading or start angle: any number of turns a person would write.
pub const ANGLE: Range = Range::new(-1e3, 1e3, "rad");
/// Flight height of the bar.
pub const ALTITUDE: Range = Range::new(0.1, 1e3, "m");
/// A reference's (peak) speed: from a crawl to far beyond what the pair can fly.
pub const SPEED: Range = Range::new(1e-3, 100.0, "m/s");
/// Laps (passes of a line) of a generated shape; the pieces they make are bounded separately.
pub const LAPS: Range = Range::new(0.01, 1e3, "");
/// One segment of a reference: at least one control period at the default 100 Hz, at most a day.
pub const SEGMENT_TIME: Range = Range::new(0.01, 86_400.0, "s");
/// A time in the episode (a switch, a popup, a hold, a settle time): at most a day.
pub const EVENT_TIME: Range = Range::new(0.0, 86_400.0, "s");
/// The episode's `duration`: the explicit override of [`DEFAULT_LENGTH_BOUND`], up to a day.
pub const DURATION: Range = Range::new(0.01, LENGTH_CAP, "s");
/// Time a cable may stay slack before the run fails.
pub const SLACK_TIME: Range = Range::new(1e-3, 86_400.0, "s");
/// Tilt of a thrust axis past which the run fails.
pub const TILT_DEG: Range = Range::new(0.1, 180.0, "deg");
/// Map resolution: a millimetre to a hundred metres a cell.
pub const RESOLUTION: Range = Range::new(1e-3, 100.0, "m");
/// PGM darkness threshold.
pub const THRESHOLD: Range = Range::new(0.0, 1.0, "");
/// Cruise speed of the planner.
pub const PLAN_SPEED: Range = Range::new(1e-3, 100.0, "m/s");
/// Spacing of the planner's waypoints along its path.
pub const WAYPOINT_SPACING: Range = Range::new(0.01, 1e4, "m");
/// Clearances the planner keeps and the radii it inflates by.
pub const CLEARANCE: Range = Range::new(0.0, 1e3, "m");
/// The leader's force bounds the planner plans for.
pub const FORCE_BOUND: Range = Range::new(-1e4, 1e4, "N");

/// Why `x` is outside `range`, as every task error says it (None if it is inside): the one
/// wording of a range error, for a value read from a file (which adds its line) and for one set
/// in code.
pub fn outside(range: Range, x: f64) -> Option<String> {
    (!range.contains(x)).then(|| {
        format!(
            "must be in {}, got {}",
            range.describe(),
            tandemlift_env::limits::format_number(x)
        )
    })
}

/// The communicating follower's stiffness on its bar end's error.
pub const FORMATION_STIFFNESS: Range = Range::new(0.0, 1e3, "N/m");
/// Its damping on the bar end's velocity error.
pub const FORMATION_DAMPING: Range = Range::new(0.0, 1e3, "N s/m");
/// The share of m_p a_r it feeds forward.
pub const FORMATION_SHARE: Range = Range::new(0.0, 2.0, "");
/// The oldest broadcast it acts on.
pub const MESSAGE_AGE: Range = Range::new(0.01, 10.0, "s");

/// Most popups of one world.
pub const MAX_POPUPS: usize = 1024;
/// The most numbers a team agent's learned message channel sends (`message_size`, 0 to this):
/// enough for a payload state and an intent, few enough to keep a row of observations small.
pub const MAX_MESSAGE_SIZE: usize = 16;
/// Most cells of a world's map (2048 x 2048): the planner keeps a few numbers a cell (the
/// distance transform, the coarse search grid), a few hundred megabytes at most.
pub const MAX_MAP_CELLS: usize = 1 << 22;

/// How long an episode may last when its task sets no `task.episode.duration` \[s\]: an hour,
/// thirty figure-8s. A longer task is an error at construction that says how long it would be.
pub const DEFAULT_LENGTH_BOUND: f64 = 3_600.0;
/// The largest `task.episode.duration` \[s\]: a day of flight, 8.64 million physics steps.
pub const LENGTH_CAP: f64 = 86_400.0;

const REFERENCE: &str = "[task.reference]";
const WORLD: &str = "[task.world]";
const PLANNING: &str = "[task.world.planning]";
const EPISODE: &str = "[task.episode]";

/// Every number of a `[task]` table: (table, key, range), in the order of `scenarios/README.md`.
pub const TABLE: &[(&str, &str, Range)] = &[
    ("[task]", "altitude", ALTITUDE),
    (REFERENCE, "points", COORDINATE),
    (REFERENCE, "segment_times", SEGMENT_TIME),
    (REFERENCE, "speed", SPEED),
    (REFERENCE, "laps", LAPS),
    (REFERENCE, "start", COORDINATE),
    (REFERENCE, "end", COORDINATE),
    (REFERENCE, "center", COORDINATE),
    (REFERENCE, "radius", LENGTH),
    (REFERENCE, "width", LENGTH),
    (REFERENCE, "height", LENGTH),
    (REFERENCE, "corner_radius", LENGTH),
    (REFERENCE, "start_angle", ANGLE),
    (REFERENCE, "heading", ANGLE),
    ("[task.switch]", "time", EVENT_TIME),
    ("[task.switch]", "points", COORDINATE),
    ("[task.switch]", "segment_times", SEGMENT_TIME),
    (WORLD, "resolution", RESOLUTION),
    (WORLD, "origin", COORDINATE),
    (WORLD, "threshold", THRESHOLD),
    (WORLD, "start", COORDINATE),
    (WORLD, "goal", COORDINATE),
    (WORLD, "sensing_range", LENGTH),
    (WORLD, "settle_time", EVENT_TIME),
    (WORLD, "goal_tolerance", CLEARANCE),
    (PLANNING, "v_max", PLAN_SPEED),
    (PLANNING, "waypoint_spacing", WAYPOINT_SPACING),
    (PLANNING, "bounds", FORCE_BOUND),
    (PLANNING, "min_radius", LENGTH),
    (PLANNING, "margin", CLEARANCE),
    (PLANNING, "propeller_radius", CLEARANCE),
    (PLANNING, "bar_radius", CLEARANCE),
    ("[[task.world.popups]]", "time", EVENT_TIME),
    ("[[task.world.popups]]", "min", COORDINATE),
    ("[[task.world.popups]]", "max", COORDINATE),
    (EPISODE, "hold", EVENT_TIME),
    (EPISODE, "duration", DURATION),
    (EPISODE, "max_tracking_error", LENGTH),
    (EPISODE, "max_slack_time", SLACK_TIME),
    (EPISODE, "max_tilt_deg", TILT_DEG),
    ("[task.follower]", "k_p", FORMATION_STIFFNESS),
    ("[task.follower]", "k_v", FORMATION_DAMPING),
    ("[task.follower]", "k_a", FORMATION_SHARE),
    ("[task.follower]", "max_age", MESSAGE_AGE),
];

#[cfg(test)]
mod tests {
    use super::*;

    /// Every row of [`TABLE`] appears in `scenarios/README.md` as `| `key` | min | max | unit |`
    /// in the section headed by its table, as the world tables' rows do.
    #[test]
    fn every_range_is_an_interval_and_documented() {
        let readme = include_str!("../../scenarios/README.md");
        let sections: Vec<(&str, &str)> = readme
            .split("\n### ")
            .skip(1)
            .map(|s| s.split_once('\n').unwrap_or((s, "")))
            .collect();
        for (table, key, r) in TABLE {
            assert!(
                r.min.is_finite() && r.max.is_finite() && r.min < r.max,
                "{key}"
            );
            let (_, body) = sections
                .iter()
                .find(|(head, _)| head.trim() == *table)
                .unwrap_or_else(|| panic!("scenarios/README.md has no section {table}"));
            let unit = if r.unit.is_empty() { "-" } else { r.unit };
            let row = format!(
                "| `{key}` | {} | {} | {unit} |",
                tandemlift_env::limits::format_number(r.min),
                tandemlift_env::limits::format_number(r.max)
            );
            assert!(
                body.lines().any(|l| l.starts_with(&row)),
                "{table}: README lacks `{row}`"
            );
        }
    }
}
