//! The guards' log of a running simulation: how often each guard fired (its thresholds are
//! the system's [`crate::system::Guards`]) and the warnings not yet taken by the caller.

use crate::system::GuardKind;

/// What a guard saw.
#[derive(Clone, Debug, PartialEq)]
pub struct GuardWarning {
    pub step: u64,
    pub time: f64,
    pub kind: GuardKind,
    pub message: String,
}

/// Warnings of each kind reported in full; the rest are counted.
pub const WARNINGS_PER_KIND: u64 = 5;

/// How many times each guard fired, and the warnings not yet taken.
#[derive(Clone, Debug, Default)]
pub(crate) struct GuardLog {
    counts: [u64; 4],
    pending: Vec<GuardWarning>,
}

impl GuardLog {
    /// Counts a warning of one kind; true for the first few, which are reported in full (the
    /// message is formatted only then, so a guard firing every step allocates nothing).
    pub(crate) fn count(&mut self, kind: GuardKind) -> bool {
        self.counts[kind as usize] += 1;
        self.counts[kind as usize] <= WARNINGS_PER_KIND
    }
    pub(crate) fn push(&mut self, w: GuardWarning) {
        self.pending.push(w);
    }
    pub(crate) fn take(&mut self) -> Vec<GuardWarning> {
        std::mem::take(&mut self.pending)
    }
    pub(crate) fn count_of(&self, kind: GuardKind) -> u64 {
        self.counts[kind as usize]
    }
}
