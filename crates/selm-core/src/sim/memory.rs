//! What a run holds in memory, estimated before anything large is allocated (the fallible
//! allocation of the large buffers is [`crate::error::filled`]).

use crate::error::bytes;
use crate::hydro::Regime;
use crate::mesh::Grid;

/// Bytes a run needs, by part.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MemoryEstimate {
    /// The mesh fields and spectra of the pipeline: three real fields and three half
    /// spectra, 48 bytes per node (measured: `selm bench --memory`).
    pub mesh: u64,
    /// Regime I's velocity state, its two noise draws and a remap scratch (80 bytes per
    /// node); 0 in Regime II.
    pub fluid_state: u64,
    /// The per-thread FFT scratch (a block of columns per axis and the plans' own).
    pub fft_scratch: u64,
    /// Positions, forces, stencils and the row index: 361 bytes per particle measured, 1.7
    /// kB more while the rows are indexed.
    pub particles: u64,
    /// The thermal drift's sources and the second coupling (two stencils a particle,
    /// indexed while few) and the scheme's buffers: 0 without drift and midpoint.
    pub drift: u64,
    /// What the front end's outputs add on the steps they write (a velocity snapshot, the
    /// checkpoint's payload): set by the front end, which knows them.
    pub outputs: u64,
}

impl MemoryEstimate {
    /// The estimate for a mesh, a regime, a particle count and a thread count.
    pub fn of(grid: Grid, regime: Regime, particles: u64, threads: usize) -> Self {
        let n = grid.len() as u64;
        let [_, n2, n3] = grid.n;
        let longest = *grid.n.iter().max().expect("three axes") as u64;
        let indexed = 16 * particles <= 4 * (n2 * n3) as u64;
        let unsteady = !matches!(regime, Regime::QuasiSteady);
        MemoryEstimate {
            mesh: 48 * n,
            fluid_state: if unsteady { 80 * n } else { 0 },
            // 16 bytes a complex value: BLOCK (8) columns per axis plus the plan's scratch,
            // and three real rows, per thread
            fft_scratch: threads.max(1) as u64 * (16 * 16 * longest + 24 * longest),
            particles: particles * (361 + if indexed { 1700 } else { 0 }),
            drift: 0,
            outputs: 0,
        }
    }

    /// With the drift or the midpoint scheme: per particle two source positions and
    /// forces (96 bytes), two stencils of the second coupling (2 x 192 bytes for a 4-point
    /// kernel, 2 x 1.7 kB more while indexed), three scheme buffers (72 bytes).
    pub fn with_drift(mut self, grid: Grid, particles: u64) -> Self {
        let [_, n2, n3] = grid.n;
        let indexed = 2 * 16 * particles <= 4 * (n2 * n3) as u64;
        self.drift = particles * (96 + 384 + 72 + if indexed { 3400 } else { 0 });
        self
    }

    /// With the outputs' share.
    pub fn with_outputs(mut self, bytes: u64) -> Self {
        self.outputs = bytes;
        self
    }

    pub fn total(&self) -> u64 {
        self.mesh + self.fluid_state + self.fft_scratch + self.particles + self.drift + self.outputs
    }

    /// "3.2 GiB (mesh 2.1 GiB, fluid state 0.9 GiB, ...)".
    pub fn describe(&self) -> String {
        let mut parts = vec![format!("mesh {}", bytes(self.mesh))];
        if self.fluid_state > 0 {
            parts.push(format!("fluid state {}", bytes(self.fluid_state)));
        }
        parts.push(format!("particles {}", bytes(self.particles)));
        if self.drift > 0 {
            parts.push(format!("drift and scheme {}", bytes(self.drift)));
        }
        parts.push(format!("FFT scratch {}", bytes(self.fft_scratch)));
        parts.push(format!("outputs {}", bytes(self.outputs)));
        format!("{} ({})", bytes(self.total()), parts.join(", "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimate_follows_the_mesh_the_regime_and_the_particles() {
        let g = Grid::new([36, 36, 36], 1.0);
        let two = MemoryEstimate::of(g, Regime::QuasiSteady, 100, 2);
        assert_eq!(two.mesh, 48 * 46656);
        assert_eq!(two.fluid_state, 0);
        // 100 particles are indexed (at most N2 N3 / 4 = 324)
        assert_eq!(two.particles, 100 * (361 + 1700));
        let one = MemoryEstimate::of(g, Regime::TimeDependent { keep_mean: false }, 1000, 2);
        assert_eq!(one.fluid_state, 80 * 46656);
        assert_eq!(one.particles, 1000 * 361);
        assert!(one.total() > two.total());
        // the drift's 200 stencils are still indexed (at most 162 particles' worth)
        let drift = two.with_drift(g, 100);
        assert_eq!(drift.drift, 100 * (552 + 3400));
        assert_eq!(drift.total(), two.total() + drift.drift);
        assert_eq!(two.with_drift(g, 1000).drift, 1000 * 552);
        assert!(one.with_outputs(7).total() == one.total() + 7);
    }
}
