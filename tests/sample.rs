//! Sampled sweeps (`[sample]`): each variable's values against its stated
//! distribution (the Kolmogorov–Smirnov distance to a CDF written here from
//! statrs' distributions, not from the engine's inverse CDF), the strata of
//! Latin hypercube and Sobol' points, the Saltelli blocks, rows bit for bit
//! across threads, shards and resume through the binary, `limit`'s refusal,
//! and bad `[sample]` tables.

mod common;
use bumpsweep::io::summary::rows_bitwise;
use bumpsweep::sweep::sample::{Design, SampleSpec};
use bumpsweep::sweep::Sweep;
use statrs::distribution::{ContinuousCDF, LogNormal, Normal, Triangular, Uniform};
use std::process::Command;

/// The T-beam with `sample` text appended (and `extra` before it).
fn text(extra: &str, sample: &str) -> String {
    format!("{}\n{extra}\n{sample}\n", common::TBEAM)
}

/// Five variables, one of each kind, two of them truncated.
fn vars() -> &'static str {
    r#"
[sample.vars]
"vehicle.body_mass" = { dist = "normal", mean = 3.6e4, sd = 3.0e3 }
"vehicle.axles.2.suspension_damping" = { dist = "normal", mean = 6.0e4, cv = 0.3, min = 4.0e4, max = 9.0e4 }
"bridge.damping_ratio" = { dist = "lognormal", median = 0.02, cv = 0.3, min = 0.012 }
"vehicle.axles.2.tire_stiffness" = { dist = "triangular", min = 6.0e6, mode = 8.0e6, max = 1.1e7 }
"vehicle.axles.1.tire_stiffness" = { dist = "uniform", min = 3.0e6, max = 5.0e6 }
"#
}

fn sweep(t: &str) -> Sweep {
    Sweep::from_toml_str(t, "sample-test.toml").unwrap_or_else(|e| panic!("{e}"))
}

fn sampled(method: &str, count: u64, design: &str) -> Sweep {
    sweep(&text(
        "",
        &format!("[sample]\ncount = {count}\nmethod = \"{method}\"\nseed = 11\ndesign = \"{design}\"\n{}", vars()),
    ))
}

/// The oracle CDF of each variable of [`vars`], from its parameters as
/// docs/input.md states them (σ_ln = sqrt(ln(1 + cv²)), truncation renormalised).
fn oracle(key: &str) -> Box<dyn Fn(f64) -> f64> {
    let truncated = |cdf: Box<dyn Fn(f64) -> f64>, lo: f64, hi: f64| -> Box<dyn Fn(f64) -> f64> {
        let (fa, fb) = (cdf(lo), cdf(hi));
        Box::new(move |x| ((cdf(x.clamp(lo, hi)) - fa) / (fb - fa)).clamp(0.0, 1.0))
    };
    match key {
        "vehicle.body_mass" => {
            let d = Normal::new(3.6e4, 3.0e3).unwrap();
            Box::new(move |x| d.cdf(x))
        }
        "vehicle.axles.2.suspension_damping" => {
            let d = Normal::new(6.0e4, 0.3 * 6.0e4).unwrap();
            truncated(Box::new(move |x| d.cdf(x)), 4.0e4, 9.0e4)
        }
        "bridge.damping_ratio" => {
            let d = LogNormal::new(0.02f64.ln(), (1.0f64 + 0.09).ln().sqrt()).unwrap();
            truncated(Box::new(move |x| d.cdf(x)), 0.012, f64::INFINITY)
        }
        "vehicle.axles.2.tire_stiffness" => {
            let d = Triangular::new(6.0e6, 1.1e7, 8.0e6).unwrap();
            Box::new(move |x| d.cdf(x))
        }
        "vehicle.axles.1.tire_stiffness" => {
            let d = Uniform::new(3.0e6, 5.0e6).unwrap();
            Box::new(move |x| d.cdf(x))
        }
        other => panic!("no oracle for {other}"),
    }
}

/// Kolmogorov–Smirnov distance of `values` to `cdf`.
fn ks(values: &[f64], cdf: &dyn Fn(f64) -> f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    v.iter()
        .enumerate()
        .map(|(i, x)| {
            let f = cdf(*x);
            (f - i as f64 / n).abs().max(((i + 1) as f64 / n - f).abs())
        })
        .fold(0.0, f64::max)
}

