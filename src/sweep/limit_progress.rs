//! The checkpoint of `bumpsweep limit`: every configuration whose limit
//! search has finished, kept on disk so that a stop (Ctrl-C, SIGTERM, a
//! crash, `kill -9`) loses none of them and `limit --resume` does only the
//! rest.
//!
//! `DIR/.limits-progress` is a sequence of records, each
//! `[length: u32 LE][FNV-1a of the payload: u64 LE][payload: CBOR]`: first a
//! [`Header`] naming the sweep, the `[limit]` table and the bumpsweep version
//! it belongs to, then one [`LimitResult`] per finished configuration, in the
//! order they finished. Each record goes to the file in one `write`, so a
//! killed process leaves complete records and at most one torn one at the
//! end, which the checksum finds and a resume cuts off; the file is synced
//! at least every [`SYNC_EVERY`] and when the search stops. CBOR keeps every
//! `f64` bit for bit (NaN included, which JSON cannot carry), so the resumed
//! `limits.parquet` equals an uninterrupted one.
//!
//! One `limit` process writes a directory at a time (an OS lock on
//! `DIR/.lock.limit`). When every configuration is done the caller writes
//! `DIR/limits.parquet` (atomically) and then [`Checkpoint::remove`]s the
//! checkpoint.

use super::{LimitSpec, Sweep};
use crate::error::{Error, InputError, Result};
use crate::io::limits::LimitResult;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// File name of the checkpoint in the output directory.
pub const FILE: &str = ".limits-progress";
/// File name of the limit search's lock in the output directory.
pub const LOCK: &str = ".lock.limit";
/// File name of the finished table in the output directory.
pub const RESULT: &str = "limits.parquet";
/// Longest time a finished configuration waits for an fsync.
pub const SYNC_EVERY: Duration = Duration::from_secs(1);
/// Version of the record layout.
const FORMAT: u32 = 1;

/// What a checkpoint belongs to: a resume against anything else is refused.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Header {
    /// Record layout version.
    pub format: u32,
    /// The bumpsweep version that wrote it (another one may search differently).
    pub bumpsweep_version: String,
    /// [`super::run::sweep_hash`] of the sweep: its meaning, not its layout.
    pub sweep_hash: String,
    /// Hash of the `[limit]` table as parsed (not part of the sweep hash).
    pub limit_hash: String,
    /// The sweep file as named on the command line, for messages.
    pub sweep_file: String,
    /// Number of configurations (groups) of the sweep.
    pub configurations: u64,
}

impl Header {
    /// The header for `sweep` searched with `spec`.
    pub fn new(sweep: &Sweep, spec: &LimitSpec) -> Self {
        Header {
            format: FORMAT,
            bumpsweep_version: env!("CARGO_PKG_VERSION").into(),
            sweep_hash: super::run::sweep_hash(sweep),
            limit_hash: limit_hash(spec),
            sweep_file: sweep.file.clone(),
            configurations: sweep.groups(),
        }
    }
}

/// Hash of the `[limit]` table as parsed; also written into `limits.parquet`
/// (key `limit_hash`), so that `--resume` knows a finished table is this one.
pub fn limit_hash(spec: &LimitSpec) -> String {
    format!("{:016x}", super::fnv1a(format!("{spec:?}").as_bytes()))
}

/// How `limit` treats earlier results in its directory (`--resume`, `--force`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Mode {
    /// Keep the finished configurations of an interrupted search and do the rest.
    pub resume: bool,
    /// Discard an earlier search (its checkpoint and `limits.parquet`).
    pub force: bool,
}

/// The state found in the directory.
pub enum Start {
    /// Search these configurations; `kept` holds the ones finished before, by group.
    Search {
        /// The open checkpoint.
        checkpoint: Checkpoint,
        /// Results kept from an interrupted search, by group.
        kept: BTreeMap<u64, LimitResult>,
    },
    /// `DIR/limits.parquet` already holds this sweep's limits (`--resume` on a finished search).
    Complete(PathBuf),
}

/// The open checkpoint of one output directory, held with its lock.
pub struct Checkpoint {
    path: PathBuf,
    header: Header,
    writer: Mutex<Writer>,
    _lock: std::fs::File,
}

