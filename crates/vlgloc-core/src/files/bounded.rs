//! Reading a file that may not be larger than a limit: the size is checked before any of it
//! is read, and the read stops at the limit in case the file grows meanwhile.

use crate::error::{Error, Result};
use std::io::Read;
use std::path::Path;

/// The bytes of `path`, refused (naming `flag`) when larger than `max_bytes`.
pub fn read_within(path: &Path, max_bytes: usize, flag: &str) -> Result<Vec<u8>> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let too_large = |n: u64| {
        Error::format(
            path.display().to_string(),
            format!("the file is {n} bytes; at most {max_bytes} are allowed ({flag})"),
        )
    };
    let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    if len > max_bytes as u64 {
        return Err(too_large(len));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(max_bytes as u64 + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if bytes.len() > max_bytes {
        return Err(too_large(bytes.len() as u64));
    }
    Ok(bytes)
}

/// [`read_within`] as UTF-8 text.
pub fn read_text_within(path: &Path, max_bytes: usize, flag: &str) -> Result<String> {
    String::from_utf8(read_within(path, max_bytes, flag)?).map_err(|e| {
        Error::format(
            path.display().to_string(),
            format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_files_are_refused_unread() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f.json");
        std::fs::write(&p, "0123456789").unwrap();
        assert_eq!(read_text_within(&p, 10, "--x").unwrap(), "0123456789");
        let e = read_within(&p, 9, "--max-map-bytes")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("10 bytes; at most 9") && e.contains("--max-map-bytes"),
            "{e}"
        );
    }
}
