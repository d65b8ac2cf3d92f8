//! Crash-safe file writes, and removing what a crash in the middle of one leaves behind.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Marks the temporary files of [`write_atomic`]: `.<name>.tmp-<pid>-<n>`.
const TMP_MARK: &str = ".tmp-";

/// Write a file so that a crash at any point leaves either the old or the new content:
/// write a temporary file in the same directory, fsync it, rename it over the target,
/// then fsync the directory. Every failure, the directory's fsync included, is an error:
/// the caller must not report the write as durable.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |f| f.write_all(bytes), sync_dir)
}

/// [`write_atomic`] with the content written by `write` into the (buffered) temporary file,
/// for files too large to hold in memory twice.
pub fn write_atomic_streamed(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    write_atomic_with(
        path,
        |f| {
            let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
            write(&mut w)?;
            w.flush()
        },
        sync_dir,
    )
}

fn sync_dir(dir: &Path) -> std::io::Result<()> {
    std::fs::File::open(dir)?.sync_all()
}

fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
    sync_dir: impl Fn(&Path) -> std::io::Result<()>,
) -> Result<()> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    // Unique per write, so concurrent writes of one path never share a temporary file.
    let tmp = dir.join(format!(
        ".{file_name}{TMP_MARK}{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let written = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        write(&mut f)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    sync_dir(dir).map_err(|e| {
        Error::io(
            dir,
            std::io::Error::new(
                e.kind(),
                format!(
                    "{} was written but the directory could not be synced, so the write may not survive a crash: {e}",
                    path.display()
                ),
            ),
        )
    })
}

/// Remove the temporary files an interrupted [`write_atomic`] left in `dir` (those of
/// processes that are no longer running); the paths removed.
pub fn remove_stale_temp_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(vec![]),
        Err(e) => return Err(Error::io(dir, e)),
    };
    let mut removed = vec![];
    for entry in entries.filter_map(|e| e.ok()) {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(pid) = temp_file_pid(&name) else {
            continue;
        };
        // Ours or another live writer's: a write may be in progress.
        if pid == std::process::id() || process_is_running(pid) {
            continue;
        }
        let path = entry.path();
        std::fs::remove_file(&path).map_err(|e| Error::io(&path, e))?;
        removed.push(path);
    }
    Ok(removed)
}

/// The writer's pid of a `.<name>.tmp-<pid>-<n>` file name.
fn temp_file_pid(name: &str) -> Option<u32> {
    if !name.starts_with('.') {
        return None;
    }
    let (_, tail) = name.rsplit_once(TMP_MARK)?;
    // Older writers used `.tmp-<pid>` without a counter.
    let pid = tail.split('-').next()?;
    pid.parse().ok()
}

fn process_is_running(pid: u32) -> bool {
    let proc = Path::new("/proc");
    proc.is_dir() && proc.join(pid.to_string()).exists()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_replace_and_leave_nothing_behind() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.json");
        write_atomic(&p, b"1").unwrap();
        write_atomic(&p, b"2").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"2");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_directory_sync_failure_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.json");
        let e = write_atomic_with(
            &p,
            |f| f.write_all(b"1"),
            |_| Err(std::io::Error::other("EIO")),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("could not be synced") && e.contains("EIO"),
            "{e}"
        );
    }

    #[test]
    fn stale_temporary_files_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        // pid 4194304 is above Linux's pid_max: never running.
        let stale = dir.path().join(".footprints.geojson.tmp-4194304-3");
        let old_style = dir.path().join(".x.geojson.tmp-4194304");
        let ours = dir.path().join(format!(".y.tmp-{}-0", std::process::id()));
        let kept = dir.path().join("footprints.geojson");
        for p in [&stale, &old_style, &ours, &kept] {
            std::fs::write(p, "x").unwrap();
        }
        let mut removed = remove_stale_temp_files(dir.path()).unwrap();
        removed.sort();
        let mut expected = vec![stale, old_style];
        expected.sort();
        assert_eq!(removed, expected);
        assert!(ours.exists() && kept.exists());
    }
}
