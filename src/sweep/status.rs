//! `bumpsweep status DIR`: what a run directory holds and what is left to do.
//!
//! A run directory is written by `bumpsweep run` (one process, or one per
//! shard: `--shard K/N`, a SLURM array, a Kubernetes Indexed Job). For every
//! shard this reads its manifest (`DIR/manifest[.shard=K-of-N].json`), the
//! footers of its parts (`DIR/summary/[shard=K-of-N/]part-*.parquet`: row
//! count, scenario-id statistics, the sweep hash in the key-value metadata)
//! and tries its lock (`DIR/.lock[.shard=K-of-N]`) without blocking, and
//! says whether the shard is
//!
//! - **complete**: every scenario of its share is in a complete part;
//! - **running**: a live process holds its lock right now;
//! - **interrupted**: some scenarios are missing and nobody is writing —
//!   stopped by a signal (the manifest says `interrupted`), or killed (the
//!   manifest still says `running`, but no process holds the lock);
//! - **missing**: one of the N shards with neither a manifest nor parts.
//!
//! Failed scenarios (`status` ≠ "ok") are counted by *kind*
//! ([`super::failures::Failures`], as `run` groups them: the message with its
//! numbers masked, each shown as its range over the kind); the status
//! column is read only from the row groups whose statistics do not already
//! say "all ok". The dataset is complete when every shard of one layout is
//! complete and every scenario id of the plan is present exactly once; the
//! report then names the command that finishes each unfinished shard. The
//! limit search of the directory, if any, is judged the same way: its
//! `limits.parquet`, its checkpoint (`.limits-progress`) and its lock.

use super::layout::{lock_path, manifest_path, parse_part_name, shard_dir, sweep_hash};
use super::lock::{try_lock, Lock};
use super::shard::plan_shard_range;
use super::{limit_progress, Sweep};
use crate::error::{InputError, Result};
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::ops::Range;
use std::path::{Path, PathBuf};

/// What a shard is doing, as far as the directory and its lock tell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum State {
    /// Every scenario of the shard's share is in a complete part.
    Complete,
    /// Scenarios are missing and no process holds the shard's lock.
    Interrupted,
    /// A live process holds the shard's lock now.
    Running,
    /// One of the N shards with no manifest and no parts.
    Missing,
}

impl State {
    /// The state as the report prints it.
    pub fn name(self) -> &'static str {
        match self {
            State::Complete => "complete",
            State::Interrupted => "interrupted",
            State::Running => "running",
            State::Missing => "missing",
        }
    }
}

/// One shard of a run directory (or the whole of an unsharded run).
#[derive(Debug, Clone, Serialize)]
pub struct ShardStatus {
    /// `"K/N"`, or null for an unsharded run.
    pub shard: Option<String>,
    /// Complete, interrupted, running or missing.
    pub state: State,
    /// Why, in words (e.g. "killed: …").
    pub reason: String,
    /// The manifest's `state` field as written (`running`, `complete`, `interrupted`), if there is a manifest.
    pub manifest_state: Option<String>,
    /// Process id of the lock holder (running), or of the last writer as its lock file names it (interrupted).
    pub pid: Option<u32>,
    /// Scenarios in this shard's share of the plan (null when the plan is unknown).
    pub scenarios_expected: Option<u64>,
    /// Scenarios of the share in complete parts of this sweep.
    pub scenarios_done: u64,
    /// Of those, scenarios whose `status` is not "ok".
    pub scenarios_failed: u64,
    /// Complete parts of this sweep counted.
    pub parts: usize,
    /// Parts written by a different sweep (another sweep hash): not counted.
    pub foreign_parts: Vec<String>,
    /// Parts that cannot be read, hold the wrong number of rows, or lack
    /// their girders/histories companion (redone by `--resume`): not counted.
    pub bad_parts: Vec<String>,
    /// Hidden temporary parts (`.part-*.tmp`): a killed writer's leftovers
    /// (removed by the next run of the shard), or the part being written now.
    pub temporary_parts: Vec<String>,
    /// The command that finishes this shard (null when complete or running, or when DIR mixes layouts).
    pub command: Option<String>,
    /// Seconds since the shard's manifest or a part of it was last written
    /// (null when it has neither): a shard that says "killed" but wrote a
    /// moment ago may be running on a node whose locks this one cannot see.
    pub seconds_since_last_write: Option<f64>,
}

/// Failed scenarios of one kind.
#[derive(Debug, Clone, Serialize)]
pub struct FailureKind {
    /// The message, every number that varies within the kind shown as its
    /// range `[least … largest]` (as `run` lists them, [`super::failures::Failures`]).
    pub kind: String,
    /// Scenarios of this kind.
    pub count: u64,
}

/// Failed scenarios by kind, the largest kinds first.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Failures {
    /// Scenarios whose `status` is not "ok".
    pub total: u64,
    /// The largest kinds (at most [`MAX_KINDS`]).
    pub kinds: Vec<FailureKind>,
    /// Kinds left out of `kinds`.
    pub more_kinds: u64,
    /// Scenarios of the kinds left out.
    pub more_scenarios: u64,
}

/// Kinds kept in [`Failures::kinds`] (the text report prints fewer).
pub const MAX_KINDS: usize = 50;

/// The limit search of the directory (`bumpsweep limit`): its finished
/// `limits.parquet`, or the checkpoint of an interrupted or running one.
#[derive(Debug, Clone, Serialize)]
pub struct LimitStatus {
    /// Complete (`limits.parquet` with every configuration), interrupted
    /// (a checkpoint and nobody writing) or running (a live process holds
    /// `DIR/.lock.limit`).
    pub state: State,
    /// Why, in words.
    pub reason: String,
    /// `DIR/limits.parquet`, if present.
    pub file: Option<String>,
    /// `DIR/.limits-progress`, the checkpoint of an unfinished search, if present.
    pub checkpoint: Option<String>,
    /// Configurations finished: rows of `limits.parquet`, or records of the checkpoint.
    pub configurations_done: u64,
    /// Configurations of the plan, when known.
    pub configurations_expected: Option<u64>,
    /// The sweep hash of the search.
    pub sweep_hash: Option<String>,
    /// The command that finishes the search (null when complete or running).
    pub command: Option<String>,
}

