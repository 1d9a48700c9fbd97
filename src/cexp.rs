//! The complex exponential `e^{λτ}` of the closed-form solution, written
//! out: a scenario evaluates it for every eigenvalue at ~700 times τ
//! (polishing peaks, event roots, segment ends), and glibc's `sincos` takes
//! ~137 instructions per call at the arguments we meet (|ωτ| of 10 to 10⁵ rad
//! go through its slow reduction path), its `exp` ~51 (the measured gain is
//! in docs/dev/perf-log.md, "Kernels: measured reasons").
//!
//! Both use the textbook reduction (Muller, *Elementary Functions*, 3rd ed.,
//! ch. 11): `exp` by `x = k ln 2 + r`, `|r| ≤ ln 2 / 2`, and `sin`/`cos` by
//! Cody–Waite, `y = k π/2 + r`, `|r| ≤ π/4`, with π/2 split in three parts
//! of which the first two have 33 significant bits, so that `k·P1`, `k·P2`
//! are exact for `|k| < 2²⁰`. The kernels are Taylor polynomials carried
//! until the next term is below 1e-17 of the result on the reduced range.
//! Measured against glibc on 10⁶ arguments (`tests` below): within 2 ulp
//! for `exp` and within 2.3e-16 (absolute) for `sin`, `cos` up to 10⁶ rad.
//! That is far inside what the arguments themselves carry: `ω τ` at
//! 10⁴ rad is already uncertain by ~1e-12 rad from rounding τ and ω.
//! Outside the reduced ranges (|y| > 10⁶, x below −708 or above 709, NaN)
//! they call the standard library.

use faer::c64;

/// 1.5 × 2⁵²: `(x + S) − S` rounds `x` to the nearest integer for |x| < 2⁵¹,
/// without a call to `round` (which is a libm call on baseline x86-64).
const SHIFTER: f64 = 6_755_399_441_055_744.0;

/// ln 2 split so that `k · LN2_HI` is exact for |k| < 2¹¹ (32 significant bits).
const LN2_HI: f64 = 0.693_147_180_601_954_5;
/// ln 2 − LN2_HI.
const LN2_LO: f64 = -4.200_915_072_681_084_6e-11;

/// π/2 in three parts, the first two with 33 significant bits.
const PIO2_1: f64 = 1.570_796_326_734_125_6;
const PIO2_2: f64 = 6.077_100_506_303_966e-11;
const PIO2_3: f64 = 2.022_266_248_795_950_6e-21;

/// 1/n! for n = 0..=18.
const INV_FACT: [f64; 19] = [
    1.0,
    1.0,
    0.5,
    0.166_666_666_666_666_66,
    0.041_666_666_666_666_664,
    0.008_333_333_333_333_333,
    0.001_388_888_888_888_889,
    0.000_198_412_698_412_698_4,
    2.480_158_730_158_73e-5,
    2.755_731_922_398_589_3e-6,
    2.755_731_922_398_589e-7,
    2.505_210_838_544_172e-8,
    2.087_675_698_786_81e-9,
    1.605_904_383_682_161_3e-10,
    1.147_074_559_772_972_5e-11,
    7.647_163_731_819_816e-13,
    4.779_477_332_387_385e-14,
    2.811_457_254_345_520_6e-15,
    1.561_920_696_858_622_5e-16,
];

/// `e^x`.
#[inline]
pub fn exp(x: f64) -> f64 {
    if !exp_in_range(x) {
        return x.exp();
    }
    exp_core(x)
}

/// Whether [`exp_core`] applies (false for NaN).
#[inline]
fn exp_in_range(x: f64) -> bool {
    (-708.0..=709.0).contains(&x)
}

/// `e^x` for x in −708..=709, without a branch (so that a loop of it has none).
#[inline]
fn exp_core(x: f64) -> f64 {
    let t = x * std::f64::consts::LOG2_E + SHIFTER;
    let kf = t - SHIFTER;
    // t = SHIFTER + k exactly, so its bits are SHIFTER's plus k.
    let k = t.to_bits().wrapping_sub(SHIFTER.to_bits());
    let r = (x - kf * LN2_HI) - kf * LN2_LO;
    // Taylor through r¹³: the next term is < 5e-18 at |r| = 0.347.
    let f = &INV_FACT;
    let p = f[9] + r * (f[10] + r * (f[11] + r * (f[12] + r * f[13])));
    let p = f[5] + r * (f[6] + r * (f[7] + r * (f[8] + r * p)));
    let p = f[0] + r * (f[1] + r * (f[2] + r * (f[3] + r * (f[4] + r * p))));
    // 2^k for k in −1021..=1023 (the range above keeps it normal).
    p * f64::from_bits(k.wrapping_add(1023) << 52)
}

