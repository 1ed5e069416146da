//! Occupancy bitmaps for the planner (paper sec. VII-A: "the location of obstacles in the
//! environment are considered as 1"): the grid, obstacles added at run time, and where to find
//! the rest of what a map does.
//!
//! Conventions (those of ROS `map_server`, so maps drawn as images read naturally):
//! - cell (i, j) is column i (along world x) and row j (along world y); its lower-left corner is at
//!   `origin + resolution * (i, j)` and its centre half a cell further;
//! - in a file the **first** image row / text line is the **top** of the map (largest y), so a
//!   reader flips rows;
//! - everything outside the map counts as occupied, so the planner never leaves it.
//!
//! - [`codec`]: the file formats (PGM, text grid);
//! - [`distance`]: the Euclidean distance transform that makes footprint checks one table
//!   look-up per sample point.

pub mod codec;
pub mod distance;

pub use distance::DistanceField;

use nalgebra::Vector2;
use thiserror::Error;

/// Why a map cannot be built or read. The messages say where a file is wrong but quote none of
/// it (a task may name any file as its map); the variants keep what was found for callers.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum MapError {
    #[error("map resolution {0} m/cell: must be finite and > 0")]
    InvalidResolution(f64),
    #[error("map origin ({0}, {1}): must be finite")]
    InvalidOrigin(f64, f64),
    #[error("PGM threshold {0}: must be in (0, 1)")]
    InvalidThreshold(f64),
    #[error("map of {width} x {height} cells: both dimensions must be > 0")]
    EmptyMap { width: usize, height: usize },
    #[error("map of {width} x {height} cells needs {expected} occupancy values, got {got}")]
    SizeMismatch {
        width: usize,
        height: usize,
        expected: usize,
        got: usize,
    },
    #[error("PGM: the file does not begin with the magic number \"P2\" or \"P5\"")]
    BadMagic(String),
    #[error("PGM: header field `{field}`: {reason}")]
    BadHeader { field: &'static str, reason: String },
    #[error("PGM: pixel data truncated: expected {expected} pixels, found {got}")]
    Truncated { expected: usize, got: usize },
    #[error("PGM: pixel {index} = {value} exceeds maxval {maxval}")]
    PixelOutOfRange {
        index: usize,
        value: u32,
        maxval: u32,
    },
    #[error("PGM: pixel {index} is not a non-negative integer")]
    BadPixel { index: usize, token: String },
    #[error("text grid: line {line}, column {column}: a character that is neither '#' nor '.'")]
    BadCharacter {
        line: usize,
        column: usize,
        ch: char,
    },
    #[error("text grid: line {line} has {got} cells, the first row has {expected}")]
    RaggedRow {
        line: usize,
        expected: usize,
        got: usize,
    },
    #[error("text grid: no rows")]
    EmptyText,
    #[error("cannot read map file {path}: {reason}")]
    Io { path: String, reason: String },
    #[error("shape parameter `{name}` = {value}: {reason}")]
    InvalidShape {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
}

/// A planar occupancy bitmap (sec. VII-A): `occupied[j * width + i]` for cell (i, j).
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyMap {
    grid: Grid,
    occupied: Vec<bool>,
}

/// Where a grid of square cells lies: `width` x `height` cells of `resolution` [m/cell], cell
/// (0, 0)'s lower-left corner at `origin` [m]. A map's, shared by its distance field.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Grid {
    width: usize,
    height: usize,
    resolution: f64,
    origin: Vector2<f64>,
}

impl Grid {
    /// World point (x, y) in cell units from the origin, if inside the grid.
    fn coords(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        let fx = (x - self.origin.x) / self.resolution;
        let fy = (y - self.origin.y) / self.resolution;
        // NaN fails both comparisons and lands outside.
        let inside = fx >= 0.0 && fy >= 0.0 && fx < self.width as f64 && fy < self.height as f64;
        inside.then_some((fx, fy))
    }
}