/// Everything `bumpsweep status` reports about a run directory.
#[derive(Debug, Clone, Serialize)]
pub struct RunStatus {
    /// Whether everything in the directory is finished: the run's dataset
    /// (when there is one; see `run_complete`) and the limit search (when
    /// there is one: `limits.parquet` with a row per configuration, no checkpoint).
    pub complete: bool,
    /// Whether the run's dataset is complete as a whole: one layout, every
    /// shard complete, every scenario id of the plan present exactly once,
    /// no parts of another sweep (null when DIR holds no run results).
    pub run_complete: Option<bool>,
    /// The directory, as given.
    pub dir: String,
    /// The sweep file named in the manifests.
    pub sweep_file: Option<String>,
    /// The sweep file as found from here (for the commands), if found.
    pub sweep_file_found: Option<String>,
    /// The sweep hash of the results (the manifests' majority).
    pub sweep_hash: Option<String>,
    /// Whether the sweep file now has another meaning than the results (`run --resume` refuses it then).
    pub sweep_file_changed: bool,
    /// Shard count N of the layout, or null for an unsharded run (or none).
    pub shard_count: Option<u64>,
    /// Scenarios in the plan (null when unknown).
    pub scenarios_expected: Option<u64>,
    /// Configurations (groups of heights) in the plan.
    pub configurations: Option<u64>,
    /// Distinct scenario ids in complete parts of this sweep.
    pub scenarios_done: u64,
    /// Scenarios found in more than one part.
    pub duplicate_scenarios: u64,
    /// Scenario ids of the plan in no complete part (null when the plan is unknown).
    pub missing_scenarios: Option<u64>,
    /// Per shard, in shard order.
    pub shards: Vec<ShardStatus>,
    /// Failed scenarios by kind.
    pub failures: Failures,
    /// The commands that finish the dataset, one per unfinished shard.
    pub commands: Vec<String>,
    /// The limit search, if DIR holds one.
    pub limits: Option<LimitStatus>,
    /// Anything else worth knowing (mixed layouts, another version, …).
    pub notes: Vec<String>,
}

/// `shard=K-of-N` → (K, N).
fn parse_tag(s: &str) -> Option<(u64, u64)> {
    let (k, n) = s.strip_prefix("shard=")?.split_once("-of-")?;
    let (k, n): (u64, u64) = (k.parse().ok()?, n.parse().ok()?);
    (k >= 1 && k <= n).then_some((k, n))
}

/// The plan: scenarios and groups (configurations).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Plan {
    scenarios: u64,
    groups: u64,
}

impl Plan {
    fn from_strings(scenarios: Option<&str>, groups: Option<&str>) -> Option<Self> {
        let p = Plan { scenarios: scenarios?.parse().ok()?, groups: groups?.parse().ok()? };
        (p.groups > 0 && p.scenarios % p.groups == 0).then_some(p)
    }

    fn range(&self, shard: Option<(u64, u64)>) -> Range<u64> {
        plan_shard_range(self.groups, self.scenarios / self.groups, shard)
    }
}

/// What a manifest says.
#[derive(Debug, Clone)]
struct Manifest {
    name: String,
    shard: Option<(u64, u64)>,
    state: Option<String>,
    sweep_hash: Option<String>,
    sweep_file: Option<String>,
    plan: Option<Plan>,
    histories: bool,
    version: Option<String>,
}

/// What a part's footer says.
#[derive(Debug, Clone)]
struct Part {
    name: String,
    path: PathBuf,
    range: Range<u64>,
    /// Rows, if the footer could be read.
    rows: Option<u64>,
    /// scenario_id min and max from the statistics, when present.
    ids: Option<(u64, u64)>,
    sweep_hash: Option<String>,
    sweep_file: Option<String>,
    plan: Option<Plan>,
    /// Row groups whose `status` statistics do not prove "all ok".
    suspect_row_groups: Vec<usize>,
}

fn read_part(path: &Path, name: &str, range: Range<u64>) -> Part {
    use parquet::file::reader::FileReader;
    use parquet::file::statistics::Statistics;
    let mut part = Part {
        name: name.to_string(),
        path: path.to_path_buf(),
        range,
        rows: None,
        ids: None,
        sweep_hash: None,
        sweep_file: None,
        plan: None,
        suspect_row_groups: Vec::new(),
    };
    let Ok(f) = std::fs::File::open(path) else { return part };
    let Ok(r) = parquet::file::serialized_reader::SerializedFileReader::new(f) else { return part };
    let md = r.metadata();
    let fm = md.file_metadata();
    part.rows = u64::try_from(fm.num_rows()).ok();
    let kv: BTreeMap<&str, &str> = fm
        .key_value_metadata()
        .map(|v| v.iter().filter_map(|k| Some((k.key.as_str(), k.value.as_deref()?))).collect())
        .unwrap_or_default();
    part.sweep_hash = kv.get("sweep_hash").map(|s| s.to_string());
    part.sweep_file = kv.get("sweep_file").map(|s| s.to_string());
    part.plan = Plan::from_strings(kv.get("plan_scenarios").copied(), kv.get("plan_groups").copied());
    let schema = fm.schema_descr();
    let col = |n: &str| (0..schema.num_columns()).find(|&i| schema.column(i).name() == n);
    let (id_col, status_col) = (col("scenario_id"), col("status"));
    let mut lo = u64::MAX;
    let mut hi = 0;
    let mut ids_known = id_col.is_some() && md.num_row_groups() > 0;
    for (g, rg) in md.row_groups().iter().enumerate() {
        if let Some(i) = id_col {
            match rg.column(i).statistics() {
                Some(Statistics::Int64(s)) if s.min_opt().is_some() && s.max_opt().is_some() => {
                    lo = lo.min(*s.min_opt().unwrap_or(&0) as u64);
                    hi = hi.max(*s.max_opt().unwrap_or(&0) as u64);
                }
                _ => ids_known = false,
            }
        }
        let all_ok = status_col.is_some_and(|i| match rg.column(i).statistics() {
            Some(s) => s.min_bytes_opt() == Some(b"ok".as_slice()) && s.max_bytes_opt() == Some(b"ok".as_slice()),
            None => false,
        });
        if !all_ok {
            part.suspect_row_groups.push(g);
        }
    }
    if ids_known {
        part.ids = Some((lo, hi));
    }
    part
}

/// The `status` values that are not "ok" in the given row groups of a part.
fn failed_statuses(part: &Part) -> std::result::Result<Vec<(u64, String)>, String> {
    use arrow_array::{Array, StringArray, UInt64Array};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    use parquet::arrow::ProjectionMask;
    if part.suspect_row_groups.is_empty() {
        return Ok(Vec::new());
    }
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", part.path.display());
    let f = std::fs::File::open(&part.path).map_err(|e| err(&e))?;
    let b = ParquetRecordBatchReaderBuilder::try_new(f).map_err(|e| err(&e))?;
    let mask = ProjectionMask::columns(b.parquet_schema(), ["scenario_id", "status"]);
    let r = b.with_projection(mask).with_row_groups(part.suspect_row_groups.clone()).build().map_err(|e| err(&e))?;
    let mut out = Vec::new();
    for batch in r {
        let batch = batch.map_err(|e| err(&e))?;
        let ids = batch.column_by_name("scenario_id").and_then(|c| c.as_any().downcast_ref::<UInt64Array>().cloned());
        let st = batch.column_by_name("status").and_then(|c| c.as_any().downcast_ref::<StringArray>().cloned());
        let (Some(ids), Some(st)) = (ids, st) else { return Err(err(&"no scenario_id or status column")) };
        for i in 0..batch.num_rows() {
            if !st.is_null(i) && st.value(i) != "ok" {
                out.push((ids.value(i), st.value(i).to_string()));
            }
        }
    }
    Ok(out)
}

