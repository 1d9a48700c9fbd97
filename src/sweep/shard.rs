//! How a plan is cut: the shard of this process (from `--shard K/N` or the
//! scheduler's variables), the scenario ids each shard owns, and the
//! chunking of a shard into fresh parts.
//!
//! Shard K of N owns a contiguous range of whole groups,
//! `[⌊(K−1)G/N⌋, ⌊KG/N⌋)`, so every shard gets within one group of 1/N of
//! the scenarios.

use super::Sweep;

/// The shard from the scheduler's variables: a SLURM job array
/// (`SLURM_ARRAY_TASK_ID` mapped through `SLURM_ARRAY_TASK_MIN`, `_STEP`
/// and `_COUNT`: shard `(ID − MIN) / STEP + 1` of `COUNT`), or a Kubernetes
/// Indexed Job (`JOB_COMPLETION_INDEX`, 0-based, of `JOB_COMPLETIONS`, which
/// the Job must set to its `completions`). None outside either; an id that
/// does not fit is an error naming the variables, never a full run.
pub fn shard_from_env() -> std::result::Result<Option<(u64, u64)>, String> {
    shard_from_vars(|k| std::env::var(k).ok())
}

/// [`shard_from_env`] over any variable lookup.
pub fn shard_from_vars(var: impl Fn(&str) -> Option<String>) -> std::result::Result<Option<(u64, u64)>, String> {
    let num = |k: &str| -> std::result::Result<Option<u64>, String> {
        match var(k) {
            None => Ok(None),
            Some(v) => v.trim().parse().map(Some).map_err(|_| format!("{k}={v} is not a non-negative integer")),
        }
    };
    if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
        let count = num("SLURM_ARRAY_TASK_COUNT")?
            .ok_or("SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not: give --shard K/N")?;
        let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        let step = num("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
        let fits = id >= min && (id - min) % step == 0 && (id - min) / step < count;
        if !fits {
            return Err(format!(
                "SLURM_ARRAY_TASK_ID={id} is not one of the array's {count} tasks MIN + i × STEP \
                 (SLURM_ARRAY_TASK_MIN={min}, SLURM_ARRAY_TASK_STEP={step}); for an array given as a \
                 list, pass --shard K/N"
            ));
        }
        return Ok(Some(((id - min) / step + 1, count)));
    }
    if let Some(i) = num("JOB_COMPLETION_INDEX")? {
        let n = num("JOB_COMPLETIONS")?.ok_or(
            "JOB_COMPLETION_INDEX is set but JOB_COMPLETIONS is not: set it to the Job's completions (see scripts/k8s/)",
        )?;
        if n == 0 || i >= n {
            return Err(format!("JOB_COMPLETION_INDEX={i} does not fit JOB_COMPLETIONS={n}"));
        }
        return Ok(Some((i + 1, n)));
    }
    Ok(None)
}

/// The scenario ids of shard `(k, n)`: whole groups `[⌊(k−1)G/n⌋, ⌊kG/n⌋)`.
pub fn shard_range(sweep: &Sweep, shard: Option<(u64, u64)>) -> std::ops::Range<u64> {
    plan_shard_range(sweep.groups(), sweep.group_len(), shard)
}

/// [`shard_range`] of a plan of `groups` groups of `group_len` scenarios.
pub(crate) fn plan_shard_range(groups: u64, group_len: u64, shard: Option<(u64, u64)>) -> std::ops::Range<u64> {
    let g = groups as u128;
    let (a, b) = match shard {
        None => (0, g),
        Some((k, n)) => ((k as u128 - 1) * g / n as u128, k as u128 * g / n as u128),
    };
    (a as u64) * group_len..(b as u64) * group_len
}

/// Parses `K/N`.
pub fn parse_shard(s: &str) -> std::result::Result<(u64, u64), String> {
    let (k, n) = s.split_once('/').ok_or_else(|| format!("`{s}`: expected K/N, e.g. 2/8"))?;
    let (k, n): (u64, u64) = (
        k.trim().parse().map_err(|_| format!("`{s}`: K is not a number"))?,
        n.trim().parse().map_err(|_| format!("`{s}`: N is not a number"))?,
    );
    if n == 0 || k == 0 || k > n {
        return Err(format!("`{s}`: need 1 <= K <= N"));
    }
    Ok((k, n))
}

/// The chunking of a plan.
#[derive(Debug, Clone, Copy)]
pub struct Chunking {
    /// Groups per chunk.
    pub groups_per_chunk: u64,
    /// Number of chunks.
    pub chunks: u64,
}

impl Chunking {
    /// Chunks of about `rows` scenarios, in whole groups.
    pub fn new(sweep: &Sweep, rows: u64) -> Self {
        let gpc = (rows / sweep.group_len()).max(1);
        Chunking { groups_per_chunk: gpc, chunks: sweep.groups().div_ceil(gpc) }
    }

    /// Scenarios per fresh part.
    pub fn rows_per_part(&self, sweep: &Sweep) -> u64 {
        self.groups_per_chunk * sweep.group_len()
    }
}
