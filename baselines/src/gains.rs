//! The baseline's gain sets: the paper's own, and the same laws re-tuned for this plant.
//!
//! The paper gives its gains (sec. VI) for its own simulator, whose UAV model it does not name;
//! it gives none for the cable-force loop and the attitude loop, which any realisation of eq 53
//! needs. On TandemLift's plant (RotorS hummingbird, Rapier cables) the paper's gains fly but
//! keep the bar in a ~1.6 Hz yaw limit cycle: the ablation with ground-truth estimates
//! (`ClosedLoop::use_true_estimates`) removes it, so it comes from the lag of the UKFs' force
//! estimates inside the fast k_w = 11 yaw loop, not from the control laws themselves.
//!
//! [`GainChoice::Tuned`] keeps every law of the paper and changes only numbers. They come from a
//! random search (`scripts/gain_search.py`, every pass listed in `docs/GAIN_SEARCH.md`). The
//! search covers the ten payload-level gains, three loop gains and seven UKF tuning numbers the
//! paper leaves open. It is scored against the paper's figures on `figure8`, `noise3` and
//! `noise1`, seeds 0-2, and every kept candidate was checked on held-out seeds 3-7 of every
//! scenario.
//!
//! `Tuned` is the default; the gain rule ([`crate::gain_rule`]) carries its numbers from the
//! payload they were searched for to the one flown, and at that payload they are these numbers
//! exactly. [`GainChoice::TunedFixed`] flies the same numbers whatever the payload, and
//! [`GainChoice::Paper`] the published ones (`tandemlift run figure8 --gains paper`), both for
//! comparison.
//!
//! What the search found:
//! - a slightly slower yaw-rate loop (k_w 9.2 against 11) and a much stiffer speed loop (k_v 19
//!   against 5);
//! - a kinematic controller (eq 44) that leans on the lateral error (k2 3.2 against 1) rather than
//!   on x_e (k1 0.51 against 3);
//! - a follower whose impedance is stiffer and heavier with less damping (k_d 31, M_d 5.2,
//!   b_d 0.42), which holds the bar's sideslip;
//! - UKF force random walks near the paper-set defaults.

use crate::error::BaselineError;
use crate::follower_control::FollowerGains;
use crate::leader_control::LeaderGains;
use crate::stack::{AttitudeGains, CableLoopGains, StackTuning, UkfTuning};

/// Which numbers the baseline flies with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GainChoice {
    /// The paper's gains re-tuned for this plant, carried by the gain rule
    /// ([`crate::gain_rule`]) to the payload and vehicles flown (the default).
    #[default]
    Tuned,
    /// The same tuned numbers whatever the payload (the gain rule's tuning point everywhere), for
    /// comparison with the rule.
    TunedFixed,
    /// The paper's published gains, with the cable loop hand-tuned for them; fixed, as published.
    Paper,
}

impl GainChoice {
    /// Every name [`GainChoice::parse`] accepts.
    pub const NAMES: [&'static str; 3] = ["tuned", "tuned_fixed", "paper"];

    pub fn parse(name: &str) -> Result<Self, BaselineError> {
        match name {
            "tuned" => Ok(Self::Tuned),
            "tuned_fixed" => Ok(Self::TunedFixed),
            "paper" => Ok(Self::Paper),
            other => Err(BaselineError::Invalid {
                field: "gains".into(),
                reason: format!(
                    "unknown gain set `{other}` (known: {})",
                    Self::NAMES.join(", ")
                ),
            }),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Tuned => "tuned",
            Self::TunedFixed => "tuned_fixed",
            Self::Paper => "paper",
        }
    }

    /// Whether the set follows the flown system by the gain rule (only `tuned` does).
    pub fn follows_system(self) -> bool {
        self == Self::Tuned
    }
}

/// One complete set: the leader's eqs 42-44, the follower's eqs 45-51 and the stacks' tuning
/// (cable loop, attitude loop, UKFs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainSet {
    pub leader: LeaderGains,
    pub follower: FollowerGains,
    pub tuning: StackTuning,
}

