//! Lees-Edwards shear end to end (PHYSICS-NOTES secs. 2 and 6): force-free tracers at T = 0
//! move with u_inf at every height, across the sheared face too; interactions across the
//! face equal those of interior translates at any frame strain and through a remap; bond
//! vectors and unwrapped positions stay consistent through many remaps; the strain
//! bookkeeping of a long run is exact; an oscillation of amplitude 1/2 never remaps.

mod common;

use selm_core::forces::pairs::Exclusions;
use selm_core::forces::{Bonds, Fene, Force, Harmonic, PairTable, Pairs, Wca};
use selm_core::geom::{add, norm2, sub};
use selm_core::{Cell, Grid, ShearProtocol, SimError, Simulation, SimulationParams, System, Vec3};

fn params(n: usize, dt: f64, shear: ShearProtocol, thermal: bool) -> SimulationParams {
    common::unit_params(n, dt, shear, thermal, 3)
}

/// Heights that probe the sheared face: on it, within 2 dx of it on both sides, in the
/// interior, and starting outside the cell (they enter through the face).
fn probe_tracers(l: f64) -> Vec<Vec3> {
    let heights = [
        0.0,
        0.3,
        1.7,
        4.1,
        l - 1.9,
        l - 0.2,
        l - 1e-9,
        -0.4,    // below the face: wraps to the top with the Lees-Edwards shift
        l + 0.3, // above it
    ];
    heights
        .iter()
        .enumerate()
        .map(|(i, &h)| [0.37 + 0.91 * i as f64, 1.3 + 0.7 * i as f64, h])
        .collect()
}

/// Runs tracers at T = 0 and checks every step: the position is the start advected by
/// u_inf (x1 + (s(t) - s(0)) x3), modulo the sheared lattice, and the step's mean velocity
/// is (s(t+dt) - s(t))/dt x3, both to 1e-10 relative; with every kernel (the stencils
/// near and across the sheared face differ in width) and both schemes (the midpoint's
/// predictor crosses the face in the frame of the step's middle).
fn check_tracers(shear: ShearProtocol, steps: usize) -> u64 {
    let mut remaps = None;
    for kernel in selm_core::KernelKind::ALL {
        for scheme in selm_core::SchemeKind::ALL {
            let r = check_tracers_with(*kernel, *scheme, shear, steps);
            assert!(
                remaps.is_none_or(|m| m == r),
                "{} {}: {r} remaps",
                kernel.name(),
                scheme.name()
            );
            remaps = Some(r);
        }
    }
    remaps.expect("a kernel")
}

fn check_tracers_with(
    kernel: selm_core::KernelKind,
    scheme: selm_core::SchemeKind,
    shear: ShearProtocol,
    steps: usize,
) -> u64 {
    let n = 8;
    let dt = 0.1;
    let p = SimulationParams {
        kernel,
        scheme,
        drift: scheme.default_drift(),
        guards: selm_core::Guards::for_kernel(kernel),
        ..params(n, dt, shear, false)
    };
    let l = n as f64;
    let given = probe_tracers(l);
    let mut sim = Simulation::new(System::new(p, given.clone(), Vec::new())).expect("valid");
    let start: Vec<Vec3> = sim.positions().to_vec(); // wrapped by the simulation
    let mut prev = start.clone();
    let mut worst_pos: f64 = 0.0;
    let mut worst_vel: f64 = 0.0;
    for _ in 0..steps {
        let s_before = shear.strain(sim.time());
        sim.step().expect("stable");
        let s_now = shear.strain(sim.time());
        let cell = *sim.cell();
        for (i, x) in sim.positions().iter().enumerate() {
            let h = start[i][2];
            let expect = [start[i][0] + s_now * h, start[i][1], h];
            let d = cell.separation(expect, *x);
            let scale = (s_now * h).abs().max(l);
            worst_pos = worst_pos.max(norm2(d).sqrt() / scale);
            // mean velocity over the step, against u_inf at the tracer's height
            let v = cell.separation(prev[i], *x).map(|c| c / dt);
            let u = (s_now - s_before) / dt * h;
            let err = norm2(sub(v, [u, 0.0, 0.0])).sqrt();
            // relative to u, or to the flow speed one cell up for tracers on the plane x3 = 0
            let speed_one_cell = (s_now - s_before).abs() / dt;
            worst_vel = worst_vel.max(err / u.abs().max(speed_one_cell));
            // the unwrapped position is the given start advected at its own height
            let g = given[i];
            let expect_unw = [g[0] + s_now * g[2], g[1], g[2]];
            let unw: Vec3 = sim.unwrapped_positions().nth(i).unwrap();
            let du = norm2(sub(unw, expect_unw)).sqrt() / scale;
            assert!(
                du < 1e-10,
                "tracer {i}: unwrapped {unw:?} vs {expect_unw:?}"
            );
        }
        prev.copy_from_slice(sim.positions());
    }
    assert!(
        worst_pos < 1e-10,
        "{}: position error {worst_pos:e}",
        kernel.name()
    );
    assert!(
        worst_vel < 1e-10,
        "{}: velocity error {worst_vel:e}",
        kernel.name()
    );
    sim.observables().remaps
}

