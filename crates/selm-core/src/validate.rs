//! Built-in physics checks (what `selm validate` runs and what the test suite runs at
//! `Size::Quick`). Each check returns what it measured, what theory expects and the
//! tolerance, with the statistical tolerances derived from the sample size in the comments.

use crate::coupling::Coupling;
use crate::forces::{Bonds, Fene, Force, Harmonic};
use crate::geom::{dot, Cell, Vec3};
use crate::hydro::QuasiSteady;
use crate::kernel::{moment_errors, Peskin4};
use crate::mesh::Grid;
use crate::noise::{Purpose, Streams};
use crate::shear::ShearProtocol;
use crate::sim::{FluidParams, Simulation, SimulationParams};
use crate::stokes::NoiseDraw;
use crate::timers::StageTimers;
use nalgebra::DMatrix;
use std::f64::consts::PI;

/// How long the checks may take.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Size {
    /// CI-sized (the test suite): seconds each.
    Quick,
    /// Larger samples and meshes: minutes in all.
    Full,
}

/// One line of the validation table.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    pub name: String,
    pub measured: f64,
    pub expected: f64,
    pub tolerance: f64,
    pub pass: bool,
    /// What was compared, and how the tolerance was set.
    pub detail: String,
}

impl Check {
    fn abs(name: &str, measured: f64, expected: f64, tolerance: f64, detail: String) -> Self {
        Check {
            name: name.into(),
            measured,
            expected,
            tolerance,
            pass: (measured - expected).abs() <= tolerance && measured.is_finite(),
            detail,
        }
    }
    fn below(name: &str, measured: f64, tolerance: f64, detail: String) -> Self {
        Check {
            name: name.into(),
            measured,
            expected: 0.0,
            tolerance,
            pass: measured.abs() <= tolerance && measured.is_finite(),
            detail,
        }
    }
}

/// Reference cell-averaged 6 pi mu dx mu_self (PHYSICS-NOTES sec. 9).
pub const SELF_MOBILITY_REFERENCE: [(usize, f64); 4] = [
    (16, 0.621481),
    (32, 0.708632),
    (36, 0.718420),
    (64, 0.752775),
];
/// Hydrodynamic radius of the Peskin 4-point kernel, cell-averaged, in dx.
pub const HYDRODYNAMIC_RADIUS: f64 = 1.2546;
/// Hasimoto's coefficient of a/L for a simple cubic lattice.
pub const HASIMOTO_C1: f64 = 2.837297;
/// Coefficient of (a/L)^3.
pub const HASIMOTO_C3: f64 = 4.19;

fn random_positions(n: usize, cell: &Cell, streams: &Streams, step: u64) -> Vec<Vec3> {
    (0..n)
        .map(|i| {
            let mut r = streams.rng(Purpose::Validation, step, i as u64);
            cell.to_physical([
                r.uniform() * cell.lengths[0],
                r.uniform() * cell.lengths[1],
                r.uniform() * cell.lengths[2],
            ])
        })
        .collect()
}

/// Runs every check.
pub fn run_all(size: Size) -> Vec<Check> {
    let mut out = vec![kernel_moments()];
    out.extend(coupling_identities());
    out.extend(divergence_free());
    out.extend(mobility_symmetric_psd(size));
    out.extend(self_mobility_hasimoto(size));
    out.extend(noise_covariance(size));
    out.extend(fene_dimer_boltzmann(size));
    out.push(free_particle_msd(size));
    out.extend(tracer_in_steady_shear(size));
    out.extend(hookean_dumbbell_rheology(size));
    out
}

/// App. C moment conditions.
pub fn kernel_moments() -> Check {
    let e = moment_errors::<Peskin4>(10_000);
    let worst = e.iter().cloned().fold(0.0, f64::max);
    Check::below(
        "kernel moments (App. C)",
        worst,
        1e-13,
        "max over offsets of |sum phi - 1|, |sum r phi|, |sum phi^2 - 3/8|, |even - odd|".into(),
    )
}

