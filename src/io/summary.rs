//! The summary and girders tables of a run's parts: their schemas, and
//! their Arrow columns filled a scenario at a time (docs/output.md's column names,
//! swept parameters by their dotted names). [`super::sink`] writes them
//! through [`super::parquet`].

use crate::error::Result;
use crate::summary::Summary;
use arrow_array::builder::{Float64Builder, StringBuilder, UInt32Builder, UInt64Builder};
use arrow_array::{ArrayRef, RecordBatch};
use arrow_schema::{DataType, Field, Schema};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

/// One row: a scenario's id, content hash, status, swept values and results.
#[derive(Debug, Clone)]
pub struct Row {
    /// Plan id.
    pub id: u64,
    /// Content hash of the scenario's inputs.
    pub hash: u64,
    /// "ok" or the error message.
    pub status: String,
    /// Swept parameter values, in [`crate::sweep::Sweep::swept_columns`] order.
    pub params: Vec<toml::Value>,
    /// Results (None when the scenario failed).
    pub summary: Option<Summary>,
}

enum Col {
    F64(fn(&Summary) -> Option<f64>),
    U32(fn(&Summary) -> u32),
    U32N(fn(&Summary) -> Option<u32>),
    Str(fn(&Summary) -> String),
}

/// The result columns, in the files' order (docs/output.md#summary): the first set, then the later ones.
fn result_columns() -> Vec<(&'static str, Col)> {
    use Col::*;
    vec![
        ("bump_height_m", F64(|s| Some(s.bump_height_m))),
        ("lateral_m", F64(|s| Some(s.lateral_m))),
        ("body_mass_kg", F64(|s| Some(s.body_mass_kg))),
        ("span_m", F64(|s| Some(s.span_m))),
        ("girder", U32(|s| s.girder)),
        ("eta", F64(|s| Some(s.eta))),
        ("t_touchdown_s", F64(|s| Some(s.t_touchdown_s))),
        ("peak_deflection_m", F64(|s| Some(s.peak_deflection_m))),
        ("t_peak_deflection_s", F64(|s| Some(s.t_peak_deflection_s))),
        ("peak_moment_Nm", F64(|s| Some(s.peak_moment_nm))),
        ("t_peak_moment_s", F64(|s| Some(s.t_peak_moment_s))),
        ("min_moment_Nm", F64(|s| Some(s.min_moment_nm))),
        ("static_moment_Nm", F64(|s| Some(s.static_moment_nm))),
        ("daf", F64(|s| Some(s.daf))),
        ("peak_strain", F64(|s| s.peak_strain)),
        ("peak_accel_m_s2", F64(|s| Some(s.peak_accel_m_s2))),
        ("min_tire_force_N", F64(|s| s.min_tire_force_n)),
        ("liftoffs", U32(|s| s.liftoffs)),
        ("f1_bridge_hz", F64(|s| Some(s.f1_bridge_hz))),
        ("f1_coupled_hz", F64(|s| s.f1_coupled_hz)),
        ("zeta1_coupled", F64(|s| s.zeta1_coupled)),
        ("method", Str(|s| s.method.to_string())),
        ("contact", Str(|s| s.contact.to_string())),
        ("moment_method", Str(|s| s.moment_method.to_string())),
        ("modes", U32(|s| s.modes)),
        ("stage1_moment_Nm", F64(|s| Some(s.stage1_moment_nm))),
        ("static_deflection_m", F64(|s| Some(s.static_deflection_m))),
        ("impact_coefficient", F64(|s| Some(s.impact_coefficient))),
        ("t_min_moment_s", F64(|s| Some(s.t_min_moment_s))),
        ("t_peak_accel_s", F64(|s| Some(s.t_peak_accel_s))),
        ("moment_utilisation", F64(|s| s.moment_utilisation)),
        ("peak_tire_force_N", F64(|s| Some(s.peak_tire_force_n))),
        ("t_peak_tire_force_s", F64(|s| Some(s.t_peak_tire_force_s))),
        ("contact_switches", U32(|s| s.contact_switches)),
        ("t_followed_s", F64(|s| Some(s.t_followed_s))),
        ("decay_moment_amplitude_Nm", F64(|s| Some(s.decay_moment_amplitude_nm))),
        ("decay_strain_amplitude", F64(|s| s.decay_strain_amplitude)),
        ("dead_load_moment_Nm", F64(|s| Some(s.dead_load_moment_nm))),
        ("total_peak_moment_Nm", F64(|s| Some(s.total_peak_moment_nm))),
        ("total_moment_utilisation", F64(|s| s.total_moment_utilisation)),
        ("peak_tire_force_axle", U32(|s| s.peak_tire_force_axle)),
        ("gross_mass_kg", F64(|s| Some(s.gross_mass_kg))),
        ("warnings", Str(|s| s.warnings.clone())),
        ("governing_girder", U32N(|s| s.governing_girder)),
        ("governing_peak_moment_Nm", F64(|s| s.governing_peak_moment_nm)),
        ("governing_utilisation", F64(|s| s.governing_utilisation)),
        ("eta_static", F64(|s| s.eta_static)),
        ("peak_roll_rad", F64(|s| s.peak_roll_rad)),
        ("release_end_s", F64(|s| Some(s.release_end_s))),
        ("bridge_mode_hz", F64(|s| s.bridge_mode_hz)),
        ("bridge_mode_moment_amplitude_Nm", F64(|s| s.bridge_mode_moment_amplitude_nm)),
        ("bridge_mode_strain_amplitude", F64(|s| s.bridge_mode_strain_amplitude)),
        ("bridge_mode_accel_amplitude_m_s2", F64(|s| s.bridge_mode_accel_amplitude_m_s2)),
    ]
}

