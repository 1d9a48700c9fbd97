//! The robust-height sink: `DIR/robust.parquet` (one row per configuration
//! of a sampled sweep's other axes, docs/output.md#robust) and the table
//! `limit` prints for it. It knows rows and columns;
//! [`crate::sweep::robust::robust`] builds its input.

use crate::error::{Error, Result};
use arrow_array::builder::{Float64Builder, StringBuilder, UInt64Builder};
use arrow_array::{ArrayRef, RecordBatch};
use arrow_schema::{DataType, Field, Schema};
use parquet::file::metadata::KeyValue;
use std::path::Path;
use std::sync::Arc;

/// One quantile with its distribution-free 95 % bounds, m (+∞: beyond the bracket).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quantile {
    pub value: f64,
    pub lo: f64,
    pub hi: f64,
}

/// One configuration of the other axes: its robust heights.
#[derive(Debug, Clone)]
pub struct RobustRow {
    /// The configuration's values (the sweep's axes other than the sample's and the height's).
    pub params: Vec<toml::Value>,
    /// Samples whose searches finished (n of the quantiles).
    pub samples: u64,
    /// Samples whose search failed or was refused (not counted; `limits.parquet`'s status says why).
    pub failed_samples: u64,
    /// `[limit] confidence`.
    pub confidence: f64,
    /// The (1 − c)-quantile of the limit heights.
    pub limit_height: Quantile,
    /// The (1 − c)-quantile of the lift-off onsets (NaN: not searched).
    pub liftoff_onset: Quantile,
    /// The c-quantile of the signal heights (NaN: no sensor threshold).
    pub signal_height: Quantile,
    /// The c-quantile of the minimum useful heights (NaN: no sensor threshold).
    pub min_useful_height: Quantile,
    /// The robust recommended height, m.
    pub recommended: Option<f64>,
    /// What decided it ("signal", "limit", "liftoff", "max_height", "bracket"), or "none: why".
    pub recommended_by: String,
    /// Share of the samples whose limit height is at or below the recommended height.
    pub p_exceed: Option<f64>,
    /// Share whose lift-off onset is at or below it (None: not searched).
    pub p_liftoff: Option<f64>,
    /// Share whose signal height is at or below it (None: no sensor threshold).
    pub p_signal: Option<f64>,
    /// Share whose minimum useful height is at or below it: the trucks whose
    /// signal reaches the threshold itself there (None: no sensor threshold).
    pub p_useful: Option<f64>,
    /// The answer in words.
    pub statement: String,
}

/// The robust table: configuration columns and rows, in words and provenance.
#[derive(Debug, Clone)]
pub struct RobustTable {
    /// Configuration columns: name, whether text.
    pub config: Vec<(String, bool)>,
    pub rows: Vec<RobustRow>,
    /// Lines explaining the table, printed above it.
    pub explain: Vec<String>,
    pub provenance: Vec<(String, String)>,
}

/// File name of the robust table in the output directory.
pub const FILE: &str = "robust.parquet";

