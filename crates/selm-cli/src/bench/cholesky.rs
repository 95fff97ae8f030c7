//! `selm bench --cholesky`: the stochastic displacements of M particles generated the
//! traditional way (paper sec. 1 and 7: a dense mobility H, its Cholesky factor L with
//! L L^T = 2 k_B T dt H, and x = L g) against the FFT route of Regime II (noise drawn in
//! Fourier space, projected and inverted in O(N log N + M), eq. 7.14). When particles move,
//! H changes every step, so the dense route pays the O(M^3) factorisation per sample; the
//! matrix-vector product alone (O(M^2)) is reported too. The dense linear algebra is
//! nalgebra's (unblocked, no BLAS). A covariance check confirms that both routes draw from
//! the same distribution: `DIR/cholesky.csv`, `DIR/cholesky.json`, `DIR/plots/cholesky`.

use super::{median, scaling::log_slope, Args};
use crate::plot::{self, Figure, Series};
use anyhow::{bail, Result};
use nalgebra::{DMatrix, DVector};
use selm_core::hydro::QuasiSteady;
use selm_core::kernel::Peskin4;
use selm_core::noise::{Purpose, Streams};
use selm_core::stokes::NoiseDraw;
use selm_core::timers::StageTimers;
use selm_core::{units, Cell, Grid, Vec3};
use std::time::Instant;

fn positions(m: usize, l: f64, key: u64) -> Vec<Vec3> {
    let s = Streams::new(11);
    (0..m)
        .map(|j| {
            let mut r = s.rng(Purpose::Validation, key, j as u64);
            [r.uniform() * l, r.uniform() * l, r.uniform() * l]
        })
        .collect()
}

/// 2 k_B T dt H as a dense matrix.
fn covariance(
    qs: &mut QuasiSteady<Peskin4, 4>,
    pos: &[Vec3],
    cell: &Cell,
    scale: f64,
) -> DMatrix<f64> {
    let h = qs.mobility_matrix(pos, cell);
    let n = h.len();
    DMatrix::from_fn(n, n, |i, j| scale * 0.5 * (h[i][j] + h[j][i]))
}

fn standard_normals(n: usize, key: u64) -> DVector<f64> {
    let mut r = Streams::new(12).rng(Purpose::Validation, key, 0);
    DVector::from_fn(n, |_, _| r.normal())
}

/// The largest |x_ab - y_ab| in standard errors sqrt((C_aa C_bb + C_ab^2)/K) of a sample
/// covariance of K Gaussian draws with covariance C.
fn worst_deviation(x: &DMatrix<f64>, y: &DMatrix<f64>, c: &DMatrix<f64>, k: usize) -> f64 {
    let n = c.nrows();
    let mut worst: f64 = 0.0;
    for a in 0..n {
        for b in 0..n {
            let se = ((c[(a, a)] * c[(b, b)] + c[(a, b)].powi(2)) / k as f64).sqrt();
            worst = worst.max((x[(a, b)] - y[(a, b)]).abs() / se);
        }
    }
    worst
}

