//! Claims: how tasks that share nothing but a filesystem (the shards of a Slurm array, MPI
//! ranks, a sweep started twice) never write one run at once.
//!
//! A run's claims are files `claim.G` in its directory, G = 0, 1, 2, ...; the claim in
//! force is the one with the highest G. A task claims a run by creating the next file
//! exclusively (`O_EXCL`, atomic on local filesystems and NFS v3 and later), so of two
//! tasks that want the same run exactly one gets it. The holder writes its host, pid, boot
//! id, label, the time and the run's step into its file every beat (a tenth of the stale
//! time, at most 10 s). A claim is taken over, by creating G + 1, when its holder is known
//! dead (same host and boot, no such process) or has not beaten for `stale_after`
//! seconds; the holder that finds a higher claim, or finds it has not confirmed its own
//! for 3/4 of the stale time (it was frozen, or the filesystem is gone), stops its run at the
//! next step boundary without writing more ([`Watch`]). Clocks of the hosts must agree to
//! well within the stale time (NTP does). A finished run (summary.json completed, or
//! failed.json) has no claim: its files are removed once the outcome is on disk.

use crate::run::Watch;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// Who holds (or wants) claims: this process.
#[derive(Clone, Debug)]
pub struct Holder {
    pub host: String,
    /// /proc/sys/kernel/random/boot_id: tells a pid of this boot from one before a reboot.
    pub boot: String,
    pub pid: u32,
    /// "shard 2/5", "mpi rank 3", "sweep".
    pub label: String,
}

impl Holder {
    pub fn this_process(label: String) -> Holder {
        Holder {
            host: selm_io::host::host_name(),
            boot: selm_io::host::boot_id(),
            pid: std::process::id(),
            label,
        }
    }
}

/// What a claim file says.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ClaimInfo {
    pub host: String,
    #[serde(default)]
    pub boot: String,
    pub pid: u32,
    pub label: String,
    /// Unix time of the claim and of the last beat [s].
    pub claimed: f64,
    pub heartbeat: f64,
    /// The run's step at the last beat, of `steps`.
    pub step: u64,
    pub steps: u64,
}

impl ClaimInfo {
    /// "node7 pid 4711 (shard 2/5)".
    pub fn who(&self) -> String {
        format!("{} pid {} ({})", self.host, self.pid, self.label)
    }
}

pub fn now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// The claim files of a run directory, by generation.
fn generations(dir: &Path) -> Vec<(u64, PathBuf)> {
    let mut g: Vec<(u64, PathBuf)> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().to_string();
            let gen = name.strip_prefix("claim.")?.parse().ok()?;
            Some((gen, e.path()))
        })
        .collect();
    g.sort();
    g
}

/// The claim in force on a run, if any: its generation and what it says. A file just
/// created and not yet written reads as a fresh claim of an unknown holder.
pub fn current(dir: &Path) -> Option<(u64, ClaimInfo)> {
    let (gen, path) = generations(dir).pop()?;
    let info = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str::<ClaimInfo>(&t).ok())
        .unwrap_or_else(|| {
            let t = std::fs::metadata(&path)
                .and_then(|m| m.modified())
                .ok()
                .and_then(|m| m.duration_since(UNIX_EPOCH).ok())
                .map_or_else(now, |d| d.as_secs_f64());
            ClaimInfo {
                host: "?".into(),
                boot: String::new(),
                pid: 0,
                label: "being written".into(),
                claimed: t,
                heartbeat: t,
                step: 0,
                steps: 0,
            }
        });
    Some((gen, info))
}

/// Removes every claim of a complete run: a holder killed between writing the run's
/// outcome and releasing its claim leaves it behind, and no task will ever take it (a
/// complete run is skipped). A live holder of a complete run only releases it, which
/// tolerates the files being gone.
pub fn clear_complete(dir: &Path) {
    for (_, p) in generations(dir) {
        let _ = std::fs::remove_file(p);
    }
}

/// Whether a claim's holder may still be working, and if not, why.
pub enum Liveness {
    Alive,
    Dead(String),
}

pub fn liveness(info: &ClaimInfo, me: &Holder, stale_after: f64) -> Liveness {
    let same_boot = info.host == me.host && !me.boot.is_empty() && info.boot == me.boot;
    if same_boot && info.pid != me.pid && selm_io::host::process_gone(info.pid) {
        return Liveness::Dead(format!("{}: no such process on this host", info.who()));
    }
    let silent = now() - info.heartbeat;
    if silent > stale_after {
        Liveness::Dead(format!(
            "{}: no heartbeat for {silent:.0} s (over --stale-after {stale_after} s)",
            info.who()
        ))
    } else {
        Liveness::Alive
    }
}

/// A claim this process holds: its file, what it says, and the watch it shares with the
/// run (the step it reached; whether the claim still holds).
pub struct Lease {
    dir: PathBuf,
    gen: u64,
    info: Mutex<ClaimInfo>,
    pub watch: Arc<Watch>,
}

