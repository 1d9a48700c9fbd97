//! The sweep engine: plan expansion, rows equal to `simulate`, shards,
//! resume after a real kill, torn files, the Parquet schema, the limit
//! search against a height known by construction, and bad sweep files.

mod common;
use arrow_array::{Array, Float64Array, RecordBatch, StringArray, UInt64Array};
use bumpsweep::sweep::run::{parse_shard, run, RunOptions};
use bumpsweep::sweep::{limit, Sweep};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

/// The T-beam scenario (without its fixed x positions) plus `sweep` text.
fn sweep_text(sweep: &str) -> String {
    format!("{}\n{sweep}\n", common::TBEAM)
}

fn sweep(text: &str) -> Sweep {
    Sweep::from_toml_str(text, "test-sweep.toml").unwrap_or_else(|e| panic!("{e}"))
}

fn bad(text: &str, key: &str) -> String {
    let e = Sweep::from_toml_str(text, "test-sweep.toml").expect_err("must be refused");
    assert_eq!(e.key, key, "{e}");
    e.to_string()
}

const SMALL: &str = r#"
[sweep]
"bump.height" = { from = 0.0, to = 0.25, step = 0.05 }
"vehicle.body_mass" = [20000.0, 36000.0]
[[sweep.zip]]
"bump.lateral" = [1.1, 2.0, 3.0]
"deck.girder" = [1, 2, 3]
"#;

#[test]
fn plan_expansion() {
    let s = sweep(&sweep_text(SMALL));
    assert_eq!(s.len(), 6 * 2 * 3);
    assert_eq!(s.group_len(), 6);
    assert_eq!(s.groups(), 6);
    assert_eq!(s.heights(), vec![0.0, 0.05, 0.1, 0.15, 0.2, 0.25], "inclusive, tidy");
    let keys: Vec<String> = s.swept_columns().into_iter().map(|c| c.0).collect();
    assert_eq!(keys, ["vehicle.body_mass", "bump.lateral", "deck.girder", "bump.height"]);
    // Mixed radix, height fastest; the zip moves together.
    let o = s.overrides(6 * 3 + 6 + 2);
    let shown: Vec<String> = o.iter().map(|(k, v)| format!("{k}={v}")).collect();
    assert_eq!(shown, ["vehicle.body_mass=36000.0", "bump.lateral=2.0", "deck.girder=2", "bump.height=0.1"]);
    let sc = s.scenario(6 * 3 + 6 + 2).unwrap();
    assert_eq!((sc.vehicle.body_mass, sc.bump.lateral, sc.deck.girder, sc.bump.height), (36000.0, 2.0, 1, 0.1));
    // Body mass swept at constant radius of gyration (preset: 65,600 kg·m² at 36 t).
    let light = s.scenario(0).unwrap();
    assert!((light.vehicle.pitch_inertia - 65600.0 * 20000.0 / 36000.0).abs() < 1e-6);
    // Stable ids and content hashes.
    let again = sweep(&sweep_text(SMALL));
    assert_eq!(again.scenario_hash(17), s.scenario_hash(17));
    assert_ne!(s.scenario_hash(17), s.scenario_hash(18));
    // count ranges are inclusive linspaces.
    let c = sweep(&sweep_text("[sweep]\n\"bump.height\" = { from = 0.0, to = 0.2, count = 5 }"));
    assert_eq!(c.heights(), vec![0.0, 0.05, 0.1, 0.15, 0.2]);
    // Axle parameters by 1-based index.
    let a = sweep(&sweep_text("[sweep]\n\"vehicle.axles.2.tire_stiffness\" = [6.0e6, 9.0e6]"));
    assert_eq!(a.scenario(1).unwrap().vehicle.axles[1].tire_stiffness, 9.0e6);
    assert_eq!(a.scenario(1).unwrap().vehicle.axles[0].tire_stiffness, 4.0e6, "the preset's other values stay");
    // A million scenarios plan instantly and index lazily.
    let big = Sweep::from_file(Path::new("sweeps/overnight-1m.toml")).unwrap();
    assert_eq!(big.len(), 1_015_560);
    let last = big.scenario(big.len() - 1).unwrap();
    assert_eq!((last.bridge.span, last.bump.height), (26.5, 0.25));
    assert_eq!(parse_shard("2/8"), Ok((2, 8)));
    assert!(parse_shard("9/8").is_err() && parse_shard("0/8").is_err() && parse_shard("x").is_err());
}