fn check_frame(resolution: f64, origin: Vector2<f64>) -> Result<(), MapError> {
    if !(resolution.is_finite() && resolution > 0.0) {
        return Err(MapError::InvalidResolution(resolution));
    }
    if !(origin.x.is_finite() && origin.y.is_finite()) {
        return Err(MapError::InvalidOrigin(origin.x, origin.y));
    }
    Ok(())
}

impl OccupancyMap {
    /// A map of `width` x `height` cells from row-major occupancy (row 0 = lowest y).
    pub fn new(
        width: usize,
        height: usize,
        resolution: f64,
        origin: Vector2<f64>,
        occupied: Vec<bool>,
    ) -> Result<Self, MapError> {
        check_frame(resolution, origin)?;
        if width == 0 || height == 0 {
            return Err(MapError::EmptyMap { width, height });
        }
        let expected = width
            .checked_mul(height)
            .ok_or(MapError::EmptyMap { width, height })?;
        if occupied.len() != expected {
            return Err(MapError::SizeMismatch {
                width,
                height,
                expected,
                got: occupied.len(),
            });
        }
        Ok(Self {
            grid: Grid {
                width,
                height,
                resolution,
                origin,
            },
            occupied,
        })
    }

    /// An all-free map.
    pub fn free(
        width: usize,
        height: usize,
        resolution: f64,
        origin: Vector2<f64>,
    ) -> Result<Self, MapError> {
        let n = width.checked_mul(height).unwrap_or(0);
        Self::new(width, height, resolution, origin, vec![false; n])
    }

    pub fn width(&self) -> usize {
        self.grid.width
    }
    pub fn height(&self) -> usize {
        self.grid.height
    }
    /// Cell size [m/cell].
    pub fn resolution(&self) -> f64 {
        self.grid.resolution
    }
    /// World position of cell (0, 0)'s lower-left corner \[m\].
    pub fn origin(&self) -> Vector2<f64> {
        self.grid.origin
    }
    /// Row-major occupancy, row 0 = lowest y.
    pub fn occupancy(&self) -> &[bool] {
        &self.occupied
    }

    /// The cell containing world point (x, y), if inside the map.
    pub fn cell_of(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let (fx, fy) = self.grid.coords(x, y)?;
        Some((fx as usize, fy as usize))
    }

    /// World position of the centre of cell (i, j) \[m\].
    pub fn cell_center(&self, i: usize, j: usize) -> Vector2<f64> {
        self.grid.origin + Vector2::new(i as f64 + 0.5, j as f64 + 0.5) * self.grid.resolution
    }

    /// Whether cell (i, j) is occupied; cells outside the map are.
    pub fn is_occupied_cell(&self, i: usize, j: usize) -> bool {
        i >= self.grid.width || j >= self.grid.height || self.occupied[j * self.grid.width + i]
    }

    /// Whether the world point (x, y) lies in an occupied cell or outside the map.
    pub fn is_occupied_world(&self, x: f64, y: f64) -> bool {
        match self.cell_of(x, y) {
            Some((i, j)) => self.occupied[j * self.grid.width + i],
            None => true,
        }
    }

    /// Marks every cell that overlaps the axis-aligned box [x0, x1] x [y0, y1] as occupied (an
    /// obstacle appearing mid-flight; rebuild the planner's distance field afterwards).
    pub fn add_box(&mut self, min: Vector2<f64>, max: Vector2<f64>) -> Result<(), MapError> {
        for (name, v) in [
            ("min.x", min.x),
            ("min.y", min.y),
            ("max.x", max.x),
            ("max.y", max.y),
        ] {
            if !v.is_finite() {
                return Err(MapError::InvalidShape {
                    name,
                    value: v,
                    reason: "must be finite",
                });
            }
        }
        if max.x < min.x || max.y < min.y {
            return Err(MapError::InvalidShape {
                name: "max",
                value: if max.x < min.x { max.x } else { max.y },
                reason: "the box's max corner must not be below its min corner",
            });
        }
        let Some((i0, i1)) = self.cell_range(min.x, max.x, self.grid.origin.x, self.grid.width)
        else {
            return Ok(());
        };
        let Some((j0, j1)) = self.cell_range(min.y, max.y, self.grid.origin.y, self.grid.height)
        else {
            return Ok(());
        };
        for j in j0..=j1 {
            for i in i0..=i1 {
                self.occupied[j * self.grid.width + i] = true;
            }
        }
        Ok(())
    }

