#![allow(clippy::needless_range_loop)]
//! Regime I (time-dependent fluctuating Stokes, notes sec. 5) at the solver level, in units
//! mu = rho = dx = k_B T = 1: equipartition of the modes at s = 0 and under a frozen strain
//! s = 1/2 against the per-node covariances of notes sec. 5; exact decay of a mode at
//! exp(-(mu/rho) lam t) and the noise's lag correlation; momentum; the long-time limit of
//! Regime II.

mod common;

use rustfft::num_complex::Complex64;
use selm_core::hydro::{Hydrodynamics, QuasiSteady, StepNoise, TimeDependent, UnsteadyFluid};
use selm_core::kernel::{KernelKind, Peskin4};
use selm_core::noise::Streams;
use selm_core::stokes::Stokes;
use selm_core::timers::StageTimers;
use selm_core::{Cell, Grid, Vec3};

/// Per-node covariance of the velocity components (c11, c22, c33, c13) from the state by
/// Parseval: (1/N) sum_m w_a w_b = (1/N^2) sum_k Re(w_a(k) w_b(k)*), over the full spectrum.
fn node_covariance(g: Grid, s: &[Vec<Complex64>; 3]) -> [f64; 4] {
    let (n1, nh) = (g.n[0], g.n1_half());
    let n = g.len() as f64;
    let mut c = [0.0; 4];
    for i in 0..g.spectrum_len() {
        let k1 = i % nh;
        let w = if k1 == 0 || (n1 % 2 == 0 && k1 == n1 / 2) {
            1.0
        } else {
            2.0
        };
        for (slot, (a, b)) in [(0, 0), (1, 1), (2, 2), (0, 2)].iter().enumerate() {
            c[slot] += w * (s[*a][i] * s[*b][i].conj()).re;
        }
    }
    c.map(|v| v / (n * n))
}

fn equipartition(strain: f64) -> ([f64; 4], [f64; 4]) {
    let grid = Grid::new([32, 32, 32], 1.0);
    let cell = Cell::new(grid.lengths(), strain);
    let mut td = TimeDependent::<Peskin4, 4>::new(grid, 1.0, 1.0, false);
    let mut t = StageTimers::default();
    let mut out: Vec<Vec3> = Vec::new();
    // dt = 300: the slowest mode decays by exp(-(2 pi/32)^2 300) = 1e-5 per step, so
    // successive states are independent draws of the stationary law
    let k = 60;
    let mut samples = Vec::with_capacity(k);
    for step in 0..k as u64 + 1 {
        td.step(
            &[],
            &cell,
            None,
            300.0,
            Some(StepNoise {
                streams: Streams::new(4),
                step,
                kt: 1.0,
                also: None,
                share: 1.0,
            }),
            &mut out,
            &mut t,
        );
        if step > 0 {
            samples.push(node_covariance(td.grid(), td.state()));
        }
    }
    let mean: [f64; 4] =
        std::array::from_fn(|c| samples.iter().map(|s| s[c]).sum::<f64>() / k as f64);
    let se: [f64; 4] = std::array::from_fn(|c| {
        let var = samples
            .iter()
            .map(|s| (s[c] - mean[c]).powi(2))
            .sum::<f64>()
            / (k - 1) as f64;
        (var / k as f64).sqrt()
    });
    (mean, se)
}

/// Notes sec. 5: per node and component (2/3)(1 - 8/N^3) + 7/N^3 = 0.666718 at N = 32,
/// s = 0; at s = 0.5 the diagonal 0.6748, 0.6719, 0.6536 and C13 = +0.0832 (4 digits, so
/// the tolerance adds half a unit of the last digit to 4 standard errors of the mean of 60
/// independent snapshots).
#[test]
fn equipartition_at_zero_and_frozen_strain() {
    let (m, se) = equipartition(0.0);
    let want0: f64 = (2.0 / 3.0) * (1.0 - 8.0 / 32768.0) + 7.0 / 32768.0;
    assert!((want0 - 0.666718).abs() < 1e-6);
    for c in 0..3 {
        assert!(
            (m[c] - want0).abs() < 4.0 * se[c],
            "s = 0 component {c}: {} +- {}",
            m[c],
            se[c]
        );
    }
    assert!(m[3].abs() < 4.0 * se[3]);
    eprintln!("s = 0: {m:?} +- {se:?}");
    let (m, se) = equipartition(0.5);
    eprintln!("s = 0.5: {m:?} +- {se:?}");
    for (c, want) in [0.6748, 0.6719, 0.6536, 0.0832].iter().enumerate() {
        assert!(
            (m[c] - want).abs() < 4.0 * se[c] + 5e-5,
            "s = 0.5 entry {c}: {} +- {} vs {want}",
            m[c],
            se[c]
        );
    }
    // the trace is strain invariant
    assert!(
        (m[0] + m[1] + m[2] - 3.0 * (2.0 / 3.0 * (1.0 - 8.0 / 32768.0) + 7.0 / 32768.0)).abs()
            < 4.0 * (se[0] + se[1] + se[2])
    );
}

