//! A sweep's plan: its points (every combination of the parameter lists, or the lists
//! zipped), its runs (point x replica, each with its seed, case, identity, directory, cost
//! and built system), the record of the plan in the output directory, and the shares of
//! the runs among shards.

use super::Args;
use anyhow::{bail, Result};
use selm_core::noise::Streams;
use selm_io::case;
use selm_io::output;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The file that names the sweep a directory holds: its runs' case hashes, fingerprinted.
pub const PLAN: &str = "sweep-plan.json";

/// One point: its index and its overrides (key, TOML value).
#[derive(Clone, Debug)]
pub struct Point {
    pub index: usize,
    pub values: Vec<(String, toml::Value)>,
}

/// One run of the sweep: its point, replica, seed, case (typed values applied), identity,
/// directory, expected cost and its built system (taken by the job that runs it).
pub struct SweepRun {
    pub point: usize,
    pub replica: u64,
    pub case: case::Case,
    pub hash: String,
    pub dir: PathBuf,
    /// Steps to run.
    pub steps: u64,
    /// Expected cost: steps times mesh cells (what a step's FFTs scale with).
    pub cost: f64,
    pub built: Mutex<Option<case::Built>>,
}

impl SweepRun {
    /// "point 3 replica 1", for messages.
    pub fn name(&self) -> String {
        format!("point {} replica {}", self.point, self.replica)
    }
}

/// Everything a sweep runs, built (and so checked) before any run starts.
pub struct Plan {
    pub out: PathBuf,
    pub source: String,
    pub points: Vec<Point>,
    pub replicas: u64,
    /// Point-major, replica-minor: the order of the single-machine sweep.
    pub runs: Vec<SweepRun>,
    pub zipped: bool,
}

/// How the runs are shared among shards.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Balance {
    /// Balanced by expected cost (steps x mesh cells): longest first, each to the least
    /// loaded shard.
    Cost,
    /// Run i to shard i mod N (for comparison).
    RoundRobin,
}

impl Plan {
    /// Reads the case, applies --set, --quick and --replicas, and builds every run.
    pub fn build(a: &Args) -> Result<Plan> {
        let text = case::read_text(&a.case).map_err(|e| anyhow::anyhow!("case file {e}"))?;
        let source = a.case.display().to_string();
        let fail = |e: case::CaseError| anyhow::anyhow!("{source}: {e}");
        let tree = case::parse_tree(&text, &a.set).map_err(fail)?;
        let dir = case::case_dir(Some(&a.case));
        let first = case::from_tree_at(tree.clone(), Some(dir)).map_err(fail)?;
        let Some(sw) = first.sweep.clone() else {
            bail!("{source}: no [sweep] table; add one (see docs/case-file.md) or use selm run");
        };
        // the quick overrides are typed values put into the tree; they may change the
        // sweep itself (its replicas, say)
        let mut common = tree;
        if a.quick {
            for (k, v) in &sw.quick {
                case::apply_value(&mut common, k, v.clone()).map_err(fail)?;
            }
        }
        let base = case::from_tree_at(common.clone(), Some(dir)).map_err(fail)?;
        let sw = base.sweep.clone().unwrap_or(sw);
        let pts = points(&sw).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
        let replicas = match (a.replicas, sw.replicas) {
            (Some(r), _) => r,
            (None, Some(r)) if r >= 1 => r as u64,
            (None, Some(r)) => bail!("{source}: sweep.replicas: {r}; give at least 1"),
            (None, None) => 1,
        };
        if replicas == 0 {
            bail!("--replicas 0: give at least 1");
        }
        // every run's case, built once here (so every point is checked before any runs)
        let streams = Streams::new(base.seed);
        let mut runs = Vec::new();
        for p in &pts {
            let point_err =
                |e: case::CaseError| anyhow::anyhow!("{source}: point {}: {e}", p.index);
            let mut t = common.clone();
            for (k, v) in &p.values {
                case::apply_value(&mut t, k, v.clone()).map_err(point_err)?;
            }
            let at_point = case::from_tree_at(t, Some(dir)).map_err(point_err)?;
            for r in 0..replicas {
                let mut c = at_point.clone();
                c.seed = streams.replica_seed(p.index as u64 * replicas + r);
                let built = case::build(&c).map_err(point_err)?;
                let hash = c.hash().map_err(point_err)?;
                let dir = a
                    .out
                    .join(format!("point-{:03}", p.index))
                    .join(format!("replica-{r}"));
                let n = built.system.params.grid.n;
                runs.push(SweepRun {
                    point: p.index,
                    replica: r,
                    case: c,
                    hash,
                    dir,
                    steps: built.steps,
                    cost: built.steps as f64 * (n[0] * n[1] * n[2]) as f64,
                    built: Mutex::new(Some(built)),
                });
            }
        }
        Ok(Plan {
            out: a.out.clone(),
            source,
            points: pts,
            replicas,
            runs,
            zipped: sw.mode == "zip",
        })
    }

