//! The sweep runner: a rayon pool over configurations, Parquet parts written
//! atomically, shards, resume, stop on a signal, progress, failure report.
//!
//! A part holds a range of scenario ids and is named by it:
//! `summary/[shard=K-of-N/]part-{first:012}-{end:012}.parquet` (end exclusive).
//! Fresh parts are cut at multiples of about 32k scenarios in whole groups
//! (64 with histories). A part exists only once complete (temporary name,
//! fsync, rename, directory fsync), so after a crash `--resume` keeps every
//! part on disk and redoes the rest: nothing is lost or duplicated. Shard K
//! of N owns a contiguous range of whole groups, `[⌊(K−1)G/N⌋, ⌊KG/N⌋)`, so
//! every shard gets within one group of 1/N of the scenarios. One process
//! writes a shard at a time (an OS file lock on `DIR/.lock.shard=K-of-N`).
//! On SIGTERM/SIGINT ([`request_stop`]) the runner takes no new work,
//! writes what it solved as complete parts, marks the manifest
//! `interrupted` and returns: `--resume` finishes the job.
//!
//! The workers take the work units in id order, and the main thread puts
//! each solved unit's rows straight into its part's Arrow columns, so a
//! part in memory is its columns (~450 bytes a scenario), never its rows
//! (docs/performance.md, "Memory").

use super::Sweep;
use crate::error::{Error, InputError, Result};
use crate::io::summary::{self, Row};
use crate::model::Model;
use crate::scenario::Method;
use crate::solver::exact::{solve_with, ExactOptions, SystemCache};
use crate::summary::Summary;
use parquet::file::metadata::KeyValue;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Scenarios per summary part (a multiple of the group size is used).
pub const PART_ROWS: u64 = 32_768;
/// Scenarios per part when histories are written too.
pub const PART_ROWS_HISTORIES: u64 = 64;

/// Options of `bumpsweep run`.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Output directory.
    pub out: PathBuf,
    /// Shard (K, N), 1-based K.
    pub shard: Option<(u64, u64)>,
    /// Keep finished parts and do the rest.
    pub resume: bool,
    /// Discard this shard's previous results.
    pub force: bool,
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
    /// Also write time histories.
    pub histories: bool,
    /// Disable the diagonalisation reuse across heights (for benchmarks).
    pub no_reuse: bool,
    /// No progress output.
    pub quiet: bool,
    /// Scenarios per part (default [`PART_ROWS`], or [`PART_ROWS_HISTORIES`] with histories).
    pub part_rows: Option<u64>,
}

/// What a run did.
#[derive(Debug, Clone, Default)]
pub struct RunReport {
    /// Scenarios in this shard's share of the plan.
    pub shard_scenarios: u64,
    /// Scenarios solved now.
    pub solved: u64,
    /// Scenarios found complete from an earlier run.
    pub kept: u64,
    /// Failed scenarios, by kind of message.
    pub failures: Failures,
    /// Wall time, s.
    pub seconds: f64,
    /// Parts written now.
    pub parts_written: usize,
    /// Stopped by [`request_stop`] before the shard was complete.
    pub interrupted: bool,
}

/// Failed scenarios grouped by kind: the message with its numbers masked
/// ("body pitch −102.8°" and "−114.2°" are one kind), each kind with its
/// count and the range of every masked number. Bounded by the number of
/// kinds, not of messages.
#[derive(Debug, Clone, Default)]
pub struct Failures {
    kinds: BTreeMap<String, FailureKind>,
}

/// One kind of failure: how many, the text around its numbers, and each
/// number's least and largest value (with their text as printed).
#[derive(Debug, Clone)]
struct FailureKind {
    count: u64,
    text: Vec<String>,
    ranges: Vec<((f64, String), (f64, String))>,
}

