//! The generated references of `[task.reference]`: a line, a circle, a lemniscate, a rounded
//! rectangle, sampled into waypoints for minimum snap (their piece counts bounded first).

use super::reader::Reader;
use super::schema::ReferenceTable;
use crate::error::TaskError;
use crate::scenarios::limits::{self, MAX_PIECES};
use nalgebra::Vector2;
use std::f64::consts::{PI, TAU};
use toml::Spanned;

/// Points sampled along a shape, from its start to its end (laps included).
pub(super) fn shape_points(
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
