//! Robust heights of a sampled sweep (docs/limits.md#robust): the
//! per-sample limit searches of one configuration of the other axes taken
//! together, as quantiles over the plausible trucks, with distribution-free
//! confidence bounds, and the recommended height the single-configuration
//! rule gives on those quantiles.
//!
//! - A quantile q_p of n values is the order statistic x_(⌈p n⌉) (1-based),
//!   +∞ values (a height not reached in the bracket) sorting last.
//! - Its 95 % bounds are the order statistics x_(l) ≤ q_p ≤ x_(u) with
//!   P(B ≤ l − 1) ≤ 2.5 % and P(B ≤ u − 1) ≥ 97.5 %, B ~ Binomial(n, p) the
//!   number of samples below the true quantile: P(x_(l) ≤ q_p ≤ x_(u)) ≥ 95 %
//!   for any continuous distribution of independent samples (David &
//!   Nagaraja, *Order Statistics*, 3rd ed., 2003, §7.1). With scrambled
//!   Sobol' or LHS points, which are not independent, the bounds are those
//!   of an independent sample of the same size (conservative for smooth
//!   outputs, whose space-filling estimate scatters less). A bound the n
//!   samples cannot give (l < 1 or u > n) is −∞ or +∞.
//! - With `design = "saltelli"` the blocks A and B (2N points of the
//!   distribution) are the sample; the AB_i rows, which repeat their
//!   coordinates, are left out.

use super::{Criterion, LimitSpec, Signal, Sweep};
use crate::io::limits::LimitResult;
use statrs::distribution::{Binomial, DiscreteCDF};
use toml::Value;

/// Probability that a confidence bound of a quantile leaves on either side.
const TAIL: f64 = 0.025;

/// No quantile (no values, or not applicable).
const NONE: Quantile = Quantile { value: f64::NAN, lo: f64::NAN, hi: f64::NAN };

/// The order statistic x_(⌈p n⌉) of ascending `sorted` (1-based; at least the first).
pub fn order_statistic(sorted: &[f64], p: f64) -> f64 {
    let n = sorted.len();
    if n == 0 {
        return f64::NAN;
    }
    // ⌈p n⌉ computed so that p n landing on an integer up to rounding stays that integer.
    let k = ((p * n as f64) - 1e-9).ceil().clamp(1.0, n as f64) as usize;
    sorted[k - 1]
}

/// The 1-based ranks (l, u) of the order statistics bounding the p-quantile
/// of n independent samples with 95 % confidence; `None`: that side is open.
pub fn bound_ranks(n: usize, p: f64) -> (Option<usize>, Option<usize>) {
    if n == 0 {
        return (None, None);
    }
    let b = Binomial::new(p, n as u64).expect("0 < p < 1");
    // F(k) = P(B ≤ k) rises with k: l is the largest k with F(k − 1) ≤ TAIL,
    // u the least with F(u − 1) ≥ 1 − TAIL (bisection: n may be 10⁶).
    let cdf = |k: usize| b.cdf(k as u64 - 1);
    let first = |pred: &dyn Fn(usize) -> bool| {
        // The least k in 1..=n with pred(k) (pred monotone false → true), n + 1 if none.
        let (mut a, mut z) = (1, n + 1);
        while a < z {
            let m = a + (z - a) / 2;
            if pred(m) {
                z = m;
            } else {
                a = m + 1;
            }
        }
        a
    };
    let above = first(&|k| cdf(k) > TAIL);
    let l = (above > 1).then(|| above - 1);
    let u = Some(first(&|k| cdf(k) >= 1.0 - TAIL)).filter(|&u| u <= n);
    (l, u)
}

/// The p-quantile of `values` (NaN values left out) with its 95 % bounds.
pub fn quantile(values: &[f64], p: f64) -> Quantile {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
    if v.is_empty() {
        return NONE;
    }
    v.sort_by(f64::total_cmp);
    let (l, u) = bound_ranks(v.len(), p);
    Quantile {
        value: order_statistic(&v, p),
        lo: l.map_or(f64::NEG_INFINITY, |l| v[l - 1]),
        hi: u.map_or(f64::INFINITY, |u| v[u - 1]),
    }
}

pub use crate::io::robust::{Quantile, RobustRow, RobustTable};

