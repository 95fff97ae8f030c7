//! `selm validate`: runs `selm_core::validate` and prints the table. Each line says how it
//! compares: `measured +- tolerance of expected`, `|measured| <= tolerance`, or
//! `measured >= bound` (a lower bound, such as a test's power).

use selm_core::validate::{run_all, Check, CheckKind, Size};
use std::process::ExitCode;

/// The comparison of a check as the table prints it.
pub fn criterion(c: &Check) -> String {
    match c.kind {
        CheckKind::Within => format!("{:.6e} +- {:.3e}", c.expected, c.tolerance),
        CheckKind::Below => format!("|x| <= {:.3e}", c.tolerance),
        CheckKind::AtLeast => format!(">= {:.6e}", c.expected),
    }
}

pub fn run(quick: bool) -> anyhow::Result<ExitCode> {
    let size = if quick { Size::Quick } else { Size::Full };
    let t = std::time::Instant::now();
    let checks = run_all(size);
    println!(
        "{:<48} {:>14}  {:<28} pass",
        "check", "measured", "criterion"
    );
    for c in &checks {
        println!(
            "{:<48} {:>14.6e}  {:<28} {}",
            c.name,
            c.measured,
            criterion(c),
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
