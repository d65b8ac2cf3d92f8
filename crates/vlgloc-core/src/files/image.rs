//! Encoding images for files and uploads (camera frames, recognizer uploads, figures).

use crate::error::{Error, Result};
use image::RgbImage;

/// Encode an image as JPEG at `quality` (1–100).
pub fn encode_jpeg(img: &RgbImage, quality: u8) -> Result<Vec<u8>> {
    let mut out = vec![];
    let mut enc =
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, quality.clamp(1, 100));
    enc.encode_image(img)
        .map_err(|e| Error::invalid(format!("JPEG encoding: {e}")))?;
    Ok(out)
}

/// Encode an image as PNG.
pub fn encode_png(img: &RgbImage) -> Result<Vec<u8>> {
    let mut out = std::io::Cursor::new(vec![]);
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| Error::invalid(format!("PNG encoding: {e}")))?;
    Ok(out.into_inner())
}
