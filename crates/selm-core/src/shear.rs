//! Lees-Edwards shear in the deforming frame (paper sec. 4, eqs. 4.3-4.14 and 7.4;
//! PHYSICS-NOTES secs. 2 and 6): the shear protocols, whose strain is the exact integral of
//! the rate (under stress control, [`Creep`], the simulation's state), and the remap that
//! keeps the frame's top-face displacement s L3 within [-L1/2, L1/2], with the exact
//! re-indexing of mesh fields it implies.
//!
//! Flow is along x1, the gradient along x3; the plane x3 = 0 is at rest and the background
//! flow is u_inf = gamma_dot(t) x3 e1. The total strain s(t) grows without bound under steady
//! shear; the frame strain s_f = s - c k (c = L1/L3 = N1/N3, k the number of whole remaps)
//! is what the symbols, the kernel and the wrapping see.

use crate::mesh::Grid;
use rustfft::num_complex::Complex64;

/// How the frame is sheared in time. The strain is the closed-form integral of the rate.
// A schedule's segments are a fixed array, so the protocol stays `Copy` with the parameters
// (a Box would not be): 1.3 kB copied where the parameters are, about 0.01 % of a step.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum ShearProtocol {
    /// No shear: s = 0 at all times.
    #[default]
    None,
    /// gamma_dot = rate for t >= start; s = rate (t - start).
    Steady { rate: f64, start: f64 },
    /// s = amplitude sin(omega (t - start)) for t >= start; gamma_dot = amplitude omega
    /// cos(omega (t - start)).
    Oscillatory {
        amplitude: f64,
        omega: f64,
        start: f64,
    },
    /// A sequence of segments from `start` on ([`Schedule`]): start-up, cessation, step
    /// strains, (large-amplitude) oscillation, one after another.
    Schedule(Schedule),
    /// Stress control ([`Creep`]): the rate follows from a target shear stress, so the
    /// strain is the simulation's state, not a closed form of time.
    Creep(Creep),
    /// The strain and rate of a [`StrainFunction`] the front end gives the simulation (a
    /// Python callable), evaluated at both ends of every step as a closed form is; from
    /// `start` on (at rest before). |gamma_dot| must stay within `max_rate`, the bound the
    /// face's displacement per step is validated against.
    Function { max_rate: f64, start: f64 },
}

/// A strain history s(t) with its rate, from outside the library.
pub trait StrainFunction: Send {
    /// (s(t), gamma_dot(t)); an error (its message) stops the run.
    fn at(&mut self, t: f64) -> Result<(f64, f64), String>;
}

/// Creep and recovery: the target shear stress is `stress` from `start` for `duration`
/// [ns], then 0 for `recovery` [ns] (the recoil), then the frame rests. The rate follows from
/// the balance sigma_target = mu gamma_dot + sigma_micro,13(X): exactly at every step in
/// Regime II (the microstructure's stress is configurational, RHEOLOGY-NOTES "Stress control
/// without a gain"), through a first-order controller of `response_time` in Regime I (the
/// fluid carries the rate across the cell in the viscous time). |gamma_dot| is capped at
/// `rate_cap` either way (the step's face displacement is validated against it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Creep {
    /// sigma0 [amu nm^-1 ns^-2].
    pub stress: f64,
    pub duration: f64,
    pub recovery: f64,
    pub start: f64,
    /// [1/ns]; `None`: 2 |sigma0|/mu (twice the solvent's rate at the start).
    pub rate_cap: Option<f64>,
    /// Regime I only [ns]; `None`: rho L3^2/(4 pi^2 mu), the decay time of the cell's
    /// slowest shear mode.
    pub response_time: Option<f64>,
}

impl Creep {
    /// The target stress at `t` (`None`: before the start and after the recovery, at rest).
    pub fn target(&self, t: f64) -> Option<f64> {
        let (creep_end, end) = (
            self.start + self.duration,
            self.start + self.duration + self.recovery,
        );
        if t < self.start {
            None
        } else if t < creep_end {
            Some(self.stress)
        } else if t < end {
            Some(0.0)
        } else {
            None
        }
    }

