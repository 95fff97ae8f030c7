//! The analyses of a shear schedule's segments (RHEOLOGY-NOTES "Analyses" and "Closed
//! forms"), from the stress records inside each segment's time window:
//! - start-up (a steady segment): eta+(t) = s13/rate, Psi1+(t) = N1/rate^2, the steady values
//!   over the segment's second half and the overshoot (peak over steady, time and strain at
//!   the peak);
//! - cessation (rest after steady): eta-(t), Psi1-(t) with the rate before;
//! - step relaxation (rest after a step gamma0): G(t, gamma0) = s13/gamma0, N1/gamma0^2, the
//!   Lodge-Meissner ratio N1/s13 and, with several steps, the damping function h(gamma0)
//!   against the smallest step;
//! - LAOS (an undamped oscillatory segment): the Fourier harmonics of s13 (odd n <= 9, the even
//!   ones as a check), I_n/I_1, Q = (I3/I1)/gamma0^2, Ewoldt's Chebyshev e_n, v_n, G'_M, G'_L,
//!   eta'_M, eta'_L, S, T, and the N1 harmonics at 0 and 2w, over the segment's whole cycles
//!   after its first quarter (at least one cycle: the transient of the oscillation's start).
//!
//! Every fit is linear least squares; an error is that of the estimate as a weighted sum of
//! the stress noise, by blocking of its influence series (as [`crate::rheology::oscillatory_moduli`]),
//! and nonlinear results (ratios, intensities) by the delta method on the same series.

use crate::rheology::{blocking, invert, Estimate};
use crate::shear::Segment;

/// A series in time bins: the mean time since the segment began [ns] and the mean value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    pub t: Vec<f64>,
    pub value: Vec<f64>,
}

/// At most this many bins a series has (each bin the mean of its records).
pub const MAX_BINS: usize = 100;

/// Means of (t, y) in up to [`MAX_BINS`] equal bins of time over [0, span).
fn binned(t: &[f64], y: &[f64], span: f64) -> Series {
    let bins = t.len().min(MAX_BINS);
    if bins == 0 || span <= 0.0 {
        return Series::default();
    }
    let mut acc = vec![(0.0, 0.0, 0usize); bins];
    for (ti, yi) in t.iter().zip(y) {
        let b = ((ti / span * bins as f64) as usize).min(bins - 1);
        acc[b].0 += ti;
        acc[b].1 += yi;
        acc[b].2 += 1;
    }
    let (t, value) = acc
        .iter()
        .filter(|a| a.2 > 0)
        .map(|a| (a.0 / a.2 as f64, a.1 / a.2 as f64))
        .unzip();
    Series { t, value }
}

/// Start-up of steady shear at `rate`.
#[derive(Clone, Debug, PartialEq)]
pub struct StartUp {
    pub rate: f64,
    /// eta+(t) = s13/rate and Psi1+(t) = N1/rate^2.
    pub eta_plus: Series,
    pub psi1_plus: Series,
    /// The steady values: means over the segment's second half.
    pub eta_steady: Estimate,
    pub psi1_steady: Estimate,
    /// The largest binned eta+ over the steady value, its time and strain (rate t).
    pub overshoot: f64,
    pub t_peak: f64,
    pub strain_peak: f64,
}

/// Cessation after steady shear at `rate`.
#[derive(Clone, Debug, PartialEq)]
pub struct Cessation {
    pub rate: f64,
    /// eta-(t) = s13/rate and Psi1-(t) = N1/rate^2.
    pub eta_minus: Series,
    pub psi1_minus: Series,
}

/// Relaxation after a step strain `strain`.
#[derive(Clone, Debug, PartialEq)]
pub struct StepRelaxation {
    pub strain: f64,
    /// The jump across the step from the last record before it to the first after:
    /// Delta s13/gamma0 and (Delta N1 - 2 gamma0 s13 before)/gamma0^2, both n k_B T for any
    /// dumbbell and any hydrodynamics (an affine step turns Q3 into Q1 by gamma0 Q3: the
    /// statics alone); `None` without a record before the step.
    pub jump_modulus: Option<f64>,
    pub jump_normal: Option<f64>,
    /// G(t, gamma0) = s13/gamma0 and N1(t)/gamma0^2.
    pub modulus: Series,
    pub first_normal: Series,
    /// <N1>/<s13> over the segment: gamma0 for a Lodge-like (rubber-like) liquid.
    pub lodge_meissner: Estimate,
    /// integral of G(t, gamma0) over the first `window` [ns] of the segment.
    pub window: f64,
    pub integral: Estimate,
    /// h(gamma0): the integral over the one of the smallest step of the schedule, on the
    /// shorter of the two windows (`None`: no other step, or this is the smallest).
    pub damping: Option<Estimate>,
}

/// A fitted harmonic: the in-phase (with sin n w t) and out-of-phase (cos) coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Harmonic {
    pub n: usize,
    /// G'_n and G''_n: the sin and cos coefficients of s13 over gamma0.
    pub storage: Estimate,
    pub loss: Estimate,
    /// I_n / I_1 (|s*_n| / |s*_1|).
    pub relative_intensity: Estimate,
}

