//! The roots of the secular equation `1 + Σ_j a_j / (λ_j − μ) = 0`: the
//! eigenvalues of a rank-one update of a diagonalised matrix, by the
//! Aberth–Ehrlich iteration, each root kept as an offset from its nearest
//! pole.
//!
//! faer has no rank-one or secular solver. It serves `ModalSystem::derived`
//! (`solver/lti.rs`): a configuration with one tire lifted is Stage III's
//! system plus a rank-one term, so two of a fresh scenario's three
//! eigensolves (a QR and 14 complex LUs each) become this iteration:
//! `run_scenario` 5.70 M → 4.31 M instructions. Compiled with AVX2 where
//! the CPU has it: 116 k → 87 k instructions per update of the sampled
//! T-beam's Stage III, the same bits (docs/dev/perf-log.md, "Fresh
//! single-girder scenarios"). On the space model (174
//! first-order unknowns, where the alternative is faer's full
//! eigendecomposition) five of a fresh scenario's six: 1,242 M → 585 M
//! instructions per scenario (docs/dev/perf-log.md).

use super::modulus;
use faer::c64;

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
pub fn secular_roots(poles: &[c64], res: &[c64], zeros: usize) -> Option<Vec<(usize, c64)>> {
    // Compiled with AVX2 where the CPU has it (see `real_eigenvalues`): the
    // same operations, so the same roots to the bit.
    #[cfg(target_arch = "x86_64")]
    if let Some(s) = crate::simd::avx2() {
        return s.vectorize(Roots { poles, res, zeros });
    }
    roots(poles, res, zeros)
}

/// [`secular_roots`]' call, run by `V3::vectorize`.
#[cfg(target_arch = "x86_64")]
struct Roots<'a> {
    poles: &'a [c64],
    res: &'a [c64],
    zeros: usize,
}

#[cfg(target_arch = "x86_64")]
impl pulp::NullaryFnOnce for Roots<'_> {
    type Output = Option<Vec<(usize, c64)>>;
    #[inline(always)]
    fn call(self) -> Self::Output {
        roots(self.poles, self.res, self.zeros)
    }
}

#[inline(always)]
fn roots(poles: &[c64], res: &[c64], zeros: usize) -> Option<Vec<(usize, c64)>> {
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
#[inline(always)]
fn secular_starts(poles: &[c64], res: &[c64]) -> Option<Vec<(usize, c64)>> {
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
        let cap = 0.4 * gap.min(modulus(poles[p]).max(f64::MIN_POSITIVE));
        if modulus(d).is_nan() || modulus(d) > cap {
            d = if modulus(d).is_finite() && modulus(d) > 0.0 { d * (cap / modulus(d)) } else { c64::new(0.0, cap) };
        }
        // A real start stays real under a real iteration: let it leave the axis.
        if poles[p].im == 0.0 && d.im == 0.0 {
            d.im = 1e-3 * modulus(d).max(1e-6 * cap);
        }
        start.push((p, d));
    }
    Some(start)
}

/// The Aberth–Ehrlich iteration of [`secular_roots`] from `start` (one per
/// pole), over conjugate pairs when `paired`.
#[inline(always)]
fn aberth(poles: &[c64], res: &[c64], zeros: usize, start: &[(usize, c64)], paired: bool) -> Option<Vec<(usize, c64)>> {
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
fn recip(x: c64) -> c64 {
    let d = 1.0 / (x.re * x.re + x.im * x.im);
    c64::new(x.re * d, -x.im * d)
}

#[cfg(test)]
mod tests {
    use super::super::real_eigenvalues;
    use super::super::tests::Lcg;
    use super::*;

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
