//! The sweep runner: plan chunks, a rayon pool over configurations, Parquet
//! parts written atomically, shards, resume, progress, failure report.
//!
//! The plan is cut into chunks of whole groups (about 64k scenarios, or 64
//! with histories); chunk `c` becomes `summary/[shard=K-of-N/]part-c.parquet`.
//! A part exists only once complete (temporary name, fsync, rename), so after
//! a crash `--resume` keeps every part on disk and redoes the rest: nothing is
//! lost or duplicated. Shard K of N owns the chunks with `c mod N = K - 1`.

use super::Sweep;
use crate::error::{Error, InputError, Result};
use crate::io::summary::{self, Row};
use crate::model::Model;
use crate::scenario::Method;
use crate::solver::exact::{solve_with, ExactOptions, SystemCache};
use crate::summary::Summary;
use parquet::file::metadata::KeyValue;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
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
    /// Failures by message.
    pub failures: BTreeMap<String, u64>,
    /// Wall time, s.
    pub seconds: f64,
    /// Parts written now.
    pub parts_written: usize,
}

/// The shard from `--shard K/N`, or SLURM's array variables (0-based task id).
pub fn shard_from_env() -> Option<(u64, u64)> {
    let id: u64 = std::env::var("SLURM_ARRAY_TASK_ID").ok()?.parse().ok()?;
    let n: u64 = std::env::var("SLURM_ARRAY_TASK_COUNT").ok()?.parse().ok()?;
    (n >= 1 && id < n).then_some((id + 1, n))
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

    /// Group range of chunk `c`.
    pub fn groups(&self, sweep: &Sweep, c: u64) -> std::ops::Range<u64> {
        let a = c * self.groups_per_chunk;
        a..((c + 1) * self.groups_per_chunk).min(sweep.groups())
    }
}

fn shard_dir(shard: Option<(u64, u64)>) -> String {
    match shard {
        Some((k, n)) => format!("shard={k}-of-{n}"),
        None => String::new(),
    }
}

