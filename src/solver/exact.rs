//! The `exact` integrator: each contact configuration solved in closed form
//! ([`super::lti`]), switching events located as roots of the closed-form
//! expressions, and peaks found by branch and bound on them.
//!
//! Rigour comes from one bound. On `[a, b]` a function whose second
//! derivative is bounded by `B2` lies within `(b-a)² B2 / 8` of its chord,
//! and `B2 ≤ Σ |w_j| |λ_j|² e^{Re λ_j a} + 2|p2|`. So a grid interval can be
//! discarded (no event inside, no value above the best so far) or bisected
//! until it is resolved; no root or peak is missed however coarse the grid.
//! The same envelope `Σ |w_j| e^{Re λ_j τ}` proves, once it has decayed far
//! enough, that no later event or peak can change the summary: the solve then
//! stops early, with the answer unchanged.
//!
//! The order of the work is for speed only: every segment is scanned first
//! (events, grid values, candidate intervals), and the candidates of all of
//! them are then resolved together, most promising first (`Run::resolve`),
//! so that a local peak a later segment beats costs no bisection.

use super::bridge_mode::BridgeMode;
use super::contact::{Contact, EventFn, EventKind};
use super::driver::{drive, OnArc, Propagator, SegEnd, IMMEDIATE_BAND};
use super::lti::{Halving, ModalSystem, Segment, Slack, QUADRATIC_MAX};
use super::{coupled_first, tracks, Extrema, Extremum, History, Response, Track};
use crate::error::SolveError;
use crate::linalg::modulus;
use crate::model::ContactSet;
use crate::model::{Model, Probe};
use faer::c64;
use std::cell::Cell;

/// Options of the exact integrator.
#[derive(Debug, Clone)]
pub struct ExactOptions {
    /// Scan grid, s (default: 1/20 of the girder's first period, within
    /// 0.5–10 ms): it affects the speed only, never the answer.
    pub grid: Option<f64>,
    /// Stop once the decaying response provably cannot change the summary.
    pub early_stop: bool,
    /// Sample a history at this interval, s.
    pub history: Option<f64>,
    /// Most segments whose candidate peaks are resolved together (at least
    /// 1, which resolves each segment before the next is entered): it bounds
    /// the closed forms kept, and affects the speed only, never the answer.
    pub batch: usize,
}

impl Default for ExactOptions {
    fn default() -> Self {
        ExactOptions { grid: None, early_stop: true, history: None, batch: MAX_PENDING }
    }
}

pub use super::driver::MAX_SWITCHES;

/// Deepest bisection of a branch-and-bound interval (Δ / 2^60 is far below any time resolution).
const POOL_DEPTH: usize = 60;

/// Scan steps between checks for channels that can no longer reach their
/// best (or zero) and the early stop.
const DROP_CHECK: usize = 16;

/// Scan steps between refreshes of the channels' step slack (a multiple of
/// [`DROP_CHECK`]: the slack is refreshed at a check). A staler slack is
/// still a bound (the amplitudes only decay), only looser; 32 is the
/// measured optimum (docs/dev/perf-log.md).
const SLACK_REFRESH: usize = 32;

/// How far back (in scan steps, with room for rounding) a candidate may
/// borrow its output's slack table: an earlier table bounds the later step
/// too, more loosely, and costs less than building one (docs/dev/perf-log.md).
const REUSE_STEPS: f64 = 3.5;

struct Cand {
    /// Its segment (index into [`Run::pending`]) and track there.
    seg: usize,
    track: usize,
    a: f64,
    fa: f64,
    b: f64,
    fb: f64,
    /// Offset of `e^{λ a}` and `|e^{λ a}|` in the arenas of the pending
    /// segments (one copy per grid point, shared by its candidates).
    at: usize,
    /// The track's slack for a whole grid step when it was pushed: an upper
    /// bound on the candidate's own, so a candidate that cannot beat the best
    /// with it is dropped without tabulating its slack.
    slack: f64,
    /// Whether `[a, a + Δ]` is a grid step of the segment (the halving table
    /// applies); `b` may then lie before `a + Δ` (the segment ended there).
    full: bool,
}

/// `e^{λ m}` at the midpoint `m` of an interval at bisection depth `depth` starting at `a`, into `out`.
fn midpoint_exps(seg: &Segment, table: Option<&Halving>, za: &[c64], depth: u32, m: f64, out: &mut Vec<c64>) {
    match table {
        Some(t) if (depth as usize + 1) < t.len() => {
            out.resize(za.len(), c64::new(0.0, 0.0));
            crate::simd::cmul(out, za, t.level(depth as usize + 1));
        }
        _ => seg.exps(m, out),
    }
}

/// Cache of diagonalised contact configurations of one model (and scan
/// grid), and the solver's buffers, which keep their allocations from one
/// scenario to the next (allocating them per scenario was a measurable part
/// of a sweep: docs/dev/perf-log.md). A cache dropped leaves its buffers
/// to the next cache of its thread ([`SPARE`]).
#[derive(Default)]
pub struct SystemCache {
    systems: Vec<ModalSystem>,
    spare: Spare,
}

thread_local! {
    /// The buffers of the last [`SystemCache`] dropped on this thread, for
    /// the next one's first solve: a sampled sweep's every scenario is a
    /// new model, hence a new cache, and growing these vectors afresh each
    /// time was ~1.5 % of a fresh single-girder scenario (docs/dev/perf-log.md).
    /// Nothing in them survives a solve but their allocations.
    static SPARE: Cell<Spare> = Cell::new(Spare::default());
}

impl Drop for SystemCache {
    fn drop(&mut self) {
        let spare = std::mem::take(&mut self.spare);
        // At a thread's exit its slot may be gone already: the buffers are then freed.
        let _ = SPARE.try_with(|s| s.set(spare));
    }
}

/// The buffers a solve leaves for the next one.
#[derive(Default)]
struct Spare {
    scratch: Scratch,
    pool: Vec<Vec<c64>>,
    segs: Vec<Segment>,
    u: Vec<f64>,
    v: Vec<f64>,
    /// [`Run`]'s per-solve lists (emptied), for their allocations.
    lists: Lists,
}

/// [`Run`]'s lists of pending work, kept between solves for their allocations.
#[derive(Default)]
struct Lists {
    peaks: Vec<Polished>,
    pending: Vec<Pending>,
    cands: Vec<Cand>,
    tols: Vec<f64>,
}

impl SystemCache {
    /// The system of `mask`, diagonalised (with its grid table for `grid`) on first use.
    pub fn get(&mut self, model: &Model, mask: ContactSet, grid: f64) -> Result<&ModalSystem, SolveError> {
        let i = self.index(model, mask, grid)?;
        Ok(&self.systems[i])
    }

    /// Index in the cache of [`SystemCache::get`]'s system.
    fn index(&mut self, model: &Model, mask: ContactSet, grid: f64) -> Result<usize, SolveError> {
        if let Some(i) = self.systems.iter().position(|s| s.mask == mask && s.grid == grid) {
            return Ok(i);
        }
        // Every configuration with one tire up is a rank-one update of the
        // all-tires-down one, which every solve diagonalises first.
        let all = model.all_contact();
        let base = match self.systems.iter().position(|s| s.mask == all && s.grid == grid) {
            Some(b) if (all & !mask).count_ones() == 1 => Some(b),
            Some(_) => self.chain_base(model, mask, grid)?,
            None => None,
        };
        let mut sys = match base {
            Some(b) => ModalSystem::derived(model, mask, &self.systems[b])?,
            None => ModalSystem::new(model, mask)?,
        };
        sys.set_grid(grid);
        self.systems.push(sys);
        Ok(self.systems.len() - 1)
    }
}

impl SystemCache {
    /// A base for configuration `mask` of a wide model (above
    /// [`QUADRATIC_MAX`] flexible unknowns) with two or more tires up: the
    /// configuration with the first of them down again, when it has no
    /// rigid-body mode (itself derived from the all-down one, or from
    /// another such base). A wide system's full eigensolve costs some ten
    /// rank-one updates (docs/dev/perf-log.md); a narrow one keeps its
    /// own quadratic-path eigensolve. None when no lifted tire qualifies.
    fn chain_base(&mut self, model: &Model, mask: ContactSet, grid: f64) -> Result<Option<usize>, SolveError> {
        if model.ndof - model.rigid_modes(mask) <= QUADRATIC_MAX {
            return Ok(None);
        }
        let up = model.all_contact() & !mask;
        let k = (0..model.n_tires).find(|&k| up & (1 << k) != 0 && model.rigid_modes(mask | (1 << k)) == 0);
        match k {
            Some(k) => self.index(model, mask | (1 << k), grid).map(Some),
            None => Ok(None),
        }
    }
}

