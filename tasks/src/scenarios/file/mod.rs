//! A task in one TOML file. `[plant]`, `[sensors]` and `[disturbance]` are the world's
//! (`tandemlift_env::world::World`, which ignores `[task]`); `[task]` is read here: what the
//! baseline is configured for, the reference of c2 (waypoints through minimum snap, or a generated
//! shape), an in-flight reference switch, an obstacle map, and how long the episode lasts and
//! what ends it. `scenarios/README.md` documents every key.
//!
//! Unknown keys are errors naming the key and its line (toml's message); bad values are errors
//! naming the key (`task.reference.radius`) and the line it is on. Paths inside a file (a map)
//! resolve against the file's folder.
//!
//! The file's parts each have a module: `reading` (bounded reads, where relative paths
//! resolve), `schema` (the tables and their keys), `reader` (the values' ranges and bounds,
//! with lines), `shapes` (the generated references); this module puts a task together.

mod reader;
mod reading;
mod schema;
mod shapes;

pub use reading::Source;
pub use schema::{check_keys, description_of};

use super::limits::{self, Range, MAX_POPUPS};
use super::FailureLimits;
use super::{ObstacleMap, PopupObstacle, RefSpec, SwitchSpec, Task};
use crate::error::TaskError;
use nalgebra::Vector2;
use reader::{line_of, Reader};
use schema::{PlanningTable, ReferenceTable, TaskFile, WorldTable};
use std::sync::Arc;
use tandemlift_baselines::formation_control::FormationGains;
use tandemlift_baselines::gains::GainChoice;
use tandemlift_baselines::leader_control::ForceBounds;
use tandemlift_baselines::planning::{retime, OccupancyMap, PlanError, PlanningSpec};
use tandemlift_env::file::toml_error;
use tandemlift_env::world::World;
use toml::Spanned;

/// What a scenario file holds: its world and, if it has a `[task]`, everything else.
pub struct ParsedFile {
    pub world: World,
    pub description: String,
    pub spec: Option<Task>,
}

/// Parses a scenario file's text. `origin` names it in errors; `source` resolves its relative
/// paths; `name` becomes the scenario's name.
pub fn parse(
    text: &str,
    origin: &str,
    source: &Source<'_>,
    name: &str,
    gains: GainChoice,
) -> Result<ParsedFile, TaskError> {
    let world = World::from_toml_str(text).map_err(|e| match e {
        tandemlift_env::EnvError::WorldFile(m) => TaskError::Env(
            tandemlift_env::EnvError::WorldFile(format!("{origin}: {m}")),
        ),
        other => TaskError::Env(other),
    })?;
    let file: TaskFile = toml::from_str(text)
        .map_err(|e| TaskError::invalid("task", format!("{origin}: {}", toml_error(&e, text))))?;
    let Some(task) = file.task else {
        return Ok(ParsedFile {
            world,
            description: String::new(),
            spec: None,
        });
    };
    let r = Reader { text, origin };
    let task_span = task.span();
    let task = task.into_inner();
    let baseline = match task.baseline.as_ref() {
        None => "simulation",
        Some(b) => match b.get_ref().as_str() {
            "simulation" | "experiment" => b.get_ref().as_str(),
            other => {
                return r.err(
                    "task.baseline",
                    b.span(),
                    format!("`{other}`: expected `simulation` or `experiment`"),
                )
            }
        },
    };
    // The reference is set below (or planned in the world).
    let placeholder = RefSpec {
        waypoints: Vec::new(),
        segment_times: Vec::new(),
    };
    let experiment = baseline == "experiment";
    let mut spec = super::catalogue::base_task(name, experiment, world.clone(), placeholder, gains);
    if let Some(a) = &task.altitude {
        spec.altitude = r.ranged("task.altitude", a, limits::ALTITUDE)?;
    }
    match (&task.reference, &task.world) {
        (Some(reference), None) => spec.reference = reference_of(&r, reference)?,
        (None, Some(w)) => {
            let w_span = w.span();
            let world = world_of(&r, w.get_ref(), source)?;
            spec = super::catalogue::with_obstacles(spec, world).map_err(|e| match e {
                TaskError::Invalid { field, reason } => TaskError::Invalid {
                    field: format!("task.{field}"),
                    reason: format!(
                        "{reason} (line {} of {origin})",
                        line_of(text, w_span.start)
                    ),
                },
                other => other,
            })?;
        }
        (Some(reference), Some(_)) => {
            return r.err(
                "task.reference",
                reference.span(),
                "a task with a [task.world] plans its own reference: give one of them",
            )
        }
        (None, None) => return r.err("task", task_span, "needs [task.reference] or [task.world]"),
    }
    if let Some(sw) = &task.switch {
        if spec.obstacles.is_some() {
            return r.err(
                "task.switch",
                sw.span(),
                "a world's leader replans instead of switching",
            );
        }
        let s = sw.get_ref();
        // One point after the switch point is enough: the switch starts where the first
        // reference is at `time`.
        let points = r.points("task.switch.points", &s.points, 1)?;
        spec.switch = Some(SwitchSpec {
            time: r.ranged("task.switch.time", &s.time, limits::EVENT_TIME)?,
            segment_times: r.times("task.switch.segment_times", &s.segment_times, points.len())?,
            waypoints: points,
        });
    }
    if let Some(ep) = &task.episode {
        let e = ep.get_ref();
        if let Some(h) = &e.hold {
            spec.hold = r.ranged("task.episode.hold", h, limits::EVENT_TIME)?;
        }
        if let Some(d) = &e.duration {
            spec.max_duration = Some(r.ranged("task.episode.duration", d, limits::DURATION)?);
        }
        let mut fail = FailureLimits::default();
        if let Some(v) = &e.max_tracking_error {
            let key = "task.episode.max_tracking_error";
            fail.max_tracking_error = r.ranged(key, v, limits::LENGTH)?;
        }
        if let Some(v) = &e.max_slack_time {
            let key = "task.episode.max_slack_time";
            fail.max_slack_time = r.ranged(key, v, limits::SLACK_TIME)?;
        }
        if let Some(v) = &e.max_tilt_deg {
            let deg = r.ranged("task.episode.max_tilt_deg", v, limits::TILT_DEG)?;
            fail.max_tilt = deg.to_radians();
        }
        spec.limits = fail;
    }
    if let Some(f) = &task.follower {
        spec.follower.formation = formation_of(&r, f)?;
    }
    Ok(ParsedFile {
        world,
        description: task.description,
        spec: Some(spec),
    })
}