    /// The rate cap [1/ns] with a solvent of this viscosity.
    pub fn rate_cap(&self, viscosity: f64) -> f64 {
        self.rate_cap.unwrap_or(2.0 * self.stress.abs() / viscosity)
    }

    /// The controller's response time [ns] in Regime I, for density `rho`, viscosity `mu`
    /// and a cell of height `l3`.
    pub fn response_time(&self, rho: f64, mu: f64, l3: f64) -> f64 {
        self.response_time
            .unwrap_or(rho * l3 * l3 / (4.0 * std::f64::consts::PI.powi(2) * mu))
    }

    pub fn validate(&self) -> Result<(), ShearParamError> {
        if !(self.stress.is_finite() && self.stress != 0.0) {
            return Err((
                "shear.stress",
                self.stress,
                "must be a finite, non-zero stress",
            ));
        }
        positive("shear.duration", self.duration)?;
        if !(self.recovery.is_finite() && self.recovery >= 0.0) {
            return Err((
                "shear.recovery",
                self.recovery,
                "must be a finite time >= 0",
            ));
        }
        if let Some(c) = self.rate_cap {
            positive("shear.rate_cap", c)?;
        }
        if let Some(c) = self.response_time {
            positive("shear.response_time", c)?;
        }
        start_ok(self.start)
    }
}

/// The most segments a schedule holds (it is copied with the parameters: a fixed array).
pub const MAX_SEGMENTS: usize = 32;

/// One segment of a [`Schedule`]; `duration` [ns], rates [1/ns], omega [rad/ns].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Segment {
    /// gamma_dot = rate for the duration (start-up from rest; a step of a flow curve).
    Steady { rate: f64, duration: f64 },
    /// gamma_dot = 0 for the duration (cessation; relaxation after a step).
    Rest { duration: f64 },
    /// The strain jumps by `strain` at the segment's time (no duration): every point and the
    /// frame move affinely in the one step the jump falls in.
    Step { strain: f64 },
    /// s = s0 + amplitude e^(-decay tau) sin(omega tau), tau the time since the segment
    /// began, for the duration (any amplitude: LAOS).
    Oscillatory {
        amplitude: f64,
        omega: f64,
        decay: f64,
        duration: f64,
    },
}

impl Segment {
    fn duration(&self) -> f64 {
        match *self {
            Segment::Steady { duration, .. }
            | Segment::Rest { duration }
            | Segment::Oscillatory { duration, .. } => duration,
            Segment::Step { .. } => 0.0,
        }
    }

    /// The strain gained `tau` into the segment (a step's whole jump).
    fn strain(&self, tau: f64) -> f64 {
        match *self {
            Segment::Steady { rate, .. } => rate * tau,
            Segment::Rest { .. } => 0.0,
            Segment::Step { strain } => strain,
            Segment::Oscillatory {
                amplitude,
                omega,
                decay,
                ..
            } => amplitude * (-decay * tau).exp() * (omega * tau).sin(),
        }
    }

    /// The rate `tau` into the segment (a step's is a delta: 0 here).
    fn rate(&self, tau: f64) -> f64 {
        match *self {
            Segment::Steady { rate, .. } => rate,
            Segment::Rest { .. } | Segment::Step { .. } => 0.0,
            Segment::Oscillatory {
                amplitude,
                omega,
                decay,
                ..
            } => {
                amplitude
                    * (-decay * tau).exp()
                    * (omega * (omega * tau).cos() - decay * (omega * tau).sin())
            }
        }
    }
}

/// Segments one after another from `start` [ns] (before it: at rest, s = 0; after the last:
/// at rest at the last strain). The strain is a closed form: the sum of the whole segments
/// before t and the part of the one t is in, continuous except at a step (where it is
/// right-continuous: the jump belongs to t >= its time).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Schedule {
    segments: [Segment; MAX_SEGMENTS],
    len: usize,
    start: f64,
}

