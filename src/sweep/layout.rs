//! The run directory: where each file of a run goes and what it says.
//!
//! ```text
//! DIR/manifest[.shard=K-of-N].json      provenance, chunking, state, times
//! DIR/.lock[.shard=K-of-N]              the shard's writer lock (pid inside)
//! DIR/{summary,girders,histories}/[shard=K-of-N/]part-{first:012}-{end:012}.parquet
//! ```
//!
//! A part holds a range of scenario ids (end exclusive) and is named by it;
//! it exists only once complete (see `io::atomic`), so a resume keeps every
//! part on disk whose every sink is complete and redoes the rest. One
//! directory holds one sweep, as one unsharded run or as shards of one
//! count, written by one version: [`check_directory`] refuses a mix.

use super::lock::lock_writer;
use super::shard::Chunking;
use super::Sweep;
use crate::error::{Error, InputError, Result};
use crate::io::sink::PartSink;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Every data directory a run may write, under DIR: `--force` empties each
/// of them, even one this run does not write, and leftover temporary files
/// are removed from each.
const DATA_DIRS: [&str; 3] = ["summary", "histories", "girders"];

/// The directory of data directory `name` (`summary`, …) for shard `shard`.
pub(crate) fn part_dir(out: &Path, name: &str, shard: Option<(u64, u64)>) -> PathBuf {
    out.join(name).join(shard_dir(shard))
}

/// File name of the part holding scenario ids `r`.
pub(crate) fn part_name(r: &std::ops::Range<u64>) -> String {
    format!("part-{:012}-{:012}.parquet", r.start, r.end)
}

/// The id range of a part's file name.
pub(crate) fn parse_part_name(name: &str) -> Option<std::ops::Range<u64>> {
    let (a, b) = name.strip_prefix("part-")?.strip_suffix(".parquet")?.split_once('-')?;
    let (a, b): (u64, u64) = (a.parse().ok()?, b.parse().ok()?);
    (a < b).then_some(a..b)
}

/// The parts still to write: `mine` cut at multiples of `per` and less the
/// ranges already `done` (which an interrupted run may have cut anywhere).
pub(crate) fn pending_parts(
    mine: std::ops::Range<u64>,
    done: &[std::ops::Range<u64>],
    per: u64,
) -> Vec<std::ops::Range<u64>> {
    let mut done: Vec<_> = done.iter().filter(|d| d.start < mine.end && d.end > mine.start).cloned().collect();
    done.sort_by_key(|d| d.start);
    let mut out = Vec::new();
    let mut a = mine.start;
    while a < mine.end {
        let b = ((a / per + 1) * per).min(mine.end);
        // Subtract the done ranges from [a, b).
        let mut x = a;
        for d in &done {
            if d.end <= x || d.start >= b {
                continue;
            }
            if d.start > x {
                out.push(x..d.start);
            }
            x = x.max(d.end);
        }
        if x < b {
            out.push(x..b);
        }
        a = b;
    }
    out
}

/// The sub-directory of shard `shard` in each data directory ("" unsharded).
pub(crate) fn shard_dir(shard: Option<(u64, u64)>) -> String {
    match shard {
        Some((k, n)) => format!("shard={k}-of-{n}"),
        None => String::new(),
    }
}

/// The manifest of shard `shard`.
pub(crate) fn manifest_path(out: &Path, shard: Option<(u64, u64)>) -> PathBuf {
    match shard {
        Some((k, n)) => out.join(format!("manifest.shard={k}-of-{n}.json")),
        None => out.join("manifest.json"),
    }
}

/// Hash of the sweep's meaning (not its comments or layout).
pub fn sweep_hash(sweep: &Sweep) -> String {
    let d = sweep.describe();
    let text: String = d.iter().map(|(k, v)| format!("{k}={v}\n")).collect();
    format!("{:016x}", super::fnv1a(text.as_bytes()))
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |source| Error::Io { path: path.to_path_buf(), source }
}

/// What a run is about to write into a directory, for [`check_directory`].
pub(crate) struct Intent<'a> {
    /// The run directory.
    pub out: &'a Path,
    /// This run's shard (K, N).
    pub shard: Option<(u64, u64)>,
    /// `--resume`: keep this shard's finished parts.
    pub resume: bool,
    /// `--force`: discard this shard's results.
    pub force: bool,
    /// The sweep file, named in the messages.
    pub file: &'a str,
    /// The sweep's [`sweep_hash`].
    pub hash: &'a str,
    /// The sweep's meaning, key by key ([`Sweep::describe`]).
    pub describe: &'a BTreeMap<String, String>,
}

/// Refuses to mix sweeps in one directory: explains what changed.
pub(crate) fn check_directory(w: &Intent) -> Result<()> {
    let Ok(entries) = std::fs::read_dir(w.out) else {
        return Ok(());
    };
    for e in entries.flatten() {
        let p = e.path();
        let name = p.file_name().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
        if !(name.starts_with("manifest") && name.ends_with(".json")) {
            continue;
        }
        let text = std::fs::read_to_string(&p).map_err(io(&p))?;
        let m: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| Error::Output { path: p.clone(), message: e.to_string() })?;
        check_manifest(w, &p, &name, &m)?;
    }
    Ok(())
}