/// What [`acquire`] found.
pub enum Acquired {
    /// This process holds the run now; `took_over` is the dead holder's claim, if any.
    Lease {
        lease: Arc<Lease>,
        took_over: Option<String>,
    },
    /// Another live task holds it.
    Held(ClaimInfo),
}

/// Claims the run in `dir` (created if needed) for `me`, or says who holds it.
pub fn acquire(dir: &Path, me: &Holder, steps: u64, stale_after: f64) -> Result<Acquired> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create the run directory {}", dir.display()))?;
    let mut took_over = None;
    // a lost race re-reads the claim in force; a few rounds settle any contention
    for _ in 0..16 {
        let gen = match current(dir) {
            None => 0,
            Some((g, info)) => match liveness(&info, me, stale_after) {
                Liveness::Alive => return Ok(Acquired::Held(info)),
                Liveness::Dead(why) => {
                    took_over = Some(why);
                    g + 1
                }
            },
        };
        let t = now();
        let info = ClaimInfo {
            host: me.host.clone(),
            boot: me.boot.clone(),
            pid: me.pid,
            label: me.label.clone(),
            claimed: t,
            heartbeat: t,
            step: 0,
            steps,
        };
        let path = dir.join(format!("claim.{gen}"));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
        {
            Ok(mut f) => {
                use std::io::Write;
                let text = serde_json::to_vec_pretty(&info)?;
                f.write_all(&text)
                    .and_then(|()| f.sync_all())
                    .with_context(|| format!("cannot write the claim {}", path.display()))?;
                // the dead holder's files are history now
                for (g, p) in generations(dir) {
                    if g < gen {
                        let _ = std::fs::remove_file(p);
                    }
                }
                let lease = Arc::new(Lease {
                    dir: dir.to_path_buf(),
                    gen,
                    info: Mutex::new(info),
                    watch: Arc::new(Watch::new(Duration::from_secs_f64(0.75 * stale_after))),
                });
                return Ok(Acquired::Lease { lease, took_over });
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => {
                return Err(e)
                    .with_context(|| format!("cannot create the claim {}", path.display()))
            }
        }
    }
    anyhow::bail!(
        "{}: the claim keeps changing hands (16 tries); is --stale-after shorter than the heartbeat?",
        dir.display()
    )
}

impl Lease {
    fn path(&self) -> PathBuf {
        self.dir.join(format!("claim.{}", self.gen))
    }

    /// One beat: if a higher claim exists or ours is gone, the lease is lost; otherwise our
    /// file gets the time and the run's step, and the watch is confirmed.
    pub fn beat(&self) {
        if self.watch.is_lost() {
            return;
        }
        let gens = generations(&self.dir);
        let ours = gens.iter().any(|(g, _)| *g == self.gen);
        if !ours || gens.iter().any(|(g, _)| *g > self.gen) {
            self.watch.lose();
            return;
        }
        let mut info = self.info.lock().expect("not poisoned");
        info.heartbeat = now();
        info.step = self.watch.step.load(Ordering::Relaxed);
        let written = serde_json::to_vec_pretty(&*info)
            .map_err(anyhow::Error::from)
            .and_then(|b| selm_io::atomic::write_atomic(&self.path(), &b));
        if written.is_ok() {
            self.watch.confirm();
        }
    }

    /// Ends the claim once the run's outcome is on disk (not when it was lost: the files
    /// are the new holder's then).
    pub fn release(&self) {
        if self.watch.is_lost() {
            return;
        }
        for (g, p) in generations(&self.dir) {
            if g <= self.gen {
                let _ = std::fs::remove_file(p);
            }
        }
    }
}

/// The leases of this process, beaten by one thread.
#[derive(Default)]
pub struct Beats {
    leases: Mutex<Vec<Arc<Lease>>>,
}

impl Beats {
    pub fn add(&self, lease: &Arc<Lease>) {
        self.leases
            .lock()
            .expect("not poisoned")
            .push(lease.clone());
    }

    pub fn remove(&self, lease: &Arc<Lease>) {
        self.leases
            .lock()
            .expect("not poisoned")
            .retain(|l| !Arc::ptr_eq(l, lease));
    }

    /// Beats every lease each `interval` until `done` is set.
    pub fn keep(&self, interval: Duration, done: &std::sync::atomic::AtomicBool) {
        let tick = Duration::from_millis(50).min(interval);
        let mut since = Duration::ZERO;
        while !done.load(Ordering::Relaxed) {
            std::thread::sleep(tick);
            since += tick;
            if since >= interval {
                since = Duration::ZERO;
                let leases: Vec<Arc<Lease>> = self.leases.lock().expect("not poisoned").clone();
                for l in leases {
                    l.beat();
                }
            }
        }
    }
}

/// The beat interval for a stale time: a tenth of it, between 50 ms and 10 s.
pub fn beat_interval(stale_after: f64) -> Duration {
    Duration::from_secs_f64((stale_after / 10.0).clamp(0.05, 10.0))
}
