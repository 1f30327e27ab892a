//! Whether the hot loops run their AVX2 copies.
//!
//! The functions that carry a Newton iteration's arithmetic (the block factorization and
//! substitution, the Jacobian's jets in `point_derivs`, the local control search) are compiled
//! twice on x86-64: for the baseline target (SSE2) and with AVX2 enabled, and the AVX2 copy runs
//! when the CPU has it. The residual's duals (`rhs_at`) have no copy: there the AVX2 one was
//! slower (session 13: 1.4x a re-plan's median). The two copies perform the same IEEE operations in the same
//! order: their vectorized loops are element-wise, and Rust never fuses `a * b + c` into an FMA,
//! so the numbers are bit-identical (test `avx2_copies_are_bit_identical`); only the vector width
//! differs. Without `std` (no run-time detection) and off x86-64 the baseline copy runs.

use core::sync::atomic::{AtomicBool, Ordering};

static BASELINE_ONLY: AtomicBool = AtomicBool::new(false);

/// True when the AVX2 copies run: the CPU has AVX2 (detected at run time, `std` on x86-64)
/// and [`set_baseline_only`] has not turned them off.
#[inline]
pub fn use_avx2() -> bool {
    if BASELINE_ONLY.load(Ordering::Relaxed) {
        return false;
    }
    detected()
}

/// Runs the baseline copies only (`true`) or the AVX2 ones where the CPU has them (`false`, the
/// default): for comparisons and tests. Process-wide; the numbers do not change either way.
pub fn set_baseline_only(on: bool) {
    BASELINE_ONLY.store(on, Ordering::Relaxed);
}

#[cfg(all(feature = "std", target_arch = "x86_64"))]
#[inline]
fn detected() -> bool {
    std::is_x86_feature_detected!("avx2")
}

#[cfg(not(all(feature = "std", target_arch = "x86_64")))]
#[inline]
fn detected() -> bool {
    false
}

/// Defines `$name` as `$body` run through an AVX2 copy when [`use_avx2`] says so: the body
/// function must be `#[inline(always)]`, so that each copy compiles it for its own target.
macro_rules! avx2_copy {
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident [$($gen:tt)*] ($($arg:ident : $ty:ty),* $(,)?) -> $ret:ty
        = $body:ident [$($turbofish:tt)*]
    ) => {
        $(#[$meta])*
        $vis fn $name<$($gen)*>($($arg: $ty),*) -> $ret {
            #[cfg(all(feature = "std", target_arch = "x86_64"))]
            {
                #[target_feature(enable = "avx2")]
                unsafe fn avx2<$($gen)*>($($arg: $ty),*) -> $ret {
                    $body::<$($turbofish)*>($($arg),*)
                }
                if $crate::cpu::use_avx2() {
                    // SAFETY: the running CPU has AVX2 (`cpu::use_avx2`), the only requirement
                    // of a `target_feature` function.
                    return unsafe { avx2::<$($turbofish)*>($($arg),*) };
                }
            }
            $body::<$($turbofish)*>($($arg),*)
        }
    };
}
pub(crate) use avx2_copy;
