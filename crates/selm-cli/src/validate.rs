//! `selm validate`: runs `selm_core::validate` and prints the table.

use selm_core::validate::{run_all, Size};
use std::process::ExitCode;

pub fn run(quick: bool) -> anyhow::Result<ExitCode> {
    let size = if quick { Size::Quick } else { Size::Full };
    let t = std::time::Instant::now();
    let checks = run_all(size);
    println!(
        "{:<44} {:>14} {:>14} {:>12}  pass",
        "check", "measured", "expected", "tolerance"
    );
    for c in &checks {
        println!(
            "{:<44} {:>14.6e} {:>14.6e} {:>12.3e}  {}",
            c.name,
            c.measured,
            c.expected,
            c.tolerance,
            if c.pass { "PASS" } else { "FAIL" }
        );
        println!("    {}", c.detail);
    }
    let failed = checks.iter().filter(|c| !c.pass).count();
    println!(
        "{} passed, {} failed ({:.1} s)",
        checks.len() - failed,
        failed,
        t.elapsed().as_secs_f64()
    );
    Ok(if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