/// Arrow schema of a summary part: id, hash, status, swept parameters, results.
pub fn schema(swept: &[(String, bool)]) -> Schema {
    let mut f = vec![
        Field::new("scenario_id", DataType::UInt64, false),
        Field::new("scenario_hash", DataType::Utf8, false),
        Field::new("status", DataType::Utf8, false),
    ];
    for (k, text) in swept {
        f.push(Field::new(k, swept_type(k, *text), true));
    }
    for (name, c) in result_columns() {
        let t = match c {
            Col::F64(_) => DataType::Float64,
            Col::U32(_) | Col::U32N(_) => DataType::UInt32,
            Col::Str(_) => DataType::Utf8,
        };
        f.push(Field::new(name, t, true));
    }
    Schema::new(f)
}

/// The column of a `[sample]` sweep's sample number (docs/output.md#summary):
/// a pseudo-key of the plan, never a scenario parameter.
pub const SAMPLE_COLUMN: &str = "sample";

/// Arrow type of the column of swept key `key`: UInt64 for a `[sample]`
/// sweep's `sample`, text (`text`: a string or
/// boolean axis), UInt32 for a whole-number key
/// ([`crate::scenario::INTEGER_KEYS`]: `deck.girder` beside the `girder`
/// result column), Float64 otherwise.
pub fn swept_type(key: &str, text: bool) -> DataType {
    if key == SAMPLE_COLUMN {
        // The sample number of a `[sample]` sweep (docs/output.md#summary).
        DataType::UInt64
    } else if text {
        DataType::Utf8
    } else if crate::scenario::INTEGER_KEYS.contains(&key) {
        DataType::UInt32
    } else {
        DataType::Float64
    }
}

/// The leading configuration columns of a per-configuration table
/// (limits, robust heights, sensitivity indices): each swept key of
/// `config` (key, holds text) typed as in the summary, its values the rows'
/// `params(row)[j]`.
pub fn config_columns<'a, R>(
    config: &[(String, bool)],
    rows: &'a [R],
    params: impl Fn(&'a R) -> &'a [toml::Value],
) -> (Vec<Field>, Vec<ArrayRef>) {
    config
        .iter()
        .enumerate()
        .map(|(j, (k, text))| {
            (Field::new(k, swept_type(k, *text), true), swept_array(k, *text, rows.iter().map(|r| &params(r)[j])))
        })
        .unzip()
}

