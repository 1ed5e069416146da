//! A task in one TOML file. `[plant]`, `[sensors]` and `[disturbance]` are the world's
//! (`tandemlift_env::scenario::Scenario`, which ignores `[task]`); `[task]` is read here: what the
//! baseline is configured for, the reference of c2 (waypoints through minimum snap, or a generated
//! shape), an in-flight reference switch, an obstacle world, and how long the episode lasts and
//! what ends it. `scenarios/README.md` documents every key.
//!
//! Unknown keys are errors naming the key and its line (toml's message); bad values are errors
//! naming the key (`task.reference.radius`) and the line it is on. Paths inside a file (a map)
//! resolve against the file's folder.

use super::limits::{self, Range, MAX_PIECES, MAX_POPUPS};
use super::FailureLimits;
use super::{ObstacleWorld, PopupObstacle, RefSpec, ScenarioSpec, SwitchSpec};
use crate::error::TaskError;
use nalgebra::Vector2;
use serde::Deserialize;
use std::f64::consts::{PI, TAU};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tandemlift_baselines::gains::GainChoice;
use tandemlift_baselines::leader_control::ForceBounds;
use tandemlift_baselines::planning::{retime, OccupancyMap, PlanError, PlanningSpec, Pose};
use tandemlift_env::limits::format_number;
use tandemlift_env::scenario::Scenario;
use toml::Spanned;

/// Where a file's relative paths are read from.
pub enum Source<'a> {
    /// A file on disk: relative paths resolve against this folder.
    Disk(&'a Path),
    /// A file compiled into the crate: relative paths name other compiled-in files.
    Embedded(&'a [(&'static str, &'static [u8])]),
}

/// Largest scenario file read \[bytes\].
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;

/// Largest map file read [bytes].
const MAX_MAP_BYTES: u64 = 16 << 20;

impl Source<'_> {
    fn read(&self, rel: &str) -> Result<(Vec<u8>, PathBuf), String> {
        match self {
            Source::Disk(dir) => {
                let p = dir.join(rel);
                read_regular_file(&p, MAX_MAP_BYTES).map(|b| (b, p))
            }
            Source::Embedded(files) => files
                .iter()
                .find(|(name, _)| *name == rel)
                .map(|(name, bytes)| (bytes.to_vec(), PathBuf::from(name)))
                .ok_or_else(|| format!("`{rel}` is not a compiled-in file")),
        }
    }
}

/// The bytes of a regular file of at most `cap` bytes (a FIFO or a device is refused, so that
/// reading cannot block or exhaust memory).
pub fn read_regular_file(path: &Path, cap: u64) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let name = path.display();
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read {name}: {e}"))?;
    if !meta.is_file() {
        return Err(format!("{name} is not a regular file"));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(cap + 1).read_to_end(&mut bytes))
        .map_err(|e| format!("cannot read {name}: {e}"))?;
    if bytes.len() as u64 > cap {
        return Err(format!("{name} is larger than {cap} bytes"));
    }
    Ok(bytes)
}

