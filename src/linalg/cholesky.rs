//! The real Cholesky factor `A = L Lᵀ` of a small symmetric positive-definite
//! matrix (row-major), and the triangular solves with it: the deck's
//! per-harmonic mass and stiffness systems (`model/deck.rs`).
//!
//! The model's and the solver's static solves (`model/mod.rs`,
//! `solver/lti.rs`) take [`SpdFactor`]: this factor up to [`SMALL_SPD`]
//! unknowns (the single girder, where faer's set-up was most of the cost),
//! faer's `llt` above (the deck). The two do not agree to the bit: faer's factor is blocked and vectorised
//! (its products summed in another order, and fused where the CPU has
//! FMA), this one subtracts `a_ik a_jk` one product at a time in `k` order. Measured by the test
//! below on 320 random positive-definite matrices of n = 1..=16: 6,571 of
//! 16,320 factor entries and 2,245 of 2,720 solution entries differ in
//! their bits (all within rounding: 1e-14 of the scale for the factor,
//! 1e-13 for the solution). Moving the single girder's static solves to
//! this one (issue 24, third stop) moved its results by up to ~3e-15 of
//! scale; the deck's stayed on faer's, bit for bit. This one has no set-up,
//! where the deck factors one small `nc × nc` system per harmonic of its
//! static influence sums.

/// Cholesky factor (lower triangle, row-major) of a small symmetric
/// positive-definite matrix; `None` when a pivot is not positive. The upper
/// triangle holds the input's and is never read by the solves below.
pub fn cholesky(a: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut l = a.to_vec();
    cholesky_in_place(&mut l, n).then_some(l)
}

/// [`cholesky`] in place; false when a pivot is not positive.
pub fn cholesky_in_place(a: &mut [f64], n: usize) -> bool {
    for i in 0..n {
        for j in 0..=i {
            // a_ij − Σ_k a_ik a_jk, one product at a time in k order (the
            // slices only spare the bounds checks).
            let (ri, rj) = (&a[i * n..i * n + j], &a[j * n..j * n + j]);
            let s = ri.iter().zip(rj).fold(a[i * n + j], |s, (x, y)| s - x * y);
            if i == j {
                if s.is_nan() || s <= 0.0 {
                    return false;
                }
                a[i * n + i] = s.sqrt();
            } else {
                a[i * n + j] = s / a[j * n + j];
            }
        }
    }
    true
}

/// Solves `L y = b` in place with the factor of [`cholesky`].
pub fn forward_solve(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let s = l[i * n..i * n + i].iter().zip(&b[..i]).fold(b[i], |s, (x, y)| s - x * y);
        b[i] = s / l[i * n + i];
    }
}

/// Solves `Lᵀ x = y` in place with the factor of [`cholesky`].
pub fn backward_solve(l: &[f64], n: usize, b: &mut [f64]) {
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

/// Solves `L Lᵀ x = b` in place with the factor of [`cholesky`].
pub fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
    forward_solve(l, n, b);
    backward_solve(l, n, b);
}

/// Order up to which [`SpdFactor`] factors with [`cholesky`] rather than
/// faer's `llt`: the single girder's systems (n ≈ 14), not the deck's.
pub const SMALL_SPD: usize = 32;

/// The factor of a symmetric positive-definite system for repeated solves:
/// [`cholesky`] up to [`SMALL_SPD`] unknowns, faer's `llt` above. Measured
/// on the single girder (n = 14, callgrind): faer's factor ~6.1 k and
/// solve ~4.7 k instructions (its set-up, not the arithmetic), this
/// factor ~6.6 k and solve ~1 k — with the conversions spared, 0.4 % of a
/// fresh T-beam scenario.
#[derive(Debug)]
pub enum SpdFactor {
    /// The lower factor of [`cholesky`] (row-major n × n).
    Small(Vec<f64>, usize),
    /// faer's.
    Faer(faer::linalg::solvers::Llt<f64>),
}

