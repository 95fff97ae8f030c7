//! Free particles sample the uniform (Gibbs-Boltzmann) distribution over the sub-cell
//! positions only with the thermal drift: without it they over-sample the positions where
//! the self mobility is low (PHYSICS-NOTES sec. 4).
//!
//! Statistics: the fractional position u_a = q_a/dx - floor(q_a/dx) of every particle on
//! every axis, every step. For a density 1 + e cos(2 pi u) the moment c1 = <cos 2 pi u>
//! is e/2 (0 when uniform); the 3-D moment c3 = <cos 2 pi u1 cos 2 pi u2 cos 2 pi u3>
//! measures the cube's own pattern (nodes against centres and edges). The samples are
//! correlated in time (at an rms step of r dx per axis cos 2 pi u decorrelates by
//! exp(-(2 pi r)^2 / 2) a step: 0.64 at r = 0.15, an integrated correlation time of about
//! 4.6 steps; 0.82 at r = 0.1, about 10 steps) and between particles (hydrodynamics): the
//! standard errors come from batch means over `BATCHES` consecutive blocks of steps, each
//! far longer than the correlation time. Sizing: Var(cos 2 pi u) = 1/2, so n independent
//! samples give se(c1) = 1/sqrt(2 n) (over the three axes, 3n samples); 2048 particles
//! (one per two nodes) for 12 000 steps at r = 0.15 (24 000 at r = 0.1) give
//! se(c1) ~ 2e-4 against the bias without drift of |c1| ~ 1.2-1.5e-3, resolved at 6-8 s.e.
//!
//! Measured (seed 31, Quick): peskin4 without drift c1 = -1.18e-3 +- 0.19e-3 (over-sampling
//! the cell centres), with it -0.03e-4 +- 1.7e-4, midpoint -1.9e-4 +- 1.8e-4; peskin3
//! without drift +1.52e-3 +- 0.19e-3 (the other way: over-sampling the nodes; c3 is not
//! resolved at this step, -0.8e-4 +- 1.3e-4, but is at 0.15 dx, -3.9e-4 +- 1.6e-4), with it
//! +1.0e-4 +- 2.0e-4. The step must be small: at r = 0.2 peskin4's bias without drift
//! measures half as large (-7.7e-4) and peskin3's is not removed by the drift (+7.1e-4 with,
//! +7.9e-4 without, 512 particles), and at r = 0.15 with 2048 particles peskin3 keeps
//! +8.1e-4 +- 2.0e-4 with the drift: the scheme's own O(dt) error in the sampled density is
//! then of the size of the drift's effect (peskin3's mobility varies 3x more over a cell).

use super::{random_positions, unit_fluid, Check, Size};
use crate::geom::Cell;
use crate::integrate::{Drift, SchemeKind};
use crate::kernel::KernelKind;
use crate::mesh::Grid;
use crate::noise::Streams;
use crate::sim::Simulation;
use crate::system::System;
use crate::system::{Guards, SimulationParams};
use std::f64::consts::PI;

const BATCHES: usize = 32;

/// c1 and c3 with their standard errors from a run of free particles.
#[derive(Clone, Copy, Debug)]
pub struct SubCellMoments {
    pub c1: f64,
    pub se1: f64,
    pub c3: f64,
    pub se3: f64,
    pub samples: u64,
}

