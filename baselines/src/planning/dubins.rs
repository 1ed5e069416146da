//! Dubins curves (Dubins 1957; formulas of Shkel & Lumelsky 2001): the shortest forward-only
//! paths of bounded curvature, hybrid A*'s analytic expansion and its non-holonomic heuristic.

use super::Pose;
use std::f64::consts::{PI, TAU};

pub(crate) fn wrap_2pi(a: f64) -> f64 {
    let r = a.rem_euclid(TAU);
    if r >= TAU {
        0.0
    } else {
        r
    }
}

pub(crate) fn angle_diff(a: f64, b: f64) -> f64 {
    let d = wrap_2pi(a - b);
    if d > PI {
        d - TAU
    } else {
        d
    }
}

/// The pose reached from `p` after arc length `s` at curvature `kappa` (exact unicycle flow).
pub fn arc(p: &Pose, kappa: f64, s: f64) -> Pose {
    let th = p.theta + kappa * s;
    if (kappa * s).abs() < 1e-9 {
        // Second-order expansion avoids 0/0 on (nearly) straight arcs.
        let mid = p.theta + 0.5 * kappa * s;
        return Pose::new(p.x + s * mid.cos(), p.y + s * mid.sin(), th);
    }
    Pose::new(
        p.x + (th.sin() - p.theta.sin()) / kappa,
        p.y - (th.cos() - p.theta.cos()) / kappa,
        th,
    )
}

/// The six Dubins words (Dubins 1957; formulas of Shkel & Lumelsky 2001).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DubinsWord {
    Lsl,
    Rsr,
    Lsr,
    Rsl,
    Rlr,
    Lrl,
}

impl DubinsWord {
    /// All six.
    pub const ALL: [DubinsWord; 6] = [
        DubinsWord::Lsl,
        DubinsWord::Rsr,
        DubinsWord::Lsr,
        DubinsWord::Rsl,
        DubinsWord::Rlr,
        DubinsWord::Lrl,
    ];

    /// Curvature sign of each of the three segments: +1 left, -1 right, 0 straight.
    pub fn signs(self) -> [f64; 3] {
        match self {
            DubinsWord::Lsl => [1.0, 0.0, 1.0],
            DubinsWord::Rsr => [-1.0, 0.0, -1.0],
            DubinsWord::Lsr => [1.0, 0.0, -1.0],
            DubinsWord::Rsl => [-1.0, 0.0, 1.0],
            DubinsWord::Rlr => [-1.0, 1.0, -1.0],
            DubinsWord::Lrl => [1.0, -1.0, 1.0],
        }
    }
}

/// A forward-only Dubins path: three segments of `lengths` \[m\] with turning radius `radius`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DubinsPath {
    pub start: Pose,
    pub radius: f64,
    pub word: DubinsWord,
    pub lengths: [f64; 3],
}

impl DubinsPath {
    /// Total length \[m\].
    pub fn length(&self) -> f64 {
        self.lengths.iter().sum()
    }

    /// The pose at arc length `s` from the start, clamped to [0, length].
    pub fn sample(&self, s: f64) -> Pose {
        let mut p = self.start;
        let mut rest = s.clamp(0.0, self.length());
        for (len, sign) in self.lengths.iter().zip(self.word.signs()) {
            let l = rest.min(*len);
            p = arc(&p, sign / self.radius, l);
            rest -= l;
            if rest <= 0.0 {
                break;
            }
        }
        p
    }
}

/// Tolerance on the existence tests of the Dubins words: tangent configurations (a zero straight
/// segment) sit exactly on the boundary and rounding must not reject them.
const ROUNDING: f64 = 1e-10;

/// Normalised (radius-1) segment lengths of `word` for the canonical problem: start at the origin
/// heading alpha, goal at (d, 0) heading beta. None if the word does not exist.
fn dubins_word(word: DubinsWord, alpha: f64, beta: f64, d: f64) -> Option<[f64; 3]> {
    let (sa, ca, sb, cb) = (alpha.sin(), alpha.cos(), beta.sin(), beta.cos());
    let cab = (alpha - beta).cos();
    match word {
        DubinsWord::Lsl => {
            let p = straight(2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb))?;
            let tmp = (cb - ca).atan2(d + sa - sb);
            Some([wrap_2pi(tmp - alpha), p, wrap_2pi(beta - tmp)])
        }
        DubinsWord::Rsr => {
            let p = straight(2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa))?;
            let tmp = (ca - cb).atan2(d - sa + sb);
            Some([wrap_2pi(alpha - tmp), p, wrap_2pi(tmp - beta)])
        }
        DubinsWord::Lsr => {
            let p = straight(-2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb))?;
            let tmp = (-ca - cb).atan2(d + sa + sb) - (-2.0f64).atan2(p);
            Some([wrap_2pi(tmp - alpha), p, wrap_2pi(tmp - beta)])
        }
        DubinsWord::Rsl => {
            let p = straight(-2.0 + d * d + 2.0 * cab - 2.0 * d * (sa + sb))?;
            let tmp = (ca + cb).atan2(d - sa - sb) - 2.0f64.atan2(p);
            Some([wrap_2pi(alpha - tmp), p, wrap_2pi(beta - tmp)])
        }
        DubinsWord::Rlr => {
            let p = middle_arc((6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0)?;
            let t = wrap_2pi(alpha - (ca - cb).atan2(d - sa + sb) + p / 2.0);
            Some([t, p, wrap_2pi(alpha - beta - t + p)])
        }
        DubinsWord::Lrl => {
            let p = middle_arc((6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0)?;
            let t = wrap_2pi(-alpha - (ca - cb).atan2(d + sa - sb) + p / 2.0);
            Some([t, p, wrap_2pi(beta - alpha - t + p)])
        }
    }
}

