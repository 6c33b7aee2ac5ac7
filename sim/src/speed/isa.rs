//! The instruction-set levels the engine's vectorised loops are compiled for, and which
//! of them this CPU runs: the same arithmetic at several vector widths, picked at run
//! time so that one binary runs anywhere and uses the widest vectors it finds.

/// The instruction sets the vectorised loops are compiled for. Each runs the same Rust
/// arithmetic (Rust never fuses a multiply and an add unless told to, and roots and
/// divisions are correctly rounded at any width), so all give the same bits; wider
/// vectors do more of a loop's iterations per instruction (docs/PERFORMANCE.md,
/// "Instruction-set dispatch").
/// Loops are compiled for each with `#[target_feature]` and picked per call with
/// [`Isa::detected`]; a level the CPU lacks falls back to the baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// What the build targets (SSE2 on x86-64): two f64 lanes.
    Baseline,
    /// Four f64 lanes.
    Avx2,
    /// Eight f64 lanes (AVX-512F).
    Avx512,
}

impl Isa {
    /// The widest this CPU runs, found once per process.
    pub fn detected() -> Isa {
        static ISA: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
        *ISA.get_or_init(|| Isa::available().last().copied().unwrap_or(Isa::Baseline))
    }

    /// Every level this CPU runs, narrowest first.
    pub fn available() -> Vec<Isa> {
        let mut v = vec![Isa::Baseline];
        if Isa::Avx2.supported() {
            v.push(Isa::Avx2);
        }
        if Isa::Avx512.supported() {
            v.push(Isa::Avx512);
        }
        v
    }

    /// Whether this CPU runs it.
    pub fn supported(self) -> bool {
        match self {
            Isa::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => std::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => std::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }
}

/// Defines `$name(isa, ...)`, which runs the `#[inline(always)]` function `$body`
/// compiled for instruction set `isa` (callers pass [`Isa::detected`]; a level the CPU
/// lacks runs the baseline), so that the loops it inlines are vectorised at that width;
/// the same bits at every width (see [`Isa`]).
///
/// [`Isa`]: crate::speed::isa::Isa
/// [`Isa::detected`]: crate::speed::isa::Isa::detected
macro_rules! widest {
    ($(#[$doc:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty = $body:path) => {
        $(#[$doc])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name(isa: $crate::speed::isa::Isa, $($arg: $ty),*) -> $ret {
            /// The body compiled for AVX-512F; unsafe only because it must not run on
            /// a CPU without it.
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx512f")]
            #[allow(unsafe_code, clippy::too_many_arguments)]
            unsafe fn avx512($($arg: $ty),*) -> $ret {
                $body($($arg),*)
            }
            /// The body compiled for AVX2; unsafe only because it must not run on a
            /// CPU without it.
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            #[allow(unsafe_code, clippy::too_many_arguments)]
            unsafe fn avx2($($arg: $ty),*) -> $ret {
                $body($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            match isa {
                $crate::speed::isa::Isa::Avx512 if isa.supported() => {
                    // SAFETY: the CPU has AVX-512F, checked by `supported` just above.
                    #[allow(unsafe_code)]
                    return unsafe { avx512($($arg),*) };
                }
                $crate::speed::isa::Isa::Avx2 if isa.supported() => {
                    // SAFETY: the CPU has AVX2, checked by `supported` just above.
                    #[allow(unsafe_code)]
                    return unsafe { avx2($($arg),*) };
                }
                _ => {}
            }
            let _ = isa;
            $body($($arg),*)
        }
    };
}
pub(crate) use widest;