/// The values of swept key `key` as an Arrow array of [`swept_type`]; a
/// value that does not fit the type (not possible after validation) is null.
pub fn swept_array<'a>(key: &str, text: bool, values: impl Iterator<Item = &'a toml::Value>) -> ArrayRef {
    let mut b = Builder::of(&swept_type(key, text), 0);
    for v in values {
        b.push_swept(v);
    }
    b.finish()
}

/// A swept value in a Float64 column.
fn value_f64(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// A swept value in a UInt32 column (a whole number that fits, else null).
fn value_u32(v: &toml::Value) -> Option<u32> {
    match v {
        toml::Value::Integer(i) => u32::try_from(*i).ok(),
        toml::Value::Float(x) if x.fract() == 0.0 && (0.0..=u32::MAX as f64).contains(x) => Some(*x as u32),
        _ => None,
    }
}

/// A swept value in a UInt64 column (a whole number that fits, else null).
fn value_u64(v: &toml::Value) -> Option<u64> {
    match v {
        toml::Value::Integer(i) => u64::try_from(*i).ok(),
        _ => None,
    }
}

/// A swept value in a text column.
fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// The rows as one Arrow batch.
pub fn batch(swept: &[(String, bool)], rows: &[Row]) -> Result<RecordBatch, arrow_schema::ArrowError> {
    let mut b = SummaryColumns::new(swept, rows.len());
    for r in rows {
        b.push(r);
    }
    b.finish()
}

/// One column being filled.
enum Builder {
    F64(Float64Builder),
    U32(UInt32Builder),
    U64(UInt64Builder),
    Str(StringBuilder),
}

impl Builder {
    fn of(t: &DataType, rows: usize) -> Self {
        match t {
            DataType::Float64 => Builder::F64(Float64Builder::with_capacity(rows)),
            DataType::UInt32 => Builder::U32(UInt32Builder::with_capacity(rows)),
            DataType::UInt64 => Builder::U64(UInt64Builder::with_capacity(rows)),
            _ => Builder::Str(StringBuilder::with_capacity(rows, 0)),
        }
    }

    /// Appends one swept value, converted as the column's type wants.
    fn push_swept(&mut self, v: &toml::Value) {
        match self {
            Builder::Str(b) => b.append_value(value_text(v)),
            Builder::F64(b) => b.append_option(value_f64(v)),
            Builder::U32(b) => b.append_option(value_u32(v)),
            Builder::U64(b) => b.append_option(value_u64(v)),
        }
    }

    fn finish(&mut self) -> ArrayRef {
        match self {
            Builder::F64(b) => Arc::new(b.finish()),
            Builder::U32(b) => Arc::new(b.finish()),
            Builder::U64(b) => Arc::new(b.finish()),
            Builder::Str(b) => Arc::new(b.finish()),
        }
    }
}

/// The columns of one summary part, filled a row at a time as scenarios are
/// solved, so that a part never holds more than its Arrow arrays (about
/// 450 bytes a scenario for the 55 columns of `sweeps/overnight-1m.toml`,
/// against ~1 kB for a [`Row`] with its [`Summary`] and swept values). The
/// arrays are exactly [`batch`]'s for the same rows.
pub struct SummaryColumns {
    schema: Arc<Schema>,
    ids: UInt64Builder,
    hashes: StringBuilder,
    status: StringBuilder,
    /// Swept parameters, in [`crate::sweep::Sweep::swept_columns`] order.
    swept: Vec<Builder>,
    /// The result columns, with their getters.
    results: Vec<(Col, Builder)>,
}

impl SummaryColumns {
    /// Empty columns for a part of about `rows` rows (the capacity reserved up front).
    pub fn new(swept: &[(String, bool)], rows: usize) -> Self {
        let schema = Arc::new(schema(swept));
        SummaryColumns {
            ids: UInt64Builder::with_capacity(rows),
            hashes: StringBuilder::with_capacity(rows, 16 * rows),
            status: StringBuilder::with_capacity(rows, 2 * rows),
            swept: swept.iter().map(|(k, text)| Builder::of(&swept_type(k, *text), rows)).collect(),
            results: result_columns()
                .into_iter()
                .map(|(_, c)| {
                    let t = match c {
                        Col::F64(_) => DataType::Float64,
                        Col::U32(_) | Col::U32N(_) => DataType::UInt32,
                        Col::Str(_) => DataType::Utf8,
                    };
                    (c, Builder::of(&t, rows))
                })
                .collect(),
            schema,
        }
    }

    /// Appends one scenario's row.
    pub fn push(&mut self, r: &Row) {
        use std::fmt::Write;
        self.ids.append_value(r.id);
        let _ = write!(self.hashes, "{:016x}", r.hash);
        self.hashes.append_value("");
        self.status.append_value(&r.status);
        for (b, v) in self.swept.iter_mut().zip(&r.params) {
            b.push_swept(v);
        }
        let s = r.summary.as_ref();
        for (c, b) in &mut self.results {
            match (c, b) {
                (Col::F64(f), Builder::F64(b)) => b.append_option(s.and_then(|s| f(s).filter(|x| x.is_finite()))),
                (Col::U32(f), Builder::U32(b)) => b.append_option(s.map(f)),
                (Col::U32N(f), Builder::U32(b)) => b.append_option(s.and_then(f)),
                (Col::Str(f), Builder::Str(b)) => b.append_option(s.map(f)),
                _ => unreachable!("builders are made from the column kinds"),
            }
        }
    }

    /// The rows appended so far as one Arrow batch; the columns start empty again.
    pub fn finish(&mut self) -> Result<RecordBatch, arrow_schema::ArrowError> {
        let mut cols: Vec<ArrayRef> =
            vec![Arc::new(self.ids.finish()), Arc::new(self.hashes.finish()), Arc::new(self.status.finish())];
        cols.extend(self.swept.iter_mut().map(Builder::finish));
        cols.extend(self.results.iter_mut().map(|(_, b)| b.finish()));
        RecordBatch::try_new(self.schema.clone(), cols)
    }
}

/// Every summary row of a `run` directory (`DIR/summary/**/part-*.parquet`)
/// by scenario id, each value as text — floats as their bit patterns — so
/// that two runs compare bit for bit. A scenario found twice is an error.
pub fn rows_bitwise(dir: &Path) -> std::result::Result<BTreeMap<u64, Vec<String>>, String> {
    use arrow_array::{Array, Float64Array, StringArray, UInt32Array, UInt64Array};
    let cell = |a: &dyn Array, i: usize| -> String {
        if a.is_null(i) {
            return "null".into();
        }
        if let Some(x) = a.as_any().downcast_ref::<Float64Array>() {
            return format!("{:016x}", x.value(i).to_bits());
        }
        if let Some(x) = a.as_any().downcast_ref::<UInt32Array>() {
            return x.value(i).to_string();
        }
        if let Some(x) = a.as_any().downcast_ref::<UInt64Array>() {
            return x.value(i).to_string();
        }
        if let Some(x) = a.as_any().downcast_ref::<StringArray>() {
            return x.value(i).to_string();
        }
        format!("{:?}", a.data_type())
    };
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.join("summary")];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).map_err(|e| format!("{}: {e}", d.display()))?.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().is_some_and(|n| n.to_string_lossy().starts_with("part-")) {
                let f = std::fs::File::open(&p).map_err(|e| format!("{}: {e}", p.display()))?;
                let r = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f)
                    .and_then(|b| b.build())
                    .map_err(|e| format!("{}: {e}", p.display()))?;
                for b in r {
                    let b = b.map_err(|e| format!("{}: {e}", p.display()))?;
                    let ids = b.column(0).as_any().downcast_ref::<UInt64Array>().ok_or("scenario_id is not u64")?;
                    for i in 0..b.num_rows() {
                        let row = (1..b.num_columns()).map(|c| cell(b.column(c).as_ref(), i)).collect();
                        if out.insert(ids.value(i), row).is_some() {
                            return Err(format!("{}: scenario {} appears twice", dir.display(), ids.value(i)));
                        }
                    }
                }
            }
        }
    }
    Ok(out)
}

