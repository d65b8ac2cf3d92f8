//! Reading one image: Tesseract reads flat, level text well and perspective text poorly, so
//! the image's sign plates, rectified ([`super::plates`]), are stacked into one image that
//! Tesseract reads as a block of lines (`--psm 6`). When no plate is found, the whole image
//! is read as sparse text (`--psm 11`). Tesseract's TSV output gives each word's box
//! ([`crate::vlm::ocr_words`]), mapped back through the rectification to the camera image.

use super::plates::{find_plates, mosaic};
use super::process::run_tesseract;
use crate::vlm::ocr_words::{LocatedWord, WordSource, locate_words, parse_tsv, text_of};
use crate::vlm::{OcrConfig, VlmResult};
use image::{GrayImage, RgbImage};

/// What the OCR read in one image: its text, each word with its extent in the image (empty
/// when unknown, e.g. a cache entry of an older pipeline), and how it was read.
#[derive(Clone, Debug, PartialEq)]
pub struct Read {
    pub text: String,
    pub words: Vec<LocatedWord>,
    pub notes: Vec<String>,
}

/// Read the text of one image: the rectified sign plates, else the whole image.
pub fn read_image(cfg: &OcrConfig, rgb: &RgbImage, camera: &str) -> VlmResult<Read> {
    let plates = find_plates(rgb);
    let mut notes = vec![];
    if !plates.is_empty() {
        let (mosaic, bands) = mosaic(&plates);
        // Debugging aid: VLGLOC_OCR_DEBUG_DIR=DIR writes what Tesseract is given.
        if let Some(dir) = std::env::var_os("VLGLOC_OCR_DEBUG_DIR") {
            let name: String = camera
                .chars()
                .map(|c| if c.is_alphanumeric() { c } else { '_' })
                .collect();
            let n = DEBUG_COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let _ = mosaic.save(std::path::Path::new(&dir).join(format!("{n:04}-{name}.png")));
        }
        let words = parse_tsv(&run_tesseract(cfg, &png_bytes(&mosaic)?, 6, camera, true)?);
        notes.push(format!("read {} sign plate(s)", plates.len()));
        let source = WordSource::Mosaic {
            width: rgb.width(),
            bands: &bands,
        };
        return Ok(Read {
            text: text_of(&words).trim().to_string(),
            words: locate_words(&words, &source),
            notes,
        });
    }
    let gray = image::DynamicImage::ImageRgb8(rgb.clone()).to_luma8();
    let words = parse_tsv(&run_tesseract(cfg, &png_bytes(&gray)?, 11, camera, true)?);
    notes.push("no sign plate found; read the whole image".into());
    Ok(Read {
        text: text_of(&words).trim().to_string(),
        words: locate_words(&words, &WordSource::Image { width: rgb.width() }),
        notes,
    })
}

fn png_bytes(img: &GrayImage) -> VlmResult<Vec<u8>> {
    let mut out = std::io::Cursor::new(vec![]);
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| vlgloc_core::Error::invalid(format!("PNG encoding for OCR: {e}")))?;
    Ok(out.into_inner())
}

static DEBUG_COUNTER: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