/// Solves the whole process of `model` with an obstacle of height `height`
/// (m) up to `t_end` (s) in closed form.
pub fn solve(model: &Model, height: f64, t_end: f64, opts: &ExactOptions) -> Result<Response, SolveError> {
    let mut cache = SystemCache::default();
    solve_with(model, height, t_end, opts, &mut cache)
}

/// As [`solve`], reusing (and filling) a cache of diagonalised configurations.
pub fn solve_with(
    model: &Model,
    height: f64,
    t_end: f64,
    opts: &ExactOptions,
    cache: &mut SystemCache,
) -> Result<Response, SolveError> {
    let grid = opts.grid.unwrap_or_else(|| (0.05 / model.f1_bridge_hz()).clamp(5e-4, 1e-2));
    let opts = &ExactOptions { grid: Some(grid), ..opts.clone() };
    let coupled = coupled_first(cache.get(model, model.all_contact(), grid)?);
    if cache.spare.pool.is_empty() {
        // A new cache: the buffers the thread's last one left.
        cache.spare = SPARE.with(Cell::take);
    }
    let Spare { scratch, mut pool, segs, u, v, lists } = std::mem::take(&mut cache.spare);
    let Lists { peaks, pending, cands, tols } = lists;
    pool.resize_with(2 * POOL_DEPTH, Vec::new);
    drive(model, height, t_end, opts.history.is_some(), coupled, |best, history| Closed {
        cache,
        grid,
        run: Run { model, opts, best, history, pool, scratch, peaks, pending, cands, tols },
        segs,
        cur: 0,
        mask: 0,
        u,
        v,
        tau: 0.0,
    })
}

/// The closed-form propagator: one diagonalised system per contact set.
struct Closed<'a, 'm> {
    cache: &'a mut SystemCache,
    grid: f64,
    run: Run<'m>,
    /// The closed forms of the pending segments (`run.pending`), then the
    /// entered one at `cur` (spare ones kept for their allocations).
    segs: Vec<Segment>,
    cur: usize,
    mask: ContactSet,
    /// The entered state, then (after an advance) the state at its end.
    u: Vec<f64>,
    v: Vec<f64>,
    /// Length of the last advance, s.
    tau: f64,
}

impl Propagator for Closed<'_, '_> {
    fn enter(
        &mut self,
        model: &Model,
        mask: ContactSet,
        u: &[f64],
        v: &[f64],
        arc: Option<OnArc>,
    ) -> Result<(), SolveError> {
        self.mask = mask;
        if self.run.pending.len() >= self.run.opts.batch.max(1) {
            self.run.resolve(&self.segs, &self.cache.systems);
        }
        self.cur = self.run.pending.len();
        if self.cur == self.segs.len() {
            self.segs.push(Segment::default());
        }
        let sys = self.cache.get(model, mask, self.grid)?;
        match arc {
            Some(a) => sys.start_arc(model, &a, u, v, &mut self.segs[self.cur]),
            None => sys.start(u, v, &mut self.segs[self.cur]),
        }
        self.u.clear();
        self.u.extend_from_slice(u);
        self.v.clear();
        self.v.extend_from_slice(v);
        Ok(())
    }

    fn immediate(&mut self, model: &Model, evs: &[EventFn], ref_force: &[f64]) -> Option<EventFn> {
        immediate(&self.segs[self.cur], evs, model, (&self.u, &self.v), ref_force)
    }

    fn arc_step(&self, arc: &OnArc) -> f64 {
        super::lti::arc_step(arc.law.tire_radius, arc.law.speed, arc.t0)
    }

    fn advance(
        &mut self,
        model: &Model,
        contact: &Contact,
        evs: &[EventFn],
        ref_force: &[f64],
        t0: f64,
        t_end: f64,
    ) -> Result<SegEnd, SolveError> {
        let k = self.cache.index(model, self.mask, self.grid)?;
        let seg = &self.segs[self.cur];
        // An event function starting within rounding below zero and rising
        // (the tire has just switched the other way) is not a crossing.
        let ev_tol: Vec<f64> = evs
            .iter()
            .map(|e| {
                IMMEDIATE_BAND * 1e-10 * scale_of(seg, e.q, e.d).max(state_scale(model, e, &self.u, &self.v, ref_force))
            })
            .collect();
        let sys = &self.cache.systems[k];
        let done = (&self.segs[..self.cur], &self.cache.systems[..]);
        let end = self.run.segment(sys, k, seg, done, contact, (evs, &ev_tol), t0, t_end - t0);
        let z = &mut self.run.scratch.z;
        seg.exps(end.tau, z);
        sys.state(seg, end.tau, z, &mut self.u, &mut self.v);
        self.tau = end.tau;
        if self.run.pending.len() == 1 && self.cur != 0 {
            // Resolved while scanning: the entered segment is now the first pending one.
            self.segs.swap(0, self.cur);
            self.cur = 0;
        }
        Ok(SegEnd { t: t0 + end.tau, event: end.event, stopped: end.stopped })
    }

    fn penetration(&self, model: &Model, k: usize, at_end: bool) -> f64 {
        let tau = if at_end { self.tau } else { 0.0 };
        let seg = &self.segs[self.cur];
        seg.eval(model.output(Probe::Penetration(k)), 0, tau, &exps_of(seg, tau))
    }

    fn state(&self) -> (Vec<f64>, Vec<f64>) {
        (self.u.clone(), self.v.clone())
    }

    fn bridge_mode(&mut self, model: &Model, mask: ContactSet, u: &[f64], v: &[f64]) -> Result<BridgeMode, SolveError> {
        Ok(BridgeMode::of_state(model, self.cache.get(model, mask, self.grid)?, u, v))
    }

    fn extrema(&mut self) -> &mut Extrema {
        &mut self.run.best
    }

    fn results(mut self) -> (Extrema, Option<History>) {
        self.run.resolve(&self.segs, &self.cache.systems);
        let Run { best, history, pool, scratch, peaks, pending, cands, tols, .. } = self.run;
        let lists = Lists { peaks, pending, cands, tols };
        self.cache.spare = Spare { scratch, pool, segs: self.segs, u: self.u, v: self.v, lists };
        (best, history)
    }
}

fn scale_of(seg: &Segment, q: usize, d: u32) -> f64 {
    let base = if d == 0 { seg.konst[q].abs() + seg.poly[q][0].abs() } else { seg.poly[q][1].abs() };
    if seg.arc_terms > 0 {
        return base + seg.arc_scale(q, d) + seg.envelope_unit(q, d);
    }
    base + seg.envelope_unit(q, d)
}

/// The size of the terms that make up a tire's penetration or force law in
/// state `(u, v)`: where they cancel (a tire at a switching point) the
/// closed form's own coefficients can all be tiny (free flight), and a
/// tolerance relative to them would read rounding as a crossing.
fn state_scale(model: &Model, e: &EventFn, u: &[f64], v: &[f64], ref_force: &[f64]) -> f64 {
    let (k, d) = match e.kind {
        EventKind::Leave(k) | EventKind::Land(k) | EventKind::Regrip(k) | EventKind::Clear(k) => (k, e.d),
        EventKind::FirstMax(_) => return 0.0,
    };
    let b = model.tire_vector(k);
    let su: f64 = b.iter().zip(u).map(|(x, y)| (x * y).abs()).sum();
    let sv: f64 = b.iter().zip(v).map(|(x, y)| (x * y).abs()).sum();
    let a = &model.tires[k];
    // The static tire force (and compression) floors the scale: at a
    // lift-off the penetration's terms are all near zero.
    let f_ref = ref_force[k].abs();
    if e.q == model.output(Probe::Penetration(k)) {
        if d == 0 {
            su.max(f_ref / a.stiffness)
        } else {
            sv
        }
    } else {
        (a.stiffness * su + a.damping * sv).max(f_ref)
    }
}

