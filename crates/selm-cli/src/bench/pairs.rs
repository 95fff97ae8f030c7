//! `selm bench --pairs`: what non-bonded pairs cost (docs/performance.md). (1) The step of
//! the benchmark's FENE dimers (--pairs-particles on a --pairs-mesh^3 mesh) with and
//! without a repulsion between all beads (bonded pairs excluded; the soft overlap
//! potential, since the dimers start at random positions, where WCA would blow up; the
//! search and the sums cost the same for any potential of that range), timed in alternating
//! blocks in one process: the pairs' share of the step. (2) The neighbour search against
//! the particle count M at a fixed density (the cell list's build, and one evaluation of
//! the forces on a built list), with the fitted exponent of M: `DIR/pairs.csv`,
//! `DIR/pairs.json`.

use super::scaling::log_slope;
use super::{default_steps, time_steps, Args, BenchSystem};
use anyhow::Result;
use selm_core::forces::pairs::{Exclusions, NeighbourList};
use selm_core::forces::{Force, PairTable, Pairs, SoftRepulsion};
use selm_core::noise::Draws;
use selm_core::{Cell, Vec3};
use std::time::Instant;

/// The repulsion of the benchmark: the range of WCA with sigma = 20 nm (r_c = 22.4 nm,
/// two mesh cells of 11.25 nm), 10 k_B T at full overlap.
fn repulsion() -> SoftRepulsion {
    let d = 2f64.powf(1.0 / 6.0) * 20.0;
    SoftRepulsion {
        stiffness: 20.0 * selm_core::units::BOLTZMANN * 300.0 / (d * d),
        diameter: d,
    }
}

fn pair_term(species: usize, excluded: Exclusions) -> Pairs<SoftRepulsion> {
    let mut table = PairTable::new(1);
    table.set(0, 0, repulsion());
    Pairs::new(
        "repulsion",
        table,
        vec![0; species],
        excluded,
        0.25 * repulsion().diameter,
    )
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
    v[v.len() / 2]
}

pub fn run(a: &Args) -> Result<()> {
    let threads = rayon::current_num_threads();
    // (1) the share of the step
    let m = a.pairs_particles.max(2).div_ceil(2) * 2;
    let sys = BenchSystem::new(a.pairs_mesh, m, a.dx, a.dt);
    let nodes = sys.params.grid.len();
    let steps = if a.steps > 0 {
        a.steps
    } else {
        default_steps(nodes)
    };
    let bare = sys.simulation(sys.params)?;
    let mut with = sys.simulation(sys.params)?;
    with.add_term(Box::new(pair_term(m, Exclusions::new(m, sys.bonds()))))
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut sims = [bare, with];
    let (t, _) = time_steps(&mut sims, None, steps, 8)?;
    let (t_bare, t_pairs) = (t[0].0, t[1].0);
    let share = (t_pairs - t_bare) / t_pairs;
    let l = sys.params.grid.lengths()[0];
    let fraction = std::f64::consts::PI / 6.0 * m as f64 / l.powi(3) * repulsion().diameter.powi(3);
    eprintln!(
        "pairs in the step: {m} particles on {c}^3 (range {s:.1} nm, volume fraction {fraction:.3}, \
         {threads} threads): step {:.3} ms without, {:.3} ms with: the pairs are {:.1} % of the step",
        1e3 * t_bare,
        1e3 * t_pairs,
        100.0 * share,
        c = a.pairs_mesh,
        s = repulsion().diameter,
    );
    // (2) the neighbour search against M at that density
    let density = m as f64 / l.powi(3);
    let mut csv = String::from("particles,box_nm,build_seconds,forces_seconds,pairs_listed\n");
    let mut builds = Vec::new();
    let mut evals = Vec::new();
    for &count in &a.pairs_sizes {
        let side = (count as f64 / density).cbrt();
        let cell = Cell::new([side; 3], 0.3);
        let mut d = Draws::from_key(count as u64);
        let pos: Vec<Vec3> = (0..count)
            .map(|_| cell.wrap([d.uniform() * side, d.uniform() * side, d.uniform() * side]))
            .collect();
        let none = Exclusions::default();
        let rc = repulsion().diameter;
        let mut list = NeighbourList::new(rc, 0.25 * rc);
        let reps = (2_000_000 / count).clamp(3, 200);
        let mut tb = Vec::with_capacity(reps);
        for _ in 0..reps {
            list.invalidate();
            let t0 = Instant::now();
            list.update(&pos, &cell, &none);
            tb.push(t0.elapsed().as_secs_f64());
        }
        let listed: usize = (0..count).map(|i| list.of(i).len()).sum::<usize>() / 2;
        let term = pair_term(count, Exclusions::default());
        let mut f = vec![[0.0; 3]; count];
        term.accumulate(&pos, &cell, &mut f)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let mut te = Vec::with_capacity(reps);
        for _ in 0..reps {
            let t0 = Instant::now();
            term.accumulate(&pos, &cell, &mut f)
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            te.push(t0.elapsed().as_secs_f64());
        }
        let (b, e) = (median(tb), median(te));
        eprintln!(
            "  M = {count:>7}: build {:>9.3} ms ({:.3} us/particle), forces {:>9.3} ms ({:.3} \
             us/particle), {listed} pairs listed",
            1e3 * b,
            1e6 * b / count as f64,
            1e3 * e,
            1e6 * e / count as f64
        );
        csv.push_str(&format!("{count},{side:.6},{b:.6e},{e:.6e},{listed}\n"));
        builds.push((count as f64, b));
        evals.push((count as f64, e));
    }
    let (k_build, k_eval) = (log_slope(&builds), log_slope(&evals));
    eprintln!(
        "fitted exponents: neighbour-list build ~ M^{k_build:.3}, pair forces ~ M^{k_eval:.3} \
         (at volume fraction {fraction:.3}, frame strain 0.3)"
    );
    selm_io::atomic::write_atomic(&a.out.join("pairs.csv"), csv.as_bytes())?;
    selm_io::summary::write_summary_as(
        &a.out,
        "pairs.json",
        &serde_json::json!({
            "threads": threads,
            "step": {
                "cells": a.pairs_mesh,
                "particles": m,
                "steps": steps,
                "range_nm": repulsion().diameter,
                "volume_fraction": fraction,
                "step_seconds_without_pairs": t_bare,
                "step_seconds_with_pairs": t_pairs,
                "pair_share_of_step": share,
            },
            "exponent_build_vs_m": k_build,
            "exponent_forces_vs_m": k_eval,
            "sizes": builds.iter().zip(&evals).map(|(b, e)| serde_json::json!({
                "particles": b.0, "build_seconds": b.1, "forces_seconds": e.1,
            })).collect::<Vec<_>>(),
        }),
    )?;
    Ok(())
}
