//! The `[analysis]` of a run, for every front end: the samples of the total stress and of
//! the bond extension moments <z z^T> (fig. 8.2) kept after a transient, and at the end the
//! rheology of [`crate::rheology`] on them (paper eqs. 8.9, 8.10; PHYSICS-NOTES sec. 7):
//! steady shear gives eta_p and Psi_1, oscillatory shear G' and G''; every run gives the
//! averages of the stress and the moments with their blocking errors.

use crate::rheology::{blocking, oscillatory_moduli, steady_shear, Estimate, Moduli, SteadyShear};
use crate::shear::ShearProtocol;
use crate::sim::Observables;
use crate::stress::{voigt, Stress};

/// The samples an analysis keeps (what a checkpoint stores): times, the Voigt components
/// of the total stress and of the mean bond extension r r^T.
pub type Samples = (Vec<f64>, Vec<[f64; 6]>, Vec<[f64; 6]>);

/// Samples kept after the transient.
#[derive(Clone, Debug)]
pub struct Analysis {
    protocol: ShearProtocol,
    t_min: f64,
    time: Vec<f64>,
    stress: Vec<[f64; 6]>,
    extension: Vec<[f64; 6]>,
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
            ShearProtocol::Steady { start, .. } | ShearProtocol::Oscillatory { start, .. } => start,
        };
        Analysis {
            protocol,
            t_min: start + transient,
            time: Vec::new(),
            stress: Vec::new(),
            extension: Vec::new(),
        }
    }

    /// The samples kept so far.
    pub fn samples(&self) -> Samples {
        (
            self.time.clone(),
            self.stress.clone(),
            self.extension.clone(),
        )
    }

    /// Continues from a checkpoint's samples.
    pub fn restore(&mut self, (time, stress, extension): Samples) {
        self.time = time;
        self.stress = stress;
        self.extension = extension;
    }

    /// Takes one record (left out before the transient ends).
    pub fn record(&mut self, o: &Observables, s: &Stress) {
        if o.time < self.t_min {
            return;
        }
        self.time.push(o.time);
        self.stress.push(voigt(&s.total));
        self.extension.push(voigt(&o.extension));
    }

    /// The rheology of the samples so far.
    pub fn results(&self) -> AnalysisResults {
        let column = |v: &[[f64; 6]], c: usize| v.iter().map(|x| x[c]).collect::<Vec<f64>>();
        let mean_of = |v: &[[f64; 6]]| std::array::from_fn(|c| blocking(&column(v, c)));
        let (mut steady, mut oscillatory) = (None, None);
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
            ShearProtocol::None => {}
        }
        AnalysisResults {
            from_time: self.t_min,
            samples: self.time.len(),
            stress: mean_of(&self.stress),
            extension_moments: mean_of(&self.extension),
            steady,
            oscillatory,
        }
    }
}
