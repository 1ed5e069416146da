//! The validator of a file's `[task]` values: each value against its range
//! (`super::super::limits`), each size against its bound, every error naming the key, the value,
//! the bound and the line.

use crate::error::TaskError;
use crate::scenarios::limits::{self, Range, MAX_PIECES};
use nalgebra::Vector2;
use tandemlift_baselines::planning::Pose;
use tandemlift_env::limits::format_number;
use toml::Spanned;

/// Line number (1-based) of a byte offset.
pub(super) fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// Reads values with their lines, for errors that name key and line.
pub(super) struct Reader<'a> {
    pub(super) text: &'a str,
    pub(super) origin: &'a str,
}

impl Reader<'_> {
    pub(super) fn err<T>(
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
    pub(super) fn ranged(
        &self,
        key: &str,
        v: &Spanned<f64>,
        range: Range,
    ) -> Result<f64, TaskError> {
        let x = *v.get_ref();
        match limits::outside(range, x) {
            Some(why) => self.err(key, v.span(), why),
            None => Ok(x),
        }
    }

    /// Every coordinate of `xs` in `range`; `what` names them in the error.
    pub(super) fn all_in(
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

    pub(super) fn point(
        &self,
        key: &str,
        v: &Spanned<[f64; 2]>,
    ) -> Result<Vector2<f64>, TaskError> {
        let [x, y] = *v.get_ref();
        self.all_in(key, v.span(), [x, y], limits::COORDINATE, "each coordinate")?;
        Ok(Vector2::new(x, y))
    }

    /// At least `min` and at most `MAX_PIECES + 1` points, counted before any is converted.
    pub(super) fn points(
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

    pub(super) fn times(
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

    pub(super) fn pose(&self, key: &str, v: &Spanned<[f64; 3]>) -> Result<Pose, TaskError> {
        let [x, y, th] = *v.get_ref();
        self.all_in(key, v.span(), [x, y], limits::COORDINATE, "x and y")?;
        self.all_in(key, v.span(), [th], limits::ANGLE, "theta")?;
        Ok(Pose::new(x, y, th))
    }

    pub(super) fn required_point(
        &self,
        key: &str,
        v: &Option<Spanned<[f64; 2]>>,
        within: &Spanned<impl Sized>,
    ) -> Result<Vector2<f64>, TaskError> {
        self.point(key, self.require(key, v, within)?)
    }

    pub(super) fn required(
        &self,
        key: &str,
        v: &Option<Spanned<f64>>,
        range: Range,
        within: &Spanned<impl Sized>,
    ) -> Result<f64, TaskError> {
        self.ranged(key, self.require(key, v, within)?, range)
    }

    /// `v` in `range` if given, else `default`.
    pub(super) fn optional(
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
    pub(super) fn bounded_size(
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

    pub(super) fn require<'v, T>(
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