/// Gamma = Lambda^T dx^3 (eq. 3.7) and sum_m f_m dx^3 = sum_j F_j (eq. 3.5), at a strain.
pub fn coupling_identities() -> Vec<Check> {
    let grid = Grid::new([12, 10, 14], 1.7);
    let streams = Streams::new(11);
    let mut out = Vec::new();
    let mut worst_adj: f64 = 0.0;
    let mut worst_sum: f64 = 0.0;
    for (k, &s) in [0.0, 0.3, -0.5].iter().enumerate() {
        let cell = Cell::new(grid.lengths(), s);
        let pos = random_positions(9, &cell, &streams, 100 + k as u64);
        let forces: Vec<Vec3> = (0..9)
            .map(|i| {
                let mut r = streams.rng(Purpose::Validation, 200 + k as u64, i);
                [r.normal(), r.normal(), r.normal()]
            })
            .collect();
        let mut c = Coupling::<Peskin4>::new(grid);
        c.update(&pos, &cell);
        let u: [Vec<f64>; 3] = std::array::from_fn(|a| {
            (0..grid.len())
                .map(|m| {
                    streams
                        .rng(Purpose::Validation, 300 + k as u64 * 3 + a as u64, m as u64)
                        .normal()
                })
                .collect()
        });
        let mut gu = vec![[0.0; 3]; 9];
        c.interpolate(&u, &mut gu);
        let mut f: [Vec<f64>; 3] = std::array::from_fn(|_| vec![0.0; grid.len()]);
        c.spread(&forces, &mut f);
        let lhs: f64 = gu.iter().zip(&forces).map(|(a, b)| dot(*a, *b)).sum();
        let rhs: f64 = (0..3)
            .map(|a| u[a].iter().zip(&f[a]).map(|(x, y)| x * y).sum::<f64>())
            .sum::<f64>()
            * grid.cell_volume();
        worst_adj = worst_adj.max((lhs - rhs).abs() / lhs.abs().max(1.0));
        for a in 0..3 {
            let total: f64 = f[a].iter().sum::<f64>() * grid.cell_volume();
            let want: f64 = forces.iter().map(|v| v[a]).sum();
            worst_sum = worst_sum.max((total - want).abs());
        }
    }
    out.push(Check::below(
        "adjointness Gamma = Lambda^T dx^3",
        worst_adj,
        1e-12,
        "|<Gamma u, F> - dx^3 <u, Lambda F>| / |<Gamma u, F>|, random u, F, strains 0, 0.3, -0.5"
            .into(),
    ));
    out.push(Check::below(
        "force conservation (eq. 3.5)",
        worst_sum,
        1e-12,
        "max |sum_m f_m dx^3 - sum_j F_j| over components and strains".into(),
    ));
    out
}

/// Discrete divergence (central differences in the sheared frame) of the solved velocity.
pub fn divergence_free() -> Vec<Check> {
    let grid = Grid::new([12, 9, 12], 1.0);
    let streams = Streams::new(5);
    let mut worst: f64 = 0.0;
    for (k, &s) in [0.0, 0.4, -0.5].iter().enumerate() {
        let cell = Cell::new(grid.lengths(), s);
        let pos = random_positions(6, &cell, &streams, 400 + k as u64);
        let f: Vec<Vec3> = (0..6)
            .map(|i| {
                let mut r = streams.rng(Purpose::Validation, 500 + k as u64, i);
                [r.normal(), r.normal(), r.normal()]
            })
            .collect();
        let mut qs = QuasiSteady::new(grid, 1.0);
        let mut v = vec![[0.0; 3]; 6];
        let noise = NoiseDraw {
            streams,
            step: 3,
            amplitude: 0.1,
        };
        qs.solve(
            &pos,
            &cell,
            Some(&f),
            1.0,
            Some(noise),
            &mut v,
            &mut StageTimers::default(),
        );
        let u = qs.field();
        let [n1, n2, n3] = grid.n;
        let at = |a: usize, m: [i64; 3]| {
            let w = [
                m[0].rem_euclid(n1 as i64) as usize,
                m[1].rem_euclid(n2 as i64) as usize,
                m[2].rem_euclid(n3 as i64) as usize,
            ];
            u[a][grid.index(w)]
        };
        let umax = u.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
        for m3 in 0..n3 as i64 {
            for m2 in 0..n2 as i64 {
                for m1 in 0..n1 as i64 {
                    let c = |a, d: [i64; 3]| {
                        (at(a, [m1 + d[0], m2 + d[1], m3 + d[2]])
                            - at(a, [m1 - d[0], m2 - d[1], m3 - d[2]]))
                            / 2.0
                    };
                    let div =
                        c(0, [1, 0, 0]) + c(1, [0, 1, 0]) + c(2, [0, 0, 1]) - s * c(2, [1, 0, 0]);
                    worst = worst.max(div.abs() / umax);
                }
            }
        }
    }
    vec![Check::below(
        "projected velocity divergence-free",
        worst,
        1e-12,
        "max |D u| dx / max |u| with D the central-difference divergence of the sheared frame \
         (strains 0, 0.4, -0.5), forces plus noise"
            .into(),
    )]
}

/// H symmetric and positive semi-definite for random configurations at several strains.
pub fn mobility_symmetric_psd(size: Size) -> Vec<Check> {
    let grid = Grid::new([10, 12, 10], 2.0);
    let streams = Streams::new(17);
    let configs = if size == Size::Quick { 3 } else { 10 };
    let (mut asym, mut min_rel): (f64, f64) = (0.0, f64::INFINITY);
    let mut qs = QuasiSteady::new(grid, 0.7);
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
        Check {
            name: "mobility H positive semi-definite".into(),
            measured: min_rel,
            expected: 0.0,
            tolerance: 1e-12,
            pass: min_rel >= -1e-12,
            detail: "smallest eigenvalue / largest (must be >= -1e-12)".into(),
        },
    ]
}

/// Cell-averaged 6 pi mu dx mu_self on an N^3 mesh: midpoint rule over g^3 sub-cell offsets
/// (the self mobility is smooth and periodic in the offset, so this converges fast).
pub fn cell_averaged_self_mobility(n: usize, g: usize) -> f64 {
    let h = cell_averaged_mobility_tensor(n, g, 0.0);
    (h[0][0] + h[1][1] + h[2][2]) / 3.0
}

