//! Inputs at the edges of what f64 and the machine hold: derived quantities that overflow or
//! underflow are refused naming the input and the quantity; a case that does not fit the
//! memory this process may use is refused before anything large is allocated (under an
//! RLIMIT_AS the test sets); messages quote a short excerpt of any input, whatever its size
//! or nesting; --threads is capped at what the machine runs; a failing write stops the run
//! naming the file; malformed --set key paths are refused.

mod common;

use common::*;
use std::path::Path;

fn run(args: &[&str], out: &Path) -> std::process::Output {
    selm()
        .arg("run")
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn derived_quantities_that_overflow_or_underflow_are_refused() {
    let d = tmpdir("derived");
    let td = repo().join("examples/dimers-time-dependent.toml");
    let td = td.to_str().unwrap();
    for (args, want) in [
        (
            vec!["--set", "mesh.spacing=1e308"],
            "mesh.spacing: 1e308 is not allowed: the cell length L1 = N1 dx overflows",
        ),
        (
            vec!["--set", "mesh.spacing=1e-300"],
            "mesh.spacing: 1e-300 is not allowed: the cell volume L1 L2 L3 underflows",
        ),
        (
            vec![td, "--set", "fluid.density=1e308"],
            "fluid.density: 1e308 is not allowed: the mass of a mesh cell rho dx^3 overflows",
        ),
        (
            vec![td, "--set", "fluid.density=1e-300"],
            "fluid.density: 1e-300 is not allowed: the velocity state's sum of squares",
        ),
        (
            vec!["--set", "bonds.fene.max_extension=1e-300"],
            "bonds.fene.max_extension: 1e-300 is not allowed: r0^2 underflows",
        ),
        (
            vec!["--set", "fluid.viscosity=1e305"],
            "integrator.dt: 1 is not allowed: the forced response dt/(N mu lam)",
        ),
    ] {
        let o = run(&args, &d);
        let t = text(&o);
        assert!(!o.status.success(), "{args:?} accepted");
        assert!(t.contains(want), "{args:?}:\n  want {want}\n  got {t}");
    }
    // a Gaussian well whose width squared underflows
    let body = r#"
version = 1
[mesh]
cells = [8, 8, 8]
spacing = 10.0
[integrator]
dt = 1.0
steps = 5
[bonds.w]
type = "gaussian_well"
stiffness = 1.0
rest_length = 10.0
width = 1e-200
[[particles]]
builder = "explicit"
positions = [[1.0, 1.0, 1.0], [11.0, 1.0, 1.0]]
bonds = [[0, 1]]
bond = "w"
"#;
    let case = d.join("well.toml");
    std::fs::write(&case, body).unwrap();
    let o = run(&[case.to_str().unwrap()], &d);
    assert!(
        text(&o).contains("bonds.w.width: 1e-200 is not allowed: sigma^2 underflows"),
        "{}",
        text(&o)
    );
}

/// The memory a case needs is compared with what the process may use before anything
/// large is allocated: a 512^3 mesh (6 GiB of fields) and 10^7 particles (the documented
/// maximum) under a 4 GB address-space limit are refused with the estimate, the limit and
/// the way out, not killed by a failed allocation.
#[test]
fn cases_that_do_not_fit_the_address_space_limit_are_refused() {
    let d = tmpdir("rlimit");
    let bin = env!("CARGO_BIN_EXE_selm");
    for (set, key) in [
        ("mesh.cells=[512,512,512]", "mesh.cells"),
        ("particles[0].count=5000000", "particles"),
    ] {
        let o = std::process::Command::new("sh")
            .arg("-c")
            .arg(format!(
                "ulimit -v 4000000 && exec {bin} run --set '{set}' --out {}",
                d.display()
            ))
            .output()
            .unwrap();
        let t = text(&o);
        assert!(!o.status.success(), "{set}: {t}");
        assert!(
            t.contains(&format!("{key}: the run needs about"))
                && t.contains("RLIMIT_AS")
                && t.contains("use a coarser mesh or fewer particles"),
            "{set}: {t}"
        );
        assert!(
            !t.contains("memory allocation") && !t.contains("panicked"),
            "{t}"
        );
    }
    // --dry-run says what a case needs and expects
    let o = selm().args(["run", "--dry-run"]).output().unwrap();
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("memory: about") && t.contains("ms per step"),
        "{t}"
    );
}

