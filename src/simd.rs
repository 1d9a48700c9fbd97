//! Vector kernels of the closed-form evaluation: the weighted sums, complex
//! products and exponentials that a scenario runs some thousands of times.
//!
//! Each kernel has a portable form and an AVX2 form that performs the same
//! IEEE-754 operations on the same operands in the same order: no fused
//! multiply-add, the same partial sums, the same rounding. The AVX2 form
//! only carries more terms per instruction, so a result is bit for bit the
//! same whichever form runs (the tests below check it on random data,
//! including lengths that leave remainders). The binary stays baseline
//! x86-64: the AVX2 forms are chosen at run time, once per process, where
//! the CPU is x86-64-v3 (AVX2, FMA, BMI; every AVX2 CPU since 2013), and
//! `BUMPSWEEP_PORTABLE=1` keeps the portable ones (to measure the gain in
//! one build, or to rule the kernels out of a question).
//! `BUMPSWEEP_REPORT_KERNELS=1` prints the choice on standard error (what
//! `tests/kernels.rs` checks).
//!
//! Why by hand: the compiler does not vectorise complex products in
//! interleaved (re, im) storage, and a baseline build may not use AVX2.
//!
//! The dispatch and the CPU features are [`pulp`]'s (already built for
//! faer): its `x86::V3` token proves the features, `V3::vectorize` compiles
//! a kernel with them, and the token's intrinsics are safe functions, so this
//! module has no `unsafe`. The loads and stores are casts of fixed-size
//! chunks (`pulp::as_arrays`), checked by the slices' types rather than by
//! an assertion. The kernels call the intrinsics one by one rather than
//! pulp's generic `Simd` arithmetic: its complex product on V3 is a fused
//! `fmaddsub`, which rounds once where `num_complex` rounds twice, and so
//! would move results (docs/dev/perf-log.md, "Kernels: measured reasons").

use faer::c64;
use std::sync::OnceLock;

/// The AVX2 token, if those forms run (detected once, with
/// `BUMPSWEEP_PORTABLE` read then).
#[cfg(target_arch = "x86_64")]
#[inline]
pub(crate) fn avx2() -> Option<pulp::x86::V3> {
    static TOKEN: OnceLock<Option<pulp::x86::V3>> = OnceLock::new();
    *TOKEN.get_or_init(|| {
        let token = if std::env::var_os("BUMPSWEEP_PORTABLE").is_some() { None } else { pulp::x86::V3::try_new() };
        if std::env::var_os("BUMPSWEEP_REPORT_KERNELS").is_some() {
            eprintln!("bumpsweep: vector kernels: {}", if token.is_some() { "avx2" } else { "portable" });
        }
        token
    })
}

