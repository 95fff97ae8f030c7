//! `selm`: the command line of the SELM simulator. It owns case files, outputs, progress
//! display and the validation and benchmark front ends; the physics lives in `selm-core`.

use selm_cli::{bench, mobility, run, sweep, upgrade, validate};

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "selm",
    version,
    about = "Stochastic Eulerian-Lagrangian Method: fluctuating hydrodynamics coupled to elastic microstructures"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a case (the embedded default FENE-dimer suspension when no file is given).
    Run {
        /// Case file (TOML, see docs/case-file.md).
        case: Option<PathBuf>,
        /// Output directory (default: out).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a case key, e.g. --set integrator.steps=500 (repeatable).
        #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
        set: Vec<String>,
        /// Override the seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Print the embedded default case and exit.
        #[arg(long)]
        print_default: bool,
        /// Continue the run in DIR from its checkpoint (DIR/checkpoint.selm) with the same
        /// case; outputs written after the checkpoint are cut back and written again.
        #[arg(long, value_name = "DIR")]
        resume: Option<PathBuf>,
        /// Stop after this many steps of this invocation, with a checkpoint (resume later).
        #[arg(long, value_name = "STEPS")]
        stop_after: Option<u64>,
        /// Check and build the case, print the memory it needs and the time per step it
        /// would take here, and stop before the first step.
        #[arg(long)]
        dry_run: bool,
        /// Run R independent replicas (in DIR/replica-K, seeds derived from the case seed)
        /// and average the stress response over them (DIR/replicas.csv, DIR/replicas.json).
        #[arg(long, default_value_t = 1)]
        replicas: u64,
    },
    /// Run the [sweep] of a case: parameter lists x replicas, in parallel, resumable,
    /// aggregated into sweep.csv and sweep.json.
    Sweep(sweep::Args),
    /// The 3M x 3M mobility H for particles at given positions.
    Mobility(mobility::Args),
    /// Run the built-in physics checks and print a table; non-zero exit on failure.
    Validate {
        /// CI-sized checks (seconds) instead of the full ones (minutes).
        #[arg(long)]
        quick: bool,
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Time the step and its stages against the FFT floor.
    Bench(bench::Args),
    /// Write a version-1 case file as version 2 with the same meaning (the same numbers).
    Upgrade(upgrade::Args),
}

/// Runs `f` inside a thread pool of `threads` workers (all cores by default). Running the
/// whole command on a pool thread keeps each parallel loop of the step free of the
/// cross-thread hand-off that calls from outside the pool pay.
fn with_threads<T>(
    threads: Option<usize>,
    f: impl FnOnce() -> anyhow::Result<T> + Send,
) -> anyhow::Result<T>
where
    T: Send,
{
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        if t == 0 {
            anyhow::bail!("--threads 0: give at least 1 thread");
        }
        // more workers than the machine runs at once only slow the step (the results are
        // the same for any count): capped, and said
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let t = if t > cores {
            eprintln!(
                "warning: --threads {t}: this machine runs {cores} thread(s) at once; using {cores}"
            );
            cores
        } else {
            t
        };
        b = b.num_threads(t);
    }
    let pool = b
        .build()
        .map_err(|e| anyhow::anyhow!("cannot start the thread pool: {e}"))?;
    pool.install(f)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            case,
            out,
            set,
            seed,
            threads,
            print_default,
            replicas,
            resume,
            stop_after,
            dry_run,
        } => {
            if print_default {
                print!("{}", run::DEFAULT_CASE);
                return ExitCode::SUCCESS;
            }
            if dry_run {
                return finish(with_threads(threads, || {
                    run::dry_run(case.as_deref(), &set, seed)
                }));
            }
            if replicas > 1 && (resume.is_some() || stop_after.is_some()) {
                Err(anyhow::anyhow!(
                    "--replicas {replicas} cannot be combined with --resume or --stop-after: \
                     the replicas run in DIR/replica-K, each its own run; resume one with \
                     selm run CASE --seed SEED --resume DIR/replica-K (the seeds are in \
                     DIR/replicas.json), or run the replicas as a sweep (selm sweep), which \
                     resumes by itself"
                ))
            } else if let (Some(r), Some(o)) = (&resume, &out) {
                Err(anyhow::anyhow!(
                    "--resume {} and --out {}: a resumed run continues in its own directory; \
                     give only --resume",
                    r.display(),
                    o.display()
                ))
            } else if replicas > 1 {
                let out = out.unwrap_or_else(|| PathBuf::from("out"));
                with_threads(threads, || {
                    run::run_replicas(case.as_deref(), &out, &set, seed, replicas)
                })
            } else if replicas == 0 {
                Err(anyhow::anyhow!("--replicas 0: give at least 1"))
            } else {
                let control = run::RunControl {
                    resume: resume.is_some(),
                    stop_after,
                    ..run::RunControl::default()
                };
                let dir = resume.or(out).unwrap_or_else(|| PathBuf::from("out"));
                with_threads(threads, || {
                    run::run_with(case.as_deref(), &dir, &set, seed, control)
                })
            }
        }
        Command::Mobility(args) => mobility::run(&args),
        Command::Sweep(args) => sweep::run(&args),
        Command::Validate { quick, threads } => with_threads(threads, || validate::run(quick)),
        Command::Bench(args) => with_threads(args.threads, || bench::run(&args)),
        Command::Upgrade(args) => upgrade::run(&args),
    };
    finish(result)
}

fn finish(result: anyhow::Result<ExitCode>) -> ExitCode {
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
