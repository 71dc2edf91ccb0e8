//! Chunk decompression on a second thread, ahead of the reader: the worker
//! walks the top-level records the way [`super::reader::Messages`] does and
//! decompresses every chunk into a recycled buffer, at most
//! [`AHEAD`] chunks ahead, while the caller works on the messages of the
//! chunks before.
//!
//! The worker only precomputes: the reader still parses every record itself
//! and takes from the worker just the decompressed content of the chunk at
//! the offset it has reached (or decompresses it itself when the worker has
//! stopped), so errors, offsets and order are exactly those of a reader
//! without it.

use std::ops::Deref;
use std::sync::mpsc::{self, Receiver, Sender, SyncSender};
use std::sync::Arc;
use std::thread::JoinHandle;

use super::records::{self, frame, op};

/// Chunks decompressed ahead of the reader (bounds the memory: a few chunks).
pub const AHEAD: usize = 2;

/// The bytes of a bag, shared with the worker.
pub enum BagBytes {
    /// A memory-mapped file.
    Map(memmap2::Mmap),
    /// Bytes in memory (or an empty file).
    Owned(Vec<u8>),
}

impl Deref for BagBytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            BagBytes::Map(m) => m,
            BagBytes::Owned(v) => v,
        }
    }
}

/// One chunk the worker decompressed: its record's byte offset, and its
/// records (or why they could not be had).
struct Decoded {
    offset: usize,
    content: Result<Vec<u8>, String>,
}

/// The handle on the worker; dropping it stops the worker.
pub struct Prefetch {
    rx: Option<Receiver<Decoded>>,
    recycle: Sender<Vec<u8>>,
    peeked: Option<Decoded>,
    handle: Option<JoinHandle<()>>,
}

impl Prefetch {
    /// Starts a worker on the top-level records from byte `from`; `None` when
    /// no thread can be started (the reader then decompresses itself).
    pub fn start(bytes: Arc<BagBytes>, from: usize) -> Option<Prefetch> {
        let (tx, rx) = mpsc::sync_channel(AHEAD);
        let (recycle, spare) = mpsc::channel();
        let handle = std::thread::Builder::new()
            .name("bag-prefetch".into())
            .spawn(move || work(&bytes, from, &tx, &spare))
            .ok()?;
        Some(Prefetch {
            rx: Some(rx),
            recycle,
            peeked: None,
            handle: Some(handle),
        })
    }

    /// The decompressed content of the chunk record at `offset`, if the
    /// worker got that far; `None` when it stopped before it.
    pub fn take(&mut self, offset: usize) -> Option<Result<Vec<u8>, String>> {
        loop {
            let d = match self.peeked.take() {
                Some(d) => d,
                None => self.rx.as_ref()?.recv().ok()?,
            };
            match d.offset.cmp(&offset) {
                std::cmp::Ordering::Equal => return Some(d.content),
                std::cmp::Ordering::Less => {
                    if let Ok(v) = d.content {
                        self.give_back(v);
                    }
                }
                std::cmp::Ordering::Greater => {
                    self.peeked = Some(d);
                    return None;
                }
            }
        }
    }

    /// Returns a buffer for the worker to decompress into again.
    pub fn give_back(&self, buf: Vec<u8>) {
        let _ = self.recycle.send(buf);
    }
}

impl Drop for Prefetch {
    fn drop(&mut self) {
        // Closing the channel makes the worker's next send fail: it stops.
        self.rx = None;
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

fn work(bytes: &[u8], from: usize, tx: &SyncSender<Decoded>, spare: &Receiver<Vec<u8>>) {
    let mut pos = from;
    while let Some(Ok((opcode, body))) = bytes.get(pos..).and_then(frame) {
        let offset = pos;
        pos += 9 + body.len();
        match opcode {
            op::DATA_END | op::FOOTER => return,
            op::CHUNK => {
                // A damaged header: the reader finds and reports it itself.
                let Ok(header) = records::chunk(body) else {
                    return;
                };
                let mut buf = spare.try_recv().unwrap_or_default();
                let content = decompress_chunk_into(&header, &mut buf).map(|()| buf);
                if tx.send(Decoded { offset, content }).is_err() {
                    return;
                }
            }
            _ => {}
        }
    }
}

/// Largest uncompressed chunk accepted (rosbag2 writes 768 KiB chunks, the
/// `mcap` CLI 4 MiB); a larger size is taken for damage.
pub const MAX_CHUNK_BYTES: u64 = 256 << 20;

/// Decompresses a chunk's records into `out` (its bytes overwritten, its
/// length set to what was decompressed) and checks their length and CRC.
pub fn decompress_chunk_into(h: &records::Chunk<'_>, out: &mut Vec<u8>) -> Result<(), String> {
    if h.uncompressed_size > MAX_CHUNK_BYTES {
        return Err(format!(
            "it claims {} bytes uncompressed (more than the {MAX_CHUNK_BYTES} accepted)",
            h.uncompressed_size
        ));
    }
    let size = h.uncompressed_size as usize;
    let data = h.data;
    // Streaming decoders capped at the declared size + 1: memory grows with
    // the bytes really decompressed, never with a size read from the file.
    let filled = match h.compression.as_str() {
        "" => {
            out.clear();
            out.extend_from_slice(data);
            out.len()
        }
        "zstd" => zstd::stream::read::Decoder::with_buffer(data)
            .and_then(|d| read_capped(d, out, size + 1))
            .map_err(|e| format!("zstd: {e}"))?,
        "lz4" => lz4::Decoder::new(data)
            .and_then(|d| read_capped(d, out, size + 1))
            .map_err(|e| format!("lz4: {e}"))?,
        other => {
            return Err(format!(
                "unsupported compression {other:?} (zstd, lz4 or none)"
            ))
        }
    };
    out.truncate(filled);
    if filled != size {
        return Err(format!(
            "it decompresses to {filled} bytes, not the {size} its header says"
        ));
    }
    if h.uncompressed_crc != 0 {
        let crc = crc32fast::hash(out);
        if crc != h.uncompressed_crc {
            return Err(format!(
                "CRC of its records is {crc:08x}, not the {:08x} its header says",
                h.uncompressed_crc
            ));
        }
    }
    Ok(())
}

/// Reads `r` to its end or to `cap` bytes into `out`, over the bytes `out`
/// already holds (a reused buffer is not zeroed again: only growth is), and
/// returns how many were read (`out` may be longer: the caller truncates).
fn read_capped(mut r: impl std::io::Read, out: &mut Vec<u8>, cap: usize) -> std::io::Result<usize> {
    let mut filled = 0;
    loop {
        if filled == out.len() {
            if filled >= cap {
                return Ok(filled);
            }
            let grown = (filled.max(1 << 16) * 2).min(cap);
            out.resize(grown, 0);
        }
        let end = out.len().min(cap);
        match r.read(&mut out[filled..end]) {
            Ok(0) => return Ok(filled),
            Ok(n) => filled += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
}
