//! The limit-height sink: `DIR/limits.parquet` (one row per configuration)
//! and the height-selection table printed for a test plan. It knows rows and
//! columns, not sweeps: [`crate::sweep::limit::table`] builds its input.

use crate::error::{Error, Result};
use arrow_array::builder::{BooleanBuilder, Float64Builder, StringBuilder, UInt32Builder};
use arrow_array::{ArrayRef, RecordBatch};
use arrow_schema::{DataType, Field, Schema};
use parquet::file::metadata::KeyValue;
use std::path::Path;
use std::sync::Arc;

/// The outcome for one configuration (serde: the `limit` checkpoint keeps it).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct LimitResult {
    /// Group index (configuration of the non-height axes).
    pub group: u64,
    /// The configuration's swept values (non-height axes, column order).
    pub params: Vec<toml::Value>,
    /// The target used, in the criterion's unit.
    pub target: f64,
    /// Limit height, m (None: not reached in the bracket).
    pub limit_height: Option<f64>,
    /// Minimum useful height, m (None: not asked or not reached).
    pub min_useful_height: Option<f64>,
    /// Solves performed.
    pub iterations: u32,
    /// "ok", "not reached", "non-monotone: ...", or the error.
    pub status: String,
    /// Recommended height range, m: [minimum useful, limit less its margin].
    pub recommended: Option<(f64, f64)>,
    /// The one recommended height, m.
    pub recommended_height: Option<f64>,
    /// What decided it: "signal", "limit", "liftoff", "max_height", or why none exists.
    pub recommended_by: String,
    /// Least height with a lift-off after touchdown, m (None: none in the bracket, or not searched).
    pub liftoff_onset: Option<f64>,
    /// Least height whose free-decay signal reaches `signal_margin` × the threshold, m.
    pub signal_height: Option<f64>,
    /// Dead-load moment at the section, N·m.
    pub dead_load_moment: f64,
    /// Space model: the row's girder — the member whose criterion is reached
    /// first (not reached: the closest to its target at the recommended
    /// height), or the followed one; 1-based.
    pub governing_girder: Option<u32>,
    /// The gauge whose signal decided the minimum useful or recommended
    /// height (the weakest of the gauges there), 1-based; the studied girder in the η model.
    pub signal_girder: Option<u32>,
    /// The gauged members whose signal was judged, 1-based (default: the row's girder).
    pub gauges: Vec<u32>,
    /// Vehicle peak moment at the recommended height, N·m.
    pub peak_moment_at_recommended: Option<f64>,
    /// Vehicle peak strain at the recommended height.
    pub peak_strain_at_recommended: Option<f64>,
    /// The signal (of `[limit] signal`) at the recommended height (strain, or m/s² for an accel threshold).
    pub signal_at_recommended: Option<f64>,
    /// The criterion at the recommended height over its target, on the
    /// limit's basis (dead + vehicle with `moment_basis = "total"`).
    pub utilisation_at_recommended: Option<f64>,
    /// The search did not finish: the configuration was refused (invalid,
    /// no design moment, no capacity left) or a solve failed; `status` says why.
    #[serde(default)]
    pub failed: bool,
}

/// A height-selection table: what the sink writes and prints.
#[derive(Debug, Clone)]
pub struct LimitTable<'a> {
    /// Configuration columns (swept parameters other than the height): name, whether text.
    pub config: Vec<(String, bool)>,
    /// Criterion name ("moment", "strain", ...).
    pub criterion: &'static str,
    /// Unit the target is printed in.
    pub target_unit: &'static str,
    /// Factor from SI to that unit.
    pub target_scale: f64,
    /// "vehicle" or "total".
    pub moment_basis: &'static str,
    /// The signal the minimum useful height judged: "bridge-mode" or "decay".
    pub signal_rule: &'static str,
    /// Lines explaining the table, printed above it.
    pub explain: Vec<String>,
    /// Key-value provenance for the file.
    pub provenance: Vec<(String, String)>,
    /// One row per configuration.
    pub rows: &'a [LimitResult],
}

