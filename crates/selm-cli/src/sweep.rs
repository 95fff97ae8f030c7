//! `selm sweep CASE --out DIR [--replicas R] [--jobs J] [--quick]`: the `[sweep]` table of a
//! case gives parameter lists (every combination, or zipped lists); each point runs R
//! replicas with their own reproducible seeds, in `DIR/point-PPP/replica-K`. Runs go in
//! parallel, J at a time, each on its share of the threads, under one progress display. A
//! run already complete on disk (same case hash) is skipped, so an interrupted sweep
//! resumes where it stopped. Results are aggregated with error bars into `DIR/sweep.csv`
//! and `DIR/sweep.json`, and plotted against the first parameter in `DIR/plots/` (PNG and
//! SVG, one curve per value of the other parameters).

use crate::case;
use crate::checkpoint;
use crate::output;
use crate::run::{run_built, RunControl};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use selm_core::noise::Streams;
use selm_core::rheology::replica_mean;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

#[derive(clap::Args)]
pub struct Args {
    /// Case file with a [sweep] table.
    pub case: PathBuf,
    /// Output directory.
    #[arg(long, default_value = "sweep")]
    pub out: PathBuf,
    /// Replicas per point (overrides sweep.replicas).
    #[arg(long)]
    pub replicas: Option<u64>,
    /// Runs at a time (default: one per core).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Apply the sweep's quick overrides (a smaller run that still shows the trend).
    #[arg(long)]
    pub quick: bool,
    /// Override a case key for every run (repeatable).
    #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
    pub set: Vec<String>,
    /// Replace a different sweep found in the output directory.
    #[arg(long)]
    pub force: bool,
}

/// The file that names the sweep a directory holds: its runs' case hashes, fingerprinted.
const PLAN: &str = "sweep-plan.json";

/// Refuses an output directory that holds a different sweep (none of its runs is a run of
/// this one) or point directories of an unknown one, unless `force`; with `force`, the
/// other sweep's runs are removed. An edited sweep (some runs in common, e.g. one point
/// changed) goes on: the runs in common are complete and kept, the others are run again.
/// Then records this sweep's plan.
fn claim_dir(out: &Path, hashes: &[&str], source: &str, force: bool) -> Result<()> {
    let fingerprint = format!("{:016x}", checkpoint::fnv1a(hashes.join(",").as_bytes()));
    let plan = out.join(PLAN);
    let held = std::fs::read_to_string(&plan)
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok());
    let has_points = std::fs::read_dir(out).is_ok_and(|d| {
        d.flatten()
            .any(|e| e.file_name().to_string_lossy().starts_with("point-"))
    });
    let shared = held.as_ref().map_or(0, |v| {
        let old: Vec<&str> = v["runs"]
            .as_array()
            .map(|a| a.iter().filter_map(|h| h.as_str()).collect())
            .unwrap_or_default();
        hashes.iter().filter(|h| old.contains(h)).count()
    });
    // whether the directory holds something else than exactly this sweep
    let differs = held
        .as_ref()
        .map_or(has_points, |v| v["fingerprint"] != fingerprint.as_str());
    if differs && (shared == 0 || force) {
        let what = held
            .as_ref()
            .map_or("runs of an unknown sweep".to_string(), |v| {
                format!(
                    "a different sweep (from {}, {} runs, none of them a run of this one)",
                    v["case_source"].as_str().unwrap_or("?"),
                    v["runs"].as_array().map_or(0, |a| a.len())
                )
            });
        if !force {
            bail!(
                "--out {}: the directory holds {what}; choose another --out, or pass --force to replace it",
                out.display()
            );
        }
        for e in std::fs::read_dir(out)?.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if name.starts_with("point-") || name == "plots" {
                std::fs::remove_dir_all(e.path())?;
            }
        }
    } else if differs {
        eprintln!(
            "selm sweep: {} edited since its last run here: {shared} of {} runs carried over, the others run again",
            held.as_ref()
                .and_then(|v| v["case_source"].as_str())
                .unwrap_or("the sweep"),
            hashes.len()
        );
    }
    output::write_summary_as(
        out,
        PLAN,
        &json!({"fingerprint": fingerprint, "case_source": source, "runs": hashes}),
    )
}

/// One point: its index and its overrides (key, TOML value).
#[derive(Clone, Debug)]
struct Point {
    index: usize,
    values: Vec<(String, toml::Value)>,
}

