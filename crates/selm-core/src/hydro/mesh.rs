//! The mesh pipeline both regimes share: buffers, FFT plans, the Stokes symbols and the
//! coupling of one kernel; spread + forward FFT, inverse FFT + interpolate, each row by row
//! where the particles are few (the same bits as the whole fields). A second coupling
//! spreads extra point forces into a solve (the thermal drift's random finite difference)
//! and interpolates the last field at other positions (the midpoint of a step).

use super::{Axes, Sources};
use crate::coupling::Coupling;
use crate::error::filled;
use crate::error::SimError;
use crate::geom::{Cell, Vec3};
use crate::kernel::Kernel;
use crate::mesh::{Fft3, Grid};
use crate::stokes::Stokes;
use crate::timers::{Stage, StageTimers};
use rustfft::num_complex::Complex64;

/// Buffers, plans and operators of one mesh.
pub(super) struct Mesh<K: Kernel<W>, const W: usize> {
    pub(super) grid: Grid,
    pub(super) fft: Fft3,
    pub(super) stokes: Stokes,
    pub(super) coupling: Coupling<K, W>,
    /// Stencils of the extra sources of a solve, then of the positions the last field is
    /// interpolated at again ([`Mesh::interpolate_at`]).
    pub(super) aux: Coupling<K, W>,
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
            aux: Coupling::new(grid),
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

    /// Stencils at the positions; with forces (or `sources`), spread them and transform
    /// into `spec`: along axes 1 and 2 only with `Axes::Planes` (the pass completes axis 3,
    /// see [`Fft3::columns`]), along all three with `Axes::All`. The sources are added to
    /// the particles' force density after it, node by node (so without them the bits are
    /// those of the particles alone).
    pub(super) fn forward(
        &mut self,
        positions: &[Vec3],
        cell: &Cell,
        forces: Option<&[Vec3]>,
        sources: Option<Sources<'_>>,
        axes: Axes,
        timers: &mut StageTimers,
    ) {
        timers.time(Stage::Spread, || self.coupling.update(positions, cell));
        if let Some(src) = sources {
            timers.time(Stage::Spread, || self.aux.update(src.positions, cell));
        }
        if forces.is_none() && sources.is_none() {
            return;
        }
        let src = sources.map(|s| s.forces);
        if self.coupling.rows_indexed() && (src.is_none() || self.aux.rows_indexed()) {
            // few particles: each row of the force density is spread just before its r2c
            let (fft, coupling, aux) = (&self.fft, &self.coupling, &self.aux);
            let row = |r: usize, [x, y, z]: [&mut [f64]; 3]| match (forces, src) {
                (Some(f), None) => coupling.spread_row(f, r, [x, y, z]),
                (Some(f), Some(g)) => {
                    let a = coupling.spread_row(f, r, [&mut *x, &mut *y, &mut *z]);
                    aux.spread_row_add(g, r, [x, y, z]) || a
                }
                (None, Some(g)) => aux.spread_row(g, r, [x, y, z]),
                (None, None) => unreachable!("returned above"),
            };
            timers.time(Stage::FftForward, || {
                fft.forward_axes12_rows(&mut self.spec, &row);
                if let Axes::All = axes {
                    for s in self.spec.iter_mut() {
                        fft.forward_axis3(s);
                    }
                }
            });
            return;
        }
        timers.time(Stage::Spread, || {
            match forces {
                Some(f) => self.coupling.spread(f, &mut self.real),
                None => self.real.iter_mut().for_each(|r| r.fill(0.0)),
            }
            if let Some(g) = src {
                self.aux.spread_add(g, &mut self.real);
            }
        });
        timers.time(Stage::FftForward, || {
            for (r, s) in self.real.iter_mut().zip(self.spec.iter_mut()) {
                match axes {
                    Axes::Planes => self.fft.forward_axes12(r, s),
                    Axes::All => self.fft.forward(r, s),
                }
            }
        });
    }

    /// The field of the last [`Mesh::backward`] interpolated at `positions` in the frame
    /// `cell` (the field stays on its nodes): row by row from the spectra while the field
    /// waits there and the positions are few, else from the completed field.
    pub(super) fn interpolate_at(
        &mut self,
        positions: &[Vec3],
        cell: &Cell,
        out: &mut [Vec3],
        timers: &mut StageTimers,
    ) {
        timers.time(Stage::Spread, || self.aux.update(positions, cell));
        if self.partial && self.aux.rows_indexed() {
            let (fft, spec) = (&self.fft, &self.spec);
            timers.time(Stage::Interpolate, || {
                self.aux.interpolate_rows(
                    &|r, visit: &mut dyn FnMut([&[f64]; 3])| fft.inverse_axis1_row(spec, r, visit),
                    out,
                )
            });
            return;
        }
        timers.time(Stage::FftInverse, || self.complete_field());
        timers.time(Stage::Interpolate, || self.aux.interpolate(&self.real, out));
    }

    /// Inverse transform of `spec` (along axes 2 and 1 only with `Axes::Planes`) and
    /// interpolation at the stencils.
    /// With `whole`, the field is made whole even where the rows are indexed (it is about
    /// to be interpolated again: making its rows twice would cost more than writing it).
    pub(super) fn backward(
        &mut self,
        out: &mut [Vec3],
        axes: Axes,
        whole: bool,
        timers: &mut StageTimers,
    ) {
        if matches!(axes, Axes::Planes) && self.coupling.rows_indexed() && !whole {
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
