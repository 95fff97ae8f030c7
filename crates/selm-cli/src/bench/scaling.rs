//! `selm bench --scaling`: the step time against the mesh size N (at fixed M) and against
//! the particle count M (on a fixed mesh), with the FFT floor beside it and fitted
//! exponents, so the O(N log N + M) cost of paper secs. 6-7 shows in measurements:
//! `DIR/scaling.csv`, `DIR/scaling.json`, `DIR/plots/scaling_n` and `DIR/plots/scaling_m`.

use super::{default_steps, step_time, step_time_pair, Args, BenchSystem};
use crate::plot::{self, Figure, Series};
use anyhow::Result;

/// Least-squares slope of y against x.
pub(crate) fn slope(p: &[(f64, f64)]) -> f64 {
    let n = p.len() as f64;
    if n < 2.0 {
        return f64::NAN;
    }
    let (mx, my) = (
        p.iter().map(|q| q.0).sum::<f64>() / n,
        p.iter().map(|q| q.1).sum::<f64>() / n,
    );
    p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum::<f64>()
        / p.iter().map(|q| (q.0 - mx).powi(2)).sum::<f64>()
}

/// Least-squares slope of ln y against ln x, over the positive points.
pub(crate) fn log_slope(pts: &[(f64, f64)]) -> f64 {
    let p: Vec<(f64, f64)> = pts
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    slope(&p)
}

fn even(m: usize) -> usize {
    m.max(2).div_ceil(2) * 2
}

