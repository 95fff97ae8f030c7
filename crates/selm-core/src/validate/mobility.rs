//! The mobility of the method: H symmetric and positive semi-definite, the self mobility
//! against the reference values of PHYSICS-NOTES sec. 9 and the hydrodynamic radius from
//! Hasimoto's periodic correction.

use super::{random_positions, Check, Size, HYDRODYNAMIC_RADIUS, SELF_MOBILITY_REFERENCE};
use crate::geom::Cell;
use crate::hydro::mobility::cell_averaged_self_mobility;
use crate::hydro::QuasiSteady;
use crate::kernel::{KernelKind, Peskin4};
use crate::mesh::Grid;
use crate::noise::Streams;
use crate::theory::hasimoto;
use nalgebra::DMatrix;

/// H symmetric and positive semi-definite for random configurations at several strains.
pub fn mobility_symmetric_psd(size: Size) -> Vec<Check> {
    let grid = Grid::new([10, 12, 10], 2.0);
    let streams = Streams::new(17);
    let configs = if size == Size::Quick { 3 } else { 10 };
    let (mut asym, mut min_rel): (f64, f64) = (0.0, f64::INFINITY);
    let mut qs = QuasiSteady::<Peskin4, 4>::new(grid, 0.7);
    for (k, &s) in [0.0, 0.25, -0.5, 0.5].iter().enumerate() {
        let cell = Cell::new(grid.lengths(), s);
        for c in 0..configs {
            let pos = random_positions(5, &cell, &streams, 600 + (k * 100 + c) as u64);
            let h = qs.mobility_matrix(&pos, &cell);
            let n = h.len();
            let m = DMatrix::from_fn(n, n, |i, j| h[i][j]);
            let hmax = m.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            asym = asym.max((&m - m.transpose()).amax() / hmax);
            let sym = (&m + m.transpose()) * 0.5;
            let ev = sym.symmetric_eigenvalues();
            min_rel = min_rel.min(ev.min() / ev.max());
        }
    }
    vec![
        Check::below(
            "mobility H symmetric",
            asym,
            1e-12,
            format!("max |H - H^T| / max |H|, 5 particles, {configs} configurations x 4 strains"),
        ),
        Check::at_least(
            "mobility H positive semi-definite",
            min_rel,
            -1e-12,
            "smallest eigenvalue / largest".into(),
        ),
    ]
}

/// Self mobility against the reference values and the radius from a Hasimoto fit.
pub fn self_mobility_hasimoto(size: Size) -> Vec<Check> {
    let ns: Vec<usize> = match size {
        Size::Quick => vec![16, 32],
        Size::Full => vec![16, 32, 36, 64],
    };
    let g = 4;
    let mut out = Vec::new();
    let mut data = Vec::new();
    for &n in &ns {
        let y = cell_averaged_self_mobility(KernelKind::Peskin4, n, g);
        let want = SELF_MOBILITY_REFERENCE
            .iter()
            .find(|(m, _)| *m == n)
            .map(|(_, v)| *v)
            .expect("reference listed");
        out.push(Check::abs(
            &format!("self mobility 6 pi mu dx mu_self, N = {n}"),
            y,
            want,
            1e-3 * want,
            format!("cell average over {g}^3 sub-cell offsets; 0.1 % of PHYSICS-NOTES sec. 9"),
        ));
        data.push((n, y));
    }
    // least-squares fit of a/dx to y(N) = hasimoto(a, N)
    let (a, _) = hasimoto_fit(&data);
    out.push(Check::abs(
        "hydrodynamic radius a/dx (Hasimoto fit)",
        a,
        HYDRODYNAMIC_RADIUS,
        5e-3 * HYDRODYNAMIC_RADIUS,
        format!("least squares over N = {ns:?}; 0.5 % of 1.2546"),
    ));
    out
}

/// What the kernel table of docs/physics.md reports for one kernel.
#[derive(Clone, Debug, PartialEq)]
pub struct KernelProperties {
    pub kernel: KernelKind,
    /// (N, cell-averaged 6 pi mu dx mu_self) on N^3 meshes.
    pub self_mobility: Vec<(usize, f64)>,
    /// The hydrodynamic radius R_h/dx of the Hasimoto fit, and the fit's rms relative
    /// residual.
    pub radius: f64,
    pub fit_residual: f64,
    /// (max - min)/mean of the trace of the self mobility over a g^3 lattice of positions in
    /// a cell (N = 32): the translation-invariance error.
    pub variation: f64,
    /// (r/R_h, relative error of the parallel and of the perpendicular pair relative
    /// mobility against RPY with a = R_h, and the spread of the parallel one over positions
    /// and orientations relative to its mean) on a 32^3 mesh.
    pub pair: Vec<(f64, f64, f64, f64)>,
}

/// The least-squares R_h of Hasimoto's correction to (N, y) data, and the rms relative
/// residual.
fn hasimoto_fit(data: &[(usize, f64)]) -> (f64, f64) {
    let cost = |a: f64| {
        data.iter()
            .map(|(n, y)| (hasimoto(a, *n) - y).powi(2))
            .sum::<f64>()
    };
    let (mut lo, mut hi) = (0.5f64, 3.0f64);
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..200 {
        let a = hi - phi * (hi - lo);
        let b = lo + phi * (hi - lo);
        if cost(a) < cost(b) {
            hi = b;
        } else {
            lo = a;
        }
    }
    let a = 0.5 * (lo + hi);
    let rms = (data
        .iter()
        .map(|(n, y)| (hasimoto(a, *n) / y - 1.0).powi(2))
        .sum::<f64>()
        / data.len() as f64)
        .sqrt();
    (a, rms)
}

