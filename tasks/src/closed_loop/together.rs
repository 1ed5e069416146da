//! Several closed loops flown to their ends together, their plants in one shared Rapier world
//! ([`tandemlift_env::shared_world`]): Rapier's fixed cost of a step is paid once for all of them.
//! Each run is the bits of the same run flown alone ([`ClosedLoop::step_period`] until
//! [`ClosedLoop::done`]); a run whose plant cannot share the world flies its own.

use super::{ClosedLoop, UavOverride};
use tandemlift_baselines::stack::ForceOverride;
use tandemlift_env::shared_world::{SharedWorld, Slot};

/// Flies every run of `runs` until it is done, each outer period with the same overrides
/// (`ForceOverride::None` for both: the baseline), as `while !run.done() { run.step_period(..) }`
/// does for one. One engine step of the shared world per physics step; a run that is done leaves
/// the world.
pub fn fly_to_end(runs: &mut [ClosedLoop], leader: ForceOverride, follower: ForceOverride) {
    let mut world = SharedWorld::new(runs.len());
    for (k, run) in runs.iter_mut().enumerate() {
        run.move_plant_into(&mut world, Slot(k));
    }
    let mut flying = vec![true; runs.len()];
    world.fly(
        runs,
        &mut flying,
        |run, k, world| loop {
            if run.begin_physics(Some(world)) {
                return true;
            }
            if run.done() {
                world.park(Slot(k));
                return false;
            }
            run.begin_period(UavOverride::force(leader), UavOverride::force(follower));
        },
        |run, world| run.finish_physics(Some(world)),
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenarios;

    /// Runs flown together are the runs flown alone, bit for bit: different seeds, and a run
    /// with other payload parameters and cables sharing the world.
    #[test]
    fn runs_flown_together_are_the_runs_flown_alone() {
        let mut spec = scenarios::by_name("S").unwrap();
        spec.max_duration = Some(0.6);
        let mut heavy = spec.clone();
        heavy.world.plant.payload.mass *= 1.3;
        heavy.world.plant.payload.cable_leader += 0.05;
        let specs = [&spec, &spec, &heavy];
        let build = || -> Vec<ClosedLoop> {
            specs
                .iter()
                .enumerate()
                .map(|(k, s)| ClosedLoop::new(s, 10 + k as u64).unwrap())
                .collect()
        };
        let mut together = build();
        fly_to_end(&mut together, ForceOverride::None, ForceOverride::None);
        for (k, mut alone) in build().into_iter().enumerate() {
            while !alone.done() {
                alone
                    .step_period(ForceOverride::None, ForceOverride::None)
                    .unwrap();
            }
            let run = &together[k];
            assert!(run.sim().plant().shares_world(), "run {k} shared the world");
            assert_eq!(run.truth(), alone.truth(), "run {k}");
            assert_eq!(run.trace().rows.len(), alone.trace().rows.len());
            for (a, b) in run.trace().rows.iter().zip(&alone.trace().rows) {
                assert_eq!(a.values(), b.values(), "run {k}");
            }
            assert_eq!(
                serde_json::to_string(&run.metrics()).unwrap(),
                serde_json::to_string(&alone.metrics()).unwrap()
            );
        }
        assert_ne!(together[0].truth(), together[1].truth(), "other seeds");
    }
}