/// An event already due at the start of a segment in state `(u, v)`: past
/// its switching surface beyond rounding, or on it and moving the wrong way.
fn immediate(
    seg: &Segment,
    evs: &[EventFn],
    model: &Model,
    (u, v): (&[f64], &[f64]),
    ref_force: &[f64],
) -> Option<EventFn> {
    let z = vec![c64::new(1.0, 0.0); seg.h];
    for e in evs {
        let tol = 1e-10 * scale_of(seg, e.q, e.d).max(state_scale(model, e, u, v, ref_force));
        let f0 = e.sign * seg.eval(e.q, e.d, 0.0, &z);
        if f0 > tol {
            continue;
        }
        // Within rounding of its surface the direction decides, in a band
        // wider below than above: a tire that has just left (or landed) sits
        // a rounding error on the far side of the opposite event's surface,
        // and firing that event would switch it back and forth for ever.
        if f0 < -IMMEDIATE_BAND * tol {
            return Some(*e);
        }
        let f1 = e.sign * seg.eval(e.q, e.d + 1, 0.0, &z);
        if f1 > 0.0 {
            continue;
        }
        if f1 < 0.0 || e.sign * seg.eval(e.q, e.d + 2, 0.0, &z) <= 0.0 {
            return Some(*e);
        }
    }
    None
}

/// How a closed-form segment ended: its length, and the event or early stop.
struct ClosedEnd {
    tau: f64,
    event: Option<EventFn>,
    stopped: bool,
}

struct Run<'a> {
    model: &'a Model,
    opts: &'a ExactOptions,
    best: Extrema,
    history: Option<History>,
    /// Two `e^{λ τ}` buffers per bisection depth (its midpoint's, and its far end's when the parent did not pass it).
    pool: Vec<Vec<c64>>,
    /// Scratch storage reused across segments (allocating it per grid
    /// step or candidate cost a sixth of a sweep).
    scratch: Scratch,
    /// Per track of the pending segments (at [`Pending::off`]), its
    /// polished stationary point (NaN time if none yet).
    peaks: Vec<Polished>,
    /// Segments scanned whose candidates are not yet resolved.
    pending: Vec<Pending>,
    /// Their candidate intervals.
    cands: Vec<Cand>,
    /// Per track of the pending segments, the tolerance on beating the best.
    tols: Vec<f64>,
}

/// A scanned segment whose candidates wait for [`Run::resolve`]: they are
/// resolved together, most promising first, once every segment's grid values
/// are in the best (the whole process's, or [`ExactOptions::batch`] segments'), so a
/// segment's local peaks below a later segment's grid values are dropped
/// without a branch and bound (the gain, and how far it is from a solve
/// seeded with its own final best: docs/dev/perf-log.md).
struct Pending {
    /// Its system (index into [`SystemCache::systems`]).
    sys: usize,
    /// Start time in the process, s; end in the segment, s.
    t0: f64,
    end: f64,
    tracks: Vec<Track>,
    /// Offset of its tracks in [`Run::peaks`] and [`Run::tols`].
    off: usize,
}

/// Default [`ExactOptions::batch`]: most segments kept for one
/// [`Run::resolve`] (their closed forms are kept until then, and a
/// chattering contact could make thousands).
pub const MAX_PENDING: usize = 64;

/// A refined candidate's bounds, shared by the tracks of its output at its grid point.
#[derive(Default)]
struct SharedTable {
    /// Segment (index into [`Run::pending`]) and output.
    seg: usize,
    q: usize,
    /// Grid point: offset of its `e^{λ a}` in [`Scratch::zs`].
    at: usize,
    /// Time of that grid point in the segment, s.
    a: f64,
    /// Bound on the third derivative's size over the step.
    m3: f64,
    slack: Slack,
}

/// Buffers of [`Run::segment`], kept between segments.
#[derive(Default)]
struct Scratch {
    /// For [`Segment::slack`].
    slack: Vec<f64>,
    /// `e^{λ a}` of the grid points that have candidates, `h` per point.
    zs: Vec<c64>,
    /// `|e^{λ a}|` of the same points.
    zas: Vec<f64>,
    /// The slack tables of this segment's refined candidates, with their
    /// output, grid point (offset in `zs`) and third-derivative bound: the
    /// two tracks of an output (its maximum and minimum) at one grid point
    /// share one (such repeats are common on the deck).
    tables: Vec<SharedTable>,
    /// `e^{λ τ}` for the peak polish.
    z: Vec<c64>,
    /// The scan's per-segment vectors.
    scan: ScanBufs,
}

/// The per-segment vectors of the scan in [`Run::segment`] (one allocation
/// each per run instead of per segment, which was a measurable part of a
/// sweep).
#[derive(Default)]
struct ScanBufs {
    step_abs: Vec<f64>,
    z: Vec<c64>,
    za: Vec<f64>,
    zb: Vec<c64>,
    tr_tol: Vec<f64>,
    tr_slack: Vec<f64>,
    ev_slack: Vec<f64>,
    fa_tr: Vec<f64>,
    fa_ev: Vec<f64>,
    fb_tr: Vec<f64>,
    fb_ev: Vec<f64>,
    live_tr: Vec<bool>,
    live_ev: Vec<bool>,
    slot: Vec<usize>,
    raw: Vec<f64>,
    /// Per track, its output's envelope at the last drop check.
    env: Vec<f64>,
}

/// Refills `v` from `it`, keeping its allocation.
fn refill<T>(v: &mut Vec<T>, it: impl IntoIterator<Item = T>) {
    v.clear();
    v.extend(it);
}

/// A polished point of a track: (τ in s, the track's value, the size of its
/// slope there; infinite when the polish stopped short).
type Polished = (f64, f64, f64);

/// Polishes made in a segment: (output, sign, start time in s, result).
type PolishMemo = Vec<(usize, f64, f64, Polished)>;

/// The signed track's first and second derivatives at an end of a
/// [`Run::refine`] interval, once evaluated: both halves of an interval
/// share its ends and its midpoint, with the same `e^{λ τ}`, so they
/// inherit them (the same values to the bit) instead of evaluating them again.
#[derive(Default)]
struct Derivs {
    d1: Cell<Option<f64>>,
    d2: Cell<Option<f64>>,
}

impl Derivs {
    /// The `d`-th derivative (1 or 2), from `eval` on first use.
    fn get(&self, d: u32, eval: impl FnOnce() -> f64) -> f64 {
        let cell = if d == 1 { &self.d1 } else { &self.d2 };
        if let Some(v) = cell.get() {
            return v;
        }
        let v = eval();
        cell.set(Some(v));
        v
    }

    /// Both derivatives, from `eval` (one pass for the two) unless both
    /// are known (one known alone is evaluated again: the same z, the same
    /// value).
    fn pair(&self, eval: impl FnOnce() -> (f64, f64)) -> (f64, f64) {
        if let (Some(d1), Some(d2)) = (self.d1.get(), self.d2.get()) {
            return (d1, d2);
        }
        let (d1, d2) = eval();
        self.d1.set(Some(d1));
        self.d2.set(Some(d2));
        (d1, d2)
    }
}

/// An end of a branch-and-bound interval: its time (s, in the segment), the
/// track's value there, `e^{λ τ}` there when known, and its derivatives.
#[derive(Clone, Copy)]
struct Point<'z> {
    t: f64,
    f: f64,
    z: Option<&'z [c64]>,
    d: &'z Derivs,
}

/// What [`Run::refine`] knows of a candidate's track on its grid step.
struct Shape<'a> {
    /// Chord bound by width.
    slack: &'a Slack,
    /// Bound on the third derivative's size over the step.
    m3: f64,
    /// This candidate's track (its index into [`Run::peaks`]).
    track: usize,
    /// End of the segment and scan grid, s (for the polish).
    end: f64,
    dt: f64,
    /// Tolerance on beating the best.
    tol: f64,
}

/// What one segment's scan runs over, fixed for the segment.
#[derive(Clone, Copy)]
struct Scanned<'a> {
    seg: &'a Segment,
    sys: &'a ModalSystem,
    tracks: &'a [Track],
    evs: &'a [EventFn],
    /// Per event, its root tolerance, s.
    ev_tol: &'a [f64],
    /// `e^{λ Δ}`: one grid step's factor, per mode.
    step: &'a [c64],
    /// Start of the segment in the process, s.
    t0: f64,
    /// End of the segment's window, s (in the segment).
    horizon: f64,
    /// Grid step Δ, s.
    dt: f64,
    /// Whether the segment may stop early ([`Run::stoppable`]).
    stoppable: bool,
}

