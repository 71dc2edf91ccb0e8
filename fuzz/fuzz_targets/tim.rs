//! tempo2 `.tim` text: a `TimFile` or a `TimError`, never a panic; a
//! parsed file rebases to its earliest epoch.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pulsar_nav::timing::tim::parse_tim;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(mut f) = parse_tim(text, "fuzz.tim", 55_000) {
            if let Some(e) = f.earliest_mjd_floor() {
                f.rebase(e);
            }
        }
    }
});
