//! Sobol' indices (`bumpsweep sensitivity`'s estimators) against closed
//! forms, on the Saltelli design points `[sample]` generates: a linear
//! function of independent inputs (S1_i = ST_i = a_i² Var x_i / Σ a_j² Var x_j,
//! the variances from each distribution's textbook formula) and the Ishigami
//! function (its indices from its closed-form variance decomposition).

use bumpsweep::sweep::sample::{self, SampleSpec};
use bumpsweep::sweep::sensitivity::{indices, Indices, RESAMPLES, SEED};
use std::f64::consts::PI;

fn spec(vars: &str, count: u64) -> SampleSpec {
    let text = format!(
        "count = {count}\nmethod = \"sobol\"\nseed = 3\ndesign = \"saltelli\"\noutputs = [\"y\"]\n[vars]\n{vars}"
    );
    let v: toml::Value = toml::from_str(&text).unwrap();
    sample::parse("test.toml", &v, &["y".to_string()]).unwrap_or_else(|e| panic!("{e}"))
}

/// The model evaluated on every configuration of the design, split into
/// (f_A, f_B, [f_AB1 … f_ABk]) by the block each configuration names.
fn blocks(s: &SampleSpec, f: &dyn Fn(&[f64]) -> f64) -> (Vec<f64>, Vec<f64>, Vec<Vec<f64>>) {
    let k = s.vars.len();
    let (mut a, mut b, mut ab) = (Vec::new(), Vec::new(), vec![Vec::new(); k]);
    for (block, u) in s.design_points() {
        let x: Vec<f64> = s.vars.iter().zip(&u).map(|(v, &p)| v.dist.inverse_cdf(p)).collect();
        let y = f(&x);
        match block.as_str() {
            "A" => a.push(y),
            "B" => b.push(y),
            other => ab[other[2..].parse::<usize>().unwrap() - 1].push(y),
        }
    }
    (a, b, ab)
}

fn report(name: &str, got: &[Indices], s1: &[f64], st: &[f64]) -> (f64, f64) {
    let (mut e1, mut et) = (0.0f64, 0.0f64);
    for (i, g) in got.iter().enumerate() {
        eprintln!(
            "{name} x{}: S1 {:.4} ± {:.4} (exact {:.4}, error {:+.4}), ST {:.4} ± {:.4} (exact {:.4}, error {:+.4})",
            i + 1,
            g.s1,
            g.s1_conf,
            s1[i],
            g.s1 - s1[i],
            g.st,
            g.st_conf,
            st[i],
            g.st - st[i]
        );
        e1 = e1.max((g.s1 - s1[i]).abs());
        et = et.max((g.st - st[i]).abs());
    }
    (e1, et)
}

#[test]
fn linear_function_of_independent_inputs() {
    // Normal sd 2, uniform on [0, 6] (variance 3), triangular (1, 2, 6) (variance (1+4+36−2−6−12)/18 = 21/18), and one without effect.
    let s = spec(
        r#"x1 = { dist = "normal", mean = 10.0, sd = 2.0 }
x2 = { dist = "uniform", min = 0.0, max = 6.0 }
x3 = { dist = "triangular", min = 1.0, mode = 2.0, max = 6.0 }
x4 = { dist = "uniform", min = -1.0, max = 1.0 }"#,
        4096,
    );
    let a = [1.5, -2.0, 3.0, 0.0];
    let var = [4.0, 3.0, 21.0 / 18.0, 1.0 / 3.0];
    let parts: Vec<f64> = a.iter().zip(&var).map(|(a, v)| a * a * v).collect();
    let total: f64 = parts.iter().sum();
    let exact: Vec<f64> = parts.iter().map(|p| p / total).collect();
    let (fa, fb, fab) = blocks(&s, &|x| a.iter().zip(x).map(|(a, x)| a * x).sum());
    let got = indices(&fa, &fb, &fab, RESAMPLES, SEED);
    let (e1, et) = report("linear", &got, &exact, &exact);
    // A parameter without effect: f_ABi = f_A exactly, so both indices are exactly 0.
    assert_eq!((got[3].s1, got[3].st), (0.0, 0.0));
    assert!(e1 < 0.01 && et < 0.01, "largest errors S1 {e1:.4}, ST {et:.4}");
    for (g, x) in got.iter().zip(&exact) {
        // The bootstrap interval covers the truth and is a few hundredths wide (the output's
        // mean, 15, is far from 0: without the centring S1's would be ±0.08 to 0.09). The
        // bootstrap treats the Sobol' rows as independent, so it overstates the error of these
        // evenly spread points (the errors are < 0.001).
        assert!((g.s1 - x).abs() <= g.s1_conf.max(1e-12) && g.s1_conf < 0.05, "{g:?} vs {x}");
        assert!((g.st - x).abs() <= g.st_conf.max(1e-12) && g.st_conf < 0.05, "{g:?} vs {x}");
    }
}

