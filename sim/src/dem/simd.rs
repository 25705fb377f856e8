//! Runs a lane loop compiled for the widest SIMD of this CPU — AVX-512, AVX2 or the
//! baseline, chosen at run time. The loops (the contact force, the kick-drift) are written
//! over fixed-size lane arrays and marked `#[inline(always)]`; inlined into one of the
//! feature-enabled wrappers below, the compiler spreads them over that width. They use no
//! fused multiply-add, so every width rounds the same.

/// SIMD widths the loops are compiled for.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Simd {
    Avx512,
    Avx2,
    Baseline,
}

/// The widest SIMD of this CPU (the lane kernels' and [`super::aos_lanes::isa`]'s choice).
pub(super) fn simd_level() -> Simd {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return Simd::Avx512;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            return Simd::Avx2;
        }
    }
    Simd::Baseline
}

macro_rules! with_features {
    ($name:ident, $feat:literal) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feat)]
        unsafe fn $name<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
    };
}
with_features!(on_avx512, "avx512f");
with_features!(on_avx2, "avx2");

/// `f()`, compiled for the widest SIMD of this CPU (`f` should inline its lane loop).
#[inline(always)]
pub fn on_widest_simd<R>(f: impl FnOnce() -> R) -> R {
    match simd_level() {
        // SAFETY: the CPU has the feature (checked by `simd_level`).
        #[cfg(target_arch = "x86_64")]
        Simd::Avx512 => unsafe { on_avx512(f) },
        #[cfg(target_arch = "x86_64")]
        Simd::Avx2 => unsafe { on_avx2(f) },
        _ => f(),
    }
}
