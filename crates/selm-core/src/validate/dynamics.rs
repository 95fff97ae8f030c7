//! Whole runs against statistical mechanics and theory: FENE dimers sampling the Boltzmann
//! distribution, free diffusion with the self mobility, a tracer in steady shear (Foister
//! and van de Ven), Hookean dumbbells' Green-Kubo viscosity against NEMD.

use super::{random_positions, unit_fluid, Check, Size};
use crate::forces::{Bonds, Fene, Force, Harmonic};
use crate::geom::{dot, Cell, Vec3};
use crate::hydro::mobility::{cell_averaged_self_mobility, strain_averaged_mobility_diagonal};
use crate::integrate::{Drift, SchemeKind};
use crate::kernel::KernelKind;
use crate::mesh::Grid;
use crate::noise::Streams;
use crate::shear::ShearProtocol;
use crate::sim::Simulation;
use crate::system::SimulationParams;
use crate::system::System;
use std::f64::consts::PI;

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
    let steps = match size {
        Size::Quick => 100_000u64,
        Size::Full => 200_000u64,
    };
    // Euler-Maruyama's own bias: at dt = 0.5 the short-Q bins come out 30 % high (steps
    // comparable to Q there); at 0.25 the error is within the noise.
    fene_dimer_boltzmann_with(SchemeKind::EulerMaruyama, Drift::None, 0.25, steps).0
}

/// What [`fene_dimer_boltzmann_with`] measured: the relative error of <Q^2> with its
/// standard error, and the radial distribution's error as an equivalent <Q^2> error.
#[derive(Clone, Copy, Debug)]
pub struct FeneErrors {
    pub q2: f64,
    pub q2_se: f64,
    pub distribution: f64,
    /// The distribution error the run can resolve: the equivalent error whose
    /// non-centrality is 3 s.d. of the statistic without error, 3 sqrt(2 dof) (below it
    /// the distribution is within the noise: X^2/g - dof under 3 s.d.).
    pub resolution: f64,
}

/// [`fene_dimer_boltzmann`] with a scheme, drift, dt and length.
pub fn fene_dimer_boltzmann_with(
    scheme: SchemeKind,
    drift: Drift,
    dt: f64,
    steps: u64,
) -> (Vec<Check>, FeneErrors) {
    let dimers = 64;
    let label = if (scheme, drift, dt) == (SchemeKind::EulerMaruyama, Drift::None, 0.25) {
        String::new()
    } else {
        format!(" [{} {} dt={dt}]", scheme.name(), drift.name())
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
        scheme,
        drift,
        ..SimulationParams::new(grid, unit_fluid(kt), dt, 99)
    };
    let cell = Cell::new(grid.lengths(), 0.0);
    let (pos, pairs) =
        crate::builders::random_dimers(dimers, &fene, kt, &cell, &Streams::new(99), 0);
    let bonds = Bonds::new(pairs.clone(), fene);
    let mut sim = Simulation::new(System::new(
        params,
        pos,
        vec![Box::new(bonds) as Box<dyn Force>],
    ))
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
    let resolution = 0.05 * (3.0 * (2.0 * dof).sqrt() / n_eff / delta5_2).sqrt();
    let errors = FeneErrors {
        q2: q2 / want - 1.0,
        q2_se: se / want,
        distribution: equivalent,
        resolution,
    };
    let checks = vec![
        Check::abs(
            &format!("FENE dimer <Q^2> (b = 15){label}"),
            q2 / want,
            1.0,
            (4.0 * se / want).max(0.025),
            format!(
                "<Q^2> / (3 Q0^2/(b+5)), {dimers} dimers x {steps} steps; deviation {:+.2} % +- {:.2} % (1 s.e., batch means); tolerance max(4 s.e., 2.5 %)",
                100.0 * (q2 / want - 1.0),
                100.0 * se / want
            ),
        ),
        Check::below(
            &format!("FENE dimer radial distribution error{label}"),
            equivalent,
            threshold,
            format!(
                "chi-square distance as an equivalent <Q^2> error; X^2/g = {x2:.1} on {dof} dof, g = {g:.1}, n_eff = {n_eff:.0}; largest bin deviation {:+.1} % (bins with p > 1 %); resolution {:.2} %",
                100.0 * worst_bin,
                100.0 * resolution
            ),
        ),
        Check::at_least(
            &format!("FENE test power (5 % error caught){label}"),
            margin_sd,
            4.0,
            format!(
                "a 5 % error (non-centrality {lambda5:.0}) lies this many s.d. above the 2.5 % threshold"
            ),
        ),
    ];
    (checks, errors)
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
    let params = SimulationParams::new(grid, unit_fluid(kt), 0.5, 7);
    let cell = Cell::new(grid.lengths(), 0.0);
    let m = 6;
    let pos = random_positions(m, &cell, &Streams::new(7), 900);
    let mut sim = Simulation::new(System::new(params, pos, Vec::new())).expect("valid");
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
    let mu_self = cell_averaged_self_mobility(KernelKind::Peskin4, n, 4) / (6.0 * PI);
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
    tracer_in_steady_shear_with(
        size,
        KernelKind::Peskin4,
        SchemeKind::EulerMaruyama,
        Drift::None,
    )
}

/// [`tracer_in_steady_shear`] with a kernel, scheme and drift (the drift's mean step,
/// k_B T div H dt, averages out over the tracers' positions and enters the moments only at
/// O(dt^2)).
pub fn tracer_in_steady_shear_with(
    size: Size,
    kernel: KernelKind,
    scheme: SchemeKind,
    drift: Drift,
) -> Vec<Check> {
    let n = 12;
    let windows = if size == Size::Quick { 1_500 } else { 8_000 };
    let w = 20u64;
    let grid = Grid::new([n, n, n], 1.0);
    let (kt, dt) = (1.0, 0.5);
    let rate = 1.37 / (w as f64 * dt);
    let shear = ShearProtocol::Steady { rate, start: 0.0 };
    let params = SimulationParams {
        shear,
        kernel,
        scheme,
        drift,
        guards: crate::system::Guards::for_kernel(kernel),
        ..SimulationParams::new(grid, unit_fluid(kt), dt, 11)
    };
    let label = if (kernel, scheme, drift)
        == (KernelKind::Peskin4, SchemeKind::EulerMaruyama, Drift::None)
    {
        String::new()
    } else {
        format!(" [{} {} {}]", kernel.name(), scheme.name(), drift.name())
    };
    let cell = Cell::new(grid.lengths(), 0.0);
    let m = 6;
    let pos = random_positions(m, &cell, &Streams::new(11), 901);
    let mut sim = Simulation::new(System::new(params, pos, Vec::new())).expect("valid");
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
    let h = strain_averaged_mobility_diagonal(kernel, n, 4);
    let h0 = cell_averaged_self_mobility(kernel, n, 4);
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
                &format!("tracer in shear {name}, gamma t = {:.3}{label}", g * t),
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
    let zeta = 6.0 * PI / cell_averaged_self_mobility(KernelKind::Peskin4, n, 4);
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
            shear,
            ..SimulationParams::new(grid, unit_fluid(kt), dt, seed)
        };
        let cell = Cell::new(grid.lengths(), 0.0);
        let (pos, pairs) =
            crate::builders::random_dimers(dimers, &spring, kt, &cell, &Streams::new(seed), 0);
        let terms: Vec<Box<dyn Force>> = vec![Box::new(Bonds::new(pairs, spring))];
        let mut sim = Simulation::new(System::new(params, pos, terms)).expect("valid");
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
