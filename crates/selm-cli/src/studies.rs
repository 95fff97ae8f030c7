//! The figures of a finished sweep that go beyond one result against the swept parameter
//! (paper figs. 8.3, 8.5-8.7, 8.9, 8.10), each with the CSV behind it, chosen by what the
//! runs are:
//! - oscillatory shear: G' and G'' against w on one log-log plot (`plots/moduli`), and
//!   sigma_xz against the phase w t at the lowest and highest w (`sigma_xz_phase.csv`,
//!   `plots/sigma_xz_phase`), normalised by the fitted amplitude gamma0 |G*|;
//! - steady shear: eta_p(t) = sigma_xz(t)/rate in time bins, averaged over replicas, and the
//!   mean count of broken bonds up to each time (`eta_p_t.csv`, `plots/eta_p_t`,
//!   `plots/broken_t`);
//! - FENE dimers in steady shear over rates: eta_p and Psi_1 with the FENE-P prediction
//!   whose relaxation time is fitted to the lowest rate (`fene_p.csv`, `plots/eta_p`,
//!   `plots/psi_1`).

use crate::plot::{self, Figure, Series};
use anyhow::{Context, Result};
use selm_core::rheology::{blocking, replica_mean};
use selm_core::theory::FeneP;
use selm_core::units;
use serde_json::Value;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// A mean and its standard error.
type Mean = (f64, f64);

/// Time bins of eta_p(t); phase bins of sigma_xz.
const TIME_BINS: usize = 40;
const PHASE_BINS: usize = 24;

/// One sweep point: its results and the summaries of its completed replicas.
struct PointRuns {
    index: usize,
    results: Value,
    runs: Vec<(PathBuf, Value)>,
}

impl PointRuns {
    fn case(&self) -> &Value {
        &self.runs[0].1["case"]
    }
    fn protocol(&self) -> &str {
        self.case()["shear"]["protocol"].as_str().unwrap_or("none")
    }
    fn shear(&self, key: &str) -> f64 {
        self.case()["shear"][key].as_f64().unwrap_or(f64::NAN)
    }
    fn result(&self, name: &str) -> (f64, f64) {
        let r = &self.results[name];
        (
            r["mean"].as_f64().unwrap_or(f64::NAN),
            r["se"].as_f64().unwrap_or(f64::NAN),
        )
    }
}

/// The named columns of a CSV file written by selm.
fn read_columns(path: &Path, names: &[&str]) -> Result<Vec<Vec<f64>>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let idx: Vec<usize> = names
        .iter()
        .map(|n| {
            head.iter()
                .position(|h| h == n)
                .with_context(|| format!("{}: no column {n}", path.display()))
        })
        .collect::<Result<_>>()?;
    let mut cols = vec![Vec::new(); names.len()];
    for line in lines.filter(|l| !l.is_empty()) {
        let f: Vec<&str> = line.split(',').collect();
        for (c, &i) in cols.iter_mut().zip(&idx) {
            c.push(f.get(i).and_then(|v| v.parse().ok()).unwrap_or(f64::NAN));
        }
    }
    Ok(cols)
}

/// Times of the bond breakings of a run.
fn break_times(dir: &Path) -> Vec<f64> {
    let Ok(text) = std::fs::read_to_string(dir.join("events.csv")) else {
        return Vec::new();
    };
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f.get(2) == Some(&"break"))
                .then(|| f.get(1).and_then(|t| t.parse().ok()))
                .flatten()
        })
        .collect()
}

fn load(out: &Path) -> Result<(String, Vec<PointRuns>)> {
    let sweep: Value = serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json"))?)?;
    let x = sweep["x"].as_str().unwrap_or("").to_string();
    let mut pts = Vec::new();
    for p in sweep["points"].as_array().into_iter().flatten() {
        let index = p["point"].as_u64().unwrap_or(0) as usize;
        let mut runs = Vec::new();
        let pdir = out.join(format!("point-{index:03}"));
        for k in 0.. {
            let dir = pdir.join(format!("replica-{k}"));
            let Ok(text) = std::fs::read_to_string(dir.join("summary.json")) else {
                break;
            };
            let v: Value = serde_json::from_str(&text)?;
            if v["status"] == "completed" {
                runs.push((dir, v));
            }
        }
        if !runs.is_empty() {
            pts.push(PointRuns {
                index,
                results: p["results"].clone(),
                runs,
            });
        }
    }
    Ok((x, pts))
}

