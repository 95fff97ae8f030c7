//! The mobility of the discrete method as a tool (paper sec. 7.1, fig. 7.1): the dense
//! 3M x 3M matrix H for given positions, the cell-averaged self mobility of one blob, and
//! the pair relative-motion tensor averaged over orientations and sub-grid positions. All go
//! through the same displacement solve the time step uses (unit forces over a unit time, no
//! noise), so what they report is what the dynamics uses. [`MobilityOperator`] offers
//! the same as operators for users' own loops (the Python package's `selm.Mobility`):
//! H F, a sample of H^(1/2) W, div_X H and the dense matrix.

use super::{FluidParams, Hydrodynamics, Regime, Solve, StepNoise};
use crate::geom::{Cell, Vec3};
use crate::kernel::KernelKind;
use crate::mesh::Grid;
use crate::noise::{Purpose, Streams};
use crate::rheology::{independent_mean, Estimate};
use crate::shear::ShearFrame;
use crate::timers::StageTimers;
use std::f64::consts::PI;

/// Regime II on `grid` with `kernel` and viscosity `mu` (no temperature: no noise is drawn).
pub fn quasi_steady(kernel: KernelKind, grid: Grid, mu: f64) -> Box<dyn Hydrodynamics> {
    bind_quasi_steady(kernel, grid, mu).expect("the mesh's fields fit in memory")
}

/// [`quasi_steady`], with the error of a mesh that does not fit in memory.
fn bind_quasi_steady(
    kernel: KernelKind,
    grid: Grid,
    mu: f64,
) -> Result<Box<dyn Hydrodynamics>, crate::error::SimError> {
    let fluid = FluidParams {
        viscosity: mu,
        density: 1.0,
        temperature: 0.0,
        fluctuations: false,
    };
    Regime::QuasiSteady.bind(kernel, grid, &fluid)
}

/// A parameter of [`MobilityOperator::new`] that cannot be used: its name, and why, with
/// the fix.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamError {
    pub param: &'static str,
    pub message: String,
}

impl std::fmt::Display for ParamError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.param, self.message)
    }
}

/// The mobility H of the method on a periodic mesh (Regime II's operator: spread, project
/// and solve, interpolate), in the frame of a Lees-Edwards strain, as operators on
/// positions: `mdot` (H F), `sqrt_mdot_w` (a sample of covariance H, drawn in Fourier space
/// like a step's noise, keyed by seed and step), `div_m` (div_X H by central differences)
/// and `matrix`. Allocation-free after the first call at a particle count.
pub struct MobilityOperator {
    hydro: Box<dyn Hydrodynamics>,
    kernel: KernelKind,
    grid: Grid,
    viscosity: f64,
    frame_strain: f64,
    cell: Cell,
    timers: StageTimers,
    /// (positions moved, forces) for `div_m`.
    moved: Vec<Vec3>,
    unit: Vec<Vec3>,
    column: Vec<Vec3>,
}

/// The relative step of [`MobilityOperator::div_m`]'s central differences [dx]: small
/// against the kernel's smoothness scale (dx), large against round-off (error ~1e-11).
pub const DIV_M_STEP: f64 = 1e-5;

