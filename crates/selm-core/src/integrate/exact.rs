//! Every scheme against exact answers of the reference mobilities
//! ([`crate::hydro::reference`]), independent of the mesh:
//! - the Ornstein-Uhlenbeck particle (free-draining mobility m, harmonic well K) has, for
//!   each linear scheme, a stationary variance that is a closed form of a = K m dt;
//! - a free particle whose mobility varies in space, m(x3) = m0 + m1 cos^2(2 pi x3 / L3),
//!   is uniform (Boltzmann) only with the thermal drift; the Ito dynamics without it
//!   samples density proportional to 1/m.

use super::*;
use crate::hydro::reference::ModalMobility;
use crate::hydro::{FluidParams, Hydrodynamics};
use crate::mesh::Grid;
use crate::noise::Draws;
use crate::rheology::{blocking, Estimate};
use crate::system::{SimulationParams, System};
use crate::Simulation;
use std::f64::consts::PI;

/// Each particle tethered to `centre` by a spring of stiffness `k`: F = -k (x - centre).
struct Tether {
    k: f64,
    centre: Vec3,
}

impl Force for Tether {
    fn name(&self) -> &str {
        "tether"
    }
    fn accumulate(
        &self,
        positions: &[Vec3],
        _cell: &Cell,
        forces: &mut [Vec3],
    ) -> Result<f64, ForceError> {
        let mut e = 0.0;
        for (x, f) in positions.iter().zip(forces.iter_mut()) {
            for a in 0..3 {
                let d = x[a] - self.centre[a];
                f[a] -= self.k * d;
                e += 0.5 * self.k * d * d;
            }
        }
        Ok(e)
    }
}

/// A run of one scheme on the reference mobility `hydro` through the simulation's own step
/// loop ([`crate::Simulation::with_hydrodynamics`]): particles from `x` under `terms`,
/// k_B T = 1, `steps` steps of `dt`; `observe(step, x)` after each.
#[allow(clippy::too_many_arguments)]
fn run(
    (scheme, drift): (SchemeKind, Drift),
    hydro: ModalMobility,
    terms: Vec<Box<dyn Force>>,
    x: Vec<Vec3>,
    dt: f64,
    seed: u64,
    steps: u64,
    mut observe: impl FnMut(u64, &[Vec3]),
) {
    let fluid = FluidParams {
        viscosity: 1.0,
        density: 1.0,
        temperature: 1.0 / crate::units::BOLTZMANN,
        fluctuations: true,
    };
    let params = SimulationParams {
        scheme,
        drift,
        ..SimulationParams::new(hydro.grid(), fluid, dt, seed)
    };
    let system = System::new(params, x, terms);
    let mut sim = Simulation::with_hydrodynamics(system, Box::new(hydro)).expect("binds");
    for step in 0..steps {
        sim.step().expect("stable");
        observe(step, sim.positions());
    }
}

/// The schemes (and drifts) a case can run in Regime II.
fn dynamics() -> Vec<(SchemeKind, Drift)> {
    let mut out = Vec::new();
    for &kind in SchemeKind::ALL {
        for &drift in Drift::ALL {
            if kind.refused_drift().map(|(d, _)| d) != Some(drift) {
                out.push((kind, drift));
            }
        }
    }
    out
}

/// The stationary variance of the Ornstein-Uhlenbeck particle under `kind`, in units of
/// k_B T / K, at a = K m dt (exact for the linear recursion X' = A X + noise of variance
/// B^2: v = B^2 / (1 - A^2)):
/// - Euler-Maruyama (the drift of a constant mobility is zero, and with `drift = "rfd"` its
///   re-interpolation at X* of a constant mobility is the same field): A = 1 - a,
///   B^2 = 2 a, v = 1 / (1 - a/2).
/// - The midpoint scheme: X* = X (1 - a/2) + s xi1, X' = X - a X* + s (xi1 + xi2) with
///   s^2 = a (each half step's noise), so A = 1 - a + a^2/2, B^2 = a ((1 - a)^2 + 1),
///   v = (2 - 2a + a^2) / (2 - 2a + a^2 - a^3/4): exact to O(a^3).
/// - Leimkuhler-Matthews: X' = A X + b (xi_n + xi_(n+1)) with A = 1 - a, b^2 = a/2, an
///   ARMA(1, 1) recursion whose variance is b^2 (2 + 2A) / (1 - A^2) = 2 b^2 / a = 1:
///   exact at every a < 2.
pub(super) fn ou_variance(kind: SchemeKind, a: f64) -> f64 {
    match kind {
        SchemeKind::EulerMaruyama => 1.0 / (1.0 - 0.5 * a),
        SchemeKind::Midpoint => {
            let p = 2.0 - 2.0 * a + a * a;
            p / (p - 0.25 * a * a * a)
        }
        SchemeKind::LeimkuhlerMatthews => 1.0,
    }
}

