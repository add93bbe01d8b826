//! The CPU check at start: the workspace is built for the CPU of the machine that builds it
//! (`.cargo/config.toml`), and on a CPU without one of its extensions the first such instruction
//! would kill the process with SIGILL, somewhere, without a word. Checked first thing in `main`,
//! it names what is missing instead.

/// The instruction-set extensions the build was compiled to use that this CPU lacks (empty when
/// it has them all, or when the build does not use them).
pub fn missing_features() -> Vec<&'static str> {
    let mut missing = Vec::new();
    #[cfg(target_arch = "x86_64")]
    {
        macro_rules! check {
            ($($f:tt),*) => {
                $(if cfg!(target_feature = $f) && !std::arch::is_x86_feature_detected!($f) {
                    missing.push($f);
                })*
            };
        }
        check!(
            "sse3",
            "ssse3",
            "sse4.1",
            "sse4.2",
            "popcnt",
            "avx",
            "avx2",
            "fma",
            "f16c",
            "bmi1",
            "bmi2",
            "lzcnt",
            "movbe",
            "adx",
            "aes",
            "pclmulqdq",
            "sha",
            "rdrand",
            "rdseed",
            "avx512f",
            "avx512cd",
            "avx512bw",
            "avx512dq",
            "avx512vl",
            "avx512vnni",
            "avx512bf16",
            "vaes",
            "vpclmulqdq",
            "gfni",
            "xsave",
            "xsaveopt",
            "xsavec",
            "xsaves"
        );
    }
    missing
}

/// What `main` checks first: the message naming what this CPU lacks, None when it has it all.
pub fn unsupported() -> Option<String> {
    unsupported_message(&missing_features())
}

/// The message for a CPU without `missing` (None when nothing is missing).
pub fn unsupported_message(missing: &[&str]) -> Option<String> {
    (!missing.is_empty()).then(|| {
        format!(
            "this build needs CPU features the processor lacks ({}): it was compiled for the CPU \
             of the machine that built it (.cargo/config.toml); rebuild it on this machine",
            missing.join(", ")
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_machine_runs_what_it_built() {
        // The tests run on the machine that compiled them, so nothing it was built for is missing.
        assert_eq!(missing_features(), Vec::<&str>::new());
        assert_eq!(unsupported_message(&[]), None);
    }

    #[test]
    fn the_message_names_every_missing_feature() {
        let m = unsupported_message(&["avx2", "fma"]).expect("a message");
        assert!(m.contains("avx2, fma") && m.contains("rebuild"), "{m}");
    }
}
