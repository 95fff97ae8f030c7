//! Real-to-complex 3-D FFT on the periodic mesh, planned once per mesh size (any N_i, not
//! only powers of two). Axis 1 (contiguous) uses `realfft`'s r2c/c2r; axes 2 and 3 use
//! `rustfft` on blocks of columns gathered into contiguous scratch, which keeps memory access
//! sequential. Conventions: forward is `X(n) = sum_m x(m) exp(-i 2 pi n.m / N)`, inverse is
//! unnormalised (forward then inverse multiplies by N1 N2 N3). Every line is transformed
//! independently, so results do not depend on the thread count.

use super::grid::Grid;
use rayon::prelude::*;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};
use std::cell::RefCell;
use std::sync::Arc;

/// What runs on a block of k3 columns between the axis-3 transforms: `(first column,
/// columns, [x, y, z] buffers)`, see [`Fft3::columns`].
pub type ColumnOp<'a> = dyn Fn(usize, usize, [&mut [Complex64]; 3]) + Sync + 'a;

/// Columns gathered per block on the strided axes (8 complex = 128 bytes per row).
const BLOCK: usize = 8;

/// What builds mesh row r = m2 + N2 m3 of three real fields for
/// [`Fft3::forward_axes12_rows`]: `(r, [x, y, z] rows of N1)`, false if the rows are zero.
pub type RowSource<'a> = dyn Fn(usize, [&mut [f64]; 3]) -> bool + Sync + 'a;

thread_local! {
    static SCRATCH: RefCell<Vec<Complex64>> = const { RefCell::new(Vec::new()) };
    static ROWS: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
}

/// Runs `f` with this thread's scratch of at least `len` values; the buffer grows once and is
/// reused, so the step loop does not allocate.
fn with_scratch<R>(len: usize, f: impl FnOnce(&mut [Complex64]) -> R) -> R {
    SCRATCH.with(|s| {
        let mut s = s.borrow_mut();
        if s.len() < len {
            s.resize(len, Complex64::new(0.0, 0.0));
        }
        f(&mut s[..len])
    })
}

/// Runs `f` with three rows of `n` reals of this thread's scratch (grown once, reused).
fn with_rows<R>(n: usize, f: impl FnOnce([&mut [f64]; 3]) -> R) -> R {
    ROWS.with(|b| {
        let mut b = b.borrow_mut();
        if b.len() < 3 * n {
            b.resize(3 * n, 0.0);
        }
        let (x, rest) = b[..3 * n].split_at_mut(n);
        let (y, z) = rest.split_at_mut(n);
        f([x, y, z])
    })
}

#[derive(Clone, Copy)]
struct SendPtr(*mut Complex64);
// SAFETY: used only to hand disjoint column blocks of one buffer to rayon tasks.
unsafe impl Send for SendPtr {}
unsafe impl Sync for SendPtr {}

impl SendPtr {
    // a method call makes closures capture the whole (Send) wrapper, not the raw field
    fn get(self) -> *mut Complex64 {
        self.0
    }
}

/// A planned 3-D real FFT for one mesh.
pub struct Fft3 {
    grid: Grid,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    forward_23: [Arc<dyn Fft<f64>>; 2],
    inverse_23: [Arc<dyn Fft<f64>>; 2],
    scratch_len: usize,
}

impl Fft3 {
    /// Plans the transforms for `grid` (done once per simulation).
    pub fn new(grid: Grid) -> Self {
        let [n1, n2, n3] = grid.n;
        let mut rp = RealFftPlanner::<f64>::new();
        let r2c = rp.plan_fft_forward(n1);
        let c2r = rp.plan_fft_inverse(n1);
        let mut cp = FftPlanner::<f64>::new();
        let forward_23 = [cp.plan_fft_forward(n2), cp.plan_fft_forward(n3)];
        let inverse_23 = [cp.plan_fft_inverse(n2), cp.plan_fft_inverse(n3)];
        let mut scratch_len = r2c.get_scratch_len().max(c2r.get_scratch_len());
        for (f, n) in forward_23
            .iter()
            .chain(inverse_23.iter())
            .zip([n2, n3, n2, n3])
        {
            scratch_len = scratch_len.max(BLOCK * n + f.get_inplace_scratch_len());
        }
        Fft3 {
            grid,
            r2c,
            c2r,
            forward_23,
            inverse_23,
            scratch_len,
        }
    }

    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// Forward transform of `real` (N values, used as scratch and left undefined) into
    /// `spectrum` (N1/2+1 by N2 by N3 modes).
    pub fn forward(&self, real: &mut [f64], spectrum: &mut [Complex64]) {
        self.forward_axes12(real, spectrum);
        self.axis3(spectrum, &*self.forward_23[1]);
    }

