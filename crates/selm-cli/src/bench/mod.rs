//! `selm bench`: time per step and per stage against the FFT floor (the real FFTs one step
//! needs: three forward r2c and three inverse c2r transforms of the mesh, timed in the same
//! process on the same thread pool). Particles are FENE dimers (Table 8.2 spring) at random
//! positions, dx = 11.25 nm, water at 300 K, dt = 1 ns unless flags say otherwise. With
//! `--shear-rate` the same system under steady shear is timed against the unsheared one in
//! the same process, in alternating blocks (so drifts of a shared machine hit both alike).
//! Studies of the cost (docs/performance.md): `--scaling` (step time against N and M,
//! [`scaling`]), `--cholesky` (the FFT route against a dense Cholesky factor of H,
//! [`cholesky`]), `--memory` (peak resident memory per node and per particle, [`memory`]).

pub mod cholesky;
pub mod memory;
pub mod pairs;
pub mod scaling;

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
    /// The immersed-boundary kernel (a `mesh.kernel` name).
    #[arg(long, default_value = "peskin4")]
    pub kernel: String,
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
    /// Also time the thermal drift (Euler-Maruyama with drift = "rfd"), the midpoint
    /// scheme and the Leimkuhler-Matthews scheme on the same system, in the same process,
    /// and report each step over the plain Euler-Maruyama step.
    #[arg(long)]
    schemes: bool,
    /// Also measure the cost of the guard rails (against a run with them off, same process)
    /// and of writing one checkpoint.
    #[arg(long)]
    overheads: bool,
    /// Spread, transform and interpolate whole fields at every step, even where few
    /// particles leave mesh rows empty (the same results; what the step costs when the
    /// particles reach every row).
    #[arg(long)]
    whole_fields: bool,
    /// One JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// Step time against the mesh size (at --particles) and against the particle count (on
    /// a --scaling-mesh^3 mesh), with fitted exponents: DIR/scaling.csv and plots.
    #[arg(long)]
    scaling: bool,
    /// Meshes (nodes per axis) of --scaling.
    #[arg(long, value_delimiter = ',', default_value = "24,32,48,64,96,128")]
    scaling_cells: Vec<usize>,
    /// Particle counts of --scaling.
    #[arg(long, value_delimiter = ',', default_value = "100,1000,10000,100000")]
    scaling_particles: Vec<usize>,
    /// Mesh (nodes per axis) of the particle series of --scaling.
    #[arg(long, default_value_t = 64)]
    scaling_mesh: usize,
    /// Stochastic displacements by the FFT route against a dense H, Cholesky factor and
    /// matrix-vector product (nalgebra) for the particle counts of --cholesky-sizes on a
    /// --cells^3 mesh: DIR/cholesky.csv, plot, crossover, and a covariance check of both.
    #[arg(long)]
    cholesky: bool,
    /// Particle counts of --cholesky.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "50,100,200,500,1000,2000"
    )]
    cholesky_sizes: Vec<usize>,
    /// Peak resident memory against mesh size and particle count (child processes), fitted
    /// to bytes per node and per particle: DIR/memory.csv.
    #[arg(long)]
    memory: bool,
    /// Internal: build one system, run a few steps, print the peak RSS (used by --memory).
    #[arg(long, hide = true)]
    memory_probe: bool,
    /// The cost of non-bonded pairs: the step of --pairs-particles FENE beads on a
    /// --pairs-mesh^3 mesh with and without WCA between them, and the neighbour search
    /// against the particle count (--pairs-sizes) with its fitted exponent: DIR/pairs.csv.
    #[arg(long)]
    pairs: bool,
    /// Particles of the step of --pairs.
    #[arg(long, default_value_t = 10000)]
    pairs_particles: usize,
    /// Mesh (nodes per axis) of the step of --pairs.
    #[arg(long, default_value_t = 64)]
    pairs_mesh: usize,
    /// Particle counts of the neighbour-search series of --pairs.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "1000,3000,10000,30000,100000"
    )]
    pairs_sizes: Vec<usize>,
    /// Output directory of --scaling, --cholesky, --memory and --pairs.
    #[arg(long, default_value = "bench")]
    out: std::path::PathBuf,
}

