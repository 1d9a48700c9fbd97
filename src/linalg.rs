//! Linear-algebra helpers shared by the model assembly and the solver, kept
//! apart so that neither reaches into the other for them.

/// Clears the upper halves of the AVX registers after faer's vectorised code.
///
/// faer returns with them dirty; the SSE-encoded libm entry points (`exp`,
/// `sin`, `cos`) then pay a state-transition penalty on every call: measured
/// here, a complex `exp` went from 12.6 ns to 293 ns after one eigensolve.
pub fn clear_avx_state() {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU supports AVX (checked above); vzeroupper only
            // zeroes the upper register halves, which no live value occupies
            // between Rust statements.
            unsafe { zeroupper() }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn zeroupper() {
    std::arch::x86_64::_mm256_zeroupper();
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
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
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
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * b[k];
        }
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

/// LU factorisation with partial pivoting of a small dense complex matrix
/// (row-major n × n) in place, the row exchanges in `piv`; false if a pivot
/// is exactly zero or not finite. Written out because faer's general LU costs
/// more in set-up than in arithmetic at the sizes of one contact set (n ≤ 40).
pub fn clu_in_place(a: &mut [faer::c64], n: usize, piv: &mut [usize]) -> bool {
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
        let inv = faer::c64::new(1.0, 0.0) / a[k * n + k];
        for i in k + 1..n {
            let f = a[i * n + k] * inv;
            a[i * n + k] = f;
            if f != faer::c64::new(0.0, 0.0) {
                let (top, rest) = a.split_at_mut(i * n);
                let (rk, ri) = (&top[k * n + k + 1..k * n + n], &mut rest[k + 1..n]);
                for (x, y) in ri.iter_mut().zip(rk) {
                    *x -= f * y;
                }
            }
        }
    }
    true
}

/// Solves `A x = b` in place with the factor of [`clu_in_place`].
pub fn clu_solve(lu: &[faer::c64], n: usize, piv: &[usize], b: &mut [faer::c64]) {
    for k in 0..n {
        b.swap(k, piv[k]);
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= lu[i * n + k] * b[k];
        }
        b[i] = s;
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= lu[i * n + k] * b[k];
        }
        b[i] = s / lu[i * n + i];
    }
}
