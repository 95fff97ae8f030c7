//! `selm run`: reads (or embeds) a case, builds the system, binds the simulation and steps
//! it with a progress bar; the records, analysis and checkpoints are selm-io's `Recorder`
//! (the one the Python package uses), summary.json its `summary`. A run that stops on an
//! error (FENE bond past r0, non-finite state) keeps what it wrote and says why in
//! summary.json. Beside it: `--replicas` ([`replicas`]), `--dry-run` ([`dry_run`]) and the
//! [`Watch`] a sweep's claim stops a run with.

mod dry_run;
mod replicas;
mod rheometer;
mod watch;

pub use dry_run::{dry_run, expected_step_seconds};
pub use replicas::run_replicas;
pub use watch::Watch;

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use selm_core::{GuardKind, Simulation};
use selm_io::case::{self, case_dir, Built, Case};
use selm_io::checkpoint::{self, Checkpoint};
use selm_io::record::{Recorder, Recording};
use selm_io::summary::{self, RunReport};
use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Instant;

/// The embedded default case (examples/dimers.toml).
pub const DEFAULT_CASE: &str = include_str!("../../../../examples/dimers.toml");

/// The text of a case file (or of the embedded default) and how to name it.
pub fn read_case(path: Option<&Path>) -> Result<(String, String)> {
    Ok(match path {
        Some(p) => (
            case::read_text(p).map_err(|e| anyhow::anyhow!("case file {e}"))?,
            p.display().to_string(),
        ),
        None => (
            DEFAULT_CASE.to_string(),
            "(embedded default: examples/dimers.toml)".to_string(),
        ),
    })
}

/// How a run is started.
#[derive(Clone, Debug, Default)]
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
    /// Publish the step here, and stop without writing more when it no longer holds.
    pub watch: Option<Arc<Watch>>,
    /// The stale time for temporaries whose writer cannot be looked up (another host):
    /// the sweep's `--stale-after`; [`selm_io::atomic::STALE_AFTER`] when `None`.
    pub stale_after: Option<f64>,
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
    let mut case =
        case::parse_at(&text, set, case_dir(path)).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    if let Some(s) = seed {
        case.seed = s;
    }
    let built = case::build(&case).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    Ok(run_built(&case, built, &source, out, control)?.code)
}

/// Why a run stopped before its last step.
#[derive(Debug)]
enum Stop {
    /// The simulation refused to go on (a broken bond, a runaway, a non-finite value).
    Sim(selm_core::SimError),
    /// An output could not be written (a full disk, a failing device).
    Output(String),
}

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Stop::Sim(e) => write!(f, "{e}"),
            Stop::Output(m) => write!(f, "{m}"),
        }
    }
}

impl Stop {
    /// From a record step's error: the simulation's own, or a failed write.
    fn from_record(e: anyhow::Error) -> Self {
        match e.downcast::<selm_core::SimError>() {
            Ok(s) => Stop::Sim(s),
            Err(e) => Stop::Output(format!(
                "{e:#}; the outputs up to the last checkpoint are intact: free the space or \
                 fix the device, then continue with --resume"
            )),
        }
    }
}

/// Removes what writers killed mid-write left in `dir` (their temporaries; see
/// [`selm_io::atomic`]), saying so unless `quiet`: a resumed run's directory then holds what
/// an uninterrupted run's does, file for file.
pub fn remove_abandoned_temporaries(dir: &Path, stale_after: f64, quiet: bool) {
    for (path, why) in selm_io::atomic::remove_abandoned_temporaries(dir, stale_after) {
        if !quiet {
            eprintln!(
                "note: removed {}, the temporary of a writer that is gone ({why})",
                path.display()
            );
        }
    }
}