/// One segment's scan over the grid: the grid step [a, b] it is at and its
/// per-channel state, in the vectors of [`ScanBufs`] (lent by the run's
/// scratch). The values at `a` and at `b` are swapped by reference from one
/// step to the next.
struct Scan<'a> {
    of: Scanned<'a>,
    /// The grid step, s (in the segment): `b` is the next grid point, the
    /// horizon or the first event root, whichever comes first.
    a: f64,
    b: f64,
    /// Grid steps taken.
    steps: usize,
    /// `e^{λ a}`, `e^{λ b}`, `|e^{λ a}|`, `|e^{λ Δ}|`, per mode.
    z: &'a mut [c64],
    zb: &'a mut [c64],
    za: &'a mut [f64],
    step_abs: &'a [f64],
    /// The tracks' and the events' signed values at `a` and at `b`.
    fa_tr: &'a mut [f64],
    fb_tr: &'a mut [f64],
    fa_ev: &'a mut [f64],
    fb_ev: &'a mut [f64],
    /// Per track, its tolerance on beating the best.
    tr_tol: &'a [f64],
    /// Per track and per event, its chord slack over one grid step.
    tr_slack: &'a mut [f64],
    ev_slack: &'a mut [f64],
    /// Whether each track and each event is still scanned.
    live_tr: &'a mut [bool],
    live_ev: &'a mut [bool],
    /// See [`Run::scan_start`].
    slot: &'a [usize],
    raw: &'a mut [f64],
    env: &'a mut [f64],
}

impl Scan<'_> {
    /// The events' values at `b`, and the earliest event root in (a, b]
    /// with its event's index. `full`: whether [a, b] is a whole grid step
    /// (the halving table then serves its bisection).
    #[inline(always)]
    fn first_event(&mut self, full: bool, buf: &mut Vec<f64>) -> Option<(f64, usize)> {
        let Scanned { seg, sys, evs, ev_tol, .. } = self.of;
        let (a, b) = (self.a, self.b);
        // The slices as locals: their addresses loaded once, not per use.
        let (z, za, zb) = (&*self.z, &*self.za, &*self.zb);
        let (fa_ev, fb_ev, ev_slack, live_ev) = (&*self.fa_ev, &mut *self.fb_ev, &*self.ev_slack, &*self.live_ev);
        for (i, e) in evs.iter().enumerate() {
            if live_ev[i] {
                fb_ev[i] = e.sign * seg.eval(e.q, e.d, b, zb);
            }
        }
        let mut first: Option<(f64, usize)> = None;
        for (i, e) in evs.iter().enumerate() {
            if !live_ev[i] || fa_ev[i].min(fb_ev[i]) - ev_slack[i] > 0.0 {
                continue;
            }
            let table = full.then_some(&sys.halving);
            if let Some((lo, hi)) =
                first_bracket(seg, e, table, (a, fa_ev[i], z), (b, fb_ev[i], zb), za, ev_tol[i], 0, buf)
            {
                let (lo, hi) = if lo == 0.0 { clear_start(seg, e, (lo, fa_ev[i]), hi, ev_tol[i]) } else { (lo, hi) };
                let root = refine_root(seg, e, lo, hi);
                if first.is_none_or(|f| root < f.0) {
                    first = Some((root, i));
                }
            }
        }
        first
    }

    /// Moves on to the next grid step, from `b`.
    #[inline(always)]
    fn advance(&mut self) {
        self.a = self.b;
        std::mem::swap(&mut self.z, &mut self.zb);
        std::mem::swap(&mut self.fa_tr, &mut self.fb_tr);
        std::mem::swap(&mut self.fa_ev, &mut self.fb_ev);
    }
}

