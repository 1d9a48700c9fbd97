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
                crate::simd::csub_scaled(&mut rest[k + 1..n], f, &top[k * n + k + 1..k * n + n]);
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

/// Eigenvalues of a small dense real matrix `a` (row-major n × n,
/// overwritten): Householder reduction to upper Hessenberg form, then the
/// implicit Francis double-shift QR iteration (Golub & Van Loan, *Matrix
/// Computations*, 4th ed., algorithms 7.4.2 and 7.5.2), with the deflation
/// test |h_k,k−1| ≤ ε (|h_k−1,k−1| + |h_kk|) and ad hoc exceptional shifts
/// after 10 and 20 steps without one. Written out because faer's general
/// eigensolver spends ~3× the arithmetic in set-up at n ≤ 80; only the
/// eigenvalues are formed (no Schur vectors), so each QR step touches the
/// active window alone. `None` when the iteration does not converge in 30
/// steps per eigenvalue or meets a non-finite entry (the caller then falls
/// back on faer). Conjugate pairs come out adjacent, positive imaginary part
/// first, in the order they deflate along the diagonal.
pub fn real_eigenvalues(a: &mut [f64], n: usize) -> Option<Vec<faer::c64>> {
    if a.iter().any(|x| !x.is_finite()) {
        return None;
    }
    hessenberg_in_place(a, n);
    let mut out = vec![faer::c64::new(0.0, 0.0); n];
    hessenberg_qr(a, n, &mut out).then_some(out)
}

/// Reduces `a` (row-major n × n) to upper Hessenberg form in place by
/// Householder similarity transformations (the reflectors are not kept).
fn hessenberg_in_place(a: &mut [f64], n: usize) {
    let mut v = vec![0.0; n];
    let mut w = vec![0.0; n];
    for k in 0..n.saturating_sub(2) {
        let x0 = a[(k + 1) * n + k];
        let below: f64 = (k + 2..n).map(|i| a[i * n + k] * a[i * n + k]).sum();
        if below == 0.0 {
            continue;
        }
        let r = (x0 * x0 + below).sqrt();
        let alpha = if x0 > 0.0 { -r } else { r };
        // H = I − τ v vᵀ with v_{k+1} = 1 maps column k below the diagonal onto α e_{k+1}.
        let tau = (alpha - x0) / alpha;
        let u = x0 - alpha;
        v[k + 1] = 1.0;
        for i in k + 2..n {
            v[i] = a[i * n + k] / u;
        }
        // From the left on rows k+1.., columns k+1.. (column k is known: α e_{k+1}).
        w[k + 1..n].iter_mut().for_each(|x| *x = 0.0);
        for i in k + 1..n {
            let vi = v[i];
            for (wj, aij) in w[k + 1..n].iter_mut().zip(&a[i * n + k + 1..i * n + n]) {
                *wj += vi * aij;
            }
        }
        for i in k + 1..n {
            let f = tau * v[i];
            for (aij, wj) in a[i * n + k + 1..i * n + n].iter_mut().zip(&w[k + 1..n]) {
                *aij -= f * wj;
            }
        }
        a[(k + 1) * n + k] = alpha;
        for i in k + 2..n {
            a[i * n + k] = 0.0;
        }
        // From the right on all rows, columns k+1...
        for i in 0..n {
            let row = &mut a[i * n + k + 1..i * n + n];
            let s: f64 = row.iter().zip(&v[k + 1..n]).map(|(x, y)| x * y).sum::<f64>() * tau;
            for (x, y) in row.iter_mut().zip(&v[k + 1..n]) {
                *x -= s * y;
            }
        }
    }
}

/// Reflector `I − τ v vᵀ`, v = (1, v1, v2), that maps (x, y, z) onto a multiple of e1.
fn reflector3(x: f64, y: f64, z: f64) -> Option<(f64, f64, f64, f64)> {
    let r = (x * x + y * y + z * z).sqrt();
    if r == 0.0 {
        return None;
    }
    let alpha = if x > 0.0 { -r } else { r };
    let u = x - alpha;
    Some(((alpha - x) / alpha, y / u, z / u, alpha))
}

