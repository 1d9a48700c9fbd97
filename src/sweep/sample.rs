//! Sampled sweeps (`[sample]`, docs/input.md#sample): uncertain parameters
//! drawn from stated distributions, each sample one configuration of the
//! plan.
//!
//! A sample is a set of points of the unit cube `[0, 1)^d`, one coordinate
//! per variable (two per variable for the `saltelli` design: the A and B
//! matrices side by side), and each variable's value is the inverse CDF of
//! its distribution at its coordinate. The whole sample is computed once,
//! in order, when the sweep file is read: it depends on the file alone,
//! never on the machine, the thread count or the shard.
//!
//! The crates, and why:
//! - `sobol_burley`: Owen-scrambled Sobol' points (Joe–Kuo direction
//!   numbers, Burley's hash-based nested scrambling), seeded, pure integer
//!   arithmetic, so every machine gives the same bits. Its coordinates are
//!   multiples of 2⁻²⁴ in [0, 1); we take the middle of that cell, so that a
//!   coordinate is never 0 (an infinite normal quantile), and 2⁻²⁴ is far
//!   finer than the 1/N strata of any sample it can make (N ≤ 2¹⁶).
//! - `statrs`: the standard normal CDF and inverse CDF (erfc and its
//!   inverse to double precision), for `normal` and `lognormal`.
//! - `rand_chacha`: ChaCha8 seeded by `seed_from_u64`, a generator whose
//!   stream the rand project keeps value-stable on every platform, for
//!   `lhs` (the strata permutations and the jitter) and `random`. The
//!   bounded integers and the floats are made here from its `u64`s, so no
//!   distribution code of a library whose values may change between
//!   releases sits between the seed and the sample.

use super::{err, num, Axis};
use crate::error::InputError;
use rand_chacha::rand_core::{Rng, SeedableRng};
use statrs::distribution::{ContinuousCDF, Normal};
use toml::{Table, Value};

/// The pseudo-key of the sample number column (u64, 0-based).
pub const SAMPLE: &str = crate::io::summary::SAMPLE_COLUMN;
/// The pseudo-key of the Saltelli block column ("A", "B", "AB1", …).
pub const SAMPLE_BLOCK: &str = "sample_block";

/// Most base samples (`count`): the Sobol' generator's 2¹⁶ points, and 2²⁰
/// for `lhs` and `random` (so that a stratum index plus its 33-bit jitter is
/// exact in a double).
pub const MAX_SOBOL: u64 = 1 << 16;
/// Most base samples for `lhs` and `random`.
pub const MAX_COUNT: u64 = 1 << 20;

/// How the unit-cube points are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Owen-scrambled Sobol' points.
    Sobol,
    /// Latin hypercube: one point in each of the N strata of every coordinate.
    Lhs,
    /// Independent uniform points.
    Random,
}

/// Which configurations the sample makes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Design {
    /// N configurations, one per point.
    Plain,
    /// N (k + 2) configurations: the blocks A, B and AB_i (A with column i
    /// from B), for Sobol' indices (Saltelli 2010).
    Saltelli,
}

/// One variable's distribution.
#[derive(Debug, Clone, PartialEq)]
pub enum Dist {
    /// Normal with mean and standard deviation, truncated to [lo, hi].
    Normal { mean: f64, sd: f64, lo: f64, hi: f64 },
    /// Lognormal: ln x is normal (mu, sigma); truncated to [lo, hi] in x.
    Lognormal { mu: f64, sigma: f64, lo: f64, hi: f64 },
    /// Uniform on [min, max].
    Uniform { min: f64, max: f64 },
    /// Triangular on [min, max] with its mode.
    Triangular { min: f64, mode: f64, max: f64 },
}

fn std_normal() -> Normal {
    Normal::new(0.0, 1.0).expect("unit normal")
}

impl Dist {
    /// The distribution's (truncated) CDF at `x`.
    pub fn cdf(&self, x: f64) -> f64 {
        match *self {
            Dist::Normal { lo, hi, .. } | Dist::Lognormal { lo, hi, .. } => {
                if x < lo {
                    return 0.0;
                }
                if x >= hi {
                    return 1.0;
                }
                let (fa, fb) = self.tails();
                let z = self.z(x);
                ((std_normal().cdf(z) - fa) / (fb - fa)).clamp(0.0, 1.0)
            }
            Dist::Uniform { min, max } => ((x - min) / (max - min)).clamp(0.0, 1.0),
            Dist::Triangular { min, mode, max } => {
                if x <= min {
                    0.0
                } else if x >= max {
                    1.0
                } else if x <= mode {
                    (x - min).powi(2) / ((max - min) * (mode - min))
                } else {
                    1.0 - (max - x).powi(2) / ((max - min) * (max - mode))
                }
            }
        }
    }

