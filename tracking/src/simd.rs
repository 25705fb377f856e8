//! Runs a lane loop compiled for the widest SIMD of this CPU — AVX-512 F, AVX2 or the
//! baseline, chosen at run time. The loops (the template fit's 16-pixel lanes, the
//! candidates' per-pixel passes) are written over fixed-size arrays or plain rows and marked
//! `#[inline(always)]`; inlined into a wrapper below, the compiler spreads them over 512- or
//! 256-bit registers instead of the baseline's 128-bit ones (AVX2: the whole tracker 1.2×
//! faster on one thread here; AVX-512's sixteen-pixel lanes another 8 % of the detection). No
//! fused multiply-add is enabled, so every build rounds the same.

// The same body under two feature sets: each a separate build of `f`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn with_avx512<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn with_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// `f()`, compiled for the widest SIMD of this CPU. Pass an `#[inline(always)]` closure whose
/// lane loop is `#[inline(always)]` too: a closure left to the inliner was kept as a function
/// of its own, built for the baseline, and the template fit ran on 128-bit halves for weeks
/// unnoticed (its AVX2 wrapper held 13 instructions; with the attribute, 1.3× the tracker's
/// speed on one thread).
#[inline(always)]
pub fn on_widest_simd<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512 F (checked just above).
            return unsafe { with_avx512(f) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { with_avx2(f) };
        }
    }
    f()
}