/// Arrow schema of a `DIR/girders/` part: one row per (scenario, member).
pub fn girders_schema() -> Schema {
    let mut f = vec![Field::new("scenario_id", DataType::UInt64, false), Field::new("girder", DataType::UInt32, false)];
    f.extend(GIRDER_VALUES.iter().map(|(name, _)| Field::new(*name, DataType::Float64, true)));
    Schema::new(f)
}

/// The member rows of `rows` (scenarios that failed have none) as one Arrow batch.
pub fn girders_batch(rows: &[Row]) -> Result<RecordBatch, arrow_schema::ArrowError> {
    let mut b = GirderColumns::new(0);
    for r in rows {
        b.push(r);
    }
    b.finish()
}

/// Each member's result columns of `DIR/girders/` after `scenario_id` and
/// `girder`, in order: name and value (Float64, null when absent or not finite).
#[allow(clippy::type_complexity)]
const GIRDER_VALUES: [(&str, fn(&crate::summary::GirderRow) -> Option<f64>); 17] = [
    ("peak_moment_Nm", |g| Some(g.peak_moment_nm)),
    ("t_peak_moment_s", |g| Some(g.t_peak_moment_s)),
    ("min_moment_Nm", |g| Some(g.min_moment_nm)),
    ("static_moment_Nm", |g| Some(g.static_moment_nm)),
    ("daf", |g| Some(g.daf)),
    ("peak_deflection_m", |g| Some(g.peak_deflection_m)),
    ("peak_strain", |g| g.peak_strain),
    ("peak_accel_m_s2", |g| Some(g.peak_accel_m_s2)),
    ("eta_static", |g| Some(g.eta_static)),
    ("moment_utilisation", |g| g.moment_utilisation),
    ("decay_moment_amplitude_Nm", |g| Some(g.decay_moment_amplitude_nm)),
    ("decay_strain_amplitude", |g| g.decay_strain_amplitude),
    ("dead_load_moment_Nm", |g| Some(g.dead_load_moment_nm)),
    ("total_moment_utilisation", |g| g.total_moment_utilisation),
    ("bridge_mode_moment_amplitude_Nm", |g| g.bridge_mode_moment_amplitude_nm),
    ("bridge_mode_strain_amplitude", |g| g.bridge_mode_strain_amplitude),
    ("bridge_mode_accel_amplitude_m_s2", |g| g.bridge_mode_accel_amplitude_m_s2),
];

