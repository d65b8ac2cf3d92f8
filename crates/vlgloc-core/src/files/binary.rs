//! Little-endian binary files with a CRC-32 over every byte: the writer and the reader of
//! the prepared-map cache. Arrays are written as raw little-endian slices and read back in
//! chunks straight into their vectors, so loading a large table needs no second copy of
//! it; every length read is checked against the bytes the file still holds before anything
//! is allocated, so a damaged length is an error, never a huge allocation or a panic.

use crate::error::{Error, Result};
use std::io::{Read, Write};

/// Bytes converted per chunk when reading or writing an array.
const CHUNK: usize = 1 << 16;

/// Writes values and keeps the CRC-32 of everything written.
pub struct BinWriter<W: Write> {
    out: W,
    crc: crc32fast::Hasher,
    written: u64,
}

impl<W: Write> BinWriter<W> {
    pub fn new(out: W) -> BinWriter<W> {
        BinWriter {
            out,
            crc: crc32fast::Hasher::new(),
            written: 0,
        }
    }

    pub fn bytes(&mut self, b: &[u8]) -> std::io::Result<()> {
        self.crc.update(b);
        self.written += b.len() as u64;
        self.out.write_all(b)
    }

    pub fn u32(&mut self, v: u32) -> std::io::Result<()> {
        self.bytes(&v.to_le_bytes())
    }

    pub fn u64(&mut self, v: u64) -> std::io::Result<()> {
        self.bytes(&v.to_le_bytes())
    }

    pub fn f64(&mut self, v: f64) -> std::io::Result<()> {
        self.bytes(&v.to_le_bytes())
    }

    /// A length-prefixed array of `N`-byte values, each encoded by `enc`.
    fn array<T: Copy, const N: usize>(
        &mut self,
        values: &[T],
        enc: impl Fn(T) -> [u8; N],
    ) -> std::io::Result<()> {
        self.u64(values.len() as u64)?;
        let mut buf = Vec::with_capacity(CHUNK);
        for chunk in values.chunks(CHUNK / N) {
            buf.clear();
            buf.extend(chunk.iter().flat_map(|&v| enc(v)));
            self.bytes(&buf)?;
        }
        Ok(())
    }

    pub fn u8s(&mut self, v: &[u8]) -> std::io::Result<()> {
        self.array(v, |b| [b])
    }

    pub fn u16s(&mut self, v: &[u16]) -> std::io::Result<()> {
        self.array(v, u16::to_le_bytes)
    }

    pub fn u32s(&mut self, v: &[u32]) -> std::io::Result<()> {
        self.array(v, u32::to_le_bytes)
    }

    pub fn f64s(&mut self, v: &[f64]) -> std::io::Result<()> {
        self.array(v, f64::to_le_bytes)
    }

    /// The CRC-32 of everything written so far, appended; the bytes written in all.
    pub fn finish(mut self) -> std::io::Result<u64> {
        let crc = self.crc.clone().finalize();
        self.bytes(&crc.to_le_bytes())?;
        self.out.flush()?;
        Ok(self.written)
    }
}

/// Reads what [`BinWriter`] wrote, checking lengths against the bytes left and, at the end,
/// the CRC-32. `what` names the file in errors.
pub struct BinReader<R: Read> {
    input: R,
    crc: crc32fast::Hasher,
    /// Bytes left before the trailing CRC.
    left: u64,
    what: String,
}

impl<R: Read> BinReader<R> {
    /// A reader of `total` bytes (the file's length, CRC included).
    pub fn new(input: R, total: u64, what: impl Into<String>) -> Result<BinReader<R>> {
        let what = what.into();
        let left = total
            .checked_sub(4)
            .ok_or_else(|| Error::invalid(format!("{what}: {total} bytes, too short")))?;
        Ok(BinReader {
            input,
            crc: crc32fast::Hasher::new(),
            left,
            what,
        })
    }

    fn damaged(&self, field: &str, detail: impl std::fmt::Display) -> Error {
        Error::invalid(format!("{}: {field}: {detail}", self.what))
    }

    pub fn bytes(&mut self, field: &str, out: &mut [u8]) -> Result<()> {
        if out.len() as u64 > self.left {
            return Err(self.damaged(field, "truncated"));
        }
        self.input
            .read_exact(out)
            .map_err(|e| self.damaged(field, e))?;
        self.left -= out.len() as u64;
        self.crc.update(out);
        Ok(())
    }

    pub fn u32(&mut self, field: &str) -> Result<u32> {
        let mut b = [0; 4];
        self.bytes(field, &mut b)?;
        Ok(u32::from_le_bytes(b))
    }

