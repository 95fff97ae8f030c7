//! Rheology from stress time series (paper eqs. 8.9, 8.10, 8.24; PHYSICS-NOTES sec. 7), with
//! standard errors that account for time correlation:
//! - [`blocking`]: the mean of a correlated series and its standard error by
//!   Flyvbjerg-Petersen blocking (pairwise averaging until the error estimate stops
//!   growing);
//! - [`steady_shear`]: eta_p = <sigma_13>/gamma_dot and Psi_1 = <sigma_11 - sigma_33>/gamma_dot^2;
//! - [`oscillatory_moduli`]: G' and G'' by the least-squares fit
//!   sigma_13(t) = gamma0 [G' sin(w t) + G'' cos(w t)] after a transient;
//! - [`replica_mean`]: a time-dependent response (eta_p(t)) averaged over replicas;
//! - [`green_kubo_viscosity`]: eta_p = (V / k_B T) integral of <sigma_xy(t) sigma_xy(0)>;
//! - [`relaxation_modulus`]: G(t) from a multiple-tau [`Correlator`] of the six channels of
//!   [`green_kubo_channels`] by the five-component estimator (Likhtman; Ramirez et al. 2010),
//!   with eta0 = integral of G and Psi1,0 = 2 integral of t G;
//! - [`dynamic_moduli`]: G'(w), G''(w) from G(t) by the i-Rheo transform, optionally through
//!   an oversampled natural cubic spline;
//! - [`maxwell_modes`]: a discrete Maxwell spectrum fitted to G(t) by non-negative least
//!   squares, and its moduli.

use crate::correlator::Correlation;

/// A mean with its standard error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    pub mean: f64,
    /// One standard error.
    pub se: f64,
}

/// Mean and standard error of a time-correlated series by blocking (Flyvbjerg and
/// Petersen, J. Chem. Phys. 91, 461, 1989): at level l the series is averaged in blocks of
/// 2^l; for uncorrelated blocks the naive error sqrt(var/(n_l - 1)) is right, and it grows
/// with l until the blocks are longer than the correlation time. The estimate is taken at
/// the first level whose next level does not exceed it by more than the error of the error
/// estimate, sqrt(1/(2 (n_l - 1))) relative; levels with fewer than 16 blocks are not used
/// (if the plateau is not reached by then, the largest estimate is returned, an honest upper
/// value for series too short for their correlation time).
pub fn blocking(series: &[f64]) -> Estimate {
    let n = series.len();
    if n == 0 {
        return Estimate {
            mean: f64::NAN,
            se: f64::NAN,
        };
    }
    let mean = series.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return Estimate { mean, se: f64::NAN };
    }
    let mut x = series.to_vec();
    let mut levels = Vec::new();
    while x.len() >= 16 {
        let m = x.len();
        let mu = x.iter().sum::<f64>() / m as f64;
        let var = x.iter().map(|v| (v - mu).powi(2)).sum::<f64>() / (m - 1) as f64;
        let se = (var / m as f64).sqrt();
        levels.push((se, se / (2.0 * (m - 1) as f64).sqrt()));
        x = x.chunks_exact(2).map(|p| 0.5 * (p[0] + p[1])).collect();
    }
    if levels.is_empty() {
        let var = series.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        return Estimate {
            mean,
            se: (var / n as f64).sqrt(),
        };
    }
    for w in levels.windows(2) {
        let ((se, err), (next, _)) = (w[0], w[1]);
        if next <= se + err {
            return Estimate {
                mean,
                se: se.max(next),
            };
        }
    }
    Estimate {
        mean,
        se: levels.iter().map(|l| l.0).fold(0.0, f64::max),
    }
}

/// Steady-shear viscosity and first normal-stress coefficient.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SteadyShear {
    pub eta_p: Estimate,
    pub psi_1: Estimate,
    /// Samples used (after the transient).
    pub samples: usize,
}

/// eta_p and Psi_1 from the series of sigma_13 and sigma_11 - sigma_33 at shear rate `rate`.
pub fn steady_shear(sigma13: &[f64], n1: &[f64], rate: f64) -> SteadyShear {
    let s = blocking(sigma13);
    let p = blocking(n1);
    SteadyShear {
        eta_p: Estimate {
            mean: s.mean / rate,
            se: s.se / rate.abs(),
        },
        psi_1: Estimate {
            mean: p.mean / (rate * rate),
            se: p.se / (rate * rate),
        },
        samples: sigma13.len(),
    }
}

/// Storage and loss moduli of an oscillatory run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Moduli {
    pub storage: Estimate,
    pub loss: Estimate,
    pub samples: usize,
    /// Whole periods covered by the samples used.
    pub periods: f64,
}

