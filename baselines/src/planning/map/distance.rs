//! The exact Euclidean distance transform of an occupancy map.

use super::{Grid, OccupancyMap};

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
    use nalgebra::Vector2;

    fn o() -> Vector2<f64> {
        Vector2::zeros()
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
}