/// The kernel's self mobility, radius, translation invariance and pair mobility against
/// RPY (see [`KernelProperties`]).
pub fn kernel_properties(kernel: KernelKind, size: Size) -> KernelProperties {
    use crate::hydro::mobility::pair_relative_tensor;
    let ns: Vec<usize> = match size {
        Size::Quick => vec![16, 24, 32],
        Size::Full => vec![16, 24, 32, 48, 64],
    };
    let g = 4;
    let self_mobility: Vec<(usize, f64)> = ns
        .iter()
        .map(|&n| (n, cell_averaged_self_mobility(kernel, n, g)))
        .collect();
    let (radius, fit_residual) = hasimoto_fit(&self_mobility);
    // the trace at each of g^3 positions of a cell, N = 32
    let n = 32;
    let grid = Grid::new([n; 3], 1.0);
    let cell = Cell::new(grid.lengths(), 0.0);
    let mut qs = crate::hydro::mobility::quasi_steady(kernel, grid, 1.0);
    let gv = if size == Size::Quick { 4 } else { 6 };
    let mut values = Vec::new();
    let mut v = [[0.0; 3]];
    let mut t = crate::timers::StageTimers::default();
    for i in 0..gv {
        for j in 0..gv {
            for k in 0..gv {
                let x = [
                    5.0 + i as f64 / gv as f64,
                    5.0 + j as f64 / gv as f64,
                    5.0 + k as f64 / gv as f64,
                ];
                let mut tr = 0.0;
                for b in 0..3 {
                    let mut f = [[0.0; 3]];
                    f[0][b] = 1.0;
                    qs.displace(&[x], &cell, Some(&f), 1.0, None, &mut v, &mut t);
                    tr += v[0][b];
                }
                values.push(tr);
            }
        }
    }
    let (mn, mx) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let variation = (mx - mn) / mean;
    // the pair relative mobility at 2, 3, 4 R_h against RPY (a = R_h), in units of
    // 1/(mu dx): H_rel = 2 (mu_self - mu_pair); RPY's H_rel = 2/(6 pi a) - 2 RPY_12
    let samples = if size == Size::Quick { 24 } else { 96 };
    let streams = crate::noise::Streams::new(41);
    let pair = [2.0, 3.0, 4.0]
        .iter()
        .enumerate()
        .map(|(k, &m)| {
            let r = m * radius;
            let (par, perp) = pair_relative_tensor(kernel, n, r, samples, &streams, 100 + k as u64);
            let unit = crate::theory::pair_tensor_unit(1.0, radius);
            let (rpy_par, rpy_perp) = crate::theory::pair_tensor(
                crate::theory::PairModel::RotnePragerYamakawa,
                r,
                radius,
            );
            let (want_par, want_perp) = (rpy_par * unit, rpy_perp * unit);
            (
                m,
                par.mean / want_par - 1.0,
                perp.mean / want_perp - 1.0,
                par.se * (samples as f64).sqrt() / par.mean,
            )
        })
        .collect();
    KernelProperties {
        kernel,
        self_mobility,
        radius,
        fit_residual,
        variation,
        pair,
    }
}

impl std::fmt::Display for KernelProperties {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} (width {}): R_h = {:.4} dx (fit residual {:.1e}), self-mobility variation \
             {:.3} %, mu_self(N):",
            self.kernel.name(),
            self.kernel.width(),
            self.radius,
            self.fit_residual,
            100.0 * self.variation
        )?;
        for (n, y) in &self.self_mobility {
            write!(f, " {n}: {y:.6}")?;
        }
        write!(f, "; pair vs RPY at r/R_h:")?;
        for (m, e1, e2, s) in &self.pair {
            write!(
                f,
                " {m}: par {:+.2} %, perp {:+.2} % (spread {:.2} %)",
                100.0 * e1,
                100.0 * e2,
                100.0 * s
            )?;
        }
        Ok(())
    }
}

/// Every kernel's Hasimoto fit (the self mobility follows Hasimoto's law with one radius),
/// translation invariance and pair mobility against RPY at 3 and 4 R_h. The bounds are
/// regressions on deterministic numbers (no sampling in the first two), set above what the
/// kernels give (docs/physics.md: variation 4.7 %, 1.5 %, 0.058 % for peskin3, peskin4,
/// bkp6; 1.3 %, 0.16 %, 0.026 % for es4, es5, es6); the pair errors hold the O(R_h/L) box residue of a 32^3 periodic mesh (measured
/// 0.1-0.7 %) and the sampling error of the orientation average, under 1.5 %.
pub fn kernel_checks(size: Size) -> Vec<Check> {
    let mut out = Vec::new();
    for k in KernelKind::ALL {
        let p = kernel_properties(*k, size);
        let name = k.name();
        out.push(Check::below(
            &format!("{name}: Hasimoto fit of the self mobility"),
            p.fit_residual,
            5e-4,
            format!(
                "rms relative residual of one radius R_h = {:.4} dx over N = {:?}",
                p.radius,
                p.self_mobility.iter().map(|x| x.0).collect::<Vec<_>>()
            ),
        ));
        let bound = k.self_mobility_variation();
        out.push(Check::below(
            &format!("{name}: self-mobility variation in a cell"),
            p.variation,
            bound,
            "(max - min)/mean of tr H over a lattice of positions in a cell, N = 32".into(),
        ));
        let worst = p
            .pair
            .iter()
            .filter(|x| x.0 >= 3.0)
            .map(|x| x.1.abs().max(x.2.abs()))
            .fold(0.0, f64::max);
        out.push(Check::below(
            &format!("{name}: pair mobility against RPY at r >= 3 R_h"),
            worst,
            0.015,
            "largest relative error of the parallel and perpendicular relative mobility, \
             a = R_h, 32^3 periodic mesh"
                .into(),
        ));
    }
    out
}
