//! Collection: the state of every run of a sweep read off the disk (done, failed, held by
//! a live or a stale claim, checkpointed part-way, waiting), and the aggregate of the
//! completed runs with error bars into `DIR/sweep.csv`, `DIR/sweep.json` and `DIR/plots/`
//! (PNG and SVG, one curve per value of the other parameters). Every file is written under
//! a temporary name and renamed, so shards that collect at once leave whole files.

use super::claim::{self, ClaimInfo, Holder, Liveness};
use super::plan::{Plan, SweepRun};
use anyhow::Result;
use selm_core::rheology::replica_mean;
use selm_io::checkpoint::Checkpoint;
use serde_json::{json, Value};
use std::path::Path;

/// The record of a run that ended without completing (its error), beside its outputs.
pub const FAILED: &str = "failed.json";

/// Where a run stands, as the disk says.
pub enum State {
    Done,
    Failed(String),
    /// Claimed by a live task.
    Running(ClaimInfo),
    /// Claimed by a task that is dead or silent (the next task to want it takes it over).
    Stale(ClaimInfo, String),
    /// Unclaimed, with a checkpoint at this step (a run resumes from it).
    Partial(u64),
    Waiting,
}

impl State {
    pub fn finished(&self) -> bool {
        matches!(self, State::Done | State::Failed(_))
    }
}

/// Whether `dir` holds a completed run of this exact case.
pub fn complete(dir: &Path, hash: &str) -> bool {
    read_json(&dir.join("summary.json"))
        .is_some_and(|v| v["status"] == "completed" && v["case_hash"] == hash)
}

/// The error of a failed run of this exact case, if it failed.
pub fn failure(dir: &Path, hash: &str) -> Option<String> {
    let v = read_json(&dir.join(FAILED))?;
    (v["case_hash"] == hash).then(|| v["error"].as_str().unwrap_or("?").to_string())
}

/// The step of a checkpoint of this exact case in `dir`, if there is one.
pub fn checkpoint_step(dir: &Path, hash: &str) -> Option<u64> {
    let ck = Checkpoint::read(dir).ok()?;
    (ck.case_hash == hash).then_some(ck.state.step)
}

/// A JSON file (a run's summary.json, failed.json), if it reads.
pub fn read_json(path: &Path) -> Option<Value> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

pub fn state(run: &SweepRun, me: &Holder, stale_after: f64) -> State {
    if complete(&run.dir, &run.hash) {
        return State::Done;
    }
    if let Some(e) = failure(&run.dir, &run.hash) {
        return State::Failed(e);
    }
    if let Some((_, info)) = claim::current(&run.dir) {
        return match claim::liveness(&info, me, stale_after) {
            Liveness::Alive => State::Running(info),
            Liveness::Dead(why) => State::Stale(info, why),
        };
    }
    match checkpoint_step(&run.dir, &run.hash) {
        Some(s) => State::Partial(s),
        None => State::Waiting,
    }
}

/// Counts of the states, for one line.
#[derive(Default)]
pub struct Tally {
    pub done: usize,
    pub failed: usize,
    pub running: usize,
    pub stale: usize,
    pub partial: usize,
    pub waiting: usize,
}

impl Tally {
    pub fn of(states: &[State]) -> Tally {
        let mut t = Tally::default();
        for s in states {
            match s {
                State::Done => t.done += 1,
                State::Failed(_) => t.failed += 1,
                State::Running(_) => t.running += 1,
                State::Stale(..) => t.stale += 1,
                State::Partial(_) => t.partial += 1,
                State::Waiting => t.waiting += 1,
            }
        }
        t
    }

    pub fn missing(&self) -> usize {
        self.running + self.stale + self.partial + self.waiting
    }

    pub fn line(&self) -> String {
        format!(
            "{} done, {} failed, {} running, {} stale, {} checkpointed part-way, {} waiting",
            self.done, self.failed, self.running, self.stale, self.partial, self.waiting
        )
    }
}