/// The robust heights of every configuration from the per-sample limit rows
/// `results` of a sampled sweep (all of them, in group order).
///
/// # Panics
/// When the sweep has no `[sample]` (the caller checks).
pub fn robust(sweep: &Sweep, spec: &LimitSpec, results: &[LimitResult]) -> RobustTable {
    let sample = sweep.sample.as_ref().expect("a sampled sweep");
    let axis = sweep.sample_axis().expect("a sample axis");
    let per = sweep.axes[axis].len() as u64;
    // The A and B blocks of a saltelli design, every sample of a plain one.
    let used = match sample.design {
        super::sample::Design::Saltelli => 2 * sample.count,
        super::sample::Design::Plain => per,
    };
    let columns: Vec<(String, bool)> = sweep.swept_columns().into_iter().filter(|(k, _)| k != super::HEIGHT).collect();
    let keep: Vec<usize> = (0..columns.len()).filter(|&j| !sweep.axes[axis].keys.contains(&columns[j].0)).collect();
    let config: Vec<(String, bool)> = keep.iter().map(|&j| columns[j].clone()).collect();
    let c = spec.confidence.unwrap_or(0.95);
    let mut rows = Vec::new();
    for chunk in results.chunk_by(|a, b| a.group / per == b.group / per) {
        let params = keep.iter().map(|&j| chunk[0].params[j].clone()).collect();
        let mine: Vec<&LimitResult> = chunk.iter().filter(|r| r.group % per < used).collect();
        rows.push(row(spec, c, params, &mine));
    }
    let mut explain = vec![format!(
        "Robust heights ({}; quantiles over the samples, [lo–hi] = distribution-free 95 % bounds; per-sample rows in \
         limits.parquet)",
        sample.describe()
    )];
    explain.push(format!(
        "  limit q = the height {:.0} % of the samples stay below the target at; lift q likewise for the lift-off \
         onset; signal q = the height at which {:.0} % give {}× the sensor threshold",
        100.0 * c,
        100.0 * c,
        spec.signal_margin
    ));
    explain.push(format!(
        "  recommended = signal q capped by limit q less {:.0} %{}, {:.1} cm (max_height) and the bracket top; \
         p_* = the share of samples whose height is at or below it",
        100.0 * spec.margin,
        if spec.avoid_liftoff { ", lift q" } else { "" },
        100.0 * spec.max_height
    ));
    let provenance = vec![
        ("bumpsweep_version".into(), env!("CARGO_PKG_VERSION").into()),
        ("sweep_file".into(), sweep.file.clone()),
        ("sweep_hash".into(), super::run::sweep_hash(sweep)),
        ("sample".into(), sample.describe()),
        ("confidence".into(), c.to_string()),
        (
            "quantiles".into(),
            "order statistic x_(ceil(p n)); bounds: order statistics with binomial coverage >= 95 % (2.5 % each side)"
                .into(),
        ),
    ];
    RobustTable { config, rows, explain, provenance }
}

/// A height as a value the quantiles order: not found in the bracket = +∞.
fn or_inf(h: Option<f64>) -> f64 {
    h.unwrap_or(f64::INFINITY)
}

fn row(spec: &LimitSpec, c: f64, params: Vec<Value>, rows: &[&LimitResult]) -> RobustRow {
    let ok: Vec<&&LimitResult> = rows.iter().filter(|r| !r.failed).collect();
    let n = ok.len();
    let signal = spec.min_signal.is_some();
    let col = |f: &dyn Fn(&LimitResult) -> f64| -> Vec<f64> { ok.iter().map(|r| f(r)).collect() };
    let limits = col(&|r| or_inf(r.limit_height));
    let onsets = col(&|r| if spec.avoid_liftoff { or_inf(r.liftoff_onset) } else { f64::NAN });
    let signals = col(&|r| if signal { or_inf(r.signal_height) } else { f64::NAN });
    let useful = col(&|r| if signal { or_inf(r.min_useful_height) } else { f64::NAN });
    let mut out = RobustRow {
        params,
        samples: n as u64,
        failed_samples: (rows.len() - n) as u64,
        confidence: c,
        limit_height: quantile(&limits, 1.0 - c),
        liftoff_onset: quantile(&onsets, 1.0 - c),
        signal_height: quantile(&signals, c),
        min_useful_height: quantile(&useful, c),
        recommended: None,
        recommended_by: String::new(),
        p_exceed: None,
        p_liftoff: None,
        p_signal: None,
        p_useful: None,
        statement: String::new(),
    };
    if n == 0 {
        out.recommended_by = "none: every sample's search failed (see status in limits.parquet)".into();
        out.statement = format!("no robust height: all {} sample(s) failed", rows.len());
        return out;
    }
    let (lo, hi) = spec.bracket;
    // The caps of the single-configuration rule (docs/limits.md), tightest first.
    let mut caps: Vec<(f64, &str)> = vec![(spec.max_height, "max_height"), (hi, "bracket")];
    let lq = out.limit_height.value;
    if lq.is_finite() {
        caps.push(((1.0 - spec.margin) * lq, "limit"));
    }
    let oq = out.liftoff_onset.value;
    if oq.is_finite() {
        caps.push(((oq - spec.tolerance).max(lo), "liftoff"));
    }
    let cap = caps.iter().copied().fold((f64::INFINITY, ""), |b, x| if x.0 < b.0 { x } else { b });
    let (sq, uq) = (out.signal_height.value, out.min_useful_height.value);
    let (h, by) = if !signal {
        (Some(cap.0), cap.1.to_string())
    } else if sq <= cap.0 {
        (Some(sq), "signal".to_string())
    } else if uq <= cap.0 {
        (Some(cap.0), cap.1.to_string())
    } else if uq.is_finite() {
        (
            None,
            format!(
                "none: the minimum useful height {:.1} cm ({:.0} % of the samples) is above the {} cap {:.1} cm",
                100.0 * uq,
                100.0 * c,
                cap.1.replace('_', " "),
                100.0 * cap.0
            ),
        )
    } else {
        (None, format!("none: fewer than {:.0} % of the samples reach the sensor threshold in the bracket", 100.0 * c))
    };
    out.recommended = h;
    out.recommended_by = by;
    if let Some(h) = h {
        let share = |v: &[f64]| v.iter().filter(|x| **x <= h).count() as f64 / n as f64;
        out.p_exceed = Some(share(&limits));
        out.p_liftoff = spec.avoid_liftoff.then(|| share(&onsets));
        out.p_signal = signal.then(|| share(&signals));
        out.p_useful = signal.then(|| share(&useful));
    }
    out.statement = statement(spec, &out, &ok);
    out
}

