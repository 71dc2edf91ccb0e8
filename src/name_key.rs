//! Fast name lookup: a name's length and its first and last eight bytes,
//! compared before the bytes. Every arrival names its source, and pulsar
//! names share a length, so a plain string compare was a `memcmp` per
//! known name per arrival; equal keys are equal names up to 16 bytes.

/// The length and the first and last eight bytes (zero-padded) of a name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NameKey {
    len: usize,
    head: u64,
    tail: u64,
}

impl NameKey {
    /// The key of `bytes`.
    #[inline]
    pub fn of(bytes: &[u8]) -> NameKey {
        let word = |b: &[u8]| {
            let mut w = [0u8; 8];
            w[..b.len()].copy_from_slice(b);
            u64::from_le_bytes(w)
        };
        let len = bytes.len();
        let (head, tail) = if len >= 8 {
            (word(&bytes[..8]), word(&bytes[len - 8..]))
        } else {
            (word(bytes), 0)
        };
        NameKey { len, head, tail }
    }

    /// Whether `name` (whose key is `self`) is `bytes` (whose key is
    /// `other`): the keys, and the bytes only past 16.
    #[inline]
    pub fn same(&self, other: &NameKey, name: &[u8], bytes: &[u8]) -> bool {
        self == other && (self.len <= 16 || name == bytes)
    }
}

/// The position of `bytes` in `names` (with their `keys`).
#[inline]
pub fn position<'a>(
    keys: &[NameKey],
    names: impl Iterator<Item = &'a [u8]>,
    bytes: &[u8],
) -> Option<usize> {
    let key = NameKey::of(bytes);
    keys.iter()
        .zip(names)
        .position(|(k, n)| k.same(&key, n, bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_tell_names_apart_at_every_length() {
        let names = [
            "",
            "a",
            "J0437-47",
            "J0437-4715",
            "J0437-4716",
            "B1937+21",
            "0123456789abcdef",
            "0123456789abcdeg",
            "0123456789abcdef-long-name-1",
            "0123456789abcdef-long-name-2",
        ];
        let keys: Vec<NameKey> = names.iter().map(|n| NameKey::of(n.as_bytes())).collect();
        for (i, n) in names.iter().enumerate() {
            let found = position(&keys, names.iter().map(|s| s.as_bytes()), n.as_bytes());
            assert_eq!(found, Some(i), "{n}");
        }
        let missing = position(&keys, names.iter().map(|s| s.as_bytes()), b"J0437-4717");
        assert_eq!(missing, None);
        // Zero padding: "a" and "a\0" differ by length.
        assert_ne!(NameKey::of(b"a"), NameKey::of(b"a\0"));
    }
}