    /// Marks every cell that overlaps the disc of `radius` around `center` as occupied.
    pub fn add_disc(&mut self, center: Vector2<f64>, radius: f64) -> Result<(), MapError> {
        if !(center.x.is_finite() && center.y.is_finite()) {
            return Err(MapError::InvalidShape {
                name: "center",
                value: if center.x.is_finite() {
                    center.y
                } else {
                    center.x
                },
                reason: "must be finite",
            });
        }
        if !(radius.is_finite() && radius >= 0.0) {
            return Err(MapError::InvalidShape {
                name: "radius",
                value: radius,
                reason: "must be finite and >= 0",
            });
        }
        let (Some((i0, i1)), Some((j0, j1))) = (
            self.cell_range(
                center.x - radius,
                center.x + radius,
                self.grid.origin.x,
                self.grid.width,
            ),
            self.cell_range(
                center.y - radius,
                center.y + radius,
                self.grid.origin.y,
                self.grid.height,
            ),
        ) else {
            return Ok(());
        };
        let h = self.grid.resolution / 2.0;
        for j in j0..=j1 {
            for i in i0..=i1 {
                // The disc overlaps the cell iff the cell's closest point is within the radius.
                let c = self.cell_center(i, j);
                let dx = ((center.x - c.x).abs() - h).max(0.0);
                let dy = ((center.y - c.y).abs() - h).max(0.0);
                if dx * dx + dy * dy <= radius * radius {
                    self.occupied[j * self.grid.width + i] = true;
                }
            }
        }
        Ok(())
    }

    /// Inclusive cell index range covering world interval [a, b] along one axis, clipped.
    fn cell_range(&self, a: f64, b: f64, origin: f64, n: usize) -> Option<(usize, usize)> {
        let fa = ((a - origin) / self.grid.resolution).floor();
        let fb = ((b - origin) / self.grid.resolution).floor();
        if fb < 0.0 || fa >= n as f64 {
            return None;
        }
        let lo = fa.max(0.0) as usize;
        let hi = (fb.min(n as f64 - 1.0)) as usize;
        Some((lo, hi))
    }

    /// The exact Euclidean distance transform of this map (see [`DistanceField`]).
    pub fn distance_field(&self) -> DistanceField {
        DistanceField::new(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn o() -> Vector2<f64> {
        Vector2::zeros()
    }

    #[test]
    fn add_shapes_mark_overlapping_cells() {
        let mut m = OccupancyMap::free(10, 10, 1.0, o()).unwrap();
        m.add_disc(Vector2::new(5.0, 5.0), 0.5).unwrap();
        // The disc centred on a corner touches exactly the four cells around it.
        let occ: Vec<_> = (0..100).filter(|&k| m.occupancy()[k]).collect();
        assert_eq!(occ, vec![44, 45, 54, 55]);
        m.add_box(Vector2::new(-3.0, 8.5), Vector2::new(1.2, 20.0))
            .unwrap();
        assert!(m.is_occupied_cell(0, 9) && m.is_occupied_cell(1, 8) && !m.is_occupied_cell(2, 8));
        assert!(m.add_disc(Vector2::new(0.0, 0.0), -1.0).is_err());
        assert!(m
            .add_box(Vector2::new(1.0, 1.0), Vector2::new(0.0, 2.0))
            .is_err());
        // Entirely outside: a no-op.
        let before = m.clone();
        m.add_box(Vector2::new(20.0, 20.0), Vector2::new(30.0, 30.0))
            .unwrap();
        assert_eq!(m, before);
    }
}