impl Schedule {
    /// A schedule of `segments` from `start`; `None` for more than [`MAX_SEGMENTS`].
    pub fn new(segments: &[Segment], start: f64) -> Option<Self> {
        if segments.len() > MAX_SEGMENTS {
            return None;
        }
        let mut all = [Segment::Rest { duration: 0.0 }; MAX_SEGMENTS];
        all[..segments.len()].copy_from_slice(segments);
        Some(Schedule {
            segments: all,
            len: segments.len(),
            start,
        })
    }

    pub fn segments(&self) -> &[Segment] {
        &self.segments[..self.len]
    }

    pub fn start(&self) -> f64 {
        self.start
    }

    /// The segment `t` is in with the time and strain at its beginning (`None` before the
    /// start or after the last segment, with the strain reached).
    fn locate(&self, t: f64) -> (Option<(&Segment, f64)>, f64) {
        if t < self.start {
            return (None, 0.0);
        }
        let (mut t0, mut s0) = (self.start, 0.0);
        for seg in self.segments() {
            let d = seg.duration();
            if let Segment::Step { strain } = seg {
                s0 += strain;
                continue;
            }
            if t < t0 + d {
                return (Some((seg, t - t0)), s0);
            }
            s0 += seg.strain(d);
            t0 += d;
        }
        (None, s0)
    }

    pub fn strain(&self, t: f64) -> f64 {
        match self.locate(t) {
            (Some((seg, tau)), s0) => s0 + seg.strain(tau),
            (None, s) => s,
        }
    }

    pub fn rate(&self, t: f64) -> f64 {
        match self.locate(t) {
            (Some((seg, tau)), _) => seg.rate(tau),
            (None, _) => 0.0,
        }
    }

    /// The largest |gamma_dot| of the segments (steps, instantaneous, left out).
    pub fn max_rate(&self) -> f64 {
        self.segments().iter().fold(0.0f64, |m, seg| {
            m.max(match *seg {
                Segment::Steady { rate, .. } => rate.abs(),
                Segment::Oscillatory {
                    amplitude,
                    omega,
                    decay,
                    ..
                } => amplitude.abs() * omega.hypot(decay),
                Segment::Rest { .. } | Segment::Step { .. } => 0.0,
            })
        })
    }

    /// Start and segments in range (the model's checks name each segment's index; these,
    /// for schedules made in code, the field).
    pub fn validate(&self) -> Result<(), ShearParamError> {
        start_ok(self.start)?;
        for seg in self.segments() {
            match *seg {
                Segment::Steady { rate, duration } => {
                    finite("shear.segment.rate", rate)?;
                    positive("shear.segment.duration", duration)?;
                }
                Segment::Rest { duration } => positive("shear.segment.duration", duration)?,
                Segment::Step { strain } => finite("shear.segment.strain", strain)?,
                Segment::Oscillatory {
                    amplitude,
                    omega,
                    decay,
                    duration,
                } => {
                    finite("shear.segment.amplitude", amplitude)?;
                    positive("shear.segment.omega", omega)?;
                    if !(decay.is_finite() && decay >= 0.0) {
                        return Err(("shear.segment.decay", decay, "must be a finite rate >= 0"));
                    }
                    positive("shear.segment.duration", duration)?;
                }
            }
        }
        Ok(())
    }

    /// Whether any segment is a step strain.
    pub fn has_step(&self) -> bool {
        self.segments()
            .iter()
            .any(|s| matches!(s, Segment::Step { .. }))
    }
}

/// A shear parameter out of range: (field, value, reason).
pub type ShearParamError = (&'static str, f64, &'static str);

fn positive(field: &'static str, v: f64) -> Result<(), ShearParamError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err((field, v, "must be a finite number > 0"))
    }
}

fn finite(field: &'static str, v: f64) -> Result<(), ShearParamError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err((field, v, "must be a finite number"))
    }
}

