//! The mobility of the discrete method as a tool (paper sec. 7.1, fig. 7.1): the dense
//! 3M x 3M matrix H for given positions, the cell-averaged self mobility of one blob, and
//! the pair relative-motion tensor averaged over orientations and sub-grid positions. All go
//! through the same displacement solve the time step uses (unit forces over a unit time, no
//! noise), so what they report is what the dynamics uses.

use super::{FluidParams, Hydrodynamics, Regime};
use crate::geom::{Cell, Vec3};
use crate::kernel::KernelKind;
use crate::mesh::Grid;
use crate::noise::{Purpose, Streams};
use crate::rheology::{independent_mean, Estimate};
use crate::timers::StageTimers;
use std::f64::consts::PI;

/// Regime II on `grid` with `kernel` and viscosity `mu` (no temperature: no noise is drawn).
pub fn quasi_steady(kernel: KernelKind, grid: Grid, mu: f64) -> Box<dyn Hydrodynamics> {
    let fluid = FluidParams {
        viscosity: mu,
        density: 1.0,
        temperature: 0.0,
        fluctuations: false,
    };
    Regime::QuasiSteady
        .bind(kernel, grid, &fluid)
        .expect("the mesh's fields fit in memory")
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
