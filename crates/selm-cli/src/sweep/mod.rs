//! `selm sweep CASE --out DIR [--replicas R] [--jobs J] [--quick]`: the `[sweep]` table of a
//! case gives parameter lists (every combination, or zipped lists); each point runs R
//! replicas with their own reproducible seeds, in `DIR/point-PPP/replica-K`. Runs go in
//! parallel, J at a time (longest first), each on its share of the threads, under one
//! progress display. A run already complete on disk (same case hash) is skipped and one
//! checkpointed part-way resumes, so an interrupted sweep goes on where it stopped. Results
//! are aggregated with error bars ([`collect`]).
//!
//! Beyond one machine ([docs/clusters.md]): `--shard K/N` (or a Slurm array's
//! `SLURM_ARRAY_TASK_*`) runs a deterministic share of the runs balanced by cost
//! ([`plan::shares`]); every run is claimed before it is written ([`claim`]), so tasks on a
//! shared filesystem need no other coordination, a dead task's run is taken over and
//! resumed, and the task that finishes the sweep's last run collects. `--collect`
//! aggregates whatever is complete, `--status` prints where every run stands, and `--mpi`
//! (cargo feature `mpi`) hands runs out from rank 0 as ranks become free.

pub mod claim;
pub mod collect;
#[cfg(feature = "mpi")]
mod mpi;
pub mod plan;
mod status;

use crate::run::{run_built, RunControl};
use anyhow::{bail, Result};
use claim::{Acquired, Beats, ClaimInfo, Holder};
use collect::{State, Tally};
use indicatif::{ProgressBar, ProgressStyle};
use plan::{Balance, Plan};
use selm_io::case;
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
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
    /// Run share K of N (1 <= K <= N) of the runs: N tasks given 1/N .. N/N run the sweep
    /// on a shared filesystem. Default in a Slurm array: from SLURM_ARRAY_TASK_*.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// How --shard shares the runs: balanced by expected cost (steps x mesh cells), or
    /// round-robin.
    #[arg(long, value_enum, default_value = "cost")]
    pub balance: Balance,
    /// Seconds without a heartbeat after which another task's claim on a run is taken over
    /// (a claim of a dead process on this host is taken over at once).
    #[arg(long, value_name = "SECONDS", default_value_t = 600.0)]
    pub stale_after: f64,
    /// Run the runs that failed before again (by default they are left as they ended).
    #[arg(long)]
    pub retry_failed: bool,
    /// Run nothing: aggregate whatever is complete and list the runs that are not; exits
    /// non-zero while any run is not complete, unless --partial.
    #[arg(long, conflicts_with_all = ["shard", "status", "mpi"])]
    pub collect: bool,
    /// With --collect: accept an aggregate of part of the runs.
    #[arg(long, requires = "collect")]
    pub partial: bool,
    /// Run nothing: print where every run stands (done, running where, failed, waiting)
    /// and the estimated time left.
    #[arg(long, conflicts_with_all = ["shard", "mpi"])]
    pub status: bool,
    /// Under mpirun: rank 0 hands runs out, longest first, as ranks become free, and
    /// aggregates (a selm built with the cargo feature "mpi").
    #[arg(long, conflicts_with = "shard")]
    pub mpi: bool,
}