/// Quotes a word (a path) for a POSIX shell when it holds anything but
/// plain characters, as the commands `status` and `limit` print.
pub fn shell_word(s: &str) -> String {
    let plain = !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "/._-+=:,@%".contains(c));
    if plain {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// The files of one shard's data directories.
#[derive(Debug, Default)]
struct ShardFiles {
    parts: Vec<Part>,
    strange: Vec<String>,
    temporary: Vec<String>,
}

fn list_dir(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|rd| rd.flatten().map(|e| e.file_name().to_string_lossy().to_string()).collect())
        .unwrap_or_default();
    v.sort();
    v
}

fn shard_files(out: &Path, shard: Option<(u64, u64)>) -> ShardFiles {
    let sd = shard_dir(shard);
    let sum = out.join("summary").join(&sd);
    let mut files = ShardFiles::default();
    for n in list_dir(&sum) {
        let p = sum.join(&n);
        if n.starts_with(".part-") && n.ends_with(".tmp") {
            files.temporary.push(format!("summary/{}", Path::new(&sd).join(&n).display()));
        } else if n.starts_with("part-") && n.ends_with(".parquet") && p.is_file() {
            match parse_part_name(&n) {
                Some(r) => files.parts.push(read_part(&p, &n, r)),
                None => files.strange.push(n),
            }
        }
    }
    for sub in ["girders", "histories"] {
        for n in list_dir(&out.join(sub).join(&sd)) {
            if n.starts_with(".part-") && n.ends_with(".tmp") {
                files.temporary.push(format!("{sub}/{}", Path::new(&sd).join(&n).display()));
            }
        }
    }
    files
}

fn read_manifest(path: &Path, name: &str, shard: Option<(u64, u64)>) -> std::result::Result<Manifest, String> {
    let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
    let m: serde_json::Value = serde_json::from_str(&text).map_err(|e| e.to_string())?;
    let s = |k: &str| m[k].as_str().map(str::to_string);
    Ok(Manifest {
        name: name.to_string(),
        shard,
        state: s("state"),
        sweep_hash: s("sweep_hash"),
        sweep_file: s("sweep_file"),
        plan: Plan::from_strings(m["plan_scenarios"].as_str(), m["plan_groups"].as_str()),
        histories: m["histories"].as_bool().unwrap_or(false),
        version: s("bumpsweep_version"),
    })
}

/// Finds the sweep file a manifest names: as written (relative to here),
/// else relative to each parent of DIR (a run started from the directory
/// above `--out`). Prefers a candidate with the results' sweep hash; with
/// the loaded sweep when one is found.
fn find_sweep(named: &str, dir: &Path, hash: Option<&str>) -> Option<(String, Sweep)> {
    let named_path = Path::new(named);
    let mut cands: Vec<PathBuf> = vec![named_path.to_path_buf()];
    if named_path.is_relative() {
        for a in dir.ancestors().skip(1) {
            cands.push(a.join(named_path));
        }
        if let Ok(abs) = dir.canonicalize() {
            for a in abs.ancestors().skip(1) {
                cands.push(a.join(named_path));
            }
        }
    }
    let mut seen = BTreeSet::new();
    let mut first: Option<(String, Sweep)> = None;
    for c in cands {
        if !c.is_file() || !seen.insert(c.canonicalize().unwrap_or(c.clone())) {
            continue;
        }
        let Ok(sw) = Sweep::from_file(&c) else { continue };
        let shown = c.display().to_string();
        if hash.is_none_or(|h| sweep_hash(&sw) == h) {
            return Some((shown, sw));
        }
        if first.is_none() {
            first = Some((shown, sw));
        }
    }
    first
}

/// The most frequent value (ties: the first seen).
fn majority<'a>(items: impl IntoIterator<Item = &'a str>) -> Option<String> {
    let mut counts: Vec<(&str, usize)> = Vec::new();
    for x in items {
        match counts.iter_mut().find(|(y, _)| *y == x) {
            Some((_, n)) => *n += 1,
            None => counts.push((x, 1)),
        }
    }
    let best = counts.iter().map(|(_, n)| *n).max()?;
    counts.into_iter().find(|(_, n)| *n == best).map(|(x, _)| x.to_string())
}

fn say_layout(n: Option<u64>) -> String {
    n.map_or("an unsharded run".to_string(), |n| format!("{n} shards"))
}

/// What the top level of a run directory holds.
struct TopLevel {
    /// The manifests that could be read.
    manifests: Vec<Manifest>,
    /// Files named like a manifest, whether they could be read or not.
    manifest_files: usize,
    /// The layouts (shard count N; None: unsharded) whose shard lock a live
    /// process holds now.
    held_layouts: BTreeSet<Option<u64>>,
}

/// Reads the manifests at the top of `dir` and tries its shard locks; a
/// manifest that cannot be read is said in `notes`.
fn read_top_level(dir: &Path, notes: &mut Vec<String>) -> TopLevel {
    let mut top = TopLevel { manifests: Vec::new(), manifest_files: 0, held_layouts: BTreeSet::new() };
    for n in list_dir(dir) {
        let shard = if n == "manifest.json" {
            Some(None)
        } else {
            n.strip_prefix("manifest.").and_then(|r| r.strip_suffix(".json")).and_then(parse_tag).map(Some)
        };
        if let Some(shard) = shard {
            top.manifest_files += 1;
            match read_manifest(&dir.join(&n), &n, shard) {
                Ok(m) => top.manifests.push(m),
                Err(e) => notes.push(format!("{n} cannot be read ({e}): its shard is judged by its parts alone")),
            }
            continue;
        }
        let lock_shard = if n == ".lock" { Some(None) } else { n.strip_prefix(".lock.").and_then(parse_tag).map(Some) };
        if let Some(s) = lock_shard {
            if matches!(try_lock(&dir.join(&n)), Lock::Held(_)) {
                top.held_layouts.insert(s.map(|(_, n)| n));
            }
        }
    }
    top
}

/// The files of the directory's limit search (`bumpsweep limit`), as found.
struct LimitFiles {
    /// `DIR/limits.parquet`, the finished table.
    table_path: PathBuf,
    /// `DIR/.limits-progress`, the checkpoint of an unfinished search.
    checkpoint_path: PathBuf,
    /// `DIR/.lock.limit`, tried.
    lock: Lock,
    /// Whether DIR holds a limit search: the table, the checkpoint or a held lock.
    present: bool,
    /// The table's footer, if the table is there.
    table: Option<Part>,
    /// The checkpoint's header and its count of finished configurations, if
    /// the checkpoint is there (None inside: this version cannot read it).
    peeked: Option<Option<(limit_progress::Header, u64)>>,
}

