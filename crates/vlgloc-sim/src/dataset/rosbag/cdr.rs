//! Reading OMG CDR, the serialisation of ROS 2 messages in bags.
//!
//! A serialised message starts with a 4-byte encapsulation header: two bytes naming the
//! representation (`00 00` CDR big-endian, `00 01` CDR little-endian: classic CDR, XCDR1,
//! what ROS 2's rmw implementations write), then two option bytes. After it, every
//! primitive is aligned to its own size *relative to the start of the payload*, i.e. the
//! byte after the header. Strings are a `u32` length that counts the terminating NUL, the
//! bytes and the NUL; sequences are a `u32` element count and the elements; fixed arrays
//! are just the elements. Every length is checked against the bytes left before anything
//! is allocated for it.
//!
//! **XCDR2 is refused** (`00 06` … `00 0b`: PLAIN_CDR2, DELIMITED_CDR2, PL_CDR2, each big-
//! and little-endian), with an error naming the encapsulation. Its layout depends on more
//! than the encapsulation says: a nested struct of an appendable type, and every sequence of
//! structs (a TFMessage's transforms), starts with a DHEADER (its byte count), a mutable
//! type's members with EMHEADERs, and whether a nested type is final, appendable or mutable
//! is in the writer's type definitions, which a bag does not record. Read as classic CDR
//! such a message gives wrong values without an error, so none is read.

/// What went wrong, with the payload offset where it did.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CdrError {
    /// Byte offset in the serialised message (encapsulation header included).
    pub offset: usize,
    pub detail: String,
}

impl std::fmt::Display for CdrError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "byte {}: {}", self.offset, self.detail)
    }
}

pub type CdrResult<T> = std::result::Result<T, CdrError>;

/// A cursor over one serialised message.
#[derive(Clone, Debug)]
pub struct CdrReader<'a> {
    /// The payload: the bytes after the encapsulation header.
    payload: &'a [u8],
    pos: usize,
    little_endian: bool,
}

const HEADER_LEN: usize = 4;

/// The XCDR2 representation of an encapsulation id (its second byte), if it is one.
fn xcdr2_name(id: u8) -> Option<&'static str> {
    match id {
        6 => Some("PLAIN_CDR2, big-endian"),
        7 => Some("PLAIN_CDR2, little-endian"),
        8 => Some("DELIMITED_CDR2, big-endian"),
        9 => Some("DELIMITED_CDR2, little-endian"),
        10 => Some("PL_CDR2, big-endian"),
        11 => Some("PL_CDR2, little-endian"),
        _ => None,
    }
}

/// Whether `data` is serialised as XCDR2 (which [`CdrReader::new`] refuses).
pub fn is_xcdr2(data: &[u8]) -> bool {
    data.len() >= 2 && data[0] == 0 && xcdr2_name(data[1]).is_some()
}

/// Why an XCDR2 message is not read, naming its encapsulation.
pub fn xcdr2_refusal(data: &[u8]) -> Option<String> {
    let name = xcdr2_name(*data.get(1)?).filter(|_| data[0] == 0)?;
    Some(format!(
        "XCDR2 encapsulation 00 {:02x} ({name}) is not decoded: vlgloc reads classic CDR (XCDR1: 00 00 big-endian, 00 01 little-endian), what ROS 2's rmw implementations write; XCDR2's delimiters depend on the writer's type definitions, which a bag does not record",
        data[1]
    ))
}

impl<'a> CdrReader<'a> {
    /// Read the encapsulation header of `data`.
    pub fn new(data: &'a [u8]) -> CdrResult<CdrReader<'a>> {
        if data.len() < HEADER_LEN {
            return Err(CdrError {
                offset: 0,
                detail: format!(
                    "{} bytes: too short for the 4-byte CDR encapsulation header",
                    data.len()
                ),
            });
        }
        if let Some(why) = xcdr2_refusal(data) {
            return Err(CdrError {
                offset: 0,
                detail: why,
            });
        }
        let little_endian = match [data[0], data[1]] {
            [0, 0] => false,
            [0, 1] => true,
            other => {
                return Err(CdrError {
                    offset: 0,
                    detail: format!(
                        "unknown CDR encapsulation {:02x} {:02x} (expected 00 00 or 00 01, classic CDR)",
                        other[0], other[1]
                    ),
                });
            }
        };
        Ok(CdrReader {
            payload: &data[HEADER_LEN..],
            pos: 0,
            little_endian,
        })
    }

    pub fn is_little_endian(&self) -> bool {
        self.little_endian
    }

    /// Bytes not yet read.
    pub fn remaining(&self) -> usize {
        self.payload.len() - self.pos
    }

    fn error(&self, detail: impl Into<String>) -> CdrError {
        CdrError {
            offset: self.pos + HEADER_LEN,
            detail: detail.into(),
        }
    }

    fn align(&mut self, size: usize) -> CdrResult<()> {
        let padded = self.pos.div_ceil(size) * size;
        if padded > self.payload.len() {
            return Err(self.error("the message ends inside alignment padding"));
        }
        self.pos = padded;
        Ok(())
    }

    fn take(&mut self, n: usize, what: &str) -> CdrResult<&'a [u8]> {
        if n > self.remaining() {
            return Err(self.error(format!(
                "{what} needs {n} bytes, only {} left",
                self.remaining()
            )));
        }
        let s = &self.payload[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn fixed<const N: usize>(&mut self, what: &str) -> CdrResult<[u8; N]> {
        self.align(N)?;
        let mut b: [u8; N] = self.take(N, what)?.try_into().expect("N bytes");
        if !self.little_endian {
            b.reverse();
        }
        Ok(b)
    }

    pub fn u8(&mut self) -> CdrResult<u8> {
        Ok(self.take(1, "a uint8")?[0])
    }

    pub fn bool(&mut self) -> CdrResult<bool> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            v => Err(self.error(format!("a bool must be 0 or 1, got {v}"))),
        }
    }