    /// Unnormalised inverse transform of `spectrum` (used as scratch) into `real`.
    pub fn inverse(&self, spectrum: &mut [Complex64], real: &mut [f64]) {
        self.axis3(spectrum, &*self.inverse_23[1]);
        self.inverse_axes21(spectrum, real);
    }

    /// The forward transform along axes 1 and 2 only: what [`Fft3::columns`] completes.
    pub fn forward_axes12(&self, real: &mut [f64], spectrum: &mut [Complex64]) {
        let [n1, _, _] = self.grid.n;
        let nh = self.grid.n1_half();
        assert_eq!(real.len(), self.grid.len());
        assert_eq!(spectrum.len(), self.grid.spectrum_len());
        let len = self.scratch_len;
        real.par_chunks_mut(n1)
            .zip(spectrum.par_chunks_mut(nh))
            .with_min_len(16)
            .for_each(|(r, c)| {
                with_scratch(len, |s| {
                    let need = self.r2c.get_scratch_len();
                    self.r2c
                        .process_with_scratch(r, c, &mut s[..need])
                        .expect("r2c buffer sizes are fixed at planning");
                })
            });
        self.axis2(spectrum, &*self.forward_23[0]);
    }

    /// The forward transform along axes 1 and 2 of three real fields given row by row by
    /// `rows` (built in cache just before each row's r2c, never stored as fields): the
    /// spectra of [`Fft3::forward_axes12`] of those fields. Rows reported zero are not
    /// transformed (their spectra are zero).
    pub fn forward_axes12_rows(&self, spec: &mut [Vec<Complex64>; 3], rows: &RowSource) {
        let [n1, _, _] = self.grid.n;
        let nh = self.grid.n1_half();
        for s in spec.iter() {
            assert_eq!(s.len(), self.grid.spectrum_len());
        }
        let len = self.scratch_len;
        let [sx, sy, sz] = spec;
        sx.par_chunks_mut(nh)
            .zip(sy.par_chunks_mut(nh))
            .zip(sz.par_chunks_mut(nh))
            .enumerate()
            .with_min_len(16)
            .for_each(|(r, ((cx, cy), cz))| {
                with_rows(n1, |[rx, ry, rz]| {
                    if !rows(r, [&mut *rx, &mut *ry, &mut *rz]) {
                        for c in [&mut *cx, &mut *cy, &mut *cz] {
                            c.fill(Complex64::new(0.0, 0.0));
                        }
                        return;
                    }
                    with_scratch(len, |s| {
                        let need = self.r2c.get_scratch_len();
                        for (row, c) in [(rx, cx), (ry, cy), (rz, cz)] {
                            self.r2c
                                .process_with_scratch(row, c, &mut s[..need])
                                .expect("r2c buffer sizes are fixed at planning");
                        }
                    })
                })
            });
        for s in spec.iter_mut() {
            self.axis2(s, &*self.forward_23[0]);
        }
    }

    /// The forward transform along axis 3 alone (after [`Fft3::forward_axes12`] or
    /// [`Fft3::forward_axes12_rows`]).
    pub fn forward_axis3(&self, spectrum: &mut [Complex64]) {
        assert_eq!(spectrum.len(), self.grid.spectrum_len());
        self.axis3(spectrum, &*self.forward_23[1]);
    }