fn manifest_path(out: &Path, shard: Option<(u64, u64)>) -> PathBuf {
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
            let mut changes = Vec::new();
            for (k, v) in &new {
                match old.get(k) {
                    None => changes.push(format!("{k} added ({v})")),
                    Some(o) if o != v => changes.push(format!("{k}: {o} -> {v}")),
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
    let mut model = Model::new(&sc0);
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
    m.insert("sweep".into(), serde_json::to_value(sweep.describe()).expect("map serialises"));
    if let serde_json::Value::Object(e) = extra {
        m.extend(e);
    }
    let text = serde_json::to_string_pretty(&serde_json::Value::Object(m)).expect("manifest serialises");
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text).map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io(path))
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

/// Runs (this shard of) the sweep into `opts.out`.
pub fn run(sweep: &Sweep, opts: &RunOptions) -> Result<RunReport> {
    let t0 = Instant::now();
    check_directory(sweep, opts)?;
    let ch =
        Chunking::new(sweep, opts.part_rows.unwrap_or(if opts.histories { PART_ROWS_HISTORIES } else { PART_ROWS }));
    let mpath = manifest_path(&opts.out, opts.shard);
    if let (true, Ok(text)) = (opts.resume, std::fs::read_to_string(&mpath)) {
        let m: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
        if let Some(g) = m["groups_per_chunk"].as_u64() {
            if g != ch.groups_per_chunk {
                return Err(InputError::new(
                    &sweep.file,
                    "--part-rows",
                    format!(
                        "{} was written in parts of {g} groups, this run would use {}: resume with the same part size",
                        opts.out.display(),
                        ch.groups_per_chunk
                    ),
                )
                .into());
            }
        }
    }
    let sd = shard_dir(opts.shard);
    let sum_dir = opts.out.join("summary").join(&sd);
    let hist_dir = opts.out.join("histories").join(&sd);
    std::fs::create_dir_all(&sum_dir).map_err(io(&sum_dir))?;
    if opts.histories {
        std::fs::create_dir_all(&hist_dir).map_err(io(&hist_dir))?;
    }
    let mine: Vec<u64> = (0..ch.chunks).filter(|c| opts.shard.is_none_or(|(k, n)| c % n == k - 1)).collect();
    let part_name = |c: u64| format!("part-{c:06}.parquet");
    let rows_of = |c: u64| ch.groups(sweep, c).count() as u64 * sweep.group_len();
    if opts.force {
        for dir in [&sum_dir, &hist_dir] {
            if let Ok(rd) = std::fs::read_dir(dir) {
                for e in rd.flatten() {
                    if e.path().is_file() {
                        std::fs::remove_file(e.path()).map_err(io(&e.path()))?;
                    }
                }
            }
        }
    }
    // Leftover temporary files of a killed run are never read; remove them.
    for dir in [&sum_dir, &hist_dir] {
        if let Ok(rd) = std::fs::read_dir(dir) {
            for e in rd.flatten() {
                let n = e.file_name().to_string_lossy().to_string();
                if n.starts_with('.') && n.ends_with(".tmp") {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
    let pending: Vec<u64> = mine
        .iter()
        .copied()
        .filter(|&c| {
            let done = part_rows(&sum_dir.join(part_name(c))) == Some(rows_of(c));
            let hist_ok = !opts.histories || hist_dir.join(part_name(c)).exists();
            !(done && hist_ok)
        })
        .collect();
    let shard_scenarios: u64 = mine.iter().map(|&c| rows_of(c)).sum();
    let kept: u64 = shard_scenarios - pending.iter().map(|&c| rows_of(c)).sum::<u64>();
    let mut report = RunReport { shard_scenarios, kept, ..Default::default() };
    if pending.is_empty() {
        report.seconds = t0.elapsed().as_secs_f64();
        return Ok(report);
    }
    let started = now();
    write_manifest(&mpath, sweep, opts, &ch, serde_json::json!({ "started": started, "state": "running" }))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::Output { path: opts.out.clone(), message: e.to_string() })?;
    let total: u64 = pending.iter().map(|&c| rows_of(c)).sum();
    let progress = Progress::start(total, opts.quiet);
    let swept = sweep.swept_columns();
    let kv: Vec<KeyValue> = provenance(sweep, opts, &ch).into_iter().map(|(k, v)| KeyValue::new(k, v)).collect();
    let schema = summary::schema(&swept);
    for &c in &pending {
        let gl = sweep.group_len();
        let units: Vec<(u64, std::ops::Range<u64>)> = ch
            .groups(sweep, c)
            .flat_map(|g| {
                (0..gl.div_ceil(UNIT_HEIGHTS)).map(move |u| (g, u * UNIT_HEIGHTS..((u + 1) * UNIT_HEIGHTS).min(gl)))
            })
            .collect();
        let done = progress.done.clone();
        let results: Vec<Vec<_>> = pool.install(|| {
            units
                .par_iter()
                .map(|(g, js)| {
                    let r = solve_group(sweep, *g, js.clone(), opts.histories, opts.no_reuse);
                    done.fetch_add(r.len() as u64, Ordering::Relaxed);
                    r
                })
                .collect()
        });
        let mut rows = Vec::with_capacity(rows_of(c) as usize);
        let mut hists = Vec::new();
        for (row, h) in results.into_iter().flatten() {
            if row.status != "ok" {
                *report.failures.entry(row.status.clone()).or_insert(0) += 1;
            }
            if let Some(h) = h {
                hists.push((row.id, h));
            }
            rows.push(row);
        }
        let batch = summary::batch(&swept, &rows)
            .map_err(|e| Error::Output { path: sum_dir.clone(), message: e.to_string() })?;
        if opts.histories {
            write_histories(&hist_dir.join(part_name(c)), &hists, &kv)?;
        }
        summary::write_atomic(
            &sum_dir.join(part_name(c)),
            &batch,
            summary::properties(&schema, PART_ROWS as usize, kv.clone()),
        )?;
        report.solved += rows.len() as u64;
        report.parts_written += 1;
    }
    progress.finish();
    report.seconds = t0.elapsed().as_secs_f64();
    let failures: u64 = report.failures.values().sum();
    write_manifest(
        &mpath,
        sweep,
        opts,
        &ch,
        serde_json::json!({ "started": started, "finished": now(), "state": "complete", "solved_this_run": report.solved, "failed_this_run": failures, "seconds_this_run": report.seconds }),
    )?;
    Ok(report)
}

/// Long-format histories of one part: scenario_id, t_s, stage, section outputs, tire forces.
fn write_histories(path: &Path, hists: &[(u64, (Model, crate::solver::History))], kv: &[KeyValue]) -> Result<()> {
    use arrow_array::{ArrayRef, Float64Array, RecordBatch, UInt64Array, UInt8Array};
    use arrow_schema::{DataType, Field, Schema};
    let k_ax = hists.first().map_or(0, |(_, (m, _))| m.n_axles);
    let mut id = Vec::new();
    let mut t = Vec::new();
    let mut stage = Vec::new();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); 3 + k_ax];
    for (sid, (_, h)) in hists {
        id.extend(std::iter::repeat_n(*sid, h.t.len()));
        t.extend_from_slice(&h.t);
        stage.extend_from_slice(&h.stage);
        cols[0].extend_from_slice(&h.deflection);
        cols[1].extend_from_slice(&h.moment);
        cols[2].extend_from_slice(&h.accel);
        for k in 0..k_ax {
            cols[3 + k].extend_from_slice(&h.tire[k]);
        }
    }
    let mut fields = vec![
        Field::new("scenario_id", DataType::UInt64, false),
        Field::new("t_s", DataType::Float64, false),
        Field::new("stage", DataType::UInt8, false),
    ];
    let mut names: Vec<String> = vec!["deflection_m".into(), "moment_Nm".into(), "accel_m_s2".into()];
    names.extend((0..k_ax).map(|k| format!("tire_force_{}_N", k + 1)));
    for n in &names {
        fields.push(Field::new(n, DataType::Float64, false));
    }
    let schema = Arc::new(Schema::new(fields));
    let mut arrays: Vec<ArrayRef> =
        vec![Arc::new(UInt64Array::from(id)), Arc::new(Float64Array::from(t)), Arc::new(UInt8Array::from(stage))];
    for c in cols {
        arrays.push(Arc::new(Float64Array::from(c)));
    }
    let batch = RecordBatch::try_new(schema.clone(), arrays)
        .map_err(|e| Error::Output { path: path.to_path_buf(), message: e.to_string() })?;
    // Row groups of about 8 scenarios: statistics on scenario_id let a reader skip the rest.
    let per = hists.first().map_or(1, |(_, (_, h))| h.t.len()).max(1);
    summary::write_atomic(path, &batch, summary::properties(&schema, 8 * per, kv.to_vec()))
}
