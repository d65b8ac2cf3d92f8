//! MCAP records with every length bounded before anything is allocated: the framing of the
//! records in a chunk or the summary section, the length fields of a record's strings, and
//! chunk decompression (zstd, lz4) within a cap.
//!
//! The `mcap` crate parses each record's body (`mcap::parse_record`); vlgloc frames the
//! records itself and decompresses chunks itself, because the crate's chunk reader takes no
//! options (`ChunkReader::new`): it grows its buffer to whatever length a record inside a
//! compressed chunk claims (a terabyte claimed is a terabyte asked for) and wraps a length
//! near 2⁶⁴ into a panic. The record parser reserves what a string's length field claims
//! (up to 4 GiB) before reading it, so [`parse`] checks those fields against the body first.

use std::borrow::Cow;
use std::io::Read;

pub const OP_FOOTER: u8 = 0x02;
pub const OP_SCHEMA: u8 = 0x03;
pub const OP_CHANNEL: u8 = 0x04;
pub const OP_MESSAGE: u8 = 0x05;
pub const OP_CHUNK: u8 = 0x06;
pub const OP_MESSAGE_INDEX: u8 = 0x07;
pub const OP_STATISTICS: u8 = 0x0B;
pub const OP_DATA_END: u8 = 0x0F;

/// The opcode and the 8-byte length before every record's body.
pub const RECORD_HEAD: usize = 9;

/// One record framed in a buffer: its opcode, its offset in the buffer, its body.
pub type Framed<'a> = (u8, usize, &'a [u8]);

/// The records of `bytes` (a decompressed chunk, a summary section) in order; an error,
/// naming the offset and the length claimed, where a record runs past the end.
pub fn frames(bytes: &[u8]) -> impl Iterator<Item = Result<Framed<'_>, String>> {
    let mut pos = 0usize;
    let mut failed = false;
    std::iter::from_fn(move || {
        if failed || pos >= bytes.len() {
            return None;
        }
        let left = bytes.len() - pos;
        if left < RECORD_HEAD {
            failed = true;
            return Some(Err(format!(
                "byte {pos}: {left} bytes left, too few for a record's opcode and length"
            )));
        }
        let op = bytes[pos];
        let len = u64::from_le_bytes(bytes[pos + 1..pos + RECORD_HEAD].try_into().expect("8"));
        let room = (left - RECORD_HEAD) as u64;
        if len > room {
            failed = true;
            return Some(Err(format!(
                "byte {pos}: a record (opcode 0x{op:02x}) claims {len} bytes, only {room} are left"
            )));
        }
        let start = pos + RECORD_HEAD;
        let body = &bytes[start..start + len as usize];
        let at = pos;
        pos = start + len as usize;
        Some(Ok((op, at, body)))
    })
}

/// A cursor over a record body for checking its length fields.
struct Lengths<'a> {
    body: &'a [u8],
    pos: usize,
}

impl Lengths<'_> {
    fn skip(&mut self, n: usize, what: &str) -> Result<(), String> {
        if n > self.body.len() - self.pos {
            return Err(format!(
                "{what} needs {n} bytes at byte {} of a {}-byte record",
                self.pos,
                self.body.len()
            ));
        }
        self.pos += n;
        Ok(())
    }

    fn u32(&mut self, what: &str) -> Result<u32, String> {
        let at = self.pos;
        self.skip(4, what)?;
        Ok(u32::from_le_bytes(
            self.body[at..at + 4].try_into().expect("4"),
        ))
    }

    /// A length-prefixed string or map: its length must fit in what is left.
    fn prefixed(&mut self, what: &str) -> Result<(), String> {
        let n = self.u32(what)?;
        let left = self.body.len() - self.pos;
        if n as usize > left {
            return Err(format!(
                "{what} claims {n} bytes, only {left} are left in the record"
            ));
        }
        self.pos += n as usize;
        Ok(())
    }

    /// A map of strings (a channel's metadata): its byte length, then each key and value.
    fn string_map(&mut self, what: &str) -> Result<(), String> {
        let start = self.pos + 4;
        self.prefixed(what)?;
        let mut inner = Lengths {
            body: &self.body[start..self.pos],
            pos: 0,
        };
        while inner.pos < inner.body.len() {
            inner.prefixed("a metadata key")?;
            inner.prefixed("a metadata value")?;
        }
        Ok(())
    }
}

/// Check that the strings of a schema, channel or chunk record claim no more than the body
/// holds (the other records vlgloc parses have none).
fn check_lengths(op: u8, body: &[u8]) -> Result<(), String> {
    let mut c = Lengths { body, pos: 0 };
    match op {
        OP_SCHEMA => {
            c.skip(2, "the schema id")?;
            c.prefixed("the schema name")?;
            c.prefixed("the schema encoding")?;
            c.prefixed("the schema data")
        }
        OP_CHANNEL => {
            c.skip(4, "the channel and schema ids")?;
            c.prefixed("the topic")?;
            c.prefixed("the message encoding")?;
            c.string_map("the channel metadata")
        }
        OP_CHUNK => {
            c.skip(28, "the chunk's times, size and CRC")?;
            c.prefixed("the compression name")
        }
        _ => Ok(()),
    }
}

