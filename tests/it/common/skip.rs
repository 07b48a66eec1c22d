//! Visible skips: the paper-scale tests without `LIQUIDSIM_FULL_TESTS=1`, and the GPU tests
//! that find no adapter outside CI. libtest captures `print!`/`eprint!` of passing tests, so the
//! notice is written to stderr directly and shows in `cargo test`'s output.

use liquidsim::gpu::GpuContext;
use std::io::Write;

/// The environment variable that runs the paper-scale tests (`LIQUIDSIM_FULL_TESTS=1`).
pub const FULL_TESTS_VAR: &str = "LIQUIDSIM_FULL_TESTS";

/// Writes `line` to stderr directly: libtest captures `print!`/`eprint!` of passing tests, not a
/// write to the stream itself, so a skip stays visible in `cargo test`'s output.
pub fn notice(line: &str) {
    let _ = writeln!(std::io::stderr().lock(), "{line}");
}

/// The test's path without the binary's crate name (`gpu_equivalence::paper_scale::x`), from the
/// type name of a function nested in the test (see [`skip_unless_full!`]).
pub fn test_name(nested_fn: &str) -> &str {
    let name = nested_fn.strip_suffix("::here").unwrap_or(nested_fn);
    name.strip_prefix("it::").unwrap_or(name)
}

/// Whether the paper-scale tests run: `LIQUIDSIM_FULL_TESTS` set to anything but `0` or empty.
pub fn full_tests() -> bool {
    std::env::var(FULL_TESTS_VAR).is_ok_and(|v| !v.is_empty() && v != "0")
}

/// Returns from the calling test, with a visible notice, unless [`full_tests`]; used first in each
/// test of a `paper_scale` module.
macro_rules! skip_unless_full {
    () => {{
        fn here() {}
        let name = $crate::common::test_name(std::any::type_name_of_val(&here));
        if !$crate::common::full_tests() {
            $crate::common::notice(&format!(
                "skipped (paper-scale; LIQUIDSIM_FULL_TESTS=1 runs it): {name}"
            ));
            return;
        }
    }};
}

/// The GPU context for the calling test, or a return from it with a visible notice when no
/// adapter is found; in CI (`LIQUIDSIM_CI` set) a missing adapter fails the test instead.
macro_rules! gpu_or_skip {
    () => {{
        fn here() {}
        let name = $crate::common::test_name(std::any::type_name_of_val(&here));
        match $crate::common::gpu(name) {
            Some(ctx) => ctx,
            None => return,
        }
    }};
}

/// Opens the GPU for test `name`: `None` (with a visible notice) when there is no adapter outside
/// CI; a panic when `LIQUIDSIM_CI` is set, where lavapipe must be there.
pub fn gpu(name: &str) -> Option<GpuContext> {
    match GpuContext::open(false) {
        Ok(ctx) => {
            eprintln!("GPU: {}", ctx.describe());
            Some(ctx)
        }
        Err(e) if std::env::var_os("LIQUIDSIM_CI").is_some() => {
            panic!("LIQUIDSIM_CI is set but the GPU backend is unavailable: {e}")
        }
        Err(e) => {
            notice(&format!(
                "skipped (no GPU adapter: {e}; LIQUIDSIM_CI=1 makes this fail): {name}"
            ));
            None
        }
    }
}
