//! Sobol' sensitivity indices of one output from a `saltelli` design
//! (docs/output.md#sensitivity): which uncertain parameter drives the
//! output's scatter, alone (first order, S1) and with all its interactions
//! (total, ST).
//!
//! The inputs are the output at the N base points of the blocks A and B and
//! of each AB_i (A with parameter i taken from B), row j of every block
//! belonging to base point j. The estimators:
//! - f centred by the mean of all N (k + 2) values (the estimate of S1
//!   below is not shift-invariant; centring removes its noise of order
//!   mean² / V);
//! - V = the variance (divided by 2N) of f_A and f_B together;
//! - S1_i = mean(f_B (f_ABi − f_A)) / V (Saltelli et al. 2010, table 2 (b));
//! - ST_i = mean((f_A − f_ABi)²) / (2V) (Jansen 1999).
//!
//! The 95 % intervals are bootstrap percentile intervals: the N base rows
//! (A, B and every AB_i of one base point together) resampled with
//! replacement, the indices recomputed, the 2.5 % and 97.5 % order
//! statistics of the resampled indices taken; `*_conf` is half their
//! distance. The resampling generator is ChaCha8 with a fixed seed (a
//! stream the rand project keeps value-stable on every platform), so the
//! intervals are the same on every machine.

use rand_chacha::rand_core::SeedableRng;

/// Bootstrap resamples per interval.
pub const RESAMPLES: usize = 1000;
/// The bootstrap generator's seed.
pub const SEED: u64 = 0x5eed_50b0;

/// One parameter's indices of one output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Indices {
    /// First-order index (the share of the output's variance the parameter
    /// explains alone); NaN when the output does not vary.
    pub s1: f64,
    /// Half-width of S1's bootstrap 95 % percentile interval.
    pub s1_conf: f64,
    /// Total index (the share with every interaction it takes part in).
    pub st: f64,
    /// Half-width of ST's bootstrap 95 % percentile interval.
    pub st_conf: f64,
}

/// The point estimates (S1_i, ST_i) for every parameter i over the base
/// rows `rows` (indices into the blocks; repeated for a bootstrap resample).
fn point(fa: &[f64], fb: &[f64], fab: &[Vec<f64>], rows: &[usize]) -> Vec<(f64, f64)> {
    let n = rows.len() as f64;
    let mean = rows.iter().map(|&j| fa[j] + fb[j]).sum::<f64>() / (2.0 * n);
    let var = rows.iter().map(|&j| (fa[j] - mean).powi(2) + (fb[j] - mean).powi(2)).sum::<f64>() / (2.0 * n);
    fab.iter()
        .map(|ab| {
            if var > 0.0 {
                let s1 = rows.iter().map(|&j| fb[j] * (ab[j] - fa[j])).sum::<f64>() / n / var;
                let st = rows.iter().map(|&j| (fa[j] - ab[j]).powi(2)).sum::<f64>() / n / (2.0 * var);
                (s1, st)
            } else {
                (f64::NAN, f64::NAN)
            }
        })
        .collect()
}