/// G' and G'' by least squares of sigma_13(t) = gamma0 [G' sin(w (t - start)) + G'' cos(w
/// (t - start))] over the samples with t >= t_min. The fit is linear in (G', G''): each
/// estimate is sum_i w_i sigma_i with w_i = (A^-1 b_i)_k (A the 2x2 normal matrix,
/// b_i = gamma0 (sin, cos)), so its error is that of sum_i w_i eps_i for the stress noise
/// eps; it is estimated by [`blocking`] on n w_i r_i with the residuals r_i of the fit,
/// which accounts for the correlation of the noise in time.
pub fn oscillatory_moduli(
    t: &[f64],
    sigma13: &[f64],
    gamma0: f64,
    omega: f64,
    start: f64,
    t_min: f64,
) -> Moduli {
    let pts: Vec<(f64, f64, f64)> = t
        .iter()
        .zip(sigma13)
        .filter(|(ti, _)| **ti >= t_min)
        .map(|(ti, s)| {
            let ph = omega * (ti - start);
            (gamma0 * ph.sin(), gamma0 * ph.cos(), *s)
        })
        .collect();
    let n = pts.len();
    let nan = Estimate {
        mean: f64::NAN,
        se: f64::NAN,
    };
    if n < 3 {
        return Moduli {
            storage: nan,
            loss: nan,
            samples: n,
            periods: 0.0,
        };
    }
    let (mut a11, mut a12, mut a22) = (0.0, 0.0, 0.0);
    for &(s, c, _) in &pts {
        a11 += s * s;
        a12 += s * c;
        a22 += c * c;
    }
    let det = a11 * a22 - a12 * a12;
    let inv = [[a22 / det, -a12 / det], [-a12 / det, a11 / det]];
    let weight = |k: usize, s: f64, c: f64| n as f64 * (inv[k][0] * s + inv[k][1] * c);
    let fit: Vec<f64> = (0..2)
        .map(|k| {
            pts.iter()
                .map(|&(s, c, y)| weight(k, s, c) * y)
                .sum::<f64>()
                / n as f64
        })
        .collect();
    // the error of sum_i w_i eps_i from the residuals r_i (the fit itself carries none)
    let estimate = |k: usize| {
        let z: Vec<f64> = pts
            .iter()
            .map(|&(s, c, y)| weight(k, s, c) * (y - fit[0] * s - fit[1] * c))
            .collect();
        Estimate {
            mean: fit[k],
            se: blocking(&z).se,
        }
    };
    let span = t
        .iter()
        .filter(|x| **x >= t_min)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(*x), b.max(*x))
        });
    Moduli {
        storage: estimate(0),
        loss: estimate(1),
        samples: n,
        periods: (span.1 - span.0) * omega / std::f64::consts::TAU,
    }
}

/// Pointwise mean and standard error over replicas of equal-length series (replicas are
/// independent, so the error is the spread over sqrt(R)).
pub fn replica_mean(replicas: &[Vec<f64>]) -> Vec<Estimate> {
    let len = replicas.iter().map(|v| v.len()).min().unwrap_or(0);
    let mut column = Vec::with_capacity(replicas.len());
    (0..len)
        .map(|i| {
            column.clear();
            column.extend(replicas.iter().map(|v| v[i]));
            independent_mean(&column)
        })
        .collect()
}

/// Mean and standard error (spread / sqrt(n)) of independent samples; the error is NaN
/// for fewer than two.
pub fn independent_mean(samples: &[f64]) -> Estimate {
    let n = samples.len();
    let mean = samples.iter().sum::<f64>() / n as f64;
    let se = if n > 1 {
        (samples.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / ((n - 1) * n) as f64).sqrt()
    } else {
        f64::NAN
    };
    Estimate { mean, se }
}

/// Green-Kubo shear viscosity from equilibrium series of off-diagonal stresses sampled
/// every `dt_sample`: eta = (V / k_B T) integral_0^t_cut <sigma(t) sigma(0)> dt (trapezoid over
/// lags), averaged over the given components (at equilibrium sigma_12, sigma_13 and sigma_23
/// each give eta). The error: the series is cut into `segments` consecutive pieces, each
/// gives its own estimate, and the standard error is their spread over sqrt(segments)
/// (segments much longer than t_cut are nearly independent).
pub fn green_kubo_viscosity(
    components: &[&[f64]],
    dt_sample: f64,
    volume: f64,
    kt: f64,
    t_cut: f64,
    segments: usize,
) -> Estimate {
    let lags = (t_cut / dt_sample).round() as usize;
    let n = components.iter().map(|c| c.len()).min().unwrap_or(0);
    let seg_len = n / segments.max(1);
    let mut values = Vec::with_capacity(segments);
    for k in 0..segments {
        let mut integral = 0.0;
        for comp in components {
            let x = &comp[k * seg_len..(k + 1) * seg_len];
            let mut c = vec![0.0; lags + 1];
            for (lag, cl) in c.iter_mut().enumerate() {
                let m = x.len().saturating_sub(lag);
                if m == 0 {
                    break;
                }
                *cl = (0..m).map(|i| x[i] * x[i + lag]).sum::<f64>() / m as f64;
            }
            let trap = c.iter().sum::<f64>() - 0.5 * (c[0] + c[lags]);
            integral += trap * dt_sample / components.len() as f64;
        }
        values.push(volume / kt * integral);
    }
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let var =
        values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (values.len() - 1).max(1) as f64;
    Estimate {
        mean,
        se: (var / values.len() as f64).sqrt(),
    }
}