/// Large-amplitude oscillatory shear s = gamma0 sin(w t).
#[derive(Clone, Debug, PartialEq)]
pub struct Laos {
    pub amplitude: f64,
    pub omega: f64,
    /// Whole cycles fitted (the first quarter of the segment's whole cycles, at least one,
    /// is left out as the transient of the oscillation's start).
    pub cycles: usize,
    /// n = 1..=9; the even ones are a check (zero for a response odd in the strain).
    pub harmonics: Vec<Harmonic>,
    /// Q = (I3/I1)/gamma0^2.
    pub q: Estimate,
    /// Chebyshev coefficients e_n = G'_n (-1)^((n-1)/2), v_n = G''_n/w, odd n = 1..=9.
    pub e: Vec<Estimate>,
    pub v: Vec<Estimate>,
    /// Minimum-strain and large-strain moduli and viscosities, and the ratios S and T.
    pub g_m: Estimate,
    pub g_l: Estimate,
    pub eta_m: Estimate,
    pub eta_l: Estimate,
    pub s: Estimate,
    pub t: Estimate,
    /// N1 = n1_mean + n1_sin2 sin 2wt + n1_cos2 cos 2wt + ... (n1_mean -> gamma0^2 G'(w) for
    /// a Hookean liquid) and its first harmonic (a check of the tensor estimator: N1 is even
    /// in the strain, so only even harmonics are there once the start's transient is gone).
    pub n1_mean: Estimate,
    pub n1_sin2: Estimate,
    pub n1_cos2: Estimate,
    pub n1_sin1: Estimate,
    pub n1_cos1: Estimate,
}

/// Creep under the target stress sigma0.
#[derive(Clone, Debug, PartialEq)]
pub struct CreepResult {
    pub stress: f64,
    /// J(t) = gamma(t)/sigma0, t since the creep began.
    pub compliance: Series,
    /// <gamma_dot> over the second half and sigma0 over it: the viscosity of the flow reached.
    pub rate: Estimate,
    pub viscosity: Estimate,
}

/// Recovery at sigma = 0 after creep.
#[derive(Clone, Debug, PartialEq)]
pub struct Recovery {
    pub stress: f64,
    /// The recoil gamma(t_c) - gamma(t) over sigma0, t since the recovery began.
    pub recoil: Series,
    /// Its mean over the last quarter of the recovery: the recoverable compliance (J_e after
    /// a creep long enough to reach steady flow).
    pub recoverable: Estimate,
}

/// What a segment's analysis found.
#[derive(Clone, Debug, PartialEq)]
pub enum SegmentResult {
    StartUp(StartUp),
    Cessation(Cessation),
    StepRelaxation(StepRelaxation),
    Laos(Laos),
    Creep(CreepResult),
    Recovery(Recovery),
}

/// The analyses of a creep ([`crate::shear::Creep`]) from the records (time, strain, rate):
/// the creep segment and, if there is one, the recovery.
pub fn creep(c: &crate::shear::Creep, time: &[f64], shear: &[[f64; 2]]) -> Vec<SegmentAnalysis> {
    let t_c = c.start + c.duration;
    let inside = |t0: f64, t1: f64| -> (Vec<f64>, Vec<[f64; 2]>) {
        time.iter()
            .zip(shear)
            .filter(|(t, _)| **t >= t0 && **t < t1)
            .map(|(t, x)| (t - t0, *x))
            .unzip()
    };
    let entry = |index, kind, t0, t1, samples: usize, result: Option<SegmentResult>| {
        let note = result.is_none().then(|| too_few(samples));
        SegmentAnalysis {
            index,
            kind,
            t_begin: t0,
            t_end: t1,
            samples,
            result,
            note,
        }
    };
    let (t, x) = inside(c.start, t_c);
    let result = (t.len() >= FEW).then(|| {
        let j: Vec<f64> = x.iter().map(|v| v[0] / c.stress).collect();
        let late = t.iter().position(|s| *s >= 0.5 * c.duration).unwrap_or(0);
        let rates: Vec<f64> = x[late..].iter().map(|v| v[1]).collect();
        let rate = blocking(&rates);
        SegmentResult::Creep(CreepResult {
            stress: c.stress,
            compliance: binned(&t, &j, c.duration),
            rate,
            viscosity: Estimate {
                mean: c.stress / rate.mean,
                se: (c.stress / rate.mean).abs() * rate.se / rate.mean.abs(),
            },
        })
    });
    let mut out = vec![entry(0, "creep", c.start, t_c, t.len(), result)];
    if c.recovery > 0.0 {
        let at_end = time
            .iter()
            .rposition(|s| *s < t_c)
            .map_or(0.0, |i| shear[i][0]);
        let (t, x) = inside(t_c, t_c + c.recovery);
        let result = (t.len() >= FEW).then(|| {
            let r: Vec<f64> = x.iter().map(|v| (at_end - v[0]) / c.stress).collect();
            let late = t.iter().position(|s| *s >= 0.75 * c.recovery).unwrap_or(0);
            SegmentResult::Recovery(Recovery {
                stress: c.stress,
                recoil: binned(&t, &r, c.recovery),
                recoverable: blocking(&r[late..]),
            })
        });
        out.push(entry(1, "recovery", t_c, t_c + c.recovery, t.len(), result));
    }
    out
}

