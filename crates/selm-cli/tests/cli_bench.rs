//! The benchmark commands (tier 2: they measure time and memory, which never fails a correctness run; run by .ci/tier2).

mod common;

use common::*;

#[test]
#[ignore = "tier 2 (.ci/tier2)"]
fn bench_reports_step_floor_ratio_and_breakdown() {
    let o = selm()
        .args([
            "bench",
            "--cells",
            "12",
            "--particles",
            "10",
            "--steps",
            "20",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for k in ["step_seconds", "fft_floor_seconds", "ratio"] {
        assert!(v[k].as_f64().unwrap() > 0.0, "{k}");
    }
    for s in [
        "forces",
        "spread",
        "fft_forward",
        "solve_noise",
        "fft_inverse",
        "interpolate",
        "update",
    ] {
        assert!(v["breakdown"][s].is_number(), "{s}");
    }
    // with shear and the overheads: both measured in the same process
    let o = selm()
        .args([
            "bench",
            "--cells",
            "12",
            "--particles",
            "10",
            "--steps",
            "16",
            "--json",
            "--shear-rate",
            "1e-3",
            "--overheads",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["shear"]["step_seconds"].as_f64().unwrap() > 0.0);
    assert!(v["overheads"]["guards_off_step_seconds"].as_f64().unwrap() > 0.0);
    assert!(v["overheads"]["checkpoint_bytes"].as_u64().unwrap() > 100);
}

/// The cost studies of `selm bench` at toy sizes: files, fitted exponents, the crossover
/// and the covariance check are written, and what they report is sane (the dense route's
/// time grows faster than the FFT route's; both routes sample 2 kT dt H: 324 entries at
/// 5 standard errors, a family-wise false alarm below 324 * 5.7e-7 = 2e-4).
#[test]
#[ignore = "tier 2 (.ci/tier2)"]
fn bench_studies_write_scaling_cholesky_and_memory() {
    let d = tmpdir("bench-studies");
    let o = selm()
        .args([
            "bench",
            "--scaling",
            "--cholesky",
            "--memory",
            "--cells",
            "12",
            "--steps",
            "6",
            "--particles",
            "10",
            // meshes far apart, so that the peak memory difference (about 13 MB) stands
            // clear of the jitter of a child's peak RSS
            "--scaling-cells",
            "12,64",
            "--scaling-particles",
            "100,20000",
            "--scaling-mesh",
            "12",
            "--cholesky-sizes",
            "20,120",
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let (h, rows) = csv_table(&d.join("scaling.csv"));
    assert_eq!(rows.len(), 2 + 3);
    assert!(rows.iter().all(|r| r[col(&h, "step_seconds")] > 0.0));
    let s = read_json(&d.join("scaling.json"));
    assert!(s["exponent_step_vs_nodes"].as_f64().unwrap() > 0.0);
    let c = read_json(&d.join("cholesky.json"));
    let (kc, kf) = (
        c["exponent_cholesky"].as_f64().unwrap(),
        c["exponent_fft"].as_f64().unwrap(),
    );
    // timings are reported, never asserted (the exponents depend on the machine's load)
    eprintln!("fitted exponents: dense Cholesky M^{kc:.2}, FFT route M^{kf:.2}");
    assert!(kc.is_finite() && kf.is_finite(), "{kc} {kf}");
    for k in ["worst_se_fft", "worst_se_cholesky", "worst_se_between"] {
        let w = c["covariance_check"][k].as_f64().unwrap();
        assert!(w < 5.0, "{k}: {w}");
    }
    let m = read_json(&d.join("memory.json"));
    let (pn, pp) = (
        m["bytes_per_node"].as_f64().unwrap(),
        m["bytes_per_particle"].as_f64().unwrap(),
    );
    // peak RSS is reported, never asserted (a child's peak jitters by hundreds of kB); the
    // fit must exist (three real and three half-spectrum fields are 48 B per node)
    eprintln!("memory: {pn:.1} B per node, {pp:.0} B per particle");
    assert!(pn.is_finite() && pp.is_finite(), "{pn} {pp}");
    for f in ["plots/scaling_n.png", "plots/cholesky.png", "memory.csv"] {
        assert!(d.join(f).exists(), "{f}");
    }
}

/// The shard benchmark (scripts/sweep_shards_bench.py, docs/performance.md) on a small sweep
/// of runs of unequal cost: it times 1 and 2 shards with both balances and says each
/// shard's runs and share of the cost; the cost balance never gives a larger share than
/// round-robin (times are reported, not asserted).
#[test]
#[ignore = "tier 2 (.ci/tier2)"]
fn shard_benchmark_times_the_balances() {
    let d = tmpdir("shard-bench");
    let case = repo().join("examples/fene-shear.toml");
    let json = d.join("bench.json");
    let o = std::process::Command::new("python3")
        .arg(repo().join("scripts/sweep_shards_bench.py"))
        .arg("--selm")
        .arg(env!("CARGO_BIN_EXE_selm"))
        .arg("--case")
        .arg(&case)
        .args(["--quick", "--replicas", "2", "--shards", "1,2"])
        .args(["--steps-profile", "400,400,2000", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let v = read_json(&json);
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 3, "{v}");
    for r in rows {
        assert!(r["makespan_seconds"].as_f64().unwrap() > 0.0, "{r}");
        let runs: u64 = r["shard_runs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap())
            .sum();
        assert_eq!(runs, 6, "{r}");
    }
    let largest = |r: &serde_json::Value| {
        r["shard_cost_percent"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap())
            .max()
            .unwrap()
    };
    // costs 1,1,1,1,5,5 on two shards: by cost 7/7 (50 %), round-robin 7/7 too (plan order
    // alternates the replicas); the balance is never worse
    assert!(largest(&rows[1]) <= largest(&rows[2]), "{v}");
}

/// `selm bench --pairs` (small sizes): the step with and without pairs, the neighbour-list
/// series and its exponent are written; the counts of listed pairs grow with M at fixed
/// density (timings are reported, never asserted).
#[test]
#[ignore = "tier 2 (.ci/tier2)"]
fn bench_pairs_reports_the_share_and_the_search_exponent() {
    let d = tmpdir("bench-pairs");
    let o = selm()
        .args([
            "bench",
            "--pairs",
            "--pairs-particles",
            "2000",
            "--pairs-mesh",
            "32",
            "--steps",
            "16",
            "--pairs-sizes",
            "1000,4000",
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("of the step"), "{}", text(&o));
    let (h, rows) = csv_table(&d.join("pairs.csv"));
    assert_eq!(rows.len(), 2);
    let listed = col(&h, "pairs_listed");
    // four times the particles at the same density: about four times the pairs
    let ratio = rows[1][listed] / rows[0][listed];
    assert!((3.0..5.5).contains(&ratio), "{ratio}");
    let s = read_json(&d.join("pairs.json"));
    assert!(s["exponent_build_vs_m"].as_f64().unwrap().is_finite());
    assert!(s["step"]["step_seconds_with_pairs"].as_f64().unwrap() > 0.0);
}
