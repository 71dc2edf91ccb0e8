//! Bytes → bag reader → every message (decoded when the type is known),
//! the summary and the metadata: messages or `BagError`s, never a panic or
//! an allocation from a length in the file. `solve`'s read-ahead thread
//! must then yield the same messages, in the same order, and the same
//! first error as the direct read.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pulsar_nav::bag::{BagError, BagReader};
use pulsar_nav::msg::view::{KnownNames, PulseArrivalView};
use pulsar_nav::msg::{PulseArrival, RosMessage};
use pulsar_nav::offline::read_ahead::{Input, ReadAhead};

/// Each message as text, read on this thread as `solve` did before.
fn direct(r: &BagReader) -> Vec<String> {
    let mut out = Vec::new();
    let mut names = KnownNames::new();
    let mut m = r.messages().tolerate_unfinished();
    while let Some(x) = m.next_ref() {
        let x = match x {
            Ok(x) => x,
            Err(e) => {
                out.push(format!("error {e}"));
                break;
            }
        };
        if x.channel.message_encoding != "cdr" || x.channel.schema_name != PulseArrival::TYPE_NAME
        {
            let _ = x.decode_known();
            out.push(format!("{} {} {:?}", x.log_time_ns, x.channel.topic, x.data));
            continue;
        }
        match PulseArrivalView::decode_with(x.data, &mut names) {
            Ok(v) => out.push(format!(
                "{} {} {} {:?} {:?} {}",
                x.log_time_ns, x.channel.topic, v.source_id, v.clock, v.pulse, v.sigma_s
            )),
            Err(source) => {
                let e = BagError::Decode {
                    topic: x.channel.topic.clone(),
                    log_time_ns: x.log_time_ns,
                    source,
                };
                out.push(format!("error {e}"));
                break;
            }
        }
    }
    out
}

/// The same through the read-ahead thread.
fn ahead(r: &BagReader) -> Vec<String> {
    std::thread::scope(|s| {
        let mut out = Vec::new();
        let Ok(mut a) = ReadAhead::start(s, r.path(), r.messages().tolerate_unfinished()) else {
            return out;
        };
        while let Some(x) = a.next_input() {
            match x {
                Ok(Input::Arrival {
                    log_time_ns,
                    channel,
                    source,
                    clock,
                    pulse,
                    sigma_s,
                }) => out.push(format!(
                    "{log_time_ns} {} {source} {clock:?} {pulse:?} {sigma_s}",
                    channel.topic
                )),
                Ok(Input::Other(m)) => {
                    out.push(format!("{} {} {:?}", m.log_time_ns, m.channel.topic, m.data))
                }
                Err(e) => {
                    out.push(format!("error {e}"));
                    break;
                }
            }
        }
        out
    })
}

fuzz_target!(|data: &[u8]| {
    let Ok(r) = BagReader::from_bytes("fuzz.mcap", data.to_vec()) else {
        return;
    };
    let _ = r.message_count();
    let _ = r.rosbag2_metadata();
    let _ = r.unfinished_warning();
    assert_eq!(direct(&r), ahead(&r));
});