#[test]
fn ishigami_function() {
    let (a, b) = (7.0, 0.1);
    // The closed-form decomposition of f = sin x1 + a sin² x2 + b x3⁴ sin x1, x_i uniform on [−π, π].
    let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = b * b * PI.powi(8) * (1.0 / 18.0 - 1.0 / 50.0);
    let v = a * a / 8.0 + b * PI.powi(4) / 5.0 + b * b * PI.powi(8) / 18.0 + 0.5;
    let s1 = [v1 / v, v2 / v, 0.0];
    let st = [(v1 + v13) / v, v2 / v, v13 / v];
    // The published values (Ishigami & Homma 1990; Saltelli et al. 2008).
    for (x, p) in s1.iter().chain(&st).zip([0.3139, 0.4424, 0.0, 0.5576, 0.4424, 0.2437]) {
        assert!((x - p).abs() < 5e-5, "{x} vs published {p}");
    }
    let s = spec(
        r#"x1 = { dist = "uniform", min = -3.141592653589793, max = 3.141592653589793 }
x2 = { dist = "uniform", min = -3.141592653589793, max = 3.141592653589793 }
x3 = { dist = "uniform", min = -3.141592653589793, max = 3.141592653589793 }"#,
        4096,
    );
    let (fa, fb, fab) = blocks(&s, &|x| x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin());
    let got = indices(&fa, &fb, &fab, RESAMPLES, SEED);
    let (e1, et) = report("ishigami", &got, &s1, &st);
    assert!(e1 < 0.03 && et < 0.03, "largest errors S1 {e1:.4}, ST {et:.4}");
    for (i, g) in got.iter().enumerate() {
        assert!((g.s1 - s1[i]).abs() <= 2.0 * g.s1_conf && g.s1_conf < 0.1, "{g:?}");
        assert!((g.st - st[i]).abs() <= 2.0 * g.st_conf && g.st_conf < 0.1, "{g:?}");
    }
}

#[test]
fn the_bootstrap_is_reproducible_and_a_constant_output_has_no_indices() {
    let s = spec(
        r#"x1 = { dist = "uniform", min = 0.0, max = 1.0 }
x2 = { dist = "uniform", min = 0.0, max = 1.0 }"#,
        64,
    );
    let (fa, fb, fab) = blocks(&s, &|x| x[0] * x[1] + x[0]);
    assert_eq!(indices(&fa, &fb, &fab, 200, 9), indices(&fa, &fb, &fab, 200, 9).clone());
    let (fa, fb, fab) = blocks(&s, &|_| 4.0);
    assert!(indices(&fa, &fb, &fab, 50, 9).iter().all(|g| g.s1.is_nan() && g.st.is_nan()));
}

fn bin() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_bumpsweep"))
}

/// The 13 m slab with its three-axle truck given by weighbridge loads, with
/// the steer and first tandem axle loads set, and `tail` for its sweep part.
fn slab(l1: f64, l2: f64, tail: &str) -> String {
    let base = include_str!("../sweeps/slab13m-3axle-damped.toml");
    let base = &base[..base.find("[sweep]").unwrap()];
    let base = base.replacen("load = 6.5e4 ", &format!("load = {l1:e} "), 1).replacen(
        "load = 1.175e5",
        &format!("load = {l2:e}"),
        1,
    );
    format!("{base}\n{tail}")
}

fn static_moment(dir: &std::path::Path, l1: f64, l2: f64) -> f64 {
    let f = dir.join(format!("s-{l1}-{l2}.toml"));
    std::fs::write(&f, slab(l1, l2, "")).unwrap();
    let out = bin().arg("simulate").arg(&f).arg("--json").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    v["static_moment_Nm"].as_f64().unwrap()
}

