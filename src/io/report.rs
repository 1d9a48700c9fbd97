//! `bumpsweep report`: one self-contained HTML page (inline SVG, no network)
//! from a `run` and/or `limit` directory — what was run (in the input's
//! words), the height-selection table, and the figures that carry the
//! decision, as small multiples (one small panel per configuration):
//!
//! - the free-decay **signal** against the obstacle height, with the sensor
//!   threshold and threshold × `signal_margin` (the useful and recommended
//!   heights are where the curve crosses them), on the girder whose signal
//!   decided;
//! - the peak moment **on the limit's basis** (dead + vehicle when
//!   `moment_basis = "total"`) against the height, with the target;
//! - on a space-model run, every girder's utilisation on that basis and the
//!   governing girder;
//! - a map of the limit height over two swept axes;
//! - the time history at the recommended heights: the run's own
//!   (`run --histories`), or recomputed from the sweep file only when the
//!   file still hashes as the run's.
//!
//! Every curve carries the recommended height, the minimum useful height,
//! the lift-off onset and the limit height as vertical lines.
//!
//! A sampled run (`[sample]`) is answered over its samples, not drawn one
//! panel per sample: the robust heights of DIR/robust.parquet per
//! configuration of the other axes (the statement in words, the quantiles
//! with their bounds, and the empirical distribution of the limit height,
//! lift-off onset and signal height over the samples with the robust
//! recommended height and the quantile marked, the samples beyond the bracket
//! counted), the Sobol' bars of DIR/sensitivity.parquet, the sample and its
//! distributions in the provenance, and the signal and moment curves as
//! envelopes; the per-sample table, map, girder panels and histories are left
//! out with a note.
//!
//! It stays small for big runs: the summary is read column by column (only
//! the columns drawn), more than [`MAX_PANELS`] configurations are drawn as
//! envelopes per value of `--by`, and histories are limited to the first few
//! configurations.
//!
//! The report reads the run directory (`ReportData`) and writes the page,
//! one function per section; it reads no sweep file and solves nothing. The
//! command layer finds the sweep file the directory names ([`SweepNamed`]),
//! hands in what the page shows of it ([`SweepFile`], [`SweepFacts`]) and
//! answers through [`Upstream`] what only the sweep's plan and the solver
//! know: another member's dead load, a history solved again, the failure
//! kinds as `run` prints them. So `io` imports nothing from `sweep`.
//!
//! Hand-written, kept for now (issue 22 asked to judge them):
//! - the HTML, `write!` into a `String` with `esc` at each interpolated
//!   text (22 places). A template (maud, askama) would make the escaping
//!   automatic; its compile cost was not measured in this round, and the
//!   page was kept byte for byte what the binary before the split wrote
//!   (checked on six run and limit directories), which a port to a template
//!   cannot keep. Left for its own change.
//! - the limit-height map (`map_section`): hand-written `<rect>` cells with
//!   their value in text, on categorical axes (the swept values as text,
//!   `bump.sides` as well as spans). plotters draws rectangles but has no
//!   heat-map series nor text-valued axes, and the page's checks
//!   (`scripts/check_report.py`) find the map by its `class="cell"` cells;
//!   a plotters map was not tried in this round.

use super::plot::{self, Band, Dash, Figure, Level, Marker, Series};
use crate::error::{Error, Result};
use crate::model::Model;
use crate::solver::History;
use arrow_array::{Array, StringArray};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ProjectionMask;
use std::collections::{BTreeMap, HashMap};
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Most rows of the height-selection table on the page.
const MAX_TABLE_ROWS: usize = 500;
/// Most time histories.
const MAX_HISTORIES: usize = 6;
/// Most configurations drawn as small multiples (one panel each); beyond, one envelope panel per `--by` value.
pub const MAX_PANELS: usize = 64;
/// A small-multiple panel, px.
const PANEL: (u32, u32) = (300, 230);
/// An envelope panel (many configurations), px.
const ENVELOPE: (u32, u32) = (2 * PANEL.0 + 8, PANEL.1 + 40);

/// Marker colours: the recommended height (green), the minimum useful height
/// (blue), the lift-off onset (orange), the limit height and the target (red).
const REC: (u8, u8, u8) = (0x1a, 0x98, 0x50);
const USEFUL: (u8, u8, u8) = (0x21, 0x66, 0xac);
const LIFTOFF: (u8, u8, u8) = (0xe0, 0x82, 0x14);
const LIMIT: (u8, u8, u8) = (0xc0, 0x1c, 0x1c);
/// The colour of a panel's one curve.
const CURVE: (u8, u8, u8) = (0x30, 0x30, 0x30);

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn hex(c: (u8, u8, u8)) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// The `part-*.parquet` files below `dir`, sorted.
fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else { continue };
        for e in rd.flatten() {
            let p = e.path();
            let n = e.file_name().to_string_lossy().to_string();
            if p.is_dir() {
                stack.push(p);
            } else if n.starts_with("part-") && n.ends_with(".parquet") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// A text column, each distinct value kept once (a million rows of "ok" cost 4 bytes each).
#[derive(Default)]
struct Text {
    words: Vec<String>,
    index: HashMap<String, u32>,
    rows: Vec<u32>,
}

impl Text {
    fn push(&mut self, s: &str) {
        let n = self.words.len() as u32;
        let code = *self.index.entry(s.to_string()).or_insert_with(|| {
            self.words.push(s.to_string());
            n
        });
        self.rows.push(code);
    }

    /// Pads with empty values (null) to `n` rows.
    fn resize(&mut self, n: usize) {
        while self.rows.len() < n {
            self.push("");
        }
    }

    fn get(&self, i: usize) -> &str {
        &self.words[self.rows[i] as usize]
    }

    fn iter(&self) -> impl Iterator<Item = &str> {
        self.rows.iter().map(|c| self.words[*c as usize].as_str())
    }

    /// The distinct non-empty values, sorted.
    fn distinct(&self) -> Vec<&str> {
        let mut used = vec![false; self.words.len()];
        for c in &self.rows {
            used[*c as usize] = true;
        }
        let mut d: Vec<&str> =
            self.words.iter().zip(used).filter(|(w, u)| *u && !w.is_empty()).map(|(w, _)| w.as_str()).collect();
        d.sort();
        d
    }
}

/// Columns of a Parquet file set: numbers as f64 (NaN for null or text), text as strings.
#[derive(Default)]
struct Cols {
    num: BTreeMap<String, Vec<f64>>,
    text: BTreeMap<String, Text>,
    rows: usize,
}

impl Cols {
    /// Number `k` at row `i`; NaN when absent.
    fn f(&self, k: &str, i: usize) -> f64 {
        self.num.get(k).map_or(f64::NAN, |v| v[i])
    }

    /// Text `k` at row `i`; empty when absent.
    fn s(&self, k: &str, i: usize) -> &str {
        self.text.get(k).map_or("", |v| v.get(i))
    }

    fn has(&self, k: &str) -> bool {
        self.num.get(k).is_some_and(|v| v.iter().any(|x| x.is_finite()))
    }

    /// Value of swept column `k` at row `i` as shown (numbers shortest, text as is).
    fn value(&self, k: &str, i: usize) -> String {
        self.num
            .get(k)
            .map(|v| fmt(v[i]))
            .or_else(|| self.text.get(k).map(|v| v.get(i).to_string()))
            .unwrap_or_default()
    }

    /// The same value, exactly (a configuration's key).
    fn key(&self, k: &str, i: usize) -> String {
        self.num
            .get(k)
            .map(|v| format!("{}", v[i]))
            .or_else(|| self.text.get(k).map(|v| v.get(i).to_string()))
            .unwrap_or_default()
    }
}

fn read(paths: &[PathBuf], want: &dyn Fn(&str) -> bool) -> Result<Cols> {
    let mut c = Cols::default();
    // Every column is allocated once at its final length (the files' footers give it): no doubling.
    let total: usize = paths
        .iter()
        .filter_map(|p| {
            let b = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(p).ok()?).ok()?;
            Some(b.metadata().file_metadata().num_rows() as usize)
        })
        .sum();
    for p in paths {
        let bad = |m: String| Error::Output { path: p.clone(), message: m };
        let f = std::fs::File::open(p).map_err(|e| Error::Io { path: p.clone(), source: e })?;
        let b = ParquetRecordBatchReaderBuilder::try_new(f).map_err(|e| bad(e.to_string()))?;
        let schema = b.parquet_schema().clone();
        let idx: Vec<usize> = (0..schema.num_columns()).filter(|&i| want(schema.column(i).name())).collect();
        let mask = ProjectionMask::leaves(&schema, idx);
        for batch in b.with_projection(mask).build().map_err(|e| bad(e.to_string()))? {
            let batch = batch.map_err(|e| bad(e.to_string()))?;
            for (i, field) in batch.schema().fields().iter().enumerate() {
                let a = batch.column(i);
                if let Some(x) = a.as_any().downcast_ref::<StringArray>() {
                    let v = c
                        .text
                        .entry(field.name().clone())
                        .or_insert_with(|| Text { rows: Vec::with_capacity(total), ..Default::default() });
                    v.resize(c.rows);
                    for j in 0..x.len() {
                        v.push(if x.is_valid(j) { x.value(j) } else { "" });
                    }
                } else {
                    let v = c.num.entry(field.name().clone()).or_insert_with(|| Vec::with_capacity(total));
                    v.resize(c.rows, f64::NAN);
                    v.extend(plot::num_column(a.as_ref()).unwrap_or_else(|| vec![f64::NAN; a.len()]));
                }
            }
            c.rows += batch.num_rows();
        }
        // A column missing from some parts (an older part) reads as null there.
        for v in c.num.values_mut() {
            v.resize(c.rows, f64::NAN);
        }
        for v in c.text.values_mut() {
            v.resize(c.rows);
        }
    }
    Ok(c)
}

/// The key-value metadata of a Parquet file (empty if unreadable).
fn key_values(path: &Path) -> BTreeMap<String, String> {
    let Ok(f) = std::fs::File::open(path) else { return BTreeMap::new() };
    let Ok(b) = ParquetRecordBatchReaderBuilder::try_new(f) else { return BTreeMap::new() };
    b.metadata()
        .file_metadata()
        .key_value_metadata()
        .map(|kv| kv.iter().filter_map(|k| Some((k.key.clone(), k.value.clone()?))).collect())
        .unwrap_or_default()
}

fn fmt(v: f64) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.len() > 12 {
        format!("{v:.4e}")
    } else {
        s.to_string()
    }
}

fn cm(v: f64) -> String {
    if v.is_finite() {
        format!("{:.1}", 100.0 * v)
    } else {
        "—".into()
    }
}

/// A limit row's status in plain words.
fn explain(status: &str, by: &str) -> String {
    let mut out = Vec::new();
    if status.starts_with("not reached") {
        out.push(format!("{status}: no searched height overloads the girder by this criterion"));
    } else if status.starts_with("non-monotone") {
        out.push("the peak falls somewhere as the height grows (a tire lifts off): the first crossing is given — read the curve".to_string());
    } else if status.starts_with("signal margin not reached") {
        out.push(format!("{status}: the cap came before the signal margin"));
    } else if status != "ok" {
        out.push(status.to_string());
    }
    if by.starts_with("none") {
        out.push(by.to_string());
    }
    out.join("; ")
}

/// A Rust-style option name as the input spells it: `ModeAcceleration` → `mode-acceleration`.
fn input_word(debug: &str) -> String {
    let mut out = String::new();
    for (i, ch) in debug.chars().enumerate() {
        if ch.is_uppercase() && i > 0 {
            out.push('-');
        }
        out.extend(ch.to_lowercase());
    }
    out
}

/// What the directory says of its sweep file (the manifest, else
/// limits.parquet), for the command layer to find it.
pub struct SweepNamed {
    /// The file as named (often relative to where `run` was started).
    pub named: Option<String>,
    /// The manifest's absolute path of it.
    pub abs: Option<String>,
    /// The results' `sweep_hash`.
    pub hash: Option<String>,
    /// The manifest's record of the sweep's parameters (empty without one).
    pub old: BTreeMap<String, String>,
}

impl SweepNamed {
    /// Reads what `dir`'s manifest (else its limits.parquet) names.
    pub fn read(dir: &Path) -> SweepNamed {
        let (manifest, _) = read_manifest(dir);
        let lim_kv = key_values(&dir.join("limits.parquet"));
        SweepNamed {
            named: manifest["sweep_file"].as_str().map(str::to_string).or(lim_kv.get("sweep_file").cloned()),
            abs: manifest["sweep_file_abs"].as_str().map(str::to_string),
            hash: manifest["sweep_hash"].as_str().map(str::to_string).or(lim_kv.get("sweep_hash").cloned()),
            old: serde_json::from_value(manifest["sweep"].clone()).unwrap_or_default(),
        }
    }
}

/// The sweep file named by the directory, as the command layer found it.
pub enum SweepFile {
    /// Found, and its meaning hashes as the run's.
    Same { path: PathBuf, facts: Box<SweepFacts> },
    /// Found, but edited since the run: what changed.
    Changed { path: PathBuf, changes: String },
    /// Found, but no longer a valid sweep.
    Invalid { path: PathBuf, error: String },
    /// Found nowhere.
    Missing { tried: Vec<PathBuf> },
    /// The directory names no sweep file.
    Unnamed,
}

/// What the report shows of an unchanged sweep file.
pub struct SweepFacts {
    /// Its `sweep_hash` (to tell whether limits.parquet came from it).
    pub hash: String,
    /// Its parameters in the input's words (dotted key → value), as a manifest records them.
    pub described: BTreeMap<String, String>,
    /// Its solver options as a manifest's `model_options` spells them
    /// (`method=… contact=… moment=… modes=… t_end=… accel_cutoff_hz=…`).
    pub options: String,
    /// Its `[limit]` table, when it has one.
    pub limit: Option<LimitFacts>,
}

/// The limit search's settings, as the sweep file gives them.
#[derive(Clone)]
pub struct LimitFacts {
    /// The sensor threshold (`min_signal`), if asked.
    pub threshold: Option<Threshold>,
    /// The recommended height's factor over the threshold.
    pub signal_margin: f64,
    /// "total" or "vehicle".
    pub moment_basis: String,
    /// `limit.girder` in words (space model), if given.
    pub girder: Option<String>,
    /// The target given as a number (the criterion's unit), if any.
    pub target: Option<f64>,
    /// The specification as written, in the form limits.parquet records it (its `limit` entry).
    pub written: String,
}

/// A sensor threshold.
#[derive(Clone, Copy)]
pub enum Threshold {
    /// Strain, dimensionless.
    Strain(f64),
    /// Acceleration, m/s².
    Accel(f64),
}

/// A swept value of a configuration, as limits.parquet or the summary holds it.
#[derive(Debug, Clone, PartialEq)]
pub enum Swept {
    /// A number (integers too).
    Number(f64),
    /// Text.
    Text(String),
}