/// Each sampled variable's values, by key, from the plan's sample axis.
fn values(s: &Sweep) -> Vec<(String, Vec<f64>)> {
    let a = &s.axes[s.sample_axis().expect("a sample axis")];
    a.keys
        .iter()
        .zip(&a.values)
        .filter(|(k, _)| k.as_str() != "sample" && k.as_str() != "sample_block")
        .map(|(k, v)| (k.clone(), v.iter().map(|x| x.as_float().expect("a float")).collect()))
        .collect()
}

#[test]
fn each_variable_follows_its_distribution() {
    let n = 256u64;
    // Kolmogorov's asymptotic 1 % critical value: 1.628 / sqrt(n).
    let critical = 1.628 / (n as f64).sqrt();
    let mut worst = std::collections::BTreeMap::new();
    for method in ["sobol", "lhs", "random"] {
        let s = sampled(method, n, "plain");
        let vals = values(&s);
        assert_eq!(vals.len(), 5);
        for (k, v) in &vals {
            assert_eq!(v.len() as u64, n);
            let d = ks(v, &*oracle(k));
            let (lo, hi) = match k.as_str() {
                "vehicle.axles.2.suspension_damping" => (4.0e4, 9.0e4),
                "bridge.damping_ratio" => (0.012, f64::INFINITY),
                "vehicle.axles.2.tire_stiffness" => (6.0e6, 1.1e7),
                "vehicle.axles.1.tire_stiffness" => (3.0e6, 5.0e6),
                _ => (f64::NEG_INFINITY, f64::INFINITY),
            };
            assert!(v.iter().all(|x| (lo..=hi).contains(x)), "{method} {k}: a value outside [{lo}, {hi}]");
            let w = worst.entry(method).or_insert(0.0f64);
            *w = w.max(d);
            match method {
                // One point in each 1/n stratum of the CDF (LHS by
                // construction, 2^8 Sobol' points as a (0, 8, 1)-net): D ≤ 1/n.
                "sobol" | "lhs" => assert!(d <= 1.0 / n as f64 + 1e-9, "{method} {k}: D = {d}"),
                _ => assert!(d < critical, "{method} {k}: D = {d} ≥ {critical}"),
            }
        }
    }
    // Far below i.i.d. points: the random sample's D is of order 0.87/sqrt(n) = 0.054.
    eprintln!("KS distance, worst of 5 variables, n = {n}: {worst:?}; 1 % critical value {critical:.4}");
    assert!(worst["sobol"] * 5.0 < worst["random"] && worst["lhs"] * 5.0 < worst["random"], "{worst:?}");
}

/// Every coordinate of the points has exactly one in each of the n strata [i/n, (i+1)/n).
fn one_per_stratum(spec: &SampleSpec) {
    let pts = spec.unit_points();
    let n = pts.len();
    for j in 0..spec.dims() {
        let mut hit = vec![0u32; n];
        for p in &pts {
            assert!(p[j] > 0.0 && p[j] < 1.0, "coordinate {j}: {}", p[j]);
            hit[(p[j] * n as f64).floor() as usize] += 1;
        }
        assert!(hit.iter().all(|&h| h == 1), "coordinate {j}: strata hit {:?}", hit);
    }
}

#[test]
fn lhs_and_sobol_put_one_point_in_each_stratum() {
    // LHS for any n, with the 2k coordinates of a saltelli design too.
    for n in [2u64, 7, 100, 1000] {
        one_per_stratum(sampled("lhs", n, "plain").sample.as_ref().unwrap());
    }
    one_per_stratum(sampled("lhs", 50, "saltelli").sample.as_ref().unwrap());
    // Sobol' at a power of two.
    one_per_stratum(sampled("sobol", 512, "saltelli").sample.as_ref().unwrap());
    // Random points do not (the test can fail).
    let r = sampled("random", 100, "plain");
    let pts = r.sample.as_ref().unwrap().unit_points();
    let strata: std::collections::HashSet<usize> = pts.iter().map(|p| (p[0] * 100.0) as usize).collect();
    assert!(strata.len() < 90, "{} of 100 strata hit by random points", strata.len());
}

