//! The `[analysis]` of a run, for every front end: the samples of the total stress and of
//! the bond extension moments <z z^T> (fig. 8.2) kept after a transient, and at the end the
//! rheology of [`crate::rheology`] on them (paper eqs. 8.9, 8.10; PHYSICS-NOTES sec. 7):
//! steady shear gives eta_p and Psi_1, oscillatory shear G' and G''; every run gives the
//! averages of the stress and the moments with their blocking errors. With a Green-Kubo
//! plan it also feeds the stress every `every` steps into a multiple-tau
//! [`crate::correlator::Correlator`] and gives G(t) by the five-component estimator, eta0,
//! Psi1,0 and G'(w), G''(w) ([`crate::rheology::relaxation_modulus`],
//! [`crate::rheology::dynamic_moduli`], and a Maxwell-mode fit,
//! [`crate::rheology::maxwell_modes`]). Under a schedule each segment has its own analysis
//! ([`crate::segments`]: start-up, cessation, step relaxation, LAOS), and creep its compliance
//! J(t) and recovery.

use crate::correlator::Correlator;
use crate::rheology::{
    blocking, dynamic_moduli, green_kubo_channels, maxwell_modes, oscillatory_moduli,
    relaxation_modulus, steady_shear, Estimate, MaxwellModes, Moduli, SteadyShear,
};
use crate::segments::{self, SegmentAnalysis};
use crate::shear::ShearProtocol;
use crate::sim::Observables;
use crate::stress::{voigt, Stress};

/// The samples an analysis keeps (what a checkpoint stores): times, the Voigt components
/// of the total stress and of the mean bond extension r r^T, and under stress control the
/// (strain, rate) of each (empty otherwise: the protocol's closed form has them).
pub type Samples = (Vec<f64>, Vec<[f64; 6]>, Vec<[f64; 6]>, Vec<[f64; 2]>);

/// What a run's `[analysis]` asks for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnalysisPlan {
    /// Samples before the shear's start plus this [ns] are left out.
    pub transient: f64,
    /// G(t) by Green-Kubo, if asked for.
    pub green_kubo: Option<GreenKuboPlan>,
}

/// Green-Kubo: the stress sampled every `every` steps (after the transient) into the
/// standard correlator; G integrated up to `t_cut` [ns] (default: G's first zero, where its
/// noise starts to dominate).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GreenKuboPlan {
    pub every: u64,
    pub t_cut: Option<f64>,
}

/// The Green-Kubo part of an analysis: the correlator and what converts it.
#[derive(Clone, Debug)]
struct GreenKuboRecorder {
    plan: GreenKuboPlan,
    correlator: Correlator,
    /// The sampling interval [ns], the cell volume [nm^3] and k_B T.
    dt_sample: f64,
    volume: f64,
    kt: f64,
}

/// G(t) and what follows from it (RHEOLOGY-NOTES "Analyses").
#[derive(Clone, Debug, PartialEq)]
pub struct GreenKubo {
    /// Lag times [ns], G(t) [amu nm^-1 ns^-2] and the products behind each value.
    pub t: Vec<f64>,
    pub g: Vec<f64>,
    pub counts: Vec<u64>,
    /// The integrals' cut [ns] (given, or G's first zero).
    pub t_cut: f64,
    /// eta0 = integral of G and Psi1,0 = 2 integral of t G, to t_cut.
    pub eta0: f64,
    pub psi1_0: f64,
    /// G'(w), G''(w) [amu nm^-1 ns^-2] at omega [rad/ns] (5 a decade from 1/t_max to
    /// 1/dt_sample), by the i-Rheo transform of G on the lags to t_cut.
    pub omega: Vec<f64>,
    pub storage: Vec<f64>,
    pub loss: Vec<f64>,
    /// The Maxwell modes fitted to G on the lags to t_cut (NNLS, 8 relaxation times a
    /// decade) and their G'(w), G''(w) at the same omega.
    pub maxwell: MaxwellModes,
    pub storage_maxwell: Vec<f64>,
    pub loss_maxwell: Vec<f64>,
}