/// The six series whose autocorrelations make G(t): the shear components s12, s13, s23 and
/// the normal differences s11 - s22, s11 - s33, s22 - s33 of a stress tensor.
pub fn green_kubo_channels(s: &[[f64; 3]; 3]) -> [f64; 6] {
    [
        s[0][1],
        s[0][2],
        s[1][2],
        s[0][0] - s[1][1],
        s[0][0] - s[2][2],
        s[1][1] - s[2][2],
    ]
}

/// G(t) on the correlator's lag grid and the model-free integrals of it.
#[derive(Clone, Debug, PartialEq)]
pub struct RelaxationModulus {
    /// Lag times [ns] (lag x the sampling interval).
    pub t: Vec<f64>,
    /// G(t) [amu nm^-1 ns^-2].
    pub g: Vec<f64>,
    /// eta0 = integral of G dt (trapezoid over the lag grid).
    pub eta0: f64,
    /// Psi1,0 = 2 integral of t G dt.
    pub psi1_0: f64,
}

/// The relaxation modulus from a correlator of the six [`green_kubo_channels`] sampled every
/// `dt_sample` [ns] in a cell of `volume` at k_B T = `kt`: the five-component estimator
/// G = V/(5 k_B T) sum over ab of <s_ab(t) s_ab(0)> + V/(30 k_B T) sum of <N(t) N(0)> over the
/// three differences (under isotropy <N N> = 4 <s_ab s_ab>, so both parts estimate the same G
/// and together use every traceless component) on every lag of the correlator
/// ([`crate::correlator::Correlator`]). The integrals run over the lags up to `t_cut` [ns]:
/// beyond a few relaxation times G is below its noise, whose integral grows without bound.
pub fn relaxation_modulus(
    c: &Correlation,
    dt_sample: f64,
    volume: f64,
    kt: f64,
    t_cut: f64,
) -> RelaxationModulus {
    let shear = volume / (5.0 * kt);
    let normal = volume / (30.0 * kt);
    let t: Vec<f64> = c.lags.iter().map(|&l| l as f64 * dt_sample).collect();
    let g: Vec<f64> = c
        .values
        .iter()
        .map(|v| shear * (v[0] + v[1] + v[2]) + normal * (v[3] + v[4] + v[5]))
        .collect();
    let (mut eta0, mut psi) = (0.0, 0.0);
    for k in (1..t.len()).take_while(|&k| t[k] <= t_cut) {
        let h = t[k] - t[k - 1];
        eta0 += 0.5 * h * (g[k] + g[k - 1]);
        psi += h * (t[k] * g[k] + t[k - 1] * g[k - 1]);
    }
    RelaxationModulus {
        t,
        g,
        eta0,
        psi1_0: psi,
    }
}

/// G'(w) and G''(w) from G(t) given at times `t` (ascending, from 0) by the i-Rheo transform
/// of a piecewise-linear G (Evans, Tassieri et al., PRE 80, 012501 (2009); RHEOLOGY-NOTES):
/// G*(w) = i w integral of G(t) e^(-i w t) dt = G(0) + sum_k s_k (e^(-i w t_k) - e^(-i w
/// t_k+1))/(i w) - G(t_N) e^(-i w t_N), s_k the slope on [t_k, t_k+1] and G = 0 after the last
/// point. With `oversample` > 1 the points are first joined by the natural cubic spline and
/// sampled `oversample` times per interval (on a single Maxwell mode on the p = 16, m = 2 lag
/// grid: errors ~1e-5 instead of ~0.4 %; a noisy G is better transformed as measured,
/// `oversample` = 1). Returns (G', G'') at each of `omegas`.
pub fn dynamic_moduli(t: &[f64], g: &[f64], omegas: &[f64], oversample: usize) -> Vec<(f64, f64)> {
    let (tt, gg) = if oversample > 1 && t.len() >= 3 {
        natural_spline_samples(t, g, oversample)
    } else {
        (t.to_vec(), g.to_vec())
    };
    omegas
        .iter()
        .map(|&w| {
            let (mut re, mut im) = (gg.first().copied().unwrap_or(0.0), 0.0);
            for k in 0..tt.len().saturating_sub(1) {
                let s = (gg[k + 1] - gg[k]) / (tt[k + 1] - tt[k]);
                // (e^(-i w a) - e^(-i w b)) / (i w) = [(sin(w b) - sin(w a)) + i (cos(w b) -
                // cos(w a))] / w
                let (sa, ca) = (w * tt[k]).sin_cos();
                let (sb, cb) = (w * tt[k + 1]).sin_cos();
                re += s * (sb - sa) / w;
                im += s * (cb - ca) / w;
            }
            if let (Some(&tn), Some(&gn)) = (tt.last(), gg.last()) {
                // the drop to 0 after the last point: - G(t_N) e^(-i w t_N)
                let (sn, cn) = (w * tn).sin_cos();
                re -= gn * cn;
                im += gn * sn;
            }
            (re, im)
        })
        .collect()
}