/// One segment's time window and what it gives (`None`: a segment with no analysis of its
/// own, e.g. rest from rest, a damped oscillation or a window with too few records).
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentAnalysis {
    pub index: usize,
    pub kind: &'static str,
    pub t_begin: f64,
    pub t_end: f64,
    pub samples: usize,
    pub result: Option<SegmentResult>,
    /// Why there is no result, when there is none but the segment could have one.
    pub note: Option<String>,
}

/// The records of one window: time since the window began, s13, N1.
struct Window {
    t: Vec<f64>,
    s13: Vec<f64>,
    n1: Vec<f64>,
}

/// Fewer records than this in a window give no analysis.
const FEW: usize = 8;

/// Why a window of `samples` records has no analysis.
fn too_few(samples: usize) -> String {
    format!(
        "{samples} stress records in the segment (at least {FEW}): record stress more often \
         (output.stress_every) or make the segment longer"
    )
}

/// The analyses of `segments` run from `start` on the records (time, Voigt stress).
pub fn analyse(
    segments: &[Segment],
    start: f64,
    time: &[f64],
    stress: &[[f64; 6]],
) -> Vec<SegmentAnalysis> {
    let mut out = Vec::new();
    let mut t0 = start;
    let mut previous: Option<&Segment> = None;
    let mut steps: Vec<(usize, StepRelaxation)> = Vec::new();
    for (index, seg) in segments.iter().enumerate() {
        let (duration, kind) = match *seg {
            Segment::Steady { duration, .. } => (duration, "steady"),
            Segment::Rest { duration } => (duration, "rest"),
            Segment::Step { .. } => (0.0, "step"),
            Segment::Oscillatory { duration, .. } => (duration, "oscillatory"),
        };
        let t1 = t0 + duration;
        let w = window(time, stress, t0, t1);
        let samples = w.t.len();
        let mut note = None;
        let result = if matches!(seg, Segment::Step { .. }) {
            None
        } else if samples < FEW {
            note = Some(too_few(samples));
            None
        } else {
            match (*seg, previous.copied()) {
                (Segment::Steady { rate, duration }, _) if rate != 0.0 => {
                    Some(SegmentResult::StartUp(start_up(&w, rate, duration)))
                }
                (Segment::Rest { duration }, Some(Segment::Steady { rate, .. })) if rate != 0.0 => {
                    Some(SegmentResult::Cessation(Cessation {
                        rate,
                        eta_minus: binned(&w.t, &scaled(&w.s13, 1.0 / rate), duration),
                        psi1_minus: binned(&w.t, &scaled(&w.n1, 1.0 / (rate * rate)), duration),
                    }))
                }
                (Segment::Rest { duration }, Some(Segment::Step { strain })) if strain != 0.0 => {
                    let before = time.iter().rposition(|t| *t < t0).map(|i| stress[i]);
                    let r = step_relaxation(&w, strain, duration, before);
                    steps.push((out.len(), r.clone()));
                    Some(SegmentResult::StepRelaxation(r))
                }
                (
                    Segment::Oscillatory {
                        amplitude,
                        omega,
                        decay,
                        duration,
                    },
                    _,
                ) => {
                    let cycles = (duration * omega / std::f64::consts::TAU).floor() as usize;
                    if decay != 0.0 {
                        note = Some("a damped oscillation has no LAOS analysis".into());
                        None
                    } else if cycles < 2 || amplitude == 0.0 {
                        note = Some(format!(
                            "{cycles} whole cycles (LAOS needs 2: the first quarter, at least one, is left out)"
                        ));
                        None
                    } else {
                        laos(&w, amplitude, omega, cycles).map(SegmentResult::Laos)
                    }
                }
                _ => None,
            }
        };
        out.push(SegmentAnalysis {
            index,
            kind,
            t_begin: t0,
            t_end: t1,
            samples,
            result,
            note,
        });
        previous = Some(seg);
        t0 = t1;
    }
    damping(&mut out, &steps, time, stress);
    out
}

fn scaled(v: &[f64], f: f64) -> Vec<f64> {
    v.iter().map(|x| x * f).collect()
}

/// The records with t0 <= t < t1 (a step's relaxation starts with the step's own record:
/// the jump belongs to t >= its time).
fn window(time: &[f64], stress: &[[f64; 6]], t0: f64, t1: f64) -> Window {
    let mut w = Window {
        t: Vec::new(),
        s13: Vec::new(),
        n1: Vec::new(),
    };
    for (t, s) in time.iter().zip(stress) {
        if *t >= t0 && *t < t1 {
            w.t.push(t - t0);
            w.s13.push(s[4]);
            w.n1.push(s[0] - s[2]);
        }
    }
    w
}

fn start_up(w: &Window, rate: f64, duration: f64) -> StartUp {
    let eta = scaled(&w.s13, 1.0 / rate);
    let psi = scaled(&w.n1, 1.0 / (rate * rate));
    let late = w.t.iter().position(|t| *t >= 0.5 * duration).unwrap_or(0);
    let eta_steady = blocking(&eta[late..]);
    let psi1_steady = blocking(&psi[late..]);
    let eta_plus = binned(&w.t, &eta, duration);
    let (mut peak, mut t_peak) = (f64::NEG_INFINITY, 0.0);
    for (t, v) in eta_plus.t.iter().zip(&eta_plus.value) {
        if *v * eta_steady.mean.signum() > peak {
            peak = *v * eta_steady.mean.signum();
            t_peak = *t;
        }
    }
    StartUp {
        rate,
        psi1_plus: binned(&w.t, &psi, duration),
        eta_plus,
        eta_steady,
        psi1_steady,
        overshoot: peak / eta_steady.mean.abs(),
        t_peak,
        strain_peak: rate * t_peak,
    }
}