impl LimitFiles {
    fn look(dir: &Path) -> Self {
        let table_path = dir.join("limits.parquet");
        let checkpoint_path = dir.join(limit_progress::FILE);
        let lock = try_lock(&dir.join(limit_progress::LOCK));
        let present = table_path.is_file() || checkpoint_path.is_file() || matches!(lock, Lock::Held(_));
        let table = table_path.is_file().then(|| read_part(&table_path, limit_progress::RESULT, 0..1));
        let peeked = checkpoint_path.is_file().then(|| limit_progress::peek(&checkpoint_path));
        LimitFiles { table_path, checkpoint_path, lock, present, table, peeked }
    }

    /// The checkpoint's header, if it is there and readable.
    fn header(&self) -> Option<&limit_progress::Header> {
        self.peeked.as_ref()?.as_ref().map(|(h, _)| h)
    }
}

/// The layouts `dir` holds (shard count N; None: unsharded): those its
/// manifests, the summary's shard directories, its unsharded parts and the
/// held locks speak of. More than one is said in `notes`.
fn layouts(
    dir: &Path,
    shown: &str,
    top: &TopLevel,
    has_summary: bool,
    notes: &mut Vec<String>,
) -> BTreeSet<Option<u64>> {
    let summary = dir.join("summary");
    let mut layouts: BTreeSet<Option<u64>> = top.manifests.iter().map(|m| m.shard.map(|(_, n)| n)).collect();
    layouts.extend(top.held_layouts.iter().copied());
    let mut unsharded_parts = false;
    for n in list_dir(&summary) {
        if let Some((_, k)) = parse_tag(&n) {
            if summary.join(&n).is_dir() && !list_dir(&summary.join(&n)).is_empty() {
                layouts.insert(Some(k));
            }
        } else if n.starts_with("part-") || (n.starts_with(".part-") && n.ends_with(".tmp")) {
            unsharded_parts = true;
        }
    }
    if unsharded_parts {
        layouts.insert(None);
    }
    if layouts.is_empty() && has_summary {
        layouts.insert(None); // a run that died before its manifest
    }
    if layouts.len() > 1 {
        let all: Vec<String> = layouts.iter().map(|n| say_layout(*n)).collect();
        notes.push(format!(
            "{shown} mixes the results of {}: their union would repeat scenarios (`run` refuses to add to it); \
             keep one layout, or use another --out",
            all.join(" and ")
        ));
    }
    layouts
}

/// The shards of every layout, in order: None for an unsharded run, (K, N)
/// for K = 1 … N.
fn shard_keys(layouts: &BTreeSet<Option<u64>>) -> Vec<Option<(u64, u64)>> {
    let mut shard_keys: Vec<Option<(u64, u64)>> = Vec::new();
    for l in layouts {
        match l {
            None => shard_keys.push(None),
            Some(n) => shard_keys.extend((1..=*n).map(|k| Some((k, *n)))),
        }
    }
    shard_keys
}

/// Whether the sweep hash `h` is `reference` (either unknown counts as the same).
fn same_sweep(reference: Option<&str>, h: Option<&str>) -> bool {
    h.is_none() || reference.is_none() || h == reference
}

/// The sweep the results are of, as the manifests, the parts, the limit
/// search and the sweep file tell.
struct Origin {
    /// The results' sweep hash: the manifests' majority, else the parts',
    /// else the limit search's.
    hash: Option<String>,
    /// The sweep file the results name.
    file: Option<String>,
    /// That file as found from here, and the sweep it holds.
    found: Option<(String, Sweep)>,
    /// Whether the file found now means another sweep than the results.
    changed: bool,
    /// The plan: the manifests', else the parts', else the sweep file's.
    plan: Option<Plan>,
    /// Whether a manifest of this sweep says the run writes histories.
    histories: bool,
}

impl Origin {
    /// Works out the results' sweep; manifests of another sweep or version,
    /// and a sweep file changed or not found, are said in `notes`.
    fn read(
        dir: &Path,
        shown: &str,
        manifests: &[Manifest],
        files: &[ShardFiles],
        lim: &LimitFiles,
        notes: &mut Vec<String>,
    ) -> Self {
        let parts = || files.iter().flat_map(|f| f.parts.iter());
        let hash = majority(manifests.iter().filter_map(|m| m.sweep_hash.as_deref()))
            .or_else(|| majority(parts().filter_map(|p| p.sweep_hash.as_deref())))
            .or_else(|| lim.table.as_ref().and_then(|l| l.sweep_hash.clone()))
            .or_else(|| lim.header().map(|h| h.sweep_hash.clone()));
        let same = |h: Option<&str>| same_sweep(hash.as_deref(), h);
        note_other_manifests(manifests, hash.as_deref(), notes);
        let file = manifests
            .iter()
            .filter(|m| same(m.sweep_hash.as_deref()))
            .find_map(|m| m.sweep_file.clone())
            .or_else(|| parts().filter(|p| same(p.sweep_hash.as_deref())).find_map(|p| p.sweep_file.clone()))
            .or_else(|| lim.table.as_ref().and_then(|l| l.sweep_file.clone()))
            .or_else(|| lim.header().map(|h| h.sweep_file.clone()));
        let found = file.as_deref().and_then(|f| find_sweep(f, dir, hash.as_deref()));
        let changed = sweep_file_changed(found.as_ref(), file.as_deref(), hash.as_deref(), shown, notes);
        let plan = manifests
            .iter()
            .filter(|m| same(m.sweep_hash.as_deref()))
            .find_map(|m| m.plan)
            .or_else(|| parts().filter(|p| same(p.sweep_hash.as_deref())).find_map(|p| p.plan))
            .or_else(|| {
                found.as_ref().filter(|_| !changed).map(|(_, s)| Plan { scenarios: s.len(), groups: s.groups() })
            });
        let histories = manifests.iter().any(|m| m.histories && same(m.sweep_hash.as_deref()));
        Origin { hash, file, found, changed, plan, histories }
    }

    /// Whether the sweep hash `h` is the results' (either unknown counts as the same).
    fn same(&self, h: Option<&str>) -> bool {
        same_sweep(self.hash.as_deref(), h)
    }

    /// The command that finishes `shard` of the run in `shown`.
    fn run_command(&self, shown: &str, shard: Option<(u64, u64)>) -> String {
        let sweep_word =
            shell_word(self.found.as_ref().map(|(p, _)| p.as_str()).or(self.file.as_deref()).unwrap_or("SWEEP.toml"));
        format!(
            "bumpsweep run {sweep_word} --out {}{}{} --resume",
            shell_word(shown),
            shard.map_or(String::new(), |(k, n)| format!(" --shard {k}/{n}")),
            if self.histories { " --histories" } else { "" }
        )
    }
}

