//! The instruction sets the bond loop can run on, found at run time.
//!
//! Every path gives the same bits: each lane does the same IEEE-754 adds, multiplies,
//! divides and square roots in the same order (no fused multiply-add), and the lanes are
//! summed in one fixed tree. Snapshots and checkpoints therefore hold from one machine to
//! another.

use std::fmt;
use std::str::FromStr;

/// A code path of the PMB bond loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Isa {
    /// Plain Rust, for any CPU; the reference every other path matches bit for bit.
    #[default]
    Portable,
    /// x86-64 AVX2: two 4-lane vectors per group of 8 bonds.
    Avx2,
    /// x86-64 AVX-512F: one 8-lane vector per group of 8 bonds.
    Avx512,
}

impl Isa {
    /// Every path.
    pub const ALL: [Isa; 3] = [Isa::Portable, Isa::Avx2, Isa::Avx512];

    /// The order [`Isa::detect`] tries: the widest first. On the AVX-512 Xeon we measured
    /// (December 2026, one thread), the intact block ran at 3.0–3.5e8 bond ends/s on
    /// AVX-512 (its rows loaded and transposed), 2.5–2.7e8 on AVX2 and 1.3–1.5e8 portable.
    const PREFERENCE: [Isa; 3] = [Isa::Avx512, Isa::Avx2, Isa::Portable];

    /// The fastest path this CPU runs, unless `PERI_ISA` names another it runs.
    pub fn detect() -> Self {
        if let Some(isa) = std::env::var("PERI_ISA")
            .ok()
            .and_then(|v| v.parse::<Isa>().ok())
            .filter(|i| i.supported())
        {
            return isa;
        }
        Self::PREFERENCE
            .into_iter()
            .find(|i| i.supported())
            .unwrap_or_default()
    }

    /// Whether this CPU can run the path.
    pub fn supported(self) -> bool {
        match self {
            Isa::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => {
                std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx2")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The paths this CPU runs.
    pub fn available() -> Vec<Isa> {
        Self::ALL.into_iter().filter(|i| i.supported()).collect()
    }

    /// The name used on the command line, in `PERI_ISA` and in the run summary.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }
}

impl fmt::Display for Isa {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Isa {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|i| i.name() == s)
            .ok_or_else(|| {
                format!("unknown instruction set `{s}`: expected portable, avx2 or avx512")
            })
    }
}