#[test]
fn tracers_at_zero_temperature_move_with_the_background_flow_steady() {
    // rate dt L3 = 0.36 dx per step at the face; 300 steps reach strain 13.5 (13 remaps)
    let remaps = check_tracers(
        ShearProtocol::Steady {
            rate: 0.45,
            start: 0.2,
        },
        300,
    );
    assert_eq!(remaps, 13);
}

#[test]
fn tracers_at_zero_temperature_move_with_the_background_flow_oscillatory() {
    // amplitude 1.6 remaps back and forth every half period
    let remaps = check_tracers(
        ShearProtocol::Oscillatory {
            amplitude: 1.6,
            omega: 0.2,
            start: 0.5,
        },
        400,
    );
    assert!(remaps >= 4, "{remaps}");
}

/// A schedule: start-up, cessation, a step strain (small enough that a step's displacement
/// stays below half the cell, so the velocity check's nearest image holds; it remaps),
/// reversal and a decaying oscillation, then rest: every tracer moves with u_inf, at every
/// step, with every kernel and scheme.
#[test]
fn tracers_follow_every_segment_of_a_schedule() {
    use selm_core::shear::{Schedule, Segment};
    let segments = [
        Segment::Steady {
            rate: 0.3,
            duration: 2.0,
        },
        Segment::Rest { duration: 1.0 },
        Segment::Step { strain: 0.3 },
        Segment::Steady {
            rate: -0.2,
            duration: 1.5,
        },
        Segment::Oscillatory {
            amplitude: 1.2,
            omega: 1.5,
            decay: 0.1,
            duration: 8.0,
        },
    ];
    let shear = ShearProtocol::Schedule(Schedule::new(&segments, 0.35).unwrap());
    let remaps = check_tracers(shear, 150);
    assert!(remaps >= 3, "{remaps}");
}

/// A step strain of 2.3 moves every point affinely in one step, through several remaps at
/// once: x1 + 2.3 x3 exactly (the unwrapped positions), the frame strain within [-1/2, 1/2].
#[test]
fn a_large_step_strain_is_affine_through_several_remaps() {
    use selm_core::shear::{Schedule, Segment};
    let segments = [
        Segment::Rest { duration: 0.25 },
        Segment::Step { strain: 2.3 },
        Segment::Rest { duration: 1.0 },
    ];
    let shear = ShearProtocol::Schedule(Schedule::new(&segments, 0.0).unwrap());
    let l = 8.0;
    let given = probe_tracers(l);
    let mut sim = Simulation::new(System::new(
        params(8, 0.1, shear, false),
        given.clone(),
        Vec::new(),
    ))
    .expect("valid");
    for _ in 0..10 {
        sim.step().expect("stable");
        let s = shear.strain(sim.time());
        for (g, unw) in given.iter().zip(sim.unwrapped_positions()) {
            let want = [g[0] + s * g[2], g[1], g[2]];
            let err = norm2(sub(unw, want)).sqrt();
            assert!(err < 1e-10 * l.max((s * g[2]).abs()), "{unw:?} vs {want:?}");
        }
        let o = sim.observables();
        assert!(
            o.frame_strain.abs() <= 0.5,
            "frame strain {}",
            o.frame_strain
        );
    }
    assert_eq!(shear.strain(sim.time()), 2.3);
    assert_eq!(sim.observables().remaps, 2);
}

