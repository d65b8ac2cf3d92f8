//! Checking camera images before anything is sent, and preparing them for upload: JPEG,
//! PNG or WebP only, within the byte and pixel limits, optionally downscaled and re-encoded
//! as JPEG, as a base64 data URL.

use super::{CameraImage, VlmError, VlmResult};
use base64::Engine;
use sha2::{Digest, Sha256};

/// An image that passed the checks.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckedImage {
    pub format: image::ImageFormat,
    pub width: u32,
    pub height: u32,
}

/// The accepted formats' MIME types.
pub fn mime(format: image::ImageFormat) -> &'static str {
    match format {
        image::ImageFormat::Jpeg => "image/jpeg",
        image::ImageFormat::Png => "image/png",
        image::ImageFormat::WebP => "image/webp",
        _ => "application/octet-stream",
    }
}

/// Check an image: a JPEG, PNG or WebP file of at most `max_bytes` bytes and `max_side`
/// pixels per side. `camera` names it in messages (`camera 0 (front) image front.jpg`).
pub fn check(
    img: &CameraImage,
    camera: &str,
    max_bytes: usize,
    max_side: u32,
) -> VlmResult<CheckedImage> {
    let location = format!("{camera} image {}", img.source);
    if img.bytes.is_empty() {
        return Err(VlmError::Image {
            location,
            detail: "empty file, not an image".into(),
        });
    }
    if img.bytes.len() > max_bytes {
        return Err(VlmError::ImageTooLarge {
            location,
            detail: format!(
                "{} bytes exceeds the limit of {} bytes ({:.1} MiB)",
                img.bytes.len(),
                max_bytes,
                max_bytes as f64 / (1 << 20) as f64
            ),
        });
    }
    let format = image::guess_format(&img.bytes).map_err(|_| VlmError::Image {
        location: location.clone(),
        detail: "not a JPEG, PNG or WebP image".into(),
    })?;
    if !matches!(
        format,
        image::ImageFormat::Jpeg | image::ImageFormat::Png | image::ImageFormat::WebP
    ) {
        return Err(VlmError::Image {
            location,
            detail: format!("{format:?} images are not supported; use JPEG, PNG or WebP"),
        });
    }
    let (width, height) = image::ImageReader::with_format(std::io::Cursor::new(&img.bytes), format)
        .into_dimensions()
        .map_err(|e| VlmError::Image {
            location: location.clone(),
            detail: format!("unreadable {format:?} image: {e}"),
        })?;
    if width == 0 || height == 0 {
        return Err(VlmError::Image {
            location,
            detail: "the image has no pixels".into(),
        });
    }
    if width > max_side || height > max_side {
        return Err(VlmError::ImageTooLarge {
            location,
            detail: format!("{width}×{height} pixels exceeds {max_side}×{max_side}"),
        });
    }
    Ok(CheckedImage {
        format,
        width,
        height,
    })
}

/// Decode a checked image to RGB.
pub fn decode(
    img: &CameraImage,
    camera: &str,
    checked: &CheckedImage,
) -> VlmResult<image::RgbImage> {
    image::load_from_memory_with_format(&img.bytes, checked.format)
        .map(|d| d.to_rgb8())
        .map_err(|e| VlmError::Image {
            location: format!("{camera} image {}", img.source),
            detail: format!("cannot decode the {:?} image: {e}", checked.format),
        })
}

/// An image as it will be uploaded.
#[derive(Clone, Debug, PartialEq)]
pub struct UploadImage {
    pub mime: &'static str,
    pub bytes: Vec<u8>,
    pub width: u32,
    pub height: u32,
    /// Hex SHA-256 of `bytes` (part of the cache key).
    pub sha256: String,
}

impl UploadImage {
    pub fn data_url(&self) -> String {
        format!(
            "data:{};base64,{}",
            self.mime,
            base64::engine::general_purpose::STANDARD.encode(&self.bytes)
        )
    }
}

pub fn sha256_hex(bytes: &[u8]) -> String {
    let d = Sha256::digest(bytes);
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// The image to upload: unchanged, or downscaled so its longer side is at most `max_side`
/// and re-encoded as JPEG at `jpeg_quality`.
pub fn for_upload(
    img: &CameraImage,
    camera: &str,
    checked: &CheckedImage,
    max_side: Option<u32>,
    jpeg_quality: u8,
) -> VlmResult<UploadImage> {
    let longer = checked.width.max(checked.height);
    match max_side {
        Some(m) if longer > m => {
            let rgb = decode(img, camera, checked)?;
            let k = m as f64 / longer as f64;
            let (w, h) = (
                ((checked.width as f64 * k).round() as u32).max(1),
                ((checked.height as f64 * k).round() as u32).max(1),
            );
            let small = image::imageops::resize(&rgb, w, h, image::imageops::FilterType::Triangle);
            let bytes = vlgloc_core::files::image::encode_jpeg(&small, jpeg_quality)?;
            Ok(UploadImage {
                mime: "image/jpeg",
                sha256: sha256_hex(&bytes),
                bytes,
                width: w,
                height: h,
            })
        }
        _ => Ok(UploadImage {
            mime: mime(checked.format),
            bytes: img.bytes.clone(),
            width: checked.width,
            height: checked.height,
            sha256: sha256_hex(&img.bytes),
        }),
    }
}