/// Writes the study figures of the sweep in `out` (after sweep.json).
pub fn figures(out: &Path) -> Result<()> {
    let (x, pts) = load(out)?;
    let dir = out.join("plots");
    std::fs::create_dir_all(&dir)?;
    let osc: Vec<&PointRuns> = pts
        .iter()
        .filter(|p| p.protocol() == "oscillatory")
        .collect();
    if !osc.is_empty() {
        moduli(&dir, &osc)?;
        phase(out, &dir, &osc)?;
    }
    let steady: Vec<&PointRuns> = pts.iter().filter(|p| p.protocol() == "steady").collect();
    if !steady.is_empty() {
        time_series(out, &dir, &steady)?;
        if x == "shear.rate" && steady.len() >= 2 {
            fene_p(out, &dir, &steady)?;
        }
    }
    Ok(())
}

fn moduli(dir: &Path, osc: &[&PointRuns]) -> Result<()> {
    let series = |name: &str, label: &str| {
        let mut pts: Vec<(f64, f64, f64)> = osc
            .iter()
            .map(|p| {
                let (m, se) = p.result(name);
                (p.shear("omega"), m, se)
            })
            .filter(|q| q.0 > 0.0 && q.1 > 0.0)
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        Series::data(label, pts)
    };
    let s = [
        series("storage_modulus", "G' (storage)"),
        series("loss_modulus", "G'' (loss)"),
    ];
    if s.iter().all(|s| s.points.len() < 2) {
        return Ok(());
    }
    plot::write(
        &dir.join("moduli"),
        &Figure {
            title: "dynamic moduli against frequency".into(),
            x_label: plot::label("shear.omega"),
            y_label: "G', G'' [amu nm^-1 ns^-2]".into(),
            log_x: true,
            log_y: true,
        },
        &s,
    )
}

/// sigma_xz in phase bins after the transient, pooled over replicas: (mean, se) per bin.
fn phase_bins(p: &PointRuns) -> Result<Vec<(f64, f64)>> {
    let (omega, start) = (p.shear("omega"), p.shear("start"));
    let mut bins: Vec<Vec<f64>> = vec![Vec::new(); PHASE_BINS];
    for (d, s) in &p.runs {
        let t_min = s["analysis"]["from_time"].as_f64().unwrap_or(0.0);
        let c = read_columns(&d.join("stress.csv"), &["time", "total_xz"])?;
        for (&t, &v) in c[0].iter().zip(&c[1]) {
            if t < t_min || !v.is_finite() {
                continue;
            }
            let th = (omega * (t - start)).rem_euclid(2.0 * PI);
            let b = ((th / (2.0 * PI) * PHASE_BINS as f64) as usize).min(PHASE_BINS - 1);
            bins[b].push(v);
        }
    }
    Ok(bins
        .iter()
        .map(|b| {
            let e = blocking(b);
            (e.mean, e.se)
        })
        .collect())
}

fn phase(out: &Path, dir: &Path, osc: &[&PointRuns]) -> Result<()> {
    let mut by_w: Vec<&&PointRuns> = osc.iter().collect();
    by_w.sort_by(|a, b| a.shear("omega").total_cmp(&b.shear("omega")));
    let mut chosen = vec![by_w[0]];
    if by_w.len() > 1 {
        chosen.push(by_w[by_w.len() - 1]);
    }
    let mut csv = String::from("point,omega,phase,sigma_xz_mean,sigma_xz_se,sigma_0\n");
    let mut series = Vec::new();
    let theta: Vec<f64> = (0..PHASE_BINS)
        .map(|b| (b as f64 + 0.5) * 2.0 * PI / PHASE_BINS as f64)
        .collect();
    for p in chosen {
        let bins = phase_bins(p)?;
        let (g1, g2) = (p.result("storage_modulus").0, p.result("loss_modulus").0);
        let sigma0 = p.shear("amplitude") * g1.hypot(g2);
        let w = p.shear("omega");
        for (th, (m, se)) in theta.iter().zip(&bins) {
            csv.push_str(&format!(
                "{},{w:e},{th:.6},{m:.10e},{se:.10e},{sigma0:.10e}\n",
                p.index
            ));
        }
        let norm = if sigma0 > 0.0 { sigma0 } else { 1.0 };
        series.push(Series::data(
            format!("w = {w} rad/ns (sigma_0 = {sigma0:.3e})"),
            theta
                .iter()
                .zip(&bins)
                .map(|(&th, &(m, se))| (th, m / norm, se / norm))
                .collect(),
        ));
        if sigma0 > 0.0 {
            let (c1, c2) = (g1 / g1.hypot(g2), g2 / g1.hypot(g2));
            series.push(Series::model(
                format!("fit, w = {w}"),
                &plot::grid(0.0, 2.0 * PI, 100, false),
                |th| c1 * th.sin() + c2 * th.cos(),
            ));
        }
    }
    series.push(Series::model(
        "strain / gamma_0 = sin(phase)",
        &plot::grid(0.0, 2.0 * PI, 100, false),
        f64::sin,
    ));
    selm_io::atomic::write_atomic(&out.join("sigma_xz_phase.csv"), csv.as_bytes())?;
    plot::write(
        &dir.join("sigma_xz_phase"),
        &Figure {
            title: "stress against phase, lowest and highest frequency".into(),
            x_label: "phase w t [rad]".into(),
            y_label: "sigma_xz / sigma_0".into(),
            log_x: false,
            log_y: false,
        },
        &series,
    )
}