/// `--collect`: aggregates whatever is complete and lists what is not; fails while a run is
/// not complete, unless `partial`.
pub fn collect(plan: &Plan, partial: bool, me: &Holder, stale_after: f64) -> Result<bool> {
    plan.remove_abandoned_temporaries(stale_after);
    let states: Vec<State> = plan
        .runs
        .iter()
        .map(|r| state(r, me, stale_after))
        .collect();
    let tally = Tally::of(&states);
    aggregate(plan)?;
    for (r, s) in plan.runs.iter().zip(&states) {
        let what = match s {
            State::Done => continue,
            State::Failed(e) => format!("failed: {e}"),
            State::Running(c) => format!("running on {}", c.who()),
            State::Stale(_, why) => format!("missing, its claim is stale ({why})"),
            State::Partial(step) => format!("missing, checkpointed at step {step} of {}", r.steps),
            State::Waiting => "missing, not started".to_string(),
        };
        eprintln!("  {}: {what}", r.name());
    }
    eprintln!(
        "selm sweep --collect: {} runs: {}; aggregate of the {} complete in {} and {}",
        plan.runs.len(),
        tally.line(),
        tally.done,
        plan.out.join("sweep.csv").display(),
        plan.out.join("sweep.json").display()
    );
    let whole = tally.done == plan.runs.len();
    if !whole && !partial {
        eprintln!(
            "error: {} of {} runs are not complete; run the missing shards (or selm sweep \
             without --shard), or pass --partial to accept this aggregate",
            plan.runs.len() - tally.done,
            plan.runs.len()
        );
    }
    Ok(whole || partial)
}

/// The quantities aggregated per point: the analysis means (eta_p, psi_1, G', G''), the
/// extension moments' trace and xz, the final energy and broken count, and each segment
/// analysis's scalars (`segment{K}_...`: a start-up's steady eta and overshoot, a step's
/// jump, Lodge-Meissner ratio and damping, LAOS's G'_1, G''_1, I3/I1, Q, S, T, a creep's
/// viscosity, a recovery's recoverable compliance).
fn metrics(summary: &Value) -> Vec<(String, f64)> {
    let a = &summary["analysis"];
    let f = &summary["final"];
    let num = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    let mut out: Vec<(String, f64)> = [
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
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    for seg in a["segments"].as_array().into_iter().flatten() {
        let s = &seg["analysis"];
        let keys: &[(&str, &Value)] = match s["kind"].as_str() {
            Some("start-up") => &[
                ("eta_steady", &s["eta_steady"]["mean"]),
                ("overshoot", &s["overshoot"]["ratio"]),
            ],
            Some("step relaxation") => &[
                ("jump_modulus", &s["jump_modulus"]),
                ("lodge_meissner", &s["lodge_meissner"]["mean"]),
                ("damping", &s["damping"]["mean"]),
            ],
            Some("LAOS") => &[
                ("g1_storage", &s["harmonics"][0]["storage"]["mean"]),
                ("g1_loss", &s["harmonics"][0]["loss"]["mean"]),
                (
                    "i3_over_i1",
                    &s["harmonics"][2]["relative_intensity"]["mean"],
                ),
                ("q", &s["q"]["mean"]),
                ("s", &s["s"]["mean"]),
                ("t", &s["t"]["mean"]),
            ],
            Some("creep") => &[("viscosity", &s["viscosity"]["mean"])],
            Some("recovery") => &[(
                "recoverable_compliance",
                &s["recoverable_compliance"]["mean"],
            )],
            _ => &[],
        };
        let k = seg["index"].as_u64().unwrap_or(0);
        out.extend(
            keys.iter()
                .map(|(name, v)| (format!("segment{k}_{name}"), num(v))),
        );
    }
    out
}

/// The aggregate of the completed runs of the plan (a summary of another case in a run's
/// directory is not one of them). In a zipped sweep the parameters move together, so the
/// plots have one curve per result (in a product, one curve per value of the other
/// parameters).
pub fn aggregate(plan: &Plan) -> Result<()> {
    let (out, pts, replicas, source, zipped) = (
        plan.out.as_path(),
        plan.points.as_slice(),
        plan.replicas,
        plan.source.as_str(),
        plan.zipped,
    );
    let mut rows = Vec::new();
    let mut names: Vec<String> = Vec::new();
    for p in pts {
        let mut per: Vec<Vec<f64>> = Vec::new();
        let mut single_se: Vec<f64> = Vec::new();
        let mut done = 0;
        for run in plan.runs.iter().filter(|r| r.point == p.index) {
            let Some(v) = read_json(&run.dir.join("summary.json")) else {
                continue;
            };
            if v["status"] != "completed" || v["case_hash"] != run.hash.as_str() {
                continue;
            }
            let m = metrics(&v);
            names = m.iter().map(|x| x.0.clone()).collect();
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
    selm_io::atomic::write_atomic(&out.join("sweep.csv"), csv.as_bytes())?;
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
    selm_io::summary::write_summary_as(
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