    /// The inverse transform along axes 2 and 1 only, of a spectrum already transformed back
    /// along axis 3 (by [`Fft3::columns`]).
    pub fn inverse_axes21(&self, spectrum: &mut [Complex64], real: &mut [f64]) {
        assert_eq!(real.len(), self.grid.len());
        self.inverse_axis2(spectrum);
        self.inverse_axis1_rows(spectrum, real, &|_| true);
    }

    /// The inverse r2c along axis 1 of the rows r where `rows(r)`, of a spectrum transformed
    /// back along axes 3 and 2 (each row's spectrum is used as scratch).
    pub fn inverse_axis1_rows(
        &self,
        spectrum: &mut [Complex64],
        real: &mut [f64],
        rows: &(dyn Fn(usize) -> bool + Sync),
    ) {
        let [n1, _, _] = self.grid.n;
        let nh = self.grid.n1_half();
        let len = self.scratch_len;
        real.par_chunks_mut(n1)
            .zip(spectrum.par_chunks_mut(nh))
            .enumerate()
            .with_min_len(16)
            .for_each(|(i, (r, c))| {
                if !rows(i) {
                    return;
                }
                // A Hermitian spectrum makes these real; drop the round-off.
                c[0].im = 0.0;
                if n1 % 2 == 0 {
                    c[nh - 1].im = 0.0;
                }
                with_scratch(len, |s| {
                    let need = self.c2r.get_scratch_len();
                    self.c2r
                        .process_with_scratch(c, r, &mut s[..need])
                        .expect("c2r buffer sizes are fixed at planning");
                })
            });
    }

    /// The inverse transform along axis 2 alone (after [`Fft3::columns`]).
    pub fn inverse_axis2(&self, spectrum: &mut [Complex64]) {
        assert_eq!(spectrum.len(), self.grid.spectrum_len());
        self.axis2(spectrum, &*self.inverse_23[0]);
    }

    /// Row r = m2 + N2 m3 of the three fields, made by the inverse r2c along axis 1 from
    /// spectra transformed back along axes 3 and 2, in this thread's scratch, and handed to
    /// `f` (the spectra stay whole: each row's spectrum is copied first).
    pub(crate) fn inverse_axis1_row<R>(
        &self,
        spec: &[Vec<Complex64>; 3],
        r: usize,
        f: impl FnOnce([&[f64]; 3]) -> R,
    ) -> R {
        let n1 = self.grid.n[0];
        let nh = self.grid.n1_half();
        let len = self.scratch_len + nh;
        with_rows(n1, |[rx, ry, rz]| {
            with_scratch(len, |s| {
                let (c, s) = s.split_at_mut(nh);
                let need = self.c2r.get_scratch_len();
                for (out, sp) in [&mut *rx, &mut *ry, &mut *rz].into_iter().zip(spec) {
                    c.copy_from_slice(&sp[r * nh..(r + 1) * nh]);
                    // A Hermitian spectrum makes these real; drop the round-off.
                    c[0].im = 0.0;
                    if n1.is_multiple_of(2) {
                        c[nh - 1].im = 0.0;
                    }
                    self.c2r
                        .process_with_scratch(c, out, &mut s[..need])
                        .expect("c2r buffer sizes are fixed at planning");
                }
            });
            f([&*rx, &*ry, &*rz])
        })
    }

    /// Transforms along axis 2, plane by plane.
    fn axis2(&self, spec: &mut [Complex64], plan: &dyn Fft<f64>) {
        let [_, n2, _] = self.grid.n;
        let nh = self.grid.n1_half();
        let len = self.scratch_len;
        spec.par_chunks_mut(nh * n2).for_each(|p| {
            with_scratch(len, |s| {
                for c0 in (0..nh).step_by(BLOCK) {
                    let b = BLOCK.min(nh - c0);
                    // SAFETY: the plane slice is exclusively ours (c0 + b <= nh, n2 rows of
                    // nh). Safe indexing here (per-element bounds checks, or step_by
                    // iterators) measured 0.33 M instructions more per step at 36^3, 2 %
                    // of the step (callgrind, 120 steps of the default case).
                    unsafe { column_block(p.as_mut_ptr(), n2, nh, c0, b, plan, s) };
                }
            })
        });
    }

