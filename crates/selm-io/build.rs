//! Records the git commit the binary was built from (summary.json's `git_commit`), or
//! "unknown" outside a git checkout.
use std::process::Command;

fn main() {
    let commit = Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=SELM_GIT_COMMIT={commit}");
    // only paths that exist: cargo reruns a build script whose rerun-if-changed path is
    // missing on every build (a clone without packed-refs rebuilt selm-io and everything
    // above it each time); outside git, only this file
    println!("cargo:rerun-if-changed=build.rs");
    for p in [
        "../../.git/HEAD",
        "../../.git/refs/heads",
        "../../.git/packed-refs",
    ] {
        if std::path::Path::new(p).exists() {
            println!("cargo:rerun-if-changed={p}");
        }
    }
}
