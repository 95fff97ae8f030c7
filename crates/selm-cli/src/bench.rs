//! `selm bench`: time per step and per stage against the FFT floor (the real FFTs one step
//! needs: three forward r2c and three inverse c2r transforms of the mesh, timed in the same
//! process on the same thread pool). Particles are FENE dimers (Table 8.2 spring) at random
//! positions, dx = 11.25 nm, water at 300 K, dt = 1 ns unless flags say otherwise. With
//! `--shear-rate` the same system under steady shear is timed against the unsheared one in
//! the same process, in alternating blocks (so drifts of a shared machine hit both alike).

use anyhow::{bail, Result};
use rustfft::num_complex::Complex64;
use selm_core::forces::{Bonds, Fene, Force};
use selm_core::mesh::Fft3;
use selm_core::noise::Streams;
use selm_core::timers::Stage;
use selm_core::{units, Cell, FluidParams, Grid, ShearProtocol, Simulation, SimulationParams};
use std::process::ExitCode;
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    /// Mesh nodes per axis (cubic mesh).
    #[arg(long, default_value_t = 36)]
    cells: usize,
    /// Number of particles (FENE dimers, so even).
    #[arg(long, default_value_t = 100)]
    particles: usize,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Timed steps (after 5 warm-up steps).
    #[arg(long, default_value_t = 0)]
    steps: usize,
    /// Mesh spacing [nm].
    #[arg(long, default_value_t = 11.25)]
    dx: f64,
    /// Time step [ns].
    #[arg(long, default_value_t = 1.0)]
    dt: f64,
    /// Steady shear rate [1/ns]; also times the unsheared run and reports the overhead.
    #[arg(long)]
    shear_rate: Option<f64>,
    /// Also time Regime I (time-dependent Stokes, density of water) on the same system, in
    /// the same process, and report its step over Regime II's.
    #[arg(long)]
    time_dependent: bool,
    /// Also measure the cost of the guard rails (against a run with them off, same process)
    /// and of writing one checkpoint.
    #[arg(long)]
    overheads: bool,
    /// One JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