    /// Transforms along axis 3, by blocks of columns.
    fn axis3(&self, spec: &mut [Complex64], plan: &dyn Fft<f64>) {
        let [_, n2, n3] = self.grid.n;
        let plane = self.grid.n1_half() * n2;
        let len = self.scratch_len;
        let ptr = SendPtr(spec.as_mut_ptr());
        let blocks = plane.div_ceil(BLOCK);
        (0..blocks).into_par_iter().with_min_len(4).for_each(|bi| {
            let c0 = bi * BLOCK;
            let b = BLOCK.min(plane - c0);
            with_scratch(len, |s| {
                // SAFETY: blocks of columns are disjoint sets of elements.
                unsafe { column_block(ptr.get(), n3, plane, c0, b, plan, s) };
            })
        });
    }

    /// The axis-3 transforms of three spectra (transformed along axes 1 and 2) with `f`
    /// applied between forward and inverse, block of columns by block of columns while the
    /// block is in cache: `f(first, count, bufs)` gets columns first..first + count
    /// (c = k1 + (N1/2+1) k2), contiguous along k3, `bufs[component][j N3 + k3]`. With
    /// `load == false` the spectra are not read (nor transformed forward): `f` writes them.
    /// Saves two sweeps over the three spectra against forward, a pass, then inverse.
    pub fn columns(&self, spec: &mut [Vec<Complex64>; 3], load: bool, f: &ColumnOp) {
        let plans = (&*self.forward_23[1], &*self.inverse_23[1]);
        column_blocks(self.grid, spec, load, Some(plans), f);
    }
}

/// Gathers blocks of k3 columns of three spectra into contiguous scratch (if `load`), runs
/// the forward axis-3 transform of `transform` on them, `f`, the inverse, and scatters
/// them back; in parallel over blocks, each block alone (thread-count independent).
pub(crate) fn column_blocks(
    grid: Grid,
    spec: &mut [Vec<Complex64>; 3],
    load: bool,
    transform: Option<(&dyn Fft<f64>, &dyn Fft<f64>)>,
    f: &ColumnOp,
) {
    let [_, n2, n3] = grid.n;
    let plane = grid.n1_half() * n2;
    for s in spec.iter() {
        assert_eq!(s.len(), grid.spectrum_len());
    }
    let fft_scratch = transform.map_or(0, |(a, b)| {
        a.get_inplace_scratch_len().max(b.get_inplace_scratch_len())
    });
    let len = 3 * BLOCK * n3 + fft_scratch;
    let ptrs = [0, 1, 2].map(|i| SendPtr(spec[i].as_mut_ptr()));
    let blocks = plane.div_ceil(BLOCK);
    (0..blocks).into_par_iter().with_min_len(2).for_each(|bi| {
        let c0 = bi * BLOCK;
        let b = BLOCK.min(plane - c0);
        with_scratch(len, |s| {
            let (bufs, fs) = s.split_at_mut(3 * BLOCK * n3);
            let (bx, rest) = bufs.split_at_mut(BLOCK * n3);
            let (by, bz) = rest.split_at_mut(BLOCK * n3);
            let mut bufs = [&mut bx[..b * n3], &mut by[..b * n3], &mut bz[..b * n3]];
            for (buf, p) in bufs.iter_mut().zip(ptrs) {
                if load {
                    // SAFETY: blocks of columns are disjoint sets of elements.
                    unsafe { gather(p.get(), n3, plane, c0, b, buf) };
                    if let Some((fwd, _)) = transform {
                        fwd.process_with_scratch(buf, &mut fs[..fwd.get_inplace_scratch_len()]);
                    }
                }
            }
            let [bx, by, bz] = bufs;
            f(c0, b, [&mut *bx, &mut *by, &mut *bz]);
            for (buf, p) in [bx, by, bz].into_iter().zip(ptrs) {
                if let Some((_, inv)) = transform {
                    inv.process_with_scratch(buf, &mut fs[..inv.get_inplace_scratch_len()]);
                }
                // SAFETY: as above.
                unsafe { scatter(p.get(), n3, plane, c0, b, buf) };
            }
        })
    });
}

