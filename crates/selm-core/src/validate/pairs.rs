//! The WCA fluid of the pair-statistics checks (tier 2 `tests/pair_statistics.rs`, the
//! `pair_accuracy` benchmark): particles of a WCA potential (eps = k_B T, sigma = 10 nm) in
//! water at 300 K on a cubic mesh of peskin4, with any scheme and drift, on the method's
//! mobility or on the free-draining reference ([`crate::hydro::reference`]), and its radial
//! distribution against a Metropolis Monte Carlo of the same potential written here
//! (independent of the dynamics).

use crate::forces::{PairTable, Pairs, Wca};
use crate::geom::{dot, Cell, Vec3};
use crate::hydro::reference::ModalMobility;
use crate::hydro::{FluidParams, Regime};
use crate::integrate::{Drift, SchemeKind};
use crate::kernel::KernelKind;
use crate::mesh::Grid;
use crate::noise::Draws;
use crate::rheology::{blocking, Estimate};
use crate::sim::Simulation;
use crate::system::{SimulationParams, System};
use std::f64::consts::PI;

/// The WCA diameter [nm].
pub const SIGMA: f64 = 10.0;

/// k_B T at 300 K.
pub fn kt() -> f64 {
    crate::units::BOLTZMANN * 300.0
}

/// The WCA energy at separation `r` (eps = k_B T).
pub fn wca_energy(r: f64) -> f64 {
    let rc = 2f64.powf(1.0 / 6.0) * SIGMA;
    if r >= rc {
        return 0.0;
    }
    let s6 = (SIGMA / r).powi(6);
    4.0 * kt() * (s6 * s6 - s6) + kt()
}

/// `n` particles on a jittered cubic lattice of the cell (no overlaps), on sites drawn at
/// random from the side^3 >= n of the lattice. Filling the sites in order, as these checks
/// first did, leaves the last layers empty: a slab of the cell without particles, whose
/// relaxation by collective diffusion (1 / (D k^2) at k = 2 pi / L: about 1e4 ns for the
/// fluid of these checks) outlasts a burn-in of 2000 ns and raises g(r) at every r. That
/// was "the midpoint scheme's bias" of the earlier docs (docs/physics.md).
pub fn lattice(n: usize, l: f64, seed: u64) -> Vec<Vec3> {
    let side = (n as f64).cbrt().ceil() as usize;
    let a = l / side as f64;
    let mut d = Draws::from_key(seed);
    let total = side * side * side;
    let mut sites: Vec<usize> = (0..total).collect();
    // a random n of the sites: a partial Fisher-Yates shuffle
    for k in 0..n {
        let j = k + (d.uniform() * (total - k) as f64) as usize;
        sites.swap(k, j.min(total - 1));
    }
    sites[..n]
        .iter()
        .map(|&k| {
            let (i, j, m) = (k % side, (k / side) % side, k / (side * side));
            [
                (i as f64 + 0.5 + 0.1 * (d.uniform() - 0.5)) * a,
                (j as f64 + 0.5 + 0.1 * (d.uniform() - 0.5)) * a,
                (m as f64 + 0.5 + 0.1 * (d.uniform() - 0.5)) * a,
            ]
        })
        .collect()
}

/// The particles' mobility: the method's (the mesh) or the free-draining reference with
/// the mesh's self mobility 1 / (6 pi mu a), a = 1.2546 dx (peskin4).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mobility {
    Mesh,
    FreeDraining,
}

/// A fluid of particles at `positions` on a cubic mesh of `cells` nodes a side, spacing
/// `dx`, water at 300 K, stepped by `dt` with the scheme and drift of `dynamics` and the
/// mobility `mobility`; WCA pairs if `wca` (else an ideal gas).
#[allow(clippy::too_many_arguments)]
pub fn fluid(
    positions: Vec<Vec3>,
    cells: usize,
    dx: f64,
    dt: f64,
    seed: u64,
    (scheme, drift): (SchemeKind, Drift),
    wca: bool,
    mobility: Mobility,
) -> Simulation {
    let grid = Grid::new([cells; 3], dx);
    let fluid = FluidParams {
        viscosity: crate::units::WATER_VISCOSITY,
        density: crate::units::WATER_DENSITY,
        temperature: 300.0,
        fluctuations: true,
    };
    let params = SimulationParams {
        kernel: KernelKind::Peskin4,
        regime: Regime::QuasiSteady,
        scheme,
        drift,
        ..SimulationParams::new(grid, fluid, dt, seed)
    };
    let n = positions.len();
    let mut terms: Vec<Box<dyn crate::forces::Force>> = Vec::new();
    if wca {
        let mut table = PairTable::new(1);
        table.set(
            0,
            0,
            Wca {
                epsilon: kt(),
                sigma: SIGMA,
            },
        );
        terms.push(Box::new(Pairs::new(
            "wca",
            table,
            vec![0; n],
            Default::default(),
            0.3 * SIGMA,
        )));
    }
    let system = System::new(params, positions, terms);
    match mobility {
        Mobility::Mesh => Simulation::new(system).expect("binds"),
        Mobility::FreeDraining => {
            let m0 = 1.0 / (6.0 * PI * fluid.viscosity * 1.2546 * dx);
            let hydro = Box::new(ModalMobility::free_draining(grid, m0));
            Simulation::with_hydrodynamics(system, hydro).expect("binds")
        }
    }
}

