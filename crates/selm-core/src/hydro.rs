//! The quasi-steady hydrodynamic solver of Regime II (paper sec. 7): spread, forward FFT,
//! fused Stokes solve and noise in Fourier space, inverse FFT, interpolate. It gives the
//! particle displacement a H F + R xi with H = Gamma P (mu lam)^-1 P Lambda (eq. 7.3/7.15) and
//! R xi of covariance 2 k_B T dt H (eqs. 7.10, 7.14) in O(N log N + M). The integrator and the
//! `mobility` tool both go through [`QuasiSteady::solve`], so what the tool reports is what
//! the dynamics uses.

use crate::coupling::Coupling;
use crate::geom::{Cell, Vec3};
use crate::kernel::Peskin4;
use crate::mesh::{Fft3, Grid};
use crate::shear::ShearFrame;
use crate::stokes::{NoiseDraw, Stokes};
use crate::timers::{Stage, StageTimers};
use rustfft::num_complex::Complex64;

/// Buffers, plans and operators of one mesh.
pub struct QuasiSteady {
    grid: Grid,
    fft: Fft3,
    stokes: Stokes,
    coupling: Coupling<Peskin4>,
    real: [Vec<f64>; 3],
    spec: [Vec<Complex64>; 3],
}

impl QuasiSteady {
    pub fn new(grid: Grid, viscosity: f64) -> Self {
        let z = Complex64::new(0.0, 0.0);
        QuasiSteady {
            grid,
            fft: Fft3::new(grid),
            stokes: Stokes::new(grid, viscosity),
            coupling: Coupling::new(grid),
            real: std::array::from_fn(|_| vec![0.0; grid.len()]),
            spec: std::array::from_fn(|_| vec![z; grid.spectrum_len()]),
        }
    }

    pub fn grid(&self) -> Grid {
        self.grid
    }
    pub fn stokes(&self) -> &Stokes {
        &self.stokes
    }

    /// out_j = a (H F)_j + noise_j for particles at `positions` in the frame of `cell`.
    /// `forces = None` means no forces this step (the spread and forward FFT are skipped).
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        positions: &[Vec3],
        cell: &Cell,
        forces: Option<&[Vec3]>,
        a: f64,
        noise: Option<NoiseDraw>,
        out: &mut [Vec3],
        timers: &mut StageTimers,
    ) {
        let n = self.grid.len() as f64;
        timers.time(Stage::Spread, || self.coupling.update(positions, cell));
        if let Some(f) = forces {
            timers.time(Stage::Spread, || self.coupling.spread(f, &mut self.real));
            timers.time(Stage::FftForward, || {
                for (r, s) in self.real.iter_mut().zip(self.spec.iter_mut()) {
                    self.fft.forward(r, s);
                }
            });
        }
        timers.time(Stage::SolveNoise, || {
            self.stokes
                .solve_fused(&mut self.spec, cell.strain, a / n, forces.is_some(), noise)
        });
        timers.time(Stage::FftInverse, || {
            for (s, r) in self.spec.iter_mut().zip(self.real.iter_mut()) {
                self.fft.inverse(s, r);
            }
        });
        timers.time(Stage::Interpolate, || {
            self.coupling.interpolate(&self.real, out)
        });
    }

    /// The 3M x 3M mobility H (row 3i+a: particle i, component a), column by column through
    /// [`QuasiSteady::solve`] with unit forces.
    pub fn mobility_matrix(&mut self, positions: &[Vec3], cell: &Cell) -> Vec<Vec<f64>> {
        let m = positions.len();
        let mut h = vec![vec![0.0; 3 * m]; 3 * m];
        let mut f = vec![[0.0; 3]; m];
        let mut v = vec![[0.0; 3]; m];
        let mut t = StageTimers::default();
        for j in 0..m {
            for b in 0..3 {
                f[j][b] = 1.0;
                self.solve(positions, cell, Some(&f), 1.0, None, &mut v, &mut t);
                f[j][b] = 0.0;
                for (i, vi) in v.iter().enumerate() {
                    for a in 0..3 {
                        h[3 * i + a][3 * j + b] = vi[a];
                    }
                }
            }
        }
        h
    }

    /// Re-indexes the field of the last solve after a remap by `shift` images, so that
    /// [`QuasiSteady::field`] stays in the current frame (exact: a permutation).
    pub fn reindex_field(&mut self, frame: &ShearFrame, shift: i64) {
        for r in self.real.iter_mut() {
            frame.reindex_real(self.grid, r, shift);
        }
    }

    /// The mesh velocity field of the last solve (three components, m1 fastest).
    pub fn field(&self) -> &[Vec<f64>; 3] {
        &self.real
    }
}
