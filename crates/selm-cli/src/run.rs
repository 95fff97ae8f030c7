//! `selm run`: reads (or embeds) a case, builds the simulation, steps it with a progress bar
//! and writes thermo.csv, trajectory.xyz and summary.json. A run that stops on an error
//! (FENE bond past r0, non-finite state) keeps what it wrote and says why in summary.json.

use crate::analysis::Analysis;
use crate::case;
use crate::checkpoint::{self, Checkpoint};
use crate::output::{self, EventLog, SpectrumLog, StressLog, Thermo, Trajectory};
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use selm_core::Simulation;
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

/// The embedded default case (examples/dimers.toml).
pub const DEFAULT_CASE: &str = include_str!("../../../examples/dimers.toml");

fn read_case(path: Option<&Path>) -> Result<(String, String)> {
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

/// R replicas of a case, then the pointwise replica average of the stress response:
/// replicas.csv (time, strain, shear rate, sigma_13 and eta_p = sigma_13 / rate with their
/// standard errors over replicas) and replicas.json (each replica's analysis, and the mean
/// and error over replicas of its eta_p, Psi_1, G', G'').
pub fn run_replicas(
    path: Option<&Path>,
    out: &Path,
    set: &[String],
    seed: Option<u64>,
    replicas: u64,
) -> Result<ExitCode> {
    let (text, source) = read_case(path)?;
    let case = case::parse(&text, set).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    if case.output.stress_every <= 0 {
        anyhow::bail!(
            "{source}: --replicas averages the stress response: set output.stress_every > 0"
        );
    }
    let streams = selm_core::noise::Streams::new(seed.unwrap_or(case.seed));
    output::prepare_dir(out)?;
    let mut series: Vec<Vec<[f64; 4]>> = Vec::new();
    let mut analyses = Vec::new();
    let mut code = ExitCode::SUCCESS;
    for k in 0..replicas {
        let dir = out.join(format!("replica-{k}"));
        let s = streams.replica_seed(k);
        eprintln!("replica {k} of {replicas} (seed {s}) -> {}", dir.display());
        if run(path, &dir, set, Some(s))? != ExitCode::SUCCESS {
            code = ExitCode::FAILURE;
            eprintln!("replica {k} stopped early; it enters the average up to where it stopped");
        }
        series.push(read_stress_total_xz(&dir.join("stress.csv"))?);
        let sum: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json"))?)?;
        analyses.push(sum["analysis"].clone());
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

/// (time, strain, shear_rate, total_xz) of each record of a stress.csv.
fn read_stress_total_xz(path: &Path) -> Result<Vec<[f64; 4]>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let idx = |name: &str| {
        head.iter()
            .position(|h| *h == name)
            .with_context(|| format!("{}: no column {name}", path.display()))
    };
    let cols = [
        idx("time")?,
        idx("strain")?,
        idx("shear_rate")?,
        idx("total_xz")?,
    ];
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let mut v = [0.0; 4];
            for (k, &c) in cols.iter().enumerate() {
                v[k] = f
                    .get(c)
                    .and_then(|x| x.parse().ok())
                    .with_context(|| format!("{}: bad record {l}", path.display()))?;
            }
            Ok(v)
        })
        .collect()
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
}

pub fn run(path: Option<&Path>, out: &Path, set: &[String], seed: Option<u64>) -> Result<ExitCode> {
    run_with(path, out, set, seed, RunControl::default())
}

/// The output files and the checkpoint's view of them.
struct Outputs {
    thermo: Thermo,
    traj: Trajectory,
    stress: Option<StressLog>,
    spectrum: Option<SpectrumLog>,
    events: EventLog,
}