fn reference_of(r: &Reader<'_>, within: &Spanned<ReferenceTable>) -> Result<RefSpec, TaskError> {
    let t = within.get_ref();
    if t.kind.get_ref() == "waypoints" {
        let pts_field = r.require("task.reference.points", &t.points, within)?;
        let points = r.points("task.reference.points", pts_field, 2)?;
        let segment_times = match (&t.segment_times, &t.speed) {
            (Some(st), None) => r.times("task.reference.segment_times", st, points.len() - 1)?,
            (None, Some(v)) => {
                let v = r.ranged("task.reference.speed", v, limits::SPEED)?;
                retime(&points, v)?.segment_times().to_vec()
            }
            _ => {
                return r.err(
                    "task.reference",
                    within.span(),
                    "waypoints need exactly one of segment_times and speed",
                )
            }
        };
        return Ok(RefSpec {
            waypoints: points,
            segment_times,
        });
    }
    let points = shapes::shape_points(r, t, within)?;
    let speed_key = "task.reference.speed";
    let speed = r.required(speed_key, &t.speed, limits::SPEED, within)?;
    let ms = retime(&points, speed)?;
    Ok(RefSpec {
        segment_times: ms.segment_times().to_vec(),
        waypoints: points,
    })
}

fn world_of(r: &Reader<'_>, w: &WorldTable, source: &Source<'_>) -> Result<ObstacleMap, TaskError> {
    let resolution = r.ranged("task.world.resolution", &w.resolution, limits::RESOLUTION)?;
    let origin = match &w.origin {
        Some(o) => r.point("task.world.origin", o)?,
        None => Vector2::zeros(),
    };
    let rel = w.map.get_ref();
    let (bytes, path) = source
        .read(rel)
        .or_else(|e| r.err("task.world.map", w.map.span(), e))?;
    let map = if path.extension().is_some_and(|e| e == "pgm") {
        let threshold = r.optional(
            "task.world.threshold",
            &w.threshold,
            limits::THRESHOLD,
            0.65,
        )?;
        OccupancyMap::from_pgm_bytes(&bytes, resolution, origin, threshold)
    } else {
        let text = String::from_utf8(bytes)
            .or_else(|_| r.err("task.world.map", w.map.span(), "a text grid must be UTF-8"))?;
        OccupancyMap::from_text_grid(&text, resolution, origin)
    }
    .map_err(PlanError::from)?;
    let cells = map.width() * map.height();
    if cells > limits::MAX_MAP_CELLS {
        return r.err(
            "task.world.map",
            w.map.span(),
            format!(
                "{} x {} cells, more than the bound of {} cells",
                map.width(),
                map.height(),
                limits::MAX_MAP_CELLS
            ),
        );
    }
    let defaults = PlanningSpec::default();
    let planning = match &w.planning {
        None => defaults,
        Some(p) => planning_of(r, p, defaults)?,
    };
    let no_popups = Vec::new();
    let popups = w.popups.as_ref().map_or(&no_popups, |p| p.get_ref());
    if popups.len() > MAX_POPUPS {
        return r.err(
            "task.world.popups",
            w.popups.as_ref().map_or(0..0, |p| p.span()),
            format!(
                "has {} popups, more than the bound of {MAX_POPUPS}",
                popups.len()
            ),
        );
    }
    let popups = popups
        .iter()
        .map(|p| {
            Ok(PopupObstacle {
                time: r.ranged("task.world.popups.time", &p.time, limits::EVENT_TIME)?,
                min: r.point("task.world.popups.min", &p.min)?,
                max: r.point("task.world.popups.max", &p.max)?,
            })
        })
        .collect::<Result<Vec<_>, TaskError>>()?;
    Ok(ObstacleMap {
        map: Arc::new(map),
        start: r.pose("task.world.start", &w.start)?,
        goal: r.pose("task.world.goal", &w.goal)?,
        popups,
        sensing_range: match &w.sensing_range {
            Some(s) => Some(r.ranged("task.world.sensing_range", s, limits::LENGTH)?),
            None => None,
        },
        replan: w.replan.unwrap_or(true),
        settle_time: r.optional(
            "task.world.settle_time",
            &w.settle_time,
            limits::EVENT_TIME,
            5.0,
        )?,
        goal_tolerance: r.optional(
            "task.world.goal_tolerance",
            &w.goal_tolerance,
            limits::CLEARANCE,
            1.0,
        )?,
        planning,
    })
}

