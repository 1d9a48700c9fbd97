//! Vector kernels of the closed-form evaluation: the weighted sums, complex
//! products and exponentials that a scenario runs some thousands of times.
//!
//! Each kernel has a portable form and an AVX2 form that performs the same
//! IEEE-754 operations on the same operands in the same order: no fused
//! multiply-add, the same partial sums, the same rounding. The AVX2 form
//! only carries more terms per instruction, so a result is bit for bit the
//! same whichever form runs (the tests below check it on random data,
//! including lengths that leave remainders). The binary stays baseline
//! x86-64: the AVX2 forms are chosen at run time, once per process, and
//! `BUMPSWEEP_PORTABLE=1` keeps the portable ones (to measure the gain in
//! one build, or to rule the kernels out of a question).
//!
//! Why by hand: the compiler does not vectorise complex products in
//! interleaved (re, im) storage, and a baseline build may not use AVX2.

use faer::c64;
use std::sync::OnceLock;

/// Whether the AVX2 forms run (detected once).
#[inline]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub(crate) fn use_avx2() -> bool {
    static USE: OnceLock<bool> = OnceLock::new();
    *USE.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            std::arch::is_x86_feature_detected!("avx2") && std::env::var_os("BUMPSWEEP_PORTABLE").is_none()
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    })
}

/// `Re Σ w_j z_j` in four partial sums (term j into sum j mod 4, the
/// remainder into the first), added as `(s0 + s1) + (s2 + s3)`.
#[inline]
pub fn dot_re4(w: &[c64], z: &[c64]) -> f64 {
    let z = &z[..w.len()];
    #[cfg(target_arch = "x86_64")]
    if use_avx2() {
        // SAFETY: AVX2 is present (checked once by `use_avx2`).
        return unsafe { avx2::dot_re4(w, z) };
    }
    portable::dot_re4(w, z)
}

/// [`dot_re4`] of `wa` and of `wb` against one `z`, in one pass over `z`
/// (each sum as `dot_re4` forms it, so both are the same to the bit).
#[inline]
pub fn dot_re4_2(wa: &[c64], wb: &[c64], z: &[c64]) -> (f64, f64) {
    let (z, wb) = (&z[..wa.len()], &wb[..wa.len()]);
    #[cfg(target_arch = "x86_64")]
    if use_avx2() {
        // SAFETY: as in `dot_re4`.
        return unsafe { avx2::dot_re4_2(wa, wb, z) };
    }
    (portable::dot_re4(wa, z), portable::dot_re4(wb, z))
}

/// [`dot_re_seq`] from `sa` over `wa` and from `sb` over `wb`, against one `z`, in one pass.
#[inline]
pub fn dot_re_seq2(sa: f64, sb: f64, wa: &[c64], wb: &[c64], z: &[c64]) -> (f64, f64) {
    let (z, wb) = (&z[..wa.len()], &wb[..wa.len()]);
    #[cfg(target_arch = "x86_64")]
    if use_avx2() {
        // SAFETY: as in `dot_re4`.
        return unsafe { avx2::dot_re_seq2(sa, sb, wa, wb, z) };
    }
    (portable::dot_re_seq(sa, wa, z), portable::dot_re_seq(sb, wb, z))
}

/// `s0 + Re w_0 z_0 + Re w_1 z_1 + …`, one running sum in order (the
/// single girder's sums, kept so that its results stay bit for bit).
#[inline]
pub fn dot_re_seq(s0: f64, w: &[c64], z: &[c64]) -> f64 {
    let z = &z[..w.len()];
    #[cfg(target_arch = "x86_64")]
    if use_avx2() {
        // SAFETY: as in `dot_re4`.
        return unsafe { avx2::dot_re_seq(s0, w, z) };
    }
    portable::dot_re_seq(s0, w, z)
}

/// `Σ a_i x_i` (complex by real) in four partial sums per part, as [`dot_re4`].
#[inline]
pub fn dot_cr4(a: &[c64], x: &[f64]) -> c64 {
    let x = &x[..a.len()];
    #[cfg(target_arch = "x86_64")]
    if use_avx2() {
        // SAFETY: as in `dot_re4`.
        return unsafe { avx2::dot_cr4(a, x) };
    }
    portable::dot_cr4(a, x)
}

/// `out_j = a_j b_j` (complex), for `j < out.len()`.
#[inline]
pub fn cmul(out: &mut [c64], a: &[c64], b: &[c64]) {
    let n = out.len();
    let (a, b) = (&a[..n], &b[..n]);
    #[cfg(target_arch = "x86_64")]
    if use_avx2() {
        // SAFETY: as in `dot_re4`.
        return unsafe { avx2::cmul(out, a, b) };
    }
    portable::cmul(out, a, b)
}

