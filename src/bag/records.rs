//! Bounds-checked parsing of the MCAP records the reader needs (schema,
//! channel, message, chunk, statistics, metadata index, metadata, footer).
//!
//! Why not `mcap::parse_record`: it reads the length prefixes of strings,
//! maps and byte arrays inside a record and reserves that much memory
//! before looking at the record's size, so one corrupt `u32` length aborts
//! the process on allocation. Here every length is checked against the
//! bytes that remain in the record before anything is allocated.

use std::collections::BTreeMap;

/// MCAP opcodes used here.
pub(crate) mod op {
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const DATA_END: u8 = 0x0F;
    pub const METADATA: u8 = 0x0C;
    pub const METADATA_INDEX: u8 = 0x0D;
    pub const STATISTICS: u8 = 0x0B;
}

/// A cursor over one record's body; every read is checked.
pub(crate) struct Body<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Body<'a> {
    pub fn new(buf: &'a [u8]) -> Body<'a> {
        Body { buf, pos: 0 }
    }

    fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }

    fn take(&mut self, n: u64, what: &str) -> Result<&'a [u8], String> {
        if n > self.remaining() as u64 {
            return Err(format!(
                "{what} declares {n} bytes but the record has only {} left",
                self.remaining()
            ));
        }
        let s = &self.buf[self.pos..self.pos + n as usize];
        self.pos += n as usize;
        Ok(s)
    }

    pub fn u16(&mut self, what: &str) -> Result<u16, String> {
        Ok(u16::from_le_bytes(
            self.take(2, what)?.try_into().expect("2 bytes"),
        ))
    }

    pub fn u32(&mut self, what: &str) -> Result<u32, String> {
        Ok(u32::from_le_bytes(
            self.take(4, what)?.try_into().expect("4 bytes"),
        ))
    }

    pub fn u64(&mut self, what: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.take(8, what)?.try_into().expect("8 bytes"),
        ))
    }

    /// A `u32`-prefixed byte string.
    pub fn bytes32(&mut self, what: &str) -> Result<&'a [u8], String> {
        let n = self.u32(what)?;
        self.take(n as u64, what)
    }

    /// A `u32`-prefixed UTF-8 string.
    pub fn string(&mut self, what: &str) -> Result<String, String> {
        let b = self.bytes32(what)?;
        std::str::from_utf8(b)
            .map(str::to_string)
            .map_err(|_| format!("{what} is not UTF-8"))
    }

    /// A `u32`-byte-length-prefixed map of strings.
    pub fn string_map(&mut self, what: &str) -> Result<BTreeMap<String, String>, String> {
        let n = self.u32(what)?;
        let mut inner = Body::new(self.take(n as u64, what)?);
        let mut m = BTreeMap::new();
        while inner.remaining() > 0 {
            let k = inner.string(what)?;
            let v = inner.string(what)?;
            m.insert(k, v);
        }
        Ok(m)
    }

    /// The rest of the record.
    pub fn rest(&mut self) -> &'a [u8] {
        let s = &self.buf[self.pos..];
        self.pos = self.buf.len();
        s
    }
}

/// A schema record.
pub(crate) struct Schema {
    pub id: u16,
    pub name: String,
    pub encoding: String,
    pub data: Vec<u8>,
}

/// A channel record.
pub(crate) struct Channel {
    pub id: u16,
    pub schema_id: u16,
    pub topic: String,
    pub message_encoding: String,
    pub metadata: BTreeMap<String, String>,
}

/// A message record (the payload borrowed).
pub(crate) struct Message<'a> {
    pub channel_id: u16,
    pub sequence: u32,
    pub log_time: u64,
    pub publish_time: u64,
    pub data: &'a [u8],
}

/// A chunk record (the compressed records borrowed).
pub(crate) struct Chunk<'a> {
    pub message_start_time: u64,
    pub uncompressed_size: u64,
    pub uncompressed_crc: u32,
    pub compression: String,
    pub data: &'a [u8],
}

pub(crate) fn schema(b: &[u8]) -> Result<Schema, String> {
    let mut r = Body::new(b);
    Ok(Schema {
        id: r.u16("schema id")?,
        name: r.string("schema name")?,
        encoding: r.string("schema encoding")?,
        data: r.bytes32("schema data")?.to_vec(),
    })
}

pub(crate) fn channel(b: &[u8]) -> Result<Channel, String> {
    let mut r = Body::new(b);
    Ok(Channel {
        id: r.u16("channel id")?,
        schema_id: r.u16("channel schema id")?,
        topic: r.string("channel topic")?,
        message_encoding: r.string("channel message encoding")?,
        metadata: r.string_map("channel metadata")?,
    })
}

pub(crate) fn message(b: &[u8]) -> Result<Message<'_>, String> {
    let mut r = Body::new(b);
    Ok(Message {
        channel_id: r.u16("message channel id")?,
        sequence: r.u32("message sequence")?,
        log_time: r.u64("message log time")?,
        publish_time: r.u64("message publish time")?,
        data: r.rest(),
    })
}

