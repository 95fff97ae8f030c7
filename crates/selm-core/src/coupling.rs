//! Eulerian-Lagrangian coupling of the immersed-boundary method (paper eqs. 3.10-3.11):
//! spreading `Lambda` (force density f_m = sum_j F_j w_m(X_j)) and interpolation `Gamma`
//! ((Gamma u)_j = sum_m w_m(X_j) u_m dx^3), with periodic wrap, evaluated in sheared-frame
//! coordinates. By construction Gamma = Lambda^T dx^3 (eq. 3.7) and
//! sum_m f_m dx^3 = sum_j F_j (eq. 3.5).
//!
//! Spreading runs in parallel over slabs of m3 planes; every task visits the particles in
//! order and adds only into its own slab, so each node sums its contributions in particle
//! order whatever the thread count (no races, bit-identical results). Where the particles
//! are few against the mesh rows, [`Coupling::update`] also sorts their stencils' rows
//! (m2, m3) into a row index, and [`Coupling::spread_row`] builds one mesh row of the force
//! density at a time (in the same particle order, so with the same bits): the FFT then
//! takes each row from cache as it transforms it, and the three force fields are neither
//! zeroed nor written (see [`crate::mesh::Fft3::forward_axes12_rows`]).

use crate::geom::{Cell, Vec3};
use crate::kernel::Kernel;
use crate::mesh::Grid;
use rayon::prelude::*;
use std::marker::PhantomData;

/// Node indices (wrapped) and 1-D weights of one particle's W x W x W stencil.
#[derive(Clone, Copy, Debug)]
struct Stencil<const W: usize> {
    idx: [[usize; W]; 3],
    w: [[f64; W]; 3],
}

impl<const W: usize> Default for Stencil<W> {
    fn default() -> Self {
        Stencil {
            idx: [[0; W]; 3],
            w: [[0.0; W]; 3],
        }
    }
}

/// One particle's part of one mesh row: the row's stencil indices k2, k3.
#[derive(Clone, Copy, Debug, Default)]
struct RowEntry {
    particle: u32,
    k2: u8,
    k3: u8,
}

/// The stencil rows of all particles, by mesh row m2 + N2 m3: `entries[start[r]..start[r+1]]`
/// in particle order (and k3, k2 order within a particle, as [`Coupling::spread`] visits
/// them). Built only while the particles are few enough (see [`Coupling::rows_indexed`]).
#[derive(Debug, Default)]
struct RowIndex {
    /// Off: always spread and interpolate whole fields (tests compare the two ways).
    disabled: bool,
    valid: bool,
    start: Vec<u32>,
    entries: Vec<RowEntry>,
    /// The entry of particle p's stencil row (k2, k3): `slot[W^2 p + W k3 + k2]`.
    slot: Vec<u32>,
    /// Row-by-row interpolation's products w u, W (k1) per entry, in entry order: the
    /// products of row r are the contiguous range `W start[r] .. W start[r+1]`, so the rows
    /// are handed disjoint slices of it (see [`Coupling::interpolate_rows`]).
    terms: Vec<Vec3>,
}

/// Row-by-row spreading pays for its sort when a row holds few stencil rows: up to this
/// many per mesh row on average (W^2 per particle).
const ROW_INDEX_FILL: usize = 4;

/// Rows per task of the parallel row-by-row interpolation.
const ROWS_PER_TASK: usize = 16;

/// Spreading and interpolation for a set of particles with kernel `K` of width `W`.
pub struct Coupling<K: Kernel<W>, const W: usize> {
    grid: Grid,
    stencils: Vec<Stencil<W>>,
    rows: RowIndex,
    _kernel: PhantomData<K>,
}

impl<K: Kernel<W>, const W: usize> Coupling<K, W> {
    pub fn new(grid: Grid) -> Self {
        const {
            assert!(
                W <= u8::MAX as usize,
                "stencil indices k2, k3 are kept in a byte"
            )
        };
        Coupling {
            grid,
            stencils: Vec::new(),
            rows: RowIndex::default(),
            _kernel: PhantomData,
        }
    }