/// Per replica, the bin means of `v` over time bins of [0, t_end).
fn bin_means(t: &[f64], v: &[f64], t_end: f64) -> Vec<Vec<f64>> {
    let mut bins: Vec<Vec<f64>> = vec![Vec::new(); TIME_BINS];
    for (&ti, &vi) in t.iter().zip(v) {
        if vi.is_finite() && ti >= 0.0 {
            let b = ((ti / t_end * TIME_BINS as f64) as usize).min(TIME_BINS - 1);
            bins[b].push(vi);
        }
    }
    bins
}

fn time_series(out: &Path, dir: &Path, steady: &[&PointRuns]) -> Result<()> {
    let mut csv = String::from("point,time,eta_p_mean,eta_p_se,broken_mean,broken_se\n");
    let (mut eta_series, mut broken_series) = (Vec::new(), Vec::new());
    let mut any_breaks = false;
    for p in steady {
        let rate = p.shear("rate");
        let t_end = p
            .runs
            .iter()
            .map(|(_, s)| s["time"].as_f64().unwrap_or(0.0))
            .fold(f64::INFINITY, f64::min);
        if !(rate > 0.0 && t_end > 0.0) {
            continue;
        }
        let mut eta_rep: Vec<Vec<f64>> = Vec::new();
        let mut within: Vec<Vec<Vec<f64>>> = Vec::new();
        let mut broken_rep: Vec<Vec<f64>> = Vec::new();
        for (d, _) in &p.runs {
            let c = read_columns(&d.join("stress.csv"), &["time", "total_xz"])?;
            let eta: Vec<f64> = c[1].iter().map(|s| s / rate).collect();
            let bins = bin_means(&c[0], &eta, t_end);
            eta_rep.push(
                bins.iter()
                    .map(|b| b.iter().sum::<f64>() / b.len().max(1) as f64)
                    .collect(),
            );
            within.push(bins);
            let breaks = break_times(d);
            any_breaks |= !breaks.is_empty();
            broken_rep.push(
                (0..TIME_BINS)
                    .map(|b| {
                        let t = (b + 1) as f64 * t_end / TIME_BINS as f64;
                        breaks.iter().filter(|&&x| x <= t).count() as f64
                    })
                    .collect(),
            );
        }
        // errors: the spread over replicas; with one replica, blocking within each bin
        let eta: Vec<(f64, f64)> = if eta_rep.len() >= 2 {
            replica_mean(&eta_rep)
                .iter()
                .map(|e| (e.mean, e.se))
                .collect()
        } else {
            within[0]
                .iter()
                .map(|b| {
                    let e = blocking(b);
                    (e.mean, e.se)
                })
                .collect()
        };
        let broken: Vec<(f64, f64)> = if broken_rep.len() >= 2 {
            replica_mean(&broken_rep)
                .iter()
                .map(|e| (e.mean, e.se))
                .collect()
        } else {
            broken_rep[0].iter().map(|&b| (b, f64::NAN)).collect()
        };
        let times: Vec<f64> = (0..TIME_BINS)
            .map(|b| (b as f64 + 0.5) * t_end / TIME_BINS as f64)
            .collect();
        for ((t, e), b) in times.iter().zip(&eta).zip(&broken) {
            csv.push_str(&format!(
                "{},{t:.6e},{:.10e},{:.10e},{:.6e},{:.6e}\n",
                p.index, e.0, e.1, b.0, b.1
            ));
        }
        let label = format!("rate {rate} /ns, {} replica(s)", p.runs.len());
        eta_series.push(Series::data(
            label.clone(),
            times
                .iter()
                .zip(&eta)
                .map(|(&t, e)| (t, e.0, e.1))
                .collect(),
        ));
        // the count up to the end of each bin
        broken_series.push(Series::data(
            label,
            times
                .iter()
                .zip(&broken)
                .map(|(&t, b)| (t + 0.5 * t_end / TIME_BINS as f64, b.0, b.1))
                .collect(),
        ));
    }
    if eta_series.is_empty() {
        return Ok(());
    }
    selm_io::atomic::write_atomic(&out.join("eta_p_t.csv"), csv.as_bytes())?;
    let ys: Vec<f64> = eta_series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .collect();
    plot::write(
        &dir.join("eta_p_t"),
        &Figure {
            title: "polymer viscosity against time (bin means)".into(),
            x_label: plot::label("time"),
            y_label: plot::label("eta_p"),
            log_x: false,
            log_y: plot::wants_log(&ys) && steady.len() > 1,
        },
        &eta_series,
    )?;
    if any_breaks {
        plot::write(
            &dir.join("broken_t"),
            &Figure {
                title: "broken bonds up to time t".into(),
                x_label: plot::label("time"),
                y_label: "broken bonds [count]".into(),
                log_x: false,
                log_y: false,
            },
            &broken_series,
        )?;
    }
    Ok(())
}