/// Eigenvalues of an upper Hessenberg matrix `h` (row-major n × n,
/// overwritten) into `out`; false when it does not converge.
fn hessenberg_qr(h: &mut [f64], n: usize, out: &mut [faer::c64]) -> bool {
    let at = |i: usize, j: usize| i * n + j;
    let norm: f64 = h.iter().map(|x| x.abs()).sum();
    let eps = f64::EPSILON;
    let mut left = 30 * n.max(10);
    let mut hi = n;
    let mut since = 0;
    while hi > 0 {
        let i = hi - 1;
        // The active window is l..=i: the last negligible subdiagonal above i.
        let mut l = i;
        while l > 0 {
            let mut s = h[at(l - 1, l - 1)].abs() + h[at(l, l)].abs();
            if s == 0.0 {
                s = norm;
            }
            if h[at(l, l - 1)].abs() <= eps * s {
                h[at(l, l - 1)] = 0.0;
                break;
            }
            l -= 1;
        }
        if l == i {
            out[i] = faer::c64::new(h[at(i, i)], 0.0);
            hi -= 1;
            since = 0;
            continue;
        }
        if l + 1 == i {
            let (p, q) = eig2(h[at(l, l)], h[at(l, i)], h[at(i, l)], h[at(i, i)]);
            out[l] = p;
            out[i] = q;
            hi -= 2;
            since = 0;
            continue;
        }
        if left == 0 {
            return false;
        }
        left -= 1;
        since += 1;
        // Shifts: the trailing 2 × 2 block's eigenvalues, as their sum s and product t.
        let (s, t) = if since % 10 == 0 {
            let e = h[at(i, i - 1)].abs() + h[at(i - 1, i - 2)].abs();
            (1.5 * e, e * e)
        } else {
            let (a, b, c, d) = (h[at(i - 1, i - 1)], h[at(i - 1, i)], h[at(i, i - 1)], h[at(i, i)]);
            (a + d, a * d - b * c)
        };
        // First column of (H − σ1)(H − σ2) restricted to the window.
        let (h00, h01, h10, h11, h21) =
            (h[at(l, l)], h[at(l, l + 1)], h[at(l + 1, l)], h[at(l + 1, l + 1)], h[at(l + 2, l + 1)]);
        let mut x = h00 * h00 + h01 * h10 - s * h00 + t;
        let mut y = h10 * (h00 + h11 - s);
        let mut z = h10 * h21;
        for k in l..i - 1 {
            if let Some((tau, v1, v2, alpha)) = reflector3(x, y, z) {
                let c0 = if k == l { l } else { k - 1 };
                let (r0, rest) = h[k * n..(k + 3) * n].split_at_mut(n);
                let (r1, r2) = rest.split_at_mut(n);
                for ((a, b), c) in r0[c0..=i].iter_mut().zip(&mut r1[c0..=i]).zip(&mut r2[c0..=i]) {
                    let f = tau * (*a + v1 * *b + v2 * *c);
                    *a -= f;
                    *b -= f * v1;
                    *c -= f * v2;
                }
                if k > l {
                    h[at(k, k - 1)] = alpha;
                    h[at(k + 1, k - 1)] = 0.0;
                    h[at(k + 2, k - 1)] = 0.0;
                }
                for r in l..=(k + 3).min(i) {
                    let [a, b, c] = &mut h[r * n + k..r * n + k + 3] else { unreachable!() };
                    let f = tau * (*a + v1 * *b + v2 * *c);
                    *a -= f;
                    *b -= f * v1;
                    *c -= f * v2;
                }
            }
            x = h[at(k + 1, k)];
            y = h[at(k + 2, k)];
            if k + 3 <= i {
                z = h[at(k + 3, k)];
            }
        }
        // The last reflector is 2 × 2, on rows i−1 and i.
        if let Some((tau, v1, _, alpha)) = reflector3(x, y, 0.0) {
            let k = i - 1;
            for j in k - 1..=i {
                let f = tau * (h[at(k, j)] + v1 * h[at(i, j)]);
                h[at(k, j)] -= f;
                h[at(i, j)] -= f * v1;
            }
            h[at(k, k - 1)] = alpha;
            h[at(i, k - 1)] = 0.0;
            for r in l..=i {
                let f = tau * (h[at(r, k)] + v1 * h[at(r, i)]);
                h[at(r, k)] -= f;
                h[at(r, i)] -= f * v1;
            }
        }
        if h[at(i, i)].is_nan() || h[at(i, i - 1)].is_nan() {
            return false;
        }
    }
    true
}