/// Says in `notes` which manifests are of another sweep than `hash`, and
/// whether one was written by another version of bumpsweep.
fn note_other_manifests(manifests: &[Manifest], hash: Option<&str>, notes: &mut Vec<String>) {
    for m in manifests.iter().filter(|m| !same_sweep(hash, m.sweep_hash.as_deref())) {
        notes.push(format!(
            "{} is of a different sweep (hash {}, the others' {}): its shard's results do not belong to this \
             dataset, and `run` refuses to add to the directory until it is moved out",
            m.name,
            m.sweep_hash.as_deref().unwrap_or("?"),
            hash.unwrap_or("?")
        ));
    }
    let version = env!("CARGO_PKG_VERSION");
    if let Some(v) = manifests.iter().filter_map(|m| m.version.as_deref()).find(|v| *v != version) {
        notes.push(format!(
            "written by bumpsweep {v}; this is {version}: `run --resume` with this version refuses to add to it"
        ));
    }
}

/// Whether the sweep file `found` from here now has another sweep hash than
/// the results' `hash`; that, or the named `file` not found, is said in `notes`.
fn sweep_file_changed(
    found: Option<&(String, Sweep)>,
    file: Option<&str>,
    hash: Option<&str>,
    shown: &str,
    notes: &mut Vec<String>,
) -> bool {
    let mut changed = false;
    if let Some((path, sw)) = found {
        if hash.is_some_and(|h| h != sweep_hash(sw)) {
            changed = true;
            notes.push(format!(
                "{path} has changed since the run (sweep hash {} now, {} in the results): `run --resume` refuses it; \
                 restore the file as it was, or start afresh in another --out",
                sweep_hash(sw),
                hash.unwrap_or("?")
            ));
        }
    } else if let Some(f) = file {
        notes.push(format!(
            "the sweep file {f} is not found from here (nor beside {shown}): the commands below name it as the run \
             did; run them from the directory the run was started in"
        ));
    }
    changed
}

/// What judging a shard needs to know of the whole directory.
struct Judge<'a> {
    dir: &'a Path,
    /// The directory as given.
    shown: &'a str,
    manifests: &'a [Manifest],
    origin: &'a Origin,
    /// Whether the directory holds a single layout: the commands are named only then.
    one_layout: bool,
}

/// What the shards' complete parts add up to.
#[derive(Default)]
struct Tally {
    /// The scenario-id ranges of every complete part counted.
    counted: Vec<Range<u64>>,
    /// Their failed scenarios, by kind.
    by_kind: super::run::Failures,
}

/// One shard as the directory holds it.
struct ShardIn<'a> {
    /// `shard=K-of-N` (empty for an unsharded run): its folder in summary/, girders/, histories/.
    sd: String,
    manifest: Option<&'a Manifest>,
    files: ShardFiles,
    /// The shard's share of the plan's scenario ids, when the plan is known.
    range: Option<Range<u64>>,
}

impl Judge<'_> {
    /// Judges one shard and adds its complete parts to `tally`; anything odd
    /// is said in `notes`.
    fn shard(
        &self,
        key: Option<(u64, u64)>,
        files: ShardFiles,
        tally: &mut Tally,
        notes: &mut Vec<String>,
    ) -> ShardStatus {
        let dir = self.dir;
        let m = self.manifests.iter().find(|m| dir.join(&m.name) == manifest_path(dir, key));
        let lock = try_lock(&lock_path(dir, key));
        let sh = ShardIn { sd: shard_dir(key), manifest: m, files, range: self.origin.plan.map(|p| p.range(key)) };
        let mut st = ShardStatus {
            shard: key.map(|(k, n)| format!("{k}/{n}")),
            state: State::Missing,
            reason: String::new(),
            manifest_state: m.and_then(|m| m.state.clone()),
            pid: None,
            scenarios_expected: sh.range.as_ref().map(|r| r.end - r.start),
            scenarios_done: 0,
            scenarios_failed: 0,
            parts: 0,
            foreign_parts: Vec::new(),
            bad_parts: sh.files.strange.clone(),
            temporary_parts: sh.files.temporary.clone(),
            command: None,
            seconds_since_last_write: last_write_age(
                m.map(|m| dir.join(&m.name)).into_iter().chain(sh.files.parts.iter().map(|p| p.path.clone())),
            ),
        };
        let mine = self.count_parts(&sh, &mut st, tally, notes);
        st.scenarios_done = covered(&mine, sh.range.as_ref());
        let outside = covered(&mine, None) - st.scenarios_done;
        if outside > 0 {
            notes.push(format!(
                "{outside} scenario(s) in summary/{} lie outside shard {}'s share of the plan",
                sh.sd,
                st.shard.as_deref().unwrap_or("1/1")
            ));
        }
        let lock_name = lock_path(dir, key).file_name().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
        if let Lock::Untried(e) = &lock {
            notes.push(format!("{lock_name} cannot be tried ({e}): whether a process is writing the shard is unknown"));
        }
        (st.state, st.reason) = self.judge_shard(&sh, &st, &lock, &lock_name);
        // The holder's pid, or the last writer's where it stopped without finishing.
        st.pid = match (st.state, &lock) {
            (State::Running | State::Interrupted, Lock::Held(p) | Lock::Free(p)) => *p,
            _ => None,
        };
        if matches!(st.state, State::Interrupted | State::Missing) && self.one_layout {
            st.command = Some(self.origin.run_command(self.shown, key));
        }
        st
    }

    /// Counts the shard's complete parts of this sweep into `st` and `tally`
    /// and returns their id ranges; a part of another sweep, unreadable, of
    /// the wrong length or without its girders/histories companion is
    /// listed in `st` instead.
    fn count_parts(
        &self,
        sh: &ShardIn,
        st: &mut ShardStatus,
        tally: &mut Tally,
        notes: &mut Vec<String>,
    ) -> Vec<Range<u64>> {
        let (dir, sd) = (self.dir, &sh.sd);
        let space = dir.join("girders").join(sd).is_dir();
        let hist = sh.manifest.is_some_and(|m| m.histories);
        let mut mine: Vec<Range<u64>> = Vec::new();
        for p in &sh.files.parts {
            let len = p.range.end - p.range.start;
            if !self.origin.same(p.sweep_hash.as_deref()) {
                st.foreign_parts.push(format!("{} (sweep hash {})", p.name, p.sweep_hash.as_deref().unwrap_or("?")));
                continue;
            }
            let ids_ok = p.ids.is_none_or(|(a, b)| a == p.range.start && b + 1 == p.range.end);
            let companions_ok = (!space || dir.join("girders").join(sd).join(&p.name).is_file())
                && (!hist || dir.join("histories").join(sd).join(&p.name).is_file());
            if p.rows != Some(len) || !ids_ok {
                st.bad_parts.push(format!(
                    "{} ({})",
                    p.name,
                    match p.rows {
                        None => "unreadable".to_string(),
                        Some(r) if r != len => format!("{r} rows, its name says {len}"),
                        Some(_) => "its scenario ids do not match its name".to_string(),
                    }
                ));
                continue;
            }
            if !companions_ok {
                st.bad_parts.push(format!("{} (its girders/ or histories/ part is missing)", p.name));
                continue;
            }
            st.parts += 1;
            mine.push(p.range.clone());
            tally.counted.push(p.range.clone());
            match failed_statuses(p) {
                Ok(fails) => {
                    for (id, msg) in fails {
                        if sh.range.as_ref().is_none_or(|r| r.contains(&id)) {
                            st.scenarios_failed += 1;
                        }
                        tally.by_kind.add(&msg);
                    }
                }
                Err(e) => notes.push(format!("status column not read: {e}")),
            }
        }
        mine
    }

    /// The shard's state and why, from its lock, its manifest and what its
    /// parts hold (`st`, counted).
    fn judge_shard(&self, sh: &ShardIn, st: &ShardStatus, lock: &Lock, lock_name: &str) -> (State, String) {
        let m = sh.manifest;
        let all_there = st.scenarios_expected.is_some_and(|e| st.scenarios_done == e);
        let nothing = m.is_none() && sh.files.parts.is_empty() && sh.files.strange.is_empty();
        if let Lock::Held(pid) = lock {
            (
                State::Running,
                format!("a live process{} holds {lock_name} now", pid.map_or(String::new(), |p| format!(" (pid {p})"))),
            )
        } else if nothing {
            (State::Missing, "no manifest and no parts".into())
        } else if all_there {
            let why = match m.and_then(|m| m.state.as_deref()) {
                Some("complete") => "every scenario of its share is in a complete part".to_string(),
                Some(s) => format!("every scenario of its share is in a complete part (its manifest still says {s:?})"),
                None => "every scenario of its share is in a complete part (no manifest)".to_string(),
            };
            (State::Complete, why)
        } else {
            let foreign = m.filter(|m| !self.origin.same(m.sweep_hash.as_deref()));
            let why = match (m.and_then(|m| m.state.as_deref()), self.origin.plan.is_some()) {
                _ if foreign.is_some() => format!(
                    "its manifest is of a different sweep (hash {}): move it and the shard's parts out of {}, \
                     then run the shard",
                    foreign.and_then(|m| m.sweep_hash.as_deref()).unwrap_or("?"),
                    self.shown
                ),
                (_, false) => "the plan is unknown (no manifest or part names it)".to_string(),
                (Some("interrupted"), _) => {
                    "stopped by a signal (SIGTERM/SIGINT); its manifest says \"interrupted\"".into()
                }
                (Some("running"), _) => format!(
                    "killed: its manifest says \"running\" but no process holds its lock (kill -9, a crash or a \
                     lost node){}",
                    st.seconds_since_last_write.map_or(String::new(), |a| format!("; last write {} ago", ago(a)))
                ),
                (Some("complete"), _) => "parts are missing although its manifest says \"complete\"".into(),
                (Some(s), _) => format!("scenarios are missing (manifest state {s:?})"),
                (None, _) => "parts without a manifest (the run died before writing it, or it was removed)".into(),
            };
            (State::Interrupted, why)
        }
    }
}