fn start_ok(v: f64) -> Result<(), ShearParamError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(("shear.start", v, "must be a finite time >= 0 [ns]"))
    }
}

impl ShearProtocol {
    /// Total strain s(t) (0 before the start).
    #[inline]
    pub fn strain(&self, t: f64) -> f64 {
        match *self {
            // stress control and functions: the simulation's (`Simulation::strain`)
            ShearProtocol::None | ShearProtocol::Creep(_) | ShearProtocol::Function { .. } => 0.0,
            ShearProtocol::Schedule(ref s) => s.strain(t),
            ShearProtocol::Steady { rate, start } => rate * (t - start).max(0.0),
            ShearProtocol::Oscillatory {
                amplitude,
                omega,
                start,
            } => {
                if t <= start {
                    0.0
                } else {
                    amplitude * (omega * (t - start)).sin()
                }
            }
        }
    }

    /// Shear rate gamma_dot(t) = ds/dt (the right-hand limit at the start).
    #[inline]
    pub fn rate(&self, t: f64) -> f64 {
        match *self {
            ShearProtocol::None | ShearProtocol::Creep(_) | ShearProtocol::Function { .. } => 0.0,
            ShearProtocol::Schedule(ref s) => s.rate(t),
            ShearProtocol::Steady { rate, start } => {
                if t >= start {
                    rate
                } else {
                    0.0
                }
            }
            ShearProtocol::Oscillatory {
                amplitude,
                omega,
                start,
            } => {
                if t >= start {
                    amplitude * omega * (omega * (t - start)).cos()
                } else {
                    0.0
                }
            }
        }
    }

    /// The largest |gamma_dot| the protocol reaches (stress control: its cap, with a solvent
    /// of this viscosity).
    pub fn max_rate(&self, viscosity: f64) -> f64 {
        match *self {
            ShearProtocol::None => 0.0,
            ShearProtocol::Creep(ref c) => c.rate_cap(viscosity),
            ShearProtocol::Function { max_rate, .. } => max_rate,
            ShearProtocol::Schedule(ref s) => s.max_rate(),
            ShearProtocol::Steady { rate, .. } => rate.abs(),
            ShearProtocol::Oscillatory {
                amplitude, omega, ..
            } => (amplitude * omega).abs(),
        }
    }

    pub fn is_sheared(&self) -> bool {
        !matches!(self, ShearProtocol::None)
    }

    /// Rates, amplitudes and frequencies finite and > 0, start times finite and >= 0.
    pub fn validate(&self) -> Result<(), ShearParamError> {
        match *self {
            ShearProtocol::None => Ok(()),
            ShearProtocol::Schedule(ref s) => s.validate(),
            ShearProtocol::Creep(ref c) => c.validate(),
            ShearProtocol::Function { max_rate, start } => {
                positive("shear.max_rate", max_rate)?;
                start_ok(start)
            }
            ShearProtocol::Steady { rate, start } => {
                positive("shear.rate", rate)?;
                start_ok(start)
            }
            ShearProtocol::Oscillatory {
                amplitude,
                omega,
                start,
            } => {
                positive("shear.amplitude", amplitude)?;
                positive("shear.omega", omega)?;
                start_ok(start)
            }
        }
    }
}

/// The remap state of the frame: s_f = s - period * images, kept within
/// [-period/2, period/2] (period = L1/L3; the two ends describe the same image lattice).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShearFrame {
    /// c = N1 / N3: the strain by which frames with aligned meshes differ.
    period: f64,
    /// Integer c: row m3 of a field shifts by c m3 cells in m1 per unit of `images`.
    period_cells: usize,
    /// k: whole remaps applied so far (signed).
    images: i64,
    /// Number of remaps performed (each change of k by one counts once).
    remaps: u64,
}

