//! Sweeps: a scenario plus axes of parameter values (docs/input.md#sweep).
//!
//! [`Sweep`] expands the axes lazily: scenario `id` maps to one value per
//! axis by mixed-radix arithmetic, with the `bump.height` axis innermost so
//! that consecutive ids share everything but the height — a *group* — and
//! reuse one model and its diagonalised contact configurations
//! ([`crate::solver::exact::SystemCache`]). Nothing is materialised: a plan
//! of a million scenarios is a few axis vectors.

pub mod failures;
mod layout;
pub mod limit;
pub mod limit_progress;
mod lock;
pub mod progress;
pub mod robust;
pub mod run;
pub mod sample;
pub mod sensitivity;
pub mod shard;
pub mod status;

use crate::error::InputError;
use crate::scenario::{get_dotted, set_dotted, Scenario};
use rayon::prelude::*;
use toml::{Table, Value};

/// The key of the height axis.
pub const HEIGHT: &str = "bump.height";

/// One axis: a single parameter, or a zip group of parameters varying together.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Dotted parameter paths.
    pub keys: Vec<String>,
    /// `values[k][i]`: value of key k at position i.
    pub values: Vec<Vec<Value>>,
}

impl Axis {
    /// Number of positions.
    pub fn len(&self) -> usize {
        self.values[0].len()
    }

    /// Whether the axis has no positions (never true for a validated sweep).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// What the limit search looks for (`[limit]`, docs/input.md#limit and docs/limits.md).
#[derive(Debug, Clone, PartialEq)]
pub struct LimitSpec {
    /// The criterion.
    pub criterion: Criterion,
    /// Its target, in the criterion's unit; `None` means the girder's design moment.
    pub target: Option<f64>,
    /// Height bracket, m.
    pub bracket: (f64, f64),
    /// Height tolerance, m.
    pub tolerance: f64,
    /// Which signal the minimum useful height judges.
    pub signal: SignalRule,
    /// Minimum useful signal, if asked.
    pub min_signal: Option<Signal>,
    /// Fraction of the limit height kept as a margin in the recommended range.
    pub margin: f64,
    /// What the moment (or strain) criterion compares with its target.
    pub moment_basis: MomentBasis,
    /// Factor over the sensor threshold the recommended height's signal must reach.
    pub signal_margin: f64,
    /// Keep the recommended height below the lift-off onset.
    pub avoid_liftoff: bool,
    /// Practical largest obstacle, m.
    pub max_height: f64,
    /// Space model: whose criterion the search follows (None for the η model).
    pub girder: Option<LimitGirder>,
    /// Space model: the gauged members (0-based, increasing) whose signal
    /// must every one reach the threshold; `None`: the row's girder.
    pub gauges: Option<Vec<usize>>,
    /// A sampled sweep: the share of plausible trucks the robust heights must
    /// hold for (`[limit] confidence`, default 0.95); `None` without `[sample]`.
    pub confidence: Option<f64>,
}

/// Whose criterion a space-model limit search follows (`[limit] girder`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LimitGirder {
    /// The member that reaches its target first.
    Governing,
    /// Member (0-based) named by its 1-based number.
    Member(usize),
}

/// What the moment criterion compares with the design moment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MomentBasis {
    /// The vehicle-induced moment alone (the paper's choice; unconservative).
    Vehicle,
    /// Dead-load moment plus the vehicle-induced moment (the default).
    Total,
}

impl MomentBasis {
    /// The name used in files.
    pub fn name(&self) -> &'static str {
        match self {
            MomentBasis::Vehicle => "vehicle",
            MomentBasis::Total => "total",
        }
    }

    /// The comparison in words, for tables and reports.
    pub fn words(&self) -> &'static str {
        match self {
            MomentBasis::Vehicle => {
                "the vehicle-induced peak alone (dead load not included: the paper's choice, asked for by \
                 moment_basis = \"vehicle\")"
            }
            MomentBasis::Total => "the dead-load moment + the vehicle-induced peak (the default basis)",
        }
    }
}