impl GreenKuboRecorder {
    fn results(&self) -> GreenKubo {
        let corr = self.correlator.correlation();
        let m = relaxation_modulus(&corr, self.dt_sample, self.volume, self.kt, f64::INFINITY);
        let t_cut = self.plan.t_cut.unwrap_or_else(|| {
            m.t.iter()
                .zip(&m.g)
                .find(|(_, g)| **g <= 0.0)
                .map_or(m.t.last().copied().unwrap_or(0.0), |(t, _)| *t)
        });
        let cut = relaxation_modulus(&corr, self.dt_sample, self.volume, self.kt, t_cut);
        let keep = m.t.iter().take_while(|t| **t <= t_cut).count();
        let t_max = m.t.get(keep.saturating_sub(1)).copied().unwrap_or(0.0);
        let mut omega = Vec::new();
        if t_max > 0.0 {
            let (lo, hi) = ((1.0 / t_max).log10(), (1.0 / self.dt_sample).log10());
            let n = ((hi - lo) * 5.0).ceil().max(1.0) as usize;
            omega = (0..=n)
                .map(|k| 10f64.powf(lo + (hi - lo) * k as f64 / n as f64))
                .collect();
        }
        let moduli = dynamic_moduli(&m.t[..keep], &m.g[..keep], &omega, 1);
        let maxwell = maxwell_modes(&m.t[..keep], &m.g[..keep], 8);
        let fitted: Vec<(f64, f64)> = omega.iter().map(|w| maxwell.moduli(*w)).collect();
        GreenKubo {
            t: m.t,
            g: m.g,
            counts: corr.counts,
            t_cut,
            eta0: cut.eta0,
            psi1_0: cut.psi1_0,
            omega,
            storage: moduli.iter().map(|x| x.0).collect(),
            loss: moduli.iter().map(|x| x.1).collect(),
            storage_maxwell: fitted.iter().map(|x| x.0).collect(),
            loss_maxwell: fitted.iter().map(|x| x.1).collect(),
            maxwell,
        }
    }
}

/// Samples kept after the transient.
#[derive(Clone, Debug)]
pub struct Analysis {
    protocol: ShearProtocol,
    t_min: f64,
    time: Vec<f64>,
    stress: Vec<[f64; 6]>,
    extension: Vec<[f64; 6]>,
    /// (strain, rate) of each sample, under stress control only.
    shear: Vec<[f64; 2]>,
    green_kubo: Option<GreenKuboRecorder>,
}

/// What an analysis finds (errors are one standard error, by blocking).
#[derive(Clone, Debug, PartialEq)]
pub struct AnalysisResults {
    /// Samples before this time are left out: the shear's start plus the transient [ns].
    pub from_time: f64,
    pub samples: usize,
    /// The mean total stress, Voigt order (xx, yy, zz, xy, xz, yz).
    pub stress: [Estimate; 6],
    /// The mean bond extension moments, Voigt order.
    pub extension_moments: [Estimate; 6],
    /// Under steady shear: eta_p and Psi_1.
    pub steady: Option<SteadyShear>,
    /// Under oscillatory shear: G' and G''.
    pub oscillatory: Option<Moduli>,
    /// With a Green-Kubo plan: G(t) and what follows.
    pub green_kubo: Option<GreenKubo>,
    /// Under a schedule: each segment's analysis ([`crate::segments`]).
    pub segments: Vec<SegmentAnalysis>,
}

impl AnalysisResults {
    /// Fewer samples than this after the transient make the errors unreliable.
    pub const FEW_SAMPLES: usize = 16;
}

impl Analysis {
    /// An analysis of a run under `protocol` that leaves out the `transient` [ns] after the
    /// shear's start.
    pub fn new(protocol: ShearProtocol, transient: f64) -> Self {
        let start = match protocol {
            ShearProtocol::None => 0.0,
            ShearProtocol::Schedule(s) => s.start(),
            ShearProtocol::Creep(c) => c.start,
            ShearProtocol::Function { start, .. } => start,
            ShearProtocol::Steady { start, .. } | ShearProtocol::Oscillatory { start, .. } => start,
        };
        Analysis {
            protocol,
            t_min: start + transient,
            time: Vec::new(),
            stress: Vec::new(),
            extension: Vec::new(),
            shear: Vec::new(),
            green_kubo: None,
        }
    }

