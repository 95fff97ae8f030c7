//! The `[analysis]` of a run: rheology from the stress series after a transient (paper eqs.
//! 8.9, 8.10; PHYSICS-NOTES sec. 7), with the errors of `selm_core::rheology`, and the
//! extension moments <z z^T> of the bonds (fig. 8.2). Steady shear gives eta_p and Psi_1,
//! oscillatory shear G' and G''; every run gives the stress and moment averages.

use selm_core::rheology::{blocking, oscillatory_moduli, steady_shear, Estimate};
use selm_core::stress::{voigt, Stress};
use selm_core::{Observables, ShearProtocol};

/// Samples kept after the transient.
pub struct Analysis {
    protocol: ShearProtocol,
    t_min: f64,
    time: Vec<f64>,
    /// Voigt components of the total stress per sample.
    stress: Vec<[f64; 6]>,
    /// Voigt components of the mean bond extension r r^T per sample.
    extension: Vec<[f64; 6]>,
}

fn est(e: Estimate) -> serde_json::Value {
    serde_json::json!({"mean": e.mean, "se": e.se})
}

impl Analysis {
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

    /// The samples kept so far (what a checkpoint stores).
    pub fn samples(&self) -> crate::checkpoint::Samples {
        (
            self.time.clone(),
            self.stress.clone(),
            self.extension.clone(),
        )
    }

    /// Continues from a checkpoint's samples.
    pub fn restore(&mut self, (time, stress, extension): crate::checkpoint::Samples) {
        self.time = time;
        self.stress = stress;
        self.extension = extension;
    }

    pub fn record(&mut self, o: &Observables, s: &Stress) {
        if o.time < self.t_min {
            return;
        }
        self.time.push(o.time);
        self.stress.push(voigt(&s.total));
        self.extension.push(voigt(&o.extension));
    }

    /// The results as JSON (errors are one standard error, by blocking).
    pub fn results(&self) -> serde_json::Value {
        let names = ["xx", "yy", "zz", "xy", "xz", "yz"];
        let column = |v: &[[f64; 6]], c: usize| v.iter().map(|x| x[c]).collect::<Vec<f64>>();
        let mean_of = |v: &[[f64; 6]]| -> serde_json::Value {
            names
                .iter()
                .enumerate()
                .map(|(c, n)| (n.to_string(), est(blocking(&column(v, c)))))
                .collect::<serde_json::Map<_, _>>()
                .into()
        };
        let mut out = serde_json::json!({
            "from_time": self.t_min,
            "samples": self.time.len(),
            "stress": mean_of(&self.stress),
            "extension_moments": mean_of(&self.extension),
            "errors": "one standard error; Flyvbjerg-Petersen blocking of the time series",
        });
        if self.time.len() < 16 {
            out["warning"] = serde_json::json!(
                "fewer than 16 samples after the transient: lengthen the run or sample stress more often"
            );
        }
        match self.protocol {
            ShearProtocol::Steady { rate, .. } => {
                let s13 = column(&self.stress, 4);
                let n1: Vec<f64> = self.stress.iter().map(|v| v[0] - v[2]).collect();
                let r = steady_shear(&s13, &n1, rate);
                out["eta_p"] = est(r.eta_p);
                out["psi_1"] = est(r.psi_1);
            }
            ShearProtocol::Oscillatory {
                amplitude,
                omega,
                start,
            } => {
                let m = oscillatory_moduli(
                    &self.time,
                    &column(&self.stress, 4),
                    amplitude,
                    omega,
                    start,
                    self.t_min,
                );
                out["storage_modulus"] = est(m.storage);
                out["loss_modulus"] = est(m.loss);
                out["periods"] = serde_json::json!(m.periods);
            }
            ShearProtocol::None => {}
        }
        out
    }
}
