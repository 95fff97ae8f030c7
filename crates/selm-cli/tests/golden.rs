//! Version-1 cases keep their numbers: every example case that is version 1, the version-1
//! files of the examples that became version 2 (tests/golden/cases/) and the golden
//! explicit case (tests/golden/runs.txt) rerun on 1 and 2 threads give thermo.csv,
//! stress.csv, events.csv, spectrum.csv and trajectory.xyz byte for byte as the files in
//! tests/golden/NAME/, written by the build before the redesign of issue 15 (make.sh). The
//! trajectory is compared record by record on what that build wrote: the frame line's keys
//! and each particle's position text, so the columns added since (an element symbol for
//! ASE, the integer type) do not count; its species labels must map one to one. Each run's
//! case hash (checkpoints and sweep directories are keyed by it) equals the one that build
//! computed (tests/golden/hashes.txt), so a run checkpointed before still resumes. The
//! embedded default (version 2) has its own golden outputs (default-v2), written by the
//! build that introduced version 2. `selm upgrade` writes each version-1 file as version 2
//! with the same numbers, byte for byte.

mod common;

use common::{selm, tmpdir};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The run's outputs in `out` against tests/golden/NAME/ (`label` says which run).
fn compare_outputs(name: &str, label: &str, out: &Path) {
    let dir = golden().join(name);
    for file in ["thermo.csv", "stress.csv", "events.csv", "spectrum.csv"] {
        let want = std::fs::read_to_string(dir.join(file)).ok();
        let got = std::fs::read_to_string(out.join(file)).ok();
        assert!(
            want == got,
            "{label}: {file} differs from tests/golden/{name}/{file}"
        );
    }
    let want = std::fs::read_to_string(dir.join("trajectory.xyz")).unwrap();
    let got = std::fs::read_to_string(out.join("trajectory.xyz")).unwrap();
    compare_trajectory(label, &want, &got);
}

fn golden() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

struct GoldenRun {
    name: String,
    case: Option<PathBuf>,
    set: Vec<String>,
}

fn runs() -> Vec<GoldenRun> {
    let text = std::fs::read_to_string(golden().join("runs.txt")).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let mut w = l.split_whitespace();
            let name = w.next().unwrap().to_string();
            let case = match w.next().unwrap() {
                "-" => None,
                c => Some(common::repo().join(c)),
            };
            GoldenRun {
                name,
                case,
                set: w.map(String::from).collect(),
            }
        })
        .collect()
}

/// The `key=value` pairs of an extended-XYZ frame line (values in quotes kept whole).
fn frame_keys(line: &str) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    let mut rest = line.trim();
    while !rest.is_empty() {
        let Some(eq) = rest.find('=') else { break };
        let key = rest[..eq].trim().to_string();
        let after = &rest[eq + 1..];
        let (value, next) = if let Some(q) = after.strip_prefix('"') {
            let end = q.find('"').unwrap();
            (q[..end].to_string(), &q[end + 1..])
        } else {
            let end = after.find(' ').unwrap_or(after.len());
            (after[..end].to_string(), &after[end..])
        };
        out.insert(key, value);
        rest = next.trim_start();
    }
    out
}

/// (name, first column, width) of each property of a `Properties=` value.
fn properties(spec: &str) -> Vec<(String, usize, usize)> {
    let parts: Vec<&str> = spec.split(':').collect();
    let mut out = Vec::new();
    let mut col = 0;
    for p in parts.chunks(3) {
        let n: usize = p[2].parse().unwrap();
        out.push((p[0].to_string(), col, n));
        col += n;
    }
    out
}

