use super::neighbours::{brute_force_pairs, near_separation};
use super::*;
use crate::forces::check_gradient;
use crate::noise::Draws;

/// Positions in the cell, a fifth of them within 0.3 of a face (or on it).
fn configuration(cell: &Cell, seed: u64, n: usize) -> Vec<Vec3> {
    let mut d = Draws::from_key(seed);
    let l = cell.lengths;
    (0..n)
        .map(|i| {
            let mut q: Vec3 = std::array::from_fn(|a| d.uniform() * l[a]);
            match i % 10 {
                0 => q[2] = 0.3 * d.uniform(),
                1 => q[2] = l[2] - 0.3 * d.uniform(),
                2 => q[0] = 0.0,
                3 => q[2] = 0.0,
                _ => {}
            }
            cell.wrap(cell.to_physical(q))
        })
        .collect()
}

fn listed_pairs(list: &NeighbourList, n: usize) -> Vec<[usize; 2]> {
    let mut out = Vec::new();
    for i in 0..n {
        for &j in list.of(i) {
            let j = j as usize;
            assert!(
                list.of(j).contains(&(i as u32)),
                "the list is not symmetric"
            );
            if i < j {
                out.push([i, j]);
            }
        }
    }
    out
}

#[test]
fn the_cell_list_finds_the_pairs_of_a_brute_force_search_over_images() {
    // 1000 configurations, frame strains across [-1/2, 1/2] (the ends included), cells
    // from 3 to 7 bins per axis, particles on and next to the faces; each list built
    // afresh against the nearest image among 5^3 lattice vectors
    let mut d = Draws::from_key(7);
    let excluded = Exclusions::new(60, &[[0, 1], [5, 9], [10, 11]]);
    for k in 0..1000 {
        let strain = match k % 50 {
            0 => 0.5,
            1 => -0.5,
            _ => d.uniform() - 0.5,
        };
        let lengths = [
            9.0 + 12.0 * d.uniform(),
            8.0 + 10.0 * d.uniform(),
            8.0 + 12.0 * d.uniform(),
        ];
        let cell = Cell::new(lengths, strain);
        let cutoff = 0.6 * NeighbourList::max_reach(lengths) * d.uniform().max(0.3);
        let skin = (NeighbourList::max_reach(lengths) - cutoff) * d.uniform();
        let pos = configuration(&cell, 100 + k, 60);
        let mut list = NeighbourList::new(cutoff, skin);
        assert!(list.update(&pos, &cell, &excluded));
        let got = listed_pairs(&list, pos.len());
        let want = brute_force_pairs(&pos, &cell, cutoff + skin, &excluded);
        assert_eq!(
            got, want,
            "configuration {k}: strain {strain}, cell {lengths:?}"
        );
    }
}

#[test]
fn the_list_of_many_blocks_is_the_brute_force_one_and_a_rebuild_reuses_its_buffers() {
    // 1300 particles (the build's blocks of 128: ten full, one partial), then 700, then
    // 1300 again, each against the brute-force search; rebuilt at the same positions the
    // list keeps its buffers where they were (the step loop allocates nothing)
    let cell = Cell::new([40.0, 36.0, 38.0], 0.37);
    let excluded = Exclusions::new(1300, &[[0, 1], [511, 512], [1023, 1299]]);
    let (cutoff, skin) = (3.0, 0.8);
    let mut list = NeighbourList::new(cutoff, skin);
    for (k, n) in [1300, 700, 1300].into_iter().enumerate() {
        let pos = configuration(&cell, 40 + k as u64, n);
        assert!(list.update(&pos, &cell, &excluded));
        let want = brute_force_pairs(&pos, &cell, cutoff + skin, &excluded);
        assert!(want.len() > n, "{} pairs: too few to test", want.len());
        assert_eq!(listed_pairs(&list, n), want, "{n} particles");
    }
    let pos = configuration(&cell, 42, 1300);
    let before = list.buffers();
    list.invalidate();
    assert!(list.update(&pos, &cell, &excluded));
    assert_eq!(list.buffers(), before);
}

#[test]
fn the_list_stays_valid_under_motion_shear_and_remaps_and_rebuilds_rarely() {
    // particles diffusing a little each step while the frame strain grows through +1/2,
    // where the frame remaps to -1/2 (positions rewrapped): at every step each pair within
    // the cutoff is listed; the list is rebuilt only when the skin is used up
    let lengths = [20.0, 18.0, 16.0];
    let (cutoff, skin) = (3.0, 1.0);
    let mut d = Draws::from_key(3);
    let mut cell = Cell::new(lengths, 0.2);
    let mut pos = configuration(&cell, 5, 150);
    let excluded = Exclusions::default();
    let mut list = NeighbourList::new(cutoff, skin);
    let steps = 400;
    let mut remaps = 0;
    for _ in 0..steps {
        list.update(&pos, &cell, &excluded);
        let listed = listed_pairs(&list, pos.len());
        for p in brute_force_pairs(&pos, &cell, cutoff, &excluded) {
            assert!(
                listed.binary_search(&p).is_ok(),
                "{p:?} within r_c is not listed"
            );
        }
        // move: small displacements relative to the flow, and the strain by 0.004
        let mut strain = cell.strain + 0.004;
        if strain > 0.5 {
            strain -= 1.0;
            remaps += 1;
        }
        // positions advected with the flow (q fixed in the continuing frame), plus the
        // displacement; a remap re-expresses them in the frame one strain unit back
        let old = cell;
        let continuing = Cell::new(lengths, old.strain + 0.004);
        cell = Cell::new(lengths, strain);
        for x in pos.iter_mut() {
            let mut q = old.to_frame(*x);
            for qk in q.iter_mut() {
                *qk += 0.02 * d.normal();
            }
            *x = cell.wrap(continuing.to_physical(q));
        }
    }
    assert!(remaps >= 1);
    let rebuilds = list.rebuilds();
    assert!(
        rebuilds > 3 && rebuilds < steps as u64 / 4,
        "{rebuilds} rebuilds in {steps} steps"
    );
}