#[test]
fn bad_sweep_files() {
    let e = bad(&sweep_text("[sweep]\n\"bridge.spann\" = [10.0, 20.0]"), "bridge.spann");
    assert!(e.contains("unknown key"), "{e}");
    bad(&sweep_text("[sweep]\n\"bump.height\" = [0.1, -0.05]"), "bump.height");
    bad(&sweep_text("[sweep]\n\"bump.height\" = { from = 0.3, to = 0.1, step = 0.01 }"), "sweep.bump.height");
    bad(&sweep_text("[sweep]\n\"bump.height\" = { from = 0.0, to = 0.1, step = 0.0 }"), "sweep.bump.height.step");
    bad(&sweep_text("[sweep]\n\"bump.height\" = { from = 0.0, to = 0.1 }"), "sweep.bump.height");
    bad(&sweep_text("[sweep]\n\"bump.height\" = []"), "sweep.bump.height");
    bad(&sweep_text("[[sweep.zip]]\n\"bridge.span\" = [16.0, 20.0]\n\"bridge.EI\" = [1e9]"), "sweep.zip[1].bridge.EI");
    bad(&sweep_text("[sweep]\n\"vehicle.axles\" = [1.0]"), "vehicle.axles");
    bad(&sweep_text("[sweep]\n\"deck.girder\" = [1, 9]"), "deck.girder");
    bad(&sweep_text("[sweep]\n\"bump.x\" = [5.0, 30.0]"), "bump.x");
    bad(&sweep_text("[limit]\ncriterion = \"wobble\""), "limit.criterion");
    bad(&sweep_text("[limit]\ntolerance = 0.01"), "limit.tolerance");
    bad(&sweep_text("[limit]\ncriterion = \"deflection\""), "limit.target");
}

fn read_dir_rows(dir: &Path) -> Vec<RecordBatch> {
    let mut files = Vec::new();
    fn walk(d: &Path, out: &mut Vec<std::path::PathBuf>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "parquet")
                && !p.file_name().unwrap().to_string_lossy().starts_with('.')
            {
                out.push(p);
            }
        }
    }
    walk(dir, &mut files);
    files.sort();
    files
        .iter()
        .flat_map(|f| {
            ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(f).unwrap())
                .unwrap()
                .build()
                .unwrap()
                .map(|b| b.unwrap())
        })
        .collect()
}

/// scenario_id → (status, peak moment, t_touchdown, scenario_hash) over all rows of a dataset.
fn table(dir: &Path) -> BTreeMap<u64, (String, Option<f64>, Option<f64>, String)> {
    let mut out = BTreeMap::new();
    for b in read_dir_rows(dir) {
        let id = b.column_by_name("scenario_id").unwrap().as_any().downcast_ref::<UInt64Array>().unwrap().clone();
        let st = b.column_by_name("status").unwrap().as_any().downcast_ref::<StringArray>().unwrap().clone();
        let hs = b.column_by_name("scenario_hash").unwrap().as_any().downcast_ref::<StringArray>().unwrap().clone();
        let pm = b.column_by_name("peak_moment_Nm").unwrap().as_any().downcast_ref::<Float64Array>().unwrap().clone();
        let td = b.column_by_name("t_touchdown_s").unwrap().as_any().downcast_ref::<Float64Array>().unwrap().clone();
        for i in 0..b.num_rows() {
            let prev = out.insert(
                id.value(i),
                (
                    st.value(i).to_string(),
                    pm.is_valid(i).then(|| pm.value(i)),
                    td.is_valid(i).then(|| td.value(i)),
                    hs.value(i).to_string(),
                ),
            );
            assert!(prev.is_none(), "scenario {} written twice", id.value(i));
        }
    }
    out
}

fn opts(out: &Path) -> RunOptions {
    RunOptions { out: out.to_path_buf(), quiet: true, part_rows: Some(12), threads: Some(2), ..Default::default() }
}

