//! Robust heights of a sampled sweep (`bumpsweep limit` with `[sample]`,
//! docs/limits.md#robust) against independent evaluations: the same trucks
//! searched as an ordinary grid, their quantiles taken here by sorting, the
//! recommendation rule applied here by hand; the confidence bounds'
//! coverage by Monte Carlo; and the limit outputs' Sobol' indices against
//! the estimator on the per-sample rows read back, with the censoring done
//! here.

use bumpsweep::io::sensitivity::read_columns;

fn bin() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_bumpsweep"))
}

/// The 20 m T-beam girder of sweeps/tbeam-robust.toml without its sweep,
/// sample and limit tables, then `tail`.
fn tbeam(tail: &str) -> String {
    let base = include_str!("../sweeps/tbeam-robust.toml");
    format!("{}\n{tail}", &base[..base.find("[sweep]").unwrap()])
}

const LIMIT: &str = r#"[limit]
criterion = "moment"
target = "design_moment"
bracket = [0.0, 0.3]
min_signal = { strain = 20.0e-6 }
"#;

fn limit(file: &std::path::Path, out: &std::path::Path) -> String {
    let o = bin().arg("limit").arg(file).arg("--out").arg(out).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success(), "{text}{}", String::from_utf8_lossy(&o.stderr));
    text
}