/// `x_j -= t y_j` (complex), for `j < x.len()`: the row operation of a
/// complex LU ([`crate::linalg::clu_in_place`]). Each element gets the
/// same product and subtraction as the plain loop, so the factor is the
/// same to the bit.
#[inline]
pub fn csub_scaled(x: &mut [c64], t: c64, y: &[c64]) {
    let y = &y[..x.len()];
    #[cfg(target_arch = "x86_64")]
    if use_avx2() {
        // SAFETY: as in `dot_re4`.
        return unsafe { avx2::csub_scaled(x, t, y) };
    }
    portable::csub_scaled(x, t, y)
}

/// `x_j += y_j t` (complex), for `j < x.len()`: a sum of scaled vectors
/// built one vector at a time, each element's terms in the caller's order.
#[inline]
pub fn cadd_scaled(x: &mut [c64], y: &[c64], t: c64) {
    let y = &y[..x.len()];
    #[cfg(target_arch = "x86_64")]
    if use_avx2() {
        // SAFETY: as in `dot_re4`.
        return unsafe { avx2::cadd_scaled(x, y, t) };
    }
    portable::cadd_scaled(x, y, t)
}

/// A segment's weights of one output: `w = p c`, `w1 = w λ`, `w2 = w1 λ`
/// and `wa = |w|` (as `sqrt(re² + im²)`), all of length `w.len()`.
#[inline]
pub fn weights(p: &[c64], c: &[c64], lam: &[c64], w: &mut [c64], w1: &mut [c64], w2: &mut [c64], wa: &mut [f64]) {
    let n = w.len();
    let (p, c, lam, w1, w2, wa) = (&p[..n], &c[..n], &lam[..n], &mut w1[..n], &mut w2[..n], &mut wa[..n]);
    #[cfg(target_arch = "x86_64")]
    if use_avx2() {
        // SAFETY: as in `dot_re4`.
        return unsafe { avx2::weights(p, c, lam, w, w1, w2, wa) };
    }
    portable::weights(p, c, lam, w, w1, w2, wa)
}

/// `y_i += Re(v_i c)`, i.e. `v.re c.re − v.im c.im`, for `i < y.len()`.
#[inline]
pub fn axpy_re(y: &mut [f64], v: &[c64], c: c64) {
    let v = &v[..y.len()];
    #[cfg(target_arch = "x86_64")]
    if use_avx2() {
        // SAFETY: as in `dot_re4`.
        return unsafe { avx2::axpy_re(y, v, c) };
    }
    portable::axpy_re(y, v, c)
}

/// `u_i += p_i a`, `v_i += p_i b` for `i < u.len()`.
#[inline]
pub fn axpy2(u: &mut [f64], v: &mut [f64], p: &[f64], a: f64, b: f64) {
    let n = u.len();
    let (v, p) = (&mut v[..n], &p[..n]);
    #[cfg(target_arch = "x86_64")]
    if use_avx2() {
        // SAFETY: as in `dot_re4`.
        return unsafe { avx2::axpy2(u, v, p, a, b) };
    }
    portable::axpy2(u, v, p, a, b)
}

/// `a_c = Σ_i pt[i][c] u_i` and `b_c = Σ_i pt[i][c] v_i` for every column c
/// of `pt` (row-major `u.len()` × `a.len()`), each a running sum over i in
/// order: the rows of a matrix times two vectors, from its transpose, so
/// that the columns' independent sums share instructions.
#[inline]
pub fn gemv2_t(pt: &[f64], u: &[f64], v: &[f64], a: &mut [f64], b: &mut [f64]) {
    let (n, m) = (u.len(), a.len());
    let (pt, v, b) = (&pt[..n * m], &v[..n], &mut b[..m]);
    #[cfg(target_arch = "x86_64")]
    if use_avx2() {
        // SAFETY: as in `dot_re4`.
        return unsafe { avx2::gemv2_t(pt, u, v, a, b) };
    }
    portable::gemv2_t(pt, u, v, a, b)
}

/// `min 2 fast_k / (slow_h − slow_k)` over the `k < h` with `slow_h > slow_k`
/// (`h = fast.len()`, `slow` of length h + 1), or +∞ if there is none:
/// the width below which a [`crate::solver::lti::Slack`] needs no search.
/// A minimum of the same quotients in any order is the same number, so
/// the AVX2 form takes four at a time.
#[inline]
pub fn min_ratio(fast: &[f64], slow: &[f64]) -> f64 {
    let slow = &slow[..fast.len() + 1];
    #[cfg(target_arch = "x86_64")]
    if use_avx2() {
        // SAFETY: as in `dot_re4`.
        return unsafe { avx2::min_ratio(fast, slow) };
    }
    portable::min_ratio(fast, slow)
}

/// The reference forms: plain loops whose every operation the AVX2 forms repeat.
mod portable {
    use faer::c64;

