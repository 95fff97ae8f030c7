//! summary.json: what a run was (the case as read, its hash and seed, the build, the host,
//! the regime, scheme, kernel and threads), how it ended (status, error, steps, time,
//! the frame's shear state, the last observables, the guards' warnings), what it cost (wall
//! time per step and per stage), its `[analysis]` and the files it wrote.

use crate::atomic::write_atomic;
use crate::case::Case;
use anyhow::Result;
use selm_core::analysis::AnalysisResults;
use selm_core::rheology::Estimate;
use selm_core::segments::{SegmentAnalysis, SegmentResult, Series};
use selm_core::shear::Segment;
use selm_core::{GuardKind, GuardWarning, Observables, ShearProtocol, Simulation};
use std::path::Path;

/// How a run ended and what it did, for [`run_summary`].
pub struct RunReport<'a> {
    pub case: &'a Case,
    /// Where the case came from (a path, or the embedded default).
    pub source: &'a str,
    pub hash: &'a str,
    /// "completed", "interrupted" or "stopped".
    pub status: &'a str,
    pub error: Option<String>,
    pub steps_requested: u64,
    /// The last step whose state was valid.
    pub steps_completed: u64,
    pub resumed_from_step: Option<u64>,
    /// Steps this invocation made, and its wall time [s].
    pub this_run: u64,
    pub wall_seconds: f64,
    /// The last state's observables (`None` after a stop).
    pub last: Option<&'a Observables>,
    /// The guards' warnings reported in full.
    pub warnings: &'a [GuardWarning],
    pub analysis: serde_json::Value,
    /// The files written.
    pub outputs: Vec<String>,
}

/// summary.json's content for a run of `sim`.
pub fn run_summary(r: &RunReport<'_>, sim: &Simulation) -> Result<serde_json::Value> {
    let per_step = |d: f64| {
        if r.this_run > 0 {
            d / r.this_run as f64
        } else {
            0.0
        }
    };
    let timers = sim.timers();
    let breakdown: serde_json::Map<String, serde_json::Value> = selm_core::timers::Stage::ALL
        .iter()
        .map(|s| {
            (
                s.name().to_string(),
                serde_json::json!(per_step(timers.get(*s).as_secs_f64())),
            )
        })
        .collect();
    Ok(serde_json::json!({
        "selm_version": env!("CARGO_PKG_VERSION"),
        "git_commit": env!("SELM_GIT_COMMIT"),
        "host": crate::host::host_name(),
        "units": selm_core::units::UNIT_SYSTEM,
        "status": r.status,
        "error": r.error,
        "case_source": r.source,
        "case_hash": r.hash,
        "case": serde_json::to_value(r.case)?,
        "seed": r.case.seed,
        "regime": sim.params().regime.name(),
        "scheme": sim.scheme_name(),
        "drift": sim.params().drift.name(),
        "kernel": sim.params().kernel.name(),
        "threads": rayon::current_num_threads(),
        "particles": sim.positions().len(),
        "steps_requested": r.steps_requested,
        "steps_completed": r.steps_completed,
        "resumed_from_step": r.resumed_from_step,
        "time": sim.time(),
        "shear": shear_json(sim),
        "wall_seconds": r.wall_seconds,
        "seconds_per_step": per_step(r.wall_seconds),
        "stage_seconds_per_step": breakdown,
        "final": r.last.map_or(serde_json::Value::Null, observables_json),
        "broken_tuples": sim.observables().broken,
        "guard_warnings": {
            "counts": GuardKind::ALL
                .iter()
                .map(|k| (k.name().to_string(), serde_json::json!(sim.warning_count(*k))))
                .collect::<serde_json::Map<_, _>>(),
            "first": r.warnings.iter().map(|w| serde_json::json!({
                "step": w.step, "time": w.time, "kind": w.kind.name(), "message": w.message
            })).collect::<Vec<_>>(),
        },
        "analysis": r.analysis,
        "outputs": r.outputs,
    }))
}

fn estimate(e: Estimate) -> serde_json::Value {
    serde_json::json!({"mean": e.mean, "se": e.se})
}

