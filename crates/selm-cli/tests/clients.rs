//! Outputs read back by the clients users read them with (tier 2: .ci/tier2 installs ASE,
//! MDAnalysis, OVITO and VTK into a virtual environment and names its python in SELM_PYTHON):
//! trajectory.xyz by `ase.io.read`, MDAnalysis and OVITO, the velocity ImageData and the particle
//! PolyData by VTK's XML readers (what ParaView uses), trajectory.h5 by h5py and
//! MDAnalysis's H5MD reader (written by the selm that .ci/tier2 builds with the feature
//! `h5md` and names in SELM_H5MD_SELM). Each reader must see what selm wrote: frames,
//! particles, element symbols and types, the sheared cell, positions, array sizes.

mod common;

use common::*;
use std::path::Path;

fn python() -> String {
    std::env::var("SELM_PYTHON").unwrap_or_else(|_| {
        panic!(
            "SELM_PYTHON is not set: run the second tier with .ci/tier2, which installs the \
             readers (ASE, MDAnalysis, OVITO, VTK) and sets it"
        )
    })
}

fn read(kind: &str, path: &Path) -> serde_json::Value {
    read_with(kind, &[path])
}

fn read_with(kind: &str, paths: &[&Path]) -> serde_json::Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/clients/read_outputs.py");
    let path = paths[0];
    let o = std::process::Command::new(python())
        .arg(script)
        .arg(kind)
        .args(paths)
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

