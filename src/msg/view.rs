//! A `PulseArrival` read in place from its CDR bytes, without allocating:
//! the strings borrow the payload. The offline solve decodes every arrival
//! this way (two `String`s per message were a visible share of its time);
//! anything this reader does not take as well-formed goes to the serde
//! decoder ([`super::from_cdr`]), which gives the canonical error.
//!
//! [`PulseArrivalView::decode_with`] also skips the UTF-8 check of names it
//! has seen: a bag names a handful of sources and one frame millions of
//! times, so each name is validated once and later payloads are compared
//! byte for byte with the names already known ([`KnownNames`]).

use crate::name_key::{self, NameKey};
use std::borrow::Cow;

use super::{from_cdr, ClockReading, MsgError, PulseArrival};

/// The fields of a `PulseArrival` the navigator reads, borrowed.
#[derive(Clone, Debug, PartialEq)]
pub struct PulseArrivalView<'a> {
    /// `header.frame_id`.
    pub frame_id: Cow<'a, str>,
    /// `SourceDef.name` of the sending source.
    pub source_id: Cow<'a, str>,
    /// Reception time on the receiver clock.
    pub clock: ClockReading,
    /// The pulse number, if known.
    pub pulse: Option<i64>,
    /// One-sigma timing uncertainty, s.
    pub sigma_s: f64,
}

/// An arrival's source name: one of the [`KnownNames`] by index, or text of
/// its own (past [`MAX_KNOWN_NAMES`], or decoded by serde).
#[derive(Clone, Debug, PartialEq)]
pub enum SourceName {
    /// `KnownNames::get(index)`.
    Known(usize),
    /// A name not kept.
    Text(Box<str>),
}

/// The fields of a `PulseArrival` the navigator reads, owning nothing but
/// an unusual name: what a decoding thread hands to the engine's.
#[derive(Clone, Debug, PartialEq)]
pub struct ArrivalFields {
    /// `SourceDef.name` of the sending source.
    pub source: SourceName,
    /// Reception time on the receiver clock.
    pub clock: ClockReading,
    /// The pulse number, if known.
    pub pulse: Option<i64>,
    /// One-sigma timing uncertainty, s.
    pub sigma_s: f64,
}

/// Most names [`KnownNames`] keeps; past that, names are checked per
/// payload as [`PulseArrivalView::decode`] does.
pub const MAX_KNOWN_NAMES: usize = 64;

/// Names (`source_id`, `frame_id`) already validated as UTF-8, for
/// [`PulseArrivalView::decode_with`].
#[derive(Clone, Debug, Default)]
pub struct KnownNames {
    names: Vec<Box<str>>,
    /// Their [`NameKey`]s, compared before any bytes.
    keys: Vec<NameKey>,
}

/// A string of a payload: a known name, or text checked in place.
enum Text<'a> {
    Known(usize),
    Checked(&'a str),
}

impl KnownNames {
    /// No names yet.
    pub fn new() -> KnownNames {
        KnownNames::default()
    }

    /// How many names are known.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether no name is known yet.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Name `index`, in the order they were learnt.
    pub fn get(&self, index: usize) -> Option<&str> {
        self.names.get(index).map(|n| &**n)
    }

    /// `bytes` as a known name (learning it if it is new, valid UTF-8 and
    /// there is room), or checked in place; `None` if not UTF-8.
    fn text<'a>(&mut self, bytes: &'a [u8]) -> Option<Text<'a>> {
        let found = name_key::position(&self.keys, self.names.iter().map(|n| n.as_bytes()), bytes);
        if let Some(k) = found {
            return Some(Text::Known(k));
        }
        let text = std::str::from_utf8(bytes).ok()?;
        if self.names.len() < MAX_KNOWN_NAMES {
            self.names.push(text.into());
            self.keys.push(NameKey::of(bytes));
            return Some(Text::Known(self.names.len() - 1));
        }
        Some(Text::Checked(text))
    }

    fn resolve<'a>(&'a self, t: Text<'a>) -> &'a str {
        match t {
            Text::Known(k) => &self.names[k],
            Text::Checked(s) => s,
        }
    }
}