pub(crate) fn chunk(b: &[u8]) -> Result<Chunk<'_>, String> {
    let mut r = Body::new(b);
    let message_start_time = r.u64("chunk start time")?;
    let _end = r.u64("chunk end time")?;
    let uncompressed_size = r.u64("chunk uncompressed size")?;
    let uncompressed_crc = r.u32("chunk CRC")?;
    let compression = r.string("chunk compression")?;
    let n = r.u64("chunk records")?;
    let data = r.take(n, "chunk records")?;
    Ok(Chunk {
        message_start_time,
        uncompressed_size,
        uncompressed_crc,
        compression,
        data,
    })
}

/// Splits `opcode, u64 length, body` off the front of `buf`; `Err` with the
/// declared length when it overruns `buf`, `None` when fewer than 9 bytes.
pub(crate) fn frame(buf: &[u8]) -> Option<Result<(u8, &[u8]), u64>> {
    if buf.len() < 9 {
        return None;
    }
    let len = u64::from_le_bytes(buf[1..9].try_into().expect("8 bytes"));
    if len > (buf.len() - 9) as u64 {
        return Some(Err(len));
    }
    Some(Ok((buf[0], &buf[9..9 + len as usize])))
}

/// The summary of a finished file: its statistics' message count and the
/// metadata records by name. `None` when the file has no (valid) footer or
/// summary; every offset and length is checked against the file.
pub(crate) struct SummaryInfo {
    pub message_count: Option<u64>,
    pub metadata: Vec<(String, u64, u64)>,
}

/// Reads the footer and the summary section (bounds-checked).
pub(crate) fn summary(file: &[u8], magic: &[u8]) -> Option<SummaryInfo> {
    // Footer record: opcode, len 20, summary_start, summary_offset_start,
    // crc; then the magic.
    let tail = file.len().checked_sub(9 + 20 + magic.len())?;
    if &file[file.len() - magic.len()..] != magic || file[tail] != op::FOOTER {
        return None;
    }
    let mut f = Body::new(&file[tail + 9..tail + 29]);
    let start = f.u64("").ok()?;
    if start == 0 || start >= tail as u64 || start < magic.len() as u64 {
        return None;
    }
    let mut info = SummaryInfo {
        message_count: None,
        metadata: Vec::new(),
    };
    let mut p = start as usize;
    while p < tail {
        let Some(Ok((opcode, body))) = frame(&file[p..tail]) else {
            return None;
        };
        p += 9 + body.len();
        let mut r = Body::new(body);
        match opcode {
            op::STATISTICS => info.message_count = r.u64("").ok(),
            op::METADATA_INDEX => {
                let offset = r.u64("").ok()?;
                let length = r.u64("").ok()?;
                let name = r.string("").ok()?;
                info.metadata.push((name, offset, length));
            }
            _ => {}
        }
    }
    Some(info)
}

/// The entries of the metadata record at `offset` (length `length`, the
/// whole record), checked against the file.
pub(crate) fn metadata_at(
    file: &[u8],
    offset: u64,
    length: u64,
) -> Option<BTreeMap<String, String>> {
    let end = offset.checked_add(length)?;
    if end > file.len() as u64 {
        return None;
    }
    let rec = &file[offset as usize..end as usize];
    let (opcode, body) = frame(rec)?.ok()?;
    if opcode != op::METADATA {
        return None;
    }
    let mut r = Body::new(body);
    let _name = r.string("").ok()?;
    r.string_map("").ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_beyond_the_record_are_errors_not_allocations() {
        // Channel with a topic claiming 4 GiB.
        let mut b = vec![1, 0, 0, 0];
        b.extend_from_slice(&u32::MAX.to_le_bytes());
        b.extend_from_slice(b"/t");
        let e = channel(&b).err().unwrap();
        assert!(e.contains("channel topic declares 4294967295 bytes"), "{e}");
        // Chunk whose records claim u64::MAX bytes.
        let mut c = vec![0u8; 28];
        c.extend_from_slice(&0u32.to_le_bytes());
        c.extend_from_slice(&u64::MAX.to_le_bytes());
        let e = chunk(&c).err().unwrap();
        assert!(
            e.contains("chunk records declares 18446744073709551615"),
            "{e}"
        );
        // A well-formed message.
        let mut m = vec![7, 0, 1, 0, 0, 0];
        m.extend_from_slice(&5u64.to_le_bytes());
        m.extend_from_slice(&6u64.to_le_bytes());
        m.extend_from_slice(b"xy");
        let m = message(&m).unwrap();
        assert_eq!(
            (m.channel_id, m.sequence, m.log_time, m.publish_time),
            (7, 1, 5, 6)
        );
        assert_eq!(m.data, b"xy");
    }
}