#[test]
fn rows_equal_simulate_and_read_back_with_the_spec_schema() {
    let dir = tempfile::tempdir().unwrap();
    let s = sweep(&sweep_text(SMALL));
    run(&s, &opts(dir.path())).unwrap();
    let t = table(&dir.path().join("summary"));
    assert_eq!(t.len() as u64, s.len());
    for id in [0u64, 7, 20, 35] {
        let sc = s.scenario(id).unwrap();
        let (_, r) = common::solve(&sc);
        let (status, pm, td, _) = &t[&id];
        assert_eq!(status, "ok");
        assert!(
            common::rel(pm.unwrap(), r.peak_moment.value) < 1e-12,
            "id {id}: sweep {pm:?} vs simulate {}",
            r.peak_moment.value
        );
        assert!((td.unwrap() - r.t_touchdown).abs() < 1e-12);
    }
    let b = &read_dir_rows(&dir.path().join("summary"))[0];
    let schema = b.schema();
    use arrow_schema::DataType::*;
    for (name, ty) in [
        ("scenario_id", UInt64),
        ("status", Utf8),
        ("vehicle.body_mass", Float64),
        ("bump.lateral", Float64),
        ("deck.girder", UInt32),
        ("bump.height", Float64),
        ("bump_height_m", Float64),
        ("lateral_m", Float64),
        ("body_mass_kg", Float64),
        ("span_m", Float64),
        ("girder", UInt32),
        ("eta", Float64),
        ("t_touchdown_s", Float64),
        ("peak_deflection_m", Float64),
        ("t_peak_deflection_s", Float64),
        ("peak_moment_Nm", Float64),
        ("t_peak_moment_s", Float64),
        ("min_moment_Nm", Float64),
        ("static_moment_Nm", Float64),
        ("daf", Float64),
        ("peak_strain", Float64),
        ("peak_accel_m_s2", Float64),
        ("min_tire_force_N", Float64),
        ("liftoffs", UInt32),
        ("f1_bridge_hz", Float64),
        ("f1_coupled_hz", Float64),
    ] {
        let f = schema.field_with_name(name).unwrap_or_else(|_| panic!("missing column {name}"));
        assert_eq!(f.data_type(), &ty, "{name}");
    }
    // Provenance in the key-value metadata and the manifest.
    let f = std::fs::File::open(dir.path().join("summary/part-000000000000-000000000012.parquet")).unwrap();
    let meta = ParquetRecordBatchReaderBuilder::try_new(f).unwrap().metadata().clone();
    let kv = meta.file_metadata().key_value_metadata().unwrap();
    for k in ["bumpsweep_version", "sweep_hash", "plan_scenarios", "model_options"] {
        assert!(kv.iter().any(|e| e.key == k), "metadata {k}");
    }
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["state"], "complete");
    assert_eq!(m["plan_scenarios"], "36");
}

#[test]
fn shards_together_equal_the_unsharded_run() {
    let s = sweep(&sweep_text(SMALL));
    let whole = tempfile::tempdir().unwrap();
    run(&s, &opts(whole.path())).unwrap();
    let sharded = tempfile::tempdir().unwrap();
    for k in 1..=3 {
        run(&s, &RunOptions { shard: Some((k, 3)), ..opts(sharded.path()) }).unwrap();
    }
    assert!(sharded.path().join("summary/shard=2-of-3").is_dir());
    assert_eq!(table(&whole.path().join("summary")), table(&sharded.path().join("summary")));
    // Reuse across heights changes nothing.
    let fresh = tempfile::tempdir().unwrap();
    run(&s, &RunOptions { no_reuse: true, ..opts(fresh.path()) }).unwrap();
    assert_eq!(table(&whole.path().join("summary")), table(&fresh.path().join("summary")));
}

