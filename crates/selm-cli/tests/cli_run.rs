//! Runs and their outputs: the example cases, thread-count independence, stops on a broken state, shear bookkeeping, breaking links, the analysis and replicas, guards, snapshots, the mobility tool.

mod common;

use common::*;
use std::path::PathBuf;
use std::process::Output;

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

const PULLED_DIMER: &str = include_str!("cases/pulled-dimer.toml");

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
/// after the transient over the rate, with a positive error.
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
    assert!(a["extension_moments"]["xx"]["mean"].as_f64().unwrap() > 0.0);
}

/// A Maxwell element at T = 0: a Hookean spring (rest length 0) between two particles held
/// apart along x3 by balanced external forces F = K h, so Q = (0, 0, h) at rest. Oscillatory
/// shear tilts it: dQ1/dt = gamma_dot h - Q1/lambda (lambda = 1/(K H_rel,11), the relative
/// mobility of the pair), and sigma_13 = K Q1 h / V: exactly linear, a single relaxation time
/// with G_inf = K h^2 / V. The scheme's own recurrence (Euler-Maruyama with the strain
/// increment of each step, the stress after the step) gives
///   G*(w) = G_inf (z - 1)/(z - 1 + a),  z = e^(i w dt),  a = dt/lambda,
/// whose w dt -> 0 limit is the Maxwell model G_inf i w lambda/(1 + i w lambda). With G_inf
/// known exactly, a (the only unknown, through the mobility) is fixed by G'/G'' at the lower
/// frequency: G'/G'' = (1 - cos w dt)(2/a - 1)/sin w dt. The analysis must then give G' and
/// G'' at the higher frequency (wlambda about 3, elastic: G' > G'') and |G*| at the lower
/// (wlambda about 0.3, viscous: G'' > G') within 2 %: signs, phase and magnitude. What is
/// left is of order gamma0^2 (0.25 %, the tilt's change of the mobility) and the transient
/// after 12 lambda (e^-12); measured: 0.1-0.3 %.
#[test]
fn oscillatory_moduli_of_a_maxwell_element_have_the_scheme_s_sign_phase_and_size() {
    let (k, h, l, dt, gamma0) = (1.0e6f64, 50.0f64, 160.0f64, 5.0f64, 0.05);
    let run = |w: f64| -> (f64, f64) {
        let body = format!(
            r#"
version = 1
[mesh]
cells = [16, 16, 16]
spacing = 10.0
[fluid]
fluctuations = false
[integrator]
dt = {dt}
steps = 4000
[bonds.spring]
type = "harmonic"
stiffness = {k}
[[particles]]
builder = "explicit"
positions = [[80.0, 80.0, 55.0], [80.0, 80.0, {top}]]
bonds = [[0, 1]]
bond = "spring"
[[external_force]]
particles = [0]
force = [0.0, 0.0, -{f}]
[[external_force]]
particles = [1]
force = [0.0, 0.0, {f}]
[shear]
protocol = "oscillatory"
amplitude = {gamma0}
omega = {w}
[output]
thermo_every = 0
trajectory_every = 0
stress_every = 1
[analysis]
transient = 1100.0
"#,
            top = 55.0 + h,
            f = k * h
        );
        let (o, d) = run_case(&format!("maxwell-{w}"), &body);
        assert!(o.status.success(), "{}", text(&o));
        let a = &summary(&d)["analysis"];
        (
            a["storage_modulus"]["mean"].as_f64().unwrap(),
            a["loss_modulus"]["mean"].as_f64().unwrap(),
        )
    };
    let g_inf = k * h * h / (l * l * l);
    let (w1, w2) = (0.0035, 0.035);
    let (s1, l1) = run(w1);
    let (s2, l2) = run(w2);
    assert!(
        s1 > 0.0 && l1 > 0.0 && s2 > 0.0 && l2 > 0.0,
        "{s1} {l1} {s2} {l2}"
    );
    assert!(
        l1 > s1 && s2 > l2,
        "viscous at w1, elastic at w2: {s1} {l1} {s2} {l2}"
    );
    // a from the lower frequency's ratio
    let (c1, n1) = ((w1 * dt).cos(), (w1 * dt).sin());
    let a = 2.0 / (1.0 + (s1 / l1) * n1 / (1.0 - c1));
    let predict = |w: f64| {
        // G_inf (z - 1)/(z - 1 + a) as (re, im)
        let (zr, zi) = ((w * dt).cos() - 1.0, (w * dt).sin());
        let (dr, di) = (zr + a, zi);
        let m = dr * dr + di * di;
        (
            g_inf * (zr * dr + zi * di) / m,
            g_inf * (zi * dr - zr * di) / m,
        )
    };
    let (p2s, p2l) = predict(w2);
    let (p1s, p1l) = predict(w1);
    let rel = |x: f64, y: f64| (x / y - 1.0).abs();
    eprintln!(
        "lambda = {:.2} ns; w2: G' {s2:.3} (pred {p2s:.3}), G'' {l2:.3} (pred {p2l:.3}); \
         w1: |G*| {:.3} (pred {:.3})",
        dt / a,
        s1.hypot(l1),
        p1s.hypot(p1l)
    );
    assert!(
        rel(s2, p2s) < 0.02 && rel(l2, p2l) < 0.02,
        "{s2} {p2s} {l2} {p2l}"
    );
    assert!(rel(s1.hypot(l1), p1s.hypot(p1l)) < 0.02);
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
    // the errors are the spread over the three replicas over sqrt(3)
    let xs: Vec<f64> = (0..3).map(last_xz).collect();
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 2.0;
    let se = (var / 3.0).sqrt();
    assert!((f[4] - se).abs() <= 1e-6 * se, "{} vs {se}", f[4]);
    assert!((f[6] - se / 2e-3).abs() <= 1e-6 * se / 2e-3, "{}", f[6]);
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
