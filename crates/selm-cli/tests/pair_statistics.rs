//! Equilibrium statistics of pairs under the method's dynamics (tier 2: about five
//! minutes): a dilute WCA gas has the pair-virial pressure n^2 k_B T B2 of the second virial
//! coefficient (B2 from quadrature of the Mayer function), a WCA fluid at a moderate
//! density has the radial distribution g(r) of a Metropolis Monte Carlo of the same
//! potential written here (independent of the dynamics), and free particles are uniform in
//! their separations (g = 1) with the thermal drift, and not without it.

use selm_core::geom::{dot, Cell, Vec3};
use selm_core::model::{
    Explicit, FluidSpec, Group, GuardsSpec, IntegratorSpec, MeshSpec, Model, PairType, RegimeName,
    WcaPairs,
};
use selm_core::noise::Draws;
use selm_core::rheology::blocking;
use selm_core::{Drift, KernelKind, SchemeKind, Simulation};
use std::collections::BTreeMap;

const SIGMA: f64 = 10.0;

fn kt() -> f64 {
    selm_core::units::BOLTZMANN * 300.0
}

fn wca_energy(r: f64) -> f64 {
    let rc = 2f64.powf(1.0 / 6.0) * SIGMA;
    if r >= rc {
        return 0.0;
    }
    let s6 = (SIGMA / r).powi(6);
    4.0 * kt() * (s6 * s6 - s6) + kt()
}

/// `n` particles on a jittered cubic lattice of the cell (no overlaps).
fn lattice(n: usize, l: f64, seed: u64) -> Vec<Vec3> {
    let side = (n as f64).cbrt().ceil() as usize;
    let a = l / side as f64;
    let mut d = Draws::from_key(seed);
    (0..n)
        .map(|k| {
            let (i, j, m) = (k % side, (k / side) % side, k / (side * side));
            [
                (i as f64 + 0.5 + 0.1 * (d.uniform() - 0.5)) * a,
                (j as f64 + 0.5 + 0.1 * (d.uniform() - 0.5)) * a,
                (m as f64 + 0.5 + 0.1 * (d.uniform() - 0.5)) * a,
            ]
        })
        .collect()
}

/// A WCA fluid (eps = k_B T, sigma = 10 nm) of `n` particles on a cubic mesh, water at
/// 300 K, Euler-Maruyama with the thermal drift (the random finite difference): without
/// the drift the pairs gather where their relative mobility is low (g(r) about 2 % high
/// over [1.2, 2.5] sigma, z up to 2.8 in the test below), and the midpoint scheme showed a
/// bias of the same sign, not yet understood (docs/physics.md, known limits).
fn simulation(n: usize, cells: i64, dx: f64, dt: f64, seed: u64) -> Simulation {
    let positions = lattice(n, cells as f64 * dx, seed);
    let dynamics = (SchemeKind::EulerMaruyama, Drift::Rfd);
    build(positions, cells, dx, dt, seed, dynamics, true)
}

/// Particles at `positions` on a cubic mesh of `cells` nodes a side, spacing `dx`, water
/// at 300 K, with the scheme and drift of `dynamics`, and the WCA pairs if `wca`.
fn build(
    positions: Vec<Vec3>,
    cells: i64,
    dx: f64,
    dt: f64,
    seed: u64,
    (scheme, drift): (SchemeKind, Drift),
    wca: bool,
) -> Simulation {
    let mut pairs = BTreeMap::new();
    pairs.extend(wca.then(|| {
        (
            "wca".to_string(),
            PairType::Wca(WcaPairs {
                epsilon: Some(kt()),
                sigma: Some(SIGMA),
                species: BTreeMap::new(),
                between: BTreeMap::new(),
                mixing: Default::default(),
                exclude: Default::default(),
                skin: None,
            }),
        )
    }));
    let model = Model {
        seed,
        mesh: MeshSpec {
            cells: [cells; 3],
            spacing: dx,
            kernel: KernelKind::Peskin4,
        },
        fluid: FluidSpec::default(),
        integrator: IntegratorSpec {
            regime: RegimeName::QuasiSteady,
            scheme,
            drift: Some(drift),
            dt,
        },
        bonds: BTreeMap::new(),
        angles: BTreeMap::new(),
        pairs,
        particles: vec![Group::Explicit(Explicit {
            positions,
            bonds: None,
            bond: None,
            triples: None,
            angle: None,
            species: None,
        })],
        external_force: Vec::new(),
        shear: None,
        guards: GuardsSpec::default(),
    };
    Simulation::new(model.build().expect("valid").system).expect("binds")
}

