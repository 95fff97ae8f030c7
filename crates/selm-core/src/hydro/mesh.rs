//! The mesh pipeline both regimes share: buffers, FFT plans, the Stokes symbols and the
//! coupling of one kernel; spread + forward FFT, inverse FFT + interpolate, each row by row
//! where the particles are few (the same bits as the whole fields).

use super::Axes;
use crate::coupling::Coupling;
use crate::geom::{Cell, Vec3};
use crate::kernel::Kernel;
use crate::mesh::{Fft3, Grid};
use crate::sim::memory::filled;
use crate::sim::SimError;
use crate::stokes::Stokes;
use crate::timers::{Stage, StageTimers};
use rustfft::num_complex::Complex64;

/// Buffers, plans and operators of one mesh.
pub(super) struct Mesh<K: Kernel<W>, const W: usize> {
    pub(super) grid: Grid,
    pub(super) fft: Fft3,
    pub(super) stokes: Stokes,
    pub(super) coupling: Coupling<K, W>,
    pub(super) real: [Vec<f64>; 3],
    pub(super) spec: [Vec<Complex64>; 3],
    /// Whether `real` is not made yet (Regime II with few particles: the rows the stencils
    /// reach were made in cache for interpolation only), its rows waiting, half
    /// transformed, in `spec` until [`Mesh::complete_field`].
    pub(super) partial: bool,
}

impl<K: Kernel<W>, const W: usize> Mesh<K, W> {
    pub(super) fn try_new(grid: Grid, viscosity: f64) -> Result<Self, SimError> {
        let z = Complex64::new(0.0, 0.0);
        let field = || filled(grid.len(), 0.0, "the mesh fields");
        let spectrum = || filled(grid.spectrum_len(), z, "the mesh spectra");
        Ok(Mesh {
            grid,
            fft: Fft3::new(grid),
            stokes: Stokes::new(grid, viscosity),
            coupling: Coupling::new(grid),
            real: [field()?, field()?, field()?],
            spec: [spectrum()?, spectrum()?, spectrum()?],
            partial: false,
        })
    }

    /// Makes `real` from the rows the last backward left in `spec`.
    pub(super) fn complete_field(&mut self) {
        if !self.partial {
            return;
        }
        for (s, r) in self.spec.iter_mut().zip(self.real.iter_mut()) {
            self.fft.inverse_axis1_rows(s, r, &|_| true);
        }
        self.partial = false;
    }

    /// Stencils at the positions; with forces, spread them and transform into `spec`:
    /// along axes 1 and 2 only with `Axes::Planes` (the pass completes axis 3, see
    /// [`Fft3::columns`]), along all three with `Axes::All`.
    pub(super) fn forward(
        &mut self,
        positions: &[Vec3],
        cell: &Cell,
        forces: Option<&[Vec3]>,
        axes: Axes,
        timers: &mut StageTimers,
    ) {
        timers.time(Stage::Spread, || self.coupling.update(positions, cell));
        let Some(f) = forces else { return };
        if self.coupling.rows_indexed() {
            // few particles: each row of the force density is spread just before its r2c
            let (fft, coupling) = (&self.fft, &self.coupling);
            timers.time(Stage::FftForward, || {
                fft.forward_axes12_rows(&mut self.spec, &|r, rows| coupling.spread_row(f, r, rows));
                if let Axes::All = axes {
                    for s in self.spec.iter_mut() {
                        fft.forward_axis3(s);
                    }
                }
            });
            return;
        }
        timers.time(Stage::Spread, || self.coupling.spread(f, &mut self.real));
        timers.time(Stage::FftForward, || {
            for (r, s) in self.real.iter_mut().zip(self.spec.iter_mut()) {
                match axes {
                    Axes::Planes => self.fft.forward_axes12(r, s),
                    Axes::All => self.fft.forward(r, s),
                }
            }
        });
    }

    /// Inverse transform of `spec` (along axes 2 and 1 only with `Axes::Planes`) and
    /// interpolation at the stencils.
    pub(super) fn backward(&mut self, out: &mut [Vec3], axes: Axes, timers: &mut StageTimers) {
        if matches!(axes, Axes::Planes) && self.coupling.rows_indexed() {
            // Regime II's field is a by-product: each row the stencils reach is made in
            // cache and interpolated from at once; the field itself waits in `spec`
            timers.time(Stage::FftInverse, || {
                for s in self.spec.iter_mut() {
                    self.fft.inverse_axis2(s);
                }
            });
            let (fft, spec) = (&self.fft, &self.spec);
            timers.time(Stage::Interpolate, || {
                self.coupling.interpolate_rows(
                    &|r, visit: &mut dyn FnMut([&[f64]; 3])| fft.inverse_axis1_row(spec, r, visit),
                    out,
                )
            });
            self.partial = true;
            return;
        }
        timers.time(Stage::FftInverse, || {
            for (s, r) in self.spec.iter_mut().zip(self.real.iter_mut()) {
                match axes {
                    Axes::Planes => self.fft.inverse_axes21(s, r),
                    Axes::All => self.fft.inverse(s, r),
                }
            }
        });
        self.partial = false;
        timers.time(Stage::Interpolate, || {
            self.coupling.interpolate(&self.real, out)
        });
    }
}