/// The self-mobility tensor of one particle on an N^3 mesh (dx = 1, mu = 1) at frame strain
/// `strain`, averaged over a g^3 lattice of positions in a cell, times 6 pi: the blob's
/// mobility as the frame deforms (PHYSICS-NOTES sec. 9; the isotropic value at s = 0 is
/// [`cell_averaged_self_mobility`]).
pub fn cell_averaged_mobility_tensor(n: usize, g: usize, strain: f64) -> [[f64; 3]; 3] {
    let grid = Grid::new([n, n, n], 1.0);
    let cell = Cell::new(grid.lengths(), strain);
    let mut qs = QuasiSteady::new(grid, 1.0);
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
                    qs.solve(&[x], &cell, Some(&f), 1.0, None, &mut v, &mut t);
                    for a in 0..3 {
                        acc[a][b] += v[0][a];
                    }
                }
            }
        }
    }
    acc.map(|row| row.map(|h| 6.0 * PI * h / (g * g * g) as f64))
}

/// The relative-motion tensor H_rel = H11 + H22 - H12 - H21 of two particles a distance
/// `r` apart (paper sec. 7.1.1, fig. 7.1) on an N^3 mesh with dx = 1 and mu = 1, as its
/// (parallel, perpendicular) components along z = X2 - X1, averaged over `samples` random
/// orientations of z and positions of X1 in a cell (the rotations and sub-grid shifts of
/// the paper). Each sample is three solves with forces (-e_b, e_b), which give
/// v2 - v1 = H_rel e_b directly. Returns the sample means and their standard errors
/// (spread / sqrt(samples)), in units of 1/(mu dx).
pub fn pair_relative_tensor(
    n: usize,
    r: f64,
    samples: usize,
    streams: &Streams,
    key: u64,
) -> (crate::rheology::Estimate, crate::rheology::Estimate) {
    let grid = Grid::new([n, n, n], 1.0);
    let cell = Cell::new(grid.lengths(), 0.0);
    let mut qs = QuasiSteady::new(grid, 1.0);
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
            qs.solve(&[x1, x2], &cell, Some(&f), 1.0, None, &mut v, &mut t);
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
    (
        crate::rheology::independent_mean(&par),
        crate::rheology::independent_mean(&perp),
    )
}