/// Whether this process runs the AVX2 forms of the kernels (false on a CPU
/// without x86-64-v3, with `BUMPSWEEP_PORTABLE` set, or off x86-64).
pub fn avx2_in_use() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        avx2().is_some()
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether the CPU could run the AVX2 forms (whatever `BUMPSWEEP_PORTABLE` says).
pub fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        pulp::x86::V3::is_available()
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The body of each kernel: the AVX2 form `$kernel` (a call of one of
/// [`avx2`]'s forms, its arguments the named locals) compiled with the
/// features on and run if the token exists, else `$portable`.
macro_rules! dispatch {
    ($kernel:ident { $($arg:ident),* }, $portable:expr) => {{
        #[cfg(target_arch = "x86_64")]
        if let Some(s) = avx2() {
            return s.vectorize(avx2::$kernel { s, $($arg),* });
        }
        $portable
    }};
}

/// `Re Σ w_j z_j` in four partial sums (term j into sum j mod 4, the
/// remainder into the first), added as `(s0 + s1) + (s2 + s3)`.
#[inline]
pub fn dot_re4(w: &[c64], z: &[c64]) -> f64 {
    let z = &z[..w.len()];
    dispatch!(DotRe4 { w, z }, portable::dot_re4(w, z))
}

/// [`dot_re4`] of `wa` and of `wb` against one `z`, in one pass over `z`
/// (each sum as `dot_re4` forms it, so both are the same to the bit).
#[inline]
pub fn dot_re4_2(wa: &[c64], wb: &[c64], z: &[c64]) -> (f64, f64) {
    let (z, wb) = (&z[..wa.len()], &wb[..wa.len()]);
    dispatch!(DotRe4x2 { wa, wb, z }, (portable::dot_re4(wa, z), portable::dot_re4(wb, z)))
}

/// [`dot_re_seq`] from `sa` over `wa` and from `sb` over `wb`, against one `z`, in one pass.
#[inline]
pub fn dot_re_seq2(sa: f64, sb: f64, wa: &[c64], wb: &[c64], z: &[c64]) -> (f64, f64) {
    let (z, wb) = (&z[..wa.len()], &wb[..wa.len()]);
    dispatch!(DotReSeq2 { sa, sb, wa, wb, z }, (portable::dot_re_seq(sa, wa, z), portable::dot_re_seq(sb, wb, z)))
}

/// `s0 + Re w_0 z_0 + Re w_1 z_1 + …`, one running sum in order (the
/// single girder's sums, kept so that its results stay bit for bit).
#[inline]
pub fn dot_re_seq(s0: f64, w: &[c64], z: &[c64]) -> f64 {
    let z = &z[..w.len()];
    dispatch!(DotReSeq { s0, w, z }, portable::dot_re_seq(s0, w, z))
}

/// `Σ a_i x_i` (complex by real) in four partial sums per part, as [`dot_re4`].
#[inline]
pub fn dot_cr4(a: &[c64], x: &[f64]) -> c64 {
    let x = &x[..a.len()];
    dispatch!(DotCr4 { a, x }, portable::dot_cr4(a, x))
}

/// `out_j = a_j b_j` (complex), for `j < out.len()`.
#[inline]
pub fn cmul(out: &mut [c64], a: &[c64], b: &[c64]) {
    let n = out.len();
    let (a, b) = (&a[..n], &b[..n]);
    dispatch!(Cmul { out, a, b }, portable::cmul(out, a, b))
}

/// A 3 × 3 Householder reflector `I − τ v vᵀ`, `v = (1, v1, v2)`, applied
/// from the left to three rows: for each column j,
/// `f = τ ((r0_j + v1 r1_j) + v2 r2_j)`, then `r0_j −= f`, `r1_j −= f v1`,
/// `r2_j −= f v2`, for `j < r0.len()`: the bulge chase of
/// [`crate::linalg::real_eigenvalues`], the same operations in the same
/// order as its plain loop, so the eigenvalues are the same to the bit.
#[inline]
pub fn reflect3(r0: &mut [f64], r1: &mut [f64], r2: &mut [f64], tau: f64, v1: f64, v2: f64) {
    let n = r0.len();
    let (r1, r2) = (&mut r1[..n], &mut r2[..n]);
    dispatch!(Reflect3 { r0, r1, r2, tau, v1, v2 }, portable::reflect3(r0, r1, r2, tau, v1, v2))
}

/// `x_j -= t y_j` (complex), for `j < x.len()`: the row operation of a
/// complex LU ([`crate::linalg::clu_in_place`]). Each element gets the
/// same product and subtraction as the plain loop, so the factor is the
/// same to the bit.
#[inline]
pub fn csub_scaled(x: &mut [c64], t: c64, y: &[c64]) {
    let y = &y[..x.len()];
    dispatch!(CsubScaled { x, t, y }, portable::csub_scaled(x, t, y))
}

/// `x_j += y_j t` (complex), for `j < x.len()`: a sum of scaled vectors
/// built one vector at a time, each element's terms in the caller's order.
#[inline]
pub fn cadd_scaled(x: &mut [c64], y: &[c64], t: c64) {
    let y = &y[..x.len()];
    dispatch!(CaddScaled { x, y, t }, portable::cadd_scaled(x, y, t))
}

/// A segment's weights of one output: `w = p c`, `w1 = w λ`, `w2 = w1 λ`
/// and `wa = |w|` (as `sqrt(re² + im²)`), all of length `w.len()`.
#[inline]
pub fn weights(p: &[c64], c: &[c64], lam: &[c64], w: &mut [c64], w1: &mut [c64], w2: &mut [c64], wa: &mut [f64]) {
    let n = w.len();
    let (p, c, lam, w1, w2, wa) = (&p[..n], &c[..n], &lam[..n], &mut w1[..n], &mut w2[..n], &mut wa[..n]);
    dispatch!(Weights { p, c, lam, w, w1, w2, wa }, portable::weights(p, c, lam, w, w1, w2, wa))
}

/// `y_i += Re(v_i c)`, i.e. `v.re c.re − v.im c.im`, for `i < y.len()`.
#[inline]
pub fn axpy_re(y: &mut [f64], v: &[c64], c: c64) {
    let v = &v[..y.len()];
    dispatch!(AxpyRe { y, v, c }, portable::axpy_re(y, v, c))
}

/// `u_i += p_i a`, `v_i += p_i b` for `i < u.len()`.
#[inline]
pub fn axpy2(u: &mut [f64], v: &mut [f64], p: &[f64], a: f64, b: f64) {
    let n = u.len();
    let (v, p) = (&mut v[..n], &p[..n]);
    dispatch!(Axpy2 { u, v, p, a, b }, portable::axpy2(u, v, p, a, b))
}

/// `a_c = Σ_i pt[i][c] u_i` and `b_c = Σ_i pt[i][c] v_i` for every column c
/// of `pt` (row-major `u.len()` × `a.len()`), each a running sum over i in
/// order: the rows of a matrix times two vectors, from its transpose, so
/// that the columns' independent sums share instructions.
#[inline]
pub fn gemv2_t(pt: &[f64], u: &[f64], v: &[f64], a: &mut [f64], b: &mut [f64]) {
    let (n, m) = (u.len(), a.len());
    let (pt, v, b) = (&pt[..n * m], &v[..n], &mut b[..m]);
    dispatch!(Gemv2T { pt, u, v, a, b }, portable::gemv2_t(pt, u, v, a, b))
}

/// `min 2 fast_k / (slow_h − slow_k)` over the `k < h` with `slow_h > slow_k`
/// (`h = fast.len()`, `slow` of length h + 1), or +∞ if there is none:
/// the width below which a [`crate::solver::lti::Slack`] needs no search.
/// A minimum of the same quotients in any order is the same number, so
/// the AVX2 form takes four at a time.
#[inline]
pub fn min_ratio(fast: &[f64], slow: &[f64]) -> f64 {
    let slow = &slow[..fast.len() + 1];
    dispatch!(MinRatio { fast, slow }, portable::min_ratio(fast, slow))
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

    pub fn reflect3(r0: &mut [f64], r1: &mut [f64], r2: &mut [f64], tau: f64, v1: f64, v2: f64) {
        for ((a, b), c) in r0.iter_mut().zip(r1.iter_mut()).zip(r2.iter_mut()) {
            let f = tau * (*a + v1 * *b + v2 * *c);
            *a -= f;
            *b -= f * v1;
            *c -= f * v2;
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
/// arithmetic is the portable form's. Every form is `inline(always)` so that
/// it is compiled inside [`pulp::x86::V3::vectorize`], with the features on.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use faer::c64;
    use pulp::x86::V3;
    use pulp::{as_arrays, as_arrays_mut, cast};
    use std::arch::x86_64::{__m256d, _CMP_GT_OQ};

    /// Each form's call as a value that [`V3::vectorize`] runs: `call` is
    /// `inline(always)`, so the form is compiled inside `vectorize`'s
    /// function, with the features on. (A closure would not do: its body is
    /// a `call_once` shim that can land in another codegen unit and is then
    /// compiled without the features, every intrinsic a call — measured
    /// +46 % instructions on the T-beam sweep.)
    macro_rules! calls {
        ($($name:ident => $form:ident($($arg:ident: $ty:ty),*) -> $out:ty;)*) => {$(
            pub struct $name<'a> {
                pub s: V3,
                $(pub $arg: $ty,)*
            }
            impl pulp::NullaryFnOnce for $name<'_> {
                type Output = $out;
                #[inline(always)]
                fn call(self) -> $out {
                    $form(self.s, $(self.$arg),*)
                }
            }
        )*};
    }
    calls! {
        DotRe4 => dot_re4(w: &'a [c64], z: &'a [c64]) -> f64;
        DotRe4x2 => dot_re4_2(wa: &'a [c64], wb: &'a [c64], z: &'a [c64]) -> (f64, f64);
        DotReSeq2 => dot_re_seq2(sa: f64, sb: f64, wa: &'a [c64], wb: &'a [c64], z: &'a [c64]) -> (f64, f64);
        DotReSeq => dot_re_seq(s0: f64, w: &'a [c64], z: &'a [c64]) -> f64;
        DotCr4 => dot_cr4(a: &'a [c64], x: &'a [f64]) -> c64;
        Cmul => cmul(out: &'a mut [c64], a: &'a [c64], b: &'a [c64]) -> ();
        CsubScaled => csub_scaled(x: &'a mut [c64], t: c64, y: &'a [c64]) -> ();
        Reflect3 => reflect3(r0: &'a mut [f64], r1: &'a mut [f64], r2: &'a mut [f64], tau: f64, v1: f64, v2: f64) -> ();
        CaddScaled => cadd_scaled(x: &'a mut [c64], y: &'a [c64], t: c64) -> ();
        Weights => weights(p: &'a [c64], c: &'a [c64], lam: &'a [c64], w: &'a mut [c64], w1: &'a mut [c64], w2: &'a mut [c64], wa: &'a mut [f64]) -> ();
        AxpyRe => axpy_re(y: &'a mut [f64], v: &'a [c64], c: c64) -> ();
        Axpy2 => axpy2(u: &'a mut [f64], v: &'a mut [f64], p: &'a [f64], a: f64, b: f64) -> ();
        Gemv2T => gemv2_t(pt: &'a [f64], u: &'a [f64], v: &'a [f64], a: &'a mut [f64], b: &'a mut [f64]) -> ();
        MinRatio => min_ratio(fast: &'a [f64], slow: &'a [f64]) -> f64;
    }

    /// Lane-wise complex product of two pairs, as `num_complex`'s
    /// `(ar br − ai bi, ar bi + ai br)`.
    #[inline(always)]
    fn mul2(s: V3, a: __m256d, b: __m256d) -> __m256d {
        let x = s.avx;
        let ar = x._mm256_movedup_pd(a);
        let ai = x._mm256_permute_pd::<0b1111>(a);
        let bs = x._mm256_permute_pd::<0b0101>(b);
        x._mm256_addsub_pd(x._mm256_mul_pd(ar, b), x._mm256_mul_pd(ai, bs))
    }

    /// `Re w_k z_k` for four terms; the lanes hold terms 0, 2, 1, 3 (the unpacks' order).
    #[inline(always)]
    fn re4(s: V3, w: &[c64; 4], z: [__m256d; 2]) -> __m256d {
        let x = s.avx;
        let w: [__m256d; 2] = cast(*w);
        let p01 = x._mm256_mul_pd(w[0], z[0]);
        let p23 = x._mm256_mul_pd(w[1], z[1]);
        x._mm256_sub_pd(x._mm256_unpacklo_pd(p01, p23), x._mm256_unpackhi_pd(p01, p23))
    }

    /// [`re4`]'s four terms added to `acc` one by one, in term order.
    #[inline(always)]
    fn add_in_order(s: V3, acc: &mut f64, t: __m256d) {
        let (x, y) = (s.avx, s.sse2);
        let (lo, hi) = (x._mm256_castpd256_pd128(t), x._mm256_extractf128_pd::<1>(t));
        *acc += y._mm_cvtsd_f64(lo);
        *acc += y._mm_cvtsd_f64(hi);
        *acc += y._mm_cvtsd_f64(y._mm_unpackhi_pd(lo, lo));
        *acc += y._mm_cvtsd_f64(y._mm_unpackhi_pd(hi, hi));
    }

    /// The end of a [`dot_re4`]: the four partial sums in `acc`, the
    /// remaining terms `w`, `z` into the first, then `(s0 + s1) + (s2 + s3)`.
    #[inline(always)]
    fn finish4(acc: __m256d, w: &[c64], z: &[c64]) -> f64 {
        let l: [f64; 4] = cast(acc);
        let mut s = [l[0], l[2], l[1], l[3]];
        for (a, b) in w.iter().zip(z) {
            s[0] += a.re * b.re - a.im * b.im;
        }
        (s[0] + s[1]) + (s[2] + s[3])
    }

    /// One running sum from `s` over the remaining terms `w`, `z`.
    #[inline(always)]
    fn tail_seq(mut s: f64, w: &[c64], z: &[c64]) -> f64 {
        for (a, b) in w.iter().zip(z) {
            s += a.re * b.re - a.im * b.im;
        }
        s
    }

    /// `z.len() == w.len()`.
    #[inline(always)]
    pub fn dot_re4(s: V3, w: &[c64], z: &[c64]) -> f64 {
        let ((w4, wr), (z4, zr)) = (as_arrays::<4, _>(w), as_arrays::<4, _>(z));
        let mut acc = s.avx._mm256_setzero_pd();
        for (wq, zq) in w4.iter().zip(z4) {
            acc = s.avx._mm256_add_pd(acc, re4(s, wq, cast(*zq)));
        }
        finish4(acc, wr, zr)
    }

    /// All three of one length.
    #[inline(always)]
    pub fn dot_re4_2(s: V3, wa: &[c64], wb: &[c64], z: &[c64]) -> (f64, f64) {
        let ((a4, ar), (b4, br), (z4, zr)) = (as_arrays::<4, _>(wa), as_arrays::<4, _>(wb), as_arrays::<4, _>(z));
        let (mut aa, mut ab) = (s.avx._mm256_setzero_pd(), s.avx._mm256_setzero_pd());
        for ((aq, bq), zq) in a4.iter().zip(b4).zip(z4) {
            let zv = cast(*zq);
            aa = s.avx._mm256_add_pd(aa, re4(s, aq, zv));
            ab = s.avx._mm256_add_pd(ab, re4(s, bq, zv));
        }
        (finish4(aa, ar, zr), finish4(ab, br, zr))
    }

    /// All three of one length.
    #[inline(always)]
    pub fn dot_re_seq2(s: V3, sa: f64, sb: f64, wa: &[c64], wb: &[c64], z: &[c64]) -> (f64, f64) {
        let ((a4, ar), (b4, br), (z4, zr)) = (as_arrays::<4, _>(wa), as_arrays::<4, _>(wb), as_arrays::<4, _>(z));
        let (mut sa, mut sb) = (sa, sb);
        for ((aq, bq), zq) in a4.iter().zip(b4).zip(z4) {
            let zv = cast(*zq);
            add_in_order(s, &mut sa, re4(s, aq, zv));
            add_in_order(s, &mut sb, re4(s, bq, zv));
        }
        (tail_seq(sa, ar, zr), tail_seq(sb, br, zr))
    }

    /// `z.len() == w.len()`.
    #[inline(always)]
    pub fn dot_re_seq(s: V3, s0: f64, w: &[c64], z: &[c64]) -> f64 {
        let ((w4, wr), (z4, zr)) = (as_arrays::<4, _>(w), as_arrays::<4, _>(z));
        let mut acc = s0;
        for (wq, zq) in w4.iter().zip(z4) {
            // The four terms at once, then added one by one in order.
            add_in_order(s, &mut acc, re4(s, wq, cast(*zq)));
        }
        tail_seq(acc, wr, zr)
    }

    /// `x.len() == a.len()`.
    #[inline(always)]
    pub fn dot_cr4(s: V3, a: &[c64], x: &[f64]) -> c64 {
        let (v, v2) = (s.avx, s.avx2);
        let ((a4, ar), (x4, xr)) = (as_arrays::<4, _>(a), as_arrays::<4, _>(x));
        // [re0, im0, re1, im1] and [re2, im2, re3, im3].
        let (mut s01, mut s23) = (v._mm256_setzero_pd(), v._mm256_setzero_pd());
        for (aq, xq) in a4.iter().zip(x4) {
            let av: [__m256d; 2] = cast(*aq);
            let xv: __m256d = cast(*xq);
            let x01 = v2._mm256_permute4x64_pd::<0b01_01_00_00>(xv);
            let x23 = v2._mm256_permute4x64_pd::<0b11_11_10_10>(xv);
            s01 = v._mm256_add_pd(s01, v._mm256_mul_pd(av[0], x01));
            s23 = v._mm256_add_pd(s23, v._mm256_mul_pd(av[1], x23));
        }
        let (l, h): ([f64; 4], [f64; 4]) = (cast(s01), cast(s23));
        let mut re = [l[0], l[2], h[0], h[2]];
        let mut im = [l[1], l[3], h[1], h[3]];
        for (a, x) in ar.iter().zip(xr) {
            re[0] += a.re * x;
            im[0] += a.im * x;
        }
        c64::new((re[0] + re[1]) + (re[2] + re[3]), (im[0] + im[1]) + (im[2] + im[3]))
    }

    /// `slow.len() == fast.len() + 1`.
    #[inline(always)]
    pub fn min_ratio(s: V3, fast: &[f64], slow: &[f64]) -> f64 {
        let v = s.avx;
        let h = fast.len();
        let top = v._mm256_set1_pd(slow[h]);
        let inf = v._mm256_set1_pd(f64::INFINITY);
        let ((f4, fr), (s4, sr)) = (as_arrays::<4, _>(fast), as_arrays::<4, _>(&slow[..h]));
        let mut best = inf;
        for (fq, sq) in f4.iter().zip(s4) {
            let (sv, fv): (__m256d, __m256d) = (cast(*sq), cast(*fq));
            let r = v._mm256_div_pd(v._mm256_mul_pd(v._mm256_set1_pd(2.0), fv), v._mm256_sub_pd(top, sv));
            // Kept where slow_h > slow_k (false for NaN), as the filter.
            let r = v._mm256_blendv_pd(inf, r, v._mm256_cmp_pd::<_CMP_GT_OQ>(top, sv));
            // `min_pd(r, best)` keeps `best` where r is NaN, as f64::min.
            best = v._mm256_min_pd(r, best);
        }
        let l: [f64; 4] = cast(best);
        let mut m = l.iter().fold(f64::INFINITY, |a, &b| a.min(b));
        for (f, sk) in fr.iter().zip(sr) {
            if slow[h] > *sk {
                m = m.min(2.0 * f / (slow[h] - sk));
            }
        }
        m
    }

    /// `a` and `b` as long as `out`.
    #[inline(always)]
    pub fn cmul(s: V3, out: &mut [c64], a: &[c64], b: &[c64]) {
        let ((o2, or), (a2, ar), (b2, br)) = (as_arrays_mut::<2, _>(out), as_arrays::<2, _>(a), as_arrays::<2, _>(b));
        for ((o, a), b) in o2.iter_mut().zip(a2).zip(b2) {
            *o = cast(mul2(s, cast(*a), cast(*b)));
        }
        if let ([o], [a], [b]) = (or, ar, br) {
            *o = a * b;
        }
    }

    /// `y` as long as `x`.
    #[inline(always)]
    pub fn csub_scaled(s: V3, x: &mut [c64], t: c64, y: &[c64]) {
        // [t, t]: `mul2(tt, y)` is `t * y` lane by lane.
        let tt = s.avx._mm256_setr_pd(t.re, t.im, t.re, t.im);
        let ((x2, xr), (y2, yr)) = (as_arrays_mut::<2, _>(x), as_arrays::<2, _>(y));
        for (xq, yq) in x2.iter_mut().zip(y2) {
            *xq = cast(s.avx._mm256_sub_pd(cast(*xq), mul2(s, tt, cast(*yq))));
        }
        if let ([x], [y]) = (xr, yr) {
            *x -= t * y;
        }
    }

    /// `r1` and `r2` as long as `r0`; four columns per instruction.
    #[inline(always)]
    pub fn reflect3(s: V3, r0: &mut [f64], r1: &mut [f64], r2: &mut [f64], tau: f64, v1: f64, v2: f64) {
        let x = s.avx;
        let (tv, v1v, v2v) = (x._mm256_set1_pd(tau), x._mm256_set1_pd(v1), x._mm256_set1_pd(v2));
        let ((a4, ar), (b4, br), (c4, cr)) =
            (as_arrays_mut::<4, _>(r0), as_arrays_mut::<4, _>(r1), as_arrays_mut::<4, _>(r2));
        for ((aq, bq), cq) in a4.iter_mut().zip(b4.iter_mut()).zip(c4.iter_mut()) {
            let (a, b, c) = (cast(*aq), cast(*bq), cast(*cq));
            let sum = x._mm256_add_pd(x._mm256_add_pd(a, x._mm256_mul_pd(v1v, b)), x._mm256_mul_pd(v2v, c));
            let f = x._mm256_mul_pd(tv, sum);
            *aq = cast(x._mm256_sub_pd(a, f));
            *bq = cast(x._mm256_sub_pd(b, x._mm256_mul_pd(f, v1v)));
            *cq = cast(x._mm256_sub_pd(c, x._mm256_mul_pd(f, v2v)));
        }
        for ((a, b), c) in ar.iter_mut().zip(br.iter_mut()).zip(cr.iter_mut()) {
            let f = tau * (*a + v1 * *b + v2 * *c);
            *a -= f;
            *b -= f * v1;
            *c -= f * v2;
        }
    }

    /// `y` as long as `x`.
    #[inline(always)]
    pub fn cadd_scaled(s: V3, x: &mut [c64], y: &[c64], t: c64) {
        let tt = s.avx._mm256_setr_pd(t.re, t.im, t.re, t.im);
        let ((x2, xr), (y2, yr)) = (as_arrays_mut::<2, _>(x), as_arrays::<2, _>(y));
        for (xq, yq) in x2.iter_mut().zip(y2) {
            *xq = cast(s.avx._mm256_add_pd(cast(*xq), mul2(s, cast(*yq), tt)));
        }
        if let ([x], [y]) = (xr, yr) {
            *x += y * t;
        }
    }

    /// Every slice as long as `w`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn weights(
        s: V3,
        p: &[c64],
        c: &[c64],
        lam: &[c64],
        w: &mut [c64],
        w1: &mut [c64],
        w2: &mut [c64],
        wa: &mut [f64],
    ) {
        let v = s.avx;
        let ((p2, pr), (c2, cr), (l2, lr)) = (as_arrays::<2, _>(p), as_arrays::<2, _>(c), as_arrays::<2, _>(lam));
        let ((w_2, wr), (w1_2, w1r), (w2_2, w2r), (wa2, war)) =
            (as_arrays_mut::<2, _>(w), as_arrays_mut::<2, _>(w1), as_arrays_mut::<2, _>(w2), as_arrays_mut::<2, _>(wa));
        let ins = p2.iter().zip(c2).zip(l2);
        let outs = w_2.iter_mut().zip(w1_2.iter_mut()).zip(w2_2.iter_mut()).zip(wa2.iter_mut());
        for (((p, c), l), (((w, w1), w2), wa)) in ins.zip(outs) {
            let l = cast(*l);
            let a = mul2(s, cast(*p), cast(*c));
            let a1 = mul2(s, a, l);
            let a2 = mul2(s, a1, l);
            (*w, *w1, *w2) = (cast(a), cast(a1), cast(a2));
            // [re0² + im0², (same), re1² + im1², (same)].
            let sq = v._mm256_mul_pd(a, a);
            let m: [f64; 4] = cast(v._mm256_sqrt_pd(v._mm256_hadd_pd(sq, sq)));
            *wa = [m[0], m[2]];
        }
        if let ([p], [c], [l], [w], [w1], [w2], [wa]) = (pr, cr, lr, wr, w1r, w2r, war) {
            *w = p * c;
            *w1 = *w * l;
            *w2 = *w1 * l;
            *wa = (w.re * w.re + w.im * w.im).sqrt();
        }
    }

    /// `v` as long as `y`.
    #[inline(always)]
    pub fn axpy_re(s: V3, y: &mut [f64], v: &[c64], c: c64) {
        let (x, x2) = (s.avx, s.avx2);
        let cv = x._mm256_setr_pd(c.re, c.im, c.re, c.im);
        let ((y4, yr), (v4, vr)) = (as_arrays_mut::<4, _>(y), as_arrays::<4, _>(v));
        for (yq, vq) in y4.iter_mut().zip(v4) {
            let vv: [__m256d; 2] = cast(*vq);
            let p01 = x._mm256_mul_pd(vv[0], cv);
            let p23 = x._mm256_mul_pd(vv[1], cv);
            // [t0, t2, t1, t3] into the order of y.
            let t = x._mm256_sub_pd(x._mm256_unpacklo_pd(p01, p23), x._mm256_unpackhi_pd(p01, p23));
            let t = x2._mm256_permute4x64_pd::<0b11_01_10_00>(t);
            *yq = cast(x._mm256_add_pd(cast(*yq), t));
        }
        for (yk, vk) in yr.iter_mut().zip(vr) {
            *yk += vk.re * c.re - vk.im * c.im;
        }
    }

    /// `v` and `p` as long as `u`.
    #[inline(always)]
    pub fn axpy2(s: V3, u: &mut [f64], v: &mut [f64], p: &[f64], a: f64, b: f64) {
        let x = s.avx;
        let (av, bv) = (x._mm256_set1_pd(a), x._mm256_set1_pd(b));
        let ((u4, ur), (v4, vr), (p4, pr)) = (as_arrays_mut::<4, _>(u), as_arrays_mut::<4, _>(v), as_arrays::<4, _>(p));
        for ((uq, vq), pq) in u4.iter_mut().zip(v4.iter_mut()).zip(p4) {
            let pv = cast(*pq);
            *uq = cast(x._mm256_add_pd(cast(*uq), x._mm256_mul_pd(pv, av)));
            *vq = cast(x._mm256_add_pd(cast(*vq), x._mm256_mul_pd(pv, bv)));
        }
        for ((uk, vk), pk) in ur.iter_mut().zip(vr.iter_mut()).zip(pr) {
            *uk += pk * a;
            *vk += pk * b;
        }
    }

    /// `pt` is `u.len()` × `a.len()`, `v` as long as `u`, `b` as `a`.
    #[inline(always)]
    pub fn gemv2_t(s: V3, pt: &[f64], u: &[f64], v: &[f64], a: &mut [f64], b: &mut [f64]) {
        let x = s.avx;
        let m = a.len();
        let q = m / 4 * 4;
        let ((a4, _), (b4, _)) = (as_arrays_mut::<4, _>(a), as_arrays_mut::<4, _>(b));
        for (k, (aq, bq)) in a4.iter_mut().zip(b4.iter_mut()).enumerate() {
            let c = 4 * k;
            let (mut sa, mut sb) = (x._mm256_setzero_pd(), x._mm256_setzero_pd());
            for (row, (&ui, &vi)) in pt.chunks_exact(m).zip(u.iter().zip(v)) {
                let p: [f64; 4] = row[c..c + 4].try_into().expect("a column block of the row");
                let pv = cast(p);
                sa = x._mm256_add_pd(sa, x._mm256_mul_pd(pv, x._mm256_set1_pd(ui)));
                sb = x._mm256_add_pd(sb, x._mm256_mul_pd(pv, x._mm256_set1_pd(vi)));
            }
            (*aq, *bq) = (cast(sa), cast(sb));
        }
        for c in q..m {
            let (mut sa, mut sb) = (0.0, 0.0);
            for (row, (&ui, &vi)) in pt.chunks_exact(m).zip(u.iter().zip(v)) {
                sa += row[c] * ui;
                sb += row[c] * vi;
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

    #[test]
    fn avx2_forms_equal_the_portable_ones_to_the_bit() {
        let Some(s) = pulp::x86::V3::try_new() else {
            eprintln!("SKIPPED: this CPU is not x86-64-v3 (no AVX2): only the portable forms run, nothing to compare");
            return;
        };
        let mut g = Gen(0x9e37_79b9_7f4a_7c15);
        for n in 0..=40 {
            let (w, z, lam) = (g.cs(n), g.cs(n), g.cs(n));
            let x = g.fs(n);
            // Each AVX2 form compiled with the features on, as the dispatch
            // runs it; the portable ones as baseline x86-64.
            {
                assert_eq!(
                    s.vectorize(avx2::DotRe4 { s, w: &w, z: &z }).to_bits(),
                    portable::dot_re4(&w, &z).to_bits(),
                    "dot_re4, n = {n}"
                );
                let s0 = g.f();
                let (a, b) = (s.vectorize(avx2::DotReSeq { s, s0, w: &w, z: &z }), portable::dot_re_seq(s0, &w, &z));
                assert_eq!(a.to_bits(), b.to_bits(), "dot_re_seq, n = {n}");
                let (a2, b2) = (
                    s.vectorize(avx2::DotRe4x2 { s, wa: &w, wb: &lam, z: &z }),
                    (portable::dot_re4(&w, &z), portable::dot_re4(&lam, &z)),
                );
                assert_eq!((a2.0.to_bits(), a2.1.to_bits()), (b2.0.to_bits(), b2.1.to_bits()), "dot_re4_2, n = {n}");
                let s1 = g.f();
                let a2 = s.vectorize(avx2::DotReSeq2 { s, sa: s0, sb: s1, wa: &w, wb: &lam, z: &z });
                let b2 = (portable::dot_re_seq(s0, &w, &z), portable::dot_re_seq(s1, &lam, &z));
                assert_eq!((a2.0.to_bits(), a2.1.to_bits()), (b2.0.to_bits(), b2.1.to_bits()), "dot_re_seq2, n = {n}");
                let (a, b) = (s.vectorize(avx2::DotCr4 { s, a: &w, x: &x }), portable::dot_cr4(&w, &x));
                assert_eq!(bits(&[a]), bits(&[b]), "dot_cr4, n = {n}");

                // Some slow_k equal to slow_h (filtered out), some fast_k zero.
                let fast: Vec<f64> = (0..n).map(|k| if k % 5 == 2 { 0.0 } else { g.f().abs() }).collect();
                let mut slow = vec![0.0; n + 1];
                for k in 0..n {
                    slow[k + 1] = slow[k] + if k % 7 == 6 { 0.0 } else { g.f().abs() };
                }
                let (a, b) =
                    (s.vectorize(avx2::MinRatio { s, fast: &fast, slow: &slow }), portable::min_ratio(&fast, &slow));
                assert_eq!(a.to_bits(), b.to_bits(), "min_ratio, n = {n}");

                let (mut o1, mut o2) = (vec![c64::new(0.0, 0.0); n], vec![c64::new(0.0, 0.0); n]);
                s.vectorize(avx2::Cmul { s, out: &mut o1, a: &w, b: &z });
                portable::cmul(&mut o2, &w, &z);
                assert_eq!(bits(&o1), bits(&o2), "cmul, n = {n}");

                let t = g.c();
                let (mut x1, mut x2) = (lam.clone(), lam.clone());
                s.vectorize(avx2::CsubScaled { s, x: &mut x1, t, y: &w });
                portable::csub_scaled(&mut x2, t, &w);
                assert_eq!(bits(&x1), bits(&x2), "csub_scaled, n = {n}");
                let (r0, r1, r2, (tau, v1, v2)) = (g.fs(n), g.fs(n), g.fs(n), (g.f(), g.f(), g.f()));
                let (mut a, mut b, mut c) = (r0.clone(), r1.clone(), r2.clone());
                let (mut d, mut e, mut f) = (r0, r1, r2);
                s.vectorize(avx2::Reflect3 { s, r0: &mut a, r1: &mut b, r2: &mut c, tau, v1, v2 });
                portable::reflect3(&mut d, &mut e, &mut f, tau, v1, v2);
                assert_eq!((fbits(&a), fbits(&b), fbits(&c)), (fbits(&d), fbits(&e), fbits(&f)), "reflect3, n = {n}");
                s.vectorize(avx2::CaddScaled { s, x: &mut x1, y: &z, t });
                portable::cadd_scaled(&mut x2, &z, t);
                assert_eq!(bits(&x1), bits(&x2), "cadd_scaled, n = {n}");

                let zero = vec![c64::new(0.0, 0.0); n];
                let (mut a0, mut a1, mut a2, mut aa) = (zero.clone(), zero.clone(), zero.clone(), vec![0.0; n]);
                let (mut b0, mut b1, mut b2, mut ba) = (zero.clone(), zero.clone(), zero, vec![0.0; n]);
                s.vectorize(avx2::Weights {
                    s,
                    p: &w,
                    c: &z,
                    lam: &lam,
                    w: &mut a0,
                    w1: &mut a1,
                    w2: &mut a2,
                    wa: &mut aa,
                });
                portable::weights(&w, &z, &lam, &mut b0, &mut b1, &mut b2, &mut ba);
                assert_eq!((bits(&a0), bits(&a1), bits(&a2)), (bits(&b0), bits(&b1), bits(&b2)), "weights, n = {n}");
                assert_eq!(fbits(&aa), fbits(&ba), "|w|, n = {n}");

                let c = g.c();
                let y0 = g.fs(n);
                let (mut y1, mut y2) = (y0.clone(), y0);
                s.vectorize(avx2::AxpyRe { s, y: &mut y1, v: &w, c });
                portable::axpy_re(&mut y2, &w, c);
                assert_eq!(fbits(&y1), fbits(&y2), "axpy_re, n = {n}");

                let (p, (a, b)) = (g.fs(n), (g.f(), g.f()));
                let (u0, v0) = (g.fs(n), g.fs(n));
                let (mut u1, mut v1, mut u2, mut v2) = (u0.clone(), v0.clone(), u0, v0);
                s.vectorize(avx2::Axpy2 { s, u: &mut u1, v: &mut v1, p: &p, a, b });
                portable::axpy2(&mut u2, &mut v2, &p, a, b);
                assert_eq!((fbits(&u1), fbits(&v1)), (fbits(&u2), fbits(&v2)), "axpy2, n = {n}");

                for m in [1, 3, 4, 7, 9] {
                    let pt = g.fs(n * m);
                    let (u, v) = (g.fs(n), g.fs(n));
                    let (mut a1, mut b1, mut a2, mut b2) = (vec![0.0; m], vec![0.0; m], vec![1.0; m], vec![1.0; m]);
                    s.vectorize(avx2::Gemv2T { s, pt: &pt, u: &u, v: &v, a: &mut a1, b: &mut b1 });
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
