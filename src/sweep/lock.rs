//! The OS locks of a run directory: one writer per shard (`run`) and one
//! limit search at a time (`limit`), and `status`'s look at whether a live
//! process holds one. `std::fs::File::try_lock` (flock on Unix): a crashed
//! holder's lock dies with it, so `--resume` is never blocked by a stale
//! lock file.

use crate::error::{Error, InputError, Result};
use std::fs::TryLockError;
use std::io::{Read, Seek, Write};
use std::path::Path;

/// Takes an exclusive, non-blocking OS lock on the lock file `path` and
/// writes this process's id into it; held while the returned file lives,
/// and released by the OS when a holder dies. When another process holds
/// it (or the file system refuses locks), `refused(" (pid N)")` is the
/// error (the holder's pid as it wrote it, or "" when unknown).
pub(crate) fn lock_writer(path: &Path, refused: impl FnOnce(String) -> InputError) -> Result<std::fs::File> {
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .read(true)
        .write(true)
        .open(path)
        .map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
    if f.try_lock().is_err() {
        let mut holder = String::new();
        let _ = f.read_to_string(&mut holder);
        let pid = if holder.trim().is_empty() { String::new() } else { format!(" (pid {})", holder.trim()) };
        return Err(refused(pid).into());
    }
    let _ = f.set_len(0);
    let _ = f.rewind();
    let _ = write!(f, "{}", std::process::id());
    Ok(f)
}

/// Whether a shard's lock is held by a live process now.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Lock {
    /// No lock file: no run of this shard ever started here.
    NoFile,
    /// Nobody holds it; the pid the last holder wrote, if any.
    Free(Option<u32>),
    /// A live process holds it.
    Held(Option<u32>),
    /// The file system refuses the lock itself (e.g. Lustre mounted `noflock`).
    Untried(String),
}

/// Tries the lock without blocking, as a shared lock (so that two `status`
/// never see each other), and lets it go at once.
pub(crate) fn try_lock(path: &Path) -> Lock {
    let Ok(mut f) = std::fs::File::open(path) else { return Lock::NoFile };
    let pid = {
        let mut s = String::new();
        let _ = f.read_to_string(&mut s);
        s.trim().parse::<u32>().ok()
    };
    match f.try_lock_shared() {
        Ok(()) => {
            // Closing the file would release it too.
            let _ = f.unlock();
            Lock::Free(pid)
        }
        Err(TryLockError::WouldBlock) => Lock::Held(pid),
        Err(TryLockError::Error(e)) => Lock::Untried(e.to_string()),
    }
}