/// Through the binary: the static moment of a truck given by axle loads is
/// exactly linear in them, M = c0 + c1 L1 + c2 L2, so its indices are
/// S1_i = ST_i = c_i² Var L_i / (c1² Var L1 + c2² Var L2) with c_i from
/// deterministic `simulate` runs (finite differences of an affine function
/// are exact up to rounding).
#[test]
fn static_moment_of_axle_loads_through_the_binary() {
    let dir = tempfile::tempdir().unwrap();
    let (l1, l2, d) = (6.5e4, 1.175e5, 1.0e4);
    let m0 = static_moment(dir.path(), l1, l2);
    let c1 = (static_moment(dir.path(), l1 + d, l2) - m0) / d;
    let c2 = (static_moment(dir.path(), l1, l2 + d) - m0) / d;
    // Affine indeed: the sum of both steps is the sum of the effects.
    let both = static_moment(dir.path(), l1 + d, l2 + d) - m0;
    assert!((both - (c1 + c2) * d).abs() <= 1e-9 * m0.abs(), "{both} vs {}", (c1 + c2) * d);
    // L1 uniform on [5.5e4, 7.5e4] (variance 2e4²/12), L2 normal sd 8e3.
    let (v1, v2) = (2.0e4f64.powi(2) / 12.0, 8.0e3f64.powi(2));
    let exact = [c1 * c1 * v1 / (c1 * c1 * v1 + c2 * c2 * v2), c2 * c2 * v2 / (c1 * c1 * v1 + c2 * c2 * v2)];
    let sweep = dir.path().join("loads.toml");
    std::fs::write(
        &sweep,
        slab(
            l1,
            l2,
            r#"[sweep]
"bump.height" = [0.03, 0.06]
[sample]
count = 256
seed = 5
design = "saltelli"
outputs = ["static_moment_Nm", "peak_moment_Nm"]
[sample.vars]
"vehicle.axles.1.load" = { dist = "uniform", min = 5.5e4, max = 7.5e4 }
"vehicle.axles.2.load" = { dist = "normal", mean = 1.175e5, sd = 8.0e3 }
"#,
        ),
    )
    .unwrap();
    let out_dir = dir.path().join("run");
    let st = bin().args(["run", "-q"]).arg(&sweep).arg("--out").arg(&out_dir).status().unwrap();
    assert!(st.success());
    let out = bin().arg("sensitivity").arg(&out_dir).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("no indices  limit_height_m") && text.contains("the sweep has no [limit] table"), "{text}");
    let t = bumpsweep::io::sensitivity::read_columns(
        &out_dir.join("sensitivity.parquet"),
        &["bump_height_m", "output", "parameter", "S1", "S1_conf", "ST", "ST_conf", "censored_share"]
            .map(str::to_string),
    )
    .unwrap();
    // 2 heights × 2 outputs × 2 parameters.
    assert_eq!(t.rows, 8);
    let mut checked = 0;
    for r in 0..t.rows {
        assert_eq!(t.num["censored_share"][r], 0.0);
        if t.text["output"][r] != "static_moment_Nm" {
            continue;
        }
        let i =
            ["vehicle.axles.1.load", "vehicle.axles.2.load"].iter().position(|p| *p == t.text["parameter"][r]).unwrap();
        let (s1, s1c, stt, stc) = (t.num["S1"][r], t.num["S1_conf"][r], t.num["ST"][r], t.num["ST_conf"][r]);
        eprintln!(
            "h {} {}: S1 {s1:.4} ± {s1c:.4}, ST {stt:.4} ± {stc:.4}, exact {:.4} (errors {:+.4}, {:+.4})",
            t.num["bump_height_m"][r],
            t.text["parameter"][r],
            exact[i],
            s1 - exact[i],
            stt - exact[i]
        );
        assert!((s1 - exact[i]).abs() < 0.02 && (s1 - exact[i]).abs() <= s1c, "S1 {s1} ± {s1c} vs {}", exact[i]);
        assert!((stt - exact[i]).abs() < 0.02 && (stt - exact[i]).abs() <= stc, "ST {stt} ± {stc} vs {}", exact[i]);
        checked += 1;
    }
    assert_eq!(checked, 4);
}

