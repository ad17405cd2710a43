//! The instruction set the hot loops run with, chosen once at run time.
//!
//! The release build targets baseline x86-64 (SSE2), so that the binary runs on any user's
//! machine; the kernels of the step are also compiled for AVX2 + FMA and taken where the
//! processor has them (wider registers: four of a batch's lanes per instruction where the
//! compiler packs them, and three-operand instructions that save the copies SSE2 needs).
//! Both give the same bits: Rust never fuses `a * b + c` on its own (only `mul_add` does, and
//! the kernels do not call it), square roots and divisions are exactly rounded in either
//! set, and library calls (powf, cbrt) are the same code; `tests/isa.rs` checks it.

use std::sync::atomic::{AtomicU8, Ordering};

const UNKNOWN: u8 = 0;
const BASELINE: u8 = 1;
const AVX2: u8 = 2;

static LEVEL: AtomicU8 = AtomicU8::new(UNKNOWN);

/// Whether the kernels take their AVX2 + FMA versions.
#[inline]
pub(crate) fn avx2() -> bool {
    match LEVEL.load(Ordering::Relaxed) {
        UNKNOWN => {
            let level = if detected() { AVX2 } else { BASELINE };
            LEVEL.store(level, Ordering::Relaxed);
            level == AVX2
        }
        level => level == AVX2,
    }
}

#[cfg(target_arch = "x86_64")]
fn detected() -> bool {
    !std::env::var_os("DEM_BASELINE_ISA").is_some_and(|v| !v.is_empty() && v != "0")
        && std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
}

#[cfg(not(target_arch = "x86_64"))]
fn detected() -> bool {
    false
}

/// Makes the kernels take (`true`) their baseline versions from now on, or the best the
/// processor has (`false`). For tests and benchmarks that compare the two; the setting is
/// process-wide. (The environment variable `DEM_BASELINE_ISA`, set to other than "" or
/// "0", does the same from the start.)
pub fn force_baseline(baseline: bool) {
    LEVEL.store(if baseline || !detected() { BASELINE } else { AVX2 }, Ordering::Relaxed);
}

/// Whether the kernels now run their AVX2 + FMA versions (for reports).
pub fn name() -> &'static str {
    if avx2() { "avx2+fma" } else { "x86-64 baseline" }
}

/// Runs `f` (an `#[inline(always)]` closure) compiled for AVX2 + FMA where [`avx2`] says
/// so: the closure's body is inlined into two callers, one built for each set. For the
/// kernels whose generics the [`multiversion`] macro does not take (const parameters,
/// closures over a pass's captures).
#[inline(always)]
pub(crate) fn wide<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx2,fma")]
        fn with_avx2<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        if avx2() {
            // SAFETY: `avx2()` checked that this processor has AVX2 and FMA.
            return unsafe { with_avx2(f) };
        }
    }
    f()
}

/// Defines `$name` calling `$body` (a generic `#[inline(always)]` fn with the same
/// parameters), through a copy of it compiled for AVX2 + FMA where [`avx2`] says so.
macro_rules! multiversion {
    ($(#[$m:meta])* $vis:vis fn $name:ident < $($g:ident : $b:path),* > ( $($a:ident : $t:ty),* $(,)? ) => $body:ident) => {
        $(#[$m])*
        $vis fn $name<$($g: $b),*>($($a: $t),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2,fma")]
                fn wide<$($g: $b),*>($($a: $t),*) {
                    $body::<$($g),*>($($a),*)
                }
                if $crate::isa::avx2() {
                    // SAFETY: `avx2()` checked that this processor has AVX2 and FMA.
                    return unsafe { wide::<$($g),*>($($a),*) };
                }
            }
            $body::<$($g),*>($($a),*)
        }
    };
}
pub(crate) use multiversion;
