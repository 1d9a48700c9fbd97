//! `simulate --history` writes a complete, readable time history (Parquet
//! read back with the arrow reader; CSV), and `--json` carries the column names
//! of docs/output.md#summary.

mod common;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::process::Command;

#[test]
fn parquet_and_csv_histories_read_back() {
    let dir = tempfile::tempdir().unwrap();
    let pq = dir.path().join("h.parquet");
    let csv = dir.path().join("h.csv");
    for p in [&pq, &csv] {
        let out = Command::new(env!("CARGO_BIN_EXE_bumpsweep"))
            .args(["simulate", "sweeps/tbeam-20m.toml", "--history", p.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let reader = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&pq).unwrap()).unwrap().build().unwrap();
    let batches: Vec<_> = reader.map(|b| b.unwrap()).collect();
    let rows: usize = batches.iter().map(|b| b.num_rows()).sum();
    assert_eq!(rows, 5001, "t = 0 (Stage I) plus 5000 samples at 1 ms");
    let schema = batches[0].schema();
    let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
    for want in [
        "t_s",
        "stage",
        "deflection_m",
        "moment_Nm",
        "strain",
        "accel_m_s2",
        "tire_force_1_N",
        "tire_force_2_N",
        "body_bounce_m",
        "body_pitch_rad",
        "axle_1_m",
        "axle_2_m",
    ] {
        assert!(names.contains(&want), "missing column {want}: {names:?}");
    }
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 5002);
    assert!(text.lines().next().unwrap().starts_with("t_s,stage,deflection_m,moment_Nm"));
    // No temporary files left behind.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    // The history's peak moment cannot exceed the summary's (which is the exact maximum).
    let sc = common::scenario(common::TBEAM, &[]);
    let (_, r) = common::solve_history(&sc);
    let h = r.history.unwrap();
    let hmax = h.moment.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    assert!(hmax <= r.peak_moment.value * (1.0 + 1e-12) && hmax > 0.99 * r.peak_moment.value);
}

#[test]
fn json_summary_has_the_spec_names() {
    let out = Command::new(env!("CARGO_BIN_EXE_bumpsweep"))
        .args(["simulate", "sweeps/tbeam-20m.toml", "--json"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in [
        "scenario_id",
        "status",
        "bump_height_m",
        "lateral_m",
        "body_mass_kg",
        "span_m",
        "girder",
        "eta",
        "t_touchdown_s",
        "peak_deflection_m",
        "t_peak_deflection_s",
        "peak_moment_Nm",
        "t_peak_moment_s",
        "min_moment_Nm",
        "static_moment_Nm",
        "daf",
        "peak_strain",
        "peak_accel_m_s2",
        "min_tire_force_N",
        "liftoffs",
        "f1_bridge_hz",
        "f1_coupled_hz",
    ] {
        assert!(v.get(k).is_some_and(|x| !x.is_null()), "{k} missing or null");
    }
}

#[test]
fn scan_grid_changes_nothing_but_speed() {
    use bumpsweep::solver::exact::{solve, ExactOptions};
    let sc = common::scenario(common::TBEAM, &[]);
    let m = bumpsweep::Model::build(&sc).expect("the model builds");
    let base = solve(&m, sc.bump.height, 5.0, &ExactOptions { grid: Some(1e-3), ..Default::default() }).unwrap();
    for g in [3e-3, 1e-2, 3e-2] {
        let r = solve(&m, sc.bump.height, 5.0, &ExactOptions { grid: Some(g), ..Default::default() }).unwrap();
        for (a, b) in [
            (r.peak_moment.value, base.peak_moment.value),
            (r.min_moment.value, base.min_moment.value),
            (r.peak_deflection.value, base.peak_deflection.value),
            (r.peak_accel.value, base.peak_accel.value),
            (r.t_touchdown, base.t_touchdown),
            (r.peak_moment.t, base.peak_moment.t),
        ] {
            assert!((a - b).abs() <= 1e-11 * b.abs(), "grid {g}: {a} vs {b}");
        }
        assert_eq!(r.liftoffs, base.liftoffs);
    }
}

#[test]
fn early_stop_changes_nothing() {
    use bumpsweep::solver::exact::{solve, ExactOptions};
    for (base, o) in [(common::TBEAM, vec![]), (common::TRUCK3, vec![]), (common::TBEAM, vec![("bump.height", "0.08")])]
    {
        let sc = common::scenario(base, &o);
        let m = bumpsweep::Model::build(&sc).expect("the model builds");
        let stop = solve(&m, sc.bump.height, 5.0, &ExactOptions::default()).unwrap();
        let full = solve(&m, sc.bump.height, 5.0, &ExactOptions { early_stop: false, ..Default::default() }).unwrap();
        assert!(stop.t_followed < 5.0, "the bound should settle before t_end");
        assert_eq!(full.t_followed, 5.0);
        for (a, b) in [
            (stop.peak_moment, full.peak_moment),
            (stop.min_moment, full.min_moment),
            (stop.peak_deflection, full.peak_deflection),
            (stop.peak_accel, full.peak_accel),
            (stop.min_tire_force, full.min_tire_force),
            (stop.peak_tire_force, full.peak_tire_force),
        ] {
            assert_eq!(a, b, "early stop at {} s changed the answer", stop.t_followed);
        }
        assert_eq!(stop.liftoffs, full.liftoffs);
    }
}

#[test]
fn float_columns_declare_an_order_every_reader_knows() {
    use parquet::basic::{ColumnOrder, SortOrder};
    use parquet::file::reader::FileReader;
    use parquet::file::statistics::Statistics;
    let dir = tempfile::tempdir().unwrap();
    let s = bumpsweep::sweep::Sweep::from_toml_str(
        &format!("{}\n[sweep]\n\"bump.height\" = {{ from = 0.0, to = 0.2, count = 5 }}\n", common::TBEAM),
        "s.toml",
    )
    .unwrap();
    bumpsweep::sweep::run::run(
        &s,
        &bumpsweep::sweep::run::RunOptions { out: dir.path().to_path_buf(), quiet: true, ..Default::default() },
    )
    .unwrap();
    let part = std::fs::read_dir(dir.path().join("summary")).unwrap().flatten().next().unwrap().path();
    let r = parquet::file::serialized_reader::SerializedFileReader::new(std::fs::File::open(&part).unwrap()).unwrap();
    let md = r.metadata();
    let orders = md.file_metadata().column_orders().unwrap();
    let schema = md.file_metadata().schema_descr();
    let mut doubles = 0;
    for (i, col) in schema.columns().iter().enumerate() {
        if col.physical_type() == parquet::basic::Type::DOUBLE {
            doubles += 1;
            assert_eq!(orders[i], ColumnOrder::TYPE_DEFINED_ORDER(SortOrder::SIGNED), "{}", col.name());
        }
        if col.name() == "bump_height_m" {
            let Some(Statistics::Double(st)) = md.row_group(0).column(i).statistics() else { panic!("no statistics") };
            assert_eq!((st.min_opt(), st.max_opt()), (Some(&0.0), Some(&0.2)));
        }
    }
    assert!(doubles > 20, "{doubles} double columns");
}
