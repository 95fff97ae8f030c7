//! Regime I (paper secs. 5-6, notes sec. 5): time-dependent fluctuating Stokes. The fluid
//! velocity is a state kept in Fourier space and advanced exactly per mode
//! ([`crate::stokes::Stokes::advance_unsteady`]); particles move by the interpolated time integral of the
//! velocity over the step.

use super::mesh::Mesh;
use super::{Axes, Hydrodynamics, Solve, StepNoise, UnsteadyFluid};
use crate::error::filled;
use crate::error::SimError;
use crate::geom::{Cell, Vec3};
use crate::kernel::Kernel;
use crate::mesh::Grid;
use crate::shear::ShearFrame;
use crate::timers::{Stage, StageTimers};
use rustfft::num_complex::Complex64;

/// Regime I: the fluid velocity as a state (unnormalised Fourier coefficients).
pub struct TimeDependent<K: Kernel<W>, const W: usize> {
    mesh: Mesh<K, W>,
    density: f64,
    /// Whether the mean flow (n = 0) takes the net force (else it is held at zero).
    keep_mean: bool,
    state: [Vec<Complex64>; 3],
    scratch: Vec<Complex64>,
    /// The two noise draws of a step (filled by the vectorised pass; empty without noise).
    noise_scratch: Box<[[Vec<Complex64>; 3]; 2]>,
}

impl<K: Kernel<W>, const W: usize> TimeDependent<K, W> {
    /// A fluid at rest. `keep_mean`: a net force accelerates the mean flow (momentum is
    /// kept); otherwise the mean flow is held at zero (the periodic back-flow).
    pub fn new(grid: Grid, viscosity: f64, density: f64, keep_mean: bool) -> Self {
        Self::try_new(grid, viscosity, density, keep_mean)
            .expect("the fluid's state fits in memory")
    }

    /// As [`TimeDependent::new`], with the large buffers allocated fallibly (the noise
    /// draws' spectra included, which would otherwise grow on the first step).
    pub fn try_new(
        grid: Grid,
        viscosity: f64,
        density: f64,
        keep_mean: bool,
    ) -> Result<Self, SimError> {
        let z = Complex64::new(0.0, 0.0);
        let spectrum = |what| filled(grid.spectrum_len(), z, what);
        let state = "the fluid's velocity state";
        let noise = "the fluid's noise draws";
        let mut scratch = Vec::new();
        scratch
            .try_reserve_exact(grid.spectrum_len())
            .map_err(|_| SimError::OutOfMemory {
                what: "the remap scratch",
                bytes: 16 * grid.spectrum_len() as u64,
            })?;
        Ok(TimeDependent {
            mesh: Mesh::try_new(grid, viscosity)?,
            density,
            keep_mean,
            state: [spectrum(state)?, spectrum(state)?, spectrum(state)?],
            scratch,
            noise_scratch: Box::new([
                [spectrum(noise)?, spectrum(noise)?, spectrum(noise)?],
                [spectrum(noise)?, spectrum(noise)?, spectrum(noise)?],
            ]),
        })
    }

    /// Advances the fluid one step and writes each particle's displacement (the
    /// interpolated time integral of the velocity over the step) into `out`.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        positions: &[Vec3],
        cell: &Cell,
        forces: Option<&[Vec3]>,
        dt: f64,
        noise: Option<StepNoise>,
        out: &mut [Vec3],
        timers: &mut StageTimers,
    ) {
        self.step_with(Solve::new(positions, cell, forces, dt, noise), out, timers);
    }

    /// [`TimeDependent::step`] for one [`Solve`] (its sources spread with the forces).
    pub fn step_with(&mut self, solve: Solve<'_>, out: &mut [Vec3], timers: &mut StageTimers) {
        let Solve {
            positions,
            cell,
            forces,
            sources,
            dt,
            noise,
            ..
        } = solve;
        let g = self.mesh.grid;
        self.mesh
            .forward(positions, cell, forces, sources, Axes::All, timers);
        let forced = forces.is_some() || sources.is_some();
        let s2_scale = g.len() as f64 / (self.density * g.cell_volume());
        let noise = noise.map(|nz| (nz.streams, nz.step, nz.kt * s2_scale));
        let (m, state, rho, keep, xi) = (
            &mut self.mesh,
            &mut self.state,
            self.density,
            self.keep_mean,
            &mut *self.noise_scratch,
        );
        timers.time(Stage::SolveNoise, || {
            m.stokes.advance_unsteady(
                state,
                &mut m.spec,
                cell.strain,
                dt,
                rho,
                forced,
                keep,
                noise,
                xi,
            )
        });
        self.mesh.backward(out, Axes::All, true, timers);
    }
}