struct Writer {
    /// Opened at the first finished configuration (no file while nothing is kept).
    file: Option<std::fs::File>,
    last_sync: Instant,
    /// Records appended and not yet synced.
    unsynced: usize,
    /// Whether the file's directory entry is synced.
    named: bool,
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |source| Error::Io { path: path.to_path_buf(), source }
}

/// One framed record of `payload`.
fn frame(payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(payload.len() + 12);
    out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    out.extend_from_slice(&super::fnv1a(payload).to_le_bytes());
    out.extend_from_slice(payload);
    out
}

fn encode<T: Serialize>(value: &T) -> Vec<u8> {
    let mut payload = Vec::new();
    ciborium::into_writer(value, &mut payload).expect("a limit result encodes to memory");
    frame(&payload)
}

/// The complete records at the start of `bytes`, and the length they span
/// (anything after it is a torn or garbled tail).
fn records(bytes: &[u8]) -> (Vec<&[u8]>, usize) {
    let mut out = Vec::new();
    let mut at = 0;
    while bytes.len() - at >= 12 {
        let len = u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes")) as usize;
        let sum = u64::from_le_bytes(bytes[at + 4..at + 12].try_into().expect("8 bytes"));
        let Some(payload) = bytes.get(at + 12..at + 12 + len) else { break };
        if super::fnv1a(payload) != sum {
            break;
        }
        out.push(payload);
        at += 12 + len;
    }
    (out, at)
}

/// What the checkpoint `path` holds, for `bumpsweep status`: its header and
/// the number of distinct configurations finished (None when it is not a
/// checkpoint this version can read).
pub fn peek(path: &Path) -> Option<(Header, u64)> {
    let bytes = std::fs::read(path).ok()?;
    let (recs, _) = records(&bytes);
    let header: Header = ciborium::from_reader(*recs.first()?).ok()?;
    let done: std::collections::BTreeSet<u64> = recs[1..]
        .iter()
        .filter_map(|p| ciborium::from_reader::<LimitResult, _>(*p).ok())
        .map(|r| r.group)
        .filter(|g| *g < header.configurations)
        .collect();
    Some((header, done.len() as u64))
}

/// Whether the key-value metadata of a `limits.parquet` names this sweep
/// and `[limit]` table (`sweep_hash`, `limit_hash`).
fn holds(path: &Path, header: &Header) -> bool {
    use parquet::file::reader::FileReader;
    let Some(kv) = std::fs::File::open(path)
        .ok()
        .and_then(|f| parquet::file::serialized_reader::SerializedFileReader::new(f).ok())
        .and_then(|r| r.metadata().file_metadata().key_value_metadata().cloned())
    else {
        return false;
    };
    let get = |key: &str| kv.iter().find(|k| k.key == key).and_then(|k| k.value.as_deref());
    get("sweep_hash") == Some(header.sweep_hash.as_str()) && get("limit_hash") == Some(header.limit_hash.as_str())
}

/// An exclusive OS lock on `DIR/.lock.limit`, held while the file
/// lives; a crashed holder's lock dies with it.
fn lock(out: &Path, file: &str) -> Result<std::fs::File> {
    super::lock::lock_writer(&out.join(LOCK), |pid| {
        InputError::new(
            file,
            "--out",
            format!(
                "another bumpsweep limit process{pid} is writing into {}: one at a time (wait for it, or use \
                 another --out)",
                out.display()
            ),
        )
    })
}

/// Removes `path` if it exists.
fn remove(path: &Path) -> Result<()> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(Error::Io { path: path.to_path_buf(), source: e }),
        _ => Ok(()),
    }
}