fn cols(path: &std::path::Path, names: &[&str]) -> bumpsweep::io::sensitivity::Columns {
    read_columns(path, &names.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap()
}

/// x_(ceil(p n)) of the values, +∞ (NaN read from a null) sorting last.
fn order_stat(v: &[f64], p: f64) -> f64 {
    let mut v: Vec<f64> = v.iter().map(|x| if x.is_nan() { f64::INFINITY } else { *x }).collect();
    v.sort_by(f64::total_cmp);
    let k = ((p * v.len() as f64) - 1e-9).ceil() as usize;
    v[k.max(1) - 1]
}

#[test]
fn robust_heights_are_order_statistics_of_the_same_trucks_searched_as_a_grid() {
    let dir = tempfile::tempdir().unwrap();
    let n = 12usize;
    let sampled = dir.path().join("sampled.toml");
    std::fs::write(
        &sampled,
        tbeam(&format!(
            r#"[sweep]
"bump.lateral" = [1.1, 2.7]
[sample]
count = {n}
method = "lhs"
seed = 3
[sample.vars]
"vehicle.axles.2.tire_stiffness" = {{ dist = "normal", mean = 8.0e6, cv = 0.15, min = 4.0e6 }}
"vehicle.body_mass" = {{ dist = "uniform", min = 2.8e4, max = 4.0e4 }}
{LIMIT}"#
        )),
    )
    .unwrap();
    let out = dir.path().join("s");
    let text = limit(&sampled, &out);
    let keys = ["bump.lateral", "vehicle.axles.2.tire_stiffness", "vehicle.body_mass"];
    let heights = ["limit_height_m", "liftoff_onset_m", "signal_height_m", "min_useful_height_m"];
    let per = cols(&out.join("limits.parquet"), &[&keys[..], &heights[..], &["sample"]].concat());
    assert_eq!(per.rows, 2 * n);
    // The same 24 trucks as an ordinary zipped grid: exact values (Debug round-trips).
    let list = |k: &str| per.num[k].iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", ");
    let grid = dir.path().join("grid.toml");
    std::fs::write(
        &grid,
        tbeam(&format!(
            "[sweep]\n[[sweep.zip]]\n{}\n{LIMIT}",
            keys.iter().map(|k| format!("\"{k}\" = [{}]", list(k))).collect::<Vec<_>>().join("\n")
        )),
    )
    .unwrap();
    let gout = dir.path().join("g");
    limit(&grid, &gout);
    let g = cols(&gout.join("limits.parquet"), &heights);
    // A sampled sweep's scans stop at the first crossing; the crossings are the same bit for bit.
    for h in heights {
        for r in 0..2 * n {
            assert_eq!(per.num[h][r].to_bits(), g.num[h][r].to_bits(), "{h} row {r}");
        }
    }
    let rob = cols(
        &out.join("robust.parquet"),
        &[
            "bump.lateral",
            "samples",
            "confidence",
            "limit_height_q_m",
            "limit_height_q_lo_m",
            "limit_height_q_hi_m",
            "liftoff_onset_q_m",
            "signal_height_q_m",
            "min_useful_height_q_m",
            "robust_recommended_height_m",
            "robust_recommended_by",
            "p_exceed_at_recommended",
            "p_liftoff_at_recommended",
            "p_signal_at_recommended",
            "p_useful_at_recommended",
            "statement",
        ],
    );
    assert_eq!(rob.rows, 2);
    let c = 0.95;
    for cfg in 0..2 {
        let pick = |h: &str| g.num[h][cfg * n..(cfg + 1) * n].to_vec();
        assert_eq!(rob.num["bump.lateral"][cfg], [1.1, 2.7][cfg]);
        assert_eq!(rob.num["samples"][cfg], n as f64);
        assert_eq!(rob.num["confidence"][cfg], c);
        let lq = order_stat(&pick("limit_height_m"), 1.0 - c);
        let oq = order_stat(&pick("liftoff_onset_m"), 1.0 - c);
        let sq = order_stat(&pick("signal_height_m"), c);
        let uq = order_stat(&pick("min_useful_height_m"), c);
        let got = |k: &str| rob.num[k][cfg];
        assert_eq!(got("limit_height_q_m"), lq);
        assert_eq!(got("liftoff_onset_q_m"), oq);
        assert_eq!(got("signal_height_q_m"), sq);
        assert_eq!(got("min_useful_height_q_m"), uq);
        // With 12 samples the 5 % quantile is the least value and has no lower bound.
        assert_eq!(got("limit_height_q_lo_m"), f64::NEG_INFINITY);
        assert!(got("limit_height_q_hi_m") >= lq);
        // The rule by hand: caps 15 cm, the bracket top 30 cm, 0.9 × limit q, lift q − 1e-4.
        let mut cap = (0.15, "max_height");
        for (v, by) in [(0.3, "bracket"), (0.9 * lq, "limit"), (oq - 1e-4, "liftoff")] {
            if v.is_finite() && v < cap.0 {
                cap = (v, by);
            }
        }
        let (rec, by) = if sq <= cap.0 { (sq, "signal") } else { (cap.0, cap.1) };
        assert!(uq <= cap.0, "this case has an answer");
        assert_eq!(got("robust_recommended_height_m"), rec);
        assert_eq!(rob.text["robust_recommended_by"][cfg], by);
        let share = |h: &str| pick(h).iter().filter(|x| **x <= rec).count() as f64 / n as f64;
        assert_eq!(got("p_exceed_at_recommended"), share("limit_height_m"));
        assert_eq!(got("p_liftoff_at_recommended"), share("liftoff_onset_m"));
        assert_eq!(got("p_signal_at_recommended"), share("signal_height_m"));
        assert_eq!(got("p_useful_at_recommended"), share("min_useful_height_m"));
        let st = &rob.text["statement"][cfg];
        assert!(st.starts_with(&format!("{:.1} cm", 100.0 * rec)), "{st}");
        let words = if by == "signal" {
            format!("of {n} plausible trucks give at least 2× the threshold 20.0 µε")
        } else {
            format!("of {n} plausible trucks reach the threshold 20.0 µε")
        };
        assert!(st.contains(&words), "{st}");
        assert!(st.contains("exceed the design moment"), "{st}");
        assert!(text.contains(st.as_str()), "the printed table says it in words: {text}");
    }
}

/// With `design = "saltelli"` the robust heights are those of the blocks A
/// and B alone (2N points of the distribution).
#[test]
fn a_saltelli_design_counts_its_a_and_b_blocks() {
    let dir = tempfile::tempdir().unwrap();
    let n = 6;
    let f = dir.path().join("salt.toml");
    std::fs::write(
        &f,
        tbeam(&format!(
            r#"[sample]
count = {n}
design = "saltelli"
[sample.vars]
"vehicle.body_mass" = {{ dist = "uniform", min = 2.8e4, max = 4.0e4 }}
"bridge.design_moment" = {{ dist = "uniform", min = 1.5e6, max = 1.8e6 }}
{LIMIT}"#
        )),
    )
    .unwrap();
    let out = dir.path().join("o");
    limit(&f, &out);
    let per = cols(&out.join("limits.parquet"), &["sample", "limit_height_m"]);
    assert_eq!(per.rows, n * 4);
    let rob = cols(&out.join("robust.parquet"), &["samples", "limit_height_q_m"]);
    assert_eq!(rob.num["samples"][0], (2 * n) as f64);
    let ab: Vec<f64> = (0..per.rows)
        .filter(|&r| per.num["sample"][r] < (2 * n) as f64)
        .map(|r| per.num["limit_height_m"][r])
        .collect();
    assert_eq!(rob.num["limit_height_q_m"][0], order_stat(&ab, 0.05));
}

