//! The schedule protocol from the CLI: thermo.csv's strain and rate are the closed form of the
//! segments at every step (start-up, cessation, a step of 1.7 through two remaps at once, a
//! decaying oscillation, rest after the last), and a run stopped inside a segment and right
//! after the step resumes to the uninterrupted run's directory.

mod common;

use common::*;

fn case() -> std::path::PathBuf {
    repo().join("crates/selm-cli/tests/cases/schedule.toml")
}

/// tests/cases/schedule.toml's strain and rate, written out.
fn closed_form(t: f64) -> (f64, f64) {
    let osc = |tau: f64| 0.5 * (-0.01 * tau).exp() * (0.1 * tau).sin();
    let osc_rate =
        |tau: f64| 0.5 * (-0.01 * tau).exp() * (0.1 * (0.1 * tau).cos() - 0.01 * (0.1 * tau).sin());
    if t < 10.0 {
        (0.0, 0.0)
    } else if t < 110.0 {
        (0.002 * (t - 10.0), 0.002)
    } else if t < 160.0 {
        (0.2, 0.0)
    } else if t < 360.0 {
        (1.9 + osc(t - 160.0), osc_rate(t - 160.0))
    } else {
        (1.9 + osc(200.0), 0.0)
    }
}

#[test]
fn thermo_follows_the_schedule_s_closed_form() {
    let d = tmpdir("schedule");
    let o = run_cmd(&case(), &[], false, &d).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let (head, rows) = csv_table(&d.join("thermo.csv"));
    let (t, s, r, remaps) = (
        col(&head, "time"),
        col(&head, "strain"),
        col(&head, "shear_rate"),
        col(&head, "remaps"),
    );
    assert_eq!(rows.len(), 401);
    for row in &rows {
        let (want_s, want_r) = closed_form(row[t]);
        assert!(
            (row[s] - want_s).abs() <= 1e-12 * want_s.abs().max(1.0),
            "t {}: strain {} vs {want_s}",
            row[t],
            row[s]
        );
        assert!(
            (row[r] - want_r).abs() <= 1e-9 * want_r.abs().max(1e-3),
            "t {}: rate {} vs {want_r}",
            row[t],
            row[r]
        );
    }
    // the step: two remaps in the step it falls in (frame strain 0.2 + 1.7 = 1.9 -> -0.1)
    let at = |time: f64| rows.iter().find(|row| row[t] == time).unwrap()[remaps];
    assert_eq!((at(159.0), at(160.0)), (0.0, 2.0));
    let shear = &summary(&d)["shear"];
    assert_eq!(shear["protocol"], "schedule");
    assert_eq!(shear["segment"].as_array().unwrap().len(), 4);
}

#[test]
fn a_schedule_resumes_inside_a_segment_and_after_the_step() {
    let full = tmpdir("schedule-full");
    let o = run_cmd(&case(), &[], false, &full).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let d = tmpdir("schedule-stopped");
    // 150: in the rest before the step; then 12 more: just after it; then to the end
    let o = run_cmd(&case(), &["--stop-after", "150"], false, &d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let o = run_cmd(&case(), &["--stop-after", "12"], true, &d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(summary(&d)["steps_completed"], 162);
    let o = run_cmd(&case(), &[], true, &d).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_same_tree(&d, &full, "schedule stopped at 150 and 162");
}