pub fn run(a: &Args) -> Result<()> {
    let threads = rayon::current_num_threads();
    let mut csv = String::from(
        "series,cells,nodes,particles,steps,step_seconds,fft_floor_seconds,ratio,\
         step_whole_fields_seconds,ratio_whole_fields\n",
    );
    let steps_for = |nodes: usize| {
        if a.steps > 0 {
            a.steps
        } else {
            default_steps(nodes)
        }
    };
    // against N; each mesh also with whole fields at every step (no rows skipped), which
    // is what the step costs when particles reach every mesh row
    let m_fixed = even(a.particles);
    let mut by_n = Vec::new();
    eprintln!("scaling against N ({m_fixed} particles, {threads} threads):");
    for &c in &a.scaling_cells {
        let sys = BenchSystem::new(c, m_fixed, a.dx, a.dt);
        let nodes = sys.params.grid.len();
        let steps = steps_for(nodes);
        let (t, f) = step_time(&sys, steps)?;
        let (tw, fw) = step_time(&sys.with_whole_fields(), steps)?;
        eprintln!(
            "  {c:>4}^3  step {:>9.3} ms  floor {:>9.3} ms  ratio {:.3}   whole fields: step {:>9.3} ms  ratio {:.3}",
            1e3 * t,
            1e3 * f,
            t / f,
            1e3 * tw,
            tw / fw
        );
        csv.push_str(&format!(
            "mesh,{c},{nodes},{m_fixed},{steps},{t:.6e},{f:.6e},{:.4},{tw:.6e},{:.4}\n",
            t / f,
            tw / fw
        ));
        by_n.push((nodes as f64, t, f, tw));
    }
    // against M, on one mesh: the excess over a two-particle step, timed in alternating
    // blocks with it, both with whole fields, is the particles' own cost; the step as run
    // (rows skipped where few particles leave them empty) is timed the same way
    let c = a.scaling_mesh;
    eprintln!("scaling against M ({c}^3 mesh):");
    let base = BenchSystem::new(c, 2, a.dx, a.dt);
    let nodes = base.params.grid.len();
    let steps = steps_for(nodes);
    let (t0, f) = step_time(&base, steps)?;
    let base_whole = BenchSystem::new(c, 2, a.dx, a.dt).with_whole_fields();
    let (t0w, _) = step_time(&base_whole, steps)?;
    csv.push_str(&format!(
        "particles,{c},{nodes},2,{steps},{t0:.6e},{f:.6e},{:.4},{t0w:.6e},{:.4}\n",
        t0 / f,
        t0w / f
    ));
    let mut by_m = Vec::new();
    for &m in &a.scaling_particles {
        let m = even(m);
        let sys = BenchSystem::new(c, m, a.dx, a.dt);
        let (_, t) = step_time_pair(&base, &sys, steps)?;
        let (t0w, tw) = step_time_pair(&base_whole, &sys.with_whole_fields(), steps)?;
        let per = (tw - t0w) / m as f64;
        eprintln!(
            "  M = {m:>7}  step {:>9.3} ms   whole fields: step {:>9.3} ms, above the M = 2 step {:>9.3} ms = {:.3} us per particle",
            1e3 * t,
            1e3 * tw,
            1e3 * (tw - t0w),
            1e6 * per
        );
        csv.push_str(&format!(
            "particles,{c},{nodes},{m},{steps},{t:.6e},{f:.6e},{:.4},{tw:.6e},{:.4}\n",
            t / f,
            tw / f
        ));
        by_m.push((m as f64, tw, tw - t0w, t));
    }
    let k_n = log_slope(&by_n.iter().map(|p| (p.0, p.1)).collect::<Vec<_>>());
    let k_whole = log_slope(&by_n.iter().map(|p| (p.0, p.3)).collect::<Vec<_>>());
    let k_floor = log_slope(&by_n.iter().map(|p| (p.0, p.2)).collect::<Vec<_>>());
    // the excess is meaningful where it stands clear of the timing noise (10 % of t0)
    let clear: Vec<(f64, f64)> = by_m
        .iter()
        .filter(|p| p.2 > 0.1 * t0w)
        .map(|p| (p.0, p.2))
        .collect();
    let k_m = log_slope(&clear);
    eprintln!(
        "fitted exponents: step ~ N^{k_n:.3}, with whole fields N^{k_whole:.3} (FFT floor ~ \
         N^{k_floor:.3}; N log N over this range is N^{:.3}); particle cost ~ M^{k_m:.3}",
        log_slope(
            &by_n
                .iter()
                .map(|p| (p.0, p.0 * p.0.ln()))
                .collect::<Vec<_>>()
        )
    );
    selm_io::atomic::write_atomic(&a.out.join("scaling.csv"), csv.as_bytes())?;
    selm_io::summary::write_summary_as(
        &a.out,
        "scaling.json",
        &serde_json::json!({
            "threads": threads,
            "particles_of_mesh_series": m_fixed,
            "mesh_of_particle_series": c,
            "exponent_step_vs_nodes": k_n,
            "exponent_step_whole_fields_vs_nodes": k_whole,
            "exponent_floor_vs_nodes": k_floor,
            "exponent_n_log_n_over_range": log_slope(&by_n.iter().map(|p| (p.0, p.0 * p.0.ln())).collect::<Vec<_>>()),
            "exponent_particle_cost_vs_m": k_m,
            "us_per_particle": by_m.iter().map(|p| serde_json::json!({"particles": p.0, "us": 1e6 * p.2 / p.0, "step_seconds": p.3, "step_whole_fields_seconds": p.1})).collect::<Vec<_>>(),
        }),
    )?;
    let dir = a.out.join("plots");
    std::fs::create_dir_all(&dir)?;
    plot::write(
        &dir.join("scaling_n"),
        &Figure {
            title: format!("step time against mesh size (M = {m_fixed}, {threads} threads)"),
            x_label: "mesh nodes N".into(),
            y_label: "time per step [s]".into(),
            log_x: true,
            log_y: true,
        },
        &[
            Series::data(
                format!("step, ~N^{k_n:.2}"),
                by_n.iter().map(|p| (p.0, p.1, 0.0)).collect(),
            ),
            Series::data(
                format!("step with whole fields, ~N^{k_whole:.2}"),
                by_n.iter().map(|p| (p.0, p.3, 0.0)).collect(),
            ),
            Series::data(
                format!("FFT floor, ~N^{k_floor:.2}"),
                by_n.iter().map(|p| (p.0, p.2, 0.0)).collect(),
            ),
        ],
    )?;
    if clear.len() >= 2 {
        plot::write(
            &dir.join("scaling_m"),
            &Figure {
                title: format!("particles' share of the step ({c}^3 mesh, whole fields)"),
                x_label: "particles M".into(),
                y_label: "step time above M = 2 [s]".into(),
                log_x: true,
                log_y: true,
            },
            &[Series::data(
                format!("~M^{k_m:.2}"),
                clear.iter().map(|p| (p.0, p.1, 0.0)).collect(),
            )],
        )?;
    }
    Ok(())
}