/// The bounds' coverage, by Monte Carlo: uniform samples, whose p-quantile is p.
#[test]
fn the_quantile_bounds_cover_the_true_quantile_95_percent_of_the_time() {
    use rand_chacha::rand_core::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
    let trials = 4000;
    for (n, p) in [(512usize, 0.05), (512, 0.95), (64, 0.5), (100, 0.9)] {
        let mut hit = 0;
        for _ in 0..trials {
            let v: Vec<f64> = (0..n).map(|_| (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64).collect();
            let q = bumpsweep::sweep::robust::quantile(&v, p);
            assert!(q.lo <= q.value && q.value <= q.hi);
            hit += usize::from(q.lo <= p && p <= q.hi);
        }
        let cover = hit as f64 / trials as f64;
        // At least 95 % less three standard errors (0.0034), and not far above
        // (the discrete ranks overshoot 95 % by at most a few per cent).
        assert!(cover >= 0.95 - 3.0 * (0.95f64 * 0.05 / trials as f64).sqrt(), "n {n} p {p}: {cover}");
        assert!(cover <= 0.985, "n {n} p {p}: {cover}");
    }
}

#[test]
fn confidence_is_refused_without_a_sample_and_outside_its_range() {
    let dir = tempfile::tempdir().unwrap();
    for (tail, want) in [
        (format!("[sweep]\n\"bump.lateral\" = [1.1]\n{LIMIT}confidence = 0.9\n"), "limit.confidence"),
        (
            format!(
                "[sample]\ncount = 4\n[sample.vars]\n\"vehicle.body_mass\" = {{ dist = \"uniform\", min = 3e4, max = 4e4 }}\n{LIMIT}confidence = 1.5\n"
            ),
            "limit.confidence",
        ),
    ] {
        let f = dir.path().join("bad.toml");
        std::fs::write(&f, tbeam(&tail)).unwrap();
        let out = dir.path().join("o");
        let o = bin().arg("limit").arg(&f).arg("--out").arg(&out).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(want) && err.contains("bad.toml"), "{err}");
        assert!(!out.join("limits.parquet").exists() && !out.join("robust.parquet").exists());
    }
}

