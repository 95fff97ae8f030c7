//! Fourier symbols of the discrete Stokes operators in the deforming frame (PHYSICS-NOTES
//! sec. 3; paper eqs. 4.4-4.14, corrected) and the quasi-steady solve of Regime II (paper
//! sec. 7, eqs. 7.1-7.14), fused with the stochastic term in one pass over the modes:
//!
//!   disp_hat = a P f_hat / (mu lam) + b P xi_hat / sqrt(mu lam),
//!
//! with xi_hat drawn directly in Fourier space as the transform of unit white noise on the
//! mesh (Hermitian symmetry imposed), two complex normals per mode in the plane orthogonal to
//! d (which is all that P keeps), three real ones at the self-conjugate modes where d = 0.
//! The mode n = 0 is removed: a periodic cell carries no net force.

use crate::geom::Vec3;
use crate::mesh::grid::signed_wavenumber;
use crate::mesh::Grid;
use crate::noise::{Purpose, Streams};
use rayon::prelude::*;
use rustfft::num_complex::Complex64;
use std::f64::consts::PI;

/// The symbols of one mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeSymbol {
    /// Minus Laplacian lam(theta) >= 0 [nm^-2].
    pub lam: f64,
    /// Divergence symbol d (the operator is i d.) [nm^-1].
    pub d: Vec3,
}

impl ModeSymbol {
    /// The projection P = I - d d^T/|d|^2 (I where d = 0).
    pub fn projection(&self) -> [[f64; 3]; 3] {
        let d2 = self.d[0] * self.d[0] + self.d[1] * self.d[1] + self.d[2] * self.d[2];
        let mut p = [[0.0; 3]; 3];
        for (i, row) in p.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                let id = if i == j { 1.0 } else { 0.0 };
                *v = if d2 > 0.0 {
                    id - self.d[i] * self.d[j] / d2
                } else {
                    id
                };
            }
        }
        p
    }
}

/// Per-axis tables of sin(theta) and 4 sin^2(theta/2) for theta = 2 pi n / N.
#[derive(Clone, Debug)]
struct AxisTable {
    sin: Vec<f64>,
    four_sin2_half: Vec<f64>,
}

impl AxisTable {
    fn new(n: usize, stored: usize) -> Self {
        let theta = |k: usize| 2.0 * PI * signed_wavenumber(k, n) as f64 / n as f64;
        AxisTable {
            sin: (0..stored).map(|k| theta(k).sin()).collect(),
            four_sin2_half: (0..stored)
                .map(|k| 4.0 * (0.5 * theta(k)).sin().powi(2))
                .collect(),
        }
    }
}

/// What the fused pass adds as thermal noise.
#[derive(Clone, Copy, Debug)]
pub struct NoiseDraw {
    pub streams: Streams,
    /// Step number keying this draw.
    pub step: u64,
    /// Scale b of P xi_hat / sqrt(mu lam) (includes the FFT normalisation).
    pub amplitude: f64,
}

/// The quasi-steady Stokes operator on one mesh.
#[derive(Clone, Debug)]
pub struct Stokes {
    grid: Grid,
    viscosity: f64,
    axes: [AxisTable; 3],
}

impl Stokes {
    pub fn new(grid: Grid, viscosity: f64) -> Self {
        let nh = grid.n1_half();
        Stokes {
            grid,
            viscosity,
            axes: [
                AxisTable::new(grid.n[0], nh),
                AxisTable::new(grid.n[1], grid.n[1]),
                AxisTable::new(grid.n[2], grid.n[2]),
            ],
        }
    }

    pub fn grid(&self) -> Grid {
        self.grid
    }
    pub fn viscosity(&self) -> f64 {
        self.viscosity
    }

    /// Symbols of the stored mode (k1, k2, k3) at strain s.
    #[inline]
    pub fn symbol(&self, k: [usize; 3], s: f64) -> ModeSymbol {
        let [a1, a2, a3] = &self.axes;
        let (s1, s2, s3) = (a1.sin[k[0]], a2.sin[k[1]], a3.sin[k[2]]);
        let inv_dx = 1.0 / self.grid.dx;
        let lam = ((1.0 + s * s) * a1.four_sin2_half[k[0]]
            + a2.four_sin2_half[k[1]]
            + a3.four_sin2_half[k[2]]
            - 2.0 * s * s1 * s3)
            * inv_dx
            * inv_dx;
        ModeSymbol {
            lam,
            d: [s1 * inv_dx, s2 * inv_dx, (s3 - s * s1) * inv_dx],
        }
    }

