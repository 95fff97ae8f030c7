//! Checkpoints: resumed and killed runs give the uninterrupted run's bytes, in both regimes; another case or a damaged checkpoint is refused.

mod common;

use common::*;
use std::path::Path;
use std::process::Output;

const RESTART_CASE_SETS: [&str; 14] = [
    "--set",
    "mesh.cells=[24, 24, 24]",
    "--set",
    "particles[0].chains=12",
    "--set",
    "shear.rate=0.02",
    "--set",
    "integrator.steps=240",
    "--set",
    "output.stress_every=7",
    "--set",
    "output.thermo_every=5",
    "--set",
    "output.trajectory_every=20",
];

fn restart_outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    ["thermo.csv", "trajectory.xyz", "stress.csv", "events.csv"]
        .iter()
        .map(|f| (f.to_string(), std::fs::read(dir.join(f)).unwrap()))
        .collect()
}

fn gel_run(dir: &Path, extra: &[&str]) -> Output {
    selm()
        .arg("run")
        .arg(repo().join("examples/gel-shear.toml"))
        .args(RESTART_CASE_SETS)
        .args(extra)
        .arg("--out")
        .arg(dir)
        .output()
        .unwrap()
}

/// A run stopped at any step (`--stop-after`) and resumed writes exactly the uninterrupted
/// run's outputs, under shear through remaps and with links breaking; the analysis agrees.
#[test]
fn resumed_runs_are_bit_identical() {
    let full = tmpdir("restart-full");
    let o = gel_run(&full, &[]);
    assert!(o.status.success(), "{}", text(&o));
    let s = summary(&full);
    assert!(s["broken_tuples"].as_u64().unwrap() >= 2);
    assert!(s["shear"]["remaps"].as_u64().unwrap() >= 2);
    assert!(s["git_commit"].as_str().unwrap().len() >= 7);
    assert!(s["host"].is_string() && s["case_hash"].is_string());
    let want = restart_outputs(&full);
    for stop in ["1", "37", "150"] {
        let d = tmpdir(&format!("restart-{stop}"));
        let o = gel_run(&d, &["--stop-after", stop]);
        assert!(o.status.success(), "{}", text(&o));
        assert_eq!(summary(&d)["status"], "interrupted");
        let o = selm()
            .arg("run")
            .arg(repo().join("examples/gel-shear.toml"))
            .args(RESTART_CASE_SETS)
            .arg("--resume")
            .arg(&d)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        let got = restart_outputs(&d);
        for ((name, a), (_, b)) in got.iter().zip(&want) {
            assert!(a == b, "stopped at {stop}: {name} differs");
        }
        let r = summary(&d);
        assert_eq!(r["status"], "completed");
        assert_eq!(r["resumed_from_step"], stop.parse::<u64>().unwrap());
        assert_eq!(r["analysis"], s["analysis"]);
        assert_eq!(r["final"], s["final"]);
    }
}

/// kill -9 at random moments, resume from the last checkpoint each time: the outputs end up
/// exactly those of the uninterrupted run (nothing lost, nothing duplicated).
#[test]
fn killed_runs_resume_to_the_same_outputs() {
    let full = tmpdir("kill-full");
    // long enough (about half a second) for the kills to land in the middle of the run
    let longer = [
        "--set",
        "checkpoint.every=10",
        "--set",
        "integrator.steps=1500",
    ];
    let o = gel_run(&full, &longer);
    assert!(o.status.success(), "{}", text(&o));
    let want = restart_outputs(&full);
    let d = tmpdir("kill-run");
    let mut kills = 0;
    let mut rng = 12345u64;
    for attempt in 0..40 {
        let resume = d.join("checkpoint.selm").exists();
        let mut cmd = selm();
        cmd.arg("run")
            .arg(repo().join("examples/gel-shear.toml"))
            .args(RESTART_CASE_SETS)
            .args(longer);
        if resume {
            cmd.arg("--resume").arg(&d);
        } else {
            cmd.arg("--out").arg(&d);
        }
        let mut child = cmd
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // a pseudo-random moment (a fixed sequence, so the test is reproducible)
        rng = rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let wait_ms = 20 + (rng >> 33) % 120;
        std::thread::sleep(std::time::Duration::from_millis(wait_ms));
        // enough kills landed (or a loaded machine keeps every attempt short of a
        // checkpoint): let this attempt finish
        if kills >= 12 || attempt >= 30 {
            let status = child.wait().unwrap();
            assert!(status.success(), "attempt {attempt} failed");
            assert_eq!(summary(&d)["status"], "completed");
            break;
        }
        match child.try_wait().unwrap() {
            Some(status) => {
                assert!(status.success(), "attempt {attempt} failed");
                if summary(&d)["status"] == "completed" {
                    break;
                }
            }
            None => {
                child.kill().unwrap(); // SIGKILL
                child.wait().unwrap();
                kills += 1;
            }
        }
    }
    eprintln!("{kills} kills");
    assert!(kills >= 3, "only {kills} kills landed");
    assert_eq!(summary(&d)["status"], "completed", "did not finish");
    let got = restart_outputs(&d);
    for ((name, a), (_, b)) in got.iter().zip(&want) {
        assert!(a == b, "{name} differs after {kills} kills");
    }
}