pub fn run(a: &Args) -> Result<()> {
    if a.cholesky_sizes.is_empty() {
        bail!("--cholesky-sizes: give at least one particle count");
    }
    let grid = Grid::new([a.cells; 3], a.dx);
    let cell = Cell::new(grid.lengths(), 0.0);
    let (mu, kt, dt) = (units::WATER_VISCOSITY, units::BOLTZMANN * 300.0, a.dt);
    let amplitude = (2.0 * kt * dt / (grid.cell_volume() * grid.len() as f64)).sqrt();
    let scale = 2.0 * kt * dt;
    let mut qs = QuasiSteady::<Peskin4, 4>::new(grid, mu);
    let mut t = StageTimers::default();
    let mut rows = Vec::new();
    let mut csv = String::from(
        "particles,dof,fft_seconds_per_sample,cholesky_seconds_per_sample,matvec_seconds,build_h_seconds\n",
    );
    eprintln!(
        "FFT route against dense Cholesky on a {}^3 mesh ({} threads):",
        a.cells,
        rayon::current_num_threads()
    );
    for (k, &m) in a.cholesky_sizes.iter().enumerate() {
        if m == 0 {
            bail!("--cholesky-sizes: 0 particles; give counts >= 1");
        }
        let pos = positions(m, grid.lengths()[0], k as u64);
        let t0 = Instant::now();
        let c = covariance(&mut qs, &pos, &cell, scale);
        let build = t0.elapsed().as_secs_f64();
        let n = 3 * m;
        // about 1 s of factorisations, at least 3
        let reps = ((1.0e9 / (n as f64).powi(3)) as usize).clamp(3, 200);
        let g = standard_normals(n, k as u64);
        let (mut t_chol, mut t_mv) = (Vec::new(), Vec::new());
        for _ in 0..reps {
            let work = c.clone();
            let t0 = Instant::now();
            let Some(ch) = work.cholesky() else {
                bail!("H of {m} particles is not positive definite (coincident particles?)");
            };
            let factor = ch.l();
            let x = &factor * &g;
            t_chol.push(t0.elapsed().as_secs_f64());
            std::hint::black_box(x);
            let t1 = Instant::now();
            std::hint::black_box(&factor * &g);
            t_mv.push(t1.elapsed().as_secs_f64());
        }
        let mut out = vec![[0.0; 3]; m];
        let mut t_fft = Vec::new();
        for s in 0..reps.max(10) {
            let nd = NoiseDraw {
                streams: Streams::new(13),
                step: s as u64,
                amplitude,
                also: None,
            };
            let t0 = Instant::now();
            qs.solve_with(&pos, &cell, None, dt, Some(nd), &mut out, &mut t);
            t_fft.push(t0.elapsed().as_secs_f64());
        }
        let (f, ch, mv) = (median(&mut t_fft), median(&mut t_chol), median(&mut t_mv));
        eprintln!(
            "  M = {m:>5}: FFT route {:>9.3} ms, Cholesky + L g {:>10.3} ms (L g alone {:.3} ms), dense H built in {:.2} s",
            1e3 * f,
            1e3 * ch,
            1e3 * mv,
            build
        );
        csv.push_str(&format!("{m},{n},{f:.6e},{ch:.6e},{mv:.6e},{build:.6e}\n"));
        rows.push((m as f64, f, ch, mv));
    }
    // crossover: where the Cholesky time meets the FFT time (log-log interpolation)
    let crossover = rows.windows(2).find_map(|w| {
        let (d0, d1) = (w[0].2 / w[0].1, w[1].2 / w[1].1);
        (d0 <= 1.0 && d1 > 1.0).then(|| {
            let f = (1.0f64 / d0).ln() / (d1 / d0).ln();
            (w[0].0.ln() + f * (w[1].0.ln() - w[0].0.ln())).exp()
        })
    });
    let first_above = rows.first().is_some_and(|r| r.2 > r.1);
    let k_chol = log_slope(&rows.iter().map(|r| (r.0, r.2)).collect::<Vec<_>>());
    let k_fft = log_slope(&rows.iter().map(|r| (r.0, r.1)).collect::<Vec<_>>());
    match crossover {
        Some(m) => eprintln!("crossover at M = {m:.0}: above it the FFT route is faster"),
        None if first_above => eprintln!(
            "the FFT route is faster at every M measured (from M = {})",
            rows[0].0
        ),
        None => eprintln!("no crossover in the measured range"),
    }
    eprintln!("fitted exponents: Cholesky route ~ M^{k_chol:.2}, FFT route ~ M^{k_fft:.2}");
    // covariance check: both routes against 2 kT dt H and against each other
    let (m_c, samples) = (6usize, 20_000usize);
    let small = Grid::new([16; 3], a.dx);
    let small_cell = Cell::new(small.lengths(), 0.0);
    let mut qs_s = QuasiSteady::<Peskin4, 4>::new(small, mu);
    let pos = positions(m_c, small.lengths()[0], 99);
    let want = covariance(&mut qs_s, &pos, &small_cell, scale);
    let l = want
        .clone()
        .cholesky()
        .ok_or_else(|| anyhow::anyhow!("covariance check: H not positive definite"))?
        .l();
    let amp_s = (2.0 * kt * dt / (small.cell_volume() * small.len() as f64)).sqrt();
    let n = 3 * m_c;
    let (mut c_fft, mut c_chol) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
    let mut out = vec![[0.0; 3]; m_c];
    let mut rng = Streams::new(14).rng(Purpose::Validation, 0, 0);
    for s in 0..samples {
        let nd = NoiseDraw {
            streams: Streams::new(15),
            step: s as u64,
            amplitude: amp_s,
            also: None,
        };
        qs_s.solve_with(&pos, &small_cell, None, dt, Some(nd), &mut out, &mut t);
        let x = DVector::from_iterator(n, out.iter().flatten().copied());
        c_fft += &x * x.transpose();
        let g = DVector::from_fn(n, |_, _| rng.normal());
        let y = &l * g;
        c_chol += &y * y.transpose();
    }
    c_fft /= samples as f64;
    c_chol /= samples as f64;
    let (w_fft, w_chol) = (
        worst_deviation(&c_fft, &want, &want, samples),
        worst_deviation(&c_chol, &want, &want, samples),
    );
    // the difference of two independent estimates has sqrt(2) times the error of one
    let w_between = worst_deviation(&c_fft, &c_chol, &want, samples) / 2f64.sqrt();
    eprintln!(
        "covariance of {m_c} particles ({} entries, {samples} samples each): largest deviation \
         from 2 kT dt H {w_fft:.2} s.e. (FFT route), {w_chol:.2} s.e. (Cholesky); between \
         the routes {w_between:.2} s.e.",
        n * n
    );
    selm_io::atomic::write_atomic(&a.out.join("cholesky.csv"), csv.as_bytes())?;
    selm_io::summary::write_summary_as(
        &a.out,
        "cholesky.json",
        &serde_json::json!({
            "cells": a.cells,
            "threads": rayon::current_num_threads(),
            "crossover_particles": crossover,
            "fft_faster_at_all_sizes": crossover.is_none() && first_above,
            "exponent_cholesky": k_chol,
            "exponent_fft": k_fft,
            "covariance_check": {
                "particles": m_c,
                "samples": samples,
                "worst_se_fft": w_fft,
                "worst_se_cholesky": w_chol,
                "worst_se_between": w_between,
            },
        }),
    )?;
    let dir = a.out.join("plots");
    std::fs::create_dir_all(&dir)?;
    plot::write(
        &dir.join("cholesky"),
        &Figure {
            title: format!(
                "one stochastic displacement of M particles ({}^3 mesh)",
                a.cells
            ),
            x_label: "particles M".into(),
            y_label: "time per sample [s]".into(),
            log_x: true,
            log_y: true,
        },
        &[
            Series::data(
                format!("FFT route, ~M^{k_fft:.2}"),
                rows.iter().map(|r| (r.0, r.1, 0.0)).collect(),
            ),
            Series::data(
                format!("dense H: Cholesky + L g, ~M^{k_chol:.2}"),
                rows.iter().map(|r| (r.0, r.2, 0.0)).collect(),
            ),
            Series::data(
                "dense H: L g alone (H fixed)",
                rows.iter().map(|r| (r.0, r.3, 0.0)).collect(),
            ),
        ],
    )?;
    Ok(())
}