/// The run's dataset as a whole.
struct Dataset {
    /// Distinct scenario ids in the parts counted.
    scenarios_done: u64,
    /// Scenarios found in more than one part.
    duplicate_scenarios: u64,
    /// Scenario ids of the plan in no part counted (null when the plan is unknown).
    missing_scenarios: Option<u64>,
    /// Whether the dataset is complete (null when DIR holds no run results).
    run_complete: Option<bool>,
}

/// Adds up the shards; scenarios in more than one part, parts of another
/// sweep (than `hash`) and temporary parts are said in `notes`.
fn dataset(
    shards: &[ShardStatus],
    counted: &[Range<u64>],
    plan: Option<Plan>,
    one_layout: bool,
    hash: Option<&str>,
    notes: &mut Vec<String>,
) -> Dataset {
    let scenarios_done = covered(counted, None);
    let total_len: u64 = counted.iter().map(|r| r.end - r.start).sum();
    let duplicate_scenarios = total_len - scenarios_done;
    let missing_scenarios = plan.map(|p| p.scenarios - covered(counted, Some(&(0..p.scenarios))));
    if duplicate_scenarios > 0 {
        notes.push(format!(
            "{duplicate_scenarios} scenario(s) are in more than one part: a reader of summary/**/*.parquet sees them twice"
        ));
    }
    let foreign: usize = shards.iter().map(|s| s.foreign_parts.len()).sum();
    if foreign > 0 {
        notes.push(format!(
            "{foreign} part(s) come from a different sweep (another sweep hash than {}): they are not counted, and a \
             reader of summary/**/*.parquet would mix them in; move them out",
            hash.unwrap_or("?")
        ));
    }
    let temps: usize = shards.iter().map(|s| s.temporary_parts.len()).sum();
    if temps > 0 {
        notes.push(format!(
            "{temps} hidden temporary part(s) (.part-*.tmp): left by a killed writer (the next run of the shard removes \
             them; readers never see them), or being written by a running one"
        ));
    }
    let bad: usize = shards.iter().map(|s| s.bad_parts.len()).sum();
    let run_complete = (!shards.is_empty()).then(|| {
        one_layout
            && shards.iter().all(|s| s.state == State::Complete)
            && missing_scenarios == Some(0)
            && duplicate_scenarios == 0
            && foreign == 0
            && bad == 0
    });
    Dataset { scenarios_done, duplicate_scenarios, missing_scenarios, run_complete }
}

/// The limit search of the directory; one of another sweep than the run's
/// results is said in `notes`.
fn limit_status(lim: &LimitFiles, origin: &Origin, shown: &str, notes: &mut Vec<String>) -> LimitStatus {
    let expected = lim
        .header()
        .map(|h| h.configurations)
        .or(origin.found.as_ref().filter(|_| !origin.changed).map(|(_, s)| s.groups()))
        .or(origin.plan.map(|p| p.groups));
    let limit_hash =
        lim.table.as_ref().and_then(|l| l.sweep_hash.clone()).or_else(|| lim.header().map(|h| h.sweep_hash.clone()));
    if !origin.same(limit_hash.as_deref()) {
        notes.push(format!(
            "the limit search is of a different sweep (hash {}) than the run's results ({})",
            limit_hash.as_deref().unwrap_or("?"),
            origin.hash.as_deref().unwrap_or("?")
        ));
    }
    let rows = lim.table.as_ref().and_then(|l| l.rows);
    let kept = lim.peeked.as_ref().map(|p| p.as_ref().map_or(0, |(_, n)| *n));
    let (state, reason) = judge_limit(lim, rows, expected);
    let limit_sweep = origin
        .found
        .as_ref()
        .filter(|(_, s)| limit_hash.as_deref().is_none_or(|h| h == sweep_hash(s)))
        .map(|(p, _)| p.clone())
        .or_else(|| lim.header().map(|h| h.sweep_file.clone()))
        .or(origin.file.clone())
        .unwrap_or("SWEEP.toml".into());
    LimitStatus {
        command: (state == State::Interrupted)
            .then(|| format!("bumpsweep limit {} --out {} --resume", shell_word(&limit_sweep), shell_word(shown))),
        state,
        reason,
        file: lim.table.as_ref().map(|_| lim.table_path.display().to_string()),
        checkpoint: lim.peeked.as_ref().map(|_| lim.checkpoint_path.display().to_string()),
        configurations_done: kept.or(rows).unwrap_or(0),
        configurations_expected: expected,
        sweep_hash: limit_hash,
    }
}

