//! Time-history writer: CSV, or Parquet (written as every sink's, see
//! [`super::parquet`]) when the name does not end in `.csv`.
//!
//! Written to a hidden temporary name beside the target and renamed when
//! complete, so a reader never sees a torn file.

use crate::error::{Error, Result};
use crate::model::Model;
use crate::solver::History;
use arrow_array::{ArrayRef, Float64Array, RecordBatch, UInt8Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::DEFAULT_MAX_ROW_GROUP_ROW_COUNT;
use std::io::Write;
use std::path::Path;
use std::sync::Arc;

/// Column names and values of a history, in output order.
pub fn columns(model: &Model, h: &History) -> Vec<(String, Vec<f64>)> {
    let mut cols = vec![
        ("t_s".to_string(), h.t.clone()),
        ("deflection_m".to_string(), h.deflection.clone()),
        ("moment_Nm".to_string(), h.moment.clone()),
    ];
    if model.y_bottom.is_some() {
        cols.push(("strain".into(), h.moment.iter().map(|m| model.strain(*m).unwrap_or(0.0)).collect()));
    }
    cols.push(("accel_m_s2".into(), h.accel.clone()));
    for (k, t) in h.tire.iter().enumerate() {
        cols.push((tire_column(model, k), t.clone()));
    }
    for (name, dof) in model.vehicle.dof_names().into_iter().zip(&h.dofs) {
        cols.push((name, dof.clone()));
    }
    cols.extend(member_columns(model, h));
    cols
}

/// History column of tire `k`: `tire_force_K_N` (axle K), or
/// `tire_force_K_left_N` / `_right_N` for the 3-D truck's wheels.
pub fn tire_column(model: &Model, k: usize) -> String {
    let t = &model.tires[k];
    match t.side {
        0 => format!("tire_force_{}_N", t.axle + 1),
        s if s < 0 => format!("tire_force_{}_left_N", t.axle + 1),
        _ => format!("tire_force_{}_right_N", t.axle + 1),
    }
}

/// `moment_G_Nm` and `deflection_G_m` of every member G (1-based, in deck
/// order) when the bridge model has more than one.
fn member_columns(model: &Model, h: &History) -> Vec<(String, Vec<f64>)> {
    let mut ranks: Vec<(usize, usize)> = (0..h.member_moment.len()).map(|m| (model.bridge.member(m), m)).collect();
    ranks.sort();
    let mut cols = Vec::new();
    for &(j, m) in &ranks {
        cols.push((format!("moment_{}_Nm", j + 1), h.member_moment[m].clone()));
    }
    for &(j, m) in &ranks {
        cols.push((format!("deflection_{}_m", j + 1), h.member_deflection[m].clone()));
    }
    cols
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |source| Error::Io { path: path.to_path_buf(), source }
}

/// Writes `h` to `path` (CSV when it ends in `.csv`, else Parquet, with
/// the key-value `provenance` in its metadata).
pub fn write(path: &Path, model: &Model, h: &History, provenance: &[(String, String)]) -> Result<()> {
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv")) {
        super::atomic::replace_with(path, |tmp| write_csv(tmp, model, h))
    } else {
        write_parquet(path, model, h, provenance)
    }
}

fn write_csv(tmp: &Path, model: &Model, h: &History) -> Result<()> {
    let cols = columns(model, h);
    let f = std::fs::File::create(tmp).map_err(io_err(tmp))?;
    let mut w = std::io::BufWriter::new(f);
    let mut header: Vec<String> = vec!["t_s".into(), "stage".into()];
    header.extend(cols.iter().skip(1).map(|c| c.0.clone()));
    writeln!(w, "{}", header.join(",")).map_err(io_err(tmp))?;
    for i in 0..h.t.len() {
        let mut line = format!("{:.9},{}", h.t[i], h.stage[i]);
        for c in cols.iter().skip(1) {
            line.push_str(&format!(",{:.12e}", c.1[i]));
        }
        writeln!(w, "{line}").map_err(io_err(tmp))?;
    }
    let f = w.into_inner().map_err(|e| io_err(tmp)(e.into_error()))?;
    f.sync_all().map_err(io_err(tmp))
}

/// The Parquet history: `t_s`, `stage`, then every column of [`columns`], in one row group.
fn write_parquet(path: &Path, model: &Model, h: &History, provenance: &[(String, String)]) -> Result<()> {
    let cols = columns(model, h);
    let mut fields = vec![Field::new("t_s", DataType::Float64, false), Field::new("stage", DataType::UInt8, false)];
    let mut arrays: Vec<ArrayRef> =
        vec![Arc::new(Float64Array::from(h.t.clone())), Arc::new(UInt8Array::from(h.stage.clone()))];
    for (name, v) in cols.into_iter().skip(1) {
        fields.push(Field::new(name, DataType::Float64, false));
        arrays.push(Arc::new(Float64Array::from(v)));
    }
    let schema = Arc::new(Schema::new(fields));
    let batch = RecordBatch::try_new(schema.clone(), arrays)
        .map_err(|e| Error::Output { path: path.to_path_buf(), message: e.to_string() })?;
    let kv = provenance.iter().map(|(k, v)| KeyValue::new(k.clone(), v.clone())).collect();
    super::parquet::write_atomic(path, &batch, super::parquet::properties(&schema, DEFAULT_MAX_ROW_GROUP_ROW_COUNT, kv))
}

/// Writes the long-format histories of one sweep part: scenario_id, t_s, stage, section outputs, tire forces.
pub fn write_long(path: &Path, hists: &[(u64, (Model, History))], kv: &[KeyValue]) -> Result<()> {
    use arrow_array::{ArrayRef, Float64Array, RecordBatch, UInt64Array, UInt8Array};
    use arrow_schema::{DataType, Field, Schema};
    let k_ax = hists.first().map_or(0, |(_, (m, _))| m.n_tires);
    let mut id = Vec::new();
    let mut t = Vec::new();
    let mut stage = Vec::new();
    let n_member_cols = hists.first().map_or(0, |(_, (m, h))| member_columns(m, h).len());
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); 3 + k_ax + n_member_cols];
    for (sid, (m, h)) in hists {
        id.extend(std::iter::repeat_n(*sid, h.t.len()));
        t.extend_from_slice(&h.t);
        stage.extend_from_slice(&h.stage);
        cols[0].extend_from_slice(&h.deflection);
        cols[1].extend_from_slice(&h.moment);
        cols[2].extend_from_slice(&h.accel);
        for k in 0..k_ax {
            cols[3 + k].extend_from_slice(&h.tire[k]);
        }
        for (i, (_, v)) in member_columns(m, h).into_iter().enumerate() {
            cols[3 + k_ax + i].extend_from_slice(&v);
        }
    }
    let mut fields = vec![
        Field::new("scenario_id", DataType::UInt64, false),
        Field::new("t_s", DataType::Float64, false),
        Field::new("stage", DataType::UInt8, false),
    ];
    let mut names: Vec<String> = vec!["deflection_m".into(), "moment_Nm".into(), "accel_m_s2".into()];
    if let Some((_, (m, h))) = hists.first() {
        names.extend((0..k_ax).map(|k| tire_column(m, k)));
        names.extend(member_columns(m, h).into_iter().map(|(n, _)| n));
    }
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
    super::parquet::write_atomic(path, &batch, super::parquet::properties(&schema, 8 * per, kv.to_vec()))
}
