//! The gain rule: a gain set tuned for one known system carried to another, so that the
//! closed loop the tuning shaped stays the same loop when the payload or the vehicles change.
//!
//! The paper treats the payload's mass, yaw inertia and length, the cable lengths and the
//! UAVs' masses as known (sec. III, V). A gain that multiplies a force is tuned for the body
//! that force accelerates: flown with another payload, the same number gives a different
//! acceleration, hence a different closed loop. The rule rescales every such gain by the ratio of
//! the quantity that turns it into an acceleration, so the error dynamics at the acceleration
//! level, and with them the poles the tuning placed, are unchanged. Gains that already act at
//! the acceleration level stay as they are. Going through each group:
//!
//! - **Leader, eqs 42-44.** k1, k2, k3 shape the kinematic controller (eq 44), which knows no
//!   mass. Eqs 42-43 multiply k_v and k_w by m_p and 2 I_zz / L, which the leader's model carries
//!   for the flown payload. The closed loop they give, eta1' = -k_v eta1 - x_e and
//!   eta2' = -k_w eta2 - sin(th_e) / k2 (eqs 55-56), holds whatever the payload: unchanged.
//! - **Follower, eq 49.** k_F1 [N s/m] and k_F2 [N/m] set the longitudinal force F_Fx the
//!   follower's cable puts on the payload, whose speed obeys v' = (F_Lx + F_Fx) / m_p (eq 28).
//!   In the enabled law F_Fx settles near -k_F1 v / 2, a drag the leader's eq 42 does not model,
//!   so the payload's longitudinal error is driven by k_F1 v / (2 m_p). Both scale with m_p.
//! - **Follower, eq 51.** The lean y = l2 sin(th_y) is read off the cable's direction. A lean
//!   error e is a lateral cable force error of k_c e, with k_c = m_p g / (2 l2) the cable's
//!   lateral stiffness (tension over length). The paper sets k_d = m_p g / (2 l2 cos th_yd), that
//!   stiffness itself (13.6 N/m for the simulation payload). So k_d and b_d scale with
//!   m_p g / (2 l2), which keeps the impedance's zero b_d / k_d in place. M_d scales with m_F,
//!   which keeps the ratio m_F / M_d of eq 51. The force the impedance asks per unit of lean,
//!   (m_F / M_d) k_d, is then the same multiple of k_c. The trigger thresholds F_upper and
//!   F_lower (eqs 45-46) stay: they are set against the noise of the follower UKF's force
//!   estimate, which comes from the UAV's own sensors, not from the payload.
//! - **Stack tuning** (`crate::stack::StackTuning`): unchanged. The cable loop's alignment
//!   gains are accelerations of the UAV itself (1/s^2, 1/s). The attitude loop's k_R = J w_n^2
//!   and k_W = 2 zeta w_n J carry the UAV's inertia already. The UKFs' random walks are those
//!   of the UAV's own force and velocity, observed through its own mass and sensors, and UKF 2's
//!   are kinematic.
//!
//! At the tuning point every ratio is x / x = 1 exactly, so the rule gives the tuned numbers bit
//! for bit. `docs/ENVELOPE.md` records what the rule changes in flight, and the alternatives
//! measured for the stack tuning.

use crate::follower_control::FollowerGains;
use crate::gains::GainSet;
use tandemlift_env::{PayloadParams, PlantConfig, QuadParams};

/// The parameters the paper treats as known: payload, cables, UAV masses and gravity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KnownSystem {
    /// Payload mass m_p \[kg\].
    pub payload_mass: f64,
    /// Payload yaw inertia I_zz about its centre [kg m^2].
    pub payload_izz: f64,
    /// Bar length L \[m\].
    pub bar_length: f64,
    /// Leader cable length l1 \[m\].
    pub cable_leader: f64,
    /// Follower cable length l2 \[m\].
    pub cable_follower: f64,
    /// Leader UAV mass m_L \[kg\].
    pub leader_mass: f64,
    /// Follower UAV mass m_F \[kg\].
    pub follower_mass: f64,
    /// Gravitational acceleration g [m/s^2].
    pub gravity: f64,
}

impl KnownSystem {
    /// The known parameters of `payload` carried by `leader` and `follower` under `gravity`.
    pub fn new(
        payload: &PayloadParams,
        leader: &QuadParams,
        follower: &QuadParams,
        gravity: f64,
    ) -> Self {
        Self {
            payload_mass: payload.mass,
            payload_izz: payload.izz,
            bar_length: payload.length,
            cable_leader: payload.cable_leader,
            cable_follower: payload.cable_follower,
            leader_mass: leader.mass,
            follower_mass: follower.mass,
            gravity,
        }
    }

    /// The known parameters of a plant.
    pub fn of_plant(plant: &PlantConfig) -> Self {
        Self::new(
            &plant.payload,
            &plant.leader,
            &plant.follower,
            plant.gravity,
        )
    }

    /// The simulation payload on two RotorS hummingbirds (`PlantConfig::default`): where the
    /// simulation gain sets were tuned.
    pub fn simulation() -> Self {
        Self::of_plant(&PlantConfig {
            payload: PayloadParams::simulation(),
            ..PlantConfig::default()
        })
    }

    /// The experiment payload on the same UAVs: where the experiment gain sets were tuned.
    pub fn experiment() -> Self {
        Self::of_plant(&PlantConfig {
            payload: PayloadParams::experiment(),
            ..PlantConfig::default()
        })
    }