/// A configuration whose time history the report asks for, at one height.
pub struct Wanted {
    /// A scenario of it in the run (its first summary row), when the directory has summary rows.
    pub scenario_id: Option<u64>,
    /// Its swept values but the height (key, value), as limits.parquet holds them.
    pub values: Vec<(String, Swept)>,
    /// The obstacle height, m.
    pub height: f64,
}

/// What the report needs of the layers above `io` — the sweep file's plan
/// and the solver — answered by the command layer (`main.rs`): the report
/// itself reads no sweep file and solves nothing.
pub trait Upstream {
    /// The dead-load moment (N·m) of member `member` (0-based) in scenario
    /// `scenario_id` of the unchanged sweep file, if at hand.
    fn dead_load_moment(&self, scenario_id: u64, member: usize) -> Option<f64>;
    /// The model and time history of `wanted`, solved again from the
    /// unchanged sweep file; `None` when it cannot be had.
    fn history(&self, wanted: &Wanted) -> Option<(Model, History)>;
    /// The failure kinds of `statuses`, as `run` prints them: the `shown`
    /// largest (count, message), how many more kinds and how many scenarios in them.
    fn failure_kinds(&self, statuses: &mut dyn Iterator<Item = &str>, shown: usize)
        -> (Vec<(u64, String)>, usize, u64);
}

/// The sensor threshold and margin the limit search used, and where they were read.
struct SignalSpec {
    /// Strain (dimensionless) or acceleration (m/s²).
    threshold: Threshold,
    /// The recommended height's factor over the threshold.
    margin: f64,
}

impl SignalSpec {
    fn value(&self) -> f64 {
        match self.threshold {
            Threshold::Strain(x) | Threshold::Accel(x) => x,
        }
    }
    fn is_strain(&self) -> bool {
        matches!(self.threshold, Threshold::Strain(_))
    }
}

/// The number just after `after` in `text` (e.g. "signal_margin: 2.0, …").
fn number_after(text: &str, after: &str) -> Option<f64> {
    let s = &text[text.find(after)? + after.len()..];
    let end = s.find(|c: char| !(c.is_ascii_digit() || "+-.eE".contains(c))).unwrap_or(s.len());
    s[..end].parse().ok()
}

/// `min_signal` and `signal_margin` from the `limit` key-value entry of
/// limits.parquet (the limit specification as `limit` wrote it).
fn signal_from_metadata(limit: &str) -> Option<SignalSpec> {
    let number = |after: &str| number_after(limit, after);
    let threshold = if let Some(x) = number("min_signal: Some(Strain(") {
        Threshold::Strain(x)
    } else {
        Threshold::Accel(number("min_signal: Some(Accel(")?)
    };
    Some(SignalSpec { threshold, margin: number("signal_margin: ").unwrap_or(2.0) })
}

/// One configuration of the non-height axes.
struct Config {
    /// (axis, value) of the shown axes.
    label: Vec<(String, String)>,
    /// Summary rows, by increasing height.
    rows: Vec<usize>,
    /// Its limits.parquet row.
    lim: Option<usize>,
}

/// The heights (m) a configuration's limit row marks.
#[derive(Clone, Copy)]
struct Marks {
    recommended: f64,
    useful: f64,
    liftoff: f64,
    limit: f64,
}

impl Marks {
    const NONE: Marks = Marks { recommended: f64::NAN, useful: f64::NAN, liftoff: f64::NAN, limit: f64::NAN };

    /// The vertical lines, in cm.
    fn markers(&self) -> Vec<Marker> {
        let m =
            |x: f64, label: &str, colour, dash, dots| Marker { x: 100.0 * x, label: label.into(), colour, dash, dots };
        let mut v = Vec::new();
        if self.useful.is_finite() {
            v.push(m(self.useful, "useful", USEFUL, Dash::Dashed, false));
        }
        if self.liftoff.is_finite() {
            v.push(m(self.liftoff, "lift-off", LIFTOFF, Dash::Dashed, false));
        }
        if self.limit.is_finite() {
            v.push(m(self.limit, "limit", LIMIT, Dash::Solid, false));
        }
        if self.recommended.is_finite() {
            v.push(m(self.recommended, "recommended", REC, Dash::Solid, true));
        }
        v
    }

    /// The names of the markers drawn, for the page's checks.
    fn names(&self) -> String {
        let mut v = Vec::new();
        for (x, n) in [
            (self.recommended, "recommended"),
            (self.useful, "useful"),
            (self.liftoff, "liftoff"),
            (self.limit, "limit"),
        ] {
            if x.is_finite() {
                v.push(n);
            }
        }
        v.join(" ")
    }

    /// The heights in words, for a panel's subtitle.
    fn words(&self) -> String {
        let mut v = Vec::new();
        let put = |v: &mut Vec<String>, x: f64, n: &str, none: &str| {
            if x.is_finite() {
                v.push(format!("{n} {}", cm(x)));
            } else if !none.is_empty() {
                v.push(none.to_string());
            }
        };
        put(&mut v, self.recommended, "rec.", "no rec.");
        put(&mut v, self.useful, "useful", "");
        put(&mut v, self.liftoff, "lift-off", "");
        put(&mut v, self.limit, "limit", "limit not reached");
        format!("{} cm", v.join(" · "))
    }
}

/// The HTML legend of the markers (when `marks`) and of the reference lines `levels`.
fn marker_legend(marks: bool, levels: &[(&str, (u8, u8, u8), Dash)]) -> String {
    let mut s = String::from("<div class=\"legend\">");
    let shown = [
        ("recommended height (dot: on the curve)", REC, Dash::Solid),
        ("minimum useful height", USEFUL, Dash::Dashed),
        ("lift-off onset", LIFTOFF, Dash::Dashed),
        ("limit height", LIMIT, Dash::Solid),
    ];
    for (l, c, d) in shown.iter().take(if marks { 4 } else { 0 }).chain(levels) {
        let _ = write!(s, "<span>{} {}</span>", swatch(*c, *d), esc(l));
    }
    s.push_str("</div>");
    s
}

/// Builds the report of `dir` and prints its warnings on stderr; `by` groups
/// the panels; `file` is the directory's sweep file as found, `upstream`
/// answers for the layers above (see [`render`]).
pub fn build(dir: &Path, by: Option<&str>, file: SweepFile, upstream: &dyn Upstream) -> Result<String> {
    let r = render(dir, by, file, upstream)?;
    for w in &r.warnings {
        eprintln!("warning: {w}");
    }
    Ok(r.html)
}

/// A built report.
pub struct Report {
    /// The page.
    pub html: String,
    /// What the reader must know (also at the top of the page): a sweep file
    /// edited or not found, a limit search from another sweep.
    pub warnings: Vec<String>,
}

/// The summary columns the report reads (besides the swept parameters).
const SUMMARY_COLS: &[&str] = &[
    "scenario_id",
    "status",
    "bump_height_m",
    "girder",
    "peak_moment_Nm",
    "total_peak_moment_Nm",
    "dead_load_moment_Nm",
    "moment_utilisation",
    "decay_strain_amplitude",
    "peak_accel_m_s2",
    "bridge_mode_strain_amplitude",
    "bridge_mode_accel_amplitude_m_s2",
    "governing_girder",
    "method",
    "contact",
    "moment_method",
    "sample",
    "sample_block",
];

/// The `girders/` columns the report reads (those absent from an older run read as null).
const GIRDER_COLS: &[&str] = &[
    "scenario_id",
    "girder",
    "peak_moment_Nm",
    "moment_utilisation",
    "dead_load_moment_Nm",
    "decay_strain_amplitude",
    "peak_accel_m_s2",
    "bridge_mode_strain_amplitude",
    "bridge_mode_accel_amplitude_m_s2",
];

/// A time history: time (s), stage, and the named columns (SI).
struct Trace {
    t: Vec<f64>,
    stage: Vec<f64>,
    cols: Vec<(String, Vec<f64>)>,
}

/// Everything the report reads of a directory, joined by configuration, with
/// the sweep file as the command layer found it and its answers.
struct ReportData<'a> {
    dir: PathBuf,
    manifest: serde_json::Value,
    manifest_found: bool,
    /// The summary, the limits (and their key-value metadata) and the girders.
    sum: Cols,
    lim: Cols,
    lim_kv: BTreeMap<String, String>,
    gir: Cols,
    /// The girders row of (scenario id, girder number).
    grow: HashMap<(u64, u32), usize>,
    history_parts: Vec<PathBuf>,
    /// Every swept parameter but the height, and those shown (zipped duplicates left out).
    all_axes: Vec<String>,
    axes: Vec<String>,
    /// The configuration columns: the primary source's swept parameters but the height.
    cfg_cols: Vec<String>,
    /// The axis that groups the panels.
    by: Option<String>,
    configs: Vec<Config>,
    /// The sweep file as the directory names it, its hash, and what was found.
    named: Option<String>,
    hash: Option<String>,
    file: SweepFile,
    file_note: Option<String>,
    /// Whether the limits and the run come from the same sweep.
    inputs_agree: bool,
    /// The sweep file's limit settings, when limits.parquet came from it.
    spec: Option<LimitFacts>,
    signal: Option<SignalSpec>,
    /// The limit search judged the bridge-mode signal, not the free-decay excursion.
    bridge_mode: bool,
    /// "total" or "vehicle", and the criterion's name.
    basis: String,
    criterion: String,
    space: bool,
    /// A sampled run's robust heights, sensitivity indices and sampled columns.
    sampled: Sampled,
    warnings: Vec<String>,
    upstream: &'a dyn Upstream,
}

/// The parameter columns of a summary or limits file (dotted keys but the height).
fn swept_keys(c: &Cols) -> impl Iterator<Item = &String> {
    c.num.keys().chain(c.text.keys()).filter(|k| k.contains('.') && *k != "bump.height")
}

/// The axes shown, from the configuration columns `cfg_cols` of `src`: the
/// parameters an engineer reads first lead; a zipped parameter one-to-one
/// with an earlier one (EI with the span) is left out unless it is `by`.
/// With the axis that groups the panels (`by`, else the first that varies).
fn shown_axes(src: &Cols, cfg_cols: &[String], by: Option<&str>) -> (Vec<String>, Option<String>) {
    let column = |k: &str| -> Vec<String> { (0..src.rows).map(|i| src.key(k, i)).collect() };
    let mut axes = cfg_cols.to_vec();
    let rank = |k: &str| ["bump.lateral", "vehicle.body_mass", "bridge.span"].iter().position(|p| *p == k).unwrap_or(9);
    axes.sort_by_key(|k| rank(k));
    let one_to_one = |a: &[String], b: &[String]| {
        let (mut f, mut g) = (BTreeMap::new(), BTreeMap::new());
        a.iter().zip(b).all(|(x, y)| f.entry(x).or_insert(y) == &y && g.entry(y).or_insert(x) == &x)
    };
    let mut kept: Vec<(String, Vec<String>)> = Vec::new();
    for a in &axes {
        let c = column(a);
        if by == Some(a.as_str()) || !kept.iter().any(|(_, k)| one_to_one(k, &c)) {
            kept.push((a.clone(), c));
        }
    }
    let axes: Vec<String> = kept.into_iter().map(|(k, _)| k).collect();
    let by = by.map(str::to_string).or_else(|| {
        axes.iter()
            .find(|a| {
                let mut v = column(a);
                v.sort();
                v.dedup();
                v.len() > 1
            })
            .cloned()
    });
    (axes, by)
}

/// Why the sweep file is not the run's, in words (`None` when it is, or when none is named).
fn file_note(file: &SweepFile, named: Option<&str>, manifest_found: bool) -> Option<String> {
    match file {
        SweepFile::Same { .. } | SweepFile::Unnamed => None,
        SweepFile::Changed { path, changes } => {
            Some(format!("the sweep file {} was edited after the run ({changes})", path.display()))
        }
        SweepFile::Invalid { path, error } => {
            Some(format!("the sweep file {} is no longer a valid sweep ({error})", path.display()))
        }
        SweepFile::Missing { tried } => Some(format!(
            "the sweep file `{}` named in the {} was not found (tried {})",
            named.unwrap_or(""),
            if manifest_found { "manifest" } else { "limits.parquet" },
            tried.iter().take(6).map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
        )),
    }
}

/// The limit search's settings: the sweep file's (when limits.parquet came
/// from it), else the limits file's own record of them.
struct Settings {
    spec: Option<LimitFacts>,
    signal: Option<SignalSpec>,
    bridge_mode: bool,
    basis: String,
    criterion: String,
}

impl Settings {
    fn read(file: &SweepFile, lim: &Cols, lim_kv: &BTreeMap<String, String>) -> Settings {
        let lim_hash = lim_kv.get("sweep_hash");
        let spec = match file {
            SweepFile::Same { facts, .. } if lim_hash.is_none_or(|h| *h == facts.hash) => facts.limit.clone(),
            _ => None,
        };
        let signal = match &spec {
            Some(s) => s.threshold.map(|t| SignalSpec { threshold: t, margin: s.signal_margin }),
            None => lim_kv.get("limit").and_then(|l| signal_from_metadata(l)),
        };
        let first = |k: &str| lim.text.get(k).filter(|v| !v.rows.is_empty()).map(|v| v.get(0).to_string());
        // The signal the search judged: limits.parquet's `signal_rule`, else
        // the limit specification as written (from the sweep file, or as
        // limits.parquet recorded it: its `signal` field, not `min_signal`),
        // else the older free-decay rule (a limits file from before the choice).
        let written = spec.as_ref().map(|s| s.written.clone()).or(lim_kv.get("limit").cloned()).unwrap_or_default();
        let from_written =
            written.match_indices("signal: ").find(|(i, _)| !written[..*i].ends_with('_')).map(|(i, m)| {
                input_word(written[i + m.len()..].split(|c: char| !c.is_alphanumeric()).next().unwrap_or(""))
            });
        let bridge_mode = first("signal_rule").or(from_written).is_some_and(|r| r == "bridge-mode");
        let basis = first("moment_basis")
            .or(spec.as_ref().map(|s| s.moment_basis.clone()))
            .unwrap_or_else(|| "total".to_string());
        let criterion = first("criterion").unwrap_or_else(|| "moment".into());
        Settings { spec, signal, bridge_mode, basis, criterion }
    }
}