/// Median step time and the mean time per step of each stage.
type Timing = (f64, Vec<(&'static str, f64)>);

/// Median step time and mean per-stage times of `steps` timed steps, in `blocks` blocks
/// alternating between the simulations.
fn time_steps(sims: &mut [Simulation], steps: usize, blocks: usize) -> Result<Vec<Timing>> {
    let mut times: Vec<Vec<f64>> = sims.iter().map(|_| Vec::with_capacity(steps)).collect();
    for sim in sims.iter_mut() {
        for _ in 0..5 {
            sim.step().map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        sim.reset_timers();
    }
    let per_block = steps.div_ceil(blocks);
    for b in 0..blocks {
        for (sim, t) in sims.iter_mut().zip(times.iter_mut()) {
            for _ in 0..per_block.min(steps - b * per_block) {
                let t0 = Instant::now();
                sim.step().map_err(|e| anyhow::anyhow!("{e}"))?;
                t.push(t0.elapsed().as_secs_f64());
            }
        }
    }
    Ok(sims
        .iter()
        .zip(times.iter_mut())
        .map(|(sim, t)| {
            let bd = Stage::ALL
                .iter()
                .map(|s| (s.name(), sim.timers().get(*s).as_secs_f64() / steps as f64))
                .collect();
            (median(t), bd)
        })
        .collect())
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).expect("finite timings"));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

pub fn run(a: &Args) -> Result<ExitCode> {
    if a.cells < 4 {
        bail!("--cells {}: at least 4 nodes per axis", a.cells);
    }
    if !a.particles.is_multiple_of(2) {
        bail!(
            "--particles {}: the benchmark uses dimers, give an even number",
            a.particles
        );
    }
    if !(a.dx > 0.0 && a.dt > 0.0) {
        bail!("--dx and --dt must be > 0");
    }
    let grid = Grid::new([a.cells; 3], a.dx);
    let params = SimulationParams {
        grid,
        fluid: FluidParams {
            viscosity: units::WATER_VISCOSITY,
            density: units::WATER_DENSITY,
            temperature: 300.0,
            fluctuations: true,
        },
        dt: a.dt,
        seed: 1,
        shear: ShearProtocol::None,
    };
    let fene = Fene {
        stiffness: 8.9796e3,
        max_extension: 200.0,
    };
    let cell = Cell::new(grid.lengths(), 0.0);
    let (pos, pairs) = selm_core::builders::random_dimers(
        a.particles / 2,
        &fene,
        params.fluid.kt(),
        &cell,
        &Streams::new(1),
        0,
    );
    let n = grid.len() as f64;
    // enough steps for ~2 s of timing, at least 10
    let steps = if a.steps > 0 {
        a.steps
    } else {
        ((2.0e8 / (n * n.ln())) as usize).clamp(10, 2000)
    };
    let mut runs = vec![params];
    if let Some(rate) = a.shear_rate {
        let sheared = SimulationParams {
            shear: ShearProtocol::Steady { rate, start: 0.0 },
            ..params
        };
        sheared
            .validate()
            .map_err(|e| anyhow::anyhow!("--shear-rate: {e}"))?;
        runs.push(sheared);
    }
    let mut sims = runs
        .iter()
        .map(|p| {
            let terms: Vec<Box<dyn Force>> = vec![Box::new(Bonds::new(pairs.clone(), fene))];
            Simulation::new(*p, pos.clone(), terms).map_err(|e| anyhow::anyhow!("{e}"))
        })
        .collect::<Result<Vec<_>>>()?;
    let td_index = if a.time_dependent {
        let terms: Vec<Box<dyn Force>> = vec![Box::new(Bonds::new(pairs.clone(), fene))];
        sims.push(
            Simulation::with_regime(
                params,
                pos.clone(),
                terms,
                selm_core::Regime::TimeDependent { keep_mean: false },
            )
            .map_err(|e| anyhow::anyhow!("{e}"))?,
        );
        Some(sims.len() - 1)
    } else {
        None
    };
    if a.overheads {
        let terms: Vec<Box<dyn Force>> = vec![Box::new(Bonds::new(pairs.clone(), fene))];
        let mut off =
            Simulation::new(params, pos.clone(), terms).map_err(|e| anyhow::anyhow!("{e}"))?;
        let inf = f64::INFINITY;
        off.set_guards(selm_core::Guards {
            step_warn: inf,
            step_stop: inf,
            fene_warn: inf,
            energy_jump_warn: inf,
        })
        .map_err(|e| anyhow::anyhow!("{e}"))?;
        sims.push(off);
    }
    let blocks = if sims.len() > 1 { 8 } else { 1 };
    let timed = time_steps(&mut sims, steps, blocks)?;
    let overheads = if a.overheads {
        let guards_off = timed.last().expect("timed").0;
        let dir = std::env::temp_dir().join(format!("selm-bench-ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir)?;
        let mut t_ck = Vec::new();
        let mut bytes = 0;
        for _ in 0..5 {
            let t0 = Instant::now();
            crate::checkpoint::Checkpoint {
                case_hash: "bench".into(),
                state: sims[0].state(),
                offsets: Default::default(),
                analysis: None,
            }
            .write(&dir)?;
            t_ck.push(t0.elapsed().as_secs_f64());
            bytes = std::fs::metadata(dir.join(crate::checkpoint::FILE))?.len();
        }
        let _ = std::fs::remove_dir_all(&dir);
        Some((guards_off, median(&mut t_ck), bytes))
    } else {
        None
    };
    let (step_median, breakdown) = timed[0].clone();
    let td_time = td_index.map(|i| timed[i].0);
    let sheared = if a.shear_rate.is_some() {
        timed.get(1).cloned()
    } else {
        None
    };
    // FFT floor: 3 r2c + 3 c2r on the same mesh
    let fft = Fft3::new(grid);
    let mut real: Vec<Vec<f64>> = (0..3).map(|_| vec![0.5; grid.len()]).collect();
    let mut spec: Vec<Vec<Complex64>> = (0..3)
        .map(|_| vec![Complex64::new(0.0, 0.0); grid.spectrum_len()])
        .collect();
    let mut floor_times = Vec::with_capacity(steps);
    for i in 0..steps + 3 {
        let t = Instant::now();
        for c in 0..3 {
            fft.forward(&mut real[c], &mut spec[c]);
        }
        for c in 0..3 {
            fft.inverse(&mut spec[c], &mut real[c]);
        }
        let el = t.elapsed().as_secs_f64();
        // untimed: reset the data so repeated round trips do not overflow
        for r in real.iter_mut() {
            r.iter_mut().for_each(|v| *v = 0.5);
        }
        if i >= 3 {
            floor_times.push(el);
        }
    }
    let floor = median(&mut floor_times);
    let ratio = step_median / floor;
    if a.json {
        let bd: serde_json::Map<String, serde_json::Value> = breakdown
            .iter()
            .map(|(k, v)| (k.to_string(), serde_json::json!(v)))
            .collect();
        let v = serde_json::json!({
            "cells": a.cells,
            "particles": a.particles,
            "threads": rayon::current_num_threads(),
            "steps": steps,
            "step_seconds": step_median,
            "fft_floor_seconds": floor,
            "ratio": ratio,
            "breakdown": bd,
        });
        let mut v = v;
        if let Some(t) = td_time {
            v["time_dependent"] = serde_json::json!({
                "step_seconds": t,
                "ratio_to_quasi_steady": t / step_median,
                "ratio": t / floor,
            });
        }
        if let Some((off, ck, bytes)) = overheads {
            v["overheads"] = serde_json::json!({
                "guards_off_step_seconds": off,
                "guards_overhead": step_median / off - 1.0,
                "checkpoint_seconds": ck,
                "checkpoint_bytes": bytes,
                "checkpoint_overhead_per_step_at_every_1000": ck / 1000.0 / step_median,
            });
        }
        if let Some((t, bds)) = &sheared {
            let bds: serde_json::Map<String, serde_json::Value> = bds
                .iter()
                .map(|(k, v)| (k.to_string(), serde_json::json!(v)))
                .collect();
            v["shear"] = serde_json::json!({
                "rate": a.shear_rate,
                "step_seconds": t,
                "ratio": t / floor,
                "overhead": t / step_median - 1.0,
                "breakdown": bds,
            });
        }
        println!("{v}");
    } else {
        println!(
            "selm bench: {}^3 mesh, {} particles (FENE dimers), {} threads, {} timed steps",
            a.cells,
            a.particles,
            rayon::current_num_threads(),
            steps
        );
        println!("  step (median)          {:>10.4} ms", 1e3 * step_median);
        println!("  FFT floor (6 real FFTs) {:>9.4} ms", 1e3 * floor);
        println!("  ratio step / floor     {:>10.3}", ratio);
        println!("  breakdown (mean per step):");
        for (k, v) in &breakdown {
            println!("    {:<14} {:>10.4} ms", k, 1e3 * v);
        }
        if let Some(t) = td_time {
            println!(
                "  Regime I step           {:>9.4} ms: {:.3} x the quasi-steady step, {:.3} x the floor",
                1e3 * t,
                t / step_median,
                t / floor
            );
        }
        if let Some((off, ck, bytes)) = overheads {
            println!(
                "  guard rails: {:+.2} % per step (step with guards off {:.4} ms, same process)",
                100.0 * (step_median / off - 1.0),
                1e3 * off
            );
            println!(
                "  one checkpoint: {:.3} ms, {} bytes ({:.4} % of a step's time per step at every = 1000)",
                1e3 * ck,
                bytes,
                100.0 * ck / 1000.0 / step_median
            );
        }
        if let Some((t, bds)) = &sheared {
            println!(
                "  steady shear at {:e} /ns (same process, alternating blocks):",
                a.shear_rate.unwrap_or(0.0)
            );
            println!("  step (median)          {:>10.4} ms", 1e3 * t);
            println!("  ratio step / floor     {:>10.3}", t / floor);
            println!(
                "  overhead of shear      {:>+9.1} %",
                100.0 * (t / step_median - 1.0)
            );
            for (k, v) in bds {
                println!("    {:<14} {:>10.4} ms", k, 1e3 * v);
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