impl<'a> PulseArrivalView<'a> {
    /// Reads a CDR payload (encapsulation header included): the same
    /// values, and the same errors, as [`from_cdr`]`::<PulseArrival>`.
    pub fn decode(bytes: &'a [u8]) -> Result<PulseArrivalView<'a>, MsgError> {
        let view = Raw::read(bytes).and_then(|raw| {
            let frame_id = std::str::from_utf8(raw.frame_id).ok()?;
            let source_id = std::str::from_utf8(raw.source_id).ok()?;
            Some(raw.view(frame_id, source_id))
        });
        match view {
            Some(v) => Ok(v),
            None => Self::decode_serde(bytes),
        }
    }

    /// [`PulseArrivalView::decode`], with the strings compared against
    /// `names` (and added to it) instead of checked as UTF-8 each time: the
    /// same values and errors. The strings borrow `names` or the payload.
    pub fn decode_with(
        bytes: &'a [u8],
        names: &'a mut KnownNames,
    ) -> Result<PulseArrivalView<'a>, MsgError> {
        let view = Raw::read(bytes).and_then(|raw| {
            let frame_id = names.text(raw.frame_id)?;
            let source_id = names.text(raw.source_id)?;
            let names: &'a KnownNames = names;
            Some(raw.view(names.resolve(frame_id), names.resolve(source_id)))
        });
        match view {
            Some(v) => Ok(v),
            None => Self::decode_serde(bytes),
        }
    }

    /// [`PulseArrivalView::decode_with`], with the source as an index into
    /// `names` where it is a known name: the same values and errors.
    pub fn decode_fields(bytes: &[u8], names: &mut KnownNames) -> Result<ArrivalFields, MsgError> {
        let fields = Raw::read(bytes).and_then(|raw| {
            names.text(raw.frame_id)?;
            let source = match names.text(raw.source_id)? {
                Text::Known(k) => SourceName::Known(k),
                Text::Checked(s) => SourceName::Text(s.into()),
            };
            Some(ArrivalFields {
                source,
                clock: raw.clock,
                pulse: raw.pulse,
                sigma_s: raw.sigma_s,
            })
        });
        match fields {
            Some(f) => Ok(f),
            None => {
                let v = Self::decode_serde(bytes)?;
                Ok(ArrivalFields {
                    source: SourceName::Text(v.source_id.into()),
                    clock: v.clock,
                    pulse: v.pulse,
                    sigma_s: v.sigma_s,
                })
            }
        }
    }

    /// What the in-place reader does not take, decoded by serde.
    fn decode_serde(bytes: &[u8]) -> Result<PulseArrivalView<'a>, MsgError> {
        // Not taken in place (damaged, or an unusual but valid encoding
        // such as a boolean byte above 1): serde decides, owning the text.
        let m = from_cdr::<PulseArrival>(bytes)?;
        Ok(PulseArrivalView {
            pulse: m.pulse(),
            frame_id: Cow::Owned(m.header.frame_id),
            source_id: Cow::Owned(m.source_id),
            clock: m.clock,
            sigma_s: m.sigma_s,
        })
    }
}

/// The fields as read in place, the strings not yet checked as UTF-8.
struct Raw<'a> {
    frame_id: &'a [u8],
    source_id: &'a [u8],
    clock: ClockReading,
    pulse: Option<i64>,
    sigma_s: f64,
}

impl<'a> Raw<'a> {
    fn view<'b>(&self, frame_id: &'b str, source_id: &'b str) -> PulseArrivalView<'b> {
        PulseArrivalView {
            frame_id: Cow::Borrowed(frame_id),
            source_id: Cow::Borrowed(source_id),
            clock: self.clock,
            pulse: self.pulse,
            sigma_s: self.sigma_s,
        }
    }