/// "10.2 cm: 95 % of 512 plausible trucks give at least 2× the threshold on girder 3; …".
fn statement(spec: &LimitSpec, r: &RobustRow, ok: &[&&LimitResult]) -> String {
    let n = r.samples;
    // Whole per cents in the middle, tenths near the ends; never "100 %" or
    // "0 %" for a share that is not exactly that (255 of 256 is 99.6 %).
    let pct = |p: f64| {
        let x = 100.0 * p;
        if x == 0.0 || x == 100.0 || (10.0..=90.0).contains(&x) {
            return format!("{x:.0} %");
        }
        let t = format!("{x:.1}");
        if t == "100.0" || t == "0.0" {
            format!("{x:.2} %")
        } else {
            format!("{t} %")
        }
    };
    let cm = |h: f64| format!("{:.1} cm", 100.0 * h);
    let target = match (spec.criterion, spec.target) {
        (Criterion::Moment, None) => "the design moment".to_string(),
        (Criterion::Moment, Some(t)) => format!("the target moment {:.1} kN·m", t / 1e3),
        (Criterion::Strain, Some(t)) => format!("the target strain {:.1} µε", t * 1e6),
        (Criterion::Deflection, Some(t)) => format!("the target deflection {:.2} mm", t * 1e3),
        (Criterion::Liftoff, _) => "lift-off (the criterion)".to_string(),
        (_, None) => "the target".to_string(),
    };
    let failed = (r.failed_samples > 0)
        .then(|| format!("{} sample(s) failed and are not counted (their status in limits.parquet)", r.failed_samples));
    let Some(h) = r.recommended else {
        let why = r.recommended_by.trim_start_matches("none: ");
        return match failed {
            Some(f) => format!("no robust height: {why}; {f}"),
            None => format!("no robust height: {why}"),
        };
    };
    let mut parts = Vec::new();
    let head = match r.recommended_by.as_str() {
        "signal" => cm(h),
        "limit" => format!(
            "{} (capped: {} of the samples reach {} only above {}, less the {:.0} % margin)",
            cm(h),
            pct(r.confidence),
            target,
            cm(r.limit_height.value),
            100.0 * spec.margin
        ),
        "liftoff" => format!(
            "{} (capped: {} of the samples lift off only above {})",
            cm(h),
            pct(r.confidence),
            cm(r.liftoff_onset.value)
        ),
        "max_height" => format!("{} (capped at max_height)", cm(h)),
        _ => format!("{} (capped at the bracket top)", cm(h)),
    };
    if let (Some(sig), Some(p)) = (spec.min_signal, r.p_signal) {
        let thr = match sig {
            Signal::Strain(x) => format!("{:.1} µε", x * 1e6),
            Signal::Accel(x) => format!("{x} m/s²"),
        };
        let mut girders: Vec<u32> = ok.iter().filter_map(|r| r.signal_girder).collect();
        girders.sort_unstable();
        girders.dedup();
        let on = match (&spec.gauges, girders.as_slice()) {
            (Some(g), _) if g.len() > 1 => format!(
                " on every gauged girder ({})",
                g.iter().map(|g| (g + 1).to_string()).collect::<Vec<_>>().join(", ")
            ),
            (_, [g]) => format!(" on girder {g}"),
            (_, []) => String::new(),
            (_, gs) => format!(
                " on the row's girder (girders {} over the samples)",
                gs.iter().map(|g| g.to_string()).collect::<Vec<_>>().join(", ")
            ),
        };
        let twice = format!("{}× the threshold", spec.signal_margin);
        match r.p_useful {
            // Capped below the signal height: how many reach the threshold itself matters too.
            Some(u) if r.recommended_by != "signal" => parts.push(format!(
                "{head}: {} of {n} plausible trucks reach the threshold {thr}{on}, {} at least {twice}",
                pct(u),
                pct(p)
            )),
            _ => parts.push(format!("{head}: {} of {n} plausible trucks give at least {twice} {thr}{on}", pct(p))),
        }
    } else {
        parts.push(format!("{head}: no sensor threshold given"));
    }
    let exceed = r.p_exceed.map_or(0, |p| (p * n as f64).round() as u64);
    parts.push(if spec.criterion == Criterion::Liftoff {
        format!("{exceed} of {n} lift off")
    } else {
        format!("{exceed} of {n} exceed {target}")
    });
    if let (Some(p), true) = (r.p_liftoff, spec.criterion != Criterion::Liftoff) {
        parts.push(format!("{} lift off", pct(p)));
    }
    parts.extend(failed);
    parts.join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ranks against the binomial coverage summed term by term (an
    /// independent evaluation of the pmf by its recurrence).
    #[test]
    fn bound_ranks_cover_95_percent() {
        for (n, p) in [(512usize, 0.05f64), (512, 0.95), (100, 0.5), (64, 0.1), (1024, 0.05), (20, 0.95)] {
            // In logarithms: (1 − p)^n underflows for n = 512, p = 0.95.
            let mut log = vec![n as f64 * (1.0 - p).ln()];
            for k in 1..=n {
                let prev = log[k - 1];
                log.push(prev + ((n - k + 1) as f64 / k as f64).ln() + (p / (1.0 - p)).ln());
            }
            let pmf: Vec<f64> = log.iter().map(|l| l.exp()).collect();
            let cdf = |k: i64| if k < 0 { 0.0 } else { pmf[..=(k as usize)].iter().sum::<f64>() };
            let (l, u) = bound_ranks(n, p);
            let (lf, uf) = (l.map_or(0, |l| l as i64), u.map_or(n as i64 + 1, |u| u as i64));
            let cover = cdf(uf - 1) - cdf(lf - 1);
            assert!(cover >= 0.95 - 1e-12, "n {n} p {p}: coverage {cover}");
            // Each side at most 2.5 %, and one more rank would break it.
            assert!(cdf(lf - 1) <= TAIL + 1e-12);
            if let Some(l) = l {
                assert!(cdf(l as i64) > TAIL - 1e-12, "l is the largest");
            }
            assert!(cdf(uf - 1) >= 1.0 - TAIL - 1e-12);
            if let Some(u) = u {
                assert!(u == 1 || cdf(u as i64 - 2) < 1.0 - TAIL + 1e-12, "u is the least");
            }
        }
    }

    /// The ranks against exact binomial sums in integer arithmetic (Python's
    /// `math.comb`, run once by hand): n = 512 at 5 % and 95 %, 256 at 5 %, 100 at 50 %.
    #[test]
    fn bound_ranks_match_exact_binomial_sums() {
        assert_eq!(bound_ranks(512, 0.05), (Some(16), Some(37)));
        assert_eq!(bound_ranks(512, 0.95), (Some(476), Some(497)));
        assert_eq!(bound_ranks(256, 0.05), (Some(6), Some(21)));
        assert_eq!(bound_ranks(100, 0.5), (Some(40), Some(61)));
        // 0.95^71 > 2.5 % ≥ 0.95^72: the least sample size with a lower bound of the 5 % quantile.
        assert_eq!(bound_ranks(71, 0.05).0, None);
        assert_eq!(bound_ranks(72, 0.05).0, Some(1));
    }

    #[test]
    fn order_statistic_is_ceil_p_n() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(order_statistic(&v, 0.05), 5.0);
        assert_eq!(order_statistic(&v, 0.95), 95.0);
        assert_eq!(order_statistic(&v, 0.951), 96.0);
        assert_eq!(order_statistic(&v[..10], 0.05), 1.0);
        let w = [1.0, 2.0, f64::INFINITY];
        assert_eq!(order_statistic(&w, 0.95), f64::INFINITY);
    }
}