/// Parse a record body with the `mcap` crate, its length fields checked first.
pub fn parse(op: u8, body: &[u8]) -> Result<mcap::records::Record<'_>, String> {
    check_lengths(op, body)?;
    mcap::parse_record(op, body).map_err(|e| e.to_string())
}

/// The records of a chunk, decompressed: at most `uncompressed_size` bytes, which may be at
/// most `max_bytes`; an error says why the chunk cannot be read (a size beyond the cap, a
/// decompression error, data longer or shorter than declared, a CRC mismatch).
pub fn chunk_data<'a>(
    header: &mcap::records::ChunkHeader,
    data: &'a [u8],
    max_bytes: u64,
) -> Result<Cow<'a, [u8]>, String> {
    let size = header.uncompressed_size;
    if size > max_bytes {
        return Err(format!(
            "its header claims {size} bytes uncompressed, more than the {max_bytes} bytes one record may hold (--max-import-bytes)"
        ));
    }
    let out: Cow<[u8]> = match header.compression.as_str() {
        "" => {
            if data.len() as u64 != size {
                return Err(format!(
                    "uncompressed, {} bytes where its header says {size}",
                    data.len()
                ));
            }
            Cow::Borrowed(data)
        }
        "zstd" => {
            let d =
                zstd::stream::read::Decoder::with_buffer(data).map_err(|e| format!("zstd: {e}"))?;
            Cow::Owned(read_at_most(d, size, "zstd")?)
        }
        "lz4" => {
            let d = lz4::Decoder::new(data).map_err(|e| format!("lz4: {e}"))?;
            Cow::Owned(read_at_most(d, size, "lz4")?)
        }
        other => {
            return Err(format!(
                "compression {other:?}: vlgloc reads zstd, lz4 and uncompressed chunks"
            ));
        }
    };
    if header.uncompressed_crc != 0 {
        let crc = crc32fast::hash(&out);
        if crc != header.uncompressed_crc {
            return Err(format!(
                "CRC {crc:08x} of the records where the header says {:08x}",
                header.uncompressed_crc
            ));
        }
    }
    Ok(out)
}

/// Exactly `size` bytes decompressed from `r`: an error when it yields fewer or more.
fn read_at_most(r: impl Read, size: u64, codec: &str) -> Result<Vec<u8>, String> {
    // Grown as data arrives, not reserved from the header's claim.
    let mut out = Vec::with_capacity(size.min(1 << 20) as usize);
    r.take(size.saturating_add(1))
        .read_to_end(&mut out)
        .map_err(|e| format!("{codec}: {e}"))?;
    match (out.len() as u64).cmp(&size) {
        std::cmp::Ordering::Equal => Ok(out),
        std::cmp::Ordering::Greater => Err(format!(
            "{codec}: decompresses to more than the {size} bytes its header says"
        )),
        std::cmp::Ordering::Less => Err(format!(
            "{codec}: decompresses to {} bytes where its header says {size}",
            out.len()
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_stop_at_a_record_running_past_the_end() {
        let mut b = vec![OP_MESSAGE];
        b.extend_from_slice(&2u64.to_le_bytes());
        b.extend_from_slice(&[1, 2]);
        b.push(OP_SCHEMA);
        b.extend_from_slice(&u64::MAX.to_le_bytes());
        let got: Vec<_> = frames(&b).collect();
        assert_eq!(got[0], Ok((OP_MESSAGE, 0, &[1u8, 2][..])));
        let e = got[1].clone().unwrap_err();
        assert!(
            e.contains("byte 11") && e.contains(&u64::MAX.to_string()),
            "{e}"
        );
        assert_eq!(got.len(), 2);
        assert!(
            frames(&b[..5])
                .next()
                .unwrap()
                .unwrap_err()
                .contains("too few")
        );
    }

    #[test]
    fn string_lengths_are_checked_before_parsing() {
        // A channel: ids, topic "/a", encoding claiming 4 GiB.
        let mut b = vec![1, 0, 1, 0, 2, 0, 0, 0, b'/', b'a'];
        b.extend_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
        let e = parse(OP_CHANNEL, &b).unwrap_err();
        assert!(
            e.contains("message encoding claims 4294967280 bytes"),
            "{e}"
        );
        // Metadata whose value runs past the map.
        let mut b = vec![1, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0];
        b.extend_from_slice(&6u32.to_le_bytes());
        b.extend_from_slice(&0u32.to_le_bytes());
        b.extend_from_slice(&9u32.to_le_bytes());
        let e = parse(OP_CHANNEL, &b).unwrap_err();
        assert!(e.contains("metadata value"), "{e}");
    }
}