impl MobilityOperator {
    /// The operator for `kernel` on a mesh of `cells` nodes of spacing `dx` [nm], viscosity
    /// `viscosity` [amu nm^-1 ns^-1], in the frame of total strain `strain` (|strain| > 1/2
    /// remapped as a run would, which needs N1 a multiple of N3).
    pub fn new(
        kernel: KernelKind,
        cells: [usize; 3],
        dx: f64,
        viscosity: f64,
        strain: f64,
    ) -> Result<Self, ParamError> {
        let err = |param, message: String| Err(ParamError { param, message });
        if let Some(n) = cells.iter().find(|&&n| n < kernel.width()) {
            return err(
                "cells",
                format!(
                    "{n} is too small; the {}-point kernel \"{}\" needs at least {} nodes per axis",
                    kernel.width(),
                    kernel.name(),
                    kernel.width()
                ),
            );
        }
        if cells.iter().any(|&n| n > 1 << 14) {
            return err("cells", format!("{cells:?}: at most 16384 nodes per axis"));
        }
        if !(dx.is_finite() && dx > 0.0) {
            return err("dx", format!("{dx} must be a finite number > 0 [nm]"));
        }
        if !(viscosity.is_finite() && viscosity > 0.0) {
            return err(
                "viscosity",
                format!("{viscosity} must be a finite number > 0 [amu nm^-1 ns^-1]"),
            );
        }
        if !strain.is_finite() {
            return err("strain", format!("{strain} must be a finite number"));
        }
        let grid = Grid::new(cells, dx);
        let mut frame_strain = strain;
        if strain.abs() > 0.5 {
            let Some(mut frame) = ShearFrame::new(grid) else {
                return err(
                    "strain",
                    format!(
                        "{strain} needs a remap, which needs N1 a multiple of N3 (cells \
                         {cells:?}); give |strain| <= 1/2 or such a mesh"
                    ),
                );
            };
            frame.update(strain);
            frame_strain = frame.frame_strain(strain);
        }
        let hydro = bind_quasi_steady(kernel, grid, viscosity).map_err(|e| ParamError {
            param: "cells",
            message: format!("{cells:?}: {e}"),
        })?;
        Ok(MobilityOperator {
            hydro,
            kernel,
            grid,
            viscosity,
            frame_strain,
            cell: Cell::new(grid.lengths(), frame_strain),
            timers: StageTimers::default(),
            moved: Vec::new(),
            unit: Vec::new(),
            column: Vec::new(),
        })
    }

    pub fn kernel(&self) -> KernelKind {
        self.kernel
    }
    pub fn grid(&self) -> Grid {
        self.grid
    }
    pub fn viscosity(&self) -> f64 {
        self.viscosity
    }
    /// The strain of the frame the operator works in (in [-c/2, c/2]).
    pub fn frame_strain(&self) -> f64 {
        self.frame_strain
    }
    pub fn cell(&self) -> &Cell {
        &self.cell
    }

    /// The kernel's hydrodynamic radius [nm] (the infinite-domain radius of its cell-averaged
    /// self mobility, docs/physics.md's kernel table).
    pub fn hydrodynamic_radius(&self) -> f64 {
        self.kernel.hydrodynamic_radius() * self.grid.dx
    }

    /// out = H F: the velocity of each particle under the forces [nm/ns].
    pub fn mdot(&mut self, positions: &[Vec3], forces: &[Vec3], out: &mut [Vec3]) {
        self.hydro.solve(
            Solve::new(positions, &self.cell, Some(forces), 1.0, None),
            out,
            &mut self.timers,
        );
    }

    /// out = H^(1/2) W: a Gaussian sample of covariance H, the method's own Fourier-space
    /// draw (a step's noise over 2 k_B T dt = 1), keyed by `seed` and `step`: the same
    /// (seed, step) give the same sample, whatever the thread count.
    pub fn sqrt_mdot_w(&mut self, positions: &[Vec3], seed: u64, step: u64, out: &mut [Vec3]) {
        let noise = StepNoise::new(Streams::new(seed), step, 0.5);
        self.hydro.solve(
            Solve::new(positions, &self.cell, None, 1.0, Some(noise)),
            out,
            &mut self.timers,
        );
    }

    /// out = div_X H (component a of particle i: sum over j, b of dH_(ia,jb)/dX_(jb)), by
    /// central differences of step [`DIV_M_STEP`] dx: 6M applications of H. Zero on a
    /// translation-invariant mesh for one particle only up to the kernel's variation in a
    /// cell; this is what the thermal drift k_B T div_X H of a run estimates by random
    /// finite differences.
    pub fn div_m(&mut self, positions: &[Vec3], out: &mut [Vec3]) {
        let m = positions.len();
        let h = DIV_M_STEP * self.grid.dx;
        self.moved.clear();
        self.moved.extend_from_slice(positions);
        self.unit.clear();
        self.unit.resize(m, [0.0; 3]);
        self.column.clear();
        self.column.resize(m, [0.0; 3]);
        out.iter_mut().for_each(|o| *o = [0.0; 3]);
        let mut moved = std::mem::take(&mut self.moved);
        let mut unit = std::mem::take(&mut self.unit);
        let mut column = std::mem::take(&mut self.column);
        for j in 0..m {
            for b in 0..3 {
                unit[j][b] = 1.0;
                for sign in [1.0, -1.0] {
                    moved[j][b] = positions[j][b] + sign * h;
                    self.mdot(&moved, &unit, &mut column);
                    for (o, c) in out.iter_mut().zip(&column) {
                        for a in 0..3 {
                            o[a] += sign * c[a] / (2.0 * h);
                        }
                    }
                }
                moved[j][b] = positions[j][b];
                unit[j][b] = 0.0;
            }
        }
        self.moved = moved;
        self.unit = unit;
        self.column = column;
    }