/// `(sin y, cos y)`.
#[inline]
pub fn sin_cos(y: f64) -> (f64, f64) {
    if !sin_cos_in_range(y) {
        return y.sin_cos();
    }
    sin_cos_core(y)
}

/// Whether [`sin_cos_core`] applies (false for NaN).
#[inline]
fn sin_cos_in_range(y: f64) -> bool {
    y.abs() <= 1e6
}

/// `(sin y, cos y)` for |y| ≤ 10⁶, branch-free.
#[inline]
fn sin_cos_core(y: f64) -> (f64, f64) {
    let t = y * std::f64::consts::FRAC_2_PI + SHIFTER;
    let kf = t - SHIFTER;
    let k = t.to_bits().wrapping_sub(SHIFTER.to_bits());
    let r = ((y - kf * PIO2_1) - kf * PIO2_2) - kf * PIO2_3;
    let s = r * r;
    let f = &INV_FACT;
    // sin r = r (1 − r²/3! + … + r¹⁶/17!), cos r = 1 − r²/2! + … + r¹⁸/18!:
    // the next terms are < 1e-19 at |r| = π/4.
    let ps = f[11] - s * (f[13] - s * (f[15] - s * f[17]));
    let ps = f[3] - s * (f[5] - s * (f[7] - s * (f[9] - s * ps)));
    let sin = r - r * s * ps;
    let pc = f[10] - s * (f[12] - s * (f[14] - s * (f[16] - s * f[18])));
    let pc = f[2] - s * (f[4] - s * (f[6] - s * (f[8] - s * pc)));
    let cos = 1.0 - s * pc;
    // Quadrant k mod 4: (sin, cos), (cos, −sin), (−sin, −cos), (−cos, sin),
    // by bit masks rather than a branch.
    let odd = 0u64.wrapping_sub(k & 1);
    let (sb, cb) = (sin.to_bits(), cos.to_bits());
    let (s0, c0) = ((sb & !odd) | (cb & odd), (cb & !odd) | (sb & odd));
    let sign_s = (k & 2) << 62;
    let sign_c = (k.wrapping_add(1) & 2) << 62;
    (f64::from_bits(s0 ^ sign_s), f64::from_bits(c0 ^ sign_c))
}

/// `e^z` for complex `z`.
#[inline]
pub fn cexp(z: c64) -> c64 {
    let m = exp(z.re);
    let (s, c) = sin_cos(z.im);
    c64::new(m * c, m * s)
}

/// `out_j = e^{λ_j τ}` for all j (`out` at least as long as `lam`): one
/// loop without branches when every argument is in range, so that the
/// terms' independent chains overlap (with the same results to the bit as
/// a loop of [`cexp`]).
pub fn cexp_all(lam: &[c64], tau: f64, out: &mut [c64]) {
    #[cfg(target_arch = "x86_64")]
    if let Some(s) = crate::simd::avx2() {
        return s.vectorize(avx2::CexpAll { s, lam, tau, out });
    }
    cexp_all_portable(lam, tau, out)
}

/// [`cexp_all`]'s reference form.
fn cexp_all_portable(lam: &[c64], tau: f64, out: &mut [c64]) {
    let ok = lam.iter().all(|l| exp_in_range(l.re * tau) & sin_cos_in_range(l.im * tau));
    if ok {
        for (o, l) in out.iter_mut().zip(lam) {
            let z = l * tau;
            let m = exp_core(z.re);
            let (s, c) = sin_cos_core(z.im);
            *o = c64::new(m * c, m * s);
        }
    } else {
        for (o, l) in out.iter_mut().zip(lam) {
            *o = cexp(l * tau);
        }
    }
}

