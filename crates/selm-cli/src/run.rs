//! `selm run`: reads (or embeds) a case, builds the system, binds the simulation and steps
//! it with a progress bar. Each step the loop asks the writers which are due, computes what
//! they need once (observables, stress) and hands it to them; checkpoints carry the writers'
//! offsets and snapshot lists. A run that stops on an error (FENE bond past r0, non-finite
//! state) keeps what it wrote and says why in summary.json. `--replicas R` runs R
//! replicas and averages their stress response from memory.

use crate::analysis::Analysis;
use crate::case::{self, Built, Case};
use crate::checkpoint::{self, Checkpoint};
use crate::output::{self, Needs, Record, Resume, Writer};
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use selm_core::stress::{voigt, Stress};
use selm_core::{GuardKind, Simulation};
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

/// The embedded default case (examples/dimers.toml).
pub const DEFAULT_CASE: &str = include_str!("../../../examples/dimers.toml");

/// The text of a case file (or of the embedded default) and how to name it.
pub fn read_case(path: Option<&Path>) -> Result<(String, String)> {
    Ok(match path {
        Some(p) => (
            std::fs::read_to_string(p)
                .with_context(|| format!("cannot read case file {}", p.display()))?,
            p.display().to_string(),
        ),
        None => (
            DEFAULT_CASE.to_string(),
            "(embedded default: examples/dimers.toml)".to_string(),
        ),
    })
}

/// How a run is started.
#[derive(Clone, Copy, Debug, Default)]
pub struct RunControl {
    /// Continue from `DIR/checkpoint.selm` instead of starting.
    pub resume: bool,
    /// Advance at most this many steps in this invocation, then write a checkpoint and
    /// stop (status "interrupted", resumable): for batch jobs with a time limit.
    pub stop_after: Option<u64>,
    /// No progress bar and no messages (runs inside a sweep).
    pub quiet: bool,
    /// Keep the total stress's time series in memory (what the replica average reads).
    pub keep_stress: bool,
}

/// What a finished invocation reports besides its files.
pub struct RunOutcome {
    pub code: ExitCode,
    /// (time, strain, shear rate, total sigma_xz) at every stress record, with
    /// [`RunControl::keep_stress`].
    pub stress: Vec<[f64; 4]>,
    /// summary.json's `analysis`.
    pub analysis: serde_json::Value,
}

pub fn run(path: Option<&Path>, out: &Path, set: &[String], seed: Option<u64>) -> Result<ExitCode> {
    run_with(path, out, set, seed, RunControl::default())
}

/// Reads, builds and runs a case file with `--set` overrides and an optional seed.
pub fn run_with(
    path: Option<&Path>,
    out: &Path,
    set: &[String],
    seed: Option<u64>,
    control: RunControl,
) -> Result<ExitCode> {
    let (text, source) = read_case(path)?;
    let mut case = case::parse(&text, set).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    if let Some(s) = seed {
        case.seed = s;
    }
    let built = case::build(&case).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    Ok(run_built(&case, built, &source, out, control)?.code)
}