/// The limit outputs' indices: the estimator (tests/sensitivity.rs checks it
/// against closed forms and SALib) on the per-sample rows read back here,
/// nulls censored here at the bracket top; a parameter that cannot move the
/// lift-off onset (the design moment: a target, not a model property) has
/// both indices 0 exactly.
#[test]
fn limit_outputs_have_indices_with_their_censoring() {
    use bumpsweep::sweep::sensitivity::{indices, RESAMPLES, SEED};
    let dir = tempfile::tempdir().unwrap();
    let (n, k) = (16usize, 2usize);
    let top = 0.12;
    let f = dir.path().join("salt.toml");
    let lim = LIMIT.replace("bracket = [0.0, 0.3]", &format!("bracket = [0.0, {top}]"));
    std::fs::write(
        &f,
        tbeam(&format!(
            r#"[sweep]
"bump.height" = [0.05]
[sample]
count = {n}
design = "saltelli"
outputs = ["peak_moment_Nm"]
[sample.vars]
"vehicle.body_mass" = {{ dist = "uniform", min = 2.4e4, max = 4.0e4 }}
"bridge.design_moment" = {{ dist = "uniform", min = 1.5e6, max = 1.8e6 }}
{lim}"#
        )),
    )
    .unwrap();
    let out = dir.path().join("o");
    let st = bin().args(["run", "-q"]).arg(&f).arg("--out").arg(&out).status().unwrap();
    assert!(st.success());
    limit(&f, &out);
    let o = bin().arg("sensitivity").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let per = cols(&out.join("limits.parquet"), &["sample", "limit_height_m", "liftoff_onset_m"]);
    let t = cols(
        &out.join("sensitivity.parquet"),
        &["output", "parameter", "S1", "S1_conf", "ST", "ST_conf", "censored_share", "bump_height_m"],
    );
    let mut seen = 0;
    for out_name in ["limit_height_m", "liftoff_onset_m"] {
        let mut f = vec![vec![f64::NAN; n]; k + 2];
        let mut censored = 0;
        for r in 0..per.rows {
            let s = per.num["sample"][r] as usize;
            let v = per.num[out_name][r];
            censored += usize::from(v.is_nan());
            f[s / n][s % n] = if v.is_nan() { top } else { v };
        }
        let want = indices(&f[0], &f[1], &f[2..], RESAMPLES, SEED);
        let rows: Vec<usize> = (0..t.rows).filter(|&r| t.text["output"][r] == out_name).collect();
        assert_eq!(rows.len(), k, "{out_name}");
        for (i, &r) in rows.iter().enumerate() {
            assert!(t.num["bump_height_m"][r].is_nan(), "a limit output has no height");
            assert_eq!(t.num["censored_share"][r], censored as f64 / per.rows as f64);
            let w = &want[i];
            for (name, v) in [("S1", w.s1), ("S1_conf", w.s1_conf), ("ST", w.st), ("ST_conf", w.st_conf)] {
                let g = t.num[name][r];
                assert!(g == v || (g.is_nan() && v.is_nan()), "{out_name} {name}: {g} vs {v}");
            }
        }
        if out_name == "limit_height_m" {
            assert!(censored > 0 && censored < per.rows, "the test needs some limits beyond the bracket: {censored}");
            assert!(want.iter().all(|w| w.st.is_finite()));
        }
        if out_name == "liftoff_onset_m" {
            assert!(censored < per.rows, "the test needs lift-offs in the bracket");
            assert_eq!(t.text["parameter"][rows[1]], "bridge.design_moment");
            assert_eq!((t.num["S1"][rows[1]], t.num["ST"][rows[1]]), (0.0, 0.0));
        }
        seen += 1;
    }
    assert_eq!(seen, 2);
}

/// A sample whose search is refused (here: the dead load alone reaches a
/// sampled design moment) is `search_failed` in limits.parquet, counted in
/// `failed_samples` and left out of the quantiles.
#[test]
fn failed_searches_are_counted_and_left_out() {
    let dir = tempfile::tempdir().unwrap();
    let n = 24usize;
    let f = dir.path().join("fail.toml");
    std::fs::write(
        &f,
        tbeam(&format!(
            r#"[sample]
count = {n}
method = "lhs"
seed = 5
[sample.vars]
"bridge.design_moment" = {{ dist = "uniform", min = 2.0e5, max = 1.8e6 }}
{LIMIT}"#
        )),
    )
    .unwrap();
    let out = dir.path().join("o");
    let text = limit(&f, &out);
    let per = cols(&out.join("limits.parquet"), &["search_failed", "limit_height_m", "recommended_by"]);
    let failed: Vec<usize> = (0..per.rows).filter(|&r| per.num["search_failed"][r] == 1.0).collect();
    assert!(!failed.is_empty() && failed.len() < n, "the test needs some refused samples: {}", failed.len());
    for &r in &failed {
        assert!(
            per.text["recommended_by"][r].starts_with("none: no capacity left"),
            "{}",
            per.text["recommended_by"][r]
        );
    }
    let ok: Vec<f64> = (0..per.rows).filter(|r| !failed.contains(r)).map(|r| per.num["limit_height_m"][r]).collect();
    let rob = cols(&out.join("robust.parquet"), &["samples", "failed_samples", "limit_height_q_m", "statement"]);
    assert_eq!(rob.num["failed_samples"][0], failed.len() as f64);
    assert_eq!(rob.num["samples"][0], ok.len() as f64);
    assert_eq!(rob.num["limit_height_q_m"][0], order_stat(&ok, 0.05));
    assert!(rob.text["statement"][0].contains(&format!("{} sample(s) failed", failed.len())), "{text}");
}