/// Three structures: a dimer, a six-bead ring (a vesicle-like closed loop) and a five-point
/// chain, in the interior of a 12^3 cell, with their bond terms.
fn structures() -> Vec<(Vec<Vec3>, Box<dyn Force>)> {
    let c = [6.0, 6.0, 6.0];
    let dimer = vec![add(c, [-0.6, 0.2, -0.5]), add(c, [0.5, -0.1, 0.7])];
    let ring: Vec<Vec3> = (0..6)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 6.0;
            add(c, [1.6 * a.cos(), 0.3 * (2.0 * a).sin(), 1.6 * a.sin()])
        })
        .collect();
    let chain: Vec<Vec3> = (0..5)
        .map(|k| {
            let t = k as f64 - 2.0;
            add(c, [0.7 * t, 0.25 * t * t - 0.5, 0.9 * t])
        })
        .collect();
    let ring_pairs = (0..6).map(|k| [k, (k + 1) % 6]).collect();
    let chain_pairs = (0..4).map(|k| [k, k + 1]).collect();
    vec![
        (
            dimer,
            Box::new(Bonds::new(
                vec![[0, 1]],
                Harmonic {
                    stiffness: 3.0,
                    rest_length: 0.8,
                },
            )) as Box<dyn Force>,
        ),
        (
            ring,
            Box::new(Bonds::new(
                ring_pairs,
                Harmonic {
                    stiffness: 2.0,
                    rest_length: 1.2,
                },
            )),
        ),
        (
            chain,
            Box::new(Bonds::new(
                chain_pairs,
                Fene {
                    stiffness: 5.0,
                    max_extension: 2.5,
                },
            )),
        ),
        (cluster(c), wca_term(7)),
    ]
}

/// Seven particles about 1.6 apart, every pair within the WCA range of each other's
/// neighbours.
fn cluster(c: Vec3) -> Vec<Vec3> {
    (0..7)
        .map(|k| {
            if k == 6 {
                return c;
            }
            let a = std::f64::consts::TAU * k as f64 / 6.0;
            add(c, [1.55 * a.cos(), 0.4 * (3.0 * a).sin(), 1.55 * a.sin()])
        })
        .collect()
}

/// WCA between all of `n` particles of one species (r_c = 2^(1/6) 1.7 = 1.91).
fn wca_term(n: usize) -> Box<dyn Force> {
    let mut table = PairTable::new(1);
    table.set(
        0,
        0,
        Wca {
            epsilon: 2.0,
            sigma: 1.7,
        },
    );
    Box::new(Pairs::new(
        "wca",
        table,
        vec![0; n],
        Exclusions::default(),
        0.4,
    ))
}

fn energy_forces(t: &dyn Force, x: &[Vec3], cell: &Cell) -> (f64, Vec<Vec3>) {
    let mut f = vec![[0.0; 3]; x.len()];
    let e = t.accumulate(x, cell, &mut f).expect("within range");
    (e, f)
}