#[test]
fn saltelli_blocks_are_a_b_and_a_with_one_column_of_b() {
    let n = 16usize;
    let s = sampled("sobol", n as u64, "saltelli");
    let spec = s.sample.as_ref().unwrap();
    assert_eq!(spec.design, Design::Saltelli);
    let k = spec.vars.len();
    let a = &s.axes[s.sample_axis().unwrap()];
    assert_eq!(a.keys[..2], ["sample".to_string(), "sample_block".to_string()]);
    assert_eq!(a.len(), n * (k + 2));
    assert_eq!(s.len(), (n * (k + 2)) as u64, "no height axis: one scenario per configuration");
    let block = |i: usize| a.values[1][i].as_str().unwrap().to_string();
    let val = |i: usize, var: usize| a.values[2 + var][i].as_float().unwrap();
    for j in 0..n {
        assert_eq!(a.values[0][j].as_integer(), Some(j as i64));
        assert_eq!(block(j), "A");
        assert_eq!(block(n + j), "B");
        // A and B are different points.
        assert!((0..k).all(|v| val(j, v) != val(n + j, v)));
        for i in 0..k {
            let r = (2 + i) * n + j;
            assert_eq!(block(r), format!("AB{}", i + 1));
            for v in 0..k {
                let want = if v == i { val(n + j, v) } else { val(j, v) };
                assert_eq!(val(r, v).to_bits(), want.to_bits(), "AB{} row {j} variable {v}", i + 1);
            }
        }
    }
}

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_bumpsweep")
}

fn run_ok(args: &[&str]) -> String {
    let o = Command::new(bin()).args(args).output().unwrap();
    assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn rows_are_the_same_bit_for_bit_across_threads_shards_and_resume() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("sampled.toml");
    std::fs::write(
        &file,
        text(
            "[sweep]\n\"bump.height\" = [0.05, 0.15, 0.25]\n\"bump.lateral\" = [1.1, 2.0]",
            &format!("[sample]\ncount = 12\nmethod = \"lhs\"\nseed = 5\ndesign = \"saltelli\"\n{}", vars()),
        ),
    )
    .unwrap();
    let f = file.to_str().unwrap();
    let s = Sweep::from_file(&file).unwrap();
    let total = 2 * 12 * 7 * 3;
    assert_eq!(s.len(), total, "2 lateral positions × 12 (5 + 2) samples × 3 heights");
    assert_eq!(s.group_len(), 3, "a sample at one grid point is one height group");
    let out = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    run_ok(&["run", f, "--out", &out("t1"), "--threads", "1", "-q"]);
    run_ok(&["run", f, "--out", &out("t2"), "--threads", "2", "-q", "--part-rows", "21"]);
    for k in 1..=3 {
        run_ok(&["run", f, "--out", &out("sh"), "--threads", "2", "-q", "--shard", &format!("{k}/3")]);
    }
    let whole = rows_bitwise(&dir.path().join("t1")).unwrap();
    assert_eq!(whole.len() as u64, total);
    assert_eq!(whole, rows_bitwise(&dir.path().join("t2")).unwrap(), "threads 1 and 2");
    assert_eq!(whole, rows_bitwise(&dir.path().join("sh")).unwrap(), "three shards together");
    // Resume: parts lost (as after a kill) are solved again, and only they.
    let parts: Vec<_> = walk(&dir.path().join("t2/summary"));
    assert!(parts.len() >= 10, "{} parts", parts.len());
    for p in parts.iter().step_by(3) {
        std::fs::remove_file(p).unwrap();
    }
    run_ok(&["run", f, "--out", &out("t2"), "--threads", "2", "-q", "--part-rows", "21", "--resume"]);
    assert_eq!(whole, rows_bitwise(&dir.path().join("t2")).unwrap(), "resumed");
    // Another seed is another sample: resuming into the directory is refused, naming it.
    let other = dir.path().join("other.toml");
    std::fs::write(&other, std::fs::read_to_string(&file).unwrap().replace("seed = 5", "seed = 6")).unwrap();
    let o = Command::new(bin())
        .args(["run", other.to_str().unwrap(), "--out", &out("t2"), "-q", "--part-rows", "21", "--resume"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("sample.seed"), "{}", String::from_utf8_lossy(&o.stderr));
    // The rows carry the sample, its block and every sampled value under its name.
    let cols = summary_columns(&dir.path().join("t1"));
    for c in [
        "sample",
        "sample_block",
        "vehicle.body_mass",
        "bridge.damping_ratio",
        "vehicle.axles.1.tire_stiffness",
        "bump.lateral",
    ] {
        assert!(cols.iter().any(|(n, _)| n == c), "{c} missing from {cols:?}");
    }
    assert!(cols.contains(&("sample".to_string(), "UInt64".to_string())), "{cols:?}");
    // The manifest records the spec.
    let manifest: String = std::fs::read_dir(dir.path().join("t1"))
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with("manifest"))
        .map(|e| std::fs::read_to_string(e.path()).unwrap())
        .collect();
    assert!(manifest.contains("\"sample.design\"") && manifest.contains("saltelli"), "{manifest}");
    // A sampled body mass is the scenario's: the row's body_mass_kg result equals it.
    let t = read(&dir.path().join("t1"));
    let mass = column_f64(&t, "vehicle.body_mass");
    let result = column_f64(&t, "body_mass_kg");
    assert!(mass.iter().zip(&result).all(|(a, b)| a == b));
}

