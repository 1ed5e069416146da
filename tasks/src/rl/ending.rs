//! Why an episode ended, as a number any learning library can put in a tensor: [`EndReason`]
//! and its table [`END_REASONS`] (code, name, outcome, meaning), the one place the codes are
//! defined. The Python package reads the table through `_core.end_reasons()`; the info column
//! `end_reason` holds the code at every step (0 while the episode runs), and the closed loop's
//! own message (with the time and the quantities) stays available beside it as text.

use crate::closed_loop::FailureKind;

/// Why an episode ended; `Running` while it goes on. The discriminant is the code in `info`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum EndReason {
    /// The episode goes on.
    #[default]
    Running = 0,
    /// Truncated: the scenario's reference ended.
    EndOfScenario = 1,
    /// Truncated: `max_episode_seconds` of simulated time.
    TimeLimit = 2,
    /// Terminated: a body reached the ground.
    Crash = 3,
    /// Terminated: a quantity of the true state became non-finite.
    NonFinite = 4,
    /// Terminated: c2 too far from its reference.
    TrackingError = 5,
    /// Terminated: a UAV's thrust axis tilted past the limit.
    Tilt = 6,
    /// Terminated: a cable slack for longer than the limit.
    SlackCable = 7,
    /// Terminated: a UAV or the payload hit an obstacle (planning scenarios).
    Collision = 8,
    /// Terminated: the leader could not replan around an obstacle (planning scenarios).
    ReplanFailed = 9,
    /// Terminated: a stack's estimator or controller hit a numerical error.
    StackError = 10,
}

/// One row of [`END_REASONS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EndReasonInfo {
    pub reason: EndReason,
    /// A short identifier (`"time_limit"`).
    pub name: &'static str,
    /// `"running"`, `"truncated"` or `"terminated"`.
    pub outcome: &'static str,
    /// What it means, in a sentence.
    pub meaning: &'static str,
}

/// Every end reason in code order: `END_REASONS[code].reason as u8 == code`.
pub const END_REASONS: [EndReasonInfo; 11] = {
    use EndReason as R;
    const fn row(
        reason: EndReason,
        name: &'static str,
        outcome: &'static str,
        meaning: &'static str,
    ) -> EndReasonInfo {
        EndReasonInfo {
            reason,
            name,
            outcome,
            meaning,
        }
    }
    [
        row(R::Running, "running", "running", "the episode goes on"),
        row(
            R::EndOfScenario,
            "end_of_scenario",
            "truncated",
            "the scenario's reference ended",
        ),
        row(
            R::TimeLimit,
            "time_limit",
            "truncated",
            "max_episode_seconds of simulated time",
        ),
        row(R::Crash, "crash", "terminated", "a body reached the ground"),
        row(
            R::NonFinite,
            "non_finite",
            "terminated",
            "a quantity of the true state became non-finite",
        ),
        row(
            R::TrackingError,
            "tracking_error",
            "terminated",
            "c2 went farther from its reference than the limit (5 m by default)",
        ),
        row(
            R::Tilt,
            "tilt",
            "terminated",
            "a UAV's thrust axis tilted past the limit (60 deg by default)",
        ),
        row(
            R::SlackCable,
            "slack_cable",
            "terminated",
            "a cable stayed slack longer than the limit (0.5 s by default)",
        ),
        row(
            R::Collision,
            "collision",
            "terminated",
            "a UAV or the payload hit an obstacle or left the map",
        ),
        row(
            R::ReplanFailed,
            "replan_failed",
            "terminated",
            "the leader could not replan around an obstacle",
        ),
        row(
            R::StackError,
            "stack_error",
            "terminated",
            "a stack's estimator or controller hit a numerical error",
        ),
    ]
};

impl EndReason {
    /// The code in `info`.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// This reason's row of [`END_REASONS`].
    pub fn info(self) -> &'static EndReasonInfo {
        &END_REASONS[self as usize]
    }

    /// The code of a failure of the closed loop, by its kind: each kind has its own code.
    pub fn of_failure(kind: FailureKind) -> Self {
        match kind {
            FailureKind::Crash => EndReason::Crash,
            FailureKind::NonFinite => EndReason::NonFinite,
            FailureKind::TrackingError => EndReason::TrackingError,
            FailureKind::Tilt => EndReason::Tilt,
            FailureKind::SlackCable => EndReason::SlackCable,
            FailureKind::Collision => EndReason::Collision,
            FailureKind::ReplanFailed => EndReason::ReplanFailed,
            FailureKind::StackError => EndReason::StackError,
        }
    }
}

/// How an agent step ended.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Ending {
    pub terminated: bool,
    pub truncated: bool,
    /// Why, as a code ([`EndReason::Running`] while the episode goes on).
    pub code: EndReason,
    /// Why, in the closed loop's words (with the time and the quantities), if it ended.
    pub reason: Option<String>,
}

impl Ending {
    pub fn ended(&self) -> bool {
        self.terminated || self.truncated
    }

    /// A truncation or termination of `code`, with `message`.
    pub fn of(code: EndReason, message: String) -> Self {
        let terminated = code.info().outcome == "terminated";
        Self {
            terminated,
            truncated: !terminated,
            code,
            reason: Some(message),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_in_code_order_with_unique_names() {
        for (code, row) in END_REASONS.iter().enumerate() {
            assert_eq!(row.reason.code() as usize, code);
            assert!(["running", "truncated", "terminated"].contains(&row.outcome));
        }
        let mut names: Vec<_> = END_REASONS.iter().map(|r| r.name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), END_REASONS.len());
        assert_eq!(EndReason::default().code(), 0);
    }

    #[test]
    fn every_failure_kind_has_its_own_terminating_code() {
        use FailureKind as K;
        let kinds = [
            K::Crash,
            K::NonFinite,
            K::TrackingError,
            K::Tilt,
            K::SlackCable,
            K::Collision,
            K::ReplanFailed,
            K::StackError,
        ];
        let mut codes: Vec<u8> = kinds
            .iter()
            .map(|k| EndReason::of_failure(*k).code())
            .collect();
        for code in &codes {
            assert_eq!(END_REASONS[*code as usize].outcome, "terminated");
        }
        codes.sort();
        codes.dedup();
        assert_eq!(codes.len(), kinds.len());
    }

    #[test]
    fn an_ending_is_terminated_or_truncated_by_its_outcome() {
        let e = Ending::of(EndReason::TimeLimit, "time limit".into());
        assert!(e.truncated && !e.terminated);
        let e = Ending::of(EndReason::Crash, "crash: ...".into());
        assert!(e.terminated && !e.truncated);
        assert!(!Ending::default().ended());
    }
}
