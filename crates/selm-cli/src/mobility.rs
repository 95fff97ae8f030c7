//! `selm mobility`: the mobility H through the same spread/solve/interpolate path as the
//! integrator (PHYSICS-NOTES sec. 2 conventions: nodes at q = m dx, x = phi(q)).
//! - `selm mobility --cells N1,N2,N3 --dx DX --viscosity MU --at X,Y,Z ...`: the 3M x 3M
//!   matrix for given positions;
//! - `selm mobility STUDY.toml --out DIR [--quick]`: the pair study of paper fig. 7.1
//!   (examples/mobility.toml): the relative-motion tensor against the separation, averaged
//!   over orientations and sub-grid shifts, beside Oseen and Rotne-Prager-Yamakawa
//!   (`DIR/pair_mobility.csv`, `DIR/plots/pair_mobility.png`).

use anyhow::{bail, Context, Result};
use selm_core::hydro::mobility;
use selm_core::KernelKind;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// A pair-mobility study file (examples/mobility.toml); without one, the matrix for
    /// the positions given with --at.
    study: Option<PathBuf>,
    /// Output directory of a study.
    #[arg(long, default_value = "mobility")]
    out: PathBuf,
    /// Run the study's [quick] scale.
    #[arg(long)]
    quick: bool,
    /// Mesh nodes per axis, N1,N2,N3.
    #[arg(long, value_name = "N1,N2,N3", required_unless_present = "study")]
    cells: Option<String>,
    /// Mesh spacing [nm].
    #[arg(long, required_unless_present = "study")]
    dx: Option<f64>,
    /// Viscosity [amu nm^-1 ns^-1].
    #[arg(long, required_unless_present = "study")]
    viscosity: Option<f64>,
    /// Total strain s of the sheared frame; |s| > 1/2 is remapped to the frame strain in
    /// [-c/2, c/2] (c = N1/N3, which must then be whole), as a run would.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    strain: f64,
    /// A particle position x,y,z [nm] (repeat for each particle).
    #[arg(
        long = "at",
        value_name = "X,Y,Z",
        allow_hyphen_values = true,
        required_unless_present = "study"
    )]
    at: Vec<String>,
    /// One JSON object with key "mobility" instead of a table.
    #[arg(long)]
    json: bool,
    /// The immersed-boundary kernel (a `mesh.kernel` name; a study's mesh.kernel otherwise,
    /// peskin4 by default).
    #[arg(long, value_name = "NAME")]
    kernel: Option<String>,
}

/// The kernel a name gives, or an error listing the registered ones.
fn kernel_named(name: &str) -> Result<KernelKind> {
    name.parse().map_err(|e| anyhow::anyhow!("--kernel: {e}"))
}

fn floats(s: &str, what: &str) -> Result<Vec<f64>> {
    s.split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .with_context(|| format!("{what}: '{v}' in '{s}' is not a number"))
        })
        .collect()
}

pub fn run(a: &Args) -> Result<ExitCode> {
    if let Some(study) = &a.study {
        let kernel = a.kernel.as_deref().map(kernel_named).transpose()?;
        return pair_study(study, &a.out, a.quick, kernel);
    }
    let (Some(cells_arg), Some(dx), Some(viscosity)) = (&a.cells, a.dx, a.viscosity) else {
        bail!("give a study file, or --cells, --dx, --viscosity and --at");
    };
    let cells: Vec<usize> = cells_arg
        .split(',')
        .map(|v| {
            v.trim().parse::<usize>().with_context(|| {
                format!("--cells: '{v}' is not a whole number (write e.g. 16,16,16)")
            })
        })
        .collect::<Result<_>>()?;
    if cells.len() != 3 {
        bail!("--cells: give three sizes N1,N2,N3, not {cells_arg}");
    }
    let mut pos = Vec::new();
    for s in &a.at {
        let v = floats(s, "--at")?;
        if v.len() != 3 || !v.iter().all(|x| x.is_finite()) {
            bail!("--at: '{s}' must be three finite numbers x,y,z");
        }
        pos.push([v[0], v[1], v[2]]);
    }
    let kernel = match &a.kernel {
        Some(k) => kernel_named(k)?,
        None => KernelKind::default(),
    };
    // the operator checks the mesh, the fluid and the strain (the Python package's too)
    let mut op = mobility::MobilityOperator::new(
        kernel,
        [cells[0], cells[1], cells[2]],
        dx,
        viscosity,
        a.strain,
    )
    .map_err(|e| anyhow::anyhow!("--{}: {}", e.param, e.message))?;
    if let Some((i, x, why)) = selm_core::geom::far_position(&pos, op.grid().lengths()) {
        bail!("--at (position {}): {x:?} is not allowed: {why}", i + 1);
    }
    let frame_strain = op.frame_strain();
    let h = op.matrix(&pos);
    if a.json {
        let v = serde_json::json!({
            "mobility": h,
            "cells": cells,
            "dx": dx,
            "viscosity": viscosity,
            "strain": a.strain,
            "frame_strain": frame_strain,
            "positions": pos,
        });
        println!("{v}");
    } else {
        println!(
            "# mobility H [nm ns^-1 per amu nm ns^-2], {}x{} (row 3i+a: particle i, component a)",
            h.len(),
            h.len()
        );
        for row in &h {
            let line: Vec<String> = row.iter().map(|v| format!("{v:>14.6e}")).collect();
            println!("{}", line.join(" "));
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The pair-mobility study file (examples/mobility.toml). Lengths are in mesh spacings:
/// the tensor in units of 2/(6 pi mu a) against r/a does not depend on dx or mu.
#[derive(serde::Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct Study {
    version: u32,
    name: String,
    mesh: StudyMesh,
    pair_mobility: PairParams,
    #[serde(default)]
    quick: QuickParams,
}

#[derive(serde::Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct StudyMesh {
    /// Nodes per axis of the cubic periodic mesh.
    cells: usize,
    /// The kernel (default peskin4).
    #[serde(default)]
    kernel: KernelKind,
}

#[derive(serde::Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct PairParams {
    r_min: f64,
    r_max: f64,
    points: usize,
    samples: usize,
    /// Effective radius a of the blob [dx] for Oseen and RPY.
    radius: f64,
    seed: u64,
}

