//! LU factorisation with partial pivoting of a small dense complex matrix,
//! and the solve with it: the inverse iteration of the quadratic
//! eigenproblem `(λ² + λ C + K) v = 0` (`solver/lti.rs`, `quadratic_eigen`),
//! 14 of them per fresh system.
//!
//! Written out because faer's general LU and its matrix set-up cost ~5× the
//! arithmetic at these sizes (n ≤ 40, `lti::QUADRATIC_MAX`). The row
//! operation is the vector kernel [`crate::simd::csub_scaled`], the same
//! products and subtractions as the plain loop. Both functions are
//! compiled with AVX2 where the CPU has it (one dispatch per call instead
//! of one per row operation): 13.7 k → 11.0 k instructions per 14 × 14
//! factorisation and 4.8 k → 3.5 k per solve, the same bits
//! (docs/dev/perf-log.md, "Fresh single-girder scenarios").

use faer::c64;

/// LU factorisation with partial pivoting of a small dense complex matrix
/// (row-major n × n) in place, the row exchanges in `piv`; false if a pivot
/// is exactly zero or not finite. Written out because faer's general LU costs
/// more in set-up than in arithmetic at the sizes of one contact set (n ≤ 40).
pub fn clu_in_place(a: &mut [c64], n: usize, piv: &mut [usize]) -> bool {
    // Compiled with AVX2 where the CPU has it, as `real_eigenvalues`: one
    // dispatch per factorisation instead of one per row operation, the
    // same operations (no fused multiply-add), so the same bits.
    #[cfg(target_arch = "x86_64")]
    if let Some(s) = crate::simd::avx2() {
        return s.vectorize(Factor { a, n, piv });
    }
    factor(a, n, piv)
}

/// [`clu_in_place`]'s call, run by `V3::vectorize`.
#[cfg(target_arch = "x86_64")]
struct Factor<'a> {
    a: &'a mut [c64],
    n: usize,
    piv: &'a mut [usize],
}

#[cfg(target_arch = "x86_64")]
impl pulp::NullaryFnOnce for Factor<'_> {
    type Output = bool;
    #[inline(always)]
    fn call(self) -> bool {
        factor(self.a, self.n, self.piv)
    }
}

#[inline(always)]
fn factor(a: &mut [c64], n: usize, piv: &mut [usize]) -> bool {
    for k in 0..n {
        let (mut p, mut best) = (k, -1.0);
        for i in k..n {
            let v = a[i * n + k].norm_sqr();
            if v > best {
                (p, best) = (i, v);
            }
        }
        piv[k] = p;
        if !(best > 0.0 && best.is_finite()) {
            return false;
        }
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
        }
        let inv = c64::new(1.0, 0.0) / a[k * n + k];
        for i in k + 1..n {
            let f = a[i * n + k] * inv;
            a[i * n + k] = f;
            if f != c64::new(0.0, 0.0) {
                let (top, rest) = a.split_at_mut(i * n);
                crate::simd::csub_scaled(&mut rest[k + 1..n], f, &top[k * n + k + 1..k * n + n]);
            }
        }
    }
    true
}

/// Solves `A x = b` in place with the factor of [`clu_in_place`].
pub fn clu_solve(lu: &[c64], n: usize, piv: &[usize], b: &mut [c64]) {
    #[cfg(target_arch = "x86_64")]
    if let Some(s) = crate::simd::avx2() {
        return s.vectorize(Solve { lu, n, piv, b });
    }
    solve(lu, n, piv, b)
}

/// [`clu_solve`]'s call, run by `V3::vectorize`.
#[cfg(target_arch = "x86_64")]
struct Solve<'a> {
    lu: &'a [c64],
    n: usize,
    piv: &'a [usize],
    b: &'a mut [c64],
}

#[cfg(target_arch = "x86_64")]
impl pulp::NullaryFnOnce for Solve<'_> {
    type Output = ();
    #[inline(always)]
    fn call(self) {
        solve(self.lu, self.n, self.piv, self.b)
    }
}

#[inline(always)]
fn solve(lu: &[c64], n: usize, piv: &[usize], b: &mut [c64]) {
    for k in 0..n {
        b.swap(k, piv[k]);
    }
    // The same products and subtractions in the same order as indexed
    // loops, over zipped slices (no bounds check per product).
    let (lu, b) = (&lu[..n * n], &mut b[..n]);
    for (i, row) in lu.chunks_exact(n).enumerate() {
        let (done, rest) = b.split_at_mut(i);
        let mut s = rest[0];
        for (l, x) in row[..i].iter().zip(done.iter()) {
            s -= l * x;
        }
        rest[0] = s;
    }
    for (i, row) in lu.chunks_exact(n).enumerate().rev() {
        let (head, done) = b.split_at_mut(i + 1);
        let mut s = head[i];
        for (l, x) in row[i + 1..].iter().zip(done.iter()) {
            s -= l * x;
        }
        head[i] = s / row[i];
    }
}
