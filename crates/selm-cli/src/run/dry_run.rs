//! `selm run --dry-run`: a case checked and built as a run would, then what the run would
//! take (memory by part against this process's budget, and the time per step from a model
//! of the step over its FFT floor).

use super::read_case;
use anyhow::Result;
use selm_io::case;
use selm_io::case::case_dir;
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

/// `selm run --dry-run`: the case checked and built as a run would (every error a run
/// would meet before its first step), then what it would take: the memory, by part, against
/// what this process may use, and the time per step expected on this machine (a model of
/// the step scaled from transforms of a 24^3 mesh timed here; `selm bench` measures it).
pub fn dry_run(path: Option<&Path>, set: &[String], seed: Option<u64>) -> Result<ExitCode> {
    let (text, source) = read_case(path)?;
    let mut case =
        case::parse_at(&text, set, case_dir(path)).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    if let Some(s) = seed {
        case.seed = s;
    }
    let threads = rayon::current_num_threads();
    let model = case.model().map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    let outputs = case::outputs_memory(
        &model,
        &case::build(&case)
            .map_err(|e| anyhow::anyhow!("{source}: {e}"))?
            .output,
    )
    .map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    let need = model
        .memory_estimate(threads)
        .map_err(|e| anyhow::anyhow!("{source}: {e}"))?
        .with_outputs(outputs);
    let budget = selm_io::host::memory_budget(threads);
    let particles = model
        .planned_particles()
        .map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    let g = selm_core::Grid::new(
        [
            case.mesh.cells[0] as usize,
            case.mesh.cells[1] as usize,
            case.mesh.cells[2] as usize,
        ],
        case.mesh.spacing,
    );
    let per_step = expected_step_seconds(g, model.integrator.regime, particles, threads);
    let steps = case.integrator.steps.max(0) as f64;
    println!(
        "{source}: case '{}', {particles} particles, mesh {}x{}x{}, {:?} regime, {} steps",
        case.name, g.n[0], g.n[1], g.n[2], model.integrator.regime, case.integrator.steps
    );
    println!("memory: about {}", need.describe());
    match &budget {
        Some(b) => println!(
            "this process may use {} ({})",
            selm_core::error::bytes(b.bytes),
            b.source
        ),
        None => println!("no memory limit found"),
    }
    println!(
        "time: about {:.3} ms per step on {threads} thread(s), {:.1} s for the run (a model \
         of the step over its FFT floor, timed here; selm bench measures the step)",
        1e3 * per_step,
        per_step * steps
    );
    Ok(ExitCode::SUCCESS)
}

/// The step time expected on this machine: six 3-D transforms of the case's mesh timed
/// here (of a 64^3 mesh scaled by N log N, for larger ones), times the step's measured overhead over its FFT
/// floor (1.3 in Regime II, 3.5 in Regime I: docs/performance.md), plus 0.4 us per
/// particle, over the threads' speed-up (about T^0.75, measured 1.6-1.7 on two).
pub fn expected_step_seconds(
    grid: selm_core::Grid,
    regime: selm_core::model::RegimeName,
    particles: u64,
    threads: usize,
) -> f64 {
    use rustfft::num_complex::Complex64;
    let small = if grid.len() <= 64 * 64 * 64 {
        grid
    } else {
        selm_core::Grid::new([64; 3], 1.0)
    };
    let fft = selm_core::mesh::Fft3::new(small);
    let mut real = vec![0.5; small.len()];
    let mut spec = vec![Complex64::new(0.0, 0.0); small.spectrum_len()];
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        for _ in 0..3 {
            fft.forward(&mut real, &mut spec);
            fft.inverse(&mut spec, &mut real);
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    let cost = |n: f64| n * n.log2().max(1.0);
    let floor = best * cost(grid.len() as f64) / cost(small.len() as f64);
    let overhead = match regime {
        selm_core::model::RegimeName::QuasiSteady => 1.3,
        selm_core::model::RegimeName::TimeDependent => 3.5,
    };
    // the transforms ran on this pool already: the particles' share scales alone
    floor * overhead + 0.4e-6 * particles as f64 / (threads as f64).powf(0.75)
}
