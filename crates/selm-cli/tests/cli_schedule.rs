//! The schedule protocol from the CLI: thermo.csv's strain and rate are the closed form of the
//! segments at every step (start-up, cessation, a step of 1.7 through two remaps at once, a
//! decaying oscillation, rest after the last), and a run stopped inside a segment and right
//! after the step resumes to the uninterrupted run's directory.

mod common;

use common::*;

fn case() -> std::path::PathBuf {
    repo().join("crates/selm-cli/tests/cases/schedule.toml")
}

/// tests/cases/schedule.toml's strain and rate, written out.
fn closed_form(t: f64) -> (f64, f64) {
    let osc = |tau: f64| 0.5 * (-0.01 * tau).exp() * (0.1 * tau).sin();
    let osc_rate =
        |tau: f64| 0.5 * (-0.01 * tau).exp() * (0.1 * (0.1 * tau).cos() - 0.01 * (0.1 * tau).sin());
    if t < 10.0 {
        (0.0, 0.0)
    } else if t < 110.0 {
        (0.002 * (t - 10.0), 0.002)
    } else if t < 160.0 {
        (0.2, 0.0)
    } else if t < 360.0 {
        (1.9 + osc(t - 160.0), osc_rate(t - 160.0))
    } else {
        (1.9 + osc(200.0), 0.0)
    }
}

#[test]
fn thermo_follows_the_schedule_s_closed_form() {
    let d = tmpdir("schedule");
    let o = run_cmd(&case(), &[], false, &d).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let (head, rows) = csv_table(&d.join("thermo.csv"));
    let (t, s, r, remaps) = (
        col(&head, "time"),
        col(&head, "strain"),
        col(&head, "shear_rate"),
        col(&head, "remaps"),
    );
    assert_eq!(rows.len(), 401);
    for row in &rows {
        let (want_s, want_r) = closed_form(row[t]);
        assert!(
            (row[s] - want_s).abs() <= 1e-12 * want_s.abs().max(1.0),
            "t {}: strain {} vs {want_s}",
            row[t],
            row[s]
        );
        assert!(
            (row[r] - want_r).abs() <= 1e-9 * want_r.abs().max(1e-3),
            "t {}: rate {} vs {want_r}",
            row[t],
            row[r]
        );
    }
    // the step: two remaps in the step it falls in (frame strain 0.2 + 1.7 = 1.9 -> -0.1)
    let at = |time: f64| rows.iter().find(|row| row[t] == time).unwrap()[remaps];
    assert_eq!((at(159.0), at(160.0)), (0.0, 2.0));
    let shear = &summary(&d)["shear"];
    assert_eq!(shear["protocol"], "schedule");
    assert_eq!(shear["segment"].as_array().unwrap().len(), 4);
}

#[test]
fn a_schedule_resumes_inside_a_segment_and_after_the_step() {
    // 150: in the rest before the step; then 12 more: just after it; then to the end
    assert_resumes_in_pieces(&case(), &[], &[150, 12], "schedule");
}

fn hookean() -> std::path::PathBuf {
    repo().join("crates/selm-cli/tests/cases/hookean-schedule.toml")
}

fn est(v: &serde_json::Value) -> (f64, f64) {
    (v["mean"].as_f64().unwrap(), v["se"].as_f64().unwrap())
}