    /// The standard normal argument of `x` (normal and lognormal).
    fn z(&self, x: f64) -> f64 {
        match *self {
            Dist::Normal { mean, sd, .. } => (x - mean) / sd,
            Dist::Lognormal { mu, sigma, .. } => {
                if x <= 0.0 {
                    f64::NEG_INFINITY
                } else {
                    (x.ln() - mu) / sigma
                }
            }
            _ => unreachable!("normal and lognormal only"),
        }
    }

    /// The untruncated CDF at the truncation bounds (normal and lognormal).
    fn tails(&self) -> (f64, f64) {
        let n = std_normal();
        match *self {
            Dist::Normal { lo, hi, .. } | Dist::Lognormal { lo, hi, .. } => (
                if lo.is_finite() { n.cdf(self.z(lo)) } else { 0.0 },
                if hi.is_finite() { n.cdf(self.z(hi)) } else { 1.0 },
            ),
            _ => (0.0, 1.0),
        }
    }

    /// The value at unit-cube coordinate `u` in (0, 1): the inverse CDF.
    pub fn inverse_cdf(&self, u: f64) -> f64 {
        match *self {
            Dist::Normal { mean, sd, lo, hi } => {
                let (fa, fb) = self.tails();
                (mean + sd * std_normal().inverse_cdf(fa + u * (fb - fa))).clamp(lo, hi)
            }
            Dist::Lognormal { mu, sigma, lo, hi } => {
                let (fa, fb) = self.tails();
                (mu + sigma * std_normal().inverse_cdf(fa + u * (fb - fa))).exp().clamp(lo, hi)
            }
            Dist::Uniform { min, max } => min + u * (max - min),
            Dist::Triangular { min, mode, max } => {
                let fc = (mode - min) / (max - min);
                if u < fc {
                    min + (u * (max - min) * (mode - min)).sqrt()
                } else {
                    max - ((1.0 - u) * (max - min) * (max - mode)).sqrt()
                }
            }
        }
    }
}

/// One uncertain parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Var {
    /// Dotted parameter path, as a sweep axis.
    pub key: String,
    /// Its distribution.
    pub dist: Dist,
}

/// A validated `[sample]` table.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleSpec {
    /// Base samples N.
    pub count: u64,
    /// How the points are drawn.
    pub method: Method,
    /// The generator's seed.
    pub seed: u32,
    /// Plain or Saltelli.
    pub design: Design,
    /// Summary columns whose Sobol' indices `sensitivity` will compute.
    pub outputs: Vec<String>,
    /// The variables, in file order.
    pub vars: Vec<Var>,
    /// The table as written, for the manifest.
    pub raw: Table,
}

/// The default `outputs`: the peak moment and strain and the bridge-mode signal.
pub const DEFAULT_OUTPUTS: [&str; 3] = ["peak_moment_Nm", "peak_strain", "bridge_mode_strain_amplitude"];

/// Flattens `[sample.vars]` into (dotted key, distribution table), accepting
/// quoted dotted keys and nested tables (a table with `dist` is a variable).
fn flatten_vars<'a>(
    file: &str,
    prefix: &str,
    t: &'a Table,
    out: &mut Vec<(String, &'a Table)>,
) -> Result<(), InputError> {
    for (k, v) in t {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            Value::Table(inner) if inner.contains_key("dist") => out.push((key, inner)),
            Value::Table(inner) => flatten_vars(file, &key, inner, out)?,
            _ => {
                return Err(err(
                    file,
                    &format!("sample.vars.{key}"),
                    "expected a distribution table, e.g. { dist = \"normal\", mean = 1.0, cv = 0.1 }",
                ))
            }
        }
    }
    Ok(())
}