impl Outputs {
    fn offsets(&mut self) -> Result<std::collections::BTreeMap<String, u64>> {
        let mut m = std::collections::BTreeMap::new();
        m.insert("thermo.csv".to_string(), self.thermo.bytes_written()?);
        m.insert("trajectory.xyz".to_string(), self.traj.bytes_written()?);
        m.insert("events.csv".to_string(), self.events.bytes_written()?);
        if let Some(s) = self.stress.as_mut() {
            m.insert("stress.csv".to_string(), s.bytes_written()?);
        }
        if let Some(s) = self.spectrum.as_mut() {
            m.insert("spectrum.csv".to_string(), s.bytes_written()?);
        }
        Ok(m)
    }
}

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
    if !control.quiet {
        for w in &built.warnings {
            eprintln!("warning: {w}");
        }
    }
    output::prepare_dir(out)?;
    let hash = checkpoint::case_hash(&case)?;
    let steps = built.steps;
    let (thermo_every, traj_every) = (built.thermo_every, built.trajectory_every);
    let (stress_every, checkpoint_every) = (built.stress_every, built.checkpoint_every);
    let (velocity_every, spectrum_every) = (built.velocity_every, built.spectrum_every);
    let snapshot_every = built.snapshot_every;
    let triangles = built.triangles.clone();
    let mut analysis = built
        .analysis_transient
        .map(|t| Analysis::new(built.params.shear, t));
    let species = built.species.clone();
    let m = built.positions.len();
    let mut sim = Simulation::new(selm_core::System::new(
        built.params,
        built.positions,
        built.terms,
    ))
    .map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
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
        if let (Some(a), Some(samples)) = (analysis.as_mut(), ck.analysis.clone()) {
            a.restore(samples);
        }
        Some(ck)
    } else {
        None
    };
    let at = |name: &str| {
        resumed
            .as_ref()
            .map(|c| c.offsets.get(name).copied().unwrap_or(0))
    };
    let mut outs = Outputs {
        thermo: Thermo::create(out, at("thermo.csv"))?,
        traj: Trajectory::create(out, at("trajectory.xyz"))?,
        stress: if stress_every > 0 {
            Some(StressLog::create(out, &sim, at("stress.csv"))?)
        } else {
            None
        },
        spectrum: if spectrum_every > 0 {
            Some(SpectrumLog::create(out, at("spectrum.csv"))?)
        } else {
            None
        },
        events: EventLog::create(out, at("events.csv"))?,
    };
    let first = sim.step_count();
    let echo = serde_json::to_value(&case)?;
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
    let write_records =
        |sim: &mut Simulation, outs: &mut Outputs, analysis: &mut Option<Analysis>| -> Result<()> {
            let s = sim.step_count();
            let due = |every: u64| every > 0 && (s.is_multiple_of(every) || s == steps);
            outs.events.write(&sim.take_events())?;
            // one pass for the observables of this step, if a record needs them
            let obs = (due(thermo_every) || (outs.stress.is_some() && due(stress_every)))
                .then(|| sim.observables());
            if let (true, Some(o)) = (due(thermo_every), &obs) {
                outs.thermo.write(o)?;
            }
            if due(traj_every) {
                outs.traj.write(sim, &species)?;
            }
            if due(velocity_every) {
                output::write_velocity_vti(out, sim)?;
            }
            if due(snapshot_every) {
                output::write_particles_vtp(out, sim, &species, &triangles)?;
            }
            if let (Some(sp), true) = (outs.spectrum.as_mut(), due(spectrum_every)) {
                sp.write(sim)?;
            }
            if let (Some(log), true, Some(o)) = (outs.stress.as_mut(), due(stress_every), &obs) {
                // only on these steps: the stress is an O(tuples) pass of its own
                let st = sim.stress().map_err(|e| anyhow::anyhow!("{e}"))?;
                log.write(o, &st)?;
                if let Some(a) = analysis.as_mut() {
                    a.record(o, &st);
                }
            }
            Ok(())
        };
    if resumed.is_none() {
        write_records(&mut sim, &mut outs, &mut analysis)?;
    }
    let save = |sim: &Simulation, outs: &mut Outputs, analysis: &Option<Analysis>| -> Result<()> {
        Checkpoint {
            case_hash: hash.clone(),
            state: sim.state(),
            offsets: outs.offsets()?,
            analysis: analysis.as_ref().map(|a| a.samples()),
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
        write_records(&mut sim, &mut outs, &mut analysis)?;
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
            save(&sim, &mut outs, &analysis)?;
        }
        if s % 16 == 0 {
            bar.set_position(s);
        }
    }
    bar.finish_and_clear();
    // breakings of a step that then failed are part of the record too
    outs.events.write(&sim.take_events())?;
    let interrupted = failure.is_none() && sim.step_count() < steps;
    for kind in selm_core::GuardKind::ALL {
        let (n, first) = (sim.warning_count(kind), selm_core::sim::WARNINGS_PER_KIND);
        if n > first && !control.quiet {
            eprintln!(
                "warning: {} more {} warnings after the first {first} (counted in summary.json)",
                n - first,
                kind.name()
            );
        }
    }
    if failure.is_none() {
        // the end of a completed or interrupted run is a checkpoint too (extend or resume)
        save(&sim, &mut outs, &analysis)?;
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
    let mut outputs = vec![
        "thermo.csv",
        "trajectory.xyz",
        "events.csv",
        "checkpoint.selm",
        "summary.json",
    ];
    if stress_every > 0 {
        outputs.insert(2, "stress.csv");
    }
    let status = if failure.is_some() {
        "stopped"
    } else if interrupted {
        "interrupted"
    } else {
        "completed"
    };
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
            "counts": selm_core::GuardKind::ALL
                .iter()
                .map(|k| (k.name().to_string(), serde_json::json!(sim.warning_count(*k))))
                .collect::<serde_json::Map<_, _>>(),
            "first": warnings.iter().map(|w| serde_json::json!({
                "step": w.step, "time": w.time, "kind": w.kind.name(), "message": w.message
            })).collect::<Vec<_>>(),
        },
        "analysis": analysis.as_ref().map(|a| a.results()),
        "outputs": outputs,
    });
    output::write_summary(out, &summary)?;
    match failure {
        Some(e) => {
            say(format!(
                "error: the run stopped: {e}\n  outputs up to step {done} are in {}",
                out.display()
            ));
            Ok(ExitCode::FAILURE)
        }
        None if interrupted => {
            say(format!(
                "interrupted after step {done} of {steps} (--stop-after); continue with \
                 --resume {}",
                out.display()
            ));
            Ok(ExitCode::SUCCESS)
        }
        None => {
            say(format!(
                "done: {done} steps in {wall:.1} s ({:.3} ms/step); outputs in {}",
                1e3 * wall / this_run.max(1) as f64,
                out.display()
            ));
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// The machine's name, for the record (Linux; "unknown" elsewhere).
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|s| s.trim().to_string())
        .or_else(|_| std::env::var("HOSTNAME"))
        .unwrap_or_else(|_| "unknown".into())
}
