//! Occupancy bitmaps for the planner (paper sec. VII-A: "the location of obstacles in the
//! environment are considered as 1"), their file formats, and the Euclidean distance transform that
//! makes footprint checks one table look-up per sample point.
//!
//! Conventions (those of ROS `map_server`, so maps drawn as images read naturally):
//! - cell (i, j) is column i (along world x) and row j (along world y); its lower-left corner is at
//!   `origin + resolution * (i, j)` and its centre half a cell further;
//! - in a file the **first** image row / text line is the **top** of the map (largest y), so a
//!   reader flips rows;
//! - everything outside the map counts as occupied, so the planner never leaves it.
//!
//! Formats: PGM (`P2` ASCII and `P5` binary, 8 or 16 bit, `#` comments in the header), where a
//! pixel is occupied when its darkness `1 - value / maxval` exceeds a threshold; and a plain text
//! grid, `#` occupied and `.` free, one line per row. PNG is not read: decoding it needs an inflate
//! implementation the crate's dependencies do not provide; convert with `convert map.png map.pgm`.

use nalgebra::Vector2;
use serde::Serialize;
use thiserror::Error;

/// Why a map cannot be built or read.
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
    #[error("PGM: bad magic number {0:?}, expected \"P2\" or \"P5\"")]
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
    #[error("PGM: pixel {index}: `{token}` is not a non-negative integer")]
    BadPixel { index: usize, token: String },
    #[error("text grid: line {line}, column {column}: character {ch:?} is neither '#' nor '.'")]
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