/// Reads one variable's distribution table; `k` is its full key for messages.
fn parse_dist(file: &str, k: &str, t: &Table) -> Result<Dist, InputError> {
    let dist = match t.get("dist") {
        Some(Value::String(s)) => s.as_str(),
        _ => {
            return Err(err(
                file,
                &format!("{k}.dist"),
                "must be \"normal\", \"lognormal\", \"uniform\" or \"triangular\"",
            ))
        }
    };
    let allowed: &[&str] = match dist {
        "normal" => &["dist", "mean", "sd", "cv", "min", "max"],
        "lognormal" => &["dist", "median", "cv", "min", "max"],
        "uniform" => &["dist", "min", "max"],
        "triangular" => &["dist", "min", "mode", "max"],
        other => {
            return Err(err(
                file,
                &format!("{k}.dist"),
                format!("unknown distribution \"{other}\" (expected normal, lognormal, uniform or triangular)"),
            ))
        }
    };
    for key in t.keys() {
        if !allowed.contains(&key.as_str()) {
            return Err(err(
                file,
                &format!("{k}.{key}"),
                format!("unknown key for a {dist} distribution (expected {})", allowed[1..].join(", ")),
            ));
        }
    }
    let get = |name: &str| -> Result<Option<f64>, InputError> {
        match t.get(name) {
            None => Ok(None),
            Some(v) => match num(v) {
                Some(x) if x.is_finite() => Ok(Some(x)),
                _ => Err(err(file, &format!("{k}.{name}"), "must be a finite number")),
            },
        }
    };
    let need = |name: &str| -> Result<f64, InputError> {
        get(name)?.ok_or_else(|| err(file, &format!("{k}.{name}"), format!("required for a {dist} distribution")))
    };
    let positive = |name: &str, x: f64| -> Result<f64, InputError> {
        if x > 0.0 {
            Ok(x)
        } else {
            Err(err(file, &format!("{k}.{name}"), format!("must be > 0, got {x}")))
        }
    };
    let bounds = |lo: Option<f64>, hi: Option<f64>| -> Result<(f64, f64), InputError> {
        let (lo, hi) = (lo.unwrap_or(f64::NEG_INFINITY), hi.unwrap_or(f64::INFINITY));
        if lo >= hi {
            return Err(err(file, &format!("{k}.max"), format!("must be > min = {lo}, got {hi}")));
        }
        Ok((lo, hi))
    };
    let d = match dist {
        "normal" => {
            let mean = need("mean")?;
            let sd = match (get("sd")?, get("cv")?) {
                (Some(_), Some(_)) => return Err(err(file, k, "give sd or cv, not both")),
                (Some(sd), None) => positive("sd", sd)?,
                (None, Some(cv)) => {
                    if mean == 0.0 {
                        return Err(err(file, &format!("{k}.cv"), "a cv needs a nonzero mean: give sd"));
                    }
                    positive("cv", cv)? * mean.abs()
                }
                (None, None) => return Err(err(file, &format!("{k}.sd"), "a normal distribution needs sd or cv")),
            };
            let (lo, hi) = bounds(get("min")?, get("max")?)?;
            Dist::Normal { mean, sd, lo, hi }
        }
        "lognormal" => {
            let median = positive("median", need("median")?)?;
            let cv = positive("cv", need("cv")?)?;
            let lo = match get("min")? {
                Some(x) => Some(positive("min", x)?),
                None => None,
            };
            let (lo, hi) = bounds(lo, get("max")?)?;
            Dist::Lognormal { mu: median.ln(), sigma: (1.0 + cv * cv).ln().sqrt(), lo: lo.max(0.0), hi }
        }
        "uniform" => {
            let (min, max) = (need("min")?, need("max")?);
            if min >= max {
                return Err(err(file, &format!("{k}.max"), format!("must be > min = {min}, got {max}")));
            }
            Dist::Uniform { min, max }
        }
        _ => {
            let (min, mode, max) = (need("min")?, need("mode")?, need("max")?);
            if min >= max {
                return Err(err(file, &format!("{k}.max"), format!("must be > min = {min}, got {max}")));
            }
            if !(min..=max).contains(&mode) {
                return Err(err(
                    file,
                    &format!("{k}.mode"),
                    format!("must lie in [min, max] = [{min}, {max}], got {mode}"),
                ));
            }
            Dist::Triangular { min, mode, max }
        }
    };
    // A truncation that keeps almost nothing makes every value the bound.
    if let Dist::Normal { .. } | Dist::Lognormal { .. } = d {
        let (fa, fb) = d.tails();
        if fb - fa < 1e-9 {
            return Err(err(
                file,
                k,
                format!("min and max keep a share {:.1e} of the distribution: move them toward its centre", fb - fa),
            ));
        }
    }
    Ok(d)
}