    /// In place over the three component spectra: spec <- a P spec / (mu lam)
    /// + noise.amplitude P xi / sqrt(mu lam), mode n = 0 set to zero. With `forced == false`
    /// the input spectra are taken as zero (no forces this step) and only noise is written.
    pub fn solve_fused(
        &self,
        spec: &mut [Vec<Complex64>; 3],
        strain: f64,
        a: f64,
        forced: bool,
        noise: Option<NoiseDraw>,
    ) {
        let [n1, n2, _] = self.grid.n;
        let nh = self.grid.n1_half();
        let plane = nh * n2;
        let mu = self.viscosity;
        let [sx, sy, sz] = spec;
        sx.par_chunks_mut(plane)
            .zip(sy.par_chunks_mut(plane))
            .zip(sz.par_chunks_mut(plane))
            .enumerate()
            .for_each(|(k3, ((px, py), pz))| {
                for k2 in 0..n2 {
                    for k1 in 0..nh {
                        let i = k1 + nh * k2;
                        if k1 == 0 && k2 == 0 && k3 == 0 {
                            px[i] = Complex64::new(0.0, 0.0);
                            py[i] = px[i];
                            pz[i] = px[i];
                            continue;
                        }
                        let sym = self.symbol([k1, k2, k3], strain);
                        let mut u = [Complex64::new(0.0, 0.0); 3];
                        if forced {
                            let f = [px[i], py[i], pz[i]];
                            let d = sym.d;
                            let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                            let df = f[0] * d[0] + f[1] * d[1] + f[2] * d[2];
                            let c = a / (mu * sym.lam);
                            let proj = if d2 > 0.0 { df / d2 } else { Complex64::new(0.0, 0.0) };
                            for j in 0..3 {
                                u[j] = (f[j] - proj * d[j]) * c;
                            }
                        }
                        if let Some(nd) = noise {
                            let xi = self.noise_mode([k1, k2, k3], strain, nd, n1);
                            for j in 0..3 {
                                u[j] += xi[j];
                            }
                        }
                        px[i] = u[0];
                        py[i] = u[1];
                        pz[i] = u[2];
                    }
                }
            });
    }

    /// amplitude * P xi / sqrt(mu lam) for one stored mode, Hermitian-consistent: in the planes
    /// k1 = 0 and k1 = N1/2 the mode and its partner (k1, -k2, -k3) are both stored, and the
    /// one with the larger flat index takes the complex conjugate of its partner's draw.
    fn noise_mode(&self, k: [usize; 3], strain: f64, nd: NoiseDraw, n1: usize) -> [Complex64; 3] {
        let [_, n2, n3] = self.grid.n;
        let nh = self.grid.n1_half();
        let flat = |k: [usize; 3]| (k[0] + nh * (k[1] + n2 * k[2])) as u64;
        let paired_plane = k[0] == 0 || (n1 % 2 == 0 && k[0] == n1 / 2);
        let (key_mode, conj) = if paired_plane {
            let partner = [k[0], (n2 - k[1]) % n2, (n3 - k[2]) % n3];
            if flat(partner) < flat(k) {
                (partner, true)
            } else {
                (k, false)
            }
        } else {
            (k, false)
        };
        let self_conjugate = paired_plane && key_mode == k && !conj && {
            let partner = [k[0], (n2 - k[1]) % n2, (n3 - k[2]) % n3];
            partner == k
        };
        let sym = self.symbol(key_mode, strain);
        let amp = nd.amplitude / (self.viscosity * sym.lam).sqrt();
        let mut rng = nd.streams.rng(Purpose::FluidNoise, nd.step, flat(key_mode));
        let mut out = [Complex64::new(0.0, 0.0); 3];
        if self_conjugate {
            // Real modes: d = 0 there (every theta in {0, pi}) so P = I; variance N per
            // component, i.e. unit real normals times the amplitude.
            for o in out.iter_mut() {
                *o = Complex64::new(amp * rng.normal(), 0.0);
            }
            return out;
        }
        let (e1, e2) = plane_basis(sym.d);
        // complex normals with E|g|^2 = 1
        let h = std::f64::consts::FRAC_1_SQRT_2 * amp;
        let g1 = Complex64::new(h * rng.normal(), h * rng.normal());
        let g2 = Complex64::new(h * rng.normal(), h * rng.normal());
        for j in 0..3 {
            out[j] = g1 * e1[j] + g2 * e2[j];
        }
        if conj {
            for o in out.iter_mut() {
                *o = o.conj();
            }
        }
        out
    }
}