/// Runs a built case in `out` (or continues it, with `control.resume`): the simulation
/// bound, the outputs opened on a [`Recorder`], the step loop with its progress bar, the
/// claim watch and the guards' warnings, a checkpoint at the end, summary.json.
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
    selm_io::output::prepare_dir(out)?;
    remove_abandoned_temporaries(
        out,
        control.stale_after.unwrap_or(selm_io::atomic::STALE_AFTER),
        control.quiet,
    );
    let hash = case.hash().map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    let Built {
        system,
        steps,
        checkpoint_every,
        output: every,
        analysis,
        ..
    } = built;
    let mut sim = Simulation::new(system).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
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
        Some(ck)
    } else {
        None
    };
    let first = sim.step_count();
    let last = match control.stop_after {
        Some(k) => steps.min(first.saturating_add(k)),
        None => steps,
    };
    let recording = Recording {
        steps,
        checkpoint_every,
        every,
        analysis,
        keep_stress: control.keep_stress,
    };
    let mut recorder =
        Recorder::open(out, hash.clone(), &recording, &sim, resumed.as_ref())?.ending_at(last);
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
        sim.positions().len(),
        g.n[0],
        g.n[1],
        g.n[2],
        g.dx,
        steps,
        sim.params().dt,
        rayon::current_num_threads(),
        if resumed.is_some() { format!(", resumed at step {first}") } else { String::new() }
    ));
    let bar = progress_bar(control.quiet, steps, first);
    let mut failure = recorder.first_record(&mut sim).err().map(Stop::from_record);
    let mut warnings: Vec<selm_core::GuardWarning> = Vec::new();
    while failure.is_none() && sim.step_count() < last {
        if let Some(w) = &control.watch {
            w.step.store(sim.step_count(), Ordering::Relaxed);
            if !w.holds() {
                anyhow::bail!(
                    "{}: this task's claim on the run was lost (taken over, or not confirmed \
                     for {:.0} s); it stopped at step {} and wrote nothing more",
                    out.display(),
                    w.grace.as_secs_f64(),
                    sim.step_count()
                );
            }
        }
        if let Err(e) = sim.step() {
            failure = Some(Stop::Sim(e));
            break;
        }
        if let Err(e) = recorder.record(&mut sim) {
            failure = Some(Stop::from_record(e));
            break;
        }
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
        if sim.step_count() % 16 == 0 {
            bar.set_position(sim.step_count());
        }
    }
    bar.finish_and_clear();
    // breakings of a step that then failed are part of the record too
    if !matches!(failure, Some(Stop::Output(_))) {
        if let Err(e) = recorder.record_events(&mut sim) {
            failure = Some(Stop::from_record(e));
        }
    }
    // the last state's observables go into summary.json: they must be finite too
    let last_observables = match sim.finite_observables() {
        Ok(o) => Some(o),
        Err(e) => {
            failure.get_or_insert(Stop::Sim(e));
            None
        }
    };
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
        if let Err(e) = recorder.checkpoint(&sim) {
            failure = Some(Stop::from_record(e));
        }
    }
    let wall = started.elapsed().as_secs_f64();
    // a force error, or a non-finite value, is found after the move that caused it: that
    // state was never valid (and was not written)
    let done = match &failure {
        Some(Stop::Sim(
            selm_core::SimError::Force { .. } | selm_core::SimError::NonFiniteOutput { .. },
        )) => sim.step_count().saturating_sub(1),
        _ => sim.step_count(),
    };
    let this_run = done.saturating_sub(first);
    let mut outputs = recorder.files();
    let results = recorder.analysis().map(|a| a.results());
    if let (Some(a), Some(r)) = (recorder.analysis(), &results) {
        // the rheometer's plots and LAOS tables; a figure that cannot be drawn costs only itself
        match rheometer::write(out, &sim, a, r) {
            Ok(files) => outputs.extend(files),
            Err(e) => say(format!(
                "warning: the segment plots were not written: {e:#}"
            )),
        }
    }
    outputs.extend([checkpoint::FILE.to_string(), "summary.json".to_string()]);
    let analysis = results
        .as_ref()
        .map_or(serde_json::Value::Null, summary::analysis_json);
    let report = RunReport {
        case,
        source,
        hash: &hash,
        status: match (&failure, interrupted) {
            (Some(_), _) => "stopped",
            (None, true) => "interrupted",
            (None, false) => "completed",
        },
        error: failure.as_ref().map(|e| e.to_string()),
        steps_requested: steps,
        steps_completed: done,
        resumed_from_step: resumed.as_ref().map(|c| c.state.step),
        this_run,
        wall_seconds: wall,
        last: last_observables.as_ref().filter(|_| failure.is_none()),
        warnings: &warnings,
        analysis: analysis.clone(),
        outputs,
    };
    let written = summary::run_summary(&report, &sim).and_then(|v| summary::write_summary(out, &v));
    if let Err(e) = written {
        say(format!("error: {e:#}"));
        failure.get_or_insert(Stop::Output(format!("{e:#}")));
    }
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
        stress: recorder.into_stress_series(),
        analysis,
    })
}