    pub fn dot_re4(w: &[c64], z: &[c64]) -> f64 {
        let mut acc = [0.0f64; 4];
        let (wc, zc) = (w.chunks_exact(4), z.chunks_exact(4));
        let (wr, zr) = (wc.remainder(), zc.remainder());
        for (wq, zq) in wc.zip(zc) {
            for i in 0..4 {
                acc[i] += wq[i].re * zq[i].re - wq[i].im * zq[i].im;
            }
        }
        for (a, b) in wr.iter().zip(zr) {
            acc[0] += a.re * b.re - a.im * b.im;
        }
        (acc[0] + acc[1]) + (acc[2] + acc[3])
    }

    pub fn dot_re_seq(s0: f64, w: &[c64], z: &[c64]) -> f64 {
        let mut s = s0;
        for (a, b) in w.iter().zip(z) {
            s += a.re * b.re - a.im * b.im;
        }
        s
    }

    pub fn dot_cr4(a: &[c64], x: &[f64]) -> c64 {
        let mut re = [0.0f64; 4];
        let mut im = [0.0f64; 4];
        let (ac, xc) = (a.chunks_exact(4), x.chunks_exact(4));
        let (ar, xr) = (ac.remainder(), xc.remainder());
        for (aq, xq) in ac.zip(xc) {
            for i in 0..4 {
                re[i] += aq[i].re * xq[i];
                im[i] += aq[i].im * xq[i];
            }
        }
        for (a, x) in ar.iter().zip(xr) {
            re[0] += a.re * x;
            im[0] += a.im * x;
        }
        c64::new((re[0] + re[1]) + (re[2] + re[3]), (im[0] + im[1]) + (im[2] + im[3]))
    }

    pub fn min_ratio(fast: &[f64], slow: &[f64]) -> f64 {
        let h = fast.len();
        (0..h).filter(|&k| slow[h] > slow[k]).map(|k| 2.0 * fast[k] / (slow[h] - slow[k])).fold(f64::INFINITY, f64::min)
    }

    pub fn cmul(out: &mut [c64], a: &[c64], b: &[c64]) {
        for ((o, a), b) in out.iter_mut().zip(a).zip(b) {
            *o = a * b;
        }
    }

    pub fn csub_scaled(x: &mut [c64], t: c64, y: &[c64]) {
        for (x, y) in x.iter_mut().zip(y) {
            *x -= t * y;
        }
    }

    pub fn cadd_scaled(x: &mut [c64], y: &[c64], t: c64) {
        for (x, y) in x.iter_mut().zip(y) {
            *x += y * t;
        }
    }

    pub fn weights(p: &[c64], c: &[c64], lam: &[c64], w: &mut [c64], w1: &mut [c64], w2: &mut [c64], wa: &mut [f64]) {
        for j in 0..w.len() {
            w[j] = p[j] * c[j];
            w1[j] = w[j] * lam[j];
            w2[j] = w1[j] * lam[j];
            // sqrt(re² + im²) is within an ulp of `norm` (hypot, which
            // guards an overflow these weights never reach) at a fifth of its cost.
            wa[j] = (w[j].re * w[j].re + w[j].im * w[j].im).sqrt();
        }
    }

    pub fn axpy_re(y: &mut [f64], v: &[c64], c: c64) {
        for (yi, vi) in y.iter_mut().zip(v) {
            *yi += vi.re * c.re - vi.im * c.im;
        }
    }

    pub fn axpy2(u: &mut [f64], v: &mut [f64], p: &[f64], a: f64, b: f64) {
        for ((ui, vi), pi) in u.iter_mut().zip(v.iter_mut()).zip(p) {
            *ui += pi * a;
            *vi += pi * b;
        }
    }

    pub fn gemv2_t(pt: &[f64], u: &[f64], v: &[f64], a: &mut [f64], b: &mut [f64]) {
        let m = a.len();
        a.fill(0.0);
        b.fill(0.0);
        for (i, row) in pt.chunks_exact(m).enumerate() {
            for ((ac, bc), p) in a.iter_mut().zip(b.iter_mut()).zip(row) {
                *ac += p * u[i];
                *bc += p * v[i];
            }
        }
    }
}

