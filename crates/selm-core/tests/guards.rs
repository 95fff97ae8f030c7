//! The per-step guard rails: a FENE bond near r0 and a large step are warned about with the
//! bond or particle named, a step past the stop threshold ends the run cleanly, and an
//! energy jump is reported.

mod common;

use selm_core::forces::{Bonds, ConstantForce, Fene, Force};
use selm_core::{GuardKind, Guards, ShearProtocol, SimError, Simulation, SimulationParams, System};

fn params(dt: f64) -> SimulationParams {
    common::unit_params(8, dt, ShearProtocol::None, false, 1)
}

fn pulled(force: f64) -> Vec<Box<dyn Force>> {
    vec![
        Box::new(Bonds::new(
            vec![[0, 1]],
            Fene {
                stiffness: 1.0,
                max_extension: 2.0,
            },
        )),
        Box::new(ConstantForce {
            particles: vec![0],
            force: [-force, 0.0, 0.0],
        }),
        Box::new(ConstantForce {
            particles: vec![1],
            force: [force, 0.0, 0.0],
        }),
    ]
}

#[test]
fn a_fene_bond_near_r0_is_warned_about_with_its_particles() {
    // a constant pull of 20 against the FENE spring: equilibrium at 0.995 r0
    let mut sim = Simulation::new(System::new(
        params(0.05),
        vec![[3.0, 4.0, 4.0], [4.0, 4.0, 4.0]],
        pulled(20.0),
    ))
    .unwrap();
    let mut seen = Vec::new();
    for _ in 0..3000 {
        sim.step().unwrap();
        seen.extend(sim.take_warnings());
    }
    let fene: Vec<_> = seen.iter().filter(|w| w.kind == GuardKind::Fene).collect();
    assert!(!fene.is_empty());
    assert!(
        fene[0].message.contains("bond 0 (particles 0 and 1)"),
        "{}",
        fene[0].message
    );
    // reported in full five times, counted after that
    assert_eq!(fene.len(), 5);
    assert!(sim.warning_count(GuardKind::Fene) > 5);
}

#[test]
fn a_step_past_the_stop_threshold_ends_the_run_naming_the_particle() {
    let mut sim = Simulation::new(System::new(
        params(1.0),
        vec![[3.0, 4.0, 4.0], [4.0, 4.0, 4.0]],
        Vec::new(),
    ))
    .unwrap();
    sim.set_guards(Guards::default()).unwrap();
    // a free pair kicked apart hard: one step moves them by several cells
    let terms: Vec<Box<dyn Force>> = vec![
        Box::new(ConstantForce {
            particles: vec![0],
            force: [-1000.0, 0.0, 0.0],
        }),
        Box::new(ConstantForce {
            particles: vec![1],
            force: [1000.0, 0.0, 0.0],
        }),
    ];
    let mut sim2 = Simulation::new(System::new(
        params(1.0),
        vec![[2.0, 4.0, 4.0], [6.0, 4.0, 4.0]],
        terms,
    ))
    .unwrap();
    let err = sim2.step().unwrap_err();
    match &err {
        SimError::Unstable {
            particle, cells, ..
        } => {
            assert!(*particle <= 1);
            assert!(*cells > 4.0);
        }
        e => panic!("unexpected {e}"),
    }
    assert!(
        err.to_string().contains("past guards.step_stop = 4 dx"),
        "{err}"
    );
    // the same with the stop switched off is only a warning
    let mut terms2: Vec<Box<dyn Force>> = Vec::new();
    for (p, f) in [(0, -1000.0), (1, 1000.0)] {
        terms2.push(Box::new(ConstantForce {
            particles: vec![p],
            force: [f, 0.0, 0.0],
        }));
    }
    let mut sim3 = Simulation::new(System::new(
        params(1.0),
        vec![[2.0, 4.0, 4.0], [6.0, 4.0, 4.0]],
        terms2,
    ))
    .unwrap();
    sim3.set_guards(Guards {
        step_stop: f64::INFINITY,
        ..Guards::default()
    })
    .unwrap();
    sim3.step().unwrap();
    let w = sim3.take_warnings();
    assert!(w
        .iter()
        .any(|w| w.kind == GuardKind::Step && w.message.contains("dx in one step")));
    // thresholds are checked
    assert!(sim
        .set_guards(Guards {
            step_stop: 0.1,
            ..Guards::default()
        })
        .is_err());
    assert!(sim
        .set_guards(Guards {
            fene_warn: f64::NAN,
            ..Guards::default()
        })
        .is_err());
}

#[test]
fn an_energy_jump_is_reported() {
    // a FENE dimer released from 0.99 r0 relaxes in a few steps: a jump of many kT
    let fene: Vec<Box<dyn Force>> = vec![Box::new(Bonds::new(
        vec![[0, 1]],
        Fene {
            stiffness: 10.0,
            max_extension: 2.0,
        },
    ))];
    let mut sim = Simulation::new(System::new(
        params(0.01),
        vec![[3.0, 4.0, 4.0], [4.98, 4.0, 4.0]],
        fene,
    ))
    .unwrap();
    sim.step().unwrap();
    let w = sim.take_warnings();
    assert!(w.iter().any(|w| w.kind == GuardKind::Energy), "{w:?}");
}

/// A term whose energy turns non-finite: the step that makes it stops the run with the
/// quantity named, and the state stays the last valid one's for the caller to report.
#[test]
fn a_non_finite_energy_stops_the_run_naming_it() {
    use selm_core::forces::ForceError;
    use selm_core::{Cell, Vec3};
    struct Blows(f64);
    impl Force for Blows {
        fn name(&self) -> &str {
            "blows"
        }
        fn accumulate(&self, x: &[Vec3], _: &Cell, _: &mut [Vec3]) -> Result<f64, ForceError> {
            // finite until the particle has moved past x1 = 4.05
            Ok(if x[0][0] > self.0 { f64::NAN } else { 1.0 })
        }
    }
    let p = SimulationParams {
        fluid: selm_core::FluidParams {
            fluctuations: false,
            ..common::unit_params(8, 0.1, ShearProtocol::None, false, 1).fluid
        },
        ..common::unit_params(8, 0.1, ShearProtocol::None, false, 1)
    };
    let push = ConstantForce {
        particles: vec![0],
        force: [1.0, 0.0, 0.0],
    };
    let back = ConstantForce {
        particles: vec![1],
        force: [-1.0, 0.0, 0.0],
    };
    let terms: Vec<Box<dyn Force>> = vec![Box::new(push), Box::new(back), Box::new(Blows(4.05))];
    let mut sim = Simulation::new(System::new(
        p,
        vec![[4.0, 4.0, 4.0], [1.0, 1.0, 1.0]],
        terms,
    ))
    .unwrap();
    let mut stopped = None;
    for _ in 0..1000 {
        if let Err(e) = sim.step() {
            stopped = Some(e);
            break;
        }
    }
    match stopped {
        Some(SimError::NonFiniteOutput { quantity, step, .. }) => {
            assert_eq!(quantity, "the potential energy");
            assert!(step > 1, "after some steps: {step}");
        }
        other => panic!("expected a non-finite energy stop, got {other:?}"),
    }
}