    /// The analysis a plan asks for, of a run with time step `dt` [ns] in a cell of
    /// `volume` [nm^3] at k_B T = `kt`.
    pub fn planned(
        protocol: ShearProtocol,
        plan: &AnalysisPlan,
        dt: f64,
        volume: f64,
        kt: f64,
    ) -> Self {
        let mut a = Analysis::new(protocol, plan.transient);
        a.green_kubo = plan.green_kubo.map(|g| GreenKuboRecorder {
            plan: g,
            correlator: Correlator::standard(6),
            dt_sample: dt * g.every as f64,
            volume,
            kt,
        });
        a
    }

    /// The steps between Green-Kubo samples (0: none).
    pub fn green_kubo_every(&self) -> u64 {
        self.green_kubo.as_ref().map_or(0, |g| g.plan.every)
    }

    /// Takes one Green-Kubo sample of the total stress at `time` (left out before the
    /// transient ends).
    pub fn record_green_kubo(&mut self, time: f64, s: &Stress) {
        if time < self.t_min {
            return;
        }
        if let Some(g) = self.green_kubo.as_mut() {
            g.correlator.add(&green_kubo_channels(&s.total));
        }
    }

    /// The correlator's state (what a checkpoint stores), if there is one.
    pub fn green_kubo_state(&self) -> Option<Vec<u64>> {
        self.green_kubo.as_ref().map(|g| g.correlator.state())
    }

    /// Continues the correlator from a checkpoint's state.
    pub fn restore_green_kubo(&mut self, state: &[u64]) -> Result<(), String> {
        if let Some(g) = self.green_kubo.as_mut() {
            let c = Correlator::restored(state)?;
            if c.channels() != 6 {
                return Err("the checkpoint's correlator is not the stress's".into());
            }
            g.correlator = c;
        }
        Ok(())
    }

    /// The times and Voigt total stresses of the samples kept so far (borrowed).
    pub fn stress_records(&self) -> (&[f64], &[[f64; 6]]) {
        (&self.time, &self.stress)
    }

    /// The samples kept so far.
    pub fn samples(&self) -> Samples {
        (
            self.time.clone(),
            self.stress.clone(),
            self.extension.clone(),
            self.shear.clone(),
        )
    }

    /// Continues from a checkpoint's samples.
    pub fn restore(&mut self, (time, stress, extension, shear): Samples) {
        self.time = time;
        self.stress = stress;
        self.extension = extension;
        self.shear = shear;
    }

    /// Takes one record (left out before the transient ends).
    pub fn record(&mut self, o: &Observables, s: &Stress) {
        if o.time < self.t_min {
            return;
        }
        self.time.push(o.time);
        self.stress.push(voigt(&s.total));
        self.extension.push(voigt(&o.extension));
        if matches!(self.protocol, ShearProtocol::Creep(_)) {
            self.shear.push([o.strain, o.shear_rate]);
        }
    }

    /// The rheology of the samples so far.
    pub fn results(&self) -> AnalysisResults {
        let column = |v: &[[f64; 6]], c: usize| v.iter().map(|x| x[c]).collect::<Vec<f64>>();
        let mean_of = |v: &[[f64; 6]]| std::array::from_fn(|c| blocking(&column(v, c)));
        let (mut steady, mut oscillatory, mut segments) = (None, None, Vec::new());
        match self.protocol {
            ShearProtocol::Steady { rate, .. } => {
                let n1: Vec<f64> = self.stress.iter().map(|v| v[0] - v[2]).collect();
                steady = Some(steady_shear(&column(&self.stress, 4), &n1, rate));
            }
            ShearProtocol::Oscillatory {
                amplitude,
                omega,
                start,
            } => {
                oscillatory = Some(oscillatory_moduli(
                    &self.time,
                    &column(&self.stress, 4),
                    amplitude,
                    omega,
                    start,
                    self.t_min,
                ));
            }
            ShearProtocol::Schedule(ref s) => {
                segments = segments::analyse(s.segments(), s.start(), &self.time, &self.stress);
            }
            ShearProtocol::Creep(ref c) => {
                segments = segments::creep(c, &self.time, &self.shear);
            }
            // a function's strain has no segments to analyse; its averages and Green-Kubo
            ShearProtocol::None | ShearProtocol::Function { .. } => {}
        }
        AnalysisResults {
            from_time: self.t_min,
            samples: self.time.len(),
            stress: mean_of(&self.stress),
            extension_moments: mean_of(&self.extension),
            steady,
            oscillatory,
            green_kubo: self.green_kubo.as_ref().map(GreenKuboRecorder::results),
            segments,
        }
    }
}