impl ShearFrame {
    /// `None` when N1 is not a multiple of N3 (the meshes of remapped frames would not align).
    pub fn new(grid: Grid) -> Option<Self> {
        let [n1, _, n3] = grid.n;
        (n1 % n3 == 0).then_some(ShearFrame {
            period: (n1 / n3) as f64,
            period_cells: n1 / n3,
            images: 0,
            remaps: 0,
        })
    }

    /// A frame with `images` whole remaps applied and `remaps` counted (a checkpoint's).
    pub fn restored(grid: Grid, images: i64, remaps: u64) -> Option<Self> {
        ShearFrame::new(grid).map(|f| ShearFrame {
            images,
            remaps,
            ..f
        })
    }

    pub fn period(&self) -> f64 {
        self.period
    }
    pub fn remaps(&self) -> u64 {
        self.remaps
    }
    pub fn images(&self) -> i64 {
        self.images
    }

    /// The frame strain belonging to the total strain s with the current remap state.
    #[inline]
    pub fn frame_strain(&self, total: f64) -> f64 {
        total - self.period * self.images as f64
    }

    /// Remaps if the frame strain of `total` left [-c/2, c/2]; returns the change of k
    /// (0: no remap). Hysteresis at the ends: s_f = +c/2 is kept, not flipped to -c/2, so an
    /// oscillation of amplitude exactly c/2 never remaps.
    pub fn update(&mut self, total: f64) -> i64 {
        let sf = self.frame_strain(total);
        if sf.abs() <= 0.5 * self.period {
            return 0;
        }
        let shift = (sf / self.period).round() as i64;
        self.images += shift;
        self.remaps += shift.unsigned_abs();
        shift
    }

    /// Re-indexes a real mesh field (m1 fastest) after a remap by `shift` images, so that it
    /// samples the same physical points in the new frame: u'(m1, m2, m3) = u(m1 - shift c m3,
    /// m2, m3) (indices mod N). Exact: a permutation of values.
    pub fn reindex_real(&self, grid: Grid, field: &mut [f64], shift: i64) {
        let [n1, n2, _] = grid.n;
        for (m3, slab) in field.chunks_mut(n1 * n2).enumerate() {
            let r = (shift * (self.period_cells * m3) as i64).rem_euclid(n1 as i64) as usize;
            if r == 0 {
                continue;
            }
            for row in slab.chunks_mut(n1) {
                row.rotate_right(r);
            }
        }
    }