impl Run<'_> {
    /// Whether a segment may stop early, once no channel can reach its best
    /// or zero.
    fn stoppable(&self, sys: &ModalSystem, contact: &Contact, evs: &[EventFn]) -> bool {
        self.opts.early_stop
            && self.history.is_none()
            && sys.rigid() == 0
            && contact.in_stage3()
            && contact.tire_window()
            && !evs.iter().any(|e| e.d != 0)
    }

    /// Whether some live track's reach (its constant plus `env`) lies where the pending
    /// candidates decide its drop: above its best (plus tolerance), but not
    /// above what resolving them could raise that best to (the largest
    /// candidate bound of its group).
    fn undecided(&self, seg: &Segment, tracks: &[Track], live: &[bool], tol: &[f64], env: &[f64]) -> bool {
        let mut top: Option<Extrema> = None;
        for (i, tr) in tracks.iter().enumerate() {
            if !live[i] || seg.has_poly(tr.q) {
                continue;
            }
            let reach = tr.sign * seg.konst[tr.q] + env[i];
            if reach <= self.best.get(tr.slot).value + tol[i] {
                continue;
            }
            let top = top.get_or_insert_with(|| {
                let mut u = self.best.clone();
                let n = self.pending.len();
                for c in self.cands.iter().filter(|c| c.seg < n) {
                    let p = &self.pending[c.seg];
                    let ub = c.fa.max(c.fb) + c.slack * (1.0 + 1e-9) + self.tols[p.off + c.track];
                    for g in p.tracks[c.track].slots() {
                        u.raise(g, ub);
                    }
                }
                u
            });
            // A margin for the rounding of the bounds.
            let u = top.get(tr.slot).value;
            if reach <= u + tol[i] + 1e-9 * u.abs() {
                return true;
            }
        }
        false
    }

    #[allow(clippy::too_many_arguments)]
    fn segment(
        &mut self,
        sys: &ModalSystem,
        sys_index: usize,
        seg: &Segment,
        (done, systems): (&[Segment], &[ModalSystem]),
        contact: &Contact,
        (evs, ev_tol): (&[EventFn], &[f64]),
        t0: f64,
        horizon: f64,
    ) -> ClosedEnd {
        let tracks = tracks(self.model, contact);
        let h = seg.h;
        let dt = self.opts.grid.expect("grid set in solve_with");
        // e^{λ Δ}: the halving table's first row when it is this grid's (the same values).
        let mut own: Vec<c64>;
        let step: &[c64] = if !sys.halving.is_empty() && sys.grid == dt && sys.halving.level(0).len() == h {
            sys.halving.level(0)
        } else {
            own = Vec::new();
            seg.exps(dt, &mut own);
            &own
        };
        let stoppable = self.stoppable(sys, contact, evs);
        let of = Scanned { seg, sys, tracks: &tracks, evs, ev_tol, step, t0, horizon, dt, stoppable };
        let mut sc = std::mem::take(&mut self.scratch);
        let mut bufs = std::mem::take(&mut sc.scan);
        let mut s = self.scan_start(&mut sc, &mut bufs, of);
        let end = loop {
            if let Some(end) = self.scan_step(&mut sc, &mut s) {
                break end;
            }
            if s.steps % DROP_CHECK == 0 {
                if let Some(end) = self.check_drops(&mut sc, &mut s, (done, systems)) {
                    break end;
                }
            }
            s.advance();
        };

        // The candidates wait for `resolve`; each track's polished
        // stationary point (found by `refine` on the first concave interval
        // that holds one, used by the final polish) starts unknown.
        let off = self.peaks.len();
        self.peaks.resize(off + tracks.len(), (f64::NAN, 0.0, 0.0));
        self.tols.extend_from_slice(&bufs.tr_tol);
        self.pending.push(Pending { sys: sys_index, t0, end: end.tau, tracks, off });
        sc.scan = bufs;
        self.scratch = sc;
        if let (Some(dt_out), Some(_)) = (self.opts.history, self.history.as_ref()) {
            self.sample(sys, seg, contact, t0, end.tau, dt_out);
        }
        end
    }

    /// Starts the scan of a segment at τ = 0: fills `bufs` (the tracks'
    /// tolerances, the chord slacks of the first grid step, the channels'
    /// values at 0, offered to the best) and lends them to the scan.
    #[inline(always)]
    fn scan_start<'a>(&mut self, sc: &mut Scratch, bufs: &'a mut ScanBufs, of: Scanned<'a>) -> Scan<'a> {
        let Scanned { seg, tracks, evs, step, t0, dt, .. } = of;
        let h = seg.h;
        let ScanBufs {
            step_abs,
            z,
            za,
            zb,
            tr_tol,
            tr_slack,
            ev_slack,
            fa_tr,
            fa_ev,
            fb_tr,
            fb_ev,
            live_tr,
            live_ev,
            slot,
            raw,
            env,
        } = bufs;
        refill(step_abs, step.iter().map(|&s| modulus(s)));
        refill(z, std::iter::repeat_n(c64::new(1.0, 0.0), h));
        refill(za, std::iter::repeat_n(1.0, h));
        refill(zb, std::iter::repeat_n(c64::new(0.0, 0.0), h));
        refill(tr_tol, tracks.iter().map(|tr| 1e-12 * scale_of(seg, tr.q, 0)));
        refill(ev_slack, evs.iter().map(|e| seg.slack(e.q, e.d, za, dt, &mut sc.slack)));
        refill(fa_tr, tracks.iter().map(|tr| tr.sign * seg.eval(tr.q, 0, 0.0, z)));
        refill(fa_ev, evs.iter().map(|e| e.sign * seg.eval(e.q, e.d, 0.0, z)));
        for (i, tr) in tracks.iter().enumerate() {
            for g in tr.slots() {
                self.best.offer(g, fa_tr[i], t0, tr.q);
            }
        }
        refill(fb_tr, fa_tr.iter().copied());
        refill(fb_ev, fa_ev.iter().copied());
        refill(live_tr, std::iter::repeat_n(true, tracks.len()));
        // Tracks of one output (a maximum and a minimum, or two windows)
        // share one evaluation per grid point: `slot[i]` is the first track
        // with track i's output, whose raw value `raw` holds for this point.
        refill(slot, tracks.iter().map(|tr| tracks.iter().position(|o| o.q == tr.q).unwrap_or(0)));
        refill(raw, std::iter::repeat_n(f64::NAN, tracks.len()));
        refill(env, std::iter::repeat_n(0.0, tracks.len()));
        // One slack per output: its tracks share it.
        refill(tr_slack, std::iter::repeat_n(0.0, tracks.len()));
        for (i, tr) in tracks.iter().enumerate() {
            let j = slot[i];
            tr_slack[i] = if j < i { tr_slack[j] } else { seg.slack(tr.q, 0, za, dt, &mut sc.slack) };
        }
        refill(live_ev, std::iter::repeat_n(true, evs.len()));
        // Plain slices in the scan (its steps swap the references).
        Scan {
            of,
            a: 0.0,
            b: 0.0,
            steps: 0,
            z,
            zb,
            za,
            step_abs,
            fa_tr,
            fb_tr,
            fa_ev,
            fb_ev,
            tr_tol,
            tr_slack,
            ev_slack,
            live_tr,
            live_ev,
            slot,
            raw,
            env,
        }
    }

    /// One grid step of the scan, from `a` to the next grid point (or the
    /// horizon, or the first event root before either): its end's values
    /// offered to the best, its candidate intervals recorded. Returns the
    /// segment's end when it ends in this step.
    #[inline(always)]
    fn scan_step(&mut self, sc: &mut Scratch, s: &mut Scan) -> Option<ClosedEnd> {
        let Scanned { seg, evs, step, horizon, dt, .. } = s.of;
        s.steps += 1;
        let full = s.a + dt < horizon;
        s.b = if full { s.a + dt } else { horizon };
        if full {
            crate::simd::cmul(s.zb, s.z, step);
        } else {
            seg.exps_into(s.b, s.zb);
        }
        let first = s.first_event(full, &mut sc.slack);
        if let Some((te, _)) = first {
            s.b = te;
            seg.exps_into(s.b, s.zb);
        }
        self.scan_tracks(sc, s);
        if let Some((te, i)) = first {
            return Some(ClosedEnd { tau: te, event: Some(evs[i]), stopped: false });
        }
        if !full {
            return Some(ClosedEnd { tau: s.b, event: None, stopped: false });
        }
        for (a, s) in s.za.iter_mut().zip(s.step_abs) {
            *a *= s;
        }
        None
    }

    /// Offers each live track's value at the step's end `b` to the best, and
    /// records the step as a candidate interval of each track whose chord
    /// bound could still beat its best (saving `e^{λ a}` for it once).
    #[inline(always)]
    fn scan_tracks(&mut self, sc: &mut Scratch, s: &mut Scan) {
        let Scanned { seg, tracks, t0, horizon, dt, .. } = s.of;
        let (a, b, h) = (s.a, s.b, seg.h);
        // The slices as locals: their addresses loaded once, not per use.
        let (z, za, zb) = (&*s.z, &*s.za, &*s.zb);
        let (fa_tr, fb_tr, raw) = (&*s.fa_tr, &mut *s.fb_tr, &mut *s.raw);
        let (tr_slack, tr_tol, live_tr, slot) = (&*s.tr_slack, s.tr_tol, &*s.live_tr, s.slot);
        raw.iter_mut().for_each(|r| *r = f64::NAN);
        let mut saved: Option<usize> = None;
        for (i, tr) in tracks.iter().enumerate() {
            if !live_tr[i] {
                continue;
            }
            if raw[slot[i]].is_nan() {
                raw[slot[i]] = seg.eval(tr.q, 0, b, zb);
            }
            fb_tr[i] = tr.sign * raw[slot[i]];
            for g in tr.slots() {
                self.best.offer(g, fb_tr[i], t0 + b, tr.q);
            }
            let ub = fa_tr[i].max(fb_tr[i]) + tr_slack[i];
            if ub > self.best.get(tr.slot).value + tr_tol[i] {
                let at = *saved.get_or_insert_with(|| {
                    sc.zs.extend_from_slice(z);
                    sc.zas.extend_from_slice(za);
                    sc.zs.len() - h
                });
                self.cands.push(Cand {
                    seg: self.pending.len(),
                    track: i,
                    a,
                    fa: fa_tr[i],
                    b,
                    fb: fb_tr[i],
                    at,
                    slack: tr_slack[i],
                    full: a + dt < horizon,
                });
            }
        }
    }

    /// The drop check, every [`DROP_CHECK`] grid steps: drops the channels
    /// that can no longer reach their best (a track) or zero (an event),
    /// refreshing the slacks every [`SLACK_REFRESH`] steps. Returns the
    /// segment's end when it may stop early and no channel is left.
    #[inline(always)]
    fn check_drops(
        &mut self,
        sc: &mut Scratch,
        s: &mut Scan,
        (done, systems): (&[Segment], &[ModalSystem]),
    ) -> Option<ClosedEnd> {
        let Scanned { seg, tracks, evs, dt, stoppable, .. } = s.of;
        let refresh = s.steps % SLACK_REFRESH == 0;
        // Each output's envelope once (its tracks share it).
        for (i, tr) in tracks.iter().enumerate() {
            if s.live_tr[i] {
                let j = s.slot[i];
                s.env[i] = if j < i && s.live_tr[j] { s.env[j] } else { seg.envelope(tr.q, 0, s.za) };
            }
        }
        if stoppable && !self.pending.is_empty() && self.undecided(seg, tracks, s.live_tr, s.tr_tol, s.env) {
            // Whether a channel is dropped here now depends on
            // peaks still pending: resolve them, so the stop comes
            // where it would with every earlier segment resolved.
            self.resolve_in(sc, done, systems);
        }
        // A channel whose envelope can no longer reach its best (a
        // track) or zero (an event) is dropped for the rest of the
        // segment; when all are, the summary is final.
        for (i, tr) in tracks.iter().enumerate() {
            if s.live_tr[i] {
                // The tracks of one output share its slack: the first
                // one's, when it was refreshed in this pass.
                let j = s.slot[i];
                if refresh {
                    s.tr_slack[i] =
                        if j < i && s.live_tr[j] { s.tr_slack[j] } else { seg.slack(tr.q, 0, s.za, dt, &mut sc.slack) };
                }
                let reach = tr.sign * seg.konst[tr.q] + s.env[i];
                if !seg.has_poly(tr.q) && reach <= self.best.get(tr.slot).value + s.tr_tol[i] {
                    s.live_tr[i] = false;
                }
            }
        }
        for (i, e) in evs.iter().enumerate() {
            if s.live_ev[i] {
                if refresh {
                    s.ev_slack[i] = seg.slack(e.q, e.d, s.za, dt, &mut sc.slack);
                }
                let low = e.sign * seg.konst[e.q] - seg.envelope(e.q, 0, s.za);
                if e.d == 0 && !seg.has_poly(e.q) && low > 0.0 {
                    s.live_ev[i] = false;
                }
            }
        }
        if stoppable && !s.live_tr.iter().chain(s.live_ev.iter()).any(|l| *l) {
            return Some(ClosedEnd { tau: s.b, event: None, stopped: true });
        }
        None
    }

    /// Resolves the pending segments' candidate intervals, most promising
    /// first, by branch and bound, then polishes the peaks found in each
    /// (Newton on Q' = 0; a point the branch and bound already polished is
    /// kept, not solved again). `segs[k]` is pending segment k's closed form.
    fn resolve(&mut self, segs: &[Segment], systems: &[ModalSystem]) {
        let mut sc = std::mem::take(&mut self.scratch);
        self.resolve_in(&mut sc, segs, systems);
        self.scratch = sc;
    }

    /// As [`Run::resolve`], with the scratch taken out of `self` (by a
    /// segment being scanned, whose candidates so far are kept, renumbered
    /// as the first pending segment's).
    fn resolve_in(&mut self, sc: &mut Scratch, segs: &[Segment], systems: &[ModalSystem]) {
        let dt = self.opts.grid.expect("grid set in solve_with");
        let mut cands = std::mem::take(&mut self.cands);
        let pending = std::mem::take(&mut self.pending);
        let n = pending.len();
        // The scanned segment's candidates (pushed after all pending ones)
        // and their arena, which follows the pending segments' arenas.
        let split = cands.iter().position(|c| c.seg == n).unwrap_or(cands.len());
        let mut kept: Vec<Cand> = cands.drain(split..).collect();
        let cut = kept.iter().map(|c| c.at).min().unwrap_or(sc.zs.len());
        // Every grid value is in the best now: most candidates are beaten
        // already (the same test as in the loop below, where the best can
        // only have risen), so drop them before sorting.
        cands.retain(|c| {
            let p = &pending[c.seg];
            let tr = p.tracks[c.track];
            c.fa.max(c.fb) + c.slack * (1.0 + 1e-9) > self.best.get(tr.slot).value + self.tols[p.off + c.track]
        });
        cands.sort_by(|x, y| y.fa.max(y.fb).total_cmp(&x.fa.max(x.fb)));
        let mut n_tables = 0;
        for c in cands.iter() {
            let p = &pending[c.seg];
            let (seg, sys) = (&segs[c.seg], &systems[p.sys]);
            let h = seg.h;
            let tr = p.tracks[c.track];
            let tol = self.tols[p.off + c.track];
            // `refine` would return at once: its slack is at most this one
            // (widened for |e^{λ Δ}| a rounding above 1 in an undamped mode).
            if c.fa.max(c.fb) + c.slack * (1.0 + 1e-9) <= self.best.get(tr.slot).value + tol {
                continue;
            }
            // A table of the same output from this grid point or up to
            // `REUSE_STEPS` steps earlier bounds this step too, more loosely:
            // every |e^{λ τ}| only decays, so the earlier amplitudes are the
            // larger (building a table is dearer than the looser bound costs).
            let reusable = |t: &SharedTable| {
                t.seg == c.seg && t.q == tr.q && (t.at == c.at || (t.a <= c.a && c.a - t.a <= REUSE_STEPS * dt))
            };
            let k = match sc.tables[..n_tables].iter().position(reusable) {
                Some(k) => k,
                None => {
                    if n_tables == sc.tables.len() {
                        sc.tables.push(SharedTable::default());
                    }
                    let za = &sc.zas[c.at..c.at + h];
                    let t = &mut sc.tables[n_tables];
                    seg.slack_table_into(tr.q, 0, za, &mut t.slack);
                    // Bound on the third derivative over the grid step (|z| only decays from a).
                    (t.seg, t.q, t.at, t.a) = (c.seg, tr.q, c.at, c.a);
                    t.m3 = seg.envelope(tr.q, 3, za) * (1.0 + 1e-9) + seg.arc_bound(tr.q, 3);
                    n_tables += 1;
                    n_tables - 1
                }
            };
            let (table, e) = if c.full { (Some(&sys.halving), c.a + dt) } else { (None, c.b) };
            let zc = &sc.zs[c.at..c.at + h];
            let SharedTable { m3, ref slack, .. } = sc.tables[k];
            let shape = Shape { slack, m3, track: p.off + c.track, tol, end: p.end, dt };
            let (dc, de) = (Derivs::default(), Derivs::default());
            let (lo, hi) = (Point { t: c.a, f: c.fa, z: Some(zc), d: &dc }, Point { t: e, f: c.fb, z: None, d: &de });
            self.refine(seg, tr, p.t0, lo, hi, c.b, table, &shape, 0, &mut sc.z);
        }
        for (p, seg) in pending.iter().zip(segs) {
            self.polish_all(seg, p, dt, &mut sc.z);
        }
        for c in kept.iter_mut() {
            c.seg = 0;
            c.at -= cut;
        }
        cands.clear();
        cands.append(&mut kept);
        self.cands = cands;
        self.pending = pending;
        self.pending.clear();
        self.peaks.clear();
        self.tols.clear();
        sc.zs.drain(..cut);
        sc.zas.drain(..cut);
    }

    /// Polishes the best point of every group found in this segment by
    /// its track (see [`polish`]). A polish is a function of (output, sign,
    /// start): repeated for a track feeding two groups, or two tracks of
    /// one output, its result is reused, and a polished point is its own result.
    fn polish_all(&mut self, seg: &Segment, p: &Pending, dt: f64, z: &mut Vec<c64>) {
        let (t0, end) = (p.t0, p.end);
        let mut done: PolishMemo = Vec::new();
        for (k, tr) in p.tracks.iter().enumerate() {
            let i = p.off + k;
            for g in tr.slots() {
                let best = self.best.get(g);
                let tau = best.t - t0;
                if !(tau > 0.0 && tau < end) {
                    continue;
                }
                // A bisection point a rounding error above this track's
                // polished peak, next to it, is that peak: keep its time.
                let (px, pv, ps) = self.peaks[i];
                if ps.is_finite() && (tau - px).abs() <= 1e-3 * dt && best.value - pv <= 1e-13 * best.value.abs() {
                    self.best.set(g, Extremum::from(best.value.max(pv), t0 + px, tr.q));
                    continue;
                }
                let r = match done.iter().find(|d| d.0 == tr.q && d.1 == tr.sign && d.2 == best.t) {
                    Some(d) => d.3,
                    None => {
                        let r = polish(seg, *tr, tau, end, dt, z);
                        done.push((tr.q, tr.sign, best.t, r));
                        r
                    }
                };
                let (x, val, _) = r;
                if val >= best.value - 1e-13 * best.value.abs() {
                    self.best.set(g, Extremum::from(val.max(best.value), t0 + x, tr.q));
                    if r.2.is_finite() {
                        self.peaks[i] = r;
                    }
                    let t = self.best.get(g).t;
                    if !done.iter().any(|d| d.0 == tr.q && d.1 == tr.sign && d.2 == t) {
                        done.push((tr.q, tr.sign, t, r));
                    }
                }
            }
        }
    }

    /// Branch and bound for the maximum of track `tr` on `[c, min(e, end)]`:
    /// an interval whose end values plus its slack cannot beat the best is
    /// dropped. Past `end` (where the segment stopped inside a grid step)
    /// nothing is evaluated; `fe` is then the value at `end`, and the chord
    /// bound of the wider interval still holds for the clipped one.
    ///
    /// Below the top level two more bounds use the derivatives at the ends,
    /// with [`Shape::m3`] bounding the third derivative over the step:
    ///
    /// - Taylor to third order from either end. Next to a state at rest (a
    ///   flat start) or where the track rises into the far end, it shrinks
    ///   as w³ where the chord shrinks as w².
    /// - On an interval where the track is provably concave, `Q'' ≤ -k < 0`
    ///   (`k = -(Q''(c) + w M3)`), the parabola of curvature -k through an
    ///   end value and slope, or through the track's polished point:
    ///   `Q(x) + Q'(x)²/(2k)`. That bound shrinks as w²·w near a maximum, so
    ///   a peak is resolved a few levels down instead of some sixteen.
    ///
    /// A child interval inherits the ends it shares with its parent, their
    /// exponentials and derivatives included, so each node evaluates at
    /// most its midpoint.
    #[allow(clippy::too_many_arguments)]
    fn refine(
        &mut self,
        seg: &Segment,
        tr: Track,
        t0: f64,
        lo: Point,
        hi: Point,
        end: f64,
        table: Option<&Halving>,
        shape: &Shape,
        depth: u32,
        zp: &mut Vec<c64>,
    ) {
        let (c, fc, e, fe) = (lo.t, lo.f, hi.t, hi.f);
        if depth as usize >= POOL_DEPTH
            || fc.max(fe) + shape.slack.at(e - c) <= self.best.get(tr.slot).value + shape.tol
        {
            return;
        }
        let zc = lo.z.expect("an interval's start has its exponentials");
        let mut own_e = Vec::new();
        let mut hz = hi.z;
        if depth >= 1 {
            let w = e - c;
            let top = self.best.get(tr.slot).value + shape.tol;
            let cubic = |d1: f64, d2: f64| taylor3_rise(d1, d2, shape.m3, w);
            let (d1c, d2c) = lo.d.pair(|| {
                let (d1, d2) = seg.eval12(tr.q, c, zc);
                (tr.sign * d1, tr.sign * d2)
            });
            if fc + cubic(d1c, d2c) <= top {
                return;
            }
            // Concave with margin k: Q(y) ≤ Q(x) + Q'(x)(y - x) - k (y - x)²/2
            // from either end x, whose largest value is Q(x) + Q'(x)²/(2k)
            // where the slope points inward (Q(x) where it points out).
            let k = -(d2c + w * shape.m3);
            let (px, pv, ps) = self.peaks[shape.track];
            if k > 0.0 {
                if c <= px && px <= e && pv + ps * ps / (2.0 * k) <= top {
                    return;
                }
                if fc + d1c.max(0.0).powi(2) / (2.0 * k) <= top {
                    return;
                }
            }
            // The far end only when the interval is not clipped at the
            // segment's end (then `fe` is the value at `end`, not at e).
            if let Some(t) = table.filter(|t| (depth as usize) < t.len() && e <= end) {
                let ze = match hz {
                    Some(z) => z,
                    None => {
                        own_e = std::mem::take(&mut self.pool[POOL_DEPTH + depth as usize]);
                        own_e.resize(zc.len(), c64::new(0.0, 0.0));
                        crate::simd::cmul(&mut own_e, zc, t.level(depth as usize));
                        &own_e
                    }
                };
                let d1e = hi.d.get(1, || tr.sign * seg.eval(tr.q, 1, e, ze));
                if k > 0.0 && fe + d1e.min(0.0).powi(2) / (2.0 * k) <= top {
                    return self.give_back(depth, own_e);
                }
                // The Taylor bound from e (x = e - y): rising into e, it
                // proves the step's maximum is its end value.
                let d2e = hi.d.get(2, || tr.sign * seg.eval(tr.q, 2, e, ze));
                if fe + cubic(-d1e, d2e) <= top {
                    return self.give_back(depth, own_e);
                }
                if k > 0.0 && d1c > 0.0 && d1e < 0.0 && !(c <= px && px <= e) {
                    // The track's maximum on [c, e] is its one stationary
                    // point: Newton from the secant root of Q' finds it
                    // (and the final polish then only looks it up).
                    let start = (c + (e - c) * d1c / (d1c - d1e)).clamp(c, e);
                    let r = polish(seg, tr, start, shape.end, shape.dt, zp);
                    if r.0 >= c && r.0 <= e && r.2.is_finite() {
                        for g in tr.slots() {
                            self.best.offer(g, r.1, t0 + r.0, tr.q);
                        }
                        self.peaks[shape.track] = r;
                        let top = self.best.get(tr.slot).value + shape.tol;
                        if r.1 + r.2 * r.2 / (2.0 * k) <= top {
                            return self.give_back(depth, own_e);
                        }
                    }
                }
                hz = Some(ze);
            }
        }
        let m = 0.5 * (c + e);
        if m >= end {
            let dm = Derivs::default();
            let hi = Point { t: m, f: fe, z: None, d: &dm };
            self.refine(seg, tr, t0, lo, hi, end, table, shape, depth + 1, zp);
            return self.give_back(depth, own_e);
        }
        let mut zm = std::mem::take(&mut self.pool[depth as usize]);
        midpoint_exps(seg, table, zc, depth, m, &mut zm);
        let fm = tr.sign * seg.eval(tr.q, 0, m, &zm);
        for g in tr.slots() {
            self.best.offer(g, fm, t0 + m, tr.q);
        }
        let dm = Derivs::default();
        let mid = Point { t: m, f: fm, z: Some(&zm), d: &dm };
        let hi = Point { z: hz, ..hi };
        if fc >= fe {
            self.refine(seg, tr, t0, lo, mid, end, table, shape, depth + 1, zp);
            self.refine(seg, tr, t0, mid, hi, end, table, shape, depth + 1, zp);
        } else {
            self.refine(seg, tr, t0, mid, hi, end, table, shape, depth + 1, zp);
            self.refine(seg, tr, t0, lo, mid, end, table, shape, depth + 1, zp);
        }
        self.pool[depth as usize] = zm;
        self.give_back(depth, own_e);
    }

    /// Returns a far end's exponentials buffer to its depth's pool slot.
    fn give_back(&mut self, depth: u32, buf: Vec<c64>) {
        if buf.capacity() > 0 {
            self.pool[POOL_DEPTH + depth as usize] = buf;
        }
    }

    fn sample(&mut self, sys: &ModalSystem, seg: &Segment, contact: &Contact, t0: f64, tau_end: f64, dt_out: f64) {
        let model = self.model;
        let hist = self.history.as_mut().expect("history");
        let stage = if contact.in_stage3() { 3 } else { 2 };
        let mut k = (t0 / dt_out).floor() as i64 + 1;
        let n = model.ndof;
        let mut u = vec![0.0; n];
        let mut v = vec![0.0; n];
        let mut vals = vec![0.0; seg.n_out];
        loop {
            let t = k as f64 * dt_out;
            if t > t0 + tau_end + 1e-12 * dt_out {
                break;
            }
            let tau = (t - t0).min(tau_end);
            let z = exps_of(seg, tau);
            for (q, val) in vals.iter_mut().enumerate() {
                *val = seg.eval(q, 0, tau, &z);
            }
            sys.state(seg, tau, &z, &mut u, &mut v);
            hist.push(model, t, stage, &vals, &[u.as_slice(), v.as_slice()].concat());
            k += 1;
        }
    }
}