/// The columns of one `DIR/girders/` part, filled a scenario at a time
/// (like [`SummaryColumns`]); the arrays are exactly [`girders_batch`]'s.
pub struct GirderColumns {
    ids: UInt64Builder,
    girder: UInt32Builder,
    values: Vec<Float64Builder>,
}

impl GirderColumns {
    /// Empty columns with room for `rows` member rows.
    pub fn new(rows: usize) -> Self {
        GirderColumns {
            ids: UInt64Builder::with_capacity(rows),
            girder: UInt32Builder::with_capacity(rows),
            values: GIRDER_VALUES.iter().map(|_| Float64Builder::with_capacity(rows)).collect(),
        }
    }

    /// Appends the member rows of one scenario (none when it failed).
    pub fn push(&mut self, r: &Row) {
        for g in r.summary.iter().flat_map(|s| &s.girders) {
            self.ids.append_value(r.id);
            self.girder.append_value(g.girder);
            for (b, (_, f)) in self.values.iter_mut().zip(GIRDER_VALUES) {
                b.append_option(f(g).filter(|x| x.is_finite()));
            }
        }
    }

    /// The member rows appended so far as one Arrow batch; the columns start empty again.
    pub fn finish(&mut self) -> Result<RecordBatch, arrow_schema::ArrowError> {
        let mut cols: Vec<ArrayRef> = vec![Arc::new(self.ids.finish()), Arc::new(self.girder.finish())];
        cols.extend(self.values.iter_mut().map(|b| Arc::new(b.finish()) as ArrayRef));
        RecordBatch::try_new(Arc::new(girders_schema()), cols)
    }
}