impl<'a> ReportData<'a> {
    /// Reads `dir`; `by` must be one of its swept parameters. `file` is the
    /// sweep file as the command layer found it, `upstream` answers what the
    /// report cannot (dead loads of other members, recomputed histories).
    fn read(dir: &Path, by: Option<&str>, file: SweepFile, upstream: &'a dyn Upstream) -> Result<ReportData<'a>> {
        let (manifest, manifest_found) = read_manifest(dir);
        let parts = files(&dir.join("summary"));
        let girder_parts = files(&dir.join("girders"));
        let limits_path = dir.join("limits.parquet");
        if parts.is_empty() && !limits_path.exists() {
            return Err(Error::Output {
                path: dir.to_path_buf(),
                message: "no summary parts and no limits.parquet: run `bumpsweep run` or `limit` into it first".into(),
            });
        }
        let sum = read(&parts, &|n| SUMMARY_COLS.contains(&n) || n.contains('.'))?;
        let (lim, lim_kv) = if limits_path.exists() {
            (read(std::slice::from_ref(&limits_path), &|_| true)?, key_values(&limits_path))
        } else {
            (Cols::default(), BTreeMap::new())
        };
        let gir = read(&girder_parts, &|n| GIRDER_COLS.contains(&n))?;

        // Every swept parameter (the `--by` axes), checked before anything else.
        let mut all_axes: Vec<String> = swept_keys(&sum).chain(swept_keys(&lim)).cloned().collect();
        all_axes.sort();
        all_axes.dedup();
        if let Some(b) = by {
            plot::check_by(b, &all_axes, &[], dir)?;
        }
        let mut warnings = Vec::new();
        let src = if lim.rows > 0 { &lim } else { &sum };
        let cfg_cols: Vec<String> = swept_keys(src).cloned().collect();
        let sampled = Sampled::read(dir, &manifest, &file, &sum, &lim)?;
        let (axes, mut by) = shown_axes(src, &cfg_cols, by);
        if sampled.on && by.as_ref().is_some_and(|b| sampled.vars.contains(b)) {
            // The panels of a sampled run are envelopes over the samples: grouped
            // by an axis of the configurations, never by a sampled variable.
            let others: Vec<String> = cfg_cols.iter().filter(|k| !sampled.vars.contains(k)).cloned().collect();
            by = shown_axes(src, &others, None).1.filter(|b| others.contains(b));
        }
        let (configs, unmatched) = configurations(&sum, &lim, &cfg_cols, &axes);
        if unmatched > 0 {
            warnings.push(format!(
                "{unmatched} summary row(s) match no row of limits.parquet: the run and the limit search were made \
                 from different sweeps"
            ));
        }

        // The sweep file: found, and unchanged since the run?
        let run_hash = manifest["sweep_hash"].as_str().map(str::to_string);
        let lim_hash = lim_kv.get("sweep_hash").cloned();
        let hash = run_hash.clone().or(lim_hash.clone());
        let named = manifest["sweep_file"].as_str().map(str::to_string).or(lim_kv.get("sweep_file").cloned());
        let inputs_agree = match (&run_hash, &lim_hash) {
            (Some(a), Some(b)) if a != b => {
                warnings.push(format!(
                    "limits.parquet was computed from another version of the sweep (hash {b}) than the run (hash \
                     {a}): its heights may not belong to these curves; run `bumpsweep limit` again"
                ));
                false
            }
            _ => true,
        };
        let history_parts = files(&dir.join("histories"));
        let file_note = file_note(&file, named.as_deref(), manifest_found);
        if let Some(n) = &file_note {
            warnings.push(if history_parts.is_empty() {
                format!(
                    "{n}: the time histories are left out (recomputed, they would show another sweep than the run's)"
                )
            } else {
                format!("{n}; the time histories shown are the run's own (DIR/histories)")
            });
        }
        let Settings { spec, signal, bridge_mode, basis, criterion } = Settings::read(&file, &lim, &lim_kv);
        let space = !girder_parts.is_empty() || sum.has("governing_girder") || lim.has("governing_girder");
        let grow = (0..gir.rows).map(|i| ((gir.f("scenario_id", i) as u64, gir.f("girder", i) as u32), i)).collect();
        Ok(ReportData {
            dir: dir.to_path_buf(),
            manifest,
            manifest_found,
            sum,
            lim,
            lim_kv,
            gir,
            grow,
            history_parts,
            all_axes,
            axes,
            cfg_cols,
            by,
            configs,
            named,
            hash,
            file,
            file_note,
            inputs_agree,
            spec,
            signal,
            bridge_mode,
            basis,
            criterion,
            space,
            sampled,
            warnings,
            upstream,
        })
    }

    fn total(&self) -> bool {
        self.basis == "total"
    }

    /// The sweep file's facts, when it is unchanged since the run.
    fn facts(&self) -> Option<&SweepFacts> {
        match &self.file {
            SweepFile::Same { facts, .. } => Some(facts),
            _ => None,
        }
    }

    /// The member under the summary's names (`deck.girder`), 1-based.
    fn summary_girder(&self, c: &Config) -> Option<u32> {
        c.rows.first().map(|&r| self.sum.f("girder", r)).filter(|g| g.is_finite()).map(|g| g as u32)
    }

    /// The limits row's girder column `k`, else the summary's girder.
    fn limit_girder(&self, c: &Config, k: &str) -> Option<u32> {
        c.lim.map(|i| self.lim.f(k, i)).filter(|g| g.is_finite()).map(|g| g as u32).or(self.summary_girder(c))
    }

    /// The girder whose moment decides the configuration's limit.
    fn moment_girder(&self, c: &Config) -> Option<u32> {
        self.limit_girder(c, "governing_girder")
    }

    /// The girder whose signal decided (limits.parquet's `signal_girder`; before it existed, `deck.girder`).
    fn signal_girder(&self, c: &Config) -> Option<u32> {
        self.limit_girder(c, "signal_girder")
    }

    /// The girders row of member `g` in summary row `r`'s scenario.
    fn member(&self, r: usize, g: u32) -> Option<usize> {
        self.grow.get(&(self.sum.f("scenario_id", r) as u64, g)).copied()
    }

    /// Member `g`'s column `k` at summary row `r`: the summary's own for its girder (or `None`), else `girders/`.
    fn at(&self, r: usize, g: Option<u32>, own: Option<u32>, k: &str) -> f64 {
        match g {
            Some(g) if Some(g) != own => self.member(r, g).map_or(f64::NAN, |j| self.gir.f(k, j)),
            _ => self.sum.f(k, r),
        }
    }

    /// The dead-load moment of member `g` of a configuration, N·m, and whether deck.girder's was taken for it.
    fn dead(&self, c: &Config, g: Option<u32>) -> (f64, bool) {
        let from_limits = c.lim.map_or(f64::NAN, |i| self.lim.f("dead_load_moment_Nm", i));
        let Some(&r) = c.rows.first() else { return (from_limits, false) };
        let own = self.sum.f("dead_load_moment_Nm", r);
        let own = if own.is_finite() { own } else { from_limits };
        match g {
            Some(g) if Some(g) != self.summary_girder(c) => {
                if let Some(v) =
                    self.member(r, g).map(|j| self.gir.f("dead_load_moment_Nm", j)).filter(|v| v.is_finite())
                {
                    return (v, false);
                }
                if let Some(v) = self.upstream.dead_load_moment(self.sum.f("scenario_id", r) as u64, g as usize - 1) {
                    return (v, false);
                }
                (own, true)
            }
            _ => (own, false),
        }
    }

    /// The design moment of member `g` of a configuration, N·m: the limit's
    /// target for the member it followed, else peak / utilisation.
    fn design(&self, c: &Config, g: Option<u32>) -> f64 {
        if self.criterion == "moment" {
            // A target given as a number holds for every member.
            if let Some(t) = self.spec.as_ref().and_then(|s| s.target) {
                return t;
            }
            if let Some(t) = self.lim_kv.get("limit").and_then(|l| number_after(l, "target: Some(")) {
                return t;
            }
        }
        if let Some(i) = c.lim {
            let gov = self.lim.f("governing_girder", i);
            if self.criterion == "moment" && (!gov.is_finite() || g.is_none_or(|g| g as f64 == gov)) {
                return self.lim.f("target", i);
            }
        }
        let own = self.summary_girder(c);
        c.rows
            .iter()
            .map(|&r| (self.at(r, g, own, "peak_moment_Nm"), self.at(r, g, own, "moment_utilisation")))
            .find(|(m, u)| m.is_finite() && u.is_finite() && *u > 0.0)
            .map_or(f64::NAN, |(m, u)| m / u)
    }

    /// Member `g`'s peak moment on the limit's basis per row (N·m), its design moment, and whether its dead load was assumed.
    fn on_basis(&self, c: &Config, g: Option<u32>) -> (Vec<f64>, f64, bool) {
        let (dead, assumed) = self.dead(c, g);
        let own = self.summary_girder(c);
        let ys = c
            .rows
            .iter()
            .map(|&r| {
                let v = self.at(r, g, own, "peak_moment_Nm");
                let t = if g.is_none_or(|x| Some(x) == own) { self.sum.f("total_peak_moment_Nm", r) } else { f64::NAN };
                match (self.total(), t.is_finite()) {
                    (false, _) => v,
                    (true, true) => t,
                    (true, false) => v + dead,
                }
            })
            .collect();
        (ys, self.design(c, g), assumed && self.total())
    }

    /// The signal column, its display factor and unit.
    fn signal_column(&self) -> (&'static str, f64, &'static str) {
        match &self.signal {
            // A search on the bridge-mode signal (`[limit] signal`, docs/limits.md#signal) is drawn on that signal.
            Some(s) if !s.is_strain() && self.bridge_mode => ("bridge_mode_accel_amplitude_m_s2", 1.0, "m/s²"),
            Some(s) if !s.is_strain() => ("peak_accel_m_s2", 1.0, "m/s²"),
            _ if self.bridge_mode => ("bridge_mode_strain_amplitude", 1e6, "µε"),
            _ => ("decay_strain_amplitude", 1e6, "µε"),
        }
    }

    /// The signal's name for titles: "Bridge-mode" or "Free-decay".
    fn signal_name(&self) -> &'static str {
        if self.signal_column().0.starts_with("bridge_mode") {
            "Bridge-mode"
        } else {
            "Free-decay"
        }
    }

    /// Member `g`'s signal per row (µε or m/s²), and the member it is of.
    fn signal_of(&self, c: &Config, g: Option<u32>) -> (Vec<f64>, Option<u32>) {
        let (col, scale, _) = self.signal_column();
        let own = self.summary_girder(c);
        // An older girders/ has no signal columns: deck.girder's is what the search used then.
        let g = if g.is_some() && g != own && self.gir.has(col) { g } else { own };
        (c.rows.iter().map(|&r| scale * self.at(r, g, own, col)).collect(), g)
    }

    /// The threshold and threshold × margin lines, in the signal's display unit.
    fn signal_levels(&self, short: bool) -> Vec<Level> {
        let (_, scale, _) = self.signal_column();
        self.signal.as_ref().map_or(Vec::new(), |s| {
            let t = scale * s.value();
            vec![
                Level { y: t, label: "threshold".into(), colour: USEFUL, dash: Dash::Dotted },
                Level {
                    y: s.margin * t,
                    label: if short { format!("{}×", s.margin) } else { format!("{}× threshold", s.margin) },
                    colour: REC,
                    dash: Dash::Dotted,
                },
            ]
        })
    }

    fn marks(&self, c: &Config) -> Marks {
        match c.lim {
            Some(i) => Marks {
                recommended: self.lim.f("recommended_height_m", i),
                useful: self.lim.f("min_useful_height_m", i),
                liftoff: self.lim.f("liftoff_onset_m", i),
                limit: self.lim.f("limit_height_m", i),
            },
            None => Marks::NONE,
        }
    }

    /// A configuration's swept heights, cm.
    fn heights(&self, c: &Config) -> Vec<f64> {
        c.rows.iter().map(|&r| 100.0 * self.sum.f("bump_height_m", r)).collect()
    }

    /// "axis = value" of `by` for a configuration (empty without `by`).
    fn group_of(&self, c: &Config) -> String {
        self.by.as_ref().map_or(String::new(), |b| {
            let v = c
                .label
                .iter()
                .find(|(a, _)| a == b)
                .map(|(_, v)| v.clone())
                .or_else(|| c.rows.first().map(|&r| self.sum.value(b, r)))
                .unwrap_or_default();
            format!("{b} = {v}")
        })
    }

    /// A panel's title: the configuration's values but `by`'s, by short names.
    fn panel_title(&self, c: &Config) -> String {
        let t: Vec<String> = c
            .label
            .iter()
            .filter(|(a, _)| Some(a) != self.by.as_ref())
            .map(|(a, v)| format!("{} {v}", a.rsplit('.').next().unwrap_or(a)))
            .collect();
        if t.is_empty() {
            "the configuration".into()
        } else {
            t.join(" · ")
        }
    }

    /// The configurations with summary rows, grouped by the value of `by` (in order of appearance).
    fn groups(&self) -> Vec<(String, Vec<&Config>)> {
        let mut groups: Vec<(String, Vec<&Config>)> = Vec::new();
        for c in self.configs.iter().filter(|c| !c.rows.is_empty()) {
            let g = self.group_of(c);
            match groups.iter_mut().find(|(k, _)| *k == g) {
                Some((_, v)) => v.push(c),
                None => groups.push((g, vec![c])),
            }
        }
        groups
    }

    /// The history of a configuration near its recommended height: the run's
    /// own (`DIR/histories`, at the nearest swept height) or recomputed at it
    /// from the unchanged sweep file. With the height and how it was had.
    fn history(&self, c: &Config, rec: f64) -> Result<Option<(Trace, f64, &'static str)>> {
        if !self.history_parts.is_empty() {
            let near = |r: &usize| (self.sum.f("bump_height_m", *r) - rec).abs();
            let Some(r) = c.rows.iter().copied().min_by(|a, b| near(a).total_cmp(&near(b))) else { return Ok(None) };
            let id = self.sum.f("scenario_id", r) as u64;
            return Ok(read_history(&self.history_parts, id)?
                .map(|t| (t, self.sum.f("bump_height_m", r), "as the run wrote it")));
        }
        if self.facts().is_none() {
            return Ok(None);
        }
        // The configuration by its swept values (limits.parquet has no
        // scenario ids), or by a scenario of it when the run has one.
        let values = match (c.lim, c.rows.first()) {
            (Some(i), _) => self.swept_values(&self.lim, i),
            (None, Some(&r)) => self.swept_values(&self.sum, r),
            (None, None) => Vec::new(),
        };
        let scenario_id = c.rows.first().map(|&r| self.sum.f("scenario_id", r) as u64);
        let Some((model, hist)) = self.upstream.history(&Wanted { scenario_id, values, height: rec }) else {
            return Ok(None);
        };
        let trace = Trace {
            t: hist.t.clone(),
            stage: hist.stage.iter().map(|x| *x as f64).collect(),
            cols: super::history::columns(&model, &hist),
        };
        Ok(Some((trace, rec, "recomputed")))
    }

    /// Row `i`'s values of the configuration columns in `c`.
    fn swept_values(&self, c: &Cols, i: usize) -> Vec<(String, Swept)> {
        self.cfg_cols
            .iter()
            .map(|k| {
                let v = match c.num.get(k) {
                    Some(v) => Swept::Number(v[i]),
                    None => Swept::Text(c.s(k, i).to_string()),
                };
                (k.clone(), v)
            })
            .collect()
    }
}

