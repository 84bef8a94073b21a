//! One writer per shard: an advisory lock on `.lock-shard-K-of-N` in the output directory.
//!
//! The lock is an OS advisory lock (`flock`) on the file, held for the life of the process:
//! the kernel releases it when the process ends in any way, so a killed run never blocks the
//! next one. The file holds the holder's pid, host name and start time, for the message of a
//! second process that finds it taken. The file itself stays (removing it would race with a
//! process that just opened it).

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::shard::Shard;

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
    /// The lock file could not be opened or locked.
    #[error("cannot {op} the lock file {}: {source}", path.display())]
    Io {
        /// What was attempted.
        op: &'static str,
        /// The lock file.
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
}

/// Name of the lock file of `shard`: `.lock-shard-K-of-N`.
pub fn lock_name(shard: Shard) -> String {
    format!(".lock-shard-{}-of-{}", shard.index, shard.count)
}

impl ShardLock {
    /// Takes the lock of `shard` in `dir` (created), or says who holds it.
    pub fn acquire(dir: &Path, shard: Shard) -> Result<ShardLock, LockError> {
        let path = dir.join(lock_name(shard));
        let io = |op, path: &Path| {
            let path = path.to_owned();
            move |source| LockError::Io { op, path, source }
        };
        std::fs::create_dir_all(dir).map_err(io("create the directory of", &path))?;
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
                Err(_) => return Err(io("create", &path)(e)),
            },
        };
        match fs4::FileExt::try_lock(&file) {
            Ok(()) => {}
            Err(fs4::TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                let holder = holder.trim().replace('\n', ", ");
                return Err(LockError::Held {
                    path,
                    shard,
                    holder: if holder.is_empty() {
                        "no details recorded".to_owned()
                    } else {
                        holder
                    },
                });
            }
            Err(fs4::TryLockError::Error(e)) => return Err(io("lock", &path)(e)),
        }
        if writable {
            let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
                .map(|h| h.trim().to_owned())
                .or_else(|_| std::env::var("HOSTNAME"))
                .unwrap_or_else(|_| "unknown host".to_owned());
            let text = format!(
                "pid {}\nhost {host}\nsince {}\n",
                std::process::id(),
                crate::manifest::utc_now()
            );
            file.set_len(0)
                .and_then(|()| file.rewind())
                .and_then(|()| file.write_all(text.as_bytes()))
                .and_then(|()| file.flush())
                .map_err(io("write", &path))?;
        }
        Ok(ShardLock { _file: file, path })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        ShardLock::acquire(dir.path(), s).unwrap();
    }
}