/// `[task.follower]`: the formation gains of a communicating follower (the defaults of
/// `FormationGains` for what is not given), or None for the paper's follower.
fn formation_of(
    r: &Reader<'_>,
    f: &Spanned<schema::FollowerTable>,
) -> Result<Option<FormationGains>, TaskError> {
    let t = f.get_ref();
    let formation = match t.law.as_ref() {
        None => false,
        Some(l) => match l.get_ref().as_str() {
            "paper" => false,
            "formation" => true,
            other => {
                return r.err(
                    "task.follower.law",
                    l.span(),
                    format!("`{other}`: expected `paper` or `formation`"),
                )
            }
        },
    };
    let gains = [&t.k_p, &t.k_v, &t.k_a, &t.max_age];
    if !formation {
        if gains.iter().any(|g| g.is_some()) {
            return r.err(
                "task.follower",
                f.span(),
                "formation gains need `law = \"formation\"`",
            );
        }
        return Ok(None);
    }
    let d = FormationGains::default();
    let key = |k: &str| format!("task.follower.{k}");
    Ok(Some(FormationGains {
        k_p: r.optional(&key("k_p"), &t.k_p, limits::FORMATION_STIFFNESS, d.k_p)?,
        k_v: r.optional(&key("k_v"), &t.k_v, limits::FORMATION_DAMPING, d.k_v)?,
        k_a: r.optional(&key("k_a"), &t.k_a, limits::FORMATION_SHARE, d.k_a)?,
        max_age: r.optional(&key("max_age"), &t.max_age, limits::MESSAGE_AGE, d.max_age)?,
    }))
}