#[test]
fn resume_after_kill_loses_nothing_and_duplicates_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("big.toml");
    std::fs::write(
        &file,
        sweep_text("[sweep]\n\"bump.lateral\" = { from = 0.5, to = 3.0, count = 40 }\n\"vehicle.body_mass\" = [20000.0, 28000.0, 36000.0]\n\"bump.height\" = { from = 0.0, to = 0.25, step = 0.01 }"),
    )
    .unwrap();
    let out = dir.path().join("out");
    let bin = env!("CARGO_BIN_EXE_bumpsweep");
    let args =
        ["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--threads", "1", "--part-rows", "52", "-q"];
    let mut child = Command::new(bin).args(args).spawn().unwrap();
    let parts = out.join("summary");
    let t0 = std::time::Instant::now();
    let count = || {
        std::fs::read_dir(&parts)
            .map_or(0, |d| d.flatten().filter(|e| e.file_name().to_string_lossy().ends_with(".parquet")).count())
    };
    while count() < 5 && t0.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let at_kill = count();
    assert!((5..60).contains(&at_kill), "killed with {at_kill} of 60 parts");
    // A torn part (garbage under the final name) and a stale temporary file.
    std::fs::write(parts.join("part-000000003068-000000003120.parquet"), b"PAR1 torn").unwrap();
    std::fs::write(parts.join(".part-000000003016-000000003068.parquet.999.tmp"), b"half").unwrap();
    let again = Command::new(bin).args(args).output().unwrap();
    assert!(!again.status.success(), "refused without --resume");
    let ok = Command::new(bin).args(args).arg("--resume").output().unwrap();
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    assert!(!parts.join(".part-000000003016-000000003068.parquet.999.tmp").exists());
    let resumed = table(&parts);
    let s = Sweep::from_file(&file).unwrap();
    let whole = dir.path().join("whole");
    run(&s, &RunOptions { part_rows: Some(52), ..opts(&whole) }).unwrap();
    assert_eq!(resumed, table(&whole.join("summary")));
    assert_eq!(resumed.len() as u64, s.len());
    // A finished sweep resumed does nothing, and says so.
    let noop = Command::new(bin).args(args).arg("--resume").output().unwrap();
    assert!(String::from_utf8_lossy(&noop.stdout).contains("nothing to do"));
}

#[test]
fn a_changed_sweep_is_refused_with_what_changed() {
    let dir = tempfile::tempdir().unwrap();
    run(&sweep(&sweep_text(SMALL)), &opts(dir.path())).unwrap();
    let changed = sweep(&sweep_text(&SMALL.replace("[20000.0, 36000.0]", "[20000.0, 30000.0]")));
    let e = run(&changed, &RunOptions { resume: true, ..opts(dir.path()) }).expect_err("refused").to_string();
    assert!(e.contains("different sweep") && e.contains("sweep.vehicle.body_mass"), "{e}");
}

#[test]
fn limit_search_finds_a_height_known_by_construction() {
    // Forward: the peak moment at h* = 0.137 m; inverse: the limit for that target is h*.
    let h_star = 0.137;
    let sc = common::scenario(common::TBEAM, &[("bump.height", "0.137")]);
    let (_, r) = common::solve(&sc);
    let text = sweep_text(&format!(
        "[sweep]\n\"bump.height\" = [0.0, 0.1]\n[limit]\ncriterion = \"moment\"\ntarget = {}\nmoment_basis = \"vehicle\"\nbracket = [0.0, 0.4]\ntolerance = 1e-5\n",
        r.peak_moment.value
    ));
    let s = sweep(&text);
    let res = limit::search(&s, s.limit.as_ref().unwrap(), 0);
    let h = res.limit_height.expect("reached");
    assert!((h - h_star).abs() <= 1e-5, "limit {h} vs {h_star}: {}", res.status);
    assert!(res.iterations > 9);
    // Unreachable target: no number, a status that says so.
    let s = sweep(&sweep_text("[sweep]\n\"bump.height\" = [0.0]\n[limit]\ntarget = 1e9\nbracket = [0.0, 0.3]"));
    let res = limit::search(&s, s.limit.as_ref().unwrap(), 0);
    assert!(res.limit_height.is_none() && res.status.starts_with("not reached"), "{}", res.status);
    // The defaults: girder 1's design moment, on the total basis (the
    // girder's self-weight moment, q x (L − x) / 2, computed here by hand).
    let s = Sweep::from_file(Path::new("sweeps/tbeam-height.toml")).unwrap();
    let res = limit::search(&s, s.limit.as_ref().unwrap(), 0);
    let h = res.limit_height.unwrap();
    let sc = common::scenario(common::TBEAM, &[]);
    let x = sc.output.x;
    let dead = sc.bridge.mass_per_length * sc.solver.gravity * x * (sc.bridge.span - x) / 2.0;
    assert!(common::rel(res.dead_load_moment, dead) < 1e-12, "{} vs {dead}", res.dead_load_moment);
    let (_, at) = common::solve(&common::scenario(common::TBEAM, &[("bump.height", &format!("{h}"))]));
    let (_, below) = common::solve(&common::scenario(common::TBEAM, &[("bump.height", &format!("{}", h - 1e-4))]));
    assert!(dead + at.peak_moment.value >= 1.63639e6 && dead + below.peak_moment.value < 1.63639e6);
}

