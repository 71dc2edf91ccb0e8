//! Property tests of the invariants the engine relies on.

use proptest::prelude::*;
use pulsar_nav::time::{ClockTime, AS_PER_DAY};
use pulsar_nav::tracker::{SourceTracker, TrackOutcome, TrackerConfig};

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, .. ProptestConfig::default() })]

    /// Any MJD with 20 decimals converts exactly: back to text, same digits.
    #[test]
    fn mjd_text_is_exact(day in 40000i64..80000, frac in 0u128..100_000_000_000_000_000_000u128) {
        let text = format!("{day}.{frac:020}");
        let t = ClockTime::from_mjd_text(&text, 60000).unwrap();
        let attos = t.attos() + 60000 * AS_PER_DAY;
        prop_assert_eq!(attos, day as i128 * AS_PER_DAY + frac as i128 * 864);
    }

    /// With gaps the Doppler prediction can bridge, counted pulses equal the
    /// true pulse numbers: never a silent miscount.
    #[test]
    fn tracker_counts_across_gaps(
        period_ms in 1.0f64..10.0,
        doppler in -1e-4f64..1e-4,
        gaps in prop::collection::vec(1i64..4, 50..200),
    ) {
        let p = period_ms * 1e-3;
        let mut tr = SourceTracker::new(p, TrackerConfig::default());
        let mut k = 0i64;
        for g in gaps {
            let t = ClockTime::from_seconds_f64(k as f64 * p * (1.0 + doppler)).unwrap();
            match tr.push(t, None, 1e-9) {
                TrackOutcome::Accepted { count, .. } => prop_assert_eq!(count, k),
                other => prop_assert!(false, "pulse {} gave {:?}", k, other),
            }
            k += g;
        }
    }
}
