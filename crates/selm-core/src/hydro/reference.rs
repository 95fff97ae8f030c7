//! Reference hydrodynamics with mobilities known in closed form: the seam
//! [`Hydrodynamics`] implemented without a mesh, so that each time-stepping scheme can be
//! held to exact answers (its discrete stationary distribution) independently of the
//! method's own mobility.
//!
//! [`ModalMobility`] keeps the structure H = J L^-1 S of the method (interpolation J, a
//! positive diagonal "solve" L^-1, spreading S = J^T), on a field that each particle owns
//! alone: K modes with weights lambda_k and shapes psi_k(x3), one coefficient per mode and
//! axis. A particle at x is displaced by d_a = sum_k psi_k(x3) c_ka, where
//!
//!   c_ka = lambda_k psi_k(x3) F_a dt + (its sources, spread the same way) + w_ka,
//!
//! w_ka normal with variance 2 k_B T dt lambda_k: H_ij = delta_ij m(x3) I with
//! m(x3) = sum_k lambda_k psi_k(x3)^2, and the noise has covariance 2 k_B T dt H exactly.
//! Because the field stays attached to its modes, interpolating the last solve at another
//! position ([`Hydrodynamics::interpolate_last`]) is J(X*) U as on the mesh, so the
//! schemes' drift construction (the correlation of J(X*) with the noise, the spread random
//! finite difference) works on it as on the mesh. The thermal drift is
//! k_B T dm/dx3 e3 (Ito).
//!
//! - [`ModalMobility::free_draining`]: one constant mode, m = m0: free-draining Brownian
//!   dynamics (no hydrodynamic interactions), whose Ornstein-Uhlenbeck statistics each
//!   linear scheme reproduces in closed form;
//! - [`ModalMobility::varying`]: m(x3) = m0 + m1 cos^2(2 pi x3 / L3), whose free particles
//!   are uniform (Boltzmann) only with the drift; without it the Ito dynamics samples
//!   density proportional to 1/m.
//! - [`ModalMobility::pairs`]: besides its own constant mode, each pair of particles
//!   (2i, 2i + 1) shares a field of modes 1, cos and sin(2 pi x3 / L3): H_ab =
//!   m0 delta_ab + lambda (1 + cos(2 pi (x3_a - x3_b) / L3)) (a, b of one pair), a mobility
//!   that couples the two and depends on their separation, as the mesh's does at short
//!   range. The self mobility is constant, so its thermal drift is all pair part,
//!   k_B T d H_ab / d x3_b; free pairs are uniform in their separation only with it
//!   (without, they gather where their relative mobility 2 m0 + 2 lambda (1 - cos) is low).
//!
//! The shapes depend on x3 alone, which stays periodic in a sheared frame (a Lees-Edwards
//! image moves x1), so the references hold under shear. The sources of a solve (the random
//! finite difference) are spread into the field of the particle that owns them: source j
//! belongs to particle j / 2 ([`crate::integrate::RandomFiniteDifference::sources`]'s
//! layout).

use super::{Hydrodynamics, Solve, StepNoise};
use crate::error::SimError;
use crate::geom::{Cell, Vec3};
use crate::mesh::Grid;
use crate::noise::{Draws, Purpose};
use crate::shear::ShearFrame;
use crate::timers::StageTimers;
use std::f64::consts::PI;

/// The shape of one mode as a function of the gradient coordinate x3.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// psi = 1.
    Constant,
    /// psi = cos(2 pi waves x3 / L3).
    Cosine { waves: f64 },
    /// psi = sin(2 pi waves x3 / L3).
    Sine { waves: f64 },
}

impl Shape {
    fn value(self, x3: f64, l3: f64) -> f64 {
        match self {
            Shape::Constant => 1.0,
            Shape::Cosine { waves } => (2.0 * PI * waves * x3 / l3).cos(),
            Shape::Sine { waves } => (2.0 * PI * waves * x3 / l3).sin(),
        }
    }
}

/// Items of the noise streams of the shared fields: after every particle's.
const SHARED_ITEMS: u64 = 1 << 40;