fn compare_trajectory(name: &str, want: &str, got: &str) {
    let (w, g): (Vec<&str>, Vec<&str>) = (want.lines().collect(), got.lines().collect());
    assert_eq!(w.len(), g.len(), "{name}: trajectory.xyz line count");
    let mut species: BTreeMap<String, String> = BTreeMap::new();
    let mut i = 0;
    while i < w.len() {
        assert_eq!(w[i], g[i], "{name}: particle count at line {i}");
        let n: usize = w[i].trim().parse().unwrap();
        let (kw, kg) = (frame_keys(w[i + 1]), frame_keys(g[i + 1]));
        for (k, v) in &kw {
            if k != "Properties" {
                assert_eq!(
                    kg.get(k),
                    Some(v),
                    "{name}: frame key {k} at line {}",
                    i + 1
                );
            }
        }
        let (pw, pg) = (properties(&kw["Properties"]), properties(&kg["Properties"]));
        let col = |p: &[(String, usize, usize)], what: &str| {
            p.iter()
                .find(|q| q.0 == what)
                .map(|q| (q.1, q.2))
                .unwrap_or_else(|| panic!("{name}: no {what} property"))
        };
        let (pos_w, pos_g) = (col(&pw, "pos"), col(&pg, "pos"));
        let (sp_w, sp_g) = (col(&pw, "species"), col(&pg, "species"));
        for a in 0..n {
            let (lw, lg): (Vec<&str>, Vec<&str>) = (
                w[i + 2 + a].split_whitespace().collect(),
                g[i + 2 + a].split_whitespace().collect(),
            );
            assert_eq!(
                lw[pos_w.0..pos_w.0 + 3],
                lg[pos_g.0..pos_g.0 + 3],
                "{name}: position of particle {a} at line {}",
                i + 2 + a
            );
            let (s_w, s_g) = (lw[sp_w.0].to_string(), lg[sp_g.0].to_string());
            let mapped = species.entry(s_w.clone()).or_insert(s_g.clone());
            assert_eq!(*mapped, s_g, "{name}: species {s_w} of particle {a}");
        }
        i += n + 2;
    }
    // one to one: two old labels never share a new one
    let mut targets: Vec<&String> = species.values().collect();
    targets.sort();
    targets.dedup();
    assert_eq!(targets.len(), species.len(), "{name}: species {species:?}");
}

#[test]
fn version_one_cases_give_the_golden_outputs_on_one_and_two_threads() {
    let runs = runs();
    assert!(runs.len() >= 8, "{} golden runs", runs.len());
    let hashes: BTreeMap<String, String> = std::fs::read_to_string(golden().join("hashes.txt"))
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let (n, h) = l.split_once(' ').unwrap();
            (n.to_string(), h.trim().to_string())
        })
        .collect();
    for run in &runs {
        for threads in ["1", "2"] {
            let out = tmpdir(&format!("golden-{}-{threads}", run.name));
            let mut cmd = selm();
            cmd.arg("run");
            if let Some(c) = &run.case {
                cmd.arg(c);
            }
            for s in &run.set {
                cmd.args(["--set", s]);
            }
            let o = cmd
                .args(["--threads", threads, "--out"])
                .arg(&out)
                .output()
                .unwrap();
            assert!(o.status.success(), "{}: {}", run.name, common::text(&o));
            compare_outputs(
                &run.name,
                &format!("{} ({threads} threads)", run.name),
                &out,
            );
            let summary: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                    .unwrap();
            assert_eq!(
                summary["case_hash"].as_str(),
                hashes.get(&run.name).map(String::as_str),
                "{}: the case's identity changed (tests/golden/hashes.txt)",
                run.name
            );
            let _ = std::fs::remove_dir_all(&out);
        }
    }
}

/// `selm upgrade` writes every version-1 golden case as version 2 (`version = 2`, and
/// `drift = "none"` where Euler-Maruyama's version-1 default implied it), and the upgraded
/// file gives the golden outputs byte for byte; a version-2 file is not upgraded again.
#[test]
fn upgraded_version_one_cases_give_the_same_outputs() {
    let mut upgraded = 0;
    for run in runs() {
        let Some(case) = &run.case else { continue };
        let text = std::fs::read_to_string(case).unwrap();
        if !text.lines().any(|l| l.trim() == "version = 1") {
            continue;
        }
        // (no golden case reads a structure file, which would be relative to its directory)
        let work = tmpdir(&format!("upgraded-{}", run.name));
        let file = work.join("case.toml");
        let o = selm()
            .arg("upgrade")
            .arg(case)
            .arg("--out")
            .arg(&file)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}: {}", run.name, common::text(&o));
        let new = std::fs::read_to_string(&file).unwrap();
        assert!(
            new.lines().any(|l| l.trim() == "version = 2"),
            "{}",
            run.name
        );
        let again = selm().arg("upgrade").arg(&file).output().unwrap();
        assert!(!again.status.success(), "{}: upgraded twice", run.name);
        let out = work.join("out");
        let mut cmd = selm();
        cmd.arg("run").arg(&file);
        for s in &run.set {
            cmd.args(["--set", s]);
        }
        let o = cmd
            .args(["--threads", "1", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}: {}", run.name, common::text(&o));
        compare_outputs(&run.name, &format!("{} upgraded", run.name), &out);
        let _ = std::fs::remove_dir_all(&work);
        upgraded += 1;
    }
    assert!(upgraded >= 8, "{upgraded} version-1 golden cases upgraded");
}