/// The AVX2 forms. A 256-bit register holds two complex numbers as
/// `[re0, im0, re1, im1]`; the shuffles only move values, so each lane's
/// arithmetic is the portable form's.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use faer::c64;
    use std::arch::x86_64::*;

    /// Loads two complex numbers from `p[j..j + 2]`.
    #[inline(always)]
    unsafe fn ld(p: &[c64], j: usize) -> __m256d {
        debug_assert!(j + 2 <= p.len());
        _mm256_loadu_pd(p.as_ptr().add(j) as *const f64)
    }

    /// Lane-wise complex product of two pairs, as `num_complex`'s
    /// `(ar br − ai bi, ar bi + ai br)`.
    #[inline(always)]
    unsafe fn mul2(a: __m256d, b: __m256d) -> __m256d {
        let ar = _mm256_movedup_pd(a);
        let ai = _mm256_permute_pd::<0b1111>(a);
        let bs = _mm256_permute_pd::<0b0101>(b);
        _mm256_addsub_pd(_mm256_mul_pd(ar, b), _mm256_mul_pd(ai, bs))
    }

    /// `Re w_k z_k` for the four terms from `j`, with `z0`, `z2` the loads
    /// of `z` at j and j + 2; the lanes hold terms j, j + 2, j + 1, j + 3
    /// (the unpacks' order).
    #[inline(always)]
    unsafe fn re4(w: &[c64], j: usize, z0: __m256d, z2: __m256d) -> __m256d {
        let p01 = _mm256_mul_pd(ld(w, j), z0);
        let p23 = _mm256_mul_pd(ld(w, j + 2), z2);
        _mm256_sub_pd(_mm256_unpacklo_pd(p01, p23), _mm256_unpackhi_pd(p01, p23))
    }

    /// [`re4`]'s four terms added to `s` one by one, in term order.
    #[inline(always)]
    unsafe fn add_in_order(s: &mut f64, t: __m256d) {
        let (lo, hi) = (_mm256_castpd256_pd128(t), _mm256_extractf128_pd::<1>(t));
        *s += _mm_cvtsd_f64(lo);
        *s += _mm_cvtsd_f64(hi);
        *s += _mm_cvtsd_f64(_mm_unpackhi_pd(lo, lo));
        *s += _mm_cvtsd_f64(_mm_unpackhi_pd(hi, hi));
    }

    /// The end of a [`dot_re4`]: the four partial sums in `acc`, the terms
    /// from `q` on into the first, then `(s0 + s1) + (s2 + s3)`.
    #[inline(always)]
    unsafe fn finish4(acc: __m256d, w: &[c64], z: &[c64], q: usize) -> f64 {
        let mut l = [0.0f64; 4];
        _mm256_storeu_pd(l.as_mut_ptr(), acc);
        let mut s = [l[0], l[2], l[1], l[3]];
        for k in q..w.len() {
            s[0] += w[k].re * z[k].re - w[k].im * z[k].im;
        }
        (s[0] + s[1]) + (s[2] + s[3])
    }

    /// One running sum from `s`, the terms from `q` on.
    #[inline(always)]
    fn tail_seq(mut s: f64, w: &[c64], z: &[c64], q: usize) -> f64 {
        for k in q..w.len() {
            s += w[k].re * z[k].re - w[k].im * z[k].im;
        }
        s
    }

    /// # Safety
    /// The CPU must support AVX2; `z.len() == w.len()`.
    #[target_feature(enable = "avx2")]
    pub unsafe fn dot_re4(w: &[c64], z: &[c64]) -> f64 {
        let q = w.len() / 4 * 4;
        let mut acc = _mm256_setzero_pd();
        for j in (0..q).step_by(4) {
            acc = _mm256_add_pd(acc, re4(w, j, ld(z, j), ld(z, j + 2)));
        }
        finish4(acc, w, z, q)
    }

    /// # Safety
    /// The CPU must support AVX2; all three of one length.
    #[target_feature(enable = "avx2")]
    pub unsafe fn dot_re4_2(wa: &[c64], wb: &[c64], z: &[c64]) -> (f64, f64) {
        let q = wa.len() / 4 * 4;
        let (mut aa, mut ab) = (_mm256_setzero_pd(), _mm256_setzero_pd());
        for j in (0..q).step_by(4) {
            let (z0, z2) = (ld(z, j), ld(z, j + 2));
            aa = _mm256_add_pd(aa, re4(wa, j, z0, z2));
            ab = _mm256_add_pd(ab, re4(wb, j, z0, z2));
        }
        (finish4(aa, wa, z, q), finish4(ab, wb, z, q))
    }

    /// # Safety
    /// The CPU must support AVX2; all three of one length.
    #[target_feature(enable = "avx2")]
    pub unsafe fn dot_re_seq2(sa: f64, sb: f64, wa: &[c64], wb: &[c64], z: &[c64]) -> (f64, f64) {
        let q = wa.len() / 4 * 4;
        let (mut sa, mut sb) = (sa, sb);
        for j in (0..q).step_by(4) {
            let (z0, z2) = (ld(z, j), ld(z, j + 2));
            add_in_order(&mut sa, re4(wa, j, z0, z2));
            add_in_order(&mut sb, re4(wb, j, z0, z2));
        }
        (tail_seq(sa, wa, z, q), tail_seq(sb, wb, z, q))
    }

    /// # Safety
    /// The CPU must support AVX2; `z.len() == w.len()`.
    #[target_feature(enable = "avx2")]
    pub unsafe fn dot_re_seq(s0: f64, w: &[c64], z: &[c64]) -> f64 {
        let q = w.len() / 4 * 4;
        let mut s = s0;
        for j in (0..q).step_by(4) {
            // The four terms at once, then added one by one in order.
            add_in_order(&mut s, re4(w, j, ld(z, j), ld(z, j + 2)));
        }
        tail_seq(s, w, z, q)
    }

    /// # Safety
    /// The CPU must support AVX2; `x.len() == a.len()`.
    #[target_feature(enable = "avx2")]
    pub unsafe fn dot_cr4(a: &[c64], x: &[f64]) -> c64 {
        let n = a.len();
        let q = n / 4 * 4;
        // [re0, im0, re1, im1] and [re2, im2, re3, im3].
        let (mut s01, mut s23) = (_mm256_setzero_pd(), _mm256_setzero_pd());
        let mut j = 0;
        while j < q {
            let xv = _mm256_loadu_pd(x.as_ptr().add(j));
            let x01 = _mm256_permute4x64_pd::<0b01_01_00_00>(xv);
            let x23 = _mm256_permute4x64_pd::<0b11_11_10_10>(xv);
            s01 = _mm256_add_pd(s01, _mm256_mul_pd(ld(a, j), x01));
            s23 = _mm256_add_pd(s23, _mm256_mul_pd(ld(a, j + 2), x23));
            j += 4;
        }
        let (mut l, mut h) = ([0.0f64; 4], [0.0f64; 4]);
        _mm256_storeu_pd(l.as_mut_ptr(), s01);
        _mm256_storeu_pd(h.as_mut_ptr(), s23);
        let mut re = [l[0], l[2], h[0], h[2]];
        let mut im = [l[1], l[3], h[1], h[3]];
        for k in q..n {
            re[0] += a[k].re * x[k];
            im[0] += a[k].im * x[k];
        }
        c64::new((re[0] + re[1]) + (re[2] + re[3]), (im[0] + im[1]) + (im[2] + im[3]))
    }

    /// # Safety
    /// The CPU must support AVX2; `slow.len() == fast.len() + 1`.
    #[target_feature(enable = "avx2")]
    pub unsafe fn min_ratio(fast: &[f64], slow: &[f64]) -> f64 {
        let h = fast.len();
        let q = h / 4 * 4;
        let top = _mm256_set1_pd(slow[h]);
        let inf = _mm256_set1_pd(f64::INFINITY);
        let mut best = inf;
        let mut k = 0;
        while k < q {
            let s = _mm256_loadu_pd(slow.as_ptr().add(k));
            let f = _mm256_loadu_pd(fast.as_ptr().add(k));
            let r = _mm256_div_pd(_mm256_mul_pd(_mm256_set1_pd(2.0), f), _mm256_sub_pd(top, s));
            // Kept where slow_h > slow_k (false for NaN), as the filter.
            let r = _mm256_blendv_pd(inf, r, _mm256_cmp_pd::<_CMP_GT_OQ>(top, s));
            // `min_pd(r, best)` keeps `best` where r is NaN, as f64::min.
            best = _mm256_min_pd(r, best);
            k += 4;
        }
        let mut l = [0.0f64; 4];
        _mm256_storeu_pd(l.as_mut_ptr(), best);
        let mut m = l.iter().fold(f64::INFINITY, |a, &b| a.min(b));
        for k in q..h {
            if slow[h] > slow[k] {
                m = m.min(2.0 * fast[k] / (slow[h] - slow[k]));
            }
        }
        m
    }

    /// # Safety
    /// The CPU must support AVX2; `a` and `b` as long as `out`.
    #[target_feature(enable = "avx2")]
    pub unsafe fn cmul(out: &mut [c64], a: &[c64], b: &[c64]) {
        let n = out.len();
        let q = n / 2 * 2;
        let mut j = 0;
        while j < q {
            _mm256_storeu_pd(out.as_mut_ptr().add(j) as *mut f64, mul2(ld(a, j), ld(b, j)));
            j += 2;
        }
        if q < n {
            out[q] = a[q] * b[q];
        }
    }

    /// # Safety
    /// The CPU must support AVX2; `y` at least as long as `x`.
    #[target_feature(enable = "avx2")]
    pub unsafe fn csub_scaled(x: &mut [c64], t: c64, y: &[c64]) {
        let n = x.len();
        let q = n / 2 * 2;
        // [t, t]: `mul2(tt, y)` is `t * y` lane by lane.
        let tt = _mm256_setr_pd(t.re, t.im, t.re, t.im);
        let mut j = 0;
        while j < q {
            let p = x.as_mut_ptr().add(j) as *mut f64;
            _mm256_storeu_pd(p, _mm256_sub_pd(_mm256_loadu_pd(p), mul2(tt, ld(y, j))));
            j += 2;
        }
        if q < n {
            x[q] -= t * y[q];
        }
    }

    /// # Safety
    /// The CPU must support AVX2; `y` at least as long as `x`.
    #[target_feature(enable = "avx2")]
    pub unsafe fn cadd_scaled(x: &mut [c64], y: &[c64], t: c64) {
        let n = x.len();
        let q = n / 2 * 2;
        let tt = _mm256_setr_pd(t.re, t.im, t.re, t.im);
        let mut j = 0;
        while j < q {
            let p = x.as_mut_ptr().add(j) as *mut f64;
            _mm256_storeu_pd(p, _mm256_add_pd(_mm256_loadu_pd(p), mul2(ld(y, j), tt)));
            j += 2;
        }
        if q < n {
            x[q] += y[q] * t;
        }
    }

    /// # Safety
    /// The CPU must support AVX2; every slice as long as `w`.
    #[target_feature(enable = "avx2")]
    pub unsafe fn weights(
        p: &[c64],
        c: &[c64],
        lam: &[c64],
        w: &mut [c64],
        w1: &mut [c64],
        w2: &mut [c64],
        wa: &mut [f64],
    ) {
        let n = w.len();
        let q = n / 2 * 2;
        let mut j = 0;
        while j < q {
            let l = ld(lam, j);
            let a = mul2(ld(p, j), ld(c, j));
            let a1 = mul2(a, l);
            let a2 = mul2(a1, l);
            _mm256_storeu_pd(w.as_mut_ptr().add(j) as *mut f64, a);
            _mm256_storeu_pd(w1.as_mut_ptr().add(j) as *mut f64, a1);
            _mm256_storeu_pd(w2.as_mut_ptr().add(j) as *mut f64, a2);
            // [re0² + im0², (same), re1² + im1², (same)].
            let sq = _mm256_mul_pd(a, a);
            let r = _mm256_sqrt_pd(_mm256_hadd_pd(sq, sq));
            let mut m = [0.0f64; 4];
            _mm256_storeu_pd(m.as_mut_ptr(), r);
            wa[j] = m[0];
            wa[j + 1] = m[2];
            j += 2;
        }
        if q < n {
            w[q] = p[q] * c[q];
            w1[q] = w[q] * lam[q];
            w2[q] = w1[q] * lam[q];
            wa[q] = (w[q].re * w[q].re + w[q].im * w[q].im).sqrt();
        }
    }

    /// # Safety
    /// The CPU must support AVX2; `v` as long as `y`.
    #[target_feature(enable = "avx2")]
    pub unsafe fn axpy_re(y: &mut [f64], v: &[c64], c: c64) {
        let n = y.len();
        let q = n / 4 * 4;
        let cv = _mm256_setr_pd(c.re, c.im, c.re, c.im);
        let mut i = 0;
        while i < q {
            let p01 = _mm256_mul_pd(ld(v, i), cv);
            let p23 = _mm256_mul_pd(ld(v, i + 2), cv);
            // [t0, t2, t1, t3] into the order of y.
            let t = _mm256_sub_pd(_mm256_unpacklo_pd(p01, p23), _mm256_unpackhi_pd(p01, p23));
            let t = _mm256_permute4x64_pd::<0b11_01_10_00>(t);
            let yp = y.as_mut_ptr().add(i);
            _mm256_storeu_pd(yp, _mm256_add_pd(_mm256_loadu_pd(yp), t));
            i += 4;
        }
        for k in q..n {
            y[k] += v[k].re * c.re - v[k].im * c.im;
        }
    }

    /// # Safety
    /// The CPU must support AVX2; `v` and `p` as long as `u`.
    #[target_feature(enable = "avx2")]
    pub unsafe fn axpy2(u: &mut [f64], v: &mut [f64], p: &[f64], a: f64, b: f64) {
        let n = u.len();
        let q = n / 4 * 4;
        let (av, bv) = (_mm256_set1_pd(a), _mm256_set1_pd(b));
        let mut i = 0;
        while i < q {
            let pv = _mm256_loadu_pd(p.as_ptr().add(i));
            let (up, vp) = (u.as_mut_ptr().add(i), v.as_mut_ptr().add(i));
            _mm256_storeu_pd(up, _mm256_add_pd(_mm256_loadu_pd(up), _mm256_mul_pd(pv, av)));
            _mm256_storeu_pd(vp, _mm256_add_pd(_mm256_loadu_pd(vp), _mm256_mul_pd(pv, bv)));
            i += 4;
        }
        for k in q..n {
            u[k] += p[k] * a;
            v[k] += p[k] * b;
        }
    }

    /// # Safety
    /// The CPU must support AVX2; `pt` is `u.len()` × `a.len()`, `v` as long as `u`, `b` as `a`.
    #[target_feature(enable = "avx2")]
    pub unsafe fn gemv2_t(pt: &[f64], u: &[f64], v: &[f64], a: &mut [f64], b: &mut [f64]) {
        let (n, m) = (u.len(), a.len());
        let q = m / 4 * 4;
        let mut c = 0;
        while c < q {
            let (mut sa, mut sb) = (_mm256_setzero_pd(), _mm256_setzero_pd());
            for i in 0..n {
                let pv = _mm256_loadu_pd(pt.as_ptr().add(i * m + c));
                sa = _mm256_add_pd(sa, _mm256_mul_pd(pv, _mm256_set1_pd(u[i])));
                sb = _mm256_add_pd(sb, _mm256_mul_pd(pv, _mm256_set1_pd(v[i])));
            }
            _mm256_storeu_pd(a.as_mut_ptr().add(c), sa);
            _mm256_storeu_pd(b.as_mut_ptr().add(c), sb);
            c += 4;
        }
        for c in q..m {
            let (mut sa, mut sb) = (0.0, 0.0);
            for i in 0..n {
                sa += pt[i * m + c] * u[i];
                sb += pt[i * m + c] * v[i];
            }
            a[c] = sa;
            b[c] = sb;
        }
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    //! Each AVX2 form against the portable one, to the bit, at every length
    //! from 0 to 40 (all remainders) with mixed magnitudes and signs.
    use super::*;

    /// A deterministic generator of awkward doubles (xorshift; magnitudes over 12 decades).
    struct Gen(u64);
    impl Gen {
        fn f(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            let u = (self.0 >> 11) as f64 / (1u64 << 53) as f64;
            let e = ((self.0 & 0xff) as f64 / 255.0) * 12.0 - 6.0;
            (2.0 * u - 1.0) * 10f64.powf(e)
        }
        fn c(&mut self) -> c64 {
            c64::new(self.f(), self.f())
        }
        fn cs(&mut self, n: usize) -> Vec<c64> {
            (0..n).map(|_| self.c()).collect()
        }
        fn fs(&mut self, n: usize) -> Vec<f64> {
            (0..n).map(|_| self.f()).collect()
        }
    }

    fn bits(z: &[c64]) -> Vec<(u64, u64)> {
        z.iter().map(|c| (c.re.to_bits(), c.im.to_bits())).collect()
    }

    fn fbits(x: &[f64]) -> Vec<u64> {
        x.iter().map(|v| v.to_bits()).collect()
    }

    fn avx2_present() -> bool {
        std::arch::is_x86_feature_detected!("avx2")
    }

    #[test]
    fn avx2_forms_equal_the_portable_ones_to_the_bit() {
        if !avx2_present() {
            eprintln!("no AVX2 on this CPU: only the portable forms run, nothing to compare");
            return;
        }
        let mut g = Gen(0x9e37_79b9_7f4a_7c15);
        for n in 0..=40 {
            let (w, z, lam) = (g.cs(n), g.cs(n), g.cs(n));
            let x = g.fs(n);
            // SAFETY: AVX2 checked above; lengths match.
            unsafe {
                assert_eq!(avx2::dot_re4(&w, &z).to_bits(), portable::dot_re4(&w, &z).to_bits(), "dot_re4, n = {n}");
                let s0 = g.f();
                let (a, b) = (avx2::dot_re_seq(s0, &w, &z), portable::dot_re_seq(s0, &w, &z));
                assert_eq!(a.to_bits(), b.to_bits(), "dot_re_seq, n = {n}");
                let (a2, b2) =
                    (avx2::dot_re4_2(&w, &lam, &z), (portable::dot_re4(&w, &z), portable::dot_re4(&lam, &z)));
                assert_eq!((a2.0.to_bits(), a2.1.to_bits()), (b2.0.to_bits(), b2.1.to_bits()), "dot_re4_2, n = {n}");
                let s1 = g.f();
                let a2 = avx2::dot_re_seq2(s0, s1, &w, &lam, &z);
                let b2 = (portable::dot_re_seq(s0, &w, &z), portable::dot_re_seq(s1, &lam, &z));
                assert_eq!((a2.0.to_bits(), a2.1.to_bits()), (b2.0.to_bits(), b2.1.to_bits()), "dot_re_seq2, n = {n}");
                let (a, b) = (avx2::dot_cr4(&w, &x), portable::dot_cr4(&w, &x));
                assert_eq!(bits(&[a]), bits(&[b]), "dot_cr4, n = {n}");

                // Some slow_k equal to slow_h (filtered out), some fast_k zero.
                let fast: Vec<f64> = (0..n).map(|k| if k % 5 == 2 { 0.0 } else { g.f().abs() }).collect();
                let mut slow = vec![0.0; n + 1];
                for k in 0..n {
                    slow[k + 1] = slow[k] + if k % 7 == 6 { 0.0 } else { g.f().abs() };
                }
                let (a, b) = (avx2::min_ratio(&fast, &slow), portable::min_ratio(&fast, &slow));
                assert_eq!(a.to_bits(), b.to_bits(), "min_ratio, n = {n}");

                let (mut o1, mut o2) = (vec![c64::new(0.0, 0.0); n], vec![c64::new(0.0, 0.0); n]);
                avx2::cmul(&mut o1, &w, &z);
                portable::cmul(&mut o2, &w, &z);
                assert_eq!(bits(&o1), bits(&o2), "cmul, n = {n}");

                let t = g.c();
                let (mut x1, mut x2) = (lam.clone(), lam.clone());
                avx2::csub_scaled(&mut x1, t, &w);
                portable::csub_scaled(&mut x2, t, &w);
                assert_eq!(bits(&x1), bits(&x2), "csub_scaled, n = {n}");
                avx2::cadd_scaled(&mut x1, &z, t);
                portable::cadd_scaled(&mut x2, &z, t);
                assert_eq!(bits(&x1), bits(&x2), "cadd_scaled, n = {n}");

                let zero = vec![c64::new(0.0, 0.0); n];
                let (mut a0, mut a1, mut a2, mut aa) = (zero.clone(), zero.clone(), zero.clone(), vec![0.0; n]);
                let (mut b0, mut b1, mut b2, mut ba) = (zero.clone(), zero.clone(), zero, vec![0.0; n]);
                avx2::weights(&w, &z, &lam, &mut a0, &mut a1, &mut a2, &mut aa);
                portable::weights(&w, &z, &lam, &mut b0, &mut b1, &mut b2, &mut ba);
                assert_eq!((bits(&a0), bits(&a1), bits(&a2)), (bits(&b0), bits(&b1), bits(&b2)), "weights, n = {n}");
                assert_eq!(fbits(&aa), fbits(&ba), "|w|, n = {n}");

                let c = g.c();
                let y0 = g.fs(n);
                let (mut y1, mut y2) = (y0.clone(), y0);
                avx2::axpy_re(&mut y1, &w, c);
                portable::axpy_re(&mut y2, &w, c);
                assert_eq!(fbits(&y1), fbits(&y2), "axpy_re, n = {n}");

                let (p, (a, b)) = (g.fs(n), (g.f(), g.f()));
                let (u0, v0) = (g.fs(n), g.fs(n));
                let (mut u1, mut v1, mut u2, mut v2) = (u0.clone(), v0.clone(), u0, v0);
                avx2::axpy2(&mut u1, &mut v1, &p, a, b);
                portable::axpy2(&mut u2, &mut v2, &p, a, b);
                assert_eq!((fbits(&u1), fbits(&v1)), (fbits(&u2), fbits(&v2)), "axpy2, n = {n}");

                for m in [1, 3, 4, 7, 9] {
                    let pt = g.fs(n * m);
                    let (u, v) = (g.fs(n), g.fs(n));
                    let (mut a1, mut b1, mut a2, mut b2) = (vec![0.0; m], vec![0.0; m], vec![1.0; m], vec![1.0; m]);
                    avx2::gemv2_t(&pt, &u, &v, &mut a1, &mut b1);
                    portable::gemv2_t(&pt, &u, &v, &mut a2, &mut b2);
                    assert_eq!((fbits(&a1), fbits(&b1)), (fbits(&a2), fbits(&b2)), "gemv2_t, n = {n}, m = {m}");
                }
            }
        }
    }

    #[test]
    fn the_portable_forms_are_the_plain_sums() {
        // An independent reading of each kernel's contract, on exact data
        // (small integers: every sum exact, so any order gives it).
        let w: Vec<c64> = (0..7).map(|k| c64::new(k as f64, 1.0 - k as f64)).collect();
        let z: Vec<c64> = (0..7).map(|k| c64::new(2.0 - k as f64, k as f64)).collect();
        let want: f64 = w.iter().zip(&z).map(|(a, b)| (a * b).re).sum();
        assert_eq!(dot_re4(&w, &z), want);
        assert_eq!(dot_re_seq(0.5, &w, &z), 0.5 + want);
        let x: Vec<f64> = (0..7).map(|k| k as f64 - 3.0).collect();
        let want: c64 = w.iter().zip(&x).map(|(a, b)| a * b).sum();
        assert_eq!(dot_cr4(&w, &x), want);
        // gemv2_t: (2 × 3)ᵀ layout, columns c = 0..3.
        let pt = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
        gemv2_t(&pt, &[1.0, -1.0], &[2.0, 0.5], &mut a, &mut b);
        assert_eq!((a, b), ([-3.0, -3.0, -3.0], [4.0, 6.5, 9.0]));
    }
}