/// A share of the runs: `index` (0-based) of `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// "K/N", K counted from 1.
    pub fn parse(text: &str) -> Result<Shard> {
        let fix = "give K/N with 1 <= K <= N, e.g. --shard 2/4";
        let Some((k, n)) = text.split_once('/') else {
            bail!("--shard {text}: not K/N; {fix}");
        };
        let (Ok(k), Ok(n)) = (k.trim().parse::<usize>(), n.trim().parse::<usize>()) else {
            bail!("--shard {text}: K and N must be whole numbers; {fix}");
        };
        if n == 0 || k == 0 || k > n {
            bail!("--shard {text}: K = {k}, N = {n}; {fix}");
        }
        Ok(Shard {
            index: k - 1,
            count: n,
        })
    }

    /// The share of a Slurm array task, from its environment: task (ID - MIN) / STEP of
    /// COUNT. None outside an array.
    pub fn from_slurm(var: impl Fn(&str) -> Option<String>) -> Result<Option<(Shard, String)>> {
        let (Some(id), Some(count)) = (var("SLURM_ARRAY_TASK_ID"), var("SLURM_ARRAY_TASK_COUNT"))
        else {
            return Ok(None);
        };
        let num = |name: &str, text: &str| -> Result<usize> {
            text.trim().parse().map_err(|_| {
                anyhow::anyhow!(
                    "{name}={text}: not a whole number; run under a Slurm array, or give --shard K/N"
                )
            })
        };
        let id = num("SLURM_ARRAY_TASK_ID", &id)?;
        let count = num("SLURM_ARRAY_TASK_COUNT", &count)?;
        let min = var("SLURM_ARRAY_TASK_MIN").map_or(Ok(0), |t| num("SLURM_ARRAY_TASK_MIN", &t))?;
        let step =
            var("SLURM_ARRAY_TASK_STEP").map_or(Ok(1), |t| num("SLURM_ARRAY_TASK_STEP", &t))?;
        let said = format!(
            "SLURM_ARRAY_TASK_ID={id}, SLURM_ARRAY_TASK_MIN={min}, SLURM_ARRAY_TASK_STEP={step}, SLURM_ARRAY_TASK_COUNT={count}"
        );
        if count == 0
            || step == 0
            || id < min
            || (id - min) % step != 0
            || (id - min) / step >= count
        {
            bail!("{said}: not a task of a {count}-task array; give --shard K/N instead");
        }
        Ok(Some((
            Shard {
                index: (id - min) / step,
                count,
            },
            said,
        )))
    }
}

/// How one run went, for the task that tried it.
pub enum Outcome {
    Done,
    /// Complete on disk before this task came to it.
    AlreadyDone,
    Failed(String),
    /// Another live task holds it.
    Held(ClaimInfo),
    /// This task's claim was taken over while it ran; it stopped without writing more.
    Lost(String),
}

/// What every task of a sweep runs a run with: the plan, who this task is, its claims.
pub struct Runner<'a> {
    pub plan: &'a Plan,
    pub me: Holder,
    pub stale_after: f64,
    pub retry_failed: bool,
    pub beats: Beats,
    /// Claims taken over from dead tasks, said at the end.
    pub notes: Mutex<Vec<String>>,
}