/// Without noise or forces each mode decays as exp(-(mu/rho) lam t) exactly; with noise the
/// lag-one correlation of a mode is exp(-(mu/rho) lam dt) (estimated over 4000 steps and
/// the 2 x 6 projected components of the |n| = 1 shell; the estimate of a correlation r
/// from n samples has s.e. about (1 - r^2)/sqrt(n)).
#[test]
fn modes_decay_at_the_viscous_rate() {
    let grid = Grid::new([12, 12, 12], 1.0);
    let cell = Cell::new(grid.lengths(), 0.0);
    let (mu, rho) = (1.3, 0.7);
    let stokes = Stokes::new(grid, mu);
    let mut td = TimeDependent::<Peskin4, 4>::new(grid, mu, rho, false);
    let nh = grid.n1_half();
    let idx = |k: [usize; 3]| k[0] + nh * (k[1] + 12 * k[2]);
    // a divergence-free initial state in a few modes: component 2 for k = (k1, 0, 0)
    let modes = [[1usize, 0, 0], [3, 0, 0], [5, 0, 0]];
    for k in modes {
        td.state_mut()[1][idx(k)] = Complex64::new(1.0, -0.5);
    }
    let mut t = StageTimers::default();
    let mut out: Vec<Vec3> = Vec::new();
    let dt = 0.3;
    for _ in 0..10 {
        td.step(&[], &cell, None, dt, None, &mut out, &mut t);
    }
    for k in modes {
        let lam = stokes.symbol(k, 0.0).lam;
        let want = Complex64::new(1.0, -0.5) * (-(mu / rho) * lam * 10.0 * dt).exp();
        let got = td.state()[1][idx(k)];
        assert!(
            (got - want).norm() < 1e-13 * want.norm().max(1e-300) + 1e-300,
            "{k:?}: {got} vs {want}"
        );
    }
    // with noise: lag-one correlation of the |n| = 1 shell
    let mut td = TimeDependent::<Peskin4, 4>::new(grid, mu, rho, false);
    let shell = [
        [1usize, 0, 0],
        [0, 1, 0],
        [0, 0, 1],
        [0, 11, 0],
        [0, 0, 11],
        [1, 11, 0],
    ];
    let lam = stokes.symbol([1, 0, 0], 0.0).lam;
    let r_want = (-(mu / rho) * lam * dt).exp();
    let (mut c0, mut c1) = (0.0, 0.0);
    let mut prev: Vec<Complex64> = Vec::new();
    let n = 4000;
    for step in 0..n {
        td.step(
            &[],
            &cell,
            None,
            dt,
            Some(StepNoise {
                streams: Streams::new(9),
                step,
                kt: 1.0,
                also: None,
                share: 1.0,
            }),
            &mut out,
            &mut t,
        );
        let now: Vec<Complex64> = shell
            .iter()
            .filter(|k| stokes.symbol(**k, 0.0).lam == lam)
            .flat_map(|k| (0..3).map(move |c| (c, *k)))
            .map(|(c, k)| td.state()[c][idx(k)])
            .collect();
        if !prev.is_empty() {
            for (a, b) in now.iter().zip(&prev) {
                c0 += b.norm_sqr();
                c1 += (a * b.conj()).re;
            }
        }
        prev = now;
    }
    let r = c1 / c0;
    eprintln!("lag-one correlation {r} vs {r_want}");
    let se = (1.0 - r_want * r_want) / ((n as f64) * 4.0).sqrt();
    assert!(
        (r - r_want).abs() < 4.0 * se,
        "lag-one correlation {r} vs {r_want} (se {se})"
    );
}