/// Eigenvalues of the real 2 × 2 matrix [[a, b], [c, d]]: a conjugate pair
/// (positive imaginary part first) or two reals, without cancellation.
fn eig2(a: f64, b: f64, c: f64, d: f64) -> (faer::c64, faer::c64) {
    let p = 0.5 * (a - d);
    let disc = p * p + b * c;
    if disc >= 0.0 {
        let z = p + disc.sqrt().copysign(p);
        let (l1, l2) = if z == 0.0 { (d, d) } else { (d + z, d - (b / z) * c) };
        (faer::c64::new(l1, 0.0), faer::c64::new(l2, 0.0))
    } else {
        let (re, im) = (d + p, (-disc).sqrt());
        (faer::c64::new(re, im), faer::c64::new(re, -im))
    }
}

/// The roots of the secular function `f(μ) = 1 + Σ_j a_j / (λ_j − μ)` that
/// are not zero: the eigenvalues of a rank-one update `A + e wᵀ` of a
/// diagonalised `A = Σ λ_j r_j l_jᵀ`, whose residues are `a_j = (wᵀ r_j)(l_jᵀ e)`
/// (`det(A + e wᵀ − μ) = det(A − μ) f(μ)`). `zeros` roots are known to be at
/// μ = 0 (rigid-body modes the update creates) and are divided out.
///
/// Each root comes as `(p, δ)`, μ = λ_p + δ with λ_p its nearest pole:
/// a root a rounding error from its pole (a mode the update barely touches)
/// keeps δ to full relative accuracy, and so does its eigenvector
/// `Σ r_j (l_jᵀ e) / (λ_j − μ)`, whose largest coefficient is `1/δ`. The
/// roots are found together by the Aberth–Ehrlich iteration (Gauss–Seidel
/// order; Bini, *Numer. Algorithms* 13, 1996) on the polynomial
/// `f(μ) Π (μ − λ_j) / μ^zeros`, started at each pole's first-order root
/// `δ = a_p / (1 + Σ_{j≠p} a_j / (λ_j − λ_p))`. `None` if the poles are not
/// distinct or the iteration does not converge to full accuracy. A pole of
/// zero residue is a root of its own and must be left out by the caller.
pub fn secular_roots(poles: &[faer::c64], res: &[faer::c64], zeros: usize) -> Option<Vec<(usize, faer::c64)>> {
    let np = poles.len();
    if np < zeros || res.len() != np {
        return None;
    }
    let start = secular_starts(poles, res)?;
    // Conjugate pairs (each at 2q, 2q + 1, upper first) with conjugate
    // residues: the roots come in pairs too, and half of them are iterated,
    // each with its mirror image in the Aberth sums.
    let pairs = zeros % 2 == 0
        && np % 2 == 0
        && (0..np)
            .step_by(2)
            .all(|p| poles[p].im > 0.0 && poles[p + 1] == poles[p].conj() && res[p + 1] == res[p].conj());
    // A pair of roots that should split into two real ones cannot while
    // iterated as mirror images: then every root is iterated.
    if pairs {
        if let Some(r) = aberth(poles, res, zeros, &start, true) {
            return Some(r);
        }
    }
    aberth(poles, res, zeros, &start, false)
}