/// A limit criterion.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Criterion {
    /// Peak sagging moment, N·m.
    Moment,
    /// Peak bottom-fibre strain.
    Strain,
    /// Peak deflection, m.
    Deflection,
    /// First tire lift-off after landing (target ignored).
    Liftoff,
}

impl Criterion {
    /// Name as in the sweep file.
    pub fn name(&self) -> &'static str {
        match self {
            Criterion::Moment => "moment",
            Criterion::Strain => "strain",
            Criterion::Deflection => "deflection",
            Criterion::Liftoff => "liftoff",
        }
    }
}

/// Which of the gauges' signals the minimum useful height judges (`[limit] signal`, docs/limits.md#signal).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SignalRule {
    /// The amplitude of the loaded bridge's first mode at touchdown (the default, docs/model.md#bridge-mode).
    BridgeMode,
    /// The largest excursion from the final static value after touchdown (the older rule).
    Decay,
}

impl SignalRule {
    /// The name used in files.
    pub fn name(&self) -> &'static str {
        match self {
            SignalRule::BridgeMode => "bridge-mode",
            SignalRule::Decay => "decay",
        }
    }
}

/// A sensor threshold for the minimum useful height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Signal {
    /// Dynamic strain amplitude (peak − static, or static − least), dimensionless.
    Strain(f64),
    /// Peak acceleration from touchdown on, m/s².
    Accel(f64),
}

/// How [`Sweep::from_file_with`] validates the plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Validation {
    /// Every value of every axis, the others at their first value, builds
    /// its scenario.
    Every,
    /// As `Every` for the axes outside the sample's; the samples and the
    /// heights are left to the caller, who builds every sample's scenario
    /// anyway (`run` and `limit`, for the plausibility warnings): each
    /// first scenario of groups [`Sweep::sample_of_group`] names, then
    /// [`Sweep::validate_after_samples`]. A file without `[sample]` is
    /// validated as by `Every`.
    SamplesLater,
}

/// A validated sweep file.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The file name, for messages.
    pub file: String,
    /// FNV-1a hash of the file's text.
    pub file_hash: u64,
    /// The scenario tables (without `sweep` and `limit`); private, because
    /// `base_hash` caches its serialisation.
    base: Table,
    /// The base scenario, validated.
    pub base_scenario: Scenario,
    /// Axes, outermost first; the height axis, if any, is last.
    pub axes: Vec<Axis>,
    /// The limit search, if the file has `[limit]`.
    pub limit: Option<LimitSpec>,
    /// The uncertain parameters, if the file has `[sample]`: their axis is
    /// the innermost but the heights ([`Self::sample_axis`]).
    pub sample: Option<sample::SampleSpec>,
    /// Whether an axis sets `vehicle.body_mass` while none sets `vehicle.pitch_inertia`.
    scale_inertia: bool,
    /// FNV-1a state after the serialised `base` (the prefix of every
    /// [`Self::scenario_hash`]), so that a row's hash does not serialise the
    /// tables again (measured: docs/dev/perf-log.md).
    base_hash: u64,
    /// Groups' first scenarios built before the run (by `run`'s pass over
    /// every group for the plausibility warnings), taken by the solve
    /// instead of building them again: [`Self::keep_first_scenario`].
    prebuilt: std::sync::Arc<std::sync::Mutex<std::collections::HashMap<u64, Scenario>>>,
}

thread_local! {
    /// [`Sweep::scenario_at`]'s copy of a sweep's base tables, with the
    /// [`Sweep::table_shape`] it was made for.
    static SCRATCH: std::cell::Cell<Option<(u64, Table)>> = const { std::cell::Cell::new(None) };
}

/// Most groups' first scenarios [`Sweep::keep_first_scenario`] holds
/// (~1.6 kB each: the 5,000-sample benchmark's peak rose by 8 MiB): a
/// sampled sweep's first 8,192 samples, ~13 MiB at most.
const PREBUILT_MAX: usize = 8192;