/// The limit search's state and why, from its lock, its checkpoint and the
/// `rows` of its table against the `expected` configurations.
fn judge_limit(lim: &LimitFiles, rows: Option<u64>, expected: Option<u64>) -> (State, String) {
    match (&lim.lock, &lim.peeked, rows) {
        (Lock::Held(pid), ..) => (
            State::Running,
            format!(
                "a live `bumpsweep limit`{} holds {} now",
                pid.map_or(String::new(), |p| format!(" (pid {p})")),
                limit_progress::LOCK
            ),
        ),
        (_, Some(None), _) => {
            (State::Interrupted, format!("{} is not a checkpoint this version can read", limit_progress::FILE))
        }
        (_, Some(Some((_, n))), _) => (
            State::Interrupted,
            format!(
                "stopped (a signal, kill -9 or a crash): {n} of {} configuration(s) kept in {}",
                count_or_unknown(expected),
                limit_progress::FILE
            ),
        ),
        (_, None, None) => (State::Interrupted, format!("{} cannot be read", limit_progress::RESULT)),
        (_, None, Some(r)) if expected.is_some_and(|e| e != r) => (
            State::Interrupted,
            format!(
                "{} holds {r} of the plan's {} configuration(s)",
                limit_progress::RESULT,
                count_or_unknown(expected)
            ),
        ),
        (_, None, Some(r)) => (State::Complete, format!("{} holds all {r} configuration(s)", limit_progress::RESULT)),
    }
}

/// The failed scenarios by kind as reported: the largest [`MAX_KINDS`] kinds.
fn failures(by_kind: &super::run::Failures) -> Failures {
    let (lines, more_kinds, more_scenarios) = by_kind.summary(MAX_KINDS);
    Failures {
        total: by_kind.total(),
        kinds: lines.into_iter().map(|(count, kind)| FailureKind { kind, count }).collect(),
        more_kinds: more_kinds as u64,
        more_scenarios,
    }
}

/// Reads the run directory `dir` and says, per shard, what is done and
/// what is left; an error only when `dir` is not a run directory.
pub fn status(dir: &Path) -> Result<RunStatus> {
    let shown = dir.display().to_string();
    let not_run = |why: String| -> crate::error::Error {
        InputError::new(&shown, "", format!("not a bumpsweep run directory: {why}")).into()
    };
    if !dir.is_dir() {
        return Err(not_run(if dir.exists() { "not a directory".into() } else { "no such directory".into() }));
    }
    let mut notes = Vec::new();
    let top = read_top_level(dir, &mut notes);
    let has_summary = dir.join("summary").is_dir();
    let lim = LimitFiles::look(dir);
    if top.manifest_files == 0 && !has_summary && !lim.present {
        return Err(not_run(format!(
            "no manifest*.json, summary/, limits.parquet or {} in it (give the --out directory of `bumpsweep run` or \
             `bumpsweep limit`)",
            limit_progress::FILE
        )));
    }
    let layouts = layouts(dir, &shown, &top, has_summary, &mut notes);
    let shard_keys = shard_keys(&layouts);
    let files: Vec<ShardFiles> = shard_keys.iter().map(|s| shard_files(dir, *s)).collect();
    let origin = Origin::read(dir, &shown, &top.manifests, &files, &lim, &mut notes);
    let one_layout = layouts.len() == 1;
    let judge = Judge { dir, shown: &shown, manifests: &top.manifests, origin: &origin, one_layout };
    let mut tally = Tally::default();
    let mut shards = Vec::new();
    for (shard, f) in shard_keys.iter().zip(files) {
        shards.push(judge.shard(*shard, f, &mut tally, &mut notes));
    }
    let whole = dataset(&shards, &tally.counted, origin.plan, one_layout, origin.hash.as_deref(), &mut notes);
    let limit_status = lim.present.then(|| limit_status(&lim, &origin, &shown, &mut notes));
    let complete =
        whole.run_complete.unwrap_or(true) && limit_status.as_ref().is_none_or(|l| l.state == State::Complete);
    if shards.is_empty() {
        notes.push(format!("{shown} holds a `bumpsweep limit` search only, no `run` results"));
    }
    let commands = shards
        .iter()
        .filter_map(|s| s.command.clone())
        .chain(limit_status.as_ref().and_then(|l| l.command.clone()))
        .collect();
    let failures = failures(&tally.by_kind);
    Ok(RunStatus {
        complete,
        run_complete: whole.run_complete,
        dir: shown,
        sweep_file: origin.file,
        sweep_file_found: origin.found.map(|(p, _)| p),
        sweep_hash: origin.hash,
        sweep_file_changed: origin.changed,
        shard_count: match layouts.iter().collect::<Vec<_>>().as_slice() {
            [one] => **one,
            _ => None,
        },
        scenarios_expected: origin.plan.map(|p| p.scenarios),
        configurations: origin.plan.map(|p| p.groups),
        scenarios_done: whole.scenarios_done,
        duplicate_scenarios: whole.duplicate_scenarios,
        missing_scenarios: whole.missing_scenarios,
        shards,
        failures,
        commands,
        limits: limit_status,
        notes,
    })
}

/// A duration in s as the report prints it: `12 s`, `7 min`, `3.5 h`, `2.0 days`.
fn ago(s: f64) -> String {
    match s {
        s if s < 120.0 => format!("{s:.0} s"),
        s if s < 7200.0 => format!("{:.0} min", s / 60.0),
        s if s < 172_800.0 => format!("{:.1} h", s / 3600.0),
        s => format!("{:.1} days", s / 86400.0),
    }
}

/// Seconds since the newest of `files` was modified.
fn last_write_age(files: impl Iterator<Item = PathBuf>) -> Option<f64> {
    let newest = files.filter_map(|p| std::fs::metadata(p).ok()?.modified().ok()).max()?;
    Some(std::time::SystemTime::now().duration_since(newest).map_or(0.0, |d| d.as_secs_f64()))
}

/// A count, or `?` when unknown.
fn count_or_unknown(n: Option<u64>) -> String {
    n.map_or("?".to_string(), |n| n.to_string())
}

/// Distinct ids in the union of `ranges` (within `within`, if given).
fn covered(ranges: &[Range<u64>], within: Option<&Range<u64>>) -> u64 {
    let mut v: Vec<Range<u64>> = ranges
        .iter()
        .map(|r| match within {
            Some(w) => r.start.max(w.start)..r.end.min(w.end),
            None => r.clone(),
        })
        .filter(|r| r.start < r.end)
        .collect();
    v.sort_by_key(|r| r.start);
    let (mut n, mut end) = (0, 0);
    for r in v {
        let a = r.start.max(end);
        if r.end > a {
            n += r.end - a;
            end = r.end;
        }
    }
    n
}