/// Splits `msg` at its numbers: the text between them (one more than the
/// numbers) and the numbers with their text. A number starts at a digit, or
/// a sign (`-`, `+`, `−`) before one, not inside a word or a dotted key
/// (`axle 2` is masked, `vehicle.axles.2.load`, `f1` and `0b101` are not),
/// with an optional fraction and exponent.
fn split_numbers(msg: &str) -> (Vec<String>, Vec<(f64, String)>) {
    let c: Vec<char> = msg.chars().collect();
    let word = |ch: char| ch.is_alphanumeric() || ch == '_';
    let (mut text, mut nums) = (vec![String::new()], Vec::new());
    let mut i = 0;
    while i < c.len() {
        let starts = |j: usize| c.get(j).is_some_and(|d| d.is_ascii_digit());
        let prev_ok = i == 0 || !(word(c[i - 1]) || c[i - 1] == '.');
        let sign = matches!(c[i], '-' | '+' | '−') && starts(i + 1);
        if prev_ok && (starts(i) || sign) {
            let mut j = i + usize::from(sign);
            while starts(j) {
                j += 1;
            }
            if c.get(j) == Some(&'.') && starts(j + 1) {
                j += 1;
                while starts(j) {
                    j += 1;
                }
            }
            if matches!(c.get(j), Some('e' | 'E')) {
                let k = j + 1 + usize::from(matches!(c.get(j + 1), Some('-' | '+')));
                if starts(k) {
                    j = k;
                    while starts(j) {
                        j += 1;
                    }
                }
            }
            if !c.get(j).is_some_and(|&d| word(d)) {
                let s: String = c[i..j].iter().collect();
                if let Ok(v) = s.replace('−', "-").parse::<f64>() {
                    nums.push((v, s));
                    text.push(String::new());
                    i = j;
                    continue;
                }
            }
            // Part of a word (`2nd`, `0b101`): copied as it is.
            let mut k = j;
            while c.get(k).is_some_and(|&d| word(d)) {
                k += 1;
            }
            text.last_mut().expect("never empty").extend(&c[i..k]);
            i = k;
            continue;
        }
        text.last_mut().expect("never empty").push(c[i]);
        i += 1;
    }
    (text, nums)
}

impl Failures {
    /// Counts one failed scenario with status `msg`.
    pub fn add(&mut self, msg: &str) {
        let (text, nums) = split_numbers(msg);
        let key = text.join("#");
        let k = self.kinds.entry(key).or_insert_with(|| FailureKind {
            count: 0,
            text,
            ranges: nums.iter().map(|n| (n.clone(), n.clone())).collect(),
        });
        k.count += 1;
        for (r, n) in k.ranges.iter_mut().zip(nums) {
            if n.0 < r.0 .0 {
                r.0 = n.clone();
            }
            if n.0 > r.1 .0 {
                r.1 = n;
            }
        }
    }

    /// Failed scenarios in all.
    pub fn total(&self) -> u64 {
        self.kinds.values().map(|k| k.count).sum()
    }

    /// Number of kinds.
    pub fn kinds(&self) -> usize {
        self.kinds.len()
    }

    /// The `shown` most frequent kinds, largest count first, each as
    /// (count, the message with every varying number as its range
    /// `[least … largest]`), and the kinds and scenarios left out.
    pub fn summary(&self, shown: usize) -> (Vec<(u64, String)>, usize, u64) {
        let mut all: Vec<(&String, &FailureKind)> = self.kinds.iter().collect();
        all.sort_by(|a, b| b.1.count.cmp(&a.1.count).then(a.0.cmp(b.0)));
        let lines = all
            .iter()
            .take(shown)
            .map(|(_, k)| {
                let mut out = k.text[0].clone();
                for (r, t) in k.ranges.iter().zip(&k.text[1..]) {
                    if r.0 .1 == r.1 .1 {
                        out.push_str(&r.0 .1);
                    } else {
                        out.push_str(&format!("[{} … {}]", r.0 .1, r.1 .1));
                    }
                    out.push_str(t);
                }
                (k.count, out)
            })
            .collect();
        let rest = &all[all.len().min(shown)..];
        (lines, rest.len(), rest.iter().map(|(_, k)| k.count).sum())
    }
}

/// The shard from the scheduler's variables: a SLURM job array
/// (`SLURM_ARRAY_TASK_ID` mapped through `SLURM_ARRAY_TASK_MIN`, `_STEP`
/// and `_COUNT`: shard `(ID − MIN) / STEP + 1` of `COUNT`), or a Kubernetes
/// Indexed Job (`JOB_COMPLETION_INDEX`, 0-based, of `JOB_COMPLETIONS`, which
/// the Job must set to its `completions`). None outside either; an id that
/// does not fit is an error naming the variables, never a full run.
pub fn shard_from_env() -> std::result::Result<Option<(u64, u64)>, String> {
    shard_from_vars(|k| std::env::var(k).ok())
}

