//! `selm bench --memory`: peak resident memory (VmHWM of /proc/self/status, Linux) of child
//! processes that each build one system and run a few steps, over mesh sizes at two
//! particles and over particle counts on a small mesh; least-squares slopes give the bytes
//! per mesh node and per particle (`DIR/memory.csv`, `DIR/memory.json`).

use super::{scaling::slope, Args, BenchSystem};
use anyhow::{bail, Context, Result};
use std::process::ExitCode;

/// The peak resident set of this process [bytes], where the OS reports it.
fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Child side: one system of --cells and --particles, 3 steps and its mesh field, then the
/// peak RSS as JSON.
pub fn probe(a: &Args) -> Result<ExitCode> {
    let sys = BenchSystem::new(a.cells, a.particles.max(2).div_ceil(2) * 2, a.dx, a.dt);
    let mut sim = sys.simulation(sys.params)?;
    for _ in 0..3 {
        sim.step().map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    // the whole mesh field, as a run that writes it has it (with few particles a step makes
    // only the rows the stencils reach, and the OS never maps the others' pages)
    std::hint::black_box(sim.mesh_field());
    let Some(rss) = peak_rss() else {
        bail!("peak memory: /proc/self/status is not available on this system");
    };
    println!(
        "{}",
        serde_json::json!({"cells": a.cells, "particles": sim.positions().len(), "peak_rss_bytes": rss})
    );
    Ok(ExitCode::SUCCESS)
}

fn measure(cells: usize, particles: usize) -> Result<(usize, f64)> {
    let exe = std::env::current_exe().context("the selm executable")?;
    let o = std::process::Command::new(exe)
        .args(["bench", "--memory-probe", "--threads", "1", "--cells"])
        .arg(cells.to_string())
        .arg("--particles")
        .arg(particles.to_string())
        .output()
        .context("starting a memory probe")?;
    if !o.status.success() {
        bail!(
            "memory probe failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let v: serde_json::Value = serde_json::from_slice(&o.stdout)?;
    Ok((
        v["particles"].as_u64().unwrap_or(0) as usize,
        v["peak_rss_bytes"].as_f64().unwrap_or(f64::NAN),
    ))
}

pub fn run(a: &Args) -> Result<()> {
    let mut csv = String::from("series,cells,nodes,particles,peak_rss_bytes\n");
    let mut by_n = Vec::new();
    for &c in &a.scaling_cells {
        let (m, rss) = measure(c, 2)?;
        let nodes = c * c * c;
        csv.push_str(&format!("mesh,{c},{nodes},{m},{rss}\n"));
        by_n.push((nodes as f64, rss));
    }
    let c = 16;
    let mut by_m = Vec::new();
    for &m in &a.scaling_particles {
        let (m, rss) = measure(c, m)?;
        csv.push_str(&format!("particles,{c},{},{m},{rss}\n", c * c * c));
        by_m.push((m as f64, rss));
    }
    let per_node = slope(&by_n);
    let per_particle = slope(&by_m);
    eprintln!(
        "peak memory: {per_node:.0} bytes per mesh node (meshes {:?}^3), {per_particle:.0} bytes per particle (counts {:?} on 16^3)",
        a.scaling_cells,
        a.scaling_particles,
    );
    selm_io::atomic::write_atomic(&a.out.join("memory.csv"), csv.as_bytes())?;
    selm_io::summary::write_summary_as(
        &a.out,
        "memory.json",
        &serde_json::json!({
            "bytes_per_node": per_node,
            "bytes_per_particle": per_particle,
            "baseline_bytes": by_n.first().map(|p| p.1),
            "meshes": a.scaling_cells,
            "particle_counts": a.scaling_particles,
        }),
    )?;
    Ok(())
}