    /// The shard (0-based) of every run, among `shards`: a pure function of the plan, so
    /// that every task of an array computes the same shares with no coordination.
    pub fn shares(&self, shards: usize, balance: Balance) -> Vec<usize> {
        let costs: Vec<f64> = self.runs.iter().map(|r| r.cost).collect();
        shares(&costs, shards, balance)
    }

    /// The run indices from the most to the least expensive (ties in plan order).
    pub fn longest_first(&self) -> Vec<usize> {
        let costs: Vec<f64> = self.runs.iter().map(|r| r.cost).collect();
        longest_first(&costs)
    }

    /// Removes what killed writers left in the sweep's own files (the directory and its
    /// plots; each run's directory is cleaned by the run that claims it): a writer of this
    /// host that is gone, or one untouched for `stale_after` seconds.
    pub fn remove_abandoned_temporaries(&self, stale_after: f64) {
        for dir in [self.out.clone(), self.out.join("plots")] {
            crate::run::remove_abandoned_temporaries(&dir, stale_after, false);
        }
    }

    /// Checks the output directory, removes the temporaries of writers that are gone
    /// ([`Plan::remove_abandoned_temporaries`]) and records this plan in it (see
    /// [`record_plan`]).
    pub fn record(&self, force: bool, stale_after: f64) -> Result<()> {
        output::prepare_dir(&self.out)?;
        self.remove_abandoned_temporaries(stale_after);
        let hashes: Vec<&str> = self.runs.iter().map(|r| r.hash.as_str()).collect();
        record_plan(&self.out, &hashes, &self.source, force)
    }
}

/// Shares by cost: the longest-processing-time-first rule (each run, most expensive
/// first, to the shard with the least cost so far; ties to the lower shard), whose
/// largest share is within 4/3 of the best possible; or round-robin.
pub fn shares(costs: &[f64], shards: usize, balance: Balance) -> Vec<usize> {
    let shards = shards.max(1);
    match balance {
        Balance::RoundRobin => (0..costs.len()).map(|i| i % shards).collect(),
        Balance::Cost => {
            let order = longest_first(costs);
            let mut load = vec![0.0f64; shards];
            let mut share = vec![0; costs.len()];
            for i in order {
                let s = (0..shards)
                    .min_by(|&a, &b| load[a].total_cmp(&load[b]).then(a.cmp(&b)))
                    .unwrap_or(0);
                load[s] += costs[i];
                share[i] = s;
            }
            share
        }
    }
}

/// Indices by cost, most expensive first, ties in index order.
fn longest_first(costs: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|&a, &b| costs[b].total_cmp(&costs[a]).then(a.cmp(&b)));
    order
}

/// Refuses an output directory that holds a different sweep (none of its runs is a run of
/// this one) or point directories of an unknown one, unless `force`; with `force`, the
/// other sweep's runs are removed. An edited sweep (some runs in common, e.g. one point
/// changed) goes on: the runs in common are complete and kept, the others are run again.
/// Then records this sweep's plan (the same bytes from every shard: written atomically,
/// any of them may write it).
fn record_plan(out: &Path, hashes: &[&str], source: &str, force: bool) -> Result<()> {
    let fingerprint = format!("{:016x}", selm_io::hash::fnv1a(hashes.join(",").as_bytes()));
    let plan = out.join(PLAN);
    // the listing before the plan: a shard that started at the same moment writes its plan
    // before its first run directory, so point directories seen here mean a plan readable
    // below (read the other way round, a fresh sweep could look like an unknown one)
    let has_points = std::fs::read_dir(out).is_ok_and(|d| {
        d.flatten()
            .any(|e| e.file_name().to_string_lossy().starts_with("point-"))
    });
    let held = std::fs::read_to_string(&plan)
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok());
    let shared = held.as_ref().map_or(0, |v| {
        let old: Vec<&str> = v["runs"]
            .as_array()
            .map(|a| a.iter().filter_map(|h| h.as_str()).collect())
            .unwrap_or_default();
        hashes.iter().filter(|h| old.contains(h)).count()
    });
    // whether the directory holds something else than exactly this sweep
    let differs = held
        .as_ref()
        .map_or(has_points, |v| v["fingerprint"] != fingerprint.as_str());
    if differs && (shared == 0 || force) {
        let what = held
            .as_ref()
            .map_or("runs of an unknown sweep".to_string(), |v| {
                format!(
                    "a different sweep (from {}, {} runs, none of them a run of this one)",
                    v["case_source"].as_str().unwrap_or("?"),
                    v["runs"].as_array().map_or(0, |a| a.len())
                )
            });
        if !force {
            bail!(
                "--out {}: the directory holds {what}; choose another --out, or pass --force to replace it",
                out.display()
            );
        }
        for e in std::fs::read_dir(out)?.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if name.starts_with("point-") || name == "plots" {
                std::fs::remove_dir_all(e.path())?;
            }
        }
    } else if differs {
        eprintln!(
            "selm sweep: {} edited since its last run here: {shared} of {} runs carried over, the others run again",
            held.as_ref()
                .and_then(|v| v["case_source"].as_str())
                .unwrap_or("the sweep"),
            hashes.len()
        );
    }
    if held.is_some() && !differs {
        // already recorded (by this task before, or by another shard)
        return Ok(());
    }
    selm_io::summary::write_summary_as(
        out,
        PLAN,
        &json!({"fingerprint": fingerprint, "case_source": source, "runs": hashes}),
    )
}

