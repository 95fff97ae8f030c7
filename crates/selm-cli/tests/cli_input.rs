//! Input errors: every documented bad case file, `--set` overrides, output directories, the warning about slow mesh sizes.

mod common;

use common::*;
use std::path::Path;

/// Every file in tests/bad/ states its expected error on a `#^` line (the lumol idiom); a
/// list of a registry's names is written `{kernels}` or `{schemes}` there.
#[test]
fn every_documented_input_error_is_reported_with_its_message() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad");
    let doc = std::fs::read_to_string(repo().join("docs/case-file.md")).unwrap();
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let body = std::fs::read_to_string(&path).unwrap();
        let expected = body
            .lines()
            .find_map(|l| l.strip_prefix("#^ "))
            .unwrap_or_else(|| panic!("{} has no #^ line", path.display()));
        // a message that lists a registry names every entry: `{kernels}`, `{schemes}`
        let listed = |names: Vec<&str>| {
            let quoted: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
            quoted.join(", ")
        };
        let expected = expected
            .replace(
                "{kernels}",
                &listed(
                    selm_core::KernelKind::ALL
                        .iter()
                        .map(|k| k.name())
                        .collect(),
                ),
            )
            .replace(
                "{schemes}",
                &listed(
                    selm_core::SchemeKind::ALL
                        .iter()
                        .map(|k| k.name())
                        .collect(),
                ),
            );
        let expected = expected.as_str();
        let out = tmpdir(&format!("bad-{n}"));
        let o = selm()
            .arg("run")
            .arg(&path)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let t = text(&o);
        assert!(!o.status.success(), "{} was accepted", path.display());
        assert!(
            t.contains(expected),
            "{}:\n  expected: {expected}\n  got: {t}",
            path.display()
        );
        assert!(!t.contains("panicked"), "{t}");
        // the documentation lists each error
        let stem = path.file_stem().unwrap().to_string_lossy().to_string();
        assert!(
            doc.contains(&format!("`{stem}`")),
            "docs/case-file.md does not list `{stem}`"
        );
        n += 1;
    }
    assert!(n >= 20, "only {n} bad-input cases");
}

#[test]
fn set_overrides_and_unknown_keys_in_overrides_are_checked() {
    let out = tmpdir("set-bad");
    let o = selm()
        .args(["run", "--set", "fluid.viscosty=2.0", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        text(&o).contains("fluid.viscosty: unknown field `viscosty`"),
        "{}",
        text(&o)
    );
    let o = selm().args(["run", "--set", "novalue"]).output().unwrap();
    assert!(text(&o).contains("is not key.path=value"), "{}", text(&o));
}

#[test]
fn unwritable_output_directory_is_a_clear_error() {
    let d = tmpdir("unwritable");
    let file = d.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let o = selm()
        .args(["run", "--set", "integrator.steps=2", "--out"])
        .arg(file.join("sub"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let t = text(&o);
    assert!(
        t.contains("cannot be created; choose another with --out"),
        "{t}"
    );
}

/// A mesh size with a large prime factor is warned about, with fast sizes on either side.
#[test]
fn slow_mesh_sizes_are_warned_about() {
    let d = tmpdir("prime");
    let o = selm()
        .args([
            "run",
            "--set",
            "mesh.cells=[37, 36, 36]",
            "--set",
            "integrator.steps=1",
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("mesh.cells[0] = 37 has the prime factor 37"),
        "{}",
        text(&o)
    );
    assert!(text(&o).contains("36 or 40 would be fast"));
    assert!(!text(&o).contains("mesh.cells[1]"));
}

/// Flag combinations that would silently drop one of them are refused with the way out.
#[test]
fn replicas_with_resume_or_stop_after_and_resume_with_out_are_refused() {
    let d = tmpdir("flags");
    for extra in [
        vec!["--replicas", "2", "--stop-after", "5"],
        vec!["--replicas", "2", "--resume"],
    ] {
        let mut args = vec!["run"];
        args.extend(extra.iter());
        let mut cmd = selm();
        cmd.args(&args);
        if extra.contains(&"--resume") {
            cmd.arg(&d);
        }
        let o = cmd.output().unwrap();
        assert!(!o.status.success(), "{extra:?} accepted");
        assert!(
            text(&o).contains("cannot be combined with --resume or --stop-after"),
            "{}",
            text(&o)
        );
    }
    let o = selm()
        .args(["run", "--resume"])
        .arg(&d)
        .arg("--out")
        .arg(d.join("other"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(text(&o).contains("give only --resume"), "{}", text(&o));
}

/// A selm built without the feature `h5md` refuses a case that asks for trajectory.h5,
/// naming the key and the way to get the feature (tier 2 builds and tests the feature).
#[cfg(not(feature = "h5md"))]
#[test]
fn h5md_output_without_the_feature_is_a_clear_error() {
    let out = tmpdir("h5md-off");
    let o = selm()
        .arg("run")
        .arg(repo().join("examples/dimers.toml"))
        .args(["--set", "output.h5md_every=10", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let t = text(&o);
    assert!(!o.status.success(), "accepted: {t}");
    for part in ["output.h5md_every", "--features h5md", "libhdf5-dev"] {
        assert!(t.contains(part), "missing {part:?} in: {t}");
    }
    assert!(!out.join("trajectory.h5").exists());
}