/// FNV-1a, 64 bit: a stable content hash (std's hasher may change between releases).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    fnv1a_from(0xcbf29ce484222325, bytes)
}

/// FNV-1a continued from state `h` (the hash of a prefix) over `bytes`.
fn fnv1a_from(mut h: u64, bytes: &[u8]) -> u64 {
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

fn err(file: &str, key: &str, msg: impl Into<String>) -> InputError {
    InputError::new(file, key, msg)
}

fn num(v: &Value) -> Option<f64> {
    match v {
        Value::Float(x) => Some(*x),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// Rounds to 12 significant digits, so that 0.1 + 2 × 0.1 reads as 0.3.
fn tidy(x: f64) -> f64 {
    if x == 0.0 {
        return 0.0;
    }
    format!("{x:.11e}").parse().unwrap_or(x)
}

/// Most values one axis may take.
pub const MAX_AXIS: u64 = 10_000_000;

/// Expands one axis value spec: a list, or `{from, to, step}` / `{from, to, count}`.
fn expand(file: &str, key: &str, v: &Value) -> Result<Vec<Value>, InputError> {
    let k = format!("sweep.{key}");
    match v {
        Value::Array(a) => {
            if a.is_empty() {
                return Err(err(file, &k, "empty list of values"));
            }
            for (i, x) in a.iter().enumerate() {
                match x {
                    Value::Float(f) if !f.is_finite() => {
                        return Err(err(file, &k, format!("value {} is not finite", i + 1)))
                    }
                    Value::Float(_) | Value::Integer(_) | Value::String(_) | Value::Boolean(_) => {}
                    _ => return Err(err(file, &k, format!("value {} must be a number or a string", i + 1))),
                }
            }
            Ok(a.clone())
        }
        Value::Table(t) => {
            for key in t.keys() {
                if !["from", "to", "step", "count"].contains(&key.as_str()) {
                    return Err(err(
                        file,
                        &k,
                        format!("unknown range key `{key}` (expected from, to, and step or count)"),
                    ));
                }
            }
            let get = |name: &str| -> Result<Option<f64>, InputError> {
                match t.get(name) {
                    None => Ok(None),
                    Some(x) => match num(x) {
                        Some(f) if f.is_finite() => Ok(Some(f)),
                        _ => Err(err(file, &format!("{k}.{name}"), "must be a finite number")),
                    },
                }
            };
            let from = get("from")?.ok_or_else(|| err(file, &format!("{k}.from"), "required key is missing"))?;
            let to = get("to")?.ok_or_else(|| err(file, &format!("{k}.to"), "required key is missing"))?;
            let values: Vec<f64> = match (get("step")?, t.get("count")) {
                (Some(_), Some(_)) => return Err(err(file, &k, "give step or count, not both")),
                (Some(step), None) => {
                    if step <= 0.0 {
                        return Err(err(file, &format!("{k}.step"), format!("must be > 0, got {step}")));
                    }
                    if to < from {
                        return Err(err(file, &k, format!("empty range: to = {to} < from = {from}")));
                    }
                    // In floating point first: a tiny step overflows any integer.
                    let nf = ((to - from) / step * (1.0 + 1e-12) + 1e-9).floor() + 1.0;
                    if nf.is_nan() || nf > MAX_AXIS as f64 {
                        return Err(err(
                            file,
                            &k,
                            format!("{nf:.3e} values: more than {MAX_AXIS} for one axis (step {step} too small?)"),
                        ));
                    }
                    let n = nf as u64;
                    (0..n).map(|i| tidy(from + i as f64 * step)).collect()
                }
                (None, Some(c)) => {
                    let n = match c {
                        Value::Integer(n) if *n >= 1 && *n as u64 <= MAX_AXIS => *n as u64,
                        _ => {
                            return Err(err(
                                file,
                                &format!("{k}.count"),
                                format!("must be an integer between 1 and {MAX_AXIS}"),
                            ))
                        }
                    };
                    if n == 1 {
                        if from != to {
                            return Err(err(file, &format!("{k}.count"), "count = 1 needs from = to"));
                        }
                        vec![from]
                    } else {
                        (0..n).map(|i| tidy(from + (to - from) * i as f64 / (n - 1) as f64)).collect()
                    }
                }
                (None, None) => return Err(err(file, &k, "a range needs step or count")),
            };
            Ok(values.into_iter().map(Value::Float).collect())
        }
        Value::Float(_) | Value::Integer(_) | Value::String(_) => Ok(vec![v.clone()]),
        _ => Err(err(file, &k, "expected a list of values or a {from, to, step|count} range")),
    }
}

/// Flattens `[sweep]` into (dotted key, value spec), accepting both quoted
/// dotted keys and nested tables.
fn flatten<'a>(prefix: &str, t: &'a Table, out: &mut Vec<(String, &'a Value)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            Value::Table(inner) if !inner.keys().any(|x| ["from", "to", "step", "count"].contains(&x.as_str())) => {
                flatten(&key, inner, out)
            }
            _ => out.push((key, v)),
        }
    }
}