fn points(sw: &case::SweepConfig) -> Result<Vec<Point>> {
    // the x parameter first (the plots' axis), the others in sorted order
    let mut keys: Vec<&String> = sw.parameters.keys().collect();
    if let Some(x) = &sw.x {
        let Some(i) = keys.iter().position(|k| *k == x) else {
            bail!("sweep.x: \"{x}\" is not one of sweep.parameters {keys:?}");
        };
        let k = keys.remove(i);
        keys.insert(0, k);
    }
    let lists: Vec<&Vec<toml::Value>> = keys.iter().map(|k| &sw.parameters[*k]).collect();
    if keys.is_empty() {
        bail!("sweep.parameters: empty; give at least one \"key.path\" = [values]");
    }
    if let Some((k, _)) = sw.parameters.iter().find(|(_, v)| v.is_empty()) {
        bail!("sweep.parameters.\"{k}\": an empty list; give at least one value");
    }
    let combos: Vec<Vec<usize>> = match sw.mode.as_str() {
        "zip" => {
            let n = lists[0].len();
            if let Some((k, v)) = sw.parameters.iter().find(|(_, v)| v.len() != n) {
                bail!(
                    "sweep.parameters.\"{k}\": {} values, but zip needs every list as long as the first ({n})",
                    v.len()
                );
            }
            (0..n).map(|i| vec![i; keys.len()]).collect()
        }
        "product" => {
            let mut all = vec![vec![]];
            for l in &lists {
                all = all
                    .into_iter()
                    .flat_map(|c: Vec<usize>| {
                        (0..l.len()).map(move |i| {
                            let mut c = c.clone();
                            c.push(i);
                            c
                        })
                    })
                    .collect();
            }
            all
        }
        other => bail!("sweep.mode: \"{other}\" is not known; use \"product\" or \"zip\""),
    };
    Ok(combos
        .into_iter()
        .enumerate()
        .map(|(index, c)| Point {
            index,
            values: keys
                .iter()
                .zip(&lists)
                .zip(c)
                .map(|((k, l), i)| (k.to_string(), l[i].clone()))
                .collect(),
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cost rule: every run in exactly one shard, the same shares on every call, and
    /// the largest share within 4/3 of the lower bound max(total / N, largest run)
    /// (Graham's bound for longest-first), where round-robin can be far off.
    #[test]
    fn cost_shares_are_deterministic_and_balanced() {
        let costs: Vec<f64> = (0..24)
            .map(|i| 1.0e5 * (1 + (i * 7919) % 13) as f64)
            .collect();
        for n in [1, 2, 3, 5, 8] {
            let s = shares(&costs, n, Balance::Cost);
            assert_eq!(s, shares(&costs, n, Balance::Cost));
            assert!(s.iter().all(|&k| k < n));
            let mut load = vec![0.0; n];
            for (i, &k) in s.iter().enumerate() {
                load[k] += costs[i];
            }
            let total: f64 = costs.iter().sum();
            let big = costs.iter().cloned().fold(0.0, f64::max);
            let bound = (total / n as f64).max(big);
            let worst = load.iter().cloned().fold(0.0, f64::max);
            assert!(
                worst <= 4.0 / 3.0 * bound + 1e-9,
                "n {n}: {worst} vs {bound}"
            );
        }
        // costs 9, 1, 9, 1 on two shards: round-robin puts both 9s on one shard
        let c = [9.0, 1.0, 9.0, 1.0];
        assert_eq!(shares(&c, 2, Balance::RoundRobin), vec![0, 1, 0, 1]);
        let s = shares(&c, 2, Balance::Cost);
        assert_ne!(s[0], s[2]);
    }
}