/// R replicas of a case, then the pointwise replica average of the stress response:
/// replicas.csv (time, strain, shear rate, sigma_13 and eta_p = sigma_13 / rate with their
/// standard errors over replicas) and replicas.json (each replica's analysis, and the mean
/// and error over replicas of its eta_p, Psi_1, G', G''). The stress series come from each
/// replica's run in memory.
pub fn run_replicas(
    path: Option<&Path>,
    out: &Path,
    set: &[String],
    seed: Option<u64>,
    replicas: u64,
) -> Result<ExitCode> {
    let (text, source) = read_case(path)?;
    let base = case::parse(&text, set).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    if base.output.stress_every <= 0 {
        anyhow::bail!(
            "{source}: --replicas averages the stress response: set output.stress_every > 0"
        );
    }
    let streams = selm_core::noise::Streams::new(seed.unwrap_or(base.seed));
    output::prepare_dir(out)?;
    let mut series: Vec<Vec<[f64; 4]>> = Vec::new();
    let mut analyses = Vec::new();
    let mut code = ExitCode::SUCCESS;
    for k in 0..replicas {
        let dir = out.join(format!("replica-{k}"));
        let s = streams.replica_seed(k);
        eprintln!("replica {k} of {replicas} (seed {s}) -> {}", dir.display());
        let mut case = base.clone();
        case.seed = s;
        let built = case::build(&case).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
        let control = RunControl {
            keep_stress: true,
            ..RunControl::default()
        };
        let done = run_built(&case, built, &source, &dir, control)?;
        if done.code != ExitCode::SUCCESS {
            code = ExitCode::FAILURE;
            eprintln!("replica {k} stopped early; it enters the average up to where it stopped");
        }
        series.push(done.stress);
        analyses.push(done.analysis);
    }
    let len = series.iter().map(|v| v.len()).min().unwrap_or(0);
    let col = |c: usize| -> Vec<Vec<f64>> {
        series
            .iter()
            .map(|v| v[..len].iter().map(|x| x[c]).collect())
            .collect()
    };
    let s13 = selm_core::rheology::replica_mean(&col(3));
    let eta: Vec<Vec<f64>> = series
        .iter()
        .map(|v| {
            v[..len]
                .iter()
                .map(|x| if x[2] != 0.0 { x[3] / x[2] } else { f64::NAN })
                .collect()
        })
        .collect();
    let eta = selm_core::rheology::replica_mean(&eta);
    let mut csv = String::from(
        "time,strain,shear_rate,sigma_xz_mean,sigma_xz_se,eta_p_mean,eta_p_se,replicas\n",
    );
    for i in 0..len {
        let x = series[0][i];
        csv.push_str(&format!(
            "{:.10e},{:.15e},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{replicas}\n",
            x[0], x[1], x[2], s13[i].mean, s13[i].se, eta[i].mean, eta[i].se
        ));
    }
    output::write_atomic(&out.join("replicas.csv"), csv.as_bytes())?;
    // a result over replicas: its mean and error, the replicas being the sample
    let over = |key: &str| {
        let xs: Vec<Vec<f64>> = analyses
            .iter()
            .filter_map(|a| a[key]["mean"].as_f64())
            .map(|x| vec![x])
            .collect();
        if xs.len() < 2 {
            return serde_json::Value::Null;
        }
        let e = selm_core::rheology::replica_mean(&xs)[0];
        serde_json::json!({"mean": e.mean, "se": e.se, "replicas": xs.len()})
    };
    let json = serde_json::json!({
        "case_source": source,
        "replicas": replicas,
        "seeds": (0..replicas).map(|k| streams.replica_seed(k)).collect::<Vec<_>>(),
        "samples_in_common": len,
        "eta_p": over("eta_p"),
        "psi_1": over("psi_1"),
        "storage_modulus": over("storage_modulus"),
        "loss_modulus": over("loss_modulus"),
        "per_replica": analyses,
    });
    output::write_summary_as(out, "replicas.json", &json)?;
    eprintln!(
        "replica average of {replicas} runs ({len} stress samples each) in {}",
        out.join("replicas.csv").display()
    );
    Ok(code)
}

/// What consumes the stress besides its file: the `[analysis]` and the in-memory series.
struct StressUse {
    every: u64,
    analysis: Option<Analysis>,
    series: Option<Vec<[f64; 4]>>,
}

impl StressUse {
    fn due(&self, step: u64, steps: u64) -> bool {
        (self.analysis.is_some() || self.series.is_some())
            && self.every > 0
            && (step.is_multiple_of(self.every) || step == steps)
    }
    fn record(&mut self, o: &selm_core::Observables, s: &Stress) {
        if let Some(a) = self.analysis.as_mut() {
            a.record(o, s);
        }
        if let Some(v) = self.series.as_mut() {
            v.push([o.time, o.strain, o.shear_rate, voigt(&s.total)[4]]);
        }
    }
}

/// One record step: the due writers get what they need, computed once.
fn write_records(
    sim: &mut Simulation,
    writers: &mut [Box<dyn Writer>],
    uses: &mut StressUse,
    steps: u64,
) -> Result<()> {
    let s = sim.step_count();
    let mut needs = Needs::default();
    for w in writers.iter().filter(|w| w.due(s, steps)) {
        let n = w.needs();
        needs.observables |= n.observables;
        needs.stress |= n.stress;
    }
    if uses.due(s, steps) {
        needs.observables = true;
        needs.stress = true;
    }
    let events = sim.take_events();
    let obs = needs.observables.then(|| sim.observables());
    // only on these steps: the stress is an O(tuples) pass of its own
    let stress = if needs.stress {
        Some(sim.stress().map_err(|e| anyhow::anyhow!("{e}"))?)
    } else {
        None
    };
    if let (true, Some(o), Some(st)) = (uses.due(s, steps), &obs, &stress) {
        uses.record(o, st);
    }
    let mut rec = Record {
        sim,
        observables: obs.as_ref(),
        stress: stress.as_ref(),
        events: &events,
    };
    for w in writers.iter_mut().filter(|w| w.due(s, steps)) {
        w.write(&mut rec)?;
    }
    Ok(())
}