fn points(sw: &case::SweepConfig) -> Result<Vec<Point>> {
    // the x parameter first (the plots' axis), the others in sorted order
    let mut keys: Vec<&String> = sw.parameters.keys().collect();
    if let Some(x) = &sw.x {
        let Some(i) = keys.iter().position(|k| *k == x) else {
            bail!("sweep.x: \"{x}\" is not one of sweep.parameters {keys:?}");
        };
        let k = keys.remove(i);
        keys.insert(0, k);
    }
    let lists: Vec<&Vec<toml::Value>> = keys.iter().map(|k| &sw.parameters[*k]).collect();
    if keys.is_empty() {
        bail!("sweep.parameters: empty; give at least one \"key.path\" = [values]");
    }
    if let Some((k, _)) = sw.parameters.iter().find(|(_, v)| v.is_empty()) {
        bail!("sweep.parameters.\"{k}\": an empty list; give at least one value");
    }
    let combos: Vec<Vec<usize>> = match sw.mode.as_str() {
        "zip" => {
            let n = lists[0].len();
            if let Some((k, v)) = sw.parameters.iter().find(|(_, v)| v.len() != n) {
                bail!(
                    "sweep.parameters.\"{k}\": {} values, but zip needs every list as long as the first ({n})",
                    v.len()
                );
            }
            (0..n).map(|i| vec![i; keys.len()]).collect()
        }
        "product" => {
            let mut all = vec![vec![]];
            for l in &lists {
                all = all
                    .into_iter()
                    .flat_map(|c: Vec<usize>| {
                        (0..l.len()).map(move |i| {
                            let mut c = c.clone();
                            c.push(i);
                            c
                        })
                    })
                    .collect();
            }
            all
        }
        other => bail!("sweep.mode: \"{other}\" is not known; use \"product\" or \"zip\""),
    };
    Ok(combos
        .into_iter()
        .enumerate()
        .map(|(index, c)| Point {
            index,
            values: keys
                .iter()
                .zip(&lists)
                .zip(c)
                .map(|((k, l), i)| (k.to_string(), l[i].clone()))
                .collect(),
        })
        .collect())
}

/// Whether `dir` holds a completed run of this exact case.
fn complete(dir: &Path, hash: &str) -> bool {
    let Ok(text) = std::fs::read_to_string(dir.join("summary.json")) else {
        return false;
    };
    let Ok(v) = serde_json::from_str::<Value>(&text) else {
        return false;
    };
    v["status"] == "completed" && v["case_hash"] == hash
}

/// One run of the sweep: its point, replica, seed, case (typed values applied), identity,
/// directory and its built system (taken by the job that runs it).
struct SweepRun {
    point: usize,
    replica: u64,
    case: case::Case,
    hash: String,
    dir: PathBuf,
    built: Mutex<Option<case::Built>>,
}