/// The pair-virial pressure of a dilute WCA gas against n^2 k_B T B2.
///
/// B2 = -2 pi int_0^rc (exp(-phi/kT) - 1) r^2 dr by the midpoint rule on 20000 intervals
/// (the integrand is smooth and bounded: error far below 1e-6 relative).
///
/// The measurement: P_ex = -tr(sigma_pair)/3 per frame, its mean and standard error by
/// blocking of the frames (which accounts for their correlation). The expansion P_ex = n^2
/// kT (B2 + B3 n + ...) leaves a relative bias B3 n / B2 = (5/8) B2 n for hard spheres
/// (WCA is softer, its ratio smaller); at B2 n = 0.04 here, 2.5 %. Accepted: |P_sim -
/// n^2 kT B2| < 4 se + 0.025 n^2 kT B2 (a false alarm below 1e-4 for a normal error).
#[test]
#[ignore = "tier 2 (.ci/tier2): a dilute WCA gas, 31000 steps, about 40 s"]
fn a_dilute_wca_gas_has_the_second_virial_pressure() {
    let (n, cells, dx) = (256, 24, 10.0);
    let l = cells as f64 * dx;
    let density = n as f64 / l.powi(3);
    let rc = 2f64.powf(1.0 / 6.0) * SIGMA;
    let m = 20000;
    let h = rc / m as f64;
    let b2: f64 = -2.0
        * std::f64::consts::PI
        * (0..m)
            .map(|k| {
                let r = (k as f64 + 0.5) * h;
                ((-wca_energy(r) / kt()).exp() - 1.0) * r * r * h
            })
            .sum::<f64>();
    let expected = density * density * kt() * b2;
    let mut sim = simulation(n, cells, dx, 2.5, 17);
    for _ in 0..1000 {
        sim.step().expect("stable");
    }
    let mut p = Vec::new();
    for _ in 0..1500 {
        for _ in 0..20 {
            sim.step().expect("stable");
        }
        let s = sim.stress().expect("stress");
        let t = s.total;
        p.push(-(t[0][0] + t[1][1] + t[2][2]) / 3.0);
    }
    let e = blocking(&p);
    eprintln!(
        "B2 = {b2:.4} nm^3 (B2 n = {:.4}); P_ex = {:.5e} +- {:.2e}, n^2 kT B2 = {expected:.5e}: ratio {:.4}",
        b2 * density,
        e.mean,
        e.se,
        e.mean / expected
    );
    assert!(b2 > 0.0 && b2 * density < 0.05);
    assert!(
        (e.mean - expected).abs() < 4.0 * e.se + 0.025 * expected,
        "P_ex {} +- {} against n^2 kT B2 = {expected}",
        e.mean,
        e.se
    );
}

/// Radial distribution by bins of width `w` from `r0`: pair counts of one configuration
/// normalised by the ideal-gas count in each shell, N (N - 1) / (2 V) times its volume.
fn rdf(x: &[Vec3], cell: &Cell, r0: f64, w: f64, bins: usize) -> Vec<f64> {
    let n = x.len();
    let mut counts = vec![0.0; bins];
    for i in 0..n {
        for j in i + 1..n {
            let r = cell.separation(x[i], x[j]);
            let r = dot(r, r).sqrt();
            if r >= r0 {
                let b = ((r - r0) / w) as usize;
                if b < bins {
                    counts[b] += 1.0;
                }
            }
        }
    }
    let pair_density = (n * (n - 1)) as f64 / 2.0 / cell.volume();
    counts
        .iter()
        .enumerate()
        .map(|(b, c)| {
            let (a, z) = (r0 + b as f64 * w, r0 + (b + 1) as f64 * w);
            c / (pair_density * 4.0 / 3.0 * std::f64::consts::PI * (z.powi(3) - a.powi(3)))
        })
        .collect()
}