/// An `[analysis]`'s results as summary.json holds them (errors: one standard error).
pub fn analysis_json(r: &AnalysisResults) -> serde_json::Value {
    let names = ["xx", "yy", "zz", "xy", "xz", "yz"];
    let six = |v: &[Estimate; 6]| -> serde_json::Value {
        names
            .iter()
            .zip(v)
            .map(|(n, e)| (n.to_string(), estimate(*e)))
            .collect::<serde_json::Map<_, _>>()
            .into()
    };
    let mut out = serde_json::json!({
        "from_time": r.from_time,
        "samples": r.samples,
        "stress": six(&r.stress),
        "extension_moments": six(&r.extension_moments),
        "errors": "one standard error; Flyvbjerg-Petersen blocking of the time series",
    });
    if r.samples < AnalysisResults::FEW_SAMPLES {
        out["warning"] = serde_json::json!(format!(
            "fewer than {} samples after the transient: lengthen the run or sample stress more \
             often",
            AnalysisResults::FEW_SAMPLES
        ));
    }
    if let Some(s) = &r.steady {
        out["eta_p"] = estimate(s.eta_p);
        out["psi_1"] = estimate(s.psi_1);
    }
    if let Some(m) = &r.oscillatory {
        out["storage_modulus"] = estimate(m.storage);
        out["loss_modulus"] = estimate(m.loss);
        out["periods"] = serde_json::json!(m.periods);
    }
    if let Some(g) = &r.green_kubo {
        out["green_kubo"] = serde_json::json!({
            "t": g.t,
            "g": g.g,
            "products": g.counts,
            "t_cut": g.t_cut,
            "eta0": g.eta0,
            "psi1_0": g.psi1_0,
            "omega": g.omega,
            "storage_modulus": g.storage,
            "loss_modulus": g.loss,
            "maxwell": {
                "tau": g.maxwell.tau,
                "g": g.maxwell.g,
                "storage_modulus": g.storage_maxwell,
                "loss_modulus": g.loss_maxwell,
                "fit": "non-negative least squares of G on the lags to t_cut, 8 relaxation \
                        times a decade",
            },
            "estimator": "G = V/(5 kT) sum <s_ab(t) s_ab(0)> + V/(30 kT) sum <N(t) N(0)>; \
                          multiple-tau correlator p = 16, m = 2; integrals to t_cut",
        });
    }
    if !r.segments.is_empty() {
        out["segments"] = r.segments.iter().map(segment_json).collect();
    }
    out
}

fn series_json(name: &str, s: &Series) -> serde_json::Value {
    serde_json::json!({"t": s.t, name: s.value})
}

/// One schedule segment's analysis ([`selm_core::segments`]).
pub fn segment_json(a: &SegmentAnalysis) -> serde_json::Value {
    use serde_json::json;
    let mut v = json!({
        "index": a.index,
        "type": a.kind,
        "t_begin": a.t_begin,
        "t_end": a.t_end,
        "samples": a.samples,
    });
    if let Some(note) = &a.note {
        v["note"] = json!(note);
    }
    let Some(result) = &a.result else {
        return v;
    };
    let e = |x: &Estimate| estimate(*x);
    v["analysis"] = match result {
        SegmentResult::StartUp(u) => json!({
            "kind": "start-up",
            "rate": u.rate,
            "eta_plus": series_json("eta_plus", &u.eta_plus),
            "psi1_plus": series_json("psi1_plus", &u.psi1_plus),
            "eta_steady": e(&u.eta_steady),
            "psi1_steady": e(&u.psi1_steady),
            "overshoot": {"ratio": u.overshoot, "t": u.t_peak, "strain": u.strain_peak},
        }),
        SegmentResult::Cessation(c) => json!({
            "kind": "cessation",
            "rate": c.rate,
            "eta_minus": series_json("eta_minus", &c.eta_minus),
            "psi1_minus": series_json("psi1_minus", &c.psi1_minus),
        }),
        SegmentResult::StepRelaxation(r) => json!({
            "kind": "step relaxation",
            "strain": r.strain,
            "jump_modulus": r.jump_modulus,
            "jump_normal": r.jump_normal,
            "modulus": series_json("g", &r.modulus),
            "first_normal_over_strain2": series_json("n1", &r.first_normal),
            "lodge_meissner": e(&r.lodge_meissner),
            "window": r.window,
            "integral": e(&r.integral),
            "damping": r.damping.as_ref().map(e),
        }),
        SegmentResult::Creep(c) => json!({
            "kind": "creep",
            "stress": c.stress,
            "compliance": series_json("j", &c.compliance),
            "rate": e(&c.rate),
            "viscosity": e(&c.viscosity),
        }),
        SegmentResult::Recovery(r) => json!({
            "kind": "recovery",
            "stress": r.stress,
            "recoil_compliance": series_json("j_r", &r.recoil),
            "recoverable_compliance": e(&r.recoverable),
        }),
        SegmentResult::Laos(l) => {
            let list = |v: &[Estimate]| v.iter().map(e).collect::<Vec<_>>();
            json!({
                "kind": "LAOS",
                "amplitude": l.amplitude,
                "omega": l.omega,
                "cycles": l.cycles,
                "harmonics": l.harmonics.iter().map(|h| json!({
                    "n": h.n,
                    "storage": e(&h.storage),
                    "loss": e(&h.loss),
                    "relative_intensity": e(&h.relative_intensity),
                })).collect::<Vec<_>>(),
                "q": e(&l.q),
                "chebyshev_elastic": list(&l.e),
                "chebyshev_viscous": list(&l.v),
                "g_m": e(&l.g_m),
                "g_l": e(&l.g_l),
                "eta_m": e(&l.eta_m),
                "eta_l": e(&l.eta_l),
                "s": e(&l.s),
                "t": e(&l.t),
                "n1_mean": e(&l.n1_mean),
                "n1_sin2": e(&l.n1_sin2),
                "n1_cos2": e(&l.n1_cos2),
                "n1_sin1": e(&l.n1_sin1),
                "n1_cos1": e(&l.n1_cos1),
            })
        }
    };
    v
}