/// The natural cubic spline through (t, g), sampled `per` times per interval (and at the last
/// point).
fn natural_spline_samples(t: &[f64], g: &[f64], per: usize) -> (Vec<f64>, Vec<f64>) {
    let n = t.len();
    let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    // second derivatives M (M_0 = M_n-1 = 0) by the tridiagonal (Thomas) solve
    let (mut diag, mut rhs) = (vec![1.0; n], vec![0.0; n]);
    let mut upper = vec![0.0; n];
    let mut lower = vec![0.0; n];
    for k in 1..n - 1 {
        lower[k] = h[k - 1];
        diag[k] = 2.0 * (h[k - 1] + h[k]);
        upper[k] = h[k];
        rhs[k] = 6.0 * ((g[k + 1] - g[k]) / h[k] - (g[k] - g[k - 1]) / h[k - 1]);
    }
    for k in 1..n {
        let f = lower[k] / diag[k - 1];
        diag[k] -= f * upper[k - 1];
        rhs[k] -= f * rhs[k - 1];
    }
    let mut m = vec![0.0; n];
    m[n - 1] = rhs[n - 1] / diag[n - 1];
    for k in (0..n - 1).rev() {
        m[k] = (rhs[k] - upper[k] * m[k + 1]) / diag[k];
    }
    let (mut ts, mut gs) = (Vec::with_capacity(per * n), Vec::with_capacity(per * n));
    for k in 0..n - 1 {
        for i in 0..per {
            let x = t[k] + h[k] * i as f64 / per as f64;
            let (a, b) = ((t[k + 1] - x) / h[k], (x - t[k]) / h[k]);
            ts.push(x);
            gs.push(
                a * g[k]
                    + b * g[k + 1]
                    + ((a * a * a - a) * m[k] + (b * b * b - b) * m[k + 1]) * h[k] * h[k] / 6.0,
            );
        }
    }
    ts.push(t[n - 1]);
    gs.push(g[n - 1]);
    (ts, gs)
}

/// A discrete Maxwell spectrum G(t) = sum_i g_i e^(-t/tau_i), g_i >= 0.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MaxwellModes {
    pub tau: Vec<f64>,
    pub g: Vec<f64>,
}

impl MaxwellModes {
    /// G'(w) and G''(w) of the modes: sum g (w tau)^2/(1 + (w tau)^2), sum g w tau/(1 + (w tau)^2).
    pub fn moduli(&self, omega: f64) -> (f64, f64) {
        self.tau
            .iter()
            .zip(&self.g)
            .fold((0.0, 0.0), |(a, b), (t, g)| {
                let x = omega * t;
                (a + g * x * x / (1.0 + x * x), b + g * x / (1.0 + x * x))
            })
    }
}

