//! `selm upgrade CASE`: a version-1 case file written as version 2 with the same meaning
//! (docs/case-file.md, "Versions"). Version 2 changes one default, the thermal drift
//! (`integrator.drift = "rfd"` wherever the regime and scheme take it); where a version-1
//! file leaves the drift to Euler-Maruyama's default, the upgraded file says
//! `drift = "none"`. The text is edited, not rewritten: comments, order and layout stay.
//! Before it is written, the upgraded file is read back and must build the same system
//! (the same parameters) as the original.

use anyhow::{anyhow, bail, Context};
use selm_core::model::IntegratorSpec;
use selm_io::case;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// `selm upgrade`'s arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The version-1 case file.
    pub case: PathBuf,
    /// Where to write the version-2 file (default: standard output).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let text = case::read_text(&args.case).map_err(|e| anyhow!("case file {e}"))?;
    let base = case::case_dir(Some(&args.case));
    let upgraded =
        upgrade(&text, base).with_context(|| format!("cannot upgrade {}", args.case.display()))?;
    match &args.out {
        Some(p) => {
            if p.canonicalize().ok() == args.case.canonicalize().ok() {
                bail!(
                    "--out {} is the case file itself: write the version-2 file beside it, \
                     compare, then replace it",
                    p.display()
                );
            }
            std::fs::write(p, upgraded).with_context(|| format!("cannot write {}", p.display()))?
        }
        None => print!("{upgraded}"),
    }
    Ok(ExitCode::SUCCESS)
}

/// The version-2 text of the version-1 case `text` (structure files relative to `base`).
pub fn upgrade(text: &str, base: &Path) -> anyhow::Result<String> {
    let mut doc: toml_edit::DocumentMut =
        text.parse().map_err(|e| anyhow!("not valid TOML: {e}"))?;
    match doc.get("version").and_then(|v| v.as_integer()) {
        Some(1) => {}
        Some(v) if v == case::CASE_VERSION => {
            bail!("version = {v}: it is already the newest version")
        }
        _ => bail!("version: give a version-1 case file (`version = 1`)"),
    }
    let old = case::parse_at(text, &[], base).map_err(|e| anyhow!("{e}"))?;
    if old.integrator.drift.is_none() {
        let spec = old.integrator.spec(1).map_err(|e| anyhow!("{e}"))?;
        let implied = spec.scheme.default_drift();
        let new_default = IntegratorSpec::default_drift(2, spec.regime, spec.scheme);
        if let Some(sweep) = &old.sweep {
            let varies = |k: &str| sweep.parameters.contains_key(k) || sweep.quick.contains_key(k);
            if varies("integrator.scheme") || varies("integrator.regime") {
                bail!(
                    "[sweep] varies integrator.scheme or integrator.regime, whose drift \
                     version 2 chooses anew at each point: give integrator.drift (or sweep it) \
                     in the version-1 file first, then upgrade"
                );
            }
        }
        if implied != new_default {
            let integrator = doc
                .get_mut("integrator")
                .and_then(|t| t.as_table_like_mut())
                .ok_or_else(|| anyhow!("[integrator]: not a table"))?;
            integrator.insert("drift", toml_edit::value(implied.name()));
        }
    }
    doc["version"] = toml_edit::value(case::CASE_VERSION);
    let out = doc.to_string();
    // the upgraded file must mean what the original meant
    let new = case::parse_at(&out, &[], base).map_err(|e| anyhow!("the upgraded file: {e}"))?;
    let params = |c: &case::Case| -> anyhow::Result<_> {
        let built = case::build(c).map_err(|e| anyhow!("{e}"))?;
        Ok((built.system.params, built.steps, built.output))
    };
    if params(&old)? != params(&new)? {
        bail!("the upgraded file would build another system (a bug of selm upgrade)");
    }
    Ok(out)
}
