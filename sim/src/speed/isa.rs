//! The instruction-set levels the engine's vectorised loops are compiled for, and which
//! of them this CPU runs: the same arithmetic at several vector widths, picked at run
//! time so that one binary runs anywhere and uses the widest vectors it finds.

/// The instruction sets the vectorised loops are compiled for. Each runs the same Rust
/// arithmetic (Rust never fuses a multiply and an add unless told to, and roots and
/// divisions are correctly rounded at any width), so all give the same bits; wider
/// vectors do more of a loop's iterations per instruction (docs/PERFORMANCE.md, round f).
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
