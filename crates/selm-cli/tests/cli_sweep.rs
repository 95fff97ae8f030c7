//! Sweeps: parallel runs, aggregation, resume, and directories that hold another sweep.

mod common;

use common::*;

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
    // killed at 13 pseudo-random moments (a third inside atomic writes: checkpoints, claims,
    // aggregates, plots) and restarted each time: it skips the runs already complete, resumes
    // the others from their checkpoints, and ends with the uninterrupted sweep's directory,
    // file for file
    let part = d.join("part");
    let runs_done = || {
        (0..4)
            .flat_map(|p| (0..2).map(move |r| (p, r)))
            .filter(|(p, r)| {
                let run = part.join(format!("point-{p:03}/replica-{r}"));
                run.join("summary.json").exists() && summary(&run)["status"] == "completed"
            })
            .count()
    };
    let k = kill_and_resume(
        &part,
        13,
        |_| {
            let mut cmd = selm();
            cmd.args(["sweep"])
                .arg(&case)
                .args(["--jobs", "2", "--set", "integrator.steps=4000", "--out"])
                .arg(&part);
            cmd
        },
        // (sweep.json is written last)
        || runs_done() == 8 && part.join("sweep.json").exists(),
    );
    eprintln!("sweep: {k:?}");
    assert!(k.kills >= 3, "only {} kills landed", k.kills);
    assert_same_tree(&part, &full, &format!("sweep after {k:?}"));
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

/// A sweep of creeps at two stresses: sweep.csv has each point's segment scalars (the creep
/// viscosity, the recoverable compliance) with their errors over replicas.
#[test]
fn a_sweep_aggregates_the_segment_analyses() {
    let d = tmpdir("sweep-creep");
    let case = d.join("case.toml");
    let text_ = std::fs::read_to_string(
        repo().join("crates/selm-cli/tests/cases/hookean-creep.toml"),
    )
    .unwrap()
    .replace("count = 400", "count = 100")
        + "[sweep]\nmode = \"product\"\nreplicas = 2\nx = \"shear.stress\"\n[sweep.parameters]\n\
           \"shear.stress\" = [0.02, 0.05]\n";
    std::fs::write(&case, text_).unwrap();
    let out = d.join("out");
    let o = selm()
        .args(["sweep"])
        .arg(&case)
        .args(["--jobs", "2", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let (head, rows) = csv_table(&out.join("sweep.csv"));
    assert_eq!(rows.len(), 2);
    for name in ["segment0_viscosity", "segment1_recoverable_compliance"] {
        let (m, se) = (
            col(&head, &format!("{name}_mean")),
            col(&head, &format!("{name}_se")),
        );
        for r in &rows {
            assert!(
                r[m].is_finite() && r[m] > 0.0 && r[se] > 0.0,
                "{name}: {r:?}"
            );
        }
    }
}