/// The integral of y over t in [0, window) by the trapezoid rule on the records, with its
/// error: window x the blocking error of the mean.
fn integral(t: &[f64], y: &[f64], window: f64) -> Estimate {
    let n = t.iter().take_while(|x| **x < window).count();
    let mut sum = 0.0;
    for k in 1..n {
        sum += 0.5 * (t[k] - t[k - 1]) * (y[k] + y[k - 1]);
    }
    Estimate {
        mean: sum,
        se: window * blocking(&y[..n]).se,
    }
}

fn step_relaxation(
    w: &Window,
    strain: f64,
    duration: f64,
    before: Option<[f64; 6]>,
) -> StepRelaxation {
    let g = scaled(&w.s13, 1.0 / strain);
    let n1 = scaled(&w.n1, 1.0 / (strain * strain));
    // the ratio of means R = <N1>/<s13>, its error that of <N1 - R s13>/<s13> (delta method)
    let ms = w.s13.iter().sum::<f64>() / w.s13.len() as f64;
    let r = w.n1.iter().sum::<f64>() / w.n1.len() as f64 / ms;
    let z: Vec<f64> = w.n1.iter().zip(&w.s13).map(|(a, b)| a - r * b).collect();
    let jump = before.map(|b| {
        let (s0, n0) = (b[4], b[0] - b[2]);
        (
            (w.s13[0] - s0) / strain,
            (w.n1[0] - n0 - 2.0 * strain * s0) / (strain * strain),
        )
    });
    StepRelaxation {
        strain,
        jump_modulus: jump.map(|j| j.0),
        jump_normal: jump.map(|j| j.1),
        modulus: binned(&w.t, &g, duration),
        first_normal: binned(&w.t, &n1, duration),
        lodge_meissner: Estimate {
            mean: r,
            se: blocking(&z).se / ms.abs(),
        },
        window: duration,
        integral: integral(&w.t, &g, duration),
        damping: None,
    }
}

/// h(gamma0) of every step relaxation against the one of the smallest |gamma0| (the linear
/// reference), on the shorter window of the two; the errors of independent windows add in
/// quadrature.
fn damping(
    out: &mut [SegmentAnalysis],
    steps: &[(usize, StepRelaxation)],
    time: &[f64],
    stress: &[[f64; 6]],
) {
    let Some((ref_at, reference)) = steps
        .iter()
        .min_by(|a, b| a.1.strain.abs().total_cmp(&b.1.strain.abs()))
    else {
        return;
    };
    let bounds: Vec<(f64, f64)> = out.iter().map(|a| (a.t_begin, a.t_end)).collect();
    let of = |k: usize, strain: f64, window: f64| {
        let w = self::window(time, stress, bounds[k].0, bounds[k].1);
        integral(&w.t, &scaled(&w.s13, 1.0 / strain), window)
    };
    for (k, step) in steps {
        if k == ref_at || step.strain.abs() == reference.strain.abs() {
            continue;
        }
        let window = step.window.min(reference.window);
        let (a, b) = (
            of(*k, step.strain, window),
            of(*ref_at, reference.strain, window),
        );
        let h = a.mean / b.mean;
        let se = h.abs() * ((a.se / a.mean).powi(2) + (b.se / b.mean).powi(2)).sqrt();
        if let Some(SegmentResult::StepRelaxation(r)) = out[*k].result.as_mut() {
            r.damping = Some(Estimate { mean: h, se });
        }
    }
}

/// A linear least-squares fit y ~ sum_k c_k f_k(t) with what its errors need: the design
/// rows, the inverse normal matrix and the residuals.
struct LinearFit {
    rows: Vec<Vec<f64>>,
    inverse: Vec<Vec<f64>>,
    residuals: Vec<f64>,
    coef: Vec<f64>,
}

impl LinearFit {
    /// `None` when the normal matrix is singular (too few records for the basis).
    fn new(rows: Vec<Vec<f64>>, y: &[f64]) -> Option<Self> {
        let k = rows.first()?.len();
        let mut a = vec![vec![0.0; k]; k];
        let mut b = vec![0.0; k];
        for (row, yi) in rows.iter().zip(y) {
            for i in 0..k {
                b[i] += row[i] * yi;
                for j in 0..k {
                    a[i][j] += row[i] * row[j];
                }
            }
        }
        let inverse = invert(a)?;
        let coef: Vec<f64> = (0..k)
            .map(|i| (0..k).map(|j| inverse[i][j] * b[j]).sum())
            .collect();
        let residuals = rows
            .iter()
            .zip(y)
            .map(|(row, yi)| yi - row.iter().zip(&coef).map(|(f, c)| f * c).sum::<f64>())
            .collect();
        Some(LinearFit {
            rows,
            inverse,
            residuals,
            coef,
        })
    }