    pub fn u64(&mut self, field: &str) -> Result<u64> {
        let mut b = [0; 8];
        self.bytes(field, &mut b)?;
        Ok(u64::from_le_bytes(b))
    }

    pub fn f64(&mut self, field: &str) -> Result<f64> {
        let mut b = [0; 8];
        self.bytes(field, &mut b)?;
        Ok(f64::from_le_bytes(b))
    }

    /// A count written as u64, at most `max`.
    pub fn count(&mut self, field: &str, max: usize) -> Result<usize> {
        let n = self.u64(field)?;
        usize::try_from(n)
            .ok()
            .filter(|&n| n <= max)
            .ok_or_else(|| self.damaged(field, format!("{n} is more than {max}")))
    }

    /// A length-prefixed array of `N`-byte values, each decoded by `dec`; the length must fit
    /// in the bytes left.
    fn array<T: Copy + Default, const N: usize>(
        &mut self,
        field: &str,
        dec: impl Fn([u8; N]) -> T,
    ) -> Result<Vec<T>> {
        let n = self.u64(field)?;
        if n.checked_mul(N as u64).is_none_or(|b| b > self.left) {
            return Err(self.damaged(field, format!("{n} values do not fit in the file")));
        }
        let mut out = vec![T::default(); n as usize];
        let mut buf = vec![0u8; CHUNK];
        for chunk in out.chunks_mut(CHUNK / N) {
            let b = &mut buf[..chunk.len() * N];
            self.bytes(field, b)?;
            for (v, raw) in chunk.iter_mut().zip(b.chunks_exact(N)) {
                *v = dec(raw.try_into().expect("N bytes"));
            }
        }
        Ok(out)
    }

    pub fn u8s(&mut self, field: &str) -> Result<Vec<u8>> {
        self.array(field, |[b]| b)
    }

    pub fn u16s(&mut self, field: &str) -> Result<Vec<u16>> {
        self.array(field, u16::from_le_bytes)
    }

    pub fn u32s(&mut self, field: &str) -> Result<Vec<u32>> {
        self.array(field, u32::from_le_bytes)
    }

    pub fn f64s(&mut self, field: &str) -> Result<Vec<f64>> {
        self.array(field, f64::from_le_bytes)
    }

    /// Check that everything was read and the trailing CRC-32 matches.
    pub fn finish(mut self) -> Result<()> {
        if self.left != 0 {
            return Err(self.damaged("end", format!("{} bytes left over", self.left)));
        }
        let mut b = [0; 4];
        self.input
            .read_exact(&mut b)
            .map_err(|e| self.damaged("checksum", e))?;
        let expected = self.crc.clone().finalize();
        if u32::from_le_bytes(b) != expected {
            return Err(self.damaged("checksum", "does not match the content"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn written() -> Vec<u8> {
        let mut out = vec![];
        let mut w = BinWriter::new(&mut out);
        w.u32(7).unwrap();
        w.u16s(&(0..100_000).map(|i| i as u16).collect::<Vec<_>>())
            .unwrap();
        w.f64s(&[1.5, -0.25]).unwrap();
        w.finish().unwrap();
        out
    }

    fn read(bytes: &[u8]) -> Result<(u32, Vec<u16>, Vec<f64>)> {
        let mut r = BinReader::new(bytes, bytes.len() as u64, "test")?;
        let v = (r.u32("a")?, r.u16s("b")?, r.f64s("c")?);
        r.finish()?;
        Ok(v)
    }

    #[test]
    fn round_trip() {
        let (a, b, c) = read(&written()).unwrap();
        assert_eq!(a, 7);
        assert_eq!(b.len(), 100_000);
        assert!(b.iter().enumerate().all(|(i, &v)| v == i as u16));
        assert_eq!(c, [1.5, -0.25]);
    }

    #[test]
    fn damage_is_an_error() {
        let good = written();
        for cut in [0, 3, 10, good.len() / 2, good.len() - 1] {
            let e = read(&good[..cut]).unwrap_err().to_string();
            assert!(e.starts_with("test: "), "{e}");
        }
        let mut flipped = good.clone();
        flipped[1000] ^= 1;
        let e = read(&flipped).unwrap_err().to_string();
        assert!(e.contains("checksum"), "{e}");
        // A length claiming more than the file holds is refused before any allocation.
        let mut long = good;
        long[4..12].copy_from_slice(&u64::MAX.to_le_bytes());
        let e = read(&long).unwrap_err().to_string();
        assert!(e.contains("do not fit"), "{e}");
    }
}