/// The starts of [`secular_roots`]: every pole's first-order root, nearer
/// its pole than any other; None if two poles coincide.
fn secular_starts(poles: &[faer::c64], res: &[faer::c64]) -> Option<Vec<(usize, faer::c64)>> {
    use faer::c64;
    let np = poles.len();
    let one = c64::new(1.0, 0.0);
    let mut start = Vec::with_capacity(np);
    for p in 0..np {
        let mut s = c64::new(0.0, 0.0);
        let mut gap = f64::INFINITY;
        for j in 0..np {
            if j != p {
                let d = poles[j] - poles[p];
                gap = gap.min(d.norm_sqr());
                s += res[j] * recip(d);
            }
        }
        if gap.is_nan() || gap <= 0.0 {
            return None;
        }
        let gap = gap.sqrt();
        let mut d = res[p] / (one + s);
        let cap = 0.4 * gap.min(poles[p].norm().max(f64::MIN_POSITIVE));
        if d.norm().is_nan() || d.norm() > cap {
            d = if d.norm().is_finite() && d.norm() > 0.0 { d * (cap / d.norm()) } else { c64::new(0.0, cap) };
        }
        // A real start stays real under a real iteration: let it leave the axis.
        if poles[p].im == 0.0 && d.im == 0.0 {
            d.im = 1e-3 * d.norm().max(1e-6 * cap);
        }
        start.push((p, d));
    }
    Some(start)
}

/// The Aberth–Ehrlich iteration of [`secular_roots`] from `start` (one per
/// pole), over conjugate pairs when `paired`.
fn aberth(
    poles: &[faer::c64],
    res: &[faer::c64],
    zeros: usize,
    start: &[(usize, faer::c64)],
    paired: bool,
) -> Option<Vec<(usize, faer::c64)>> {
    use faer::c64;
    let np = poles.len();
    let one = c64::new(1.0, 0.0);
    let mirror = |p: usize| if paired { p ^ 1 } else { p };
    let mut order: Vec<usize> = (0..np).filter(|p| !paired || p % 2 == 0).collect();
    order.sort_by(|&x, &y| poles[x].norm_sqr().total_cmp(&poles[y].norm_sqr()));
    let drop = if paired { zeros / 2 } else { zeros };
    let mut roots: Vec<(usize, c64)> = order[drop..].iter().map(|&p| start[p]).collect();
    roots.sort_by_key(|r| r.0);
    let na = roots.len();
    // A root whose step came within tolerance is at rounding (the iteration
    // is cubic) and stays where it is; the others go on around it.
    let mut done = vec![false; na];
    for _it in 0..200 {
        for i in 0..na {
            if done[i] {
                continue;
            }
            // Re-origin at the nearest pole: the offset keeps its relative accuracy.
            let (mut p, mut d) = roots[i];
            let z = poles[p] + d;
            let mut dn = d.norm_sqr();
            for j in 0..np {
                let dj = z - poles[j];
                if j != roots[i].0 && dj.norm_sqr() < dn {
                    (p, d, dn) = (j, dj, dj.norm_sqr());
                }
            }
            let lp = poles[p];
            let (mut s0, mut s1, mut s2) = (c64::new(0.0, 0.0), c64::new(0.0, 0.0), c64::new(0.0, 0.0));
            for j in 0..np {
                let t = recip((poles[j] - lp) - d);
                let at = res[j] * t;
                s0 += at;
                s1 += at * t;
                s2 += t;
            }
            // Aberth's step 1/(p'/p − Σ_k 1/(μ − μ_k)), with p'/p = f'/f −
            // Σ_j 1/(λ_j − μ) − zeros/μ, written over f so that a root hit
            // exactly (f = 0) gives a zero step.
            let f = one + s0;
            let mut g = s2;
            if zeros > 0 {
                g += recip(lp + d) * zeros as f64;
            }
            for (k, &(pk, dk)) in roots.iter().enumerate() {
                if k != i {
                    g += recip((lp - poles[pk]) + (d - dk));
                }
                if paired {
                    g += recip((lp - poles[mirror(pk)]) + (d - dk.conj()));
                }
            }
            let w = f / (s1 - f * g);
            if !(w.re.is_finite() && w.im.is_finite()) {
                return None;
            }
            roots[i] = (p, d - w);
            // Converged: the step is rounding of the root (a few ulp of μ),
            // or, for a root next to its pole, 1e-12 of its offset.
            let (dn, zn) = (dn.sqrt(), (lp + d).norm_sqr().sqrt());
            let tol = 1e-14 * dn + (1e-15 * zn).min(1e-12 * dn);
            done[i] = w.norm_sqr().sqrt() <= tol;
        }
        if done.iter().all(|&d| d) {
            if paired {
                return Some(roots.iter().flat_map(|&(p, d)| [(p, d), (mirror(p), d.conj())]).collect());
            }
            return Some(roots);
        }
    }
    None
}