/// n k_B T and b = K r0^2/k_B T of a FENE-dimer case, if it is one (`count` of a
/// random_dimers group is its number of dimers).
fn fene_dimers(case: &Value) -> Option<(f64, f64)> {
    let bonds = case["bonds"].as_object()?;
    let (name, fene) = bonds.iter().find(|(_, b)| b["type"] == "fene")?;
    let parts = case["particles"].as_array()?;
    let dimers = parts
        .iter()
        .filter(|p| p["builder"] == "random_dimers" && p["bond"] == name.as_str())
        .map(|p| p["count"].as_f64().unwrap_or(0.0))
        .sum::<f64>();
    let cells = case["mesh"]["cells"].as_array()?;
    let dx = case["mesh"]["spacing"].as_f64()?;
    let volume: f64 = cells
        .iter()
        .map(|n| n.as_f64().unwrap_or(0.0) * dx)
        .product();
    let kt = units::BOLTZMANN * case["fluid"]["temperature"].as_f64()?;
    let (k, r0) = (fene["stiffness"].as_f64()?, fene["max_extension"].as_f64()?);
    (dimers > 0.0 && volume > 0.0 && kt > 0.0).then(|| (dimers / volume * kt, k * r0 * r0 / kt))
}

fn fene_p(out: &Path, dir: &Path, steady: &[&PointRuns]) -> Result<()> {
    let Some((n_kt, b)) = fene_dimers(steady[0].case()) else {
        return Ok(());
    };
    let mut pts: Vec<(f64, Mean, Mean)> = steady
        .iter()
        .map(|p| (p.shear("rate"), p.result("eta_p"), p.result("psi_1")))
        .filter(|q| q.0 > 0.0)
        .collect();
    pts.sort_by(|a, c| a.0.total_cmp(&c.0));
    let Some(model) = FeneP::fit_lambda(n_kt, b, pts[0].0, pts[0].1 .0) else {
        return Ok(());
    };
    let mut csv = format!(
        "# FENE-P with b = {b:.6e}, n kT = {n_kt:.6e} amu nm^-1 ns^-2, lambda = {:.6e} ns fitted to eta_p at the lowest rate\n\
         rate,eta_p_mean,eta_p_se,eta_p_fene_p,psi_1_mean,psi_1_se,psi_1_fene_p\n",
        model.lambda
    );
    for (r, e, s) in &pts {
        csv.push_str(&format!(
            "{r:e},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e}\n",
            e.0,
            e.1,
            model.eta_p(*r),
            s.0,
            s.1,
            model.psi_1(*r)
        ));
    }
    selm_io::atomic::write_atomic(&out.join("fene_p.csv"), csv.as_bytes())?;
    let xs = plot::grid(pts[0].0 / 2.0, pts[pts.len() - 1].0 * 2.0, 80, true);
    let label = format!(
        "FENE-P, b = {b:.0}, lambda = {:.3e} ns (fit at lowest rate)",
        model.lambda
    );
    let draw = |name: &str, data: Vec<(f64, f64, f64)>, f: &dyn Fn(f64) -> f64| {
        let data = data.into_iter().filter(|q| q.1 > 0.0).collect();
        plot::write(
            &dir.join(name),
            &Figure {
                title: format!("{name} against shear rate, with FENE-P"),
                x_label: plot::label("shear.rate"),
                y_label: plot::label(name),
                log_x: true,
                log_y: true,
            },
            &[
                Series::data("selm", data),
                Series::model(label.clone(), &xs, f),
            ],
        )
    };
    draw(
        "eta_p",
        pts.iter().map(|(r, e, _)| (*r, e.0, e.1)).collect(),
        &|r| model.eta_p(r),
    )?;
    draw(
        "psi_1",
        pts.iter().map(|(r, _, p)| (*r, p.0, p.1)).collect(),
        &|r| model.psi_1(r),
    )?;
    Ok(())
}