    /// The dense 3M x 3M matrix (row 3i+a: particle i, component a).
    pub fn matrix(&mut self, positions: &[Vec3]) -> Vec<Vec<f64>> {
        mobility_matrix(self.hydro.as_mut(), positions, &self.cell)
    }
}

/// The 3M x 3M mobility H (row 3i+a: particle i, component a), column by column: the
/// displacement over a unit time of unit forces, without noise.
pub fn mobility_matrix(
    h: &mut dyn Hydrodynamics,
    positions: &[Vec3],
    cell: &Cell,
) -> Vec<Vec<f64>> {
    let m = positions.len();
    let mut out = vec![vec![0.0; 3 * m]; 3 * m];
    let mut f = vec![[0.0; 3]; m];
    let mut v = vec![[0.0; 3]; m];
    let mut t = StageTimers::default();
    for j in 0..m {
        for b in 0..3 {
            f[j][b] = 1.0;
            h.displace(positions, cell, Some(&f), 1.0, None, &mut v, &mut t);
            f[j][b] = 0.0;
            for (i, vi) in v.iter().enumerate() {
                for a in 0..3 {
                    out[3 * i + a][3 * j + b] = vi[a];
                }
            }
        }
    }
    out
}

/// Cell-averaged 6 pi mu dx mu_self on an N^3 mesh: midpoint rule over g^3 sub-cell offsets
/// (the self mobility is smooth and periodic in the offset, so this converges fast).
pub fn cell_averaged_self_mobility(kernel: KernelKind, n: usize, g: usize) -> f64 {
    let h = cell_averaged_mobility_tensor(kernel, n, g, 0.0);
    (h[0][0] + h[1][1] + h[2][2]) / 3.0
}

/// The self-mobility tensor of one particle on an N^3 mesh (dx = 1, mu = 1) at frame strain
/// `strain`, averaged over a g^3 lattice of positions in a cell, times 6 pi: the blob's
/// mobility as the frame deforms (PHYSICS-NOTES sec. 9; the isotropic value at s = 0 is
/// [`cell_averaged_self_mobility`]).
pub fn cell_averaged_mobility_tensor(
    kernel: KernelKind,
    n: usize,
    g: usize,
    strain: f64,
) -> [[f64; 3]; 3] {
    let grid = Grid::new([n, n, n], 1.0);
    let cell = Cell::new(grid.lengths(), strain);
    let mut qs = quasi_steady(kernel, grid, 1.0);
    let mut acc = [[0.0; 3]; 3];
    let mut v = [[0.0; 3]];
    let mut t = StageTimers::default();
    for i in 0..g {
        for j in 0..g {
            for k in 0..g {
                let q = [
                    3.0 + (i as f64 + 0.5) / g as f64,
                    3.0 + (j as f64 + 0.5) / g as f64,
                    3.0 + (k as f64 + 0.5) / g as f64,
                ];
                let x = cell.to_physical(q);
                for b in 0..3 {
                    let mut f = [[0.0; 3]];
                    f[0][b] = 1.0;
                    qs.displace(&[x], &cell, Some(&f), 1.0, None, &mut v, &mut t);
                    for a in 0..3 {
                        acc[a][b] += v[0][a];
                    }
                }
            }
        }
    }
    acc.map(|row| row.map(|h| 6.0 * PI * h / (g * g * g) as f64))
}