/// Writes `DIR/limits.parquet` atomically.
pub fn write(path: &Path, table: &LimitTable) -> Result<()> {
    let (cfg, rows) = (&table.config, table.rows);
    // Text, whole-number (deck.girder) or float, as in the summary.
    let (mut fields, mut arrays) = super::summary::config_columns(cfg, rows, |r| &r.params);
    let mut crit = StringBuilder::new();
    let mut status = StringBuilder::new();
    let mut iters = UInt32Builder::new();
    for r in rows {
        crit.append_value(table.criterion);
        status.append_value(&r.status);
        iters.append_value(r.iterations);
    }
    let f64col = |f: &dyn Fn(&LimitResult) -> Option<f64>| -> ArrayRef {
        let mut b = Float64Builder::new();
        for r in rows {
            b.append_option(f(r).filter(|x| x.is_finite()));
        }
        Arc::new(b.finish())
    };
    fields.push(Field::new("criterion", DataType::Utf8, false));
    arrays.push(Arc::new(crit.finish()));
    let named: Vec<(&str, ArrayRef)> = vec![
        ("target", f64col(&|r| Some(r.target))),
        ("limit_height_m", f64col(&|r| r.limit_height)),
        ("min_useful_height_m", f64col(&|r| r.min_useful_height)),
    ];
    for (n, a) in named {
        fields.push(Field::new(n, DataType::Float64, true));
        arrays.push(a);
    }
    fields.push(Field::new("iterations", DataType::UInt32, false));
    arrays.push(Arc::new(iters.finish()));
    fields.push(Field::new("status", DataType::Utf8, false));
    arrays.push(Arc::new(status.finish()));
    let ext: Vec<(&str, ArrayRef)> = vec![
        ("recommended_min_m", f64col(&|r| r.recommended.map(|x| x.0))),
        ("recommended_max_m", f64col(&|r| r.recommended.map(|x| x.1))),
        ("peak_moment_at_recommended_Nm", f64col(&|r| r.peak_moment_at_recommended)),
        ("peak_strain_at_recommended", f64col(&|r| r.peak_strain_at_recommended)),
        ("recommended_height_m", f64col(&|r| r.recommended_height)),
        ("liftoff_onset_m", f64col(&|r| r.liftoff_onset)),
        ("signal_height_m", f64col(&|r| r.signal_height)),
        ("signal_at_recommended", f64col(&|r| r.signal_at_recommended)),
        ("dead_load_moment_Nm", f64col(&|r| Some(r.dead_load_moment))),
        ("utilisation_at_recommended", f64col(&|r| r.utilisation_at_recommended)),
    ];
    for (n, a) in ext {
        fields.push(Field::new(n, DataType::Float64, true));
        arrays.push(a);
    }
    let mut by = StringBuilder::new();
    let mut basis = StringBuilder::new();
    for r in rows {
        by.append_value(&r.recommended_by);
        basis.append_value(table.moment_basis);
    }
    fields.push(Field::new("recommended_by", DataType::Utf8, false));
    arrays.push(Arc::new(by.finish()));
    fields.push(Field::new("moment_basis", DataType::Utf8, false));
    arrays.push(Arc::new(basis.finish()));
    let mut gov = UInt32Builder::new();
    for r in rows {
        gov.append_option(r.governing_girder);
    }
    fields.push(Field::new("governing_girder", DataType::UInt32, true));
    arrays.push(Arc::new(gov.finish()));
    let mut sg = UInt32Builder::new();
    let mut gauges = StringBuilder::new();
    for r in rows {
        sg.append_option(r.signal_girder);
        let g: Vec<String> = r.gauges.iter().map(|g| g.to_string()).collect();
        gauges.append_value(g.join(","));
    }
    fields.push(Field::new("signal_girder", DataType::UInt32, true));
    arrays.push(Arc::new(sg.finish()));
    fields.push(Field::new("gauges", DataType::Utf8, false));
    arrays.push(Arc::new(gauges.finish()));
    let mut rule = StringBuilder::new();
    for _ in rows {
        rule.append_value(table.signal_rule);
    }
    fields.push(Field::new("signal_rule", DataType::Utf8, false));
    arrays.push(Arc::new(rule.finish()));
    let mut failed = BooleanBuilder::new();
    for r in rows {
        failed.append_value(r.failed);
    }
    fields.push(Field::new("search_failed", DataType::Boolean, false));
    arrays.push(Arc::new(failed.finish()));
    let schema = Arc::new(Schema::new(fields));
    let batch = RecordBatch::try_new(schema.clone(), arrays)
        .map_err(|e| Error::Output { path: path.to_path_buf(), message: e.to_string() })?;
    let kv: Vec<KeyValue> = table.provenance.iter().map(|(k, v)| KeyValue::new(k.clone(), v.clone())).collect();
    super::parquet::write_atomic(path, &batch, super::parquet::properties(&schema, 65_536, kv))
}

