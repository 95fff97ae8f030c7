//! Hostile input: a property over generated case files. Each case starts from a seed of the
//! corpus (`tests/fuzz-corpus/`, the examples, the bad-input files) and is mutated, either
//! structurally (keys deleted, values replaced by extreme or wrongly typed ones, unknown keys
//! added, arrays resized) or as raw text (bytes flipped, cut, duplicated). The property: the
//! parser and validator never panic and answer within a time limit; a case they accept on a
//! small mesh also binds and steps a few times without panicking (errors are fine).
//!
//! In the suite: `fast_cases` runs 300 cases from fixed seeds and asserts that a fair share
//! is accepted and stepped, Regime I among them. The long run (documented in
//! docs/case-file.md) is the ignored `long_run`:
//!   SELM_FUZZ_SECONDS=1800 cargo test --release -p selm-cli --test fuzz_case -- --ignored

use selm_core::noise::{Purpose, Streams};
use selm_core::Simulation;
use selm_io::case;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn corpus() -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<PathBuf> = Vec::new();
    for dir in [
        root.join("tests/fuzz-corpus"),
        root.join("tests/bad"),
        root.join("../../examples"),
    ] {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                files.push(p);
            }
        }
    }
    files.sort();
    files
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect()
}

struct Gen(selm_core::noise::Draws);

impl Gen {
    fn below(&mut self, n: usize) -> usize {
        ((self.0.uniform() * n as f64) as usize).min(n.saturating_sub(1))
    }
    fn value(&mut self) -> toml::Value {
        use toml::Value as V;
        // counts up to the documented limits (5 10^6 dimers: 10^7 particles; 20 000 gel
        // chains; 2048 cells per axis) and the edges of i64
        let ints = [
            0i64,
            1,
            -1,
            2,
            3,
            4,
            7,
            8,
            1 << 31,
            i64::MAX,
            i64::MIN,
            100_000,
            1 << 40,
            5_000_000,
            20_000,
            2048,
        ];
        let floats = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            1e-300,
            1e300,
            f64::MAX,
            f64::MIN_POSITIVE,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            2.5e6,
            30.0,
            // the edges of f64: subnormals, the extremes, just inside them
            5e-324,
            -5e-324,
            1e-308,
            1e308,
            -1e308,
            f64::MIN,
            f64::EPSILON,
        ];
        match self.below(9) {
            0 => V::Integer(ints[self.below(ints.len())]),
            1 => V::Float(floats[self.below(floats.len())]),
            2 => V::Float((self.0.normal() * 10.0).exp()),
            3 => V::Boolean(self.below(2) == 1),
            4 => V::String(
                [
                    "",
                    "x",
                    "peskin4",
                    "steady",
                    "gel",
                    "fene",
                    "\u{1F600}",
                    "a.b[0]",
                    "none",
                ][self.below(9)]
                .into(),
            ),
            5 => V::Array(
                (0..self.below(5))
                    .map(|_| V::Float(self.0.normal() * 50.0))
                    .collect(),
            ),
            6 => V::Array(
                (0..self.below(4))
                    .map(|_| {
                        V::Array(
                            (0..3)
                                .map(|_| V::Integer(self.below(6) as i64 - 1))
                                .collect(),
                        )
                    })
                    .collect(),
            ),
            7 => V::Table(toml::Table::new()),
            _ => V::Integer(self.below(40) as i64 - 5),
        }
    }
}

/// A leaf or table somewhere in the document, by a random walk.
fn mutate(v: &mut toml::Value, g: &mut Gen, depth: usize) {
    match v {
        toml::Value::Table(t) if !t.is_empty() && depth < 6 => {
            let keys: Vec<String> = t.keys().cloned().collect();
            let k = keys[g.below(keys.len())].clone();
            match g.below(6) {
                0 => {
                    t.remove(&k);
                }
                1 => {
                    let names = [
                        "count", "rate", "cells", "dt", "width", "level", "zzz", "angle", "chains",
                        "steps",
                    ];
                    t.insert(names[g.below(names.len())].into(), g.value());
                }
                2 => {
                    t.insert(k, g.value());
                }
                _ => mutate(t.get_mut(&k).unwrap(), g, depth + 1),
            }
        }
        toml::Value::Array(a) if !a.is_empty() && depth < 6 => match g.below(4) {
            0 => {
                a.pop();
            }
            1 => {
                let c = a[g.below(a.len())].clone();
                a.push(c);
            }
            _ => {
                let i = g.below(a.len());
                mutate(&mut a[i], g, depth + 1)
            }
        },
        _ => *v = g.value(),
    }
}

