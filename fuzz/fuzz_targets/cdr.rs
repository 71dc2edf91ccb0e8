//! CDR decoding of every message type: the first byte picks the type, the
//! rest is the payload (with its encapsulation header). Decoding must give
//! a message or a `MsgError`; a decoded message must encode again.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pulsar_nav::msg::*;

fn one<T: RosMessage>(data: &[u8]) {
    if let Ok(m) = from_cdr::<T>(data) {
        let bytes = to_cdr(&m).expect("a decoded message encodes");
        from_cdr::<T>(&bytes).expect("an encoded message decodes");
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&k, rest)) = data.split_first() else {
        return;
    };
    match k % 23 {
        0 => one::<Time>(rest),
        1 => one::<Header>(rest),
        2 => one::<Point>(rest),
        3 => one::<Quaternion>(rest),
        4 => one::<Pose>(rest),
        5 => one::<PoseWithCovariance>(rest),
        6 => one::<PoseWithCovarianceStamped>(rest),
        7 => one::<Vector3>(rest),
        8 => one::<Twist>(rest),
        9 => one::<TwistWithCovariance>(rest),
        10 => one::<Odometry>(rest),
        11 => one::<DiagnosticArray>(rest),
        12 => one::<DiagnosticStatus>(rest),
        13 => one::<KeyValue>(rest),
        14 => one::<ClockReading>(rest),
        15 => one::<CoordinateTime>(rest),
        16 => one::<PulseArrival>(rest),
        17 => one::<SourceResidual>(rest),
        18 => one::<NavFix>(rest),
        19 => one::<SourceDef>(rest),
        20 => one::<SourceSet>(rest),
        21 => one::<Truth>(rest),
        _ => {
            // Every known type decoded from the same bytes, as a bag reader
            // with a wrong schema would.
            one::<PulseArrival>(rest);
            one::<NavFix>(rest);
            one::<SourceSet>(rest);
        }
    }
});