#[test]
fn histories_in_long_format_one_scenario_at_a_time() {
    let dir = tempfile::tempdir().unwrap();
    let s = sweep(
        &sweep_text("[sweep]\n\"bump.height\" = [0.1, 0.2]\n\"bump.lateral\" = [1.1, 2.0]\n")
            .replace("t_end = 5.0", "t_end = 0.5"),
    );
    run(&s, &RunOptions { histories: true, ..opts(dir.path()) }).unwrap();
    let batches = read_dir_rows(&dir.path().join("histories"));
    let rows: usize = batches.iter().map(|b| b.num_rows()).sum();
    assert_eq!(rows, 4 * 501, "t = 0 plus 500 samples per scenario");
    let b = &batches[0];
    for c in
        ["scenario_id", "t_s", "stage", "deflection_m", "moment_Nm", "accel_m_s2", "tire_force_1_N", "tire_force_2_N"]
    {
        assert!(b.column_by_name(c).is_some(), "{c}");
    }
    // Each scenario's history matches `simulate --history` for it.
    let sc = s.scenario(3).unwrap();
    let (_, r) = common::solve_history(&sc);
    let h = r.history.unwrap();
    let mut mine = Vec::new();
    for b in &batches {
        let ids = b.column_by_name("scenario_id").unwrap().as_any().downcast_ref::<UInt64Array>().unwrap();
        let m = b.column_by_name("moment_Nm").unwrap().as_any().downcast_ref::<Float64Array>().unwrap();
        mine.extend((0..b.num_rows()).filter(|&i| ids.value(i) == 3).map(|i| m.value(i)));
    }
    assert_eq!(mine.len(), h.moment.len());
    for (a, b) in mine.iter().zip(&h.moment) {
        assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0));
    }
}

#[test]
fn slurm_array_variables_select_the_shard() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("s.toml");
    std::fs::write(&file, sweep_text(SMALL)).unwrap();
    let out = dir.path().join("out");
    for task in 0..2 {
        let o = Command::new(env!("CARGO_BIN_EXE_bumpsweep"))
            .args(["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--part-rows", "12", "-q"])
            .env("SLURM_ARRAY_TASK_ID", task.to_string())
            .env("SLURM_ARRAY_TASK_COUNT", "2")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(String::from_utf8_lossy(&o.stdout).contains(&format!("(shard {}/2)", task + 1)));
    }
    assert!(out.join("summary/shard=1-of-2").is_dir() && out.join("summary/shard=2-of-2").is_dir());
    assert_eq!(table(&out.join("summary")).len(), 36);
}

/// Every scenario of a sweep (the body mass swept alone, so its pitch
/// inertia follows; a lateral axis; heights), built one after another on
/// one thread, which keeps a copy of the base tables between them, and
/// interleaved there with another sweep's: each equals the same scenario
/// built first on a new thread.
#[test]
fn scenarios_built_in_turn_equal_scenarios_built_fresh() {
    let a = sweep(&sweep_text(
        "[sweep]\n\"vehicle.body_mass\" = [30000.0, 36000.0]\n\"bump.lateral\" = [1.1, 2.0]\n\"bump.height\" = [0.05, 0.1]\n",
    ));
    let b = sweep(&sweep_text("[sweep]\n\"bridge.damping_ratio\" = [0.01, 0.03]\n"));
    let fresh = |s: &Sweep, id: u64| {
        let s = s.clone();
        std::thread::spawn(move || s.scenario(id).expect("the scenario builds")).join().expect("the thread")
    };
    assert_eq!(a.len(), 8);
    for id in (0..a.len()).chain((0..a.len()).rev()) {
        let in_turn = a.scenario(id).expect("the scenario builds");
        assert_eq!(in_turn, fresh(&a, id), "scenario {id} of the first sweep");
        let other = b.scenario(id % 2).expect("the scenario builds");
        assert_eq!(other, fresh(&b, id % 2), "scenario {} of the second sweep", id % 2);
    }
    // The swept values arrive: masses, the inertia scaled with them, laterals.
    let (s0, s7) = (a.scenario(0).unwrap(), a.scenario(7).unwrap());
    assert_eq!((s0.vehicle.body_mass, s7.vehicle.body_mass), (30000.0, 36000.0));
    assert_eq!(s7.vehicle.pitch_inertia / s0.vehicle.pitch_inertia, 36000.0 / 30000.0);
    assert_eq!((s0.bump.lateral, s7.bump.lateral, s0.bump.height, s7.bump.height), (1.1, 2.0, 0.05, 0.1));
}