#[test]
#[ignore = "tier 2 (.ci/tier2): needs ASE, MDAnalysis and OVITO"]
fn ase_mdanalysis_and_ovito_read_the_sheared_trajectory() {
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
    for key in ["ase_cell", "ovito_cell"] {
        let cell: Vec<Vec<f64>> = serde_json::from_value(v[key].clone()).unwrap();
        for (got, want) in cell
            .iter()
            .flatten()
            .zip([l, 0.0, 0.0, 0.0, l, 0.0, fs * l, 0.0, l])
        {
            assert!((got - want).abs() < 1e-9 * l, "{key}: {cell:?}");
        }
    }
    assert_eq!(v["ase_info"]["Step"], 60.0);
    // the wrapped positions of the last frame's first three particles, as selm wrote them
    let want = xyz_frames(&d.join("trajectory.xyz")).pop().unwrap().2[..3].to_vec();
    for key in [
        "ase_last_positions",
        "mda_last_positions",
        "ovito_last_positions",
    ] {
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
    assert_eq!(v["ovito_frames"], 4);
    assert_eq!(v["ovito_particles"], 100);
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
    // the collections ParaView opens: the snapshots at their times, every file readable
    let dt = summary(&d)["case"]["integrator"]["dt"].as_f64().unwrap();
    for (name, points) in [("velocity.pvd", 24 * 24 * 24), ("particles.pvd", 0)] {
        let c = read("pvd", &d.join(name));
        let times: Vec<f64> = serde_json::from_value(c["timesteps"].clone()).unwrap();
        assert_eq!(times.len(), 3, "{name}: {c}");
        for (k, t) in times.iter().enumerate() {
            assert!((t - 20.0 * k as f64 * dt).abs() < 1e-9, "{name}: {c}");
        }
        for p in c["points"].as_array().unwrap() {
            if points > 0 {
                assert_eq!(p, points, "{name}: {c}");
            } else {
                assert!(p.as_u64().unwrap() > 0, "{name}: {c}");
            }
        }
    }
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

/// The selm built with the feature `h5md` (.ci/tier2 builds it and names it).
fn selm_h5md() -> std::process::Command {
    let bin = std::env::var("SELM_H5MD_SELM").unwrap_or_else(|_| {
        panic!(
            "SELM_H5MD_SELM is not set: run the second tier with .ci/tier2, which installs \
             libhdf5 and builds selm with the feature h5md"
        )
    });
    std::process::Command::new(bin)
}

/// Frames of trajectory.xyz: (the Lattice's nine numbers, Step, positions).
fn xyz_frames(path: &Path) -> Vec<(Vec<f64>, u64, Vec<[f64; 3]>)> {
    let text = std::fs::read_to_string(path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut at = 0;
    while at < lines.len() {
        let n: usize = lines[at].trim().parse().unwrap();
        let head = lines[at + 1];
        let lattice = head.split('"').nth(1).unwrap();
        let lattice = lattice.split(' ').map(|x| x.parse().unwrap()).collect();
        let step = head
            .split_whitespace()
            .find_map(|w| w.strip_prefix("Step="))
            .unwrap()
            .parse()
            .unwrap();
        let x = lines[at + 2..at + 2 + n]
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
            .collect();
        out.push((lattice, step, x));
        at += 2 + n;
    }
    out
}

fn f64s(v: &serde_json::Value) -> Vec<f64> {
    fn flat(v: &serde_json::Value, out: &mut Vec<f64>) {
        match v {
            serde_json::Value::Array(a) => a.iter().for_each(|x| flat(x, out)),
            x => out.push(x.as_f64().unwrap()),
        }
    }
    let mut out = Vec::new();
    flat(v, &mut out);
    out
}

fn close(a: f64, b: f64, rel: f64, abs: f64) -> bool {
    (a - b).abs() <= abs + rel * a.abs().max(b.abs())
}

/// The pairs of the Bonds section of a LAMMPS data file, as 0-based indices (its ids are
/// 1..N in order), each sorted.
fn data_file_bonds(path: &Path) -> Vec<[i64; 2]> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().skip_while(|l| l.trim() != "Bonds").skip(1);
    let mut out = Vec::new();
    for l in lines.by_ref() {
        let w: Vec<i64> = l
            .split_whitespace()
            .filter_map(|x| x.parse().ok())
            .collect();
        if w.len() >= 4 {
            let (i, j) = (w[2] - 1, w[3] - 1);
            out.push([i.min(j), i.max(j)]);
        } else if !out.is_empty() {
            break;
        }
    }
    out.sort();
    out
}

/// trajectory.h5 of a sheared Kremer-Grest run through a remap (frame strains of both
/// signs), read by h5py and by MDAnalysis: the H5MD layout, positions and box equal to
/// trajectory.xyz's frames, the observables equal to thermo.csv and stress.csv, the bonds
/// equal to the data file's, and MDAnalysis's frames (in its units, Angstrom and ps) equal
/// to h5py's.
#[test]
#[ignore = "tier 2 (.ci/tier2): needs selm with the feature h5md, h5py and MDAnalysis"]
fn h5py_and_mdanalysis_read_the_h5md_trajectory() {
    let d = tmpdir("client-h5md");
    let case = repo().join("examples/kremer-grest-shear.toml");
    let o = selm_h5md()
        .arg("run")
        .arg(&case)
        .args(["--set", "integrator.steps=120", "--set", "shear.rate=0.02"])
        .args([
            "--set",
            "output.h5md_every=20",
            "--set",
            "output.trajectory_every=20",
        ])
        .args([
            "--set",
            "output.thermo_every=20",
            "--set",
            "output.stress_every=20",
        ])
        .arg("--out")
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let v = read("h5md", &d.join("trajectory.h5"));
    assert_eq!(v["version"], serde_json::json!([1, 1]));
    assert_eq!(v["creator"], "selm");
    assert_eq!(v["dimension"], 3);
    assert_eq!(
        v["boundary"],
        serde_json::json!(["periodic", "periodic", "periodic"])
    );
    assert_eq!(
        [&v["position_unit"], &v["time_unit"], &v["edges_unit"]],
        ["nm", "ns", "nm"]
    );
    assert_eq!(v["maxshape"], serde_json::json!([null, 800, 3]));
    let steps: Vec<u64> = (0..=6).map(|k| 20 * k).collect();
    assert_eq!(v["step"], serde_json::json!(steps));
    assert_eq!(v["edges_step"], serde_json::json!(steps));
    let time = f64s(&v["time"]);
    for (t, s) in time.iter().zip(&steps) {
        assert!(
            close(*t, 0.5 * *s as f64, 1e-12, 0.0),
            "time {t} at step {s}"
        );
    }

    // positions and box: trajectory.xyz's frames (8 decimals)
    let xyz = xyz_frames(&d.join("trajectory.xyz"));
    assert_eq!(xyz.len(), 7);
    let positions = v["positions"].as_array().unwrap();
    let edges = v["edges"].as_array().unwrap();
    let mut tilts = Vec::new();
    for (f, (lattice, step, x)) in xyz.iter().enumerate() {
        assert_eq!(*step, steps[f]);
        let e = f64s(&edges[f]);
        for (a, b) in e.iter().zip(lattice) {
            assert!(
                close(*a, *b, 1e-12, 1e-12),
                "frame {f}: edges {e:?}, xyz {lattice:?}"
            );
        }
        tilts.push(e[6] / e[8]);
        let p = f64s(&positions[f]);
        assert_eq!(p.len(), 3 * x.len());
        for (k, xi) in x.iter().enumerate() {
            for c in 0..3 {
                assert!(
                    (p[3 * k + c] - xi[c]).abs() <= 6e-9,
                    "frame {f} particle {k}: {} in trajectory.h5, {} in trajectory.xyz",
                    p[3 * k + c],
                    xi[c]
                );
            }
        }
    }
    assert!(
        tilts.iter().any(|&s| s > 0.1) && tilts.iter().any(|&s| s < -0.1),
        "the run must cross a remap: frame strains {tilts:?}"
    );

    // unwrapped positions: whole cells from the wrapped ones at strain 0, continuous after
    let un = v["unwrapped"].as_array().unwrap();
    let (w0, u0) = (f64s(&positions[0]), f64s(&un[0]));
    for (a, b) in w0.iter().zip(&u0) {
        let cells = (b - a) / 80.0;
        assert!(
            (cells - cells.round()).abs() < 1e-9,
            "unwrapped {b} vs wrapped {a}"
        );
    }
    for f in 1..un.len() {
        let (a, b) = (f64s(&un[f - 1]), f64s(&un[f]));
        let jump = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(
            jump < 20.0,
            "unwrapped positions jump {jump} nm between frames"
        );
    }

    // species, ids, connectivity
    assert!(v["species"].as_array().unwrap().iter().all(|s| s == 0));
    assert_eq!(v["species_names"], serde_json::json!(["bead"]));
    let ids: Vec<i64> = (0..800).collect();
    assert_eq!(v["id"], serde_json::json!(ids));
    let fene = &v["connectivity"]["fene"];
    assert_eq!(fene["series"], false);
    assert_eq!(fene["particles_group"], "/particles/all");
    let mut bonds: Vec<[i64; 2]> = fene["value"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let (i, j) = (p[0].as_i64().unwrap(), p[1].as_i64().unwrap());
            [i.min(j), i.max(j)]
        })
        .collect();
    bonds.sort();
    assert_eq!(bonds.len(), 760);
    assert_eq!(
        bonds,
        data_file_bonds(&repo().join("examples/data/kg-chains.data"))
    );

    // observables: thermo.csv and stress.csv at the same steps
    let obs = &v["observables"];
    let (th, rows) = csv_table(&d.join("thermo.csv"));
    for name in [
        "strain",
        "frame_strain",
        "potential_energy",
        "shear_rate",
        "remaps",
    ] {
        assert_eq!(obs[name]["step"], serde_json::json!(steps), "{name}");
        let got = f64s(&obs[name]["value"]);
        for (r, g) in rows.iter().zip(&got) {
            let want = r[col(&th, name)];
            assert!(
                close(*g, want, 1e-9, 1e-14),
                "{name}: {g} vs thermo.csv {want}"
            );
        }
    }
    assert_eq!(obs["potential_energy"]["unit"], "amu nm+2 ns-2");
    assert!(f64s(&obs["remaps"]["value"]).last().unwrap() >= &1.0);
    let (sh, srows) = csv_table(&d.join("stress.csv"));
    for term in ["fene", "excluded_volume", "total"] {
        let el = &obs[format!("stress_{term}").as_str()];
        assert_eq!(el["unit"], "amu nm-1 ns-2");
        for (f, r) in srows.iter().enumerate() {
            let m = f64s(&el["value"][f]);
            let sym = |a: usize, b: usize| 0.5 * (m[3 * a + b] + m[3 * b + a]);
            for (c, want) in [
                ("xx", m[0]),
                ("yy", m[4]),
                ("zz", m[8]),
                ("xy", sym(0, 1)),
                ("xz", sym(0, 2)),
                ("yz", sym(1, 2)),
            ] {
                let csv = r[col(&sh, &format!("{term}_{c}"))];
                assert!(
                    close(want, csv, 1e-9, 1e-6),
                    "stress_{term} {c} frame {f}: {want} vs stress.csv {csv}"
                );
            }
        }
    }

    // MDAnalysis: the same frames in Angstrom and ps, the box as lengths and angles
    let mda = v["mda"]["frames"].as_array().unwrap();
    assert_eq!(mda.len(), 7);
    assert_eq!(v["mda"]["units"]["length"], "nm");
    assert_eq!(v["mda"]["units"]["time"], "ns");
    for (f, fr) in mda.iter().enumerate() {
        assert_eq!(fr["step"], steps[f]);
        assert!(close(
            fr["time"].as_f64().unwrap(),
            1e3 * time[f],
            1e-9,
            0.0
        ));
        let s = tilts[f];
        assert!(close(
            fr["strain"].as_f64().unwrap(),
            0.02 * time[f],
            1e-9,
            1e-12
        ));
        let dims = f64s(&fr["dimensions"]);
        let c = 800.0 * (1.0 + s * s).sqrt();
        let beta = (s / (1.0 + s * s).sqrt()).acos().to_degrees();
        for (got, want) in dims.iter().zip([800.0, 800.0, c, 90.0, beta, 90.0]) {
            assert!(
                close(*got, want, 1e-5, 1e-4),
                "frame {f}: dimensions {dims:?}"
            );
        }
        let (p, q) = (f64s(&fr["positions"]), f64s(&positions[f]));
        for (a, b) in p.iter().zip(&q) {
            assert!(
                close(*a, 10.0 * b, 1e-6, 1e-4),
                "frame {f}: MDAnalysis {a} Angstrom, h5py {b} nm"
            );
        }
    }
}

/// A run killed (SIGKILL) after a checkpoint leaves a trajectory.h5 that h5py opens with
/// every frame up to the checkpoint and beyond; resumed, it is cut back to the checkpoint's
/// frame count and continued, and equals a run that was never stopped, dataset by dataset,
/// bit for bit.
#[test]
#[ignore = "tier 2 (.ci/tier2): needs selm with the feature h5md and h5py"]
fn h5md_survives_a_kill_and_resumes_bit_for_bit() {
    let case = repo().join("examples/kremer-grest-shear.toml");
    let args = [
        "--set",
        "integrator.steps=6000",
        "--set",
        "output.h5md_every=10",
        "--set",
        "checkpoint.every=300",
        "--set",
        "shear.rate=0.005",
    ];
    let straight = tmpdir("h5md-straight");
    let o = selm_h5md()
        .arg("run")
        .arg(&case)
        .args(args)
        .arg("--out")
        .arg(&straight)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));

    let killed = tmpdir("h5md-killed");
    let mut child = selm_h5md()
        .arg("run")
        .arg(&case)
        .args(args)
        .arg("--out")
        .arg(&killed)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let checkpoint = killed.join("checkpoint.selm");
    while !checkpoint.exists() {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert!(
        !status.success(),
        "the run finished before it was killed; make it longer"
    );

    let text_of = std::fs::read_to_string(&checkpoint).unwrap();
    let json: serde_json::Value = serde_json::from_str(text_of.lines().nth(1).unwrap()).unwrap();
    let saved = json["offsets"]["trajectory.h5"].as_u64().unwrap();
    let v = read("h5md", &killed.join("trajectory.h5"));
    let frames = v["step"].as_array().unwrap().len() as u64;
    assert!(
        frames >= saved && saved > 0,
        "a killed run's file has {frames} frames, its checkpoint saw {saved}"
    );

    let o = selm_h5md()
        .arg("run")
        .arg(&case)
        .args(args)
        .arg("--resume")
        .arg(&killed)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let same = read_with(
        "h5md_same",
        &[
            &straight.join("trajectory.h5"),
            &killed.join("trajectory.h5"),
        ],
    );
    assert_eq!(same["frames"], serde_json::json!([601, 601]));
    assert!(same["datasets"].as_u64().unwrap() >= 30, "{same}");
    assert_eq!(same["differ"], serde_json::json!([]), "{same}");
}