/// An orthonormal basis (e1, e2) of the plane orthogonal to d (any basis if d = 0 is not
/// asked: d = 0 occurs only at the self-conjugate modes, handled separately).
#[inline]
fn plane_basis(d: Vec3) -> (Vec3, Vec3) {
    let n2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    if n2 == 0.0 {
        // Not reached for stored non-self-conjugate modes; keep P = I consistent anyway by
        // returning two axes (the third direction is then missing, so callers avoid it).
        return ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
    }
    let inv = 1.0 / n2.sqrt();
    let n = [d[0] * inv, d[1] * inv, d[2] * inv];
    // cross with the axis least aligned with n
    let a = if n[0].abs() <= n[1].abs() && n[0].abs() <= n[2].abs() {
        0
    } else if n[1].abs() <= n[2].abs() {
        1
    } else {
        2
    };
    let mut e = [0.0; 3];
    e[a] = 1.0;
    let c = [
        n[1] * e[2] - n[2] * e[1],
        n[2] * e[0] - n[0] * e[2],
        n[0] * e[1] - n[1] * e[0],
    ];
    let ci = 1.0 / (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    let e1 = [c[0] * ci, c[1] * ci, c[2] * ci];
    let e2 = [
        n[1] * e1[2] - n[2] * e1[1],
        n[2] * e1[0] - n[0] * e1[2],
        n[0] * e1[1] - n[1] * e1[0],
    ];
    (e1, e2)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// lam >= 0 with a single zero at n = 0; P idempotent, symmetric, d.P = 0, at |s| <= 1/2.
    #[test]
    fn symbols_are_consistent_at_all_strains() {
        for n in [[8, 8, 8], [6, 5, 7]] {
            let st = Stokes::new(Grid::new(n, 1.3), 1.0);
            for &s in &[-0.5, -0.3, 0.0, 0.25, 0.49] {
                for k3 in 0..n[2] {
                    for k2 in 0..n[1] {
                        for k1 in 0..n[0] / 2 + 1 {
                            let sym = st.symbol([k1, k2, k3], s);
                            if k1 == 0 && k2 == 0 && k3 == 0 {
                                assert!(sym.lam.abs() < 1e-14);
                                continue;
                            }
                            assert!(sym.lam > 1e-3, "{k1} {k2} {k3} {s} {}", sym.lam);
                            let p = sym.projection();
                            for i in 0..3 {
                                let dp: f64 = (0..3).map(|j| sym.d[j] * p[j][i]).sum();
                                assert!(dp.abs() < 1e-13);
                                for j in 0..3 {
                                    assert!((p[i][j] - p[j][i]).abs() < 1e-15);
                                    let pp: f64 = (0..3).map(|l| p[i][l] * p[l][j]).sum();
                                    assert!((pp - p[i][j]).abs() < 1e-13);
                                }
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn plane_basis_is_orthonormal_and_orthogonal_to_d() {
        for d in [[1.0, 2.0, -0.5], [0.0, 0.0, 3.0], [1e-3, -2.0, 0.0]] {
            let (e1, e2) = plane_basis(d);
            let dot = |a: Vec3, b: Vec3| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
            assert!(dot(e1, d).abs() < 1e-12 && dot(e2, d).abs() < 1e-12);
            assert!((dot(e1, e1) - 1.0).abs() < 1e-12 && (dot(e2, e2) - 1.0).abs() < 1e-12);
            assert!(dot(e1, e2).abs() < 1e-12);
        }
    }
}
