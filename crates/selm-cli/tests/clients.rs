//! Outputs read back by the clients users read them with (tier 2: .ci/tier2 installs ASE,
//! MDAnalysis and VTK into a virtual environment and names its python in SELM_PYTHON):
//! trajectory.xyz by `ase.io.read` and MDAnalysis, the velocity ImageData and the particle
//! PolyData by VTK's XML readers (what ParaView uses). Each reader must see what selm wrote:
//! frames, particles, element symbols and types, the sheared cell, positions, array sizes.

mod common;

use common::*;
use std::path::Path;

fn python() -> String {
    std::env::var("SELM_PYTHON").unwrap_or_else(|_| {
        panic!(
            "SELM_PYTHON is not set: run the second tier with .ci/tier2, which installs the \
             readers (ASE, MDAnalysis, VTK) and sets it"
        )
    })
}

fn read(kind: &str, path: &Path) -> serde_json::Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/clients/read_outputs.py");
    let o = std::process::Command::new(python())
        .arg(script)
        .arg(kind)
        .arg(path)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{kind} {}: {}",
        path.display(),
        text(&o)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

/// The wrapped positions of the last frame's first three particles, as selm wrote them.
fn last_positions(traj: &str) -> Vec<[f64; 3]> {
    let lines: Vec<&str> = traj.lines().collect();
    let n: usize = lines[0].trim().parse().unwrap();
    let first = lines.len() - n;
    lines[first..first + 3]
        .iter()
        .map(|l| {
            let w: Vec<f64> = l
                .split_whitespace()
                .skip(1)
                .take(3)
                .map(|x| x.parse().unwrap())
                .collect();
            [w[0], w[1], w[2]]
        })
        .collect()
}

#[test]
#[ignore = "tier 2 (.ci/tier2): needs ASE and MDAnalysis"]
fn ase_and_mdanalysis_read_the_sheared_trajectory() {
    let d = tmpdir("client-xyz");
    let o = selm()
        .arg("run")
        .arg(repo().join("examples/dimers-steady-shear.toml"))
        .args([
            "--set",
            "integrator.steps=60",
            "--set",
            "shear.rate=0.02",
            "--set",
            "output.trajectory_every=20",
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let traj = std::fs::read_to_string(d.join("trajectory.xyz")).unwrap();
    let v = read("xyz", &d.join("trajectory.xyz"));
    assert_eq!(v["ase_frames"], 4);
    assert_eq!(v["ase_atoms"], 100);
    assert_eq!(v["ase_symbols"], serde_json::json!(["C"]));
    assert_eq!(v["ase_types"], serde_json::json!([1]));
    assert_eq!(v["ase_pbc"], serde_json::json!([true, true, true]));
    // the sheared cell: a3 = (s_f L3, 0, L3) at the last frame
    let s = summary(&d);
    let fs = s["shear"]["frame_strain"].as_f64().unwrap();
    let l = 36.0 * 11.25;
    let cell: Vec<Vec<f64>> = serde_json::from_value(v["ase_cell"].clone()).unwrap();
    for (got, want) in cell
        .iter()
        .flatten()
        .zip([l, 0.0, 0.0, 0.0, l, 0.0, fs * l, 0.0, l])
    {
        assert!((got - want).abs() < 1e-9 * l, "{cell:?}");
    }
    assert_eq!(v["ase_info"]["Step"], 60.0);
    let want = last_positions(&traj);
    for key in ["ase_last_positions", "mda_last_positions"] {
        let got: Vec<[f64; 3]> = serde_json::from_value(v[key].clone()).unwrap();
        // MDAnalysis keeps single precision
        let tol = if key.starts_with("mda") { 1e-4 } else { 1e-9 };
        for (g, w) in got.iter().zip(&want) {
            for a in 0..3 {
                assert!(
                    (g[a] - w[a]).abs() <= tol * w[a].abs().max(1.0),
                    "{key}: {g:?} vs {w:?}"
                );
            }
        }
    }
    assert_eq!(v["mda_frames"], 4);
    assert_eq!(v["mda_atoms"], 100);
    assert_eq!(v["mda_names"], serde_json::json!(["C"]));
}

#[test]
#[ignore = "tier 2 (.ci/tier2): needs VTK"]
fn vtk_reads_the_velocity_and_particle_snapshots() {
    let d = tmpdir("client-vtk");
    let o = selm()
        .arg("run")
        .arg(repo().join("examples/dimers-time-dependent.toml"))
        .args([
            "--set",
            "integrator.steps=40",
            "--set",
            "output.velocity_every=20",
            "--set",
            "output.snapshot_every=20",
            "--set",
            "output.spectrum_every=0",
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let v = read("vti", &d.join("velocity-0000000040.vti"));
    assert_eq!(v["points"], 24 * 24 * 24);
    assert_eq!(v["dimensions"], serde_json::json!([24, 24, 24]));
    assert_eq!(v["components"], 3);
    assert_eq!(v["finite"], true);
    // a thermal fluid at rest on average: the mean of each component is far below the rms
    let rms = v["rms"].as_f64().unwrap();
    assert!(rms > 0.0);
    for m in v["mean"].as_array().unwrap() {
        assert!(m.as_f64().unwrap().abs() < 0.2 * rms, "{v}");
    }
    // an unsheared run: the identity direction
    assert_eq!(
        v["direction"],
        serde_json::json!([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    );
    // the vesicle's PolyData
    let d = tmpdir("client-vtp");
    let o = selm()
        .arg("run")
        .arg(repo().join("examples/vesicle-oscillatory.toml"))
        .args([
            "--set",
            "integrator.steps=10",
            "--set",
            "output.snapshot_every=10",
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let p = read("vtp", &d.join("particles-0000000010.vtp"));
    assert_eq!(p["points"], 162);
    assert_eq!(p["lines"], 480);
    assert_eq!(p["polys"], 320);
    assert_eq!(p["species"], serde_json::json!([3]));
    assert_eq!(p["force_components"], 3);
}

/// `selm validate --quick` prints every check with its criterion, lower bounds as such.
#[test]
#[ignore = "tier 2 (.ci/tier2): the quick physics checks, two minutes"]
fn validate_prints_every_check_with_its_criterion() {
    let o = selm().args(["validate", "--quick"]).output().unwrap();
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    let power = t
        .lines()
        .find(|l| l.starts_with("FENE test power"))
        .unwrap_or_else(|| panic!("{t}"));
    assert!(
        power.contains(">= 4.000000e0") && power.ends_with("PASS"),
        "{power}"
    );
    assert!(t.contains("kernel moments of peskin4"), "{t}");
    assert!(t.contains(" 0 failed"), "{t}");
}
