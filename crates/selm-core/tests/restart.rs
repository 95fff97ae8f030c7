//! A run stopped at any step and continued from its state is the uninterrupted run, bit for
//! bit: under shear through remaps, with thermal noise and with bonds breaking.

use selm_core::builders::{gel_network, GelParams};
use selm_core::forces::{
    Bonds, CosineAngle, Force, GaussianWell, Harmonic, TangentBending, Triples,
};
use selm_core::noise::Streams;
use selm_core::{
    Cell, FluidParams, Grid, ShearProtocol, Simulation, SimulationParams, System, Vec3,
};

fn setup() -> (
    SimulationParams,
    Vec<Vec3>,
    impl Fn() -> Vec<Box<dyn Force>>,
) {
    let grid = Grid::new([16, 16, 16], 11.25);
    let fluid = FluidParams {
        viscosity: 6.0221e5,
        density: 602.21,
        temperature: 300.0,
        fluctuations: true,
    };
    let params = SimulationParams {
        // strain 0.034 per step: remaps every ~30 steps, links break within a few dozen
        shear: ShearProtocol::Steady {
            rate: 0.024,
            start: 0.0,
        },
        ..SimulationParams::new(grid, fluid, 1.4222, 77)
    };
    let cell = Cell::new(grid.lengths(), 0.0);
    let gp = GelParams {
        chains: 6,
        ..GelParams::paper()
    };
    let gel = gel_network(&gp, &cell, &Streams::new(5)).unwrap();
    let g2 = gel.clone();
    let terms = move || -> Vec<Box<dyn Force>> {
        vec![
            Box::new(Bonds::new(
                g2.chain_bonds.clone(),
                Harmonic {
                    stiffness: 2.9932e5,
                    rest_length: 30.0,
                },
            )),
            Box::new(Triples::new(
                g2.chain_bending.clone(),
                TangentBending {
                    stiffness: 2.9932e8,
                },
            )),
            Box::new(
                Bonds::new(
                    g2.links.clone(),
                    GaussianWell {
                        stiffness: 2.9932e5,
                        rest_length: 30.0,
                        width: 5.0,
                        break_at: 3.0,
                    },
                )
                .named("link"),
            ),
            Box::new(
                Triples::new(
                    g2.link_angles.clone(),
                    CosineAngle {
                        stiffness: 2.9932e8,
                        angle: 70f64.to_radians(),
                    },
                )
                .depending_on("link", g2.angle_link.clone()),
            ),
        ]
    };
    (params, gel.positions, terms)
}

#[test]
fn continuing_from_a_state_is_bit_identical() {
    let (params, pos, terms) = setup();
    let total = 120;
    let mut reference = Simulation::new(System::new(params, pos.clone(), terms())).unwrap();
    let mut states = Vec::new();
    for _ in 0..total {
        reference.step().unwrap();
        states.push(reference.state());
    }
    let end = reference.observables();
    assert!(end.remaps >= 2, "remaps {}", end.remaps);
    assert!(end.broken >= 1, "no link broke");
    for stop in [1usize, 37, 90] {
        let mut resumed = Simulation::new(System::new(params, pos.clone(), terms())).unwrap();
        resumed.restore(states[stop - 1].clone()).unwrap();
        for _ in stop..total {
            resumed.step().unwrap();
        }
        assert_eq!(resumed.state(), reference.state(), "stopped at {stop}");
        assert_eq!(resumed.observables(), end);
        let (a, b) = (resumed.stress().unwrap(), reference.stress().unwrap());
        assert_eq!(a, b);
    }
    // a state of another structure is refused
    let mut other = Simulation::new(System::new(params, pos[..10].to_vec(), Vec::new())).unwrap();
    assert!(other.restore(states[5].clone()).is_err());
}

/// The same with the thermal drift, the midpoint scheme and the Leimkuhler-Matthews scheme:
/// the drift's random stream, the two half steps' noise and the next step's shared draw are
/// keyed by the step, so a resumed run draws them again and continues bit for bit, through
/// remaps and breakings; the same bits on 1 and 2 threads.
#[test]
fn continuing_with_the_drift_and_the_midpoint_scheme_is_bit_identical() {
    let (base, pos, terms) = setup();
    for (scheme, drift) in [
        (selm_core::SchemeKind::EulerMaruyama, selm_core::Drift::Rfd),
        (selm_core::SchemeKind::Midpoint, selm_core::Drift::Rfd),
        (
            selm_core::SchemeKind::LeimkuhlerMatthews,
            selm_core::Drift::Rfd,
        ),
    ] {
        let params = SimulationParams {
            scheme,
            drift,
            ..base
        };
        let total = 80;
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut sim = Simulation::new(System::new(params, pos.clone(), terms())).unwrap();
                let mut states = Vec::new();
                for _ in 0..total {
                    sim.step().unwrap();
                    states.push(sim.state());
                }
                (sim, states)
            })
        };
        let (reference, states) = run(1);
        let (two, _) = run(2);
        assert_eq!(
            two.state(),
            reference.state(),
            "{}: 1 vs 2 threads",
            scheme.name()
        );
        assert!(reference.observables().remaps >= 1);
        let mut resumed = Simulation::new(System::new(params, pos.clone(), terms())).unwrap();
        resumed.restore(states[36].clone()).unwrap();
        for _ in 37..total {
            resumed.step().unwrap();
        }
        assert_eq!(resumed.state(), reference.state(), "{}", scheme.name());
        // and the drift moves the particles: not the run without it
        let plain = SimulationParams {
            scheme: selm_core::SchemeKind::EulerMaruyama,
            drift: selm_core::Drift::None,
            ..base
        };
        let mut other = Simulation::new(System::new(plain, pos.clone(), terms())).unwrap();
        other.step().unwrap();
        assert_ne!(other.state(), states[0]);
    }
}

/// The same in Regime I: the fluid's velocity state is part of the state, and the remap
/// re-indexes it.
#[test]
fn continuing_a_time_dependent_run_is_bit_identical() {
    let (params, pos, terms) = setup();
    let regime = selm_core::Regime::TimeDependent { keep_mean: false };
    let mut reference = Simulation::new(System::new(
        SimulationParams { regime, ..params },
        pos.clone(),
        terms(),
    ))
    .unwrap();
    let mut states = Vec::new();
    for _ in 0..90 {
        reference.step().unwrap();
        states.push(reference.state());
    }
    assert!(reference.observables().remaps >= 2);
    assert!(!states[0].fluid.is_empty());
    let mut resumed = Simulation::new(System::new(
        SimulationParams { regime, ..params },
        pos.clone(),
        terms(),
    ))
    .unwrap();
    resumed.restore(states[40].clone()).unwrap();
    for _ in 41..90 {
        resumed.step().unwrap();
    }
    assert_eq!(resumed.state(), reference.state());
    // a Regime II state does not fit a Regime I run
    let mut two = Simulation::new(System::new(params, pos.clone(), terms())).unwrap();
    two.step().unwrap();
    let mut one = Simulation::new(System::new(
        SimulationParams { regime, ..params },
        pos,
        terms(),
    ))
    .unwrap();
    assert!(one.restore(two.state()).is_err());
}