/// Particles that each own a field of a few modes, and groups of them that share one
/// (module docs).
#[derive(Debug)]
pub struct ModalMobility {
    grid: Grid,
    /// Each particle's own modes (lambda_k, psi_k).
    modes: Vec<(f64, Shape)>,
    /// The modes each group of `group` consecutive particles shares (none: no coupling).
    shared: Vec<(f64, Shape)>,
    group: usize,
    /// The last solve's coefficients, particle-major: c[i K + k][axis].
    coefficients: Vec<Vec3>,
    /// The shared fields' coefficients, group-major.
    shared_coefficients: Vec<Vec3>,
    /// No mesh field: what [`Hydrodynamics::displacement_field`] returns.
    no_field: [Vec<f64>; 3],
}

impl ModalMobility {
    /// Particles in a cell of `grid`'s lengths (its spacing sets the random finite
    /// difference's scale) with the modes (lambda_k, psi_k), each its own.
    pub fn new(grid: Grid, modes: Vec<(f64, Shape)>) -> Self {
        ModalMobility {
            grid,
            modes,
            shared: Vec::new(),
            group: 1,
            coefficients: Vec::new(),
            shared_coefficients: Vec::new(),
            no_field: [Vec::new(), Vec::new(), Vec::new()],
        }
    }

    /// Each particle's own constant mode m0, and a field of modes 1, cos and sin
    /// (2 pi x3 / L3) of weight `lambda` shared by each pair (2i, 2i + 1).
    pub fn pairs(grid: Grid, m0: f64, lambda: f64) -> Self {
        ModalMobility {
            shared: vec![
                (lambda, Shape::Constant),
                (lambda, Shape::Cosine { waves: 1.0 }),
                (lambda, Shape::Sine { waves: 1.0 }),
            ],
            group: 2,
            ..Self::free_draining(grid, m0)
        }
    }

    /// A constant mobility `m0` for every particle, no interactions between them.
    pub fn free_draining(grid: Grid, m0: f64) -> Self {
        Self::new(grid, vec![(m0, Shape::Constant)])
    }

    /// m(x3) = m0 + m1 cos^2(2 pi x3 / L3).
    pub fn varying(grid: Grid, m0: f64, m1: f64) -> Self {
        Self::new(
            grid,
            vec![(m0, Shape::Constant), (m1, Shape::Cosine { waves: 1.0 })],
        )
    }

    /// Adds the noise of `noise` for the field of stream item `item` with the modes
    /// `modes` (one draw, or two summed, each of its share of the solve's covariance) into
    /// its coefficients `c`.
    fn add_noise(noise: StepNoise, dt: f64, item: u64, modes: &[(f64, Shape)], c: &mut [Vec3]) {
        let keys = [Some(noise.step), noise.also];
        let each = noise.share * dt;
        for key in keys.into_iter().flatten() {
            let mut r: Draws = noise.streams.rng(Purpose::FluidNoise, key, item);
            for (ck, &(lam, _)) in c.iter_mut().zip(modes) {
                let b = (2.0 * noise.kt * each * lam).sqrt();
                for v in ck.iter_mut() {
                    *v += b * r.normal();
                }
            }
        }
    }

    /// d_a = sum_k psi_k(x3) c_ka over the modes `modes` of a field.
    fn interpolate(&self, x: Vec3, modes: &[(f64, Shape)], c: &[Vec3], d: &mut Vec3) {
        let l3 = self.grid.lengths()[2];
        for (ck, &(_, s)) in c.iter().zip(modes) {
            let p = s.value(x[2], l3);
            for a in 0..3 {
                d[a] += p * ck[a];
            }
        }
    }

    /// c_ka += lambda_k psi_k(x3) f_a dt over the modes `modes` of a field.
    fn spread(&self, x: Vec3, f: Vec3, dt: f64, modes: &[(f64, Shape)], c: &mut [Vec3]) {
        let l3 = self.grid.lengths()[2];
        for (ck, &(lam, s)) in c.iter_mut().zip(modes) {
            let w = lam * s.value(x[2], l3) * dt;
            for a in 0..3 {
                ck[a] += w * f[a];
            }
        }
    }

