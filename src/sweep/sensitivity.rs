//! Sobol' sensitivity indices of one output from a `saltelli` design
//! (docs/output.md#sensitivity): which uncertain parameter drives the
//! output's scatter, alone (first order, S1) and with all its interactions
//! (total, ST).
//!
//! The inputs are the output at the N base points of the blocks A and B and
//! of each AB_i (A with parameter i taken from B), row j of every block
//! belonging to base point j. The estimators:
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

use rand_chacha::rand_core::{Rng, SeedableRng};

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

/// A uniform integer in 0..n (rejection of the top, uneven, slice of u64).
fn below(rng: &mut rand_chacha::ChaCha8Rng, n: u64) -> u64 {
    let zone = u64::MAX - u64::MAX % n;
    loop {
        let x = rng.next_u64();
        if x < zone {
            return x % n;
        }
    }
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
    let all: Vec<usize> = (0..n).collect();
    let est = point(fa, fb, fab, &all);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut boot_s1 = vec![Vec::with_capacity(resamples); fab.len()];
    let mut boot_st = vec![Vec::with_capacity(resamples); fab.len()];
    let mut rows = vec![0; n];
    for _ in 0..resamples {
        for r in rows.iter_mut() {
            *r = below(&mut rng, n as u64) as usize;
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