/// Hasimoto's periodic correction: 6 pi mu dx mu_self as a function of a/dx and N.
pub fn hasimoto(a_over_dx: f64, n: usize) -> f64 {
    let x = a_over_dx / n as f64;
    (1.0 - HASIMOTO_C1 * x + HASIMOTO_C3 * x * x * x) / a_over_dx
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
        let y = cell_averaged_self_mobility(n, g);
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

/// Sample covariance of the stochastic displacement of two particles against 2 k_B T dt H,
/// all 36 entries. With K independent samples of a zero-mean Gaussian, the estimator
/// C^_ab = (1/K) sum x_a x_b has variance (C_aa C_bb + C_ab^2) / K; the check reports the
/// largest |C^_ab - C_ab| in units of that standard error. 21 distinct entries at 4.5 sigma
/// give a family-wise false-alarm rate below 21 * 6.8e-6 = 1.4e-4.
pub fn noise_covariance(size: Size) -> Vec<Check> {
    [0.0, 0.5]
        .iter()
        .map(|&s| noise_covariance_at(size, s))
        .collect()
}

/// The covariance of the noise displacements of two particles at frame strain `s`.
fn noise_covariance_at(size: Size, strain: f64) -> Check {
    let samples = if size == Size::Quick { 6_000 } else { 40_000 };
    let grid = Grid::new([12, 12, 12], 1.0);
    let cell = Cell::new(grid.lengths(), strain);
    let pos = vec![[2.3, 4.1, 5.7], [4.0, 5.2, 7.9]];
    let (kt, dt, mu) = (1.3, 0.5, 0.8);
    let mut qs = QuasiSteady::new(grid, mu);
    let h = qs.mobility_matrix(&pos, &cell);
    let streams = Streams::new(2024);
    let amplitude = (2.0 * kt * dt / (grid.cell_volume() * grid.len() as f64)).sqrt();
    let mut c = [[0.0; 6]; 6];
    let mut v = vec![[0.0; 3]; 2];
    let mut t = StageTimers::default();
    for k in 0..samples {
        let nd = NoiseDraw {
            streams,
            step: k as u64,
            amplitude,
        };
        qs.solve(&pos, &cell, None, dt, Some(nd), &mut v, &mut t);
        let x = [v[0][0], v[0][1], v[0][2], v[1][0], v[1][1], v[1][2]];
        for a in 0..6 {
            for b in 0..6 {
                c[a][b] += x[a] * x[b];
            }
        }
    }
    let mut worst: f64 = 0.0;
    for a in 0..6 {
        for b in 0..6 {
            let want = |i: usize, j: usize| 2.0 * kt * dt * h[i][j];
            let est = c[a][b] / samples as f64;
            let se = ((want(a, a) * want(b, b) + want(a, b).powi(2)) / samples as f64).sqrt();
            worst = worst.max((est - want(a, b)).abs() / se);
        }
    }
    Check::below(
        &format!("noise covariance = 2 kT dt H (36 entries), s = {strain}"),
        worst,
        4.5,
        format!(
            "largest |C^ - 2 kT dt H| in standard errors, {samples} samples, two particles; \
             4.5 s.e. for the largest of 21 distinct entries"
        ),
    )
}

/// FENE dimers at equilibrium: <Q^2> against 3 Q0^2/(b+5), and the whole radial
/// distribution P(Q) ~ Q^2 (1 - Q^2/Q0^2)^(b/2) through its chi-square distance.
///
/// The paper's scheme omits the k_B T div H drift, so the sampled distribution carries a
/// known bias (pairs over-sample short separations, where the relative mobility is low), and
/// a plain goodness-of-fit test would fail at any large sample size. We measure the size of
/// the error instead and check it against what the test is built to catch:
/// - samples are correlated in time and between dimers, so the Pearson statistic
///   X^2 = n sum (p^_i - p_i)^2 / p_i is divided by the statistical inefficiency
///   g = mean_i [Var_batch(p^_i) / (p_i (1 - p_i) / n)] from batch means; X^2/g ~ chi2(k-1)
///   plus the non-centrality n_eff delta^2 of the true distance delta^2 = sum (q_i-p_i)^2/p_i;
/// - delta^2 is estimated as (X^2/g - (k-1)) / n_eff, and compared with delta_5^2, the distance
///   of a 5 % error of <Q^2> (Q scaled by sqrt(1.05)); the equivalent error
///   e = 5 % sqrt(delta^2 / delta_5^2) is reported and must stay below 2.5 %;
/// - power: the run must be long enough that a 5 % error lands above the 2.5 % threshold by
///   four standard deviations of the estimate, sd(X^2/g) = sqrt(2(k-1) + 4 lambda).
pub fn fene_dimer_boltzmann(size: Size) -> Vec<Check> {
    let (dimers, steps) = match size {
        Size::Quick => (64, 100_000u64),
        Size::Full => (64, 200_000u64),
    };
    let grid = Grid::new([16, 16, 16], 1.0);
    let kt = 1.0;
    let b = 15.0;
    // Q0 = L/2: the minimum image can never cut a bond
    let q0 = 8.0;
    let fene = Fene {
        stiffness: b * kt / (q0 * q0),
        max_extension: q0,
    };
    let params = SimulationParams {
        grid,
        fluid: FluidParams {
            viscosity: 1.0,
            density: 1.0,
            temperature: kt / crate::units::BOLTZMANN,
            fluctuations: true,
        },
        // Euler-Maruyama's own bias: at dt = 0.5 the short-Q bins come out 30 % high (steps
        // comparable to Q there); at 0.25 the error is within the noise.
        dt: 0.25,
        seed: 99,
        shear: ShearProtocol::None,
    };
    let cell = Cell::new(grid.lengths(), 0.0);
    let (pos, pairs) =
        crate::builders::random_dimers(dimers, &fene, kt, &cell, &Streams::new(99), 0);
    let bonds = Bonds::new(pairs.clone(), fene);
    let mut sim = Simulation::new(params, pos, vec![Box::new(bonds) as Box<dyn Force>])
        .expect("valid parameters");
    // equal-width bins in u = Q/Q0 up to 0.9 (the tail beyond is merged into the last bin)
    let nbins = 20usize;
    let umax = 0.9;
    let density = |u: f64| u * u * (1.0 - u * u).max(0.0).powf(0.5 * b);
    let bin_probabilities = |scale: f64| {
        let sub = 400;
        let mut p = vec![0.0; nbins];
        let mut total = 0.0;
        for i in 0..nbins * sub {
            let u = (i as f64 + 0.5) / (nbins * sub) as f64;
            let w = density(u);
            total += w;
            let bin = ((u * scale / umax * nbins as f64) as usize).min(nbins - 1);
            p[bin] += w;
        }
        p.iter_mut().for_each(|x| *x /= total);
        p
    };
    let p = bin_probabilities(1.0);
    let p5 = bin_probabilities(1.05f64.sqrt());
    for _ in 0..2_000 {
        sim.step().expect("stable");
    }
    let batches = 25usize;
    let per_batch = (steps / batches as u64).max(1);
    let mut counts = vec![vec![0.0; nbins]; batches];
    let mut q2_batch = vec![0.0; batches];
    let mut n_batch = vec![0.0; batches];
    let every = 4;
    for bi in 0..batches {
        for s in 0..per_batch {
            sim.step().expect("stable");
            if s % every != 0 {
                continue;
            }
            for &[i, j] in &pairs {
                let r = sim
                    .cell()
                    .separation(sim.positions()[i], sim.positions()[j]);
                let q2 = dot(r, r);
                let bin = ((q2.sqrt() / q0 / umax * nbins as f64) as usize).min(nbins - 1);
                counts[bi][bin] += 1.0;
                q2_batch[bi] += q2;
                n_batch[bi] += 1.0;
            }
        }
    }
    let n: f64 = n_batch.iter().sum();
    let phat: Vec<f64> = (0..nbins)
        .map(|k| counts.iter().map(|c| c[k]).sum::<f64>() / n)
        .collect();
    let (mut g_acc, mut g_n) = (0.0, 0.0);
    for k in (0..nbins).filter(|&k| p[k] > 1e-3) {
        let means: Vec<f64> = (0..batches).map(|bi| counts[bi][k] / n_batch[bi]).collect();
        let m = means.iter().sum::<f64>() / batches as f64;
        let var_b = means.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (batches - 1) as f64;
        g_acc += (var_b / batches as f64) / (p[k] * (1.0 - p[k]) / n);
        g_n += 1.0;
    }
    let g = (g_acc / g_n).max(1.0);
    let n_eff = n / g;
    let dof = (nbins - 1) as f64;
    let x2: f64 = (0..nbins)
        .map(|k| n * (phat[k] - p[k]).powi(2) / p[k])
        .sum::<f64>()
        / g;
    let delta2 = ((x2 - dof) / n_eff).max(0.0);
    let delta5_2: f64 = (0..nbins).map(|k| (p5[k] - p[k]).powi(2) / p[k]).sum();
    let equivalent = 0.05 * (delta2 / delta5_2).sqrt();
    let lambda5 = n_eff * delta5_2;
    let threshold = 0.025;
    let lambda_at_threshold = lambda5 * (threshold / 0.05f64).powi(2);
    let margin_sd = (lambda5 - lambda_at_threshold) / (2.0 * dof + 4.0 * lambda5).sqrt();
    let q2_means: Vec<f64> = (0..batches).map(|bi| q2_batch[bi] / n_batch[bi]).collect();
    let q2 = q2_batch.iter().sum::<f64>() / n;
    let var_b = q2_means.iter().map(|x| (x - q2).powi(2)).sum::<f64>() / (batches - 1) as f64;
    let se = (var_b / batches as f64).sqrt();
    let want = 3.0 * q0 * q0 / (b + 5.0);
    let worst_bin = (0..nbins)
        .filter(|&k| p[k] > 0.01)
        .map(|k| phat[k] / p[k] - 1.0)
        .fold(0.0f64, |a, x| if x.abs() > a.abs() { x } else { a });
    vec![
        Check {
            name: "FENE dimer <Q^2> (b = 15)".into(),
            measured: q2 / want,
            expected: 1.0,
            tolerance: (4.0 * se / want).max(0.025),
            pass: (q2 / want - 1.0).abs() <= (4.0 * se / want).max(0.025),
            detail: format!(
                "<Q^2> / (3 Q0^2/(b+5)), {dimers} dimers x {steps} steps; deviation {:+.2} % +- {:.2} % (1 s.e., batch means); tolerance max(4 s.e., 2.5 %)",
                100.0 * (q2 / want - 1.0),
                100.0 * se / want
            ),
        },
        Check {
            name: "FENE dimer radial distribution error".into(),
            measured: equivalent,
            expected: 0.0,
            tolerance: threshold,
            pass: equivalent <= threshold,
            detail: format!(
                "chi-square distance as an equivalent <Q^2> error; X^2/g = {x2:.1} on {dof} dof, g = {g:.1}, n_eff = {n_eff:.0}; largest bin deviation {:+.1} % (bins with p > 1 %)",
                100.0 * worst_bin
            ),
        },
        Check {
            name: "FENE test power (5 % error caught)".into(),
            measured: margin_sd,
            expected: 4.0,
            tolerance: 0.0,
            pass: margin_sd >= 4.0,
            detail: format!(
                "a 5 % error (non-centrality {lambda5:.0}) lies this many s.d. above the 2.5 % threshold (must be >= 4)"
            ),
        },
    ]
}

/// Free particles: mean-square displacement per direction grows as 2 k_B T mu_self t with
/// the cell-averaged mu_self of the same mesh. The estimate averages K non-overlapping
/// windows (uncorrelated increments of a martingale); the tolerance is 4 standard errors
/// estimated from the spread of the window values.
pub fn free_particle_msd(size: Size) -> Check {
    let n = 12;
    let windows = if size == Size::Quick { 1_500 } else { 8_000 };
    let w = 6u64;
    let grid = Grid::new([n, n, n], 1.0);
    let kt = 1.0;
    let params = SimulationParams {
        grid,
        fluid: FluidParams {
            viscosity: 1.0,
            density: 1.0,
            temperature: kt / crate::units::BOLTZMANN,
            fluctuations: true,
        },
        dt: 0.5,
        seed: 7,
        shear: ShearProtocol::None,
    };
    let cell = Cell::new(grid.lengths(), 0.0);
    let m = 6;
    let pos = random_positions(m, &cell, &Streams::new(7), 900);
    let mut sim = Simulation::new(params, pos, Vec::new()).expect("valid");
    let mut vals = Vec::with_capacity(windows);
    let mut last: Vec<Vec3> = sim.displacements().to_vec();
    for _ in 0..windows {
        for _ in 0..w {
            sim.step().expect("stable");
        }
        let now = sim.displacements();
        let s: f64 = now
            .iter()
            .zip(&last)
            .map(|(a, b)| {
                let d = crate::geom::sub(*a, *b);
                dot(d, d)
            })
            .sum();
        vals.push(s / (6.0 * w as f64 * params.dt * m as f64));
        last.copy_from_slice(now);
    }
    let mean = vals.iter().sum::<f64>() / windows as f64;
    let var = vals.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (windows - 1) as f64;
    let se = (var / windows as f64).sqrt();
    let mu_self = cell_averaged_self_mobility(n, 4) / (6.0 * PI);
    let want = kt * mu_self;
    Check::abs(
        "free-particle MSD slope = kT mu_self",
        mean,
        want,
        4.0 * se,
        format!(
            "<|dX|^2>/(6 t) over {windows} windows of {w} steps, {m} particles, N = {n}; \
             4 standard errors; relative deviation {:+.2} %",
            100.0 * (mean / want - 1.0)
        ),
    )
}

/// The strain average over a frame cycle, s in [-1/2, 1/2], of the diagonal of the blob's
/// cell-averaged mobility tensor (6 pi mu dx H), by Simpson's rule on [0, 1/2] (the diagonal
/// is even in s, H13 odd).
pub fn strain_averaged_mobility_diagonal(n: usize, g: usize) -> Vec3 {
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
        let h = cell_averaged_mobility_tensor(n, g, s);
        for a in 0..3 {
            acc[a] += w * h[a][a] / (3.0 * nodes as f64);
        }
    }
    acc
}

