//! Runs a lane loop compiled for AVX2 when the CPU has it. The loop (the template fit's
//! 8-pixel lanes) is written over fixed-size arrays and marked
//! `#[inline(always)]`; inlined into the AVX2 wrapper below, the compiler spreads it over
//! 256-bit registers instead of the baseline's two 128-bit halves (the whole tracker ran
//! 1.2× faster on one thread here). No fused multiply-add is enabled, so both builds round the same.

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn with_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// `f()`, compiled for AVX2 where the CPU has it. Pass an `#[inline(always)]` closure whose
/// lane loop is `#[inline(always)]` too: a closure left to the inliner was kept as a function
/// of its own, built for the baseline, and the template fit ran on 128-bit halves for weeks
/// unnoticed (its AVX2 wrapper held 13 instructions; with the attribute, 1.3× the tracker's
/// speed on one thread).
#[inline(always)]
pub fn on_avx2<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { with_avx2(f) };
    }
    f()
}
