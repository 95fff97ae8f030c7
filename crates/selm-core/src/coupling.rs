//! Eulerian-Lagrangian coupling of the immersed-boundary method (paper eqs. 3.10-3.11):
//! spreading `Lambda` (force density f_m = sum_j F_j w_m(X_j)) and interpolation `Gamma`
//! ((Gamma u)_j = sum_m w_m(X_j) u_m dx^3), with periodic wrap, evaluated in sheared-frame
//! coordinates. By construction Gamma = Lambda^T dx^3 (eq. 3.7) and
//! sum_m f_m dx^3 = sum_j F_j (eq. 3.5).
//!
//! Spreading runs in parallel over slabs of m3 planes; every task visits the particles in
//! order and adds only into its own slab, so each node sums its contributions in particle
//! order whatever the thread count (no races, bit-identical results).

use crate::geom::{Cell, Vec3};
use crate::kernel::Kernel;
use crate::mesh::Grid;
use rayon::prelude::*;
use std::marker::PhantomData;

/// Node indices (wrapped) and 1-D weights of one particle's 4x4x4 stencil.
#[derive(Clone, Copy, Debug, Default)]
struct Stencil {
    idx: [[usize; 4]; 3],
    w: [[f64; 4]; 3],
}

/// Spreading and interpolation for a set of particles with kernel `K`.
pub struct Coupling<K: Kernel> {
    grid: Grid,
    stencils: Vec<Stencil>,
    _kernel: PhantomData<K>,
}

impl<K: Kernel> Coupling<K> {
    pub fn new(grid: Grid) -> Self {
        const {
            assert!(
                K::SUPPORT == 4,
                "the coupling is written for 4-point kernels"
            )
        };
        Coupling {
            grid,
            stencils: Vec::new(),
            _kernel: PhantomData,
        }
    }

    /// Recomputes the stencils for `positions` (physical x) in the frame of `cell`.
    /// Allocates only when the particle count grows.
    pub fn update(&mut self, positions: &[Vec3], cell: &Cell) {
        let grid = self.grid;
        self.stencils.resize(positions.len(), Stencil::default());
        self.stencils
            .par_iter_mut()
            .zip(positions.par_iter())
            .with_min_len(256)
            .for_each(|(st, x)| {
                let q = cell.to_frame(*x);
                for a in 0..3 {
                    let t = q[a] / grid.dx;
                    let fl = t.floor();
                    let n = grid.n[a] as i64;
                    let first = (fl as i64 - 1).rem_euclid(n) as usize;
                    st.w[a] = K::weights(t - fl);
                    for k in 0..4 {
                        let m = first + k;
                        st.idx[a][k] = if m >= grid.n[a] { m - grid.n[a] } else { m };
                    }
                }
            });
    }

    pub fn len(&self) -> usize {
        self.stencils.len()
    }
    pub fn is_empty(&self) -> bool {
        self.stencils.is_empty()
    }

    /// f = Lambda F: overwrites the three component fields with the force density.
    pub fn spread(&self, forces: &[Vec3], field: &mut [Vec<f64>; 3]) {
        assert_eq!(forces.len(), self.stencils.len());
        let [n1, n2, n3] = self.grid.n;
        let plane = n1 * n2;
        let inv_vol = 1.0 / self.grid.cell_volume();
        let slab = n3.div_ceil(4 * rayon::current_num_threads().max(1)).max(1);
        let [fx, fy, fz] = field;
        fx.par_chunks_mut(slab * plane)
            .zip(fy.par_chunks_mut(slab * plane))
            .zip(fz.par_chunks_mut(slab * plane))
            .enumerate()
            .for_each(|(si, ((gx, gy), gz))| {
                gx.fill(0.0);
                gy.fill(0.0);
                gz.fill(0.0);
                let z0 = si * slab;
                let z1 = z0 + gx.len() / plane;
                for (st, f) in self.stencils.iter().zip(forces) {
                    for k3 in 0..4 {
                        let m3 = st.idx[2][k3];
                        if m3 < z0 || m3 >= z1 {
                            continue;
                        }
                        let w3 = st.w[2][k3] * inv_vol;
                        let off3 = (m3 - z0) * plane;
                        for k2 in 0..4 {
                            let w23 = w3 * st.w[1][k2];
                            let off = off3 + st.idx[1][k2] * n1;
                            for k1 in 0..4 {
                                let w = w23 * st.w[0][k1];
                                let i = off + st.idx[0][k1];
                                gx[i] += w * f[0];
                                gy[i] += w * f[1];
                                gz[i] += w * f[2];
                            }
                        }
                    }
                }
            });
    }

    /// out_j = (Gamma u)_j = sum_m w_m(X_j) u_m dx^3.
    pub fn interpolate(&self, field: &[Vec<f64>; 3], out: &mut [Vec3]) {
        assert_eq!(out.len(), self.stencils.len());
        let n1 = self.grid.n[0];
        let plane = n1 * self.grid.n[1];
        out.par_iter_mut()
            .zip(self.stencils.par_iter())
            .with_min_len(64)
            .for_each(|(o, st)| {
                let mut acc = [0.0; 3];
                for k3 in 0..4 {
                    let off3 = st.idx[2][k3] * plane;
                    for k2 in 0..4 {
                        let w23 = st.w[2][k3] * st.w[1][k2];
                        let off = off3 + st.idx[1][k2] * n1;
                        for k1 in 0..4 {
                            let w = w23 * st.w[0][k1];
                            let i = off + st.idx[0][k1];
                            acc[0] += w * field[0][i];
                            acc[1] += w * field[1][i];
                            acc[2] += w * field[2][i];
                        }
                    }
                }
                *o = acc;
            });
    }
}