    /// The estimate of sum_k g_k c_k (g the gradient of a result with respect to the
    /// coefficients, at `value`): it is sum_i w_i y_i with w_i = g^T A^-1 row_i, so its
    /// error is that of sum_i w_i eps_i, by blocking of n w_i r_i.
    fn estimate(&self, value: f64, gradient: &[f64]) -> Estimate {
        let n = self.rows.len() as f64;
        let ga: Vec<f64> = (0..gradient.len())
            .map(|j| {
                (0..gradient.len())
                    .map(|i| gradient[i] * self.inverse[i][j])
                    .sum()
            })
            .collect();
        let z: Vec<f64> = self
            .rows
            .iter()
            .zip(&self.residuals)
            .map(|(row, r)| n * row.iter().zip(&ga).map(|(f, g)| f * g).sum::<f64>() * r)
            .collect();
        Estimate {
            mean: value,
            se: blocking(&z).se,
        }
    }

    /// The estimate of one coefficient.
    fn coefficient(&self, k: usize) -> Estimate {
        let mut g = vec![0.0; self.coef.len()];
        g[k] = 1.0;
        self.estimate(self.coef[k], &g)
    }
}

/// The highest harmonic fitted.
pub const HARMONICS: usize = 9;

/// The Fourier basis 1, sin(n w t), cos(n w t) for n = 1..=HARMONICS: coefficient 2n - 1 is
/// the sin of harmonic n, 2n its cos.
fn fourier_row(phase: f64) -> Vec<f64> {
    let mut row = Vec::with_capacity(2 * HARMONICS + 1);
    row.push(1.0);
    for n in 1..=HARMONICS {
        let (s, c) = (n as f64 * phase).sin_cos();
        row.push(s);
        row.push(c);
    }
    row
}

/// The sign (-1)^((n-1)/2) of Ewoldt's Chebyshev coefficients (odd n).
fn chebyshev_sign(n: usize) -> f64 {
    if (n / 2).is_multiple_of(2) {
        1.0
    } else {
        -1.0
    }
}