/// With internal forces the total momentum stays zero; with a net force and the mean flow
/// kept, it grows by exactly the force times the time (eq. 3.5).
#[test]
fn momentum_changes_only_by_the_applied_force() {
    let grid = Grid::new([8, 8, 8], 1.0);
    let cell = Cell::new(grid.lengths(), 0.2);
    let pos = vec![[1.2, 3.4, 7.9], [2.0, 3.1, 0.4], [5.5, 5.5, 5.5]];
    let internal = vec![[1.0, -2.0, 0.5], [-1.0, 2.0, -0.5], [0.0; 3]];
    let net = vec![[1.0, -2.0, 0.5], [0.0; 3], [0.25, 0.0, 0.0]];
    let mut t = StageTimers::default();
    let mut out = vec![[0.0; 3]; 3];
    let mut a = TimeDependent::<Peskin4, 4>::new(grid, 1.0, 1.0, true);
    let mut b = TimeDependent::<Peskin4, 4>::new(grid, 1.0, 1.0, true);
    let dt = 0.4;
    for step in 0..50 {
        a.step(
            &pos,
            &cell,
            Some(&internal),
            dt,
            Some(StepNoise {
                streams: Streams::new(1),
                step,
                kt: 1.0,
                also: None,
                share: 1.0,
            }),
            &mut out,
            &mut t,
        );
        b.step(
            &pos,
            &cell,
            Some(&net),
            dt,
            Some(StepNoise {
                streams: Streams::new(1),
                step,
                kt: 1.0,
                also: None,
                share: 1.0,
            }),
            &mut out,
            &mut t,
        );
        let p = a.momentum();
        assert!(p.iter().all(|v| v.abs() < 1e-12), "{p:?}");
        let q = b.momentum();
        let time = (step + 1) as f64 * dt;
        for (c, want) in [1.25 * time, -2.0 * time, 0.5 * time].iter().enumerate() {
            assert!(
                (q[c] - want).abs() < 1e-10 * want.abs().max(1.0),
                "{c}: {} vs {want}",
                q[c]
            );
        }
    }
}

/// When every mode relaxes within a step (x = (mu/rho) lam dt >> 1 for all of them) the
/// displacement of a forced particle is Regime II's dt H F.
#[test]
fn long_steps_give_the_quasi_steady_displacement() {
    let grid = Grid::new([12, 12, 12], 1.0);
    let cell = Cell::new(grid.lengths(), 0.3);
    let pos = vec![[2.2, 3.4, 5.9], [5.0, 3.1, 9.4]];
    let f = vec![[1.0, -2.0, 0.5], [-1.0, 2.0, -0.5]];
    let mut t = StageTimers::default();
    let (mut d1, mut d2) = (vec![[0.0; 3]; 2], vec![[0.0; 3]; 2]);
    let mut qs = QuasiSteady::<Peskin4, 4>::new(grid, 1.0);
    let dt = 1e4; // slowest x = (2 pi/12)^2 1e4 = 2.7e3 (rho = 1)
    qs.solve(&pos, &cell, Some(&f), dt, None, &mut d1, &mut t);
    let mut td = TimeDependent::<Peskin4, 4>::new(grid, 1.0, 1.0, false);
    td.step(&pos, &cell, Some(&f), dt, None, &mut d2, &mut t);
    // the second step starts from the steady state of the first: exactly dt H F then
    td.step(&pos, &cell, Some(&f), dt, None, &mut d2, &mut t);
    for (a, b) in d1.iter().zip(&d2) {
        for c in 0..3 {
            assert!(
                (a[c] - b[c]).abs() < 1e-9 * a[c].abs().max(1e-3 * dt),
                "{a:?} vs {b:?}"
            );
        }
    }
}

use selm_core::forces::{ConstantForce, Force};
use selm_core::{Regime, ShearProtocol, Simulation, SimulationParams, System};

fn params(n: usize, dt: f64, shear: ShearProtocol, thermal: bool) -> SimulationParams {
    common::unit_params(n, dt, shear, thermal, 31)
}

