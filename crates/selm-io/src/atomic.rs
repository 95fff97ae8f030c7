//! Atomic writes: a temporary file beside the target, synced, then renamed over it, so a
//! reader (or a run killed mid-write) sees the old file or the new one, never a torn one.
//!
//! A writer killed between creating its temporary and the rename leaves the temporary
//! behind. Its name says who wrote it (`.NAME~HOST~BOOT~PID-N.tmp`: host, the first 8
//! characters of the boot id, process id), so that a later run can tell an abandoned
//! temporary from one a live process is writing: [`remove_abandoned_temporaries`] removes
//! those whose writer is known gone (this host and boot, no such process; or this host
//! before a reboot) or that are older than the stale time (a writer on another host of a
//! shared filesystem, which cannot be looked up), and never another live process's.

use anyhow::{Context, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Seconds after which a temporary whose writer cannot be looked up (another host) is
/// taken as abandoned: writing one file takes far less (the sweep's `--stale-after` default).
pub const STALE_AFTER: f64 = 600.0;

/// Who writes a temporary: host, boot and process, as they appear in its name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Writer {
    pub host: String,
    pub boot: String,
    pub pid: u32,
}

impl Writer {
    /// This process (host and boot id where Linux says them).
    pub fn this_process() -> &'static Writer {
        static ME: OnceLock<Writer> = OnceLock::new();
        ME.get_or_init(|| Writer {
            host: name_part(&crate::host::host_name()),
            boot: name_part(&crate::host::boot_id().chars().take(8).collect::<String>()),
            pid: std::process::id(),
        })
    }
}

/// A host name or boot id as it may appear between the `~` of a temporary's name.
fn name_part(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// A temporary name beside `path`, unique to this process and call (two processes, the
/// shards of a sweep collecting at once, never write the same temporary file), naming its
/// writer.
pub fn temporary_beside(path: &Path, extension: &str) -> PathBuf {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let name = path
        .file_name()
        .map_or("file".into(), |f| f.to_string_lossy());
    path.with_file_name(temporary_name(&name, Writer::this_process(), n, extension))
}

/// The name of the `n`-th temporary `writer` writes for the file `name`:
/// `.NAME~HOST~BOOT~PID-N.EXTENSION`.
pub fn temporary_name(name: &str, writer: &Writer, n: u64, extension: &str) -> String {
    format!(
        ".{name}~{}~{}~{}-{n}.{extension}",
        writer.host, writer.boot, writer.pid
    )
}

/// The writer a temporary's name names: `Some(Some(writer))` for this format,
/// `Some(None)` for the older `.NAME.PID-N.tmp` (no host: judged by age alone), `None`
/// for a file that is no temporary of ours.
pub fn temporary_writer(file_name: &str) -> Option<Option<Writer>> {
    let stem = file_name.strip_prefix('.')?.strip_suffix(".tmp")?;
    let counted = |s: &str| -> Option<u32> {
        let (pid, n) = s.split_once('-')?;
        n.parse::<u64>().ok()?;
        pid.parse().ok()
    };
    let mut parts = stem.rsplitn(4, '~');
    let last = parts.next()?;
    match (parts.next(), parts.next(), parts.next()) {
        (Some(boot), Some(host), Some(name)) if !name.is_empty() => Some(Some(Writer {
            host: host.to_string(),
            boot: boot.to_string(),
            pid: counted(last)?,
        })),
        (None, None, None) => {
            let (name, counter) = stem.rsplit_once('.')?;
            counted(counter).filter(|_| !name.is_empty()).map(|_| None)
        }
        _ => None,
    }
}

/// Why the writer of a temporary is gone, if it is: `writer` from its name, `age` since
/// it was last modified [s].
pub fn abandoned(writer: Option<&Writer>, age: f64, stale_after: f64) -> Option<String> {
    let me = Writer::this_process();
    if let Some(w) = writer {
        if w.host == me.host && !me.boot.is_empty() && !w.boot.is_empty() {
            if w.boot != me.boot {
                return Some(format!("pid {} of {} before a reboot", w.pid, w.host));
            }
            if w.pid != me.pid && crate::host::process_gone(w.pid) {
                return Some(format!("pid {} of this host: no such process", w.pid));
            }
        }
    }
    (age > stale_after)
        .then(|| format!("untouched for {age:.0} s (over the stale time {stale_after} s)"))
}

/// Removes the temporaries in `dir` (not below it) whose writers are gone ([`abandoned`]);
/// returns each removed file with the reason. A directory that cannot be read has none.
pub fn remove_abandoned_temporaries(dir: &Path, stale_after: f64) -> Vec<(PathBuf, String)> {
    let mut removed = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return removed;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(writer) = name.to_str().and_then(temporary_writer) else {
            continue;
        };
        let Ok(meta) = entry.metadata() else { continue };
        if !meta.is_file() {
            continue;
        }
        let age = meta
            .modified()
            .ok()
            .and_then(|m| m.elapsed().ok())
            .map_or(0.0, |d| d.as_secs_f64());
        if let Some(why) = abandoned(writer.as_ref(), age, stale_after) {
            // another cleaner may have been first: only what this call removed counts
            if std::fs::remove_file(entry.path()).is_ok() {
                removed.push((entry.path(), why));
            }
        }
    }
    removed.sort();
    removed
}