    pub fn u16(&mut self) -> CdrResult<u16> {
        Ok(u16::from_le_bytes(self.fixed("a uint16")?))
    }

    pub fn u32(&mut self) -> CdrResult<u32> {
        Ok(u32::from_le_bytes(self.fixed("a uint32")?))
    }

    pub fn i32(&mut self) -> CdrResult<i32> {
        Ok(i32::from_le_bytes(self.fixed("an int32")?))
    }

    pub fn u64(&mut self) -> CdrResult<u64> {
        Ok(u64::from_le_bytes(self.fixed("a uint64")?))
    }

    pub fn f32(&mut self) -> CdrResult<f32> {
        Ok(f32::from_le_bytes(self.fixed("a float32")?))
    }

    pub fn f64(&mut self) -> CdrResult<f64> {
        Ok(f64::from_le_bytes(self.fixed("a float64")?))
    }

    /// A sequence's element count, checked against the bytes left (`elem_size` each).
    pub fn sequence_len(&mut self, elem_size: usize) -> CdrResult<usize> {
        let n = self.u32()? as usize;
        if n.saturating_mul(elem_size.max(1)) > self.remaining() {
            return Err(self.error(format!(
                "a sequence of {n} elements of {elem_size} bytes does not fit in the {} bytes left",
                self.remaining()
            )));
        }
        Ok(n)
    }

    /// A string: length with the NUL, the bytes, the NUL. A length of 0 (some writers
    /// use it for an empty string) is accepted as empty.
    pub fn string(&mut self) -> CdrResult<String> {
        let n = self.sequence_len(1)?;
        if n == 0 {
            return Ok(String::new());
        }
        let bytes = self.take(n, "a string")?;
        let (text, nul) = bytes.split_at(n - 1);
        if nul != [0] {
            return Err(self.error("a string is not NUL-terminated"));
        }
        String::from_utf8(text.to_vec()).map_err(|e| self.error(format!("a string: {e}")))
    }

    /// A `uint8[]` / `byte[]` sequence.
    pub fn bytes(&mut self) -> CdrResult<&'a [u8]> {
        let n = self.sequence_len(1)?;
        self.take(n, "a byte sequence")
    }

    /// A `float32[]` sequence.
    pub fn f32_sequence(&mut self) -> CdrResult<Vec<f32>> {
        let n = self.sequence_len(4)?;
        (0..n).map(|_| self.f32()).collect()
    }

    /// A fixed `float64[N]` array.
    pub fn f64_array<const N: usize>(&mut self) -> CdrResult<[f64; N]> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.f64()?;
        }
        Ok(out)
    }
}

/// Writing CDR, for tests of the decoders (little- or big-endian, classic alignment).
#[derive(Clone, Debug)]
pub struct CdrWriter {
    buf: Vec<u8>,
    little_endian: bool,
}

impl CdrWriter {
    pub fn new(little_endian: bool) -> CdrWriter {
        CdrWriter {
            buf: vec![0, u8::from(little_endian), 0, 0],
            little_endian,
        }
    }

    fn align(&mut self, size: usize) {
        while !(self.buf.len() - HEADER_LEN).is_multiple_of(size) {
            self.buf.push(0);
        }
    }

    fn put<const N: usize>(&mut self, mut b: [u8; N]) -> &mut Self {
        self.align(N);
        if !self.little_endian {
            b.reverse();
        }
        self.buf.extend_from_slice(&b);
        self
    }

