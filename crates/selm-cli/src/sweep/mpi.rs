//! `mpirun -n R selm sweep CASE --out DIR --mpi` (cargo feature `mpi`, rsmpi): rank 0
//! records the plan and hands the runs out, longest first, to ranks 1..R as they become
//! free (dynamic scheduling: a rank asks, gets the next run, reports how it went and asks
//! again); rank 0 then collects. Each rank runs one run at a time on its share of its
//! node's cores (the cores it may use over the working ranks on its node). Runs are claimed
//! as in every other sweep, so an MPI job that dies is resumed by another MPI job, by
//! shards or by a plain `selm sweep`. Only the main thread of a rank calls MPI (the claim
//! heartbeat is a thread of its own that does not): MPI_THREAD_FUNNELED.

use super::claim::{self, Beats, Holder};
use super::plan::Plan;
use super::{collect, finish, Args, Outcome, Runner};
use anyhow::{anyhow, bail, Result};
use mpi::traits::*;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::Duration;

/// Worker to rank 0: [run index or -1, outcome code]; asks for the next run.
const READY: i32 = 1;
/// Rank 0 to a worker: the run index to do, or -1 when there is none left.
const ASSIGN: i32 = 2;

fn code(o: &Outcome) -> i64 {
    match o {
        Outcome::Done => 0,
        Outcome::AlreadyDone => 1,
        Outcome::Failed(_) => 2,
        Outcome::Held(_) => 3,
        Outcome::Lost(_) => 4,
    }
}

pub fn run(plan: &Plan, a: &Args) -> Result<ExitCode> {
    let (universe, _) = mpi::initialize_with_threading(mpi::Threading::Funneled)
        .ok_or_else(|| anyhow!("--mpi: MPI cannot be initialised (or was already)"))?;
    let world = universe.world();
    let (rank, size) = (world.rank(), world.size());
    if size < 2 {
        bail!(
            "--mpi under {size} rank: rank 0 hands out the runs and ranks 1.. run them; start \
             at least 2 (mpirun -n 3 ...), or run selm sweep without --mpi"
        );
    }
    // rank 0 records the plan (or refuses the directory) before any rank writes a run
    let mut recorded: i32 = 1;
    if rank == 0 {
        if let Err(e) = plan.record(a.force, a.stale_after) {
            eprintln!("error: {e:#}");
            recorded = 0;
        }
    }
    world.process_at_rank(0).broadcast_into(&mut recorded);
    if recorded == 0 {
        return Ok(ExitCode::FAILURE);
    }
    let runner = Runner {
        plan,
        me: Holder::this_process(format!("mpi rank {rank} of {size}")),
        stale_after: a.stale_after,
        retry_failed: a.retry_failed,
        beats: Beats::default(),
        notes: Mutex::new(Vec::new()),
    };
    // the working ranks on this node share its cores
    let node = world.split_shared(rank);
    let mut ranks_here = vec![0i32; node.size() as usize];
    node.all_gather_into(&rank, &mut ranks_here[..]);
    let workers_here = ranks_here.iter().filter(|&&r| r != 0).count().max(1);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = (cores / workers_here).max(1);
    if rank == 0 {
        let order: Vec<usize> = plan
            .longest_first()
            .into_iter()
            .filter(|&i| !collect::complete(&plan.runs[i].dir, &plan.runs[i].hash))
            .collect();
        eprintln!(
            "selm sweep --mpi: {} runs ({} to do), handed out by rank 0 to {} ranks, longest first",
            plan.runs.len(),
            order.len(),
            size - 1
        );
        let mut next = 0;
        let mut active = size - 1;
        let mut outcomes = Vec::new();
        while active > 0 {
            // probe and sleep rather than block: a blocking receive spins a core
            let Some(probed) = world.any_process().immediate_matched_probe_with_tag(READY) else {
                std::thread::sleep(Duration::from_millis(20));
                continue;
            };
            let (report, status) = probed.matched_receive_vec::<i64>();
            if let [i, c] = report[..] {
                if i >= 0 {
                    outcomes.push((i as usize, c));
                }
            }
            let assign: i64 = match order.get(next) {
                Some(&i) => {
                    next += 1;
                    i as i64
                }
                None => {
                    active -= 1;
                    -1
                }
            };
            world
                .process_at_rank(status.source_rank())
                .send_with_tag(&assign, ASSIGN);
        }
        // the ranks said what happened; the disk says why
        let outcomes: Vec<(usize, Outcome)> = outcomes
            .into_iter()
            .map(|(i, c)| {
                let r = &plan.runs[i];
                let o = match c {
                    0 => Outcome::Done,
                    1 => Outcome::AlreadyDone,
                    3 => match claim::current(&r.dir) {
                        Some((_, info)) => Outcome::Held(info),
                        None => Outcome::AlreadyDone,
                    },
                    4 => Outcome::Lost("its claim was taken over while it ran".into()),
                    _ => Outcome::Failed(
                        collect::failure(&r.dir, &r.hash).unwrap_or_else(|| "failed".into()),
                    ),
                };
                (i, o)
            })
            .collect();
        let ok = finish(&runner, &format!("the {} mpi ranks", size - 1), &outcomes)?;
        return Ok(if ok {
            ExitCode::SUCCESS
        } else {
            ExitCode::FAILURE
        });
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| anyhow!("mpi rank {rank}: its thread pool cannot start: {e}"))?;
    let stop = AtomicBool::new(false);
    let mut ok = true;
    std::thread::scope(|scope| {
        scope.spawn(|| {
            runner
                .beats
                .keep(claim::beat_interval(runner.stale_after), &stop)
        });
        let root = world.process_at_rank(0);
        let mut report = [-1i64, 0];
        loop {
            root.send_with_tag(&report[..], READY);
            let (i, _) = root.receive_with_tag::<i64>(ASSIGN);
            if i < 0 {
                break;
            }
            let o = runner.run_one(i as usize, &pool);
            if let Outcome::Failed(e) | Outcome::Lost(e) = &o {
                ok = false;
                eprintln!(
                    "error: mpi rank {rank}: {}: {e}",
                    plan.runs[i as usize].name()
                );
            }
            report = [i, code(&o)];
        }
        stop.store(true, Ordering::Relaxed);
    });
    for n in runner.notes.lock().expect("not poisoned").iter() {
        eprintln!("selm sweep: mpi rank {rank}: {n}");
    }
    Ok(if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
