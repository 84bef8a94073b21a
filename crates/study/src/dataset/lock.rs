//! One writer per shard: an advisory lock on `.lock-shard-K-of-N` in the output directory.
//!
//! The lock is an OS advisory lock (`flock`) on the file, held for the life of the process:
//! the kernel releases it when the process ends in any way, so a killed run never blocks the
//! next one. The file holds the holder's pid, host name and start time, for the message of a
//! second process that finds it taken. The holder deletes the file when it lets the lock go
//! (the process ends normally, whether it ran or was refused), and `--force` deletes the free
//! lock files of other shards: each deletes a file while holding its lock, and a process that
//! locked a file no longer under its name takes the lock again, so this does not race. Only a
//! killed process leaves its file, which the next run of the shard takes over.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::definition::shard::Shard;

/// Why the shard's lock could not be taken.
#[derive(Debug, Error)]
pub enum LockError {
    /// Another process holds it.
    #[error(
        "{}: shard {shard} is being written by another process ({holder}); wait for it to end, or stop it, before running this shard again",
        path.display()
    )]
    Held {
        /// The lock file.
        path: PathBuf,
        /// The shard.
        shard: Shard,
        /// What the lock file says about its holder.
        holder: String,
    },
    /// Another process holds the lock of a shard of another split whose parts overlap this
    /// shard's (shards `K/N` and `J/M` share the parts `p` with `p % N == K` and
    /// `p % M == J`, which exist whenever `K ≡ J (mod gcd(N, M))`).
    #[error(
        "{}: shard {shard} overlaps shard {other}, which another process is writing ({holder}); the shards that write one directory at a time must share one split (all K/{} or all K/{}): wait for it to end, or stop it, before running this shard",
        path.display(), shard.count, other.count
    )]
    Overlaps {
        /// The other shard's lock file.
        path: PathBuf,
        /// This shard.
        shard: Shard,
        /// The other shard.
        other: Shard,
        /// What the other lock file says about its holder.
        holder: String,
    },
    /// `--force` would delete files of a shard that another process is writing (another
    /// study's results, or whole folders of the directory).
    #[error(
        "{}: --force would delete results that another process is writing (shard {other}: {holder}); wait for it to end, or stop it, or choose another --out",
        path.display()
    )]
    Busy {
        /// The other shard's lock file.
        path: PathBuf,
        /// The other shard.
        other: Shard,
        /// What the other lock file says about its holder.
        holder: String,
    },
    /// The lock file could not be opened or locked.
    #[error("could not {op} {}: {source}", path.display())]
    Io {
        /// What was attempted, e.g. `create the lock file`.
        op: &'static str,
        /// The lock file (or the output directory it goes into).
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// A held shard lock; released when dropped (or when the process ends).
#[derive(Debug)]
pub struct ShardLock {
    _file: File,
    /// The lock file.
    pub path: PathBuf,
    /// The shard it locks.
    shard: Shard,
}

impl Drop for ShardLock {
    /// Deletes the lock file while the lock is still held (the file closes after this), when
    /// the name still names it: refused runs once left a lock file of every shard they tried.
    fn drop(&mut self) {
        if same_file(&self._file, &self.path) {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Name of the lock file a writer holds while it decides what the directory holds and claims
/// it with its manifest ([`ClaimLock`]).
pub const CLAIM_LOCK_NAME: &str = ".lock-claim";

/// The directory's claim, held from a writer's scan of what the directory holds until its
/// manifest is stored, by one writer at a time: two writers of different shards (which hold
/// different shard locks) that start together into a fresh directory otherwise both find it
/// empty, and the results of two studies, or of two `--rows-per-part`, were mixed (a Slurm
/// review). Released (and its file deleted) when dropped.
#[derive(Debug)]
pub struct ClaimLock {
    file: File,
    path: PathBuf,
}

impl ClaimLock {
    /// Waits for the claim of `dir` (created); `None` where the lock file cannot be created
    /// (a read-only directory, which no writer can claim either).
    pub fn acquire(dir: &Path) -> Result<Option<ClaimLock>, LockError> {
        let path = dir.join(CLAIM_LOCK_NAME);
        loop {
            let file = match OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
            {
                Ok(f) => f,
                Err(_) => return Ok(None),
            };
            fs4::FileExt::lock(&file).map_err(|source| LockError::Io {
                op: "take the lock on",
                path: path.clone(),
                source,
            })?;
            // A holder deletes the file before it lets go: the lock is then on a file nobody
            // else finds; take the one under the name instead.
            if same_file(&file, &path) {
                return Ok(Some(ClaimLock { file, path }));
            }
        }
    }
}

impl Drop for ClaimLock {
    /// Deletes the lock file while the lock is still held (the file closes after this).
    fn drop(&mut self) {
        if same_file(&self.file, &self.path) {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Name of the lock file of `shard`: `.lock-shard-K-of-N`.
pub fn lock_name(shard: Shard) -> String {
    format!(".lock-shard-{}-of-{}", shard.index, shard.count)
}

impl ShardLock {
    /// Takes the lock of `shard` in `dir` (created), or says who holds it or the lock of an
    /// overlapping shard of another split.
    ///
    /// The overlap is checked after this shard's lock is held, by probing the other splits'
    /// lock files with a shared lock: of two overlapping writers that start together, at least
    /// the later to probe finds the other (both may refuse; neither writes).
    pub fn acquire(dir: &Path, shard: Shard) -> Result<ShardLock, LockError> {
        let lock = Self::acquire_own(dir, shard)?;
        if let Some(err) = overlapping_holder(dir, shard) {
            return Err(err);
        }
        Ok(lock)
    }

    /// Takes the lock of `shard` alone.
    fn acquire_own(dir: &Path, shard: Shard) -> Result<ShardLock, LockError> {
        let path = dir.join(lock_name(shard));
        let io = |op, path: &Path| {
            let path = path.to_owned();
            move |source| LockError::Io {
                op,
                source: crate::dataset::output::name_the_file_in_the_way(&path, source),
                path,
            }
        };
        std::fs::create_dir_all(dir).map_err(io("create the output directory", dir))?;
        // A read-only directory holding a lock file from earlier still gets locked (a finished
        // --resume writes nothing); the holder's details are then not written.
        let (mut file, writable) = match OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
        {
            Ok(f) => (f, true),
            Err(e) => match File::open(&path) {
                Ok(f) => (f, false),
                Err(_) => return Err(io("create the lock file", &path)(e)),
            },
        };
        match try_lock_past_probes(&file) {
            // The file may have been removed (by a --force that found it free) between the
            // open and the lock: then the lock is on a file nobody else can find; take the
            // one under the name instead.
            Ok(()) if !same_file(&file, &path) => return Self::acquire_own(dir, shard),
            Ok(()) => {}
            Err(fs4::TryLockError::WouldBlock) => {
                return Err(LockError::Held {
                    holder: holder_of(&mut file),
                    path,
                    shard,
                });
            }
            Err(fs4::TryLockError::Error(e)) => return Err(io("take the lock on", &path)(e)),
        }
        if writable {
            let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
                .map(|h| h.trim().to_owned())
                .or_else(|_| std::env::var("HOSTNAME"))
                .unwrap_or_else(|_| "unknown host".to_owned());
            let text = format!(
                "pid {}\nhost {host}\nsince {}\n",
                std::process::id(),
                crate::dataset::manifest::utc_now()
            );
            file.set_len(0)
                .and_then(|()| file.rewind())
                .and_then(|()| file.write_all(text.as_bytes()))
                .and_then(|()| file.flush())
                .map_err(io("write the holder into the lock file", &path))?;
        }
        Ok(ShardLock {
            _file: file,
            path,
            shard,
        })
    }

    /// The shard this lock holds.
    pub fn shard(&self) -> Shard {
        self.shard
    }
}

/// Tries, for up to [`PROBE_WAIT`], for the exclusive lock of `file`: a probe (`status`, or
/// another split's writer checking for overlap) holds a shared lock for an instant, and a writer
/// that met one refused as if the shard were being written.
const PROBE_WAIT: std::time::Duration = std::time::Duration::from_millis(200);

fn try_lock_past_probes(file: &File) -> Result<(), fs4::TryLockError> {
    let start = std::time::Instant::now();
    loop {
        match fs4::FileExt::try_lock(file) {
            Err(fs4::TryLockError::WouldBlock) if start.elapsed() < PROBE_WAIT => {
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
            other => return other,
        }
    }
}

/// The first lock file in `dir`, in name order, of a shard that `wanted` accepts and that a
/// live process holds: its path, shard and what it says about its holder.
fn live_holder(dir: &Path, wanted: impl Fn(Shard) -> bool) -> Option<(PathBuf, Shard, String)> {
    let entries = std::fs::read_dir(dir).ok()?;
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .collect();
    names.sort();
    names.into_iter().find_map(|name| {
        let other = parse_lock_name(&name).filter(|&o| wanted(o))?;
        let path = dir.join(&name);
        let mut file = File::open(&path).ok()?;
        match fs4::FileExt::try_lock_shared(&file) {
            Err(fs4::TryLockError::WouldBlock) => Some((path, other, holder_of(&mut file))),
            // Free (the probe's shared lock ends with the file), or not lockable: no writer.
            _ => None,
        }
    })
}

/// A shard's lock file found in a result directory, for `status`.
#[derive(Debug, Clone, PartialEq)]
pub struct FoundLock {
    /// The file.
    pub path: PathBuf,
    /// Its shard.
    pub shard: Shard,
    /// What it says about its holder when a live process holds it; `None` when nobody does
    /// (left by a writer that was killed: harmless, the next run of that shard or `--force`
    /// removes it).
    pub live_holder: Option<String>,
}

/// The shards' lock files in `dir`, in name order, each with whether a live process holds it.
/// A writer that ends deletes its lock file, so a file nobody holds was left by a kill.
pub fn shard_locks(dir: &Path) -> Vec<FoundLock> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .collect();
    names.sort();
    names
        .into_iter()
        .filter_map(|name| {
            let shard = parse_lock_name(&name)?;
            let path = dir.join(&name);
            let mut file = File::open(&path).ok()?;
            let live_holder = match fs4::FileExt::try_lock_shared(&file) {
                Err(fs4::TryLockError::WouldBlock) => Some(holder_of(&mut file)),
                _ => None,
            };
            Some(FoundLock {
                path,
                shard,
                live_holder,
            })
        })
        .collect()
}

/// The first lock file in `dir` of a shard of another split that overlaps `shard` and that a
/// live process holds, as the error to report.
fn overlapping_holder(dir: &Path, shard: Shard) -> Option<LockError> {
    live_holder(dir, |o| o.count != shard.count && overlap(shard, o)).map(
        |(path, other, holder)| LockError::Overlaps {
            holder,
            path,
            shard,
            other,
        },
    )
}

/// Refuses with [`LockError::Busy`] when a live process holds the lock of any shard in `dir`
/// but `shard` (whose lock this process holds): for `--force`, before it deletes what other
/// shards or studies may be writing.
pub fn refuse_if_another_writes(dir: &Path, shard: Shard) -> Result<(), LockError> {
    match live_holder(dir, |o| o != shard) {
        Some((path, other, holder)) => Err(LockError::Busy {
            path,
            other,
            holder,
        }),
        None => Ok(()),
    }
}

/// What the lock file `file` says about its holder (pid, host, start), on one line.
fn holder_of(file: &mut File) -> String {
    let mut holder = String::new();
    let _ = file.read_to_string(&mut holder);
    let holder = holder.trim().replace('\n', ", ");
    if holder.is_empty() {
        "no details recorded".to_owned()
    } else {
        holder
    }
}

/// Whether shards `a` and `b` own a common part: `a.index ≡ b.index (mod gcd)` of the counts.
fn overlap(a: Shard, b: Shard) -> bool {
    let (mut x, mut y) = (a.count, b.count);
    while y != 0 {
        (x, y) = (y, x % y);
    }
    a.index % x == b.index % x
}

/// The shard of the lock file name `name` (`.lock-shard-K-of-N`), if it is one.
fn parse_lock_name(name: &str) -> Option<Shard> {
    let (k, n) = name.strip_prefix(".lock-shard-")?.split_once("-of-")?;
    let (index, count) = (k.parse::<u32>().ok()?, n.parse::<u32>().ok()?);
    (index < count).then_some(Shard { index, count })
}

/// Whether `path` names the open `file` (and not another file created since).
fn same_file(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// Whether `name` is the name of a lock file: a shard's, or the claim's.
pub fn is_lock_name(name: &str) -> bool {
    name == CLAIM_LOCK_NAME
        || name
            .strip_prefix(".lock-shard-")
            .and_then(|n| n.split_once("-of-"))
            .is_some_and(|(k, n)| k.parse::<u32>().is_ok() && n.parse::<u32>().is_ok())
}

/// Deletes the lock file `path` unless a process holds it; returns whether it was deleted.
/// It is deleted while locked, and [`ShardLock::acquire`] checks that the file it locked is
/// still the one under the name, so no two processes can hold one shard's lock.
pub fn remove_if_free(path: &Path) -> Result<bool, LockError> {
    let io = |op| {
        let path = path.to_owned();
        move |source| LockError::Io { op, path, source }
    };
    let file = match OpenOptions::new().read(true).write(true).open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(false),
        Err(e) => return Err(io("open the lock file")(e)),
    };
    match fs4::FileExt::try_lock(&file) {
        Ok(()) => {}
        Err(fs4::TryLockError::WouldBlock) => return Ok(false),
        Err(fs4::TryLockError::Error(e)) => return Err(io("take the lock on")(e)),
    }
    std::fs::remove_file(path).map_err(io("delete the free lock file"))?;
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A writer that met the instant shared lock of a probe (`status`, or another split's
    /// overlap check) refused as if another process wrote the shard.
    #[test]
    fn a_probe_of_the_lock_does_not_refuse_a_writer() {
        let dir = tempfile::tempdir().unwrap();
        let s = Shard { index: 0, count: 2 };
        let path = dir.path().join(lock_name(s));
        std::fs::write(&path, "pid 1\n").unwrap();
        let probe = File::open(&path).unwrap();
        fs4::FileExt::try_lock_shared(&probe).unwrap();
        let release = std::thread::spawn(move || {
            std::thread::sleep(std::time::Duration::from_millis(40));
            drop(probe);
        });
        let held = ShardLock::acquire(dir.path(), s);
        release.join().unwrap();
        assert!(held.is_ok(), "{:?}", held.err().map(|e| e.to_string()));
        // A holder that stays is still refused, after the wait.
        let start = std::time::Instant::now();
        assert!(ShardLock::acquire(dir.path(), s).is_err());
        assert!(start.elapsed() >= PROBE_WAIT);
    }

    #[test]
    fn a_second_lock_of_one_shard_is_refused_naming_the_holder_and_freed_on_drop() {
        let dir = tempfile::tempdir().unwrap();
        let s = Shard { index: 1, count: 3 };
        let held = ShardLock::acquire(dir.path(), s).unwrap();
        assert!(held.path.ends_with(".lock-shard-1-of-3"));
        let err = ShardLock::acquire(dir.path(), s).unwrap_err().to_string();
        assert!(
            err.contains(&format!("pid {}", std::process::id())) && err.contains("shard 1/3"),
            "{err}"
        );
        // Other shards are independent.
        let _other = ShardLock::acquire(dir.path(), Shard { index: 0, count: 3 }).unwrap();
        drop(held);
        let again = ShardLock::acquire(dir.path(), s).unwrap();
        // A held lock is not removed; a free one is.
        assert!(!remove_if_free(&again.path).unwrap());
        // The holder deletes its file when it lets the lock go (refused runs once left one of
        // every shard they tried).
        drop(again);
        assert!(!dir.path().join(".lock-shard-1-of-3").exists());
        // A free file left by a killed process is removed.
        std::fs::write(dir.path().join(".lock-shard-1-of-3"), "pid 1\n").unwrap();
        assert!(remove_if_free(&dir.path().join(".lock-shard-1-of-3")).unwrap());
        assert!(!dir.path().join(".lock-shard-1-of-3").exists());
        assert!(is_lock_name(".lock-shard-1-of-3") && !is_lock_name(".lock-shard-x-of-3"));
    }

    /// Shards of two splits that share parts must not write at once (a reported defect: the
    /// locks were per `K-of-N` alone, so `--shard 0/2` and an unsharded run both wrote, and
    /// one deleted the other's pieces when it compacted them).
    #[test]
    fn a_held_shard_of_another_split_refuses_the_shards_it_overlaps() {
        let dir = tempfile::tempdir().unwrap();
        let s = |index, count| Shard { index, count };
        let held = ShardLock::acquire(dir.path(), s(0, 2)).unwrap();
        for (other, refused) in [
            (Shard::ALL, true),
            (s(0, 4), true),
            (s(2, 4), true),
            (s(1, 4), false),
            (s(1, 2), false),
            (s(1, 3), true),
            (s(0, 3), true),
        ] {
            let got = ShardLock::acquire(dir.path(), other);
            assert_eq!(got.is_err(), refused, "{other}");
            if let Err(e) = got {
                let m = e.to_string();
                assert!(
                    m.contains(&format!("shard {other} overlaps shard 0/2"))
                        && m.contains(&format!("pid {}", std::process::id())),
                    "{m}"
                );
            }
        }
        drop(held);
        // Its file stays but is free: no longer in the way.
        let _all = ShardLock::acquire(dir.path(), Shard::ALL).unwrap();
        assert!(ShardLock::acquire(dir.path(), s(1, 2)).is_err());
    }
}