/// Radial distribution by bins of width `w` from `r0`: pair counts of one configuration
/// normalised by the ideal-gas count in each shell, N (N - 1) / (2 V) times its volume.
pub fn rdf(x: &[Vec3], cell: &Cell, r0: f64, w: f64, bins: usize) -> Vec<f64> {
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
            c / (pair_density * 4.0 / 3.0 * PI * (z.powi(3) - a.powi(3)))
        })
        .collect()
}

/// Metropolis Monte Carlo of the WCA fluid of `n` particles in a cube of side `l`:
/// single-particle moves of up to 0.35 sigma, `sweeps` sweeps after 500 of equilibration,
/// g(r) every 4 sweeps.
pub fn monte_carlo(n: usize, l: f64, sweeps: usize, r0: f64, w: f64, bins: usize) -> Vec<Vec<f64>> {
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

/// Each bin's mean and standard error over frames, by blocking.
pub fn bins(frames: &[Vec<f64>]) -> Vec<Estimate> {
    let n = frames.first().map_or(0, |f| f.len());
    (0..n)
        .map(|b| blocking(&frames.iter().map(|g| g[b]).collect::<Vec<_>>()))
        .collect()
}

/// The centre of bin `b` of [`wca_frames`]'s g(r), in units of sigma.
pub fn bin_centre(b: usize) -> f64 {
    0.9 + (b as f64 + 0.5) * 0.1
}

/// g(r) of a dynamics against the Monte Carlo's, bin by bin.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// (g_sim - g_mc) over the combined standard error, per bin.
    pub z: Vec<f64>,
    /// The largest |z|.
    pub worst: f64,
    /// The mean of g_sim / g_mc - 1 over the bins beyond 1.2 sigma (to 2.5 sigma with 16
    /// bins: where a bias of the pair structure shows past the contact peak).
    pub mean_excess: f64,
}

/// Compares the bins of a dynamics with the Monte Carlo's ([`bins`] of both).
pub fn compare(sim: &[Estimate], mc: &[Estimate]) -> Comparison {
    let z: Vec<f64> = sim
        .iter()
        .zip(mc)
        .map(|(s, m)| (s.mean - m.mean) / (s.se * s.se + m.se * m.se).sqrt())
        .collect();
    let excess: Vec<f64> = sim
        .iter()
        .zip(mc)
        .enumerate()
        .filter(|(b, _)| bin_centre(*b) > 1.2)
        .map(|(_, (s, m))| s.mean / m.mean - 1.0)
        .collect();
    Comparison {
        worst: z.iter().fold(0.0, |w, v| w.max(v.abs())),
        z,
        mean_excess: excess.iter().sum::<f64>() / excess.len() as f64,
    }
}

/// The WCA fluid of the checks: 256 particles, sigma = 2 dx on a 24^3 mesh of dx = 5 nm
/// (volume fraction 0.078), g(r) from 0.9 sigma in bins of 0.1 sigma.
pub const FLUID: (usize, usize, f64) = (256, 24, 5.0);

/// g(r) of the WCA fluid under `dynamics` at `dt` with `mobility`: 2000 ns of burn-in, then
/// `frames` frames every 40 ns (at least every step); `bins` bins of 0.1 sigma from
/// 0.9 sigma.
pub fn wca_frames(
    dynamics: (SchemeKind, Drift),
    dt: f64,
    seed: u64,
    mobility: Mobility,
    frames: usize,
    bins: usize,
) -> Vec<Vec<f64>> {
    let (n, cells, dx) = FLUID;
    let l = cells as f64 * dx;
    let positions = lattice(n, l, seed);
    let mut sim = fluid(positions, cells, dx, dt, seed, dynamics, true, mobility);
    for _ in 0..(2000.0 / dt).round() as usize {
        sim.step().expect("stable");
    }
    let every = ((40.0 / dt).round() as usize).max(1);
    let mut out = Vec::with_capacity(frames);
    for _ in 0..frames {
        for _ in 0..every {
            sim.step().expect("stable");
        }
        out.push(rdf(
            sim.positions(),
            sim.cell(),
            0.9 * SIGMA,
            0.1 * SIGMA,
            bins,
        ));
    }
    out
}
