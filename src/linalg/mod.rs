//! Small dense linear algebra of the model assembly and the solver, kept
//! apart so that neither reaches into the other for it.
//!
//! faer does the general work: the symmetric eigenproblems ([`sym_eigen`]),
//! the deck's static Cholesky, the full eigendecomposition and the
//! fallbacks. The four algorithms written out here each have a measured
//! reason, given in their module's doc (figures from docs/dev/perf-log.md):
//! - `cholesky`: the real Cholesky factor and solves of the deck's small
//!   per-harmonic systems and of the single girder's static solves
//!   (`SpdFactor`; faer's above 32 unknowns);
//! - `clu`: the complex LU of the quadratic eigenproblem's inverse
//!   iteration (faer's set-up costs ~5× the arithmetic at n ≤ 40);
//! - `hessenberg_qr`: eigenvalues of a real matrix by Householder and
//!   Francis double-shift QR, without Schur vectors (860 k → 543 k
//!   instructions per 28 × 28 system against faer's);
//! - `secular`: the roots of a rank-one update's secular equation by
//!   Aberth–Ehrlich (faer has no such solver).
//!
//! Every public item is re-exported here, so `crate::linalg::NAME` is the
//! path to use.

mod cholesky;
mod clu;
mod hessenberg_qr;
mod secular;

pub use cholesky::{backward_solve, cholesky, cholesky_in_place, cholesky_solve, forward_solve, SpdFactor, SMALL_SPD};
pub use clu::{clu_in_place, clu_solve};
pub use hessenberg_qr::real_eigenvalues;
pub use secular::secular_roots;

/// `|z|` as `√(re² + im²)`, for the solver's eigenvalues and steps.
///
/// `c64::norm` is libm's `hypot`, which guards against an overflow of
/// `re²` that these magnitudes (|λ| below 1e8 s⁻¹) never come near, at
/// ~56 instructions a call, and is an SSE-encoded call from loops compiled
/// for AVX (see [`clear_avx_state`]): ~400 calls per fresh single-girder
/// scenario were 2 % of its cycles (docs/dev/perf-log.md). The two differ
/// by at most an ulp or two.
#[inline(always)]
pub fn modulus(z: faer::c64) -> f64 {
    (z.re * z.re + z.im * z.im).sqrt()
}

/// Clears the upper halves of the AVX registers after faer's vectorised code.
///
/// faer returns with them dirty; the SSE-encoded libm entry points (`exp`,
/// `sin`, `cos`) then pay a state-transition penalty on every call: measured
/// here, a complex `exp` went from 12.6 ns to 293 ns after one eigensolve.
/// The instruction is pulp's safe `vzeroupper` under its AVX token (the
/// token proves the CPU has AVX; no live value occupies the upper halves
/// between Rust statements).
pub fn clear_avx_state() {
    #[cfg(target_arch = "x86_64")]
    if let Some(avx) = pulp::core_arch::x86::Avx::try_new() {
        avx._mm256_zeroupper();
    }
}

/// Eigen-decomposition of a small symmetric matrix `a` (row-major n × n):
/// eigenvalues ascending and the orthonormal eigenvectors (column `c` at
/// `vecs[c * n..(c + 1) * n]`); `None` if faer fails.
pub fn sym_eigen(a: &[f64], n: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    let m = faer::Mat::<f64>::from_fn(n, n, |i, j| 0.5 * (a[i * n + j] + a[j * n + i]));
    let evd = m.self_adjoint_eigen(faer::Side::Lower).ok()?;
    let s = evd.S().column_vector();
    let u = evd.U();
    let vals: Vec<f64> = (0..n).map(|i| s[i]).collect();
    let vecs: Vec<f64> = (0..n).flat_map(|c| (0..n).map(move |i| (c, i))).map(|(c, i)| u[(i, c)]).collect();
    clear_avx_state();
    Some((vals, vecs))
}

#[cfg(test)]
pub(crate) mod tests {
    //! Helpers of the tests of every algorithm here (and of `crate::cexp`).

    /// Deterministic uniform numbers for tests (a 64-bit LCG; no test needs more).
    pub(crate) struct Lcg(pub u64);
    impl Lcg {
        /// In [0, 1).
        pub fn unit(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        /// In [−1, 1).
        pub fn next(&mut self) -> f64 {
            self.unit() * 2.0 - 1.0
        }
    }
}