    /// The in-place reader: `None` for anything unusual.
    fn read(bytes: &'a [u8]) -> Option<Raw<'a>> {
        let little = match bytes.get(..2)? {
            [0x00, 0x01] => true,
            [0x00, 0x00] => false,
            _ => return None,
        };
        let mut r = Reader {
            body: bytes.get(4..)?,
            pos: 0,
            little,
        };
        let _stamp_sec = r.u32()?;
        let _stamp_nanosec = r.u32()?;
        let frame_id = r.string()?;
        let source_id = r.string()?;
        let sec = r.u64()? as i64;
        let attos = r.u64()?;
        let has_pulse = match r.u8()? {
            0 => false,
            1 => true,
            _ => return None,
        };
        let pulse_number = r.u64()? as i64;
        let sigma_s = f64::from_bits(r.u64()?);
        Some(Raw {
            frame_id,
            source_id,
            clock: ClockReading { sec, attos },
            pulse: has_pulse.then_some(pulse_number),
            sigma_s,
        })
    }
}

/// XCDR1 primitives, aligned relative to the body start.
struct Reader<'a> {
    body: &'a [u8],
    pos: usize,
    little: bool,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let pos = self.pos.checked_add(n - 1)? & !(n - 1);
        let out = self.body.get(pos..pos.checked_add(n)?)?;
        self.pos = pos + n;
        Some(out)
    }

    fn u8(&mut self) -> Option<u8> {
        self.take(1).map(|b| b[0])
    }

    fn u32(&mut self) -> Option<u32> {
        let b: [u8; 4] = self.take(4)?.try_into().ok()?;
        Some(if self.little {
            u32::from_le_bytes(b)
        } else {
            u32::from_be_bytes(b)
        })
    }

    fn u64(&mut self) -> Option<u64> {
        let b: [u8; 8] = self.take(8)?.try_into().ok()?;
        Some(if self.little {
            u64::from_le_bytes(b)
        } else {
            u64::from_be_bytes(b)
        })
    }

    /// A CDR string: u32 length including the NUL, the bytes, the NUL
    /// (not yet checked as UTF-8).
    fn string(&mut self) -> Option<&'a [u8]> {
        let len = self.u32()? as usize;
        let bytes = self.body.get(self.pos..self.pos.checked_add(len)?)?;
        let (nul, text) = bytes.split_last()?;
        if *nul != 0 {
            return None;
        }
        self.pos += len;
        Some(text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{to_cdr, Header, Time};
    use proptest::prelude::*;

    fn arrival(
        frame: String,
        source: String,
        sec: i64,
        attos: u64,
        pulse: Option<i64>,
        sigma: f64,
    ) -> PulseArrival {
        PulseArrival {
            header: Header {
                stamp: Time { sec: 7, nanosec: 9 },
                frame_id: frame,
            },
            source_id: source,
            clock: ClockReading { sec, attos },
            has_pulse_number: pulse.is_some(),
            pulse_number: pulse.unwrap_or(0),
            sigma_s: sigma,
        }
    }

    /// An arrival whose `source_id` is not UTF-8.
    fn source_not_utf8() -> Vec<u8> {
        let m = arrival("rx".into(), "J0007+00".into(), 1, 2, None, 1e-6);
        let mut bad = to_cdr(&m).unwrap();
        let at = bad.windows(8).position(|w| w == b"J0007+00").unwrap();
        bad[at + 1] = 0xff;
        bad
    }

    proptest! {
        /// Whatever the strings' lengths (every alignment), the view reads
        /// what serde reads.
        #[test]
        fn view_equals_serde(frame in "[a-z_/]{0,9}", source in "[A-Z0-9+-]{0,13}",
                             sec in any::<i64>(), attos in any::<u64>(),
                             pulse in proptest::option::of(any::<i64>()), sigma in 0.0f64..1.0) {
            let m = arrival(frame.clone(), source.clone(), sec, attos, pulse, sigma);
            let bytes = to_cdr(&m).unwrap();
            let v = PulseArrivalView::decode(&bytes).unwrap();
            prop_assert!(matches!(v.frame_id, Cow::Borrowed(_)));
            prop_assert_eq!(&*v.frame_id, frame.as_str());
            prop_assert_eq!(&*v.source_id, source.as_str());
            prop_assert_eq!(v.clock, m.clock);
            prop_assert_eq!(v.pulse, pulse);
            prop_assert_eq!(v.sigma_s.to_bits(), sigma.to_bits());
        }
    }

    #[test]
    fn known_names_read_what_decode_reads() {
        let mut names = KnownNames::new();
        for k in 0..100 {
            let m = arrival("rx".into(), format!("J{k:04}+00"), k, 5, Some(k), 1e-6);
            let bytes = to_cdr(&m).unwrap();
            // Learnt the first time, known the second.
            for _ in 0..2 {
                let want = PulseArrivalView::decode(&bytes).unwrap();
                let v = PulseArrivalView::decode_with(&bytes, &mut names).unwrap();
                assert!(matches!(v.source_id, Cow::Borrowed(_)));
                assert_eq!(v, want);
            }
        }
        // The frame and the first 63 sources; the rest checked in place.
        assert_eq!(names.len(), MAX_KNOWN_NAMES);
        // A name that is not UTF-8 fails as it does without names, known
        // names or not.
        let bad = source_not_utf8();
        let plain = PulseArrivalView::decode(&bad).unwrap_err().to_string();
        let with = PulseArrivalView::decode_with(&bad, &mut names)
            .unwrap_err()
            .to_string();
        assert_eq!(with, plain);
        assert_eq!(names.len(), MAX_KNOWN_NAMES);
        let mut fresh = KnownNames::new();
        assert!(PulseArrivalView::decode_with(&bad, &mut fresh).is_err());
        assert_eq!(fresh.len(), 1, "only the frame learnt");
    }

    #[test]
    fn fields_read_what_decode_reads() {
        let mut names = KnownNames::new();
        let mut known = 0;
        for k in 0..100 {
            let m = arrival("rx".into(), format!("J{k:04}+00"), k, 5, Some(k), 1e-6);
            let bytes = to_cdr(&m).unwrap();
            for _ in 0..2 {
                let want = PulseArrivalView::decode(&bytes).unwrap();
                let f = PulseArrivalView::decode_fields(&bytes, &mut names).unwrap();
                let name = match &f.source {
                    SourceName::Known(i) => {
                        known += 1;
                        names.get(*i).unwrap().to_string()
                    }
                    SourceName::Text(t) => t.to_string(),
                };
                assert_eq!(name, want.source_id);
                assert_eq!((f.clock, f.pulse), (want.clock, want.pulse));
                assert_eq!(f.sigma_s.to_bits(), want.sigma_s.to_bits());
            }
        }
        // The frame and 63 sources kept, each read twice.
        assert_eq!((names.len(), known), (MAX_KNOWN_NAMES, 2 * 63));
        // Not UTF-8: the same error as without names.
        let bad = source_not_utf8();
        let plain = PulseArrivalView::decode(&bad).unwrap_err().to_string();
        let fields = PulseArrivalView::decode_fields(&bad, &mut KnownNames::new());
        assert_eq!(fields.unwrap_err().to_string(), plain);
    }

    #[test]
    fn truncated_payloads_fail_like_serde() {
        let m = arrival("rx".into(), "J0437-4715".into(), 12, 34, Some(5), 1e-6);
        let bytes = to_cdr(&m).unwrap();
        for n in 0..bytes.len() {
            let cut = &bytes[..n];
            let serde = from_cdr::<PulseArrival>(cut);
            let view = PulseArrivalView::decode(cut);
            assert_eq!(view.is_ok(), serde.is_ok(), "cut at {n}");
        }
        let mut bad = bytes.clone();
        bad[1] = 7;
        assert!(PulseArrivalView::decode(&bad).is_err());
    }
}