/// [`shard_from_env`] over any variable lookup.
pub fn shard_from_vars(var: impl Fn(&str) -> Option<String>) -> std::result::Result<Option<(u64, u64)>, String> {
    let num = |k: &str| -> std::result::Result<Option<u64>, String> {
        match var(k) {
            None => Ok(None),
            Some(v) => v.trim().parse().map(Some).map_err(|_| format!("{k}={v} is not a non-negative integer")),
        }
    };
    if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
        let count = num("SLURM_ARRAY_TASK_COUNT")?
            .ok_or("SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not: give --shard K/N")?;
        let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        let step = num("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
        let fits = id >= min && (id - min) % step == 0 && (id - min) / step < count;
        if !fits {
            return Err(format!(
                "SLURM_ARRAY_TASK_ID={id} is not one of the array's {count} tasks MIN + i × STEP \
                 (SLURM_ARRAY_TASK_MIN={min}, SLURM_ARRAY_TASK_STEP={step}); for an array given as a \
                 list, pass --shard K/N"
            ));
        }
        return Ok(Some(((id - min) / step + 1, count)));
    }
    if let Some(i) = num("JOB_COMPLETION_INDEX")? {
        let n = num("JOB_COMPLETIONS")?.ok_or(
            "JOB_COMPLETION_INDEX is set but JOB_COMPLETIONS is not: set it to the Job's completions (see scripts/k8s/)",
        )?;
        if n == 0 || i >= n {
            return Err(format!("JOB_COMPLETION_INDEX={i} does not fit JOB_COMPLETIONS={n}"));
        }
        return Ok(Some((i + 1, n)));
    }
    Ok(None)
}

/// Set by [`request_stop`]: take no new work, keep what is solved.
static STOP: AtomicBool = AtomicBool::new(false);

/// Asks a running sweep to stop (async-signal-safe: one atomic store).
pub fn request_stop() {
    STOP.store(true, Ordering::SeqCst);
}

/// Whether a stop was requested.
pub fn stop_requested() -> bool {
    STOP.load(Ordering::SeqCst)
}

/// Exit code of a run stopped by a signal with its solved work kept
/// (EX_TEMPFAIL: resume with `--resume`).
pub const EXIT_INTERRUPTED: u8 = 75;

/// The scenario ids of shard `(k, n)`: whole groups `[⌊(k−1)G/n⌋, ⌊kG/n⌋)`.
pub fn shard_range(sweep: &Sweep, shard: Option<(u64, u64)>) -> std::ops::Range<u64> {
    plan_shard_range(sweep.groups(), sweep.group_len(), shard)
}

/// [`shard_range`] of a plan of `groups` groups of `group_len` scenarios.
pub(crate) fn plan_shard_range(groups: u64, group_len: u64, shard: Option<(u64, u64)>) -> std::ops::Range<u64> {
    let g = groups as u128;
    let (a, b) = match shard {
        None => (0, g),
        Some((k, n)) => ((k as u128 - 1) * g / n as u128, k as u128 * g / n as u128),
    };
    (a as u64) * group_len..(b as u64) * group_len
}

/// Parses `K/N`.
pub fn parse_shard(s: &str) -> std::result::Result<(u64, u64), String> {
    let (k, n) = s.split_once('/').ok_or_else(|| format!("`{s}`: expected K/N, e.g. 2/8"))?;
    let (k, n): (u64, u64) = (
        k.trim().parse().map_err(|_| format!("`{s}`: K is not a number"))?,
        n.trim().parse().map_err(|_| format!("`{s}`: N is not a number"))?,
    );
    if n == 0 || k == 0 || k > n {
        return Err(format!("`{s}`: need 1 <= K <= N"));
    }
    Ok((k, n))
}

/// The chunking of a plan.
#[derive(Debug, Clone, Copy)]
pub struct Chunking {
    /// Groups per chunk.
    pub groups_per_chunk: u64,
    /// Number of chunks.
    pub chunks: u64,
}

impl Chunking {
    /// Chunks of about `rows` scenarios, in whole groups.
    pub fn new(sweep: &Sweep, rows: u64) -> Self {
        let gpc = (rows / sweep.group_len()).max(1);
        Chunking { groups_per_chunk: gpc, chunks: sweep.groups().div_ceil(gpc) }
    }

    /// Scenarios per fresh part.
    pub fn rows_per_part(&self, sweep: &Sweep) -> u64 {
        self.groups_per_chunk * sweep.group_len()
    }
}