#[test]
fn structures_across_the_sheared_face_match_their_interior_translates() {
    let l = 12.0;
    // frame strains, and the pair +1/2 / -1/2 that a remap connects (same lattice)
    for s in [-0.49, 0.0, 0.3, 0.49, 0.5, -0.5] {
        let cell = Cell::new([l; 3], s);
        for (x, term) in structures() {
            let (e0, f0) = energy_forces(term.as_ref(), &x, &cell);
            let mut split = 0;
            // translates that put the structure across the top face (x3 = L3), the bottom
            // one, and the corner where the sheared face meets the x1 face
            for shift in [
                [0.3, -2.0, 5.8],
                [-4.1, 3.3, -6.2],
                [5.9, 5.7, 6.1],
                [2.0 + s * l, 0.0, l + 5.5],
            ] {
                let moved: Vec<Vec3> = x.iter().map(|p| cell.wrap(add(*p, shift))).collect();
                // wrapping split the structure across the sheared face
                let (lo, hi) = moved
                    .iter()
                    .fold((l, 0.0f64), |(a, b), p| (a.min(p[2]), b.max(p[2])));
                if hi - lo > l / 2.0 {
                    split += 1;
                }
                let (e, f) = energy_forces(term.as_ref(), &moved, &cell);
                assert!(
                    (e - e0).abs() <= 1e-12 * e0.abs().max(1.0),
                    "s = {s}, {}: energy {e} vs {e0}",
                    term.name()
                );
                for (a, b) in f.iter().zip(&f0) {
                    assert!(norm2(sub(*a, *b)).sqrt() <= 1e-11 * norm2(*b).sqrt().max(1.0));
                }
                let net = f.iter().fold([0.0; 3], |acc, v| add(acc, *v));
                assert!(norm2(net).sqrt() < 1e-12, "net force {net:?}");
            }
            assert!(
                split >= 3,
                "s = {s}, {}: only {split} translates cut the face",
                term.name()
            );
        }
    }
    // the same wrapped configuration seen at frame strains +1/2 and -1/2 (a remap apart)
    let (x, term) = structures().remove(1);
    let up = Cell::new([l; 3], 0.5);
    let down = Cell::new([l; 3], -0.5);
    let moved: Vec<Vec3> = x
        .iter()
        .map(|p| up.wrap(add(*p, [1.0, 0.0, 5.9])))
        .collect();
    let rewrapped: Vec<Vec3> = moved.iter().map(|p| down.wrap(*p)).collect();
    let (e1, f1) = energy_forces(term.as_ref(), &moved, &up);
    let (e2, f2) = energy_forces(term.as_ref(), &rewrapped, &down);
    assert!((e1 - e2).abs() <= 1e-12 * e1.abs());
    for (a, b) in f1.iter().zip(&f2) {
        assert!(norm2(sub(*a, *b)).sqrt() <= 1e-11 * norm2(*b).sqrt().max(1.0));
    }
}

/// Thermal run under steady shear through several remaps: at every step each bond vector
/// (minimum image in q of the wrapped positions, mapped to x) equals the difference of the
/// unwrapped positions, so positions, bonds and every bond observable are continuous
/// through the remaps; the unwrapped positions move by no more than the step allows.
#[test]
fn bonds_and_positions_are_continuous_through_remaps() {
    for (scheme, drift) in [
        (selm_core::SchemeKind::EulerMaruyama, selm_core::Drift::None),
        (selm_core::SchemeKind::EulerMaruyama, selm_core::Drift::Rfd),
        (selm_core::SchemeKind::Midpoint, selm_core::Drift::Rfd),
        (
            selm_core::SchemeKind::LeimkuhlerMatthews,
            selm_core::Drift::Rfd,
        ),
    ] {
        continuity_through_remaps(scheme, drift);
    }
}

