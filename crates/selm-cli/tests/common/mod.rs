//! Helpers shared by the `selm` command's test files: the binary, scratch directories, and
//! readers of what a run writes.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn selm() -> Command {
    Command::new(env!("CARGO_BIN_EXE_selm"))
}

pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `selm run CASE SETS... --out DIR`, or `--resume DIR`.
pub fn run_cmd(case: &Path, sets: &[&str], resume: bool, dir: &Path) -> Command {
    let mut cmd = selm();
    cmd.arg("run").arg(case).args(sets);
    cmd.arg(if resume { "--resume" } else { "--out" }).arg(dir);
    cmd
}

/// A fresh scratch directory named for the test.
pub fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("selm-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// stdout and stderr of a finished command.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The lines of a text file.
pub fn csv_rows(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(String::from)
        .collect()
}

/// A CSV written by selm as (header, rows of numbers); `#` lines are comments.
pub fn csv_table(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let rows: Vec<String> = csv_rows(path)
        .into_iter()
        .filter(|r| !r.starts_with('#'))
        .collect();
    let head = rows[0].split(',').map(String::from).collect();
    let body = rows[1..]
        .iter()
        .map(|r| {
            r.split(',')
                .map(|x| x.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (head, body)
}

/// The index of a named column.
pub fn col(head: &[String], name: &str) -> usize {
    head.iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {head:?}"))
}

/// The summary.json of a run directory.
pub fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// A JSON file.
pub fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The files below `dir`, by path relative to `dir`.
pub fn names_below(dir: &Path) -> Vec<String> {
    let mut names = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        // (a directory removed meanwhile, by the run being watched, holds nothing)
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                todo.push(p);
            } else {
                names.push(p.strip_prefix(dir).unwrap().to_string_lossy().into_owned());
            }
        }
    }
    names.sort();
    names
}

/// Every file below `dir`: its path relative to `dir` and its bytes.
pub fn files_below(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    names_below(dir)
        .into_iter()
        .map(|n| {
            let bytes = std::fs::read(dir.join(&n)).unwrap();
            (n, bytes)
        })
        .collect()
}

/// The temporaries of the atomic writer below `dir` (what a kill inside a write leaves).
pub fn temporaries_below(dir: &Path) -> Vec<PathBuf> {
    names_below(dir)
        .into_iter()
        .filter(|k| {
            let name = Path::new(k).file_name().unwrap().to_string_lossy();
            selm_io::atomic::temporary_writer(&name).is_some()
        })
        .map(|k| dir.join(k))
        .collect()
}

/// summary.json less what belongs to the invocation rather than the run: wall-clock
/// times, the thread count, the step a resume started from.
pub fn summary_physics(text: &[u8]) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(text).unwrap();
    for k in [
        "wall_seconds",
        "seconds_per_step",
        "stage_seconds_per_step",
        "threads",
        "resumed_from_step",
    ] {
        v.as_object_mut().unwrap().remove(k);
    }
    v
}

/// Two output directories hold the same files (names), with the same bytes (summary.json:
/// the same [`summary_physics`]).
pub fn assert_same_tree(got: &Path, want: &Path, what: &str) {
    let (g, w) = (files_below(got), files_below(want));
    let names = |m: &std::collections::BTreeMap<String, Vec<u8>>| -> Vec<String> {
        m.keys().cloned().collect()
    };
    assert_eq!(names(&g), names(&w), "{what}: the files differ");
    for (name, bytes) in &g {
        if Path::new(name).file_name().unwrap() == "summary.json" {
            assert_eq!(
                summary_physics(bytes),
                summary_physics(&w[name]),
                "{what}: {name} differs"
            );
        } else {
            assert!(bytes == &w[name], "{what}: {name} differs");
        }
    }
}

/// What [`kill_and_resume`] did.
#[derive(Debug, Default)]
pub struct Kills {
    /// SIGKILLs that landed (the process was running).
    pub kills: usize,
    /// Of those, kills that left a temporary behind (inside an atomic write).
    pub inside_writes: usize,
    /// Temporaries of dead writers planted beside the outputs before a resume.
    pub planted: usize,
}

/// A pid no process has: a child that has exited and been reaped.
pub fn dead_pid() -> u32 {
    let mut c = Command::new("true").spawn().unwrap();
    let pid = c.id();
    c.wait().unwrap();
    pid
}