/// A term that can break is recorded frame by frame: the active tuples first, -1 after.
/// A bond pulled apart by an external force breaks between two frames (events.csv), and
/// trajectory.h5 lists it before and not after.
#[test]
#[ignore = "tier 2 (.ci/tier2): needs selm with the feature h5md and h5py"]
fn h5md_records_the_bonds_that_break() {
    let d = tmpdir("h5md-breaking");
    let case = d.join("case.toml");
    std::fs::write(
        &case,
        r#"version = 1
name = "h5md-breaking"
seed = 7

[mesh]
cells = [16, 16, 16]
spacing = 5.0

[integrator]
dt = 1.0
steps = 200

[bonds.link]
type = "gaussian_well"
stiffness = 2.9932e5
rest_length = 10.0
width = 2.0
break_at = 3.0

[[particles]]
builder = "explicit"
positions = [[30.0, 40.0, 40.0], [40.0, 40.0, 40.0], [50.0, 40.0, 40.0]]
bonds = [[0, 1], [1, 2]]
bond = "link"

[[external_force]]
particles = [2]
force = [3.0e7, 0.0, 0.0]

[fluid]
net_force = "backflow"

[output]
thermo_every = 20
h5md_every = 20
"#,
    )
    .unwrap();
    let out = d.join("out");
    let o = selm_h5md()
        .arg("run")
        .arg(&case)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let events = csv_rows(&out.join("events.csv"));
    assert_eq!(events.len(), 2, "one bond breaks: {events:?}");
    let e: Vec<&str> = events[1].split(',').collect();
    assert_eq!((e[2], e[3], e[5]), ("break", "link", "1 2"));
    let broke_at: u64 = e[0].parse().unwrap();
    let v = read("h5md", &out.join("trajectory.h5"));
    let link = &v["connectivity"]["link"];
    assert_eq!(link["series"], true);
    assert_eq!(link["particles_group"], "/particles/all");
    let steps: Vec<u64> = link["step"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_u64().unwrap())
        .collect();
    assert_eq!(steps, (0..=10).map(|k| 20 * k).collect::<Vec<_>>());
    for (f, s) in steps.iter().enumerate() {
        let want = if *s < broke_at {
            serde_json::json!([[0, 1], [1, 2]])
        } else {
            serde_json::json!([[0, 1], [-1, -1]])
        };
        assert_eq!(
            link["value"][f], want,
            "frame {f} (step {s}), broke at {broke_at}"
        );
    }
}