/// Reads and validates `[sample]`; `columns` are the summary column names
/// (for `outputs`).
pub fn parse(file: &str, v: &Value, columns: &[String]) -> Result<SampleSpec, InputError> {
    let Value::Table(t) = v else { return Err(err(file, "sample", "expected a table")) };
    for key in t.keys() {
        if !["count", "method", "seed", "design", "outputs", "vars"].contains(&key.as_str()) {
            return Err(err(
                file,
                &format!("sample.{key}"),
                "unknown key (expected count, method, seed, design, outputs and [sample.vars])",
            ));
        }
    }
    let method = match t.get("method") {
        None => Method::Sobol,
        Some(Value::String(s)) if s == "sobol" => Method::Sobol,
        Some(Value::String(s)) if s == "lhs" => Method::Lhs,
        Some(Value::String(s)) if s == "random" => Method::Random,
        Some(_) => return Err(err(file, "sample.method", "must be \"sobol\", \"lhs\" or \"random\"")),
    };
    let max = if method == Method::Sobol { MAX_SOBOL } else { MAX_COUNT };
    let count = match t.get("count") {
        Some(Value::Integer(n)) if *n >= 2 && *n as u64 <= max => *n as u64,
        Some(_) => {
            return Err(err(
                file,
                "sample.count",
                format!(
                    "must be an integer between 2 and {max}{}",
                    if method == Method::Sobol { " for sobol" } else { "" }
                ),
            ))
        }
        None => return Err(err(file, "sample.count", "required key is missing (the number of base samples, >= 2)")),
    };
    let seed = match t.get("seed") {
        None => 0,
        Some(Value::Integer(n)) if (0..=u32::MAX as i64).contains(n) => *n as u32,
        Some(_) => return Err(err(file, "sample.seed", format!("must be an integer between 0 and {}", u32::MAX))),
    };
    let design = match t.get("design") {
        None => Design::Plain,
        Some(Value::String(s)) if s == "plain" => Design::Plain,
        Some(Value::String(s)) if s == "saltelli" => Design::Saltelli,
        Some(_) => return Err(err(file, "sample.design", "must be \"plain\" or \"saltelli\"")),
    };
    let outputs = match t.get("outputs") {
        None => DEFAULT_OUTPUTS.iter().map(|s| s.to_string()).collect(),
        Some(Value::Array(a)) if !a.is_empty() => {
            let mut out = Vec::new();
            for (i, x) in a.iter().enumerate() {
                match x {
                    Value::String(s) if columns.contains(s) => out.push(s.clone()),
                    Value::String(s) => {
                        return Err(err(
                            file,
                            "sample.outputs",
                            format!("value {}: `{s}` is not a summary column (docs/output.md#summary)", i + 1),
                        ))
                    }
                    _ => return Err(err(file, "sample.outputs", format!("value {} must be a column name", i + 1))),
                }
            }
            out
        }
        Some(_) => return Err(err(file, "sample.outputs", "expected a non-empty list of summary column names")),
    };
    let vars_t = match t.get("vars") {
        Some(Value::Table(v)) if !v.is_empty() => v,
        Some(Value::Table(_)) | None => {
            return Err(err(file, "sample.vars", "a sampled sweep needs at least one variable in [sample.vars]"))
        }
        Some(_) => return Err(err(file, "sample.vars", "expected a table")),
    };
    let mut flat = Vec::new();
    flatten_vars(file, "", vars_t, &mut flat)?;
    let mut vars = Vec::new();
    for (key, dt) in flat {
        let dist = parse_dist(file, &format!("sample.vars.{key}"), dt)?;
        vars.push(Var { key, dist });
    }
    let dims = vars.len() * if design == Design::Saltelli { 2 } else { 1 };
    if method == Method::Sobol && dims > sobol_burley::NUM_DIMENSIONS as usize {
        return Err(err(
            file,
            "sample.vars",
            format!("{dims} coordinates: sobol has {} (use lhs or random)", sobol_burley::NUM_DIMENSIONS),
        ));
    }
    Ok(SampleSpec { count, method, seed, design, outputs, vars, raw: t.clone() })
}

/// A coordinate in (0, 1) from 52 random bits: (k + ½) 2⁻⁵², never 0 or 1.
fn open_unit(x: u64) -> f64 {
    ((x >> 12) as f64 + 0.5) * (1.0 / (1u64 << 52) as f64)
}

/// A uniform integer in 0..n (rejection of the top, uneven, slice of u64).
pub(super) fn below(rng: &mut rand_chacha::ChaCha8Rng, n: u64) -> u64 {
    let zone = u64::MAX - u64::MAX % n;
    loop {
        let x = rng.next_u64();
        if x < zone {
            return x % n;
        }
    }
}