/// 1000 free-draining particles in one harmonic well (k_B T = K = m = 1, dt = a), each
/// axis an independent Ornstein-Uhlenbeck process: 3000 samples a step, recorded as the
/// mean of (x - c)^2 over them after a burn-in of 20/a steps (the variance relaxes as
/// A^(2n), A <= 1 - a/2 for the a used); its standard error from the blocking of that
/// series (the steps are correlated over about 1/(2a) steps). Returns the estimate of v.
fn ou_estimate(kind: SchemeKind, drift: Drift, a: f64, steps: u64) -> Estimate {
    let l = 1e4;
    let grid = Grid::new([8, 8, 8], l / 8.0);
    let centre = [0.5 * l; 3];
    let hydro = ModalMobility::free_draining(grid, 1.0);
    let terms: Vec<Box<dyn Force>> = vec![Box::new(Tether { k: 1.0, centre })];
    let burn = (20.0 / a).ceil() as u64;
    let mut series = Vec::new();
    let x = vec![centre; 1000];
    run(
        (kind, drift),
        hydro,
        terms,
        x,
        a,
        17,
        burn + steps,
        |step, x| {
            if step >= burn {
                let s: f64 = x
                    .iter()
                    .flat_map(|p| (0..3).map(move |k| (p[k] - centre[k]).powi(2)))
                    .sum();
                series.push(s / (3 * x.len()) as f64);
            }
        },
    );
    blocking(&series)
}

/// Each scheme's stationary variance is its exact discrete value at a = 0.25, 0.5 and 1
/// within 3 standard errors, and the standard error is small enough that the continuum
/// value k_B T / K is excluded where the scheme's discrete value differs from it by more
/// than 6 of them (Euler-Maruyama at every a: 1.14, 1.33, 2; the midpoint at a = 1: 1.33;
/// its 1.0025 and 1.026 at 0.25 and 0.5 lie within a few errors of 1, so there only the
/// agreement is asserted). 4000 recorded steps of 3000 samples: the variance of the mean
/// of v-normalised squares is 2/3000 per step, inflated by the correlation time
/// (1 + A^2)/(1 - A^2) steps: relative errors of 0.001-0.003.
#[test]
fn every_scheme_has_its_exact_ornstein_uhlenbeck_variance() {
    for (kind, drift) in dynamics() {
        for a in [0.25, 0.5, 1.0] {
            let est = ou_estimate(kind, drift, a, 4000);
            let exact = ou_variance(kind, a);
            let z = (est.mean - exact) / est.se;
            eprintln!(
                "{} drift {}: a = {a}: v = {:.5} +- {:.5} (exact {exact:.5}, z = {z:.2})",
                kind.name(),
                drift.name(),
                est.mean,
                est.se
            );
            assert!(z.abs() < 3.0, "{}: a = {a}: z = {z}", kind.name());
            if (exact - 1.0).abs() > 6.0 * est.se {
                assert!(
                    (est.mean - 1.0).abs() > 3.0 * est.se,
                    "{}: a = {a}: cannot tell the discrete variance from 1",
                    kind.name()
                );
            }
        }
    }
}

/// A statistic of free particles under a scheme: `n` particles from uniform positions in
/// the unit cell, k_B T = 1, 8000 steps of `dt` after a burn-in of 1000; the per-step value
/// of `statistic`, blocked.
fn free_particles(
    dynamics: (SchemeKind, Drift),
    hydro: ModalMobility,
    n: usize,
    dt: f64,
    seed: u64,
    statistic: impl Fn(&[Vec3]) -> f64,
) -> Estimate {
    let mut draws = Draws::from_key(seed ^ 0x5eed);
    let x: Vec<Vec3> = (0..n)
        .map(|_| [draws.uniform(), draws.uniform(), draws.uniform()])
        .collect();
    let (burn, steps) = (1000, 8000);
    let mut series = Vec::new();
    run(
        dynamics,
        hydro,
        Vec::new(),
        x,
        dt,
        seed,
        burn + steps,
        |step, x| {
            if step >= burn {
                series.push(statistic(x));
            }
        },
    );
    blocking(&series)
}