#[test]
fn near_separation_is_the_nearest_image_within_the_reach() {
    let mut d = Draws::from_key(11);
    for k in 0..2000 {
        let s = d.uniform() - 0.5;
        let cell = Cell::new([12.0, 10.0, 11.0], s);
        let a = cell.wrap([d.uniform() * 30.0, d.uniform() * 30.0, d.uniform() * 30.0]);
        let b = cell.wrap([d.uniform() * 30.0, d.uniform() * 30.0, d.uniform() * 30.0]);
        let near = near_separation(&cell, a, b);
        let exact = cell.separation(a, b);
        if dot(exact, exact).sqrt() < NeighbourList::max_reach(cell.lengths) {
            for c in 0..3 {
                assert!(
                    (near[c] - exact[c]).abs() < 1e-12,
                    "{k}: {near:?} vs {exact:?}"
                );
            }
        }
    }
}

fn potentials_test<P: PairPotential + 'static>(p: P, r_min: f64) {
    // continuity at the cutoff and the force against differences of the energy
    let rc = p.cutoff();
    let (e_in, _) = p.eval((rc * (1.0 - 1e-9)).powi(2));
    assert!(
        e_in.abs() < 1e-6 * p.eval(r_min * r_min).0.abs().max(1.0),
        "{}: phi(r_c-) = {e_in}",
        std::any::type_name::<P>()
    );
    // -dphi/dr by central differences at a few separations
    for t in [0.0, 0.3, 0.6, 0.9] {
        let r = r_min + t * (rc - r_min);
        let h = 1e-6 * r;
        let fd = (p.eval((r + h) * (r + h)).0 - p.eval((r - h) * (r - h)).0) / (2.0 * h);
        let (_, d) = p.eval(r * r);
        assert!(
            (fd - d * r).abs() < 1e-5 * (d * r).abs().max(1e-3),
            "{} at {r}: {fd} vs {}",
            std::any::type_name::<P>(),
            d * r
        );
    }
    // the term on a configuration with pairs across the sheared face (frame strain 0.37)
    let cell = Cell::new([16.0, 13.0, 14.0], 0.37);
    let n = 40;
    let mut pos = configuration(&cell, 21, n);
    // push apart pairs closer than r_min (the potentials are steep there)
    let mut d = Draws::from_key(2);
    for i in 0..n {
        while (0..i).any(|j| {
            let r = cell.separation(pos[j], pos[i]);
            dot(r, r) < r_min * r_min
        }) {
            pos[i] = cell.wrap([d.uniform() * 16.0, d.uniform() * 13.0, d.uniform() * 14.0]);
        }
    }
    // one pair straddling the face x3 = 0 (q3 = 0.1 and L3 - 0.2), within the cutoff
    pos[0] = cell.wrap(cell.to_physical([5.0, 6.0, 0.1]));
    // at |r| halfway between r_min and r_c: q separation (dq1, 0, -0.3), x = phi(dq)
    let target = 0.5 * (r_min + rc);
    let dq1 = -0.37 * -0.3 + (target * target - 0.09).sqrt();
    pos[1] = cell.wrap(cell.to_physical([5.0 + dq1, 6.0, 14.0 - 0.2]));
    let r01 = cell.separation(pos[0], pos[1]);
    assert!(
        dot(r01, r01).sqrt() < rc && dot(r01, r01).sqrt() > r_min,
        "{r01:?}"
    );
    let mut table = PairTable::new(1);
    table.set(0, 0, p);
    let term = Pairs::new("pairs", table, vec![0; n], Exclusions::default(), 0.5);
    check_gradient(&term, &pos, &cell, 1e-6, 1e-5);
    let mut f = vec![[0.0; 3]; n];
    term.accumulate(&pos, &cell, &mut f).unwrap();
    assert!(
        f[0].iter().any(|x| *x != 0.0),
        "the pair across the face exerts no force"
    );
}