/// Maxwell modes fitted to G(t) at times `t` (>= 0, ascending) by non-negative least squares
/// (Lawson and Hanson 1974) with the relaxation times fixed on a grid of `per_decade` a
/// decade from the first positive time to the last: the usual parsimonious alternative to the
/// i-Rheo transform, smooth by construction. The lags of a multiple-tau correlator are
/// spaced evenly in log t, so an unweighted fit weighs the decades alike. Modes fitted to 0
/// are dropped.
pub fn maxwell_modes(t: &[f64], g: &[f64], per_decade: usize) -> MaxwellModes {
    let pts: Vec<(f64, f64)> = t
        .iter()
        .zip(g)
        .filter(|(t, g)| **t >= 0.0 && t.is_finite() && g.is_finite())
        .map(|(t, g)| (*t, *g))
        .collect();
    let lo = pts.iter().map(|p| p.0).find(|t| *t > 0.0);
    let (Some(lo), Some(hi)) = (lo, pts.last().map(|p| p.0)) else {
        return MaxwellModes::default();
    };
    let decades = (hi / lo).log10().max(0.0);
    let n = ((decades * per_decade as f64).round() as usize + 1).min(pts.len().max(1));
    let tau: Vec<f64> = (0..n)
        .map(|i| {
            let f = if n > 1 {
                i as f64 / (n - 1) as f64
            } else {
                0.0
            };
            lo * 10f64.powf(decades * f)
        })
        .collect();
    let a: Vec<Vec<f64>> = pts
        .iter()
        .map(|(t, _)| tau.iter().map(|tau| (-t / tau).exp()).collect())
        .collect();
    let b: Vec<f64> = pts.iter().map(|p| p.1).collect();
    let x = nnls(&a, &b);
    let (tau, g) = tau
        .iter()
        .zip(&x)
        .filter(|(_, g)| **g > 0.0)
        .map(|(t, g)| (*t, *g))
        .unzip();
    MaxwellModes { tau, g }
}

/// min |A x - b| subject to x >= 0 (Lawson-Hanson active set; A as rows).
fn nnls(a: &[Vec<f64>], b: &[f64]) -> Vec<f64> {
    let n = a.first().map_or(0, |r| r.len());
    let mut x = vec![0.0; n];
    let mut passive = vec![false; n];
    let gradient = |x: &[f64]| -> Vec<f64> {
        let mut w = vec![0.0; n];
        for (row, bi) in a.iter().zip(b) {
            let r = bi - row.iter().zip(x).map(|(p, q)| p * q).sum::<f64>();
            for j in 0..n {
                w[j] += row[j] * r;
            }
        }
        w
    };
    let scale = b.iter().map(|v| v.abs()).fold(0.0, f64::max) * a.len() as f64;
    let tol = 1e-12 * scale.max(f64::MIN_POSITIVE);
    // the least-squares solution on the passive set (zeros elsewhere), by Householder QR of
    // those columns: the exponentials of neighbouring modes are nearly parallel, and the
    // normal equations would square their condition number
    let solve = |passive: &[bool]| -> Option<Vec<f64>> {
        let idx: Vec<usize> = (0..n).filter(|&j| passive[j]).collect();
        let cols: Vec<Vec<f64>> = idx
            .iter()
            .map(|&j| a.iter().map(|r| r[j]).collect())
            .collect();
        let z = least_squares(cols, b.to_vec())?;
        let mut out = vec![0.0; n];
        for (p, &i) in idx.iter().enumerate() {
            out[i] = z[p];
        }
        Some(out)
    };
    let mut excluded = vec![false; n];
    for _ in 0..4 * n.max(1) {
        let w = gradient(&x);
        let Some(j) = (0..n)
            .filter(|&j| !passive[j] && !excluded[j] && w[j] > tol)
            .max_by(|&p, &q| w[p].total_cmp(&w[q]))
        else {
            break;
        };
        passive[j] = true;
        loop {
            let Some(z) = solve(&passive) else {
                // a column dependent on the others to round-off: leave it out for good
                passive[j] = false;
                excluded[j] = true;
                break;
            };
            if (0..n).all(|i| !passive[i] || z[i] > 0.0) {
                x = z;
                break;
            }
            if z[j] <= 0.0 && x[j] == 0.0 {
                // round-off made the entering column's step non-positive: it cannot enter
                // (Lawson and Hanson's safeguard); leave it out for good
                passive[j] = false;
                excluded[j] = true;
                break;
            }
            let alpha = (0..n)
                .filter(|&i| passive[i] && z[i] <= 0.0)
                .map(|i| x[i] / (x[i] - z[i]))
                .fold(f64::INFINITY, f64::min);
            for i in 0..n {
                x[i] += alpha * (z[i] - x[i]);
                if passive[i] && x[i] <= 0.0 {
                    passive[i] = false;
                    x[i] = 0.0;
                }
            }
        }
    }
    x
}