/// `1/x` as `x̄ / |x|²`: num-complex's division scales against overflow,
/// which the offsets and pole gaps here (1e-30…1e5) never approach.
#[inline]
fn recip(x: faer::c64) -> faer::c64 {
    let d = 1.0 / (x.re * x.re + x.im * x.im);
    faer::c64::new(x.re * d, -x.im * d)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use faer::c64;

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

    /// A = Q T Qᵀ with Q orthogonal (three Householder reflectors) and T
    /// upper quasi-triangular with the given eigenvalues on its diagonal
    /// blocks: the eigenvalues of A are known exactly.
    fn with_spectrum(eigs: &[c64], rng: &mut Lcg, coupling: f64) -> Vec<f64> {
        let n = eigs.len();
        let mut t = vec![0.0; n * n];
        let mut i = 0;
        while i < n {
            let l = eigs[i];
            if l.im != 0.0 {
                // [[σ, ω r], [−ω / r, σ]] has eigenvalues σ ± iω for any r > 0.
                let r = 1.0 + 0.5 * rng.next().abs();
                t[i * n + i] = l.re;
                t[i * n + i + 1] = l.im * r;
                t[(i + 1) * n + i] = -l.im / r;
                t[(i + 1) * n + i + 1] = l.re;
                i += 2;
            } else {
                t[i * n + i] = l.re;
                i += 1;
            }
        }
        for r in 0..n {
            for c in r + 2..n {
                t[r * n + c] = coupling * rng.next();
            }
        }
        let mut a = t;
        for _ in 0..3 {
            let u: Vec<f64> = (0..n).map(|_| rng.next()).collect();
            let uu: f64 = u.iter().map(|x| x * x).sum();
            // A ← P A P with P = I − 2 u uᵀ / uᵀu (symmetric and orthogonal).
            for r in 0..n {
                let s: f64 = (0..n).map(|c| a[r * n + c] * u[c]).sum::<f64>() * 2.0 / uu;
                for c in 0..n {
                    a[r * n + c] -= s * u[c];
                }
            }
            for c in 0..n {
                let s: f64 = (0..n).map(|r| a[r * n + c] * u[r]).sum::<f64>() * 2.0 / uu;
                for r in 0..n {
                    a[r * n + c] -= s * u[r];
                }
            }
        }
        a
    }

    /// Largest distance from an expected eigenvalue to the nearest computed one, and back.
    fn spectrum_distance(got: &[c64], want: &[c64]) -> f64 {
        let near = |x: &c64, set: &[c64]| set.iter().map(|y| (x - y).norm()).fold(f64::INFINITY, f64::min);
        let a = want.iter().map(|w| near(w, got)).fold(0.0, f64::max);
        let b = got.iter().map(|g| near(g, want)).fold(0.0, f64::max);
        a.max(b)
    }

    #[test]
    fn eigenvalues_of_matrices_with_a_known_spectrum() {
        let mut rng = Lcg(7);
        for n in 1..=40 {
            for trial in 0..4 {
                // Lightly damped pairs graded like a girder's ω_n ∝ n², and a few reals.
                let mut eigs = Vec::new();
                let mut k = 1.0;
                while eigs.len() < n {
                    if eigs.len() + 1 < n && trial != 3 {
                        let w = 40.0 * k * k;
                        let sigma = -(0.02 + 0.3 * rng.next().abs()) * w;
                        eigs.push(c64::new(sigma, w));
                        eigs.push(c64::new(sigma, -w));
                    } else {
                        eigs.push(c64::new(-50.0 * k * (1.0 + 0.2 * rng.next()), 0.0));
                    }
                    k += 1.0;
                }
                let scale = eigs.iter().map(|l| l.norm()).fold(0.0, f64::max);
                let mut a = with_spectrum(&eigs, &mut rng, 0.05 * scale);
                let got = real_eigenvalues(&mut a, n).expect("converges");
                let d = spectrum_distance(&got, &eigs);
                assert!(d <= 1e-12 * scale, "n = {n}, trial {trial}: {d:e} of {scale:e}");
                for w in got.windows(2) {
                    if w[0].im > 0.0 {
                        assert_eq!(w[1], w[0].conj(), "pairs adjacent, + first");
                    }
                }
            }
        }
    }

    #[test]
    fn eigenvalues_agree_with_faer_on_random_matrices() {
        let mut rng = Lcg(11);
        for n in [2, 3, 5, 8, 13, 21, 28, 34, 40, 64] {
            let a: Vec<f64> = (0..n * n).map(|_| rng.next()).collect();
            let mut got = real_eigenvalues(&mut a.clone(), n).expect("converges");
            let mut want = faer::Mat::<f64>::from_fn(n, n, |i, j| a[i * n + j]).eigenvalues().unwrap();
            clear_avx_state();
            assert_eq!(got.len(), want.len());
            let key = |x: &c64, y: &c64| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im));
            got.sort_by(key);
            want.sort_by(key);
            let d = spectrum_distance(&got, &want);
            assert!(d <= 1e-12 * n as f64, "n = {n}: {d:e}");
        }
    }

    #[test]
    fn eigenvalues_of_degenerate_matrices() {
        // Zero, identity (every subdiagonal already zero), a Jordan-like block and a rotation.
        assert_eq!(real_eigenvalues(&mut [0.0; 9], 3).unwrap(), vec![c64::new(0.0, 0.0); 3]);
        let mut id = vec![0.0; 16];
        (0..4).for_each(|i| id[i * 4 + i] = 2.5);
        assert_eq!(real_eigenvalues(&mut id, 4).unwrap(), vec![c64::new(2.5, 0.0); 4]);
        let got = real_eigenvalues(&mut [0.0, 1.0, -1.0, 0.0], 2).unwrap();
        assert_eq!(got, vec![c64::new(0.0, 1.0), c64::new(0.0, -1.0)]);
        // The cyclic shift: eigenvalues the 5th roots of unity (a classic where unshifted QR stalls).
        let n = 5;
        let mut p = vec![0.0; n * n];
        (0..n).for_each(|i| p[((i + 1) % n) * n + i] = 1.0);
        let got = real_eigenvalues(&mut p, n).unwrap();
        let want: Vec<c64> =
            (0..n).map(|k| c64::from_polar(1.0, 2.0 * std::f64::consts::PI * k as f64 / n as f64)).collect();
        assert!(spectrum_distance(&got, &want) <= 1e-14);
        assert!(real_eigenvalues(&mut [f64::NAN, 0.0, 0.0, 1.0], 2).is_none());
    }

    type Blocks = (Vec<f64>, Vec<c64>, Vec<Vec<c64>>, Vec<Vec<c64>>);

    /// A block-diagonal real matrix of 2 × 2 rotations-with-decay and 1 × 1
    /// blocks, whose eigenvectors are known: λ = σ + iω has r = (1, i) and
    /// l = (1, −i)/2 on its block. Returns (A row-major, poles, right, left).
    fn blocks(spec: &[(f64, f64)]) -> Blocks {
        let n: usize = spec.iter().map(|s| if s.1 == 0.0 { 1 } else { 2 }).sum();
        let mut a = vec![0.0; n * n];
        let (mut poles, mut right, mut left) = (Vec::new(), Vec::new(), Vec::new());
        let mut i = 0;
        for &(s, w) in spec {
            if w == 0.0 {
                a[i * n + i] = s;
                let mut e = vec![c64::new(0.0, 0.0); n];
                e[i] = c64::new(1.0, 0.0);
                poles.push(c64::new(s, 0.0));
                right.push(e.clone());
                left.push(e);
                i += 1;
            } else {
                a[i * n + i] = s;
                a[i * n + i + 1] = w;
                a[(i + 1) * n + i] = -w;
                a[(i + 1) * n + i + 1] = s;
                for sg in [1.0, -1.0] {
                    let mut r = vec![c64::new(0.0, 0.0); n];
                    let mut l = vec![c64::new(0.0, 0.0); n];
                    r[i] = c64::new(1.0, 0.0);
                    r[i + 1] = c64::new(0.0, sg);
                    l[i] = c64::new(0.5, 0.0);
                    l[i + 1] = c64::new(0.0, -0.5 * sg);
                    poles.push(c64::new(s, sg * w));
                    right.push(r);
                    left.push(l);
                }
                i += 2;
            }
        }
        (a, poles, right, left)
    }

    /// The secular residues `(wᵀ r_j)(l_jᵀ e)` of the update `e wᵀ`.
    fn residues(right: &[Vec<c64>], left: &[Vec<c64>], e: &[f64], w: &[f64]) -> Vec<c64> {
        let dot = |v: &[c64], x: &[f64]| v.iter().zip(x).map(|(a, b)| a * b).sum::<c64>();
        right.iter().zip(left).map(|(r, l)| dot(r, w) * dot(l, e)).collect()
    }

    /// Roots of the rank-one update `A + e wᵀ` against the Francis QR of the
    /// updated matrix itself (an independent computation).
    fn check_update(spec: &[(f64, f64)], e: &[f64], w: &[f64], zeros: usize, tol: f64) {
        let (a, poles, right, left) = blocks(spec);
        let n = e.len();
        let res = residues(&right, &left, e, w);
        let roots = secular_roots(&poles, &res, zeros).expect("converges");
        let mut upd: Vec<f64> = (0..n * n).map(|x| a[x] + e[x / n] * w[x % n]).collect();
        let mut qr = real_eigenvalues(&mut upd, n).unwrap();
        let scale = poles.iter().fold(0.0f64, |m, p| m.max(p.norm()));
        // The QR's zero eigenvalues are rounding errors of the scale, and
        // a double one (a Jordan block) the square root of a rounding error.
        qr.sort_by(|x, y| x.norm().total_cmp(&y.norm()));
        let ztol = if zeros > 1 { 1e-7 } else { 1e-12 };
        for z in &qr[..zeros] {
            assert!(z.norm() <= ztol * scale, "{z} should be zero");
        }
        // Without real eigenvalues, the iteration over conjugate pairs alone converges.
        if zeros % 2 == 0 && poles.iter().all(|p| p.im != 0.0) && qr.iter().all(|q| q.im.abs() > 1e-9 * scale) {
            assert!(aberth(&poles, &res, zeros, &secular_starts(&poles, &res).unwrap(), true).is_some());
        }
        let mut got: Vec<c64> = roots.iter().map(|&(p, d)| poles[p] + d).collect();
        assert_eq!(got.len(), n - zeros);
        for q in &qr[zeros..] {
            let (k, dist) =
                got.iter().enumerate().map(|(k, g)| (k, (g - q).norm())).fold((0, f64::INFINITY), |b, x| {
                    if x.1 < b.1 {
                        x
                    } else {
                        b
                    }
                });
            assert!(dist <= tol * scale, "QR {q}: nearest root off by {dist:.1e}");
            got.swap_remove(k);
        }
    }

    #[test]
    fn secular_roots_match_the_updated_matrix() {
        let mut rng = Lcg(11);
        // Lightly damped pairs like a bridge's and a vehicle's, and real ones.
        // With real poles every root is iterated; without, half of them (the
        // conjugate pairs').
        let mixed = [(-0.3, 38.0), (-1.1, 95.0), (-2.0, 160.0), (-0.05, 11.0), (-7.0, 0.0), (-0.8, 250.0), (-3.0, 0.0)];
        let pairs = [(-0.3, 38.0), (-1.1, 95.0), (-2.0, 160.0), (-0.05, 11.0), (-0.8, 250.0), (-4.0, 61.0)];
        for spec in [&mixed[..], &pairs[..]] {
            let n = 12;
            for _ in 0..20 {
                let e: Vec<f64> = (0..n).map(|_| rng.next()).collect();
                let w: Vec<f64> = (0..n).map(|_| 50.0 * rng.next()).collect();
                check_update(spec, &e, &w, 0, 1e-12);
            }
        }
    }

    #[test]
    fn secular_roots_divide_out_the_zeros_an_update_creates() {
        // w scaled so that wᵀ A⁻¹ e = −1: A + e wᵀ is singular.
        let mixed = [(-0.3, 38.0), (-1.1, 95.0), (-0.05, 11.0), (-7.0, 0.0), (-0.8, 250.0)];
        let pairs = [(-0.3, 38.0), (-1.1, 95.0), (-0.05, 11.0), (-0.8, 250.0)];
        let mut rng = Lcg(5);
        for (spec, zeros) in [(&mixed[..], 1), (&pairs[..], 2), (&pairs[..], 1)] {
            singular_update(spec, zeros, &mut rng);
        }
    }

    /// Updates of `spec` scaled to create `zeros` zero eigenvalues: one by
    /// wᵀ A⁻¹ e = −1; two (a rigid mode's double root) when also wᵀ A⁻² e = 0.
    fn singular_update(spec: &[(f64, f64)], zeros: usize, rng: &mut Lcg) {
        let (a, ..) = blocks(spec);
        let n = a.len().isqrt();
        // A⁻¹ y by Gaussian elimination on a copy (A is block diagonal, well conditioned).
        let solve = |y: &[f64]| {
            let mut m = a.clone();
            let mut x = y.to_vec();
            for k in 0..n {
                let p = (k..n).max_by(|&i, &j| m[i * n + k].abs().total_cmp(&m[j * n + k].abs())).unwrap();
                for j in 0..n {
                    m.swap(k * n + j, p * n + j);
                }
                x.swap(k, p);
                for i in k + 1..n {
                    let f = m[i * n + k] / m[k * n + k];
                    for j in k..n {
                        m[i * n + j] -= f * m[k * n + j];
                    }
                    x[i] -= f * x[k];
                }
            }
            for i in (0..n).rev() {
                let s: f64 = (i + 1..n).map(|j| m[i * n + j] * x[j]).sum();
                x[i] = (x[i] - s) / m[i * n + i];
            }
            x
        };
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        for _ in 0..10 {
            let e: Vec<f64> = (0..n).map(|_| rng.next()).collect();
            let mut w: Vec<f64> = (0..n).map(|_| 50.0 * rng.next()).collect();
            let x1 = solve(&e);
            if zeros == 2 {
                let x2 = solve(&x1);
                let c = dot(&w, &x2) / dot(&x2, &x2);
                w.iter_mut().zip(&x2).for_each(|(v, x)| *v -= c * x);
            }
            let g = dot(&w, &x1);
            w.iter_mut().for_each(|v| *v *= -1.0 / g);
            check_update(spec, &e, &w, zeros, 1e-11);
        }
    }

    #[test]
    fn secular_roots_keep_relative_accuracy_next_to_a_pole() {
        // A mode the update barely touches (e_i = 1e-9 on its block): its root
        // moves by ~1e-18 of the pole, and the offset must carry that to
        // relative accuracy. First order: δ ≈ a_p / (1 + Σ_{j≠p} a_j/(λ_j − λ_p)),
        // exact to O(a_p²).
        let spec = [(-0.3, 38.0), (-1.1, 95.0), (-7.0, 0.0)];
        let (_, poles, right, left) = blocks(&spec);
        let e = [1e-9, 0.0, 0.4, -0.7, 0.3];
        let w = [2e-9, 0.0, 30.0, 12.0, -5.0];
        let res = residues(&right, &left, &e, &w);
        let roots = secular_roots(&poles, &res, 0).unwrap();
        for p in 0..2 {
            let s: c64 = (0..poles.len()).filter(|&j| j != p).map(|j| res[j] / (poles[j] - poles[p])).sum();
            let first = res[p] / (c64::new(1.0, 0.0) + s);
            let (_, d) = roots.iter().find(|r| r.0 == p).copied().expect("root kept at its pole");
            assert!(first.norm() > 1e-20 && first.norm() < 1e-15, "{first}");
            assert!((d - first).norm() <= 1e-9 * first.norm(), "δ {d} vs first order {first}");
        }
    }
}