impl GainSet {
    /// Gains for the simulation payload (`figure8`, `switch`, `noise1`-`noise3`, planning, and
    /// the RL env's `random` scenario).
    pub fn simulation(choice: GainChoice) -> Self {
        let paper = Self {
            leader: LeaderGains::simulation(),
            follower: FollowerGains::simulation(),
            tuning: StackTuning::default(),
        };
        match choice {
            GainChoice::Paper => paper,
            GainChoice::Tuned | GainChoice::TunedFixed => Self {
                leader: LeaderGains {
                    k1: 0.514,
                    k2: 3.202,
                    k3: 0.89,
                    k_v: 19.035,
                    k_w: 9.224,
                },
                follower: FollowerGains {
                    k_f1: 2.793,
                    k_f2: 1.886,
                    k_d: 31.21,
                    b_d: 0.42,
                    m_d: 5.238,
                    ..paper.follower
                },
                tuning: StackTuning {
                    cable_loop: CableLoopGains {
                        align_kp: 4.337,
                        align_kd: 12.339,
                        ff_follower_tau: 2.092,
                        ..paper.tuning.cable_loop
                    },
                    attitude: AttitudeGains {
                        wn: 18.091,
                        ..paper.tuning.attitude
                    },
                    ukf: UkfTuning {
                        force_process: 0.231,
                        uav_velocity_process: 0.077,
                        p1_position_process: 0.012,
                        p1_velocity_process: 0.049,
                        p1_accel_process: 0.385,
                        p1_rate_tau: 0.03,
                        ..paper.tuning.ukf
                    },
                },
            },
        }
    }

    /// Gains for the experiment payload (`S`, `U`). `Tuned` comes from the `--experiment` passes
    /// of `docs/GAIN_SEARCH.md`, scored on x_e and y_e against the paper's flights; it keeps the
    /// default UKF tuning.
    pub fn experiment(choice: GainChoice) -> Self {
        let paper = Self {
            leader: LeaderGains::experiment(),
            follower: FollowerGains::experiment(),
            tuning: StackTuning::default(),
        };
        match choice {
            GainChoice::Paper => paper,
            GainChoice::Tuned | GainChoice::TunedFixed => Self {
                leader: LeaderGains {
                    k1: 0.80,
                    k2: 0.364,
                    k3: 0.434,
                    k_v: 8.93,
                    k_w: 9.51,
                },
                follower: FollowerGains {
                    k_f1: 0.036,
                    k_f2: 1.85,
                    k_d: 30.56,
                    b_d: 2.75,
                    m_d: 2.96,
                    ..paper.follower
                },
                tuning: StackTuning {
                    cable_loop: CableLoopGains {
                        align_kp: 12.39,
                        align_kd: 39.24,
                        ..paper.tuning.cable_loop
                    },
                    attitude: AttitudeGains {
                        wn: 13.05,
                        ..paper.tuning.attitude
                    },
                    ukf: paper.tuning.ukf,
                },
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_set_validates_and_names_round_trip() {
        for name in GainChoice::NAMES {
            let choice = GainChoice::parse(name).unwrap();
            assert_eq!(choice.name(), name);
            for set in [GainSet::simulation(choice), GainSet::experiment(choice)] {
                set.follower.validate().unwrap();
                assert!(set.leader.k_w > 0.0 && set.tuning.attitude.wn > 0.0);
            }
        }
        let e = GainChoice::parse("fast").unwrap_err().to_string();
        assert!(e.contains("fast") && e.contains("tuned"), "{e}");
    }

    #[test]
    fn the_paper_set_is_the_published_one() {
        let p = GainSet::simulation(GainChoice::Paper);
        assert_eq!(
            (p.leader.k_w, p.follower.k_d, p.follower.m_d),
            (11.0, 13.6, 1.5)
        );
    }
}
