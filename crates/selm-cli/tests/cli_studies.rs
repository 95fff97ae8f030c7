//! The paper's studies at their quick scale, each checked for its trend (tier 2: run by .ci/tier2, `cargo test --release -- --ignored`; minutes each).

mod common;

use common::*;
use std::path::PathBuf;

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

/// The fene-shear study at its quick scale: eta_p falls with the rate (shear thinning),
/// each drop larger than 3 combined standard errors, and the figure is written.
#[test]
#[ignore = "tier 2 (.ci/tier2)"]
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

/// The Kremer-Grest chains (a LAMMPS data file, FENE + WCA) at their quick scale: eta_p
/// falls with the rate over Wi of order 1 to 16, each drop larger than 3 combined standard
/// errors; the bonds hold (no FENE stop) and the energy stays that of bonded KG beads
/// (about 20 k_B T per bead, mostly the FENE springs at 0.97 sigma).
#[test]
#[ignore = "tier 2 (.ci/tier2)"]
fn kremer_grest_quick_sweep_shear_thins() {
    let d = quick_sweep("kremer-grest-shear");
    let (h, rows) = csv_table(&d.join("sweep.csv"));
    assert_eq!(rows.len(), 3);
    let (cm, cs, ce) = (
        col(&h, "eta_p_mean"),
        col(&h, "eta_p_se"),
        col(&h, "energy_per_particle_kT_mean"),
    );
    for w in rows.windows(2) {
        let ((a, sa), (b, sb)) = ((w[0][cm], w[0][cs]), (w[1][cm], w[1][cs]));
        assert!(
            a - b > 3.0 * (sa * sa + sb * sb).sqrt(),
            "no thinning: {rows:?}"
        );
    }
    assert!(
        rows.iter()
            .all(|r| r[cm] > 0.0 && (15.0..25.0).contains(&r[ce])),
        "{rows:?}"
    );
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
#[ignore = "tier 2 (.ci/tier2)"]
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
#[ignore = "tier 2 (.ci/tier2)"]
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
#[ignore = "tier 2 (.ci/tier2)"]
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

/// scripts/kg_rg_study.py at a small scale (the study of docs/results.md): it runs, and
/// longer chains are larger.
#[test]
#[ignore = "tier 2 (.ci/tier2)"]
fn kremer_grest_chain_size_study_runs() {
    let d = tmpdir("kg-rg");
    let selm_bin = env!("CARGO_BIN_EXE_selm");
    let o = std::process::Command::new("python3")
        .arg(repo().join("scripts/kg_rg_study.py"))
        .args([
            "--selm",
            selm_bin,
            "--lengths",
            "8,16",
            "--chains",
            "4",
            "--cells",
            "16",
        ])
        .args(["--steps", "4000", "--every", "200", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let (h, rows) = csv_table(&d.join("rg.csv"));
    let m = col(&h, "rg2_mean_nm2");
    assert_eq!(rows.len(), 2);
    assert!(rows[1][m] > 1.3 * rows[0][m], "{rows:?}");
    assert!(text(&o).contains("nu = "));
}

/// examples/hookean-rheometer.toml with two replicas (docs/results.md, "The rheometer"): what
/// holds for Hookean dumbbells whatever their hydrodynamics. Tolerances: the jump across a
/// step is a mean of H Q3^2 over 8000 dumbbells (relative s.d. sqrt(2/8000) = 1.6 % a run; the
/// mean of two: 1.1 %; 5 s.d.: 5.6 %, which also covers the time step's bias of <Q3^2>,
/// measured 1.2 % at most); N1's first harmonic in LAOS vanishes by symmetry (N1 is even in
/// the strain): within 5 replica errors (two replicas: an error of an error of 71 %) or 2 %
/// of its mean, whichever is larger; eta- starts where eta+ ended (the first bin, 1 ns, is
/// within 4 % of the end's decay: lambda ~ 25 ns), within 10 %.
#[test]
#[ignore = "tier 2 (.ci/tier2)"]
fn hookean_rheometer_battery_holds_its_exact_relations() {
    let d = tmpdir("hookean-rheometer");
    let o = selm()
        .arg("run")
        .arg(repo().join("examples/hookean-rheometer.toml"))
        .args(["--replicas", "2", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let r = read_json(&d.join("replicas.json"));
    let segs = r["segments"].as_array().unwrap();
    let est = |v: &serde_json::Value| (v["mean"].as_f64().unwrap(), v["se"].as_f64().unwrap());
    let nkt = 8000.0 / 32768.0;
    let mut steps = 0;
    for s in segs {
        let a = &s["analysis"];
        if a["kind"] != "step relaxation" {
            continue;
        }
        steps += 1;
        for key in ["jump_modulus", "jump_normal"] {
            let (j, _) = est(&a[key]);
            assert!((j / nkt - 1.0).abs() < 0.056, "{key} {j} vs n kT {nkt}");
        }
    }
    assert_eq!(steps, 3);
    let laos = segs
        .iter()
        .find(|s| s["analysis"]["kind"] == "LAOS")
        .unwrap();
    let l = &laos["analysis"];
    let (n1, _) = est(&l["n1_mean"]);
    for v in [&l["n1_sin1"], &l["n1_cos1"]] {
        let (m, se) = est(v);
        assert!(
            m.abs() < (5.0 * se).max(0.02 * n1),
            "{v} against <N1> = {n1}"
        );
    }
    let up = segs
        .iter()
        .find(|s| s["analysis"]["kind"] == "start-up")
        .unwrap();
    let down = segs
        .iter()
        .find(|s| s["analysis"]["kind"] == "cessation")
        .unwrap();
    let (eta, eta_se) = est(&up["analysis"]["eta_steady"]);
    let first = down["analysis"]["eta_minus"]["eta_minus"]["mean"][0]
        .as_f64()
        .unwrap();
    assert!(
        (first / eta - 1.0).abs() < 0.1,
        "eta- starts at {first}, eta+ ended at {eta} +- {eta_se}"
    );
    for f in [
        "plots/segment-9-lissajous-elastic.png",
        "laos-segment-9.tsv",
    ] {
        assert!(d.join("replica-0").join(f).is_file(), "{f}");
    }
}

/// One system, two routes to its linear viscoelasticity (docs/results.md, "The rheometer"):
/// Hookean dumbbells (tests/cases/hookean-green-kubo.toml with 1000 dumbbells) at
/// equilibrium give eta0 and G'(w), G''(w) by Green-Kubo (three replicas of 2e4 ns, 400
/// lambda: their spread is the error; G* from each replica's Maxwell modes at the exact w;
/// the integrals cut at 1000 ns = 20 lambda, past the slow tail that strong HI gives these
/// dumbbells, where G's first zero would cut 15 % of eta0 off), against eta_p of steady shear
/// at Wi ~ 0.1 and G', G'' of small-amplitude oscillation (gamma0 = 0.2) at w lambda ~ 0.5, 1,
/// 2 (1e4 ns each: blocking errors). Each pair agrees within 3 combined standard errors.
#[test]
#[ignore = "tier 2 (.ci/tier2)"]
fn green_kubo_agrees_with_steady_and_oscillatory_shear_on_one_system() {
    let case = repo().join("crates/selm-cli/tests/cases/hookean-green-kubo.toml");
    let base = [
        "--set",
        "particles[0].count=1000",
        "--set",
        "integrator.steps=20000",
    ];
    let run = |name: &str, sets: &[&str], replicas: Option<&str>| {
        let d = tmpdir(name);
        let mut cmd = selm();
        cmd.arg("run").arg(&case).args(base).args(sets);
        if let Some(r) = replicas {
            cmd.args(["--replicas", r]);
        }
        let o = cmd.arg("--out").arg(&d).output().unwrap();
        assert!(o.status.success(), "{name}: {}", text(&o));
        d
    };
    let gk_sets = [
        "--set",
        "integrator.steps=40000",
        "--set",
        "analysis.green_kubo_t_cut=1000.0",
    ];
    let gk = read_json(&run("cross-gk", &gk_sets, Some("3")).join("replicas.json"));
    let per: Vec<&serde_json::Value> = (0..3)
        .map(|k| &gk["per_replica"][k]["green_kubo"])
        .collect();
    let spread = |xs: Vec<f64>| {
        let n = xs.len() as f64;
        let m = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
        (m, (var / n).sqrt())
    };
    let (eta0, eta0_se) = spread(per.iter().map(|g| g["eta0"].as_f64().unwrap()).collect());
    let lambda = eta0 / per[0]["g"][0].as_f64().unwrap();
    let moduli = |g: &serde_json::Value, w: f64| {
        let f = |k: &str| -> Vec<f64> {
            g["maxwell"][k]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        f("tau")
            .iter()
            .zip(f("g"))
            .fold((0.0, 0.0), |(a, b), (t, m)| {
                let x = w * t;
                (a + m * x * x / (1.0 + x * x), b + m * x / (1.0 + x * x))
            })
    };
    let est = |v: &serde_json::Value| (v["mean"].as_f64().unwrap(), v["se"].as_f64().unwrap());
    let agree = |what: &str, (a, sa): (f64, f64), (b, sb): (f64, f64)| {
        let tol = 3.0 * sa.hypot(sb);
        eprintln!("{what}: Green-Kubo {a:.4e} +- {sa:.1e}, shear {b:.4e} +- {sb:.1e}");
        assert!((a - b).abs() < tol, "{what}: {a} +- {sa} vs {b} +- {sb}");
    };
    let rate = format!("shear.rate={}", 0.1 / lambda);
    let steady = summary(&run(
        "cross-steady",
        &[
            "--set",
            "analysis.green_kubo_every=0",
            "--set",
            "shear.protocol=steady",
            "--set",
            &rate,
        ],
        None,
    ));
    agree(
        "eta0 vs eta_p",
        (eta0, eta0_se),
        est(&steady["analysis"]["eta_p"]),
    );
    for (k, wl) in [0.5, 1.0, 2.0].into_iter().enumerate() {
        let w = wl / lambda;
        let omega = format!("shear.omega={w}");
        let sets = [
            "--set",
            "integrator.steps=20000",
            "--set",
            "analysis.green_kubo_every=0",
            "--set",
            "shear.protocol=oscillatory",
            "--set",
            "shear.amplitude=0.2",
            "--set",
            &omega,
        ];
        let osc = summary(&run(&format!("cross-osc-{k}"), &sets, None));
        let gp = spread(per.iter().map(|g| moduli(g, w).0).collect());
        let gpp = spread(per.iter().map(|g| moduli(g, w).1).collect());
        agree(
            &format!("G' at w lambda {wl}"),
            gp,
            est(&osc["analysis"]["storage_modulus"]),
        );
        agree(
            &format!("G'' at w lambda {wl}"),
            gpp,
            est(&osc["analysis"]["loss_modulus"]),
        );
    }
}

/// Creep and recovery against Green-Kubo on one system (docs/results.md, "The rheometer"):
/// tests/cases/hookean-creep.toml (400 Hookean dumbbells in solvent, Regime II) crept at
/// sigma0 = 0.03 (Wi ~ 0.25: linear) for 400 ns and recovered for 400 ns, 16 replicas;
/// the same system at equilibrium by Green-Kubo, 3 replicas of 2e4 ns. Linear
/// viscoelasticity, whatever the spectrum: the steady creep rate gives eta0 = mu + integral of
/// G, and the recoverable compliance after a long creep is J_e = Psi1,0/(2 eta0^2). Each
/// within 3 combined errors (the FDT makes the strain's noise sqrt(2 kT J(t)/V): 16 replicas
/// resolve J_e to about 10 %).
#[test]
#[ignore = "tier 2 (.ci/tier2)"]
fn creep_and_recovery_agree_with_green_kubo_on_one_system() {
    let creep_case = repo().join("crates/selm-cli/tests/cases/hookean-creep.toml");
    let gk_case = repo().join("crates/selm-cli/tests/cases/hookean-green-kubo.toml");
    let run = |name: &str, case: &std::path::Path, sets: &[&str], replicas: &str| {
        let d = tmpdir(name);
        let o = selm()
            .arg("run")
            .arg(case)
            .args(sets)
            .args(["--replicas", replicas, "--out"])
            .arg(&d)
            .output()
            .unwrap();
        assert!(o.status.success(), "{name}: {}", text(&o));
        read_json(&d.join("replicas.json"))
    };
    let creep = run(
        "creep-vs-gk-creep",
        &creep_case,
        &[
            "--set",
            "shear.stress=0.03",
            "--set",
            "shear.duration=400.0",
            "--set",
            "shear.recovery=400.0",
            "--set",
            "integrator.steps=3200",
            "--set",
            "output.thermo_every=0",
        ],
        "16",
    );
    let gk = run(
        "creep-vs-gk-gk",
        &gk_case,
        &[
            "--set",
            "particles[0].count=400",
            "--set",
            "integrator.dt=0.25",
            "--set",
            "integrator.steps=80000",
            "--set",
            "analysis.green_kubo_t_cut=1000.0",
        ],
        "3",
    );
    let est = |v: &serde_json::Value| (v["mean"].as_f64().unwrap(), v["se"].as_f64().unwrap());
    let mu = 1.0;
    let (eta_p, eta_p_se) = est(&gk["green_kubo"]["eta0"]);
    // Psi1,0 = 2 integral of t G to the cut: its error over 3 replicas is large (the tail's
    // noise weighs with t), so J_e's comparison is the weaker of the two
    let (psi, psi_se) = est(&gk["green_kubo"]["psi1_0"]);
    let eta0 = mu + eta_p;
    let je = psi / (2.0 * eta0 * eta0);
    let je_se = je.abs() * ((psi_se / psi).powi(2) + (2.0 * eta_p_se / eta0).powi(2)).sqrt();
    let agree = |what: &str, (a, sa): (f64, f64), (b, sb): (f64, f64)| {
        eprintln!("{what}: creep {a:.4e} +- {sa:.1e}, Green-Kubo {b:.4e} +- {sb:.1e}");
        assert!(
            (a - b).abs() < 3.0 * sa.hypot(sb),
            "{what}: {a} +- {sa} vs {b} +- {sb}"
        );
    };
    let segs = &creep["segments"];
    agree(
        "eta0",
        est(&segs[0]["analysis"]["viscosity"]),
        (eta0, eta_p_se),
    );
    agree(
        "J_e",
        est(&segs[1]["analysis"]["recoverable_compliance"]),
        (je, je_se),
    );
}
