//! One criterion benchmark per stage of a step, so a regression in any stage shows:
//! `cargo bench -p selm-core --bench stages` (add `-- NAME` to run one group).
//! Meshes are 36^3 and 72^3 (the sizes of the targets), single-threaded unless the
//! pool says otherwise (`RAYON_NUM_THREADS=1` for per-core figures).

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion, Throughput};
use rustfft::num_complex::Complex64;
use selm_core::coupling::Coupling;
use selm_core::hydro::QuasiSteady;
use selm_core::kernel::Peskin4;
use selm_core::mesh::Fft3;
use selm_core::noise::{Purpose, Streams};
use selm_core::stokes::{NoiseDraw, Stokes};
use selm_core::timers::StageTimers;
use selm_core::{Cell, Grid, Vec3};
use std::hint::black_box;

const SIZES: [usize; 2] = [36, 72];

fn positions(m: usize, l: f64) -> Vec<Vec3> {
    let s = Streams::new(5);
    (0..m)
        .map(|j| {
            let mut r = s.rng(Purpose::Validation, 0, j as u64);
            [r.uniform() * l, r.uniform() * l, r.uniform() * l]
        })
        .collect()
}

fn normals(c: &mut Criterion) {
    let mut g = c.benchmark_group("normals");
    let n = 1 << 16;
    g.throughput(Throughput::Elements(n));
    let s = Streams::new(1);
    g.bench_function("selm_ziggurat", |b| {
        b.iter(|| {
            let mut r = s.rng(Purpose::FluidNoise, 3, 7);
            let mut acc = 0.0;
            for _ in 0..n {
                acc += r.normal();
            }
            black_box(acc)
        })
    });
    let pairs = selm_core::noise::NormalPairs::new(s, Purpose::FluidNoise, 3, n);
    let mut out = vec![0.0; n as usize];
    g.bench_function("box_muller_lanes", |b| {
        b.iter(|| {
            pairs.fill(0, &mut out);
            black_box(out[7])
        })
    });
    // baseline: rand_distr's ziggurat through the generic Rng interface on SplitMix64
    g.bench_function("rand_distr_ziggurat", |b| {
        use rand_distr::{Distribution, StandardNormal};
        use rand_xoshiro::rand_core::SeedableRng;
        b.iter(|| {
            let mut r = rand_xoshiro::SplitMix64::seed_from_u64(7);
            let mut acc = 0.0;
            for _ in 0..n {
                let x: f64 = StandardNormal.sample(&mut r);
                acc += x;
            }
            black_box(acc)
        })
    });
    g.finish();
}

fn fft(c: &mut Criterion) {
    let mut g = c.benchmark_group("fft");
    for n in SIZES {
        let grid = Grid::new([n; 3], 1.0);
        let plan = Fft3::new(grid);
        let mut real: Vec<f64> = (0..grid.len()).map(|i| (i % 17) as f64).collect();
        let mut spec = vec![Complex64::new(0.0, 0.0); grid.spectrum_len()];
        // the r2c uses its input as scratch: a fresh copy each time (outside the timing),
        // or later iterations would transform garbage (denormals and NaNs run slower)
        g.bench_with_input(BenchmarkId::new("forward", n), &n, |b, _| {
            b.iter_batched_ref(
                || real.clone(),
                |r| plan.forward(r, &mut spec),
                BatchSize::LargeInput,
            )
        });
        plan.forward(&mut real.clone(), &mut spec);
        g.bench_with_input(BenchmarkId::new("inverse", n), &n, |b, _| {
            b.iter_batched_ref(
                || spec.clone(),
                |s| plan.inverse(s, &mut real),
                BatchSize::LargeInput,
            )
        });
    }
    g.finish();
}