fn laos(w: &Window, gamma0: f64, omega: f64, cycles: usize) -> Option<Laos> {
    let period = std::f64::consts::TAU / omega;
    let skip = cycles.div_ceil(4).max(1);
    let (from, to) = (skip as f64 * period, cycles as f64 * period);
    let keep: Vec<usize> = (0..w.t.len())
        .filter(|&i| w.t[i] >= from && w.t[i] < to)
        .collect();
    let rows: Vec<Vec<f64>> = keep.iter().map(|&i| fourier_row(omega * w.t[i])).collect();
    let pick = |v: &[f64]| keep.iter().map(|&i| v[i]).collect::<Vec<f64>>();
    let fit = LinearFit::new(rows.clone(), &pick(&w.s13))?;
    let fit_n1 = LinearFit::new(rows, &pick(&w.n1))?;
    let dim = 2 * HARMONICS + 1;
    let (sin_at, cos_at) = (|n: usize| 2 * n - 1, |n: usize| 2 * n);
    let intensity = |n: usize| fit.coef[sin_at(n)].hypot(fit.coef[cos_at(n)]);
    let i1 = intensity(1);
    // d(I_n/I_1)/dc: the gradient of a ratio of two moduli
    let ratio_gradient = |n: usize| {
        let mut g = vec![0.0; dim];
        let r = intensity(n) / i1;
        if intensity(n) > 0.0 {
            g[sin_at(n)] += fit.coef[sin_at(n)] / (intensity(n) * i1);
            g[cos_at(n)] += fit.coef[cos_at(n)] / (intensity(n) * i1);
        }
        g[sin_at(1)] -= r * fit.coef[sin_at(1)] / (i1 * i1);
        g[cos_at(1)] -= r * fit.coef[cos_at(1)] / (i1 * i1);
        (r, g)
    };
    let harmonics = (1..=HARMONICS)
        .map(|n| {
            let mut gs = vec![0.0; dim];
            gs[sin_at(n)] = 1.0 / gamma0;
            let mut gc = vec![0.0; dim];
            gc[cos_at(n)] = 1.0 / gamma0;
            let (r, g) = ratio_gradient(n);
            Harmonic {
                n,
                storage: fit.estimate(fit.coef[sin_at(n)] / gamma0, &gs),
                loss: fit.estimate(fit.coef[cos_at(n)] / gamma0, &gc),
                relative_intensity: fit.estimate(r, &g),
            }
        })
        .collect();
    let (r3, g3) = ratio_gradient(3);
    let q = fit.estimate(
        r3 / (gamma0 * gamma0),
        &scaled(&g3, 1.0 / (gamma0 * gamma0)),
    );
    // a linear functional sum over odd n of a_n (sin coefficient) or b_n (cos) with weights
    let odd = || (1..=HARMONICS).step_by(2);
    let linear = |weights: &dyn Fn(usize) -> (f64, f64)| {
        let mut g = vec![0.0; dim];
        let mut value = 0.0;
        for n in odd() {
            let (ws, wc) = weights(n);
            g[sin_at(n)] = ws;
            g[cos_at(n)] = wc;
            value += ws * fit.coef[sin_at(n)] + wc * fit.coef[cos_at(n)];
        }
        (value, g)
    };
    let est = |(v, g): (f64, Vec<f64>)| fit.estimate(v, &g);
    let e: Vec<Estimate> = odd()
        .map(|n| {
            est(linear(&|m| {
                (
                    if m == n {
                        chebyshev_sign(n) / gamma0
                    } else {
                        0.0
                    },
                    0.0,
                )
            }))
        })
        .collect();
    let v: Vec<Estimate> = odd()
        .map(|n| {
            est(linear(&|m| {
                (0.0, if m == n { 1.0 / (gamma0 * omega) } else { 0.0 })
            }))
        })
        .collect();
    // G'_M = sum n G'_n, G'_L = sum G'_n (-1)^((n-1)/2); eta'_M = sum n G''_n (-1)^((n-1)/2)/w,
    // eta'_L = sum G''_n / w
    let gm = linear(&|n| (n as f64 / gamma0, 0.0));
    let gl = linear(&|n| (chebyshev_sign(n) / gamma0, 0.0));
    let em = linear(&|n| (0.0, n as f64 * chebyshev_sign(n) / (gamma0 * omega)));
    let el = linear(&|_| (0.0, 1.0 / (gamma0 * omega)));
    // S = 1 - G'_M/G'_L and T = 1 - eta'_M/eta'_L: gradients of a ratio of linear forms
    let one_minus_ratio = |(m, gm): &(f64, Vec<f64>), (l, gl): &(f64, Vec<f64>)| {
        let g: Vec<f64> = gm
            .iter()
            .zip(gl)
            .map(|(a, b)| -(a / l) + m * b / (l * l))
            .collect();
        fit.estimate(1.0 - m / l, &g)
    };
    let s = one_minus_ratio(&gm, &gl);
    let t = one_minus_ratio(&em, &el);
    Some(Laos {
        amplitude: gamma0,
        omega,
        cycles: cycles - skip,
        harmonics,
        q,
        e,
        v,
        g_m: est(gm),
        g_l: est(gl),
        eta_m: est(em),
        eta_l: est(el),
        s,
        t,
        n1_mean: fit_n1.coefficient(0),
        n1_sin2: fit_n1.coefficient(sin_at(2)),
        n1_cos2: fit_n1.coefficient(cos_at(2)),
        n1_sin1: fit_n1.coefficient(sin_at(1)),
        n1_cos1: fit_n1.coefficient(cos_at(1)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Hookean liquid's s13 and N1 under any strain history gamma(t) by its exact
    /// integral (upper-convected Maxwell, G(t) = g e^(-t/lambda)), integrated with a fine
    /// step from rest: sigma13' = g gamma' - sigma13/lambda, N1' = 2 gamma' sigma13 - N1/lambda;
    /// records at (k + 1/2) `every`, clear of the jumps of steps at whole times.
    fn maxwell(
        strain: impl Fn(f64) -> f64,
        g: f64,
        lambda: f64,
        t_end: f64,
        every: f64,
    ) -> (Vec<f64>, Vec<[f64; 6]>) {
        let h = every / 200.0;
        let (mut s, mut n1) = (0.0f64, 0.0f64);
        let (mut t, mut out_t, mut out_s) = (0.0, Vec::new(), Vec::new());
        let mut next = 0.5 * every;
        while t < t_end {
            let dg = strain(t + h) - strain(t);
            // a step's jump is taken affinely: ds13 = g dgamma, dN1 = 2 dgamma s13 + g
            // dgamma^2 (the exact finite-strain update of the upper-convected model)
            n1 += 2.0 * dg * s + g * dg * dg;
            s += g * dg;
            s -= h * s / lambda;
            n1 -= h * n1 / lambda;
            t += h;
            if t >= next {
                out_t.push(t);
                out_s.push([n1, 0.0, 0.0, 0.0, s, 0.0]);
                next += every;
            }
        }
        (out_t, out_s)
    }

    #[test]
    fn start_up_and_cessation_of_a_hookean_liquid() {
        let (g, lambda, rate) = (2.0, 1.0, 0.5);
        let segs = [
            Segment::Steady {
                rate,
                duration: 20.0,
            },
            Segment::Rest { duration: 5.0 },
        ];
        let strain = |t: f64| rate * t.min(20.0);
        let (t, s) = maxwell(strain, g, lambda, 25.0, 0.01);
        let a = analyse(&segs, 0.0, &t, &s);
        let Some(SegmentResult::StartUp(u)) = &a[0].result else {
            panic!("{a:?}")
        };
        // eta+ = g lambda (1 - e^(-t/lambda)); Psi1+ = 2 g lambda^2 [1 - (1 + t/l) e^(-t/l)];
        // a bin's mean differs from the value at its mean time by up to |f''| w^2/24 (bins
        // of w = 0.2: 3.3e-3 for eta+)
        for (tb, v) in u.eta_plus.t.iter().zip(&u.eta_plus.value) {
            assert!(
                (v - g * lambda * (1.0 - (-tb / lambda).exp())).abs() < 4e-3,
                "{tb} {v}"
            );
        }
        for (tb, v) in u.psi1_plus.t.iter().zip(&u.psi1_plus.value) {
            let x = tb / lambda;
            assert!((v - 2.0 * g * lambda * lambda * (1.0 - (1.0 + x) * (-x).exp())).abs() < 1e-2);
        }
        assert!((u.eta_steady.mean / (g * lambda) - 1.0).abs() < 1e-3);
        assert!((u.psi1_steady.mean / (2.0 * g * lambda * lambda) - 1.0).abs() < 1e-2);
        assert!(
            u.overshoot < 1.0 + 1e-3 && u.overshoot > 0.99,
            "{}",
            u.overshoot
        );
        let Some(SegmentResult::Cessation(c)) = &a[1].result else {
            panic!("{a:?}")
        };
        for (tb, v) in c.eta_minus.t.iter().zip(&c.eta_minus.value) {
            assert!(
                (v - g * lambda * (-tb / lambda).exp()).abs() < 2e-3,
                "{tb} {v}"
            );
        }
    }

    #[test]
    fn a_hookean_liquid_has_no_damping_and_a_lodge_meissner_ratio_of_gamma0() {
        let (g, lambda) = (1.5, 2.0);
        let segs = [
            Segment::Rest { duration: 1.0 },
            Segment::Step { strain: 0.1 },
            Segment::Rest { duration: 20.0 },
            Segment::Step { strain: 2.0 },
            Segment::Rest { duration: 20.0 },
        ];
        let strain = |t: f64| match t {
            t if t < 1.0 => 0.0,
            t if t < 21.0 => 0.1,
            _ => 2.1,
        };
        let (t, s) = maxwell(strain, g, lambda, 41.0, 0.01);
        let a = analyse(&segs, 0.0, &t, &s);
        let Some(SegmentResult::StepRelaxation(r)) = &a[4].result else {
            panic!("{a:?}")
        };
        // after the first relaxation the stress left is e^-10 of the first
        assert!(
            (r.lodge_meissner.mean - 2.0).abs() < 0.05,
            "{:?}",
            r.lodge_meissner
        );
        for (tb, v) in r.modulus.t.iter().zip(&r.modulus.value) {
            assert!((v - g * (-tb / lambda).exp()).abs() < 0.02 * g, "{tb} {v}");
        }
        // the records are 0.005 after the jump: e^(-0.0025) of it left
        let jump = r.jump_modulus.unwrap();
        assert!((jump / g - 1.0).abs() < 4e-3, "{jump}");
        assert!((r.jump_normal.unwrap() / g - 1.0).abs() < 4e-3, "{r:?}");
        let h = r.damping.expect("two steps give h");
        assert!((h.mean - 1.0).abs() < 0.01, "{h:?}");
        let Some(SegmentResult::StepRelaxation(first)) = &a[2].result else {
            panic!()
        };
        assert!(first.damping.is_none());
        assert!((first.lodge_meissner.mean - 0.1).abs() < 1e-3);
    }

    #[test]
    fn laos_of_a_hookean_liquid_is_linear_with_the_maxwell_moduli() {
        let (g, lambda, gamma0, omega) = (1.0, 1.0, 5.0, 0.7);
        let period = std::f64::consts::TAU / omega;
        let segs = [Segment::Oscillatory {
            amplitude: gamma0,
            omega,
            decay: 0.0,
            duration: 12.0 * period,
        }];
        let (t, s) = maxwell(
            |t| gamma0 * (omega * t).sin(),
            g,
            lambda,
            12.0 * period,
            period / 100.0,
        );
        let a = analyse(&segs, 0.0, &t, &s);
        let Some(SegmentResult::Laos(l)) = &a[0].result else {
            panic!("{a:?}")
        };
        let wl = omega * lambda;
        let gp = |w: f64| g * (w * lambda).powi(2) / (1.0 + (w * lambda).powi(2));
        let gpp = |w: f64| g * w * lambda / (1.0 + (w * lambda).powi(2));
        assert_eq!(l.cycles, 9);
        // the first cycle carries the start-up transient e^(-t/lambda): e^-9 left at its end
        assert!(
            (l.harmonics[0].storage.mean - gp(omega)).abs() < 2e-3 * g,
            "{:?} {wl}",
            l.harmonics[0]
        );
        assert!((l.harmonics[0].loss.mean - gpp(omega)).abs() < 2e-3 * g);
        assert!(
            l.harmonics[2].relative_intensity.mean < 1e-3,
            "{:?}",
            l.harmonics[2]
        );
        assert!(l.q.mean < 1e-4);
        assert!(
            l.s.mean.abs() < 1e-2 && l.t.mean.abs() < 1e-2,
            "{:?} {:?}",
            l.s,
            l.t
        );
        assert!((l.e[0].mean - gp(omega)).abs() < 2e-3);
        assert!((l.v[0].mean - gpp(omega) / omega).abs() < 3e-3);
        // N1 mean gamma0^2 G'(w), 2w parts -(G'(w) - G'(2w)/2) cos, (G''(w) - G''(2w)/2) sin
        let g2 = gamma0 * gamma0;
        assert!(
            (l.n1_mean.mean / (g2 * gp(omega)) - 1.0).abs() < 1e-2,
            "{:?}",
            l.n1_mean
        );
        assert!((l.n1_cos2.mean + g2 * (gp(omega) - gp(2.0 * omega) / 2.0)).abs() < 0.02 * g2);
        assert!((l.n1_sin2.mean - g2 * (gpp(omega) - gpp(2.0 * omega) / 2.0)).abs() < 0.02 * g2);
        assert!(l.n1_sin1.mean.abs() < 1e-2 * g2 && l.n1_cos1.mean.abs() < 1e-2 * g2);
    }

    #[test]
    fn a_cubic_stress_gives_the_chebyshev_coefficients_it_was_made_of() {
        // s13 = gamma0 (e1 T1(x) + e3 T3(x)) + eta-part, x = gamma/gamma0: T3 = 4x^3 - 3x
        // gives the third harmonic -e3 sin 3wt, i.e. G'_3 = -e3 (sign (-1)^1)
        let (gamma0, omega, e1, e3, v1, v3) = (2.0, 1.0, 1.0, 0.2, 0.5, -0.1);
        let period = std::f64::consts::TAU / omega;
        let n = 4000;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 4.0 * period / n as f64).collect();
        let s: Vec<[f64; 6]> = t
            .iter()
            .map(|&t| {
                let (x, y) = ((omega * t).sin(), (omega * t).cos());
                let cheb3 = |z: f64| 4.0 * z * z * z - 3.0 * z;
                let elastic = gamma0 * (e1 * x + e3 * cheb3(x));
                let viscous = gamma0 * omega * (v1 * y + v3 * cheb3(y));
                [0.0, 0.0, 0.0, 0.0, elastic + viscous, 0.0]
            })
            .collect();
        let segs = [Segment::Oscillatory {
            amplitude: gamma0,
            omega,
            decay: 0.0,
            duration: 4.0 * period,
        }];
        let a = analyse(&segs, 0.0, &t, &s);
        let Some(SegmentResult::Laos(l)) = &a[0].result else {
            panic!("{a:?}")
        };
        let close = |a: f64, b: f64| (a - b).abs() < 1e-9;
        assert!(
            close(l.e[0].mean, e1) && close(l.e[1].mean, e3),
            "{:?}",
            l.e
        );
        assert!(
            close(l.v[0].mean, v1) && close(l.v[1].mean, v3),
            "{:?}",
            l.v
        );
        assert!(close(l.g_m.mean, e1 - 3.0 * e3) && close(l.g_l.mean, e1 + e3));
        assert!(close(l.eta_m.mean, v1 - 3.0 * v3) && close(l.eta_l.mean, v1 + v3));
        assert!(close(l.s.mean, 1.0 - (e1 - 3.0 * e3) / (e1 + e3)));
        assert!(close(l.t.mean, 1.0 - (v1 - 3.0 * v3) / (v1 + v3)));
        assert!(close(
            l.q.mean,
            e3.hypot(v3 * omega) / e1.hypot(v1 * omega) / (gamma0 * gamma0)
        ));
    }

    #[test]
    fn the_influence_error_of_a_fit_matches_the_spread_over_noise_realisations() {
        // white noise of unit variance on 400 records over 4 cycles: each of G'_1 = a/gamma0
        // has the least-squares variance 2 / (n gamma0^2) (the sin^2 mean is 1/2); the
        // influence estimate is a blocking error, so it matches to its own error
        // sqrt(1/(2 (n/2^l - 1))) at the level used, about 10 % here; 5 s.e. of that: 50 %
        let (gamma0, omega, n) = (1.0, 1.0, 400);
        let period = std::f64::consts::TAU / omega;
        let mut state = 12345u64;
        let mut gauss = || {
            let mut u = || {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
            };
            (-2.0 * u().ln()).sqrt() * (std::f64::consts::TAU * u()).cos()
        };
        let t: Vec<f64> = (0..n)
            .map(|i| period + i as f64 * 4.0 * period / n as f64)
            .collect();
        let s: Vec<[f64; 6]> = t
            .iter()
            .map(|_| [0.0, 0.0, 0.0, 0.0, gauss(), 0.0])
            .collect();
        let segs = [Segment::Oscillatory {
            amplitude: gamma0,
            omega,
            decay: 0.0,
            duration: 5.0 * period,
        }];
        let a = analyse(&segs, 0.0, &t, &s);
        let Some(SegmentResult::Laos(l)) = &a[0].result else {
            panic!("{a:?}")
        };
        let want = (2.0 / n as f64).sqrt() / gamma0;
        let got = l.harmonics[0].storage.se;
        assert!((got / want - 1.0).abs() < 0.5, "{got} vs {want}");
    }

    #[test]
    fn too_few_records_and_damped_oscillations_say_why_there_is_no_result() {
        let segs = [
            Segment::Steady {
                rate: 1.0,
                duration: 1.0,
            },
            Segment::Oscillatory {
                amplitude: 1.0,
                omega: 10.0,
                decay: 0.1,
                duration: 10.0,
            },
        ];
        let t: Vec<f64> = (0..200).map(|i| 0.5 + i as f64 * 0.1).collect();
        let s = vec![[0.0; 6]; t.len()];
        let a = analyse(&segs, 0.0, &t, &s);
        assert!(a[0].result.is_none() && a[0].note.as_deref().unwrap().contains("stress_every"));
        assert!(a[1].note.as_deref().unwrap().contains("damped"));
    }
}