fn walk(d: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(d).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else if p.extension().is_some_and(|x| x == "parquet") {
            out.push(p);
        }
    }
    out.sort();
    out
}

fn read(dir: &std::path::Path) -> Vec<arrow_array::RecordBatch> {
    walk(&dir.join("summary"))
        .iter()
        .flat_map(|p| {
            parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(p).unwrap())
                .unwrap()
                .build()
                .unwrap()
                .map(|b| b.unwrap())
                .collect::<Vec<_>>()
        })
        .collect()
}

fn summary_columns(dir: &std::path::Path) -> Vec<(String, String)> {
    read(dir)[0].schema().fields().iter().map(|f| (f.name().clone(), format!("{:?}", f.data_type()))).collect()
}

fn column_f64(batches: &[arrow_array::RecordBatch], name: &str) -> Vec<f64> {
    use arrow_array::Array;
    batches
        .iter()
        .flat_map(|b| {
            let c = b.column_by_name(name).unwrap();
            let c = c.as_any().downcast_ref::<arrow_array::Float64Array>().unwrap();
            (0..c.len()).map(|i| c.value(i)).collect::<Vec<_>>()
        })
        .collect()
}

/// `limit` on a sampled sweep: one row per sample in limits.parquet, with
/// `sample` and the sampled values (tests/robust.rs checks the robust table).
#[test]
fn limit_on_a_sampled_sweep_writes_per_sample_rows() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("lim.toml");
    std::fs::write(
        &file,
        text(
            "[limit]\ncriterion = \"moment\"\nbracket = [0.0, 0.4]\ntolerance = 1e-3",
            &format!("[sample]\ncount = 4\n{}", vars()),
        ),
    )
    .unwrap();
    let out = dir.path().join("o");
    let o =
        Command::new(bin()).args(["limit", file.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let want: Vec<String> = ["sample", "limit_height_m"].iter().map(|s| s.to_string()).collect();
    let c = bumpsweep::io::sensitivity::read_columns(&out.join("limits.parquet"), &want).unwrap();
    assert_eq!(c.num["sample"].iter().map(|s| *s as u64).collect::<Vec<_>>()[..4], [0, 1, 2, 3]);
    assert!(out.join("robust.parquet").is_file());
}

/// The refusal of `sample` text: its key, and its message.
fn bad(sample: &str, extra: &str) -> (String, String) {
    let e = Sweep::from_toml_str(&text(extra, sample), "bad-sample.toml").expect_err("must be refused");
    assert!(e.to_string().contains("bad-sample.toml"), "{e}");
    (e.key.clone(), e.message.clone())
}

#[test]
fn bad_sample_tables_are_refused_by_key() {
    let one = |d: &str| format!("[sample]\ncount = 8\n[sample.vars]\n\"vehicle.body_mass\" = {d}\n");
    let cases: Vec<(String, &str, &str)> = vec![
        (format!("[sample]\ncount = 1\n{}", vars()), "", "sample.count"),
        (format!("[sample]\n{}", vars()), "", "sample.count"),
        (format!("[sample]\ncount = 8\nmethod = \"halton\"\n{}", vars()), "", "sample.method"),
        (format!("[sample]\ncount = 8\ndesign = \"morris\"\n{}", vars()), "", "sample.design"),
        (format!("[sample]\ncount = 8\nseed = -1\n{}", vars()), "", "sample.seed"),
        (format!("[sample]\ncount = 8\noutputs = [\"peak_momnet_Nm\"]\n{}", vars()), "", "sample.outputs"),
        (format!("[sample]\ncount = 8\nsize = 3\n{}", vars()), "", "sample.size"),
        ("[sample]\ncount = 8\n".to_string(), "", "sample.vars"),
        (format!("[sample]\ncount = 70000\n{}", vars()), "", "sample.count"),
        (one("{ dist = \"weibull\", k = 2.0 }"), "", "sample.vars.vehicle.body_mass.dist"),
        (one("{ dist = \"normal\", mean = 3.6e4 }"), "", "sample.vars.vehicle.body_mass.sd"),
        (one("{ dist = \"normal\", mean = 3.6e4, sd = 1e3, cv = 0.1 }"), "", "sample.vars.vehicle.body_mass"),
        (one("{ dist = \"normal\", mean = 3.6e4, sd = -1e3 }"), "", "sample.vars.vehicle.body_mass.sd"),
        (
            one("{ dist = \"normal\", mean = 3.6e4, sd = 1e3, min = 4e4, max = 3e4 }"),
            "",
            "sample.vars.vehicle.body_mass.max",
        ),
        (one("{ dist = \"normal\", mean = 3.6e4, sd = 1e3, min = 9e4 }"), "", "sample.vars.vehicle.body_mass"),
        (one("{ dist = \"lognormal\", median = 3.6e4 }"), "", "sample.vars.vehicle.body_mass.cv"),
        (one("{ dist = \"lognormal\", median = -1.0, cv = 0.1 }"), "", "sample.vars.vehicle.body_mass.median"),
        (one("{ dist = \"uniform\", min = 4e4, max = 3e4 }"), "", "sample.vars.vehicle.body_mass.max"),
        (one("{ dist = \"triangular\", min = 3e4, mode = 5e4, max = 4e4 }"), "", "sample.vars.vehicle.body_mass.mode"),
        (one("{ dist = \"uniform\", min = 3e4, max = 4e4, mode = 3.5e4 }"), "", "sample.vars.vehicle.body_mass.mode"),
        (one("3.6e4"), "", "sample.vars.vehicle.body_mass"),
        (
            "[sample]\ncount = 8\n[sample.vars]\n\"bridge\" = { dist = \"uniform\", min = 1.0, max = 2.0 }\n"
                .to_string(),
            "",
            "sample.vars.bridge",
        ),
        (
            one("{ dist = \"uniform\", min = 3e4, max = 4e4 }"),
            "[sweep]\n\"vehicle.body_mass\" = [3e4, 4e4]",
            "sample.vars.vehicle.body_mass",
        ),
        (
            "[sample]\ncount = 8\n[sample.vars]\n\"bump.height\" = { dist = \"uniform\", min = 0.0, max = 0.2 }\n"
                .to_string(),
            "",
            "sample.vars.bump.height",
        ),
        (one("{ dist = \"uniform\", min = 3e4, max = 4e4 }"), "[sweep]\n\"sample\" = [1, 2]", "sweep.sample"),
    ];
    for (sample, extra, key) in &cases {
        let (k, m) = bad(sample, extra);
        assert_eq!(&k, key, "{sample}{extra}: {m}");
    }
    let (_, m) = bad(&one("{ dist = \"uniform\", min = 3e4, max = 4e4 }"), "[sweep]\n\"vehicle.body_mass\" = [3e4]");
    assert!(m.contains("also swept"), "{m}");
    // A sampled value that makes no valid scenario: a normal tire stiffness
    // without truncation goes negative; the refusal names the variable and the sample.
    let neg = "[sample]\ncount = 64\n[sample.vars]\n\"vehicle.axles.2.tire_stiffness\" = { dist = \"normal\", mean = 8e6, sd = 6e6 }\n";
    let e = Sweep::from_toml_str(&text("", neg), "bad-sample.toml").expect_err("negative stiffness");
    let msg = e.to_string();
    assert!(msg.contains("tire_stiffness") && msg.contains("sample ") && msg.contains("sample.vars."), "{msg}");
    // The default outputs are summary columns.
    let cols: Vec<String> = bumpsweep::io::summary::schema(&[]).fields().iter().map(|f| f.name().clone()).collect();
    let spec = sampled("sobol", 4, "plain").sample.unwrap();
    assert_eq!(spec.outputs.len(), 3);
    assert!(spec.outputs.iter().all(|o| cols.contains(o)), "{:?}", spec.outputs);
    // Truncated with min, the same variable is accepted.
    sweep(&text("", &neg.replace("sd = 6e6", "sd = 6e6, min = 1e6")));
}

#[test]
fn the_sample_is_fixed_by_the_file_and_the_seed() {
    for method in ["sobol", "lhs", "random"] {
        let a = values(&sampled(method, 32, "plain"));
        assert_eq!(a, values(&sampled(method, 32, "plain")), "{method}: same file, same sample");
        let other = sweep(&text("", &format!("[sample]\ncount = 32\nmethod = \"{method}\"\nseed = 12\n{}", vars())));
        assert_ne!(a, values(&other), "{method}: another seed, another sample");
    }
    // The scenario hash follows the sampled values.
    let s = sampled("lhs", 4, "plain");
    let hashes: std::collections::HashSet<u64> = (0..s.len()).map(|i| s.scenario_hash(i)).collect();
    assert_eq!(hashes.len() as u64, s.len());
}

/// `run` and `limit` validate the samples in their pass over every
/// sample's scenario (`Validation::SamplesLater`), not once more when the
/// file is read: the refusal must be the one `plan` gives (which builds
/// every sample first), with exit 2 and nothing written — for a bad
/// sample, and for a bad height after good samples.
#[test]
fn run_and_limit_refuse_a_bad_sample_as_plan_does() {
    let dir = tempfile::tempdir().unwrap();
    let bad_sample = text(
        "[sweep]\n\"bump.height\" = [0.10, 0.2]\n\"bump.lateral\" = [1.1, 2.0]\n\
         [limit]\ncriterion = \"moment\"\nbracket = [0.0, 0.4]\ntolerance = 1e-3",
        "[sample]\ncount = 64\n[sample.vars]\n\"vehicle.axles.2.tire_stiffness\" = { dist = \"normal\", mean = 8e6, sd = 6e6 }\n",
    );
    let bad_height = text(
        "[sweep]\n\"bump.height\" = [0.10, -0.2]\n[limit]\ncriterion = \"moment\"\nbracket = [0.0, 0.4]\ntolerance = 1e-3",
        &format!("[sample]\ncount = 16\n{}", vars()),
    );
    for (name, t, what) in
        [("s.toml", bad_sample, "sample 3 of [sample]"), ("h.toml", bad_height, "value 2 of the axis")]
    {
        let file = dir.path().join(name);
        std::fs::write(&file, t).unwrap();
        let f = file.to_str().unwrap();
        let plan = Command::new(bin()).args(["plan", f]).output().unwrap();
        assert_eq!(plan.status.code(), Some(2), "{name}");
        let want = String::from_utf8_lossy(&plan.stderr).into_owned();
        assert!(want.contains(what), "{name}: {want}");
        for cmd in ["run", "limit"] {
            let out = dir.path().join(format!("{name}-{cmd}"));
            let o = Command::new(bin()).args([cmd, f, "--out", out.to_str().unwrap()]).output().unwrap();
            assert_eq!(o.status.code(), Some(2), "{name} {cmd}");
            assert_eq!(String::from_utf8_lossy(&o.stderr), want, "{name} {cmd}");
            assert!(!out.exists(), "{name} {cmd}: wrote {}", out.display());
        }
    }
}