pub fn run(a: &Args) -> Result<ExitCode> {
    let text = std::fs::read_to_string(&a.case)
        .with_context(|| format!("cannot read case file {}", a.case.display()))?;
    let source = a.case.display().to_string();
    let fail = |e: case::CaseError| anyhow::anyhow!("{source}: {e}");
    let tree = case::parse_tree(&text, &a.set).map_err(fail)?;
    let first = case::from_tree(tree.clone()).map_err(fail)?;
    let Some(sw) = first.sweep.clone() else {
        bail!("{source}: no [sweep] table; add one (see docs/case-file.md) or use selm run");
    };
    // the quick overrides are typed values put into the tree; they may change the sweep
    // itself (its replicas, say)
    let mut common = tree;
    if a.quick {
        for (k, v) in &sw.quick {
            case::apply_value(&mut common, k, v.clone()).map_err(fail)?;
        }
    }
    let base = case::from_tree(common.clone()).map_err(fail)?;
    let sw = base.sweep.clone().unwrap_or(sw);
    let pts = points(&sw).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    let replicas = match (a.replicas, sw.replicas) {
        (Some(r), _) => r,
        (None, Some(r)) if r >= 1 => r as u64,
        (None, Some(r)) => bail!("{source}: sweep.replicas: {r}; give at least 1"),
        (None, None) => 1,
    };
    if replicas == 0 {
        bail!("--replicas 0: give at least 1");
    }
    // every run's case, built once here (so every point is checked before any runs)
    let streams = Streams::new(base.seed);
    let mut runs = Vec::new();
    for p in &pts {
        let point_err = |e: case::CaseError| anyhow::anyhow!("{source}: point {}: {e}", p.index);
        let mut t = common.clone();
        for (k, v) in &p.values {
            case::apply_value(&mut t, k, v.clone()).map_err(point_err)?;
        }
        let at_point = case::from_tree(t).map_err(point_err)?;
        for r in 0..replicas {
            let mut c = at_point.clone();
            c.seed = streams.replica_seed(p.index as u64 * replicas + r);
            let built = case::build(&c).map_err(point_err)?;
            let hash = c.hash().map_err(point_err)?;
            let dir = a
                .out
                .join(format!("point-{:03}", p.index))
                .join(format!("replica-{r}"));
            runs.push(SweepRun {
                point: p.index,
                replica: r,
                case: c,
                hash,
                dir,
                built: Mutex::new(Some(built)),
            });
        }
    }
    output::prepare_dir(&a.out)?;
    let hashes: Vec<&str> = runs.iter().map(|r| r.hash.as_str()).collect();
    claim_dir(&a.out, &hashes, &source, a.force)?;
    let cores = rayon::current_num_threads().max(1);
    if let Some(j) = a.jobs.filter(|&j| j > cores) {
        eprintln!(
            "warning: --jobs {j}: this machine runs {cores} thread(s) at once; using {cores}"
        );
    }
    let jobs = a
        .jobs
        .unwrap_or(cores)
        .clamp(1, runs.len().max(1))
        .min(cores);
    let threads = (cores / jobs).max(1);
    let skipped = runs.iter().filter(|r| complete(&r.dir, &r.hash)).count();
    eprintln!(
        "selm sweep: {} points x {replicas} replicas = {} runs ({skipped} already complete), {jobs} at a time, {threads} thread(s) each",
        pts.len(),
        runs.len()
    );
    let bar = ProgressBar::new(runs.len() as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} runs (ETA {eta})",
        )
        .expect("valid template"),
    );
    bar.set_position(skipped as u64);
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build();
                let pool = match pool {
                    Ok(p) => p,
                    Err(e) => {
                        failures
                            .lock()
                            .expect("not poisoned")
                            .push(format!("a job's thread pool cannot start: {e}"));
                        return;
                    }
                };
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(run) = runs.get(i) else {
                        break;
                    };
                    if complete(&run.dir, &run.hash) {
                        continue;
                    }
                    let Some(built) = run.built.lock().expect("not poisoned").take() else {
                        continue;
                    };
                    let control = RunControl {
                        quiet: true,
                        ..RunControl::default()
                    };
                    let res =
                        pool.install(|| run_built(&run.case, built, &source, &run.dir, control));
                    let (p, r) = (run.point, run.replica);
                    match res {
                        Ok(done) if done.code == ExitCode::SUCCESS => {}
                        Ok(_) => failures.lock().expect("not poisoned").push(format!(
                            "point {p} replica {r}: stopped (see {})",
                            run.dir.join("summary.json").display()
                        )),
                        Err(e) => failures
                            .lock()
                            .expect("not poisoned")
                            .push(format!("point {p} replica {r}: {e:#}")),
                    }
                    bar.inc(1);
                }
            });
        }
    });
    bar.finish_and_clear();
    let failures = failures.into_inner().expect("not poisoned");
    aggregate(&a.out, &pts, replicas, &source, sw.mode == "zip")?;
    for f in &failures {
        eprintln!("error: {f}");
    }
    eprintln!(
        "sweep done: {} runs; results in {} and {}",
        runs.len(),
        a.out.join("sweep.csv").display(),
        a.out.join("sweep.json").display()
    );
    Ok(if failures.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// The quantities aggregated per point: the analysis means (eta_p, psi_1, G', G''), the
/// extension moments' trace and xz, and the final energy and broken count.
fn metrics(summary: &Value) -> Vec<(&'static str, f64)> {
    let a = &summary["analysis"];
    let f = &summary["final"];
    let num = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    vec![
        ("eta_p", num(&a["eta_p"]["mean"])),
        ("psi_1", num(&a["psi_1"]["mean"])),
        ("storage_modulus", num(&a["storage_modulus"]["mean"])),
        ("loss_modulus", num(&a["loss_modulus"]["mean"])),
        ("sigma_xz", num(&a["stress"]["xz"]["mean"])),
        ("extension_xx", num(&a["extension_moments"]["xx"]["mean"])),
        ("extension_xz", num(&a["extension_moments"]["xz"]["mean"])),
        (
            "extension_trace",
            num(&a["extension_moments"]["xx"]["mean"])
                + num(&a["extension_moments"]["yy"]["mean"])
                + num(&a["extension_moments"]["zz"]["mean"]),
        ),
        ("energy_per_particle_kT", num(&f["energy_per_particle_kT"])),
        ("broken_tuples", num(&summary["broken_tuples"])),
    ]
}

/// `zipped`: the parameters move together, so the plots have one curve per result (in a
/// product, one curve per value of the other parameters).
fn aggregate(out: &Path, pts: &[Point], replicas: u64, source: &str, zipped: bool) -> Result<()> {
    let mut rows = Vec::new();
    let mut names: Vec<&str> = Vec::new();
    for p in pts {
        let mut per: Vec<Vec<f64>> = Vec::new();
        let mut single_se: Vec<f64> = Vec::new();
        let mut done = 0;
        for r in 0..replicas {
            let path = out
                .join(format!("point-{:03}", p.index))
                .join(format!("replica-{r}"))
                .join("summary.json");
            let Ok(text) = std::fs::read_to_string(&path) else {
                continue;
            };
            let v: Value = serde_json::from_str(&text)?;
            if v["status"] != "completed" {
                continue;
            }
            let m = metrics(&v);
            names = m.iter().map(|x| x.0).collect();
            per.push(m.iter().map(|x| x.1).collect());
            // one replica: the run's own error (blocking) where it has one
            let a = &v["analysis"];
            single_se = ["eta_p", "psi_1", "storage_modulus", "loss_modulus"]
                .iter()
                .map(|k| a[*k]["se"].as_f64().unwrap_or(f64::NAN))
                .collect();
            done += 1;
        }
        let est = replica_mean(&per);
        rows.push((p, done, est, single_se));
    }
    let mut head = vec!["point".to_string()];
    if let Some(p) = pts.first() {
        head.extend(p.values.iter().map(|(k, _)| k.clone()));
    }
    head.push("replicas".into());
    for n in &names {
        head.push(format!("{n}_mean"));
        head.push(format!("{n}_se"));
    }
    let mut csv = head.join(",") + "\n";
    let mut json_points = Vec::new();
    for (p, done, est, single_se) in &rows {
        let mut line = vec![p.index.to_string()];
        line.extend(p.values.iter().map(|(_, v)| v.to_string()));
        line.push(done.to_string());
        let mut obj = serde_json::Map::new();
        for (i, n) in names.iter().enumerate() {
            let (m, mut se) = est.get(i).map_or((f64::NAN, f64::NAN), |e| (e.mean, e.se));
            if *done == 1 && i < single_se.len() {
                se = single_se[i];
            }
            line.push(format!("{m:.10e}"));
            line.push(format!("{se:.10e}"));
            obj.insert(n.to_string(), json!({"mean": m, "se": se}));
        }
        csv.push_str(&line.join(","));
        csv.push('\n');
        json_points.push(json!({
            "point": p.index,
            "parameters": p.values.iter().map(|(k, v)| (k.clone(), toml_to_json(v))).collect::<serde_json::Map<_, _>>(),
            "replicas_completed": done,
            "results": obj,
        }));
    }
    output::write_atomic(&out.join("sweep.csv"), csv.as_bytes())?;
    // plots: each result against the first parameter, one curve per value of the others
    if let Some(first) = pts
        .first()
        .and_then(|p| p.values.first())
        .map(|v| v.0.clone())
    {
        let dir = out.join("plots");
        std::fs::create_dir_all(&dir)?;
        let num = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
        for (i, n) in names.iter().enumerate() {
            let mut curves: std::collections::BTreeMap<String, Vec<(f64, f64, f64)>> =
                Default::default();
            for (p, done, est, single_se) in &rows {
                let Some(x) = num(&p.values[0].1) else {
                    continue;
                };
                let (m, mut se) = est.get(i).map_or((f64::NAN, f64::NAN), |e| (e.mean, e.se));
                if *done == 1 && i < single_se.len() {
                    se = single_se[i];
                }
                let others = if zipped { &[][..] } else { &p.values[1..] };
                let key: Vec<String> = others.iter().map(|(k, v)| format!("{k} = {v}")).collect();
                let label = if key.is_empty() {
                    n.to_string()
                } else {
                    key.join(", ")
                };
                curves.entry(label).or_default().push((x, m, se));
            }
            let series: Vec<crate::plot::Series> = curves
                .into_iter()
                .map(|(label, mut points)| {
                    points
                        .sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap_or(std::cmp::Ordering::Equal));
                    crate::plot::Series::data(label, points)
                })
                .filter(|s| s.points.iter().filter(|p| p.1.is_finite()).count() >= 2)
                .collect();
            if series.is_empty() {
                continue;
            }
            let xs: Vec<f64> = series
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.0))
                .collect();
            let ys: Vec<f64> = series
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.1))
                .collect();
            crate::plot::write(
                &dir.join(n),
                &crate::plot::Figure {
                    title: format!("{n} against {first}"),
                    x_label: crate::plot::label(&first),
                    y_label: crate::plot::label(n),
                    log_x: crate::plot::wants_log(&xs),
                    log_y: crate::plot::wants_log(&ys),
                },
                &series,
            )?;
        }
    }
    output::write_summary_as(
        out,
        "sweep.json",
        &json!({
            "case_source": source,
            "x": pts.first().and_then(|p| p.values.first()).map(|v| v.0.clone()),
            "replicas": replicas,
            "errors": "standard error over replicas (spread / sqrt(R)); with one replica, the run's own blocking error",
            "points": json_points,
        }),
    )?;
    crate::studies::figures(out)
}

fn toml_to_json(v: &toml::Value) -> Value {
    serde_json::to_value(v).unwrap_or(Value::Null)
}