/// min |C z - y| for the columns `cols` of C by Householder QR (`None` if a column is
/// dependent on those before it to 1e-13 of its norm).
fn least_squares(mut cols: Vec<Vec<f64>>, mut y: Vec<f64>) -> Option<Vec<f64>> {
    let k = cols.len();
    let m = y.len();
    let mut diag = vec![0.0; k];
    for c in 0..k {
        let norm0 = cols[c].iter().map(|v| v * v).sum::<f64>().sqrt();
        let tail = cols[c][c..].iter().map(|v| v * v).sum::<f64>().sqrt();
        if c >= m || tail <= 1e-13 * norm0.max(f64::MIN_POSITIVE) {
            return None;
        }
        let alpha = if cols[c][c] > 0.0 { -tail } else { tail };
        let mut v: Vec<f64> = cols[c][c..].to_vec();
        v[0] -= alpha;
        let vv = v.iter().map(|x| x * x).sum::<f64>();
        let reflect = |x: &mut [f64]| {
            let d = v.iter().zip(x.iter()).map(|(p, q)| p * q).sum::<f64>() * 2.0 / vv;
            for (xi, vi) in x.iter_mut().zip(&v) {
                *xi -= d * vi;
            }
        };
        for col in cols.iter_mut().skip(c + 1) {
            reflect(&mut col[c..]);
        }
        reflect(&mut y[c..]);
        diag[c] = alpha;
    }
    let mut z = vec![0.0; k];
    for c in (0..k).rev() {
        let s: f64 = (c + 1..k).map(|j| cols[j][c] * z[j]).sum();
        z[c] = (y[c] - s) / diag[c];
    }
    Some(z)
}