/// Half the distance between the 2.5 % and 97.5 % order statistics of `v`
/// (NaN values, from resamples whose output did not vary, left out).
fn half_width(v: &mut Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let at = |p: f64| v[((p * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
    0.5 * (at(0.975) - at(0.025))
}

/// The indices of every parameter: `fa`, `fb` the output at the N base
/// points of blocks A and B, `fab[i]` at those of block AB_(i+1), each of
/// length N ≥ 2; `resamples` bootstrap resamples drawn from `seed`.
///
/// # Panics
/// When the blocks' lengths differ or N < 2 (the caller groups the rows).
pub fn indices(fa: &[f64], fb: &[f64], fab: &[Vec<f64>], resamples: usize, seed: u64) -> Vec<Indices> {
    let n = fa.len();
    assert!(n >= 2 && fb.len() == n && fab.iter().all(|v| v.len() == n), "blocks of equal length >= 2");
    // Centred first: S1's terms f_B (f_ABi − f_A) are not shift-invariant,
    // and an output whose mean is large against its spread (a peak moment
    // of 1.5 MN·m scattering by a few %) would drown the estimate in
    // noise of order mean² / V. The mean of all N (k + 2) values is taken
    // once, before any resample (as SALib does since 1.4).
    let total = fa.len() + fb.len() + fab.iter().map(Vec::len).sum::<usize>();
    let mean = (fa.iter().chain(fb).chain(fab.iter().flatten()).sum::<f64>()) / total as f64;
    let centre = |v: &[f64]| v.iter().map(|x| x - mean).collect::<Vec<f64>>();
    let (fa, fb) = (&centre(fa)[..], &centre(fb)[..]);
    let fab: Vec<Vec<f64>> = fab.iter().map(|v| centre(v)).collect();
    let fab = &fab[..];
    let all: Vec<usize> = (0..n).collect();
    let est = point(fa, fb, fab, &all);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut boot_s1 = vec![Vec::with_capacity(resamples); fab.len()];
    let mut boot_st = vec![Vec::with_capacity(resamples); fab.len()];
    let mut rows = vec![0; n];
    for _ in 0..resamples {
        for r in rows.iter_mut() {
            *r = super::sample::below(&mut rng, n as u64) as usize;
        }
        for (i, (s1, st)) in point(fa, fb, fab, &rows).into_iter().enumerate() {
            boot_s1[i].push(s1);
            boot_st[i].push(st);
        }
    }
    est.into_iter()
        .enumerate()
        .map(|(i, (s1, st))| Indices {
            s1,
            s1_conf: if s1.is_finite() { half_width(&mut boot_s1[i]) } else { f64::NAN },
            st,
            st_conf: if st.is_finite() { half_width(&mut boot_st[i]) } else { f64::NAN },
        })
        .collect()
}

/// The outputs of a limit search whose indices `sensitivity` computes when
/// `limits.parquet` exists (a height not reached in the bracket censored at
/// the bracket top).
/// The minimum useful height is one of them: where no robust height exists it
/// is the one that lies above the caps, and what drives it is what to measure.
pub const LIMIT_OUTPUTS: [&str; 4] = ["limit_height_m", "liftoff_onset_m", "signal_height_m", "min_useful_height_m"];

/// What [`analyse`] found besides the indices: the base samples it dropped.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Dropped {
    /// Summary rows whose status is not "ok".
    pub failed_rows: u64,
    /// Base samples dropped (A, B and every AB_i of that base point) for a
    /// failed or missing row, summed over the configurations.
    pub base_samples: u64,
    /// Base samples dropped for one output alone (its value null there), summed
    /// over configurations and outputs.
    pub null_values: u64,
    /// Configurations × outputs left with fewer than 2 base samples (no indices).
    pub too_few: u64,
    /// Per-sample limit rows whose search failed (limits.parquet's `search_failed`).
    pub failed_searches: u64,
    /// Why the limit outputs have no indices (no limits.parquet, another
    /// `[limit]` table), if they have none.
    pub limits_skipped: Option<String>,
}

/// The summary column of the height (each height is a configuration of its own).
const HEIGHT_COLUMN: &str = "bump_height_m";

/// The rows of one configuration: for every design configuration s of the
/// sample (block s / N, base point s % N) its row, and which base points failed.
struct Group {
    params: Vec<toml::Value>,
    at: Vec<Option<usize>>,
    failed: Vec<bool>,
}

/// The Sobol' indices of every `[sample] outputs` column of the `saltelli`
/// run in `dir` (its summary rows), per configuration of the other sweep
/// axes and height, for every sampled parameter; and, when `limits.parquet`
/// exists, of the limit outputs per configuration of the other axes. A base
/// sample with any failed or missing row at a configuration is dropped there
/// whole (its A, B and every AB_i row), so that every estimator sees the
/// same base points.
pub fn analyse(
    dir: &std::path::Path,
    sweep: &super::Sweep,
) -> crate::error::Result<(crate::io::sensitivity::SensitivityTable, Dropped)> {
    use crate::io::sensitivity::{read_columns, SensitivityTable};
    let refuse = |m: String| crate::error::Error::Output { path: dir.to_path_buf(), message: m };
    let spec = match &sweep.sample {
        Some(s) if s.design == super::sample::Design::Saltelli => s,
        // Bad input (exit 2), named by the key to change.
        Some(_) => {
            return Err(crate::error::InputError::new(
                &sweep.file,
                "sample.design",
                "the run's design = \"plain\": Sobol' indices need design = \"saltelli\" (docs/input.md#sample)",
            )
            .into())
        }
        None => {
            return Err(crate::error::InputError::new(
                &sweep.file,
                "sample",
                "the run's sweep has no [sample] table: Sobol' indices need a sampled sweep with design = \"saltelli\" (docs/input.md#sample)",
            )
            .into())
        }
    };
    let summary = dir.join("summary");
    if !summary.is_dir() {
        return Err(refuse("no summary/ here: run the sweep first (bumpsweep run)".into()));
    }
    let sample_keys: Vec<String> = sweep.sample_axis().map(|a| sweep.axes[a].keys.clone()).unwrap_or_default();
    let others: Vec<(String, bool)> =
        sweep.swept_columns().into_iter().filter(|(k, _)| !sample_keys.contains(k) && k != super::HEIGHT).collect();
    let mut config = others.clone();
    config.push((HEIGHT_COLUMN.to_string(), false));
    let mut want: Vec<String> = config.iter().map(|c| c.0.clone()).collect();
    // The height from the plan's column: a failed row's `bump_height_m` is null.
    want.extend(["status", super::sample::SAMPLE, super::HEIGHT].map(str::to_string));
    want.extend(spec.outputs.iter().cloned());
    let cols = read_columns(&summary, &want)?;
    let mut dropped = Dropped::default();
    let height = |r: usize| match cols.num.get(super::HEIGHT) {
        Some(h) if sweep.has_height_axis() => h[r],
        _ => sweep.base_scenario.bump.height,
    };
    let failed_row = |r: usize| cols.text.get("status").is_some_and(|st| st[r] != "ok");
    let groups = group(&cols, &config, spec, &|r| Some(height(r)), &failed_row).map_err(refuse)?;
    dropped.failed_rows = (0..cols.rows).filter(|&r| failed_row(r)).count() as u64;
    let mut rows = Vec::new();
    for out in &spec.outputs {
        let v = cols.num.get(out);
        let value = |r: usize| (v.map_or(f64::NAN, |v| v[r]), false);
        indices_of(&groups, spec, out, &value, &mut rows, &mut dropped);
    }
    let mut provenance = vec![
        ("bumpsweep_version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        ("sweep_file".to_string(), sweep.file.clone()),
        ("sweep_hash".to_string(), super::layout::sweep_hash(sweep)),
        ("sample".to_string(), spec.describe()),
        ("estimators".to_string(), "S1 Saltelli 2010, ST Jansen 1999, V of [f_A; f_B] (divided by 2N)".to_string()),
        (
            "intervals".to_string(),
            format!("bootstrap percentile 95 %, {RESAMPLES} resamples of the base rows (ChaCha8 seed {SEED:#x}); *_conf = half-width"),
        ),
    ];
    if let Some(top) = limit_outputs(dir, sweep, spec, &others, &mut rows, &mut dropped)? {
        provenance.push((
            "censoring".to_string(),
            format!("limit outputs: a height not reached in the bracket counts as the bracket top {top} m"),
        ));
    }
    // Outputs first, then the configurations in run order, then the parameters as sampled.
    let order: Vec<&str> = spec.outputs.iter().map(String::as_str).chain(LIMIT_OUTPUTS).collect();
    rows.sort_by_key(|r| order.iter().position(|o| *o == r.output));
    Ok((SensitivityTable { config, rows, provenance }, dropped))
}

/// The rows of `cols` by configuration (the `config` columns; the height's
/// value from `height`), in the order of their first row.
fn group(
    cols: &crate::io::sensitivity::Columns,
    config: &[(String, bool)],
    spec: &super::sample::SampleSpec,
    height: &dyn Fn(usize) -> Option<f64>,
    failed_row: &dyn Fn(usize) -> bool,
) -> Result<Vec<Group>, String> {
    let (n, k) = (spec.count as usize, spec.vars.len());
    let sample = cols.num.get(super::sample::SAMPLE).ok_or("the table has no sample column")?;
    let mut groups: Vec<Group> = Vec::new();
    let mut by_key: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    for r in 0..cols.rows {
        let params: Vec<toml::Value> = config
            .iter()
            .map(|(c, text)| match (text, cols.num.get(c), cols.text.get(c)) {
                _ if c == HEIGHT_COLUMN => height(r).map_or(toml::Value::String(String::new()), toml::Value::Float),
                (false, Some(v), _) if crate::scenario::INTEGER_KEYS.contains(&c.as_str()) => {
                    toml::Value::Integer(v[r] as i64)
                }
                (false, Some(v), _) => toml::Value::Float(v[r]),
                (_, _, Some(t)) => toml::Value::String(t[r].clone()),
                _ => toml::Value::String(String::new()),
            })
            .collect();
        let key = params.iter().map(|v| v.to_string()).collect::<Vec<_>>().join("\u{1f}");
        let g = *by_key.entry(key).or_insert_with(|| {
            groups.push(Group { params, at: vec![None; n * (k + 2)], failed: vec![false; n] });
            groups.len() - 1
        });
        let s = sample[r] as usize;
        if s >= n * (k + 2) {
            return Err(format!("sample {s} is outside the design's {} configurations", n * (k + 2)));
        }
        if failed_row(r) {
            groups[g].failed[s % n] = true;
        }
        groups[g].at[s] = Some(r);
    }
    Ok(groups)
}

/// The indices of output `out` in every group, into `rows`; `value(r)` is
/// row r's value and whether it was censored.
fn indices_of(
    groups: &[Group],
    spec: &super::sample::SampleSpec,
    out: &str,
    value: &dyn Fn(usize) -> (f64, bool),
    rows: &mut Vec<crate::io::sensitivity::SensitivityRow>,
    dropped: &mut Dropped,
) {
    let (n, k) = (spec.count as usize, spec.vars.len());
    for g in groups {
        // Base point j is kept when every block has its row and none failed.
        let whole: Vec<usize> =
            (0..n).filter(|&j| !g.failed[j] && (0..k + 2).all(|b| g.at[b * n + j].is_some())).collect();
        dropped.base_samples += (n - whole.len()) as u64;
        let at = |b: usize, j: usize| value(g.at[b * n + j].expect("kept rows are present"));
        let kept: Vec<usize> = whole.iter().copied().filter(|&j| (0..k + 2).all(|b| at(b, j).0.is_finite())).collect();
        dropped.null_values += (whole.len() - kept.len()) as u64;
        let censored = kept.iter().map(|&j| (0..k + 2).filter(|&b| at(b, j).1).count()).sum::<usize>();
        let censored_share = if kept.is_empty() { f64::NAN } else { censored as f64 / (kept.len() * (k + 2)) as f64 };
        let ind = if kept.len() >= 2 {
            let fa: Vec<f64> = kept.iter().map(|&j| at(0, j).0).collect();
            let fb: Vec<f64> = kept.iter().map(|&j| at(1, j).0).collect();
            let fab: Vec<Vec<f64>> = (0..k).map(|i| kept.iter().map(|&j| at(i + 2, j).0).collect()).collect();
            indices(&fa, &fb, &fab, RESAMPLES, SEED)
        } else {
            dropped.too_few += 1;
            vec![Indices { s1: f64::NAN, s1_conf: f64::NAN, st: f64::NAN, st_conf: f64::NAN }; k]
        };
        for (var, x) in spec.vars.iter().zip(ind) {
            rows.push(crate::io::sensitivity::SensitivityRow {
                params: g.params.clone(),
                output: out.to_string(),
                parameter: var.key.clone(),
                s1: x.s1,
                s1_conf: x.s1_conf,
                st: x.st,
                st_conf: x.st_conf,
                censored_share,
            });
        }
    }
}

/// The indices of the limit outputs from `DIR/limits.parquet`, per
/// configuration of the `others` axes (their `bump_height_m` null), into
/// `rows`; the bracket top the censored values take, or None with the reason
/// in `dropped.limits_skipped`.
fn limit_outputs(
    dir: &std::path::Path,
    sweep: &super::Sweep,
    spec: &super::sample::SampleSpec,
    others: &[(String, bool)],
    rows: &mut Vec<crate::io::sensitivity::SensitivityRow>,
    dropped: &mut Dropped,
) -> crate::error::Result<Option<f64>> {
    use crate::io::sensitivity::{key_value, read_columns};
    let path = dir.join(super::limit_progress::RESULT);
    let Some(limit) = &sweep.limit else {
        dropped.limits_skipped = Some("the sweep has no [limit] table".into());
        return Ok(None);
    };
    if !path.is_file() {
        dropped.limits_skipped =
            Some(format!("no {} here: run `bumpsweep limit` on the sweep first", super::limit_progress::RESULT));
        return Ok(None);
    }
    if key_value(&path, "limit_hash")?.as_deref() != Some(&super::limit_progress::limit_hash(limit)) {
        dropped.limits_skipped = Some(format!(
            "{} was searched with another [limit] table than the sweep file's: run `bumpsweep limit` again",
            path.display()
        ));
        return Ok(None);
    }
    let mut want: Vec<String> = others.iter().map(|c| c.0.clone()).collect();
    want.extend([super::sample::SAMPLE, "search_failed"].map(str::to_string));
    want.extend(LIMIT_OUTPUTS.map(str::to_string));
    let cols = read_columns(&path, &want)?;
    let mut config = others.to_vec();
    config.push((HEIGHT_COLUMN.to_string(), false));
    let failed = |r: usize| cols.num.get("search_failed").is_some_and(|f| f[r] != 0.0);
    let refuse = |m: String| crate::error::Error::Output { path: path.clone(), message: m };
    let groups = group(&cols, &config, spec, &|_| None, &failed).map_err(refuse)?;
    dropped.failed_searches = (0..cols.rows).filter(|&r| failed(r)).count() as u64;
    let top = limit.bracket.1;
    for out in LIMIT_OUTPUTS {
        // A lift-off onset not searched, a signal height without a threshold: no output.
        let signal = matches!(out, "signal_height_m" | "min_useful_height_m");
        if (out == "liftoff_onset_m" && !limit.avoid_liftoff) || (signal && limit.min_signal.is_none()) {
            continue;
        }
        let v = cols.num.get(out);
        let value = |r: usize| match v.map(|v| v[r]) {
            Some(x) if x.is_finite() => (x, false),
            // Null: not reached in the bracket, so above its top.
            _ => (top, true),
        };
        indices_of(&groups, spec, out, &value, rows, dropped);
    }
    Ok(Some(top))
}
