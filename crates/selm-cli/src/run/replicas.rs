//! `selm run --replicas R`: R replicas of a case (seeds from the case's streams), then the
//! pointwise replica average of the stress response from each run's series in memory.

use super::{read_case, run_built, RunControl};
use anyhow::Result;
use selm_io::case::case_dir;
use selm_io::{atomic, case, output, summary};
use std::path::Path;
use std::process::ExitCode;

/// The mean and error over replicas of every number in the same place of each replica's
/// JSON (a schedule's or a creep's segment analyses): an estimate {mean, se} becomes the
/// mean of the replicas' means with the error of their spread, {mean, se, replicas}; a list
/// of numbers (a binned series) its pointwise {mean, se}; a number {mean, se, replicas};
/// objects and lists of the same shape recurse; strings kept when all agree; what is not in
/// every replica is left out (Null).
fn over_replicas(values: &[&serde_json::Value]) -> serde_json::Value {
    use serde_json::{json, Value};
    let estimate = |xs: Vec<f64>| {
        let e = selm_core::rheology::independent_mean(&xs);
        json!({"mean": e.mean, "se": e.se, "replicas": xs.len()})
    };
    let Some(first) = values.first() else {
        return Value::Null;
    };
    if values
        .iter()
        .all(|v| v.is_f64() || v.is_i64() || v.is_u64())
    {
        return estimate(values.iter().filter_map(|v| v.as_f64()).collect());
    }
    if values.iter().all(|v| v.is_string()) {
        return if values.iter().all(|v| v == first) {
            (*first).clone()
        } else {
            Value::Null
        };
    }
    let is_estimate = |v: &Value| {
        v.as_object()
            .is_some_and(|o| o.contains_key("mean") && o.contains_key("se"))
    };
    if values.iter().all(|v| is_estimate(v)) {
        return estimate(values.iter().filter_map(|v| v["mean"].as_f64()).collect());
    }
    if let Some(list) = first.as_array() {
        let n = list.len();
        if !values
            .iter()
            .all(|v| v.as_array().is_some_and(|a| a.len() == n))
        {
            return Value::Null;
        }
        if list.iter().all(|x| x.is_number()) {
            let at =
                |i: usize| -> Vec<f64> { values.iter().filter_map(|v| v[i].as_f64()).collect() };
            let es: Vec<_> = (0..n)
                .map(|i| selm_core::rheology::independent_mean(&at(i)))
                .collect();
            return json!({
                "mean": es.iter().map(|e| e.mean).collect::<Vec<_>>(),
                "se": es.iter().map(|e| e.se).collect::<Vec<_>>(),
                "replicas": values.len(),
            });
        }
        return Value::Array(
            (0..n)
                .map(|i| over_replicas(&values.iter().map(|v| &v[i]).collect::<Vec<_>>()))
                .collect(),
        );
    }
    if let Some(obj) = first.as_object() {
        let mut out = serde_json::Map::new();
        for k in obj.keys() {
            if values.iter().all(|v| v.get(k).is_some()) {
                out.insert(
                    k.clone(),
                    over_replicas(&values.iter().map(|v| &v[k]).collect::<Vec<_>>()),
                );
            }
        }
        return Value::Object(out);
    }
    Value::Null
}

/// Each start-up's overshoot of the replica-averaged eta+(t) (a single replica's peak sits
/// on its noise): `overshoot_of_mean` {ratio, se, t, strain}, the error from the peak bin's
/// and the steady value's errors over replicas.
fn with_mean_overshoot(mut segments: serde_json::Value) -> serde_json::Value {
    let Some(list) = segments.as_array_mut() else {
        return segments;
    };
    for seg in list {
        let a = &mut seg["analysis"];
        if a["kind"] != "start-up" {
            continue;
        }
        let floats = |v: &serde_json::Value| -> Vec<f64> {
            v.as_array()
                .map(|x| x.iter().filter_map(|y| y.as_f64()).collect())
                .unwrap_or_default()
        };
        let (mean, se) = (
            floats(&a["eta_plus"]["eta_plus"]["mean"]),
            floats(&a["eta_plus"]["eta_plus"]["se"]),
        );
        let t = floats(&a["eta_plus"]["t"]["mean"]);
        let (steady, steady_se) = (
            a["eta_steady"]["mean"].as_f64().unwrap_or(f64::NAN),
            a["eta_steady"]["se"].as_f64().unwrap_or(f64::NAN),
        );
        let rate = a["rate"]["mean"].as_f64().unwrap_or(f64::NAN);
        let Some(k) = (0..mean.len())
            .max_by(|&i, &j| (mean[i] * steady.signum()).total_cmp(&(mean[j] * steady.signum())))
        else {
            continue;
        };
        let ratio = mean[k] / steady;
        let ratio_se =
            ratio.abs() * ((se[k] / mean[k]).powi(2) + (steady_se / steady).powi(2)).sqrt();
        a["overshoot_of_mean"] = serde_json::json!({
            "ratio": ratio, "se": ratio_se, "t": t.get(k), "strain": t.get(k).map(|x| x * rate),
        });
    }
    segments
}