/// File name of the part holding scenario ids `r`.
fn part_name(r: &std::ops::Range<u64>) -> String {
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
fn pending_parts(mine: std::ops::Range<u64>, done: &[std::ops::Range<u64>], per: u64) -> Vec<std::ops::Range<u64>> {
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

/// Work units of a part: pieces of one group each, split at multiples of
/// [`UNIT_HEIGHTS`] heights.
fn units_of(sweep: &Sweep, r: &std::ops::Range<u64>) -> Vec<(u64, std::ops::Range<u64>)> {
    let gl = sweep.group_len();
    let mut out = Vec::new();
    let mut id = r.start;
    while id < r.end {
        let (g, j0) = (id / gl, id % gl);
        let j1 = ((j0 / UNIT_HEIGHTS + 1) * UNIT_HEIGHTS).min(gl).min(r.end - g * gl);
        out.push((g, j0..j1));
        id = g * gl + j1;
    }
    out
}

pub(crate) fn shard_dir(shard: Option<(u64, u64)>) -> String {
    match shard {
        Some((k, n)) => format!("shard={k}-of-{n}"),
        None => String::new(),
    }
}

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

/// Refuses to mix sweeps in one directory: explains what changed.
fn check_directory(sweep: &Sweep, opts: &RunOptions) -> Result<()> {
    let hash = sweep_hash(sweep);
    let mine = manifest_path(&opts.out, opts.shard);
    let Ok(entries) = std::fs::read_dir(&opts.out) else {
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
        if m["sweep_hash"].as_str() != Some(hash.as_str()) {
            let old: BTreeMap<String, String> = serde_json::from_value(m["sweep"].clone()).unwrap_or_default();
            let new = sweep.describe();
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
            for (k, v) in &new {
                match old.get(k) {
                    None => changes.push(format!("{k} added ({})", short(v))),
                    Some(o) if o != v => changes.push(format!("{k}: {} -> {}", short(o), short(v))),
                    _ => {}
                }
            }
            for k in old.keys().filter(|k| !new.contains_key(*k)) {
                changes.push(format!("{k} removed"));
            }
            return Err(InputError::new(
                &sweep.file,
                "",
                format!(
                    "{} holds results of a different sweep ({}); changed: {}. Use another --out directory",
                    opts.out.display(),
                    name,
                    if changes.is_empty() { "(layout only)".to_string() } else { changes.join("; ") }
                ),
            )
            .into());
        }
        // Shards of one count, or one unsharded run: never a mix, which would
        // hold some scenarios twice.
        let theirs_n = name
            .strip_prefix("manifest.shard=")
            .and_then(|r| r.strip_suffix(".json"))
            .and_then(|r| r.split_once("-of-"))
            .and_then(|(_, n)| n.parse::<u64>().ok());
        let mine_n = opts.shard.map(|(_, n)| n);
        if theirs_n != mine_n && !(opts.force && p == mine) {
            let say = |n: Option<u64>| n.map_or("an unsharded run".to_string(), |n| format!("{n} shards"));
            return Err(InputError::new(
                &sweep.file,
                "--shard",
                format!(
                    "{} holds results of this sweep as {} ({name}); this run would add {}: their union would \
                     repeat scenarios. Use the same shard count, or another --out",
                    opts.out.display(),
                    say(theirs_n),
                    say(mine_n)
                ),
            )
            .into());
        }
        // Another version may solve differently: its rows and ours would mix.
        let version = env!("CARGO_PKG_VERSION");
        if !opts.force && m["bumpsweep_version"].as_str().is_some_and(|v| v != version) {
            return Err(InputError::new(
                &sweep.file,
                "",
                format!(
                    "{} holds results written by bumpsweep {} ({name}); this is {version}: finish them with that \
                     version, or use another --out (or --force for this shard)",
                    opts.out.display(),
                    m["bumpsweep_version"].as_str().unwrap_or("?")
                ),
            )
            .into());
        }
        if p == mine && !opts.resume && !opts.force {
            return Err(InputError::new(
                &sweep.file,
                "",
                format!(
                    "{} already holds results of this sweep{}; use --resume to finish it or --force to discard them",
                    opts.out.display(),
                    opts.shard.map_or(String::new(), |(k, n)| format!(" (shard {k}/{n})"))
                ),
            )
            .into());
        }
    }
    Ok(())
}

/// Number of rows of a complete part file (None if unreadable).
fn part_rows(path: &Path) -> Option<u64> {
    let f = std::fs::File::open(path).ok()?;
    let r = parquet::file::serialized_reader::SerializedFileReader::new(f).ok()?;
    use parquet::file::reader::FileReader;
    Some(r.metadata().file_metadata().num_rows() as u64)
}

/// Heights per work unit: long height axes are split so that a few groups still keep every thread busy.
const UNIT_HEIGHTS: u64 = 256;

/// Solves the scenarios at height positions `js` of group `g`, reusing one
/// model and its diagonalisations across the heights.
fn solve_group(
    sweep: &Sweep,
    g: u64,
    js: std::ops::Range<u64>,
    histories: bool,
    no_reuse: bool,
) -> Vec<(Row, Option<(Model, crate::solver::History)>)> {
    let gl = sweep.group_len();
    let first = g * gl;
    let fail = |id: u64, msg: String| Row {
        id,
        hash: sweep.scenario_hash(id),
        status: msg,
        params: sweep.overrides(id).into_iter().map(|(_, v)| v.clone()).collect(),
        summary: None,
    };
    let sc0 = match sweep.scenario(first) {
        Ok(s) => s,
        Err(e) => return js.map(|j| (fail(first + j, e.message.clone()), None)).collect(),
    };
    let heights = sweep.heights();
    let mut model = match Model::build(&sc0) {
        Ok(m) => m,
        Err(e) => return js.map(|j| (fail(first + j, e.to_string()), None)).collect(),
    };
    let mut cache = SystemCache::default();
    let opts = ExactOptions { history: histories.then_some(sc0.solver.output_dt), ..Default::default() };
    js.map(|j| {
        let id = first + j;
        let mut sc = sc0.clone();
        if let Some(h) = heights.get(j as usize) {
            sc.bump.height = *h;
            model.height = *h;
        }
        let res = match sc.solver.method {
            Method::Exact => {
                if no_reuse {
                    cache = SystemCache::default();
                }
                solve_with(&model, sc.solver.t_end, &opts, &mut cache).map_err(Error::from)
            }
            Method::Rk4 => crate::run_scenario(&sc, &sweep.file, histories).map(|(_, r)| r),
        };
        match res {
            Ok(mut r) => {
                let mut s = Summary::new(&sc, &model, &r);
                s.scenario_id = id;
                for g in &mut s.girders {
                    g.scenario_id = id;
                }
                let hist = r.history.take().map(|h| (model.clone(), h));
                (
                    Row {
                        id,
                        hash: sweep.scenario_hash(id),
                        status: "ok".into(),
                        params: sweep.overrides(id).into_iter().map(|(_, v)| v.clone()).collect(),
                        summary: Some(s),
                    },
                    hist,
                )
            }
            Err(e) => (fail(id, e.to_string()), None),
        }
    })
    .collect()
}

/// Seconds per scenario (one thread) over a sample of about `max` scenarios
/// from the start of the plan, solved as `run` solves them; with the sample
/// size and the number that failed.
pub fn time_sample(sweep: &Sweep, max: u64) -> (f64, u64, u64) {
    let gl = sweep.group_len();
    let t = Instant::now();
    let mut n = 0;
    let mut failed = 0;
    let mut g = 0;
    while n < max && g < sweep.groups() {
        let take = gl.min(max - n).min(UNIT_HEIGHTS);
        for (row, _) in solve_group(sweep, g, 0..take, false, false) {
            failed += (row.status != "ok") as u64;
            n += 1;
        }
        g += 1;
    }
    (t.elapsed().as_secs_f64() / n.max(1) as f64, n, failed)
}

/// Key-value provenance written into every part and the manifest.
fn provenance(sweep: &Sweep, opts: &RunOptions, ch: &Chunking) -> Vec<(String, String)> {
    let sc = &sweep.base_scenario;
    vec![
        ("bumpsweep_version".into(), env!("CARGO_PKG_VERSION").into()),
        ("sweep_file".into(), sweep.file.clone()),
        ("sweep_hash".into(), sweep_hash(sweep)),
        ("sweep_file_fnv1a".into(), format!("{:016x}", sweep.file_hash)),
        ("plan_scenarios".into(), sweep.len().to_string()),
        ("plan_groups".into(), sweep.groups().to_string()),
        ("plan_chunks".into(), ch.chunks.to_string()),
        ("shard".into(), opts.shard.map_or("1/1".into(), |(k, n)| format!("{k}/{n}"))),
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

fn now() -> String {
    let s = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    // UTC, RFC 3339, without a date crate: civil-from-days (H. Hinnant's algorithm).
    let (days, rem) = ((s / 86400) as i64, s % 86400);
    let z = days + 719468;
    let era = z.div_euclid(146097);
    let doe = z - era * 146097;
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + if m <= 2 { 1 } else { 0 };
    format!("{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z", rem / 3600, rem % 3600 / 60, rem % 60)
}

fn write_manifest(
    path: &Path,
    sweep: &Sweep,
    opts: &RunOptions,
    ch: &Chunking,
    extra: serde_json::Value,
) -> Result<()> {
    let mut m = serde_json::Map::new();
    for (k, v) in provenance(sweep, opts, ch) {
        m.insert(k, serde_json::Value::String(v));
    }
    m.insert("groups_per_chunk".into(), ch.groups_per_chunk.into());
    m.insert("histories".into(), opts.histories.into());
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

/// Progress: an indicatif bar on a terminal, else one plain line every few seconds.
struct Progress {
    done: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
    handle: Option<std::thread::JoinHandle<()>>,
}

impl Progress {
    fn start(total: u64, quiet: bool) -> Self {
        let done = Arc::new(AtomicU64::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let handle = (!quiet).then(|| {
            let (done, stop) = (done.clone(), stop.clone());
            std::thread::spawn(move || {
                let t0 = Instant::now();
                if std::io::stderr().is_terminal() && std::env::var("TERM").map_or(true, |t| t != "dumb") {
                    let bar = indicatif::ProgressBar::new(total);
                    bar.set_style(
                        indicatif::ProgressStyle::with_template(
                            "{bar:40} {human_pos}/{human_len} scenarios  {rate}  ETA {eta}",
                        )
                        .expect("valid template")
                        .with_key(
                            "rate",
                            |st: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                                let _ = write!(w, "{:.0}/s", st.per_sec());
                            },
                        ),
                    );
                    while !stop.load(Ordering::Relaxed) {
                        bar.set_position(done.load(Ordering::Relaxed));
                        std::thread::sleep(Duration::from_millis(200));
                    }
                    bar.set_position(done.load(Ordering::Relaxed));
                    bar.finish_and_clear();
                } else {
                    let mut last = Instant::now();
                    while !stop.load(Ordering::Relaxed) {
                        std::thread::sleep(Duration::from_millis(100));
                        if last.elapsed() >= Duration::from_secs(5) {
                            last = Instant::now();
                            let d = done.load(Ordering::Relaxed);
                            let rate = d as f64 / t0.elapsed().as_secs_f64();
                            let eta = if rate > 0.0 { (total - d) as f64 / rate } else { f64::INFINITY };
                            eprintln!(
                                "progress: {d}/{total} scenarios ({:.1} %), {rate:.0}/s, ETA {}",
                                100.0 * d as f64 / total.max(1) as f64,
                                hms(eta)
                            );
                        }
                    }
                }
            })
        });
        Progress { done, stop, handle }
    }

    fn finish(mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// Seconds as h:mm:ss.
pub fn hms(s: f64) -> String {
    if !s.is_finite() {
        return "?".into();
    }
    let s = s.round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, s % 3600 / 60, s % 60)
}

/// One solved scenario: its summary row, and its history when asked for.
type Solved = (Row, Option<(Model, crate::solver::History)>);

/// Solved scenarios that may wait for the writer, as rows (about 1.6 kB
/// each): enough for the workers to go on while a part is written.
const BACKLOG_ROWS: u64 = 4096;

/// The part being filled, in scenario-id order: its columns and where they go.
struct OpenPart {
    /// First scenario id.
    start: u64,
    /// One past the last scenario id appended.
    end: u64,
    /// Scenarios the part holds when complete.
    capacity: usize,
    summary: summary::SummaryColumns,
    /// The members' rows (the space model), made on the first scenario that has some.
    girders: Option<summary::GirderColumns>,
    hists: Vec<(u64, (Model, crate::solver::History))>,
}

impl OpenPart {
    fn new(start: u64, capacity: usize, swept: &[(String, bool)]) -> Self {
        OpenPart {
            start,
            end: start,
            capacity,
            summary: summary::SummaryColumns::new(swept, capacity),
            girders: None,
            hists: Vec::new(),
        }
    }

    fn push(&mut self, row: Row, h: Option<(Model, crate::solver::History)>, space: bool) {
        self.summary.push(&row);
        if space {
            let members = row.summary.as_ref().map_or(0, |s| s.girders.len());
            self.girders.get_or_insert_with(|| summary::GirderColumns::new(self.capacity * members)).push(&row);
        }
        if let Some(h) = h {
            self.hists.push((row.id, h));
        }
    }
}

/// Tells the other workers to stop when a worker panics, so that the panic
/// reaches the caller without the rest of the sweep being solved first.
struct AbortOnPanic<'a>(&'a AtomicBool);

impl Drop for AbortOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.store(true, Ordering::Relaxed);
        }
    }
}

/// Runs (this shard of) the sweep into `opts.out`.
pub fn run(sweep: &Sweep, opts: &RunOptions) -> Result<RunReport> {
    let t0 = Instant::now();
    std::fs::create_dir_all(&opts.out).map_err(io(&opts.out))?;
    let _lock = lock_shard(&opts.out, opts.shard, &sweep.file)?;
    check_directory(sweep, opts)?;
    let ch =
        Chunking::new(sweep, opts.part_rows.unwrap_or(if opts.histories { PART_ROWS_HISTORIES } else { PART_ROWS }));
    let mpath = manifest_path(&opts.out, opts.shard);
    let sd = shard_dir(opts.shard);
    let sum_dir = opts.out.join("summary").join(&sd);
    let hist_dir = opts.out.join("histories").join(&sd);
    let gird_dir = opts.out.join("girders").join(&sd);
    // The space model writes every member's results beside the summary.
    let space = sweep.scenario(0).map(|s| s.is_space()).unwrap_or(false)
        || sweep.swept_columns().iter().any(|(k, _)| k == "deck.method");
    std::fs::create_dir_all(&sum_dir).map_err(io(&sum_dir))?;
    if space {
        std::fs::create_dir_all(&gird_dir).map_err(io(&gird_dir))?;
    }
    if opts.histories {
        std::fs::create_dir_all(&hist_dir).map_err(io(&hist_dir))?;
    }
    if opts.force {
        for dir in [&sum_dir, &hist_dir, &gird_dir] {
            if let Ok(rd) = std::fs::read_dir(dir) {
                for e in rd.flatten() {
                    if e.path().is_file() {
                        std::fs::remove_file(e.path()).map_err(io(&e.path()))?;
                    }
                }
            }
        }
    }
    // Leftover temporary files of a killed run are never read; remove them
    // (under the shard's lock, so they cannot be another writer's).
    for dir in [&sum_dir, &hist_dir, &gird_dir] {
        if let Ok(rd) = std::fs::read_dir(dir) {
            for e in rd.flatten() {
                let n = e.file_name().to_string_lossy().to_string();
                if n.starts_with('.') && n.ends_with(".tmp") {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
    let mine = shard_range(sweep, opts.shard);
    let mut done = Vec::new();
    if let Ok(rd) = std::fs::read_dir(&sum_dir) {
        for e in rd.flatten() {
            let n = e.file_name().to_string_lossy().to_string();
            if n.starts_with("part-") && n.ends_with(".parquet") {
                let Some(r) = parse_part_name(&n) else {
                    return Err(InputError::new(
                        &sweep.file,
                        "",
                        format!(
                            "{} holds {n}, a part of an earlier bumpsweep layout: finish that run with its version, \
                             or use --force (or another --out)",
                            sum_dir.display()
                        ),
                    )
                    .into());
                };
                let complete = part_rows(&e.path()) == Some(r.end - r.start);
                let hist_ok = !opts.histories || hist_dir.join(&n).exists();
                let gird_ok = !space || gird_dir.join(&n).exists();
                if complete && hist_ok && gird_ok {
                    done.push(r);
                }
            }
        }
    }
    let pending = pending_parts(mine.clone(), &done, ch.rows_per_part(sweep));
    let shard_scenarios = mine.end - mine.start;
    let todo: u64 = pending.iter().map(|r| r.end - r.start).sum();
    let mut report = RunReport { shard_scenarios, kept: shard_scenarios - todo, ..Default::default() };
    if pending.is_empty() {
        report.seconds = t0.elapsed().as_secs_f64();
        return Ok(report);
    }
    if stop_requested() {
        // Stopped during the set-up: no manifest, no part.
        report.interrupted = true;
        return Ok(report);
    }
    let started = now();
    write_manifest(&mpath, sweep, opts, &ch, serde_json::json!({ "started": started, "state": "running" }))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::Output { path: opts.out.clone(), message: e.to_string() })?;
    let progress = Progress::start(todo, opts.quiet);
    let swept = sweep.swept_columns();
    let kv: Vec<KeyValue> = provenance(sweep, opts, &ch).into_iter().map(|(k, v)| KeyValue::new(k, v)).collect();
    let schema = summary::schema(&swept);
    // Every pending part's units, in id order. The workers take them in that
    // order, and each solved unit's rows go at once into its part's Arrow
    // columns: a part in memory is its columns, never its rows.
    let units: Vec<(usize, u64, std::ops::Range<u64>)> = pending
        .iter()
        .enumerate()
        .flat_map(|(p, part)| units_of(sweep, part).into_iter().map(move |(g, js)| (p, g, js)))
        .collect();
    let gl = sweep.group_len();
    let backlog = ((BACKLOG_ROWS / UNIT_HEIGHTS.min(gl).max(1)) as usize).max(2 * pool.current_num_threads());
    let (tx, rx) = std::sync::mpsc::sync_channel::<(usize, Vec<Solved>)>(backlog);
    let next = AtomicUsize::new(0);
    let abort = AtomicBool::new(false);
    let write_part = |part: OpenPart, report: &mut RunReport| -> Result<()> {
        let range = part.start..part.end;
        let name = part_name(&range);
        if opts.histories {
            crate::io::history::write_long(&hist_dir.join(&name), &part.hists, &kv)?;
        }
        // Written before the summary part: a summary part on disk means its members are too.
        if space {
            let gb = part
                .girders
                .unwrap_or_else(|| summary::GirderColumns::new(0))
                .finish()
                .map_err(|e| Error::Output { path: gird_dir.clone(), message: e.to_string() })?;
            summary::write_atomic(
                &gird_dir.join(&name),
                &gb,
                summary::properties(&summary::girders_schema(), PART_ROWS as usize, kv.clone()),
            )?;
        }
        let mut columns = part.summary;
        let batch = columns.finish().map_err(|e| Error::Output { path: sum_dir.clone(), message: e.to_string() })?;
        summary::write_atomic(
            &sum_dir.join(&name),
            &batch,
            summary::properties(&schema, PART_ROWS as usize, kv.clone()),
        )?;
        report.solved += range.end - range.start;
        report.parts_written += 1;
        Ok(())
    };
    let mut taken_in_order = 0;
    let written = std::thread::scope(|s| {
        let (units, next, abort, done) = (&units, &next, &abort, &progress.done);
        s.spawn(move || {
            pool.broadcast(|_| {
                let _guard = AbortOnPanic(abort);
                let tx = tx.clone();
                // A unit not taken when a stop arrives is left for --resume;
                // every unit taken is solved and sent, so the solved units are
                // always the first ones, with no gap.
                while !stop_requested() && !abort.load(Ordering::Relaxed) {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some((_, g, js)) = units.get(i) else { break };
                    let r = solve_group(sweep, *g, js.clone(), opts.histories, opts.no_reuse);
                    done.fetch_add(r.len() as u64, Ordering::Relaxed);
                    if tx.send((i, r)).is_err() {
                        break;
                    }
                }
            });
        });
        // Solved units in id order into their parts; a part is written once
        // its last unit is in, and at a stop the part in progress is written
        // with the units solved so far (a complete part of its own).
        let res = (|| -> Result<()> {
            let rx = rx;
            let mut waiting = BTreeMap::new();
            let mut open: Option<OpenPart> = None;
            for (i, rows) in rx.iter() {
                waiting.insert(i, rows);
                while let Some(rows) = waiting.remove(&taken_in_order) {
                    let (p, g, js) = &units[taken_in_order];
                    let part = open.get_or_insert_with(|| {
                        OpenPart::new(g * gl + js.start, (pending[*p].end - g * gl - js.start) as usize, &swept)
                    });
                    for (row, h) in rows {
                        if row.status != "ok" {
                            report.failures.add(&row.status);
                        }
                        part.push(row, h, space);
                    }
                    part.end = g * gl + js.end;
                    taken_in_order += 1;
                    if units.get(taken_in_order).is_none_or(|u| u.0 != *p) {
                        write_part(open.take().expect("a part is open"), &mut report)?;
                    }
                }
            }
            if let Some(part) = open.take() {
                write_part(part, &mut report)?;
            }
            Ok(())
        })();
        // On an error the workers stop after their unit (the receiver is gone too).
        if res.is_err() {
            abort.store(true, Ordering::Relaxed);
        }
        res
    });
    written?;
    if taken_in_order < units.len() {
        report.interrupted = true;
    }
    progress.finish();
    report.seconds = t0.elapsed().as_secs_f64();
    let failures: u64 = report.failures.total();
    let state = if report.interrupted { "interrupted" } else { "complete" };
    let mut extra = serde_json::json!({ "started": started, "state": state, "solved_this_run": report.solved, "failed_this_run": failures, "seconds_this_run": report.seconds });
    if !report.interrupted {
        extra["finished"] = now().into();
    }
    write_manifest(&mpath, sweep, opts, &ch, extra)?;
    Ok(report)
}

/// An exclusive OS lock (flock) on `DIR/.lock[.shard=K-of-N]`, held while
/// the returned file lives: a second writer of the same shard is refused,
/// and a crashed holder's lock dies with it, so `--resume` is never blocked.
fn lock_shard(out: &Path, shard: Option<(u64, u64)>, file: &str) -> Result<std::fs::File> {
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

/// Takes an exclusive, non-blocking OS lock (flock) on the lock file `path`
/// and writes this process's id into it; held while the returned file
/// lives, and released by the OS when a holder dies. When another process
/// holds it, `refused(" (pid N)")` is the error (the holder's pid as it
/// wrote it, or "" when unknown).
pub(crate) fn lock_writer(path: &Path, refused: impl FnOnce(String) -> InputError) -> Result<std::fs::File> {
    let mut f =
        std::fs::OpenOptions::new().create(true).truncate(false).read(true).write(true).open(path).map_err(io(path))?;
    #[cfg(unix)]
    {
        use std::io::{Read, Seek, Write};
        use std::os::unix::io::AsRawFd;
        // SAFETY: flock on a descriptor this function owns; no memory is shared.
        let rc = unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
        if rc != 0 {
            let mut holder = String::new();
            let _ = f.read_to_string(&mut holder);
            let pid = if holder.trim().is_empty() { String::new() } else { format!(" (pid {})", holder.trim()) };
            return Err(refused(pid).into());
        }
        let _ = f.set_len(0);
        let _ = f.rewind();
        let _ = write!(f, "{}", std::process::id());
    }
    Ok(f)
}

/// The lock file of a shard: `DIR/.lock.shard=K-of-N`, or `DIR/.lock` unsharded.
pub(crate) fn lock_path(out: &Path, shard: Option<(u64, u64)>) -> PathBuf {
    match shard {
        Some((k, n)) => out.join(format!(".lock.shard={k}-of-{n}")),
        None => out.join(".lock"),
    }
}
