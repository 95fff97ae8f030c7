//! End-to-end tests of the `selm` command: documented input errors, example cases, outputs,
//! stopping on a broken state, thread-count independence, and the mobility tool.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn selm() -> Command {
    Command::new(env!("CARGO_BIN_EXE_selm"))
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("selm-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Every file in tests/bad/ states its expected error on a `#^` line (the lumol idiom).
#[test]
fn every_documented_input_error_is_reported_with_its_message() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad");
    let doc = std::fs::read_to_string(repo().join("docs/case-file.md")).unwrap();
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let body = std::fs::read_to_string(&path).unwrap();
        let expected = body
            .lines()
            .find_map(|l| l.strip_prefix("#^ "))
            .unwrap_or_else(|| panic!("{} has no #^ line", path.display()));
        let out = tmpdir(&format!("bad-{n}"));
        let o = selm()
            .arg("run")
            .arg(&path)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let t = text(&o);
        assert!(!o.status.success(), "{} was accepted", path.display());
        assert!(
            t.contains(expected),
            "{}:\n  expected: {expected}\n  got: {t}",
            path.display()
        );
        assert!(!t.contains("panicked"), "{t}");
        // the documentation lists each error
        let stem = path.file_stem().unwrap().to_string_lossy().to_string();
        assert!(
            doc.contains(&format!("`{stem}`")),
            "docs/case-file.md does not list `{stem}`"
        );
        n += 1;
    }
    assert!(n >= 20, "only {n} bad-input cases");
}

