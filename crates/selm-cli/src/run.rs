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
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The embedded default case (examples/dimers.toml).
pub const DEFAULT_CASE: &str = include_str!("../../../examples/dimers.toml");

/// The text of a case file (or of the embedded default) and how to name it.
/// The directory a case's structure files are relative to: the case file's (the working
/// directory for the embedded default).
pub fn case_dir(path: Option<&Path>) -> &Path {
    path.and_then(|p| p.parent())
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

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

/// Shared between a run and whoever oversees it (a sweep's claim on the run, see
/// `sweep::claim`): the run publishes its step, and stops at the next step boundary,
/// writing nothing more, once the watch is lost or has gone unconfirmed for its grace
/// time (the overseer can no longer vouch that the run is still this process's to write).
#[derive(Debug)]
pub struct Watch {
    pub step: AtomicU64,
    lost: AtomicBool,
    born: Instant,
    /// Milliseconds after `born` of the last confirmation.
    confirmed: AtomicU64,
    grace: Duration,
}

impl Watch {
    pub fn new(grace: Duration) -> Watch {
        Watch {
            step: AtomicU64::new(0),
            lost: AtomicBool::new(false),
            born: Instant::now(),
            confirmed: AtomicU64::new(0),
            grace,
        }
    }

    pub fn confirm(&self) {
        let ms = self.born.elapsed().as_millis() as u64;
        self.confirmed.store(ms, Ordering::Relaxed);
    }

    pub fn lose(&self) {
        self.lost.store(true, Ordering::Relaxed);
    }

    pub fn is_lost(&self) -> bool {
        self.lost.load(Ordering::Relaxed)
    }

    /// Whether the run may go on writing.
    pub fn holds(&self) -> bool {
        let since = (self.born.elapsed().as_millis() as u64)
            .saturating_sub(self.confirmed.load(Ordering::Relaxed));
        !self.is_lost() && Duration::from_millis(since) < self.grace
    }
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

/// `selm run --dry-run`: the case checked and built as a run would (every error a run
/// would meet before its first step), then what it would take: the memory, by part, against
/// what this process may use, and the time per step expected on this machine (a model of
/// the step scaled from transforms of a 24^3 mesh timed here; `selm bench` measures it).
pub fn dry_run(path: Option<&Path>, set: &[String], seed: Option<u64>) -> Result<ExitCode> {
    let (text, source) = read_case(path)?;
    let mut case =
        case::parse_at(&text, set, case_dir(path)).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    if let Some(s) = seed {
        case.seed = s;
    }
    let threads = rayon::current_num_threads();
    let model = case.model().map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    let outputs = case::outputs_memory(
        &model,
        &case::build(&case)
            .map_err(|e| anyhow::anyhow!("{source}: {e}"))?
            .output,
    )
    .map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    let need = model
        .memory_estimate(threads)
        .map_err(|e| anyhow::anyhow!("{source}: {e}"))?
        .with_outputs(outputs);
    let budget = crate::host::memory_budget(threads);
    let particles = model
        .planned_particles()
        .map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    let g = selm_core::Grid::new(
        [
            case.mesh.cells[0] as usize,
            case.mesh.cells[1] as usize,
            case.mesh.cells[2] as usize,
        ],
        case.mesh.spacing,
    );
    let per_step = expected_step_seconds(g, model.integrator.regime, particles, threads);
    let steps = case.integrator.steps.max(0) as f64;
    println!(
        "{source}: case '{}', {particles} particles, mesh {}x{}x{}, {:?} regime, {} steps",
        case.name, g.n[0], g.n[1], g.n[2], model.integrator.regime, case.integrator.steps
    );
    println!("memory: about {}", need.describe());
    match &budget {
        Some(b) => println!(
            "this process may use {} ({})",
            selm_core::sim::memory::bytes(b.bytes),
            b.source
        ),
        None => println!("no memory limit found"),
    }
    println!(
        "time: about {:.3} ms per step on {threads} thread(s), {:.1} s for the run (a model \
         of the step over its FFT floor, timed here; selm bench measures the step)",
        1e3 * per_step,
        per_step * steps
    );
    Ok(ExitCode::SUCCESS)
}

/// The step time expected on this machine: six 3-D transforms of the case's mesh timed
/// here (of a 64^3 mesh scaled by N log N, for larger ones), times the step's measured overhead over its FFT
/// floor (1.3 in Regime II, 3.5 in Regime I: docs/performance.md), plus 0.4 us per
/// particle, over the threads' speed-up (about T^0.75, measured 1.6-1.7 on two).
pub fn expected_step_seconds(
    grid: selm_core::Grid,
    regime: selm_core::model::RegimeName,
    particles: u64,
    threads: usize,
) -> f64 {
    use rustfft::num_complex::Complex64;
    let small = if grid.len() <= 64 * 64 * 64 {
        grid
    } else {
        selm_core::Grid::new([64; 3], 1.0)
    };
    let fft = selm_core::mesh::Fft3::new(small);
    let mut real = vec![0.5; small.len()];
    let mut spec = vec![Complex64::new(0.0, 0.0); small.spectrum_len()];
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        for _ in 0..3 {
            fft.forward(&mut real, &mut spec);
            fft.inverse(&mut spec, &mut real);
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    let cost = |n: f64| n * n.log2().max(1.0);
    let floor = best * cost(grid.len() as f64) / cost(small.len() as f64);
    let overhead = match regime {
        selm_core::model::RegimeName::QuasiSteady => 1.3,
        selm_core::model::RegimeName::TimeDependent => 3.5,
    };
    // the transforms ran on this pool already: the particles' share scales alone
    floor * overhead + 0.4e-6 * particles as f64 / (threads as f64).powf(0.75)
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
    let base =
        case::parse_at(&text, set, case_dir(path)).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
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

/// Writes `out/checkpoint.selm`: the state, the writers' offsets and snapshot lists, the
/// analysis samples.
fn save_checkpoint(
    out: &Path,
    hash: &str,
    sim: &Simulation,
    writers: &mut [Box<dyn Writer>],
    uses: &StressUse,
) -> Result<()> {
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
        case_hash: hash.to_string(),
        state: sim.state(),
        offsets,
        snapshots: Some(snapshots),
        analysis: uses.analysis.as_ref().map(|a| a.samples()),
    }
    .write(out)
}

/// The outputs of a run for a front end that steps the simulation itself (the Python
/// package): the case's writers (the same files, bytes and checkpoints as `selm run`),
/// recorded after each step, with a checkpoint every `checkpoint.every` steps and when
/// asked. No summary.json and no `[analysis]`: those are `selm run`'s.
pub struct Recorder {
    out: std::path::PathBuf,
    hash: String,
    steps: u64,
    checkpoint_every: u64,
    writers: Vec<Box<dyn Writer>>,
    uses: StressUse,
}

impl Recorder {
    /// Opens the outputs in `out` for `sim`: new files with the records of the current step,
    /// or, from `resume` (the checkpoint `sim` was restored from), the files cut back to it.
    /// `steps`: the case's integrator.steps (records are due at the last step too).
    pub fn open(
        out: &Path,
        hash: String,
        steps: u64,
        checkpoint_every: u64,
        every: &case::Intervals,
        sim: &mut Simulation,
        resume: Option<&Checkpoint>,
    ) -> Result<Recorder> {
        output::prepare_dir(out)?;
        let resume = resume.map(Resume::from_checkpoint);
        let writers = output::writers(out, every, sim, resume.as_ref())?;
        let mut r = Recorder {
            out: out.to_path_buf(),
            hash,
            steps,
            checkpoint_every,
            writers,
            uses: StressUse {
                every: every.stress,
                analysis: None,
                series: None,
            },
        };
        if resume.is_none() {
            write_records(sim, &mut r.writers, &mut r.uses, steps)?;
        }
        Ok(r)
    }

    pub fn out(&self) -> &Path {
        &self.out
    }

    /// After a step: the records due, and the checkpoint when due.
    pub fn record(&mut self, sim: &mut Simulation) -> Result<()> {
        write_records(sim, &mut self.writers, &mut self.uses, self.steps)?;
        let s = sim.step_count();
        if self.checkpoint_every > 0 && s.is_multiple_of(self.checkpoint_every) {
            self.checkpoint(sim)?;
        }
        Ok(())
    }

    /// Writes the checkpoint now (the outputs are flushed record by record).
    pub fn checkpoint(&mut self, sim: &Simulation) -> Result<()> {
        save_checkpoint(&self.out, &self.hash, sim, &mut self.writers, &self.uses)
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
    // what is written must be finite: a non-finite value stops the run before its record
    let obs = if needs.observables {
        Some(sim.finite_observables()?)
    } else {
        None
    };
    // only on these steps: the stress is an O(tuples) pass of its own
    let stress = if needs.stress {
        Some(sim.finite_stress()?)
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
        w.write(&mut rec)
            .with_context(|| format!("step {s}: writing {}", w.files().join(", ")))?;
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
    let resume = resumed.as_ref().map(Resume::from_checkpoint);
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
    let mut failure: Option<Stop> = None;
    if resumed.is_none() {
        if let Err(e) = write_records(&mut sim, &mut writers, &mut uses, steps) {
            failure = Some(Stop::from_record(e));
        }
    }
    let save = |sim: &Simulation, writers: &mut [Box<dyn Writer>], uses: &StressUse| {
        save_checkpoint(out, &hash, sim, writers, uses)
    };
    let last = match control.stop_after {
        Some(k) => steps.min(first.saturating_add(k)),
        None => steps,
    };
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
        if let Err(e) = write_records(&mut sim, &mut writers, &mut uses, steps) {
            failure = Some(Stop::from_record(e));
            break;
        }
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
            if let Err(e) = save(&sim, &mut writers, &uses) {
                failure = Some(Stop::from_record(e));
                break;
            }
        }
        if s % 16 == 0 {
            bar.set_position(s);
        }
    }
    bar.finish_and_clear();
    // breakings of a step that then failed are part of the record too
    let events = sim.take_events();
    if !events.is_empty() && !matches!(failure, Some(Stop::Output(_))) {
        let mut rec = Record {
            sim: &mut sim,
            observables: None,
            stress: None,
            events: &events,
        };
        for w in writers.iter_mut().filter(|w| w.needs().events) {
            if let Err(e) = w.write(&mut rec) {
                failure = Some(Stop::from_record(e));
            }
        }
    }
    // the last state's observables go into summary.json: they must be finite too
    let final_obs = match sim.finite_observables() {
        Ok(o) => Some(o),
        Err(e) => {
            if failure.is_none() {
                failure = Some(Stop::Sim(e));
            }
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
        if let Err(e) = save(&sim, &mut writers, &uses) {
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
        "drift": sim.params().drift.name(),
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
        "final": match (&failure, &final_obs) {
            (None, Some(o)) => output::observables_json(o),
            _ => serde_json::Value::Null,
        },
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
    if let Err(e) = output::write_summary(out, &summary) {
        say(format!("error: {e:#}"));
        if failure.is_none() {
            failure = Some(Stop::Output(format!("{e:#}")));
        }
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
        stress: uses.series.unwrap_or_default(),
        analysis,
    })
}

/// The machine's name, for the record (Linux; "unknown" elsewhere).
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|s| s.trim().to_string())
        .or_else(|_| std::env::var("HOSTNAME"))
        .unwrap_or_else(|_| "unknown".into())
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
