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

fn gel_case() -> std::path::PathBuf {
    repo().join("examples/gel-shear.toml")
}

fn gel_run(dir: &Path, extra: &[&str]) -> Output {
    let sets = [RESTART_CASE_SETS.as_slice(), extra].concat();
    run_cmd(&gel_case(), &sets, false, dir).output().unwrap()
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
    for stop in ["1", "37", "150"] {
        let d = tmpdir(&format!("restart-{stop}"));
        let o = gel_run(&d, &["--stop-after", stop]);
        assert!(o.status.success(), "{}", text(&o));
        assert_eq!(summary(&d)["status"], "interrupted");
        let o = run_cmd(&gel_case(), &RESTART_CASE_SETS, true, &d)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        assert_same_tree(&d, &full, &format!("stopped at {stop}"));
        let r = summary(&d);
        assert_eq!(r["status"], "completed");
        assert_eq!(r["resumed_from_step"], stop.parse::<u64>().unwrap());
        assert_eq!(r["analysis"], s["analysis"]);
        assert_eq!(r["final"], s["final"]);
    }
}

/// Runs `case` with `sets` uninterrupted, then again killed (kill -9) at 13 pseudo-random
/// moments, a third of them inside atomic writes, and resumed from the last checkpoint each
/// time: the directory ends up the uninterrupted run's, file for file (nothing lost,
/// nothing duplicated, no temporary left behind).
fn killed_and_resumed_equals_uninterrupted(label: &str, case: &Path, sets: &[&str]) {
    let full = tmpdir(&format!("{label}-full"));
    let o = run_cmd(case, sets, false, &full).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let d = tmpdir(&format!("{label}-killed"));
    let k = kill_and_resume(
        &d,
        13,
        |resume| run_cmd(case, sets, resume, &d),
        || d.join("summary.json").exists() && summary(&d)["status"] == "completed",
    );
    eprintln!("{label}: {k:?}");
    assert!(k.kills >= 3, "only {} kills landed", k.kills);
    assert_same_tree(&d, &full, &format!("{label} after {k:?}"));
}

/// Regime II, the gel under shear (remaps, links breaking).
#[test]
fn killed_runs_resume_to_the_same_directory() {
    // long enough (about half a second) for the kills to land in the middle of the run
    let mut sets = RESTART_CASE_SETS.to_vec();
    sets.extend([
        "--set",
        "checkpoint.every=10",
        "--set",
        "integrator.steps=1500",
    ]);
    killed_and_resumed_equals_uninterrupted(
        "kill-gel",
        &repo().join("examples/gel-shear.toml"),
        &sets,
    );
}

/// examples/dimers-time-dependent.toml small: a 16^3 mesh, the spectrum every 100 steps.
const TD_SETS: [&str; 8] = [
    "--set",
    "output.spectrum_every=100",
    "--set",
    "output.thermo_every=50",
    "--set",
    "mesh.cells=[16, 16, 16]",
    "--set",
    "bonds.fene.max_extension=80.0",
];

/// Regime I, the fluid's state in every checkpoint (290 kB, synced: kills land inside).
#[test]
fn killed_time_dependent_runs_resume_to_the_same_directory() {
    killed_and_resumed_equals_uninterrupted(
        "kill-td",
        &repo().join("examples/dimers-time-dependent.toml"),
        &[
            TD_SETS.as_slice(),
            &[
                "--set",
                "integrator.steps=1500",
                "--set",
                "checkpoint.every=50",
                "--set",
                "output.velocity_every=500",
            ],
        ]
        .concat(),
    );
}

#[test]
fn resume_refuses_another_case_or_a_damaged_checkpoint() {
    let d = tmpdir("resume-refuse");
    let o = gel_run(&d, &["--stop-after", "5"]);
    assert!(o.status.success(), "{}", text(&o));
    let resume = |extra: &[&str]| {
        let sets = [RESTART_CASE_SETS.as_slice(), extra].concat();
        run_cmd(&gel_case(), &sets, true, &d).output().unwrap()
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
        TD_SETS.as_slice(),
        &[
            "--set",
            "integrator.steps=300",
            "--set",
            "output.velocity_every=150",
        ],
    ]
    .concat();
    let full = tmpdir("td-full");
    // a snapshot an earlier run left: not this run's, so not in its index
    std::fs::write(full.join("velocity-0000000999.vti"), "stale").unwrap();
    let o = run_cmd(&case, &sets, false, &full).output().unwrap();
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
    let stopped = [sets.as_slice(), &["--stop-after", "120"]].concat();
    let o = run_cmd(&case, &stopped, false, &d).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let o = run_cmd(&case, &sets, true, &d).output().unwrap();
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