/// Writes `summary.json` atomically.
pub fn write_summary(dir: &Path, value: &serde_json::Value) -> Result<()> {
    write_summary_as(dir, "summary.json", value)
}

/// Writes pretty JSON to `dir/name` atomically.
pub fn write_summary_as(dir: &Path, name: &str, value: &serde_json::Value) -> Result<()> {
    let mut bytes = serde_json::to_vec_pretty(value)?;
    bytes.push(b'\n');
    write_atomic(&dir.join(name), &bytes)
}

pub fn observables_json(o: &Observables) -> serde_json::Value {
    serde_json::json!({
        "step": o.step,
        "time": o.time,
        "strain": o.strain,
        "shear_rate": o.shear_rate,
        "frame_strain": o.frame_strain,
        "remaps": o.remaps,
        "potential_energy": o.potential_energy,
        "energy_per_particle_kT": o.energy_per_particle_kt,
        "bonds": o.bonds.count,
        "mean_bond_length_sq": o.bonds.mean_length_sq,
        "max_bond_ratio": o.bonds.max_ratio,
        "msd": o.msd,
        "extension_moments": o.extension,
        "broken_tuples": o.broken,
        "fluid_kinetic_energy": o.fluid_kinetic_energy,
    })
}

/// The shear protocol and the frame's state at the current step (kept even when a run
/// stops, so a stopped run still says how far it was sheared).
pub fn shear_json(sim: &Simulation) -> serde_json::Value {
    let o = sim.observables();
    let protocol = match sim.params().shear {
        ShearProtocol::None => serde_json::json!({"protocol": "none"}),
        ShearProtocol::Steady { rate, start } => {
            serde_json::json!({"protocol": "steady", "rate": rate, "start": start})
        }
        ShearProtocol::Oscillatory {
            amplitude,
            omega,
            start,
        } => serde_json::json!({
            "protocol": "oscillatory", "amplitude": amplitude, "omega": omega, "start": start
        }),
        ShearProtocol::Function { max_rate, start } => serde_json::json!({
            "protocol": "function", "max_rate": max_rate, "start": start,
        }),
        ShearProtocol::Creep(ref c) => serde_json::json!({
            "protocol": "creep", "stress": c.stress, "duration": c.duration,
            "recovery": c.recovery, "start": c.start,
            "rate_cap": c.rate_cap(sim.params().fluid.viscosity),
            "response_time": match sim.params().regime {
                selm_core::Regime::QuasiSteady => serde_json::Value::Null,
                selm_core::Regime::TimeDependent { .. } => serde_json::json!(c.response_time(
                    sim.params().fluid.density,
                    sim.params().fluid.viscosity,
                    sim.params().grid.lengths()[2],
                )),
            },
        }),
        ShearProtocol::Schedule(ref sch) => {
            let segments: Vec<serde_json::Value> = sch
                .segments()
                .iter()
                .map(|seg| match *seg {
                    Segment::Steady { rate, duration } => {
                        serde_json::json!({"type": "steady", "rate": rate, "duration": duration})
                    }
                    Segment::Rest { duration } => {
                        serde_json::json!({"type": "rest", "duration": duration})
                    }
                    Segment::Step { strain } => {
                        serde_json::json!({"type": "step", "strain": strain})
                    }
                    Segment::Oscillatory {
                        amplitude,
                        omega,
                        decay,
                        duration,
                    } => serde_json::json!({
                        "type": "oscillatory", "amplitude": amplitude, "omega": omega,
                        "decay": decay, "duration": duration
                    }),
                })
                .collect();
            serde_json::json!({"protocol": "schedule", "start": sch.start(), "segment": segments})
        }
    };
    let mut v = protocol;
    v["time"] = serde_json::json!(o.time);
    v["strain"] = serde_json::json!(o.strain);
    v["frame_strain"] = serde_json::json!(o.frame_strain);
    v["shear_rate"] = serde_json::json!(o.shear_rate);
    v["remaps"] = serde_json::json!(o.remaps);
    v
}