#[derive(serde::Deserialize, Debug, Clone, Default)]
#[serde(deny_unknown_fields)]
struct QuickParams {
    cells: Option<usize>,
    r_max: Option<f64>,
    points: Option<usize>,
    samples: Option<usize>,
}

fn check_study(s: &Study) -> Result<()> {
    let p = &s.pair_mobility;
    let n = s.mesh.cells;
    if s.version != 1 {
        bail!("version: {} is not supported; write version = 1", s.version);
    }
    if n < 8 {
        bail!("mesh.cells: {n} is too small; give at least 8 nodes per axis");
    }
    if !(p.radius.is_finite() && p.radius > 0.0) {
        bail!(
            "pair_mobility.radius: {} must be > 0 (the Peskin kernel's is 1.2546 dx)",
            p.radius
        );
    }
    if !(p.r_min.is_finite() && p.r_min > 0.0) {
        bail!("pair_mobility.r_min: {} must be > 0 [dx]", p.r_min);
    }
    if !(p.r_max.is_finite() && p.r_max > p.r_min) {
        bail!(
            "pair_mobility.r_max: {} must be larger than r_min = {}",
            p.r_max,
            p.r_min
        );
    }
    if p.r_max >= 0.5 * n as f64 {
        bail!(
            "pair_mobility.r_max: {} is not below half the box ({} dx); the periodic images \
             would be as close. Lower r_max or raise mesh.cells",
            p.r_max,
            0.5 * n as f64
        );
    }
    if p.points < 2 {
        bail!("pair_mobility.points: {}; give at least 2", p.points);
    }
    if p.samples < 2 {
        bail!(
            "pair_mobility.samples: {}; give at least 2 (errors come from the spread)",
            p.samples
        );
    }
    Ok(())
}