    /// Room for the stencils of `particles` particles (and their row index, where they
    /// are few enough to be indexed), reserved fallibly: the steps then allocate nothing.
    pub fn reserve(&mut self, particles: usize) -> Result<(), crate::error::SimError> {
        let oom = |what: &'static str, bytes: usize| crate::error::SimError::OutOfMemory {
            what,
            bytes: bytes as u64,
        };
        self.stencils
            .try_reserve_exact(particles.saturating_sub(self.stencils.len()))
            .map_err(|_| {
                oom(
                    "the stencils",
                    particles * std::mem::size_of::<Stencil<W>>(),
                )
            })?;
        let [_, n2, n3] = self.grid.n;
        if W * W * particles <= ROW_INDEX_FILL * n2 * n3 {
            let e = W * W * particles;
            let terms = W * e;
            self.rows
                .entries
                .try_reserve_exact(e.saturating_sub(self.rows.entries.len()))
                .and_then(|_| {
                    self.rows
                        .slot
                        .try_reserve_exact(e.saturating_sub(self.rows.slot.len()))
                })
                .and_then(|_| {
                    self.rows
                        .terms
                        .try_reserve_exact(terms.saturating_sub(self.rows.terms.len()))
                })
                .map_err(|_| oom("the row index", terms * 24))?;
        }
        Ok(())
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
                    let (first, w) = K::stencil(q[a] / grid.dx);
                    let n = grid.n[a] as i64;
                    let first = first.rem_euclid(n) as usize;
                    st.w[a] = w;
                    for k in 0..W {
                        // a stencil wider than the axis wraps more than once
                        let mut m = first + k;
                        while m >= grid.n[a] {
                            m -= grid.n[a];
                        }
                        st.idx[a][k] = m;
                    }
                }
            });
        self.index_rows();
    }

    /// Sorts the stencils' rows by mesh row (a stable counting sort, in particle order), if
    /// the particles are few enough; allocates only when the counts grow.
    fn index_rows(&mut self) {
        let [_, n2, n3] = self.grid.n;
        let rows = n2 * n3;
        let ix = &mut self.rows;
        ix.valid = !ix.disabled
            && W * W * self.stencils.len() <= ROW_INDEX_FILL * rows
            && W * W * self.stencils.len() <= u32::MAX as usize;
        if !ix.valid {
            return;
        }
        ix.start.clear();
        ix.start.resize(rows + 1, 0);
        let row_of = |st: &Stencil<W>, k2: usize, k3: usize| st.idx[1][k2] + n2 * st.idx[2][k3];
        for st in &self.stencils {
            for k3 in 0..W {
                for k2 in 0..W {
                    ix.start[row_of(st, k2, k3) + 1] += 1;
                }
            }
        }
        for r in 0..rows {
            ix.start[r + 1] += ix.start[r];
        }
        // entries, slots and products are all overwritten before they are read (every
        // entry is in the row it reaches): sized, not cleared
        let m = self.stencils.len();
        ix.entries.resize(W * W * m, RowEntry::default());
        ix.slot.resize(W * W * m, 0);
        ix.terms.resize(W * W * W * m, [0.0; 3]);
        // fill from the row starts, bumping a cursor per row (start[r] itself, restored
        // after by shifting the ends back)
        for (p, st) in self.stencils.iter().enumerate() {
            for k3 in 0..W {
                for k2 in 0..W {
                    let r = row_of(st, k2, k3);
                    ix.entries[ix.start[r] as usize] = RowEntry {
                        particle: p as u32,
                        k2: k2 as u8,
                        k3: k3 as u8,
                    };
                    ix.slot[W * W * p + W * k3 + k2] = ix.start[r];
                    ix.start[r] += 1;
                }
            }
        }
        for r in (1..=rows).rev() {
            ix.start[r] = ix.start[r - 1];
        }
        ix.start[0] = 0;
    }

    /// Whether to index the rows where the particles are few (from the next
    /// [`Coupling::update`]; on by default). Off, every step spreads and interpolates whole
    /// fields: the same bits, slower; for benchmarks that separate the particles' own cost.
    pub fn set_row_index(&mut self, on: bool) {
        self.rows.disabled = !on;
    }

    /// Whether [`Coupling::spread_row`] may be used (the rows are indexed).
    pub(crate) fn rows_indexed(&self) -> bool {
        self.rows.valid
    }

    /// Mesh row r = m2 + N2 m3 of f = Lambda F into `out` (three rows of N1, overwritten);
    /// false (and `out` zero) where no stencil reaches the row. The same sums in the same
    /// order as [`Coupling::spread`], so the same bits. Needs [`Coupling::rows_indexed`].
    pub(crate) fn spread_row(&self, forces: &[Vec3], r: usize, out: [&mut [f64]; 3]) -> bool {
        self.spread_row_into::<false>(forces, r, out)
    }

    /// As [`Coupling::spread_row`], adding to `out` instead of overwriting it.
    pub(crate) fn spread_row_add(&self, forces: &[Vec3], r: usize, out: [&mut [f64]; 3]) -> bool {
        self.spread_row_into::<true>(forces, r, out)
    }

    fn spread_row_into<const ADD: bool>(
        &self,
        forces: &[Vec3],
        r: usize,
        out: [&mut [f64]; 3],
    ) -> bool {
        assert!(self.rows.valid, "spread_row needs the row index");
        assert_eq!(forces.len(), self.stencils.len());
        let inv_vol = 1.0 / self.grid.cell_volume();
        let [gx, gy, gz] = out;
        if !ADD {
            gx.fill(0.0);
            gy.fill(0.0);
            gz.fill(0.0);
        }
        let range = self.rows.start[r] as usize..self.rows.start[r + 1] as usize;
        let any = !range.is_empty();
        for e in &self.rows.entries[range] {
            let st = &self.stencils[e.particle as usize];
            let f = forces[e.particle as usize];
            let w3 = st.w[2][e.k3 as usize] * inv_vol;
            let w23 = w3 * st.w[1][e.k2 as usize];
            for k1 in 0..W {
                let w = w23 * st.w[0][k1];
                let i = st.idx[0][k1];
                gx[i] += w * f[0];
                gy[i] += w * f[1];
                gz[i] += w * f[2];
            }
        }
        any
    }

    pub fn len(&self) -> usize {
        self.stencils.len()
    }
    pub fn is_empty(&self) -> bool {
        self.stencils.is_empty()
    }

    /// f = Lambda F: overwrites the three component fields with the force density.
    pub fn spread(&self, forces: &[Vec3], field: &mut [Vec<f64>; 3]) {
        self.spread_into::<false>(forces, field)
    }

    /// f += Lambda F: adds the force density to the three component fields.
    pub fn spread_add(&self, forces: &[Vec3], field: &mut [Vec<f64>; 3]) {
        self.spread_into::<true>(forces, field)
    }

    fn spread_into<const ADD: bool>(&self, forces: &[Vec3], field: &mut [Vec<f64>; 3]) {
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
                if !ADD {
                    gx.fill(0.0);
                    gy.fill(0.0);
                    gz.fill(0.0);
                }
                let z0 = si * slab;
                let z1 = z0 + gx.len() / plane;
                for (st, f) in self.stencils.iter().zip(forces) {
                    for k3 in 0..W {
                        let m3 = st.idx[2][k3];
                        if m3 < z0 || m3 >= z1 {
                            continue;
                        }
                        let w3 = st.w[2][k3] * inv_vol;
                        let off3 = (m3 - z0) * plane;
                        for k2 in 0..W {
                            let w23 = w3 * st.w[1][k2];
                            let off = off3 + st.idx[1][k2] * n1;
                            for k1 in 0..W {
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

    /// out_j = (Gamma u)_j row by row, where the rows are indexed: each mesh row r a stencil
    /// reaches is made by `make_row(r, visit)` (which calls `visit` with the row's three
    /// components of u), its products w u kept, and the products summed per particle in
    /// the order of [`Coupling::interpolate`] (k3, k2, k1), so with its bits. Rows are
    /// made in parallel, each task holding its rows' products as a slice of its own.
    pub(crate) fn interpolate_rows<F>(&mut self, make_row: &F, out: &mut [Vec3])
    where
        F: Fn(usize, &mut dyn FnMut([&[f64]; 3])) + Sync,
    {
        assert!(self.rows.valid, "interpolate_rows needs the row index");
        assert_eq!(out.len(), self.stencils.len());
        let RowIndex {
            start,
            entries,
            slot,
            terms,
            ..
        } = &mut self.rows;
        let (start, entries, stencils) = (&*start, &*entries, &self.stencils);
        let rows = start.len() - 1;
        let used = W * start[rows] as usize;
        rayon::iter::split((0..rows, &mut terms[..used]), |(range, t)| {
            if range.len() <= ROWS_PER_TASK {
                return ((range, t), None);
            }
            let mid = range.start + range.len() / 2;
            let cut = W * (start[mid] - start[range.start]) as usize;
            let (a, b) = t.split_at_mut(cut);
            ((range.start..mid, a), Some((mid..range.end, b)))
        })
        .for_each(|(range, t)| {
            let base = start[range.start] as usize;
            for r in range {
                let (a, b) = (start[r] as usize, start[r + 1] as usize);
                if a == b {
                    continue;
                }
                let products = &mut t[W * (a - base)..W * (b - base)];
                make_row(r, &mut |u| {
                    for (e, p) in entries[a..b].iter().zip(products.chunks_exact_mut(W)) {
                        let st = &stencils[e.particle as usize];
                        let w23 = st.w[2][e.k3 as usize] * st.w[1][e.k2 as usize];
                        for k1 in 0..W {
                            let w = w23 * st.w[0][k1];
                            let i = st.idx[0][k1];
                            p[k1] = [w * u[0][i], w * u[1][i], w * u[2][i]];
                        }
                    }
                });
            }
        });
        let terms = &*terms;
        out.par_iter_mut()
            .enumerate()
            .with_min_len(64)
            .for_each(|(p, o)| {
                let mut acc = [0.0; 3];
                for k3 in 0..W {
                    for k2 in 0..W {
                        let e = slot[W * W * p + W * k3 + k2] as usize;
                        for t in &terms[W * e..W * e + W] {
                            acc[0] += t[0];
                            acc[1] += t[1];
                            acc[2] += t[2];
                        }
                    }
                }
                *o = acc;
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
                for k3 in 0..W {
                    let off3 = st.idx[2][k3] * plane;
                    for k2 in 0..W {
                        let w23 = st.w[2][k3] * st.w[1][k2];
                        let off = off3 + st.idx[1][k2] * n1;
                        for k1 in 0..W {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::Peskin4;
    use crate::mesh::Fft3;
    use rustfft::num_complex::Complex64;

    fn particles(m: usize, l: [f64; 3]) -> (Vec<Vec3>, Vec<Vec3>) {
        let h = |i: usize, a: usize| ((i * 7919 + a * 104_729) % 1009) as f64 / 1009.0;
        let x = (0..m)
            .map(|i| [h(i, 0) * l[0], h(i, 1) * l[1], h(i, 2) * l[2]])
            .collect();
        let f = (0..m)
            .map(|i| [h(i, 3) - 0.5, h(i, 4) - 0.5, h(i, 5) - 0.5])
            .collect();
        (x, f)
    }

    /// Row-by-row spreading gives the field spreading's bits at every node (meshes down to
    /// 4 nodes an axis, where a stencil covers a whole axis, and sheared cells), and the
    /// FFT fed by rows gives the spectra of the FFT of the spread fields.
    #[test]
    fn rows_spread_as_the_fields_do() {
        for (n, m, strain) in [
            ([8, 6, 10], 5, 0.0),
            ([4, 5, 4], 3, 0.3),
            ([7, 9, 6], 12, -0.4),
        ] {
            let grid = Grid::new(n, 1.3);
            let cell = Cell::new(grid.lengths(), strain);
            let (x, f) = particles(m, grid.lengths());
            let mut c = Coupling::<Peskin4, 4>::new(grid);
            c.update(&x, &cell);
            assert!(c.rows_indexed(), "{n:?}");
            let mut field: [Vec<f64>; 3] = std::array::from_fn(|_| vec![1.0; grid.len()]);
            c.spread(&f, &mut field);
            let mut touched = 0;
            for r in 0..n[1] * n[2] {
                let mut rows = [vec![7.0; n[0]], vec![7.0; n[0]], vec![7.0; n[0]]];
                let [rx, ry, rz] = &mut rows;
                let any = c.spread_row(&f, r, [rx, ry, rz]);
                touched += any as usize;
                for a in 0..3 {
                    let want = &field[a][r * n[0]..(r + 1) * n[0]];
                    assert!(any || want.iter().all(|&v| v == 0.0), "{n:?} row {r}");
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&rows[a]), bits(want), "{n:?} row {r} component {a}");
                }
            }
            assert!(touched > 0 && touched <= 16 * m, "{n:?}: {touched}");
            let fft = Fft3::new(grid);
            let z = vec![Complex64::new(0.0, 0.0); grid.spectrum_len()];
            let mut dense = [z.clone(), z.clone(), z.clone()];
            for (r, s) in field.iter_mut().zip(dense.iter_mut()) {
                fft.forward_axes12(r, s);
            }
            let mut by_rows = [z.clone(), z.clone(), z];
            fft.forward_axes12_rows(&mut by_rows, &|r, rows| c.spread_row(&f, r, rows));
            assert_eq!(by_rows, dense, "{n:?}");
        }
        // too many particles for the index: the field spreading alone
        let grid = Grid::new([4, 4, 4], 1.0);
        let (x, _) = particles(17, grid.lengths());
        let mut c = Coupling::<Peskin4, 4>::new(grid);
        c.update(&x, &Cell::new(grid.lengths(), 0.0));
        assert!(!c.rows_indexed());
    }
}