impl SpdFactor {
    /// Factors `a` (row-major n × n, symmetric); None when it is not
    /// positive definite.
    pub fn new(a: &[f64], n: usize) -> Option<Self> {
        if n <= SMALL_SPD {
            return cholesky(a, n).map(|l| SpdFactor::Small(l, n));
        }
        let m = faer::Mat::<f64>::from_fn(n, n, |i, j| a[i * n + j]);
        let llt = m.llt(faer::Side::Lower).ok().map(SpdFactor::Faer);
        super::clear_avx_state();
        llt
    }

    /// `A⁻¹ b`.
    pub fn solve(&self, b: &[f64]) -> Vec<f64> {
        match self {
            SpdFactor::Small(l, n) => {
                let mut x = b.to_vec();
                cholesky_solve(l, *n, &mut x);
                x
            }
            SpdFactor::Faer(llt) => {
                let bm = faer::Mat::<f64>::from_fn(b.len(), 1, |i, _| b[i]);
                let x = faer::linalg::solvers::Solve::solve(llt, &bm);
                let out = (0..b.len()).map(|i| x[(i, 0)]).collect();
                super::clear_avx_state();
                out
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::clear_avx_state;
    use super::super::tests::Lcg;
    use super::*;

    /// A random symmetric positive-definite `B Bᵀ + n I` (row-major n × n).
    fn spd(n: usize, rng: &mut Lcg) -> Vec<f64> {
        let b: Vec<f64> = (0..n * n).map(|_| rng.next()).collect();
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                a[i * n + j] =
                    (0..n).map(|k| b[i * n + k] * b[j * n + k]).sum::<f64>() + if i == j { n as f64 } else { 0.0 };
            }
        }
        a
    }

    /// The factor and the solve against faer's `llt` (an independent
    /// implementation): equal to rounding, and not to the bit (the count of
    /// entries that differ is printed: the measured reason in the module doc).
    #[test]
    fn agrees_with_faer_llt_to_rounding() {
        let mut rng = Lcg(13);
        let (mut entries, mut differ, mut sol, mut sol_differ) = (0, 0, 0, 0);
        for n in 1..=16 {
            for _ in 0..20 {
                let a = spd(n, &mut rng);
                let l = cholesky(&a, n).expect("positive definite");
                let llt = faer::Mat::<f64>::from_fn(n, n, |i, j| a[i * n + j]).llt(faer::Side::Lower).unwrap();
                let b: Vec<f64> = (0..n).map(|_| rng.next()).collect();
                let fx = faer::linalg::solvers::Solve::solve(&llt, &faer::Mat::<f64>::from_fn(n, 1, |i, _| b[i]));
                let fl = llt.L();
                clear_avx_state();
                let scale = (0..n).map(|i| a[i * n + i]).fold(0.0, f64::max).sqrt();
                for i in 0..n {
                    for j in 0..=i {
                        let (x, y) = (l[i * n + j], fl[(i, j)]);
                        assert!((x - y).abs() <= 1e-14 * scale, "n = {n}, L[{i}][{j}]: {x} vs {y}");
                        entries += 1;
                        differ += usize::from(x.to_bits() != y.to_bits());
                    }
                }
                let mut x = b.clone();
                cholesky_solve(&l, n, &mut x);
                let xn = x.iter().map(|v| v.abs()).fold(0.0, f64::max);
                for i in 0..n {
                    assert!((x[i] - fx[(i, 0)]).abs() <= 1e-13 * xn, "n = {n}, x[{i}]: {} vs {}", x[i], fx[(i, 0)]);
                    sol += 1;
                    sol_differ += usize::from(x[i].to_bits() != fx[(i, 0)].to_bits());
                }
            }
        }
        eprintln!(
            "cholesky against faer's llt, n = 1..=16: {differ} of {entries} factor entries and \
             {sol_differ} of {sol} solution entries differ in their bits"
        );
    }
}
