//! Regime II (paper sec. 7): quasi-steady Stokes. A step's displacement is
//! dt H F + R xi, H = Gamma P (mu lam)^-1 P Lambda (eqs. 7.3, 7.15), R xi drawn in Fourier
//! space with covariance 2 k_B T dt H (eqs. 7.10, 7.14), in one fused pass inside the FFT.

use super::mesh::Mesh;
use super::{Axes, Hydrodynamics, Solve, StepNoise};
use crate::error::SimError;
use crate::geom::{Cell, Vec3};
use crate::kernel::Kernel;
use crate::mesh::Grid;
use crate::shear::ShearFrame;
use crate::stokes::{NoiseDraw, Stokes};
use crate::timers::{Stage, StageTimers};

/// Regime II on one mesh with kernel `K`.
pub struct QuasiSteady<K: Kernel<W>, const W: usize> {
    mesh: Mesh<K, W>,
}

impl<K: Kernel<W>, const W: usize> QuasiSteady<K, W> {
    /// Regime II on `grid` (panics if the mesh fields cannot be allocated: for tools and
    /// tests; a simulation binds through [`QuasiSteady::try_new`]).
    pub fn new(grid: Grid, viscosity: f64) -> Self {
        Self::try_new(grid, viscosity).expect("the mesh's fields fit in memory")
    }

    /// As [`QuasiSteady::new`], with the large buffers allocated fallibly.
    pub fn try_new(grid: Grid, viscosity: f64) -> Result<Self, SimError> {
        Ok(QuasiSteady {
            mesh: Mesh::try_new(grid, viscosity)?,
        })
    }

    pub fn grid(&self) -> Grid {
        self.mesh.grid
    }
    pub fn stokes(&self) -> &Stokes {
        &self.mesh.stokes
    }

    /// See [`Hydrodynamics::set_row_index`].
    pub fn set_row_index(&mut self, on: bool) {
        self.mesh.coupling.set_row_index(on);
        self.mesh.aux.set_row_index(on);
    }

    /// out_j = dt (H F)_j + noise_j for particles at `positions` in the frame of `cell`, the
    /// noise of covariance 2 k_B T dt H. `forces = None` means no forces this step (the
    /// spread and forward FFT are skipped).
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        positions: &[Vec3],
        cell: &Cell,
        forces: Option<&[Vec3]>,
        dt: f64,
        noise: Option<StepNoise>,
        out: &mut [Vec3],
        timers: &mut StageTimers,
    ) {
        self.solve_request(Solve::new(positions, cell, forces, dt, noise), out, timers);
    }

    /// One [`Solve`]: the noise of `solve.noise` made into the pass's draw (one draw, or two
    /// summed, each of its share of the step's covariance).
    pub fn solve_request(&mut self, solve: Solve<'_>, out: &mut [Vec3], timers: &mut StageTimers) {
        let g = self.mesh.grid;
        let draw = solve.noise.map(|nz| {
            let each = nz.share * solve.dt;
            NoiseDraw {
                streams: nz.streams,
                step: nz.step,
                amplitude: (2.0 * nz.kt * each / (g.cell_volume() * g.len() as f64)).sqrt(),
                also: nz.also,
            }
        });
        self.solve_draw(solve, draw, out, timers);
    }

    /// [`QuasiSteady::solve`] with the pass's noise given as it draws it (its amplitude b of
    /// P xi / sqrt(mu lam) per unnormalised mode): for tools that scale the noise themselves.
    #[allow(clippy::too_many_arguments)]
    pub fn solve_with(
        &mut self,
        positions: &[Vec3],
        cell: &Cell,
        forces: Option<&[Vec3]>,
        dt: f64,
        noise: Option<NoiseDraw>,
        out: &mut [Vec3],
        timers: &mut StageTimers,
    ) {
        let solve = Solve::new(positions, cell, forces, dt, None);
        self.solve_draw(solve, noise, out, timers);
    }

    fn solve_draw(
        &mut self,
        solve: Solve<'_>,
        noise: Option<NoiseDraw>,
        out: &mut [Vec3],
        timers: &mut StageTimers,
    ) {
        let Solve {
            positions,
            cell,
            forces,
            sources,
            dt,
            ..
        } = solve;
        let n = self.mesh.grid.len() as f64;
        self.mesh
            .forward(positions, cell, forces, sources, Axes::Planes, timers);
        let m = &mut self.mesh;
        let forced = forces.is_some() || sources.is_some();
        let pass = m.stokes.pass(cell.strain, dt / n, forced, noise);
        let stokes = &m.stokes;
        timers.time(Stage::SolveNoise, || {
            m.fft
                .columns(&mut m.spec, pass.forced, &|first, count, bufs| {
                    stokes.solve_columns(&pass, first, count, bufs)
                })
        });
        self.mesh
            .backward(out, Axes::Planes, solve.interpolate_again, timers);
    }

    /// The 3M x 3M mobility H (see [`super::mobility::mobility_matrix`]).
    pub fn mobility_matrix(&mut self, positions: &[Vec3], cell: &Cell) -> Vec<Vec<f64>> {
        super::mobility::mobility_matrix(self, positions, cell)
    }

    /// Re-indexes the field of the last solve after a remap by `shift` images, so that
    /// [`QuasiSteady::field`] stays in the current frame (exact: a permutation).
    pub fn reindex_field(&mut self, frame: &ShearFrame, shift: i64) {
        self.mesh.complete_field();
        for r in self.mesh.real.iter_mut() {
            frame.reindex_real(self.mesh.grid, r, shift);
        }
    }

    /// The mesh displacement field of the last solve (three components, m1 fastest);
    /// finishes the rows the solve left for later.
    pub fn field(&mut self) -> &[Vec<f64>; 3] {
        self.mesh.complete_field();
        &self.mesh.real
    }
}

impl<K: Kernel<W>, const W: usize> Hydrodynamics for QuasiSteady<K, W> {
    fn grid(&self) -> Grid {
        self.mesh.grid
    }
    fn solve(&mut self, solve: Solve<'_>, out: &mut [Vec3], timers: &mut StageTimers) {
        self.solve_request(solve, out, timers);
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
    fn remap(&mut self, frame: &ShearFrame, shift: i64) {
        self.reindex_field(frame, shift);
    }
    fn displacement_field(&mut self) -> &[Vec<f64>; 3] {
        self.field()
    }
    fn velocity_field(&mut self, dt: f64) -> [Vec<f64>; 3] {
        self.field()
            .clone()
            .map(|c| c.iter().map(|v| v / dt).collect())
    }
    fn set_row_index(&mut self, on: bool) {
        QuasiSteady::set_row_index(self, on);
    }
    fn reserve(&mut self, particles: usize, extra: usize) -> Result<(), SimError> {
        self.mesh.coupling.reserve(particles)?;
        self.mesh.aux.reserve(extra)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::Peskin4;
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
                also: None,
            };
            let run = |rows: bool| {
                let mut qs = QuasiSteady::<Peskin4, 4>::new(grid, 0.9);
                if !rows {
                    qs.mesh.coupling.set_row_index(false);
                }
                let mut v = vec![[0.0; 3]; x.len()];
                let mut t = StageTimers::default();
                qs.solve_with(&x, &cell, Some(&f), 0.7, Some(noise), &mut v, &mut t);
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
