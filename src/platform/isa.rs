//! The instruction set the hot code runs with, chosen once at run time.
//!
//! The default build targets every x86-64 processor (and aarch64 with NEON). On an
//! x86-64 processor with the x86-64-v3 extensions (AVX2, FMA, BMI1/2, ...) the walks, the
//! range search and the small scenes' packet tests run in copies compiled for them:
//! [`dispatch`] runs a closure either in a function compiled with those extensions
//! enabled (where everything the closure inlines is compiled for them) or as it is. Both
//! copies compute the same floating-point operations in the same order (Rust never
//! contracts `a * b + c` into a fused multiply-add), so the images are bit-identical
//! whichever runs; `tests/golden.rs` renders every case both ways.
//!
//! The processor is asked once (`is_x86_feature_detected!`, cached); [`select`] may
//! narrow the choice to [`Isa::Baseline`] (tests, and checks of the portable code), and so
//! may the environment variable `WELD_ISA=baseline` (any other value, or none, leaves the
//! detected choice).

use std::sync::atomic::{AtomicU8, Ordering};

/// An instruction set the hot code can be compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// What the build targets (x86-64's SSE2; aarch64's NEON).
    Baseline,
    /// x86-64-v3: AVX, AVX2, FMA, BMI1, BMI2, LZCNT, MOVBE, F16C on top of x86-64-v2.
    X86_64V3,
}

impl Isa {
    /// The best instruction set this processor runs.
    pub fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            let v3 = std::arch::is_x86_feature_detected!("avx")
                && std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
                && std::arch::is_x86_feature_detected!("bmi1")
                && std::arch::is_x86_feature_detected!("bmi2")
                && std::arch::is_x86_feature_detected!("lzcnt")
                && std::arch::is_x86_feature_detected!("movbe")
                && std::arch::is_x86_feature_detected!("f16c")
                && std::arch::is_x86_feature_detected!("popcnt")
                && std::arch::is_x86_feature_detected!("sse4.2")
                && std::arch::is_x86_feature_detected!("sse4.1")
                && std::arch::is_x86_feature_detected!("ssse3")
                && std::arch::is_x86_feature_detected!("sse3");
            if v3 {
                return Isa::X86_64V3;
            }
        }
        Isa::Baseline
    }

    /// Name as `weld bench` prints it.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Baseline => "baseline",
            Isa::X86_64V3 => "x86-64-v3",
        }
    }
}

const UNSET: u8 = 0;
const BASELINE: u8 = 1;
const V3: u8 = 2;

/// The selected instruction set ([`UNSET`] until first asked).
static SELECTED: AtomicU8 = AtomicU8::new(UNSET);

/// The instruction set the hot code runs with: [`Isa::detect`] unless [`select`] chose
/// otherwise. One relaxed load after the first call.
#[inline(always)]
pub fn selected() -> Isa {
    match SELECTED.load(Ordering::Relaxed) {
        BASELINE => Isa::Baseline,
        V3 => Isa::X86_64V3,
        _ => select_detected(),
    }
}

#[cold]
fn select_detected() -> Isa {
    let asked = match std::env::var("WELD_ISA").as_deref() {
        Ok("baseline") => Isa::Baseline,
        _ => Isa::detect(),
    };
    select(asked)
}

/// Runs the hot code with `isa` from now on (every thread), or with the detected one if
/// the processor lacks `isa`. Returns what is selected.
pub fn select(isa: Isa) -> Isa {
    let isa = match (isa, Isa::detect()) {
        (Isa::X86_64V3, Isa::Baseline) => Isa::Baseline,
        _ => isa,
    };
    let code = match isa {
        Isa::Baseline => BASELINE,
        Isa::X86_64V3 => V3,
    };
    SELECTED.store(code, Ordering::Relaxed);
    isa
}

/// Whether the hot code runs with x86-64-v3: where the build enables its extensions a
/// constant `true`, otherwise [`selected`]. For kernels that exist as a vector version
/// (`#[target_feature]`) and a scalar twin.
#[inline(always)]
pub fn has_x86_64_v3() -> bool {
    cfg!(all(
        target_arch = "x86_64",
        target_feature = "avx2",
        target_feature = "fma",
        target_feature = "bmi1",
        target_feature = "bmi2",
        target_feature = "lzcnt",
        target_feature = "movbe",
        target_feature = "f16c"
    )) || selected() == Isa::X86_64V3
}

/// Runs `f` in the copy for the selected instruction set. Mark the closure
/// `#[inline(always)]` and call `#[inline(always)]` code from it: what is inlined into the
/// x86-64-v3 copy is compiled for x86-64-v3; calls that stay calls run the baseline code.
#[inline(always)]
pub fn dispatch<R>(f: impl FnOnce() -> R) -> R {
    match selected() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `selected` is x86-64-v3 only where `Isa::detect` found every extension
        // that `in_x86_64_v3` enables.
        Isa::X86_64V3 => unsafe { in_x86_64_v3(f) },
        _ => f(),
    }
}

/// `f()`, compiled with the x86-64-v3 extensions.
///
/// # Safety
/// The processor must have every extension enabled here.
#[cfg(target_arch = "x86_64")]
#[target_feature(
    enable = "avx,avx2,fma,bmi1,bmi2,lzcnt,movbe,f16c,popcnt,sse4.2,sse4.1,ssse3,sse3"
)]
unsafe fn in_x86_64_v3<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dispatch_runs_the_closure_whatever_is_selected() {
        let before = selected();
        for isa in [Isa::Baseline, Isa::X86_64V3] {
            let got = select(isa);
            assert!(got == isa || got == Isa::Baseline);
            assert_eq!(selected(), got);
            let x = dispatch(
                #[inline(always)]
                || (1..=10u32).map(|i| i as f32 * 0.5).sum::<f32>(),
            );
            assert_eq!(x, 27.5);
        }
        select(before);
    }
}