/// Splits a PGM header into tokens, skipping whitespace and `#` comments; returns the token and
/// the offset just past it.
fn next_token(data: &[u8], mut pos: usize) -> Option<(&[u8], usize)> {
    loop {
        while pos < data.len() && data[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if pos < data.len() && data[pos] == b'#' {
            while pos < data.len() && data[pos] != b'\n' && data[pos] != b'\r' {
                pos += 1;
            }
            continue;
        }
        break;
    }
    if pos >= data.len() {
        return None;
    }
    let start = pos;
    while pos < data.len() && !data[pos].is_ascii_whitespace() && data[pos] != b'#' {
        pos += 1;
    }
    Some((&data[start..pos], pos))
}

fn header_number(
    data: &[u8],
    pos: usize,
    field: &'static str,
    max: u64,
) -> Result<(usize, usize), MapError> {
    let (tok, next) = next_token(data, pos).ok_or(MapError::BadHeader {
        field,
        reason: "missing (file ends in the header)".into(),
    })?;
    let text = String::from_utf8_lossy(tok).into_owned();
    let value: u64 = text.parse().map_err(|_| MapError::BadHeader {
        field,
        reason: format!("`{text}` is not a positive integer"),
    })?;
    if value == 0 || value > max {
        return Err(MapError::BadHeader {
            field,
            reason: format!("{value} is outside 1..={max}"),
        });
    }
    Ok((value as usize, next))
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

    /// Reads a PGM file (`P2` or `P5`); see [`OccupancyMap::from_pgm_bytes`].
    pub fn from_pgm_file(
        path: &std::path::Path,
        resolution: f64,
        origin: Vector2<f64>,
        threshold: f64,
    ) -> Result<Self, MapError> {
        let bytes = std::fs::read(path).map_err(|e| MapError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Self::from_pgm_bytes(&bytes, resolution, origin, threshold)
    }

    /// Parses PGM bytes. A pixel is occupied when its darkness `1 - value / maxval` is above
    /// `threshold` in (0, 1) (ROS `occupied_thresh`, typically 0.65; black = obstacle). The first
    /// image row is the top of the map.
    pub fn from_pgm_bytes(
        data: &[u8],
        resolution: f64,
        origin: Vector2<f64>,
        threshold: f64,
    ) -> Result<Self, MapError> {
        check_frame(resolution, origin)?;
        if !(threshold > 0.0 && threshold < 1.0) {
            return Err(MapError::InvalidThreshold(threshold));
        }
        let (magic, pos) = next_token(data, 0).ok_or(MapError::BadMagic(String::new()))?;
        let binary = match magic {
            b"P5" => true,
            b"P2" => false,
            other => return Err(MapError::BadMagic(String::from_utf8_lossy(other).into())),
        };
        // 2^24 cells per side bounds the allocation of a corrupt header to something sane.
        let (width, pos) = header_number(data, pos, "width", 1 << 24)?;
        let (height, pos) = header_number(data, pos, "height", 1 << 24)?;
        let (maxval, pos) = header_number(data, pos, "maxval", 65535)?;
        let n = width
            .checked_mul(height)
            .filter(|&n| n <= 1 << 28)
            .ok_or(MapError::BadHeader {
                field: "width",
                reason: format!("{width} x {height} cells is too large"),
            })?;
        let mut values = Vec::with_capacity(n);
        if binary {
            // Exactly one whitespace byte separates maxval from the raster.
            let start = pos + 1;
            let bytes_per = if maxval < 256 { 1 } else { 2 };
            let raster = data.get(start..).unwrap_or(&[]);
            let got = raster.len() / bytes_per;
            if got < n {
                return Err(MapError::Truncated { expected: n, got });
            }
            for k in 0..n {
                let v = if bytes_per == 1 {
                    raster[k] as u32
                } else {
                    ((raster[2 * k] as u32) << 8) | raster[2 * k + 1] as u32
                };
                values.push(v);
            }
        } else {
            let mut p = pos;
            for index in 0..n {
                let (tok, next) = next_token(data, p).ok_or(MapError::Truncated {
                    expected: n,
                    got: index,
                })?;
                let text = String::from_utf8_lossy(tok);
                let v: u32 = text.parse().map_err(|_| MapError::BadPixel {
                    index,
                    token: text.clone().into_owned(),
                })?;
                values.push(v);
                p = next;
            }
        }
        let maxval = maxval as u32;
        let mut occupied = vec![false; n];
        for (index, &v) in values.iter().enumerate() {
            if v > maxval {
                return Err(MapError::PixelOutOfRange {
                    index,
                    value: v,
                    maxval,
                });
            }
            let (r, c) = (index / width, index % width);
            let j = height - 1 - r;
            occupied[j * width + c] = 1.0 - v as f64 / maxval as f64 > threshold;
        }
        Self::new(width, height, resolution, origin, occupied)
    }

    /// Parses a text grid: one line per row, top row first, `#` occupied, `.` free. Trailing
    /// `\r` and blank lines are ignored; every row must have the same length.
    pub fn from_text_grid(
        text: &str,
        resolution: f64,
        origin: Vector2<f64>,
    ) -> Result<Self, MapError> {
        check_frame(resolution, origin)?;
        let mut rows: Vec<Vec<bool>> = Vec::new();
        for (ln, raw) in text.lines().enumerate() {
            let line = raw.trim_end_matches(['\r', ' ', '\t']);
            if line.is_empty() {
                continue;
            }
            let mut row = Vec::with_capacity(line.len());
            for (col, ch) in line.chars().enumerate() {
                match ch {
                    '#' => row.push(true),
                    '.' => row.push(false),
                    other => {
                        return Err(MapError::BadCharacter {
                            line: ln + 1,
                            column: col + 1,
                            ch: other,
                        })
                    }
                }
            }
            if let Some(first) = rows.first() {
                if first.len() != row.len() {
                    return Err(MapError::RaggedRow {
                        line: ln + 1,
                        expected: first.len(),
                        got: row.len(),
                    });
                }
            }
            rows.push(row);
        }
        if rows.is_empty() {
            return Err(MapError::EmptyText);
        }
        let (width, height) = (rows[0].len(), rows.len());
        let mut occupied = vec![false; width * height];
        for (r, row) in rows.iter().enumerate() {
            let j = height - 1 - r;
            occupied[j * width..(j + 1) * width].copy_from_slice(row);
        }
        Self::new(width, height, resolution, origin, occupied)
    }

    /// The map as a text grid (top row first), the inverse of [`OccupancyMap::from_text_grid`].
    pub fn to_text_grid(&self) -> String {
        let mut s = String::with_capacity((self.grid.width + 1) * self.grid.height);
        for j in (0..self.grid.height).rev() {
            for i in 0..self.grid.width {
                s.push(if self.occupied[j * self.grid.width + i] {
                    '#'
                } else {
                    '.'
                });
            }
            s.push('\n');
        }
        s
    }

    /// The map as a binary 8-bit PGM (occupied 0, free 255), readable by
    /// [`OccupancyMap::from_pgm_bytes`] with any threshold in (0, 1).
    pub fn to_pgm_bytes(&self) -> Vec<u8> {
        let mut out = format!("P5\n{} {}\n255\n", self.grid.width, self.grid.height).into_bytes();
        for j in (0..self.grid.height).rev() {
            for i in 0..self.grid.width {
                out.push(if self.occupied[j * self.grid.width + i] {
                    0
                } else {
                    255
                });
            }
        }
        out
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

    /// Plain data for plotting (row 0 = lowest y; draw with `origin='lower'`).
    pub fn plot_data(&self) -> MapPlotData {
        MapPlotData {
            width: self.grid.width,
            height: self.grid.height,
            resolution: self.grid.resolution,
            origin: [self.grid.origin.x, self.grid.origin.y],
            occupied: self.occupied.iter().map(|&o| o as u8).collect(),
        }
    }
}

/// What a Python plot of the map needs: an image of `height` rows of `width` cells, row 0 at
/// y = origin.y, cell size `resolution`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MapPlotData {
    pub width: usize,
    pub height: usize,
    pub resolution: f64,
    pub origin: [f64; 2],
    /// Row-major, 1 = occupied.
    pub occupied: Vec<u8>,
}

/// Squared distances to "infinity" stay finite so the lower-envelope arithmetic stays exact.
const FAR: f64 = 1e18;

/// One-dimensional squared-distance transform of Felzenszwalb & Huttenlocher (2012): the lower
/// envelope of the parabolas (q - p)^2 + f(p), O(n). Writes into `out`; `v`, `z` are scratch.
fn edt_1d(f: &[f64], out: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    let mut k = 0usize;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in 1..n {
        let fq = f[q] + (q * q) as f64;
        loop {
            let p = v[k];
            let s = (fq - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64));
            if s <= z[k] && k > 0 {
                k -= 1;
                continue;
            }
            if s <= z[k] {
                // k == 0 and the new parabola dominates everywhere: replace it.
                v[0] = q;
                z[0] = f64::NEG_INFINITY;
                z[1] = f64::INFINITY;
                break;
            }
            k += 1;
            v[k] = q;
            z[k] = s;
            z[k + 1] = f64::INFINITY;
            break;
        }
    }
    k = 0;
    for (q, o) in out.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let d = q as f64 - v[k] as f64;
        *o = d * d + f[v[k]];
    }
}