    /// The displacement of a particle `i` at `x` from the last solve's fields.
    fn displacement(&self, i: usize, x: Vec3) -> Vec3 {
        let (k, ks) = (self.modes.len(), self.shared.len());
        let mut d = [0.0; 3];
        self.interpolate(
            x,
            &self.modes,
            &self.coefficients[i * k..(i + 1) * k],
            &mut d,
        );
        let g = i / self.group;
        let shared = &self.shared_coefficients[g * ks..(g + 1) * ks];
        self.interpolate(x, &self.shared, shared, &mut d);
        d
    }
}

impl Hydrodynamics for ModalMobility {
    fn grid(&self) -> Grid {
        self.grid
    }

    fn solve(&mut self, solve: Solve<'_>, out: &mut [Vec3], _timers: &mut StageTimers) {
        let (k, ks) = (self.modes.len(), self.shared.len());
        let m = solve.positions.len();
        let groups = m.div_ceil(self.group);
        let mut c = std::mem::take(&mut self.coefficients);
        let mut cs = std::mem::take(&mut self.shared_coefficients);
        c.clear();
        c.resize(m * k, [0.0; 3]);
        cs.clear();
        cs.resize(groups * ks, [0.0; 3]);
        if let Some(s) = solve.sources {
            assert_eq!(
                s.positions.len(),
                2 * m,
                "the sources are a pair per particle"
            );
        }
        for (i, x) in solve.positions.iter().enumerate() {
            let g = i / self.group;
            // a particle's forces and its sources, spread into its own and its group's field
            let mut spread = |y: Vec3, f: Vec3| {
                self.spread(y, f, solve.dt, &self.modes, &mut c[i * k..(i + 1) * k]);
                self.spread(y, f, solve.dt, &self.shared, &mut cs[g * ks..(g + 1) * ks]);
            };
            if let Some(f) = solve.forces {
                spread(*x, f[i]);
            }
            if let Some(s) = solve.sources {
                for j in [2 * i, 2 * i + 1] {
                    spread(s.positions[j], s.forces[j]);
                }
            }
        }
        if let Some(nz) = solve.noise {
            for i in 0..m {
                let own = &mut c[i * k..(i + 1) * k];
                Self::add_noise(nz, solve.dt, i as u64, &self.modes, own);
            }
            for g in 0..groups {
                let shared = &mut cs[g * ks..(g + 1) * ks];
                Self::add_noise(nz, solve.dt, SHARED_ITEMS + g as u64, &self.shared, shared);
            }
        }
        self.coefficients = c;
        self.shared_coefficients = cs;
        for (i, (x, o)) in solve.positions.iter().zip(out.iter_mut()).enumerate() {
            *o = self.displacement(i, *x);
        }
    }

    fn interpolate_last(
        &mut self,
        positions: &[Vec3],
        _cell: &Cell,
        out: &mut [Vec3],
        _timers: &mut StageTimers,
    ) {
        for (i, (x, o)) in positions.iter().zip(out.iter_mut()).enumerate() {
            *o = self.displacement(i, *x);
        }
    }

    /// The modes depend on x3 alone: a remap changes nothing.
    fn remap(&mut self, _frame: &ShearFrame, _shift: i64) {}

    fn displacement_field(&mut self) -> &[Vec<f64>; 3] {
        &self.no_field
    }

    fn velocity_field(&mut self, _dt: f64) -> [Vec<f64>; 3] {
        self.no_field.clone()
    }

    fn set_row_index(&mut self, _on: bool) {}

    fn reserve(&mut self, particles: usize, _extra: usize) -> Result<(), SimError> {
        let n = particles * self.modes.len();
        let ns = particles.div_ceil(self.group) * self.shared.len();
        let oom = |n: usize| SimError::OutOfMemory {
            what: "the reference mobility's coefficients",
            bytes: 24 * n as u64,
        };
        self.coefficients
            .try_reserve_exact(n.saturating_sub(self.coefficients.len()))
            .map_err(|_| oom(n))?;
        self.shared_coefficients
            .try_reserve_exact(ns.saturating_sub(self.shared_coefficients.len()))
            .map_err(|_| oom(ns))
    }
}