/// A steady pair of opposite forces: once the fluid has relaxed, the displacement per step
/// in Regime I is Regime II's dt H F (deterministic, forces small enough that the particles
/// barely move while the fluid relaxes).
#[test]
fn a_steady_force_gives_the_quasi_steady_drift() {
    let p = params(12, 0.5, ShearProtocol::None, false);
    let pos = vec![[2.2, 3.4, 5.9], [6.0, 3.1, 9.4]];
    let terms = || -> Vec<Box<dyn Force>> {
        vec![
            Box::new(ConstantForce {
                particles: vec![0],
                force: [1e-3, -2e-3, 5e-4],
            }),
            Box::new(ConstantForce {
                particles: vec![1],
                force: [-1e-3, 2e-3, -5e-4],
            }),
        ]
    };
    let mut one = Simulation::new(System::new(
        SimulationParams {
            regime: Regime::TimeDependent { keep_mean: false },
            ..p
        },
        pos.clone(),
        terms(),
    ))
    .unwrap();
    // the slowest mode relaxes at (2 pi/12)^2 = 0.27: 400 steps = 55 relaxation times
    for _ in 0..400 {
        one.step().unwrap();
    }
    let before = one.positions().to_vec();
    one.step().unwrap();
    let cell = *one.cell();
    let drift: Vec<Vec3> = one
        .positions()
        .iter()
        .zip(&before)
        .map(|(a, b)| cell.separation(*b, *a))
        .collect();
    let mut qs = QuasiSteady::<Peskin4, 4>::new(p.grid, 1.0);
    let f = vec![[1e-3, -2e-3, 5e-4], [-1e-3, 2e-3, -5e-4]];
    let mut want = vec![[0.0; 3]; 2];
    qs.solve(
        &before,
        &cell,
        Some(&f),
        0.5,
        None,
        &mut want,
        &mut StageTimers::default(),
    );
    for (a, b) in drift.iter().zip(&want) {
        for c in 0..3 {
            assert!(
                (a[c] - b[c]).abs() < 1e-3 * b.iter().fold(0.0f64, |m, v| m.max(v.abs())),
                "{a:?} vs {b:?}"
            );
        }
    }
}

/// The long-time diffusion coefficient of a free particle in Regime I equals k_B T mu_self of
/// Regime II on the same mesh. The MSD slope is taken between lags T1 = 60 and T2 = 180
/// steps of each window (dt = 0.5): the offset of a velocity with memory, -2 D tau, cancels,
/// and the slowest mode's memory (tau = 3.6) is gone by T1 = 30. Error: the spread of the
/// per-window slopes over sqrt(windows) (windows are consecutive and nearly independent);
/// tolerance 4 s.e.
#[test]
fn free_diffusion_matches_regime_two() {
    let n = 12;
    let p = params(n, 0.5, ShearProtocol::None, true);
    let pos: Vec<Vec3> = (0..6)
        .map(|i| {
            [
                1.0 + 1.9 * i as f64,
                2.0 + 3.7 * i as f64 % 12.0,
                5.5 + 4.1 * i as f64 % 12.0,
            ]
        })
        .collect();
    let mut sim = Simulation::new(System::new(
        SimulationParams {
            regime: Regime::TimeDependent { keep_mean: false },
            ..p
        },
        pos,
        Vec::new(),
    ))
    .unwrap();
    for _ in 0..60 {
        sim.step().unwrap();
    }
    let (t1, t2) = (60usize, 180usize);
    let windows = 300;
    let mut slopes = Vec::with_capacity(windows);
    for _ in 0..windows {
        let x0: Vec<Vec3> = sim.unwrapped_positions().collect();
        let mut m1 = 0.0;
        for k in 1..=t2 {
            sim.step().unwrap();
            if k == t1 || k == t2 {
                let msd: f64 = sim
                    .unwrapped_positions()
                    .zip(&x0)
                    .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f64>())
                    .sum::<f64>()
                    / x0.len() as f64;
                if k == t1 {
                    m1 = msd;
                } else {
                    slopes.push((msd - m1) / (6.0 * (t2 - t1) as f64 * 0.5));
                }
            }
        }
    }
    let mean = slopes.iter().sum::<f64>() / windows as f64;
    let var = slopes.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / (windows - 1) as f64;
    let se = (var / windows as f64).sqrt();
    let want = selm_core::hydro::mobility::cell_averaged_self_mobility(KernelKind::Peskin4, n, 4)
        / (6.0 * std::f64::consts::PI);
    eprintln!("Regime I D = {mean:.5} +- {se:.5}, Regime II kT mu_self = {want:.5}");
    assert!((mean - want).abs() < 4.0 * se, "D {mean} +- {se} vs {want}");
    assert!(se < 0.05 * want, "too few samples: se {se}");
}

/// The equilibrium per-node covariance C13 at strain s: (1/N) sum over modes n != 0 of
/// P_13(s) (each mode's covariance is k_B T/(rho dx^3) P).
fn c13_theory(stokes: &Stokes, grid: Grid, s: f64) -> f64 {
    let (n1, nh) = (grid.n[0], grid.n1_half());
    let mut c = 0.0;
    for i in 1..grid.spectrum_len() {
        let k = [i % nh, (i / nh) % grid.n[1], i / (nh * grid.n[1])];
        let w = if k[0] == 0 || (n1 % 2 == 0 && k[0] == n1 / 2) {
            1.0
        } else {
            2.0
        };
        c += w * stokes.symbol(k, s).projection()[0][2];
    }
    c / grid.len() as f64
}