/// The run's manifest (the first shard's when sharded), and whether there is one.
fn read_manifest(dir: &Path) -> (serde_json::Value, bool) {
    let text = std::fs::read_to_string(dir.join("manifest.json")).ok().or_else(|| {
        let mut names: Vec<PathBuf> = std::fs::read_dir(dir)
            .ok()?
            .flatten()
            .map(|e| e.path())
            .filter(|p| {
                let n = p.file_name().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
                n.starts_with("manifest") && n.ends_with(".json")
            })
            .collect();
        names.sort();
        std::fs::read_to_string(names.first()?).ok()
    });
    match text.and_then(|t| serde_json::from_str(&t).ok()) {
        Some(v) => (v, true),
        None => (serde_json::Value::Null, false),
    }
}

/// The configurations: the limits rows in order, the summary rows joined to
/// them by their swept values (by increasing height); and how many summary
/// rows matched no limits row.
fn configurations(sum: &Cols, lim: &Cols, cfg_cols: &[String], axes: &[String]) -> (Vec<Config>, usize) {
    let key_of = |c: &Cols, i: usize| cfg_cols.iter().map(|k| c.key(k, i)).collect::<Vec<_>>().join("\u{1f}");
    let mut configs: Vec<Config> = Vec::new();
    let mut index: HashMap<String, usize> = HashMap::new();
    for i in 0..lim.rows {
        index.insert(key_of(lim, i), configs.len());
        configs.push(Config {
            label: axes.iter().map(|a| (a.clone(), lim.value(a, i))).collect(),
            rows: Vec::new(),
            lim: Some(i),
        });
    }
    let mut order: Vec<usize> = (0..sum.rows).collect();
    order.sort_by(|a, b| sum.f("scenario_id", *a).total_cmp(&sum.f("scenario_id", *b)));
    let mut unmatched = 0;
    for &i in &order {
        let k = key_of(sum, i);
        let c = match index.get(&k) {
            Some(c) => *c,
            None => {
                if lim.rows > 0 {
                    unmatched += 1;
                }
                index.insert(k, configs.len());
                configs.push(Config {
                    label: axes.iter().map(|a| (a.clone(), sum.value(a, i))).collect(),
                    rows: Vec::new(),
                    lim: None,
                });
                configs.len() - 1
            }
        };
        configs[c].rows.push(i);
    }
    for c in &mut configs {
        c.rows.sort_by(|a, b| sum.f("bump_height_m", *a).total_cmp(&sum.f("bump_height_m", *b)));
    }
    (configs, unmatched)
}

/// The points of a curve with finite coordinates.
fn curve(xs: &[f64], ys: Vec<f64>) -> Vec<(f64, f64)> {
    xs.iter().copied().zip(ys).filter(|(x, y)| x.is_finite() && y.is_finite()).collect()
}

/// The least, median and largest of `per` (curves on common x), per x.
fn envelope(what: &str, per: &[Vec<(f64, f64)>]) -> Vec<Series> {
    let mut at: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
    for (x, y) in per.iter().flatten() {
        at.entry(x.to_bits()).or_default().push(*y);
    }
    let (mut lo, mut mid, mut hi) = (Vec::new(), Vec::new(), Vec::new());
    for (x, ys) in at.iter_mut() {
        ys.sort_by(f64::total_cmp);
        let x = f64::from_bits(*x);
        lo.push((x, ys[0]));
        mid.push((x, ys[ys.len() / 2]));
        hi.push((x, ys[ys.len() - 1]));
    }
    [("largest", hi), ("median", mid), ("least", lo)]
        .into_iter()
        .enumerate()
        .map(|(i, (n, mut p))| {
            p.sort_by(|a, b| a.0.total_cmp(&b.0));
            Series::new(format!("{n} {what} of {} configurations", per.len()), p).slot(i)
        })
        .collect()
}

/// The page being written: its HTML, the figures so far, and the panel layout.
struct Page {
    html: String,
    figures: usize,
    /// Panel size, px (larger for one or two configurations).
    panel: (u32, u32),
    /// More configurations than [`MAX_PANELS`]: envelopes per `by` value.
    many: bool,
    dir: PathBuf,
}

impl Page {
    /// Opens a grid of panels.
    fn grid(&mut self, id: &str) {
        let width = if self.many { ENVELOPE.0 } else { self.panel.0 };
        if self.many {
            // The envelopes' three lines, once for the grid.
            let _ = write!(self.html, "<div class=\"legend\">");
            for (slot, what) in ["largest", "median", "least"].iter().enumerate() {
                let (c, d) = plot::style_of(slot);
                let _ = write!(self.html, "<span>{} {what} of the configurations</span>", swatch(c, d));
            }
            let _ = write!(self.html, "</div>");
        }
        let _ = write!(
            self.html,
            "<div class=\"grid\" id=\"{id}\" style=\"grid-template-columns:repeat(auto-fill,{width}px)\">"
        );
    }

    /// A heading of the group `g` of panels (envelope panels carry it in their title).
    fn heading(&mut self, g: &str) {
        if !g.is_empty() && !self.many {
            let _ = write!(self.html, "<h3>{}</h3>", esc(g));
        }
    }

    /// Draws `fig` and writes it as one figure of the page.
    fn figure(&mut self, fig: &Figure, marks: &Marks, config: &str) -> Result<()> {
        let svg = fig.svg().map_err(|m| Error::Output { path: self.dir.clone(), message: m })?;
        let _ = write!(
            self.html,
            "<figure class=\"fig panel\" data-config=\"{}\" data-marks=\"{}\">{svg}</figure>",
            esc(config),
            marks.names()
        );
        self.figures += 1;
        Ok(())
    }

    /// A panel of one configuration: its markers, no legend.
    fn panel(&mut self, mut fig: Figure, marks: &Marks, config: &str) -> Result<()> {
        fig.subtitle = marks.words();
        fig.markers = marks.markers();
        fig.size = self.panel;
        fig.legend = false;
        self.figure(&fig, marks, config)
    }

    /// A panel of many configurations' envelope.
    fn envelope(&mut self, mut fig: Figure, group: &str) -> Result<()> {
        fig.size = ENVELOPE;
        fig.legend = false;
        self.figure(&fig, &Marks::NONE, group)
    }
}

/// Builds the report of `dir`: the page and its warnings. `by` (a swept
/// parameter, checked like `plot --by`) groups the small multiples. `file`
/// is the sweep file the directory names ([`SweepNamed`]) as the command
/// layer found it; `upstream` gives what only the sweep file and the solver
/// know: the report reads no sweep file and solves nothing.
pub fn render(dir: &Path, by: Option<&str>, file: SweepFile, upstream: &dyn Upstream) -> Result<Report> {
    let run = ReportData::read(dir, by, file, upstream)?;
    let drawn = run.configs.iter().filter(|c| !c.rows.is_empty()).count();
    let mut page = Page {
        html: String::new(),
        figures: 0,
        panel: if drawn <= 2 { (2 * PANEL.0, PANEL.1 + 140) } else { PANEL },
        many: drawn > MAX_PANELS || run.sampled.on,
        dir: dir.to_path_buf(),
    };
    head(&run, &mut page.html);
    provenance(&run, &mut page.html);
    selection(&run, &mut page.html);
    robust_section(&run, &mut page)?;
    sensitivity_section(&run, &mut page);
    // A sampled run's curves are envelopes over the samples: drawn only when
    // there is a curve (two heights or more), not a point per sample.
    if !run.sampled.on || run.swept_heights() > 1 {
        signal_section(&run, &mut page)?;
        moment_section(&run, &mut page)?;
    }
    if run.sampled.on {
        sampled_note(&run, &mut page.html);
    } else {
        girders_section(&run, &mut page)?;
        map_section(&run, &mut page);
        histories_section(&run, &mut page)?;
    }
    let _ = writeln!(
        page.html,
        "<p class=\"note\" id=\"figures\" data-figures=\"{0}\" data-space=\"{1}\">{0} figure(s).</p></body></html>",
        page.figures, run.space
    );
    Ok(Report { html: page.html, warnings: run.warnings })
}