/// Metropolis Monte Carlo of the same WCA fluid: single-particle moves of up to 0.35 sigma,
/// `sweeps` sweeps after 500 of equilibration, g(r) every 4 sweeps.
fn monte_carlo(n: usize, l: f64, sweeps: usize, r0: f64, w: f64, bins: usize) -> Vec<Vec<f64>> {
    let cell = Cell::new([l; 3], 0.0);
    let mut x = lattice(n, l, 99);
    let mut d = Draws::from_key(2027);
    let energy_of = |x: &[Vec3], i: usize, p: Vec3| -> f64 {
        (0..x.len())
            .filter(|&j| j != i)
            .map(|j| {
                let r = cell.separation(p, x[j]);
                wca_energy(dot(r, r).sqrt())
            })
            .sum()
    };
    let mut frames = Vec::new();
    for sweep in 0..500 + sweeps {
        for _ in 0..n {
            let i = (d.uniform() * n as f64) as usize % n;
            let p = cell.wrap([
                x[i][0] + 0.35 * SIGMA * (2.0 * d.uniform() - 1.0),
                x[i][1] + 0.35 * SIGMA * (2.0 * d.uniform() - 1.0),
                x[i][2] + 0.35 * SIGMA * (2.0 * d.uniform() - 1.0),
            ]);
            let de = energy_of(&x, i, p) - energy_of(&x, i, x[i]);
            if de <= 0.0 || d.uniform() < (-de / kt()).exp() {
                x[i] = p;
            }
        }
        if sweep >= 500 && sweep % 4 == 0 {
            frames.push(rdf(&x, &cell, r0, w, bins));
        }
    }
    frames
}

/// g(r) of a WCA fluid at volume fraction 0.078 from the dynamics against Monte Carlo,
/// bin by bin over r in [0.9, 2.5] sigma (16 bins): each side's mean and standard error
/// by blocking of its frames; accepted where |g_sim - g_mc| < 5 sqrt(se_sim^2 + se_mc^2) in
/// every bin (a family-wise false alarm below 16 x 5.7e-7 = 1e-5 for normal errors), and
/// the contact peak above 1 on both sides (it is a liquid, not a gas).
#[test]
#[ignore = "tier 2 (.ci/tier2): a WCA fluid, 20000 steps and a Monte Carlo, about 40 s"]
fn a_wca_fluid_has_the_radial_distribution_of_monte_carlo() {
    let (n, cells, dx) = (256, 24, 5.0);
    let l = cells as f64 * dx;
    let (r0, w, bins) = (0.9 * SIGMA, 0.1 * SIGMA, 16);
    let mut sim = simulation(n, cells, dx, 2.0, 5);
    for _ in 0..1000 {
        sim.step().expect("stable");
    }
    let mut frames = Vec::new();
    for _ in 0..1000 {
        for _ in 0..20 {
            sim.step().expect("stable");
        }
        frames.push(rdf(sim.positions(), sim.cell(), r0, w, bins));
    }
    let mc = monte_carlo(n, l, 4000, r0, w, bins);
    let column = |f: &[Vec<f64>], b: usize| f.iter().map(|g| g[b]).collect::<Vec<_>>();
    let mut worst: f64 = 0.0;
    for b in 0..bins {
        let (s, m) = (blocking(&column(&frames, b)), blocking(&column(&mc, b)));
        let z = (s.mean - m.mean) / (s.se * s.se + m.se * m.se).sqrt();
        eprintln!(
            "r = {:.2} sigma: g = {:.4} +- {:.4} (dynamics), {:.4} +- {:.4} (Monte Carlo), z = {z:+.2}",
            (r0 + (b as f64 + 0.5) * w) / SIGMA,
            s.mean,
            s.se,
            m.mean,
            m.se
        );
        worst = worst.max(z.abs());
        assert!(z.abs() < 5.0, "bin {b}: z = {z}");
    }
    let peak = |f: &[Vec<f64>]| {
        (0..bins)
            .map(|b| blocking(&column(f, b)).mean)
            .fold(0.0, f64::max)
    };
    assert!(peak(&frames) > 1.05 && peak(&mc) > 1.05);
    eprintln!("largest |z| = {worst:.2}");
}