/// Euclidean distance \[m\] from each cell centre to the nearest occupied cell centre or to the
/// nearest cell centre outside the map (outside counts as occupied).
///
/// Exact two-pass EDT (Felzenszwalb & Huttenlocher, "Distance transforms of sampled functions",
/// 2012): a 1-D squared-distance transform down every column, then along every row, O(cells).
/// [`DistanceField::clearance`] turns it into a guaranteed lower bound on the distance from any
/// world point to the occupied region.
#[derive(Debug, Clone)]
pub struct DistanceField {
    grid: Grid,
    dist: Vec<f64>,
}

impl DistanceField {
    /// Computes the transform of `map`.
    pub fn new(map: &OccupancyMap) -> Self {
        let (w, h) = (map.grid.width, map.grid.height);
        let n_max = w.max(h);
        let mut f = vec![0.0; n_max];
        let mut out = vec![0.0; n_max];
        let mut v = vec![0usize; n_max];
        let mut z = vec![0.0; n_max + 1];
        let mut sq = vec![0.0; w * h];
        for i in 0..w {
            for (j, fj) in f[..h].iter_mut().enumerate() {
                *fj = if map.occupied[j * w + i] { 0.0 } else { FAR };
            }
            edt_1d(&f[..h], &mut out[..h], &mut v, &mut z);
            for (j, &o) in out[..h].iter().enumerate() {
                sq[j * w + i] = o;
            }
        }
        for j in 0..h {
            f[..w].copy_from_slice(&sq[j * w..(j + 1) * w]);
            edt_1d(&f[..w], &mut out[..w], &mut v, &mut z);
            sq[j * w..(j + 1) * w].copy_from_slice(&out[..w]);
        }
        let mut dist = vec![0.0; w * h];
        for j in 0..h {
            for i in 0..w {
                // The nearest outside cell centre is one step past the nearest border.
                let border = (i + 1).min(w - i).min(j + 1).min(h - j) as f64;
                dist[j * w + i] = sq[j * w + i].sqrt().min(border) * map.grid.resolution;
            }
        }
        Self {
            grid: map.grid,
            dist,
        }
    }

