//! `selm sweep CASE --out DIR --status`: where every run of a sweep spread over machines
//! stands (done, running where and how far, stale, failed with its error, checkpointed
//! part-way, waiting), read off the disk, and the time left estimated from the runs done.

use super::claim::{self, Holder};
use super::collect::{self, State, Tally};
use super::plan::Plan;

/// Seconds one unit of cost (a step of one mesh cell) took in the completed runs, from
/// their summaries: total run time over total cost. None before a run completes.
fn seconds_per_cost(plan: &Plan, states: &[State]) -> Option<f64> {
    let (mut t, mut c) = (0.0, 0.0);
    for (r, s) in plan.runs.iter().zip(states) {
        if !matches!(s, State::Done) {
            continue;
        }
        let Some(v) = collect::read_json(&r.dir.join("summary.json")) else {
            continue;
        };
        // a resumed run's wall time covers its last part only: per step is whole
        if let Some(per) = v["seconds_per_step"].as_f64().filter(|p| *p > 0.0) {
            t += per * r.steps as f64;
            c += r.cost;
        }
    }
    (c > 0.0).then(|| t / c)
}

fn duration(s: f64) -> String {
    if s < 120.0 {
        format!("{s:.0} s")
    } else if s < 7200.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

pub fn print(plan: &Plan, me: &Holder, stale_after: f64) {
    let states: Vec<State> = plan
        .runs
        .iter()
        .map(|r| collect::state(r, me, stale_after))
        .collect();
    let tally = Tally::of(&states);
    let now = claim::now();
    println!(
        "sweep {} ({}): {} runs: {}",
        plan.out.display(),
        plan.source,
        plan.runs.len(),
        tally.line()
    );
    println!(
        "{:<6} {:<8} {:<8} {:>21}  where / detail",
        "point", "replica", "state", "step"
    );
    let mut remaining = 0.0;
    for (r, s) in plan.runs.iter().zip(&states) {
        let progress = |step: u64| format!("{step}/{}", r.steps);
        let (state, step, detail) = match s {
            State::Done => ("done", progress(r.steps), String::new()),
            State::Failed(e) => ("failed", String::new(), e.clone()),
            State::Running(c) => (
                "running",
                progress(c.step),
                format!(
                    "{}, heartbeat {:.0} s ago",
                    c.who(),
                    (now - c.heartbeat).max(0.0)
                ),
            ),
            State::Stale(c, why) => (
                "stale",
                progress(c.step),
                format!("{why}; the next task to want it takes it over"),
            ),
            State::Partial(step) => (
                "partial",
                progress(*step),
                "checkpointed; resumes when a task runs it".into(),
            ),
            State::Waiting => ("waiting", String::new(), String::new()),
        };
        let left = match s {
            State::Done | State::Failed(_) => 0.0,
            State::Running(c) | State::Stale(c, _) => 1.0 - c.step as f64 / r.steps.max(1) as f64,
            State::Partial(step) => 1.0 - *step as f64 / r.steps.max(1) as f64,
            State::Waiting => 1.0,
        };
        remaining += left.clamp(0.0, 1.0) * r.cost;
        println!(
            "{:<6} {:<8} {:<8} {:>21}  {detail}",
            format!("{:03}", r.point),
            r.replica,
            state,
            step
        );
    }
    if tally.missing() == 0 {
        let what = if tally.failed > 0 {
            "finished, some runs failed"
        } else {
            "complete"
        };
        println!("the sweep is {what}; selm sweep ... --collect aggregates it");
        return;
    }
    match seconds_per_cost(plan, &states) {
        Some(rate) => {
            let at_once = tally.running.max(1);
            println!(
                "estimated time left: {} ({} runs at once, at the pace of the {} runs done)",
                duration(remaining * rate / at_once as f64),
                at_once,
                tally.done
            );
        }
        None => println!("estimated time left: unknown until a run completes"),
    }
}