/// A syntax error quotes the line and column and some tens of characters around it, for a
/// 10 MB line and an array nested 100 000 deep alike.
#[test]
fn messages_stay_short_for_huge_and_deeply_nested_inputs() {
    let d = tmpdir("bounded");
    let long = d.join("long.toml");
    std::fs::write(
        &long,
        format!("version = 1\nname = \"{}\n", "a".repeat(10_000_000)),
    )
    .unwrap();
    let deep = d.join("deep.toml");
    std::fs::write(
        &deep,
        format!(
            "version = 1\nx = {}{}\n",
            "[".repeat(100_000),
            "]".repeat(100_000)
        ),
    )
    .unwrap();
    let name = d.join("name.toml");
    std::fs::write(
        &name,
        format!(
            "version = 1\n[mesh]\ncells = [8, 8, 8]\nspacing = 1.0\nkernel = \"{}\"\n",
            "k".repeat(1_000_000)
        ),
    )
    .unwrap();
    for (f, want) in [
        (&long, "line 2, column"),
        (&deep, "line 2, column"),
        (&name, "mesh.kernel"),
    ] {
        let o = run(&[f.to_str().unwrap()], &d);
        let t = text(&o);
        assert!(!o.status.success());
        assert!(
            t.len() < 1500,
            "{}: {} bytes of message",
            f.display(),
            t.len()
        );
        assert!(t.contains(want), "{t}");
    }
}

#[test]
fn threads_beyond_the_machine_are_capped_with_a_message() {
    let d = tmpdir("threads");
    let o = run(&["--set", "integrator.steps=2", "--threads", "100000"], &d);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("--threads 100000: this machine runs"), "{t}");
    assert_eq!(summary(&d)["status"], "completed");
}

/// A write that fails (/dev/full: ENOSPC) stops the run with the file named and the way
/// back; the status is "stopped".
#[test]
fn a_failing_write_stops_the_run_naming_the_file() {
    let d = tmpdir("enospc");
    std::os::unix::fs::symlink("/dev/full", d.join("trajectory.xyz")).unwrap();
    let o = run(
        &[
            "--set",
            "integrator.steps=20",
            "--set",
            "output.trajectory_every=5",
        ],
        &d,
    );
    let t = text(&o);
    assert!(!o.status.success(), "{t}");
    assert!(
        t.contains("trajectory.xyz: No space left on device") && t.contains("--resume"),
        "{t}"
    );
    assert_eq!(summary(&d)["status"], "stopped");
}

#[test]
fn malformed_set_paths_are_refused_with_the_form() {
    let d = tmpdir("setpath");
    for bad in [
        "mesh..cells=[8,8,8]",
        "mesh.cells.=3",
        "particles[x].count=2",
        ".seed=3",
    ] {
        let o = run(&["--set", bad], &d);
        let t = text(&o);
        assert!(!o.status.success(), "{bad}");
        assert!(t.contains("is not a key path"), "{bad}: {t}");
    }
}

/// A full disk: a run in a 160 kB tmpfs stops when it fills, naming the file, with the last
/// checkpoint valid; after the space is freed (the tmpfs grown) `--resume` continues, and the
/// outputs equal those of a run that never met the full disk. Needs root (mount).
#[test]
#[ignore = "tier 2 (.ci/tier2): mounts a tmpfs, needs root"]
fn a_full_disk_stops_the_run_and_resume_continues_after_space_is_freed() {
    let d = tmpdir("tmpfs");
    let status = std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=160k", "tmpfs"])
        .arg(&d)
        .status()
        .unwrap();
    assert!(
        status.success(),
        "cannot mount a tmpfs at {} (root needed)",
        d.display()
    );
    struct Unmount(std::path::PathBuf);
    impl Drop for Unmount {
        fn drop(&mut self) {
            let _ = std::process::Command::new("umount").arg(&self.0).status();
        }
    }
    let _guard = Unmount(d.clone());
    let sets = [
        "--set",
        "integrator.steps=300",
        "--set",
        "output.trajectory_every=5",
        "--set",
        "output.thermo_every=5",
        "--set",
        "checkpoint.every=20",
    ];
    let o = run(&sets, &d);
    let t = text(&o);
    assert!(!o.status.success(), "the run fit in 160 kB: {t}");
    assert!(
        t.contains("No space left on device") && t.contains("--resume"),
        "{t}"
    );
    let grow = std::process::Command::new("mount")
        .args(["-o", "remount,size=20m"])
        .arg(&d)
        .status()
        .unwrap();
    assert!(grow.success());
    let o = selm()
        .arg("run")
        .args(sets)
        .arg("--resume")
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(summary(&d)["status"], "completed");
    let whole = tmpdir("tmpfs-whole");
    let o = run(&sets, &whole);
    assert!(o.status.success(), "{}", text(&o));
    for f in ["thermo.csv", "trajectory.xyz", "events.csv"] {
        assert!(
            std::fs::read(d.join(f)).unwrap() == std::fs::read(whole.join(f)).unwrap(),
            "{f} differs after the full disk"
        );
    }
}