/// Writes `DIR/robust.parquet` atomically. Heights beyond the bracket are
/// +∞ (a quantile the samples do not reach), a bound the samples cannot
/// give ±∞; a quantile that does not apply (no sensor threshold, lift-off
/// not searched) is null.
pub fn write(path: &Path, table: &RobustTable) -> Result<()> {
    let rows = &table.rows;
    // Text, whole-number (deck.girder) or float, as in the summary.
    let (mut fields, mut arrays) = super::summary::config_columns(&table.config, rows, |r| &r.params);
    let u64col = |f: &dyn Fn(&RobustRow) -> u64| -> ArrayRef {
        let mut b = UInt64Builder::new();
        for r in rows {
            b.append_value(f(r));
        }
        Arc::new(b.finish())
    };
    fields.push(Field::new("samples", DataType::UInt64, false));
    arrays.push(u64col(&|r| r.samples));
    fields.push(Field::new("failed_samples", DataType::UInt64, false));
    arrays.push(u64col(&|r| r.failed_samples));
    let f64col = |f: &dyn Fn(&RobustRow) -> Option<f64>| -> ArrayRef {
        let mut b = Float64Builder::new();
        for r in rows {
            b.append_option(f(r).filter(|x| !x.is_nan()));
        }
        Arc::new(b.finish())
    };
    let mut named: Vec<(String, ArrayRef)> = vec![("confidence".into(), f64col(&|r| Some(r.confidence)))];
    type Pick = fn(&RobustRow) -> Quantile;
    let quantiles: [(&str, Pick); 4] = [
        ("limit_height", |r| r.limit_height),
        ("liftoff_onset", |r| r.liftoff_onset),
        ("signal_height", |r| r.signal_height),
        ("min_useful_height", |r| r.min_useful_height),
    ];
    for (name, q) in quantiles {
        named.push((format!("{name}_q_m"), f64col(&|r| Some(q(r).value))));
        named.push((format!("{name}_q_lo_m"), f64col(&|r| Some(q(r).lo))));
        named.push((format!("{name}_q_hi_m"), f64col(&|r| Some(q(r).hi))));
    }
    named.push(("robust_recommended_height_m".into(), f64col(&|r| r.recommended)));
    for (n, a) in named {
        fields.push(Field::new(n, DataType::Float64, true));
        arrays.push(a);
    }
    let strcol = |f: &dyn Fn(&RobustRow) -> &str| -> ArrayRef {
        let mut b = StringBuilder::new();
        for r in rows {
            b.append_value(f(r));
        }
        Arc::new(b.finish())
    };
    fields.push(Field::new("robust_recommended_by", DataType::Utf8, false));
    arrays.push(strcol(&|r| &r.recommended_by));
    let probabilities: Vec<(&str, ArrayRef)> = vec![
        ("p_exceed_at_recommended", f64col(&|r| r.p_exceed)),
        ("p_liftoff_at_recommended", f64col(&|r| r.p_liftoff)),
        ("p_signal_at_recommended", f64col(&|r| r.p_signal)),
        ("p_useful_at_recommended", f64col(&|r| r.p_useful)),
    ];
    for (n, a) in probabilities {
        fields.push(Field::new(n, DataType::Float64, true));
        arrays.push(a);
    }
    fields.push(Field::new("statement", DataType::Utf8, false));
    arrays.push(strcol(&|r| &r.statement));
    let schema = Arc::new(Schema::new(fields));
    let batch = RecordBatch::try_new(schema.clone(), arrays)
        .map_err(|e| Error::Output { path: path.to_path_buf(), message: e.to_string() })?;
    let kv: Vec<KeyValue> = table.provenance.iter().map(|(k, v)| KeyValue::new(k.clone(), v.clone())).collect();
    super::parquet::write_atomic(path, &batch, super::parquet::properties(&schema, 65_536, kv))
}

/// A quantile in cm with its bounds ("9.8 [9.5–10.1]"; "—" not applicable, "> bracket" beyond it).
fn cm(q: Quantile) -> String {
    let one = |x: f64| {
        if x.is_nan() {
            "—".to_string()
        } else if x == f64::INFINITY {
            "∞".to_string()
        } else if x == f64::NEG_INFINITY {
            "−∞".to_string()
        } else {
            format!("{:.1}", 100.0 * x)
        }
    };
    if q.value.is_nan() {
        return "—".into();
    }
    format!("{} [{}–{}]", one(q.value), one(q.lo), one(q.hi))
}

/// Prints the robust table, then each configuration's answer in words.
pub fn print_table(table: &RobustTable) {
    for line in &table.explain {
        println!("{line}");
    }
    let head: Vec<String> = table.config.iter().map(|(k, _)| k.clone()).collect();
    let w: Vec<usize> = head.iter().map(|h| h.len().max(8)).collect();
    let mut line = String::new();
    for (h, w) in head.iter().zip(&w) {
        line.push_str(&format!("{h:>w$}  "));
    }
    println!(
        "{line}{:>7}  {:>18}  {:>18}  {:>18}  {:>8}  {:>10}  {:>8}  {:>8}  {:>8}",
        "samples", "limit q cm", "lift q cm", "signal q cm", "rec. cm", "by", "p_exceed", "p_lift", "p_signal"
    );
    let p = |x: Option<f64>| x.map_or("—".to_string(), |x| format!("{:.3}", x));
    for r in &table.rows {
        let mut line = String::new();
        for (j, w) in w.iter().enumerate() {
            let v = match &r.params[j] {
                toml::Value::String(s) => s.clone(),
                v => v.to_string(),
            };
            line.push_str(&format!("{v:>w$}  "));
        }
        println!(
            "{line}{:>7}  {:>18}  {:>18}  {:>18}  {:>8}  {:>10}  {:>8}  {:>8}  {:>8}",
            r.samples,
            cm(r.limit_height),
            cm(r.liftoff_onset),
            cm(r.signal_height),
            r.recommended.map_or("—".into(), |h| format!("{:.1}", 100.0 * h)),
            r.recommended_by.split(':').next().unwrap_or(""),
            p(r.p_exceed),
            p(r.p_liftoff),
            p(r.p_signal)
        );
    }
    for (i, r) in table.rows.iter().enumerate() {
        let cfg: Vec<String> = table
            .config
            .iter()
            .zip(&r.params)
            .map(|((k, _), v)| match v {
                toml::Value::String(s) => format!("{k} = {s}"),
                v => format!("{k} = {v}"),
            })
            .collect();
        let at = if cfg.is_empty() { String::new() } else { format!(" ({})", cfg.join(", ")) };
        println!("  {}{at}: {}", i + 1, r.statement);
    }
}