#[test]
fn resume_refuses_another_case_or_a_damaged_checkpoint() {
    let d = tmpdir("resume-refuse");
    let o = gel_run(&d, &["--stop-after", "5"]);
    assert!(o.status.success(), "{}", text(&o));
    let resume = |extra: &[&str]| {
        selm()
            .arg("run")
            .arg(repo().join("examples/gel-shear.toml"))
            .args(RESTART_CASE_SETS)
            .args(extra)
            .arg("--resume")
            .arg(&d)
            .output()
            .unwrap()
    };
    let o = resume(&["--set", "integrator.dt=1.0"]);
    assert!(!o.status.success());
    assert!(
        text(&o).contains("the checkpoint was written for another case"),
        "{}",
        text(&o)
    );
    let o = resume(&["--seed", "99"]);
    assert!(
        text(&o).contains("written for another case"),
        "{}",
        text(&o)
    );
    let p = d.join("checkpoint.selm");
    let mut b = std::fs::read(&p).unwrap();
    let n = b.len();
    b[n / 2] ^= 0x20;
    std::fs::write(&p, &b).unwrap();
    let o = resume(&[]);
    assert!(!o.status.success());
    assert!(
        text(&o).contains("does not match the content"),
        "{}",
        text(&o)
    );
    std::fs::remove_file(&p).unwrap();
    let o = resume(&[]);
    assert!(
        text(&o).contains("no checkpoint to resume from"),
        "{}",
        text(&o)
    );
    assert!(!text(&o).contains("panicked"));
}

/// Regime I from the CLI: the fluid's kinetic energy near equipartition (N^3 k_B T for the
/// 2 N^3 projected degrees of freedom), a flat spectrum, VTK snapshots with their index, and
/// a bit-identical resume with the fluid state in the checkpoint.
#[test]
fn time_dependent_runs_write_fluid_outputs_and_resume() {
    let case = repo().join("examples/dimers-time-dependent.toml");
    let sets = [
        "--set",
        "integrator.steps=300",
        "--set",
        "output.spectrum_every=100",
        "--set",
        "output.velocity_every=150",
        "--set",
        "output.thermo_every=50",
        "--set",
        "mesh.cells=[16, 16, 16]",
        "--set",
        "bonds.fene.max_extension=80.0",
    ];
    let full = tmpdir("td-full");
    // a snapshot an earlier run left: not this run's, so not in its index
    std::fs::write(full.join("velocity-0000000999.vti"), "stale").unwrap();
    let o = selm()
        .arg("run")
        .arg(&case)
        .args(sets)
        .arg("--out")
        .arg(&full)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let s = summary(&full);
    let ke = s["final"]["fluid_kinetic_energy"].as_f64().unwrap();
    let kt = 8.3145e3 * 300.0;
    let want = 4096.0 * kt * (1.0 - 1.0 / 4096.0);
    assert!(
        (ke / want - 1.0).abs() < 0.05,
        "kinetic energy {ke} vs {want}"
    );
    let sp = csv_rows(&full.join("spectrum.csv"));
    assert_eq!(sp[0], "step,time,shell,modes,ratio");
    let last: Vec<f64> = sp
        .iter()
        .skip(1)
        .filter(|r| r.starts_with("300,"))
        .map(|r| r.split(',').nth(4).unwrap().parse().unwrap())
        .collect();
    assert!(last.len() >= 5);
    let mean = last.iter().sum::<f64>() / last.len() as f64;
    assert!((mean - 1.0).abs() < 0.1, "spectrum {last:?}");
    for st in [0, 150, 300] {
        assert!(full.join(format!("velocity-{st:010}.vti")).exists());
    }
    let pvd = std::fs::read_to_string(full.join("velocity.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), 3, "{pvd}");
    assert!(!pvd.contains("999"), "{pvd}");
    let d = tmpdir("td-resume");
    let o = selm()
        .arg("run")
        .arg(&case)
        .args(sets)
        .args(["--stop-after", "120", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let o = selm()
        .arg("run")
        .arg(&case)
        .args(sets)
        .arg("--resume")
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    for f in [
        "thermo.csv",
        "spectrum.csv",
        "trajectory.xyz",
        "velocity-0000000300.vti",
        "velocity.pvd",
    ] {
        assert!(
            std::fs::read(d.join(f)).unwrap() == std::fs::read(full.join(f)).unwrap(),
            "{f} differs"
        );
    }
}
