//! Stress control (creep and recovery, `ShearProtocol::Creep`): in Regime II the rate of every
//! step balances the target exactly, sigma0 = mu gamma_dot + sigma_micro,13(X); without a
//! microstructure the strain is sigma0 t/mu; in Regime I the rate relaxes to the balance with
//! the response time; the cap holds and is reported; a restored state continues bit for bit.

mod common;

use selm_core::hydro::Regime;
use selm_core::shear::Creep;
use selm_core::{GuardKind, ShearProtocol, Simulation, System};

fn creep(stress: f64, rate_cap: Option<f64>) -> ShearProtocol {
    ShearProtocol::Creep(Creep {
        stress,
        duration: 10.0,
        recovery: 10.0,
        start: 1.0,
        rate_cap,
        response_time: None,
    })
}

fn dimers(shear: ShearProtocol, regime: Regime) -> Simulation {
    common::thermal_dimers(shear, regime, 5)
}

fn sigma13(sim: &Simulation) -> f64 {
    let s = sim.stress().unwrap().total;
    0.5 * (s[0][2] + s[2][0])
}

#[test]
fn in_regime_two_every_step_balances_the_target_stress_exactly() {
    let mut sim = dimers(creep(0.3, None), Regime::QuasiSteady);
    let (dt, mu) = (0.05, 1.0);
    let mut strain = 0.0;
    for n in 0..500 {
        let (t, s13) = (sim.time(), sigma13(&sim));
        sim.step().unwrap();
        let rate = sim.shear_rate();
        // before the start (t < 1) and after the recovery (t >= 21): at rest
        let target = if t < 1.0 - 1e-9 {
            None
        } else if t < 11.0 - 1e-9 {
            Some(0.3)
        } else if t < 21.0 - 1e-9 {
            Some(0.0)
        } else {
            None
        };
        match target {
            Some(sigma0) => assert!(
                (mu * rate + s13 - sigma0).abs() < 1e-12,
                "step {n}: mu rate {} + sigma13 {s13} vs {sigma0}",
                mu * rate
            ),
            None => assert_eq!(rate, 0.0, "step {n} at t = {t}"),
        }
        strain += rate * dt;
        assert!((sim.strain() - strain).abs() < 1e-12);
        assert_eq!(sim.observables().strain, sim.strain());
    }
    // the frame followed: a remap happened (|strain| passed 1/2) and the frame strain is
    // within [-1/2, 1/2]
    assert!(sim.strain() > 0.5, "{}", sim.strain());
    assert!(sim.cell().strain.abs() <= 0.5);
}

#[test]
fn without_a_microstructure_the_strain_is_sigma0_t_over_mu() {
    let p = common::unit_params(8, 0.05, creep(0.3, None), false, 1);
    let mut sim = Simulation::new(System::new(p, vec![[1.0, 1.0, 1.0]], vec![])).unwrap();
    for _ in 0..200 {
        sim.step().unwrap();
    }
    // 200 steps: from t = 1 (step 20) to 10: 180 steps at 0.3
    assert!(
        (sim.strain() - 0.3 * 180.0 * 0.05).abs() < 1e-12,
        "{}",
        sim.strain()
    );
}

#[test]
fn in_regime_one_the_rate_relaxes_to_the_balance_with_the_response_time() {
    let mut p = common::unit_params(8, 0.05, creep(0.3, None), false, 1);
    p.regime = Regime::TimeDependent { keep_mean: false };
    let tau = p.fluid.density * 64.0 / (4.0 * std::f64::consts::PI.powi(2) * p.fluid.viscosity);
    let mut sim = Simulation::new(System::new(p, vec![[1.0, 1.0, 1.0]], vec![])).unwrap();
    for _ in 0..20 {
        sim.step().unwrap();
    }
    for n in 1..=100 {
        sim.step().unwrap();
        let want = 0.3 * (1.0 - (-(n as f64) * 0.05 / tau).exp());
        assert!(
            (sim.shear_rate() - want).abs() < 1e-12,
            "{n}: {} vs {want}",
            sim.shear_rate()
        );
    }
}

#[test]
fn the_rate_cap_holds_and_is_reported() {
    let mut sim = dimers(creep(0.3, Some(0.1)), Regime::QuasiSteady);
    let mut seen = Vec::new();
    for _ in 0..100 {
        sim.step().unwrap();
        assert!(sim.shear_rate().abs() <= 0.1);
        seen.extend(sim.take_warnings());
    }
    assert!(sim.warning_count(GuardKind::RateCap) > 0);
    assert!(
        seen.iter().any(|w| w.message.contains("shear.rate_cap")),
        "{seen:?}"
    );
}

#[test]
fn a_restored_creep_continues_bit_for_bit() {
    let mut a = dimers(creep(0.3, None), Regime::QuasiSteady);
    for _ in 0..150 {
        a.step().unwrap();
    }
    let state = a.state();
    assert!(state.shear_control.is_some());
    let mut b = dimers(creep(0.3, None), Regime::QuasiSteady);
    b.restore(state.clone()).unwrap();
    for _ in 0..150 {
        a.step().unwrap();
        b.step().unwrap();
    }
    assert_eq!(a.state(), b.state());
    // a state without stress control is refused, naming the checkpoint
    let mut plain = state;
    plain.shear_control = None;
    let e = dimers(creep(0.3, None), Regime::QuasiSteady)
        .restore(plain)
        .unwrap_err();
    assert!(e.to_string().contains("stress-control"), "{e}");
}