/// Newton on `Q' = 0` from `tau` (at most eight steps, each shorter than
/// `dt` and inside `(0, end)`): the polished time, the track's value there
/// and the size of its slope there (signed track, so that a branch and
/// bound can bound what a concave interval around it holds), or a slope of
/// infinity when the iteration stopped short of a stationary point.
fn polish(seg: &Segment, tr: Track, tau: f64, end: f64, dt: f64, z: &mut Vec<c64>) -> Polished {
    let mut x = tau;
    // `z` holds `e^{λ x}` for the current x after every step.
    seg.exps(x, z);
    // Both derivatives in one pass at each point (the second is unused
    // only where the iteration then stops).
    let (mut d1, mut d2) = seg.eval12(tr.q, x, z);
    let mut settled = false;
    for _ in 0..8 {
        let nx = x - d1 / d2;
        if tr.sign * d2 >= 0.0 || !(nx > 0.0 && nx < end) || (nx - x).abs() > dt {
            break;
        }
        let step = (nx - x).abs();
        if step == 0.0 {
            settled = true;
            break; // a fixed point: further steps repeat it
        }
        x = nx;
        seg.exps(x, z);
        (d1, d2) = seg.eval12(tr.q, x, z);
        if step <= 4.0 * f64::EPSILON * x.abs().max(1e-3) {
            settled = true;
            break;
        }
    }
    (x, tr.sign * seg.eval(tr.q, 0, x, z), if settled { d1.abs() } else { f64::INFINITY })
}

