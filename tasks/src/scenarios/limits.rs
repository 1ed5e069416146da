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
pub use tandemlift_env::limits::{Range, EVENT_TIME};

tandemlift_env::named_ranges! {
    /// A planar coordinate of a reference, a map or an obstacle: ten kilometres either way.
    COORDINATE = (-1e4, 1e4, "m");
    /// A length of a shape or a distance (radius, width, tolerance, range).
    LENGTH = (1e-3, 1e4, "m");
    /// A heading or start angle: any number of turns a person would write.
    ANGLE = (-1e3, 1e3, "rad");
    /// Flight height of the bar.
    ALTITUDE = (0.1, 1e3, "m");
    /// A reference's (peak) speed: from a crawl to far beyond what the pair can fly.
    SPEED = (1e-3, 100.0, "m/s");
    /// Laps (passes of a line) of a generated shape; the pieces they make are bounded separately.
    LAPS = (0.01, 1e3, "");
    /// One segment of a reference: at least one control period at the default 100 Hz, at most
    /// a day.
    SEGMENT_TIME = (0.01, LENGTH_CAP, "s");
    /// The episode's `duration`: the explicit override of [`DEFAULT_LENGTH_BOUND`], up to a day.
    DURATION = (0.01, LENGTH_CAP, "s");
    /// Time a cable may stay slack before the run fails.
    SLACK_TIME = (1e-3, LENGTH_CAP, "s");
    /// Tilt of a thrust axis past which the run fails.
    TILT_DEG = (0.1, 180.0, "deg");
    /// Map resolution: a millimetre to a hundred metres a cell.
    RESOLUTION = (1e-3, 100.0, "m");
    /// PGM darkness threshold.
    THRESHOLD = (0.0, 1.0, "");
    /// Cruise speed of the planner.
    PLAN_SPEED = (1e-3, 100.0, "m/s");
    /// Spacing of the planner's waypoints along its path.
    WAYPOINT_SPACING = (0.01, 1e4, "m");
    /// Clearances the planner keeps and the radii it inflates by.
    CLEARANCE = (0.0, 1e3, "m");
    /// Each edge of the leader's force box the planner plans for (signed: `x_min` is negative);
    /// not the half-width of an action's force range, which is `crate::rl::agent::FORCE_BOUND`.
    PLAN_FORCE = (-1e4, 1e4, "N");

    /// The communicating follower's stiffness on its bar end's error.
    FORMATION_STIFFNESS = (0.0, 1e3, "N/m");
    /// Its damping on the bar end's velocity error.
    FORMATION_DAMPING = (0.0, 1e3, "N s/m");
    /// The share of m_p a_r it feeds forward.
    FORMATION_SHARE = (0.0, 2.0, "");
    /// The oldest broadcast it acts on.
    MESSAGE_AGE = (0.01, 10.0, "s");
}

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
/// The largest `task.episode.duration` \[s\]: a day of flight, 8.64 million physics steps; the
/// latest [`EVENT_TIME`] of the world's and the task's tables.
pub const LENGTH_CAP: f64 = EVENT_TIME.max;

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
    (PLANNING, "bounds", PLAN_FORCE),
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

    /// The named limits of every crate's table: `tandemlift_env::limits`, this module and the
    /// Agent's (`crate::rl::agent`). A name is declared in one table only (a range shared by
    /// two crates is re-exported, as [`EVENT_TIME`] is), so it has one value.
    #[test]
    fn every_named_limit_has_one_value_across_the_crates() {
        let tables = [
            ("tandemlift_env::limits", tandemlift_env::limits::NAMED),
            ("tandemlift_tasks::scenarios::limits", NAMED),
            ("tandemlift_tasks::rl::agent", crate::rl::agent::NAMED),
        ];
        let mut seen = std::collections::BTreeMap::new();
        for (table, named) in tables {
            for (name, range) in named {
                if let Some((other, first)) = seen.insert(*name, (table, *range)) {
                    panic!("{name} is {first:?} in {other} and {range:?} in {table}");
                }
            }
        }
        assert!(seen.contains_key("EVENT_TIME") && seen.contains_key("FORCE_BOUND"));
        assert_eq!(LENGTH_CAP, EVENT_TIME.max);
        // Rows of the tables hold named ranges only.
        let named: Vec<Range> = seen.values().map(|(_, r)| *r).collect();
        for (_, key, r) in TABLE.iter().chain(tandemlift_env::limits::TABLE) {
            assert!(named.contains(r), "{key}: {r:?} is not a named limit");
        }
    }

    /// The channel cap's restatements in prose (the team keyword's doc, the README) are the
    /// constant's.
    #[test]
    fn the_channel_cap_is_stated_as_the_constant() {
        let doc = crate::rl::team::TeamConfig::default()
            .keywords()
            .into_iter()
            .find(|k| k.name == "message_size")
            .unwrap()
            .doc;
        assert!(
            doc.contains(&format!("0 (none) to {MAX_MESSAGE_SIZE}:")),
            "{doc}"
        );
        let readme = include_str!("../../../README.md");
        let said = format!("(`message_size=k`, 0 to {MAX_MESSAGE_SIZE}, default 0");
        assert!(readme.contains(&said), "README.md lacks {said}");
    }

    /// The error of a task file's text, with a compiled-in map of 20 x 20 free cells.
    fn error_of(text: &str) -> String {
        let map: &'static [u8] = format!("{}\n", ".".repeat(20)).repeat(20).leak().as_bytes();
        let files = [("m.txt", map)];
        crate::scenarios::file::parse(
            text,
            "t.toml",
            &crate::scenarios::file::Source::Embedded(&files),
            "t",
            tandemlift_baselines::gains::GainChoice::default(),
        )
        .err()
        .unwrap_or_else(|| panic!("accepted:\n{text}"))
        .to_string()
    }

    /// A value of every unit of [`TABLE`] outside its range is refused in that unit: the error
    /// names the range as [`Range::describe`] writes it (numbers and unit).
    #[test]
    fn a_task_value_out_of_range_is_refused_in_its_own_unit() {
        let line = "[task.reference]\nkind = \"waypoints\"\npoints = [[0.0, 0.0], [1.0, 0.0]]\n\
                    segment_times = [2.0]\n";
        let circle = "[task.reference]\nkind = \"circle\"\ncenter = [0.0, 0.0]\nradius = 1.0\n";
        let world = "[task.world]\nmap = \"m.txt\"\nresolution = 1.0\norigin = [0.0, 0.0]\n\
                     start = [2.0, 2.0, 0.0]\ngoal = [15.0, 15.0, 0.0]\n";
        let cases: Vec<(String, Range)> = vec![
            (format!("[task]\naltitude = 1e4\n{line}"), ALTITUDE),
            (format!("[task]\n{circle}speed = 1e3\n"), SPEED),
            (
                format!("[task]\n{circle}speed = 1.0\nstart_angle = 1e4\n"),
                ANGLE,
            ),
            (format!("[task]\n{circle}speed = 1.0\nlaps = 1e4\n"), LAPS),
            (
                format!("[task]\n{line}[task.episode]\nhold = 1e6\n"),
                EVENT_TIME,
            ),
            (
                format!("[task]\n{line}[task.episode]\nmax_tilt_deg = 1e3\n"),
                TILT_DEG,
            ),
            (
                format!("[task]\n{line}[task.follower]\nlaw = \"formation\"\nk_p = 1e4\n"),
                FORMATION_STIFFNESS,
            ),
            (
                format!("[task]\n{line}[task.follower]\nlaw = \"formation\"\nk_v = 1e4\n"),
                FORMATION_DAMPING,
            ),
            (
                format!("[task]\n{world}[task.world.planning]\nbounds = [-1e5, 2.0, -7.0, 10.0]\n"),
                PLAN_FORCE,
            ),
        ];
        for (text, range) in &cases {
            let e = error_of(text);
            assert!(
                e.contains(&format!("must be in {}", range.describe())),
                "{e}\nfrom\n{text}"
            );
        }
        let tested: Vec<&str> = cases.iter().map(|(_, r)| r.unit).collect();
        for (table, key, r) in TABLE {
            assert!(
                tested.contains(&r.unit),
                "{table} {key}: no case in `{}`",
                r.unit
            );
        }
    }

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
