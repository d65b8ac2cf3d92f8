//! The Tesseract process: its version, and one run on a PNG given on stdin, with a timeout.

use crate::vlm::{OcrConfig, VlmError, VlmResult};
use std::io::Write;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const NOT_FOUND_HINT: &str =
    "install Debian's tesseract-ocr (apt-get install tesseract-ocr) or set VLGLOC_TESSERACT";

/// The first line of `tesseract --version`.
pub fn tesseract_version(exe: &std::path::Path) -> Result<String, String> {
    let out = Command::new(exe)
        .arg("--version")
        .stdin(Stdio::null())
        .output()
        .map_err(|e| format!("cannot run {}: {e}; {NOT_FOUND_HINT}", exe.display()))?;
    // Older versions print the version on stderr.
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    text.lines()
        .find(|l| l.to_lowercase().starts_with("tesseract"))
        .map(|l| l.trim().to_string())
        .ok_or_else(|| format!("{} --version printed no version", exe.display()))
}

/// Whether Tesseract can be run (for tests that need it).
pub fn tesseract_available() -> bool {
    tesseract_version(std::path::Path::new("tesseract")).is_ok()
}

/// Run Tesseract on a PNG given on stdin, with page segmentation mode `psm`; its text, or
/// with `tsv` its TSV output (a row per word with its box).
pub fn run_tesseract(
    cfg: &OcrConfig,
    png: &[u8],
    psm: u32,
    camera: &str,
    tsv: bool,
) -> VlmResult<String> {
    let err = |detail: String| VlmError::Ocr {
        camera: camera.to_string(),
        detail,
    };
    let psm = psm.to_string();
    let mut args = vec!["stdin", "stdout", "--psm", &psm, "-l", &cfg.language];
    if tsv {
        args.push("tsv");
    }
    let mut child = Command::new(&cfg.tesseract)
        .args(&args)
        .env("OMP_THREAD_LIMIT", "1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| {
            err(format!(
                "cannot run {}: {e}; {NOT_FOUND_HINT}",
                cfg.tesseract.display()
            ))
        })?;
    let mut stdin = child.stdin.take().expect("piped");
    let png = png.to_vec();
    let writer = std::thread::spawn(move || {
        let _ = stdin.write_all(&png);
    });
    let stdout = child.stdout.take().expect("piped");
    let stderr = child.stderr.take().expect("piped");
    let read_out = std::thread::spawn(move || read_all(stdout));
    let read_err = std::thread::spawn(move || read_all(stderr));
    let deadline = Instant::now() + cfg.timeout;
    let status = loop {
        match child.try_wait() {
            Ok(Some(s)) => break s,
            Ok(None) if Instant::now() >= deadline => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(err(format!(
                    "tesseract did not finish within {:.0} s",
                    cfg.timeout.as_secs_f64()
                )));
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(5)),
            Err(e) => return Err(err(format!("waiting for tesseract: {e}"))),
        }
    };
    let _ = writer.join();
    let out = read_out.join().unwrap_or_default();
    let errs = read_err.join().unwrap_or_default();
    if !status.success() {
        return Err(err(format!(
            "tesseract failed ({status}): {}",
            String::from_utf8_lossy(&errs).trim()
        )));
    }
    Ok(String::from_utf8_lossy(&out).into_owned())
}

fn read_all(mut r: impl std::io::Read) -> Vec<u8> {
    let mut v = vec![];
    let _ = r.read_to_end(&mut v);
    v
}
