//! Accuracy against cost for interacting particles: the WCA fluid of the pair-statistics
//! checks (256 particles, volume fraction 0.078, `selm_core::validate::pairs`) under each
//! scheme over a range of dt, g(r) over [0.9, 2.5] sigma against a Metropolis Monte Carlo
//! of the same potential. Every run covers the same simulated time (2000 ns of burn-in,
//! 1000 frames every 40 ns), so that every dt has about the same statistics. Prints, per
//! scheme, dt and seed: the mean excess g/g_MC - 1 over [1.2, 2.5] sigma (what "within
//! 1 %" is read on), the largest |z| of a bin, and the wall time per ns of simulated time;
//! a run that goes unstable says so. `SELM_PAIR_SCHEMES` (a comma-separated subset of
//! em-rfd, midpoint, lm), `SELM_PAIR_DTS` (the same dts for every scheme), `SELM_PAIR_SEEDS`
//! (default 5,11), `SELM_PAIR_MOBILITY` (mesh or free_draining). Not a test: nothing is
//! asserted.

use selm_core::validate::pairs::{self, Mobility, SIGMA};
use selm_core::{Drift, SchemeKind};
use std::time::Instant;

fn main() {
    let list = |k: &str| std::env::var(k).ok();
    let only = list("SELM_PAIR_SCHEMES");
    let seeds: Vec<u64> = list("SELM_PAIR_SEEDS")
        .map(|v| v.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or_else(|| vec![5, 11]);
    let mobility = match list("SELM_PAIR_MOBILITY").as_deref() {
        Some("free_draining") => Mobility::FreeDraining,
        _ => Mobility::Mesh,
    };
    let dts_given: Option<Vec<f64>> =
        list("SELM_PAIR_DTS").map(|v| v.split(',').filter_map(|x| x.parse().ok()).collect());
    let (n, cells, dx) = pairs::FLUID;
    let bins = 16;
    let mc = pairs::bins(&pairs::monte_carlo(
        n,
        cells as f64 * dx,
        4000,
        0.9 * SIGMA,
        0.1 * SIGMA,
        bins,
    ));
    println!("scheme               dt [ns]  seed  excess %  max |z|  wall s / ns");
    for (label, scheme, dts) in [
        ("em-rfd", SchemeKind::EulerMaruyama, vec![1.0, 2.0, 4.0]),
        ("midpoint", SchemeKind::Midpoint, vec![2.0, 4.0, 8.0]),
        (
            "lm",
            SchemeKind::LeimkuhlerMatthews,
            vec![2.0, 4.0, 8.0, 16.0],
        ),
    ] {
        if only
            .as_ref()
            .is_some_and(|o| !o.split(',').any(|x| x == label))
        {
            continue;
        }
        for &dt in dts_given.as_ref().unwrap_or(&dts) {
            for &seed in &seeds {
                let t0 = Instant::now();
                let run = std::panic::catch_unwind(|| {
                    pairs::wca_frames((scheme, Drift::Rfd), dt, seed, mobility, 1000, bins)
                });
                let wall = t0.elapsed().as_secs_f64();
                let Ok(frames) = run else {
                    println!("{:<20} {dt:>7} {seed:>5}  unstable", scheme.name());
                    continue;
                };
                let c = pairs::compare(&pairs::bins(&frames), &mc);
                println!(
                    "{:<20} {dt:>7} {seed:>5} {:>+9.3} {:>8.2} {:>12.5}",
                    scheme.name(),
                    100.0 * c.mean_excess,
                    c.worst,
                    wall / 42_000.0
                );
            }
        }
    }
}
