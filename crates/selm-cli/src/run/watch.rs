//! A run's watch: what a run shares with whoever oversees it (a sweep's claim on the run,
//! `sweep::claim`).

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Shared between a run and whoever oversees it (a sweep's claim on the run, see
/// `sweep::claim`): the run publishes its step, and stops at the next step boundary,
/// writing nothing more, once the watch is lost or has gone unconfirmed for its grace
/// time (the overseer can no longer vouch that the run is still this process's to write).
#[derive(Debug)]
pub struct Watch {
    pub step: AtomicU64,
    lost: AtomicBool,
    born: Instant,
    /// Milliseconds after `born` of the last confirmation.
    confirmed: AtomicU64,
    pub(crate) grace: Duration,
}

impl Watch {
    pub fn new(grace: Duration) -> Watch {
        Watch {
            step: AtomicU64::new(0),
            lost: AtomicBool::new(false),
            born: Instant::now(),
            confirmed: AtomicU64::new(0),
            grace,
        }
    }

    pub fn confirm(&self) {
        let ms = self.born.elapsed().as_millis() as u64;
        self.confirmed.store(ms, Ordering::Relaxed);
    }

    pub fn lose(&self) {
        self.lost.store(true, Ordering::Relaxed);
    }

    pub fn is_lost(&self) -> bool {
        self.lost.load(Ordering::Relaxed)
    }

    /// Whether the run may go on writing.
    pub fn holds(&self) -> bool {
        let since = (self.born.elapsed().as_millis() as u64)
            .saturating_sub(self.confirmed.load(Ordering::Relaxed));
        !self.is_lost() && Duration::from_millis(since) < self.grace
    }
}
