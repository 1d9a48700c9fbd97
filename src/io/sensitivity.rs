//! `DIR/sensitivity.parquet` (docs/output.md#sensitivity): the Sobol'
//! indices of a `saltelli` run, one row per (configuration, output,
//! parameter); and the summary columns the analysis reads.

use crate::error::{Error, Result};
use arrow_array::builder::{Float64Builder, StringBuilder};
use arrow_array::{Array, BooleanArray, RecordBatch, StringArray};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ProjectionMask;
use parquet::file::metadata::KeyValue;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One row of `sensitivity.parquet`.
#[derive(Debug, Clone, PartialEq)]
pub struct SensitivityRow {
    /// The configuration's values, in [`SensitivityTable::config`]'s order.
    pub params: Vec<toml::Value>,
    /// The output column.
    pub output: String,
    /// The sampled parameter (dotted key).
    pub parameter: String,
    /// First-order index, and the half-width of its bootstrap 95 % interval.
    pub s1: f64,
    /// See `s1`.
    pub s1_conf: f64,
    /// Total index, and the half-width of its bootstrap 95 % interval.
    pub st: f64,
    /// See `st`.
    pub st_conf: f64,
    /// Share of the base samples whose value was censored (0 for summary outputs).
    pub censored_share: f64,
}

/// The whole table with its configuration columns.
#[derive(Debug, Clone, Default)]
pub struct SensitivityTable {
    /// The configuration's columns (name, text?): the other sweep axes, then `bump_height_m`.
    pub config: Vec<(String, bool)>,
    /// The rows.
    pub rows: Vec<SensitivityRow>,
    /// Key-value provenance for the file's metadata.
    pub provenance: Vec<(String, String)>,
}

/// One f64 column's value of a row.
type Getter = fn(&SensitivityRow) -> f64;

/// Writes `table` to `path` atomically.
pub fn write(path: &Path, table: &SensitivityTable) -> Result<()> {
    let rows = &table.rows;
    // Text, whole-number (deck.girder) or float, as in the summary.
    let (mut fields, mut arrays) = super::summary::config_columns(&table.config, rows, |r| &r.params);
    for (name, get) in [
        ("output", (|r: &SensitivityRow| r.output.clone()) as fn(&SensitivityRow) -> String),
        ("parameter", |r| r.parameter.clone()),
    ] {
        let mut b = StringBuilder::new();
        for r in rows {
            b.append_value(get(r));
        }
        fields.push(Field::new(name, DataType::Utf8, false));
        arrays.push(Arc::new(b.finish()));
    }
    let cols: [(&str, Getter); 5] = [
        ("S1", |r| r.s1),
        ("S1_conf", |r| r.s1_conf),
        ("ST", |r| r.st),
        ("ST_conf", |r| r.st_conf),
        ("censored_share", |r| r.censored_share),
    ];
    for (name, get) in cols {
        let mut b = Float64Builder::new();
        for r in rows {
            // Undefined (an output that does not vary): null.
            b.append_option(Some(get(r)).filter(|x| x.is_finite()));
        }
        fields.push(Field::new(name, DataType::Float64, true));
        arrays.push(Arc::new(b.finish()));
    }
    let schema = Arc::new(Schema::new(fields));
    let batch = RecordBatch::try_new(schema.clone(), arrays)
        .map_err(|e| Error::Output { path: path.to_path_buf(), message: e.to_string() })?;
    let kv = table.provenance.iter().map(|(k, v)| KeyValue::new(k.clone(), v.clone())).collect();
    super::parquet::write_atomic(path, &batch, super::parquet::properties(&schema, 1 << 16, kv))
}

/// The summary columns an analysis reads: numbers (nulls as NaN) and text.
#[derive(Debug, Default)]
pub struct Columns {
    /// Rows read.
    pub rows: usize,
    /// Numeric columns by name.
    pub num: BTreeMap<String, Vec<f64>>,
    /// Text columns by name.
    pub text: BTreeMap<String, Vec<String>>,
}

fn parquet_files(dir: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    for e in std::fs::read_dir(dir)? {
        let p = e?.path();
        let name = p.file_name().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
        if name.starts_with('.') {
            continue;
        }
        if p.is_dir() {
            parquet_files(&p, out)?;
        } else if name.ends_with(".parquet") {
            out.push(p);
        }
    }
    Ok(())
}