/// The `[task]` table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TaskTable {
    /// One line for `tandemlift list`.
    #[serde(default)]
    description: String,
    /// Which of the paper's configurations the baseline stacks take: `simulation` (the
    /// simulation gains and an unbounded leader) or `experiment` (the flights' gains and the
    /// leader's force bounds).
    #[serde(default)]
    baseline: Option<Spanned<String>>,
    /// Flight height of the bar z_r [m].
    altitude: Option<Spanned<f64>>,
    reference: Option<Spanned<ReferenceTable>>,
    switch: Option<Spanned<SwitchTable>>,
    world: Option<Spanned<WorldTable>>,
    episode: Option<Spanned<EpisodeTable>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ReferenceTable {
    kind: Spanned<String>,
    // waypoints
    points: Option<Spanned<Vec<[f64; 2]>>>,
    segment_times: Option<Spanned<Vec<f64>>>,
    // shapes
    speed: Option<Spanned<f64>>,
    laps: Option<Spanned<f64>>,
    start: Option<Spanned<[f64; 2]>>,
    end: Option<Spanned<[f64; 2]>>,
    center: Option<Spanned<[f64; 2]>>,
    radius: Option<Spanned<f64>>,
    start_angle: Option<Spanned<f64>>,
    clockwise: Option<bool>,
    width: Option<Spanned<f64>>,
    height: Option<Spanned<f64>>,
    corner_radius: Option<Spanned<f64>>,
    heading: Option<Spanned<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SwitchTable {
    time: Spanned<f64>,
    points: Spanned<Vec<[f64; 2]>>,
    segment_times: Spanned<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct WorldTable {
    map: Spanned<String>,
    resolution: Spanned<f64>,
    #[serde(default)]
    origin: Option<Spanned<[f64; 2]>>,
    /// PGM only: darkness above which a pixel is occupied.
    threshold: Option<Spanned<f64>>,
    start: Spanned<[f64; 3]>,
    goal: Spanned<[f64; 3]>,
    sensing_range: Option<Spanned<f64>>,
    replan: Option<bool>,
    settle_time: Option<Spanned<f64>>,
    goal_tolerance: Option<Spanned<f64>>,
    planning: Option<PlanningTable>,
    popups: Option<Spanned<Vec<PopupTable>>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanningTable {
    v_max: Option<Spanned<f64>>,
    waypoint_spacing: Option<Spanned<f64>>,
    min_radius: Option<Spanned<f64>>,
    margin: Option<Spanned<f64>>,
    propeller_radius: Option<Spanned<f64>>,
    bar_radius: Option<Spanned<f64>>,
    /// x_min, x_max, y_min, y_max [N].
    bounds: Option<Spanned<[f64; 4]>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PopupTable {
    time: Spanned<f64>,
    min: Spanned<[f64; 2]>,
    max: Spanned<[f64; 2]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EpisodeTable {
    /// Flown this long past the reference's end [s].
    hold: Option<Spanned<f64>>,
    /// The episode ends at this time at the latest [s].
    duration: Option<Spanned<f64>>,
    max_tracking_error: Option<Spanned<f64>>,
    max_slack_time: Option<Spanned<f64>>,
    max_tilt_deg: Option<Spanned<f64>>,
}

/// The file's top level as far as this module reads it.
#[derive(Debug, Deserialize)]
struct TaskFile {
    task: Option<Spanned<TaskTable>>,
    #[serde(flatten)]
    _world: toml::Table,
}

/// The checks that read a file on its own, before it is merged with what it extends: TOML
/// syntax, unknown keys and types of the world tables and of `[task]`, named with the file's
/// own lines.
pub fn check_keys(text: &str, origin: &str) -> Result<(), TaskError> {
    toml::from_str::<Scenario>(text).map_err(|e| {
        TaskError::Env(tandemlift_env::EnvError::Scenario(format!("{origin}: {e}")))
    })?;
    toml::from_str::<TaskFile>(text)
        .map_err(|e| TaskError::invalid("task", format!("{origin}: {e}")))?;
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

/// Line number (1-based) of a byte offset.
fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// Reads values with their lines, for errors that name key and line.
struct Reader<'a> {
    text: &'a str,
    origin: &'a str,
}

impl Reader<'_> {
    fn err<T>(
        &self,
        key: &str,
        span: std::ops::Range<usize>,
        reason: impl AsRef<str>,
    ) -> Result<T, TaskError> {
        Err(TaskError::invalid(
            key,
            format!(
                "{} (line {} of {})",
                reason.as_ref(),
                line_of(self.text, span.start),
                self.origin
            ),
        ))
    }

    /// A value of `range` (NaN and infinities never are).
    fn ranged(&self, key: &str, v: &Spanned<f64>, range: Range) -> Result<f64, TaskError> {
        let x = *v.get_ref();
        if !range.contains(x) {
            return self.err(
                key,
                v.span(),
                format!("must be in {}, got {}", range.describe(), format_number(x)),
            );
        }
        Ok(x)
    }

    /// Every coordinate of `xs` in `range`; `what` names them in the error.
    fn all_in(
        &self,
        key: &str,
        span: std::ops::Range<usize>,
        xs: impl IntoIterator<Item = f64>,
        range: Range,
        what: &str,
    ) -> Result<(), TaskError> {
        match xs.into_iter().find(|x| !range.contains(*x)) {
            None => Ok(()),
            Some(x) => self.err(
                key,
                span,
                format!(
                    "{what} must be in {}, got {}",
                    range.describe(),
                    format_number(x)
                ),
            ),
        }
    }

    fn point(&self, key: &str, v: &Spanned<[f64; 2]>) -> Result<Vector2<f64>, TaskError> {
        let [x, y] = *v.get_ref();
        self.all_in(key, v.span(), [x, y], limits::COORDINATE, "each coordinate")?;
        Ok(Vector2::new(x, y))
    }

    /// At least `min` and at most `MAX_PIECES + 1` points, counted before any is converted.
    fn points(
        &self,
        key: &str,
        v: &Spanned<Vec<[f64; 2]>>,
        min: usize,
    ) -> Result<Vec<Vector2<f64>>, TaskError> {
        let pts = v.get_ref();
        if pts.len() < min {
            return self.err(
                key,
                v.span(),
                format!("needs at least {min} points, got {}", pts.len()),
            );
        }
        if pts.len() > MAX_PIECES + 1 {
            return self.err(
                key,
                v.span(),
                format!(
                    "has {} points, more than the bound of {} ({MAX_PIECES} minimum-snap pieces)",
                    pts.len(),
                    MAX_PIECES + 1
                ),
            );
        }
        let coords = pts.iter().flatten().copied();
        self.all_in(key, v.span(), coords, limits::COORDINATE, "each coordinate")?;
        Ok(pts.iter().map(|&[x, y]| Vector2::new(x, y)).collect())
    }

    fn times(
        &self,
        key: &str,
        v: &Spanned<Vec<f64>>,
        segments: usize,
    ) -> Result<Vec<f64>, TaskError> {
        let t = v.get_ref();
        if t.len() != segments {
            return self.err(
                key,
                v.span(),
                format!(
                    "needs {segments} segment times (one per segment), got {}",
                    t.len()
                ),
            );
        }
        let range = limits::SEGMENT_TIME;
        self.all_in(
            key,
            v.span(),
            t.iter().copied(),
            range,
            "every segment time",
        )?;
        Ok(t.clone())
    }

    fn pose(&self, key: &str, v: &Spanned<[f64; 3]>) -> Result<Pose, TaskError> {
        let [x, y, th] = *v.get_ref();
        self.all_in(key, v.span(), [x, y], limits::COORDINATE, "x and y")?;
        self.all_in(key, v.span(), [th], limits::ANGLE, "theta")?;
        Ok(Pose::new(x, y, th))
    }

    fn required_point(
        &self,
        key: &str,
        v: &Option<Spanned<[f64; 2]>>,
        within: &Spanned<impl Sized>,
    ) -> Result<Vector2<f64>, TaskError> {
        self.point(key, self.require(key, v, within)?)
    }

    fn required(
        &self,
        key: &str,
        v: &Option<Spanned<f64>>,
        range: Range,
        within: &Spanned<impl Sized>,
    ) -> Result<f64, TaskError> {
        self.ranged(key, self.require(key, v, within)?, range)
    }

    /// `v` in `range` if given, else `default`.
    fn optional(
        &self,
        key: &str,
        v: &Option<Spanned<f64>>,
        range: Range,
        default: f64,
    ) -> Result<f64, TaskError> {
        v.as_ref()
            .map_or(Ok(default), |v| self.ranged(key, v, range))
    }

    /// A size derived from `key` (pieces of a shape): at most `bound`, checked before anything
    /// of that size exists.
    fn bounded_size(
        &self,
        key: &str,
        v: &Spanned<f64>,
        size: f64,
        what: &str,
        bound: usize,
    ) -> Result<usize, TaskError> {
        if size > bound as f64 {
            return self.err(
                key,
                v.span(),
                format!(
                    "{} gives {size} {what}, more than the bound of {bound}",
                    format_number(*v.get_ref())
                ),
            );
        }
        Ok(size as usize)
    }

    fn require<'v, T>(
        &self,
        key: &str,
        v: &'v Option<T>,
        within: &Spanned<impl Sized>,
    ) -> Result<&'v T, TaskError> {
        v.as_ref().map_or_else(
            || self.err(key, within.span(), "is required for this kind"),
            Ok,
        )
    }
}

/// What a scenario file holds: its world and, if it has a `[task]`, everything else.
pub struct ParsedFile {
    pub world: Scenario,
    pub description: String,
    pub spec: Option<ScenarioSpec>,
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
    let world = Scenario::from_toml_str(text).map_err(|e| match e {
        tandemlift_env::EnvError::Scenario(m) => {
            TaskError::Env(tandemlift_env::EnvError::Scenario(format!("{origin}: {m}")))
        }
        other => TaskError::Env(other),
    })?;
    let file: TaskFile =
        toml::from_str(text).map_err(|e| TaskError::invalid("task", format!("{origin}: {e}")))?;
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
    let mut spec = super::catalogue::base_spec(name, experiment, world.clone(), placeholder, gains);
    if let Some(a) = &task.altitude {
        spec.altitude = r.ranged("task.altitude", a, limits::ALTITUDE)?;
    }
    match (&task.reference, &task.world) {
        (Some(reference), None) => spec.reference = reference_of(&r, reference)?,
        (None, Some(w)) => {
            let w_span = w.span();
            let world = world_of(&r, w.get_ref(), source)?;
            spec = super::catalogue::with_world(spec, world).map_err(|e| match e {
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
        if spec.world.is_some() {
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
    Ok(ParsedFile {
        world,
        description: task.description,
        spec: Some(spec),
    })
}

/// Points sampled along a shape, from its start to its end (laps included).
fn shape_points(
    r: &Reader<'_>,
    t: &ReferenceTable,
    within: &Spanned<ReferenceTable>,
) -> Result<Vec<Vector2<f64>>, TaskError> {
    let laps_key = "task.reference.laps";
    let laps = r.optional(laps_key, &t.laps, limits::LAPS, 1.0)?;
    // The number of pieces a shape of `laps` laps makes, checked against the bound before its
    // points are made.
    let pieces = |n: f64| match &t.laps {
        Some(l) => r.bounded_size(laps_key, l, n, "minimum-snap pieces", MAX_PIECES),
        None => Ok(n as usize),
    };
    let kind = t.kind.get_ref().as_str();
    let pts = match kind {
        "line" => {
            let a = r.required_point("task.reference.start", &t.start, within)?;
            let b = r.required_point("task.reference.end", &t.end, within)?;
            if (b - a).norm() <= 0.0 {
                return r.err(
                    "task.reference.end",
                    within.span(),
                    "must differ from start",
                );
            }
            // `laps` passes, there and back.
            let passes = pieces(laps.round().max(1.0))?;
            (0..=passes)
                .map(|k| if k % 2 == 0 { a } else { b })
                .collect()
        }
        "circle" => {
            let c = r.required_point("task.reference.center", &t.center, within)?;
            let radius = r.required("task.reference.radius", &t.radius, limits::LENGTH, within)?;
            let angle_key = "task.reference.start_angle";
            let phi0 = r.optional(angle_key, &t.start_angle, limits::ANGLE, 0.0)?;
            let dir = if t.clockwise.unwrap_or(false) {
                -1.0
            } else {
                1.0
            };
            // Twelve points a lap keep minimum snap within a few per cent of the radius.
            let n = pieces((12.0 * laps).ceil().max(4.0))?;
            (0..=n)
                .map(|k| {
                    let phi = phi0 + dir * TAU * laps * k as f64 / n as f64;
                    c + radius * Vector2::new(phi.cos(), phi.sin())
                })
                .collect()
        }
        "lemniscate" => {
            // Lemniscate of Gerono: x = a sin s, y = b sin s cos s, through the centre twice a lap.
            let c = r.required_point("task.reference.center", &t.center, within)?;
            let a = 0.5 * r.required("task.reference.width", &t.width, limits::LENGTH, within)?;
            let b = r.required("task.reference.height", &t.height, limits::LENGTH, within)?;
            let heading_key = "task.reference.heading";
            let heading = r.optional(heading_key, &t.heading, limits::ANGLE, 0.0)?;
            let (ch, sh) = (heading.cos(), heading.sin());
            let n = pieces((16.0 * laps).ceil().max(8.0))?;
            (0..=n)
                .map(|k| {
                    let s = TAU * laps * k as f64 / n as f64;
                    let (x, y) = (a * s.sin(), b * s.sin() * s.cos());
                    c + Vector2::new(ch * x - sh * y, sh * x + ch * y)
                })
                .collect()
        }
        "rounded_rectangle" => {
            let c = r.required_point("task.reference.center", &t.center, within)?;
            let w = r.required("task.reference.width", &t.width, limits::LENGTH, within)?;
            let h = r.required("task.reference.height", &t.height, limits::LENGTH, within)?;
            let rc_key = "task.reference.corner_radius";
            let rc = r.required(rc_key, &t.corner_radius, limits::LENGTH, within)?;
            if 2.0 * rc > w.min(h) {
                return r.err(
                    rc_key,
                    within.span(),
                    format!("must be at most half the shorter side, got {rc}"),
                );
            }
            // Counter-clockwise from the middle of the bottom side: each corner an arc of three
            // points, the straight sides between them.
            let (hx, hy) = (0.5 * w - rc, 0.5 * h - rc);
            let corners = [
                (hx, -hy, -0.5 * PI),
                (hx, hy, 0.0),
                (-hx, hy, 0.5 * PI),
                (-hx, -hy, PI),
            ];
            let mut lap = vec![Vector2::new(0.0, -0.5 * h)];
            for (cx, cy, a0) in corners {
                for k in 0..=2 {
                    let a = a0 + 0.5 * PI * k as f64 / 2.0;
                    lap.push(Vector2::new(cx + rc * a.cos(), cy + rc * a.sin()));
                }
            }
            // Thirteen points a lap.
            let whole = laps.round().max(1.0);
            pieces(13.0 * whole)?;
            let whole = whole as usize;
            let mut pts = Vec::new();
            for _ in 0..whole {
                pts.extend(lap.iter().map(|p| c + p));
            }
            pts.push(c + lap[0]);
            // Consecutive duplicates (corner radius equal to half a side) give no duration.
            pts.dedup_by(|a, b| (*a - *b).norm() < 1e-9);
            pts
        }
        other => {
            return r.err(
                "task.reference.kind",
                t.kind.span(),
                format!(
                    "`{other}`: expected waypoints, line, circle, lemniscate or rounded_rectangle"
                ),
            )
        }
    };
    Ok(pts)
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
    let points = shape_points(r, t, within)?;
    let speed_key = "task.reference.speed";
    let speed = r.required(speed_key, &t.speed, limits::SPEED, within)?;
    let ms = retime(&points, speed)?;
    Ok(RefSpec {
        segment_times: ms.segment_times().to_vec(),
        waypoints: points,
    })
}

fn world_of(
    r: &Reader<'_>,
    w: &WorldTable,
    source: &Source<'_>,
) -> Result<ObstacleWorld, TaskError> {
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
    let defaults = PlanningSpec {
        v_max: 1.0,
        waypoint_spacing: 1.5,
        bounds: ForceBounds::experiment(),
        min_radius: 3.0,
        margin: 1.0,
        propeller_radius: 0.1,
        bar_radius: 0.02,
    };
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
    Ok(ObstacleWorld {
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
            r.all_in(
                &k,
                b.span(),
                *b.get_ref(),
                limits::FORCE_BOUND,
                "each bound",
            )?;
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

    fn spec(task: &str) -> Result<ScenarioSpec, TaskError> {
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
        let w = s.world.unwrap();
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