impl Sweep {
    /// Reads and validates a sweep file.
    pub fn from_file(path: &std::path::Path) -> Result<Self, InputError> {
        Self::from_file_with(path, Validation::Every)
    }

    /// Reads a sweep file, validated as `how` says.
    pub fn from_file_with(path: &std::path::Path, how: Validation) -> Result<Self, InputError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| err(&name, "", format!("cannot read: {e}")))?;
        Self::from_toml_str_with(&text, &name, how)
    }

    /// Reads and validates a sweep from TOML text; `file` names it in messages.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, InputError> {
        Self::from_toml_str_with(text, file, Validation::Every)
    }

    /// [`Self::from_toml_str`], validated as `how` says.
    pub fn from_toml_str_with(text: &str, file: &str, how: Validation) -> Result<Self, InputError> {
        // Parse errors with position come from the scenario reader.
        let mut table: Table = match text.parse() {
            Ok(t) => t,
            Err(_) => return Err(Scenario::from_toml_str(text, file).expect_err("invalid TOML")),
        };
        let sweep_t = match table.remove("sweep") {
            None => Table::new(),
            Some(Value::Table(t)) => t,
            Some(_) => return Err(err(file, "sweep", "expected a table")),
        };
        let limit_v = table.remove("limit");
        let sample_v = table.remove("sample");
        let base_scenario = Scenario::from_table(&table, file)?;
        let mut axes: Vec<Axis> = Vec::new();
        let mut zips: Vec<Axis> = Vec::new();
        let zip_v = sweep_t.get("zip");
        let mut rest = sweep_t.clone();
        rest.remove("zip");
        let mut flat = Vec::new();
        flatten("", &rest, &mut flat);
        let entries: Vec<(String, Value)> = flat.into_iter().map(|(k, v)| (k, v.clone())).collect();
        for (k, v) in &entries {
            axes.push(Axis { keys: vec![k.clone()], values: vec![expand(file, k, v)?] });
        }
        if let Some(z) = zip_v {
            let groups = match z {
                Value::Array(a) => a.clone(),
                Value::Table(t) => vec![Value::Table(t.clone())],
                _ => return Err(err(file, "sweep.zip", "expected [[sweep.zip]] tables")),
            };
            for (gi, g) in groups.iter().enumerate() {
                let Value::Table(t) = g else {
                    return Err(err(file, &format!("sweep.zip[{}]", gi + 1), "expected a table"));
                };
                let mut flat = Vec::new();
                flatten("", t, &mut flat);
                let mut axis = Axis { keys: Vec::new(), values: Vec::new() };
                for (k, v) in flat {
                    let vals = expand(file, &format!("zip[{}].{k}", gi + 1), v)?;
                    if let Some(first) = axis.values.first() {
                        if first.len() != vals.len() {
                            return Err(err(
                                file,
                                &format!("sweep.zip[{}].{k}", gi + 1),
                                format!(
                                    "has {} values, but `{}` has {}: zipped parameters vary together",
                                    vals.len(),
                                    axis.keys[0],
                                    first.len()
                                ),
                            ));
                        }
                    }
                    axis.keys.push(k);
                    axis.values.push(vals);
                }
                if axis.keys.is_empty() {
                    return Err(err(file, &format!("sweep.zip[{}]", gi + 1), "empty zip group"));
                }
                zips.push(axis);
            }
        }
        axes.extend(zips);
        // Each key on one axis only.
        let mut seen = std::collections::HashSet::new();
        for a in &axes {
            for k in &a.keys {
                if k == sample::SAMPLE || k == sample::SAMPLE_BLOCK {
                    return Err(err(file, &format!("sweep.{k}"), "is the name of a [sample] column, not a parameter"));
                }
                if !seen.insert(k.clone()) {
                    return Err(err(file, &format!("sweep.{k}"), "swept twice"));
                }
            }
        }
        let sample = match &sample_v {
            None => None,
            Some(v) => {
                let columns: Vec<String> =
                    crate::io::summary::schema(&[]).fields().iter().map(|f| f.name().clone()).collect();
                let spec = sample::parse(file, v, &columns)?;
                for var in &spec.vars {
                    if var.key == HEIGHT {
                        return Err(err(
                            file,
                            &format!("sample.vars.{HEIGHT}"),
                            "the obstacle height is what a sweep or a limit search varies: sweep it as an axis",
                        ));
                    }
                    if !seen.insert(var.key.clone()) {
                        return Err(err(
                            file,
                            &format!("sample.vars.{}", var.key),
                            "is also swept as an axis in [sweep]: a parameter is either sampled or swept",
                        ));
                    }
                }
                Some(spec)
            }
        };
        // The pure height axis goes innermost.
        if let Some(i) = axes.iter().position(|a| a.keys == [HEIGHT]) {
            let h = axes.remove(i);
            axes.push(h);
        }
        // The sample next: a sample at one grid point is one height group.
        if let Some(spec) = &sample {
            let at = axes.len() - usize::from(axes.last().is_some_and(|a| a.keys == [HEIGHT]));
            axes.insert(at, spec.axis());
        }
        let scale_inertia = seen.contains("vehicle.body_mass") && !seen.contains("vehicle.pitch_inertia");
        let mut sw = Sweep {
            file: file.to_string(),
            file_hash: fnv1a(text.as_bytes()),
            base_hash: fnv1a(toml::to_string(&table).unwrap_or_default().as_bytes()),
            base: table,
            base_scenario,
            axes,
            limit: None,
            sample,
            scale_inertia,
            prebuilt: Default::default(),
        };
        let total = sw.axes.iter().try_fold(1u64, |acc, a| acc.checked_mul(a.len() as u64));
        match total {
            Some(n) if n <= 1u64 << 40 => {}
            _ => return Err(err(file, "sweep", "the plan has more than 2^40 scenarios")),
        }
        let upto = match (how, sw.sample_axis()) {
            (Validation::SamplesLater, Some(a)) => a,
            _ => sw.axes.len(),
        };
        sw.validate_axes(0..upto)?;
        // The later axes' values are the caller's; their keys are checked now.
        sw.validate_keys(upto..sw.axes.len())?;
        if let Some(l) = limit_v {
            sw.limit = Some(limit::parse_spec(file, &l, &sw)?);
        }
        Ok(sw)
    }

    /// Every swept or sampled key of the axes `axes` must name a scalar parameter.
    fn validate_keys(&self, axes: std::ops::Range<usize>) -> Result<(), InputError> {
        for ai in axes {
            let axis = &self.axes[ai];
            let table = if Some(ai) == self.sample_axis() { "sample.vars" } else { "sweep" };
            for key in &axis.keys {
                if let Some(Value::Table(_)) | Some(Value::Array(_)) = get_dotted(&self.base, key) {
                    return Err(err(
                        &self.file,
                        &format!("{table}.{key}"),
                        "is a table or list, not a scalar parameter",
                    ));
                }
            }
        }
        Ok(())
    }

    /// Axis by axis of `axes`, its keys ([`Self::validate_keys`]) and then
    /// every value, with the other axes at their first value, must make a
    /// valid scenario.
    fn validate_axes(&self, axes: std::ops::Range<usize>) -> Result<(), InputError> {
        for ai in axes {
            self.validate_keys(ai..ai + 1)?;
            let axis = &self.axes[ai];
            // Every value builds its scenario: in parallel (a sampled
            // sweep's thousands of samples were a third of a fresh run's
            // time on 2 threads, serial here), the first failing value
            // reported as before.
            let first = (0..axis.len()).into_par_iter().find_map_first(|i| {
                let mut pos = vec![0usize; self.axes.len()];
                pos[ai] = i;
                self.scenario_at(&pos).err().map(|e| (i, e))
            });
            if let Some((i, e)) = first {
                return Err(self.axis_error(ai, i, e));
            }
        }
        Ok(())
    }

    /// The error of value `i` of axis `ai` (the others at their first value).
    fn axis_error(&self, ai: usize, i: usize, e: InputError) -> InputError {
        let axis = &self.axes[ai];
        if Some(ai) == self.sample_axis() {
            let what: Vec<String> = axis
                .keys
                .iter()
                .zip(&axis.values)
                .filter(|(k, _)| k.as_str() != sample::SAMPLE && k.as_str() != sample::SAMPLE_BLOCK)
                .map(|(k, v)| format!("sample.vars.{k} = {}", v[i]))
                .collect();
            return InputError::new(
                &self.file,
                e.key.clone(),
                format!(
                    "{} (sample {i} of [sample]: {}; move the distribution or truncate it with min/max)",
                    e.message,
                    what.join(", ")
                ),
            );
        }
        let what: Vec<String> =
            axis.keys.iter().zip(&axis.values).map(|(k, v)| format!("sweep.{k} = {}", v[i])).collect();
        InputError::new(
            &self.file,
            e.key.clone(),
            format!("{} (with {}, value {} of the axis)", e.message, what.join(", "), i + 1),
        )
    }

    /// For a sweep read with [`Validation::SamplesLater`]: the index of the
    /// sample that group `g` validates — group `g` is sample `g` with every
    /// other axis but the heights at its first value, and its first
    /// scenario is the one [`Validation::Every`] builds for that sample —
    /// or None when `g` is another combination (or the file has no `[sample]`).
    pub fn sample_of_group(&self, g: u64) -> Option<usize> {
        let a = self.sample_axis()?;
        let n = self.axes[a].len() as u64;
        (g < n).then_some(g as usize)
    }

    /// The input error of sample `i` whose scenario failed with `e`, as
    /// [`Validation::Every`] reports it.
    pub fn sample_error(&self, i: usize, e: InputError) -> InputError {
        match self.sample_axis() {
            Some(a) => self.axis_error(a, i, e),
            None => e,
        }
    }

    /// For a sweep read with [`Validation::SamplesLater`], once every
    /// sample has built its scenario: validates the axes inside the
    /// sample's (the heights), as [`Validation::Every`] would have after it.
    pub fn validate_after_samples(&self) -> Result<(), InputError> {
        match self.sample_axis() {
            Some(a) => self.validate_axes(a + 1..self.axes.len()),
            None => Ok(()),
        }
    }

    /// The index in [`Self::axes`] of the sample's axis, if the file has `[sample]`.
    pub fn sample_axis(&self) -> Option<usize> {
        self.sample.as_ref()?;
        self.axes.iter().position(|a| a.keys.first().is_some_and(|k| k == sample::SAMPLE))
    }

    /// Number of scenarios in the plan.
    pub fn len(&self) -> u64 {
        self.axes.iter().map(|a| a.len() as u64).product()
    }

    /// Whether the plan is empty (never, for a validated sweep).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether the innermost axis is the pure height axis.
    pub fn has_height_axis(&self) -> bool {
        self.axes.last().is_some_and(|a| a.keys == [HEIGHT])
    }

    /// Scenarios per group (the height axis length, or 1).
    pub fn group_len(&self) -> u64 {
        if self.has_height_axis() {
            self.axes.last().map_or(1, |a| a.len() as u64)
        } else {
            1
        }
    }

    /// Number of groups (configurations of the non-height axes).
    pub fn groups(&self) -> u64 {
        self.len() / self.group_len()
    }

    /// Axis positions of scenario `id` (innermost axis fastest).
    pub fn positions(&self, id: u64) -> Vec<usize> {
        let mut pos = vec![0usize; self.axes.len()];
        let mut r = id;
        for (i, a) in self.axes.iter().enumerate().rev() {
            let n = a.len() as u64;
            pos[i] = (r % n) as usize;
            r /= n;
        }
        pos
    }

    /// The swept (key, value) pairs of scenario `id`, in axis order.
    pub fn overrides(&self, id: u64) -> Vec<(&str, &Value)> {
        self.overrides_at(&self.positions(id))
    }

    fn overrides_at(&self, pos: &[usize]) -> Vec<(&str, &Value)> {
        let mut out = Vec::new();
        for (a, &p) in self.axes.iter().zip(pos) {
            for (k, key) in a.keys.iter().enumerate() {
                out.push((key.as_str(), &a.values[k][p]));
            }
        }
        out
    }

    fn scenario_at(&self, pos: &[usize]) -> Result<Scenario, InputError> {
        // The base tables with every swept key set: this thread's copy when
        // it holds this base and these keys (every position sets every
        // swept key, so the copy is then exactly `base` plus this
        // position's values), else a new clone. The clone was a third of
        // building a fresh sample's scenario (docs/dev/perf-log.md).
        let shape = self.table_shape();
        let mut t = SCRATCH
            .with(|c| c.take())
            .filter(|(s, _)| *s == shape)
            .map(|(_, t)| t)
            .unwrap_or_else(|| self.base.clone());
        let set = self.set_overrides(&mut t, pos);
        let sc = set.and_then(|()| Scenario::from_table(&t, &self.file));
        // A copy a set failed in may hold a partial path: not kept.
        if sc.is_ok() {
            SCRATCH.with(|c| c.set(Some((shape, t))));
        }
        sc
    }

    /// Sets every swept key of position `pos` in `t` (with the body's pitch
    /// inertia where `body_mass` is swept alone).
    fn set_overrides(&self, t: &mut Table, pos: &[usize]) -> Result<(), InputError> {
        for (k, v) in self.overrides_at(pos) {
            if k == sample::SAMPLE || k == sample::SAMPLE_BLOCK {
                continue; // a column of the row, not a parameter
            }
            set_dotted(t, k, v.clone()).map_err(|m| err(&self.file, &format!("sweep.{k}"), m))?;
            if k == "vehicle.body_mass"
                && self.scale_inertia
                && get_dotted(&self.base, "vehicle.pitch_inertia").is_some()
            {
                // Keep the body's radius of gyration.
                let b = &self.base_scenario.vehicle;
                let m = num(v).unwrap_or(b.body_mass);
                set_dotted(t, "vehicle.pitch_inertia", Value::Float(b.pitch_inertia * m / b.body_mass))
                    .map_err(|m| err(&self.file, "sweep", m))?;
            }
        }
        Ok(())
    }

    /// What fixes the tables [`Self::scenario_at`] builds but for the swept
    /// values: the base's content and the swept keys, in order.
    fn table_shape(&self) -> u64 {
        let mut h = fnv1a_from(self.base_hash, if self.scale_inertia { b"\n+inertia" } else { b"\n" });
        for a in &self.axes {
            for k in &a.keys {
                h = fnv1a_from(fnv1a_from(h, k.as_bytes()), b"\n");
            }
        }
        h
    }

    /// The scenario with plan id `id`.
    pub fn scenario(&self, id: u64) -> Result<Scenario, InputError> {
        self.scenario_at(&self.positions(id))
    }

    /// Keeps `sc`, the first scenario of group `g` just built, for
    /// [`Self::first_scenario`] (up to [`PREBUILT_MAX`] groups): a sampled
    /// sweep's every group is a new scenario, built ~43 k instructions
    /// each (2.6 % of a fresh T-beam sample), once for the warnings and once
    /// more for the solve without this.
    pub fn keep_first_scenario(&self, g: u64, sc: Scenario) {
        // Moved in, the table sized once: the lock is held for an insert
        // only (a clone and rehashes under it kept the pass's threads waiting).
        let mut kept = self.prebuilt.lock().unwrap_or_else(|e| e.into_inner());
        if kept.capacity() == 0 {
            kept.reserve((self.groups() as usize).min(PREBUILT_MAX));
        }
        if kept.len() < PREBUILT_MAX {
            kept.insert(g, sc);
        }
    }

    /// The first scenario of group `g`: the one [`Self::keep_first_scenario`]
    /// kept (and no longer holds), or built.
    pub fn first_scenario(&self, g: u64) -> Result<Scenario, InputError> {
        let kept = self.prebuilt.lock().unwrap_or_else(|e| e.into_inner()).remove(&g);
        match kept {
            Some(sc) => Ok(sc),
            None => self.scenario(g * self.group_len()),
        }
    }

    /// Content hash of scenario `id`: the base file's tables and its swept values.
    pub fn scenario_hash(&self, id: u64) -> u64 {
        // The hash of `toml(base)` followed by "\n{k}={v}" per swept key.
        let mut h = self.base_hash;
        for (k, v) in self.overrides(id) {
            h = fnv1a_from(h, format!("\n{k}={v}").as_bytes());
        }
        h
    }

    /// The swept keys in column order, and whether each holds text.
    pub fn swept_columns(&self) -> Vec<(String, bool)> {
        self.axes
            .iter()
            .flat_map(|a| {
                a.keys
                    .iter()
                    .zip(&a.values)
                    .map(|(k, v)| (k.clone(), v.iter().any(|x| matches!(x, Value::String(_) | Value::Boolean(_)))))
            })
            .collect()
    }

    /// The height values of the innermost axis (empty without a height axis).
    pub fn heights(&self) -> Vec<f64> {
        if self.has_height_axis() {
            self.axes.last().map(|a| a.values[0].iter().filter_map(num).collect()).unwrap_or_default()
        } else {
            Vec::new()
        }
    }

    /// A canonical, flattened description of the sweep (for manifests and change reports).
    pub fn describe(&self) -> std::collections::BTreeMap<String, String> {
        let mut out = std::collections::BTreeMap::new();
        fn walk(prefix: &str, v: &Value, out: &mut std::collections::BTreeMap<String, String>) {
            match v {
                Value::Table(t) => {
                    for (k, x) in t {
                        walk(&if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") }, x, out);
                    }
                }
                other => {
                    out.insert(prefix.to_string(), other.to_string());
                }
            }
        }
        walk("", &Value::Table(self.base.clone()), &mut out);
        // The sample by its spec, not its thousands of values.
        if let Some(s) = &self.sample {
            walk("sample", &Value::Table(s.raw.clone()), &mut out);
        }
        let sample_axis = self.sample_axis();
        for (ai, a) in self.axes.iter().enumerate() {
            if Some(ai) == sample_axis {
                continue;
            }
            for (k, vals) in a.keys.iter().zip(&a.values) {
                let shown: Vec<String> = vals.iter().map(|v| v.to_string()).collect();
                out.insert(format!("sweep.{k}"), format!("[{}]", shown.join(", ")));
            }
        }
        out
    }
}