    /// Cell size [m/cell], its map's.
    pub fn resolution(&self) -> f64 {
        self.grid.resolution
    }

    /// Centre-to-centre distance of cell (i, j) to the nearest obstacle cell \[m\] (0 if occupied).
    pub fn cell_distance(&self, i: usize, j: usize) -> f64 {
        if i < self.grid.width && j < self.grid.height {
            self.dist[j * self.grid.width + i]
        } else {
            0.0
        }
    }

    /// A lower bound on the distance \[m\] from world point p to the occupied region (cells as
    /// squares, outside the map occupied): d_centre(cell of p) - |p - centre| - res / sqrt(2),
    /// by the triangle inequality and the half-diagonal of an obstacle cell. Negative when p is
    /// in or next to an obstacle; `-resolution` outside the map.
    pub fn clearance(&self, x: f64, y: f64) -> f64 {
        let Some((fx, fy)) = self.grid.coords(x, y) else {
            return -self.grid.resolution;
        };
        let (i, j) = (fx as usize, fy as usize);
        let ox = (fx - i as f64 - 0.5) * self.grid.resolution;
        let oy = (fy - j as f64 - 0.5) * self.grid.resolution;
        self.dist[j * self.grid.width + i]
            - (ox * ox + oy * oy).sqrt()
            - self.grid.resolution * std::f64::consts::FRAC_1_SQRT_2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MAZE_PATH: &str = include_str!("../../maps/maze_path.txt");
    const BENCH_PGM: &[u8] = include_bytes!("../../maps/bench20.pgm");

    fn o() -> Vector2<f64> {
        Vector2::zeros()
    }

    #[test]
    fn text_grid_orientation_and_round_trip() {
        let text = "#..\n...\n..#\n";
        let m = OccupancyMap::from_text_grid(text, 0.5, Vector2::new(1.0, 2.0)).unwrap();
        assert_eq!((m.width(), m.height()), (3, 3));
        // Top-left '#' is the cell with the largest y at the smallest x.
        assert!(m.is_occupied_cell(0, 2));
        assert!(m.is_occupied_cell(2, 0));
        assert!(!m.is_occupied_cell(1, 1));
        assert!(m.is_occupied_world(1.1, 3.4));
        assert!(!m.is_occupied_world(1.6, 2.6));
        // Outside the map is occupied.
        assert!(m.is_occupied_world(0.9, 2.6));
        assert!(m.is_occupied_world(1.6, 3.6));
        assert!(m.is_occupied_world(f64::NAN, 2.6));
        assert_eq!(m.to_text_grid(), text);
        let file = OccupancyMap::from_text_grid(MAZE_PATH, 0.25, o()).unwrap();
        assert_eq!(file.to_text_grid(), MAZE_PATH.replace("\r", ""));
    }

    #[test]
    fn pgm_p5_round_trip_and_p2_parse() {
        let m = OccupancyMap::from_text_grid("#.#.\n....\n.##.\n", 0.1, o()).unwrap();
        let bytes = m.to_pgm_bytes();
        let back = OccupancyMap::from_pgm_bytes(&bytes, 0.1, o(), 0.5).unwrap();
        assert_eq!(back, m);
        // The same image in ASCII with a comment, 16-bit maxval and odd whitespace.
        let p2 = "P2 # a comment\n4 3\n# another\n1000\n0 1000 0 1000\n1000 1000 1000 999\n\
                  1000 10 0 1000\n";
        let a = OccupancyMap::from_pgm_bytes(p2.as_bytes(), 0.1, o(), 0.5).unwrap();
        assert_eq!(a, m);
        // 16-bit binary.
        let mut p5 = b"P5\n2 1\n65535\n".to_vec();
        p5.extend_from_slice(&[0xff, 0xff, 0x00, 0x10]);
        let b = OccupancyMap::from_pgm_bytes(&p5, 1.0, o(), 0.65).unwrap();
        assert_eq!(b.occupancy(), &[false, true]);
        let bench = OccupancyMap::from_pgm_bytes(BENCH_PGM, 0.05, o(), 0.65).unwrap();
        assert_eq!((bench.width(), bench.height()), (400, 400));
        assert!(bench.occupancy().iter().any(|&x| x));
    }

    #[test]
    fn malformed_inputs_name_the_problem() {
        let e = |r: Result<OccupancyMap, MapError>| r.unwrap_err();
        // The error of PGM bytes at 1 m/cell, threshold 0.5.
        let pgm = |bytes: &[u8]| e(OccupancyMap::from_pgm_bytes(bytes, 1.0, o(), 0.5));
        assert!(matches!(
            pgm(b"P6\n1 1\n255\n\0"),
            MapError::BadMagic(m) if m == "P6"
        ));
        assert!(matches!(pgm(b""), MapError::BadMagic(_)));
        assert!(matches!(
            pgm(b"P5\n3 2\n255\n\0\0\0"),
            MapError::Truncated {
                expected: 6,
                got: 3
            }
        ));
        assert!(matches!(
            pgm(b"P2\n2 2\n255\n0 0 0"),
            MapError::Truncated {
                expected: 4,
                got: 3
            }
        ));
        assert!(matches!(
            pgm(b"P2\n0 2\n255\n"),
            MapError::BadHeader { field: "width", .. }
        ));
        assert!(matches!(
            pgm(b"P2\n2 x\n255\n"),
            MapError::BadHeader {
                field: "height",
                ..
            }
        ));
        assert!(matches!(
            pgm(b"P2\n2 2\n"),
            MapError::BadHeader {
                field: "maxval",
                ..
            }
        ));
        assert!(matches!(
            pgm(b"P2\n2 1\n255\n0 256"),
            MapError::PixelOutOfRange { index: 1, .. }
        ));
        assert!(matches!(
            pgm(b"P2\n2 1\n255\n0 -3"),
            MapError::BadPixel { index: 1, .. }
        ));
        assert!(matches!(
            e(OccupancyMap::from_pgm_bytes(
                b"P2\n1 1\n255\n0",
                0.0,
                o(),
                0.5
            )),
            MapError::InvalidResolution(_)
        ));
        assert!(matches!(
            e(OccupancyMap::from_pgm_bytes(
                b"P2\n1 1\n255\n0",
                1.0,
                o(),
                1.0
            )),
            MapError::InvalidThreshold(_)
        ));
        assert!(matches!(
            e(OccupancyMap::from_text_grid("#.\n#x\n", 1.0, o())),
            MapError::BadCharacter {
                line: 2,
                column: 2,
                ch: 'x'
            }
        ));
        assert!(matches!(
            e(OccupancyMap::from_text_grid("#..\n#.\n", 1.0, o())),
            MapError::RaggedRow {
                line: 2,
                expected: 3,
                got: 2
            }
        ));
        assert!(matches!(
            e(OccupancyMap::from_text_grid("\n\n", 1.0, o())),
            MapError::EmptyText
        ));
        assert!(matches!(
            e(OccupancyMap::from_text_grid("#.", -1.0, o())),
            MapError::InvalidResolution(_)
        ));
        assert!(matches!(
            e(OccupancyMap::from_text_grid(
                "#.",
                1.0,
                Vector2::new(f64::NAN, 0.0)
            )),
            MapError::InvalidOrigin(..)
        ));
        assert!(matches!(
            e(OccupancyMap::new(2, 2, 1.0, o(), vec![false; 3])),
            MapError::SizeMismatch { .. }
        ));
        assert!(matches!(
            e(OccupancyMap::from_pgm_file(
                std::path::Path::new("/nonexistent/map.pgm"),
                1.0,
                o(),
                0.5
            )),
            MapError::Io { .. }
        ));
    }

    #[test]
    fn distance_field_matches_brute_force() {
        // Pseudo-random obstacles; compare with the O(n^2) definition, borders included.
        let (w, h) = (23, 17);
        let mut occ = vec![false; w * h];
        let mut s = 12345u64;
        for c in occ.iter_mut() {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            *c = (s >> 60) == 0;
        }
        let m = OccupancyMap::new(w, h, 0.1, o(), occ.clone()).unwrap();
        let df = m.distance_field();
        for j in 0..h as i64 {
            for i in 0..w as i64 {
                let mut best = f64::INFINITY;
                for jj in -1..=h as i64 {
                    for ii in -1..=w as i64 {
                        let outside = ii < 0 || jj < 0 || ii >= w as i64 || jj >= h as i64;
                        if outside || occ[jj as usize * w + ii as usize] {
                            let d = (((ii - i).pow(2) + (jj - j).pow(2)) as f64).sqrt();
                            best = best.min(d);
                        }
                    }
                }
                let got = df.cell_distance(i as usize, j as usize);
                assert!(
                    (got - best * 0.1).abs() < 1e-9,
                    "({i},{j}) {got} vs {}",
                    best * 0.1
                );
            }
        }
    }

    #[test]
    fn clearance_is_a_lower_bound_on_true_distance() {
        // One obstacle cell in a big free map: the true distance to the square is known.
        let mut m = OccupancyMap::free(41, 41, 0.1, o()).unwrap();
        m.add_box(Vector2::new(2.02, 2.02), Vector2::new(2.08, 2.08))
            .unwrap();
        assert!(m.is_occupied_cell(20, 20));
        assert_eq!(m.occupancy().iter().filter(|&&x| x).count(), 1);
        let df = m.distance_field();
        for k in 0..200 {
            let a = k as f64 * 0.1;
            let p = Vector2::new(
                2.05 + 0.9 * a.cos() * (k % 7) as f64 / 6.0,
                2.05 + 0.9 * a.sin(),
            );
            let dx = ((p.x - 2.05).abs() - 0.05).max(0.0);
            let dy = ((p.y - 2.05).abs() - 0.05).max(0.0);
            let truth = (dx * dx + dy * dy).sqrt();
            let c = df.clearance(p.x, p.y);
            assert!(c <= truth + 1e-12, "clearance {c} > true {truth} at {p:?}");
            // Triangle inequality twice plus the half-diagonal: at most 3 half-diagonals loose.
            assert!(
                c >= truth - 1.5 * 0.1 * 2f64.sqrt() - 1e-9,
                "bound too loose at {p:?}"
            );
        }
        assert!(df.clearance(-0.01, 1.0) < 0.0);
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