fn generate(seed: u64, corpus: &[String]) -> String {
    let mut g = Gen(Streams::new(seed).rng(Purpose::Validation, 0, 0));
    let base = &corpus[g.below(corpus.len())];
    if g.below(5) == 0 {
        // raw text: flip, cut or duplicate bytes (the TOML parser must cope)
        let mut b = base.as_bytes().to_vec();
        for _ in 0..1 + g.below(4) {
            if b.is_empty() {
                break;
            }
            let i = g.below(b.len());
            match g.below(3) {
                0 => {
                    let junk = b"=[]\"'#.,\n0x-";
                    b[i] = junk[g.below(junk.len())]
                }
                1 => b.truncate(i),
                _ => {
                    let piece = b[i..(i + 20).min(b.len())].to_vec();
                    b.splice(i..i, piece);
                }
            }
        }
        return String::from_utf8_lossy(&b).into_owned();
    }
    let mut doc: toml::Value = match base.parse::<toml::Table>() {
        Ok(t) => toml::Value::Table(t),
        Err(_) => return base.clone(),
    };
    for _ in 0..1 + g.below(3) {
        mutate(&mut doc, &mut g, 0);
    }
    toml::to_string(&doc).unwrap_or_else(|_| base.clone())
}

/// What became of a generated case.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Outcome {
    /// The parser or the validation refused it (with a message).
    Refused,
    /// Accepted, but too large to bind in a test.
    Accepted,
    /// Accepted, bound and stepped (in its own regime, with its guards).
    Stepped,
}

/// The memory a fuzzed case may plan for: cases that need more are refused by the budget
/// check before anything large is allocated (as a run on a smaller machine would be).
const FUZZ_BUDGET: u64 = 1 << 30;

/// A refusal is one message of bounded length, whatever the input.
fn bounded(e: &case::CaseError, text: &str) {
    let m = e.to_string();
    assert!(
        m.len() <= 1000 && !m.contains('\n'),
        "a message of {} bytes for:\n{}",
        m.len(),
        &text[..text.len().min(2000)]
    );
}

/// The property for one generated case: refused with one bounded message, or built within
/// the memory budget and, where small enough, bound and stepped with every output a run
/// would write finite (a step or an output that is not stops with an error, as the run
/// loop does).
fn check(text: &str) -> Outcome {
    let t0 = Instant::now();
    let c = match case::parse(text, &[]) {
        Ok(c) => c,
        Err(e) => {
            bounded(&e, text);
            return Outcome::Refused;
        }
    };
    let budget = selm_core::model::Budget {
        bytes: FUZZ_BUDGET,
        source: "the fuzz test's budget".into(),
    };
    let built = case::build_within(&c, Some(&budget), 1);
    assert!(t0.elapsed() < Duration::from_secs(20), "slow case:\n{text}");
    let b = match built {
        Ok(b) => b,
        Err(e) => {
            bounded(&e, text);
            return Outcome::Refused;
        }
    };
    let sys = &b.system;
    if sys.params.grid.len() > 4096 || sys.particles.len() > 5000 {
        return Outcome::Accepted;
    }
    let steps = b.steps.min(3);
    if let Ok(mut sim) = Simulation::new(b.system) {
        for _ in 0..steps {
            if sim.step().is_err() {
                break;
            }
            // what thermo.csv and stress.csv would get: finite, or refused
            let (Ok(o), Ok(s)) = (sim.finite_observables(), sim.finite_stress()) else {
                break;
            };
            assert!(o.first_non_finite().is_none() && s.first_non_finite().is_none());
            assert!(sim.positions().iter().flatten().all(|x| x.is_finite()));
        }
    }
    Outcome::Stepped
}

/// A leaf scaled mildly (a float by e^(N(0, 1/2)), a positive integer by up to a factor 2):
/// a case that stays plausible, so that the accepted share is not left to chance.
fn mild(v: &mut toml::Value, g: &mut Gen, depth: usize) {
    match v {
        toml::Value::Table(t) if !t.is_empty() && depth < 6 => {
            let keys: Vec<String> = t.keys().filter(|k| *k != "version").cloned().collect();
            if keys.is_empty() {
                return;
            }
            let k = keys[g.below(keys.len())].clone();
            mild(t.get_mut(&k).unwrap(), g, depth + 1)
        }
        toml::Value::Array(a) if !a.is_empty() && depth < 6 => {
            let i = g.below(a.len());
            mild(&mut a[i], g, depth + 1)
        }
        toml::Value::Float(x) => *x *= (0.5 * g.0.normal()).exp(),
        toml::Value::Integer(i) if *i > 0 => {
            *i = ((*i as f64) * (0.5 + 1.5 * g.0.uniform())).round().max(1.0) as i64
        }
        _ => {}
    }
}

