//! What the importer tests share: an allocator that records each thread's largest request,
//! a runner that bounds a case's time and reports its largest allocation, and hand-built
//! MCAP files.

#![allow(dead_code, reason = "each test file uses a part")]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::time::Duration;

/// The system allocator, noting the largest single request of each thread.
pub struct Tracking;

thread_local! {
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

fn note(size: usize) {
    let _ = LARGEST.try_with(|c| {
        if size > c.get() {
            c.set(size);
        }
    });
}

// SAFETY: every call is passed on to `System` unchanged; the bookkeeping touches only a
// const-initialised thread-local `Cell` (no allocation, no destructor).
unsafe impl GlobalAlloc for Tracking {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        // SAFETY: the caller's contract, passed on.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        // SAFETY: the caller's contract, passed on.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract, passed on.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(new_size);
        // SAFETY: the caller's contract, passed on.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Run `f` on a thread of its own; its result and the largest single allocation it asked
/// for. Panics (failing the test) when `f` panics or takes longer than `limit`.
pub fn bounded<T: Send + 'static>(
    limit: Duration,
    f: impl FnOnce() -> T + Send + 'static,
) -> (T, usize) {
    let (tx, rx) = std::sync::mpsc::channel();
    let handle = std::thread::spawn(move || {
        LARGEST.with(|c| c.set(0));
        let out = f();
        let largest = LARGEST.with(Cell::get);
        let _ = tx.send((out, largest));
    });
    match rx.recv_timeout(limit) {
        Ok(r) => {
            handle.join().expect("the case's thread ended");
            r
        }
        Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
            panic!("the case did not finish within {limit:?}")
        }
        Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => match handle.join() {
            Err(payload) => std::panic::resume_unwind(payload),
            Ok(()) => panic!("the case ended without a result"),
        },
    }
}

// ---------------------------------------------------------------------------------------
// MCAP by hand (the record layouts of the MCAP specification, little-endian)

pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

pub fn string(out: &mut Vec<u8>, s: &str) {
    out.extend_from_slice(&(s.len() as u32).to_le_bytes());
    out.extend_from_slice(s.as_bytes());
}

/// A record: opcode, body length, body.
pub fn record(op: u8, body: &[u8]) -> Vec<u8> {
    let mut r = vec![op];
    r.extend_from_slice(&(body.len() as u64).to_le_bytes());
    r.extend_from_slice(body);
    r
}

pub fn header_record() -> Vec<u8> {
    let mut b = vec![];
    string(&mut b, "ros2");
    string(&mut b, "by hand");
    record(0x01, &b)
}

pub fn schema_record(id: u16, name: &str) -> Vec<u8> {
    let mut b = id.to_le_bytes().to_vec();
    string(&mut b, name);
    string(&mut b, "ros2msg");
    b.extend_from_slice(&0u32.to_le_bytes());
    record(0x03, &b)
}

pub fn channel_record(id: u16, schema: u16, topic: &str) -> Vec<u8> {
    let mut b = id.to_le_bytes().to_vec();
    b.extend_from_slice(&schema.to_le_bytes());
    string(&mut b, topic);
    string(&mut b, "cdr");
    b.extend_from_slice(&0u32.to_le_bytes());
    record(0x04, &b)
}

pub fn message_record(channel: u16, log_time: u64, data: &[u8]) -> Vec<u8> {
    let mut b = channel.to_le_bytes().to_vec();
    b.extend_from_slice(&0u32.to_le_bytes());
    b.extend_from_slice(&log_time.to_le_bytes());
    b.extend_from_slice(&log_time.to_le_bytes());
    b.extend_from_slice(data);
    record(0x05, &b)
}

/// A chunk record holding `compressed` (the records, compressed with `compression`), whose
/// header claims `uncompressed_size` bytes.
pub fn chunk_record(compression: &str, uncompressed_size: u64, compressed: &[u8]) -> Vec<u8> {
    let mut b = vec![];
    b.extend_from_slice(&0u64.to_le_bytes());
    b.extend_from_slice(&u64::MAX.to_le_bytes());
    b.extend_from_slice(&uncompressed_size.to_le_bytes());
    b.extend_from_slice(&0u32.to_le_bytes()); // no CRC
    string(&mut b, compression);
    b.extend_from_slice(&(compressed.len() as u64).to_le_bytes());
    b.extend_from_slice(compressed);
    record(0x06, &b)
}

pub fn compress(compression: &str, records: &[u8]) -> Vec<u8> {
    use std::io::Write;
    match compression {
        "zstd" => zstd::encode_all(records, 3).unwrap(),
        "lz4" => {
            let mut e = lz4::EncoderBuilder::new().build(Vec::new()).unwrap();
            e.write_all(records).unwrap();
            let (out, r) = e.finish();
            r.unwrap();
            out
        }
        "" => records.to_vec(),
        other => panic!("{other}"),
    }
}

/// A file of `records` between the header and a data end, with a footer without summary.
pub fn mcap_file(records: &[Vec<u8>]) -> Vec<u8> {
    let mut f = MAGIC.to_vec();
    f.extend(header_record());
    for r in records {
        f.extend_from_slice(r);
    }
    f.extend(record(0x0F, &0u32.to_le_bytes()));
    let mut footer = vec![];
    footer.extend_from_slice(&0u64.to_le_bytes());
    footer.extend_from_slice(&0u64.to_le_bytes());
    footer.extend_from_slice(&0u32.to_le_bytes());
    f.extend(record(0x02, &footer));
    f.extend_from_slice(MAGIC);
    f
}
