//! The schemes' thermal drift against the divergence of the method's own mobility, and the
//! midpoint scheme's noise covariance.

use super::*;
use crate::geom::{Cell, Vec3};
use crate::hydro::{FluidParams, Hydrodynamics, Regime, StepNoise};
use crate::kernel::KernelKind;
use crate::mesh::Grid;
use crate::noise::Streams;
use crate::timers::StageTimers;

/// mu = 1, dx = 1, k_B T = 1.
fn fluid() -> FluidParams {
    FluidParams {
        viscosity: 1.0,
        density: 1.0,
        temperature: 1.0 / crate::units::BOLTZMANN,
        fluctuations: true,
    }
}

/// An 8 x 8 x 8 lattice of particles 2 dx apart on a 16^3 mesh, each off its node by a
/// fixed, irregular fraction of a cell (the drift vanishes at nodes and cell centres).
/// Their blobs overlap: the reference is the divergence of the whole configuration's
/// mobility, pair terms included, and many particles a solve make many samples a step.
fn lattice() -> Vec<Vec3> {
    let h = |i: usize, a: usize| ((i * 7919 + a * 104_729 + 17) % 1009) as f64 / 1009.0;
    let mut x = Vec::new();
    for k in 0..8 {
        for j in 0..8 {
            for i in 0..8 {
                let p = x.len();
                x.push([
                    2.0 * i as f64 + 0.1 + 0.8 * h(p, 0),
                    2.0 * j as f64 + 0.1 + 0.8 * h(p, 1),
                    2.0 * k as f64 + 0.1 + 0.8 * h(p, 2),
                ]);
            }
        }
    }
    x
}

/// k_B T dt (div_X H)_i of the method, from central differences of H's columns:
/// sum over particles j and axes b of d(H e_jb)/dX_jb, h = 1e-4 dx (truncation ~h^2 of a
/// kernel varying on dx, rounding ~1e-16/h: both below 1e-7 of the drift).
fn drift_reference(hydro: &mut dyn Hydrodynamics, x: &[Vec3], cell: &Cell, dt: f64) -> Vec<f64> {
    let m = x.len();
    let h = 1e-4;
    let mut div = vec![0.0; 3 * m];
    let mut t = StageTimers::default();
    let mut out = vec![[0.0; 3]; m];
    for j in 0..m {
        for b in 0..3 {
            let mut f = vec![[0.0; 3]; m];
            f[j][b] = 1.0;
            for sign in [1.0, -1.0] {
                let mut xp = x.to_vec();
                xp[j][b] += sign * h;
                hydro.displace(&xp, cell, Some(&f), 1.0, None, &mut out, &mut t);
                for i in 0..m {
                    for a in 0..3 {
                        div[3 * i + a] += sign * out[i][a] / (2.0 * h);
                    }
                }
            }
        }
    }
    let kt = fluid().kt();
    div.iter().map(|d| kt * dt * d).collect()
}

/// One step of `scheme` from `x` (no forces, no shear) with the noise keyed by `step`.
#[allow(clippy::too_many_arguments)]
fn advance(
    scheme: &mut dyn Scheme,
    hydro: &mut dyn Hydrodynamics,
    x: &[Vec3],
    cell: &Cell,
    dt: f64,
    step: u64,
    drift: Drift,
    out: &mut [Vec3],
) {
    let noise = Some(StepNoise::new(Streams::new(21), step, fluid().kt()));
    let forces = vec![[0.0; 3]; x.len()];
    let mut t = StageTimers::default();
    let mut ctx = StepContext::new(
        dt,
        step,
        0.0,
        (cell, cell),
        (0.0, 0.0),
        drift,
        x,
        &forces,
        noise,
        hydro,
        &[],
        &mut t,
    );
    scheme.advance(&mut ctx, out).expect("no forces");
}

