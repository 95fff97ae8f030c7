//! Sweeps beyond one machine: shards (--shard K/N, Slurm arrays) give the single-machine
//! sweep's bytes; a shard killed mid-run resumes; two tasks given the same runs never run
//! one twice; a stale claim is taken over and a live one left alone; --collect and
//! --status say what is missing. The MPI sweep (tier 2) gives the same aggregate.

mod common;

use common::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Three points of different cost (steps 80, 160, 240) x 2 replicas = 6 runs.
const SHARD_CASE: &str = r#"
version = 1
seed = 21
[mesh]
cells = [8, 8, 8]
spacing = 10.0
[integrator]
dt = 1.0
steps = 80
[bonds.spring]
type = "harmonic"
stiffness = 2.0e4
[[particles]]
builder = "random_dimers"
count = 6
bond = "spring"
[shear]
protocol = "steady"
rate = 1.0e-3
[output]
thermo_every = 10
trajectory_every = 40
stress_every = 5
[analysis]
transient = 20.0
[sweep]
mode = "zip"
replicas = 2
x = "shear.rate"
[sweep.parameters]
"shear.rate" = [1.0e-3, 4.0e-3, 8.0e-3]
"integrator.steps" = [80, 160, 240]
"#;

/// summary.json's entries that say how and where a run ran, not what it computed.
const CIRCUMSTANCES: [&str; 6] = [
    "wall_seconds",
    "seconds_per_step",
    "stage_seconds_per_step",
    "resumed_from_step",
    "host",
    "threads",
];

/// Every file under `dir` by relative path, summary.json without its circumstances.
/// Claims, failure records and temporary files must not be left behind.
fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut files = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            let rel = p.strip_prefix(dir).unwrap().display().to_string();
            let name = e.file_name().to_string_lossy().to_string();
            assert!(
                !name.starts_with("claim.") && name != "failed.json" && !name.starts_with('.'),
                "left behind: {rel}"
            );
            let mut bytes = std::fs::read(&p).unwrap();
            if name == "summary.json" {
                let mut v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                for k in CIRCUMSTANCES {
                    v.as_object_mut().unwrap().remove(k);
                }
                bytes = serde_json::to_vec_pretty(&v).unwrap();
            }
            files.insert(rel, bytes);
        }
    }
    files
}

