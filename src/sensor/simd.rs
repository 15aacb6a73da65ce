//! Runs a closure compiled for AVX2 where the CPU has it (x86-64), else as built.
//!
//! The crate is built for baseline x86-64 (SSE2). Hot pixel loops written to vectorise run 8
//! lanes wide when this wrapper inlines them into an AVX2 function. Rust never fuses a multiply
//! and an add on its own, so both builds do the same IEEE operations and give the same bits.

/// Calls `f`, through an AVX2 build when `allow` and the CPU supports it.
#[inline(always)]
pub(crate) fn with_avx2<R>(allow: bool, f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        if allow && std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, the only feature `avx2` is compiled for.
            return unsafe { avx2(f) };
        }
    }
    let _ = allow;
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}
