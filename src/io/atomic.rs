//! Atomic file replacement shared by every sink: write under a hidden
//! temporary name unique to this process, fsync, rename over the final
//! name, fsync the directory. A reader sees the old file or the complete
//! new one, never a torn one; a failed write (full disk, file-size limit)
//! removes its temporary file and names the path.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The hidden temporary name for `path`: `.NAME.PID.tmp` beside it.
pub fn temp_name(path: &Path) -> PathBuf {
    let name = path.file_name().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// Fsyncs directory `dir`, so that a rename in it survives a power cut.
pub fn sync_dir(dir: &Path) -> Result<()> {
    #[cfg(unix)]
    {
        let d = std::fs::File::open(dir).map_err(|e| Error::Io { path: dir.to_path_buf(), source: e })?;
        d.sync_all().map_err(|e| Error::Io { path: dir.to_path_buf(), source: e })?;
    }
    Ok(())
}

/// Writes the file `path` through `fill` (given the temporary path), atomically.
pub fn replace_with(path: &Path, fill: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let tmp = temp_name(path);
    let res = fill(&tmp).and_then(|()| {
        let f = std::fs::File::open(&tmp).map_err(|e| Error::Io { path: tmp.clone(), source: e })?;
        f.sync_all().map_err(|e| Error::Io { path: tmp.clone(), source: e })
    });
    if let Err(e) = res {
        let _ = std::fs::remove_file(&tmp);
        // Name the file the user knows, and keep the cause (e.g. "No space left on device").
        let cause = match e {
            Error::Io { source, .. } => source.to_string(),
            Error::Output { message, .. } => message,
            other => other.to_string(),
        };
        return Err(Error::Output { path: path.to_path_buf(), message: format!("not written ({cause})") });
    }
    if let Err(e) = std::fs::rename(&tmp, path) {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::Io { path: path.to_path_buf(), source: e });
    }
    sync_dir(path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new(".")))
}

/// Writes `bytes` to `path` atomically.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    replace_with(path, |tmp| {
        let mut f = std::fs::File::create(tmp).map_err(|e| Error::Io { path: tmp.to_path_buf(), source: e })?;
        f.write_all(bytes).map_err(|e| Error::Io { path: tmp.to_path_buf(), source: e })
    })
}