/// The mean step of a scheme with the drift, less the same noise interpolated at the start
/// (a control variate with mean zero: it removes the O(sqrt dt) noise and leaves the drift
/// and the O(dt) fluctuations of the re-interpolation), projected on the reference drift:
/// the slope s_k = <e_k, r> / <r, r> of each step k, whose mean must be 1. The steps are
/// independent draws, so the standard error of the slope is the sample deviation of s_k
/// over sqrt(K), whatever the correlations between particles within a step.
fn drift_slopes(kinds: &[SchemeKind], kernel: KernelKind, steps: u64, dt: f64) -> Vec<(f64, f64)> {
    let grid = Grid::new([16, 16, 16], 1.0);
    let mut hydro = Regime::QuasiSteady
        .bind(kernel, grid, &fluid())
        .expect("fits");
    let x = lattice();
    let m = x.len();
    hydro.reserve(m, 2 * m).expect("fits");
    let cell = Cell::new(grid.lengths(), 0.0);
    let r = drift_reference(hydro.as_mut(), &x, &cell, dt);
    let rr: f64 = r.iter().map(|v| v * v).sum();
    kinds
        .iter()
        .map(|&kind| {
            let mut scheme = kind.make();
            scheme.reserve(m).expect("fits");
            let (mut d, mut c) = (vec![[0.0; 3]; m], vec![[0.0; 3]; m]);
            let mut t = StageTimers::default();
            let (mut sum, mut sum2) = (0.0, 0.0);
            let kt = fluid().kt();
            for k in 0..steps {
                let h = hydro.as_mut();
                advance(scheme.as_mut(), h, &x, &cell, dt, k, Drift::Rfd, &mut d);
                let ctrl = kind.draws().of(StepNoise::new(Streams::new(21), k, kt));
                h.displace(&x, &cell, None, dt, Some(ctrl), &mut c, &mut t);
                let s: f64 = (0..m)
                    .flat_map(|i| (0..3).map(move |a| (i, a)))
                    .map(|(i, a)| (d[i][a] - c[i][a]) * r[3 * i + a])
                    .sum::<f64>()
                    / rr;
                sum += s;
                sum2 += s * s;
            }
            let n = steps as f64;
            let mean = sum / n;
            let var = (sum2 / n - mean * mean) * n / (n - 1.0);
            (mean, (var / n).sqrt())
        })
        .collect()
}

/// Both schemes with drift = "rfd" step by k_B T dt div_X H on average (the divergence of
/// the method's own discrete mobility, by central differences): the slope of the mean
/// step on the reference is 1 within 4 standard errors, and the standard error is small
/// enough (< 0.1) that a scheme without the drift (slope 0) or with half of it (the spread
/// difference or the midpoint alone, slope about 1/2) fails. dt gives an rms step of
/// 0.1 dx. The schemes' drift carries an O(dt) error that is large for a small effect:
/// measured slopes (2500 steps, s.e. 0.05) are 0.97 / 0.95 / 0.90 for Euler-Maruyama and
/// 0.97 / 0.89 / 0.60 for the midpoint scheme at rms steps of 0.075 / 0.15 / 0.3 dx, about
/// 1 - (step/dx)^2 and 1 - 5 (step/dx)^2: the drift varies on dx, so its next order is
/// (2 pi step/dx)^2 / 8 of it. At 0.1 dx both are within 5 %.
#[test]
fn the_drift_of_both_schemes_is_the_divergence_of_the_mobility() {
    // rms step about 0.1 dx (the self mobility of peskin4 on this mesh is 0.03-0.04)
    let dt = 0.1 * 0.1 / (2.0 * 0.0445);
    // the one-step schemes: the Leimkuhler-Matthews drift is half made by the previous
    // step (X carries half of its noise), which steps from a fixed X do not have; its drift
    // is held to the exact answer in `exact.rs` and to uniform free particles in tier 2
    let kinds: Vec<SchemeKind> = SchemeKind::ALL
        .iter()
        .copied()
        .filter(|k| k.draws() != StepDraws::Averaged)
        .collect();
    for (kind, (slope, se)) in kinds
        .iter()
        .zip(drift_slopes(&kinds, KernelKind::Peskin4, 2500, dt))
    {
        eprintln!("{}: slope {slope:.4} +- {se:.4}", kind.name());
        assert!(se < 0.1, "{}: standard error {se}", kind.name());
        assert!(
            (slope - 1.0).abs() < 4.0 * se,
            "{}: slope {slope} +- {se}",
            kind.name()
        );
    }
}