/// Runs `particles` free particles for `steps` steps on a 16^3 mesh (dx = mu = k_B T = 1)
/// with an rms step of `rms` dx per axis, and measures the sub-cell moments.
#[allow(clippy::too_many_arguments)]
pub fn sub_cell_moments(
    kernel: KernelKind,
    scheme: SchemeKind,
    drift: Drift,
    particles: usize,
    steps: u64,
    rms: f64,
    seed: u64,
) -> SubCellMoments {
    let grid = Grid::new([16, 16, 16], 1.0);
    let mobility = crate::hydro::mobility::cell_averaged_self_mobility(kernel, 16, 2) / (6.0 * PI);
    let dt = rms * rms / (2.0 * mobility);
    let params = SimulationParams {
        kernel,
        scheme,
        drift,
        guards: Guards::for_kernel(kernel),
        ..SimulationParams::new(grid, unit_fluid(1.0), dt, seed)
    };
    let cell = Cell::new(grid.lengths(), 0.0);
    let x = random_positions(particles, &cell, &Streams::new(seed), 0);
    let mut sim = Simulation::new(System::new(params, x, Vec::new())).expect("valid parameters");
    for _ in 0..200 {
        sim.step().expect("free particles are stable");
    }
    let per_batch = (steps / BATCHES as u64).max(1);
    let mut b1 = [0.0; BATCHES];
    let mut b3 = [0.0; BATCHES];
    for (m1, m3) in b1.iter_mut().zip(b3.iter_mut()) {
        for _ in 0..per_batch {
            sim.step().expect("free particles are stable");
            for q in sim.positions() {
                let c = [0, 1, 2].map(|a| (2.0 * PI * q[a]).cos());
                *m1 += c[0] + c[1] + c[2];
                *m3 += c[0] * c[1] * c[2];
            }
        }
        *m1 /= (3 * particles) as f64 * per_batch as f64;
        *m3 /= particles as f64 * per_batch as f64;
    }
    let stats = |b: &[f64]| {
        let n = b.len() as f64;
        let mean = b.iter().sum::<f64>() / n;
        let var = b.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
        (mean, (var / n).sqrt())
    };
    let (c1, se1) = stats(&b1);
    let (c3, se3) = stats(&b3);
    SubCellMoments {
        c1,
        se1,
        c3,
        se3,
        samples: per_batch * BATCHES as u64 * particles as u64,
    }
}

/// Free particles with and without the drift: the bias is resolved without it (c1 at
/// least 5 s.e. from 0 for peskin4 and peskin3) and gone with it (c1 and c3 within 4 s.e. of
/// 0, for Euler-Maruyama and the midpoint scheme).
pub fn sub_cell_histogram(size: Size) -> Vec<Check> {
    let (particles, scale) = match size {
        Size::Quick => (2048, 1u64),
        Size::Full => (2048, 4u64),
    };
    let mut out = Vec::new();
    // peskin3 at a smaller step: at 0.15 dx rms and this density its O(dt) error is of the
    // size of the drift's effect (c1 = +8.1e-4 +- 2.0e-4 with the drift), at 0.1 dx it is
    // not (+1.0e-4 +- 2.0e-4); the smaller step decorrelates slower, so it runs longer
    let runs = [
        (
            KernelKind::Peskin4,
            SchemeKind::EulerMaruyama,
            Drift::None,
            0.15,
            12_000,
        ),
        (
            KernelKind::Peskin4,
            SchemeKind::EulerMaruyama,
            Drift::Rfd,
            0.15,
            12_000,
        ),
        (
            KernelKind::Peskin4,
            SchemeKind::Midpoint,
            Drift::Rfd,
            0.15,
            12_000,
        ),
        (
            KernelKind::Peskin3,
            SchemeKind::EulerMaruyama,
            Drift::None,
            0.1,
            24_000,
        ),
        (
            KernelKind::Peskin3,
            SchemeKind::EulerMaruyama,
            Drift::Rfd,
            0.1,
            24_000,
        ),
    ];
    for (kernel, scheme, drift, rms, steps) in runs {
        let m = sub_cell_moments(kernel, scheme, drift, particles, scale * steps, rms, 31);
        let name = format!(
            "sub-cell <cos 2 pi u> {} {} drift={} step {rms} dx",
            kernel.name(),
            scheme.name(),
            drift.name()
        );
        let detail = format!(
            "c1 = {:.3e} +- {:.1e}, c3 = {:.3e} +- {:.1e} ({} particle-steps, batch means)",
            m.c1, m.se1, m.c3, m.se3, m.samples
        );
        match drift {
            Drift::None => out.push(Check::at_least(
                &format!("{name}: bias in s.e."),
                m.c1.abs() / m.se1,
                5.0,
                detail,
            )),
            Drift::Rfd => {
                out.push(Check::below(&name, m.c1, 4.0 * m.se1, detail.clone()));
                out.push(Check::below(
                    &format!("sub-cell 3-D moment {} {}", kernel.name(), scheme.name()),
                    m.c3,
                    4.0 * m.se3,
                    detail,
                ));
            }
        }
    }
    out
}