/// <cos(4 pi x3 / L3)> (the harmonic in which 1/m varies) of free particles of mobility
/// m(x3) = 1 + cos^2(2 pi x3 / L3) = 1.5 + 0.5 cos(4 pi x3 / L3) under a scheme: 2000
/// particles, L3 = 1, rms step along x3 of about 0.02 L3 (dt = 1.3e-4).
fn varying_mobility_harmonic(kind: SchemeKind, drift: Drift) -> Estimate {
    let hydro = ModalMobility::varying(Grid::new([8, 8, 8], 1.0 / 8.0), 1.0, 1.0);
    free_particles((kind, drift), hydro, 2000, 4e-4 / (2.0 * 1.5), 31, |x| {
        x.iter().map(|p| (4.0 * PI * p[2]).cos()).sum::<f64>() / x.len() as f64
    })
}

/// With the drift every scheme samples the uniform density of free particles whose
/// mobility varies (<cos 4 pi x3> = 0), and without it Euler-Maruyama samples the Ito
/// density 1/m: for m = A + B cos phi, <cos phi> = (sqrt(A^2 - B^2) - A) / B = -0.1716.
/// Tolerance 3 standard errors; the error is about 0.0015 (the harmonic's relaxation time
/// 1 / (m (4 pi)^2) is about 30 steps, so 8000 steps of 2000 particles give about 2.5e5
/// independent samples of variance 1/2), and the drift-free bias is over 100 of them. The
/// schemes' own O(dt) error of the drift is about (2 pi step / (L/2))^2 / 8 = 8e-3 of the
/// effect, 1.3e-3 here, below the error (measured at a quarter and four times this dt:
/// -0.0015 +- 0.0014 and +0.0012 +- 0.0026 for Euler-Maruyama with the drift).
#[test]
fn a_varying_mobility_is_sampled_uniformly_with_the_drift_and_as_one_over_m_without() {
    let (a, b) = (1.5f64, 0.5f64);
    let ito = ((a * a - b * b).sqrt() - a) / b;
    uniform_with_the_drift("<cos 4 pi x3>", ito, varying_mobility_harmonic);
}

/// Every scheme with the drift gives a statistic of free particles whose uniform value is
/// 0, and Euler-Maruyama without it the drift-free Ito value `ito`: within 3 standard
/// errors, each below 0.01.
fn uniform_with_the_drift(what: &str, ito: f64, measure: impl Fn(SchemeKind, Drift) -> Estimate) {
    for (kind, drift) in dynamics() {
        let est = measure(kind, drift);
        let expected = match drift {
            Drift::Rfd => 0.0,
            Drift::None => ito,
        };
        let z = (est.mean - expected) / est.se;
        eprintln!(
            "{} drift {}: {what} = {:.5} +- {:.5} (expected {expected:.4}, z = {z:.2})",
            kind.name(),
            drift.name(),
            est.mean,
            est.se
        );
        assert!(est.se < 0.01, "{}: error {}", kind.name(), est.se);
        assert!(z.abs() < 3.0, "{} {}: z = {z}", kind.name(), drift.name());
    }
}

/// <cos(2 pi (x3_a - x3_b) / L3)> of free pairs whose mobility couples them
/// ([`ModalMobility::pairs`], m0 = lambda = 1, L3 = 1): 1000 pairs, rms relative step
/// along x3 of about 0.02 L3 (the relative mobility is 2 to 6: sqrt(2 x 4 x dt) = 0.02).
fn pair_harmonic(kind: SchemeKind, drift: Drift) -> Estimate {
    let hydro = ModalMobility::pairs(Grid::new([8, 8, 8], 1.0 / 8.0), 1.0, 1.0);
    free_particles((kind, drift), hydro, 2000, 4e-4 / 8.0, 37, |x| {
        let s: f64 = x
            .chunks_exact(2)
            .map(|p| (2.0 * PI * (p[0][2] - p[1][2])).cos())
            .sum();
        s / (x.len() / 2) as f64
    })
}

/// Pairs coupled by their mobility, H_ab = delta_ab + 1 + cos(2 pi (x3_a - x3_b)), the
/// self mobility constant: the thermal drift is all pair part (k_B T dH_ab/dx3_b), and
/// with it every scheme samples uniform separations (<cos 2 pi dx3> = 0); without it the
/// drift-free Ito density of the pair solves (m_rel p)'' = 0 in the separation, p
/// proportional to 1/m_rel = 1/(4 - 2 cos), so <cos> = (sqrt(12) - 4)/(-2) = 0.2679. The
/// error is about 0.004 (the separation's harmonic relaxes in about 130 steps: 1000 pairs
/// x 8000 steps give some 3e4 independent samples of variance 1/2); 3 standard errors.
#[test]
fn coupled_pairs_are_uniform_in_their_separation_with_the_drift() {
    let ito = (12f64.sqrt() - 4.0) / -2.0;
    uniform_with_the_drift("<cos 2 pi dx3>", ito, pair_harmonic);
}
