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
    // least-squares fit of a/dx to y(N) = hasimoto(a, N) by golden-section search
    let cost = |a: f64| {
        data.iter()
            .map(|(n, y)| (hasimoto(a, *n) - y).powi(2))
            .sum::<f64>()
    };
    let (mut lo, mut hi) = (0.8f64, 2.0f64);
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..100 {
        let a = hi - phi * (hi - lo);
        let b = lo + phi * (hi - lo);
        if cost(a) < cost(b) {
            hi = b;
        } else {
            lo = a;
        }
    }
    let a = 0.5 * (lo + hi);
    out.push(Check::abs(
        "hydrodynamic radius a/dx (Hasimoto fit)",
        a,
        HYDRODYNAMIC_RADIUS,
        5e-3 * HYDRODYNAMIC_RADIUS,
        format!("least squares over N = {ns:?}; 0.5 % of 1.2546"),
    ));
    out
}