/// The strain average over a frame cycle, s in [-1/2, 1/2], of the diagonal of the blob's
/// cell-averaged mobility tensor (6 pi mu dx H), by Simpson's rule on [0, 1/2] (the diagonal
/// is even in s, H13 odd).
pub fn strain_averaged_mobility_diagonal(kernel: KernelKind, n: usize, g: usize) -> Vec3 {
    let nodes = 4;
    let mut acc = [0.0; 3];
    for k in 0..=nodes {
        let s = 0.5 * k as f64 / nodes as f64;
        let w = if k == 0 || k == nodes {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let h = cell_averaged_mobility_tensor(kernel, n, g, s);
        for a in 0..3 {
            acc[a] += w * h[a][a] / (3.0 * nodes as f64);
        }
    }
    acc
}

/// The relative-motion tensor H_rel = H11 + H22 - H12 - H21 of two particles a distance
/// `r` apart (paper sec. 7.1.1, fig. 7.1) on an N^3 mesh with dx = 1 and mu = 1, as its
/// (parallel, perpendicular) components along z = X2 - X1, averaged over `samples` random
/// orientations of z and positions of X1 in a cell (the rotations and sub-grid shifts of
/// the paper). Each sample is three solves with forces (-e_b, e_b), which give
/// v2 - v1 = H_rel e_b directly. Returns the sample means and their standard errors
/// (spread / sqrt(samples)), in units of 1/(mu dx).
pub fn pair_relative_tensor(
    kernel: KernelKind,
    n: usize,
    r: f64,
    samples: usize,
    streams: &Streams,
    key: u64,
) -> (Estimate, Estimate) {
    let grid = Grid::new([n, n, n], 1.0);
    let cell = Cell::new(grid.lengths(), 0.0);
    let mut qs = quasi_steady(kernel, grid, 1.0);
    let mut v = [[0.0; 3]; 2];
    let mut t = StageTimers::default();
    let (mut par, mut perp) = (Vec::with_capacity(samples), Vec::with_capacity(samples));
    for k in 0..samples {
        let mut rng = streams.rng(Purpose::Validation, key, k as u64);
        // uniform on the sphere: z = cos(theta) uniform, azimuth uniform
        let c = 2.0 * rng.uniform() - 1.0;
        let phi = 2.0 * PI * rng.uniform();
        let s = (1.0 - c * c).max(0.0).sqrt();
        let u = [s * phi.cos(), s * phi.sin(), c];
        let x1 = [rng.uniform(), rng.uniform(), rng.uniform()];
        let x2 = [x1[0] + r * u[0], x1[1] + r * u[1], x1[2] + r * u[2]];
        let mut h = [[0.0; 3]; 3];
        for b in 0..3 {
            let mut f = [[0.0; 3]; 2];
            f[0][b] = -1.0;
            f[1][b] = 1.0;
            qs.displace(&[x1, x2], &cell, Some(&f), 1.0, None, &mut v, &mut t);
            for a in 0..3 {
                h[a][b] = v[1][a] - v[0][a];
            }
        }
        let along: f64 = (0..3)
            .map(|a| (0..3).map(|b| u[a] * h[a][b] * u[b]).sum::<f64>())
            .sum();
        par.push(along);
        perp.push(0.5 * (h[0][0] + h[1][1] + h[2][2] - along));
    }
    (independent_mean(&par), independent_mean(&perp))
}

#[cfg(test)]
mod operator_tests {
    use super::*;

    fn operator() -> MobilityOperator {
        MobilityOperator::new(KernelKind::Peskin4, [12, 12, 12], 2.0, 0.7, 0.3).unwrap()
    }

    const AT: [Vec3; 3] = [[3.1, 5.7, 9.2], [8.4, 6.3, 10.9], [14.2, 20.5, 2.6]];

    /// H F from the operator equals the dense matrix times F to round-off; the matrix is
    /// symmetric (H = Gamma P L^-1 P Lambda with Gamma = Lambda^T, also sheared).
    #[test]
    fn mdot_is_the_matrix_and_the_matrix_is_symmetric() {
        let mut op = operator();
        let h = op.matrix(&AT);
        let f: Vec<Vec3> = vec![[1.0, -2.0, 0.5], [0.3, 0.7, -1.1], [-0.4, 0.2, 0.9]];
        let mut v = vec![[0.0; 3]; 3];
        op.mdot(&AT, &f, &mut v);
        let scale = h.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
        for i in 0..9 {
            let hf: f64 = (0..9).map(|j| h[i][j] * f[j / 3][j % 3]).sum();
            assert!((hf - v[i / 3][i % 3]).abs() < 1e-13 * scale * 4.0, "{i}");
            for j in 0..9 {
                assert!((h[i][j] - h[j][i]).abs() < 1e-13 * scale, "{i} {j}");
            }
        }
    }

    /// The sample's covariance is H: with K samples each entry's estimate has standard
    /// deviation sqrt((H_ii H_jj + H_ij^2) / K) (Gaussian fourth moments); every entry within
    /// 5 of those (a chance of about 6e-7 per entry, 45 entries). The same (seed, step) give
    /// the same sample; another step another.
    #[test]
    fn sqrt_mdot_w_has_covariance_h() {
        let mut op = operator();
        let at = &AT[..2];
        let h = op.matrix(at);
        let k = 3000;
        let mut cov = vec![vec![0.0; 6]; 6];
        let mut w = vec![[0.0; 3]; 2];
        for s in 0..k {
            op.sqrt_mdot_w(at, 17, s, &mut w);
            let x: Vec<f64> = w.iter().flatten().copied().collect();
            for i in 0..6 {
                for j in 0..6 {
                    cov[i][j] += x[i] * x[j] / k as f64;
                }
            }
        }
        for i in 0..6 {
            for j in 0..6 {
                let sd = ((h[i][i] * h[j][j] + h[i][j] * h[i][j]) / k as f64).sqrt();
                assert!(
                    (cov[i][j] - h[i][j]).abs() < 5.0 * sd,
                    "{i} {j}: {} vs {}",
                    cov[i][j],
                    h[i][j]
                );
            }
        }
        let (mut a, mut b) = (vec![[0.0; 3]; 2], vec![[0.0; 3]; 2]);
        op.sqrt_mdot_w(at, 17, 5, &mut a);
        op.sqrt_mdot_w(at, 17, 5, &mut b);
        assert_eq!(a, b);
        op.sqrt_mdot_w(at, 17, 6, &mut b);
        assert_ne!(a, b);
    }

    /// div_m against central differences of the dense matrix at a 100x larger step (1e-3
    /// dx): the two agree to that step's error, O(h) where a stencil crosses a join of the
    /// kernel's pieces (its second derivative jumps there): 1e-3 of the largest component.
    #[test]
    fn div_m_is_the_divergence_of_the_matrix() {
        let mut op = operator();
        let mut d = vec![[0.0; 3]; 3];
        op.div_m(&AT, &mut d);
        let step = 1e-3 * 2.0;
        let mut want = [[0.0; 3]; 3];
        for j in 0..3 {
            for b in 0..3 {
                let mut x = AT;
                x[j][b] += step;
                let hp = op.matrix(&x);
                x[j][b] -= 2.0 * step;
                let hm = op.matrix(&x);
                for i in 0..3 {
                    for a in 0..3 {
                        want[i][a] +=
                            (hp[3 * i + a][3 * j + b] - hm[3 * i + a][3 * j + b]) / (2.0 * step);
                    }
                }
            }
        }
        let h = op.matrix(&AT);
        let scale = h.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs())) / 2.0;
        let largest = want.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
        for i in 0..3 {
            for a in 0..3 {
                assert!(
                    (d[i][a] - want[i][a]).abs() < 1e-3 * largest,
                    "{i} {a}: {} vs {}",
                    d[i][a],
                    want[i][a]
                );
            }
        }
        // and it is not trivially zero: the self mobility varies in a cell
        assert!(largest > 1e-5 * scale, "{largest}");
    }

    /// Parameters that cannot be used name themselves.
    #[test]
    fn bad_parameters_are_named() {
        let e = |r: Result<MobilityOperator, ParamError>| r.err().unwrap().param;
        assert_eq!(
            e(MobilityOperator::new(
                KernelKind::Peskin4,
                [3, 8, 8],
                1.0,
                1.0,
                0.0
            )),
            "cells"
        );
        assert_eq!(
            e(MobilityOperator::new(
                KernelKind::Peskin4,
                [8, 8, 8],
                0.0,
                1.0,
                0.0
            )),
            "dx"
        );
        assert_eq!(
            e(MobilityOperator::new(
                KernelKind::Peskin4,
                [8, 8, 8],
                1.0,
                -1.0,
                0.0
            )),
            "viscosity"
        );
        assert_eq!(
            e(MobilityOperator::new(
                KernelKind::Peskin4,
                [8, 8, 6],
                1.0,
                1.0,
                0.9
            )),
            "strain"
        );
        let op = MobilityOperator::new(KernelKind::Peskin4, [8, 8, 8], 1.0, 1.0, 1.25).unwrap();
        assert!((op.frame_strain() - 0.25).abs() < 1e-15);
    }
}
