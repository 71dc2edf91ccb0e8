//! tempo2 `.par` text: a `ParFile` or a `ParError`, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = pulsar_nav::timing::par::parse_par(text, "fuzz.par");
    }
});
