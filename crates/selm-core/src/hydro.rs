//! The hydrodynamic solvers on one mesh: spread, forward FFT, a pass over the Fourier modes,
//! inverse FFT, interpolate.
//! - [`QuasiSteady`] (Regime II, paper sec. 7): the displacement a H F + R xi with
//!   H = Gamma P (mu lam)^-1 P Lambda (eq. 7.3/7.15) and R xi of covariance 2 k_B T dt H
//!   (eqs. 7.10, 7.14), in O(N log N + M). The integrator and the `mobility` tool both go
//!   through [`QuasiSteady::solve`], so what the tool reports is what the dynamics uses.
//! - [`TimeDependent`] (Regime I, paper secs. 5-6, notes sec. 5): the fluid velocity is a
//!   state kept in Fourier space, advanced exactly per mode with the particle forcing and
//!   the thermal noise ([`Stokes::advance_unsteady`]); particles move by the interpolated
//!   time integral of the velocity over the step.
//!
//! Both share the mesh pipeline ([`Mesh`]): one model, two regimes.

use crate::coupling::Coupling;
use crate::geom::{Cell, Vec3};
use crate::kernel::Peskin4;
use crate::mesh::{Fft3, Grid};
use crate::noise::Streams;
use crate::shear::ShearFrame;
use crate::stokes::{NoiseDraw, Stokes};
use crate::timers::{Stage, StageTimers};
use rustfft::num_complex::Complex64;

/// Buffers, plans and operators of one mesh.
pub struct Mesh {
    grid: Grid,
    fft: Fft3,
    stokes: Stokes,
    coupling: Coupling<Peskin4>,
    real: [Vec<f64>; 3],
    spec: [Vec<Complex64>; 3],
    /// Whether `real` is not made yet (Regime II with few particles: the rows the stencils
    /// reach were made in cache for interpolation only), its rows waiting, half
    /// transformed, in `spec` until [`Mesh::complete_field`].
    partial: bool,
}

impl Mesh {
    fn new(grid: Grid, viscosity: f64) -> Self {
        let z = Complex64::new(0.0, 0.0);
        Mesh {
            grid,
            fft: Fft3::new(grid),
            stokes: Stokes::new(grid, viscosity),
            coupling: Coupling::new(grid),
            real: std::array::from_fn(|_| vec![0.0; grid.len()]),
            spec: std::array::from_fn(|_| vec![z; grid.spectrum_len()]),
            partial: false,
        }
    }