/// The inverse of a small symmetric positive definite matrix by Gauss-Jordan elimination
/// with partial pivoting (`None` if singular to 1e-12 of its largest diagonal element).
pub(crate) fn invert(mut a: Vec<Vec<f64>>) -> Option<Vec<Vec<f64>>> {
    let k = a.len();
    let mut inv: Vec<Vec<f64>> = (0..k)
        .map(|i| (0..k).map(|j| f64::from(u8::from(i == j))).collect())
        .collect();
    let scale = (0..k).map(|i| a[i][i].abs()).fold(0.0, f64::max);
    for c in 0..k {
        let p = (c..k).max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs()))?;
        if a[p][c].abs() <= 1e-12 * scale {
            return None;
        }
        a.swap(c, p);
        inv.swap(c, p);
        let d = a[c][c];
        for j in 0..k {
            a[c][j] /= d;
            inv[c][j] /= d;
        }
        for r in 0..k {
            if r != c {
                let f = a[r][c];
                if f != 0.0 {
                    for j in 0..k {
                        a[r][j] -= f * a[c][j];
                        inv[r][j] -= f * inv[c][j];
                    }
                }
            }
        }
    }
    Some(inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Maxwell mode G = exp(-t/lambda) (lambda = 100 samples) on the standard correlator's
    /// lag grid, against G' = (w l)^2/(1 + (w l)^2), G'' = w l/(1 + (w l)^2): piecewise
    /// linear within 1 % up to w lambda = 10 and G'' within 1.2 % at 30 (the notes' figures);
    /// oversampled 20x through the spline within 5e-5 up to 10 and 1e-4 at 30.
    #[test]
    fn the_moduli_of_a_maxwell_mode_come_out_of_its_relaxation() {
        let lambda = 100.0;
        let t: Vec<f64> = crate::correlator::Correlator::standard(1)
            .lag_grid()
            .iter()
            .map(|&l| l as f64)
            .collect();
        let g: Vec<f64> = t.iter().map(|x| (-x / lambda).exp()).collect();
        let wl = [0.01, 0.1, 1.0, 3.0, 10.0, 30.0];
        let omegas: Vec<f64> = wl.iter().map(|x| x / lambda).collect();
        for (over, tol_10, tol_30) in [(1, 1e-2, 1.2e-2), (20, 5e-5, 1e-4)] {
            let m = dynamic_moduli(&t, &g, &omegas, over);
            for (&x, &(gp, gpp)) in wl.iter().zip(&m) {
                let (want_p, want_pp) = (x * x / (1.0 + x * x), x / (1.0 + x * x));
                let tol = if x > 10.0 { tol_30 } else { tol_10 };
                assert!(
                    (gp / want_p - 1.0).abs() < tol && (gpp / want_pp - 1.0).abs() < tol,
                    "oversample {over}, w lambda {x}: G' {gp} vs {want_p}, G'' {gpp} vs {want_pp}"
                );
            }
        }
    }

    /// Isotropic synthetic stresses S = (Z + Z^T)/sqrt(2), every entry of Z an AR(1) series of
    /// correlation a^k (tau = 20 samples), V / k_B T = 1: then <s_ab s_ab> = a^k and <N N> =
    /// 4 a^k, so G(k) = a^k exactly (with the correlator's block bias at the long lags). G on
    /// the lags to 3 tau within 5 standard errors; eta0 and Psi1,0 to 10 tau within 5 times a
    /// bound on their errors (the lags' errors added as if fully correlated), eta0 also within
    /// 5 of its Zwanzig-Ailawadi error.
    #[test]
    fn the_five_component_modulus_of_isotropic_stresses_is_their_correlation() {
        use crate::correlator::Correlator;
        let tau = 20.0f64;
        let a = (-1.0 / tau).exp();
        let b = (1.0 - a * a).sqrt();
        let mut state = 7u64;
        let mut uniform = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let mut gauss =
            || (-2.0 * uniform().ln()).sqrt() * (std::f64::consts::TAU * uniform()).cos();
        let mut z = [[0.0f64; 3]; 3];
        let mut c = Correlator::standard(6);
        let n = 1 << 20;
        for _ in 0..n {
            for r in z.iter_mut() {
                for v in r.iter_mut() {
                    *v = a * *v + b * gauss();
                }
            }
            let s: [[f64; 3]; 3] = std::array::from_fn(|i| {
                std::array::from_fn(|j| (z[i][j] + z[j][i]) / std::f64::consts::SQRT_2)
            });
            c.add(&green_kubo_channels(&s));
        }
        let corr = c.correlation();
        let t_cut = 10.0 * tau;
        let m = relaxation_modulus(&corr, 1.0, 1.0, 1.0, t_cut);
        let (mut eta, mut psi, mut bound_eta, mut bound_psi) = (0.0, 0.0, 0.0, 0.0);
        let mut prev: Option<(f64, f64, f64)> = None;
        for (k, (&t, &g)) in m.t.iter().zip(&m.g).enumerate() {
            let level = if t < 16.0 {
                0
            } else {
                ((t as u64) / 16).ilog2() as usize + 1
            };
            let bl = 1i64 << level;
            let want = (-(bl - 1)..bl)
                .map(|d| (bl - d.abs()) as f64 * a.powi((t as i64 + d).unsigned_abs() as i32))
                .sum::<f64>()
                / (bl * bl) as f64;
            // one channel's error (the six average down: conservative)
            let se = ((1.0 + want * want) * (1.0 + 2.0 * tau) / corr.counts[k] as f64).sqrt();
            if t <= 3.0 * tau {
                assert!(
                    (g - want).abs() < 5.0 * se,
                    "t {t}: G {g} vs {want} (se {se})"
                );
            }
            if t <= t_cut {
                if let Some((t0, w0, s0)) = prev {
                    let h = t - t0;
                    eta += 0.5 * h * (want + w0);
                    psi += h * (t * want + t0 * w0);
                    bound_eta += 0.5 * h * (se + s0);
                    bound_psi += h * (t * se + t0 * s0);
                }
                prev = Some((t, want, se));
            }
        }
        assert!(
            (m.eta0 - eta).abs() < 5.0 * bound_eta,
            "eta0 {} vs {eta} ({bound_eta})",
            m.eta0
        );
        assert!(
            (m.psi1_0 - psi).abs() < 5.0 * bound_psi,
            "psi {} vs {psi} ({bound_psi})",
            m.psi1_0
        );
        // the integrals of the exponential: eta0 = tau, Psi1,0 = 2 tau^2, to a few per cent
        assert!((eta / tau - 1.0).abs() < 0.01, "{eta}");
        assert!((psi / (2.0 * tau * tau) - 1.0).abs() < 0.02, "{psi}");
        // and sharper, by the Zwanzig-Ailawadi error of a Green-Kubo integral cut at t_cut
        // from a run of T samples, eta0 sqrt(2 t_cut / T) for one channel (the six only
        // lower it): 5 of those are 10 % of eta0 here
        let za = tau * (2.0 * t_cut / n as f64).sqrt();
        assert!(
            (m.eta0 - eta).abs() < 5.0 * za,
            "eta0 {} vs {eta} ({za})",
            m.eta0
        );
    }
    use crate::noise::{Purpose, Streams};

    /// AR(1) x_{i+1} = phi x_i + sqrt(1 - phi^2) e_i has unit variance and integrated
    /// correlation (1 + phi)/(1 - phi), so the true standard error of the mean of n is
    /// sqrt((1 + phi)/((1 - phi) n)). Blocking recovers it: over 40 independent series the
    /// ratio of estimated to true error averages to 1 within 10 % (each estimate's own
    /// relative error is about 1/sqrt(2 x 16) at the plateau level, so the average of 40
    /// has about 3 %), and the true mean is covered by 2 s.e. in most series.
    #[test]
    fn blocking_recovers_the_error_of_a_correlated_series() {
        let (phi, n) = (0.9, 1 << 15);
        let true_se = ((1.0 + phi) / ((1.0 - phi) * n as f64)).sqrt();
        let st = Streams::new(3);
        let mut ratio = 0.0;
        let mut covered = 0;
        for k in 0..40 {
            let mut r = st.rng(Purpose::Validation, 9, k);
            let mut x = r.normal();
            let series: Vec<f64> = (0..n)
                .map(|_| {
                    x = phi * x + (1.0 - phi * phi).sqrt() * r.normal();
                    x
                })
                .collect();
            let e = blocking(&series);
            ratio += e.se / true_se / 40.0;
            if e.mean.abs() < 2.0 * e.se {
                covered += 1;
            }
        }
        assert!((ratio - 1.0).abs() < 0.1, "{ratio}");
        assert!(covered >= 33, "{covered}");
    }

    #[test]
    fn moduli_fit_recovers_g_prime_and_g_double_prime() {
        let (g0, w, start) = (0.5, 0.3, 2.0);
        let st = Streams::new(4);
        let mut r = st.rng(Purpose::Validation, 1, 1);
        let t: Vec<f64> = (0..20_000).map(|i| i as f64 * 0.05).collect();
        let s: Vec<f64> = t
            .iter()
            .map(|&ti| {
                let ph = w * (ti - start);
                g0 * (3.0 * ph.sin() + 1.5 * ph.cos()) + 0.2 * r.normal()
            })
            .collect();
        let m = oscillatory_moduli(&t, &s, g0, w, start, 10.0);
        // white noise of sd 0.2 over n = 19800 samples: se of G' ~ 0.2 sqrt(2/n)/gamma0
        for (est, want) in [(m.storage, 3.0), (m.loss, 1.5)] {
            assert!((est.mean - want).abs() < 4.0 * est.se, "{est:?}");
            assert!(est.se > 0.5 * 0.2 * (2.0 / 19800f64).sqrt() / g0);
            assert!(est.se < 2.0 * 0.2 * (2.0 / 19800f64).sqrt() / g0);
        }
        assert!((m.periods - (999.95 - 10.0) * 0.3 / std::f64::consts::TAU).abs() < 1e-9);
    }

    #[test]
    fn replica_mean_and_steady_shear_scale_by_the_rate() {
        let reps = vec![vec![1.0, 2.0], vec![3.0, 4.0]];
        let m = replica_mean(&reps);
        assert_eq!(m[0].mean, 2.0);
        assert!((m[1].se - 1.0).abs() < 1e-15);
        let ss = steady_shear(&[2.0; 64], &[8.0; 64], 2.0);
        assert_eq!(ss.eta_p.mean, 1.0);
        assert_eq!(ss.psi_1.mean, 2.0);
    }

    #[test]
    fn maxwell_modes_recover_a_two_mode_spectrum_on_the_correlator_s_lags() {
        // two modes a decade and a half apart on the p = 16, m = 2 lag grid, with 1e-4
        // relative noise, fitted with 8 modes a decade (none on 10 or 300)
        let c = crate::correlator::Correlator::standard(1);
        let lags = c.lag_grid();
        let t: Vec<f64> = lags
            .iter()
            .map(|&l| l as f64 * 0.5)
            .filter(|t| *t <= 3000.0)
            .collect();
        let exact = |t: f64| 2.0 * (-t / 10.0).exp() + 0.5 * (-t / 300.0).exp();
        let mut state = 7u64;
        let g: Vec<f64> = t
            .iter()
            .map(|&t| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                exact(t) + 1e-4 * 2.5 * u
            })
            .collect();
        let fit = maxwell_modes(&t, &g, 8);
        assert!(
            fit.g.iter().all(|g| *g > 0.0) && fit.g.len() >= 2,
            "{fit:?}"
        );
        let want = MaxwellModes {
            tau: vec![10.0, 300.0],
            g: vec![2.0, 0.5],
        };
        for w in [1e-3, 3e-3, 1e-2, 1e-1, 1.0] {
            let (a, b) = fit.moduli(w);
            let (x, y) = want.moduli(w);
            // modes off the grid are mixtures of its neighbours: measured within 1.5 % but
            // the terminal G' (~ sum g tau^2) at w tau_max = 0.3, 3.2 %
            let g1_tol = if w < 2e-3 { 0.04 } else { 0.02 };
            assert!(
                (a / x - 1.0).abs() < g1_tol && (b / y - 1.0).abs() < 0.02,
                "w {w}: {a} {b} vs {x} {y}"
            );
        }
    }

    #[test]
    fn nnls_keeps_coefficients_non_negative_and_matches_the_unconstrained_optimum_inside() {
        // b = A [1, 2]: the unconstrained optimum is feasible and found exactly
        let a = vec![vec![1.0, 0.0], vec![1.0, 1.0], vec![0.0, 1.0]];
        let x = nnls(&a, &[1.0, 3.0, 2.0]);
        assert!(
            (x[0] - 1.0).abs() < 1e-12 && (x[1] - 2.0).abs() < 1e-12,
            "{x:?}"
        );
        // b pulls x1 negative: it is held at 0 and x0 is the 1-D optimum
        let x = nnls(&a, &[1.0, 1.0, -2.0]);
        assert_eq!(x[1], 0.0);
        assert!((x[0] - 1.0).abs() < 1e-12, "{x:?}");
    }
}
