//! Creep and recovery from the CLI (tests/cases/hookean-creep.toml, Hookean dumbbells in
//! Regime II): thermo.csv's rate balances the target with stress.csv's sigma_13 at every
//! step (sigma0 = mu gamma_dot + sigma_13), the strain is the sum of the rates, summary.json
//! has J(t) and the recoil, and a run stopped mid-creep and mid-recovery resumes to the
//! uninterrupted run's directory.

mod common;

use common::*;

fn case() -> std::path::PathBuf {
    repo().join("crates/selm-cli/tests/cases/hookean-creep.toml")
}

#[test]
fn creep_balances_the_target_stress_and_recovers() {
    let d = tmpdir("creep");
    let o = run_cmd(&case(), &[], false, &d).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let (th, rows) = csv_table(&d.join("thermo.csv"));
    let (sh, srows) = csv_table(&d.join("stress.csv"));
    let (t, strain, rate) = (col(&th, "time"), col(&th, "strain"), col(&th, "shear_rate"));
    let sxz = col(&sh, "total_xz");
    let (mu, sigma0, dt) = (1.0, 0.05, 0.25);
    for n in 0..rows.len() - 1 {
        let target = if rows[n][t] < 100.0 { sigma0 } else { 0.0 };
        // the rate of the step from n: what thermo.csv shows at n + 1; the files hold 11
        // significant digits of values below 0.1: the balance holds to 2e-12 (4e-11 of sigma0)
        let balance = mu * rows[n + 1][rate] + srows[n][sxz];
        assert!(
            (balance - target).abs() < 2e-12,
            "step {n}: {balance} vs {target}"
        );
        let ds = rows[n + 1][strain] - rows[n][strain];
        assert!(
            (ds - rows[n + 1][rate] * dt).abs() < 1e-11,
            "step {n}: ds {ds}"
        );
    }
    let segs = summary(&d)["analysis"]["segments"].clone();
    let creep = &segs[0]["analysis"];
    assert_eq!(creep["kind"], "creep");
    // the dumbbells add to the solvent's viscosity: sigma0/<rate> > mu, by far more than its
    // error; J(t) grows
    let eta = creep["viscosity"]["mean"].as_f64().unwrap();
    let eta_se = creep["viscosity"]["se"].as_f64().unwrap();
    assert!(eta - 5.0 * eta_se > mu, "creep viscosity {eta} +- {eta_se}");
    let j = creep["compliance"]["j"].as_array().unwrap();
    assert!(j[99].as_f64().unwrap() > 5.0 * j[0].as_f64().unwrap());
    // the recoil: the stretched dumbbells pull the strain back, by a recoverable compliance
    // well above its error
    let rec = &segs[1]["analysis"];
    assert_eq!(rec["kind"], "recovery");
    let r = rec["recoverable_compliance"]["mean"].as_f64().unwrap();
    let r_se = rec["recoverable_compliance"]["se"].as_f64().unwrap();
    assert!(r > 5.0 * r_se, "recoverable compliance {r} +- {r_se}");
    assert_eq!(summary(&d)["shear"]["protocol"], "creep");
}

#[test]
fn a_creep_resumes_mid_creep_and_mid_recovery_bit_for_bit() {
    // 250: mid-creep; 550: mid-recovery
    assert_resumes_in_pieces(&case(), &[], &[250, 300], "creep");
}
