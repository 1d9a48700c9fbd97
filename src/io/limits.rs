//! The limit-height sink: `DIR/limits.parquet` (one row per configuration)
//! and the height-selection table printed for a test plan.

use crate::error::{Error, Result};
use crate::sweep::limit::LimitResult;
use crate::sweep::{LimitSpec, Sweep, HEIGHT};
use arrow_array::builder::{Float64Builder, StringBuilder, UInt32Builder};
use arrow_array::{ArrayRef, RecordBatch};
use arrow_schema::{DataType, Field, Schema};
use parquet::file::metadata::KeyValue;
use std::path::Path;
use std::sync::Arc;

fn config_columns(sweep: &Sweep) -> Vec<(String, bool)> {
    sweep.swept_columns().into_iter().filter(|(k, _)| k != HEIGHT).collect()
}

/// Writes `DIR/limits.parquet` atomically.
pub fn write(path: &Path, sweep: &Sweep, spec: &LimitSpec, rows: &[LimitResult]) -> Result<()> {
    let cfg = config_columns(sweep);
    let mut fields: Vec<Field> = Vec::new();
    let mut arrays: Vec<ArrayRef> = Vec::new();
    for (j, (k, text)) in cfg.iter().enumerate() {
        fields.push(Field::new(k, if *text { DataType::Utf8 } else { DataType::Float64 }, true));
        if *text {
            let mut b = StringBuilder::new();
            for r in rows {
                b.append_value(match &r.params[j] {
                    toml::Value::String(s) => s.clone(),
                    v => v.to_string(),
                });
            }
            arrays.push(Arc::new(b.finish()));
        } else {
            let mut b = Float64Builder::new();
            for r in rows {
                b.append_option(match &r.params[j] {
                    toml::Value::Float(x) => Some(*x),
                    toml::Value::Integer(i) => Some(*i as f64),
                    _ => None,
                });
            }
            arrays.push(Arc::new(b.finish()));
        }
    }
    let mut crit = StringBuilder::new();
    let mut status = StringBuilder::new();
    let mut iters = UInt32Builder::new();
    for r in rows {
        crit.append_value(spec.criterion.name());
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
    ];
    for (n, a) in ext {
        fields.push(Field::new(n, DataType::Float64, true));
        arrays.push(a);
    }
    let mut by = StringBuilder::new();
    let mut basis = StringBuilder::new();
    for r in rows {
        by.append_value(&r.recommended_by);
        basis.append_value(spec.moment_basis.name());
    }
    fields.push(Field::new("recommended_by", DataType::Utf8, false));
    arrays.push(Arc::new(by.finish()));
    fields.push(Field::new("moment_basis", DataType::Utf8, false));
    arrays.push(Arc::new(basis.finish()));
    let schema = Arc::new(Schema::new(fields));
    let batch = RecordBatch::try_new(schema.clone(), arrays)
        .map_err(|e| Error::Output { path: path.to_path_buf(), message: e.to_string() })?;
    let kv = vec![
        KeyValue::new("bumpsweep_version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        KeyValue::new("sweep_file".to_string(), sweep.file.clone()),
        KeyValue::new("sweep_hash".to_string(), crate::sweep::run::sweep_hash(sweep)),
        KeyValue::new("limit".to_string(), format!("{spec:?}")),
    ];
    super::summary::write_atomic(path, &batch, super::summary::properties(&schema, 65_536, kv))
}

/// The criterion and its basis in words.
pub fn describe(spec: &LimitSpec) -> String {
    use crate::sweep::Criterion;
    let first = "limit = least height where";
    match spec.criterion {
        Criterion::Moment | Criterion::Strain => format!("{first} {} reaches the target", spec.moment_basis.words()),
        Criterion::Deflection => format!("{first} the vehicle-induced peak deflection reaches the target"),
        Criterion::Liftoff => format!("{first} a tire first leaves the deck after touchdown"),
    }
}

fn cm(x: Option<f64>) -> String {
    x.map_or("—".into(), |v| format!("{:.1}", 100.0 * v))
}

/// Prints the height-selection table (heights in cm, moments in kN·m, strain in µε).
pub fn print_table(sweep: &Sweep, spec: &LimitSpec, rows: &[LimitResult]) {
    let cfg = config_columns(sweep);
    let unit = match spec.criterion {
        crate::sweep::Criterion::Moment => "kN·m",
        crate::sweep::Criterion::Strain => "µε",
        crate::sweep::Criterion::Deflection => "mm",
        crate::sweep::Criterion::Liftoff => "",
    };
    println!("Height selection ({}: {})", spec.criterion.name(), describe(spec));
    if let Some(sig) = spec.min_signal {
        let (what, thr) = match sig {
            crate::sweep::Signal::Strain(x) => ("strain", format!("{:.1} µε", x * 1e6)),
            crate::sweep::Signal::Accel(x) => ("acceleration", format!("{x} m/s²")),
        };
        println!(
            "  useful = least height whose free-decay signal — the largest {what} excursion from the final static \
             value after touchdown (not the peak, which includes the static part) — reaches {thr}"
        );
        println!(
            "  recommended = least height whose signal reaches {}× that, capped by the limit less {:.0} %{}, and {:.1} cm; \
             `by` names the constraint that decided it; range = [useful, limit less its margin]",
            spec.signal_margin,
            100.0 * spec.margin,
            if spec.avoid_liftoff { ", the lift-off onset" } else { "" },
            100.0 * spec.max_height
        );
    } else {
        println!(
            "  recommended = the largest height within the limit less {:.0} %{} and {:.1} cm (no sensor threshold given)",
            100.0 * spec.margin,
            if spec.avoid_liftoff { ", the lift-off onset" } else { "" },
            100.0 * spec.max_height
        );
    }
    let head: Vec<String> = cfg.iter().map(|(k, _)| k.clone()).collect();
    let w = head.iter().map(|h| h.len().max(10)).collect::<Vec<_>>();
    let mut line = String::new();
    for (h, w) in head.iter().zip(&w) {
        line.push_str(&format!("{h:>w$}  "));
    }
    println!(
        "{line}{:>10}  {:>9}  {:>10}  {:>9}  {:>10}  {:>11}  {:>13}  {:>12}  {:>9}  status",
        format!("target {unit}"),
        "limit cm",
        "useful cm",
        "lift cm",
        "rec. cm",
        "by",
        "range cm",
        "M at rec kN·m",
        "ε at rec µε"
    );
    for r in rows {
        let mut line = String::new();
        for (j, w) in w.iter().enumerate() {
            let v = match &r.params[j] {
                toml::Value::String(s) => s.clone(),
                v => v.to_string(),
            };
            line.push_str(&format!("{v:>w$}  "));
        }
        let target = match spec.criterion {
            crate::sweep::Criterion::Moment => r.target / 1e3,
            crate::sweep::Criterion::Strain => r.target * 1e6,
            crate::sweep::Criterion::Deflection => r.target * 1e3,
            crate::sweep::Criterion::Liftoff => 1.0,
        };
        let rec = r.recommended.map_or("—".into(), |(a, b)| format!("{:.1}–{:.1}", 100.0 * a, 100.0 * b));
        let by = r.recommended_by.split(':').next().unwrap_or("");
        println!(
            "{line}{:>10.1}  {:>9}  {:>10}  {:>9}  {:>10}  {:>11}  {:>13}  {:>12}  {:>9}  {}{}",
            target,
            cm(r.limit_height),
            cm(r.min_useful_height),
            cm(r.liftoff_onset),
            cm(r.recommended_height),
            by,
            rec,
            r.peak_moment_at_recommended.map_or("—".into(), |m| format!("{:.1}", m / 1e3)),
            r.peak_strain_at_recommended.map_or("—".into(), |e| format!("{:.1}", e * 1e6)),
            r.status,
            if r.recommended_by.starts_with("none") { format!(" ({})", r.recommended_by) } else { String::new() }
        );
    }
}
