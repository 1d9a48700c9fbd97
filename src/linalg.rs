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