fn cm(x: Option<f64>) -> String {
    x.map_or("—".into(), |v| format!("{:.1}", 100.0 * v))
}

/// Prints the height-selection table (heights in cm, moments in kN·m, strain in µε).
pub fn print_table(table: &LimitTable) {
    let (cfg, rows, unit) = (&table.config, table.rows, table.target_unit);
    for line in &table.explain {
        println!("{line}");
    }
    let mut head: Vec<String> = cfg.iter().map(|(k, _)| k.clone()).collect();
    let space = rows.iter().any(|r| r.governing_girder.is_some());
    if space {
        head.push("girder".into());
        head.push("signal on".into());
    }
    let w = head.iter().map(|h| h.len().max(10)).collect::<Vec<_>>();
    let mut line = String::new();
    for (h, w) in head.iter().zip(&w) {
        line.push_str(&format!("{h:>w$}  "));
    }
    println!(
        "{line}{:>10}  {:>9}  {:>10}  {:>9}  {:>10}  {:>11}  {:>13}  {:>13}  {:>9}  {:>9}  status",
        format!("target {unit}"),
        "limit cm",
        "useful cm",
        "lift cm",
        "rec. cm",
        "by",
        "range cm",
        "M at rec kN·m",
        "ε at rec µε",
        "U at rec"
    );
    for r in rows {
        let mut line = String::new();
        for (j, w) in w.iter().enumerate() {
            let v = match (r.params.get(j), j - j.min(cfg.len())) {
                (Some(toml::Value::String(s)), _) => s.clone(),
                (Some(v), _) => v.to_string(),
                (None, 0) => r.governing_girder.map_or("—".into(), |g| format!("girder {g}")),
                (None, _) => {
                    let g: Vec<String> = r.gauges.iter().map(|g| g.to_string()).collect();
                    match r.signal_girder {
                        Some(s) if r.gauges.len() > 1 => format!("{s} of {}", g.join(",")),
                        Some(s) => format!("girder {s}"),
                        None => "—".into(),
                    }
                }
            };
            line.push_str(&format!("{v:>w$}  "));
        }
        let target = if table.criterion == "liftoff" { 1.0 } else { r.target * table.target_scale };
        let rec = r.recommended.map_or("—".into(), |(a, b)| format!("{:.1}–{:.1}", 100.0 * a, 100.0 * b));
        let by = r.recommended_by.split(':').next().unwrap_or("");
        // On the limit's basis: the dead load's moment added on the total basis.
        let dead = if table.moment_basis == "total" { r.dead_load_moment } else { 0.0 };
        println!(
            "{line}{:>10.1}  {:>9}  {:>10}  {:>9}  {:>10}  {:>11}  {:>13}  {:>13}  {:>9}  {:>9}  {}{}",
            target,
            cm(r.limit_height),
            cm(r.min_useful_height),
            cm(r.liftoff_onset),
            cm(r.recommended_height),
            by,
            rec,
            r.peak_moment_at_recommended.map_or("—".into(), |m| format!("{:.1}", (m + dead) / 1e3)),
            // Strain is linear in the moment: the same basis by the same factor.
            r.peak_strain_at_recommended
                .zip(r.peak_moment_at_recommended)
                .map_or("—".into(), |(e, m)| format!("{:.1}", if m != 0.0 { e * (m + dead) / m } else { e } * 1e6)),
            r.utilisation_at_recommended.map_or("—".into(), |u| format!("{:.0} %", 100.0 * u)),
            r.status,
            if r.recommended_by.starts_with("none") { format!(" ({})", r.recommended_by) } else { String::new() }
        );
    }
}