fn pair_study(
    path: &Path,
    out: &Path,
    quick: bool,
    kernel: Option<KernelKind>,
) -> Result<ExitCode> {
    use selm_core::theory::{pair_tensor, PairModel};
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read study file {}", path.display()))?;
    let src = path.display();
    let de = toml::Deserializer::parse(&text).map_err(|e| anyhow::anyhow!("{src}: {e}"))?;
    let mut s: Study = serde_path_to_error::deserialize(de)
        .map_err(|e| anyhow::anyhow!("{src}: {}: {}", e.path(), e.inner().message()))?;
    if quick {
        let q = s.quick.clone();
        s.mesh.cells = q.cells.unwrap_or(s.mesh.cells);
        s.pair_mobility.r_max = q.r_max.unwrap_or(s.pair_mobility.r_max);
        s.pair_mobility.points = q.points.unwrap_or(s.pair_mobility.points);
        s.pair_mobility.samples = q.samples.unwrap_or(s.pair_mobility.samples);
    }
    if let Some(k) = kernel {
        s.mesh.kernel = k;
    }
    check_study(&s)
        .map_err(|e| anyhow::anyhow!("{src}{}: {e}", if quick { " (--quick)" } else { "" }))?;
    selm_io::output::prepare_dir(out)?;
    let p = &s.pair_mobility;
    let n = s.mesh.cells;
    let rs = crate::plot::grid(p.r_min, p.r_max, p.points, false);
    let streams = selm_core::noise::Streams::new(p.seed);
    let t0 = std::time::Instant::now();
    let unit = selm_core::theory::pair_tensor_unit(1.0, p.radius);
    let bar = indicatif::ProgressBar::new(rs.len() as u64);
    let res: Vec<_> = {
        use rayon::prelude::*;
        rs.par_iter()
            .enumerate()
            .map(|(k, &r)| {
                let e = mobility::pair_relative_tensor(
                    s.mesh.kernel,
                    n,
                    r,
                    p.samples,
                    &streams,
                    k as u64,
                );
                bar.inc(1);
                e
            })
            .collect()
    };
    bar.finish_and_clear();
    let a = p.radius;
    let mut csv = format!(
        "# {}: H_rel = H11 + H22 - H12 - H21 in units of 2/(6 pi mu a), a = {a} dx, {n}^3 periodic mesh, {} samples per r\n\
         r_over_dx,r_over_a,parallel_mean,parallel_se,perpendicular_mean,perpendicular_se,oseen_parallel,oseen_perpendicular,rpy_parallel,rpy_perpendicular\n",
        s.name, p.samples
    );
    let mut worst = (0.0f64, 0.0f64);
    for (&r, (par, perp)) in rs.iter().zip(&res) {
        let os = pair_tensor(PairModel::Oseen, r, a);
        let rpy = pair_tensor(PairModel::RotnePragerYamakawa, r, a);
        let (pm, ps, qm, qs) = (
            par.mean / unit,
            par.se / unit,
            perp.mean / unit,
            perp.se / unit,
        );
        if r >= 3.0 {
            worst.0 = worst.0.max(((pm - rpy.0) / rpy.0).abs());
            worst.1 = worst.1.max(((qm - rpy.1) / rpy.1).abs());
        }
        csv.push_str(&format!(
            "{r:.6},{:.6},{pm:.8e},{ps:.3e},{qm:.8e},{qs:.3e},{:.8e},{:.8e},{:.8e},{:.8e}\n",
            r / a,
            os.0,
            os.1,
            rpy.0,
            rpy.1
        ));
    }
    selm_io::atomic::write_atomic(&out.join("pair_mobility.csv"), csv.as_bytes())?;
    let dir = out.join("plots");
    std::fs::create_dir_all(&dir)?;
    use crate::plot::Series;
    let data = |pick: fn(
        &(selm_core::rheology::Estimate, selm_core::rheology::Estimate),
    ) -> selm_core::rheology::Estimate| {
        rs.iter()
            .zip(&res)
            .map(|(&r, e)| {
                let e = pick(e);
                (r / a, e.mean / unit, e.se / unit)
            })
            .collect::<Vec<_>>()
    };
    let xs = crate::plot::grid(p.r_min / a, p.r_max / a, 200, false);
    let far: Vec<f64> = xs.iter().copied().filter(|x| *x >= 1.5).collect();
    let series = [
        Series::data("SELM (IB), parallel", data(|e| e.0)),
        Series::data("SELM (IB), perpendicular", data(|e| e.1)),
        Series::model("RPY, parallel", &xs, |x| {
            pair_tensor(PairModel::RotnePragerYamakawa, x, 1.0).0
        }),
        Series::model("RPY, perpendicular", &xs, |x| {
            pair_tensor(PairModel::RotnePragerYamakawa, x, 1.0).1
        }),
        Series::model("Oseen, parallel", &far, |x| {
            pair_tensor(PairModel::Oseen, x, 1.0).0
        }),
        Series::model("Oseen, perpendicular", &far, |x| {
            pair_tensor(PairModel::Oseen, x, 1.0).1
        }),
    ];
    crate::plot::write(
        &dir.join("pair_mobility"),
        &crate::plot::Figure {
            title: format!("relative-motion tensor of a pair ({n}^3 mesh, a = {a} dx)"),
            x_label: "r / a".into(),
            y_label: "H_rel / (2 / 6 pi mu a)".into(),
            log_x: false,
            log_y: false,
        },
        &series,
    )?;
    let wall = t0.elapsed().as_secs_f64();
    selm_io::summary::write_summary_as(
        out,
        "summary.json",
        &serde_json::json!({
            "study": "pair_mobility",
            "name": s.name,
            "source": src.to_string(),
            "quick": quick,
            "cells": n,
            "radius_dx": a,
            "samples": p.samples,
            "points": p.points,
            "max_relative_deviation_from_rpy_r_ge_3dx": {"parallel": worst.0, "perpendicular": worst.1},
            "wall_seconds": wall,
        }),
    )?;
    eprintln!(
        "pair mobility: {} separations x {} samples on {n}^3 in {wall:.1} s; largest deviation from RPY at r >= 3 dx: {:.2} % parallel, {:.2} % perpendicular; {}",
        p.points,
        p.samples,
        100.0 * worst.0,
        100.0 * worst.1,
        out.join("pair_mobility.csv").display()
    );
    Ok(ExitCode::SUCCESS)
}