impl Runner<'_> {
    /// Claims run `i`, runs (or resumes) it in `pool` unless it is complete, failed or
    /// held, records a failure, and releases the claim.
    pub fn run_one(&self, i: usize, pool: &rayon::ThreadPool) -> Outcome {
        let run = &self.plan.runs[i];
        let finished = || {
            if collect::complete(&run.dir, &run.hash) {
                Some(Outcome::AlreadyDone)
            } else if self.retry_failed {
                None
            } else {
                collect::failure(&run.dir, &run.hash).map(Outcome::Failed)
            }
        };
        if let Some(o) = finished() {
            if matches!(o, Outcome::AlreadyDone) {
                claim::clear_complete(&run.dir);
            }
            return o;
        }
        let lease = match claim::acquire(&run.dir, &self.me, run.steps, self.stale_after) {
            Err(e) => return Outcome::Failed(format!("{e:#}")),
            Ok(Acquired::Held(info)) => return Outcome::Held(info),
            Ok(Acquired::Lease { lease, took_over }) => {
                if let Some(why) = took_over {
                    self.notes
                        .lock()
                        .expect("not poisoned")
                        .push(format!("{}: took over the claim of {why}", run.name()));
                }
                lease
            }
        };
        // another task may have finished it between the look and the claim
        if let Some(o) = finished() {
            lease.release();
            return o;
        }
        let _ = std::fs::remove_file(run.dir.join(collect::FAILED));
        let resume = collect::checkpoint_step(&run.dir, &run.hash).is_some();
        let built = run.built.lock().expect("not poisoned").take();
        let built = match built.map_or_else(|| case::build(&run.case), Ok) {
            Ok(b) => b,
            Err(e) => {
                lease.release();
                return Outcome::Failed(format!("{}: {e}", self.plan.source));
            }
        };
        self.beats.add(&lease);
        let control = RunControl {
            quiet: true,
            resume,
            watch: Some(lease.watch.clone()),
            stale_after: Some(self.stale_after),
            ..RunControl::default()
        };
        let res =
            pool.install(|| run_built(&run.case, built, &self.plan.source, &run.dir, control));
        self.beats.remove(&lease);
        let outcome = match res {
            Ok(done) if done.code == ExitCode::SUCCESS => Outcome::Done,
            Ok(_) => Outcome::Failed(format!(
                "stopped: {} (see {})",
                collect::read_json(&run.dir.join("summary.json"))
                    .and_then(|v| v["error"].as_str().map(str::to_string))
                    .unwrap_or_else(|| "?".into()),
                run.dir.join("summary.json").display()
            )),
            Err(e) if !lease.watch.holds() => return Outcome::Lost(format!("{e:#}")),
            Err(e) => Outcome::Failed(format!("{e:#}")),
        };
        if let Outcome::Failed(e) = &outcome {
            let record = json!({
                "case_hash": run.hash,
                "error": e,
                "by": self.me.label,
                "host": self.me.host,
                "time": claim::now(),
            });
            let _ = selm_io::summary::write_summary_as(&run.dir, collect::FAILED, &record);
        }
        lease.release();
        outcome
    }

    /// Runs `order` (indices into the plan), `jobs` at a time with `threads` each, under a
    /// progress bar, beating this task's claims meanwhile.
    pub fn run_all(
        &self,
        order: &[usize],
        jobs: usize,
        threads: usize,
        bar: &ProgressBar,
    ) -> Vec<(usize, Outcome)> {
        let next = AtomicUsize::new(0);
        let results = Mutex::new(Vec::new());
        let stop = AtomicBool::new(false);
        std::thread::scope(|scope| {
            scope.spawn(|| {
                self.beats
                    .keep(claim::beat_interval(self.stale_after), &stop)
            });
            let workers: Vec<_> = (0..jobs)
                .map(|_| {
                    scope.spawn(|| {
                        let pool =
                            match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
                                Ok(p) => p,
                                Err(e) => {
                                    let why = format!("a job's thread pool cannot start: {e}");
                                    results
                                        .lock()
                                        .expect("not poisoned")
                                        .push((usize::MAX, Outcome::Failed(why)));
                                    return;
                                }
                            };
                        while let Some(&i) = order.get(next.fetch_add(1, Ordering::SeqCst)) {
                            let o = self.run_one(i, &pool);
                            if !matches!(o, Outcome::AlreadyDone) {
                                bar.inc(1);
                            }
                            results.lock().expect("not poisoned").push((i, o));
                        }
                    })
                })
                .collect();
            for w in workers {
                let _ = w.join();
            }
            stop.store(true, Ordering::Relaxed);
        });
        let mut r = results.into_inner().expect("not poisoned");
        r.sort_by_key(|x| x.0);
        r
    }
}