fn solve(c: &mut Criterion) {
    let mut g = c.benchmark_group("solve");
    for n in SIZES {
        let grid = Grid::new([n; 3], 11.25);
        let mut stokes = Stokes::new(grid, 1e-3);
        let init: [Vec<Complex64>; 3] = std::array::from_fn(|j| {
            (0..grid.spectrum_len())
                .map(|i| Complex64::new(((i + j) % 13) as f64, (i % 7) as f64))
                .collect()
        });
        let mut spec = init.clone();
        g.throughput(Throughput::Elements(grid.spectrum_len() as u64));
        let noise = |step| {
            Some(NoiseDraw {
                streams: Streams::new(9),
                step,
                amplitude: 1.0,
                also: None,
            })
        };
        g.bench_with_input(BenchmarkId::new("forces_only", n), &n, |b, _| {
            b.iter(|| stokes.solve_fused(&mut spec, 0.0, 1.0, true, None))
        });
        g.bench_with_input(BenchmarkId::new("noise_only", n), &n, |b, _| {
            b.iter(|| stokes.solve_fused(&mut spec, 0.0, 1.0, false, noise(1)))
        });
        g.bench_with_input(BenchmarkId::new("forces_noise", n), &n, |b, _| {
            b.iter(|| stokes.solve_fused(&mut spec, 0.0, 1.0, true, noise(1)))
        });
        // the lanes alone, on columns already contiguous along k3 (no gather or scatter)
        let plane = grid.n1_half() * n;
        let mut cols: [Vec<Complex64>; 3] = init.clone();
        for (name, forced, noisy) in [
            ("lanes_forces", true, false),
            ("lanes_noise", false, true),
            ("lanes_both", true, true),
        ] {
            let pass = stokes.pass(0.1, 1.0, forced, if noisy { noise(1) } else { None });
            g.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
                b.iter(|| {
                    let [x, y, z] = &mut cols;
                    stokes.solve_columns(&pass, 0, plane, [x, y, z]);
                })
            });
        }
        // a strain that changes every call: the per-mode factors are computed inline
        let mut s = 0.0;
        g.bench_with_input(BenchmarkId::new("forces_noise_sheared", n), &n, |b, _| {
            b.iter(|| {
                s = (s + 1e-3) % 0.5;
                stokes.solve_fused(&mut spec, s, 1.0, true, noise(1))
            })
        });
    }
    g.finish();
}

fn coupling(c: &mut Criterion) {
    let mut g = c.benchmark_group("coupling");
    let n = 64;
    let grid = Grid::new([n; 3], 1.0);
    let cell = Cell::new([n as f64; 3], 0.0);
    for m in [1_000usize, 100_000] {
        let x = positions(m, n as f64);
        let f: Vec<Vec3> = x.iter().map(|p| [p[1], p[2], p[0]]).collect();
        let mut cp = Coupling::<Peskin4, 4>::new(grid);
        let mut field: [Vec<f64>; 3] = std::array::from_fn(|_| vec![0.0; grid.len()]);
        let mut out = vec![[0.0; 3]; m];
        g.throughput(Throughput::Elements(m as u64));
        g.bench_with_input(BenchmarkId::new("stencils", m), &m, |b, _| {
            b.iter(|| cp.update(&x, &cell))
        });
        cp.update(&x, &cell);
        g.bench_with_input(BenchmarkId::new("spread", m), &m, |b, _| {
            b.iter(|| cp.spread(&f, &mut field))
        });
        g.bench_with_input(BenchmarkId::new("interpolate", m), &m, |b, _| {
            b.iter(|| cp.interpolate(&field, &mut out))
        });
    }
    g.finish();
}

/// Regime II solves with forces at 36^3 / 100 particles with the rows indexed (each force
/// row spread just before its r2c, only the reached rows made back and interpolated)
/// against whole fields (spread, transform, transform back, interpolate): the same bits.
fn rows(c: &mut Criterion) {
    let mut g = c.benchmark_group("rows");
    let n = 36;
    let grid = Grid::new([n; 3], 1.0);
    let cell = Cell::new([n as f64; 3], 0.0);
    let m = 100;
    let x = positions(m, n as f64);
    let f: Vec<Vec3> = x.iter().map(|p| [p[1], p[2], p[0]]).collect();
    let mut out = vec![[0.0; 3]; m];
    let mut t = StageTimers::default();
    for (name, rows) in [("solve_rows", true), ("solve_fields", false)] {
        let mut qs = QuasiSteady::<Peskin4, 4>::new(grid, 1.0);
        qs.set_row_index(rows);
        g.bench_function(name, |b| {
            b.iter(|| qs.solve(&x, &cell, Some(&f), 1.0, None, &mut out, &mut t))
        });
    }
    g.finish();
}

/// The Green-Kubo correlator: one sample of the six stress channels into the standard
/// multiple-tau correlator (p = 16, m = 2, 20 levels), after 10^6 samples (every level busy).
fn correlator(c: &mut Criterion) {
    use selm_core::correlator::Correlator;
    let mut g = c.benchmark_group("correlator");
    g.throughput(Throughput::Elements(1));
    let mut k = Correlator::standard(6);
    let mut x = 0.1f64;
    for _ in 0..1_000_000 {
        x = (x * 3.7).fract();
        k.add(&[x, -x, 0.5 * x, x, 2.0 * x, -x]);
    }
    g.bench_function("standard_6_channels", |b| {
        b.iter(|| {
            x = (x * 3.7).fract();
            k.add(black_box(&[x, -x, 0.5 * x, x, 2.0 * x, -x]));
        })
    });
    black_box(k.samples());
    g.finish();
}

criterion_group! {
    name = stages;
    config = Criterion::default().sample_size(20).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = normals, fft, solve, coupling, rows, correlator
}
criterion_main!(stages);
