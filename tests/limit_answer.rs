//! The height answer of `bumpsweep limit`, through the binary: the signal
//! is judged on the girder the row names (or on every gauge), the
//! recommendation stays inside the bracket, the default basis counts the
//! dead load, and the statuses carry their quantity, unit and share of the
//! target. Each answer is checked against separate solves of the scenario
//! at the reported heights (`simulate --json`), not against the search.

use arrow_array::{Array, Float64Array, RecordBatch, StringArray, UInt32Array};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::path::Path;
use std::process::{Command, Output};

fn bs(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bumpsweep")).args(args).output().unwrap()
}

fn ok(o: Output) -> String {
    assert!(o.status.success(), "{}\n{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// limits.parquet as one batch.
fn limits(dir: &Path) -> RecordBatch {
    let f = std::fs::File::open(dir.join("limits.parquet")).unwrap();
    let batches: Vec<RecordBatch> =
        ParquetRecordBatchReaderBuilder::try_new(f).unwrap().build().unwrap().map(|b| b.unwrap()).collect();
    assert_eq!(batches.len(), 1, "one batch");
    batches.into_iter().next().unwrap()
}

fn f64s(b: &RecordBatch, c: &str) -> Vec<Option<f64>> {
    let a = b.column_by_name(c).unwrap_or_else(|| panic!("column {c}"));
    let a = a.as_any().downcast_ref::<Float64Array>().unwrap();
    (0..a.len()).map(|i| a.is_valid(i).then(|| a.value(i))).collect()
}

fn u32s(b: &RecordBatch, c: &str) -> Vec<Option<u32>> {
    let a = b.column_by_name(c).unwrap_or_else(|| panic!("column {c}"));
    let a = a.as_any().downcast_ref::<UInt32Array>().unwrap();
    (0..a.len()).map(|i| a.is_valid(i).then(|| a.value(i))).collect()
}

fn strs(b: &RecordBatch, c: &str) -> Vec<String> {
    let a = b.column_by_name(c).unwrap_or_else(|| panic!("column {c}"));
    let a = a.as_any().downcast_ref::<StringArray>().unwrap();
    (0..a.len()).map(|i| a.value(i).to_string()).collect()
}

/// The 16 m slab of eleven hinged slabs (the paper's field bridge) as a
/// whole deck, one configuration, with `limit` text; judged on the older
/// free-decay signal (`signal = "decay"`: the slab's bridge-mode signal
/// stays below 20 µε in the bracket; tests/bridge_mode.rs checks the
/// bridge-mode rule's crossings the same way).
fn slab_deck(deck_girder: u32, limit: &str) -> String {
    let base = std::fs::read_to_string("sweeps/slab16m-hinge-deck.toml").unwrap();
    let mut table: toml::Table = base.parse().unwrap();
    table.remove("sweep");
    table.remove("limit");
    table["deck"].as_table_mut().unwrap().insert("girder".into(), toml::Value::Integer(deck_girder as i64));
    table["bump"].as_table_mut().unwrap().insert("lateral".into(), toml::Value::Float(0.9));
    format!(
        "{}\n[sweep]\n\"bump.height\" = [0.05, 0.10]\n[limit]\ncriterion = \"moment\"\ntarget = 1.0e6\n\
         bracket = [0.0, 0.4]\ntolerance = 1.0e-4\nmin_signal = {{ strain = 20.0e-6 }}\nsignal = \"decay\"\n{limit}",
        toml::to_string(&table).unwrap()
    )
}

/// The scenario of `sweep` at height `h` as a file in `dir`, solved by `simulate --json`.
fn simulate_at(dir: &Path, sweep: &str, h: f64) -> serde_json::Value {
    let mut table: toml::Table = sweep.parse().unwrap();
    table.remove("sweep");
    table.remove("limit");
    table["bump"].as_table_mut().unwrap().insert("height".into(), toml::Value::Float(h));
    let p = dir.join(format!("at-{h}.toml"));
    std::fs::write(&p, toml::to_string(&table).unwrap()).unwrap();
    serde_json::from_str(&ok(bs(&["simulate", p.to_str().unwrap(), "--json"]))).unwrap()
}

/// Girder `g`'s (1-based) free-decay strain signal in a `simulate --json` object.
fn decay_strain(j: &serde_json::Value, g: u32) -> f64 {
    let row = j["girders"].as_array().unwrap().iter().find(|r| r["girder"] == g).unwrap();
    row["decay_strain_amplitude"].as_f64().unwrap()
}

fn run_limit(dir: &Path, name: &str, text: &str) -> (RecordBatch, String) {
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, text).unwrap();
    let out = dir.join(name);
    let stdout = ok(bs(&["limit", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--threads", "2"]));
    (limits(&out), stdout)
}

#[test]
fn the_signal_is_judged_on_the_rows_girder() {
    let dir = tempfile::tempdir().unwrap();
    // `[limit] girder = 3` while the summary studies girder 1 ...
    let followed = slab_deck(1, "girder = 3\n");
    let (a, _) = run_limit(dir.path(), "followed", &followed);
    // ... gives the answer of a run that studies girder 3 itself.
    let (b, _) = run_limit(dir.path(), "studied", &slab_deck(3, "girder = 3\n"));
    for c in ["min_useful_height_m", "signal_height_m", "recommended_height_m", "limit_height_m", "liftoff_onset_m"] {
        assert_eq!(f64s(&a, c), f64s(&b, c), "{c}");
    }
    assert_eq!(u32s(&a, "governing_girder"), vec![Some(3)]);
    assert_eq!(u32s(&a, "signal_girder"), vec![Some(3)]);
    assert_eq!(strs(&a, "gauges"), vec!["3"]);
    // And the crossing is girder 3's, by separate solves on each side of it
    // (girder 1's signal at the same height is far above the threshold).
    let hu = f64s(&a, "min_useful_height_m")[0].expect("useful height");
    let at = simulate_at(dir.path(), &followed, hu);
    let below = simulate_at(dir.path(), &followed, hu - 1e-4);
    assert!(decay_strain(&at, 3) >= 20e-6 && decay_strain(&below, 3) < 20e-6, "girder 3 crosses 20 µε at {hu}");
    assert!(decay_strain(&below, 1) > 1.2 * 20e-6, "girder 1 would have crossed earlier");
}

#[test]
fn every_gauge_must_reach_the_threshold() {
    let dir = tempfile::tempdir().unwrap();
    let text = slab_deck(1, "girder = \"governing\"\ngauges = [1, 3]\n");
    let (r, stdout) = run_limit(dir.path(), "gauges", &text);
    let hu = f64s(&r, "min_useful_height_m")[0].expect("useful height");
    assert_eq!(strs(&r, "gauges"), vec!["1,3"]);
    let at = simulate_at(dir.path(), &text, hu);
    let below = simulate_at(dir.path(), &text, hu - 1e-4);
    // Both gauges reach 20 µε at the useful height; just below, the weakest does not.
    assert!(decay_strain(&at, 1) >= 20e-6 && decay_strain(&at, 3) >= 20e-6);
    let weakest = if decay_strain(&below, 1) < decay_strain(&below, 3) { 1 } else { 3 };
    assert!(decay_strain(&below, weakest) < 20e-6);
    assert_eq!(u32s(&r, "signal_girder"), vec![Some(weakest)], "the weakest gauge decided");
    assert!(stdout.contains("on every gauged girder (1, 3"), "{stdout}");
    // The η model studies one girder: gauges there are refused, naming the key and the fix.
    let eta = format!(
        "{}\n[sweep]\n\"bump.height\" = [0.05]\n[limit]\nmin_signal = {{ strain = 20.0e-6 }}\ngauges = [1, 3]\n",
        std::fs::read_to_string("sweeps/tbeam-20m.toml").unwrap()
    );
    let f = dir.path().join("eta.toml");
    std::fs::write(&f, eta).unwrap();
    let o = bs(&["limit", f.to_str().unwrap(), "--out", dir.path().join("eta").to_str().unwrap()]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("`limit.gauges`") && e.contains("deck.girder"), "{e}");
    assert!(!dir.path().join("eta/limits.parquet").exists());
}

/// The three-axle truck on the 16 m slab (η model) with a design moment, `limit` text appended.
fn slab_eta(limit: &str) -> String {
    let base = std::fs::read_to_string("sweeps/truck-3axle-slab16m.toml").unwrap();
    let base = base.replacen("y_bottom = 0.40", "y_bottom = 0.40\ndesign_moment = 1.0e6", 1);
    format!("{base}\n[sweep]\n\"bump.height\" = [0.05, 0.10]\n[limit]\n{limit}")
}

#[test]
fn the_recommendation_stays_inside_the_bracket() {
    let dir = tempfile::tempdir().unwrap();
    // 4× a 4 µε threshold is not reached below 10 cm (the bridge-mode signal,
    // the default, is 12.8 µε at 10 cm); max_height (15 cm) is above the bracket.
    let limit = "min_signal = { strain = 4.0e-6 }\nsignal_margin = 4.0\nbracket = [0.0, 0.10]\n";
    let (r, stdout) = run_limit(dir.path(), "narrow", &slab_eta(limit));
    let rec = f64s(&r, "recommended_height_m")[0].unwrap();
    assert!(rec <= 0.10, "recommended {rec} above the bracket top");
    assert_eq!(strs(&r, "recommended_by"), vec!["bracket"]);
    assert!(f64s(&r, "recommended_max_m")[0].unwrap() <= 0.10);
    let status = &strs(&r, "status")[0];
    assert!(status.contains("lift-off onset lies above the bracket and was not searched"), "{status}");
    // The same truck with a wide bracket: the onset is found, and the answer stays below it.
    let (w, _) = run_limit(dir.path(), "wide", &slab_eta(&limit.replace("0.10]", "0.6]")));
    let onset = f64s(&w, "liftoff_onset_m")[0].expect("the steer axle lifts off in 60 cm");
    assert!(onset > 0.10, "the onset {onset} lies above the narrow bracket");
    assert!(f64s(&w, "recommended_height_m")[0].unwrap() < onset);
    assert!(f64s(&w, "recommended_max_m")[0].unwrap() < onset, "the range obeys the same caps");
    // A lift-off at the recommended height would spoil the record: none, by a separate solve.
    let at = simulate_at(dir.path(), &slab_eta(limit), rec);
    assert_eq!(at["liftoffs"], 0);
    assert!(stdout.contains("the bracket top"), "{stdout}");
}

#[test]
fn the_default_basis_counts_the_dead_load_and_statuses_carry_units() {
    let dir = tempfile::tempdir().unwrap();
    let (t, stdout) = run_limit(dir.path(), "default", &slab_eta("bracket = [0.0, 0.3]\n"));
    assert_eq!(strs(&t, "moment_basis"), vec!["total"]);
    assert!(stdout.contains("basis: dead load + vehicle (the default)"), "{stdout}");
    let (v, _) = run_limit(dir.path(), "vehicle", &slab_eta("bracket = [0.0, 0.3]\nmoment_basis = \"vehicle\"\n"));
    assert_eq!(strs(&v, "moment_basis"), vec!["vehicle"]);
    // Neither reaches 1 MN·m in 30 cm: the statuses say what the largest value was, in kN·m, and its share.
    let status = &strs(&t, "status")[0];
    assert!(status.starts_with("not reached in [0.0 cm, 30.0 cm]: the largest dead + vehicle moment is "), "{status}");
    let value: f64 = status.split("moment is ").nth(1).unwrap().split(" kN·m").next().unwrap().parse().unwrap();
    let h: f64 = status.split("at h = ").nth(1).unwrap().split(" cm").next().unwrap().parse().unwrap();
    let pct: f64 = status.split(" % of the target").next().unwrap().rsplit(", ").next().unwrap().parse().unwrap();
    // The value is dead + vehicle peak at that height, by a separate solve (to the printed digits).
    let at = simulate_at(dir.path(), &slab_eta(""), h / 100.0);
    let total = at["dead_load_moment_Nm"].as_f64().unwrap() + at["peak_moment_Nm"].as_f64().unwrap();
    assert!((value - total / 1e3).abs() <= 0.051, "{value} kN·m vs {total} N·m");
    assert_eq!(pct, (100.0 * total / 1.0e6).round(), "share of the target");
    assert!(status.ends_with("of the target 1000.0 kN·m"), "{status}");
    let vstatus = &strs(&v, "status")[0];
    assert!(vstatus.contains("the largest vehicle moment is ") && vstatus.contains("kN·m"), "{vstatus}");
    // The dead load decides: with a target of 1.3 × the dead load the vehicle basis reaches it far higher.
    let dead = at["dead_load_moment_Nm"].as_f64().unwrap();
    let target = format!("target = {}\nbracket = [0.0, 0.6]\n", 1.3 * dead + 2.0e5);
    let (t2, _) = run_limit(dir.path(), "t2", &slab_eta(&target));
    let (v2, _) = run_limit(dir.path(), "v2", &slab_eta(&format!("{target}moment_basis = \"vehicle\"\n")));
    let (ht, hv) = (f64s(&t2, "limit_height_m")[0], f64s(&v2, "limit_height_m")[0]);
    assert!(ht.is_some() && hv.is_none_or(|hv| hv > ht.unwrap()), "total {ht:?}, vehicle {hv:?}");
    // At the total-basis limit, dead + vehicle reaches the target, by a separate solve.
    let at = simulate_at(dir.path(), &slab_eta(""), ht.unwrap());
    assert!(dead + at["peak_moment_Nm"].as_f64().unwrap() >= 1.3 * dead + 2.0e5);
}

#[test]
fn a_governing_girder_that_is_not_reached_is_judged_at_the_recommended_height() {
    let dir = tempfile::tempdir().unwrap();
    // A capacity no girder reaches: the row's girder is the one closest to its target where the test is done.
    let text = slab_deck(1, "girder = \"governing\"\n").replace("target = 1.0e6", "target = 5.0e6");
    let (r, _) = run_limit(dir.path(), "gov", &text);
    assert_eq!(f64s(&r, "limit_height_m"), vec![None]);
    let rec = f64s(&r, "recommended_height_m")[0].unwrap();
    let at = simulate_at(dir.path(), &text, rec);
    let girders = at["girders"].as_array().unwrap();
    let top = girders
        .iter()
        .max_by(|a, b| a["peak_moment_Nm"].as_f64().partial_cmp(&b["peak_moment_Nm"].as_f64()).unwrap())
        .unwrap();
    assert_eq!(u32s(&r, "governing_girder")[0], top["girder"].as_u64().map(|g| g as u32));
    assert_eq!(u32s(&r, "signal_girder"), u32s(&r, "governing_girder"), "the signal follows the row's girder");
    let status = &strs(&r, "status")[0];
    assert!(status.contains("% of the target 5000.0 kN·m") && status.contains(" on girder "), "{status}");
}