    pub fn u8(&mut self, v: u8) -> &mut Self {
        self.buf.push(v);
        self
    }

    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.put(v.to_le_bytes())
    }

    pub fn i32(&mut self, v: i32) -> &mut Self {
        self.put(v.to_le_bytes())
    }

    pub fn f32(&mut self, v: f32) -> &mut Self {
        self.put(v.to_le_bytes())
    }

    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.put(v.to_le_bytes())
    }

    pub fn string(&mut self, s: &str) -> &mut Self {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
        self
    }

    pub fn bytes(&mut self, b: &[u8]) -> &mut Self {
        self.u32(b.len() as u32);
        self.buf.extend_from_slice(b);
        self
    }

    pub fn finish(&self) -> Vec<u8> {
        self.buf.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_is_relative_to_the_payload() {
        // u8, then a f64 at payload offset 8 (not file offset 8), both endiannesses.
        for le in [true, false] {
            let mut w = CdrWriter::new(le);
            w.u8(7).f64(1.5).string("ab").u32(3);
            let data = w.finish();
            assert_eq!(data.len(), 4 + 8 + 8 + 4 + 3 + 1 + 4);
            let mut r = CdrReader::new(&data).unwrap();
            assert_eq!(r.is_little_endian(), le);
            assert_eq!(r.u8().unwrap(), 7);
            assert_eq!(r.f64().unwrap(), 1.5);
            assert_eq!(r.string().unwrap(), "ab");
            assert_eq!(r.u32().unwrap(), 3);
            assert_eq!(r.remaining(), 0);
        }
    }

    #[test]
    fn big_endian_bytes_by_hand() {
        // 00 00 = CDR big-endian; int32 -2, uint32 0x01020304, float32 1.0.
        let data = [
            0, 0, 0, 0, 0xff, 0xff, 0xff, 0xfe, 1, 2, 3, 4, 0x3f, 0x80, 0, 0,
        ];
        let mut r = CdrReader::new(&data).unwrap();
        assert_eq!(r.i32().unwrap(), -2);
        assert_eq!(r.u32().unwrap(), 0x0102_0304);
        assert_eq!(r.f32().unwrap(), 1.0);
    }

    #[test]
    fn xcdr2_is_refused_naming_the_encapsulation() {
        // 00 06 … 00 0b: PLAIN_CDR2, DELIMITED_CDR2 and PL_CDR2, big- and little-endian. Even
        // a plain one cannot be read safely: whether a nested struct or a sequence of them
        // starts with a DHEADER depends on the writer's type definitions.
        let mut data = vec![0, 0, 0, 0];
        data.extend_from_slice(&5u32.to_le_bytes());
        data.extend_from_slice(&2.25f64.to_le_bytes());
        for (id, name) in [
            (6, "PLAIN_CDR2"),
            (7, "PLAIN_CDR2"),
            (8, "DELIMITED_CDR2"),
            (9, "DELIMITED_CDR2"),
            (10, "PL_CDR2"),
            (11, "PL_CDR2"),
        ] {
            data[1] = id;
            let e = CdrReader::new(&data).unwrap_err();
            assert_eq!(e.offset, 0);
            assert!(
                e.detail.contains("XCDR2")
                    && e.detail.contains(&format!("00 {id:02x}"))
                    && e.detail.contains(name),
                "{e}"
            );
            assert!(is_xcdr2(&data));
        }
        data[1] = 1;
        assert!(!is_xcdr2(&data));
    }

    #[test]
    fn errors_name_the_byte_and_the_problem() {
        assert!(
            CdrReader::new(&[0, 1])
                .unwrap_err()
                .detail
                .contains("too short")
        );
        assert!(
            CdrReader::new(&[0, 12, 0, 0])
                .unwrap_err()
                .detail
                .contains("unknown CDR encapsulation")
        );
        // A sequence claiming more elements than the message holds.
        let mut w = CdrWriter::new(true);
        w.u32(1000);
        let data = w.finish();
        let e = CdrReader::new(&data).unwrap().f32_sequence().unwrap_err();
        assert!(e.detail.contains("1000 elements"), "{e}");
        assert_eq!(e.offset, 8);
        // A string without its NUL.
        let data = [0, 1, 0, 0, 2, 0, 0, 0, b'a', b'b'];
        let e = CdrReader::new(&data).unwrap().string().unwrap_err();
        assert!(e.to_string().contains("NUL"), "{e}");
        // Truncated in the middle of a f64.
        let data = [0, 1, 0, 0, 0, 0, 0, 0, 1, 2];
        assert!(CdrReader::new(&data).unwrap().f64().is_err());
        // An empty string written as length 0.
        let data = [0, 1, 0, 0, 0, 0, 0, 0];
        assert_eq!(CdrReader::new(&data).unwrap().string().unwrap(), "");
    }
}