impl SampleSpec {
    /// Number of unit-cube coordinates: k, or 2k for `saltelli` (A beside B).
    pub fn dims(&self) -> usize {
        self.vars.len() * if self.design == Design::Saltelli { 2 } else { 1 }
    }

    /// Configurations the sample makes: N, or N (k + 2) for `saltelli`.
    pub fn configurations(&self) -> u64 {
        match self.design {
            Design::Plain => self.count,
            Design::Saltelli => self.count * (self.vars.len() as u64 + 2),
        }
    }

    /// The N base points, each of [`Self::dims`] coordinates in (0, 1).
    pub fn unit_points(&self) -> Vec<Vec<f64>> {
        let (n, d) = (self.count as usize, self.dims());
        match self.method {
            Method::Sobol => (0..n)
                .map(|i| {
                    (0..d)
                        .map(|j| sobol_burley::sample(i as u32, j as u32, self.seed) as f64 + 0.5 / (1u32 << 24) as f64)
                        .collect()
                })
                .collect(),
            Method::Random => {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(self.seed as u64);
                (0..n).map(|_| (0..d).map(|_| open_unit(rng.next_u64())).collect()).collect()
            }
            Method::Lhs => {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(self.seed as u64);
                let mut pts = vec![vec![0.0; d]; n];
                for j in 0..d {
                    // Fisher–Yates: stratum of point i in coordinate j.
                    let mut perm: Vec<u64> = (0..n as u64).collect();
                    for i in (1..n).rev() {
                        let k = below(&mut rng, i as u64 + 1) as usize;
                        perm.swap(i, k);
                    }
                    for (i, p) in pts.iter_mut().enumerate() {
                        // 32 bits of jitter: stratum + jitter is exact (N ≤ 2²⁰).
                        let v = ((rng.next_u64() >> 32) as f64 + 0.5) * (1.0 / (1u64 << 32) as f64);
                        p[j] = (perm[i] as f64 + v) / n as f64;
                    }
                }
                pts
            }
        }
    }

    /// Each configuration's block name ("" for `plain`) and unit-cube point
    /// (k coordinates), in sample order: `plain` the N points; `saltelli`
    /// the blocks A (samples 0..N), B (N..2N), then AB1 … ABk, block b
    /// holding samples bN..(b+1)N, base point j = sample − bN.
    pub fn design_points(&self) -> Vec<(String, Vec<f64>)> {
        let k = self.vars.len();
        let pts = self.unit_points();
        match self.design {
            Design::Plain => pts.into_iter().map(|p| (String::new(), p)).collect(),
            Design::Saltelli => {
                let mut out = Vec::with_capacity(self.configurations() as usize);
                out.extend(pts.iter().map(|p| ("A".to_string(), p[..k].to_vec())));
                out.extend(pts.iter().map(|p| ("B".to_string(), p[k..].to_vec())));
                for i in 0..k {
                    out.extend(pts.iter().map(|p| {
                        let mut ab = p[..k].to_vec();
                        ab[i] = p[k + i];
                        (format!("AB{}", i + 1), ab)
                    }));
                }
                out
            }
        }
    }

    /// The sample as one zipped axis: `sample`, (`sample_block`), and each
    /// variable's value at every configuration.
    pub fn axis(&self) -> Axis {
        let pts = self.design_points();
        let mut keys = vec![SAMPLE.to_string()];
        let mut values = vec![(0..pts.len() as i64).map(Value::Integer).collect::<Vec<_>>()];
        if self.design == Design::Saltelli {
            keys.push(SAMPLE_BLOCK.to_string());
            values.push(pts.iter().map(|(b, _)| Value::String(b.clone())).collect());
        }
        for (i, v) in self.vars.iter().enumerate() {
            keys.push(v.key.clone());
            values.push(pts.iter().map(|(_, p)| Value::Float(v.dist.inverse_cdf(p[i]))).collect());
        }
        Axis { keys, values }
    }

    /// A one-line description, for `plan`, messages and the manifest.
    pub fn describe(&self) -> String {
        format!(
            "{} {} sample(s) of {} variable(s) (seed {}, {} design: {} configuration(s))",
            self.count,
            match self.method {
                Method::Sobol => "sobol",
                Method::Lhs => "lhs",
                Method::Random => "random",
            },
            self.vars.len(),
            self.seed,
            match self.design {
                Design::Plain => "plain",
                Design::Saltelli => "saltelli",
            },
            self.configurations()
        )
    }
}