/// [`cexp_all`] four terms at a time: [`exp_core`] and [`sin_cos_core`]
/// lane by lane, operation for operation (the integer steps on the same
/// bits), so every term is the scalar one to the bit. A group of four with
/// an argument out of range takes [`cexp`] (which is `exp_core` and
/// `sin_cos_core` for the terms in range), so the result does not depend on
/// which terms share a group. The intrinsics are those of pulp's safe
/// `x86::V3` token, as in `crate::simd`.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::*;
    use pulp::core_arch::x86::Avx;
    use pulp::x86::V3;
    use pulp::{as_arrays, as_arrays_mut, cast};
    use std::arch::x86_64::{__m256d, _CMP_GE_OQ, _CMP_LE_OQ};

    /// [`cexp_all`]'s call as a value that `V3::vectorize` runs, its
    /// `call` inlined there with the features on (a closure's body may be
    /// compiled apart, without them: see `crate::simd`).
    pub struct CexpAll<'a> {
        pub s: V3,
        pub lam: &'a [c64],
        pub tau: f64,
        pub out: &'a mut [c64],
    }

    impl pulp::NullaryFnOnce for CexpAll<'_> {
        type Output = ();
        #[inline(always)]
        fn call(self) {
            cexp_all(self.s, self.lam, self.tau, self.out)
        }
    }

    /// Compiled inside `V3::vectorize` (hence `inline(always)`).
    #[inline(always)]
    pub fn cexp_all(s: V3, lam: &[c64], tau: f64, out: &mut [c64]) {
        let (v, v2) = (s.avx, s.avx2);
        let n = lam.len().min(out.len());
        let (lam, out) = (&lam[..n], &mut out[..n]);
        // Functions rather than closures: a closure is compiled without the
        // token's features, and its intrinsics would be calls.
        #[inline(always)]
        fn f(v: Avx, i: usize) -> __m256d {
            v._mm256_set1_pd(INV_FACT[i])
        }
        #[inline(always)]
        fn add(v: Avx, a: __m256d, b: __m256d) -> __m256d {
            v._mm256_add_pd(a, b)
        }
        #[inline(always)]
        fn sub(v: Avx, a: __m256d, b: __m256d) -> __m256d {
            v._mm256_sub_pd(a, b)
        }
        #[inline(always)]
        fn mul(v: Avx, a: __m256d, b: __m256d) -> __m256d {
            v._mm256_mul_pd(a, b)
        }
        let tv = v._mm256_set1_pd(tau);
        let shifter = v._mm256_set1_pd(SHIFTER);
        let shifter_bits = v._mm256_set1_epi64x(SHIFTER.to_bits() as i64);
        let one_i = v._mm256_set1_epi64x(1);
        let two_i = v._mm256_set1_epi64x(2);
        let ((l4, lr), (o4, or)) = (as_arrays::<4, _>(lam), as_arrays_mut::<4, _>(out));
        for (lq, oq) in l4.iter().zip(o4.iter_mut()) {
            let [a, b]: [__m256d; 2] = cast(*lq);
            // Terms in lane order 0, 2, 1, 3.
            let x = mul(v, v._mm256_unpacklo_pd(a, b), tv);
            let y = mul(v, v._mm256_unpackhi_pd(a, b), tv);
            let in_x = v._mm256_and_pd(
                v._mm256_cmp_pd::<_CMP_GE_OQ>(x, v._mm256_set1_pd(-708.0)),
                v._mm256_cmp_pd::<_CMP_LE_OQ>(x, v._mm256_set1_pd(709.0)),
            );
            let ay = v._mm256_andnot_pd(v._mm256_set1_pd(-0.0), y);
            let in_y = v._mm256_cmp_pd::<_CMP_LE_OQ>(ay, v._mm256_set1_pd(1e6));
            if v._mm256_movemask_pd(v._mm256_and_pd(in_x, in_y)) != 0b1111 {
                for (o, l) in oq.iter_mut().zip(lq) {
                    *o = cexp(l * tau);
                }
                continue;
            }
            // exp_core.
            let t = add(v, mul(v, x, v._mm256_set1_pd(std::f64::consts::LOG2_E)), shifter);
            let kf = sub(v, t, shifter);
            let k = v2._mm256_sub_epi64(v._mm256_castpd_si256(t), shifter_bits);
            let r = sub(v, sub(v, x, mul(v, kf, v._mm256_set1_pd(LN2_HI))), mul(v, kf, v._mm256_set1_pd(LN2_LO)));
            let pe = add(
                v,
                f(v, 9),
                mul(
                    v,
                    r,
                    add(v, f(v, 10), mul(v, r, add(v, f(v, 11), mul(v, r, add(v, f(v, 12), mul(v, r, f(v, 13))))))),
                ),
            );
            let pe = add(
                v,
                f(v, 5),
                mul(v, r, add(v, f(v, 6), mul(v, r, add(v, f(v, 7), mul(v, r, add(v, f(v, 8), mul(v, r, pe))))))),
            );
            let pe = add(
                v,
                f(v, 0),
                mul(
                    v,
                    r,
                    add(
                        v,
                        f(v, 1),
                        mul(
                            v,
                            r,
                            add(v, f(v, 2), mul(v, r, add(v, f(v, 3), mul(v, r, add(v, f(v, 4), mul(v, r, pe)))))),
                        ),
                    ),
                ),
            );
            let scale =
                v._mm256_castsi256_pd(v2._mm256_slli_epi64::<52>(v2._mm256_add_epi64(k, v._mm256_set1_epi64x(1023))));
            let m = mul(v, pe, scale);
            // sin_cos_core.
            let t = add(v, mul(v, y, v._mm256_set1_pd(std::f64::consts::FRAC_2_PI)), shifter);
            let kf = sub(v, t, shifter);
            let k = v2._mm256_sub_epi64(v._mm256_castpd_si256(t), shifter_bits);
            let r = sub(
                v,
                sub(v, sub(v, y, mul(v, kf, v._mm256_set1_pd(PIO2_1))), mul(v, kf, v._mm256_set1_pd(PIO2_2))),
                mul(v, kf, v._mm256_set1_pd(PIO2_3)),
            );
            let s = mul(v, r, r);
            let ps = sub(v, f(v, 11), mul(v, s, sub(v, f(v, 13), mul(v, s, sub(v, f(v, 15), mul(v, s, f(v, 17)))))));
            let ps = sub(
                v,
                f(v, 3),
                mul(v, s, sub(v, f(v, 5), mul(v, s, sub(v, f(v, 7), mul(v, s, sub(v, f(v, 9), mul(v, s, ps))))))),
            );
            let sin = sub(v, r, mul(v, mul(v, r, s), ps));
            let pc = sub(
                v,
                f(v, 10),
                mul(
                    v,
                    s,
                    sub(v, f(v, 12), mul(v, s, sub(v, f(v, 14), mul(v, s, sub(v, f(v, 16), mul(v, s, f(v, 18))))))),
                ),
            );
            let pc = sub(
                v,
                f(v, 2),
                mul(v, s, sub(v, f(v, 4), mul(v, s, sub(v, f(v, 6), mul(v, s, sub(v, f(v, 8), mul(v, s, pc))))))),
            );
            let cos = sub(v, v._mm256_set1_pd(1.0), mul(v, s, pc));
            let odd = v2._mm256_sub_epi64(v._mm256_setzero_si256(), v2._mm256_and_si256(k, one_i));
            let (sb, cb) = (v._mm256_castpd_si256(sin), v._mm256_castpd_si256(cos));
            let s0 = v2._mm256_or_si256(v2._mm256_andnot_si256(odd, sb), v2._mm256_and_si256(cb, odd));
            let c0 = v2._mm256_or_si256(v2._mm256_andnot_si256(odd, cb), v2._mm256_and_si256(sb, odd));
            let sign_s = v2._mm256_slli_epi64::<62>(v2._mm256_and_si256(k, two_i));
            let sign_c = v2._mm256_slli_epi64::<62>(v2._mm256_and_si256(v2._mm256_add_epi64(k, one_i), two_i));
            let sv = v._mm256_castsi256_pd(v2._mm256_xor_si256(s0, sign_s));
            let cv = v._mm256_castsi256_pd(v2._mm256_xor_si256(c0, sign_c));
            let (re, im) = (mul(v, m, cv), mul(v, m, sv));
            *oq = cast([v._mm256_unpacklo_pd(re, im), v._mm256_unpackhi_pd(re, im)]);
        }
        // The last terms as the portable form would: in range, the cores; else `cexp`.
        let rest_ok = lr.iter().all(|l| exp_in_range(l.re * tau) & sin_cos_in_range(l.im * tau));
        for (o, l) in or.iter_mut().zip(lr) {
            let z = l * tau;
            *o = if rest_ok {
                let m = exp_core(z.re);
                let (s, c) = sin_cos_core(z.im);
                c64::new(m * c, m * s)
            } else {
                cexp(z)
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::linalg::tests::Lcg;

    fn ulps(a: f64, b: f64) -> f64 {
        (a - b).abs() / (b.abs() * f64::EPSILON)
    }

    #[test]
    fn exp_agrees_with_libm_within_two_ulp() {
        let mut rng = Lcg(3);
        let mut worst = 0.0f64;
        for i in 0..1_000_000 {
            // Log-uniform magnitudes from 1e-12 to 708, both signs.
            let mag = 10f64.powf(-12.0 + 14.85 * rng.unit());
            let x = if i % 2 == 0 { -mag } else { mag.min(709.0) };
            worst = worst.max(ulps(exp(x), x.exp()));
        }
        assert!(worst <= 2.0, "worst {worst} ulp");
        for x in [0.0, -0.0, -745.0, -800.0, 710.0, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(exp(x), x.exp(), "x = {x}");
        }
        assert!(exp(f64::NAN).is_nan());
    }

    #[test]
    fn sin_cos_agree_with_libm_up_to_a_million_radians() {
        let mut rng = Lcg(5);
        let mut worst = 0.0f64;
        for i in 0..1_000_000 {
            let mag = 10f64.powf(-10.0 + 16.0 * rng.unit());
            let y = if i % 2 == 0 { -mag } else { mag };
            let ((s, c), (s0, c0)) = (sin_cos(y), y.sin_cos());
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
        }
        assert!(worst <= 2.3e-16, "worst {worst:e}");
        // Near multiples of π/2, where the reduction cancels most digits.
        for k in [1.0, 2.0, 3.0, 4.0, 1e3, 12345.0, 6e5] {
            let y = k * std::f64::consts::FRAC_PI_2;
            let ((s, c), (s0, c0)) = (sin_cos(y), y.sin_cos());
            assert!((s - s0).abs() <= 2.3e-16 && (c - c0).abs() <= 2.3e-16, "y = {y}: {s} {c} vs {s0} {c0}");
        }
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        assert_eq!(sin_cos(2e6), 2e6f64.sin_cos());
        assert!(sin_cos(f64::NAN).0.is_nan());
    }

    #[test]
    fn all_exponentials_at_once_are_the_single_ones() {
        let mut rng = Lcg(9);
        let lam: Vec<c64> = (0..37).map(|_| c64::new(-50.0 * rng.unit(), 5000.0 * (rng.unit() - 0.5))).collect();
        for tau in [0.0, 1e-3, 0.37, 5.0, 30.0, 1e3] {
            let mut out = vec![c64::new(0.0, 0.0); lam.len()];
            cexp_all(&lam, tau, &mut out);
            for (o, l) in out.iter().zip(&lam) {
                assert_eq!(*o, cexp(l * tau), "τ = {tau}, λ = {l}");
            }
        }
    }

    #[test]
    fn the_vector_form_is_the_portable_one_to_the_bit() {
        // Every length to 41 (all remainders), with terms out of the cores'
        // ranges (huge growth, huge phase, NaN) mixed in at some lengths.
        let mut rng = Lcg(11);
        for n in 0..=41usize {
            let mut lam: Vec<c64> =
                (0..n).map(|_| c64::new(-80.0 * rng.unit(), 40000.0 * (rng.unit() - 0.5))).collect();
            if n % 5 == 3 {
                lam[n / 2] = c64::new(900.0, 1.0);
            }
            if n % 7 == 4 {
                lam[n - 1] = c64::new(-1.0, 3e6);
            }
            if n == 9 {
                lam[2] = c64::new(f64::NAN, 1.0);
            }
            for tau in [0.0, 1e-3, 0.37, 5.0, 30.0] {
                let (mut a, mut b) = (vec![c64::new(0.0, 0.0); n], vec![c64::new(0.0, 0.0); n]);
                cexp_all(&lam, tau, &mut a);
                cexp_all_portable(&lam, tau, &mut b);
                for k in 0..n {
                    let (x, y) = (a[k], b[k]);
                    assert!(
                        x.re.to_bits() == y.re.to_bits() && x.im.to_bits() == y.im.to_bits()
                            || (x.re.is_nan() && y.re.is_nan()),
                        "n = {n}, τ = {tau}, term {k}: {x} vs {y}"
                    );
                }
            }
        }
    }

    #[test]
    fn complex_exponential_of_a_damped_mode() {
        let z = c64::new(-0.37, 123.4);
        let (a, b) = (cexp(z), z.exp());
        assert!((a - b).norm() <= 4e-16 * b.norm(), "{a} vs {b}");
    }
}