    /// Makes `real` from the rows the last backward left in `spec`.
    fn complete_field(&mut self) {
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
    fn forward(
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
    fn backward(&mut self, out: &mut [Vec3], axes: Axes, timers: &mut StageTimers) {
        if matches!(axes, Axes::Planes) && self.coupling.rows_indexed() {
            // Regime II's field is a by-product: each row the stencils reach is made in
            // cache and interpolated from at once; the field itself waits in `spec`
            let (fft, coupling) = (&self.fft, &self.coupling);
            timers.time(Stage::FftInverse, || {
                for s in self.spec.iter_mut() {
                    fft.inverse_axis2(s);
                }
                // SAFETY: inverse_axis1_rows_with hands each row to the closure once
                fft.inverse_axis1_rows_with(
                    &self.spec,
                    &|r| coupling.row_reached(r),
                    &|r, u| unsafe { coupling.interpolate_row(r, u) },
                );
            });
            self.partial = true;
            timers.time(Stage::Interpolate, || self.coupling.gather_terms(out));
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

/// Which axes the mesh pipeline transforms around the Fourier-space step.
#[derive(Clone, Copy)]
enum Axes {
    All,
    Planes,
}

/// Regime II.
pub struct QuasiSteady {
    mesh: Mesh,
}

impl Mesh {
    /// See [`Coupling::set_row_index`].
    fn set_row_index(&mut self, on: bool) {
        self.coupling.set_row_index(on);
    }
}

impl QuasiSteady {
    /// See [`Coupling::set_row_index`].
    pub fn set_row_index(&mut self, on: bool) {
        self.mesh.set_row_index(on);
    }

    pub fn new(grid: Grid, viscosity: f64) -> Self {
        QuasiSteady {
            mesh: Mesh::new(grid, viscosity),
        }
    }

    pub fn grid(&self) -> Grid {
        self.mesh.grid
    }
    pub fn stokes(&self) -> &Stokes {
        &self.mesh.stokes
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
        let n = self.mesh.grid.len() as f64;
        self.mesh
            .forward(positions, cell, forces, Axes::Planes, timers);
        let m = &mut self.mesh;
        let pass = m.stokes.pass(cell.strain, a / n, forces.is_some(), noise);
        let stokes = &m.stokes;
        timers.time(Stage::SolveNoise, || {
            m.fft
                .columns(&mut m.spec, pass.forced, &|first, count, bufs| {
                    stokes.solve_columns(&pass, first, count, bufs)
                })
        });
        self.mesh.backward(out, Axes::Planes, timers);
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
        self.mesh.complete_field();
        for r in self.mesh.real.iter_mut() {
            frame.reindex_real(self.mesh.grid, r, shift);
        }
    }

    /// The mesh velocity field of the last solve (three components, m1 fastest); finishes
    /// the rows the solve left for later.
    pub fn field(&mut self) -> &[Vec<f64>; 3] {
        self.mesh.complete_field();
        &self.mesh.real
    }
}

/// Regime I: the fluid velocity as a state (unnormalised Fourier coefficients).
pub struct TimeDependent {
    mesh: Mesh,
    density: f64,
    /// Whether the mean flow (n = 0) takes the net force (else it is held at zero).
    keep_mean: bool,
    state: [Vec<Complex64>; 3],
    scratch: Vec<Complex64>,
    /// The two noise draws of a step (filled by the vectorised pass; empty without noise).
    noise_scratch: Box<[[Vec<Complex64>; 3]; 2]>,
}

impl TimeDependent {
    /// See [`Coupling::set_row_index`].
    pub fn set_row_index(&mut self, on: bool) {
        self.mesh.set_row_index(on);
    }

    /// A fluid at rest. `keep_mean`: a net force accelerates the mean flow (momentum is
    /// kept); otherwise the mean flow is held at zero (the periodic back-flow).
    pub fn new(grid: Grid, viscosity: f64, density: f64, keep_mean: bool) -> Self {
        let z = Complex64::new(0.0, 0.0);
        TimeDependent {
            mesh: Mesh::new(grid, viscosity),
            density,
            keep_mean,
            state: std::array::from_fn(|_| vec![z; grid.spectrum_len()]),
            scratch: Vec::new(),
            noise_scratch: Default::default(),
        }
    }

    pub fn grid(&self) -> Grid {
        self.mesh.grid
    }

    /// Advances the fluid one step and writes each particle's displacement (the
    /// interpolated time integral of the velocity over the step) into `out`. `noise`:
    /// (streams, step, k_B T).
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        positions: &[Vec3],
        cell: &Cell,
        forces: Option<&[Vec3]>,
        dt: f64,
        noise: Option<(Streams, u64, f64)>,
        out: &mut [Vec3],
        timers: &mut StageTimers,
    ) {
        let g = self.mesh.grid;
        self.mesh
            .forward(positions, cell, forces, Axes::All, timers);
        let s2_scale = g.len() as f64 / (self.density * g.cell_volume());
        let noise = noise.map(|(st, step, kt)| (st, step, kt * s2_scale));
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
                forces.is_some(),
                keep,
                noise,
                xi,
            )
        });
        self.mesh.backward(out, Axes::All, timers);
    }

    /// The displacement field of the last step (m1 fastest) [nm].
    pub fn field(&self) -> &[Vec<f64>; 3] {
        &self.mesh.real
    }

    /// After a remap by `shift` images, the velocity state re-indexed to the new frame
    /// (exact: a permutation of modes, notes sec. 2).
    pub fn remap(&mut self, frame: &ShearFrame, shift: i64) {
        for s in self.state.iter_mut() {
            frame.reindex_spectrum(self.mesh.grid, s, shift, &mut self.scratch);
        }
    }

    /// The velocity state: unnormalised transforms of the three components (half
    /// spectrum, k1 fastest).
    pub fn state(&self) -> &[Vec<Complex64>; 3] {
        &self.state
    }
    pub fn state_mut(&mut self) -> &mut [Vec<Complex64>; 3] {
        &mut self.state
    }

    /// The state as (re, im) of the three component spectra in turn (what a checkpoint
    /// stores).
    pub fn flat_state(&self) -> Vec<f64> {
        self.state
            .iter()
            .flat_map(|c| c.iter().flat_map(|v| [v.re, v.im]))
            .collect()
    }

    /// Restores [`TimeDependent::flat_state`]; false (nothing changed) if its length does not
    /// fit this mesh.
    pub fn set_flat_state(&mut self, flat: &[f64]) -> bool {
        let per = 2 * self.mesh.grid.spectrum_len();
        if flat.len() != 3 * per {
            return false;
        }
        for (comp, part) in self.state.iter_mut().zip(flat.chunks(per)) {
            for (v, re_im) in comp.iter_mut().zip(part.chunks(2)) {
                *v = Complex64::new(re_im[0], re_im[1]);
            }
        }
        true
    }

    /// Kinetic energy (rho dx^3 / 2) sum_m |w_m|^2 by Parseval over the half spectrum.
    pub fn kinetic_energy(&self) -> f64 {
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

    /// The velocity spectrum by shells of |n| (the integer wavevector's length, rounded):
    /// for each shell, its number of stored modes and the mean of |w_k|^2 over them divided
    /// by its equilibrium value N k_B T/(rho dx^3) tr P_k; 1 at equilibrium (a structure
    /// factor of the velocity, for validation).
    pub fn shell_spectrum(&self, strain: f64, kt: f64) -> Vec<(usize, usize, f64)> {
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

    /// Total fluid momentum rho dx^3 sum_m w_m (the n = 0 mode).
    pub fn momentum(&self) -> Vec3 {
        let g = self.mesh.grid;
        std::array::from_fn(|j| self.density * g.cell_volume() * self.state[j][0].re)
    }

    /// The mesh velocity field (three components, m1 fastest) [nm/ns].
    pub fn velocity_field(&mut self) -> [Vec<f64>; 3] {
        let g = self.mesh.grid;
        let inv_n = 1.0 / g.len() as f64;
        let mut out: [Vec<f64>; 3] = std::array::from_fn(|_| vec![0.0; g.len()]);
        for (s, o) in self.state.iter().zip(out.iter_mut()) {
            let mut tmp: Vec<Complex64> = s.iter().map(|v| v * inv_n).collect();
            self.mesh.fft.inverse(&mut tmp, o);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::noise::Streams;

    /// Regime II with the rows indexed (each force row spread into the FFT, only the rows the
    /// stencils reach transformed back until the field is asked for) gives the whole-field
    /// path's bits: the interpolated displacements, and the field once completed, with and
    /// without shear.
    #[test]
    fn row_by_row_solves_equal_whole_field_solves() {
        let grid = Grid::new([10, 8, 12], 1.5);
        for strain in [0.0, 0.35] {
            let cell = Cell::new(grid.lengths(), strain);
            let h = |i: usize, a: usize| ((i * 7919 + a * 104_729) % 1009) as f64 / 1009.0;
            let l = grid.lengths();
            let x: Vec<Vec3> = (0..6)
                .map(|i| [h(i, 0) * l[0], h(i, 1) * l[1], h(i, 2) * l[2]])
                .collect();
            let f: Vec<Vec3> = (0..6).map(|i| [h(i, 3) - 0.5, h(i, 4), -h(i, 5)]).collect();
            let noise = NoiseDraw {
                streams: Streams::new(5),
                step: 3,
                amplitude: 0.2,
            };
            let run = |rows: bool| {
                let mut qs = QuasiSteady::new(grid, 0.9);
                if !rows {
                    qs.mesh.coupling.set_row_index(false);
                }
                let mut v = vec![[0.0; 3]; x.len()];
                let mut t = StageTimers::default();
                qs.solve(&x, &cell, Some(&f), 0.7, Some(noise), &mut v, &mut t);
                assert_eq!(qs.mesh.coupling.rows_indexed(), rows);
                assert_eq!(qs.mesh.partial, rows);
                let field = qs.field().clone();
                (v, field)
            };
            let (v_rows, field_rows) = run(true);
            let (v_whole, field_whole) = run(false);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(
                v_rows
                    .concat()
                    .iter()
                    .map(|x| x.to_bits())
                    .collect::<Vec<_>>(),
                bits(&v_whole.concat())
            );
            for a in 0..3 {
                assert_eq!(bits(&field_rows[a]), bits(&field_whole[a]), "component {a}");
            }
        }
    }
}
