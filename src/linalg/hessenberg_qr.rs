//! Eigenvalues of a small dense real matrix: Householder reduction to upper
//! Hessenberg form, then the implicit Francis double-shift QR iteration,
//! eigenvalues only.
//!
//! Written out for the quadratic-problem path of `solver/lti.rs`: faer's
//! general eigensolver spends ~3× the arithmetic in set-up at n ≤ 80, and
//! forms Schur vectors this path does not need, so that each QR step here
//! touches the active window alone: 860 k → 543 k instructions per 28 × 28
//! system. faer's `eigenvalues` stays as the fallback when this does not
//! converge. Compiled with AVX2 where the CPU has it, its bulge chase's
//! row update the kernel [`crate::simd::reflect3`]: 605 k → 482 k
//! instructions per 28 × 28 system of the sampled T-beam, the same bits
//! (docs/dev/perf-log.md, "Fresh single-girder scenarios").

use faer::c64;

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
pub fn real_eigenvalues(a: &mut [f64], n: usize) -> Option<Vec<c64>> {
    if a.iter().any(|x| !x.is_finite()) {
        return None;
    }
    // The whole reduction and iteration compiled with AVX2 where the CPU
    // has it (as `crate::simd`'s kernels: one dispatch per call, not one per
    // reflector). The same operations in the same order either way: no
    // fused multiply-add is formed, so the eigenvalues are the same bits.
    #[cfg(target_arch = "x86_64")]
    if let Some(s) = crate::simd::avx2() {
        return s.vectorize(Eigenvalues { a, n });
    }
    eigenvalues(a, n)
}

/// [`real_eigenvalues`]' call, run by `V3::vectorize` (a struct, not a
/// closure, so that its body is compiled with the features: see `crate::simd`).
#[cfg(target_arch = "x86_64")]
struct Eigenvalues<'a> {
    a: &'a mut [f64],
    n: usize,
}

#[cfg(target_arch = "x86_64")]
impl pulp::NullaryFnOnce for Eigenvalues<'_> {
    type Output = Option<Vec<c64>>;
    #[inline(always)]
    fn call(self) -> Self::Output {
        eigenvalues(self.a, self.n)
    }
}

#[inline(always)]
fn eigenvalues(a: &mut [f64], n: usize) -> Option<Vec<c64>> {
    hessenberg_in_place(a, n);
    let mut out = vec![c64::new(0.0, 0.0); n];
    hessenberg_qr(a, n, &mut out).then_some(out)
}

/// Reduces `a` (row-major n × n) to upper Hessenberg form in place by
/// Householder similarity transformations (the reflectors are not kept).
#[inline(always)]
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
#[inline(always)]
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
#[inline(always)]
fn hessenberg_qr(h: &mut [f64], n: usize, out: &mut [c64]) -> bool {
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
            out[i] = c64::new(h[at(i, i)], 0.0);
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
                crate::simd::reflect3(&mut r0[c0..=i], &mut r1[c0..=i], &mut r2[c0..=i], tau, v1, v2);
                if k > l {
                    h[at(k, k - 1)] = alpha;
                    h[at(k + 1, k - 1)] = 0.0;
                    h[at(k + 2, k - 1)] = 0.0;
                }
                // Rows l..=min(k+3, i), columns k..k+3: one row slice each
                // (a half-open range and chunks: the `..=` loop and the
                // per-row slice pattern cost more than the arithmetic).
                let rows = (k + 3).min(i) + 1 - l;
                for row in h[l * n..].chunks_exact_mut(n).take(rows) {
                    let (a, b, c) = (row[k], row[k + 1], row[k + 2]);
                    let f = tau * (a + v1 * b + v2 * c);
                    row[k] = a - f;
                    row[k + 1] = b - f * v1;
                    row[k + 2] = c - f * v2;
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
            let (rk, ri) = h[k * n..(i + 1) * n].split_at_mut(n);
            for (a, b) in rk[k - 1..i + 1].iter_mut().zip(&mut ri[k - 1..i + 1]) {
                let f = tau * (*a + v1 * *b);
                *a -= f;
                *b -= f * v1;
            }
            h[at(k, k - 1)] = alpha;
            h[at(i, k - 1)] = 0.0;
            for row in h[l * n..(i + 1) * n].chunks_exact_mut(n) {
                let f = tau * (row[k] + v1 * row[i]);
                row[k] -= f;
                row[i] -= f * v1;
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
#[inline(always)]
fn eig2(a: f64, b: f64, c: f64, d: f64) -> (c64, c64) {
    let p = 0.5 * (a - d);
    let disc = p * p + b * c;
    if disc >= 0.0 {
        let z = p + disc.sqrt().copysign(p);
        let (l1, l2) = if z == 0.0 { (d, d) } else { (d + z, d - (b / z) * c) };
        (c64::new(l1, 0.0), c64::new(l2, 0.0))
    } else {
        let (re, im) = (d + p, (-disc).sqrt());
        (c64::new(re, im), c64::new(re, -im))
    }
}

#[cfg(test)]
mod tests {
    use super::super::clear_avx_state;
    use super::super::tests::Lcg;
    use super::*;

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
}