pub fn run(a: &Args) -> Result<ExitCode> {
    if !(a.stale_after.is_finite() && a.stale_after > 0.0) {
        bail!(
            "--stale-after {}: give a positive number of seconds (default 600)",
            a.stale_after
        );
    }
    let mut label = "sweep".to_string();
    let shard = match &a.shard {
        Some(s) => Some(Shard::parse(s)?),
        None if a.collect || a.status || a.mpi => None,
        None => match Shard::from_slurm(|k| std::env::var(k).ok())? {
            Some((s, said)) => {
                eprintln!(
                    "selm sweep: shard {}/{} from {said} (give --shard to choose otherwise)",
                    s.index + 1,
                    s.count
                );
                Some(s)
            }
            None => None,
        },
    };
    if let Some(s) = shard {
        label = format!("shard {}/{}", s.index + 1, s.count);
        if a.force && s.count > 1 {
            bail!(
                "--force with --shard {}/{}: every shard would clear the others' runs; clear \
                 the directory once (one selm sweep --force, or rm -r) before starting the shards",
                s.index + 1,
                s.count
            );
        }
    }
    let plan = Plan::build(a)?;
    if a.status {
        status::print(&plan, &Holder::this_process(label), a.stale_after);
        return Ok(ExitCode::SUCCESS);
    }
    if a.collect {
        let ok = collect::collect(
            &plan,
            a.partial,
            &Holder::this_process(label),
            a.stale_after,
        )?;
        return Ok(if ok {
            ExitCode::SUCCESS
        } else {
            ExitCode::FAILURE
        });
    }
    if a.mpi {
        #[cfg(feature = "mpi")]
        return mpi::run(&plan, a);
        #[cfg(not(feature = "mpi"))]
        bail!(
            "--mpi: this selm was built without MPI; build it with `cargo build --release \
             --features mpi` (an MPI library and libclang are needed: docs/clusters.md), or \
             use --shard K/N"
        );
    }
    plan.record(a.force, a.stale_after)?;
    let mine: Vec<usize> = match shard {
        Some(s) => {
            let shares = plan.shares(s.count, a.balance);
            plan.longest_first()
                .into_iter()
                .filter(|&i| shares[i] == s.index)
                .collect()
        }
        None => plan.longest_first(),
    };
    // the systems of other shards' runs are not needed here
    let mut in_share = vec![false; plan.runs.len()];
    for &i in &mine {
        in_share[i] = true;
    }
    for (r, _) in plan.runs.iter().zip(&in_share).filter(|(_, &m)| !m) {
        {
            r.built.lock().expect("not poisoned").take();
        }
    }
    let cores = rayon::current_num_threads().max(1);
    if let Some(j) = a.jobs.filter(|&j| j > cores) {
        eprintln!(
            "warning: --jobs {j}: this machine runs {cores} thread(s) at once; using {cores}"
        );
    }
    let jobs = a
        .jobs
        .unwrap_or(cores)
        .clamp(1, mine.len().max(1))
        .min(cores);
    let threads = (cores / jobs).max(1);
    let skipped = mine
        .iter()
        .filter(|&&i| collect::complete(&plan.runs[i].dir, &plan.runs[i].hash))
        .count();
    let share = match shard {
        Some(s) => {
            let total: f64 = plan.runs.iter().map(|r| r.cost).sum();
            let here: f64 = mine.iter().map(|&i| plan.runs[i].cost).sum();
            format!(
                ", this shard ({}/{}) {} of them ({:.0} % of the cost)",
                s.index + 1,
                s.count,
                mine.len(),
                100.0 * here / total.max(f64::MIN_POSITIVE)
            )
        }
        None => String::new(),
    };
    eprintln!(
        "selm sweep: {} points x {} replicas = {} runs{share} ({skipped} already complete), {jobs} at a time, {threads} thread(s) each",
        plan.points.len(),
        plan.replicas,
        plan.runs.len()
    );
    let bar = ProgressBar::new(mine.len() as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} runs (ETA {eta})",
        )
        .expect("valid template"),
    );
    bar.set_position(skipped as u64);
    let runner = Runner {
        plan: &plan,
        me: Holder::this_process(label),
        stale_after: a.stale_after,
        retry_failed: a.retry_failed,
        beats: Beats::default(),
        notes: Mutex::new(Vec::new()),
    };
    let outcomes = runner.run_all(&mine, jobs, threads, &bar);
    bar.finish_and_clear();
    for n in runner.notes.lock().expect("not poisoned").iter() {
        eprintln!("selm sweep: {n}");
    }
    let ok = finish(&runner, &runner.me.label, &outcomes)?;
    Ok(if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// After a task's runs: says how they went, and collects if the whole sweep is finished
/// (this task ran its last run). True if every run of this task completed.
pub fn finish(runner: &Runner, who: &str, outcomes: &[(usize, Outcome)]) -> Result<bool> {
    let plan = runner.plan;
    let name = |i: usize| plan.runs.get(i).map_or("a job".into(), |r| r.name());
    let mut ok = true;
    for (i, o) in outcomes {
        match o {
            Outcome::Failed(e) => {
                ok = false;
                eprintln!("error: {}: {e}", name(*i));
            }
            Outcome::Lost(e) => {
                ok = false;
                eprintln!("error: {}: {e}", name(*i));
            }
            Outcome::Held(c) => eprintln!(
                "selm sweep: {}: running on {}, left to it",
                name(*i),
                c.who()
            ),
            Outcome::Done | Outcome::AlreadyDone => {}
        }
    }
    let count = |f: fn(&Outcome) -> bool| outcomes.iter().filter(|(_, o)| f(o)).count();
    eprintln!(
        "selm sweep: {who} ran {} runs ({} complete before, {} left to other tasks, {} failed)",
        count(|o| matches!(o, Outcome::Done | Outcome::Failed(_) | Outcome::Lost(_))),
        count(|o| matches!(o, Outcome::AlreadyDone)),
        count(|o| matches!(o, Outcome::Held(_))),
        count(|o| matches!(o, Outcome::Failed(_) | Outcome::Lost(_))),
    );
    let states: Vec<State> = plan
        .runs
        .iter()
        .map(|r| collect::state(r, &runner.me, runner.stale_after))
        .collect();
    let tally = Tally::of(&states);
    if states.iter().all(State::finished) {
        collect::aggregate(plan)?;
        eprintln!(
            "sweep done: {} runs; results in {} and {}",
            plan.runs.len(),
            plan.out.join("sweep.csv").display(),
            plan.out.join("sweep.json").display()
        );
    } else {
        eprintln!(
            "selm sweep: this task's runs are finished; the sweep's {} runs: {}. The task that \
             finishes the last run collects; selm sweep {} --out {} --status shows where each \
             stands, --collect aggregates",
            plan.runs.len(),
            tally.line(),
            plan.source,
            plan.out.display()
        );
    }
    Ok(ok)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An array --array=4-12:4 has tasks 4, 8, 12 (MIN 4, STEP 4, COUNT 3): shares 0, 1, 2.
    #[test]
    fn slurm_array_tasks_map_to_shares() {
        let env = |id: &'static str| {
            move |k: &str| match k {
                "SLURM_ARRAY_TASK_ID" => Some(id.to_string()),
                "SLURM_ARRAY_TASK_MIN" => Some("4".into()),
                "SLURM_ARRAY_TASK_STEP" => Some("4".into()),
                "SLURM_ARRAY_TASK_COUNT" => Some("3".into()),
                _ => None,
            }
        };
        for (id, index) in [("4", 0), ("8", 1), ("12", 2)] {
            let (s, said) = Shard::from_slurm(env(id)).unwrap().unwrap();
            assert_eq!(s, Shard { index, count: 3 });
            assert!(said.contains(&format!("SLURM_ARRAY_TASK_ID={id}")));
        }
        for id in ["6", "16", "0", "x"] {
            assert!(Shard::from_slurm(env(id)).is_err(), "{id}");
        }
        assert!(Shard::from_slurm(|_| None).unwrap().is_none());
        assert_eq!(Shard::parse("3/5").unwrap(), Shard { index: 2, count: 5 });
    }
}
