//! The map file formats: PGM (`P2` ASCII and `P5` binary, 8 or 16 bit, `#` comments in the
//! header), where a pixel is occupied when its darkness `1 - value / maxval` exceeds a threshold;
//! and a plain text grid, `#` occupied and `.` free, one line per row. In both the first row is
//! the top of the map (the conventions of [`super`]). PNG is not read: decoding it needs an
//! inflate implementation the crate's dependencies do not provide; convert with
//! `convert map.png map.pgm`.

use super::{check_frame, MapError, OccupancyMap};
use nalgebra::Vector2;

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
        reason: "not a positive integer".into(),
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
}

#[cfg(test)]
mod tests {
    use super::*;

    const MAZE_PATH: &str = include_str!("../../../maps/maze_path.txt");
    const BENCH_PGM: &[u8] = include_bytes!("../../../maps/bench20.pgm");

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
}
