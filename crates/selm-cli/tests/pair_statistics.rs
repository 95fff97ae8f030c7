//! Equilibrium statistics of pairs under the method's dynamics (tier 2: about five
//! minutes): a dilute WCA gas has the pair-virial pressure n^2 k_B T B2 of the second virial
//! coefficient (B2 from quadrature of the Mayer function), a WCA fluid at a moderate
//! density has the radial distribution g(r) of a Metropolis Monte Carlo of the same
//! potential (`selm_core::validate::pairs`, independent of the dynamics) under every scheme
//! offered for interacting particles, and free particles are uniform in their separations
//! (g = 1) with the thermal drift, and not without it.

use selm_core::geom::Vec3;
use selm_core::noise::Draws;
use selm_core::rheology::blocking;
use selm_core::validate::pairs::{self, kt, wca_energy, Mobility, SIGMA};
use selm_core::{Drift, SchemeKind};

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
    let positions = pairs::lattice(n, l, 17);
    let dynamics = (SchemeKind::EulerMaruyama, Drift::Rfd);
    let mut sim = pairs::fluid(
        positions,
        cells,
        dx,
        2.5,
        17,
        dynamics,
        true,
        Mobility::Mesh,
    );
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

/// g(r) of a WCA fluid at volume fraction 0.078 from the dynamics against Monte Carlo,
/// bin by bin over r in [0.9, 2.5] sigma (16 bins), for each scheme offered for
/// interacting particles at its documented dt (docs/physics.md, "Pairs"): each side's mean
/// and standard error by blocking of its frames (1000 frames every 40 ns after 2000 ns);
/// accepted where |g_sim - g_mc| < 5 sqrt(se_sim^2 + se_mc^2) in every bin (a family-wise
/// false alarm below 3 x 16 x 5.7e-7 = 3e-5 for normal errors), the mean excess over
/// [1.2, 2.5] sigma below 1.5 % (the accuracy the docs claim is 1 %; the mean of 13 bins
/// has an error of about 0.3 %), and the contact peak above 1 on both sides (a liquid).
#[test]
#[ignore = "tier 2 (.ci/tier2): a WCA fluid under three schemes and a Monte Carlo, 2.5 minutes"]
fn a_wca_fluid_has_the_radial_distribution_of_monte_carlo() {
    let (n, cells, dx) = pairs::FLUID;
    let l = cells as f64 * dx;
    let bins = 16;
    let mc = pairs::bins(&pairs::monte_carlo(
        n,
        l,
        4000,
        0.9 * SIGMA,
        0.1 * SIGMA,
        bins,
    ));
    for (dynamics, dt) in [
        ((SchemeKind::EulerMaruyama, Drift::Rfd), 2.0),
        ((SchemeKind::Midpoint, Drift::Rfd), 2.0),
        ((SchemeKind::LeimkuhlerMatthews, Drift::Rfd), 4.0),
    ] {
        let frames = pairs::wca_frames(dynamics, dt, 5, Mobility::Mesh, 1000, bins);
        let sim = pairs::bins(&frames);
        let c = pairs::compare(&sim, &mc);
        for (b, ((s, m), z)) in sim.iter().zip(&mc).zip(&c.z).enumerate() {
            let r = pairs::bin_centre(b);
            eprintln!(
                "{} dt {dt}: r = {r:.2} sigma: g = {:.4} +- {:.4} (dynamics), {:.4} +- {:.4} (Monte Carlo), z = {z:+.2}",
                dynamics.0.name(),
                s.mean,
                s.se,
                m.mean,
                m.se
            );
            assert!(z.abs() < 5.0, "{}: bin {b}: z = {z}", dynamics.0.name());
        }
        let (worst, mean_excess) = (c.worst, c.mean_excess);
        eprintln!(
            "{} dt {dt}: largest |z| = {worst:.2}, mean excess over [1.2, 2.5] sigma {mean_excess:+.4}",
            dynamics.0.name()
        );
        assert!(
            mean_excess.abs() < 0.015,
            "{}: {mean_excess}",
            dynamics.0.name()
        );
        let peak =
            |e: &[selm_core::rheology::Estimate]| e.iter().map(|v| v.mean).fold(0.0, f64::max);
        assert!(peak(&sim) > 1.05 && peak(&mc) > 1.05);
    }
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
#[ignore = "tier 2 (.ci/tier2): free particles under four dynamics, 120000 steps, 5 minutes"]
fn free_particles_are_uniform_in_their_separations_with_the_drift_and_not_without() {
    let (n, cells, dx, dt) = (512, 16, 5.0, 5.0);
    let l = cells as f64 * dx;
    let excess = |dynamics: (SchemeKind, Drift)| {
        let mut d = Draws::from_key(77);
        let positions: Vec<Vec3> = (0..n)
            .map(|_| [d.uniform() * l, d.uniform() * l, d.uniform() * l])
            .collect();
        let mut sim = pairs::fluid(positions, cells, dx, dt, 5, dynamics, false, Mobility::Mesh);
        let mut frames = Vec::new();
        for _ in 0..7500 {
            for _ in 0..4 {
                sim.step().expect("stable");
            }
            frames.push(pairs::rdf(sim.positions(), sim.cell(), 0.25 * dx, 1.25 * dx, 1)[0] - 1.0);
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
    for scheme in [
        SchemeKind::EulerMaruyama,
        SchemeKind::Midpoint,
        SchemeKind::LeimkuhlerMatthews,
    ] {
        let e = excess((scheme, Drift::Rfd));
        assert!(
            e.mean.abs() < 4.0 * e.se + 0.2 * none.mean,
            "{scheme:?} with the drift: {e:?} (without: {none:?})"
        );
    }
}