/// The progress bar of a run of `steps` from step `first` (hidden when quiet).
fn progress_bar(quiet: bool, steps: u64, first: u64) -> ProgressBar {
    let bar = if quiet {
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
    bar
}

#[cfg(test)]
mod tests {
    use super::*;
    use selm_core::forces::{BondStats, Force, ForceError};
    use selm_core::{Cell, Vec3};

    /// A term whose bond statistics turn non-finite once particle 0 has moved past x1 = 22:
    /// the observables thermo.csv would write are not finite then.
    struct Drifting;
    impl Force for Drifting {
        fn name(&self) -> &str {
            "drifting"
        }
        fn accumulate(&self, _: &[Vec3], _: &Cell, f: &mut [Vec3]) -> Result<f64, ForceError> {
            f[0][0] += 1.0e7;
            f[1][0] -= 1.0e7;
            Ok(0.0)
        }
        fn bond_stats(&self, x: &[Vec3], _: &Cell) -> Option<BondStats> {
            let v = if x[0][0] > 22.0 { f64::NAN } else { 1.0 };
            Some(BondStats {
                count: 1,
                mean_length_sq: v,
                max_ratio: v,
                extension_sum: [[v; 3]; 3],
            })
        }
    }

    /// A non-finite value in an output stops the run with status "stopped", the quantity
    /// and the step named; thermo.csv holds the records up to the last finite step and no
    /// non-finite number.
    #[test]
    fn a_non_finite_output_stops_the_run_and_keeps_the_finite_records() {
        let text = r#"
version = 1
[mesh]
cells = [8, 8, 8]
spacing = 5.0
[fluid]
fluctuations = false
[integrator]
dt = 1.0
steps = 400
[[particles]]
builder = "explicit"
positions = [[20.0, 20.0, 20.0], [5.0, 5.0, 5.0]]
[output]
thermo_every = 1
trajectory_every = 0
"#;
        let case = case::parse(text, &[]).unwrap();
        let mut built = case::build(&case).unwrap();
        built.system.terms.push(Box::new(Drifting));
        let dir = std::env::temp_dir().join(format!("selm-nonfinite-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let control = RunControl {
            quiet: true,
            ..RunControl::default()
        };
        let done = run_built(&case, built, "(test)", &dir, control).unwrap();
        assert_eq!(done.code, ExitCode::FAILURE);
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(s["status"], "stopped");
        let err = s["error"].as_str().unwrap();
        assert!(
            err.contains("is not finite") && err.contains("step"),
            "{err}"
        );
        let thermo = std::fs::read_to_string(dir.join("thermo.csv")).unwrap();
        assert!(
            !thermo.contains("NaN") && !thermo.contains("inf"),
            "{thermo}"
        );
        let records = thermo.lines().count() - 1;
        let stop = s["steps_completed"].as_u64().unwrap();
        assert!(stop > 0 && stop < 400, "{s}");
        assert_eq!(records as u64, stop + 1, "records 0..=stop");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