/// How far above `Q(x)` a function can rise on `[x, x + w]` (s) given its
/// first and second derivatives `d1`, `d2` at x and `|Q'''| ≤ m3` there:
/// Taylor's theorem gives `Q(x + s) ≤ Q(x) + g(s)` with
/// `g(s) = d1 s + d2⁺ s²/2 + m3 s³/6`, and as `g'` is increasing on s ≥ 0
/// the largest g on `[0, w]` is at an end: `max(0, g(w))`. From the right
/// end of an interval, pass `-Q'(x)` (s then runs backwards in time).
fn taylor3_rise(d1: f64, d2: f64, m3: f64, w: f64) -> f64 {
    (d1 * w + 0.5 * d2.max(0.0) * w * w + m3 * w * w * w / 6.0).max(0.0)
}

fn exps_of(seg: &Segment, tau: f64) -> Vec<c64> {
    let mut z = Vec::with_capacity(seg.h);
    seg.exps(tau, &mut z);
    z
}

/// A bracket `(lo, hi)` around the first crossing of `e` from > 0 to ≤ 0 in `(a, b]`;
/// `zabs` bounds `|e^{λ τ}|` on the interval.
#[allow(clippy::too_many_arguments)]
fn first_bracket(
    seg: &Segment,
    e: &EventFn,
    table: Option<&Halving>,
    (a, fa, za): (f64, f64, &[c64]),
    (b, fb, zb): (f64, f64, &[c64]),
    zabs: &[f64],
    tol: f64,
    depth: u32,
    buf: &mut Vec<f64>,
) -> Option<(f64, f64)> {
    if fb <= 0.0 {
        return Some((a, b));
    }
    let w = b - a;
    if fa.min(fb) - seg.slack(e.q, e.d, zabs, w, buf) > 0.0 || depth > 50 || w <= 1e-14 * (1.0 + b) {
        return None;
    }
    // Derivative tests at the ends, with the curvature bound of the whole interval.
    let b2 = seg.envelope(e.q, e.d + 2, zabs) + seg.poly_curv(e.q, e.d);
    let da = e.sign * seg.eval(e.q, e.d + 1, a, za);
    if fa >= -tol && da - 0.5 * b2 * w > 0.0 {
        return None; // rising away from a
    }
    let db = e.sign * seg.eval(e.q, e.d + 1, b, zb);
    if db + 0.5 * b2 * w < 0.0 {
        return None; // falling into b, and f(b) > 0
    }
    let m = 0.5 * (a + b);
    let mut zm = Vec::new();
    midpoint_exps(seg, table, za, depth, m, &mut zm);
    let fm = e.sign * seg.eval(e.q, e.d, m, &zm);
    if fm <= 0.0 {
        return Some((a, m));
    }
    first_bracket(seg, e, table, (a, fa, za), (m, fm, &zm), zabs, tol, depth + 1, buf)
        .or_else(|| first_bracket(seg, e, table, (m, fm, &zm), (b, fb, zb), zabs, tol, depth + 1, buf))
}

