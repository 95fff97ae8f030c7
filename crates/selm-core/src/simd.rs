//! Runtime choice of the instruction set for the hot loops (the fused Fourier pass and its
//! normals). The loops are written once as plain lane-wise arithmetic on fixed-size arrays
//! and compiled three times: for AVX-512, for AVX2 (both with FMA) and for the baseline
//! target; the widest the CPU has is picked at run time. Fused multiply-adds are written
//! explicitly (`mul_add`, a single rounding on every target: an instruction where the CPU
//! has one, libm's exact `fma` otherwise) and never formed by the compiler, so the three
//! builds perform the same IEEE operations and give identical bits: results depend on the
//! machine's vector width no more than on its thread count.

use std::sync::atomic::{AtomicU8, Ordering};

/// The instruction sets a hot loop is compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    Avx512,
    Avx2,
    Baseline,
}

static FORCED: AtomicU8 = AtomicU8::new(0);

/// Makes the hot loops use `isa` (if the CPU has it; `None` returns to the widest). For
/// tests and benchmarks that compare the builds: every build gives the same bits, so
/// switching while other work runs changes only its speed.
#[cfg_attr(not(test), allow(dead_code))]
pub fn force_isa(isa: Option<Isa>) {
    let code = match isa {
        None => 0,
        Some(Isa::Avx512) => 1,
        Some(Isa::Avx2) => 2,
        Some(Isa::Baseline) => 3,
    };
    FORCED.store(code, Ordering::Relaxed);
}

/// The instruction set the hot loops use: the widest this CPU supports (the detection is
/// cached by std), or a narrower one chosen by [`force_isa`].
#[inline]
pub fn isa() -> Isa {
    let widest = widest();
    match (FORCED.load(Ordering::Relaxed), widest) {
        (2, Isa::Avx512) => Isa::Avx2,
        (3, _) => Isa::Baseline,
        _ => widest,
    }
}

#[inline]
fn widest() -> Isa {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512dq")
            && std::arch::is_x86_feature_detected!("avx512vl")
        {
            return Isa::Avx512;
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return Isa::Avx2;
        }
    }
    Isa::Baseline
}

/// `multiversion!(fn name(args) -> R { body })` defines `name` as a dispatcher over
/// [`isa`] and the body compiled once per instruction set (`#[inline(always)]` helpers
/// called from the body are compiled into each version).
macro_rules! multiversion {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$m])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn body($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
            unsafe fn avx512($($arg: $ty),*) $(-> $ret)? { body($($arg),*) }
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2,fma")]
            unsafe fn avx2($($arg: $ty),*) $(-> $ret)? { body($($arg),*) }
            match $crate::simd::isa() {
                // SAFETY: isa() reported the features these versions are compiled for.
                #[cfg(target_arch = "x86_64")]
                $crate::simd::Isa::Avx512 => unsafe { avx512($($arg),*) },
                #[cfg(target_arch = "x86_64")]
                $crate::simd::Isa::Avx2 => unsafe { avx2($($arg),*) },
                _ => body($($arg),*),
            }
        }
    };
}
pub(crate) use multiversion;