/// Cases in three kinds by seed: hostile (mutated structurally or as text), hostile on a
/// small mesh, and mild variations of a seed case on a small mesh (8^3, a few steps), so
/// that the accepted ones are bound and stepped.
fn generate_small(seed: u64, corpus: &[String]) -> String {
    let kind = seed % 3;
    let text = if kind == 2 {
        let mut g = Gen(Streams::new(seed).rng(Purpose::Validation, 1, 0));
        let good: Vec<&String> = corpus.iter().filter(|c| !c.contains("#^")).collect();
        let base = good[g.below(good.len())];
        let Ok(t) = base.parse::<toml::Table>() else {
            return base.to_string();
        };
        let mut doc = toml::Value::Table(t);
        for _ in 0..1 + g.below(2) {
            mild(&mut doc, &mut g, 0);
        }
        // a third of them in Regime I, a third with the drift or the midpoint scheme
        match g.below(6) {
            0 | 1 => {
                if let Some(toml::Value::Table(i)) = doc.get_mut("integrator") {
                    i.insert("type".into(), toml::Value::String("time_dependent".into()));
                }
            }
            2 => {
                if let Some(toml::Value::Table(i)) = doc.get_mut("integrator") {
                    i.insert("scheme".into(), toml::Value::String("midpoint".into()));
                }
            }
            3 => {
                if let Some(toml::Value::Table(i)) = doc.get_mut("integrator") {
                    i.insert("drift".into(), toml::Value::String("rfd".into()));
                }
            }
            _ => {}
        }
        toml::to_string(&doc).unwrap_or_else(|_| base.to_string())
    } else {
        generate(seed, corpus)
    };
    if kind == 0 {
        return text;
    }
    let Ok(mut doc) = text.parse::<toml::Table>() else {
        return text;
    };
    if let Some(toml::Value::Table(m)) = doc.get_mut("mesh") {
        m.insert(
            "cells".into(),
            toml::Value::Array(vec![toml::Value::Integer(8); 3]),
        );
    }
    toml::to_string(&doc).unwrap_or(text)
}

/// 300 cases from fixed seeds: none panics, and the generator keeps producing cases that
/// pass (so that the simulation half of the property runs). The counts are deterministic
/// (fixed seeds; measured: 229 refused, 1 accepted too large to step, 70 stepped, 22 of them
/// in Regime I); the floors are about half of them, so the test fails if
/// the generator drifts to cases that are all refused, not on a change of a few cases.
#[test]
fn fast_cases() {
    let corpus = corpus();
    let (mut counts, mut regime_one) = ([0usize; 3], 0);
    for seed in 0..300u64 {
        let text = generate_small(seed, &corpus);
        let outcome = check(&text);
        counts[outcome as usize] += 1;
        if outcome == Outcome::Stepped && text.contains("time_dependent") {
            regime_one += 1;
        }
    }
    eprintln!(
        "fuzz: {} refused, {} accepted, {} stepped ({regime_one} in Regime I)",
        counts[0], counts[1], counts[2]
    );
    assert!(counts[1] + counts[2] >= 35, "too few accepted: {counts:?}");
    assert!(counts[2] >= 35, "too few stepped: {counts:?}");
    assert!(
        regime_one >= 10,
        "too few Regime I cases stepped: {regime_one}"
    );
}

/// The long run: as many cases as fit in SELM_FUZZ_SECONDS (default 60), counted.
#[test]
#[ignore]
fn long_run() {
    let secs: u64 = std::env::var("SELM_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    let corpus = corpus();
    let start = Instant::now();
    let (mut n, mut accepted, mut stepped) = (0u64, 0u64, 0u64);
    let base: u64 = std::env::var("SELM_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x5e1f);
    while start.elapsed() < Duration::from_secs(secs) {
        let text = generate_small(base.wrapping_add(n.wrapping_mul(0x9e37_79b9)), &corpus);
        let r = std::panic::catch_unwind(|| check(&text));
        match r {
            Ok(o) => {
                accepted += (o != Outcome::Refused) as u64;
                stepped += (o == Outcome::Stepped) as u64;
            }
            Err(_) => {
                std::fs::write("fuzz-failure.toml", &text).unwrap();
                panic!("case {n} panicked; input written to fuzz-failure.toml");
            }
        }
        n += 1;
        if n % 5000 == 0 {
            eprintln!(
                "{n} cases, {accepted} accepted, {stepped} stepped, {:.0} s",
                start.elapsed().as_secs_f64()
            );
        }
    }
    eprintln!(
        "fuzz: {n} cases in {:.0} s, {accepted} accepted, {stepped} stepped, no panic, none slower than 20 s",
        start.elapsed().as_secs_f64()
    );
}
