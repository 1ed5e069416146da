//! The World's link in the closed loop: what each side sends and when it reads what arrived.
//!
//! Each outer period `k` runs: the leader reads what reached it (sent by the follower up to
//! period `k - delay`), its outer step, its message; then the follower reads what reached it
//! (sent by the leader up to period `k - delay`, so with no latency the leader's message of this
//! very period), its outer step, its message. A message of the follower with zero latency
//! reaches the leader in the next period, the first in which the leader runs after it.
//!
//! With the link off (the paper's case) nothing here is built and no stack is told anything.

use tandemlift_baselines::stack::{FollowerTelemetry, LeaderTelemetry};
use tandemlift_env::link::{Link, LinkMessage, LinkRecord};
use tandemlift_env::UavId;

/// The numbers of the leader's message, in order: its reference for c2 at the period (position,
/// velocity, acceleration, heading) and its payload estimate (c1's position and velocity, the
/// bar's yaw and yaw rate), world frame, SI units.
pub const LEADER_MESSAGE: [&str; 15] = [
    "ref_x",
    "ref_y",
    "ref_vx",
    "ref_vy",
    "ref_ax",
    "ref_ay",
    "ref_theta",
    "c1_x",
    "c1_y",
    "c1_z",
    "c1_vx",
    "c1_vy",
    "c1_vz",
    "theta",
    "omega",
];

/// The numbers of the follower's message, in order: its estimate of its own UAV (position,
/// velocity, and the force its cable pulls it with), world frame, SI units.
pub const FOLLOWER_MESSAGE: [&str; 9] = [
    "x", "y", "z", "vx", "vy", "vz", "force_x", "force_y", "force_z",
];

/// The leader's message of this period, once it has a payload estimate (None before).
pub fn leader_message(t: &LeaderTelemetry) -> Option<Vec<f64>> {
    let pe = t.payload.as_ref()?;
    let r = &t.reference;
    Some(vec![
        r.p.x, r.p.y, r.v.x, r.v.y, r.a.x, r.a.y, r.theta, pe.p_c1.x, pe.p_c1.y, pe.p_c1.z,
        pe.v_c1.x, pe.v_c1.y, pe.v_c1.z, pe.theta, pe.omega,
    ])
}

/// The follower's message of this period, once it has an estimate of its UAV (None before).
pub fn follower_message(t: &FollowerTelemetry) -> Option<Vec<f64>> {
    let own = t.own.as_ref()?;
    let mut v = Vec::with_capacity(FOLLOWER_MESSAGE.len());
    for w in [own.position, own.velocity, own.force] {
        v.extend_from_slice(w.as_slice());
    }
    Some(v)
}

/// The link of a run and the newest message each side has received.
#[derive(Debug, Clone)]
pub struct LinkState {
    link: Link,
    inbox: [Option<LinkMessage>; 2],
}

fn slot(uav: UavId) -> usize {
    match uav {
        UavId::Leader => 0,
        UavId::Follower => 1,
    }
}

impl LinkState {
    pub fn new(link: Link) -> Self {
        Self {
            link,
            inbox: [None, None],
        }
    }

    /// `uav` reads what reached it by period `period`; it keeps the newest message it has had.
    pub fn receive(&mut self, uav: UavId, period: u64) {
        if let Some(m) = self.link.deliver(uav, period) {
            self.inbox[slot(uav)] = Some(m);
        }
    }

    /// `uav` sends `values` in period `period` (if it is a sending period and it has any).
    pub fn send(&mut self, uav: UavId, period: u64, values: Option<Vec<f64>>) {
        if let Some(values) = values {
            self.link.send(uav, period, values);
        }
    }

    /// The newest message `uav` has received.
    pub fn inbox(&self, uav: UavId) -> Option<&LinkMessage> {
        self.inbox[slot(uav)].as_ref()
    }

    /// Every message sent so far and what became of it.
    pub fn log(&self) -> &[LinkRecord] {
        self.link.log()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closed_loop::ClosedLoop;
    use crate::scenarios::by_name;
    use tandemlift_baselines::stack::ForceOverride;
    use tandemlift_env::link::LinkConfig;

    /// figure8 for `periods` outer periods with `link`, seed 3.
    fn fly(link: LinkConfig, periods: usize) -> ClosedLoop {
        let mut task = by_name("figure8").unwrap();
        task.world.link = link;
        let mut run = ClosedLoop::new(&task, 3).unwrap();
        for _ in 0..periods {
            run.step_period(ForceOverride::None, ForceOverride::None)
                .unwrap();
        }
        run
    }

    fn on(latency: f64, drop_probability: f64) -> LinkConfig {
        LinkConfig {
            enabled: true,
            latency,
            drop_probability,
            ..LinkConfig::default()
        }
    }

    #[test]
    fn off_there_is_no_link_and_on_nobody_listening_the_flight_is_the_same() {
        let silent = fly(LinkConfig::default(), 150);
        assert!(silent.link().is_none());
        let talking = fly(on(0.05, 0.2), 150);
        assert_eq!(silent.truth(), talking.truth());
        assert_eq!(silent.trace().rows, talking.trace().rows);
    }

    #[test]
    fn each_side_reads_the_other_latency_periods_late() {
        let run = fly(on(0.05, 0.0), 100);
        let link = run.link().unwrap();
        let last = 99;
        let to_follower = link.inbox(UavId::Follower).unwrap();
        assert_eq!(
            (to_follower.from, to_follower.sent_period),
            (UavId::Leader, last - 5)
        );
        assert_eq!(to_follower.values.len(), LEADER_MESSAGE.len());
        let to_leader = link.inbox(UavId::Leader).unwrap();
        assert_eq!(
            (to_leader.from, to_leader.sent_period),
            (UavId::Follower, last - 5)
        );
        assert_eq!(to_leader.values.len(), FOLLOWER_MESSAGE.len());
        for r in link.log() {
            if let Some(d) = r.delivered_period {
                assert_eq!(d, r.sent_period + 5, "{r:?}");
            }
        }
        // Without latency the follower reads the leader's message of the same period.
        let run = fly(on(0.0, 0.0), 10);
        let m = run.link().unwrap().inbox(UavId::Follower).unwrap();
        assert_eq!(m.sent_period, 9);
        assert_eq!(
            run.link()
                .unwrap()
                .inbox(UavId::Leader)
                .unwrap()
                .sent_period,
            8
        );
    }

    #[test]
    fn the_same_seed_loses_the_same_messages() {
        let log = |run: &ClosedLoop| run.link().unwrap().log().to_vec();
        let a = log(&fly(on(0.02, 0.5), 120));
        assert_eq!(a, log(&fly(on(0.02, 0.5), 120)));
        let lost = a.iter().filter(|r| r.delivered_period.is_none()).count();
        assert!((60..=180).contains(&lost), "{lost} of {}", a.len());
    }
}
