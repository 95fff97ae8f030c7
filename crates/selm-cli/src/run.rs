//! `selm run`: reads (or embeds) a case, builds the simulation, steps it with a progress bar
//! and writes thermo.csv, trajectory.xyz and summary.json. A run that stops on an error
//! (FENE bond past r0, non-finite state) keeps what it wrote and says why in summary.json.

use crate::analysis::Analysis;
use crate::case;
use crate::output::{self, EventLog, StressLog, Thermo, Trajectory};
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

pub fn run(path: Option<&Path>, out: &Path, set: &[String], seed: Option<u64>) -> Result<ExitCode> {
    let (text, source) = read_case(path)?;
    let mut case = case::parse(&text, set).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    if let Some(s) = seed {
        case.seed = s;
    }
    let built = case::build(&case).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    for w in &built.warnings {
        eprintln!("warning: {w}");
    }
    output::prepare_dir(out)?;
    let steps = built.steps;
    let (thermo_every, traj_every) = (built.thermo_every, built.trajectory_every);
    let stress_every = built.stress_every;
    let mut analysis = built
        .analysis_transient
        .map(|t| Analysis::new(built.params.shear, t));
    let species = built.species.clone();
    let m = built.positions.len();
    let mut sim = Simulation::new(built.params, built.positions, built.terms)
        .map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    let mut thermo = Thermo::create(out)?;
    let mut traj = Trajectory::create(out)?;
    let mut stress_log = if stress_every > 0 {
        Some(StressLog::create(out, &sim)?)
    } else {
        None
    };
    let mut events = EventLog::create(out)?;
    let echo = serde_json::to_value(&case)?;
    let started = Instant::now();
    let g = sim.params().grid;
    eprintln!(
        "selm {}: case '{}', {} particles, mesh {}x{}x{} (dx {} nm), {} steps of {} ns, {} threads",
        env!("CARGO_PKG_VERSION"),
        case.name,
        m,
        g.n[0],
        g.n[1],
        g.n[2],
        g.dx,
        steps,
        sim.params().dt,
        rayon::current_num_threads()
    );
    let bar = ProgressBar::new(steps);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} steps ({per_sec}, ETA {eta})",
        )
        .expect("valid template"),
    );
    let mut write_records = |sim: &mut Simulation,
                             thermo: &mut Thermo,
                             traj: &mut Trajectory,
                             stress_log: &mut Option<StressLog>|
     -> Result<()> {
        let s = sim.step_count();
        events.write(&sim.take_events())?;
        if thermo_every > 0 && (s.is_multiple_of(thermo_every) || s == steps) {
            thermo.write(&sim.observables())?;
        }
        if traj_every > 0 && (s.is_multiple_of(traj_every) || s == steps) {
            traj.write(sim, &species)?;
        }
        if let Some(log) = stress_log {
            if s.is_multiple_of(stress_every) || s == steps {
                // only on these steps: the stress is an O(tuples) pass of its own
                let st = sim.stress().map_err(|e| anyhow::anyhow!("{e}"))?;
                let o = sim.observables();
                log.write(&o, &st)?;
                if let Some(a) = analysis.as_mut() {
                    a.record(&o, &st);
                }
            }
        }
        Ok(())
    };
    write_records(&mut sim, &mut thermo, &mut traj, &mut stress_log)?;
    let mut failure = None;
    for _ in 0..steps {
        if let Err(e) = sim.step() {
            failure = Some(e);
            break;
        }
        write_records(&mut sim, &mut thermo, &mut traj, &mut stress_log)?;
        if sim.step_count() % 16 == 0 {
            bar.set_position(sim.step_count());
        }
    }
    bar.finish_and_clear();
    // breakings of a step that then failed are part of the record too
    events.write(&sim.take_events())?;
    let wall = started.elapsed().as_secs_f64();
    // a force error is found after the move that caused it: that state was never valid
    let done = match &failure {
        Some(selm_core::SimError::Force { .. }) => sim.step_count() - 1,
        _ => sim.step_count(),
    };
    let timers = sim.timers();
    let per_step = |d: std::time::Duration| {
        if done > 0 {
            d.as_secs_f64() / done as f64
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
    let mut outputs = vec!["thermo.csv", "trajectory.xyz", "events.csv", "summary.json"];
    if stress_every > 0 {
        outputs.insert(2, "stress.csv");
    }
    let summary = serde_json::json!({
        "selm_version": env!("CARGO_PKG_VERSION"),
        "units": selm_core::units::UNIT_SYSTEM,
        "status": if failure.is_some() { "stopped" } else { "completed" },
        "error": failure.as_ref().map(|e| e.to_string()),
        "case_source": source,
        "case": echo,
        "seed": case.seed,
        "threads": rayon::current_num_threads(),
        "particles": m,
        "steps_requested": steps,
        "steps_completed": done,
        "time": sim.time(),
        "shear": output::shear_json(&sim),
        "wall_seconds": wall,
        "seconds_per_step": if done > 0 { wall / done as f64 } else { 0.0 },
        "stage_seconds_per_step": breakdown,
        "final": if failure.is_none() { output::observables_json(&sim.observables()) } else { serde_json::Value::Null },
        "broken_tuples": sim.observables().broken,
        "analysis": analysis.as_ref().map(|a| a.results()),
        "outputs": outputs,
    });
    output::write_summary(out, &summary)?;
    match failure {
        Some(e) => {
            eprintln!(
                "error: the run stopped: {e}\n  outputs up to step {done} are in {}",
                out.display()
            );
            Ok(ExitCode::FAILURE)
        }
        None => {
            eprintln!(
                "done: {done} steps in {wall:.1} s ({:.3} ms/step); outputs in {}",
                1e3 * wall / done.max(1) as f64,
                out.display()
            );
            Ok(ExitCode::SUCCESS)
        }
    }
}