/// Refuses the run `w` beside the manifest `m` found at `p` (file name `name`).
fn check_manifest(w: &Intent, p: &Path, name: &str, m: &serde_json::Value) -> Result<()> {
    let mine = manifest_path(w.out, w.shard);
    let refuse = |key: &str, message: String| Err(InputError::new(w.file, key, message).into());
    if m["sweep_hash"].as_str() != Some(w.hash) {
        let old: BTreeMap<String, String> = serde_json::from_value(m["sweep"].clone()).unwrap_or_default();
        let changes = sweep_changes(&old, w.describe);
        return refuse(
            "",
            format!(
                "{} holds results of a different sweep ({}); changed: {}. Use another --out directory",
                w.out.display(),
                name,
                if changes.is_empty() { "(layout only)".to_string() } else { changes.join("; ") }
            ),
        );
    }
    // Shards of one count, or one unsharded run: never a mix, which would
    // hold some scenarios twice.
    let theirs_n = name
        .strip_prefix("manifest.shard=")
        .and_then(|r| r.strip_suffix(".json"))
        .and_then(|r| r.split_once("-of-"))
        .and_then(|(_, n)| n.parse::<u64>().ok());
    let mine_n = w.shard.map(|(_, n)| n);
    if theirs_n != mine_n && !(w.force && p == mine) {
        let say = |n: Option<u64>| n.map_or("an unsharded run".to_string(), |n| format!("{n} shards"));
        return refuse(
            "--shard",
            format!(
                "{} holds results of this sweep as {} ({name}); this run would add {}: their union would \
                 repeat scenarios. Use the same shard count, or another --out",
                w.out.display(),
                say(theirs_n),
                say(mine_n)
            ),
        );
    }
    // Another version may solve differently: its rows and ours would mix.
    let version = env!("CARGO_PKG_VERSION");
    if !w.force && m["bumpsweep_version"].as_str().is_some_and(|v| v != version) {
        return refuse(
            "",
            format!(
                "{} holds results written by bumpsweep {} ({name}); this is {version}: finish them with that \
                 version, or use another --out (or --force for this shard)",
                w.out.display(),
                m["bumpsweep_version"].as_str().unwrap_or("?")
            ),
        );
    }
    if p == mine && !w.resume && !w.force {
        return refuse(
            "",
            format!(
                "{} already holds results of this sweep{}; use --resume to finish it or --force to discard them",
                w.out.display(),
                w.shard.map_or(String::new(), |(k, n)| format!(" (shard {k}/{n})"))
            ),
        );
    }
    Ok(())
}

/// What changed from the sweep described by `old` to `new`, key by key.
fn sweep_changes(old: &BTreeMap<String, String>, new: &BTreeMap<String, String>) -> Vec<String> {
    // A swept list can hold thousands of values: show its ends.
    let short = |v: &str| -> String {
        if v.chars().count() <= 120 {
            return v.to_string();
        }
        let head: String = v.chars().take(56).collect();
        let tail: String = v.chars().rev().take(56).collect::<Vec<_>>().into_iter().rev().collect();
        format!("{head} … {tail}")
    };
    let mut changes = Vec::new();
    for (k, v) in new {
        match old.get(k) {
            None => changes.push(format!("{k} added ({})", short(v))),
            Some(o) if o != v => changes.push(format!("{k}: {} -> {}", short(o), short(v))),
            _ => {}
        }
    }
    for k in old.keys().filter(|k| !new.contains_key(*k)) {
        changes.push(format!("{k} removed"));
    }
    changes
}

