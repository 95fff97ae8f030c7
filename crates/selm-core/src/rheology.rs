//! Rheology from stress time series (paper eqs. 8.9, 8.10, 8.24; PHYSICS-NOTES sec. 7), with
//! standard errors that account for time correlation:
//! - [`blocking`]: the mean of a correlated series and its standard error by
//!   Flyvbjerg-Petersen blocking (pairwise averaging until the error estimate stops
//!   growing);
//! - [`steady_shear`]: eta_p = <sigma_13>/gamma_dot and Psi_1 = <sigma_11 - sigma_33>/gamma_dot^2;
//! - [`oscillatory_moduli`]: G' and G'' by the least-squares fit
//!   sigma_13(t) = gamma0 [G' sin(w t) + G'' cos(w t)] after a transient;
//! - [`replica_mean`]: a time-dependent response (eta_p(t)) averaged over replicas;
//! - [`green_kubo_viscosity`]: eta_p = (V / k_B T) integral of <sigma_xy(t) sigma_xy(0)>.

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

#[cfg(test)]
mod tests {
    use super::*;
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
}
