//! The sweep runner: a rayon pool over configurations, each part written
//! through the run's sinks as soon as it is complete, stop on a signal.
//!
//! Fresh parts are cut at multiples of about 32k scenarios in whole groups
//! (64 with histories); the run directory, its parts and its resume are
//! described in `sweep::layout`, shards in [`super::shard`]. One process
//! writes a shard at a time (an OS lock on `DIR/.lock.shard=K-of-N`).
//! On SIGTERM/SIGINT ([`request_stop`]) the runner takes no new work,
//! writes what it solved as complete parts, marks the manifest
//! `interrupted` and returns: `--resume` finishes the job.
//!
//! The workers take the work units in id order, and the main thread puts
//! each solved unit's rows straight into its part's Arrow columns, so a
//! part in memory is its columns (~450 bytes a scenario), never its rows
//! (docs/dev/perf-log.md, "Memory of `run`").

use super::layout;
use super::progress::Progress;
use super::Sweep;
use crate::error::{Error, Result};
use crate::io::sink::{GirderSink, HistorySink, PartSink, SummarySink};
use crate::io::summary::Row;
use crate::model::Model;
use crate::solver::Prepared;
use crate::summary::Summary;
use parquet::file::metadata::KeyValue;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

pub use super::failures::Failures;
pub use super::layout::sweep_hash;
pub use super::progress::hms;
pub use super::shard::{parse_shard, shard_from_env, shard_from_vars, shard_range, Chunking};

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

/// Set by [`request_stop`]: take no new work, keep what is solved.
static STOP: AtomicBool = AtomicBool::new(false);

/// Asks a running sweep to stop (async-signal-safe: one atomic store).
pub fn request_stop() {
    STOP.store(true, Ordering::SeqCst);
}

/// The flag [`request_stop`] sets, for a signal handler to set instead
/// (`signal_hook::flag::register`).
pub fn stop_flag() -> &'static AtomicBool {
    &STOP
}

/// Whether a stop was requested.
pub fn stop_requested() -> bool {
    STOP.load(Ordering::SeqCst)
}