    /// k_c = m_p g / (2 l2): the follower cable's lateral stiffness, the tension that carries
    /// half the payload's weight over the cable's length [N/m].
    pub fn follower_cable_stiffness(&self) -> f64 {
        self.payload_mass * self.gravity / (2.0 * self.cable_follower)
    }
}

/// `set`, tuned for `tuned_for`, carried to `flown` by the rule of the module docs.
pub fn follow(set: &GainSet, tuned_for: &KnownSystem, flown: &KnownSystem) -> GainSet {
    let mass = flown.payload_mass / tuned_for.payload_mass;
    let stiffness = flown.follower_cable_stiffness() / tuned_for.follower_cable_stiffness();
    let uav = flown.follower_mass / tuned_for.follower_mass;
    let f = &set.follower;
    GainSet {
        leader: set.leader,
        follower: FollowerGains {
            k_f1: f.k_f1 * mass,
            k_f2: f.k_f2 * mass,
            k_d: f.k_d * stiffness,
            b_d: f.b_d * stiffness,
            m_d: f.m_d * uav,
            ..*f
        },
        tuning: set.tuning,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gains::GainChoice;

    fn system(edit: impl Fn(&mut PlantConfig)) -> KnownSystem {
        let mut plant = PlantConfig {
            payload: PayloadParams::simulation(),
            ..PlantConfig::default()
        };
        edit(&mut plant);
        KnownSystem::of_plant(&plant)
    }

    #[test]
    fn at_the_tuning_point_it_gives_the_tuned_numbers_bit_for_bit() {
        for choice in [GainChoice::Tuned, GainChoice::Paper] {
            let sim = GainSet::simulation(choice);
            let at = KnownSystem::simulation();
            assert_eq!(follow(&sim, &at, &at), sim);
            let exp = GainSet::experiment(choice);
            let at = KnownSystem::experiment();
            assert_eq!(follow(&exp, &at, &at), exp);
        }
        // Bit for bit, not merely equal: every follower gain keeps its exact bits.
        let tuned = GainSet::simulation(GainChoice::Tuned);
        let at = KnownSystem::simulation();
        let same = follow(&tuned, &at, &at).follower;
        for (a, b) in [
            (same.k_f1, tuned.follower.k_f1),
            (same.k_f2, tuned.follower.k_f2),
            (same.k_d, tuned.follower.k_d),
            (same.b_d, tuned.follower.b_d),
            (same.m_d, tuned.follower.m_d),
        ] {
            assert_eq!(a.to_bits(), b.to_bits());
        }
    }

    #[test]
    fn the_paper_stiffness_is_the_cable_stiffness_of_its_payload() {
        // The paper's k_d 13.6 is m_p g / (2 l2) of the simulation payload (eq 51's note).
        let k_c = KnownSystem::simulation().follower_cable_stiffness();
        assert!((k_c - 13.6).abs() < 0.05, "{k_c}");
    }

    #[test]
    fn force_gains_follow_the_payload_and_acceleration_gains_stay() {
        let tuned = GainSet::simulation(GainChoice::Tuned);
        let at = KnownSystem::simulation();
        let heavy = follow(&tuned, &at, &system(|p| p.payload.mass = 0.8));
        let r = 0.8 / 0.5;
        let f = &tuned.follower;
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
        assert!(close(heavy.follower.k_f1, f.k_f1 * r));
        assert!(close(heavy.follower.k_f2, f.k_f2 * r));
        assert!(close(heavy.follower.k_d, f.k_d * r));
        assert!(close(heavy.follower.b_d, f.b_d * r));
        assert_eq!(heavy.follower.m_d, f.m_d);
        assert_eq!(
            (heavy.follower.f_upper, heavy.follower.f_lower),
            (f.f_upper, f.f_lower)
        );
        assert_eq!((heavy.leader, heavy.tuning), (tuned.leader, tuned.tuning));

        // A longer follower cable softens the cable: the impedance follows, eq 49 does not.
        let long = follow(&tuned, &at, &system(|p| p.payload.cable_follower = 0.24));
        assert!(close(long.follower.k_d, f.k_d * 0.18 / 0.24));
        assert!(close(long.follower.b_d, f.b_d * 0.18 / 0.24));
        assert_eq!((long.follower.k_f1, long.follower.k_f2), (f.k_f1, f.k_f2));

        // A heavier follower UAV: M_d keeps m_F / M_d of eq 51.
        let uav = follow(&tuned, &at, &system(|p| p.follower.mass = 0.85));
        assert!(close(uav.follower.m_d, f.m_d * 0.85 / 0.68));

        // What the leader's laws carry in their own model changes nothing here.
        let other = system(|p| {
            p.payload.izz = 0.11;
            p.payload.length = 1.2;
            p.payload.cable_leader = 0.22;
            p.leader.mass = 0.8;
        });
        assert_eq!(follow(&tuned, &at, &other), tuned);
    }

    #[test]
    fn carried_gains_stay_valid_across_the_random_ranges() {
        let tuned = GainSet::simulation(GainChoice::Tuned);
        let at = KnownSystem::simulation();
        for mass in [0.2, 0.4, 0.6, 1.0] {
            for cable in [0.12, 0.15, 0.22, 0.3] {
                let s = system(|p| {
                    p.payload.mass = mass;
                    p.payload.cable_follower = cable;
                });
                follow(&tuned, &at, &s).follower.validate().unwrap();
            }
        }
    }
}