#[test]
fn set_overrides_and_unknown_keys_in_overrides_are_checked() {
    let out = tmpdir("set-bad");
    let o = selm()
        .args(["run", "--set", "fluid.viscosty=2.0", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        text(&o).contains("fluid.viscosty: unknown field `viscosty`"),
        "{}",
        text(&o)
    );
    let o = selm().args(["run", "--set", "novalue"]).output().unwrap();
    assert!(text(&o).contains("is not key.path=value"), "{}", text(&o));
}

#[test]
fn unwritable_output_directory_is_a_clear_error() {
    let d = tmpdir("unwritable");
    let file = d.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let o = selm()
        .args(["run", "--set", "integrator.steps=2", "--out"])
        .arg(file.join("sub"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let t = text(&o);
    assert!(
        t.contains("cannot be created; choose another with --out"),
        "{t}"
    );
}

fn csv_rows(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(String::from)
        .collect()
}

/// The embedded default and every example case run (shortened) and write their outputs.
#[test]
fn default_and_example_cases_run_and_write_outputs() {
    let mut cases: Vec<Option<PathBuf>> = vec![None];
    for e in std::fs::read_dir(repo().join("examples")).unwrap() {
        let p = e.unwrap().path();
        // the pair-mobility study is not a run case; its own test runs it
        let study = std::fs::read_to_string(&p).is_ok_and(|t| t.contains("[pair_mobility]"));
        if p.extension().is_some_and(|x| x == "toml") && !study {
            cases.push(Some(p));
        }
    }
    for (k, c) in cases.iter().enumerate() {
        let out = tmpdir(&format!("example-{k}"));
        let mut cmd = selm();
        cmd.arg("run");
        if let Some(p) = c {
            cmd.arg(p);
        }
        let o = cmd
            .args([
                "--set",
                "integrator.steps=60",
                "--set",
                "output.thermo_every=20",
                "--set",
                "output.trajectory_every=30",
                "--out",
            ])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{c:?}: {}", text(&o));
        let rows = csv_rows(&out.join("thermo.csv"));
        assert_eq!(rows.len(), 1 + 4, "header + steps 0, 20, 40, 60");
        assert!(rows[0].starts_with("step,time,strain,shear_rate"));
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(summary["status"], "completed");
        assert_eq!(summary["steps_completed"], 60);
        assert!(summary["case"]["mesh"]["cells"].is_array());
        assert!(summary["final"]["energy_per_particle_kT"]
            .as_f64()
            .unwrap()
            .is_finite());
        // extended XYZ: count line, comment with Lattice and Properties, then M lines
        let xyz = csv_rows(&out.join("trajectory.xyz"));
        let m: usize = xyz[0].trim().parse().unwrap();
        assert!(xyz[1].contains("Lattice=\"") && xyz[1].contains("Properties=species:S:1:pos:R:3"));
        assert_eq!(xyz.len(), 3 * (m + 2), "frames at steps 0, 30, 60");
    }
}

/// The same case and seed give the same numbers with one or two threads.
#[test]
fn results_do_not_depend_on_the_thread_count() {
    let mut outs = Vec::new();
    for t in ["1", "2"] {
        let out = tmpdir(&format!("threads-{t}"));
        let o = selm()
            .args([
                "run",
                "--set",
                "integrator.steps=40",
                "--set",
                "output.thermo_every=10",
                "--threads",
                t,
                "--out",
            ])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        outs.push((
            std::fs::read_to_string(out.join("thermo.csv")).unwrap(),
            std::fs::read_to_string(out.join("trajectory.xyz")).unwrap(),
        ));
    }
    assert_eq!(outs[0], outs[1]);
    // under shear, through a remap (strain 0.8 at 40 steps)
    let sheared = repo().join("examples/dimers-steady-shear.toml");
    let mut sh = Vec::new();
    for t in ["1", "2"] {
        let out = tmpdir(&format!("threads-shear-{t}"));
        let o = selm()
            .arg("run")
            .arg(&sheared)
            .args([
                "--set",
                "integrator.steps=40",
                "--set",
                "shear.rate=0.02",
                "--set",
                "output.thermo_every=10",
                "--set",
                "output.trajectory_every=20",
                "--threads",
                t,
                "--out",
            ])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        sh.push((
            std::fs::read_to_string(out.join("thermo.csv")).unwrap(),
            std::fs::read_to_string(out.join("trajectory.xyz")).unwrap(),
        ));
    }
    assert!(sh[0].0.lines().last().unwrap().contains(",1,"), "one remap");
    assert_eq!(sh[0], sh[1]);
    // and a different seed gives different numbers
    let out = tmpdir("threads-seed");
    let o = selm()
        .args([
            "run",
            "--set",
            "integrator.steps=40",
            "--set",
            "output.thermo_every=10",
            "--seed",
            "5",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_ne!(
        std::fs::read_to_string(out.join("thermo.csv")).unwrap(),
        outs[0].0
    );
}

const PULLED_DIMER: &str = r#"
version = 1
[mesh]
cells = [8, 8, 8]
spacing = 10.0
[fluid]
fluctuations = false
[integrator]
dt = 1.0
steps = 1000
[bonds.fene]
type = "fene"
stiffness = 1.0e4
max_extension = 30.0
[[particles]]
builder = "explicit"
positions = [[20.0, 20.0, 20.0], [30.0, 20.0, 20.0]]
bonds = [[0, 1]]
bond = "fene"
[[external_force]]
particles = [0]
force = [-2.0e9, 0.0, 0.0]
[[external_force]]
particles = [1]
force = [2.0e9, 0.0, 0.0]
[output]
thermo_every = 1
trajectory_every = 1
"#;

/// Writes `body` as a case in a fresh directory and runs it; returns the output and its dir.
fn run_case(name: &str, body: &str) -> (Output, PathBuf) {
    let d = tmpdir(name);
    let case = d.join("case.toml");
    std::fs::write(&case, body).unwrap();
    let out = d.join("out");
    let o = selm()
        .arg("run")
        .arg(&case)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    (o, out)
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// A FENE bond pulled past r0 (equal and opposite forces, net zero) stops the run with the
/// bond, step and time named; the outputs written so far are kept.
#[test]
fn overstretched_fene_bond_stops_the_run_and_keeps_outputs() {
    let (o, out) = run_case("fene-stop", PULLED_DIMER);
    let t = text(&o);
    assert!(!o.status.success(), "{t}");
    assert!(
        t.contains("FENE bond 0 (particles 0 and 1)") && t.contains("maximum extension"),
        "{t}"
    );
    assert!(t.contains("step ") && t.contains("(t = "), "{t}");
    let s = summary(&out);
    assert_eq!(s["status"], "stopped");
    let done = s["steps_completed"].as_u64().unwrap();
    assert!(done < 1000);
    assert!(s["error"].as_str().unwrap().contains("FENE bond 0"));
    let rows = csv_rows(&out.join("thermo.csv"));
    assert_eq!(
        rows.len() as u64,
        1 + done + 1,
        "every completed step is in thermo.csv"
    );
    assert!(!std::fs::read_to_string(out.join("thermo.csv"))
        .unwrap()
        .contains("NaN"));
}

/// A state that turns non-finite stops the run with a diagnosis; no NaN is written.
#[test]
fn non_finite_state_stops_with_a_diagnosis() {
    let body = PULLED_DIMER
        .replace(
            "fluctuations = false",
            "fluctuations = false\nviscosity = 1.0e-300",
        )
        .replace("2.0e9", "1.0e300");
    let (o, out) = run_case("nan-stop", &body);
    let t = text(&o);
    assert!(!o.status.success(), "{t}");
    assert!(t.contains("non-finite displacement"), "{t}");
    assert_eq!(summary(&out)["status"], "stopped");
    for f in ["thermo.csv", "trajectory.xyz"] {
        let c = std::fs::read_to_string(out.join(f)).unwrap().to_lowercase();
        assert!(
            !c.contains("nan") && !c.contains("inf"),
            "{f} holds a non-finite value"
        );
    }
}

/// `selm mobility --json`: one object with a symmetric 3M x 3M matrix whose self block
/// matches the cell-averaged self mobility within its spread over positions (+-0.7 %).
#[test]
fn mobility_tool_prints_the_matrix() {
    let o = selm()
        .args([
            "mobility",
            "--cells",
            "16,16,16",
            "--dx",
            "1",
            "--viscosity",
            "1",
            "--at",
            "3.3,4.1,5.7",
            "--at",
            "9,9,9",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let h: Vec<Vec<f64>> = serde_json::from_value(v["mobility"].clone()).unwrap();
    assert_eq!(h.len(), 6);
    for i in 0..6 {
        for j in 0..6 {
            assert!((h[i][j] - h[j][i]).abs() < 1e-12 * h[0][0]);
        }
    }
    let self_avg = 0.621481 / (6.0 * std::f64::consts::PI);
    let tr = (h[0][0] + h[1][1] + h[2][2]) / 3.0;
    assert!((tr / self_avg - 1.0).abs() < 0.01, "{tr} vs {self_avg}");
    // sheared frame accepted; bad input named
    let o = selm()
        .args([
            "mobility",
            "--cells",
            "16,3,16",
            "--dx",
            "1",
            "--viscosity",
            "1",
            "--at",
            "1,1,1",
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(text(&o).contains("--cells: 3 is too small"), "{}", text(&o));
    let o = selm()
        .args([
            "mobility",
            "--cells",
            "8,8,8",
            "--dx",
            "1",
            "--viscosity",
            "1",
            "--strain",
            "-0.3",
            "--at",
            "1,1,1",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn bench_reports_step_floor_ratio_and_breakdown() {
    let o = selm()
        .args([
            "bench",
            "--cells",
            "12",
            "--particles",
            "10",
            "--steps",
            "20",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for k in ["step_seconds", "fft_floor_seconds", "ratio"] {
        assert!(v[k].as_f64().unwrap() > 0.0, "{k}");
    }
    for s in [
        "forces",
        "spread",
        "fft_forward",
        "solve_noise",
        "fft_inverse",
        "interpolate",
        "update",
    ] {
        assert!(v["breakdown"][s].is_number(), "{s}");
    }
    // with shear and the overheads: both measured in the same process
    let o = selm()
        .args([
            "bench",
            "--cells",
            "12",
            "--particles",
            "10",
            "--steps",
            "16",
            "--json",
            "--shear-rate",
            "1e-3",
            "--overheads",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["shear"]["step_seconds"].as_f64().unwrap() > 0.0);
    assert!(v["overheads"]["guards_off_step_seconds"].as_f64().unwrap() > 0.0);
    assert!(v["overheads"]["checkpoint_bytes"].as_u64().unwrap() > 100);
}

const SHEARED: &str = r#"
version = 1
seed = 5
[mesh]
cells = [16, 8, 8]
spacing = 10.0
[integrator]
dt = 1.0
steps = 300
[bonds.spring]
type = "harmonic"
stiffness = 2.0e4
rest_length = 15.0
[[particles]]
builder = "explicit"
positions = [[10.0, 10.0, 75.0], [20.0, 12.0, 85.0], [40.0, 40.0, 2.0]]
bonds = [[0, 1]]
bond = "spring"
[shear]
protocol = "steady"
rate = 1.0e-2
start = 20.0
[output]
thermo_every = 10
trajectory_every = 100
"#;

/// thermo.csv and summary.json carry time, strain, frame strain, rate and remaps; the
/// strain is the closed form rate (t - start), the remap count follows it (c = N1/N3 = 2).
#[test]
fn sheared_run_reports_strain_rate_and_remaps() {
    let (o, out) = run_case("sheared", SHEARED);
    assert!(o.status.success(), "{}", text(&o));
    let rows = csv_rows(&out.join("thermo.csv"));
    let head: Vec<&str> = rows[0].split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let (ct, cs, cr, cf, cm) = (
        col("time"),
        col("strain"),
        col("shear_rate"),
        col("frame_strain"),
        col("remaps"),
    );
    let mut last_remaps = 0;
    for r in &rows[1..] {
        let v: Vec<f64> = r.split(',').map(|x| x.parse().unwrap()).collect();
        let t = v[ct];
        let want = 1.0e-2 * (t - 20.0).max(0.0);
        assert!((v[cs] - want).abs() <= 1e-14 * want.max(1.0), "{r}");
        assert_eq!(v[cr], if t >= 20.0 { 1.0e-2 } else { 0.0 });
        // s = s_f + 2 k with s_f in [-1, 1]
        assert!(v[cf].abs() <= 1.0);
        assert!((v[cs] - v[cf] - 2.0 * v[cm]).abs() < 1e-12, "{r}");
        assert!(v[cm] as u64 >= last_remaps);
        last_remaps = v[cm] as u64;
    }
    assert_eq!(last_remaps, 1, "strain 2.8 with period 2 remaps once");
    let s = summary(&out);
    assert_eq!(s["shear"]["protocol"], "steady");
    assert_eq!(s["shear"]["remaps"], 1);
    assert!((s["shear"]["strain"].as_f64().unwrap() - 2.8).abs() < 1e-12);
    assert_eq!(s["final"]["remaps"], 1);
    // the trajectory's lattice is the frame's: a3 = (s_f L3, 0, L3)
    let xyz = csv_rows(&out.join("trajectory.xyz"));
    let last = &xyz[xyz.len() - 4];
    assert!(
        last.contains("Strain=2.8") && last.contains("Remaps=1"),
        "{last}"
    );
}

#[test]
fn a_face_moving_more_than_a_cell_per_step_is_warned_about() {
    let body = SHEARED.replace("rate = 1.0e-2", "rate = 0.2");
    let (o, _) = run_case("shear-warn", &body.replace("steps = 300", "steps = 5"));
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains(
            "warning: at the largest shear rate the sheared face moves 1.600 mesh cells per step"
        ),
        "{}",
        text(&o)
    );
}

/// `--strain` past 1/2 is remapped as a run would: 0.7 on a cubic mesh is the frame -0.3.
#[test]
fn mobility_at_a_large_strain_is_the_remapped_frame() {
    let h_at = |strain: &str, cells: &str| {
        let o = selm()
            .args([
                "mobility",
                "--cells",
                cells,
                "--dx",
                "1",
                "--viscosity",
                "1",
                "--strain",
                strain,
                "--at",
                "1.2,2.5,3.7",
                "--json",
            ])
            .output()
            .unwrap();
        (o.status.success(), text(&o), o.stdout)
    };
    let (ok1, t1, a) = h_at("0.7", "8,8,8");
    let (ok2, t2, b) = h_at("-0.3", "8,8,8");
    assert!(ok1 && ok2, "{t1} {t2}");
    let a: serde_json::Value = serde_json::from_slice(&a).unwrap();
    let b: serde_json::Value = serde_json::from_slice(&b).unwrap();
    assert!((a["frame_strain"].as_f64().unwrap() + 0.3).abs() < 1e-15);
    let (ha, hb): (Vec<Vec<f64>>, Vec<Vec<f64>>) = (
        serde_json::from_value(a["mobility"].clone()).unwrap(),
        serde_json::from_value(b["mobility"].clone()).unwrap(),
    );
    for (ra, rb) in ha.iter().zip(&hb) {
        for (x, y) in ra.iter().zip(rb) {
            assert!((x - y).abs() < 1e-12 * ha[0][0]);
        }
    }
    // the strain-dependent blob: H13 is non-zero in a sheared frame
    assert!(ha[0][2].abs() > 1e-3 * ha[0][0]);
    let (ok, t, _) = h_at("0.7", "12,8,8");
    assert!(
        !ok && t.contains("needs a remap, which needs N1 a multiple of N3"),
        "{t}"
    );
}

/// A small gel sheared hard: links break, each breaking is logged once with a length past
/// r0 + 3 sigma, the count matches summary.json, and stress.csv has a column block per term.
#[test]
fn gel_links_break_and_are_logged() {
    let gel = std::fs::read_to_string(repo().join("examples/gel-shear.toml")).unwrap();
    let d = tmpdir("gel-break");
    let case = d.join("gel.toml");
    std::fs::write(&case, gel).unwrap();
    let out = d.join("out");
    let o = selm()
        .arg("run")
        .arg(&case)
        .args([
            "--set",
            "mesh.cells=[24, 24, 24]",
            "--set",
            "particles[0].chains=12",
            "--set",
            "shear.rate=0.02",
            "--set",
            "integrator.steps=300",
            "--set",
            "output.stress_every=10",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let ev = csv_rows(&out.join("events.csv"));
    assert_eq!(ev[0], "step,time,event,term,tuple,particles,length");
    let n = ev.len() - 1;
    assert!(n >= 3, "only {n} links broke");
    let mut tuples = std::collections::BTreeSet::new();
    for r in &ev[1..] {
        let f: Vec<&str> = r.split(',').collect();
        assert_eq!(f[2], "break");
        assert_eq!(f[3], "link");
        assert!(tuples.insert(f[4].to_string()), "link {} broke twice", f[4]);
        let len: f64 = f[6].parse().unwrap();
        assert!(len > 45.0, "{r}");
    }
    assert_eq!(summary(&out)["broken_tuples"], n as u64);
    let head = csv_rows(&out.join("stress.csv"))[0].clone();
    for t in ["chain", "chain_bending", "link", "link_angle", "total"] {
        assert!(
            head.contains(&format!(",{t}_xz,")) || head.ends_with(&format!("{t}_yz")),
            "{head}"
        );
    }
}

/// Steady shear with [analysis]: eta_p in summary.json is the mean sigma_13 of stress.csv
/// after the transient over the rate, with a positive error; oscillatory shear gives G', G''.
#[test]
fn analysis_gives_viscosity_and_moduli() {
    let sheared = repo().join("examples/dimers-steady-shear.toml");
    let d = tmpdir("analysis-steady");
    let o = selm()
        .arg("run")
        .arg(&sheared)
        .args([
            "--set",
            "integrator.steps=400",
            "--set",
            "shear.rate=2e-3",
            "--set",
            "analysis.transient=100.0",
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let rows = csv_rows(&d.join("stress.csv"));
    let head: Vec<&str> = rows[0].split(',').collect();
    let (ct, cxz) = (
        head.iter().position(|h| *h == "time").unwrap(),
        head.iter().position(|h| *h == "total_xz").unwrap(),
    );
    let vals: Vec<f64> = rows[1..]
        .iter()
        .map(|r| {
            r.split(',')
                .map(|x| x.parse::<f64>().unwrap())
                .collect::<Vec<_>>()
        })
        .filter(|v| v[ct] >= 100.0)
        .map(|v| v[cxz])
        .collect();
    assert_eq!(vals.len(), 31, "samples at t = 100, 110, ..., 400");
    let eta = vals.iter().sum::<f64>() / vals.len() as f64 / 2e-3;
    let a = &summary(&d)["analysis"];
    let got = a["eta_p"]["mean"].as_f64().unwrap();
    assert!((got - eta).abs() <= 1e-6 * eta.abs(), "{got} vs {eta}");
    assert!(a["eta_p"]["se"].as_f64().unwrap() > 0.0);
    assert!(a["psi_1"]["mean"].as_f64().unwrap().is_finite());
    assert_eq!(a["samples"], 31);
    let ves = repo().join("examples/vesicle-oscillatory.toml");
    let d = tmpdir("analysis-osc");
    let o = selm()
        .arg("run")
        .arg(&ves)
        .args([
            "--set",
            "integrator.steps=600",
            "--set",
            "analysis.transient=0.0",
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let a = &summary(&d)["analysis"];
    for k in ["storage_modulus", "loss_modulus"] {
        assert!(a[k]["mean"].as_f64().unwrap().is_finite(), "{a}");
        assert!(a[k]["se"].as_f64().unwrap() > 0.0, "{a}");
    }
    assert!(a["extension_moments"]["xx"]["mean"].as_f64().unwrap() > 0.0);
}

/// --replicas R: R runs with distinct derived seeds, each reproducible on its own, and the
/// pointwise replica average of sigma_13 and eta_p(t) in replicas.csv.
#[test]
fn replicas_average_the_time_dependent_viscosity() {
    let case = repo().join("examples/dimers-steady-shear.toml");
    let d = tmpdir("replicas");
    let args = [
        "--set",
        "integrator.steps=200",
        "--set",
        "shear.rate=2e-3",
        "--set",
        "analysis.transient=50.0",
        "--set",
        "output.trajectory_every=0",
    ];
    let o = selm()
        .arg("run")
        .arg(&case)
        .args(args)
        .args(["--replicas", "3", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("replicas.json")).unwrap()).unwrap();
    let seeds: Vec<u64> = serde_json::from_value(j["seeds"].clone()).unwrap();
    assert_eq!(seeds.len(), 3);
    assert!(seeds[0] != seeds[1] && seeds[1] != seeds[2] && seeds[0] != seeds[2]);
    assert_eq!(j["eta_p"]["replicas"], 3);
    let rows = csv_rows(&d.join("replicas.csv"));
    assert_eq!(rows.len(), 1 + 21, "stress every 10 steps, 0..200");
    // the average at the last record equals the mean of the replicas' own values
    let last_xz = |k: usize| -> f64 {
        let r = csv_rows(&d.join(format!("replica-{k}/stress.csv")));
        let head: Vec<&str> = r[0].split(',').collect();
        let c = head.iter().position(|h| *h == "total_xz").unwrap();
        r.last()
            .unwrap()
            .split(',')
            .nth(c)
            .unwrap()
            .parse()
            .unwrap()
    };
    let mean = (0..3).map(last_xz).sum::<f64>() / 3.0;
    let f: Vec<f64> = rows
        .last()
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    assert!(
        (f[3] - mean).abs() <= 1e-9 * mean.abs(),
        "{} vs {mean}",
        f[3]
    );
    assert!((f[5] - mean / 2e-3).abs() <= 1e-9 * (mean / 2e-3).abs());
    assert!(f[4] > 0.0 && f[6] > 0.0);
    // replica 1 alone, with its seed, is the same run
    let alone = tmpdir("replica-alone");
    let o = selm()
        .arg("run")
        .arg(&case)
        .args(args)
        .args(["--seed", &seeds[1].to_string(), "--out"])
        .arg(&alone)
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(
        std::fs::read_to_string(alone.join("stress.csv")).unwrap(),
        std::fs::read_to_string(d.join("replica-1/stress.csv")).unwrap()
    );
}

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

/// A FENE bond pulled close to r0 is warned about, with the bond named, in stderr and in
/// summary.json; the run goes on.
#[test]
fn guard_warnings_are_printed_and_recorded() {
    let body = PULLED_DIMER
        .replace("force = [-2.0e9, 0.0, 0.0]", "force = [-4.2e6, 0.0, 0.0]")
        .replace("force = [2.0e9, 0.0, 0.0]", "force = [4.2e6, 0.0, 0.0]")
        .replace("steps = 1000", "steps = 400")
        .replace("[30.0, 20.0, 20.0]", "[47.0, 20.0, 20.0]")
        .replace("thermo_every = 1", "thermo_every = 50")
        .replace("trajectory_every = 1", "trajectory_every = 0");
    let (o, out) = run_case("guards", &body);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("of its maximum extension (guards.fene_warn = 0.95)"),
        "{}",
        text(&o)
    );
    let s = summary(&out);
    assert!(s["guard_warnings"]["counts"]["fene"].as_u64().unwrap() >= 1);
    let first = &s["guard_warnings"]["first"][0];
    assert_eq!(first["kind"], "fene");
    assert!(first["message"]
        .as_str()
        .unwrap()
        .contains("particles 0 and 1"));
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

const SWEEP_CASE: &str = r#"
version = 1
seed = 9
[mesh]
cells = [8, 8, 8]
spacing = 10.0
[integrator]
dt = 1.0
steps = 120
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
thermo_every = 0
trajectory_every = 0
stress_every = 5
[analysis]
transient = 20.0
[sweep]
mode = "product"
replicas = 2
x = "shear.rate"
[sweep.parameters]
"shear.rate" = [1.0e-3, 4.0e-3]
"integrator.dt" = [1.0, 0.5]
[sweep.quick]
"integrator.steps" = 60
"#;

/// A sweep: product of two lists x 2 replicas = 8 runs in parallel, aggregated with errors;
/// killed part-way and restarted, it skips the runs already complete and ends with the same
/// aggregate as an uninterrupted sweep.
#[test]
fn sweeps_run_in_parallel_aggregate_and_resume() {
    let d = tmpdir("sweep");
    let case = d.join("case.toml");
    std::fs::write(&case, SWEEP_CASE).unwrap();
    let full = d.join("full");
    let o = selm()
        .args(["sweep"])
        .arg(&case)
        .args(["--jobs", "2", "--set", "integrator.steps=4000", "--out"])
        .arg(&full)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("4 points x 2 replicas = 8 runs (0 already complete)"),
        "{}",
        text(&o)
    );
    let rows = csv_rows(&full.join("sweep.csv"));
    assert_eq!(rows.len(), 5);
    assert!(
        rows[0].starts_with("point,shear.rate,integrator.dt,replicas,eta_p_mean,eta_p_se"),
        "{}",
        rows[0]
    );
    for r in &rows[1..] {
        let f: Vec<&str> = r.split(',').collect();
        assert_eq!(f[3], "2");
        assert!(
            f[4].parse::<f64>().unwrap().is_finite() && f[5].parse::<f64>().unwrap() > 0.0,
            "{r}"
        );
    }
    // plots of every result against the x parameter, PNG and SVG, labelled with units
    let png = std::fs::read(full.join("plots/eta_p.png")).unwrap();
    assert_eq!(&png[..4], b"\x89PNG");
    let svg = std::fs::read_to_string(full.join("plots/eta_p.svg")).unwrap();
    assert!(
        svg.contains("<svg")
            && svg.contains("shear.rate [1/ns]")
            && svg.contains("eta_p [amu nm^-1 ns^-1]")
    );
    assert!(svg.contains("integrator.dt = 0.5"), "legend");
    // the replicas of a point have different seeds; the same replica of two points too
    let seed = |p: usize, r: usize| {
        summary(&full.join(format!("point-{p:03}/replica-{r}")))["seed"].clone()
    };
    assert_ne!(seed(0, 0), seed(0, 1));
    assert_ne!(seed(0, 0), seed(1, 0));
    // interrupted: kill a second sweep once some runs are done, then restart it
    let part = d.join("part");
    let mut child = selm()
        .args(["sweep"])
        .arg(&case)
        .args(["--jobs", "1", "--set", "integrator.steps=4000", "--out"])
        .arg(&part)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while t0.elapsed() < std::time::Duration::from_secs(60) {
        let done = (0..4)
            .flat_map(|p| (0..2).map(move |r| (p, r)))
            .filter(|(p, r)| {
                part.join(format!("point-{p:03}/replica-{r}/summary.json"))
                    .exists()
            })
            .count();
        if done >= 3 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let _ = child.kill();
    child.wait().unwrap();
    let o = selm()
        .args(["sweep"])
        .arg(&case)
        .args(["--set", "integrator.steps=4000", "--out"])
        .arg(&part)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    // some runs were complete, not all
    assert!(!text(&o).contains("(0 already complete)"), "{}", text(&o));
    assert!(!text(&o).contains("(8 already complete)"), "{}", text(&o));
    assert_eq!(
        std::fs::read_to_string(part.join("sweep.csv")).unwrap(),
        std::fs::read_to_string(full.join("sweep.csv")).unwrap()
    );
    // --quick applies the quick overrides
    let q = d.join("quick");
    let o = selm()
        .args(["sweep"])
        .arg(&case)
        .args(["--quick", "--replicas", "1", "--out"])
        .arg(&q)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        summary(&q.join("point-000/replica-0"))["steps_completed"],
        60
    );
}

/// VTK PolyData snapshots: the vesicle's 162 vertices, 480 bonds as lines and 320 faces as
/// polygons, with the .pvd index listing every snapshot.
#[test]
fn particle_snapshots_are_vtk_polydata() {
    let d = tmpdir("vtp");
    let o = selm()
        .arg("run")
        .arg(repo().join("examples/vesicle-oscillatory.toml"))
        .args([
            "--set",
            "integrator.steps=20",
            "--set",
            "output.snapshot_every=10",
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let bytes = std::fs::read(d.join("particles-0000000020.vtp")).unwrap();
    let at = bytes
        .windows(14)
        .position(|w| w == b"<AppendedData ")
        .expect("an appended block");
    let v = String::from_utf8(bytes[..at].to_vec()).unwrap();
    assert!(
        v.contains(r#"NumberOfPoints="162""#)
            && v.contains(r#"NumberOfLines="480""#)
            && v.contains(r#"NumberOfPolys="320""#)
            && v.contains(r#"header_type="UInt64""#),
        "{}",
        &v[..400]
    );
    // the raw block: after '_', each array is a u64 byte count and its values, at the
    // offsets the header gives
    let data = &bytes[bytes[at..].iter().position(|b| *b == b'_').unwrap() + at + 1..];
    let array = |name: &str| -> &[u8] {
        let tag = v
            .lines()
            .find(|l| l.contains(&format!("Name=\"{name}\"")))
            .unwrap_or_else(|| panic!("no {name}"));
        let off: usize = tag
            .split("offset=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        let n = u64::from_le_bytes(data[off..off + 8].try_into().unwrap()) as usize;
        &data[off + 8..off + 8 + n]
    };
    let species: Vec<i32> = array("species")
        .chunks(4)
        .map(|c| i32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    assert_eq!(species, vec![3; 162], "vesicle vertices are type 3");
    let conn: Vec<i64> = array("connectivity")
        .chunks(8)
        .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    assert_eq!(
        conn.len(),
        2 * 480,
        "the lines' connectivity (the first of that name)"
    );
    assert!(conn.iter().all(|&i| (0..162).contains(&i)));
    let force: Vec<f64> = array("force")
        .chunks(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    assert_eq!(force.len(), 3 * 162);
    assert!(force.iter().all(|f| f.is_finite()) && force.iter().any(|f| *f != 0.0));
    let pvd = std::fs::read_to_string(d.join("particles.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), 3);
}

/// A mesh size with a large prime factor is warned about, with fast sizes on either side.
#[test]
fn slow_mesh_sizes_are_warned_about() {
    let d = tmpdir("prime");
    let o = selm()
        .args([
            "run",
            "--set",
            "mesh.cells=[37, 36, 36]",
            "--set",
            "integrator.steps=1",
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("mesh.cells[0] = 37 has the prime factor 37"),
        "{}",
        text(&o)
    );
    assert!(text(&o).contains("36 or 40 would be fast"));
    assert!(!text(&o).contains("mesh.cells[1]"));
}

/// The fene-shear study at its quick scale: eta_p falls with the rate (shear thinning),
/// each drop larger than 3 combined standard errors, and the figure is written.
#[test]
fn fene_shear_quick_sweep_shows_shear_thinning() {
    let d = quick_sweep("fene-shear");
    let rows = csv_rows(&d.join("sweep.csv"));
    let head: Vec<&str> = rows[0].split(',').collect();
    let (cm, cs) = (
        head.iter().position(|h| *h == "eta_p_mean").unwrap(),
        head.iter().position(|h| *h == "eta_p_se").unwrap(),
    );
    let eta: Vec<(f64, f64)> = rows[1..]
        .iter()
        .map(|r| {
            let f: Vec<f64> = r
                .split(',')
                .map(|x| x.parse().unwrap_or(f64::NAN))
                .collect();
            (f[cm], f[cs])
        })
        .collect();
    assert_eq!(eta.len(), 3);
    for w in eta.windows(2) {
        let ((a, sa), (b, sb)) = (w[0], w[1]);
        assert!(
            a - b > 3.0 * (sa * sa + sb * sb).sqrt(),
            "no thinning: {eta:?}"
        );
    }
    assert!(d.join("plots/eta_p.png").exists() && d.join("plots/psi_1.svg").exists());
    // FENE-P overlay, lambda fitted at the lowest rate: the model meets the first point
    let (h, fp) = csv_table(&d.join("fene_p.csv"));
    let (e, m) = (col(&h, "eta_p_mean"), col(&h, "eta_p_fene_p"));
    assert!((fp[0][m] / fp[0][e] - 1.0).abs() < 1e-6, "{fp:?}");
    assert!(fp.windows(2).all(|w| w[1][m] < w[0][m]), "FENE-P thins");
}

/// A CSV written by selm as (header, rows of numbers); `#` lines are comments.
fn csv_table(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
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

fn col(head: &[String], name: &str) -> usize {
    head.iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {head:?}"))
}

fn quick_sweep(example: &str) -> PathBuf {
    let d = tmpdir(example);
    let o = selm()
        .args(["sweep"])
        .arg(repo().join(format!("examples/{example}.toml")))
        .args(["--quick", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    d
}

/// Figs. 8.5-8.7 at the quick scale: a dilute elastic particle is a viscoelastic liquid,
/// G'' > G' at low w with G'' ~ w and G' ~ w^2, G' > G'' at high w; the stress follows the
/// rate (cos) at low w and the strain (sin) at high w.
///
/// Tolerances: the slope between two frequencies has the standard error
/// sqrt((se_a/G_a)^2 + (se_b/G_b)^2)/ln(w_b/w_a) from the runs' own errors; we allow 3 of
/// those plus the curvature of a single-mode (Maxwell) response over the interval, whose
/// local slopes are 1 - 2x^2/(1+x^2) for G'' and 2 - 2x^2/(1+x^2) for G' (x = w tau): with
/// the measured crossover (tau about 4 ns) that is below 0.1 for G'' at w <= 0.03 and below
/// 0.3 for G' at w <= 0.1.
#[test]
fn vesicle_quick_sweep_shows_viscoelastic_moduli() {
    let d = quick_sweep("vesicle-oscillatory");
    let (h, rows) = csv_table(&d.join("sweep.csv"));
    let (w, g1, s1, g2, s2) = (
        col(&h, "shear.omega"),
        col(&h, "storage_modulus_mean"),
        col(&h, "storage_modulus_se"),
        col(&h, "loss_modulus_mean"),
        col(&h, "loss_modulus_se"),
    );
    assert_eq!(rows.len(), 9);
    for r in &rows[..2] {
        assert!(
            r[g2] - r[g1] > 3.0 * r[s1].hypot(r[s2]),
            "G'' > G' at low w: {r:?}"
        );
    }
    let last = &rows[rows.len() - 1];
    assert!(
        last[g1] - last[g2] > 3.0 * last[s1].hypot(last[s2]),
        "{last:?}"
    );
    let slope = |a: &[f64], b: &[f64], m: usize, s: usize| {
        let l = (b[w] / a[w]).ln();
        ((b[m] / a[m]).ln() / l, (a[s] / a[m]).hypot(b[s] / b[m]) / l)
    };
    let (k2, e2) = slope(&rows[0], &rows[1], g2, s2);
    assert!((k2 - 1.0).abs() < 0.1 + 3.0 * e2, "G'' slope {k2} +- {e2}");
    let (k1, e1) = slope(&rows[1], &rows[2], g1, s1);
    assert!((k1 - 2.0).abs() < 0.3 + 3.0 * e1, "G' slope {k1} +- {e1}");
    // phase: the binned stress against cos (rate) and sin (strain)
    let (h, ph) = csv_table(&d.join("sigma_xz_phase.csv"));
    let (cw, ct, cm) = (col(&h, "omega"), col(&h, "phase"), col(&h, "sigma_xz_mean"));
    for (omega, basis) in [(0.01, f64::cos as fn(f64) -> f64), (100.0, f64::sin)] {
        let sel: Vec<&Vec<f64>> = ph.iter().filter(|r| r[cw] == omega).collect();
        assert_eq!(sel.len(), 24);
        let dot: f64 = sel.iter().map(|r| r[cm] * basis(r[ct])).sum();
        let norm: f64 = sel.iter().map(|r| r[cm] * r[cm]).sum::<f64>().sqrt()
            * sel.iter().map(|r| basis(r[ct]).powi(2)).sum::<f64>().sqrt();
        assert!(dot / norm > 0.9, "w = {omega}: correlation {}", dot / norm);
    }
    for f in ["moduli.png", "moduli.svg", "sigma_xz_phase.png"] {
        assert!(d.join("plots").join(f).exists(), "{f}");
    }
}

/// Figs. 8.9-8.10 at the quick scale: under steady shear the gel's eta_p(t) rises while the
/// network is stretched, peaks, and falls as links break; breakings accumulate. The bin
/// errors are blocking errors of the bin's samples; the peak must exceed the first bin by a
/// factor 3 and the last bin by 20 % and by 5 errors.
#[test]
fn gel_quick_sweep_peaks_then_falls_as_links_break() {
    let d = quick_sweep("gel-shear");
    let (h, rows) = csv_table(&d.join("eta_p_t.csv"));
    let (m, s, b) = (
        col(&h, "eta_p_mean"),
        col(&h, "eta_p_se"),
        col(&h, "broken_mean"),
    );
    let n = rows.len();
    assert_eq!(n, 40);
    let (k, peak) = rows
        .iter()
        .enumerate()
        .max_by(|a, b| a.1[m].total_cmp(&b.1[m]))
        .map(|(k, r)| (k, r[m]))
        .unwrap();
    assert!((3..n - 3).contains(&k), "peak in bin {k} of {n}");
    assert!(peak > 3.0 * rows[0][m], "{peak} vs {}", rows[0][m]);
    let end = &rows[n - 1];
    assert!(
        end[m] < 0.8 * peak && peak - end[m] > 5.0 * end[s].hypot(rows[k][s]),
        "{peak} then {}",
        end[m]
    );
    assert!(rows.windows(2).all(|w| w[1][b] >= w[0][b]));
    assert!(end[b] >= 10.0, "only {} links broke", end[b]);
    for f in ["eta_p_t.png", "broken_t.png"] {
        assert!(d.join("plots").join(f).exists(), "{f}");
    }
}

/// Fig. 7.1 at the quick scale (32^3): the immersed-boundary pair tensor follows RPY in the
/// far field and is softer in the near field, vanishing as the blobs coincide.
///
/// Tolerance at r >= 3 dx: PHYSICS-NOTES sec. 9 gives the pair mobility mu_12 within
/// 1.3 % of RPY there. H_rel / (2/(6 pi mu a)) = 1 - mu_12/mu_0, so a relative error e of
/// mu_12 is an absolute error e (1 - H_rel) here; we add 3 standard errors of the sample
/// mean and 0.003 for what the periodic box leaves after the back-flows cancel (the
/// O(r^2/L^3) image terms; 0.2 % at r = L/4 between 32^3 and 64^3).
#[test]
fn mobility_quick_study_matches_rpy_far_and_is_softer_near() {
    let d = tmpdir("mobility-study");
    let o = selm()
        .args(["mobility"])
        .arg(repo().join("examples/mobility.toml"))
        .args(["--quick", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let (h, rows) = csv_table(&d.join("pair_mobility.csv"));
    let c = |n: &str| col(&h, n);
    let (r, ra) = (c("r_over_dx"), c("r_over_a"));
    assert_eq!(rows.len(), 24);
    for row in &rows {
        for (m, s, rpy) in [
            (c("parallel_mean"), c("parallel_se"), c("rpy_parallel")),
            (
                c("perpendicular_mean"),
                c("perpendicular_se"),
                c("rpy_perpendicular"),
            ),
        ] {
            if row[r] >= 3.0 {
                let tol = 0.013 * (1.0 - row[rpy]) + 3.0 * row[s] + 0.003;
                assert!((row[m] - row[rpy]).abs() < tol, "r = {}: {row:?}", row[r]);
            }
            if row[ra] < 1.5 {
                assert!(row[m] < row[rpy], "softer near field at r = {}", row[r]);
            }
        }
    }
    assert!(rows[0][c("parallel_mean")] < 0.02 && rows[0][c("perpendicular_mean")] < 0.03);
    assert!(rows
        .windows(2)
        .all(|w| w[1][c("parallel_mean")] > w[0][c("parallel_mean")]));
    assert!(d.join("plots/pair_mobility.png").exists());
    // a bad study file names the field and the fix
    let bad = d.join("bad.toml");
    let text_in = std::fs::read_to_string(repo().join("examples/mobility.toml"))
        .unwrap()
        .replace("r_max = 12.0", "r_max = 40.0");
    std::fs::write(&bad, text_in).unwrap();
    let o = selm().args(["mobility"]).arg(&bad).output().unwrap();
    assert!(!o.status.success());
    assert!(
        text(&o).contains("pair_mobility.r_max: 40 is not below half the box"),
        "{}",
        text(&o)
    );
}

/// The cost studies of `selm bench` at toy sizes: files, fitted exponents, the crossover
/// and the covariance check are written, and what they report is sane (the dense route's
/// time grows faster than the FFT route's; both routes sample 2 kT dt H: 324 entries at
/// 5 standard errors, a family-wise false alarm below 324 * 5.7e-7 = 2e-4).
#[test]
fn bench_studies_write_scaling_cholesky_and_memory() {
    let d = tmpdir("bench-studies");
    let o = selm()
        .args([
            "bench",
            "--scaling",
            "--cholesky",
            "--memory",
            "--cells",
            "12",
            "--steps",
            "6",
            "--particles",
            "10",
            // meshes far enough apart that the peak memory difference (about 13 MB) stands
            // clear of the run-to-run jitter of a child's peak RSS (a few hundred kB:
            // 12,40 put the fit 2 B/node either side of its floor of 49.1, 12,64 half a
            // byte either side of 48.7 over 13 runs)
            "--scaling-cells",
            "12,64",
            "--scaling-particles",
            "100,20000",
            "--scaling-mesh",
            "12",
            "--cholesky-sizes",
            "20,120",
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let (h, rows) = csv_table(&d.join("scaling.csv"));
    assert_eq!(rows.len(), 2 + 3);
    assert!(rows.iter().all(|r| r[col(&h, "step_seconds")] > 0.0));
    let s = summary_of(&d.join("scaling.json"));
    assert!(s["exponent_step_vs_nodes"].as_f64().unwrap() > 0.0);
    let c = summary_of(&d.join("cholesky.json"));
    let (kc, kf) = (
        c["exponent_cholesky"].as_f64().unwrap(),
        c["exponent_fft"].as_f64().unwrap(),
    );
    assert!(kc > kf + 1.0, "dense {kc} vs FFT {kf}");
    for k in ["worst_se_fft", "worst_se_cholesky", "worst_se_between"] {
        let w = c["covariance_check"][k].as_f64().unwrap();
        assert!(w < 5.0, "{k}: {w}");
    }
    let m = summary_of(&d.join("memory.json"));
    let (pn, pp) = (
        m["bytes_per_node"].as_f64().unwrap(),
        m["bytes_per_particle"].as_f64().unwrap(),
    );
    // at least the three real and half-spectrum complex fields: 3 (8 + 16/2) bytes per node
    assert!(pn > 48.0 && pn < 1000.0, "{pn}");
    assert!(pp > 24.0 && pp < 10_000.0, "{pp}");
    for f in ["plots/scaling_n.png", "plots/cholesky.png", "memory.csv"] {
        assert!(d.join(f).exists(), "{f}");
    }
}

fn summary_of(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// An output directory that holds another sweep is refused with the fix named, and replaced
/// with --force; the same sweep again resumes (every run already complete).
#[test]
fn a_directory_holding_a_different_sweep_is_refused_unless_forced() {
    let d = tmpdir("sweep-other");
    let case = d.join("case.toml");
    std::fs::write(&case, SWEEP_CASE).unwrap();
    let out = d.join("out");
    let sweep = |extra: &[&str]| {
        selm()
            .args(["sweep"])
            .arg(&case)
            .args(["--quick", "--replicas", "1", "--out"])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    let o = sweep(&[]);
    assert!(o.status.success(), "{}", text(&o));
    let o = sweep(&[]);
    assert!(
        o.status.success() && text(&o).contains("(4 already complete)"),
        "{}",
        text(&o)
    );
    let other = ["--set", "fluid.temperature=310"];
    let o = sweep(&other);
    assert!(!o.status.success());
    let t = text(&o);
    assert!(
        t.contains("the directory holds a different sweep (from")
            && t.contains("choose another --out, or pass --force to replace it"),
        "{t}"
    );
    let o = sweep(&[other[0], other[1], "--force"]);
    assert!(
        o.status.success() && text(&o).contains("(0 already complete)"),
        "{}",
        text(&o)
    );
}