/// Shard numbers as compact ranges: `1-5, 7, 9-12`.
fn compact(ks: &[u64]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < ks.len() {
        let mut j = i;
        while j + 1 < ks.len() && ks[j + 1] == ks[j] + 1 {
            j += 1;
        }
        out.push(if j == i { ks[i].to_string() } else { format!("{}-{}", ks[i], ks[j]) });
        i = j + 1;
    }
    out.join(", ")
}

/// Kinds of failure the text report lists.
const SHOWN_KINDS: usize = 8;

impl RunStatus {
    /// The report in words, as `bumpsweep status DIR` prints it.
    pub fn text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "run         {}  (sweep {}{}; {}{})",
            self.dir,
            self.sweep_file.as_deref().unwrap_or("unknown"),
            self.sweep_hash.as_deref().map_or(String::new(), |h| format!(", hash {h}")),
            match (self.shards.is_empty(), self.shard_count) {
                (true, _) => "`limit` results only".to_string(),
                (false, Some(1)) => "1 shard".to_string(),
                (false, Some(n)) => format!("{n} shards"),
                (false, None) if self.shards.len() == 1 => "unsharded".to_string(),
                (false, None) => "mixed layouts".to_string(),
            },
            self.scenarios_expected.filter(|_| !self.shards.is_empty()).map_or(String::new(), |n| format!(
                ", {n} scenarios in {} configuration(s)",
                count_or_unknown(self.configurations)
            )),
        );
        self.write_shards(&mut s);
        if let Some(l) = &self.limits {
            let _ = writeln!(
                s,
                "limits      {:<11} {:>8} / {} configurations: {}",
                l.state.name(),
                l.configurations_done,
                count_or_unknown(l.configurations_expected),
                l.reason
            );
        }
        self.write_failures(&mut s);
        for n in &self.notes {
            let _ = writeln!(s, "note        {n}");
        }
        if let Some(done) = self.run_complete {
            let _ = writeln!(
                s,
                "dataset     {}: {} of {} scenarios{}",
                if done { "complete" } else { "incomplete" },
                self.scenarios_done,
                count_or_unknown(self.scenarios_expected),
                if done { ", each exactly once".to_string() } else { String::new() }
            );
        }
        let running = self.shards.iter().filter(|x| x.state == State::Running).count();
        if running > 0 {
            let _ = writeln!(s, "running     {running} shard(s) still being written: wait for them");
        }
        if self.limits.as_ref().is_some_and(|l| l.state == State::Running) {
            let _ = writeln!(s, "running     the limit search: wait for it");
        }
        for (i, c) in self.commands.iter().enumerate() {
            let _ = writeln!(s, "{:<11} {c}", if i == 0 { "finish with" } else { "" });
        }
        s
    }

    /// The shard lines: many complete shards (a big array) on one line, every other shard on its own.
    fn write_shards(&self, s: &mut String) {
        use std::fmt::Write;
        let many = self.shards.len() > 12;
        let done_ks: Vec<u64> = self
            .shards
            .iter()
            .filter(|x| many && x.state == State::Complete)
            .filter_map(|x| x.shard.as_deref()?.split('/').next()?.parse().ok())
            .collect();
        if !done_ks.is_empty() {
            let n: u64 = self.shards.iter().filter(|x| x.state == State::Complete).map(|x| x.scenarios_done).sum();
            let _ = writeln!(s, "complete    {} shard(s): {} ({n} scenarios)", done_ks.len(), compact(&done_ks));
        }
        for x in &self.shards {
            if many && x.state == State::Complete {
                continue;
            }
            let label = x.shard.as_ref().map_or("unsharded".to_string(), |k| format!("shard {k}"));
            let _ = writeln!(
                s,
                "{label:<11} {:<11} {:>8} / {} scenarios{}: {}",
                x.state.name(),
                x.scenarios_done,
                count_or_unknown(x.scenarios_expected),
                if x.scenarios_failed > 0 { format!(" ({} failed)", x.scenarios_failed) } else { String::new() },
                x.reason
            );
            for p in x.foreign_parts.iter().chain(&x.bad_parts).take(5) {
                let _ = writeln!(s, "              not counted: {p}");
            }
            for t in x.temporary_parts.iter().take(5) {
                let _ = writeln!(s, "              temporary:   {t}");
            }
        }
    }

    /// The failed scenarios by kind, the largest [`SHOWN_KINDS`] kinds listed.
    fn write_failures(&self, s: &mut String) {
        use std::fmt::Write;
        let f = &self.failures;
        if f.total > 0 {
            let kinds = f.kinds.len() as u64 + f.more_kinds;
            let _ = writeln!(
                s,
                "failed      {} scenario(s) of {kinds} kind(s) (`status` column; a varying number as [least … largest]):",
                f.total
            );
            for k in f.kinds.iter().take(SHOWN_KINDS) {
                let _ = writeln!(s, "  {:>8} × {}", k.count, k.kind);
            }
            let left: Vec<&FailureKind> = f.kinds.iter().skip(SHOWN_KINDS).collect();
            let (more_k, more_n) =
                (left.len() as u64 + f.more_kinds, left.iter().map(|k| k.count).sum::<u64>() + f.more_scenarios);
            if more_k > 0 {
                let _ = writeln!(
                    s,
                    "  … and {more_k} more kind(s) ({more_n} scenarios; all in `--json` up to {MAX_KINDS})"
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_text_lists_the_largest_kinds_and_says_how_many_more() {
        let kinds: Vec<FailureKind> = (0..10u64)
            .map(|i| FailureKind { kind: format!("kind {}", (b'a' + i as u8) as char), count: 10 - i })
            .collect();
        let st = RunStatus {
            complete: true,
            run_complete: None,
            dir: "d".into(),
            sweep_file: None,
            sweep_file_found: None,
            sweep_hash: None,
            sweep_file_changed: false,
            shard_count: None,
            scenarios_expected: None,
            configurations: None,
            scenarios_done: 0,
            duplicate_scenarios: 0,
            missing_scenarios: None,
            shards: Vec::new(),
            failures: Failures { total: 55 + 7, kinds, more_kinds: 2, more_scenarios: 7 },
            commands: Vec::new(),
            limits: None,
            notes: Vec::new(),
        };
        let text = st.text();
        assert!(text.contains("62 scenario(s) of 12 kind(s)"), "{text}");
        assert!(text.contains("       3 × kind h") && !text.contains("kind i"), "{text}");
        // Kinds i and j (2 + 1 scenarios) and the 2 kinds (7 scenarios) beyond the JSON list.
        assert!(text.contains("… and 4 more kind(s) (10 scenarios"), "{text}");
    }

    #[test]
    fn coverage_counts_each_id_once() {
        assert_eq!(covered(&[0..10, 5..15, 20..25], None), 20);
        assert_eq!(covered(&[0..10, 5..15, 20..25], Some(&(8..22))), 9);
        assert_eq!(compact(&[1, 2, 3, 5, 7, 8]), "1-3, 5, 7-8");
    }
}