/// Steady shear well below the slowest relaxation rate: the velocity covariance follows the
/// equilibrium covariance of the current frame strain (notes sec. 5; paper sec. 5, app. B),
/// checked on C13, which is odd in the strain. The mean velocity stays zero (the profile is
/// u_inf). At a rate comparable to the relaxation rates it lags behind the frame.
#[test]
fn slow_shear_keeps_the_covariance_of_the_current_strain() {
    let n = 12;
    let grid = Grid::new([n, n, n], 1.0);
    let stokes = Stokes::new(grid, 1.0);
    let run = |rate: f64| -> (f64, f64, f64, f64) {
        let p = params(n, 1.0, ShearProtocol::Steady { rate, start: 0.0 }, true);
        let mut sim = Simulation::new(System::new(
            SimulationParams {
                regime: Regime::TimeDependent { keep_mean: false },
                ..p
            },
            vec![[1.0; 3]],
            Vec::new(),
        ))
        .unwrap();
        let (mut dev, mut dev2, mut mean_w) = (0.0, 0.0, 0.0);
        let k = 3000;
        for _ in 0..k {
            sim.step().unwrap();
            let td = sim.unsteady_fluid().unwrap();
            let c = node_covariance(grid, td.state())[3];
            let d = c - c13_theory(&stokes, grid, sim.cell().strain);
            dev += d / k as f64;
            dev2 += d * d / k as f64;
            mean_w += td.state()[0][0].re / k as f64;
        }
        // lag of the covariance behind the frame: the part of the deviation odd in the
        // direction of shear, <d sign(s_f)> would cancel over a cycle, so report the rms
        (
            dev,
            ((dev2 - dev * dev) / k as f64).sqrt(),
            mean_w,
            dev2.sqrt(),
        )
    };
    // slowest relaxation rate (2 pi/12)^2 = 0.27; rate 1e-3 is 270 times slower
    let (dev, se, mean_w, rms) = run(1e-3);
    eprintln!("slow shear: C13 - theory = {dev:.5} +- {se:.5}, rms {rms:.5}");
    // successive samples are correlated over the slowest modes' time (about 4 steps), so the
    // naive s.e. is inflated by sqrt(2 x 4) for the tolerance
    assert!(dev.abs() < 4.0 * se * 8f64.sqrt(), "{dev} +- {se}");
    assert_eq!(mean_w, 0.0);
    let (dev_fast, se_fast, _, rms_fast) = run(0.2);
    eprintln!(
        "fast shear (rate 0.2): C13 - theory = {dev_fast:.5} +- {se_fast:.5}, rms {rms_fast:.5}"
    );
    // the fast run lags: its deviation from the current strain's covariance is larger
    assert!(rms_fast > 1.2 * rms, "rms {rms_fast} vs slow {rms}");
}

/// The velocity's shell spectrum is flat at 1 at equilibrium (each shell's mean |w|^2 over
/// its equilibrium value), within 4 s.e. from 30 independent snapshots.
#[test]
fn shell_spectrum_is_flat_at_equilibrium() {
    let grid = Grid::new([16, 16, 16], 1.0);
    let cell = Cell::new(grid.lengths(), 0.3);
    let mut td = TimeDependent::<Peskin4, 4>::new(grid, 1.0, 1.0, false);
    let mut t = StageTimers::default();
    let mut out: Vec<Vec3> = Vec::new();
    let k = 30;
    let mut per_shell: Vec<Vec<f64>> = Vec::new();
    for step in 0..k as u64 {
        td.step(
            &[],
            &cell,
            None,
            300.0,
            Some(StepNoise {
                streams: Streams::new(6),
                step,
                kt: 1.0,
                also: None,
                share: 1.0,
            }),
            &mut out,
            &mut t,
        );
        let sp = td.shell_spectrum(0.3, 1.0);
        per_shell.resize(sp.len(), Vec::new());
        for (i, (_, _, r)) in sp.iter().enumerate() {
            per_shell[i].push(*r);
        }
    }
    for (i, v) in per_shell.iter().enumerate() {
        let m = v.iter().sum::<f64>() / k as f64;
        let se = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / ((k - 1) * k) as f64).sqrt();
        assert!((m - 1.0).abs() < 4.0 * se + 1e-12, "shell {i}: {m} +- {se}");
    }
}