/// The straight segment of a CSC word from its squared length `p2`; None where `p2` is negative
/// beyond rounding (the word does not exist).
fn straight(p2: f64) -> Option<f64> {
    if p2 < -ROUNDING {
        None
    } else {
        Some(p2.max(0.0).sqrt())
    }
}

/// The middle arc of a CCC word from its cosine `c`; None where |c| exceeds 1 beyond rounding.
fn middle_arc(c: f64) -> Option<f64> {
    if c.abs() > 1.0 + ROUNDING {
        None
    } else {
        Some(wrap_2pi(TAU - c.clamp(-1.0, 1.0).acos()))
    }
}

/// Every existing Dubins word from `start` to `goal` with turning radius `radius`.
pub fn dubins_all(start: &Pose, goal: &Pose, radius: f64) -> Vec<DubinsPath> {
    let (dx, dy) = (goal.x - start.x, goal.y - start.y);
    let d = (dx * dx + dy * dy).sqrt() / radius;
    let phi = if d > 0.0 { dy.atan2(dx) } else { 0.0 };
    let alpha = wrap_2pi(start.theta - phi);
    let beta = wrap_2pi(goal.theta - phi);
    DubinsWord::ALL
        .iter()
        .filter_map(|&word| {
            dubins_word(word, alpha, beta, d).map(|n| DubinsPath {
                start: *start,
                radius,
                word,
                lengths: [n[0] * radius, n[1] * radius, n[2] * radius],
            })
        })
        .collect()
}

/// The shortest forward-only path of bounded curvature 1 / `radius` from `start` to `goal`
/// (Dubins 1957): the shortest of the six words. None only for invalid input (NaN, radius <= 0).
pub fn dubins_shortest(start: &Pose, goal: &Pose, radius: f64) -> Option<DubinsPath> {
    if !(radius.is_finite() && radius > 0.0) {
        return None;
    }
    dubins_all(start, goal, radius)
        .into_iter()
        .filter(|p| p.length().is_finite())
        .min_by(|a, b| a.length().total_cmp(&b.length()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dubins_known_lengths() {
        let r = 1.5;
        let o = Pose::new(0.0, 0.0, 0.0);
        let straight = dubins_shortest(&o, &Pose::new(5.0, 0.0, 0.0), r).unwrap();
        assert!((straight.length() - 5.0).abs() < 1e-9);
        let u_left = dubins_shortest(&o, &Pose::new(0.0, 2.0 * r, PI), r).unwrap();
        assert!((u_left.length() - PI * r).abs() < 1e-9);
        let u_right = dubins_shortest(&o, &Pose::new(0.0, -2.0 * r, PI), r).unwrap();
        assert!((u_right.length() - PI * r).abs() < 1e-9);
        let quarter = dubins_shortest(&o, &Pose::new(r, r, PI / 2.0), r).unwrap();
        assert!((quarter.length() - PI * r / 2.0).abs() < 1e-9);
        // Straight then a left U-turn: D + pi R.
        let su = dubins_shortest(&o, &Pose::new(4.0, 2.0 * r, PI), r).unwrap();
        assert!(
            (su.length() - (4.0 + PI * r)).abs() < 1e-9,
            "{}",
            su.length()
        );
        // A sideways shift by 2R needs at least two quarter circles' worth of turning.
        let side = dubins_shortest(&o, &Pose::new(0.0, 4.0 * r, 0.0), r).unwrap();
        assert!(side.length() >= 4.0 * r);
        assert!(dubins_shortest(&o, &o, 0.0).is_none());
    }

    #[test]
    fn every_dubins_word_ends_at_the_goal() {
        let mut s = 7u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut words = [0usize; 6];
        for _ in 0..500 {
            let a = Pose::new(10.0 * rnd() - 5.0, 10.0 * rnd() - 5.0, TAU * rnd());
            let b = Pose::new(10.0 * rnd() - 5.0, 10.0 * rnd() - 5.0, TAU * rnd());
            let r = 0.3 + 2.0 * rnd();
            let all = dubins_all(&a, &b, r);
            assert!(!all.is_empty());
            for p in &all {
                let e = p.sample(p.length());
                assert!(
                    (e.x - b.x).hypot(e.y - b.y) < 1e-7
                        && angle_diff(e.theta, b.theta).abs() < 1e-7,
                    "{:?} misses the goal: {e:?} vs {b:?}",
                    p.word
                );
                words[DubinsWord::ALL.iter().position(|w| *w == p.word).unwrap()] += 1;
            }
            let best = dubins_shortest(&a, &b, r).unwrap();
            assert!(best.length() >= (a.x - b.x).hypot(a.y - b.y) - 1e-9);
        }
        assert!(
            words.iter().all(|&n| n > 0),
            "some word never occurred: {words:?}"
        );
    }
}