/// Runs `command(resume)` in `dir` and SIGKILLs it at `wanted` pseudo-random moments (a
/// fixed sequence, so the test is reproducible), resuming each time, then lets it finish
/// (`finished` says when the work is done). Every third attempt waits for a temporary of
/// the atomic writer to appear and kills then, inside a write (checkpoints are synced to
/// disk, so the window is real). Before every other resume it plants the temporary a
/// writer killed mid-write leaves (a dead pid of this host), and once one of a live
/// writer (this test's pid), which must survive and is removed here at the end.
pub fn kill_and_resume(
    dir: &Path,
    wanted: usize,
    mut command: impl FnMut(bool) -> Command,
    finished: impl Fn() -> bool,
) -> Kills {
    let me = selm_io::atomic::Writer::this_process().clone();
    let live = dir.join(selm_io::atomic::temporary_name("thermo.csv", &me, 0, "tmp"));
    let mut k = Kills::default();
    let mut planted: Vec<PathBuf> = Vec::new();
    // a temporary a killed run left (not one planted here)
    let left_by_a_run = |planted: &[PathBuf]| {
        temporaries_below(dir)
            .into_iter()
            .any(|t| t != live && !planted.contains(&t))
    };
    let mut rng = 12345u64;
    for attempt in 0..(3 * wanted + 20) {
        let resume = attempt > 0;
        if resume && attempt % 2 == 0 {
            let dead = selm_io::atomic::Writer {
                pid: dead_pid(),
                ..me.clone()
            };
            let name = selm_io::atomic::temporary_name("checkpoint.selm", &dead, 7, "tmp");
            std::fs::write(dir.join(&name), b"torn").unwrap();
            planted.push(dir.join(name));
            k.planted += 1;
        }
        if attempt == 1 {
            std::fs::write(&live, b"being written").unwrap();
        }
        let mut child = command(resume)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        rng = rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let wait = std::time::Duration::from_millis(20 + (rng >> 33) % 120);
        if k.kills >= wanted || attempt >= 3 * wanted + 10 {
            // enough kills landed (or a loaded machine keeps every attempt short): finish
            let status = child.wait().unwrap();
            assert!(status.success(), "attempt {attempt} failed");
            break;
        }
        let t0 = std::time::Instant::now();
        if attempt % 3 == 2 {
            while t0.elapsed() < 4 * wait && !left_by_a_run(&planted) {
                std::thread::sleep(std::time::Duration::from_micros(100));
            }
        } else {
            std::thread::sleep(wait);
        }
        match child.try_wait().unwrap() {
            Some(status) => {
                assert!(status.success(), "attempt {attempt} failed");
                if finished() {
                    break;
                }
            }
            None => {
                child.kill().unwrap(); // SIGKILL
                child.wait().unwrap();
                k.kills += 1;
                if left_by_a_run(&planted) {
                    k.inside_writes += 1;
                }
            }
        }
    }
    assert!(finished(), "did not finish: {k:?}");
    // the live writer's temporary was never touched; everything else was cleaned
    assert!(live.exists(), "a live writer's temporary was removed");
    std::fs::remove_file(&live).unwrap();
    k
}

/// `case` with `sets` run whole into `NAME-full`, and into `NAME-stopped` in pieces: `stops`
/// steps at a time (`--stop-after`, each piece but the first resumed, `steps_completed` the
/// sum so far), then resumed to the end. The two directories must be the same
/// ([`assert_same_tree`]). Returns (whole, pieced).
#[allow(dead_code)]
pub fn assert_resumes_in_pieces(
    case: &Path,
    sets: &[&str],
    stops: &[u64],
    name: &str,
) -> (PathBuf, PathBuf) {
    let full = tmpdir(&format!("{name}-full"));
    let o = run_cmd(case, sets, false, &full).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let d = tmpdir(&format!("{name}-stopped"));
    let mut done = 0;
    for (k, n) in stops.iter().enumerate() {
        let n_text = n.to_string();
        let piece = [sets, &["--stop-after", n_text.as_str()]].concat();
        let o = run_cmd(case, &piece, k > 0, &d).output().unwrap();
        assert!(o.status.success(), "{}", text(&o));
        done += n;
        assert_eq!(
            summary(&d)["steps_completed"],
            done,
            "after the piece of {n} steps"
        );
    }
    let o = run_cmd(case, sets, true, &d).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_same_tree(&d, &full, &format!("{name} stopped after {stops:?}"));
    (full, d)
}