/// Median step time and the mean time per step of each stage.
type Timing = (f64, Vec<(&'static str, f64)>);

/// Median step time and mean per-stage times of `steps` timed steps of each simulation,
/// and the median of as many FFT floors (`floor`), in `blocks` blocks alternating between
/// them all: a drift of the shared machine hits the step and its floor alike.
pub(crate) fn time_steps(
    sims: &mut [Simulation],
    mut floor: Option<&mut Floor>,
    steps: usize,
    blocks: usize,
) -> Result<(Vec<Timing>, Option<f64>)> {
    let mut times: Vec<Vec<f64>> = sims.iter().map(|_| Vec::with_capacity(steps)).collect();
    let mut floors = Vec::with_capacity(steps);
    for sim in sims.iter_mut() {
        for _ in 0..5 {
            sim.step().map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        sim.reset_timers();
    }
    if let Some(f) = floor.as_deref_mut() {
        for _ in 0..3 {
            f.once();
        }
    }
    let per_block = steps.div_ceil(blocks);
    for b in 0..blocks {
        let n = per_block.min(steps - b * per_block);
        for (sim, t) in sims.iter_mut().zip(times.iter_mut()) {
            for _ in 0..n {
                let t0 = Instant::now();
                sim.step().map_err(|e| anyhow::anyhow!("{e}"))?;
                t.push(t0.elapsed().as_secs_f64());
            }
        }
        if let Some(f) = floor.as_deref_mut() {
            floors.extend((0..n).map(|_| f.once()));
        }
    }
    let timings = sims
        .iter()
        .zip(times.iter_mut())
        .map(|(sim, t)| {
            let bd = Stage::ALL
                .iter()
                .map(|s| (s.name(), sim.timers().get(*s).as_secs_f64() / steps as f64))
                .collect();
            (median(t), bd)
        })
        .collect();
    Ok((timings, floor.map(|_| median(&mut floors))))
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

/// FENE dimers (Table 8.2 spring) at random positions on a cubic mesh, water at 300 K, with
/// thermal noise: the benchmark's system.
pub(crate) struct BenchSystem {
    pub params: SimulationParams,
    pub pos: Vec<selm_core::Vec3>,
    pairs: Vec<[usize; 2]>,
    fene: Fene,
    /// Always whole fields (`Simulation::set_row_index(false)`).
    pub whole_fields: bool,
}

impl BenchSystem {
    pub fn new(cells: usize, particles: usize, dx: f64, dt: f64) -> Self {
        let grid = Grid::new([cells; 3], dx);
        let water = FluidParams {
            viscosity: units::WATER_VISCOSITY,
            density: units::WATER_DENSITY,
            temperature: 300.0,
            fluctuations: true,
        };
        let params = SimulationParams::new(grid, water, dt, 1);
        let fene = Fene {
            stiffness: 8.9796e3,
            max_extension: 200.0,
        };
        let cell = Cell::new(grid.lengths(), 0.0);
        let (pos, pairs) = selm_core::builders::random_dimers(
            particles / 2,
            &fene,
            params.fluid.kt(),
            &cell,
            &Streams::new(1),
            0,
        );
        BenchSystem {
            params,
            pos,
            pairs,
            fene,
            whole_fields: false,
        }
    }

    /// The dimers' bonds.
    pub fn bonds(&self) -> &[[usize; 2]] {
        &self.pairs
    }

    /// The same system, spreading and interpolating whole fields at every step.
    pub fn with_whole_fields(mut self) -> Self {
        self.whole_fields = true;
        self
    }

    pub fn simulation(&self, params: SimulationParams) -> Result<Simulation> {
        let terms: Vec<Box<dyn Force>> = vec![Box::new(Bonds::new(self.pairs.clone(), self.fene))];
        let mut sim = Simulation::new(selm_core::System::new(params, self.pos.clone(), terms))
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        sim.set_row_index(!self.whole_fields);
        Ok(sim)
    }
}

/// Timed steps for about 2 s of work on an N-node mesh (at least 10, at most 2000).
pub(crate) fn default_steps(nodes: usize) -> usize {
    let n = nodes as f64;
    ((2.0e8 / (n * n.ln())) as usize).clamp(10, 2000)
}

/// The FFT floor of a mesh: 3 r2c + 3 c2r transforms back to back on warm buffers.
pub(crate) struct Floor {
    fft: Fft3,
    real: Vec<Vec<f64>>,
    spec: Vec<Vec<Complex64>>,
}

impl Floor {
    pub(crate) fn new(grid: Grid) -> Self {
        Floor {
            fft: Fft3::new(grid),
            real: (0..3).map(|_| vec![0.5; grid.len()]).collect(),
            spec: (0..3)
                .map(|_| vec![Complex64::new(0.0, 0.0); grid.spectrum_len()])
                .collect(),
        }
    }

    /// The time of one floor [s].
    pub(crate) fn once(&mut self) -> f64 {
        let t = Instant::now();
        for c in 0..3 {
            self.fft.forward(&mut self.real[c], &mut self.spec[c]);
        }
        for c in 0..3 {
            self.fft.inverse(&mut self.spec[c], &mut self.real[c]);
        }
        let el = t.elapsed().as_secs_f64();
        // untimed: reset the data so repeated round trips do not overflow
        for r in self.real.iter_mut() {
            r.iter_mut().for_each(|v| *v = 0.5);
        }
        el
    }
}

/// Median step times of two systems timed in alternating blocks (so that the difference,
/// the cost of what one has more, is not a drift of the shared machine).
pub(crate) fn step_time_pair(a: &BenchSystem, b: &BenchSystem, steps: usize) -> Result<(f64, f64)> {
    let mut sims = [a.simulation(a.params)?, b.simulation(b.params)?];
    let (t, _) = time_steps(&mut sims, None, steps, 8)?;
    Ok((t[0].0, t[1].0))
}

/// Median step time and median FFT floor of `steps` steps of a system (after 5 warm-up
/// steps), in alternating blocks.
pub(crate) fn step_time(sys: &BenchSystem, steps: usize) -> Result<(f64, f64)> {
    let mut sim = sys.simulation(sys.params)?;
    let mut floor = Floor::new(sys.params.grid);
    let (t, f) = time_steps(std::slice::from_mut(&mut sim), Some(&mut floor), steps, 8)?;
    Ok((t[0].0, f.expect("floor timed")))
}

pub fn run(a: &Args) -> Result<ExitCode> {
    if a.memory_probe {
        return memory::probe(a);
    }
    if a.scaling || a.cholesky || a.memory || a.pairs {
        selm_io::output::prepare_dir(&a.out)?;
        if a.pairs {
            pairs::run(a)?;
        }
        if a.scaling {
            scaling::run(a)?;
        }
        if a.cholesky {
            cholesky::run(a)?;
        }
        if a.memory {
            memory::run(a)?;
        }
        return Ok(ExitCode::SUCCESS);
    }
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
    let mut sys = BenchSystem::new(a.cells, a.particles, a.dx, a.dt);
    sys.params.kernel = selm_core::KernelKind::from_name(&a.kernel).ok_or_else(|| {
        let names: Vec<&str> = selm_core::KernelKind::ALL
            .iter()
            .map(|k| k.name())
            .collect();
        anyhow::anyhow!("--kernel {}: not known; use one of {names:?}", a.kernel)
    })?;
    sys.params.guards = selm_core::Guards::for_kernel(sys.params.kernel);
    sys.whole_fields = a.whole_fields;
    let params = sys.params;
    let grid = params.grid;
    let steps = if a.steps > 0 {
        a.steps
    } else {
        default_steps(grid.len())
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
        .map(|p| sys.simulation(*p))
        .collect::<Result<Vec<_>>>()?;
    let td_index = if a.time_dependent {
        let terms: Vec<Box<dyn Force>> = vec![Box::new(Bonds::new(sys.pairs.clone(), sys.fene))];
        sims.push(
            Simulation::new(selm_core::System::new(
                SimulationParams {
                    regime: selm_core::Regime::TimeDependent { keep_mean: false },
                    ..params
                },
                sys.pos.clone(),
                terms,
            ))
            .map_err(|e| anyhow::anyhow!("{e}"))?,
        );
        let last = sims.len() - 1;
        sims[last].set_row_index(!a.whole_fields);
        Some(last)
    } else {
        None
    };
    let schemes_index = if a.schemes {
        let first = sims.len();
        for (scheme, drift) in [
            (selm_core::SchemeKind::EulerMaruyama, selm_core::Drift::Rfd),
            (selm_core::SchemeKind::Midpoint, selm_core::Drift::Rfd),
            (
                selm_core::SchemeKind::LeimkuhlerMatthews,
                selm_core::Drift::Rfd,
            ),
        ] {
            sims.push(sys.simulation(SimulationParams {
                scheme,
                drift,
                ..params
            })?);
        }
        Some(first)
    } else {
        None
    };
    if a.overheads {
        let mut off = sys.simulation(params)?;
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
    let mut floor = Floor::new(grid);
    let (timed, floor) = time_steps(&mut sims, Some(&mut floor), steps, 16)?;
    let floor = floor.expect("floor timed");
    let overheads = if a.overheads {
        let guards_off = timed.last().expect("timed").0;
        let dir = std::env::temp_dir().join(format!("selm-bench-ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir)?;
        let mut t_ck = Vec::new();
        let mut bytes = 0;
        for _ in 0..5 {
            let t0 = Instant::now();
            selm_io::checkpoint::Checkpoint {
                case_hash: "bench".into(),
                state: sims[0].state(),
                offsets: Default::default(),
                snapshots: None,
                analysis: None,
                green_kubo: None,
            }
            .write(&dir)?;
            t_ck.push(t0.elapsed().as_secs_f64());
            bytes = std::fs::metadata(dir.join(selm_io::checkpoint::FILE))?.len();
        }
        let _ = std::fs::remove_dir_all(&dir);
        Some((guards_off, median(&mut t_ck), bytes))
    } else {
        None
    };
    let (step_median, breakdown) = timed[0].clone();
    let td_time = td_index.map(|i| timed[i].0);
    let scheme_times = schemes_index.map(|i| (timed[i].0, timed[i + 1].0, timed[i + 2].0));
    let sheared = if a.shear_rate.is_some() {
        timed.get(1).cloned()
    } else {
        None
    };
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
        if let Some((rfd, mid, lm)) = scheme_times {
            v["schemes"] = serde_json::json!({
                "euler_maruyama_rfd_step_seconds": rfd,
                "euler_maruyama_rfd_over_plain": rfd / step_median,
                "midpoint_step_seconds": mid,
                "midpoint_over_plain": mid / step_median,
                "leimkuhler_matthews_step_seconds": lm,
                "leimkuhler_matthews_over_plain": lm / step_median,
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
        if let Some((rfd, mid, lm)) = scheme_times {
            println!(
                "  with drift = \"rfd\"     {:>9.4} ms: {:.3} x the plain step, {:.3} x the floor",
                1e3 * rfd,
                rfd / step_median,
                rfd / floor
            );
            println!(
                "  midpoint scheme         {:>9.4} ms: {:.3} x the plain step, {:.3} x the floor",
                1e3 * mid,
                mid / step_median,
                mid / floor
            );
            println!(
                "  leimkuhler_matthews     {:>9.4} ms: {:.3} x the plain step, {:.3} x the floor",
                1e3 * lm,
                lm / step_median,
                lm / floor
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
