//! The module graph of every crate of the workspace, read from the sources: each top-level
//! module (a file or a folder under `src/`) may use only the modules below it in its
//! crate's layer list, so the graph has no circle and no arrow that runs upward. A module
//! that is not in its list fails the test: place it in the list where it belongs.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers of each crate, bottom first.
const LAYERS: &[(&str, &[&str])] = &[
    (
        "selm-core",
        &[
            "units",
            "simd",
            "geom",
            "error",
            "tagged",
            "mesh",
            "timers",
            "theory",
            "correlator",
            "rheology",
            "noise",
            "forces",
            "kernel",
            "shear",
            "segments",
            "stress",
            "builders",
            "coupling",
            "stokes",
            "hydro",
            "integrate",
            "system",
            "sim",
            "analysis",
            "model",
            "validate",
        ],
    ),
    (
        "selm-io",
        &[
            "hash",
            "host",
            "atomic",
            "laos",
            "output",
            "case",
            "checkpoint",
            "record",
            "summary",
        ],
    ),
    (
        "selm-cli",
        &[
            "plot", "validate", "mobility", "bench", "run", "studies", "sweep", "upgrade",
        ],
    ),
    (
        "selm-py",
        &[
            "errors",
            "convert",
            "value",
            "forces",
            "strain",
            "model",
            "writers",
            "mobility",
            "analysis",
            "simulation",
        ],
    ),
];

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The top-level module of a source file (`None`: the crate root).
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).unwrap();
    let first = rel
        .components()
        .next()?
        .as_os_str()
        .to_string_lossy()
        .to_string();
    let name = first.trim_end_matches(".rs").to_string();
    (!matches!(name.as_str(), "lib" | "main")).then_some(name)
}

/// The top-level modules a file names through `crate::`, outside its tests and comments.
fn used(text: &str) -> BTreeSet<String> {
    let code = text.split("#[cfg(test)]").next().unwrap_or("");
    let mut out = BTreeSet::new();
    for line in code.lines() {
        let line = line.split("//").next().unwrap_or("");
        let mut rest = line;
        while let Some(i) = rest.find("crate::") {
            let after = &rest[i + "crate::".len()..];
            let name: String = after
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() {
                out.insert(name);
            }
            rest = after;
        }
    }
    out
}

#[test]
fn every_crate_s_modules_use_only_the_layers_below_them() {
    let crates = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let mut problems = Vec::new();
    for (name, layers) in LAYERS {
        let src = crates.join(name).join("src");
        let mut files = Vec::new();
        sources(&src, &mut files);
        assert!(!files.is_empty(), "no sources in {}", src.display());
        let rank: BTreeMap<&str, usize> = layers.iter().enumerate().map(|(i, m)| (*m, i)).collect();
        let mut edges = BTreeSet::new();
        for f in &files {
            // a module's tests (`tests.rs`, compiled only with cfg(test)) may use anything
            if f.file_name().is_some_and(|n| n == "tests.rs") {
                continue;
            }
            let Some(m) = module_of(&src, f) else {
                continue;
            };
            let Some(&from) = rank.get(m.as_str()) else {
                problems.push(format!("{name}: module {m} is in no layer of this test"));
                continue;
            };
            for to in used(&std::fs::read_to_string(f).unwrap()) {
                if to == m {
                    continue;
                }
                match rank.get(to.as_str()) {
                    Some(&r) if r < from => {
                        edges.insert((m.clone(), to));
                    }
                    Some(_) => problems.push(format!(
                        "{name}: {} uses crate::{to}, a module above or beside {m}",
                        f.strip_prefix(crates).unwrap().display()
                    )),
                    None => problems.push(format!(
                        "{name}: {} uses crate::{to}, which is in no layer",
                        f.strip_prefix(crates).unwrap().display()
                    )),
                }
            }
        }
        assert!(
            !edges.is_empty(),
            "{name}: no module uses another (is the scan broken?)"
        );
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