#[test]
fn a_plain_or_unsampled_run_is_refused_with_one_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    for (name, tail, says) in [
        (
            "plain",
            "[sweep]\n\"bump.height\" = [0.03]\n[sample]\ncount = 4\n[sample.vars]\n\"vehicle.axles.1.load\" = { dist = \"uniform\", min = 5.5e4, max = 7.5e4 }\n",
            "design = \"plain\"",
        ),
        ("grid", "[sweep]\n\"bump.height\" = [0.03, 0.05]\n", "no [sample] table"),
    ] {
        let sweep = dir.path().join(format!("{name}.toml"));
        std::fs::write(&sweep, slab(6.5e4, 1.175e5, tail)).unwrap();
        let out_dir = dir.path().join(name);
        assert!(bin().args(["run", "-q"]).arg(&sweep).arg("--out").arg(&out_dir).status().unwrap().success());
        let out = bin().arg("sensitivity").arg(&out_dir).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.code() == Some(2) && err.contains(says) && err.contains("saltelli"), "{name}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(!out_dir.join("sensitivity.parquet").exists());
    }
}

/// A failed scenario drops its whole base sample (A, B and every AB_i row):
/// a short `solver.t_end`, sampled, makes some drops end before touchdown.
/// The count and the indices are checked against the rule applied here to
/// the summary rows.
#[test]
fn failed_rows_drop_their_whole_base_sample() {
    let dir = tempfile::tempdir().unwrap();
    let (n, k) = (16usize, 2usize);
    let sweep = dir.path().join("fail.toml");
    let tail = format!(
        r#"[sweep]
"bump.height" = [0.06]
[sample]
count = {n}
design = "saltelli"
outputs = ["static_moment_Nm"]
[sample.vars]
"vehicle.axles.1.load" = {{ dist = "uniform", min = 5.5e4, max = 7.5e4 }}
"solver.t_end" = {{ dist = "uniform", min = 0.0005, max = 0.2 }}
"#
    );
    std::fs::write(&sweep, slab(6.5e4, 1.175e5, &tail)).unwrap();
    let out_dir = dir.path().join("run");
    // Exit 3: some scenarios failed.
    let st = bin().args(["run", "-q"]).arg(&sweep).arg("--out").arg(&out_dir).status().unwrap();
    assert_eq!(st.code(), Some(3));
    let rows = bumpsweep::io::sensitivity::read_columns(
        &out_dir.join("summary"),
        &["sample", "status", "static_moment_Nm"].map(str::to_string),
    )
    .unwrap();
    let mut f = vec![vec![f64::NAN; n]; k + 2];
    let mut bad = vec![false; n];
    for r in 0..rows.rows {
        let s = rows.num["sample"][r] as usize;
        f[s / n][s % n] = rows.num["static_moment_Nm"][r];
        bad[s % n] |= rows.text["status"][r] != "ok";
    }
    let kept: Vec<usize> = (0..n).filter(|&j| !bad[j]).collect();
    let dropped = n - kept.len();
    assert!(dropped > 0 && kept.len() >= 2, "the test needs failures and survivors: {dropped} dropped");
    let out = bin().arg("sensitivity").arg(&out_dir).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains(&format!("dropped     {dropped} base sample(s)")), "{text}");
    let pick = |b: usize| kept.iter().map(|&j| f[b][j]).collect::<Vec<f64>>();
    let want = indices(&pick(0), &pick(1), &[pick(2), pick(3)], RESAMPLES, SEED);
    let t = bumpsweep::io::sensitivity::read_columns(
        &out_dir.join("sensitivity.parquet"),
        &["bump_height_m", "parameter", "S1", "S1_conf", "ST", "ST_conf"].map(str::to_string),
    )
    .unwrap();
    // One configuration (the failed rows' null height does not make another).
    assert_eq!(t.rows, k);
    for (r, w) in want.iter().enumerate() {
        assert_eq!(t.num["bump_height_m"][r], 0.06);
        assert_eq!(
            (t.num["S1"][r], t.num["S1_conf"][r], t.num["ST"][r], t.num["ST_conf"][r]),
            (w.s1, w.s1_conf, w.st, w.st_conf)
        );
    }
    // The static moment does not depend on t_end: its total index is 0 exactly.
    assert_eq!(t.text["parameter"][1], "solver.t_end");
    assert_eq!(t.num["ST"][1], 0.0);
}