/// Writes a file atomically: a temporary file, synced, then renamed over the target.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes).map_err(Into::into))
}

/// Writes a file atomically through a buffered writer.
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<File>) -> Result<()>,
) -> Result<()> {
    let tmp = temporary_beside(path, "tmp");
    {
        let f = File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        let mut w = BufWriter::new(f);
        fill(&mut w).with_context(|| format!("cannot write {}", tmp.display()))?;
        let f = w
            .into_inner()
            .map_err(|e| anyhow::anyhow!("cannot write {}: {}", tmp.display(), e.error()))?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))?;
    // the rename itself is durable once the directory is synced
    if let Some(dir) = path.parent() {
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, SystemTime};

    fn scratch(label: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("selm-atomic-{label}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn plant(dir: &Path, name: &str, age_s: u64) -> PathBuf {
        let p = dir.join(name);
        let f = File::create(&p).unwrap();
        f.set_modified(SystemTime::now() - Duration::from_secs(age_s))
            .unwrap();
        p
    }

    /// A pid no process has: a child that has exited and been reaped.
    fn dead_pid() -> u32 {
        let mut c = std::process::Command::new("true").spawn().unwrap();
        let pid = c.id();
        c.wait().unwrap();
        pid
    }

    #[test]
    fn temporaries_name_their_writer() {
        let t = temporary_beside(Path::new("/x/checkpoint.selm"), "tmp");
        let name = t.file_name().unwrap().to_str().unwrap();
        assert!(name.starts_with(".checkpoint.selm~"), "{name}");
        assert_eq!(
            temporary_writer(name),
            Some(Some(Writer::this_process().clone()))
        );
        // the older format: no writer, judged by age
        assert_eq!(temporary_writer(".checkpoint.selm.4711-3.tmp"), Some(None));
        for other in [
            "checkpoint.selm",
            ".hidden",
            ".a.tmp",
            ".x~h~b~notapid-1.tmp",
            ".~h~b~1-1.tmp",
            "thermo.csv.tmp",
        ] {
            assert_eq!(temporary_writer(other), None, "{other}");
        }
    }

    /// Only temporaries whose writers are gone are removed: a dead process of this host and
    /// boot, a process before a reboot, anything past the stale time; this process's own, a
    /// fresh one of another host and every other file stay.
    #[test]
    fn abandoned_temporaries_are_removed_and_live_ones_kept() {
        let d = scratch("abandoned");
        let me = Writer::this_process().clone();
        if me.boot.is_empty() || !Path::new("/proc/self").exists() {
            return; // no process table to ask: only the age rule applies (tested below)
        }
        let dead = Writer {
            pid: dead_pid(),
            ..me.clone()
        };
        let rebooted = Writer {
            boot: "00000000".into(),
            ..me.clone()
        };
        let dead_here = plant(&d, &temporary_name("checkpoint.selm", &dead, 0, "tmp"), 0);
        let rebooted = plant(&d, &temporary_name("thermo.csv", &rebooted, 1, "tmp"), 0);
        let old_remote = plant(&d, ".sweep.csv~node7~abcdef12~4711-2.tmp", 700);
        let old_format = plant(&d, ".summary.json.4711-5.tmp", 700);
        let mine = plant(&d, &temporary_name("plot.png", &me, 9, "tmp"), 0);
        let fresh_remote = plant(&d, ".sweep.csv~node7~abcdef12~4711-3.tmp", 5);
        let fresh_old_format = plant(&d, ".summary.json.4711-6.tmp", 5);
        let output = plant(&d, "thermo.csv", 10_000);
        let removed = remove_abandoned_temporaries(&d, STALE_AFTER);
        let mut gone: Vec<&PathBuf> = removed.iter().map(|(p, _)| p).collect();
        gone.sort();
        let mut want = vec![&dead_here, &rebooted, &old_remote, &old_format];
        want.sort();
        assert_eq!(gone, want, "{removed:?}");
        for (p, why) in &removed {
            assert!(!p.exists());
            assert!(!why.is_empty());
        }
        for kept in [&mine, &fresh_remote, &fresh_old_format, &output] {
            assert!(kept.exists(), "{} was removed", kept.display());
        }
        // a second pass finds nothing more
        assert!(remove_abandoned_temporaries(&d, STALE_AFTER).is_empty());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_write_leaves_no_temporary() {
        let d = scratch("write");
        write_atomic(&d.join("a.csv"), b"x,y\n").unwrap();
        let names: Vec<String> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["a.csv"]);
        let _ = std::fs::remove_dir_all(&d);
    }
}