/// A bracket `(lo, hi]` at the start of a segment whose event function
/// starts within rounding above zero and rising (its tire has just switched
/// the other way), with its low end moved to where the function is clearly
/// positive (above `tol`): next to the start its value is rounding noise,
/// and the root search settled there on a crossing that is not one (a tire
/// landing one ulp after it left, then leaving again). The first point is
/// `4 tol / f'` past the start, then doubling; a point at or below zero
/// before one above `tol` brackets an early crossing there instead.
fn clear_start(seg: &Segment, e: &EventFn, (lo, flo): (f64, f64), hi: f64, tol: f64) -> (f64, f64) {
    if flo > tol {
        return (lo, hi);
    }
    let mut z = Vec::with_capacity(seg.h);
    seg.exps(lo, &mut z);
    let d = e.sign * seg.eval(e.q, e.d + 1, lo, &z);
    if d.is_nan() || d <= 0.0 {
        return (lo, hi);
    }
    let (mut last, mut x) = (lo, lo + 4.0 * tol / d);
    while x < hi {
        seg.exps(x, &mut z);
        let f = e.sign * seg.eval(e.q, e.d, x, &z);
        if f > tol {
            return (x, hi);
        }
        if f <= 0.0 {
            return (last, x);
        }
        last = x;
        x = lo + 2.0 * (x - lo);
    }
    (lo, hi)
}

/// The crossing time inside `(lo, hi]` (f(lo) > 0 ≥ f(hi)), to rounding:
/// safeguarded Newton from the secant point; where a Newton step leaves the
/// bracket, Newton from the bracket end of smaller |f|, and bisection only
/// where that too falls outside. (With bisection as the only fallback, a root
/// lying a rounding error inside one end — Newton from the far side of a
/// curved function then aims just past it — took 40 more evaluations.)
fn refine_root(seg: &Segment, e: &EventFn, mut lo: f64, mut hi: f64) -> f64 {
    let eps = 4.0 * f64::EPSILON;
    let mut z = Vec::with_capacity(seg.h);
    let f = |x: f64, z: &mut Vec<c64>| {
        seg.exps(x, z);
        (e.sign * seg.eval(e.q, e.d, x, z), e.sign * seg.eval(e.q, e.d + 1, x, z))
    };
    let (mut flo, mut dlo) = f(lo, &mut z);
    let (mut fhi, mut dhi) = f(hi, &mut z);
    let mut x = if flo > fhi { lo + (hi - lo) * flo / (flo - fhi) } else { 0.5 * (lo + hi) };
    if !(x > lo && x < hi) {
        x = 0.5 * (lo + hi);
    }
    for _ in 0..100 {
        let (fx, dx) = f(x, &mut z);
        if fx > 0.0 {
            (lo, flo, dlo) = (x, fx, dx);
        } else {
            (hi, fhi, dhi) = (x, fx, dx);
        }
        if fx == 0.0 || hi - lo <= eps * hi.abs().max(1.0) {
            return x;
        }
        let inside = |n: f64| n > lo && n < hi;
        let nx = x - fx / dx;
        if dx != 0.0 && inside(nx) {
            if (nx - x).abs() <= eps * x.abs().max(1.0) {
                return nx;
            }
            x = nx;
            continue;
        }
        let (fe, de, xe) = if flo.abs() <= fhi.abs() { (flo, dlo, lo) } else { (fhi, dhi, hi) };
        let ne = xe - fe / de;
        if de != 0.0 && (ne - xe).abs() <= eps * xe.abs().max(1.0) {
            // The root is at that end, to rounding. The time returned must
            // be on the crossed side (f ≤ 0): a switch applied where its
            // function has not yet changed sign is undone at once, and the
            // tire chatters. So from lo, step to the next point the bracket
            // test accepts.
            if xe == hi {
                return hi;
            }
            x = lo + eps * lo.abs().max(1.0);
            if x >= hi {
                return hi;
            }
            continue;
        }
        x = if de != 0.0 && inside(ne) { ne } else { lo + 0.5 * (hi - lo) };
    }
    x
}

#[cfg(test)]
mod tests {
    use super::taylor3_rise;
    use proptest::prelude::*;

    /// `Σ a_j e^{-σ_j t} cos(ω_j t + φ_j)` and its derivatives up to the
    /// third, with `Σ |a_j| |λ_j|³ e^{-σ_j t}` (the bound the solver's `m3` is).
    fn sines(p: &[(f64, f64, f64, f64)], t: f64) -> ([f64; 4], f64) {
        let mut d = [0.0; 4];
        let mut m3 = 0.0;
        for &(a, s, w, ph) in p {
            let z = faer::c64::new(-s, w);
            let e = (z * t).exp() * faer::c64::new(ph.cos(), ph.sin()) * a;
            let mut zk = faer::c64::new(1.0, 0.0);
            for dk in d.iter_mut() {
                *dk += (e * zk).re;
                zk *= z;
            }
            m3 += a.abs() * z.norm().powi(3) * (-s * t).exp();
        }
        (d, m3)
    }

    proptest! {
        /// The rise bound holds from either end of an interval against
        /// dense samples of a sum of damped modes.
        #[test]
        fn taylor3_rise_bounds_sums_of_damped_modes(
            modes in prop::collection::vec((0.1f64..1.0, 0.0f64..3.0, 1.0f64..300.0, 0.0f64..6.3), 1..6),
            x in 0.0f64..0.5, w in 1e-4f64..5e-2,
        ) {
            let ([f, d1, d2, _], m3) = sines(&modes, x);
            let ([fe, d1e, d2e, _], _) = sines(&modes, x + w);
            let scale: f64 = modes.iter().map(|m| m.0).sum();
            let left = f + taylor3_rise(d1, d2, m3, w);
            let right = fe + taylor3_rise(-d1e, d2e, m3, w);
            for i in 0..=200 {
                let ([q, ..], _) = sines(&modes, x + w * i as f64 / 200.0);
                prop_assert!(q <= left + 1e-12 * scale, "left bound {left} < sample {q}");
                prop_assert!(q <= right + 1e-12 * scale, "right bound {right} < sample {q}");
            }
        }
    }

    /// The third-order term is needed: one mode rising out of its trough
    /// (Q'' > 0 growing, Q''' > 0) rises above the second-order part alone.
    #[test]
    fn taylor3_rise_needs_its_third_order_term() {
        let (om, ph, w) = (10.0f64, -0.3f64, 0.1);
        // Q = -cos(ω t + φ): Q' = ω sin, Q'' = ω² cos, Q''' = -ω³ sin.
        let q = |t: f64| -(om * t + ph).cos();
        let (d1, d2, m3) = (om * ph.sin(), om * om * ph.cos(), om.powi(3));
        let best = (0..=100).map(|i| q(w * i as f64 / 100.0)).fold(f64::MIN, f64::max);
        assert!(best <= q(0.0) + taylor3_rise(d1, d2, m3, w));
        let second = (d1 * w + 0.5 * d2.max(0.0) * w * w).max(0.0);
        assert!(
            best > q(0.0) + second,
            "the case does not exercise the third-order term: {best} vs {}",
            q(0.0) + second
        );
    }
}