impl<K: Kernel<W>, const W: usize> Hydrodynamics for TimeDependent<K, W> {
    fn grid(&self) -> Grid {
        self.mesh.grid
    }
    fn solve(&mut self, solve: Solve<'_>, out: &mut [Vec3], timers: &mut StageTimers) {
        self.step_with(solve, out, timers);
    }
    fn interpolate_last(
        &mut self,
        positions: &[Vec3],
        cell: &Cell,
        out: &mut [Vec3],
        timers: &mut StageTimers,
    ) {
        self.mesh.interpolate_at(positions, cell, out, timers);
    }
    /// The velocity state re-indexed to the new frame (exact: a permutation of modes, notes
    /// sec. 2).
    fn remap(&mut self, frame: &ShearFrame, shift: i64) {
        for s in self.state.iter_mut() {
            frame.reindex_spectrum(self.mesh.grid, s, shift, &mut self.scratch);
        }
    }
    fn displacement_field(&mut self) -> &[Vec<f64>; 3] {
        &self.mesh.real
    }
    /// The state transformed back (three components, m1 fastest) [nm/ns].
    fn velocity_field(&mut self, _dt: f64) -> [Vec<f64>; 3] {
        let g = self.mesh.grid;
        let inv_n = 1.0 / g.len() as f64;
        let mut out: [Vec<f64>; 3] = std::array::from_fn(|_| vec![0.0; g.len()]);
        for (s, o) in self.state.iter().zip(out.iter_mut()) {
            let mut tmp: Vec<Complex64> = s.iter().map(|v| v * inv_n).collect();
            self.mesh.fft.inverse(&mut tmp, o);
        }
        out
    }
    /// (rho dx^3 / 2) sum_m |w_m|^2 by Parseval over the half spectrum.
    fn kinetic_energy(&self) -> f64 {
        let g = self.mesh.grid;
        let n1 = g.n[0];
        let nh = g.n1_half();
        let mut sum = 0.0;
        for comp in &self.state {
            for (idx, v) in comp.iter().enumerate() {
                let k1 = idx % nh;
                let weight = if k1 == 0 || (n1.is_multiple_of(2) && k1 == n1 / 2) {
                    1.0
                } else {
                    2.0
                };
                sum += weight * v.norm_sqr();
            }
        }
        0.5 * self.density * g.cell_volume() * sum / g.len() as f64
    }
    /// (re, im) of the three component spectra in turn.
    fn fluid_state(&self) -> Vec<f64> {
        self.state
            .iter()
            .flat_map(|c| c.iter().flat_map(|v| [v.re, v.im]))
            .collect()
    }
    fn set_fluid_state(&mut self, flat: &[f64]) -> Result<(), usize> {
        let per = 2 * self.mesh.grid.spectrum_len();
        if flat.len() != 3 * per {
            return Err(3 * per);
        }
        for (comp, part) in self.state.iter_mut().zip(flat.chunks(per)) {
            for (v, re_im) in comp.iter_mut().zip(part.chunks(2)) {
                *v = Complex64::new(re_im[0], re_im[1]);
            }
        }
        Ok(())
    }
    fn set_row_index(&mut self, on: bool) {
        self.mesh.coupling.set_row_index(on);
        self.mesh.aux.set_row_index(on);
    }
    fn reserve(&mut self, particles: usize, extra: usize) -> Result<(), SimError> {
        self.mesh.coupling.reserve(particles)?;
        self.mesh.aux.reserve(extra)
    }
    fn unsteady(&self) -> Option<&dyn UnsteadyFluid> {
        Some(self)
    }
    fn unsteady_mut(&mut self) -> Option<&mut dyn UnsteadyFluid> {
        Some(self)
    }
}

impl<K: Kernel<W>, const W: usize> UnsteadyFluid for TimeDependent<K, W> {
    fn state(&self) -> &[Vec<Complex64>; 3] {
        &self.state
    }
    fn state_mut(&mut self) -> &mut [Vec<Complex64>; 3] {
        &mut self.state
    }
    fn momentum(&self) -> Vec3 {
        let g = self.mesh.grid;
        std::array::from_fn(|j| self.density * g.cell_volume() * self.state[j][0].re)
    }
    /// Shells of |n| (the integer wavevector's length, rounded): for each, its number of
    /// stored modes and the mean of |w_k|^2 over them divided by its equilibrium value
    /// N k_B T/(rho dx^3) tr P_k.
    fn shell_spectrum(&self, strain: f64, kt: f64) -> Vec<(usize, usize, f64)> {
        let g = self.mesh.grid;
        let [n1, n2, n3] = g.n;
        let nh = g.n1_half();
        let s2 = g.len() as f64 * kt / (self.density * g.cell_volume());
        let shells = [n1, n2, n3].iter().map(|n| n / 2).max().unwrap_or(1) + 1;
        let mut sum = vec![0.0; shells];
        let mut count = vec![0usize; shells];
        let sw = crate::mesh::grid::signed_wavenumber;
        for i in 1..g.spectrum_len() {
            let k = [i % nh, (i / nh) % n2, i / (nh * n2)];
            let nvec = [sw(k[0], n1), sw(k[1], n2), sw(k[2], n3)];
            let r = ((nvec[0] * nvec[0] + nvec[1] * nvec[1] + nvec[2] * nvec[2]) as f64).sqrt();
            let shell = (r.round() as usize).min(shells - 1);
            let p = self.mesh.stokes.symbol(k, strain).projection();
            let tr = p[0][0] + p[1][1] + p[2][2];
            let e: f64 = (0..3).map(|c| self.state[c][i].norm_sqr()).sum();
            sum[shell] += e / (s2 * tr);
            count[shell] += 1;
        }
        (0..shells)
            .filter(|&sh| count[sh] > 0)
            .map(|sh| (sh, count[sh], sum[sh] / count[sh] as f64))
            .collect()
    }
}
