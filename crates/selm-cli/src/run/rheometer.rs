//! The rheometer's files of a run whose analysis has segments (a schedule, a creep): a plot
//! per analysed segment in `DIR/plots` (eta+(t) of a start-up, eta-(t) of a cessation, every
//! step's G(t, gamma0) on one figure, J(t) of a creep and the recoil of its recovery), and
//! for each LAOS segment its Lissajous-Bowditch curves (s13 against the strain: elastic; against
//! the rate: viscous) over the last whole cycle and the SPP table of its fitted cycles
//! (`DIR/laos-segment-K.tsv`, selm_io::laos).

use crate::plot::{self, Figure, Series};
use anyhow::Result;
use selm_core::analysis::{Analysis, AnalysisResults};
use selm_core::segments::{self, SegmentResult};
use selm_core::Simulation;
use std::path::Path;

fn figure(title: String, x: &str, y: &str) -> Figure {
    Figure {
        title,
        x_label: x.into(),
        y_label: y.into(),
        log_x: false,
        log_y: false,
    }
}

fn curve(label: &str, s: &segments::Series) -> Series {
    Series {
        label: label.into(),
        points: s
            .t
            .iter()
            .zip(&s.value)
            .map(|(t, v)| (*t, *v, 0.0))
            .collect(),
        markers: false,
    }
}

/// Writes the files; returns their names (relative to `out`).
pub fn write(
    out: &Path,
    sim: &Simulation,
    analysis: &Analysis,
    results: &AnalysisResults,
) -> Result<Vec<String>> {
    if results.segments.iter().all(|s| s.result.is_none()) {
        return Ok(Vec::new());
    }
    let dir = out.join("plots");
    std::fs::create_dir_all(&dir)?;
    let mut files = Vec::new();
    let emit = |files: &mut Vec<String>, name: String, fig: Figure, series: Vec<Series>| {
        plot::write(&dir.join(&name), &fig, &series)?;
        files.extend([format!("plots/{name}.png"), format!("plots/{name}.svg")]);
        anyhow::Ok(())
    };
    let t_axis = "time since the segment began [ns]";
    let mut steps = Vec::new();
    for seg in &results.segments {
        let k = seg.index;
        match &seg.result {
            Some(SegmentResult::StartUp(u)) => emit(
                &mut files,
                format!("segment-{k}-start-up"),
                figure(
                    format!("start-up at {:.3e}/ns", u.rate),
                    t_axis,
                    "eta+ [amu/(nm ns)]",
                ),
                vec![curve("eta+ = s13/rate", &u.eta_plus)],
            )?,
            Some(SegmentResult::Cessation(c)) => emit(
                &mut files,
                format!("segment-{k}-cessation"),
                figure(
                    format!("cessation after {:.3e}/ns", c.rate),
                    t_axis,
                    "eta- [amu/(nm ns)]",
                ),
                vec![curve("eta- = s13/rate", &c.eta_minus)],
            )?,
            Some(SegmentResult::StepRelaxation(r)) => {
                steps.push(curve(&format!("gamma0 = {}", r.strain), &r.modulus))
            }
            Some(SegmentResult::Creep(c)) => emit(
                &mut files,
                format!("segment-{k}-creep"),
                figure(
                    format!("creep at s0 = {:.3e}", c.stress),
                    t_axis,
                    "J [nm ns^2/amu]",
                ),
                vec![curve("J = gamma/s0", &c.compliance)],
            )?,
            Some(SegmentResult::Recovery(r)) => emit(
                &mut files,
                format!("segment-{k}-recovery"),
                figure(
                    "recovery at s = 0".into(),
                    t_axis,
                    "recoil/s0 [nm ns^2/amu]",
                ),
                vec![curve("(gamma(t_c) - gamma)/s0", &r.recoil)],
            )?,
            Some(SegmentResult::Laos(l)) => {
                let (time, stress) = analysis.stress_records();
                let shear = &sim.params().shear;
                let period = std::f64::consts::TAU / l.omega;
                // the fitted cycles: the last `cycles` whole cycles of the segment
                let whole_end =
                    seg.t_begin + ((seg.t_end - seg.t_begin) / period + 1e-9).floor() * period;
                let s0 = shear.strain(seg.t_begin);
                let rows: Vec<[f64; 4]> = time
                    .iter()
                    .zip(stress)
                    .filter(|(t, _)| **t >= whole_end - l.cycles as f64 * period && **t < whole_end)
                    .map(|(t, s)| [*t, shear.strain(*t), shear.rate(*t), s[4]])
                    .collect();
                selm_io::laos::write_spp_table(&out.join(format!("laos-segment-{k}.tsv")), &rows)?;
                files.push(format!("laos-segment-{k}.tsv"));
                let last: Vec<&[f64; 4]> =
                    rows.iter().filter(|r| r[0] >= whole_end - period).collect();
                let title = format!(
                    "LAOS gamma0 = {}, w = {:.3e} rad/ns, last cycle",
                    l.amplitude, l.omega
                );
                emit(
                    &mut files,
                    format!("segment-{k}-lissajous-elastic"),
                    figure(
                        title.clone(),
                        "strain gamma - gamma(start)",
                        "s13 [amu/(nm ns^2)]",
                    ),
                    vec![Series {
                        label: "s13 against gamma".into(),
                        points: last.iter().map(|r| (r[1] - s0, r[3], 0.0)).collect(),
                        markers: false,
                    }],
                )?;
                emit(
                    &mut files,
                    format!("segment-{k}-lissajous-viscous"),
                    figure(title, "strain rate [1/ns]", "s13 [amu/(nm ns^2)]"),
                    vec![Series {
                        label: "s13 against the rate".into(),
                        points: last.iter().map(|r| (r[2], r[3], 0.0)).collect(),
                        markers: false,
                    }],
                )?;
            }
            None => {}
        }
    }
    if !steps.is_empty() {
        emit(
            &mut files,
            "steps-relaxation-modulus".into(),
            figure(
                "relaxation after the step strains".into(),
                t_axis,
                "G(t, gamma0) [amu/(nm ns^2)]",
            ),
            steps,
        )?;
    }
    Ok(files)
}