/// R replicas of a case, then the pointwise replica average of the stress response:
/// replicas.csv (time, strain, shear rate, sigma_13 and eta_p = sigma_13 / rate with their
/// standard errors over replicas) and replicas.json (each replica's analysis, and the mean
/// and error over replicas of its eta_p, Psi_1, G', G'' and of every number of its segment
/// analyses). The stress series come from each replica's run in memory.
pub fn run_replicas(
    path: Option<&Path>,
    out: &Path,
    set: &[String],
    seed: Option<u64>,
    replicas: u64,
) -> Result<ExitCode> {
    let (text, source) = read_case(path)?;
    let base =
        case::parse_at(&text, set, case_dir(path)).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    if base.output.every("stress") <= 0 {
        anyhow::bail!(
            "{source}: --replicas averages the stress response: set output.stress_every > 0"
        );
    }
    let streams = selm_core::noise::Streams::new(seed.unwrap_or(base.seed));
    output::prepare_dir(out)?;
    super::remove_abandoned_temporaries(out, selm_io::atomic::STALE_AFTER, false);
    let mut series: Vec<Vec<[f64; 4]>> = Vec::new();
    let mut analyses = Vec::new();
    let mut code = ExitCode::SUCCESS;
    for k in 0..replicas {
        let dir = out.join(format!("replica-{k}"));
        let s = streams.replica_seed(k);
        eprintln!("replica {k} of {replicas} (seed {s}) -> {}", dir.display());
        let mut case = base.clone();
        case.seed = s;
        let built = case::build(&case).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
        let control = RunControl {
            keep_stress: true,
            ..RunControl::default()
        };
        let done = run_built(&case, built, &source, &dir, control)?;
        if done.code != ExitCode::SUCCESS {
            code = ExitCode::FAILURE;
            eprintln!("replica {k} stopped early; it enters the average up to where it stopped");
        }
        series.push(done.stress);
        analyses.push(done.analysis);
    }
    let len = series.iter().map(|v| v.len()).min().unwrap_or(0);
    let col = |c: usize| -> Vec<Vec<f64>> {
        series
            .iter()
            .map(|v| v[..len].iter().map(|x| x[c]).collect())
            .collect()
    };
    let s13 = selm_core::rheology::replica_mean(&col(3));
    let eta: Vec<Vec<f64>> = series
        .iter()
        .map(|v| {
            v[..len]
                .iter()
                .map(|x| if x[2] != 0.0 { x[3] / x[2] } else { f64::NAN })
                .collect()
        })
        .collect();
    let eta = selm_core::rheology::replica_mean(&eta);
    let mut csv = String::from(
        "time,strain,shear_rate,sigma_xz_mean,sigma_xz_se,eta_p_mean,eta_p_se,replicas\n",
    );
    for i in 0..len {
        let x = series[0][i];
        csv.push_str(&format!(
            "{:.10e},{:.15e},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{replicas}\n",
            x[0], x[1], x[2], s13[i].mean, s13[i].se, eta[i].mean, eta[i].se
        ));
    }
    atomic::write_atomic(&out.join("replicas.csv"), csv.as_bytes())?;
    // a result over replicas: its mean and error, the replicas being the sample
    let over = |key: &str| {
        let xs: Vec<Vec<f64>> = analyses
            .iter()
            .filter_map(|a| a[key]["mean"].as_f64())
            .map(|x| vec![x])
            .collect();
        if xs.len() < 2 {
            return serde_json::Value::Null;
        }
        let e = selm_core::rheology::replica_mean(&xs)[0];
        serde_json::json!({"mean": e.mean, "se": e.se, "replicas": xs.len()})
    };
    let json = serde_json::json!({
        "case_source": source,
        "replicas": replicas,
        "seeds": (0..replicas).map(|k| streams.replica_seed(k)).collect::<Vec<_>>(),
        "samples_in_common": len,
        "eta_p": over("eta_p"),
        "psi_1": over("psi_1"),
        "storage_modulus": over("storage_modulus"),
        "loss_modulus": over("loss_modulus"),
        "green_kubo": over_replicas(
            &analyses.iter().map(|a| &a["green_kubo"]).collect::<Vec<_>>()
        ),
        "segments": with_mean_overshoot(over_replicas(
            &analyses.iter().map(|a| &a["segments"]).collect::<Vec<_>>()
        )),
        "per_replica": analyses,
    });
    summary::write_summary_as(out, "replicas.json", &json)?;
    eprintln!(
        "replica average of {replicas} runs ({len} stress samples each) in {}",
        out.join("replicas.csv").display()
    );
    Ok(code)
}
