//! Parameter YAML → parameter map → validated setup: errors, never panics
//! (and the nesting limit keeps deep documents linear).
#![no_main]

use libfuzzer_sys::fuzz_target;
use pulsar_nav::params::{nav_setup, parse_params_yaml};

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(m) = parse_params_yaml(text, "pulsar_nav", None) {
            let _ = nav_setup(&m);
        }
    }
});