#[test]
fn every_pair_potential_is_the_gradient_of_its_energy_and_continuous() {
    // every registered potential, at its own example: a new one is tested by registering it
    struct Gradient(Vec<&'static str>);
    impl VisitPotential for Gradient {
        fn visit<P: PairParams>(&mut self, name: &'static str) {
            let (p, r_min) = P::EXAMPLE;
            p.check(name)
                .unwrap_or_else(|e| panic!("{name}'s example: {e}"));
            assert!(r_min > 0.0 && r_min < p.cutoff(), "{name}: r_min {r_min}");
            potentials_test(p.clone(), r_min);
            // a species mixed with itself is itself, by either rule (where the potential mixes)
            for rule in [Mixing::LorentzBerthelot, Mixing::Geometric] {
                if let Ok(m) = P::mix(&p, &p, rule, name) {
                    assert_eq!(m, p, "{name} mixed with itself by {rule:?}");
                }
            }
            self.0.push(name);
        }
    }
    let mut seen = Gradient(Vec::new());
    visit_potentials(&mut seen);
    assert_eq!(&seen.0[..], PairType::NAMES);
    // the force is continuous too where the potential says so (WCA, soft: zero at r_c)
    let w = Wca {
        epsilon: 2.0,
        sigma: 2.0,
    };
    let rc = w.cutoff();
    assert!(w.eval((rc * (1.0 - 1e-12)).powi(2)).1.abs() < 1e-9);
    let s = SoftRepulsion {
        stiffness: 5.0,
        diameter: 3.0,
    };
    assert!(s.eval((3.0f64 * (1.0 - 1e-12)).powi(2)).1.abs() < 1e-9);
}

#[test]
fn species_exclusions_and_thread_counts() {
    // species 0 and 1 interact with other parameters than 0 and 0; 1 and 1 not at all;
    // excluded pairs exert nothing; the forces are the same bits on 1 and 3 threads
    let cell = Cell::new([15.0, 15.0, 15.0], -0.21);
    let n = 200;
    let pos = configuration(&cell, 9, n);
    let mut table = PairTable::new(2);
    table.set(
        0,
        0,
        SoftRepulsion {
            stiffness: 1.0,
            diameter: 2.0,
        },
    );
    table.set(
        0,
        1,
        SoftRepulsion {
            stiffness: 3.0,
            diameter: 2.5,
        },
    );
    let species: Vec<u16> = (0..n).map(|i| (i % 2) as u16).collect();
    let bonded: Vec<[usize; 2]> = (0..n / 2).map(|k| [2 * k, 2 * k + 1]).collect();
    let term = Pairs::new(
        "soft",
        table.clone(),
        species.clone(),
        Exclusions::new(n, &bonded),
        0.4,
    );
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut f = vec![[0.0; 3]; n];
            let e = term.accumulate(&pos, &cell, &mut f).unwrap();
            (f, e)
        })
    };
    let (f1, e1) = run(1);
    let (f3, e3) = run(3);
    assert_eq!(f1, f3);
    assert_eq!(e1.to_bits(), e3.to_bits());
    // the same sum written pair by pair
    let mut f = vec![[0.0; 3]; n];
    let mut e = 0.0;
    for i in 0..n {
        for j in i + 1..n {
            if bonded.contains(&[i.min(j), i.max(j)]) && j == i + 1 && i % 2 == 0 {
                continue;
            }
            let Some(p) = table.get(species[i] as usize, species[j] as usize) else {
                continue;
            };
            let r = cell.separation(pos[i], pos[j]);
            let r2 = dot(r, r);
            if r2 < p.cutoff() * p.cutoff() {
                let (phi, d) = p.eval(r2);
                e += phi;
                for k in 0..3 {
                    f[i][k] += d * r[k];
                    f[j][k] -= d * r[k];
                }
            }
        }
    }
    assert!((e - e1).abs() < 1e-12 * e.abs());
    for i in 0..n {
        for k in 0..3 {
            assert!((f[i][k] - f1[i][k]).abs() < 1e-12 * (1.0 + f[i][k].abs()));
        }
    }
    assert!(e > 0.0);
}

#[test]
fn parameters_out_of_range_are_refused_naming_the_key() {
    let refused = |r: Result<(), crate::error::KeyError>, key: &str| {
        let e = r.expect_err(key).to_string();
        assert!(e.contains(&format!("p.{key}")), "{key}: {e}");
    };
    refused(
        Wca {
            epsilon: -1.0,
            sigma: 1.0,
        }
        .check("p"),
        "epsilon",
    );
    let lj = LennardJones {
        epsilon: 1.0,
        sigma: 1.0,
        cutoff: f64::NAN,
    };
    refused(lj.check("p"), "cutoff");
    refused(
        SoftRepulsion {
            stiffness: 1.0,
            diameter: 0.0,
        }
        .check("p"),
        "diameter",
    );
    let y = |strength, debye_length| Yukawa {
        strength,
        debye_length,
        cutoff: 3.0,
    };
    refused(y(0.0, 1.0).check("p"), "strength");
    refused(y(f64::INFINITY, 1.0).check("p"), "strength");
    refused(y(1.0, -1.0).check("p"), "debye_length");
    // a negative strength is an attraction (unlike charges)
    y(-2.0, 1.0).check("p").unwrap();
}
