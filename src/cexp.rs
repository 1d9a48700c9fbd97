//! The complex exponential `e^{λτ}` of the closed-form solution, written
//! out: a scenario evaluates it for every eigenvalue at ~700 times τ
//! (polishing peaks, event roots, segment ends), and glibc's `sincos` takes
//! ~137 instructions per call at the arguments we meet (|ωτ| of 10 to 10⁵ rad
//! go through its slow reduction path), its `exp` ~51; together they were
//! 12 % of a sweep's instructions.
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
/// terms' independent chains overlap (3 % fewer instructions of a sweep than
/// a loop of [`cexp`], with the same results to the bit).
pub fn cexp_all(lam: &[c64], tau: f64, out: &mut [c64]) {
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
    fn complex_exponential_of_a_damped_mode() {
        let z = c64::new(-0.37, 123.4);
        let (a, b) = (cexp(z), z.exp());
        assert!((a - b).norm() <= 4e-16 * b.norm(), "{a} vs {b}");
    }
}