/// Free particles (no forces; the ideal gas, g = 1 at every separation). The mobility of a
/// pair depends on its separation on the scale of the mesh, and the pair part of the
/// thermal drift, k_B T J_i L^-1 div_X_j S_j (the random finite difference, in both
/// schemes), is what keeps pairs from gathering where their relative mobility is low.
/// Measured in a probe run (30000 steps, seed 5, another uniform start, g by bins of
/// dx/4): without the drift g = 1.165,
/// 1.079, 1.045, 1.019 at r = 0.375, 0.625, 0.875, 1.125 dx (z = 7.7, 8.4, 8.2, 4.7), with
/// it 0.990, 0.997, 1.002, 0.998 (Euler-Maruyama) and 1.014, 1.019, 1.008, 0.997
/// (midpoint), all within 2 s.e.; over [0.5, 3] dx all three are within 0.4 % of 1.
///
/// This test (30000 steps): e = 0.0425 +- 0.0040 without the drift, -0.0041 +- 0.0033
/// (Euler-Maruyama) and -0.0001 +- 0.0046 (midpoint) with it.
///
/// The statistic: the excess e = g - 1 of the pairs within [0.25, 1.5] dx (one shell),
/// per frame every 4 steps, its mean and standard error by blocking; 30000 steps each,
/// from uniform positions (the equilibrium of the ideal gas: nothing to discard).
/// Accepted: without the drift e > 4 se (the bias is resolved: a first run of 20000 steps
/// measured e = 0.044 +- 0.0053, so some 7-10 se expected at 30000 steps; a shortfall to
/// 4 se is a 3-s.d. event); with it |e| < 4 se + 0.2 e_none for Euler-Maruyama and the
/// midpoint scheme (a false alarm below 1e-4 each for a normal error; the allowance of a
/// fifth of the bias is for the drift's O(dt) error, 5 % of the drift at this rms step of
/// 0.1 dx per axis (docs/physics.md); a scheme without the pair drift would exceed the
/// bound by some 4 se).
#[test]
#[ignore = "tier 2 (.ci/tier2): free particles under three schemes, 90000 steps, 4 minutes"]
fn free_particles_are_uniform_in_their_separations_with_the_drift_and_not_without() {
    let (n, cells, dx, dt) = (512, 16, 5.0, 5.0);
    let l = cells as f64 * dx;
    let excess = |dynamics: (SchemeKind, Drift)| {
        let mut d = Draws::from_key(77);
        let positions = (0..n)
            .map(|_| [d.uniform() * l, d.uniform() * l, d.uniform() * l])
            .collect();
        let mut sim = build(positions, cells, dx, dt, 5, dynamics, false);
        let mut frames = Vec::new();
        for _ in 0..7500 {
            for _ in 0..4 {
                sim.step().expect("stable");
            }
            frames.push(rdf(sim.positions(), sim.cell(), 0.25 * dx, 1.25 * dx, 1)[0] - 1.0);
        }
        let e = blocking(&frames);
        eprintln!(
            "{:?}, drift {:?}: g - 1 over [0.25, 1.5] dx = {:.4} +- {:.4}",
            dynamics.0, dynamics.1, e.mean, e.se
        );
        e
    };
    let none = excess((SchemeKind::EulerMaruyama, Drift::None));
    assert!(
        none.mean > 4.0 * none.se,
        "without the drift the pairs should gather at short range: {none:?}"
    );
    for scheme in [SchemeKind::EulerMaruyama, SchemeKind::Midpoint] {
        let e = excess((scheme, Drift::Rfd));
        assert!(
            e.mean.abs() < 4.0 * e.se + 0.2 * none.mean,
            "{scheme:?} with the drift: {e:?} (without: {none:?})"
        );
    }
}