/// tests/cases/hookean-schedule.toml: every segment's analysis in summary.json, with what
/// holds for any dumbbell and any hydrodynamics (these short bonds have strong HI, so the
/// closed forms of free-draining Hookean dumbbells do not: docs/results.md has those).
#[test]
fn the_segments_of_a_schedule_have_their_analyses() {
    let d = tmpdir("hookean-schedule");
    let o = run_cmd(&hookean(), &[], false, &d).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let segs = summary(&d)["analysis"]["segments"].clone();
    let kind = |k: usize| {
        segs[k]["analysis"]["kind"]
            .as_str()
            .unwrap_or("none")
            .to_string()
    };
    let kinds: Vec<String> = (0..6).map(kind).collect();
    assert_eq!(
        kinds,
        [
            "none",
            "none",
            "step relaxation",
            "start-up",
            "cessation",
            "LAOS"
        ],
        "{segs}"
    );
    // the jump across the step: an affine step makes Delta s13 = n H gamma0 <Q3^2> and
    // Delta N1 - 2 gamma0 s13 = n H gamma0^2 <Q3^2>, n k_B T gamma0 (and gamma0^2) at
    // equilibrium, for any mobility. n k_B T = 2000/8000; the jump is a mean over the 2000
    // dumbbells of H Q3^2 (relative s.d. sqrt(2/2000) = 3.2 %): 4 s.d., 13 %
    let step = &segs[2]["analysis"];
    let nkt = 2000.0 / 8000.0;
    for key in ["jump_modulus", "jump_normal"] {
        let j = step[key].as_f64().unwrap();
        assert!((j / nkt - 1.0).abs() < 0.13, "{key} {j} vs n kT {nkt}");
    }
    // the relaxation decays, and N1/s13 after a step of 1 is at most gamma0 = 1 (= for a
    // Lodge liquid; the faster relaxation of N1 under HI makes it smaller)
    let g = &step["modulus"]["g"];
    let (g0, g_end) = (g[0].as_f64().unwrap(), g[99].as_f64().unwrap());
    assert!(g_end < 0.1 * g0, "G(t, 1) from {g0} to {g_end}");
    let (lm, lm_se) = est(&step["lodge_meissner"]);
    assert!(
        lm > 0.5 && lm < 1.0 + 4.0 * lm_se,
        "Lodge-Meissner {lm} +- {lm_se}"
    );
    // start-up: eta+ grows from 0 towards its steady value; cessation starts where it ended
    let up = &segs[3]["analysis"];
    let eta = up["eta_plus"]["eta_plus"].as_array().unwrap();
    let (eta_first, eta_last) = (eta[0].as_f64().unwrap(), eta[99].as_f64().unwrap());
    assert!(
        eta_first < 0.1 * eta_last,
        "eta+ from {eta_first} to {eta_last}"
    );
    assert!(up["overshoot"]["ratio"].as_f64().unwrap() >= 1.0);
    let down = segs[4]["analysis"]["eta_minus"]["eta_minus"]
        .as_array()
        .unwrap();
    let (d0, d_end) = (down[0].as_f64().unwrap(), down[99].as_f64().unwrap());
    assert!(
        (d0 / eta_last - 1.0).abs() < 0.2,
        "eta- from {d0}, eta+ ended at {eta_last}"
    );
    assert!(d_end < 0.5 * d0);
    // LAOS: s13 is odd in the strain and N1 even, so once the start's transient is gone
    // the second harmonic of s13 and the first of N1 vanish: consistent with 0 (5 s.e.)
    let laos = &segs[5]["analysis"];
    assert_eq!(laos["cycles"], 6);
    let h2 = &laos["harmonics"][1];
    for v in [
        &h2["storage"],
        &h2["loss"],
        &laos["n1_sin1"],
        &laos["n1_cos1"],
    ] {
        let (m, se) = est(v);
        assert!(m.abs() < 5.0 * se, "{v} in {laos}");
    }
    let (g1, _) = est(&laos["harmonics"][0]["storage"]);
    let (n1, _) = est(&laos["n1_mean"]);
    assert!(g1 > 0.0 && n1 > 0.0);
    let (q, q_se) = est(&laos["q"]);
    assert!(q.is_finite() && q_se > 0.0);
    // the SPP table of the fitted cycles: time, strain, rate, s13 (tab-separated, no header),
    // the strain and rate the schedule's closed form (from s0 = 1 + 0.2 x 60 = 13), the
    // stress stress.csv's; and the plots
    let table = std::fs::read_to_string(d.join("laos-segment-5.tsv")).unwrap();
    let rows: Vec<Vec<f64>> = table
        .lines()
        .map(|l| l.split('\t').map(|x| x.parse().unwrap()).collect())
        .collect();
    let (w, t0) = (0.28049934407051724, 180.0);
    let period = std::f64::consts::TAU / w;
    let span = rows.last().unwrap()[0] - rows[0][0];
    assert!((span - 6.0 * period).abs() < 0.5, "{span} vs 6 periods");
    for r in &rows {
        let tau = r[0] - t0;
        assert!(
            (r[1] - (13.0 + 2.0 * (w * tau).sin())).abs() < 1e-9,
            "{r:?}"
        );
        assert!((r[2] - 2.0 * w * (w * tau).cos()).abs() < 1e-9, "{r:?}");
    }
    let (sh, srows) = csv_table(&d.join("stress.csv"));
    let (st, sx) = (col(&sh, "time"), col(&sh, "total_xz"));
    let at = srows.iter().find(|x| x[st] == rows[0][0]).unwrap();
    assert_eq!(at[sx], rows[0][3]);
    let outputs = summary(&d)["outputs"].clone();
    for f in [
        "laos-segment-5.tsv",
        "plots/segment-5-lissajous-elastic.png",
        "plots/segment-5-lissajous-viscous.svg",
        "plots/segment-3-start-up.png",
        "plots/steps-relaxation-modulus.png",
    ] {
        assert!(d.join(f).is_file(), "{f}");
        assert!(
            outputs.as_array().unwrap().iter().any(|o| o == f),
            "{f} in {outputs}"
        );
    }
}

/// Stopped mid-relaxation and mid-start-up, resumed: the same directory, analyses included.
#[test]
fn a_schedule_s_analyses_resume_bit_for_bit() {
    // 150: mid-relaxation; 530: mid-start-up
    let sets = ["--set", "integrator.steps=600"];
    assert_resumes_in_pieces(&hookean(), &sets, &[150, 380], "hookean-schedule");
}

/// `--replicas`: every number of the segment analyses has its mean and error over replicas
/// (the mean is the replicas' own values averaged), and a start-up the overshoot of the
/// replica-averaged eta+.
#[test]
fn replicas_average_the_segment_analyses() {
    let d = tmpdir("hookean-schedule-replicas");
    let o = selm()
        .arg("run")
        .arg(hookean())
        .args(["--set", "integrator.steps=600", "--replicas", "2", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let r = read_json(&d.join("replicas.json"));
    let each: Vec<f64> = (0..2)
        .map(|k| {
            r["per_replica"][k]["segments"][2]["analysis"]["jump_modulus"]
                .as_f64()
                .unwrap()
        })
        .collect();
    let jump = &r["segments"][2]["analysis"]["jump_modulus"];
    assert_eq!(jump["replicas"], 2);
    assert!((jump["mean"].as_f64().unwrap() - 0.5 * (each[0] + each[1])).abs() < 1e-15);
    assert!(jump["se"].as_f64().unwrap() > 0.0);
    let g = &r["segments"][2]["analysis"]["modulus"]["g"];
    assert_eq!(g["mean"].as_array().unwrap().len(), 100);
    let up = &r["segments"][3]["analysis"];
    assert_eq!(up["kind"], "start-up");
    assert!(
        up["overshoot_of_mean"]["ratio"].as_f64().unwrap() > 0.0,
        "{up}"
    );
}
