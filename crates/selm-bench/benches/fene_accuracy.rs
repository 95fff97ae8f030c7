//! Accuracy against cost: FENE dimers (b = 15, the check of docs/physics.md) with
//! Euler-Maruyama without and with the thermal drift, the midpoint scheme and the
//! Leimkuhler-Matthews scheme, over a
//! range of dt (`SELM_FENE_DTS`, default 0.0625, 0.125, 0.25, 0.5), each run 64 dimers
//! over the same simulated time `SELM_FENE_TIME` (default 25 000: 100 000 steps at
//! dt = 0.25, the suite's check), so that every dt has about the same statistics. Prints
//! the error of <Q^2> (with its standard error), the radial distribution's error as an
//! equivalent <Q^2> error (with what the run resolves), and the wall time per unit of
//! simulated time, so that the largest dt within 1 % and its cost can be read off.
//! `SELM_FENE_SCHEMES` picks a subset (em, em-rfd, midpoint, lm). Not a test: nothing is
//! asserted.

use selm_core::validate::dynamics::fene_dimer_boltzmann_with;
use selm_core::{Drift, SchemeKind};
use std::time::Instant;

fn main() {
    let time: f64 = std::env::var("SELM_FENE_TIME")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(25_000.0);
    let dts: Vec<f64> = std::env::var("SELM_FENE_DTS")
        .ok()
        .map(|v| v.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or_else(|| vec![0.0625, 0.125, 0.25, 0.5]);
    println!(
        "scheme          drift dt     <Q^2> err %  s.e. %  distribution %  resolution %  wall s / unit time"
    );
    // SELM_FENE_SCHEMES: a comma-separated subset of em, em-rfd, midpoint, lm
    let only = std::env::var("SELM_FENE_SCHEMES").ok();
    for (label, scheme, drift) in [
        ("em", SchemeKind::EulerMaruyama, Drift::None),
        ("em-rfd", SchemeKind::EulerMaruyama, Drift::Rfd),
        ("midpoint", SchemeKind::Midpoint, Drift::Rfd),
        ("lm", SchemeKind::LeimkuhlerMatthews, Drift::Rfd),
    ] {
        if only
            .as_ref()
            .is_some_and(|o| !o.split(',').any(|x| x == label))
        {
            continue;
        }
        for &dt in &dts {
            let steps = (time / dt).round() as u64;
            let t0 = Instant::now();
            let (_, e) = fene_dimer_boltzmann_with(scheme, drift, dt, steps);
            let wall = t0.elapsed().as_secs_f64();
            println!(
                "{:<15} {:<5} {:<6} {:>+11.3} {:>7.3} {:>15.3} {:>13.3} {:>19.4}",
                scheme.name(),
                drift.name(),
                dt,
                100.0 * e.q2,
                100.0 * e.q2_se,
                100.0 * e.distribution,
                100.0 * e.resolution,
                wall / (steps as f64 * dt)
            );
        }
    }
}