/// Exit code of a run stopped by a signal with its solved work kept
/// (EX_TEMPFAIL: resume with `--resume`).
pub const EXIT_INTERRUPTED: u8 = 75;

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
    let sc0 = match sweep.first_scenario(g) {
        Ok(s) => s,
        Err(e) => return js.map(|j| (fail(first + j, e.message.clone()), None)).collect(),
    };
    let heights = sweep.heights();
    let mut prepared = match Prepared::new(&sc0, &sweep.file) {
        Ok(p) => p,
        Err(e) => return js.map(|j| (fail(first + j, e.to_string()), None)).collect(),
    };
    js.map(|j| {
        let id = first + j;
        let mut sc = sc0.clone();
        if let Some(h) = heights.get(j as usize) {
            sc.bump.height = *h;
        }
        if no_reuse {
            prepared.forget();
        }
        let res = prepared.solve(sc.bump.height, histories);
        let model = prepared.model();
        match res {
            Ok(mut r) => {
                let mut s = Summary::new(&sc, model, &r);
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
/// from the start of the plan, solved as `run` solves them, ending early once
/// `budget` is spent (a sampled space-model sweep's groups are one fresh
/// deck each, ~0.1 s: 64 of them kept `plan` silent for many seconds); with
/// the sample size and the number that failed.
pub fn time_sample(sweep: &Sweep, max: u64, budget: Duration) -> (f64, u64, u64) {
    let gl = sweep.group_len();
    let t = Instant::now();
    let mut n = 0;
    let mut failed = 0;
    let mut g = 0;
    while n < max && g < sweep.groups() && (n == 0 || t.elapsed() < budget) {
        let take = gl.min(max - n).min(UNIT_HEIGHTS);
        for (row, _) in solve_group(sweep, g, 0..take, false, false) {
            failed += (row.status != "ok") as u64;
            n += 1;
        }
        g += 1;
    }
    (t.elapsed().as_secs_f64() / n.max(1) as f64, n, failed)
}

/// One solved scenario: its summary row, and its history when asked for.
type Solved = (Row, Option<(Model, crate::solver::History)>);

/// Solved scenarios that may wait for the writer, as rows (about 1.6 kB
/// each): enough for the workers to go on while a part is written.
const BACKLOG_ROWS: u64 = 4096;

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

/// The sinks of a run of `sweep`, in the order they write a part: the
/// histories (with `--histories`), the members' table (the space model
/// writes every member's results beside the summary), then the summary
/// last, so that a summary part on disk means the others are there too.
fn sinks(sweep: &Sweep, opts: &RunOptions, kv: &[KeyValue]) -> Vec<Box<dyn PartSink>> {
    let dir = |name: &str| layout::part_dir(&opts.out, name, opts.shard);
    let space = sweep.scenario(0).map(|s| s.is_space()).unwrap_or(false)
        || sweep.swept_columns().iter().any(|(k, _)| k == "deck.method");
    let mut sinks: Vec<Box<dyn PartSink>> = Vec::new();
    if opts.histories {
        sinks.push(Box::new(HistorySink::new(dir("histories"), kv.to_vec())));
    }
    if space {
        sinks.push(Box::new(GirderSink::new(dir("girders"), PART_ROWS as usize, kv.to_vec())));
    }
    sinks.push(Box::new(SummarySink::new(dir("summary"), sweep.swept_columns(), PART_ROWS as usize, kv.to_vec())));
    sinks
}

/// Runs (this shard of) the sweep into `opts.out`.
pub fn run(sweep: &Sweep, opts: &RunOptions) -> Result<RunReport> {
    let t0 = Instant::now();
    std::fs::create_dir_all(&opts.out).map_err(|source| Error::Io { path: opts.out.clone(), source })?;
    let _lock = layout::lock_shard(&opts.out, opts.shard, &sweep.file)?;
    layout::check_directory(&layout::Intent {
        out: &opts.out,
        shard: opts.shard,
        resume: opts.resume,
        force: opts.force,
        file: &sweep.file,
        hash: &sweep_hash(sweep),
        describe: &sweep.describe(),
    })?;
    let ch =
        Chunking::new(sweep, opts.part_rows.unwrap_or(if opts.histories { PART_ROWS_HISTORIES } else { PART_ROWS }));
    let kv: Vec<KeyValue> =
        layout::provenance(sweep, opts.shard, &ch).into_iter().map(|(k, v)| KeyValue::new(k, v)).collect();
    let mut sinks = sinks(sweep, opts, &kv);
    layout::prepare_dirs(&opts.out, opts.shard, opts.force, &sinks)?;
    let mine = shard_range(sweep, opts.shard);
    let done = layout::done_parts(&opts.out, opts.shard, &sweep.file, &sinks)?;
    let pending = layout::pending_parts(mine.clone(), &done, ch.rows_per_part(sweep));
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
    let mpath = layout::manifest_path(&opts.out, opts.shard);
    let started = layout::now();
    let running = serde_json::json!({ "started": started, "state": "running" });
    layout::write_manifest(&mpath, sweep, opts.shard, opts.histories, &ch, running)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::Output { path: opts.out.clone(), message: e.to_string() })?;
    let progress = Progress::start(todo, opts.quiet);
    solve_parts(sweep, opts, &pool, &pending, &mut sinks, &progress.done, &mut report)?;
    progress.finish();
    report.seconds = t0.elapsed().as_secs_f64();
    let failures: u64 = report.failures.total();
    let state = if report.interrupted { "interrupted" } else { "complete" };
    let mut extra = serde_json::json!({ "started": started, "state": state, "solved_this_run": report.solved, "failed_this_run": failures, "seconds_this_run": report.seconds });
    if !report.interrupted {
        extra["finished"] = layout::now().into();
    }
    layout::write_manifest(&mpath, sweep, opts.shard, opts.histories, &ch, extra)?;
    Ok(report)
}

/// A work unit: its part (index into the pending parts), its group and
/// its height positions in the group.
type Unit = (usize, u64, std::ops::Range<u64>);

/// Solves the `pending` parts on `pool` and writes each through `sinks` as
/// it completes, counting the solved scenarios in `done`; at a stop, the
/// units solved so far are written and `report.interrupted` is set.
fn solve_parts(
    sweep: &Sweep,
    opts: &RunOptions,
    pool: &rayon::ThreadPool,
    pending: &[std::ops::Range<u64>],
    sinks: &mut [Box<dyn PartSink>],
    done: &AtomicU64,
    report: &mut RunReport,
) -> Result<()> {
    // Every pending part's units, in id order. The workers take them in that
    // order, and each solved unit's rows go at once into its part's Arrow
    // columns: a part in memory is its columns, never its rows.
    let units: Vec<Unit> = pending
        .iter()
        .enumerate()
        .flat_map(|(p, part)| units_of(sweep, part).into_iter().map(move |(g, js)| (p, g, js)))
        .collect();
    let gl = sweep.group_len();
    let threads = pool.current_num_threads();
    // Small units (a sampled sweep's one-height groups, ~0.3 ms each) are
    // taken and sent in runs of `chunk`: one message, and one wake-up of
    // the writer, per unit was ~5 % of a fresh run (futex wake-ups, perf).
    // At most 64 rows a run, and enough runs for every thread.
    let unit_rows = UNIT_HEIGHTS.min(gl).max(1) as usize;
    let chunk = (64 / unit_rows).clamp(1, 32).min((units.len() / (8 * threads.max(1))).max(1));
    let backlog = (BACKLOG_ROWS as usize / (unit_rows * chunk)).max(2 * threads);
    let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<(usize, Vec<Solved>)>>(backlog);
    let next = AtomicUsize::new(0);
    let abort = AtomicBool::new(false);
    let taken_in_order = std::thread::scope(|s| {
        let (units, next, abort) = (&units, &next, &abort);
        s.spawn(move || {
            pool.broadcast(|_| {
                let _guard = AbortOnPanic(abort);
                let tx = tx.clone();
                // A unit not taken when a stop arrives is left for --resume;
                // every unit taken (a whole run of them) is solved and sent,
                // so the solved units are always the first ones, with no gap.
                while !stop_requested() && !abort.load(Ordering::Relaxed) {
                    let Some((i0, take)) = take_run(next, units.len(), chunk, threads) else {
                        break;
                    };
                    let run: Vec<(usize, Vec<Solved>)> = (i0..i0 + take)
                        .map(|i| {
                            let (_, g, js) = &units[i];
                            let r = solve_group(sweep, *g, js.clone(), opts.histories, opts.no_reuse);
                            done.fetch_add(r.len() as u64, Ordering::Relaxed);
                            (i, r)
                        })
                        .collect();
                    if tx.send(run).is_err() {
                        break;
                    }
                }
            });
        });
        let res = write_in_order(rx, units, pending, gl, sinks, report);
        // On an error the workers stop after their unit (the receiver is gone too).
        if res.is_err() {
            abort.store(true, Ordering::Relaxed);
        }
        res
    })?;
    if taken_in_order < units.len() {
        report.interrupted = true;
    }
    Ok(())
}

/// The next run of units for a worker: its first index and length, at
/// most `chunk` units and, toward the end, a quarter of what is left per
/// thread (guided self-scheduling), so that the workers finish together:
/// a last run of 32 fresh samples (~6 ms) left the other thread idle for
/// up to that long. None when every unit is taken.
fn take_run(next: &AtomicUsize, len: usize, chunk: usize, threads: usize) -> Option<(usize, usize)> {
    let mut i0 = next.load(Ordering::Relaxed);
    loop {
        if i0 >= len {
            return None;
        }
        let take = ((len - i0) / (4 * threads.max(1))).clamp(1, chunk);
        match next.compare_exchange_weak(i0, i0 + take, Ordering::Relaxed, Ordering::Relaxed) {
            Ok(_) => return Some((i0, take)),
            Err(now) => i0 = now,
        }
    }
}

/// Takes the solved units from `rx` in id order into their parts, through
/// `sinks`; a part is written once its last unit is in, and at a stop the
/// part in progress is written with the units solved so far (a complete
/// part of its own). Returns how many units went into parts.
fn write_in_order(
    rx: std::sync::mpsc::Receiver<Vec<(usize, Vec<Solved>)>>,
    units: &[Unit],
    pending: &[std::ops::Range<u64>],
    gl: u64,
    sinks: &mut [Box<dyn PartSink>],
    report: &mut RunReport,
) -> Result<usize> {
    let mut taken_in_order = 0;
    let mut waiting = BTreeMap::new();
    // The ids of the part being filled.
    let mut open: Option<std::ops::Range<u64>> = None;
    for (i, rows) in rx.iter().flatten() {
        waiting.insert(i, rows);
        while let Some(rows) = waiting.remove(&taken_in_order) {
            let (p, g, js) = &units[taken_in_order];
            let part = open.get_or_insert_with(|| {
                let start = g * gl + js.start;
                for s in sinks.iter_mut() {
                    s.open((pending[*p].end - start) as usize);
                }
                start..start
            });
            for (row, mut h) in rows {
                if row.status != "ok" {
                    report.failures.add(&row.status);
                }
                for s in sinks.iter_mut() {
                    s.push(&row, &mut h);
                }
            }
            part.end = g * gl + js.end;
            taken_in_order += 1;
            if units.get(taken_in_order).is_none_or(|u| u.0 != *p) {
                write_part(open.take().expect("a part is open"), sinks, report)?;
            }
        }
    }
    if let Some(part) = open.take() {
        write_part(part, sinks, report)?;
    }
    Ok(taken_in_order)
}

/// Writes the part of scenario ids `range` through every sink, in order.
fn write_part(range: std::ops::Range<u64>, sinks: &mut [Box<dyn PartSink>], report: &mut RunReport) -> Result<()> {
    let name = layout::part_name(&range);
    for s in sinks.iter_mut() {
        s.write(&name)?;
    }
    report.solved += range.end - range.start;
    report.parts_written += 1;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs taken one after another cover every unit once, in order, each
    /// of 1..=chunk units, and shrink to single units at the end.
    #[test]
    fn runs_cover_the_units_in_order_and_shrink_at_the_end() {
        for (len, chunk, threads) in [(5000, 32, 2), (7, 32, 2), (1, 1, 1), (1000, 5, 8), (0, 4, 2)] {
            let next = AtomicUsize::new(0);
            let mut runs = Vec::new();
            while let Some(r) = take_run(&next, len, chunk, threads) {
                runs.push(r);
            }
            let mut at = 0;
            for &(i0, take) in &runs {
                assert_eq!(i0, at, "contiguous ({len}, {chunk}, {threads})");
                assert!((1..=chunk).contains(&take), "{take} units in a run of at most {chunk}");
                at += take;
            }
            assert_eq!(at, len, "every unit taken once");
            if len > 0 {
                assert_eq!(runs.last().map(|r| r.1), Some(1), "the last run is one unit");
            }
            if len >= 8 * threads * chunk {
                assert_eq!(runs[0].1, chunk, "full runs while much is left");
            }
        }
    }
}