/// The page's head, title and warnings.
fn head(run: &ReportData, h: &mut String) {
    let _ = write!(
        h,
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>Bump test height selection — {}</title>\
         <style>body{{font-family:sans-serif;max-width:1260px;margin:2em auto;color:#222}}td.s{{text-align:left;max-width:330px;font-size:12px}}\
         table{{border-collapse:collapse;font-size:13px}}td,th{{border:1px solid #ccc;padding:3px 6px;text-align:right}}\
         th{{background:#f0f0f0}}td.l{{text-align:left}}figure{{margin:1em 0}}figcaption{{font-size:13px;color:#444}}\
         .note{{font-size:13px;color:#444}}.warn{{background:#fff3cd;border:1px solid #e0c060;padding:6px 10px;font-size:14px}}\
         .grid{{display:grid;gap:6px 8px}}.grid h3{{grid-column:1/-1;margin:.8em 0 0;font-size:14px}}\
         .grid figure{{margin:0}}.legend{{font-size:13px;margin:.4em 0}}.legend span{{margin-right:1.2em;white-space:nowrap}}\
         </style></head><body><h1>Bump test: obstacle height selection</h1>",
        esc(run.named.as_deref().unwrap_or("bumpsweep results"))
    );
    for w in &run.warnings {
        let _ = write!(h, "<p class=\"warn\">⚠ {}</p>", esc(w));
    }
}

/// Rows of the provenance table: (what, value), in the input's words.
type Rows = Vec<(String, String)>;

/// Section 1: what was run, in the input's words.
fn provenance(run: &ReportData, h: &mut String) {
    let mut prov: Rows = Vec::new();
    source_rows(run, &mut prov);
    model_row(run, &mut prov);
    member_rows(run, &mut prov);
    limit_row(run, &mut prov);
    sample_row(run, &mut prov);
    swept_rows(run, &mut prov);
    failure_rows(run, &mut prov);
    let _ = write!(h, "<h2 id=\"run\">What was run</h2><table id=\"provenance\">");
    for (k, v) in &prov {
        let _ = write!(h, "<tr><th class=\"l\">{}</th><td class=\"l\">{}</td></tr>", esc(k), esc(v));
    }
    let _ = write!(h, "</table>");
}

impl ReportData<'_> {
    /// The manifest's (else limits.parquet's) entry `k`.
    fn recorded(&self, k: &str) -> Option<&str> {
        self.manifest[k].as_str().or(self.lim_kv.get(k).map(|s| s.as_str()))
    }

    /// The sweep's value of dotted key `k` as the input spells it: the
    /// manifest's record, else (a `limit` directory) the sweep file's.
    fn sweep_word(&self, k: &str) -> Option<String> {
        let described = if self.manifest_found { None } else { self.facts().map(|f| &f.described) };
        self.manifest["sweep"][k]
            .as_str()
            .map(str::to_string)
            .or_else(|| described.and_then(|d| d.get(k).cloned()))
            .map(|v| v.trim_matches('"').to_string())
    }

    /// The summary if it has rows, else the limits.
    fn primary(&self) -> &Cols {
        if self.sum.rows > 0 {
            &self.sum
        } else {
            &self.lim
        }
    }
}

/// The sweep file, its hash, the program's version and the run's dates.
fn source_rows(run: &ReportData, prov: &mut Rows) {
    let manifest = &run.manifest;
    prov.push(("sweep file".into(), run.named.clone().unwrap_or_else(|| "—".into())));
    prov.push((
        "sweep file now".into(),
        match &run.file {
            SweepFile::Same { path, .. } => {
                format!("{} (unchanged: it hashes as the results' sweep_hash)", path.display())
            }
            _ => run.file_note.clone().unwrap_or_else(|| "—".into()),
        },
    ));
    prov.push(("sweep hash".into(), run.hash.clone().unwrap_or_else(|| "—".into())));
    prov.push(("bumpsweep version".into(), run.recorded("bumpsweep_version").unwrap_or("—").into()));
    if run.manifest_found {
        prov.push((
            "run".into(),
            format!(
                "started {}, {} ({})",
                manifest["started"].as_str().unwrap_or("—"),
                manifest["finished"].as_str().map_or("not finished".to_string(), |f| format!("finished {f}")),
                manifest["state"].as_str().unwrap_or("—")
            ),
        ));
    }
}

/// The solver options: the summary's own words, else the manifest's record
/// of them (without a manifest, the sweep file's) as the input spells them.
fn model_row(run: &ReportData, prov: &mut Rows) {
    let distinct_text = |k: &str| -> Option<String> {
        let d = run.sum.text.get(k)?.distinct();
        (!d.is_empty()).then(|| d.join(", "))
    };
    let from_file = run.facts().map(|f| f.options.clone());
    let options: BTreeMap<String, String> = run
        .recorded("model_options")
        .map(str::to_string)
        .or(from_file)
        .unwrap_or_default()
        .split_whitespace()
        .filter_map(|t| t.split_once('=').map(|(k, v)| (k.to_string(), v.to_string())))
        .collect();
    let mut model = Vec::new();
    for (key, col, o) in [
        ("solver.method", "method", "method"),
        ("solver.contact", "contact", "contact"),
        ("solver.moment", "moment_method", "moment"),
    ] {
        if let Some(v) = distinct_text(col).or(options.get(o).map(|v| input_word(v))) {
            model.push(format!("{key} = {v}"));
        }
    }
    for (o, key, unit) in [
        ("modes", "bridge.modes", ""),
        ("t_end", "solver.t_end", " s"),
        ("accel_cutoff_hz", "output.accel_cutoff_hz", " Hz"),
    ] {
        if let Some(v) = options.get(o) {
            model.push(format!("{key} = {v}{unit}"));
        }
    }
    if !model.is_empty() {
        prov.push(("model".into(), model.join(" · ")));
    }
}

/// The deck and the reported, followed and gauged members, and the vehicle.
fn member_rows(run: &ReportData, prov: &mut Rows) {
    if let Some(v) = run.sweep_word("deck.method") {
        prov.push(("deck.method (transverse distribution)".into(), v));
    }
    // The reported member: its swept values when `deck.girder` is an axis.
    let c = run.primary();
    if run.all_axes.iter().any(|a| a == "deck.girder") {
        let mut d: Vec<String> = (0..c.rows).map(|i| c.value("deck.girder", i)).collect();
        d.sort_by(|a, b| a.parse::<f64>().unwrap_or(0.0).total_cmp(&b.parse::<f64>().unwrap_or(0.0)));
        d.dedup();
        prov.push(("deck.girder (swept)".into(), d.join(", ")));
    } else if let Some(v) = run.sweep_word("deck.girder") {
        let what = if run.space { format!("{v} (the member under the summary's single-girder names)") } else { v };
        prov.push(("deck.girder".into(), what));
    }
    if let Some(g) = run.spec.as_ref().and_then(|s| s.girder.clone()) {
        prov.push(("limit.girder".into(), g));
    }
    // The gauged girders whose signal the useful height needs (`[limit] gauges`).
    let gauges: Vec<&str> = run.lim.text.get("gauges").map_or(Vec::new(), |v| v.distinct());
    match gauges.len() {
        0 => {}
        1 => prov.push(("limit.gauges".into(), format!("[{}]", gauges[0].replace(',', ", ")))),
        _ => prov.push((
            "limit.gauges".into(),
            format!(
                "by configuration (the row's girder unless given): {}",
                gauges.iter().map(|g| format!("[{}]", g.replace(',', ", "))).collect::<Vec<_>>().join(", ")
            ),
        )),
    }
    for (k, label) in [("vehicle.preset", "vehicle.preset"), ("bump.axles", "bump.axles (bumped)")] {
        if let Some(v) = run.sweep_word(k) {
            prov.push((label.into(), v));
        }
    }
    // How the obstacle lets the wheel go: it changes every answer (docs/model.md#roll-off).
    let release = match run.sweep_word("bump.release").as_deref() {
        Some("roll-off") => format!(
            "roll-off: the wheel rolls over the obstacle's edge at bump.speed = {} m/s (bump.tire_radius = {} m)",
            run.sweep_word("bump.speed").unwrap_or_else(|| "?".into()),
            run.sweep_word("bump.tire_radius").unwrap_or_else(|| "0.5".into())
        ),
        _ => "instant: the obstacle vanishes at t = 0+ (the paper's model)".into(),
    };
    prov.push(("bump.release".into(), release));
}

/// The limit search's criterion, basis and sensor threshold.
fn limit_row(run: &ReportData, prov: &mut Rows) {
    if run.lim.rows == 0 {
        return;
    }
    let mut l = format!(
        "criterion = {}, moment_basis = {} ({})",
        run.criterion,
        run.basis,
        if run.total() { "dead load + vehicle" } else { "the vehicle-induced moment alone, dead load not included" }
    );
    if let Some(sg) = &run.signal {
        let thr = if sg.is_strain() {
            format!("{{ strain = {:e} }} ({:.1} µε)", sg.value(), 1e6 * sg.value())
        } else {
            format!("{{ accel = {} }} (m/s²)", sg.value())
        };
        let _ = write!(
            l,
            ", min_signal = {thr}, signal_margin = {}, signal = \"{}\"",
            sg.margin,
            if run.bridge_mode { "bridge-mode" } else { "decay" }
        );
    }
    prov.push(("limit".into(), l));
}

/// How many scenarios, and the values of every swept parameter.
fn swept_rows(run: &ReportData, prov: &mut Rows) {
    let sum = &run.sum;
    if sum.rows > 0 {
        let ok = sum.text.get("status").map_or(0, |s| s.iter().filter(|x| *x == "ok").count());
        prov.push(("scenarios".into(), format!("{} in the results, {ok} solved, {} failed", sum.rows, sum.rows - ok)));
    }
    let c = run.primary();
    for a in &run.all_axes {
        let shown = match c.num.get(a) {
            Some(v) => {
                let mut d: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
                d.sort_by(f64::total_cmp);
                d.dedup();
                match d.len() {
                    0 => "—".into(),
                    1..=8 => d.iter().map(|x| fmt(*x)).collect::<Vec<_>>().join(", "),
                    n => format!("{n} values, {} … {}", fmt(d[0]), fmt(d[n - 1])),
                }
            }
            None => c.text.get(a).map_or(Vec::new(), |v| v.distinct()).join(", "),
        };
        match run.sampled.vars.contains(a) {
            true => prov.push((format!("sampled: {a}"), format!("{}; drawn: {shown}", run.distribution(a)))),
            false => prov.push((format!("swept: {a}"), shown)),
        }
    }
    if let Some(hs) = sum.num.get("bump_height_m") {
        let (lo, hi) = hs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |b, x| (b.0.min(*x), b.1.max(*x)));
        prov.push(("swept: bump.height".into(), format!("{} … {} cm", cm(lo), cm(hi))));
    }
}

/// The failures by kind, as `run` prints them: the five largest and what is left out.
fn failure_rows(run: &ReportData, prov: &mut Rows) {
    let mut failed = run.sum.text.get("status").into_iter().flat_map(|v| v.iter()).filter(|s| *s != "ok");
    let (kinds, more, in_more) = run.upstream.failure_kinds(&mut failed, 5);
    for (n, m) in kinds {
        prov.push(("failed".into(), format!("{n} × {m}")));
    }
    if more > 0 {
        prov.push((
            "failed".into(),
            format!("… and {more} more kind(s) ({in_more} scenario(s)); every message is in `status`"),
        ));
    }
}

/// Section 2: the height-selection table.
fn selection(run: &ReportData, h: &mut String) {
    let lim = &run.lim;
    if lim.rows == 0 {
        return;
    }
    if run.sampled.on {
        // One row per sample is no selection table: the answer over the samples is the robust section's.
        let _ = write!(
            h,
            "<h2 id=\"selection\">Height selection</h2><p class=\"note\" id=\"per-sample\">A sampled run: the {} \
             per-sample rows of the limit search (one per sample and configuration, with the sampled values under \
             their dotted names and the columns <code>sample</code>{}) are in limits.parquet, not on this page; the \
             answer over the samples is the robust section below.</p>",
            lim.rows,
            if lim.text.contains_key("sample_block") { ", <code>sample_block</code>" } else { "" }
        );
        return;
    }
    let _ = write!(
        h,
        "<h2 id=\"selection\">Height selection</h2><p class=\"note\">Limit: the least height at which the \
         criterion ({}) reaches its target, on the basis <b>{}</b>. Useful: the least height whose {} \
         reaches the sensor threshold. Recommended: the least height with {} that signal, \
         capped by the limit less its margin, the lift-off onset and the practical maximum; <i>by</i> names \
         what decided it.</p><table id=\"selection-table\"><thead><tr>",
        esc(&run.criterion),
        if run.total() {
            "dead load + vehicle (moment_basis = \"total\")"
        } else {
            "vehicle only (moment_basis = \"vehicle\"): the dead load is not counted"
        },
        if run.bridge_mode {
            "bridge-mode signal — the amplitude of the loaded bridge's first mode in the strain at touchdown \
             (signal = \"bridge-mode\"), not the truck's bounce —"
        } else {
            "free-decay signal — the largest excursion of the strain from its final static value after touchdown \
             (signal = \"decay\"), not the peak strain —"
        },
        run.signal.as_ref().map_or("twice".to_string(), |s| format!("{}×", s.margin)),
    );
    for a in &run.axes {
        let _ = write!(h, "<th>{}</th>", esc(a));
    }
    let girder_cols: Vec<(&str, &str)> = [("governing_girder", "governing girder"), ("signal_girder", "signal girder")]
        .into_iter()
        .filter(|(k, _)| lim.has(k))
        .collect();
    for (_, t) in &girder_cols {
        let _ = write!(h, "<th>{t}</th>");
    }
    let _ = write!(
        h,
        "<th>limit cm</th><th>useful cm</th><th>lift-off cm</th><th>recommended cm</th><th>by</th>\
         <th>range cm</th><th>status, in words</th></tr></thead><tbody>"
    );
    for c in run.configs.iter().filter(|c| c.lim.is_some()).take(MAX_TABLE_ROWS) {
        let r = c.lim.unwrap_or(0);
        let _ = write!(h, "<tr class=\"config\">");
        for (_, v) in &c.label {
            let _ = write!(h, "<td>{}</td>", esc(v));
        }
        for (k, _) in &girder_cols {
            let _ = write!(h, "<td>{}</td>", fmt(lim.f(k, r)));
        }
        let by = lim.s("recommended_by", r);
        let _ = write!(
            h,
            "<td>{}</td><td>{}</td><td>{}</td><td><b>{}</b></td><td class=\"l\">{}</td><td>{}–{}</td><td class=\"s\">{}</td></tr>",
            cm(lim.f("limit_height_m", r)),
            cm(lim.f("min_useful_height_m", r)),
            cm(lim.f("liftoff_onset_m", r)),
            cm(lim.f("recommended_height_m", r)),
            esc(by.split(':').next().unwrap_or("")),
            cm(lim.f("recommended_min_m", r)),
            cm(lim.f("recommended_max_m", r)),
            esc(&explain(lim.s("status", r), by))
        );
    }
    let _ = write!(h, "</tbody></table>");
    if lim.rows > MAX_TABLE_ROWS {
        let _ = write!(
            h,
            "<p class=\"note\">The first {MAX_TABLE_ROWS} of {} configurations; all of them are in limits.parquet \
             (scripts/recipes/height_selection.sql).</p>",
            lim.rows
        );
    }
}

/// Section 3: the signal against the height: the figure that decides most answers.
fn signal_section(run: &ReportData, page: &mut Page) -> Result<()> {
    let (col, _, unit) = run.signal_column();
    if run.sum.rows == 0 || !(run.sum.has(col) || run.gir.has(col)) {
        return Ok(());
    }
    let what = match col {
        "peak_accel_m_s2" => {
            "the free-decay signal (signal = \"decay\"): the largest acceleration (m/s²) from touchdown on"
        }
        "bridge_mode_accel_amplitude_m_s2" => {
            "the bridge-mode signal (signal = \"bridge-mode\"): the amplitude of the loaded bridge's first mode \
             in the acceleration (m/s²) at touchdown"
        }
        "bridge_mode_strain_amplitude" => {
            "the bridge-mode signal (signal = \"bridge-mode\"): the amplitude of the loaded bridge's first mode \
             in the bottom-fibre strain (µε) at touchdown, not the truck's bounce"
        }
        _ => {
            "the free-decay signal (signal = \"decay\"): the largest excursion of the bottom-fibre strain from its \
             final static value (µε) from touchdown on"
        }
    };
    let how = match &run.signal {
        Some(s) => format!(
            "The useful height is where the curve crosses the threshold ({} {unit}), the recommended height where it \
             crosses {}× the threshold, unless a cap (the limit less its margin, the lift-off onset, max_height) \
             comes first. Logarithmic scale, so that both crossings show.",
            fmt(run.signal_column().1 * s.value()),
            s.margin
        ),
        None => {
            "No sensor threshold (<code>[limit] min_signal</code>) is known for this directory: no threshold lines."
                .into()
        }
    };
    let _ = write!(
        page.html,
        "<h2 id=\"signal\">{} signal against obstacle height</h2><p class=\"note\">The signal the limit search \
         judged — {what} — against the obstacle height, on the girder whose signal the limit search judged (named \
         on each panel's axis). {how}</p>",
        run.signal_name()
    );
    let lv: Vec<(&str, (u8, u8, u8), Dash)> = if run.signal.is_some() {
        vec![("sensor threshold", USEFUL, Dash::Dotted), ("threshold × signal_margin", REC, Dash::Dotted)]
    } else {
        Vec::new()
    };
    page.html.push_str(&marker_legend(!page.many, &lv));
    page.grid("signal-grid");
    for (g, cs) in run.groups().into_iter().take(MAX_PANELS) {
        page.heading(&g);
        if page.many {
            let per: Vec<Vec<(f64, f64)>> =
                cs.iter().map(|c| curve(&run.heights(c), run.signal_of(c, run.signal_girder(c)).0)).collect();
            let title = if g.is_empty() { "every configuration".to_string() } else { g.clone() };
            let ylabel = format!("{} signal ({unit}, log)", run.signal_name().to_lowercase());
            let mut fig = Figure::new(title, "obstacle height (cm)", ylabel, envelope("signal", &per));
            fig.levels = run.signal_levels(false);
            fig.log_y = true;
            page.envelope(fig, &g)?;
            continue;
        }
        for c in cs {
            let (ys, girder) = run.signal_of(c, run.signal_girder(c));
            let name = run.signal_name().to_lowercase();
            let ylabel = match girder {
                Some(gn) => format!("girder {gn} {name} signal ({unit}, log)"),
                None => format!("{name} signal ({unit}, log)"),
            };
            let series = vec![Series::new("signal", curve(&run.heights(c), ys)).colour(CURVE)];
            let mut fig = Figure::new(run.panel_title(c), "obstacle height (cm)", ylabel, series);
            fig.levels = run.signal_levels(false);
            fig.log_y = true;
            page.panel(fig, &run.marks(c), &run.panel_title(c))?;
        }
    }
    let _ = write!(page.html, "</div>");
    if run.sampled.on {
        let _ = write!(
            page.html,
            "<p class=\"note\">A sampled run: each panel shows the least, median and largest signal over the samples \
             (each sample a configuration){}; the robust heights are in the section above.</p>",
            run.by.as_deref().map_or(String::new(), |b| format!(" of one value of {b}"))
        );
    } else if page.many {
        let _ = write!(
            page.html,
            "<p class=\"note\">More than {MAX_PANELS} configurations: each panel shows the least, median and largest \
             signal of the configurations of one value of {} (at most {MAX_PANELS} panels); each configuration's heights are in the table.</p>",
            run.by.as_deref().unwrap_or("the axes")
        );
    }
    Ok(())
}

/// Section 4: the peak moment on the limit's basis against the height.
fn moment_section(run: &ReportData, page: &mut Page) -> Result<()> {
    if run.sum.rows == 0 {
        return Ok(());
    }
    let what = if run.total() { "dead load + vehicle" } else { "vehicle only" };
    let _ = write!(
        page.html,
        "<h2 id=\"peaks\">Peak moment on the limit's basis against obstacle height</h2><p class=\"note\">The peak \
         sagging moment at the section, <b>{what}</b> (moment_basis = \"{}\"), the basis the limit search compared \
         with its target (red line){}{}.</p>",
        run.basis,
        if run.criterion == "moment" { "" } else { "; the criterion is not the moment, so no target line is drawn" },
        if run.space {
            ", on the girder that governs the configuration's limit (named on each panel's axis)"
        } else {
            ""
        }
    );
    page.html.push_str(&marker_legend(!page.many, &[("target (design moment)", LIMIT, Dash::Solid)]));
    page.grid("peaks-grid");
    let target = |y: f64, label: String| Level { y, label, colour: LIMIT, dash: Dash::Solid };
    let mut assumed = false;
    for (g, cs) in run.groups().into_iter().take(MAX_PANELS) {
        page.heading(&g);
        if page.many {
            // Utilisations: the configurations of a panel may have different targets.
            let per: Vec<Vec<(f64, f64)>> = cs
                .iter()
                .map(|c| {
                    let (ys, d, a) = run.on_basis(c, run.moment_girder(c));
                    assumed |= a;
                    curve(&run.heights(c), ys.into_iter().map(|y| y / d).collect())
                })
                .collect();
            let title = if g.is_empty() { "every configuration".to_string() } else { g.clone() };
            let mut fig =
                Figure::new(title, "obstacle height (cm)", format!("{what} / target"), envelope("utilisation", &per));
            if run.criterion == "moment" {
                fig.levels = vec![target(1.0, "target".into())];
            }
            page.envelope(fig, &g)?;
            continue;
        }
        for c in cs {
            let gn = run.moment_girder(c);
            let (ys, d, a) = run.on_basis(c, gn);
            assumed |= a;
            let ylabel = match (run.space, gn) {
                (true, Some(gn)) => format!("girder {gn}, kN·m"),
                _ => format!("{what}, kN·m"),
            };
            let series =
                vec![Series::new("moment", curve(&run.heights(c), ys.iter().map(|y| y / 1e3).collect())).colour(CURVE)];
            let mut fig = Figure::new(run.panel_title(c), "obstacle height (cm)", ylabel, series);
            if run.criterion == "moment" && d.is_finite() {
                fig.levels = vec![target(d / 1e3, format!("target {:.0}", d / 1e3))];
            }
            page.panel(fig, &run.marks(c), &run.panel_title(c))?;
        }
    }
    let _ = write!(page.html, "</div>");
    if assumed {
        let _ = write!(
            page.html,
            "<p class=\"note\">The dead-load moment of a governing girder other than deck.girder is not in this \
             directory and the sweep file is not at hand: deck.girder's dead load was added instead.</p>"
        );
    }
    Ok(())
}

/// Section 5, the space model: every girder's utilisation and signal, and the governing girder.
fn girders_section(run: &ReportData, page: &mut Page) -> Result<()> {
    if !(run.space && run.gir.rows > 0 && run.sum.rows > 0) {
        return Ok(());
    }
    let mut members: Vec<u32> = run
        .gir
        .num
        .get("girder")
        .map_or(Vec::new(), |v| v.iter().filter(|x| x.is_finite()).map(|x| *x as u32).collect());
    members.sort();
    members.dedup();
    let _ = write!(
        page.html,
        "<h2 id=\"girders\">Every girder (the space model)</h2><p class=\"note\">Each girder's peak moment on the \
         limit's basis ({}) over its own design moment, against the obstacle height, from DIR/girders/: a girder \
         reaches its target at 1. The thick line is the girder that governs the configuration's limit. The table \
         gives each girder's utilisation at the recommended height (interpolated between the swept heights; the \
         largest in bold).</p>",
        if run.total() { "dead load + vehicle" } else { "vehicle only" }
    );
    let _ = write!(page.html, "<div class=\"legend\">");
    for g in &members {
        let (c, d) = plot::style_of(*g as usize - 1);
        let _ = write!(page.html, "<span>{} girder {g}</span>", swatch(c, d));
    }
    let _ = write!(page.html, "</div>");
    girder_utilisations(run, page, &members)?;
    girder_signals(run, page, &members)
}

/// Every girder's utilisation against the height (a panel per configuration) and at the recommended height (a table).
fn girder_utilisations(run: &ReportData, page: &mut Page, members: &[u32]) -> Result<()> {
    let mut table = String::from("<table id=\"girder-table\"><thead><tr>");
    for a in &run.axes {
        let _ = write!(table, "<th>{}</th>", esc(a));
    }
    let _ = write!(table, "<th>governing girder</th><th>at h cm</th>");
    for g in members {
        let _ = write!(table, "<th>girder {g}</th>");
    }
    let _ = write!(table, "</tr></thead><tbody>");
    page.grid("girders-grid");
    let mut rows = 0;
    'groups: for (gname, cs) in run.groups() {
        page.heading(&gname);
        for c in cs {
            if rows == MAX_TABLE_ROWS {
                break 'groups;
            }
            rows += 1;
            let fig = girder_row(run, c, members, &mut table);
            if !page.many {
                page.panel(fig, &run.marks(c), &run.panel_title(c))?;
            }
        }
    }
    let _ = write!(page.html, "</div>");
    if page.many {
        let _ = write!(
            page.html,
            "<p class=\"note\">More than {MAX_PANELS} configurations: the table only (its first {MAX_TABLE_ROWS} rows).</p>"
        );
    }
    let _ = write!(table, "</tbody></table>");
    page.html.push_str(&table);
    Ok(())
}

/// Configuration `c`'s row of the girder table, and its panel: each member's utilisation against the height.
fn girder_row(run: &ReportData, c: &Config, members: &[u32], table: &mut String) -> Figure {
    let gov = run.moment_girder(c);
    let xs = run.heights(c);
    let m = run.marks(c);
    let at = if m.recommended.is_finite() { 100.0 * m.recommended } else { f64::NAN };
    let mut series = Vec::new();
    let mut utilisation = Vec::new();
    for g in members {
        let (ys, d, _) = run.on_basis(c, Some(*g));
        let pts = curve(&xs, ys.into_iter().map(|y| y / d).collect());
        utilisation.push(plot::interpolate(&pts, at).unwrap_or(f64::NAN));
        series.push(Series::new(format!("girder {g}"), pts).slot(*g as usize - 1).width(if Some(*g) == gov {
            3
        } else {
            1
        }));
    }
    let _ = write!(table, "<tr class=\"girder-row\">");
    for (_, v) in &c.label {
        let _ = write!(table, "<td>{}</td>", esc(v));
    }
    let best = utilisation.iter().copied().filter(|v| v.is_finite()).fold(f64::NEG_INFINITY, f64::max);
    let _ = write!(table, "<td>{}</td><td>{}</td>", gov.map_or("—".into(), |g| g.to_string()), cm(at / 100.0));
    for v in &utilisation {
        let _ = match (v.is_finite(), *v == best) {
            (true, true) => write!(table, "<td><b>{v:.2}</b></td>"),
            (true, false) => write!(table, "<td>{v:.2}</td>"),
            _ => write!(table, "<td>—</td>"),
        };
    }
    let _ = write!(table, "</tr>");
    let title = format!("{} — girder {} governs", run.panel_title(c), gov.map_or("—".into(), |g| g.to_string()));
    let mut fig = Figure::new(title, "obstacle height (cm)", "moment / design", series);
    if run.criterion == "moment" {
        fig.levels = vec![Level { y: 1.0, label: "target".into(), colour: LIMIT, dash: Dash::Solid }];
    }
    fig
}

/// Every girder's signal against the height, a panel per configuration (not for envelopes).
fn girder_signals(run: &ReportData, page: &mut Page, members: &[u32]) -> Result<()> {
    let (col, scale, unit) = run.signal_column();
    if !run.gir.has(col) || page.many {
        return Ok(());
    }
    let _ = write!(page.html, "<h3 id=\"girder-signals\">Every girder's signal</h3>");
    page.grid("girder-signal-grid");
    for (c, gname) in run
        .groups()
        .into_iter()
        .flat_map(|(g, cs)| cs.into_iter().enumerate().map(move |(i, c)| (c, (i == 0).then(|| g.clone()))))
    {
        if let Some(g) = gname {
            page.heading(&g);
        }
        let xs = run.heights(c);
        let sg = run.signal_girder(c);
        let series = members
            .iter()
            .map(|g| {
                let ys =
                    c.rows.iter().map(|&r| run.member(r, *g).map_or(f64::NAN, |j| scale * run.gir.f(col, j))).collect();
                Series::new(format!("girder {g}"), curve(&xs, ys)).slot(*g as usize - 1).width(if Some(*g) == sg {
                    3
                } else {
                    1
                })
            })
            .collect();
        let mut fig = Figure::new(run.panel_title(c), "obstacle height (cm)", format!("signal ({unit}, log)"), series);
        fig.levels = run.signal_levels(true);
        fig.log_y = true;
        page.panel(fig, &run.marks(c), &run.panel_title(c))?;
    }
    let _ = write!(page.html, "</div>");
    Ok(())
}

/// An SVG sample of a line's colour and stroke, for an HTML legend.
fn swatch(c: (u8, u8, u8), dash: Dash) -> String {
    let da = match dash {
        Dash::Solid => "",
        Dash::Dashed => " stroke-dasharray=\"6 4\"",
        Dash::Dotted => " stroke-dasharray=\"2 3\"",
    };
    format!(
        "<svg width=\"26\" height=\"10\"><line x1=\"0\" y1=\"5\" x2=\"26\" y2=\"5\" stroke=\"{}\" stroke-width=\"2\"{da}/></svg>",
        hex(c)
    )
}

/// Section 6: the limit-height map over the first two varying axes.
fn map_section(run: &ReportData, page: &mut Page) {
    let lim = &run.lim;
    if lim.rows == 0 || run.axes.len() < 2 {
        return;
    }
    let varying: Vec<&String> = run
        .axes
        .iter()
        .filter(|a| {
            let mut v: Vec<String> = (0..lim.rows).map(|i| lim.value(a, i)).collect();
            v.sort();
            v.dedup();
            v.len() > 1
        })
        .collect();
    if varying.len() < 2 {
        return;
    }
    let (ax, ay) = (varying[0], varying[1]);
    let mut cell: BTreeMap<(String, String), f64> = BTreeMap::new();
    for i in 0..lim.rows {
        let v = lim.f("limit_height_m", i);
        let e = cell.entry((lim.value(ax, i), lim.value(ay, i))).or_insert(f64::INFINITY);
        if v.is_finite() {
            *e = e.min(v);
        }
    }
    let s = map_svg(ax, ay, &cell);
    page.figures += 1;
    let _ = write!(
        page.html,
        "<h2 id=\"map\">Limit height map</h2><figure class=\"fig\">{s}<figcaption>Limit height (cm) over {} and {}; \
         where other axes vary too, each cell shows the least limit over them (the governing case). Grey: not \
         reached in the searched heights.</figcaption></figure>",
        esc(ax),
        esc(ay)
    );
}

/// The map as SVG: a cell per (x, y) value pair coloured by its limit height (m), labelled in cm.
fn map_svg(ax: &str, ay: &str, cell: &BTreeMap<(String, String), f64>) -> String {
    // Numbers in numeric order, text in the letters' (and each value once).
    let ordered = |mut v: Vec<String>| {
        if v.iter().all(|s| s.parse::<f64>().is_ok()) {
            v.sort_by(|a, b| a.parse::<f64>().unwrap_or(0.0).total_cmp(&b.parse::<f64>().unwrap_or(0.0)));
        } else {
            v.sort();
        }
        v.dedup();
        v
    };
    let xs = ordered(cell.keys().map(|k| k.0.clone()).collect());
    let ys = ordered(cell.keys().map(|k| k.1.clone()).collect());
    let vals: Vec<f64> = cell.values().copied().filter(|v| v.is_finite()).collect();
    let (lo, hi) = vals.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |m, x| (m.0.min(*x), m.1.max(*x)));
    let (cw, ch, l, t) = (90.0, 34.0, 150.0, 40.0);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" font-family=\"sans-serif\" font-size=\"12\">",
        l + cw * xs.len() as f64 + 20.0,
        t + ch * ys.len() as f64 + 50.0
    );
    for (j, y) in ys.iter().enumerate() {
        let ty = t + ch * j as f64;
        let _ =
            write!(s, "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>", l - 6.0, ty + ch / 2.0 + 4.0, esc(y));
        for (i, x) in xs.iter().enumerate() {
            let v = cell.get(&(x.clone(), y.clone())).copied().unwrap_or(f64::NAN);
            let (fill, label) = if v.is_finite() {
                let u = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
                // Low limits (red) to high limits (green).
                (format!("rgb({},{},{})", (230.0 - 150.0 * u) as u8, (90.0 + 130.0 * u) as u8, 90), cm(v))
            } else {
                ("#dddddd".to_string(), "not reached".to_string())
            };
            let tx = l + cw * i as f64;
            let _ = write!(
                s,
                "<rect class=\"cell\" x=\"{tx}\" y=\"{ty}\" width=\"{cw}\" height=\"{ch}\" fill=\"{fill}\" stroke=\"white\"/>\
                 <text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{label}</text>",
                tx + cw / 2.0,
                ty + ch / 2.0 + 4.0
            );
        }
    }
    for (i, x) in xs.iter().enumerate() {
        let _ = write!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
            l + cw * i as f64 + cw / 2.0,
            t - 8.0,
            esc(x)
        );
    }
    let _ = write!(
        s,
        "<text x=\"{}\" y=\"18\" text-anchor=\"middle\" font-size=\"13\">{} →</text><text x=\"10\" y=\"{}\" font-size=\"13\">{} ↓</text></svg>",
        l + cw * xs.len() as f64 / 2.0,
        esc(ax),
        t + ch * ys.len() as f64 + 30.0,
        esc(ay)
    );
    s
}

/// Section 7, the time histories at the recommended heights: the run's own,
/// else recomputed from the sweep file only when it still hashes as the run's.
fn histories_section(run: &ReportData, page: &mut Page) -> Result<()> {
    let lim = &run.lim;
    let with_rec: Vec<&Config> =
        run.configs.iter().filter(|c| c.lim.is_some_and(|i| lim.f("recommended_height_m", i).is_finite())).collect();
    if with_rec.is_empty() {
        return Ok(());
    }
    let _ = write!(page.html, "<h2 id=\"histories\">Time histories at the recommended heights</h2>");
    let own = !run.history_parts.is_empty();
    let recompute = run.facts().is_some() && run.inputs_agree;
    if !(own || recompute) {
        let why = run
            .file_note
            .clone()
            .unwrap_or_else(|| "limits.parquet and the run come from different versions of the sweep".to_string());
        let _ = write!(
            page.html,
            "<p class=\"warn\" id=\"histories-left-out\">Time histories left out: {}. Recomputed, they would show \
             another sweep than the one whose results are above. Keep the run's own histories with <code>bumpsweep \
             run … --histories</code>, or restore the sweep file.</p>",
            esc(&why)
        );
        return Ok(());
    }
    let _ = write!(
        page.html,
        "<p class=\"note\">{}</p>",
        if own {
            "From DIR/histories (the run's own, `run --histories`), at the swept height nearest each recommended height."
        } else {
            "Recomputed at each recommended height from the sweep file, which hashes as the run's (unchanged)."
        }
    );
    for c in with_rec.iter().take(MAX_HISTORIES) {
        history_figure(run, page, c)?;
    }
    if with_rec.len() > MAX_HISTORIES {
        let _ = write!(
            page.html,
            "<p class=\"note\">The first {MAX_HISTORIES} of {} configurations are shown.</p>",
            with_rec.len()
        );
    }
    Ok(())
}

/// The time history of configuration `c` at its recommended height: the vehicle moment, whole and its first seconds.
fn history_figure(run: &ReportData, page: &mut Page, c: &Config) -> Result<()> {
    let fig_err = |m: String| Error::Output { path: run.dir.clone(), message: m };
    let lim = &run.lim;
    let rec = c.lim.map_or(f64::NAN, |i| lim.f("recommended_height_m", i));
    let label: Vec<String> = c.label.iter().map(|(k, v)| format!("{k} = {v}")).collect();
    let Some((trace, at, how)) = run.history(c, rec)? else {
        let _ = write!(page.html, "<p class=\"note\">No history for {}.</p>", esc(&label.join(", ")));
        return Ok(());
    };
    // The governing girder's moment where the history has it (the space model), else the section's.
    let gn = run.moment_girder(c).filter(|_| run.space);
    let col = gn.map(|g| format!("moment_{g}_Nm")).filter(|n| trace.cols.iter().any(|(k, _)| k == n));
    let name = col.clone().unwrap_or_else(|| "moment_Nm".into());
    let Some((_, m)) = trace.cols.iter().find(|(k, _)| *k == name) else { return Ok(()) };
    let points: Vec<(f64, f64)> = trace.t.iter().zip(m).map(|(t, m)| (*t, m / 1e3)).collect();
    let who = match (&col, gn) {
        (Some(_), Some(g)) => format!("girder {g} (governing)"),
        _ => run.summary_girder(c).map_or("the girder".into(), |g| format!("girder {g}")),
    };
    let bands: Vec<Band> = plot::stage_bands(&trace.t, &trace.stage);
    // Stage III from the first sample on: it began at t = 0+ (the samples start one step later).
    let touchdown = match trace.stage.first() {
        Some(s) if *s >= 3.0 => 0.0,
        _ => trace.t.iter().zip(&trace.stage).find(|(_, s)| **s >= 3.0).map_or(0.0, |(t, _)| *t),
    };
    let peak = points.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    let title = if label.is_empty() {
        format!("h = {} cm ({how})", cm(at))
    } else {
        format!("h = {} cm ({how}), with {}", cm(at), label.join(", "))
    };
    let curve = vec![Series::new("moment", points).colour(CURVE)];
    let mut whole = Figure::new(format!("{who}: {title}"), "t (s)", "vehicle moment (kN·m)", curve.clone());
    whole.bands = bands.clone();
    whole.legend = false;
    whole.size = (760, 420);
    // The drop and the first rebounds, magnified: at a 5 s scale Stage II is a few pixels wide.
    let zoom = (touchdown + 0.4).max(0.5).min(trace.t.last().copied().unwrap_or(1.0));
    let mut near = Figure::new(format!("the first {zoom:.2} s"), "t (s)", "kN·m", curve);
    near.bands = bands;
    near.x_range = Some((0.0, zoom));
    near.legend = false;
    near.size = (440, 420);
    let svg = whole.svg().map_err(fig_err)? + &near.svg().map_err(fig_err)?;
    page.figures += 1;
    let _ = write!(
        page.html,
        "<figure class=\"fig history\">{svg}<figcaption>Vehicle-induced moment of {who} at the section (what the \
         gauges record), {how} at h = {} cm (recommended {} cm): peak {peak:.1} kN·m, touchdown {touchdown:.3} \
         s{}. Shaded: Stage II (wheel falling) and Stage III (coupled free decay).</figcaption></figure>",
        cm(at),
        cm(rec),
        if touchdown == 0.0 { " (the tire never left the deck: no Stage II)" } else { "" }
    );
    Ok(())
}

/// The history of scenario `id` from the run's `histories/` parts (named
/// `part-{first}-{end}` by the ids they hold, end exclusive).
fn read_history(parts: &[PathBuf], id: u64) -> Result<Option<Trace>> {
    let holds = |p: &PathBuf| -> bool {
        let n = p.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
        let mut it = n.trim_start_matches("part-").split('-').map(|x| x.parse::<u64>().ok());
        match (it.next().flatten(), it.next().flatten()) {
            (Some(a), Some(b)) => a <= id && id < b,
            _ => true,
        }
    };
    for p in parts.iter().filter(|p| holds(p)) {
        let c = read(std::slice::from_ref(p), &|_| true)?;
        let rows: Vec<usize> = (0..c.rows).filter(|&i| c.f("scenario_id", i) as u64 == id).collect();
        if rows.is_empty() {
            continue;
        }
        let pick = |k: &str| rows.iter().map(|&i| c.f(k, i)).collect::<Vec<f64>>();
        let cols = c
            .num
            .keys()
            .filter(|k| !["scenario_id", "t_s", "stage"].contains(&k.as_str()))
            .map(|k| (k.clone(), pick(k)))
            .collect();
        return Ok(Some(Trace { t: pick("t_s"), stage: pick("stage"), cols }));
    }
    Ok(None)
}

/// What a sampled run (a sweep with `[sample]`) adds to the directory.
#[derive(Default)]
struct Sampled {
    /// The run or its limit search is sampled (a `sample` column, or DIR/robust.parquet).
    on: bool,
    /// DIR/robust.parquet (one row per configuration of the other axes) and its key-value metadata.
    robust: Cols,
    robust_kv: BTreeMap<String, String>,
    /// DIR/sensitivity.parquet (a `saltelli` run's Sobol' indices).
    sens: Cols,
    /// The sampled variables' dotted keys.
    vars: Vec<String>,
    /// The sweep's `sample.*` entries in the input's words (dotted key → value).
    words: BTreeMap<String, String>,
}

impl Sampled {
    fn read(dir: &Path, manifest: &serde_json::Value, file: &SweepFile, sum: &Cols, lim: &Cols) -> Result<Sampled> {
        let read_one = |name: &str| -> Result<(Cols, BTreeMap<String, String>)> {
            let p = dir.join(name);
            if !p.exists() {
                return Ok((Cols::default(), BTreeMap::new()));
            }
            Ok((read(std::slice::from_ref(&p), &|_| true)?, key_values(&p)))
        };
        let (robust, robust_kv) = read_one("robust.parquet")?;
        let (sens, _) = read_one("sensitivity.parquet")?;
        // The sweep's words: the manifest's record, else (a `limit` directory) the unchanged sweep file's.
        let mut words: BTreeMap<String, String> = serde_json::from_value(manifest["sweep"].clone()).unwrap_or_default();
        if words.is_empty() {
            if let SweepFile::Same { facts, .. } = file {
                words = facts.described.clone();
            }
        }
        words.retain(|k, _| k.starts_with("sample."));
        for v in words.values_mut() {
            *v = v.trim_matches('"').to_string();
        }
        let mut vars: Vec<String> = words
            .keys()
            .filter_map(|k| k.strip_prefix("sample.vars.")?.rsplit_once('.').map(|(v, _)| v.to_string()))
            .collect();
        if vars.is_empty() && robust.rows > 0 {
            // No record of the sample: the per-sample columns that are no axis of robust.parquet.
            let axes: Vec<&String> = swept_keys(&robust).collect();
            vars = swept_keys(lim).filter(|k| !axes.contains(k)).cloned().collect();
        }
        vars.sort();
        vars.dedup();
        let on = robust.rows > 0 || lim.num.contains_key("sample") || sum.num.contains_key("sample");
        Ok(Sampled { on, robust, robust_kv, sens, vars, words })
    }
}

impl ReportData<'_> {
    /// A sampled variable's distribution in the input's words: "normal: mean = 4000000.0, cv = 0.15, min = 2000000.0".
    fn distribution(&self, var: &str) -> String {
        let prefix = format!("sample.vars.{var}.");
        let fields: Vec<(&str, &String)> =
            self.sampled.words.iter().filter_map(|(k, v)| Some((k.strip_prefix(&prefix)?, v))).collect();
        let dist = fields.iter().find(|(k, _)| *k == "dist").map_or("distribution not recorded", |(_, v)| v.as_str());
        let rest: Vec<String> =
            fields.iter().filter(|(k, _)| *k != "dist").map(|(k, v)| format!("{k} = {v}")).collect();
        if rest.is_empty() {
            dist.to_string()
        } else {
            format!("{dist}: {}", rest.join(", "))
        }
    }

    /// How many distinct obstacle heights the summary has.
    fn swept_heights(&self) -> usize {
        let mut h: Vec<u64> =
            self.sum.num.get("bump_height_m").map_or(Vec::new(), |v| v.iter().map(|x| x.to_bits()).collect());
        h.sort_unstable();
        h.dedup();
        h.len()
    }

    /// The limit search's bracket (m), from limits.parquet's record of the specification.
    fn bracket(&self) -> Option<(f64, f64)> {
        let limit = self.spec.as_ref().map(|s| s.written.clone()).or(self.lim_kv.get("limit").cloned())?;
        let lo = number_after(&limit, "bracket: (")?;
        let rest = &limit[limit.find("bracket: (")?..];
        Some((lo, number_after(rest, ", ")?))
    }

    /// The per-sample rows of robust.parquet's row `i`: the limits rows of its
    /// configuration that its quantiles are over (a `saltelli` design's A and
    /// B blocks; the AB rows repeat their values; failed searches left out
    /// where limits.parquet flags them, `search_failed`).
    fn samples_of(&self, i: usize) -> Vec<usize> {
        let robust = &self.sampled.robust;
        let axes: Vec<&String> = swept_keys(robust).collect();
        let lim = &self.lim;
        let blocks = lim.text.contains_key("sample_block");
        (0..lim.rows)
            .filter(|&j| axes.iter().all(|k| lim.key(k, j) == robust.key(k, i)))
            .filter(|&j| !blocks || matches!(lim.s("sample_block", j), "A" | "B"))
            // A failed search has no heights: left out of the quantiles, as robust.parquet's `failed_samples`.
            .filter(|&j| lim.f("search_failed", j) != 1.0)
            .collect()
    }
}

/// The `[sample]` table in the input's words, and what the robust heights are over.
fn sample_row(run: &ReportData, prov: &mut Rows) {
    let w = &run.sampled.words;
    let parts: Vec<String> = ["count", "method", "seed", "design"]
        .iter()
        .filter_map(|k| w.get(&format!("sample.{k}")).map(|v| format!("{k} = {v}")))
        .collect();
    let mut line = parts.join(", ");
    if let Some(d) = run.sampled.robust_kv.get("sample") {
        line = if line.is_empty() { d.clone() } else { format!("{line} — {d}") };
    }
    if !line.is_empty() {
        prov.push(("sample".into(), line));
    }
    if let Some(c) = run.sampled.robust_kv.get("confidence") {
        prov.push((
            "robust heights".into(),
            format!(
                "confidence = {c}: quantiles over the samples as order statistics, with distribution-free 95 % \
                 bounds (DIR/robust.parquet)"
            ),
        ));
    }
}

/// What a sampled run's page leaves out, and where it is.
fn sampled_note(run: &ReportData, h: &mut String) {
    let _ = write!(
        h,
        "<h2 id=\"per-sample-figures\">Per-configuration figures</h2><p class=\"note\">A sampled run: every sample \
         is a configuration of its own, so the per-girder panels, the limit-height map and the time histories are \
         left out (one per sample would be {} of them).{} Every sample's rows are in limits.parquet{}; a sample's history: \
         <code>bumpsweep simulate</code> with its values.</p>",
        run.configs.len(),
        match (run.sum.rows > 0, &run.by) {
            (false, _) => String::new(),
            (true, _) if run.swept_heights() < 2 => {
                " The summary has one obstacle height: no curve against the height to draw.".to_string()
            }
            (true, None) => " The signal and moment figures above show the least, median and largest over the samples."
                .to_string(),
            (true, Some(b)) => format!(
                " The signal and moment figures above show the least, median and largest over the samples per value \
                 of {b}."
            ),
        },
        if run.sum.rows > 0 { " and DIR/summary/ (column sample)" } else { "" }
    );
}

/// A quantile's height in cm: "—" not applicable, "beyond the bracket" (+∞), "below the bracket" (−∞).
fn quantile_cm(v: f64) -> String {
    if v == f64::INFINITY {
        "beyond the bracket".into()
    } else if v == f64::NEG_INFINITY {
        "below the bracket".into()
    } else {
        cm(v)
    }
}

/// A share as a percentage for the page ("1.6 %", "0 %").
fn percent(p: f64) -> String {
    if !p.is_finite() {
        "—".into()
    } else if p == 0.0 || p >= 0.1 || (100.0 * p - (100.0 * p).round()).abs() < 1e-9 {
        format!("{:.0} %", 100.0 * p)
    } else {
        format!("{:.1} %", 100.0 * p)
    }
}

/// One distribution of the robust section: the limits column, robust.parquet's
/// column prefix, its name, its colour, and whether its quantile is the low one (1 − c).
type Distribution = (&'static str, &'static str, &'static str, (u8, u8, u8), bool);
/// The three distributions the robust section draws.
const DISTRIBUTIONS: [Distribution; 3] = [
    ("limit_height_m", "limit_height", "limit height", LIMIT, true),
    ("liftoff_onset_m", "liftoff_onset", "lift-off onset", LIFTOFF, true),
    ("signal_height_m", "signal_height", "signal height", USEFUL, false),
];

/// Section: a sampled run's robust heights, per configuration of the other
/// axes: the answer in words, the quantiles with their bounds, and the
/// distributions over the samples with the robust recommended height.
fn robust_section(run: &ReportData, page: &mut Page) -> Result<()> {
    let robust = &run.sampled.robust;
    if robust.rows == 0 {
        return Ok(());
    }
    let c = robust.f("confidence", 0);
    let _ = write!(
        page.html,
        "<h2 id=\"robust\">Robust heights (sampled run)</h2><p class=\"note\">The truck is not known exactly: each \
         sample is one plausible truck (and bridge), each searched as a configuration of its own. The robust \
         recommended height is the single-configuration rule applied to quantiles over the samples: the height at \
         which {0} of the samples give {1} the sensor threshold, capped by the height {0} of them stay below the \
         target at (less the margin), the same for the lift-off onset, max_height and the bracket top. \
         [lo–hi]: distribution-free 95 % bounds of each quantile (order statistics). Each figure is the empirical \
         distribution function over the samples — the share of samples whose height is at or below x — so a \
         quantile is read where the curve crosses its level; samples beyond the bracket are counted, not drawn.</p>",
        percent(c),
        run.signal.as_ref().map_or("twice".to_string(), |s| format!("{}×", s.margin))
    );
    let axes: Vec<&String> = swept_keys(robust).collect();
    for i in 0..robust.rows {
        let label: Vec<String> = axes.iter().map(|k| format!("{k} = {}", robust.value(k, i))).collect();
        let label = label.join(", ");
        if !label.is_empty() {
            let _ = write!(page.html, "<h3>{}</h3>", esc(&label));
        }
        let _ = write!(
            page.html,
            "<p class=\"statement\" data-config=\"{}\"><b>{}</b></p>",
            esc(&label),
            esc(robust.s("statement", i))
        );
        robust_table(run, i, &mut page.html);
        let rows = run.samples_of(i);
        let _ = write!(
            page.html,
            "<div class=\"grid robust-grid\" style=\"grid-template-columns:repeat(auto-fill,620px)\">"
        );
        for d in DISTRIBUTIONS {
            distribution_figure(run, page, i, &rows, d, &label)?;
        }
        let _ = write!(page.html, "</div>");
    }
    Ok(())
}

/// Robust.parquet's row `i` as a table: each quantile with its bounds, the recommended height and the shares at it.
fn robust_table(run: &ReportData, i: usize, h: &mut String) {
    let r = &run.sampled.robust;
    let c = r.f("confidence", i);
    let _ = write!(
        h,
        "<table class=\"robust-table\"><thead><tr><th>height</th><th>quantile</th><th>value cm</th>\
         <th>95 % bounds cm</th></tr></thead><tbody>"
    );
    let quantities = [
        ("limit_height", "limit height", 1.0 - c),
        ("liftoff_onset", "lift-off onset", 1.0 - c),
        ("signal_height", "signal height", c),
        ("min_useful_height", "minimum useful height", c),
    ];
    for (k, name, p) in quantities {
        let v = r.f(&format!("{k}_q_m"), i);
        if v.is_nan() {
            let _ = write!(h, "<tr><td class=\"l\">{name}</td><td colspan=\"3\" class=\"l\">not applicable</td></tr>");
            continue;
        }
        let _ = write!(
            h,
            "<tr><td class=\"l\">{name}</td><td>{}</td><td><b>{}</b></td><td>{} – {}</td></tr>",
            percent(p),
            quantile_cm(v),
            quantile_cm(r.f(&format!("{k}_q_lo_m"), i)),
            quantile_cm(r.f(&format!("{k}_q_hi_m"), i))
        );
    }
    let failed = match r.f("failed_samples", i) {
        n if n > 0.0 => format!(", {} failed (left out of the quantiles; see status in limits.parquet)", fmt(n)),
        _ => String::new(),
    };
    if r.f("robust_recommended_height_m", i).is_finite() {
        let _ = write!(
            h,
            "</tbody></table><p class=\"note\">Robust recommended height <b>{} cm</b> (decided by {}); at it, {} of \
             the samples exceed the target, {} lift off, {} give the signal. {} sample(s){failed}.</p>",
            cm(r.f("robust_recommended_height_m", i)),
            esc(r.s("robust_recommended_by", i)),
            percent(r.f("p_exceed_at_recommended", i)),
            percent(r.f("p_liftoff_at_recommended", i)),
            percent(r.f("p_signal_at_recommended", i)),
            fmt(r.f("samples", i)),
        );
    } else {
        // No height: the reason alone (the shares at a height that does not exist mean nothing).
        let _ = write!(
            h,
            "</tbody></table><p class=\"note\">No robust recommended height ({}). {} sample(s){failed}.</p>",
            esc(r.s("robust_recommended_by", i)),
            fmt(r.f("samples", i)),
        );
    }
}

/// The empirical distribution function of `values` (finite, any order): the share at or below x, as steps.
fn ecdf(values: &[f64], n: usize) -> Vec<(f64, f64)> {
    let mut v: Vec<f64> = values.to_vec();
    v.sort_by(f64::total_cmp);
    let mut out = Vec::with_capacity(2 * v.len() + 1);
    for (k, x) in v.iter().enumerate() {
        out.push((*x, k as f64 / n as f64));
        out.push((*x, (k + 1) as f64 / n as f64));
    }
    out
}

/// One distribution over the samples of robust.parquet's row `i` (`rows`: its per-sample limits rows).
fn distribution_figure(
    run: &ReportData,
    page: &mut Page,
    i: usize,
    rows: &[usize],
    (col, key, name, colour, low): Distribution,
    label: &str,
) -> Result<()> {
    let r = &run.sampled.robust;
    let q = r.f(&format!("{key}_q_m"), i);
    if q.is_nan() || rows.is_empty() {
        return Ok(());
    }
    let c = r.f("confidence", i);
    let p = if low { 1.0 - c } else { c };
    let n = rows.len();
    let heights: Vec<f64> = rows.iter().map(|&j| 100.0 * run.lim.f(col, j)).collect();
    let inside: Vec<f64> = heights.iter().copied().filter(|x| x.is_finite()).collect();
    let beyond = n - inside.len();
    let rec = 100.0 * r.f("robust_recommended_height_m", i);
    let top = run.bracket().map_or("the bracket top".to_string(), |b| format!("the bracket top {} cm", cm(b.1)));
    let mut points = ecdf(&inside, n);
    let mut markers = Vec::new();
    if rec.is_finite() {
        let same = q.is_finite() && (100.0 * q - rec).abs() < 0.05;
        let l = if same { format!("recommended = quantile, {rec:.1} cm") } else { format!("recommended {rec:.1} cm") };
        markers.push(Marker { x: rec, label: l, colour: REC, dash: Dash::Solid, dots: false });
    }
    if q.is_finite() && markers.first().is_none_or(|m| !m.label.starts_with("recommended =")) {
        let l = format!("{} quantile {:.1} cm", percent(p), 100.0 * q);
        markers.push(Marker { x: 100.0 * q, label: l, colour, dash: Dash::Dashed, dots: false });
    }
    let xs = inside.iter().copied().chain(markers.iter().map(|m| m.x));
    let (mut lo, mut hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |b, x| (b.0.min(x), b.1.max(x)));
    if !lo.is_finite() {
        // No sample within the bracket and nothing marked: the bracket, where the share stays 0.
        (lo, hi) = run.bracket().map_or((0.0, 1.0), |b| (100.0 * b.0, 100.0 * b.1));
    }
    if let (true, Some(b)) = (beyond > 0, run.bracket()) {
        // The distribution is known up to the bracket top, where the samples beyond it begin.
        hi = hi.max(100.0 * b.1);
    }
    let pad = 0.05 * (hi - lo).max(0.2);
    // The curve from 0 at the left edge to its last step at the right edge
    // (below 1 by the share beyond the bracket).
    points.insert(0, (lo - pad, 0.0));
    let last = points.last().map_or(0.0, |p| p.1);
    points.push((hi + pad, last));
    let subtitle = match beyond {
        0 => format!("all {n} samples within the bracket"),
        b => format!("{b} of {n} beyond {top} (not reached in the bracket)"),
    };
    let mut fig = Figure::new(
        format!("{name}: distribution over {n} samples"),
        format!("{name} (cm)"),
        "share of samples at or below",
        vec![Series::new(name, points).colour(CURVE)],
    );
    fig.subtitle = subtitle;
    fig.markers = markers;
    fig.levels = vec![Level { y: p, label: percent(p), colour, dash: Dash::Dotted }];
    fig.size = (620, 330);
    fig.legend = false;
    fig.x_range = Some((lo - pad, hi + pad));
    let svg = fig.svg().map_err(|m| Error::Output { path: page.dir.clone(), message: m })?;
    let _ = write!(
        page.html,
        "<figure class=\"fig robust-fig\" data-quantity=\"{key}\" data-config=\"{}\" data-marks=\"{}\" \
         data-recommended-cm=\"{}\" data-samples=\"{n}\" data-beyond=\"{beyond}\">{svg}</figure>",
        esc(label),
        fig.markers
            .iter()
            .map(|m| if m.colour == REC { "recommended" } else { "quantile" })
            .collect::<Vec<_>>()
            .join(" "),
        if rec.is_finite() { format!("{rec:.4}") } else { String::new() }
    );
    page.figures += 1;
    Ok(())
}

/// The columns of sensitivity.parquet that are no configuration axis.
const SENSITIVITY_COLS: [&str; 7] = ["output", "parameter", "S1", "S1_conf", "ST", "ST_conf", "censored_share"];

/// Colours of the first-order (S1) and total (ST) bars.
const S1_COLOUR: (u8, u8, u8) = (0x21, 0x66, 0xac);
const ST_COLOUR: (u8, u8, u8) = (0xe0, 0x82, 0x14);

/// Section: which parameter matters — per output and configuration, the
/// first-order and total Sobol' indices of every sampled parameter as bars
/// with their bootstrap 95 % intervals.
fn sensitivity_section(run: &ReportData, page: &mut Page) {
    let s = &run.sampled.sens;
    if s.rows == 0 {
        return;
    }
    let cfg: Vec<String> =
        s.num.keys().chain(s.text.keys()).filter(|k| !SENSITIVITY_COLS.contains(&k.as_str())).cloned().collect();
    // Panels in order of appearance: (output, configuration in words) → rows.
    let mut panels: Vec<((String, String), Vec<usize>)> = Vec::new();
    for i in 0..s.rows {
        let words: Vec<String> = cfg
            .iter()
            // A limit output's rows have no height (null): no "at … cm".
            .filter(|k| s.f(k, i).is_finite() || !s.s(k, i).is_empty())
            .map(|k| {
                if k == "bump_height_m" {
                    format!("at {} cm", cm(s.f(k, i)))
                } else {
                    format!("{k} = {}", s.value(k, i))
                }
            })
            .collect();
        let key = (s.s("output", i).to_string(), words.join(", "));
        match panels.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(i),
            None => panels.push((key, vec![i])),
        }
    }
    let _ = write!(
        page.html,
        "<h2 id=\"sensitivity\">Which parameter matters (Sobol' indices)</h2><p class=\"note\">From \
         DIR/sensitivity.parquet (<code>bumpsweep sensitivity</code>): per output, the share of its variance over \
         the samples that each sampled parameter explains alone (first-order S1) and with its interactions (total \
         ST); whiskers: bootstrap 95 % intervals (±conf). Measure first the parameter with the largest ST; one \
         whose ST is near 0 can stay a guess.</p><div class=\"legend\"><span>{} S1 (first order)</span><span>{} ST \
         (total)</span></div><div class=\"grid\" id=\"sensitivity-grid\" \
         style=\"grid-template-columns:repeat(auto-fill,620px)\">",
        swatch(S1_COLOUR, Dash::Solid),
        swatch(ST_COLOUR, Dash::Solid)
    );
    for ((output, words), rows) in panels.iter().take(MAX_PANELS) {
        let censored = rows.iter().map(|&i| s.f("censored_share", i)).filter(|x| x.is_finite()).fold(0.0, f64::max);
        let title = if words.is_empty() { output.clone() } else { format!("{output}, {words}") };
        if rows.iter().all(|&i| !s.f("ST", i).is_finite()) {
            // An output that does not vary (e.g. every value beyond the bracket) has no indices: say so, no empty bars.
            let _ = write!(
                page.html,
                "<figure class=\"fig sensitivity-fig\" data-output=\"{}\" data-censored=\"{censored}\"><p \
                 class=\"note\"><b>{}</b>: no indices — the output does not vary over the samples{}.</p></figure>",
                esc(output),
                esc(&title),
                if censored >= 1.0 { " (every value beyond the bracket)" } else { "" }
            );
            continue;
        }
        let note = if censored > 0.0 {
            format!(
                "<figcaption class=\"censored\">{} of the base samples censored (beyond the bracket): the indices \
                 count them at the bracket's top.</figcaption>",
                percent(censored)
            )
        } else {
            String::new()
        };
        let _ = write!(
            page.html,
            "<figure class=\"fig sensitivity-fig\" data-output=\"{}\" data-censored=\"{censored}\">{}{note}</figure>",
            esc(output),
            bars_svg(&title, s, rows)
        );
        page.figures += 1;
    }
    let _ = write!(page.html, "</div>");
    if panels.len() > MAX_PANELS {
        let _ = write!(
            page.html,
            "<p class=\"note\">The first {MAX_PANELS} of {} outputs and configurations; all are in \
             sensitivity.parquet.</p>",
            panels.len()
        );
    }
}

/// Horizontal S1 and ST bars per parameter (largest ST first) with ±conf whiskers and the values in text.
fn bars_svg(title: &str, s: &Cols, rows: &[usize]) -> String {
    let mut rows = rows.to_vec();
    rows.sort_by(|a, b| s.f("ST", *b).total_cmp(&s.f("ST", *a)));
    let (w, left, right, top, per) = (620.0, 250.0, 150.0, 44.0, 34.0);
    let h = top + per * rows.len() as f64 + 40.0;
    let ends = rows.iter().flat_map(|&i| {
        ["S1", "ST"].map(|k| (s.f(k, i) - s.f(&format!("{k}_conf"), i), s.f(k, i) + s.f(&format!("{k}_conf"), i)))
    });
    let (lo, hi) = ends.fold((0.0f64, 1.0f64), |b, (a, z)| (b.0.min(a.max(-0.5)), b.1.max(z.min(1.5))));
    let x = |v: f64| left + (v.clamp(lo, hi) - lo) / (hi - lo) * (w - left - right);
    let mut g = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" \
         font-size=\"12\"><text x=\"8\" y=\"18\" font-size=\"14\">{}</text>",
        esc(title)
    );
    let base = top + per * rows.len() as f64;
    for t in plot::ticks(lo, hi, 6) {
        let _ = write!(
            g,
            "<line x1=\"{0:.1}\" x2=\"{0:.1}\" y1=\"{top}\" y2=\"{base}\" stroke=\"#dddddd\"/><text x=\"{0:.1}\" \
             y=\"{1}\" text-anchor=\"middle\" fill=\"#444444\">{2}</text>",
            x(t),
            base + 16.0,
            fmt(t)
        );
    }
    let _ = write!(
        g,
        "<line x1=\"{0:.1}\" x2=\"{0:.1}\" y1=\"{top}\" y2=\"{base}\" stroke=\"#444444\"/><text x=\"{1:.1}\" \
         y=\"{2}\" text-anchor=\"middle\" fill=\"#444444\">Sobol' index (share of the output's variance)</text>",
        x(0.0),
        left + (w - left - right) / 2.0,
        base + 29.0
    );
    for (k, &i) in rows.iter().enumerate() {
        let y0 = top + per * k as f64;
        let _ = write!(
            g,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>",
            left - 6.0,
            y0 + per / 2.0 + 4.0,
            esc(s.s("parameter", i))
        );
        for (j, (key, colour)) in [("S1", S1_COLOUR), ("ST", ST_COLOUR)].into_iter().enumerate() {
            let (v, conf) = (s.f(key, i), s.f(&format!("{key}_conf"), i));
            let yb = y0 + 5.0 + 12.0 * j as f64;
            let (a, b) = (x(v.min(0.0)), x(v.max(0.0)));
            let _ = write!(
                g,
                "<rect class=\"bar\" data-index=\"{key}\" x=\"{a:.1}\" y=\"{yb:.1}\" width=\"{:.1}\" height=\"10\" \
                 fill=\"{}\"/>",
                (b - a).max(0.5),
                hex(colour)
            );
            if conf.is_finite() {
                let (l, r, ym) = (x(v - conf), x(v + conf), yb + 5.0);
                let _ = write!(
                    g,
                    "<path class=\"whisker\" d=\"M{l:.1},{ym:.1}H{r:.1}M{l:.1},{:.1}V{:.1}M{r:.1},{:.1}V{:.1}\" \
                     stroke=\"#222222\" fill=\"none\"/>",
                    ym - 4.0,
                    ym + 4.0,
                    ym - 4.0,
                    ym + 4.0
                );
            }
            let _ = write!(
                g,
                "<text x=\"{:.1}\" y=\"{:.1}\" fill=\"{}\">{key} {:.2} ± {:.2}</text>",
                w - right + 8.0,
                yb + 9.0,
                hex(colour),
                v,
                conf
            );
        }
    }
    g.push_str("</svg>");
    g
}