    /// The same re-indexing on a half spectrum (k1 in 0..=N1/2 fastest, then k2, k3): the
    /// permutation u_hat'(n1, n2, n3) = u_hat(n1, n2, n3 + shift n1 mod N3). `scratch` holds
    /// one k3 column (resized once).
    pub fn reindex_spectrum(
        &self,
        grid: Grid,
        spec: &mut [Complex64],
        shift: i64,
        scratch: &mut Vec<Complex64>,
    ) {
        let [_, n2, n3] = grid.n;
        let nh = grid.n1_half();
        let plane = nh * n2;
        scratch.resize(n3, Complex64::new(0.0, 0.0));
        for k1 in 0..nh {
            let r = (shift * k1 as i64).rem_euclid(n3 as i64) as usize;
            if r == 0 {
                continue;
            }
            for k2 in 0..n2 {
                let base = k1 + nh * k2;
                for (k3, v) in scratch.iter_mut().enumerate() {
                    *v = spec[base + plane * ((k3 + r) % n3)];
                }
                for (k3, v) in scratch.iter().enumerate() {
                    spec[base + plane * k3] = *v;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Fft3;

    #[test]
    fn strain_is_the_closed_form_integral_of_the_rate() {
        let p = ShearProtocol::Oscillatory {
            amplitude: 0.7,
            omega: 0.3,
            start: 2.0,
        };
        // trapezoid integral of the rate on a fine grid agrees with the strain
        let (t0, t1, n) = (0.0, 40.0, 400_000);
        let h = (t1 - t0) / n as f64;
        let mut integral = 0.0;
        for i in 0..n {
            let (a, b) = (t0 + i as f64 * h, t0 + (i + 1) as f64 * h);
            integral += 0.5 * h * (p.rate(a) + p.rate(b));
        }
        // trapezoid error: h^2 L max|s''| / 12 ~ 2e-9 on the smooth part; the jump of the
        // rate at the start (0 to 0.21) costs at most h max|rate| = 2.1e-5 in the cell holding it
        let err = (integral - p.strain(t1)).abs();
        assert!(err < 3e-5, "{integral} vs {}", p.strain(t1));
        let st = ShearProtocol::Steady {
            rate: 1e-3,
            start: 5.0,
        };
        assert_eq!(st.strain(4.0), 0.0);
        assert_eq!(st.strain(1005.0), 1.0);
        assert_eq!(st.rate(4.0), 0.0);
        assert_eq!(st.rate(6.0), 1e-3);
    }

    /// The schedule's strain is continuous across segments but at steps (right-continuous
    /// there, jumping by the step), the integral of its rate (trapezoid of 10^5 points a
    /// segment: error O(h^2) ~ 1e-9), constant after the last segment and 0 before the start.
    #[test]
    fn a_schedule_s_strain_is_the_integral_of_its_rate_with_jumps_at_steps() {
        let segments = [
            Segment::Steady {
                rate: 0.02,
                duration: 50.0,
            },
            Segment::Step { strain: 0.7 },
            Segment::Step { strain: -0.2 },
            Segment::Rest { duration: 10.0 },
            Segment::Oscillatory {
                amplitude: 0.4,
                omega: 0.3,
                decay: 0.05,
                duration: 30.0,
            },
            Segment::Steady {
                rate: -0.01,
                duration: 20.0,
            },
        ];
        let sch = Schedule::new(&segments, 5.0).unwrap();
        let p = ShearProtocol::Schedule(sch);
        assert_eq!(p.strain(0.0), 0.0);
        assert_eq!(p.strain(4.999), 0.0);
        assert_eq!(p.rate(4.999), 0.0);
        // the step at t = 55: left limit 1.0, from 55 on 1.0 + 0.5
        let eps = 1e-9;
        assert!((p.strain(55.0 - eps) - 1.0).abs() < 1e-9);
        assert!((p.strain(55.0) - 1.5).abs() < 1e-12);
        // boundaries without steps: continuous
        for t in [65.0, 95.0] {
            assert!((p.strain(t - eps) - p.strain(t)).abs() < 1e-8, "at {t}");
        }
        // the integral of the rate between steps
        let integral = |a: f64, b: f64| {
            let n = 100_000;
            let h = (b - a) / n as f64;
            (0..n)
                .map(|k| 0.5 * h * (p.rate(a + k as f64 * h) + p.rate(a + (k + 1) as f64 * h)))
                .sum::<f64>()
        };
        assert!((integral(5.0, 55.0 - eps) - (p.strain(55.0 - eps) - p.strain(5.0))).abs() < 1e-8);
        // segment by segment (the rate jumps at their ends: a trapezoid across one errs by
        // h x the jump)
        for (a, b) in [(55.0, 65.0), (65.0, 95.0), (95.0, 115.0)] {
            let b = b - eps;
            assert!(
                (integral(a, b) - (p.strain(b) - p.strain(a))).abs() < 1e-8,
                "[{a}, {b}]"
            );
        }
        // after the last segment: at rest
        let end = p.strain(115.0);
        assert_eq!(p.strain(1e6), end);
        assert_eq!(p.rate(1e6), 0.0);
        assert!((end - (1.5 + 0.4 * (-1.5f64).exp() * 9.0f64.sin() - 0.2)).abs() < 1e-12);
        // the largest rate: steady 0.02 against the oscillation's bound 0.4 |0.3 + 0.05 i|
        assert!((p.max_rate(1.0) - 0.4 * 0.3f64.hypot(0.05)).abs() < 1e-15);
        assert!(p.validate().is_ok() && p.is_sheared());
        let bad = ShearProtocol::Schedule(
            Schedule::new(&[Segment::Rest { duration: -1.0 }], 0.0).unwrap(),
        );
        assert_eq!(bad.validate().unwrap_err().0, "shear.segment.duration");
        assert!(Schedule::new(&[Segment::Rest { duration: 1.0 }; MAX_SEGMENTS + 1], 0.0).is_none());
    }

    #[test]
    fn remap_keeps_frame_strain_bounded_with_hysteresis() {
        let mut f = ShearFrame::new(Grid::new([16, 4, 8], 1.0)).unwrap();
        assert_eq!(f.period(), 2.0);
        assert_eq!(f.update(1.0), 0); // s_f = +c/2 is kept
        assert_eq!(f.update(1.0 + 1e-12), 1);
        assert!((f.frame_strain(1.0 + 1e-12) + 1.0).abs() < 1e-11);
        assert_eq!(f.update(-0.5), -1); // back through the remap
        assert_eq!(f.images(), 0);
        assert_eq!(f.remaps(), 2);
        assert_eq!(f.update(7.2), 4); // a jump of several periods at once
        assert_eq!(f.remaps(), 6);
        assert!(ShearFrame::new(Grid::new([12, 4, 8], 1.0)).is_none());
    }

    /// The re-indexed field samples the same physical points: a smooth function of x sampled
    /// at the nodes of frame s equals, after reindexing, the function at the nodes of frame
    /// s - c. And the spectrum permutation is the FFT of the re-indexed field, exactly.
    #[test]
    fn reindexing_is_exact_in_real_and_fourier_space() {
        for n in [[8usize, 6, 8], [12, 5, 6]] {
            let grid = Grid::new(n, 0.9);
            let frame = ShearFrame::new(grid).unwrap();
            let c = frame.period();
            let l = grid.lengths();
            // periodic in x on the sheared lattice of both frames: a function of q for s
            let field_at = |s: f64| -> Vec<f64> {
                let mut v = vec![0.0; grid.len()];
                for m3 in 0..n[2] {
                    for m2 in 0..n[1] {
                        for m1 in 0..n[0] {
                            let x = [
                                (m1 as f64 + s * m3 as f64) * grid.dx,
                                m2 as f64 * grid.dx,
                                m3 as f64 * grid.dx,
                            ];
                            // periodic under (L1,0,0), (0,L2,0) and (s L3, 0, L3) for s = 0.3
                            let q1 = x[0] - 0.3 * x[2];
                            let tau = std::f64::consts::TAU;
                            v[m1 + n[0] * (m2 + n[1] * m3)] = (tau * q1 / l[0]).sin()
                                + (tau * (2.0 * x[2] / l[2] + q1 / l[0])).cos()
                                + 0.5 * (tau * x[1] / l[1]).sin();
                        }
                    }
                }
                v
            };
            let s = 0.3 + 0.999 * c; // whole-period offsets do not change the lattice
            for shift in [1i64, -1, 2] {
                let mut u = field_at(s);
                let expect = field_at(s - shift as f64 * c);
                let fft = Fft3::new(grid);
                let mut spec = vec![Complex64::new(0.0, 0.0); grid.spectrum_len()];
                fft.forward(&mut u.clone(), &mut spec);
                frame.reindex_real(grid, &mut u, shift);
                for (a, b) in u.iter().zip(&expect) {
                    assert!((a - b).abs() < 1e-12, "{n:?} {shift}: {a} vs {b}");
                }
                let mut scratch = Vec::new();
                frame.reindex_spectrum(grid, &mut spec, shift, &mut scratch);
                let mut spec2 = vec![Complex64::new(0.0, 0.0); grid.spectrum_len()];
                fft.forward(&mut u.clone(), &mut spec2);
                for (a, b) in spec.iter().zip(&spec2) {
                    assert!((a - b).norm() < 1e-10, "{n:?} {shift}: {a} vs {b}");
                }
            }
        }
    }
}
