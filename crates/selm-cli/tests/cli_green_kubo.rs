//! Green-Kubo from a run (`[analysis] green_kubo_every`): Hookean dumbbells at equilibrium give
//! G(0+) = n k_B T exactly in the statics (n H^2 <Q1^2><Q3^2> / k_B T with the run's own bond
//! moments, which absorbs the time step's bias of the statics), a decaying G(t), eta0 and
//! G'(w), G''(w) in summary.json; a stopped and resumed run gives the same G(t) bit for bit
//! (the correlator is in the checkpoint); bad keys are refused naming them.

mod common;

use common::*;

fn case() -> std::path::PathBuf {
    repo().join("crates/selm-cli/tests/cases/hookean-green-kubo.toml")
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn hookean_dumbbells_give_g0_equal_to_n_kt() {
    let d = tmpdir("gk-hookean");
    let o = run_cmd(&case(), &[], false, &d).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let a = &summary(&d)["analysis"];
    let gk = &a["green_kubo"];
    let (t, g) = (floats(&gk["t"]), floats(&gk["g"]));
    // n H^2 <Q1^2> <Q3^2> / k_B T (k_B T = 1; Gaussian bonds: <Q1^2 Q3^2> = <Q1^2><Q3^2>)
    let (n, h) = (100.0 / 4096.0, 0.6);
    let m = |c: &str| a["extension_moments"][c]["mean"].as_f64().unwrap();
    let want = n * h * h * m("xx") * m("zz");
    // the error of G(0), a mean of squares of stresses correlated over lambda = eta0/G(0):
    // sqrt(2 lambda / T) for one channel, over five independent ones sqrt(2 lambda / (5 T)),
    // T = 20000 x 0.5 sampled; 5 of those (here about 15 %)
    let eta0 = gk["eta0"].as_f64().unwrap();
    let lambda = eta0 / g[0];
    let rel = (2.0 * lambda / (5.0 * 10_000.0)).sqrt();
    assert!(
        (g[0] / want - 1.0).abs() < 5.0 * rel,
        "G(0) {} vs n H^2 <Q1^2><Q3^2> = {want} (5 s.e. = {})",
        g[0],
        5.0 * rel
    );
    assert!(lambda > 5.0 && lambda < 50.0, "relaxation time {lambda}");
    // G decays: below a fifth of G(0) by three relaxation times
    let late = t.iter().position(|&x| x >= 3.0 * lambda).unwrap();
    assert!(
        g[late] < 0.2 * g[0],
        "G({}) = {} of G(0) = {}",
        t[late],
        g[late],
        g[0]
    );
    // the dynamic moduli: positive, G' rising with w at low w
    let (gp, gpp) = (floats(&gk["storage_modulus"]), floats(&gk["loss_modulus"]));
    assert!(gp.len() >= 10 && gpp.iter().all(|x| *x > 0.0), "{gk}");
    assert!(gp[1] > gp[0] && gp[2] > gp[1], "{gp:?}");
    assert!(gk["psi1_0"].as_f64().unwrap() > 0.0);
    // the Maxwell modes: their sum is G(0) and their eta0 = sum g tau the integral's, within
    // the fit's freedom (5 %, 15 %: G's noise past a relaxation time is what the modes
    // smooth); their G'' the transform's around w lambda = 1, within 15 %
    let mx = &gk["maxwell"];
    let (tau, gm) = (floats(&mx["tau"]), floats(&mx["g"]));
    let sum: f64 = gm.iter().sum();
    assert!(
        (sum / g[0] - 1.0).abs() < 0.05,
        "sum of modes {sum} vs G(0) {}",
        g[0]
    );
    let eta_modes: f64 = tau.iter().zip(&gm).map(|(t, g)| t * g).sum();
    assert!(
        (eta_modes / eta0 - 1.0).abs() < 0.15,
        "{eta_modes} vs {eta0}"
    );
    let omega = floats(&gk["omega"]);
    let k = omega.iter().position(|w| w * lambda >= 1.0).unwrap();
    let fit_loss = floats(&mx["loss_modulus"]);
    assert!(
        (fit_loss[k] / gpp[k] - 1.0).abs() < 0.15,
        "G'' {} vs {}",
        fit_loss[k],
        gpp[k]
    );
}

#[test]
fn a_resumed_run_continues_the_correlator_bit_for_bit() {
    let sets = ["--set", "integrator.steps=3000"];
    let (full, d) = assert_resumes_in_pieces(&case(), &sets, &[1234], "gk");
    assert_eq!(
        summary(&d)["analysis"]["green_kubo"],
        summary(&full)["analysis"]["green_kubo"]
    );
}

#[test]
fn bad_green_kubo_keys_are_refused_naming_them() {
    for (set, says) in [
        (
            "analysis.green_kubo_every=-1",
            "analysis.green_kubo_every: -1 is negative",
        ),
        (
            "analysis.green_kubo_t_cut=0.0",
            "analysis.green_kubo_t_cut: 0 is not allowed",
        ),
    ] {
        let o = selm()
            .arg("run")
            .arg(case())
            .args(["--set", set, "--dry-run"])
            .output()
            .unwrap();
        assert!(
            !o.status.success() && text(&o).contains(says),
            "{set}: {}",
            text(&o)
        );
    }
    let o = selm()
        .arg("run")
        .arg(case())
        .args([
            "--set",
            "analysis.green_kubo_every=0",
            "--set",
            "analysis.green_kubo_t_cut=5.0",
            "--dry-run",
        ])
        .output()
        .unwrap();
    assert!(
        !o.status.success() && text(&o).contains("Green-Kubo is off"),
        "{}",
        text(&o)
    );
}