/// Opens the limit search of `sweep` in `out` (created if needed), under
/// its lock: a fresh search, the rest of an interrupted one (`resume`), or
/// nothing to do. Earlier results are never overwritten without `force`,
/// and never resumed for another sweep, `[limit]` table or version.
pub fn open(out: &Path, sweep: &Sweep, spec: &LimitSpec, mode: Mode) -> Result<Start> {
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    let lock = lock(out, &sweep.file)?;
    let path = out.join(FILE);
    let result = out.join(RESULT);
    let header = Header::new(sweep, spec);
    let refuse = |msg: String| -> Error { InputError::new(&sweep.file, "", msg).into() };
    // A killed atomic write of limits.parquet leaves its temporary file: never read, removed here.
    if let Ok(rd) = std::fs::read_dir(out) {
        for e in rd.flatten() {
            let n = e.file_name().to_string_lossy().to_string();
            if n.starts_with(&format!(".{RESULT}.")) && n.ends_with(".tmp") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    if mode.force {
        remove(&path)?;
        remove(&result)?;
        crate::io::atomic::sync_dir(out)?;
    }
    let mut kept = BTreeMap::new();
    let mut file = None;
    if path.exists() {
        let bytes = std::fs::read(&path).map_err(io_err(&path))?;
        let (recs, good) = records(&bytes);
        let theirs: Option<Header> = recs.first().and_then(|p| ciborium::from_reader(*p).ok());
        let Some(theirs) = theirs else {
            return Err(refuse(format!(
                "{} is not a checkpoint this version can read; use --force to discard it",
                path.display()
            )));
        };
        let done = recs.len() - 1;
        if theirs.sweep_hash != header.sweep_hash || theirs.limit_hash != header.limit_hash {
            return Err(refuse(format!(
                "{} holds an interrupted limit search of a different sweep ({} configuration(s) done of {} from {}, \
                 sweep hash {}; this file has sweep hash {}{}): the sweep file was edited since. Use --force to \
                 discard that search, or another --out",
                out.display(),
                done,
                theirs.configurations,
                theirs.sweep_file,
                theirs.sweep_hash,
                header.sweep_hash,
                if theirs.sweep_hash == header.sweep_hash { ", and a different [limit] table" } else { "" }
            )));
        }
        if theirs.bumpsweep_version != header.bumpsweep_version || theirs.format != FORMAT {
            return Err(refuse(format!(
                "{} holds an interrupted limit search written by bumpsweep {}; this is {}: finish it with that \
                 version, or use --force to discard it (or another --out)",
                out.display(),
                theirs.bumpsweep_version,
                header.bumpsweep_version
            )));
        }
        if !mode.resume {
            return Err(refuse(format!(
                "{} holds an interrupted limit search of this sweep ({done} of {} configurations done); use \
                 --resume to finish it or --force to discard it",
                out.display(),
                header.configurations
            )));
        }
        for (i, p) in recs[1..].iter().enumerate() {
            let r: LimitResult = ciborium::from_reader(*p).map_err(|e| {
                refuse(format!(
                    "{}: record {} cannot be read ({e}); use --force to discard the checkpoint",
                    path.display(),
                    i + 2
                ))
            })?;
            if r.group < header.configurations {
                kept.entry(r.group).or_insert(r);
            }
        }
        // Cut a torn tail, so that new records follow the last complete one.
        let f = std::fs::OpenOptions::new().append(true).open(&path).map_err(io_err(&path))?;
        if good < bytes.len() {
            f.set_len(good as u64).map_err(io_err(&path))?;
            f.sync_all().map_err(io_err(&path))?;
        }
        file = Some(f);
    } else if result.exists() {
        let same = holds(&result, &header);
        if mode.resume && same {
            return Ok(Start::Complete(result));
        }
        return Err(refuse(if same {
            format!(
                "{} already holds the limits of this sweep; use --force to search again (or --resume, which keeps \
                 them)",
                result.display()
            )
        } else {
            format!(
                "{} holds the limits of a different sweep or [limit] table (or an unreadable file); use --force to \
                 replace it, or another --out",
                result.display()
            )
        }));
    }
    Ok(Start::Search {
        checkpoint: Checkpoint {
            path,
            header,
            writer: Mutex::new(Writer { named: file.is_some(), file, last_sync: Instant::now(), unsynced: 0 }),
            _lock: lock,
        },
        kept,
    })
}

impl Checkpoint {
    /// The checkpoint file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether the checkpoint file exists (something is kept in it).
    pub fn exists(&self) -> bool {
        self.writer.lock().map(|w| w.file.is_some()).unwrap_or(false)
    }

    /// Appends one finished configuration, in one write; syncs when the
    /// last sync is [`SYNC_EVERY`] old. Thread-safe.
    pub fn append(&self, r: &LimitResult) -> Result<()> {
        let mut rec = encode(r);
        let mut w = self.writer.lock().unwrap_or_else(|p| p.into_inner());
        if w.file.is_none() {
            let f = std::fs::OpenOptions::new()
                .create(true)
                .truncate(true)
                .write(true)
                .open(&self.path)
                .map_err(io_err(&self.path))?;
            // The header and the first result in one write: never a header alone.
            let mut first = encode(&self.header);
            first.append(&mut rec);
            rec = first;
            w.file = Some(f);
            w.named = false;
        }
        let f = w.file.as_mut().expect("opened above");
        f.write_all(&rec).map_err(io_err(&self.path))?;
        w.unsynced += 1;
        if w.last_sync.elapsed() >= SYNC_EVERY {
            self.sync_locked(&mut w)?;
        }
        Ok(())
    }

    fn sync_locked(&self, w: &mut Writer) -> Result<()> {
        if let (Some(f), true) = (&w.file, w.unsynced > 0) {
            f.sync_data().map_err(io_err(&self.path))?;
            if !w.named {
                // A new file's name must be durable too.
                crate::io::atomic::sync_dir(self.path.parent().unwrap_or(Path::new(".")))?;
                w.named = true;
            }
        }
        w.unsynced = 0;
        w.last_sync = Instant::now();
        Ok(())
    }

    /// Syncs every appended record to disk.
    pub fn sync(&self) -> Result<()> {
        let mut w = self.writer.lock().unwrap_or_else(|p| p.into_inner());
        self.sync_locked(&mut w)
    }

    /// Removes the checkpoint (once `limits.parquet` is written, or when nothing was kept).
    pub fn remove(self) -> Result<()> {
        let mut w = self.writer.lock().unwrap_or_else(|p| p.into_inner());
        w.file = None;
        remove(&self.path)?;
        crate::io::atomic::sync_dir(self.path.parent().unwrap_or(Path::new(".")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A real search's result (whatever fields LimitResult has), with the
    /// awkward values set in the fields a checkpoint must keep exactly.
    fn result(group: u64) -> LimitResult {
        let text = format!(
            "{}\n[sweep]\n\"bump.height\" = [0.0, 0.1]\n[limit]\ncriterion = \"liftoff\"\nbracket = [0.0, 0.05]\n",
            include_str!("../../sweeps/tbeam-20m.toml")
        );
        let sweep = Sweep::from_toml_str(&text, "<test>").unwrap();
        let mut r = super::super::limit::search(&sweep, sweep.limit.as_ref().unwrap(), 0);
        r.group = group;
        r.params = vec![toml::Value::Float(-0.0), toml::Value::Integer(3), toml::Value::String("left".into())];
        r.target = f64::NAN;
        r.limit_height = Some(0.1 + 0.2);
        r.min_useful_height = None;
        r.status = "non-monotone: ×".into();
        r.recommended = Some((1e-300, f64::INFINITY));
        r.recommended_height = Some(f64::MIN_POSITIVE / 3.0);
        r.signal_height = Some(1.0 / 3.0);
        r.dead_load_moment = -1.5e6;
        r.governing_girder = Some(3);
        r.peak_moment_at_recommended = Some(f64::NAN);
        r
    }

    fn bits(r: &LimitResult) -> String {
        // Debug prints every f64 exactly enough to tell bit patterns of finite values apart;
        // NaN is compared through to_bits below.
        format!("{r:?}")
    }

    #[test]
    fn records_round_trip_bit_for_bit_and_torn_tails_are_cut() {
        let a = result(4);
        let mut bytes = encode(&a);
        bytes.extend(encode(&result(9)));
        let whole = bytes.len();
        bytes.extend(&encode(&result(1))[..20]); // torn in its payload
        let (recs, good) = records(&bytes);
        assert_eq!((recs.len(), good), (2, whole));
        let back: LimitResult = ciborium::from_reader(recs[0]).unwrap();
        assert_eq!(bits(&back), bits(&a));
        assert_eq!(back.target.to_bits(), a.target.to_bits());
        assert_eq!(back.params[0], toml::Value::Float(-0.0));
        assert!(matches!(back.params[0], toml::Value::Float(x) if x.is_sign_negative()));
        assert_eq!(back.params[1], toml::Value::Integer(3));
        // A flipped byte in a payload ends the good part there.
        let mut bad = bytes[..whole].to_vec();
        bad[whole - 3] ^= 0x40;
        assert_eq!(records(&bad).0.len(), 1);
        // Zeros after a crash (a length of 0 with a wrong checksum) are a tail too.
        let mut zeros = bytes[..whole].to_vec();
        zeros.extend([0u8; 64]);
        assert_eq!(records(&zeros).1, whole);
    }
}