fn assert_same_tree(a: &Path, b: &Path) {
    let (ta, tb) = (tree(a), tree(b));
    assert_eq!(
        ta.keys().collect::<Vec<_>>(),
        tb.keys().collect::<Vec<_>>(),
        "{} and {} hold different files",
        a.display(),
        b.display()
    );
    for (k, v) in &ta {
        assert!(
            v == &tb[k],
            "{k} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

fn sweep(case: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = selm();
    c.arg("sweep")
        .arg(case)
        .arg("--out")
        .arg(out)
        .args(extra)
        // a test's shards must not take a share from a Slurm job the tests run in
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("SLURM_ARRAY_TASK_COUNT");
    c
}

fn ok(c: &mut Command) -> String {
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    text(&o)
}

fn write_case(d: &Path, text: &str) -> PathBuf {
    let case = d.join("case.toml");
    std::fs::write(&case, text).unwrap();
    case
}

/// N = 1, 2, 3, 5 shards, run one after another: until the last, nothing is aggregated and
/// --collect fails naming the missing runs; the last collects by itself, and every file
/// (per-run outputs, sweep.csv, sweep.json, the plots) equals the single-machine sweep's.
/// The shares are disjoint and cover the sweep.
#[test]
fn shards_give_the_single_machine_sweep_byte_for_byte() {
    let d = tmpdir("shards");
    let case = write_case(&d, SHARD_CASE);
    let single = d.join("single");
    ok(&mut sweep(&case, &single, &["--jobs", "2"]));
    assert!(single.join("sweep.csv").exists());
    for n in [1usize, 2, 3, 5] {
        let out = d.join(format!("shards-{n}"));
        let mut ran = 0;
        for k in 1..=n {
            let said = ok(&mut sweep(
                &case,
                &out,
                &["--jobs", "1", "--shard", &format!("{k}/{n}")],
            ));
            let mine: usize = said
                .split(&format!("this shard ({k}/{n}) "))
                .nth(1)
                .and_then(|t| t.split(' ').next())
                .and_then(|t| t.parse().ok())
                .unwrap_or_else(|| panic!("{said}"));
            assert!(mine >= 1, "every shard of {n} gets a run of 6: {said}");
            ran += mine;
            if k < n {
                assert!(
                    !out.join("sweep.csv").exists(),
                    "shard {k}/{n} collected early"
                );
                let o = sweep(&case, &out, &["--collect"]).output().unwrap();
                assert!(!o.status.success(), "--collect with runs missing must fail");
                assert!(text(&o).contains("missing, not started"), "{}", text(&o));
                // --partial accepts it; the aggregate is removed again below
                ok(&mut sweep(&case, &out, &["--collect", "--partial"]));
                let status = ok(&mut sweep(&case, &out, &["--status"]));
                assert!(
                    status.contains("waiting") && status.contains("done"),
                    "{status}"
                );
                for f in ["sweep.csv", "sweep.json"] {
                    std::fs::remove_file(out.join(f)).unwrap();
                }
                std::fs::remove_dir_all(out.join("plots")).unwrap();
            } else {
                assert!(said.contains("sweep done: 6 runs"), "{said}");
            }
        }
        assert_eq!(ran, 6, "the {n} shares cover the 6 runs once");
        assert_same_tree(&single, &out);
        let status = ok(&mut sweep(&case, &out, &["--status"]));
        assert!(status.contains("the sweep is complete"), "{status}");
        ok(&mut sweep(&case, &out, &["--collect"]));
    }
}

/// A Slurm array task takes its share from SLURM_ARRAY_TASK_* and says so; a task id
/// outside the array is refused naming the variables.
#[test]
fn a_slurm_array_task_takes_its_share_from_the_environment() {
    let d = tmpdir("slurm");
    let case = write_case(&d, SHARD_CASE);
    let out = d.join("out");
    let said = ok(sweep(&case, &out, &["--jobs", "1"])
        .env("SLURM_ARRAY_TASK_ID", "11")
        .env("SLURM_ARRAY_TASK_MIN", "10")
        .env("SLURM_ARRAY_TASK_COUNT", "3"));
    assert!(
        said.contains("shard 2/3 from SLURM_ARRAY_TASK_ID=11, SLURM_ARRAY_TASK_MIN=10"),
        "{said}"
    );
    assert!(said.contains("this shard (2/3) 2 of them ("), "{said}");
    let o = sweep(&case, &out, &[])
        .env("SLURM_ARRAY_TASK_ID", "14")
        .env("SLURM_ARRAY_TASK_MIN", "10")
        .env("SLURM_ARRAY_TASK_COUNT", "3")
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        text(&o).contains("SLURM_ARRAY_TASK_ID=14") && text(&o).contains("--shard K/N"),
        "{}",
        text(&o)
    );
    for bad in ["3/2", "0/2", "2", "a/b"] {
        let o = sweep(&case, &out, &["--shard", bad]).output().unwrap();
        assert!(!o.status.success());
        assert!(
            text(&o).contains(&format!("--shard {bad}:")),
            "{}",
            text(&o)
        );
    }
    let o = sweep(&case, &out, &["--shard", "1/2", "--force"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        text(&o).contains("--force with --shard 1/2"),
        "{}",
        text(&o)
    );
}

/// Longer runs (2 points x 2 replicas of 20000 steps, a checkpoint every 1000).
fn long_case() -> String {
    SHARD_CASE
        .replace(
            "\"shear.rate\" = [1.0e-3, 4.0e-3, 8.0e-3]",
            "\"shear.rate\" = [1.0e-3, 4.0e-3]",
        )
        .replace(
            "\"integrator.steps\" = [80, 160, 240]",
            "\"integrator.steps\" = [20000, 20000]",
        )
        .replace("[analysis]", "[checkpoint]\nevery = 1000\n[analysis]")
        .replace("thermo_every = 10", "thermo_every = 100")
        .replace("trajectory_every = 40", "trajectory_every = 2000")
        .replace("stress_every = 5", "stress_every = 50")
}

/// Waits until some run directory of `out` holds a checkpoint but no summary (a run part-way).
fn wait_mid_run(out: &Path, child: &mut std::process::Child) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(120) {
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        for p in 0..2 {
            for r in 0..2 {
                let run = out.join(format!("point-{p:03}/replica-{r}"));
                if run.join("checkpoint.selm").exists() && !run.join("summary.json").exists() {
                    return true;
                }
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    false
}

/// A shard killed with SIGKILL mid-run leaves its claim behind; started again on the same
/// host it takes the dead process's claim at once, resumes the run from its checkpoint, and
/// with the other shard the sweep ends with the single-machine bytes. Two processes given
/// the same runs at once split them: together they run each once, and the outputs are
/// whole.
#[test]
fn a_killed_shard_resumes_and_two_tasks_never_run_one_twice() {
    let d = tmpdir("shard-kill");
    let case = write_case(&d, &long_case());
    let single = d.join("single");
    ok(&mut sweep(&case, &single, &["--jobs", "2"]));
    // killed mid-run, then started again
    let out = d.join("killed");
    let mut child = sweep(&case, &out, &["--jobs", "1", "--shard", "1/2"])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mid = wait_mid_run(&out, &mut child);
    let _ = child.kill();
    child.wait().unwrap();
    assert!(mid, "the shard was never seen part-way through a run");
    let claims: usize = (0..2)
        .flat_map(|p| (0..2).map(move |r| (p, r)))
        .map(|(p, r)| out.join(format!("point-{p:03}/replica-{r}/claim.0")))
        .filter(|c| c.exists())
        .count();
    assert_eq!(claims, 1, "the killed shard's claim stays behind");
    let again = ok(&mut sweep(&case, &out, &["--jobs", "1", "--shard", "1/2"]));
    assert!(
        again.contains("took over the claim of") && again.contains("no such process"),
        "{again}"
    );
    let resumed = (0..2)
        .flat_map(|p| (0..2).map(move |r| (p, r)))
        .filter_map(|(p, r)| {
            let s = out.join(format!("point-{p:03}/replica-{r}/summary.json"));
            s.exists()
                .then(|| summary(s.parent().unwrap())["resumed_from_step"].clone())
        })
        .filter(|v| v.as_u64().is_some_and(|s| s > 0))
        .count();
    assert_eq!(resumed, 1, "the killed run resumed from its checkpoint");
    let last = ok(&mut sweep(&case, &out, &["--jobs", "1", "--shard", "2/2"]));
    assert!(last.contains("sweep done: 4 runs"), "{last}");
    assert_same_tree(&single, &out);
    // two processes, the same (whole) share, started at once
    let both = d.join("both");
    let start = || {
        sweep(&case, &both, &["--jobs", "1", "--shard", "1/1"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (start(), start());
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    assert!(
        a.status.success() && b.status.success(),
        "{}\n{}",
        text(&a),
        text(&b)
    );
    let ran = |t: &str| -> usize {
        t.split("shard 1/1 ran ")
            .nth(1)
            .and_then(|t| t.split(' ').next())
            .and_then(|t| t.parse().ok())
            .unwrap_or_else(|| panic!("{t}"))
    };
    assert_eq!(
        ran(&text(&a)) + ran(&text(&b)),
        4,
        "{}\n{}",
        text(&a),
        text(&b)
    );
    // whichever finished last collected
    assert!(text(&a).contains("sweep done") || text(&b).contains("sweep done"));
    assert_same_tree(&single, &both);
}

fn fake_claim(run: &Path, host: &str, ago: f64) {
    std::fs::create_dir_all(run).unwrap();
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    let claim = serde_json::json!({
        "host": host, "boot": "", "pid": 4242, "label": "shard 1/1",
        "claimed": now - ago, "heartbeat": now - ago, "step": 40, "steps": 80,
    });
    std::fs::write(run.join("claim.0"), claim.to_string()).unwrap();
}

/// A claim of another host whose heartbeat is older than --stale-after is taken over; a
/// fresh one is left to its holder (shown by --status as running there), so the sweep is
/// not collected until it goes stale and the next task takes it over.
#[test]
fn a_stale_claim_is_taken_over_and_a_live_one_left_alone() {
    let d = tmpdir("shard-stale");
    let case = write_case(&d, SHARD_CASE);
    let out = d.join("out");
    // a first shard records the plan and runs two of the six
    ok(&mut sweep(&case, &out, &["--jobs", "1", "--shard", "1/3"]));
    let open: Vec<(usize, usize)> = (0..3)
        .flat_map(|p| (0..2).map(move |r| (p, r)))
        .filter(|(p, r)| {
            !out.join(format!("point-{p:03}/replica-{r}/summary.json"))
                .exists()
        })
        .collect();
    assert_eq!(open.len(), 4);
    let name = |(p, r): (usize, usize)| format!("point {p} replica {r}");
    let dir = |(p, r): (usize, usize)| out.join(format!("point-{p:03}/replica-{r}"));
    fake_claim(&dir(open[0]), "elsewhere", 100.0);
    fake_claim(&dir(open[1]), "farther", 0.0);
    let said = ok(&mut sweep(
        &case,
        &out,
        &["--jobs", "1", "--stale-after", "30"],
    ));
    assert!(
        said.contains(&format!(
            "{}: took over the claim of elsewhere pid 4242 (shard 1/1): no heartbeat for 100 s",
            name(open[0])
        )),
        "{said}"
    );
    assert!(
        said.contains(&format!(
            "{}: running on farther pid 4242 (shard 1/1), left to it",
            name(open[1])
        )),
        "{said}"
    );
    assert!(
        !out.join("sweep.csv").exists(),
        "collected with a run held elsewhere"
    );
    let status = ok(&mut sweep(
        &case,
        &out,
        &["--status", "--stale-after", "30"],
    ));
    assert!(
        status.contains("5 done, 0 failed, 1 running") && status.contains("farther pid 4242"),
        "{status}"
    );
    assert!(status.contains("estimated time left"), "{status}");
    std::thread::sleep(Duration::from_millis(2100));
    let said = ok(&mut sweep(
        &case,
        &out,
        &["--jobs", "1", "--stale-after", "2"],
    ));
    assert!(
        said.contains(&format!(
            "{}: took over the claim of farther",
            name(open[1])
        )),
        "{said}"
    );
    assert!(said.contains("sweep done: 6 runs"), "{said}");
    let single = d.join("single");
    ok(&mut sweep(&case, &single, &[]));
    assert_same_tree(&single, &out);
}

/// A holder whose claim is taken over while it runs (a higher claim appears: another task
/// judged it stale) stops that run at the next step boundary, writes nothing more for it
/// (no summary, the new holder's claim untouched) and says so.
#[test]
fn a_holder_that_loses_its_claim_stops_writing() {
    let d = tmpdir("shard-lost");
    let case = write_case(&d, &long_case());
    let out = d.join("out");
    let mut child = sweep(
        &case,
        &out,
        &["--jobs", "1", "--shard", "1/4", "--stale-after", "2"],
    )
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    assert!(
        wait_mid_run(&out, &mut child),
        "never seen part-way through its run"
    );
    let run = (0..2)
        .flat_map(|p| (0..2).map(move |r| format!("point-{p:03}/replica-{r}")))
        .map(|rel| out.join(rel))
        .find(|r| r.join("claim.0").exists())
        .expect("the running run's claim");
    let taker = r#"{"host": "elsewhere", "boot": "", "pid": 7, "label": "shard 1/4",
        "claimed": 0, "heartbeat": 1e12, "step": 0, "steps": 20000}"#;
    std::fs::write(run.join("claim.1"), taker).unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(!o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("claim on the run was lost"),
        "{}",
        text(&o)
    );
    assert!(
        !run.join("summary.json").exists(),
        "the lost run wrote its summary"
    );
    assert_eq!(std::fs::read_to_string(run.join("claim.1")).unwrap(), taker);
}

/// `mpirun -n 3 --oversubscribe selm sweep ... --mpi` (a selm built with the feature
/// "mpi", named by SELM_MPI_SELM; .ci/tier2 installs OpenMPI and builds it): rank 0 hands
/// the 6 runs to ranks 1 and 2 and collects; every file equals the single-machine sweep's.
#[test]
#[ignore = "tier 2 (.ci/tier2): needs OpenMPI and selm built with --features mpi"]
fn an_mpi_sweep_gives_the_single_machine_sweep() {
    let bin = std::env::var("SELM_MPI_SELM").unwrap_or_else(|_| {
        panic!(
            "SELM_MPI_SELM is not set: run the second tier with .ci/tier2, which installs \
             OpenMPI, builds selm with --features mpi and names it"
        )
    });
    let d = tmpdir("mpi");
    let case = write_case(&d, SHARD_CASE);
    let single = d.join("single");
    ok(&mut sweep(&case, &single, &[]));
    let out = d.join("mpi");
    let o = Command::new("mpirun")
        .args(["-n", "3", "--oversubscribe", "--bind-to", "none"])
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .arg(&bin)
        .arg("sweep")
        .arg(&case)
        .arg("--out")
        .arg(&out)
        .arg("--mpi")
        .output()
        .expect("mpirun (OpenMPI) is on the PATH");
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("handed out by rank 0 to 2 ranks"),
        "{}",
        text(&o)
    );
    assert!(text(&o).contains("sweep done: 6 runs"), "{}", text(&o));
    assert_same_tree(&single, &out);
}
