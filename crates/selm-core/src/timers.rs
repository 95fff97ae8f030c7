//! Per-stage wall-clock counters of the time step (what `selm bench` reports).

use std::time::{Duration, Instant};

/// The stages of one step, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    Forces,
    Spread,
    FftForward,
    SolveNoise,
    FftInverse,
    Interpolate,
    Update,
}

impl Stage {
    pub const ALL: [Stage; 7] = [
        Stage::Forces,
        Stage::Spread,
        Stage::FftForward,
        Stage::SolveNoise,
        Stage::FftInverse,
        Stage::Interpolate,
        Stage::Update,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Stage::Forces => "forces",
            Stage::Spread => "spread",
            Stage::FftForward => "fft_forward",
            Stage::SolveNoise => "solve_noise",
            Stage::FftInverse => "fft_inverse",
            Stage::Interpolate => "interpolate",
            Stage::Update => "update",
        }
    }
}

/// Accumulated time per stage.
#[derive(Clone, Debug, Default)]
pub struct StageTimers {
    total: [Duration; 7],
}

impl StageTimers {
    /// Runs `f` and adds its duration to `stage`.
    #[inline]
    pub fn time<R>(&mut self, stage: Stage, f: impl FnOnce() -> R) -> R {
        let t = Instant::now();
        let r = f();
        self.total[stage as usize] += t.elapsed();
        r
    }
    pub fn get(&self, stage: Stage) -> Duration {
        self.total[stage as usize]
    }
    pub fn reset(&mut self) {
        *self = Self::default();
    }
    pub fn sum(&self) -> Duration {
        self.total.iter().sum()
    }
}