/// Reads the columns `want` of the Parquet file `dir`, or of every part
/// below the directory `dir` (a missing column reads as NaN or "").
pub fn read_columns(dir: &Path, want: &[String]) -> Result<Columns> {
    let mut files = Vec::new();
    if dir.is_file() {
        files.push(dir.to_path_buf());
    } else {
        parquet_files(dir, &mut files).map_err(|e| Error::Io { path: dir.to_path_buf(), source: e })?;
    }
    files.sort();
    let mut c = Columns::default();
    for p in &files {
        let bad = |m: String| Error::Output { path: p.clone(), message: m };
        let f = std::fs::File::open(p).map_err(|e| Error::Io { path: p.clone(), source: e })?;
        let b = ParquetRecordBatchReaderBuilder::try_new(f).map_err(|e| bad(e.to_string()))?;
        let schema = b.parquet_schema().clone();
        let idx: Vec<usize> =
            (0..schema.num_columns()).filter(|&i| want.iter().any(|w| w == schema.column(i).name())).collect();
        let mask = ProjectionMask::leaves(&schema, idx);
        for batch in b.with_projection(mask).build().map_err(|e| bad(e.to_string()))? {
            let batch = batch.map_err(|e| bad(e.to_string()))?;
            for (i, field) in batch.schema().fields().iter().enumerate() {
                let a = batch.column(i);
                if let Some(x) = a.as_any().downcast_ref::<BooleanArray>() {
                    let v = c.num.entry(field.name().clone()).or_default();
                    v.resize(c.rows, f64::NAN);
                    v.extend(
                        (0..x.len()).map(|j| if x.is_valid(j) { f64::from(u8::from(x.value(j))) } else { f64::NAN }),
                    );
                } else if let Some(x) = a.as_any().downcast_ref::<StringArray>() {
                    let v = c.text.entry(field.name().clone()).or_default();
                    v.resize(c.rows, String::new());
                    v.extend((0..x.len()).map(|j| if x.is_valid(j) { x.value(j).to_string() } else { String::new() }));
                } else {
                    let v = c.num.entry(field.name().clone()).or_default();
                    v.resize(c.rows, f64::NAN);
                    v.extend(super::plot::num_column(a.as_ref()).unwrap_or_else(|| vec![f64::NAN; a.len()]));
                }
            }
            c.rows += batch.num_rows();
        }
    }
    for v in c.num.values_mut() {
        v.resize(c.rows, f64::NAN);
    }
    for v in c.text.values_mut() {
        v.resize(c.rows, String::new());
    }
    Ok(c)
}

/// The key-value metadata `key` of the Parquet file `path` (None: absent).
pub fn key_value(path: &Path, key: &str) -> Result<Option<String>> {
    let f = std::fs::File::open(path).map_err(|e| Error::Io { path: path.to_path_buf(), source: e })?;
    let b = ParquetRecordBatchReaderBuilder::try_new(f)
        .map_err(|e| Error::Output { path: path.to_path_buf(), message: e.to_string() })?;
    let kv = b.metadata().file_metadata().key_value_metadata();
    Ok(kv.and_then(|kv| kv.iter().find(|x| x.key == key).and_then(|x| x.value.clone())))
}

/// A configuration value as the table shows it.
fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Prints, per output and configuration, the parameters ranked by ST.
pub fn print_table(table: &SensitivityTable) {
    let mut groups: BTreeMap<(String, String), Vec<&SensitivityRow>> = BTreeMap::new();
    let mut order: Vec<(String, String)> = Vec::new();
    for r in &table.rows {
        // A limit output's height is null (its search spans the bracket).
        let cfg: Vec<String> = table
            .config
            .iter()
            .zip(&r.params)
            .filter(|(_, v)| !matches!(v, toml::Value::String(s) if s.is_empty()))
            .map(|((k, _), v)| format!("{k} = {}", value_text(v)))
            .collect();
        let key = (r.output.clone(), cfg.join(", "));
        if !groups.contains_key(&key) {
            order.push(key.clone());
        }
        groups.entry(key).or_default().push(r);
    }
    let mut last_output = String::new();
    for key in order {
        if key.0 != last_output {
            println!("{}:", key.0);
            last_output = key.0.clone();
        }
        let mut rows = groups[&key].clone();
        let censored = rows.first().map_or(0.0, |r| r.censored_share);
        let at = if key.1.is_empty() { "over the limit searches".to_string() } else { format!("at {}", key.1) };
        if censored > 0.0 {
            println!("  {at} ({:.1} % of the values beyond the bracket, counted at its top):", 100.0 * censored);
        } else {
            println!("  {at}:");
        }
        rows.sort_by(|a, b| b.st.total_cmp(&a.st).then(a.parameter.cmp(&b.parameter)));
        for r in rows {
            if r.st.is_finite() {
                println!(
                    "    {:<40} ST {:>6.3} ± {:.3}   S1 {:>6.3} ± {:.3}",
                    r.parameter, r.st, r.st_conf, r.s1, r.s1_conf
                );
            } else {
                println!("    {:<40} —  (the output does not vary here)", r.parameter);
            }
        }
    }
}