/// The thermal run above with one scheme and drift (the midpoint's forces, sources and
/// re-interpolation all use the frame of the step's middle, which a remap inside the step
/// leaves sheared on).
fn continuity_through_remaps(scheme: selm_core::SchemeKind, drift: selm_core::Drift) {
    let n = 16;
    let l = n as f64;
    let shear = ShearProtocol::Steady {
        rate: 0.06,
        start: 0.0,
    };
    let p = SimulationParams {
        scheme,
        drift,
        ..params(n, 0.1, shear, true)
    };
    let mut x = Vec::new();
    let mut terms: Vec<Box<dyn Force>> = Vec::new();
    let mut pairs_all = Vec::new();
    for (k, (xs, _)) in structures().into_iter().enumerate() {
        let base = x.len();
        // put each structure across the sheared face
        let shift = [1.5 * k as f64, 2.0 * k as f64, l / 2.0 + 2.0];
        x.extend(xs.iter().map(|q| add(*q, shift)));
        let m = xs.len();
        let pairs: Vec<[usize; 2]> = match k {
            0 => vec![[base, base + 1]],
            1 => (0..m).map(|j| [base + j, base + (j + 1) % m]).collect(),
            _ => (0..m - 1).map(|j| [base + j, base + j + 1]).collect(),
        };
        pairs_all.extend(pairs.iter().copied());
        terms.push(Box::new(Bonds::new(
            pairs,
            Harmonic {
                stiffness: 20.0,
                rest_length: 1.0,
            },
        )));
    }
    let mut sim = Simulation::new(System::new(p, x, terms)).expect("valid");
    let mut prev: Vec<Vec3> = sim.unwrapped_positions().collect();
    let mut prev_energy = sim.observables().potential_energy;
    let mut remap_steps = 0;
    for _ in 0..400 {
        let before = sim.observables().remaps;
        sim.step().expect("stable");
        let o = sim.observables();
        if o.remaps != before {
            remap_steps += 1;
        }
        let unw: Vec<Vec3> = sim.unwrapped_positions().collect();
        let cell = sim.cell();
        for &[i, j] in &pairs_all {
            let r = cell.separation(sim.positions()[i], sim.positions()[j]);
            let ru = sub(unw[j], unw[i]);
            assert!(
                norm2(sub(r, ru)).sqrt() < 1e-9,
                "step {}: bond {i}-{j} {r:?} vs unwrapped {ru:?}",
                o.step
            );
        }
        for (a, b) in unw.iter().zip(&prev) {
            // noise + drift per step is O(0.1); a lattice jump would be >= 16 * 0.5
            assert!(norm2(sub(*a, *b)).sqrt() < 2.0);
        }
        // the energy changes by thermal increments only, never by a jump at the remap
        assert!(
            (o.potential_energy - prev_energy).abs() < 40.0,
            "step {}",
            o.step
        );
        prev = unw;
        prev_energy = o.potential_energy;
    }
    assert_eq!(sim.observables().remaps, 2);
    assert_eq!(remap_steps, 2);
}

#[test]
fn strain_bookkeeping_is_exact_over_many_remaps() {
    let rate = 1.0;
    let shear = ShearProtocol::Steady { rate, start: 0.0 };
    let p = params(8, 0.05, shear, false);
    let start = vec![[1.0, 2.0, 3.25]];
    let mut sim = Simulation::new(System::new(p, start.clone(), Vec::new())).expect("valid");
    for _ in 0..20_000 {
        sim.step().expect("stable");
        let o = sim.observables();
        assert!(o.frame_strain.abs() <= 0.5);
        // s = s_f + k exactly: k is whole and the subtraction of a whole number is exact
        // while |s| < 2^52 ulp
        assert_eq!(o.strain - o.frame_strain, o.remaps as f64);
    }
    let o = sim.observables();
    let t = 20_000.0 * 0.05;
    assert_eq!(o.time, t);
    assert_eq!(o.strain, rate * t);
    assert_eq!(o.remaps, 1000);
    // after 1000 remaps the tracer is still exactly where u_inf took it
    let x = sim.positions()[0];
    let expect = [1.0 + o.strain * 3.25, 2.0, 3.25];
    let d = sim.cell().separation(expect, x);
    assert!(norm2(d).sqrt() < 1e-10 * o.strain * 3.25, "{d:?}");
}

#[test]
fn oscillation_of_amplitude_one_half_never_remaps() {
    let (g0, w) = (0.5, 0.0785);
    let shear = ShearProtocol::Oscillatory {
        amplitude: g0,
        omega: w,
        start: 0.0,
    };
    let dt = 0.5;
    let p = params(8, dt, shear, true);
    let mut sim = Simulation::new(System::new(
        p,
        vec![[1.0, 1.0, 1.0], [4.0, 5.0, 6.0]],
        Vec::new(),
    ))
    .expect("valid");
    let mut max_strain: f64 = 0.0;
    // 10 periods; omega t passes pi/2 (+1/2) and 3 pi/2 (-1/2) each period
    for k in 1..=1600u64 {
        sim.step().expect("stable");
        let o = sim.observables();
        let t = k as f64 * dt;
        assert!((o.strain - g0 * (w * t).sin()).abs() <= 1e-15);
        assert!((o.shear_rate - g0 * w * (w * t).cos()).abs() <= 1e-15);
        assert_eq!(o.frame_strain, o.strain);
        assert_eq!(o.remaps, 0);
        max_strain = max_strain.max(o.strain.abs());
    }
    assert!(max_strain > 0.4999, "{max_strain}");
}