/// A free tracer in steady shear at k_B T > 0 against Foister and van de Ven
/// (PHYSICS-NOTES sec. 9): with dX1 measured from the affinely advected start,
/// <dX1^2> = 2 D1 t + (2/3) D3 gamma_dot^2 t^3, <dX1 dX3> = D3 gamma_dot t^2, <dX3^2> = 2 D3 t.
///
/// D_a = k_B T <H_aa>_s is the blob's mobility averaged over the frame strains the run sweeps
/// (`strain_averaged_mobility_diagonal`): the tensor-product kernel's mobility depends on
/// the frame strain (H33 is 5 % lower and H13 = 6 % of H11 at |s| = 1/2, N = 16), and
/// windows that start at strains spread evenly over the cycle (gamma_dot t_w = 1.37 is not
/// a whole number) average that dependence out exactly, since the moments are linear in H:
/// the odd H13 drops, the diagonal enters through its strain average. The deviation from
/// constant D = k_B T mu_self(L) (s = 0) is reported.
///
/// Statistics: K non-overlapping windows, each giving the mean over M tracers of the three
/// products at t_w/2 and t_w; windows are independent (increments of a Markov process whose
/// law depends on the position only through the grid), so the standard error of each moment
/// is the spread of the window values over sqrt(K), which includes the hydrodynamic
/// correlation of the tracers. Tolerance 4 standard errors.
pub fn tracer_in_steady_shear(size: Size) -> Vec<Check> {
    let n = 12;
    let windows = if size == Size::Quick { 1_500 } else { 8_000 };
    let w = 20u64;
    let grid = Grid::new([n, n, n], 1.0);
    let (kt, dt) = (1.0, 0.5);
    let rate = 1.37 / (w as f64 * dt);
    let shear = ShearProtocol::Steady { rate, start: 0.0 };
    let params = SimulationParams {
        grid,
        fluid: FluidParams {
            viscosity: 1.0,
            density: 1.0,
            temperature: kt / crate::units::BOLTZMANN,
            fluctuations: true,
        },
        dt,
        seed: 11,
        shear,
    };
    let cell = Cell::new(grid.lengths(), 0.0);
    let m = 6;
    let pos = random_positions(m, &cell, &Streams::new(11), 901);
    let mut sim = Simulation::new(params, pos, Vec::new()).expect("valid");
    // per window: [t_w/2, t_w] x [11, 13, 33]
    let mut vals: Vec<[f64; 6]> = Vec::with_capacity(windows);
    for _ in 0..windows {
        let t0 = sim.time();
        let start: Vec<Vec3> = sim.unwrapped_positions().collect();
        let mut v = [0.0; 6];
        for half in 0..2 {
            for _ in 0..w / 2 {
                sim.step().expect("stable");
            }
            let ds = shear.strain(sim.time()) - shear.strain(t0);
            for (x, x0) in sim.unwrapped_positions().zip(&start) {
                let d = [x[0] - x0[0] - ds * x0[2], x[1] - x0[1], x[2] - x0[2]];
                v[3 * half] += d[0] * d[0] / m as f64;
                v[3 * half + 1] += d[0] * d[2] / m as f64;
                v[3 * half + 2] += d[2] * d[2] / m as f64;
            }
        }
        vals.push(v);
    }
    let h = strain_averaged_mobility_diagonal(n, 4);
    let h0 = cell_averaged_self_mobility(n, 4);
    let (d1, d3, d0) = (
        kt * h[0] / (6.0 * PI),
        kt * h[2] / (6.0 * PI),
        kt * h0 / (6.0 * PI),
    );
    let mut out = Vec::new();
    for half in 0..2 {
        let t = (half + 1) as f64 * 0.5 * w as f64 * dt;
        let g = rate;
        let theory = |d1: f64, d3: f64| {
            [
                2.0 * d1 * t + 2.0 / 3.0 * d3 * g * g * t * t * t,
                d3 * g * t * t,
                2.0 * d3 * t,
            ]
        };
        let want = theory(d1, d3);
        let plain = theory(d0, d0);
        for (c, name) in ["<dx1^2>", "<dx1 dx3>", "<dx3^2>"].iter().enumerate() {
            let k = 3 * half + c;
            let mean = vals.iter().map(|v| v[k]).sum::<f64>() / windows as f64;
            let var =
                vals.iter().map(|v| (v[k] - mean).powi(2)).sum::<f64>() / (windows - 1) as f64;
            let se = (var / windows as f64).sqrt();
            out.push(Check::abs(
                &format!("tracer in shear {name}, gamma t = {:.3}", g * t),
                mean,
                want[c],
                4.0 * se,
                format!(
                    "Foister-van de Ven with D1, D3 = {:.4}, {:.4} x kT mu_self(L); {windows} \
                     windows x {m} tracers, N = {n}; 4 s.e.; deviation {:+.2} % (s.e. {:.2} %); \
                     against constant D = kT mu_self(L): {:+.2} %",
                    d1 / d0,
                    d3 / d0,
                    100.0 * (mean / want[c] - 1.0),
                    100.0 * se / want[c],
                    100.0 * (mean / plain[c] - 1.0),
                ),
            ));
        }
    }
    out
}

