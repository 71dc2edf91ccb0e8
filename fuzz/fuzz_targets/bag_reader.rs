//! Bytes → bag reader → every message (decoded when the type is known),
//! the summary and the metadata: messages or `BagError`s, never a panic or
//! an allocation from a length in the file. `solve`'s read-ahead thread
//! must then yield the same messages, in the same order, and the same
//! first error as the direct read.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pulsar_nav::bag::BagReader;
use pulsar_nav::offline::read_ahead::{listing_ahead, listing_direct};

fuzz_target!(|data: &[u8]| {
    let Ok(r) = BagReader::from_bytes("fuzz.mcap", data.to_vec()) else {
        return;
    };
    let _ = r.message_count();
    let _ = r.rosbag2_metadata();
    let _ = r.unfinished_warning();
    for m in r.messages().tolerate_unfinished() {
        match m {
            Ok(m) => {
                let _ = m.decode_known();
            }
            Err(_) => break,
        }
    }
    assert_eq!(
        listing_direct(r.messages().tolerate_unfinished()),
        listing_ahead(r.path(), r.messages().tolerate_unfinished())
    );
});
