//! The raw read the solve throughput is measured against: every message of
//! an MCAP bag through the `mcap` crate's `MessageStream` over a memory map
//! (chunk decompression included), nothing else. Prints the message count
//! and the payload bytes (so the read cannot be optimised away).
//!
//! Usage: cargo run --release --example raw_read -- BAG.mcap

fn main() {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: raw_read BAG.mcap");
        std::process::exit(2);
    };
    let file = match std::fs::File::open(&path) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: cannot open {path}: {e}");
            std::process::exit(1);
        }
    };
    // SAFETY: the bag is not modified while it is read (as for any reader).
    let map = match unsafe { memmap2::Mmap::map(&file) } {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: cannot map {path}: {e}");
            std::process::exit(1);
        }
    };
    let stream = match mcap::MessageStream::new(&map) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {path}: {e}");
            std::process::exit(1);
        }
    };
    let (mut n, mut bytes) = (0u64, 0u64);
    for m in stream {
        match m {
            Ok(m) => {
                n += 1;
                bytes += m.data.len() as u64;
            }
            Err(e) => {
                eprintln!("error: {path}: {e}");
                std::process::exit(1);
            }
        }
    }
    println!("{n} messages, {bytes} payload bytes");
}