/// Hookean dumbbells (harmonic, rest length 0): Green-Kubo at equilibrium against the
/// non-equilibrium viscosity at small Wi, and eta_p at two small Wi against each other.
///
/// Units mu = dx = k_B T = 1 on a 16^3 mesh with M = 100 dumbbells, H chosen so that the
/// free-draining relaxation time lambda_H = zeta/(4 H), zeta = 1/mu_self(L), is 10 (rms
/// extension 2 dx). Stresses are sampled every step (dt = 0.5). Green-Kubo:
/// eta = (V/kT) integral_0^{t_cut} <sigma_ab(t) sigma_ab(0)>, t_cut = 8 lambda_H, averaged
/// over the three off-diagonal components, error from 20 segments. NEMD: eta_p =
/// <sigma_13>/gamma_dot after a transient of 10 lambda_H, error by blocking. The two must
/// agree within 3 combined standard errors; so must eta_p at Wi = 0.1 and 0.2 (a Hookean
/// dumbbell's viscosity does not depend on the rate without hydrodynamic interaction; with
/// it, it thins at order Wi^2: measured -13 % from Wi 0.2 to 0.5, where the interaction's
/// doubling of the relaxation time makes the effective Wi 0.4 and 1). Reported: the ratio
/// Psi_1 / (2 eta_p^2 / (n k_B T)), which is 1 for a single relaxation time (pre-averaged
/// interaction), and eta_p / (n k_B T lambda_H).
pub fn hookean_dumbbell_rheology(size: Size) -> Vec<Check> {
    let n = 16;
    let grid = Grid::new([n, n, n], 1.0);
    let (kt, dt, dimers) = (1.0, 0.5, 100);
    let zeta = 6.0 * PI / cell_averaged_self_mobility(n, 4);
    let lambda = 10.0;
    let spring = Harmonic {
        stiffness: zeta / (4.0 * lambda),
        rest_length: 0.0,
    };
    let (eq_steps, ne_steps) = match size {
        Size::Quick => (40_000usize, 24_000usize),
        Size::Full => (200_000, 100_000),
    };
    let volume = grid.cell_volume() * grid.len() as f64;
    let number_density = dimers as f64 / volume;
    let run = |shear: ShearProtocol, steps: usize, seed: u64| -> Vec<[f64; 6]> {
        let params = SimulationParams {
            grid,
            fluid: FluidParams {
                viscosity: 1.0,
                density: 1.0,
                temperature: kt / crate::units::BOLTZMANN,
                fluctuations: true,
            },
            dt,
            seed,
            shear,
        };
        let cell = Cell::new(grid.lengths(), 0.0);
        let (pos, pairs) =
            crate::builders::random_dimers(dimers, &spring, kt, &cell, &Streams::new(seed), 0);
        let terms: Vec<Box<dyn Force>> = vec![Box::new(Bonds::new(pairs, spring))];
        let mut sim = Simulation::new(params, pos, terms).expect("valid");
        (0..steps)
            .map(|_| {
                sim.step().expect("stable");
                crate::stress::voigt(&sim.stress().expect("finite").total)
            })
            .collect()
    };
    let eq = run(ShearProtocol::None, eq_steps, 21);
    let comps: Vec<Vec<f64>> = [3usize, 4, 5]
        .iter()
        .map(|&c| eq.iter().map(|v| v[c]).collect())
        .collect();
    let refs: Vec<&[f64]> = comps.iter().map(|c| c.as_slice()).collect();
    let gk = crate::rheology::green_kubo_viscosity(&refs, dt, volume, kt, 8.0 * lambda, 20);
    let skip = (10.0 * lambda / dt) as usize;
    let nemd = |wi: f64, seed: u64| {
        let rate = wi / lambda;
        let s = run(ShearProtocol::Steady { rate, start: 0.0 }, ne_steps, seed);
        let s13: Vec<f64> = s[skip..].iter().map(|v| v[4]).collect();
        let n1: Vec<f64> = s[skip..].iter().map(|v| v[0] - v[2]).collect();
        crate::rheology::steady_shear(&s13, &n1, rate)
    };
    // Wi = gamma_dot lambda_H; hydrodynamic interaction about doubles the relaxation time
    // at this extension (measured), so these are effective Wi of about 0.2 and 0.4, where
    // the interaction's shear thinning (13 % between effective Wi 0.4 and 1, measured) is
    // a few percent at most
    let lo = nemd(0.1, 22);
    let hi = nemd(0.2, 23);
    let nkt_lambda = number_density * kt * lambda;
    let ratio = |r: &crate::rheology::SteadyShear| {
        r.psi_1.mean / (2.0 * r.eta_p.mean * r.eta_p.mean / (number_density * kt))
    };
    let combined = |a: f64, b: f64| (a * a + b * b).sqrt();
    vec![
        Check::abs(
            "Green-Kubo eta_p = NEMD eta_p (Wi 0.1)",
            gk.mean / nkt_lambda,
            lo.eta_p.mean / nkt_lambda,
            3.0 * combined(gk.se, lo.eta_p.se) / nkt_lambda,
            format!(
                "Hookean dumbbells, 100 in 16^3, in units n kT lambda_H: Green-Kubo {:.4} +- \
                 {:.4} ({eq_steps} steps, t_cut 8 lambda_H), NEMD {:.4} +- {:.4} \
                 ({ne_steps} steps); 3 combined s.e.",
                gk.mean / nkt_lambda,
                gk.se / nkt_lambda,
                lo.eta_p.mean / nkt_lambda,
                lo.eta_p.se / nkt_lambda
            ),
        ),
        Check::abs(
            "Hookean eta_p independent of rate (Wi 0.2 vs 0.1)",
            hi.eta_p.mean / nkt_lambda,
            lo.eta_p.mean / nkt_lambda,
            3.0 * combined(hi.eta_p.se, lo.eta_p.se) / nkt_lambda,
            format!(
                "eta_p / (n kT lambda_H) = {:.4} +- {:.4} at Wi 0.2, {:.4} +- {:.4} at Wi 0.1; \
                 Psi_1 / (2 eta_p^2 / (n kT)) = {:.3} +- {:.3} at Wi 0.1, {:.3} +- {:.3} at \
                 Wi 0.2 (1 for one relaxation time); 3 combined s.e.",
                hi.eta_p.mean / nkt_lambda,
                hi.eta_p.se / nkt_lambda,
                lo.eta_p.mean / nkt_lambda,
                lo.eta_p.se / nkt_lambda,
                ratio(&lo),
                ratio(&lo)
                    * combined(
                        lo.psi_1.se / lo.psi_1.mean,
                        2.0 * lo.eta_p.se / lo.eta_p.mean
                    ),
                ratio(&hi),
                ratio(&hi)
                    * combined(
                        hi.psi_1.se / hi.psi_1.mean,
                        2.0 * hi.eta_p.se / hi.eta_p.mean
                    ),
            ),
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_pass(checks: &[Check]) {
        for c in checks {
            eprintln!(
                "{:<45} measured {:>12.6e} expected {:>12.6e} tol {:>10.3e} {} | {}",
                c.name, c.measured, c.expected, c.tolerance, c.pass, c.detail
            );
        }
        for c in checks {
            assert!(
                c.pass,
                "{}: measured {} expected {} tolerance {} ({})",
                c.name, c.measured, c.expected, c.tolerance, c.detail
            );
        }
    }

    #[test]
    fn hookean_dumbbells_green_kubo_matches_nemd() {
        assert_pass(&hookean_dumbbell_rheology(Size::Quick));
    }

    #[test]
    fn tracer_in_steady_shear_follows_foister_van_de_ven() {
        assert_pass(&tracer_in_steady_shear(Size::Quick));
    }

    #[test]
    fn kernel_and_coupling_identities() {
        let mut v = vec![kernel_moments()];
        v.extend(coupling_identities());
        v.extend(divergence_free());
        assert_pass(&v);
    }

    #[test]
    fn mobility_is_symmetric_positive_semidefinite() {
        assert_pass(&mobility_symmetric_psd(Size::Quick));
    }

    #[test]
    fn self_mobility_matches_hasimoto() {
        assert_pass(&self_mobility_hasimoto(Size::Quick));
    }

    #[test]
    fn noise_covariance_is_two_kt_dt_h() {
        assert_pass(&noise_covariance(Size::Quick));
    }

    #[test]
    fn fene_dimers_sample_boltzmann() {
        assert_pass(&fene_dimer_boltzmann(Size::Quick));
    }

    #[test]
    fn free_particle_diffuses_with_self_mobility() {
        assert_pass(&[free_particle_msd(Size::Quick)]);
    }
}