/// Copies `b` adjacent columns from column `c0` of a `rows` x `stride` row-major block at
/// `base` into `buf` (column j at `buf[j rows..]`).
///
/// # Safety
/// `base` must be valid for `rows * stride` elements, `c0 + b <= stride`, and no other thread
/// may write these columns meanwhile.
unsafe fn gather(
    base: *const Complex64,
    rows: usize,
    stride: usize,
    c0: usize,
    b: usize,
    buf: &mut [Complex64],
) {
    debug_assert!(c0 + b <= stride);
    for r in 0..rows {
        let row = base.add(r * stride + c0);
        for j in 0..b {
            buf[j * rows + r] = *row.add(j);
        }
    }
}

/// The inverse of [`gather`].
///
/// # Safety
/// As for [`gather`], and no other thread may touch these columns meanwhile.
unsafe fn scatter(
    base: *mut Complex64,
    rows: usize,
    stride: usize,
    c0: usize,
    b: usize,
    buf: &[Complex64],
) {
    debug_assert!(c0 + b <= stride);
    for r in 0..rows {
        let row = base.add(r * stride + c0);
        for j in 0..b {
            *row.add(j) = buf[j * rows + r];
        }
    }
}

/// Transforms `b` adjacent columns starting at column `c0` of a `rows` x `stride` row-major
/// block at `base`, via contiguous scratch.
///
/// # Safety
/// `base` must be valid for `rows * stride` elements, `c0 + b <= stride`, and no other thread
/// may touch these columns meanwhile.
unsafe fn column_block(
    base: *mut Complex64,
    rows: usize,
    stride: usize,
    c0: usize,
    b: usize,
    fft: &dyn Fft<f64>,
    scratch: &mut [Complex64],
) {
    let (buf, fs) = scratch.split_at_mut(BLOCK * rows);
    let buf = &mut buf[..b * rows];
    gather(base, rows, stride, c0, b, buf);
    let need = fft.get_inplace_scratch_len();
    fft.process_with_scratch(buf, &mut fs[..need]);
    scatter(base, rows, stride, c0, b, buf);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::grid::signed_wavenumber;

    /// Against a naive DFT on a small non-cubic mesh with odd and even sizes.
    #[test]
    fn matches_naive_dft_and_round_trips() {
        for n in [[5, 4, 6], [4, 7, 3], [6, 6, 6]] {
            let grid = Grid::new(n, 1.0);
            let fft = Fft3::new(grid);
            let x: Vec<f64> = (0..grid.len())
                .map(|i| ((i * 7919 % 101) as f64 / 101.0) - 0.4)
                .collect();
            let mut work = x.clone();
            let mut spec = vec![Complex64::new(0.0, 0.0); grid.spectrum_len()];
            fft.forward(&mut work, &mut spec);
            let nh = grid.n1_half();
            for k3 in 0..n[2] {
                for k2 in 0..n[1] {
                    for k1 in 0..nh {
                        let mut acc = Complex64::new(0.0, 0.0);
                        for m3 in 0..n[2] {
                            for m2 in 0..n[1] {
                                for m1 in 0..n[0] {
                                    let ph = -2.0
                                        * std::f64::consts::PI
                                        * ((k1 * m1) as f64 / n[0] as f64
                                            + (k2 * m2) as f64 / n[1] as f64
                                            + (k3 * m3) as f64 / n[2] as f64);
                                    acc += x[grid.index([m1, m2, m3])]
                                        * Complex64::from_polar(1.0, ph);
                                }
                            }
                        }
                        let got = spec[k1 + nh * (k2 + n[1] * k3)];
                        assert!((got - acc).norm() < 1e-10, "{n:?} {k1} {k2} {k3}");
                    }
                }
            }
            let mut back = vec![0.0; grid.len()];
            fft.inverse(&mut spec, &mut back);
            let scale = 1.0 / grid.len() as f64;
            for (a, b) in x.iter().zip(&back) {
                assert!((a - b * scale).abs() < 1e-12);
            }
            let _ = signed_wavenumber(1, n[0]);
        }
    }
}
