//! The one solve entry (`solver::Prepared`): a model prepared once and
//! solved at many heights gives, at every height and in any order, the
//! same response bit for bit as a fresh `run_scenario` at that height, for
//! both integrators; an unstable RK4 step is refused naming `solver.dt`;
//! and `limit` honours `solver.method = "rk4"`: its limit height agrees
//! with the exact one within the search tolerance.

mod common;

use bumpsweep::solver::Prepared;
use common::{scenario, TBEAM};
use std::process::Command;

fn same_as_fresh(overrides: &[(&str, &str)]) {
    let base = scenario(TBEAM, overrides);
    let mut prepared = Prepared::new(&base, "<test>").unwrap();
    for h in [0.23, 0.0, 0.05, 0.012, 0.15, 0.23] {
        let shared = prepared.solve(h, true).unwrap();
        let mut sc = base.clone();
        sc.bump.height = h;
        let (_, fresh) = bumpsweep::run_scenario(&sc, "<test>", true).unwrap();
        // Debug prints every f64 in its shortest round-trip form: equal strings, equal bits.
        assert_eq!(format!("{shared:?}"), format!("{fresh:?}"), "{overrides:?}, height {h} m");
    }
}

#[test]
fn a_prepared_model_solves_every_height_as_a_fresh_one_exact() {
    same_as_fresh(&[("solver.t_end", "2.0")]);
}

#[test]
fn a_prepared_model_solves_every_height_as_a_fresh_one_rk4() {
    same_as_fresh(&[("solver.method", "\"rk4\""), ("solver.dt", "1.0e-4"), ("solver.t_end", "0.6")]);
}

#[test]
fn an_unstable_rk4_step_is_refused_naming_the_key() {
    let sc = scenario(TBEAM, &[("solver.method", "\"rk4\""), ("solver.dt", "0.01")]);
    let err = Prepared::new(&sc, "tbeam.toml").err().expect("refused").to_string();
    assert!(err.contains("tbeam.toml") && err.contains("solver.dt") && err.contains("RK4 stability"), "{err}");
}

/// The limit height of `text` with `method` ("exact" or "rk4"), m.
fn limit_height(text: &str, dir: &std::path::Path) -> f64 {
    let file = dir.join("sweep.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_bumpsweep"))
        .args(["limit", file.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let f = std::fs::File::open(out.join("limits.parquet")).unwrap();
    let batch = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f)
        .unwrap()
        .build()
        .unwrap()
        .next()
        .unwrap()
        .unwrap();
    let col = batch.column_by_name("limit_height_m").expect("limit_height_m");
    let col = col.as_any().downcast_ref::<arrow_array::Float64Array>().unwrap();
    col.value(0)
}

#[test]
fn limit_honours_rk4() {
    // The T-beam's moment limit on a short horizon (the peak moment comes
    // within the first second), searched to 0.1 mm by each integrator.
    let body = TBEAM.replace("t_end = 5.0", "t_end = 1.0");
    let limit = "\n[sweep]\n\"bump.height\" = [0.23]\n\n[limit]\ncriterion = \"moment\"\ntarget = 1.2e6\n\
                 moment_basis = \"vehicle\"\nbracket = [0.0, 0.2]\ntolerance = 1.0e-4\navoid_liftoff = false\n";
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("exact"), tmp.path().join("rk4"));
    std::fs::create_dir_all(&a).unwrap();
    std::fs::create_dir_all(&b).unwrap();
    let exact = limit_height(&format!("{body}{limit}"), &a);
    let rk4 =
        limit_height(&format!("{}{limit}", body.replace("method = \"exact\"", "method = \"rk4\"\ndt = 5.0e-5")), &b);
    assert!(exact > 0.0 && exact < 0.2, "exact limit {exact}");
    // Both bisect to 1e-4 m; rk4's moment is within ~1e-8 of the exact one,
    // far below what moves a crossing by a tolerance.
    assert!((exact - rk4).abs() <= 2e-4, "exact {exact} m, rk4 {rk4} m");
}