/// Runs a built case in `out` (or continues it, with `control.resume`).
pub fn run_built(
    case: &Case,
    built: Built,
    source: &str,
    out: &Path,
    control: RunControl,
) -> Result<RunOutcome> {
    if !control.quiet {
        for w in &built.warnings {
            eprintln!("warning: {w}");
        }
    }
    output::prepare_dir(out)?;
    let hash = case.hash().map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    let Built {
        system,
        steps,
        checkpoint_every,
        output: every,
        analysis_transient,
        ..
    } = built;
    let m = system.particles.len();
    let mut sim = Simulation::new(system).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    let mut uses = StressUse {
        every: every.stress,
        analysis: analysis_transient.map(|t| Analysis::new(sim.params().shear, t)),
        series: control.keep_stress.then(Vec::new),
    };
    let resumed = if control.resume {
        let ck = Checkpoint::read(out)?;
        if ck.case_hash != hash {
            anyhow::bail!(
                "{}: the checkpoint was written for another case (case hash {} here, {} in \
                 the checkpoint): resume with the same case file, --set overrides and seed \
                 (only integrator.steps may change)",
                out.join(checkpoint::FILE).display(),
                hash,
                ck.case_hash
            );
        }
        sim.restore(ck.state.clone())
            .map_err(|e| anyhow::anyhow!("{}: {e}", out.join(checkpoint::FILE).display()))?;
        if let (Some(a), Some(samples)) = (uses.analysis.as_mut(), ck.analysis.clone()) {
            a.restore(samples);
        }
        Some(ck)
    } else {
        None
    };
    let resume = resumed.as_ref().map(|c| Resume {
        offsets: c.offsets.clone(),
        listed: c.snapshots.is_some(),
        snapshots: c.snapshots.clone().unwrap_or_default(),
        step: c.state.step,
    });
    let mut writers = output::writers(out, &every, &sim, resume.as_ref())?;
    let first = sim.step_count();
    let echo = serde_json::to_value(case)?;
    let started = Instant::now();
    let g = sim.params().grid;
    let say = |msg: String| {
        if !control.quiet {
            eprintln!("{msg}");
        }
    };
    say(format!(
        "selm {}: case '{}', {} particles, mesh {}x{}x{} (dx {} nm), {} steps of {} ns, {} threads{}",
        env!("CARGO_PKG_VERSION"),
        case.name,
        m,
        g.n[0],
        g.n[1],
        g.n[2],
        g.dx,
        steps,
        sim.params().dt,
        rayon::current_num_threads(),
        if resumed.is_some() { format!(", resumed at step {first}") } else { String::new() }
    ));
    let bar = if control.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(steps)
    };
    bar.set_position(first.min(steps));
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} steps ({per_sec}, ETA {eta})",
        )
        .expect("valid template"),
    );
    if resumed.is_none() {
        write_records(&mut sim, &mut writers, &mut uses, steps)?;
    }
    let save =
        |sim: &Simulation, writers: &mut [Box<dyn Writer>], uses: &StressUse| -> Result<()> {
            let mut offsets = std::collections::BTreeMap::new();
            let mut snapshots = std::collections::BTreeMap::new();
            for w in writers.iter_mut() {
                if let Some((name, len)) = w.offset()? {
                    offsets.insert(name, len);
                }
                if let Some((name, list)) = w.snapshots() {
                    snapshots.insert(name, list);
                }
            }
            Checkpoint {
                case_hash: hash.clone(),
                state: sim.state(),
                offsets,
                snapshots: Some(snapshots),
                analysis: uses.analysis.as_ref().map(|a| a.samples()),
            }
            .write(out)
        };
    let last = match control.stop_after {
        Some(k) => steps.min(first.saturating_add(k)),
        None => steps,
    };
    let mut failure = None;
    let mut warnings: Vec<selm_core::GuardWarning> = Vec::new();
    while sim.step_count() < last {
        if let Err(e) = sim.step() {
            failure = Some(e);
            break;
        }
        write_records(&mut sim, &mut writers, &mut uses, steps)?;
        let s = sim.step_count();
        for w in sim.take_warnings() {
            // (println on a hidden bar would drop the line)
            if !control.quiet {
                bar.suspend(|| {
                    eprintln!(
                        "warning: step {} (t = {} ns): {}",
                        w.step, w.time, w.message
                    )
                });
            }
            warnings.push(w);
        }
        if checkpoint_every > 0 && s.is_multiple_of(checkpoint_every) && s < last {
            save(&sim, &mut writers, &uses)?;
        }
        if s % 16 == 0 {
            bar.set_position(s);
        }
    }
    bar.finish_and_clear();
    // breakings of a step that then failed are part of the record too
    let events = sim.take_events();
    if !events.is_empty() {
        let mut rec = Record {
            sim: &mut sim,
            observables: None,
            stress: None,
            events: &events,
        };
        for w in writers.iter_mut().filter(|w| w.needs().events) {
            w.write(&mut rec)?;
        }
    }
    let interrupted = failure.is_none() && sim.step_count() < steps;
    for kind in GuardKind::ALL {
        let (n, shown) = (sim.warning_count(kind), selm_core::sim::WARNINGS_PER_KIND);
        if n > shown && !control.quiet {
            eprintln!(
                "warning: {} more {} warnings after the first {shown} (counted in summary.json)",
                n - shown,
                kind.name()
            );
        }
    }
    if failure.is_none() {
        // the end of a completed or interrupted run is a checkpoint too (extend or resume)
        save(&sim, &mut writers, &uses)?;
    }
    let wall = started.elapsed().as_secs_f64();
    // a force error is found after the move that caused it: that state was never valid
    let done = match &failure {
        Some(selm_core::SimError::Force { .. }) => sim.step_count() - 1,
        _ => sim.step_count(),
    };
    let this_run = done.saturating_sub(first);
    let timers = sim.timers();
    let per_step = |d: std::time::Duration| {
        if this_run > 0 {
            d.as_secs_f64() / this_run as f64
        } else {
            0.0
        }
    };
    let breakdown: serde_json::Map<String, serde_json::Value> = selm_core::timers::Stage::ALL
        .iter()
        .map(|s| {
            (
                s.name().to_string(),
                serde_json::json!(per_step(timers.get(*s))),
            )
        })
        .collect();
    let mut outputs: Vec<String> = writers.iter().flat_map(|w| w.files()).collect();
    outputs.extend([checkpoint::FILE.to_string(), "summary.json".to_string()]);
    let status = if failure.is_some() {
        "stopped"
    } else if interrupted {
        "interrupted"
    } else {
        "completed"
    };
    let analysis = uses
        .analysis
        .as_ref()
        .map_or(serde_json::Value::Null, |a| a.results());
    let summary = serde_json::json!({
        "selm_version": env!("CARGO_PKG_VERSION"),
        "git_commit": env!("SELM_GIT_COMMIT"),
        "host": host_name(),
        "units": selm_core::units::UNIT_SYSTEM,
        "status": status,
        "error": failure.as_ref().map(|e| e.to_string()),
        "case_source": source,
        "case_hash": hash,
        "case": echo,
        "seed": case.seed,
        "regime": sim.params().regime.name(),
        "scheme": sim.scheme_name(),
        "kernel": sim.params().kernel.name(),
        "threads": rayon::current_num_threads(),
        "particles": m,
        "steps_requested": steps,
        "steps_completed": done,
        "resumed_from_step": resumed.as_ref().map(|c| c.state.step),
        "time": sim.time(),
        "shear": output::shear_json(&sim),
        "wall_seconds": wall,
        "seconds_per_step": if this_run > 0 { wall / this_run as f64 } else { 0.0 },
        "stage_seconds_per_step": breakdown,
        "final": if failure.is_none() { output::observables_json(&sim.observables()) } else { serde_json::Value::Null },
        "broken_tuples": sim.observables().broken,
        "guard_warnings": {
            "counts": GuardKind::ALL
                .iter()
                .map(|k| (k.name().to_string(), serde_json::json!(sim.warning_count(*k))))
                .collect::<serde_json::Map<_, _>>(),
            "first": warnings.iter().map(|w| serde_json::json!({
                "step": w.step, "time": w.time, "kind": w.kind.name(), "message": w.message
            })).collect::<Vec<_>>(),
        },
        "analysis": analysis,
        "outputs": outputs,
    });
    output::write_summary(out, &summary)?;
    let code = match &failure {
        Some(e) => {
            say(format!(
                "error: the run stopped: {e}\n  outputs up to step {done} are in {}",
                out.display()
            ));
            ExitCode::FAILURE
        }
        None if interrupted => {
            say(format!(
                "interrupted after step {done} of {steps} (--stop-after); continue with \
                 --resume {}",
                out.display()
            ));
            ExitCode::SUCCESS
        }
        None => {
            say(format!(
                "done: {done} steps in {wall:.1} s ({:.3} ms/step); outputs in {}",
                1e3 * wall / this_run.max(1) as f64,
                out.display()
            ));
            ExitCode::SUCCESS
        }
    };
    Ok(RunOutcome {
        code,
        stress: uses.series.unwrap_or_default(),
        analysis,
    })
}

/// The machine's name, for the record (Linux; "unknown" elsewhere).
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|s| s.trim().to_string())
        .or_else(|_| std::env::var("HOSTNAME"))
        .unwrap_or_else(|_| "unknown".into())
}