#[test]
fn bad_shear_parameters_are_refused_with_the_field_named() {
    let steady = |rate: f64| ShearProtocol::Steady { rate, start: 0.0 };
    let cases = [
        (params(8, 0.1, steady(-1.0), false), "shear.rate"),
        (params(8, 0.1, steady(f64::NAN), false), "shear.rate"),
        (
            params(
                8,
                0.1,
                ShearProtocol::Oscillatory {
                    amplitude: f64::NAN,
                    omega: 1.0,
                    start: 0.0,
                },
                false,
            ),
            "shear.amplitude",
        ),
        (
            params(
                8,
                0.1,
                ShearProtocol::Oscillatory {
                    amplitude: 0.5,
                    omega: -2.0,
                    start: 0.0,
                },
                false,
            ),
            "shear.omega",
        ),
        // the face would move 8 cells per step
        (params(8, 1.0, steady(1.0), false), "integrator.dt"),
        (
            SimulationParams {
                grid: Grid::new([12, 8, 8], 1.0),
                ..params(8, 0.1, steady(0.1), false)
            },
            "mesh.cells",
        ),
    ];
    for (p, field) in cases {
        match Simulation::new(System::new(p, vec![[1.0; 3]], Vec::new())) {
            Err(SimError::Param(k)) => assert_eq!(k.path, field),
            Err(e) => panic!("{field}: unexpected error {e}"),
            Ok(_) => panic!("{field}: accepted"),
        }
    }
    // without shear any N1 is fine
    assert!(Simulation::new(System::new(
        SimulationParams {
            grid: Grid::new([12, 8, 8], 1.0),
            ..params(8, 0.1, ShearProtocol::None, false)
        },
        vec![[1.0; 3]],
        Vec::new()
    ))
    .is_ok());
}

/// A WCA pair at T = 0 under steady shear through a remap: started straddling the sheared
/// face, it moves exactly as the same pair started in the interior, shifted by whole mesh
/// cells in the frame's coordinates (the mesh, the kernel and the pair search are the same
/// there): the separations agree to round-off at every step, and the pair feels its
/// repulsion throughout.
#[test]
fn a_wca_pair_across_the_sheared_face_moves_as_its_interior_translate() {
    let n = 16;
    let l = n as f64;
    let shear = ShearProtocol::Steady {
        rate: 0.05,
        start: 0.0,
    };
    // at q3 = 0.2 and q3 = L - 1.1 (across the face), and the same shifted up by 7 cells
    let across = [[3.0, 4.0, 0.2], [3.6, 4.3, l - 1.1]];
    let run = |q: [Vec3; 2]| {
        let p = params(n, 0.05, shear, false);
        let cell = Cell::new([l; 3], 0.0);
        let x: Vec<Vec3> = q.iter().map(|v| cell.wrap(cell.to_physical(*v))).collect();
        let mut sim = Simulation::new(System::new(p, x, vec![wca_term(2)])).expect("valid");
        let mut seps = Vec::new();
        for _ in 0..240 {
            sim.step().expect("stable");
            seps.push(
                sim.cell()
                    .separation(sim.positions()[0], sim.positions()[1]),
            );
        }
        (seps, sim.observables().remaps)
    };
    let (a, remaps) = run(across);
    let (b, _) = run(across.map(|v| [v[0] + 5.0, v[1] + 2.0, v[2] + 7.0]));
    assert!(remaps >= 1, "no remap in the run");
    for (k, (ra, rb)) in a.iter().zip(&b).enumerate() {
        assert!(
            norm2(sub(*ra, *rb)).sqrt() < 1e-10,
            "step {k}: {ra:?} vs {rb:?}"
        );
    }
    // it was within the WCA range (1.91) at the start and was pushed apart
    assert!(norm2(a[0]).sqrt() < 1.91 && norm2(a[a.len() - 1]).sqrt() > norm2(a[0]).sqrt());
}