/// Makes the data directories of `sinks`; with `force`, empties this
/// shard's data directories; removes the temporary files a killed run left
/// (under the shard's lock, so they cannot be another writer's).
pub(crate) fn prepare_dirs(
    out: &Path,
    shard: Option<(u64, u64)>,
    force: bool,
    sinks: &[Box<dyn PartSink>],
) -> Result<()> {
    for s in sinks {
        std::fs::create_dir_all(s.dir()).map_err(io(s.dir()))?;
    }
    let dirs: Vec<PathBuf> = DATA_DIRS.iter().map(|d| part_dir(out, d, shard)).collect();
    if force {
        for dir in &dirs {
            if let Ok(rd) = std::fs::read_dir(dir) {
                for e in rd.flatten() {
                    if e.path().is_file() {
                        std::fs::remove_file(e.path()).map_err(io(&e.path()))?;
                    }
                }
            }
        }
    }
    // Leftover temporary files of a killed run are never read.
    for dir in &dirs {
        if let Ok(rd) = std::fs::read_dir(dir) {
            for e in rd.flatten() {
                let n = e.file_name().to_string_lossy().to_string();
                if n.starts_with('.') && n.ends_with(".tmp") {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
    Ok(())
}

/// The id ranges of this shard's parts already complete in every sink (a
/// part of an older layout's name is an error naming the sweep `file`).
pub(crate) fn done_parts(
    out: &Path,
    shard: Option<(u64, u64)>,
    file: &str,
    sinks: &[Box<dyn PartSink>],
) -> Result<Vec<std::ops::Range<u64>>> {
    let sum_dir = part_dir(out, "summary", shard);
    let mut done = Vec::new();
    let Ok(rd) = std::fs::read_dir(&sum_dir) else {
        return Ok(done);
    };
    for e in rd.flatten() {
        let n = e.file_name().to_string_lossy().to_string();
        if !(n.starts_with("part-") && n.ends_with(".parquet")) {
            continue;
        }
        let Some(r) = parse_part_name(&n) else {
            return Err(InputError::new(
                file,
                "",
                format!(
                    "{} holds {n}, a part of an earlier bumpsweep layout: finish that run with its version, \
                     or use --force (or another --out)",
                    sum_dir.display()
                ),
            )
            .into());
        };
        if sinks.iter().all(|s| s.complete(&n, r.end - r.start)) {
            done.push(r);
        }
    }
    Ok(done)
}

/// An exclusive OS lock on `DIR/.lock[.shard=K-of-N]`, held while
/// the returned file lives: a second writer of the same shard is refused,
/// and a crashed holder's lock dies with it, so `--resume` is never blocked.
pub(crate) fn lock_shard(out: &Path, shard: Option<(u64, u64)>, file: &str) -> Result<std::fs::File> {
    let what = shard.map_or("this sweep".to_string(), |(k, n)| format!("shard {k}/{n}"));
    lock_writer(&lock_path(out, shard), |pid| {
        InputError::new(
            file,
            "--out",
            format!(
                "another bumpsweep process{pid} is writing {what} into {}: one writer per shard (wait for it, or use \
                 another shard or --out)",
                out.display()
            ),
        )
    })
}

/// The lock file of a shard: `DIR/.lock.shard=K-of-N`, or `DIR/.lock` unsharded.
pub(crate) fn lock_path(out: &Path, shard: Option<(u64, u64)>) -> PathBuf {
    match shard {
        Some((k, n)) => out.join(format!(".lock.shard={k}-of-{n}")),
        None => out.join(".lock"),
    }
}

/// This instant in UTC as RFC 3339 to the second (`2026-12-20T21:05:09Z`).
pub(crate) fn now() -> String {
    chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true)
}

/// Key-value provenance written into every part and the manifest.
pub(crate) fn provenance(sweep: &Sweep, shard: Option<(u64, u64)>, ch: &Chunking) -> Vec<(String, String)> {
    let sc = &sweep.base_scenario;
    vec![
        ("bumpsweep_version".into(), env!("CARGO_PKG_VERSION").into()),
        ("sweep_file".into(), sweep.file.clone()),
        ("sweep_hash".into(), sweep_hash(sweep)),
        ("sweep_file_fnv1a".into(), format!("{:016x}", sweep.file_hash)),
        ("plan_scenarios".into(), sweep.len().to_string()),
        ("plan_groups".into(), sweep.groups().to_string()),
        ("plan_chunks".into(), ch.chunks.to_string()),
        ("shard".into(), shard.map_or("1/1".into(), |(k, n)| format!("{k}/{n}"))),
        (
            "model_options".into(),
            format!(
                "method={:?} contact={:?} moment={:?} modes={} t_end={} accel_cutoff_hz={}",
                sc.solver.method,
                sc.solver.contact,
                sc.solver.moment,
                sc.bridge.modes,
                sc.solver.t_end,
                sc.output.accel_cutoff_hz
            ),
        ),
    ]
}

/// Writes the manifest `path` of a run of shard `shard` (with `histories`
/// or not): the provenance, the chunking, the sweep's description, and
/// `extra` (state, times, counts).
pub(crate) fn write_manifest(
    path: &Path,
    sweep: &Sweep,
    shard: Option<(u64, u64)>,
    histories: bool,
    ch: &Chunking,
    extra: serde_json::Value,
) -> Result<()> {
    let mut m = serde_json::Map::new();
    for (k, v) in provenance(sweep, shard, ch) {
        m.insert(k, serde_json::Value::String(v));
    }
    m.insert("groups_per_chunk".into(), ch.groups_per_chunk.into());
    m.insert("histories".into(), histories.into());
    // The sweep file's absolute path, so that `report` finds it from any working directory.
    if let Ok(abs) = std::fs::canonicalize(&sweep.file) {
        m.insert("sweep_file_abs".into(), abs.display().to_string().into());
    }
    m.insert("sweep".into(), serde_json::to_value(sweep.describe()).expect("map serialises"));
    if let serde_json::Value::Object(e) = extra {
        m.extend(e);
    }
    let text = serde_json::to_string_pretty(&serde_json::Value::Object(m)).expect("manifest serialises");
    crate::io::atomic::write_bytes(path, text.as_bytes())
}