/// Data files written by LAMMPS itself (`write_data` of the serial LAMMPS 2020 in the
/// selm-lammps wheel, which .ci/tier2 installs), in the atom styles bond, angle, molecular
/// and full, with a triclinic box tilted along xz and chains across the periodic faces
/// (image flags): selm reads each with the positions LAMMPS unwraps (`xu yu zu`, to
/// 1e-9 nm), the species of its atom types, and the bonds and angles by type (read back
/// from trajectory.h5's first frame and connectivity).
#[test]
#[ignore = "tier 2 (.ci/tier2): needs selm-lammps, selm with the feature h5md, and h5py"]
fn lammps_written_data_files_are_read_as_lammps_holds_them() {
    let d = tmpdir("lammps-written");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/clients/lammps_write_data.py");
    let o = std::process::Command::new(python())
        .arg(script)
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let lammps: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for style in ["bond", "angle", "molecular", "full"] {
        let l = &lammps[style];
        assert_eq!(l["lammps_version"], 20201029, "{style}");
        let text_of = std::fs::read_to_string(l["file"].as_str().unwrap()).unwrap();
        assert!(text_of.contains(&format!("Atoms # {style}")), "{style}");
        assert!(
            text_of.contains("0.0 8.0 0.0 xy xz yz"),
            "{style}: the tilt"
        );
        let angles = style != "bond";
        let mut case = format!(
            "version = 1
seed = 3
[mesh]
cells = [10, 10, 10]
spacing = 4.0
[integrator]
dt = 0.5
steps = 1
[bonds.soft]
type = \"harmonic\"
stiffness = 1.0e5
rest_length = 3.0
[bonds.stiff]
type = \"harmonic\"
stiffness = 4.0e5
rest_length = 3.0
[output]
thermo_every = 1
h5md_every = 1
[[particles]]
builder = \"lammps_data\"
file = \"{style}.data\"
atom_types = {{ 1 = \"end\", 2 = \"middle\" }}
bond_types = {{ 1 = \"soft\", 2 = \"stiff\" }}
"
        );
        if angles {
            case += "angle_types = { 1 = \"bend\" }\n[angles.bend]\ntype = \"bending\"\n\
                     stiffness = 1.0e6\n";
        }
        let path = d.join(format!("{style}.toml"));
        std::fs::write(&path, case).unwrap();
        let out = d.join(format!("out-{style}"));
        let o = selm_h5md()
            .arg("run")
            .arg(&path)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{style}: {}", text(&o));
        let v = read("h5md", &out.join("trajectory.h5"));
        // positions: LAMMPS's unwrapped ones, as selm holds them at the start
        let got = f64s(&v["unwrapped"][0]);
        let want = f64s(&l["unwrapped"]);
        assert_eq!(got.len(), want.len(), "{style}");
        for (k, (a, b)) in got.iter().zip(&want).enumerate() {
            assert!(
                (a - b).abs() < 1e-9,
                "{style}: atom {} component {}: selm {a}, LAMMPS {b}",
                k / 3 + 1,
                k % 3
            );
        }
        // the file's images are not all zero: the reader did unwrap
        assert!(f64s(&l["images"]).iter().any(|&i| i != 0.0));
        // species by atom type
        let names: Vec<String> = v["species_names"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s.as_str().unwrap().to_string())
            .collect();
        let species: Vec<&str> = v["species"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| names[s.as_u64().unwrap() as usize].as_str())
            .collect();
        let types = [1, 2, 2, 1, 1, 2, 2, 1, 1, 2, 1];
        let expect: Vec<&str> = types
            .iter()
            .map(|&t| if t == 1 { "end" } else { "middle" })
            .collect();
        assert_eq!(species, expect, "{style}");
        // bonds and angles by type, as 0-based indices
        let listed = |name: &str| -> Vec<Vec<i64>> {
            let mut t: Vec<Vec<i64>> = v["connectivity"][name]["value"]
                .as_array()
                .map(|a| {
                    a.iter()
                        .map(|r| {
                            r.as_array()
                                .unwrap()
                                .iter()
                                .map(|x| x.as_i64().unwrap())
                                .collect()
                        })
                        .collect()
                })
                .unwrap_or_default();
            t.sort();
            t
        };
        let given = |key: &str, ty: i64| -> Vec<Vec<i64>> {
            let mut t: Vec<Vec<i64>> = l[key]
                .as_array()
                .unwrap()
                .iter()
                .filter(|r| r[0].as_i64() == Some(ty))
                .map(|r| {
                    r.as_array().unwrap()[1..]
                        .iter()
                        .map(|x| x.as_i64().unwrap() - 1)
                        .collect()
                })
                .collect();
            t.sort();
            t
        };
        assert_eq!(listed("soft"), given("bonds", 1), "{style}");
        assert_eq!(listed("stiff"), given("bonds", 2), "{style}");
        assert_eq!(listed("soft").len() + listed("stiff").len(), 8);
        if angles {
            assert_eq!(listed("bend"), given("angles", 1), "{style}");
            assert_eq!(listed("bend").len(), 4);
        }
    }
}