/// `[task.world.planning]` over `defaults`, every given value in its range.
fn planning_of(
    r: &Reader<'_>,
    p: &PlanningTable,
    defaults: PlanningSpec,
) -> Result<PlanningSpec, TaskError> {
    let key = |k: &str| format!("task.world.planning.{k}");
    let value = |k: &str, v: &Option<Spanned<f64>>, range: Range, default: f64| {
        r.optional(&key(k), v, range, default)
    };
    let bounds = match &p.bounds {
        None => defaults.bounds,
        Some(b) => {
            let [x_min, x_max, y_min, y_max] = *b.get_ref();
            let k = key("bounds");
            r.all_in(&k, b.span(), *b.get_ref(), limits::PLAN_FORCE, "each bound")?;
            if !(x_min < x_max && y_min < y_max) {
                return r.err(&k, b.span(), "needs x_min < x_max and y_min < y_max");
            }
            ForceBounds {
                x_min,
                x_max,
                y_min,
                y_max,
            }
        }
    };
    Ok(PlanningSpec {
        v_max: value("v_max", &p.v_max, limits::PLAN_SPEED, defaults.v_max)?,
        waypoint_spacing: value(
            "waypoint_spacing",
            &p.waypoint_spacing,
            limits::WAYPOINT_SPACING,
            defaults.waypoint_spacing,
        )?,
        bounds,
        min_radius: value(
            "min_radius",
            &p.min_radius,
            limits::LENGTH,
            defaults.min_radius,
        )?,
        margin: value("margin", &p.margin, limits::CLEARANCE, defaults.margin)?,
        propeller_radius: value(
            "propeller_radius",
            &p.propeller_radius,
            limits::CLEARANCE,
            defaults.propeller_radius,
        )?,
        bar_radius: value(
            "bar_radius",
            &p.bar_radius,
            limits::CLEARANCE,
            defaults.bar_radius,
        )?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use tandemlift_baselines::minsnap::MinSnap;
    use tandemlift_baselines::reference::Reference;

    fn spec(task: &str) -> Result<Task, TaskError> {
        let text = format!("[task]\n{task}");
        let p = parse(
            &text,
            "test.toml",
            &Source::Embedded(&[]),
            "test",
            GainChoice::default(),
        )?;
        Ok(p.spec.expect("a [task]"))
    }

    fn trajectory(task: &str) -> (RefSpec, MinSnap) {
        let s = spec(task).unwrap();
        let ms = s.reference.build().unwrap();
        (s.reference, ms)
    }

    /// The trajectory passes through every waypoint at its time and is C^4 at every interior
    /// waypoint (minimum snap's continuity, checked by finite differences of the samples).
    fn check_waypoints_and_smoothness(r: &RefSpec, ms: &MinSnap) {
        for (p, t) in r.waypoints.iter().zip(ms.waypoint_times()) {
            assert!((ms.sample(*t).p - p).norm() < 1e-9, "waypoint {p:?} at {t}");
        }
        let h = 1e-4;
        for t in &ms.waypoint_times()[1..ms.waypoint_times().len() - 1] {
            let (a, b) = (ms.sample(t - h), ms.sample(t + h));
            // Velocity and acceleration continuous across the joint.
            assert!((a.v - b.v).norm() < 1e-3, "velocity jump at {t}");
            assert!((a.a - b.a).norm() < 1e-2, "acceleration jump at {t}");
        }
        assert!(ms.sample(0.0).v.norm() < 1e-9, "starts at rest");
        assert!(ms.sample(ms.duration()).v.norm() < 1e-9, "ends at rest");
    }

    #[test]
    fn waypoints_with_times_or_a_speed() {
        let (r, ms) = trajectory(
            "[task.reference]\nkind = \"waypoints\"\npoints = [[0, 0], [3, 1], [5, -2]]\nsegment_times = [4, 5]",
        );
        assert_eq!(ms.segment_times(), &[4.0, 5.0]);
        check_waypoints_and_smoothness(&r, &ms);
        let (r, ms) = trajectory(
            "[task.reference]\nkind = \"waypoints\"\npoints = [[0, 0], [3, 1], [5, -2]]\nspeed = 0.8",
        );
        assert!((ms.peak_speed() - 0.8).abs() < 1e-3);
        check_waypoints_and_smoothness(&r, &ms);
    }

    #[test]
    fn a_line_goes_there_and_back() {
        let (r, ms) = trajectory(
            "[task.reference]\nkind = \"line\"\nstart = [0, 0]\nend = [6, 0]\nspeed = 1.0\nlaps = 2",
        );
        assert_eq!(r.waypoints.len(), 3);
        check_waypoints_and_smoothness(&r, &ms);
        let n = 200;
        for k in 0..=n {
            let p = ms.sample(ms.duration() * k as f64 / n as f64).p;
            assert!(
                p.y.abs() < 1e-9 && p.x > -1e-6 && p.x < 6.0 + 1e-6,
                "{p:?} off the line"
            );
        }
    }

    #[test]
    fn a_circle_lies_on_its_circle() {
        let (r, ms) = trajectory(
            "[task.reference]\nkind = \"circle\"\ncenter = [1, 2]\nradius = 4\nspeed = 0.7\nlaps = 2",
        );
        check_waypoints_and_smoothness(&r, &ms);
        let c = Vector2::new(1.0, 2.0);
        for p in &r.waypoints {
            assert!(((p - c).norm() - 4.0).abs() < 1e-12);
        }
        // Between its points minimum snap stays within a few per cent of the radius.
        let n = 400;
        for k in 0..=n {
            let d = (ms.sample(ms.duration() * k as f64 / n as f64).p - c).norm();
            assert!((d - 4.0).abs() < 0.05 * 4.0, "radius {d}");
        }
        assert!((ms.peak_speed() - 0.7).abs() < 1e-2);
    }

    #[test]
    fn a_lemniscate_crosses_its_centre() {
        let (r, ms) = trajectory(
            "[task.reference]\nkind = \"lemniscate\"\ncenter = [0, 0]\nwidth = 20\nheight = 5\nspeed = 1.0",
        );
        check_waypoints_and_smoothness(&r, &ms);
        for p in &r.waypoints {
            // x = a sin s, y = b sin s cos s  =>  y^2 a^2 = b^2 x^2 (1 - x^2 / a^2).
            let (a, b) = (10.0, 5.0);
            let lhs = p.y * p.y * a * a;
            let rhs = b * b * p.x * p.x * (1.0 - p.x * p.x / (a * a));
            assert!((lhs - rhs).abs() < 1e-9, "{p:?} off the lemniscate");
        }
        let through_centre = r.waypoints.iter().filter(|p| p.norm() < 1e-9).count();
        assert!(through_centre >= 2);
    }

    #[test]
    fn a_rounded_rectangle_keeps_to_its_sides_and_corners() {
        let (r, ms) = trajectory(
            "[task.reference]\nkind = \"rounded_rectangle\"\ncenter = [0, 0]\nwidth = 10\nheight = 6\ncorner_radius = 1.5\nspeed = 1.0",
        );
        check_waypoints_and_smoothness(&r, &ms);
        // Every point lies on the boundary: on a straight side or on a corner arc.
        let (hx, hy, rc) = (3.5, 1.5, 1.5);
        for p in &r.waypoints {
            let (qx, qy) = (p.x.abs() - hx, p.y.abs() - hy);
            let on = if qx > 1e-9 && qy > 1e-9 {
                ((qx * qx + qy * qy).sqrt() - rc).abs() < 1e-9
            } else {
                (p.x.abs() - 5.0).abs() < 1e-9 || (p.y.abs() - 3.0).abs() < 1e-9
            };
            assert!(on, "{p:?} off the rounded rectangle");
        }
        let start = r.waypoints[0];
        assert_eq!(start, *r.waypoints.last().unwrap(), "a closed lap");
    }

    #[test]
    fn a_switch_an_episode_and_an_altitude() {
        let s = spec(
            "altitude = 1.5\n[task.reference]\nkind = \"line\"\nstart = [0, 0]\nend = [10, 0]\nspeed = 1\n\
             [task.switch]\ntime = 4.0\npoints = [[5, 5]]\nsegment_times = [6]\n\
             [task.episode]\nhold = 2.0\nduration = 30.0\nmax_tilt_deg = 45",
        )
        .unwrap();
        assert_eq!(s.altitude, 1.5);
        let sw = s.switch.unwrap();
        assert_eq!((sw.time, sw.waypoints.len()), (4.0, 1));
        assert_eq!((s.hold, s.max_duration), (2.0, Some(30.0)));
        assert!((s.limits.max_tilt - 45f64.to_radians()).abs() < 1e-15);
    }

    #[test]
    fn bad_values_name_their_key_and_line() {
        // A bad [task] and the words its error must contain.
        let cases: [(&str, &[&str]); 6] = [
            (
                "[task.reference]\nkind = \"circle\"\ncenter = [0, 0]\nradius = -1\nspeed = 1",
                &["task.reference.radius", "line 5"],
            ),
            (
                "[task.reference]\nkind = \"spiral\"",
                &["task.reference.kind", "spiral"],
            ),
            (
                "[task.reference]\nkind = \"circle\"\nradius = 1\nspeed = 1",
                &["task.reference.center", "required"],
            ),
            (
                "[task.reference]\nkind = \"waypoints\"\npoints = [[0, 0], [1, 1]]\nsegment_times = [1, 2]",
                &["segment_times", "needs 1"],
            ),
            // An unknown key is named with its line.
            (
                "colour = \"red\"\n[task.reference]\nkind = \"line\"",
                &["colour", "line"],
            ),
            (
                "[task.episode]\nhold = 1",
                &["needs [task.reference] or [task.world]"],
            ),
        ];
        for (task, words) in cases {
            let e = spec(task).err().unwrap().to_string();
            assert!(words.iter().all(|w| e.contains(w)), "{task:?}: {e}");
        }
    }

    /// Values the old "finite and > 0" rules accepted but that allocate without end, fly
    /// nothing or run for years: each is one error naming the key, the value and the bound.
    #[test]
    fn hostile_values_name_the_key_the_value_and_the_bound() {
        let circle = |extra: &str| {
            format!("[task.reference]\nkind = \"circle\"\ncenter = [0, 0]\nradius = 6\n{extra}")
        };
        let line = "[task.reference]\nkind = \"line\"\nstart = [0, 0]\nend = [5, 0]\nspeed = 1\n";
        let many: Vec<String> = (0..100_000).map(|k| format!("[{}, 0]", k % 7)).collect();
        let cases: Vec<(String, &[&str])> = vec![
            (
                circle("speed = 0.6\nlaps = 1e9"),
                &["task.reference.laps", "must be in [0.01, 1000]", "1e9", "line 7"],
            ),
            (
                circle("speed = 0.6\nlaps = 10"),
                &["task.reference.laps", "120 minimum-snap pieces", "bound of 64"],
            ),
            (
                format!(
                    "[task.reference]\nkind = \"waypoints\"\nspeed = 1\npoints = [{}]",
                    many.join(", ")
                ),
                &["task.reference.points", "100000 points", "bound of 65"],
            ),
            (circle("speed = 1e6"), &["task.reference.speed", "[0.001, 100] m/s"]),
            (circle("speed = 1e-12"), &["task.reference.speed", "1e-12"]),
            (
                circle("speed = 1").replace("radius = 6", "radius = 1e-9"),
                &["task.reference.radius", "[0.001, 10000] m"],
            ),
            (
                format!("{line}[task.episode]\nhold = 1e9"),
                &["task.episode.hold", "[0, 86400] s", "1e9"],
            ),
            (
                format!("{line}[task.switch]\ntime = 1e12\npoints = [[1, 1]]\nsegment_times = [2]"),
                &["task.switch.time", "[0, 86400] s"],
            ),
            (
                "[task.reference]\nkind = \"lemniscate\"\ncenter = [0, 0]\nwidth = 1e9\nheight = 5\nspeed = 1"
                    .to_string(),
                &["task.reference.width", "1e9"],
            ),
            (
                "[task.reference]\nkind = \"waypoints\"\npoints = [[0, 0], [1, 0]]\nsegment_times = [1e-300]"
                    .to_string(),
                &["task.reference.segment_times", "[0.01, 86400] s"],
            ),
            (
                format!("{line}[task.episode]\nduration = 1e7"),
                &["task.episode.duration", "[0.01, 86400] s"],
            ),
        ];
        for (task, words) in &cases {
            let e = spec(task).err().unwrap().to_string();
            assert!(words.iter().all(|w| e.contains(w)), "{task:.200}: {e}");
        }
    }

    #[test]
    fn a_world_reads_its_map_relative_to_the_file() {
        let dir = std::env::temp_dir().join(format!("tl-world-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("maps")).unwrap();
        let grid = format!("{}\n", ".".repeat(40)).repeat(20);
        std::fs::write(dir.join("maps/free.txt"), grid).unwrap();
        let text = "[task.world]\nmap = \"maps/free.txt\"\nresolution = 1.0\n\
                    start = [6.0, 10.0, 0.0]\ngoal = [30.0, 10.0, 0.0]\n";
        let parse_w = |text: &str| {
            parse(
                text,
                "w.toml",
                &Source::Disk(&dir),
                "w",
                GainChoice::default(),
            )
        };
        let s = parse_w(text).unwrap().spec.unwrap();
        let w = s.obstacles.unwrap();
        assert_eq!((w.map.width(), w.map.height()), (40, 20));
        let missing = text.replace("free.txt", "nowhere.txt");
        let e = parse_w(&missing).err().unwrap().to_string();
        assert!(
            e.contains("task.world.map") && e.contains("nowhere.txt"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
